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
