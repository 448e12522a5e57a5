//! The verdicts `validate` writes (`verdict.json`) and the report shows: one per case, and the
//! sweep's parity check.

use crate::results::sweep::Sweep;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Debug, Serialize)]
pub struct YadeInfo {
    pub version: String,
    pub mode: &'static str,
}

#[derive(Debug, Serialize)]
pub struct WallTimes {
    pub rust: f64,
    pub yade: f64,
}

#[derive(Debug, Serialize)]
pub struct CaseReport {
    pub name: String,
    pub source: String,
    pub pass: bool,
    /// "parity" (a per-step trace) or "loading" (a loading test's curve and cracks).
    pub kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub metrics: Option<serde_json::Value>,
    pub failures: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_s: Option<WallTimes>,
    /// Set when an engine failed on this case.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

#[derive(Debug, Serialize)]
pub struct Verdict {
    pub yade: YadeInfo,
    pub pass: bool,
    pub cases: Vec<CaseReport>,
    /// The speed-against-error sweep shown in the report (`--sweep DIR`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<SweepVerdict>,
}

/// Where the sweep directory is, as the verdict records it.
#[derive(Debug, Serialize)]
pub struct SweepVerdict {
    pub dir: PathBuf,
    pub case: String,
    pub param: String,
    pub points: usize,
    pub rust_at_reference_identical: Option<bool>,
    pub pass: bool,
}

impl SweepVerdict {
    pub fn of(dir: &Path, sw: &Sweep) -> Self {
        SweepVerdict {
            dir: dir.to_path_buf(),
            case: sw.case.clone(),
            param: sw.param.clone(),
            points: sw.points.len(),
            rust_at_reference_identical: sw.rust_at_reference_identical,
            pass: sw.pass(),
        }
    }
}
