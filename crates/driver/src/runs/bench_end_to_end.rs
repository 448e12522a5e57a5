//! `dempar bench CASE --end-to-end`: a whole loading run, to its post-peak stop, in both engines
//! as `dempar run` makes it (ours on T threads; YADE's script at its own speed, `O.run` with
//! PyRunner records, -j1), each timed whole: wall time, CPU time and peak memory (RSS). Unlike
//! `bench`, this includes what a user waits for: the specimen, the bonding step, the records.

use super::{run_yade_here, staged, RunOptions};
use crate::case::ResolvedCase;
use crate::error::DemparError;
use crate::results::loading::read_summary;
use crate::yade::YadeConfig;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

#[derive(Debug, Clone, Serialize)]
pub struct WholeRun {
    pub engine: &'static str,
    pub threads: usize,
    pub steps: u64,
    pub peak_stress: f64,
    pub stop_reason: String,
    pub wall_s: f64,
    pub cpu_s: f64,
    /// Peak resident set size (MB): of our process, or of the YADE child.
    pub max_rss_mb: f64,
}

#[derive(Debug, Serialize)]
pub struct EndToEnd {
    pub case: String,
    pub rust: WholeRun,
    pub yade: WholeRun,
    /// YADE's wall time over ours.
    pub ratio_wall: f64,
    /// YADE's CPU time over ours.
    pub ratio_cpu: f64,
    /// The two runs' curves are byte-identical (the same test, bit for bit).
    pub same_curve: bool,
}

/// CPU seconds and peak RSS (MB) of this process (`RUSAGE_SELF`) or of its waited-for
/// children (`RUSAGE_CHILDREN`).
fn usage(who: libc::c_int) -> (f64, f64) {
    // SAFETY: getrusage only writes the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(who, &mut u) };
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    (secs(u.ru_utime) + secs(u.ru_stime), u.ru_maxrss as f64 / 1024.0)
}

fn whole(
    engine: &'static str,
    threads: usize,
    dir: &Path,
    wall_s: f64,
    cpu_s: f64,
    max_rss_mb: f64,
) -> Result<WholeRun, DemparError> {
    let s = read_summary(dir)?;
    Ok(WholeRun {
        engine,
        threads,
        steps: s.meta.steps,
        peak_stress: s.peak_stress,
        stop_reason: s.meta.stop_reason.to_string(),
        wall_s,
        cpu_s,
        max_rss_mb,
    })
}

/// Runs `case` (a loading test) whole in both engines into `out/rust` and `out/yade`.
pub fn end_to_end(cfg: &YadeConfig, case: &ResolvedCase, threads: usize, out: &Path) -> Result<EndToEnd, DemparError> {
    if case.loading.is_none() {
        return Err(DemparError::Input(format!(
            "{}: --end-to-end times a loading test to its stop: the case has no `loading` section",
            case.source.display()
        )));
    }
    let (rd, yd) = (out.join("rust"), out.join("yade"));
    let (c0, t0) = (usage(libc::RUSAGE_SELF).0, Instant::now());
    let opts = RunOptions { threads, ..RunOptions::default() };
    staged(&rd, |d| super::kind_of(case).run_ours(case, d, &opts))?;
    let (wall, (c1, rss)) = (t0.elapsed().as_secs_f64(), usage(libc::RUSAGE_SELF));
    let rust = whole("rust", threads, &rd, wall, c1 - c0, rss)?;
    let (y0, t0) = (usage(libc::RUSAGE_CHILDREN).0, Instant::now());
    // Timed whole: no checkpoints saved, and none of an earlier attempt resumed from.
    let cfg = YadeConfig { checkpoint_every: None, ..cfg.clone() };
    staged(&yd, |d| run_yade_here(&cfg, case, d))?;
    let (wall, (y1, yrss)) = (t0.elapsed().as_secs_f64(), usage(libc::RUSAGE_CHILDREN));
    let yade = whole("yade", 1, &yd, wall, y1 - y0, yrss)?;
    let curve = |d: &Path| std::fs::read(d.join("curve.csv")).ok();
    let e = EndToEnd {
        case: case.name.clone(),
        ratio_wall: yade.wall_s / rust.wall_s.max(1e-12),
        ratio_cpu: yade.cpu_s / rust.cpu_s.max(1e-12),
        same_curve: curve(&rd).is_some() && curve(&rd) == curve(&yd),
        rust,
        yade,
    };
    crate::fsutil::write_atomic(&out.join("bench.json"), serde_json::to_string_pretty(&e).unwrap().as_bytes())?;
    Ok(e)
}
