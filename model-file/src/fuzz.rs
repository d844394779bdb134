//! Property-based fuzz of the model-file reader: any text is either refused
//! with an error or read into a valid model, never a panic; a model read
//! writes back without NaN and reads back equal.

use crate::AdhsmmFile as Model;
use proptest::prelude::*;

const EXAMPLE: &str = r#"{"format": "adhsmm/1", "nb_deriv": 2, "dt": 0.04,
  "prior": [1.0, 0.0], "transition": [[0.0, 1.0], [0.0, 0.0]],
  "emissions": [{"mean": [0.1, 0.0], "cov": [[0.01, 0.0], [0.0, 0.02]]},
                {"mean": [0.5, 0.1], "cov": [[0.02, 0.001], [0.001, 0.02]]}],
  "durations": [{"type": "lognormal", "mu": 2.3, "var": 0.05},
                {"type": "gmm", "input_dim": 1, "weights": [1.0],
                 "means": [[12.5, 2.1]], "covs": [[[0.4, 0.02], [0.02, 0.03]]],
                 "learned_range": {"log_d": [1.8, 2.4], "input": [[11.0, 14.0]]}}]}"#;

/// Numbers a hostile file might hold.
const EXTREMES: [&str; 14] = [
    "1e308",
    "-1e308",
    "0",
    "-0",
    "5e-324",
    "1e-320",
    "1e400",
    "2.0",
    "-1",
    "1",
    "3",
    "18446744073709551616",
    "NaN",
    "\"1\"",
];

/// Replaces the `n`-th number of `text` (mod their count) by `value`.
fn swap_number(text: &str, n: usize, value: &str) -> String {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts = bytes[i].is_ascii_digit()
            || (bytes[i] == b'-' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric() && bytes[i - 1] != b'/') {
            let start = i;
            i += 1;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || b".eE+-".contains(&bytes[i])) {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    let (a, b) = spans[n % spans.len()];
    format!("{}{value}{}", &text[..a], &text[b..])
}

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
        let mut text = EXAMPLE.to_string();
        for (n, v) in swaps {
            text = swap_number(&text, n, EXTREMES[v]);
        }
        check_model(&text)?;
    }

    #[test]
    fn mutated_bytes_in_a_model_file(edits in proptest::collection::vec((0usize..1000, prop::sample::select(b"0123456789-.e,[]{}\" :x".to_vec())), 1..6)) {
        let mut bytes = EXAMPLE.as_bytes().to_vec();
        for (at, b) in edits {
            let at = at % bytes.len();
            bytes[at] = b;
        }
        check_model(std::str::from_utf8(&bytes).unwrap())?;
    }
}
