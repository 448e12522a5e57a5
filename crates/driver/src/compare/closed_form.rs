//! Closed-form checks: a run against what mechanics says it must do, computed from the case's
//! own parameters (the case file states the formula). Each gives its derived outputs (contact
//! time, largest overlap, restitution, break time, ...), the expected values, and a verdict
//! with the tolerance's reason.

use crate::case::schema::ClosedFormEntry;
use crate::case::ResolvedCase;
use crate::results::trace::Trace;
use dempar_engine::material::{BondPhysics, PairStiffness};
use dempar_engine::BlockedDofs;
use serde::Serialize;
use std::collections::BTreeMap;

/// One figure: what the run gave, what the closed form says, and how far apart they may be.
#[derive(Debug, Clone, Serialize)]
pub struct Figure {
    pub value: f64,
    pub expected: f64,
    pub tolerance: f64,
    pub pass: bool,
}

fn figure(value: f64, expected: f64, tolerance: f64) -> Figure {
    Figure { value, expected, tolerance, pass: (value - expected).abs() <= tolerance }
}

#[derive(Debug, Clone, Serialize)]
pub struct ClosedForm {
    pub check: &'static str,
    pub formula: String,
    pub figures: BTreeMap<&'static str, Figure>,
    pub pass: bool,
}

/// Whether `case` is a scene the check's closed form holds for (else the message for exit 2).
pub fn applies(case: &ResolvedCase) -> Result<(), String> {
    let Some(cf) = &case.compare.closed_form else { return Ok(()) };
    let n = case.spheres.len();
    let need = |ok: bool, what: &str| if ok { Ok(()) } else { Err(what.to_string()) };
    if matches!(cf, ClosedFormEntry::LocalDamping { .. }) {
        need(case.damping > 0.0, "damping above 0 (the closed form is of the damped oscillator)")?;
    } else {
        need(case.damping == 0.0, "damping 0 (the closed forms are undamped)")?;
    }
    need(case.loading.is_none() && case.walls.is_empty() && case.loads.is_empty(), "no loading, walls or loads")?;
    match cf {
        ClosedFormEntry::HeadOnImpact { .. } => {
            need(n == 2 && case.bonds.pairs.is_empty(), "two spheres and no bonds")?;
            need(case.gravity == [0.0; 3], "no gravity")?;
            need(case.output_interval == 1, "output_interval 1 (the contact is timed step by step)")?;
            let (a, b) = (&case.spheres[0], &case.spheres[1]);
            let d = sub(b.pos, a.pos);
            let v = sub(b.velocity, a.velocity);
            need(
                norm(cross(d, v)) <= 1e-12 * norm(d) * norm(v) && dot(d, v) < 0.0,
                "velocities along the line of centres, approaching",
            )
        }
        ClosedFormEntry::FreeFall { .. } => {
            need(n == 1 && case.gravity != [0.0; 3], "one sphere under gravity")?;
            need(case.spheres[0].blocked == BlockedDofs::NONE, "a free sphere")
        }
        ClosedFormEntry::LocalDamping { .. } => {
            need(n == 2 && case.bonds.pairs.len() <= 1 && case.gravity == [0.0; 3], "two spheres, bonded, no gravity")?;
            need(case.output_interval == 1, "output_interval 1 (the extremes are found step by step)")?;
            let (a, b) = (&case.spheres[0], &case.spheres[1]);
            need(a.blocked == BlockedDofs::ALL && a.velocity == [0.0; 3], "sphere 0 fixed (blocked xyzXYZ, at rest)")?;
            let free_x = BlockedDofs::parse("yzXYZ").expect("valid letters");
            need(b.blocked == free_x, "sphere 1 free along x only (blocked yzXYZ)")?;
            let d = sub(b.pos, a.pos);
            need(
                d[1] == 0.0 && d[2] == 0.0 && b.velocity[1] == 0.0 && b.velocity[2] == 0.0,
                "the centres and the velocity along x",
            )?;
            need(
                (norm(d) - a.radius - b.radius).abs() <= 1e-12 * norm(d),
                "the spheres touching (a stress-free bond at zero overlap)",
            )
        }
        ClosedFormEntry::BondedTensileBreak { .. } => {
            // (A bond found by the detection factor is made at the first step: not listed here.)
            need(n == 2 && case.bonds.pairs.len() <= 1, "two spheres, bonded")?;
            need(case.output_interval == 1, "output_interval 1 (the break is timed step by step)")?;
            let (a, b) = (&case.spheres[0], &case.spheres[1]);
            need(a.blocked == BlockedDofs::ALL && a.velocity == [0.0; 3], "sphere 0 fixed (blocked xyzXYZ, at rest)")?;
            need(b.blocked == BlockedDofs::ALL, "sphere 1 driven (blocked xyzXYZ, with a velocity)")?;
            let d = sub(b.pos, a.pos);
            need(
                norm(cross(d, b.velocity)) <= 1e-12 * norm(d) * norm(b.velocity) && dot(d, b.velocity) > 0.0,
                "sphere 1 moving away along the line of centres",
            )?;
            need(
                (norm(d) - a.radius - b.radius).abs() <= 1e-12 * norm(d),
                "the spheres touching (a stress-free bond at zero overlap)",
            )
        }
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// The physics of the bond between spheres 0 and 1: as set on it, or as Ip2 makes it from the
/// two materials.
fn bond_of(case: &ResolvedCase) -> BondPhysics {
    let (a, b) = (&case.spheres[0], &case.spheres[1]);
    case.bonds.overrides.first().copied().unwrap_or_else(|| {
        BondPhysics::from_materials(&case.materials[a.material], a.radius, &case.materials[b.material], b.radius)
    })
}

/// A body's position and velocity at a record.
fn pos_vel(t: &Trace, k: usize, id: u32) -> ([f64; 3], [f64; 3]) {
    let b = t.steps[k].bodies.iter().find(|b| b.id == id).expect("every body is traced");
    ([b.v[0], b.v[1], b.v[2]], [b.v[3], b.v[4], b.v[5]])
}

/// Checks `trace` (a run of `case`) against the case's closed form, if it has one.
pub fn evaluate(case: &ResolvedCase, trace: &Trace) -> Option<ClosedForm> {
    let cf = case.compare.closed_form.as_ref()?;
    let dt = trace.meta.dt;
    let mut figures = BTreeMap::new();
    let (check, formula) = match cf {
        ClosedFormEntry::HeadOnImpact { formula } => {
            let (a, b) = (&case.spheres[0], &case.spheres[1]);
            let (ma, mb) = (trace.meta.mass[0], trace.meta.mass[1]);
            let m_star = ma * mb / (ma + mb);
            let kn =
                PairStiffness::combine(&case.materials[a.material], a.radius, &case.materials[b.material], b.radius).kn;
            let omega = (kn / m_star).sqrt();
            let v0 = norm(sub(b.velocity, a.velocity));
            // Derived outputs: steps in contact (a real interaction with an overlap), the
            // largest overlap, and the relative speed once apart.
            let overlaps: Vec<f64> =
                trace.steps.iter().filter_map(|s| s.interactions.iter().map(|i| i.v[0]).find(|&un| un > 0.0)).collect();
            let last = trace.steps.len() - 1;
            let (va, vb) = (pos_vel(trace, last, 0).1, pos_vel(trace, last, 1).1);
            let restitution = norm(sub(vb, va)) / v0;
            let w = omega * dt;
            // Contact time within one step (the contact starts and ends between records);
            // the overlap and the restitution within the explicit scheme's O(omega dt) error.
            figures.insert("contact_time", figure(overlaps.len() as f64 * dt, std::f64::consts::PI / omega, dt));
            figures.insert(
                "max_overlap",
                figure(overlaps.iter().copied().fold(0.0, f64::max), v0 / omega, w * v0 / omega),
            );
            figures.insert("restitution", figure(restitution, 1.0, w));
            ("head_on_impact", formula)
        }
        ClosedFormEntry::FreeFall { formula } => {
            let s = &case.spheres[0];
            let g = case.gravity;
            let (mut worst_discrete, mut worst_continuous, mut bound) = (0.0f64, 0.0f64, 0.0f64);
            for (k, rec) in trace.steps.iter().enumerate() {
                let (n, t) = (rec.step as f64, rec.step as f64 * dt);
                let x = pos_vel(trace, k, 0).0;
                for c in 0..3 {
                    // v_{k+1} = v_k + g dt, x_{k+1} = x_k + v_{k+1} dt.
                    let discrete = s.pos[c] + n * s.velocity[c] * dt + g[c] * dt * dt * n * (n + 1.0) / 2.0;
                    let continuous = s.pos[c] + s.velocity[c] * t + 0.5 * g[c] * t * t;
                    worst_discrete = worst_discrete.max((x[c] - discrete).abs());
                    worst_continuous = worst_continuous.max((x[c] - continuous).abs());
                    bound = bound.max(g[c].abs() * dt * t);
                }
            }
            let travel = trace.steps.last().map(|r| r.step as f64 * dt).unwrap_or(0.0);
            let scale = norm(s.velocity) * travel + 0.5 * norm(g) * travel * travel;
            // The recurrence itself up to rounding (1e-12 of the distance travelled); the
            // continuous path up to the scheme's offset g dt t.
            figures.insert("discrete_path_error", figure(worst_discrete, 0.0, 1e-12 * scale));
            figures.insert("continuous_path_error", figure(worst_continuous, 0.0, bound));
            ("free_fall", formula)
        }
        ClosedFormEntry::LocalDamping { formula } => {
            let b = &case.spheres[1];
            let kn = bond_of(case).kn;
            let (m, d, v0) = (trace.meta.mass[1], case.damping, b.velocity[0].abs());
            // The excursions: |x - x0| where the velocity changes sign.
            let x: Vec<(f64, f64)> = (0..trace.steps.len())
                .map(|k| {
                    let (p, v) = pos_vel(trace, k, 1);
                    (p[0] - b.pos[0], v[0])
                })
                .collect();
            let amplitudes: Vec<f64> = x
                .windows(2)
                .filter(|w| w[0].1 != 0.0 && w[0].1.signum() != w[1].1.signum())
                .map(|w| w[1].0.abs())
                .collect();
            let ratios: Vec<f64> = amplitudes.windows(2).map(|w| w[1] / w[0]).collect();
            let mean = ratios.iter().sum::<f64>() / ratios.len().max(1) as f64;
            let w = (kn / m).sqrt() * dt;
            let first = v0 * (m / ((1.0 + d) * kn)).sqrt();
            // Each extreme is seen at a step (within omega dt of it), and the explicit scheme's
            // first-order error: omega dt, relative.
            figures.insert("first_amplitude", figure(amplitudes.first().copied().unwrap_or(0.0), first, w * first));
            figures.insert(
                "decay_per_half_cycle",
                figure(if ratios.is_empty() { 0.0 } else { mean }, ((1.0 - d) / (1.0 + d)).sqrt(), w),
            );
            figures.insert("half_cycles", figure(ratios.len() as f64, ratios.len().max(4) as f64, 0.0));
            ("local_damping", formula)
        }
        ClosedFormEntry::BondedTensileBreak { formula } => {
            let b = &case.spheres[1];
            let bond = bond_of(case);
            let (kn, adhesion) = (bond.kn, bond.normal_adhesion);
            let v = norm(b.velocity);
            // The first record without the bond, and the largest normal force the bond held.
            let bonded = |s: &crate::results::trace::StepRecord| s.interactions.iter().any(|i| i.cohesive);
            let broken = trace.steps.iter().skip_while(|s| !bonded(s)).find(|s| !bonded(s)).map(|s| s.step);
            let held = trace
                .steps
                .iter()
                .flat_map(|s| s.interactions.iter().filter(|i| i.cohesive))
                .map(|i| norm([i.v[7], i.v[8], i.v[9]]))
                .fold(0.0, f64::max);
            let t_break = broken.map(|s| s as f64 * dt).unwrap_or(f64::INFINITY);
            // The force grows by kn v dt a step, the break is seen at the step after.
            figures.insert("break_time", figure(t_break, adhesion / (kn * v), 2.0 * dt));
            figures.insert("largest_bond_force", figure(held, adhesion, kn * v * dt));
            ("bonded_tensile_break", formula)
        }
    };
    let pass = figures.values().all(|f| f.pass);
    Some(ClosedForm { check, formula: formula.clone(), figures, pass })
}
