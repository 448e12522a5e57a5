//! One module per kind of run, each owning its loop in our engine and its YADE template:
//! `parity` (a per-step trace) and `loading` (a uniaxial test) behind [`RunKind`], chosen from
//! a case once in [`kind_of`]; `bench`, `hard_cases`, `sweep`, `validate`, `refresh` and
//! `specimen_table` orchestrate them.

pub mod bench;
pub mod bench_end_to_end;
pub mod bench_series;
pub mod checkpoint;
pub mod compare;
pub mod hard_cases;
pub mod loading;
pub mod matrix;
pub mod paper;
pub mod params;
pub mod parity;
pub mod refresh;
pub mod specimen_table;
pub mod sweep;
pub mod validate;
pub mod window;

use crate::case::{build, CaseKind, ResolvedCase};
use crate::compare::verdict::{CaseMetrics, KindName, WallTimes};
use crate::error::DemparError;
use crate::fsutil::StagedDir;
use crate::yade::{Template, YadeConfig};
use std::path::{Path, PathBuf};

/// Where YADE's side of a comparison is: a live run's directory, or a recorded reference's.
#[derive(Debug, Clone, Copy)]
pub enum YadeSide<'a> {
    Live(&'a Path),
    Recorded(&'a Path),
}

/// A case compared: its verdict, the metrics behind it, and both engines' stepping times.
#[derive(Debug)]
pub struct Comparison {
    pub pass: bool,
    pub failures: Vec<String>,
    pub metrics: CaseMetrics,
    pub wall_s: WallTimes,
}

/// How our engine runs a case.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// No progress lines.
    pub quiet: bool,
    /// How often a progress line is printed.
    pub progress_every: std::time::Duration,
    /// Our engine's threads (the results do not depend on them).
    pub threads: usize,
    /// How often a loading run of ours saves a checkpoint (`checkpoint`); None: never (a
    /// timed run, a test's).
    pub checkpoint_every: Option<std::time::Duration>,
    /// Steps after whose record a loading run of ours does what a YADE resume does
    /// (`Simulation::reload_as_yade`), to be compared with a YADE run resumed there.
    pub as_yade_resumed_at: Vec<u64>,
    /// Record points at which a loading run of ours keeps its state (`states/STEP.cbor`).
    pub save_state_at: Vec<u64>,
    /// A loading run of ours as one side of a window (`dempar window`).
    pub window: Option<WindowRun>,
}

/// From step `at` (a record point) on, for `steps` steps, what YADE does when it builds the
/// scene again from our state there: a per-step digest row (trace.csv), and the records of
/// those steps only.
#[derive(Debug, Clone)]
pub struct WindowRun {
    pub at: u64,
    pub steps: u64,
    /// Our loading checkpoint at `at` to start from; None: from step 0.
    pub from: Option<PathBuf>,
    /// After this step, every sphere's force, torque, velocity and position into dump.csv.
    pub dump_at: Option<u64>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            quiet: true,
            progress_every: std::time::Duration::from_secs(2),
            threads: 1,
            checkpoint_every: None,
            as_yade_resumed_at: Vec::new(),
            save_state_at: Vec::new(),
            window: None,
        }
    }
}

/// One kind of run: how our engine runs it, how YADE's output is read back, how the two are
/// compared, and what a recorded reference keeps.
pub trait RunKind {
    /// Parity or loading, as verdicts and reference stamps name it.
    fn name(&self) -> KindName;
    fn template(&self) -> &'static Template;
    /// Runs the case in our engine, writing its results into `dir`.
    fn run_ours(&self, case: &ResolvedCase, dir: &Path, opts: &RunOptions) -> Result<(), DemparError>;
    /// Reads back what YADE wrote into `dir`: missing, truncated or garbled output is an error
    /// (exit 3), never a comparison.
    fn check_yade(&self, case: &ResolvedCase, dir: &Path) -> Result<(), DemparError>;
    fn compare(&self, case: &ResolvedCase, rust: &Path, yade: YadeSide<'_>) -> Result<Comparison, DemparError>;
    /// Writes the recorded reference of YADE's run in `yade_dir` into `into`.
    fn record(&self, case: &ResolvedCase, yade_dir: &Path, into: &Path) -> Result<(), DemparError>;
}

/// `f` on each item, `jobs` at a time, each result in the items' order. No item starts after one
/// failed: those are None, and the first error in the items' order comes before them.
pub fn each_in_order<T: Sync, R: Send>(
    items: &[T],
    jobs: usize,
    f: impl Fn(&T) -> Result<R, DemparError> + Sync,
) -> Vec<Option<Result<R, DemparError>>> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    type Slot<R> = std::sync::Mutex<Option<Result<R, DemparError>>>;
    let (next, failed) = (AtomicUsize::new(0), AtomicBool::new(false));
    let slots: Vec<Slot<R>> = items.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|s| {
        for _ in 0..jobs.clamp(1, items.len().max(1)) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                if k >= items.len() || failed.load(Ordering::SeqCst) {
                    break;
                }
                let r = f(&items[k]);
                failed.fetch_or(r.is_err(), Ordering::SeqCst);
                *slots[k].lock().unwrap_or_else(|p| p.into_inner()) = Some(r);
            });
        }
    });
    slots.into_iter().map(|m| m.into_inner().unwrap_or_else(|p| p.into_inner())).collect()
}

/// The kind of run a case makes: the one place that decides it.
pub fn kind_of(case: &ResolvedCase) -> Box<dyn RunKind + '_> {
    match case.kind() {
        CaseKind::Parity => Box::new(parity::Parity),
        CaseKind::Loading(lt) => Box::new(loading::Loading(lt)),
    }
}

/// Runs `f` into `dir` atomically: the directory appears whole or not at all, and a failed run
/// stays in `<dir>.partial`.
pub fn staged<T>(dir: &Path, f: impl FnOnce(&Path) -> Result<T, DemparError>) -> Result<T, DemparError> {
    staged_keeping(dir, &[], f)
}

/// What a stopped loading run leaves for the next attempt in its `<dir>.partial`: its
/// checkpoints (ours: `checkpoint`; YADE's: yade-scripts/loading.py.tmpl), which it resumes from.
pub const CHECKPOINTS: &[&str] = &["checkpoint", "checkpoint.old"];

/// `staged`, carrying the entries `keep` of a failed or stopped attempt into the new one.
pub fn staged_keeping<T>(
    dir: &Path,
    keep: &[&str],
    f: impl FnOnce(&Path) -> Result<T, DemparError>,
) -> Result<T, DemparError> {
    let stage = StagedDir::begin_keeping(dir, keep)?;
    let v = f(&stage.staging).map_err(|e| match e {
        // Where the files are, named in the message (the innermost stage's, when stages nest):
        // the user asked for `dir`, and they are beside it.
        DemparError::Interrupted { signal, what, kept } => {
            let e = DemparError::Interrupted { signal, what, kept: kept.or_else(|| Some(stage.staging.clone())) };
            mark_incomplete(&stage.staging, Some("interrupted"), &e.to_string(), true);
            e
        }
        e => e,
    })?;
    stage.commit()?;
    Ok(v)
}

/// Marks the run in `dir` as not finished: its `meta.json` says `complete: false` and why
/// (`stop_reason` too, when given), so that nothing reads it as finished. With `create`, a
/// run that wrote no meta.json yet gets one.
fn mark_incomplete(dir: &Path, stop_reason: Option<&str>, detail: &str, create: bool) {
    let p = dir.join("meta.json");
    let read = std::fs::read_to_string(&p).ok().and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    let Some(mut meta) = read.filter(|v| v.is_object()).or_else(|| create.then(|| serde_json::json!({}))) else {
        return;
    };
    meta["complete"] = serde_json::Value::Bool(false);
    if let Some(r) = stop_reason {
        meta["stop_reason"] = serde_json::Value::from(r);
    }
    meta["detail"] = serde_json::Value::from(detail);
    let _ = crate::fsutil::write_atomic(&p, serde_json::to_string_pretty(&meta).unwrap().as_bytes());
}

/// Our engine on a case, into `dir` (atomically).
pub fn run_ours(case: &ResolvedCase, dir: &Path, opts: &RunOptions) -> Result<(), DemparError> {
    staged_keeping(dir, CHECKPOINTS, |d| kind_of(case).run_ours(case, d, opts))
}

/// YADE on a case, into `dir` (atomically): the kind's script, run, and its output read back
/// before it replaces earlier results.
pub fn run_yade(cfg: &YadeConfig, case: &ResolvedCase, dir: &Path) -> Result<(), DemparError> {
    staged_keeping(dir, CHECKPOINTS, |d| run_yade_here(cfg, case, d))
}

/// `run_yade` into `dir` as it is (not staged).
pub fn run_yade_here(cfg: &YadeConfig, case: &ResolvedCase, d: &Path) -> Result<(), DemparError> {
    let kind = kind_of(case);
    let script = cfg.render(case, d, kind.template())?;
    cfg.run_script(&script, d)?;
    let meta = d.join("meta.json");
    if !meta.is_file() {
        return Err(DemparError::Engine(format!(
            "YADE exited normally but wrote no {}: the script did not finish{}",
            meta.display(),
            crate::yade::stderr_tail(d)
        )));
    }
    // YADE's own meta.json says it finished; a result we reject must not read as complete.
    check_yade_bonds(case, d)
        .and_then(|_| kind.check_yade(case, d))
        .inspect_err(|e| mark_incomplete(d, None, &format!("rejected by dempar: {e}"), false))
}

/// After YADE's bonding step its real interactions must be exactly the bond list (the same
/// check as our engine's, on the pairs the script wrote).
fn check_yade_bonds(case: &ResolvedCase, d: &Path) -> Result<(), DemparError> {
    if !case.bonds.check_set {
        return Ok(());
    }
    let p = d.join("bonded.csv");
    let text = std::fs::read_to_string(&p).map_err(|e| {
        DemparError::Engine(format!("{}: missing or unreadable ({e}): the script did not finish", p.display()))
    })?;
    let mut real: Vec<(u32, u32)> = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        let pair = line.split_once(',').and_then(|(a, b)| Some((a.trim().parse().ok()?, b.trim().parse().ok()?)));
        real.push(pair.ok_or_else(|| {
            DemparError::Engine(format!("{}: line {}: {line:?}: expected id1,id2", p.display(), k + 1))
        })?);
    }
    match build::bond_set_difference(&build::bond_candidates(case, real), &case.bonds.pairs) {
        None => Ok(()),
        Some(e) => Err(DemparError::Engine(format!(
            "{}: YADE's interactions after the bonding step differ from the bond list: {e}",
            case.name
        ))),
    }
}

/// The default `--max-output`: 2 GB a run.
pub const MAX_OUTPUT: f64 = 2e9;

/// `--as-yade-resumed-at` and `--save-state-at` (`flag`): for our engine's loading runs, at its
/// record points (where a YADE run's checkpoints are made and a window starts), else exit 2
/// saying why.
pub fn check_record_points(
    c: &ResolvedCase,
    engine: crate::results::Engine,
    flag: &str,
    steps: &[u64],
) -> Result<(), DemparError> {
    let Some(&first) = steps.first() else { return Ok(()) };
    let bad = |why: String| Err(DemparError::Input(format!("{flag} {first}: {why}")));
    if engine != crate::results::Engine::Rust {
        return bad("it is a setting of our engine's run (--engine rust)".into());
    }
    let Some(l) = &c.loading else { return bad(format!("{} has no loading test", c.name)) };
    match steps.iter().find(|&&s| s % l.record_interval != 0 || s == 0 || s >= c.steps) {
        Some(s) => Err(DemparError::Input(format!(
            "{flag} {s}: not a record point of {} (a multiple of its record_interval, {}, between 1 and its {} steps)",
            c.name, l.record_interval, c.steps
        ))),
        None => Ok(()),
    }
}

/// Refuses, before anything runs, a case whose files would be larger than `max` bytes (a step
/// count of 10^12 with a record at every step would fill the disk).
pub fn check_output_size(case: &ResolvedCase, max: f64) -> Result<(), DemparError> {
    let e = case.output_estimate();
    if e > max {
        return Err(DemparError::Input(format!(
            "{}: the run would write about {:.1} GB ({} steps, a record every {}); raise --max-output (bytes, now {:.1e}) \
             or record less often",
            case.source.display(),
            e / 1e9,
            case.steps,
            case.loading.as_ref().map_or(case.output_interval, |l| l.record_interval),
            max
        )));
    }
    Ok(())
}

/// Case files named by the arguments: files as given, directories' `*.json` in name order.
pub fn collect_cases(paths: &[PathBuf]) -> Result<Vec<PathBuf>, DemparError> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| DemparError::Input(format!("{}: cannot list: {e}", p.display())))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "json"))
                .collect();
            v.sort();
            if v.is_empty() {
                return Err(DemparError::Input(format!("{}: no *.json case files in this directory", p.display())));
            }
            out.extend(v);
        } else if p.is_file() {
            out.push(p.clone());
        } else {
            return Err(DemparError::Input(format!("{}: no such case file or directory", p.display())));
        }
    }
    Ok(out)
}

/// A run directory's `meta.json` stepping time (0 when it has none).
pub fn wall_s(dir: &Path) -> f64 {
    std::fs::read_to_string(dir.join("meta.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|m| m["wall_s"].as_f64())
        .unwrap_or(0.0)
}
