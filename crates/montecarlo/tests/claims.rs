//! Physical claims of Monte Carlo campaigns, measured on the records
//! [`dfacs_montecarlo::run`] returns: lines at the frequency response,
//! frequency- and time-domain band RMS agreeing, dispersions applied and
//! changing their metric, an estimator realisation being the single
//! estimator run. What is the command line's (threads, shards, `--only`
//! and resume giving the same bytes, failures recorded, bad dispersions'
//! error text) is tested in the workspace's `tests/montecarlo.rs`.

use std::path::{Path, PathBuf};

use dfacs_dynamics::ClosedLoop;
use dfacs_dynamics::LoopOutput;
use dfacs_experiments::{crosstalk, estimator_run, RunConfig, Silent};
use dfacs_geometry::SchemeKind;
use dfacs_geometry::{Command, TestMass, TmAxis};
use dfacs_montecarlo::metric::{CrosstalkFigure, EstimatorFigure, SineAxis};
use dfacs_montecarlo::work::Work;
use dfacs_montecarlo::{CampaignConfig, Metric, Outcome};

/// TM1's x in its housing.
const TM1_X: LoopOutput = LoopOutput::Coordinate(TestMass::One, TmAxis::X);
/// The F_y1 line of the S/C force sine along Y.
const F_Y1_AT_F_Y: Metric = Metric::ForceLine {
    output: LoopOutput::Command(Command::Fy1),
    axis: SineAxis::Y,
};
use dfacs_scenario::{Override, Scenario, NOMINAL_TOML};

/// A directory under the system's temp dir, named by the process and the
/// test, removed on drop (kept when the test panics, to look at).
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let dir =
            std::env::temp_dir().join(format!("dfacs-mc-claims-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("output kept in {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A campaign's records, with the names of their columns.
struct Campaign {
    outcome: Outcome,
    /// Metric names, in the records' order.
    metrics: Vec<String>,
    /// Dispersed parameter paths, in the records' order.
    params: Vec<String>,
}

impl Campaign {
    /// Runs `n` realisations of the nominal scenario plus `campaign` (a
    /// `[montecarlo]` section), written to `dir/<name>.toml`, into `dir/<name>`.
    fn run(dir: &TempDir, name: &str, campaign: &str, n: u64) -> Campaign {
        let path = dir.path().join(format!("{name}.toml"));
        std::fs::write(&path, format!("{NOMINAL_TOML}\n{campaign}")).unwrap();
        let scenario = Scenario::load(&path).unwrap();
        let mc = scenario.montecarlo().expect("a [montecarlo] section");
        let metrics: Vec<String> = mc
            .work
            .iter()
            .flat_map(|w| Work::parse(w).expect("a known work").metric_names(mc))
            .collect();
        let params = mc.dispersions.iter().map(|d| d.path.clone()).collect();
        let config = CampaignConfig::new(&path, n, dir.path().join(name));
        let outcome = dfacs_montecarlo::run(&config, &Silent).unwrap();
        assert_eq!(outcome.records.len() as u64, n);
        // The names are the summary's (which the records do not carry).
        let summary = outcome.summary.as_ref().expect("files written");
        let mut sorted = metrics.clone();
        sorted.sort();
        assert!(summary.metrics.keys().eq(&sorted), "{metrics:?}");
        Campaign {
            outcome,
            metrics,
            params,
        }
    }

    /// `name`'s value in every realisation, in index order (each must have succeeded).
    fn metric(&self, metric: Metric) -> Vec<f64> {
        let name = metric.label();
        let k = self
            .metrics
            .iter()
            .position(|m| *m == name)
            .unwrap_or_else(|| panic!("no metric {name} in {:?}", self.metrics));
        self.outcome
            .records
            .values()
            .map(|r| {
                assert_eq!(r.failure, None, "realisation {}", r.index);
                r.metrics[k].unwrap_or_else(|| panic!("realisation {}: no {name}", r.index))
            })
            .collect()
    }

    /// The applied value of the dispersed `path` in every realisation.
    fn param(&self, path: &str) -> Vec<f64> {
        let k = self
            .params
            .iter()
            .position(|p| p == path)
            .unwrap_or_else(|| panic!("no dispersion of {path} in {:?}", self.params));
        self.outcome
            .records
            .values()
            .map(|r| r.params[k].unwrap_or_else(|| panic!("realisation {}: no {path}", r.index)))
            .collect()
    }
}

/// `|H(f)|` from `input` to `output` of the nominal simple-scheme loop.
fn simple_response(input: &str, output: &str, freq_hz: f64) -> f64 {
    let cl = ClosedLoop::new(&Scenario::nominal(), SchemeKind::Simple).unwrap();
    cl.frequency_response(
        &[cl.input(input).unwrap()],
        &[cl.output(output).unwrap()],
        freq_hz,
    )[(0, 0)]
        .norm()
}

fn isolation(dist: &str) -> String {
    format!(
        r#"
[montecarlo]
seed = 4
work = ["isolation_residual"]

[[montecarlo.dispersion]]
path = "geometry.opening_angle_deg"
{dist}
"#
    )
}

#[test]
fn opening_angle_dispersion_widens_the_isolation_residual() {
    let dir = TempDir::new("isolation");
    let fixed = Campaign::run(
        &dir,
        "fixed",
        &isolation("distribution = \"fixed\"\nvalue = 60.0"),
        4,
    );
    let spread = Campaign::run(
        &dir,
        "spread",
        &isolation("distribution = \"uniform\"\nlow = 59.0\nhigh = 61.0"),
        4,
    );
    let angles = spread.param("geometry.opening_angle_deg");
    assert!(angles
        .iter()
        .all(|a| (59.0..=61.0).contains(a) && (a - 60.0).abs() > 1e-6));
    let at_60 = fixed.metric(Metric::IsolationResidual);
    let residual = spread.metric(Metric::IsolationResidual);
    assert!(at_60.iter().all(|r| *r < 1e-9), "{at_60:?}");
    // About 2 % per degree (paper): every dispersed plant shows it.
    assert!(residual.iter().all(|r| *r > 1e-4), "{residual:?}");
    assert!(residual.iter().any(|r| *r > 5e-3), "{residual:?}");
    // Linear in the offset from the scheme's 60 deg: the same per degree
    // on every plant.
    let per_degree: Vec<f64> = residual
        .iter()
        .zip(&angles)
        .map(|(r, a)| r / (a - 60.0).abs())
        .collect();
    println!("isolation residual per degree off 60: {per_degree:?}");
    for p in &per_degree {
        assert!((p / per_degree[0] - 1.0).abs() < 0.05, "{per_degree:?}");
    }
}

#[test]
fn frequency_and_time_domain_band_rms_agree() {
    let dir = TempDir::new("agree");
    let c = Campaign::run(
        &dir,
        "agree",
        r#"
[montecarlo]
seed = 8
work = ["budget_rms", "noise_rms"]
outputs = ["tm1_x"]
band_hz = [0.02, 1.0]
frequency_points = 60
duration_s = 1500.0
settle_s = 200.0
segment_len = 512
batch = 4
"#,
        4,
    );
    let exact = c.metric(Metric::BudgetRms(TM1_X));
    let measured = c.metric(Metric::NoiseRms(TM1_X));
    let mean = measured.iter().sum::<f64>() / 4.0;
    // ~60 segments x ~100 bins per realisation: the band power's sampling
    // error is about 1 %, the mean of four about 0.5 %; allow 4 % in RMS.
    let ratio = mean / exact[0];
    assert!((ratio - 1.0).abs() < 0.04, "time/frequency = {ratio}");
    for m in &measured {
        assert!((m / exact[0] - 1.0).abs() < 0.1);
    }
}

#[test]
fn force_injection_lines_match_the_frequency_response() {
    // Default settling and 8000 s: the line's noise error should be about
    // 4 % (1 sigma), as measured at 17 mHz in
    // dispersed_line_frequencies_are_the_ones_applied; 15 % is 4 sigma.
    let dir = TempDir::new("lines");
    let c = Campaign::run(
        &dir,
        "lines",
        r#"
[montecarlo]
seed = 6
work = ["force_injection"]
scheme = "simple"
outputs = ["F_y1"]
duration_s = 8000.0
segment_len = 512
"#,
        2,
    );
    let nominal = Scenario::nominal();
    let fi = &nominal.experiments().force_injection;
    let expected = simple_response("inj_F_Y", "F_y1", fi.freq_hz[1]) * fi.amplitude;
    for a in c.metric(F_Y1_AT_F_Y) {
        let ratio = a / expected;
        println!("F_y1@F_Y: measured / analytic {ratio:.4}");
        assert!((ratio - 1.0).abs() < 0.15, "measured / analytic = {ratio}");
    }
}

#[test]
fn crosstalk_dispersion_scales_the_crosstalk_ratio() {
    // Only C_xz on (the others fixed at zero), simple scheme: TM2's open-loop
    // cross-talk is C_xz times a fixed transfer, so the ratio over the
    // drawn coefficient is the same in every row, and TM1 (never commanded
    // along z by the simple scheme) sees none.
    let dir = TempDir::new("crosstalk");
    let mut campaign = String::from(
        r#"
[montecarlo]
seed = 5
work = ["crosstalk"]
scheme = "simple"

[[montecarlo.dispersion]]
path = "crosstalk.c_xz"
distribution = "uniform"
low = 2.0e-4
high = 4.0e-3
"#,
    );
    for other in [
        "c_xy",
        "c_xtheta_m_per_rad",
        "c_xeta_m_per_rad",
        "c_xphi_m_per_rad",
    ] {
        campaign.push_str(&format!(
            "\n[[montecarlo.dispersion]]\npath = \"crosstalk.{other}\"\ndistribution = \"fixed\"\nvalue = 0.0\n"
        ));
    }
    let run = Campaign::run(&dir, "crosstalk", &campaign, 6);
    let c = run.param("crosstalk.c_xz");
    let tm2 = run.metric(Metric::Crosstalk(TestMass::Two, CrosstalkFigure::At30MHz));
    let tm1 = run.metric(Metric::Crosstalk(
        TestMass::One,
        CrosstalkFigure::Max10To100MHz,
    ));
    let per_unit: Vec<f64> = c.iter().zip(&tm2).map(|(c, r)| r / c).collect();
    println!("ratio at 30 mHz per unit C_xz: {per_unit:?}");
    let spread =
        c.iter().fold(0.0, |m: f64, v| m.max(*v)) / c.iter().fold(f64::INFINITY, |m, v| m.min(*v));
    assert!(spread > 1.5, "the draws must differ: {c:?}");
    for p in &per_unit {
        assert!((p / per_unit[0] - 1.0).abs() < 1e-9, "{per_unit:?}");
    }
    assert!(tm1.iter().all(|v| *v == 0.0), "{tm1:?}");
    // That transfer is E6's: the open-loop C_xz contribution of the nominal
    // scenario at 30 mHz over its requirement, per unit coefficient.
    let nominal = Scenario::nominal();
    let open = crosstalk::open_loop(&nominal, SchemeKind::Simple, &[crosstalk::PEAK_HZ]).unwrap();
    let c_xz = crosstalk::COEFFICIENTS
        .iter()
        .position(|&c| c == crosstalk::Coefficient::C_xz)
        .unwrap();
    let e6 = open.contribution[1][c_xz][0]
        / nominal
            .requirements()
            .tm_acceleration
            .asd(crosstalk::PEAK_HZ)
        / nominal.crosstalk().c_xz;
    println!("E6 per unit C_xz at 30 mHz: {e6}");
    assert!(
        (per_unit[0] / e6 - 1.0).abs() < 1e-9,
        "{} vs {e6}",
        per_unit[0]
    );
}

#[test]
fn torque_injection_and_guidance_lines_match_the_frequency_response() {
    // E2 and E3 in a campaign: the line amplitudes the lock-in measures in a
    // noise run are |H| x amplitude of the scenario's sines. Default settling
    // (three time constants of the slow suspension integral mode): the
    // torque lines reach the suspension, whose start-up transient would
    // otherwise sit on the line.
    let scenario = Scenario::nominal();
    let ex = scenario.experiments();
    for (work, output, input, line, table, duration) in [
        (
            "torque_injection",
            "N_y2",
            "inj_N_Y",
            "N_Y",
            &ex.torque_injection,
            "2000.0",
        ),
        (
            "guidance",
            "F_y1",
            "guidance_Phi",
            "Phi",
            &ex.guidance,
            "40000.0",
        ),
    ] {
        let dir = TempDir::new(work);
        let c = Campaign::run(
            &dir,
            "lines",
            &format!(
                r#"
[montecarlo]
seed = 8
work = ["{work}"]
scheme = "simple"
outputs = ["{output}"]
duration_s = {duration}
segment_len = 512
"#
            ),
            2,
        );
        let axis = ["X", "Y", "Z"]
            .iter()
            .position(|a| input.ends_with(a))
            .unwrap_or(2);
        let expected = simple_response(input, output, table.freq_hz[axis]) * table.amplitude;
        for a in c.metric(format!("{work}:{output}@{line}").parse().unwrap()) {
            let ratio = a / expected;
            println!("{work} {output}@{line}: measured / analytic {ratio:.4}");
            assert!(
                (ratio - 1.0).abs() < 0.2,
                "{work}: measured / analytic = {ratio}"
            );
        }
    }
}

#[test]
fn dispersed_line_frequencies_are_the_ones_applied() {
    // The drawn frequency of a sine is the one injected and locked in on:
    // each realisation's line matches |H| at its own read-back frequency.
    // The lock-in's noise error on F_y1 at this line (60 realisations at a
    // fixed 17 mHz, measured): with 200 s of settling, 22 % (1 sigma) over
    // 2000 s, the suspension's start-up transient sitting on the line; with
    // the default settling (three time constants of its slow integral
    // mode) 7.2 % over 2000 s, as the floor's sqrt(S / T) predicts (6.9 %),
    // and 3.7 % over 8000 s, where the 15 % bound is 4 sigma (a line locked
    // in at the wrong frequency reads next to nothing).
    let dir = TempDir::new("line-freq");
    let c = Campaign::run(
        &dir,
        "lines",
        r#"
[montecarlo]
seed = 9
work = ["force_injection"]
scheme = "simple"
outputs = ["F_y1"]
duration_s = 8000.0
segment_len = 512

[[montecarlo.dispersion]]
path = "experiments.force_injection.freq_hz[1]"
distribution = "uniform"
low = 0.015
high = 0.025
"#,
        3,
    );
    let amplitude = Scenario::nominal().experiments().force_injection.amplitude;
    let freqs = c.param("experiments.force_injection.freq_hz[1]");
    let lines = c.metric(F_Y1_AT_F_Y);
    for (f, a) in freqs.iter().zip(&lines) {
        assert!((0.015..0.025).contains(f) && (f - 0.02).abs() > 1e-6, "{f}");
        let ratio = a / (simple_response("inj_F_Y", "F_y1", *f) * amplitude);
        println!("f {f:.5} Hz: measured / analytic {ratio:.4}");
        assert!(
            (ratio - 1.0).abs() < 0.15,
            "at {f} Hz: measured / analytic = {ratio}"
        );
    }
}

#[test]
fn an_estimator_realization_is_the_single_estimator_run() {
    // E7 in a campaign runs the experiment's own sink and analysis:
    // realisation 0 of a campaign without dispersions is the estimator run
    // with the campaign's seed, bit for bit, whichever batch it ran in;
    // realisation 1 draws other noise but recovers the sine too.
    let dir = TempDir::new("estimator");
    let c = Campaign::run(
        &dir,
        "estimator",
        r#"
[montecarlo]
seed = 5
work = ["estimator"]
scheme = "optimal"
duration_s = 40000.0
batch = 2
"#,
        2,
    );
    let single = Scenario::nominal()
        .with_overrides(&[
            Override::integer("simulation.seed", 5).unwrap().by("test"),
            Override::new("experiments.estimator.duration_s", 40000.0).by("test"),
        ])
        .unwrap();
    let alone =
        estimator_run::run(&single, &RunConfig::new(dir.path().join("single")), &Silent).unwrap();
    for (tm, report) in [("tm1", &alone.tm1), ("tm2", &alone.tm2)] {
        for (metric, value) in [
            ("amplitude_ratio", report.amplitude_ratio),
            ("tracking_limit_hz", report.tracking_limit_hz),
            ("noise_over_requirement", report.noise_over_requirement),
        ] {
            let campaign = c.metric(format!("estimator:{tm}_{metric}").parse().unwrap());
            assert_eq!(
                campaign[0].to_bits(),
                value.to_bits(),
                "{tm} {metric}: campaign {} vs estimator-run {value}",
                campaign[0]
            );
            assert_ne!(campaign[1], campaign[0], "{tm} {metric}: same noise twice");
        }
    }
    for r in c.metric(Metric::Estimator(
        TestMass::One,
        EstimatorFigure::AmplitudeRatio,
    )) {
        assert!((r - 1.0).abs() < 0.05, "TM1 amplitude ratio {r}");
    }
    let bands = std::fs::read_to_string(dir.path().join("estimator/asd_bands.csv")).unwrap();
    let header = bands.lines().next().unwrap();
    for name in [
        "tm1_estimate",
        "tm1_delta_a_true",
        "tm2_estimate",
        "tm2_delta_a_true",
    ] {
        assert!(header.contains(&format!("{name}__p50")), "{header}");
    }
    assert!(
        bands.lines().count() > 100,
        "the LPSD grid of a 40 000 s run"
    );
}

/// An `ok` record carries only finite results: a NaN or infinite metric, a
/// missing one, or a negative or non-finite ASD bin turns it into a
/// failure that names the value, with nothing left in its metrics; a
/// finite record and an already failed one are left alone.
#[test]
fn records_with_non_finite_results_become_failures() {
    use dfacs_montecarlo::records::Record;
    let names: Vec<String> = ["budget_rms:tm1_x", "noise_rms:F_y1"]
        .map(String::from)
        .to_vec();
    let ok = Record {
        index: 3,
        failure: None,
        params: vec![Some(2000.0)],
        metrics: vec![Some(1.5e-9), Some(2.0e-13)],
        asd: vec![vec![1e-12, 0.0, 3e-12]],
    };
    let mut checked = ok.clone();
    checked.check_results(&names);
    assert_eq!(checked, ok);

    for (metrics, asd, needle) in [
        (
            vec![Some(1.5e-9), Some(f64::NAN)],
            vec![],
            "metric noise_rms:F_y1 is NaN",
        ),
        (
            vec![Some(f64::INFINITY), Some(1.0)],
            vec![],
            "metric budget_rms:tm1_x is inf",
        ),
        (
            vec![None, Some(1.0)],
            vec![],
            "metric budget_rms:tm1_x is missing",
        ),
        (
            vec![Some(1.0), Some(1.0)],
            vec![vec![1e-12], vec![1e-12, -1e-30]],
            "ASD 1 bin 1 is -1e-30",
        ),
    ] {
        let mut r = Record {
            metrics,
            asd,
            ..ok.clone()
        };
        r.check_results(&names);
        let failure = r.failure.as_deref().unwrap_or("");
        assert!(failure.contains(needle), "{failure}");
        assert!(r.metrics.iter().all(Option::is_none));
        assert!(r.asd.is_empty());
        assert_eq!(r.params, ok.params, "the realised parameters stay");
    }

    let mut failed = Record {
        failure: Some("unstable".into()),
        metrics: vec![None, None],
        ..ok.clone()
    };
    let before = failed.clone();
    failed.check_results(&names);
    assert_eq!(failed, before);
}
