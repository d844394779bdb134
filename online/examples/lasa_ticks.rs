//! The online ticks of `benches/tick.rs`'s long-duration group for
//! instruction counts (`valgrind --tool=callgrind
//! target/release/examples/lasa_ticks N`): N fresh controllers on the LASA
//! Sshape model (K = 12, `data/lasa/Sshape/model_k12.json`), each stepped
//! with a demonstration's observations; run with N and 1 and subtract.
use online::OnlineController;
#[path = "../tests/common/lasa.rs"]
mod lasa;

fn main() {
    let n: usize = std::env::args().nth(1).map_or(1, |s| s.parse().unwrap());
    let (model, obs) = lasa::model_and_observations();
    let options = online::OnlineOptions::new(lasa::R).expect("options");
    let mut sum = 0.0;
    let mut ctrls: Vec<_> = (0..n)
        .map(|_| OnlineController::from_model(&model, options).expect("controller"))
        .collect();
    for ctrl in &mut ctrls {
        for z in &obs {
            sum += ctrl.step(Some(z), &[], z).expect("step").command[0];
        }
    }
    println!("{} ticks, {sum:e}", n * obs.len());
}
