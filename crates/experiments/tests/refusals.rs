//! Runs refused for their settings: never a panic, an error that names the
//! key or field, and a folder left as it was.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dfacs_experiments::budget::{self, BudgetConfig};
use dfacs_experiments::{force_injection, jitter_requirement, ExperimentError, RunConfig, Silent};
use dfacs_geometry::{Command, SchemeKind};
use dfacs_scenario::{Override, Scenario};

/// A folder under the temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let dir =
            std::env::temp_dir().join(format!("dfacs-refusals-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Every file of `dir` (hidden ones too) and its bytes.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect()
}

fn nominal_with(edits: &[Override]) -> Scenario {
    Scenario::nominal().with_overrides(edits).unwrap()
}

/// The scenario error of `result`, or a panic naming what came instead.
fn scenario_error<T>(
    result: Result<T, ExperimentError>,
    what: &str,
) -> dfacs_scenario::ScenarioError {
    match result {
        Err(ExperimentError::Scenario(e)) => e,
        Err(e) => panic!("{what}: expected a scenario error, got: {e}"),
        Ok(_) => panic!("{what}: expected a refusal"),
    }
}

#[test]
fn jitter_requirement_runs_or_refuses_any_duration_naming_the_key() {
    let mut shortest = None;
    for duration in [
        0.1, 1.0, 6.3, 63.9, 100.0, 512.3, 799.0, 800.0, 1234.5, 1700.0, 1799.9, 1800.0, 2000.7,
    ] {
        let s =
            nominal_with(&[Override::new("simulation.duration_s", duration).by("--duration-s")]);
        match jitter_requirement::run(&s, &RunConfig::default(), &Silent) {
            Ok(report) => {
                assert!(duration >= 1800.0, "{duration} s ran");
                for case in report.at_20_mhz.values() {
                    assert!(case.time_domain_asd.is_finite() && case.time_domain_asd > 0.0);
                }
            }
            Err(e) => {
                let e = scenario_error(Err::<(), _>(e), &format!("{duration} s"));
                assert_eq!(e.key.as_deref(), Some("simulation.duration_s"), "{e}");
                assert_eq!(e.origin.as_deref(), Some("--duration-s"));
                let text = e.to_string();
                let at_least = text
                    .split("expected at least ")
                    .nth(1)
                    .and_then(|rest| rest.split(" s:").next())
                    .unwrap_or_else(|| panic!("{duration} s: {text}"));
                shortest = Some(at_least.parse::<f64>().unwrap());
            }
        }
    }
    // The shortest run the refusals name runs.
    let shortest = shortest.expect("some durations are too short");
    assert_eq!(shortest, 1800.0);
    let s = nominal_with(&[Override::new("simulation.duration_s", shortest)]);
    jitter_requirement::run(&s, &RunConfig::default(), &Silent).unwrap();
}

#[test]
fn a_budget_over_an_empty_or_inverted_band_is_refused() {
    let s = Scenario::nominal();
    let band = |lo: Option<f64>, hi: Option<f64>| BudgetConfig {
        freq_min_hz: lo,
        freq_max_hz: hi,
        ..BudgetConfig::of(Command::Fy1, SchemeKind::Optimal)
    };
    let refused = |config: BudgetConfig| match budget::compute(&s, &config) {
        Err(ExperimentError::Setting(e)) => e,
        Err(e) => panic!("{config:?}: expected a refused setting, got {e}"),
        Ok(r) => panic!("{config:?}: expected a refusal, got an RMS of {}", r.rms),
    };
    // Below the default lower end (ten times the noise limit, 5e-6 Hz
    // to rounding): the band is one frequency.
    let e = refused(band(None, Some(5e-6)));
    assert_eq!(e.field, "freq_max_hz");
    assert_eq!(e.value.as_deref(), Some("5e-6 Hz"));
    assert!(
        e.message
            .contains("`freq_min_hz` 4.9999999999999996e-6 Hz (the default"),
        "{e}"
    );
    assert!(e.message.contains("empty or inverted"), "{e}");
    // Inverted, and empty.
    let e = refused(band(Some(0.1), Some(0.01)));
    assert_eq!(
        (e.field, e.value.as_deref()),
        ("freq_max_hz", Some("0.01 Hz"))
    );
    let e = refused(band(Some(4.6), None));
    assert_eq!(
        (e.field, e.value.as_deref()),
        ("freq_min_hz", Some("4.6 Hz"))
    );
    assert!(
        e.message.contains("`freq_max_hz` 4.5 Hz (the default"),
        "{e}"
    );
    let e = refused(band(Some(1e-3), Some(1e-3)));
    assert_eq!(e.field, "freq_max_hz");
    // An end out of range, tiny values in exponent form.
    let e = refused(band(Some(1e-300), None));
    assert_eq!(
        e.to_string(),
        "freq_min_hz 1e-300 Hz: expected a frequency from 1e-6 Hz to 5 Hz (Nyquist)"
    );
    let e = refused(band(None, Some(7.0)));
    assert_eq!(e.field, "freq_max_hz");
    // A band just wider than one frequency is a band.
    let report = budget::compute(&s, &band(Some(1e-3), Some(1.001e-3))).unwrap();
    assert!(report.rms > 0.0);
}

#[test]
fn a_too_short_injection_run_names_its_key_before_any_write() {
    let dir = TempDir::new("e1");
    let config = RunConfig {
        schemes: Some(vec![SchemeKind::Simple]),
        ..RunConfig::new(&dir.0)
    };
    let run = |edits: &[Override]| {
        force_injection::EXPERIMENT.run(&nominal_with(edits), &config, &Silent)
    };
    let key = "experiments.force_injection.duration_s";
    run(&[Override::new(key, 1000.0)]).unwrap();
    let before = snapshot(&dir.0);
    assert!(before.len() > 5, "{:?}", before.keys());

    // Too short for the 0.01 Hz line.
    let e = scenario_error(
        run(&[Override::new(key, 799.0).by("--duration-s")]),
        "799 s",
    );
    assert_eq!(e.key.as_deref(), Some(key));
    assert_eq!(e.origin.as_deref(), Some("--duration-s"));
    assert!(
        e.to_string().contains(
            "experiments.force_injection.duration_s = 799 (set by --duration-s): expected at least 800 s"
        ),
        "{e}"
    );
    assert_eq!(
        snapshot(&dir.0),
        before,
        "the refused run touched the folder"
    );

    // A line too low for the run: the lines' key when only they were edited.
    let freq = "experiments.force_injection.freq_hz";
    let e = scenario_error(
        run(&[Override::new(freq, vec![1e-4, 0.02, 0.03]).by("--freq-hz")]),
        "a 0.1 mHz line",
    );
    assert_eq!(e.key.as_deref(), Some(freq));
    assert!(
        e.to_string().contains(
            "= [1e-4, 0.02, 0.03] (set by --freq-hz): expected lines of at least 4e-4 Hz"
        ),
        "{e}"
    );
    // Both edited: the run's length, naming the lines' edit.
    let e = scenario_error(
        run(&[
            Override::new(freq, vec![1e-3, 0.02, 0.03]).by("--freq-hz"),
            Override::new(key, 1000.0).by("--duration-s"),
        ]),
        "a 1 mHz line in 1000 s",
    );
    assert_eq!(e.key.as_deref(), Some(key));
    assert!(e.to_string().contains("expected at least 8000 s"), "{e}");
    assert!(
        e.to_string()
            .contains("0.001 Hz (experiments.force_injection.freq_hz, set by --freq-hz)"),
        "{e}"
    );
    assert_eq!(
        snapshot(&dir.0),
        before,
        "the refused runs touched the folder"
    );
}

#[test]
fn a_refused_jitter_run_leaves_the_folder_as_it_was() {
    let dir = TempDir::new("e5");
    let config = RunConfig::new(&dir.0);
    let run = |duration: f64| {
        let s = nominal_with(&[Override::new("simulation.duration_s", duration)]);
        jitter_requirement::run(&s, &config, &Silent)
    };
    run(1800.0).unwrap();
    let before = snapshot(&dir.0);
    assert!(before.contains_key("summary.json"));
    scenario_error(run(800.0), "800 s");
    assert_eq!(snapshot(&dir.0), before);
}
