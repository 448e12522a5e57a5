//! One job of a matrix, as a Slurm array task or a local worker runs it:
//! `dempar matrix-task DIR INDEX`. Its result directory appears whole with its `job.json`, or
//! not at all; `logs/<index>.status.json` says how it ended (a signal: cancelled, to be rerun).

use super::{job_case, read_plan, status_path, JobRecord, JobState, TaskStatus};
use crate::error::DemparError;
use crate::results::Engine;
use crate::runs::{run_yade_here, staged_keeping, RunOptions};
use crate::yade::YadeConfig;
use std::path::Path;
use std::time::{Duration, Instant};

fn write_status(out: &Path, job: &super::Job, state: JobState, err: Option<&DemparError>, wall_s: Option<f64>) {
    let (message, unstable) = (err.map(|e| e.to_string()), matches!(err, Some(DemparError::Unstable(_))));
    let s = TaskStatus { state, hash: job.hash.clone(), message, wall_s, unstable };
    // A status that cannot be written leaves the job "missing": it is run again next time.
    let _ = crate::fsutil::write_atomic(&status_path(out, job), serde_json::to_string_pretty(&s).unwrap().as_bytes());
}

/// Runs job `index` of the matrix in `out`.
pub fn run_task(out: &Path, index: usize) -> Result<(), DemparError> {
    crate::interrupt::install();
    let plan = read_plan(out)?;
    let job = plan.jobs.get(index).ok_or_else(|| {
        DemparError::Input(format!(
            "{}: no job {index} (the plan has {})",
            out.join("plan.json").display(),
            plan.jobs.len()
        ))
    })?;
    eprintln!("matrix task {index}: {} in {}", job.label, job.engine);
    write_status(out, job, JobState::Running, None, None);
    let t0 = Instant::now();
    let result = (|| {
        let progress_every = task_progress_every()?;
        let case = job_case(&job.case_file, &job.params)?;
        // A job stopped before (a timeout, a cancelled task) resumes from its checkpoint.
        let checkpoint_every = crate::yade::checkpoint_every_from_env()?;
        staged_keeping(&out.join(&job.dir), crate::runs::CHECKPOINTS, |d| {
            match job.engine {
                Engine::Rust => {
                    let o = RunOptions {
                        quiet: false,
                        progress_every,
                        threads: plan.threads,
                        checkpoint_every,
                        ..Default::default()
                    };
                    crate::runs::kind_of(&case).run_ours(&case, d, &o)?
                }
                Engine::Yade => {
                    // The timeout grows with the job (a paper-scale YADE run takes hours).
                    let timeout = plan.yade.timeout_s.max(3.0 * job.estimate_s);
                    let mut cfg = YadeConfig::from_env(Duration::from_secs_f64(timeout), plan.yade.scripts_dir.clone());
                    cfg.program = plan.yade.program.clone();
                    (cfg.progress, cfg.progress_every) = (true, progress_every);
                    cfg.checkpoint_every = checkpoint_every;
                    run_yade_here(&cfg, &case, d)?
                }
            }
            let record = JobRecord {
                hash: job.hash.clone(),
                label: job.label.clone(),
                engine: job.engine,
                wall_s: t0.elapsed().as_secs_f64(),
            };
            crate::fsutil::write_atomic(&d.join("job.json"), serde_json::to_string_pretty(&record).unwrap().as_bytes())
        })
    })();
    let wall = Some(t0.elapsed().as_secs_f64());
    match &result {
        Ok(()) => write_status(out, job, JobState::Done, None, wall),
        Err(e @ DemparError::Interrupted { .. }) => write_status(out, job, JobState::Cancelled, Some(e), wall),
        Err(e) => write_status(out, job, JobState::Failed, Some(e), wall),
    }
    result
}

/// How often a task's log gets a progress line (step, strain, stress and the time left, from
/// either engine), so that `tail logs/N.log` tells how far an hours-long job is:
/// `DEMPAR_TASK_PROGRESS_S` seconds, 60 by default; anything but a number of seconds >= 0 is
/// an error, not a silent 60.
pub(super) fn task_progress_every() -> Result<Duration, DemparError> {
    let Ok(v) = std::env::var("DEMPAR_TASK_PROGRESS_S") else {
        return Ok(Duration::from_secs(60));
    };
    v.trim().parse::<f64>().ok().and_then(|s| Duration::try_from_secs_f64(s).ok()).ok_or_else(|| {
        DemparError::Input(format!(
            "DEMPAR_TASK_PROGRESS_S = {v:?}: expected the seconds between a matrix task's progress lines (a number >= 0)"
        ))
    })
}
