//! `adhsmm fit --transition-input`: a task with a choice, learned from
//! demonstrations whose branch the input decides, and reproduced with each
//! input (conventions, "Input-dependent transitions").
mod common;
use common::*;
use gauss::Rng;
use std::path::{Path, PathBuf};

/// Twelve 2-D demonstrations: a shared move from (0, 0) to (1, 0), then up
/// to (2, 1) when `u = 1` or down to (2, -1) when `u = -1` (constant per
/// demonstration, alternating), then to (3, 0); columns `x,y,u`, and with
/// `with_c` a column `c = -u` (another input, for the durations).
fn choice_demos(dir: &Path, with_c: bool) -> Vec<PathBuf> {
    let mut rng = Rng::new(1);
    (0..12)
        .map(|n| {
            let u = if n % 2 == 0 { 1.0 } else { -1.0 };
            let pts = [[0.0, 0.0], [1.0, 0.0], [2.0, u], [3.0, 0.0]];
            let mut rows = Vec::new();
            for w in pts.windows(2) {
                let d = 14 + (rng.uniform() * 5.0) as usize;
                for s in 0..d {
                    let f = (s + 1) as f64 / d as f64;
                    let mut row = vec![
                        w[0][0] + f * (w[1][0] - w[0][0]) + 0.01 * rng.normal(),
                        w[0][1] + f * (w[1][1] - w[0][1]) + 0.01 * rng.normal(),
                        u,
                    ];
                    if with_c {
                        row.push(-u);
                    }
                    rows.push(row);
                }
            }
            let (name, header): (_, &[&str]) = match with_c {
                true => (format!("demo_c_{n}.csv"), &["x", "y", "u", "c"]),
                false => (format!("demo_{n}.csv"), &["x", "y", "u"]),
            };
            write(dir, &name, &csv(header, &rows))
        })
        .collect()
}

/// The largest and smallest y (`x1`) of `adhsmm reproduce` with the input `u`.
fn reproduced_y(dir: &Path, model: &Path, header: &[&str], u: &[f64]) -> (f64, f64) {
    let run = with_input(dir, "reproduce", model, header, u);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (h, rows) = parse_csv(&run.stdout);
    let y = h.iter().position(|c| c == "x1").unwrap();
    let ys = rows.iter().map(|r| r[y]);
    (
        ys.clone().fold(f64::MIN, f64::max),
        ys.fold(f64::MAX, f64::min),
    )
}

/// `adhsmm fit` of `demos` at K = 5, full topology, with `extra`.
fn fit_run(demos: &[PathBuf], extra: &[&str], out: &Path) -> Run {
    let mut args = vec![
        "fit",
        "--states",
        "5",
        "--nb-deriv",
        "2",
        "--dt",
        "0.1",
        "--topology",
        "full",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    args.extend(demos.iter().map(|p| p.to_str().unwrap()));
    adhsmm(args)
}

fn fit(dir: &Path, demos: &[PathBuf], extra: &[&str], out: &str) -> PathBuf {
    let out = dir.join(out);
    let run = fit_run(demos, extra, &out);
    assert_eq!(run.code, 0, "{}", run.stderr);
    out
}

#[test]
fn the_input_chooses_the_branch_of_a_reproduction() {
    let dir = scratch("transition_input");
    let demos = choice_demos(&dir, false);
    let model = fit(&dir, &demos, &["--transition-input", "u"], "m.json");
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    assert_eq!(file["transition_input"]["inputs"], serde_json::json!([0]));
    let (up_max, up_min) = reproduced_y(&dir, &model, &["u"], &[1.0]);
    let (down_max, down_min) = reproduced_y(&dir, &model, &["u"], &[-1.0]);
    assert!(
        up_max > 0.5 && up_min > -0.1,
        "u = 1: y in [{up_min}, {up_max}]"
    );
    assert!(
        down_min < -0.5 && down_max < 0.1,
        "u = -1: y in [{down_min}, {down_max}]"
    );

    // Constant transitions (u for the durations only): the same branch
    // whatever the input.
    let plain = fit(&dir, &demos, &["--input-cols", "u"], "plain.json");
    let (a, _) = reproduced_y(&dir, &plain, &["u"], &[1.0]);
    let (b, _) = reproduced_y(&dir, &plain, &["u"], &[-1.0]);
    assert_eq!(a > 0.5, b > 0.5, "constant transitions: {a} vs {b}");

    // Durations on c, transitions on u: the input row is c then u.
    let both = fit(
        &dir,
        &choice_demos(&dir, true),
        &["--input-cols", "c", "--transition-input", "u"],
        "both.json",
    );
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&both).unwrap()).unwrap();
    assert_eq!(file["transition_input"]["inputs"], serde_json::json!([1]));
    assert_eq!(file["durations"][0]["input_dim"], 1);
    let (up_max, _) = reproduced_y(&dir, &both, &["c", "u"], &[-1.0, 1.0]);
    let (_, down_min) = reproduced_y(&dir, &both, &["c", "u"], &[1.0, -1.0]);
    assert!(up_max > 0.5 && down_min < -0.5, "{up_max} {down_min}");
}

#[test]
fn bad_transition_inputs_are_refused_by_name() {
    let dir = scratch("transition_input_bad");
    let demos = choice_demos(&dir, false);
    let out = dir.join("m.json");
    let run = |extra: &[&str]| fit_run(&demos, extra, &out);
    assert_refused(
        &run(&["--transition-input", "u,u"]),
        "names the column u twice",
    );
    assert_refused(&run(&["--transition-input", "w"]), "w");
}
