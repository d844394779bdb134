//! The initial segmentations of the EM's starts: K equal segments, the
//! top-down binary segmentation of each recording or of the recordings'
//! mean, seeded random splits (left-right), k-means labels (full).
use super::{FitOptions, Topology};
use crate::HsmmError;
use gauss::kmeans;

/// The initial segmentation of start `r` (left-right: start 0 K equal
/// segments per recording, start 1 each recording's [`binary_segmentation`],
/// start 2 the [`mean_binary_segmentation`], the others seeded random
/// splits; full: k-means labels, seeded by `seed + r`).
pub(super) fn initial_labels(
    obs: &[Vec<Vec<f64>>],
    all: &[&[f64]],
    options: &FitOptions,
    r: usize,
) -> Result<Vec<Vec<usize>>, HsmmError> {
    let k = options.states;
    Ok(match options.topology {
        Topology::LeftRight if r == 0 => obs.iter().map(|o| even_labels(o.len(), k)).collect(),
        Topology::LeftRight if r == 1 => {
            let scale = inverse_sds(all);
            obs.iter()
                .map(|o| binary_segmentation(o, k, &scale))
                .collect()
        }
        Topology::LeftRight if r == 2 => mean_binary_segmentation(obs, k, &inverse_sds(all)),
        Topology::LeftRight => {
            let lens: Vec<usize> = obs.iter().map(Vec::len).collect();
            random_splits(&lens, k, options.seed, r)
        }
        Topology::Full => {
            let flat = kmeans(all, k, options.seed.wrapping_add(r as u64))?;
            let mut it = flat.into_iter();
            obs.iter()
                .map(|o| it.by_ref().take(o.len()).collect())
                .collect()
        }
    })
}

/// `len` steps split evenly over `k` states in order: step `t` in state
/// `t k / len`.
fn even_labels(len: usize, k: usize) -> Vec<usize> {
    (0..len).map(|t| t * k / len).collect()
}

/// `1 / sd` of each coordinate over all observations (the data's variance
/// of [`gauss::gmm::variance_scale`], with its fallback for constant
/// coordinates), so that [`binary_segmentation`] weighs positions and
/// velocities alike whatever their units.
fn inverse_sds(all: &[&[f64]]) -> Vec<f64> {
    let dim = all.first().map_or(0, |x| x.len());
    gauss::gmm::variance_scale(all, dim)
        .into_iter()
        .map(|v| 1.0 / v.sqrt())
        .collect()
}

/// A left-right segmentation of one recording into `k` segments by
/// top-down binary segmentation: starting from the whole recording, `k - 1`
/// times the segment and split point that most reduce the sum of squared
/// deviations from the segments' means (coordinates times `scale`)
/// are split. Each split is found by one scan with prefix sums, so the
/// whole costs O(k T D). A start that follows the recording's changes
/// rather than the clock; K equal segments where the recording has fewer
/// than `k` steps.
fn binary_segmentation(o: &[Vec<f64>], k: usize, scale: &[f64]) -> Vec<usize> {
    let len = o.len();
    if len < k || k < 2 {
        return even_labels(len, k);
    }
    let dim = scale.len();
    // Prefix sums of the weighted coordinates and of their squares.
    let mut s1 = vec![0.0; (len + 1) * dim];
    let mut s2 = vec![0.0; len + 1];
    for (t, x) in o.iter().enumerate() {
        let mut sq = 0.0;
        for j in 0..dim {
            let v = x[j] * scale[j];
            s1[(t + 1) * dim + j] = s1[t * dim + j] + v;
            sq += v * v;
        }
        s2[t + 1] = s2[t] + sq;
    }
    // Sum of squared deviations of the steps a..b.
    let cost = |a: usize, b: usize| {
        let n = (b - a) as f64;
        let m: f64 = (0..dim)
            .map(|j| (s1[b * dim + j] - s1[a * dim + j]).powi(2))
            .sum();
        (s2[b] - s2[a]) - m / n
    };
    // The best split of a..b (at least 2 steps): (gain, split point).
    let best_split = |a: usize, b: usize| {
        let whole = cost(a, b);
        (a + 1..b)
            .map(|c| (whole - cost(a, c) - cost(c, b), c))
            .fold((f64::NEG_INFINITY, a + 1), |best, x| {
                if x.0 > best.0 {
                    x
                } else {
                    best
                }
            })
    };
    // Segments as (start, end, best gain, its split), in time order.
    let mut segments = vec![(0, len, best_split(0, len))];
    while segments.len() < k {
        // The splittable segment of largest gain, the longer one on a tie.
        let Some(i) = (0..segments.len())
            .filter(|&i| segments[i].1 - segments[i].0 >= 2)
            .max_by(|&i, &j| {
                let (a, b) = (&segments[i], &segments[j]);
                (a.2 .0)
                    .total_cmp(&b.2 .0)
                    .then((a.1 - a.0).cmp(&(b.1 - b.0)))
                    .then(j.cmp(&i))
            })
        else {
            break;
        };
        let (a, b, (_, c)) = segments[i];
        segments[i] = (a, c, best_split(a, c));
        segments.insert(i + 1, (c, b, best_split(c, b)));
    }
    let mut path = Vec::with_capacity(len);
    for (i, &(a, b, _)) in segments.iter().enumerate() {
        path.extend(std::iter::repeat_n(i, b - a));
    }
    path
}

/// Every recording segmented where the recordings' mean changes: each
/// recording stretched to their median length (step `s` of the mean
/// averages step `s n / L` of a recording of `n` steps), the mean's
/// [`binary_segmentation`], and its boundaries at the same fractions of
/// each recording (every segment at least one step; the equal split of a
/// recording of fewer than `k` steps). The mean averages the recordings' noise away, so a short
/// segment that one noisy recording hides still shows in it.
fn mean_binary_segmentation(obs: &[Vec<Vec<f64>>], k: usize, scale: &[f64]) -> Vec<Vec<usize>> {
    let mut lens: Vec<usize> = obs.iter().map(Vec::len).filter(|&n| n > 0).collect();
    lens.sort_unstable();
    let Some(&len) = lens.get(lens.len() / 2) else {
        return obs.iter().map(|_| Vec::new()).collect();
    };
    let live: Vec<&Vec<Vec<f64>>> = obs.iter().filter(|o| !o.is_empty()).collect();
    let share = 1.0 / live.len() as f64;
    let mean: Vec<Vec<f64>> = (0..len)
        .map(|s| {
            let mut m = vec![0.0; scale.len()];
            for o in &live {
                for (mj, x) in m.iter_mut().zip(&o[s * o.len() / len]) {
                    *mj += share * x;
                }
            }
            m
        })
        .collect();
    let path = binary_segmentation(&mean, k, scale);
    // Where each state begins in the mean, as a fraction of it.
    let begins: Vec<f64> = (0..k)
        .map(|i| path.iter().position(|&p| p == i).unwrap_or(len) as f64 / len as f64)
        .collect();
    obs.iter()
        .map(|o| {
            let n = o.len();
            if n < k {
                // As binary_segmentation: the equal split.
                return even_labels(n, k);
            }
            let mut labels = Vec::with_capacity(n);
            for i in 0..k {
                let end = match begins.get(i + 1) {
                    Some(&b) => (b * n as f64).round() as usize,
                    None => n,
                };
                let room = n.saturating_sub(k - 1 - i);
                labels.resize(end.clamp((labels.len() + 1).min(room), room), i);
            }
            labels.resize(n, k - 1);
            labels
        })
        .collect()
}

/// Left-right segmentations of sequences of `lens` steps into `k` segments
/// of random lengths (log-normally spread about the equal split, sd 1 in
/// `ln`, each at least one step where the sequence allows), seeded by
/// `(seed, r)`.
fn random_splits(lens: &[usize], k: usize, seed: u64, r: usize) -> Vec<Vec<usize>> {
    let mut rng = gauss::Rng::new(seed ^ (r as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    lens.iter()
        .map(|&len| {
            let w: Vec<f64> = (0..k).map(|_| rng.normal().exp()).collect();
            let total: f64 = w.iter().sum();
            let mut path = Vec::with_capacity(len);
            let mut acc = 0.0;
            for (i, wi) in w.iter().enumerate() {
                acc += wi;
                // Segment i ends at round(len * acc / total), leaving a step
                // for each later state and taking one itself.
                let room = len.saturating_sub(k - 1 - i);
                let end = ((len as f64 * acc / total).round() as usize)
                    .clamp((path.len() + 1).min(room), room);
                path.resize(end, i);
            }
            path.resize(len, k - 1);
            path
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// A piecewise-constant recording (adjacent levels distinct, two
        /// coordinates of very different units): the binary segmentation
        /// finds its change points exactly; every path is left-right,
        /// visits each state once and covers the recording.
        #[test]
        fn binary_segmentation_finds_the_change_points(
            segments in proptest::collection::vec((2usize..20, -5i32..5), 1..8),
        ) {
            let mut levels: Vec<i32> = segments.iter().map(|s| s.1).collect();
            for i in 1..levels.len() {
                if levels[i] == levels[i - 1] {
                    levels[i] += 11;
                }
            }
            let mut o = Vec::new();
            let mut want = Vec::new();
            for (i, (&(len, _), &level)) in segments.iter().zip(&levels).enumerate() {
                for _ in 0..len {
                    o.push(vec![f64::from(level), 1e3 * f64::from(level)]);
                    want.push(i);
                }
            }
            let all: Vec<&[f64]> = o.iter().map(Vec::as_slice).collect();
            let k = segments.len();
            prop_assert_eq!(binary_segmentation(&o, k, &inverse_sds(&all)), want);
        }

        /// Recordings of one piecewise-constant signal at different paces
        /// (every segment stretched by the recording's factor): the
        /// mean's segmentation finds every recording's change points.
        #[test]
        fn mean_binary_segmentation_finds_the_change_points_at_every_pace(
            segments in proptest::collection::vec((2usize..12, -5i32..5), 1..6),
            paces in proptest::collection::vec(1usize..4, 1..4),
        ) {
            let mut levels: Vec<i32> = segments.iter().map(|s| s.1).collect();
            for i in 1..levels.len() {
                if levels[i] == levels[i - 1] {
                    levels[i] += 11;
                }
            }
            let (mut obs, mut want) = (Vec::new(), Vec::new());
            for &pace in &paces {
                let (mut o, mut w) = (Vec::new(), Vec::new());
                for (i, (&(len, _), &level)) in segments.iter().zip(&levels).enumerate() {
                    for _ in 0..len * pace {
                        o.push(vec![f64::from(level)]);
                        w.push(i);
                    }
                }
                obs.push(o);
                want.push(w);
            }
            let all: Vec<&[f64]> = obs.iter().flatten().map(Vec::as_slice).collect();
            let k = segments.len();
            prop_assert_eq!(mean_binary_segmentation(&obs, k, &inverse_sds(&all)), want);
        }

        /// The mean's segmentation gives every recording a left-right
        /// labelling of its own length that visits every state (one step
        /// each at least where it has K steps).
        #[test]
        fn mean_binary_segmentation_is_left_right(
            demos in proptest::collection::vec(proptest::collection::vec(-1e3f64..1e3, 1..50), 1..5),
            k in 1usize..8,
        ) {
            let obs: Vec<Vec<Vec<f64>>> =
                demos.iter().map(|d| d.iter().map(|&x| vec![x]).collect()).collect();
            let all: Vec<&[f64]> = obs.iter().flatten().map(Vec::as_slice).collect();
            let paths = mean_binary_segmentation(&obs, k, &inverse_sds(&all));
            prop_assert_eq!(paths.len(), obs.len());
            for (path, o) in paths.iter().zip(&obs) {
                prop_assert_eq!(path.len(), o.len());
                prop_assert_eq!(path[0], 0);
                prop_assert!(path.windows(2).all(|w| w[1] >= w[0]));
                prop_assert!(*path.last().unwrap() < k);
                if o.len() >= k {
                    prop_assert!(path.windows(2).all(|w| w[1] <= w[0] + 1));
                    prop_assert_eq!(*path.last().unwrap(), k - 1);
                }
            }
        }

        #[test]
        fn binary_segmentation_is_left_right(
            xs in proptest::collection::vec(-1e3f64..1e3, 1..60),
            k in 1usize..10,
        ) {
            let o: Vec<Vec<f64>> = xs.iter().map(|&x| vec![x]).collect();
            let all: Vec<&[f64]> = o.iter().map(Vec::as_slice).collect();
            let path = binary_segmentation(&o, k, &inverse_sds(&all));
            prop_assert_eq!(path.len(), o.len());
            prop_assert_eq!(path[0], 0);
            if o.len() >= k {
                prop_assert!(path.windows(2).all(|w| w[1] == w[0] || w[1] == w[0] + 1));
                prop_assert_eq!(*path.last().unwrap(), k - 1);
            } else {
                // Fewer steps than states: the equal split, one step each.
                prop_assert!(path.windows(2).all(|w| w[1] > w[0]));
            }
        }
    }
}
