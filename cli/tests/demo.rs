//! `adhsmm demo`: the paper's experiments end to end on the simulated arm,
//! checked from the files it writes.

mod common;
use common::*;

fn rows_of(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    parse_csv(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
}

#[test]
fn the_experiments_reproduce_the_papers_behaviours() {
    let dir = scratch("demo");
    let run = adhsmm(["demo", "--out", dir.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("== Pouring") && run.stdout.contains("== Handover"));

    // Pouring: the movement lasts longer for a fuller bottle, the half-full
    // bottle (not demonstrated) between the demonstrated ones, and the
    // reproduction on the arm pours.
    let p = dir.join("pouring");
    let demo_len: Vec<usize> = (0..6)
        .map(|n| rows_of(&p.join(format!("demo{n}.csv"))).1.len())
        .collect();
    let len = |name: &str| rows_of(&p.join(format!("reproduction_{name}.csv"))).1.len();
    let (empty, half, full) = (len("almost_empty"), len("half_full"), len("full"));
    assert!(empty < half && half < full, "{empty} {half} {full}");
    assert!(
        half > *demo_len[..3].iter().max().unwrap() && half < *demo_len[3..].iter().min().unwrap(),
        "{half} vs {demo_len:?}"
    );
    let (header, rows) = rows_of(&p.join("reproduction_full.csv"));
    let (iref, iq) = (
        header.iter().position(|h| h == "q7_ref").unwrap(),
        header.iter().position(|h| h == "q7").unwrap(),
    );
    let tilt = rows.iter().map(|r| r[iq]).fold(f64::MIN, f64::max) - rows[0][iq];
    assert!(tilt > 1.5, "the bottle is tilted by {tilt} rad only");
    let rms =
        (rows.iter().map(|r| (r[iq] - r[iref]).powi(2)).sum::<f64>() / rows.len() as f64).sqrt();
    assert!(
        rms < 0.05,
        "joint 7 tracks its reference within {rms} rad RMS"
    );
    assert!(
        run.stdout.contains("half-full bottle") && run.stdout.contains(" between the demonstrated")
    );

    // Handover: the object passes in the three cases; a slow partner is met
    // later than a fast one (reactive), and the stopped partner's handover
    // still happens (proactive).
    let h = dir.join("handover");
    let grasp = |name: &str| {
        let (header, rows) = rows_of(&h.join(format!("{name}.csv")));
        let i = header.iter().position(|c| c == "holding").unwrap();
        let k = header.len();
        assert!(rows
            .iter()
            .all(|r| r.len() == k && (r[2..2 + 9].iter().sum::<f64>() - 1.0).abs() < 1e-9));
        rows.iter().find(|r| r[i] == 1.0).map(|r| r[0])
    };
    let slow = grasp("reactive_slow").expect("the slow partner's object is taken");
    let fast = grasp("reactive_fast").expect("the fast partner's object is taken");
    assert!(
        slow > fast + 0.5,
        "slow partner met at {slow} s, fast at {fast} s"
    );
    assert!(
        grasp("proactive_stop").is_some(),
        "the hesitant partner's object is taken"
    );

    // Deterministic: a second run writes the same model files.
    let again = scratch("demo_again");
    assert_eq!(adhsmm(["demo", "--out", again.to_str().unwrap()]).code, 0);
    for f in ["pouring/model.json", "handover/model.json"] {
        assert_eq!(
            std::fs::read(dir.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{f}"
        );
    }
}
