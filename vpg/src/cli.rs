//! What every command shares: global flags, the error type with its exit code, JSON output,
//! and writing output files atomically (temporary name, then rename) so that a killed or
//! failed command never leaves a file at the target path that looks complete.

// Helpers are used by the command modules as they land.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Clone, Debug)]
pub struct GlobalArgs {
    /// Print exactly one JSON object on stdout instead of human-readable text.
    #[arg(long, global = true)]
    pub json: bool,
    /// Hide progress displays.
    #[arg(long, global = true)]
    pub quiet: bool,
}

/// An error that ends a command. `Input` and `Usage` exit with 2, `Failed` with 1.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad usage: a flag value out of range, an inconsistent combination.
    #[error("{0}")]
    Usage(String),
    /// Bad input: a file that cannot be read or parsed. The message names the file and where.
    #[error("{0}")]
    Input(String),
    /// The job ran but failed (for example a safety stop ended a rig run).
    #[error("{0}")]
    Failed(String),
}

impl CliError {
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Usage(_) | CliError::Input(_) => 2,
            CliError::Failed(_) => 1,
        }
    }
}

/// Prints the error (if any) on stderr and returns the process exit code.
pub fn finish(result: Result<(), CliError>, _g: &GlobalArgs) -> i32 {
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("vpg: error: {e}");
            e.exit_code()
        }
    }
}

/// Prints one JSON object on stdout (the `--json` contract).
pub fn print_json(value: &serde_json::Value) {
    let mut out = std::io::stdout().lock();
    // A closed stdout (e.g. `| head`) is not an error worth a panic.
    let _ = serde_json::to_writer_pretty(&mut out, value);
    let _ = writeln!(out);
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, fsync,
/// then rename. On any error the temporary file is removed and the target is untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Like [`write_atomic`], with the content produced by a writer callback.
pub fn write_atomic_with(
    path: &Path,
    f: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), CliError> {
    let tmp = temp_path(path);
    let io_err =
        |e: std::io::Error| CliError::Input(format!("{}: cannot write: {e}", path.display()));
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(file);
        f(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_err(e));
    }
    remove_stale_temps(path);
    Ok(())
}

/// Removes the temporary files an earlier writer of `path` left when it was killed
/// mid-write (`.NAME.tmp-PID` whose process no longer runs), so a crashed job leaves no
/// debris once the file has been written again. A live PID's file is another writer's
/// work in progress and stays; without `/proc` (not Linux) nothing is removed.
fn remove_stale_temps(path: &Path) {
    let proc_fs = Path::new("/proc/self");
    if !proc_fs.exists() {
        return;
    }
    let Some(name) = path.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return;
    };
    let prefix = format!(".{name}.tmp-");
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return;
    };
    for e in entries.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = n.strip_prefix(&prefix).and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if pid != std::process::id() && !Path::new("/proc").join(pid.to_string()).exists() {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp_name = format!(".{name}.tmp-{}", std::process::id());
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.join(tmp_name),
        _ => PathBuf::from(tmp_name),
    }
}

/// Reads a whole input file, naming it in the error.
pub fn read_input(path: &Path) -> Result<Vec<u8>, CliError> {
    std::fs::read(path)
        .map_err(|e| CliError::Input(format!("{}: cannot read: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A killed writer's temporary file (its PID gone) is removed by the next successful
    /// write of the same file; a live process's one and other files' ones are kept.
    #[test]
    fn write_atomic_removes_temps_of_dead_writers_only() {
        let d = std::env::temp_dir().join(format!("vpg-cli-stale-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let out = d.join("road.crg");
        // PID 1 always runs; 4194304 is above Linux's pid_max limit, so never a process.
        let dead = d.join(".road.crg.tmp-4194304");
        let live = d.join(".road.crg.tmp-1");
        let other = d.join(".other.crg.tmp-4194304");
        for p in [&dead, &live, &other] {
            std::fs::write(p, b"partial").unwrap();
        }
        write_atomic(&out, b"complete").unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), b"complete");
        assert!(!dead.exists(), "a dead writer's temp file stays");
        assert!(live.exists() && other.exists());
        let names: Vec<String> = std::fs::read_dir(&d)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 3, "{names:?}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
