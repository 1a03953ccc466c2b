//! End-to-end runs of the experiments through the `dfacs` binary: what is
//! the command line's. Byte-identical outputs for the same seed and any
//! `--threads`, the MCAP logs read back (and `dfacs asd` on them), an
//! unwritable `--out` failing first, Ctrl-C finishing the logs marked
//! interrupted, and a scheme run alone. The paper's physical claims of
//! E1-E8 are measured on the library's typed reports in
//! `crates/experiments/tests/claims.rs`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn dfacs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dfacs"))
        .args(args)
        .output()
        .expect("the dfacs binary runs")
}

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dfacs-exp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn run(experiment: &str, dir: &Path, extra: &[&str]) -> Value {
    let mut args = vec![experiment, "--out", dir.to_str().unwrap(), "--quiet"];
    args.extend_from_slice(extra);
    let out = dfacs(&args);
    assert!(
        out.status.success(),
        "{experiment} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn same_seed_gives_the_same_bytes_for_any_thread_count() {
    let a = out_dir("det-a");
    let b = out_dir("det-b");
    let common = ["--duration-s", "1500", "--seed", "5", "--log-rate-hz", "1"];
    let mut args_a = common.to_vec();
    args_a.extend(["--threads", "1"]);
    let mut args_b = common.to_vec();
    args_b.extend(["--threads", "2"]);
    run("force-injection", &a, &args_a);
    run("force-injection", &b, &args_b);
    for file in [
        "simple.mcap",
        "optimal.mcap",
        "optimal-no-lever.mcap",
        "asd.csv",
        "summary.json",
        "asd_F_y1.svg",
    ] {
        let (x, y) = (
            std::fs::read(a.join(file)).unwrap(),
            std::fs::read(b.join(file)).unwrap(),
        );
        assert!(x == y, "{file} differs between --threads 1 and 2");
    }
    assert!(!a.join("simple.mcap.partial").exists());

    // `dfacs asd` on the 1 Hz log (settling left out, as in the run) gives
    // the run's full-rate asd.csv below 0.3 Hz, the log filter's passband.
    let log_csv = a.join("log_F_y1.csv");
    let out = dfacs(&[
        "asd",
        a.join("simple.mcap").to_str().unwrap(),
        "--topic",
        "/dfacs/commands",
        "--field",
        "F_y1",
        "--out",
        log_csv.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("(settling) left out"), "{err}");
    let table = |path: &Path| -> (Vec<String>, Vec<Vec<f64>>) {
        let text = std::fs::read_to_string(path).unwrap();
        let mut lines = text.lines();
        let header = lines.next().unwrap().split(',').map(String::from).collect();
        let rows = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        (header, rows)
    };
    let (_, log) = table(&log_csv);
    let (header, full) = table(&a.join("asd.csv"));
    let col = header.iter().position(|h| h == "simple__F_y1").unwrap();
    assert!(header
        .iter()
        .all(|h| h.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')));
    // Bins of the log's coarser spectrum between 0.05 and 0.3 Hz (away from
    // the 10-30 mHz lines), each against the full-rate bins it spans.
    let df = log[1][0] - log[0][0];
    let ratios: Vec<f64> = log
        .iter()
        .filter(|r| r[0] >= 0.05 && r[0] <= 0.3)
        .map(|r| {
            let near: Vec<f64> = full
                .iter()
                .filter(|g| (g[0] - r[0]).abs() <= 0.5 * df)
                .map(|g| g[col] * g[col])
                .collect();
            r[1] * r[1] / (near.iter().sum::<f64>() / near.len() as f64)
        })
        .collect();
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    assert!(ratios.len() >= 20, "{}", ratios.len());
    assert!((mean - 1.0).abs() < 0.15, "log / full-rate PSD {mean}");
}

/// An uncompressed (`--log-compression none`) torque-injection log at 2 Hz,
/// read back as any MCAP reader would.
#[test]
fn logs_read_back_with_every_topic_and_schema() {
    let dir = out_dir("mcap");
    let s = run(
        "torque-injection",
        &dir,
        &[
            "--duration-s",
            "1000",
            "--schemes",
            "optimal",
            "--log-rate-hz",
            "2",
            "--log-compression",
            "none",
        ],
    );
    let path = dir.join("optimal.mcap");
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section present");
    let topics: Vec<&str> = summary
        .channels
        .values()
        .map(|c| c.topic.as_str())
        .collect();
    for t in [
        "/dfacs/commands",
        "/dfacs/tm1",
        "/dfacs/tm2",
        "/dfacs/spacecraft",
        "/dfacs/sensors",
        "/dfacs/control_errors",
        "/dfacs/injections",
        "/dfacs/events",
    ] {
        assert!(topics.contains(&t), "{t} missing from {topics:?}");
    }
    for channel in summary.channels.values() {
        let schema = channel.schema.as_ref().expect("every channel has a schema");
        assert_eq!(schema.encoding, "protobuf");
        let events = channel.topic == "/dfacs/events";
        assert!(
            schema.name.starts_with("dfacs.") || (events && schema.name == "foxglove.Log"),
            "{}",
            schema.name
        );
    }
    let stats = summary.stats.as_ref().unwrap();
    // The metadata says how the loop was sampled: 2 Hz from 10 Hz, through
    // the anti-alias filter, whose delay ends the log before the run.
    let meta = dfacs::output::mcap::read_metadata(&path).unwrap();
    let num = |k: &str| -> f64 { meta[k].parse().unwrap() };
    assert_eq!(num("settling_s"), s["settling_s"].as_f64().unwrap());
    assert_eq!((num("dt_s"), num("log_rate_hz")), (0.1, 2.0));
    assert_eq!(num("duration_s"), 1000.0);
    assert_eq!(meta["log_compression"], "none");
    assert!(summary
        .chunk_indexes
        .iter()
        .all(|c| c.compression.is_empty()));
    assert_eq!(
        (num("log_filter_passband_hz"), num("log_filter_stopband_hz")),
        (0.6, 1.0)
    );
    let loop_steps = num("loop_steps") as u64;
    let delay_steps = (num("log_filter_delay_s") / 0.1).round() as u64;
    // Settling plus 1000 s at 10 Hz (and the run's two extra steps).
    let steps = (s["settling_s"].as_f64().unwrap() / 0.1).round() as u64 + 10_000;
    assert!((steps..steps + 3).contains(&loop_steps), "{loop_steps}");
    // Sample q is the loop at step 5 q, emitted with step 5 q + delay.
    let samples = (loop_steps - 1 - delay_steps) / 5 + 1;
    assert_eq!(num("steps") as u64, samples);
    // Seven topics of samples, and three events: start, settling, end.
    assert_eq!(stats.message_count, 7 * samples + 3);
    // Every channel's sequence counts its messages; times are 0.5 s apart.
    let mut next: std::collections::BTreeMap<u16, u32> = Default::default();
    let mut last = 0u64;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let m = message.unwrap();
        assert!(m.log_time >= last, "log times are ordered");
        assert_eq!(m.log_time, m.publish_time);
        last = m.log_time;
        let seq = next.entry(m.channel.id).or_default();
        assert_eq!(m.sequence, *seq, "{} has a gap", m.channel.topic);
        if m.channel.topic != "/dfacs/events" {
            assert_eq!(m.log_time, u64::from(*seq) * 500_000_000);
        }
        *seq += 1;
    }
    assert_eq!(next.len(), 8);
    assert_eq!(
        next.values().filter(|&&n| u64::from(n) == samples).count(),
        7
    );
    // The Foxglove layout next to the log plots fields the log has.
    // It is the layout of a run of the three torque sines: their inputs'
    // panels and no other injection's.
    let text = std::fs::read_to_string(dir.join("foxglove-layout.json")).unwrap();
    let layout: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(layout["layout"], "Tab!dfacs");
    let torques = ["inj_N_X", "inj_N_Y", "inj_N_Z"];
    assert_eq!(text, dfacs::output::foxglove::layout_text(&torques));
    for (topic, field) in dfacs::output::foxglove::layout_paths(&torques) {
        let (t, v) = dfacs::output::mcap::read_field(&path, topic, field).unwrap();
        assert_eq!((t.len() as u64, v.len() as u64), (samples, samples));
    }
    // `dfacs asd` reads a logged field back into a spectrum.
    let csv = dir.join("field_asd.csv");
    let out = dfacs(&[
        "asd",
        path.to_str().unwrap(),
        "--topic",
        "/dfacs/commands",
        "--field",
        "N_z2",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("freq_hz,asd"), "{text:.100}");
}

#[test]
fn unwritable_out_fails_before_simulating() {
    let out = dfacs(&[
        "force-injection",
        "--out",
        "/proc/dfacs-cannot-write-here",
        "--quiet",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--out /proc/dfacs-cannot-write-here"), "{err}");
}

#[test]
fn ctrl_c_finishes_the_logs_marked_interrupted() {
    let dir = out_dir("interrupt");
    let mut child = Command::new(env!("CARGO_BIN_EXE_dfacs"))
        .args([
            "guidance",
            "--out",
            dir.to_str().unwrap(),
            "--quiet",
            "--schemes",
            "optimal",
            // Long enough never to finish before the interrupt, short
            // enough for the memory check (5e7 steps of 10 outputs, 4 GB).
            "--duration-s",
            "5000000",
        ])
        .spawn()
        .unwrap();
    // Let it start writing, then interrupt it as a terminal's Ctrl-C would.
    let partial = dir.join("optimal.mcap.partial");
    for _ in 0..200 {
        if partial.exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let sent = std::time::Instant::now();
    let exit = child.wait().unwrap();
    eprintln!(
        "SIGINT to exit of guidance: {:.3} s",
        sent.elapsed().as_secs_f64()
    );
    assert_eq!(
        exit.code(),
        Some(75),
        "an interrupted run exits with the status of an interruption"
    );
    let path = dir.join("optimal.mcap");
    let bytes = std::fs::read(&path).expect("the interrupted log is finished under its name");
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a valid, indexed MCAP file");
    assert!(summary.stats.unwrap().message_count > 0);
    let status = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .filter_map(|r| match r.unwrap() {
            mcap::records::Record::Metadata(m) if m.name == "dfacs" => {
                m.metadata.get("status").cloned()
            }
            _ => None,
        })
        .next();
    assert_eq!(status.as_deref(), Some("interrupted"));
    // The run is too short for spectra, so no summary claims to be complete.
    if let Ok(text) = std::fs::read_to_string(dir.join("summary.json")) {
        assert!(text.contains("\"status\": \"interrupted\""), "{text:.300}");
    }
}

#[test]
fn a_scheme_that_never_commands_an_output_runs_alone() {
    // The simple scheme never commands F_z1: alone, its F_z1 is identically
    // zero, gets no plot and is named in the summary instead of failing.
    let dir = out_dir("simple-alone");
    let s = run(
        "force-injection",
        &dir,
        &["--schemes", "simple", "--duration-s", "2000"],
    );
    assert_eq!(
        s["not_plotted_identically_zero"],
        serde_json::json!(["F_z1"])
    );
    assert!(!dir.join("asd_F_z1.svg").exists());
    assert!(dir.join("asd_F_y1.svg").is_file());
}

#[test]
fn the_other_subcommands_map_their_flags() {
    // E5-E8 run as library calls in crates/experiments/tests/claims.rs;
    // here their flags reach the library, refused before any simulation.
    let dir = out_dir("flags");
    let out = dir.to_str().unwrap();
    for (args, expected) in [
        (
            // --duration-s is E7's experiments.estimator.duration_s.
            vec!["estimator-run", "--duration-s", "100"],
            "experiments.estimator.duration_s = 100 (set by --duration-s): expected at least four periods of the 0.0001 Hz injection",
        ),
        (
            vec!["crosstalk", "--points", "1"],
            "--points 1: expected between 2 and 100000",
        ),
    ] {
        let mut all = args.clone();
        all.extend(["--out", out, "--quiet"]);
        let result = dfacs(&all);
        let err = String::from_utf8_lossy(&result.stderr);
        assert!(!result.status.success(), "{args:?} succeeded");
        assert!(err.contains(expected), "{args:?}: {err}");
    }
    // A flag a subcommand would ignore is not one of its flags: absent from
    // its --help and refused by name.
    for (sub, flag) in [
        ("jitter-requirement", "--schemes"),
        ("jitter-requirement", "--log-rate-hz"),
        ("estimator-run", "--threads"),
        ("crosstalk", "--seed"),
        ("crosstalk", "--duration-s"),
        ("crosstalk", "--log-rate-hz"),
        ("opening-angle", "--duration-s"),
        ("opening-angle", "--opening-angle-deg"),
        ("opening-angle", "--log-compression"),
        ("opening-angle", "--threads"),
        ("opening-angle", "--schemes"),
    ] {
        let help = dfacs(&[sub, "--help"]);
        assert!(
            !String::from_utf8_lossy(&help.stdout).contains(&format!("{flag} ")),
            "{sub} --help lists {flag}"
        );
        let result = dfacs(&[sub, flag, "1", "--out", out, "--quiet"]);
        let err = String::from_utf8_lossy(&result.stderr);
        assert!(!result.status.success(), "{sub} {flag} succeeded");
        assert!(
            err.contains(&format!("unexpected argument '{flag}'")),
            "{sub} {flag}: {err}"
        );
    }
}

/// The closing summary of `dfacs opening-angle` and `dfacs crosstalk` gives
/// the claim's verdict and figures exactly as the library computes them
/// from the same run (the line `dfacs reproduce` prints).
#[test]
fn summaries_give_the_claims_the_library_computes() {
    use dfacs::experiments::{crosstalk, opening_angle, RunConfig};
    let scenario = dfacs::scenario::Scenario::nominal();
    for (experiment, extra) in [
        ("opening-angle", vec![]),
        ("crosstalk", vec!["--points", "20"]),
    ] {
        let dir = out_dir(&format!("summary-{experiment}"));
        let mut args = vec![experiment, "--out", dir.to_str().unwrap()];
        args.extend(extra);
        let out = dfacs(&args);
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{stderr}");
        let lib_dir = out_dir(&format!("summary-{experiment}-lib"));
        let config = RunConfig::new(&lib_dir);
        let claim = match experiment {
            "opening-angle" => {
                dfacs::reproduce::e8(&opening_angle::run(&scenario, &config).unwrap())
            }
            _ => dfacs::reproduce::e6(&crosstalk::run(&scenario, &config, 20).unwrap()),
        };
        let line = format!("  {}", claim.line());
        assert!(
            stderr.lines().any(|l| l == line),
            "{experiment}: `{line}` not in\n{stderr}"
        );
        std::fs::remove_dir_all(&dir).ok();
        std::fs::remove_dir_all(&lib_dir).ok();
    }
}
