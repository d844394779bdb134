//! The paper's figures (Fig. 2, 3, 5, 6, 7) and the trial statistics, as
//! PNG files drawn by the `figures` crate from the demo's data.

use super::choice::{ChoiceResults, PLACES};
use super::handover::{Experiment, Outcome, Setting};
use super::places::{PlacesResults, BAR, DEMO_RADIUS, OFFSETS};
use super::pouring::{PourRep, Pouring, REPRODUCED};
use super::trials::{trial_conditions, variants, wilson, SettingTrials};
use crate::CliError;
use figures::{
    grey, lighten, state_color, Bar, Ellipse, Figure, Legend, Marker, Panel, Rgb, Series, Style,
};
use robot_sim::Speed;
use std::path::Path;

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
        fig5(exp, shows)?,
    )?;
    save(
        "handover/fig6_handover_h.png",
        "Fig. 6: h_t and the followed state for a slow and a fast partner",
        fig6(exp, shows),
    )?;
    save(
        "handover/fig7_proactive.png",
        "Fig. 7: proactive behaviour, the partner stops early; and the partner who never resumes",
        fig7(exp, shows),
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
    Ok(Figure::new(
        "Fig. 2: pouring, model of 6 states, K^D = 1 durations on the wrist force",
        vec![a, b, c, d, transition_graph(model.hsmm().transition())],
        2,
    ))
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

fn speed_shade(s: Speed) -> Rgb {
    match s {
        Speed::Low => grey(1.0),
        Speed::Medium => grey(0.55),
        Speed::Fast => grey(0.1),
    }
}

fn fig5(exp: &Experiment, shows: &[(&'static str, Outcome)]) -> Result<Figure, CliError> {
    let mut panels = fig5_views(exp);
    panels.extend([fig5_demos(exp), fig5_approach(shows), fig5_x(shows)]);
    Ok(Figure::new("Fig. 5: handover and transport, 9 states over [x, dx], K^D = 2 durations on the 3-D hand position", panels, 3))
}

/// Fig. 5A: the states and demonstrations in the three views.
fn fig5_views(exp: &Experiment) -> Vec<Panel> {
    let model = &exp.paper().fitted.model;
    let axes = [("x", "y", 0, 1), ("x", "z", 0, 2), ("y", "z", 1, 2)];
    let mut panels = Vec::new();
    for (an, bn, a, b) in axes {
        let mut p = Panel::new(
            format!("A: states and demonstrations, {an}-{bn} view"),
            format!("{an} (m)"),
            format!("{bn} (m)"),
        );
        for (n, (_, _, t)) in exp.demos.iter().enumerate() {
            let ee: Vec<(f64, f64)> = col(t, an).into_iter().zip(col(t, bn)).collect();
            let hand: Vec<(f64, f64)> = col(t, &format!("u{a}"))
                .into_iter()
                .zip(col(t, &format!("u{b}")))
                .collect();
            let mut e = Series::line(ee, grey(0.6)).styled(Style::Line, 1);
            let mut h = Series::line(hand, Rgb(230, 140, 60)).styled(Style::Dashed, 1);
            if n == 0 {
                e.label = Some("end-effector (demos)".into());
                h.label = Some("partner's hand".into());
            }
            p.series.push(e);
            p.series.push(h);
        }
        for (i, g) in model.emissions().iter().enumerate() {
            // State labels in the legend of the first view.
            let label = (a == 0 && b == 1).then(|| format!("state {}", i + 1));
            p.ellipses.push(ellipse(g, a, b, state_color(i), label));
        }
        p.legend = Legend::LowerLeft;
        panels.push(p);
    }
    panels
}

/// Fig. 5B: the demonstrations over time.
fn fig5_demos(exp: &Experiment) -> Panel {
    let dt = exp.paper().fitted.model.dt();
    let mut b = Panel::new(
        "B: demonstrations (lighter = faster partner)",
        "t (s)",
        "distance of the end-effector from its start (m)",
    );
    for (speed, name, t) in &exp.demos {
        let (x, y, z) = (col(t, "x"), col(t, "y"), col(t, "z"));
        let d: Vec<f64> = (0..x.len())
            .map(|i| ((x[i] - x[0]).powi(2) + (y[i] - y[0]).powi(2) + (z[i] - z[0]).powi(2)).sqrt())
            .collect();
        let mut s = Series::line(over_time(&d, dt), speed_shade(*speed));
        if name.ends_with("_1") {
            s.label = Some(format!("{} partner", speed.name()));
        }
        b.series.push(s);
    }
    b.legend = Legend::LowerRight;
    b
}

/// Fig. 5C: the reproductions' distance to the partner's hand.
fn fig5_approach(shows: &[(&'static str, Outcome)]) -> Panel {
    let mut c = Panel::new(
        "C: reproductions, distance to the partner's hand",
        "t (s)",
        "|hand - end-effector| (m)",
    );
    for (name, o) in shows.iter().filter(|(n, _)| n.starts_with("reactive")) {
        let color = if name.ends_with("slow") {
            state_color(0)
        } else {
            state_color(3)
        };
        let d: Vec<(f64, f64)> = (0..o.t.len())
            .filter(|&i| o.grasp.is_none_or(|g| o.t[i] <= g))
            .map(|i| (o.t[i], dist(&o.hand[i], &o.ee[i])))
            .collect();
        c.series
            .push(Series::line(d, color).labelled(format!("{} partner", &name[9..])));
        if let Some(g) = o.grasp {
            c.markers.push(Marker {
                x: g,
                text: format!("grasp {g:.2} s"),
                color,
            });
        }
    }
    c.series.push(
        Series::line(
            vec![
                (0.0, 0.05),
                (
                    c.series
                        .iter()
                        .flat_map(|s| s.points.last())
                        .map(|p| p.0)
                        .fold(1.0, f64::max),
                    0.05,
                ),
            ],
            BLACK,
        )
        .styled(Style::Dashed, 1)
        .labelled("grasp distance 5 cm"),
    );
    c
}

/// Fig. 5C: the reproductions' end-effector and hand x.
fn fig5_x(shows: &[(&'static str, Outcome)]) -> Panel {
    let mut d = Panel::new(
        "D: reproductions on the arm, end-effector x",
        "t (s)",
        "x (m)",
    );
    for (name, o) in shows.iter().filter(|(n, _)| n.starts_with("reactive")) {
        let color = if name.ends_with("slow") {
            state_color(0)
        } else {
            state_color(3)
        };
        d.series.push(
            Series::line(
                o.t.iter().zip(&o.ee).map(|(t, e)| (*t, e[0])).collect(),
                color,
            )
            .labelled(format!("{} (robot)", &name[9..])),
        );
        d.series.push(
            Series::line(
                o.t.iter().zip(&o.hand).map(|(t, e)| (*t, e[0])).collect(),
                lighten(color, 0.5),
            )
            .styled(Style::Dashed, 2)
            .labelled(format!("{} (hand)", &name[9..])),
        );
    }
    d.legend = Legend::LowerLeft;
    d
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn state_panel(title: String, o: &Outcome) -> Panel {
    let mut p = Panel::new(title, "t (s)", "state (1-based)");
    p.series.push(
        Series::line(
            o.t.iter()
                .zip(&o.raw_states)
                .map(|(t, s)| (*t, *s as f64 + 1.0))
                .collect(),
            grey(0.3),
        )
        .styled(Style::Dashed, 1)
        .labelled("argmax h_t"),
    );
    p.series.push(
        Series::line(
            o.t.iter()
                .zip(&o.states)
                .map(|(t, s)| (*t, *s as f64 + 1.0))
                .collect(),
            state_color(0),
        )
        .labelled("followed (conventions section 3)"),
    );
    p.y_range = Some((0.5, 9.5));
    p.legend = Legend::LowerRight;
    p
}

fn fig6(exp: &Experiment, shows: &[(&'static str, Outcome)]) -> Figure {
    let dt = exp.paper().fitted.model.dt();
    let mut panels = Vec::new();
    for (name, o) in shows.iter().filter(|(n, _)| n.starts_with("reactive")) {
        let mut p = h_panel(format!("{} partner: h_t", &name[9..]), &o.h, dt);
        if let Some(g) = o.grasp {
            p.markers.push(Marker {
                x: g,
                text: "grasp".into(),
                color: BLACK,
            });
        }
        p.legend = if panels.is_empty() {
            Legend::UpperRight
        } else {
            Legend::Hidden
        };
        p.x_range = Some((0.0, 8.0));
        panels.push(p);
        let mut s = state_panel(format!("{} partner: state sequence", &name[9..]), o);
        s.x_range = Some((0.0, 8.0));
        panels.push(s);
    }
    Figure::new("Fig. 6: rescaled forward variable h_t,i with the partner's hand as input (colours: states 1-9 as in Fig. 5)", panels, 2)
}

fn fig7(exp: &Experiment, shows: &[(&'static str, Outcome)]) -> Figure {
    let dt = exp.paper().fitted.model.dt();
    let goal = exp.teacher.human.handover;
    let mut panels = Vec::new();
    for (name, o) in shows {
        let title = match *name {
            "proactive_stop" => "partner stops early, resumes",
            "never_resumes" => "partner stops early, never resumes",
            "never_resumes_gated" => "never resumes, with the force gate (h_t held while paused)",
            _ => continue,
        };
        let mut top = Panel::new(
            format!("{title}: hand and robot"),
            "t (s)",
            "distance to the handover point (m)",
        );
        let g = [goal.x, goal.y, goal.z];
        top.series.push(
            Series::line(
                o.t.iter()
                    .zip(&o.hand)
                    .map(|(t, h)| (*t, dist(h, &g)))
                    .collect(),
                Rgb(230, 140, 60),
            )
            .labelled("partner's hand"),
        );
        top.series.push(
            Series::line(
                o.t.iter()
                    .zip(&o.ee)
                    .map(|(t, e)| (*t, dist(e, &g)))
                    .collect(),
                state_color(0),
            )
            .labelled("end-effector"),
        );
        let mut h = h_panel(format!("{title}: h_t"), &o.h, dt);
        h.legend = Legend::Hidden;
        // The partner's events labelled above, the model's below.
        if let Some((left, d1)) = o.left_first {
            h.markers.push(Marker {
                x: d1,
                text: format!("d1max {d1:.2} s"),
                color: RED,
            });
            for p in [&mut top, &mut h] {
                p.markers.push(Marker {
                    x: left,
                    text: String::new(),
                    color: state_color(1),
                });
            }
        }
        for (at, text) in [(o.stopped_at, "stops"), (o.resumed_at, "resumes")] {
            if let Some(x) = at {
                top.markers.push(Marker {
                    x,
                    text: text.into(),
                    color: grey(0.6),
                });
            }
        }
        if let Some(gr) = o.grasp {
            for p in [&mut top, &mut h] {
                p.markers.push(Marker {
                    x: gr,
                    text: if p.title.ends_with("h_t") {
                        String::new()
                    } else {
                        "grasp".into()
                    },
                    color: BLACK,
                });
            }
        }
        let st = state_panel(format!("{title}: state sequence"), o);
        panels.extend([top, h, st]);
    }
    Figure::new("Fig. 7: proactive behaviour: state 1 ends by d_1^max (red), the partner resumes; middle: the partner never resumes; bottom: with the force gate the robot waits at the handover pose", panels, 3)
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

/// How each model's runs are drawn in the place figures: colour, style,
/// width and a short name.
const GREEN: Rgb = Rgb(44, 160, 44);
const PLACE_STYLE: [(Rgb, Style, u32, &str); 3] = [
    (BLACK, Style::Line, 3, "TP-ADHSMM, frames at the start"),
    (RED, Style::Dashed, 2, "TP-ADHSMM, frame follows the hand"),
    (Rgb(120, 120, 120), Style::Dashed, 2, "base-frame ADHSMM"),
];

/// The partners at other places (beyond the paper), in the style of the
/// TP-GMM tutorial (Calinon 2016): the demonstrations with the model in
/// each frame, then new situations with the product Gaussians; and the
/// success and closest approach against the offset of the partner's place.
pub fn places(out: &Path, r: &PlacesResults) -> Result<Vec<(String, String)>, CliError> {
    let mut done = Vec::new();
    let rel = "places/places.png";
    Figure::new(
        "Partners at other places: the TP-ADHSMM in each frame (A, B) and in new situations (C-F, product Gaussians, 1 SD)",
        place_panels(r)?,
        3,
    )
    .save_png(out.join(rel))
    .map_err(fig_err)?;
    done.push((
        rel.to_string(),
        "Partners at other places (beyond the paper): the demonstrations and the TP-ADHSMM seen from the base and the partner's frame, and four new partners with the product Gaussians and every model's run".to_string(),
    ));
    let rel = "places/places_offset.png";
    let mut f = Figure::new(
        "Partners at other places: success and closest approach against the offset of the handover point",
        offset_panels(r),
        2,
    );
    f.panel_size = (760, 460);
    f.save_png(out.join(rel)).map_err(fig_err)?;
    done.push((
        rel.to_string(),
        "Partners at other places (beyond the paper): success rate (95 % intervals) and closest approach of the gripper to the hand against the offset".to_string(),
    ));
    Ok(done)
}

/// The top view of the demonstrations (A) and of the handover region (C-F).
const TOP_X: (f64, f64) = (0.2, 1.3);
const TOP_Y: (f64, f64) = (-0.5, 0.7);
const NEAR_X: (f64, f64) = (0.45, 1.25);
const NEAR_Y: (f64, f64) = (-0.5, 0.3);
/// The colour of the partner's hand and frame.
const HAND: Rgb = Rgb(230, 140, 60);
const FRAME: Rgb = Rgb(110, 50, 160);

/// The points of `o`'s end-effector path up to its closest approach to
/// `goal` and 0.2 s beyond: the approach, without the transport.
fn approach(o: &Outcome, goal: &[f64; 3]) -> Vec<(f64, f64)> {
    let closest = (0..o.ee.len())
        .min_by(|&a, &b| dist(&o.ee[a], goal).total_cmp(&dist(&o.ee[b], goal)))
        .unwrap_or(0);
    o.ee.iter()
        .take(closest + 6)
        .map(|e| (e[0], e[1]))
        .collect()
}

/// Panels A-F of the place figure.
fn place_panels(r: &PlacesResults) -> Result<Vec<Panel>, CliError> {
    let exp = &r.exp;
    let model = &exp.tp.model;
    let [mut base, mut local] = [
        (
            "A: demonstrations at 4 places and the base frame's Gaussians",
            "x (m)",
            "y (m)",
        ),
        (
            "B: the same seen from each partner's frame, and its Gaussians",
            "x' (m, partner frame)",
            "y' (m, partner frame)",
        ),
    ]
    .map(|(title, x, y)| Panel::new(title, x, y));
    for d in &exp.demos {
        let (x, y, z) = (col(&d.table, "x"), col(&d.table, "y"), col(&d.table, "z"));
        let shade = grey(0.35 + 0.1 * d.place as f64);
        let mut s = Series::line(x.iter().copied().zip(y.iter().copied()).collect(), shade)
            .styled(Style::Line, 1);
        let (u, v) = (col(&d.table, "u0"), col(&d.table, "u1"));
        let mut h =
            Series::line(u.into_iter().zip(v).collect(), lighten(HAND, 0.3)).styled(Style::Line, 1);
        if d.place == 0 && d.speed == Speed::Low {
            s.label = Some("end-effector (demos)".into());
            h.label = Some("partner's hand".into());
        }
        base.series.push(s);
        base.series.push(h);
        let mut seen = Vec::with_capacity(x.len());
        for i in 0..x.len() {
            let mut l = [0.0; 3];
            d.frame
                .to_local(&[x[i], y[i], z[i]], &mut l)
                .map_err(|e| CliError::input(format!("figure: {e}")))?;
            seen.push((l[0], l[1]));
        }
        local
            .series
            .push(Series::line(seen, shade).styled(Style::Line, 1));
    }
    for (i, g) in model.emissions().iter().enumerate() {
        if let [b, p] = g.frames() {
            base.ellipses.push(ellipse(b, 0, 1, state_color(i), None));
            local.ellipses.push(ellipse(
                p,
                0,
                1,
                state_color(i),
                Some(format!("state {}", i + 1)),
            ));
        }
    }
    base.x_range = Some(TOP_X);
    base.y_range = Some(TOP_Y);
    base.legend = Legend::UpperRight;
    local.legend = Legend::LowerLeft;
    let mut panels = vec![base, local];
    let approach_states = exp.tp_grasp_state + 1;
    for (s, letter) in r.shows.iter().zip(["C", "D", "E", "F"]) {
        let Some(first) = s.runs.first() else {
            continue;
        };
        let verdicts: Vec<String> = s
            .runs
            .iter()
            .map(|run| {
                format!(
                    "{} {}",
                    ["TP", "follow", "base"][run.model.min(2)],
                    if super::trials::succeeded(&run.outcome) {
                        "ok"
                    } else {
                        "missed"
                    }
                )
            })
            .collect();
        let mut p = Panel::new(
            format!(
                "{letter}: {}, {:.0} cm ({})",
                s.name,
                100.0 * first.partner.offset,
                verdicts.join(", ")
            ),
            "x (m)",
            "y (m)",
        );
        let frames = [gauss::Frame::identity(3), first.frame.clone()];
        let product = model.given_emissions(&frames)?;
        for (i, g) in product.iter().take(approach_states).enumerate() {
            let label = (letter == "C").then(|| format!("state {}", i + 1));
            p.ellipses.push(ellipse(g, 0, 1, state_color(i), label));
        }
        let hand: Vec<(f64, f64)> = first.outcome.hand.iter().map(|h| (h[0], h[1])).collect();
        p.series.push(
            Series::line(hand, HAND)
                .styled(Style::Line, 1)
                .labelled("partner's hand (motion capture)"),
        );
        for run in &s.runs {
            let (color, style, width, name) = PLACE_STYLE[run.model.min(2)];
            p.series.push(
                Series::line(approach(&run.outcome, &run.goal), color)
                    .styled(style, width)
                    .labelled(name),
            );
        }
        // The partner's frame: its x' axis (long) and y' axis (short).
        let (b, a) = (first.frame.b(), first.frame.a());
        for (axis, len) in [(0, 0.12), (1, 0.06)] {
            let mut line = Series::line(
                vec![
                    (b[0], b[1]),
                    (b[0] + len * a[(0, axis)], b[1] + len * a[(1, axis)]),
                ],
                FRAME,
            );
            if axis == 0 {
                line.label = Some("partner's frame (x', y')".into());
            }
            p.series.push(line);
        }
        p.series.push(
            Series::line(vec![(first.goal[0], first.goal[1])], HAND)
                .styled(Style::Dots, 5)
                .labelled("where the hand offers the object"),
        );
        p.x_range = Some(NEAR_X);
        p.y_range = Some(NEAR_Y);
        p.legend = if letter == "C" {
            Legend::UpperRight
        } else {
            Legend::Hidden
        };
        panels.push(p);
    }
    Ok(panels)
}

/// The success rate and the closest approach against the offset.
fn offset_panels(r: &PlacesResults) -> Vec<Panel> {
    let offset = "offset of the partner's handover point (cm)";
    let mut rate = Panel::new(
        "success rate (95 % Wilson intervals)",
        offset,
        "success rate",
    );
    let mut near = Panel::new(
        "closest approach of the gripper to the hand (dots: partners, line: mean)",
        offset,
        "closest approach (m)",
    );
    let top = OFFSETS.last().copied().unwrap_or(0.25) * 100.0;
    for (m, (color, style, width, name)) in PLACE_STYLE.iter().enumerate() {
        let shift = (m as f64 - 1.0) * 0.5;
        let stats: Vec<_> = r.stats.iter().filter(|s| s.model == m).collect();
        let pts: Vec<(f64, f64)> = stats
            .iter()
            .map(|s| (100.0 * s.offset + shift, s.rate()))
            .collect();
        rate.series.push(
            Series::line(pts.clone(), *color)
                .styled(*style, *width)
                .labelled(*name),
        );
        rate.series
            .push(Series::line(pts, *color).styled(Style::Dots, 4));
        for s in &stats {
            let [lo, hi] = wilson(s.successes, s.n);
            let x = 100.0 * s.offset + shift;
            rate.series
                .push(Series::line(vec![(x, lo), (x, hi)], *color).styled(Style::Line, 1));
        }
        let dots: Vec<(f64, f64)> = r
            .runs
            .iter()
            .filter(|run| run.model == m)
            .map(|run| (100.0 * run.partner.offset + shift, run.outcome.closest))
            .collect();
        near.series
            .push(Series::line(dots, lighten(*color, 0.4)).styled(Style::Dots, 2));
        let means: Vec<(f64, f64)> = stats
            .iter()
            .map(|s| (100.0 * s.offset + shift, s.closest_mean))
            .collect();
        near.series.push(
            Series::line(means, *color)
                .styled(*style, *width)
                .labelled(*name),
        );
    }
    rate.series.push(
        Series::line(vec![(-1.0, BAR), (top + 1.0, BAR)], GREEN)
            .styled(Style::Dashed, 1)
            .labelled("the bar, 90 %"),
    );
    let grasp = r.exp.teacher.human.grasp_distance;
    near.series.push(
        Series::line(vec![(-1.0, grasp), (top + 1.0, grasp)], GREEN)
            .styled(Style::Dashed, 1)
            .labelled("grasp distance"),
    );
    for p in [&mut rate, &mut near] {
        p.markers.push(Marker {
            x: 100.0 * DEMO_RADIUS,
            text: "demonstrated places".into(),
            color: grey(0.6),
        });
        p.x_range = Some((-1.5, top + 1.5));
    }
    rate.y_range = Some((0.0, 1.45));
    rate.legend = Legend::UpperLeft;
    near.legend = Legend::UpperLeft;
    vec![rate, near]
}
