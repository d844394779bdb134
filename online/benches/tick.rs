//! One online tick (filter step with a new input, look-ahead prediction,
//! receding-horizon retrieval, gains), as `cargo xtask bench` reads it.
//! The model is the small handover-like one of `online/tests/common`
//! (K = 3, 3-D positions and velocities, GMM durations on a 2-D input),
//! not the K = 9 handover model of the demo.
use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use online::{OnlineController, OnlineOptions};

#[path = "../tests/common/mod.rs"]
mod common;

fn tick(c: &mut Criterion) {
    let model = common::model();
    let options = OnlineOptions::new(1e-3)
        .expect("options")
        .with_window(10, 50)
        .expect("window");
    let mut ctrl =
        OnlineController::new(&model, common::retriever(&model), options).expect("controller");
    let xi = [0.0; 6];
    let mut t = 0usize;
    let mut group = c.benchmark_group("online tick, handover-like model K=3, input changing");
    group.throughput(Throughput::Elements(1));
    group.bench_function(BenchmarkId::new("adhsmm", 60), |b| {
        b.iter(|| {
            // A new input every tick.
            t = (t + 1) % 40;
            let u = [1.0 - t as f64 / 40.0, 0.3 * (t as f64 * 0.1).sin()];
            black_box(ctrl.step(None, &u, &xi).expect("step").command[0])
        })
    });
    group.finish();
}

criterion_group!(benches, tick);
criterion_main!(benches);
