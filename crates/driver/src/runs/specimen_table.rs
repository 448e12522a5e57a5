//! `dempar specimen` and `dempar specimen-table`: build the specimens of cases, write them out,
//! and set their sphere counts and coordination numbers beside the paper's.

use crate::case;
use crate::case::schema::RelaxationEntry;
use crate::case::specimen::{self, BuiltSpecimen};
use crate::error::DemparError;
use dempar_engine::specimen::OverlapStats;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Writes the specimen of one case, and its bond list, into `out`.
pub fn write_specimen(case_path: &Path, out: &Path) -> Result<BuiltSpecimen, DemparError> {
    let c = case::load(case_path)?;
    let (Some(b), Some(entry)) = (c.specimen, c.specimen_entry) else {
        return Err(DemparError::Input(format!("{}: the case has no `specimen` section", case_path.display())));
    };
    crate::fsutil::create_dir_all(out)?;
    specimen::write(&b, &entry.bonds, out)?;
    Ok(b)
}

#[derive(Debug, Serialize)]
pub struct Row {
    pub case: String,
    pub spheres: usize,
    pub bonds: usize,
    /// Mean number of initial bonds per sphere.
    pub coordination: f64,
    pub phases: BTreeMap<&'static str, usize>,
    /// Achieved p.
    pub fill: Option<f64>,
    pub seconds: f64,
    pub paper_spheres: Option<u64>,
    pub paper_coordination: Option<f64>,
    /// Ours over the paper's.
    pub spheres_ratio: Option<f64>,
    /// Ours minus the paper's.
    pub coordination_diff: Option<f64>,
    /// The bonded pairs' nominal overlaps and what making the contact radii overlap-free asks:
    /// the spheres' relative shrink and the bonded gaps it leaves (see `specimen.contact`).
    pub overlap: OverlapStats,
}

#[derive(Debug, Serialize)]
pub struct Table {
    pub rows: Vec<Row>,
}

/// The table of the cases' specimens; `relaxation` replaces each generated specimen's own (to
/// set the two packings side by side).
pub fn specimen_table(paths: &[PathBuf], relaxation: Option<RelaxationEntry>) -> Result<Table, DemparError> {
    let files = crate::runs::collect_cases(paths)?;
    let mut rows = Vec::new();
    for f in files {
        let mut file = case::read_file(&f)?;
        if let (Some(r), Some(g)) = (relaxation, file.specimen.as_mut().and_then(|s| s.generate.as_mut())) {
            g.relaxation = r;
        }
        let c = case::load_file(file, &f)?;
        let Some(b) = &c.specimen else { continue };
        let r = c.reference.as_ref();
        let cn = specimen::coordination(b);
        let paper_spheres = r.and_then(|r| r.spheres);
        let paper_coordination = r.and_then(|r| r.coordination);
        rows.push(Row {
            case: c.name.clone(),
            spheres: b.specimen.len(),
            bonds: b.bonds.len(),
            coordination: cn,
            phases: specimen::phase_counts(&b.specimen),
            fill: b.stats.as_ref().map(|s| s.fill),
            seconds: b.seconds,
            paper_spheres,
            paper_coordination,
            spheres_ratio: paper_spheres.map(|p| b.specimen.len() as f64 / p as f64),
            coordination_diff: paper_coordination.map(|p| cn - p),
            overlap: dempar_engine::specimen::overlap_stats(
                &b.specimen,
                &b.bonds,
                &b.contact_radii.clone().unwrap_or_else(|| dempar_engine::specimen::contact_radii(&b.specimen)),
            ),
        });
    }
    if rows.is_empty() {
        return Err(DemparError::Input("no case with a `specimen` section among the arguments".into()));
    }
    Ok(Table { rows })
}

pub fn print_table(t: &Table) {
    println!(
        "{:<26} {:>7} {:>7} {:>6} {:>6} {:>7} {:>6} {:>9} {:>9} {:>7} {:>7}",
        "case", "spheres", "paper", "ratio", "CN", "paperCN", "diff", "overlap", "shrink %", "gap", "seconds"
    );
    let opt = |v: Option<f64>, p: usize| v.map(|x| format!("{x:.p$}")).unwrap_or_else(|| "-".into());
    for r in &t.rows {
        println!(
            "{:<26} {:>7} {:>7} {:>6} {:>6.2} {:>7} {:>6} {:>9} {:>9} {:>7.3} {:>7.2}",
            r.case,
            r.spheres,
            r.paper_spheres.map(|p| p.to_string()).unwrap_or_else(|| "-".into()),
            opt(r.spheres_ratio, 2),
            r.coordination,
            opt(r.paper_coordination, 2),
            opt(r.coordination_diff, 2),
            format!("{:.3}/{:.2}", r.overlap.overlap_mean, r.overlap.overlap_max),
            format!("{:.1}/{:.1}", 100.0 * r.overlap.shrink_mean, 100.0 * r.overlap.shrink_max),
            r.overlap.gap_mean,
            r.seconds
        );
    }
}
