//! `dfacs montecarlo` and `dfacs merge`: Monte Carlo campaigns over a
//! scenario's `[montecarlo]` dispersions (see the Monte Carlo section of GUIDE.md).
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
//! Time-domain work runs `batch` realisations at a time; the
//! realisations of a batch with identical closed loops step together in one
//! [`dfacs_dynamics::Stepper`] (each with its own noise drive), the others
//! alone. A realisation's bits do not depend on its batch (the
//! stepper's lanes never interact). Spectra are streamed (Welch segment by segment): memory per
//! realisation in flight is a few segments per output. Records (a few
//! numbers per realisation plus its coarse ASDs) are kept until the end.
//!
//! Shards: `--shard K/M` runs the indices `i` with `i % M == K`. Ctrl-C or
//! SIGTERM (or the hidden test flag `--stop-after K`) lets the realisations
//! in flight finish, then writes the files marked partial; the files are
//! also rewritten every `--checkpoint-s` (hidden, 60 s) while running.
//! `--resume DIR` runs the indices of DIR's shard not yet recorded there.

pub mod log;
pub mod records;
pub mod work;

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use dfacs_dynamics::ClosedLoop;
use dfacs_geometry::SchemeKind;
use dfacs_noise::{standard_normal, stream_rng};
use dfacs_scenario::montecarlo::{read_back, Campaign};
use dfacs_scenario::Scenario;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rand::Rng;
use rayon::prelude::*;

use records::{Header, Record};
use work::{Domain, TimeSettings, Work};

/// Arguments of `dfacs montecarlo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario file with a `[montecarlo]` section (default: the resumed directory's copy).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Number of realisations of the whole campaign.
    #[arg(long, value_name = "N")]
    pub realizations: Option<u64>,
    /// Run only the indices i with i % M == K.
    #[arg(long, value_name = "K/M", value_parser = parse_shard)]
    pub shard: Option<(u64, u64)>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run realisation I alone and print its CSV row (and write --out if given).
    #[arg(long, value_name = "I")]
    pub only: Option<u64>,
    /// Continue the campaign recorded in DIR (written back to DIR).
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// Campaign seed (default: the scenario's montecarlo.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Comma-separated realisations to log as `realization-<i>.mcap` (time-domain work).
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    pub log_realizations: Vec<u64>,
    /// Rate of the MCAP logs.
    #[arg(long, default_value_t = 1.0, value_name = "HZ")]
    pub log_rate_hz: f64,
    /// Seconds between checkpoints of the files while running.
    #[arg(long, hide = true, default_value_t = 60.0, value_name = "S")]
    pub checkpoint_s: f64,
    /// Testing: behave as if interrupted once this many realisations are done.
    #[arg(long, hide = true, value_name = "K")]
    pub stop_after: Option<usize>,
}

/// Arguments of `dfacs merge`.
#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Shard directories written by `dfacs montecarlo --shard`.
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

fn parse_shard(s: &str) -> Result<(u64, u64), String> {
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
}

impl Plan {
    fn new(base: Scenario, seed: Option<u64>, n: u64, shard: Option<(u64, u64)>) -> Result<Plan> {
        let Some(mut campaign) = base.montecarlo.clone() else {
            bail!(
                "{}: no [montecarlo] section: expected a campaign (see the Monte Carlo section of GUIDE.md)",
                base.source
            );
        };
        if let Some(s) = seed {
            campaign.seed = s;
        }
        let fail = |key: String, message: String| -> anyhow::Error {
            anyhow::anyhow!("{}: {key}: {message}", base.source)
        };
        let mut works = Vec::new();
        for (k, name) in campaign.work.iter().enumerate() {
            match Work::parse(name) {
                Some(w) if !works.contains(&w) => works.push(w),
                Some(_) => {
                    return Err(fail(
                        format!("montecarlo.work[{k}] = \"{name}\""),
                        "listed twice".into(),
                    ))
                }
                None => {
                    return Err(fail(
                        format!("montecarlo.work[{k}] = \"{name}\""),
                        format!("expected one of {}", Work::NAMES.join(", ")),
                    ))
                }
            }
        }
        let kind: SchemeKind = campaign.scheme.parse().map_err(anyhow::Error::msg)?;
        let needs_outputs = works.iter().any(|w| {
            !matches!(
                w,
                Work::IsolationResidual | Work::Crosstalk | Work::Estimator
            )
        });
        if needs_outputs && campaign.outputs.is_empty() {
            return Err(fail(
                "montecarlo.outputs".into(),
                "empty: expected the closed-loop outputs of the band-RMS work".into(),
            ));
        }
        // Output names against the nominal loop (assembled without the
        // stability check: the names do not depend on the values).
        let scheme = dfacs_geometry::Scheme::build(kind, &base.geometry);
        let cl = ClosedLoop::assemble(&base, &scheme, &base.geometry)?;
        for (k, o) in campaign.outputs.iter().enumerate() {
            if cl.output(o).is_err() {
                return Err(fail(
                    format!("montecarlo.outputs[{k}] = \"{o}\""),
                    "unknown output: expected a closed-loop output (see `dfacs model`), \
                     e.g. tm1_x, F_y1, sc_Phi"
                        .into(),
                ));
            }
        }
        if works.contains(&Work::Estimator) {
            let f = base.experiments.estimator_freq_hz;
            if campaign.duration_s * f < 4.0 {
                return Err(fail(
                    "montecarlo.duration_s".into(),
                    format!(
                        "{} s: the estimator work needs at least four periods of the \
                         {f} Hz injection (experiments.estimator.freq_hz): {} s",
                        campaign.duration_s,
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
                "more than one time-domain work: expected at most one of noise_rms, \
                 force_injection, torque_injection, guidance, estimator"
                    .into(),
            ));
        }
        let time = time_works
            .first()
            .map(|&w| TimeSettings::new(&campaign, w, &base));
        let header = Header {
            scenario_name: base.name.clone(),
            scenario_hash: crate::experiments::scenario_hash(&base.text),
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
            metrics: works
                .iter()
                .flat_map(|w| w.metric_names(&campaign))
                .collect(),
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
                Some(k) => format!("invalid scenario: {k}: {}", e.message),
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
                        record.failure = Some(format!("{e:#}"));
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
        // Group identical loops; each group steps together.
        let mut used = vec![false; pending.len()];
        let offset: usize = self
            .works
            .iter()
            .take_while(|w| w.domain() != Domain::Time)
            .map(|w| w.metric_names(&self.campaign).len())
            .sum();
        for a in 0..pending.len() {
            if used[a] {
                continue;
            }
            let cl = &pending[a].2;
            let group: Vec<usize> = (a..pending.len())
                .filter(|&b| {
                    let o = &pending[b].2;
                    !used[b] && o.a == cl.a && o.b == cl.b && o.c == cl.c && o.d == cl.d
                })
                .collect();
            for &b in &group {
                used[b] = true;
            }
            let members: Vec<(u64, &Scenario)> = group
                .iter()
                .map(|&b| (records[pending[b].0].index, &pending[b].1))
                .collect();
            match work::run_time_domain(time, cl, &members, &self.cache) {
                Ok(results) => {
                    for (&b, res) in group.iter().zip(results) {
                        let r = &mut records[pending[b].0];
                        for (slot, v) in r.metrics[offset..offset + res.rms.len()]
                            .iter_mut()
                            .zip(&res.rms)
                        {
                            *slot = Some(*v);
                        }
                        r.asd = res.asd;
                    }
                }
                Err(e) => {
                    for &b in &group {
                        let r = &mut records[pending[b].0];
                        r.failure = Some(format!("time-domain run: {e:#}"));
                        r.metrics.iter_mut().for_each(|v| *v = None);
                    }
                }
            }
        }
        records
    }
}

fn load_header(dir: &Path) -> Result<Header> {
    let path = dir.join("campaign.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{}: not a campaign header", path.display()))
}

/// Runs `dfacs montecarlo`.
pub fn run(args: &Args) -> Result<()> {
    let mut existing = BTreeMap::new();
    let (scenario, out, n, shard, seed) = if let Some(dir) = &args.resume {
        let header = load_header(dir)?;
        let path = args
            .scenario
            .clone()
            .unwrap_or_else(|| dir.join("scenario.toml"));
        let scenario = Scenario::load(&path)?;
        if crate::experiments::scenario_hash(&scenario.text) != header.scenario_hash {
            bail!(
                "--resume {}: {} is not the scenario of this campaign",
                dir.display(),
                path.display()
            );
        }
        if args
            .realizations
            .is_some_and(|n| n != header.n_realizations)
        {
            bail!(
                "--resume {}: the campaign has {} realisations",
                dir.display(),
                header.n_realizations
            );
        }
        let shard = header
            .shard
            .as_deref()
            .map(parse_shard)
            .transpose()
            .map_err(anyhow::Error::msg)?;
        if args.shard.is_some() && args.shard != shard {
            bail!(
                "--resume {}: --shard differs from the campaign's",
                dir.display()
            );
        }
        let out = args.out.clone().unwrap_or_else(|| dir.clone());
        let seed = args.seed.unwrap_or(header.seed);
        let plan_check = Plan::new(scenario.clone(), Some(seed), header.n_realizations, shard)?;
        if !plan_check.header.same_campaign(&header) {
            bail!(
                "--resume {}: the campaign differs from the recorded one",
                dir.display()
            );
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
        let Some(path) = &args.scenario else {
            bail!("--scenario FILE: expected a scenario with a [montecarlo] section");
        };
        let scenario = Scenario::load(path)?;
        let Some(n) = args.realizations else {
            bail!("--realizations N: expected the number of realisations");
        };
        if args.out.is_none() && args.only.is_none() {
            bail!("--out DIR: expected an output directory");
        }
        (scenario, args.out.clone(), n, args.shard, args.seed)
    };
    if n == 0 {
        bail!("--realizations 0: expected at least one realisation");
    }
    let plan = Plan::new(scenario, seed, n, shard)?;
    if let Some(dir) = &out {
        crate::experiments::prepare_out_dir(dir)?;
    }
    if !args.log_realizations.is_empty() {
        if plan.time.is_none() {
            bail!("--log-realizations: the campaign has no time-domain work (noise_rms) to log");
        }
        if !(args.log_rate_hz.is_finite() && args.log_rate_hz > 0.0) {
            bail!(
                "--log-rate-hz {}: expected a positive rate",
                args.log_rate_hz
            );
        }
        if out.is_none() {
            bail!("--log-realizations: expected --out DIR for the logs");
        }
    }

    if let Some(i) = args.only {
        if i >= n {
            bail!("--only {i}: expected an index below {n}");
        }
        let record = plan.run_unit(&[i]).remove(0);
        print!("{}", records::single_row(&plan.header, &record));
        if let Some(dir) = &out {
            let mut one = BTreeMap::new();
            one.insert(i, record);
            write_dir(dir, &plan, &one)?;
            write_logs(dir, &plan, args, &[i], &one)?;
        }
        return Ok(());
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
    let bar = ProgressBar::with_draw_target(
        Some(todo.len() as u64),
        if args.quiet || !std::io::stderr().is_terminal() {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        },
    );
    bar.set_style(
        ProgressStyle::with_template("montecarlo [{bar:40}] {pos}/{len} {per_sec} eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let flag = crate::experiments::interrupted();
    let done = AtomicUsize::new(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let dir = out.expect("an output directory outside --only");
    // Records so far; written out every --checkpoint-s so a killed run
    // (SIGKILL, a node lost) resumes from there.
    let state = Mutex::new((existing, Instant::now()));
    let checkpoint_error: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    pool.install(|| {
        units.par_iter().for_each(|u| {
            if flag.load(Ordering::SeqCst) {
                return;
            }
            let recs = plan.run_unit(u);
            let total = done.fetch_add(recs.len(), Ordering::SeqCst) + recs.len();
            bar.inc(recs.len() as u64);
            if args.stop_after.is_some_and(|k| total >= k) {
                flag.store(true, Ordering::SeqCst);
            }
            let mut guard = state.lock().expect("records lock");
            let (all, last) = &mut *guard;
            for r in recs {
                all.insert(r.index, r);
            }
            if last.elapsed().as_secs_f64() > args.checkpoint_s {
                if let Err(e) = write_dir(&dir, &plan, all) {
                    checkpoint_error
                        .lock()
                        .expect("error lock")
                        .get_or_insert(e);
                }
                *last = Instant::now();
            }
        })
    });
    bar.finish_and_clear();
    if let Some(e) = checkpoint_error.into_inner().expect("error lock") {
        return Err(e.context("writing a checkpoint"));
    }
    let all = state.into_inner().expect("records lock").0;
    write_dir(&dir, &plan, &all)?;
    write_logs(&dir, &plan, args, &todo, &all)?;
    let expected = match shard {
        None => n,
        Some((k, m)) => (0..n).filter(|i| i % m == k).count() as u64,
    };
    if (all.len() as u64) < expected {
        // Files are complete and marked partial; the exit status says so.
        bail!(
            "interrupted: {} of {expected} realisations recorded in {} (partial); \
             continue with --resume {}",
            all.len(),
            dir.display(),
            dir.display()
        );
    }
    Ok(())
}

/// MCAP logs of the `--log-realizations` among `ran` that succeeded.
fn write_logs(
    dir: &Path,
    plan: &Plan,
    args: &Args,
    ran: &[u64],
    recorded: &BTreeMap<u64, Record>,
) -> Result<()> {
    let Some(time) = &plan.time else {
        return Ok(());
    };
    for &i in &args.log_realizations {
        let succeeded = recorded.get(&i).is_some_and(|r| r.failure.is_none());
        if !succeeded
            || !ran.contains(&i)
            || crate::experiments::interrupted().load(Ordering::SeqCst)
        {
            continue;
        }
        if let (record, Some((scenario, cl))) = plan.prepare(i) {
            if record.failure.is_none() {
                log::write_log(dir, i, &scenario, &cl, time, &plan.cache, args.log_rate_hz)?;
            }
        }
    }
    Ok(())
}

fn write_dir(dir: &Path, plan: &Plan, records: &BTreeMap<u64, Record>) -> Result<()> {
    crate::noise::write_whole(&dir.join("scenario.toml"), plan.base.text.as_bytes())?;
    records::write_outputs(dir, &plan.header, records)
}

/// Runs `dfacs merge`.
pub fn merge(args: &MergeArgs) -> Result<()> {
    let mut header: Option<Header> = None;
    let mut scenario_text: Option<Vec<u8>> = None;
    let mut all: BTreeMap<u64, Record> = BTreeMap::new();
    for dir in &args.dirs {
        let h = load_header(dir)?;
        if let Some(first) = &header {
            if !first.same_campaign(&h) {
                bail!(
                    "{}: not the same campaign as {}",
                    dir.display(),
                    args.dirs[0].display()
                );
            }
        }
        let text = std::fs::read(dir.join("scenario.toml"))
            .with_context(|| format!("cannot read {}", dir.join("scenario.toml").display()))?;
        for (index, r) in records::read_records(dir, &h)? {
            if let Some(old) = all.get(&index) {
                if *old != r {
                    bail!(
                        "{}: realisation {index} differs from another shard's",
                        dir.display()
                    );
                }
            }
            all.insert(index, r);
        }
        scenario_text.get_or_insert(text);
        header.get_or_insert(h);
    }
    let mut header = header.expect("at least one directory");
    header.shard = None;
    crate::experiments::prepare_out_dir(&args.out)?;
    crate::noise::write_whole(
        &args.out.join("scenario.toml"),
        &scenario_text.expect("at least one directory"),
    )?;
    records::write_outputs(&args.out, &header, &all)?;
    if (all.len() as u64) < header.n_realizations {
        eprintln!(
            "merged {} of {} realisations (partial)",
            all.len(),
            header.n_realizations
        );
    }
    Ok(())
}
