//! `adhsmm fit --frames` and the commands of a task-parameterised model
//! (conventions, "Task parameters"): 2-D reaching movements to goals that
//! differ per demonstration, learned in the base frame and in a frame at
//! each goal, and reproduced for goals the demonstrations never reached.
mod common;
use common::*;
use gauss::Rng;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// The columns of two frames: the base (`f0`) and the goal (`f1`).
const FRAME_COLUMNS: [&str; 12] = [
    "f0_b0", "f0_b1", "f0_a00", "f0_a01", "f0_a10", "f0_a11", "f1_b0", "f1_b1", "f1_a00", "f1_a01",
    "f1_a10", "f1_a11",
];

/// The demonstrated goals: (bearing in degrees, distance in metres).
const GOALS: [(f64, f64); 6] = [
    (-60.0, 0.6),
    (-25.0, 0.9),
    (10.0, 0.7),
    (45.0, 0.95),
    (70.0, 0.55),
    (-5.0, 0.5),
];

const DT: f64 = 0.02;

/// A goal from its bearing (degrees) and distance.
fn goal((bearing, distance): (f64, f64)) -> [f64; 2] {
    let a = bearing * PI / 180.0;
    [distance * a.cos(), distance * a.sin()]
}

/// The frame values of a row: the base frame (identity at the start), then
/// the goal's frame, at the goal and turned by its bearing from the start.
fn frame_values(g: [f64; 2]) -> Vec<f64> {
    let a = g[1].atan2(g[0]);
    let (s, c) = a.sin_cos();
    vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0, g[0], g[1], c, -s, s, c]
}

/// A reach from the start (the origin) to `g` in 80-94 steps: a minimum-jerk
/// profile along a path that bulges to the left of the straight line, with
/// 2 mm of noise; columns `x,y` then the frames.
fn reach(g: [f64; 2], rng: &mut Rng) -> Vec<Vec<f64>> {
    let (distance, a) = (g[0].hypot(g[1]), g[1].atan2(g[0]));
    let (s, c) = a.sin_cos();
    let t_len = 80 + (rng.uniform() * 15.0) as usize;
    (0..t_len)
        .map(|t| {
            let u = t as f64 / (t_len - 1) as f64;
            let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            // In the goal's frame: from (-distance, 0) to the origin.
            let local = [(m - 1.0) * distance, 0.15 * distance * (PI * m).sin()];
            let mut row = vec![
                c * local[0] - s * local[1] + g[0] + 0.002 * rng.normal(),
                s * local[0] + c * local[1] + g[1] + 0.002 * rng.normal(),
            ];
            row.extend(frame_values(g));
            row
        })
        .collect()
}

/// The demonstrations with their frames (`demo_n.csv`) and the same
/// positions alone (`plain_n.csv`).
fn demos(dir: &Path) -> (Vec<PathBuf>, Vec<PathBuf>) {
    let mut rng = Rng::new(7);
    let mut header = vec!["x", "y"];
    header.extend(FRAME_COLUMNS);
    GOALS
        .iter()
        .enumerate()
        .map(|(n, &g)| {
            let rows = reach(goal(g), &mut rng);
            let plain: Vec<Vec<f64>> = rows.iter().map(|r| r[..2].to_vec()).collect();
            (
                write(dir, &format!("demo_{n}.csv"), &csv(&header, &rows)),
                write(dir, &format!("plain_{n}.csv"), &csv(&["x", "y"], &plain)),
            )
        })
        .unzip()
}

/// A path as an argument.
fn arg(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// `adhsmm fit` at K = 5 of `demos`, with `extra`, into `out`.
fn fit_run(demos: &[PathBuf], extra: &[&str], out: &Path) -> Run {
    let mut args = vec![
        "fit",
        "--states",
        "5",
        "--nb-deriv",
        "2",
        "--dt",
        "0.02",
        "--out",
        arg(out),
    ];
    args.extend_from_slice(extra);
    args.extend(demos.iter().map(|p| arg(p)));
    adhsmm(args)
}

/// [`fit_run`] into `dir/out`, which must succeed.
fn fit(dir: &Path, demos: &[PathBuf], extra: &[&str], out: &str) -> PathBuf {
    let out = dir.join(out);
    let run = fit_run(demos, extra, &out);
    assert_eq!(run.code, 0, "{}", run.stderr);
    out
}

/// A scratch folder `name` with [`demos`] and the model fitted to those
/// with frames (`tp.json`).
fn fitted(name: &str) -> (PathBuf, Vec<PathBuf>, Vec<PathBuf>, PathBuf) {
    let dir = scratch(name);
    let (with_frames, plain) = demos(&dir);
    let tp = fit(&dir, &with_frames, &["--frames", "2"], "tp.json");
    (dir, with_frames, plain, tp)
}

/// A frames file of the rows `rows` (each [`frame_values`]).
fn frames_file(dir: &Path, name: &str, rows: &[Vec<f64>]) -> PathBuf {
    write(dir, name, &csv(&FRAME_COLUMNS, rows))
}

/// The rows of a successful run of `args`.
fn rows_of<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(args: &[S]) -> Vec<Vec<f64>> {
    let run = adhsmm(args);
    assert_eq!(run.code, 0, "{args:?}: {}", run.stderr);
    parse_csv(&run.stdout).1
}

/// The last position `x0, x1` of a reproduction (its columns `state,x0,x1,...`).
fn end(rows: &[Vec<f64>]) -> [f64; 2] {
    let last = rows.last().unwrap();
    [last[1], last[2]]
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[test]
fn frames_take_the_reach_to_goals_never_demonstrated() {
    let (dir, _, plain, tp) = fitted("task_frames_goals");
    let base = fit(&dir, &plain, &[], "base.json");
    let mean_goal = GOALS
        .iter()
        .map(|&g| goal(g))
        .fold([0.0; 2], |a, g| [a[0] + g[0] / 6.0, a[1] + g[1] / 6.0]);
    let base_end = end(&rows_of(&["reproduce", "--model", arg(&base)]));
    assert!(
        distance(base_end, mean_goal) < 0.05,
        "the base-frame model ends at {base_end:?}, the mean goal is {mean_goal:?}"
    );
    // Between the demonstrated goals, and beyond them (farther, behind).
    let between = [(20.0, 0.8), (-40.0, 0.75)];
    let beyond = [(100.0, 0.9), (-90.0, 1.0), (0.0, 1.0)];
    for (n, &g) in between.iter().chain(&beyond).enumerate() {
        let g = goal(g);
        let frames = frames_file(&dir, &format!("frames_{n}.csv"), &[frame_values(g)]);
        let rows = rows_of(&["reproduce", "--model", arg(&tp), "--frames", arg(&frames)]);
        let reached = end(&rows);
        assert!(
            distance(reached, g) < 0.05,
            "goal {g:?}: the reproduction ends at {reached:?}"
        );
        // It starts at the start, the base frame's origin.
        assert!(distance([rows[0][1], rows[0][2]], [0.0, 0.0]) < 0.05);
        if n >= between.len() {
            assert!(
                distance(base_end, g) > 0.2,
                "goal {g:?}: the base-frame model ends at {base_end:?} too"
            );
        }
    }
}

#[test]
fn frames_may_move_step_by_step() {
    let (dir, _, _, tp) = fitted("task_frames_moving");
    let tp = arg(&tp);
    let start = frame_values(goal((0.0, 0.8)));
    let fixed = frames_file(&dir, "fixed.csv", std::slice::from_ref(&start));
    let fixed_rows = rows_of(&["reproduce", "--model", tp, "--frames", arg(&fixed)]);
    let t_len = fixed_rows.len();
    // The same frames at every step give the same reproduction.
    let same = frames_file(&dir, "same.csv", &vec![start; t_len]);
    let same_rows = rows_of(&["reproduce", "--model", tp, "--frames", arg(&same)]);
    assert_eq!(same_rows.len(), t_len);
    for (a, b) in same_rows.iter().zip(&fixed_rows) {
        for (x, y) in a.iter().zip(b) {
            assert!(
                close(*x, *y, 1e-9) || (x - y).abs() < 1e-12,
                "{a:?} vs {b:?}"
            );
        }
    }
    // A goal that moves from bearing 0 to 60 degrees: the reach follows it.
    let moving: Vec<Vec<f64>> = (0..t_len)
        .map(|t| frame_values(goal((60.0 * t as f64 / (t_len - 1) as f64, 0.8))))
        .collect();
    let path = frames_file(&dir, "moving.csv", &moving);
    let rows = rows_of(&["reproduce", "--model", tp, "--frames", arg(&path)]);
    // Ends are for a plain model: a TP model's trajectory follows its frames.
    assert_refused(
        &adhsmm([
            "reproduce",
            "--model",
            tp,
            "--frames",
            arg(&path),
            "--end",
            "0,0",
        ]),
        "--start and --end are for a plain model",
    );
    let reached = end(&rows);
    let last = goal((60.0, 0.8));
    assert!(
        distance(reached, last) < 0.05,
        "the moving goal ends at {last:?}, the reproduction at {reached:?}"
    );
    // The rows must be one per step of the run.
    let run = adhsmm([
        "reproduce",
        "--model",
        tp,
        "--frames",
        arg(&path),
        "--steps",
        "10",
    ]);
    assert_refused(
        &run,
        &format!("--steps 10 disagrees with the {t_len} rows of frames in"),
    );
    // retrieve and lqr take the frames of the reproduction's states.
    let states = write(
        &dir,
        "states.csv",
        &csv(
            &["state"],
            &rows.iter().map(|r| vec![r[0]]).collect::<Vec<_>>(),
        ),
    );
    let states = arg(&states);
    let on_states = |command: &'static str, frames: &Path, extra: &[&'static str]| {
        let mut args = vec![command, "--model", tp, "--states", states, "--frames"];
        args.push(arg(frames));
        args.extend_from_slice(extra);
        args.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let retrieved = rows_of(&on_states("retrieve", &path, &[]));
    for (a, b) in retrieved.iter().zip(&rows) {
        assert_eq!(a.as_slice(), &b[1..]);
    }
    let gains = rows_of(&on_states("lqr", &path, &["--r", "0.01"]));
    assert_eq!((gains.len(), gains[0].len()), (t_len, 8));
    let short = frames_file(&dir, "short.csv", &moving[..3]);
    let run = adhsmm(on_states("retrieve", &short, &[]));
    assert_refused(
        &run,
        &format!("short.csv: 3 rows of frames for {t_len} steps (give one row, or one per step)"),
    );
}

#[test]
fn a_task_parameterised_model_file_round_trips_and_scores_its_demos() {
    let (dir, with_frames, _, tp) = fitted("task_frames_file");
    let text = std::fs::read_to_string(&tp).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let emission = &json["emissions"][0];
    assert_eq!(emission["frames"].as_array().unwrap().len(), 2);
    assert_eq!(emission["frames"][1]["mean"].as_array().unwrap().len(), 4);
    assert!(emission.get("mean").is_none());
    let model_file::AnyFile::Tp(file) = model_file::AnyFile::from_json(&text).unwrap() else {
        panic!("not read as a task-parameterised model");
    };
    assert_eq!(file.to_json(), text);
    assert_eq!(file.model.num_frames(), 2);
    // The same seed and files: the same bytes.
    let again = fit(&dir, &with_frames, &["--frames", "2"], "again.json");
    assert_eq!(std::fs::read_to_string(again).unwrap(), text);
    // Scoring the training files reads their frames: the fit's likelihood.
    let mut args = vec!["score", "--model", arg(&tp)];
    args.extend(with_frames.iter().map(|p| arg(p)));
    let run = adhsmm(&args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let total: f64 = parse_csv(&run.stdout).1.iter().map(|r| r[3]).sum();
    let fitted = json["training"]["log_likelihood"].as_f64().unwrap();
    assert!(close(total, fitted, 1e-9), "{total} vs {fitted}");
    // BIC counts one Gaussian (4 + 10 values) per frame and state.
    assert_eq!(json["training"]["parameters"], 5 * 2 * 14 + 5 * 2);
    let decoded = rows_of(&["decode", "--model", arg(&tp), arg(&with_frames[2])]);
    let last_state = decoded.last().unwrap()[1];
    assert_eq!((decoded[0][1], last_state), (0.0, 4.0));
    // durations needs no frames.
    let u = write(&dir, "u.csv", "u\n0\n");
    let durations = rows_of(&["durations", "--model", arg(&tp), "--input", arg(&u)]);
    assert_eq!(durations.len(), 5);
}

#[test]
fn forward_takes_one_row_of_frames() {
    let (dir, _, plain, tp) = fitted("task_frames_forward");
    let tp = arg(&tp);
    // The observations of demo 1, [x, dx], in its own frames.
    let table = csv_table::Table::read(&plain[1]).unwrap();
    let obs: Vec<Vec<f64>> = table
        .rows
        .windows(2)
        .map(|w| {
            vec![
                w[0][0],
                w[0][1],
                (w[1][0] - w[0][0]) / DT,
                (w[1][1] - w[0][1]) / DT,
            ]
        })
        .collect();
    let obs = write(&dir, "obs.csv", &csv(&["x0", "x1", "dx0", "dx1"], &obs));
    let frames = frames_file(&dir, "frames.csv", &[frame_values(goal(GOALS[1]))]);
    let h = rows_of(&[
        "forward",
        "--model",
        tp,
        "--obs",
        arg(&obs),
        "--frames",
        arg(&frames),
    ]);
    // The filter of the situation ends in the last state.
    assert!(h.last().unwrap()[4] > 0.99, "{:?}", h.last());
    // Without observations the frames play no part.
    let a = rows_of(&["forward", "--model", tp, "--steps", "50"]);
    let b = rows_of(&[
        "forward",
        "--model",
        tp,
        "--steps",
        "50",
        "--frames",
        arg(&frames),
    ]);
    assert_eq!(a, b);
    let run = adhsmm(["forward", "--model", tp, "--obs", arg(&obs)]);
    assert_refused(
        &run,
        "tp.json is a task-parameterised model (2 frames): forward needs them, pass --frames F.csv",
    );
    let two = frames_file(
        &dir,
        "two.csv",
        &[frame_values(goal(GOALS[1])), frame_values(goal(GOALS[2]))],
    );
    let run = adhsmm([
        "forward",
        "--model",
        tp,
        "--steps",
        "5",
        "--frames",
        arg(&two),
    ]);
    assert_refused(
        &run,
        "two.csv: 2 rows of frames, but forward takes one row (fixed frames)",
    );
}

#[test]
fn bad_frames_are_refused_naming_file_row_and_column() {
    let (dir, with_frames, plain, tp) = fitted("task_frames_errors");
    let tp = arg(&tp);
    let base = fit(&dir, &plain, &[], "base.json");
    let good = frame_values(goal((20.0, 0.8)));
    let reproduce = |name: &str, text: &str| {
        let path = write(&dir, name, text);
        adhsmm(["reproduce", "--model", tp, "--frames", arg(&path)])
    };
    // A singular A on the second data row.
    let mut singular = good.clone();
    singular[8..12].copy_from_slice(&[1.0, 2.0, 2.0, 4.0]);
    let run = reproduce(
        "singular.csv",
        &csv(&FRAME_COLUMNS, &[good.clone(), singular]),
    );
    assert_refused(
        &run,
        "singular.csv: row 1 (line 3), columns f1_a00-f1_a11: frame 1's A is singular",
    );
    // NaN: the CSV reader names the line and the column.
    let mut text = csv(&FRAME_COLUMNS, std::slice::from_ref(&good));
    text = text.replacen(&format!("{:?}", good[7]), "NaN", 1);
    let run = reproduce("nan.csv", &text);
    assert_refused(
        &run,
        "nan.csv line 2: column 8: \"NaN\" is not a finite number",
    );
    // A missing column.
    let header: Vec<&str> = FRAME_COLUMNS
        .iter()
        .copied()
        .filter(|c| *c != "f1_a10")
        .collect();
    let mut row = good.clone();
    row.remove(10);
    let run = reproduce("missing.csv", &csv(&header, &[row]));
    assert_refused(
        &run,
        "missing.csv: column f1_a10 is missing (frame 1 of 2, D = 2)",
    );
    // Frames of another dimension than the model's positions.
    let one_d = write(&dir, "one_d.csv", "f0_b0,f0_a00,f1_b0,f1_a00\n0,1,0.5,1\n");
    let run = adhsmm(["reproduce", "--model", tp, "--frames", arg(&one_d)]);
    assert_refused(&run, "one_d.csv: frames of dimension 1 (columns f0_b0-f0_b0), but the model's positions have D = 2");
    // A demonstration with a singular A is named with its row.
    let table = csv_table::Table::read(&with_frames[3]).unwrap();
    let mut rows = table.rows.clone();
    rows[4][8..12].copy_from_slice(&[0.0, 0.0, 0.0, 0.0]);
    let header: Vec<&str> = table.header.iter().map(String::as_str).collect();
    let bad = write(&dir, "bad_demo.csv", &csv(&header, &rows));
    let out = dir.join("bad.json");
    let run = fit_run(&[with_frames[0].clone(), bad], &["--frames", "2"], &out);
    assert_refused(
        &run,
        "bad_demo.csv: row 4 (line 6), columns f1_a00-f1_a11: frame 1's A is singular",
    );
    assert!(!out.exists());
    // Demonstrations without frame columns.
    let run = fit_run(&plain[..1], &["--frames", "2"], &out);
    assert_refused(
        &run,
        "plain_0.csv: no column f0_b0: 2 task frames need the columns",
    );
    // The model says whether it needs frames.
    let states = write(&dir, "states.csv", "state\n0\n1\n");
    for args in [
        vec!["reproduce", "--model", tp],
        vec!["retrieve", "--model", tp, "--states", arg(&states)],
        vec!["lqr", "--model", tp, "--states", arg(&states), "--r", "0.1"],
    ] {
        let run = adhsmm(&args);
        assert_refused(&run, &format!("tp.json is a task-parameterised model (2 frames): {} needs them, pass --frames F.csv", args[0]));
    }
    let frames = frames_file(&dir, "frames.csv", &[good]);
    let run = adhsmm(["reproduce", "--model", arg(&base), "--frames", arg(&frames)]);
    assert_refused(
        &run,
        "base.json is not a task-parameterised model (its emissions have no frames)",
    );
    // A plain model on demonstrations with frames says what the columns are.
    let run = adhsmm(["score", "--model", arg(&base), arg(&with_frames[0])]);
    assert_refused(&run, "14 position columns, the model has D = 2 (its columns f{j}_b{k}, f{j}_a{r}{c} are task frames");
}

#[test]
fn many_rows_of_frames_are_held_to_the_memory_budget() {
    let (dir, _, _, tp) = fitted("task_frames_budget");
    let rows = vec![frame_values(goal((20.0, 0.8))); 20_000];
    let path = frames_file(&dir, "many.csv", &rows);
    let args = ["reproduce", "--model", arg(&tp), "--frames", arg(&path)];
    let run = adhsmm_env(args, &[("ADHSMM_MEMORY_MB", "8")]);
    assert_refused(&run, "reading the frames of 20000 rows needs about");
    let run = adhsmm_env(args, &[("ADHSMM_MEMORY_MB", "25")]);
    assert_refused(
        &run,
        "retrieving 20000 steps, each with its frames needs about",
    );
    let run = adhsmm(args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(parse_csv(&run.stdout).1.len(), 20_000);
}
