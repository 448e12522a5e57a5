//! Errors a user can cause, each with its exit code (0 ok, 1 verdict failed, 2 bad input or
//! usage, 3 an engine failed, 128 + the signal when interrupted).

use thiserror::Error;

#[derive(Debug, Error)]
pub enum DemparError {
    /// Bad input: a case file, a path, an option.
    #[error("{0}")]
    Input(String),
    /// An engine (ours or YADE) failed, crashed, timed out or is missing.
    #[error("{0}")]
    Engine(String),
    /// An engine's run went unstable; what was written so far is kept, marked incomplete.
    #[error("{0}")]
    Unstable(String),
    /// Results could not be written.
    #[error("{0}")]
    Output(String),
    /// SIGINT or SIGTERM arrived: the run stopped where it was, its files kept as partial
    /// (`kept`: where, once known).
    #[error(
        "interrupted by {} while {what}; what was written is kept{}, marked incomplete",
        signal_name(*signal),
        kept.as_ref().map(|d| format!(" in {}", d.display())).unwrap_or_default()
    )]
    Interrupted { signal: i32, what: String, kept: Option<std::path::PathBuf> },
}

impl DemparError {
    pub fn exit_code(&self) -> i32 {
        match self {
            DemparError::Input(_) => 2,
            DemparError::Engine(_) | DemparError::Unstable(_) => 3,
            DemparError::Output(_) => 3,
            DemparError::Interrupted { signal, .. } => 128 + signal,
        }
    }
}

/// The signal's name, for messages.
pub fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        libc::SIGHUP => "SIGHUP",
        _ => "a signal",
    }
}
