//! An online step allocates nothing once the controller has run one step,
//! with an input that changes every step (durations re-conditioned).

mod common;
use online::{OnlineController, OnlineOptions};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts the allocations of each thread that opted in (a test's own), so
/// that the test harness's threads and the other tests do not count.
struct Counting;
thread_local! {
    static COUNTED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

/// Allocations of this thread since it opted in.
fn allocations() -> usize {
    COUNT.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn online_steps_do_not_allocate() {
    COUNTED.with(|c| c.set(true));
    let model = common::model();
    let options = OnlineOptions::new(1e-3)
        .unwrap()
        .with_window(10, 50)
        .unwrap();
    let mut ctrl = OnlineController::new(&model, common::retriever(&model), options).unwrap();
    let plant = lqr::DoubleIntegrator::new(3, common::DT).unwrap();
    let mut xi = [0.0; 6];
    let mut nu = [0.0; 3];
    let mut u = [1.0, 0.0];
    let first = allocations();
    nu.copy_from_slice(ctrl.step(None, &u, &xi).unwrap().command);
    let before = allocations();
    assert!(before > first, "the counter sees the first step's buffers");
    let mut states = 0;
    for t in 1..300 {
        u = [1.0 - t as f64 / 300.0, 0.3 * (t as f64 * 0.1).sin()];
        plant.step(&mut xi, &nu).unwrap();
        let step = ctrl.step(None, &u, &xi).unwrap();
        nu.copy_from_slice(step.command);
        states += step.state;
    }
    let after = allocations();
    assert!(states > 0 && nu.iter().all(|v| v.is_finite()));
    assert_eq!(after - before, 0, "allocations during 299 online steps");
}

#[test]
fn faulty_steps_do_not_allocate() {
    use online::Sample;
    COUNTED.with(|c| c.set(true));
    let model = common::model();
    let options = OnlineOptions::new(1e-3)
        .unwrap()
        .with_window(10, 50)
        .unwrap()
        .with_input_hold(3)
        .with_max_command(1.0)
        .unwrap();
    let mut ctrl = OnlineController::new(&model, common::retriever(&model), options).unwrap();
    ctrl.set_fallback_input(&[0.5, 0.0]).unwrap();
    ctrl.set_input_range(&[-1.0, -1.0], &[2.0, 1.0]).unwrap();
    let plant = lqr::DoubleIntegrator::new(3, common::DT).unwrap();
    let mut xi = [0.0; 6];
    let mut nu = [0.0; 3];
    nu.copy_from_slice(ctrl.step(None, &[1.0, 0.0], &xi).unwrap().command);
    let before = allocations();
    let nan = [f64::NAN; 6];
    for t in 1..300 {
        let u = [1.0 - t as f64 / 300.0, 0.3 * (t as f64 * 0.1).sin()];
        let spike = [u[0], 9.0];
        plant.step(&mut xi, &nu).unwrap();
        let (input, observation, plant_state) = match t % 7 {
            0 => (Sample::Missing, Sample::Fresh(&xi), &xi),
            1 => (Sample::Fresh(&spike), Sample::Missing, &xi),
            2 => (Sample::Stale(&u), Sample::Fresh(&nan), &nan),
            _ => (Sample::Fresh(&u), Sample::Stale(&xi), &xi),
        };
        let step = ctrl
            .step_sensed(Some(observation), input, plant_state)
            .unwrap();
        nu.copy_from_slice(step.command);
    }
    let after = allocations();
    assert!(nu.iter().all(|v| v.is_finite()));
    assert_eq!(after - before, 0, "allocations during 299 faulty steps");
}
