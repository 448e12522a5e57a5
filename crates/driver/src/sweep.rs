//! `dempar sweep`: a loading case run at several settings of one parameter (the time-step factor,
//! the damping or the smallest sphere diameter), in our engine and optionally in YADE, each run
//! measured against one fine-step YADE reference: wall time, peak stress, peak-stress error and
//! curve distance (the metrics of `compare`), written to `sweep.json` and `sweep.csv`, with a
//! Pareto plot of wall time against each error (`pareto.svg`) for the validation report.

use crate::case::ResolvedCase;
use crate::error::DemparError;
use crate::fsutil::{self, StagedDir};
use crate::loadtest::{read_curve, Summary};
use crate::svg;
use crate::yade::YadeConfig;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The parameters a sweep can vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// `time_step.p_wave_factor`: the time step as a fraction of YADE's PWaveTimeStep.
    DtFactor,
    /// `damping`: the NewtonIntegrator's non-viscous damping.
    Damping,
    /// `specimen.generate.d_min`: the smallest sphere diameter (m); a new specimen per setting.
    DMin,
}

pub const PARAMS: &str = "dt_factor, damping or d_min";

impl Param {
    pub fn name(self) -> &'static str {
        match self {
            Param::DtFactor => "dt_factor",
            Param::Damping => "damping",
            Param::DMin => "d_min",
        }
    }

    fn parse(s: &str) -> Option<Param> {
        match s {
            "dt_factor" => Some(Param::DtFactor),
            "damping" => Some(Param::Damping),
            "d_min" => Some(Param::DMin),
            _ => None,
        }
    }

    /// Whether `v` is in range, else what the range is.
    fn check(self, v: f64) -> Result<(), &'static str> {
        let ok = match self {
            Param::DtFactor => v > 0.0 && v <= 1.0,
            Param::Damping => (0.0..1.0).contains(&v),
            Param::DMin => v > 0.0 && v.is_finite(),
        };
        if ok {
            return Ok(());
        }
        Err(match self {
            Param::DtFactor => {
                "dt_factor must be in (0, 1] (a fraction of YADE's PWaveTimeStep, the critical step estimate)"
            }
            Param::Damping => "damping must be in [0, 1)",
            Param::DMin => "d_min must be a positive diameter in metres (and below the case's d_max)",
        })
    }
}

/// `--param NAME=V1,V2,...`.
#[derive(Debug, Clone)]
pub struct ParamSpec {
    pub param: Param,
    pub values: Vec<f64>,
}

/// Parses `--param NAME=V1,V2,...`; every error names the flag and the value.
pub fn parse_param(arg: &str) -> Result<ParamSpec, DemparError> {
    let bad = |why: String| DemparError::Input(format!("--param {arg}: {why}"));
    let (name, list) =
        arg.split_once('=').ok_or_else(|| bad(format!("expected NAME=V1,V2,... with NAME one of {PARAMS}")))?;
    let name = name.trim();
    let param =
        Param::parse(name).ok_or_else(|| bad(format!("unknown parameter {name:?}: expected one of {PARAMS}")))?;
    let mut values: Vec<f64> = Vec::new();
    for item in list.split(',') {
        let item = item.trim();
        if item.is_empty() {
            return Err(bad("an empty value: expected numbers separated by commas".into()));
        }
        let v: f64 = item.parse().map_err(|_| bad(format!("{item:?} is not a number")))?;
        param.check(v).map_err(|range| bad(format!("{item} is out of range: {range}")))?;
        if values.contains(&v) {
            return Err(bad(format!("{item} is given twice")));
        }
        values.push(v);
    }
    Ok(ParamSpec { param, values })
}

/// `--engines rust|yade|rust,yade`.
pub fn parse_engines(arg: &str) -> Result<Vec<String>, DemparError> {
    let mut out: Vec<String> = Vec::new();
    for e in arg.split(',').map(str::trim) {
        if e != "rust" && e != "yade" {
            return Err(DemparError::Input(format!(
                "--engines {arg}: unknown engine {e:?}: expected rust, yade or rust,yade"
            )));
        }
        if out.iter().any(|x| x == e) {
            return Err(DemparError::Input(format!("--engines {arg}: {e} is given twice")));
        }
        out.push(e.to_string());
    }
    Ok(out)
}

/// The fine-step YADE run every setting is measured against.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Reference {
    pub engine: String,
    pub yade_version: String,
    pub dt_factor: f64,
    pub damping: f64,
    pub d_min: Option<f64>,
    /// The swept parameter's value in the reference run.
    pub param_value: f64,
    pub why: String,
    pub dir: String,
    pub dt: f64,
    pub steps: u64,
    pub stop_reason: String,
    pub wall_s: f64,
    pub peak_stress: f64,
    pub strain_at_peak: f64,
}

/// One run of the sweep.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Point {
    pub engine: String,
    pub value: f64,
    pub dt_factor: f64,
    pub damping: f64,
    pub d_min: Option<f64>,
    /// "ok", "unstable" (our engine's blow-up check stopped it) or "failed" (YADE failed).
    pub status: String,
    pub message: Option<String>,
    /// The same case as the reference run (then the errors must be exactly 0 in either engine).
    pub is_reference_setting: bool,
    pub spheres: Option<usize>,
    pub dt: Option<f64>,
    pub steps: Option<u64>,
    pub stop_reason: Option<String>,
    /// The stepping loop as the engine times it (meta.json; YADE's includes its Python records).
    pub wall_s: Option<f64>,
    /// The whole run: start-up, scene building and bonding included (YADE: the process).
    pub total_s: f64,
    /// Building the setting's specimen (generation and bonding list; d_min sweeps).
    pub specimen_s: f64,
    pub peak_stress: Option<f64>,
    pub strain_at_peak: Option<f64>,
    /// compare's `peak_stress_rel_err`: |a - b| / max(|a|, |b|) against the reference.
    pub peak_stress_rel_err: Option<f64>,
    /// RMS stress difference against the reference over their common strain range, over the
    /// reference's peak (compare's curve distance from strain 0 to the shorter curve's end).
    pub curve_distance: Option<f64>,
    pub curve_distance_pre_peak: Option<f64>,
    pub curve_distance_post_peak: Option<f64>,
    /// Every number of curve.csv equal to the reference's.
    pub curve_identical: Option<bool>,
    pub pareto_peak: bool,
    pub pareto_curve: bool,
    pub dir: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Sweep {
    pub case: String,
    pub source: String,
    pub param: String,
    pub values: Vec<f64>,
    pub engines: Vec<String>,
    pub reference: Reference,
    pub wall_time: String,
    pub points: Vec<Point>,
    /// Our engine's run at the reference setting has exactly the reference's curve (None: the
    /// sweep has no such run).
    pub rust_at_reference_identical: Option<bool>,
}

impl Sweep {
    /// A sweep passes when our engine's run at the reference setting, if any, reproduces the
    /// reference exactly (our engine is bit-for-bit YADE's at equal settings).
    pub fn pass(&self) -> bool {
        self.rust_at_reference_identical != Some(false)
    }
}

/// A number as the sweep writes it in names and labels: 0.1, 0.0005.
fn fmt_value(v: f64) -> String {
    format!("{v}")
}

/// The case with `param = value` applied to its JSON. The step limit is raised as the time step
/// falls (dt_factor, d_min), so each setting has at least the simulated time of the case.
fn apply(raw: &mut Value, param: Param, v: f64, source: &Path) -> Result<(), DemparError> {
    let flag = |why: String| DemparError::Input(format!("--param {}={}: {}: {why}", param.name(), v, source.display()));
    let steps = raw["steps"].as_u64().unwrap_or(0);
    let scale_steps = |raw: &mut Value, ratio: f64| {
        if ratio > 1.0 {
            raw["steps"] = Value::from((steps as f64 * ratio).ceil() as u64);
        }
    };
    match param {
        Param::DtFactor => {
            let old = raw["time_step"]["p_wave_factor"].as_f64().ok_or_else(|| {
                flag("the case has no time_step.p_wave_factor for dt_factor to set (its time step is absolute)".into())
            })?;
            raw["time_step"]["p_wave_factor"] = Value::from(v);
            scale_steps(raw, old / v);
        }
        Param::Damping => raw["damping"] = Value::from(v),
        Param::DMin => {
            let old = raw["specimen"]["generate"]["d_min"].as_f64().ok_or_else(|| {
                flag("the case has no specimen.generate.d_min (its specimen is not generated)".into())
            })?;
            raw["specimen"]["generate"]["d_min"] = Value::from(v);
            scale_steps(raw, old / v);
        }
    }
    Ok(())
}

/// One setting, resolved: the case JSON as run and the case itself.
struct Setting {
    json: Value,
    case: ResolvedCase,
    dt_factor: f64,
    damping: f64,
    d_min: Option<f64>,
    specimen_s: f64,
}

fn setting(raw: &Value, source: &Path, changes: &[(Param, f64)]) -> Result<Setting, DemparError> {
    let mut json = raw.clone();
    for &(p, v) in changes {
        apply(&mut json, p, v, source)?;
    }
    let t0 = Instant::now();
    let case = crate::case::load_value(json.clone(), source).map_err(|e| match (e, changes.last()) {
        (DemparError::Input(m), Some((p, v))) => DemparError::Input(format!("--param {}={v}: {m}", p.name())),
        (e, _) => e,
    })?;
    let specimen_s = t0.elapsed().as_secs_f64();
    Ok(Setting {
        dt_factor: json["time_step"]["p_wave_factor"].as_f64().unwrap_or(f64::NAN),
        damping: case.damping,
        d_min: json["specimen"]["generate"]["d_min"].as_f64(),
        json,
        case,
        specimen_s,
    })
}

fn read_summary(dir: &Path) -> Result<Summary, DemparError> {
    let p = dir.join("summary.json");
    let t = std::fs::read_to_string(&p).map_err(|e| DemparError::Engine(format!("{}: {e}", p.display())))?;
    serde_json::from_str(&t).map_err(|e| DemparError::Engine(format!("{}: malformed: {e}", p.display())))
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// Fills in a finished run's figures and its errors against the reference.
fn measure(p: &mut Point, run: &Path, reference: &Path, case: &ResolvedCase) -> Result<(), DemparError> {
    let lt = case.loading.as_ref().expect("a loading case");
    let s = read_summary(run)?;
    let r = read_summary(reference)?;
    p.spheres = Some(s.meta.spheres);
    p.dt = Some(s.meta.dt);
    p.steps = Some(s.meta.steps);
    p.stop_reason = Some(s.meta.stop_reason.clone());
    p.wall_s = Some(s.meta.wall_s);
    p.peak_stress = finite(s.peak_stress);
    p.strain_at_peak = finite(s.strain_at_peak);
    let v = crate::compare::compare(run, reference, lt.test == "tension", lt.height, &BTreeMap::new())?;
    let metric = |k: &str| v.metrics.get(k).and_then(|m| finite(m.value));
    p.peak_stress_rel_err = metric("peak_stress_rel_err");
    p.curve_distance_pre_peak = metric("curve_distance_pre_peak");
    p.curve_distance_post_peak = metric("curve_distance_post_peak");
    let (c, cr) = (read_curve(&run.join("curve.csv"))?, read_curve(&reference.join("curve.csv"))?);
    let end = c.last().map(|x| x[2]).unwrap_or(0.0).min(cr.last().map(|x| x[2]).unwrap_or(0.0));
    p.curve_distance = finite(crate::compare::curve_distance(&c, &cr, 0.0, end, r.peak_stress.abs()));
    p.curve_identical = Some(c == cr);
    Ok(())
}

fn progress(k: usize, n: usize, what: &str, p: &Point) {
    let opt = |x: Option<f64>| x.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "-".into());
    if p.status == "ok" {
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
    pub engines: Vec<String>,
    pub reference_dt_factor: Option<f64>,
    pub out: &'a Path,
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
    let text = std::fs::read_to_string(req.case)
        .map_err(|e| DemparError::Input(format!("{}: cannot read: {e}", req.case.display())))?;
    let raw: Value = serde_json::from_str(&text)
        .map_err(|e| DemparError::Input(format!("{}: invalid JSON: {e}", req.case.display())))?;
    let (param, values) = (req.spec.param, req.spec.values.clone());
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    if let Some(f) = req.reference_dt_factor {
        Param::DtFactor
            .check(f)
            .map_err(|range| DemparError::Input(format!("--reference-dt-factor {f}: out of range: {range}")))?;
    }
    let case_dt = raw["time_step"]["p_wave_factor"].as_f64();
    if case_dt.is_none() {
        return Err(DemparError::Input(format!(
            "{}: time_step is absolute: a sweep needs time_step.p_wave_factor for its fine-step reference",
            req.case.display()
        )));
    }
    // The reference: YADE at a fine step. For a dt_factor sweep the finest step of the list, so
    // that every setting is measured against the finest one offered and our run at that setting
    // must reproduce the reference exactly; otherwise 0.1 (or the case's, if finer), with the
    // swept parameter at the case's damping or at the finest d_min of the list.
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
            let f = case_dt.unwrap().min(0.1);
            (f, format!("dt_factor {f}: a fine step (0.1, or the case's own if finer)"))
        }
    };
    let mut ref_changes = vec![(Param::DtFactor, ref_dt)];
    let ref_value = match param {
        Param::DtFactor => ref_dt,
        Param::Damping => base.damping,
        Param::DMin => {
            ref_changes.push((Param::DMin, min));
            min
        }
    };
    let why = match param {
        Param::DtFactor => why,
        Param::Damping => format!("{why}; damping {ref_value}, the case's (a model parameter, not a discretisation)"),
        Param::DMin => format!("{why}; d_min {min}, the finest specimen of the list"),
    };
    // Resolve every setting before running anything: bad values stop the sweep at once.
    let reference = setting(&raw, req.case, &ref_changes)?;
    let mut settings = Vec::new();
    for &v in &values {
        settings.push((v, setting(&raw, req.case, &[(param, v)])?));
    }
    let version = cfg.version()?;

    if let Some(parent) = req.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        fsutil::create_dir_all(parent)?;
    }
    let stage = StagedDir::begin(req.out)?;
    let d = &stage.staging;
    let n = 1 + req.engines.len() * settings.len();
    let label = |e: &str, v: f64| format!("{e} {}={}", param.name(), fmt_value(v));

    // The reference first: without it nothing can be measured.
    fsutil::write_atomic(
        &d.join("reference-case.json"),
        serde_json::to_string_pretty(&reference.json).unwrap().as_bytes(),
    )?;
    let t0 = Instant::now();
    crate::validate::run_yade(cfg, &reference.case, &d.join("reference"))?;
    let ref_total = t0.elapsed().as_secs_f64();
    let rs = read_summary(&d.join("reference"))?;
    eprintln!(
        "sweep [1/{n}] reference: yade dt_factor={ref_dt}{}: {} steps in {:.2} s ({}), peak {:.4e} Pa",
        if param == Param::DtFactor { String::new() } else { format!(" {}={}", param.name(), fmt_value(ref_value)) },
        rs.meta.steps,
        rs.meta.wall_s,
        rs.meta.stop_reason,
        rs.peak_stress
    );
    let reference_info = Reference {
        engine: "yade".into(),
        yade_version: version,
        dt_factor: ref_dt,
        damping: reference.damping,
        d_min: reference.d_min,
        param_value: ref_value,
        why,
        dir: "reference".into(),
        dt: rs.meta.dt,
        steps: rs.meta.steps,
        stop_reason: rs.meta.stop_reason.clone(),
        wall_s: rs.meta.wall_s,
        peak_stress: rs.peak_stress,
        strain_at_peak: rs.strain_at_peak,
    };

    let mut points = Vec::new();
    let mut k = 1;
    for engine in &req.engines {
        for (v, s) in &settings {
            k += 1;
            let same = s.json == reference.json;
            let name = format!("{engine}-{}-{}", param.name(), fmt_value(*v));
            let mut p = Point {
                engine: engine.clone(),
                value: *v,
                dt_factor: s.dt_factor,
                damping: s.damping,
                d_min: s.d_min,
                status: "ok".into(),
                message: None,
                is_reference_setting: same,
                spheres: Some(s.case.spheres.len()),
                dt: None,
                steps: None,
                stop_reason: None,
                wall_s: None,
                total_s: 0.0,
                specimen_s: s.specimen_s,
                peak_stress: None,
                strain_at_peak: None,
                peak_stress_rel_err: None,
                curve_distance: None,
                curve_distance_pre_peak: None,
                curve_distance_post_peak: None,
                curve_identical: None,
                pareto_peak: false,
                pareto_curve: false,
                dir: format!("runs/{name}"),
            };
            let run_dir = d.join("runs").join(&name);
            let result = if engine == "yade" && same {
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
                let r = if engine == "rust" {
                    crate::validate::run_ours(&s.case, &run_dir)
                } else {
                    crate::validate::run_yade(cfg, &s.case, &run_dir)
                };
                p.total_s = t.elapsed().as_secs_f64();
                r
            };
            match result {
                Ok(()) => {
                    let run = d.join(&p.dir);
                    measure(&mut p, &run, &d.join("reference"), &s.case)?
                }
                Err(e @ (DemparError::Unstable(_) | DemparError::Engine(_))) => {
                    p.status = if matches!(e, DemparError::Unstable(_)) { "unstable" } else { "failed" }.into();
                    p.message = Some(e.to_string());
                    p.dir = format!("runs/{name}.partial");
                }
                Err(e) => return Err(e),
            }
            progress(k, n, &label(engine, *v), &p);
            points.push(p);
        }
    }
    mark_fronts(&mut points);
    let rust_at_reference_identical =
        points.iter().find(|p| p.engine == "rust" && p.is_reference_setting).map(|p| p.curve_identical == Some(true));
    let sw = Sweep {
        case: base.name.clone(),
        source: req.case.display().to_string(),
        param: param.name().into(),
        values,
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
    fsutil::write_atomic(&d.join("pareto.svg"), pareto_svg(&sw).as_bytes())?;
    stage.commit()?;
    Ok(sw)
}

/// Marks the points on the Pareto front of (wall time, peak-stress error) and of (wall time,
/// curve distance), over all engines.
fn mark_fronts(points: &mut [Point]) {
    let xy = |p: &Point, e: Option<f64>| (p.wall_s.unwrap_or(f64::NAN), e.unwrap_or(f64::NAN));
    let peak: Vec<(f64, f64)> = points.iter().map(|p| xy(p, p.peak_stress_rel_err)).collect();
    let curve: Vec<(f64, f64)> = points.iter().map(|p| xy(p, p.curve_distance)).collect();
    for i in svg::pareto_front(&peak) {
        points[i].pareto_peak = true;
    }
    for i in svg::pareto_front(&curve) {
        points[i].pareto_curve = true;
    }
}

pub const CSV_HEADER: &str = "engine,param,value,dt_factor,damping,d_min,status,is_reference_setting,spheres,dt,steps,\
stop_reason,wall_s,total_s,specimen_s,peak_stress,strain_at_peak,peak_stress_rel_err,curve_distance,\
curve_distance_pre_peak,curve_distance_post_peak,curve_identical,pareto_peak,pareto_curve,dir";

fn csv(sw: &Sweep) -> String {
    let f = |x: Option<f64>| x.map(|v| format!("{v:e}")).unwrap_or_default();
    let mut s = format!("{CSV_HEADER}\n");
    for p in &sw.points {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{:e},{:e},{},{},{},{},{},{},{},{},{},{}",
            p.engine,
            sw.param,
            p.value,
            p.dt_factor,
            p.damping,
            p.d_min.map(|v| v.to_string()).unwrap_or_default(),
            p.status,
            p.is_reference_setting,
            p.spheres.map(|v| v.to_string()).unwrap_or_default(),
            f(p.dt),
            p.steps.map(|v| v.to_string()).unwrap_or_default(),
            p.stop_reason.as_deref().unwrap_or(""),
            f(p.wall_s),
            p.total_s,
            p.specimen_s,
            f(p.peak_stress),
            f(p.strain_at_peak),
            f(p.peak_stress_rel_err),
            f(p.curve_distance),
            f(p.curve_distance_pre_peak),
            f(p.curve_distance_post_peak),
            p.curve_identical.map(|v| v.to_string()).unwrap_or_default(),
            p.pareto_peak,
            p.pareto_curve,
            p.dir
        );
    }
    s
}

/// The two Pareto plots side by side, one `<svg>`.
pub fn pareto_svg(sw: &Sweep) -> String {
    let series = |err: fn(&Point) -> Option<f64>| -> Vec<(&'static str, &'static str, Vec<svg::Point>)> {
        [("rust", "dempar"), ("yade", "YADE")]
            .iter()
            .enumerate()
            .filter(|(_, (e, _))| sw.engines.iter().any(|x| x == e))
            .map(|(k, (e, name))| {
                let pts = sw
                    .points
                    .iter()
                    .filter(|p| p.engine == *e)
                    .filter_map(|p| Some(svg::Point { x: p.wall_s?, y: err(p)?, label: fmt_value(p.value) }))
                    .collect();
                (*name, svg::COLORS[k], pts)
            })
            .collect()
    };
    let title = |what: &str| format!("{what} against wall time, {} sweep", sw.param);
    let a = svg::scatter_plot(
        &title("Peak-stress error"),
        "wall time (s, log scale)",
        "peak-stress rel. error",
        &series(|p| p.peak_stress_rel_err),
    );
    let b = svg::scatter_plot(
        &title("Curve distance"),
        "wall time (s, log scale)",
        "curve distance",
        &series(|p| p.curve_distance),
    );
    let note = format!(
        "{}: {} = {}; reference YADE {} at dt_factor {} (peak {:.4e} Pa). Labels: {}.",
        sw.case,
        sw.param,
        sw.values.iter().map(|v| fmt_value(*v)).collect::<Vec<_>>().join(", "),
        sw.reference.yade_version,
        sw.reference.dt_factor,
        sw.reference.peak_stress,
        sw.param
    );
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" class=\"pareto\"><title>{}</title>\
         <g>{a}</g><g transform=\"translate({},0)\">{b}</g>\
         <text x=\"4\" y=\"{}\" font-size=\"11\">{}</text></svg>\n",
        2.0 * svg::W + 10.0,
        svg::H + 22.0,
        svg::esc(&format!("Speed against error: {}", sw.case)),
        svg::W + 10.0,
        svg::H + 15.0,
        svg::esc(&note)
    )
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
    let opt = |x: Option<f64>| x.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "-".into());
    for p in &sw.points {
        let front = match (p.pareto_peak, p.pareto_curve) {
            (true, true) => "peak, curve",
            (true, false) => "peak",
            (false, true) => "curve",
            _ => "",
        };
        println!(
            "{:<6} {:>9} {:>9} {:>8} {:>9} {:>12} {:>11} {:>11}  {front}{}",
            p.engine,
            fmt_value(p.value),
            p.status,
            p.steps.map(|v| v.to_string()).unwrap_or_else(|| "-".into()),
            p.wall_s.map(|v| format!("{v:.2}")).unwrap_or_else(|| "-".into()),
            opt(p.peak_stress),
            opt(p.peak_stress_rel_err),
            opt(p.curve_distance),
            if p.is_reference_setting { " (reference setting)" } else { "" }
        );
    }
    match sw.rust_at_reference_identical {
        Some(true) => println!("our engine at the reference setting: curve identical to YADE's"),
        Some(false) => println!("FAIL: our engine at the reference setting differs from YADE's reference"),
        None => println!("(no run of our engine at the reference setting)"),
    }
}

/// Reads DIR/sweep.json.
pub fn read(dir: &Path) -> Result<Sweep, DemparError> {
    let p = dir.join("sweep.json");
    let t = std::fs::read_to_string(&p)
        .map_err(|e| DemparError::Input(format!("--sweep {}: {}: cannot read: {e}", dir.display(), p.display())))?;
    serde_json::from_str(&t)
        .map_err(|e| DemparError::Input(format!("--sweep {}: {}: malformed: {e}", dir.display(), p.display())))
}

/// The "Speed against error" section of report.html: the Pareto plot and the table.
pub fn report_section(dir: &Path) -> String {
    let mut s = String::from("<h2 id=\"speed-against-error\">Speed against error</h2>");
    let sw = match read(dir) {
        Ok(sw) => sw,
        Err(e) => return s + &format!("<p class=fail>{}</p>", svg::esc(&e.to_string())),
    };
    let _ = write!(
        s,
        "<p>{} ({}) run at {} = {} in {}; each run against YADE {} at dt_factor {}: {}. {} \
         Errors: compare's peak_stress_rel_err and curve distance (RMS stress difference over the common strain \
         range, over the reference peak). Ringed: the Pareto front. {}</p>",
        svg::esc(&sw.case),
        svg::esc(&sw.source),
        sw.param,
        sw.values.iter().map(|v| fmt_value(*v)).collect::<Vec<_>>().join(", "),
        sw.engines.join(" and "),
        svg::esc(&sw.reference.yade_version),
        sw.reference.dt_factor,
        svg::esc(&sw.reference.why),
        svg::esc(&sw.wall_time),
        match sw.rust_at_reference_identical {
            Some(true) => "<b class=ok>Our engine at the reference setting reproduces the reference curve exactly.</b>",
            Some(false) =>
                "<b class=fail>Our engine at the reference setting does NOT reproduce the reference curve.</b>",
            None => "",
        }
    );
    match std::fs::read_to_string(dir.join("pareto.svg")) {
        Ok(t) => {
            let t = t.trim_start();
            let body = if t.starts_with("<?xml") { t.split_once("?>").map(|x| x.1).unwrap_or(t) } else { t };
            s.push_str("<div class=\"row\">");
            s.push_str(body.trim());
            s.push_str("</div>");
        }
        Err(e) => {
            let _ = write!(s, "<p class=fail>{}: {e}</p>", svg::esc(&dir.join("pareto.svg").display().to_string()));
        }
    }
    s.push_str(
        "<table><tr><th>engine</th><th>value</th><th>status</th><th>steps</th><th>wall (s)</th><th>peak stress (Pa)</th>\
         <th>peak-stress error</th><th>curve distance</th><th>identical to reference</th><th>Pareto front</th></tr>",
    );
    let opt = |x: Option<f64>| x.map(|v| format!("{v:.4e}")).unwrap_or_else(|| "-".into());
    for p in &sw.points {
        let front = match (p.pareto_peak, p.pareto_curve) {
            (true, true) => "both",
            (true, false) => "peak error",
            (false, true) => "curve distance",
            _ => "",
        };
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{front}</td></tr>",
            p.engine,
            fmt_value(p.value),
            svg::esc(&p.status),
            p.steps.map(|v| v.to_string()).unwrap_or_else(|| "-".into()),
            p.wall_s.map(|v| format!("{v:.2}")).unwrap_or_else(|| "-".into()),
            opt(p.peak_stress),
            opt(p.peak_stress_rel_err),
            opt(p.curve_distance),
            match p.curve_identical {
                Some(true) => "yes",
                Some(false) => "no",
                None => "-",
            }
        );
    }
    s.push_str("</table>");
    s
}

/// Where the sweep directory is, as the verdict records it.
#[derive(Debug, Serialize)]
pub struct SweepVerdict {
    pub dir: PathBuf,
    pub case: String,
    pub param: String,
    pub points: usize,
    pub rust_at_reference_identical: Option<bool>,
    pub pass: bool,
}

impl SweepVerdict {
    pub fn of(dir: &Path, sw: &Sweep) -> Self {
        SweepVerdict {
            dir: dir.to_path_buf(),
            case: sw.case.clone(),
            param: sw.param.clone(),
            points: sw.points.len(),
            rust_at_reference_identical: sw.rust_at_reference_identical,
            pass: sw.pass(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(arg: &str) -> String {
        match parse_param(arg) {
            Err(DemparError::Input(m)) => m,
            other => panic!("{arg}: expected an input error, got {other:?}"),
        }
    }

    #[test]
    fn param_syntax() {
        let p = parse_param("dt_factor=0.1,0.2, 0.5").unwrap();
        assert_eq!((p.param, p.values), (Param::DtFactor, vec![0.1, 0.2, 0.5]));
        assert_eq!(parse_param("d_min=0.0005").unwrap().param, Param::DMin);
        assert_eq!(parse_param("damping=0,0.4").unwrap().values, vec![0.0, 0.4]);
        assert!(msg("dt_factor").contains("expected NAME=V1,V2"));
        assert!(msg("speed=1").contains("unknown parameter \"speed\""));
        assert!(msg("dt_factor=0.1,x").contains("\"x\" is not a number"));
        assert!(msg("dt_factor=0.1,,0.2").contains("empty value"));
        assert!(msg("dt_factor=1.5").contains("1.5 is out of range"));
        assert!(msg("dt_factor=0").contains("out of range"));
        assert!(msg("damping=1").contains("out of range"));
        assert!(msg("d_min=-1").contains("out of range"));
        assert!(msg("dt_factor=nan").contains("out of range"));
        assert!(msg("dt_factor=0.2,0.2").contains("given twice"));
        assert!(msg("dt_factor=2").starts_with("--param dt_factor=2:"));
    }

    #[test]
    fn engines_syntax() {
        assert_eq!(parse_engines("rust,yade").unwrap(), vec!["rust", "yade"]);
        assert!(parse_engines("rust,ours").is_err());
        assert!(parse_engines("rust,rust").is_err());
    }
}
