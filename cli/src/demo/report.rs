//! The claims of sections 4.1.1 and 4.2.1 beside what was measured, written
//! as `report.md` (figures inline), `report.json`, and a terminal table.
//! The claims of the pouring are measured in `report/pouring_claims.rs`,
//! those of the handover in `report/handover_claims.rs`.

use super::choice::ChoiceStats;
use super::handover::{self, Condition, Experiment, HandoverInput, Outcome, Setting};
use super::places::PlacesResults;
use super::trials::{self, PourStats, SettingTrials, Variant, DELIVERED};
use super::{DemoOptions, Draw, SEED};
use crate::CliError;
use robot_sim::{Speed, Stop};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::Path;

mod handover_claims;
mod pouring_claims;
use handover_claims::{
    limitation_claims, proactive_stop_claims, reactive_regeneration_claims,
    reactive_sequence_claims,
};
use pouring_claims::{pouring_model_claims, pouring_reproduction_claims};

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

/// The claims table of `report.md`.
fn claims_table(md: &mut String, claims: &[Claim]) {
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
}

/// The section of `report.md` on one setting's handover trials: every
/// condition and model, then the proactive test.
fn handover_trials_section(md: &mut String, st: &SettingTrials) {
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
    claims_table(&mut md, claims);
    for st in hand_trials {
        handover_trials_section(&mut md, st);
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
