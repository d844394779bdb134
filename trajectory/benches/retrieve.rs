//! Batch retrieval with the covariance blocks (eq. 19-20), D = 3,
//! nb_deriv = 3, T = 10^3..10^6, for a model whose axes are independent
//! (the separable path) and one whose are coupled (the general path, as
//! fitted models), and the dense baseline of `cargo xtask
//! bench` (dense solve + dense inverse) at T = 125..500, in the same run.
//! Naming as read by `cargo xtask bench`: group = operation, function =
//! `adhsmm`, `adhsmm, coupled axes` (storage reused from the previous
//! call), either with `, new storage each call`, or `baseline`; parameter
//! = T, throughput = T steps.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

mod common;

fn retrieve(c: &mut Criterion) {
    let mut group = c.benchmark_group("retrieval D=3, nb_deriv=3, with covariance blocks");
    group.sample_size(10);
    // Separable, then coupled axes (fitted models are: the general path).
    // Each computes the whole retrieval into a `Trajectory` kept from the
    // previous iteration (`retrieve_into`, as a repeated caller or the
    // planner does), then into a new one each call (`retrieve`): from 10^6
    // steps on (some 380 MB coupled) the allocator maps new pages from the
    // kernel each call, whose faults and zeroing those rows include.
    for (retriever, axes) in [
        (common::retriever(), "adhsmm"),
        (common::retriever_coupled(), "adhsmm, coupled axes"),
    ] {
        for (reused, variant) in [
            (true, axes.to_string()),
            (false, format!("{axes}, new storage each call")),
        ] {
            for len in [1_000usize, 10_000, 100_000, 1_000_000] {
                let states = common::states(len);
                group.throughput(Throughput::Elements(len as u64));
                let id = BenchmarkId::new(&variant, len);
                group.bench_with_input(id, &states, |b, states| match reused {
                    true => {
                        let mut out = retriever.retrieve(states, 1.0).expect("retrieve");
                        b.iter(|| {
                            retriever
                                .retrieve_into(states, 1.0, &mut out)
                                .expect("retrieve");
                            black_box(out.len())
                        })
                    }
                    false => b.iter(|| {
                        black_box(retriever.retrieve(states, 1.0).expect("retrieve").len())
                    }),
                });
            }
        }
    }
    let retriever = common::retriever();
    let emissions = common::emissions();
    // The baseline computes the same retrieval.
    let states = common::states(125);
    let (x, blocks) = common::dense_retrieve(&emissions, &states);
    let ours = retriever.retrieve(&states, 1.0).expect("retrieve");
    let close = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .all(|(p, q)| (p - q).abs() <= 1e-6 * q.abs().max(1e-3))
    };
    assert!(close(ours.positions(), x.as_slice()) && close(ours.position_covariances(), &blocks));
    group.sampling_mode(criterion::SamplingMode::Flat);
    for len in [125usize, 250, 500] {
        let states = common::states(len);
        group.throughput(Throughput::Elements(len as u64));
        group.bench_with_input(BenchmarkId::new("baseline", len), &states, |b, states| {
            b.iter(|| black_box(common::dense_retrieve(&emissions, states).1[0]))
        });
    }
    group.finish();
}

criterion_group!(benches, retrieve);
criterion_main!(benches);
