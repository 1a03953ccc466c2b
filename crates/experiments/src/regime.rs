//! `dfacs regime`: where isolation pays, as a map over S/C mass and loop
//! crossover, from exact budgets.
//!
//! Each grid point is the scenario with the S/C mass set (its inertia
//! scaled with it, shape kept) and the drag-free and attitude crossovers
//! both set to one frequency; the simple and optimal loops are built and,
//! with the degraded thrust noise of the paper's floor claims, every
//! figure comes from the exact closed-loop budget
//! ([`premise::thrust_share_of`]):
//!
//! - the optimal/simple floor RMS ratio of F_y1, F_z2, N_y2, N_z1 over
//!   10-100 mHz (below 1: isolation pays);
//! - their jitter and thrust shares under the simple scheme (the premise:
//!   isolation can only remove the S/C-jitter part);
//! - TM1-to-S/C jitter over its requirement at 20 mHz (Z and Phi, optimal
//!   scheme), the paper's calibration point;
//! - the closed-loop actuation cross-talk (E6: every `[crosstalk]`
//!   coefficient at once, switched on) into the TM x axes over the TM
//!   acceleration requirement, its largest value over 10-100 mHz and both
//!   TMs, per scheme (simple, optimal).
//!
//! Thrust noise `F_n` sets a suspension floor sensed with noise `n` where
//! `|1 + L(f)| < (f_c/f)^2`, `f_c = sqrt(F_n / (M n)) / (2 pi)`: the map's
//! share-0.5 contour follows it (tested to 10 %, measured 3 %).

use std::path::PathBuf;

use crate::error::{ExperimentError, Result};
use dfacs_dynamics::{Cancel, ClosedLoop};
use dfacs_geometry::SchemeKind;
use dfacs_output::plot::{heatmap_plot, Heatmap, Trace};
use dfacs_output::write_whole;
use dfacs_scenario::{Override, Scenario};
use rayon::prelude::*;
use serde::Serialize;

use crate::budget::{contributions_to, Sources};
use crate::premise::thrust_share_of;
use crate::record::{summary_json, ScenarioRecord};
use crate::Output;

/// The suspension commands of the paper's floor claims.
pub const OUTPUTS: [Output; 4] = [Output::F_y1, Output::F_z2, Output::N_y2, Output::N_z1];
/// The band of the floors, Hz.
pub const BAND_HZ: [f64; 2] = [0.01, 0.1];
/// The paper's jitter calibration frequency, Hz.
pub const JITTER_HZ: f64 = 0.02;
/// Grid points per axis by default.
pub const DEFAULT_POINTS: usize = 20;
/// Largest grid per axis.
pub const MAX_POINTS: usize = 200;

/// What to map and, optionally, where to write it.
#[derive(Clone, Debug)]
pub struct RegimeConfig {
    /// Output directory: `regime.csv`, `summary.json`, the SVG maps
    /// (`None`: the map is computed in memory, nothing written).
    pub out: Option<PathBuf>,
    /// Grid points per axis (log-spaced).
    pub points: usize,
    /// S/C mass range, kg.
    pub mass_kg: [f64; 2],
    /// Drag-free and attitude crossover range, Hz.
    pub crossover_hz: [f64; 2],
    /// Scenarios marked on the maps (each at its own mass and drag-free
    /// crossover, with all its own properties).
    pub marks: Vec<Scenario>,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Write into a folder that holds another run's results.
    pub overwrite: bool,
    /// Stops the map between points (nothing is written then).
    pub cancel: Cancel,
}

impl Default for RegimeConfig {
    /// The default grid (200..5000 kg, 0.02..1 Hz, 20 x 20), in memory.
    fn default() -> Self {
        RegimeConfig {
            out: None,
            points: DEFAULT_POINTS,
            mass_kg: [200.0, 5000.0],
            crossover_hz: [0.02, 1.0],
            marks: Vec::new(),
            threads: None,
            overwrite: false,
            cancel: Cancel::new(),
        }
    }
}

impl RegimeConfig {
    /// The default grid into `out`.
    pub fn new(out: PathBuf) -> RegimeConfig {
        RegimeConfig {
            out: Some(out),
            ..RegimeConfig::default()
        }
    }
}

/// The figures at one point of the map.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RegimePoint {
    /// S/C mass, kg.
    pub mass_kg: f64,
    /// Drag-free and attitude crossover, Hz.
    pub crossover_hz: f64,
    /// Why the point has no figures (an unstable loop, named), if so.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// Optimal/simple floor RMS over [`BAND_HZ`] of each of [`OUTPUTS`].
    pub floor_ratio: [f64; 4],
    /// Simple scheme: each output's S/C-jitter share of that band power.
    pub jitter_share: [f64; 4],
    /// Simple scheme: each output's thrust share.
    pub thrust_share: [f64; 4],
    /// Optimal scheme: TM1-to-S/C jitter ASD over its requirement at
    /// [`JITTER_HZ`], along Z (`tm1_z`) and about Z (`tm1_phi`).
    pub jitter_over_requirement: [f64; 2],
    /// Closed-loop cross-talk acceleration ASD over the TM acceleration
    /// requirement, largest over [`BAND_HZ`] and both TMs, all
    /// coefficients on: simple, optimal.
    pub crosstalk_over_requirement: [f64; 2],
}

/// A scenario marked on the map.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RegimeMark {
    /// Its name.
    pub name: String,
    /// Its figures.
    pub point: RegimePoint,
}

/// The map: `points[i * n + j]` at mass `i`, crossover `j`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RegimeReport {
    /// `regime`.
    pub experiment: String,
    /// The scenario mapped.
    pub scenario: ScenarioRecord,
    /// Grid masses, kg.
    pub masses_kg: Vec<f64>,
    /// Grid crossovers, Hz.
    pub crossovers_hz: Vec<f64>,
    /// The floors' band, Hz.
    pub band_hz: [f64; 2],
    /// The outputs of `floor_ratio`, `jitter_share`, `thrust_share`.
    pub outputs: [Output; 4],
    /// Every point.
    pub points: Vec<RegimePoint>,
    /// The marked scenarios.
    pub marks: Vec<RegimeMark>,
    /// Per output, the jitter-share 0.5 contour: per mass, the crossover
    /// where the share crosses 0.5 (NaN where it does not on the grid).
    pub jitter_contour_hz: [Vec<f64>; 4],
    /// The same for the thrust share.
    pub thrust_contour_hz: [Vec<f64>; 4],
}

/// `n` log-spaced values over `range`.
fn log_grid([lo, hi]: [f64; 2], n: usize) -> Vec<f64> {
    crate::run::log_grid(lo, hi, n)
}

/// `scenario` with the S/C mass `mass_kg` (inertia scaled with it) and
/// the drag-free (z included) and attitude crossovers at `crossover_hz`,
/// through the validated edit path. A roll-off keeps its ratio to the
/// crossover (the loop's shape is kept); a variant that puts it at or
/// above Nyquist is refused, naming the key (before the edit: the reason
/// names no file, so a map's files do not depend on where the scenario
/// was read from). The variant's text, hash and overrides say which point
/// it is.
pub fn variant(scenario: &Scenario, mass_kg: f64, crossover_hz: f64) -> Result<Scenario> {
    let sc = scenario.spacecraft();
    let scale = mass_kg / sc.mass_kg;
    let inertia = sc.inertia_kg_m2 * scale;
    let rows: Vec<Vec<f64>> = (0..3)
        .map(|i| (0..3).map(|j| inertia[(i, j)]).collect())
        .collect();
    let control = scenario.control();
    let mut edits = vec![
        Override::new("spacecraft.mass_kg", mass_kg),
        Override::serialized("spacecraft.inertia_kg_m2", &rows)?,
        Override::new("control.drag_free_bandwidth_hz", crossover_hz),
        Override::new("control.attitude_bandwidth_hz", crossover_hz),
    ];
    if control.drag_free_z_bandwidth_hz.is_some() {
        edits.push(Override::new(
            "control.drag_free.z_bandwidth_hz",
            crossover_hz,
        ));
    }
    let drag_free_hz = control.drag_free_bandwidth_hz.max(control.drag_free_z_hz());
    for (group, design, old_hz) in [
        ("drag_free", &control.drag_free_design, drag_free_hz),
        (
            "attitude",
            &control.attitude_design,
            control.attitude_bandwidth_hz,
        ),
    ] {
        if let Some(r) = design.roll_off {
            let corner_hz = r.corner_hz * (crossover_hz / old_hz);
            let nyquist = 0.5 * scenario.simulation().dfacs_rate_hz;
            if corner_hz >= nyquist {
                return Err(ExperimentError::Analysis(format!(
                    "control.{group}.roll_off_hz: at this crossover the roll-off, kept at its \
                     ratio to it, is at {corner_hz} Hz, not below the Nyquist frequency \
                     {nyquist} Hz"
                )));
            }
            edits.push(Override::new(
                format!("control.{group}.roll_off_hz"),
                corner_hz,
            ));
        }
    }
    Ok(scenario.with_overrides(&edits)?)
}

/// The figures of the grid point (`mass_kg`, `crossover_hz`) of
/// `scenario` ([`variant`], then [`point`]); a variant the validation
/// refuses is a failed point with the refusal as its reason.
pub fn point_at(scenario: &Scenario, mass_kg: f64, crossover_hz: f64) -> RegimePoint {
    match variant(scenario, mass_kg, crossover_hz) {
        Ok(s) => point(&s),
        Err(e) => RegimePoint {
            mass_kg,
            crossover_hz,
            failure: Some(crate::full_message(&e)),
            floor_ratio: [f64::NAN; 4],
            jitter_share: [f64::NAN; 4],
            thrust_share: [f64::NAN; 4],
            jitter_over_requirement: [f64::NAN; 2],
            crosstalk_over_requirement: [f64::NAN; 2],
        },
    }
}

/// The figures of one scenario (its own mass and crossovers).
pub fn point(scenario: &Scenario) -> RegimePoint {
    let mut p = RegimePoint {
        mass_kg: scenario.spacecraft().mass_kg,
        crossover_hz: scenario.control().drag_free_bandwidth_hz,
        failure: None,
        floor_ratio: [f64::NAN; 4],
        jitter_share: [f64::NAN; 4],
        thrust_share: [f64::NAN; 4],
        jitter_over_requirement: [f64::NAN; 2],
        crosstalk_over_requirement: [f64::NAN; 2],
    };
    if let Err(e) = fill(scenario, &mut p) {
        p.failure = Some(crate::full_message(&e));
    }
    p
}

fn fill(scenario: &Scenario, p: &mut RegimePoint) -> Result<()> {
    let simple = ClosedLoop::new(scenario, SchemeKind::Simple)?;
    let optimal = ClosedLoop::new(scenario, SchemeKind::Optimal)?;
    let outputs = OUTPUTS.map(dfacs_dynamics::LoopOutput::from);
    let s = thrust_share_of(&simple, scenario, &outputs, BAND_HZ, true)?;
    let o = thrust_share_of(&optimal, scenario, &outputs, BAND_HZ, true)?;
    for k in 0..OUTPUTS.len() {
        p.floor_ratio[k] = (o[k].power / s[k].power).sqrt();
        p.jitter_share[k] = s[k].jitter();
        p.thrust_share[k] = s[k].thrust;
    }
    let rq = scenario.requirements();
    let curves = [
        ("tm1_z", rq.jitter_longitudinal_m_per_sqrt_hz),
        ("tm1_phi", rq.jitter_angular_asd(JITTER_HZ)),
    ];
    let sources = Sources::new(&optimal, scenario, true)?;
    let outputs = [optimal.output(curves[0].0)?, optimal.output(curves[1].0)?];
    let psd = contributions_to(&optimal, &sources, &outputs, &[JITTER_HZ]);
    for (k, (_, requirement)) in curves.into_iter().enumerate() {
        p.jitter_over_requirement[k] = psd[0][k].iter().sum::<f64>().sqrt() / requirement;
    }
    let coupled = scenario.with_overrides(&[Override::new("crosstalk.enabled", true)])?;
    let freqs: Vec<f64> = log_grid(BAND_HZ, CROSSTALK_POINTS);
    let m = coupled.test_mass().mass_kg;
    for (k, kind) in [SchemeKind::Simple, SchemeKind::Optimal]
        .into_iter()
        .enumerate()
    {
        let cl = ClosedLoop::new(&coupled, kind)?;
        let sources = Sources::new(&cl, &coupled, true)?;
        let outputs = [cl.output("xtalk_F_x1")?, cl.output("xtalk_F_x2")?];
        let psd = contributions_to(&cl, &sources, &outputs, &freqs);
        let mut worst: f64 = 0.0;
        for (f, per_output) in freqs.iter().zip(&psd) {
            for row in per_output {
                let asd = row.iter().sum::<f64>().sqrt() / m;
                worst = worst.max(asd / coupled.requirements().tm_acceleration.asd(*f));
            }
        }
        p.crosstalk_over_requirement[k] = worst;
    }
    Ok(())
}

/// Frequencies of the cross-talk maximum over [`BAND_HZ`].
const CROSSTALK_POINTS: usize = 60;

/// Per mass column, the crossover where `share` crosses 0.5 (log
/// interpolation between grid points; NaN if it does not).
fn contour(masses: usize, crossovers: &[f64], share: impl Fn(usize, usize) -> f64) -> Vec<f64> {
    (0..masses)
        .map(|i| {
            (0..crossovers.len().saturating_sub(1))
                .find_map(|j| {
                    let (a, b) = (share(i, j) - 0.5, share(i, j + 1) - 0.5);
                    if !(a.is_finite() && b.is_finite()) || a.signum() == b.signum() || a == b {
                        return None;
                    }
                    let t = a / (a - b);
                    let (c0, c1) = (crossovers[j].ln(), crossovers[j + 1].ln());
                    Some((c0 + t * (c1 - c0)).exp())
                })
                .unwrap_or(f64::NAN)
        })
        .collect()
}

/// Maps `scenario` and writes `regime.csv`, `summary.json` and one SVG map
/// per output (`floor_<output>.svg`) plus `jitter_share_F_y1.svg` and the
/// closed-loop cross-talk of each scheme (`crosstalk_simple.svg`,
/// `crosstalk_optimal.svg`).
pub fn run(scenario: &Scenario, config: &RegimeConfig) -> Result<RegimeReport> {
    let c = config;
    let n = c.points;
    if !(2..=MAX_POINTS).contains(&n) {
        return Err(ExperimentError::setting(
            "points",
            n,
            format!("expected 2 to {MAX_POINTS} per axis"),
        ));
    }
    let ordered = |[lo, hi]: [f64; 2]| lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo;
    if !ordered(c.mass_kg) || !ordered(c.crossover_hz) {
        return Err(ExperimentError::setting(
            "mass_kg",
            format!("{:?} kg, crossover_hz {:?} Hz", c.mass_kg, c.crossover_hz),
            "expected 0 < low < high for both ranges",
        ));
    }
    // The corners pass the scenario's own validation (the mass range, the
    // bandwidths below Nyquist), so every point does; stability is checked
    // per point (an unstable loop is a failed point, named).
    for (m, x) in [(0, 0), (1, 1), (0, 1), (1, 0)] {
        let origin = "the regime grid";
        scenario.with_overrides(&[
            Override::new("spacecraft.mass_kg", c.mass_kg[m]).by(origin),
            Override::new("control.drag_free_bandwidth_hz", c.crossover_hz[x]).by(origin),
            Override::new("control.attitude_bandwidth_hz", c.crossover_hz[x]).by(origin),
        ])?;
    }
    let _out = c
        .out
        .as_deref()
        .map(|dir| dfacs_output::open_run_dir(dir, "regime", c.overwrite))
        .transpose()?;
    let masses = log_grid(c.mass_kg, n);
    let crossovers = log_grid(c.crossover_hz, n);
    let grid: Vec<(f64, f64)> = masses
        .iter()
        .flat_map(|&m| crossovers.iter().map(move |&x| (m, x)))
        .collect();
    let (points, marks) = crate::run::pool(c.threads)?.install(|| {
        // A cancelled map skips the points not yet started.
        let points: Vec<Option<RegimePoint>> = grid
            .par_iter()
            .map(|&(m, x)| (!c.cancel.is_cancelled()).then(|| point_at(scenario, m, x)))
            .collect();
        let marks: Vec<RegimeMark> = std::iter::once(scenario)
            .chain(&c.marks)
            .collect::<Vec<_>>()
            .par_iter()
            .map(|s| RegimeMark {
                name: s.name().to_string(),
                point: point(s),
            })
            .collect();
        (points, marks)
    });
    if c.cancel.is_cancelled() {
        return Err(ExperimentError::Interrupted(
            "the regime map was interrupted: nothing written".into(),
        ));
    }
    let points: Vec<RegimePoint> = points.into_iter().flatten().collect();
    let at = |i: usize, j: usize| &points[i * n + j];
    let jitter_contour_hz =
        std::array::from_fn(|k| contour(n, &crossovers, |i, j| at(i, j).jitter_share[k]));
    let thrust_contour_hz =
        std::array::from_fn(|k| contour(n, &crossovers, |i, j| at(i, j).thrust_share[k]));

    // regime.csv: one row per point, identifier-friendly headers.
    let mut csv = String::from("mass_kg,crossover_hz,status");
    for what in ["floor_ratio", "jitter_share", "thrust_share"] {
        for o in OUTPUTS {
            csv.push_str(&format!(",{what}_{o}"));
        }
    }
    csv.push_str(",jitter_over_requirement_Z,jitter_over_requirement_Phi");
    csv.push_str(",crosstalk_over_requirement_simple,crosstalk_over_requirement_optimal\n");
    for p in &points {
        csv.push_str(&format!(
            "{:e},{:e},{}",
            p.mass_kg,
            p.crossover_hz,
            if p.failure.is_some() { "failed" } else { "ok" }
        ));
        for v in p
            .floor_ratio
            .iter()
            .chain(&p.jitter_share)
            .chain(&p.thrust_share)
            .chain(&p.jitter_over_requirement)
            .chain(&p.crosstalk_over_requirement)
        {
            csv.push_str(&format!(",{v:e}"));
        }
        csv.push('\n');
    }
    if let Some(out) = c.out.as_deref() {
        write_whole(&out.join("regime.csv"), csv.as_bytes())?;
    }

    let report = RegimeReport {
        experiment: "regime".into(),
        scenario: ScenarioRecord::of(scenario),
        masses_kg: masses.clone(),
        crossovers_hz: crossovers.clone(),
        band_hz: BAND_HZ,
        outputs: OUTPUTS,
        points,
        marks,
        jitter_contour_hz,
        thrust_contour_hz,
    };
    let Some(out) = c.out.as_deref() else {
        return Ok(report);
    };
    write_whole(&out.join("summary.json"), &summary_json(&report)?)?;

    // Maps: the floor ratio of each output with its share contours.
    let marks: Vec<(&str, f64, f64)> = report
        .marks
        .iter()
        .map(|m| (m.name.as_str(), m.point.mass_kg, m.point.crossover_hz))
        .collect();
    let values = |pick: &dyn Fn(&RegimePoint) -> f64| -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| (0..n).map(|j| pick(&report.points[i * n + j])).collect())
            .collect()
    };
    let (band_lo, band_hi) = (1e3 * BAND_HZ[0], 1e3 * BAND_HZ[1]);
    let map = |file: &str,
               title: String,
               values: Vec<Vec<f64>>,
               value_label: &str,
               range: (f64, f64),
               lines: &[Trace]|
     -> Result<()> {
        heatmap_plot(
            &out.join(file),
            &Heatmap {
                title: &format!("{}: {title}", scenario.name()),
                x_label: "S/C mass (kg)",
                y_label: "drag-free and attitude crossover (Hz)",
                x: &masses,
                y: &crossovers,
                values: &values,
                value_label,
                range,
                lines,
                marks: &marks,
            },
        )?;
        Ok(())
    };
    for (k, output) in OUTPUTS.iter().enumerate() {
        let jitter_label = format!("{output} jitter share 0.5");
        let thrust_label = format!("{output} thrust share 0.5");
        let lines = [
            Trace {
                label: &jitter_label,
                x: &masses,
                y: &report.jitter_contour_hz[k],
            },
            Trace {
                label: &thrust_label,
                x: &masses,
                y: &report.thrust_contour_hz[k],
            },
        ];
        map(
            &format!("floor_{output}.svg"),
            format!("{output} floor, optimal/simple RMS, {band_lo:.0}-{band_hi:.0} mHz"),
            values(&|p| p.floor_ratio[k]),
            "optimal/simple floor RMS (1)",
            (0.0, 1.0),
            &lines,
        )?;
    }
    let jitter_line = [Trace {
        label: "F_y1 jitter share 0.5",
        x: &masses,
        y: &report.jitter_contour_hz[0],
    }];
    map(
        "jitter_share_F_y1.svg",
        format!("S/C-jitter share of the simple scheme's F_y1, {band_lo:.0}-{band_hi:.0} mHz"),
        values(&|p| p.jitter_share[0]),
        "jitter share of the power (1)",
        (0.0, 1.0),
        &jitter_line,
    )?;
    // Closed-loop cross-talk per scheme, on one logarithmic colour scale
    // (the simple scheme's spans decades over the grid).
    let (lo, hi) = report
        .points
        .iter()
        .flat_map(|p| p.crosstalk_over_requirement)
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v.log10()), hi.max(v.log10()))
        });
    let crosstalk_range = if lo < hi {
        (lo.floor(), hi.ceil())
    } else {
        (-1.0, 1.0)
    };
    for (k, scheme) in ["simple", "optimal"].iter().enumerate() {
        map(
            &format!("crosstalk_{scheme}.svg"),
            format!(
                "{scheme} scheme, cross-talk TM x acceleration over the requirement, \
                 max {band_lo:.0}-{band_hi:.0} mHz"
            ),
            values(&|p| p.crosstalk_over_requirement[k].log10()),
            "log10 cross-talk / requirement ASD",
            crosstalk_range,
            &jitter_line,
        )?;
    }
    Ok(report)
}
