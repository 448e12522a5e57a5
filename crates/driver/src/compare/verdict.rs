//! The verdicts `validate` writes (`verdict.json`) and the report shows: one per case, and the
//! sweep's parity check.

use crate::compare::closed_form::ClosedForm;
use crate::compare::loading::Metric;
use crate::compare::parity::ParityMetrics;
use crate::results::sweep::Sweep;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The kind of run a case makes, as verdicts and reference stamps name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum KindName {
    /// A per-step trace.
    Parity,
    /// A loading test's curve and cracks.
    Loading,
}

impl KindName {
    pub fn as_str(self) -> &'static str {
        match self {
            KindName::Parity => "parity",
            KindName::Loading => "loading",
        }
    }
}

impl std::fmt::Display for KindName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.as_str())
    }
}

/// A parity comparison's figures, and the closed form's on each engine's trace (`rust`,
/// `yade`) when the case has one.
#[derive(Debug, Clone, Serialize)]
pub struct ParityReport {
    #[serde(flatten)]
    pub metrics: ParityMetrics,
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub closed_form: BTreeMap<&'static str, ClosedForm>,
}

/// What a case's comparison measured, by kind (verdict.json writes either as its fields).
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum CaseMetrics {
    Parity(ParityReport),
    /// Every loading metric by name (`LoadingMetric`), with its tolerance and verdict.
    Loading(BTreeMap<String, Metric>),
}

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
    pub kind: KindName,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub metrics: Option<CaseMetrics>,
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
