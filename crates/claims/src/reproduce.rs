//! `dfacs reproduce`: every experiment of the paper (E1-E8) on one
//! scenario, two small Monte Carlo campaigns (E6's cross-talk ratio and
//! E8's isolation residual over dispersed coefficients and opening angles;
//! E7 over independent noise realisations, whose medians give E7's
//! verdict), the premises' exact budgets, then the claims and the folder's
//! `report.md`, `report.html` and `summary.json`.

use std::path::PathBuf;
use std::time::Instant;

use crate::error::{ClaimsError, InStep, Result};
use dfacs_experiments::crosstalk::CrosstalkReport;
use dfacs_experiments::estimator_run::EstimatorReport;
use dfacs_experiments::jitter_requirement::JitterReport;
use dfacs_experiments::opening_angle::OpeningAngleReport;
use dfacs_experiments::premise::{self, SourceShare};
use dfacs_experiments::{
    control_performance, crosstalk, estimator_run, force_injection, guidance, jitter_requirement,
    opening_angle, torque_injection, Cancel, Experiment, Observer, Output, RunConfig, SineReport,
};
use dfacs_geometry::{SchemeKind, TestMass};
use dfacs_montecarlo::metric::{CrosstalkFigure, EstimatorFigure};
use dfacs_montecarlo::records::CampaignSummary;
use dfacs_montecarlo::{CampaignConfig, HistogramMark, Metric};
use dfacs_output::write_whole;
use dfacs_scenario::{Override, Scenario};

use crate::claim::Claim;
use crate::paper::{e1, e2, e3, e4, e5, e6, e7, e8};
use crate::report::{campaign_lines, write_reports, write_summary};

/// What `dfacs reproduce` runs and where.
#[derive(Clone, Debug)]
pub struct ReproduceConfig {
    /// Output directory: one sub-directory per experiment, the reports at the top.
    pub out: PathBuf,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Short runs (a tenth of the durations or less): a smoke test, not the paper's figures.
    pub quick: bool,
    /// Stops the experiment running; nothing after it runs.
    pub cancel: Cancel,
    /// The scenario every experiment, campaign and premise runs on
    /// (`Scenario::nominal()` for the paper's; without a `[montecarlo]`
    /// section: the report appends its own campaigns).
    pub scenario: Scenario,
    /// Write into a folder that holds another run's results (their files
    /// are removed first).
    pub overwrite: bool,
    /// How much of the experiments' MCAP logs to write.
    pub logs: Logs,
}

/// How much of the experiments' MCAP logs a report writes: the logs are
/// most of its size (some 490 of the 690 MB of the nominal report, the rest
/// its CSVs), and no claim reads them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Logs {
    /// Every time-domain experiment's logs at the experiment's rate (1 Hz;
    /// 0.01 Hz in quick mode).
    #[default]
    Full,
    /// The logs at 0.01 Hz: the slow dynamics, a hundredth of the size.
    Light,
    /// No MCAP log (nor Foxglove layout).
    None,
}

impl Logs {
    /// `full`, `light` or `none`.
    pub fn name(self) -> &'static str {
        match self {
            Logs::Full => "full",
            Logs::Light => "light",
            Logs::None => "none",
        }
    }

    /// The choice named `name` ([`Logs::name`]).
    pub fn from_name(name: &str) -> Option<Logs> {
        [Logs::Full, Logs::Light, Logs::None]
            .into_iter()
            .find(|l| l.name() == name)
    }
}

/// One experiment of the report.
struct Step {
    /// Sub-directory and subcommand.
    name: &'static str,
    /// The paper's experiment number.
    label: &'static str,
    /// Analysed duration in `--quick` mode (None: the experiment's own).
    quick_duration_s: Option<f64>,
}

const STEPS: [Step; 8] = [
    Step {
        name: "force-injection",
        label: "E1",
        quick_duration_s: Some(2000.0),
    },
    Step {
        name: "torque-injection",
        label: "E2",
        quick_duration_s: Some(2000.0),
    },
    Step {
        name: "guidance",
        label: "E3",
        quick_duration_s: Some(80_000.0),
    },
    Step {
        name: "control-performance",
        label: "E4",
        quick_duration_s: Some(2000.0),
    },
    Step {
        name: "jitter-requirement",
        label: "E5",
        quick_duration_s: Some(2000.0),
    },
    Step {
        name: "crosstalk",
        label: "E6",
        quick_duration_s: None,
    },
    Step {
        name: "estimator-run",
        label: "E7",
        quick_duration_s: Some(40_000.0),
    },
    Step {
        name: "opening-angle",
        label: "E8",
        quick_duration_s: None,
    },
];

/// The report's small campaign, appended to the embedded scenario: the
/// simple scheme's E6 cross-talk ratio and the E8 isolation residual over
/// LPF-like spreads of the cross-talk coefficients and the +/-1 deg MOSA
/// breathing.
const CAMPAIGN_TOML: &str = r#"
[montecarlo]
seed = 2026
work = ["crosstalk", "isolation_residual"]
scheme = "simple"

[[montecarlo.dispersion]]
path = "geometry.opening_angle_deg"
distribution = "uniform"
low = 59.0
high = 61.0

[[montecarlo.dispersion]]
path = "crosstalk.c_xy"
distribution = "truncated_normal"
mean = 1.0e-3
sigma = 3.0e-4
low = 0.0
high = 3.0e-3

[[montecarlo.dispersion]]
path = "crosstalk.c_xz"
distribution = "truncated_normal"
mean = 1.0e-3
sigma = 3.0e-4
low = 0.0
high = 3.0e-3

[[montecarlo.dispersion]]
path = "crosstalk.c_xphi_m_per_rad"
distribution = "truncated_normal"
mean = 5.0e-3
sigma = 1.5e-3
low = 0.0
high = 1.5e-2
"#;

/// Realisations of the report's campaign.
const CAMPAIGN_REALIZATIONS: u64 = 64;

/// E7 over independent noise realisations of `duration_s` each: one
/// seed's tracking limit and noise level scatter by tens of percent, so
/// the verdict is taken on the medians.
fn e7_campaign_toml(duration_s: f64) -> String {
    format!(
        "\n[montecarlo]\nseed = 2027\nwork = [\"estimator\"]\nscheme = \"optimal\"\n\
         duration_s = {duration_s:?}\nbatch = 8\n"
    )
}

/// Realisations of the E7 campaign.
const E7_CAMPAIGN_REALIZATIONS: u64 = 16;

/// The paper's figures and the checks' thresholds on the campaigns'
/// histograms, in the metrics' units.
fn histogram_marks() -> Vec<HistogramMark> {
    use crate::thresholds as t;
    let mark = |metric: Metric, label: &str, value: f64| HistogramMark {
        metric,
        label: label.to_string(),
        value,
    };
    let mut marks = vec![mark(
        Metric::IsolationResidual,
        "check: at most",
        t::E8_RESIDUAL,
    )];
    for tm in TestMass::BOTH {
        for figure in CrosstalkFigure::ALL {
            marks.push(mark(Metric::Crosstalk(tm, figure), "paper: ~", 0.1));
        }
        let (lo, hi) = t::E6_AT_30_MHZ;
        for (label, value) in [("check: from", lo), ("check: to", hi)] {
            marks.push(mark(
                Metric::Crosstalk(tm, CrosstalkFigure::At30MHz),
                label,
                value,
            ));
        }
        let estimator = |f| Metric::Estimator(tm, f);
        for (label, bound) in [("check: from", -1.0), ("check: to", 1.0)] {
            marks.push(mark(
                estimator(EstimatorFigure::AmplitudeRatio),
                label,
                1.0 + bound * t::E7_AMPLITUDE_TOLERANCE,
            ));
        }
        marks.push(mark(
            estimator(EstimatorFigure::TrackingLimitHz),
            "paper:",
            t::E7_TRACKING_LIMIT_HZ,
        ));
        let (lo, hi) = t::E7_NOISE_OVER_REQUIREMENT;
        marks.push(mark(
            estimator(EstimatorFigure::NoiseOverRequirement),
            "check: from",
            lo,
        ));
        marks.push(mark(
            estimator(EstimatorFigure::NoiseOverRequirement),
            "check: to",
            hi,
        ));
    }
    marks
}

/// Runs one of the report's campaigns: `toml` appended to the report's
/// scenario, into `out/<name>` (scenario file `out/<name>.toml`).
fn run_campaign(
    args: &ReproduceConfig,
    name: &str,
    toml: &str,
    realizations: u64,
    observer: &dyn Observer,
) -> Result<CampaignSummary> {
    // The campaign creates and locks its own folder.
    let dir = args.out.join(name);
    let path = args.out.join(format!("{name}.toml"));
    let text = format!("{}{toml}", args.scenario.text());
    write_whole(&path, text.as_bytes())?;
    // The folder is the report's: a quick run's campaign (fewer
    // realisations, shorter E7) is replaced by a full one and back.
    let config = CampaignConfig {
        threads: args.threads,
        cancel: args.cancel.clone(),
        overwrite: true,
        marks: histogram_marks(),
        ..CampaignConfig::new(path, realizations, dir)
    };
    dfacs_montecarlo::run(&config, observer)?
        .summary
        .ok_or_else(|| ClaimsError::Internal(format!("the campaign {name} wrote no summary")))
}

/// The sine experiment of a step, if it is one.
fn sine_experiment(name: &str) -> Option<&'static Experiment> {
    [
        &force_injection::EXPERIMENT,
        &torque_injection::EXPERIMENT,
        &guidance::EXPERIMENT,
        &control_performance::EXPERIMENT,
    ]
    .into_iter()
    .find(|e| e.name == name)
}

/// The log rate of quick runs and of [`Logs::Light`].
const LIGHT_LOG_RATE_HZ: f64 = 0.01;

/// Runs one step on the report's scenario; in quick mode its run length
/// is a scenario edit (recorded in its files) and its logs are thinned.
fn run_step(args: &ReproduceConfig, step: &Step, observer: &dyn Observer) -> Result<StepReport> {
    let config = RunConfig {
        out: Some(args.out.join(step.name)),
        schemes: None,
        threads: args.threads,
        log_rate_hz: (args.quick || args.logs == Logs::Light).then_some(LIGHT_LOG_RATE_HZ),
        log_compression: Default::default(),
        cancel: args.cancel.clone(),
        overwrite: false,
        skip_logs: args.logs == Logs::None,
    };
    let sines = sine_experiment(step.name);
    let duration_key = match (sines, step.name) {
        (Some(e), _) => Some(format!("{}.duration_s", e.table)),
        (None, "jitter-requirement") => Some("simulation.duration_s".to_string()),
        (None, "estimator-run") => Some("experiments.estimator.duration_s".to_string()),
        _ => None,
    };
    let edits: Vec<Override> = match (args.quick, step.quick_duration_s, duration_key) {
        (true, Some(d), Some(key)) => vec![Override::new(&key, d).by("quick")],
        _ => Vec::new(),
    };
    let scenario = args.scenario.with_overrides(&edits)?;
    if let Some(experiment) = sines {
        let report = experiment.run(&scenario, &config, observer)?;
        return Ok(StepReport::Sine(Box::new(report)));
    }
    Ok(match step.name {
        "jitter-requirement" => {
            StepReport::Jitter(jitter_requirement::run(&scenario, &config, observer)?)
        }
        "crosstalk" => {
            StepReport::Crosstalk(crosstalk::run(&scenario, &config, crosstalk::POINTS)?)
        }
        "estimator-run" => StepReport::Estimator(estimator_run::run(&scenario, &config, observer)?),
        "opening-angle" => StepReport::OpeningAngle(opening_angle::run(&scenario, &config)?),
        other => unreachable!("unknown step {other}"),
    })
}

/// Every experiment's report, as the report's claims read them.
pub struct Reports {
    /// E1.
    pub force_injection: SineReport,
    /// E2.
    pub torque_injection: SineReport,
    /// E3.
    pub guidance: SineReport,
    /// E4.
    pub control_performance: SineReport,
    /// E5.
    pub jitter_requirement: JitterReport,
    /// E6.
    pub crosstalk: CrosstalkReport,
    /// E7.
    pub estimator_run: EstimatorReport,
    /// E8.
    pub opening_angle: OpeningAngleReport,
    /// The report's campaign (cross-talk ratio and isolation residual).
    pub campaign: CampaignSummary,
    /// E7 over independent noise realisations.
    pub campaign_e7: CampaignSummary,
    /// The regime figures the floor claims rest on.
    pub premises: Premises,
}

/// The regime figures of the claims, from exact budgets of the scenario.
#[derive(Clone, Debug)]
pub struct Premises {
    /// E1: thrust share of the simple scheme's F_y1 and F_z2 at 1-100 mHz,
    /// degraded thrust noise (the floor band of E1).
    pub e1_floor: Vec<SourceShare>,
    /// E2: the same for N_y2 and N_z1 at 15-25 mHz.
    pub e2_floor: Vec<SourceShare>,
}

impl Premises {
    /// The premises' figures on `scenario`.
    pub fn of(scenario: &Scenario) -> Result<Premises> {
        let share = |outputs: [Output; 2], band_hz| {
            let outputs = outputs.map(dfacs_dynamics::LoopOutput::from);
            premise::thrust_share(scenario, SchemeKind::Simple, &outputs, band_hz, true)
        };
        Ok(Premises {
            e1_floor: share([Output::F_y1, Output::F_z2], [1e-3, 0.1])?,
            e2_floor: share([Output::N_y2, Output::N_z1], [0.015, 0.025])?,
        })
    }
}

/// One step's report.
enum StepReport {
    Sine(Box<SineReport>),
    Jitter(JitterReport),
    Crosstalk(CrosstalkReport),
    Estimator(EstimatorReport),
    OpeningAngle(OpeningAngleReport),
}

/// The claims of the paper, each with its checks and verdict, from the
/// experiments' reports.
pub fn claims(r: &Reports) -> Vec<Claim> {
    vec![
        e1(&r.force_injection, &r.premises.e1_floor),
        e2(&r.torque_injection, &r.premises.e2_floor),
        e3(&r.guidance),
        e4(&r.control_performance),
        e5(&r.jitter_requirement),
        e6(&r.crosstalk),
        e7(&r.estimator_run, &r.campaign_e7),
        e8(&r.opening_angle),
    ]
}

/// The reports of the steps, in [`STEPS`] order, and the campaigns'.
fn collect(
    steps: Vec<StepReport>,
    campaign: CampaignSummary,
    campaign_e7: CampaignSummary,
    premises: Premises,
) -> Result<Reports> {
    let mismatch = || ClaimsError::Internal("the steps' reports are not E1-E8 in order".into());
    let mut it = steps.into_iter();
    let mut sine = || match it.next() {
        Some(StepReport::Sine(r)) => Ok(*r),
        _ => Err(mismatch()),
    };
    let (force_injection, torque_injection, guidance, control_performance) =
        (sine()?, sine()?, sine()?, sine()?);
    match (it.next(), it.next(), it.next(), it.next()) {
        (
            Some(StepReport::Jitter(jitter_requirement)),
            Some(StepReport::Crosstalk(crosstalk)),
            Some(StepReport::Estimator(estimator_run)),
            Some(StepReport::OpeningAngle(opening_angle)),
        ) => Ok(Reports {
            force_injection,
            torque_injection,
            guidance,
            control_performance,
            jitter_requirement,
            crosstalk,
            estimator_run,
            opening_angle,
            campaign,
            campaign_e7,
            premises,
        }),
        _ => Err(mismatch()),
    }
}

/// The scenario (name, hash) of the reproduce report in `dir`, if it
/// holds one.
fn report_scenario(dir: &std::path::Path) -> Option<(String, String)> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let summary: serde_json::Value = serde_json::from_str(&text).ok()?;
    if summary.get("experiment")?.as_str()? != "reproduce" {
        return None;
    }
    let scenario = summary.get("scenario")?;
    Some((
        scenario.get("name")?.as_str()?.to_string(),
        scenario.get("hash")?.as_str()?.to_string(),
    ))
}

/// The folder `dfacs reproduce` writes to by default: `out/reproduce` for
/// the embedded nominal scenario, `out/reproduce-<name>` for any other, so
/// reports of two scenarios do not replace each other.
pub fn default_out(scenario: &Scenario) -> PathBuf {
    if scenario.hash() == Scenario::nominal().hash() {
        PathBuf::from("out/reproduce")
    } else {
        let name: String = scenario
            .name()
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' {
                    c
                } else {
                    '-'
                }
            })
            .collect();
        PathBuf::from(format!("out/reproduce-{name}"))
    }
}

/// Runs every experiment and both campaigns into `args.out`, then writes
/// `report.md`, `report.html` and `summary.json`; returns the claims with
/// their verdicts.
pub fn run(args: &ReproduceConfig, observer: &dyn Observer) -> Result<Vec<Claim>> {
    if args.scenario.montecarlo().is_some() {
        return Err(ClaimsError::Scenario(dfacs_scenario::ScenarioError {
            kind: dfacs_scenario::ErrorKind::Inconsistent,
            file: args.scenario.source().to_string(),
            key: None,
            value: None,
            line: None,
            origin: None,
            message: "a [montecarlo] section: expected a scenario without one (reproduce \
                      appends its own campaigns)"
                .into(),
        }));
    }
    // A folder of another run is refused unless `overwrite`, and so is the
    // report of another scenario (`--scenario lpf.toml` into the nominal
    // report's folder would replace it); the files of an earlier run go at
    // the first write (each experiment's and campaign's folder clears its
    // own). `summary.json` says whose the folder is and whether the run
    // finished.
    if !args.overwrite {
        if let Some((name, hash)) = report_scenario(&args.out) {
            if hash != args.scenario.hash() {
                return Err(ClaimsError::Setting(dfacs_output::error::Setting::new(
                    "out",
                    args.out.display(),
                    format!(
                        "holds the report of scenario `{name}` ({hash}), not of `{}`: \
                         choose another folder, or pass `overwrite` to replace it",
                        args.scenario.name()
                    ),
                )));
            }
        }
    }
    let _out = dfacs_output::open_run_dir(&args.out, "reproduce", args.overwrite)?;
    write_summary(&args.out, &args.scenario, args.quick, "incomplete", &[])?;
    let mut timings = Vec::new();
    let start = Instant::now();
    let mut step_reports = Vec::new();
    for step in &STEPS {
        let t = Instant::now();
        observer.note(&format!("{} {} ...", step.label, step.name));
        let report =
            run_step(args, step, observer).in_step(|| format!("{} {}", step.label, step.name))?;
        step_reports.push(report);
        timings.push((
            format!("{} {}", step.label, step.name),
            t.elapsed().as_secs_f64(),
        ));
    }
    let t = Instant::now();
    observer.note("campaign ...");
    let n = if args.quick {
        16
    } else {
        CAMPAIGN_REALIZATIONS
    };
    let campaign = run_campaign(args, "campaign", CAMPAIGN_TOML, n, observer)
        .in_step(|| "the report's campaign".into())?;
    timings.push(("campaign".into(), t.elapsed().as_secs_f64()));
    let t = Instant::now();
    observer.note("E7 campaign ...");
    let n = if args.quick {
        2
    } else {
        E7_CAMPAIGN_REALIZATIONS
    };
    // The experiment's own length, or its quick one.
    let e7_step = STEPS
        .iter()
        .find(|s| s.name == "estimator-run")
        .expect("E7 is a step");
    let duration_s = match (args.quick, e7_step.quick_duration_s) {
        (true, Some(d)) => d,
        _ => args.scenario.experiments().estimator_duration_s,
    };
    let campaign_e7 = run_campaign(
        args,
        "campaign-e7",
        &e7_campaign_toml(duration_s),
        n,
        observer,
    )
    .in_step(|| "the E7 campaign".into())?;
    timings.push(("E7 campaign".into(), t.elapsed().as_secs_f64()));
    timings.push(("total".into(), start.elapsed().as_secs_f64()));
    let premises = Premises::of(&args.scenario).in_step(|| "the claims' premises".into())?;
    let reports = collect(step_reports, campaign, campaign_e7, premises)?;
    let claims = claims(&reports);
    let campaign = campaign_lines(&reports.campaign, &reports.campaign_e7);
    // The figures: each experiment's folder, then the campaigns'.
    let folders: Vec<(String, &str)> = STEPS
        .iter()
        .map(|step| (format!("{} {}", step.label, step.name), step.name))
        .chain([
            ("campaign".to_string(), "campaign"),
            ("E7 campaign".to_string(), "campaign-e7"),
        ])
        .collect();
    write_reports(
        &args.out,
        &args.scenario,
        &claims,
        &campaign,
        &timings,
        args.quick,
        &folders,
    )?;
    write_summary(&args.out, &args.scenario, args.quick, "complete", &claims)?;
    Ok(claims)
}
