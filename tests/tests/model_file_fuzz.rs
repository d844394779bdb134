//! Property-based fuzz of the model-file reader: any text is either refused
//! with an error or read into a valid model, never a panic; a model read
//! writes back without NaN and reads back equal.

use adhsmm_tests::fuzz::{swap_number, EXTREMES, MODEL};
use model_file::AdhsmmFile as Model;
use proptest::prelude::*;

fn check_model(text: &str) -> Result<(), TestCaseError> {
    if let Ok(m) = Model::from_json(text) {
        let back = m.to_json();
        prop_assert!(!back.contains("NaN") && !back.contains("inf"), "{back}");
        prop_assert_eq!(Model::from_json(&back).unwrap(), m);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn extreme_numbers_in_a_model_file(swaps in proptest::collection::vec((0usize..64, 0usize..EXTREMES.len()), 1..4)) {
        let mut text = MODEL.to_string();
        for (n, v) in swaps {
            text = swap_number(&text, n, EXTREMES[v]);
        }
        check_model(&text)?;
    }

    #[test]
    fn mutated_bytes_in_a_model_file(edits in proptest::collection::vec((0usize..1000, prop::sample::select(b"0123456789-.e,[]{}\" :x".to_vec())), 1..6)) {
        let mut bytes = MODEL.as_bytes().to_vec();
        for (at, b) in edits {
            let at = at % bytes.len();
            bytes[at] = b;
        }
        check_model(std::str::from_utf8(&bytes).unwrap())?;
    }
}
