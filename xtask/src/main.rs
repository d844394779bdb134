//! Developer tasks: `cargo xtask ci` runs exactly what CI runs (`.ci/run`);
//! `cargo xtask bench [FILTER]` runs every criterion bench of the workspace.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

fn workspace_root() -> PathBuf {
    // xtask/ sits at the root of the workspace.
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

fn status(cmd: &mut Command) -> ExitCode {
    match cmd.status() {
        Ok(s) if s.success() => ExitCode::SUCCESS,
        Ok(s) => {
            eprintln!("xtask: {cmd:?} failed: {s}");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("xtask: cannot run {cmd:?}: {e}");
            ExitCode::FAILURE
        }
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = workspace_root();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    match args.first().map(String::as_str) {
        Some("ci") => status(Command::new("bash").arg(root.join(".ci/run")).current_dir(&root)),
        Some("bench") => {
            let mut cmd = Command::new(cargo);
            cmd.current_dir(&root).args(["bench", "--workspace"]);
            if let Some(filter) = args.get(1) {
                cmd.args(["--", filter]);
            }
            status(&mut cmd)
        }
        _ => {
            eprintln!("usage: cargo xtask <ci | bench [FILTER]>");
            eprintln!("  ci     run .ci/run: cargo test --workspace, cargo fmt --check, cargo clippy -D warnings");
            eprintln!("  bench  run the criterion benches of every crate (optionally only those matching FILTER)");
            ExitCode::from(2)
        }
    }
}
