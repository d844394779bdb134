//! The forward filter on a long-duration model learned from real data
//! (LASA Sshape, K = 12, dmax 69-124, `data/lasa/Sshape/model_k12.json`),
//! stepped with a demonstration's observations and without: the default
//! linear kernel, whose fast paths skip empty histories and sum in log
//! space those whose mass sits at durations of tiny weight, agrees with
//! the log-space reference kernel, and its normaliser is the
//! explicit-duration likelihood of `hsmm::decode`.

use duration::DurationKind;
use hsmm::filter::Kernel;
use hsmm::{Ending, Filter, Inputs};

fn data(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/lasa/Sshape")
        .join(name)
}

#[test]
fn the_linear_kernel_agrees_with_the_log_kernel_on_a_long_duration_model() {
    let model = model_file::ModelFile::<DurationKind>::load(data("model_k12.json"))
        .expect("the model file")
        .model;
    let demo = csv_table::Table::read(data("demo_3.csv")).expect("a demonstration");
    let (x, dt) = (&demo.rows, model.dt());
    let obs: Vec<Vec<f64>> = (0..x.len() - 1)
        .map(|t| {
            let v = |j: usize| (x[t + 1][j] - x[t][j]) / dt;
            vec![x[t][0], x[t][1], v(0), v(1)]
        })
        .collect();
    for observed in [true, false] {
        let mut fast = Filter::new(model.hsmm());
        let mut reference = Filter::new(model.hsmm()).with_kernel(Kernel::Log);
        let mut worst = 0.0f64;
        for z in &obs {
            let z = observed.then_some(z.as_slice());
            let a = fast.step(z, &[]).unwrap().h.to_vec();
            let b = reference.step(z, &[]).unwrap().h.to_vec();
            worst = a
                .iter()
                .zip(&b)
                .map(|(p, q)| (p - q).abs())
                .fold(worst, f64::max);
            let (la, lb) = (fast.log_normaliser(), reference.log_normaliser());
            assert!((la - lb).abs() <= 1e-9 * lb.abs().max(1.0), "{la} vs {lb}");
        }
        assert!(worst < 1e-9, "observed {observed}: h differs by {worst}");
    }
    // With observations, the normaliser (as a prefix) is the likelihood
    // the explicit-duration forward-backward computes.
    let mut filter = Filter::new(model.hsmm());
    for z in &obs {
        filter.step(Some(z), &[]).unwrap();
    }
    let decoded = hsmm::decode(model.hsmm(), &obs, Inputs::None, Ending::Prefix, u64::MAX).unwrap();
    let ll = decoded.log_likelihood;
    assert!(
        (filter.log_normaliser() - ll).abs() <= 1e-9 * ll.abs(),
        "{} vs {ll}",
        filter.log_normaliser()
    );
}
