//! Our engine's side of a hard case: the run with the blow-up checks at every record, and its
//! energy balance (see the parent module for the definitions).

use super::{EngineOutcome, HardStatus, ENERGY_HEADER, KINETIC_GROWTH_LIMIT, RESULT_FILE};
use crate::case::{build, ResolvedCase};
use crate::error::DemparError;
use crate::fsutil::write_atomic;
use dempar_engine::{Simulation, Vec3};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

fn record_interval(case: &ResolvedCase) -> u64 {
    case.loading.as_ref().map(|l| l.record_interval).unwrap_or(case.output_interval).max(1)
}

/// The energy bookkeeping, the same in both engines (the YADE template mirrors it).
#[derive(Default)]
struct Balance {
    e0: Option<f64>,
    scale: f64,
    max_b: f64,
    min_b: f64,
    gravity_max: f64,
    work_max: f64,
    /// The largest work done, and gravitational energy released, up to x(n+1).
    work_ahead_max: f64,
    gravity_ahead_max: f64,
}

impl Balance {
    /// Takes one record at x(n), with the work done up to x(n) and up to x(n+1); returns the
    /// imbalance B(n) and the energy budget for the growth check (which also counts the work and
    /// the gravitational energy of the half step the kinetic energy is measured at).
    fn record(&mut self, e: &Energies, work: f64, work_ahead: f64) -> (f64, f64) {
        let total = e.kinetic + e.elastic + e.gravity;
        let e0 = *self.e0.get_or_insert(total);
        self.work_max = self.work_max.max(work.abs());
        self.gravity_max = self.gravity_max.max(e.gravity.abs());
        self.scale = e0.abs().max(self.work_max).max(self.gravity_max);
        let b = total - e0 - work;
        self.max_b = self.max_b.max(b);
        self.min_b = self.min_b.min(b);
        self.work_ahead_max = self.work_ahead_max.max(work_ahead.abs()).max(self.work_max);
        self.gravity_ahead_max = self.gravity_ahead_max.max(e.gravity_ahead.abs()).max(self.gravity_max);
        (b, e0.abs() + self.work_ahead_max + self.gravity_ahead_max)
    }
    fn errors(&self) -> (f64, f64) {
        if self.scale > 0.0 {
            (self.max_b.max(0.0) / self.scale, (-self.min_b).max(0.0) / self.scale)
        } else {
            (0.0, 0.0)
        }
    }
}

struct Energies {
    /// Synchronous: 1/2 m v(n-1/2).v(n+1/2).
    kinetic: f64,
    /// From the half-step velocities, 1/2 m v(n+1/2)^2: positive, for the growth check.
    kinetic_half: f64,
    elastic: f64,
    gravity: f64,
    /// The gravitational potential at x(n+1).
    gravity_ahead: f64,
}

fn energies(sim: &Simulation, vel0: &[Vec3], ang0: &[Vec3], x0: &[Vec3], always_moment: bool) -> Energies {
    let b = sim.bodies();
    let (mut kinetic, mut half, mut gravity, mut ahead) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..b.len() {
        let (v, w) = (b.vel[i], b.ang_vel[i]);
        for c in 0..3 {
            if !b.blocked[i].translation(c) {
                kinetic += 0.5 * b.mass[i] * vel0[i].get(c) * v.get(c);
                half += 0.5 * b.mass[i] * v.get(c) * v.get(c);
                let xn = b.pos[i].get(c) - v.get(c) * sim.settings.dt;
                gravity -= b.mass[i] * sim.settings.gravity.get(c) * (xn - x0[i].get(c));
                ahead -= b.mass[i] * sim.settings.gravity.get(c) * (b.pos[i].get(c) - x0[i].get(c));
            }
            if !b.blocked[i].rotation(c) {
                kinetic += 0.5 * b.inertia[i] * ang0[i].get(c) * w.get(c);
                half += 0.5 * b.inertia[i] * w.get(c) * w.get(c);
            }
        }
    }
    let ix = sim.interactions();
    let mut elastic = 0.0;
    for k in 0..ix.len() {
        if !ix.real[k] {
            continue;
        }
        elastic += 0.5 * ix.normal_force[k].squared_norm() / ix.kn[k];
        if ix.ks[k] > 0.0 {
            elastic += 0.5 * ix.shear_force[k].squared_norm() / ix.ks[k];
        }
        if ix.moment_rotation_law[k] && (!ix.cohesion_broken[k] || always_moment) {
            if ix.kr[k] > 0.0 {
                elastic += 0.5 * ix.moment_bending[k].squared_norm() / ix.kr[k];
            }
            if ix.ktw[k] > 0.0 {
                elastic += 0.5 * ix.moment_twist[k].squared_norm() / ix.ktw[k];
            }
        }
    }
    Energies { kinetic, kinetic_half: half, elastic, gravity, gravity_ahead: ahead }
}

/// The signs of a blown-up scheme (`dempar_engine::stability::check_blow_up`), as a message.
pub fn blow_up(sim: &Simulation) -> Option<String> {
    dempar_engine::stability::check_blow_up(sim).map(|b| b.to_string())
}

/// Runs a hard case in our engine, writing `energy.csv` and `hard-result.json` into `dir`.
pub fn run_rust(case: &ResolvedCase, dir: &Path) -> Result<EngineOutcome, DemparError> {
    let mut sim = build::build(case);
    let interval = record_interval(case);
    let b = sim.bodies();
    // Degrees of freedom moved by a prescribed velocity: their work is the machine's.
    let driven: Vec<(usize, usize, f64)> = (0..b.len())
        .flat_map(|i| (0..3).map(move |c| (i, c)))
        .filter(|&(i, c)| b.blocked[i].translation(c) && b.vel[i].get(c) != 0.0)
        .map(|(i, c)| (i, c, b.vel[i].get(c)))
        .collect();
    let x0 = b.pos.clone();
    let mut work = 0.0;
    let mut bal = Balance::default();
    let mut csv = format!("{ENERGY_HEADER}\n");
    let mut unstable: Option<String> = None;
    let t0 = Instant::now();
    for k in 0..case.steps {
        if k % 256 == 0 {
            crate::interrupt::check("our engine ran the hard case")?;
        }
        let record = k == 0 || (k + 1) % interval == 0 || k + 1 == case.steps;
        let before = if record { Some((sim.bodies().vel.clone(), sim.bodies().ang_vel.clone())) } else { None };
        if k == 0 {
            build::bonding_step(case, &mut sim)?;
        } else {
            sim.step();
        }
        // The work done in this step (x(n) to x(n+1)); the record at x(n) precedes it.
        let bd = sim.bodies();
        let mut w_step = 0.0;
        for &(i, c, v) in &driven {
            w_step -= bd.force[i].get(c) * v * sim.settings.dt;
        }
        for l in sim.loads() {
            for c in 0..3 {
                if !bd.blocked[l.body].translation(c) {
                    w_step += l.force.get(c) * bd.vel[l.body].get(c) * sim.settings.dt;
                }
            }
        }
        if let Some((v0, w0)) = before {
            if let Some(blow) = blow_up(&sim) {
                unstable = Some(blow);
                break;
            }
            let e = energies(&sim, &v0, &w0, &x0, case.law.always_use_moment_law);
            let (bal_n, budget) = bal.record(&e, work, work + w_step);
            let _ = writeln!(csv, "{},{:e},{:e},{:e},{work:e},{bal_n:e}", sim.iter(), e.kinetic, e.elastic, e.gravity);
            if e.kinetic_half > KINETIC_GROWTH_LIMIT * budget {
                unstable = Some(format!(
                    "unstable at step {}: kinetic energy {:e} J grew without load past {KINETIC_GROWTH_LIMIT} x the {budget:e} J put in",
                    sim.iter(), e.kinetic_half
                ));
                break;
            }
        }
        work += w_step;
    }
    let wall = t0.elapsed().as_secs_f64();
    let outcome = finish(unstable, &bal, wall, sim.iter(), sim.settings.dt);
    write_atomic(&dir.join("energy.csv"), csv.as_bytes())?;
    write_atomic(&dir.join(RESULT_FILE), serde_json::to_string_pretty(&outcome).unwrap().as_bytes())?;
    Ok(outcome)
}

fn finish(unstable: Option<String>, bal: &Balance, wall: f64, steps: u64, dt: f64) -> EngineOutcome {
    match unstable {
        Some(detail) => {
            let step = detail.strip_prefix("unstable at step ").and_then(|s| s.split(':').next()?.parse().ok());
            EngineOutcome {
                status: HardStatus::Unstable,
                detail,
                energy_balance_error: None,
                energy_lost: None,
                wall_s: wall,
                steps,
                dt,
                unstable_step: step,
            }
        }
        None => {
            let (created, lost) = bal.errors();
            EngineOutcome {
                status: HardStatus::Stable,
                detail: format!("{steps} steps, no blow-up"),
                energy_balance_error: Some(created),
                energy_lost: Some(lost),
                wall_s: wall,
                steps,
                dt,
                unstable_step: None,
            }
        }
    }
}
