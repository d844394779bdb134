//! The online ticks of `benches/tick.rs` for instruction counts
//! (`valgrind --tool=callgrind target/release/examples/ticks N`): N fresh
//! controllers, each run along the hand path; run with N and 1 and
//! subtract.
use online::OnlineController;
#[path = "../tests/common/handover.rs"]
#[allow(dead_code)]
mod handover;
fn main() {
    let n: usize = std::env::args().nth(1).map_or(1, |s| s.parse().unwrap());
    let model = handover::model();
    let hand = handover::hand_path();
    let xi = [0.0; 6];
    let mut sum = 0.0;
    let mut ctrls: Vec<_> = (0..n)
        .map(|_| OnlineController::from_model(&model, handover::options()).expect("controller"))
        .collect();
    for ctrl in &mut ctrls {
        for u in &hand {
            sum += ctrl.step(None, u, &xi).expect("step").command[0];
        }
    }
    println!("{} ticks, {sum:e}", n * hand.len());
}
