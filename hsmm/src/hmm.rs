//! The hidden Markov model (Rozo et al. 2016, section 3.1, eq. 1): forward-
//! backward (scaled; in log space as reference and fallback), Viterbi,
//! Baum-Welch with the topology fixed (a zero transition stays zero), and its
//! view as an HSMM with geometric durations.
use crate::error::check_row;
use crate::learn::threads::{default_threads, map_items};
use crate::semi_markov::check_chain;
use crate::{Emission, FitEmission, Hsmm, HsmmError};
use duration::geometric::Geometric;
use gauss::log_sum_exp;
use std::num::NonZeroUsize;

/// An HMM: prior `Pi`, transitions `a_{i,j}` including the self-transitions,
/// one emission per state.
#[derive(Debug, Clone, PartialEq)]
pub struct Hmm<E> {
    prior: Vec<f64>,
    transition: Vec<Vec<f64>>,
    emissions: Vec<E>,
}

/// Posterior of one sequence: `gamma[t * K + i] = P(s_t = i | zeta)`,
/// `xi[i * K + j] = sum_t P(s_t = i, s_{t+1} = j | zeta)`, and `ln P(zeta)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Posterior {
    /// `P(s_t = i | zeta)`, T rows of K.
    pub gamma: Vec<f64>,
    /// Expected transition counts, K rows of K.
    pub xi: Vec<f64>,
    /// `ln P(zeta)`.
    pub log_likelihood: f64,
}

/// Options of [`Hmm::baum_welch`].
#[derive(Debug, Clone, PartialEq)]
pub struct BaumWelchOptions<P> {
    /// Most iterations.
    pub max_iterations: usize,
    /// Stop when an iteration raises the log-likelihood by at most
    /// `tolerance * max(1, |log-likelihood|)`.
    pub tolerance: f64,
    /// Prior of every emission's M-step (Gaussian: the scatter `psi`, E x E).
    pub emission_prior: P,
}

/// What [`Hmm::baum_welch`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct BaumWelchReport {
    /// Iterations run.
    pub iterations: usize,
    /// Total log-likelihood of the sequences after the last M-step.
    pub log_likelihood: f64,
    /// Total log-likelihood before each M-step.
    pub history: Vec<f64>,
    /// Whether the tolerance was reached.
    pub converged: bool,
}

impl<E: Emission> Hmm<E> {
    /// Checks and assembles an HMM (same rules as [`Hsmm::new`]; a row of
    /// zeros is refused here: every HMM state has somewhere to go).
    ///
    /// # Errors
    /// [`HsmmError::InvalidModel`] naming the field.
    pub fn new(
        prior: Vec<f64>,
        transition: Vec<Vec<f64>>,
        emissions: Vec<E>,
    ) -> Result<Self, HsmmError> {
        check_chain(&prior, &transition, &emissions)?;
        if let Some(i) = transition.iter().position(|r| r.iter().all(|&a| a == 0.0)) {
            return Err(HsmmError::InvalidModel {
                field: format!("transition[{i}]"),
                reason: "all 0: an HMM state must have a successor".into(),
            });
        }
        Ok(Hmm {
            prior,
            transition,
            emissions,
        })
    }

    /// Number of states K.
    pub fn num_states(&self) -> usize {
        self.prior.len()
    }

    /// Prior `Pi`.
    pub fn prior(&self) -> &[f64] {
        &self.prior
    }

    /// Transitions, row = from.
    pub fn transition(&self) -> &[Vec<f64>] {
        &self.transition
    }

    /// Emissions.
    pub fn emissions(&self) -> &[E] {
        &self.emissions
    }

    /// `ln N(zeta_t | state i)`, T rows of K.
    ///
    /// # Errors
    /// [`HsmmError::Dimension`] / [`HsmmError::NonFinite`] naming the row.
    pub fn log_emissions(&self, obs: &[Vec<f64>]) -> Result<Vec<f64>, HsmmError> {
        let e = self.emissions[0].emission_dim();
        let mut out = Vec::with_capacity(obs.len() * self.num_states());
        for (t, x) in obs.iter().enumerate() {
            check_row(x, e, || format!("observation {t}"))?;
            out.extend(self.emissions.iter().map(|m| m.log_likelihood(x)));
        }
        Ok(out)
    }

    fn log_transition(&self) -> Vec<f64> {
        self.transition
            .iter()
            .flat_map(|r| r.iter().map(|a| a.ln()))
            .collect()
    }

    /// Forward-backward (Rabiner's per-step scaling: one `exp` per
    /// emission term, none per transition), the emissions of each step taken
    /// relative to its best state, so an outlier observation cannot
    /// underflow every state. Where a step's scaled forward variable still
    /// vanishes in f64, the log-space recursion decides ([`Self::log_posterior`]).
    ///
    /// # Errors
    /// [`HsmmError::Data`] for no observation or a sequence the model gives
    /// probability 0; those of [`Self::log_emissions`].
    pub fn posterior(&self, obs: &[Vec<f64>]) -> Result<Posterior, HsmmError> {
        let k = self.num_states();
        let t_len = obs.len();
        if t_len == 0 {
            return Err(HsmmError::Data("an empty sequence has no posterior".into()));
        }
        let mut b = self.log_emissions(obs)?;
        // b[t] = exp(ln N_t - m_t), m_t the step's largest log-emission.
        let mut log_scale = 0.0;
        for row in b.chunks_mut(k) {
            let m = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if !m.is_finite() {
                return self.log_posterior(obs);
            }
            log_scale += m;
            row.iter_mut().for_each(|x| *x = (*x - m).exp());
        }
        let a: Vec<f64> = self.transition.iter().flatten().copied().collect();
        // alpha[t] = P(s_t, zeta_0..t) / prod_{s <= t} c_s (sums to 1).
        let mut alpha = vec![0.0; t_len * k];
        let mut c = vec![0.0; t_len];
        for t in 0..t_len {
            let (done, row) = alpha.split_at_mut(t * k);
            let row = &mut row[..k];
            if t == 0 {
                row.iter_mut().zip(&self.prior).for_each(|(x, p)| *x = *p);
            } else {
                let prev = &done[(t - 1) * k..];
                for (i, &p) in prev.iter().enumerate() {
                    if p != 0.0 {
                        row.iter_mut()
                            .zip(&a[i * k..(i + 1) * k])
                            .for_each(|(x, aij)| *x += p * aij);
                    }
                }
            }
            row.iter_mut().zip(&b[t * k..]).for_each(|(x, bj)| *x *= bj);
            let s: f64 = row.iter().sum();
            if !(s > 0.0 && s.is_finite()) {
                return self.log_posterior(obs);
            }
            row.iter_mut().for_each(|x| *x /= s);
            c[t] = s;
        }
        let ll = log_scale + c.iter().map(|s| s.ln()).sum::<f64>();
        // beta[t] = P(zeta_t+1.. | s_t) / prod_{s > t} c_s; gamma = alpha beta.
        let mut beta = vec![1.0; t_len * k];
        let mut xi = vec![0.0; k * k];
        let mut next = vec![0.0; k];
        for t in (0..t_len - 1).rev() {
            // next_j = b_{t+1,j} beta_{t+1,j} / c_{t+1}.
            next.iter_mut()
                .zip(&b[(t + 1) * k..(t + 2) * k])
                .zip(&beta[(t + 1) * k..(t + 2) * k])
                .for_each(|((n, bj), be)| *n = bj * be / c[t + 1]);
            for i in 0..k {
                let ai = &a[i * k..(i + 1) * k];
                let s: f64 = ai.iter().zip(&next).map(|(x, y)| x * y).sum();
                if !s.is_finite() {
                    // A state the forward pass gives no weight can have a
                    // scaled beta past f64 (its gamma would be 0 x inf).
                    return self.log_posterior(obs);
                }
                beta[t * k + i] = s;
                let al = alpha[t * k + i];
                if al != 0.0 {
                    xi[i * k..(i + 1) * k]
                        .iter_mut()
                        .zip(ai.iter().zip(&next))
                        .for_each(|(x, (aij, n))| *x += al * aij * n);
                }
            }
        }
        let gamma = alpha.iter().zip(&beta).map(|(a, b)| a * b).collect();
        Ok(Posterior {
            gamma,
            xi,
            log_likelihood: ll,
        })
    }

    /// [`Self::posterior`] in log space throughout (no scaling to
    /// underflow, an `exp` per term): the reference, and where a scaled
    /// forward variable vanishes.
    ///
    /// # Errors
    /// As [`Self::posterior`].
    pub fn log_posterior(&self, obs: &[Vec<f64>]) -> Result<Posterior, HsmmError> {
        let k = self.num_states();
        let t_len = obs.len();
        if t_len == 0 {
            return Err(HsmmError::Data("an empty sequence has no posterior".into()));
        }
        let lb = self.log_emissions(obs)?;
        let la_t = self.log_transition();
        let mut la = vec![0.0; t_len * k];
        let mut terms = vec![0.0; k];
        for i in 0..k {
            la[i] = self.prior[i].ln() + lb[i];
        }
        for t in 1..t_len {
            for j in 0..k {
                for (i, term) in terms.iter_mut().enumerate() {
                    *term = la[(t - 1) * k + i] + la_t[i * k + j];
                }
                la[t * k + j] = log_sum_exp(&terms) + lb[t * k + j];
            }
        }
        let ll = log_sum_exp(&la[(t_len - 1) * k..]);
        if !ll.is_finite() {
            return Err(HsmmError::Data(
                "a sequence has probability 0 (or a non-finite likelihood) under the HMM".into(),
            ));
        }
        let mut lbeta = vec![0.0; t_len * k];
        for t in (0..t_len - 1).rev() {
            for i in 0..k {
                for (j, term) in terms.iter_mut().enumerate() {
                    *term = la_t[i * k + j] + lb[(t + 1) * k + j] + lbeta[(t + 1) * k + j];
                }
                lbeta[t * k + i] = log_sum_exp(&terms);
            }
        }
        let gamma: Vec<f64> = la
            .iter()
            .zip(&lbeta)
            .map(|(a, b)| (a + b - ll).exp())
            .collect();
        let mut xi = vec![0.0; k * k];
        for t in 0..t_len - 1 {
            for i in 0..k {
                for j in 0..k {
                    let l = la[t * k + i]
                        + la_t[i * k + j]
                        + lb[(t + 1) * k + j]
                        + lbeta[(t + 1) * k + j]
                        - ll;
                    xi[i * k + j] += l.exp();
                }
            }
        }
        Ok(Posterior {
            gamma,
            xi,
            log_likelihood: ll,
        })
    }

    /// The most likely state sequence (Viterbi, log space; ties go to the
    /// lower index) and its log-probability.
    ///
    /// # Errors
    /// As [`Self::posterior`].
    pub fn viterbi(&self, obs: &[Vec<f64>]) -> Result<(Vec<usize>, f64), HsmmError> {
        let k = self.num_states();
        let t_len = obs.len();
        if t_len == 0 {
            return Err(HsmmError::Data(
                "an empty sequence has no state path".into(),
            ));
        }
        let lb = self.log_emissions(obs)?;
        let la_t = self.log_transition();
        let mut delta: Vec<f64> = (0..k).map(|i| self.prior[i].ln() + lb[i]).collect();
        let mut next = vec![0.0; k];
        let mut back = vec![0usize; t_len * k];
        for t in 1..t_len {
            for j in 0..k {
                let mut best = 0;
                let mut best_v = f64::NEG_INFINITY;
                for (i, d) in delta.iter().enumerate() {
                    let v = d + la_t[i * k + j];
                    if v > best_v {
                        best_v = v;
                        best = i;
                    }
                }
                back[t * k + j] = best;
                next[j] = best_v + lb[t * k + j];
            }
            std::mem::swap(&mut delta, &mut next);
        }
        let mut s = 0;
        for i in 1..k {
            if delta[i] > delta[s] {
                s = i;
            }
        }
        let score = delta[s];
        if !score.is_finite() {
            return Err(HsmmError::Data(
                "a sequence has no path of non-zero probability under the HMM".into(),
            ));
        }
        let mut path = vec![0; t_len];
        path[t_len - 1] = s;
        for t in (1..t_len).rev() {
            s = back[t * k + s];
            path[t - 1] = s;
        }
        Ok((path, score))
    }

    /// Baum-Welch over several sequences with the topology fixed: zero
    /// transitions and prior entries stay zero; a state left without weight
    /// keeps its emission, a row without expected counts keeps its values.
    /// On the machine's threads ([`Self::baum_welch_threads`]).
    ///
    /// # Errors
    /// [`HsmmError::EmissionFit`] naming the state; those of [`Self::posterior`].
    pub fn baum_welch(
        &mut self,
        sequences: &[Vec<Vec<f64>>],
        options: &BaumWelchOptions<E::Prior>,
    ) -> Result<BaumWelchReport, HsmmError>
    where
        E: FitEmission + Send + Sync,
        E::Prior: Sync,
    {
        self.baum_welch_threads(sequences, options, default_threads())
    }

    /// [`Self::baum_welch`] with each E-step's sequences and each M-step's
    /// emissions shared out among `threads` threads (1: the caller's only).
    /// The posteriors are summed in the order of the sequences, so the
    /// model has the same bits for any number of threads.
    ///
    /// # Errors
    /// As [`Self::baum_welch`].
    pub fn baum_welch_threads(
        &mut self,
        sequences: &[Vec<Vec<f64>>],
        options: &BaumWelchOptions<E::Prior>,
        threads: NonZeroUsize,
    ) -> Result<BaumWelchReport, HsmmError>
    where
        E: FitEmission + Send + Sync,
        E::Prior: Sync,
    {
        let threads = threads.get();
        let k = self.num_states();
        let dim = self.emissions[0].emission_dim();
        let samples: Vec<&[f64]> = sequences
            .iter()
            .flat_map(|s| s.iter().map(|x| x.as_slice()))
            .collect();
        let mut history = Vec::new();
        let mut converged = false;
        let mut iterations = 0;
        let mut weights = vec![vec![0.0; samples.len()]; k];
        while iterations < options.max_iterations {
            let mut prior = vec![0.0; k];
            let mut xi = vec![0.0; k * k];
            let mut total = 0.0;
            let mut offset = 0;
            let posteriors = map_items(sequences, threads, |_, seq| self.posterior(seq));
            for (seq, post) in sequences.iter().zip(posteriors) {
                let post = post?;
                total += post.log_likelihood;
                for i in 0..k {
                    prior[i] += post.gamma[i];
                    for t in 0..seq.len() {
                        weights[i][offset + t] = post.gamma[t * k + i];
                    }
                }
                for (x, p) in xi.iter_mut().zip(&post.xi) {
                    *x += p;
                }
                offset += seq.len();
            }
            if let Some(&prev) = history.last() {
                if total - prev <= options.tolerance * f64::max(1.0, total.abs()) {
                    history.push(total);
                    converged = true;
                    break;
                }
            }
            history.push(total);
            iterations += 1;
            let ps: f64 = prior.iter().sum();
            for (p, q) in self.prior.iter_mut().zip(&prior) {
                *p = q / ps;
            }
            let fits = map_items(&weights, threads, |_, w| {
                (w.iter().sum::<f64>() > 1e-9)
                    .then(|| E::fit_weighted(&samples, w, dim, &options.emission_prior))
            });
            for (i, fit) in fits.into_iter().enumerate() {
                let row = &xi[i * k..(i + 1) * k];
                let s: f64 = row.iter().sum();
                if s > 0.0 {
                    for (a, x) in self.transition[i].iter_mut().zip(row) {
                        *a = x / s;
                    }
                }
                if let Some(fit) = fit {
                    self.emissions[i] = fit.map_err(|source| HsmmError::EmissionFit {
                        state: i,
                        source: Box::new(source),
                    })?;
                }
            }
        }
        let log_likelihood = match (converged, history.last()) {
            (true, Some(&l)) => l,
            _ => map_items(sequences, threads, |_, s| {
                self.posterior(s).map(|p| p.log_likelihood)
            })
            .into_iter()
            .sum::<Result<f64, _>>()?,
        };
        Ok(BaumWelchReport {
            iterations,
            log_likelihood,
            history,
            converged,
        })
    }

    /// The same model as an HSMM with geometric durations `P_i(d) =
    /// a_{i,i}^{d-1} (1 - a_{i,i})` (eq. 1) and transitions `a_{i,j} / (1 -
    /// a_{i,i})`, `j != i`. Its forward variable is the probability that a
    /// visit of state i ends at t: `alpha^HSMM_{t,i} = (1 - a_{i,i})
    /// alpha^HMM_{t,i}` (up to the truncation of the durations at `dmax`).
    ///
    /// # Errors
    /// A state with `a_{i,i} = 1` (never left) has no geometric duration.
    pub fn to_hsmm(&self) -> Result<Hsmm<E, Geometric>, HsmmError> {
        let k = self.num_states();
        let mut transition = vec![vec![0.0; k]; k];
        let mut durations = Vec::with_capacity(k);
        for (i, row) in self.transition.iter().enumerate() {
            let stay = row[i];
            durations.push(
                Geometric::new(stay)
                    .map_err(|source| HsmmError::DurationFit { state: i, source })?,
            );
            let leave: f64 = (0..k).filter(|&j| j != i).map(|j| row[j]).sum();
            for j in (0..k).filter(|&j| j != i) {
                transition[i][j] = row[j] / leave;
            }
        }
        Hsmm::new(
            self.prior.clone(),
            transition,
            self.emissions.clone(),
            durations,
        )
    }
}
