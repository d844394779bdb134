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
