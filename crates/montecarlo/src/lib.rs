//! Monte Carlo campaigns over a scenario's `[montecarlo]` dispersions, as
//! library calls: [`run`] (what `dfacs montecarlo` does, configured by a
//! [`CampaignConfig`]) and [`merge`] (`dfacs merge`). This crate owns the
//! plan (works, header, the realisations' draws), applying dispersions,
//! the works ([`work`]), batching, the records and the files made from
//! them ([`records`]), shards, merge, resume and the logs of chosen
//! realisations ([`log`]).
//!
//! Realisation `i` draws each dispersed parameter from the stream
//! `stream_rng(seed, i, "dispersion:<path>")`, applies the draws to the
//! scenario file's value tree and validates it again, reads the applied
//! values back from the validated scenario, builds and checks the closed
//! loop, then evaluates the campaign's work ([`work::Work`]); its noise
//! streams are `stream_rng(seed, i, <channel>)`. Nothing depends on the
//! thread count, the batch a realisation ran in, or the shard, so any
//! split of the indices gives the same records, and every output file is a
//! function of the records ([`records::write_outputs`]).
//!
//! Time-domain work runs `batch` realisations at a time, all stepped
//! together in one [`dfacs_dynamics::Stepper`] with one noise drive (each
//! realisation its own streams) even when the dispersions change the loop:
//! loops of one structure share lanes, each on its own coefficients
//! ([`dfacs_dynamics::Stepper::for_loops`]); only loops of other states
//! (a dispersed computation delay) or of another settling length (without
//! `settle_s`, a dispersed suspension bandwidth) step in a run of their
//! own. A realisation's bits do not depend on its batch: the stepper's
//! lanes never interact, and when a run errs (a non-finite output) its
//! members are rerun one by one, so only the realisation at fault fails.
//! Spectra are streamed (Welch segment by segment): memory per
//! realisation in flight is a few segments per output. Records (a few
//! numbers per realisation plus its coarse ASDs) are kept until the end.
//!
//! Shards: `shard = (K, M)` runs the indices `i` with `i % M == K`. The
//! config's [`Cancel`] token (Ctrl-C or SIGTERM in the binary, or
//! `stop_after`) stops the batches in flight within a few thousand steps
//! (their stepping watches it, [`Cancel::watch`]; what they ran is not
//! recorded), then writes the files marked partial; the files are also rewritten every
//! `checkpoint_s` while running. `resume = DIR` runs the indices of DIR's
//! shard not yet recorded there. A job array's tasks take their shard
//! from the plan the array's first task fixed ([`array`]).
//!
//! A 16-realisation campaign from code, in memory: the 60-deg optimal
//! scheme's isolation residual while the opening angle breathes by +/-1
//! deg, on a scenario value whose campaign is one more edit.
//!
//! ```
//! use dfacs_experiments::Silent;
//! use dfacs_montecarlo::{run, CampaignConfig, Metric};
//! use dfacs_scenario::{Override, Scenario};
//!
//! # fn main() -> anyhow::Result<()> {
//! let campaign = toml::toml! {
//!     seed = 7
//!     work = ["isolation_residual"]
//!     [[dispersion]]
//!     path = "geometry.opening_angle_deg"
//!     distribution = "uniform"
//!     low = 59.0
//!     high = 61.0
//! };
//! let scenario =
//!     Scenario::nominal().with_overrides(&[Override::serialized("montecarlo", &campaign)?])?;
//!
//! // Nothing is written: the records come back, named.
//! let outcome = run(&CampaignConfig::of(scenario, 16), &Silent)?;
//! assert_eq!(outcome.failures().count(), 0);
//! let residual = outcome.metric(Metric::IsolationResidual).expect("a metric of the campaign");
//! let angles = outcome.param("geometry.opening_angle_deg").expect("a dispersed key");
//! assert_eq!(outcome.indices(), (0..16).collect::<Vec<u64>>());
//! // Realisation by realisation: percent level at up to 1 deg of angle
//! // error (the paper: about 2 %).
//! for (r, a) in residual.iter().zip(&angles) {
//!     let (r, a) = (r.expect("recorded"), a.expect("applied"));
//!     assert!(r < 0.05 && (59.0..61.0).contains(&a));
//! }
//! let summary = outcome.summary.expect("a summary");
//! assert!(summary.metric(Metric::IsolationResidual).unwrap().p50.unwrap() > 1e-3);
//! # Ok(())
//! # }
//! ```
//!
//! The same from a file into a folder: `CampaignConfig::new(file, n, out)`.

#![warn(missing_docs)]

pub mod array;
pub mod error;
pub mod log;
pub mod metric;
pub mod records;
pub mod work;

pub use error::{MonteCarloError, Result};
pub use metric::{HistogramMark, Metric};

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use crate::error::Context;
use dfacs_dynamics::ClosedLoop;
use dfacs_experiments::{Cancel, Observer};
use dfacs_geometry::SchemeKind;
use dfacs_noise::{standard_normal, stream_rng};
use dfacs_output::error::Setting;
use dfacs_output::prepare_out_dir;
use dfacs_scenario::montecarlo::{read_back, Campaign};
use dfacs_scenario::Scenario;
use rand::Rng;
use rayon::prelude::*;

use records::{Header, Record};
use work::{Domain, TimeSettings, Work};

/// The scenario of a campaign: a file, or a value a study made.
#[derive(Clone, Debug)]
pub enum CampaignScenario {
    /// A scenario file with a `[montecarlo]` section.
    File(PathBuf),
    /// A scenario with a `[montecarlo]` section (a study's edited
    /// scenario; the folder's `scenario.toml` records its text).
    Value(Box<Scenario>),
}

impl CampaignScenario {
    /// The scenario: the value, or the file loaded and validated.
    fn load(&self) -> std::result::Result<Scenario, dfacs_scenario::ScenarioError> {
        match self {
            CampaignScenario::File(path) => Scenario::load(path),
            CampaignScenario::Value(s) => Ok(Scenario::clone(s)),
        }
    }

    /// Where it came from, for messages: the file, or the value's source.
    fn origin(&self) -> PathBuf {
        match self {
            CampaignScenario::File(path) => path.clone(),
            CampaignScenario::Value(s) => PathBuf::from(s.source()),
        }
    }
}

/// A campaign run: which scenario and realisations, where to write, how.
/// Flags of `dfacs montecarlo` map one to one onto these fields; a study
/// in code gives a [`Scenario`] value instead of a file and no `out`, and
/// gets the records back without a file written ([`CampaignConfig::of`]).
#[derive(Clone, Debug)]
pub struct CampaignConfig {
    /// The scenario with a `[montecarlo]` section, a file or a value
    /// (`None`: the resumed directory's copy).
    pub scenario: Option<CampaignScenario>,
    /// Number of realisations of the whole campaign.
    pub realizations: Option<u64>,
    /// Run only the indices i with i % M == K: `(K, M)`.
    pub shard: Option<(u64, u64)>,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Run realisation I alone ([`Outcome::row`] is its CSV row; `out` is written if given).
    pub only: Option<u64>,
    /// Continue the campaign recorded in this directory (written back to it).
    pub resume: Option<PathBuf>,
    /// Campaign seed (default: the scenario's montecarlo.seed).
    pub seed: Option<u64>,
    /// Output directory; `None` with a scenario value: the campaign runs in
    /// memory, nothing is written and [`Outcome`] holds every record.
    pub out: Option<PathBuf>,
    /// Realisations to log as `realization-<i>.mcap` (time-domain work).
    pub log_realizations: Vec<u64>,
    /// Rate of the MCAP logs, Hz, dividing the loop rate (`None`: 1 Hz or
    /// the nearest slower divisor, see `dfacs_experiments::run::log_decimation`).
    pub log_rate_hz: Option<f64>,
    /// How the logs' chunks are compressed (zstd by default).
    pub log_compression: dfacs_experiments::run::LogCompression,
    /// Seconds between checkpoints of the files while running.
    pub checkpoint_s: f64,
    /// Testing: behave as if cancelled once this many realisations are done.
    pub stop_after: Option<usize>,
    /// Stops the campaign: batches in flight stop within a few thousand steps (not recorded), files are written marked partial.
    pub cancel: Cancel,
    /// Write into a folder that holds another campaign's or experiment's results.
    pub overwrite: bool,
    /// Values to mark on the metrics' histograms (a paper's figure, a
    /// threshold); they change no record.
    pub marks: Vec<HistogramMark>,
}

impl Default for CampaignConfig {
    /// No scenario and no realisations yet; all threads, 1 Hz logs of
    /// nothing, 60 s checkpoints.
    fn default() -> Self {
        CampaignConfig {
            scenario: None,
            realizations: None,
            shard: None,
            threads: None,
            only: None,
            resume: None,
            seed: None,
            out: None,
            log_realizations: Vec::new(),
            log_rate_hz: None,
            log_compression: Default::default(),
            checkpoint_s: 60.0,
            stop_after: None,
            cancel: Cancel::new(),
            overwrite: false,
            marks: Vec::new(),
        }
    }
}

impl CampaignConfig {
    /// `realizations` of the campaign in the file `scenario` into `out`;
    /// every other field at its default.
    pub fn new(scenario: impl Into<PathBuf>, realizations: u64, out: impl Into<PathBuf>) -> Self {
        CampaignConfig {
            scenario: Some(CampaignScenario::File(scenario.into())),
            realizations: Some(realizations),
            out: Some(out.into()),
            ..CampaignConfig::default()
        }
    }

    /// `realizations` of the campaign of the scenario value `scenario` (its
    /// `[montecarlo]` section), in memory: nothing is written, the
    /// [`Outcome`] holds the records and their names. Set `out` to write
    /// the campaign's folder as well.
    pub fn of(scenario: Scenario, realizations: u64) -> Self {
        CampaignConfig {
            scenario: Some(CampaignScenario::Value(Box::new(scenario))),
            realizations: Some(realizations),
            ..CampaignConfig::default()
        }
    }
}

/// Most realisations of one campaign (`--realizations`).
pub const MAX_REALIZATIONS: u64 = 100_000_000;

/// A generous estimate of one realisation's record in memory, bytes (its
/// parameters, metrics and coarse ASDs): campaigns keep every record.
const RECORD_BYTES: f64 = 2048.0;

/// What a campaign run produced besides its files.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// With [`CampaignConfig::only`]: the realisation's CSV row (with header).
    pub row: Option<String>,
    /// The campaign's summary (what `summary.json` holds, written or not).
    pub summary: Option<records::CampaignSummary>,
    /// The records, by realisation index; [`Outcome::metric`] and
    /// [`Outcome::param`] read them by name.
    pub records: BTreeMap<u64, Record>,
    /// What the records' columns are: parameter paths, metric names and
    /// their units ([`Header::params`], [`Header::metrics`]).
    pub header: Header,
}

impl Outcome {
    /// `metric` (`Metric::BudgetRms(output)`, `Metric::IsolationResidual`)
    /// of each recorded realisation, in index order (`None` where it
    /// failed, so the entries line up with [`Outcome::param`]'s and
    /// [`Outcome::indices`]); `None` if the campaign has no such metric.
    pub fn metric(&self, metric: Metric) -> Option<Vec<Option<f64>>> {
        self.metric_named(&metric.label())
    }

    /// As [`Outcome::metric`], by the metric's name (`budget_rms:F_y1`), as
    /// a record file or summary.json spells it.
    pub fn metric_named(&self, name: &str) -> Option<Vec<Option<f64>>> {
        let m = self.header.metrics.iter().position(|n| n == name)?;
        Some(self.records.values().map(|r| r.metrics[m]).collect())
    }

    /// The applied value of the dispersed key `path` in each recorded
    /// realisation, in index order (`None` where the draw could not be
    /// applied); `None` if `path` is not dispersed.
    pub fn param(&self, path: &str) -> Option<Vec<Option<f64>>> {
        let p = self.header.params.iter().position(|n| n == path)?;
        Some(self.records.values().map(|r| r.params[p]).collect())
    }

    /// The indices of the recorded realisations, in order: what the
    /// entries of [`Outcome::metric`] and [`Outcome::param`] belong to.
    pub fn indices(&self) -> Vec<u64> {
        self.records.keys().copied().collect()
    }

    /// The unit of `metric` (`N`, `m`, `1`).
    pub fn metric_unit(&self, metric: Metric) -> Option<&str> {
        let name = metric.label();
        let m = self.header.metrics.iter().position(|n| *n == name)?;
        self.header.metric_units.get(m).map(String::as_str)
    }

    /// The realisations that failed, with their reasons.
    pub fn failures(&self) -> impl Iterator<Item = (u64, &str)> {
        self.records
            .values()
            .filter_map(|r| r.failure.as_deref().map(|f| (r.index, f)))
    }
}

/// Parses `K/M` (shard `K` of `M`).
pub fn parse_shard(s: &str) -> Result<(u64, u64), String> {
    let (k, m) = s
        .split_once('/')
        .ok_or_else(|| format!("`{s}`: expected K/M"))?;
    let (k, m): (u64, u64) = (
        k.trim()
            .parse()
            .map_err(|_| format!("`{s}`: expected K/M"))?,
        m.trim()
            .parse()
            .map_err(|_| format!("`{s}`: expected K/M"))?,
    );
    if m == 0 || k >= m {
        return Err(format!("`{s}`: expected 0 <= K < M"));
    }
    Ok((k, m))
}

/// A loaded campaign and what every realisation needs.
struct Plan {
    base: Scenario,
    campaign: Campaign,
    works: Vec<Work>,
    kind: SchemeKind,
    header: Header,
    time: Option<TimeSettings>,
    cache: work::GeneratorCache,
    /// Values marked on the metrics' histograms.
    marks: Vec<HistogramMark>,
    /// A realisation that panics (the guard's test).
    #[cfg(test)]
    panic_at: Option<u64>,
    /// A realisation whose time-domain run errs (the isolation's test).
    #[cfg(test)]
    error_at: Option<u64>,
}

impl Plan {
    fn new(base: Scenario, seed: Option<u64>, n: u64, shard: Option<(u64, u64)>) -> Result<Plan> {
        let Some(mut campaign) = base.montecarlo().cloned() else {
            return Err(MonteCarloError::Records(format!(
                "{}: no [montecarlo] section: expected a campaign (see the Monte Carlo section of GUIDE.md)",
                base.source()
            )));
        };
        if let Some(s) = seed {
            campaign.seed = s;
        }
        // A refusal of the `[montecarlo]` section's `key` (= `value`).
        let fail = |key: String, value: Option<String>, message: String| -> MonteCarloError {
            dfacs_scenario::ScenarioError {
                kind: dfacs_scenario::ErrorKind::OutOfRange,
                file: base.source().to_string(),
                key: Some(key),
                value,
                line: None,
                origin: None,
                message,
            }
            .into()
        };
        let mut works = Vec::new();
        for (k, name) in campaign.work.iter().enumerate() {
            match Work::parse(name) {
                Some(w) if !works.contains(&w) => works.push(w),
                Some(_) => {
                    return Err(fail(
                        format!("montecarlo.work[{k}]"),
                        Some(format!("\"{name}\"")),
                        "listed twice".into(),
                    ))
                }
                None => {
                    return Err(fail(
                        format!("montecarlo.work[{k}]"),
                        Some(format!("\"{name}\"")),
                        format!("expected one of {}", Work::NAMES.join(", ")),
                    ))
                }
            }
        }
        let kind: SchemeKind = campaign.scheme.parse().map_err(MonteCarloError::Records)?;
        let needs_outputs = works.iter().any(|w| {
            !matches!(
                w,
                Work::IsolationResidual | Work::Crosstalk | Work::Estimator
            )
        });
        if needs_outputs && campaign.outputs.is_empty() {
            return Err(fail(
                "montecarlo.outputs".into(),
                None,
                "empty: expected the closed-loop outputs of the band-RMS work".into(),
            ));
        }
        // Output names against the nominal loop (assembled without the
        // stability check: the names do not depend on the values).
        let scheme = dfacs_geometry::Scheme::build(kind, base.geometry());
        let cl = ClosedLoop::assemble(&base, &scheme, base.geometry())?;
        for (k, o) in campaign.outputs.iter().enumerate() {
            if cl.output(o).is_err() {
                return Err(fail(
                    format!("montecarlo.outputs[{k}]"),
                    Some(format!("\"{o}\"")),
                    "unknown output: expected a closed-loop output (see `dfacs model`), \
                     e.g. tm1_x, F_y1, sc_Phi"
                        .into(),
                ));
            }
        }
        if works.contains(&Work::Estimator) {
            let f = base.experiments().estimator_freq_hz;
            if campaign.duration_s * f < 4.0 {
                return Err(fail(
                    "montecarlo.duration_s".into(),
                    Some(format!("{} s", campaign.duration_s)),
                    format!(
                        "the estimator work needs at least four periods of the {f} Hz injection \
                         (experiments.estimator.freq_hz): {} s",
                        4.0 / f
                    ),
                ));
            }
        }
        let time_works: Vec<Work> = works
            .iter()
            .copied()
            .filter(|w| w.domain() == Domain::Time)
            .collect();
        if time_works.len() > 1 {
            return Err(fail(
                "montecarlo.work".into(),
                None,
                "more than one time-domain work: expected at most one of noise_rms, \
                 force_injection, torque_injection, guidance, estimator"
                    .into(),
            ));
        }
        let time = time_works
            .first()
            .map(|&w| TimeSettings::new(&campaign, w, &base));
        let (metric_units, metric_bands_hz): (Vec<String>, Vec<Option<[f64; 2]>>) = works
            .iter()
            .flat_map(|w| w.metric_units(&campaign))
            .map(|(unit, band)| (unit.to_string(), band))
            .unzip();
        let header = Header {
            scenario_name: base.name().to_string(),
            scenario_hash: base.hash(),
            n_realizations: n,
            seed: campaign.seed,
            work: campaign.work.clone(),
            params: campaign
                .dispersions
                .iter()
                .map(|d| d.path.clone())
                .collect(),
            distributions: campaign
                .dispersions
                .iter()
                .map(|d| d.distribution.name().to_string())
                .collect(),
            distribution_parameters: campaign
                .dispersions
                .iter()
                .map(|d| {
                    d.distribution
                        .parameters()
                        .into_iter()
                        .map(|(k, v)| (k.to_string(), v))
                        .collect()
                })
                .collect(),
            param_units: campaign
                .dispersions
                .iter()
                .map(|d| dfacs_scenario::key_unit(&d.path).to_string())
                .collect(),
            metrics: works
                .iter()
                .flat_map(|w| w.metric_names(&campaign))
                .collect(),
            metric_units,
            metric_bands_hz,
            scheme: campaign.scheme.clone(),
            degraded: campaign.degraded,
            asd_outputs: time.as_ref().map(|t| t.asd_names()).unwrap_or_default(),
            asd_freq_hz: match &time {
                Some(t) => t.asd_freqs(&base)?,
                None => Vec::new(),
            },
            shard: shard.map(|(k, m)| format!("{k}/{m}")),
        };
        Ok(Plan {
            base,
            campaign,
            works,
            kind,
            header,
            time,
            cache: work::GeneratorCache::default(),
            marks: Vec::new(),
            #[cfg(test)]
            panic_at: None,
            #[cfg(test)]
            error_at: None,
        })
    }

    /// The drawn values of realisation `index`.
    fn draws(&self, index: u64) -> std::result::Result<Vec<f64>, String> {
        self.campaign
            .dispersions
            .iter()
            .map(|d| {
                let rng = RefCell::new(stream_rng(
                    self.campaign.seed,
                    index,
                    &format!("dispersion:{}", d.path),
                ));
                d.distribution
                    .sample(&mut || rng.borrow_mut().random::<f64>(), &mut || {
                        standard_normal(&mut *rng.borrow_mut())
                    })
                    .ok_or_else(|| format!("{}: no draw inside the truncation interval", d.path))
            })
            .collect()
    }

    /// Everything but the time-domain work of realisation `index`: the
    /// record so far, and for a realisation that still has time-domain work
    /// to do, its scenario and loop.
    fn prepare(&self, index: u64) -> (Record, Option<(Scenario, ClosedLoop)>) {
        #[cfg(test)]
        if self.panic_at == Some(index) {
            panic!("injected fault in realisation {index}");
        }
        let n_params = self.campaign.dispersions.len();
        let mut record = Record {
            index,
            failure: None,
            params: vec![None; n_params],
            metrics: vec![None; self.header.metrics.len()],
            asd: Vec::new(),
        };
        // No file name in the reason: rows must not depend on where the
        // scenario was read from (a resumed run reads DIR/scenario.toml).
        let scenario = match self.draws(index).and_then(|v| {
            self.campaign.apply(&v).map_err(|e| match e.key {
                Some(k) => match &e.value {
                    Some(v) => format!("invalid scenario: {k} = {v}: {}", e.message),
                    None => format!("invalid scenario: {k}: {}", e.message),
                },
                None => format!("invalid scenario: {}", e.message),
            })
        }) {
            Ok(s) => s,
            Err(e) => {
                record.failure = Some(e);
                return (record, None);
            }
        };
        for (p, d) in record.params.iter_mut().zip(&self.campaign.dispersions) {
            *p = read_back(&scenario, &d.path);
        }
        let cl = match ClosedLoop::new(&scenario, self.kind) {
            Ok(cl) => cl,
            Err(e) => {
                record.failure = Some(e.to_string());
                return (record, None);
            }
        };
        let mut m = 0;
        for w in &self.works {
            let names = w.metric_names(&self.campaign).len();
            if w.domain() == Domain::Frequency {
                match w.evaluate(&self.campaign, &scenario, &cl, &self.cache) {
                    Ok(values) => {
                        for (slot, v) in record.metrics[m..m + names].iter_mut().zip(values) {
                            *slot = Some(v);
                        }
                    }
                    Err(e) => {
                        record.failure = Some(dfacs_experiments::full_message(&e));
                        record.metrics.iter_mut().for_each(|v| *v = None);
                        return (record, None);
                    }
                }
            }
            m += names;
        }
        if self.time.is_some() {
            (record, Some((scenario, cl)))
        } else {
            (record, None)
        }
    }

    /// Runs a unit of indices (one batch) to records, whatever happens: a
    /// panic in the batch reruns its members one by one (their bits do not
    /// depend on the batch), and a member that panics alone is a `failed`
    /// record naming the panic. The campaign goes on. Every succeeded
    /// record passes [`Record::check_results`] (finite metrics and ASDs).
    fn run_unit_guarded(&self, indices: &[u64]) -> Vec<Record> {
        let attempt = |ix: &[u64]| {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.run_unit(ix)))
        };
        let mut records = match attempt(indices) {
            Ok(records) => records,
            Err(_) => indices
                .iter()
                .map(|&i| match attempt(&[i]) {
                    Ok(mut r) => r.remove(0),
                    Err(panic) => {
                        let what = panic
                            .downcast_ref::<String>()
                            .cloned()
                            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                            .unwrap_or_else(|| "unknown".into());
                        Record {
                            index: i,
                            failure: Some(format!("internal error (a panic): {what}")),
                            params: vec![None; self.campaign.dispersions.len()],
                            metrics: vec![None; self.header.metrics.len()],
                            asd: Vec::new(),
                        }
                    }
                })
                .collect(),
        };
        for r in &mut records {
            r.check_results(&self.header.metrics);
        }
        records
    }

    /// Runs a unit of indices (one batch) to records.
    fn run_unit(&self, indices: &[u64]) -> Vec<Record> {
        let prepared: Vec<_> = indices.iter().map(|&i| self.prepare(i)).collect();
        let Some(time) = &self.time else {
            return prepared.into_iter().map(|(r, _)| r).collect();
        };
        let mut records: Vec<Record> = Vec::with_capacity(prepared.len());
        let mut pending: Vec<(usize, Scenario, ClosedLoop)> = Vec::new();
        for (k, (r, rest)) in prepared.into_iter().enumerate() {
            records.push(r);
            if let Some((s, cl)) = rest {
                pending.push((k, s, cl));
            }
        }
        // Group loops of the same states, inputs, outputs and step, and the
        // same settling (it depends on the loop's slowest corner when
        // `settle_s` is not set: a member's run length must be its own);
        // each group steps together (the stepper splits it by shape).
        let mut used = vec![false; pending.len()];
        let offset: usize = self
            .works
            .iter()
            .take_while(|w| w.domain() != Domain::Time)
            .map(|w| w.metric_names(&self.campaign).len())
            .sum();
        let index_of: Vec<u64> = pending.iter().map(|p| records[p.0].index).collect();
        let run = |group: &[usize]| -> Result<Vec<work::TimeResult>> {
            let loops: Vec<&ClosedLoop> = group.iter().map(|&b| &pending[b].2).collect();
            let members: Vec<(u64, &Scenario)> = group
                .iter()
                .map(|&b| (index_of[b], &pending[b].1))
                .collect();
            #[cfg(test)]
            if let Some(i) = self.error_at.filter(|i| members.iter().any(|m| m.0 == *i)) {
                return Err(MonteCarloError::Records(format!(
                    "injected error in realisation {i}"
                )));
            }
            work::run_time_domain(time, &loops, &members, &self.cache)
        };
        for a in 0..pending.len() {
            if used[a] {
                continue;
            }
            let cl = &pending[a].2;
            let settle = time.settle_steps(&pending[a].1);
            let group: Vec<usize> = (a..pending.len())
                .filter(|&b| {
                    let o = &pending[b].2;
                    !used[b]
                        && time.settle_steps(&pending[b].1) == settle
                        && o.dt_s == cl.dt_s
                        && o.states == cl.states
                        && o.inputs == cl.inputs
                        && o.outputs == cl.outputs
                })
                .collect();
            for &b in &group {
                used[b] = true;
            }
            // One realisation's error (a non-finite output, ...) stops the
            // stepper for all: its batch-mates are rerun one by one, so a
            // row never depends on what ran beside it.
            let outcomes: Vec<(usize, std::result::Result<work::TimeResult, String>)> =
                match run(&group) {
                    Ok(results) => group
                        .iter()
                        .copied()
                        .zip(results.into_iter().map(Ok))
                        .collect(),
                    Err(e) if group.len() == 1 => {
                        vec![(group[0], Err(dfacs_experiments::full_message(&e)))]
                    }
                    Err(_) => group
                        .iter()
                        .map(|&b| {
                            let alone = run(&[b]).map(|mut r| r.remove(0));
                            (b, alone.map_err(|e| dfacs_experiments::full_message(&e)))
                        })
                        .collect(),
                };
            for (b, outcome) in outcomes {
                let r = &mut records[pending[b].0];
                match outcome {
                    Ok(res) => {
                        for (slot, v) in r.metrics[offset..offset + res.rms.len()]
                            .iter_mut()
                            .zip(&res.rms)
                        {
                            *slot = Some(*v);
                        }
                        r.asd = res.asd;
                    }
                    Err(e) => {
                        r.failure = Some(format!("time-domain run: {e}"));
                        r.metrics.iter_mut().for_each(|v| *v = None);
                    }
                }
            }
        }
        records
    }
}

/// Locks the campaign's folder and refuses one holding other results
/// (another campaign's `campaign.json`, an experiment's `summary.json`)
/// unless resuming it or `overwrite` (`--resume DIR --out OTHER` checks
/// and clears OTHER like a new folder); a fresh folder gets the campaign's
/// header and scenario at once, so a run killed before its first
/// checkpoint can still be resumed.
fn open_campaign_dir(
    dir: &Path,
    plan: &Plan,
    args: &CampaignConfig,
    locked: Option<dfacs_output::RunDir>,
) -> Result<dfacs_output::RunDir> {
    let held = match locked {
        Some(held) => held,
        None => prepare_out_dir(dir)?,
    };
    // `--resume DIR --out OTHER` writes OTHER as a new folder would be.
    let resumed_here = args
        .resume
        .as_ref()
        .is_some_and(|r| std::fs::canonicalize(r).ok() == std::fs::canonicalize(dir).ok());
    if !resumed_here && !args.overwrite {
        match load_header(dir) {
            Ok(h) if !h.same_campaign(&plan.header) => {
                return Err(MonteCarloError::Setting(Setting::new("out", dir.display(), "the folder holds another campaign (campaign.json): expected an empty folder or this campaign's (with `overwrite` it is replaced, with `resume` continued)")))
            }
            // The same campaign again: `--only` would replace its records
            // with one; a full run recomputes them all (same bytes).
            Ok(_) if args.only.is_some() && dir.join("realizations.csv").exists() => {
                return Err(MonteCarloError::Setting(Setting::new("out", dir.display(), "the folder holds this campaign's records: `only` would replace them with one realisation (choose another folder, `overwrite` or `resume` it)")))
            }
            Ok(_) => {}
            Err(_) => dfacs_output::check_owner(dir, "montecarlo", false)?,
        }
    }
    if !resumed_here {
        // A new folder for this run: the files of its earlier runs go
        // (their records, logs and plots), none is left beside this run's.
        held.replace_previous();
        if args.resume.is_none() && args.only.is_none() {
            write_dir(dir, plan, &BTreeMap::new())?;
        }
    }
    Ok(held)
}

/// Reads `dir/campaign.json`, its counts bounded as a run bounds them:
/// a damaged or crafted count is refused before anything is sized by it.
fn load_header(dir: &Path) -> Result<Header> {
    let path = dir.join("campaign.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let header: Header = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a campaign header", path.display()))?;
    let n = header.n_realizations;
    if !(1..=MAX_REALIZATIONS).contains(&n) {
        return Err(MonteCarloError::Records(format!(
            "{}: n_realizations = {n}: expected 1 to {MAX_REALIZATIONS} (the file is damaged)",
            path.display()
        )));
    }
    if let Some(shard) = &header.shard {
        match parse_shard(shard) {
            Ok(_) => {}
            Err(e) => {
                return Err(MonteCarloError::Records(format!(
                    "{}: shard = {} (the file is damaged)",
                    path.display(),
                    dfacs_output::error::echoed(&e)
                )))
            }
        }
    }
    Ok(header)
}

/// What [`check`] found a valid campaign to be.
#[derive(Clone, Debug, PartialEq)]
pub struct CampaignPlan {
    /// The works, as parsed.
    pub works: Vec<String>,
    /// Every metric a realisation records (`budget_rms:F_y1`, ...).
    pub metrics: Vec<String>,
    /// The dispersed keys.
    pub params: Vec<String>,
    /// The campaign seed.
    pub seed: u64,
}

/// Checks the `[montecarlo]` section of `scenario` as [`run`] would before
/// any realisation (the works and their outputs, bands and run lengths, the
/// dispersions against the scenario), running nothing and writing nothing.
pub fn check(scenario: &Scenario) -> Result<CampaignPlan> {
    let plan = Plan::new(scenario.clone(), None, 1, None)?;
    Ok(CampaignPlan {
        works: plan.campaign.work.clone(),
        metrics: plan.header.metrics.clone(),
        params: plan.header.params.clone(),
        seed: plan.campaign.seed,
    })
}

/// Runs a campaign (`dfacs montecarlo`): its files go to `config.out` (or
/// the resumed directory); `observer` hears the realisations done (task
/// `montecarlo`). A cancelled or stopped campaign writes its files marked
/// partial and returns an error saying how to resume.
pub fn run(config: &CampaignConfig, observer: &dyn Observer) -> Result<Outcome> {
    let args = config;
    let mut existing = BTreeMap::new();
    // A resumed folder written elsewhere (`--resume DIR --out OTHER`) is
    // locked too while its records are read and the run goes on, so no
    // other run writes it meanwhile.
    let mut _resumed_lock = None;
    // The resumed folder's lock when the run writes there too.
    let mut resumed_here = None;
    let (scenario, out, n, shard, seed) = if let Some(dir) = &args.resume {
        // Locked before its files are checked: a live writer is refused as
        // one, not taken for damage between two of its renames.
        let lock = if dir.is_dir() {
            Some(prepare_out_dir(dir)?)
        } else {
            None
        };
        records::verify(dir)?;
        let header = load_header(dir)?;
        let given = args
            .scenario
            .clone()
            .unwrap_or_else(|| CampaignScenario::File(dir.join("scenario.toml")));
        let path = given.origin();
        let scenario = given.load()?;
        if scenario.hash() != header.scenario_hash {
            return Err(MonteCarloError::Setting(Setting::new(
                "resume",
                dir.display().to_string(),
                format!("{} is not the scenario of this campaign", path.display()),
            )));
        }
        if args
            .realizations
            .is_some_and(|n| n != header.n_realizations)
        {
            return Err(MonteCarloError::Setting(Setting::new(
                "resume",
                dir.display().to_string(),
                format!("the campaign has {} realisations", header.n_realizations),
            )));
        }
        let shard = header
            .shard
            .as_deref()
            .map(parse_shard)
            .transpose()
            .map_err(MonteCarloError::Records)?;
        if args.shard.is_some() && args.shard != shard {
            return Err(MonteCarloError::Setting(Setting::new(
                "resume",
                dir.display().to_string(),
                "`shard` differs from the campaign's",
            )));
        }
        let out = args.out.clone().unwrap_or_else(|| dir.clone());
        let seed = args.seed.unwrap_or(header.seed);
        let plan_check = Plan::new(scenario.clone(), Some(seed), header.n_realizations, shard)?;
        if !plan_check.header.same_campaign(&header) {
            return Err(MonteCarloError::Setting(Setting::new(
                "resume",
                dir.display().to_string(),
                "the campaign differs from the recorded one",
            )));
        }
        if std::fs::canonicalize(&out).ok() != std::fs::canonicalize(dir).ok() {
            _resumed_lock = lock;
        } else {
            resumed_here = lock;
        }
        existing = records::read_records(dir, &header)?;
        (
            scenario,
            Some(out),
            header.n_realizations,
            shard,
            Some(seed),
        )
    } else {
        let scenario = match &args.scenario {
            Some(given) => given.load()?,
            None => {
                return Err(MonteCarloError::Setting(Setting::field(
                    "scenario",
                    "expected a scenario with a [montecarlo] section",
                )))
            }
        };
        let Some(n) = args.realizations else {
            return Err(MonteCarloError::Setting(Setting::field(
                "realizations",
                "expected the number of realisations",
            )));
        };
        let in_memory = matches!(args.scenario, Some(CampaignScenario::Value(_)));
        if args.out.is_none() && args.only.is_none() && !in_memory {
            return Err(MonteCarloError::Setting(Setting::field(
                "out",
                "expected an output directory",
            )));
        }
        (scenario, args.out.clone(), n, args.shard, args.seed)
    };
    if n == 0 {
        return Err(MonteCarloError::Setting(Setting::new(
            "realizations",
            "0",
            "expected at least one realisation",
        )));
    }
    if n > MAX_REALIZATIONS {
        return Err(MonteCarloError::Setting(Setting::new("realizations", n, format!("expected at most {MAX_REALIZATIONS} (a larger study is several campaigns, each with its own seed)"))));
    }
    let local = shard.map_or(n, |(_, m)| n / m + 1);
    dfacs_experiments::run::check_memory(
        local as f64 * RECORD_BYTES,
        &format!("realizations {n}: the records of {local} realisations"),
    )?;
    dfacs_experiments::run::check_threads(args.threads)?;
    let mut plan = Plan::new(scenario, seed, n, shard)?;
    plan.marks = args.marks.clone();
    if args.log_realizations.is_empty() && args.log_rate_hz.is_some() {
        return Err(MonteCarloError::Setting(Setting::field(
            "log_rate_hz",
            "the campaign logs no realisation (`log_realizations`): the setting would do nothing",
        )));
    }
    if !args.log_realizations.is_empty() {
        if plan.time.is_none() {
            return Err(MonteCarloError::Setting(Setting::field(
                "log_realizations",
                "the campaign has no time-domain work (noise_rms) to log",
            )));
        }
        dfacs_experiments::run::log_decimation(
            args.log_rate_hz,
            plan.base.simulation().dfacs_rate_hz,
        )?;
        if out.is_none() {
            return Err(MonteCarloError::Setting(Setting::field(
                "log_realizations",
                "expected `out`, the folder of the logs",
            )));
        }
    }

    if let Some(i) = args.only {
        if i >= n {
            return Err(MonteCarloError::Setting(Setting::new(
                "only",
                i.to_string(),
                format!("expected an index below {n}"),
            )));
        }
    }
    // Every option checked: now the folder. Held to the end: a second run
    // into the same folder is refused.
    let _held = match &out {
        Some(dir) => Some(open_campaign_dir(dir, &plan, args, resumed_here)?),
        None => None,
    };

    if let Some(i) = args.only {
        let record = plan.run_unit_guarded(&[i]).remove(0);
        let row = records::single_row(&plan.header, &record);
        let mut one = BTreeMap::new();
        one.insert(i, record);
        let mut summary = None;
        if let Some(dir) = &out {
            summary = Some(write_dir(dir, &plan, &one)?);
            let unlogged = write_logs(dir, &plan, args, &[i], &one)?;
            tell_unlogged(dir, &unlogged, observer)?;
        }
        return Ok(Outcome {
            row: Some(row),
            summary,
            records: one,
            header: plan.header.clone(),
        });
    }

    let todo: Vec<u64> = (0..n)
        .filter(|i| shard.is_none_or(|(k, m)| i % m == k))
        .filter(|i| !existing.contains_key(i))
        .collect();
    let unit = if plan.time.is_some() {
        plan.campaign.batch
    } else {
        1
    };
    let units: Vec<&[u64]> = todo.chunks(unit).collect();
    observer.started("montecarlo", todo.len() as u64);
    let flag = &args.cancel;
    let done = AtomicUsize::new(0);
    let pool = dfacs_experiments::run::pool(args.threads)?;
    // `None`: a campaign in memory (a scenario value without `out`).
    let dir = out;
    // Records so far; written out every --checkpoint-s so a killed run
    // (SIGKILL, a node lost) resumes from there.
    let state = Mutex::new((existing, Instant::now()));
    let checkpoint_error: Mutex<Option<MonteCarloError>> = Mutex::new(None);
    pool.install(|| {
        units.par_iter().for_each(|u| {
            if flag.is_cancelled() {
                return;
            }
            // Stepping watches the token: a batch cut short by it (Ctrl-C,
            // SIGTERM) records nothing, and `--resume` runs it again, to
            // the same rows.
            let Some(recs) = flag.watch(|| plan.run_unit_guarded(u)) else {
                return;
            };
            let total = done.fetch_add(recs.len(), Ordering::SeqCst) + recs.len();
            observer.advanced("montecarlo", total as u64);
            if args.stop_after.is_some_and(|k| total >= k) {
                flag.cancel();
            }
            let mut guard = state.lock().expect("records lock");
            let (all, last) = &mut *guard;
            for r in recs {
                all.insert(r.index, r);
            }
            if let Some(dir) = dir
                .as_ref()
                .filter(|_| last.elapsed().as_secs_f64() > args.checkpoint_s)
            {
                if let Err(e) = write_dir(dir, &plan, all).map(|_| ()) {
                    checkpoint_error
                        .lock()
                        .expect("error lock")
                        .get_or_insert(e);
                }
                *last = Instant::now();
            }
        })
    });
    observer.finished("montecarlo");
    if let Some(e) = checkpoint_error.into_inner().expect("error lock") {
        return Err(MonteCarloError::Context {
            message: "writing a checkpoint".into(),
            source: Box::new(e),
        });
    }
    let all = state.into_inner().expect("records lock").0;
    let (summary, unlogged) = match &dir {
        Some(dir) => {
            let summary = write_dir(dir, &plan, &all)?;
            (summary, write_logs(dir, &plan, args, &todo, &all)?)
        }
        None => (records::summarize(&plan.header, &all), Vec::new()),
    };
    let expected = match shard {
        None => n,
        Some((k, m)) => (0..n).filter(|i| i % m == k).count() as u64,
    };
    if (all.len() as u64) < expected {
        // Files are complete and marked partial; the exit status says so.
        match &dir {
            Some(dir) => {
                return Err(MonteCarloError::Interrupted(format!(
                    "interrupted: {} of {expected} realisations recorded in {} (partial){}; \
                 continue with --resume {}",
                    all.len(),
                    dir.display(),
                    unlogged_text(&unlogged),
                    dir.display()
                )))
            }
            None => {
                return Err(MonteCarloError::Interrupted(format!(
                    "interrupted: {} of {expected} realisations run (in memory, nothing written)",
                    all.len()
                )))
            }
        }
    }
    if let Some(dir) = &dir {
        tell_unlogged(dir, &unlogged, observer)?;
    }
    Ok(Outcome {
        row: None,
        summary: Some(summary),
        records: all,
        header: plan.header.clone(),
    })
}

/// Why a requested log (`log_realizations`) was not written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Unlogged {
    /// The campaign was cancelled before it was written.
    Interrupted,
    /// The realisation failed (its row says why).
    Failed,
    /// Not among this run's realisations (another shard's, or not `only`).
    NotHere,
}

/// MCAP logs of the `log_realizations` that succeeded: those run now, and
/// the recorded ones whose log is missing (a resumed campaign's). The
/// requested logs not written, and why.
fn write_logs(
    dir: &Path,
    plan: &Plan,
    args: &CampaignConfig,
    ran: &[u64],
    recorded: &BTreeMap<u64, Record>,
) -> Result<Vec<(u64, Unlogged)>> {
    let Some(time) = &plan.time else {
        return Ok(Vec::new());
    };
    let mut unlogged = Vec::new();
    for &i in &args.log_realizations {
        let Some(record) = recorded.get(&i) else {
            unlogged.push((i, Unlogged::NotHere));
            continue;
        };
        if record.failure.is_some() {
            unlogged.push((i, Unlogged::Failed));
            continue;
        }
        let written = dir.join(format!("realization-{i}.mcap")).is_file();
        if written && !ran.contains(&i) {
            continue;
        }
        if args.cancel.is_cancelled() {
            unlogged.push((i, Unlogged::Interrupted));
            continue;
        }
        match plan.prepare(i) {
            (record, Some((scenario, cl))) if record.failure.is_none() => {
                let format = (args.log_rate_hz, args.log_compression);
                log::write_log(dir, i, &scenario, &cl, time, &plan.cache, format)?;
            }
            _ => unlogged.push((i, Unlogged::Failed)),
        }
    }
    Ok(unlogged)
}

/// `, the logs of realisations 0, 5 not written` for the interrupted ones.
fn unlogged_text(unlogged: &[(u64, Unlogged)]) -> String {
    let cut: Vec<u64> = unlogged
        .iter()
        .filter(|(_, why)| *why == Unlogged::Interrupted)
        .map(|(i, _)| *i)
        .collect();
    if cut.is_empty() {
        return String::new();
    }
    format!(
        ", the log{} of realisation{} {} (`log_realizations`) not written",
        if cut.len() == 1 { "" } else { "s" },
        if cut.len() == 1 { "" } else { "s" },
        index_runs(&cut, 1)
    )
}

/// A campaign whose records are complete but whose requested logs were
/// cut short is interrupted (`resume` writes them); a log not written for
/// another reason is a note.
fn tell_unlogged(dir: &Path, unlogged: &[(u64, Unlogged)], observer: &dyn Observer) -> Result<()> {
    let text = unlogged_text(unlogged);
    if !text.is_empty() {
        return Err(MonteCarloError::Interrupted(format!(
            "interrupted: every realisation recorded in {}{text}; `resume` {} with the same \
             `log_realizations` writes them",
            dir.display(),
            dir.display()
        )));
    }
    for (i, why) in unlogged {
        let why = match why {
            Unlogged::Failed => "the realisation failed (realizations.csv says why)",
            Unlogged::NotHere => "it is not one of this run's realisations",
            Unlogged::Interrupted => continue,
        };
        observer.note(&format!(
            "montecarlo: no log of realisation {i} (`log_realizations`): {why}"
        ));
    }
    Ok(())
}

fn write_dir(
    dir: &Path,
    plan: &Plan,
    records: &BTreeMap<u64, Record>,
) -> Result<records::CampaignSummary> {
    records::write_outputs(
        dir,
        &plan.header,
        plan.base.text().as_bytes(),
        records,
        &plan.marks,
    )
}

/// How [`merge`] treats its inputs and its `out`.
#[derive(Clone, Debug, Default)]
pub struct MergeOptions {
    /// Write into a folder that holds another campaign or another
    /// experiment's results.
    pub overwrite: bool,
    /// Write the merged files (marked partial) even when realisations are
    /// missing; without it a merge that lacks any is refused
    /// ([`MonteCarloError::Incomplete`]) and writes nothing.
    pub allow_partial: bool,
    /// Values marked on the merged histograms ([`CampaignConfig::marks`]).
    pub marks: Vec<HistogramMark>,
}

/// What [`merge`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Merged {
    /// Realisations recorded in the merged files.
    pub recorded: u64,
    /// Realisations of the whole campaign.
    pub n_realizations: u64,
    /// With `allow_partial`, the missing realisations by shard and index
    /// (as [`MonteCarloError::Incomplete`] names them); `None` when none is.
    pub missing: Option<String>,
    /// Inputs that held the same realisations (identical, merged once):
    /// one line per pair of directories.
    pub overlaps: Vec<String>,
}

/// Up to a few runs of `indices` (sorted, each `step` apart within a run):
/// `3`, `2, 6, 10`, `0-99`, `1, 5, ..., 397`, then how many runs more.
fn index_runs(indices: &[u64], step: u64) -> String {
    let mut runs: Vec<(u64, u64, u64)> = Vec::new();
    for &i in indices {
        match runs.last_mut() {
            Some((_, last, count)) if *last + step == i => {
                *last = i;
                *count += 1;
            }
            _ => runs.push((i, i, 1)),
        }
    }
    const SHOWN: usize = 4;
    let mut parts: Vec<String> = runs
        .iter()
        .take(SHOWN)
        .map(|&(first, last, count)| match count {
            1 => first.to_string(),
            2 => format!("{first}, {last}"),
            3 => format!("{first}, {}, {last}", first + step),
            _ if step == 1 => format!("{first}-{last}"),
            _ => format!("{first}, {}, ..., {last}", first + step),
        })
        .collect();
    if runs.len() > SHOWN {
        parts.push(format!("and {} runs more", runs.len() - SHOWN));
    }
    parts.join(", ")
}

/// The realisations of `n` not in `recorded`, by shard of `shards` (with
/// the directory given for each, if any, and the array's folder), or
/// `None` when none is missing.
fn missing_report(
    n: u64,
    recorded: &BTreeMap<u64, Record>,
    shards: u64,
    dirs: &BTreeMap<u64, PathBuf>,
    array: Option<(&Path, &array::ArrayPlan)>,
) -> Option<(u64, String, Vec<u64>)> {
    let mut total = 0;
    let mut parts = Vec::new();
    let mut tasks = Vec::new();
    // Shards from the n-th on hold no realisation.
    for k in 0..shards.min(n) {
        let expected: Vec<u64> = (k..n).step_by(shards as usize).collect();
        let missing: Vec<u64> = expected
            .iter()
            .copied()
            .filter(|i| !recorded.contains_key(i))
            .collect();
        if missing.is_empty() {
            continue;
        }
        total += missing.len() as u64;
        tasks.push(k);
        let runs = index_runs(&missing, shards);
        parts.push(if shards == 1 {
            format!("realisations {runs}")
        } else {
            let dir = match (dirs.get(&k), array) {
                (Some(d), _) => d.display().to_string(),
                (None, Some((folder, plan))) => {
                    format!("{}: not started", plan.shard_dir(folder, k).display())
                }
                (None, None) => "no directory given".to_string(),
            };
            format!(
                "shard {k}/{shards} ({dir}): {} of {} missing: {runs}",
                missing.len(),
                expected.len()
            )
        });
    }
    (total > 0).then(|| (total, parts.join("; "), tasks))
}

/// Merges shard directories written by `dfacs montecarlo --shard` (or
/// `--array`) into `out` (`dfacs merge`). A job array's folder (one with
/// the `plan.json` its first task wrote, [`array`]) stands for its
/// planned shards' directories. Missing realisations are refused
/// ([`MonteCarloError::Incomplete`], naming the shards and indices) and
/// nothing is written, unless `allow_partial`: then the merged files are
/// marked partial and [`Merged::missing`] says what lacks. Inputs that
/// overlap must hold the same records ([`Merged::overlaps`] names them).
/// `out` is locked as a run's folder is; one that holds another campaign
/// or another experiment's results is refused unless `overwrite`.
pub fn merge(dirs: &[PathBuf], out: &Path, options: &MergeOptions) -> Result<Merged> {
    if dirs.is_empty() {
        return Err(MonteCarloError::Records(
            "merge: expected at least one shard directory".to_string(),
        ));
    }
    // An array's folder is its planned shards (those that exist).
    let mut plan: Option<(PathBuf, array::ArrayPlan)> = None;
    let mut inputs: Vec<PathBuf> = Vec::new();
    for dir in dirs {
        match array::read_plan(dir)? {
            Some(p) if !dir.join("campaign.json").exists() => {
                inputs.extend(array::started_shards(dir, &p)?);
                plan.get_or_insert((dir.clone(), p));
            }
            _ => inputs.push(dir.clone()),
        }
    }
    if inputs.is_empty() {
        return Err(MonteCarloError::Incomplete(format!(
            "merge: {}: no shard of the array has started yet: every realisation is missing",
            dirs[0].display()
        )));
    }
    let dirs = &inputs;
    // Merging into a shard would replace its own files (its logs among
    // them) while its records exist only in memory.
    if let Some(dir) = dirs.iter().find(|d| {
        std::fs::canonicalize(d).is_ok_and(|d| std::fs::canonicalize(out).is_ok_and(|o| o == d))
    }) {
        return Err(MonteCarloError::Setting(Setting::new(
            "out",
            out.display().to_string(),
            format!(
                "that is the shard directory {}: expected a new folder for the merged campaign",
                dir.display()
            ),
        )));
    }
    let mut header: Option<Header> = None;
    let mut scenario_text: Option<Vec<u8>> = None;
    let mut all: BTreeMap<u64, Record> = BTreeMap::new();
    // Which input each record came from first, and the overlaps by pair.
    let mut source: BTreeMap<u64, usize> = BTreeMap::new();
    let mut overlaps: BTreeMap<(usize, usize), Vec<u64>> = BTreeMap::new();
    let mut shard_of: Vec<Option<(u64, u64)>> = Vec::new();
    for (d, dir) in dirs.iter().enumerate() {
        records::verify(dir)?;
        let h = load_header(dir)?;
        if let Some(first) = &header {
            if !first.same_campaign(&h) {
                return Err(MonteCarloError::Records(format!(
                    "{}: not the same campaign as {}",
                    dir.display(),
                    dirs[0].display()
                )));
            }
        }
        shard_of.push(h.shard.as_deref().and_then(|s| parse_shard(s).ok()));
        let text = std::fs::read(dir.join("scenario.toml"))
            .with_context(|| format!("cannot read {}", dir.join("scenario.toml").display()))?;
        for (index, r) in records::read_records(dir, &h)? {
            if let Some(old) = all.get(&index) {
                if *old != r {
                    return Err(MonteCarloError::Records(format!(
                        "{}: realisation {index} differs from another shard's",
                        dir.display()
                    )));
                }
                overlaps.entry((source[&index], d)).or_default().push(index);
            } else {
                source.insert(index, d);
            }
            all.insert(index, r);
        }
        scenario_text.get_or_insert(text);
        header.get_or_insert(h);
    }
    let mut header = header.expect("at least one directory");
    header.shard = None;
    if let Some((_, p)) = &plan {
        if p.n_realizations != header.n_realizations || p.seed != header.seed {
            return Err(MonteCarloError::Records(format!(
                "{}: the plan's campaign ({} realisations, seed {}) is not its shards' ({}                  realisations, seed {})",
                dirs[0].display(),
                p.n_realizations,
                p.seed,
                header.n_realizations,
                header.seed
            )));
        }
    }
    // Missing realisations by the array's shards (the plan's, or the
    // inputs' own when they all split the campaign alike), else by index.
    let shards = match &plan {
        Some((_, p)) => p.shards,
        None => match shard_of.first().copied().flatten() {
            Some((_, m)) if shard_of.iter().all(|s| s.is_some_and(|s| s.1 == m)) => m,
            _ => 1,
        },
    };
    let shard_dirs: BTreeMap<u64, PathBuf> = dirs
        .iter()
        .zip(&shard_of)
        .filter_map(|(d, s)| s.filter(|s| s.1 == shards).map(|s| (s.0, d.clone())))
        .collect();
    let missing = missing_report(
        header.n_realizations,
        &all,
        shards,
        &shard_dirs,
        plan.as_ref().map(|(d, p)| (d.as_path(), p)),
    );
    if let Some((count, what, tasks)) = &missing {
        if !options.allow_partial {
            let rerun = if shards > 1 {
                let list: Vec<String> = tasks.iter().map(u64::to_string).collect();
                format!(
                    "rerun those shards (a job array's tasks: sbatch --array={} with the job's \
                     arguments) and merge again, ",
                    list.join(",")
                )
            } else {
                String::new()
            };
            return Err(MonteCarloError::Incomplete(format!(
                "merge: {count} of {} realisations missing, nothing written: {what}; {rerun}or \
                 pass `allow_partial` to write the partial campaign",
                header.n_realizations
            )));
        }
    }
    let overlaps: Vec<String> = overlaps
        .into_iter()
        .map(|((a, b), indices)| {
            format!(
                "{} and {} both hold realisation{} {} (identical: merged once)",
                dirs[a].display(),
                dirs[b].display(),
                if indices.len() == 1 { "" } else { "s" },
                index_runs(&indices, 1)
            )
        })
        .collect();
    let held = prepare_out_dir(out)?;
    if !options.overwrite {
        match load_header(out) {
            Ok(h) if !h.same_campaign(&header) => {
                return Err(MonteCarloError::Setting(Setting::new("out", out.display(), "the folder holds another campaign (campaign.json): expected an empty folder or this campaign's (with `overwrite` it is replaced)")))
            }
            Ok(_) => {}
            Err(_) => dfacs_output::check_owner(out, "montecarlo", false)?,
        }
    }
    held.replace_previous();
    records::write_outputs(
        out,
        &header,
        &scenario_text.expect("at least one directory"),
        &all,
        &options.marks,
    )?;
    Ok(Merged {
        recorded: all.len() as u64,
        n_realizations: header.n_realizations,
        missing: missing.map(|m| m.1),
        overlaps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A time-domain campaign of five realisations in one batch, with the
    /// thrust floor dispersed (identical loops: the batch steps together).
    fn plan() -> Plan {
        plan_with(
            "path = \"noise.thrust.force_floor_n_per_sqrt_hz[0]\"\n\
             distribution = \"log_uniform\"\nlow = 1.0e-7\nhigh = 4.0e-7\n",
        )
    }

    /// The same campaign with `dispersion` (the body of its one
    /// `[[montecarlo.dispersion]]`).
    fn plan_with(dispersion: &str) -> Plan {
        plan_of(&campaign_text(dispersion))
    }

    fn plan_of(text: &str) -> Plan {
        let scenario = Scenario::from_toml("guard.toml", text).expect("a valid campaign");
        Plan::new(scenario, None, 5, None).expect("a plan")
    }

    /// The nominal scenario with the campaign of [`plan_with`].
    fn campaign_text(dispersion: &str) -> String {
        format!(
            "{}{}{}",
            dfacs_scenario::NOMINAL_TOML,
            r#"
[montecarlo]
seed = 5
work = ["budget_rms", "noise_rms"]
outputs = ["tm1_x"]
band_hz = [0.05, 1.0]
frequency_points = 8
duration_s = 200.0
settle_s = 20.0
segment_len = 256
batch = 5

[[montecarlo.dispersion]]
"#,
            dispersion
        )
    }

    #[test]
    fn a_batch_of_loops_that_settle_apart_is_each_one_alone() {
        // Without settle_s the settling is three time constants of the
        // slowest design corner: a dispersed suspension bandwidth gives
        // every realisation its own run length, so a batch must not impose
        // its first member's.
        let text = campaign_text(
            "path = \"control.suspension_bandwidth_hz\"\ndistribution = \"uniform\"\n\
             low = 1.2e-3\nhigh = 1.8e-3\n",
        )
        .replace("settle_s = 20.0\n", "");
        assert!(!text.contains("settle_s"));
        let plan = plan_of(&text);
        let batch = plan.run_unit_guarded(&[0, 1, 2, 3, 4]);
        let settles: Vec<u64> = (0..5)
            .map(|i| {
                plan.time
                    .as_ref()
                    .unwrap()
                    .settle_steps(&plan.prepare(i).1.unwrap().0)
            })
            .collect();
        assert!(settles.windows(2).all(|w| w[0] != w[1]), "{settles:?}");
        for (i, row) in batch.iter().enumerate() {
            assert!(row.failure.is_none(), "{row:?}");
            assert_eq!(
                *row,
                plan.run_unit_guarded(&[i as u64])[0],
                "realisation {i}"
            );
        }
    }

    #[test]
    fn a_realisation_whose_run_errs_fails_alone() {
        // Loops dispersed: the batch's five loops step together, each on
        // its own coefficients; realisation 3's run errs, so the batch's
        // run does, and the other four are rerun one by one.
        let indices = [0, 1, 2, 3, 4];
        let mut plan = plan_with(
            "path = \"geometry.opening_angle_deg\"\ndistribution = \"uniform\"\n\
             low = 59.0\nhigh = 61.0\n",
        );
        let clean = plan.run_unit_guarded(&indices);
        assert!(clean.iter().all(|r| r.failure.is_none()), "{clean:?}");
        let angles: Vec<f64> = clean.iter().map(|r| r.params[0].unwrap()).collect();
        assert!(angles.windows(2).all(|w| w[0] != w[1]), "{angles:?}");
        plan.error_at = Some(3);
        let faulty = plan.run_unit_guarded(&indices);
        let failure = faulty[3].failure.as_deref().expect("realisation 3 failed");
        assert!(
            failure.contains("time-domain run: injected error in realisation 3"),
            "{failure}"
        );
        // Its frequency-domain metrics went with it, as for any failure.
        assert!(faulty[3].metrics.iter().all(Option::is_none));
        for k in [0, 1, 2, 4] {
            assert_eq!(faulty[k], clean[k], "realisation {k}");
        }
    }

    #[test]
    fn a_panicking_realisation_is_a_failed_row_and_its_batch_is_unchanged() {
        let indices = [0, 1, 2, 3, 4];
        let mut plan = plan();
        let clean = plan.run_unit_guarded(&indices);
        assert!(clean.iter().all(|r| r.failure.is_none()), "{clean:?}");
        plan.panic_at = Some(2);
        let faulty = plan.run_unit_guarded(&indices);
        assert_eq!(faulty.len(), indices.len());
        let failure = faulty[2].failure.as_deref().expect("realisation 2 failed");
        assert!(
            failure.contains("internal error (a panic): injected fault in realisation 2"),
            "{failure}"
        );
        assert!(faulty[2].metrics.iter().all(Option::is_none) && faulty[2].asd.is_empty());
        // The others, rerun one by one after the batch panicked, carry the
        // same bits as in the batch that did not.
        for k in [0, 1, 3, 4] {
            assert_eq!(faulty[k], clean[k], "realisation {k}");
            assert!(clean[k]
                .metrics
                .iter()
                .all(|v| v.is_some_and(f64::is_finite)));
            assert!(!clean[k].asd.is_empty());
        }
    }
}
