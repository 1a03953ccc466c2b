//! Per-realisation records and the files made from them.
//!
//! Every output file of a campaign directory is a function of the set of
//! records and the campaign header alone ([`write_outputs`]), so a run, a
//! resumed run and a merge of shards that hold the same records write the
//! same bytes. Floats are written with `{:e}` (shortest round-trip form),
//! so reading a record back gives the same `f64`.
//!
//! The files merge and `--resume` read back (`campaign.json`,
//! `scenario.toml`, `realizations.csv`, `asd_records.csv`) have their size
//! and CRC-32 in `checksums.json`, and [`verify`] refuses a folder where one
//! of them changed after dfacs wrote it: a flipped digit in a record would
//! otherwise parse and be merged as a result.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Context, MonteCarloError, Result};
use serde::{Deserialize, Serialize};

use dfacs_output::plot::{asd_plot, histogram, Trace};
use dfacs_output::write_whole;

/// The campaign a directory belongs to (`campaign.json`). The fields the
/// summary reports that older files lack read as empty, so such a folder is
/// refused as another campaign rather than as unreadable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Scenario name.
    pub scenario_name: String,
    /// Hash of the scenario text.
    pub scenario_hash: String,
    /// Total number of realisations of the campaign.
    pub n_realizations: u64,
    /// Campaign seed.
    pub seed: u64,
    /// Work names.
    pub work: Vec<String>,
    /// Dispersed parameter paths (`param__` columns).
    pub params: Vec<String>,
    /// Their distributions (names).
    pub distributions: Vec<String>,
    /// Their distributions' parameters (`low`, `high`, `mean`, `sigma`,
    /// `value`), in the parameter's unit.
    #[serde(default)]
    pub distribution_parameters: Vec<BTreeMap<String, f64>>,
    /// Their SI units ([`dfacs_scenario::key_unit`]).
    #[serde(default)]
    pub param_units: Vec<String>,
    /// Metric names (`metric__` columns).
    pub metrics: Vec<String>,
    /// Their SI units.
    #[serde(default)]
    pub metric_units: Vec<String>,
    /// The band of each metric that is a band figure (RMS, maximum), Hz.
    #[serde(default)]
    pub metric_bands_hz: Vec<Option<[f64; 2]>>,
    /// The controller's scheme.
    #[serde(default)]
    pub scheme: String,
    /// Whether the thrust noise is "degraded".
    #[serde(default)]
    pub degraded: bool,
    /// Outputs with an ASD record (time-domain work), may be empty.
    pub asd_outputs: Vec<String>,
    /// Frequencies of the coarse ASD grid, Hz.
    pub asd_freq_hz: Vec<f64>,
    /// `K/M` of a shard, `None` for a whole campaign.
    pub shard: Option<String>,
}

impl Header {
    /// Whether two headers describe the same campaign (shard aside).
    pub fn same_campaign(&self, other: &Header) -> bool {
        Header {
            shard: None,
            ..self.clone()
        } == Header {
            shard: None,
            ..other.clone()
        }
    }
}

/// One realisation's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// Realisation index.
    pub index: u64,
    /// `None` when it succeeded, else why it failed.
    pub failure: Option<String>,
    /// Applied parameter values read back from the validated scenario.
    pub params: Vec<Option<f64>>,
    /// Metric values (all `None` for a failure).
    pub metrics: Vec<Option<f64>>,
    /// Coarse ASD per ASD output (empty for a failure or without time-domain work).
    pub asd: Vec<Vec<f64>>,
}

impl Record {
    /// The sanity check of a succeeded record: every metric (named by
    /// `metric_names`, in order) present and finite, every ASD value finite
    /// and non-negative. A record that fails it becomes a failure naming the
    /// first bad value, its metrics and ASDs dropped, so no `ok` row carries
    /// a number that is not a result. Failed records are left as they are.
    pub fn check_results(&mut self, metric_names: &[String]) {
        if self.failure.is_some() {
            return;
        }
        let bad_metric = self
            .metrics
            .iter()
            .zip(metric_names)
            .find(|(v, _)| !v.is_some_and(f64::is_finite))
            .map(|(v, name)| match v {
                Some(v) => format!("metric {name} is {v:e}"),
                None => format!("metric {name} is missing"),
            });
        let bad_asd = || {
            self.asd.iter().enumerate().find_map(|(k, a)| {
                a.iter()
                    .position(|v| !(v.is_finite() && *v >= 0.0))
                    .map(|bin| format!("ASD {k} bin {bin} is {:e}", a[bin]))
            })
        };
        if let Some(what) = bad_metric.or_else(bad_asd) {
            self.failure = Some(format!(
                "no finite result ({what}): the realisation's loop or noise is outside the \
                 linear model"
            ));
            self.metrics.iter_mut().for_each(|v| *v = None);
            self.asd.clear();
        }
    }
}

fn num(v: Option<f64>) -> String {
    v.map(|v| format!("{v:e}")).unwrap_or_default()
}

fn parse_num(s: &str, what: &str) -> Result<Option<f64>> {
    if s.is_empty() {
        return Ok(None);
    }
    s.parse::<f64>()
        .map(Some)
        .with_context(|| format!("{what}: `{s}` is not a number"))
}

/// A failure reason as one quoted CSV field.
fn quote(reason: &str) -> String {
    let clean: String = reason
        .chars()
        .map(|c| if c == '\n' || c == '\r' { ' ' } else { c })
        .collect();
    format!("\"{}\"", clean.replace('"', "\"\""))
}

/// The header line of `realizations.csv`.
fn csv_header(h: &Header) -> String {
    let mut s = String::from("index,status");
    for p in &h.params {
        s.push(',');
        s.push_str(&dfacs_output::column_name(&["param", p]));
    }
    for m in &h.metrics {
        s.push(',');
        s.push_str(&dfacs_output::column_name(&["metric", m]));
    }
    s.push_str(",reason\n");
    s
}

/// One row of `realizations.csv`.
pub fn csv_row(r: &Record) -> String {
    let mut s = format!(
        "{},{}",
        r.index,
        if r.failure.is_some() { "failed" } else { "ok" }
    );
    for p in &r.params {
        s.push(',');
        s.push_str(&num(*p));
    }
    for m in &r.metrics {
        s.push(',');
        s.push_str(&num(*m));
    }
    s.push(',');
    if let Some(reason) = &r.failure {
        s.push_str(&quote(reason));
    }
    s.push('\n');
    s
}

/// `realizations.csv` of `records` (sorted by index).
pub fn realizations_csv(h: &Header, records: &BTreeMap<u64, Record>) -> String {
    let mut s = csv_header(h);
    for r in records.values() {
        s.push_str(&csv_row(r));
    }
    s
}

/// Header and row of one record, as `--only` prints them.
pub fn single_row(h: &Header, r: &Record) -> String {
    csv_header(h) + &csv_row(r)
}

/// Reads the records of a campaign directory.
pub fn read_records(dir: &Path, h: &Header) -> Result<BTreeMap<u64, Record>> {
    let path = dir.join("realizations.csv");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    if lines.next() != Some(csv_header(h).trim_end()) {
        return Err(MonteCarloError::Records(format!(
            "{}: the header does not match the campaign in campaign.json",
            path.display()
        )));
    }
    let np = h.params.len();
    let nm = h.metrics.len();
    let mut out = BTreeMap::new();
    for (k, line) in lines.enumerate() {
        let what = format!("{} line {}", path.display(), k + 2);
        let fields: Vec<&str> = line.splitn(3 + np + nm, ',').collect();
        if fields.len() != 3 + np + nm {
            return Err(MonteCarloError::Records(format!(
                "{what}: expected {} fields",
                3 + np + nm
            )));
        }
        let index: u64 = fields[0]
            .parse()
            .with_context(|| format!("{what}: bad index"))?;
        let reason = fields[2 + np + nm];
        let failure = match fields[1] {
            "ok" => None,
            "failed" => Some(
                reason
                    .strip_prefix('"')
                    .and_then(|r| r.strip_suffix('"'))
                    .unwrap_or(reason)
                    .replace("\"\"", "\""),
            ),
            other => {
                return Err(MonteCarloError::Records(format!(
                    "{what}: status `{other}`: expected ok or failed"
                )))
            }
        };
        let params = fields[2..2 + np]
            .iter()
            .map(|f| parse_num(f, &what))
            .collect::<Result<_>>()?;
        let metrics = fields[2 + np..2 + np + nm]
            .iter()
            .map(|f| parse_num(f, &what))
            .collect::<Result<_>>()?;
        out.insert(
            index,
            Record {
                index,
                failure,
                params,
                metrics,
                asd: Vec::new(),
            },
        );
    }
    if !h.asd_outputs.is_empty() {
        let path = dir.join("asd_records.csv");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        for (k, line) in text.lines().skip(1).enumerate() {
            let what = format!("{} line {}", path.display(), k + 2);
            let mut fields = line.split(',');
            let index: u64 = fields
                .next()
                .unwrap_or_default()
                .parse()
                .with_context(|| format!("{what}: bad index"))?;
            let output = fields.next().unwrap_or_default();
            let values: Vec<f64> = fields
                .map(|f| parse_num(f, &what).map(|v| v.unwrap_or(f64::NAN)))
                .collect::<Result<_>>()?;
            let Some(o) = h.asd_outputs.iter().position(|n| n == output) else {
                return Err(MonteCarloError::Records(format!(
                    "{what}: output `{output}` is not in the campaign"
                )));
            };
            // The two files are renamed one after the other: a run killed
            // in between leaves ASDs of realisations not yet listed.
            let Some(r) = out.get_mut(&index) else {
                continue;
            };
            if r.asd.len() != o {
                return Err(MonteCarloError::Records(format!(
                    "{what}: ASD rows out of order"
                )));
            }
            r.asd.push(values);
        }
        // ... or realisations listed without their ASDs: run them again.
        out.retain(|_, r| r.failure.is_some() || r.asd.len() == h.asd_outputs.len());
    }
    Ok(out)
}

/// Quantile `p` (0..1) of sorted `v`, linear between closest ranks (type 7).
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let (k, frac) = (h.floor() as usize, h - h.floor());
    if k + 1 < sorted.len() && frac > 0.0 {
        sorted[k] + frac * (sorted[k + 1] - sorted[k])
    } else {
        sorted[k]
    }
}

/// Percentiles of the summary and the ASD bands.
pub const PERCENTILES: [f64; 5] = [5.0, 25.0, 50.0, 75.0, 95.0];

/// The quantiles of one metric over the recorded realisations (finite
/// values only; no quantiles when there are none).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricQuantiles {
    /// SI unit of the metric (and of its quantiles).
    pub unit: String,
    /// The band of a band figure (RMS, maximum), Hz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub band_hz: Option<[f64; 2]>,
    /// Finite values recorded.
    pub count: usize,
    /// 5th percentile (type 7).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p5: Option<f64>,
    /// 25th percentile.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p25: Option<f64>,
    /// Median.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p50: Option<f64>,
    /// 75th percentile.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p75: Option<f64>,
    /// 95th percentile.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p95: Option<f64>,
    /// Smallest value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Largest value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
}

/// The campaign's scenario in its summary.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct CampaignScenario {
    /// The scenario's name.
    pub name: String,
    /// Its hash.
    pub hash: String,
}

/// One dispersed parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DispersionRecord {
    /// Its key path.
    pub path: String,
    /// Its SI unit.
    pub unit: String,
    /// Its distribution's name.
    pub distribution: String,
    /// The distribution's parameters, in `unit`.
    pub parameters: BTreeMap<String, f64>,
}

/// A campaign's `summary.json`: counts and per-metric quantiles.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CampaignSummary {
    /// The scenario.
    pub scenario: CampaignScenario,
    /// Campaign seed.
    pub seed: u64,
    /// Realisations of the whole campaign.
    pub n_realizations: u64,
    /// Realisations recorded here.
    pub recorded: usize,
    /// Recorded realisations that failed.
    pub failed: usize,
    /// Fewer recorded than the campaign has.
    pub partial: bool,
    /// The works.
    pub work: Vec<String>,
    /// The controller's scheme.
    pub scheme: String,
    /// Whether the thrust noise is "degraded".
    pub degraded: bool,
    /// The dispersed parameters.
    pub dispersions: Vec<DispersionRecord>,
    /// Metric name to its quantiles ([`CampaignSummary::metric`]).
    pub metrics: BTreeMap<String, MetricQuantiles>,
}

impl CampaignSummary {
    /// The quantiles of `metric`, if the campaign has it.
    pub fn metric(&self, metric: crate::Metric) -> Option<&MetricQuantiles> {
        self.metrics.get(&metric.label())
    }
}

/// The file of the checksums of the files read back.
pub const CHECKSUMS: &str = "checksums.json";

/// The size and CRC-32 (IEEE) of one file's bytes.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Checksum {
    /// Its length in bytes.
    pub bytes: u64,
    /// Its CRC-32, eight hexadecimal digits.
    pub crc32: String,
}

impl Checksum {
    /// The checksum of `bytes`.
    pub fn of(bytes: &[u8]) -> Checksum {
        Checksum {
            bytes: bytes.len() as u64,
            crc32: format!("{:08x}", crc32fast::hash(bytes)),
        }
    }
}

/// `checksums.json`: for each file read back, the checksums its contents
/// may have. One, except while a checkpoint is written: the files are
/// renamed into place one after the other, so the list names the old and
/// the new contents until every file is new, and a run killed in between
/// still resumes.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Checksums {
    /// What the checksums are.
    pub algorithm: String,
    /// File name to the checksums its contents may have.
    pub files: BTreeMap<String, Vec<Checksum>>,
}

/// The files a checksum list may name: those merge and `--resume` read.
const CHECKED: [&str; 4] = [
    "campaign.json",
    "scenario.toml",
    "realizations.csv",
    "asd_records.csv",
];

const ALGORITHM: &str = "CRC-32 (IEEE 802.3) and length of each file's bytes";

fn read_checksums(dir: &Path) -> Result<Checksums> {
    let path = dir.join(CHECKSUMS);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "cannot read {}: without it the folder's records cannot be verified (a campaign \
             folder written by an earlier dfacs has none: run that campaign again with this one)",
            path.display()
        )
    })?;
    serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: not a checksum list (the file is damaged)",
            path.display()
        )
    })
}

/// Checks every file `checksums.json` lists against its size and CRC-32,
/// before merge or `--resume` reads a record: a file that changed after
/// dfacs wrote it (a disk or copy fault, an edit) is refused, naming it.
pub fn verify(dir: &Path) -> Result<()> {
    let sums = read_checksums(dir)?;
    let path = dir.join(CHECKSUMS);
    for name in ["campaign.json", "scenario.toml", "realizations.csv"] {
        if !sums.files.contains_key(name) {
            return Err(MonteCarloError::Records(format!(
                "{}: does not list {name} (the file is damaged)",
                path.display()
            )));
        }
    }
    if let Some(other) = sums.files.keys().find(|n| !CHECKED.contains(&n.as_str())) {
        return Err(MonteCarloError::Records(format!(
            "{}: lists `{other}`: expected only {} (the file is damaged)",
            path.display(),
            CHECKED.join(", ")
        )));
    }
    for (name, expected) in &sums.files {
        let path = dir.join(name);
        let bytes = std::fs::read(&path)
            .with_context(|| format!("cannot read {}, which {CHECKSUMS} lists", path.display()))?;
        let got = Checksum::of(&bytes);
        if expected.contains(&got) {
            continue;
        }
        let want = expected
            .iter()
            .map(|c| format!("{} bytes with CRC-32 {}", c.bytes, c.crc32))
            .collect::<Vec<_>>()
            .join(" or ");
        let size = if expected.iter().any(|c| c.bytes == got.bytes) {
            "the same size".to_string()
        } else {
            format!("{} bytes", got.bytes)
        };
        return Err(MonteCarloError::Records(format!(
            "{}: damaged: {size} with CRC-32 {}, but {CHECKSUMS} records {want}: the file \
             changed after dfacs wrote it (a disk or copy fault, or an edit); restore it, or \
             run the campaign again into a new folder",
            path.display(),
            got.crc32
        )));
    }
    Ok(())
}

/// Writes `files` (name and bytes) with their checksums: first the list
/// of old and new checksums, then the files, then the list of the new
/// ones alone, so at every instant each file matches a listed checksum.
fn write_checked(dir: &Path, files: &[(&str, &[u8])]) -> Result<()> {
    let new: BTreeMap<String, Vec<Checksum>> = files
        .iter()
        .map(|(name, bytes)| (name.to_string(), vec![Checksum::of(bytes)]))
        .collect();
    let old = read_checksums(dir).map(|c| c.files).unwrap_or_default();
    let both: BTreeMap<String, Vec<Checksum>> = new
        .iter()
        .map(|(name, sums)| {
            let mut sums = sums.clone();
            for c in old.get(name).into_iter().flatten() {
                if !sums.contains(c) {
                    sums.push(c.clone());
                }
            }
            (name.clone(), sums)
        })
        .collect();
    let write_list = |files: BTreeMap<String, Vec<Checksum>>| -> Result<()> {
        let sums = Checksums {
            algorithm: ALGORITHM.into(),
            files,
        };
        write_whole(
            &dir.join(CHECKSUMS),
            (serde_json::to_string_pretty(&sums)? + "\n").as_bytes(),
        )?;
        Ok(())
    };
    // Written even when nothing is old, so every file written after it is
    // listed: a folder killed before its list is always readable or
    // visibly incomplete (a listed file missing).
    write_list(both)?;
    for (name, bytes) in files {
        write_whole(&dir.join(name), bytes)?;
    }
    write_list(new)
}

/// The text of `asd_records.csv`: every realisation's coarse ASDs.
fn asd_records_csv(h: &Header, records: &BTreeMap<u64, Record>) -> String {
    let mut rec = String::from("index,output");
    for f in &h.asd_freq_hz {
        rec.push_str(&format!(",{f:e}"));
    }
    rec.push('\n');
    for r in records.values() {
        for (o, asd) in r.asd.iter().enumerate() {
            rec.push_str(&format!("{},{}", r.index, h.asd_outputs[o]));
            for v in asd {
                rec.push_str(&format!(",{v:e}"));
            }
            rec.push('\n');
        }
    }
    rec
}

/// The finite values of metric `m` over `records`, sorted.
fn sorted_values(records: &BTreeMap<u64, Record>, m: usize) -> Vec<f64> {
    let mut v: Vec<f64> = records
        .values()
        .filter_map(|r| r.metrics[m])
        .filter(|v| v.is_finite())
        .collect();
    v.sort_by(f64::total_cmp);
    v
}

/// The summary of a campaign's `records` (what its `summary.json` holds):
/// counts and, per metric, its unit, band and quantiles. Writes nothing.
pub fn summarize(h: &Header, records: &BTreeMap<u64, Record>) -> CampaignSummary {
    let failed = records.values().filter(|r| r.failure.is_some()).count();
    let complete = records.len() as u64 == h.n_realizations;
    let mut metrics = BTreeMap::new();
    for (m, name) in h.metrics.iter().enumerate() {
        let v = sorted_values(records, m);
        let q = |p: f64| (!v.is_empty()).then(|| quantile(&v, p / 100.0));
        let [p5, p25, p50, p75, p95] = PERCENTILES.map(q);
        metrics.insert(
            name.clone(),
            MetricQuantiles {
                unit: h.metric_units.get(m).cloned().unwrap_or_default(),
                band_hz: h.metric_bands_hz.get(m).copied().flatten(),
                count: v.len(),
                p5,
                p25,
                p50,
                p75,
                p95,
                min: v.first().copied(),
                max: v.last().copied(),
            },
        );
    }
    let summary = CampaignSummary {
        scenario: CampaignScenario {
            name: h.scenario_name.clone(),
            hash: h.scenario_hash.clone(),
        },
        seed: h.seed,
        n_realizations: h.n_realizations,
        recorded: records.len(),
        failed,
        partial: !complete,
        work: h.work.clone(),
        scheme: h.scheme.clone(),
        degraded: h.degraded,
        dispersions: (0..h.params.len())
            .map(|k| DispersionRecord {
                path: h.params[k].clone(),
                unit: h.param_units.get(k).cloned().unwrap_or_default(),
                distribution: h.distributions[k].clone(),
                parameters: h
                    .distribution_parameters
                    .get(k)
                    .cloned()
                    .unwrap_or_default(),
            })
            .collect(),
        metrics,
    };
    summary
}

/// Writes every output file of a campaign directory from its header, its
/// scenario's text and its records, `marks` drawn on the histograms;
/// returns the summary.
pub fn write_outputs(
    dir: &Path,
    h: &Header,
    scenario_text: &[u8],
    records: &BTreeMap<u64, Record>,
    marks: &[crate::HistogramMark],
) -> Result<CampaignSummary> {
    let header = serde_json::to_string_pretty(h)? + "\n";
    let rows = realizations_csv(h, records);
    let asd = (!h.asd_outputs.is_empty()).then(|| asd_records_csv(h, records));
    let mut files: Vec<(&str, &[u8])> = vec![
        ("scenario.toml", scenario_text),
        ("campaign.json", header.as_bytes()),
        ("realizations.csv", rows.as_bytes()),
    ];
    if let Some(asd) = &asd {
        files.push(("asd_records.csv", asd.as_bytes()));
    }
    write_checked(dir, &files)?;
    let summary = summarize(h, records);
    for (m, name) in h.metrics.iter().enumerate() {
        let unit = h.metric_units.get(m).map_or("", String::as_str);
        let metric = crate::Metric::from_label(name);
        let what = metric.map_or(name.clone(), |m| m.describe());
        // Fractions the reports quote in % are drawn in %.
        let percent = metric.is_some_and(crate::Metric::in_percent);
        let scale = if percent { 100.0 } else { 1.0 };
        let v: Vec<f64> = sorted_values(records, m)
            .into_iter()
            .map(|x| x * scale)
            .collect();
        let marked: Vec<(&str, f64)> = marks
            .iter()
            .filter(|k| Some(k.metric) == metric)
            .map(|k| (k.label.as_str(), k.value * scale))
            .collect();
        let x_label = if percent {
            format!("{name} (%)")
        } else if unit.is_empty() || unit == "1" {
            name.clone()
        } else {
            format!("{name} ({unit})")
        };
        histogram(
            &dir.join(format!("hist_{}.svg", file_safe(name))),
            &format!("{what}, {} realisations", v.len()),
            &x_label,
            &v,
            &marked,
        )?;
    }
    write_whole(
        &dir.join("summary.json"),
        &dfacs_experiments::summary_json(&summary)?,
    )?;
    if h.asd_outputs.is_empty() {
        return Ok(summary);
    }
    // The bands of the per-realisation ASDs (written above, so shards merge
    // exactly).
    let mut bands_csv = String::from("freq_hz");
    for o in &h.asd_outputs {
        for p in PERCENTILES {
            bands_csv.push(',');
            bands_csv.push_str(&dfacs_output::column_name(&[o, &format!("p{p}")]));
        }
    }
    bands_csv.push('\n');
    let mut bands: Vec<Vec<Vec<f64>>> = Vec::new();
    for o in 0..h.asd_outputs.len() {
        let spectra: Vec<&[f64]> = records
            .values()
            .filter(|r| r.asd.len() > o)
            .map(|r| r.asd[o].as_slice())
            .collect();
        if spectra.is_empty() {
            bands.push(vec![vec![f64::NAN; h.asd_freq_hz.len()]; PERCENTILES.len()]);
            continue;
        }
        bands.push(
            PERCENTILES
                .iter()
                .map(|&p| dfacs_noise::percentile_band(&spectra, p))
                .collect::<Result<_, _>>()?,
        );
    }
    for (k, f) in h.asd_freq_hz.iter().enumerate() {
        bands_csv.push_str(&format!("{f:e}"));
        for b in &bands {
            for p in b {
                bands_csv.push_str(&format!(",{:e}", p[k]));
            }
        }
        bands_csv.push('\n');
    }
    write_whole(&dir.join("asd_bands.csv"), bands_csv.as_bytes())?;
    for (o, b) in h.asd_outputs.iter().zip(&bands) {
        let labels: Vec<String> = PERCENTILES.iter().map(|p| format!("{p} %")).collect();
        let traces: Vec<Trace> = labels
            .iter()
            .zip(b)
            .map(|(label, y)| Trace {
                label,
                x: &h.asd_freq_hz,
                y,
            })
            .collect();
        if b[2].iter().any(|v| v.is_finite() && *v > 0.0) {
            asd_plot(
                &dir.join(format!("asd_bands_{}.svg", file_safe(o))),
                &format!("{o}: ASD percentiles over realisations"),
                &match asd_unit(o) {
                    Some(unit) => format!("ASD of {o} [{unit}/sqrt(Hz)]"),
                    None => format!("ASD of {o}"),
                },
                &traces,
            )?;
        }
    }
    Ok(summary)
}

/// The unit of a recorded spectrum's quantity: a closed-loop output's, or
/// m/s^2 for the estimator work's acceleration spectra.
fn asd_unit(name: &str) -> Option<&'static str> {
    dfacs_dynamics::output_unit(name).or_else(|| {
        dfacs_experiments::estimator_run::CAMPAIGN_SPECTRA
            .contains(&name)
            .then_some("m/s^2")
    })
}

fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> Header {
        Header {
            scenario_name: "checks".into(),
            scenario_hash: "fnv1a64:0".into(),
            n_realizations: 2,
            seed: 1,
            work: vec!["budget_rms".into()],
            params: vec![],
            distributions: vec![],
            distribution_parameters: vec![],
            param_units: vec![],
            metrics: vec!["rms".into()],
            metric_units: vec!["m".into()],
            metric_bands_hz: vec![Some([0.1, 1.0])],
            scheme: "simple".into(),
            degraded: false,
            asd_outputs: vec![],
            asd_freq_hz: vec![],
            shard: None,
        }
    }

    fn record(index: u64, rms: f64) -> (u64, Record) {
        let r = Record {
            index,
            failure: None,
            params: vec![],
            metrics: vec![Some(rms)],
            asd: vec![],
        };
        (index, r)
    }

    #[test]
    fn every_recorded_spectrum_has_a_unit() {
        assert_eq!(asd_unit("tm1_x"), Some("m"));
        assert_eq!(asd_unit("F_y1"), Some("N"));
        for name in dfacs_experiments::estimator_run::CAMPAIGN_SPECTRA {
            assert_eq!(asd_unit(name), Some("m/s^2"), "{name}");
        }
    }

    #[test]
    fn a_changed_record_is_refused_and_a_checkpoint_between_renames_is_not() {
        let dir = std::env::temp_dir().join(format!("dfacs-checksums-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let h = header();
        let first: BTreeMap<u64, Record> = [record(0, 1.25e-9)].into();
        write_outputs(&dir, &h, b"# scenario\n", &first, &[]).unwrap();
        verify(&dir).unwrap();
        let old_rows = std::fs::read(dir.join("realizations.csv")).unwrap();
        let old_sums = read_checksums(&dir).unwrap();
        let both: BTreeMap<u64, Record> = [record(0, 1.25e-9), record(1, 2.5e-9)].into();
        write_outputs(&dir, &h, b"# scenario\n", &both, &[]).unwrap();
        let sums = read_checksums(&dir).unwrap();
        assert!(sums.files.values().all(|c| c.len() == 1), "{sums:?}");
        assert_eq!(
            sums.files.keys().collect::<Vec<_>>(),
            ["campaign.json", "realizations.csv", "scenario.toml"]
        );
        verify(&dir).unwrap();

        // One digit changed: same size, refused naming the file.
        let rows = std::fs::read_to_string(dir.join("realizations.csv")).unwrap();
        std::fs::write(
            dir.join("realizations.csv"),
            rows.replace("2.5e-9", "2.6e-9"),
        )
        .unwrap();
        let e = dfacs_experiments::full_message(&verify(&dir).unwrap_err());
        assert!(
            e.contains("realizations.csv: damaged: the same size") && e.contains(CHECKSUMS),
            "{e}"
        );
        // The old contents are no longer a valid state...
        std::fs::write(dir.join("realizations.csv"), &old_rows).unwrap();
        let e = dfacs_experiments::full_message(&verify(&dir).unwrap_err());
        assert!(
            e.contains("realizations.csv: damaged") && e.contains(" bytes with CRC"),
            "{e}"
        );
        // ... but are while the list names both, as between the renames of
        // a checkpoint that a kill interrupts.
        let mut window = sums.clone();
        for (name, c) in &old_sums.files {
            window
                .files
                .get_mut(name)
                .unwrap()
                .extend(c.iter().cloned());
        }
        std::fs::write(dir.join(CHECKSUMS), serde_json::to_string(&window).unwrap()).unwrap();
        verify(&dir).unwrap();
        std::fs::write(dir.join("realizations.csv"), rows).unwrap();
        verify(&dir).unwrap();
        // A folder without the list cannot be verified: refused.
        std::fs::remove_file(dir.join(CHECKSUMS)).unwrap();
        let e = dfacs_experiments::full_message(&verify(&dir).unwrap_err());
        assert!(e.contains("cannot read") && e.contains(CHECKSUMS), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
