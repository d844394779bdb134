//! The handover and transport experiment (section 4.2, Fig. 5-7): the
//! forward variable computed online from the partner's hand, the next steps'
//! states predicted from it, a receding-horizon retrieval and the LQR of
//! eq. (21)-(22) every 0.04 s, the arm driven in task space at 500 Hz.

use super::{create_dir, save_model, save_table, SEED};
use crate::CliError;
use csv_table::Table;
use duration::DurationKind;
use gauss::Gaussian;
use gauss::Rng;
use hsmm::{fit, Adhsmm, FitOptions, Recording};
use model_file::ModelFile;
use nalgebra::Vector3;
use online::{OnlineController, OnlineOptions};
use robot_sim::{HandoverDemonstrator, HumanSpec, Space, Speed, Tracker, World, DEFAULT_DT};
use std::fmt::Write as _;
use std::path::Path;
use trajectory::Retriever;

/// Components K^D of the duration GMMs. The paper used 2; with twelve
/// demonstrations one Gaussian over `[u, log d]` per state (a linear
/// dependence, as in the pouring task) conditions more robustly.
const DURATION_COMPONENTS: usize = 1;
/// Control weight R = r I of the task-space LQR (m, s).
const R: f64 = 1e-3;
/// Past steps kept in the re-planning window (continuity with what was done).
const PAST: usize = 10;
/// Predicted steps in the re-planning window.
const AHEAD: usize = 50;
/// Longest reproduction (s).
const MAX_TIME: f64 = 15.0;

pub fn run(dir: &Path, report: &mut String) -> Result<(), CliError> {
    create_dir(dir)?;
    let teacher = HandoverDemonstrator::default();
    let mut rng = Rng::new(SEED + 1);
    let _ = writeln!(
        report,
        "== Handover and transport (section 4.2): input u = the partner's hand (motion capture): distance to the handover point (m) and speed (m/s)"
    );
    let mut demos = Vec::new();
    for (n, speed) in Speed::ALL.iter().flat_map(|s| [*s; 4]).enumerate() {
        let rec = teacher.record(speed, &mut rng)?;
        let table = rec.demonstration;
        save_table(dir, &format!("demo{n}.csv"), &table)?;
        let _ = writeln!(
            report,
            "demo {n:>2}: {speed:?} partner, reach {:.2} s, grasp at {:.2} s, {} steps",
            rec.reach_duration,
            rec.grasp_time,
            table.rows.len()
        );
        let table = with_hand_distance(&table, &teacher.human.handover)?;
        demos.push(Recording::from_table(&table, &["hd", "hs"])?);
    }
    let options = FitOptions::new(9, 2, teacher.record_dt)?
        .with_duration_components(DURATION_COMPONENTS)?
        .with_seed(SEED);
    let fitted = fit::<Gaussian, DurationKind>(&demos, &options)?;
    save_model(dir, "model.json", &ModelFile::from_fitted(&fitted))?;
    let _ = writeln!(report, "model: {fitted}");
    let hsmm = fitted.model.hsmm().clone();
    let retriever = Retriever::new(fitted.model.emissions(), 2, fitted.model.dt())?;

    let _ = writeln!(report, "reproductions with a new partner (task-space LQR, r = {R}, window {PAST} past + {AHEAD} predicted steps):");
    let cases = [
        ("reactive_slow", Speed::Low, None),
        ("reactive_fast", Speed::Fast, None),
        ("proactive_stop", Speed::Medium, Some(0.35)),
    ];
    for (n, (name, speed, stop)) in cases.into_iter().enumerate() {
        let spec = HumanSpec {
            stop_at: stop,
            ..teacher.human
        };
        let mut rng = Rng::new(SEED + 200 + n as u64);
        let mut world = teacher.setup(&spec, speed, &mut rng)?;
        let out = reproduce(&hsmm, &retriever, &mut world, &spec, fitted.model.dt())?;
        save_table(dir, &format!("{name}.csv"), &out.table)?;
        let _ = write!(
            report,
            "  {name:>15} ({speed:?} partner{}): ",
            stop.map_or(String::new(), |f| format!(
                ", stops at {:.0}% of the way",
                f * 100.0
            ))
        );
        match out.grasp {
            Some(t) => {
                let _ = write!(report, "object taken at {t:.2} s");
            }
            None => {
                let _ = write!(
                    report,
                    "object NOT taken (closest approach {:.3} m, the partner lets go within {:.3} m)",
                    out.closest, spec.grasp_distance
                );
            }
        }
        if let Some((t_wait, state, t_resume)) = out.proactive {
            let _ = write!(
                report,
                "; the partner stopped at {t_wait:.2} s, the robot went on (state {state}) and the partner resumed at {t_resume:.2} s"
            );
        }
        let _ = writeln!(
            report,
            "; end {:.2} s, {:.3} m from the demonstrated destination; states entered at {:?} s",
            out.end_time,
            (out.end_position - teacher.destination).norm(),
            out.entries
        );
    }
    Ok(())
}

/// The input of the duration models: the distance of the partner's hand to
/// the handover location (m) and its speed over the last 0.2 s (m/s), from
/// the motion-capture columns `h0,h1,h2`. The paper conditions on the 3-D
/// hand position; with twelve demonstrations along one reach direction that
/// regression is ill-posed (collinear inputs, slopes without bound off the
/// reach line), and the partners differ by their pace, which the speed
/// shows. Columns `hd,hs,x,y,z`.
fn with_hand_distance(table: &Table, handover: &Vector3<f64>) -> Result<Table, CliError> {
    let col = |name: &str| {
        table
            .column_index(name)
            .ok_or_else(|| CliError::input(format!("demonstration without a {name} column")))
    };
    let (h, x) = (
        [col("h0")?, col("h1")?, col("h2")?],
        [col("x")?, col("y")?, col("z")?],
    );
    let mut out = Table::with_header(["hd", "hs", "x", "y", "z"]);
    let mut seen = HandHistory::default();
    for r in &table.rows {
        let hand = Vector3::new(r[h[0]], r[h[1]], r[h[2]]);
        let speed = seen.push(hand);
        out.push(vec![
            hand_distance(&hand, handover),
            speed,
            r[x[0]],
            r[x[1]],
            r[x[2]],
        ])?;
    }
    Ok(out)
}

/// Steps over which the hand's speed is estimated (0.2 s at 0.04 s).
const SPEED_WINDOW: usize = 5;

/// The last hand positions, for the speed estimate `|h_t - h_{t-w}| / (w dt)`.
#[derive(Default)]
struct HandHistory {
    last: std::collections::VecDeque<Vector3<f64>>,
}

impl HandHistory {
    /// Adds the hand of this step; returns its speed (m/s) over the window.
    fn push(&mut self, hand: Vector3<f64>) -> f64 {
        self.last.push_back(hand);
        if self.last.len() > SPEED_WINDOW + 1 {
            self.last.pop_front();
        }
        let n = self.last.len() - 1;
        match (self.last.front(), n) {
            (Some(first), n) if n > 0 => (hand - first).norm() / (n as f64 * 0.04),
            _ => 0.0,
        }
    }
}

fn hand_distance(hand: &Vector3<f64>, handover: &Vector3<f64>) -> f64 {
    (hand - handover).norm()
}

struct Outcome {
    table: Table,
    grasp: Option<f64>,
    /// When the partner stopped, the robot's state then, when they resumed.
    proactive: Option<(f64, usize, f64)>,
    /// Closest approach of the end-effector to the partner's hand (m).
    closest: f64,
    end_time: f64,
    end_position: Vector3<f64>,
    /// Time at which each state first became the most likely (rounded).
    entries: Vec<f64>,
}

/// The online loop: at every model step the hand seen by motion capture
/// is the input of the library's [`OnlineController`] (filter, predictor
/// with the hand held, receding-horizon retrieval, LQR), whose command
/// drives the arm in task space; the run ends at the task's natural end.
fn reproduce(
    hsmm: &Adhsmm,
    retriever: &Retriever,
    world: &mut World,
    spec: &HumanSpec,
    dt: f64,
) -> Result<Outcome, CliError> {
    let k = hsmm.num_states();
    let tracker = Tracker::new(Space::Task, dt, DEFAULT_DT, *world.arm().q())?;
    let options = OnlineOptions::new(R)?.with_window(PAST, AHEAD)?;
    let mut ctrl = OnlineController::new(hsmm, retriever.clone(), options)?;
    let mut xi = [0.0; 6];
    let mut header = vec!["t".to_string(), "state".into()];
    header.extend((0..k).map(|i| format!("h{i}")));
    header.extend(
        [
            "hand_x", "hand_y", "hand_z", "x_ref", "y_ref", "z_ref", "x", "y", "z", "holding",
        ]
        .map(String::from),
    );
    let mut table = Table::with_header(header);
    let mut grasp = None;
    let mut entries = vec![f64::NAN; k];
    let (mut t_wait, mut t_resume, mut state_at_wait) = (None, None, 0);
    let mut closest = f64::INFINITY;
    let mut history = HandHistory::default();
    let steps = (MAX_TIME / dt) as usize;
    for _ in 0..steps {
        let t = world.time();
        let hand = world.hand_measured().unwrap_or(spec.start);
        let u = [hand_distance(&hand, &spec.handover), history.push(hand)];
        let (q, qd) = world.measured();
        tracker.state(world.arm().model(), q, qd, &mut xi)?;
        let step = ctrl.step(None, &u, &xi)?;
        let s = step.state;
        if entries[s].is_nan() {
            entries[s] = (t * 100.0).round() / 100.0;
        }
        let mut row = vec![t, s as f64];
        row.extend_from_slice(step.h);
        row.extend([hand.x, hand.y, hand.z]);
        row.extend_from_slice(&step.reference[..3]);
        row.extend_from_slice(&xi[..3]);
        row.push(f64::from(u8::from(world.holding_object())));
        table.push(row)?;
        tracker.advance(world, step.command)?;

        if grasp.is_none() && world.holding_object() {
            grasp = Some(world.time());
        }
        if let Some(hp) = world.human().map(|h| h.phase()) {
            use robot_sim::HandPhase;
            if hp == HandPhase::Waiting && t_wait.is_none() {
                t_wait = Some(world.time());
                state_at_wait = s;
            }
            if t_wait.is_some() && t_resume.is_none() && hp != HandPhase::Waiting {
                t_resume = Some(world.time());
            }
        }
        let gap = (hand - nalgebra::Vector3::new(xi[0], xi[1], xi[2])).norm();
        closest = closest.min(gap);
        if step.finished {
            break;
        }
    }
    let (q, qd) = world.measured();
    tracker.state(world.arm().model(), q, qd, &mut xi)?;
    Ok(Outcome {
        table,
        grasp,
        proactive: match (t_wait, t_resume) {
            (Some(a), Some(c)) => Some((a, state_at_wait, c)),
            _ => None,
        },
        closest,
        end_time: world.time(),
        end_position: Vector3::new(xi[0], xi[1], xi[2]),
        entries,
    })
}
