//! One `hsmm::fit` of the handover demonstrations (those of `benches/fit.rs`),
//! for instruction counts: `valgrind --tool=callgrind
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
    println!("{}", fitted.model.num_states());
}
