//! The handover and transport experiment (section 4.2, Fig. 5-7): every
//! 0.04 s the partner's hand seen by motion capture is the input of the
//! library's [`OnlineController`] (forward variable, predicted states,
//! receding-horizon retrieval, the LQR of eq. 21-22), whose command drives
//! the arm in task space at 500 Hz.
//!
//! [`OnlineController`]: online::OnlineController

use super::{create_dir, save_model, save_table, within_95, SEED};
use crate::CliError;
use csv_table::Table;
use duration::DurationKind;
use gauss::{Gaussian, Rng};
use hsmm::{Adhsmm, FitOptions, Fitted, Recording};
use model_file::ModelFile;
use nalgebra::Vector3;
use robot_sim::{HandoverDemonstrator, HumanSpec, Speed, Stop};
use std::path::Path;
use trajectory::Retriever;

mod reproduction;
pub(crate) use reproduction::{follow_hand, reproduce, Runner};
pub use reproduction::{outcome_table, reproduce_with, Outcome};

/// The duration prior of the handover models (the fit's
/// `duration_regularization`, default 0.01): each state's twelve visits
/// fit a 2-component GMM over `[u (3-D), ln d]` of 29 parameters, and with
/// the default prior the regression on the hand's position swings with a
/// few cm of the hand: over 5 draws, partners who stop early succeed for
/// 73 % and two claims fail (the proactive wait, the later states' small
/// dependence on the hand); under 0.3 of the pooled variance 95 %, and
/// every claim holds, measured by `adhsmm demo` (docs/demo.md).
const DURATION_REGULARIZATION: f64 = 0.3;
/// States K of the handover model (the paper's 9).
pub const STATES: usize = 9;
/// Where an early stop happens: a tenth of the way, while the robot is
/// still in state 1 (Fig. 7).
pub const EARLY_STOP: f64 = 0.1;
/// Where a midway stop happens.
pub const MIDWAY_STOP: f64 = 0.5;

/// What the duration models of the handover are conditioned on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HandoverInput {
    /// The paper's: the 3-D hand position from motion capture, `K^D = 2`.
    Position,
    /// The hand's distance to the nominal handover point (m) and its speed
    /// over 0.2 s (m/s), `K^D = 1`.
    DistanceSpeed,
    /// No input: a plain HSMM (lognormal durations), the ablation.
    None,
}

impl HandoverInput {
    /// Short name for files and tables.
    pub fn name(self) -> &'static str {
        match self {
            HandoverInput::Position => "position",
            HandoverInput::DistanceSpeed => "distance-speed",
            HandoverInput::None => "plain HSMM",
        }
    }

    /// The input `u_t` of this variant from the hand seen now.
    fn input(
        self,
        hand: &Vector3<f64>,
        nominal: &Vector3<f64>,
        seen: &mut HandHistory,
    ) -> Vec<f64> {
        let speed = seen.push(*hand);
        match self {
            HandoverInput::Position => vec![hand.x, hand.y, hand.z],
            HandoverInput::DistanceSpeed => vec![(hand - nominal).norm(), speed],
            HandoverInput::None => Vec::new(),
        }
    }
}

/// Where the partners of the demonstrations and trials come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Setting {
    /// The paper's (section 4.2): one collaborator standing at one place
    /// (start within about 2 cm), reaching at three paces without pauses.
    Paper,
    /// Beyond the paper: partners who start from anywhere within about
    /// 25 cm, with their own speed profiles and pauses.
    Generalisation,
}

impl Setting {
    /// Both settings, the paper's first.
    pub const ALL: [Setting; 2] = [Setting::Paper, Setting::Generalisation];

    /// Name in files and tables: `paper`, `generalisation`.
    pub fn name(self) -> &'static str {
        match self {
            Setting::Paper => "paper",
            Setting::Generalisation => "generalisation",
        }
    }

    /// The partners of this setting.
    pub fn human(self) -> HumanSpec {
        match self {
            Setting::Paper => HumanSpec::default(),
            Setting::Generalisation => HumanSpec::varied(),
        }
    }
}

impl Setting {
    /// The duration inputs of the models fitted in every draw of this
    /// setting: the paper's 3-D hand position first, then the plain HSMM
    /// and, in the generalisation setting, the distance-speed variant.
    pub fn inputs(self) -> &'static [HandoverInput] {
        match self {
            Setting::Paper => &[HandoverInput::Position, HandoverInput::None],
            Setting::Generalisation => &[
                HandoverInput::Position,
                HandoverInput::None,
                HandoverInput::DistanceSpeed,
            ],
        }
    }
}

/// A learned handover model and what reproduces it.
pub struct Learned {
    /// What its durations are conditioned on.
    pub input: HandoverInput,
    /// The fit (model file, segmentations).
    pub fitted: Fitted<Gaussian, DurationKind>,
    pub(crate) hsmm: Adhsmm,
    pub(crate) retriever: Retriever,
}

impl Learned {
    /// What the online loop runs of this model (the hand seen in the base
    /// frame).
    pub(crate) fn runner(&self) -> Runner<'_> {
        Runner::Plain {
            hsmm: &self.hsmm,
            retriever: &self.retriever,
            dt: self.fitted.model.dt(),
        }
    }
}

/// The demonstrations of one draw, its models and the teacher.
pub struct Experiment {
    /// Where the partners come from.
    pub setting: Setting,
    /// The seed of the demonstrations.
    pub seed: u64,
    /// The teacher (and the nominal partner).
    pub teacher: HandoverDemonstrator,
    /// Demonstrations: speed, file name, the table `x,y,z,u0,u1,u2`.
    pub demos: Vec<(Speed, String, Table)>,
    /// The models of [`Setting::inputs`], in that order; the first is the
    /// paper's (3-D hand position, `K^D = 2`).
    pub models: Vec<Learned>,
    /// Share of the demonstrations' observations `[x, dx]` inside the 95 %
    /// region of their Viterbi state's Gaussian.
    pub within_95: f64,
    /// The state in which the demonstrations grasped the object: the state
    /// of the last row recorded before the object passed, in most of the
    /// demonstrations; the states after it are the transport.
    pub grasp_state: usize,
}

/// The state most demonstrations were in at their last row before the object
/// passed (`rows[n]` in `paths[n]`), the lower one on a tie: where the
/// gripper waits at the handover pose. (The latest over the demonstrations
/// would be the first transport state whenever one demonstration entered it
/// just before the grasp.)
pub(crate) fn grasp_state(paths: &[Vec<usize>], rows: &[usize], num_states: usize) -> usize {
    let mut votes = vec![0usize; num_states];
    for (path, &row) in paths.iter().zip(rows) {
        if let Some(&s) = path.get(row.min(path.len().saturating_sub(1))) {
            if let Some(v) = votes.get_mut(s) {
                *v += 1;
            }
        }
    }
    (0..num_states)
        .max_by_key(|&s| (votes[s], std::cmp::Reverse(s)))
        .unwrap_or(0)
}

impl Experiment {
    /// The model of variant `input`.
    ///
    /// # Errors
    /// A variant not fitted in this setting.
    pub fn model(&self, input: HandoverInput) -> Result<&Learned, CliError> {
        self.models
            .iter()
            .find(|m| m.input == input)
            .ok_or_else(|| {
                CliError::input(format!(
                    "no {} model in the {} setting",
                    input.name(),
                    self.setting.name()
                ))
            })
    }

    /// The paper's model (3-D hand position).
    pub fn paper(&self) -> &Learned {
        &self.models[0]
    }
}

/// Records the twelve demonstrations of `setting` drawn from `seed` (four
/// per speed level, `low_1` ... `fast_4`) and fits the models of
/// [`Setting::inputs`], and that of `extra` if it is not among them.
pub fn learn(
    setting: Setting,
    seed: u64,
    extra: Option<HandoverInput>,
) -> Result<Experiment, CliError> {
    let teacher = HandoverDemonstrator {
        human: setting.human(),
        ..HandoverDemonstrator::default()
    };
    let mut rng = Rng::new(seed);
    let mut demos = Vec::new();
    let mut grasp_rows = Vec::new();
    for speed in Speed::ALL {
        for n in 1..=4 {
            let rec = teacher.record(speed, &mut rng)?;
            // The last row recorded before the object passed.
            grasp_rows
                .push(((rec.grasp_time / teacher.record_dt).ceil() as usize).saturating_sub(1));
            let name = format!("{}_{n}", speed.name());
            demos.push((speed, name, rec.demonstration));
        }
    }
    let fit_with = |input: HandoverInput| -> Result<Learned, CliError> {
        let (cols, components): (&[&str], usize) = match input {
            HandoverInput::Position => (&["u0", "u1", "u2"], 2),
            HandoverInput::DistanceSpeed => (&["hd", "hs"], 1),
            HandoverInput::None => (&[], 1),
        };
        let mut data = Vec::new();
        for (_, _, table) in &demos {
            let table = match input {
                HandoverInput::DistanceSpeed => with_hand_distance(table, &teacher.human.handover)?,
                _ => positions_and(table, cols)?,
            };
            data.push(Recording::from_table(&table, cols)?);
        }
        let options = fit_options(teacher.record_dt, (!cols.is_empty()).then_some(components))?;
        let fitted = adhsmm::fit::fit_recordings(&data, &options)?;
        let hsmm = fitted.model.hsmm().clone();
        let retriever = Retriever::new(fitted.model.emissions(), 2, fitted.model.dt())?;
        Ok(Learned {
            input,
            fitted,
            hsmm,
            retriever,
        })
    };
    let mut inputs = setting.inputs().to_vec();
    if let Some(e) = extra.filter(|e| !inputs.contains(e)) {
        inputs.push(e);
    }
    let models = inputs
        .into_iter()
        .map(fit_with)
        .collect::<Result<Vec<_>, _>>()?;
    let position = &models[0];
    let obs: Vec<Recording> = demos
        .iter()
        .map(|(_, _, t)| {
            Ok(Recording::from_table(
                &positions_and(t, &[])?,
                &[] as &[&str],
            )?)
        })
        .collect::<Result<_, CliError>>()?;
    let within = within_95(&position.fitted, &obs, &[0, 1, 2, 3, 4, 5])?;
    let grasp_state = grasp_state(
        &position.fitted.segmentations,
        &grasp_rows,
        position.fitted.model.hsmm().num_states(),
    );
    Ok(Experiment {
        setting,
        seed,
        grasp_state,
        teacher,
        demos,
        models,
        within_95: within,
    })
}

/// The fit options of the handover models: [`STATES`] states, `nb_deriv`
/// = 2, sampled every `dt`, GMM durations of `components` components on the
/// input (`None`: no input, lognormal durations), under the handover's
/// duration prior.
pub(crate) fn fit_options(dt: f64, components: Option<usize>) -> Result<FitOptions, CliError> {
    // No cap on the variance of log d: the partners' pace varies by
    // design (slow, medium, fast), so a state's durations spread with it;
    // the cap (made for demonstrations of one pace, such as handwriting)
    // would leave the slowest demonstrations without a feasible
    // segmentation or make the hesitant partner's state 1 too short.
    let mut options = FitOptions::new(STATES, 2, dt)?
        .with_seed(SEED)
        .with_duration_var_max(f64::MAX)?;
    if let Some(c) = components {
        options = options.with_duration_components(c)?;
    }
    // The default emission prior and log-duration floor.
    Ok(options.with_regularization(1e-3, DURATION_REGULARIZATION, 5e-3)?)
}

/// Writes the demonstrations (`<name>.csv`), the models (`model.json`, the
/// paper's; `model_distance_speed.json`; `model_hsmm.json`) and the
/// showcase runs (`<name>.csv`) under `dir`.
pub fn write(
    dir: &Path,
    exp: &Experiment,
    shows: &[(&'static str, Outcome)],
) -> Result<(), CliError> {
    create_dir(dir)?;
    for (_, name, table) in &exp.demos {
        save_table(dir, &format!("{name}.csv"), table)?;
    }
    for learned in &exp.models {
        let file = match learned.input {
            HandoverInput::Position => "model.json",
            HandoverInput::DistanceSpeed => "model_distance_speed.json",
            HandoverInput::None => "model_hsmm.json",
        };
        save_model(dir, file, &ModelFile::from_fitted(&learned.fitted))?;
    }
    for (name, o) in shows {
        save_table(dir, &format!("{name}.csv"), &outcome_table(o)?)?;
    }
    Ok(())
}

/// The columns `x,y,z` of a demonstration, then `extra`.
fn positions_and(table: &Table, extra: &[&str]) -> Result<Table, CliError> {
    let mut names = vec!["x", "y", "z"];
    names.extend_from_slice(extra);
    let idx = names
        .iter()
        .map(|n| {
            table
                .column_index(n)
                .ok_or_else(|| CliError::input(format!("demonstration without a {n} column")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut out = Table::with_header(names);
    for r in &table.rows {
        out.push(idx.iter().map(|&i| r[i]).collect())?;
    }
    Ok(out)
}

/// The distance-and-speed variant's input: the distance of the hand to the
/// nominal handover point (m) and its speed over the last 0.2 s (m/s), from
/// the motion-capture columns `u0,u1,u2`. Columns `x,y,z,hd,hs`.
fn with_hand_distance(table: &Table, handover: &Vector3<f64>) -> Result<Table, CliError> {
    let hands = positions_and(table, &["u0", "u1", "u2"])?;
    let mut out = Table::with_header(["x", "y", "z", "hd", "hs"]);
    let mut seen = HandHistory::default();
    for r in &hands.rows {
        let hand = Vector3::new(r[3], r[4], r[5]);
        let u = HandoverInput::DistanceSpeed.input(&hand, handover, &mut seen);
        out.push(vec![r[0], r[1], r[2], u[0], u[1]])?;
    }
    Ok(out)
}

/// Steps over which the hand's speed is estimated (0.2 s at 0.04 s).
const SPEED_WINDOW: usize = 5;

/// The last hand positions, for the speed estimate `|h_t - h_{t-w}| / (w dt)`.
#[derive(Default)]
struct HandHistory {
    last: std::collections::VecDeque<Vector3<f64>>,
}

impl HandHistory {
    /// Adds the hand of this step; returns its speed (m/s) over the window.
    fn push(&mut self, hand: Vector3<f64>) -> f64 {
        self.last.push_back(hand);
        if self.last.len() > SPEED_WINDOW + 1 {
            self.last.pop_front();
        }
        let n = self.last.len() - 1;
        match (self.last.front(), n) {
            (Some(first), n) if n > 0 => (hand - first).norm() / (n as f64 * 0.04),
            _ => 0.0,
        }
    }
}

/// A partner condition of the reproductions and trials.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Condition {
    /// Name in files and tables.
    pub name: &'static str,
    /// The partner's pace.
    pub speed: Speed,
    /// A stop during the reach.
    pub stop: Option<Stop>,
}

/// The six conditions of the trials: three paces, a partner who stops early
/// (in state 1) and resumes, one who stops midway and resumes, one who
/// stops early and never resumes.
pub const CONDITIONS: [Condition; 6] = [
    Condition {
        name: "slow",
        speed: Speed::Low,
        stop: None,
    },
    Condition {
        name: "medium",
        speed: Speed::Medium,
        stop: None,
    },
    Condition {
        name: "fast",
        speed: Speed::Fast,
        stop: None,
    },
    Condition {
        name: "stops early",
        speed: Speed::Medium,
        stop: Some(Stop {
            at: EARLY_STOP,
            resumes: true,
        }),
    },
    Condition {
        name: "stops midway",
        speed: Speed::Medium,
        stop: Some(Stop {
            at: MIDWAY_STOP,
            resumes: true,
        }),
    },
    Condition {
        name: "never resumes",
        speed: Speed::Medium,
        stop: Some(Stop {
            at: EARLY_STOP,
            resumes: false,
        }),
    },
];

#[cfg(test)]
mod tests {
    use super::grasp_state;

    #[test]
    fn the_grasp_state_is_the_one_most_demonstrations_grasp_in() {
        // Three demonstrations grasp at the end of state 3; one entered
        // state 4 a step before its grasp.
        let path = |change: usize, len: usize| -> Vec<usize> {
            (0..len).map(|t| if t < change { 3 } else { 4 }).collect()
        };
        let paths = [path(10, 20), path(12, 20), path(8, 20), path(5, 20)];
        assert_eq!(grasp_state(&paths, &[9, 11, 7, 6], 9), 3);
        // A tie goes to the earlier state; a row past the end reads the last.
        assert_eq!(grasp_state(&paths[..2], &[9, 15], 9), 3);
        assert_eq!(grasp_state(&paths[..1], &[50], 9), 4);
        // A state outside the model is not counted.
        assert_eq!(grasp_state(&[vec![12, 12]], &[1], 9), 0);
    }
}
