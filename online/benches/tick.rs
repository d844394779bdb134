//! The online tick on the demo's handover model (K = 9, `data/handover/`):
//! filter step with a new hand position (durations re-conditioned),
//! look-ahead prediction, receding-horizon retrieval over the demo's window
//! (10 past, 50 ahead) and the gains of the current step. One iteration is
//! a whole reproduction along a demonstration's hand path (a fresh
//! controller each, built outside the timing), so that every phase of the
//! task is in the median; throughput = ticks, so `cargo xtask bench`'s
//! "per step" is one tick (group = operation, function `adhsmm`,
//! parameter = ticks). The second group is the same tick on a long-duration
//! model (LASA Sshape, K = 12), with observations.
use criterion::{
    black_box, criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion, Throughput,
};
use online::OnlineController;

#[path = "../tests/common/handover.rs"]
#[allow(dead_code)]
mod handover;
#[path = "../tests/common/lasa.rs"]
mod lasa;

fn tick(c: &mut Criterion) {
    let model = handover::model();
    let hand = handover::hand_path();
    let xi = [0.0; 6];
    let mut group = c.benchmark_group("online tick, handover model K=9, new hand position");
    group.throughput(Throughput::Elements(hand.len() as u64));
    group.bench_function(BenchmarkId::new("adhsmm", hand.len()), |b| {
        b.iter_batched_ref(
            || OnlineController::from_model(&model, handover::options()).expect("controller"),
            |ctrl| {
                let mut sum = 0.0;
                for u in &hand {
                    sum += ctrl.step(None, u, &xi).expect("step").command[0];
                }
                black_box(sum)
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

/// The tick on a long-duration model: LASA Sshape at K = 12 (dmax 69-124,
/// `data/lasa/Sshape/model_k12.json`), stepped with the observations of a
/// demonstration (positions and their differences), the plant on it.
fn lasa_tick(c: &mut Criterion) {
    let (model, obs) = lasa::model_and_observations();
    let options = online::OnlineOptions::new(lasa::R).expect("options");
    let mut group = c.benchmark_group("online tick, LASA Sshape model K=12, with observations");
    group.throughput(Throughput::Elements(obs.len() as u64));
    group.bench_function(BenchmarkId::new("adhsmm", obs.len()), |b| {
        b.iter_batched_ref(
            || OnlineController::from_model(&model, options).expect("controller"),
            |ctrl| {
                let mut sum = 0.0;
                for z in &obs {
                    sum += ctrl.step(Some(z), &[], z).expect("step").command[0];
                }
                black_box(sum)
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, tick, lasa_tick);
criterion_main!(benches);
