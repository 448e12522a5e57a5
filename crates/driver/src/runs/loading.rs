//! A uniaxial loading test in our engine: the same stages, records, stop criteria and files as
//! `yade-scripts/loading.py.tmpl` (this kind's YADE template), each quantity measured with the
//! same formula in the same summation order, so that the two engines' curves can be compared
//! number for number.

use super::{Comparison, RunKind, YadeSide};
use crate::case::{build, ResolvedCase, ResolvedLoading};
use crate::compare::verdict::WallTimes;
use crate::error::DemparError;
use crate::fsutil::write_atomic;
use crate::results::loading::{summarize, LoadMeta, StopReason, CURVE_HEADER, EVENTS_HEADER};
use crate::results::references;
use crate::yade::template::py_str;
use crate::yade::Template;
use dempar_engine::{Simulation, Vec3};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Our engine's meta.json for a run that has reached `sim`.
fn our_meta(sim: &Simulation, bonds_initial: usize, wall_s: f64, stop: StopReason, detail: Option<String>) -> LoadMeta {
    LoadMeta {
        engine: "rust".into(),
        engine_version: format!("dempar-engine {}", crate::ENGINE_VERSION),
        threads: sim.threads() as u32,
        dt: sim.settings.dt,
        spheres: sim.bodies.len(),
        bonds_initial,
        steps: sim.iter(),
        wall_s,
        stop_reason: stop,
        complete: detail.is_none(),
        detail,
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

/// A uniaxial loading test, compared by its curve, its breaks and its cracks.
pub struct Loading<'a>(pub &'a ResolvedLoading);

impl RunKind for Loading<'_> {
    fn name(&self) -> &'static str {
        "loading"
    }

    fn template(&self) -> &'static Template {
        &TEMPLATE
    }

    fn run_ours(&self, case: &ResolvedCase, dir: &Path, quiet: bool) -> Result<(), DemparError> {
        run_rust(case, self.0, dir, quiet)?;
        summarize(dir).map(drop)
    }

    fn check_yade(&self, _case: &ResolvedCase, dir: &Path) -> Result<(), DemparError> {
        summarize(dir).map(drop)
    }

    fn compare(&self, case: &ResolvedCase, rust: &Path, yade: YadeSide<'_>) -> Result<Comparison, DemparError> {
        let yade_dir = match yade {
            YadeSide::Live(d) | YadeSide::Recorded(d) => d,
        };
        let v = crate::compare::loading::compare(rust, yade_dir, self.0, &case.compare.tolerances)?;
        Ok(Comparison {
            pass: v.pass,
            failures: v.failures,
            metrics: serde_json::to_value(&v.metrics).unwrap(),
            wall_s: WallTimes { rust: super::wall_s(rust), yade: super::wall_s(yade_dir) },
        })
    }

    fn record(&self, yade_dir: &Path, into: &Path) -> Result<(), DemparError> {
        references::copy_loading_files(yade_dir, into)
    }
}

/// The YADE side of a loading test.
pub const TEMPLATE: Template = Template {
    name: "loading",
    file: "loading.py.tmpl",
    text: include_str!("../../../../yade-scripts/loading.py.tmpl"),
    constants: || vec![("CURVE_HEADER", py_str(CURVE_HEADER)), ("EVENTS_HEADER", py_str(EVENTS_HEADER))],
};

/// Runs the loading test of `case` in our engine, writing its files into `dir`.
pub fn run_rust(case: &ResolvedCase, lt: &ResolvedLoading, dir: &Path, quiet: bool) -> Result<LoadMeta, DemparError> {
    let mut sim = build::build(case);
    // A loading run records no orientation, and without the moment law nothing else reads them.
    sim.settings.integrate_orientations = false;
    let probe = Probe {
        lt,
        sign: lt.test.sign(),
        y0_top: sim.bodies.pos[lt.top[0]].y,
        y0_bottom: sim.bodies.pos[lt.bottom[0]].y,
        free: (0..sim.bodies.len()).filter(|&i| !sim.bodies.blocked[i].is_all()).collect(),
        specimen: (0..sim.bodies.len()).filter(|i| !lt.top.contains(i) && !lt.bottom.contains(i)).collect(),
        gravity: Vec3::from_array(case.gravity),
    };
    let start_pos = sim.bodies.pos.clone();
    let mut curve = format!("{CURVE_HEADER}\n");
    let mut events = format!("{EVENTS_HEADER}\n");
    let t0 = Instant::now();
    build::bonding_step(case, &mut sim)?;
    let mut previous = bond_state(&sim);
    let bonds_initial = previous.len();
    let snap_start = snapshot(&sim);
    let mut snap_peak = snap_start.clone();
    let (mut peak, mut peak_strain) = (0.0, 0.0);
    let mut stop_reason = StopReason::MaxSteps;
    let mut last_progress = t0;
    // The bonding step is recorded, then every record_interval-th step and the last.
    let mut record = true;
    loop {
        if record {
            if let Some(blow) = dempar_engine::stability::check_blow_up(&sim) {
                // Keep what was recorded, marked incomplete, and stop with the place it broke.
                write_atomic(&dir.join("curve.csv"), curve.as_bytes())?;
                write_atomic(&dir.join("events.csv"), events.as_bytes())?;
                let meta = our_meta(
                    &sim,
                    bonds_initial,
                    t0.elapsed().as_secs_f64(),
                    StopReason::Unstable,
                    Some(blow.to_string()),
                );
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
            log_breaks(&sim, &previous, &now, &mut events);
            previous = now;
            let (strain, stress) = (v[2], v[3]);
            if stress > peak {
                peak = stress;
                peak_strain = strain;
                snap_peak = snapshot(&sim);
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
                stop_reason = StopReason::PostPeak;
                break;
            }
            if strain >= lt.max_strain {
                stop_reason = StopReason::MaxStrain;
                break;
            }
        }
        if sim.iter() >= case.steps {
            break;
        }
        sim.step();
        record = sim.iter() % lt.record_interval == 0 || sim.iter() == case.steps;
    }
    let wall = t0.elapsed().as_secs_f64();
    write_atomic(&dir.join("curve.csv"), curve.as_bytes())?;
    write_atomic(&dir.join("events.csv"), events.as_bytes())?;
    let radius = &sim.bodies.radius;
    write_snapshot(dir, "start", &snap_start, &start_pos, radius)?;
    write_snapshot(dir, "peak", &snap_peak, &start_pos, radius)?;
    write_snapshot(dir, "post-peak", &snapshot(&sim), &start_pos, radius)?;
    let meta = our_meta(&sim, bonds_initial, wall, stop_reason, None);
    write_atomic(&dir.join("meta.json"), serde_json::to_string_pretty(&meta).unwrap().as_bytes())?;
    Ok(meta)
}

/// Appends to `events` each bond of `previous` that is not in `now`: in shear if the pair is
/// still in contact (cohesion lost at the Mohr-Coulomb cap), else in tension (erased).
fn log_breaks(
    sim: &Simulation,
    previous: &BTreeMap<(u32, u32), (Vec3, Vec3)>,
    now: &BTreeMap<(u32, u32), (Vec3, Vec3)>,
    events: &mut String,
) {
    for (pair, (cp0, n0)) in previous {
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
}
