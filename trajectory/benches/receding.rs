//! Cost of one receding-horizon re-plan over the next H = 100 states.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use trajectory::RecedingHorizon;

mod common;

fn replan(c: &mut Criterion) {
    let states = common::states(1200);
    let mut planner = RecedingHorizon::new(common::retriever(), 100).expect("planner");
    let mut step = 0;
    c.bench_function("receding_replan_H100_D3_nb3", |b| {
        b.iter(|| {
            let plan = planner.plan_at(&states, step % 1100, 1.0).expect("plan");
            black_box(plan.zeta_row(0).expect("row")[0]);
            step += 1;
        })
    });
}

criterion_group!(benches, replan);
criterion_main!(benches);
