//! An online step allocates nothing once the controller has run one step,
//! with an input that changes every step (durations re-conditioned).

mod common;
use online::{OnlineController, OnlineOptions};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Counts the allocations of the threads that opted in (the test's own), so
/// that the test harness's threads do not count.
struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
thread_local! {
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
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
    let first = ALLOCATIONS.load(Ordering::SeqCst);
    nu.copy_from_slice(ctrl.step(None, &u, &xi).unwrap().command);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(before > first, "the counter sees the first step's buffers");
    let mut states = 0;
    for t in 1..300 {
        u = [1.0 - t as f64 / 300.0, 0.3 * (t as f64 * 0.1).sin()];
        plant.step(&mut xi, &nu).unwrap();
        let step = ctrl.step(None, &u, &xi).unwrap();
        nu.copy_from_slice(step.command);
        states += step.state;
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(states > 0 && nu.iter().all(|v| v.is_finite()));
    assert_eq!(after - before, 0, "allocations during 299 online steps");
}
