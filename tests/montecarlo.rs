//! End-to-end Monte Carlo campaigns of the `dfacs` binary: reproducibility
//! across threads, shards, `--only`, merge and resume; unstable and invalid
//! draws recorded as failures; bad dispersions rejected at load time with
//! the file and key; the shipped campaign; MCAP logs only of the named
//! realisations. Interruption is simulated with the hidden `--stop-after K`
//! flag, which raises the same flag as Ctrl-C once K realisations are done.
//! The physical claims of campaigns (lines at the frequency response, band
//! RMS in both domains, dispersions changing their metric, an estimator
//! realisation being the estimator run) are measured on the records
//! `dfacs_montecarlo::run` returns, in `crates/montecarlo/tests/claims.rs`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use dfacs_scenario::NOMINAL_TOML;

fn dfacs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dfacs"))
        .args(args)
        .output()
        .expect("the dfacs binary runs")
}

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "dfacs failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dfacs-mc-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The nominal scenario plus `campaign`, written to `dir/name`.
fn campaign_file(dir: &Path, name: &str, campaign: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, format!("{NOMINAL_TOML}\n{campaign}")).unwrap();
    path
}

fn run_campaign(scenario: &Path, n: usize, out: &Path, extra: &[&str]) -> Output {
    let n = n.to_string();
    let mut args = vec![
        "montecarlo",
        "--scenario",
        scenario.to_str().unwrap(),
        "--realizations",
        &n,
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    dfacs(&args)
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"))
}

/// Rows of realizations.csv as (header -> value) lookups.
fn rows(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = read(dir, "realizations.csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let n = header.len();
    let rows = lines
        .map(|l| l.splitn(n, ',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn column(dir: &Path, name: &str) -> Vec<Option<f64>> {
    let (header, rows) = rows(dir);
    let k = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    rows.iter().map(|r| r[k].parse().ok()).collect()
}

const BATCHED: &str = r#"
[montecarlo]
seed = 11
work = ["budget_rms", "noise_rms"]
outputs = ["tm1_x"]
band_hz = [0.05, 1.0]
frequency_points = 16
duration_s = 300.0
settle_s = 30.0
segment_len = 256
batch = 7

[[montecarlo.dispersion]]
path = "noise.thrust.force_floor_n_per_sqrt_hz[0]"
distribution = "log_uniform"
low = 1.0e-7
high = 4.0e-7

[[montecarlo.dispersion]]
path = "noise.grs.position_floor_m_per_sqrt_hz[1]"
distribution = "fixed"
value = 2.0e-9
"#;

#[test]
fn threads_shards_only_and_resume_give_the_same_files() {
    let dir = temp_dir("repro");
    let s = campaign_file(&dir, "batched.toml", BATCHED);
    // Batches of 7 and 2 in one run, of 3 in each shard, of 1 with --only.
    let n = 9;
    let one = dir.join("t1");
    ok(run_campaign(
        &s,
        n,
        &one,
        &["--threads", "1", "--log-realizations", "2"],
    ));
    let two = dir.join("t2");
    ok(run_campaign(&s, n, &two, &["--threads", "2"]));
    let shards: Vec<PathBuf> = (0..3)
        .map(|k| {
            let d = dir.join(format!("shard{k}"));
            ok(run_campaign(&s, n, &d, &["--shard", &format!("{k}/3")]));
            d
        })
        .collect();
    let merged = dir.join("merged");
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(|d| d.to_str().unwrap()));
    args.extend(["--out", merged.to_str().unwrap()]);
    ok(dfacs(&args));
    let resumed = dir.join("resumed");
    let stopped = run_campaign(&s, n, &resumed, &["--threads", "1", "--stop-after", "2"]);
    assert_eq!(
        stopped.status.code(),
        Some(75),
        "an interrupted campaign exits with the status of an interruption"
    );
    assert!(String::from_utf8_lossy(&stopped.stderr).contains("--resume"));
    assert!(read(&resumed, "summary.json").contains("\"partial\": true"));
    assert!(rows(&resumed).1.len() < n);
    ok(dfacs(&[
        "montecarlo",
        "--resume",
        resumed.to_str().unwrap(),
        "--quiet",
    ]));
    for file in [
        "realizations.csv",
        "summary.json",
        "asd_bands.csv",
        "asd_records.csv",
    ] {
        let reference = read(&one, file);
        for other in [&two, &merged, &resumed] {
            assert_eq!(
                reference,
                read(other, file),
                "{file} of {}",
                other.display()
            );
        }
    }
    assert!(read(&one, "summary.json").contains("\"partial\": false"));
    assert_eq!(rows(&one).1.len(), n);
    // --only replays one row exactly.
    let only = ok(dfacs(&[
        "montecarlo",
        "--scenario",
        s.to_str().unwrap(),
        "--realizations",
        "9",
        "--only",
        "5",
    ]));
    let printed = String::from_utf8(only.stdout).unwrap();
    let row5 = read(&one, "realizations.csv")
        .lines()
        .find(|l| l.starts_with("5,"))
        .unwrap()
        .to_string();
    assert_eq!(printed.lines().last().unwrap(), row5);
    // The dispersed noise level is visible and applied: its column varies,
    // the fixed one does not.
    let floors = column(&one, "param__noise_thrust_force_floor_n_per_sqrt_hz_0");
    assert!(floors
        .iter()
        .all(|v| (1.0e-7..4.0e-7).contains(&v.unwrap())));
    assert_ne!(floors[0], floors[1]);
    assert!(
        column(&one, "param__noise_grs_position_floor_m_per_sqrt_hz_1")
            .iter()
            .all(|v| *v == Some(2.0e-9))
    );
    let bands = read(&one, "asd_bands.csv");
    assert!(bands.starts_with("freq_hz,tm1_x__p5,tm1_x__p25,tm1_x__p50,tm1_x__p75,tm1_x__p95\n"));
    assert!(one.join("asd_bands_tm1_x.svg").exists());
    assert!(one.join("hist_noise_rms_tm1_x.svg").exists());
    // Only the requested realisation is logged, and its log reads back.
    assert!(one.join("realization-2.mcap").exists());
    assert!(!one.join("realization-1.mcap").exists());
    let asd = dir.join("log-asd.csv");
    ok(dfacs(&[
        "asd",
        one.join("realization-2.mcap").to_str().unwrap(),
        "--topic",
        "/dfacs/tm1",
        "--field",
        "x",
        "--out",
        asd.to_str().unwrap(),
    ]));
}

/// `text` with the last digit of its last line changed (same size).
fn with_one_digit_changed(text: &str) -> String {
    let at = text
        .trim_end()
        .rfind(|c: char| c.is_ascii_digit() && c != '0')
        .expect("a digit");
    let mut bytes = text.as_bytes().to_vec();
    bytes[at] -= 1;
    String::from_utf8(bytes).unwrap()
}

#[test]
fn damaged_records_are_refused_and_a_replaced_folder_keeps_nothing_old() {
    let dir = temp_dir("damaged");
    let s = campaign_file(&dir, "batched.toml", BATCHED);
    let shard = dir.join("shard0");
    ok(run_campaign(
        &s,
        4,
        &shard,
        &["--shard", "0/2", "--log-realizations", "2"],
    ));
    assert!(shard.join("checksums.json").exists());
    let merged = dir.join("merged");
    // One shard of two: a partial merge, asked for.
    let merge = || {
        dfacs(&[
            "merge",
            shard.to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
            "--allow-partial",
        ])
    };
    let resume = || dfacs(&["montecarlo", "--resume", shard.to_str().unwrap(), "--quiet"]);
    for file in ["asd_records.csv", "realizations.csv", "campaign.json"] {
        let intact = read(&shard, file);
        std::fs::write(shard.join(file), with_one_digit_changed(&intact)).unwrap();
        for out in [merge(), resume()] {
            let e = String::from_utf8_lossy(&out.stderr).into_owned();
            assert!(!out.status.success(), "{file}: a damaged folder was read");
            assert!(
                e.contains(&format!("{file}: damaged: the same size"))
                    && e.contains("checksums.json"),
                "{file}: {e}"
            );
        }
        std::fs::write(shard.join(file), intact).unwrap();
    }
    ok(merge());
    assert_eq!(
        read(&merged, "realizations.csv"),
        read(&shard, "realizations.csv")
    );
    // Merging into a shard would replace its files while its records are
    // only in memory: refused, the shard left whole.
    let into_shard = dfacs(&[
        "merge",
        shard.to_str().unwrap(),
        "--out",
        shard.to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&into_shard.stderr);
    assert!(
        !into_shard.status.success() && e.contains("is the shard directory"),
        "{e}"
    );
    assert!(shard.join("realization-2.mcap").exists());
    ok(resume());
    // --resume DIR --out OTHER treats OTHER as a new folder: another run's
    // is refused.
    let foreign = dir.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(
        foreign.join("summary.json"),
        r#"{"experiment": "crosstalk"}"#,
    )
    .unwrap();
    let elsewhere = dfacs(&[
        "montecarlo",
        "--resume",
        shard.to_str().unwrap(),
        "--out",
        foreign.to_str().unwrap(),
        "--quiet",
    ]);
    let e = String::from_utf8_lossy(&elsewhere.stderr);
    assert!(
        !elsewhere.status.success() && e.contains("results of `crosstalk`"),
        "{e}"
    );

    // Another campaign written over it: none of the first one's files (its
    // log, ASD records, plots) is left beside the new ones; the user's stay.
    std::fs::write(shard.join("notes.txt"), "mine").unwrap();
    let other = campaign_file(
        &dir,
        "other.toml",
        "[montecarlo]\nseed = 3\nwork = [\"isolation_residual\"]\n\n\
         [[montecarlo.dispersion]]\npath = \"geometry.opening_angle_deg\"\n\
         distribution = \"uniform\"\nlow = 59.0\nhigh = 61.0\n",
    );
    ok(run_campaign(&other, 2, &shard, &["--overwrite"]));
    for gone in [
        "realization-2.mcap",
        "asd_records.csv",
        "asd_bands.csv",
        "asd_bands_tm1_x.svg",
        "hist_noise_rms_tm1_x.svg",
    ] {
        assert!(!shard.join(gone).exists(), "{gone} of the first campaign");
    }
    assert!(shard.join("notes.txt").exists());
    assert!(shard.join("hist_isolation_residual.svg").exists());
}

#[test]
fn loop_dispersions_give_the_same_rows_alone_and_in_batches() {
    let dir = temp_dir("loops");
    let s = campaign_file(
        &dir,
        "loops.toml",
        &BATCHED.replace(
            "path = \"noise.thrust.force_floor_n_per_sqrt_hz[0]\"\ndistribution = \"log_uniform\"\nlow = 1.0e-7\nhigh = 4.0e-7",
            "path = \"control.drag_free_bandwidth_hz\"\ndistribution = \"uniform\"\nlow = 0.15\nhigh = 0.25",
        ),
    );
    assert!(read(&dir, "loops.toml").contains("low = 0.15"));
    let all = dir.join("all");
    ok(run_campaign(&s, 7, &all, &["--threads", "2"]));
    let shards: Vec<PathBuf> = (0..2)
        .map(|k| {
            let d = dir.join(format!("shard{k}"));
            ok(run_campaign(&s, 7, &d, &["--shard", &format!("{k}/2")]));
            d
        })
        .collect();
    let merged = dir.join("merged");
    ok(dfacs(&[
        "merge",
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]));
    assert_eq!(
        read(&all, "realizations.csv"),
        read(&merged, "realizations.csv")
    );
    assert_eq!(read(&all, "asd_bands.csv"), read(&merged, "asd_bands.csv"));
    // A merge's --out is a run folder: the same campaign again is fine, a
    // folder of another experiment's results is refused unless --overwrite.
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(
        other.join("summary.json"),
        "{\"experiment\": \"force-injection\"}\n",
    )
    .unwrap();
    for (target, extra, succeeds) in [
        (&merged, None, true),
        (&other, None, false),
        (&other, Some("--overwrite"), true),
    ] {
        let mut args = vec![
            "merge",
            shards[0].to_str().unwrap(),
            shards[1].to_str().unwrap(),
        ];
        args.extend(["--out", target.to_str().unwrap()]);
        args.extend(extra);
        let out = dfacs(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.success(), succeeds, "{args:?}: {err}");
        if !succeeds {
            assert!(
                err.contains("force-injection") && err.contains("--overwrite"),
                "{err}"
            );
        }
    }
    assert_eq!(
        read(&all, "realizations.csv"),
        read(&other, "realizations.csv")
    );
    let only = ok(dfacs(&[
        "montecarlo",
        "--scenario",
        s.to_str().unwrap(),
        "--realizations",
        "7",
        "--only",
        "6",
    ]));
    let row6 = read(&all, "realizations.csv")
        .lines()
        .find(|l| l.starts_with("6,"))
        .unwrap()
        .to_string();
    assert_eq!(
        String::from_utf8(only.stdout)
            .unwrap()
            .lines()
            .last()
            .unwrap(),
        row6
    );
}

#[test]
fn the_shipped_campaign_runs() {
    let dir = temp_dir("shipped");
    let s = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/montecarlo.toml");
    let out = dir.join("out");
    ok(run_campaign(&s, 4, &out, &[]));
    let (header, rows) = rows(&out);
    assert_eq!(
        header.iter().filter(|h| h.starts_with("param__")).count(),
        4
    );
    // Identifiers numpy and pandas keep (the guide's `Data into numpy`).
    for h in &header {
        assert!(
            h.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
            "{h}"
        );
    }
    assert!(rows.iter().all(|r| r[1] == "ok"), "{rows:?}");
}

#[test]
fn unstable_and_invalid_draws_are_failures_and_the_campaign_goes_on() {
    let dir = temp_dir("failures");
    let s = campaign_file(
        &dir,
        "unstable.toml",
        r#"
[montecarlo]
seed = 3
work = ["budget_rms"]
outputs = ["tm1_x"]
frequency_points = 8

[[montecarlo.dispersion]]
path = "control.drag_free_bandwidth_hz"
distribution = "uniform"
low = 0.2
high = 6.0

[[montecarlo.dispersion]]
path = "geometry.opening_angle_deg"
distribution = "uniform"
low = 60.0
high = 76.0
"#,
    );
    // Sixteen draws: invalid angles (above 70 deg, 3/8 of them), unstable
    // bandwidths and good loops all occur (the checks below say so).
    let out = dir.join("out");
    ok(run_campaign(&s, 16, &out, &["--seed", "77"]));
    // A resumed run (reading DIR/scenario.toml, seed from the record) gives
    // the same rows, failure reasons included.
    let resumed = dir.join("resumed");
    let stopped = run_campaign(
        &s,
        16,
        &resumed,
        &["--seed", "77", "--threads", "1", "--stop-after", "3"],
    );
    assert!(!stopped.status.success());
    ok(dfacs(&[
        "montecarlo",
        "--resume",
        resumed.to_str().unwrap(),
        "--quiet",
    ]));
    assert_eq!(
        read(&out, "realizations.csv"),
        read(&resumed, "realizations.csv")
    );
    assert_eq!(read(&out, "summary.json"), read(&resumed, "summary.json"));
    let (header, rows) = rows(&out);
    assert_eq!(header.last().unwrap(), "reason");
    let failed: Vec<&Vec<String>> = rows.iter().filter(|r| r[1] == "failed").collect();
    let unstable = failed
        .iter()
        .filter(|r| r.last().unwrap().contains("unstable"))
        .count();
    let invalid = failed
        .iter()
        .filter(|r| {
            let reason = r.last().unwrap();
            reason.contains("invalid scenario") && reason.contains("geometry.opening_angle_deg")
        })
        .count();
    assert!(unstable >= 1 && invalid >= 1, "{rows:?}");
    assert!(rows.iter().any(|r| r[1] == "ok"), "{rows:?}");
    for r in &failed {
        assert_eq!(r[4], "", "no metric for a failure");
    }
    let summary: serde_json::Value = serde_json::from_str(&read(&out, "summary.json")).unwrap();
    assert_eq!(summary["failed"], failed.len());
    assert_eq!(summary["partial"], false);
}

#[test]
fn bad_dispersions_name_the_file_and_key() {
    let dir = temp_dir("bad");
    let cases = [
        (
            "path = \"crosstalk.C_xz\"\ndistribution = \"fixed\"\nvalue = 1.0",
            "montecarlo.dispersion[0].path",
            "no such key",
        ),
        (
            "path = \"crosstalk.enabled\"\ndistribution = \"fixed\"\nvalue = 1.0",
            "montecarlo.dispersion[0].path",
            "not a number",
        ),
        (
            "path = \"noise.grs.position_floor_m_per_sqrt_hz[3]\"\ndistribution = \"fixed\"\nvalue = 1.0",
            "montecarlo.dispersion[0].path",
            "no such key",
        ),
        (
            "path = \"crosstalk.c_xz\"\ndistribution = \"uniform\"\nlow = 2.0\nhigh = 1.0",
            "montecarlo.dispersion[0].high",
            "expected above low",
        ),
        (
            "path = \"crosstalk.c_xz\"\ndistribution = \"normal\"\nmean = 0.0\nsigma = 0.0",
            "montecarlo.dispersion[0].sigma",
            "positive standard deviation",
        ),
        (
            "path = \"crosstalk.c_xz\"\ndistribution = \"log_uniform\"\nlow = -1.0\nhigh = 1.0",
            "montecarlo.dispersion[0].low",
            "positive lower bound",
        ),
        (
            "path = \"crosstalk.c_xz\"\ndistribution = \"truncated_normal\"\nmean = 0.0\nsigma = 1.0\nlow = 1.0\nhigh = 1.0",
            "montecarlo.dispersion[0].high",
            "truncation interval",
        ),
        (
            "path = \"crosstalk.c_xz\"\ndistribution = \"gaussian\"",
            "montecarlo.dispersion[0].distribution",
            "expected one of fixed, uniform",
        ),
        (
            "path = \"crosstalk.c_xz\"\ndistribution = \"uniform\"\nlow = 0.0",
            "montecarlo.dispersion[0].high",
            "missing key",
        ),
        (
            "path = \"crosstalk.c_xz\"\ndistribution = \"fixed\"\nvalue = 1.0\nspread = 2.0",
            "montecarlo.dispersion[0].spread",
            "unknown key",
        ),
    ];
    for (k, (entry, key, expected)) in cases.iter().enumerate() {
        let name = format!("bad{k}.toml");
        let s = campaign_file(
            &dir,
            &name,
            &format!(
                "[montecarlo]\nwork = [\"budget_rms\"]\noutputs = [\"tm1_x\"]\n\n\
                 [[montecarlo.dispersion]]\n{entry}\n"
            ),
        );
        let out = run_campaign(&s, 2, &dir.join("out"), &[]);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&name) && err.contains(key) && err.contains(expected),
            "case {k}: {err}"
        );
    }
    let s = campaign_file(&dir, "badwork.toml", "[montecarlo]\nwork = [\"jitter\"]\n");
    let err =
        String::from_utf8_lossy(&run_campaign(&s, 2, &dir.join("out"), &[]).stderr).to_string();
    assert!(
        err.contains("badwork.toml") && err.contains("montecarlo.work[0]"),
        "{err}"
    );
}

/// A cheap frequency-domain campaign: the isolation residual while the
/// opening angle is dispersed.
const RESIDUAL: &str = r#"
[montecarlo]
seed = 21
work = ["isolation_residual"]

[[montecarlo.dispersion]]
path = "geometry.opening_angle_deg"
distribution = "uniform"
low = 59.0
high = 61.0
"#;

/// Runs the shipped job-array script for one task with the `SLURM_*`
/// variables `env` (as Slurm or GNU parallel set them).
fn array_task(scenario: &Path, n: u64, out: &Path, env: &[(&str, &str)]) -> Output {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/slurm_montecarlo.sh");
    let mut cmd = Command::new("bash");
    cmd.arg(script)
        .arg(scenario)
        .arg(n.to_string())
        .arg(out)
        .env("DFACS", env!("CARGO_BIN_EXE_dfacs"));
    for var in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_MAX",
        "SLURM_CPUS_PER_TASK",
    ] {
        cmd.env_remove(var);
    }
    cmd.envs(env.iter().copied());
    cmd.output().expect("bash runs the script")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn an_array_keeps_its_split_and_merge_names_what_is_missing() {
    let dir = temp_dir("array");
    let s = campaign_file(&dir, "residual.toml", RESIDUAL);
    let n = 10;
    let out = dir.join("array");
    let task = |k: &str, count: &str, range: Option<(&str, &str)>| {
        let mut env = vec![
            ("SLURM_ARRAY_TASK_ID", k),
            ("SLURM_ARRAY_TASK_COUNT", count),
        ];
        if let Some((lo, hi)) = range {
            env.extend([("SLURM_ARRAY_TASK_MIN", lo), ("SLURM_ARRAY_TASK_MAX", hi)]);
        }
        array_task(&s, n, &out, &env)
    };
    // `sbatch --array=0-3`, task 2 lost.
    for k in ["0", "1", "3"] {
        ok(task(k, "4", Some(("0", "3"))));
    }
    let plan = read(&out, "plan.json");
    assert!(plan.contains("\"shards\": 4") && plan.contains("\"n_realizations\": 10"));

    // The merge says what is missing, with its exit status, and writes nothing.
    let merged = dir.join("merged");
    let m = dfacs(&[
        "merge",
        out.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(m.status.code(), Some(3), "{}", stderr(&m));
    let says = stderr(&m);
    for part in [
        "2 of 10 realisations missing, nothing written",
        "shard-2-of-4: not started): 2 of 2 missing: 2, 6",
        "--array=2",
        "--allow-partial",
    ] {
        assert!(says.contains(part), "{part:?} in {says}");
    }
    assert!(!merged.join("realizations.csv").exists());
    // A glob of the shard directories says the same.
    let shards: Vec<String> = ["0", "1", "3"]
        .iter()
        .map(|k| out.join(format!("shard-{k}-of-4")).display().to_string())
        .collect();
    let mut args: Vec<&str> = vec!["merge"];
    args.extend(shards.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    let glob = dfacs(&args);
    assert_eq!(glob.status.code(), Some(3));
    assert!(stderr(&glob).contains("shard 2/4 (no directory given)"));
    // --allow-partial writes it, marked partial, and says what lacks.
    args.push("--allow-partial");
    let partial = ok(dfacs(&args));
    assert!(stderr(&partial).contains("merged 8 of 10 realisations (partial): missing shard 2/4"));
    assert!(read(&merged, "summary.json").contains("\"partial\": true"));

    // Index 2 resubmitted alone (`sbatch --array=2`): an array of one task.
    let rerun = ok(task("2", "1", Some(("2", "2"))));
    assert!(stderr(&rerun).is_empty(), "{}", stderr(&rerun));
    // Index 0 resubmitted alone looks like a first array of one task: it
    // resumes the planned shard (nothing left to run) and says so.
    let again = ok(task("0", "1", Some(("0", "0"))));
    assert!(
        stderr(&again).contains("splits the campaign into 4 shards: running shard 0/4"),
        "{}",
        stderr(&again)
    );
    let mut made: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    made.sort();
    assert_eq!(
        made,
        [
            "plan.json",
            "shard-0-of-4",
            "shard-1-of-4",
            "shard-2-of-4",
            "shard-3-of-4"
        ]
    );
    // A task the plan has no shard for is refused, naming the plan.
    let beyond = task("5", "8", Some(("0", "7")));
    assert_eq!(beyond.status.code(), Some(1));
    assert!(
        stderr(&beyond).contains("--array 5/8")
            && stderr(&beyond).contains("plan.json splits the campaign into 4 shards"),
        "{}",
        stderr(&beyond)
    );
    // Another campaign into the folder is refused.
    let other = array_task(
        &s,
        n + 1,
        &out,
        &[
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ],
    );
    assert!(
        stderr(&other).contains("the plan of another campaign"),
        "{}",
        stderr(&other)
    );

    // Complete now: the merge is one process's run, byte for byte.
    let whole = dir.join("whole");
    ok(run_campaign(&s, n as usize, &whole, &[]));
    let full = ok(dfacs(&[
        "merge",
        out.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]));
    assert!(
        stderr(&full).contains("merged 10 of 10 realisations\n"),
        "{}",
        stderr(&full)
    );
    for file in ["realizations.csv", "summary.json"] {
        assert_eq!(read(&whole, file), read(&merged, file), "{file}");
    }
    // Inputs that overlap are merged once, and named.
    let twice = dir.join("twice");
    let o = ok(dfacs(&[
        "merge",
        out.to_str().unwrap(),
        shards[0].as_str(),
        "--out",
        twice.to_str().unwrap(),
    ]));
    assert!(
        stderr(&o).contains("both hold realisations 0, 4, 8 (identical: merged once)"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        read(&whole, "realizations.csv"),
        read(&twice, "realizations.csv")
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// One batch of two time-domain realisations of 1e6 steps (about 3 s).
const LONG_BATCH: &str = r#"
[montecarlo]
seed = 4
work = ["noise_rms"]
outputs = ["tm1_x"]
band_hz = [0.05, 1.0]
duration_s = 100000.0
settle_s = 100.0
segment_len = 256
batch = 2

[[montecarlo.dispersion]]
path = "noise.thrust.force_floor_n_per_sqrt_hz[0]"
distribution = "log_uniform"
low = 1.0e-7
high = 4.0e-7
"#;

#[test]
fn sigterm_stops_a_long_batch_at_once_and_resume_redoes_it() {
    let dir = temp_dir("sigterm");
    let s = campaign_file(&dir, "long.toml", LONG_BATCH);
    let out = dir.join("stopped");
    let mut child = Command::new(env!("CARGO_BIN_EXE_dfacs"))
        .args(["montecarlo", "--scenario", s.to_str().unwrap()])
        .args(["--realizations", "2", "--threads", "1", "--quiet", "--out"])
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The header is written before the first realisation: then it steps.
    let start = std::time::Instant::now();
    while !out.join("checksums.json").exists() {
        assert!(start.elapsed().as_secs() < 30, "the campaign never started");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let sent = std::time::Instant::now();
    let status = child.wait().unwrap();
    let latency = sent.elapsed().as_secs_f64();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    eprintln!("SIGTERM to exit: {latency:.3} s (a batch of 2 x 1e6 steps)");
    assert_eq!(status.code(), Some(75), "{err}");
    // Generous: the stepper checks every few thousand steps (milliseconds).
    assert!(latency < 2.0, "{latency} s after SIGTERM");
    assert!(
        err.contains("interrupted: 0 of 2 realisations recorded"),
        "{err}"
    );
    assert!(read(&out, "summary.json").contains("\"partial\": true"));
    assert_eq!(rows(&out).1.len(), 0, "the cut batch is not recorded");
    // --resume reruns the batch: the rows of an uninterrupted run (the two
    // run side by side).
    let whole = dir.join("whole");
    std::thread::scope(|scope| {
        let reference = scope.spawn(|| ok(run_campaign(&s, 2, &whole, &["--threads", "1"])));
        ok(dfacs(&[
            "montecarlo",
            "--resume",
            out.to_str().unwrap(),
            "--threads",
            "1",
            "--quiet",
        ]));
        reference.join().unwrap();
    });
    for file in ["realizations.csv", "summary.json", "asd_records.csv"] {
        assert_eq!(read(&whole, file), read(&out, file), "{file}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_resume_of_a_folder_another_process_holds_is_refused_before_its_checksums() {
    let dir = temp_dir("held");
    let s = campaign_file(&dir, "residual.toml", RESIDUAL);
    let d = dir.join("campaign");
    ok(run_campaign(&s, 3, &d, &[]));
    // As a live writer between two renames would leave it: a record
    // changed under the checksums, the folder locked by its writer.
    let csv = read(&d, "realizations.csv");
    std::fs::write(d.join("realizations.csv"), with_one_digit_changed(&csv)).unwrap();
    let ready = dir.join("ready");
    let mut holder = Command::new("flock")
        .arg(d.join(".dfacs.lock"))
        .args(["-c", &format!("touch '{}'; sleep 30", ready.display())])
        .spawn()
        .expect("flock (util-linux) runs");
    let start = std::time::Instant::now();
    while !ready.exists() {
        assert!(start.elapsed().as_secs() < 10, "flock never took the lock");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let resumed = dfacs(&["montecarlo", "--resume", d.to_str().unwrap(), "--quiet"]);
    holder.kill().ok();
    holder.wait().ok();
    let says = String::from_utf8_lossy(&resumed.stderr);
    assert_eq!(resumed.status.code(), Some(1), "{says}");
    assert!(says.contains("another dfacs run"), "{says}");
    assert!(!says.contains("changed"), "{says}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Whether `strace` runs here, installing it when it is missing and this
/// is root with apt-get (as CI runs); the reason it cannot, otherwise.
fn strace_available() -> Result<(), String> {
    let runs = || {
        Command::new("strace")
            .arg("-V")
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if runs() {
        return Ok(());
    }
    let root = Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
    if !root {
        return Err("no strace, and not root to install it".into());
    }
    let installed = Command::new("apt-get")
        .args(["install", "-y", "-q", "--no-install-recommends", "strace"])
        .env("DEBIAN_FRONTEND", "noninteractive")
        .status()
        .is_ok_and(|s| s.success());
    if installed && runs() {
        Ok(())
    } else {
        Err("no strace, and apt-get could not install it".into())
    }
}

#[test]
fn every_file_of_a_campaign_is_synced_then_renamed_then_its_folder_synced() {
    if let Err(why) = strace_available() {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "under CI this test must run: {why}"
        );
        eprintln!("skipped: {why}");
        return;
    }
    let dir = temp_dir("fsync");
    let s = campaign_file(&dir, "residual.toml", RESIDUAL);
    let d = dir.join("campaign");
    let trace = dir.join("trace");
    // -ff: one file per thread, so no call is split by another's; -y: the
    // path of each file descriptor.
    let traced = Command::new("strace")
        .args([
            "-ff",
            "-y",
            "-qq",
            "-e",
            "trace=fsync,fdatasync,rename,renameat,renameat2",
        ])
        .arg("-o")
        .arg(&trace)
        .arg(env!("CARGO_BIN_EXE_dfacs"))
        .args(["montecarlo", "--scenario", s.to_str().unwrap()])
        .args(["--realizations", "3", "--threads", "1", "--quiet", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    ok(traced);
    let folder = d.display().to_string();
    let mut renames = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if !path
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("trace.")
        {
            continue;
        }
        let calls: Vec<String> = std::fs::read_to_string(&path)
            .unwrap()
            .lines()
            .map(String::from)
            .collect();
        let synced = |k: usize, target: &str| calls[k].contains(&format!("<{target}>"));
        for (k, call) in calls.iter().enumerate() {
            let Some(args) = call.strip_prefix("rename(") else {
                continue;
            };
            let mut quoted = args.split('"').skip(1).step_by(2);
            let (from, to) = (quoted.next().unwrap(), quoted.next().unwrap());
            if !to.starts_with(&folder) {
                continue;
            }
            renames += 1;
            assert!(call.ends_with("= 0"), "{call}");
            // The file's bytes before its name ...
            assert!(
                (0..k).any(|j| calls[j].starts_with("fsync(") && synced(j, from)),
                "{to}: renamed from {from}, never synced"
            );
            // ... and its name before the next file's.
            let next = (k + 1..calls.len())
                .find(|&j| calls[j].starts_with("rename("))
                .unwrap_or(calls.len());
            assert!(
                (k + 1..next).any(|j| calls[j].starts_with("fsync(") && synced(j, &folder)),
                "{to}: the folder is not synced after the rename"
            );
        }
    }
    // campaign.json, scenario.toml, realizations.csv, summary.json,
    // checksums.json, the list, ... at the header and at the end.
    assert!(renames >= 10, "{renames} renames traced into {folder}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn requested_logs_are_written_or_their_absence_said() {
    let dir = temp_dir("logs");
    let s = campaign_file(&dir, "batched.toml", BATCHED);
    let full = dir.join("full");
    ok(run_campaign(&s, 3, &full, &["--log-realizations", "0,1"]));
    let log0 = std::fs::read(full.join("realization-0.mcap")).unwrap();

    // Interrupted once every realisation is recorded, before the logs.
    let cut = dir.join("cut");
    let stopped = run_campaign(
        &s,
        3,
        &cut,
        &["--log-realizations", "0,1", "--stop-after", "3"],
    );
    let said = stderr(&stopped);
    assert_eq!(stopped.status.code(), Some(75), "{said}");
    assert!(
        said.contains("every realisation recorded")
            && said.contains("the logs of realisations 0, 1 (`--log-realizations`) not written")
            && said.contains("`--resume`"),
        "{said}"
    );
    assert!(!cut.join("realization-0.mcap").exists());
    // A resume writes the missing log, the same bytes as the full run's.
    let resume = |logs: &str| {
        dfacs(&[
            "montecarlo",
            "--resume",
            cut.to_str().unwrap(),
            "--log-realizations",
            logs,
        ])
    };
    ok(resume("0"));
    assert_eq!(std::fs::read(cut.join("realization-0.mcap")).unwrap(), log0);
    assert!(!cut.join("realization-1.mcap").exists());
    // A log of another shard's realisation is not written, and said so.
    let shard = dir.join("shard");
    let out = ok(dfacs(&[
        "montecarlo",
        "--scenario",
        s.to_str().unwrap(),
        "--realizations",
        "3",
        "--out",
        shard.to_str().unwrap(),
        "--shard",
        "0/2",
        "--log-realizations",
        "0,1",
    ]));
    assert!(shard.join("realization-0.mcap").exists());
    assert!(!shard.join("realization-1.mcap").exists());
    let said = stderr(&out);
    assert!(
        said.contains("no log of realisation 1 (`--log-realizations`)"),
        "{said}"
    );
}

#[test]
fn crafted_campaign_counts_are_refused_before_anything_is_sized_by_them() {
    use dfacs::montecarlo::records::Checksum;
    use serde_json::{json, Value};
    let dir = temp_dir("crafted");
    let s = campaign_file(&dir, "batched.toml", BATCHED);
    let good = dir.join("good");
    ok(run_campaign(&s, 3, &good, &[]));
    // A copy of `good` whose campaign.json is edited, its checksum updated
    // (a crafted folder, not a damaged one).
    let crafted = |name: &str, key: &str, value: Value| -> PathBuf {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        for e in std::fs::read_dir(&good).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, d.join(p.file_name().unwrap())).unwrap();
            }
        }
        let mut header: Value = serde_json::from_str(&read(&d, "campaign.json")).unwrap();
        header[key] = value;
        let bytes = serde_json::to_vec_pretty(&header).unwrap();
        std::fs::write(d.join("campaign.json"), &bytes).unwrap();
        let mut sums: Value = serde_json::from_str(&read(&d, "checksums.json")).unwrap();
        sums["files"]["campaign.json"] = json!([Checksum::of(&bytes)]);
        std::fs::write(d.join("checksums.json"), sums.to_string()).unwrap();
        d
    };
    for (name, key, value, said) in [
        (
            "huge",
            "n_realizations",
            json!(1_000_000_000_000_000_000u64),
            "n_realizations = 1000000000000000000: expected 1 to 100000000",
        ),
        (
            "none",
            "n_realizations",
            json!(0),
            "n_realizations = 0: expected 1",
        ),
        (
            "shard",
            "shard",
            json!(format!("0/{}", "9".repeat(500))),
            "shard = `0/99999999",
        ),
    ] {
        let d = crafted(name, key, value);
        let merged = dfacs(&[
            "merge",
            d.to_str().unwrap(),
            "--out",
            dir.join(format!("{name}-merged")).to_str().unwrap(),
        ]);
        let resumed = dfacs(&["montecarlo", "--resume", d.to_str().unwrap(), "--quiet"]);
        for out in [merged, resumed] {
            let text = stderr(&out);
            assert_eq!(out.status.code(), Some(1), "{name}: {text}");
            assert!(
                text.contains("campaign.json") && text.contains(said) && text.len() < 1000,
                "{name}: {text}"
            );
        }
    }
    // An array's plan of 2^64 - 1 shards: merged from the shards that exist.
    let array = dir.join("array");
    std::fs::create_dir_all(&array).unwrap();
    let header: Value = serde_json::from_str(&read(&good, "campaign.json")).unwrap();
    let plan = json!({
        "scenario_name": header["scenario_name"],
        "scenario_hash": header["scenario_hash"],
        "n_realizations": 3,
        "seed": header["seed"],
        "shards": u64::MAX,
    });
    std::fs::write(array.join("plan.json"), plan.to_string()).unwrap();
    let out = dfacs(&[
        "merge",
        array.to_str().unwrap(),
        "--out",
        dir.join("array-merged").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    assert!(stderr(&out).contains("no shard of the array has started yet"));
    let plan = json!({ "n_realizations": 0, "shards": 1, "seed": 1, "scenario_name": "x", "scenario_hash": "y" });
    std::fs::write(array.join("plan.json"), plan.to_string()).unwrap();
    let out = dfacs(&[
        "merge",
        array.to_str().unwrap(),
        "--out",
        dir.join("m").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("plan.json: 0 realisations"),
        "{}",
        stderr(&out)
    );
}
