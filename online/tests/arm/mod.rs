//! The online controller on the simulated WAM under sensor faults: a
//! cyclic three-state ADHSMM over joints 6 and 7 (`[q6, q7, dq6, dq7]`),
//! durations conditioned on `[hand distance, wrist force]`, the hand seen
//! by a 30 Hz motion capture, joints and wrist from the world, all under a
//! [`FaultSchedule`].

use duration::{DurationKind, GmmDuration};
use gauss::{Gaussian, Gmm, Rng};
use hsmm::Adhsmm;
use nalgebra::Vector3;
use online::{InputUse, OnlineController, OnlineOptions, SafeStop, Sample};
use robot_sim::sensors::{MocapReading, MotionCapture};
use robot_sim::world::barrett_hand;
use robot_sim::{Arm, ArmModel, FaultSchedule, Space, Tracker, Vector7, World, DEFAULT_DT};
use trajectory::Retriever;

pub const DT: f64 = 0.04;
/// The command limit (rad/s^2).
pub const MAX_COMMAND: f64 = 20.0;
/// Input hold (periods): 0.5 s.
pub const HOLD: usize = 12;

pub fn start() -> Vector7 {
    Vector7::from([0.0, 0.6, 0.0, 1.7, 0.0, -0.73, 0.4])
}

/// States 0.15 rad apart on joint 6, cycling 0 -> 1 -> 2 -> 0, each about
/// 12 steps at a hand 0.5 m away, longer when the hand is farther.
pub fn model() -> Adhsmm {
    let q0 = start();
    let emission = |k: f64| {
        let mut cov = vec![0.0; 16];
        for i in 0..4 {
            cov[i * 5] = if i < 2 { 1e-4 } else { 1e-2 };
        }
        Gaussian::from_slices(&[q0[5] + 0.15 * k, q0[6] - 0.1 * k, 0.0, 0.0], &cov).unwrap()
    };
    let duration = || {
        let joint = Gaussian::from_slices(
            &[0.5, 0.0, 12f64.ln()],
            &[0.04, 0.0, 0.02, 0.0, 25.0, 0.0, 0.02, 0.0, 0.02],
        )
        .unwrap();
        DurationKind::from(GmmDuration::new(Gmm::new(vec![1.0], vec![joint]).unwrap()).unwrap())
    };
    Adhsmm::new(
        vec![1.0, 0.0, 0.0],
        vec![
            vec![0.0, 1.0, 0.0],
            vec![0.0, 0.0, 1.0],
            vec![1.0, 0.0, 0.0],
        ],
        vec![emission(0.0), emission(1.0), emission(2.0)],
        vec![duration(), duration(), duration()],
    )
    .unwrap()
}

/// What a run saw.
#[derive(Debug, Default)]
pub struct Run {
    pub steps: usize,
    pub held: usize,
    pub fallback: usize,
    pub safe_stops: usize,
    pub skipped: usize,
    pub max_abs_command: f64,
    pub max_abs_torque: f64,
    pub states_visited: usize,
}

/// The partner's hand: a slow circle 0.5 m out.
fn hand(t: f64) -> Vector3<f64> {
    Vector3::new(0.5 + 0.1 * (0.5 * t).sin(), 0.1 * (0.5 * t).cos(), 1.0)
}

/// Runs `seconds` of simulated time under `faults`; `check` sees each
/// control step's plant state, input sample validity and result.
pub fn run(
    model: &Adhsmm,
    faults: FaultSchedule,
    seconds: f64,
    seed: u64,
    mut check: impl FnMut(&[f64], bool, &online::OnlineStep<'_>),
) -> Run {
    let q0 = start();
    let arm = Arm::new(ArmModel::wam7(), q0, DEFAULT_DT).unwrap();
    let mut world = World::new(arm, barrett_hand(), seed).unwrap();
    world.set_faults(faults.clone());
    let tracker = Tracker::new(Space::Joint(vec![5, 6]), DT, DEFAULT_DT, q0).unwrap();
    let retriever = Retriever::new(model.emissions(), 2, DT).unwrap();
    let options = OnlineOptions::new(1e-2)
        .unwrap()
        .with_window(5, 25)
        .unwrap()
        .with_input_hold(HOLD)
        .with_max_command(MAX_COMMAND)
        .unwrap();
    let mut ctrl = OnlineController::new(model, retriever, options).unwrap();
    ctrl.set_fallback_input(&[0.5, 0.0]).unwrap();
    ctrl.set_input_range(&[0.0, -50.0], &[3.0, 50.0]).unwrap();
    let mut mocap = MotionCapture::new(30.0, 5e-4, 0.0, 0.0).unwrap();
    let mut rng = Rng::new(seed ^ 0x5eed);
    let base = Vector3::new(0.0, 0.0, 1.0);
    let tare = world.read_wrench().unwrap().force.z;
    let mut xi = [0.0; 4];
    let mut out = Run::default();
    let mut seen = [false; 3];
    let steps = (seconds / DT).round() as usize;
    for _ in 0..steps {
        let force = world.read_wrench().unwrap().force.z - tare;
        let u = |p: Vector3<f64>| [(p - base).norm(), force];
        let (values, stale) = match mocap.reading() {
            MocapReading::Fresh(p) => (Some(u(p)), false),
            MocapReading::Repeated(p) => (Some(u(p)), true),
            MocapReading::Dropped => (None, false),
        };
        let input = match (&values, stale) {
            (Some(v), false) => Sample::Fresh(v),
            (Some(v), true) => Sample::Stale(v),
            (None, _) => Sample::Missing,
        };
        let valid = !stale
            && values.is_some_and(|v| v[0].is_finite() && (0.0..=3.0).contains(&v[0]))
            && (-50.0..=50.0).contains(&force);
        let (q, qd) = world.measured();
        if tracker.state(world.arm().model(), q, qd, &mut xi).is_err() {
            xi = [f64::NAN; 4];
        }
        let step = ctrl
            .step_sensed(Some(Sample::Fresh(&xi)), input, &xi)
            .unwrap();
        check(&xi, valid, &step);
        out.steps += 1;
        out.held += usize::from(matches!(step.faults.input, InputUse::Held { .. }));
        out.fallback += usize::from(step.faults.input == InputUse::Fallback);
        out.safe_stops += usize::from(step.faults.safe_stop.is_some());
        out.skipped += usize::from(step.faults.observation_skipped);
        seen[step.state] = true;
        for c in step.command {
            out.max_abs_command = out.max_abs_command.max(c.abs());
        }
        assert!(
            step.faults.safe_stop != Some(SafeStop::NoInput),
            "the fallback input is set"
        );
        let nu = [step.command[0], step.command[1]];
        // The torque loop of Tracker::advance, with the torques checked.
        for _ in 0..tracker.substeps() {
            let (q, qd) = world.measured_finite();
            let tau = tracker.torque(world.arm().model(), q, qd, &nu).unwrap();
            assert!(tau.iter().all(|v| v.is_finite()), "{tau:?}");
            let limit = world.arm().model().tau_max;
            let applied = tau.zip_map(&limit, |v, l| v.clamp(-l, l));
            for v in applied.iter() {
                out.max_abs_torque = out.max_abs_torque.max(v.abs());
            }
            world.step(&tau).unwrap();
            let t = world.time();
            mocap.update_with(t, &hand(t), &mut rng, &faults).unwrap();
        }
        assert!(world
            .arm()
            .q()
            .iter()
            .chain(world.arm().qd().iter())
            .all(|v| v.is_finite()));
    }
    out.states_visited = seen.iter().filter(|&&s| s).count();
    out
}
