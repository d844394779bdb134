//! Filter steps for instruction counts (`valgrind --tool=callgrind
//! target/release/examples/filter_steps CASE N`): the models of
//! `benches/filter.rs`, 500 steps to warm up, then N steps of the case
//! (`obs`: with observation, `none`, `gmm`: durations re-conditioned on a
//! new input every step); run with N and 0 and subtract.
use hsmm::Filter;
#[path = "../benches/common/cyclic.rs"]
mod cyclic;
use cyclic::cyclic_model;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = args.get(1).map_or("obs", |s| s.as_str());
    let n: usize = args.get(2).map_or(10_000, |s| s.parse().unwrap());
    let model = cyclic_model(9, case == "gmm");
    let obs = [0.3, 0.4, -0.2, 0.0];
    let o = (case != "none").then_some(&obs[..]);
    let mut f = Filter::new(&model);
    for _ in 0..500 {
        f.step(o, &[0.0]).unwrap();
    }
    let mut u = 0.0f64;
    let mut s = 0.0;
    for _ in 0..n {
        if case == "gmm" {
            u = if u > 0.5 { 0.0 } else { u + 0.01 };
        }
        s += f.step(o, &[u]).unwrap().h[0];
    }
    println!("{s}");
}
