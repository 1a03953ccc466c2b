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

/// Creates `dir` and checks it is writable, before any simulation.
pub fn prepare_out_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("--out {}: cannot create the directory", dir.display()))?;
    let probe = dir.join(".dfacs-write-test");
    std::fs::write(&probe, b"")
        .with_context(|| format!("--out {}: the directory is not writable", dir.display()))?;
    std::fs::remove_file(&probe).ok();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_whole_write_leaves_no_partial_and_replaces_the_old_file() {
        let dir = std::env::temp_dir().join(format!("dfacs-files-{}", std::process::id()));
        prepare_out_dir(&dir).unwrap();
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
}
