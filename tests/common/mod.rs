//! Helpers the end-to-end test binaries share (`mod common;` in each; a
//! binary that uses only some of them leaves the rest unused).
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// The subcommand names of `dfacs --help` (without `help`).
pub fn subcommands() -> Vec<String> {
    let out = Command::new(env!("CARGO_BIN_EXE_dfacs"))
        .arg("--help")
        .output()
        .expect("the dfacs binary runs");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let commands = text
        .split_once("Commands:")
        .expect("`dfacs --help` has a Commands section")
        .1;
    let names: Vec<String> = commands
        .lines()
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|n| *n != "help")
        .map(String::from)
        .collect();
    assert!(names.len() >= 10, "too few subcommands parsed: {names:?}");
    names
}

/// A temporary folder removed when dropped, a failing test's too.
pub struct Cleanup(pub PathBuf);

impl Drop for Cleanup {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.0).ok();
    }
}

/// Every SVG under `dir` (recursively): its legend entries, as its closing
/// `<!-- dfacs legend: -->` comment lists them, must differ pairwise in
/// style (colour, dash pattern, width), so no trace can pass for another.
/// Returns how many figures it checked.
pub fn assert_distinct_legends(dir: &std::path::Path) -> usize {
    let mut checked = 0;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().and_then(|e| e.to_str()) != Some("svg") {
                continue;
            }
            let svg = std::fs::read_to_string(&path).unwrap();
            let marker = "<!-- dfacs legend:\n";
            let start = svg
                .find(marker)
                .unwrap_or_else(|| panic!("{}: no legend comment", path.display()));
            let body = &svg[start + marker.len()..];
            let body = &body[..body.find("-->").unwrap()];
            let mut seen: Vec<(&str, &str)> = Vec::new();
            for line in body.lines() {
                let (label, style) = line
                    .split_once('\t')
                    .unwrap_or_else(|| panic!("{}: legend line {line:?}", path.display()));
                if let Some((other, _)) = seen.iter().find(|(_, s)| *s == style) {
                    panic!(
                        "{}: `{label}` and `{other}` are both drawn {style}",
                        path.display()
                    );
                }
                seen.push((label, style));
            }
            checked += 1;
        }
    }
    checked
}

/// Notes that a test cannot run on this machine (`reason`) and lets it
/// pass as skipped, on the terminal past the test harness's capture; under
/// CI (`CI=true`) nothing may be skipped, so it fails instead.
pub fn skip(test: &str, reason: &str) {
    use std::io::Write;
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("{test}: {reason}; CI=true, so this fails instead of skipping");
    }
    // Straight to the file descriptor: libtest captures only print!/eprint!.
    let _ = writeln!(std::io::stderr(), "SKIPPED {test}: {reason}");
}

/// A virtual environment at `dir` with `requirements` installed from the
/// Python package index (made on first use and when the file changes), or
/// `None` after [`skip`] when this machine has no python3 >= 3.9 with venv
/// or cannot reach the index. A pip failure with the index reachable fails.
pub fn python_venv(
    test: &str,
    dir: &std::path::Path,
    requirements: &std::path::Path,
) -> Option<PathBuf> {
    let python = dir.join("bin/python");
    let usable = Command::new("python3")
        .args([
            "-c",
            "import sys, venv, ensurepip; sys.exit(sys.version_info < (3, 9))",
        ])
        .output()
        .is_ok_and(|o| o.status.success());
    if !usable {
        skip(test, "no python3 >= 3.9 with venv on this machine");
        return None;
    }
    let stamp = dir.join("requirements.txt");
    let wanted = std::fs::read_to_string(requirements)
        .unwrap_or_else(|e| panic!("{}: {e}", requirements.display()));
    if std::fs::read_to_string(&stamp).ok().as_deref() == Some(wanted.as_str()) {
        return Some(python);
    }
    let made = Command::new("python3")
        .args(["-m", "venv", "--clear"])
        .arg(dir)
        .output()
        .expect("python3 runs");
    assert!(
        made.status.success(),
        "python3 -m venv {}: {}",
        dir.display(),
        String::from_utf8_lossy(&made.stderr)
    );
    let pip = |args: &[&str]| {
        Command::new(&python)
            .args(["-m", "pip", "--disable-pip-version-check", "--quiet"])
            .args(args)
            .output()
            .expect("the venv's python runs")
    };
    let installed = pip(&["install", "-r", requirements.to_str().unwrap()]);
    if !installed.status.success() {
        let probe = dir.join("probe");
        if !pip(&[
            "download",
            "--no-deps",
            "--dest",
            probe.to_str().unwrap(),
            "pip",
        ])
        .status
        .success()
        {
            skip(test, "the Python package index is unreachable");
            return None;
        }
        panic!(
            "pip install -r {}: {}",
            requirements.display(),
            String::from_utf8_lossy(&installed.stderr)
        );
    }
    std::fs::write(&stamp, &wanted).unwrap();
    Some(python)
}
