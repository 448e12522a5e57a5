//! Writing results so that nothing is half-written: files via a temporary name and a rename,
//! result directories built beside their final name and swapped in whole.

use crate::error::DemparError;
use std::path::{Path, PathBuf};

/// An I/O error on an output path: a path that cannot be a directory or cannot be written to is
/// the user's to fix (exit 2); anything else, a full disk included, is a failure to write (3).
pub fn io_error(path: &Path, what: &str, e: std::io::Error) -> DemparError {
    use std::io::ErrorKind::*;
    let msg = format!("{}: {what}: {e}", path.display());
    match e.kind() {
        NotADirectory => DemparError::Input(format!("{msg} (a component of the path is a file)")),
        PermissionDenied | ReadOnlyFilesystem => DemparError::Input(msg),
        AlreadyExists => DemparError::Input(format!("{msg} (it is a file, not a directory)")),
        StorageFull => DemparError::Output(format!("{msg}: the disk is full; earlier results are left as they were")),
        _ => DemparError::Output(msg),
    }
}

/// Writes `bytes` to `path` through `path.tmp` and a rename; on failure the temporary file is
/// removed and `path` keeps its earlier content.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), DemparError> {
    let tmp = path.with_extension(format!(
        "{}tmp",
        path.extension().map(|e| format!("{}.", e.to_string_lossy())).unwrap_or_default()
    ));
    std::fs::write(&tmp, bytes).and_then(|_| std::fs::rename(&tmp, path)).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_error(path, "cannot write", e)
    })
}

pub fn create_dir_all(path: &Path) -> Result<(), DemparError> {
    std::fs::create_dir_all(path).map_err(|e| io_error(path, "cannot create directory", e))
}

/// A results directory under construction at `<final>.partial`; `commit` swaps it in whole.
/// If the run fails, the partial directory stays for inspection and `<final>` is untouched.
/// While it is built, `<final>.lock` (holding our pid) keeps a second run out of it.
pub struct StagedDir {
    pub staging: PathBuf,
    pub target: PathBuf,
    lock: PathBuf,
}

/// `<dir>` with a suffix added to its last component.
fn beside(target: &Path, suffix: &str) -> PathBuf {
    let mut name = target.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(suffix);
    target.with_file_name(name)
}

/// Where a failed run of the results directory `dir` is kept: `<dir>.partial`.
pub fn partial_of(dir: &Path) -> PathBuf {
    beside(dir, ".partial")
}

/// Moves a file or directory (on one file system), the error naming both paths.
pub fn rename(from: &Path, to: &Path) -> Result<(), DemparError> {
    std::fs::rename(from, to)
        .map_err(|e| DemparError::Output(format!("{} -> {}: cannot move: {e}", from.display(), to.display())))
}

/// Whether process `pid` is alive (signal 0 checks without sending anything).
fn alive(pid: i32) -> bool {
    // SAFETY: kill(2) with signal 0 sends nothing.
    pid > 0 && unsafe { libc::kill(pid, 0) } == 0
}

/// Takes `lock` for this process, or says who holds it; a lock whose process is gone is taken.
fn take_lock(lock: &Path, target: &Path) -> Result<(), DemparError> {
    for _ in 0..2 {
        match std::fs::OpenOptions::new().write(true).create_new(true).open(lock) {
            Ok(mut f) => {
                use std::io::Write;
                return write!(f, "{}", std::process::id()).map_err(|e| io_error(lock, "cannot write", e));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let pid = std::fs::read_to_string(lock).ok().and_then(|t| t.trim().parse::<i32>().ok()).unwrap_or(0);
                if alive(pid) {
                    return Err(DemparError::Input(format!(
                        "{}: another run (process {pid}) is writing it ({} holds its lock): wait for it, or choose another --out",
                        target.display(),
                        lock.display()
                    )));
                }
                let _ = std::fs::remove_file(lock);
            }
            Err(e) => return Err(io_error(lock, "cannot create", e)),
        }
    }
    Err(DemparError::Output(format!("{}: cannot take the lock", lock.display())))
}

/// Entries whose presence makes a directory one of dempar's results, which `StagedDir` may
/// replace whole: every run has `meta.json`, a reference `stamp.json`, a sweep
/// `reference-case.json`, a hard case's run `hard-result.json`, a bench's YADE `bench-meta.json`.
const RESULT_MARKS: &[&str] =
    &["meta.json", "stamp.json", "summary.json", "reference-case.json", "hard-result.json", "bench-meta.json"];

/// The specimen cache a command keeps in its output directory (`specimen_cache::keep_in`). It
/// is made there when the first specimen is packed, which for `sweep` is before its output is
/// staged: a directory holding only it is a new one, not a user's, and a commit keeps it.
pub const SPECIMEN_CACHE_DIR: &str = "specimen-cache";

/// Whether `name` is a specimen cache entry's (`specimen_cache`: `<12 hex>-<32 hex>.txt`, and
/// `<12 hex>-<32 hex>.<pid>.tmp` while it is written).
pub fn is_specimen_cache_entry(name: &str) -> bool {
    let hex = |s: &str, n: usize| s.len() == n && s.bytes().all(|b| b.is_ascii_hexdigit());
    let Some((tag, rest)) = name.split_once('-') else { return false };
    let key = match rest.split_once('.') {
        Some((key, "txt")) => key,
        Some((key, tmp)) => match tmp.strip_suffix(".tmp") {
            Some(pid) if !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()) => key,
            _ => return false,
        },
        None => return false,
    };
    hex(tag, 12) && hex(key, 32)
}

/// A `specimen-cache` directory is dempar's when it holds nothing else than its entries (a
/// user's folder of that name, or a file, is not).
fn holds_only_cache_entries(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|d| {
        d.flatten().all(|e| {
            e.file_type().is_ok_and(|t| t.is_file()) && is_specimen_cache_entry(&e.file_name().to_string_lossy())
        })
    })
}

/// Refuses to replace `dir` when it holds anything and is not a result of dempar's (a user's
/// files would be deleted with it). `StagedDir::begin` checks it; a command that writes into its
/// output before staging it (the specimen cache) checks it first.
pub fn refuse_foreign(dir: &Path) -> Result<(), DemparError> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(()) };
    let mut names: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != SPECIMEN_CACHE_DIR || !holds_only_cache_entries(&dir.join(n)))
        .collect();
    if names.is_empty() || names.iter().any(|n| RESULT_MARKS.contains(&n.as_str())) {
        return Ok(());
    }
    names.sort();
    let shown = names.iter().take(5).cloned().collect::<Vec<_>>().join(", ");
    let more = if names.len() > 5 { format!(" and {} more", names.len() - 5) } else { String::new() };
    Err(DemparError::Input(format!(
        "{}: the output directory holds files that are not a dempar result ({shown}{more}); dempar replaces it as a whole, \
so it is left as it is: give a new or empty directory",
        dir.display()
    )))
}

impl StagedDir {
    pub fn begin(target: &Path) -> Result<Self, DemparError> {
        Self::begin_keeping(target, &[])
    }

    /// As `begin`, but the entries `keep` of a failed or interrupted attempt's staging (its
    /// matrix of finished jobs, say) are carried into the fresh staging instead of cleared.
    pub fn begin_keeping(target: &Path, keep: &[&str]) -> Result<Self, DemparError> {
        let plain = target.file_name().is_some_and(|n| n != "." && n != "..");
        if !plain {
            return Err(DemparError::Input(format!(
                "{}: cannot be replaced as a whole (give a directory name, such as out/run)",
                target.display()
            )));
        }
        if target.exists() && !target.is_dir() {
            return Err(DemparError::Input(format!(
                "{}: is a file, not a results directory (it is left as it is)",
                target.display()
            )));
        }
        refuse_foreign(target)?;
        let staging = beside(target, ".partial");
        if let Some(parent) = target.parent().filter(|p| !p.as_os_str().is_empty()) {
            create_dir_all(parent)?;
        }
        let lock = beside(target, ".lock");
        take_lock(&lock, target)?;
        // A name of dempar's own: a user's `DIR.carried` is never touched.
        let carried = beside(target, ".dempar-carried");
        let made = (|| {
            let _ = std::fs::remove_dir_all(&carried);
            for name in keep.iter().filter(|n| staging.join(n).exists()) {
                create_dir_all(&carried)?;
                rename(&staging.join(name), &carried.join(name))?;
            }
            if staging.exists() {
                std::fs::remove_dir_all(&staging)
                    .map_err(|e| DemparError::Output(format!("{}: cannot clear: {e}", staging.display())))?;
            }
            create_dir_all(&staging)?;
            for name in keep.iter().filter(|n| carried.join(n).exists()) {
                rename(&carried.join(name), &staging.join(name))?;
            }
            let _ = std::fs::remove_dir_all(&carried);
            Ok(())
        })();
        let stage = StagedDir { staging, target: target.to_path_buf(), lock };
        made.map(|_| stage)
    }

    pub fn commit(self) -> Result<PathBuf, DemparError> {
        let err = |p: &Path, e: std::io::Error| DemparError::Output(format!("{}: cannot replace: {e}", p.display()));
        // The specimen cache the command kept in its target (written while the result was
        // staged) stays with the result, for the next command into the same directory.
        let cache = self.target.join(SPECIMEN_CACHE_DIR);
        if cache.is_dir() && !self.staging.join(SPECIMEN_CACHE_DIR).exists() {
            std::fs::rename(&cache, self.staging.join(SPECIMEN_CACHE_DIR)).map_err(|e| err(&cache, e))?;
        }
        if self.target.exists() {
            // A name of our own for the swap: a user's DIR.old is never touched.
            let nanos =
                std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
            let old = beside(&self.target, &format!(".dempar-old-{}-{nanos}", std::process::id()));
            std::fs::rename(&self.target, &old).map_err(|e| err(&self.target, e))?;
            std::fs::rename(&self.staging, &self.target).map_err(|e| err(&self.target, e))?;
            std::fs::remove_dir_all(&old).map_err(|e| err(&old, e))?;
        } else {
            std::fs::rename(&self.staging, &self.target).map_err(|e| err(&self.target, e))?;
        }
        Ok(self.target.clone())
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.lock);
    }
}

/// The file of the executable that is running: on Linux `/proc/self/exe`, which is that file
/// even after a build has replaced or removed the one at its path (then the path names another
/// build, or nothing, and a long run would stop at its first checkpoint).
pub fn running_exe() -> std::io::Result<std::path::PathBuf> {
    let proc_exe = std::path::Path::new("/proc/self/exe");
    if proc_exe.exists() {
        return Ok(proc_exe.to_path_buf());
    }
    std::env::current_exe()
}
