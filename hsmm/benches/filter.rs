//! The forward variable of eq. (3): the online filter step (K = 9,
//! dmax ~ 100), the batch forward variable over 10^4..10^6 steps, and the
//! baseline it is compared with in `cargo xtask bench`: the naive
//! O(T dmax K^2) recursion (pbdlib's), in the same run.
//!
//! Naming, read by `cargo xtask bench`: group = operation, function =
//! `adhsmm` (ours) or `baseline`, parameter = size; the throughput is the
//! number of steps an iteration runs.
use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use duration::{DurationDistribution, DurationModel};
use hsmm::filter::Kernel;
use hsmm::{forward, Adhsmm, Emission, Filter, Inputs};

#[path = "common/cyclic.rs"]
mod cyclic;
use cyclic::cyclic_model;

/// The naive forward recursion of pbdlib (`hsmm_fwd`): per step and state,
/// the sum over every d and every predecessor j of
/// `alpha_{t-d,j} a_{j,i} N^D_{d,i} prod N`, in linear space with per-step
/// scaling, emission products recomputed: O(T dmax K^2) (plus the products).
/// Returns the last `h` (to keep the work observable).
fn naive_forward(model: &Adhsmm, obs: Option<&[f64]>, steps: usize) -> Vec<f64> {
    let k = model.num_states();
    let dists: Vec<_> = model
        .durations()
        .iter()
        .map(|d| d.condition(&[]).unwrap())
        .collect();
    let dmax = dists.iter().map(|d| d.dmax()).max().unwrap();
    let w: Vec<Vec<f64>> = dists
        .iter()
        .map(|d| (1..=dmax).map(|x| d.log_weight(x).exp()).collect())
        .collect();
    let n: Vec<f64> = model
        .emissions()
        .iter()
        .map(|e| obs.map_or(1.0, |x| e.log_likelihood(x).exp()))
        .collect();
    let mut alpha = vec![vec![0.0; k]; steps];
    for t in 0..steps {
        for i in 0..k {
            let mut a = 0.0;
            for d in 1..=dmax.min(t + 1) {
                let emit = n[i].powi(d as i32);
                let enter = if d == t + 1 {
                    model.prior()[i]
                } else {
                    (0..k)
                        .map(|j| alpha[t - d][j] * model.transition()[j][i])
                        .sum()
                };
                a += enter * w[i][d - 1] * emit;
            }
            alpha[t][i] = a;
        }
        let s: f64 = alpha[t].iter().sum();
        alpha[t].iter_mut().for_each(|x| *x /= s);
    }
    alpha.pop().unwrap_or_default()
}

fn bench(c: &mut Criterion) {
    let model = cyclic_model(9, false);
    let obs = [0.3, 0.4, -0.2, 0.0];
    let one_step = |c: &mut Criterion, group: &str, kernel: Kernel, with_obs: bool| {
        let mut filter = Filter::new(&model).with_kernel(kernel);
        let o = with_obs.then_some(&obs[..]);
        for _ in 0..500 {
            filter.step(o, &[]).unwrap();
        }
        let name = if kernel == Kernel::Linear {
            "adhsmm"
        } else {
            "log kernel"
        };
        let mut g = c.benchmark_group(group);
        g.throughput(Throughput::Elements(1));
        g.bench_function(BenchmarkId::new(name, 100), |b| {
            b.iter(|| black_box(filter.step(black_box(o), &[]).unwrap().h[0]))
        });
        g.finish();
    };
    one_step(c, "filter step K=9, observation", Kernel::Linear, true);
    one_step(c, "filter step K=9, observation", Kernel::Log, true);
    one_step(c, "filter step K=9, no observation", Kernel::Linear, false);

    let adaptive = cyclic_model(9, true);
    let mut filter = Filter::new(&adaptive);
    for _ in 0..500 {
        filter.step(Some(&obs), &[0.0]).unwrap();
    }
    let mut u = 0.0f64;
    let mut g = c.benchmark_group("filter step K=9, GMM durations, new u every step");
    g.throughput(Throughput::Elements(1));
    g.bench_function(BenchmarkId::new("adhsmm", 100), |b| {
        b.iter(|| {
            u = if u > 0.5 { 0.0 } else { u + 0.01 };
            black_box(filter.step(Some(&obs), &[u]).unwrap().h[0])
        })
    });
    g.finish();

    let mut g = c.benchmark_group("forward K=9, dmax=100, no observation");
    g.sample_size(10);
    for steps in [10_000usize, 100_000, 1_000_000] {
        g.throughput(Throughput::Elements(steps as u64));
        g.bench_function(BenchmarkId::new("adhsmm", steps), |b| {
            b.iter(|| black_box(forward(&model, None, Inputs::None, steps).unwrap().len()))
        });
    }
    for steps in [1_000usize, 2_000, 4_000] {
        g.throughput(Throughput::Elements(steps as u64));
        g.bench_function(BenchmarkId::new("baseline", steps), |b| {
            b.iter(|| black_box(naive_forward(&model, None, steps)[0]))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
