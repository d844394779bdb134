//! `adhsmm fit --states auto[:MIN-MAX]`: K chosen by BIC, the candidates
//! on stderr, the choice in the model file.

mod common;
use common::*;
use gauss::Rng;

#[test]
fn auto_states_choose_by_bic_and_record_the_choice() {
    let dir = scratch("fit_auto");
    let mut r = Rng::new(4);
    // Three plateaus of about 20 steps each, levels 0, 3, 6 in one dimension.
    let files: Vec<String> = (0..6)
        .map(|n| {
            let mut rows = Vec::new();
            for level in [0.0, 3.0, 6.0] {
                let d = (20.0 * (0.1 * r.normal()).exp()).round() as usize;
                for _ in 0..d {
                    rows.push(vec![level + 0.1 * r.normal()]);
                }
            }
            let path = write(&dir, &format!("demo{n}.csv"), &csv(&["x"], &rows));
            path.to_str().unwrap().to_string()
        })
        .collect();
    let out = dir.join("auto.json");
    let mut args: Vec<String> = [
        "fit",
        "--states",
        "auto:2-5",
        "--nb-deriv",
        "1",
        "--dt",
        "0.1",
        "--out",
    ]
    .map(String::from)
    .to_vec();
    args.push(out.to_str().unwrap().into());
    args.extend(files.iter().cloned());
    let run = adhsmm(&args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stderr.contains("K,log_likelihood,parameters,bic"),
        "{}",
        run.stderr
    );
    for k in 2..=5 {
        assert!(
            run.stderr.contains(&format!("\n{k},")),
            "K = {k} missing: {}",
            run.stderr
        );
    }
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let sel = &file["training"]["states_selection"];
    assert_eq!(sel["chosen"], 3, "{sel}");
    assert_eq!(file["prior"].as_array().unwrap().len(), 3);
    assert_eq!(sel["candidates"].as_array().unwrap().len(), 4);

    let bad = adhsmm([
        "fit",
        "--states",
        "auto:5-2",
        "--nb-deriv",
        "1",
        "--dt",
        "0.1",
        "--out",
        "x.json",
        &files[0],
    ]);
    assert_eq!(bad.code, 2, "{}", bad.stderr);

    // A range past the observations stops there: the 5 observations of
    // one short demo allow K <= 5, and MAX = u64::MAX is not 10^19 tries.
    let short = write(
        &dir,
        "short.csv",
        &csv(
            &["x"],
            &[vec![0.0], vec![0.1], vec![3.0], vec![3.1], vec![6.0]],
        ),
    );
    let huge = adhsmm([
        "fit",
        "--states",
        "auto:2-18446744073709551615",
        "--nb-deriv",
        "1",
        "--dt",
        "0.1",
        "--out",
        dir.join("huge.json").to_str().unwrap(),
        short.to_str().unwrap(),
    ]);
    assert!(
        huge.stderr.contains(
            "K = 3-18446744073709551615 skipped: 5 parameters a state, more than the 5 \
             observations allow"
        ),
        "{}",
        huge.stderr
    );
    assert!(!huge.stderr.contains("\n3,"), "{}", huge.stderr);
    assert!(huge.stderr.lines().count() < 12, "{}", huge.stderr);
}
