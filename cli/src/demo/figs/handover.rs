//! The handover's figures (Fig. 5, 6, 7): the model and the reproductions
//! for a slow and a fast partner, `h_t` with the followed state, and the
//! partner who stops early.

use super::*;
use robot_sim::Speed;

fn speed_shade(s: Speed) -> Rgb {
    match s {
        Speed::Low => grey(1.0),
        Speed::Medium => grey(0.55),
        Speed::Fast => grey(0.1),
    }
}

pub(super) fn fig5(
    exp: &Experiment,
    shows: &[(&'static str, Outcome)],
) -> Result<Figure, CliError> {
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

/// The reactive showcase runs, a slow and a fast partner, each with its
/// colour in Fig. 5C and 5D.
fn reactive<'a>(
    shows: &'a [(&'static str, Outcome)],
) -> impl Iterator<Item = (&'static str, &'a Outcome, Rgb)> {
    shows
        .iter()
        .filter(|(n, _)| n.starts_with("reactive"))
        .map(|(name, o)| {
            let color = if name.ends_with("slow") {
                state_color(0)
            } else {
                state_color(3)
            };
            (*name, o, color)
        })
}

/// Fig. 5C: the reproductions' distance to the partner's hand.
fn fig5_approach(shows: &[(&'static str, Outcome)]) -> Panel {
    let mut c = Panel::new(
        "C: reproductions, distance to the partner's hand",
        "t (s)",
        "|hand - end-effector| (m)",
    );
    for (name, o, color) in reactive(shows) {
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

/// Fig. 5D: the reproductions' end-effector and hand x.
fn fig5_x(shows: &[(&'static str, Outcome)]) -> Panel {
    let mut d = Panel::new(
        "D: reproductions on the arm, end-effector x",
        "t (s)",
        "x (m)",
    );
    for (name, o, color) in reactive(shows) {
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

pub(super) fn fig6(exp: &Experiment, shows: &[(&'static str, Outcome)]) -> Figure {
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

pub(super) fn fig7(exp: &Experiment, shows: &[(&'static str, Outcome)]) -> Figure {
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
