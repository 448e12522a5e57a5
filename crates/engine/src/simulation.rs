//! One explicit step pipeline, in YADE's engine order (spec 1.1): reset forces, collider (when
//! activated), interaction loop (geometry, physics, law per pair in container order), external
//! loads, integrator, then `iter += 1`.

use crate::collide::Collider;
use crate::contact::{self, ContactForces, LawOutcome, PairState};
use crate::integrate;
use crate::interactions::Interactions;
use crate::interactions::Slots;
use crate::material::CohFrictMaterial;
use crate::math::Vec3;
use crate::scene::{Bodies, BondSettings, ExternalLoad, LawSettings, SphereSpec};

/// How a bond ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BreakMode {
    /// Erased by the tensile criterion.
    Tension,
    /// Cohesion lost at the Mohr–Coulomb cap; the contact lives on as a frictional one.
    Shear,
}

impl BreakMode {
    pub fn as_str(self) -> &'static str {
        match self {
            BreakMode::Tension => "tension",
            BreakMode::Shear => "shear",
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct BondBreak {
    /// The step (0-based iteration) in which it broke.
    pub step: u64,
    pub id1: u32,
    pub id2: u32,
    pub contact_point: Vec3,
    pub normal: Vec3,
    pub mode: BreakMode,
}

pub struct Simulation {
    pub bodies: Bodies,
    pub materials: Vec<CohFrictMaterial>,
    pub interactions: Interactions,
    pub collider: Collider,
    pub dt: f64,
    pub gravity: Vec3,
    pub damping: f64,
    pub law: LawSettings,
    /// Ig2 interactionDetectionFactor, for pairs that are not real yet.
    pub detection_factor: f64,
    /// Bo1_Sphere_Aabb.aabbEnlargeFactor (<= 0 means 1).
    pub aabb_enlarge_factor: f64,
    pub loads: Vec<ExternalLoad>,
    /// Number of completed steps (YADE's `O.iter`).
    pub iter: u64,
    /// Bonds broken so far, in the order they broke.
    pub breaks: Vec<BondBreak>,
    set_cohesion_now: bool,
    cohesion_now_iter: Option<u64>,
    /// Run-wide: does any material use the moment law? Decided once, not per contact.
    track_rotations: bool,
    /// Integrate orientations even without the moment law, which alone reads them (true by
    /// default, as YADE; a run that records no orientation can turn it off).
    pub integrate_orientations: bool,
    /// Per-slot scratch of one step's interaction loop (kept to avoid reallocating).
    scratch: LoopScratch,
}

/// One step's per-slot results, passed from the contact pass to the accumulation pass.
#[derive(Clone, Debug, Default)]
struct LoopScratch {
    /// Became real in this step's physics pass.
    fresh: Vec<bool>,
    /// `IDLE`, `KEPT` or `ERASED`, with `WAS_BOND` when it was a bond before the law ran.
    outcome: Vec<u8>,
    /// The law's forces, valid where the outcome is `KEPT`.
    forces: Vec<ContactForces>,
}

const IDLE: u8 = 0;
const KEPT: u8 = 1;
const ERASED: u8 = 2;
const WAS_BOND: u8 = 4;

/// What the contact pass reads besides the bodies and the slots.
#[derive(Clone, Copy)]
struct StepContext {
    dt: f64,
    iter: u64,
    law: LawSettings,
    track_rotations: bool,
    /// The scene is planar (see `planar`) and has no moment law: take the planar kernel.
    planar: bool,
}

/// Pass 2: geometry and law of every real slot of `ix` (a range of the container; the scratch
/// slices the same range). Independent per slot.
fn contact_pass(
    ix: &mut Slots<'_>,
    fresh: &[bool],
    outcome: &mut [u8],
    forces: &mut [ContactForces],
    bodies: &Bodies,
    ctx: &StepContext,
) {
    for k in 0..ix.len() {
        if !ix.real[k] {
            outcome[k] = IDLE;
            continue;
        }
        if ctx.planar {
            let was_bond = if ix.cohesion_broken[k] { 0 } else { WAS_BOND };
            outcome[k] = was_bond
                | match crate::planar::contact(ix, k, bodies, ctx.dt, ctx.iter, fresh[k]) {
                    LawOutcome::Keep(f) => {
                        forces[k] = f;
                        KEPT
                    }
                    LawOutcome::Erase => ERASED,
                };
            continue;
        }
        let (i1, i2) = (ix.id1[k] as usize, ix.id2[k] as usize);
        let p = PairState::gather(bodies, i1, i2);
        let rotations = !fresh[k] && ctx.track_rotations && ix.moment_rotation_law[k];
        contact::update_geometry(ix, k, &p, ctx.dt, fresh[k], rotations);
        let was_bond = if ix.cohesion_broken[k] { 0 } else { WAS_BOND };
        outcome[k] = was_bond
            | match contact::apply_law(ix, k, &p, ctx.dt, ctx.iter, &ctx.law) {
                LawOutcome::Keep(f) => {
                    forces[k] = f;
                    KEPT
                }
                LawOutcome::Erase => ERASED,
            };
    }
}

impl Simulation {
    pub fn new(materials: Vec<CohFrictMaterial>, spheres: &[SphereSpec]) -> Self {
        let mut bodies = Bodies::default();
        for s in spheres {
            bodies.push(s, &materials);
        }
        let track_rotations = materials.iter().any(|m| m.moment_rotation_law);
        Simulation {
            bodies,
            materials,
            interactions: Interactions::default(),
            collider: Collider::default(),
            dt: 1e-8,
            gravity: Vec3::ZERO,
            damping: 0.2,
            law: LawSettings::default(),
            detection_factor: 1.0,
            aabb_enlarge_factor: -1.0,
            loads: Vec::new(),
            iter: 0,
            breaks: Vec::new(),
            set_cohesion_now: false,
            cohesion_now_iter: None,
            track_rotations,
            integrate_orientations: true,
            scratch: LoopScratch::default(),
        }
    }

    /// Ip2.setCohesionNow = True: bonds every pair the physics functor visits in one iteration.
    pub fn set_cohesion_now(&mut self) {
        self.set_cohesion_now = true;
        self.cohesion_now_iter = None;
    }

    /// The one-iteration latch of setCohesionNow (spec 3.2), evaluated at each physics call.
    fn cohesion_now_active(&mut self) -> bool {
        if !self.set_cohesion_now {
            return false;
        }
        match self.cohesion_now_iter {
            None => {
                self.cohesion_now_iter = Some(self.iter);
                true
            }
            Some(i) if i == self.iter => true,
            Some(_) => {
                self.set_cohesion_now = false;
                self.cohesion_now_iter = None;
                false
            }
        }
    }

    fn both_cohesive(&self, i1: usize, i2: usize) -> bool {
        self.materials[self.bodies.material[i1]].is_cohesive && self.materials[self.bodies.material[i2]].is_cohesive
    }

    /// YADE's `createInteraction(a, b)`: geometry and physics made now, at any distance, appended
    /// to the container. Returns the slot.
    pub fn create_interaction(&mut self, a: usize, b: usize) -> usize {
        let k = match self.interactions.find(a as u32, b as u32) {
            Some(k) => k,
            None => self.interactions.push_potential(a as u32, b as u32),
        };
        let (i1, i2) = (self.interactions.id1[k] as usize, self.interactions.id2[k] as usize);
        let p = PairState::gather(&self.bodies, i1, i2);
        contact::update_geometry(&mut self.interactions.slots(), k, &p, self.dt, true, self.track_rotations);
        self.physics_functor(k, i1, i2, &p, false);
        k
    }

    /// Sets the per-bond options on every real interaction (as a script does after bonding).
    pub fn apply_bond_settings(&mut self, s: BondSettings) {
        let ix = &mut self.interactions;
        for k in 0..ix.len() {
            if ix.real[k] {
                ix.unp_max[k] = s.unp_max;
                ix.cohesion_disables_friction[k] = s.cohesion_disables_friction;
            }
        }
    }

    fn physics_functor(&mut self, k: usize, i1: usize, i2: usize, p: &PairState, was_real: bool) {
        let cohesion_now = self.cohesion_now_active();
        let cohesive = self.both_cohesive(i1, i2);
        let (ma, mb) = (&self.materials[self.bodies.material[i1]], &self.materials[self.bodies.material[i2]]);
        let ix = &mut self.interactions.slots();
        if !was_real {
            contact::create_physics(ix, k, ma, mb, p, self.iter);
            if (self.law.cohesion_on_new_contacts || cohesion_now) && cohesive {
                contact::assign_cohesion(ix, k, ma, mb, p);
            }
        } else if (cohesion_now && cohesive) || ix.init_cohesion[k] {
            contact::assign_cohesion(ix, k, ma, mb, p);
            ix.init_cohesion[k] = false;
        }
    }

    pub fn step(&mut self) {
        for f in self.bodies.force.iter_mut() {
            *f = Vec3::ZERO;
        }
        for t in self.bodies.torque.iter_mut() {
            *t = Vec3::ZERO;
        }
        if self.collider.must_run(self.bodies.len()) {
            self.collider.run(&self.bodies, &mut self.interactions, self.aabb_enlarge_factor, self.iter);
        }
        self.interaction_loop();
        for l in &self.loads {
            self.bodies.force[l.body] += l.force;
            self.bodies.torque[l.body] += l.torque;
        }
        let orientations = self.integrate_orientations || self.track_rotations;
        integrate::leapfrog(&mut self.bodies, self.dt, self.gravity, self.damping, orientations, &mut self.collider);
        self.iter += 1;
    }

    /// YADE's interaction loop, in three passes that give the same numbers as one pass over the
    /// container: each pair's geometry and law read only the start-of-step bodies and the pair's
    /// own slot, so only the force sums onto bodies need container order.
    fn interaction_loop(&mut self) {
        let n = self.interactions.len();
        let sc = &mut self.scratch;
        sc.fresh.clear();
        sc.fresh.resize(n, false);
        sc.outcome.resize(n, IDLE);
        sc.forces.resize(n, ContactForces::default());
        self.physics_pass();
        let planar = !self.track_rotations && crate::planar::is_planar(&self.bodies);
        let ctx =
            StepContext { dt: self.dt, iter: self.iter, law: self.law, track_rotations: self.track_rotations, planar };
        let sc = &mut self.scratch;
        contact_pass(
            &mut self.interactions.slots(),
            &sc.fresh,
            &mut sc.outcome[..n],
            &mut sc.forces[..n],
            &self.bodies,
            &ctx,
        );
        self.accumulate_pass();
    }

    /// Pass 1, in container order: potential pairs that come within reach get their physics, and
    /// bonds are assigned where asked. Rare after the first step; the setCohesionNow latch counts
    /// these calls, so they stay sequential.
    fn physics_pass(&mut self) {
        for k in 0..self.interactions.len() {
            let was_real = self.interactions.real[k];
            if was_real && !self.set_cohesion_now && !self.interactions.init_cohesion[k] {
                continue;
            }
            let (i1, i2) = (self.interactions.id1[k] as usize, self.interactions.id2[k] as usize);
            let b = &self.bodies;
            if !was_real
                && !contact::within_detection(b.pos[i1], b.pos[i2], b.radius[i1], b.radius[i2], self.detection_factor)
            {
                continue;
            }
            let p = PairState::gather(&self.bodies, i1, i2);
            self.physics_functor(k, i1, i2, &p, was_real);
            self.scratch.fresh[k] = !was_real;
        }
    }

    /// Pass 3, in container order: forces onto bodies, erased bonds reset, breaks logged.
    fn accumulate_pass(&mut self) {
        for k in 0..self.interactions.len() {
            let outcome = self.scratch.outcome[k];
            let ix = &self.interactions;
            let (i1, i2) = (ix.id1[k] as usize, ix.id2[k] as usize);
            let was_bond = outcome & WAS_BOND != 0;
            let mode = match outcome & !WAS_BOND {
                KEPT => {
                    self.scratch.forces[k].add_to(&mut self.bodies, i1, i2);
                    (was_bond && ix.cohesion_broken[k]).then_some(BreakMode::Shear)
                }
                ERASED => was_bond.then_some(BreakMode::Tension),
                _ => continue,
            };
            if let Some(mode) = mode {
                self.breaks.push(BondBreak {
                    step: self.iter,
                    id1: ix.id1[k],
                    id2: ix.id2[k],
                    contact_point: ix.contact_point[k],
                    normal: ix.normal[k],
                    mode,
                });
            }
            if outcome & ERASED != 0 {
                self.interactions.reset(k);
            }
        }
    }

    /// Bonds that are real and cohesive now.
    pub fn bonds_intact(&self) -> usize {
        (0..self.interactions.len()).filter(|&k| self.interactions.is_bond(k)).count()
    }
}
