//! The `specimen` section of a case: generate a specimen from a grading or read one (our CSV or
//! YADE's `x y z r` text), map its phases to materials, list its initial bonds, and write it out
//! (`specimen.csv` with a `specimen.json` sidecar, `bonds.csv`, `specimen.txt` for YADE).

use super::schema::{BondRule, ContactRadii, GenerateEntry, RelaxationEntry, ShapeEntry, SpecimenEntry};
use crate::error::DemparError;
use dempar_engine::specimen::Point;
use dempar_engine::specimen::{self, Grading, PackingStats, Phase, Shape, Specimen, SpecimenParams};
use serde::Serialize;
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::Path;
use std::time::Instant;

/// A specimen with what it came from.
#[derive(Debug, Clone)]
pub struct BuiltSpecimen {
    pub specimen: Specimen,
    pub bonds: Vec<(u32, u32)>,
    pub is_2d: bool,
    pub shape: Option<Shape>,
    pub stats: Option<PackingStats>,
    pub params: Option<GenerateEntry>,
    /// With `contact: overlap_free`, each sphere's contact radius (the specimen's radii stay the
    /// nominal ones, which the masses, the bonds and the time step are made from).
    pub contact_radii: Option<Vec<f64>>,
    pub seconds: f64,
}

impl BuiltSpecimen {
    /// The radius sphere `i` touches others with.
    pub fn contact_radius(&self, i: usize) -> f64 {
        self.contact_radii.as_ref().map_or(self.specimen.radius[i], |c| c[i])
    }

    /// The extent of the spheres at their contact radii: (lowest, highest) corner.
    pub fn extent(&self) -> (Point, Point) {
        let s = &self.specimen;
        let (mut lo, mut hi) = (
            Point::new(f64::INFINITY, f64::INFINITY, f64::INFINITY),
            Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for i in 0..s.len() {
            let (p, r) = (s.pos[i], self.contact_radius(i));
            lo = Point::new(lo.x.min(p.x - r), lo.y.min(p.y - r), lo.z.min(p.z - r));
            hi = Point::new(hi.x.max(p.x + r), hi.y.max(p.y + r), hi.z.max(p.z + r));
        }
        (lo, hi)
    }
}

/// What a packing tells its watcher becomes a progress line every 5 s (after the first 5 s:
/// a small specimen says nothing), and a signal stops it between two sweeps.
fn watcher(case_path: &Path) -> impl FnMut(specimen::Progress) -> Result<(), specimen::Stopped> + '_ {
    let t0 = Instant::now();
    let (mut last, mut sweeps) = (t0, 0usize);
    move |at| {
        if crate::interrupt::received().is_some() {
            return Err(specimen::Stopped);
        }
        if at == specimen::Progress::Relaxing {
            sweeps += 1;
        }
        if last.elapsed().as_secs_f64() >= 5.0 {
            last = Instant::now();
            let what = match at {
                specimen::Progress::Placing { placed, of } => format!("placing sphere {placed} of {of}"),
                specimen::Progress::Relaxing => format!("relaxing, sweep {sweeps}"),
            };
            eprintln!("specimen of {}: {what} ({:.0} s)", case_path.display(), t0.elapsed().as_secs_f64());
        }
        Ok(())
    }
}

fn input(path: &Path, msg: String) -> DemparError {
    DemparError::Input(format!("{}: {msg}", path.display()))
}

pub fn to_shape(s: &ShapeEntry) -> Shape {
    match *s {
        ShapeEntry::Prism { width, height, depth } => Shape::Prism { width, height, depth: depth.unwrap_or(0.0) },
        ShapeEntry::DogBone { width, depth } => Shape::dog_bone(width, depth.unwrap_or(0.0)),
    }
}

pub fn to_params(g: &GenerateEntry) -> SpecimenParams {
    let mut p = SpecimenParams::paper(to_shape(&g.shape), g.d_min, g.fill, g.seed);
    p.grading = Grading {
        d_min: g.d_min,
        d_max: g.d_max,
        d_split: g.d_split,
        q_aggregate: g.q_aggregate,
        q_matrix: g.q_matrix,
    };
    p.aggregate_fraction = g.aggregate_fraction;
    p.relax_sweeps = g.relax_sweeps;
    p.relaxation = match g.relaxation {
        RelaxationEntry::Legacy => specimen::Relaxation::Legacy,
        RelaxationEntry::Jam => specimen::Relaxation::jam(),
    };
    if let Some(itz) = &g.itz {
        p.phase_split = itz.phase_split;
        p.itz_range = Some((itz.range[0], itz.range[1]));
    } else {
        p.phase_split = g.d_split;
    }
    p
}

/// Builds or reads the specimen of a case (`case_path` locates relative files).
pub fn build(entry: &SpecimenEntry, case_path: &Path) -> Result<BuiltSpecimen, DemparError> {
    let sources = [entry.generate.is_some(), entry.file.is_some(), entry.yade_text.is_some()];
    if sources.iter().filter(|x| **x).count() != 1 {
        return Err(input(case_path, "specimen: give exactly one of `generate`, `file` or `yade_text`".into()));
    }
    let rule = &entry.bonds;
    if !(rule.factor.is_finite() && rule.factor >= 1.0) {
        return Err(input(case_path, format!("specimen.bonds.factor = {}: expected a number >= 1", rule.factor)));
    }
    if !(rule.gap.is_finite() && rule.gap >= 0.0) {
        return Err(input(case_path, format!("specimen.bonds.gap = {}: expected a gap >= 0 (m)", rule.gap)));
    }
    if let Some(g) = &entry.generate {
        // (A run of the packing per sweep: beyond this it would not end in any useful time.)
        if g.relax_sweeps > 1_000_000 {
            return Err(input(
                case_path,
                format!("specimen.generate.relax_sweeps = {}: expected at most 1000000", g.relax_sweeps),
            ));
        }
    }
    let t0 = Instant::now();
    let base = case_path.parent().unwrap_or(Path::new("."));
    let (spec, stats, shape) = if let Some(g) = &entry.generate {
        if let Some(itz) = &g.itz {
            if !(itz.range[0] <= itz.range[1]) {
                return Err(input(
                    case_path,
                    format!("specimen.generate.itz.range = {:?}: expected [low, high]", itz.range),
                ));
            }
        }
        let p = to_params(g);
        let (s, st) = super::specimen_cache::packing(&p, g.remove_overlaps, || {
            let (mut s, mut st) = specimen::generate_watched(&p, &mut watcher(case_path)).map_err(|e| match e {
                specimen::SpecimenError::Stopped => DemparError::Interrupted {
                    signal: crate::interrupt::received().unwrap_or(libc::SIGTERM),
                    what: format!("the specimen of {} was being packed", case_path.display()),
                    kept: None,
                },
                e => input(case_path, format!("specimen.generate.{e}")),
            })?;
            if g.remove_overlaps {
                specimen::remove_overlaps(&mut s, &p.shape);
                let area = |r: f64| if p.shape.is_2d() { PI * r * r } else { 4.0 / 3.0 * PI * r * r * r };
                st.fill = s.radius.iter().map(|&r| area(r)).sum::<f64>() / p.shape.measure();
                st.max_overlap_ratio = 0.0;
            }
            Ok((s, st))
        })?;
        (s, Some(st), Some(p.shape))
    } else if let Some(f) = &entry.file {
        (read_csv(&base.join(f))?, None, None)
    } else {
        let f = entry.yade_text.as_ref().unwrap();
        (read_yade_text(&base.join(f), entry.phase_split)?, None, None)
    };
    let is_2d = spec.pos.iter().all(|p| p.z == spec.pos.first().map(|q| q.z).unwrap_or(0.0));
    let bond_shape = shape.clone().unwrap_or_else(|| bounding_shape(&spec));
    let bonds = specimen::bond_pairs(&spec, &bond_shape, rule.factor, rule.gap);
    let contact_radii = match entry.contact {
        ContactRadii::Nominal => None,
        ContactRadii::OverlapFree => Some(specimen::contact_radii(&spec)),
    };
    Ok(BuiltSpecimen {
        specimen: spec,
        bonds,
        is_2d,
        shape,
        stats,
        params: entry.generate.clone(),
        contact_radii,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// A box around an imported specimen, for the bond search grid (from the origin: spheres below
/// it fall in the grid's first cells, which keeps the search exact).
fn bounding_shape(s: &Specimen) -> Shape {
    let mut hi = Point::new(0.0, 0.0, 0.0);
    for (p, r) in s.pos.iter().zip(&s.radius) {
        hi = Point::new(hi.x.max(p.x + r), hi.y.max(p.y + r), hi.z.max(p.z + r));
    }
    Shape::Prism { width: hi.x.max(1e-9), height: hi.y.max(1e-9), depth: hi.z.max(0.0) }
}

fn check_sphere(path: &Path, line: usize, p: Point, r: f64) -> Result<(), DemparError> {
    if !p.iter().all(|c| c.is_finite()) {
        return Err(input(
            path,
            format!("line {line}: position {:?}: expected finite coordinates", <[f64; 3]>::from(p)),
        ));
    }
    if !(r.is_finite() && r > 0.0) {
        return Err(input(path, format!("line {line}: radius = {r}: expected a positive finite number")));
    }
    Ok(())
}

pub const CSV_HEADER: &str = "id,x,y,z,radius,phase";

/// Reads our specimen CSV: `id,x,y,z,radius,phase`, ids 0..n in order.
pub fn read_csv(path: &Path) -> Result<Specimen, DemparError> {
    let text = std::fs::read_to_string(path).map_err(|e| input(path, format!("cannot read specimen file: {e}")))?;
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim() == CSV_HEADER => {}
        other => {
            return Err(input(
                path,
                format!("line 1: header {:?}, expected {CSV_HEADER:?}", other.map(|o| o.1).unwrap_or("")),
            ))
        }
    }
    let mut s = Specimen::default();
    for (k, l) in lines {
        let line = k + 1;
        if l.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if f.len() != 6 {
            return Err(input(path, format!("line {line}: {} fields, expected 6 ({CSV_HEADER})", f.len())));
        }
        let num = |i: usize, name: &str| -> Result<f64, DemparError> {
            f[i].parse::<f64>().map_err(|_| input(path, format!("line {line}: {name} = {:?}: expected a number", f[i])))
        };
        let id: usize =
            f[0].parse().map_err(|_| input(path, format!("line {line}: id = {:?}: expected an integer", f[0])))?;
        if id != s.len() {
            return Err(input(path, format!("line {line}: id = {id}: expected {} (ids in order from 0)", s.len())));
        }
        let p = Point::new(num(1, "x")?, num(2, "y")?, num(3, "z")?);
        let r = num(4, "radius")?;
        check_sphere(path, line, p, r)?;
        let phase = Phase::parse(f[5]).ok_or_else(|| {
            input(path, format!("line {line}: phase = {:?}: expected aggregate, matrix or itz", f[5]))
        })?;
        s.pos.push(p);
        s.radius.push(r);
        s.phase.push(phase);
    }
    if s.is_empty() {
        return Err(input(path, "no spheres".into()));
    }
    Ok(s)
}

/// Reads YADE's plain text format (`ymport.text`): `x y z r` per line, `#` starts a comment.
pub fn read_yade_text(path: &Path, phase_split: f64) -> Result<Specimen, DemparError> {
    let text = std::fs::read_to_string(path).map_err(|e| input(path, format!("cannot read sphere file: {e}")))?;
    let mut s = Specimen::default();
    for (k, l) in text.lines().enumerate() {
        let line = k + 1;
        let body = l.split('#').next().unwrap_or("").trim();
        if body.is_empty() {
            continue;
        }
        let f: Vec<&str> = body.split_whitespace().collect();
        if f.len() != 4 {
            return Err(input(path, format!("line {line}: {} values, expected 4 (x y z r)", f.len())));
        }
        let mut v = [0.0; 4];
        for (i, name) in ["x", "y", "z", "r"].iter().enumerate() {
            v[i] = f[i]
                .parse()
                .map_err(|_| input(path, format!("line {line}: {name} = {:?}: expected a number", f[i])))?;
        }
        let p = Point::new(v[0], v[1], v[2]);
        check_sphere(path, line, p, v[3])?;
        s.pos.push(p);
        s.radius.push(v[3]);
        s.phase.push(if 2.0 * v[3] > phase_split { Phase::Aggregate } else { Phase::Matrix });
    }
    if s.is_empty() {
        return Err(input(path, "no spheres".into()));
    }
    Ok(s)
}

#[derive(Debug, Serialize)]
pub struct Sidecar<'a> {
    pub generator: &'static str,
    pub params: &'a Option<GenerateEntry>,
    pub bond_rule: &'a BondRule,
    pub spheres: usize,
    pub bonds: usize,
    /// Mean number of initial bonds per sphere.
    pub coordination: f64,
    pub phases: BTreeMap<&'static str, usize>,
    pub packing: Option<PackingStatsOut>,
    pub seconds: f64,
}

#[derive(Debug, Serialize)]
pub struct PackingStatsOut {
    pub fill: f64,
    pub aggregate_fraction: f64,
    pub relaxation_sweeps: usize,
    pub max_overlap_over_radius: f64,
}

pub fn coordination(b: &BuiltSpecimen) -> f64 {
    2.0 * b.bonds.len() as f64 / b.specimen.len().max(1) as f64
}

pub fn phase_counts(s: &Specimen) -> BTreeMap<&'static str, usize> {
    let mut m = BTreeMap::new();
    for p in &s.phase {
        *m.entry(p.name()).or_insert(0) += 1;
    }
    m
}

/// Writes specimen.csv, specimen.json, bonds.csv and specimen.txt into `dir`.
pub fn write(b: &BuiltSpecimen, rule: &BondRule, dir: &Path) -> Result<(), DemparError> {
    let s = &b.specimen;
    let mut csv = format!("{CSV_HEADER}\n");
    let mut txt = String::from("#format x_y_z_r\n");
    for i in 0..s.len() {
        let (p, r) = (s.pos[i], s.radius[i]);
        csv.push_str(&format!("{i},{},{},{},{},{}\n", p.x, p.y, p.z, r, s.phase[i].name()));
        txt.push_str(&format!("{} {} {} {}\n", p.x, p.y, p.z, r));
    }
    let mut bonds = String::from("id1,id2\n");
    for (a, c) in &b.bonds {
        bonds.push_str(&format!("{a},{c}\n"));
    }
    let side = Sidecar {
        generator: concat!("dempar ", env!("CARGO_PKG_VERSION")),
        params: &b.params,
        bond_rule: rule,
        spheres: s.len(),
        bonds: b.bonds.len(),
        coordination: coordination(b),
        phases: phase_counts(s),
        packing: b.stats.as_ref().map(|st| PackingStatsOut {
            fill: st.fill,
            aggregate_fraction: st.aggregate_fraction,
            relaxation_sweeps: st.sweeps,
            max_overlap_over_radius: st.max_overlap_ratio,
        }),
        seconds: b.seconds,
    };
    crate::fsutil::write_atomic(&dir.join("specimen.csv"), csv.as_bytes())?;
    crate::fsutil::write_atomic(&dir.join("bonds.csv"), bonds.as_bytes())?;
    crate::fsutil::write_atomic(&dir.join("specimen.txt"), txt.as_bytes())?;
    crate::fsutil::write_atomic(&dir.join("specimen.json"), serde_json::to_string_pretty(&side).unwrap().as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_tmp(name: &str, text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join(name);
        std::fs::write(&p, text).unwrap();
        (d, p)
    }

    #[test]
    fn csv_and_yade_text_round_trip_exactly() {
        let entry = GenerateEntry {
            shape: ShapeEntry::Prism { width: 0.02, height: 0.02, depth: None },
            d_min: 0.001,
            d_max: 0.004,
            d_split: 0.002,
            q_aggregate: 2.6,
            q_matrix: 3.25,
            aggregate_fraction: 0.75,
            fill: 0.9,
            seed: 4,
            itz: None,
            relax_sweeps: 300,
            remove_overlaps: false,
            relaxation: RelaxationEntry::Legacy,
        };
        let (s, _) = specimen::generate(&to_params(&entry)).unwrap();
        let b = BuiltSpecimen {
            bonds: specimen::bond_pairs(&s, &to_shape(&entry.shape), 1.0, 1.2e-4),
            specimen: s,
            is_2d: true,
            shape: None,
            stats: None,
            params: Some(entry),
            contact_radii: None,
            seconds: 0.0,
        };
        let d = tempfile::tempdir().unwrap();
        write(&b, &BondRule::default(), d.path()).unwrap();
        let back = read_csv(&d.path().join("specimen.csv")).unwrap();
        assert_eq!(back, b.specimen);
        let t = read_yade_text(&d.path().join("specimen.txt"), 0.002).unwrap();
        assert_eq!(t.pos, b.specimen.pos);
        assert_eq!(t.radius, b.specimen.radius);
        assert_eq!(t.phase, b.specimen.phase);
    }

    #[test]
    fn malformed_sphere_files_name_the_line() {
        let (_d, p) = write_tmp("s.txt", "# comment\n0.01 0.01 0 0.001\n0.02 0.01 zero 0.001\n");
        let e = read_yade_text(&p, 0.002).unwrap_err().to_string();
        assert!(e.contains("s.txt: line 3: z = \"zero\": expected a number"), "{e}");
        let (_d, p) = write_tmp("s.txt", "0.01 0.01 0 -0.001\n");
        assert!(read_yade_text(&p, 0.002).unwrap_err().to_string().contains("line 1: radius = -0.001"));
        let (_d, p) = write_tmp("s.txt", "0.01 0.01 0\n");
        assert!(read_yade_text(&p, 0.002).unwrap_err().to_string().contains("line 1: 3 values, expected 4"));
        let (_d, p) = write_tmp("s.csv", "id,x,y,z,radius,phase\n0,0.01,0.01,0,0.001,cement\n");
        assert!(read_csv(&p).unwrap_err().to_string().contains("line 2: phase = \"cement\""));
        let (_d, p) = write_tmp("s.csv", "id,x,y,z,radius,phase\n0,0.01,NaN,0,0.001,matrix\n");
        assert!(read_csv(&p).unwrap_err().to_string().contains("line 2: position"));
        let (_d, p) = write_tmp("s.csv", "x,y\n");
        assert!(read_csv(&p).unwrap_err().to_string().contains("line 1: header"));
    }
}
