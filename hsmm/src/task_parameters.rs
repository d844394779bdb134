//! Task-parameterised emissions (beyond the paper, its section 5; Calinon
//! 2016, "A tutorial on task-parameterized movement learning and
//! retrieval", eq. 2-5): each state holds one Gaussian per task frame, in
//! that frame's coordinates, and a situation's frames `{A_j, b_j}` give
//! the state's Gaussian in the base frame as the product of the mapped ones
//! (conventions, "Task parameters").
//!
//! A [`TpGaussian`] is an [`Emission`] like any other: its observation is
//! the base-frame observation seen from each of the `P` frames, stacked
//! (`P E` values, [`project`]); its density is the product of the frames'
//! densities there (eq. 3 of the tutorial, the E-step of TP-GMM), and its
//! M-step fits each frame's Gaussian to the observations projected into
//! that frame ([`FitEmission`]). [`TpGaussian::given`] and
//! [`Model::given`] turn it into the Gaussian of a situation, for
//! retrieval, the LQR and the online controller.
use crate::{Emission, FitEmission, Hsmm, HsmmError, Model};
use duration::DurationModel;
use gauss::{Frame, GaussError, Gaussian, SuffStats};
use nalgebra::DMatrix;

/// One state's emission: a Gaussian over `[x, dx, ddx]` in each task frame's
/// coordinates (all of one dimension `E`).
#[derive(Debug, Clone, PartialEq)]
pub struct TpGaussian {
    frames: Vec<Gaussian>,
    /// Frame `j`'s `Sigma_j^-1` (`E x E`, row-major) at `[j E^2..]`, for
    /// [`TpGaussian::given_into`].
    precisions: Vec<f64>,
    /// Frame `j`'s `Sigma_j^-1 mu_j` at `[j E..]`.
    informations: Vec<f64>,
}

impl TpGaussian {
    /// The emission of frame-local Gaussians, frame `j` at `[j]`.
    ///
    /// # Errors
    /// [`HsmmError::InvalidModel`] for no Gaussian or Gaussians of
    /// different dimensions.
    pub fn new(frames: Vec<Gaussian>) -> Result<Self, HsmmError> {
        let bad = |field: String, reason: String| HsmmError::InvalidModel { field, reason };
        let first = frames
            .first()
            .ok_or_else(|| bad("frames".into(), "no frame".into()))?;
        if let Some(j) = frames.iter().position(|g| g.dim() != first.dim()) {
            return Err(bad(
                format!("frames[{j}]"),
                format!(
                    "{} values, expected E = {} as in frames[0]",
                    frames[j].dim(),
                    first.dim()
                ),
            ));
        }
        let e = first.dim();
        let mut precisions = Vec::with_capacity(frames.len() * e * e);
        let mut informations = Vec::with_capacity(frames.len() * e);
        for g in &frames {
            let p = g.precision();
            precisions.extend(p.transpose().iter());
            informations.extend((&p * g.mean()).iter());
        }
        Ok(TpGaussian {
            frames,
            precisions,
            informations,
        })
    }

    /// The frame-local Gaussians.
    pub fn frames(&self) -> &[Gaussian] {
        &self.frames
    }

    /// Number of frames `P`.
    pub fn num_frames(&self) -> usize {
        self.frames.len()
    }

    /// Dimension `E` of an observation in one frame (that of the base frame).
    pub fn local_dim(&self) -> usize {
        self.frames[0].dim()
    }

    /// The state's Gaussian in the base frame for the situation `frames`
    /// (eq. 5 of the tutorial): the product of `N(A_j mu_j + b_j, A_j
    /// Sigma_j A_j')`, the derivative blocks mapped by `A_j` alone.
    ///
    /// # Errors
    /// [`HsmmError::Data`] when the frames are not `P` of dimension
    /// `E / nb_deriv`; [`HsmmError::Gauss`] when a product is numerically
    /// singular.
    pub fn given(&self, frames: &[Frame]) -> Result<Gaussian, HsmmError> {
        let e = self.local_dim();
        let (mut mean, mut cov) = (vec![0.0; e], vec![0.0; e * e]);
        self.given_into(frames, &mut mean, &mut cov, &mut ProductScratch::new(e))?;
        Ok(Gaussian::from_slices(&mean, &cov)?)
    }
}

/// Buffers for [`TpGaussian::given_into`], for emissions of `E` values.
#[derive(Debug, Clone, PartialEq)]
pub struct ProductScratch {
    e: usize,
    precision: Vec<f64>,
    mapped: Vec<f64>,
    work: Vec<f64>,
    information: Vec<f64>,
    local: Vec<f64>,
}

impl ProductScratch {
    /// Buffers for emissions of `e` values.
    pub fn new(e: usize) -> Self {
        ProductScratch {
            e,
            precision: vec![0.0; e * e],
            mapped: vec![0.0; e * e],
            work: vec![0.0; e * e],
            information: vec![0.0; e],
            local: vec![0.0; e],
        }
    }
}

impl TpGaussian {
    /// [`TpGaussian::given`] into `mean` (`E` values) and `cov` (`E x E`,
    /// row-major), allocation-free: the precision `sum_j B_j^-T Sigma_j^-1
    /// B_j^-1` and information `sum_j B_j^-T Sigma_j^-1 (mu_j + B_j^-1 b_j)`
    /// (`B_j` = `A_j` on every derivative block, `b_j` on the positions),
    /// then their solve.
    ///
    /// # Errors
    /// As [`TpGaussian::given`]; [`HsmmError::Data`] for buffers of other
    /// sizes.
    pub fn given_into(
        &self,
        frames: &[Frame],
        mean: &mut [f64],
        cov: &mut [f64],
        scratch: &mut ProductScratch,
    ) -> Result<(), HsmmError> {
        let e = self.local_dim();
        check_frames(frames, self.num_frames(), e)?;
        if scratch.e != e || mean.len() != e || cov.len() != e * e {
            return Err(HsmmError::Data(format!(
                "buffers of {}, {} and {} values for a product of E = {e}",
                mean.len(),
                cov.len(),
                scratch.e
            )));
        }
        let d = frames[0].dim();
        let s = scratch;
        s.precision.fill(0.0);
        s.information.fill(0.0);
        for (j, f) in frames.iter().enumerate() {
            let inv = f.a_inv();
            let lambda = &self.precisions[j * e * e..(j + 1) * e * e];
            // B^-1 entry (k, c): A^-1 on the diagonal blocks.
            let b_inv = |k: usize, c: usize| {
                if k / d == c / d {
                    inv[(k % d, c % d)]
                } else {
                    0.0
                }
            };
            // mapped = Lambda B^-1.
            for r in 0..e {
                for c in 0..e {
                    let block = (c / d) * d;
                    s.mapped[r * e + c] = (block..block + d)
                        .map(|k| lambda[r * e + k] * b_inv(k, c))
                        .sum();
                }
            }
            // precision += B^-T mapped.
            for r in 0..e {
                let block = (r / d) * d;
                for c in 0..e {
                    s.precision[r * e + c] += (block..block + d)
                        .map(|k| b_inv(k, r) * s.mapped[k * e + c])
                        .sum::<f64>();
                }
            }
            // local = eta + Lambda c, c = B^-1 b (positions only).
            for r in 0..e {
                let lc: f64 = (0..d)
                    .map(|k| {
                        lambda[r * e + k] * (0..d).map(|q| inv[(k, q)] * f.b()[q]).sum::<f64>()
                    })
                    .sum();
                s.local[r] = self.informations[j * e + r] + lc;
            }
            // information += B^-T local.
            for r in 0..e {
                let block = (r / d) * d;
                s.information[r] += (block..block + d)
                    .map(|k| b_inv(k, r) * s.local[k])
                    .sum::<f64>();
            }
        }
        // Symmetric up to round-off: its lower triangle is what counts.
        cov.copy_from_slice(&s.precision);
        gauss::dense::spd_inverse_in_place(cov, e, &mut s.work)?;
        for (r, m) in mean.iter_mut().enumerate() {
            *m = (0..e).map(|c| cov[r * e + c] * s.information[c]).sum();
        }
        Ok(())
    }
}

/// Checks that `frames` are `p` frames whose dimension divides `e`.
fn check_frames(frames: &[Frame], p: usize, e: usize) -> Result<(), HsmmError> {
    if frames.len() != p {
        return Err(HsmmError::Data(format!(
            "{} frames given, the model has P = {p}",
            frames.len()
        )));
    }
    if let Some((j, f)) = frames
        .iter()
        .enumerate()
        .find(|(_, f)| f.dim() == 0 || e % f.dim() != 0 || f.dim() * 3 < e)
    {
        return Err(HsmmError::Data(format!(
            "frame {j} has dimension {}, which is not the position dimension of observations \
             of E = {e} values",
            f.dim()
        )));
    }
    Ok(())
}

/// The base-frame observation `zeta` (`E` values) seen from each frame,
/// stacked: `P E` values, frame `j`'s at `[j E, (j + 1) E)` (positions by
/// `A_j^-1 (x - b_j)`, derivatives by `A_j^-1`), into `out`.
///
/// # Errors
/// [`HsmmError::Data`] when `zeta` is not whole blocks of the frames'
/// dimension or `out` is not `P E` values.
pub fn project(zeta: &[f64], frames: &[Frame], out: &mut [f64]) -> Result<(), HsmmError> {
    let e = zeta.len();
    if out.len() != e * frames.len() {
        return Err(HsmmError::Data(format!(
            "{} values for the projection of {e} into {} frames",
            out.len(),
            frames.len()
        )));
    }
    for (f, o) in frames.iter().zip(out.chunks_mut(e.max(1))) {
        f.to_local(zeta, o).map_err(|_| {
            HsmmError::Data(format!("frame of dimension {} for {e} values", f.dim()))
        })?;
    }
    Ok(())
}

/// The prior of a [`TpGaussian`]'s M-step: one prior scatter per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FramePriors {
    /// `psi_j`, `E x E`, frame `j` at `[j]`.
    pub psi: Vec<DMatrix<f64>>,
}

impl Emission for TpGaussian {
    /// `P E`: the observation seen from every frame ([`project`]).
    fn emission_dim(&self) -> usize {
        self.frames.len() * self.local_dim()
    }

    /// `sum_j ln N(x^(j) | mu_j, Sigma_j)` over the frames' parts `x^(j)`
    /// of the stacked observation (eq. 3 of the tutorial).
    fn log_likelihood(&self, x: &[f64]) -> f64 {
        let e = self.local_dim();
        self.frames
            .iter()
            .zip(x.chunks(e))
            .map(|(g, xj)| g.log_pdf_unchecked(xj))
            .sum()
    }
}

impl FitEmission for TpGaussian {
    /// The weighted moments of the stacked observation: frame `j`'s are
    /// its diagonal block.
    type Stats = SuffStats;
    type Prior = FramePriors;

    fn stats(dim: usize) -> SuffStats {
        SuffStats::new(dim)
    }

    /// Each frame's prior as [`Gaussian`]'s, on that frame's part of the
    /// samples.
    fn data_prior(
        samples: &[&[f64]],
        dim: usize,
        frames: usize,
        regularization: f64,
        states: usize,
    ) -> FramePriors {
        let p = frames.max(1);
        let e = dim / p;
        let psi = (0..p)
            .map(|j| {
                let part: Vec<&[f64]> = samples
                    .iter()
                    .filter_map(|x| x.get(j * e..(j + 1) * e))
                    .collect();
                <Gaussian as FitEmission>::data_prior(&part, e, 1, regularization, states)
            })
            .collect();
        FramePriors { psi }
    }

    /// Frame `j`'s Gaussian from its block of the moments, covariance
    /// `(scatter_jj + psi_j) / weight`: the MAP estimate, as the density
    /// is a product over the frames.
    fn solve(stats: &SuffStats, prior: &FramePriors) -> Result<Self, HsmmError> {
        let p = prior.psi.len();
        if p == 0 || stats.dim() % p != 0 {
            return Err(GaussError::Dimension {
                expected: p.max(1),
                found: stats.dim(),
            }
            .into());
        }
        if stats.weight() <= 0.0 {
            return Err(GaussError::Empty("statistics").into());
        }
        let e = stats.dim() / p;
        let frames = prior
            .psi
            .iter()
            .enumerate()
            .map(|(j, psi)| {
                let mean = stats.mean().rows(j * e, e).into_owned();
                let scatter = stats.scatter().view((j * e, j * e), (e, e));
                let cov = (scatter + psi) / stats.weight();
                Gaussian::new(mean, (&cov + cov.transpose()) * 0.5)
            })
            .collect::<Result<Vec<_>, _>>()?;
        TpGaussian::new(frames)
    }

    /// Each frame's mean and covariance.
    fn parameters(&self) -> usize {
        let e = self.local_dim();
        self.num_frames() * (e + e * (e + 1) / 2)
    }

    /// `-1/2 sum_j tr(psi_j Sigma_j^-1)`.
    fn log_prior(&self, prior: &FramePriors) -> f64 {
        self.frames
            .iter()
            .zip(&prior.psi)
            .map(|(g, psi)| -0.5 * (psi * g.precision()).trace())
            .sum()
    }
}

impl<D: DurationModel + Clone> Model<TpGaussian, D> {
    /// Position dimension `D` of the base frame (`E / (P nb_deriv)`).
    pub fn base_position_dim(&self) -> usize {
        self.emissions()[0].local_dim() / self.nb_deriv().get()
    }

    /// The model of one situation: every state's Gaussian the product for
    /// `frames` ([`TpGaussian::given`]), the rest unchanged (durations,
    /// transitions, sampling): a plain model for retrieval, the LQR and
    /// the online controller.
    ///
    /// # Errors
    /// Those of [`TpGaussian::given`], naming the state.
    pub fn given(&self, frames: &[Frame]) -> Result<Model<Gaussian, D>, HsmmError> {
        let emissions = self.given_emissions(frames)?;
        let hsmm = self.hsmm().with_emissions(emissions)?;
        Model::new(hsmm, self.nb_deriv(), self.dt())
    }
}

impl<D: DurationModel> Hsmm<TpGaussian, D> {
    /// Number of task frames `P`.
    pub fn num_frames(&self) -> usize {
        self.emissions()[0].num_frames()
    }

    /// Every state's Gaussian for `frames` ([`TpGaussian::given`]).
    ///
    /// # Errors
    /// As [`TpGaussian::given`], naming the state.
    pub fn given_emissions(&self, frames: &[Frame]) -> Result<Vec<Gaussian>, HsmmError> {
        check_frames(frames, self.num_frames(), self.emissions()[0].local_dim())?;
        self.emissions()
            .iter()
            .enumerate()
            .map(|(i, g)| {
                g.given(frames).map_err(|e| HsmmError::InvalidModel {
                    field: format!("emissions[{i}]"),
                    reason: format!("its product Gaussian for these frames: {e}"),
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gauss::proptest::{dvector, spd};
    use nalgebra::DVector;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// The allocation-free product is the dense one (each frame's
        /// Gaussian mapped to the base, then their product): two frames
        /// over `[x, dx]` in 2-D, turned, scaled and moved.
        #[test]
        fn given_into_is_the_dense_product(
            s0 in spd(4, 0.1), s1 in spd(4, 0.1),
            m0 in dvector(4, -1.0..1.0), m1 in dvector(4, -1.0..1.0),
            theta in -3.0f64..3.0, scale in 0.3f64..2.0, b in dvector(2, -1.0..1.0),
        ) {
            let tp = TpGaussian::new(vec![
                Gaussian::new(m0, s0).unwrap(),
                Gaussian::new(m1, s1).unwrap(),
            ]).unwrap();
            let (sn, cs) = theta.sin_cos();
            let a = DMatrix::from_row_slice(2, 2, &[cs, -sn, sn, cs]) * scale;
            let frames = [Frame::identity(2), Frame::new(a, b).unwrap()];
            let mapped: Vec<Gaussian> =
                tp.frames().iter().zip(&frames).map(|(g, f)| f.to_base(g).unwrap()).collect();
            let want = gauss::product(&mapped).unwrap();
            let (mut mean, mut cov) = ([0.0; 4], [0.0; 16]);
            tp.given_into(&frames, &mut mean, &mut cov, &mut ProductScratch::new(4)).unwrap();
            let tol = 1e-9 * (1.0 + want.cov().amax());
            for r in 0..4 {
                prop_assert!((mean[r] - want.mean()[r]).abs() < 1e-9 * (1.0 + want.mean().amax()));
                for c in 0..4 {
                    prop_assert!((cov[r * 4 + c] - want.cov()[(r, c)]).abs() < tol);
                }
            }
        }
    }

    #[test]
    fn the_density_is_the_product_of_the_frames_densities() {
        let g0 = Gaussian::from_slices(&[0.0, 1.0], &[1.0, 0.2, 0.2, 0.5]).unwrap();
        let g1 = Gaussian::from_slices(&[2.0, -1.0], &[0.3, 0.0, 0.0, 0.7]).unwrap();
        let tp = TpGaussian::new(vec![g0.clone(), g1.clone()]).unwrap();
        let x = [0.1, 0.2, 1.5, -0.5];
        let want = g0.log_pdf(&x[..2]).unwrap() + g1.log_pdf(&x[2..]).unwrap();
        assert_eq!(tp.emission_dim(), 4);
        assert!((tp.log_likelihood(&x) - want).abs() < 1e-14);
        assert!(TpGaussian::new(vec![]).is_err());
        let g3 = Gaussian::from_slices(&[0.0], &[1.0]).unwrap();
        let e = TpGaussian::new(vec![g0, g3]).unwrap_err().to_string();
        assert!(e.starts_with("frames[1]:"), "{e}");
    }

    #[test]
    fn given_checks_the_frames() {
        let g = Gaussian::from_slices(&[0.0, 1.0], &[1.0, 0.0, 0.0, 1.0]).unwrap();
        let tp = TpGaussian::new(vec![g.clone(), g]).unwrap();
        let f = Frame::identity(2);
        let e = tp.given(std::slice::from_ref(&f)).unwrap_err().to_string();
        assert!(e.contains("1 frames given, the model has P = 2"), "{e}");
        let e = tp
            .given(&[f.clone(), Frame::identity(3)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("frame 1 has dimension 3"), "{e}");
        // Two identical identity frames: the product halves the covariance.
        let p = tp.given(&[f.clone(), f]).unwrap();
        assert!((p.cov()[(0, 0)] - 0.5).abs() < 1e-12);
        let mut scratch = ProductScratch::new(2);
        let e = tp
            .given_into(
                &[Frame::identity(2), Frame::identity(2)],
                &mut [0.0; 2],
                &mut [0.0; 3],
                &mut scratch,
            )
            .unwrap_err()
            .to_string();
        assert!(e.contains("buffers of 2, 3 and 2 values"), "{e}");
        let mut out = [0.0; 4];
        let frame = Frame::new(
            DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 4.0]),
            DVector::from_column_slice(&[1.0, 1.0]),
        )
        .unwrap();
        project(&[3.0, 5.0], &[Frame::identity(2), frame], &mut out).unwrap();
        assert_eq!(out, [3.0, 5.0, 1.0, 1.0]);
        assert!(project(&[3.0, 5.0], &[Frame::identity(2)], &mut out).is_err());
    }
}
