//! A user's own emission (a Student-t, `src/student_t.rs`) and duration
//! model (a table of probabilities, `src/duration_table.rs`), from five
//! demonstrations to the simulated arm: fit -> reproduce -> retrieve -> LQR
//! -> joints 6 and 7 of the WAM (`src/user_model.rs`).
//!
//! `cargo run -p adhsmm-examples --example user_model [-- SEED]`

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seed = std::env::args().nth(1).map_or(Ok(7), |s| s.parse())?;
    println!("{}", adhsmm_examples::user_model::run(seed)?);
    Ok(())
}
