//! One `hsmm::fit` of the handover demonstrations (those of `benches/fit.rs`):
//! its iterations and objective, and for instruction counts `valgrind --tool=callgrind
//! target/release/examples/fit_once`.
use duration::DurationKind;
use gauss::Gaussian;
#[path = "../tests/common/handover.rs"]
#[allow(dead_code)]
mod handover;
fn main() {
    let demos = handover::demonstrations();
    let options = handover::fit_options();
    let fitted = hsmm::fit::<Gaussian, DurationKind>(&demos, &options).expect("fit");
    println!(
        "{} states, {} iterations, objective {:.6}",
        fitted.model.num_states(),
        fitted.history.len() - 1,
        fitted.history.last().copied().unwrap_or(f64::NAN)
    );
}
