//! `adhsmm reproduce --start --end` (beyond the conventions): the trajectory
//! starts and ends at the positions given, on a LASA model whose plain
//! reproduction starts 3 mm from where its demonstrations do.

mod common;
use common::*;

fn model() -> String {
    concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../data/lasa/Sshape/model_k12.json"
    )
    .to_string()
}

fn reproduce(extra: &[&str]) -> Vec<Vec<f64>> {
    let model = model();
    let mut args = vec!["reproduce", "--model", &model];
    args.extend_from_slice(extra);
    let run = adhsmm(&args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (header, rows) = parse_csv(&run.stdout);
    assert_eq!(header[..3], ["state", "x0", "x1"]);
    rows
}

#[test]
fn the_trajectory_starts_and_ends_where_asked() {
    // The first demonstration's start, and the shape's goal.
    let (start, end) = ([36.7151, 41.0345], [0.0, 0.0]);
    let plain = reproduce(&[]);
    let ends = reproduce(&["--start", "36.7151,41.0345", "--end", "0,0"]);
    assert_eq!(plain.len(), ends.len());
    // The states are the same; only the trajectory moves.
    assert!(plain.iter().zip(&ends).all(|(a, b)| a[0] == b[0]));
    let off = |row: &[f64], at: [f64; 2]| (row[1] - at[0]).hypot(row[2] - at[1]);
    assert!(off(&plain[0], start) > 1.0, "{:?}", &plain[0][..3]);
    assert!(off(&ends[0], start) < 1e-3, "{:?}", &ends[0][..3]);
    assert!(off(plain.last().unwrap(), end) > 0.05);
    assert!(off(ends.last().unwrap(), end) < 1e-3);
    // Mid-way the two agree within a millimetre.
    let mid = plain.len() / 2;
    assert!(off(&plain[mid], [ends[mid][1], ends[mid][2]]) < 1.0);
    // The start alone leaves the end as it was, nearly.
    let started = reproduce(&["--start", "36.7151,41.0345"]);
    assert!(off(&started[0], start) < 1e-3);
    assert!((off(started.last().unwrap(), end) - off(plain.last().unwrap(), end)).abs() < 1e-3);
}

#[test]
fn ends_of_another_dimension_or_not_finite_are_refused() {
    let model = model();
    let run = adhsmm(["reproduce", "--model", &model, "--start", "1,2,3"]);
    assert_refused(
        &run,
        "start: 3 values, but the model's positions have D = 2",
    );
    let run = adhsmm(["reproduce", "--model", &model, "--end", "nan,0"]);
    assert_refused(&run, "end[0]: NaN is not a finite number");
}
