//! The shipped job-array script on a real Slurm: `scripts/slurm_local.sh`
//! installs Slurm and munge from the distribution's packages and starts a
//! single-node cluster on localhost; an array of four tasks runs a small
//! time-domain campaign, one task's dfacs process is SIGKILLed mid-run,
//! its index is resubmitted the way users do (`sbatch --array=1` with the
//! same arguments), once cancelled by `scancel` while it steps (SIGTERM: a
//! clean stop) and once to the end, and a merge job chained with `afterok`
//! writes files byte-identical to one process's run.
//!
//! Needs root and apt-get (and the network, the first time, for the
//! packages): without them it says why and is skipped, except under
//! `CI=true`, where it must run.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

const DFACS: &str = env!("CARGO_BIN_EXE_dfacs");

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Why this machine cannot run a Slurm cluster, if it cannot.
fn cannot_run() -> Option<String> {
    let uid = Command::new("id").arg("-u").output().ok()?;
    if String::from_utf8_lossy(&uid.stdout).trim() != "0" {
        return Some("not root: cannot install or start Slurm".into());
    }
    let apt = Command::new("sh")
        .args(["-c", "command -v apt-get"])
        .output()
        .ok()?;
    if !apt.status.success() {
        return Some("no apt-get: cannot install Slurm".into());
    }
    None
}

/// The cluster of `scripts/slurm_local.sh`, up while this lives: the script
/// runs a command that waits for the `keep` file to go (or this process to
/// end); dropping the cluster removes it, and the script stops the daemons
/// it started.
struct Cluster {
    script: Child,
    keep: PathBuf,
    conf: PathBuf,
}

impl Cluster {
    fn start(state: &Path) -> Cluster {
        std::fs::create_dir_all(state).unwrap();
        let keep = state.join("keep");
        let ready = state.join("ready");
        std::fs::write(&keep, "").unwrap();
        std::fs::remove_file(&ready).ok();
        let log = std::fs::File::create(state.join("slurm_local.log")).unwrap();
        // Also ends if this test process dies without dropping the cluster.
        let wait = format!(
            "touch '{}'; while [ -e '{}' ] && kill -0 {} 2>/dev/null; do sleep 0.2; done",
            ready.display(),
            keep.display(),
            std::process::id()
        );
        let script = Command::new("bash")
            .arg(root().join("scripts/slurm_local.sh"))
            .arg(state)
            .args(["bash", "-c", &wait])
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .expect("bash runs scripts/slurm_local.sh");
        let mut cluster = Cluster {
            script,
            keep,
            conf: state.join("slurm.conf"),
        };
        let start = Instant::now();
        while !ready.exists() {
            if let Some(status) = cluster.script.try_wait().unwrap() {
                let log = std::fs::read_to_string(state.join("slurm_local.log")).unwrap();
                panic!("scripts/slurm_local.sh ended ({status}) before the node was idle:\n{log}");
            }
            assert!(
                start.elapsed() < Duration::from_secs(600),
                "no idle node after 600 s"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        eprintln!(
            "slurm: cluster up in {:.1} s (packages included)",
            start.elapsed().as_secs_f64()
        );
        cluster
    }

    /// A Slurm client command on this cluster.
    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    fn run(&self, program: &str, args: &[&str]) -> String {
        let out = self.command(program).args(args).output().unwrap();
        assert!(
            out.status.success(),
            "{program} {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    }

    /// Waits until job `id` (all its array tasks) has left the queue.
    fn wait(&self, id: &str) {
        let start = Instant::now();
        loop {
            let queued = self.run("squeue", &["-h", "-j", id, "-o", "%i %T"]);
            if queued.trim().is_empty() {
                return;
            }
            assert!(
                start.elapsed() < Duration::from_secs(600),
                "job {id} still queued after 600 s: {queued}"
            );
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    /// The final state of each task of job `id` (`COMPLETED`, `FAILED`),
    /// by task index, from the controller (no accounting database needed:
    /// it keeps finished jobs for MinJobAge).
    fn states(&self, id: &str) -> Vec<(String, String)> {
        let text = self.run("scontrol", &["show", "job", "-o", id]);
        let mut states: Vec<(String, String)> = text
            .lines()
            .map(|line| {
                let field = |name: &str| {
                    line.split_whitespace()
                        .find_map(|w| w.strip_prefix(name))
                        .unwrap_or("")
                        .to_string()
                };
                (field("ArrayTaskId="), field("JobState="))
            })
            .collect();
        states.sort();
        states
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let start = Instant::now();
        std::fs::remove_file(&self.keep).ok();
        let status = self.script.wait();
        eprintln!(
            "slurm: scripts/slurm_local.sh stopped its daemons in {:.1} s ({status:?})",
            start.elapsed().as_secs_f64()
        );
    }
}

/// Four shards of two realisations, a couple of seconds of stepping each.
const CAMPAIGN: &str = r#"
[montecarlo]
seed = 31
work = ["noise_rms"]
outputs = ["tm1_x", "F_y1"]
band_hz = [0.05, 1.0]
duration_s = 100000.0
settle_s = 100.0
segment_len = 256
batch = 1

[[montecarlo.dispersion]]
path = "noise.thrust.force_floor_n_per_sqrt_hz[0]"
distribution = "log_uniform"
low = 1.0e-7
high = 4.0e-7
"#;

fn ok(out: Output, what: &str) -> Output {
    assert!(
        out.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn a_job_array_survives_a_killed_task_and_merges_to_one_process_run() {
    if let Some(why) = cannot_run() {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "tests/slurm.rs must run under CI: {why}"
        );
        eprintln!("skipped: {why}");
        return;
    }
    let begin = Instant::now();
    let base = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("slurm-test");
    std::fs::remove_dir_all(&base).ok();
    std::fs::create_dir_all(&base).unwrap();
    let scenario = base.join("campaign.toml");
    std::fs::write(
        &scenario,
        format!("{}\n{CAMPAIGN}", dfacs_scenario::NOMINAL_TOML),
    )
    .unwrap();
    let out = base.join("mc");
    let n = "8";
    let cluster = Cluster::start(&base.join("cluster"));
    let script = root().join("scripts/slurm_montecarlo.sh");
    let submit = |array: &str| -> String {
        let id = cluster.run(
            "sbatch",
            &[
                "--parsable",
                &format!("--array={array}"),
                // Two tasks at a time on the two-core test machine.
                "--cpus-per-task=1",
                &format!("--chdir={}", base.display()),
                &format!("--output={}/task-%A_%a.log", base.display()),
                &format!("--export=ALL,DFACS={DFACS}"),
                script.to_str().unwrap(),
                scenario.to_str().unwrap(),
                n,
                out.to_str().unwrap(),
            ],
        );
        id.trim().to_string()
    };
    let job = submit("0-3");

    // The dfacs process of shard 1's task once it steps (its lock names
    // it), other than `previous`.
    let shard1 = out.join("shard-1-of-4");
    let stepping = |previous: Option<&str>| -> String {
        let start = Instant::now();
        loop {
            let lock = std::fs::read_to_string(shard1.join(".dfacs.lock")).unwrap_or_default();
            let pid = lock
                .strip_prefix("process ")
                .and_then(|r| r.split_whitespace().next())
                .filter(|p| Some(*p) != previous && Path::new("/proc").join(p).exists())
                .map(str::to_string);
            if let Some(pid) = pid.filter(|_| shard1.join("checksums.json").exists()) {
                return pid;
            }
            assert!(
                start.elapsed() < Duration::from_secs(600),
                "shard 1's task never started"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    };
    // Task 1's dfacs: SIGKILL, as a lost node or the out-of-memory killer would.
    let pid = stepping(None);
    std::thread::sleep(Duration::from_millis(500));
    let kill = Command::new("kill").args(["-KILL", &pid]).status().unwrap();
    assert!(kill.success(), "kill -KILL {pid}");
    cluster.wait(&job);
    eprintln!(
        "slurm: the array of four tasks done at {:.1} s",
        begin.elapsed().as_secs_f64()
    );
    let states = cluster.states(&job);
    assert_eq!(
        states,
        [
            ("0".to_string(), "COMPLETED".to_string()),
            ("1".into(), "FAILED".into()),
            ("2".into(), "COMPLETED".into()),
            ("3".into(), "COMPLETED".into()),
        ],
        "{states:?}"
    );
    // Without the killed task's rows a merge says so, and writes nothing.
    let merged = out.join("merged");
    let missing = Command::new(DFACS)
        .args([
            "merge",
            out.to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let says = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(missing.status.code(), Some(3), "{says}");
    assert!(
        says.contains("shard 1/4") && says.contains("--array=1"),
        "{says}"
    );

    // A resubmission of index 1 cancelled while it steps (scancel: SIGTERM,
    // then SIGKILL after KillWait, 5 s here): dfacs stops at once, its
    // files complete, and says so in the task's log.
    let cancelled = submit("1");
    stepping(Some(&pid));
    let sent = Instant::now();
    cluster.run("scancel", &[&cancelled]);
    cluster.wait(&cancelled);
    eprintln!(
        "slurm: scancel to the task gone from the queue: {:.2} s",
        sent.elapsed().as_secs_f64()
    );
    assert_eq!(
        cluster.states(&cancelled),
        [("1".into(), "CANCELLED".into())]
    );
    let log = std::fs::read_to_string(base.join(format!("task-{cancelled}_1.log"))).unwrap();
    assert!(
        log.contains("interrupted: 0 of 2 realisations recorded"),
        "{log}"
    );

    // The index resubmitted alone again, then the merge as a job after it.
    let rerun = submit("1");
    let merge = cluster.run(
        "sbatch",
        &[
            "--parsable",
            &format!("--dependency=afterok:{rerun}"),
            &format!("--output={}/merge-%j.log", base.display()),
            "--wrap",
            &format!("{DFACS} merge {} --out {}", out.display(), merged.display()),
        ],
    );
    let merge = merge.trim().to_string();
    cluster.wait(&merge);
    eprintln!(
        "slurm: the rerun of task 1 and the merge job done at {:.1} s",
        begin.elapsed().as_secs_f64()
    );
    assert_eq!(cluster.states(&rerun), [("1".into(), "COMPLETED".into())]);
    let merge_state = cluster.states(&merge);
    assert_eq!(merge_state[0].1, "COMPLETED", "{merge_state:?}");
    // The rerun resumed the planned shard: no other split was started.
    let mut made: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    made.sort();
    assert_eq!(
        made,
        [
            "merged",
            "plan.json",
            "shard-0-of-4",
            "shard-1-of-4",
            "shard-2-of-4",
            "shard-3-of-4"
        ]
    );
    drop(cluster);

    let whole = base.join("whole");
    ok(
        Command::new(DFACS)
            .args(["montecarlo", "--scenario", scenario.to_str().unwrap()])
            .args([
                "--realizations",
                n,
                "--quiet",
                "--out",
                whole.to_str().unwrap(),
            ])
            .output()
            .unwrap(),
        "the campaign in one process",
    );
    for file in ["realizations.csv", "summary.json"] {
        let (a, b) = (
            std::fs::read(whole.join(file)).unwrap(),
            std::fs::read(merged.join(file)).unwrap(),
        );
        assert!(
            a == b,
            "{file}: the merge of the array differs from one run"
        );
    }
    eprintln!(
        "slurm: the whole test took {:.1} s",
        begin.elapsed().as_secs_f64()
    );
    std::fs::remove_dir_all(&base).ok();
}
