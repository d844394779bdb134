//! The claims of section 4.1.1, the pouring: what the model encodes, and
//! its reproductions on the arm and the trial bottles.

use super::*;
use crate::demo::pouring::{PourRep, Pouring, EMPTY, FULL};

/// Median duration `exp(mu)` (steps) of every state at input `u`.
fn medians(p: &Pouring, u: f64) -> Result<Vec<f64>, CliError> {
    Ok(p.durations_at(u)?.iter().map(|(mu, _)| mu.exp()).collect())
}

/// 4.1.1: what the pouring model encodes (Fig. 2A, 2D).
pub(super) fn pouring_model_claims(pour: &Pouring) -> Result<Vec<Claim>, CliError> {
    let mut out = Vec::new();
    out.push(claim(
        "4.1.1",
        "The Gaussians encode the local correlations between q7 and dq7 (Fig. 2A)",
        format!(
            "{:.1} % of the demonstrations' (q7, dq7) inside the 95 % region of their state",
            100.0 * pour.within_95
        ),
        pour.within_95 >= 0.9,
        json!({"within_95": pour.within_95}),
    ));
    let (u_empty, u_full) = (mean_u(pour, EMPTY), mean_u(pour, FULL));
    let (de, df) = (medians(pour, u_empty)?, medians(pour, u_full)?);
    let grows = (1..4).all(|i| df[i] > de[i]);
    let fmt_states = |r: std::ops::Range<usize>| {
        r.map(|i| format!("s{}: {:.0} -> {:.0}", i + 1, de[i], df[i]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    out.push(claim(
        "4.1.1",
        "The durations of states 2-4 increase with the bottle's weight (Fig. 2D)",
        format!(
            "median durations (steps) almost empty -> full, {}",
            fmt_states(1..4)
        ),
        grows,
        json!({"median_steps_empty": de, "median_steps_full": df, "u_empty_N": u_empty, "u_full_N": u_full}),
    ));
    let flat: Vec<String> = (1..4)
        .filter(|&i| df[i] <= de[i] * 1.05)
        .map(|i| (i + 1).to_string())
        .collect();
    because(
        &mut out,
        format!(
            "state(s) {} do not lengthen: the segmentation learned here puts the rotation and the pour in states 2-3 (both lengthen) and lets state 4 begin the rotation back, which the teacher does at the same pace for every bottle",
            flat.join(", ")
        ),
    );
    let change = |i: usize| (df[i] / de[i]).ln().abs();
    let core = (1..4).map(change).fold(f64::INFINITY, f64::min);
    let tail = (4..6).map(change).fold(0.0, f64::max);
    out.push(claim(
        "4.1.1",
        "States 5-6 (rotating back) depend much less on the input than states 2-4",
        format!(
            "|log change| of the median, full vs almost empty: states 5-6 at most {tail:.2}, states 2-4 at least {core:.2}; {}",
            fmt_states(4..6)
        ),
        tail < 0.5 * core,
        json!({"max_log_change_5_6": tail, "min_log_change_2_4": core}),
    ));
    let core23 = (1..3).map(change).fold(f64::INFINITY, f64::min);
    because(
        &mut out,
        format!("state 4 is input-independent here (previous row); against states 2-3 (at least {core23:.2}) states 5-6 change {:.0} times less", core23 / tail.max(1e-9)),
    );
    Ok(out)
}

/// 4.1.1: the pouring reproductions (Fig. 2C) and the trial bottles.
pub(super) fn pouring_reproduction_claims(
    pour: &Pouring,
    reps: &[PourRep],
    pour_trials: &PourStats,
) -> Vec<Claim> {
    let mut out = Vec::new();
    let dt = pour.fitted.model.dt();
    let steps: Vec<usize> = reps.iter().map(|r| r.states.len()).collect();
    let core_t: Vec<f64> = reps
        .iter()
        .map(|r| r.states.iter().filter(|s| (1..4).contains(*s)).count() as f64 * dt)
        .collect();
    let demo_len = |fill: f64| -> Vec<usize> {
        pour.demos
            .iter()
            .filter(|d| d.fill == fill)
            .map(|d| d.table.rows.len())
            .collect()
    };
    let (le, lf) = (demo_len(EMPTY), demo_len(FULL));
    let between = steps.len() == 3
        && steps[1] > le.iter().copied().max().unwrap_or(0)
        && steps[1] < lf.iter().copied().min().unwrap_or(usize::MAX);
    out.push(claim(
        "4.1.1",
        "Rotation and pouring last longer for a heavier bottle; the half-full bottle (not demonstrated) lies between",
        format!(
            "reproductions {} / {} / {} steps (almost empty / half / full), states 2-4 {:.2} / {:.2} / {:.2} s; demonstrations {le:?} and {lf:?} steps; {} trial bottles 0.1-1.0: correlation fill/duration {:.3}",
            steps[0], steps[1], steps[2], core_t[0], core_t[1], core_t[2],
            pour_trials.runs.len(), pour_trials.correlation()
        ),
        between && steps[0] < steps[1] && steps[1] < steps[2] && core_t[0] < core_t[1] && core_t[1] < core_t[2],
        json!({"steps": steps, "states_2_4_s": core_t, "demo_steps_empty": le, "demo_steps_full": lf,
               "trial_correlation": pour_trials.correlation()}),
    ));
    let max_rms = reps.iter().map(|r| r.rms).fold(0.0, f64::max);
    let min_poured = reps
        .iter()
        .map(PourRep::poured_fraction)
        .fold(1.0, f64::min);
    out.push(claim(
        "4.1.1",
        "The movements are correctly generated by retrieval and tracking (Fig. 2C)",
        format!(
            "q7 tracking RMS at most {max_rms:.4} rad; poured at least {:.1} % of the liquid; trials: at least {:.1} % poured, RMS at most {:.4} rad, {:.1} saturated steps on average",
            100.0 * min_poured,
            100.0 * pour_trials.min_poured(),
            pour_trials.max_rms(),
            pour_trials.saturated()
        ),
        max_rms < 0.05 && min_poured > 0.9 && pour_trials.min_poured() > 0.9,
        json!({"max_q7_rms_rad": max_rms, "min_poured_fraction": min_poured}),
    ));
    out
}

fn mean_u(p: &Pouring, fill: f64) -> f64 {
    let us: Vec<f64> = p
        .demos
        .iter()
        .filter(|d| d.fill == fill)
        .map(|d| d.u0)
        .collect();
    us.iter().sum::<f64>() / us.len().max(1) as f64
}
