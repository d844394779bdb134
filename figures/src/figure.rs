//! Plain-data figures (panels of lines, points, ellipses, bars and markers)
//! and their rendering to PNG.

use crate::{ellipse_points, FigureError, Rgb};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// The bundled font (DejaVu Sans, Bitstream Vera licence, `fonts/`).
static FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";
static REGISTER: Once = Once::new();

/// Horizontal and vertical ranges of a panel.
type Ranges = ((f64, f64), (f64, f64));

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A solid line.
    Line,
    /// A dashed line.
    Dashed,
    /// Filled dots, no line.
    Dots,
}

/// A line or a scatter of points.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry; none for unlabelled lines.
    pub label: Option<String>,
    /// `(x, y)` points.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: Rgb,
    /// Line width or dot radius (pixels).
    pub width: u32,
    /// Line, dashes or dots.
    pub style: Style,
}

impl Series {
    /// A solid line of width 2 without a legend entry.
    pub fn line(points: Vec<(f64, f64)>, color: Rgb) -> Self {
        Series {
            label: None,
            points,
            color,
            width: 2,
            style: Style::Line,
        }
    }

    /// The same series with a legend entry.
    pub fn labelled(mut self, label: impl Into<String>) -> Self {
        self.label = Some(label.into());
        self
    }

    /// The same series drawn as `style` with width `width`.
    pub fn styled(mut self, style: Style, width: u32) -> Self {
        self.style = style;
        self.width = width;
        self
    }
}

/// A Gaussian drawn as its iso-contour of `n_sd` standard deviations,
/// lightly filled.
#[derive(Debug, Clone, PartialEq)]
pub struct Ellipse {
    /// Mean.
    pub center: [f64; 2],
    /// 2x2 covariance.
    pub cov: [[f64; 2]; 2],
    /// Contour in standard deviations (the paper draws 1).
    pub n_sd: f64,
    /// Colour.
    pub color: Rgb,
    /// Legend entry.
    pub label: Option<String>,
}

/// A bar from 0 to `height` over `[x0, x1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Bar {
    /// Left edge.
    pub x0: f64,
    /// Right edge.
    pub x1: f64,
    /// Height.
    pub height: f64,
    /// Colour.
    pub color: Rgb,
}

/// A vertical marker line across the panel, with a short text.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Where.
    pub x: f64,
    /// Text drawn beside the line's top.
    pub text: String,
    /// Colour.
    pub color: Rgb,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legend {
    /// Top right corner.
    UpperRight,
    /// Top left corner.
    UpperLeft,
    /// Bottom right corner.
    LowerRight,
    /// Bottom left corner.
    LowerLeft,
    /// No legend.
    Hidden,
}

/// One chart: axes with units, a title, and what is drawn on them.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Title above the chart.
    pub title: String,
    /// Horizontal axis label, with units.
    pub x_label: String,
    /// Vertical axis label, with units.
    pub y_label: String,
    /// Lines and dots.
    pub series: Vec<Series>,
    /// Gaussian contours.
    pub ellipses: Vec<Ellipse>,
    /// Bars.
    pub bars: Vec<Bar>,
    /// Vertical markers.
    pub markers: Vec<Marker>,
    /// Fixed horizontal range; from the data when `None`.
    pub x_range: Option<(f64, f64)>,
    /// Fixed vertical range; from the data when `None`.
    pub y_range: Option<(f64, f64)>,
    /// Names for the integer x positions 0, 1, ... (bar charts).
    pub categories: Vec<String>,
    /// Legend position.
    pub legend: Legend,
}

impl Panel {
    /// An empty panel with a title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            ellipses: Vec::new(),
            bars: Vec::new(),
            markers: Vec::new(),
            x_range: None,
            y_range: None,
            categories: Vec::new(),
            legend: Legend::UpperRight,
        }
    }

    /// The data range over everything drawn, padded by 4 %.
    fn ranges(&self) -> Result<Ranges, FigureError> {
        let mut xs: Vec<f64> = Vec::new();
        let mut ys: Vec<f64> = Vec::new();
        for s in &self.series {
            for &(x, y) in &s.points {
                if !x.is_finite() || !y.is_finite() {
                    return Err(FigureError::NotFinite(format!(
                        "panel '{}', series {}",
                        self.title,
                        s.label.as_deref().unwrap_or("(unlabelled)")
                    )));
                }
                xs.push(x);
                ys.push(y);
            }
        }
        for e in &self.ellipses {
            for (x, y) in ellipse_points(e.center, e.cov, e.n_sd, 16)? {
                xs.push(x);
                ys.push(y);
            }
        }
        for b in &self.bars {
            if ![b.x0, b.x1, b.height].iter().all(|v| v.is_finite()) {
                return Err(FigureError::NotFinite(format!(
                    "panel '{}', bar",
                    self.title
                )));
            }
            xs.extend([b.x0, b.x1]);
            ys.extend([0.0, b.height]);
        }
        for m in &self.markers {
            if !m.x.is_finite() {
                return Err(FigureError::NotFinite(format!(
                    "panel '{}', marker",
                    self.title
                )));
            }
            xs.push(m.x);
        }
        if xs.is_empty() && (self.x_range.is_none() || self.y_range.is_none()) {
            return Err(FigureError::Empty(format!("panel '{}'", self.title)));
        }
        let span = |v: &[f64], fixed: Option<(f64, f64)>| -> Result<(f64, f64), FigureError> {
            if let Some((a, b)) = fixed {
                if !(a.is_finite() && b.is_finite() && a < b) {
                    return Err(FigureError::OutOfRange {
                        what: format!("panel '{}' range", self.title),
                        value: b - a,
                        range: "finite, lower < upper",
                    });
                }
                return Ok((a, b));
            }
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let pad = if hi > lo { 0.04 * (hi - lo) } else { 1.0 };
            Ok((lo - pad, hi + pad))
        };
        Ok((span(&xs, self.x_range)?, span(&ys, self.y_range)?))
    }
}

/// A titled grid of panels.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title across the top.
    pub title: String,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
    /// Size of one panel (pixels).
    pub panel_size: (u32, u32),
}

impl Figure {
    /// A figure of `panels` in `columns` columns of 640 x 420 pixels each.
    pub fn new(title: impl Into<String>, panels: Vec<Panel>, columns: usize) -> Self {
        Figure {
            title: title.into(),
            panels,
            columns,
            panel_size: (640, 420),
        }
    }

    /// Renders the figure as a PNG at `path`.
    ///
    /// # Errors
    /// No panel, a panel without data, a non-finite number, a bad
    /// covariance, sizes out of range, or a failure to write the file.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<(), FigureError> {
        let path = path.as_ref();
        if self.panels.is_empty() {
            return Err(FigureError::Empty(format!("figure '{}'", self.title)));
        }
        if !(1..=8).contains(&self.columns) {
            return Err(FigureError::OutOfRange {
                what: "columns".into(),
                value: self.columns as f64,
                range: "[1, 8]",
            });
        }
        let (w, h) = self.panel_size;
        for v in [w, h] {
            if !(100..=4000).contains(&v) {
                return Err(FigureError::OutOfRange {
                    what: "panel size".into(),
                    value: f64::from(v),
                    range: "[100, 4000] pixels",
                });
            }
        }
        // Check every panel before drawing anything.
        let ranges = self
            .panels
            .iter()
            .map(Panel::ranges)
            .collect::<Result<Vec<_>, _>>()?;
        REGISTER.call_once(|| {
            // The bundled font is valid; a failure would show as text-less
            // figures, and the drawing below would then report an error.
            let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
        });
        let cols = self.columns.min(self.panels.len());
        let rows = self.panels.len().div_ceil(cols);
        let title_h = 44;
        let size = (w * cols as u32, h * rows as u32 + title_h);
        let render = |e: String| FigureError::Render {
            path: path.display().to_string(),
            message: e,
        };
        let root = BitMapBackend::new(path, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| render(e.to_string()))?;
        let (top, body) = root.split_vertically(title_h);
        top.draw_text(
            &self.title,
            &(FAMILY, 24).into_font().color(&BLACK),
            (12, 10),
        )
        .map_err(|e| render(e.to_string()))?;
        let areas = body.split_evenly((rows, cols));
        for ((panel, area), range) in self.panels.iter().zip(areas.iter()).zip(ranges) {
            draw_panel(panel, area, range).map_err(render)?;
        }
        root.present().map_err(|e| render(e.to_string()))?;
        Ok(())
    }
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// One panel in `area` over its ranges: the mesh, the bars and ellipses,
/// the series, the markers, then the legend where an item has a label.
fn draw_panel(
    panel: &Panel,
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    ((x0, x1), (y0, y1)): Ranges,
) -> Result<(), String> {
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FAMILY, 18))
        .margin(10)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(drawing)?;
    draw_mesh(&mut chart, panel, x1 - x0)?;
    let ellipse_labels = draw_shapes(&mut chart, panel)?;
    let series_labels = draw_series(&mut chart, panel)?;
    draw_markers(&mut chart, area, panel, (y0, y1))?;
    if (ellipse_labels || series_labels) && panel.legend != Legend::Hidden {
        let pos = match panel.legend {
            Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
            Legend::LowerRight => SeriesLabelPosition::LowerRight,
            Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
            _ => SeriesLabelPosition::UpperRight,
        };
        chart
            .configure_series_labels()
            .position(pos)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FAMILY, 13))
            .draw()
            .map_err(drawing)?;
    }
    Ok(())
}

/// A drawing error of plotters, as the text of a render error.
fn drawing<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    e.to_string()
}

/// A panel's chart: the cartesian plot of its ranges in its drawing area.
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The grid, the axes' labels and their ticks (one per category where the
/// panel has categories; `width` the x range's).
fn draw_mesh<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    panel: &Panel,
    width: f64,
) -> Result<(), String> {
    let cats = panel.categories.clone();
    let fmt_x = move |x: &f64| {
        if cats.is_empty() {
            tick(*x)
        } else {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < cats.len() {
                cats[i as usize].clone()
            } else {
                String::new()
            }
        }
    };
    let n_x = if panel.categories.is_empty() {
        8
    } else {
        // One tick per category: ticks land on the integers.
        (width.ceil() as usize + 1).max(2)
    };
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .x_labels(n_x)
        .y_labels(7)
        .x_label_formatter(&fmt_x)
        .y_label_formatter(&|y| tick(*y))
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(drawing)?;
    Ok(())
}

/// The bars, then the ellipses (filled, outlined); whether an ellipse has
/// a legend entry.
fn draw_shapes<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, panel: &Panel) -> Result<bool, String> {
    let mut legend = false;
    for b in &panel.bars {
        let c = rgb(b.color);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(b.x0, 0.0), (b.x1, b.height)],
                c.filled(),
            )))
            .map_err(drawing)?;
    }
    for e in &panel.ellipses {
        let pts = ellipse_points(e.center, e.cov, e.n_sd, 72).map_err(|e| e.to_string())?;
        let c = rgb(e.color);
        chart
            .draw_series(std::iter::once(Polygon::new(
                pts.clone(),
                c.mix(0.25).filled(),
            )))
            .map_err(drawing)?;
        let ann = chart
            .draw_series(std::iter::once(PathElement::new(pts, c.stroke_width(2))))
            .map_err(drawing)?;
        if let Some(l) = &e.label {
            legend = true;
            ann.label(l.as_str()).legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 16, y + 5)], c.mix(0.5).filled())
            });
        }
    }
    Ok(legend)
}

/// The lines, dashed lines and dots; whether one has a legend entry.
fn draw_series<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, panel: &Panel) -> Result<bool, String> {
    let mut legend = false;
    for series in &panel.series {
        let c = rgb(series.color);
        let style = c.stroke_width(series.width);
        let pts = series.points.iter().copied();
        let ann = match series.style {
            Style::Line => chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(drawing)?,
            Style::Dashed => chart
                .draw_series(DashedLineSeries::new(pts, 8, 5, style))
                .map_err(drawing)?,
            Style::Dots => {
                let r = series.width.max(1);
                chart
                    .draw_series(pts.map(|p| Circle::new(p, r, c.filled())))
                    .map_err(drawing)?
            }
        };
        if let Some(l) = &series.label {
            legend = true;
            let dots = series.style == Style::Dots;
            ann.label(l.as_str()).legend(move |(x, y)| {
                let (line, r) = if dots {
                    (vec![(8, 0)], 4)
                } else {
                    (vec![(0, 0), (18, 0)], 0)
                };
                EmptyElement::at((x, y))
                    + PathElement::new(line, c.stroke_width(3))
                    + Circle::new((8, 0), r, c.filled())
            });
        }
    }
    Ok(legend)
}

/// The vertical markers over the y range, their texts one line apart.
fn draw_markers<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    panel: &Panel,
    (y0, y1): (f64, f64),
) -> Result<(), String> {
    for (n, m) in panel.markers.iter().enumerate() {
        let c = rgb(m.color);
        chart
            .draw_series(DashedLineSeries::new(
                [(m.x, y0), (m.x, y1)],
                6,
                4,
                c.stroke_width(2),
            ))
            .map_err(drawing)?;
        let top = chart.backend_coord(&(m.x, y1));
        area.draw_text(
            &m.text,
            &(FAMILY, 14).into_font().color(&c),
            // Successive markers' texts one line apart, so they never overlap.
            (
                top.0 + 4 - area.get_base_pixel().0,
                top.1 + 4 + 16 * n as i32 - area.get_base_pixel().1,
            ),
        )
        .map_err(drawing)?;
    }
    Ok(())
}

/// A tick label: short, without trailing zeros.
fn tick(v: f64) -> String {
    // Rounding noise around zero (e.g. -1.1e-16) is zero.
    let v = if v.abs() < 1e-9 { 0.0 } else { v };
    let a = v.abs();
    let s = if a == 0.0 || (0.01..1e4).contains(&a) {
        format!("{v:.3}")
    } else {
        format!("{v:.1e}")
    };
    if s.contains('.') && !s.contains('e') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state_color;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("figures-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    #[test]
    fn a_figure_renders_to_a_png() {
        let mut p = Panel::new("sine", "t (s)", "x (m)");
        p.series.push(
            Series::line(
                (0..50)
                    .map(|k| (k as f64 * 0.1, (k as f64 * 0.1).sin()))
                    .collect(),
                state_color(0),
            )
            .labelled("sin"),
        );
        p.ellipses.push(Ellipse {
            center: [2.0, 0.0],
            cov: [[0.2, 0.05], [0.05, 0.1]],
            n_sd: 1.0,
            color: state_color(1),
            label: Some("state 1".into()),
        });
        p.markers.push(Marker {
            x: 3.0,
            text: "d1max".into(),
            color: state_color(3),
        });
        let mut bars = Panel::new("bars", "condition", "rate");
        bars.categories = vec!["a".into(), "b".into()];
        bars.bars.push(Bar {
            x0: -0.3,
            x1: 0.3,
            height: 0.5,
            color: state_color(2),
        });
        bars.bars.push(Bar {
            x0: 0.7,
            x1: 1.3,
            height: 1.0,
            color: state_color(2),
        });
        let path = scratch("f.png");
        Figure::new("test", vec![p, bars], 2)
            .save_png(&path)
            .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 5000);
    }

    #[test]
    fn bad_figures_are_refused() {
        let path = scratch("bad.png");
        assert!(Figure::new("empty", vec![], 1).save_png(&path).is_err());
        let p = Panel::new("nothing", "x", "y");
        assert!(Figure::new("f", vec![p], 1).save_png(&path).is_err());
        let mut p = Panel::new("nan", "x", "y");
        p.series
            .push(Series::line(vec![(0.0, f64::NAN)], state_color(0)));
        assert!(matches!(
            Figure::new("f", vec![p], 1).save_png(&path),
            Err(FigureError::NotFinite(_))
        ));
    }

    #[test]
    fn ticks_are_short() {
        assert_eq!(tick(0.5), "0.5");
        assert_eq!(tick(2.0), "2");
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(-1.1e-16), "0");
        assert_eq!(tick(-1.25), "-1.25");
    }
}
