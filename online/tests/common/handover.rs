//! The demo's handover model (K = 9 states over `[x, dx]` in 3-D, GMM
//! durations on the partner's hand position, 2 components) and its twelve
//! demonstrations, as `adhsmm demo` wrote them (`data/handover/`).

use csv_table::Table;
use hsmm::{FitOptions, Recording};
use model_file::{AdhsmmFile, AdhsmmModel};
use online::OnlineOptions;
use std::path::PathBuf;

/// The demo's settings: time step (s), states, LQR weight `r`, window.
pub const DT: f64 = 0.04;
pub const STATES: usize = 9;
pub const R: f64 = 1e-3;
pub const PAST: usize = 10;
pub const AHEAD: usize = 50;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../data/handover")
}

/// The fitted model of `data/handover/model.json`.
pub fn model() -> AdhsmmModel {
    AdhsmmFile::load(dir().join("model.json"))
        .expect("data/handover/model.json")
        .model
}

/// The demo's controller options: `r`, the window.
pub fn options() -> OnlineOptions {
    OnlineOptions::new(R)
        .and_then(|o| o.with_window(PAST, AHEAD))
        .expect("options")
}

/// The twelve demonstrations: positions `x, y, z`, input `u0, u1, u2`.
pub fn demonstrations() -> Vec<Recording> {
    ["low", "medium", "fast"]
        .iter()
        .flat_map(|speed| (1..=4).map(move |n| format!("{speed}_{n}.csv")))
        .map(|name| {
            let table = Table::read(dir().join(&name)).expect("demonstration");
            Recording::from_table(&table, &["u0", "u1", "u2"]).expect("recording")
        })
        .collect()
}

/// The options the demo fits the handover model with.
pub fn fit_options() -> FitOptions {
    FitOptions::new(STATES, 2, DT)
        .and_then(|o| o.with_seed(2016).with_duration_var_max(f64::MAX))
        .and_then(|o| o.with_duration_components(2))
        .expect("options")
}

/// The partner's hand along a demonstration, one position per tick.
pub fn hand_path() -> Vec<[f64; 3]> {
    let table = Table::read(dir().join("medium_1.csv")).expect("demonstration");
    let cols = ["u0", "u1", "u2"].map(|c| table.column_index(c).expect("hand column"));
    table.rows.iter().map(|r| cols.map(|c| r[c])).collect()
}
