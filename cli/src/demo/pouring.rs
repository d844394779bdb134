//! The pouring experiment (section 4.1, Fig. 2-3).

use super::{create_dir, most_likely_state, save_model, save_table, within_95, SEED};
use crate::CliError;
use adhsmm::gains;
use csv_table::Table;
use duration::DurationKind;
use gauss::Gaussian;
use gauss::Rng;
use hsmm::{forward, reproduction_states, Adhsmm, FitOptions, Fitted, Inputs, Recording};
use model_file::ModelFile;
use robot_sim::{run_closed_loop, PouringDemonstrator, Space, Tracker, DEFAULT_DT};
use std::path::Path;
use trajectory::Retriever;

/// Fill level of the almost empty and of the full bottles demonstrated.
pub const EMPTY: f64 = 0.15;
/// Fill level of a full bottle.
pub const FULL: f64 = 1.0;
/// Fill levels reproduced: the two demonstrated and a half-full bottle.
pub const REPRODUCED: [(&str, f64); 3] =
    [("almost_empty", EMPTY), ("half_full", 0.55), ("full", FULL)];
/// Control weight R = r I of the joint-space LQR (rad, s).
const R: f64 = 1e-3;

/// A demonstration: fill level, input (N), the table `u0,q6,q7`.
pub struct PourDemo {
    /// Its file name, `empty_1` ... `full_3`.
    pub name: String,
    /// Fill level in [0, 1].
    pub fill: f64,
    /// The vertical wrist force at the start (N).
    pub u0: f64,
    /// Columns `u0,q6,q7`.
    pub table: Table,
}

/// The learned pouring skill.
pub struct Pouring {
    /// The teacher (start posture, bottle).
    pub teacher: PouringDemonstrator,
    /// The six demonstrations.
    pub demos: Vec<PourDemo>,
    /// The fit.
    pub fitted: Fitted<Gaussian, DurationKind>,
    hsmm: Adhsmm,
    retriever: Retriever,
    /// Share of the demonstrations' `(q7, dq7)` inside the 95 % region of
    /// their Viterbi state (Fig. 2A).
    pub within_95: f64,
}

/// One reproduction on the arm.
#[derive(Debug, Clone)]
pub struct PourRep {
    /// Fill level.
    pub fill: f64,
    /// The input sensed (N).
    pub u0: f64,
    /// States without observations (conventions section 3).
    pub states: Vec<usize>,
    /// `h_t` without observations.
    pub h: Vec<Vec<f64>>,
    /// Joint-7 reference and measured angle (rad).
    pub q7_ref: Vec<f64>,
    /// Measured joint-7 angle (rad).
    pub q7: Vec<f64>,
    /// Joint-6 reference and measured (rad).
    pub q6_ref: Vec<f64>,
    /// Measured joint-6 angle (rad).
    pub q6: Vec<f64>,
    /// Liquid poured (kg) and left (kg).
    pub poured: f64,
    /// Liquid left in the bottle (kg).
    pub remaining: f64,
    /// RMS of q7 - q7_ref (rad).
    pub rms: f64,
    /// Model steps with a saturated torque.
    pub saturated: usize,
}

impl PourRep {
    /// Share of the liquid poured.
    pub fn poured_fraction(&self) -> f64 {
        let total = self.poured + self.remaining;
        if total > 0.0 {
            self.poured / total
        } else {
            0.0
        }
    }
}

/// Records six demonstrations (`empty_1..3`, `full_1..3`) drawn from
/// `seed` and fits the ADHSMM (K = 6, `K^D = 1`).
pub fn learn(seed: u64) -> Result<Pouring, CliError> {
    let teacher = PouringDemonstrator::default();
    let mut rng = Rng::new(seed);
    let mut demos = Vec::new();
    for (kind, fill) in [("empty", EMPTY), ("full", FULL)] {
        for n in 1..=3 {
            let rec = teacher.record(fill, &mut rng)?;
            demos.push(PourDemo {
                name: format!("{kind}_{n}"),
                fill,
                u0: rec.u0,
                table: rec.demonstration,
            });
        }
    }
    let data = demos
        .iter()
        .map(|d| Recording::from_table(&d.table, &["u0"]))
        .collect::<Result<Vec<_>, _>>()?;
    let options = FitOptions::new(6, 2, teacher.record_dt)?
        .with_duration_components(1)?
        .with_seed(SEED);
    let fitted = adhsmm::fit::fit_recordings(&data, &options)?;
    let model = &fitted.model;
    let hsmm = model.hsmm().clone();
    let retriever = Retriever::new(model.emissions(), model.nb_deriv().get(), model.dt())?;
    let within = within_95(&fitted, &data, &[1, 3])?;
    Ok(Pouring {
        teacher,
        demos,
        fitted,
        hsmm,
        retriever,
        within_95: within,
    })
}

impl Pouring {
    /// Senses a bottle filled to `fill` as the teacher did, plans the state
    /// sequence without observations for that input, retrieves the
    /// reference and tracks it on the arm.
    pub fn reproduce(&self, fill: f64, seed: u64) -> Result<PourRep, CliError> {
        let model = &self.fitted.model;
        let (mut world, u0) = self.teacher.setup(fill, seed)?;
        let rep = reproduction_states(&self.hsmm, Some(&[vec![u0]]), None)?;
        let states = rep.states;
        let hm = forward(&self.hsmm, None, Inputs::Constant(&[u0]), states.len())?;
        let traj = self.retriever.retrieve(&states, 1.0)?;
        let mut ctrl = gains::tracker(&traj, model.dt(), R, true)?;
        let tracker = Tracker::new(
            Space::Joint(vec![5, 6]),
            model.dt(),
            DEFAULT_DT,
            self.teacher.start,
        )?;
        let trace = run_closed_loop(&mut world, &tracker, &mut ctrl, states.len())?;
        let zeta = traj.zeta_hat();
        let e = traj.emission_dim();
        let n = states.len();
        let h: Vec<Vec<f64>> = (0..n).map(|t| hm.row(t).to_vec()).collect();
        debug_assert!((0..n).all(|t| most_likely_state(&h[t]) == states[t]));
        let q6_ref = (0..n).map(|t| zeta[t * e]).collect::<Vec<_>>();
        let q7_ref = (0..n).map(|t| zeta[t * e + 1]).collect::<Vec<_>>();
        let q6 = trace.state.iter().take(n).map(|s| s[0]).collect::<Vec<_>>();
        let q7 = trace.state.iter().take(n).map(|s| s[1]).collect::<Vec<_>>();
        let err2: f64 = q7.iter().zip(&q7_ref).map(|(a, b)| (a - b).powi(2)).sum();
        Ok(PourRep {
            fill,
            u0,
            states,
            h,
            q7_ref,
            q7,
            q6_ref,
            q6,
            poured: world.bottle().map_or(0.0, |b| b.poured()),
            remaining: world.bottle().map_or(0.0, |b| b.remaining()),
            rms: (err2 / n.max(1) as f64).sqrt(),
            saturated: trace.saturated_steps,
        })
    }

    /// The durations of every state conditioned on `u0` (mean and variance
    /// of `log d`, eq. 5-9).
    pub fn durations_at(&self, u0: f64) -> Result<Vec<(f64, f64)>, CliError> {
        use duration::DurationModel as _;
        self.fitted
            .model
            .durations()
            .iter()
            .map(|d| {
                let c = d.condition(&[u0])?;
                Ok((c.mu(), c.var()))
            })
            .collect()
    }
}

/// The reproduction as a table `t,state,h0..h5,q6_ref,q7_ref,q6,q7`.
pub fn rep_table(r: &PourRep, dt: f64) -> Result<Table, CliError> {
    let k = r.h.first().map_or(0, Vec::len);
    let mut header = vec!["t".to_string(), "state".into()];
    header.extend((0..k).map(|i| format!("h{i}")));
    header.extend(["q6_ref", "q7_ref", "q6", "q7"].map(String::from));
    let mut table = Table::with_header(header);
    for t in 0..r.states.len() {
        let mut row = vec![t as f64 * dt, r.states[t] as f64];
        row.extend_from_slice(&r.h[t]);
        row.extend([r.q6_ref[t], r.q7_ref[t], r.q6[t], r.q7[t]]);
        table.push(row)?;
    }
    Ok(table)
}

/// Learns from the demonstrations of `seed`, then reproduces the almost
/// empty, half-full and full bottles ([`REPRODUCED`], in that order).
pub fn run(seed: u64) -> Result<(Pouring, Vec<PourRep>), CliError> {
    let p = learn(seed)?;
    let mut reps = Vec::new();
    for (n, &(_, fill)) in REPRODUCED.iter().enumerate() {
        reps.push(p.reproduce(fill, SEED + 100 + n as u64)?);
    }
    Ok((p, reps))
}

/// Writes the demonstrations (`<name>.csv`), the model (`model.json`) and
/// the reproductions (`reproduction_<name>.csv`) under `dir`.
pub fn write(dir: &Path, p: &Pouring, reps: &[PourRep]) -> Result<(), CliError> {
    create_dir(dir)?;
    for d in &p.demos {
        save_table(dir, &format!("{}.csv", d.name), &d.table)?;
    }
    save_model(dir, "model.json", &ModelFile::from_fitted(&p.fitted))?;
    for (&(name, _), r) in REPRODUCED.iter().zip(reps) {
        save_table(
            dir,
            &format!("reproduction_{name}.csv"),
            &rep_table(r, p.fitted.model.dt())?,
        )?;
    }
    Ok(())
}
