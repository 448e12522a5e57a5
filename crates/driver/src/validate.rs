//! `dempar validate`: each case in both engines, compared step by step, with a table on stdout
//! and `verdict.json` in the output directory.

use crate::case::{self, ResolvedCase};
use crate::error::DemparError;
use crate::fsutil::{self, StagedDir};
use crate::parity::{self, CaseVerdict};
use crate::run;
use crate::trace::Trace;
use crate::yade::YadeConfig;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum YadeMode {
    Live,
    Recorded,
    Auto,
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
    #[serde(skip_serializing_if = "Option::is_none")]
    pub metrics: Option<parity::ParityMetrics>,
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

/// Runs one engine into `<dir>` atomically: the directory appears whole or not at all.
fn staged<T>(dir: &Path, f: impl FnOnce(&Path) -> Result<T, DemparError>) -> Result<T, DemparError> {
    let stage = StagedDir::begin(dir)?;
    let v = f(&stage.staging)?;
    stage.commit()?;
    Ok(v)
}

pub fn run_yade(cfg: &YadeConfig, case: &ResolvedCase, dir: &Path) -> Result<(), DemparError> {
    staged(dir, |d| {
        let script = cfg.render(case, d, crate::yade::Script::Parity)?;
        cfg.run_script(&script, d)?;
        let meta = d.join("meta.json");
        if !meta.is_file() {
            return Err(DemparError::Engine(format!(
                "YADE exited normally but wrote no {}: the script did not finish{}",
                meta.display(),
                crate::yade::stderr_tail(d)
            )));
        }
        Ok(())
    })
}

fn validate_case(cfg: &YadeConfig, case: &ResolvedCase, out: &Path) -> CaseReport {
    let dir = out.join(&case.name);
    let mut report = CaseReport {
        name: case.name.clone(),
        source: case.source.display().to_string(),
        pass: false,
        metrics: None,
        failures: vec![],
        wall_s: None,
        error: None,
    };
    if let Err(e) = fsutil::create_dir_all(&dir) {
        report.error = Some(e.to_string());
        return report;
    }
    let (rust_res, yade_res) = std::thread::scope(|s| {
        let y = s.spawn(|| run_yade(cfg, case, &dir.join("yade")));
        let r = staged(&dir.join("rust"), |d| run::run_rust(case, d));
        (r, y.join().unwrap_or_else(|_| Err(DemparError::Engine("YADE runner panicked".into()))))
    });
    if let Err(e) = rust_res.and(yade_res) {
        report.error = Some(e.to_string());
        return report;
    }
    let traces = Trace::read(&dir.join("rust")).and_then(|r| Trace::read(&dir.join("yade")).map(|y| (r, y)));
    match traces {
        Err(e) => report.error = Some(e.to_string()),
        Ok((r, y)) => {
            let CaseVerdict { pass, metrics, failures } = parity::compare(&r, &y, &case.compare);
            report.pass = pass;
            report.metrics = Some(metrics);
            report.failures = failures;
            report.wall_s = Some(WallTimes { rust: r.meta.wall_s, yade: y.meta.wall_s });
        }
    }
    report
}

fn fmt_opt(v: Option<u64>) -> String {
    v.map(|s| s.to_string()).unwrap_or_else(|| "-".into())
}

pub fn print_table(v: &Verdict) {
    println!("YADE {} ({})", v.yade.version, v.yade.mode);
    println!(
        "{:<34} {:>5} {:>12} {:>12} {:>10} {:>13}",
        "case", "pass", "max_rel_F", "max_rel_pos", "first_div", "break r/y"
    );
    for c in &v.cases {
        match &c.metrics {
            Some(m) => println!(
                "{:<34} {:>5} {:>12.3e} {:>12.3e} {:>10} {:>13}",
                c.name,
                if c.pass { "ok" } else { "FAIL" },
                m.max_rel_force_diff,
                m.max_rel_position_diff,
                fmt_opt(m.first_divergent_step),
                format!("{}/{}", fmt_opt(m.first_break_step.rust), fmt_opt(m.first_break_step.yade)),
            ),
            None => println!("{:<34} {:>5}", c.name, "ERROR"),
        }
        for f in &c.failures {
            println!("    {f}");
        }
        if let Some(e) = &c.error {
            println!("    {}", e.replace('\n', "\n    "));
        }
    }
    println!("{}", if v.pass { "all cases pass" } else { "SOME CASES FAIL" });
}

/// Returns the verdict and whether an engine failed (exit 3) as opposed to a verdict (exit 1).
pub fn validate(
    paths: &[PathBuf],
    out: &Path,
    mode: YadeMode,
    cfg: &YadeConfig,
) -> Result<(Verdict, bool), DemparError> {
    let files = collect_cases(paths)?;
    let cases = files.iter().map(|f| case::load(f)).collect::<Result<Vec<_>, _>>()?;
    let mut names = std::collections::HashSet::new();
    for c in &cases {
        if !names.insert(c.name.clone()) {
            return Err(DemparError::Input(format!(
                "{}: case name {:?} is used by another case",
                c.source.display(),
                c.name
            )));
        }
    }
    if mode == YadeMode::Recorded {
        return Err(DemparError::Input(
            "--yade recorded: recorded YADE references are not available yet (they come with the compare-and-report work); use --yade live".into(),
        ));
    }
    let version = cfg.version()?;
    fsutil::create_dir_all(out)?;
    let reports: Vec<CaseReport> = cases.iter().map(|c| validate_case(cfg, c, out)).collect();
    let engine_failed = reports.iter().any(|r| r.error.is_some());
    let verdict =
        Verdict { yade: YadeInfo { version, mode: "live" }, pass: reports.iter().all(|r| r.pass), cases: reports };
    fsutil::write_atomic(&out.join("verdict.json"), serde_json::to_string_pretty(&verdict).unwrap().as_bytes())?;
    Ok((verdict, engine_failed))
}
