//! E6 `dfacs crosstalk`: actuation cross-talk into the sensitive x axes.
//!
//! A commanded suspension force or torque on axis j of TM k leaks into a
//! force along x_k: `F_xk = C_xj * F_jk` for j = y, z (C dimensionless); for
//! j = theta, eta, phi the paper quotes C in m/rad, read by default as
//! `F_xk = C_xj * N_jk / (1 m)` (`crosstalk.angular_convention =
//! "force_per_torque"`) or as an acceleration per commanded angular
//! acceleration, `a_xk = C_xj * N_jk / I_j`
//! (`"acceleration_per_angular_acceleration"`, m/I = 2835 times larger for
//! the LISA TM). The scenario's `[crosstalk]` table holds the coefficients
//! (paper: C_xy = C_xz = C_xtheta = C_xeta = 1e-3, C_xphi = 5e-3).
//!
//! Two computations, per scheme, per TM and per coefficient, as a
//! contribution to the TM acceleration along x (ASD, m s^-2/sqrt(Hz)) and
//! its ratio to the TM acceleration requirement:
//!
//! - **open loop, the paper's figure**: S/C jitter at the requirement
//!   curves as the common-mode input (translation X, Y, Z at the
//!   longitudinal curve, rotation Theta, H, Phi at the angular one, the six
//!   uncorrelated), TMs inertial. The jitter reaches the sensors through
//!   the geometry's S/C-motion sensitivity and the commands through the
//!   controller's own response (`Controller::response`), so a suspension
//!   command's ASD is `sqrt(sum_j |K S_j|^2 J_j^2)`. This is the map above
//!   the suspension bandwidth, where the TMs do not follow the S/C; the
//!   optimal scheme's suspension rows are blind to S/C motion, so its
//!   contribution is rounding.
//! - **closed loop, the scenario's noise**: the loop with only that
//!   coefficient switched on, every noise source through the exact
//!   frequency response to the cross-talk force (`xtalk_F_x1`, `_x2`),
//!   nominal and degraded thrust noise; and the part driven by thrust noise
//!   alone (the S/C-jitter-induced part the paper's figure is about).
//!
//! Outputs: `open_loop.csv`, `closed_loop.csv` (freq_hz, requirement, one
//! column `<scheme>__tm<k>__<coefficient>[__<case>]`), `summary.json` (per scheme and TM the
//! maximum ratio over 10-100 mHz, the dominant coefficient, the ratio at
//! 30 mHz, per coefficient too), `tm1.svg`, `tm2.svg` (open loop) and
//! `tm1_closed_loop.svg`, `tm2_closed_loop.svg`. Frequency domain only: no
//! time series, no MCAP log (the budget's time-domain agreement is tested
//! in `tests/noise_budget.rs`).

use crate::error::{ExperimentError, Result};
use dfacs_dynamics::ClosedLoop;
use dfacs_geometry::{Command, SchemeKind, Sensitivity, TestMass, TmAxis};
use dfacs_scenario::{Override, Scenario, ScenarioError};
use nalgebra::{Complex, DMatrix};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;

use dfacs_output::plot::{asd_figure, asd_plot_with_reference, AsdFigure, Trace};
use dfacs_output::write_whole;

use crate::budget::Sources;
use crate::injection::RunStatus;
use crate::record::{summary_json, ScenarioRecord};
use crate::run::RunConfig;

/// Frequencies of the default grid.
pub const POINTS: usize = 400;

/// The band of the paper's claim.
pub const BAND_HZ: (f64, f64) = (0.01, 0.1);
/// The frequency the paper quotes its peak at.
pub const PEAK_HZ: f64 = 0.03;

/// A ratio to the requirement below this is rounding (the optimal scheme's).
pub const NUMERICAL_NOISE_RATIO: f64 = 1e-9;

/// A cross-talk coefficient: the leak of TM axis j's command into the
/// force along x (`C_xj`). Labelled `C_xy`, ...; serialised and ordered as
/// its label (the order of the summary's keys).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[allow(non_camel_case_types)]
pub enum Coefficient {
    /// `F_x = C_xy F_y`.
    C_xy,
    /// `F_x = C_xz F_z`.
    C_xz,
    /// From the torque about x (m/rad).
    C_xtheta,
    /// From the torque about y (m/rad).
    C_xeta,
    /// From the torque about z (m/rad).
    C_xphi,
}

/// The five cross-talk coefficients, in the order of the CSV columns.
pub const COEFFICIENTS: [Coefficient; 5] = [
    Coefficient::C_xy,
    Coefficient::C_xz,
    Coefficient::C_xtheta,
    Coefficient::C_xeta,
    Coefficient::C_xphi,
];

impl Coefficient {
    /// `C_xy`, `C_xz`, `C_xtheta`, `C_xeta` or `C_xphi`.
    pub fn label(self) -> &'static str {
        match self {
            Coefficient::C_xy => "C_xy",
            Coefficient::C_xz => "C_xz",
            Coefficient::C_xtheta => "C_xtheta",
            Coefficient::C_xeta => "C_xeta",
            Coefficient::C_xphi => "C_xphi",
        }
    }

    /// The TM axis whose command leaks.
    pub fn axis(self) -> TmAxis {
        match self {
            Coefficient::C_xy => TmAxis::Y,
            Coefficient::C_xz => TmAxis::Z,
            Coefficient::C_xtheta => TmAxis::Theta,
            Coefficient::C_xeta => TmAxis::Eta,
            Coefficient::C_xphi => TmAxis::Phi,
        }
    }
}

/// Which noise drives E6's closed-loop cross-talk: every source with
/// nominal or degraded thrust noise, or the degraded thrust noise alone
/// (the S/C-jitter-induced part). Labelled `nominal`, `degraded`,
/// `jitter_degraded`; serialised and ordered as its label.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NoiseCase {
    /// Every source, nominal thrust noise.
    Nominal,
    /// Every source, "degraded stability" thrust noise.
    Degraded,
    /// The degraded thrust noise alone.
    JitterDegraded,
}

impl NoiseCase {
    /// Nominal, degraded, jitter only.
    pub const ALL: [NoiseCase; 3] = [
        NoiseCase::Nominal,
        NoiseCase::Degraded,
        NoiseCase::JitterDegraded,
    ];

    /// `nominal`, `degraded` or `jitter_degraded`.
    pub fn label(self) -> &'static str {
        match self {
            NoiseCase::Nominal => "nominal",
            NoiseCase::Degraded => "degraded",
            NoiseCase::JitterDegraded => "jitter_degraded",
        }
    }
}

crate::ids::ordered_by_label!(Coefficient, NoiseCase);

/// The scenario value of a coefficient.
fn coefficient(scenario: &Scenario, axis: TmAxis) -> f64 {
    let c = scenario.crosstalk();
    match axis {
        TmAxis::Y => c.c_xy,
        TmAxis::Z => c.c_xz,
        TmAxis::Theta => c.c_xtheta_m_per_rad,
        TmAxis::Eta => c.c_xeta_m_per_rad,
        TmAxis::Phi => c.c_xphi_m_per_rad,
        TmAxis::X => 0.0,
    }
}

/// The scenario key of `axis`'s cross-talk coefficient.
fn coefficient_key(axis: TmAxis) -> Option<&'static str> {
    match axis {
        TmAxis::Y => Some("crosstalk.c_xy"),
        TmAxis::Z => Some("crosstalk.c_xz"),
        TmAxis::Theta => Some("crosstalk.c_xtheta_m_per_rad"),
        TmAxis::Eta => Some("crosstalk.c_xeta_m_per_rad"),
        TmAxis::Phi => Some("crosstalk.c_xphi_m_per_rad"),
        TmAxis::X => None,
    }
}

/// The scenario with cross-talk on and only `axis`'s coefficient nonzero.
fn only(scenario: &Scenario, axis: TmAxis) -> Result<Scenario, ScenarioError> {
    let value = coefficient(scenario, axis);
    let mut edits = vec![Override::new("crosstalk.enabled", true)];
    for other in COEFFICIENTS.map(Coefficient::axis) {
        if let Some(key) = coefficient_key(other) {
            edits.push(Override::new(key, if other == axis { value } else { 0.0 }));
        }
    }
    scenario.with_overrides(&edits)
}

/// The six S/C jitter ASDs at `freq_hz` (X, Y, Z in m, Theta, H, Phi in rad).
pub fn jitter_requirement(scenario: &Scenario, freq_hz: f64) -> [f64; 6] {
    let r = scenario.requirements();
    let (l, a) = (
        r.jitter_longitudinal_m_per_sqrt_hz,
        r.jitter_angular_asd(freq_hz),
    );
    [l, l, l, a, a, a]
}

/// Open-loop cross-talk accelerations of one scheme: `[tm][coefficient][freq]`
/// in m s^-2/sqrt(Hz), plus the coherent total of each TM `[tm][freq]`.
pub struct OpenLoop {
    /// Per TM, per coefficient ([`COEFFICIENTS`] order), per frequency.
    pub contribution: [Vec<Vec<f64>>; 2],
    /// Per TM, all coefficients together (they share the jitter), per frequency.
    pub total: [Vec<f64>; 2],
}

/// The paper-style open-loop computation for `kind` on the scenario's
/// geometry (scheme built for it).
pub fn open_loop(scenario: &Scenario, kind: SchemeKind, freqs: &[f64]) -> Result<OpenLoop> {
    open_loop_of(&ClosedLoop::new(scenario, kind)?, scenario, freqs)
}

/// [`open_loop`] with the controller of `cl` (built from `scenario`).
pub fn open_loop_of(cl: &ClosedLoop, scenario: &Scenario, freqs: &[f64]) -> Result<OpenLoop> {
    let motion = Sensitivity::matched(scenario.geometry()).sc_motion();
    let motion = DMatrix::from_fn(motion.nrows(), 6, |i, j| Complex::new(motion[(i, j)], 0.0));
    let m = scenario.test_mass().mass_kg;
    let mut contribution: [Vec<Vec<f64>>; 2] = Default::default();
    let mut total: [Vec<f64>; 2] = Default::default();
    for tm in TestMass::BOTH {
        contribution[tm.index()] = vec![Vec::with_capacity(freqs.len()); COEFFICIENTS.len()];
    }
    for &f in freqs {
        let t = cl.controller.response(f) * &motion;
        let jitter = jitter_requirement(scenario, f);
        for tm in TestMass::BOTH {
            let k = tm.index();
            let mut coherent = [Complex::new(0.0, 0.0); 6];
            for (c, axis) in COEFFICIENTS.map(Coefficient::axis).into_iter().enumerate() {
                let row = Command::suspension(tm, axis).index();
                let gain = scenario
                    .crosstalk()
                    .x_force_per_command(axis.index(), scenario.test_mass())
                    / m;
                let mut power = 0.0;
                for j in 0..6 {
                    let a = t[(row, j)] * gain;
                    coherent[j] += a;
                    power += a.norm_sqr() * jitter[j] * jitter[j];
                }
                contribution[k][c].push(power.sqrt());
            }
            let power: f64 = (0..6)
                .map(|j| coherent[j].norm_sqr() * jitter[j] * jitter[j])
                .sum();
            total[k].push(power.sqrt());
        }
    }
    Ok(OpenLoop {
        contribution,
        total,
    })
}

/// Closed-loop cross-talk accelerations of one scheme with one coefficient
/// on: per TM, per frequency, (all sources nominal, all degraded, thrust
/// sources degraded) in m s^-2/sqrt(Hz).
struct ClosedLoopPart {
    nominal: [Vec<f64>; 2],
    degraded: [Vec<f64>; 2],
    jitter_degraded: [Vec<f64>; 2],
}

fn closed_loop_part(
    scenario: &Scenario,
    kind: SchemeKind,
    axis: TmAxis,
    freqs: &[f64],
) -> Result<ClosedLoopPart> {
    let s = only(scenario, axis)?;
    let cl = ClosedLoop::new(&s, kind)?;
    let m = s.test_mass().mass_kg;
    let outputs = [cl.output("xtalk_F_x1")?, cl.output("xtalk_F_x2")?];
    let nominal = Sources::new(&cl, &s, false)?;
    let degraded = Sources::new(&cl, &s, true)?;
    // The degraded case scales thrust floors only: the same channels.
    debug_assert_eq!(nominal.sources, degraded.sources);
    let mut part = ClosedLoopPart {
        nominal: Default::default(),
        degraded: Default::default(),
        jitter_degraded: Default::default(),
    };
    for &f in freqs {
        let gains = nominal.gains(&cl, &outputs, f);
        for k in 0..2 {
            let (mut nom, mut deg, mut jit) = (0.0, 0.0, 0.0);
            for (j, source) in nominal.sources.iter().enumerate() {
                let gain = gains[(k, j)] / (m * m);
                let p_deg = gain * degraded.psd(j, f);
                nom += gain * nominal.psd(j, f);
                deg += p_deg;
                if source.is_thrust() {
                    jit += p_deg;
                }
            }
            part.nominal[k].push(nom.sqrt());
            part.degraded[k].push(deg.sqrt());
            part.jitter_degraded[k].push(jit.sqrt());
        }
    }
    Ok(part)
}

/// Maximum of `asd / requirement` over [`BAND_HZ`], with its frequency.
pub fn band_max(freqs: &[f64], asd: &[f64], requirement: &[f64]) -> (f64, f64) {
    max_between(freqs, asd, requirement, BAND_HZ)
}

/// Maximum of `asd / requirement` over `[lo, hi]`, with its frequency.
fn max_between(
    freqs: &[f64],
    asd: &[f64],
    requirement: &[f64],
    (lo, hi): (f64, f64),
) -> (f64, f64) {
    freqs
        .iter()
        .zip(asd.iter().zip(requirement))
        .filter(|(f, _)| (lo..=hi).contains(*f))
        .map(|(f, (a, r))| (a / r, *f))
        .fold(
            (0.0, f64::NAN),
            |best, x| if x.0 > best.0 { x } else { best },
        )
}

/// `asd / requirement` at the grid point nearest [`PEAK_HZ`] (on the grid by construction).
pub fn at_peak(freqs: &[f64], asd: &[f64], requirement: &[f64]) -> f64 {
    let i = freqs
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - PEAK_HZ).abs().total_cmp(&(b.1 - PEAK_HZ).abs()))
        .map(|(i, _)| i)
        .expect("the grid is not empty");
    asd[i] / requirement[i]
}

/// A log-spaced grid with the band edges and [`PEAK_HZ`] on it.
pub fn grid(f_lo: f64, f_hi: f64, points: usize) -> Vec<f64> {
    let mut f: Vec<f64> = crate::run::log_grid(f_lo, f_hi, points)
        .into_iter()
        .chain([BAND_HZ.0, BAND_HZ.1, PEAK_HZ])
        .filter(|f| (f_lo..=f_hi).contains(f))
        .collect();
    f.sort_by(f64::total_cmp);
    f.dedup();
    f
}

/// One coefficient's cross-talk over the requirement.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CoefficientRatio {
    /// Largest `ASD / requirement` over 10-100 mHz.
    pub max_ratio_10_100_mhz: f64,
    /// Where it is, Hz.
    pub freq_of_max_hz: f64,
    /// `ASD / requirement` at 30 mHz.
    pub ratio_at_30_mhz: f64,
}

/// One TM's cross-talk over the requirement, per coefficient and (open
/// loop, coefficients together) in total.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TmCrosstalk {
    /// The largest single coefficient's maximum over 10-100 mHz.
    pub max_ratio_10_100_mhz: f64,
    /// That coefficient (`None`: every contribution is rounding).
    pub dominant: Option<Coefficient>,
    /// All coefficients together: maximum over 10-100 mHz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub total_max_ratio_10_100_mhz: Option<f64>,
    /// Where it is, Hz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub total_freq_of_max_hz: Option<f64>,
    /// All together: the peak over 1-100 mHz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub total_peak_ratio_1_100_mhz: Option<f64>,
    /// Where it is, Hz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub total_peak_freq_hz: Option<f64>,
    /// All together at 30 mHz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub total_ratio_at_30_mhz: Option<f64>,
    /// Per coefficient.
    pub coefficients: BTreeMap<Coefficient, CoefficientRatio>,
}

/// The coefficients used and their conventions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CoefficientsRecord {
    /// `F_x = C_xy F_y`.
    #[serde(rename = "C_xy")]
    pub c_xy: f64,
    /// `F_x = C_xz F_z`.
    #[serde(rename = "C_xz")]
    pub c_xz: f64,
    /// Angular coefficients, m/rad.
    #[serde(rename = "C_xtheta_m_per_rad")]
    pub c_xtheta_m_per_rad: f64,
    /// See `C_xtheta_m_per_rad`.
    #[serde(rename = "C_xeta_m_per_rad")]
    pub c_xeta_m_per_rad: f64,
    /// See `C_xtheta_m_per_rad`.
    #[serde(rename = "C_xphi_m_per_rad")]
    pub c_xphi_m_per_rad: f64,
    /// How an angular coefficient acts.
    pub angular_convention: String,
    /// How a linear coefficient acts.
    pub convention: String,
}

/// E6's report: `summary.json` is its serialisation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CrosstalkReport {
    /// `crosstalk`.
    pub experiment: String,
    /// Always complete (frequency domain).
    pub status: RunStatus,
    /// The scenario run.
    pub scenario: ScenarioRecord,
    /// The coefficients.
    pub coefficients: CoefficientsRecord,
    /// What drives the open-loop cross-talk.
    pub jitter_input: String,
    /// The band of the maxima, Hz.
    pub band_hz: [f64; 2],
    /// Open loop: scheme -> TM -> cross-talk ([`CrosstalkReport::tm`]).
    pub schemes: BTreeMap<SchemeKind, BTreeMap<TestMass, TmCrosstalk>>,
    /// Closed loop: scheme -> TM -> noise case (`nominal`, `degraded`,
    /// `jitter_degraded`) -> cross-talk (coefficients one at a time: no totals).
    pub closed_loop: BTreeMap<SchemeKind, BTreeMap<TestMass, BTreeMap<NoiseCase, TmCrosstalk>>>,
    /// The paper's claim.
    pub paper: String,
}

impl CrosstalkReport {
    /// The open-loop cross-talk of `tm` under `scheme`, if that scheme ran.
    pub fn tm(&self, scheme: SchemeKind, tm: TestMass) -> Option<&TmCrosstalk> {
        self.schemes.get(&scheme)?.get(&tm)
    }

    /// The closed-loop cross-talk of `tm` under `scheme` with `noise`, if
    /// that scheme ran.
    pub fn closed(
        &self,
        scheme: SchemeKind,
        tm: TestMass,
        noise: NoiseCase,
    ) -> Option<&TmCrosstalk> {
        self.closed_loop.get(&scheme)?.get(&tm)?.get(&noise)
    }
}

/// The per-TM summary of one set of contributions.
fn tm_summary(
    freqs: &[f64],
    requirement: &[f64],
    per_coefficient: &[Vec<f64>],
    total: &[f64],
) -> TmCrosstalk {
    let mut coefficients = BTreeMap::new();
    let mut dominant = (COEFFICIENTS[0], 0.0);
    for (&name, asd) in COEFFICIENTS.iter().zip(per_coefficient) {
        let (max, f_max) = band_max(freqs, asd, requirement);
        if max > dominant.1 {
            dominant = (name, max);
        }
        coefficients.insert(
            name,
            CoefficientRatio {
                max_ratio_10_100_mhz: max,
                freq_of_max_hz: f_max,
                ratio_at_30_mhz: at_peak(freqs, asd, requirement),
            },
        );
    }
    let (max, f_max) = band_max(freqs, total, requirement);
    // Where the ratio peaks in the mHz range, below the band or not (a flat
    // jitter input puts the band maximum on its lower edge; below 1 mHz the
    // angular jitter curve rises as f^-2 and the ratio with it).
    let (peak, f_peak) = max_between(freqs, total, requirement, (1e-3, 0.1));
    TmCrosstalk {
        max_ratio_10_100_mhz: dominant.1,
        // Below this the contributions are rounding: no coefficient dominates.
        dominant: (dominant.1 > NUMERICAL_NOISE_RATIO).then_some(dominant.0),
        total_max_ratio_10_100_mhz: Some(max),
        total_freq_of_max_hz: Some(f_max),
        total_peak_ratio_1_100_mhz: Some(peak),
        total_peak_freq_hz: Some(f_peak),
        total_ratio_at_30_mhz: Some(at_peak(freqs, total, requirement)),
        coefficients,
    }
}

/// Runs the experiment on `scenario` over `points` log-spaced frequencies
/// from 0.1 mHz to 0.45 times the loop rate (the default is [`POINTS`]).
pub fn run(scenario: &Scenario, config: &RunConfig, points: usize) -> Result<CrosstalkReport> {
    let c = config;
    crate::run::check_points(points)?;
    let kinds = c.schemes_or(&[
        SchemeKind::Simple,
        SchemeKind::Optimal,
        SchemeKind::OptimalNoLever,
    ])?;
    let pool = c.pool()?;
    let _out = c.open_out("crosstalk")?;
    let fs = scenario.simulation().dfacs_rate_hz;
    let freqs = grid(1e-4, 0.45 * fs, points);
    let requirement: Vec<f64> = freqs
        .iter()
        .map(|&f| scenario.requirements().tm_acceleration.asd(f))
        .collect();
    let (open, closed): (Vec<OpenLoop>, Vec<Vec<ClosedLoopPart>>) = pool.install(|| {
        let open = kinds
            .par_iter()
            .map(|&k| open_loop(scenario, k, &freqs))
            .collect::<Result<Vec<_>>>()?;
        let closed = kinds
            .par_iter()
            .map(|&k| {
                COEFFICIENTS
                    .par_iter()
                    .map(|c| closed_loop_part(scenario, k, c.axis(), &freqs))
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?;
        Ok::<_, ExperimentError>((open, closed))
    })?;

    // CSVs.
    let mut open_cols: Vec<(String, &[f64])> = vec![("requirement".into(), &requirement)];
    let mut closed_cols: Vec<(String, &[f64])> = vec![("requirement".into(), &requirement)];
    for (i, kind) in kinds.iter().enumerate() {
        for tm in TestMass::BOTH {
            let k = tm.index();
            for (ci, name) in COEFFICIENTS.iter().enumerate() {
                let tm_name = format!("tm{}", tm.number());
                let column = |case: &[&str]| {
                    let mut parts = vec![kind.name(), tm_name.as_str(), name.label()];
                    parts.extend_from_slice(case);
                    dfacs_output::column_name(&parts)
                };
                open_cols.push((column(&[]), &open[i].contribution[k][ci]));
                let part = &closed[i][ci];
                closed_cols.push((column(&["nominal"]), &part.nominal[k]));
                closed_cols.push((column(&["degraded"]), &part.degraded[k]));
                closed_cols.push((column(&["jitter_degraded"]), &part.jitter_degraded[k]));
            }
            open_cols.push((
                dfacs_output::column_name(&[kind.name(), &format!("tm{}", tm.number()), "total"]),
                &open[i].total[k],
            ));
        }
    }
    if let Some(out) = c.out.as_deref() {
        write_whole(
            &out.join("open_loop.csv"),
            csv(&freqs, &open_cols).as_bytes(),
        )?;
        write_whole(
            &out.join("closed_loop.csv"),
            csv(&freqs, &closed_cols).as_bytes(),
        )?;
    }

    // Summary.
    let mut schemes = BTreeMap::new();
    let mut closed_summary = BTreeMap::new();
    for (i, kind) in kinds.iter().enumerate() {
        let mut tms = BTreeMap::new();
        let mut closed_tms = BTreeMap::new();
        for tm in TestMass::BOTH {
            let k = tm.index();
            tms.insert(
                tm,
                tm_summary(
                    &freqs,
                    &requirement,
                    &open[i].contribution[k],
                    &open[i].total[k],
                ),
            );
            let mut per_noise = BTreeMap::new();
            type Pick = fn(&ClosedLoopPart, usize) -> &Vec<f64>;
            let picks: [(NoiseCase, Pick); 3] = [
                (NoiseCase::Nominal, |p, k| &p.nominal[k]),
                (NoiseCase::Degraded, |p, k| &p.degraded[k]),
                (NoiseCase::JitterDegraded, |p, k| &p.jitter_degraded[k]),
            ];
            for (label, pick) in picks {
                let per: Vec<Vec<f64>> = closed[i].iter().map(|p| pick(p, k).clone()).collect();
                let s = tm_summary(&freqs, &requirement, &per, &per[0]);
                // Coefficients act one at a time here: no coherent total.
                let s = TmCrosstalk {
                    total_max_ratio_10_100_mhz: None,
                    total_freq_of_max_hz: None,
                    total_peak_ratio_1_100_mhz: None,
                    total_peak_freq_hz: None,
                    total_ratio_at_30_mhz: None,
                    ..s
                };
                per_noise.insert(label, s);
            }
            closed_tms.insert(tm, per_noise);
        }
        schemes.insert(*kind, tms);
        closed_summary.insert(*kind, closed_tms);
    }
    let ct = scenario.crosstalk();
    let report = CrosstalkReport {
        experiment: "crosstalk".to_string(),
        status: RunStatus::Complete,
        scenario: ScenarioRecord::of(scenario),
        coefficients: CoefficientsRecord {
            c_xy: ct.c_xy,
            c_xz: ct.c_xz,
            c_xtheta_m_per_rad: ct.c_xtheta_m_per_rad,
            c_xeta_m_per_rad: ct.c_xeta_m_per_rad,
            c_xphi_m_per_rad: ct.c_xphi_m_per_rad,
            angular_convention: match ct.angular_convention {
                dfacs_scenario::AngularCrosstalk::ForcePerTorque => {
                    "force_per_torque: F_x = C N_j / (1 m)"
                }
                dfacs_scenario::AngularCrosstalk::AccelerationPerAngularAcceleration => {
                    "acceleration_per_angular_acceleration: a_x = C N_j / I_j"
                }
            }
            .to_string(),
            convention: "F_x = C F_j for j = y, z".to_string(),
        },
        jitter_input: "S/C translation X, Y, Z at requirements.jitter_longitudinal, rotation at \
                       requirements.jitter_angular, uncorrelated; TMs inertial"
            .to_string(),
        band_hz: [BAND_HZ.0, BAND_HZ.1],
        schemes,
        closed_loop: closed_summary,
        paper: "simple: up to ~10 % of the TM acceleration requirement near 30 mHz, C_xz and \
                C_xphi dominating; optimal: numerical noise"
            .to_string(),
    };
    let Some(out) = c.out.as_deref() else {
        return Ok(report);
    };
    write_whole(&out.join("summary.json"), &summary_json(&report)?)?;

    // Plots.
    let req_trace = Trace {
        label: "TM acceleration requirement",
        x: &freqs,
        y: &requirement,
    };
    // The open loop as fractions of the requirement, the ratios the claim
    // is about; the y axis fits them over the claim's band and reaches
    // four decades down (a scheme at rounding level is listed "below the
    // axis").
    let one: Vec<f64> = vec![1.0; freqs.len()];
    for tm in TestMass::BOTH {
        let k = tm.index();
        let mut labels = Vec::new();
        let mut ratios: Vec<Vec<f64>> = Vec::new();
        let of_requirement =
            |c: &[f64]| -> Vec<f64> { c.iter().zip(&requirement).map(|(c, r)| c / r).collect() };
        for (i, kind) in kinds.iter().enumerate() {
            if *kind == SchemeKind::Simple {
                for (ci, name) in COEFFICIENTS.iter().enumerate() {
                    labels.push(format!("{} {name}", kind.name()));
                    ratios.push(of_requirement(&open[i].contribution[k][ci]));
                }
            }
            labels.push(format!("{} total", kind.name()));
            ratios.push(of_requirement(&open[i].total[k]));
        }
        let curves: Vec<&[f64]> = ratios.iter().map(Vec::as_slice).collect();
        let plotted = traces(&labels, &curves, &freqs);
        asd_figure(
            &out.join(format!("tm{}.svg", tm.number())),
            &AsdFigure {
                title: &format!(
                    "TM{}: jitter-induced cross-talk over the requirement (S/C jitter at requirement)",
                    tm.number()
                ),
                y_label: "ASD / TM acceleration requirement",
                traces: &plotted,
                reference: Some(Trace {
                    label: "requirement (1)",
                    x: &freqs,
                    y: &one,
                }),
                y_fit_hz: Some(BAND_HZ),
                y_decades: Some(4.0),
            },
        )?;

        let mut labels = Vec::new();
        let mut curves: Vec<&[f64]> = Vec::new();
        for (i, kind) in kinds.iter().enumerate() {
            for (ci, name) in COEFFICIENTS.iter().enumerate() {
                if matches!(name, Coefficient::C_xz | Coefficient::C_xphi) {
                    labels.push(format!("{} {name} (all noise, degraded)", kind.name()));
                    curves.push(&closed[i][ci].degraded[k]);
                    labels.push(format!("{} {name} (thrust noise only)", kind.name()));
                    curves.push(&closed[i][ci].jitter_degraded[k]);
                }
            }
        }
        let plotted = traces(&labels, &curves, &freqs);
        asd_plot_with_reference(
            &out.join(format!("tm{}_closed_loop.svg", tm.number())),
            &format!(
                "TM{}: cross-talk in the closed loop (degraded thrust noise)",
                tm.number()
            ),
            "ASD (m/s^2/sqrt(Hz))",
            &plotted,
            Some(req_trace),
        )?;
    }
    Ok(report)
}

/// One trace per (label, curve), all on `freqs`.
fn traces<'a>(labels: &'a [String], curves: &[&'a [f64]], freqs: &'a [f64]) -> Vec<Trace<'a>> {
    labels
        .iter()
        .zip(curves)
        .map(|(label, y)| Trace { label, x: freqs, y })
        .collect()
}

/// `freq_hz` then one column per `(name, values)`, `{:e}` floats.
fn csv(freqs: &[f64], columns: &[(String, &[f64])]) -> String {
    let mut s = String::from("freq_hz");
    for (name, _) in columns {
        s.push(',');
        s.push_str(name);
    }
    s.push('\n');
    for (i, f) in freqs.iter().enumerate() {
        s.push_str(&format!("{f:e}"));
        for (_, v) in columns {
            s.push_str(&format!(",{:e}", v[i]));
        }
        s.push('\n');
    }
    s
}
