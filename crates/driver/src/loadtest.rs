//! A uniaxial loading test in our engine: the same stages, records, stop criteria and files as
//! `yade-scripts/loading.py.tmpl`, each quantity measured with the same formula in the same
//! summation order, so that the two engines' curves can be compared number for number.
//!
//! Then, for either engine's output, `summarize` reads `curve.csv` and writes `summary.json`
//! (peak stress, strain at peak, initial modulus) with one piece of code.

use crate::case::{self, ResolvedCase, ResolvedLoading};
use crate::error::DemparError;
use crate::fsutil::write_atomic;
use dempar_engine::{Simulation, Vec3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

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
    /// "post_peak", "max_strain" or "max_steps".
    pub stop_reason: String,
    pub complete: bool,
}

impl LoadMeta {
    /// Our engine's meta.json for a run that has reached `sim`.
    fn ours(sim: &Simulation, bonds_initial: usize, wall_s: f64, stop_reason: String, complete: bool) -> Self {
        LoadMeta {
            engine: "rust".into(),
            engine_version: format!("dempar-engine {}", crate::run::ENGINE_VERSION),
            threads: 1,
            dt: sim.settings.dt,
            spheres: sim.bodies.len(),
            bonds_initial,
            steps: sim.iter(),
            wall_s,
            stop_reason,
            complete,
        }
    }
}

struct Probe<'a> {
    lt: &'a ResolvedLoading,
    sign: f64,
    y0_top: f64,
    y0_bottom: f64,
    free: Vec<usize>,
    /// Bodies not in a boundary layer: the kinetic energy is theirs (the layers' motion is
    /// prescribed).
    specimen: Vec<usize>,
    gravity: Vec3,
}

impl Probe<'_> {
    /// One curve row, in the order of CURVE_HEADER (integers as f64).
    fn measure(&self, sim: &Simulation, bonds_initial: usize) -> [f64; 11] {
        let b = &sim.bodies;
        let mut s = 0.0;
        for &i in &self.lt.top {
            s += b.force[i].y;
        }
        let mut sb = 0.0;
        for &i in &self.lt.bottom {
            sb += b.force[i].y;
        }
        let dy_top = b.pos[self.lt.top[0]].y - self.y0_top;
        let dy_bottom = b.pos[self.lt.bottom[0]].y - self.y0_bottom;
        let strain = -self.sign * (dy_top - dy_bottom) / self.lt.height;
        let mut ke = 0.0;
        for &i in &self.specimen {
            ke += 0.5 * b.mass[i] * b.vel[i].squared_norm() + 0.5 * b.inertia[i] * b.ang_vel[i].squared_norm();
        }
        let ix = &sim.interactions;
        let (mut elastic, mut real, mut intact, mut fsum) = (0.0, 0usize, 0usize, 0.0);
        for k in 0..ix.len() {
            if !ix.real[k] {
                continue;
            }
            real += 1;
            if !ix.cohesion_broken[k] {
                intact += 1;
            }
            elastic += 0.5 * ix.normal_force[k].squared_norm() / ix.kn[k];
            if ix.ks[k] > 0.0 {
                elastic += 0.5 * ix.shear_force[k].squared_norm() / ix.ks[k];
            }
            fsum += (ix.normal_force[k] + ix.shear_force[k]).norm();
        }
        let mut usum = 0.0;
        for &i in &self.free {
            usum += (b.force[i] + b.mass[i] * self.gravity).norm();
        }
        let mut unbalanced = 0.0;
        if real > 0 && !self.free.is_empty() && fsum > 0.0 {
            unbalanced = (usum / self.free.len() as f64) / (fsum / real as f64);
        }
        [
            sim.iter() as f64,
            sim.iter() as f64 * sim.settings.dt,
            strain,
            self.sign * s / self.lt.area,
            -self.sign * sb / self.lt.area,
            2.0 * real as f64 / b.len() as f64,
            intact as f64,
            (bonds_initial as i64 - intact as i64) as f64,
            ke,
            elastic,
            unbalanced,
        ]
    }
}

/// Cohesive interactions: (id1, id2) -> (contact point, normal).
fn bond_state(sim: &Simulation) -> BTreeMap<(u32, u32), (Vec3, Vec3)> {
    let ix = &sim.interactions;
    (0..ix.len())
        .filter(|&k| ix.is_bond(k))
        .map(|k| ((ix.id1[k], ix.id2[k]), (ix.contact_point[k], ix.normal[k])))
        .collect()
}

#[derive(Clone)]
struct Snapshot {
    pos: Vec<Vec3>,
    contacts: Vec<(u32, u32, Vec3, f64, bool)>,
}

fn snapshot(sim: &Simulation) -> Snapshot {
    let ix = &sim.interactions;
    Snapshot {
        pos: sim.bodies.pos.clone(),
        contacts: (0..ix.len())
            .filter(|&k| ix.real[k])
            .map(|k| {
                (
                    ix.id1[k],
                    ix.id2[k],
                    ix.contact_point[k],
                    ix.normal_force[k].dot(ix.normal[k]),
                    !ix.cohesion_broken[k],
                )
            })
            .collect(),
    }
}

fn write_snapshot(dir: &Path, label: &str, s: &Snapshot, start: &[Vec3], radius: &[f64]) -> Result<(), DemparError> {
    let d = dir.join("snapshots").join(label);
    crate::fsutil::create_dir_all(&d)?;
    let mut b = String::from("id,x,y,z,radius,dx,dy,dz\n");
    for (i, p) in s.pos.iter().enumerate() {
        let u = *p - start[i];
        let _ = writeln!(b, "{i},{:e},{:e},{:e},{:e},{:e},{:e},{:e}", p.x, p.y, p.z, radius[i], u.x, u.y, u.z);
    }
    write_atomic(&d.join("bodies.csv"), b.as_bytes())?;
    let mut c = String::from("id1,id2,cpx,cpy,cpz,fn,cohesive\n");
    for (a, bb, cp, f, coh) in &s.contacts {
        let _ = writeln!(c, "{a},{bb},{:e},{:e},{:e},{:e},{}", cp.x, cp.y, cp.z, f, *coh as u8);
    }
    write_atomic(&d.join("contacts.csv"), c.as_bytes())
}

fn row(v: &[f64; 11]) -> String {
    let mut s = String::new();
    for (k, x) in v.iter().enumerate() {
        if k > 0 {
            s.push(',');
        }
        // step, bonds_intact and bonds_broken are integers
        if k == 0 || k == 6 || k == 7 {
            let _ = write!(s, "{}", *x as i64);
        } else {
            let _ = write!(s, "{x:e}");
        }
    }
    s.push('\n');
    s
}

/// Runs the loading test of `case` in our engine, writing its files into `dir`.
pub fn run_rust(case: &ResolvedCase, dir: &Path, quiet: bool) -> Result<LoadMeta, DemparError> {
    let lt = case.loading.as_ref().ok_or_else(|| DemparError::Input(format!("{}: no `loading` section", case.name)))?;
    let mut sim = case::build_simulation(case);
    // A loading run records no orientation, and without the moment law nothing else reads them.
    sim.settings.integrate_orientations = false;
    let probe = Probe {
        lt,
        sign: if lt.test == "compression" { 1.0 } else { -1.0 },
        y0_top: sim.bodies.pos[lt.top[0]].y,
        y0_bottom: sim.bodies.pos[lt.bottom[0]].y,
        free: (0..sim.bodies.len()).filter(|&i| !sim.bodies.blocked[i].is_all()).collect(),
        specimen: (0..sim.bodies.len()).filter(|i| !lt.top.contains(i) && !lt.bottom.contains(i)).collect(),
        gravity: Vec3::from_array(case.gravity),
    };
    let start_pos = sim.bodies.pos.clone();
    let mut curve = format!("{CURVE_HEADER}\n");
    let mut events = format!("{EVENTS_HEADER}\n");
    let (mut bonds_initial, mut previous) = (0, BTreeMap::new());
    let (mut peak, mut peak_strain) = (0.0, 0.0);
    let (mut snap_start, mut snap_peak) = (None, None);
    let mut stop_reason = "max_steps";
    let t0 = Instant::now();
    let mut last_progress = t0;
    for k in 0..case.steps {
        sim.step();
        if k == 0 {
            case::finish_bonding_step(case, &mut sim)?;
            previous = bond_state(&sim);
            bonds_initial = previous.len();
            let s = snapshot(&sim);
            snap_start = Some(s.clone());
            snap_peak = Some(s);
        } else if sim.iter() % lt.record_interval != 0 && k + 1 != case.steps {
            continue;
        }
        if let Some(blow) = dempar_engine::stability::check_blow_up(&sim) {
            // Keep what was recorded, marked incomplete, and stop with the place it broke.
            write_atomic(&dir.join("curve.csv"), curve.as_bytes())?;
            write_atomic(&dir.join("events.csv"), events.as_bytes())?;
            let meta =
                LoadMeta::ours(&sim, bonds_initial, t0.elapsed().as_secs_f64(), format!("unstable: {blow}"), false);
            write_atomic(&dir.join("meta.json"), serde_json::to_string_pretty(&meta).unwrap().as_bytes())?;
            return Err(DemparError::Unstable(format!(
                "{}: our engine went {blow}; the results so far are in {} (marked incomplete)",
                case.name,
                dir.display()
            )));
        }
        let v = probe.measure(&sim, bonds_initial);
        curve.push_str(&row(&v));
        let now = bond_state(&sim);
        for (pair, (cp0, n0)) in &previous {
            if now.contains_key(pair) {
                continue;
            }
            let slot = sim.interactions.find(pair.0, pair.1).filter(|&k| sim.interactions.real[k]);
            let (mode, cp, n) = match slot {
                Some(k) => ("shear", sim.interactions.contact_point[k], sim.interactions.normal[k]),
                None => ("tension", *cp0, *n0),
            };
            let _ = writeln!(
                events,
                "{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{mode}",
                sim.iter(),
                pair.0,
                pair.1,
                cp.x,
                cp.y,
                cp.z,
                n.x,
                n.y,
                n.z
            );
        }
        previous = now;
        let (strain, stress) = (v[2], v[3]);
        if stress > peak {
            peak = stress;
            peak_strain = strain;
            snap_peak = Some(snapshot(&sim));
        }
        if !quiet && last_progress.elapsed().as_secs_f64() > 2.0 {
            last_progress = Instant::now();
            let el = t0.elapsed().as_secs_f64();
            let eta = if strain > 0.0 { el * (lt.max_strain / strain - 1.0).max(0.0) } else { f64::NAN };
            eprintln!(
                "progress: step {} strain {strain:.4e} stress {stress:.4e} Pa elapsed {el:.0} s remaining <= {eta:.0} s",
                sim.iter()
            );
        }
        // Past the peak: some bonds broken (so not a start-up oscillation) and the stress fallen.
        if peak > 0.0 && v[7] > 0.0 && strain > peak_strain && stress < lt.post_peak_fraction * peak {
            stop_reason = "post_peak";
            break;
        }
        if strain >= lt.max_strain {
            stop_reason = "max_strain";
            break;
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    write_atomic(&dir.join("curve.csv"), curve.as_bytes())?;
    write_atomic(&dir.join("events.csv"), events.as_bytes())?;
    let radius = &sim.bodies.radius;
    if let (Some(s), Some(p)) = (&snap_start, &snap_peak) {
        write_snapshot(dir, "start", s, &start_pos, radius)?;
        write_snapshot(dir, "peak", p, &start_pos, radius)?;
    }
    write_snapshot(dir, "post-peak", &snapshot(&sim), &start_pos, radius)?;
    let meta = LoadMeta::ours(&sim, bonds_initial, wall, stop_reason.into(), true);
    write_atomic(&dir.join("meta.json"), serde_json::to_string_pretty(&meta).unwrap().as_bytes())?;
    Ok(meta)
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
    let meta_path = dir.join("meta.json");
    let meta: LoadMeta = serde_json::from_str(&std::fs::read_to_string(&meta_path).map_err(|e| {
        DemparError::Engine(format!("{}: missing or unreadable ({e}): the run did not finish", meta_path.display()))
    })?)
    .map_err(|e| DemparError::Engine(format!("{}: malformed: {e}", meta_path.display())))?;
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

/// curve.csv rows as numbers, header checked.
pub fn read_curve(path: &Path) -> Result<Vec<[f64; 11]>, DemparError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| DemparError::Engine(format!("{}: cannot read: {e}", path.display())))?;
    let mut lines = text.lines();
    let header = lines.next().unwrap_or("");
    if header != CURVE_HEADER {
        return Err(DemparError::Engine(format!(
            "{}: line 1: header {header:?}, expected {CURVE_HEADER:?}",
            path.display()
        )));
    }
    let mut rows = Vec::new();
    for (k, l) in lines.enumerate() {
        let mut r = [0.0; 11];
        let f: Vec<&str> = l.split(',').collect();
        if f.len() != 11 {
            return Err(DemparError::Engine(format!(
                "{}: line {}: {} columns, expected 11",
                path.display(),
                k + 2,
                f.len()
            )));
        }
        for (i, x) in f.iter().enumerate() {
            r[i] = x.parse().map_err(|_| {
                DemparError::Engine(format!(
                    "{}: line {}: column {} = {x:?}: expected a number",
                    path.display(),
                    k + 2,
                    i + 1
                ))
            })?;
        }
        rows.push(r);
    }
    Ok(rows)
}
