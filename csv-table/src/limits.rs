//! What the readers refuse rather than exhaust: a size cap on every file
//! read, the memory a table takes, and the check of an estimate against a
//! budget the caller gives (the budgets themselves, and the variables that
//! set them, are the `adhsmm` crate's policy).

use crate::CsvError;
use std::io::Read;
use std::path::Path;

/// Largest file a reader accepts, in bytes (256 MiB). A device or a pipe is
/// read up to this bound and no further.
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// Bytes a table of `rows` rows of `width` numbers takes as the reader
/// holds it (measured: `adhsmm durations` on 2 M one-column rows peaks at
/// 62 B a row with the text): per row a `Vec<f64>` (24 B) and its heap
/// block, the values plus the allocator's 8 B header rounded up to 16 B,
/// at least 32 B (glibc's smallest block).
pub fn table_bytes(rows: u64, width: usize) -> u64 {
    let values = (width as u64).saturating_mul(8).saturating_add(8);
    let block = values.div_ceil(16).saturating_mul(16).max(32);
    rows.saturating_mul(block.saturating_add(24))
}

/// Refuses `what` when its estimated `bytes` exceed `budget` bytes (the
/// caller's policy: the `adhsmm` crate's is a memory budget set by an
/// environment variable).
///
/// # Errors
/// [`CsvError::Budget`] naming the estimate and the budget.
pub fn check_within(what: &str, bytes: u64, budget: u64) -> Result<(), CsvError> {
    if bytes > budget {
        return Err(CsvError::Budget {
            what: what.into(),
            needed_mib: bytes.div_ceil(1 << 20),
            budget_mib: budget >> 20,
        });
    }
    Ok(())
}

/// The text of a file, refused past [`MAX_FILE_BYTES`] (a device is read to
/// that bound only), without a leading UTF-8 byte order mark. The one
/// bounded reader of the workspace's files (CSV and model files).
///
/// # Errors
/// Why the file is unusable (unreadable, too large, not UTF-8), for the
/// caller to name the file.
pub fn read_text(path: &Path) -> Result<String, String> {
    let too_large = || {
        format!(
            "larger than the {} MiB a file may have",
            MAX_FILE_BYTES >> 20
        )
    };
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let len = file.metadata().map(|m| m.len()).unwrap_or(0);
    if len > MAX_FILE_BYTES {
        return Err(too_large());
    }
    let mut bytes = Vec::new();
    bytes
        .try_reserve_exact(len as usize)
        .map_err(|_| "not enough memory to read it".to_string())?;
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(too_large());
    }
    let start = if bytes.starts_with(b"\xEF\xBB\xBF") {
        3
    } else {
        0
    };
    bytes.drain(..start);
    String::from_utf8(bytes).map_err(|e| {
        format!(
            "not UTF-8 text (byte {})",
            e.utf8_error().valid_up_to() + start
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_are_read_to_the_cap_only() {
        let e = read_text(Path::new("/dev/zero")).unwrap_err();
        assert!(e.contains("larger than the 256 MiB"), "{e}");
    }

    #[test]
    fn a_byte_order_mark_is_dropped() {
        let path = std::env::temp_dir().join(format!("limits-bom-{}.csv", std::process::id()));
        std::fs::write(&path, b"\xEF\xBB\xBFa\n1\n").unwrap();
        assert_eq!(read_text(&path).unwrap(), "a\n1\n");
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn a_table_costs_its_rows_blocks() {
        assert_eq!(table_bytes(1, 0), 56);
        assert_eq!(table_bytes(2, 1), 112);
        assert_eq!(table_bytes(1, 4), 24 + 48);
        assert_eq!(table_bytes(u64::MAX, 1 << 40), u64::MAX);
        assert_eq!(table_bytes(2, usize::MAX), u64::MAX);
    }

    #[test]
    fn an_estimate_past_the_budget_is_named() {
        let e = check_within("x", 3 << 20, 2 << 20).unwrap_err().to_string();
        assert_eq!(e, "x needs about 3 MiB, over the memory budget of 2 MiB");
        assert!(check_within("x", 2 << 20, 2 << 20).is_ok());
    }
}
