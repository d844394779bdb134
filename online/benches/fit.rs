//! `hsmm::fit` on the demo's twelve handover demonstrations (K = 9, GMM
//! durations with 2 components on the hand position), as `cargo xtask
//! bench` reads it (group = operation, function `adhsmm`, parameter = K).
use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use duration::DurationKind;
use gauss::Gaussian;

#[path = "../tests/common/handover.rs"]
#[allow(dead_code)]
mod handover;

fn fit(c: &mut Criterion) {
    let demos = handover::demonstrations();
    let options = handover::fit_options();
    let mut group = c.benchmark_group("fit, 12 handover demonstrations");
    group.sample_size(10);
    group.throughput(Throughput::Elements(1));
    group.bench_function(BenchmarkId::new("adhsmm", handover::STATES), |b| {
        b.iter(|| {
            let fitted = hsmm::fit::<Gaussian, DurationKind>(&demos, &options).expect("fit");
            black_box(fitted.model.num_states())
        })
    });
    group.finish();
}

criterion_group!(benches, fit);
criterion_main!(benches);
