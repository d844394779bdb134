//! Coupled-axes re-plans (H = 100, D = 3, nb_deriv = 3) of the bench model,
//! for instruction counts: `valgrind --tool=callgrind` on
//! `coupled_replan [plans]`; prints a checksum of every plan's outputs.

#[path = "../benches/common/mod.rs"]
#[allow(dead_code)]
mod common;

use trajectory::RecedingHorizon;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let plans: usize = std::env::args().nth(1).map_or(Ok(100), |s| s.parse())?;
    let states = common::states(1200);
    let mut planner = RecedingHorizon::new(common::retriever_coupled(), 100)?;
    let mut sum = 0u64;
    for step in 0..plans {
        let plan = planner.plan_at(&states, step % 1100, 1.0)?;
        for v in [plan.zeta_hat(), plan.position_covariances()].concat() {
            sum = sum.rotate_left(7) ^ v.to_bits();
        }
        for t in 0..plan.len() {
            for j in 0..plan.nb_deriv().min(plan.len() - t) {
                for v in plan.cov_block(t, j)?.iter() {
                    sum = sum.rotate_left(7) ^ v.to_bits();
                }
            }
        }
    }
    println!("{sum:016x}");
    Ok(())
}
