//! The paper's claims (Nitka & Tejchman, section 3), judged on one engine's loading results:
//! each claim quoted, whether it holds, and the figures that say so. A case run with several
//! specimen seeds is judged on the seeds' mean, and a difference smaller than the seeds' spread
//! is said to be "within the seed spread", not a trend (docs/paper.md, "How a claim is judged").

mod claims;
mod judge;

use crate::compare::figures::CrackBand;
use serde::{Deserialize, Serialize};

pub use judge::Stat;

/// One loading run of a paper case, as `paper.json` lists it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PaperRow {
    pub case: String,
    pub engine: String,
    /// The specimen's seed (`specimen.generate.seed`): the case file's own, or one of
    /// `dempar paper --seeds`'s.
    #[serde(default = "one")]
    pub seed: u64,
    pub spheres: usize,
    pub bonds: usize,
    pub coordination_start: f64,
    /// Pa.
    pub peak_stress: f64,
    pub strain_at_peak: f64,
    /// Least-squares slope over 10-40% of the peak (Pa).
    /// NaN when the run's summary has none (too few records to fit).
    pub modulus: f64,
    /// The same slope with the strain of the gauge over the middle third (None: a run recorded
    /// without it).
    #[serde(default)]
    pub gauge_modulus: Option<f64>,
    pub post_peak_reached: bool,
    pub broken_bonds_at_peak: u64,
    pub steps: u64,
    pub wall_s: f64,
    /// (strain at half the peak after it - strain at the peak) / strain at the peak: the
    /// post-peak part of the curve relative to the pre-peak one (small: brittle).
    pub ductility: Option<f64>,
    /// (energy from the peak down to half the peak) / (energy up to the peak), the ductility
    /// the claims are judged on (`figures::energy_ductility`).
    #[serde(default)]
    pub energy_ductility: Option<f64>,
    /// The stress's record-to-record fluctuation on the loading branch, over the peak
    /// (`figures::stress_fluctuation`).
    #[serde(default)]
    pub stress_fluctuation: Option<f64>,
    /// Where the post-peak breaks gather (`figures::crack_band`).
    #[serde(default)]
    pub crack_band: Option<CrackBand>,
}

fn one() -> u64 {
    1
}

/// What a claim comes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Holds,
    Fails,
    /// The differences the claim reads are smaller than the spread the specimen's seeds give.
    WithinSeedSpread,
    /// A case it reads was not run, or it needs what the project does not have (a laboratory
    /// value from a citable source, a measure not made): the evidence says which.
    NotJudged,
}

impl Verdict {
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Fails => "fails",
            Verdict::WithinSeedSpread => "within the seed spread",
            Verdict::NotJudged => "not judged",
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Trend {
    pub name: String,
    pub engine: String,
    /// The paper's section ("3.1" ...).
    #[serde(default)]
    pub section: String,
    /// The paper's sentence, quoted.
    #[serde(default)]
    pub claim: String,
    pub verdict: Verdict,
    /// Judged: every case it reads was run and it has what it needs (`paper --only` a subset
    /// leaves some unjudged: they neither hold nor fail the run).
    pub judged: bool,
    /// Judged, and it holds.
    pub holds: bool,
    /// The fewest seeds any case it reads was run with.
    #[serde(default)]
    pub seeds: usize,
    pub evidence: String,
}

/// What a case without a row is said to be in a trend's evidence (see `trends_with`).
pub type Absent<'a> = &'a dyn Fn(&str) -> &'static str;

/// Every claim of the paper's section 3 for one engine.
pub fn trends(rows: &[PaperRow], engine: &str) -> Vec<Trend> {
    trends_with(rows, engine, &|_| "not run")
}

/// `trends`, with what the evidence says of a case that has no row (or whose figure is
/// missing): `absent(case)`, e.g. "not recorded" for a YADE reference never made.
pub fn trends_with(rows: &[PaperRow], engine: &str, absent: Absent) -> Vec<Trend> {
    claims::all(&judge::Ctx { rows, engine, absent })
}

#[cfg(test)]
mod tests;
