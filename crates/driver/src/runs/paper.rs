//! `dempar paper`: the loading tests of Nitka & Tejchman's study (fixtures/cases/paper) in our
//! engine and in YADE (live through the matrix, or its recorded references), then one row per
//! case and engine, the paper's trends for each engine, how the two engines agree, and the
//! report: `DIR/paper.json`, `DIR/paper.md` (the same as Markdown), `DIR/report.html`.

use super::matrix;
use crate::case::{CaseKind, ResolvedCase};
use crate::compare::figures;
pub use crate::compare::paper::{Agreement, Paper};
use crate::compare::trends::{trends_with, PaperRow};
use crate::error::DemparError;
use crate::fsutil;
use crate::results::loading::{read_curve, read_events, read_summary};
use crate::results::references;
use crate::results::Engine;
use crate::runs::validate::YadeMode;
use crate::yade::YadeConfig;
use std::path::{Path, PathBuf};

pub struct Request<'a> {
    pub cases: Vec<PathBuf>,
    pub engines: Vec<Engine>,
    pub yade: YadeMode,
    pub only: Vec<String>,
    pub out: &'a Path,
    pub references: PathBuf,
    /// Where the recorded windows live (`dempar window --record-into`).
    pub windows: PathBuf,
    /// Specimens per case in our engine (`--seeds`): the case's own and `seeds - 1` more.
    pub seeds: usize,
    /// How the runs are run (the matrix's backend and options); they are always waited for.
    pub run: matrix::Options,
}

/// Where one case's YADE side comes from.
enum YadeSideOf {
    Live,
    /// The reference's directory and the YADE version its stamp names.
    Recorded(PathBuf, String),
    /// `--yade recorded` and no reference was ever recorded for it (a stale one is an error).
    NotRecorded,
    None,
}

/// The paper's cases, from the arguments (default: fixtures/cases/paper), keeping `only`.
fn cases(req: &Request) -> Result<Vec<(PathBuf, ResolvedCase)>, DemparError> {
    let paths = if req.cases.is_empty() { vec![PathBuf::from("fixtures/cases/paper")] } else { req.cases.clone() };
    // A case left out by `--only` is not resolved: a paper specimen takes seconds to pack.
    let mut files = Vec::new();
    for f in super::collect_cases(&paths)? {
        if req.only.is_empty() || req.only.contains(&crate::case::name_of(&crate::case::read_file(&f)?, &f)) {
            files.push(f);
        }
    }
    let wanted: Vec<(&Path, &[(String, f64)])> = files.iter().map(|f| (f.as_path(), &[][..])).collect();
    super::params::resolve_in_parallel(&wanted);
    let mut out = Vec::new();
    for f in files {
        // Through the matrix's resolver, which keeps it for the plan that hashes it next.
        let c = matrix::job_case(&f, &[])?;
        if !matches!(c.kind(), CaseKind::Loading(_)) {
            return Err(DemparError::Input(format!(
                "{}: no `loading` section: dempar paper runs loading tests",
                f.display()
            )));
        }
        out.push((f, c));
    }
    for n in &req.only {
        if !out.iter().any(|(_, c)| &c.name == n) {
            return Err(DemparError::Input(format!("--only {n}: not one of the paper's cases given")));
        }
    }
    Ok(out)
}

/// One run's row, from its result directory.
fn row(case: &ResolvedCase, engine: Engine, dir: &Path) -> Result<PaperRow, DemparError> {
    let s = read_summary(dir)?;
    let lt = case.loading.as_ref().expect("a loading case");
    let events = read_events(&dir.join("events.csv"))?;
    let curve = read_curve(&dir.join("curve.csv"))?;
    let shape = case.specimen.as_ref().and_then(|b| b.shape.clone());
    Ok(PaperRow {
        case: case.name.clone(),
        engine: engine.name().into(),
        seed: seed_of(case).unwrap_or(1),
        spheres: s.meta.spheres,
        bonds: s.meta.bonds_initial,
        coordination_start: s.coordination_start,
        peak_stress: s.peak_stress,
        strain_at_peak: s.strain_at_peak,
        modulus: s.modulus.unwrap_or(f64::NAN),
        gauge_modulus: s.gauge_modulus,
        post_peak_reached: s.meta.stop_reason == crate::results::loading::StopReason::PostPeak,
        broken_bonds_at_peak: s.bonds_broken_at_peak,
        steps: s.meta.steps,
        wall_s: s.meta.wall_s,
        ductility: s.strain_at_half_peak_after.map(|e| (e - s.strain_at_peak) / s.strain_at_peak),
        energy_ductility: figures::energy_ductility(&curve, s.peak_stress),
        stress_fluctuation: figures::stress_fluctuation(&curve),
        crack_band: shape.and_then(|sh| figures::crack_band(&events, s.meta.peak.step, &sh, lt.y_bottom)),
    })
}

/// The seed of a generated specimen.
fn seed_of(case: &ResolvedCase) -> Option<u64> {
    case.specimen_entry.as_ref().and_then(|e| e.generate.as_ref()).map(|g| g.seed)
}

/// The matrix settings of one case's runs in our engine: the case as it is, then `seeds - 1`
/// more specimens, seeds s+1, s+2, ... after the case's own s (the first is the one YADE's
/// reference is of).
fn seed_settings(case: &ResolvedCase, seeds: usize) -> Vec<Vec<(String, f64)>> {
    let mut out = vec![vec![]];
    if let Some(s) = seed_of(case) {
        for k in 1..seeds as u64 {
            out.push(vec![("seed".to_string(), (s + k) as f64)]);
        }
    }
    out
}

pub fn paper(cfg: &YadeConfig, req: &Request) -> Result<Paper, DemparError> {
    let cases = cases(req)?;
    let want_yade = req.engines.contains(&Engine::Yade);
    let sides: Vec<YadeSideOf> = cases
        .iter()
        .map(|(_, c)| {
            if !want_yade {
                return Ok(YadeSideOf::None);
            }
            if req.yade == YadeMode::Live {
                return Ok(YadeSideOf::Live);
            }
            match (req.yade, references::recorded(c, &req.references)) {
                (_, Ok(Some((d, stamp)))) => Ok(YadeSideOf::Recorded(d, stamp.yade_version)),
                (YadeMode::Recorded, Ok(None)) => Ok(YadeSideOf::NotRecorded),
                (YadeMode::Recorded, Err(e)) => Err(e),
                _ => Ok(YadeSideOf::Live),
            }
        })
        .collect::<Result<_, DemparError>>()?;
    // A paper from the references there are, when some were never recorded (the d_min
    // 0.125 mm pair takes a day of YADE): their YADE rows are left out, and it says so. None at
    // all is an error: nothing of YADE's would be in it.
    if want_yade && !cases.is_empty() && sides.iter().all(|s| matches!(s, YadeSideOf::NotRecorded)) {
        let (_, c) = &cases[0];
        return Err(references::find(c, &req.references).expect_err("not recorded"));
    }
    // A case without a whole reference may have YADE windows from our state (`dempar window`).
    let mut windows = std::collections::HashMap::new();
    for ((_, c), side) in cases.iter().zip(&sides) {
        if matches!(side, YadeSideOf::NotRecorded) {
            let w = crate::runs::window::recorded_windows(c, &req.windows)?;
            if !w.is_empty() {
                let e = crate::runs::window::windows_evidence(&w);
                eprintln!("paper: {}: no whole YADE reference, so no YADE row; YADE's {e}", c.name);
                windows.insert(c.name.clone(), e);
                continue;
            }
            eprintln!(
                "paper: {}: no recorded YADE reference ({} missing), so no YADE row: `make paper-references` makes it (hours of YADE)",
                c.name,
                req.references.join(&c.name).display()
            );
        }
    }
    // Our engine on every case, YADE on the live ones: one matrix, run as asked.
    let runs_dir = req.out.join("runs");
    let runs: Vec<matrix::Run> = cases
        .iter()
        .zip(&sides)
        .flat_map(|((f, c), side)| {
            let mut e = Vec::new();
            if req.engines.contains(&Engine::Rust) {
                e.push(Engine::Rust);
            }
            if matches!(side, YadeSideOf::Live) {
                e.push(Engine::Yade);
            }
            let mut runs = vec![matrix::Run::plain(f.clone(), e)];
            // The other seeds: our engine only (YADE's parity is proven on the case's own).
            let more: Vec<_> = seed_settings(c, req.seeds).into_iter().skip(1).collect();
            if req.engines.contains(&Engine::Rust) && !more.is_empty() {
                runs.push(matrix::Run { case: f.clone(), engines: vec![Engine::Rust], settings: more });
            }
            runs
        })
        .collect();
    let mut yade_version = None;
    if runs.iter().any(|r| !r.engines.is_empty()) {
        let o = matrix::Options { wait: true, rerun_failed: false, verdict: false, ..req.run.clone() };
        let m = matrix::run(cfg, &matrix::Request { runs, out: &runs_dir }, &o)?;
        if let Some(f) = m.failed.first() {
            return Err(DemparError::Engine(format!(
                "{} of the paper's runs failed, the first: {} in {}: {}{}",
                m.failed.len(),
                f.label,
                f.engine,
                f.message.as_deref().unwrap_or(""),
                if f.log_tail.is_empty() { String::new() } else { format!("\n{}", f.log_tail) }
            )));
        }
        yade_version = matrix::read_plan(&runs_dir)?.yade.version;
    }
    let mut rows = Vec::new();
    let mut agreement = Vec::new();
    let mut yade_source = Vec::new();
    for ((_, c), side) in cases.iter().zip(&sides) {
        let rust_dir = runs_dir.join(&c.name).join("rust");
        if req.engines.contains(&Engine::Rust) {
            rows.push(row(c, Engine::Rust, &rust_dir)?);
            for params in seed_settings(c, req.seeds).into_iter().skip(1) {
                let (f, _) = cases.iter().find(|(_, x)| x.name == c.name).expect("the case");
                let seeded = matrix::job_case(f, &params)?;
                let mut r = row(&seeded, Engine::Rust, &runs_dir.join(&seeded.name).join("rust"))?;
                r.case = c.name.clone();
                rows.push(r);
            }
        }
        let yade_dir = match side {
            YadeSideOf::Live => Some(runs_dir.join(&c.name).join("yade")),
            YadeSideOf::Recorded(d, version) => {
                yade_version.get_or_insert_with(|| version.clone());
                Some(d.clone())
            }
            YadeSideOf::NotRecorded | YadeSideOf::None => None,
        };
        yade_source.push((
            c.name.clone(),
            match side {
                YadeSideOf::Live => "live",
                YadeSideOf::Recorded(..) => "recorded",
                YadeSideOf::NotRecorded => windows.get(&c.name).map_or("not recorded", String::as_str),
                YadeSideOf::None => "none",
            }
            .to_string(),
        ));
        if let Some(y) = &yade_dir {
            rows.push(row(c, Engine::Yade, y)?);
            if req.engines.contains(&Engine::Rust) {
                let mut a = agree(c, &rust_dir, y)?;
                if !a.yade_resumed_at.is_empty() {
                    // A check that cannot run is said, not fatal: the rows and trends stand.
                    a.as_yade_resumed_identical = match as_yade_resumed(
                        cfg,
                        c,
                        y,
                        &a.yade_resumed_at,
                        &runs_dir,
                        &req.run,
                    ) {
                        Ok(same) => Some(same),
                        Err(e) => {
                            eprintln!("paper: {}: ours as YADE resumed did not run, so YADE's resumed run is not checked: {e}", c.name);
                            None
                        }
                    };
                }
                agreement.push(a);
            }
        }
    }
    let mut all_trends = Vec::new();
    // A YADE reference never recorded is said so in the evidence, not "not run".
    let never_recorded: Vec<&str> = cases
        .iter()
        .zip(&sides)
        .filter(|(_, side)| matches!(side, YadeSideOf::NotRecorded))
        .map(|((_, c), _)| c.name.as_str())
        .collect();
    for e in &req.engines {
        let absent = |case: &str| -> &'static str {
            if *e == Engine::Yade && never_recorded.contains(&case) {
                "not recorded"
            } else {
                "not run"
            }
        };
        all_trends.extend(trends_with(&rows, e.name(), &absent));
    }
    let over_seeds = crate::compare::paper::over_seeds(&rows);
    let p = Paper { yade_version, yade_source, rows, trends: all_trends, agreement, over_seeds, runs: runs_dir };
    fsutil::write_atomic(&req.out.join("paper.json"), serde_json::to_string_pretty(&p).unwrap().as_bytes())?;
    fsutil::write_atomic(&req.out.join("paper.md"), crate::report::paper::markdown(&p).as_bytes())?;
    let find_dir = |case: &str, engine: Engine| -> Option<PathBuf> {
        let i = cases.iter().position(|(_, c)| c.name == case)?;
        match (engine, &sides[i]) {
            (Engine::Rust, _) => Some(p.runs.join(case).join("rust")),
            (Engine::Yade, YadeSideOf::Live) => Some(p.runs.join(case).join("yade")),
            (Engine::Yade, YadeSideOf::Recorded(d, _)) => Some(d.clone()),
            (Engine::Yade, YadeSideOf::NotRecorded | YadeSideOf::None) => None,
        }
    };
    crate::report::paper::write(req.out, &p, &find_dir)?;
    Ok(p)
}

/// Ours again, doing at YADE's resume steps what its resumes did (`--as-yade-resumed-at`), in
/// `runs/CASE/rust-as-yade-resumed`; whether it gives YADE's curve.csv and events.csv byte for
/// byte. A finished run for the same case, resumes and binary is taken as it is.
fn as_yade_resumed(
    cfg: &YadeConfig,
    case: &ResolvedCase,
    yade: &Path,
    resumes: &[u64],
    runs_dir: &Path,
    o: &matrix::Options,
) -> Result<bool, DemparError> {
    let dir = runs_dir.join(&case.name).join("rust-as-yade-resumed");
    let digest = crate::runs::checkpoint::digest(case, resumes)?;
    let marker = dir.join("inputs.sha256");
    let done = std::fs::read_to_string(&marker).is_ok_and(|d| d == digest) && dir.join("summary.json").exists();
    if !done {
        crate::runs::check_record_points(case, Engine::Rust, "--as-yade-resumed-at", resumes).map_err(|e| {
            DemparError::Input(format!("{}'s meta.json lists resumes ours cannot make: {e}", yade.display()))
        })?;
        if o.progress {
            let at = resumes.iter().map(u64::to_string).collect::<Vec<_>>().join(", ");
            eprintln!(
                "paper: {}: YADE's run resumed at step {at}; ours again, as YADE resumed, to check it (in this process, not as a matrix job)",
                case.name
            );
        }
        fsutil::create_dir_all(dir.parent().unwrap())?;
        let opts = crate::runs::RunOptions {
            quiet: !o.progress,
            threads: o.threads,
            checkpoint_every: cfg.checkpoint_every,
            as_yade_resumed_at: resumes.to_vec(),
            ..Default::default()
        };
        crate::runs::run_ours(case, &dir, &opts)?;
        fsutil::write_atomic(&marker, digest.as_bytes())?;
    }
    let same = |f: &str| match (std::fs::read(dir.join(f)), std::fs::read(yade.join(f))) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    Ok(same("curve.csv") && same("events.csv"))
}

fn agree(case: &ResolvedCase, rust: &Path, yade: &Path) -> Result<Agreement, DemparError> {
    let lt = case.loading.as_ref().expect("a loading case");
    let v = crate::compare::loading::compare(rust, yade, lt, &case.compare.tolerances)?;
    use crate::case::tolerances::LoadingMetric;
    let curve = |d: &Path| std::fs::read(d.join("curve.csv")).ok();
    Ok(Agreement {
        case: case.name.clone(),
        peak_stress_rel_err: v.metric(LoadingMetric::PeakStressRelErr).value,
        strain_at_peak_rel_err: v.metric(LoadingMetric::StrainAtPeakRelErr).value,
        curve_identical: curve(rust).is_some() && curve(rust) == curve(yade),
        pass: v.pass,
        yade_resumed_at: std::fs::read_to_string(yade.join("meta.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<crate::results::loading::LoadMeta>(&t).ok())
            .map(|m| m.resumed)
            .unwrap_or_default(),
        as_yade_resumed_identical: None,
    })
}

pub fn print_table(p: &Paper) {
    println!(
        "{:<26} {:<5} {:>7} {:>6} {:>10} {:>10} {:>9} {:>9} {:>9} {:>8}",
        "case", "eng", "spheres", "CN", "peak MPa", "strain", "E GPa", "ductil.", "steps", "wall s"
    );
    for r in &p.rows {
        println!(
            "{:<26} {:<5} {:>7} {:>6.2} {:>10.3} {:>10.3e} {:>9.2} {:>9} {:>9} {:>8.1}{}",
            r.case,
            r.engine,
            r.spheres,
            r.coordination_start,
            r.peak_stress / 1e6,
            r.strain_at_peak,
            r.modulus / 1e9,
            r.ductility.map(|d| format!("{d:.3}")).unwrap_or_else(|| "-".into()),
            r.steps,
            r.wall_s,
            if r.post_peak_reached { "" } else { "  (not past the peak)" }
        );
    }
    for a in &p.agreement {
        println!(
            "agreement {:<26} peak error {:.2e}, curves {}",
            a.case,
            a.peak_stress_rel_err,
            a.curves("identical", "differ")
        );
    }
    for t in &p.trends {
        let mark = match (t.judged, t.holds) {
            (false, _) => "not judged",
            (true, true) => "holds",
            (true, false) => "FAILS",
        };
        println!("[{mark}] {} ({}): {}", t.name, t.engine, t.evidence);
    }
}
