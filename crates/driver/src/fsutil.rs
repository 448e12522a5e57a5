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
pub struct StagedDir {
    pub staging: PathBuf,
    pub target: PathBuf,
}

impl StagedDir {
    pub fn begin(target: &Path) -> Result<Self, DemparError> {
        let mut name = target.file_name().map(|n| n.to_os_string()).unwrap_or_default();
        name.push(".partial");
        let staging = target.with_file_name(name);
        if staging.exists() {
            std::fs::remove_dir_all(&staging)
                .map_err(|e| DemparError::Output(format!("{}: cannot clear: {e}", staging.display())))?;
        }
        create_dir_all(&staging)?;
        Ok(StagedDir { staging, target: target.to_path_buf() })
    }

    pub fn commit(self) -> Result<PathBuf, DemparError> {
        let err = |p: &Path, e: std::io::Error| DemparError::Output(format!("{}: cannot replace: {e}", p.display()));
        if self.target.exists() {
            let mut old = self.target.file_name().unwrap_or_default().to_os_string();
            old.push(".old");
            let old = self.target.with_file_name(old);
            if old.exists() {
                std::fs::remove_dir_all(&old).map_err(|e| err(&old, e))?;
            }
            std::fs::rename(&self.target, &old).map_err(|e| err(&self.target, e))?;
            std::fs::rename(&self.staging, &self.target).map_err(|e| err(&self.target, e))?;
            std::fs::remove_dir_all(&old).map_err(|e| err(&old, e))?;
        } else {
            std::fs::rename(&self.staging, &self.target).map_err(|e| err(&self.target, e))?;
        }
        Ok(self.target)
    }
}
