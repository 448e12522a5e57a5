//! `dempar sweep`: a loading case run at several settings of one parameter (the time-step factor,
//! the damping or the smallest sphere diameter), in our engine and optionally in YADE, each run
//! measured against one fine-step YADE reference: wall time, peak stress, peak-stress error and
//! curve distance (the metrics of `compare`), written to `sweep.json` and `sweep.csv`, with a
//! Pareto plot of wall time against each error (`pareto.svg`) for the validation report.

mod params;

pub use params::{apply, parse_engines, parse_param, Param, ParamSpec, PARAMS};

use super::{run_ours, run_yade, RunOptions};
use crate::case::schema::TimeStep;
use crate::case::tolerances::default_tolerances;
use crate::case::ResolvedLoading;
use crate::error::DemparError;
use crate::fsutil::{self, StagedDir};
use crate::results::loading::{read_curve, read_summary};
use crate::results::sweep::{csv, fmt_value, mark_fronts, Point, PointStatus, Reference, Sweep};
use crate::results::Engine;
use crate::yade::YadeConfig;
use params::{setting, Setting};
use std::path::Path;
use std::time::Instant;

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
    let metric = |k: &str| v.metrics.get(k).and_then(|m| finite(m.value));
    p.peak_stress_rel_err = metric("peak_stress_rel_err");
    p.curve_distance_pre_peak = metric("curve_distance_pre_peak");
    p.curve_distance_post_peak = metric("curve_distance_post_peak");
    let (c, cr) = (read_curve(&run.join("curve.csv"))?, read_curve(&reference.join("curve.csv"))?);
    let end = c.last().map(|x| x.strain).unwrap_or(0.0).min(cr.last().map(|x| x.strain).unwrap_or(0.0));
    p.curve_distance = finite(crate::compare::loading::curve_distance(&c, &cr, 0.0, end, r.peak_stress.abs()));
    p.curve_identical = Some(c == cr);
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
            p.total_s,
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
    pub out: &'a Path,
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
    }
}

/// Runs the sweep into `out` (built in `out.partial` and swapped in whole).
pub fn sweep(cfg: &YadeConfig, req: Request) -> Result<Sweep, DemparError> {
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
    let param = req.spec.param;
    let (ref_changes, ref_value, why) = reference_plan(&req, case_dt, base.damping);
    // Resolve every setting before running anything: bad values stop the sweep at once.
    let reference = setting(&file, req.case, &ref_changes)?;
    let mut settings = Vec::new();
    for &v in &req.spec.values {
        settings.push((v, setting(&file, req.case, &[(param, v)])?));
    }
    let version = cfg.version()?;
    if let Some(parent) = req.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        fsutil::create_dir_all(parent)?;
    }
    let stage = StagedDir::begin(req.out)?;
    let d = &stage.staging;
    let n = 1 + req.engines.len() * settings.len();

    // The reference first: without it nothing can be measured.
    fsutil::write_atomic(
        &d.join("reference-case.json"),
        serde_json::to_string_pretty(&reference.json).unwrap().as_bytes(),
    )?;
    let t0 = Instant::now();
    run_yade(cfg, &reference.case, &d.join("reference"))?;
    let ref_total = t0.elapsed().as_secs_f64();
    let rs = read_summary(&d.join("reference"))?;
    let ref_dt = ref_changes[0].1;
    eprintln!(
        "sweep [1/{n}] reference: yade dt_factor={ref_dt}{}: {} steps in {:.2} s ({}), peak {:.4e} Pa",
        if param == Param::DtFactor { String::new() } else { format!(" {}={}", param.name(), fmt_value(ref_value)) },
        rs.meta.steps,
        rs.meta.wall_s,
        rs.meta.stop_reason,
        rs.peak_stress
    );
    let reference_info = Reference {
        engine: Engine::Yade,
        yade_version: version,
        dt_factor: ref_dt,
        damping: reference.damping,
        d_min: reference.d_min,
        param_value: ref_value,
        why,
        dir: "reference".into(),
        dt: rs.meta.dt,
        steps: rs.meta.steps,
        stop_reason: rs.meta.stop_reason.to_string(),
        wall_s: rs.meta.wall_s,
        peak_stress: rs.peak_stress,
        strain_at_peak: rs.strain_at_peak,
    };
    let mut points = Vec::new();
    for &engine in &req.engines {
        for (v, s) in &settings {
            let p = run_point(cfg, d, engine, param, *v, s, &reference, ref_total)?;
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

/// One engine at one setting: run (unless it is the reference itself) and measured against the
/// reference. An engine's failure or blow-up is recorded in the point, not fatal.
#[allow(clippy::too_many_arguments)]
fn run_point(
    cfg: &YadeConfig,
    d: &Path,
    engine: Engine,
    param: Param,
    v: f64,
    s: &Setting,
    reference: &Setting,
    ref_total: f64,
) -> Result<Point, DemparError> {
    let same = s.json == reference.json;
    let name = format!("{engine}-{}-{}", param.name(), fmt_value(v));
    let mut p = Point::new(engine, v, s.dt_factor, s.damping, s.d_min, format!("runs/{name}"));
    p.is_reference_setting = same;
    p.spheres = Some(s.case.spheres.len());
    p.specimen_s = s.specimen_s;
    let result = if engine == Engine::Yade && same {
        // The reference is this very run: measure it rather than run it twice.
        p.dir = "reference".into();
        p.total_s = ref_total;
        Ok(())
    } else {
        fsutil::create_dir_all(&d.join("runs"))?;
        fsutil::write_atomic(
            &d.join("runs").join(format!("{name}.case.json")),
            serde_json::to_string_pretty(&s.json).unwrap().as_bytes(),
        )?;
        let t = Instant::now();
        let run_dir = d.join("runs").join(&name);
        let r = match engine {
            Engine::Rust => run_ours(&s.case, &run_dir, &RunOptions::default()),
            Engine::Yade => run_yade(cfg, &s.case, &run_dir),
        };
        p.total_s = t.elapsed().as_secs_f64();
        r
    };
    let lt = s.case.loading.as_ref().expect("a sweep's settings are loading cases");
    match result {
        Ok(()) => {
            let run = d.join(&p.dir);
            measure(&mut p, &run, &d.join("reference"), lt)?
        }
        Err(e @ (DemparError::Unstable(_) | DemparError::Engine(_))) => {
            p.status = if matches!(e, DemparError::Unstable(_)) { PointStatus::Unstable } else { PointStatus::Failed };
            p.message = Some(e.to_string());
            p.dir = format!("runs/{name}.partial");
        }
        Err(e) => return Err(e),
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
        "{:<6} {:>9} {:>9} {:>8} {:>9} {:>12} {:>11} {:>11}  {}",
        "engine", sw.param, "status", "steps", "wall (s)", "peak (Pa)", "peak err", "curve dist", "front"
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
