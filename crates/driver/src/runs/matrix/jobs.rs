//! Where each job of a matrix stands, from the files in its directory alone (so that any
//! process, a Slurm task's or a later submission's, sees the same): its state, its own status
//! file, its log, the tallies and progress line, and the failures with their logs' ends.

use super::{Job, Plan};
use crate::error::DemparError;
use crate::fsutil;
use crate::results::Engine;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where a job stands, from the files in the matrix directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JobState {
    /// Its result carries the plan's hash.
    Done,
    /// Not run, or its result is stale (another hash).
    Missing,
    Running,
    /// The engine failed or went unstable (it would again: rerun on request).
    Failed,
    /// Interrupted: a signal, a cancelled or timed-out task (rerun when submitted again).
    Cancelled,
}

/// A task's own account of its run, `DIR/logs/<index>.status.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TaskStatus {
    pub state: JobState,
    pub hash: String,
    pub message: Option<String>,
    pub wall_s: Option<f64>,
    /// Failed because the run blew up (exit 3, "unstable"), not because an engine broke.
    #[serde(default)]
    pub unstable: bool,
}

/// A job's status file, if it has one for its current inputs.
pub fn task_status(out: &Path, job: &Job) -> Option<TaskStatus> {
    std::fs::read_to_string(status_path(out, job))
        .ok()
        .and_then(|t| serde_json::from_str::<TaskStatus>(&t).ok())
        .filter(|s| s.hash == job.hash)
}

/// What `job.json` in a finished job's directory holds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct JobRecord {
    pub hash: String,
    pub label: String,
    pub engine: Engine,
    pub wall_s: f64,
}

pub fn status_path(out: &Path, job: &Job) -> PathBuf {
    out.join("logs").join(format!("{}.status.json", job.index))
}

pub fn log_path(out: &Path, job: &Job) -> PathBuf {
    out.join("logs").join(format!("{}.log", job.index))
}

/// The state of a job.
pub fn state(out: &Path, job: &Job) -> JobState {
    let done = std::fs::read_to_string(out.join(&job.dir).join("job.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<JobRecord>(&t).ok())
        .is_some_and(|r| r.hash == job.hash);
    if done {
        return JobState::Done;
    }
    match task_status(out, job) {
        Some(s) if s.state != JobState::Done => s.state,
        _ => JobState::Missing,
    }
}

/// The last lines of a job's log.
pub fn log_tail(out: &Path, job: &Job, lines: usize) -> String {
    let text = std::fs::read_to_string(log_path(out, job)).unwrap_or_default();
    let all: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

/// The jobs a submission runs: missing, stale or cancelled ones, and the failed ones if asked.
pub fn to_run(out: &Path, plan: &Plan, rerun_failed: bool) -> Vec<usize> {
    plan.jobs
        .iter()
        .filter(|j| match state(out, j) {
            JobState::Done => false,
            JobState::Failed => rerun_failed,
            JobState::Missing | JobState::Cancelled | JobState::Running => true,
        })
        .map(|j| j.index)
        .collect()
}

/// Writes the plan (atomically), after checking that the directory can hold it.
pub fn write_plan(out: &Path, plan: &Plan) -> Result<(), DemparError> {
    fsutil::create_dir_all(&out.join("logs"))?;
    fsutil::write_atomic(&out.join("plan.json"), serde_json::to_string_pretty(plan).unwrap().as_bytes())
}

pub fn read_plan(out: &Path) -> Result<Plan, DemparError> {
    let p = out.join("plan.json");
    let t =
        std::fs::read_to_string(&p).map_err(|e| DemparError::Input(format!("{}: cannot read: {e}", p.display())))?;
    serde_json::from_str(&t).map_err(|e| DemparError::Input(format!("{}: malformed: {e}", p.display())))
}

/// The counts of the jobs' states.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Tally {
    pub done: usize,
    pub running: usize,
    pub failed: usize,
    pub cancelled: usize,
    pub missing: usize,
}

pub fn tally(out: &Path, plan: &Plan) -> Tally {
    tally_of(&plan.jobs.iter().map(|j| state(out, j)).collect::<Vec<_>>())
}

/// A submission's progress: when it started and, for each job it runs or follows, where that
/// job stood then. Only a job that had not started then and has finished since tells how fast
/// the work goes: a job found done (cached) took no time here, and one already running had been
/// running for an unknown time (with 19 of 20 cached, counting them made an hour-long job look a
/// second from the end).
pub struct Progress {
    started: std::time::Instant,
    tracked: Vec<Tracked>,
}

struct Tracked {
    index: usize,
    running_at_start: bool,
    /// Its status file's text at the start: a failed or cancelled job has ended in this
    /// submission once the file says something else.
    status_at_start: Option<String>,
}

/// Where one tracked job stands for the estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Course {
    /// Not ended yet.
    Pending,
    /// Ended in this submission, done, having not yet started at its start: its estimate and
    /// the elapsed time measure the pace.
    Measured,
    /// Ended otherwise (failed, cancelled, or done after it was already running).
    Ended,
}

impl Progress {
    /// `tracked`: the jobs this submission runs or follows.
    pub fn start(out: &Path, plan: &Plan, tracked: &[usize]) -> Self {
        let tracked = tracked
            .iter()
            .map(|&k| {
                let j = &plan.jobs[k];
                Tracked {
                    index: k,
                    running_at_start: state(out, j) == JobState::Running,
                    status_at_start: std::fs::read_to_string(status_path(out, j)).ok(),
                }
            })
            .collect();
        Progress { started: std::time::Instant::now(), tracked }
    }

    fn courses(&self, out: &Path, plan: &Plan) -> Vec<(f64, Course)> {
        self.tracked
            .iter()
            .map(|t| {
                let j = &plan.jobs[t.index];
                let course = match state(out, j) {
                    JobState::Done if t.running_at_start => Course::Ended,
                    JobState::Done => Course::Measured,
                    JobState::Failed | JobState::Cancelled
                        if std::fs::read_to_string(status_path(out, j)).ok() != t.status_at_start =>
                    {
                        Course::Ended
                    }
                    _ => Course::Pending,
                };
                (j.estimate_s, course)
            })
            .collect()
    }

    /// A progress line: how many jobs are done, running, failed, the time so far and an
    /// estimate of what remains.
    pub fn line(&self, out: &Path, plan: &Plan) -> String {
        let t = tally(out, plan);
        let el = self.started.elapsed().as_secs_f64();
        let eta = match time_left_s(el, &self.courses(out, plan)) {
            Some(s) => format!(", about {s:.0} s left"),
            None => String::new(),
        };
        format!(
            "matrix: {}/{} done, {} running, {} failed, {} cancelled, {:.0} s elapsed{eta}",
            t.done,
            plan.jobs.len(),
            t.running,
            t.failed,
            t.cancelled,
            el
        )
    }
}

/// The time left: the estimates of the jobs measured in this submission against the time they
/// took (the parallelism is in the elapsed time), applied to the estimates of the jobs pending.
/// None until one job has been measured, or when nothing is pending.
pub fn time_left_s(elapsed_s: f64, jobs: &[(f64, Course)]) -> Option<f64> {
    let sum = |c: Course| jobs.iter().filter(|j| j.1 == c).map(|j| j.0).sum::<f64>();
    let (measured, pending) = (sum(Course::Measured), sum(Course::Pending));
    (measured > 0.0 && pending > 0.0).then(|| elapsed_s / measured * pending)
}

fn tally_of(states: &[JobState]) -> Tally {
    let mut t = Tally::default();
    for st in states {
        match st {
            JobState::Done => t.done += 1,
            JobState::Running => t.running += 1,
            JobState::Failed => t.failed += 1,
            JobState::Cancelled => t.cancelled += 1,
            JobState::Missing => t.missing += 1,
        }
    }
    t
}

/// A job that failed and was not rerun, with the end of its log.
#[derive(Debug, Clone, Serialize)]
pub struct FailedJob {
    pub index: usize,
    pub label: String,
    pub engine: Engine,
    pub state: JobState,
    pub message: Option<String>,
    pub log_tail: String,
}

/// The jobs that failed or were cancelled, with their messages and logs.
pub fn failures(out: &Path, plan: &Plan) -> Vec<FailedJob> {
    plan.jobs
        .iter()
        .filter_map(|j| {
            let st = state(out, j);
            if !matches!(st, JobState::Failed | JobState::Cancelled) {
                return None;
            }
            let message = task_status(out, j).and_then(|s| s.message);
            Some(FailedJob {
                index: j.index,
                label: j.label.clone(),
                engine: j.engine,
                state: st,
                message,
                log_tail: log_tail(out, j, 8),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{time_left_s, Course::*};

    #[test]
    fn jobs_cached_or_already_running_do_not_measure_the_pace() {
        // 19 cached (not tracked), one running: no estimate yet (it used to say "about 1 s left").
        assert_eq!(time_left_s(600.0, &[(100.0, Pending)]), None);
        // A followed job that was running before and has ended does not count either.
        assert_eq!(time_left_s(10.0, &[(3000.0, Ended), (100.0, Pending)]), None);
    }

    #[test]
    fn the_estimate_scales_the_plans_bounds_by_the_time_measured_jobs_took() {
        // Job 1 (bound 10 s) took 5 s here: job 2's bound of 30 s becomes 15 s; a job that
        // failed or was cancelled in this submission is not waited for.
        let left = time_left_s(5.0, &[(10.0, Measured), (30.0, Pending), (50.0, Ended)]).unwrap();
        assert!((left - 15.0).abs() < 1e-12, "{left}");
        assert_eq!(time_left_s(5.0, &[(1.0, Measured), (1.0, Ended)]), None);
    }
}
