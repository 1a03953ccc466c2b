//! `dfacs budget`: the exact closed-loop ASD of any named output as the sum
//! of every noise source's contribution.
//!
//! `S_out(f) = sum_k |H_k(e^{j 2 pi f dt})|^2 S_k(f)`, with `H_k` the closed
//! loop's response from noise input k (one complex LU of `z I - A` per
//! frequency, solved once from the output side: `dfacs_dynamics::ResponseMap`) and `S_k` the
//! exact discrete PSD of that input's generator, so the budget is what a
//! time-domain run of the same loop measures (tests/noise_budget.rs checks
//! it against Welch spectra of the stepped loop). Frequencies are
//! evaluated in parallel on the caller's rayon pool (the budget's
//! `threads`); each is independent, so the bits do not depend on the
//! thread count.

use std::path::PathBuf;

use crate::error::{ExperimentError, Result};
use dfacs_dynamics::{ClosedLoop, LoopOutput};
use dfacs_geometry::{shown, Command, SchemeKind};
use dfacs_output::plot::{asd_plot, Trace};
use dfacs_output::write_whole;
use dfacs_scenario::{NoiseSource, Scenario};
use nalgebra::DMatrix;
use rayon::prelude::*;
use serde_json::json;

/// What to budget and, optionally, where to write it.
#[derive(Clone, Debug)]
pub struct BudgetConfig {
    /// Closed-loop output (a sensor channel, command, `tm1_y`, `sc_Phi`, `tm1_acc_x`, ...).
    pub output: LoopOutput,
    /// Scheme of the controller.
    pub scheme: SchemeKind,
    /// "Degraded stability" thrust noise.
    pub degraded: bool,
    /// Lowest frequency, Hz (default: ten times the noise low-frequency limit).
    pub freq_min_hz: Option<f64>,
    /// Highest frequency, Hz (default: 0.45 times the sample rate).
    pub freq_max_hz: Option<f64>,
    /// Number of log-spaced frequencies.
    pub points: usize,
    /// Output directory for budget.csv, budget.svg and summary.json
    /// (`None`: [`run`] writes nothing, as [`compute`]).
    pub out: Option<PathBuf>,
    /// Write into a folder that holds another experiment's results.
    pub overwrite: bool,
    /// Worker threads for the frequencies (`None`: one per core).
    pub threads: Option<usize>,
}

impl Default for BudgetConfig {
    /// F_y1 under the optimal scheme, nominal thrust noise, 400 frequencies
    /// over the default band, in memory, all cores.
    fn default() -> Self {
        BudgetConfig {
            output: LoopOutput::Command(Command::Fy1),
            scheme: SchemeKind::Optimal,
            degraded: false,
            freq_min_hz: None,
            freq_max_hz: None,
            points: 400,
            out: None,
            overwrite: false,
            threads: None,
        }
    }
}

impl BudgetConfig {
    /// The budget of `output` under `scheme`, every other field at its
    /// default.
    pub fn of(output: impl Into<LoopOutput>, scheme: SchemeKind) -> BudgetConfig {
        BudgetConfig {
            output: output.into(),
            scheme,
            ..BudgetConfig::default()
        }
    }
}

/// The source that dominates one decade of a budget.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DecadeShare {
    /// Lower edge, Hz (the budget's lowest frequency in its first decade).
    pub freq_min_hz: f64,
    /// Upper edge, Hz.
    pub freq_max_hz: f64,
    /// The source with the largest power in the decade.
    pub dominant: NoiseSource,
    /// Its fraction of the decade's power (0..1).
    pub fraction_of_power: f64,
    /// RMS of the output over the decade, in [`BudgetReport::unit`].
    pub rms: f64,
}

/// An exact noise budget (what `dfacs budget` writes, and its
/// `summary.json`): every source's PSD contribution at every frequency.
#[derive(Clone, Debug, PartialEq)]
pub struct BudgetReport {
    /// The output budgeted.
    pub output: LoopOutput,
    /// Its SI unit (ASDs are in this unit per sqrt(Hz)).
    pub unit: &'static str,
    /// The controller's scheme.
    pub scheme: SchemeKind,
    /// Whether the thrust noise is "degraded".
    pub degraded: bool,
    /// The band asked for, Hz (the grid's ends, to rounding).
    pub freq_min_hz: f64,
    /// Its upper end, Hz.
    pub freq_max_hz: f64,
    /// RMS over the whole band, in `unit`.
    pub rms: f64,
    /// Per decade, the dominant source.
    pub decades: Vec<DecadeShare>,
    /// The log-spaced frequencies, Hz.
    pub freq_hz: Vec<f64>,
    /// The noise sources (`x1_ifo`, `thrust_F_X`, ...), switched-off
    /// channels left out.
    pub sources: Vec<NoiseSource>,
    /// `psd[k][j]`: source j's PSD contribution at `freq_hz[k]`, in
    /// `unit`^2/Hz.
    pub psd: Vec<Vec<f64>>,
}

impl BudgetReport {
    /// The total ASD at each frequency, `unit`/sqrt(Hz).
    pub fn total_asd(&self) -> Vec<f64> {
        self.psd
            .iter()
            .map(|row| row.iter().sum::<f64>().sqrt())
            .collect()
    }

    /// `source`'s ASD contribution at each frequency, if it is one of the
    /// budget's (a switched-off channel is not).
    pub fn source_asd(&self, source: NoiseSource) -> Option<Vec<f64>> {
        let j = self.sources.iter().position(|&n| n == source)?;
        Some(self.psd.iter().map(|row| row[j].sqrt()).collect())
    }

    /// The RMS over `[lo_hz, hi_hz]` (trapezoid of the total PSD over the
    /// grid intervals inside the band), in `unit`; NaN if no interval of
    /// the grid lies in the band.
    pub fn band_rms(&self, lo_hz: f64, hi_hz: f64) -> f64 {
        let total: Vec<f64> = self.psd.iter().map(|row| row.iter().sum()).collect();
        let f = &self.freq_hz;
        let inside: Vec<usize> = (1..f.len())
            .filter(|&k| f[k - 1] >= lo_hz && f[k] <= hi_hz)
            .collect();
        if inside.is_empty() {
            return f64::NAN;
        }
        inside
            .iter()
            .map(|&k| 0.5 * (total[k] + total[k - 1]) * (f[k] - f[k - 1]))
            .sum::<f64>()
            .sqrt()
    }
}

/// The scenario's noise sources as closed-loop inputs with their generators
/// (channels switched off left out).
pub struct Sources {
    /// The sources (`x1_ifo`, `thrust_F_X`, ...).
    pub sources: Vec<NoiseSource>,
    /// Their closed-loop input indices (`noise_<name>`).
    pub inputs: Vec<usize>,
    generators: Vec<dfacs_noise::CornerNoise>,
}

impl Sources {
    /// The sources of `scenario` (nominal or degraded thrust noise) on `cl`.
    pub fn new(
        cl: &ClosedLoop,
        scenario: &dfacs_scenario::Scenario,
        degraded: bool,
    ) -> Result<Sources> {
        Sources::with_generators(cl, scenario, degraded, |ch, fs, f_low| {
            Ok(dfacs_dynamics::generator(ch, fs, f_low)?)
        })
    }

    /// As [`Sources::new`], each channel's generator from `generator`
    /// (e.g. a campaign's cache: fitting a filter costs more than the budget).
    pub fn with_generators(
        cl: &ClosedLoop,
        scenario: &dfacs_scenario::Scenario,
        degraded: bool,
        mut generator: impl FnMut(
            &dfacs_scenario::NoiseChannel,
            f64,
            f64,
        ) -> Result<Option<dfacs_noise::CornerNoise>>,
    ) -> Result<Sources> {
        let fs = scenario.simulation().dfacs_rate_hz;
        let f_low = scenario.simulation().noise_low_freq_limit_hz;
        let mut sources = Sources {
            sources: Vec::new(),
            inputs: Vec::new(),
            generators: Vec::new(),
        };
        for ch in scenario.noise().channels(degraded) {
            if let Some(gen) = generator(&ch, fs, f_low)? {
                sources.inputs.push(cl.input(&ch.source.input_name())?);
                sources.sources.push(ch.source);
                sources.generators.push(gen);
            }
        }
        Ok(sources)
    }

    /// `|H|^2` from every source to each of `outputs` at `freq_hz` (outputs x sources).
    pub fn gains(&self, cl: &ClosedLoop, outputs: &[usize], freq_hz: f64) -> DMatrix<f64> {
        cl.frequency_response(&self.inputs, outputs, freq_hz)
            .map(|h| h.norm_sqr())
    }

    /// The exact PSD of source `j` at `freq_hz`.
    pub fn psd(&self, j: usize, freq_hz: f64) -> f64 {
        self.generators[j].psd(freq_hz)
    }
}

/// Every noise source's PSD contribution to `output` at each of `freqs`:
/// the sources and `psd[k][j]` for frequency k and source j.
pub fn contributions(
    cl: &ClosedLoop,
    scenario: &dfacs_scenario::Scenario,
    output: usize,
    freqs: &[f64],
    degraded: bool,
) -> Result<(Vec<NoiseSource>, Vec<Vec<f64>>)> {
    let sources = Sources::new(cl, scenario, degraded)?;
    let psd = contributions_to(cl, &sources, &[output], freqs)
        .into_iter()
        .map(|mut per_output| per_output.remove(0))
        .collect();
    Ok((sources.sources, psd))
}

/// Every source's PSD contribution to each of `outputs` at each of `freqs`:
/// `psd[k][o][j]` for frequency k, output o and source j. Each output has
/// its own response map (one LU and one right-hand side per frequency: the
/// bits of [`Sources::gains`] one output at a time), each source's PSD is
/// evaluated once per frequency for all of them. Frequencies run in
/// parallel on the current rayon pool, each with the bits it has alone.
pub fn contributions_to(
    cl: &ClosedLoop,
    sources: &Sources,
    outputs: &[usize],
    freqs: &[f64],
) -> Vec<Vec<Vec<f64>>> {
    let maps: Vec<dfacs_dynamics::ResponseMap> = outputs
        .iter()
        .map(|&o| dfacs_dynamics::ResponseMap::new(cl, &sources.inputs, &[o]))
        .collect();
    freqs
        .par_iter()
        .map(|&f| {
            let source_psd: Vec<f64> = (0..sources.sources.len())
                .map(|j| sources.psd(j, f))
                .collect();
            maps.iter()
                .map(|map| {
                    let h = map.at(f);
                    source_psd
                        .iter()
                        .enumerate()
                        .map(|(j, s)| h[(0, j)].norm_sqr() * s)
                        .collect()
                })
                .collect()
        })
        .collect()
}

/// The band and grid of `config` on `scenario`, checked before
/// anything is computed: the lowest and highest frequency, Hz. Each end
/// within [`MIN_GRID_FREQ_HZ`](crate::run::MIN_GRID_FREQ_HZ) to Nyquist,
/// and the band not empty: the highest above the lowest by more than
/// rounding (a band of one frequency has no RMS).
fn band(scenario: &Scenario, config: &BudgetConfig) -> Result<(f64, f64)> {
    let fs = scenario.simulation().dfacs_rate_hz;
    let f_low = scenario.simulation().noise_low_freq_limit_hz;
    let f_min = config.freq_min_hz.unwrap_or(10.0 * f_low);
    let f_max = config.freq_max_hz.unwrap_or(0.45 * fs);
    let (min_hz, nyquist) = (crate::run::MIN_GRID_FREQ_HZ, 0.5 * fs);
    // How a message names an end: its value, and where a default comes from.
    let end = |value: f64, given: Option<f64>, default: &str| {
        let origin = if given.is_some() { "" } else { default };
        format!("{} Hz{origin}", shown(value))
    };
    let min_text = end(
        f_min,
        config.freq_min_hz,
        " (the default: ten times simulation.noise_low_freq_limit_hz)",
    );
    let max_text = end(
        f_max,
        config.freq_max_hz,
        " (the default: 0.45 times the loop rate)",
    );
    let range = format!("{} Hz to {} Hz (Nyquist)", shown(min_hz), shown(nyquist));
    for (field, value, text) in [
        ("freq_min_hz", f_min, &min_text),
        ("freq_max_hz", f_max, &max_text),
    ] {
        if !(value.is_finite() && value >= min_hz && value < nyquist) {
            return Err(ExperimentError::setting(
                field,
                text,
                format!("expected a frequency from {range}"),
            ));
        }
    }
    if f_max <= f_min * (1.0 + 1e-9) {
        // Blame the end that was given (the upper one if both or neither).
        let (field, value, other, other_text) =
            if config.freq_min_hz.is_some() && config.freq_max_hz.is_none() {
                ("freq_min_hz", &min_text, "freq_max_hz", &max_text)
            } else {
                ("freq_max_hz", &max_text, "freq_min_hz", &min_text)
            };
        return Err(ExperimentError::setting(
            field,
            value,
            format!(
                "with `{other}` {other_text} the band is empty or inverted: expected \
                 `freq_min_hz` < `freq_max_hz`, both from {range}"
            ),
        ));
    }
    crate::run::check_points(config.points)?;
    Ok((f_min, f_max))
}

/// The exact budget of `config.output` on `scenario`, in memory: nothing
/// is written (`config.out` is ignored).
pub fn compute(scenario: &Scenario, config: &BudgetConfig) -> Result<BudgetReport> {
    let args = config;
    let (f_min, f_max) = band(scenario, config)?;
    let cl = ClosedLoop::new(scenario, args.scheme)?;
    let output = cl.output_of(args.output);
    let unit = args.output.unit();
    let freqs = crate::run::log_grid(f_min, f_max, args.points);
    let (names, psd) = crate::run::pool(args.threads)?
        .install(|| contributions(&cl, scenario, output, &freqs, args.degraded))?;
    let total: Vec<f64> = psd.iter().map(|row| row.iter().sum()).collect();
    let band_power = |j: Option<usize>, lo: f64, hi: f64| -> f64 {
        let value = |k: usize| j.map_or(total[k], |j| psd[k][j]);
        (1..freqs.len())
            .filter(|&k| freqs[k - 1] >= lo && freqs[k] <= hi)
            .map(|k| 0.5 * (value(k) + value(k - 1)) * (freqs[k] - freqs[k - 1]))
            .sum()
    };
    // Power of each source over the whole band and per decade (trapezoid in f).
    let mut decades = Vec::new();
    let mut d = f_min.log10().floor();
    while 10f64.powf(d) < f_max {
        let (lo, hi) = (10f64.powf(d).max(f_min), 10f64.powf(d + 1.0).min(f_max));
        let powers: Vec<f64> = (0..names.len())
            .map(|j| band_power(Some(j), lo, hi))
            .collect();
        let all: f64 = powers.iter().sum();
        if all > 0.0 {
            let best = (0..names.len())
                .max_by(|&a, &b| powers[a].total_cmp(&powers[b]))
                .unwrap();
            decades.push(DecadeShare {
                freq_min_hz: lo,
                freq_max_hz: hi,
                dominant: names[best],
                fraction_of_power: powers[best] / all,
                rms: all.sqrt(),
            });
        }
        d += 1.0;
    }
    let rms = band_power(None, f_min, f_max).sqrt();
    Ok(BudgetReport {
        output: args.output,
        unit,
        scheme: args.scheme,
        degraded: args.degraded,
        freq_min_hz: f_min,
        freq_max_hz: f_max,
        rms,
        decades,
        freq_hz: freqs,
        sources: names,
        psd,
    })
}

/// The budget of `config.output` on `scenario` ([`compute`]), and, when
/// `config.out` is given, its folder: `budget.csv`, `budget.svg`,
/// `summary.json` (refused settings touch no folder).
pub fn run(scenario: &Scenario, config: &BudgetConfig) -> Result<BudgetReport> {
    // The settings first, then the folder (locked: a second run is
    // refused before any computation; its old files go at the first write).
    band(scenario, config)?;
    let out = config
        .out
        .as_deref()
        .map(|dir| dfacs_output::open_run_dir(dir, "budget", config.overwrite))
        .transpose()?;
    let report = compute(scenario, config)?;
    if let (Some(dir), Some(_)) = (&config.out, &out) {
        write(scenario, &report, dir)?;
    }
    Ok(report)
}

/// Writes `budget.csv`, `budget.svg` and `summary.json` of `report` (the
/// budget of `scenario`) into `dir`.
pub fn write(scenario: &Scenario, report: &BudgetReport, dir: &std::path::Path) -> Result<()> {
    let (freqs, names, psd, unit) = (&report.freq_hz, &report.sources, &report.psd, report.unit);
    let total: Vec<f64> = psd.iter().map(|row| row.iter().sum()).collect();

    // CSV: ASDs (unit/sqrt(Hz)); total^2 is the sum of the squares.
    let mut csv = String::from("freq_hz,total");
    for n in names {
        csv.push(',');
        csv.push_str(n.label());
    }
    csv.push('\n');
    for (k, f) in freqs.iter().enumerate() {
        csv.push_str(&format!("{f:e},{:e}", total[k].sqrt()));
        for p in &psd[k] {
            csv.push_str(&format!(",{:e}", p.sqrt()));
        }
        csv.push('\n');
    }
    write_whole(&dir.join("budget.csv"), csv.as_bytes())?;

    let band_power = |j: usize, lo: f64, hi: f64| -> f64 {
        (1..freqs.len())
            .filter(|&k| freqs[k - 1] >= lo && freqs[k] <= hi)
            .map(|k| 0.5 * (psd[k][j] + psd[k - 1][j]) * (freqs[k] - freqs[k - 1]))
            .sum()
    };
    let (f_min, f_max) = (report.freq_min_hz, report.freq_max_hz);
    let mut order: Vec<usize> = (0..names.len()).collect();
    let whole: Vec<f64> = (0..names.len())
        .map(|j| band_power(j, f_min, f_max))
        .collect();
    order.sort_by(|&a, &b| whole[b].total_cmp(&whole[a]));
    // Largest first.
    let sources: Vec<_> = order
        .iter()
        .map(|&j| json!({ "source": names[j], "rms": whole[j].sqrt() }))
        .collect();
    let summary = json!({
        "experiment": "budget",
        "output": report.output,
        "unit": unit,
        "asd_unit": format!("{unit}/sqrt(Hz)"),
        "scheme": report.scheme.name(),
        "degraded": report.degraded,
        "scenario": crate::record::ScenarioRecord::of(scenario),
        "freq_min_hz": f_min,
        "freq_max_hz": f_max,
        "rms": report.rms,
        "decades": report.decades,
        "sources": sources,
    });
    write_whole(
        &dir.join("summary.json"),
        (serde_json::to_string_pretty(&summary)? + "\n").as_bytes(),
    )?;

    // Plot: the total, every decade's dominant source, then the largest
    // remaining contributors, six sources at most.
    let mut shown: Vec<usize> = Vec::new();
    for d in &report.decades {
        let j = names
            .iter()
            .position(|&n| d.dominant == n)
            .expect("a named source");
        if !shown.contains(&j) {
            shown.push(j);
        }
    }
    for &j in &order {
        if shown.len() < 6 && !shown.contains(&j) {
            shown.push(j);
        }
    }
    shown.truncate(6);
    let total_asd: Vec<f64> = total.iter().map(|p| p.sqrt()).collect();
    let columns: Vec<Vec<f64>> = shown
        .iter()
        .map(|&j| psd.iter().map(|row| row[j].sqrt()).collect())
        .collect();
    let mut traces = vec![Trace {
        label: "total",
        x: freqs,
        y: &total_asd,
    }];
    for (c, &j) in columns.iter().zip(&shown) {
        traces.push(Trace {
            label: names[j].label(),
            x: freqs,
            y: c,
        });
    }
    asd_plot(
        &dir.join("budget.svg"),
        &format!(
            "{} budget of {} ({}{})",
            scenario.name(),
            report.output,
            report.scheme,
            if report.degraded {
                ", degraded thrust noise"
            } else {
                ""
            }
        ),
        &format!("ASD of {} [{unit}/sqrt(Hz)]", report.output),
        &traces,
    )?;
    Ok(())
}

#[cfg(test)]
mod contribution_tests {
    use super::*;

    #[test]
    fn a_budget_in_memory_is_the_written_one() {
        let scenario = Scenario::nominal();
        let config = BudgetConfig {
            points: 60,
            degraded: true,
            ..BudgetConfig::of(Command::Fy1, SchemeKind::Simple)
        };
        let memory = compute(&scenario, &config).unwrap();
        // Nothing written without `out`; the same report with it.
        let dir = std::env::temp_dir().join(format!("dfacs-budget-mem-{}", std::process::id()));
        let written = run(
            &scenario,
            &BudgetConfig {
                out: Some(dir.clone()),
                ..config
            },
        )
        .unwrap();
        assert_eq!(written, memory);
        let csv = std::fs::read_to_string(dir.join("budget.csv")).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        assert_eq!(csv.lines().count(), 61);
        // The whole band's RMS is the report's; the total is the sum of
        // the sources' powers; a band the grid does not sample is NaN.
        let (lo, hi) = (memory.freq_min_hz, memory.freq_max_hz);
        assert!((memory.band_rms(lo, hi * (1.0 + 1e-12)) / memory.rms - 1.0).abs() < 1e-12);
        let total = memory.total_asd();
        let sum: f64 = memory
            .sources
            .iter()
            .map(|&n| memory.source_asd(n).unwrap()[7].powi(2))
            .sum();
        assert!((sum.sqrt() / total[7] - 1.0).abs() < 1e-12);
        assert!(memory.band_rms(0.0, lo).is_nan());
        assert_eq!(memory.sources.len(), memory.psd[0].len());
    }

    #[test]
    fn many_outputs_give_the_bits_of_one_output_at_a_time() {
        let scenario = Scenario::nominal();
        let cl = ClosedLoop::new(&scenario, SchemeKind::Simple).unwrap();
        let sources = Sources::new(&cl, &scenario, true).unwrap();
        let outputs = [cl.output("F_y1").unwrap(), cl.output("tm1_phi").unwrap()];
        let freqs = [1e-3, 2e-2, 0.3];
        let together = contributions_to(&cl, &sources, &outputs, &freqs);
        for (o, &output) in outputs.iter().enumerate() {
            for (k, &f) in freqs.iter().enumerate() {
                // A fresh response of this output alone at this frequency.
                let gains = sources.gains(&cl, &[output], f);
                let alone: Vec<f64> = (0..sources.sources.len())
                    .map(|j| gains[(0, j)] * sources.psd(j, f))
                    .collect();
                assert_eq!(together[k][o], alone, "output {o} at {f} Hz");
                assert!(alone.iter().all(|p| p.is_finite() && *p >= 0.0));
            }
        }
        let (_, budget) = contributions(&cl, &scenario, outputs[0], &freqs, true).unwrap();
        assert!((0..freqs.len()).all(|k| budget[k] == together[k][0]));
    }
}
