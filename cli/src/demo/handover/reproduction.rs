//! One reproduction of a handover model with a new partner: the online
//! loop (the [`OnlineController`] of a plain or task-parameterised model,
//! the wrist's sense of the object and the hold that gates the transport),
//! and what it records, the [`Outcome`], with its table.

use super::{Condition, Experiment, HandHistory, HandoverInput};
use crate::CliError;
use csv_table::Table;
use duration::DurationKind;
use gauss::{Frame, Gaussian, Rng};
use hsmm::{most_likely_state, Adhsmm, Model, TpGaussian};
use nalgebra::Vector3;
use online::{OnlineController, OnlineOptions, TpController};
use robot_sim::kinematics::Frames;
use robot_sim::{HandPhase, Human, HumanSpec, Space, Tracker, World, DEFAULT_DT};
use trajectory::Retriever;

/// Control weight R = r I of the task-space LQR (m, s).
const R: f64 = 1e-3;
/// Past steps kept in the re-planning window (continuity with what was done).
const PAST: usize = 10;
/// Predicted steps in the re-planning window.
const AHEAD: usize = 50;
/// Longest reproduction (s).
const MAX_TIME: f64 = 12.0;

/// What the online loop runs.
#[derive(Clone, Copy)]
pub(crate) enum Runner<'a> {
    /// A plain model (emissions in the base frame): its HSMM, its retriever
    /// and its period; the durations read the hand in the base frame.
    Plain {
        /// The HSMM.
        hsmm: &'a Adhsmm,
        /// Retrieval over its emissions.
        retriever: &'a Retriever,
        /// The model's period (s).
        dt: f64,
    },
    /// A task-parameterised model in the situation `frames` (the base,
    /// then the partner's as seen at the start); its durations read the
    /// hand seen from `frames[1]`. With `follow`, the partner's frame moves
    /// with the hand seen by motion capture (its axes kept) until the
    /// object has passed.
    Tp {
        /// The model.
        model: &'a Model<TpGaussian, DurationKind>,
        /// The frames at the start.
        frames: &'a [Frame; 2],
        /// Whether the partner's frame follows the hand.
        follow: bool,
    },
}

/// The controller of a [`Runner`].
enum Control<'m> {
    Plain(Box<OnlineController<'m, Gaussian, DurationKind>>),
    Tp(Box<TpController<'m, DurationKind>>),
}

/// What one control period gives: the followed state, `h_t`, the
/// reference `[x, dx]`, the command and whether the task ended.
#[derive(Clone)]
struct Tick {
    state: usize,
    h: Vec<f64>,
    reference: [f64; 6],
    command: [f64; 3],
    ended: bool,
}

impl Tick {
    fn of(step: &online::OnlineStep<'_>) -> Tick {
        let mut reference = [0.0; 6];
        reference.copy_from_slice(&step.reference[..6]);
        let mut command = [0.0; 3];
        command.copy_from_slice(&step.command[..3]);
        Tick {
            state: step.state,
            h: step.h.to_vec(),
            reference,
            command,
            ended: step.ended,
        }
    }
}

/// `d_1^max` of a controller's filter now (steps), and the state the plan
/// holds for the next step.
fn first_dmax_and_next<E: hsmm::Emission>(
    c: &OnlineController<'_, E, DurationKind>,
) -> (f64, Option<usize>) {
    let d1 = c
        .filter()
        .durations()
        .first()
        .map_or(0.0, |d| d.dmax_exact());
    let next = c.window().get(PAST.min(c.steps().max(1) - 1) + 1).copied();
    (d1, next)
}

impl<'m> Control<'m> {
    fn new(runner: &Runner<'m>, options: OnlineOptions) -> Result<Self, CliError> {
        Ok(match *runner {
            Runner::Plain {
                hsmm, retriever, ..
            } => Control::Plain(Box::new(OnlineController::new(
                hsmm,
                retriever.clone(),
                options,
            )?)),
            // The plain controller sets no command bound: neither does this.
            Runner::Tp { model, frames, .. } => Control::Tp(Box::new(TpController::from_model(
                model,
                frames,
                options.with_max_command(f64::MAX)?,
            )?)),
        })
    }

    fn step(&mut self, u: &[f64], xi: &[f64]) -> Result<Tick, CliError> {
        Ok(match self {
            Control::Plain(c) => Tick::of(&c.step(None, u, xi)?),
            Control::Tp(c) => Tick::of(&c.step(None, u, xi)?),
        })
    }

    fn first_dmax_and_next(&self) -> (f64, Option<usize>) {
        match self {
            Control::Plain(c) => first_dmax_and_next(c),
            Control::Tp(c) => first_dmax_and_next(c.controller()),
        }
    }
}

/// One reproduction with a new partner, step by step (model rate).
#[derive(Debug, Clone, Default)]
pub struct Outcome {
    /// Time of each step (s).
    pub t: Vec<f64>,
    /// The followed state (conventions section 3's monotone rule).
    pub states: Vec<usize>,
    /// `argmax_i h_t,i` before the rule.
    pub raw_states: Vec<usize>,
    /// `h_t`.
    pub h: Vec<Vec<f64>>,
    /// The hand seen by motion capture.
    pub hand: Vec<[f64; 3]>,
    /// The reference and the end-effector.
    pub reference: Vec<[f64; 3]>,
    /// The end-effector.
    pub ee: Vec<[f64; 3]>,
    /// When the object passed (s).
    pub grasp: Option<f64>,
    /// Closest approach of the end-effector to the partner's hand (m).
    pub closest: f64,
    /// Time the partner spent stopped and waiting (s).
    pub waiting: f64,
    /// When the partner stopped and when they resumed (s).
    pub stopped_at: Option<f64>,
    /// When the partner resumed (s).
    pub resumed_at: Option<f64>,
    /// When the robot left state 1 (s) and `d_1^max` (s) conditioned on the
    /// hand seen then.
    pub left_first: Option<(f64, f64)>,
    /// End of the reproduction (s) and the end-effector's distance to the
    /// demonstrated destination then (m).
    pub end_time: f64,
    /// Distance from the demonstrated destination at the end (m).
    pub end_error: f64,
    /// The end-effector at the end (m).
    pub end_position: [f64; 3],
    /// RMS of the end-effector's distance to its reference (m).
    pub tracking_rms: f64,
    /// Model steps with a saturated torque.
    pub saturated: usize,
}

impl Outcome {
    /// One model step: its time, followed and most likely state, `h`, the
    /// measured hand, the reference and the end effector `[x, dx]`.
    fn record(
        &mut self,
        t: f64,
        (state, raw, h): (usize, usize, Vec<f64>),
        hand: [f64; 3],
        zeta: &[f64; 6],
        xi: &[f64; 6],
    ) {
        self.t.push(t);
        self.states.push(state);
        self.raw_states.push(raw);
        self.h.push(h);
        self.hand.push(hand);
        self.reference.push([zeta[0], zeta[1], zeta[2]]);
        self.ee.push([xi[0], xi[1], xi[2]]);
    }

    /// What the world shows after a step of `dt`: the grasp, the partner's
    /// stop and resumption, and the closest approach of the true hand and
    /// gripper (not the sensors) before the grasp.
    fn observe(&mut self, world: &World, dt: f64) {
        if self.grasp.is_none() && world.holding_object() {
            self.grasp = Some(world.time());
        }
        if let Some(hp) = world.human().map(|h| h.phase()) {
            if hp == HandPhase::Waiting {
                self.waiting += dt;
                self.stopped_at.get_or_insert(world.time());
            } else if self.stopped_at.is_some() && self.resumed_at.is_none() {
                self.resumed_at = Some(world.time());
            }
        }
        if let Some(true_hand) = world
            .human()
            .filter(|_| self.grasp.is_none())
            .map(|h| *h.position())
        {
            let arm = world.arm();
            let gripper = Frames::new(arm.model(), arm.q()).tool(arm.model());
            self.closest = self.closest.min((true_hand - gripper).norm());
        }
    }

    /// At the end of a run: the closest approach, the tracking RMS over
    /// the run's `err2` and where the run ended.
    fn finish(
        &mut self,
        world: &mut World,
        tracker: &Tracker,
        spec: &HumanSpec,
        err2: f64,
    ) -> Result<(), CliError> {
        if self.grasp.is_some() {
            // The object passed between two model steps, within grasp distance.
            self.closest = self.closest.min(spec.grasp_distance);
        }
        self.tracking_rms = (err2 / self.t.len().max(1) as f64).sqrt();
        self.end_time = world.time();
        let mut xi = [0.0; 6];
        let (q, qd) = world.measured();
        tracker.state(world.arm().model(), q, qd, &mut xi)?;
        self.end_position = [xi[0], xi[1], xi[2]];
        Ok(())
    }

    /// Steps where the followed state went back (0 under conventions section 3's rule).
    pub fn backward_steps(&self) -> usize {
        self.states.windows(2).filter(|w| w[1] < w[0]).count()
    }

    /// Steps where `argmax h_t` went back (what the rule removes).
    pub fn raw_backward_steps(&self) -> usize {
        self.raw_states.windows(2).filter(|w| w[1] < w[0]).count()
    }

    /// Time spent in states `range` (0-based) by the followed sequence (s).
    pub fn time_in(&self, range: std::ops::Range<usize>, dt: f64) -> f64 {
        self.states.iter().filter(|s| range.contains(s)).count() as f64 * dt
    }

    /// The followed sequence as a run-length string, e.g. `0x20 1x6 ...`.
    pub fn runs(&self) -> String {
        let mut out = Vec::new();
        let mut i = 0;
        while i < self.states.len() {
            let s = self.states[i];
            let n = self.states[i..].iter().take_while(|&&x| x == s).count();
            out.push(format!("{}x{n}", s + 1));
            i += n;
        }
        out.join(" ")
    }
}

/// Runs a reproduction of the model of `input` with a partner of
/// condition `c` drawn from `seed`; `gated`: the robot does not enter the
/// transport states before the wrist force-torque sensor feels the object.
pub fn reproduce_with(
    exp: &Experiment,
    input: HandoverInput,
    c: &Condition,
    seed: u64,
    gated: bool,
) -> Result<Outcome, CliError> {
    let spec = HumanSpec {
        stop: c.stop,
        ..exp.teacher.human
    };
    let mut rng = Rng::new(seed);
    let mut world = exp.teacher.setup(&spec, c.speed, &mut rng)?;
    let learned = exp.model(input)?;
    let mut out = reproduce(
        learned.runner(),
        &mut world,
        input,
        &spec,
        gated.then_some((exp.grasp_state, exp.teacher.object.mass)),
    )?;
    out.end_error = (Vector3::from(out.end_position) - exp.teacher.destination).norm();
    Ok(out)
}

/// The reproduction as a table: `t,state,h0..h8,hand_x..,x_ref..,x,y,z,holding`.
pub fn outcome_table(o: &Outcome) -> Result<Table, CliError> {
    let k = o.h.first().map_or(0, Vec::len);
    let mut header = vec!["t".to_string(), "state".into(), "argmax_h".into()];
    header.extend((0..k).map(|i| format!("h{i}")));
    header.extend(
        [
            "hand_x", "hand_y", "hand_z", "x_ref", "y_ref", "z_ref", "x", "y", "z", "holding",
        ]
        .map(String::from),
    );
    let mut table = Table::with_header(header);
    for i in 0..o.t.len() {
        let mut row = vec![o.t[i], o.states[i] as f64, o.raw_states[i] as f64];
        row.extend_from_slice(&o.h[i]);
        row.extend(o.hand[i]);
        row.extend(o.reference[i]);
        row.extend(o.ee[i]);
        let holding = o.grasp.is_some_and(|g| o.t[i] + 0.04 > g);
        row.push(f64::from(u8::from(holding)));
        table.push(row)?;
    }
    Ok(table)
}

/// The wrist force-torque sensor deciding whether the hand holds the
/// object: the vertical force above its value at the start by half the
/// object's weight, on 3 consecutive model steps with the end-effector
/// nearly still (so the hand's own inertia is not taken for a load).
struct ObjectSense {
    baseline: f64,
    threshold: f64,
    count: usize,
}

impl ObjectSense {
    /// Consecutive readings needed.
    const STEPS: usize = 3;
    /// Largest end-effector speed at which a reading counts (m/s).
    const STILL: f64 = 0.1;

    fn new(world: &mut World, object_mass: f64) -> Result<Self, CliError> {
        let n = 25;
        let mut total = 0.0;
        for _ in 0..n {
            total += world.read_vertical_force()?;
        }
        Ok(ObjectSense {
            baseline: total / n as f64,
            threshold: 0.5 * object_mass * 9.81,
            count: 0,
        })
    }

    /// One reading, with the task-space state `xi = [x, dx]`.
    fn read(&mut self, world: &mut World, xi: &[f64; 6]) -> Result<(), CliError> {
        let speed = (xi[3] * xi[3] + xi[4] * xi[4] + xi[5] * xi[5]).sqrt();
        let load = world.read_vertical_force()? - self.baseline;
        if self.count < Self::STEPS {
            self.count = if speed < Self::STILL && load > self.threshold {
                self.count + 1
            } else {
                0
            };
        }
        Ok(())
    }

    fn felt(&self) -> bool {
        self.count >= Self::STEPS
    }
}

/// The online loop: at every model step the hand seen by motion capture is
/// the input of the [`OnlineController`] (filter, predictor, receding
/// retrieval, LQR gain; conventions section 3's monotone state), whose command drives the
/// arm. With a gate `(grasp state, object mass)`, the controller is paused
/// (the arm held at the last reference) when it is about to leave the grasp
/// state before the wrist feels the object, and resumes once it does.
///
/// A model that reads one input more than `input` gives (the choice
/// experiment's transitions) gets the partner's pointing hand there.
pub(crate) fn reproduce(
    runner: Runner<'_>,
    world: &mut World,
    input: HandoverInput,
    spec: &HumanSpec,
    gate: Option<(usize, f64)>,
) -> Result<Outcome, CliError> {
    let dt = match runner {
        Runner::Plain { dt, .. } => dt,
        Runner::Tp { model, .. } => model.dt(),
    };
    let mut pause = Pause {
        feel: ObjectSense::new(world, gate.map_or(0.0, |g| g.1))?,
        grasp: gate.map(|g| g.0),
        paused: false,
        last: None,
    };
    let tracker = Tracker::new(Space::Task, dt, DEFAULT_DT, *world.arm().q())?;
    let options = OnlineOptions::new(R)?.with_window(PAST, AHEAD)?;
    let mut ctrl = Control::new(&runner, options)?;
    // The frame the durations read the hand from, and the frames followed.
    let (hand_frame, mut moving) = match runner {
        Runner::Plain { .. } => (None, None),
        Runner::Tp { frames, follow, .. } => (Some(&frames[1]), follow.then(|| frames.clone())),
    };
    let mut xi = [0.0; 6];
    let mut o = Outcome {
        closest: f64::INFINITY,
        ..Outcome::default()
    };
    let mut history = HandHistory::default();
    let mut err2 = 0.0;
    let start = world.human().map_or(spec.start, |h| *h.start());
    let steps = (MAX_TIME / dt) as usize;
    for _ in 0..steps {
        let t = world.time();
        let hand = world.hand_measured().unwrap_or(start);
        let mut u = duration_input(input, &hand, hand_frame, spec, &mut history)?;
        if let (Some(frames), Control::Tp(c)) = (moving.as_mut(), &mut ctrl) {
            if !world.holding_object() {
                frames[1] = follow_hand(&frames[1], &hand)?;
                c.set_frames(frames.as_slice())?;
            }
        }
        if u.len() < input_dim(&runner) {
            u.push(world.human().map_or(0.0, Human::pointing));
        }
        let (q, qd) = world.measured();
        tracker.state(world.arm().model(), q, qd, &mut xi)?;
        let tick = pause.tick(&mut ctrl, &u, &xi)?;
        let raw = most_likely_state(&tick.h);
        let (d1, next) = ctrl.first_dmax_and_next();
        if o.left_first.is_none() && tick.state > 0 {
            o.left_first = Some((t, d1 * dt));
        }
        pause.after(&tick, next);
        let position = [hand.x, hand.y, hand.z];
        o.record(t, (tick.state, raw, tick.h), position, &tick.reference, &xi);
        err2 += (0..3)
            .map(|i| (xi[i] - tick.reference[i]).powi(2))
            .sum::<f64>();
        let report = tracker.advance(world, &tick.command)?;
        o.saturated += usize::from(report.saturated != 0);
        pause.feel.read(world, &xi)?;

        o.observe(world, dt);
        // The task's natural end (conventions section 8); a paused robot waits until the
        // longest reproduction time.
        if tick.ended {
            break;
        }
    }
    o.finish(world, &tracker, spec, err2)?;
    Ok(o)
}

/// The gate of [`reproduce`]: about to leave the grasp state before the
/// wrist feels the object, the controller is paused, its last state, `h`
/// and reference held and the arm held at that reference, until it does.
struct Pause {
    /// The grasp state (`None`: no gate).
    grasp: Option<usize>,
    /// The wrist's sense of the object.
    feel: ObjectSense,
    /// Whether the controller is paused now.
    paused: bool,
    /// The last period's tick.
    last: Option<Tick>,
}

impl Pause {
    /// This period's tick: the held one while paused (resumed once the
    /// object is felt), else the controller's.
    fn tick(&mut self, ctrl: &mut Control, u: &[f64], xi: &[f64; 6]) -> Result<Tick, CliError> {
        if self.paused && self.feel.felt() {
            self.paused = false;
        }
        match (&self.last, self.paused) {
            (Some(last), true) => Ok(Tick {
                state: last.state,
                h: last.h.clone(),
                reference: last.reference,
                command: hold(&last.reference, xi),
                ended: false,
            }),
            _ => ctrl.step(u, xi),
        }
    }

    /// After `tick`, with the state the plan holds next: pause when that
    /// leaves the grasp state and the object is not felt.
    fn after(&mut self, tick: &Tick, next: Option<usize>) {
        if let Some(g) = self.grasp {
            if !self.paused && tick.state == g && next.is_some_and(|n| n > g) && !self.feel.felt() {
                self.paused = true;
            }
        }
        self.last = Some(tick.clone());
    }
}

/// The durations' input at this step: from the hand in the base frame, or
/// seen from `frame` (a TP model's).
fn duration_input(
    input: HandoverInput,
    hand: &Vector3<f64>,
    frame: Option<&Frame>,
    spec: &HumanSpec,
    history: &mut HandHistory,
) -> Result<Vec<f64>, CliError> {
    Ok(match frame {
        None => input.input(hand, &spec.handover, history),
        Some(f) => {
            let mut local = Vector3::zeros();
            f.to_local(hand.as_slice(), local.as_mut_slice())
                .map_err(|e| CliError::input(format!("the hand in its frame: {e}")))?;
            input.input(&local, &spec.handover, history)
        }
    })
}

/// The command that holds the reference `r` from the state `xi`: a
/// critically damped PD.
fn hold(r: &[f64; 6], xi: &[f64; 6]) -> [f64; 3] {
    let mut nu = [0.0; 3];
    for i in 0..3 {
        nu[i] = HOLD_KP * (r[i] - xi[i]) - HOLD_KD * xi[3 + i];
    }
    nu
}

/// The input dimension of a runner's model.
fn input_dim(runner: &Runner<'_>) -> usize {
    match runner {
        Runner::Plain { hsmm, .. } => hsmm.input_dim(),
        Runner::Tp { model, .. } => model.hsmm().input_dim(),
    }
}

/// `frame` moved to the hand `hand` (its axes kept).
pub(crate) fn follow_hand(frame: &Frame, hand: &Vector3<f64>) -> Result<Frame, CliError> {
    Frame::new(
        frame.a().clone(),
        nalgebra::DVector::from_column_slice(hand.as_slice()),
    )
    .map_err(|e| CliError::input(format!("the partner's frame at the hand: {e}")))
}

/// Gains of the hold while paused (1/s^2, 1/s): critically damped, 0.5 s.
const HOLD_KP: f64 = 16.0;
/// Damping of the hold (1/s).
const HOLD_KD: f64 = 8.0;
