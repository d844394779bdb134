//! The DARE of conventions section 5 at state size 6 (D = 3 double integrator,
//! `Q` from a position covariance, `R = r I`), as `cargo xtask bench`
//! reads it: group = operation, function `adhsmm`, parameter = state size.
use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use lqr::{solve_dare, DoubleIntegrator};
use nalgebra::DMatrix;

fn dare(c: &mut Criterion) {
    let sys = DoubleIntegrator::new(3, 0.01).expect("system");
    let (a, b) = (sys.a(), sys.b());
    let mut q = DMatrix::zeros(6, 6);
    let cov = DMatrix::from_row_slice(3, 3, &[2e-4, 5e-5, 0.0, 5e-5, 3e-4, 2e-5, 0.0, 2e-5, 1e-4]);
    q.view_mut((0, 0), (3, 3))
        .copy_from(&cov.try_inverse().expect("SPD"));
    let r = DMatrix::identity(3, 3) * 0.01;
    let mut group = c.benchmark_group("DARE, double integrator");
    group.throughput(Throughput::Elements(1));
    group.bench_function(BenchmarkId::new("adhsmm", 6), |bench| {
        bench.iter(|| black_box(solve_dare(&a, &b, &q, &r).expect("dare").residual))
    });
    group.finish();
}

criterion_group!(benches, dare);
criterion_main!(benches);
