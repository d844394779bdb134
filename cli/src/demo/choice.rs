//! A handover with a choice (beyond the paper, its section 5: transitions
//! that depend on the partner): after the grasp the robot carries the
//! object to one of two places, and the partner shows which with their other
//! hand, pointing to one side ([`robot_sim::Choice`]). The model reads the
//! hand's 3-D position for its durations, as the paper's, and the pointing
//! hand's lateral offset for its transitions (`fit --transition-input`);
//! its topology is learned (`--topology full`). Trials compare it with the
//! same model under constant transitions.

use super::handover::{self, HandoverInput, Learned, Outcome};
use super::trials::{succeeded, wilson, DELIVERED};
use super::{create_dir, parallel, save_model, save_table, SEED};
use crate::CliError;
use csv_table::Table;
use gauss::Rng;
use hsmm::{FitOptions, Recording, Topology};
use nalgebra::Vector3;
use robot_sim::{Choice, HandoverDemonstrator, HumanSpec, Speed};
use serde_json::{json, Value};
use trajectory::Retriever;

/// States of the choice model: the approach and grasp shared, then each
/// branch's transport.
pub const STATES: usize = 13;
/// Demonstrations per place.
pub const PER_PLACE: usize = 6;
/// The duration prior of the choice models (as the handover's).
const DURATION_REGULARIZATION: f64 = 0.3;
/// Where a partner who changes their mind does, as a fraction of the way.
pub const SWITCH_AT: f64 = 0.4;

/// A place the object may go to: the side the partner shows for it, the
/// transport's via point and the destination (base frame, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Place {
    /// Name in tables.
    pub name: &'static str,
    /// The side shown for it (`1.0` or `-1.0`).
    pub side: f64,
    /// Via point of the transport.
    pub via: [f64; 3],
    /// Destination.
    pub destination: [f64; 3],
}

/// The two places: the handover's usual destination to the robot's left,
/// and one in front of it.
pub const PLACES: [Place; 2] = [
    Place {
        name: "left",
        side: 1.0,
        via: [0.5, 0.35, 0.15],
        destination: [0.3, 0.55, -0.15],
    },
    Place {
        name: "front",
        side: -1.0,
        via: [0.62, 0.05, 0.1],
        destination: [0.5, 0.1, -0.25],
    },
];

/// The place shown by `side`.
fn place(side: f64) -> &'static Place {
    if side > 0.0 {
        &PLACES[0]
    } else {
        &PLACES[1]
    }
}

/// The demonstrations and the two models of the choice.
pub struct ChoiceExperiment {
    /// The teacher (the paper's collaborator, showing a side).
    pub teacher: HandoverDemonstrator,
    /// Demonstrations: the place, file name, table `x,y,z,u0,u1,u2,p`.
    pub demos: Vec<(&'static Place, String, Table)>,
    /// Transitions that read the pointing hand.
    pub input: Learned,
    /// The same model under constant transitions.
    pub constant: Learned,
}

/// The teacher with a partner showing `side` (and changing their mind at
/// `switch_at`).
fn partner(teacher: &HandoverDemonstrator, side: f64, switch_at: Option<f64>) -> HumanSpec {
    HumanSpec {
        choice: Some(Choice { side, switch_at }),
        ..teacher.human
    }
}

/// Records [`PER_PLACE`] demonstrations per place (the three paces in
/// turn) and fits both models.
pub fn learn() -> Result<ChoiceExperiment, CliError> {
    let base = HandoverDemonstrator::default();
    let mut rng = Rng::new(SEED + 5);
    let mut demos = Vec::new();
    for p in &PLACES {
        for n in 0..PER_PLACE {
            let teacher = HandoverDemonstrator {
                human: partner(&base, p.side, None),
                ..base.clone()
            };
            let speed = Speed::ALL[n % 3];
            let rec = teacher.record_to(
                speed,
                &Vector3::from(p.via),
                &Vector3::from(p.destination),
                &mut rng,
            )?;
            demos.push((p, format!("{}_{}", p.name, n + 1), rec.demonstration));
        }
    }
    let data = demos
        .iter()
        .map(|(_, _, t)| Ok(Recording::from_table(t, &["u0", "u1", "u2", "p"])?))
        .collect::<Result<Vec<_>, CliError>>()?;
    let fit = |transitions: bool| -> Result<Learned, CliError> {
        let mut options = FitOptions::new(STATES, 2, base.record_dt)?
            .with_seed(SEED)
            .with_topology(Topology::Full)
            .with_duration_var_max(f64::MAX)?
            .with_regularization(1e-3, DURATION_REGULARIZATION, 5e-3)?;
        if transitions {
            // The durations read the hand (inputs 0-2), the transitions p.
            options = options.with_transition_inputs(vec![3], 3)?;
        }
        let rows: Vec<Recording> = if transitions {
            data.clone()
        } else {
            demos
                .iter()
                .map(|(_, _, t)| {
                    Ok(Recording::from_table(
                        &drop_column(t, "p")?,
                        &["u0", "u1", "u2"],
                    )?)
                })
                .collect::<Result<_, CliError>>()?
        };
        let fitted = adhsmm::fit::fit_recordings(&rows, &options)?;
        let hsmm = fitted.model.hsmm().clone();
        let retriever = Retriever::new(fitted.model.emissions(), 2, fitted.model.dt())?;
        Ok(Learned {
            input: HandoverInput::Position,
            fitted,
            hsmm,
            retriever,
        })
    };
    // Both fits at once, on the machine's cores.
    let mut fits = parallel(2, |j| fit(j == 0))?;
    let (Some(constant), Some(input)) = (fits.pop(), fits.pop()) else {
        return Err(CliError::input("the choice models were not fitted"));
    };
    Ok(ChoiceExperiment {
        input,
        constant,
        teacher: base,
        demos,
    })
}

/// `table` without its column `name`.
fn drop_column(table: &Table, name: &str) -> Result<Table, CliError> {
    let skip = table
        .column_index(name)
        .ok_or_else(|| CliError::input(format!("demonstration without a {name} column")))?;
    let header: Vec<String> = table
        .header
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != skip)
        .map(|(_, h)| h.clone())
        .collect();
    let mut out = Table::with_header(header);
    for r in &table.rows {
        out.push(
            r.iter()
                .enumerate()
                .filter(|(i, _)| *i != skip)
                .map(|(_, x)| *x)
                .collect(),
        )?;
    }
    Ok(out)
}

/// One reproduction of `model` with a partner (seed `seed`, medium pace)
/// showing `side`, changing their mind at `switch_at`; `end_error` is the
/// distance from the place they showed last.
pub fn reproduce(
    exp: &ChoiceExperiment,
    model: &Learned,
    side: f64,
    switch_at: Option<f64>,
    seed: u64,
) -> Result<Outcome, CliError> {
    let spec = partner(&exp.teacher, side, switch_at);
    let mut rng = Rng::new(seed);
    let mut world = exp.teacher.setup(&spec, Speed::Medium, &mut rng)?;
    let mut out = handover::reproduce(
        model.runner(),
        &mut world,
        HandoverInput::Position,
        &spec,
        None,
    )?;
    let shown = if switch_at.is_some() { -side } else { side };
    out.end_error =
        (Vector3::from(out.end_position) - Vector3::from(place(shown).destination)).norm();
    Ok(out)
}

/// A condition of the choice trials.
#[derive(Debug, Clone, Copy)]
pub struct ChoiceCondition {
    /// Name in tables.
    pub name: &'static str,
    /// The side shown first by partner `n` (alternating where both are).
    pub side: fn(usize) -> f64,
    /// Where the partner changes their mind.
    pub switch_at: Option<f64>,
}

/// Partners who show the left place, the front place, and who show one
/// then the other (half each way).
pub const CONDITIONS: [ChoiceCondition; 3] = [
    ChoiceCondition {
        name: "shows left",
        side: |_| 1.0,
        switch_at: None,
    },
    ChoiceCondition {
        name: "shows front",
        side: |_| -1.0,
        switch_at: None,
    },
    ChoiceCondition {
        name: "changes mind",
        side: |n| if n % 2 == 0 { 1.0 } else { -1.0 },
        switch_at: Some(SWITCH_AT),
    },
];

/// The statistics of one condition and one model.
#[derive(Debug, Clone)]
pub struct ChoiceStats {
    /// Condition name.
    pub condition: &'static str,
    /// Model name.
    pub model: &'static str,
    /// Partners.
    pub n: usize,
    /// Object taken and delivered to the place shown last.
    pub shown: usize,
    /// Object delivered to the other place.
    pub other: usize,
}

impl ChoiceStats {
    /// Share delivered to the place shown.
    pub fn rate(&self) -> f64 {
        self.shown as f64 / self.n.max(1) as f64
    }

    /// Its 95 % Wilson interval.
    pub fn ci95(&self) -> [f64; 2] {
        wilson(self.shown, self.n)
    }

    /// The numbers as JSON.
    pub fn json(&self) -> Value {
        json!({
            "condition": self.condition, "model": self.model, "partners": self.n,
            "delivered_to_shown_rate": self.rate(), "delivered_to_shown_ci95": self.ci95(),
            "delivered_to_other": self.other,
        })
    }
}

/// The seed of partner `n` of condition `c` (the same for both models).
fn partner_seed(c: usize, n: usize) -> u64 {
    SEED + 900_000 + 10_000 * c as u64 + n as u64
}

/// Every condition x model, `n` partners each.
pub fn trials(exp: &ChoiceExperiment, n: usize) -> Result<Vec<ChoiceStats>, CliError> {
    let models = [
        ("input-dependent transitions", &exp.input),
        ("constant transitions", &exp.constant),
    ];
    let per = models.len() * n;
    let runs = parallel(CONDITIONS.len() * per, |j| {
        let (c, m, p) = (j / per, j % per / n, j % n);
        let cond = &CONDITIONS[c];
        let side = (cond.side)(p);
        let o = reproduce(exp, models[m].1, side, cond.switch_at, partner_seed(c, p))?;
        let shown = if cond.switch_at.is_some() {
            -side
        } else {
            side
        };
        let other =
            (Vector3::from(o.end_position) - Vector3::from(place(-shown).destination)).norm();
        Ok((succeeded(&o), o.grasp.is_some() && other < DELIVERED))
    })?;
    let mut out = Vec::new();
    for (c, cond) in CONDITIONS.iter().enumerate() {
        for (m, (name, _)) in models.iter().enumerate() {
            let block = &runs[c * per + m * n..c * per + (m + 1) * n];
            out.push(ChoiceStats {
                condition: cond.name,
                model: name,
                n,
                shown: block.iter().filter(|r| r.0).count(),
                other: block.iter().filter(|r| r.1).count(),
            });
        }
    }
    Ok(out)
}

/// The choice experiment's results, for the report and the figure.
pub struct ChoiceResults {
    /// Demonstrations and models.
    pub exp: ChoiceExperiment,
    /// The showcase runs ([`showcase`]).
    pub shows: Vec<(&'static str, Outcome)>,
    /// The trials.
    pub trials: Vec<ChoiceStats>,
}

/// Learns the choice, runs its showcase and `n` partners per condition.
pub fn run(n: usize) -> Result<ChoiceResults, CliError> {
    let exp = learn()?;
    let shows = showcase(&exp)?;
    let trials = trials(&exp, n)?;
    Ok(ChoiceResults { exp, shows, trials })
}

/// The showcase runs: the input model with a partner showing each place.
pub fn showcase(exp: &ChoiceExperiment) -> Result<Vec<(&'static str, Outcome)>, CliError> {
    PLACES
        .iter()
        .enumerate()
        .map(|(n, p)| {
            let name = if p.side > 0.0 {
                "choice_left"
            } else {
                "choice_front"
            };
            Ok((
                name,
                reproduce(exp, &exp.input, p.side, None, SEED + 300 + n as u64)?,
            ))
        })
        .collect()
}

/// Writes the demonstrations (`<place>_<n>.csv`), both models
/// (`model.json`, `model_constant.json`) and the showcase runs under `dir`.
pub fn write(dir: &std::path::Path, c: &ChoiceResults) -> Result<(), CliError> {
    create_dir(dir)?;
    for (_, name, table) in &c.exp.demos {
        save_table(dir, &format!("{name}.csv"), table)?;
    }
    for (file, learned) in [
        ("model.json", &c.exp.input),
        ("model_constant.json", &c.exp.constant),
    ] {
        save_model(
            dir,
            file,
            &model_file::ModelFile::from_fitted(&learned.fitted),
        )?;
    }
    for (name, o) in &c.shows {
        save_table(dir, &format!("{name}.csv"), &handover::outcome_table(o)?)?;
    }
    Ok(())
}
