//! The user's model of `user_model` (Student-t emissions, tabulated
//! durations) driving joints 6 and 7 of the WAM online: every 0.04 s
//! `online::OnlineController` filters the arm's own `[q, dq]`, predicts,
//! re-plans and commands, until the task's natural end
//! (`src/online_loop.rs`).
//!
//! `cargo run -p adhsmm-examples --example online [-- SEED]`

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seed = std::env::args().nth(1).map_or(Ok(7), |s| s.parse())?;
    println!("{}", adhsmm_examples::online_loop::run(seed)?);
    Ok(())
}
