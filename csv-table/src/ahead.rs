//! A table parsed on a second thread while the caller reads its rows in
//! order ([`Table::parse_alongside`]): a consumer of the rows in order, such
//! as a filter run over observations, starts after the first stretch of
//! lines instead of after the whole file.
use crate::{
    body_chunks, cores, count_newlines, merge_rows, parse_rows, thread_failed, CsvError, Head,
    Rows, Table,
};
use std::cell::Cell;
use std::path::Path;
use std::sync::{Condvar, Mutex, OnceLock};

/// Bytes of rows in a stretch parsed ahead: the first rows are to be had
/// after about this much parsing.
const AHEAD_BYTES: usize = 64 * 1024;

/// A stretch of whole lines and, once parsed, the index of its first row
/// and its rows (or its error).
struct Stretch<'t> {
    first_line: usize,
    lines: usize,
    text: &'t str,
    parsed: OnceLock<(usize, Result<Rows, CsvError>)>,
}

/// The stretches and how many of them are parsed (in order), which a reader
/// waits on.
struct Stretches<'t> {
    all: Vec<Stretch<'t>>,
    done: Mutex<usize>,
    more: Condvar,
}

impl Stretches<'_> {
    /// Stretch `c` parsed: readers waiting for it go on.
    fn publish(&self, c: usize, first_row: usize, rows: Result<Rows, CsvError>) {
        // A stretch is set once, by the one parsing thread or its guard.
        let _ = self.all[c].parsed.set((first_row, rows));
        let mut done = self.done.lock().unwrap_or_else(|e| e.into_inner());
        *done = (*done).max(c + 1);
        self.more.notify_all();
    }

    /// Stretch `c` once it is parsed.
    fn wait(&self, c: usize) -> Option<&(usize, Result<Rows, CsvError>)> {
        let stretch = self.all.get(c)?;
        if let Some(p) = stretch.parsed.get() {
            return Some(p);
        }
        let mut done = self.done.lock().unwrap_or_else(|e| e.into_inner());
        while *done <= c {
            done = self.more.wait(done).unwrap_or_else(|e| e.into_inner());
        }
        stretch.parsed.get()
    }
}

/// Publishes every stretch the parsing thread left unparsed as failed, when
/// it ends (also by unwinding): no reader waits for ever.
struct FailUnparsed<'s, 't> {
    stretches: &'s Stretches<'t>,
    source_name: &'s str,
}

impl Drop for FailUnparsed<'_, '_> {
    fn drop(&mut self) {
        for (c, s) in self.stretches.all.iter().enumerate() {
            if s.parsed.get().is_none() {
                self.stretches
                    .publish(c, 0, Err(thread_failed(self.source_name)));
            }
        }
    }
}

/// The rows of a text being parsed, as [`Table::parse_alongside`] hands them
/// to its `work`: each row waits for its stretch of lines to be parsed.
pub struct RowsAhead<'a> {
    header: &'a [String],
    len: usize,
    stretches: &'a Stretches<'a>,
    /// The stretch of the row read last (rows are mostly read in order).
    cursor: Cell<usize>,
}

impl RowsAhead<'_> {
    /// The column names.
    pub fn header(&self) -> &[String] {
        self.header
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.header.len()
    }

    /// Number of rows the text has if it parses: its lines after the
    /// header, up to the last one that is not blank (a text that does not
    /// parse may give fewer).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Row `t`, once its stretch is parsed; `None` past [`Self::len`] or
    /// when the text fails to parse at or before it.
    pub fn row(&self, t: usize) -> Option<&[f64]> {
        if t >= self.len {
            return None;
        }
        let mut c = self.cursor.get();
        loop {
            let (first, parsed) = self.stretches.wait(c)?;
            let rows = &parsed.as_ref().ok()?.rows;
            if t < *first {
                // Stretch 0 starts at row 0: this goes back once.
                c = 0;
                continue;
            }
            if let Some(row) = rows.get(t - first) {
                self.cursor.set(c);
                return Some(row);
            }
            c += 1;
        }
    }
}

impl Table {
    /// Parses `text` as [`Table::parse`] does while `work` runs on the
    /// calling thread with its rows ([`RowsAhead`]): a second thread parses
    /// stretches of 64 KiB of lines in order, and a row is handed over once
    /// its stretch is. A short text, or one core, is parsed first.
    ///
    /// ```
    /// use csv_table::Table;
    /// let text = "x,y\n1,2\n3,4\n";
    /// let (table, sum) = Table::parse_alongside(text, "t.csv", |rows| {
    ///     // Each row as soon as it is parsed, in order.
    ///     (0..rows.len()).filter_map(|t| rows.row(t)).map(|r| r[0] + r[1]).sum::<f64>()
    /// })?;
    /// assert_eq!((table.rows.len(), sum), (2, 10.0));
    /// # Ok::<(), csv_table::CsvError>(())
    /// ```
    ///
    /// # Errors
    /// Those of [`Table::parse`], whatever `work` returned: the text's
    /// header and size are checked before `work` runs (which then does not
    /// run), the rows after.
    pub fn parse_alongside<R>(
        text: &str,
        source_name: &str,
        work: impl FnOnce(&RowsAhead<'_>) -> R,
    ) -> Result<(Table, R), CsvError> {
        Self::parse_alongside_in(text, source_name, None, work)
    }

    /// [`Table::parse_alongside`] in `stretches` stretches (`None`: as the
    /// text's length and the cores warrant).
    pub(crate) fn parse_alongside_in<R>(
        text: &str,
        source_name: &str,
        stretches: Option<usize>,
        work: impl FnOnce(&RowsAhead<'_>) -> R,
    ) -> Result<(Table, R), CsvError> {
        let head = Head::parse(text, source_name)?;
        let len = match head.body.rfind(|c: char| !c.is_whitespace()) {
            Some(p) => count_newlines(&head.body.as_bytes()[..p]) + 1,
            None => 0,
        };
        let n = stretches.unwrap_or(if cores() > 1 {
            head.body.len() / AHEAD_BYTES + 1
        } else {
            1
        });
        let stretches = Stretches {
            all: body_chunks(head.body, n, head.body_newlines)
                .into_iter()
                .map(|(first_line, lines, text)| Stretch {
                    first_line,
                    lines,
                    text,
                    parsed: OnceLock::new(),
                })
                .collect(),
            done: Mutex::new(0),
            more: Condvar::new(),
        };
        let (width, nb_rows) = (head.header.len(), head.nb_rows);
        let parse_all = || {
            let _guard = FailUnparsed {
                stretches: &stretches,
                source_name,
            };
            let mut first_row = 0;
            for (c, s) in stretches.all.iter().enumerate() {
                let rows = parse_rows(s.text, s.first_line, s.lines, width, nb_rows, source_name);
                let n = rows.as_ref().map_or(0, |r| r.rows.len());
                stretches.publish(c, first_row, rows);
                first_row += n;
            }
        };
        let ahead = RowsAhead {
            header: &head.header,
            len,
            stretches: &stretches,
            cursor: Cell::new(0),
        };
        let out = if stretches.all.len() == 1 {
            parse_all();
            work(&ahead)
        } else {
            std::thread::scope(|s| {
                let parser = s.spawn(parse_all);
                let out = work(&ahead);
                // A parser that panicked has published its stretches as
                // failed (its guard): the error comes from them.
                let _ = parser.join();
                out
            })
        };
        let parts = (stretches.all.into_iter()).map(|s| match s.parsed.into_inner() {
            Some((_, rows)) => rows,
            None => Err(thread_failed(source_name)),
        });
        let rows = merge_rows(parts, nb_rows, source_name)?;
        Ok((
            Table {
                header: head.header,
                rows,
            },
            out,
        ))
    }

    /// Reads a CSV file as [`Table::read`] does and parses it alongside
    /// `work` ([`Table::parse_alongside`]).
    ///
    /// # Errors
    /// [`CsvError::Io`], or those of [`Table::parse_alongside`].
    pub fn read_alongside<R>(
        path: impl AsRef<Path>,
        work: impl FnOnce(&RowsAhead<'_>) -> R,
    ) -> Result<(Table, R), CsvError> {
        let (text, name) = crate::read_named(path.as_ref())?;
        Self::parse_alongside(&text, &name, work)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows of `n` lines, `width` columns, long enough for many stretches.
    fn text(n: usize, width: usize) -> String {
        let mut s: String = (0..width).map(|j| format!("c{j},")).collect();
        s.pop();
        s.push('\n');
        for t in 0..n {
            let row: Vec<String> = (0..width)
                .map(|j| format!("{:?}", (t * width + j) as f64 * 0.001 - 3.0))
                .collect();
            s.push_str(&row.join(","));
            s.push('\n');
        }
        s
    }

    #[test]
    fn rows_handed_over_are_the_rows_of_parse_in_any_order_of_reading() {
        let text = text(40_000, 6);
        assert!(text.len() > 10 * AHEAD_BYTES);
        let whole = Table::parse(&text, "t.csv").unwrap();
        let (table, seen) = Table::parse_alongside(&text, "t.csv", |rows| {
            assert_eq!(rows.header(), &whole.header[..]);
            assert_eq!(rows.len(), whole.rows.len());
            // In order, then from the start again, then backwards, then past the end.
            let forward: Vec<Vec<f64>> = (0..rows.len())
                .map(|t| rows.row(t).unwrap().to_vec())
                .collect();
            let again = rows.row(0).map(<[f64]>::to_vec);
            let back: Vec<Vec<f64>> = (0..rows.len())
                .rev()
                .map(|t| rows.row(t).unwrap().to_vec())
                .collect();
            (forward, again, back, rows.row(rows.len()).is_none())
        })
        .unwrap();
        assert_eq!(table, whole);
        let (forward, again, mut back, past_end) = seen;
        assert_eq!(forward, whole.rows);
        assert_eq!(again.as_ref(), whole.rows.first());
        back.reverse();
        assert_eq!(back, whole.rows);
        assert!(past_end);
    }

    #[test]
    fn an_error_after_the_rows_read_wins_over_what_work_returned() {
        let mut text = text(30_000, 3);
        let at = text.len() - 1000;
        let cut = at + text[at..].find('\n').unwrap() + 1;
        text.insert_str(cut, "1,x,3\n");
        let whole = Table::parse(&text, "t.csv").unwrap_err();
        let got = Table::parse_alongside(&text, "t.csv", |rows| {
            // Rows before the bad line are handed over; the bad line's
            // stretch is not.
            assert!(rows.row(0).is_some());
            (0..rows.len())
                .take_while(|&t| rows.row(t).is_some())
                .count()
        })
        .unwrap_err();
        assert_eq!(got.to_string(), whole.to_string());
        assert!(got.to_string().contains("not a number"), "{got}");
    }

    #[test]
    fn a_refused_header_runs_no_work() {
        let mut ran = false;
        let e = Table::parse_alongside("1,2\n3,4\n", "t.csv", |_| ran = true).unwrap_err();
        assert!(!ran);
        assert_eq!(
            e.to_string(),
            Table::parse("1,2\n3,4\n", "t.csv").unwrap_err().to_string()
        );
    }

    #[test]
    fn trailing_blank_lines_are_not_rows_and_a_blank_line_before_a_row_is_refused() {
        let t = "a,b\n1,2\n3,4\n \n\r\n\n";
        let (table, len) = Table::parse_alongside(t, "t.csv", |r| r.len()).unwrap();
        assert_eq!((len, table.rows.len()), (2, 2));
        let bad = format!("{}\n{}", text(20_000, 2), "1,2\n");
        let e = Table::parse_alongside(&bad, "t.csv", |r| r.len()).unwrap_err();
        assert_eq!(
            e.to_string(),
            Table::parse(&bad, "t.csv").unwrap_err().to_string()
        );
        let (empty, len) = Table::parse_alongside("a,b\n \n", "t.csv", |r| r.len()).unwrap();
        assert_eq!((len, empty.rows.len()), (0, 0));
    }
}
