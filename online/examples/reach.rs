//! The online controller driving the simulated WAM: a three-state
//! left-right ADHSMM over the tool point's `[x, dx]` (a reach 20 cm forward
//! through a via point 10 cm up), reproduced online at 0.04 s per step in
//! task space, ending at the task's natural end.
//!
//! Run with `cargo run -p adhsmm-online --example reach`.

use duration::{DurationKind, Lognormal};
use gauss::Gaussian;
use hsmm::Adhsmm;
use nalgebra::Vector3;
use online::{OnlineController, OnlineOptions};
use robot_sim::{world::barrett_hand, Arm, ArmModel, Space, Tracker, World, DEFAULT_DT};
use trajectory::Retriever;

const DT: f64 = 0.04;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let q0 = robot_sim::HandoverDemonstrator::default().start;
    let mut world = World::new(
        Arm::new(ArmModel::wam7(), q0, DEFAULT_DT)?,
        barrett_hand(),
        1,
    )?;
    let tracker = Tracker::new(Space::Task, DT, DEFAULT_DT, q0)?;
    let (q, qd) = world.measured();
    let mut xi = [0.0; 6];
    tracker.state(world.arm().model(), q, qd, &mut xi)?;
    let start = Vector3::new(xi[0], xi[1], xi[2]);

    // States at the start, the via point and the goal: tight positions,
    // loose velocities; each held about 25 steps (1 s).
    let at = |p: Vector3<f64>| {
        let mut cov = [0.0; 36];
        for i in 0..6 {
            cov[i * 7] = if i < 3 { 1e-4 } else { 1e-1 };
        }
        Gaussian::from_slices(&[p.x, p.y, p.z, 0.0, 0.0, 0.0], &cov)
    };
    let goal = start + Vector3::new(0.2, 0.0, 0.0);
    let via = start + Vector3::new(0.1, 0.0, 0.1);
    let hold = || DurationKind::from(Lognormal::new(25f64.ln(), 0.01).unwrap());
    let model = Adhsmm::new(
        vec![1.0, 0.0, 0.0],
        vec![vec![0.0, 1.0, 0.0], vec![0.0, 0.0, 1.0], vec![0.0; 3]],
        vec![at(start)?, at(via)?, at(goal)?],
        vec![hold(), hold(), hold()],
    )?;
    let retriever = Retriever::new(model.emissions(), 2, DT)?;
    let options = OnlineOptions::new(1e-3)?.with_window(10, 50)?;
    let mut ctrl = OnlineController::new(&model, retriever, options)?;

    loop {
        let (q, qd) = world.measured();
        tracker.state(world.arm().model(), q, qd, &mut xi)?;
        // No observation and no input: priors, transitions and durations drive h.
        let step = ctrl.step(None, &[], &xi)?;
        if step.step % 10 == 0 || step.finished {
            let r = step.reference;
            println!(
                "t {:.2} s  state {}  reference [{:.3}, {:.3}, {:.3}]  tool [{:.3}, {:.3}, {:.3}]",
                world.time(),
                step.state,
                r[0],
                r[1],
                r[2],
                xi[0],
                xi[1],
                xi[2]
            );
        }
        tracker.advance(&mut world, step.command)?;
        if step.finished {
            break;
        }
    }
    let (q, qd) = world.measured();
    tracker.state(world.arm().model(), q, qd, &mut xi)?;
    let miss = (Vector3::new(xi[0], xi[1], xi[2]) - goal).norm();
    println!(
        "natural end after {} steps, {miss:.4} m from the goal",
        ctrl.steps()
    );
    Ok(())
}
