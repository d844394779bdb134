//! Coupled-axes re-plans (H = 100, D = 3, nb_deriv = 3) of the bench model,
//! for instruction counts and bit-identity checks.
//!
//! `coupled_replan [plans] [mode]`, modes:
//! - `sum` (default): prints a checksum of every plan's outputs (`zeta_hat`,
//!   `Sigma^x`, the band of the covariance);
//! - `quiet`: the plans alone, no checksum (for `valgrind --tool=callgrind`:
//!   run with N and 1 plans and subtract);
//! - `ends`: as `sum`, with the windows running past the end of the
//!   sequence (shorter windows, the border rule's blocks);
//! - `full`: as `sum` for `plans` whole retrievals of 200, 300, ... steps;
//! - `time`: 5 whole retrievals of `plans` steps (fresh storage each, as
//!   the bench), printing the time per step of each.

#[path = "../benches/common/mod.rs"]
#[allow(dead_code)]
mod common;

use trajectory::{RecedingHorizon, Trajectory};

/// Folds every output of `plan` into `sum`.
fn fold(sum: &mut u64, plan: &Trajectory) -> Result<(), Box<dyn std::error::Error>> {
    let mut add = |v: f64| *sum = sum.rotate_left(7) ^ v.to_bits();
    for &v in [plan.zeta_hat(), plan.position_covariances()]
        .concat()
        .iter()
    {
        add(v);
    }
    for t in 0..plan.len() {
        for j in 0..plan.nb_deriv().min(plan.len() - t) {
            for &v in plan.cov_block(t, j)?.iter() {
                add(v);
            }
        }
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let plans: usize = args.next().map_or(Ok(100), |s| s.parse())?;
    let mode = args.next().unwrap_or_else(|| "sum".to_string());
    let states = common::states(1200);
    let mut sum = 0u64;
    if mode == "time" {
        let retriever = common::retriever_coupled();
        let states = common::states(plans);
        for _ in 0..5 {
            let start = std::time::Instant::now();
            let len = retriever.retrieve(&states, 1.0)?.len();
            let ns = start.elapsed().as_nanos() as f64 / len as f64;
            println!("{ns:.1} ns a step");
        }
        return Ok(());
    }
    if mode == "full" {
        let retriever = common::retriever_coupled();
        for k in 0..plans {
            let states = common::states(200 + 100 * k);
            fold(&mut sum, &retriever.retrieve(&states, 0.5 + k as f64)?)?;
        }
        println!("{sum:016x}");
        return Ok(());
    }
    let mut planner = RecedingHorizon::new(common::retriever_coupled(), 100)?;
    let period = if mode == "ends" { 1200 } else { 1100 };
    for step in 0..plans {
        let plan = planner.plan_at(&states, step % period, 1.0)?;
        match mode.as_str() {
            "quiet" => sum ^= plan.zeta_hat()[0].to_bits(),
            "sum" | "ends" => fold(&mut sum, plan)?,
            _ => return Err(format!("unknown mode {mode}").into()),
        }
    }
    println!("{sum:016x}");
    Ok(())
}
