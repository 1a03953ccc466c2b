//! Files that are whole or absent, and folders that hold one run's files.
//!
//! Every writer of this crate writes to `<path>.partial` and renames into
//! place, so no half-written file ever carries its final name. A run's
//! folder ([`RunDir`]) is locked against a second run and lists the files
//! its runs wrote in `.dfacs.files`, so the next run that replaces its
//! results ([`RunDir::replace_previous`]) removes them all, not only the
//! ones it writes again: a folder never mixes two runs' files.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::error::{OutputError, Result};

/// `<path>.partial`, where an unfinished file lives.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".partial");
    PathBuf::from(name)
}

/// Makes the entries of the folder `path` goes into durable (an `fsync` of
/// the folder): once it returns, a rename into it or a file created there
/// survives a power loss, so a list that names a file (`checksums.json`,
/// `.dfacs.files`) is never ahead of the file on disk.
pub fn sync_parent(path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|source| OutputError::Io {
            action: "sync the folder of",
            path: path.to_path_buf(),
            source,
        })
}

/// Writes `bytes` to `path` via `path.partial`, `fsync`, a rename and an
/// `fsync` of the folder, so no half-written file ever carries the final
/// name and the rename is on disk when it returns.
pub fn write_whole(path: &Path, bytes: &[u8]) -> Result<()> {
    record_output(path)?;
    let partial = partial_path(path);
    let mut file = std::fs::File::create(&partial).map_err(|source| OutputError::Io {
        action: "create",
        path: partial.clone(),
        source,
    })?;
    if let Err(source) = file.write_all(bytes).and_then(|_| file.sync_all()) {
        // A half-written `.partial` (a full disk) would only keep the
        // space: it goes, and the file keeps its previous version if any.
        drop(file);
        std::fs::remove_file(&partial).ok();
        return Err(OutputError::Io {
            action: "write",
            path: partial,
            source,
        });
    }
    std::fs::rename(&partial, path).map_err(|source| OutputError::Rename {
        from: partial.clone(),
        to: path.to_path_buf(),
        source,
    })?;
    sync_parent(path)
}

/// The name of the lock file a run holds in its output folder.
pub const LOCK_FILE: &str = ".dfacs.lock";

/// The list of the files runs wrote in their folder, one name per line.
pub const FILES_LIST: &str = ".dfacs.files";

/// A folder a run of this process holds: the names `.dfacs.files` lists,
/// and whether the run replaces them at its first write.
#[derive(Default)]
struct Held {
    names: BTreeSet<String>,
    replace: bool,
}

/// The folders this process's runs hold, by canonical path.
static HELD: Mutex<BTreeMap<PathBuf, Held>> = Mutex::new(BTreeMap::new());

/// Removes the files `names` lists in `dir`, with any `.partial` of them.
fn remove_listed(dir: &Path, names: &BTreeSet<String>) -> Result<()> {
    for name in names {
        let path = dir.join(name);
        for p in [partial_path(&path), path] {
            if p.is_file() {
                std::fs::remove_file(&p).map_err(|source| OutputError::Io {
                    action: "remove an earlier run's file",
                    path: p.clone(),
                    source,
                })?;
            }
        }
    }
    Ok(())
}

/// The folder a file goes into, canonical (`None` if it does not exist).
fn canonical_parent(path: &Path) -> Option<PathBuf> {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.canonicalize().ok(),
        _ => Path::new(".").canonicalize().ok(),
    }
}

/// A name `.dfacs.files` may list: a plain file of the folder itself (no
/// separator, not hidden), so a damaged list cannot reach outside it.
fn listable(name: &str) -> bool {
    !name.is_empty() && !name.starts_with('.') && !name.contains(['/', '\\'])
}

fn write_list(dir: &Path, names: &BTreeSet<String>) -> Result<()> {
    let path = dir.join(FILES_LIST);
    let text: String = names.iter().map(|n| format!("{n}\n")).collect();
    let partial = partial_path(&path);
    // Synced like every file the list names: the list is never behind them.
    std::fs::File::create(&partial)
        .and_then(|mut f| {
            f.write_all(text.as_bytes())?;
            f.sync_all()
        })
        .and_then(|()| std::fs::rename(&partial, &path))
        .map_err(|source| OutputError::Io {
            action: "write",
            path: path.clone(),
            source,
        })?;
    sync_parent(&path)
}

/// Notes that `path` is about to be written: if its folder is held by a
/// run of this process, `.dfacs.files` lists it from now on (before the
/// file exists, so a run killed while writing it still lists it), and a
/// run that replaces the folder's results ([`RunDir::replace_previous`])
/// first removes the earlier runs' files. Every writer of this crate calls
/// it; a writer elsewhere that puts a file into a run's folder should too.
pub fn record_output(path: &Path) -> Result<()> {
    let (Some(dir), Some(name)) = (
        canonical_parent(path),
        path.file_name().and_then(|n| n.to_str()),
    ) else {
        return Ok(());
    };
    if !listable(name) {
        return Ok(());
    }
    let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
    let Some(h) = held.get_mut(&dir) else {
        return Ok(());
    };
    if std::mem::take(&mut h.replace) {
        remove_listed(&dir, &h.names)?;
        h.names.clear();
    }
    if h.names.insert(name.to_string()) {
        write_list(&dir, &h.names)?;
    }
    Ok(())
}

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
    dir: PathBuf,
}

impl RunDir {
    /// Makes this run replace the folder's results: at its first write,
    /// the files earlier runs wrote here (as `.dfacs.files` lists them,
    /// with any `.partial` left of them) are removed, all of them, not only
    /// those it writes again, so no old file is left beside the new ones
    /// (the same command again, or `--overwrite`). Nothing goes before that
    /// write: a run refused while it checks its inputs leaves the folder as
    /// it was. Files no run of dfacs wrote stay. A resumed campaign does
    /// not call it: it keeps its records and logs.
    pub fn replace_previous(&self) {
        HELD.lock()
            .unwrap_or_else(|e| e.into_inner())
            .entry(self.dir.clone())
            .or_default()
            .replace = true;
    }
}

impl Drop for RunDir {
    fn drop(&mut self) {
        HELD.lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&self.dir);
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
    let folder = |what: &str, source: std::io::Error| OutputError::Folder {
        dir: dir.to_path_buf(),
        what: what.to_string(),
        source: Some(source),
    };
    std::fs::create_dir_all(dir).map_err(|e| folder("cannot create the directory", e))?;
    let lock = dir.join(LOCK_FILE);
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&lock)
        .map_err(|e| folder("the directory is not writable", e))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            let owner = std::fs::read_to_string(&lock).unwrap_or_default();
            let owner = owner.trim();
            return Err(OutputError::Locked {
                dir: dir.to_path_buf(),
                owner: if owner.is_empty() { "starting" } else { owner }.to_string(),
            });
        }
        Err(std::fs::TryLockError::Error(e)) => {
            return Err(folder(&format!("cannot lock {}", lock.display()), e))
        }
    }
    if let Err(e) = file.set_len(0).and_then(|_| {
        file.write_all(format!("process {} on {}", std::process::id(), host()).as_bytes())
    }) {
        // Held, but its owner cannot be written (a full disk): the lock
        // file goes with the refusal instead of staying behind.
        std::fs::remove_file(&lock).ok();
        return Err(folder("the directory is not writable", e));
    }
    let canonical = dir
        .canonicalize()
        .map_err(|e| folder("cannot resolve the directory", e))?;
    let listed: BTreeSet<String> = std::fs::read_to_string(canonical.join(FILES_LIST))
        .unwrap_or_default()
        .lines()
        .filter(|n| listable(n))
        .map(String::from)
        .collect();
    HELD.lock().unwrap_or_else(|e| e.into_inner()).insert(
        canonical.clone(),
        Held {
            names: listed,
            replace: false,
        },
    );
    Ok(RunDir {
        file: Some(file),
        lock,
        dir: canonical,
    })
}

/// Opens `dir` for a run of `kind` (an experiment's name): locked
/// ([`prepare_out_dir`]), refused if it holds another experiment's results
/// without `overwrite` ([`check_owner`]), and cleared of the files earlier
/// runs wrote there at its first write ([`RunDir::replace_previous`]).
pub fn open_run_dir(dir: &Path, kind: &str, overwrite: bool) -> Result<RunDir> {
    let held = prepare_out_dir(dir)?;
    check_owner(dir, kind, overwrite)?;
    held.replace_previous();
    Ok(held)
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
        holder => Err(OutputError::Foreign {
            dir: dir.to_path_buf(),
            holder,
            kind: kind.to_string(),
        }),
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
        let e =
            crate::error::full_message(&write_whole(&dir.join("no/such/b.csv"), b"").unwrap_err());
        assert!(e.contains("b.csv.partial"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A full disk, without root: the `.partial` (or the lock file) is a
    /// link to `/dev/full`, where every write fails with ENOSPC.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_full_disk_leaves_neither_a_half_written_file_nor_the_lock() {
        let dir = std::env::temp_dir().join(format!("dfacs-full-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let held = prepare_out_dir(&dir).unwrap();
        let path = dir.join("budget.csv");
        write_whole(&path, b"old\n").unwrap();
        std::os::unix::fs::symlink("/dev/full", partial_path(&path)).unwrap();
        let e = crate::error::full_message(&write_whole(&path, b"new\n").unwrap_err());
        assert!(e.contains("No space left"), "{e}");
        assert!(std::fs::symlink_metadata(partial_path(&path)).is_err());
        // The previous version stays whole.
        assert_eq!(std::fs::read(&path).unwrap(), b"old\n");
        drop(held);
        // The owner cannot be written into the lock file: refused, and no
        // lock file is left behind.
        std::os::unix::fs::symlink("/dev/full", dir.join(LOCK_FILE)).unwrap();
        let e = prepare_out_dir(&dir).unwrap_err().to_string();
        assert!(e.contains("not writable"), "{e}");
        assert!(std::fs::symlink_metadata(dir.join(LOCK_FILE)).is_err());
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
    fn a_replaced_folder_keeps_no_file_of_the_earlier_run_and_none_of_the_user() {
        let dir = std::env::temp_dir().join(format!("dfacs-replace-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // The user's own file and one beyond the folder a damaged list names.
        std::fs::write(dir.join("notes.txt"), "mine").unwrap();
        let outside = dir.with_extension("outside");
        std::fs::write(&outside, "not the folder's").unwrap();
        let first = prepare_out_dir(&dir).unwrap();
        write_whole(&dir.join("optimal.csv"), b"1\n").unwrap();
        write_whole(&dir.join("simple.csv"), b"2\n").unwrap();
        // A file killed half-written leaves its partial: removed with it.
        std::fs::write(partial_path(&dir.join("optimal.csv")), "half").unwrap();
        drop(first);
        let listed = std::fs::read_to_string(dir.join(FILES_LIST)).unwrap();
        assert_eq!(listed, "optimal.csv\nsimple.csv\n");
        std::fs::write(
            dir.join(FILES_LIST),
            format!(
                "{listed}../{}\n",
                outside.file_name().unwrap().to_str().unwrap()
            ),
        )
        .unwrap();
        // A resumed run keeps them and lists what it adds.
        let resumed = prepare_out_dir(&dir).unwrap();
        write_whole(&dir.join("log.mcap"), b"3").unwrap();
        drop(resumed);
        // The next run that replaces the results removes every one of them,
        // at its first write: a run refused before writing leaves them.
        let refused = prepare_out_dir(&dir).unwrap();
        refused.replace_previous();
        drop(refused);
        assert!(dir.join("optimal.csv").exists() && dir.join("log.mcap").exists());
        let second = prepare_out_dir(&dir).unwrap();
        second.replace_previous();
        write_whole(&dir.join("simple.csv"), b"4\n").unwrap();
        drop(second);
        let mut left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, [FILES_LIST, "notes.txt", "simple.csv"]);
        assert_eq!(
            std::fs::read_to_string(dir.join(FILES_LIST)).unwrap(),
            "simple.csv\n"
        );
        assert!(outside.exists());
        std::fs::remove_dir_all(&dir).unwrap();
        std::fs::remove_file(&outside).unwrap();
    }

    #[test]
    fn a_folder_of_another_experiment_is_refused_unless_overwritten() {
        let dir = std::env::temp_dir().join(format!("dfacs-owner-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        check_owner(&dir, "guidance", false).unwrap();
        std::fs::write(dir.join("summary.json"), r#"{"experiment": "crosstalk"}"#).unwrap();
        check_owner(&dir, "crosstalk", false).unwrap();
        let err = check_owner(&dir, "guidance", false).unwrap_err();
        assert!(
            matches!(&err, crate::OutputError::Foreign { holder: Some(h), kind, .. }
                if h == "crosstalk" && kind == "guidance"),
            "{err:?}"
        );
        let e = err.to_string();
        assert!(
            e.contains("results of `crosstalk`") && e.contains("overwrite"),
            "{e}"
        );
        check_owner(&dir, "guidance", true).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
