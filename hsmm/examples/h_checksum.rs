//! A checksum of the bits of every `h_t` (`target/release/examples/h_checksum
//! [T]`), to show that a change to the recursion keeps them: the filter
//! benchmarks' cyclic models (K = 9, dmax = 100) run T steps without
//! observations, with a constant one, with observations that walk through
//! the states (entered states fall back to log-space sums), and with GMM
//! durations re-conditioned on a new input every step; plus a left-right
//! predictor copied from a running filter and run ahead, as the online
//! controller does. Prints one FNV-1a hash per case.
use hsmm::Filter;
#[path = "../benches/common/cyclic.rs"]
mod cyclic;
use cyclic::cyclic_model;

/// FNV-1a over the bits of the values.
fn fold(hash: &mut u64, values: &[f64]) {
    for v in values {
        for b in v.to_bits().to_le_bytes() {
            *hash = (*hash ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
        }
    }
}

/// The observation of step `t` of the walk: near the mean of state
/// `(t / 37) % 9`, with a wobble.
fn walk(t: usize) -> [f64; 4] {
    let s = ((t / 37) % 9) as f64;
    let w = (t as f64 * 0.7).sin() * 0.4;
    [s + w, 0.5 - w, -s, 0.1 + 0.5 * w]
}

fn main() {
    let steps: usize = std::env::args()
        .nth(1)
        .map_or(20_000, |s| s.parse().unwrap());
    for case in ["none", "obs", "walk", "gmm", "ahead"] {
        let model = cyclic_model(9, case == "gmm");
        let mut f = Filter::new(&model);
        let mut hash = 0xcbf2_9ce4_8422_2325u64;
        let mut u = 0.0f64;
        let mut ahead = f.clone();
        for t in 0..steps {
            if case == "gmm" {
                u = if u > 0.5 { 0.0 } else { u + 0.01 };
            }
            let x = match case {
                "none" => None,
                "obs" => Some([0.3, 0.4, -0.2, 0.0]),
                _ => Some(walk(t)),
            };
            fold(
                &mut hash,
                f.step(x.as_ref().map(|x| &x[..]), &[u]).unwrap().h,
            );
            if case == "ahead" && t % 7 == 0 {
                ahead.clone_from(&f);
                for _ in 0..49 {
                    fold(&mut hash, ahead.step(None, &[u]).unwrap().h);
                }
            }
        }
        println!("{case}: {hash:016x}");
    }
    let model = cyclic_model(9, false);
    let obs: Vec<Vec<f64>> = (0..steps).map(|t| walk(t).to_vec()).collect();
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for o in [None, Some(&obs[..])] {
        let h = hsmm::forward(&model, o, hsmm::Inputs::None, steps).unwrap();
        for row in h.rows() {
            fold(&mut hash, row);
        }
    }
    println!("forward: {hash:016x}");
}
