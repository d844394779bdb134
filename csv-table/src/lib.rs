//! The CSV files of conventions section 7: comma separated, one header row, then
//! one row per time step, numbers only. The one CSV reader and writer of the
//! workspace (observations, inputs, states, demonstrations).
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.

use std::io::Write;
use std::path::Path;
use thiserror::Error;

#[cfg(test)]
mod fuzz;
pub mod limits;

/// A path as messages name it: its text, with each byte that is not UTF-8
/// escaped as `\xNN` (where `Path::display` would print U+FFFD and lose it).
pub fn path_name(path: &Path) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let mut out = String::new();
        for chunk in path.as_os_str().as_bytes().utf8_chunks() {
            out.push_str(chunk.valid());
            for b in chunk.invalid() {
                out.push_str(&format!("\\x{b:02X}"));
            }
        }
        out
    }
    #[cfg(not(unix))]
    {
        path.display().to_string()
    }
}

/// Errors of reading, parsing and writing CSV tables.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum CsvError {
    /// Reading or writing a file failed.
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },
    /// A CSV file is malformed; `line` is 1-based, as an editor shows it.
    #[error("{source_name} line {line}: {reason}")]
    Csv {
        source_name: String,
        line: usize,
        reason: String,
    },
    /// A run or a file would need more memory than the budget allows.
    #[error("{what} needs about {needed_mib} MiB, over the memory budget of {budget_mib} MiB")]
    Budget {
        what: String,
        needed_mib: u64,
        budget_mib: u64,
    },
    /// A CSV file as a whole is unusable (no header, no rows...).
    #[error("{source_name}: {reason}")]
    CsvFile { source_name: String, reason: String },
}

/// A CSV table of numbers: the header's column names and the rows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Column names, in order.
    pub header: Vec<String>,
    /// One row per time step; every row has `header.len()` finite numbers.
    pub rows: Vec<Vec<f64>>,
}

/// Formats a number with full precision (the shortest text that reads back
/// to the same `f64`).
pub fn format_number(x: f64) -> String {
    let mut s = String::new();
    push_number(&mut s, x);
    s
}

/// Appends [`format_number`]'s text to `line`, without allocating beyond
/// `line`'s growth (the writers reuse one line buffer): exactly the bytes
/// of `format!("{x:?}")` (conventions section 8), laid out by
/// `debug_layout` from the shortest round-trip digits of `zmij`.
pub fn push_number(line: &mut String, x: f64) {
    let abs = x.abs();
    // zmij's fixed notation (decimal exponents -5..=15) is `{:?}`'s over
    // 1e-4 <= |x| < 1e16; only a possible tie needs a second look.
    if (1e-4..1e16).contains(&abs) && !may_tie(x) {
        line.push_str(zmij::Buffer::new().format_finite(x));
        return;
    }
    if x == 0.0 {
        line.push_str(if x.is_sign_negative() { "-0.0" } else { "0.0" });
        return;
    }
    // 1e-5 <= |x| < 1e-4: zmij's `0.0000d1d2..dn` is `{:?}`'s `d1.d2..dne-5`.
    if (1e-5..1e-4).contains(&abs) && !may_tie(x) {
        let mut zb = zmij::Buffer::new();
        let text = zb.format_finite(x);
        let unsigned = text.strip_prefix('-').unwrap_or(text);
        if let Some(digits) = unsigned.strip_prefix("0.0000") {
            if let (Some(lead), Some(rest)) = (digits.get(..1), digits.get(1..)) {
                if lead != "0" {
                    if x < 0.0 {
                        line.push('-');
                    }
                    line.push_str(lead);
                    if !rest.is_empty() {
                        line.push('.');
                        line.push_str(rest);
                    }
                    line.push_str("e-5");
                    return;
                }
            }
        }
    }
    // zmij's exponent notation (`1.5e-07`, `1e+16`) is `{:?}`'s but for the
    // exponent's sign and leading zeros.
    if abs.is_finite() && !may_tie(x) {
        let mut zb = zmij::Buffer::new();
        let text = zb.format_finite(x);
        // The exponent is the last few bytes: searched from the end.
        if let Some(p) = text.bytes().rposition(|b| b == b'e') {
            line.push_str(&text[..p]);
            line.push('e');
            let mut at = p + 1;
            match text.as_bytes().get(at) {
                Some(b'-') => {
                    line.push('-');
                    at += 1;
                }
                Some(b'+') => at += 1,
                _ => {}
            }
            while text.as_bytes().get(at) == Some(&b'0') {
                at += 1;
            }
            line.push_str(if at == text.len() { "0" } else { &text[at..] });
            return;
        }
    }
    let mut buf = [0u8; NUMBER_BYTES];
    let n = debug_layout(x, &mut buf);
    // ASCII only: the check cannot fail.
    if let Ok(text) = std::str::from_utf8(&buf[..n]) {
        line.push_str(text);
    }
}

/// `|x| = m 2^e` with `m` odd (`m = 0` for 0 and non-finite numbers).
fn odd_mantissa(x: f64) -> (u64, i32) {
    let bits = x.to_bits();
    let (exp, frac) = ((bits >> 52) & 0x7ff, bits & ((1 << 52) - 1));
    let (m, e) = match exp {
        0 => (frac, -1074i32),
        0x7ff => (0, 0),
        _ => (frac | (1 << 52), exp as i32 - 1075),
    };
    if m == 0 {
        return (0, 0);
    }
    let tz = m.trailing_zeros();
    (m >> tz, e + tz as i32)
}

/// Whether [`is_midpoint_above`] can hold for some digits: a midpoint
/// `N 10^p` (`N < 10^19` odd) equals `m 2^e` only for `e = p` in -27..=23
/// (`5^-p <= N`, resp. `5^p <= m < 2^53`).
fn may_tie(x: f64) -> bool {
    let (m, e) = odd_mantissa(x);
    m != 0 && (-27..=23).contains(&e)
}

/// Longest text [`debug_layout`] writes: sign, 17 digits, a point and
/// 16 leading zeros (`-0.0000` .. at 1e-4), or an exponent.
const NUMBER_BYTES: usize = 48;

/// Whether `|x|` is exactly `0.d1..dn5 * 10^k`, the midpoint between the
/// `n`-digit decimals `0.d1..dn * 10^k` and the next one up.
fn is_midpoint_above(x: f64, digits: &[u8], k: i32) -> bool {
    let (m, e) = odd_mantissa(x);
    if m == 0 || digits.len() > 18 {
        return false;
    }
    // The midpoint N 10^p, N = 10 D + 5 odd: equal to m 2^e only if e = p
    // and m = N 5^p (p >= 0), N = m 5^-p (p < 0).
    let p = k - digits.len() as i32 - 1;
    if e != p {
        return false;
    }
    let n = digits
        .iter()
        .fold(0u128, |a, &c| a * 10 + u128::from(c - b'0'))
        * 10
        + 5;
    let pow5 = |q: u32| 5u128.checked_pow(q);
    if p >= 0 {
        pow5(p as u32)
            .and_then(|f| f.checked_mul(n))
            .is_some_and(|v| v == u128::from(m))
    } else {
        pow5(p.unsigned_abs())
            .and_then(|f| f.checked_mul(u128::from(m)))
            .is_some_and(|v| v == n)
    }
}

/// Writes `x` as Rust's `{:?}` does into `out`, returning the length:
/// shortest round-trip digits (the same as core's, which are the unique
/// shortest, closest to `x`), decimal notation for `1e-4 <= |x| < 1e16`
/// and for 0 (`-0.0`, `1.0`, `0.0001`, `1234.5`), else `d.ddde-7` /
/// `1e16` (no `+`, no leading zeros in the exponent); `NaN`, `inf`, `-inf`.
fn debug_layout(x: f64, out: &mut [u8; NUMBER_BYTES]) -> usize {
    let special: &[u8] = if x.is_nan() {
        b"NaN"
    } else if x == f64::INFINITY {
        b"inf"
    } else if x == f64::NEG_INFINITY {
        b"-inf"
    } else if x == 0.0 {
        if x.is_sign_negative() {
            b"-0.0"
        } else {
            b"0.0"
        }
    } else {
        b""
    };
    if !special.is_empty() {
        out[..special.len()].copy_from_slice(special);
        return special.len();
    }
    // The digits and decimal exponent of zmij's text, whatever its layout:
    // x = 0.d1 d2 .. dn * 10^k.
    let mut zb = zmij::Buffer::new();
    let text = zb.format_finite(x).as_bytes();
    let mut digits = [0u8; 20];
    let (mut n, mut k, mut seen_point) = (0usize, 0i32, false);
    let mut rest = text;
    while let Some((&c, tail)) = rest.split_first() {
        match c {
            b'0'..=b'9' => {
                if n == 0 && c == b'0' {
                    // A leading zero: only shifts the point when after it.
                    if seen_point {
                        k -= 1;
                    }
                } else if n < digits.len() {
                    digits[n] = c;
                    n += 1;
                    if !seen_point {
                        k += 1;
                    }
                }
            }
            b'.' => seen_point = true,
            b'e' | b'E' => {
                rest = tail;
                break;
            }
            _ => {}
        }
        rest = tail;
    }
    let (neg_exp, exp_digits) = match rest.split_first() {
        Some((b'-', t)) => (true, t),
        Some((b'+', t)) => (false, t),
        _ => (false, rest),
    };
    let e10 = exp_digits
        .iter()
        .fold(0i32, |a, &c| a * 10 + i32::from(c - b'0'));
    k += if neg_exp { -e10 } else { e10 };
    // Trailing zeros are not significant (e.g. "100.0").
    while n > 1 && digits[n - 1] == b'0' {
        n -= 1;
    }
    // An exact tie between two shortest candidates: zmij keeps the lower
    // digits, core the upper ones (1000000000000000.25 prints as ...0.3).
    if is_midpoint_above(x, &digits[..n], k) {
        let mut i = n;
        loop {
            if i == 0 {
                // All nines: 10^n, one digit more before the point.
                digits[0] = b'1';
                n = 1;
                k += 1;
                break;
            }
            i -= 1;
            if digits[i] == b'9' {
                digits[i] = b'0';
            } else {
                digits[i] += 1;
                n = i + 1;
                break;
            }
        }
    }
    let digits = &digits[..n];
    let mut len = 0;
    let mut put = |bytes: &[u8]| {
        out[len..len + bytes.len()].copy_from_slice(bytes);
        len += bytes.len();
    };
    if x < 0.0 {
        put(b"-");
    }
    let abs = x.abs();
    if (1e-4..1e16).contains(&abs) {
        let nd = n as i32;
        if k <= 0 {
            put(b"0.");
            for _ in 0..-k {
                put(b"0");
            }
            put(digits);
        } else if k < nd {
            put(&digits[..k as usize]);
            put(b".");
            put(&digits[k as usize..]);
        } else {
            put(digits);
            for _ in 0..k - nd {
                put(b"0");
            }
            put(b".0");
        }
    } else {
        put(&digits[..1]);
        if n > 1 {
            put(b".");
            put(&digits[1..]);
        }
        put(b"e");
        let e = k - 1;
        if e < 0 {
            put(b"-");
        }
        let mut eb = [0u8; 4];
        let mut m = e.unsigned_abs();
        let mut i = eb.len();
        loop {
            i -= 1;
            eb[i] = b'0' + (m % 10) as u8;
            m /= 10;
            if m == 0 {
                break;
            }
        }
        put(&eb[i..]);
    }
    len
}

impl Table {
    /// A table with the given column names and no rows.
    pub fn with_header<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        Table {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Parses CSV text; `source_name` names it in errors
    /// (`obs.csv line 17: expected 4 columns, found 3`).
    ///
    /// Blank lines are accepted only at the end. A file with a header and no
    /// rows is an empty table.
    ///
    /// # Errors
    /// [`CsvError::Csv`] naming the line, [`CsvError::CsvFile`] for a
    /// file without header or rows that do not fit in memory.
    pub fn parse(text: &str, source_name: &str) -> Result<Self, CsvError> {
        Self::parse_within(text, source_name, u64::MAX)
    }

    /// [`Self::parse`], refused before the rows are allocated when the text
    /// and the rows it becomes ([`limits::table_bytes`]) would take more
    /// than `budget` bytes.
    ///
    /// # Errors
    /// Those of [`Self::parse`], and [`CsvError::Budget`].
    pub fn parse_within(text: &str, source_name: &str, budget: u64) -> Result<Self, CsvError> {
        let head = Head::parse(text, source_name, budget)?;
        let (width, nb_lines) = (head.header.len(), head.nb_lines);
        let rows = parse_rows(
            head.body,
            head.body_newlines + 1,
            width,
            nb_lines,
            source_name,
        )?;
        Ok(Table {
            header: head.header,
            rows,
        })
    }

    /// Reads and parses a CSV file; errors name the file.
    ///
    /// # Errors
    /// [`CsvError::Io`], or those of [`Self::parse`].
    pub fn read(path: impl AsRef<Path>) -> Result<Self, CsvError> {
        Self::read_within(path, u64::MAX)
    }

    /// [`Self::read`] within `budget` bytes ([`Self::parse_within`]).
    ///
    /// # Errors
    /// Those of [`Self::read`], and [`CsvError::Budget`].
    pub fn read_within(path: impl AsRef<Path>, budget: u64) -> Result<Self, CsvError> {
        let (text, name) = read_named(path.as_ref())?;
        Self::parse_within(&text, &name, budget)
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.header.len()
    }

    /// The values of column `name`, if there is one.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.column_index(name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// Index of the column named `name`.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// Appends a row.
    ///
    /// # Errors
    /// [`CsvError::CsvFile`] when its length is not the header's or a value
    /// is not finite.
    pub fn push(&mut self, row: Vec<f64>) -> Result<(), CsvError> {
        if row.len() != self.width() {
            return Err(CsvError::CsvFile {
                source_name: "table".into(),
                reason: format!(
                    "row {}: expected {} values, found {}",
                    self.rows.len(),
                    self.width(),
                    row.len()
                ),
            });
        }
        if row.iter().any(|x| !x.is_finite()) {
            return Err(CsvError::CsvFile {
                source_name: "table".into(),
                reason: format!("row {}: a value is not finite", self.rows.len()),
            });
        }
        self.rows.push(row);
        Ok(())
    }

    /// Writes the table as CSV, numbers at full precision.
    ///
    /// # Errors
    /// The writer's I/O error.
    pub fn write_to<W: Write>(&self, w: W) -> std::io::Result<()> {
        write(w, &self.header, &self.rows)
    }

    /// Writes the table to a file.
    ///
    /// # Errors
    /// [`CsvError::Io`] naming the file.
    pub fn write_file(&self, path: impl AsRef<Path>) -> Result<(), CsvError> {
        let path = path.as_ref();
        let io = |e: std::io::Error| CsvError::Io {
            path: path_name(path),
            reason: e.to_string(),
        };
        let file = std::fs::File::create(path).map_err(io)?;
        let mut w = std::io::BufWriter::new(file);
        self.write_to(&mut w).map_err(io)?;
        w.flush().map_err(io)
    }
}

/// Writes a CSV: the header row, then the rows, numbers at full precision
/// ([`format_number`]). The one CSV writer of the workspace.
///
/// # Errors
/// The writer's I/O error.
pub fn write<W: Write, S: AsRef<str>, R: AsRef<[f64]>>(
    mut w: W,
    header: &[S],
    rows: &[R],
) -> std::io::Result<()> {
    let mut line = String::new();
    for (i, h) in header.iter().enumerate() {
        if i > 0 {
            line.push(',');
        }
        line.push_str(h.as_ref());
    }
    line.push('\n');
    w.write_all(line.as_bytes())?;
    write_rows(&mut w, rows.len(), |t, values| {
        values.extend_from_slice(rows[t].as_ref())
    })?;
    w.flush()
}

/// Appends one CSV line of `values` ([`push_number`]'s text, comma
/// separated, then a newline) to `line`.
pub fn push_row(line: &mut String, values: &[f64]) {
    for (i, x) in values.iter().enumerate() {
        if i > 0 {
            line.push(',');
        }
        push_number(line, *x);
    }
    line.push('\n');
}

/// Rows [`write_rows`] formats into one buffer before writing it.
const WRITE_BLOCK_ROWS: usize = 4096;

/// Writes rows `0..n` as CSV lines ([`push_row`]), the values of row `t`
/// put by `row(t, values)` into an empty buffer, `WRITE_BLOCK_ROWS` rows
/// to a write.
///
/// # Errors
/// The writer's I/O error.
pub fn write_rows<W: Write + ?Sized>(
    w: &mut W,
    n: usize,
    row: impl Fn(usize, &mut Vec<f64>),
) -> std::io::Result<()> {
    let (mut text, mut values) = (String::new(), Vec::new());
    for block in (0..n).step_by(WRITE_BLOCK_ROWS) {
        text.clear();
        for t in block..(block + WRITE_BLOCK_ROWS).min(n) {
            values.clear();
            row(t, &mut values);
            push_row(&mut text, &values);
        }
        w.write_all(text.as_bytes())?;
    }
    Ok(())
}

/// What precedes the rows of a CSV text: its header, checked, and the
/// body's extent, checked against a memory budget.
pub(crate) struct Head<'t> {
    pub(crate) header: Vec<String>,
    /// The text after the header line.
    pub(crate) body: &'t str,
    /// Newlines in the body.
    pub(crate) body_newlines: usize,
    /// Lines of the whole text, the header's among them.
    pub(crate) nb_lines: u64,
}

impl<'t> Head<'t> {
    pub(crate) fn parse(text: &'t str, source_name: &str, budget: u64) -> Result<Self, CsvError> {
        if text.is_empty() {
            return Err(CsvError::CsvFile {
                source_name: source_name.into(),
                reason: "empty file, expected a header row".into(),
            });
        }
        // The header line as `lines` reads it: a `\r` dropped only before
        // a newline.
        let (header_line, body, header_ended) = match text.find('\n') {
            Some(p) => {
                let line = &text[..p];
                (
                    line.strip_suffix('\r').unwrap_or(line),
                    &text[p + 1..],
                    true,
                )
            }
            None => (text, "", false),
        };
        let header: Vec<String> = split(header_line).map(|s| s.to_string()).collect();
        if header.iter().any(|h| h.is_empty()) && !(header.len() == 1 && header[0].is_empty()) {
            return Err(CsvError::Csv {
                source_name: source_name.into(),
                line: 1,
                reason: "empty column name in the header".into(),
            });
        }
        let header = if header.len() == 1 && header[0].is_empty() {
            Vec::new()
        } else {
            header
        };
        if !header.is_empty() && header.iter().all(|h| h.parse::<f64>().is_ok()) {
            return Err(CsvError::Csv {
                source_name: source_name.into(),
                line: 1,
                reason: "the header is all numbers: the first row must name the columns".into(),
            });
        }
        // The text and the rows it becomes: refused before the rows are
        // allocated past the budget.
        let newlines = count_newlines(text.as_bytes());
        let nb_lines = newlines as u64 + u64::from(!text.ends_with('\n'));
        let bytes =
            (text.len() as u64).saturating_add(crate::limits::table_bytes(nb_lines, header.len()));
        crate::limits::check_within(&format!("{source_name} ({nb_lines} lines)"), bytes, budget)?;
        Ok(Head {
            header,
            body,
            body_newlines: newlines - usize::from(header_ended),
            nb_lines,
        })
    }
}

/// A file's text, in one bounded read (its fields are parsed in place), and
/// its name for errors.
pub(crate) fn read_named(path: &Path) -> Result<(String, String), CsvError> {
    let name = path_name(path);
    match limits::read_text(path) {
        Ok(text) => Ok((text, name)),
        Err(reason) => Err(CsvError::Io { path: name, reason }),
    }
}

/// The number of `\n` bytes, counted in runs of 255 bytes by byte-wide
/// counters (which cannot overflow there, and which the compiler vectorises).
pub(crate) fn count_newlines(bytes: &[u8]) -> usize {
    bytes
        .chunks(255)
        .map(|run| run.iter().fold(0u8, |n, &b| n + u8::from(b == b'\n')) as usize)
        .sum()
}

/// Parses the rows of `body` (the text after the header, at most
/// `capacity` lines; the file has `of` lines), each of `width` finite
/// numbers. Blank lines are accepted only at the end.
fn parse_rows(
    body: &str,
    capacity: usize,
    width: usize,
    of: u64,
    source_name: &str,
) -> Result<Vec<Vec<f64>>, CsvError> {
    let mut rows = Vec::new();
    reserve_rows(&mut rows, capacity, of, source_name)?;
    let mut blank_at: Option<usize> = None;
    for (i, line) in lines(body).enumerate() {
        let line_no = 2 + i;
        if line.trim().is_empty() {
            blank_at.get_or_insert(line_no);
            continue;
        }
        if let Some(b) = blank_at {
            return Err(blank_before_end(source_name, b));
        }
        let mut row = Vec::new();
        if row.try_reserve_exact(width).is_err() {
            // The rows go first: the message needs memory too.
            drop(rows);
            return Err(CsvError::CsvFile {
                source_name: source_name.into(),
                reason: format!("out of memory at line {line_no} of {of}"),
            });
        }
        for (c, field) in split(line).enumerate() {
            let value: f64 = field.parse().map_err(|_| CsvError::Csv {
                source_name: source_name.into(),
                line: line_no,
                reason: format!("column {}: {field:?} is not a number", c + 1),
            })?;
            if !value.is_finite() {
                return Err(CsvError::Csv {
                    source_name: source_name.into(),
                    line: line_no,
                    reason: format!("column {}: {field:?} is not a finite number", c + 1),
                });
            }
            row.push(value);
        }
        if row.len() != width {
            return Err(CsvError::Csv {
                source_name: source_name.into(),
                line: line_no,
                reason: format!("expected {} columns, found {}", width, row.len()),
            });
        }
        rows.push(row);
    }
    Ok(rows)
}

/// Room for `more` rows in `rows` (a file of `of` rows), or an error.
fn reserve_rows(
    rows: &mut Vec<Vec<f64>>,
    more: usize,
    of: u64,
    source_name: &str,
) -> Result<(), CsvError> {
    rows.try_reserve_exact(more).map_err(|_| CsvError::CsvFile {
        source_name: source_name.into(),
        reason: format!("{of} lines do not fit in memory"),
    })
}

fn blank_before_end(source_name: &str, line: usize) -> CsvError {
    CsvError::Csv {
        source_name: source_name.into(),
        line,
        reason: "blank line before the end of the file".into(),
    }
}

/// `text.lines()`, by a byte scan (no searcher set up per line): split
/// after each `\n`, which is dropped with a `\r` just before it.
fn lines(text: &str) -> impl Iterator<Item = &str> {
    let mut rest = text;
    std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        let (line, next, ended) = match rest.bytes().position(|b| b == b'\n') {
            Some(p) => (&rest[..p], &rest[p + 1..], true),
            None => (rest, "", false),
        };
        rest = next;
        Some(match line.strip_suffix('\r') {
            Some(l) if ended => l,
            _ => line,
        })
    })
}

/// The fields of a line, trimmed: `line.split(',').map(str::trim)`, by a
/// byte scan (fields are short: no searcher set up per field) and with
/// `trim` skipped where a field starts and ends with a visible ASCII byte.
fn split(line: &str) -> impl Iterator<Item = &str> {
    let mut rest = Some(line);
    std::iter::from_fn(move || {
        let r = rest?;
        let (field, next) = match r.bytes().position(|b| b == b',') {
            Some(p) => (&r[..p], Some(&r[p + 1..])),
            None => (r, None),
        };
        rest = next;
        Some(match (field.as_bytes().first(), field.as_bytes().last()) {
            (Some(a), Some(b)) if a.is_ascii_graphic() && b.is_ascii_graphic() => field,
            _ => field.trim(),
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn lines_are_str_lines() {
        for text in [
            "",
            "\n",
            "a",
            "a\n",
            "a\r\nb",
            "a\r",
            "a\rb\n\r\n",
            "\n\nx\r\n",
            "é\nü\r",
        ] {
            let std: Vec<&str> = text.lines().collect();
            assert_eq!(lines(text).collect::<Vec<_>>(), std, "{text:?}");
        }
    }

    #[test]
    fn fields_split_and_trim_as_str_split() {
        for line in [
            "",
            ",",
            "a",
            " a ,b,, c\t",
            "1,2,3",
            ",x,",
            "\u{a0}y\u{a0},z",
            "é, ü",
        ] {
            let std: Vec<&str> = line.split(',').map(str::trim).collect();
            assert_eq!(split(line).collect::<Vec<_>>(), std, "{line:?}");
        }
    }

    #[test]
    fn parses_and_names_bad_lines() {
        let t = Table::parse("a,b\n1,2\n3.5,-4e-3\r\n\n", "x.csv").unwrap();
        assert_eq!(t.header, vec!["a", "b"]);
        assert_eq!(t.rows, vec![vec![1.0, 2.0], vec![3.5, -4e-3]]);
        let e = Table::parse("a,b\n1,2\n3\n", "obs.csv").unwrap_err();
        assert_eq!(e.to_string(), "obs.csv line 3: expected 2 columns, found 1");
        let e = Table::parse("a\n1\nx\n", "u.csv").unwrap_err();
        assert_eq!(
            e.to_string(),
            "u.csv line 3: column 1: \"x\" is not a number"
        );
        let e = Table::parse("a\nNaN\n", "u.csv").unwrap_err();
        assert!(e.to_string().contains("not a finite number"));
        assert!(Table::parse("", "e.csv").is_err());
        assert!(Table::parse("a\n1\n\n2\n", "b.csv")
            .unwrap_err()
            .to_string()
            .contains("line 3"));
        assert!(Table::parse("a,,b\n", "h.csv").is_err());
    }

    #[test]
    fn boundaries_are_laid_out_as_debug() {
        let mut cases = vec![
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            f64::from_bits(1),
            f64::from_bits((1 << 52) - 1),
            0.1,
            0.3,
            2.0 / 3.0,
            123456789012345680.0,
            9007199254740993.0,
        ];
        for b in [1e16f64, 1e-4, 1e-5, 1e15, 1e17, 1.0, 10.0] {
            for db in -3i64..=3 {
                let x = f64::from_bits(b.to_bits().wrapping_add_signed(db));
                cases.extend([x, -x]);
            }
        }
        for p in -325..=309 {
            let x: f64 = format!("1e{p}").parse().unwrap();
            cases.extend([x, -x, 3.0 * x, 0.5 * x]);
        }
        for i in 0..2000u64 {
            cases.extend([i as f64, (i as f64) * 1e12, (1u64 << 53) as f64 - i as f64]);
        }
        for x in cases {
            assert_eq!(
                format_number(x),
                format!("{x:?}"),
                "bits {:#x}",
                x.to_bits()
            );
        }
    }

    proptest! {
        #[test]
        fn rows_written_in_blocks_are_the_rows_line_by_line(
            rows in proptest::collection::vec(proptest::collection::vec(-1e30f64..1e30, 0..4), 0..9000),
        ) {
            let fill = |t: usize, v: &mut Vec<f64>| v.extend_from_slice(&rows[t]);
            let mut one = Vec::new();
            for r in &rows {
                let mut line = String::new();
                push_row(&mut line, r);
                one.extend_from_slice(line.as_bytes());
            }
            let mut many = Vec::new();
            write_rows(&mut many, rows.len(), fill).unwrap();
            prop_assert_eq!(String::from_utf8(many).unwrap(), String::from_utf8(one).unwrap());
        }

        #[test]
        fn write_then_parse_is_exact(rows in proptest::collection::vec(proptest::collection::vec(-1e300f64..1e300, 3), 0..20)) {
            let mut t = Table::with_header(["x0", "x1", "x2"]);
            for r in &rows { t.push(r.clone()).unwrap(); }
            let mut buf = Vec::new();
            t.write_to(&mut buf).unwrap();
            let back = Table::parse(std::str::from_utf8(&buf).unwrap(), "t").unwrap();
            prop_assert_eq!(back, t);
        }

        #[test]
        fn numbers_are_laid_out_as_debug(
            bits in any::<u64>(),
            small in 0u64..(1 << 52),
            int in -1e17f64..1e17,
            p in -330i32..310,
            m in (1u64 << 52)..(1 << 53),
            sh in -8i32..12,
            band in 1e-5f64..1e-4,
            band_bits in 0u64..(1 << 52),
        ) {
            // Random bit patterns, subnormals, integer-valued floats,
            // neighbours of powers of ten, 17-digit numbers with few
            // fraction bits (where two shortest candidates can tie), and
            // the decade 1e-5..1e-4 (fixed in zmij, an exponent in `{:?}`).
            let ten = format!("1e{p}").parse::<f64>().unwrap();
            let tie = m as f64 * 2f64.powi(sh);
            let band_low = f64::from_bits(1e-5f64.to_bits() + band_bits % (1 << 20));
            let band_high = f64::from_bits(1e-4f64.to_bits() - 1 - band_bits % (1 << 20));
            let cases = [
                band,
                -band,
                band_low,
                band_high,
                f64::from_bits(bits),
                f64::from_bits(small),
                -f64::from_bits(small),
                int.trunc(),
                ten,
                -ten,
                f64::from_bits(ten.to_bits().wrapping_add(1)),
                f64::from_bits(ten.to_bits().wrapping_sub(1)),
                tie,
                -tie,
            ];
            for x in cases {
                prop_assert_eq!(format_number(x), format!("{x:?}"), "bits {:#x}", x.to_bits());
            }
        }

        #[test]
        fn numbers_read_back_bit_for_bit(bits in any::<u64>()) {
            let x = f64::from_bits(bits);
            prop_assume!(x.is_finite());
            let mut line = String::from("x,");
            push_number(&mut line, x);
            prop_assert_eq!(&line[2..], format!("{x:?}"));
            let back: f64 = line[2..].parse().unwrap();
            prop_assert_eq!(back.to_bits(), x.to_bits());
        }
    }
}
