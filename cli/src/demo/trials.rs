//! Trials over many seeded partners and bottles (beyond the paper): every
//! handover condition with N partners, reproduced by the paper's ADHSMM,
//! the distance-speed variant and a plain HSMM on the same partners; the
//! pouring with N bottles filled from 0.1 to 1.0.

use super::handover::{reproduce_with, Condition, Experiment, HandoverInput, Outcome, CONDITIONS};
use super::pouring::{PourRep, Pouring};
use super::SEED;
use crate::CliError;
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

/// Controllers compared on the same partners.
pub const ABLATION: [Variant; 4] = [
    Variant::PAPER,
    Variant {
        input: HandoverInput::DistanceSpeed,
        gated: false,
    },
    Variant {
        input: HandoverInput::None,
        gated: false,
    },
    Variant {
        input: HandoverInput::Position,
        gated: true,
    },
];

/// A handover trial succeeds when the object passed (the gripper within
/// 5 cm of the hand) and reached the destination (within this, m).
pub const DELIVERED: f64 = 0.05;

/// The statistics of one condition and one model.
#[derive(Debug, Clone)]
pub struct HandoverStats {
    /// Condition name.
    pub condition: &'static str,
    /// Controller.
    pub input: Variant,
    /// Partners.
    pub n: usize,
    /// Share of partners whose object passed and reached the destination.
    pub success: f64,
    /// Mean time of the handover over the successes (s).
    pub time_to_handover: f64,
    /// Mean and largest closest approach (m).
    pub closest_mean: f64,
    /// Largest closest approach (m).
    pub closest_max: f64,
    /// Mean time the partner waited (s).
    pub waiting: f64,
    /// Mean time the robot left state 1 (s).
    pub left_first: f64,
    /// Mean `d_1^max` conditioned on the hand then (s).
    pub d1max: f64,
    /// Share of runs that left state 1 no later than `d_1^max` (+1 step).
    pub left_by_d1max: f64,
    /// Mean tracking RMS (m).
    pub tracking: f64,
    /// Mean saturated steps.
    pub saturated: f64,
    /// Steps where the followed state went back, over all runs (0 by conventions section 3).
    pub backward: usize,
    /// Steps where `argmax h` went back, over all runs.
    pub raw_backward: usize,
}

impl HandoverStats {
    fn from_runs(c: &Condition, input: Variant, runs: &[Outcome], dt: f64) -> Self {
        let n = runs.len().max(1) as f64;
        let ok: Vec<&Outcome> = runs
            .iter()
            .filter(|o| o.grasp.is_some() && o.end_error < DELIVERED)
            .collect();
        let mean = |v: &mut dyn Iterator<Item = f64>| {
            let (s, k) = v.fold((0.0, 0usize), |(s, k), x| (s + x, k + 1));
            if k > 0 {
                s / k as f64
            } else {
                f64::NAN
            }
        };
        let lefts: Vec<(f64, f64)> = runs.iter().filter_map(|o| o.left_first).collect();
        HandoverStats {
            condition: c.name,
            input,
            n: runs.len(),
            success: ok.len() as f64 / n,
            time_to_handover: mean(&mut ok.iter().filter_map(|o| o.grasp)),
            closest_mean: mean(&mut runs.iter().map(|o| o.closest)),
            closest_max: runs.iter().map(|o| o.closest).fold(0.0, f64::max),
            waiting: mean(&mut runs.iter().map(|o| o.waiting)),
            left_first: mean(&mut lefts.iter().map(|l| l.0)),
            d1max: mean(&mut lefts.iter().map(|l| l.1)),
            left_by_d1max: lefts.iter().filter(|l| l.0 <= l.1 + dt + 1e-9).count() as f64
                / lefts.len().max(1) as f64,
            tracking: mean(&mut runs.iter().map(|o| o.tracking_rms)),
            saturated: mean(&mut runs.iter().map(|o| o.saturated as f64)),
            backward: runs.iter().map(Outcome::backward_steps).sum(),
            raw_backward: runs.iter().map(Outcome::raw_backward_steps).sum(),
        }
    }

    /// The numbers as JSON (NaN as null).
    pub fn json(&self) -> Value {
        let f = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
        json!({
            "condition": self.condition, "model": self.input.name(), "partners": self.n,
            "success_rate": f(self.success), "time_to_handover_s": f(self.time_to_handover),
            "closest_approach_mean_m": f(self.closest_mean), "closest_approach_max_m": f(self.closest_max),
            "partner_waiting_s": f(self.waiting), "left_state_1_s": f(self.left_first),
            "d1max_s": f(self.d1max), "left_by_d1max_rate": f(self.left_by_d1max),
            "tracking_rms_m": f(self.tracking), "saturated_steps": f(self.saturated),
            "backward_steps": self.backward, "argmax_backward_steps": self.raw_backward,
        })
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

/// Runs `jobs` on two threads (the machine's cores), keeping their order.
fn parallel<T: Send, F: Fn(usize) -> Result<T, CliError> + Sync>(
    jobs: usize,
    f: F,
) -> Result<Vec<T>, CliError> {
    let half = jobs.div_ceil(2);
    let (a, b) = std::thread::scope(|s| {
        let first = s.spawn(|| (0..half).map(&f).collect::<Result<Vec<T>, _>>());
        let second = (half..jobs).map(&f).collect::<Result<Vec<T>, _>>();
        (first.join(), second)
    });
    let mut a = a.map_err(|_| CliError::input("a trial thread panicked"))??;
    a.extend(b?);
    Ok(a)
}

/// The seed of partner `n` of condition `c`: the same partners for every model.
pub fn partner_seed(c: usize, n: usize) -> u64 {
    SEED + 10_000 + 1_000 * c as u64 + n as u64
}

/// Every condition x model, `n` partners each.
pub fn handover(exp: &Experiment, n: usize) -> Result<Vec<HandoverStats>, CliError> {
    let dt = exp.position.fitted.model.dt();
    let jobs: Vec<(usize, usize, usize)> = (0..CONDITIONS.len())
        .flat_map(|c| (0..ABLATION.len()).flat_map(move |m| (0..n).map(move |p| (c, m, p))))
        .collect();
    let runs = parallel(jobs.len(), |j| {
        let (c, m, p) = jobs[j];
        let v = ABLATION[m];
        reproduce_with(exp, v.input, &CONDITIONS[c], partner_seed(c, p), v.gated)
    })?;
    let mut out = Vec::new();
    for (c, cond) in CONDITIONS.iter().enumerate() {
        for (m, input) in ABLATION.iter().enumerate() {
            let first = (c * ABLATION.len() + m) * n;
            out.push(HandoverStats::from_runs(
                cond,
                *input,
                &runs[first..first + n],
                dt,
            ));
        }
    }
    Ok(out)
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
