//! A user's own task frames: reaches to objects placed anew in every
//! demonstration, learned by a task-parameterised ADHSMM and driven by
//! `online::TpController` to objects where no demonstration put one
//! (`src/task_frames.rs`).
//!
//! `cargo run -p adhsmm-examples --example task_frames [-- SEED]`

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seed = std::env::args().nth(1).map_or(Ok(5), |s| s.parse())?;
    println!("{}", adhsmm_examples::task_frames::run(seed)?);
    Ok(())
}
