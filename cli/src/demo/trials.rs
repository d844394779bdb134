//! Trials over many seeded partners and bottles (beyond the paper): in each
//! setting, every handover condition with N partners for each of several
//! demonstration draws, reproduced by the compared controllers on the same
//! partners; the pouring with N bottles filled from 0.1 to 1.0.

use super::handover::{
    reproduce_with, Condition, Experiment, HandoverInput, Outcome, Setting, CONDITIONS,
};
use super::pouring::{PourRep, Pouring};
use super::{parallel, SEED};
use crate::CliError;
use robot_sim::Speed;
use serde_json::{json, Value};

/// A controller compared in the trials: a model's input and whether the
/// transport waits for the wrist to feel the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Variant {
    /// The duration input.
    pub input: HandoverInput,
    /// The force-torque gate (beyond the paper, 4.2.1.2's suggestion).
    pub gated: bool,
}

impl Variant {
    /// The paper's ADHSMM, ungated.
    pub const PAPER: Variant = Variant {
        input: HandoverInput::Position,
        gated: false,
    };
    /// The distance-speed variant.
    pub const DISTANCE_SPEED: Variant = Variant {
        input: HandoverInput::DistanceSpeed,
        gated: false,
    };
    /// The plain HSMM.
    pub const PLAIN: Variant = Variant {
        input: HandoverInput::None,
        gated: false,
    };

    /// Name in tables and legends.
    pub fn name(&self) -> String {
        let base = match self.input {
            HandoverInput::Position => "ADHSMM, 3-D hand (paper)",
            HandoverInput::DistanceSpeed => "ADHSMM, distance-speed",
            HandoverInput::None => "plain HSMM",
        };
        if self.gated {
            format!("{base} + F/T gate")
        } else {
            base.into()
        }
    }
}

/// The controllers compared in `setting`, on the same partners: in the
/// paper's, its ADHSMM against a plain HSMM; in the generalisation setting
/// also the distance-speed input. (The force gate is shown by the
/// showcase runs.)
pub fn variants(setting: Setting) -> &'static [Variant] {
    match setting {
        Setting::Paper => &[Variant::PAPER, Variant::PLAIN],
        Setting::Generalisation => &[Variant::PAPER, Variant::DISTANCE_SPEED, Variant::PLAIN],
    }
}

/// The conditions of the trials: [`CONDITIONS`] but the partner who never
/// resumes (whose every run is a failure by construction; the showcase
/// shows it).
pub fn trial_conditions() -> &'static [Condition] {
    &CONDITIONS[..5]
}

/// A handover trial succeeds when the object passed (the gripper within
/// 5 cm of the hand) and reached the destination (within this, m).
pub const DELIVERED: f64 = 0.05;

/// The 95 % Wilson score interval of `k` successes in `n` trials.
pub fn wilson(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (k, n) = (k as f64, n as f64);
    let z2 = 1.959_963_984_540_054_f64.powi(2);
    let p = k / n;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = (z2 * (p * (1.0 - p) / n + z2 / (4.0 * n * n))).sqrt() / (1.0 + z2 / n);
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// The statistics of one condition and one controller over every draw.
#[derive(Debug, Clone)]
pub struct HandoverStats {
    /// Where the partners come from.
    pub setting: Setting,
    /// Condition name.
    pub condition: &'static str,
    /// Controller.
    pub input: Variant,
    /// The demonstration seeds (one model per seed).
    pub seeds: Vec<u64>,
    /// Partners per draw.
    pub partners: usize,
    /// Runs over every draw.
    pub n: usize,
    /// Successes over every draw.
    pub successes: usize,
    /// Share of partners whose object passed and reached the destination.
    pub success: f64,
    /// The success rate of each draw, in the order of `seeds`.
    pub per_draw: Vec<f64>,
    /// Mean time of the handover over the successes (s).
    pub time_to_handover: f64,
    /// Mean closest approach (m).
    pub closest_mean: f64,
    /// Largest closest approach (m).
    pub closest_max: f64,
    /// Mean time the partner waited (s).
    pub waiting: f64,
    /// Mean time the robot left state 1 (s).
    pub left_first: f64,
    /// Mean `d_1^max` conditioned on the hand then (s).
    pub d1max: f64,
    /// Mean tracking RMS (m).
    pub tracking: f64,
    /// Mean saturated steps.
    pub saturated: f64,
    /// Steps where the followed state went back, over all runs (0 by conventions section 3).
    pub backward: usize,
    /// Steps where `argmax h` went back, over all runs.
    pub raw_backward: usize,
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, k) = v.fold((0.0, 0usize), |(s, k), x| (s + x, k + 1));
    if k > 0 {
        s / k as f64
    } else {
        f64::NAN
    }
}

/// The object passed and reached the destination.
pub fn succeeded(o: &Outcome) -> bool {
    o.grasp.is_some() && o.end_error < DELIVERED
}

impl HandoverStats {
    /// `draws[d]`: the runs of the draw of `seeds[d]`, one per partner.
    fn from_draws(
        setting: Setting,
        c: &Condition,
        input: Variant,
        seeds: &[u64],
        draws: &[&[Outcome]],
    ) -> Self {
        let runs: Vec<&Outcome> = draws.iter().flat_map(|d| d.iter()).collect();
        let ok: Vec<&Outcome> = runs.iter().copied().filter(|o| succeeded(o)).collect();
        let lefts: Vec<(f64, f64)> = runs.iter().filter_map(|o| o.left_first).collect();
        HandoverStats {
            setting,
            condition: c.name,
            input,
            seeds: seeds.to_vec(),
            partners: draws.first().map_or(0, |d| d.len()),
            n: runs.len(),
            successes: ok.len(),
            success: ok.len() as f64 / runs.len().max(1) as f64,
            per_draw: draws
                .iter()
                .map(|d| d.iter().filter(|o| succeeded(o)).count() as f64 / d.len().max(1) as f64)
                .collect(),
            time_to_handover: mean(ok.iter().filter_map(|o| o.grasp)),
            closest_mean: mean(runs.iter().map(|o| o.closest)),
            closest_max: runs.iter().map(|o| o.closest).fold(0.0, f64::max),
            waiting: mean(runs.iter().map(|o| o.waiting)),
            left_first: mean(lefts.iter().map(|l| l.0)),
            d1max: mean(lefts.iter().map(|l| l.1)),
            tracking: mean(runs.iter().map(|o| o.tracking_rms)),
            saturated: mean(runs.iter().map(|o| o.saturated as f64)),
            backward: runs.iter().map(|o| o.backward_steps()).sum(),
            raw_backward: runs.iter().map(|o| o.raw_backward_steps()).sum(),
        }
    }

    /// The 95 % Wilson interval of the success rate.
    pub fn success_ci95(&self) -> [f64; 2] {
        wilson(self.successes, self.n)
    }

    /// The numbers as JSON (NaN as null).
    pub fn json(&self) -> Value {
        let f = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
        json!({
            "setting": self.setting.name(), "condition": self.condition, "model": self.input.name(),
            "seeds": self.seeds, "partners_per_seed": self.partners, "runs": self.n,
            "success_rate": f(self.success), "success_ci95": self.success_ci95(),
            "success_rate_per_seed": self.per_draw,
            "time_to_handover_s": f(self.time_to_handover),
            "closest_approach_mean_m": f(self.closest_mean), "closest_approach_max_m": f(self.closest_max),
            "partner_waiting_s": f(self.waiting), "left_state_1_s": f(self.left_first),
            "d1max_s": f(self.d1max),
            "tracking_rms_m": f(self.tracking), "saturated_steps": f(self.saturated),
            "backward_steps": self.backward, "argmax_backward_steps": self.raw_backward,
        })
    }
}

/// The proactive test on pairs of runs: the same partner (and model) with
/// and without an early stop.
#[derive(Debug, Clone)]
pub struct ProactiveStats {
    /// Where the partners come from.
    pub setting: Setting,
    /// Controller.
    pub input: Variant,
    /// Pairs over every draw.
    pub n: usize,
    /// Pairs where state 1 lasted longer with the stop than without.
    pub longer: usize,
    /// Pairs where the stopped run left state 1 within one control period
    /// of `d_1^max` conditioned on the stopped hand.
    pub at_d1max: usize,
    /// Pairs where the stopped run was a success.
    pub completed: usize,
    /// Mean time in state 1 without the stop (s).
    pub first_without: f64,
    /// Mean time in state 1 with the stop (s).
    pub first_with: f64,
    /// Mean `d_1^max` conditioned on the stopped hand (s).
    pub d1max: f64,
    /// Pairs of each draw where all three held, in the order of the seeds.
    pub per_draw: Vec<f64>,
}

impl ProactiveStats {
    fn from_pairs(
        setting: Setting,
        input: Variant,
        draws: &[(&[Outcome], &[Outcome])],
        dt: f64,
    ) -> Self {
        let left = |o: &Outcome| o.left_first.map_or(f64::INFINITY, |l| l.0);
        let at_max = |o: &Outcome| {
            o.left_first
                .is_some_and(|(t, d)| (t - d).abs() <= dt + 1e-9)
        };
        let good = |plain: &Outcome, stop: &Outcome| {
            left(stop) > left(plain) && at_max(stop) && succeeded(stop)
        };
        let pairs: Vec<(&Outcome, &Outcome)> = draws
            .iter()
            .flat_map(|(a, b)| a.iter().zip(b.iter()))
            .collect();
        ProactiveStats {
            setting,
            input,
            n: pairs.len(),
            longer: pairs.iter().filter(|(a, b)| left(b) > left(a)).count(),
            at_d1max: pairs.iter().filter(|(_, b)| at_max(b)).count(),
            completed: pairs.iter().filter(|(_, b)| succeeded(b)).count(),
            first_without: mean(pairs.iter().filter_map(|(a, _)| a.left_first.map(|l| l.0))),
            first_with: mean(pairs.iter().filter_map(|(_, b)| b.left_first.map(|l| l.0))),
            d1max: mean(pairs.iter().filter_map(|(_, b)| b.left_first.map(|l| l.1))),
            per_draw: draws
                .iter()
                .map(|(a, b)| {
                    a.iter().zip(b.iter()).filter(|(a, b)| good(a, b)).count() as f64
                        / a.len().max(1) as f64
                })
                .collect(),
        }
    }

    /// The numbers as JSON (NaN as null).
    pub fn json(&self) -> Value {
        let f = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
        json!({
            "setting": self.setting.name(), "model": self.input.name(), "pairs": self.n,
            "state_1_longer_with_stop": self.longer, "left_state_1_at_d1max": self.at_d1max,
            "completed_with_stop": self.completed,
            "state_1_without_stop_s": f(self.first_without), "state_1_with_stop_s": f(self.first_with),
            "d1max_stopped_hand_s": f(self.d1max), "all_three_per_seed": self.per_draw,
        })
    }
}

/// Every trial of one setting.
#[derive(Debug, Clone)]
pub struct SettingTrials {
    /// Where the partners come from.
    pub setting: Setting,
    /// Condition x controller.
    pub stats: Vec<HandoverStats>,
    /// The proactive test per controller.
    pub proactive: Vec<ProactiveStats>,
}

impl SettingTrials {
    /// The statistics of `condition` with `variant`.
    pub fn get(&self, condition: &str, variant: Variant) -> Option<&HandoverStats> {
        self.stats
            .iter()
            .find(|s| s.condition == condition && s.input == variant)
    }
}

/// The statistics of the pouring trials.
#[derive(Debug, Clone)]
pub struct PourStats {
    /// Fill level, movement duration (s), poured fraction, q7 RMS (rad),
    /// saturated steps of every bottle.
    pub runs: Vec<(f64, f64, f64, f64, usize)>,
}

impl PourStats {
    /// Pearson correlation of fill level and movement duration.
    pub fn correlation(&self) -> f64 {
        let n = self.runs.len() as f64;
        let (mx, my) = self
            .runs
            .iter()
            .fold((0.0, 0.0), |(a, b), r| (a + r.0 / n, b + r.1 / n));
        let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
        for r in &self.runs {
            sxy += (r.0 - mx) * (r.1 - my);
            sxx += (r.0 - mx).powi(2);
            syy += (r.1 - my).powi(2);
        }
        if sxx > 0.0 && syy > 0.0 {
            sxy / (sxx * syy).sqrt()
        } else {
            0.0
        }
    }

    /// The smallest poured fraction.
    pub fn min_poured(&self) -> f64 {
        self.runs.iter().map(|r| r.2).fold(f64::INFINITY, f64::min)
    }

    /// The largest q7 RMS (rad).
    pub fn max_rms(&self) -> f64 {
        self.runs.iter().map(|r| r.3).fold(0.0, f64::max)
    }

    /// Mean saturated steps.
    pub fn saturated(&self) -> f64 {
        self.runs.iter().map(|r| r.4 as f64).sum::<f64>() / self.runs.len().max(1) as f64
    }

    /// The numbers as JSON.
    pub fn json(&self) -> Value {
        json!({
            "bottles": self.runs.len(),
            "fill_duration_correlation": self.correlation(),
            "min_poured_fraction": self.min_poured(),
            "max_q7_rms_rad": self.max_rms(),
            "mean_saturated_steps": self.saturated(),
            "runs": self.runs.iter().map(|r| json!({
                "fill": r.0, "duration_s": r.1, "poured_fraction": r.2, "q7_rms_rad": r.3, "saturated_steps": r.4
            })).collect::<Vec<_>>(),
        })
    }
}

/// The seed of partner `n` of `speed` in the trials of draw `draw`: every
/// controller, and every condition at that speed (with or without a stop),
/// meets the same partner.
pub fn partner_seed(draw: usize, speed: Speed, n: usize) -> u64 {
    SEED + 100_000 * (draw as u64 + 1) + 10_000 * speed as u64 + n as u64
}

/// The trials of the draws `exps` (one setting): every condition x
/// controller, `n` partners per draw.
pub fn handover(exps: &[&Experiment], n: usize) -> Result<SettingTrials, CliError> {
    let first = exps
        .first()
        .ok_or_else(|| CliError::input("trials without demonstrations"))?;
    let setting = first.setting;
    let dt = first.paper().fitted.model.dt();
    let conds = trial_conditions();
    let vars = variants(setting);
    let per_draw = conds.len() * vars.len() * n;
    let runs = parallel(exps.len() * per_draw, |j| {
        let (d, rest) = (j / per_draw, j % per_draw);
        let (c, m, p) = (rest / (vars.len() * n), rest / n % vars.len(), rest % n);
        let (v, cond) = (vars[m], &conds[c]);
        reproduce_with(
            exps[d],
            v.input,
            cond,
            partner_seed(d, cond.speed, p),
            v.gated,
        )
    })?;
    let block = |d: usize, c: usize, m: usize| {
        let at = d * per_draw + (c * vars.len() + m) * n;
        &runs[at..at + n]
    };
    let seeds: Vec<u64> = exps.iter().map(|e| e.seed).collect();
    let mut stats = Vec::new();
    for (c, cond) in conds.iter().enumerate() {
        for (m, v) in vars.iter().enumerate() {
            let draws: Vec<&[Outcome]> = (0..exps.len()).map(|d| block(d, c, m)).collect();
            stats.push(HandoverStats::from_draws(setting, cond, *v, &seeds, &draws));
        }
    }
    let index = |name: &str| conds.iter().position(|c| c.name == name);
    let mut proactive = Vec::new();
    if let (Some(plain), Some(stop)) = (index("medium"), index("stops early")) {
        for (m, v) in vars.iter().enumerate() {
            let pairs: Vec<(&[Outcome], &[Outcome])> = (0..exps.len())
                .map(|d| (block(d, plain, m), block(d, stop, m)))
                .collect();
            proactive.push(ProactiveStats::from_pairs(setting, *v, &pairs, dt));
        }
    }
    Ok(SettingTrials {
        setting,
        stats,
        proactive,
    })
}

/// `n` bottles filled evenly from 0.1 to 1.0.
pub fn pouring(p: &Pouring, n: usize) -> Result<PourStats, CliError> {
    let dt = p.fitted.model.dt();
    let reps: Vec<PourRep> = parallel(n, |k| {
        let fill = if n > 1 {
            0.1 + 0.9 * k as f64 / (n - 1) as f64
        } else {
            0.55
        };
        p.reproduce(fill, SEED + 20_000 + k as u64)
    })?;
    Ok(PourStats {
        runs: reps
            .iter()
            .map(|r| {
                (
                    r.fill,
                    r.states.len() as f64 * dt,
                    r.poured_fraction(),
                    r.rms,
                    r.saturated,
                )
            })
            .collect(),
    })
}
