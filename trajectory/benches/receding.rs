//! Cost of one receding-horizon re-plan over the next H = 100 states.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use trajectory::RecedingHorizon;

mod common;

fn replan(c: &mut Criterion) {
    let states = common::states(1200);
    let mut planner = RecedingHorizon::new(common::retriever(), 100).expect("planner");
    let mut step = 0;
    let mut group = c.benchmark_group("receding-horizon re-plan D=3, nb_deriv=3");
    group.throughput(Throughput::Elements(1));
    group.bench_function(BenchmarkId::new("adhsmm", 100), |b| {
        b.iter(|| {
            let plan = planner.plan_at(&states, step % 1100, 1.0).expect("plan");
            black_box(plan.zeta_row(0).expect("row")[0]);
            step += 1;
        })
    });
    // The same with the axes coupled (fitted models are): the retrieval
    // cannot split by axis.
    let mut planner = RecedingHorizon::new(common::retriever_coupled(), 100).expect("planner");
    let mut step = 0;
    group.bench_function(BenchmarkId::new("adhsmm, coupled axes", 100), |b| {
        b.iter(|| {
            let plan = planner.plan_at(&states, step % 1100, 1.0).expect("plan");
            black_box(plan.zeta_row(0).expect("row")[0]);
            step += 1;
        })
    });
    group.finish();
}

criterion_group!(benches, replan);
criterion_main!(benches);
