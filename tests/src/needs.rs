//! Skip or require: what a test does when a program it needs is not installed. One file, used by
//! the end-to-end harness (`tests/src/lib.rs`) and, through `#[path]`, by the worker's and the
//! server's test-support modules, so every crate's tests follow the same rule.

/// Whether every external program a test needs is mandatory: `GRAINFRAC_REQUIRE_ALL=1`, which
/// `.ci/run` sets. Without it a test whose program is missing skips (see [`needs`]).
pub fn require_all() -> bool {
    std::env::var("GRAINFRAC_REQUIRE_ALL").is_ok_and(|v| v == "1")
}

/// `found` if it is `Ok`; otherwise skip `test`: print why to stderr and return `None` (the test
/// returns early), or panic under `GRAINFRAC_REQUIRE_ALL=1`. The error names what is missing
/// and how to get it.
pub fn needs<T>(test: &str, found: Result<T, String>) -> Option<T> {
    match found {
        Ok(v) => Some(v),
        Err(missing) if require_all() => {
            panic!("{test}: {missing} (GRAINFRAC_REQUIRE_ALL=1, so this fails instead of skipping)")
        }
        Err(missing) => {
            eprintln!("SKIPPED {test}: {missing} (set GRAINFRAC_REQUIRE_ALL=1 to fail instead)");
            None
        }
    }
}
