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

use anyhow::{bail, Result};
use dfacs_dynamics::ClosedLoop;
use dfacs_geometry::SchemeKind;
use dfacs_output::plot::{asd_plot, Trace};
use dfacs_output::write_whole;
use dfacs_scenario::Scenario;
use nalgebra::DMatrix;
use rayon::prelude::*;
use serde_json::json;

/// What to budget and where to write it.
#[derive(Clone, Debug)]
pub struct BudgetConfig {
    /// Closed-loop output (a sensor channel, command, `tm1_y`, `sc_Phi`, `tm1_acc_x`, ...).
    pub output: String,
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
    /// Output directory for budget.csv, budget.svg and summary.json.
    pub out: PathBuf,
    /// Write into a folder that holds another experiment's results.
    pub overwrite: bool,
    /// Worker threads for the frequencies (`None`: one per core).
    pub threads: Option<usize>,
}

/// The source that dominates one decade of a budget.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DecadeShare {
    /// Lower edge, Hz (the budget's lowest frequency in its first decade).
    pub freq_min_hz: f64,
    /// Upper edge, Hz.
    pub freq_max_hz: f64,
    /// The source with the largest power in the decade.
    pub dominant: String,
    /// Its fraction of the decade's power (0..1).
    pub fraction_of_power: f64,
    /// RMS of the output over the decade, in [`BudgetReport::unit`].
    pub rms: f64,
}

/// What `dfacs budget` found (also in its `summary.json`).
#[derive(Clone, Debug, PartialEq)]
pub struct BudgetReport {
    /// The output budgeted.
    pub output: String,
    /// Its SI unit (ASDs are in this unit per sqrt(Hz)).
    pub unit: &'static str,
    /// RMS over the whole band, in `unit`.
    pub rms: f64,
    /// Per decade, the dominant source.
    pub decades: Vec<DecadeShare>,
}

/// The scenario's noise sources as closed-loop inputs with their generators
/// (channels switched off left out).
pub struct Sources {
    /// Channel names (`x1_ifo`, `thrust_F_X`, ...).
    pub names: Vec<String>,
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
            names: Vec::new(),
            inputs: Vec::new(),
            generators: Vec::new(),
        };
        for ch in scenario.noise().channels(degraded) {
            if let Some(gen) = generator(&ch, fs, f_low)? {
                sources
                    .inputs
                    .push(cl.input(&format!("noise_{}", ch.name))?);
                sources.names.push(ch.name);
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
/// the source names and `psd[k][j]` for frequency k and source j.
pub fn contributions(
    cl: &ClosedLoop,
    scenario: &dfacs_scenario::Scenario,
    output: usize,
    freqs: &[f64],
    degraded: bool,
) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let sources = Sources::new(cl, scenario, degraded)?;
    let psd = contributions_to(cl, &sources, &[output], freqs)
        .into_iter()
        .map(|mut per_output| per_output.remove(0))
        .collect();
    Ok((sources.names, psd))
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
            let source_psd: Vec<f64> = (0..sources.names.len())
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

/// Writes the budget of `config.output` on `scenario` into `config.out`:
/// `budget.csv`, `budget.svg`, `summary.json`.
pub fn run(scenario: &Scenario, config: &BudgetConfig) -> Result<BudgetReport> {
    let args = config;
    let cl = ClosedLoop::new(scenario, args.scheme)?;
    let output = cl.output(&args.output)?;
    let unit =
        dfacs_dynamics::output_unit(&args.output).expect("every closed-loop output has a unit");
    let fs = scenario.simulation().dfacs_rate_hz;
    let f_low = scenario.simulation().noise_low_freq_limit_hz;
    let f_min = args.freq_min_hz.unwrap_or(10.0 * f_low);
    let f_max = args.freq_max_hz.unwrap_or(0.45 * fs);
    let min_hz = crate::run::MIN_GRID_FREQ_HZ;
    if !(f_min >= min_hz && f_max > f_min && f_max < 0.5 * fs) {
        bail!(
            "--freq-min-hz {f_min} --freq-max-hz {f_max}: expected {min_hz} Hz <= min < max < {} \
             Hz (Nyquist)",
            0.5 * fs
        );
    }
    crate::run::check_points(args.points)?;
    let _out = dfacs_output::open_run_dir(&args.out, "budget", args.overwrite)?;

    let freqs = crate::run::log_grid(f_min, f_max, args.points);
    let (names, psd) = crate::run::pool(args.threads)?
        .install(|| contributions(&cl, scenario, output, &freqs, args.degraded))?;
    let total: Vec<f64> = psd.iter().map(|row| row.iter().sum()).collect();

    // CSV: ASDs (unit/sqrt(Hz)); total^2 is the sum of the squares.
    let mut csv = String::from("freq_hz,total");
    for n in &names {
        csv.push(',');
        csv.push_str(n);
    }
    csv.push('\n');
    for (k, f) in freqs.iter().enumerate() {
        csv.push_str(&format!("{f:e},{:e}", total[k].sqrt()));
        for p in &psd[k] {
            csv.push_str(&format!(",{:e}", p.sqrt()));
        }
        csv.push('\n');
    }
    write_whole(&args.out.join("budget.csv"), csv.as_bytes())?;

    // Power of each source over the whole band and per decade (trapezoid in f).
    let band_power = |j: Option<usize>, lo: f64, hi: f64| -> f64 {
        let value = |k: usize| j.map_or(total[k], |j| psd[k][j]);
        (1..freqs.len())
            .filter(|&k| freqs[k - 1] >= lo && freqs[k] <= hi)
            .map(|k| 0.5 * (value(k) + value(k - 1)) * (freqs[k] - freqs[k - 1]))
            .sum()
    };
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
                dominant: names[best].clone(),
                fraction_of_power: powers[best] / all,
                rms: all.sqrt(),
            });
        }
        d += 1.0;
    }
    let mut order: Vec<usize> = (0..names.len()).collect();
    let whole: Vec<f64> = (0..names.len())
        .map(|j| band_power(Some(j), f_min, f_max))
        .collect();
    order.sort_by(|&a, &b| whole[b].total_cmp(&whole[a]));
    // Largest first.
    let sources: Vec<_> = order
        .iter()
        .map(|&j| json!({ "source": names[j], "rms": whole[j].sqrt() }))
        .collect();
    let rms = band_power(None, f_min, f_max).sqrt();
    let summary = json!({
        "experiment": "budget",
        "output": args.output,
        "unit": unit,
        "asd_unit": format!("{unit}/sqrt(Hz)"),
        "scheme": args.scheme.name(),
        "degraded": args.degraded,
        "scenario": crate::record::ScenarioRecord::of(scenario),
        "freq_min_hz": f_min,
        "freq_max_hz": f_max,
        "rms": rms,
        "decades": decades,
        "sources": sources,
    });
    write_whole(
        &args.out.join("summary.json"),
        (serde_json::to_string_pretty(&summary)? + "\n").as_bytes(),
    )?;

    // Plot: the total, every decade's dominant source, then the largest
    // remaining contributors, six sources at most.
    let mut shown: Vec<usize> = Vec::new();
    for d in &decades {
        let j = names
            .iter()
            .position(|n| d.dominant == *n)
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
        x: &freqs,
        y: &total_asd,
    }];
    for (c, &j) in columns.iter().zip(&shown) {
        traces.push(Trace {
            label: &names[j],
            x: &freqs,
            y: c,
        });
    }
    asd_plot(
        &args.out.join("budget.svg"),
        &format!(
            "{} budget of {} ({})",
            scenario.name(),
            args.output,
            args.scheme
        ),
        &format!("ASD of {} [{unit}/sqrt(Hz)]", args.output),
        &traces,
    )?;
    Ok(BudgetReport {
        output: args.output.clone(),
        unit,
        rms,
        decades,
    })
}

#[cfg(test)]
mod contribution_tests {
    use super::*;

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
                let alone: Vec<f64> = (0..sources.names.len())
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
