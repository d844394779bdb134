//! The online ticks of `benches/tick.rs`'s long-duration group for
//! instruction counts (`valgrind --tool=callgrind
//! target/release/examples/lasa_ticks N`): N fresh controllers on the LASA
//! Sshape model (K = 12, `data/lasa/Sshape/model_k12.json`), each stepped
//! with a demonstration's observations; run with N and 1 and subtract.
use online::OnlineController;

fn main() {
    let n: usize = std::env::args().nth(1).map_or(1, |s| s.parse().unwrap());
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/lasa/Sshape/");
    let file =
        model_file::ModelFile::<duration::DurationKind>::load(format!("{root}model_k12.json"))
            .expect("the LASA model file");
    let model = file.model;
    let demo = csv_table::Table::read(format!("{root}demo_0.csv")).expect("the demonstration");
    let (x, dt) = (&demo.rows, model.dt());
    let obs: Vec<[f64; 4]> = (0..x.len() - 1)
        .map(|t| {
            let v = |j: usize| (x[t + 1][j] - x[t][j]) / dt;
            [x[t][0], x[t][1], v(0), v(1)]
        })
        .collect();
    let options = online::OnlineOptions::new(1e-4).expect("options");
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
