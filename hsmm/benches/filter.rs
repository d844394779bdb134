//! Online filter step (K = 9, dmax ~ 100) and a 200 000-step forward
//! variable without observations.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use duration::{DurationKind, GmmDuration, Lognormal};
use gauss::{Gaussian, Gmm};
use hsmm::{forward, Adhsmm, Filter, Inputs};

/// K states in a cycle; `gmm`: durations conditioned on a 1-D input.
fn cyclic_model(k: usize, gmm: bool) -> Adhsmm {
    let mut prior = vec![0.0; k];
    prior[0] = 1.0;
    let transition = (0..k)
        .map(|i| {
            (0..k)
                .map(|j| f64::from(u8::from(j == (i + 1) % k)))
                .collect()
        })
        .collect();
    let emissions = (0..k)
        .map(|i| {
            let m = [i as f64, 0.5, -(i as f64), 0.1];
            let mut c = [0.0; 16];
            for d in 0..4 {
                c[d * 5] = 0.3;
            }
            Gaussian::from_slices(&m, &c).unwrap()
        })
        .collect();
    // dmax = floor(exp(ln 50 + 2 sqrt(0.12))) = 100.
    let durations = (0..k)
        .map(|_| -> DurationKind {
            if gmm {
                let g =
                    Gaussian::from_slices(&[0.0, 50f64.ln()], &[1.0, 0.05, 0.05, 0.1225]).unwrap();
                GmmDuration::new(Gmm::new(vec![1.0], vec![g]).unwrap())
                    .unwrap()
                    .into()
            } else {
                Lognormal::new(50f64.ln(), 0.12).unwrap().into()
            }
        })
        .collect();
    Adhsmm::new(prior, transition, emissions, durations).unwrap()
}

fn bench(c: &mut Criterion) {
    let model = cyclic_model(9, false);
    let obs = [0.3, 0.4, -0.2, 0.0];
    let mut filter = Filter::new(&model);
    for _ in 0..500 {
        filter.step(Some(&obs), &[]).unwrap();
    }
    c.bench_function("filter step K=9 dmax=100 with observation", |b| {
        b.iter(|| black_box(filter.step(Some(black_box(&obs)), &[]).unwrap().h[0]))
    });
    let mut filter = Filter::new(&model);
    for _ in 0..500 {
        filter.step(None, &[]).unwrap();
    }
    c.bench_function("filter step K=9 dmax=100 without observation", |b| {
        b.iter(|| black_box(filter.step(None, &[]).unwrap().h[0]))
    });

    let adaptive = cyclic_model(9, true);
    let mut filter = Filter::new(&adaptive);
    for _ in 0..500 {
        filter.step(Some(&obs), &[0.0]).unwrap();
    }
    let mut u = 0.0f64;
    c.bench_function(
        "filter step K=9 dmax~100 GMM durations, input changing every step",
        |b| {
            b.iter(|| {
                u = if u > 0.5 { 0.0 } else { u + 0.01 };
                black_box(filter.step(Some(&obs), &[u]).unwrap().h[0])
            })
        },
    );

    let mut group = c.benchmark_group("forward");
    group.sample_size(10);
    group.bench_function("200000 steps without observations, K=9 dmax=100", |b| {
        b.iter(|| black_box(forward(&model, None, Inputs::None, 200_000).unwrap().len()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
