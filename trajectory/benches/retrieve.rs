//! Linear growth of batch retrieval: T = 2*10^4 and 2*10^5, D = 3, nb_deriv = 3.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use std::time::Duration;

mod common;

fn retrieve(c: &mut Criterion) {
    let retriever = common::retriever();
    let mut group = c.benchmark_group("retrieve_D3_nb3");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    for len in [20_000usize, 200_000] {
        let states = common::states(len);
        group.bench_with_input(BenchmarkId::from_parameter(len), &states, |b, states| {
            b.iter(|| black_box(retriever.retrieve(states, 1.0).expect("retrieve").len()))
        });
    }
    group.finish();
}

criterion_group!(benches, retrieve);
criterion_main!(benches);
