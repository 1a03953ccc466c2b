//! The Python package (`crates/python`, `import dfacs`) against the CLI:
//! `scripts/python_check.sh` builds it into a virtual environment under
//! the target directory (`pip install ./crates/python`, maturin reusing
//! this build's target directory) and runs its pytest suite
//! (`crates/python/tests`) with this build's `dfacs` binary.
//!
//! Needs python3 >= 3.9 and the Python package index (pytest, numpy,
//! maturin): where either is missing the test says so and passes as
//! skipped, never under CI=true. The one nested cargo build of the test
//! run (no other test builds).

use std::path::PathBuf;
use std::process::Command;

mod common;

#[test]
fn python_package_tests_pass() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let target = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("the target directory holds CARGO_TARGET_TMPDIR")
        .to_path_buf();
    let run = Command::new("bash")
        .arg(root.join("scripts/python_check.sh"))
        .env("CARGO_TARGET_DIR", &target)
        .env("DFACS_BIN", env!("CARGO_BIN_EXE_dfacs"))
        .output()
        .expect("bash runs scripts/python_check.sh");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    match run.status.code() {
        Some(0) => {
            use std::io::Write;
            // pytest's closing line, past the harness's capture.
            let last = stdout.lines().rev().find(|l| !l.trim().is_empty());
            let _ = writeln!(
                std::io::stderr(),
                "python_package_tests_pass: pytest: {}",
                last.unwrap_or("(no output)").trim()
            );
            assert!(
                last.is_some_and(|l| l.contains(" passed")),
                "pytest printed no passed count:\n{stdout}{stderr}"
            );
        }
        Some(77) => common::skip(
            "python_package_tests_pass",
            stderr
                .lines()
                .find_map(|l| l.split_once("SKIPPED: ").map(|(_, reason)| reason))
                .unwrap_or(stderr.trim()),
        ),
        _ => panic!(
            "scripts/python_check.sh failed ({}):\n{stdout}\n{stderr}",
            run.status
        ),
    }
}
