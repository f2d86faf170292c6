//! The quick validation subset and the quick accuracy sweep (`grsph-validate --quick` and
//! `grsph-validate accuracy --quick`) as a test: `cargo test` builds this package's binary with
//! the libraries it has already built for the other tests, so CI runs the two subsets without
//! compiling the workspace a second time in release mode. The figures are those of a release
//! build (neither profile changes the floating-point arithmetic), only slower; the reports go to
//! `target/validate/quick/` and `target/accuracy/quick/` as with `cargo xtask validate --quick`.
//! The child's output is not captured, so its progress and tables stand in the test log.

use std::process::Command;

fn run(args: &[&str]) {
    let status = Command::new(env!("CARGO_BIN_EXE_grsph-validate"))
        .args(args)
        .status()
        .unwrap_or_else(|e| panic!("grsph-validate {args:?} did not start: {e}"));
    assert!(
        status.success(),
        "grsph-validate {args:?} failed ({status}): a threshold failed or a run stopped; its \
         table and messages are above"
    );
}

/// One test, so that the two subsets run one after the other (the sweep measures times).
#[test]
fn the_quick_validation_subset_passes_and_the_quick_accuracy_sweep_runs() {
    run(&["--quick"]);
    run(&["accuracy", "--quick"]);
}
