//! One task of a job array (`dfacs montecarlo --array K/M`, what
//! `scripts/slurm_montecarlo.sh` runs): the shard count of a campaign
//! folder is fixed by its plan, so a task can never start a new split.
//!
//! The first task that starts writes `<folder>/plan.json` ([`ArrayPlan`]:
//! the scenario's name and hash, N, the seed and the shard count M of its
//! array), atomically: it is written whole under a temporary name, then
//! linked to its final name, which fails if another task got there first,
//! so every task of the folder reads the same plan. Each task then runs,
//! or resumes, shard `K` of the plan's count in `<folder>/shard-K-of-M`.
//! A task of an array of another size (`sbatch --array=3` rerunning one
//! index sees an array of one task) runs the plan's shard `K` all the
//! same, with a note; a task whose index the plan has no shard for, or a
//! plan of another campaign (scenario, N or seed), is refused.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Context, MonteCarloError, Result};
use dfacs_output::error::Setting;
use dfacs_scenario::Scenario;
use serde::{Deserialize, Serialize};

/// The plan's file name in an array's folder.
pub const PLAN_FILE: &str = "plan.json";

/// What fixes an array's campaign and split (`plan.json`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ArrayPlan {
    /// The scenario's name.
    pub scenario_name: String,
    /// The hash of the scenario's canonical form ([`Scenario::hash`]).
    pub scenario_hash: String,
    /// Realisations of the whole campaign.
    pub n_realizations: u64,
    /// The campaign seed.
    pub seed: u64,
    /// How many shards the campaign is split into.
    pub shards: u64,
}

impl ArrayPlan {
    /// The directory of shard `k` in the array's folder `dir`.
    pub fn shard_dir(&self, dir: &Path, k: u64) -> PathBuf {
        dir.join(format!("shard-{k}-of-{}", self.shards))
    }
}

/// What one task runs: shard `shard` of the plan in `dir`, resumed if that
/// directory already holds the shard's campaign.
#[derive(Clone, Debug, PartialEq)]
pub struct ArrayTask {
    /// The plan of the array's folder (read, or written by this task).
    pub plan: ArrayPlan,
    /// `(K, M)`: the task's shard of the plan's count.
    pub shard: (u64, u64),
    /// The shard's directory.
    pub dir: PathBuf,
    /// Whether `dir` already holds the shard (its `campaign.json`): resume it.
    pub resume: bool,
    /// What the task should say: a task count that differs from the plan's.
    pub note: Option<String>,
}

/// Reads the plan of the array's folder `dir`, if it has one.
pub fn read_plan(dir: &Path) -> Result<Option<ArrayPlan>> {
    let path = dir.join(PLAN_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    let plan: ArrayPlan = serde_json::from_str(&text).map_err(|e| {
        MonteCarloError::Records(format!(
            "{}: not an array plan ({e}): expected the file the first task of the array wrote",
            path.display()
        ))
    })?;
    let n = plan.n_realizations;
    if !(1..=crate::MAX_REALIZATIONS).contains(&n) || plan.shards == 0 {
        return Err(MonteCarloError::Records(format!(
            "{}: {n} realisations in {} shards: expected 1 to {} realisations in at least one \
             shard (the file is damaged)",
            path.display(),
            plan.shards,
            crate::MAX_REALIZATIONS
        )));
    }
    Ok(Some(plan))
}

/// The shard directories of `plan` in the array's folder `dir` that hold
/// a campaign, by shard index: found by listing the folder, not by trying
/// every index of the plan's count (which its file states).
pub fn started_shards(dir: &Path, plan: &ArrayPlan) -> Result<Vec<PathBuf>> {
    let suffix = format!("-of-{}", plan.shards);
    let mut found: Vec<(u64, PathBuf)> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot list {}", dir.display()))?
        .filter_map(|entry| {
            let name = entry.ok()?.file_name().into_string().ok()?;
            let k: u64 = name
                .strip_prefix("shard-")?
                .strip_suffix(&suffix)?
                .parse()
                .ok()?;
            let shard = plan.shard_dir(dir, k);
            let canonical = shard.file_name()? == name.as_str();
            (canonical && k < plan.shards && shard.join("campaign.json").exists())
                .then_some((k, shard))
        })
        .collect();
    found.sort();
    Ok(found.into_iter().map(|(_, d)| d).collect())
}

/// Writes `plan` into `dir` unless a plan is there already; returns the
/// plan that is there now (this one, or the one another task wrote first).
fn write_plan_once(dir: &Path, plan: &ArrayPlan) -> Result<ArrayPlan> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("--out {}: cannot create the directory", dir.display()))?;
    let path = dir.join(PLAN_FILE);
    // A name of this writer's own (tasks of one process are threads).
    static WRITERS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let writer = WRITERS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{PLAN_FILE}.{}.{writer}", std::process::id()));
    let text = serde_json::to_string_pretty(plan)? + "\n";
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(text.as_bytes())?;
        f.sync_all()
    });
    written.with_context(|| format!("cannot write {}", tmp.display()))?;
    // A hard link fails if the name exists: of two tasks starting at once,
    // one plan wins and both read it.
    let linked = std::fs::hard_link(&tmp, &path);
    std::fs::remove_file(&tmp).ok();
    match linked {
        Ok(()) => {
            if let Ok(d) = std::fs::File::open(dir) {
                d.sync_all().ok();
            }
            Ok(plan.clone())
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => read_plan(dir)?
            .ok_or_else(|| MonteCarloError::Records(format!("{}: vanished", path.display()))),
        Err(e) => Err(e).with_context(|| format!("cannot write {}", path.display())),
    }
}

/// Resolves task `task` of a job array into the array's folder `dir`, for
/// `n` realisations of `scenario`'s campaign with `seed` (default: the
/// campaign's): the first task writes the plan with `tasks` shards (the
/// array's size); later tasks read it. `tasks` may be `None` when the
/// plan exists (a rerun of chosen indices, whose array size is not the
/// campaign's). Refused: a plan of another campaign, a task index the
/// plan has no shard for, no plan and no `tasks`.
pub fn resolve(
    dir: &Path,
    scenario: &Scenario,
    n: u64,
    seed: Option<u64>,
    task: u64,
    tasks: Option<u64>,
) -> Result<ArrayTask> {
    let Some(campaign) = scenario.montecarlo() else {
        return Err(MonteCarloError::Records(format!(
            "{}: no [montecarlo] section: expected a campaign (see the Monte Carlo section of GUIDE.md)",
            scenario.source()
        )));
    };
    let refuse = |message: String| {
        MonteCarloError::Setting(Setting::new(
            "array",
            match tasks {
                Some(m) => format!("{task}/{m}"),
                None => task.to_string(),
            },
            message,
        ))
    };
    if let Some(m) = tasks {
        if m == 0 || task >= m {
            return Err(refuse("expected K/M with 0 <= K < M".into()));
        }
    }
    let wanted = |shards: u64| ArrayPlan {
        scenario_name: scenario.name().to_string(),
        scenario_hash: scenario.hash(),
        n_realizations: n,
        seed: seed.unwrap_or(campaign.seed),
        shards,
    };
    let plan = match (read_plan(dir)?, tasks) {
        (Some(plan), _) => plan,
        (None, Some(m)) => write_plan_once(dir, &wanted(m))?,
        (None, None) => {
            return Err(refuse(format!(
                "{} has no {PLAN_FILE} yet, so the shard count is not fixed: expected K/M \
                 (M the number of shards of the campaign)",
                dir.display()
            )))
        }
    };
    let path = dir.join(PLAN_FILE);
    let mine = wanted(plan.shards);
    if plan != mine {
        return Err(refuse(format!(
            "{} is the plan of another campaign (scenario {} {}, {} realisations, seed {}): \
             expected this one's (scenario {} {}, {} realisations, seed {}); a new campaign \
             needs a new folder",
            path.display(),
            plan.scenario_name,
            plan.scenario_hash,
            plan.n_realizations,
            plan.seed,
            mine.scenario_name,
            mine.scenario_hash,
            mine.n_realizations,
            mine.seed
        )));
    }
    if task >= plan.shards {
        return Err(refuse(format!(
            "{} splits the campaign into {} shards (fixed by its first task): expected a task \
             index below {}; another split needs a new folder",
            path.display(),
            plan.shards,
            plan.shards
        )));
    }
    let note = tasks.filter(|&m| m != plan.shards).map(|m| {
        format!(
            "montecarlo: task {task} of an array of {m}: {} splits the campaign into {} \
             shards: running shard {task}/{}",
            path.display(),
            plan.shards,
            plan.shards
        )
    });
    let shard_dir = plan.shard_dir(dir, task);
    Ok(ArrayTask {
        resume: shard_dir.join("campaign.json").is_file(),
        shard: (task, plan.shards),
        dir: shard_dir,
        plan,
        note,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(seed: u64) -> Scenario {
        let text = format!(
            "{}\n[montecarlo]\nseed = {seed}\nwork = [\"isolation_residual\"]\n",
            dfacs_scenario::NOMINAL_TOML
        );
        Scenario::from_toml("array.toml", &text).expect("a campaign")
    }

    fn folder(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("dfacs-array-{name}-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        dir
    }

    #[test]
    fn the_first_task_fixes_the_split_and_a_rerun_of_one_index_keeps_it() {
        let dir = folder("split");
        let s = scenario(3);
        let first = resolve(&dir, &s, 12, None, 1, Some(4)).unwrap();
        assert_eq!(first.shard, (1, 4));
        assert_eq!(first.dir, dir.join("shard-1-of-4"));
        assert!(!first.resume && first.note.is_none());
        assert_eq!(read_plan(&dir).unwrap().unwrap().shards, 4);
        // `sbatch --array=0` again: an array of one task.
        let rerun = resolve(&dir, &s, 12, None, 0, Some(1)).unwrap();
        assert_eq!(rerun.shard, (0, 4));
        assert_eq!(rerun.dir, dir.join("shard-0-of-4"));
        assert!(rerun.note.unwrap().contains("running shard 0/4"));
        // `sbatch --array=3`: the index alone.
        assert_eq!(resolve(&dir, &s, 12, None, 3, None).unwrap().shard, (3, 4));
        // An existing shard directory is resumed.
        std::fs::create_dir_all(dir.join("shard-3-of-4")).unwrap();
        std::fs::write(dir.join("shard-3-of-4/campaign.json"), "{}").unwrap();
        assert!(resolve(&dir, &s, 12, None, 3, None).unwrap().resume);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_task_outside_the_plan_or_of_another_campaign_is_refused() {
        let dir = folder("refuse");
        let s = scenario(3);
        let no_plan = resolve(&dir, &s, 12, None, 2, None)
            .unwrap_err()
            .to_string();
        assert!(no_plan.contains("no plan.json yet"), "{no_plan}");
        assert!(!dir.join(PLAN_FILE).exists());
        resolve(&dir, &s, 12, None, 0, Some(4)).unwrap();
        let beyond = resolve(&dir, &s, 12, None, 5, Some(8))
            .unwrap_err()
            .to_string();
        assert!(
            beyond.contains("into 4 shards") && beyond.contains("below 4"),
            "{beyond}"
        );
        for (n, seed, s) in [
            (13, None, s.clone()),
            (12, Some(9), s.clone()),
            (12, None, scenario(4)),
        ] {
            let other = resolve(&dir, &s, n, seed, 0, Some(4))
                .unwrap_err()
                .to_string();
            assert!(other.contains("another campaign"), "{other}");
        }
        // The plan is what the first task wrote.
        assert_eq!(read_plan(&dir).unwrap().unwrap().seed, 3);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn tasks_starting_at_once_agree_on_one_plan() {
        let dir = folder("race");
        let s = scenario(3);
        let plans: Vec<ArrayPlan> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..8u64)
                .map(|k| {
                    let (dir, s) = (&dir, &s);
                    // Arrays of two sizes race for the folder.
                    scope.spawn(move || {
                        let m = if k % 2 == 0 { 8 } else { 16 };
                        resolve(dir, s, 100, None, k, Some(m)).unwrap().plan
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert!(plans.windows(2).all(|w| w[0] == w[1]), "{plans:?}");
        assert_eq!(read_plan(&dir).unwrap().unwrap(), plans[0]);
        std::fs::remove_dir_all(&dir).ok();
    }
}
