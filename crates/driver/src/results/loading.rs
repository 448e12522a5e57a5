//! A loading test's results, as both engines write them: `curve.csv` (one row per record),
//! `events.csv` (one row per broken bond), `meta.json`, and `summary.json`, which
//! [`summarize`] derives from the first three with one piece of code for either engine.

use crate::error::DemparError;
use crate::fsutil::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub const CURVE_HEADER: &str = "step,time,strain,stress,stress_bottom,coordination_number,bonds_intact,bonds_broken,kinetic_energy,elastic_energy,unbalanced_force";
pub const EVENTS_HEADER: &str = "step,id1,id2,x,y,z,nx,ny,nz,mode";

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LoadMeta {
    pub engine: String,
    pub engine_version: String,
    pub threads: u32,
    pub dt: f64,
    pub spheres: usize,
    pub bonds_initial: usize,
    pub steps: u64,
    pub wall_s: f64,
    pub stop_reason: StopReason,
    /// What made an unstable run stop, and where.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detail: Option<String>,
    pub complete: bool,
}

/// Why a loading run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Past the peak: some bonds broken, and the stress fallen below its fraction of the peak.
    PostPeak,
    MaxStrain,
    MaxSteps,
    /// The blow-up check stopped it (`detail` says where).
    Unstable,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StopReason::PostPeak => "post_peak",
            StopReason::MaxStrain => "max_strain",
            StopReason::MaxSteps => "max_steps",
            StopReason::Unstable => "unstable",
        })
    }
}

/// What `summary.json` holds, for either engine.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    #[serde(flatten)]
    pub meta: LoadMeta,
    pub steps_per_s: f64,
    pub peak_stress: f64,
    pub strain_at_peak: f64,
    /// Secant modulus at 30% of the peak (Pa).
    pub initial_modulus: f64,
    pub final_stress: f64,
    pub bonds_broken: u64,
    /// Largest ratio of kinetic to elastic energy on the loading branch: the records before the
    /// peak with a stress from 10% to 90% of it (quasi-statics: small is good; the breaks at the
    /// peak itself release energy dynamically in any brittle test).
    pub max_kinetic_over_elastic_before_peak: f64,
    /// Largest |top - bottom| reaction over the peak stress, on the same records.
    pub max_reaction_imbalance_before_peak: f64,
}

/// Reads curve.csv and meta.json in `dir` (either engine's) and writes summary.json.
pub fn summarize(dir: &Path) -> Result<Summary, DemparError> {
    let meta: LoadMeta = read_json(&dir.join("meta.json"))?;
    let rows = read_curve(&dir.join("curve.csv"))?;
    let ipk = (0..rows.len()).max_by(|&a, &b| rows[a][3].total_cmp(&rows[b][3])).unwrap_or(0);
    let (peak, strain_at_peak) = rows.get(ipk).map(|r| (r[3], r[2])).unwrap_or((0.0, 0.0));
    let modulus = rows[..=ipk.min(rows.len().saturating_sub(1))]
        .iter()
        .find(|r| r[3] >= 0.3 * peak && r[2] > 0.0)
        .map(|r| r[3] / r[2])
        .unwrap_or(0.0);
    let before: Vec<&[f64; 11]> =
        rows[..ipk.min(rows.len())].iter().filter(|r| r[3] >= 0.1 * peak && r[3] <= 0.9 * peak).collect();
    let ke_ratio = before.iter().filter(|r| r[9] > 0.0).map(|r| r[8] / r[9]).fold(0.0, f64::max);
    let imbalance =
        if peak > 0.0 { before.iter().map(|r| (r[3] - r[4]).abs() / peak).fold(0.0, f64::max) } else { 0.0 };
    let last = rows.last().copied().unwrap_or([0.0; 11]);
    let s = Summary {
        steps_per_s: if meta.wall_s > 0.0 { meta.steps as f64 / meta.wall_s } else { 0.0 },
        meta,
        peak_stress: peak,
        strain_at_peak,
        initial_modulus: modulus,
        final_stress: last[3],
        bonds_broken: last[7].max(0.0) as u64,
        max_kinetic_over_elastic_before_peak: ke_ratio,
        max_reaction_imbalance_before_peak: imbalance,
    };
    write_atomic(&dir.join("summary.json"), serde_json::to_string_pretty(&s).unwrap().as_bytes())?;
    Ok(s)
}

/// The data lines of a CSV result file, after checking its header: (line number, fields), each
/// line with exactly `columns` fields.
fn csv_fields(path: &Path, header: &str, columns: usize) -> Result<Vec<(usize, Vec<String>)>, DemparError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| DemparError::Engine(format!("{}: cannot read: {e}", path.display())))?;
    let mut lines = text.lines();
    let got = lines.next().unwrap_or("");
    if got != header {
        return Err(DemparError::Engine(format!("{}: line 1: header {got:?}, expected {header:?}", path.display())));
    }
    let mut out = Vec::new();
    for (k, l) in lines.enumerate() {
        let f: Vec<String> = l.split(',').map(str::to_string).collect();
        if f.len() != columns {
            return Err(DemparError::Engine(format!(
                "{}: line {}: {} columns, expected {columns}",
                path.display(),
                k + 2,
                f.len()
            )));
        }
        out.push((k + 2, f));
    }
    Ok(out)
}

/// curve.csv rows as numbers, header checked.
pub fn read_curve(path: &Path) -> Result<Vec<[f64; 11]>, DemparError> {
    let mut rows = Vec::new();
    for (line, f) in csv_fields(path, CURVE_HEADER, 11)? {
        let mut r = [0.0; 11];
        for (i, x) in f.iter().enumerate() {
            r[i] = x.parse().map_err(|_| {
                DemparError::Engine(format!(
                    "{}: line {line}: column {} = {x:?}: expected a number",
                    path.display(),
                    i + 1
                ))
            })?;
        }
        rows.push(r);
    }
    Ok(rows)
}

/// One broken bond of `events.csv`: where (contact point) and how (normal, mode).
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    pub step: u64,
    pub x: f64,
    pub y: f64,
    pub nx: f64,
    pub ny: f64,
    pub tension: bool,
}

/// events.csv rows, checked.
pub fn read_events(path: &Path) -> Result<Vec<Event>, DemparError> {
    let mut out = Vec::new();
    for (line, f) in csv_fields(path, EVENTS_HEADER, 10)? {
        let num = |i: usize| -> Result<f64, DemparError> {
            f[i].parse().map_err(|_| {
                DemparError::Engine(format!("{}: line {line}: column {}: expected a number", path.display(), i + 1))
            })
        };
        let tension = match f[9].as_str() {
            "tension" => true,
            "shear" => false,
            m => {
                return Err(DemparError::Engine(format!(
                    "{}: line {line}: mode = {m:?}: expected tension or shear",
                    path.display()
                )))
            }
        };
        let step = f[0].parse().map_err(|_| {
            DemparError::Engine(format!("{}: line {line}: step = {:?}: expected an integer", path.display(), f[0]))
        })?;
        out.push(Event { step, x: num(3)?, y: num(4)?, nx: num(6)?, ny: num(7)?, tension });
    }
    Ok(out)
}

/// A result file's JSON, read back: a missing file means the run did not finish; a garbled one
/// is the engine's failure to write it.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, DemparError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        DemparError::Engine(format!("{}: missing or unreadable ({e}): the run did not finish", path.display()))
    })?;
    serde_json::from_str(&text)
        .map_err(|e| DemparError::Engine(format!("{}: malformed (truncated or garbled?): {e}", path.display())))
}

/// A finished loading run's `summary.json`.
pub fn read_summary(dir: &Path) -> Result<Summary, DemparError> {
    read_json(&dir.join("summary.json"))
}
