//! `dempar validate`: each case in both engines, compared step by step, with a table on stdout
//! and `verdict.json` in the output directory.

use crate::case::{self, ResolvedCase};
use crate::error::DemparError;
use crate::fsutil::{self, StagedDir};
use crate::parity;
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
    /// "parity" (a per-step trace) or "loading" (a loading test's curve and cracks).
    pub kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub metrics: Option<serde_json::Value>,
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
    pub sweep: Option<crate::sweep::SweepVerdict>,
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

/// Runs YADE on a case into `dir` (atomically): its parity trace, or its loading test.
pub fn run_yade(cfg: &YadeConfig, case: &ResolvedCase, dir: &Path) -> Result<(), DemparError> {
    staged(dir, |d| {
        let kind = if case.loading.is_some() { crate::yade::Script::Loading } else { crate::yade::Script::Parity };
        let script = cfg.render(case, d, kind)?;
        cfg.run_script(&script, d)?;
        let meta = d.join("meta.json");
        if !meta.is_file() {
            return Err(DemparError::Engine(format!(
                "YADE exited normally but wrote no {}: the script did not finish{}",
                meta.display(),
                crate::yade::stderr_tail(d)
            )));
        }
        // Read back before it replaces earlier results: a truncated or garbled trace is an error.
        if case.loading.is_some() {
            crate::loadtest::summarize(d)?;
        } else {
            Trace::read(d)?;
        }
        Ok(())
    })
}

/// Runs our engine on a case into `dir` (atomically).
pub fn run_ours(case: &ResolvedCase, dir: &Path) -> Result<(), DemparError> {
    staged(dir, |d| {
        if case.loading.is_some() {
            crate::loadtest::run_rust(case, d, true)?;
            crate::loadtest::summarize(d)?;
        } else {
            run::run_rust(case, d)?;
        }
        Ok(())
    })
}

/// Where YADE's side of a comparison comes from.
#[derive(Debug, Clone)]
pub enum YadeSource {
    Live(YadeConfig),
    Recorded(PathBuf),
}

fn validate_case(src: &YadeSource, case: &ResolvedCase, out: &Path) -> CaseReport {
    let dir = out.join(&case.name);
    let mut report = CaseReport {
        name: case.name.clone(),
        source: case.source.display().to_string(),
        pass: false,
        kind: if case.loading.is_some() { "loading" } else { "parity" },
        metrics: None,
        failures: vec![],
        wall_s: None,
        error: None,
    };
    let result = (|| -> Result<(), DemparError> {
        fsutil::create_dir_all(&dir)?;
        let yade_dir = match src {
            YadeSource::Live(cfg) => {
                let (r, y) = std::thread::scope(|s| {
                    let y = s.spawn(|| run_yade(cfg, case, &dir.join("yade")));
                    let r = run_ours(case, &dir.join("rust"));
                    (r, y.join().unwrap_or_else(|_| Err(DemparError::Engine("YADE runner panicked".into()))))
                });
                r.and(y)?;
                dir.join("yade")
            }
            YadeSource::Recorded(root) => {
                let (ref_dir, _) = crate::references::find(case, root)?;
                run_ours(case, &dir.join("rust"))?;
                ref_dir
            }
        };
        let rust_dir = dir.join("rust");
        if let Some(lt) = &case.loading {
            let v = crate::compare::compare(
                &rust_dir,
                &yade_dir,
                lt.test == "tension",
                lt.height,
                &case.compare.tolerances,
            )?;
            let wall = |d: &Path| -> f64 {
                std::fs::read_to_string(d.join("meta.json"))
                    .ok()
                    .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                    .and_then(|m| m["wall_s"].as_f64())
                    .unwrap_or(0.0)
            };
            report.wall_s = Some(WallTimes { rust: wall(&rust_dir), yade: wall(&yade_dir) });
            report.pass = v.pass;
            report.failures = v.failures;
            report.metrics = Some(serde_json::to_value(&v.metrics).unwrap());
            return Ok(());
        }
        let r = Trace::read(&rust_dir)?;
        let verdict = match src {
            YadeSource::Live(_) => {
                let y = Trace::read(&yade_dir)?;
                report.wall_s = Some(WallTimes { rust: r.meta.wall_s, yade: y.meta.wall_s });
                parity::compare(&r, &y, &case.compare)
            }
            YadeSource::Recorded(_) => {
                let text = std::fs::read_to_string(yade_dir.join("trace-digests.json"))
                    .map_err(|e| DemparError::Input(format!("{}: {e}", yade_dir.display())))?;
                let rec: crate::references::ParityReference = serde_json::from_str(&text)
                    .map_err(|e| DemparError::Input(format!("{}: malformed: {e}", yade_dir.display())))?;
                report.wall_s = Some(WallTimes { rust: r.meta.wall_s, yade: rec.meta.wall_s });
                parity::compare_digests(&r, &rec)
            }
        };
        report.pass = verdict.pass;
        report.failures = verdict.failures;
        report.metrics = Some(serde_json::to_value(&verdict.metrics).unwrap());
        Ok(())
    })();
    if let Err(e) = result {
        report.error = Some(e.to_string());
    }
    report
}

fn fmt_opt(v: Option<u64>) -> String {
    v.map(|s| s.to_string()).unwrap_or_else(|| "-".into())
}

pub fn print_table(v: &Verdict) {
    println!("YADE {} ({})", v.yade.version, v.yade.mode);
    println!("{:<34} {:>5} {:>8}  details", "case", "pass", "kind");
    for c in &v.cases {
        let status = if c.error.is_some() {
            "ERROR"
        } else if c.pass {
            "ok"
        } else {
            "FAIL"
        };
        let detail = match (&c.metrics, c.kind) {
            (Some(m), "parity") => format!(
                "max_rel_F {:.3e}  max_rel_pos {:.3e}  first_div {}  break r/y {}/{}",
                m["max_rel_force_diff"].as_f64().unwrap_or(f64::NAN),
                m["max_rel_position_diff"].as_f64().unwrap_or(f64::NAN),
                fmt_opt(m["first_divergent_step"].as_u64()),
                fmt_opt(m["first_break_step"]["rust"].as_u64()),
                fmt_opt(m["first_break_step"]["yade"].as_u64()),
            ),
            (Some(m), _) => format!(
                "peak_stress_rel_err {:.2e}  modulus_rel_err {:.2e}  crack_map_correlation {:.3}",
                m["peak_stress_rel_err"]["value"].as_f64().unwrap_or(f64::NAN),
                m["modulus_rel_err"]["value"].as_f64().unwrap_or(f64::NAN),
                m["crack_map_correlation"]["value"].as_f64().unwrap_or(f64::NAN),
            ),
            (None, _) => String::new(),
        };
        println!("{:<34} {:>5} {:>8}  {detail}", c.name, status, c.kind);
        for f in &c.failures {
            println!("    {f}");
        }
        if let Some(e) = &c.error {
            println!("    {}", e.replace('\n', "\n    "));
        }
    }
    if let Some(sw) = &v.sweep {
        println!(
            "{:<34} {:>5} {:>8}  {} sweep of {}, {} runs: our engine at the reference setting {}",
            "speed against error",
            if sw.pass { "ok" } else { "FAIL" },
            "sweep",
            sw.param,
            sw.case,
            sw.points,
            match sw.rust_at_reference_identical {
                Some(true) => "identical to YADE",
                Some(false) => "DIFFERS from YADE",
                None => "not run",
            }
        );
    }
    println!("{}", if v.pass { "all cases pass" } else { "SOME CASES FAIL" });
}

/// Returns the verdict and whether an engine failed (exit 3) as opposed to a verdict (exit 1).
pub fn validate(
    paths: &[PathBuf],
    out: &Path,
    mode: YadeMode,
    cfg: &YadeConfig,
    references: &Path,
    sweep: Option<&Path>,
) -> Result<(Verdict, bool), DemparError> {
    let files = collect_cases(paths)?;
    let sweep = sweep.map(|d| crate::sweep::read(d).map(|s| crate::sweep::SweepVerdict::of(d, &s))).transpose()?;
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
    let live = match mode {
        YadeMode::Live => true,
        YadeMode::Recorded => false,
        YadeMode::Auto => cfg.available(),
    };
    let (src, version, mode_name) = if live {
        (YadeSource::Live(cfg.clone()), cfg.version()?, "live")
    } else {
        let mut version = String::from("unknown");
        for c in &cases {
            version = crate::references::find(c, references)?.1.yade_version;
        }
        (YadeSource::Recorded(references.to_path_buf()), version, "recorded")
    };
    fsutil::create_dir_all(out)?;
    let reports: Vec<CaseReport> = cases.iter().map(|c| validate_case(&src, c, out)).collect();
    let engine_failed = reports.iter().any(|r| r.error.is_some());
    let pass = reports.iter().all(|r| r.pass) && sweep.as_ref().is_none_or(|s| s.pass);
    let verdict = Verdict { yade: YadeInfo { version, mode: mode_name }, pass, cases: reports, sweep };
    fsutil::write_atomic(&out.join("verdict.json"), serde_json::to_string_pretty(&verdict).unwrap().as_bytes())?;
    let yade_dir = |name: &str| match &src {
        YadeSource::Live(_) => out.join(name).join("yade"),
        YadeSource::Recorded(root) => root.join(name),
    };
    crate::report::write(out, &verdict, &yade_dir)?;
    Ok((verdict, engine_failed))
}
