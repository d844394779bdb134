//! The Viterbi segmentations of the recordings: visits, and the HSMM's
//! prior, transitions and per-state duration samples counted from them.
use super::Recording;
use crate::HsmmError;

/// A visit: state, first observation index, length in steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Visit {
    /// The state.
    pub state: usize,
    /// First step of the visit.
    pub start: usize,
    /// Number of steps.
    pub len: usize,
}

/// The visits of a state path, in order.
pub fn visits(path: &[usize]) -> Vec<Visit> {
    let mut out: Vec<Visit> = Vec::new();
    for (t, &s) in path.iter().enumerate() {
        match out.last_mut() {
            Some(v) if v.state == s => v.len += 1,
            _ => out.push(Visit {
                state: s,
                start: t,
                len: 1,
            }),
        }
    }
    out
}

/// `(prior, transition, duration samples per state)`.
pub(crate) type SegmentStatistics = (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<Vec<f64>>>);

/// Prior, transition matrix (self-transitions 0; rows of states never left
/// all 0) and per-state duration samples `[u at the visit's last step,
/// log(visit length)]` (the first `m` input values) of the segmentations
/// `paths[n]` of `recordings[n]`.
pub(crate) fn segment_statistics(
    k: usize,
    m: usize,
    paths: &[Vec<usize>],
    recordings: &[Recording],
) -> Result<SegmentStatistics, HsmmError> {
    let mut samples: Vec<Vec<Vec<f64>>> = vec![Vec::new(); k];
    let mut prior = vec![0.0; k];
    let mut counts = vec![vec![0.0; k]; k];
    for (path, recording) in paths.iter().zip(recordings) {
        let vs = visits(path);
        let Some(first) = vs.first() else { continue };
        prior[first.state] += 1.0;
        for pair in vs.windows(2) {
            counts[pair[0].state][pair[1].state] += 1.0;
        }
        for v in &vs {
            // The input at the visit's last step (conventions section 8).
            let mut sample = recording.inputs[v.start + v.len - 1][..m].to_vec();
            sample.push((v.len as f64).ln());
            samples[v.state].push(sample);
        }
    }
    if let Some(i) = samples.iter().position(|s| s.is_empty()) {
        return Err(HsmmError::Data(format!(
            "state {i} is never visited by the Viterbi segmentation of any demonstration \
             (too little data for K = {k} states, or demonstrations with fewer than {k} \
             distinct phases)"
        )));
    }
    let visited: f64 = prior.iter().sum();
    prior.iter_mut().for_each(|p| *p /= visited);
    for row in &mut counts {
        let s: f64 = row.iter().sum();
        if s > 0.0 {
            for a in row.iter_mut() {
                *a /= s;
            }
        }
    }
    Ok((prior, counts, samples))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_statistics_count_visits_and_refuse_unvisited_states() {
        let demo = |u: f64, n: usize| Recording::new(vec![vec![0.0]; n], vec![vec![u]; n]).unwrap();
        let demos = [demo(1.0, 5), demo(3.0, 4)];
        let paths = [vec![0, 0, 1, 1, 1], vec![0, 2, 2, 1]];
        let (prior, a, samples) = segment_statistics(3, 1, &paths, &demos).unwrap();
        assert_eq!(prior, vec![1.0, 0.0, 0.0]);
        assert_eq!(
            a,
            vec![vec![0.0, 0.5, 0.5], vec![0.0; 3], vec![0.0, 1.0, 0.0]]
        );
        assert_eq!(samples[1], vec![vec![1.0, 3f64.ln()], vec![3.0, 0.0]]);
        let e = segment_statistics(3, 1, &paths[..1], &demos[..1]).unwrap_err();
        assert!(e.to_string().starts_with("state 2 is never visited"), "{e}");
        assert_eq!(
            visits(&[4, 4, 1]),
            vec![
                Visit {
                    state: 4,
                    start: 0,
                    len: 2
                },
                Visit {
                    state: 1,
                    start: 2,
                    len: 1
                }
            ]
        );
    }
}
