//! Per-realisation work of a campaign: the metric sets.
//!
//! Each [`Work`] variant names its metrics ([`Work::metric_names`]) and says
//! whether it is evaluated from the exact frequency response of one
//! realisation ([`Domain::Frequency`], [`Work::evaluate`]) or from a noise
//! run of the batched time-domain engine ([`Domain::Time`],
//! [`run_time_domain`]). Adding a metric set (e.g. the E6 cross-talk
//! ratios) is one more variant: its name in [`Work::parse`], its metric
//! names and a branch of [`Work::evaluate`].

use crate::error::{MonteCarloError, Result};
use std::collections::HashMap;
use std::sync::Mutex;

use dfacs_dynamics::{ClosedLoop, DynamicsError, OutputSink, ScenarioDrive, SinkError, Stepper};
use dfacs_geometry::SchemeKind;
use dfacs_noise::{CornerNoise, LockIn, StreamingWelch, WelchConfig, Window};
use dfacs_scenario::montecarlo::Campaign;
use dfacs_scenario::{Override, Scenario};
use nalgebra::DMatrix;

use dfacs_dynamics::LoopOutput;
use dfacs_experiments::SUSPENSION_OUTPUTS;
use dfacs_geometry::TestMass;

use crate::metric::{CrosstalkFigure, EstimatorFigure, Metric, SineAxis};

/// Where a metric set is evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Domain {
    /// From the closed-loop frequency response, one realisation at a time.
    Frequency,
    /// From a noise run of the batched time-domain engine.
    Time,
}

/// A per-realisation metric set (`montecarlo.work` in the scenario).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Work {
    /// `budget_rms`: band RMS of each of `montecarlo.outputs` from the exact
    /// noise budget (trapezoid over `frequency_points` log-spaced
    /// frequencies of the band). Metrics `budget_rms:<output>`.
    BudgetRms,
    /// `isolation_residual`: E8's isolation residual of the optimal scheme
    /// built for `experiments.opening_angle.scheme_angle_deg` on the
    /// realisation's plant, the largest over the ten suspension outputs and
    /// the E1/E2 S/C force and torque sines of `|H_optimal| / |H_simple|`.
    /// Metric `isolation_residual`.
    IsolationResidual,
    /// `noise_rms`: a noise run (settling, then `duration_s`) of the batched
    /// engine; band RMS of each of `montecarlo.outputs` from a streaming
    /// Welch estimate (`segment_len`, Hann, half overlap; each bin's value
    /// taken over its width, integrated over exactly the band), and each output's
    /// ASD for `asd_bands.csv`. Metrics `noise_rms:<output>`.
    NoiseRms,
    /// `force_injection`: E1 in a campaign. The noise run of `noise_rms`
    /// with the scenario's `[experiments.force_injection]` sines on the S/C
    /// along X, Y, Z; the amplitude of each line in each of
    /// `montecarlo.outputs` by streaming lock-in (`2/N |sum y e^{-j w t}|`
    /// over the analysed samples). Metrics `force_injection:<output>@F_X`
    /// (`@F_Y`, `@F_Z`).
    ForceInjection,
    /// `torque_injection`: E2 in a campaign, as `force_injection` with the
    /// `[experiments.torque_injection]` torque sines about X, Y, Z. Metrics
    /// `torque_injection:<output>@N_X` (`@N_Y`, `@N_Z`).
    TorqueInjection,
    /// `guidance`: E3 in a campaign, as `force_injection` with the
    /// `[experiments.guidance]` attitude-guidance sines. Metrics
    /// `guidance:<output>@Theta` (`@H`, `@Phi`).
    Guidance,
    /// `estimator`: E7 in a campaign. Each realisation's
    /// `[experiments.estimator]` sine on TM1 along x1 over its noise, for
    /// `duration_s` after settling, analysed as `dfacs estimator-run` does
    /// (the same code: realisation `i` of a campaign without dispersions is
    /// `dfacs estimator-run --seed <campaign seed>` with stream index `i`).
    /// Metrics `estimator:tm<k>_amplitude_ratio`, `_tracking_limit_hz`,
    /// `_noise_over_requirement`; ASD bands of each TM's estimate and
    /// `Delta a_true` on the LPSD grid.
    Estimator,
    /// `crosstalk`: E6's open-loop cross-talk of the realisation's loop (S/C
    /// jitter at the requirement curves through its controller), every
    /// coefficient together (coherent total), over the TM acceleration
    /// requirement. Metrics `crosstalk:tm<k>_max_10_100_mhz` and
    /// `crosstalk:tm<k>_at_30_mhz`.
    Crosstalk,
}

impl Work {
    /// Every work name, for error messages.
    pub const NAMES: &'static [&'static str] = &[
        "budget_rms",
        "isolation_residual",
        "noise_rms",
        "force_injection",
        "torque_injection",
        "guidance",
        "estimator",
        "crosstalk",
    ];

    /// The work called `name` in the scenario.
    pub fn parse(name: &str) -> Option<Work> {
        match name {
            "budget_rms" => Some(Work::BudgetRms),
            "isolation_residual" => Some(Work::IsolationResidual),
            "noise_rms" => Some(Work::NoiseRms),
            "force_injection" => Some(Work::ForceInjection),
            "torque_injection" => Some(Work::TorqueInjection),
            "guidance" => Some(Work::Guidance),
            "estimator" => Some(Work::Estimator),
            "crosstalk" => Some(Work::Crosstalk),
            _ => None,
        }
    }

    /// Where it is evaluated.
    pub fn domain(self) -> Domain {
        match self {
            Work::BudgetRms | Work::IsolationResidual | Work::Crosstalk => Domain::Frequency,
            Work::NoiseRms
            | Work::ForceInjection
            | Work::TorqueInjection
            | Work::Guidance
            | Work::Estimator => Domain::Time,
        }
    }

    /// A sine work's name and its three (input, line label) pairs.
    fn lines(self) -> Option<(&'static str, [(&'static str, &'static str); 3])> {
        match self {
            Work::ForceInjection => Some((
                "force_injection",
                [("inj_F_X", "F_X"), ("inj_F_Y", "F_Y"), ("inj_F_Z", "F_Z")],
            )),
            Work::TorqueInjection => Some((
                "torque_injection",
                [("inj_N_X", "N_X"), ("inj_N_Y", "N_Y"), ("inj_N_Z", "N_Z")],
            )),
            Work::Guidance => Some((
                "guidance",
                [
                    ("guidance_Theta", "Theta"),
                    ("guidance_H", "H"),
                    ("guidance_Phi", "Phi"),
                ],
            )),
            _ => None,
        }
    }

    /// Its metrics, in the order of the records. The campaign's outputs
    /// are closed-loop outputs ([`check`](crate::check) refuses any other
    /// before a campaign starts).
    pub fn metrics(self, campaign: &Campaign) -> Vec<Metric> {
        let outputs: Vec<LoopOutput> = campaign
            .outputs
            .iter()
            .map(|o| LoopOutput::from_label(o).expect("checked: a closed-loop output"))
            .collect();
        match self {
            Work::BudgetRms => outputs.into_iter().map(Metric::BudgetRms).collect(),
            Work::IsolationResidual => vec![Metric::IsolationResidual],
            Work::Crosstalk => TestMass::BOTH
                .into_iter()
                .flat_map(|tm| CrosstalkFigure::ALL.map(|f| Metric::Crosstalk(tm, f)))
                .collect(),
            Work::NoiseRms => outputs.into_iter().map(Metric::NoiseRms).collect(),
            Work::Estimator => TestMass::BOTH
                .into_iter()
                .flat_map(|tm| EstimatorFigure::ALL.map(|f| Metric::Estimator(tm, f)))
                .collect(),
            Work::ForceInjection | Work::TorqueInjection | Work::Guidance => outputs
                .into_iter()
                .flat_map(|output| {
                    SineAxis::ALL.map(|axis| match self {
                        Work::ForceInjection => Metric::ForceLine { output, axis },
                        Work::TorqueInjection => Metric::TorqueLine { output, axis },
                        _ => Metric::GuidanceLine { output, axis },
                    })
                })
                .collect(),
        }
    }

    /// Its metric names (the `metric__<name>` columns): the labels of
    /// [`Work::metrics`].
    pub fn metric_names(self, campaign: &Campaign) -> Vec<String> {
        self.metrics(campaign)
            .into_iter()
            .map(Metric::label)
            .collect()
    }

    /// The SI unit and, for a band figure, the band (Hz) of each metric, in
    /// [`Work::metric_names`] order: an RMS or a line amplitude in its
    /// output's unit, ratios `1`, the estimator's tracking limit `Hz`.
    pub fn metric_units(self, campaign: &Campaign) -> Vec<(&'static str, Option<[f64; 2]>)> {
        let unit = |o: &String| dfacs_dynamics::output_unit(o).unwrap_or("");
        match self {
            Work::BudgetRms | Work::NoiseRms => campaign
                .outputs
                .iter()
                .map(|o| (unit(o), Some(campaign.band_hz)))
                .collect(),
            Work::IsolationResidual => vec![("1", None)],
            Work::Crosstalk => {
                let (lo, hi) = dfacs_experiments::crosstalk::BAND_HZ;
                [("1", Some([lo, hi])), ("1", None)].repeat(2)
            }
            Work::Estimator => dfacs_experiments::estimator_run::campaign_metric_names()
                .iter()
                .map(|m| (if m.ends_with("_hz") { "Hz" } else { "1" }, None))
                .collect(),
            Work::ForceInjection | Work::TorqueInjection | Work::Guidance => campaign
                .outputs
                .iter()
                .flat_map(|o| [(unit(o), None); 3])
                .collect(),
        }
    }

    /// Evaluates a frequency-domain metric set on one realisation whose
    /// closed loop (`scheme` built for the scenario's geometry) is `cl`;
    /// noise generators come from `cache`.
    pub fn evaluate(
        self,
        campaign: &Campaign,
        scenario: &Scenario,
        cl: &ClosedLoop,
        cache: &GeneratorCache,
    ) -> Result<Vec<f64>> {
        match self {
            Work::BudgetRms => {
                let [lo, hi] = campaign.band_hz;
                let n = campaign.frequency_points;
                let freqs = dfacs_experiments::run::log_grid(lo, hi, n);
                // The exact budget of every output at once: the response
                // from each noise input times its generator's exact PSD.
                let sources = dfacs_experiments::budget::Sources::with_generators(
                    cl,
                    scenario,
                    campaign.degraded,
                    |ch, fs, f_low| cache.get(ch, fs, f_low),
                )?;
                let outputs = campaign
                    .outputs
                    .iter()
                    .map(|o| cl.output(o))
                    .collect::<Result<Vec<_>, _>>()?;
                let total: Vec<Vec<f64>> = freqs
                    .iter()
                    .map(|&f| {
                        let g = sources.gains(cl, &outputs, f);
                        (0..outputs.len())
                            .map(|o| {
                                (0..sources.sources.len())
                                    .map(|j| g[(o, j)] * sources.psd(j, f))
                                    .sum()
                            })
                            .collect()
                    })
                    .collect();
                Ok((0..outputs.len())
                    .map(|o| {
                        let power: f64 = (1..n)
                            .map(|k| {
                                0.5 * (total[k][o] + total[k - 1][o]) * (freqs[k] - freqs[k - 1])
                            })
                            .sum();
                        power.sqrt()
                    })
                    .collect())
            }
            Work::IsolationResidual => {
                // The realisation is the true plant; the schemes are built
                // from the model at the scheme's design angle.
                let model = scenario.with_overrides(&[Override::new(
                    "geometry.opening_angle_deg",
                    scenario.experiments().scheme_angle_deg,
                )
                .by("experiments.opening_angle.scheme_angle_deg")])?;
                let cl_opt = ClosedLoop::with_model(scenario, &model, SchemeKind::Optimal)?;
                let cl_sim = ClosedLoop::with_model(scenario, &model, SchemeKind::Simple)?;
                let injections = dfacs_experiments::opening_angle::residual_injections(scenario);
                let mut worst: f64 = 0.0;
                for output in SUSPENSION_OUTPUTS {
                    worst = worst.max(dfacs_experiments::opening_angle::residual(
                        &cl_opt,
                        &cl_sim,
                        output.label(),
                        &injections,
                    )?);
                }
                Ok(vec![worst])
            }
            Work::Crosstalk => {
                use dfacs_experiments::crosstalk as xt;
                let freqs = xt::grid(xt::BAND_HZ.0, xt::BAND_HZ.1, 60);
                let requirement: Vec<f64> = freqs
                    .iter()
                    .map(|&f| scenario.requirements().tm_acceleration.asd(f))
                    .collect();
                let open = xt::open_loop_of(cl, scenario, &freqs)?;
                Ok(open
                    .total
                    .iter()
                    .flat_map(|total| {
                        [
                            xt::band_max(&freqs, total, &requirement).0,
                            xt::at_peak(&freqs, total, &requirement),
                        ]
                    })
                    .collect())
            }
            Work::NoiseRms
            | Work::ForceInjection
            | Work::TorqueInjection
            | Work::Guidance
            | Work::Estimator => Err(MonteCarloError::Records("a time-domain work".to_string())),
        }
    }
}

/// Settings of the time-domain work shared by every realisation.
#[derive(Clone, Debug)]
pub struct TimeSettings {
    /// Outputs analysed.
    pub outputs: Vec<String>,
    /// Band of the RMS, Hz.
    pub band_hz: [f64; 2],
    /// Welch segment length.
    pub segment_len: usize,
    /// Analysed steps.
    pub steps: u64,
    /// Settling time (`None`: three slowest time constants of each loop).
    pub settle_s: Option<f64>,
    /// "Degraded stability" thrust noise.
    pub degraded: bool,
    /// Campaign seed.
    pub seed: u64,
    /// Bin edges of the coarse ASD grid, as Welch-bin index ranges.
    pub coarse: Vec<(usize, usize)>,
    /// The work.
    pub work: Work,
    /// Seconds analysed (after settling).
    pub duration_s: f64,
}

impl TimeSettings {
    /// Settings from the campaign; `fs_hz` of the base scenario.
    pub fn new(campaign: &Campaign, work: Work, base: &Scenario) -> TimeSettings {
        let fs_hz = base.simulation().dfacs_rate_hz;
        let l = campaign.segment_len;
        TimeSettings {
            outputs: campaign.outputs.clone(),
            band_hz: campaign.band_hz,
            segment_len: l,
            steps: (campaign.duration_s * fs_hz).round() as u64,
            settle_s: campaign.settle_s,
            degraded: campaign.degraded,
            seed: campaign.seed,
            coarse: coarse_grid(l),
            work,
            duration_s: campaign.duration_s,
        }
    }

    /// The sines a realisation of `scenario` carries: (input, amplitude,
    /// frequency) from its own `[experiments]` tables, so a dispersed
    /// amplitude or frequency is the one applied. For the sine works their
    /// line amplitudes are the metrics.
    pub fn sines(&self, scenario: &Scenario) -> Vec<(String, f64, f64)> {
        let ex = scenario.experiments();
        if self.work == Work::Estimator {
            return vec![(
                dfacs_experiments::estimator_run::INJECTION_INPUT.to_string(),
                ex.estimator_force_amplitude_n,
                ex.estimator_freq_hz,
            )];
        }
        let table = match self.work {
            Work::ForceInjection => &ex.force_injection,
            Work::TorqueInjection => &ex.torque_injection,
            Work::Guidance => &ex.guidance,
            _ => return Vec::new(),
        };
        let (_, lines) = self.work.lines().expect("a sine work");
        lines
            .iter()
            .zip(table.freq_hz)
            .map(|((input, _), f)| (input.to_string(), table.amplitude, f))
            .collect()
    }

    /// Settling steps of a realisation of `scenario`.
    pub fn settle_steps(&self, scenario: &Scenario) -> u64 {
        match self.settle_s {
            Some(s) => (s * scenario.simulation().dfacs_rate_hz).round() as u64,
            None => dfacs_experiments::settle_steps(scenario),
        }
    }

    /// Names of the spectra recorded per realisation (`asd_bands.csv`).
    pub fn asd_names(&self) -> Vec<String> {
        match self.work {
            Work::Estimator => dfacs_experiments::estimator_run::CAMPAIGN_SPECTRA
                .map(String::from)
                .to_vec(),
            _ => self.outputs.clone(),
        }
    }

    /// Frequencies of the recorded spectra: the coarse Welch grid, or for
    /// `estimator` the LPSD grid of its 1 Hz series (settling as `base`'s).
    pub fn asd_freqs(&self, base: &Scenario) -> Result<Vec<f64>> {
        match self.work {
            Work::Estimator => Ok(dfacs_experiments::estimator_run::campaign_freqs(
                self.settle_steps(base),
                self.duration_s,
                base.simulation().dt_s,
            )?),
            _ => Ok(self.coarse_freqs(base.simulation().dfacs_rate_hz)),
        }
    }

    /// Frequencies of the coarse ASD grid: the mean of each group's bins.
    pub fn coarse_freqs(&self, fs_hz: f64) -> Vec<f64> {
        let df = fs_hz / self.segment_len as f64;
        self.coarse
            .iter()
            .map(|&(a, b)| 0.5 * (a + b - 1) as f64 * df)
            .collect()
    }
}

/// Groups of Welch bins `1 ..= L/2` about ten per decade: bin ranges
/// `[a, b)`, the first groups single bins.
fn coarse_grid(segment_len: usize) -> Vec<(usize, usize)> {
    let last = segment_len / 2 + 1;
    let mut out = Vec::new();
    let mut a = 1usize;
    while a < last {
        let b = ((a as f64 * 10f64.powf(0.1)).ceil() as usize)
            .max(a + 1)
            .min(last);
        out.push((a, b));
        a = b;
    }
    out
}

/// What a time-domain run gives one realisation: its metrics and the
/// coarse-grid ASD per output.
pub struct TimeResult {
    /// Band RMS per output, or with sines the line amplitudes (output-major).
    pub rms: Vec<f64>,
    /// Coarse ASD per output.
    pub asd: Vec<Vec<f64>>,
}

/// Noise generators by shape, built once per campaign: fitting a
/// generator's filter costs far more than cloning it.
#[derive(Default)]
pub struct GeneratorCache {
    map: Mutex<HashMap<[u64; 5], Option<CornerNoise>>>,
}

impl GeneratorCache {
    fn get(
        &self,
        ch: &dfacs_scenario::NoiseChannel,
        fs_hz: f64,
        f_low_hz: f64,
    ) -> dfacs_experiments::Result<Option<CornerNoise>> {
        let s = ch.shape;
        let key = [s.floor, s.corner_hz, s.slope, fs_hz, f_low_hz].map(f64::to_bits);
        if let Some(g) = self.map.lock().expect("cache lock").get(&key) {
            return Ok(g.clone());
        }
        let g = dfacs_dynamics::generator(ch, fs_hz, f_low_hz)?;
        self.map.lock().expect("cache lock").insert(key, g.clone());
        Ok(g)
    }
}

/// The scenario noise of each realisation of a batch, in its own column
/// (channel `c` of realisation `i` is `stream_rng(seed, i, c)` through the
/// channel's generator, as in every dfacs run), with each member's sines
/// `(input, amplitude, frequency)` on its own column.
pub(crate) fn batch_drive(
    cl: &ClosedLoop,
    members: &[(u64, &Scenario)],
    sines: &[Vec<(String, f64, f64)>],
    seed: u64,
    degraded: bool,
    cache: &GeneratorCache,
) -> Result<ScenarioDrive> {
    let mut drive =
        ScenarioDrive::for_members(cl, members, seed, degraded, &mut |ch, fs, f_low| {
            cache
                .get(ch, fs, f_low)
                .map_err(|e| DynamicsError::Noise(dfacs_experiments::full_message(&e)))
        })?;
    for (column, list) in sines.iter().enumerate() {
        for (input, amplitude, freq_hz) in list {
            drive.add_sine_to(cl, column, input, *amplitude, *freq_hz)?;
        }
    }
    Ok(drive)
}

/// Feeds every (output, realisation) after settling to a streaming Welch
/// estimate and, with sines, a lock-in on each realisation's lines; no
/// series is kept.
struct WelchSink {
    /// Channel `o * R + r`: output `o` of realisation `r`.
    welch: StreamingWelch,
    /// Group `r`: realisation `r`'s lines, channel `o` its output `o`.
    lock_in: LockIn,
    /// Realisations analysed: the first columns of the batch.
    realizations: usize,
    settle: u64,
    dt_s: f64,
}

impl OutputSink for WelchSink {
    fn accept(&mut self, step: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        if step < self.settle {
            return Ok(());
        }
        let r_count = self.realizations;
        self.lock_in
            .push_with(step as f64 * self.dt_s, |o, r| y[(o, r)]);
        self.welch.push_with(|c| y[(c / r_count, c % r_count)]);
        Ok(())
    }
}

/// Runs the noise of `members` (realisation index and scenario, member
/// `r` on the closed loop `loops[r]`) together through the batched engine:
/// the loops must have the same states, inputs, outputs and step
/// ([`Stepper::for_loops`] steps each structure's loops together, each on
/// its own coefficients), the members' results are each one's own run.
pub fn run_time_domain(
    settings: &TimeSettings,
    loops: &[&ClosedLoop],
    members: &[(u64, &Scenario)],
    cache: &GeneratorCache,
) -> Result<Vec<TimeResult>> {
    if loops.len() != members.len() || members.is_empty() {
        return Err(MonteCarloError::Records(format!(
            "{} loops for {} realisations: one loop per realisation",
            loops.len(),
            members.len()
        )));
    }
    let cl = loops[0];
    let first = members[0].1;
    let fs = first.simulation().dfacs_rate_hz;
    let settle = settings.settle_steps(first);
    if let Some((i, _)) = members
        .iter()
        .find(|(_, s)| settings.settle_steps(s) != settle)
    {
        return Err(MonteCarloError::Records(format!(
            "realisation {i} settles for another number of steps than its batch's first"
        )));
    }
    let sines: Vec<Vec<(String, f64, f64)>> =
        members.iter().map(|(_, s)| settings.sines(s)).collect();
    let mut source = batch_drive(cl, members, &sines, settings.seed, settings.degraded, cache)?;
    if settings.work == Work::Estimator {
        let scenarios: Vec<&Scenario> = members.iter().map(|(_, s)| *s).collect();
        return Ok(dfacs_experiments::estimator_run::campaign_run(
            loops,
            &scenarios,
            &mut source,
            settings.duration_s,
            settle,
        )?
        .into_iter()
        .map(|r| TimeResult {
            rms: r.metrics,
            asd: r.asd,
        })
        .collect());
    }
    let l = settings.segment_len;
    let r_count = members.len();
    let n_out = settings.outputs.len();
    let n_lines = sines[0].len();
    let line_freqs: Vec<Vec<f64>> = sines
        .iter()
        .map(|list| list.iter().map(|s| s.2).collect())
        .collect();
    let mut sink = WelchSink {
        welch: StreamingWelch::new(WelchConfig::new(Window::Hann, l), fs, n_out * r_count)?,
        lock_in: LockIn::new(n_out, &line_freqs)?,
        realizations: r_count,
        settle,
        dt_s: cl.dt_s,
    };
    let names: Vec<&str> = settings.outputs.iter().map(String::as_str).collect();
    let mut stepper = Stepper::for_loops(loops, &names)?;
    stepper.run(settle + settings.steps, &mut source, &mut sink)?;
    let df = fs / l as f64;
    let [lo, hi] = settings.band_hz;
    Ok((0..r_count)
        .map(|r| {
            let mut rms = Vec::with_capacity(n_out);
            let mut asd = Vec::with_capacity(n_out);
            for o in 0..n_out {
                let p = sink.welch.psd(o * r_count + r);
                // The estimate is constant over each bin's width: integrate
                // it over exactly [lo, hi].
                let power: f64 = p
                    .iter()
                    .enumerate()
                    .map(|(i, v)| {
                        let f = i as f64 * df;
                        let overlap = (hi.min(f + 0.5 * df) - lo.max(f - 0.5 * df)).max(0.0);
                        v * overlap
                    })
                    .sum();
                if n_lines == 0 {
                    rms.push(power.sqrt());
                }
                for line in 0..n_lines {
                    rms.push(sink.lock_in.amplitude(o, r, line));
                }
                asd.push(
                    settings
                        .coarse
                        .iter()
                        .map(|&(a, b)| (p[a..b].iter().sum::<f64>() / (b - a) as f64).sqrt())
                        .collect(),
                );
            }
            TimeResult { rms, asd }
        })
        .collect())
}
