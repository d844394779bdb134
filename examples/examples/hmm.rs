//! The geometric-duration HMM (`fit::<Gaussian, Geometric>`), from five
//! demonstrations of the tool point to the simulated arm: fit -> reproduce
//! -> the model file and back -> retrieve -> LQR -> the WAM in task space
//! (`src/hmm.rs`).
//!
//! `cargo run -p adhsmm-examples --example hmm [-- SEED [MODEL.json]]`

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seed = args.next().map_or(Ok(7), |s| s.parse())?;
    let save = args.next().map(std::path::PathBuf::from);
    println!("{}", adhsmm_examples::hmm::run(seed, save.as_deref())?);
    if let Some(path) = save {
        println!("model file written to {}", path.display());
    }
    Ok(())
}
