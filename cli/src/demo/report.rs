//! The claims of sections 4.1.1 and 4.2.1 beside what was measured, written
//! as `report.md` (figures inline), `report.json`, and a terminal table.

use super::choice::ChoiceStats;
use super::handover::{self, Condition, Experiment, HandoverInput, Outcome, Setting};
use super::places::PlacesResults;
use super::pouring::{PourRep, Pouring, EMPTY, FULL};
use super::trials::{self, PourStats, SettingTrials, Variant, DELIVERED};
use super::{DemoOptions, Draw, SEED};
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
    /// The verdict: it holds on the default draw and on at least four
    /// fifths of the draws ([`needed`]).
    pub holds: bool,
    /// Whether it holds on the default draw (the figures').
    pub holds_on_default: bool,
    /// Draws on which it holds.
    pub draws_held: usize,
    /// Draws.
    pub draws: usize,
    /// The numbers, for `report.json`.
    pub numbers: Value,
    /// Why it does not hold (shown only then).
    pub why: String,
}

/// A partner at medium pace who stops early, resuming or not.
const fn stops_early(resumes: bool) -> Condition {
    Condition {
        name: if resumes {
            "stops early"
        } else {
            "never resumes"
        },
        speed: Speed::Medium,
        stop: Some(Stop {
            at: handover::EARLY_STOP,
            resumes,
        }),
    }
}

/// The showcase reproductions (Fig. 5C, 6, 7): name, condition, gated, and
/// the partner's seed offset (the same partner for the runs that compare
/// a stop with no stop, and the gate with no gate).
const SHOWCASE: [(&str, Condition, bool, u64); 6] = [
    (
        "reactive_slow",
        Condition {
            name: "slow",
            speed: Speed::Low,
            stop: None,
        },
        false,
        0,
    ),
    (
        "reactive_fast",
        Condition {
            name: "fast",
            speed: Speed::Fast,
            stop: None,
        },
        false,
        1,
    ),
    ("proactive_stop", stops_early(true), false, 2),
    (
        "proactive_no_stop",
        Condition {
            name: "medium",
            speed: Speed::Medium,
            stop: None,
        },
        false,
        2,
    ),
    ("never_resumes", stops_early(false), false, 3),
    ("never_resumes_gated", stops_early(false), true, 3),
];

/// Runs the showcase reproductions with `input`.
pub fn handover_showcase(
    exp: &Experiment,
    input: HandoverInput,
) -> Result<Vec<(&'static str, Outcome)>, CliError> {
    let mut out = Vec::new();
    for (name, c, gated, partner) in &SHOWCASE {
        let seed = SEED + 200 + partner;
        out.push((
            *name,
            handover::reproduce_with(exp, input, c, seed, *gated)?,
        ));
    }
    Ok(out)
}

/// Draws a claim must hold on, of `draws`: four fifths, rounded up.
pub fn needed(draws: usize) -> usize {
    (4 * draws).div_ceil(5)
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
        holds_on_default: holds,
        draws_held: usize::from(holds),
        draws: 1,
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

/// Every claim of 4.1.1 and 4.2.1, measured on every draw of the paper's
/// setting: the numbers are the default draw's, the verdict says on how many
/// draws it holds.
pub fn claims(
    draws: &[Draw],
    pour_trials: &PourStats,
    hand_trials: &[SettingTrials],
) -> Result<Vec<Claim>, CliError> {
    let paper = hand_trials
        .iter()
        .find(|t| t.setting == Setting::Paper)
        .ok_or_else(|| CliError::input("no trials in the paper's setting"))?;
    let per_draw = draws
        .iter()
        .enumerate()
        .map(|(d, draw)| draw_claims(draw, d, pour_trials, paper))
        .collect::<Result<Vec<_>, _>>()?;
    let mut out = per_draw
        .first()
        .cloned()
        .ok_or_else(|| CliError::input("claims without a draw"))?;
    for (i, c) in out.iter_mut().enumerate() {
        c.draws = draws.len();
        c.draws_held = per_draw.iter().filter(|cs| cs[i].holds).count();
        c.holds_on_default = c.holds;
        c.holds = c.holds && c.draws_held >= needed(draws.len());
        if c.holds_on_default && !c.holds {
            c.why = format!(
                "it holds on the default draw but only on {} of {} draws",
                c.draws_held, c.draws
            );
        }
    }
    Ok(out)
}

/// The claims measured on draw `d`.
fn draw_claims(
    draw: &Draw,
    d: usize,
    pour_trials: &PourStats,
    paper: &SettingTrials,
) -> Result<Vec<Claim>, CliError> {
    let (pour, reps, exp, shows) = (&draw.pour, &draw.pour_reps, &draw.exp, &draw.shows);
    let mut out = pouring_model_claims(pour)?;
    out.extend(pouring_reproduction_claims(pour, reps, pour_trials));
    let (slow, fast) = match (show(shows, "reactive_slow"), show(shows, "reactive_fast")) {
        (Some(a), Some(b)) => (a, b),
        _ => return Err(CliError::input("the reactive reproductions are missing")),
    };
    out.extend(reactive_regeneration_claims(exp, slow, fast, paper));
    out.extend(reactive_sequence_claims(exp, slow, fast));
    out.extend(proactive_stop_claims(exp, shows, paper, d)?);
    out.extend(limitation_claims(exp, shows)?);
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
fn reactive_sequence_claims(exp: &Experiment, slow: &Outcome, fast: &Outcome) -> Vec<Claim> {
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
fn proactive_stop_claims(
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
fn limitation_claims(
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

fn mean_u(p: &Pouring, fill: f64) -> f64 {
    let us: Vec<f64> = p
        .demos
        .iter()
        .filter(|d| d.fill == fill)
        .map(|d| d.u0)
        .collect();
    us.iter().sum::<f64>() / us.len().max(1) as f64
}

fn cell(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "-".into()
    }
}

/// The experiments beyond the paper, for the report.
#[derive(Clone, Copy)]
pub struct Beyond<'a> {
    /// The handover with a choice.
    pub choice: &'a [ChoiceStats],
    /// The partners at other places.
    pub places: &'a PlacesResults,
}

/// Writes `report.md` and `report.json` under `out`; returns the terminal
/// table of the claims.
pub fn write(
    out: &Path,
    opts: &DemoOptions,
    claims: &[Claim],
    figures: &[(String, String)],
    pour_trials: &PourStats,
    hand_trials: &[SettingTrials],
    beyond: Beyond<'_>,
) -> Result<String, CliError> {
    let Beyond { choice, places } = beyond;
    let mut md = markdown(opts, claims, figures, pour_trials, hand_trials);
    // The sections beyond the paper go before the figures.
    let at = md.find("\n## Figures").unwrap_or(md.len());
    md.insert_str(at, &(choice_markdown(choice) + &places.markdown()));
    std::fs::write(out.join("report.md"), md)
        .map_err(|e| CliError::input(format!("report.md: {e}")))?;
    let mut json = report_json(opts, claims, figures, pour_trials, hand_trials);
    json["choice_trials"] = Value::Array(choice.iter().map(ChoiceStats::json).collect());
    json["place_trials"] = places.json();
    let text = serde_json::to_string_pretty(&json)
        .map_err(|e| CliError::input(format!("report.json: {e}")))?;
    std::fs::write(out.join("report.json"), text + "\n")
        .map_err(|e| CliError::input(format!("report.json: {e}")))?;
    let mut table = console_summary(&out.join("report.md"), claims, hand_trials);
    let _ = writeln!(
        table,
        "\nA handover with a choice (beyond the paper), delivered to the place shown [95 % CI]:"
    );
    for c in choice {
        let [lo, hi] = c.ci95();
        let _ = writeln!(
            table,
            "  {:<14} {:<28} {:.0} % [{:.0}, {:.0}]",
            c.condition,
            c.model,
            100.0 * c.rate(),
            100.0 * lo,
            100.0 * hi
        );
    }
    table.push_str(&places.console());
    Ok(table)
}

/// `report.md`'s section on the handover with a choice.
fn choice_markdown(choice: &[ChoiceStats]) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## A handover with a choice (beyond the paper, its section 5)\n"
    );
    let _ = writeln!(
        md,
        "After the grasp the robot carries the object to the left or to the front; the partner (medium pace) shows which by pointing to one side with the other hand. {} demonstrations per place; a model of {} states, learned topology, durations on the 3-D hand; its transitions read the pointing hand (`fit --transition-input`), against the same model with constant transitions. A partner who changes their mind does so {:.0} % of the way to the handover. Success: the object taken and delivered within {:.0} cm of the place shown last.\n",
        super::choice::PER_PLACE,
        super::choice::STATES,
        100.0 * super::choice::SWITCH_AT,
        100.0 * DELIVERED
    );
    let _ = writeln!(
        md,
        "| condition | model | delivered where shown [95 % CI] | delivered to the other place |\n|---|---|---|---|"
    );
    for c in choice {
        let [lo, hi] = c.ci95();
        let _ = writeln!(
            md,
            "| {} | {} | {:.0} % [{:.0}, {:.0}] of {} | {} |",
            c.condition,
            c.model,
            100.0 * c.rate(),
            100.0 * lo,
            100.0 * hi,
            c.n,
            c.other
        );
    }
    md
}

/// Where the demo departs from the paper, and why (`report.md`).
pub const DEPARTURES: [(&str, &str); 11] = [
    (
        "The online controller",
        "the paper does not say how the reference is recomputed online; ours filters every 0.04 s, predicts the states ahead without observations, retrieves 10 past and 50 predicted steps (receding horizon) and applies the LQR gain of that window (the `online` crate)",
    ),
    (
        "The followed state",
        "in a left-right model the robot follows `max(s_{t-1}, argmax h_t)`, so its reference never returns to an earlier state when a new input re-shapes the durations (conventions, section 3); the paper follows `h_t`",
    ),
    (
        "The input of a duration",
        "a visit's duration sample pairs the input at the visit's last step with its length, the input the forward variable conditions a duration ending at that step on, in the learning's E-step and M-step as online; the paper says the hand position \"recorded while the system is in state i\"",
    ),
    (
        "The duration models of the handover",
        "K^D = 2 is asked of the fit, as in the paper, under a prior of 0.3 of the pooled variance of `[u, ln d]` (the fit's default is 0.01): with twelve visits per state for 29 parameters, the default prior lets the regression on the hand swing with a few cm of it; under this prior EM keeps one component where the visits do not support two",
    ),
    (
        "The partners",
        "scripted people: minimum-jerk reaches at three paces (3.0, 2.0, 1.2 s, 8 % jitter), one start place (2 cm) in the paper's setting; in the generalisation setting (ours) starts spread by 25 cm, early or late peak speeds and pauses",
    ),
    (
        "The handover teacher",
        "moves the gripper toward the hand as it saw it 0.35 s before (a reaction time), at the partner's pace with a lag of 0.15 s, and closes it once the object is between the fingers, within 2 cm of the hand (in kinesthetic teaching the gripper is brought onto the object); in a reproduction the object passes as soon as the gripper is within the partner's 5 cm. The reaction time is what lets the hand's position at the end of a visit carry the pace: without it the gripper follows the hand's progress, and every pace ends a visit with the hand at the same place",
    ),
    (
        "The partner who stops",
        "stops a tenth of the way and resumes once the gripper has moved 2.5 cm toward the hand (a rule of the simulated person); the paper's collaborator resumed when they understood the robot's intent",
    ),
    (
        "Success",
        "the object passes only when the gripper comes within 5 cm of the hand, which never moves toward the gripper, and must reach the destination within 5 cm; the paper reports no rates",
    ),
    (
        "The pouring teacher",
        "rests 0.6 s before the movement and 0.2 s after it, so the six states are the rest, the rotation, the pour and the rotation back, as the paper numbers them",
    ),
    (
        "The trials and the draws",
        "rates over several demonstration draws and many partners, with Wilson intervals, the force-gate variant (the paper's suggestion in 4.2.1.2) and the handover with a choice (its section 5) are ours",
    ),
    (
        "Partners at other places",
        "the task-parameterised handover (its section 5's future work; TP-GMM, Calinon 2016) is ours: the places, the partner's frame as motion capture sees it at the start (or following the hand), the TP-ADHSMM's durations on the hand seen from that frame, the trial partners and the failure classes",
    ),
];

/// A trial row's success rate with its 95 % interval: `85 % [78, 90]`.
fn rate_ci(t: &trials::HandoverStats) -> String {
    let [lo, hi] = t.success_ci95();
    format!(
        "{:.0} % [{:.0}, {:.0}]",
        100.0 * t.success,
        100.0 * lo,
        100.0 * hi
    )
}

/// The title of a setting's section.
fn setting_title(s: Setting) -> &'static str {
    match s {
        Setting::Paper => "the paper's setting (one collaborator at one place, three paces)",
        Setting::Generalisation => {
            "generalisation (beyond the paper: starts spread by 25 cm, own speed profiles, pauses)"
        }
    }
}

/// `report.md`: the claims, the trials and the figures.
fn markdown(
    opts: &DemoOptions,
    claims: &[Claim],
    figures: &[(String, String)],
    pour_trials: &PourStats,
    hand_trials: &[SettingTrials],
) -> String {
    let holds = claims.iter().filter(|c| c.holds).count();
    let draws = claims.first().map_or(0, |c| c.draws);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# adhsmm demo: the experiments of Rozo et al. 2016, section 4\n"
    );
    let _ = writeln!(
        md,
        "Simulated WAM, scripted teachers and partners, seed {SEED}. {draws} demonstration draws per setting; the numbers of a claim are the default draw's (the figures'), its verdict needs the default draw and {} of {draws} draws. Handover reproductions with the {} input; {} partners per condition and draw, {} bottles.\n",
        needed(draws),
        opts.handover_input.name(),
        opts.trials,
        pour_trials.runs.len()
    );
    let _ = writeln!(
        md,
        "## The paper's claims, in the paper's setting ({holds} of {} hold)\n",
        claims.len()
    );
    let _ = writeln!(
        md,
        "| section | claim | measured (default draw) | draws | holds |\n|---|---|---|---|---|"
    );
    for c in claims {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} of {} | {} |",
            c.section,
            c.claim,
            if c.holds {
                c.measured.replace('|', "/")
            } else {
                format!("{}. *Why not:* {}", c.measured, c.why).replace('|', "/")
            },
            c.draws_held,
            c.draws,
            if c.holds { "yes" } else { "**no**" }
        );
    }
    for st in hand_trials {
        let _ = writeln!(md, "\n## Handover trials: {}\n", setting_title(st.setting));
        let _ = writeln!(
            md,
            "Success: the object passed (gripper within 5 cm of the partner's hand, which never moves toward the gripper) and reached the destination (within {:.0} cm); 95 % Wilson intervals over every draw. Times in s, distances in m; the same partners for every controller.\n",
            100.0 * DELIVERED
        );
        let _ = writeln!(md, "| condition | model | success [95 % CI] | per draw | handover (s) | closest mean / max (m) | partner waits (s) | left state 1 / d_1^max (s) | tracking RMS (m) | state went back (argmax) |\n|---|---|---|---|---|---|---|---|---|---|");
        for t in &st.stats {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} / {} | {} | {} / {} | {} | {} ({}) |",
                t.condition,
                t.input.name(),
                rate_ci(t),
                t.per_draw
                    .iter()
                    .map(|r| format!("{:.0}", 100.0 * r))
                    .collect::<Vec<_>>()
                    .join(" / "),
                cell(t.time_to_handover, 2),
                cell(t.closest_mean, 3),
                cell(t.closest_max, 3),
                cell(t.waiting, 2),
                cell(t.left_first, 2),
                cell(t.d1max, 2),
                cell(t.tracking, 4),
                t.backward,
                t.raw_backward
            );
        }
        let _ = writeln!(md, "\nThe proactive test: each partner who stops early against the same partner without the stop.\n\n| model | pairs | state 1 longer with the stop | left at d_1^max | completed | state 1 without / with the stop (s) | d_1^max (s) |\n|---|---|---|---|---|---|---|");
        for p in &st.proactive {
            let pc = |k: usize| format!("{:.0} %", 100.0 * k as f64 / p.n.max(1) as f64);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} / {} | {} |",
                p.input.name(),
                p.n,
                pc(p.longer),
                pc(p.at_d1max),
                pc(p.completed),
                cell(p.first_without, 2),
                cell(p.first_with, 2),
                cell(p.d1max, 2)
            );
        }
    }
    let _ = writeln!(
        md,
        "\nPouring, {} bottles filled from 0.1 to 1.0 (default draw): correlation of fill and movement duration {:.3}, least poured {:.1} %, largest q7 RMS {:.4} rad, {:.1} saturated steps on average.\n",
        pour_trials.runs.len(),
        pour_trials.correlation(),
        100.0 * pour_trials.min_poured(),
        pour_trials.max_rms(),
        pour_trials.saturated()
    );
    let _ = writeln!(md, "## Where this departs from the paper\n");
    for (what, how) in DEPARTURES {
        let _ = writeln!(md, "- **{what}**: {how}.");
    }
    let _ = writeln!(md, "\n## Figures\n");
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
    hand_trials: &[SettingTrials],
) -> Value {
    json!({
        "seed": SEED,
        "draw_seeds": hand_trials.first().and_then(|t| t.stats.first()).map(|s| s.seeds.clone()),
        "handover_input": opts.handover_input.name(),
        "trials": opts.trials,
        "claims": claims.iter().map(|c| json!({
            "section": c.section, "claim": c.claim, "measured": c.measured, "holds": c.holds,
            "holds_on_default_seed": c.holds_on_default, "draws_held": c.draws_held, "draws": c.draws,
            "why_not": if c.holds { Value::Null } else { json!(c.why) }, "numbers": c.numbers
        })).collect::<Vec<_>>(),
        "handover_trials": hand_trials.iter().flat_map(|t| t.stats.iter().map(trials::HandoverStats::json)).collect::<Vec<_>>(),
        "proactive_test": hand_trials.iter().flat_map(|t| t.proactive.iter().map(trials::ProactiveStats::json)).collect::<Vec<_>>(),
        "departures": DEPARTURES.iter().map(|(w, h)| json!({"what": w, "how": h})).collect::<Vec<_>>(),
        "pouring_trials": pour_trials.json(),
        "figures": figures.iter().map(|(p, c)| json!({"file": p, "caption": c})).collect::<Vec<_>>(),
    })
}

/// The table `adhsmm demo` prints: each claim and the trial rates.
fn console_summary(report: &Path, claims: &[Claim], hand_trials: &[SettingTrials]) -> String {
    let holds = claims.iter().filter(|c| c.holds).count();
    let mut table = String::new();
    let _ = writeln!(
        table,
        "\nThe paper's claims in its setting, measured ({holds} of {} hold; details in {}):",
        claims.len(),
        report.display()
    );
    for c in claims {
        let _ = writeln!(
            table,
            "  [{}] {:<8} {} ({} of {} draws)\n               {}",
            if c.holds { " ok " } else { "FAIL" },
            c.section,
            c.claim,
            c.draws_held,
            c.draws,
            c.measured
        );
        if !c.holds {
            let _ = writeln!(table, "               why not: {}", c.why);
        }
    }
    for st in hand_trials {
        let vars = trials::variants(st.setting);
        let first = st.stats.first();
        let _ = writeln!(
            table,
            "\nTrials, {} ({} draws x {} partners, success [95 % CI]):\n  {:<14} {}",
            setting_title(st.setting),
            first.map_or(0, |t| t.seeds.len()),
            first.map_or(0, |t| t.partners),
            "condition",
            vars.iter()
                .map(Variant::name)
                .collect::<Vec<_>>()
                .join(" | ")
        );
        for cond in trials::trial_conditions() {
            let cells: Vec<String> = vars
                .iter()
                .map(|v| {
                    let r = st.get(cond.name, *v).map_or("-".into(), rate_ci);
                    format!("{r:>w$}", w = v.name().len())
                })
                .collect();
            let _ = writeln!(table, "  {:<14} {}", cond.name, cells.join(" | "));
        }
    }
    table
}
