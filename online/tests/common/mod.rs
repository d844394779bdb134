//! A small ADHSMM like the handover's: three left-right states over
//! `[x, dx]` in 3-D, durations conditioned on a 2-D input by GMMs.

use duration::{DurationKind, GmmDuration};
use gauss::{Gaussian, Gmm};
use hsmm::Adhsmm;
use trajectory::Retriever;

pub const DT: f64 = 0.04;

pub fn model() -> Adhsmm {
    let emission = |x: f64| {
        let mut cov = vec![0.0; 36];
        for i in 0..6 {
            cov[i * 7] = if i < 3 { 1e-4 } else { 1e-2 };
        }
        Gaussian::from_slices(&[x, 0.5 * x, 0.2, 0.0, 0.0, 0.0], &cov).unwrap()
    };
    // log d grows with u0 (about 10 steps at u0 = 0, 20 at u0 = 1).
    let duration = |shift: f64| {
        let joint = Gaussian::from_slices(
            &[0.5, 0.3, 10f64.ln() + shift + 0.35],
            &[0.1, 0.0, 0.05, 0.0, 0.1, 0.0, 0.05, 0.0, 0.03],
        )
        .unwrap();
        DurationKind::from(GmmDuration::new(Gmm::new(vec![1.0], vec![joint]).unwrap()).unwrap())
    };
    Adhsmm::new(
        vec![1.0, 0.0, 0.0],
        vec![
            vec![0.0, 1.0, 0.0],
            vec![0.0, 0.0, 1.0],
            vec![0.0, 0.0, 0.0],
        ],
        vec![emission(0.0), emission(0.2), emission(0.4)],
        vec![duration(0.0), duration(0.1), duration(-0.2)],
    )
    .unwrap()
}

pub fn retriever(model: &Adhsmm) -> Retriever {
    Retriever::new(model.emissions(), 2, DT).unwrap()
}
