//! Learning from real human demonstrations: the LASA handwriting shapes
//! (7 demonstrations each, drawn on a tablet, all ending at the origin).
//! fit -> reproduce -> retrieve must trace the demonstrations, in time,
//! with every state of the left-right model visited in order (the LASA
//! bar). A reduced set here (two shapes, every other sample, K = 8 and 16);
//! `cargo xtask lasa` prints the full table (five shapes, K = 6..24).

use adhsmm_tests::lasa::{load, score_with, SHAPES};
use hsmm::FitOptions;

#[test]
fn reproductions_of_lasa_shapes_follow_the_demonstrations_without_skipping_states() {
    for (name, dt) in [SHAPES[0], SHAPES[4]] {
        let shape = load(name, dt).unwrap().subsampled(2);
        for k in [8, 16] {
            let options = FitOptions::new(k, 2, shape.dt)
                .unwrap()
                .with_seed(1)
                .with_semi_markov(2, 40, 1e-6)
                .unwrap();
            let s = score_with(&shape, &options).unwrap();
            eprintln!("{name} K={k}: {s:?}");
            assert!(s.in_order, "{name} K={k}: states visited {:?}", s.visited);
            assert!(
                s.path_error_pct <= 2.0,
                "{name} K={k}: path error {:.2} %",
                s.path_error_pct
            );
            assert!(
                s.rmse_ratio <= 1.3,
                "{name} K={k}: RMSE ratio {:.2}",
                s.rmse_ratio
            );
            assert!(
                (s.length_ratio - 1.0).abs() <= 0.1,
                "{name} K={k}: length ratio {:.3}",
                s.length_ratio
            );
        }
    }
}
