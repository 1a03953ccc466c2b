//! The flag walk: every flag of every subcommand's `--help` does something.
//!
//! Each subcommand has a cheap base run (short durations, few points, one
//! scheme). Each flag its `--help` lists is then set to a valid value other
//! than its default and the run compared with the base run: it must succeed
//! and its files (the `--out` folder, recursively, or the `--out` file) or
//! stdout must differ. (Flags that refuse values are the flag fuzz's, in
//! tests/cli.rs.) Flags whose effect is not on
//! the files are checked for what they do: `--threads` must give the same
//! bytes (results do not depend on the thread count), `--quiet` silence
//! stderr, `--overwrite` let a run write into a folder holding another
//! experiment's results, which it refuses without it, and `--resume` finish
//! an interrupted campaign. A flag the walk does not know fails it until it
//! is given an effect here, so a new flag is walked as soon as it exists.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::{subcommands, Cleanup};

const DFACS: &str = env!("CARGO_BIN_EXE_dfacs");

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[String]) -> Output {
    Command::new(DFACS).args(args).output().expect("dfacs runs")
}

fn ok(args: &[String]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "dfacs {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|a| a.to_string()).collect()
}

/// What a flag must do.
#[derive(Clone, Debug)]
enum Effect {
    /// Set to `value` (`""` for a switch), with `with` added to both runs,
    /// the files or stdout differ from the base run's.
    Output { value: String, with: Vec<String> },
    /// Set to `value`, the files and stdout are the same bytes.
    Same(String),
    /// stderr is empty where the base run's is not.
    Quiet,
    /// Refused into a folder of another experiment without it, written with.
    Overwrite,
    /// Finishes a campaign that was interrupted.
    Resume,
    /// Given in every base run (where the files go).
    Base,
    /// Checked by another test, named here.
    Elsewhere(&'static str),
}

fn output(value: &str) -> Effect {
    Effect::Output {
        value: value.into(),
        with: vec![],
    }
}

/// The campaign of the walk: one time-domain work, short, a dispersed
/// thrust floor, one realisation per batch (so `--stop-after 1` stops a
/// two-realisation campaign half-way; `seed` tells two campaigns apart).
fn campaign(dir: &Path, name: &str, seed: u64) -> PathBuf {
    let text = format!(
        "{}\n[montecarlo]\nseed = {seed}\nwork = [\"noise_rms\"]\noutputs = [\"tm1_x\"]\n\
         band_hz = [0.05, 1.0]\nduration_s = 200.0\nsettle_s = 20.0\nsegment_len = 256\n\
         batch = 1\n\n\
         [[montecarlo.dispersion]]\npath = \"noise.thrust.force_floor_n_per_sqrt_hz[0]\"\n\
         distribution = \"log_uniform\"\nlow = 1.0e-7\nhigh = 4.0e-7\n",
        dfacs_scenario::NOMINAL_TOML
    );
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// What the walk needs made first: a log for `asd`, shards for `merge`.
struct Setup {
    /// The nominal scenario with another X thrust floor (`noise --scenario`).
    thrust: PathBuf,
    campaign: PathBuf,
    other_campaign: PathBuf,
    log: PathBuf,
    shards: [PathBuf; 2],
}

fn setup(dir: &Path) -> Setup {
    std::fs::create_dir_all(dir).unwrap();
    let campaign_file = campaign(dir, "campaign.toml", 1);
    let other_campaign = campaign(dir, "other.toml", 2);
    let thrust = dir.join("thrust.toml");
    let floors = "force_floor_n_per_sqrt_hz = [2.2e-7,";
    assert!(dfacs_scenario::NOMINAL_TOML.contains(floors));
    std::fs::write(
        &thrust,
        dfacs_scenario::NOMINAL_TOML.replace(floors, "force_floor_n_per_sqrt_hz = [4.4e-7,"),
    )
    .unwrap();
    let log_dir = dir.join("log");
    ok(&strings(&[
        "force-injection",
        "--out",
        log_dir.to_str().unwrap(),
        "--schemes",
        "simple",
        "--duration-s",
        "2000",
        "--quiet",
    ]));
    let shards = [0, 1].map(|k| {
        let d = dir.join(format!("shard{k}"));
        ok(&strings(&[
            "montecarlo",
            "--scenario",
            campaign_file.to_str().unwrap(),
            "--realizations",
            "4",
            "--shard",
            &format!("{k}/2"),
            "--out",
            d.to_str().unwrap(),
            "--quiet",
        ]));
        d
    });
    Setup {
        thrust,
        campaign: campaign_file,
        other_campaign,
        log: log_dir.join("simple.mcap"),
        shards,
    }
}

/// The base run of `sub`: `@OUT` is the case's output folder (or file
/// stem), replaced per run.
fn base(sub: &str, s: &Setup) -> Vec<String> {
    let path = |p: &Path| p.to_str().unwrap().to_string();
    let v: Vec<String> = match sub {
        "reproduce" => strings(&["--quick", "--out", "@OUT"]),
        "scheme" => strings(&["optimal"]),
        "estimator" => vec![],
        "model" => strings(&["--out", "@OUT.json"]),
        "margins" => vec![],
        "force-injection" | "torque-injection" | "control-performance" => strings(&[
            "--out",
            "@OUT",
            "--schemes",
            "simple",
            "--duration-s",
            "2000",
        ]),
        "guidance" => strings(&[
            "--out",
            "@OUT",
            "--schemes",
            "simple",
            "--duration-s",
            "80000",
        ]),
        "jitter-requirement" => strings(&[
            "--out",
            "@OUT",
            "--scheme",
            "simple",
            "--duration-s",
            "2000",
        ]),
        "estimator-run" => strings(&[
            "--out",
            "@OUT",
            "--scheme",
            "simple",
            "--duration-s",
            "40000",
        ]),
        "crosstalk" => strings(&["--out", "@OUT", "--points", "3"]),
        "opening-angle" => strings(&["--out", "@OUT"]),
        "noise" => strings(&[
            "--channel",
            "thrust_F_X",
            "--duration-s",
            "100",
            "--out",
            "@OUT.csv",
        ]),
        "asd" => {
            let mut a = vec![path(&s.log)];
            a.extend(strings(&[
                "--topic",
                "/dfacs/tm1",
                "--field",
                "x",
                "--out",
                "@OUT.csv",
            ]));
            a
        }
        "budget" => strings(&["--output", "F_y1", "--points", "50", "--out", "@OUT"]),
        "regime" => strings(&["--out", "@OUT", "--points", "2"]),
        "identify" => strings(&[
            "--design",
            "--lines",
            "setpoint_x1:1e-9:0.005",
            "--parameters",
            "g=actuation.thrust_force_gain[0]:1e-4",
        ]),
        "montecarlo" => {
            let mut a = strings(&["--scenario"]);
            a.push(path(&s.campaign));
            a.extend(strings(&["--realizations", "2", "--out", "@OUT"]));
            a
        }
        "merge" => {
            let mut a: Vec<String> = s.shards.iter().map(|d| path(d)).collect();
            a.extend(strings(&["--out", "@OUT"]));
            a
        }
        other => panic!("subcommand `{other}`: give it a base run in tests/flags.rs"),
    };
    let mut args = vec![sub.to_string()];
    args.extend(v);
    args
}

/// What `flag` of `sub` must do; `None` fails the walk (a new flag).
fn effect(sub: &str, flag: &str, s: &Setup) -> Option<Effect> {
    let lpf = root().join("scenarios/lpf.toml");
    let lpf = lpf.to_str().unwrap();
    Some(match (sub, flag) {
        (_, "--out") => Effect::Base,
        ("reproduce", "--quiet") => Effect::Elsewhere(
            "reproduce_quick_writes_both_reports_with_every_claim (tests/cli.rs): stderr empty",
        ),
        (_, "--quiet") => Effect::Quiet,
        (_, "--overwrite") => Effect::Overwrite,
        (_, "--threads") => Effect::Same("1".into()),
        ("reproduce", "--quick") => Effect::Elsewhere(
            "the full run: quoted_reproduce_figures_are_the_measured_ones (tests/guide.rs); \
             the quick one: reproduce_quick_writes_both_reports_with_every_claim (tests/cli.rs)",
        ),
        ("reproduce", "--logs") => Effect::Elsewhere(
            "reproduce_quick_writes_both_reports_with_every_claim (tests/cli.rs): --logs none \
             writes no MCAP log",
        ),
        ("reproduce", "--scenario") => Effect::Elsewhere(
            "quoted_reproduce_figures_are_the_measured_ones (tests/guide.rs): the lpf run's \
             claim lines differ from the nominal's",
        ),
        ("montecarlo", "--scenario") => output(s.other_campaign.to_str().unwrap()),
        // The lpf file has the nominal noise table.
        ("noise", "--scenario") => output(s.thrust.to_str().unwrap()),
        // With the nominal diagonal plant the rebuilt scheme makes every
        // loop gain independent of the angle; stiffness and cross-talk
        // (the shipped campaign's scenario) couple it in.
        ("margins", "--opening-angle-deg" | "--set") => Effect::Output {
            value: if flag == "--set" {
                "geometry.opening_angle_deg=59".into()
            } else {
                "59".into()
            },
            with: vec![
                "--scenario".into(),
                root()
                    .join("scenarios/montecarlo.toml")
                    .to_str()
                    .unwrap()
                    .into(),
            ],
        },
        (_, "--scenario") => output(lpf),
        (_, "--opening-angle-deg") => output("59"),
        ("noise", "--set") => output("noise.thrust.corner_hz=1e-3"),
        ("opening-angle", "--set") => output("experiments.opening_angle.plant_angles_deg=[59.5]"),
        ("montecarlo", "--set") => output("montecarlo.seed=9"),
        (_, "--set") => output("geometry.opening_angle_deg=59"),
        ("noise", "--duration-s") => output("200"),
        ("guidance", "--duration-s") => output("100000"),
        ("estimator-run", "--duration-s") => output("50000"),
        (_, "--duration-s") => output("3000"),
        (_, "--seed") => output("2"),
        ("crosstalk", "--schemes") => output("simple"),
        (_, "--schemes") => output("simple,optimal"),
        ("montecarlo", "--log-rate-hz" | "--log-compression") => Effect::Output {
            value: if flag == "--log-rate-hz" {
                "0.5"
            } else {
                "none"
            }
            .into(),
            with: strings(&["--log-realizations", "1"]),
        },
        (_, "--log-rate-hz") => output("0.5"),
        (_, "--log-compression") => output("none"),
        ("force-injection" | "control-performance", "--amplitude") => output("2e-6"),
        ("torque-injection", "--amplitude") => output("2e-6"),
        ("guidance", "--amplitude") => output("2e-9"),
        ("guidance", "--freq-hz") => output("1.1e-4,2.1e-4,3.1e-4"),
        (_, "--freq-hz") => output("0.011,0.021,0.031"),
        ("model" | "margins" | "budget" | "identify", "--scheme") => output("simple"),
        ("identify", "--design") => Effect::Elsewhere(
            "identify_design_prints_the_library_bounds_and_refuses_bad_lines (tests/cli.rs): \
             refused without it",
        ),
        ("identify", "--lines") => output("setpoint_x1:2e-9:0.005"),
        ("identify", "--outputs") => output("x1_ifo,F_X"),
        ("identify", "--parameters") => output("c=sensing.ifo_x1_to_x12:1e-3"),
        ("identify", "--model") => output(lpf),
        (_, "--scheme") => output("optimal"),
        ("crosstalk", "--points") => output("4"),
        ("regime", "--points") => output("3"),
        ("budget", "--points") => output("60"),
        (_, "--format") => output("json"),
        ("noise", "--channel") => output("y1_grs"),
        ("noise", "--realization") => output("1"),
        (_, "--degraded" | "--model-asd" | "--include-settling" | "--quick" | "--no-logs") => {
            output("")
        }
        ("asd", "--topic") => output("/dfacs/tm2"),
        ("asd", "--field") => output("y"),
        ("asd", "--method") => output("lpsd"),
        ("budget", "--output") => output("F_z2"),
        ("budget", "--freq-min-hz") => output("2e-4"),
        ("budget", "--freq-max-hz") => output("1"),
        ("regime", "--mark") => output(lpf),
        ("montecarlo", "--realizations") => output("3"),
        ("montecarlo", "--shard") => output("0/2"),
        // The array's folder holds its plan and shard 0 of 2.
        ("montecarlo", "--array") => output("0/2"),
        ("merge", "--allow-partial") => Effect::Elsewhere(
            "an_array_keeps_its_split_and_merge_names_what_is_missing (tests/montecarlo.rs)",
        ),
        ("montecarlo", "--only") => output("1"),
        ("montecarlo", "--resume") => Effect::Resume,
        ("montecarlo", "--log-realizations") => output("1"),
        _ => return None,
    })
}

/// The flags of `sub --help`, with whether each takes a value.
fn flags_of(sub: &str) -> Vec<(String, bool)> {
    let help = ok(&strings(&[sub, "--help"]));
    String::from_utf8(help.stdout)
        .unwrap()
        .lines()
        .filter_map(|line| {
            let words: Vec<&str> = line.split_whitespace().collect();
            let at = words.iter().position(|w| w.starts_with("--"))?;
            // Option lines start with the flag (after an optional `-x,`).
            if at > 1 || (at == 1 && !words[0].starts_with('-')) {
                return None;
            }
            let flag = words[at].trim_end_matches(',');
            (flag != "--help").then(|| {
                let takes = words.get(at + 1).is_some_and(|w| w.starts_with('<'));
                (flag.to_string(), takes)
            })
        })
        .collect()
}

/// A run's results: every file under `out` (recursively; hidden files and
/// the run-time lines of a report left out) and the `out`-prefixed files
/// beside it, and stdout, the case's paths made neutral.
fn results(out: &Path, output: &Output) -> BTreeMap<String, Vec<u8>> {
    let neutral = |bytes: &[u8]| {
        String::from_utf8_lossy(bytes)
            .replace(out.to_str().unwrap(), "@OUT")
            .lines()
            .filter(|l| !(l.starts_with("- ") && l.ends_with(" s")))
            .collect::<Vec<_>>()
            .join("\n")
            .into_bytes()
    };
    let mut files = BTreeMap::new();
    files.insert("stdout".to_string(), neutral(&output.stdout));
    fn walk(dir: &Path, prefix: &str, files: &mut BTreeMap<String, Vec<u8>>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.map(|e| e.unwrap()) {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            let path = e.path();
            if path.is_dir() {
                walk(&path, &format!("{prefix}{name}/"), files);
            } else {
                files.insert(format!("{prefix}{name}"), std::fs::read(&path).unwrap());
            }
        }
    }
    walk(out, "", &mut files);
    let parent = out.parent().unwrap();
    let stem = out.file_name().unwrap().to_str().unwrap();
    for e in std::fs::read_dir(parent).unwrap().map(|e| e.unwrap()) {
        let name = e.file_name().to_string_lossy().into_owned();
        if name != stem && name.starts_with(&format!("{stem}.")) {
            files.insert(name, std::fs::read(e.path()).unwrap());
        }
    }
    for (name, bytes) in files.iter_mut() {
        if name.ends_with("report.md") || name.ends_with("report.html") {
            *bytes = neutral(bytes);
        }
    }
    files
}

/// Runs `args` with `@OUT` replaced by `dir/out`; returns the output and
/// the results.
fn run_in(dir: &Path, args: &[String]) -> (Output, BTreeMap<String, Vec<u8>>) {
    std::fs::create_dir_all(dir).unwrap();
    let out = dir.join("out");
    let args: Vec<String> = args
        .iter()
        .map(|a| a.replace("@OUT", out.to_str().unwrap()))
        .collect();
    let output = run(&args);
    let results = results(&out, &output);
    (output, results)
}

/// A run's exit status, stderr and results.
struct Ran {
    success: bool,
    code: Option<i32>,
    stderr: String,
    results: BTreeMap<String, Vec<u8>>,
}

/// The reference runs (a subcommand's base run, with a flag's companion
/// arguments), each run once for every flag compared with it.
type Cache = std::sync::Mutex<BTreeMap<Vec<String>, std::sync::Arc<Ran>>>;

fn reference(cache: &Cache, dir: &Path, args: &[String]) -> std::sync::Arc<Ran> {
    if let Some(r) = cache.lock().unwrap().get(args) {
        return r.clone();
    }
    let (o, results) = run_in(dir, args);
    let ran = std::sync::Arc::new(Ran {
        success: o.status.success(),
        code: o.status.code(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        results,
    });
    cache
        .lock()
        .unwrap()
        .entry(args.to_vec())
        .or_insert(ran)
        .clone()
}

/// One case of the walk: what it checked, or what is wrong.
fn check(
    sub: &str,
    flag: &str,
    effect: &Effect,
    dir: &Path,
    s: &Setup,
    cache: &Cache,
) -> Result<String, String> {
    let base_args = base(sub, s);
    let base_failed = |r: &Ran, args: &[String]| {
        format!(
            "base run failed: dfacs {}: exit {:?}: {}",
            args.join(" "),
            r.code,
            r.stderr.trim()
        )
    };
    let with_flag = |extra: &[String], value: &str| {
        let mut a = base_args.clone();
        a.extend(extra.iter().cloned());
        if let Some(i) = a.iter().position(|x| x == flag) {
            // The base run's own setting of it: the flag and, unless a
            // switch, its value.
            a.drain(i..i + if value.is_empty() { 1 } else { 2 });
        }
        a.push(flag.to_string());
        if !value.is_empty() {
            a.push(value.to_string());
        }
        a
    };
    let what = |args: &[String]| format!("dfacs {}", args.join(" "));
    let failed = |o: &Output, args: &[String]| {
        format!(
            "{}: exit {:?}: {}",
            what(args),
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).trim()
        )
    };
    match effect {
        Effect::Base => Ok("in every base run".into()),
        Effect::Elsewhere(test) => Ok(format!("checked by {test}")),
        Effect::Output { value, with } => {
            let mut args0 = base_args.clone();
            args0.extend(with.iter().cloned());
            let r = reference(cache, &dir.join("base"), &args0);
            if !r.success {
                return Err(base_failed(&r, &args0));
            }
            let r0 = &r.results;
            let args = with_flag(with, value);
            let (o1, r1) = run_in(&dir.join("flag"), &args);
            if !o1.status.success() {
                return Err(failed(&o1, &args));
            }
            if *r0 == r1 {
                return Err(format!(
                    "{}: the same files and stdout as without it",
                    what(&args)
                ));
            }
            let changed = r0
                .keys()
                .chain(r1.keys())
                .filter(|k| r0.get(*k) != r1.get(*k))
                .count();
            Ok(format!(
                "{value}: {changed} of {} results changed",
                r0.len().max(r1.len())
            ))
        }
        Effect::Same(value) => {
            let r = reference(cache, &dir.join("base"), &base_args);
            if !r.success {
                return Err(base_failed(&r, &base_args));
            }
            let r0 = &r.results;
            let args = with_flag(&[], value);
            let (o1, r1) = run_in(&dir.join("flag"), &args);
            if !o1.status.success() {
                return Err(failed(&o1, &args));
            }
            let differ: Vec<&String> = r0.keys().filter(|k| r0.get(*k) != r1.get(*k)).collect();
            if !differ.is_empty() || r0.len() != r1.len() {
                return Err(format!("{}: results differ: {differ:?}", what(&args)));
            }
            Ok(format!("{value}: the same {} results", r0.len()))
        }
        Effect::Quiet => {
            let r = reference(cache, &dir.join("base"), &base_args);
            if !r.success {
                return Err(base_failed(&r, &base_args));
            }
            let args = with_flag(&[], "");
            let (o1, _) = run_in(&dir.join("flag"), &args);
            if !o1.status.success() {
                return Err(failed(&o1, &args));
            }
            if r.stderr.is_empty() || !o1.stderr.is_empty() {
                return Err(format!(
                    "{}: stderr {} bytes without it, {} with it",
                    what(&args),
                    r.stderr.len(),
                    o1.stderr.len()
                ));
            }
            Ok(format!("silences {} bytes of stderr", r.stderr.len()))
        }
        Effect::Overwrite => {
            let out = dir.join("out");
            std::fs::create_dir_all(&out).unwrap();
            std::fs::write(
                out.join("summary.json"),
                r#"{"experiment": "someone-else"}"#,
            )
            .unwrap();
            let (o0, _) = run_in(dir, &base_args);
            if o0.status.success() || !String::from_utf8_lossy(&o0.stderr).contains("--overwrite") {
                return Err(format!(
                    "{}: a folder of another experiment was not refused pointing at --overwrite: {}",
                    what(&base_args),
                    String::from_utf8_lossy(&o0.stderr).trim()
                ));
            }
            let args = with_flag(&[], "");
            let (o1, r1) = run_in(dir, &args);
            if !o1.status.success() {
                return Err(failed(&o1, &args));
            }
            let summary = String::from_utf8_lossy(&r1["summary.json"]).into_owned();
            if summary.contains("someone-else") {
                return Err(format!(
                    "{}: the other summary.json is still there",
                    what(&args)
                ));
            }
            Ok("refused without it, written with it".into())
        }
        Effect::Resume => {
            let out = dir.join("out");
            let mut stopped = base_args.clone();
            stopped.extend(strings(&["--threads", "1", "--stop-after", "1", "--quiet"]));
            let (o0, r0) = run_in(dir, &stopped);
            if o0.status.success() {
                return Err(format!("{}: was not interrupted", what(&stopped)));
            }
            let args = vec![
                "montecarlo".to_string(),
                flag.to_string(),
                out.to_str().unwrap().to_string(),
                "--quiet".into(),
            ];
            let o1 = run(&args);
            let r1 = results(&out, &o1);
            if !o1.status.success() || r0 == r1 {
                return Err(failed(&o1, &args));
            }
            let summary = String::from_utf8_lossy(&r1["summary.json"]).into_owned();
            if !summary.contains("\"partial\": false") {
                return Err(format!("{}: still partial", what(&args)));
            }
            Ok("finishes an interrupted campaign".into())
        }
    }
}

#[test]
fn every_flag_of_every_subcommand_changes_the_output() {
    let root_dir = std::env::temp_dir().join(format!("dfacs-flag-walk-{}", std::process::id()));
    std::fs::remove_dir_all(&root_dir).ok();
    let _cleanup = Cleanup(root_dir.clone());
    let s = setup(&root_dir.join("setup"));
    // `scenario` has only subcommands (show, check), no flags.
    let subcommands: Vec<String> = subcommands()
        .into_iter()
        .filter(|s| s != "scenario")
        .collect();
    assert!(subcommands.len() >= 18, "{subcommands:?}");

    let mut cases = Vec::new();
    let mut unknown = Vec::new();
    for sub in &subcommands {
        for (flag, _) in flags_of(sub) {
            match effect(sub, &flag, &s) {
                Some(e) => cases.push((sub.clone(), flag, e)),
                None => unknown.push(format!("{sub} {flag}")),
            }
        }
    }
    assert!(
        unknown.is_empty(),
        "flags the walk does not know (give each an effect in tests/flags.rs): {unknown:?}"
    );

    let next = std::sync::atomic::AtomicUsize::new(0);
    let outcomes = std::sync::Mutex::new(Vec::new());
    let cache = Cache::default();
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((sub, flag, effect)) = cases.get(i) else {
                    break;
                };
                let dir = root_dir.join(format!("case-{i}"));
                let outcome = check(sub, flag, effect, &dir, &s, &cache);
                std::fs::remove_dir_all(&dir).ok();
                outcomes
                    .lock()
                    .unwrap()
                    .push((format!("{sub} {flag}"), outcome));
            });
        }
    });
    let mut outcomes = outcomes.into_inner().unwrap();
    outcomes.sort();
    let problems: Vec<String> = outcomes
        .iter()
        .filter_map(|(case, o)| o.as_ref().err().map(|e| format!("{case}: {e}")))
        .collect();
    eprintln!(
        "flag walk: {} flags of {} subcommands",
        outcomes.len(),
        subcommands.len()
    );
    for (case, o) in &outcomes {
        if let Ok(what) = o {
            eprintln!("  {case}: {what}");
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
