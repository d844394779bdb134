//! Transitions that depend on the input (`hsmm::InputTransitions`): with
//! zero weights they are the constant matrix; otherwise the forward
//! variable, the score and the decoding agree with a brute-force
//! enumeration of every segmentation, written here from the conventions
//! (the transition out of a state at step t reads the input at t).
use duration::{DurationDistribution, DurationKind, DurationModel, Lognormal};
use gauss::{Gaussian, Rng};
use hsmm::filter::{Filter, Kernel};
use hsmm::{decode, score, Adhsmm, Emission, Ending, InputTransitions, Inputs};
use proptest::prelude::*;

/// Three states: 0 then 1 or 2, both final; short lognormal durations.
fn branching(mu: [f64; 3]) -> Adhsmm {
    let d = |m: f64| DurationKind::from(Lognormal::new(m, 0.2).unwrap());
    let g = |m: f64| Gaussian::from_slices(&[m], &[0.5]).unwrap();
    Adhsmm::new(
        vec![1.0, 0.0, 0.0],
        vec![
            vec![0.0, 0.6, 0.4],
            vec![0.0, 0.0, 0.0],
            vec![0.0, 0.0, 0.0],
        ],
        vec![g(0.0), g(1.0), g(-1.0)],
        mu.map(d).to_vec(),
    )
    .unwrap()
}

/// The branch of state 0 decided by input 1 (`w_{0,1} = -w_{0,2} = w`).
fn deciding(model: &Adhsmm, w: f64, c: f64) -> Adhsmm {
    let mut weights = vec![vec![vec![0.0]; 3]; 3];
    weights[0][1] = vec![w];
    weights[0][2] = vec![-w];
    let mut bias = vec![vec![0.0; 3]; 3];
    bias[0][1] = c;
    let t = InputTransitions::new(model.transition(), vec![1], weights, bias).unwrap();
    model.clone().with_input_transitions(t).unwrap()
}

/// `ln sum` of the probability of every segmentation of steps `0..T`
/// ending in a segment of each state at `T - 1`, by enumeration: prior,
/// then per segment of `i` over `[s, e]` its weight `N^D_{e-s+1,i}` (its
/// durations conditioned on `u_e`) and emissions, and between segments
/// `a_{j,i}(u_e)` at the last step `e` of the segment left.
fn brute_force(model: &Adhsmm, obs: Option<&[Vec<f64>]>, u: &[Vec<f64>]) -> Vec<f64> {
    let k = model.num_states();
    let mut e = Enumeration {
        model,
        obs,
        u,
        a: vec![0.0; k * k],
        alpha: vec![f64::NEG_INFINITY; k],
    };
    for (i, &p) in model.prior().iter().enumerate() {
        if p > 0.0 {
            e.go(i, 0, p.ln());
        }
    }
    e.alpha
}

/// The enumeration of [`brute_force`].
struct Enumeration<'a> {
    model: &'a Adhsmm,
    obs: Option<&'a [Vec<f64>]>,
    u: &'a [Vec<f64>],
    a: Vec<f64>,
    alpha: Vec<f64>,
}

impl Enumeration<'_> {
    /// Every segmentation from a segment of `state` opening at `start`,
    /// `lp` the log-probability before it.
    fn go(&mut self, state: usize, start: usize, lp: f64) {
        let (model, u) = (self.model, self.u);
        let k = model.num_states();
        for end in start..u.len() {
            let dist = model.durations()[state].condition(&u[end]).unwrap();
            let d = end - start + 1;
            if d > dist.dmax() {
                break;
            }
            let mut p = lp + dist.log_weight(d);
            if let Some(o) = self.obs {
                p += (start..=end)
                    .map(|s| model.emissions()[state].log_likelihood(&o[s]))
                    .sum::<f64>();
            }
            if end + 1 == u.len() {
                self.alpha[state] = gauss::log_sum_exp(&[self.alpha[state], p]);
                continue;
            }
            match model.input_transitions() {
                Some(t) => t.fill(&u[end], &mut self.a),
                None => {
                    for (j, row) in model.transition().iter().enumerate() {
                        self.a[j * k..(j + 1) * k].copy_from_slice(row);
                    }
                }
            }
            let row: Vec<f64> = self.a[state * k..(state + 1) * k].to_vec();
            for (next, &x) in row.iter().enumerate() {
                if x > 0.0 {
                    self.go(next, end + 1, p + x.ln());
                }
            }
        }
    }
}

fn inputs(rng: &mut Rng, n: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|_| vec![rng.normal(), rng.uniform_in(-1.5, 1.5)])
        .collect()
}

#[test]
fn zero_weights_are_the_constant_matrix() {
    let model = branching([1.2, 1.5, 1.0]);
    let same = model
        .clone()
        .with_input_transitions(InputTransitions::constant(model.transition(), vec![1]).unwrap())
        .unwrap();
    let mut rng = Rng::new(3);
    // 12 steps: within the states' dmax (a longer run vanishes).
    let u = inputs(&mut rng, 12);
    let obs: Vec<Vec<f64>> = (0..12).map(|_| vec![rng.normal()]).collect();
    for kernel in [Kernel::Linear, Kernel::Log] {
        for o in [None, Some(&obs)] {
            let mut a = Filter::new(&model).with_kernel(kernel);
            let mut b = Filter::new(&same).with_kernel(kernel);
            for t in 0..12 {
                let x = o.map(|o| o[t].as_slice());
                let ha = a.step(x, &u[t]).unwrap().h.to_vec();
                let hb = b.step(x, &u[t]).unwrap().h.to_vec();
                for (p, q) in ha.iter().zip(&hb) {
                    assert!((p - q).abs() < 1e-12, "step {t}: {ha:?} {hb:?}");
                }
            }
            let (la, lb) = (a.log_normaliser(), b.log_normaliser());
            assert!(la.is_finite(), "{la}");
            assert!((la - lb).abs() < 1e-12 * la.abs().max(1.0), "{la} {lb}");
        }
    }
    let (sa, sb) = (
        score(&model, &obs, Inputs::Rows(&u), Ending::Complete, u64::MAX).unwrap(),
        score(&same, &obs, Inputs::Rows(&u), Ending::Complete, u64::MAX).unwrap(),
    );
    assert!((sa.log_likelihood - sb.log_likelihood).abs() < 1e-12);
    let (da, db) = (
        decode(&model, &obs, Inputs::Rows(&u), Ending::Complete, u64::MAX).unwrap(),
        decode(&same, &obs, Inputs::Rows(&u), Ending::Complete, u64::MAX).unwrap(),
    );
    assert_eq!(da.states, db.states);
    assert!((da.log_probability - db.log_probability).abs() < 1e-12);
    // The reproduction (without observations, to the natural end) too.
    for row in [[0.0, 1.0], [0.0, -1.0]] {
        let rows = vec![row.to_vec()];
        let (ra, rb) = (
            hsmm::reproduction_states(&model, Some(&rows), None).unwrap(),
            hsmm::reproduction_states(&same, Some(&rows), None).unwrap(),
        );
        assert_eq!(ra.states, rb.states);
        assert_eq!(ra.end, rb.end);
    }
}

#[test]
fn the_input_at_the_branch_point_chooses_the_branch() {
    // Without observations: u = +1 when state 0 ends sends it to state 1,
    // u = -1 to state 2 (the branches alike otherwise).
    let model = deciding(&branching([1.2, 1.5, 1.5]), 6.0, 0.0);
    for (sign, branch) in [(1.0, 1), (-1.0, 2)] {
        let mut f = Filter::new(&model);
        let mut mass = [0.0; 3];
        for _ in 0..12 {
            let h = f.step(None, &[0.0, sign]).unwrap().h;
            mass.iter_mut().zip(h).for_each(|(m, x)| *m += x);
        }
        let other = 3 - branch;
        assert!(mass[branch] > 100.0 * mass[other], "{sign}: {mass:?}");
    }
    // The constant model splits them 0.6 / 0.4 whatever the input.
    let plain = branching([1.2, 1.5, 1.5]);
    let mut f = Filter::new(&plain);
    let mut mass = [0.0; 3];
    for _ in 0..12 {
        let h = f.step(None, &[0.0, -1.0]).unwrap().h;
        mass.iter_mut().zip(h).for_each(|(m, x)| *m += x);
    }
    assert!((mass[1] / mass[2] - 1.5).abs() < 1e-9, "{mass:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// The filter's h_t and normaliser, and the score of a prefix, against
    /// the enumeration, with and without observations, both kernels.
    #[test]
    fn forward_matches_brute_force(
        seed in 0u64..1000,
        len in 2usize..9,
        w in -4.0f64..4.0,
        c in -1.0f64..1.0,
        with_obs in any::<bool>(),
    ) {
        let model = deciding(&branching([0.9, 1.1, 0.7]), w, c);
        let mut rng = Rng::new(seed);
        let u = inputs(&mut rng, len);
        let obs: Vec<Vec<f64>> = (0..len).map(|_| vec![rng.normal()]).collect();
        let o = with_obs.then_some(obs.as_slice());
        let alpha = brute_force(&model, o, &u);
        let total = gauss::log_sum_exp(&alpha);
        prop_assume!(total.is_finite());
        for kernel in [Kernel::Linear, Kernel::Log] {
            let mut f = Filter::new(&model).with_kernel(kernel);
            let mut h = vec![];
            for t in 0..len {
                h = f.step(o.map(|o| o[t].as_slice()), &u[t]).unwrap().h.to_vec();
            }
            for (i, hi) in h.iter().enumerate() {
                let want = (alpha[i] - total).exp();
                prop_assert!((hi - want).abs() < 1e-10, "{kernel:?} state {i}: {hi} vs {want}");
            }
            prop_assert!((f.log_normaliser() - total).abs() < 1e-9);
        }
        if with_obs {
            let s = score(&model, &obs, Inputs::Rows(&u), Ending::Prefix, u64::MAX).unwrap();
            prop_assert!((s.log_likelihood - total).abs() < 1e-9, "{} vs {total}", s.log_likelihood);
            // Both branches end in a final state: complete = prefix here
            // up to the segments still in state 0.
            let complete = gauss::log_sum_exp(&alpha[1..]);
            if complete.is_finite() {
                let s = score(&model, &obs, Inputs::Rows(&u), Ending::Complete, u64::MAX).unwrap();
                let d = decode(&model, &obs, Inputs::Rows(&u), Ending::Complete, u64::MAX).unwrap();
                prop_assert!((s.log_likelihood - complete).abs() < 1e-9);
                prop_assert!((d.log_likelihood - complete).abs() < 1e-9);
            }
        }
    }
}

/// Demonstrations of a task with a choice: from (0, 0) up to (1, 1) or down
/// to (1, -1), then to (2, 0); the branch taken with probability
/// `sigmoid(w u)` for the demonstration's input `u`.
fn choice_demos(rng: &mut Rng, n: usize, w: f64) -> Vec<hsmm::Recording> {
    (0..n)
        .map(|_| {
            let u = rng.uniform_in(-1.0, 1.0);
            let up = rng.uniform() < 1.0 / (1.0 + (-w * u).exp());
            let branch = if up { [1.0, 1.0] } else { [1.0, -1.0] };
            let mut x = Vec::new();
            for p in [[0.0, 0.0], branch, [2.0, 0.0]] {
                let d = 9 + (rng.uniform() * 4.0) as usize;
                for _ in 0..d {
                    x.push(vec![p[0] + 0.05 * rng.normal(), p[1] + 0.05 * rng.normal()]);
                }
            }
            let len = x.len();
            hsmm::Recording::new(x, vec![vec![u]; len]).unwrap()
        })
        .collect()
}

#[test]
fn em_recovers_the_weights_of_a_choice() {
    let w = 3.0;
    let demos = choice_demos(&mut Rng::new(21), 60, w);
    let options = hsmm::FitOptions::new(4, 1, 0.1)
        .unwrap()
        .with_topology(hsmm::Topology::Full)
        .with_transition_inputs(vec![0], 0)
        .unwrap()
        .with_seed(2);
    let fitted = hsmm::fit::<Gaussian, DurationKind>(&demos, &options).unwrap();
    let model = fitted.model.hsmm();
    let nearest = |p: [f64; 2]| {
        (0..4)
            .min_by(|&a, &b| {
                let d = |i: usize| {
                    let m = model.emissions()[i].mean();
                    (m[0] - p[0]).powi(2) + (m[1] - p[1]).powi(2)
                };
                d(a).total_cmp(&d(b))
            })
            .unwrap()
    };
    let (start, up, down) = (
        nearest([0.0, 0.0]),
        nearest([1.0, 1.0]),
        nearest([1.0, -1.0]),
    );
    let t = model.input_transitions().expect("input transitions");
    // The softmax is invariant to a common shift: the difference is learnt.
    let learnt = t.weight(start, up)[0] - t.weight(start, down)[0];
    assert!(
        (learnt - w).abs() < 0.25 * w,
        "w(up) - w(down) = {learnt}, true {w}"
    );
    // The objective never decreased.
    assert!(
        fitted
            .history
            .windows(2)
            .all(|p| p[1] >= p[0] - 1e-9 * p[0].abs()),
        "{:?}",
        fitted.history
    );
    // u = +1 then goes up, u = -1 down, without observations.
    for (u, branch, other) in [(1.0, up, down), (-1.0, down, up)] {
        let mut f = Filter::new(model);
        let mut mass = [0.0; 4];
        for _ in 0..25 {
            let h = f.step(None, &[u]).unwrap().h;
            mass.iter_mut().zip(h).for_each(|(m, x)| *m += x);
        }
        assert!(mass[branch] > 5.0 * mass[other], "u = {u}: {mass:?}");
    }
}
