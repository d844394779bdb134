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

#[test]
fn a_blank_line_before_more_rows_is_refused_at_the_blank() {
    let mut text = String::from("a,b\n");
    for _ in 0..50 {
        text.push_str("1,2\n");
    }
    text.push('\n');
    for _ in 0..50 {
        text.push_str("3,4\n");
    }
    let e = Table::parse(&text, "t.csv").unwrap_err();
    assert_eq!(
        e.to_string(),
        "t.csv line 52: blank line before the end of the file"
    );
    let ok = Table::parse(&text.replace("\n\n", "\n"), "t.csv").unwrap();
    assert_eq!(ok.rows.len(), 100);
    assert_eq!(ok.rows[99], vec![3.0, 4.0]);
}
