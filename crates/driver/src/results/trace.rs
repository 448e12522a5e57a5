//! The per-step trace both engines write (`bodies.csv`, `interactions.csv`, `meta.json`), and
//! the one parser that reads either. Floats are written so they read back to the same double:
//! `{:e}` of f64 here, `repr()` in the YADE script.

use crate::error::DemparError;
use dempar_engine::Simulation;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

pub const BODY_HEADER: &str = "step,id,x,y,z,vx,vy,vz,wx,wy,wz,qw,qx,qy,qz,fx,fy,fz,tx,ty,tz";
pub const IX_HEADER: &str =
    "step,id1,id2,un,nx,ny,nz,cpx,cpy,cpz,fnx,fny,fnz,fsx,fsy,fsz,cohesive,unp,mtx,mty,mtz,mbx,mby,mbz";

/// Column names of the 19 floats of a body row, after `step,id`.
pub const BODY_FIELDS: [&str; 19] =
    ["x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "qw", "qx", "qy", "qz", "fx", "fy", "fz", "tx", "ty", "tz"];
/// Column names of the 20 floats of an interaction row, after `step,id1,id2` (`cohesive` apart).
pub const IX_FIELDS: [&str; 20] = [
    "un", "nx", "ny", "nz", "cpx", "cpy", "cpz", "fnx", "fny", "fnz", "fsx", "fsy", "fsz", "unp", "mtx", "mty", "mtz",
    "mbx", "mby", "mbz",
];

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Meta {
    pub engine: String,
    pub engine_version: String,
    pub threads: u32,
    pub dt: f64,
    pub mass: Vec<f64>,
    pub inertia: Vec<f64>,
    pub steps: u64,
    /// Seconds spent stepping (not start-up, not scene building).
    pub wall_s: f64,
    pub complete: bool,
    /// Why an incomplete run stopped (a blow-up: where, and what).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detail: Option<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct BodyRow {
    pub id: u32,
    pub v: [f64; 19],
}

#[derive(Debug, Clone, PartialEq)]
pub struct IxRow {
    pub id1: u32,
    pub id2: u32,
    pub cohesive: bool,
    pub v: [f64; 20],
}

#[derive(Debug, Clone, Default)]
pub struct StepRecord {
    pub step: u64,
    pub bodies: Vec<BodyRow>,
    pub interactions: Vec<IxRow>,
}

#[derive(Debug, Clone)]
pub struct Trace {
    pub meta: Meta,
    pub steps: Vec<StepRecord>,
}

pub struct TraceWriter {
    bodies: BufWriter<File>,
    interactions: BufWriter<File>,
    dir: PathBuf,
}

fn out_err(path: &Path, e: std::io::Error) -> DemparError {
    DemparError::Output(format!("{}: cannot write: {e}", path.display()))
}

impl TraceWriter {
    pub fn create(dir: &Path) -> Result<Self, DemparError> {
        let open = |name: &str, header: &str| -> Result<BufWriter<File>, DemparError> {
            let p = dir.join(name);
            let mut w = BufWriter::new(File::create(&p).map_err(|e| out_err(&p, e))?);
            writeln!(w, "{header}").map_err(|e| out_err(&p, e))?;
            Ok(w)
        };
        Ok(TraceWriter {
            bodies: open("bodies.csv", BODY_HEADER)?,
            interactions: open("interactions.csv", IX_HEADER)?,
            dir: dir.to_path_buf(),
        })
    }

    /// Appends the state after `sim.iter()` steps.
    pub fn record(&mut self, sim: &Simulation) -> Result<(), DemparError> {
        let b = sim.bodies();
        let step = sim.iter();
        let mut line = String::with_capacity(512);
        for i in 0..b.len() {
            let (p, v, w, q, f, t) = (b.pos[i], b.vel[i], b.ang_vel[i], b.ori[i], b.force[i], b.torque[i]);
            let vals = [p.x, p.y, p.z, v.x, v.y, v.z, w.x, w.y, w.z, q.w, q.x, q.y, q.z, f.x, f.y, f.z, t.x, t.y, t.z];
            line.clear();
            push_row(&mut line, &[step, i as u64], &vals);
            self.bodies.write_all(line.as_bytes()).map_err(|e| out_err(&self.dir.join("bodies.csv"), e))?;
        }
        let ix = sim.interactions();
        for k in 0..ix.len() {
            if !ix.real[k] {
                continue;
            }
            let (n, cp, fnv, fs, mt, mb) = (
                ix.normal[k],
                ix.contact_point[k],
                ix.normal_force[k],
                ix.shear_force[k],
                ix.moment_twist[k],
                ix.moment_bending[k],
            );
            line.clear();
            push_row(
                &mut line,
                &[step, ix.id1[k] as u64, ix.id2[k] as u64],
                &[ix.un[k], n.x, n.y, n.z, cp.x, cp.y, cp.z, fnv.x, fnv.y, fnv.z, fs.x, fs.y, fs.z],
            );
            line.pop();
            line.push_str(if ix.cohesion_broken[k] { ",0" } else { ",1" });
            for x in [ix.unp[k], mt.x, mt.y, mt.z, mb.x, mb.y, mb.z] {
                line.push(',');
                line.push_str(&trace_number(x));
            }
            line.push('\n');
            self.interactions.write_all(line.as_bytes()).map_err(|e| out_err(&self.dir.join("interactions.csv"), e))?;
        }
        Ok(())
    }

    pub fn finish(mut self, meta: &Meta) -> Result<(), DemparError> {
        self.bodies.flush().map_err(|e| out_err(&self.dir.join("bodies.csv"), e))?;
        self.interactions.flush().map_err(|e| out_err(&self.dir.join("interactions.csv"), e))?;
        crate::fsutil::write_atomic(&self.dir.join("meta.json"), serde_json::to_string_pretty(meta).unwrap().as_bytes())
    }
}

/// A traced number as YADE's script writes it (Python's repr), zeros without their sign: the
/// planar kernel computes no out-of-plane components (zeros of either sign in YADE, equal as
/// IEEE numbers), so the two engines' files diff as text.
fn trace_number(x: f64) -> String {
    super::float::repr(x + 0.0)
}

fn push_row(line: &mut String, ints: &[u64], floats: &[f64]) {
    use std::fmt::Write as _;
    for (k, i) in ints.iter().enumerate() {
        if k > 0 {
            line.push(',');
        }
        let _ = write!(line, "{i}");
    }
    for &x in floats {
        line.push(',');
        line.push_str(&trace_number(x));
    }
    line.push('\n');
}

fn parse_err(path: &Path, line: u64, what: &str) -> DemparError {
    DemparError::Engine(format!("{}: line {line}: {what}", path.display()))
}

fn reader(path: &Path, header: &str) -> Result<csv::Reader<File>, DemparError> {
    let f = File::open(path).map_err(|e| DemparError::Engine(format!("{}: cannot read trace: {e}", path.display())))?;
    let mut r = csv::ReaderBuilder::new().has_headers(true).from_reader(f);
    let got = r.headers().map_err(|e| parse_err(path, 1, &e.to_string()))?.iter().collect::<Vec<_>>().join(",");
    if got != header {
        return Err(parse_err(path, 1, &format!("header is {got:?}, expected {header:?}")));
    }
    Ok(r)
}

fn num<T: std::str::FromStr + Finite>(path: &Path, line: u64, col: &str, s: &str) -> Result<T, DemparError> {
    match s.parse::<T>() {
        Ok(v) if v.finite() => Ok(v),
        // Neither engine records a non-finite number (a blow-up stops the run first).
        Ok(_) => Err(parse_err(path, line, &format!("column {col} = {s:?}: not a finite number"))),
        Err(_) => Err(parse_err(path, line, &format!("column {col} = {s:?}: expected a number"))),
    }
}

/// Whether a parsed number is finite (integers always are).
trait Finite {
    fn finite(&self) -> bool;
}

impl Finite for f64 {
    fn finite(&self) -> bool {
        self.is_finite()
    }
}

impl Finite for u64 {
    fn finite(&self) -> bool {
        true
    }
}

impl Finite for u32 {
    fn finite(&self) -> bool {
        true
    }
}

impl Trace {
    /// Reads a trace directory written by either engine.
    pub fn read(dir: &Path) -> Result<Trace, DemparError> {
        let meta_path = dir.join("meta.json");
        let meta_text = std::fs::read_to_string(&meta_path).map_err(|e| {
            DemparError::Engine(format!("{}: missing or unreadable ({e}): the run did not finish", meta_path.display()))
        })?;
        let meta: Meta = serde_json::from_str(&meta_text)
            .map_err(|e| DemparError::Engine(format!("{}: malformed: {e}", meta_path.display())))?;
        let mut steps: Vec<StepRecord> = Vec::new();
        fn slot(steps: &mut Vec<StepRecord>, step: u64) -> &mut StepRecord {
            if steps.last().map(|s| s.step) != Some(step) {
                steps.push(StepRecord { step, ..Default::default() });
            }
            steps.last_mut().unwrap()
        }
        let bp = dir.join("bodies.csv");
        for (n, rec) in reader(&bp, BODY_HEADER)?.records().enumerate() {
            let line = n as u64 + 2;
            let rec = rec.map_err(|e| parse_err(&bp, line, &e.to_string()))?;
            if rec.len() != 21 {
                return Err(parse_err(&bp, line, &format!("{} columns, expected 21", rec.len())));
            }
            let step: u64 = num(&bp, line, "step", &rec[0])?;
            let id: u32 = num(&bp, line, "id", &rec[1])?;
            let mut v = [0.0; 19];
            for (k, x) in v.iter_mut().enumerate() {
                *x = num(&bp, line, BODY_FIELDS[k], &rec[k + 2])?;
            }
            slot(&mut steps, step).bodies.push(BodyRow { id, v });
        }
        let ip = dir.join("interactions.csv");
        let mut k_step = 0;
        for (n, rec) in reader(&ip, IX_HEADER)?.records().enumerate() {
            let line = n as u64 + 2;
            let rec = rec.map_err(|e| parse_err(&ip, line, &e.to_string()))?;
            if rec.len() != 24 {
                return Err(parse_err(&ip, line, &format!("{} columns, expected 24", rec.len())));
            }
            let step: u64 = num(&ip, line, "step", &rec[0])?;
            while k_step < steps.len() && steps[k_step].step < step {
                k_step += 1;
            }
            if k_step >= steps.len() || steps[k_step].step != step {
                return Err(parse_err(&ip, line, &format!("step {step} has no rows in bodies.csv")));
            }
            let id1: u32 = num(&ip, line, "id1", &rec[1])?;
            let id2: u32 = num(&ip, line, "id2", &rec[2])?;
            let mut v = [0.0; 20];
            for k in 0..13 {
                v[k] = num(&ip, line, IX_FIELDS[k], &rec[k + 3])?;
            }
            let cohesive = match &rec[16] {
                "1" => true,
                "0" => false,
                other => return Err(parse_err(&ip, line, &format!("column cohesive = {other:?}: expected 0 or 1"))),
            };
            for k in 13..20 {
                v[k] = num(&ip, line, IX_FIELDS[k], &rec[k + 4])?;
            }
            steps[k_step].interactions.push(IxRow { id1, id2, cohesive, v });
        }
        Ok(Trace { meta, steps })
    }
}

/// The first recorded step at which a pair that was a bond at the previous record is no longer
/// one (erased, or cohesion lost). `None` if no bond ever breaks.
pub fn first_break_step(t: &Trace) -> Option<u64> {
    let mut prev: Vec<(u32, u32)> = Vec::new();
    for (k, s) in t.steps.iter().enumerate() {
        let now: Vec<(u32, u32)> = s.interactions.iter().filter(|r| r.cohesive).map(|r| (r.id1, r.id2)).collect();
        if k > 0 && prev.iter().any(|p| !now.contains(p)) {
            return Some(s.step);
        }
        prev = now;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use dempar_engine::{BlockedDofs, CohFrictMaterial, SphereSpec, Vec3};

    #[test]
    fn written_floats_read_back_exactly() {
        let m = CohFrictMaterial { normal_cohesion: 1e6, shear_cohesion: 1e6, ..Default::default() };
        let s = |x: f64, v: f64| SphereSpec {
            pos: Vec3::new(x, 1e-300, -0.1),
            radius: 0.01,
            material: 0,
            blocked: BlockedDofs::NONE,
            vel: Vec3::new(v, 1.0 / 3.0, f64::MIN_POSITIVE),
            ang_vel: Vec3::new(0.1, -2.5e-17, 3.0),
            mass: None,
        };
        let mut sim = Simulation::new(vec![m], &[s(0.0, 0.0), s(0.0199, 0.7)], Default::default());
        sim.settings.dt = 1e-6;
        sim.set_cohesion_now();
        let dir = tempfile::tempdir().unwrap();
        let mut w = TraceWriter::create(dir.path()).unwrap();
        sim.step();
        w.record(&sim).unwrap();
        let meta = Meta {
            engine: "rust".into(),
            engine_version: "x".into(),
            threads: 1,
            dt: sim.settings.dt,
            mass: sim.bodies().mass.clone(),
            inertia: sim.bodies().inertia.clone(),
            steps: 1,
            wall_s: 0.0,
            complete: true,
            detail: None,
        };
        w.finish(&meta).unwrap();
        let t = Trace::read(dir.path()).unwrap();
        assert_eq!(t.steps.len(), 1);
        let b1 = &t.steps[0].bodies[1];
        assert_eq!(b1.v[0..3], sim.bodies().pos[1].to_array());
        assert_eq!(b1.v[3..6], sim.bodies().vel[1].to_array());
        assert_eq!(
            b1.v[15..19][..],
            [sim.bodies().force[1].z, sim.bodies().torque[1].x, sim.bodies().torque[1].y, sim.bodies().torque[1].z]
        );
        let ix = &t.steps[0].interactions[0];
        assert!(ix.cohesive);
        assert_eq!(ix.v[0], sim.interactions().un[0]);
        assert_eq!(ix.v[10..13], sim.interactions().shear_force[0].to_array());
        assert_eq!(t.meta.mass, sim.bodies().mass);
    }

    #[test]
    fn json_floats_parse_to_the_nearest_double() {
        // Without serde_json's float_roundtrip feature this parses one ulp low (found on a
        // specimen's inertia recorded from YADE's meta.json).
        let text = "1.0861174432530209e-10";
        let v: f64 = serde_json::from_str(text).unwrap();
        assert_eq!(v, text.parse::<f64>().unwrap());
    }

    #[test]
    fn malformed_trace_names_file_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("meta.json"),
            r#"{"engine":"yade","engine_version":"2023.02a","threads":1,"dt":1e-5,"mass":[1],"inertia":[1],"steps":1,"wall_s":0,"complete":true}"#,
        )
        .unwrap();
        let row = "0,0,1,2,3,4,5,6,7,8,9,1,0,0,0,0,0,0,0,0,0";
        std::fs::write(
            dir.path().join("bodies.csv"),
            format!("{BODY_HEADER}\n{row}\n{}\n", row.replace(",7,", ",seven,")),
        )
        .unwrap();
        std::fs::write(dir.path().join("interactions.csv"), format!("{IX_HEADER}\n")).unwrap();
        let e = Trace::read(dir.path()).unwrap_err().to_string();
        assert!(e.contains("bodies.csv: line 3: column wx = \"seven\""), "{e}");
        std::fs::remove_file(dir.path().join("meta.json")).unwrap();
        let e = Trace::read(dir.path()).unwrap_err().to_string();
        assert!(e.contains("meta.json") && e.contains("did not finish"), "{e}");
    }
}
