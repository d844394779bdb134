//! One pass over a model file's bytes before it is parsed: the JSON values
//! it holds are counted and checked against a memory budget (a parsed
//! value takes tens of bytes where its text takes two), and a key that
//! appears twice in one object is refused (conventions section 6: every
//! field once). Syntax is left to the parser; this pass only sees structure.

use crate::ModelError;
use std::collections::HashSet;

/// Bytes the parse may take per JSON value: a `serde_json::Value`, times
/// three for an array's growth (the old buffer and the new one, twice the
/// size, live at once while it grows).
const BYTES_PER_VALUE: u64 = 3 * std::mem::size_of::<serde_json::Value>() as u64;

/// Nesting past which the scan stops: the parser refuses it anyway, at its
/// recursion limit of 128, before taking memory.
const MAX_DEPTH: usize = 128;

enum Frame {
    Array {
        index: usize,
    },
    Object {
        keys: HashSet<String>,
        key: Option<String>,
    },
}

/// Refuses a model file's text whose parse would take more than `budget`
/// bytes, or that repeats a key within one object.
///
/// # Errors
/// [`ModelError::Budget`] with the estimate; [`ModelError::Field`] naming
/// the object and the repeated key.
pub(crate) fn check(text: &str, budget: u64) -> Result<(), ModelError> {
    let bytes = text.as_bytes();
    let mut stack: Vec<Frame> = Vec::new();
    let mut values: u64 = 0;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'{' | b'[' if stack.len() >= MAX_DEPTH => break,
            b'{' => {
                values += 1;
                stack.push(Frame::Object {
                    keys: HashSet::new(),
                    key: None,
                });
                i += 1;
            }
            b'[' => {
                values += 1;
                stack.push(Frame::Array { index: 0 });
                i += 1;
            }
            b'}' | b']' => {
                stack.pop();
                i += 1;
            }
            b',' => {
                match stack.last_mut() {
                    Some(Frame::Array { index }) => *index += 1,
                    Some(Frame::Object { key, .. }) => *key = None,
                    None => {}
                }
                i += 1;
            }
            b'"' => {
                let end = string_end(bytes, i);
                match stack.last_mut() {
                    Some(Frame::Object { keys, key }) if key.is_none() => {
                        let raw = &text[i..end];
                        let name =
                            serde_json::from_str::<String>(raw).unwrap_or_else(|_| raw.to_string());
                        if !keys.insert(name.clone()) {
                            let object = path(&stack);
                            let object = if object.is_empty() {
                                "the model file".to_string()
                            } else {
                                object
                            };
                            return Err(ModelError::field(
                                object,
                                format!("key {name:?} appears twice"),
                            ));
                        }
                        if let Some(Frame::Object { key, .. }) = stack.last_mut() {
                            *key = Some(name);
                        }
                    }
                    _ => values += 1,
                }
                i = end;
            }
            b':' | b' ' | b'\t' | b'\r' | b'\n' => i += 1,
            _ => {
                values += 1;
                while i < bytes.len() && !b",]}: \t\r\n\"[{".contains(&bytes[i]) {
                    i += 1;
                }
            }
        }
    }
    let needed = values
        .saturating_mul(BYTES_PER_VALUE)
        .saturating_add(text.len() as u64);
    let what = format!("a model file of {values} JSON values");
    csv_table::limits::check_within(&what, needed, budget).map_err(ModelError::Budget)
}

/// The index just past the string opening at `start` (or the text's end).
fn string_end(bytes: &[u8], start: usize) -> usize {
    let mut i = start + 1;
    while i < bytes.len() {
        match bytes[i] {
            b'\\' => i += 2,
            b'"' => return i + 1,
            _ => i += 1,
        }
    }
    bytes.len()
}

/// The path of the innermost object, as errors name fields
/// (`emissions[0].cov`).
fn path(stack: &[Frame]) -> String {
    let mut out = String::new();
    let inner = stack.len().saturating_sub(1);
    for frame in &stack[..inner] {
        match frame {
            Frame::Array { index } => out.push_str(&format!("[{index}]")),
            Frame::Object { key: Some(k), .. } => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(k);
            }
            Frame::Object { key: None, .. } => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_repeated_key_is_named_with_its_object() {
        let e = check(
            r#"{"a": 1, "b": [{"x": 1}, {"x": 2, "y": "s", "x": 3}]}"#,
            u64::MAX,
        )
        .unwrap_err();
        assert_eq!(e.to_string(), r#"b[1]: key "x" appears twice"#);
        let e = check(r#"{"prior": [1], "pri\u006fr": [1]}"#, u64::MAX).unwrap_err();
        assert_eq!(
            e.to_string(),
            r#"the model file: key "prior" appears twice"#
        );
        // Strings holding braces, commas and quotes are not structure.
        check(
            r#"{"a": "{\"a\": 1, \"a\": 2}", "b": ["x,", "}"], "c": {"a": 1}}"#,
            u64::MAX,
        )
        .unwrap();
    }

    #[test]
    fn values_past_the_budget_are_refused_before_parsing() {
        let budget = 16 << 20;
        let n = budget / BYTES_PER_VALUE + 1;
        let zeros = vec!["0"; n as usize].join(",");
        let text = format!(r#"{{"prior": [{zeros}]}}"#);
        let e = check(&text, budget).unwrap_err().to_string();
        assert!(
            e.contains("JSON values needs about") && e.contains("of 16 MiB"),
            "{e}"
        );
        check(&text, 2 * budget).unwrap();
        check(r#"{"prior": [0, 1e-3, -2, true, null]}"#, 1 << 20).unwrap();
    }
}
