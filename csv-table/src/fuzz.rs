//! Property-based fuzz of the CSV reader: any text is either refused with
//! an error or read into a table of finite numbers, never a panic.

use crate::Table;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_csv_text(text in "[0-9a-z,.e\\-+ \"\\n\\r\\t]{0,120}") {
        if let Ok(t) = Table::parse(&text, "fuzz.csv") {
            prop_assert!(t.rows.iter().all(|r| r.len() == t.width()));
            prop_assert!(t.rows.iter().flatten().all(|x| x.is_finite()));
        }
    }
}

/// A line of a table of two columns: rows, blanks, malformed lines.
fn line() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "1,2", "3.5,-4e2", " 7 , 8 ", "", " ", "\t", "x,1", "1", "1,2,3", "1,inf", "\r",
    ])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Parsed in stretches on several threads, a table (or its error, with
    /// its line) is what one pass gives, wherever the blank and malformed
    /// lines fall.
    #[test]
    fn threads_parse_as_one_pass(
        lines in prop::collection::vec((line(), any::<bool>()), 0..40),
        tail in any::<bool>(),
    ) {
        let mut text = String::from("a,b");
        for (l, crlf) in &lines {
            text.push_str(if *crlf { "\r\n" } else { "\n" });
            text.push_str(l);
        }
        if tail {
            text.push('\n');
        }
        let one = Table::parse_on(&text, "t.csv", Some(1));
        for threads in 2..=5 {
            prop_assert_eq!(&Table::parse_on(&text, "t.csv", Some(threads)), &one);
        }
        // Parsed alongside a reader, in as many stretches: the same table
        // or error, and the rows handed over are the table's.
        for stretches in 1..=5 {
            let got = Table::parse_alongside_in(&text, "t.csv", Some(stretches), |rows| {
                let read: Vec<Option<Vec<f64>>> =
                    (0..=rows.len()).map(|t| rows.row(t).map(<[f64]>::to_vec)).collect();
                (rows.len(), read)
            });
            match (&one, got) {
                (Ok(table), Ok((again, (len, read)))) => {
                    prop_assert_eq!(&again, table);
                    prop_assert_eq!(len, table.rows.len());
                    let expected: Vec<Option<Vec<f64>>> =
                        table.rows.iter().cloned().map(Some).chain([None]).collect();
                    prop_assert_eq!(read, expected);
                }
                (Err(e), Err(again)) => prop_assert_eq!(&again, e),
                (one, got) => prop_assert!(false, "one pass {:?}, alongside {:?}", one, got.map(|g| g.0)),
            }
        }
    }
}

#[test]
fn a_blank_line_before_rows_of_a_later_stretch_is_refused_at_the_blank() {
    let mut text = String::from("a,b\n");
    for _ in 0..50 {
        text.push_str("1,2\n");
    }
    text.push('\n');
    for _ in 0..50 {
        text.push_str("3,4\n");
    }
    for threads in 1..=4 {
        let e = Table::parse_on(&text, "t.csv", Some(threads)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.csv line 52: blank line before the end of the file",
            "{threads} threads"
        );
    }
    let ok = Table::parse_on(&text.replace("\n\n", "\n"), "t.csv", Some(3)).unwrap();
    assert_eq!(ok.rows.len(), 100);
    assert_eq!(ok.rows[99], vec![3.0, 4.0]);
}
