//! The claims of sections 4.1.1 and 4.2.1 beside what was measured, written
//! as `report.md` (figures inline), `report.json`, and a terminal table.

use super::handover::{self, Condition, Experiment, HandoverInput, Outcome};
use super::pouring::{PourRep, Pouring, EMPTY, FULL};
use super::trials::{HandoverStats, PourStats, Variant, ABLATION, DELIVERED};
use super::{DemoOptions, SEED};
use crate::CliError;
use robot_sim::{Speed, Stop};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::Path;

/// A claim of the paper and what the demo measured.
#[derive(Debug, Clone)]
pub struct Claim {
    /// Section of the paper.
    pub section: &'static str,
    /// The paper's claim, in short.
    pub claim: &'static str,
    /// The measured value(s), in words and numbers.
    pub measured: String,
    /// Whether it holds here.
    pub holds: bool,
    /// The numbers, for `report.json`.
    pub numbers: Value,
    /// Why it does not hold (shown only then).
    pub why: String,
}

/// The showcase reproductions (Fig. 5C, 6, 7): name, condition, gated.
const SHOWCASE: [(&str, Condition, bool); 5] = [
    (
        "reactive_slow",
        Condition {
            name: "slow",
            speed: Speed::Low,
            stop: None,
        },
        false,
    ),
    (
        "reactive_fast",
        Condition {
            name: "fast",
            speed: Speed::Fast,
            stop: None,
        },
        false,
    ),
    (
        "proactive_stop",
        Condition {
            name: "stops early",
            speed: Speed::Medium,
            stop: Some(Stop {
                at: handover::EARLY_STOP,
                resumes: true,
            }),
        },
        false,
    ),
    (
        "never_resumes",
        Condition {
            name: "never resumes",
            speed: Speed::Medium,
            stop: Some(Stop {
                at: handover::EARLY_STOP,
                resumes: false,
            }),
        },
        false,
    ),
    (
        "never_resumes_gated",
        Condition {
            name: "never resumes",
            speed: Speed::Medium,
            stop: Some(Stop {
                at: handover::EARLY_STOP,
                resumes: false,
            }),
        },
        true,
    ),
];

/// Runs the showcase reproductions with `input`.
pub fn handover_showcase(
    exp: &Experiment,
    input: HandoverInput,
) -> Result<Vec<(&'static str, Outcome)>, CliError> {
    let mut out = Vec::new();
    for (n, (name, c, gated)) in SHOWCASE.iter().enumerate() {
        // The gated run meets the same partner as the ungated one before it.
        let seed = SEED + 200 + n as u64 - u64::from(*gated);
        out.push((
            *name,
            handover::reproduce_with(exp, input, c, seed, *gated)?,
        ));
    }
    Ok(out)
}

fn claim(
    section: &'static str,
    text: &'static str,
    measured: String,
    holds: bool,
    numbers: Value,
) -> Claim {
    Claim {
        section,
        claim: text,
        measured,
        holds,
        numbers,
        why: String::new(),
    }
}

/// Sets the explanation of the last claim, kept only if it fails.
fn because(claims: &mut [Claim], why: String) {
    if let Some(c) = claims.last_mut() {
        if !c.holds {
            c.why = why;
        }
    }
}

/// Median duration `exp(mu)` (steps) of every state at input `u`.
fn medians(p: &Pouring, u: f64) -> Result<Vec<f64>, CliError> {
    Ok(p.durations_at(u)?.iter().map(|(mu, _)| mu.exp()).collect())
}

/// Every claim of 4.1.1 and 4.2.1, measured.
pub fn claims(
    pour: &Pouring,
    reps: &[PourRep],
    exp: &Experiment,
    shows: &[(&'static str, Outcome)],
    pour_trials: &PourStats,
    hand_trials: &[HandoverStats],
) -> Result<Vec<Claim>, CliError> {
    let mut out = pouring_model_claims(pour)?;
    out.extend(pouring_reproduction_claims(pour, reps, pour_trials));
    let (slow, fast) = match (show(shows, "reactive_slow"), show(shows, "reactive_fast")) {
        (Some(a), Some(b)) => (a, b),
        _ => return Err(CliError::input("the reactive reproductions are missing")),
    };
    out.extend(reactive_regeneration_claims(exp, slow, fast, hand_trials));
    out.extend(reactive_sequence_claims(exp, slow, fast));
    out.extend(proactive_stop_claims(exp, shows, hand_trials)?);
    out.extend(limitation_claims(exp, shows, hand_trials)?);
    Ok(out)
}

/// The showcase run `name`.
fn show<'a>(shows: &'a [(&'static str, Outcome)], name: &str) -> Option<&'a Outcome> {
    shows.iter().find(|(n, _)| *n == name).map(|(_, o)| o)
}

/// The object was taken and delivered.
fn delivered(o: &Outcome) -> bool {
    o.grasp.is_some() && o.end_error < DELIVERED
}

/// 4.1.1: what the pouring model encodes (Fig. 2A, 2D).
fn pouring_model_claims(pour: &Pouring) -> Result<Vec<Claim>, CliError> {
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
fn pouring_reproduction_claims(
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

/// 4.2.1.1: the handover model and its reproductions for a slow and a
/// fast hand (Fig. 5).
fn reactive_regeneration_claims(
    exp: &Experiment,
    slow: &Outcome,
    fast: &Outcome,
    hand_trials: &[HandoverStats],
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
    let rate = |cond: &str, i: HandoverInput| {
        trial(hand_trials, cond, i).map_or(f64::NAN, |t| 100.0 * t.success)
    };
    because(
        &mut out,
        format!(
            "a partner is missed when the robot passes the handover pose before the hand is there: the 3-D position of hands that reach from anywhere within about 25 cm tells the model little of the partner's pace (trials with this input: slow {:.0} %, fast {:.0} %); the hand's distance and speed do (distance-speed variant: slow {:.0} %, fast {:.0} %)",
            rate("slow", HandoverInput::Position), rate("fast", HandoverInput::Position),
            rate("slow", HandoverInput::DistanceSpeed), rate("fast", HandoverInput::DistanceSpeed)
        ),
    );
    out
}

/// 4.2.1.1: the state sequences of the slow and the fast hand (Fig. 6).
fn reactive_sequence_claims(exp: &Experiment, slow: &Outcome, fast: &Outcome) -> Vec<Claim> {
    let mut out = Vec::new();
    let hdt = exp.position.fitted.model.dt();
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

/// 4.2.1.2: a partner who stops, and resumes (Fig. 7).
fn proactive_stop_claims(
    exp: &Experiment,
    shows: &[(&'static str, Outcome)],
    hand_trials: &[HandoverStats],
) -> Result<Vec<Claim>, CliError> {
    let mut out = Vec::new();
    let hdt = exp.position.fitted.model.dt();
    let stop = show(shows, "proactive_stop").ok_or_else(|| CliError::input("no proactive run"))?;
    let (left, d1) = stop.left_first.unwrap_or((f64::NAN, f64::NAN));
    let stopped = stop.stopped_at.unwrap_or(f64::NAN);
    let early = trial(hand_trials, "stops early", HandoverInput::Position);
    out.push(claim(
        "4.2.1.2",
        "A partner stops while reaching: the robot leaves state 1 at the latest when its duration exceeds d_1^max (Fig. 7)",
        format!(
            "partner stopped at {stopped:.2} s; robot left state 1 at {left:.2} s, d_1^max = {d1:.2} s; trials: {:.0} % of {} partners left by d_1^max (mean {:.2} s vs {:.2} s)",
            100.0 * early.map_or(f64::NAN, |t| t.left_by_d1max),
            early.map_or(0, |t| t.n),
            early.map_or(f64::NAN, |t| t.left_first),
            early.map_or(f64::NAN, |t| t.d1max)
        ),
        left <= d1 + hdt + 1e-9 && stopped < left && early.is_some_and(|t| t.left_by_d1max == 1.0),
        json!({"stopped_s": stop.stopped_at, "left_state_1_s": left, "d1max_s": d1}),
    ));
    because(
        &mut out,
        if stopped >= left {
            format!("this partner stopped at {stopped:.2} s, after the robot had left state 1 ({left:.2} s)")
        } else {
            "some trial partner left state 1 after d_1^max".into()
        },
    );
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
            "the partner resumed, but the robot had passed the handover pose before the hand arrived (closest approach {:.3} m > 5 cm): the model plans the timing of a partner who did not stop",
            stop.closest
        ),
    );
    Ok(out)
}

/// 4.2.1.2: a partner who never resumes, without and with the force gate.
fn limitation_claims(
    exp: &Experiment,
    shows: &[(&'static str, Outcome)],
    hand_trials: &[HandoverStats],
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
    let gated_rate = |cond: &str| {
        hand_trials
            .iter()
            .find(|t| {
                t.condition == cond
                    && t.input
                        == Variant {
                            input: HandoverInput::Position,
                            gated: true,
                        }
            })
            .map_or(f64::NAN, |t| 100.0 * t.success)
    };
    out.push(claim(
        "beyond 4.2.1.2",
        "The paper's suggestion: verify with another sensor before moving on; with a wrist force gate the robot does not transport an empty gripper",
        format!(
            "gated, partner never resumes: {}, highest state {} (transport starts after state {}), waited at the handover pose until {:.2} s; gated trials: slow {:.0} %, stops early {:.0} %, stops midway {:.0} % success",
            taken(gated),
            gated.states.iter().max().map_or(0, |s| s + 1),
            exp.grasp_state + 1,
            gated.end_time,
            gated_rate("slow"),
            gated_rate("stops early"),
            gated_rate("stops midway")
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

fn mean_u(p: &Pouring, fill: f64) -> f64 {
    let us: Vec<f64> = p
        .demos
        .iter()
        .filter(|d| d.fill == fill)
        .map(|d| d.u0)
        .collect();
    us.iter().sum::<f64>() / us.len().max(1) as f64
}

fn trial<'a>(
    t: &'a [HandoverStats],
    cond: &str,
    input: HandoverInput,
) -> Option<&'a HandoverStats> {
    let v = Variant {
        input,
        gated: false,
    };
    t.iter().find(|s| s.condition == cond && s.input == v)
}

fn cell(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "-".into()
    }
}

/// Writes `report.md` and `report.json` under `out`; returns the terminal
/// table of the claims.
pub fn write(
    out: &Path,
    opts: &DemoOptions,
    claims: &[Claim],
    figures: &[(String, String)],
    pour_trials: &PourStats,
    hand_trials: &[HandoverStats],
) -> Result<String, CliError> {
    let md = markdown(opts, claims, figures, pour_trials, hand_trials);
    std::fs::write(out.join("report.md"), md)
        .map_err(|e| CliError::input(format!("report.md: {e}")))?;
    let json = report_json(opts, claims, figures, pour_trials, hand_trials);
    let text = serde_json::to_string_pretty(&json)
        .map_err(|e| CliError::input(format!("report.json: {e}")))?;
    std::fs::write(out.join("report.json"), text + "\n")
        .map_err(|e| CliError::input(format!("report.json: {e}")))?;
    Ok(console_summary(&out.join("report.md"), claims, hand_trials))
}

/// `report.md`: the claims, the trials and the figures.
fn markdown(
    opts: &DemoOptions,
    claims: &[Claim],
    figures: &[(String, String)],
    pour_trials: &PourStats,
    hand_trials: &[HandoverStats],
) -> String {
    let holds = claims.iter().filter(|c| c.holds).count();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# adhsmm demo: the experiments of Rozo et al. 2016, section 4\n"
    );
    let _ = writeln!(
        md,
        "Simulated WAM, scripted teachers and partners, seed {SEED}. Handover reproductions with the {} input; {} partners per condition, {} bottles.\n",
        opts.handover_input.name(),
        opts.trials,
        pour_trials.runs.len()
    );
    let _ = writeln!(
        md,
        "## The paper's claims ({holds} of {} hold)\n",
        claims.len()
    );
    let _ = writeln!(
        md,
        "| section | claim | measured | holds |\n|---|---|---|---|"
    );
    for c in claims {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            c.section,
            c.claim,
            if c.holds {
                c.measured.replace('|', "/")
            } else {
                format!("{}. *Why not:* {}", c.measured, c.why).replace('|', "/")
            },
            if c.holds { "yes" } else { "**no**" }
        );
    }
    let _ = writeln!(md, "\n## Trials over many partners (beyond the paper)\n");
    let _ = writeln!(
        md,
        "Success: the object passed (gripper within 5 cm of the partner's hand, which never moves toward the gripper) and reached the destination (within {:.0} cm). Times in s, distances in m; the same partners for every model.\n",
        100.0 * DELIVERED
    );
    let _ = writeln!(md, "| condition | model | success | handover (s) | closest mean / max (m) | partner waits (s) | left state 1 / d_1^max (s) | tracking RMS (m) | saturated steps | state went back (argmax) |\n|---|---|---|---|---|---|---|---|---|---|");
    for t in hand_trials {
        let _ = writeln!(
            md,
            "| {} | {} | {:.0} % | {} | {} / {} | {} | {} / {} | {} | {} | {} ({}) |",
            t.condition,
            t.input.name(),
            100.0 * t.success,
            cell(t.time_to_handover, 2),
            cell(t.closest_mean, 3),
            cell(t.closest_max, 3),
            cell(t.waiting, 2),
            cell(t.left_first, 2),
            cell(t.d1max, 2),
            cell(t.tracking, 4),
            cell(t.saturated, 1),
            t.backward,
            t.raw_backward
        );
    }
    let _ = writeln!(
        md,
        "\nPouring, {} bottles filled from 0.1 to 1.0: correlation of fill and movement duration {:.3}, least poured {:.1} %, largest q7 RMS {:.4} rad, {:.1} saturated steps on average.\n",
        pour_trials.runs.len(),
        pour_trials.correlation(),
        100.0 * pour_trials.min_poured(),
        pour_trials.max_rms(),
        pour_trials.saturated()
    );
    let _ = writeln!(md, "## Figures\n");
    for (path, caption) in figures {
        let _ = writeln!(md, "**{caption}**\n\n![{caption}]({path})\n");
    }
    md
}

/// `report.json`: what `report.md` says, with every claim's numbers.
fn report_json(
    opts: &DemoOptions,
    claims: &[Claim],
    figures: &[(String, String)],
    pour_trials: &PourStats,
    hand_trials: &[HandoverStats],
) -> Value {
    json!({
        "seed": SEED,
        "handover_input": opts.handover_input.name(),
        "trials": opts.trials,
        "claims": claims.iter().map(|c| json!({
            "section": c.section, "claim": c.claim, "measured": c.measured, "holds": c.holds,
            "why_not": if c.holds { Value::Null } else { json!(c.why) }, "numbers": c.numbers
        })).collect::<Vec<_>>(),
        "handover_trials": hand_trials.iter().map(HandoverStats::json).collect::<Vec<_>>(),
        "pouring_trials": pour_trials.json(),
        "figures": figures.iter().map(|(p, c)| json!({"file": p, "caption": c})).collect::<Vec<_>>(),
    })
}

/// The table `adhsmm demo` prints: each claim and the trial rates.
fn console_summary(report: &Path, claims: &[Claim], hand_trials: &[HandoverStats]) -> String {
    let holds = claims.iter().filter(|c| c.holds).count();
    let mut table = String::new();
    let _ = writeln!(
        table,
        "\nThe paper's claims, measured ({holds} of {} hold; details in {}):",
        claims.len(),
        report.display()
    );
    for c in claims {
        let _ = writeln!(
            table,
            "  [{}] {:<8} {}\n               {}",
            if c.holds { " ok " } else { "FAIL" },
            c.section,
            c.claim,
            c.measured
        );
        if !c.holds {
            let _ = writeln!(table, "               why not: {}", c.why);
        }
    }
    let _ = writeln!(
        table,
        "\nTrials (success rate per controller, {} partners each):\n  {:<14} {}",
        hand_trials.first().map_or(0, |t| t.n),
        "condition",
        ABLATION
            .iter()
            .map(Variant::name)
            .collect::<Vec<_>>()
            .join(" | ")
    );
    for cond in handover::CONDITIONS {
        let rates: Vec<String> = ABLATION
            .iter()
            .map(|v| {
                hand_trials
                    .iter()
                    .find(|t| t.condition == cond.name && t.input == *v)
                    .map_or("-".into(), |t| format!("{:.0} %", 100.0 * t.success))
            })
            .collect();
        let cells: Vec<String> = rates
            .iter()
            .zip(ABLATION.iter())
            .map(|(r, v)| format!("{r:>w$}", w = v.name().len()))
            .collect();
        let _ = writeln!(table, "  {:<14} {}", cond.name, cells.join(" | "));
    }
    table
}
