//! The claims of section 4.2.1, the handover: the reproductions for a slow
//! and a fast partner, the partner who stops early, and the one who never
//! resumes.

use super::*;

/// The object was taken and delivered.
fn delivered(o: &Outcome) -> bool {
    o.grasp.is_some() && o.end_error < DELIVERED
}

/// 4.2.1.1: the handover model and its reproductions for a slow and a
/// fast hand (Fig. 5).
pub(super) fn reactive_regeneration_claims(
    exp: &Experiment,
    slow: &Outcome,
    fast: &Outcome,
    paper: &SettingTrials,
) -> Vec<Claim> {
    let mut out = Vec::new();
    out.push(claim(
        "4.2.1.1",
        "The model encodes the local correlations of the task-space variables (Fig. 5A)",
        format!(
            "{:.1} % of the demonstrations' [x, dx] inside the 95 % region of their state",
            100.0 * exp.within_95
        ),
        exp.within_95 >= 0.9,
        json!({"within_95": exp.within_95}),
    ));
    out.push(claim(
        "4.2.1.1",
        "The movement is correctly regenerated for two hand velocities (Fig. 5C)",
        format!(
            "slow: {}, closest approach {:.3} m, end {:.3} m from the destination; fast: {}, closest {:.3} m, end {:.3} m",
            taken(slow), slow.closest, slow.end_error, taken(fast), fast.closest, fast.end_error
        ),
        delivered(slow) && delivered(fast),
        json!({"slow_grasp_s": slow.grasp, "fast_grasp_s": fast.grasp, "slow_closest_m": slow.closest,
               "fast_closest_m": fast.closest, "slow_end_error_m": slow.end_error, "fast_end_error_m": fast.end_error}),
    ));
    let rate = |cond: &str| {
        paper
            .get(cond, Variant::PAPER)
            .map_or(f64::NAN, |t| 100.0 * t.success)
    };
    because(
        &mut out,
        format!(
            "a partner is missed when the robot passes the handover pose before the hand is there (trials in this setting: slow {:.0} %, fast {:.0} %)",
            rate("slow"), rate("fast")
        ),
    );
    out
}

/// 4.2.1.1: the state sequences of the slow and the fast hand (Fig. 6).
pub(super) fn reactive_sequence_claims(
    exp: &Experiment,
    slow: &Outcome,
    fast: &Outcome,
) -> Vec<Claim> {
    let mut out = Vec::new();
    let hdt = exp.paper().fitted.model.dt();
    let all_states = |o: &Outcome| {
        let mut seen: Vec<usize> = o.states.clone();
        seen.dedup();
        seen == (0..handover::STATES).collect::<Vec<_>>()
    };
    out.push(claim(
        "4.2.1.1",
        "The sequence of states is correctly generated in both cases (Fig. 6)",
        format!(
            "slow {}; fast {}; followed state went back {} times (argmax h_t went back {} times before conventions section 3's rule)",
            slow.runs(), fast.runs(),
            slow.backward_steps() + fast.backward_steps(),
            slow.raw_backward_steps() + fast.raw_backward_steps()
        ),
        all_states(slow) && all_states(fast),
        json!({"slow": slow.states, "fast": fast.states}),
    ));
    let (s13, f13) = (slow.time_in(0..3, hdt), fast.time_in(0..3, hdt));
    out.push(claim(
        "4.2.1.1",
        "The first three states are shorter when the hand moves faster (Fig. 6)",
        format!(
            "time in states 1-3: slow {s13:.2} s, fast {f13:.2} s (shorter by {:.0} %)",
            100.0 * (1.0 - f13 / s13.max(1e-9))
        ),
        f13 < 0.85 * s13,
        json!({"slow_states_1_3_s": s13, "fast_states_1_3_s": f13}),
    ));
    because(
        &mut out,
        "less than 15 % shorter: with this input the model barely tells the partners' paces apart (see the row above and the trials)".into(),
    );
    let (s49, f49) = (slow.time_in(3..9, hdt), fast.time_in(3..9, hdt));
    let rel = (s49 - f49).abs() / (0.5 * (s49 + f49)).max(1e-9);
    out.push(claim(
        "4.2.1.1",
        "The hand's influence on the remaining states is negligible",
        format!(
            "time in states 4-9: slow {s49:.2} s, fast {f49:.2} s ({:.0} % apart)",
            100.0 * rel
        ),
        rel < 0.2,
        json!({"slow_states_4_9_s": s49, "fast_states_4_9_s": f49}),
    ));
    out
}

/// 4.2.1.2: a partner who stops, and resumes (Fig. 7), against the same
/// partner without the stop.
pub(super) fn proactive_stop_claims(
    exp: &Experiment,
    shows: &[(&'static str, Outcome)],
    paper: &SettingTrials,
    d: usize,
) -> Result<Vec<Claim>, CliError> {
    let mut out = Vec::new();
    let hdt = exp.paper().fitted.model.dt();
    let stop = show(shows, "proactive_stop").ok_or_else(|| CliError::input("no proactive run"))?;
    let plain =
        show(shows, "proactive_no_stop").ok_or_else(|| CliError::input("no run without stop"))?;
    let (left, d1) = stop.left_first.unwrap_or((f64::NAN, f64::NAN));
    let left_plain = plain.left_first.map_or(f64::NAN, |l| l.0);
    let stopped = stop.stopped_at.unwrap_or(f64::NAN);
    let pairs = paper.proactive.iter().find(|p| p.input == Variant::PAPER);
    let share = |k: usize, n: usize| 100.0 * k as f64 / n.max(1) as f64;
    let draw_share = pairs
        .and_then(|p| p.per_draw.get(d))
        .copied()
        .unwrap_or(0.0);
    let at_max = (left - d1).abs() <= hdt + 1e-9;
    out.push(claim(
        "4.2.1.2",
        "A partner stops while reaching: the robot waits in state 1, then leaves it when its duration exceeds d_1^max (Fig. 7)",
        format!(
            "partner stopped at {stopped:.2} s; the robot left state 1 at {left:.2} s (d_1^max for the stopped hand {d1:.2} s) against {left_plain:.2} s for the same partner without the stop; trial pairs: state 1 longer with the stop in {:.0} %, left at d_1^max (within {hdt:.2} s) in {:.0} % of {} (mean {:.2} s with the stop, {:.2} s without; d_1^max {:.2} s); all three with the task completed in {:.0} % of this draw's pairs",
            pairs.map_or(f64::NAN, |p| share(p.longer, p.n)),
            pairs.map_or(f64::NAN, |p| share(p.at_d1max, p.n)),
            pairs.map_or(0, |p| p.n),
            pairs.map_or(f64::NAN, |p| p.first_with),
            pairs.map_or(f64::NAN, |p| p.first_without),
            pairs.map_or(f64::NAN, |p| p.d1max),
            100.0 * draw_share
        ),
        stopped < left && left > left_plain && at_max && draw_share >= 0.85,
        json!({"stopped_s": stop.stopped_at, "left_state_1_s": left, "d1max_s": d1,
               "left_state_1_without_stop_s": left_plain, "pairs_all_three_this_draw": draw_share}),
    ));
    because(
        &mut out,
        if stopped >= left {
            format!("this partner stopped at {stopped:.2} s, after the robot had left state 1 ({left:.2} s)")
        } else if left <= left_plain {
            format!("state 1 did not last longer with the stop ({left:.2} s against {left_plain:.2} s): the stopped hand does not lengthen it")
        } else if !at_max {
            format!("the robot left state 1 at {left:.2} s, not at d_1^max ({d1:.2} s): another state's mass overtook h_1 first")
        } else {
            format!(
                "only {:.0} % of this draw's trial pairs waited until d_1^max and completed",
                100.0 * draw_share
            )
        },
    );
    let early = paper.get("stops early", Variant::PAPER);
    out.push(claim(
        "4.2.1.2",
        "The robot moves on and guides the partner, who resumes; the task completes",
        format!(
            "partner resumed at {}, waited {:.2} s; {}, closest approach {:.3} m, end {:.3} m from the destination; trials: {:.0} % success",
            stop.resumed_at.map_or("never".into(), |t| format!("{t:.2} s")),
            stop.waiting, taken(stop), stop.closest, stop.end_error,
            100.0 * early.map_or(f64::NAN, |t| t.success)
        ),
        stop.resumed_at.is_some() && delivered(stop),
        json!({"resumed_s": stop.resumed_at, "waiting_s": stop.waiting, "grasp_s": stop.grasp, "closest_m": stop.closest}),
    ));
    because(
        &mut out,
        format!(
            "the partner resumed, but the robot had passed the handover pose before the hand arrived (closest approach {:.3} m > 5 cm)",
            stop.closest
        ),
    );
    Ok(out)
}

/// 4.2.1.2: a partner who never resumes, without and with the force gate.
pub(super) fn limitation_claims(
    exp: &Experiment,
    shows: &[(&'static str, Outcome)],
) -> Result<Vec<Claim>, CliError> {
    let mut out = Vec::new();
    let never =
        show(shows, "never_resumes").ok_or_else(|| CliError::input("no never-resumes run"))?;
    out.push(claim(
        "4.2.1.2",
        "Limitation: a partner who never resumes makes the robot finish the task without the object",
        format!(
            "{}; the robot ended at {:.2} s, {:.3} m from the destination, closest approach {:.3} m",
            taken(never), never.end_time, never.end_error, never.closest
        ),
        never.grasp.is_none() && never.end_error < DELIVERED,
        json!({"grasp_s": never.grasp, "end_s": never.end_time, "closest_m": never.closest}),
    ));
    let gated =
        show(shows, "never_resumes_gated").ok_or_else(|| CliError::input("no gated run"))?;
    let held = gated
        .states
        .iter()
        .copied()
        .max()
        .is_some_and(|s| s <= exp.grasp_state);
    out.push(claim(
        "beyond 4.2.1.2",
        "The paper's suggestion: verify with another sensor before moving on; with a wrist force gate the robot does not transport an empty gripper",
        format!(
            "gated, partner never resumes: {}, highest state {} (transport starts after state {}), waited at the handover pose until {:.2} s",
            taken(gated),
            gated.states.iter().max().map_or(0, |s| s + 1),
            exp.grasp_state + 1,
            gated.end_time,
        ),
        gated.grasp.is_none() && held,
        json!({"grasp_state": exp.grasp_state, "highest_state": gated.states.iter().max(), "end_s": gated.end_time}),
    ));
    Ok(out)
}

fn taken(o: &Outcome) -> String {
    o.grasp.map_or("object NOT taken".into(), |g| {
        format!("object taken at {g:.2} s")
    })
}
