//! The figures of the partners at other places (beyond the paper): the
//! TP-ADHSMM in each frame and in new situations, and the success and
//! closest approach against the offset of the partner's place.

use super::*;
use crate::demo::places::{PlacesResults, Showcase, BAR, DEMO_RADIUS, OFFSETS};
use crate::demo::trials::{succeeded, wilson};
use robot_sim::Speed;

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
    let mut panels = demo_panels(r)?.to_vec();
    for (s, letter) in r.shows.iter().zip(["C", "D", "E", "F"]) {
        panels.extend(show_panel(r, s, letter)?);
    }
    Ok(panels)
}

/// Panels A and B: the demonstrations and the TP model's Gaussians, in
/// the base frame and seen from each partner's.
fn demo_panels(r: &PlacesResults) -> Result<[Panel; 2], CliError> {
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
    Ok([base, local])
}

/// Panel `letter` (C-F): the showcase `s`, every model's approach with
/// the TP model's Gaussians for the partner's frame; `None` without runs.
fn show_panel(r: &PlacesResults, s: &Showcase, letter: &str) -> Result<Option<Panel>, CliError> {
    let model = &r.exp.tp.model;
    let approach_states = r.exp.tp_grasp_state + 1;
    let Some(first) = s.runs.first() else {
        return Ok(None);
    };
    let verdicts: Vec<String> = s
        .runs
        .iter()
        .map(|run| {
            format!(
                "{} {}",
                ["TP", "follow", "base"][run.model.min(2)],
                if succeeded(&run.outcome) {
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
    Ok(Some(p))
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
