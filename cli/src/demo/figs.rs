//! The paper's figures (Fig. 2, 3, 5, 6, 7) and the trial statistics, as
//! PNG files drawn by the `figures` crate from the demo's data. The
//! handover's figures (Fig. 5, 6, 7) are drawn in `figs/handover.rs`, those
//! of the partners at other places in `figs/places.rs`.

use super::choice::{ChoiceResults, PLACES};
use super::handover::{Experiment, Outcome, Setting};
use super::pouring::{PourRep, Pouring, REPRODUCED};
use super::trials::{trial_conditions, variants, SettingTrials};
use crate::CliError;
use figures::{
    grey, lighten, state_color, Bar, Ellipse, Figure, Legend, Marker, Panel, Rgb, Series, Style,
};
use std::path::Path;

mod handover;
mod places;
pub use places::places;

fn fig_err(e: figures::FigureError) -> CliError {
    CliError::input(format!("figure: {e}"))
}

const RED: Rgb = Rgb(200, 30, 30);
const BLACK: Rgb = Rgb(20, 20, 20);

/// Renders every figure; returns `(path relative to out, caption)`.
pub fn all(
    out: &Path,
    pour: &Pouring,
    reps: &[PourRep],
    exp: &Experiment,
    shows: &[(&'static str, Outcome)],
    trials: &[SettingTrials],
) -> Result<Vec<(String, String)>, CliError> {
    let mut done = Vec::new();
    let mut save = |rel: &str, caption: &str, f: Figure| -> Result<(), CliError> {
        f.save_png(out.join(rel)).map_err(fig_err)?;
        done.push((rel.to_string(), caption.to_string()));
        Ok(())
    };
    save(
        "pouring/fig2_pouring_model.png",
        "Fig. 2: pouring model, demonstrations, reproductions and duration densities",
        fig2(pour, reps)?,
    )?;
    save(
        "pouring/fig3_pouring_h.png",
        "Fig. 3: h_t of the three pouring reproductions",
        fig3(pour, reps),
    )?;
    save(
        "handover/fig5_handover_model.png",
        "Fig. 5: handover model (1-SD ellipses), demonstrations, hand paths and reproductions",
        handover::fig5(exp, shows)?,
    )?;
    save(
        "handover/fig6_handover_h.png",
        "Fig. 6: h_t and the followed state for a slow and a fast partner",
        handover::fig6(exp, shows),
    )?;
    save(
        "handover/fig7_proactive.png",
        "Fig. 7: proactive behaviour, the partner stops early; and the partner who never resumes",
        handover::fig7(exp, shows),
    )?;
    save(
        "trials.png",
        "Trials: success rate with its 95 % interval per condition and controller, in both settings",
        trial_figure(trials),
    )?;
    Ok(done)
}

fn ellipse(g: &gauss::Gaussian, a: usize, b: usize, color: Rgb, label: Option<String>) -> Ellipse {
    let (m, c) = (g.mean(), g.cov());
    Ellipse {
        center: [m[a], m[b]],
        cov: [[c[(a, a)], c[(a, b)]], [c[(b, a)], c[(b, b)]]],
        n_sd: 1.0,
        color,
        label,
    }
}

/// Columns of a table by name.
fn col(t: &csv_table::Table, name: &str) -> Vec<f64> {
    t.column_index(name)
        .map_or_else(Vec::new, |i| t.rows.iter().map(|r| r[i]).collect())
}

fn over_time(v: &[f64], dt: f64) -> Vec<(f64, f64)> {
    v.iter()
        .enumerate()
        .map(|(t, &x)| (t as f64 * dt, x))
        .collect()
}

fn h_panel(title: String, h: &[Vec<f64>], dt: f64) -> Panel {
    let mut p = Panel::new(title, "t (s)", "h_t,i");
    let k = h.first().map_or(0, Vec::len);
    for i in 0..k {
        let pts = h
            .iter()
            .enumerate()
            .map(|(t, r)| (t as f64 * dt, r[i]))
            .collect();
        p.series
            .push(Series::line(pts, state_color(i)).labelled(format!("state {}", i + 1)));
    }
    p.y_range = Some((0.0, 1.05));
    p
}

fn fig2(pour: &Pouring, reps: &[PourRep]) -> Result<Figure, CliError> {
    let model = &pour.fitted.model;
    let dt = model.dt();
    let mut a = Panel::new(
        "A: states (1 SD) over the demonstrations",
        "q7 (rad)",
        "dq7 (rad/s)",
    );
    let mut b = Panel::new(
        "B: demonstrations (darker = heavier bottle)",
        "t (s)",
        "q7 (rad)",
    );
    for d in &pour.demos {
        let q7 = col(&d.table, "q7");
        let dq7: Vec<(f64, f64)> = q7.windows(2).map(|w| (w[0], (w[1] - w[0]) / dt)).collect();
        let shade = grey(d.fill);
        a.series
            .push(Series::line(dq7, shade).styled(Style::Line, 1));
        b.series.push(Series::line(over_time(&q7, dt), shade));
    }
    b.series[0].label = Some(format!(
        "almost empty ({:.0} % full)",
        100.0 * pour.demos[0].fill
    ));
    if let Some(s) = b.series.last_mut() {
        s.label = Some("full".into());
    }
    b.legend = Legend::UpperRight;
    for (i, g) in model.emissions().iter().enumerate() {
        a.ellipses.push(ellipse(
            g,
            1,
            3,
            state_color(i),
            Some(format!("state {}", i + 1)),
        ));
    }
    a.legend = Legend::UpperLeft;
    let c = fig2_reproductions(reps, dt);
    let d = fig2_durations(pour, reps, dt)?;
    Ok(Figure::new(
        "Fig. 2: pouring, model of 6 states, K^D = 1 durations on the wrist force",
        vec![a, b, c, d, transition_graph(model.hsmm().transition())],
        2,
    ))
}

/// Fig. 2C: q7 of the reproductions on the arm and their references.
fn fig2_reproductions(reps: &[PourRep], dt: f64) -> Panel {
    let mut c = Panel::new(
        "C: reproductions on the arm (dashed: reference)",
        "t (s)",
        "q7 (rad)",
    );
    for (n, r) in reps.iter().enumerate() {
        let color = grey(r.fill);
        let name = REPRODUCED.get(n).map_or("", |x| x.0).replace('_', " ");
        c.series.push(
            Series::line(over_time(&r.q7, dt), color)
                .labelled(format!("{name} (u = {:.1} N)", r.u0)),
        );
    }
    // The references on top of the measured curves, in the states' red.
    for (n, r) in reps.iter().enumerate() {
        let mut s = Series::line(over_time(&r.q7_ref, dt), lighten(RED, 0.5 * n as f64 / 2.0))
            .styled(Style::Dashed, 2);
        if n == 0 {
            s.label = Some("references".into());
        }
        c.series.push(s);
    }
    c
}

/// Fig. 2E: each state's duration density for each reproduced bottle, up
/// to the longest `d_i^max`.
fn fig2_durations(pour: &Pouring, reps: &[PourRep], dt: f64) -> Result<Panel, CliError> {
    let mut d = Panel::new(
        "E: duration densities per state (lighter = lighter bottle)",
        "duration d (s)",
        "N(log d | mu_i(u), var_i(u))",
    );
    for (n, r) in reps.iter().enumerate() {
        let light = 0.6 * (1.0 - n as f64 / (reps.len().max(2) - 1) as f64);
        for (i, (mu, var)) in pour.durations_at(r.u0)?.into_iter().enumerate() {
            let pts = (1..=400)
                .map(|s| {
                    let dd = s as f64 * 0.5;
                    let z = dd.ln() - mu;
                    (
                        dd * dt,
                        (-0.5 * z * z / var).exp() / (std::f64::consts::TAU * var).sqrt(),
                    )
                })
                .collect();
            let mut s = Series::line(pts, lighten(state_color(i), light));
            if n + 1 == reps.len() {
                s.label = Some(format!("state {}", i + 1));
            }
            d.series.push(s);
        }
    }
    // Up to the longest d_i^max of the three bottles.
    let mut longest: f64 = 1.0;
    for r in reps {
        for (mu, var) in pour.durations_at(r.u0)? {
            longest = longest.max((mu + 2.0 * var.sqrt()).exp() * dt);
        }
    }
    d.x_range = Some((0.0, 1.1 * longest));
    Ok(d)
}

/// Fig. 2D's state transition diagram: a node per state (in the states'
/// colours) and an arrow per transition of probability above 1 %, its
/// probability in the legend.
fn transition_graph(a: &[Vec<f64>]) -> Panel {
    let mut p = Panel::new(
        "D: state transition graph (arrows: a_ij > 0.01)",
        "state",
        "",
    );
    let k = a.len();
    let node = |i: usize| (i as f64 + 1.0, 0.0);
    for (i, row) in a.iter().enumerate() {
        for (j, &aij) in row.iter().enumerate().filter(|(_, &x)| x > 0.01) {
            let ((x0, _), (x1, _)) = (node(i), node(j));
            // Forward arrows above the nodes, backward ones below.
            let lift = if j > i { 0.25 } else { -0.25 } * (x1 - x0).abs().sqrt();
            let (from, to) = (
                (x0 + 0.15 * (x1 - x0).signum(), 0.0),
                (x1 - 0.15 * (x1 - x0).signum(), 0.0),
            );
            let mid = (0.5 * (from.0 + to.0), lift);
            let head = (to.0 - 0.12 * (x1 - x0).signum(), 0.06);
            p.series.push(
                Series::line(vec![from, mid, to, head], grey(0.35))
                    .styled(Style::Line, 2)
                    .labelled(format!("a_{}{} = {aij:.2}", i + 1, j + 1)),
            );
        }
    }
    for i in 0..k {
        let (x, y) = node(i);
        p.ellipses.push(Ellipse {
            center: [x, y],
            cov: [[0.012, 0.0], [0.0, 0.012]],
            n_sd: 1.0,
            color: state_color(i),
            label: None,
        });
    }
    p.x_range = Some((0.5, k as f64 + 0.5));
    p.y_range = Some((-0.9, 0.5));
    p.legend = Legend::LowerRight;
    p
}

fn fig3(pour: &Pouring, reps: &[PourRep]) -> Figure {
    let dt = pour.fitted.model.dt();
    let panels = reps
        .iter()
        .enumerate()
        .map(|(n, r)| {
            let name = REPRODUCED.get(n).map_or("", |x| x.0).replace('_', " ");
            let mut p = h_panel(
                format!(
                    "{name} bottle (u = {:.1} N): {} steps",
                    r.u0,
                    r.states.len()
                ),
                &r.h,
                dt,
            );
            p.x_range = Some((
                0.0,
                reps.iter().map(|r| r.states.len()).max().unwrap_or(1) as f64 * dt,
            ));
            p
        })
        .collect();
    let mut f = Figure::new(
        "Fig. 3: rescaled forward variable h_t,i of the pouring reproductions (no observations)",
        panels,
        1,
    );
    f.panel_size = (1100, 300);
    f
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The trials' success rates with their 95 % intervals, a panel per setting.
fn trial_figure(trials: &[SettingTrials]) -> Figure {
    let conds = trial_conditions();
    let names: Vec<String> = conds.iter().map(|c| c.name.to_string()).collect();
    let mut panels = Vec::new();
    for st in trials {
        let vars = variants(st.setting);
        let first = st.stats.first();
        let title = format!(
            "{}: {} draws x {} partners per condition",
            match st.setting {
                Setting::Paper => "the paper's setting",
                Setting::Generalisation => "generalisation (beyond the paper)",
            },
            first.map_or(0, |t| t.seeds.len()),
            first.map_or(0, |t| t.partners)
        );
        let mut p = Panel::new(title, "condition", "success rate (95 % interval)");
        p.categories = names.clone();
        let width = 0.8 / vars.len() as f64;
        for (c, cond) in conds.iter().enumerate() {
            for (m, v) in vars.iter().enumerate() {
                let Some(t) = st.get(cond.name, *v) else {
                    continue;
                };
                let x0 = c as f64 - 0.4 + width * m as f64;
                let xm = x0 + 0.45 * width;
                p.bars.push(Bar {
                    x0,
                    x1: x0 + 0.9 * width,
                    height: t.success,
                    color: state_color(m),
                });
                let [lo, hi] = t.success_ci95();
                p.series
                    .push(Series::line(vec![(xm, lo), (xm, hi)], BLACK).styled(Style::Line, 2));
            }
        }
        for (m, v) in vars.iter().enumerate() {
            // Legend entries: a dot per controller.
            p.series.push(
                Series::line(vec![(0.0, 0.0)], state_color(m))
                    .styled(Style::Dots, 0)
                    .labelled(v.name()),
            );
        }
        p.x_range = Some((-0.6, conds.len() as f64 - 0.4));
        p.y_range = Some((0.0, 1.45));
        p.legend = Legend::UpperRight;
        panels.push(p);
    }
    let mut f = Figure::new(
        "Trials: success rates with their 95 % Wilson intervals",
        panels,
        1,
    );
    f.panel_size = (1100, 360);
    f
}

/// The handover with a choice (beyond the paper): the two reproductions on
/// the arm seen from above with the demonstrations and both places, and
/// `h_t` over the branch point for each place shown.
pub fn choice(out: &Path, c: &ChoiceResults) -> Result<(String, String), CliError> {
    let dt = c.exp.input.fitted.model.dt();
    let mut top = Panel::new(
        "A: end-effector from above (grey: demonstrations)",
        "x (m)",
        "y (m)",
    );
    for (_, _, t) in &c.exp.demos {
        let pts = col(t, "x").into_iter().zip(col(t, "y")).collect();
        top.series
            .push(Series::line(pts, grey(0.75)).styled(Style::Line, 1));
    }
    for (n, (name, o)) in c.shows.iter().enumerate() {
        let pts = o.ee.iter().map(|e| (e[0], e[1])).collect();
        top.series.push(
            Series::line(pts, state_color(n)).labelled(format!("partner shows {}", &name[7..])),
        );
    }
    for (n, p) in PLACES.iter().enumerate() {
        top.series.push(
            Series::line(vec![(p.destination[0], p.destination[1])], state_color(n))
                .styled(Style::Dots, 6)
                .labelled(format!("{} place", p.name)),
        );
    }
    top.legend = Legend::LowerLeft;
    let mut panels = vec![top];
    for ((name, o), letter) in c.shows.iter().zip(["B", "C"]) {
        let mut p = h_panel(
            format!("{letter}: h_t, partner shows {}", &name[7..]),
            &o.h,
            dt,
        );
        if let Some(g) = o.grasp {
            p.markers.push(Marker {
                x: g,
                text: "grasp".into(),
                color: BLACK,
            });
        }
        p.legend = Legend::Hidden;
        panels.push(p);
    }
    let rel = "choice/choice.png";
    let caption = "A handover with a choice (beyond the paper): the partner's pointing hand decides the branch";
    Figure::new(
        "A handover with a choice: transitions that read the partner's pointing hand",
        panels,
        3,
    )
    .save_png(out.join(rel))
    .map_err(fig_err)?;
    Ok((rel.to_string(), caption.to_string()))
}
