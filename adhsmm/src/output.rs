//! CSV on standard output: header first, numbers at full precision.

use csv_table::{push_number, push_row};
use std::fmt::Write as _;
use std::io::Write;

/// One output cell: an integer (step, state), a whole number held as an
/// `f64` (dmax, printed with all its digits) or a number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cell {
    Int(u64),
    Whole(f64),
    Num(f64),
}

/// A CSV writer over any `Write` (standard output in the binary).
pub struct Csv<'a> {
    w: Box<dyn Write + 'a>,
    line: String,
}

impl<'a> Csv<'a> {
    pub fn new(w: impl Write + 'a) -> Self {
        Csv {
            w: Box::new(std::io::BufWriter::new(w)),
            line: String::new(),
        }
    }

    pub fn header(&mut self, names: impl IntoIterator<Item = String>) -> std::io::Result<()> {
        let names: Vec<String> = names.into_iter().collect();
        writeln!(self.w, "{}", names.join(","))
    }

    pub fn row(&mut self, values: &[f64]) -> std::io::Result<()> {
        self.line.clear();
        push_row(&mut self.line, values);
        self.w.write_all(self.line.as_bytes())
    }

    /// Rows `0..n`, the values of row `t` put by `row(t, values)`: the
    /// lines [`Csv::row`] writes ([`csv_table::write_rows`]).
    pub fn rows(&mut self, n: usize, row: impl Fn(usize, &mut Vec<f64>)) -> std::io::Result<()> {
        csv_table::write_rows(&mut *self.w, n, row)
    }

    /// One line: the integer `lead` (printed without a decimal point,
    /// conventions section 8), then `values` as [`Csv::row`] writes them.
    pub fn row_after(&mut self, lead: u64, values: &[f64]) -> std::io::Result<()> {
        self.line.clear();
        // Writing to a String cannot fail.
        let _ = write!(self.line, "{lead},");
        push_row(&mut self.line, values);
        self.w.write_all(self.line.as_bytes())
    }

    pub fn row_mixed(&mut self, cells: &[Cell]) -> std::io::Result<()> {
        self.line.clear();
        for (i, c) in cells.iter().enumerate() {
            if i > 0 {
                self.line.push(',');
            }
            match c {
                // Writing to a String cannot fail.
                Cell::Int(v) => {
                    let _ = write!(self.line, "{v}");
                }
                Cell::Whole(x) => {
                    let _ = write!(self.line, "{x:.0}");
                }
                Cell::Num(x) => push_number(&mut self.line, *x),
            }
        }
        self.line.push('\n');
        self.w.write_all(self.line.as_bytes())
    }

    /// Plain text (the demo's report).
    pub fn text(&mut self, text: &str) -> std::io::Result<()> {
        self.w.write_all(text.as_bytes())
    }

    pub fn finish(mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}
