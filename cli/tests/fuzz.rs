//! A seeded slice of the fuzz of the binary's readers
//! (`adhsmm_tests::fuzz`; `cargo xtask fuzz` runs it for minutes).

use std::path::PathBuf;
use std::time::Duration;

#[test]
fn a_seeded_slice_of_the_fuzz_finds_nothing() {
    let scratch = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz-slice");
    let _ = std::fs::remove_dir_all(&scratch);
    let binary = PathBuf::from(env!("CARGO_BIN_EXE_adhsmm"));
    let report = adhsmm_tests::fuzz::run(&binary, &scratch, 2016, 120, Duration::from_secs(240))
        .expect("the scratch folder is writable");
    assert!(report.findings.is_empty(), "{:#?}", report.findings);
    // The slice reaches both outcomes, so it tests something.
    assert!(report.accepted > 10 && report.refused > 10, "{report:?}");
}
