//! Density scaling as YADE 2023.02a has it: GlobalStiffnessTimeStepper with `densityScaling`
//! and `targetDt`, and NewtonIntegrator with `densityScaling` (docs/notes/2026-12-24-density-
//! scaling-probe gives the formulas and the probes that fixed them, bit for bit).
//!
//! Each step the stepper runs in, it sums each body's translational and rotational contact
//! stiffness over the real interactions in container order, and sets each dynamic body's scale
//! `ds` so that the body is stable at the target step: the integrator multiplies the body's
//! accelerations by `ds` (its inertia is divided by it; its weight is not). The scene's time step
//! becomes the target (or `max_dt`, when smaller), from the stepper's first run on.

use crate::interactions::Interactions;
use crate::material::CohFrictMaterial;
use crate::math::{c_pow, Vec3};
use crate::scene::Bodies;
use std::f64::consts::PI;

/// The stepper's attributes (GlobalStiffnessTimeStepper with `densityScaling=True`).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DensityScaling {
    /// `targetDt` (s): the scene's time step.
    pub target_dt: f64,
    /// `timestepSafetyCoefficient` (0.8).
    pub safety_coefficient: f64,
    /// `timeStepUpdateInterval` (1): the stepper runs at steps 0 and 1 and at every multiple.
    pub update_interval: u64,
    /// `maxDt` (no bound by default).
    pub max_dt: f64,
}

impl DensityScaling {
    /// YADE's defaults, with the target step given.
    pub fn with_target(target_dt: f64) -> Self {
        DensityScaling { target_dt, safety_coefficient: 0.8, update_interval: 1, max_dt: f64::MAX }
    }

    /// Whether the stepper runs in the step with (0-based) iteration `iter`.
    pub fn runs_at(&self, iter: u64, computed_once: bool) -> bool {
        !computed_once || iter < 2 || iter.is_multiple_of(self.update_interval)
    }
}

/// What the stepper keeps between steps (both serialised by YADE, so both in a checkpoint).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepperState {
    /// `previousDt`: the scene's step grows by at most 5 % a run from it.
    pub previous_dt: f64,
    pub computed_once: bool,
}

impl Default for StepperState {
    fn default() -> Self {
        StepperState { previous_dt: f64::MAX, computed_once: false }
    }
}

/// `std::min` as C++ has it (the first unless the second is smaller): the same bits as
/// YADE's for every pair of numbers, signed zeros included.
#[inline]
fn cmin(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
    }
}

#[inline]
fn cmax(a: f64, b: f64) -> f64 {
    if a < b {
        b
    } else {
        a
    }
}

/// The stepper's per-body sums (kept between steps so that a run allocates them once).
#[derive(Clone, Debug, Default)]
pub struct StiffnessSums {
    translational: Vec<Vec3>,
    rotational: Vec<Vec3>,
}

impl StiffnessSums {
    /// Each body's contact stiffness, summed over the real interactions with a nonzero normal
    /// force, in container order. A wall (body 1 of its contacts, fixed) gets nothing, and its
    /// contacts (FrictPhys) have no moment stiffness.
    fn sum(&mut self, bodies: &Bodies, ix: &Interactions) {
        let n = bodies.len();
        self.translational.clear();
        self.translational.resize(n, Vec3::ZERO);
        self.rotational.clear();
        self.rotational.resize(n, Vec3::ZERO);
        for k in 0..ix.len() {
            let f = ix.normal_force[k];
            if !ix.real[k] || f.dot(f) == 0.0 {
                continue;
            }
            let nrm = ix.normal[k];
            let (kn, ks) = (ix.kn[k], ix.ks[k]);
            let q = Vec3::new(nrm.x * nrm.x, nrm.y * nrm.y, nrm.z * nrm.z);
            let dk = Vec3::new(q.x * (kn - ks) + ks, q.y * (kn - ks) + ks, q.z * (kn - ks) + ks);
            let dr = Vec3::new((q.y + q.z) * ks, (q.x + q.z) * ks, (q.x + q.y) * ks);
            let (i1, i2) = (ix.id1[k] as usize, ix.id2[k] as usize);
            let wall_pair = i1 >= n;
            let dm = if wall_pair {
                None
            } else {
                let (kr, ktw) = (ix.kr[k], ix.ktw[k]);
                Some(Vec3::new((ktw - kr) * q.x + kr, (ktw - kr) * q.y + kr, (ktw - kr) * q.z + kr))
            };
            // geom.refR1 / refR2: the spheres' radii (a wall's refR1 is its sphere's).
            let r2 = bodies.radius[i2];
            let r1 = if wall_pair { r2 } else { bodies.radius[i1] };
            for (i, r) in [(i1, r1), (i2, r2)] {
                if i >= n {
                    continue;
                }
                self.translational[i] += dk;
                let rr = r * r;
                let add = match dm {
                    Some(m) => Vec3::new(dr.x * rr + m.x, dr.y * rr + m.y, dr.z * rr + m.z),
                    None => dr * rr,
                };
                self.rotational[i] += add;
            }
        }
    }
}

/// One run of the stepper: each dynamic body's `density_scaling` from this step's contacts, and
/// the scene's new time step (returned).
pub fn run(
    ds: &DensityScaling,
    state: &mut StepperState,
    sums: &mut StiffnessSums,
    bodies: &mut Bodies,
    ix: &Interactions,
    materials: &[CohFrictMaterial],
) -> f64 {
    sums.sum(bodies, ix);
    let (tsc, target) = (ds.safety_coefficient, ds.target_dt);
    for b in 0..bodies.len() {
        if bodies.blocked[b].is_all() {
            continue;
        }
        let (k, r) = (sums.translational[b], sums.rotational[b]);
        let (m, inertia, old) = (bodies.mass[b], bodies.inertia[b], bodies.density_scaling[b]);
        bodies.density_scaling[b] = if k != Vec3::ZERO {
            let kmax = cmax(cmax(k.x, k.y), k.z);
            let t2 = if kmax == 0.0 { f64::MAX } else { m / kmax };
            let rot = |ri: f64| if ri != 0.0 { inertia / ri } else { f64::MAX };
            let r2 = cmin(cmin(rot(r.x), rot(r.y)), rot(r.z));
            // (1.41044, not sqrt 2, as YADE writes it.)
            let dtb = (1.41044 * tsc) * cmin(t2, r2).sqrt();
            let q = dtb / target;
            let new = q * q;
            if old > 0.0 {
                cmin(old * 1.05, new)
            } else {
                new
            }
        } else {
            // No loaded contact: the P-wave step of this sphere alone.
            let radius = bodies.radius[b];
            let rho = m / ((4.0 / 3.0) * PI * c_pow(radius, 3.0));
            let dtp = radius / (materials[bodies.material[b]].young / rho).sqrt();
            let q = dtp / target;
            let new = tsc * (q * q);
            if old <= 0.0 {
                new
            } else {
                cmin(1.01 * old, new)
            }
        };
    }
    state.previous_dt = cmin(cmin(target, ds.max_dt), 1.05 * state.previous_dt);
    state.computed_once = true;
    state.previous_dt
}
