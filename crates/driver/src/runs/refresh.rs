//! `dempar refresh-references`: re-runs each case in live YADE, records the run as the case's
//! reference (stamped with YADE's version and the case's hash), and says what changed.

use super::{collect_cases, kind_of, run_yade};
use crate::error::DemparError;
use crate::results::references::{self, ParityReference};
use crate::yade::YadeConfig;
use std::path::{Path, PathBuf};

/// One refreshed reference: where it is, and what changed.
pub struct Refreshed {
    pub case: String,
    pub dir: PathBuf,
    pub change: String,
}

impl std::fmt::Display for Refreshed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {} ({})", self.case, self.dir.display(), self.change)
    }
}

/// Runs each case in YADE, `jobs` at a time (each YADE on one thread, the reproducible setting,
/// so the references do not depend on `jobs`), then records them in the order of the cases. The
/// first case that fails, in that order, is the error; no case starts after a failure. Each
/// reference is passed to `recorded` as it is written.
pub fn refresh(
    cfg: &YadeConfig,
    cases: &[PathBuf],
    root: &Path,
    jobs: usize,
    recorded: &dyn Fn(&Refreshed),
) -> Result<Vec<Refreshed>, DemparError> {
    let version = cfg.version()?;
    let files = collect_cases(cases)?;
    let resolved = files.iter().map(|f| crate::case::load(f)).collect::<Result<Vec<_>, _>>()?;
    let work = tempfile::tempdir().map_err(|e| DemparError::Output(format!("temporary directory: {e}")))?;
    let results = super::each_in_order(&resolved, jobs, |c| run_yade(cfg, c, &work.path().join(&c.name)));
    let mut out = Vec::new();
    for (c, r) in resolved.iter().zip(results) {
        match r {
            Some(Ok(())) => {
                let r = record_one(c, &work.path().join(&c.name), root, &version)?;
                recorded(&r);
                out.push(r);
            }
            Some(Err(e)) => return Err(e),
            // Not started: an earlier case failed (its error comes first in this order).
            None => continue,
        }
    }
    Ok(out)
}

/// Records the YADE run in `from` as the reference of `c`, saying what changed (the caller
/// prints it: `validate --json` keeps stdout for its verdict).
pub fn record_one(
    c: &crate::case::ResolvedCase,
    from: &Path,
    root: &Path,
    version: &str,
) -> Result<Refreshed, DemparError> {
    let before = references::find(c, root).ok().map(|(dir, _)| Recorded::read(&dir));
    let kind = kind_of(c);
    let dir = references::record(c, kind.name().as_str(), root, version, |into| kind.record(c, from, into))?;
    let change = match before {
        None => "new (or was stale)".to_string(),
        Some(old) => old.change_to(&Recorded::read(&dir)),
    };
    Ok(Refreshed { case: c.name.clone(), dir, change })
}

/// What a reference records, to tell what changed: a loading run's peak, or a trace's digests.
struct Recorded {
    peak_stress: Option<f64>,
    digests: Option<Vec<(u64, String)>>,
}

impl Recorded {
    fn read(dir: &Path) -> Self {
        let peak_stress = std::fs::read_to_string(dir.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["peak_stress"].as_f64());
        let digests = std::fs::read_to_string(dir.join("trace-digests.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<ParityReference>(&t).ok())
            .map(|r| r.digests);
        Recorded { peak_stress, digests }
    }

    fn change_to(&self, new: &Recorded) -> String {
        match (self.peak_stress, new.peak_stress, &self.digests, &new.digests) {
            (Some(a), Some(b), ..) if a == b => "unchanged".to_string(),
            (Some(a), Some(b), ..) => format!("peak stress {a:.6e} -> {b:.6e} Pa"),
            (_, _, Some(a), Some(b)) if a == b => "unchanged".to_string(),
            (_, _, Some(a), Some(b)) => match a.iter().zip(b).position(|(x, y)| x != y) {
                Some(k) => format!("trace differs from step {}", b[k].0),
                None => format!("{} recorded steps, were {}", b.len(), a.len()),
            },
            _ => "rewritten".to_string(),
        }
    }
}

/// Records the YADE results of a finished matrix (`dempar matrix ... --engines yade`) as the
/// references of their cases, without running anything again: for runs too long to make twice
/// (the paper's, hours each in YADE). The finished jobs are recorded even while others run
/// (a matrix of many hours can be recorded as it goes); the others are listed, their
/// references left as they were, and the result says how many. Each reference is passed to
/// `recorded` as it is written.
pub fn record_from_matrix(
    matrix_dir: &Path,
    root: &Path,
    recorded: &dyn Fn(&Refreshed),
) -> Result<(Vec<Refreshed>, Vec<String>), DemparError> {
    use super::matrix::{job_case, read_plan, state, JobState};
    let plan = read_plan(matrix_dir)?;
    let version = plan.yade.version.clone().ok_or_else(|| {
        DemparError::Input(format!("{}: the matrix ran no YADE job", matrix_dir.join("plan.json").display()))
    })?;
    let (mut out, mut unfinished) = (Vec::new(), Vec::new());
    for job in plan.jobs.iter().filter(|j| j.engine == crate::results::Engine::Yade) {
        let st = state(matrix_dir, job);
        if st != JobState::Done {
            eprintln!("{}: job {} not finished ({st:?}): its reference is left as it was", job.label, job.index);
            unfinished.push(job.label.clone());
            continue;
        }
        let c = job_case(&job.case_file, &job.params)?;
        let r = record_one(&c, &matrix_dir.join(&job.dir), root, &version)?;
        recorded(&r);
        out.push(r);
    }
    Ok((out, unfinished))
}
