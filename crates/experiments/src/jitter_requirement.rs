//! E5 `dfacs jitter-requirement`: TM1-to-S/C jitter along Z (`tm1_z`) and
//! about Z (`tm1_phi`) for nominal and "degraded stability" thrust noise,
//! the exact budget and a time-domain run overlaid, against the scenario's
//! requirement curves (a stand-in: the `lisainstrument` jitter defaults).
//! Also the thrust-noise factors that bring each jitter up to its curve at
//! 20 mHz, the paper's calibration of the degraded case (4.5 on forces,
//! 2.5 on torques): with `S = S_thrust + S_other` at 20 mHz,
//! `factor = sqrt((req^2 - S_other) / S_thrust)`.

use crate::error::{ExperimentError, Result};
use dfacs_dynamics::{ClosedLoop, LoopOutput, OutputSink, ScenarioDrive, SinkError, Stepper};
use dfacs_geometry::{shown, SchemeKind, TestMass, TmAxis};
use dfacs_noise::{Welch, WelchConfig, Window};
use nalgebra::DMatrix;
use serde::Serialize;
use std::collections::BTreeMap;

use dfacs_output::plot::{asd_figure, AsdFigure, Trace};
use dfacs_output::write_whole;
use dfacs_scenario::{Scenario, SourceKind};

use crate::budget::contributions;
use crate::injection::{settle_steps, RunStatus};
use crate::record::{summary_json, ScenarioRecord};
use crate::run::{step_in_chunks, Observer, RunConfig};

/// The calibration frequency.
const CALIBRATION_HZ: f64 = 0.02;
/// The band the jitter figures' y axis is fitted to, Hz: the LISA band up
/// to 0.1 Hz, where the stand-in requirement is compared.
const REQUIREMENT_BAND_HZ: (f64, f64) = (1e-4, 0.1);

/// Which TM1-to-S/C jitter E5 reads: along Z (`tm1_z`) or about Z
/// (`tm1_phi`). Serialised as its label; ordered as its label (`Phi`
/// before `Z`, the order of the summary's keys).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum JitterAxis {
    /// Along Z: `tm1_z`, m.
    Z,
    /// About Z: `tm1_phi`, rad.
    Phi,
}

impl JitterAxis {
    /// Z then Phi.
    pub const BOTH: [JitterAxis; 2] = [JitterAxis::Z, JitterAxis::Phi];

    /// `Z` or `Phi`.
    pub fn label(self) -> &'static str {
        match self {
            JitterAxis::Z => "Z",
            JitterAxis::Phi => "Phi",
        }
    }

    /// The closed-loop output: TM1's z or phi in its housing.
    pub fn output(self) -> LoopOutput {
        let axis = match self {
            JitterAxis::Z => TmAxis::Z,
            JitterAxis::Phi => TmAxis::Phi,
        };
        LoopOutput::Coordinate(TestMass::One, axis)
    }
}

/// One of E5's four jitter cases: an axis under nominal or "degraded
/// stability" thrust noise. Labelled `<axis>_<nominal|degraded>`
/// (`Z_nominal`), serialised and ordered as its label.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct JitterCase {
    /// The jitter.
    pub axis: JitterAxis,
    /// Degraded thrust noise.
    pub degraded: bool,
}

impl JitterCase {
    /// `Z_nominal`, `Phi_degraded`, ...
    pub fn label(self) -> String {
        let noise = if self.degraded { "degraded" } else { "nominal" };
        format!("{}_{noise}", self.axis.label())
    }
}

crate::ids::ordered_by_label!(JitterAxis, JitterCase);

/// The jitter of one output in one noise case at the calibration frequency.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JitterAt {
    /// The unit of the three ASDs (`m/sqrt(Hz)` for Z, `rad/sqrt(Hz)` for Phi).
    pub unit: String,
    /// The exact budget's ASD.
    pub budget_asd: f64,
    /// The requirement curve there.
    pub requirement: f64,
    /// The time-domain ASD (mean PSD over 11 bins around the frequency).
    pub time_domain_asd: f64,
}

/// The thrust-noise factors that bring the nominal jitter to the
/// requirement at the calibration frequency.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Calibration {
    /// The calibration frequency, Hz.
    pub freq_hz: f64,
    /// Factor on the thrust forces (NaN: the non-thrust noise alone exceeds the curve).
    pub force_factor: f64,
    /// Why there is no force factor, if there is none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_factor_reason: Option<String>,
    /// Thrust forces' share of the nominal Z power there.
    pub force_factor_thrust_fraction_at_20_mhz: f64,
    /// Factor on the thrust torques.
    pub torque_factor: f64,
    /// Why there is no torque factor, if there is none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torque_factor_reason: Option<String>,
    /// Thrust torques' share of the nominal Phi power there.
    pub torque_factor_thrust_fraction_at_20_mhz: f64,
    /// The paper's degraded factors.
    pub paper: PaperFactors,
}

/// The paper's degraded-stability factors.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PaperFactors {
    /// On the forces.
    pub force_factor: f64,
    /// On the torques.
    pub torque_factor: f64,
}

/// The requirement curves used.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RequirementRecord {
    /// Where the curves come from.
    pub source: String,
    /// Longitudinal jitter, m/sqrt(Hz).
    pub longitudinal_m_per_sqrt_hz: f64,
    /// Angular jitter above its corner, rad/sqrt(Hz).
    pub angular_rad_per_sqrt_hz: f64,
    /// The angular curve's corner, Hz.
    pub angular_corner_hz: f64,
}

/// E5's report: `summary.json` is its serialisation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JitterReport {
    /// `jitter-requirement`.
    pub experiment: String,
    /// Complete (an interrupted run is an error).
    pub status: RunStatus,
    /// The scheme.
    pub scheme: SchemeKind,
    /// Master seed.
    pub seed: u64,
    /// Analysed length, s.
    pub duration_s: f64,
    /// Settling before the analysis, s.
    pub settling_s: f64,
    /// The scenario run.
    pub scenario: ScenarioRecord,
    /// Each jitter's closed-loop output (`Z` -> `tm1_z`).
    pub outputs: BTreeMap<JitterAxis, LoopOutput>,
    /// The requirement curves.
    pub requirement: RequirementRecord,
    /// Each case at 20 mHz ([`JitterReport::jitter_at`]).
    pub at_20_mhz: BTreeMap<JitterCase, JitterAt>,
    /// The factors at 20 mHz.
    pub calibration: Calibration,
}

impl JitterReport {
    /// The jitter along or about `axis` at 20 mHz, with degraded or
    /// nominal thrust noise.
    pub fn jitter_at(&self, axis: JitterAxis, degraded: bool) -> Option<&JitterAt> {
        self.at_20_mhz.get(&JitterCase { axis, degraded })
    }
}

struct Keep {
    skip: u64,
    series: Vec<Vec<f64>>,
}

impl OutputSink for Keep {
    fn accept(&mut self, step: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        if step >= self.skip {
            for (i, s) in self.series.iter_mut().enumerate() {
                s.push(y[(i, 0)]);
            }
        }
        Ok(())
    }
}

/// Bins each side of 20 mHz the time-domain PSD is averaged over.
const HALF_WINDOW_BINS: usize = 5;

/// The Welch segment of a run of `steps` analysed samples (an eighth of
/// the run, at least 64) and the bin of 20 mHz, if the segment fits in the
/// run and the bins around 20 mHz fit in the spectrum.
fn calibration_bins(steps: u64, fs_hz: f64) -> Option<(usize, usize)> {
    let segment = (steps as usize / 8).max(64);
    let k20 = (CALIBRATION_HZ / (fs_hz / segment as f64)).round() as usize;
    let fits = steps as usize >= segment
        && k20 >= HALF_WINDOW_BINS
        && k20 + HALF_WINDOW_BINS <= segment / 2;
    fits.then_some((segment, k20))
}

/// Refuses, naming the key, a run that cannot resolve the 11 bins around
/// 20 mHz: a loop rate whose Nyquist frequency is too close to 20 mHz
/// (`simulation.dfacs_rate_hz`), or a run too short
/// (`simulation.duration_s`). The segment and the bin of 20 mHz otherwise.
fn check_run(scenario: &Scenario, steps: u64) -> Result<(usize, usize)> {
    let sim = scenario.simulation();
    let fs = sim.dfacs_rate_hz;
    if let Some(bins) = calibration_bins(steps, fs) {
        return Ok(bins);
    }
    // The shortest run that resolves them, if any does at this rate (the
    // bin of 20 mHz grows with the segment, so a longer run only helps).
    let shortest = (6..=60)
        .map(|e| 1u64 << e)
        .find(|&n| calibration_bins(n, fs).is_some())
        .map(|mut hi| {
            let mut lo = hi / 2;
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if calibration_bins(mid, fs).is_some() {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            hi
        });
    let why = "jitter-requirement averages the time-domain PSD over the 11 Welch bins around \
               20 mHz (segments of an eighth of the run)";
    let err = match shortest {
        Some(n) if n > steps => scenario.refuse(
            "simulation.duration_s",
            shown(sim.duration_s),
            format!("expected at least {} s: {why}", shown(n as f64 * sim.dt_s)),
        ),
        _ => scenario.refuse(
            "simulation.dfacs_rate_hz",
            shown(fs),
            format!(
                "expected a loop rate whose Nyquist frequency is well above 20 mHz (at least \
                 {} Hz): {why}",
                shown(4.0 * CALIBRATION_HZ)
            ),
        ),
    };
    Err(err.into())
}

/// Runs the experiment on `config.threads` worker threads (the exact
/// budgets' frequencies in parallel; the same bytes for any count).
pub fn run(
    scenario: &Scenario,
    config: &RunConfig,
    observer: &dyn Observer,
) -> Result<JitterReport> {
    config
        .pool()?
        .install(|| run_on_pool(scenario, config, observer))
}

fn run_on_pool(
    scenario: &Scenario,
    config: &RunConfig,
    observer: &dyn Observer,
) -> Result<JitterReport> {
    let c = config;
    let kind = match c.schemes.as_deref() {
        None => SchemeKind::Optimal,
        Some([k]) => *k,
        Some(_) => {
            return Err(ExperimentError::Setting(
                dfacs_output::error::Setting::field(
                    "schemes",
                    "jitter-requirement runs one scheme",
                ),
            ))
        }
    };
    let duration = scenario.simulation().duration_s;
    crate::run::check_memory(
        8.0 * 2.0 * (duration / scenario.simulation().dt_s),
        &format!("jitter-requirement: a {duration} s run"),
    )?;
    let seed = scenario.simulation().seed;
    let steps = (duration / scenario.simulation().dt_s).round() as u64;
    let fs = scenario.simulation().dfacs_rate_hz;
    let (segment, k20) = check_run(scenario, steps)?;
    let cl = ClosedLoop::new(scenario, kind)?;
    let _out = c.open_out("jitter-requirement")?;
    let rq = scenario.requirements();
    // Each jitter's closed-loop output (`tm1_z`) and unit, from its axis.
    let outputs: [(JitterAxis, String, &str); 2] =
        JitterAxis::BOTH.map(|a| (a, a.output().label(), a.output().unit()));
    let requirement = |axis: JitterAxis, f: f64| match axis {
        JitterAxis::Z => rq.jitter_longitudinal_m_per_sqrt_hz,
        JitterAxis::Phi => rq.jitter_angular_asd(f),
    };
    let (f_lo, f_hi) = (1e-4, 0.45 * fs);
    let n_freq = 300;
    let freqs = crate::run::log_grid(f_lo, f_hi, n_freq);

    // Exact budgets, nominal and degraded; calibration at 20 mHz.
    let mut budgets = Vec::new();
    // (factor, reason, thrust fraction) of the forces (Z) and torques (Phi).
    let mut factors: Vec<(f64, Option<String>, f64)> = Vec::new();
    let mut at_20: BTreeMap<JitterCase, JitterAt> = BTreeMap::new();
    for &(axis, ref output, unit) in &outputs {
        let o = cl.output(output)?;
        for degraded in [false, true] {
            let (_, psd) = contributions(&cl, scenario, o, &freqs, degraded)?;
            budgets.push(
                psd.iter()
                    .map(|r| r.iter().sum::<f64>().sqrt())
                    .collect::<Vec<f64>>(),
            );
            let (names, p20) = contributions(&cl, scenario, o, &[CALIBRATION_HZ], degraded)?;
            let total: f64 = p20[0].iter().sum();
            at_20.insert(
                JitterCase { axis, degraded },
                JitterAt {
                    unit: format!("{unit}/sqrt(Hz)"),
                    budget_asd: total.sqrt(),
                    requirement: requirement(axis, CALIBRATION_HZ),
                    time_domain_asd: f64::NAN,
                },
            );
            if !degraded {
                let kind = match axis {
                    JitterAxis::Z => SourceKind::ThrustForce,
                    JitterAxis::Phi => SourceKind::ThrustTorque,
                };
                let thrust: f64 = names
                    .iter()
                    .zip(&p20[0])
                    .filter(|(n, _)| n.kind() == kind)
                    .map(|(_, p)| p)
                    .sum();
                let other = total - thrust;
                let req2 = requirement(axis, CALIBRATION_HZ).powi(2);
                let factor = if req2 > other && thrust > 0.0 {
                    ((req2 - other) / thrust).sqrt()
                } else {
                    f64::NAN
                };
                let reason = factor.is_nan().then(|| {
                    "the non-thrust noise alone exceeds the requirement at 20 mHz".to_string()
                });
                factors.push((factor, reason, thrust / total));
            }
        }
    }
    let [(force_factor, force_reason, force_fraction), (torque_factor, torque_reason, torque_fraction)]: [(f64, Option<String>, f64); 2] =
        factors
            .try_into()
            .map_err(|_| ExperimentError::Analysis("internal: expected the force and torque factors".to_string()))?;
    let calibration = Calibration {
        freq_hz: CALIBRATION_HZ,
        force_factor,
        force_factor_reason: force_reason,
        force_factor_thrust_fraction_at_20_mhz: force_fraction,
        torque_factor,
        torque_factor_reason: torque_reason,
        torque_factor_thrust_fraction_at_20_mhz: torque_fraction,
        paper: PaperFactors {
            force_factor: 4.5,
            torque_factor: 2.5,
        },
    };

    // Time domain, nominal and degraded, same noise streams.
    let settle = settle_steps(scenario);
    let names: Vec<&str> = outputs.iter().map(|o| o.1.as_str()).collect();
    let welch = Welch::new(WelchConfig::new(Window::Hann, segment), fs)?;
    let mut measured = Vec::new();
    for degraded in [false, true] {
        let mut drive = ScenarioDrive::new(&cl, scenario, seed, 0, 1, degraded)?;
        let mut keep = Keep {
            skip: settle,
            // (`vec![v; n]` clones `v` without its capacity.)
            series: (0..names.len())
                .map(|_| Vec::with_capacity(steps as usize))
                .collect(),
        };
        let task = if degraded { "degraded" } else { "nominal" };
        let cancelled = step_in_chunks(
            &mut Stepper::new(&cl, &names, 1)?,
            settle + steps,
            &mut drive,
            &mut keep,
            (task, observer),
            Some(&c.cancel),
        )?;
        if cancelled {
            return Err(ExperimentError::Interrupted(format!(
                "interrupted: nothing written to {}",
                c.where_to()
            )));
        }
        for s in &keep.series {
            measured.push(welch.estimate(s)?);
        }
    }

    let wf = welch.freq_hz();
    for (i, (axis, _, _)) in outputs.iter().enumerate() {
        for (case, degraded) in [false, true].into_iter().enumerate() {
            // Mean PSD over the 11 bins around 20 mHz (a smoother estimate).
            let psd = &measured[case * 2 + i].psd;
            let window = k20 - HALF_WINDOW_BINS..=k20 + HALF_WINDOW_BINS;
            let mean = psd[window].iter().sum::<f64>() / 11.0;
            let axis = *axis;
            if let Some(entry) = at_20.get_mut(&JitterCase { axis, degraded }) {
                entry.time_domain_asd = mean.sqrt();
            }
        }
    }

    if let Some(out) = c.out.as_deref() {
        // CSV of the budgets and requirement; plots.
        let mut csv = String::from("freq_hz");
        for (_, output, _) in &outputs {
            for case in ["nominal", "degraded", "requirement"] {
                csv.push(',');
                csv.push_str(&dfacs_output::column_name(&[output.as_str(), case]));
            }
        }
        csv.push('\n');
        for (k, f) in freqs.iter().enumerate() {
            csv.push_str(&format!(
                "{f:e},{:e},{:e},{:e},{:e},{:e},{:e}\n",
                budgets[0][k],
                budgets[1][k],
                requirement(JitterAxis::Z, *f),
                budgets[2][k],
                budgets[3][k],
                requirement(JitterAxis::Phi, *f)
            ));
        }
        write_whole(&out.join("budget.csv"), csv.as_bytes())?;
        for (i, (axis, output, unit)) in outputs.iter().enumerate() {
            let td: Vec<Vec<f64>> = [0, 1]
                .iter()
                .map(|case| measured[case * 2 + i].asd())
                .collect();
            let req: Vec<f64> = freqs.iter().map(|&f| requirement(*axis, f)).collect();
            let traces = [
                Trace {
                    label: "budget, nominal",
                    x: &freqs,
                    y: &budgets[2 * i],
                },
                Trace {
                    label: "budget, degraded",
                    x: &freqs,
                    y: &budgets[2 * i + 1],
                },
                Trace {
                    label: "time domain, nominal",
                    x: &wf[1..],
                    y: &td[0][1..],
                },
                Trace {
                    label: "time domain, degraded",
                    x: &wf[1..],
                    y: &td[1][1..],
                },
            ];
            // The y axis fits 0.1-100 mHz, where the requirement applies:
            // the zero-order hold's notch at Nyquist is cut at the frame.
            asd_figure(
                &out.join(format!("jitter_{axis}.svg")),
                &AsdFigure {
                    title: &format!(
                        "TM1-to-S/C jitter {output} ({kind}), requirement stand-in dashed"
                    ),
                    y_label: &format!("ASD of {output} [{unit}/sqrt(Hz)]"),
                    traces: &traces,
                    reference: Some(Trace {
                        label: "requirement (stand-in)",
                        x: &freqs,
                        y: &req,
                    }),
                    y_fit_hz: Some(REQUIREMENT_BAND_HZ),
                    y_decades: None,
                },
            )?;
        }
    }
    let report = JitterReport {
        experiment: "jitter-requirement".to_string(),
        status: RunStatus::Complete,
        scheme: kind,
        seed,
        duration_s: duration,
        settling_s: settle as f64 * scenario.simulation().dt_s,
        scenario: ScenarioRecord::of(scenario),
        outputs: outputs
            .iter()
            .map(|&(axis, _, _)| (axis, axis.output()))
            .collect(),
        requirement: RequirementRecord {
            source: "stand-in: lisainstrument jitter defaults".to_string(),
            longitudinal_m_per_sqrt_hz: rq.jitter_longitudinal_m_per_sqrt_hz,
            angular_rad_per_sqrt_hz: rq.jitter_angular_rad_per_sqrt_hz,
            angular_corner_hz: rq.jitter_angular_corner_hz,
        },
        at_20_mhz: at_20,
        calibration,
    };
    if let Some(out) = c.out.as_deref() {
        write_whole(&out.join("summary.json"), &summary_json(&report)?)?;
    }
    Ok(report)
}
