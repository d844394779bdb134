//! 10 s of simulated time at 500 Hz (5000 RK4 steps, 20000 forward
//! dynamics) for the 7-DOF arm under gravity compensation plus a joint PD,
//! and the same through the task-space tracker.

use criterion::{criterion_group, criterion_main, Criterion};
use robot_sim::control::computed_torque;
use robot_sim::world::barrett_hand;
use robot_sim::{Arm, ArmModel, Space, Tracker, Vector7, World, DEFAULT_DT};

fn q0() -> Vector7 {
    Vector7::from([0.1, 0.6, -0.2, 1.7, 0.3, -0.7, 0.2])
}

fn bench(c: &mut Criterion) {
    c.bench_function("arm 10 s at 500 Hz (joint PD)", |b| {
        b.iter(|| {
            let mut arm = Arm::new(ArmModel::wam7(), q0(), DEFAULT_DT).unwrap();
            let target = q0() + Vector7::repeat(0.3);
            for _ in 0..5000 {
                let qdd = (target - arm.q()) * 100.0 - arm.qd() * 20.0;
                let tau = computed_torque(arm.model(), arm.q(), arm.qd(), &qdd).unwrap();
                arm.step(&tau).unwrap();
            }
            *arm.q()
        })
    });
    c.bench_function("world 10 s at 500 Hz (task-space tracker, sensors)", |b| {
        b.iter(|| {
            let mut model = ArmModel::wam7();
            model.tool = nalgebra::Vector3::new(0.0, 0.0, 0.12);
            let arm = Arm::new(model, q0(), DEFAULT_DT).unwrap();
            let mut world = World::new(arm, barrett_hand(), 3).unwrap();
            let tracker = Tracker::new(Space::Task, 0.04, DEFAULT_DT, q0()).unwrap();
            for k in 0..250 {
                let a = if k < 125 { 0.2 } else { -0.2 };
                tracker.advance(&mut world, &[a, 0.0, 0.0]).unwrap();
            }
            *world.arm().q()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
