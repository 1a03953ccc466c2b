//! Files that are whole or absent: every writer of this crate writes to
//! `<path>.partial` and renames into place, so no half-written file ever
//! carries its final name.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// `<path>.partial`, where an unfinished file lives.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".partial");
    PathBuf::from(name)
}

/// Writes `bytes` to `path` via `path.partial`, `fsync` and a rename, so
/// no half-written file ever carries the final name.
pub fn write_whole(path: &Path, bytes: &[u8]) -> Result<()> {
    let partial = partial_path(path);
    let mut file = std::fs::File::create(&partial)
        .with_context(|| format!("cannot create {}", partial.display()))?;
    file.write_all(bytes)
        .and_then(|_| file.sync_all())
        .with_context(|| format!("cannot write {}", partial.display()))?;
    std::fs::rename(&partial, path)
        .with_context(|| format!("cannot rename {} to {}", partial.display(), path.display()))
}

/// The name of the lock file a run holds in its output folder.
pub const LOCK_FILE: &str = ".dfacs.lock";

/// An output folder held by one run until dropped: created, checked
/// writable, and locked against a second run (in this process or another,
/// on this machine or another sharing the file system) by an advisory
/// lock on `<dir>/.dfacs.lock`, which names its owner (host and process).
/// The operating system releases the lock when the owner ends, killed or
/// not, so a crashed run never blocks its folder.
#[must_use = "the folder is unlocked when the RunDir is dropped"]
#[derive(Debug)]
pub struct RunDir {
    file: Option<std::fs::File>,
    lock: PathBuf,
}

impl Drop for RunDir {
    fn drop(&mut self) {
        // Remove the file while still holding the lock, then release it.
        std::fs::remove_file(&self.lock).ok();
        drop(self.file.take());
    }
}

/// This machine's name, as the lock file records it.
fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "unknown host".into())
}

/// Creates `dir`, checks it is writable and locks it for this run, before
/// any simulation; a folder another live run holds is refused, naming it.
pub fn prepare_out_dir(dir: &Path) -> Result<RunDir> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("--out {}: cannot create the directory", dir.display()))?;
    let lock = dir.join(LOCK_FILE);
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&lock)
        .with_context(|| format!("--out {}: the directory is not writable", dir.display()))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            let owner = std::fs::read_to_string(&lock).unwrap_or_default();
            let owner = owner.trim();
            anyhow::bail!(
                "--out {}: another dfacs run ({}) is writing there: wait for it or choose \
                 another folder",
                dir.display(),
                if owner.is_empty() { "starting" } else { owner }
            );
        }
        Err(std::fs::TryLockError::Error(e)) => {
            return Err(e).with_context(|| {
                format!("--out {}: cannot lock {}", dir.display(), lock.display())
            })
        }
    }
    file.set_len(0)
        .and_then(|_| {
            file.write_all(format!("process {} on {}", std::process::id(), host()).as_bytes())
        })
        .with_context(|| format!("--out {}: the directory is not writable", dir.display()))?;
    Ok(RunDir {
        file: Some(file),
        lock,
    })
}

/// Refuses to write `kind`'s results (an experiment's name) into `dir` if
/// it holds another experiment's (`summary.json` says which), unless
/// `overwrite`. A folder of the same experiment is rewritten: re-running a
/// command replaces its own results.
pub fn check_owner(dir: &Path, kind: &str, overwrite: bool) -> Result<()> {
    if overwrite {
        return Ok(());
    }
    let Ok(text) = std::fs::read_to_string(dir.join("summary.json")) else {
        return Ok(());
    };
    let owner = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| {
            v.get("experiment")
                .and_then(|e| e.as_str())
                .map(String::from)
        });
    match owner {
        Some(o) if o == kind => Ok(()),
        Some(o) => anyhow::bail!(
            "--out {}: the folder holds the results of `{o}`: expected an empty folder or one \
             of `{kind}` (pass --overwrite to write over them; files of theirs this run does \
             not write stay)",
            dir.display()
        ),
        None => anyhow::bail!(
            "--out {}: the folder holds a summary.json that is not an experiment's: expected \
             an empty folder or one of `{kind}` (pass --overwrite to write over it)",
            dir.display()
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_whole_write_leaves_no_partial_and_replaces_the_old_file() {
        let dir = std::env::temp_dir().join(format!("dfacs-files-{}", std::process::id()));
        let _lock = prepare_out_dir(&dir).unwrap();
        let path = dir.join("a.csv");
        write_whole(&path, b"old").unwrap();
        write_whole(&path, b"new,1\n").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new,1\n");
        assert!(!partial_path(&path).exists());
        let e = format!(
            "{:#}",
            write_whole(&dir.join("no/such/b.csv"), b"").unwrap_err()
        );
        assert!(e.contains("b.csv.partial"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_folder_is_held_by_one_run_and_freed_when_it_ends() {
        let dir = std::env::temp_dir().join(format!("dfacs-lock-{}", std::process::id()));
        let held = prepare_out_dir(&dir).unwrap();
        let e = prepare_out_dir(&dir).unwrap_err().to_string();
        assert!(
            e.contains("another dfacs run") && e.contains(&std::process::id().to_string()),
            "{e}"
        );
        drop(held);
        assert!(!dir.join(LOCK_FILE).exists());
        // A lock file left behind (its owner killed) holds no lock: taken over.
        std::fs::write(dir.join(LOCK_FILE), "process 1 on elsewhere").unwrap();
        let again = prepare_out_dir(&dir).unwrap();
        drop(again);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_folder_of_another_experiment_is_refused_unless_overwritten() {
        let dir = std::env::temp_dir().join(format!("dfacs-owner-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        check_owner(&dir, "guidance", false).unwrap();
        std::fs::write(dir.join("summary.json"), r#"{"experiment": "crosstalk"}"#).unwrap();
        check_owner(&dir, "crosstalk", false).unwrap();
        let e = check_owner(&dir, "guidance", false)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("results of `crosstalk`") && e.contains("--overwrite"),
            "{e}"
        );
        check_owner(&dir, "guidance", true).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
