//! Experiments in memory: a `RunConfig` without `out` runs the same
//! computation, writes nothing, and returns the report the folder's run
//! returns, bit for bit.

use std::path::PathBuf;

use dfacs_experiments::regime::{self, RegimeConfig};
use dfacs_experiments::{
    crosstalk, force_injection, jitter_requirement, opening_angle, Axis, Output, RunConfig, Silent,
};
use dfacs_geometry::SchemeKind;
use dfacs_scenario::{Override, Scenario};

/// A folder under the temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("dfacs-memory-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        TempDir(dir)
    }

    /// The files written there (none if the folder does not exist).
    fn files(&self) -> usize {
        std::fs::read_dir(&self.0).map_or(0, |d| d.count())
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A report's `summary.json` bytes (NaN-safe equality: NaN is `null`).
fn json<T: serde::Serialize>(report: &T) -> Vec<u8> {
    dfacs_experiments::summary_json(report).unwrap()
}

/// The nominal scenario with `edits`.
fn scenario(edits: &[Override]) -> Scenario {
    Scenario::nominal().with_overrides(edits).unwrap()
}

#[test]
fn an_injection_run_in_memory_is_the_written_run() {
    let s = scenario(&[Override::new(
        "experiments.force_injection.duration_s",
        1000.0,
    )]);
    let schemes = Some(vec![SchemeKind::Simple, SchemeKind::Optimal]);
    let memory = RunConfig {
        schemes: schemes.clone(),
        ..RunConfig::default()
    };
    let in_memory = force_injection::EXPERIMENT
        .run(&s, &memory, &Silent)
        .unwrap();
    let dir = TempDir::new("e1");
    let written = RunConfig {
        schemes,
        ..RunConfig::new(&dir.0)
    };
    let on_disk = force_injection::EXPERIMENT
        .run(&s, &written, &Silent)
        .unwrap();
    assert_eq!(json(&in_memory), json(&on_disk));
    assert_eq!(in_memory.asd, on_disk.asd);
    assert!(
        dir.files() >= 3,
        "the folder's run wrote its logs and spectra"
    );
    // The report holds what the files would: the lines (the optimal
    // scheme isolates F_y1 from the S/C force) and the spectra.
    let exact = |scheme: SchemeKind| {
        let line = in_memory
            .output(scheme, Output::F_y1)
            .and_then(|o| o.line(Axis::Y));
        line.expect("F_y1 at the Y line").analytic_amplitude
    };
    assert!(exact(SchemeKind::Optimal) < 1e-9 * exact(SchemeKind::Simple));
    assert!(in_memory
        .asd
        .column(SchemeKind::Optimal, Output::F_y1)
        .is_some());
}

#[test]
fn frequency_domain_experiments_in_memory_are_the_written_ones() {
    let s = Scenario::nominal();
    let dir = TempDir::new("fd");
    let at = |name: &str| RunConfig::new(dir.0.join(name));
    let memory = RunConfig::default();
    assert_eq!(
        json(&opening_angle::run(&s, &memory).unwrap()),
        json(&opening_angle::run(&s, &at("e8")).unwrap())
    );
    assert_eq!(
        json(&crosstalk::run(&s, &memory, 40).unwrap()),
        json(&crosstalk::run(&s, &at("e6"), 40).unwrap())
    );
    let short = scenario(&[Override::new("simulation.duration_s", 2000.0)]);
    assert_eq!(
        json(&jitter_requirement::run(&short, &memory, &Silent).unwrap()),
        json(&jitter_requirement::run(&short, &at("e5"), &Silent).unwrap())
    );
    let map = RegimeConfig {
        points: 2,
        ..RegimeConfig::default()
    };
    let on_disk = RegimeConfig {
        points: 2,
        ..RegimeConfig::new(dir.0.join("regime"))
    };
    assert_eq!(
        json(&regime::run(&s, &map).unwrap()),
        json(&regime::run(&s, &on_disk).unwrap())
    );
    for name in ["e8", "e6", "e5", "regime"] {
        let files = std::fs::read_dir(dir.0.join(name)).unwrap().count();
        assert!(files >= 2, "{name}: {files} files");
    }
    // Nothing else appeared: the in-memory runs have no folder.
    assert_eq!(dir.files(), 4);
}
