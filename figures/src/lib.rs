//! PNG figures of the paper's panels (Rozo et al. 2016, Fig. 2-7) from plain
//! data: lines, dots, Gaussian 1-SD ellipses, bars and vertical markers on
//! titled axes. Rendered with plotters and a bundled font (DejaVu Sans,
//! `fonts/`), so a figure renders on a machine without system fonts.
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.
//!
//! ```
//! use figures::{state_color, Ellipse, Figure, Panel, Series};
//! let mut p = Panel::new("state 1 over a demonstration", "q7 (rad)", "dq7 (rad/s)");
//! p.series.push(Series::line(vec![(0.0, 0.0), (1.0, 0.5), (2.0, 0.0)], state_color(7)));
//! p.ellipses.push(Ellipse {
//!     center: [1.0, 0.4],
//!     cov: [[0.1, 0.02], [0.02, 0.05]],
//!     n_sd: 1.0,
//!     color: state_color(0),
//!     label: Some("state 1".into()),
//! });
//! let path = std::env::temp_dir().join("figures_doctest.png");
//! Figure::new("Fig. 2A", vec![p], 1).save_png(&path)?;
//! # Ok::<(), figures::FigureError>(())
//! ```

mod color;
mod ellipse;
mod error;
mod figure;

pub use color::{grey, lighten, state_color, Rgb};
pub use ellipse::ellipse_points;
pub use error::FigureError;
pub use figure::{Bar, Ellipse, Figure, Legend, Marker, Panel, Series, Style};
