//! Closed-form checks: a run against what mechanics says it must do, computed from the case's
//! own parameters (the case file states the formula). Each gives its derived outputs (contact
//! time, largest overlap, restitution, break time, ...), the expected values, and a verdict
//! with the tolerance's reason.

use crate::case::schema::ClosedFormEntry;
use crate::case::ResolvedCase;
use crate::results::trace::Trace;
use dempar_engine::material::{BondPhysics, PairStiffness};
use dempar_engine::nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One figure: what the run gave, what the closed form says, and how far apart they may be.
#[derive(Debug, Clone, Serialize, Deserialize)]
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

/// A [`ClosedForm`] as a run's `summary.json` holds it, read back.
#[derive(Debug, Clone, Deserialize)]
pub struct ClosedFormRead {
    pub check: String,
    pub figures: BTreeMap<String, Figure>,
}

// The case and the trace give 3-vectors as arrays; the arithmetic on them is nalgebra's.
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    (Vector3::from(a) - Vector3::from(b)).into()
}
fn norm(a: [f64; 3]) -> f64 {
    Vector3::from(a).norm()
}

/// The physics of the bond between spheres 0 and 1: as set on it, or as Ip2 makes it from the
/// two materials.
fn bond_of(case: &ResolvedCase) -> BondPhysics {
    bond_n(case, 0, [0, 1])
}

/// The physics of bond `n` (between spheres `pair`): as set on it, or from the materials.
fn bond_n(case: &ResolvedCase, n: usize, pair: [usize; 2]) -> BondPhysics {
    let (a, b) = (&case.spheres[pair[0]], &case.spheres[pair[1]]);
    case.bonds.overrides().get(n).copied().unwrap_or_else(|| {
        BondPhysics::from_materials(&case.materials[a.material], a.radius, &case.materials[b.material], b.radius)
    })
}

/// A body's position and velocity at a record (NaN if the trace lacks it, which fails every
/// figure made from it).
fn pos_vel(t: &Trace, k: usize, id: u32) -> ([f64; 3], [f64; 3]) {
    match t.steps[k].bodies.iter().find(|b| b.id == id) {
        Some(b) => ([b.v[0], b.v[1], b.v[2]], [b.v[3], b.v[4], b.v[5]]),
        None => ([f64::NAN; 3], [f64::NAN; 3]),
    }
}

/// The contact of spheres 0 and 1 at a record: (overlap, |Fn|, |Fs|, cohesive), if real.
fn contact(rec: &crate::results::trace::StepRecord) -> Option<(f64, f64, f64, bool)> {
    let i = rec.interactions.iter().find(|i| i.id1 == 0 && i.id2 == 1)?;
    Some((i.v[0], norm([i.v[7], i.v[8], i.v[9]]), norm([i.v[10], i.v[11], i.v[12]]), i.cohesive))
}

/// The largest | |Fs| / (Fn tan(phi)) - 1 | over `records` (NaN if there are none or the
/// contact is gone from one: a sliding contact must stay).
fn sliding_error(records: &[crate::results::trace::StepRecord], tan_phi: f64) -> f64 {
    let mut worst = if records.is_empty() { f64::NAN } else { 0.0f64 };
    for r in records {
        match contact(r) {
            Some((_, fn_, fs, _)) => worst = worst.max((fs / (fn_ * tan_phi) - 1.0).abs()),
            None => return f64::NAN,
        }
    }
    worst
}

/// Checks `trace` (a run of `case`) against the case's closed form, if it has one.
pub fn evaluate(case: &ResolvedCase, trace: &Trace) -> Option<ClosedForm> {
    let cf = case.compare.closed_form.as_ref()?;
    let dt = trace.meta.dt;
    let mut figures = BTreeMap::new();
    let (check, formula) = match cf {
        ClosedFormEntry::HeadOnImpact { formula } => (head_on_impact(case, trace, dt, &mut figures), formula),
        ClosedFormEntry::FreeFall { formula } => (free_fall(case, trace, dt, &mut figures), formula),
        ClosedFormEntry::LocalDamping { formula } => (local_damping(case, trace, dt, &mut figures), formula),
        ClosedFormEntry::BondedTensileBreak { formula } => {
            (bonded_tensile_break(case, trace, dt, &mut figures), formula)
        }
        ClosedFormEntry::FrictionOnset { formula } => (friction_onset(case, trace, dt, &mut figures), formula),
        ClosedFormEntry::BondedShearBreak { formula } => (bonded_shear_break(case, trace, dt, &mut figures), formula),
        ClosedFormEntry::StaticChain { formula } => (static_chain(case, trace, dt, &mut figures), formula),
    };
    let pass = figures.values().all(|f| f.pass);
    Some(ClosedForm { check, formula: formula.clone(), figures, pass })
}

/// The figures of one check, added to `figures`; each returns the check's name.
type Figures = BTreeMap<&'static str, Figure>;

fn head_on_impact(case: &ResolvedCase, trace: &Trace, dt: f64, figures: &mut Figures) -> &'static str {
    let (a, b) = (&case.spheres[0], &case.spheres[1]);
    let (ma, mb) = (trace.meta.mass[0], trace.meta.mass[1]);
    let m_star = ma * mb / (ma + mb);
    let kn = PairStiffness::combine(&case.materials[a.material], a.radius, &case.materials[b.material], b.radius).kn;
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
    figures.insert("max_overlap", figure(overlaps.iter().copied().fold(0.0, f64::max), v0 / omega, w * v0 / omega));
    figures.insert("restitution", figure(restitution, 1.0, w));
    "head_on_impact"
}

fn free_fall(case: &ResolvedCase, trace: &Trace, dt: f64, figures: &mut Figures) -> &'static str {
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
    "free_fall"
}

fn local_damping(case: &ResolvedCase, trace: &Trace, dt: f64, figures: &mut Figures) -> &'static str {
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
    let amplitudes: Vec<f64> =
        x.windows(2).filter(|w| w[0].1 != 0.0 && w[0].1.signum() != w[1].1.signum()).map(|w| w[1].0.abs()).collect();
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
    "local_damping"
}

fn bonded_tensile_break(case: &ResolvedCase, trace: &Trace, dt: f64, figures: &mut Figures) -> &'static str {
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
    "bonded_tensile_break"
}

fn friction_onset(case: &ResolvedCase, trace: &Trace, dt: f64, figures: &mut Figures) -> &'static str {
    let (a, b) = (&case.spheres[0], &case.spheres[1]);
    let k = PairStiffness::combine(&case.materials[a.material], a.radius, &case.materials[b.material], b.radius);
    let inc = k.ks * norm(b.velocity) * dt;
    let ratchet = |un: f64| (a.radius + b.radius) / (a.radius + b.radius - un);
    let first = trace.steps.iter().find_map(contact);
    // The first step's shear force over ks v dt: the ratchetting factor, to rounding.
    let (alpha, got) = first.map(|(un, _, fs, _)| (ratchet(un), fs / inc)).unwrap_or((f64::NAN, f64::NAN));
    figures.insert("ratchetting_factor", figure(got, alpha, 1e-12 * alpha));
    // Onset: the first record whose shear force reached the cap Fn tan(phi).
    let onset = trace
        .steps
        .iter()
        .position(|r| contact(r).is_some_and(|(_, fn_, fs, _)| fs >= fn_ * k.tan_friction * (1.0 - 1e-12)));
    let (t, expected) = match onset.and_then(|o| contact(&trace.steps[o]).map(|c| (o, c))) {
        Some((o, (un, fn_, _, _))) => {
            (trace.steps[o].step as f64 * dt, fn_ * k.tan_friction / (inc / dt * ratchet(un)))
        }
        None => (f64::INFINITY, f64::NAN),
    };
    // Within a step: the cap is reached between two records.
    figures.insert("onset_time", figure(t, expected, dt));
    let sliding = onset.map(|o| sliding_error(&trace.steps[o..], k.tan_friction)).unwrap_or(f64::NAN);
    figures.insert("sliding_force_error", figure(sliding, 0.0, 1e-12));
    "friction_onset"
}

fn bonded_shear_break(case: &ResolvedCase, trace: &Trace, dt: f64, figures: &mut Figures) -> &'static str {
    let b = &case.spheres[1];
    let bond = bond_of(case);
    let ratchet = |un: f64| (case.spheres[0].radius + b.radius) / (case.spheres[0].radius + b.radius - un);
    let inc = |un: f64| bond.ks * norm(b.velocity) * dt * ratchet(un);
    let bonded_until = trace.steps.iter().rposition(|r| contact(r).is_some_and(|c| c.3));
    let (held, cap, un_last) = match bonded_until.and_then(|k| contact(&trace.steps[k])) {
        Some((un, fn_, fs, _)) => (fs, bond.shear_adhesion + fn_ * bond.tan_friction, un),
        None => (f64::NAN, f64::NAN, 0.0),
    };
    // The last bonded step held the cap less at most one increment.
    figures.insert("largest_bond_shear", figure(held, cap, inc(un_last)));
    let broken = bonded_until.map(|k| k + 1).filter(|&k| k < trace.steps.len());
    let t = broken.map(|k| trace.steps[k].step as f64 * dt).unwrap_or(f64::INFINITY);
    // The shear force grows by one increment a step; the break is seen at the step after.
    figures.insert("break_time", figure(t, cap / (inc(un_last) / dt), 2.0 * dt));
    let sliding = broken.map(|k| sliding_error(&trace.steps[k..], bond.tan_friction)).unwrap_or(f64::NAN);
    figures.insert("sliding_after_break_error", figure(sliding, 0.0, 1e-12));
    "bonded_shear_break"
}

fn static_chain(case: &ResolvedCase, trace: &Trace, _dt: f64, figures: &mut Figures) -> &'static str {
    let load = &case.loads[0];
    let (last, f) = (load.body, load.force[0]);
    let compliance: f64 = case.bonds.pairs.iter().enumerate().map(|(n, &p)| 1.0 / bond_n(case, n, p).kn).sum();
    let end = trace.steps.len() - 1;
    let moved = pos_vel(trace, end, last as u32).0[0] - case.spheres[last].pos[0];
    // At rest to 1e-9: local damping takes the chain there within the case's steps.
    figures.insert("end_displacement", figure(moved, f * compliance, 1e-9 * (f * compliance).abs()));
    let rec = &trace.steps[end];
    let worst = if rec.interactions.len() == case.bonds.pairs.len() {
        rec.interactions.iter().map(|i| (norm([i.v[7], i.v[8], i.v[9]]) / f.abs() - 1.0).abs()).fold(0.0, f64::max)
    } else {
        f64::NAN
    };
    figures.insert("bond_force_error", figure(worst, 0.0, 1e-9));
    "static_chain"
}
