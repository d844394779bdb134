//! The pouring experiment (section 4.1, Fig. 2-3).

use super::{create_dir, most_likely_state, occupancy, save_model, save_table, SEED};
use crate::gains;
use crate::CliError;
use csv_table::Table;
use duration::DurationKind;
use gauss::Gaussian;
use gauss::Rng;
use hsmm::{fit, forward, reproduction_states, FitOptions, Inputs, Recording};
use model_file::ModelFile;
use robot_sim::{run_closed_loop, PouringDemonstrator, Space, Tracker, DEFAULT_DT};
use std::fmt::Write as _;
use std::path::Path;
use trajectory::Retriever;

/// Fill levels of the demonstrations: three almost empty, three full.
const DEMO_FILLS: [f64; 6] = [0.15, 0.15, 0.15, 1.0, 1.0, 1.0];
/// Fill levels reproduced: the two demonstrated and a half-full bottle.
const REPRODUCED: [(&str, f64); 3] = [("almost empty", 0.15), ("half full", 0.55), ("full", 1.0)];
/// Control weight R = r I of the joint-space LQR (rad, s).
const R: f64 = 1e-3;

pub fn run(dir: &Path, report: &mut String) -> Result<(), CliError> {
    create_dir(dir)?;
    let teacher = PouringDemonstrator::default();
    let mut rng = Rng::new(SEED);
    let _ = writeln!(
        report,
        "== Pouring (section 4.1): input u = vertical wrist force (N) at the start"
    );
    let mut demos = Vec::new();
    let mut demo_lengths = Vec::new();
    for (n, &fill) in DEMO_FILLS.iter().enumerate() {
        let rec = teacher.record(fill, &mut rng)?;
        let table = rec.demonstration;
        save_table(dir, &format!("demo{n}.csv"), &table)?;
        let _ = writeln!(
            report,
            "demo {n}: fill {fill:.2}, u = {:.2} N, {} steps ({:.2} s), poured {:.3} kg",
            rec.u0,
            table.rows.len(),
            table.rows.len() as f64 * teacher.record_dt,
            rec.poured
        );
        demo_lengths.push(table.rows.len());
        demos.push(Recording::from_table(&table, &["u0"])?);
    }
    let options = FitOptions::new(6, 2, teacher.record_dt)?
        .with_duration_components(1)?
        .with_seed(SEED);
    let fitted = fit::<Gaussian, DurationKind>(&demos, &options)?;
    save_model(dir, "model.json", &ModelFile::from_fitted(&fitted))?;
    let _ = writeln!(report, "model: {fitted}");
    let model = &fitted.model;
    let hsmm = model.hsmm().clone();
    let retriever = Retriever::new(model.emissions(), model.nb_deriv().get(), model.dt())?;
    let k = model.num_states();

    let _ = writeln!(
        report,
        "reproductions on the arm (joint-space LQR, r = {R}):"
    );
    let mut lengths = Vec::new();
    for (n, &(name, fill)) in REPRODUCED.iter().enumerate() {
        // Sense the bottle as the teacher did, then plan with that input.
        let (mut world, u0) = teacher.setup(fill, SEED + 100 + n as u64)?;
        let rep = reproduction_states(&hsmm, Some(&[vec![u0]]), None)?;
        let states = rep.states;
        let h = forward(&hsmm, None, Inputs::Constant(&[u0]), states.len())?;
        let traj = retriever.retrieve(&states, 1.0)?;
        let mut ctrl = gains::tracker(&traj, model.dt(), R, true)?;
        let tracker = Tracker::new(
            Space::Joint(vec![5, 6]),
            model.dt(),
            DEFAULT_DT,
            teacher.start,
        )?;
        let trace = run_closed_loop(&mut world, &tracker, &mut ctrl, states.len())?;
        let poured = world.bottle().map_or(0.0, |b| b.poured());
        let remaining = world.bottle().map_or(0.0, |b| b.remaining());
        let mut header = vec!["t".to_string(), "state".into()];
        header.extend((0..k).map(|i| format!("h{i}")));
        header.extend(["q6_ref", "q7_ref", "q6", "q7"].map(String::from));
        let mut table = Table::with_header(header);
        let mut err2 = 0.0;
        let zeta = traj.zeta_hat();
        let e = traj.emission_dim();
        for t in 0..states.len() {
            let mut row = vec![t as f64 * model.dt(), states[t] as f64];
            row.extend_from_slice(h.row(t));
            let (r6, r7) = (zeta[t * e], zeta[t * e + 1]);
            let (q6, q7) = (trace.state[t][0], trace.state[t][1]);
            err2 += (q7 - r7).powi(2);
            row.extend([r6, r7, q6, q7]);
            debug_assert_eq!(most_likely_state(h.row(t)), states[t]);
            table.push(row)?;
        }
        save_table(
            dir,
            &format!("reproduction_{}.csv", name.replace(' ', "_")),
            &table,
        )?;
        let occ = occupancy(&states, k);
        let _ = writeln!(
            report,
            "  {name:>12} (fill {fill:.2}, u = {u0:.2} N): {} steps ({:.2} s), steps per state {occ:?}, \
             q7 tracking RMS {:.4} rad, poured {poured:.3} kg, left {remaining:.3} kg, {} saturated steps",
            states.len(),
            states.len() as f64 * model.dt(),
            (err2 / states.len() as f64).sqrt(),
            trace.saturated_steps
        );
        lengths.push(states.len());
    }
    let light = demo_lengths[..3].iter().max().copied().unwrap_or(0);
    let heavy = demo_lengths[3..].iter().min().copied().unwrap_or(0);
    let between = lengths[1] > light && lengths[1] < heavy;
    let _ = writeln!(
        report,
        "half-full bottle: {} steps, {} the demonstrated {light} (almost empty, longest) and {heavy} (full, shortest)",
        lengths[1],
        if between { "between" } else { "NOT between" }
    );
    Ok(())
}
