//! Writing an output file atomically, the one implementation every writer of the workspace
//! uses (the `vpg` commands' outputs, the report pictures): the content goes to a temporary
//! file `.NAME.tmp-PID` beside the target (`.NAME.tmp-PID.png` for picture encoders, which
//! choose the format by the extension), is synced, then renamed over the target, so a
//! killed or failed writer never leaves a file at the target path that looks complete.
//!
//! A writer killed mid-write (SIGKILL, a crash, a power cut) cannot remove its temporary
//! file. So that such debris does not pile up, the writer holds an exclusive advisory lock
//! (`flock`) on its temporary file while it writes; the kernel drops the lock when the
//! process dies. Every successful write of NAME removes the `.NAME.tmp-*` files whose lock
//! it can take: those of dead writers. A live writer's file is locked and stays. This does
//! not depend on PIDs (a recycled PID cannot make debris look alive, nor a live writer
//! dead).

use std::fs::File;
use std::path::{Path, PathBuf};

/// The temporary name a writer of `path` uses: `.NAME.tmp-PID` and `suffix` (e.g. `.png`),
/// in the same directory (the rename must not cross file systems).
pub fn temp_path(path: &Path, suffix: &str) -> PathBuf {
    sibling(
        path,
        &format!("{}{}{suffix}", temp_prefix(path), std::process::id()),
    )
}

fn temp_prefix(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    format!(".{name}.tmp-")
}

fn sibling(path: &Path, name: &str) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.join(name),
        _ => PathBuf::from(name),
    }
}

/// Writes `path` atomically: `fill(tmp)` writes the whole content to the temporary path
/// `tmp` (creating or truncating it; it may reopen it by name, as picture encoders do),
/// then the file is synced and renamed over `path`. On any error the temporary file is
/// removed and `path` is untouched. After a successful write, the temporary files that
/// killed writers of `path` left are removed.
pub fn write_via<E: From<std::io::Error>>(
    path: &Path,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    write_via_suffixed(path, "", fill)
}

/// [`write_via`] with a temporary name ending in `suffix` (`.png`: picture encoders choose
/// the format by the extension).
pub fn write_via_suffixed<E: From<std::io::Error>>(
    path: &Path,
    suffix: &str,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let tmp = temp_path(path, suffix);
    let lock = create_locked(&tmp)?;
    let result = fill(&tmp).and_then(|()| {
        // The content may have been written through another handle of the same file.
        File::open(&tmp)
            .and_then(|f| f.sync_all())
            .and_then(|()| std::fs::rename(&tmp, path))
            .map_err(E::from)
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    drop(lock);
    if result.is_ok() {
        remove_stale_temps(path);
    }
    result
}

/// Creates (or truncates) `tmp` and takes its exclusive lock. A cleaner may have removed
/// the name between our create and our lock (it saw an unlocked file); then the lock is on
/// an unlinked file, and we start again.
fn create_locked(tmp: &Path) -> std::io::Result<File> {
    for _ in 0..16 {
        let f = File::create(tmp)?;
        f.lock()?;
        if same_file(&f, tmp) {
            return Ok(f);
        }
    }
    Err(std::io::Error::other(format!(
        "{}: the temporary file keeps disappearing",
        tmp.display()
    )))
}

#[cfg(unix)]
fn same_file(f: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (f.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_f: &File, path: &Path) -> bool {
    path.exists()
}

/// Removes every `.NAME.tmp-*` beside `path` whose lock can be taken: no live writer holds
/// it, so it is what a killed writer left (or an older vpg's debris).
pub fn remove_stale_temps(path: &Path) {
    let prefix = temp_prefix(path);
    let dir = sibling(path, ".");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.starts_with(&prefix) {
            continue;
        }
        let Ok(f) = File::open(e.path()) else {
            continue;
        };
        if f.try_lock().is_ok() {
            // Holding the lock: a writer that starts now re-creates its file after we
            // unlink (see `create_locked`).
            let _ = std::fs::remove_file(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A killed writer's temporary file (unlocked) is removed by the next write of the same
    /// file, whatever its PID; a file a live writer holds locked, and other files' ones,
    /// stay.
    #[test]
    fn a_write_removes_unlocked_temps_of_its_target_only() {
        let d = std::env::temp_dir().join(format!("vpg-atomic-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let out = d.join("road.crg");
        // PID 1 runs, but no one holds this file's lock: it is debris all the same.
        let dead = d.join(".road.crg.tmp-1");
        let live = d.join(".road.crg.tmp-4194304");
        let other = d.join(".other.crg.tmp-4194304");
        for p in [&dead, &live, &other] {
            std::fs::write(p, b"partial").unwrap();
        }
        let holder = File::open(&live).unwrap();
        holder.lock().unwrap();
        write_via(&out, |tmp| std::fs::write(tmp, b"complete")).unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), b"complete");
        assert!(!dead.exists(), "a dead writer's temp file stays");
        assert!(live.exists(), "a live writer's temp file was removed");
        assert!(other.exists());
        drop(holder);
        write_via(&out, |tmp| std::fs::write(tmp, b"again")).unwrap();
        assert!(!live.exists(), "an unlocked temp file stays");
        // A failed write leaves neither its temporary file nor a target.
        let bad = d.join("bad.csv");
        let r: std::io::Result<()> = write_via(&bad, |tmp| {
            std::fs::write(tmp, b"half")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(r.is_err() && !bad.exists());
        let names: Vec<String> = std::fs::read_dir(&d)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
