//! The task-parameterised handover (beyond the paper, its section 5's
//! future work; Calinon 2016's TP-GMM on the ADHSMM): partners stand at
//! different places, the handover point moved by up to tens of cm and the
//! partner turned to face the robot. Two task frames: the robot's base
//! (identity) and the partner's, as motion capture sees it at the start
//! (its origin the hand, its axes turned by the partner's bearing about the
//! vertical). A TP-ADHSMM ([`hsmm::TpGaussian`] emissions in both frames,
//! durations on the hand seen from the partner's frame) is fitted on
//! demonstrations at four places, and compared over partners at places
//! between and beyond them with the base-frame ADHSMM of the handover
//! (fitted on the same demonstrations).

use super::handover::{self, HandoverInput, Outcome, Runner};
use super::trials::{succeeded, wilson};
use super::{create_dir, parallel, save_table, SEED};
use crate::CliError;
use csv_table::Table;
use duration::DurationKind;
use gauss::{Frame, Gaussian, Rng};
use hsmm::{Fitted, HsmmError, Recording, TpGaussian};
use nalgebra::Vector3;
use robot_sim::{HandoverDemonstrator, HumanSpec, Speed, Stance};
use serde_json::{json, Value};
use std::f64::consts::{FRAC_PI_4, PI, TAU};
use std::path::Path;
use trajectory::Retriever;

/// How far the demonstrated handover points are from the nominal one (m).
pub const DEMO_RADIUS: f64 = 0.15;
/// The directions (rad, from the base's x axis, seen from above) in which
/// the demonstrated places are moved: the four diagonals.
pub const DEMO_DIRECTIONS: [f64; 4] =
    [FRAC_PI_4, 3.0 * FRAC_PI_4, 5.0 * FRAC_PI_4, 7.0 * FRAC_PI_4];
/// The offsets of the trial partners' handover points (m): between the
/// demonstrated places (up to [`DEMO_RADIUS`]) and beyond them.
pub const OFFSETS: [f64; 6] = [0.0, 0.05, 0.10, 0.15, 0.20, 0.25];
/// Standard deviation of the bearing motion capture reads off the
/// partner's body markers (rad, about 1 degree).
pub const BEARING_NOISE: f64 = 0.02;
/// The models compared, in the order of the trials: the TP-ADHSMM with the
/// partner's frame seen at the start, the same with the frame updated
/// online, and the base-frame ADHSMM.
pub const MODELS: [&str; 3] = [
    "TP-ADHSMM, frames at the start",
    "TP-ADHSMM, partner frame follows the hand",
    "base-frame ADHSMM",
];

/// The place of demonstration `p`: the nominal handover point moved
/// [`DEMO_RADIUS`] along [`DEMO_DIRECTIONS`]`[p]`, the partner facing the
/// base.
///
/// # Errors
/// `p` beyond the directions.
pub fn demo_stance(spec: &HumanSpec, p: usize) -> Result<Stance, CliError> {
    let dir = DEMO_DIRECTIONS.get(p).ok_or_else(|| {
        CliError::input(format!(
            "demonstrated place {p} of {}",
            DEMO_DIRECTIONS.len()
        ))
    })?;
    stance_at(spec, DEMO_RADIUS, *dir)
}

/// A partner whose handover point is moved by `offset` (m) in the
/// horizontal direction `direction` (rad), facing the base.
///
/// # Errors
/// A non-finite or negative offset, a non-finite direction.
pub fn stance_at(spec: &HumanSpec, offset: f64, direction: f64) -> Result<Stance, CliError> {
    if !(offset.is_finite() && offset >= 0.0 && direction.is_finite()) {
        return Err(CliError::input(format!(
            "a partner's place at offset {offset} m, direction {direction} rad"
        )));
    }
    let shift = Vector3::new(offset * direction.cos(), offset * direction.sin(), 0.0);
    Ok(Stance::facing_base(&spec.handover, shift)?)
}

/// The partner's frame as motion capture sees it at the start: its origin
/// `hand` (the first hand position seen), its axes turned by `bearing`
/// about the vertical.
///
/// # Errors
/// A non-finite hand or bearing.
pub fn partner_frame(hand: &Vector3<f64>, bearing: f64) -> Result<Frame, CliError> {
    let stance = Stance {
        shift: Vector3::zeros(),
        bearing,
    };
    Frame::from_slices(&stance.rotation(), hand.as_slice())
        .map_err(|e| CliError::input(format!("the partner's frame: {e}")))
}

/// The two task frames of a situation: the base, then the partner's.
fn frames_of(partner: &Frame) -> [Frame; 2] {
    [Frame::identity(3), partner.clone()]
}

/// The columns of a frame in a demonstration file (conventions, task
/// frames): `f{j}_b0..2`, then `f{j}_a00..a22`.
fn frame_columns(j: usize) -> Vec<String> {
    (0..3)
        .map(|k| format!("f{j}_b{k}"))
        .chain((0..9).map(|i| format!("f{j}_a{}{}", i / 3, i % 3)))
        .collect()
}

/// `table` with both frames of the situation `partner` on every row, in
/// the columns of [`frame_columns`].
fn with_frame_columns(table: &Table, partner: &Frame) -> Result<Table, CliError> {
    let mut header = table.header.clone();
    header.extend((0..2).flat_map(frame_columns));
    let mut out = Table::with_header(header);
    for row in &table.rows {
        let mut r = row.clone();
        for f in frames_of(partner) {
            r.extend(f.b().iter());
            r.extend(f.a().transpose().iter());
        }
        out.push(r)?;
    }
    Ok(out)
}

/// One demonstration at a place.
pub struct PlaceDemo {
    /// Index into [`DEMO_DIRECTIONS`].
    pub place: usize,
    /// The partner's pace.
    pub speed: Speed,
    /// File name without `.csv`.
    pub name: String,
    /// The partner's frame as seen at the start.
    pub frame: Frame,
    /// At the last row before the object passed: the distances of the
    /// gripper from the hand, of the gripper from the point where the hand
    /// would stop, and of the hand from that point (m).
    pub grasp_gaps: [f64; 3],
    /// Columns `x,y,z,u0,u1,u2` (the hand in the base frame), then both
    /// frames' columns.
    pub table: Table,
}

/// The demonstrations, the three models and the teacher.
pub struct PlacesExperiment {
    /// The teacher (the paper's collaborator, moved to each place).
    pub teacher: HandoverDemonstrator,
    /// Four places x three paces.
    pub demos: Vec<PlaceDemo>,
    /// The TP-ADHSMM, the partner's frame as seen at the start.
    pub tp: Fitted<TpGaussian, DurationKind>,
    /// The TP-ADHSMM whose partner frame follows the hand seen by motion
    /// capture until the object has passed.
    pub follow: Fitted<TpGaussian, DurationKind>,
    /// The base-frame ADHSMM (the handover's, fitted on the same
    /// demonstrations).
    pub base: handover::Learned,
    /// The state in which most of the TP model's demonstrations grasped.
    pub tp_grasp_state: usize,
}

/// The hand columns `u0,u1,u2` of a demonstration row (base frame).
fn hand_of(table: &Table, row: &[f64]) -> Result<Vector3<f64>, CliError> {
    let mut hand = Vector3::zeros();
    for (k, name) in ["u0", "u1", "u2"].iter().enumerate() {
        let i = table
            .column_index(name)
            .ok_or_else(|| CliError::input(format!("demonstration without a {name} column")))?;
        hand[k] = row[i];
    }
    Ok(hand)
}

/// `hand` seen from `frame`.
fn seen_from(frame: &Frame, hand: &Vector3<f64>) -> Result<Vec<f64>, CliError> {
    let mut local = vec![0.0; 3];
    frame
        .to_local(hand.as_slice(), &mut local)
        .map_err(HsmmError::from)?;
    Ok(local)
}

/// The frames of every row of demonstration `d` for the TP models: the
/// partner's frame at the start, or (`follow`) at the hand of the row
/// until the object passed (row `grasp_row` and after: the hand there).
fn demo_frames(d: &PlaceDemo, follow: bool, grasp_row: usize) -> Result<Vec<Vec<Frame>>, CliError> {
    let mut held = d.frame.clone();
    d.table
        .rows
        .iter()
        .enumerate()
        .map(|(t, r)| {
            if follow && t <= grasp_row {
                held = handover::follow_hand(&d.frame, &hand_of(&d.table, r)?)?;
            }
            Ok(frames_of(&held).to_vec())
        })
        .collect()
}

/// Records three demonstrations (the three paces) at each of the four
/// places and fits the two TP-ADHSMMs and the base-frame ADHSMM on them.
pub fn learn() -> Result<PlacesExperiment, CliError> {
    let base = HandoverDemonstrator::default();
    let mut rng = Rng::new(SEED + 7);
    let mut demos = Vec::new();
    let mut grasp_rows = Vec::new();
    for place in 0..DEMO_DIRECTIONS.len() {
        let stance = demo_stance(&base.human, place)?;
        let teacher = HandoverDemonstrator {
            human: base.human.placed(&stance)?,
            ..base.clone()
        };
        for speed in Speed::ALL {
            let (demo, grasp_row) = record_demo(&teacher, &stance, place, speed, &mut rng)?;
            demos.push(demo);
            grasp_rows.push(grasp_row);
        }
    }
    let data = |model: usize| -> Result<Vec<Recording>, CliError> {
        demos
            .iter()
            .zip(&grasp_rows)
            .map(|(d, &g)| {
                let rec = recording(d, model < 2)?;
                Ok(match model {
                    2 => rec,
                    _ => rec.with_frames(demo_frames(d, model == 1, g)?)?,
                })
            })
            .collect()
    };
    let options = handover::fit_options(base.record_dt, Some(2))?;
    // The three fits on the machine's cores.
    let mut fits = parallel(3, |m| {
        let recs = data(m)?;
        Ok(if m < 2 {
            Fit::Tp(hsmm::with_learned_ranges(
                hsmm::fit::<TpGaussian, DurationKind>(&recs, &options)?,
                &recs,
            )?)
        } else {
            Fit::Base(adhsmm::fit::fit_recordings(&recs, &options)?)
        })
    })?;
    let (Some(Fit::Base(base_fit)), Some(Fit::Tp(follow)), Some(Fit::Tp(tp))) =
        (fits.pop(), fits.pop(), fits.pop())
    else {
        return Err(CliError::input("the place models were not fitted"));
    };
    let retriever = Retriever::new(base_fit.model.emissions(), 2, base_fit.model.dt())?;
    let tp_grasp_state = handover::grasp_state(&tp.segmentations, &grasp_rows, handover::STATES);
    Ok(PlacesExperiment {
        tp_grasp_state,
        base: handover::Learned {
            input: HandoverInput::Position,
            hsmm: base_fit.model.hsmm().clone(),
            retriever,
            fitted: base_fit,
        },
        teacher: base,
        demos,
        tp,
        follow,
    })
}

/// One demonstration at `place` and pace `speed` by `teacher` (standing
/// as `stance`), with the partner's frame as motion capture sees it at
/// the start; and the last row recorded before the object passed.
fn record_demo(
    teacher: &HandoverDemonstrator,
    stance: &Stance,
    place: usize,
    speed: Speed,
    rng: &mut Rng,
) -> Result<(PlaceDemo, usize), CliError> {
    let rec = teacher.record(speed, rng)?;
    let grasp_row = ((rec.grasp_time / teacher.record_dt).ceil() as usize).saturating_sub(1);
    let at = rec
        .demonstration
        .rows
        .get(grasp_row)
        .ok_or_else(|| CliError::input("a demonstration that ends before its grasp"))?;
    let (ee, hand) = (
        Vector3::new(at[0], at[1], at[2]),
        hand_of(&rec.demonstration, at)?,
    );
    let grasp_gaps = [
        (ee - hand).norm(),
        (ee - rec.hand_goal).norm(),
        (hand - rec.hand_goal).norm(),
    ];
    let first = rec
        .demonstration
        .rows
        .first()
        .ok_or_else(|| CliError::input("an empty demonstration"))?;
    let seen = hand_of(&rec.demonstration, first)?;
    let frame = partner_frame(&seen, stance.bearing + BEARING_NOISE * rng.normal())?;
    let table = with_frame_columns(&rec.demonstration, &frame)?;
    let demo = PlaceDemo {
        place,
        speed,
        name: format!("place{}_{}", place + 1, speed.name()),
        frame,
        grasp_gaps,
        table,
    };
    Ok((demo, grasp_row))
}

/// The positions of demonstration `d`, and the hand as its input: in the
/// base frame (the base model's), or seen from the partner's frame at the
/// start (`local`: the TP models').
fn recording(d: &PlaceDemo, local: bool) -> Result<Recording, CliError> {
    let positions = d.table.rows.iter().map(|r| r[..3].to_vec()).collect();
    let inputs = d
        .table
        .rows
        .iter()
        .map(|r| {
            let hand = hand_of(&d.table, r)?;
            if local {
                seen_from(&d.frame, &hand)
            } else {
                Ok(hand.as_slice().to_vec())
            }
        })
        .collect::<Result<Vec<_>, CliError>>()?;
    Ok(Recording::new(positions, inputs)?)
}

/// A fit of either kind.
enum Fit {
    Tp(Fitted<TpGaussian, DurationKind>),
    Base(Fitted<Gaussian, DurationKind>),
}

/// A trial partner: where they stand and how they are seeded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedPartner {
    /// The offset of their handover point (m).
    pub offset: f64,
    /// Its direction (rad).
    pub direction: f64,
    /// Where they stand.
    pub stance: Stance,
    /// The bearing error of motion capture (rad).
    pub bearing_error: f64,
    /// The seed of their world.
    pub seed: u64,
}

/// Partner `n` at `offset`, in `direction` (rad) or, for `None`, a
/// direction uniform around the nominal handover point; the bearing error
/// and the world's seed, all from `seed` (the same partner for every
/// model).
///
/// # Errors
/// A bad offset or direction.
pub fn partner(
    spec: &HumanSpec,
    offset: f64,
    direction: Option<f64>,
    seed: u64,
) -> Result<PlacedPartner, CliError> {
    let mut rng = Rng::new(seed);
    let drawn = rng.uniform_in(0.0, TAU);
    let direction = direction.unwrap_or(drawn);
    let bearing_error = BEARING_NOISE * rng.normal();
    Ok(PlacedPartner {
        offset,
        direction,
        stance: stance_at(spec, offset, direction)?,
        bearing_error,
        seed: rng.next_u64(),
    })
}

/// One run with a placed partner.
#[derive(Debug, Clone)]
pub struct PlaceRun {
    /// The partner.
    pub partner: PlacedPartner,
    /// Index into [`MODELS`].
    pub model: usize,
    /// The reproduction.
    pub outcome: Outcome,
    /// Where the partner's hand offered the object (m).
    pub goal: [f64; 3],
    /// The partner's frame as motion capture saw it at the start.
    pub frame: Frame,
    /// The closest approach of the robot's reference (the plan) to that
    /// point (m).
    pub plan_closest: f64,
}

/// Why a run failed, or that it did not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Taken and delivered.
    Success,
    /// The plan never came within the grasp distance of the point where
    /// the hand offered the object: the model put the handover elsewhere.
    PlannedOff,
    /// The plan came that close, the gripper did not (timing or tracking).
    Missed,
    /// Taken, but not delivered.
    NotDelivered,
}

impl PlaceRun {
    /// This run's verdict (`grasp` the partner's grasp distance, m).
    pub fn verdict(&self, grasp: f64) -> Verdict {
        if succeeded(&self.outcome) {
            Verdict::Success
        } else if self.outcome.grasp.is_some() {
            Verdict::NotDelivered
        } else if self.plan_closest > grasp {
            Verdict::PlannedOff
        } else {
            Verdict::Missed
        }
    }
}

/// Runs model `model` (an index into [`MODELS`]) with `partner` at medium
/// pace; the TP models are given the partner's frame from the hand motion
/// capture sees first and the bearing (with its error).
///
/// # Errors
/// A simulation or retrieval failure.
pub fn run(
    exp: &PlacesExperiment,
    partner: &PlacedPartner,
    model: usize,
) -> Result<PlaceRun, CliError> {
    let spec = exp.teacher.human.placed(&partner.stance)?;
    let mut rng = Rng::new(partner.seed);
    let mut world = exp.teacher.setup(&spec, Speed::Medium, &mut rng)?;
    let human = world
        .human()
        .ok_or_else(|| CliError::input("a handover world without its partner"))?;
    let goal = *human.goal();
    let seen = world.hand_measured().unwrap_or(*human.start());
    let frame = partner_frame(&seen, partner.stance.bearing + partner.bearing_error)?;
    let frames = frames_of(&frame);
    let runner = match model {
        0 => Runner::Tp {
            model: &exp.tp.model,
            frames: &frames,
            follow: false,
        },
        1 => Runner::Tp {
            model: &exp.follow.model,
            frames: &frames,
            follow: true,
        },
        _ => exp.base.runner(),
    };
    let mut outcome =
        handover::reproduce(runner, &mut world, HandoverInput::Position, &spec, None)?;
    outcome.end_error = (Vector3::from(outcome.end_position) - exp.teacher.destination).norm();
    let plan_closest = outcome
        .reference
        .iter()
        .map(|r| (Vector3::from(*r) - goal).norm())
        .fold(f64::INFINITY, f64::min);
    Ok(PlaceRun {
        partner: *partner,
        model,
        outcome,
        goal: [goal.x, goal.y, goal.z],
        frame,
        plan_closest,
    })
}

/// The seed of partner `n` at offset `k` (the same for every model).
fn partner_seed(k: usize, n: usize) -> u64 {
    SEED + 700_000 + 1_000 * k as u64 + n as u64
}

/// The statistics of one offset and one model.
#[derive(Debug, Clone)]
pub struct PlaceStats {
    /// The offset of the partners' handover points (m).
    pub offset: f64,
    /// Index into [`MODELS`].
    pub model: usize,
    /// Partners.
    pub n: usize,
    /// Taken and delivered.
    pub successes: usize,
    /// Failures whose plan never came within the grasp distance.
    pub planned_off: usize,
    /// Planned within the grasp distance, never that close.
    pub missed: usize,
    /// Taken, not delivered.
    pub not_delivered: usize,
    /// Mean closest approach of the gripper to the hand (m).
    pub closest_mean: f64,
    /// Largest closest approach (m).
    pub closest_max: f64,
    /// Mean closest approach of the plan to the point where the hand
    /// offered the object (m).
    pub plan_mean: f64,
}

impl PlaceStats {
    /// Success rate.
    pub fn rate(&self) -> f64 {
        self.successes as f64 / self.n.max(1) as f64
    }

    /// The numbers as JSON.
    pub fn json(&self) -> Value {
        json!({
            "offset_m": self.offset, "model": MODELS[self.model], "partners": self.n,
            "success_rate": self.rate(), "success_ci95": wilson(self.successes, self.n),
            "closest_approach_mean_m": self.closest_mean, "closest_approach_max_m": self.closest_max,
            "plan_closest_approach_mean_m": self.plan_mean,
            "failures": {"planned_off": self.planned_off, "missed": self.missed, "not_delivered": self.not_delivered},
        })
    }

    fn from_runs(offset: f64, model: usize, runs: &[&PlaceRun], grasp: f64) -> Self {
        let n = runs.len();
        let count = |v: Verdict| runs.iter().filter(|r| r.verdict(grasp) == v).count();
        let mean =
            |f: &dyn Fn(&PlaceRun) -> f64| runs.iter().map(|r| f(r)).sum::<f64>() / n.max(1) as f64;
        PlaceStats {
            offset,
            model,
            n,
            successes: count(Verdict::Success),
            planned_off: count(Verdict::PlannedOff),
            missed: count(Verdict::Missed),
            not_delivered: count(Verdict::NotDelivered),
            closest_mean: mean(&|r| r.outcome.closest),
            closest_max: runs.iter().map(|r| r.outcome.closest).fold(0.0, f64::max),
            plan_mean: mean(&|r| r.plan_closest),
        }
    }
}

/// The showcase situations of the figure: (name, offset, direction): the
/// nominal place, one between two demonstrated ones, a demonstrated one,
/// and one beyond.
pub const SHOWCASE: [(&str, f64, f64); 4] = [
    ("nominal place", 0.0, 0.0),
    ("between", 0.10, PI),
    ("demonstrated", DEMO_RADIUS, 7.0 * FRAC_PI_4),
    ("beyond", 0.25, 0.5 * PI),
];

/// A showcase situation: every model's run with one partner.
pub struct Showcase {
    /// Name in the figure and the files.
    pub name: &'static str,
    /// The runs, in the order of [`MODELS`].
    pub runs: Vec<PlaceRun>,
}

/// Everything the report and the figures need.
pub struct PlacesResults {
    /// Demonstrations and models.
    pub exp: PlacesExperiment,
    /// Every trial run, offset by offset, partner by partner, model by
    /// model.
    pub runs: Vec<PlaceRun>,
    /// Offset x model.
    pub stats: Vec<PlaceStats>,
    /// The figure's situations.
    pub shows: Vec<Showcase>,
}

impl PlacesResults {
    /// The pooled successes and partners of `model` over the offsets up to
    /// `max` (m).
    pub fn pooled(&self, model: usize, max: f64) -> (usize, usize) {
        self.stats
            .iter()
            .filter(|s| s.model == model && s.offset <= max + 1e-9)
            .fold((0, 0), |(k, n), s| (k + s.successes, n + s.n))
    }

    /// The statistics of `model` at `offset`.
    pub fn get(&self, offset: f64, model: usize) -> Option<&PlaceStats> {
        self.stats
            .iter()
            .find(|s| s.model == model && (s.offset - offset).abs() < 1e-9)
    }
}

/// Learns the models, runs `n` partners at every offset of [`OFFSETS`]
/// with each, and the showcase situations.
///
/// # Errors
/// A learning, simulation or retrieval failure.
pub fn run_all(n: usize) -> Result<PlacesResults, CliError> {
    let exp = learn()?;
    let spec = exp.teacher.human;
    let m = MODELS.len();
    let trials = OFFSETS.len() * n * m;
    let mut runs = parallel(trials + m * SHOWCASE.len(), |j| {
        let partner = if j < trials {
            let (k, p) = (j / (n * m), j / m % n);
            partner(&spec, OFFSETS[k], None, partner_seed(k, p))?
        } else {
            let (_, offset, direction) = SHOWCASE[(j - trials) / m];
            partner(
                &spec,
                offset,
                Some(direction),
                SEED + 400 + ((j - trials) / m) as u64,
            )?
        };
        run(&exp, &partner, j % m)
    })?;
    let show_runs = runs.split_off(trials);
    let stats = OFFSETS
        .iter()
        .enumerate()
        .flat_map(|(k, &offset)| {
            let block = &runs[k * n * m..(k + 1) * n * m];
            (0..m).map(move |model| {
                let mine: Vec<&PlaceRun> = block.iter().filter(|r| r.model == model).collect();
                PlaceStats::from_runs(offset, model, &mine, spec.grasp_distance)
            })
        })
        .collect();
    let shows = SHOWCASE
        .iter()
        .zip(show_runs.chunks(m))
        .map(|((name, _, _), r)| Showcase {
            name,
            runs: r.to_vec(),
        })
        .collect();
    Ok(PlacesResults {
        exp,
        runs,
        stats,
        shows,
    })
}

/// Writes the demonstrations (`<name>.csv`, with both frames' columns at
/// the start), the models (`model_tp.json`, `model_tp_follow.json`,
/// `model_base.json`) and the showcase runs (`<situation>_<model>.csv`)
/// under `dir`.
///
/// # Errors
/// A file that cannot be written.
pub fn write(dir: &Path, r: &PlacesResults) -> Result<(), CliError> {
    create_dir(dir)?;
    for d in &r.exp.demos {
        save_table(dir, &format!("{}.csv", d.name), &d.table)?;
    }
    for (file, fitted) in [
        ("model_tp.json", &r.exp.tp),
        ("model_tp_follow.json", &r.exp.follow),
    ] {
        model_file::TpFile::from_fitted(fitted).save(dir.join(file))?;
    }
    super::save_model(
        dir,
        "model_base.json",
        &model_file::ModelFile::from_fitted(&r.exp.base.fitted),
    )?;
    for s in &r.shows {
        for (run, tag) in s.runs.iter().zip(FILE_TAGS) {
            let name = format!("{}_{tag}.csv", s.name.replace(' ', "_"));
            save_table(dir, &name, &handover::outcome_table(&run.outcome)?)?;
        }
    }
    Ok(())
}

/// The models' tags in file names, in the order of [`MODELS`].
pub const FILE_TAGS: [&str; 3] = ["tp", "tp_follow", "base"];

mod findings;
pub use findings::BAR;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_demonstrated_places_surround_the_nominal_one() {
        let spec = HumanSpec::default();
        let stances: Vec<Stance> = (0..DEMO_DIRECTIONS.len())
            .map(|p| demo_stance(&spec, p).unwrap())
            .collect();
        let mean = stances.iter().map(|s| s.shift).sum::<Vector3<f64>>() / 4.0;
        assert!(mean.norm() < 1e-12, "{mean}");
        for s in &stances {
            assert!((s.offset() - DEMO_RADIUS).abs() < 1e-12);
            assert!(s.bearing.abs() < 0.3, "{}", s.bearing);
        }
        assert!(demo_stance(&spec, 4).is_err());
        assert!(stance_at(&spec, -0.1, 0.0).is_err());
        assert!(stance_at(&spec, 0.1, f64::NAN).is_err());
        // The grid: between and beyond the demonstrated radius.
        assert!(OFFSETS.windows(2).all(|w| w[0] < w[1]));
        assert!(OFFSETS.contains(&DEMO_RADIUS) && OFFSETS[OFFSETS.len() - 1] > DEMO_RADIUS);
    }

    #[test]
    fn the_partner_frame_maps_the_partner_axes_to_the_base() {
        let hand = Vector3::new(1.0, -0.3, -0.2);
        let f = partner_frame(&hand, 0.5 * PI).unwrap();
        // The partner's x axis is the base's y axis; the origin the hand.
        let mut local = [0.0; 3];
        f.to_local(&[1.0, 0.7, -0.2], &mut local).unwrap();
        assert!((local[0] - 1.0).abs() < 1e-12 && local[1].abs() < 1e-12 && local[2].abs() < 1e-12);
        assert!((f.a()[(1, 0)] - 1.0).abs() < 1e-12 && f.b()[1] == -0.3);
        assert!(partner_frame(&hand, f64::NAN).is_err());
        assert_eq!(frame_columns(1)[0], "f1_b0");
        assert_eq!(frame_columns(1)[3 + 5], "f1_a12");
        // The demonstration files carry both frames as `fit --frames 2`
        // reads them.
        let mut t = Table::with_header(["x", "y", "z"]);
        t.push(vec![0.5, 0.1, 0.0]).unwrap();
        let with = with_frame_columns(&t, &f).unwrap();
        let (rows, cols) = hsmm::learn::read_frames(&with, 2).unwrap();
        assert_eq!(rows, vec![frames_of(&f).to_vec()]);
        assert_eq!(cols.len(), 24);
    }

    #[test]
    fn the_following_frame_moves_with_the_hand_until_the_grasp() {
        let mut table = Table::with_header(["x", "y", "z", "u0", "u1", "u2"]);
        for t in 0..5 {
            let h = 1.0 - 0.1 * t as f64;
            table.push(vec![0.5, 0.0, 0.0, h, -0.3, 0.0]).unwrap();
        }
        let frame = partner_frame(&Vector3::new(1.0, -0.3, 0.0), 0.2).unwrap();
        let demo = PlaceDemo {
            place: 0,
            speed: Speed::Medium,
            name: "t".into(),
            frame: frame.clone(),
            grasp_gaps: [0.0; 3],
            table,
        };
        let fixed = demo_frames(&demo, false, 2).unwrap();
        assert!(fixed
            .iter()
            .all(|f| f[1] == frame && f[0] == Frame::identity(3)));
        let moving = demo_frames(&demo, true, 2).unwrap();
        let origin = |t: usize| moving[t][1].b()[0];
        assert!((origin(0) - 1.0).abs() < 1e-12 && (origin(2) - 0.8).abs() < 1e-12);
        // After the grasp row the frame stays where the hand let go.
        assert_eq!(moving[3][1], moving[2][1]);
        assert_eq!(moving[4][1], moving[2][1]);
        // Its axes are those seen at the start.
        assert!(moving.iter().all(|f| f[1].a() == frame.a()));
    }

    #[test]
    fn a_failure_is_classed_by_the_plan_and_the_grasp() {
        let partner = partner(&HumanSpec::default(), 0.1, None, 1).unwrap();
        let run = |grasp: Option<f64>, end_error: f64, plan: f64| PlaceRun {
            partner,
            model: 0,
            outcome: Outcome {
                grasp,
                end_error,
                ..Outcome::default()
            },
            goal: [0.0; 3],
            frame: Frame::identity(3),
            plan_closest: plan,
        };
        assert_eq!(run(Some(2.0), 0.01, 0.02).verdict(0.05), Verdict::Success);
        assert_eq!(
            run(Some(2.0), 0.2, 0.02).verdict(0.05),
            Verdict::NotDelivered
        );
        assert_eq!(run(None, 0.01, 0.08).verdict(0.05), Verdict::PlannedOff);
        assert_eq!(run(None, 0.01, 0.03).verdict(0.05), Verdict::Missed);
    }

    #[test]
    fn a_partner_is_the_same_for_both_models_and_at_the_asked_offset() {
        let spec = HumanSpec::default();
        let a = partner(&spec, 0.2, None, 42).unwrap();
        assert_eq!(a, partner(&spec, 0.2, None, 42).unwrap());
        assert!((a.stance.offset() - 0.2).abs() < 1e-12);
        assert_ne!(
            a.direction,
            partner(&spec, 0.2, None, 43).unwrap().direction
        );
        // A given direction keeps the rest of the draw.
        let b = partner(&spec, 0.2, Some(1.0), 42).unwrap();
        assert_eq!(
            (b.direction, b.seed, b.bearing_error),
            (1.0, a.seed, a.bearing_error)
        );
        assert!(partner(&spec, f64::INFINITY, None, 1).is_err());
    }
}
