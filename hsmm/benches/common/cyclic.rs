//! The model of the filter benchmarks (`benches/filter.rs`) and of the
//! instruction-count example (`examples/filter_steps.rs`).
use duration::{DurationKind, GmmDuration, Lognormal};
use gauss::{Gaussian, Gmm};
use hsmm::Adhsmm;

/// K states in a cycle; `gmm`: durations conditioned on a 1-D input.
pub fn cyclic_model(k: usize, gmm: bool) -> Adhsmm {
    let mut prior = vec![0.0; k];
    prior[0] = 1.0;
    let transition = (0..k)
        .map(|i| {
            (0..k)
                .map(|j| f64::from(u8::from(j == (i + 1) % k)))
                .collect()
        })
        .collect();
    let emissions = (0..k)
        .map(|i| {
            let m = [i as f64, 0.5, -(i as f64), 0.1];
            let mut c = [0.0; 16];
            for d in 0..4 {
                c[d * 5] = 0.3;
            }
            Gaussian::from_slices(&m, &c).unwrap()
        })
        .collect();
    // dmax = floor(exp(ln 50 + 2 sqrt(0.12))) = 100.
    let durations = (0..k)
        .map(|_| -> DurationKind {
            if gmm {
                let g =
                    Gaussian::from_slices(&[0.0, 50f64.ln()], &[1.0, 0.05, 0.05, 0.1225]).unwrap();
                GmmDuration::new(Gmm::new(vec![1.0], vec![g]).unwrap())
                    .unwrap()
                    .into()
            } else {
                Lognormal::new(50f64.ln(), 0.12).unwrap().into()
            }
        })
        .collect();
    Adhsmm::new(prior, transition, emissions, durations).unwrap()
}
