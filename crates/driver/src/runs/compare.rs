//! `dempar compare A B`: two stress-strain curves, each a dempar run directory (its curve.csv)
//! or a CSV of a user's own (a lab's YADE run, say), compared by the loading metrics, with an
//! overlay plot. B is the reference.
//!
//! A user's CSV: comma-separated, or whitespace-separated as YADE's `plot.saveDataTxt` writes
//! it (a first line `# name name ...`). Its columns are found by name: `strain` and `stress`
//! unless `--columns strain=COL,stress=COL` (or a JSON file with those keys) says otherwise,
//! with `strain_scale` and `stress_scale` to turn its units and signs into dempar's (strain
//! positive in the test's sense, stress in Pa, positive in the test's sense).

use crate::compare::curves::{compare_curves, CurveComparison};
use crate::error::DemparError;
use crate::results::loading::{read_curve, CurveRow, CURVE_HEADER};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Which columns of a user's CSV hold strain and stress, and how to scale them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Columns {
    #[serde(default = "strain_name")]
    pub strain: String,
    #[serde(default = "stress_name")]
    pub stress: String,
    #[serde(default = "one")]
    pub strain_scale: f64,
    #[serde(default = "one")]
    pub stress_scale: f64,
}

fn strain_name() -> String {
    "strain".into()
}
fn stress_name() -> String {
    "stress".into()
}
fn one() -> f64 {
    1.0
}

impl Default for Columns {
    fn default() -> Self {
        Columns { strain: strain_name(), stress: stress_name(), strain_scale: 1.0, stress_scale: 1.0 }
    }
}

impl Columns {
    /// `strain=eps,stress=sxx,stress_scale=-1e6`, or the path of a JSON file with those keys.
    pub fn parse(spec: &str) -> Result<Columns, DemparError> {
        let bad = |m: String| DemparError::Input(format!("--columns {spec}: {m}"));
        if spec.ends_with(".json") {
            let text = std::fs::read_to_string(spec).map_err(|e| bad(format!("cannot read: {e}")))?;
            let c: Columns = serde_json::from_str(&text).map_err(|e| bad(format!("{e}")))?;
            return c.checked().map_err(bad);
        }
        let mut c = Columns::default();
        for item in spec.split(',') {
            let (k, v) = item.split_once('=').ok_or_else(|| bad(format!("{item:?}: expected KEY=VALUE")))?;
            let num = || v.parse::<f64>().map_err(|_| bad(format!("{k}={v}: not a number")));
            match k.trim() {
                "strain" => c.strain = v.trim().into(),
                "stress" => c.stress = v.trim().into(),
                "strain_scale" => c.strain_scale = num()?,
                "stress_scale" => c.stress_scale = num()?,
                other => {
                    return Err(bad(format!(
                        "unknown key {other:?} (expected strain, stress, strain_scale, stress_scale)"
                    )))
                }
            }
        }
        c.checked().map_err(bad)
    }

    fn checked(self) -> Result<Columns, String> {
        for (k, s) in [("strain_scale", self.strain_scale), ("stress_scale", self.stress_scale)] {
            if !s.is_finite() || s == 0.0 {
                return Err(format!("{k} = {s}: expected a finite, non-zero number"));
            }
        }
        Ok(self)
    }
}

/// A curve: a dempar run directory, dempar's curve.csv, or a user's CSV read through `cols`.
pub fn read_any(path: &Path, cols: &Columns) -> Result<Vec<CurveRow>, DemparError> {
    let file = if path.is_dir() { path.join("curve.csv") } else { path.to_path_buf() };
    let text = std::fs::read_to_string(&file)
        .map_err(|e| DemparError::Input(format!("{}: cannot read: {e}", file.display())))?;
    // A byte-order mark (spreadsheets write one) is not part of the first column's name.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    if text.lines().next() == Some(CURVE_HEADER) {
        // dempar's own, with every column checked; its faults are the input's here.
        return read_curve(&file).map_err(|e| DemparError::Input(e.to_string()));
    }
    read_user_csv(&file, text, cols)
}

fn read_user_csv(file: &Path, text: &str, cols: &Columns) -> Result<Vec<CurveRow>, DemparError> {
    let at = |line: usize, m: String| DemparError::Input(format!("{}: line {line}: {m}", file.display()));
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| at(1, "empty file".into()))?;
    let comma = header.contains(',');
    let split = |l: &str| -> Vec<String> {
        if comma {
            l.split(',').map(|f| f.trim().to_string()).collect()
        } else {
            l.split_whitespace().map(str::to_string).collect()
        }
    };
    let names = split(header.trim_start_matches('#'));
    let find = |name: &str| {
        names.iter().position(|n| n == name).ok_or_else(|| {
            at(
                1,
                format!(
                    "no column {name:?} (the columns are {}); map them with --columns strain=COL,stress=COL",
                    names.join(", ")
                ),
            )
        })
    };
    let (i, j) = (find(&cols.strain)?, find(&cols.stress)?);
    let mut rows = Vec::new();
    for (k, l) in lines {
        if l.trim_start().starts_with('#') {
            continue;
        }
        let f = split(l);
        let num = |c: usize, name: &str| -> Result<f64, DemparError> {
            let v = f.get(c).ok_or_else(|| at(k + 1, format!("{} fields, no column {name:?}", f.len())))?;
            let x: f64 = v.parse().map_err(|_| at(k + 1, format!("{name} = {v:?}: not a number")))?;
            if x.is_finite() {
                Ok(x)
            } else {
                Err(at(k + 1, format!("{name} = {v}: not finite")))
            }
        };
        rows.push(CurveRow {
            step: rows.len() as u64,
            strain: num(i, &cols.strain)? * cols.strain_scale,
            stress: num(j, &cols.stress)? * cols.stress_scale,
            ..Default::default()
        });
    }
    if rows.len() < 2 {
        return Err(at(1, format!("{} data rows: a curve needs at least 2", rows.len())));
    }
    Ok(rows)
}

/// What `compare` writes to DIR/compare.json.
#[derive(Debug, Serialize)]
pub struct Compared {
    pub a: PathBuf,
    pub b: PathBuf,
    pub columns: Columns,
    #[serde(flatten)]
    pub comparison: CurveComparison,
}

/// Compares `a` against the reference `b` and writes compare.json and overlay.svg into `out`.
pub fn compare(a: &Path, b: &Path, cols: &Columns, out: &Path) -> Result<Compared, DemparError> {
    let (ca, cb) = (read_any(a, cols)?, read_any(b, cols)?);
    let c = Compared { a: a.into(), b: b.into(), columns: cols.clone(), comparison: compare_curves(&ca, &cb) };
    crate::fsutil::create_dir_all(out)?;
    crate::fsutil::write_atomic(&out.join("compare.json"), serde_json::to_string_pretty(&c).unwrap().as_bytes())?;
    let pts = |c: &[CurveRow]| c.iter().map(|r| (1e3 * r.strain, r.stress / 1e6)).collect::<Vec<_>>();
    let label = |p: &Path| p.display().to_string();
    let svg = crate::report::plots::line_plot(
        "stress against strain",
        "strain (per mille)",
        "stress (MPa)",
        &[(&label(a), "#1f5fbf", pts(&ca)), (&label(b), "#d9480f", pts(&cb))],
    );
    crate::fsutil::write_atomic(&out.join("overlay.svg"), svg.as_bytes())?;
    Ok(c)
}

pub fn print_table(c: &Compared) {
    let k = &c.comparison;
    println!("{:<26} {:>14} {:>14} {:>12}", "", "A", "B (reference)", "rel. error");
    let row = |name: &str, a: f64, b: f64, e: f64| println!("{name:<26} {a:>14.6e} {b:>14.6e} {e:>12.3e}");
    row("peak stress (Pa)", k.a.peak_stress, k.b.peak_stress, k.peak_stress_rel_err);
    row("strain at peak", k.a.strain_at_peak, k.b.strain_at_peak, k.strain_at_peak_rel_err);
    row("modulus 10-40% (Pa)", k.a.modulus, k.b.modulus, k.modulus_rel_err);
    println!(
        "curve distance (over B's peak): {:.3e} before the peak, {:.3e} after, {:.3e} in all; work {:.3e}{}",
        k.curve_distance_pre_peak,
        k.curve_distance_post_peak,
        k.curve_distance,
        k.energy_rel_err,
        if k.identical { "; the curves are identical" } else { "" }
    );
}
