//! `adhsmm demo` at reduced size (`--trials 2 --draws 2`): the paper's
//! experiments end to end on the simulated arm, checked from the files it
//! writes.

mod common;
use common::*;
use std::path::Path;

fn rows_of(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    parse_csv(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
}

fn column(header: &[String], rows: &[Vec<f64>], name: &str) -> Vec<f64> {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    rows.iter().map(|r| r[i]).collect()
}

/// `adhsmm durations` of `model` for one row of input `u`: (mu, dmax) per state.
fn durations(dir: &Path, model: &Path, header: &[&str], u: &[f64]) -> Vec<(f64, f64)> {
    let run = with_input(dir, "durations", model, header, u);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (h, rows) = parse_csv(&run.stdout);
    let (mu, dmax) = (column(&h, &rows, "mu"), column(&h, &rows, "dmax"));
    mu.into_iter().zip(dmax).collect()
}

#[test]
fn the_experiments_reproduce_the_papers_behaviours() {
    let dir = scratch("demo");
    let run = adhsmm([
        "demo",
        "--out",
        dir.to_str().unwrap(),
        "--trials",
        "2",
        "--draws",
        "2",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("== Pouring") && run.stdout.contains("== Handover"));
    assert!(run
        .stdout
        .contains("The paper's claims in its setting, measured"));

    // The layout outside tools read.
    let p = dir.join("pouring");
    let h = dir.join("handover");
    for kind in ["empty", "full"] {
        for n in 1..=3 {
            let (header, rows) = rows_of(&p.join(format!("{kind}_{n}.csv")));
            for c in ["q6", "q7", "u0"] {
                assert!(header.iter().any(|x| x == c), "{kind}_{n}: {header:?}");
            }
            assert!(rows.len() > 50);
        }
    }
    for speed in ["low", "medium", "fast"] {
        for n in 1..=4 {
            let (header, _) = rows_of(&h.join(format!("{speed}_{n}.csv")));
            for c in ["x", "y", "z", "u0", "u1", "u2"] {
                assert!(header.iter().any(|x| x == c), "{speed}_{n}: {header:?}");
            }
        }
    }
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(h.join("model.json")).unwrap()).unwrap();
    assert_eq!(model["prior"].as_array().unwrap().len(), 9);
    assert_eq!(model["nb_deriv"], 2);
    assert_eq!(model["emissions"][0]["mean"].as_array().unwrap().len(), 6);
    // K^D = 2 asked of the fit; EM drops a component that the twelve
    // visits do not support.
    assert_eq!(model["training"]["duration_components"], 2);
    for (i, d) in model["durations"].as_array().unwrap().iter().enumerate() {
        assert_eq!(d["type"], "gmm");
        assert_eq!(d["input_dim"], 3);
        let n = d["weights"].as_array().unwrap().len();
        assert!(n == 1 || n == 2, "state {i}: {n} components");
    }
    for f in [
        "report.md",
        "report.json",
        "trials.png",
        "pouring/fig2_pouring_model.png",
        "pouring/fig3_pouring_h.png",
        "handover/fig5_handover_model.png",
        "handover/fig6_handover_h.png",
        "handover/fig7_proactive.png",
    ] {
        let bytes = std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(bytes.len() > 1000, "{f}");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let claims = report["claims"].as_array().unwrap();
    assert!(claims.len() >= 10);
    for c in claims {
        assert_eq!(c["draws"], 2, "{c}");
        let held = c["draws_held"].as_u64().unwrap();
        // The verdict: the default draw and four fifths of the draws.
        assert_eq!(
            c["holds"].as_bool().unwrap(),
            c["holds_on_default_seed"].as_bool().unwrap() && held == 2,
            "{c}"
        );
    }
    let rows = report["handover_trials"].as_array().unwrap();
    for setting in ["paper", "generalisation"] {
        assert!(rows.iter().any(|r| r["setting"] == setting), "{setting}");
    }
    for r in rows {
        assert_eq!(r["seeds"].as_array().unwrap().len(), 2, "{r}");
        assert_eq!(r["runs"], 4, "{r}");
        let rate = r["success_rate"].as_f64().unwrap();
        let ci = r["success_ci95"].as_array().unwrap();
        let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
        assert!(0.0 <= lo && lo <= rate && rate <= hi && hi <= 1.0, "{r}");
        assert!(hi - lo > 0.3, "4 runs leave a wide interval: {r}");
    }
    assert!(!report["departures"].as_array().unwrap().is_empty());
    // The handover with a choice: three conditions x two models, and a
    // model whose transitions read the pointing hand.
    let choice = report["choice_trials"].as_array().unwrap();
    assert_eq!(choice.len(), 6);
    for r in choice {
        let rate = r["delivered_to_shown_rate"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&rate), "{r}");
    }
    // Partners at other places: every offset for the three models, the
    // failures classed, the TP model's emissions one Gaussian per frame.
    let places = &report["place_trials"];
    let stats = places["stats"].as_array().unwrap();
    assert_eq!(stats.len(), 6 * 3);
    for r in stats {
        let n = r["partners"].as_u64().unwrap();
        let f = &r["failures"];
        let failed: u64 = ["planned_off", "missed", "not_delivered"]
            .iter()
            .map(|k| f[k].as_u64().unwrap())
            .sum();
        let rate = r["success_rate"].as_f64().unwrap();
        assert!(n > 0 && failed <= n, "{r}");
        assert!((rate - (n - failed) as f64 / n as f64).abs() < 1e-12, "{r}");
    }
    assert_eq!(
        places["pooled_up_to_demonstrated"]
            .as_array()
            .unwrap()
            .len(),
        3
    );
    assert!(places["bar_met"].is_boolean());
    let tp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("places/model_tp.json")).unwrap())
            .unwrap();
    assert_eq!(tp["emissions"][0]["frames"].as_array().unwrap().len(), 2);
    for f in ["places/places.png", "places/places_offset.png"] {
        assert!(std::fs::read(dir.join(f)).unwrap().len() > 1000, "{f}");
    }
    let cm: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("choice/model.json")).unwrap())
            .unwrap();
    assert_eq!(cm["transition_input"]["inputs"], serde_json::json!([3]));
    assert!(dir.join("choice/choice.png").exists());
    for f in [
        "left_1.csv",
        "front_6.csv",
        "choice_left.csv",
        "choice_front.csv",
    ] {
        assert!(dir.join("choice").join(f).exists(), "{f}");
    }

    // The durations depend on the input: a heavier bottle lengthens state 2
    // (1-based), and the hand's position changes the handover durations.
    let pm = p.join("model.json");
    let light = durations(&dir, &pm, &["u0"], &[4.5]);
    let heavy = durations(&dir, &pm, &["u0"], &[10.8]);
    assert!(heavy[1].0 > light[1].0 + 0.2, "{light:?} {heavy:?}");
    let hm = h.join("model.json");
    let far = durations(&dir, &hm, &["u0", "u1", "u2"], &[1.05, -0.35, -0.25]);
    let near = durations(&dir, &hm, &["u0", "u1", "u2"], &[0.72, -0.05, 0.05]);
    assert!(
        far.iter().zip(&near).any(|(a, b)| (a.0 - b.0).abs() > 0.1),
        "{far:?} {near:?}"
    );

    // Pouring: the half-full bottle (not demonstrated) between the two.
    let demo_len = |kind: &str| -> Vec<usize> {
        (1..=3)
            .map(|n| rows_of(&p.join(format!("{kind}_{n}.csv"))).1.len())
            .collect()
    };
    let len = |name: &str| rows_of(&p.join(format!("reproduction_{name}.csv"))).1.len();
    let (empty, half, full) = (len("almost_empty"), len("half_full"), len("full"));
    assert!(empty < half && half < full, "{empty} {half} {full}");
    let (le, lf) = (demo_len("empty"), demo_len("full"));
    assert!(
        half > *le.iter().max().unwrap() && half < *lf.iter().min().unwrap(),
        "{half} vs {le:?} {lf:?}"
    );
    let (header, rows) = rows_of(&p.join("reproduction_full.csv"));
    let (q7, q7r) = (
        column(&header, &rows, "q7"),
        column(&header, &rows, "q7_ref"),
    );
    let tilt = q7.iter().copied().fold(f64::MIN, f64::max) - q7[0];
    assert!(tilt > 1.5, "the bottle is tilted by {tilt} rad only");
    let rms = (q7
        .iter()
        .zip(&q7r)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / q7.len() as f64)
        .sqrt();
    assert!(
        rms < 0.05,
        "joint 7 tracks its reference within {rms} rad RMS"
    );

    // Handover: h_t sums to 1; a left-right state sequence never goes back.
    for name in [
        "reactive_slow",
        "reactive_fast",
        "proactive_stop",
        "proactive_no_stop",
        "never_resumes",
    ] {
        let (header, rows) = rows_of(&h.join(format!("{name}.csv")));
        let i0 = header.iter().position(|c| c == "h0").unwrap();
        assert!(rows
            .iter()
            .all(|r| (r[i0..i0 + 9].iter().sum::<f64>() - 1.0).abs() < 1e-9));
        let states = column(&header, &rows, "state");
        assert!(
            states.windows(2).all(|w| w[1] >= w[0]),
            "{name}: the followed state went back"
        );
        assert_eq!(states.last().copied(), Some(8.0), "{name} ends in state 9");
    }

    // Proactive: the partner stops while the robot is in state 1; the robot
    // leaves state 1 at the latest when its duration exceeds d_1^max (under
    // the input seen then), and the partner's object is then taken.
    let (header, rows) = rows_of(&h.join("proactive_stop.csv"));
    let states = column(&header, &rows, "state");
    let hand: Vec<[f64; 3]> = rows
        .iter()
        .map(|r| {
            let i = header.iter().position(|c| c == "hand_x").unwrap();
            [r[i], r[i + 1], r[i + 2]]
        })
        .collect();
    let left = states
        .iter()
        .position(|&s| s > 0.0)
        .expect("state 1 is left");
    assert!(left >= 3);
    let d1 = durations(&dir, &hm, &["u0", "u1", "u2"], &hand[left])[0].1;
    assert!(
        left as f64 <= d1 + 1.0,
        "state 1 left at step {left}, d_1^max = {d1} steps"
    );
    let moved: f64 = (0..3)
        .map(|i| (hand[left][i] - hand[left - 3][i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        moved < 0.01,
        "the partner had stopped when state 1 ended ({moved} m in 0.12 s)"
    );
    let holding = column(&header, &rows, "holding");
    assert!(
        holding.contains(&1.0),
        "the hesitant partner's object is taken"
    );

    // Deterministic: a second run writes the same model files.
    let again = scratch("demo_again");
    assert_eq!(
        adhsmm([
            "demo",
            "--out",
            again.to_str().unwrap(),
            "--trials",
            "1",
            "--draws",
            "1"
        ])
        .code,
        0
    );
    for f in ["pouring/model.json", "handover/model.json"] {
        assert_eq!(
            std::fs::read(dir.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{f}"
        );
    }
}
