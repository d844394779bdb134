//! Sensor faults (the policy of `online::fault`): each rule against the
//! strict step fed what the rule says, a property test over random fault
//! sequences on a double integrator, one on the simulated WAM with a random
//! fault schedule, and (ignored: release) a 1-hour run at 500 Hz.

mod arm;
mod common;
use lqr::DoubleIntegrator;
use online::{Faults, InputUse, OnlineController, OnlineOptions, SafeStop, Sample};
use proptest::prelude::*;

fn controller(
    model: &hsmm::Adhsmm,
    hold: usize,
) -> OnlineController<'_, gauss::Gaussian, duration::DurationKind> {
    let options = OnlineOptions::new(1e-3)
        .unwrap()
        .with_window(4, 12)
        .unwrap()
        .with_input_hold(hold);
    OnlineController::new(model, common::retriever(model), options).unwrap()
}

const OBS: [f64; 6] = [0.0, 0.0, 0.2, 0.0, 0.0, 0.0];

#[test]
fn a_missing_or_bad_observation_steps_the_filter_without_it() {
    let model = common::model();
    let (mut a, mut b) = (controller(&model, 5), controller(&model, 5));
    let xi = [0.0; 6];
    let nan = [f64::NAN; 6];
    let huge = [1e300; 6];
    let cases = [
        Some(Sample::Missing),
        Some(Sample::Fresh(&nan)),
        Some(Sample::Stale(&OBS)),
        Some(Sample::Fresh(&huge)),
    ];
    for (t, obs) in cases.into_iter().enumerate() {
        let u = [1.0, 0.1 * t as f64];
        let got = a.step_sensed(obs, Sample::Fresh(&u), &xi).unwrap();
        assert!(got.faults.observation_skipped, "{obs:?}");
        let (h, command) = (got.h.to_vec(), got.command.to_vec());
        let want = b.step(None, &u, &xi).unwrap();
        assert_eq!((&h[..], &command[..]), (want.h, want.command), "{obs:?}");
    }
    // A good observation is used, as by the strict step.
    let got = a
        .step_sensed(Some(Sample::Fresh(&OBS)), Sample::Fresh(&[1.0, 0.0]), &xi)
        .unwrap();
    assert!(got.faults.is_none());
    let h = got.h.to_vec();
    assert_eq!(&h[..], b.step(Some(&OBS), &[1.0, 0.0], &xi).unwrap().h);
    // Without observations by design nothing is skipped.
    let got = a
        .step_sensed(None, Sample::Fresh(&[1.0, 0.0]), &xi)
        .unwrap();
    assert_eq!(got.faults, Faults::NONE);
}

#[test]
fn a_failed_input_is_held_then_falls_back() {
    let model = common::model();
    let hold = 3;
    let (mut a, mut b) = (controller(&model, hold), controller(&model, hold));
    a.set_input_range(&[-1.0, -1.0], &[2.0, 1.0]).unwrap();
    let xi = [0.0; 6];
    let last = [1.0, 0.2];
    let fallback = [0.5, 0.0];
    a.step_sensed(None, Sample::Fresh(&last), &xi).unwrap();
    b.step(None, &last, &xi).unwrap();
    // Without a fallback the last valid input stays past the hold.
    let spike = [1.0, 40.0];
    let nan = [f64::NAN, 0.0];
    let bad = [
        Sample::Missing,
        Sample::Fresh(&nan),
        Sample::Fresh(&spike),
        Sample::Stale(&[0.3, 0.3]),
        Sample::Missing,
    ];
    for (k, s) in bad.into_iter().enumerate() {
        let got = a.step_sensed(None, s, &xi).unwrap();
        let use_ = got.faults.input;
        let command = got.command.to_vec();
        let expected = if k < hold {
            InputUse::Held { age: k + 1 }
        } else {
            InputUse::Fallback
        };
        assert_eq!(use_, expected, "{s:?}");
        assert_eq!(&command[..], b.step(None, &last, &xi).unwrap().command);
    }
    // With a fallback, past the hold the durations are conditioned on it.
    a.set_fallback_input(&fallback).unwrap();
    let got = a.step_sensed(None, Sample::Missing, &xi).unwrap();
    assert_eq!(got.faults.input, InputUse::Fallback);
    let command = got.command.to_vec();
    assert_eq!(&command[..], b.step(None, &fallback, &xi).unwrap().command);
    // A fresh valid input ends the fault.
    let got = a.step_sensed(None, Sample::Fresh(&last), &xi).unwrap();
    assert!(got.faults.is_none());
    assert!(a.set_fallback_input(&[f64::NAN, 0.0]).is_err());
    assert!(a.set_input_range(&[1.0, 0.0], &[0.0, 1.0]).is_err());
    assert!(a.set_input_range(&[0.0], &[1.0]).is_err());
}

#[test]
fn no_input_yet_is_a_safe_stop_and_a_bad_plant_state_too() {
    let model = common::model();
    let mut a = controller(&model, 3);
    let xi = [0.1, 0.2, 0.3, 0.4, -0.8, 0.0];
    let got = a.step_sensed(None, Sample::Missing, &xi).unwrap();
    assert_eq!(got.faults.safe_stop, Some(SafeStop::NoInput));
    assert_eq!(got.faults.input, InputUse::None);
    assert_eq!(got.command, &[-0.4 / common::DT, 0.8 / common::DT, 0.0][..]);
    assert_eq!(&got.reference[..3], &xi[..3], "hold where it is");
    assert_eq!(a.filter().steps(), 0, "the filter waits");
    let mut poisoned = xi;
    poisoned[1] = f64::NAN;
    let got = a
        .step_sensed(None, Sample::Fresh(&[1.0, 0.0]), &poisoned)
        .unwrap();
    assert_eq!(got.faults.safe_stop, Some(SafeStop::PlantState));
    assert_eq!(got.command, &[-0.4 / common::DT, 0.8 / common::DT, 0.0][..]);
    poisoned[4] = f64::INFINITY;
    let got = a
        .step_sensed(None, Sample::Fresh(&[1.0, 0.0]), &poisoned)
        .unwrap();
    assert_eq!(got.command, &[-0.4 / common::DT, 0.0, 0.0][..]);
    assert_eq!(a.filter().steps(), 2, "the filter and plan go on");
    // Wiring errors stay errors.
    assert!(a.step_sensed(None, Sample::Fresh(&[1.0]), &xi).is_err());
    assert!(a
        .step_sensed(Some(Sample::Stale(&[0.0; 5])), Sample::Missing, &xi)
        .is_err());
    assert!(a.step_sensed(None, Sample::Missing, &xi[..4]).is_err());
}

#[test]
fn commands_are_clipped_to_the_limit() {
    let model = common::model();
    let options = OnlineOptions::new(1e-3)
        .unwrap()
        .with_max_command(0.5)
        .unwrap();
    assert!(OnlineOptions::new(1e-3)
        .unwrap()
        .with_max_command(0.0)
        .is_err());
    assert!(OnlineOptions::new(1e-3)
        .unwrap()
        .with_max_command(f64::NAN)
        .is_err());
    let mut a = OnlineController::new(&model, common::retriever(&model), options).unwrap();
    let far = [5.0, -5.0, 5.0, 0.0, 0.0, 0.0];
    let got = a
        .step_sensed(None, Sample::Fresh(&[1.0, 0.0]), &far)
        .unwrap();
    assert!(got.faults.command_clipped);
    assert!(got.command.iter().all(|c| c.abs() <= 0.5) && got.command.contains(&0.5));
}

/// Any f64, the extremes and the specials weighted up.
fn any_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e3f64..1e3,
        any::<f64>(),
        Just(f64::MAX),
        Just(-f64::MAX),
        Just(f64::MIN_POSITIVE / 4.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(1e308),
        Just(-1.7e308),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Plant states across the whole f64 range (and observations, through
    /// the sensed step): every command either step returns is finite and
    /// within the limit, the default one included; a plant state that is
    /// not finite is refused by the strict step.
    #[test]
    fn commands_are_finite_and_limited_whatever_the_plant_state(
        states in proptest::collection::vec(proptest::collection::vec(any_value(), 6), 1..6),
        limit in prop_oneof![Just(None), (1e-3f64..1e3).prop_map(Some)],
    ) {
        let model = common::model();
        let mut options = OnlineOptions::new(1e-3).unwrap().with_window(4, 12).unwrap();
        if let Some(max) = limit {
            options = options.with_max_command(max).unwrap();
        }
        let max = limit.unwrap_or(f64::MAX);
        let retriever = common::retriever(&model);
        let mut strict = OnlineController::new(&model, retriever.clone(), options).unwrap();
        let mut sensed = OnlineController::new(&model, retriever, options).unwrap();
        for xi in &states {
            let obs = Sample::Fresh(&xi[..]);
            let got = sensed.step_sensed(Some(obs), Sample::Fresh(&[1.0, 0.0]), xi).unwrap();
            prop_assert!(got.command.iter().all(|c| c.is_finite() && c.abs() <= max), "{:?} -> {:?}", xi, got.command);
            match strict.step(None, &[1.0, 0.0], xi) {
                Ok(got) => prop_assert!(got.command.iter().all(|c| c.is_finite() && c.abs() <= max), "{:?} -> {:?}", xi, got.command),
                Err(e) => prop_assert!(xi.iter().any(|v| !v.is_finite()), "{:?}: {}", xi, e),
            }
        }
    }
}

#[test]
fn huge_finite_plant_states_give_finite_commands_by_default() {
    let model = common::model();
    let options = OnlineOptions::new(1e-3).unwrap();
    let mut a = OnlineController::new(&model, common::retriever(&model), options).unwrap();
    for xi in [
        [1e308, 0.0, 0.0, 1e308, 0.0, 0.0],
        [1.7e308, 0.0, 0.0, -1.7e308, 0.0, 0.0],
        [1e308, -1e308, 0.0, 0.0, 0.0, 0.0],
    ] {
        let got = a.step(None, &[1.0, 0.0], &xi).unwrap();
        assert!(
            got.command.iter().all(|c| c.is_finite()),
            "{xi:?} -> {:?}",
            got.command
        );
    }
}

/// A fault of one period of the property test.
#[derive(Debug, Clone, Copy)]
enum Fault {
    None,
    ObsMissing,
    ObsNan,
    InputMissing,
    InputNan,
    InputSpike,
    InputStale,
    PlantNan,
}

fn fault() -> impl Strategy<Value = Fault> {
    prop_oneof![
        6 => Just(Fault::None),
        1 => Just(Fault::ObsMissing),
        1 => Just(Fault::ObsNan),
        1 => Just(Fault::InputMissing),
        1 => Just(Fault::InputNan),
        1 => Just(Fault::InputSpike),
        1 => Just(Fault::InputStale),
        1 => Just(Fault::PlantNan),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Random fault sequences on a double integrator: finite commands within
    /// the limit, and each period's report is the policy's.
    #[test]
    fn random_faults_give_finite_limited_commands_and_the_documented_report(
        faults in proptest::collection::vec(fault(), 1..80),
        hold in 0usize..6,
        max in 0.2f64..5.0,
    ) {
        let model = common::model();
        let options = OnlineOptions::new(1e-3).unwrap().with_window(4, 12).unwrap()
            .with_input_hold(hold).with_max_command(max).unwrap();
        let mut ctrl = OnlineController::new(&model, common::retriever(&model), options).unwrap();
        ctrl.set_input_range(&[-1.0, -1.0], &[2.0, 1.0]).unwrap();
        let plant = DoubleIntegrator::new(3, common::DT).unwrap();
        let mut xi = [0.0; 6];
        let (mut valid_seen, mut age) = (false, 0usize);
        for (t, f) in faults.iter().enumerate() {
            let u = [1.0 - t as f64 / 80.0, 0.3 * (t as f64 * 0.2).sin()];
            let obs = [xi[0], xi[1], xi[2], xi[3], xi[4], xi[5]];
            let (nan6, nan2, spike) = ([f64::NAN; 6], [f64::NAN, 0.0], [u[0], 7.0]);
            let observation = match f {
                Fault::ObsMissing => Sample::Missing,
                Fault::ObsNan => Sample::Fresh(&nan6),
                _ => Sample::Fresh(&obs),
            };
            let input = match f {
                Fault::InputMissing => Sample::Missing,
                Fault::InputNan => Sample::Fresh(&nan2),
                Fault::InputSpike => Sample::Fresh(&spike),
                Fault::InputStale => Sample::Stale(&u),
                _ => Sample::Fresh(&u),
            };
            let plant_state = if matches!(f, Fault::PlantNan) { [f64::NAN; 6] } else { xi };
            let step = ctrl.step_sensed(Some(observation), input, &plant_state).unwrap();
            prop_assert!(step.command.iter().all(|c| c.is_finite() && c.abs() <= max), "{:?}", step.command);
            prop_assert!(step.h.iter().all(|v| v.is_finite()));
            // The policy, written out.
            let input_ok = !matches!(f, Fault::InputMissing | Fault::InputNan | Fault::InputSpike | Fault::InputStale);
            let expected = if input_ok {
                (valid_seen, age) = (true, 0);
                InputUse::Fresh
            } else if matches!(f, Fault::InputStale) && !valid_seen {
                (valid_seen, age) = (true, 1);
                if hold >= 1 { InputUse::Held { age: 1 } } else { InputUse::Fallback }
            } else {
                age += 1;
                match (valid_seen, age <= hold) {
                    (true, true) => InputUse::Held { age },
                    (true, false) => InputUse::Fallback,
                    (false, _) => InputUse::None,
                }
            };
            prop_assert_eq!(step.faults.input, expected);
            let stop = match (f, expected) {
                (_, InputUse::None) => Some(SafeStop::NoInput),
                (Fault::PlantNan, _) => Some(SafeStop::PlantState),
                _ => None,
            };
            prop_assert_eq!(step.faults.safe_stop, stop);
            if expected != InputUse::None {
                prop_assert_eq!(step.faults.observation_skipped, matches!(f, Fault::ObsMissing | Fault::ObsNan));
            }
            let nu = [step.command[0], step.command[1], step.command[2]];
            plant.step(&mut xi, &nu).unwrap();
            prop_assert!(xi.iter().all(|v| v.is_finite()));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    /// The WAM under a random fault schedule (tracker losses of 0.5-2 s,
    /// drops, freezes, NaN frames, force spikes, NaN joints) for 3 s:
    /// torques finite and within limits, commands within the limit, a safe
    /// stop exactly when the plant state is not finite, a held or fallback
    /// input exactly when the input sample is not valid.
    #[test]
    fn the_arm_survives_random_sensor_faults(seed in 0u64..1_000_000, count in 1usize..12) {
        let model = arm::model();
        let faults = robot_sim::FaultSchedule::random(&mut gauss::Rng::new(seed), 3.0, count);
        let run = arm::run(&model, faults, 3.0, seed, |xi, valid, step| {
            let finite = xi.iter().all(|v| v.is_finite());
            assert_eq!(step.faults.safe_stop.is_some(), !finite, "{:?}", step.faults);
            assert_eq!(step.faults.observation_skipped, !finite);
            assert_eq!(step.faults.input == InputUse::Fresh, valid, "{:?}", step.faults);
        });
        prop_assert!(run.max_abs_command <= arm::MAX_COMMAND);
        prop_assert!(run.max_abs_torque.is_finite());
        prop_assert_eq!(run.steps, 75);
    }
}

/// Peak and current resident memory (kB) from /proc/self/status.
fn memory_kb() -> (u64, u64) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            .unwrap_or(0)
    };
    (field("VmHWM:"), field("VmRSS:"))
}

/// One hour at 500 Hz (1.8 M arm steps, 90 000 controller steps) under a
/// fault every ~10 s: finite throughout, resident memory flat after the
/// first minute. Release only:
/// `cargo test -p adhsmm-online --release --test faults -- --ignored --nocapture one_hour`.
#[test]
#[ignore]
fn one_hour_at_500_hz_stays_finite_with_flat_memory() {
    let model = arm::model();
    let seconds = 3600.0;
    let faults = robot_sim::FaultSchedule::random(&mut gauss::Rng::new(2016), seconds, 360);
    // A warm-up minute, then the hour, memory read between.
    let clock = std::time::Instant::now();
    arm::run(&model, faults.clone(), 60.0, 7, |_, _, _| {});
    let (_, after_minute) = memory_kb();
    let run = arm::run(&model, faults, seconds, 7, |xi, _, step| {
        assert!(step.command.iter().all(|c| c.is_finite()));
        assert!(step.h.iter().all(|v| v.is_finite()) && xi.len() == 4);
    });
    let (peak, end) = memory_kb();
    let elapsed = clock.elapsed().as_secs_f64();
    println!(
        "1 h + 1 min simulated in {elapsed:.1} s: {} controller steps, {} held, {} fallback, {} safe stops, {} skipped observations, {} states visited; max |nu| {:.3}, max |tau| {:.2} N m; RSS {after_minute} kB after the minute, {end} kB at the end, peak {peak} kB",
        run.steps, run.held, run.fallback, run.safe_stops, run.skipped, run.states_visited, run.max_abs_command, run.max_abs_torque
    );
    assert_eq!(run.steps, 90_000);
    assert_eq!(run.states_visited, 3);
    assert!(
        end <= after_minute + 1024,
        "RSS grew {after_minute} -> {end} kB"
    );
}

#[test]
fn a_scripted_fault_sequence_on_the_arm_gets_each_documented_behaviour() {
    use robot_sim::{FaultSchedule, FaultWindow, SensorFault};
    let w = |fault, start, end| FaultWindow { fault, start, end };
    let faults = FaultSchedule::new(vec![
        w(SensorFault::MocapDrop, 0.5, 2.0), // the tracker lost for 1.5 s
        w(SensorFault::JointNan, 2.5, 2.52),
        w(SensorFault::ForceSpike(300.0), 3.0, 3.05),
        w(SensorFault::MocapFreeze, 3.5, 3.8),
        w(SensorFault::MocapNan, 4.0, 4.03),
    ])
    .unwrap();
    let mut uses = Vec::new();
    let run = arm::run(&arm::model(), faults, 5.0, 3, |_, _, step| {
        uses.push(step.faults.input)
    });
    // 1.5 s lost: held 12 periods (0.48 s), then the fallback input.
    let lost = &uses[14..50];
    assert!(matches!(lost[0], InputUse::Held { .. }), "{lost:?}");
    assert!(lost.contains(&InputUse::Held { age: arm::HOLD }));
    assert!(
        lost.iter().filter(|&&u| u == InputUse::Fallback).count() >= 20,
        "{lost:?}"
    );
    assert_eq!(uses[60], InputUse::Fresh);
    assert!(run.safe_stops >= 1 && run.skipped >= 1, "{run:?}");
    assert!(run.held > arm::HOLD && run.fallback >= 20, "{run:?}");
    assert_eq!(run.states_visited, 3);
    assert!(run.max_abs_command <= arm::MAX_COMMAND && run.max_abs_torque.is_finite());
}

/// The default limit of `from_model`: the model's command bound, which a
/// plant state far off the task's region reaches and no further.
#[test]
fn from_model_limits_commands_to_the_models_bound() {
    let nb_deriv = gauss::NbDeriv::new(2).unwrap();
    let model = hsmm::Model::new(common::model(), nb_deriv, common::DT).unwrap();
    let bound = online::command_bound(model.emissions(), 2, common::DT);
    // Positions span 0.46 (+- 3 sd of 0.01 around 0..0.4), velocities 0.6.
    let expected = 10.0 * (0.46 / (common::DT * common::DT) + 0.6 / common::DT);
    assert!(
        (bound - expected).abs() < 1e-9 * expected,
        "{bound} vs {expected}"
    );
    let mut ctrl = OnlineController::from_model(&model, OnlineOptions::new(1e-3).unwrap()).unwrap();
    let mut far = vec![1e300; 6];
    far[3..].fill(0.0);
    let step = ctrl.step(None, &[0.5, 0.3], &far).unwrap();
    assert!(
        step.command.iter().all(|c| c.abs() == bound),
        "{:?}",
        step.command
    );
}
