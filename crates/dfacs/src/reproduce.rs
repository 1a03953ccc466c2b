//! `dfacs reproduce`: every experiment of the paper (E1-E8) on the embedded
//! scenario and two small Monte Carlo campaigns (E6's cross-talk ratio and
//! E8's isolation residual over dispersed coefficients and opening angles;
//! E7 over independent noise realisations, whose medians give E7's
//! verdict), then `report.md` and `report.html` (SVGs inline): one row per
//! claim with the paper's statement, the figure measured here and a
//! verdict, the campaigns' quantiles, then the figures.
//!
//! A verdict is `holds` when every decided check of the claim passes,
//! `partly` when some do, `does not hold` when none does (`inconclusive` if
//! none can be decided: a check is left undecided when the run cannot
//! resolve what it tests, e.g. a line below the noise), and `premise not
//! met` when every failed check rests on a premise of the paper that the
//! scenario does not meet (E1's and E2's floors need thrust-driven S/C
//! jitter to set the suspension commands, E5's factors a jitter the thrust
//! noise can reach: [`dfacs_experiments::premise`]), so a regime the paper
//! assumed is kept apart from a disagreement. The checks and
//! their thresholds are printed under the table, so a reader can disagree
//! with a threshold and still use the numbers. `--quick` shortens every run (for tests and a
//! first look; the figures are then noisier and the verdicts indicative).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use dfacs_experiments::crosstalk::{CrosstalkReport, TmCrosstalk};
use dfacs_experiments::estimator_run::EstimatorReport;
use dfacs_experiments::jitter_requirement::JitterReport;
use dfacs_experiments::opening_angle::{OpeningAngleReport, ResidualRow};
use dfacs_experiments::premise::{self, SourceShare};
use dfacs_experiments::{
    control_performance, crosstalk, estimator_run, force_injection, guidance, jitter_requirement,
    opening_angle, torque_injection, Cancel, Experiment, LineReport, Observer, OutputReport,
    RunConfig, SineReport,
};
use dfacs_geometry::SchemeKind;
use dfacs_montecarlo::records::{CampaignSummary, MetricQuantiles};
use dfacs_montecarlo::CampaignConfig;
use dfacs_output::write_whole;
use dfacs_scenario::{Override, Scenario};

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
        ..CampaignConfig::new(path, realizations, dir)
    };
    dfacs_montecarlo::run(&config, observer)?
        .summary
        .ok_or_else(|| anyhow::anyhow!("internal: the campaign {name} wrote no summary"))
}

/// The campaigns' quantiles as report lines.
fn campaign_lines(s: &CampaignSummary, e7: &CampaignSummary) -> Vec<String> {
    let q = |m: &MetricQuantiles, pick: fn(&MetricQuantiles) -> Option<f64>| {
        pick(m).unwrap_or(f64::NAN)
    };
    let mut lines = vec![format!(
        "{} realisations ({} failed): opening angle U(59, 61) deg; C_xy, C_xz ~ N(1e-3, 3e-4), C_xphi ~ N(5e-3, 1.5e-3) m/rad, truncated at 0; simple scheme for the cross-talk.",
        s.n_realizations,
        s.failed
    )];
    for (name, m) in &s.metrics {
        let scale = if name.starts_with("crosstalk") || name == "isolation_residual" {
            100.0
        } else {
            1.0
        };
        lines.push(format!(
            "`{name}` (%): 5 % {:.3}, 25 % {:.3}, median {:.3}, 75 % {:.3}, 95 % {:.3}",
            scale * q(m, |m| m.p5),
            scale * q(m, |m| m.p25),
            scale * q(m, |m| m.p50),
            scale * q(m, |m| m.p75),
            scale * q(m, |m| m.p95),
        ));
    }
    lines.push(format!(
        "E7 campaign (`campaign-e7/`): {} noise realisations ({} failed) of `dfacs estimator-run`, optimal scheme.",
        e7.n_realizations,
        e7.failed
    ));
    for (name, m) in &e7.metrics {
        let (scale, unit) = if name.ends_with("_hz") {
            (1e3, " (mHz)")
        } else {
            (1.0, "")
        };
        lines.push(format!(
            "`{name}`{unit}: 5 % {:.3}, median {:.3}, 95 % {:.3}",
            scale * q(m, |m| m.p5),
            scale * q(m, |m| m.p50),
            scale * q(m, |m| m.p95),
        ));
    }
    lines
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

/// Runs one step on the report's scenario; in quick mode its run length
/// is a scenario edit (recorded in its files) and its logs are thinned.
fn run_step(args: &ReproduceConfig, step: &Step, observer: &dyn Observer) -> Result<StepReport> {
    let config = RunConfig {
        out: Some(args.out.join(step.name)),
        schemes: None,
        threads: args.threads,
        log_rate_hz: args.quick.then_some(0.01),
        log_compression: Default::default(),
        cancel: args.cancel.clone(),
        overwrite: false,
    };
    let sines = sine_experiment(step.name);
    let duration_key = match (sines, step.name) {
        (Some(e), _) => Some(format!("{}.duration_s", e.table)),
        (None, "jitter-requirement") => Some("simulation.duration_s".to_string()),
        (None, "estimator-run") => Some("experiments.estimator.duration_s".to_string()),
        _ => None,
    };
    let edits: Vec<Override> = match (args.quick, step.quick_duration_s, duration_key) {
        (true, Some(d), Some(key)) => vec![Override::new(&key, d).by("--quick")],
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

/// A claim of the paper, its measured figure and the checks behind the verdict.
#[derive(Clone, Debug)]
pub struct Claim {
    /// The experiment's number (`E1`).
    pub label: &'static str,
    /// What was run.
    pub experiment: &'static str,
    /// The paper's statement.
    pub paper: &'static str,
    /// The figures measured here.
    pub measured: String,
    /// Each check's text and outcome: `None` when the run cannot decide it
    /// (e.g. a line below the noise's resolution), left out of the verdict.
    pub checks: Vec<(String, Option<bool>)>,
    /// The paper's premises some checks rest on, met or not by the scenario.
    pub premises: Vec<Premise>,
}

/// A condition of the paper's regime that some of a claim's checks rest on.
#[derive(Clone, Debug)]
pub struct Premise {
    /// What it is, its figure and whether it is met.
    pub text: String,
    /// Whether the scenario meets it (false when its figure is not finite).
    pub met: bool,
    /// The indices in [`Claim::checks`] of the checks that rest on it.
    pub checks: Vec<usize>,
}

/// The S/C-jitter share (the part of an output's power that does not come
/// from its own suspension loop) at or above which S/C jitter sets it: the
/// premise of the floor claims.
pub const JITTER_DOMINATES: f64 = 0.5;

impl Claim {
    /// The claim as `dfacs reproduce` prints it: label, verdict, figures.
    pub fn line(&self) -> String {
        format!("{} {:<16} {}", self.label, self.verdict(), self.measured)
    }

    /// `holds`, `partly`, `does not hold`, `inconclusive` (no check
    /// decided) or `premise not met` (every failed check rests on a premise
    /// the scenario does not meet).
    pub fn verdict(&self) -> &'static str {
        let failed: Vec<usize> = (0..self.checks.len())
            .filter(|&i| self.checks[i].1 == Some(false))
            .collect();
        let excused = |i: &usize| self.premises.iter().any(|p| !p.met && p.checks.contains(i));
        if !failed.is_empty() && failed.iter().all(excused) {
            return "premise not met";
        }
        let decided: Vec<bool> = self.checks.iter().filter_map(|(_, ok)| *ok).collect();
        let passed = decided.iter().filter(|ok| **ok).count();
        if decided.is_empty() {
            "inconclusive"
        } else if passed == decided.len() {
            "holds"
        } else if passed > 0 {
            "partly"
        } else {
            "does not hold"
        }
    }
}

/// A decided check.
fn check(text: impl Into<String>, ok: bool) -> (String, Option<bool>) {
    (text.into(), Some(ok))
}

/// The largest of `values`; NaN if there is none or any is not finite (so
/// a check on missing data fails instead of passing on a default).
fn max_of(values: impl IntoIterator<Item = f64>) -> f64 {
    let mut any = false;
    let mut m = f64::NEG_INFINITY;
    for v in values {
        if !v.is_finite() {
            return f64::NAN;
        }
        any = true;
        m = m.max(v);
    }
    if any {
        m
    } else {
        f64::NAN
    }
}

/// The injection lines of one output of one scheme in an E1-E4 report.
fn lines<'a>(s: &'a SineReport, scheme: &str, output: &str) -> Vec<&'a LineReport> {
    s.output(scheme, output)
        .map(|o| o.injections.iter().collect())
        .unwrap_or_default()
}

/// Largest peak-to-floor over `outputs` and every line of `scheme`
/// (NaN if an output has no lines).
fn max_peak(s: &SineReport, scheme: &str, outputs: &[&str]) -> f64 {
    if outputs.iter().any(|o| lines(s, scheme, o).is_empty()) {
        return f64::NAN;
    }
    max_of(
        outputs
            .iter()
            .flat_map(|o| lines(s, scheme, o))
            .map(|l| l.peak_to_floor),
    )
}

/// Largest analytic line amplitude (`|H| x amplitude`) over `outputs`, per
/// line axis (X, Y, Z order of the summary).
fn analytic_per_line(s: &SineReport, scheme: &str, outputs: &[&str], axis: &str) -> f64 {
    max_of(outputs.iter().map(|o| {
        lines(s, scheme, o)
            .into_iter()
            .find(|l| l.axis == axis)
            .map(|l| l.analytic_amplitude)
            .unwrap_or(f64::NAN)
    }))
}

/// Largest, over the lines, of the optimal scheme's analytic amplitude in
/// any of `outputs` over the simple scheme's: the isolation the exact
/// response shows, free of noise.
fn analytic_isolation(s: &SineReport, scheme: &str, outputs: &[&str], axes: &[&str]) -> f64 {
    max_of(axes.iter().map(|a| {
        analytic_per_line(s, scheme, outputs, a) / analytic_per_line(s, "simple", outputs, a)
    }))
}

/// Peak-to-floor of `output` at the line on `axis`.
fn peak_at(s: &SineReport, scheme: &str, output: &str, axis: &str) -> f64 {
    lines(s, scheme, output)
        .into_iter()
        .find(|l| l.axis == axis)
        .map(|l| l.peak_to_floor)
        .unwrap_or(f64::NAN)
}

const SUSPENSION: [&str; 10] = [
    "F_y1", "F_z1", "N_x1", "N_y1", "N_z1", "F_y2", "F_z2", "N_x2", "N_y2", "N_z2",
];
/// A line is visible above this peak-to-floor ratio, gone below `GONE`.
const VISIBLE: f64 = 3.0;
const GONE: f64 = 2.0;

/// The noise floor's RMS of `output` over a band, injection lines left out
/// (`band`: the report's 1-100 mHz or 15-25 mHz figure).
fn floor_rms(s: &SineReport, scheme: &str, output: &str, band: fn(&OutputReport) -> f64) -> f64 {
    s.output(scheme, output).map_or(f64::NAN, band)
}

/// [`OutputReport::floor_rms_1_100_mhz`].
fn band_1_100(o: &OutputReport) -> f64 {
    o.floor_rms_1_100_mhz
}

/// [`OutputReport::floor_rms_15_25_mhz`].
fn band_15_25(o: &OutputReport) -> f64 {
    o.floor_rms_15_25_mhz
}

/// A floor the paper calls "significantly" lower: at most this fraction of
/// the simple scheme's (the band RMS's own sampling error is about 1 %).
const SIGNIFICANT: f64 = 0.9;

/// The isolation the paper means by "zero": the optimal scheme's exact line
/// amplitude at most this fraction of the simple scheme's.
const ISOLATED: f64 = 1e-9;

/// How close a measured optimal/simple floor ratio must be to the premise's
/// prediction, `sqrt(own-loop share)`, for an unmet premise to explain a
/// failed floor check (the schemes share the y and angular loops, so the
/// isolating scheme leaves the own-loop part: 3 % in the exact budgets).
const PREDICTION_TOLERANCE: f64 = 0.05;

/// The premise of the floor check `check` of one output: S/C jitter sets
/// the simple scheme's floor (its jitter share at least
/// [`JITTER_DOMINATES`]; the thrust share, the paper's stated cause, is
/// printed beside it). It explains the check's failure only when every
/// measured optimal/simple floor ratio in `ratios` is finite and what the
/// regime predicts, `sqrt(own-loop share)`, within
/// [`PREDICTION_TOLERANCE`]: missing data, or a floor the premise does not
/// account for (one raised by isolation), fails whatever the regime.
fn floor_premise(share: Option<&SourceShare>, ratios: &[f64], check: usize) -> Premise {
    let Some(share) = share else {
        return Premise {
            text: "no exact-budget share: not evaluated".into(),
            met: true,
            checks: Vec::new(),
        };
    };
    let met = share.jitter() >= JITTER_DOMINATES;
    let predicted = share.own_loop.sqrt();
    let consistent = !ratios.is_empty()
        && ratios
            .iter()
            .all(|r| r.is_finite() && (r / predicted - 1.0).abs() < PREDICTION_TOLERANCE);
    let measured: Vec<String> = ratios.iter().map(|r| format!("{r:.3}")).collect();
    let [lo, hi] = share.band_hz;
    Premise {
        text: format!(
            "S/C jitter sets the simple scheme's {} floor: exact-budget shares at {}-{} mHz, \
             degraded: {} (jitter needed >= {JITTER_DOMINATES}): {}; isolation leaves \
             sqrt(own loop) = {predicted:.3} of it, measured {}",
            share.output,
            1e3 * lo,
            1e3 * hi,
            share.describe(),
            if met { "met" } else { "not met" },
            measured.join(", ")
        ),
        met,
        checks: if consistent { vec![check] } else { Vec::new() },
    }
}

/// The premise of an E5 factor: the non-thrust jitter along `axis` at
/// 20 mHz is below the curve (`ratio` < 1), so some factor on the `kind`
/// thrust noise can bring the jitter to it; rests check `check`.
fn reach_premise(axis: &str, kind: &str, ratio: f64, check: usize) -> Premise {
    // A missing figure (NaN) is not an unmet premise: it excuses nothing.
    let met = ratio < 1.0 || ratio.is_nan();
    Premise {
        text: format!(
            "a {kind} factor can reach the curve: non-thrust {axis} jitter at 20 mHz \
             {ratio:.2} x the curve (needed < 1): {}",
            if met { "met" } else { "not met" }
        ),
        met,
        checks: if ratio.is_finite() {
            vec![check]
        } else {
            Vec::new()
        },
    }
}

fn e1(s: &SineReport, floor: &[SourceShare]) -> Claim {
    // Simple never commands F_z1 (identically zero, no peak/floor): the
    // largest over the commands it does use, NaN if it uses none.
    let simple: Vec<f64> = ["X", "Y", "Z"]
        .iter()
        .map(|a| {
            max_of(
                SUSPENSION
                    .iter()
                    .map(|o| peak_at(s, "simple", o, a))
                    .filter(|v| v.is_finite()),
            )
        })
        .collect();
    let opt = max_peak(s, "optimal", &SUSPENSION);
    let nl = max_peak(s, "optimal-no-lever", &SUSPENSION);
    let axes = ["X", "Y", "Z"];
    let exact = max_of(
        ["optimal", "optimal-no-lever"].map(|k| analytic_isolation(s, k, &SUSPENSION, &axes)),
    );
    let rms = |scheme: &str, o: &str| floor_rms(s, scheme, o, band_1_100);
    let ratios = |o: &str| ["optimal", "optimal-no-lever"].map(|k| rms(k, o) / rms("simple", o));
    let lower = |o: &str| ratios(o).iter().all(|r| *r < SIGNIFICANT);
    let share = |o: &str| floor.iter().find(|f| f.output == o);
    Claim {
        premises: vec![
            floor_premise(share("F_y1"), &ratios("F_y1"), 3),
            floor_premise(share("F_z2"), &ratios("F_z2"), 4),
        ],
        label: "E1",
        experiment: "force injection (1 uN at 10/20/30 mHz along X/Y/Z, degraded thrust noise)",
        paper: "simple: lines in the suspension commands (F_y1, F_z2); both optimal: lines gone and, besides the injections, the 1-100 mHz force level significantly lower",
        measured: format!(
            "simple peak/floor per axis {:.1}/{:.1}/{:.1}; optimal max {opt:.2}, no-lever max {nl:.2}; \
             exact line amplitude optimal/simple {exact:.1e}; 1-100 mHz floor RMS (lines left out) \
             F_y1 {:.2e} -> {:.2e} N, F_z2 {:.2e} -> {:.2e} N (simple -> optimal; no-lever {:.2e}, {:.2e} N)",
            simple[0], simple[1], simple[2],
            rms("simple", "F_y1"), rms("optimal", "F_y1"),
            rms("simple", "F_z2"), rms("optimal", "F_z2"),
            rms("optimal-no-lever", "F_y1"), rms("optimal-no-lever", "F_z2"),
        ),
        checks: vec![
            check(format!("simple: every line >= {VISIBLE} x floor in some suspension command"), simple.iter().all(|v| *v >= VISIBLE)),
            check(format!("optimal and no-lever: every line < {GONE} x floor"), opt < GONE && nl < GONE),
            check(format!("optimal and no-lever: exact line amplitudes <= {ISOLATED:.0e} of simple's in every suspension command"), exact <= ISOLATED),
            check("optimal and no-lever: 1-100 mHz floor RMS (lines left out) of F_y1 at least 10 % below simple's", lower("F_y1")),
            check("optimal and no-lever: 1-100 mHz floor RMS (lines left out) of F_z2 at least 10 % below simple's", lower("F_z2")),
        ],
    }
}

fn e2(s: &SineReport, shares: &[SourceShare]) -> Claim {
    let nl = max_peak(s, "optimal-no-lever", &["F_y1", "F_z2"]);
    let opt = max_peak(s, "optimal", &SUSPENSION);
    let simple_ang = max_peak(s, "simple", &["N_y2", "N_z1"]);
    let opt_ang = max_peak(s, "optimal", &["N_y2", "N_z1"]);
    let axes = ["X", "Y", "Z"];
    let exact = analytic_isolation(s, "optimal", &SUSPENSION, &axes);
    let floor = |scheme: &str, o: &str| floor_rms(s, scheme, o, band_15_25);
    let ratio = |o: &str| floor("optimal", o) / floor("simple", o);
    let share = |o: &str| shares.iter().find(|f| f.output == o);
    Claim {
        premises: vec![
            floor_premise(share("N_y2"), &[ratio("N_y2")], 4),
            floor_premise(share("N_z1"), &[ratio("N_z1")], 5),
        ],
        label: "E2",
        experiment: "torque injection (1 uN m about X/Y/Z at 10/20/30 mHz)",
        paper: "no-lever leaves lever-arm lines in F_y1, F_z2; full optimal removes them; optimal angular rows remove the N_y2, N_z1 lines and significantly lower their floor around 20 mHz",
        measured: format!(
            "no-lever F_y1/F_z2 max peak/floor {nl:.1}; optimal max over all {opt:.2}; exact line amplitude optimal/simple {exact:.1e}; \
             N_y2/N_z1 max simple {simple_ang:.1} -> optimal {opt_ang:.2}; 15-25 mHz floor RMS (lines left out) optimal/simple {:.3} (N_y2), {:.3} (N_z1)",
            ratio("N_y2"),
            ratio("N_z1"),
        ),
        checks: vec![
            check(format!("no-lever: a line >= {VISIBLE} x floor in F_y1 or F_z2"), nl >= VISIBLE),
            check(format!("optimal: every line < {GONE} x floor"), opt < GONE),
            check(format!("optimal: exact line amplitudes <= {ISOLATED:.0e} of simple's in every suspension command"), exact <= ISOLATED),
            check(format!("N_y2/N_z1: simple >= {VISIBLE}, optimal < {GONE}"), simple_ang >= VISIBLE && opt_ang < GONE),
            check("N_y2: optimal 15-25 mHz floor RMS (lines left out) at least 10 % below simple's", ratio("N_y2") < SIGNIFICANT),
            check("N_z1: optimal 15-25 mHz floor RMS (lines left out) at least 10 % below simple's", ratio("N_z1") < SIGNIFICANT),
        ],
    }
}

/// Below this signal-to-noise ratio a fitted line amplitude cannot be
/// compared with the analytic one: the check is left undecided.
const RESOLVED_SNR: f64 = 3.0;

fn e3(s: &SineReport) -> Claim {
    let duration_s = s.duration_s;
    let line = |scheme: &str, output: &str| -> (f64, f64, f64) {
        lines(s, scheme, output)
            .into_iter()
            .find(|l| l.axis == "Phi")
            .map(|l| (l.amplitude, l.analytic_amplitude, l.floor_asd))
            .unwrap_or((f64::NAN, f64::NAN, f64::NAN))
    };
    let mut checks = Vec::new();
    let mut parts = Vec::new();
    for output in ["F_y1", "N_z2"] {
        let (_, simple_exact, _) = line("simple", output);
        let (_, optimal_exact, _) = line("optimal", output);
        checks.push(check(
            format!("{output}: the optimal scheme's exact 0.3 mHz response within 1 % of the simple scheme's, and nonzero"),
            optimal_exact > 0.0 && (optimal_exact / simple_exact - 1.0).abs() < 0.01,
        ));
        for scheme in ["simple", "optimal"] {
            let (amp, analytic, floor) = line(scheme, output);
            // A least-squares sine over T seconds in noise of one-sided
            // PSD S has an amplitude error of about sqrt(S / T) (S from the
            // floor bins beside the line, an approximation for red noise).
            let sigma = floor / duration_s.sqrt();
            let snr = analytic / sigma;
            parts.push(format!(
                "{output} {scheme} fitted {amp:.2e} (exact {analytic:.2e}, SNR {snr:.1})"
            ));
            let text = format!(
                "{output} {scheme}: the fitted 0.3 mHz amplitude within 3 sigma of |H| x 1 nrad"
            );
            checks.push(if snr >= RESOLVED_SNR {
                check(text, (amp - analytic).abs() <= 3.0 * sigma)
            } else {
                (
                    format!("{text} (undecided: SNR {snr:.1} < {RESOLVED_SNR}, the line is below this run's resolution)"),
                    None,
                )
            });
        }
    }
    Claim {
        premises: Vec::new(),
        label: "E3",
        experiment: "attitude guidance (1 nrad about X/Y/Z at 0.1/0.2/0.3 mHz)",
        paper: "the suspension still responds (F_y1, N_z2 oscillate at 0.3 mHz): the TMs follow the S/C",
        measured: parts.join("; "),
        checks,
    }
}

/// E4's bands, Hz.
const E4_BANDS_HZ: [(f64, f64); 5] = [
    (1e-3, 3e-3),
    (3e-3, 1e-2),
    (1e-2, 3e-2),
    (3e-2, 1e-1),
    (1e-1, 1.0),
];

fn e4(s: &SineReport) -> Claim {
    let freq_hz = &s.asd.freq_hz;
    let mut checks = Vec::new();
    let mut parts = Vec::new();
    for output in ["y1", "theta2", "phi1"] {
        let (Some(o), Some(si)) = (
            s.asd.column("optimal", output),
            s.asd.column("simple", output),
        ) else {
            checks.push(check(
                format!("{output}: both schemes' spectra present"),
                false,
            ));
            continue;
        };
        // Per log band: a median over linear bins 1 mHz-1 Hz would be
        // 90 % bins above 0.1 Hz, outside the drag-free band's interest.
        let band_median = |lo: f64, hi: f64| {
            let mut ratios: Vec<f64> = freq_hz
                .iter()
                .zip(o.iter().zip(si))
                .filter(|(f, _)| **f >= lo && **f < hi)
                .map(|(_, (a, b))| a / b)
                .collect();
            if ratios.is_empty() || ratios.iter().any(|v| !v.is_finite()) {
                return f64::NAN;
            }
            ratios.sort_by(f64::total_cmp);
            ratios[ratios.len() / 2]
        };
        // The band whose median deviates most (signed; NaN wins).
        let (deviation, worst_band) = E4_BANDS_HZ
            .iter()
            .map(|&(lo, hi)| (band_median(lo, hi) - 1.0, (lo, hi)))
            .fold((0.0, (0.0, 0.0)), |a: (f64, (f64, f64)), b| {
                if a.0.is_nan() || !(b.0.is_nan() || b.0.abs() > a.0.abs()) {
                    a
                } else {
                    b
                }
            });
        let worst = deviation.abs();
        parts.push(format!(
            "{output} median optimal/simple, worst band {:+.1} % ({:.0}-{:.0} mHz)",
            100.0 * deviation,
            1e3 * worst_band.0,
            1e3 * worst_band.1
        ));
        checks.push(check(
            format!("{output}: median optimal/simple ASD ratio within 10 % of 1 in every band 1-3-10-30-100-1000 mHz"),
            worst < 0.1,
        ));
    }
    Claim {
        premises: Vec::new(),
        label: "E4",
        experiment: "control performance (TM-to-S/C jitter y1, theta2, phi1)",
        paper: "the simple and optimal schemes' jitter spectra match",
        measured: parts.join("; "),
        checks,
    }
}

/// E5's claim from a `dfacs jitter-requirement` report (its verdict and
/// figures, as `dfacs reproduce` and the subcommand's summary print them).
pub fn e5(s: &JitterReport) -> Claim {
    let cal = &s.calibration;
    let (f, t) = (cal.force_factor, cal.torque_factor);
    // Non-thrust jitter at 20 mHz over the curve: below 1, some factor on
    // the thrust noise brings the jitter to the curve.
    let reach = |axis: &str, thrust_fraction: f64| {
        s.at_20_mhz
            .get(&format!("{axis}_nominal"))
            .map_or(f64::NAN, |a| {
                a.budget_asd * (1.0 - thrust_fraction).max(0.0).sqrt() / a.requirement
            })
    };
    let near = |v: f64, paper: f64| v.is_finite() && v / paper < 1.5 && paper / v < 1.5;
    let z = s
        .at_20_mhz
        .get("Z_nominal")
        .map_or(f64::NAN, |a| a.budget_asd);
    Claim {
        premises: vec![
            reach_premise("Z", "force", reach("Z", cal.force_factor_thrust_fraction_at_20_mhz), 0),
            reach_premise("Phi", "torque", reach("Phi", cal.torque_factor_thrust_fraction_at_20_mhz), 1),
        ],
        label: "E5",
        experiment: "S/C jitter vs requirement (nominal and degraded thrust noise)",
        paper: "the degraded case (thrust noise x4.5 forces, x2.5 torques) meets the jitter requirement at ~20 mHz",
        measured: format!(
            "factors bringing the jitter to the stand-in curve at 20 mHz: forces {}, torques {t:.1}; nominal Z jitter at 20 mHz {z:.2e} m/sqrt(Hz) (curve 2e-9)",
            if f.is_finite() { format!("{f:.2}") } else { "none (non-thrust noise alone exceeds the curve)".into() }
        ),
        checks: vec![
            check("force factor within x1.5 of 4.5", near(f, 4.5)),
            check("torque factor within x1.5 of 2.5", near(t, 2.5)),
        ],
    }
}

/// E6's claim from a `dfacs crosstalk` report.
pub fn e6(s: &CrosstalkReport) -> Claim {
    let tm = |scheme: &str, k: &str| s.schemes.get(scheme).and_then(|t| t.get(k));
    let total = |t: Option<&TmCrosstalk>, pick: fn(&TmCrosstalk) -> Option<f64>| {
        t.and_then(pick).unwrap_or(f64::NAN)
    };
    let mut parts = Vec::new();
    let mut suppressed = true;
    let mut near_paper = true;
    for k in ["tm1", "tm2"] {
        let simple = tm("simple", k);
        let opt = tm("optimal", k);
        let at30 = total(simple, |t| t.total_ratio_at_30_mhz);
        parts.push(format!(
            "{k}: simple, all coefficients together, max {:.1} % over 10-100 mHz (at {:.0} mHz; \
             largest single coefficient {}, {:.1} %), {:.1} % at 30 mHz, peak over 1-100 mHz {:.1} % at {:.1} mHz; \
             optimal max {:.1e}",
            100.0 * total(simple, |t| t.total_max_ratio_10_100_mhz),
            1e3 * total(simple, |t| t.total_freq_of_max_hz),
            simple.and_then(|t| t.dominant.as_deref()).unwrap_or("-"),
            100.0 * simple.map_or(f64::NAN, |t| t.max_ratio_10_100_mhz),
            100.0 * at30,
            100.0 * total(simple, |t| t.total_peak_ratio_1_100_mhz),
            1e3 * total(simple, |t| t.total_peak_freq_hz),
            total(opt, |t| t.total_max_ratio_10_100_mhz),
        ));
        suppressed &= total(opt, |t| t.total_ratio_at_30_mhz) <= 1e-6 * at30;
        near_paper &= at30 > 0.05 && at30 < 0.2;
    }
    let dominant_ok = ["tm1", "tm2"].iter().all(|k| {
        matches!(
            tm("simple", k).and_then(|t| t.dominant.as_deref()),
            Some("C_xz") | Some("C_xphi")
        )
    });
    Claim {
        premises: Vec::new(),
        label: "E6",
        experiment: "cross-talk budget (paper coefficients, S/C jitter at the requirement curves)",
        paper: "simple: up to ~10 % of the TM acceleration budget near 30 mHz, C_xz and C_xphi dominating; optimal: numerical noise",
        measured: parts.join("; "),
        checks: vec![
            check("optimal <= 1e-6 of simple at 30 mHz", suppressed),
            check("simple at 30 mHz between 5 % and 20 % of the requirement", near_paper),
            check("simple dominated by C_xz or C_xphi", dominant_ok),
        ],
    }
}

/// E7 from the single run (`dfacs estimator-run`, the figures) and the
/// verdict from the campaign's medians over independent noise.
fn e7(s: &EstimatorReport, campaign: &CampaignSummary) -> Claim {
    let ratio = s.amplitude_ratio;
    let limit = s.tracking_limit_hz;
    let noise = s.noise_over_requirement;
    let q = |metric: &str, p: &str| {
        campaign
            .metrics
            .get(&format!("estimator:tm1_{metric}"))
            .and_then(|m| match p {
                "p5" => m.p5,
                "p50" => m.p50,
                "p95" => m.p95,
                _ => None,
            })
            .unwrap_or(f64::NAN)
    };
    let n = campaign.recorded;
    let (m_ratio, m_limit, m_noise) = (
        q("amplitude_ratio", "p50"),
        q("tracking_limit_hz", "p50"),
        q("noise_over_requirement", "p50"),
    );
    Claim {
        premises: Vec::new(),
        label: "E7",
        experiment: "acceleration estimator (0.1 pN sine on TM1 at 0.1 mHz)",
        paper: "the estimator recovers the sine and matches the true differential acceleration below 0.6 mHz, where its noise is 5-6 x the requirement; GRS then LDWS sensing noise dominate above",
        measured: format!(
            "seed {}: amplitude ratio {ratio:.3}, tracking limit {:.2} mHz, noise / requirement {noise:.1}; \
             median (5-95 %) over {n} noise realisations: {m_ratio:.3} ({:.3}-{:.3}), {:.2} ({:.2}-{:.2}) mHz, \
             {m_noise:.1} ({:.1}-{:.1})",
            s.seed,
            limit * 1e3,
            q("amplitude_ratio", "p5"),
            q("amplitude_ratio", "p95"),
            m_limit * 1e3,
            q("tracking_limit_hz", "p5") * 1e3,
            q("tracking_limit_hz", "p95") * 1e3,
            q("noise_over_requirement", "p5"),
            q("noise_over_requirement", "p95"),
        ),
        checks: vec![
            check("median amplitude within 10 %", (m_ratio - 1.0).abs() < 0.1),
            check(
                "median tracking limit within x1.5 of 0.6 mHz",
                m_limit / 6e-4 < 1.5 && 6e-4 / m_limit < 1.5,
            ),
            check(
                "median noise / requirement between 4 and 7",
                (4.0..=7.0).contains(&m_noise),
            ),
        ],
    }
}

/// E8's claim from a `dfacs opening-angle` report.
pub fn e8(s: &OpeningAngleReport) -> Claim {
    // The largest residual over the rows at `angles` whose output starts
    // with one of `outputs` (NaN if none).
    let worst = |rows: &[ResidualRow], angles: &[f64], outputs: &[&str]| {
        OpeningAngleReport::worst(rows, angles, outputs).map_or(f64::NAN, |r| r.residual)
    };
    let all = ["F_", "N_"];
    let one_deg = worst(&s.residuals, &[59.0, 61.0], &all);
    let half_deg = worst(&s.residuals, &[59.5, 60.5], &all);
    let forces = worst(&s.residuals, &[59.0, 61.0], &["F_"]);
    let rebuilt = worst(&s.rebuilt_for_plant_angle, &[59.0, 59.5, 60.5, 61.0], &all);
    let worst_output = s
        .residuals
        .iter()
        .find(|r| r.residual == one_deg)
        .map(|r| format!("{} at {} deg", r.output, r.plant_angle_deg))
        .unwrap_or_else(|| "-".into());
    Claim {
        premises: Vec::new(),
        label: "E8",
        experiment: "opening angle (60-deg scheme on 59-61 deg plants)",
        paper: "about 2 % residual in the suspension isolation at most: 98 % rejection of S/C jitter",
        measured: format!(
            "worst residual {:.2} % at +/-1 deg ({worst_output}), forces {:.2} %; {:.2} % at +/-0.5 deg; rebuilt scheme {rebuilt:.1e}",
            100.0 * one_deg,
            100.0 * forces,
            100.0 * half_deg
        ),
        checks: vec![
            check("worst residual at +/-1 deg, every suspension output, <= 2.5 % (about 2 % at most)", one_deg <= 0.025),
            check("worst force residual at +/-1 deg between 1.5 % and 2.5 %", (0.015..=0.025).contains(&forces)),
            check("linear: half the angle error, half the residual (10 %)", (half_deg / one_deg - 0.5).abs() < 0.05),
            check("rebuilt for the true angle: <= 1e-9", rebuilt <= 1e-9),
        ],
    }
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
        let share = |outputs: &[&str], band_hz| {
            premise::thrust_share(scenario, SchemeKind::Simple, outputs, band_hz, true)
        };
        Ok(Premises {
            e1_floor: share(&["F_y1", "F_z2"], [1e-3, 0.1])?,
            e2_floor: share(&["N_y2", "N_z1"], [0.015, 0.025])?,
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
    let mut claims = vec![
        e1(&r.force_injection, &r.premises.e1_floor),
        e2(&r.torque_injection, &r.premises.e2_floor),
        e3(&r.guidance),
        e4(&r.control_performance),
        e5(&r.jitter_requirement),
        e6(&r.crosstalk),
        e7(&r.estimator_run, &r.campaign_e7),
        e8(&r.opening_angle),
    ];
    for c in &mut claims {
        for p in &c.premises {
            c.measured.push_str(&format!("; premise: {}", p.text));
        }
    }
    claims
}

/// The SVG files of one experiment directory, sorted.
fn figures(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "svg"))
        .collect();
    v.sort();
    Ok(v)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn write_reports(
    out: &Path,
    scenario: &Scenario,
    claims: &[Claim],
    campaign: &[String],
    timings: &[(String, f64)],
    quick: bool,
) -> Result<()> {
    let on = if scenario.source() == dfacs_scenario::NOMINAL_SOURCE {
        "the embedded scenario".to_string()
    } else {
        format!("scenario `{}`", scenario.name())
    };
    let identity = format!(
        "Scenario: `{}` from {} ({}).",
        scenario.name(),
        scenario.source(),
        scenario.hash()
    );
    let mut md = format!("# dfacs reproduce: the paper's claims on {on}\n\n{identity}\n\n");
    if quick {
        md.push_str("**Quick mode**: short runs; figures are noisier and verdicts indicative.\n\n");
    }
    md.push_str(
        "| | experiment | paper | measured here | verdict |\n| --- | --- | --- | --- | --- |\n",
    );
    for c in claims {
        md.push_str(&format!(
            "| {} | {} | {} | {} | **{}** |\n",
            c.label,
            c.experiment,
            c.paper,
            c.measured.replace('|', "/"),
            c.verdict()
        ));
    }
    md.push_str("\n## Checks behind the verdicts\n\n");
    for c in claims {
        md.push_str(&format!("- {}:", c.label));
        for (text, ok) in &c.checks {
            let mark = match ok {
                Some(true) => "x",
                Some(false) => " ",
                None => "?",
            };
            md.push_str(&format!(" [{mark}] {text};"));
        }
        for p in &c.premises {
            md.push_str(&format!(" premise: {};", p.text));
        }
        md.push('\n');
    }
    md.push_str("\n## Campaigns (`campaign/`, `campaign-e7/`, scenarios `campaign.toml`, `campaign-e7.toml`)\n\n");
    for l in campaign {
        md.push_str(&format!("- {l}\n"));
    }
    md.push_str("\n## Run times\n\n");
    for (name, s) in timings {
        md.push_str(&format!("- {name}: {s:.1} s\n"));
    }
    md.push_str("\n## Figures\n\n");
    let mut html = String::from(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>dfacs reproduce</title>\n\
         <style>body{font-family:sans-serif;max-width:1200px;margin:auto}table{border-collapse:collapse}\
         td,th{border:1px solid #999;padding:4px;vertical-align:top}figure{display:inline-block;margin:4px}</style>\n\
         </head><body>\n",
    );
    html.push_str(&format!(
        "<h1>dfacs reproduce: the paper's claims on {}</h1>\n<p>{}</p>\n",
        escape(&on).replace('`', ""),
        escape(&identity).replace('`', "")
    ));
    if quick {
        html.push_str(
            "<p><b>Quick mode</b>: short runs; figures are noisier and verdicts indicative.</p>\n",
        );
    }
    html.push_str("<table><tr><th></th><th>experiment</th><th>paper</th><th>measured here</th><th>verdict</th></tr>\n");
    for c in claims {
        html.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td><b>{}</b></td></tr>\n",
            c.label,
            escape(c.experiment),
            escape(c.paper),
            escape(&c.measured),
            c.verdict()
        ));
    }
    html.push_str("</table>\n<h2>Checks behind the verdicts</h2>\n<ul>\n");
    for c in claims {
        let checks: Vec<String> = c
            .checks
            .iter()
            .map(|(t, ok)| {
                let mark = match ok {
                    Some(true) => "&#10003;",
                    Some(false) => "&#10007;",
                    None => "?",
                };
                format!("{mark} {}", escape(t))
            })
            .collect();
        let premises: Vec<String> = c
            .premises
            .iter()
            .map(|p| format!("premise: {}", escape(&p.text)))
            .collect();
        html.push_str(&format!(
            "<li>{}: {}</li>\n",
            c.label,
            checks
                .into_iter()
                .chain(premises)
                .collect::<Vec<_>>()
                .join("; ")
        ));
    }
    html.push_str("</ul>\n<h2>Campaigns</h2>\n<ul>\n");
    for l in campaign {
        html.push_str(&format!("<li>{}</li>\n", escape(l).replace('`', "")));
    }
    html.push_str("</ul>\n<h2>Figures</h2>\n");
    let sections = STEPS
        .iter()
        .map(|step| (format!("{} {}", step.label, step.name), step.name))
        .chain([
            ("campaign".to_string(), "campaign"),
            ("E7 campaign".to_string(), "campaign-e7"),
        ]);
    for (heading, sub) in sections {
        let svgs = figures(&out.join(sub))?;
        if svgs.is_empty() {
            continue;
        }
        md.push_str(&format!("### {heading}\n\n"));
        html.push_str(&format!("<h3>{heading}</h3>\n"));
        for svg in svgs {
            let rel = format!(
                "{sub}/{}",
                svg.file_name().unwrap_or_default().to_string_lossy()
            );
            md.push_str(&format!("![{rel}]({rel})\n"));
            let text = std::fs::read_to_string(&svg)
                .with_context(|| format!("reading {}", svg.display()))?;
            // Inline: the SVG element itself, without any XML prologue.
            let body = text.find("<svg").map_or(text.as_str(), |i| &text[i..]);
            html.push_str(&format!(
                "<figure>{body}<figcaption>{}</figcaption></figure>\n",
                escape(&rel)
            ));
        }
        md.push('\n');
    }
    html.push_str("</body></html>\n");
    write_whole(&out.join("report.md"), md.as_bytes())?;
    write_whole(&out.join("report.html"), html.as_bytes())
}

/// The reports of the steps, in [`STEPS`] order, and the campaigns'.
fn collect(
    steps: Vec<StepReport>,
    campaign: CampaignSummary,
    campaign_e7: CampaignSummary,
    premises: Premises,
) -> Result<Reports> {
    let mismatch = || anyhow::anyhow!("internal: the steps' reports are not E1-E8 in order");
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

/// Runs every experiment and both campaigns into `args.out`, then writes
/// `report.md` and `report.html`; returns the claims with their verdicts.
pub fn run(args: &ReproduceConfig, observer: &dyn Observer) -> Result<Vec<Claim>> {
    if args.scenario.montecarlo().is_some() {
        anyhow::bail!(
            "{}: a [montecarlo] section: expected a scenario without one (reproduce appends \
             its own campaigns)",
            args.scenario.source()
        );
    }
    // A folder of another run is refused unless `overwrite`; the files of
    // an earlier run go at the first write (each experiment's and
    // campaign's folder clears its own). `summary.json` says whose the
    // folder is and whether the run finished.
    let _out = dfacs_output::open_run_dir(&args.out, "reproduce", args.overwrite)?;
    write_summary(args, "incomplete", &[])?;
    let mut timings = Vec::new();
    let start = Instant::now();
    let mut step_reports = Vec::new();
    for step in &STEPS {
        let t = Instant::now();
        observer.note(&format!("{} {} ...", step.label, step.name));
        let report = run_step(args, step, observer)
            .with_context(|| format!("{} {}", step.label, step.name))?;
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
        .context("the report's campaign")?;
    timings.push(("campaign".into(), t.elapsed().as_secs_f64()));
    let t = Instant::now();
    observer.note("E7 campaign ...");
    let n = if args.quick {
        2
    } else {
        E7_CAMPAIGN_REALIZATIONS
    };
    // The experiment's own length, or its quick one.
    let e7 = STEPS
        .iter()
        .find(|s| s.name == "estimator-run")
        .expect("E7 is a step");
    let duration_s = match (args.quick, e7.quick_duration_s) {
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
    .context("the E7 campaign")?;
    timings.push(("E7 campaign".into(), t.elapsed().as_secs_f64()));
    timings.push(("total".into(), start.elapsed().as_secs_f64()));
    let premises = Premises::of(&args.scenario).context("the claims' premises")?;
    let reports = collect(step_reports, campaign, campaign_e7, premises)?;
    let claims = claims(&reports);
    let campaign = campaign_lines(&reports.campaign, &reports.campaign_e7);
    write_reports(
        &args.out,
        &args.scenario,
        &claims,
        &campaign,
        &timings,
        args.quick,
    )?;
    write_summary(args, "complete", &claims)?;
    Ok(claims)
}

/// `summary.json` of a reproduce folder: the experiment (`reproduce`, so
/// another run into the folder is refused unless `--overwrite`), the
/// scenario, whether the run is `complete`, and each claim's label,
/// verdict and figures as stdout prints them.
fn write_summary(args: &ReproduceConfig, status: &str, claims: &[Claim]) -> Result<()> {
    let summary = serde_json::json!({
        "experiment": "reproduce",
        "status": status,
        "quick": args.quick,
        "scenario": {
            "name": args.scenario.name(),
            "hash": args.scenario.hash(),
            "source": args.scenario.source(),
        },
        "claims": claims
            .iter()
            .map(|c| serde_json::json!({
                "label": c.label,
                "verdict": c.verdict(),
                "measured": c.measured,
            }))
            .collect::<Vec<_>>(),
    });
    write_whole(
        &args.out.join("summary.json"),
        &dfacs_experiments::summary_json(&summary)?,
    )
}
