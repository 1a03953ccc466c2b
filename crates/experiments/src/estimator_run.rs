//! E7 `dfacs estimator-run`: the differential-acceleration estimator on a
//! simulated run with a 0.1 pN sine on TM1 along x1 (the scenario's
//! `[experiments.estimator]`).
//!
//! The estimator of TM k (weights from `dfacs_geometry::AccelerationEstimator`,
//! the GRS-noise-weighted least-norm combination) is computed from the
//! sensor channels and the commanded y forces the loop produced:
//!
//! `est = sum_c w_c y_c'' + sum_j v_j F_j / m`
//!
//! with accelerations by the central second difference at the DFACS rate,
//! `y''[n] = (y[n+1] - 2 y[n] + y[n-1]) / dt^2`. Forces, like every input,
//! are held over a sample (ZOH), and for a held force the second difference
//! of a double integrator is exactly the mean of the two forces around the
//! sample, `(F[n-1] + F[n]) / 2m`: so every force-like quantity (commanded
//! forces, true accelerations) enters as that two-sample mean, and the
//! estimate equals the true combination plus the second-differenced
//! sensing noise, to rounding. Every series is then low-passed by three
//! cascaded 1 s moving averages (a 3 L - 2 tap FIR, L samples per second,
//! response sinc^3: -0.05 % at 10 mHz, nulls at every multiple of 1 Hz) and
//! sampled at 1 Hz for the analysis. One block mean would not do: the second
//! difference lifts the sensing noise as f^2 up to the DFACS Nyquist, and a
//! single moving average folds it back into the band (the aliased part
//! grows as f; three push it to f^3, far under the in-band sensing noise).
//!
//! Truths the simulator knows: the TM's own acceleration along its x axis
//! (`tm<k>_acc_x`, the injected sine plus stray and actuation terms) and the
//! true differential acceleration the estimator measures (the paper's
//! `Delta a_true`), `sum_c w_c (TM part of channel c)'' - sum_j v_j F_j / m`
//! from the true TM accelerations `tm<k>_acc_x`, `tm<k>_acc_y`.
//!
//! Metrics (`summary.json`): `amplitude_ratio` (least-squares sine fit of
//! the low-passed TM1 estimate at the injection frequency with a quadratic
//! trend, corrected for the filter's gain, over the injected `F / m`),
//! `tracking_limit_hz` (the highest frequency below which the estimate's
//! ASD stays within a factor 2 of the true differential acceleration's;
//! paper 0.6 mHz), `noise_over_requirement` (median of the estimate's ASD
//! over the TM acceleration requirement below that frequency, the injection
//! line excluded; paper 5-6). Files: `<scheme>.mcap`, `series.csv` (1 s
//! means), `asd.csv` (LPSD breakdown), `summary.json`, `asd_tm1.svg`,
//! `asd_tm2.svg`, `timeseries_tm1.svg` (low-passed, 3rd-order Butterworth
//! at 2 mHz applied forward, and detrended, as the paper's figure).

use std::path::Path;

use crate::error::{Context, ExperimentError, Result};
use dfacs_dynamics::{ClosedLoop, InputSource, OutputSink, ScenarioDrive, SinkError, Stepper};
use dfacs_geometry::{
    AccelerationEstimator, Command, SchemeKind, Sensitivity, SensorChannel, TestMass, TmAxis,
};
use dfacs_noise::{
    cascaded_mean_taps, fit_sinusoid_with_quadratic_trend, lpsd, remove_linear_trend, Butterworth3,
    LpsdConfig, Window,
};
use dfacs_scenario::Scenario;
use nalgebra::DMatrix;
use serde::Serialize;

use dfacs_output::plot::{asd_plot_with_reference, time_plot, Trace};
use dfacs_output::write_whole;

use crate::injection::{settle_steps, RunStatus};
use crate::log::{logged_outputs, StepLog};
use crate::record::{summary_json, ScenarioRecord};
use crate::run::{step_in_chunks, Cancel, Observer, RunConfig, Silent};

/// One TM's E7 metrics.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EstimatorTmReport {
    /// The TM (1 or 2).
    pub tm: u8,
    /// Fitted estimate amplitude over the injected acceleration.
    pub amplitude_ratio: f64,
    /// Fitted amplitude of the estimate at the line, m/s^2.
    pub fitted_amplitude_m_per_s2: f64,
    /// Fitted amplitude of the true differential acceleration, m/s^2.
    pub truth_fitted_amplitude_m_per_s2: f64,
    /// Highest frequency below which the estimate's ASD stays within x2 of the truth's, Hz.
    pub tracking_limit_hz: f64,
    /// Median estimate ASD over the requirement below the tracking limit (line left out).
    pub noise_over_requirement: f64,
    /// Bins behind that median.
    pub noise_over_requirement_bins: usize,
}

/// The injected force sine.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EstimatorInjection {
    /// The closed-loop input (`inj_F_x1`).
    pub input: String,
    /// Force amplitude, N.
    pub amplitude_n: f64,
    /// Frequency, Hz.
    pub freq_hz: f64,
    /// The TM acceleration it makes, m/s^2.
    pub acceleration_m_per_s2: f64,
}

/// The paper's E7 figures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EstimatorPaper {
    /// Tracking limit, Hz.
    pub tracking_limit_hz: f64,
    /// Noise over requirement.
    pub noise_over_requirement: String,
}

/// E7's report: `summary.json` is its serialisation (TM1's metrics also at
/// the top level).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EstimatorReport {
    /// `estimator-run`.
    pub experiment: String,
    /// Complete (an interrupted run is an error, with no analysis).
    pub status: RunStatus,
    /// The scheme.
    pub scheme: String,
    /// Master seed.
    pub seed: u64,
    /// Analysed length, s.
    pub duration_s: f64,
    /// The scenario run.
    pub scenario: ScenarioRecord,
    /// The injected sine.
    pub injection: EstimatorInjection,
    /// TM1's amplitude ratio.
    pub amplitude_ratio: f64,
    /// TM1's tracking limit, Hz.
    pub tracking_limit_hz: f64,
    /// TM1's noise over the requirement.
    pub noise_over_requirement: f64,
    /// TM1's metrics.
    pub tm1: EstimatorTmReport,
    /// TM2's metrics.
    pub tm2: EstimatorTmReport,
    /// How the estimate is formed.
    pub differentiation: String,
    /// The spectral estimator.
    pub spectra: String,
    /// The paper's figures.
    pub paper: EstimatorPaper,
}

/// The input the injected force sine drives (TM1 along x1).
pub const INJECTION_INPUT: &str = "inj_F_x1";

/// Samples averaged into one analysed sample (1 s at 10 Hz).
const BLOCK_S: f64 = 1.0;
/// Cascaded `BLOCK_S` means of the anti-alias filter.
const MEANS: usize = 3;
/// Corner of the third-order Butterworth low-pass of the amplitude fit and
/// the time-series plot (the paper's).
const LOWPASS_HZ: f64 = 2e-3;
/// Tracking tolerance: estimate ASD within this factor of the truth's.
const TRACKING_FACTOR: f64 = 2.0;

/// The linear pieces of one TM's estimator, as indices into the stepper's
/// selected outputs.
#[derive(Clone, Debug)]
struct Terms {
    /// (selected output, weight) of each sensor channel's acceleration.
    channels: Vec<(usize, f64)>,
    /// (selected output, weight / m) of each commanded force.
    commands: Vec<(usize, f64)>,
    /// (selected output, weight) of each true TM acceleration in `Delta a_true`.
    truth_terms: Vec<(usize, f64)>,
    /// The TM's own true acceleration along x.
    own_acceleration: usize,
    /// The TM's own IFO x channel (weight 1 in the estimate).
    own_channel: usize,
}

/// The analysed series of one TM (low-passed, 1 Hz).
#[derive(Clone, Debug, Default)]
struct Series {
    /// The TM's IFO x channel's acceleration alone (what the estimator cleans).
    own_channel: Vec<f64>,
    estimate: Vec<f64>,
    sensor_part: Vec<f64>,
    command_part: Vec<f64>,
    own_acceleration: Vec<f64>,
    differential_truth: Vec<f64>,
}

impl Series {
    fn columns(&self) -> [(&'static str, &Vec<f64>); 6] {
        [
            ("ifo_x_own", &self.own_channel),
            ("estimate", &self.estimate),
            ("sensor_part", &self.sensor_part),
            ("command_part", &self.command_part),
            ("tm_acc_x_true", &self.own_acceleration),
            ("delta_a_true", &self.differential_truth),
        ]
    }
}

/// Computes the estimators of every realisation (stepper column) at the
/// DFACS rate, low-passes and decimates them.
struct EstimatorSink {
    /// The log of column 0, if any.
    log: Option<StepLog>,
    /// Both TMs' terms, per column (realisations may differ in their
    /// estimator weights: GRS noise levels do not change the loop).
    terms: Vec<[Terms; 2]>,
    dt_s: f64,
    settle_steps: u64,
    /// Samples per output sample.
    block: usize,
    /// Keep every series (`false`: only the estimate and `Delta a_true`).
    full: bool,
    /// Previous two output matrices (all selected outputs), oldest first.
    history: [DMatrix<f64>; 2],
    seen: u64,
    /// The anti-alias FIR (three cascaded `block`-sample means).
    kernel: Vec<f64>,
    /// Ring of the last `kernel.len()` quantities: slot `s`, column `c` at
    /// `s * columns + c`; both TMs' six quantities each.
    ring: Vec<[[f64; 6]; 2]>,
    /// The ring slot written next (the oldest once the ring is full).
    next: usize,
    /// Quantities computed so far (after settling).
    computed: u64,
    /// Per column, both TMs' series.
    series: Vec<[Series; 2]>,
}

/// Analysed (1 s) samples [`EstimatorSink`] makes from a run of `steps`
/// steps settling for `settle` steps: quantities exist from step
/// `max(settle + 1, 2)` (a second difference needs the two steps before),
/// one output per `block` once the `3 block - 2` tap filter is full.
fn analysed_samples(steps: u64, settle: u64, block: usize) -> usize {
    let taps = (MEANS * (block - 1) + 1) as u64;
    let computed = steps.saturating_sub((settle + 1).max(2));
    if computed < taps {
        0
    } else {
        ((computed - taps) / block as u64 + 1) as usize
    }
}

impl EstimatorSink {
    fn new(
        log: Option<StepLog>,
        terms: Vec<[Terms; 2]>,
        dt_s: f64,
        settle_steps: u64,
        block: usize,
        full: bool,
    ) -> Result<Self> {
        let kernel = cascaded_mean_taps(block, MEANS)?;
        let columns = terms.len();
        Ok(EstimatorSink {
            log,
            dt_s,
            settle_steps,
            block,
            full,
            history: [DMatrix::zeros(0, 0), DMatrix::zeros(0, 0)],
            seen: 0,
            ring: vec![[[0.0; 6]; 2]; kernel.len() * columns],
            next: 0,
            kernel,
            computed: 0,
            series: vec![Default::default(); columns],
            terms,
        })
    }

    /// The six quantities of `terms` for column `col` at the middle sample
    /// of `(prev2, prev1, now)`.
    fn quantities(&self, t: &Terms, now: &DMatrix<f64>, col: usize) -> [f64; 6] {
        let (p2, p1) = (&self.history[0], &self.history[1]);
        let dt2 = self.dt_s * self.dt_s;
        let second_difference =
            |i: usize| (now[(i, col)] - 2.0 * p1[(i, col)] + p2[(i, col)]) / dt2;
        // A held quantity's value matching the second difference at n - 1.
        let held = |i: usize| 0.5 * (p2[(i, col)] + p1[(i, col)]);
        let sensor: f64 = t
            .channels
            .iter()
            .map(|&(i, w)| w * second_difference(i))
            .sum();
        let command: f64 = t.commands.iter().map(|&(i, v)| v * held(i)).sum();
        let truth: f64 = t.truth_terms.iter().map(|&(i, w)| w * held(i)).sum::<f64>() + command;
        [
            second_difference(t.own_channel),
            sensor + command,
            sensor,
            command,
            held(t.own_acceleration),
            truth,
        ]
    }
}

impl OutputSink for EstimatorSink {
    fn accept(&mut self, step: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        if let Some(log) = self.log.as_mut() {
            log.record(step, y)
                .map_err(|e| SinkError::new(crate::full_message(&e)))?;
        }
        let columns = self.terms.len();
        let taps = self.kernel.len();
        // Quantities at step - 1 need steps - 2, - 1 and the current one.
        if self.seen >= 2 && step > self.settle_steps {
            for col in 0..columns {
                let q = [0, 1].map(|k| self.quantities(&self.terms[col][k], y, col));
                self.ring[self.next * columns + col] = q;
            }
            self.next = (self.next + 1) % taps;
            self.computed += 1;
            // One output per `block` inputs once the filter is full; output
            // j is centred on input sample (j + 1.5) block - 1 after settling.
            let full = self.computed >= taps as u64;
            if full && (self.computed - taps as u64).is_multiple_of(self.block as u64) {
                for col in 0..columns {
                    for k in 0..2 {
                        let mut v = [0.0; 6];
                        for (t, tap) in self.kernel.iter().enumerate() {
                            let sample = &self.ring[((self.next + t) % taps) * columns + col][k];
                            for (acc, x) in v.iter_mut().zip(sample) {
                                *acc += tap * x;
                            }
                        }
                        let [o, e, s, c, a, d] = v;
                        let out = &mut self.series[col][k];
                        out.estimate.push(e);
                        out.differential_truth.push(d);
                        if self.full {
                            out.own_channel.push(o);
                            out.sensor_part.push(s);
                            out.command_part.push(c);
                            out.own_acceleration.push(a);
                        }
                    }
                }
            }
        }
        if self.history[1].shape() != y.shape() {
            self.history = [y.clone(), y.clone()];
        } else {
            self.history.swap(0, 1);
            self.history[1].copy_from(y);
        }
        self.seen += 1;
        Ok(())
    }
}

/// The estimator terms of `tm` as indices into `selected` (extended with
/// any output it needs).
fn terms(
    tm: TestMass,
    scenario: &Scenario,
    selected: &mut Vec<String>,
) -> Result<(Terms, AccelerationEstimator)> {
    let est = AccelerationEstimator::build(tm, scenario.geometry(), scenario.grs_y_noise_floors())?;
    let mut index = |name: String| -> usize {
        match selected.iter().position(|n| *n == name) {
            Some(i) => i,
            None => {
                selected.push(name);
                selected.len() - 1
            }
        }
    };
    let sens = Sensitivity::matched(scenario.geometry());
    let m = scenario.test_mass().mass_kg;
    let mut channels = Vec::new();
    let mut truth: Vec<(String, f64)> = Vec::new();
    for ch in SensorChannel::ALL {
        let w = est.channel_weight(ch);
        if w == 0.0 {
            continue;
        }
        channels.push((index(ch.label().to_string()), w));
        // The TM part of this channel: its readout of each TM's own motion.
        for other in TestMass::BOTH {
            let readout = sens.tm_in_housing[other.index()].row(ch.index());
            for axis in TmAxis::ALL {
                let g = readout[axis.index()];
                if g == 0.0 {
                    continue;
                }
                if !matches!(axis, TmAxis::X | TmAxis::Y) {
                    return Err(ExperimentError::Analysis(format!(
                        "estimator channel {ch} reads TM{} {} : the true differential \
                         acceleration only knows x and y",
                        other.number(),
                        axis.label()
                    )));
                }
                truth.push((format!("tm{}_acc_{}", other.number(), axis.label()), w * g));
            }
        }
    }
    let commands = Command::ALL
        .iter()
        .filter(|c| est.command_weight(**c) != 0.0)
        .map(|c| (index(c.label().to_string()), est.command_weight(*c) / m))
        .collect();
    // The truth's commanded part is the same held forces the estimate
    // subtracts, so it is added in `quantities`; here only the accelerations.
    let truth_terms = truth.into_iter().map(|(n, w)| (index(n), w)).collect();
    let own_acceleration = index(format!("tm{}_acc_x", tm.number()));
    let own_channel = index(
        SensorChannel::ifo(tm, TmAxis::X)
            .expect("the IFO senses x")
            .label()
            .to_string(),
    );
    Ok((
        Terms {
            channels,
            commands,
            truth_terms,
            own_acceleration,
            own_channel,
        },
        est,
    ))
}

/// The result of a run: per realisation the series of both TMs at 1 s, and
/// whether it was cut.
struct Run {
    series: Vec<[Series; 2]>,
    interrupted: bool,
}

/// How [`simulate`] runs: with a log, progress and cancellation (`dfacs
/// estimator-run`) or as a campaign's realisations.
struct RunMode<'a> {
    /// The log of column 0.
    log: Option<StepLog>,
    /// Hears the progress.
    observer: &'a dyn Observer,
    /// Stops the run between chunks (a campaign's realisations finish: `None`).
    cancel: Option<&'a Cancel>,
    /// Keep every series, not only the estimate and `Delta a_true`.
    full: bool,
}

/// Steps the loops with the estimator sink: column `r` is realisation `r`
/// of `drive` on `loops[r]` (or on `loops[0]` if it is the only one), its
/// estimator from `scenarios[r]`; logs column 0 when asked.
fn simulate(
    loops: &[&ClosedLoop],
    scenarios: &[&Scenario],
    drive: &mut impl InputSource,
    steps: u64,
    settle: u64,
    mode: RunMode,
) -> Result<Run> {
    let mut selected = if mode.log.is_some() {
        logged_outputs()
    } else {
        Vec::new()
    };
    let mut terms_per_column = Vec::with_capacity(scenarios.len());
    for s in scenarios {
        let (t1, _) = terms(TestMass::One, s, &mut selected)?;
        let (t2, _) = terms(TestMass::Two, s, &mut selected)?;
        terms_per_column.push([t1, t2]);
    }
    let dt = loops[0].dt_s;
    let block = ((BLOCK_S / dt).round() as usize).max(1);
    let mut sink = EstimatorSink::new(mode.log, terms_per_column, dt, settle, block, mode.full)?;
    let names: Vec<&str> = selected.iter().map(String::as_str).collect();
    let mut stepper = match loops {
        [cl] => Stepper::new(cl, &names, scenarios.len())?,
        _ => Stepper::for_loops(loops, &names)?,
    };
    let was_interrupted = step_in_chunks(
        &mut stepper,
        steps,
        drive,
        &mut sink,
        ("estimator-run", mode.observer),
        mode.cancel,
    )
    .context("writing the MCAP log")?;
    if let Some(log) = sink.log.take() {
        log.finish(was_interrupted)?;
    }
    Ok(Run {
        series: sink.series,
        interrupted: was_interrupted,
    })
}

/// Steps of a run of `duration_s` after `settle` steps: two more than the
/// analysed span, for the second difference's neighbours.
fn run_steps(settle: u64, duration_s: f64, dt_s: f64) -> u64 {
    settle + (duration_s / dt_s).round() as u64 + 2
}

/// The spectral estimate of every analysed series.
fn spectrum_config() -> LpsdConfig {
    let mut cfg = LpsdConfig::new(Window::BlackmanHarris92);
    cfg.jdes = 300;
    cfg.kdes = 50;
    cfg
}

/// E7's metrics of one TM.
#[derive(Clone, Copy, Debug)]
struct TmMetrics {
    amplitude_ratio: f64,
    fitted_amplitude: f64,
    truth_fitted_amplitude: f64,
    tracking_limit_hz: f64,
    noise_over_requirement: f64,
    bins: usize,
}

/// The metrics of one TM from its 1 Hz `estimate` and `truth` (`Delta
/// a_true`) series and their ASDs on `freqs`; the injection of `freq_hz`
/// is `injected` m/s^2.
fn tm_metrics(
    scenario: &Scenario,
    (estimate, truth): (&[f64], &[f64]),
    (freqs, est_asd, truth_asd): (&[f64], &[f64], &[f64]),
    freq_hz: f64,
    injected: f64,
) -> Result<TmMetrics> {
    let fs = 1.0 / BLOCK_S;
    let req = &scenario.requirements().tm_acceleration;
    // Fitted on the low-passed series (the rectangular window of a plain
    // fit leaks the second-differenced sensing noise, PSD ~ f^4 up to
    // 0.5 Hz, onto the line) together with a quadratic trend (the red
    // noise below the line drifts over a run of a few periods).
    // The filter starts at rest: its turn-on transient (the estimate is
    // a second difference, so the first samples act as a step of their
    // running sum) is left out.
    let lowpass = Butterworth3::new(LOWPASS_HZ, fs)?;
    let gain = lowpass.gain(freq_hz);
    let skip = lowpass.settle_samples();
    let fit_lowpassed = |x: &[f64]| {
        let y = lowpass.filter(x);
        fit_sinusoid_with_quadratic_trend(&y[skip.min(y.len())..], fs, freq_hz)
            .map_or(f64::NAN, |fit| fit.amplitude)
            / gain
    };
    let fit = fit_lowpassed(estimate);
    let limit = tracking_limit(freqs, est_asd, truth_asd, TRACKING_FACTOR);
    // Away from the line: bins within a factor 1.5 of it hold the sine.
    let ratios: Vec<f64> = freqs
        .iter()
        .zip(est_asd)
        .filter(|(f, _)| **f <= limit && (**f / freq_hz).ln().abs() > 1.5f64.ln())
        .map(|(f, a)| a / req.asd(*f))
        .collect();
    Ok(TmMetrics {
        amplitude_ratio: fit / injected,
        fitted_amplitude: fit,
        truth_fitted_amplitude: fit_lowpassed(truth),
        tracking_limit_hz: limit,
        bins: ratios.len(),
        noise_over_requirement: dfacs_noise::median(ratios),
    })
}

/// Metric names of E7 in a campaign (`estimator:<name>`), in the order
/// [`campaign_run`] returns them.
pub fn campaign_metric_names() -> Vec<String> {
    ["tm1", "tm2"]
        .iter()
        .flat_map(|tm| {
            [
                "amplitude_ratio",
                "tracking_limit_hz",
                "noise_over_requirement",
            ]
            .map(|m| format!("estimator:{tm}_{m}"))
        })
        .collect()
}

/// The spectra a campaign's E7 records per realisation, in the order of
/// the ASDs [`campaign_run`] returns.
pub const CAMPAIGN_SPECTRA: [&str; 4] = [
    "tm1_estimate",
    "tm1_delta_a_true",
    "tm2_estimate",
    "tm2_delta_a_true",
];

/// Frequencies of [`CAMPAIGN_SPECTRA`] for a campaign of `duration_s`
/// after `settle` steps at `dt_s`.
pub fn campaign_freqs(settle: u64, duration_s: f64, dt_s: f64) -> Result<Vec<f64>> {
    let block = ((BLOCK_S / dt_s).round() as usize).max(1);
    let n = analysed_samples(run_steps(settle, duration_s, dt_s), settle, block);
    Ok(
        dfacs_noise::lpsd_plan(n, 1.0 / BLOCK_S, &spectrum_config())?
            .iter()
            .map(|b| b.freq_hz)
            .collect(),
    )
}

/// One campaign realisation's E7 result.
pub struct CampaignResult {
    /// [`campaign_metric_names`]'s values.
    pub metrics: Vec<f64>,
    /// The ASDs of [`CAMPAIGN_SPECTRA`] on [`campaign_freqs`].
    pub asd: Vec<Vec<f64>>,
}

/// E7 for a campaign: realisation `r` of `drive` (its noise, with the
/// `inj_F_x1` sine of `scenarios[r]`'s `[experiments.estimator]` already
/// added) and the estimator of `scenarios[r]`, all stepped together, each
/// on its loop `loops[r]` (loops of the same states, inputs and outputs,
/// see [`Stepper::for_loops`]), for `duration_s` after `settle` steps,
/// analysed exactly as `dfacs estimator-run` analyses its run. Only the 1 Hz estimate and `Delta
/// a_true` are kept while stepping (4 series of `duration_s` samples per
/// realisation).
pub fn campaign_run(
    loops: &[&ClosedLoop],
    scenarios: &[&Scenario],
    drive: &mut impl InputSource,
    duration_s: f64,
    settle: u64,
) -> Result<Vec<CampaignResult>> {
    let mode = RunMode {
        log: None,
        observer: &Silent,
        cancel: None,
        full: false,
    };
    if loops.len() != scenarios.len() {
        return Err(ExperimentError::Analysis(format!(
            "{} loops for {} realisations: one loop per realisation",
            loops.len(),
            scenarios.len()
        )));
    }
    let steps = run_steps(settle, duration_s, loops[0].dt_s);
    let run = simulate(loops, scenarios, drive, steps, settle, mode)?;
    let cfg = spectrum_config();
    let fs = 1.0 / BLOCK_S;
    run.series
        .iter()
        .zip(scenarios)
        .map(|(series, scenario)| {
            let ex = scenario.experiments();
            let injected = ex.estimator_force_amplitude_n / scenario.test_mass().mass_kg;
            let mut metrics = Vec::with_capacity(6);
            let mut asd = Vec::with_capacity(4);
            for s in series {
                let est = lpsd(&s.estimate, fs, &cfg)?;
                let truth = lpsd(&s.differential_truth, fs, &cfg)?;
                let (e, t) = (est.asd(), truth.asd());
                let m = tm_metrics(
                    scenario,
                    (&s.estimate, &s.differential_truth),
                    (&est.freq_hz, &e, &t),
                    ex.estimator_freq_hz,
                    injected,
                )?;
                metrics.extend([
                    m.amplitude_ratio,
                    m.tracking_limit_hz,
                    m.noise_over_requirement,
                ]);
                asd.extend([e, t]);
            }
            Ok(CampaignResult { metrics, asd })
        })
        .collect()
}

/// The highest frequency `f` such that every bin below it has
/// `est / truth <= factor` (NaN if the lowest bin already fails).
fn tracking_limit(freqs: &[f64], est: &[f64], truth: &[f64], factor: f64) -> f64 {
    let mut limit = f64::NAN;
    for ((f, e), t) in freqs.iter().zip(est).zip(truth) {
        if e / t > factor {
            break;
        }
        limit = *f;
    }
    limit
}

/// Runs the experiment on `scenario` (`[experiments.estimator]`, one scheme:
/// optimal unless `config.schemes` names another).
pub fn run(
    scenario: &Scenario,
    config: &RunConfig,
    observer: &dyn Observer,
) -> Result<EstimatorReport> {
    let c = config;
    let ex = scenario.experiments();
    let kind = match c.schemes.as_deref() {
        None => SchemeKind::Optimal,
        Some([k]) => *k,
        Some(_) => {
            return Err(ExperimentError::Setting(
                dfacs_output::error::Setting::field("schemes", "estimator-run runs one scheme"),
            ))
        }
    };
    let duration = ex.estimator_duration_s;
    let freq_hz = ex.estimator_freq_hz;
    if !(duration.is_finite() && duration * freq_hz >= 4.0) {
        return Err(scenario
            .refuse(
                "experiments.estimator.duration_s",
                duration,
                format!(
                    "expected at least four periods of the {freq_hz} Hz injection, {} s",
                    4.0 / freq_hz
                ),
            )
            .into());
    }
    let decimation = c.decimation(scenario.simulation().dfacs_rate_hz)?;
    let seed = scenario.simulation().seed;
    // Both TMs' six series at 1 s, kept to the end of the run.
    crate::run::check_memory(
        8.0 * 12.0 * duration / BLOCK_S,
        &format!("estimator-run: a {duration} s run"),
    )?;
    // The loop and its drive are checked before the folder is opened.
    let cl = ClosedLoop::new(scenario, kind)?;
    let dt = scenario.simulation().dt_s;
    let settle = settle_steps(scenario);
    let steps = run_steps(settle, duration, dt);
    let mut drive = ScenarioDrive::new(&cl, scenario, seed, 0, 1, false)?;
    let amplitude = ex.estimator_force_amplitude_n;
    drive.add_sine(&cl, INJECTION_INPUT, amplitude, freq_hz)?;
    let _out = c.open_out("estimator-run")?;
    if let Some(dir) = c.log_dir() {
        crate::log::write_layout(dir, &[INJECTION_INPUT])?;
    }

    let path = c.where_to() + &format!("/{}.mcap", kind.name());
    let log = match c.log_dir() {
        Some(dir) => Some(StepLog::for_run(
            dir,
            "estimator-run",
            (&cl, scenario),
            &drive,
            (decimation, c.log_compression),
            (settle, steps),
        )?),
        None => None,
    };
    let mode = RunMode {
        log,
        observer,
        cancel: Some(&c.cancel),
        full: true,
    };
    let run = simulate(&[&cl], &[scenario], &mut drive, steps, settle, mode)?;
    if run.interrupted {
        return Err(ExperimentError::Interrupted(format!(
            "interrupted: {path} holds the run so far, marked interrupted; no analysis"
        )));
    }
    analyse(
        scenario,
        kind,
        seed,
        duration,
        amplitude,
        freq_hz,
        &run,
        c.out.as_deref(),
    )
}

#[allow(clippy::too_many_arguments)]
fn analyse(
    scenario: &Scenario,
    kind: SchemeKind,
    seed: u64,
    duration: f64,
    amplitude: f64,
    freq_hz: f64,
    run: &Run,
    out: Option<&Path>,
) -> Result<EstimatorReport> {
    let fs = 1.0 / BLOCK_S;
    let m = scenario.test_mass().mass_kg;
    let injected = amplitude / m;
    let req = &scenario.requirements().tm_acceleration;
    let series = &run.series[0];

    // Series CSV; sample j is centred 1.5 (1 s - dt) after the j-th second.
    let centre_s = 1.5 * (BLOCK_S - scenario.simulation().dt_s);
    let mut csv = String::from("time_s");
    for tm in TestMass::BOTH {
        for (name, _) in series[tm.index()].columns() {
            csv.push(',');
            csv.push_str(&dfacs_output::column_name(&[
                &format!("tm{}", tm.number()),
                name,
            ]));
        }
    }
    csv.push('\n');
    let n = series[0].estimate.len();
    for i in 0..n {
        csv.push_str(&format!("{:e}", i as f64 * BLOCK_S + centre_s));
        for s in series {
            for (_, col) in s.columns() {
                csv.push_str(&format!(",{:e}", col[i]));
            }
        }
        csv.push('\n');
    }
    if let Some(out) = out {
        write_whole(&out.join("series.csv"), csv.as_bytes())?;
    }

    // Spectra: LPSD of every series (log-spaced, many averages at the top).
    let cfg = spectrum_config();
    let mut asd_cols: Vec<(String, Vec<f64>)> = Vec::new();
    let mut freqs = Vec::new();
    let mut per_tm = Vec::new();
    for tm in TestMass::BOTH {
        let s = &series[tm.index()];
        let residual: Vec<f64> = s
            .estimate
            .iter()
            .zip(&s.differential_truth)
            .map(|(e, t)| e - t)
            .collect();
        let mut spectra = Vec::new();
        for (name, col) in s.columns().into_iter().chain([("residual", &residual)]) {
            let spectrum = lpsd(col, fs, &cfg)?;
            if freqs.is_empty() {
                freqs = spectrum.freq_hz.clone();
            }
            spectra.push((name.to_string(), spectrum.asd()));
        }
        for (name, asd) in &spectra {
            asd_cols.push((
                dfacs_output::column_name(&[&format!("tm{}", tm.number()), name]),
                asd.clone(),
            ));
        }
        per_tm.push(spectra);
    }
    let requirement: Vec<f64> = freqs.iter().map(|&f| req.asd(f)).collect();
    let mut csv = String::from("freq_hz,requirement");
    for (name, _) in &asd_cols {
        csv.push(',');
        csv.push_str(name);
    }
    csv.push('\n');
    for (i, f) in freqs.iter().enumerate() {
        csv.push_str(&format!("{f:e},{:e}", requirement[i]));
        for (_, v) in &asd_cols {
            csv.push_str(&format!(",{:e}", v[i]));
        }
        csv.push('\n');
    }
    if let Some(out) = out {
        write_whole(&out.join("asd.csv"), csv.as_bytes())?;
    }

    // Metrics per TM.
    let get = |spectra: &[(String, Vec<f64>)], name: &str| -> Vec<f64> {
        spectra
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.clone())
            .expect("every series has a spectrum")
    };
    let mut metrics = Vec::new();
    for tm in TestMass::BOTH {
        let s = &series[tm.index()];
        let spectra = &per_tm[tm.index()];
        let est = get(spectra, "estimate");
        let truth = get(spectra, "delta_a_true");
        let m = tm_metrics(
            scenario,
            (&s.estimate, &s.differential_truth),
            (&freqs, &est, &truth),
            freq_hz,
            injected,
        )?;
        metrics.push(EstimatorTmReport {
            tm: tm.number(),
            amplitude_ratio: m.amplitude_ratio,
            fitted_amplitude_m_per_s2: m.fitted_amplitude,
            truth_fitted_amplitude_m_per_s2: m.truth_fitted_amplitude,
            tracking_limit_hz: m.tracking_limit_hz,
            noise_over_requirement: m.noise_over_requirement,
            noise_over_requirement_bins: m.bins,
        });
    }
    let [tm1, tm2]: [EstimatorTmReport; 2] = metrics.try_into().map_err(|_| {
        ExperimentError::Analysis("internal: expected both TMs' metrics".to_string())
    })?;
    let report = EstimatorReport {
        experiment: "estimator-run".to_string(),
        status: RunStatus::Complete,
        scheme: kind.name().to_string(),
        seed,
        duration_s: duration,
        scenario: ScenarioRecord::of(scenario),
        injection: EstimatorInjection {
            input: INJECTION_INPUT.to_string(),
            amplitude_n: amplitude,
            freq_hz,
            acceleration_m_per_s2: injected,
        },
        amplitude_ratio: tm1.amplitude_ratio,
        tracking_limit_hz: tm1.tracking_limit_hz,
        noise_over_requirement: tm1.noise_over_requirement,
        tm1,
        tm2,
        differentiation: "central second difference at the DFACS rate, held quantities as \
                          two-sample means; three cascaded 1 s moving averages, sampled at 1 Hz"
            .to_string(),
        spectra: "LPSD, Blackman-Harris 92 dB, Jdes 300, Kdes 50".to_string(),
        paper: EstimatorPaper {
            tracking_limit_hz: 6e-4,
            noise_over_requirement: "5-6".to_string(),
        },
    };
    let Some(out) = out else {
        return Ok(report);
    };
    write_whole(&out.join("summary.json"), &summary_json(&report)?)?;

    // Plots.
    for tm in TestMass::BOTH {
        let spectra = &per_tm[tm.index()];
        let traces: Vec<Trace> = spectra
            .iter()
            .map(|(name, y)| Trace {
                label: name,
                x: &freqs,
                y,
            })
            .collect();
        asd_plot_with_reference(
            &out.join(format!("asd_tm{}.svg", tm.number())),
            &format!(
                "TM{}: differential-acceleration estimator, {} scheme",
                tm.number(),
                kind.name()
            ),
            "ASD (m/s^2/sqrt(Hz))",
            &traces,
            Some(Trace {
                label: "TM acceleration requirement",
                x: &freqs,
                y: &requirement,
            }),
        )?;
    }
    let s = &series[0];
    let t: Vec<f64> = (0..s.estimate.len())
        .map(|i| i as f64 * BLOCK_S + centre_s)
        .collect();
    let lowpass = Butterworth3::new(LOWPASS_HZ, fs)?;
    let skip = lowpass.settle_samples().min(t.len());
    let prepare = |x: &[f64]| remove_linear_trend(&lowpass.filter(x)[skip..]);
    let t = &t[skip..];
    let (e, d, a) = (
        prepare(&s.estimate),
        prepare(&s.differential_truth),
        prepare(&s.own_acceleration),
    );
    // Every 10th point: the low-passed series are smooth on that scale.
    let thin = |x: &[f64]| x.iter().step_by(10).copied().collect::<Vec<f64>>();
    let (t, e, d, a) = (thin(t), thin(&e), thin(&d), thin(&a));
    time_plot(
        &out.join("timeseries_tm1.svg"),
        "TM1 estimator vs truth (low-passed 2 mHz, order 3; detrended)",
        "Acceleration (m/s^2)",
        &[
            Trace {
                label: "estimate",
                x: &t,
                y: &e,
            },
            Trace {
                label: "delta_a_true",
                x: &t,
                y: &d,
            },
            Trace {
                label: "tm1_acc_x true",
                x: &t,
                y: &a,
            },
        ],
    )?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dfacs_scenario::Override;

    /// Runs `seconds` of `scenario` (no settling) and returns the series.
    fn series(
        scenario: &Scenario,
        kind: SchemeKind,
        drive: &mut ScenarioDrive,
        seconds: f64,
    ) -> Run {
        let cl = ClosedLoop::new(scenario, kind).unwrap();
        let steps = (seconds / scenario.simulation().dt_s) as u64;
        let mode = RunMode {
            log: None,
            observer: &Silent,
            cancel: None,
            full: true,
        };
        simulate(&[&cl], &[scenario], drive, steps, 0, mode).unwrap()
    }

    fn max_abs(x: &[f64]) -> f64 {
        x.iter().fold(0.0, |m, v| m.max(v.abs()))
    }

    #[test]
    fn noiseless_sc_injection_leaves_the_estimate_at_rounding() {
        let scenario = Scenario::nominal();
        for kind in [SchemeKind::Simple, SchemeKind::Optimal] {
            let cl = ClosedLoop::new(&scenario, kind).unwrap();
            let mut drive = ScenarioDrive::noiseless(&cl, 1);
            for (input, amp, f) in [
                ("inj_F_X", 1e-6, 0.01),
                ("inj_F_Y", 1e-6, 0.02),
                ("inj_F_Z", 1e-6, 0.03),
                ("inj_N_X", 1e-6, 0.01),
                ("inj_N_Y", 1e-6, 0.02),
                ("inj_N_Z", 1e-6, 0.03),
            ] {
                drive.add_sine(&cl, input, amp, f).unwrap();
            }
            let run = series(&scenario, kind, &mut drive, 2000.0);
            for s in &run.series[0] {
                // The S/C motion each channel sees, e.g. the own IFO x.
                let scale = max_abs(&s.own_channel);
                assert!(
                    scale > 1e-14,
                    "{kind:?}: the channels must see the S/C: {scale}"
                );
                let est = max_abs(&s.estimate);
                println!("{kind:?}: |estimate| {est:e} vs |x_ifo''| {scale:e}");
                assert!(
                    est <= 1e-9 * scale,
                    "{kind:?}: estimate {est:e} vs terms {scale:e}"
                );
                assert!(max_abs(&s.differential_truth) <= 1e-9 * scale);
            }
        }
    }

    #[test]
    fn without_sensing_noise_the_estimate_is_the_true_differential_acceleration() {
        // Negligible but nonzero: the estimator weights need GRS levels.
        let scenario = Scenario::nominal()
            .with_overrides(&[
                Override::new("noise.ifo.x_floor_m_per_sqrt_hz", 1e-30),
                Override::new("noise.ifo.angle_floor_rad_per_sqrt_hz", 1e-30),
                Override::new("noise.ldws.angle_floor_rad_per_sqrt_hz", 1e-30),
                Override::new("noise.grs.position_floor_m_per_sqrt_hz", vec![1e-30; 3]),
                Override::new("noise.grs.angle_floor_rad_per_sqrt_hz", vec![1e-30; 3]),
            ])
            .unwrap();
        let cl = ClosedLoop::new(&scenario, SchemeKind::Simple).unwrap();
        let mut drive = ScenarioDrive::new(&cl, &scenario, 7, 0, 1, true).unwrap();
        drive.add_sine(&cl, "inj_F_x1", 1e-13, 1e-3).unwrap();
        let run = series(&scenario, SchemeKind::Simple, &mut drive, 3000.0);
        for s in &run.series[0] {
            let scale = max_abs(&s.differential_truth);
            assert!(scale > 1e-15);
            let err = s
                .estimate
                .iter()
                .zip(&s.differential_truth)
                .fold(0.0, |m, (e, t)| f64::max(m, (e - t).abs()));
            println!("|estimate - truth| {err:e} vs |truth| {scale:e}");
            assert!(err <= 1e-8 * scale, "error {err:e} vs truth {scale:e}");
        }
    }

    #[test]
    fn analysed_samples_counts_what_the_sink_makes() {
        // The campaign's ASD grid is planned from this count before any
        // run: it must be the series length the sink then produces.
        let scenario = Scenario::nominal();
        let cl = ClosedLoop::new(&scenario, SchemeKind::Optimal).unwrap();
        let block = ((BLOCK_S / cl.dt_s).round() as usize).max(1);
        for (steps, settle) in [(200, 0), (200, 1), (200, 37), (60, 0), (27, 0), (300, 250)] {
            let mut drive = ScenarioDrive::noiseless(&cl, 2);
            let mode = RunMode {
                log: None,
                observer: &Silent,
                cancel: None,
                full: false,
            };
            let run = simulate(
                &[&cl],
                &[&scenario, &scenario],
                &mut drive,
                steps,
                settle,
                mode,
            )
            .unwrap();
            for s in run.series.iter().flatten() {
                assert_eq!(
                    s.estimate.len(),
                    analysed_samples(steps, settle, block),
                    "{steps} steps, settle {settle}"
                );
            }
        }
    }

    #[test]
    fn tracking_limit_is_the_last_bin_within_the_factor() {
        let f = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(
            tracking_limit(&f, &[1.0, 1.5, 2.5, 1.0], &[1.0; 4], 2.0),
            2.0
        );
        assert!(tracking_limit(&f, &[3.0; 4], &[1.0; 4], 2.0).is_nan());
    }
}
