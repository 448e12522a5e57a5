//! `dempar sweep`: a loading case run at several settings of one parameter (the time-step factor,
//! the damping or the smallest sphere diameter), in our engine and optionally in YADE, each run
//! measured against one fine-step YADE reference: wall time, peak stress, peak-stress error and
//! curve distance (the metrics of `compare`), written to `sweep.json` and `sweep.csv`, with a
//! Pareto plot of wall time against each error (`pareto.svg`) for the validation report.

pub use super::params::{apply, parse_engines, parse_param, Param, ParamSpec, PARAMS};

use super::matrix;
use super::params::{setting, Setting};
use crate::case::schema::{CaseFile, TimeStep};
use crate::case::tolerances::{default_tolerances, LoadingMetric};
use crate::case::{ResolvedCase, ResolvedLoading};
use crate::error::DemparError;
use crate::fsutil::{self, StagedDir};
use crate::results::loading::{read_curve, read_summary};
use crate::results::sweep::{csv, fmt_value, mark_fronts, Point, PointStatus, Reference, Sweep};
use crate::results::Engine;
use crate::yade::YadeConfig;
use std::path::{Path, PathBuf};

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// Fills in a finished run's figures and its errors against the reference.
fn measure(p: &mut Point, run: &Path, reference: &Path, lt: &ResolvedLoading) -> Result<(), DemparError> {
    let s = read_summary(run)?;
    let r = read_summary(reference)?;
    p.spheres = Some(s.meta.spheres);
    p.dt = Some(s.meta.dt);
    p.steps = Some(s.meta.steps);
    p.stop_reason = Some(s.meta.stop_reason.to_string());
    p.wall_s = Some(s.meta.wall_s);
    p.peak_stress = finite(s.peak_stress);
    p.strain_at_peak = finite(s.strain_at_peak);
    let v = crate::compare::loading::compare(run, reference, lt, &default_tolerances())?;
    let metric = |m: LoadingMetric| finite(v.metric(m).value);
    p.peak_stress_rel_err = metric(LoadingMetric::PeakStressRelErr);
    p.strain_at_peak_rel_err = metric(LoadingMetric::StrainAtPeakRelErr);
    p.modulus_rel_err = metric(LoadingMetric::ModulusRelErr);
    p.curve_distance_pre_peak = metric(LoadingMetric::CurveDistancePrePeak);
    p.curve_distance_post_peak = metric(LoadingMetric::CurveDistancePostPeak);
    let (c, cr) = (read_curve(&run.join("curve.csv"))?, read_curve(&reference.join("curve.csv"))?);
    let end = c.last().map(|x| x.strain).unwrap_or(0.0).min(cr.last().map(|x| x.strain).unwrap_or(0.0));
    p.curve_distance = finite(crate::compare::loading::curve_distance(&c, &cr, 0.0, end, r.peak_stress.abs()));
    p.curve_identical = Some(c == cr);
    p.energy_ductility = crate::compare::figures::energy_ductility(&c, s.peak_stress).and_then(finite);
    Ok(())
}

fn progress(k: usize, n: usize, what: &str, p: &Point) {
    let opt = |x: Option<f64>| x.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "-".into());
    if p.status == PointStatus::Ok {
        eprintln!(
            "sweep [{k}/{n}] {what}: {} steps in {:.2} s ({}), peak {} Pa, peak error {}, curve distance {}{}",
            p.steps.unwrap_or(0),
            p.wall_s.unwrap_or(f64::NAN),
            p.stop_reason.as_deref().unwrap_or("-"),
            opt(p.peak_stress),
            opt(p.peak_stress_rel_err),
            opt(p.curve_distance),
            if p.curve_identical == Some(true) { ", curve identical to the reference" } else { "" }
        );
    } else {
        eprintln!(
            "sweep [{k}/{n}] {what}: {} after {:.2} s: {}",
            p.status,
            p.total_s.unwrap_or(f64::NAN),
            p.message.as_deref().unwrap_or("")
        );
    }
}

/// What the caller asks for.
pub struct Request<'a> {
    pub case: &'a Path,
    pub spec: ParamSpec,
    pub engines: Vec<Engine>,
    pub reference_dt_factor: Option<f64>,
    /// Recorded YADE references: one recorded of exactly the reference's case (its hash) is
    /// read instead of run.
    pub reference_from: Option<&'a Path>,
    pub out: &'a Path,
    /// How the runs are run (the matrix's backend and options); they are always waited for.
    pub run: matrix::Options,
}

/// The reference's settings: YADE at a fine step. For a dt_factor sweep the finest step of the
/// list, so that every setting is measured against the finest one offered and our run at that
/// setting must reproduce the reference exactly; otherwise 0.1 (or the case's, if finer), with
/// the swept parameter at the case's damping or at the finest d_min of the list. Returns the
/// changes to make, the swept parameter's value in the reference, and why.
fn reference_plan(req: &Request, case_dt: f64, case_damping: f64) -> (Vec<(Param, f64)>, f64, String) {
    let (param, values) = (req.spec.param, &req.spec.values);
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    let (ref_dt, why) = match (req.reference_dt_factor, param) {
        (Some(f), _) => (f, format!("dt_factor {f} as asked (--reference-dt-factor)")),
        (None, Param::DtFactor) => (
            min,
            format!(
                "the smallest dt_factor of the list ({min}): the finest step offered, so each setting's error is \
                 what its larger step costs, and our engine at {min} must reproduce the reference exactly"
            ),
        ),
        (None, Param::StrainRate) => (
            case_dt,
            format!("dt_factor {case_dt}, the case's (the dt sweep measures the step's error; this one the rate's)"),
        ),
        (None, _) => {
            let f = case_dt.min(0.1);
            (f, format!("dt_factor {f}: a fine step (0.1, or the case's own if finer)"))
        }
    };
    let mut changes = vec![(Param::DtFactor, ref_dt)];
    match param {
        Param::DtFactor => (changes, ref_dt, why),
        Param::Damping => (
            changes,
            case_damping,
            format!("{why}; damping {case_damping}, the case's (a model parameter, not a discretisation)"),
        ),
        Param::DMin => {
            changes.push((Param::DMin, min));
            (changes, min, format!("{why}; d_min {min}, the finest specimen of the list"))
        }
        Param::Seed => unreachable!("refused by sweep()"),
        Param::TargetDtFactor => {
            // Against the run density scaling stands in for: the same case at its own step with
            // the nominal masses (our engine gives it bit for bit: a 0 in the list checks that).
            let why = match req.reference_dt_factor {
                Some(_) => format!("{why}; the nominal masses (target_dt_factor 0: no density scaling)"),
                None => {
                    changes[0].1 = case_dt;
                    format!(
                        "dt_factor {case_dt}, the case's, with the nominal masses (target_dt_factor 0: no density \
                         scaling): the run that density scaling stands in for"
                    )
                }
            };
            changes.push((Param::TargetDtFactor, 0.0));
            (changes, 0.0, why)
        }
        Param::StrainRate => {
            changes.push((Param::StrainRate, min));
            (changes, min, format!("{why}; strain_rate {min}, the slowest of the list (the most nearly quasi-static)"))
        }
    }
}

/// Runs the sweep into `out` (built in `out.partial` and swapped in whole).
/// The finished reference job's run moved to DIR/reference (the runs keep their sweep names:
/// reference/, runs/<engine>-<param>-<value>/); an error if it did not finish, since without
/// it nothing can be measured.
fn move_reference(d: &Path, jobs_dir: &Path, ref_job: &matrix::Job) -> Result<PathBuf, DemparError> {
    if matrix::state(jobs_dir, ref_job) != matrix::JobState::Done {
        let why =
            matrix::task_status(jobs_dir, ref_job).and_then(|s| s.message).unwrap_or_else(|| "did not run".into());
        return Err(DemparError::Engine(format!(
            "the sweep's YADE reference ({}) failed: {why}\n{}",
            ref_job.label,
            matrix::log_tail(jobs_dir, ref_job, 8)
        )));
    }
    let ref_dir = d.join("reference");
    fsutil::rename(&d.join(format!("jobs/{}", ref_job.dir.display())), &ref_dir)?;
    Ok(ref_dir)
}

/// A recorded reference's files copied into DIR/reference, so that the sweep's directory holds
/// what it was measured against.
fn copy_recorded(from: &Path, to: &Path) -> Result<(), DemparError> {
    fsutil::create_dir_all(to)?;
    let entries = std::fs::read_dir(from).map_err(|e| DemparError::Input(format!("{}: {e}", from.display())))?;
    for e in entries {
        let e = e.map_err(|e| DemparError::Input(format!("{}: {e}", from.display())))?;
        if e.path().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name()))
                .map_err(|err| DemparError::Output(format!("{}: {err}", to.join(e.file_name()).display())))?;
        }
    }
    Ok(())
}

/// What sweep.json says of its reference run.
fn reference_info(
    rs: &crate::results::loading::Summary,
    yade_version: String,
    dt_factor: f64,
    reference: &Setting,
    param_value: f64,
    why: String,
    energy_ductility: Option<f64>,
) -> Reference {
    Reference {
        engine: Engine::Yade,
        yade_version,
        dt_factor,
        damping: reference.damping,
        d_min: reference.d_min,
        param_value,
        why,
        dir: "reference".into(),
        dt: rs.meta.dt,
        steps: rs.meta.steps,
        stop_reason: rs.meta.stop_reason.to_string(),
        wall_s: rs.meta.wall_s,
        peak_stress: rs.peak_stress,
        strain_at_peak: rs.strain_at_peak,
        energy_ductility,
    }
}

/// The case a sweep is of, checked: a loading test with a PWave time step (its fine-step
/// reference is a smaller factor); its file, and that factor.
fn sweep_base(req: &Request) -> Result<(ResolvedCase, CaseFile, f64), DemparError> {
    let base = crate::case::load(req.case)?;
    if base.loading.is_none() {
        return Err(DemparError::Input(format!(
            "{}: no `loading` section: dempar sweep runs loading tests",
            req.case.display()
        )));
    }
    let file = crate::case::read_file(req.case)?;
    if let Some(f) = req.reference_dt_factor {
        Param::DtFactor
            .check(f)
            .map_err(|range| DemparError::Input(format!("--reference-dt-factor {f}: out of range: {range}")))?;
    }
    let TimeStep::PWaveFactor(case_dt) = file.time_step else {
        return Err(DemparError::Input(format!(
            "{}: time_step is absolute: a sweep needs time_step.p_wave_factor for its fine-step reference",
            req.case.display()
        )));
    };
    Ok((base, file, case_dt))
}

/// The sweep's changes as a matrix job's parameters.
fn named(changes: &[(Param, f64)]) -> Vec<(String, f64)> {
    changes.iter().map(|(p, v)| (p.name().to_string(), *v)).collect()
}

/// Every run is one job of a matrix in DIR/jobs, run as asked (here, or on Slurm): the
/// reference, and each engine at each setting. YADE at the reference's own setting is the
/// reference itself, not run twice.
fn sweep_runs(
    req: &Request,
    settings: &[(f64, Setting)],
    reference: &Setting,
    ref_setting: Option<&[(String, f64)]>,
) -> Vec<matrix::Run> {
    let param = req.spec.param;
    let mut runs: Vec<matrix::Run> = ref_setting
        .map(|r| matrix::Run { case: req.case.to_path_buf(), engines: vec![Engine::Yade], settings: vec![r.to_vec()] })
        .into_iter()
        .collect();
    for &engine in &req.engines {
        let settings = settings
            .iter()
            .filter(|(_, s)| !(engine == Engine::Yade && s.json == reference.json))
            .map(|(v, _)| named(&[(param, *v)]))
            .collect();
        runs.push(matrix::Run { case: req.case.to_path_buf(), engines: vec![engine], settings });
    }
    runs
}

pub fn sweep(cfg: &YadeConfig, req: Request) -> Result<Sweep, DemparError> {
    if req.spec.param == Param::Seed {
        // Each seed is another specimen, not a coarser discretisation of one: there is no
        // finest setting to measure the error against.
        return Err(DemparError::Input(
            "--param seed: a sweep measures speed against error; seeds are other specimens, run them with \
             `dempar matrix --param seed=...` or `dempar paper --seeds N`"
                .into(),
        ));
    }
    let (base, file, case_dt) = sweep_base(&req)?;
    let param = req.spec.param;
    let (ref_changes, ref_value, why) = reference_plan(&req, case_dt, base.damping);
    // Resolve every setting before running anything: bad values stop the sweep at once.
    let reference = setting(&file, req.case, &ref_changes)?;
    let mut settings = Vec::new();
    for &v in &req.spec.values {
        settings.push((v, setting(&file, req.case, &[(param, v)])?));
    }
    // The reference is read from a recorded one only when its settings are the case's own (a
    // reference is recorded of a case file as it is): then a recorded reference that does not
    // match the case is stale, an error as in `validate --yade recorded`. (The reference's case
    // is named for its settings, `CASE@dt_factor=...`: the name aside, it must be the case.)
    let recorded = match req.reference_from {
        Some(root) => {
            let mut own = reference.case.clone();
            own.name = base.name.clone();
            let hash = crate::results::references::case_hash;
            if hash(&own) == hash(&base) {
                crate::results::references::recorded(&base, root)?
            } else {
                None
            }
        }
        None => None,
    };
    let version = match &recorded {
        Some((_, stamp)) => stamp.yade_version.clone(),
        None => cfg.version()?,
    };
    if let Some(parent) = req.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        fsutil::create_dir_all(parent)?;
    }
    // The matrix of the sweep's runs outlives an attempt that stopped (interrupted, or an array
    // whose wait gave up): its finished jobs are kept and its queued tasks followed.
    let stage = StagedDir::begin_keeping(req.out, &["jobs"])?;
    let d = &stage.staging;
    let n = 1 + req.engines.len() * settings.len();
    fsutil::write_atomic(
        &d.join("reference-case.json"),
        serde_json::to_string_pretty(&reference.json).unwrap().as_bytes(),
    )?;

    let ref_setting = named(&ref_changes);
    let runs = sweep_runs(&req, &settings, &reference, recorded.is_none().then_some(ref_setting.as_slice()));
    let jobs_dir = d.join("jobs");
    let o = matrix::Options { wait: true, rerun_failed: false, verdict: false, ..req.run.clone() };
    matrix::run(cfg, &matrix::Request { runs, out: &jobs_dir }, &o)?;
    let plan = matrix::read_plan(&jobs_dir)?;
    let job_of = |setting: &[(String, f64)], engine: Engine| {
        plan.jobs.iter().find(|j| j.engine == engine && j.params == setting).expect("every run was planned")
    };

    // The reference first: without it nothing can be measured.
    let (ref_job, ref_dir, why) = match &recorded {
        Some((dir, _)) => {
            let to = d.join("reference");
            copy_recorded(dir, &to)?;
            (None, to, format!("{why}; read from the recorded reference {} (--reference-from), not run", dir.display()))
        }
        None => {
            let job = job_of(&ref_setting, Engine::Yade);
            (Some(job), move_reference(d, &jobs_dir, job)?, why)
        }
    };
    let rs = read_summary(&ref_dir)?;
    let ref_dt = ref_changes[0].1;
    eprintln!(
        "sweep [1/{n}] reference: yade dt_factor={ref_dt}{}: {} steps in {:.2} s ({}), peak {:.4e} Pa",
        if param == Param::DtFactor { String::new() } else { format!(" {}={}", param.name(), fmt_value(ref_value)) },
        rs.meta.steps,
        rs.meta.wall_s,
        rs.meta.stop_reason,
        rs.peak_stress
    );
    let ref_ductility =
        crate::compare::figures::energy_ductility(&read_curve(&ref_dir.join("curve.csv"))?, rs.peak_stress);
    let reference_info = reference_info(&rs, version, ref_dt, &reference, ref_value, why, ref_ductility);
    let mut points = Vec::new();
    for &engine in &req.engines {
        for (v, s) in &settings {
            let same = s.json == reference.json;
            let p = if engine == Engine::Yade && same {
                // The reference is this very run: measured, not run twice.
                let mut p = point(d, &jobs_dir, ref_job, None, engine, *v, s, same, &ref_dir)?;
                p.dir = "reference".into();
                p
            } else {
                let name = format!("{engine}-{}-{}", param.name(), fmt_value(*v));
                fsutil::create_dir_all(&d.join("runs"))?;
                fsutil::write_atomic(
                    &d.join("runs").join(format!("{name}.case.json")),
                    serde_json::to_string_pretty(&s.json).unwrap().as_bytes(),
                )?;
                let job = job_of(&named(&[(param, *v)]), engine);
                point(d, &jobs_dir, Some(job), Some(&name), engine, *v, s, same, &ref_dir)?
            };
            progress(points.len() + 2, n, &format!("{engine} {}={}", param.name(), fmt_value(*v)), &p);
            points.push(p);
        }
    }
    mark_fronts(&mut points);
    let rust_at_reference_identical = points
        .iter()
        .find(|p| p.engine == Engine::Rust && p.is_reference_setting)
        .map(|p| p.curve_identical == Some(true));
    let sw = Sweep {
        case: base.name.clone(),
        source: req.case.display().to_string(),
        param: param.name().into(),
        values: req.spec.values.clone(),
        engines: req.engines.clone(),
        reference: reference_info,
        wall_time: "wall_s: the loading run's stepping loop as each engine times it (meta.json): our engine's \
                    steps and records; YADE's O.run calls and its Python records. total_s: the whole run."
            .into(),
        points,
        rust_at_reference_identical,
    };
    fsutil::write_atomic(&d.join("sweep.json"), serde_json::to_string_pretty(&sw).unwrap().as_bytes())?;
    fsutil::write_atomic(&d.join("sweep.csv"), csv(&sw).as_bytes())?;
    fsutil::write_atomic(&d.join("pareto.svg"), crate::report::sweep::pareto_svg(&sw).as_bytes())?;
    stage.commit()?;
    Ok(sw)
}

/// A job's run time (the whole job: specimen, run, files), from its task status, which stays
/// in DIR/jobs/logs when the run's directory is moved to its sweep name.
fn job_wall(jobs_dir: &Path, job: &matrix::Job) -> Option<f64> {
    matrix::task_status(jobs_dir, job).and_then(|s| s.wall_s)
}

/// One engine at one setting, as its job ended, measured against the reference. An engine's
/// failure or blow-up is recorded in the point, not fatal.
#[allow(clippy::too_many_arguments)]
/// `job` is None for a recorded reference (`name` None: the reference's own point).
fn point(
    d: &Path,
    jobs_dir: &Path,
    job: Option<&matrix::Job>,
    name: Option<&str>,
    engine: Engine,
    v: f64,
    s: &Setting,
    same: bool,
    ref_dir: &Path,
) -> Result<Point, DemparError> {
    // (The reference was checked done before it moved.)
    let done = match (name, job) {
        (Some(_), Some(job)) => matrix::state(jobs_dir, job) == matrix::JobState::Done,
        _ => true,
    };
    // Moved to runs/<name> (the reference's job is measured where it was moved to).
    let rel = match name {
        Some(name) => {
            let dir = jobs_dir.join(&job.expect("a setting's point has its job").dir);
            let (from, rel) = if done {
                (dir, format!("runs/{name}"))
            } else {
                (crate::fsutil::partial_of(&dir), format!("runs/{name}.partial"))
            };
            if from.exists() {
                fsutil::rename(&from, &d.join(&rel))?;
            }
            rel
        }
        None => "reference".into(),
    };
    let mut p = Point::new(engine, v, s.dt_factor, s.damping, s.d_min, rel.clone());
    p.is_reference_setting = same;
    p.spheres = Some(s.case.spheres.len());
    p.specimen_s = s.specimen_s;
    p.total_s = job.and_then(|job| job_wall(jobs_dir, job));
    let lt = s.case.loading.as_ref().expect("a sweep's settings are loading cases");
    if done {
        measure(&mut p, &d.join(&rel), ref_dir, lt)?;
    } else {
        let st = job.and_then(|job| matrix::task_status(jobs_dir, job));
        p.status = if st.as_ref().is_some_and(|s| s.unstable) { PointStatus::Unstable } else { PointStatus::Failed };
        p.message = Some(st.and_then(|s| s.message).unwrap_or_else(|| "did not run".into()));
    }
    Ok(p)
}

/// The sweep as a table on stdout.
pub fn print_table(sw: &Sweep) {
    let r = &sw.reference;
    println!(
        "{}: {} sweep; reference YADE {} at dt_factor {} ({} steps, {:.2} s, peak {:.4e} Pa)",
        sw.case, sw.param, r.yade_version, r.dt_factor, r.steps, r.wall_s, r.peak_stress
    );
    println!(
        "{:<6} {:>9} {:>9} {:>8} {:>9} {:>12} {:>11} {:>11}  front",
        "engine", sw.param, "status", "steps", "wall (s)", "peak (Pa)", "peak err", "curve dist"
    );
    for p in &sw.points {
        let front = match (p.pareto_peak, p.pareto_curve) {
            (true, true) => "peak, curve",
            (true, false) => "peak",
            (false, true) => "curve",
            _ => "",
        };
        let c = p.cells();
        println!(
            "{:<6} {:>9} {:>9} {:>8} {:>9} {:>12} {:>11} {:>11}  {front}{}",
            c[0],
            c[1],
            c[2],
            c[3],
            c[4],
            c[5],
            c[6],
            c[7],
            if p.is_reference_setting { " (reference setting)" } else { "" }
        );
    }
    match sw.rust_at_reference_identical {
        Some(true) => println!("our engine at the reference setting: curve identical to YADE's"),
        Some(false) => println!("FAIL: our engine at the reference setting differs from YADE's reference"),
        None => println!("(no run of our engine at the reference setting)"),
    }
}
