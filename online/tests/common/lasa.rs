//! The long-duration model of the tick benchmark: LASA Sshape at K = 12
//! (`data/lasa/Sshape/model_k12.json`, dmax 69-124) and the observations of
//! its first demonstration (positions and their forward differences).

use model_file::{AdhsmmModel, ModelFile};

/// The LASA controller's `r` (millimetres).
pub const R: f64 = 1e-4;

/// The model and one demonstration's observations `[x, y, dx, dy]`.
pub fn model_and_observations() -> (AdhsmmModel, Vec<[f64; 4]>) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/lasa/Sshape/");
    let file = ModelFile::<duration::DurationKind>::load(format!("{root}model_k12.json"))
        .expect("the LASA model file");
    let model = file.model;
    let demo = csv_table::Table::read(format!("{root}demo_0.csv")).expect("the demonstration");
    let (x, dt) = (&demo.rows, model.dt());
    let obs = (0..x.len() - 1)
        .map(|t| {
            let v = |j: usize| (x[t + 1][j] - x[t][j]) / dt;
            [x[t][0], x[t][1], v(0), v(1)]
        })
        .collect();
    (model, obs)
}
