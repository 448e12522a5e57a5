//! A sweep's results: every setting's run with its figures and its errors against one
//! fine-step YADE reference (`sweep.json`, `sweep.csv`), and the Pareto fronts of wall time
//! against each error.

use crate::error::DemparError;
use crate::results::Engine;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// The fine-step YADE run every setting is measured against.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Reference {
    pub engine: Engine,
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
    /// Post-peak energy to half the peak over the pre-peak energy (`figures::energy_ductility`).
    #[serde(default)]
    pub energy_ductility: Option<f64>,
}

/// One run of the sweep.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Point {
    pub engine: Engine,
    pub value: f64,
    pub dt_factor: f64,
    pub damping: f64,
    pub d_min: Option<f64>,
    pub status: PointStatus,
    pub message: Option<String>,
    /// The same case as the reference run (then the errors must be exactly 0 in either engine).
    pub is_reference_setting: bool,
    pub spheres: Option<usize>,
    pub dt: Option<f64>,
    pub steps: Option<u64>,
    pub stop_reason: Option<String>,
    /// The stepping loop as the engine times it (meta.json; YADE's includes its Python records).
    pub wall_s: Option<f64>,
    /// The whole run: start-up, scene building and bonding included (YADE: the process). None
    /// for a reference read from a recorded one (not run here), or a job with no record of it.
    pub total_s: Option<f64>,
    /// Building the setting's specimen (generation and bonding list; d_min sweeps).
    pub specimen_s: f64,
    pub peak_stress: Option<f64>,
    pub strain_at_peak: Option<f64>,
    /// compare's `peak_stress_rel_err`: |a - b| / max(|a|, |b|) against the reference.
    pub peak_stress_rel_err: Option<f64>,
    /// compare's `strain_at_peak_rel_err` and `modulus_rel_err` (E from 10-40 % of the peak).
    #[serde(default)]
    pub strain_at_peak_rel_err: Option<f64>,
    #[serde(default)]
    pub modulus_rel_err: Option<f64>,
    /// The run's energy ductility (the reference's is in `Reference`).
    #[serde(default)]
    pub energy_ductility: Option<f64>,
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

/// How a sweep's run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PointStatus {
    Ok,
    /// The blow-up check stopped it.
    Unstable,
    /// The engine failed (YADE crashed, timed out, ...).
    Failed,
}

impl std::fmt::Display for PointStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PointStatus::Ok => "ok",
            PointStatus::Unstable => "unstable",
            PointStatus::Failed => "failed",
        })
    }
}

impl Point {
    /// The cells a table of the sweep shows for every point: engine, value, status, steps, wall
    /// time, peak stress, peak-stress error and curve distance ("-" for what it lacks).
    pub fn cells(&self) -> [String; 8] {
        let opt = |x: Option<f64>| x.map(|v| format!("{v:.4e}")).unwrap_or_else(|| "-".into());
        [
            self.engine.to_string(),
            fmt_value(self.value),
            self.status.to_string(),
            self.steps.map(|v| v.to_string()).unwrap_or_else(|| "-".into()),
            self.wall_s.map(|v| format!("{v:.2}")).unwrap_or_else(|| "-".into()),
            opt(self.peak_stress),
            opt(self.peak_stress_rel_err),
            opt(self.curve_distance),
        ]
    }

    /// A point not yet run: no figures.
    pub fn new(engine: Engine, value: f64, dt_factor: f64, damping: f64, d_min: Option<f64>, dir: String) -> Point {
        Point {
            engine,
            value,
            dt_factor,
            damping,
            d_min,
            status: PointStatus::Ok,
            message: None,
            is_reference_setting: false,
            spheres: None,
            dt: None,
            steps: None,
            stop_reason: None,
            wall_s: None,
            total_s: None,
            specimen_s: 0.0,
            peak_stress: None,
            strain_at_peak: None,
            peak_stress_rel_err: None,
            strain_at_peak_rel_err: None,
            modulus_rel_err: None,
            energy_ductility: None,
            curve_distance: None,
            curve_distance_pre_peak: None,
            curve_distance_post_peak: None,
            curve_identical: None,
            pareto_peak: false,
            pareto_curve: false,
            dir,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Sweep {
    pub case: String,
    pub source: String,
    pub param: String,
    pub values: Vec<f64>,
    pub engines: Vec<Engine>,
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
pub fn fmt_value(v: f64) -> String {
    format!("{v}")
}

/// Marks the points on the Pareto front of (wall time, peak-stress error) and of (wall time,
/// curve distance), over all engines.
pub fn mark_fronts(points: &mut [Point]) {
    let xy = |p: &Point, e: Option<f64>| (p.wall_s.unwrap_or(f64::NAN), e.unwrap_or(f64::NAN));
    let peak: Vec<(f64, f64)> = points.iter().map(|p| xy(p, p.peak_stress_rel_err)).collect();
    let curve: Vec<(f64, f64)> = points.iter().map(|p| xy(p, p.curve_distance)).collect();
    for i in pareto_front(&peak) {
        points[i].pareto_peak = true;
    }
    for i in pareto_front(&curve) {
        points[i].pareto_curve = true;
    }
}

pub const CSV_HEADER: &str = "engine,param,value,dt_factor,damping,d_min,status,is_reference_setting,spheres,dt,steps,\
stop_reason,wall_s,total_s,specimen_s,peak_stress,strain_at_peak,peak_stress_rel_err,curve_distance,\
curve_distance_pre_peak,curve_distance_post_peak,curve_identical,pareto_peak,pareto_curve,dir,\
strain_at_peak_rel_err,modulus_rel_err,energy_ductility";

pub fn csv(sw: &Sweep) -> String {
    let f = |x: Option<f64>| x.map(|v| format!("{v:e}")).unwrap_or_default();
    let mut s = format!("{CSV_HEADER}\n");
    for p in &sw.points {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:e},{},{},{},{},{},{},{},{},{},{},{},{},{}",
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
            f(p.total_s),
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
            p.dir,
            f(p.strain_at_peak_rel_err),
            f(p.modulus_rel_err),
            f(p.energy_ductility)
        );
    }
    s
}

/// Reads DIR/sweep.json.
pub fn read(dir: &Path) -> Result<Sweep, DemparError> {
    let p = dir.join("sweep.json");
    let t = std::fs::read_to_string(&p)
        .map_err(|e| DemparError::Input(format!("--sweep {}: {}: cannot read: {e}", dir.display(), p.display())))?;
    serde_json::from_str(&t)
        .map_err(|e| DemparError::Input(format!("--sweep {}: {}: malformed: {e}", dir.display(), p.display())))
}

/// Indices of the points not dominated by another (smaller or equal x and y, one of them
/// strictly smaller): the Pareto front when both are to be minimised. Non-finite points are
/// never on it.
pub fn pareto_front(pts: &[(f64, f64)]) -> Vec<usize> {
    let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    (0..pts.len())
        .filter(|&i| {
            ok(&pts[i])
                && !pts
                    .iter()
                    .any(|q| ok(q) && q.0 <= pts[i].0 && q.1 <= pts[i].1 && (q.0 < pts[i].0 || q.1 < pts[i].1))
        })
        .collect()
}
