//! What `dempar paper` finds, as paper.json holds it and the report draws it: the rows, the
//! paper's trends and how the engines agree.

use super::trends::{PaperRow, Trend};
use serde::Serialize;
use std::path::PathBuf;

/// How both engines agree on one case.
#[derive(Debug, Clone, Serialize)]
pub struct Agreement {
    pub case: String,
    pub peak_stress_rel_err: f64,
    pub strain_at_peak_rel_err: f64,
    pub curve_identical: bool,
    /// The loading verdict of `validate` (every metric within its tolerance).
    pub pass: bool,
}

#[derive(Debug, Serialize)]
pub struct Paper {
    pub yade_version: Option<String>,
    /// "live", "recorded" or "none", per case.
    pub yade_source: Vec<(String, String)>,
    pub rows: Vec<PaperRow>,
    pub trends: Vec<Trend>,
    pub agreement: Vec<Agreement>,
    /// The matrix that ran the live jobs.
    pub runs: PathBuf,
}
