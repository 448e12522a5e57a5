//! What runs leave behind, in one schema for both engines, and the readers that take it back:
//! the per-step trace of a parity run, a loading test's curve, breaks, snapshots and summary,
//! a sweep's table, and the recorded YADE references.

pub mod float;
pub mod loading;
pub mod references;
pub mod sweep;
pub mod trace;

use serde::{Deserialize, Serialize};

/// Which engine a result comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// dempar's own engine.
    Rust,
    /// YADE 2023.02a, run through its generated script.
    Yade,
}

impl Engine {
    pub fn name(self) -> &'static str {
        match self {
            Engine::Rust => "rust",
            Engine::Yade => "yade",
        }
    }
}

impl std::fmt::Display for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
