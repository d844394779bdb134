//! A receding-horizon re-plan allocates nothing once the planner exists.

use gauss::alloc_count::{allocations, CountingAllocator};
use gauss::Gaussian;
use trajectory::{RecedingHorizon, Retriever};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn replanning_does_not_allocate() {
    let cov = [1e-2, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 100.0];
    let a = Gaussian::from_slices(&[0.0, 0.0, 0.0], &cov).unwrap();
    let b = Gaussian::from_slices(&[1.0, 0.0, 0.0], &cov).unwrap();
    let retriever = Retriever::new(&[a, b], 3, 0.1).unwrap();
    let states: Vec<usize> = (0..300).map(|t| usize::from(t >= 150)).collect();
    let (planner, built) = allocations(|| RecedingHorizon::new(retriever, 50).unwrap());
    assert!(built > 0, "the counter sees the planner's buffers");
    let mut planner = planner;
    let (sum, n) = allocations(|| {
        let mut sum = 0.0;
        for step in 0..300 {
            sum += planner
                .plan_at(&states, step, 1.0)
                .unwrap()
                .zeta_row(0)
                .unwrap()[0];
        }
        sum
    });
    assert!(sum.is_finite());
    assert_eq!(n, 0, "allocations during 300 re-plans");
}
