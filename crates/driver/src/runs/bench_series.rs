//! `dempar bench-series`: the stepping bench of several cases (one grading at several specimen
//! sizes, say) in both engines, each pair as `dempar bench` runs it, with the cost per contact-step
//! against the spheres as a table (`series.json`, `series.csv`) and a plot (`series.svg`): does a
//! step cost the same per contact in a large specimen as in a small one?

use super::bench::{bench, Bench};
use crate::error::DemparError;
use crate::fsutil;
use crate::yade::YadeConfig;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One case of the series: its size and both engines' cost.
#[derive(Debug, Serialize)]
pub struct Row {
    pub case: String,
    pub spheres: usize,
    /// Real interactions at the end of our run (YADE's count is in its bench.json).
    pub interactions: usize,
    pub steps: u64,
    pub rust_ns_per_interaction_step: f64,
    pub yade_ns_per_interaction_step: f64,
    /// Our steps per second over YADE's, as `dempar bench` gives it.
    pub ratio_steps_per_s: f64,
    /// Our cost per contact-step over the first (smallest) case's.
    pub rust_cost_over_first: f64,
    pub yade_cost_over_first: f64,
}

#[derive(Debug, Serialize)]
pub struct Series {
    pub threads: u32,
    pub rows: Vec<Row>,
}

/// Benches each case in turn into `out/<case>/` (bench.json and YADE's files), then writes the
/// series; the rows in the order of the cases, the ratios against the first.
pub fn bench_series(
    cfg: &YadeConfig,
    cases: &[PathBuf],
    steps: u64,
    threads: u32,
    out: &Path,
    progress: bool,
) -> Result<Series, DemparError> {
    let files = super::collect_cases(cases)?;
    let mut benches: Vec<Bench> = Vec::new();
    for f in &files {
        let c = crate::case::load(f)?;
        let dir = out.join(&c.name);
        fsutil::create_dir_all(&dir)?;
        let b = bench(cfg, &c, steps, threads, false, 1, &dir, progress)?;
        if progress {
            eprintln!(
                "bench-series: {}: {} spheres, {} interactions: ours {:.1} ns, YADE {:.1} ns per interaction-step",
                c.name,
                b.rust.bodies,
                b.rust.interactions,
                b.rust.ns_per_interaction_step,
                b.yade.ns_per_interaction_step
            );
        }
        benches.push(b);
    }
    let first = |f: fn(&Bench) -> f64| benches.first().map_or(f64::NAN, f);
    let (rust0, yade0) = (first(|b| b.rust.ns_per_interaction_step), first(|b| b.yade.ns_per_interaction_step));
    let rows = benches
        .iter()
        .map(|b| Row {
            case: b.case.clone(),
            spheres: b.rust.bodies,
            interactions: b.rust.interactions,
            steps: b.rust.steps,
            rust_ns_per_interaction_step: b.rust.ns_per_interaction_step,
            yade_ns_per_interaction_step: b.yade.ns_per_interaction_step,
            ratio_steps_per_s: b.ratio_steps_per_s,
            rust_cost_over_first: b.rust.ns_per_interaction_step / rust0,
            yade_cost_over_first: b.yade.ns_per_interaction_step / yade0,
        })
        .collect();
    let series = Series { threads, rows };
    fsutil::write_atomic(&out.join("series.json"), serde_json::to_string_pretty(&series).unwrap().as_bytes())?;
    fsutil::write_atomic(&out.join("series.csv"), csv(&series).as_bytes())?;
    fsutil::write_atomic(&out.join("series.svg"), svg(&series).as_bytes())?;
    Ok(series)
}

fn csv(s: &Series) -> String {
    let mut out = String::from(
        "case,spheres,interactions,steps,rust_ns_per_interaction_step,yade_ns_per_interaction_step,ratio_steps_per_s\n",
    );
    for r in &s.rows {
        out.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            r.case,
            r.spheres,
            r.interactions,
            r.steps,
            r.rust_ns_per_interaction_step,
            r.yade_ns_per_interaction_step,
            r.ratio_steps_per_s
        ));
    }
    out
}

/// Cost per contact-step against the spheres (log axis), both engines.
fn svg(s: &Series) -> String {
    use crate::report::plots::{log_x_lines_plot, Line, PALETTE};
    let line = |f: fn(&Row) -> f64| -> Vec<(f64, f64)> { s.rows.iter().map(|r| (r.spheres as f64, f(r))).collect() };
    let (ours, yade) = (line(|r| r.rust_ns_per_interaction_step), line(|r| r.yade_ns_per_interaction_step));
    let (ours_name, yade_name) = (format!("ours, {} thread(s)", s.threads), format!("YADE -j{}", s.threads));
    let lines = [
        Line { name: &ours_name, color: PALETTE[0], dashed: false, points: &ours },
        Line { name: &yade_name, color: PALETTE[1], dashed: true, points: &yade },
    ];
    log_x_lines_plot("Cost per contact-step against specimen size", "spheres", "ns per interaction-step", &lines)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_and_the_plot_hold_every_row() {
        let row = |case: &str, spheres: usize, rust: f64, yade: f64| Row {
            case: case.into(),
            spheres,
            interactions: 2 * spheres,
            steps: 300,
            rust_ns_per_interaction_step: rust,
            yade_ns_per_interaction_step: yade,
            ratio_steps_per_s: yade / rust,
            rust_cost_over_first: 1.0,
            yade_cost_over_first: 1.0,
        };
        let s = Series { threads: 1, rows: vec![row("a", 2000, 30.0, 400.0), row("b", 30000, 45.0, 420.0)] };
        let text = csv(&s);
        assert_eq!(text.lines().count(), 3);
        assert!(text.contains("\nb,30000,60000,300,45,420,9.333333333333334\n"), "{text}");
        let plot = svg(&s);
        assert!(plot.starts_with("<svg") && plot.matches("<path").count() == 2, "{plot}");
        assert!(plot.contains("YADE -j1") && plot.contains("ours, 1 thread(s)"));
    }
}
