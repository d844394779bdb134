//! A receding-horizon re-plan allocates nothing once the planner exists.

use gauss::Gaussian;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use trajectory::{RecedingHorizon, Retriever};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn replanning_does_not_allocate() {
    let cov = [1e-2, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 100.0];
    let a = Gaussian::from_slices(&[0.0, 0.0, 0.0], &cov).unwrap();
    let b = Gaussian::from_slices(&[1.0, 0.0, 0.0], &cov).unwrap();
    let retriever = Retriever::new(&[a, b], 3, 0.1).unwrap();
    let states: Vec<usize> = (0..300).map(|t| usize::from(t >= 150)).collect();
    let mut planner = RecedingHorizon::new(retriever, 50).unwrap();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut sum = 0.0;
    for step in 0..300 {
        sum += planner
            .plan_at(&states, step, 1.0)
            .unwrap()
            .zeta_row(0)
            .unwrap()[0];
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "allocations during 300 re-plans");
}
