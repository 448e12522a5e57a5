//! One explicit step pipeline, in YADE's engine order (spec 1.1): reset forces, collider (when
//! activated), interaction loop (geometry, physics, law per pair in container order), external
//! loads, integrator, then `iter += 1`.

use crate::collide::Collider;
use crate::contact::{self, ContactForces, LawOutcome, PairState, ShearIncrement};
use crate::integrate::{BodyRange, Leapfrog};
use crate::interactions::Interactions;
use crate::interactions::Slots;
use crate::material::CohFrictMaterial;
use crate::math::Vec3;
use crate::parallel::{run_parts, split_at_cuts};
use crate::scene::{Bodies, BondSettings, ExternalLoad, ForceSums, Kinematics, LawSettings, SphereSpec};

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
    /// Take the planar kernel when the scene allows it (true by default; false only to measure
    /// what it saves).
    pub planar_kernel: bool,
    /// Per-slot scratch of one step's interaction loop (kept to avoid reallocating).
    scratch: LoopScratch,
    /// Worker threads for the contact and integration passes; None: this thread only.
    pool: Option<rayon::ThreadPool>,
    threads: usize,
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
    /// The moment law's moments, valid where the outcome has `HAS_MOMENT`.
    moments: Vec<Vec3>,
    /// On several threads: which ends of each slot have their share added in `body_pass`
    /// (`END1`, `END2`); the others are added by the contact pass at once (see `make_deferred`).
    deferred: Vec<u8>,
    /// On several threads: for each range of bodies, the slots with a deferred end in it, in
    /// container order.
    part_slots: Vec<Vec<u32>>,
    /// On several threads: where the ranges of bodies end (`threads - 1` cuts).
    body_bounds: Vec<usize>,
    /// On several threads: where the contact pass's ranges of slots end (at `real_shares` of
    /// the real slots).
    contact_bounds: Vec<usize>,
    /// On several threads: each contact range's share of the real slots, balanced by timing.
    real_shares: Vec<f64>,
    /// On several threads: when each contact range finished, summed since the last balancing.
    finish_times: Vec<f64>,
    finish_steps: u32,
    /// What the split was made for: collider runs, slots, bodies,
    /// threads. The container changes only in collider runs or when slots are added.
    split_for: Option<(u64, usize, usize, usize)>,
}

const IDLE: u8 = 0;
const KEPT: u8 = 1;
const ERASED: u8 = 2;
const WAS_BOND: u8 = 4;
/// With KEPT: the moment law's moment is in `moments`.
const HAS_MOMENT: u8 = 8;
/// The two ends of a slot, as bits of a mask.
const END1: u8 = 1;
const END2: u8 = 2;
const BOTH_ENDS: u8 = END1 | END2;

/// What the contact pass reads besides the bodies and the slots.
#[derive(Clone, Copy)]
struct StepContext<'a> {
    dt: f64,
    iter: u64,
    law: LawSettings,
    track_rotations: bool,
    /// The scene is planar (see `planar`) and has no moment law: take the planar kernel.
    planar: bool,
    /// The physics of new contacts and of bonds to assign is made in the contact pass (no
    /// setCohesionNow latch to count calls in order); otherwise the physics pass made it.
    physics_here: Option<(&'a [CohFrictMaterial], f64)>,
}

/// The materials, and which one each body is made of.
#[derive(Clone, Copy)]
struct Materials<'a> {
    all: &'a [CohFrictMaterial],
    of_body: &'a [usize],
}

/// Ip2 on slot k (spec 3): physics for a contact made now, cohesion where asked.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_physics(
    ix: &mut Slots<'_>,
    k: usize,
    m: &Materials<'_>,
    p: &PairState,
    iter: u64,
    law: &LawSettings,
    cohesion_now: bool,
    was_real: bool,
) {
    let (i1, i2) = (ix.id1[k] as usize, ix.id2[k] as usize);
    let (ma, mb) = (&m.all[m.of_body[i1]], &m.all[m.of_body[i2]]);
    let cohesive = ma.is_cohesive && mb.is_cohesive;
    if !was_real {
        contact::create_physics(ix, k, ma, mb, p, iter);
        if (law.cohesion_on_new_contacts || cohesion_now) && cohesive {
            contact::assign_cohesion(ix, k, ma, mb, p);
        }
    } else if (cohesion_now && cohesive) || ix.init_cohesion[k] {
        contact::assign_cohesion(ix, k, ma, mb, p);
        ix.init_cohesion[k] = false;
    }
}

/// Bit j set where slot j of `flags` (at most 64) is true. Lists of slots made from such masks
/// need no branch per slot (potential slots sit at random among the real ones, and a branch on
/// each would be mispredicted about as often as one is met) and no store per slot.
#[inline(always)]
fn mask_of(flags: impl Iterator<Item = bool>) -> u64 {
    flags.enumerate().fold(0, |m, (j, f)| m | (f as u64) << j)
}

/// The positions of the set bits of `mask`, lowest first.
#[inline(always)]
fn set_bits(mut mask: u64) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let j = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            j
        })
    })
}

/// Adds one kept contact's terms to the ends of `ends` (`END1`, `END2`), which `to` must own, in
/// the order of the single-pass loop (see `ContactForces`).
#[inline(always)]
fn add_ends(to: &mut ForceSums<'_>, i1: usize, i2: usize, f: &ContactForces, moment: Option<Vec3>, ends: u8) {
    let first = to.first;
    if ends & END1 != 0 {
        to.force[i1 - first] += f.force;
        to.torque[i1 - first] += f.torque1;
    }
    if ends & END2 != 0 {
        to.force[i2 - first] += -f.force;
        to.torque[i2 - first] += f.torque2;
    }
    if let Some(m) = moment {
        if ends & END1 != 0 {
            to.torque[i1 - first] += -m;
        }
        if ends & END2 != 0 {
            to.torque[i2 - first] += m;
        }
    }
}

/// `add_ends` for a planar contact (no moment law): its force has no z and its torques only z,
/// so only those components are added; adding the others would leave them the +0 they are
/// (the sums start at +0, and +0 + (-0) is +0).
#[inline(always)]
fn add_ends_planar(to: &mut ForceSums<'_>, i1: usize, i2: usize, f: &ContactForces, ends: u8) {
    let first = to.first;
    if ends & END1 != 0 {
        let (s, t) = (&mut to.force[i1 - first], &mut to.torque[i1 - first].z);
        (s.x, s.y, *t) = (s.x + f.force.x, s.y + f.force.y, *t + f.torque1.z);
    }
    if ends & END2 != 0 {
        let (s, t) = (&mut to.force[i2 - first], &mut to.torque[i2 - first].z);
        (s.x, s.y, *t) = (s.x + -f.force.x, s.y + -f.force.y, *t + f.torque2.z);
    }
}

/// The contact pass's deferred results of a multi-threaded step, to be added onto bodies in
/// container order.
struct SlotForces<'a> {
    id1: &'a [u32],
    id2: &'a [u32],
    outcome: &'a [u8],
    deferred: &'a [u8],
    forces: &'a [ContactForces],
    moments: &'a [Vec3],
}

impl SlotForces<'_> {
    /// Adds the deferred shares of every kept contact of `slots` (in container order) to the
    /// bodies of `to`.
    fn add_to(&self, to: &mut ForceSums<'_>, slots: &[u32]) {
        for &k in slots {
            let k = k as usize;
            let o = self.outcome[k];
            if o & KEPT == 0 {
                continue;
            }
            let (i1, i2) = (self.id1[k] as usize, self.id2[k] as usize);
            let mine = if to.owns(i1) { END1 } else { 0 } | if to.owns(i2) { END2 } else { 0 };
            let moment = (o & HAS_MOMENT != 0).then(|| self.moments[k]);
            add_ends(to, i1, i2, &self.forces[k], moment, self.deferred[k] & mine);
        }
    }
}

/// One range of slots for the contact pass, with the same range of the step's scratch.
struct ContactWork<'a> {
    ix: Slots<'a>,
    fresh: &'a [bool],
    /// On several threads, see `LoopScratch::deferred`; empty on one.
    deferred: &'a [u8],
    outcome: &'a mut [u8],
    forces: &'a mut [ContactForces],
    moments: &'a mut [Vec3],
}

impl<'a> ContactWork<'a> {
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (ix1, ix2) = self.ix.split_at(mid);
        let (f1, f2) = self.fresh.split_at(mid);
        let (d1, d2) = self.deferred.split_at(mid);
        let (o1, o2) = self.outcome.split_at_mut(mid);
        let (g1, g2) = self.forces.split_at_mut(mid);
        let (m1, m2) = self.moments.split_at_mut(mid);
        (
            ContactWork { ix: ix1, fresh: f1, deferred: d1, outcome: o1, forces: g1, moments: m1 },
            ContactWork { ix: ix2, fresh: f2, deferred: d2, outcome: o2, forces: g2, moments: m2 },
        )
    }
}

/// Pass 2: geometry and law of every real slot of the range. Independent per slot. Geometry of a
/// block of slots first, then their law: shorter independent chains that the CPU can overlap
/// (square roots and divisions have long latencies).
///
/// Each contact's forces go onto the bodies of `sums` at once, in container order: on one
/// thread all of them; on several, the ends that are not deferred (see `LoopScratch::deferred`),
/// while a contact with a deferred end leaves its forces in the scratch for `SlotForces::add_to`.
/// Returns how many slots have an event for `record_events` (erased, or a bond broken in shear).
#[inline(never)]
fn contact_pass(
    w: &mut ContactWork<'_>,
    bodies: &Kinematics<'_>,
    sums: &mut ForceSums<'_>,
    ctx: &StepContext,
) -> usize {
    // One compiled loop per combination, so that no branch for an unused stage sits in it.
    // (An empty range may take either loop.)
    let threaded = !w.deferred.is_empty();
    match (ctx.planar, ctx.physics_here.is_some(), threaded) {
        (true, false, false) => contact_loop::<true, false, false>(w, bodies, sums, ctx),
        (true, false, true) => contact_loop::<true, false, true>(w, bodies, sums, ctx),
        (true, true, _) => contact_loop::<true, true, true>(w, bodies, sums, ctx),
        (false, false, false) => contact_loop::<false, false, false>(w, bodies, sums, ctx),
        (false, false, true) => contact_loop::<false, false, true>(w, bodies, sums, ctx),
        (false, true, _) => contact_loop::<false, true, true>(w, bodies, sums, ctx),
    }
}

#[inline(always)]
fn contact_loop<const PLANAR: bool, const PHYSICS_HERE: bool, const THREADED: bool>(
    w: &mut ContactWork<'_>,
    bodies: &Kinematics<'_>,
    sums: &mut ForceSums<'_>,
    ctx: &StepContext,
) -> usize {
    const BLOCK: usize = 64;
    let mut events = 0;
    let n = w.ix.len();
    let mut incs = [ShearIncrement::default(); BLOCK];
    let mut fresh_here = [false; BLOCK];
    for start in (0..n).step_by(BLOCK) {
        let end = (start + BLOCK).min(n);
        if let (true, Some((all, detection_factor))) = (PHYSICS_HERE, ctx.physics_here) {
            let (real, bond) = (&w.ix.real[start..end], &w.ix.init_cohesion[start..end]);
            fresh_here = [false; BLOCK];
            for j in set_bits(mask_of(real.iter().zip(bond).map(|(&r, &c)| !r | c))) {
                let k = start + j;
                let was_real = w.ix.real[k];
                let (i1, i2) = (w.ix.id1[k] as usize, w.ix.id2[k] as usize);
                let (x, r) = (bodies.pos, bodies.radius);
                if !was_real && !contact::within_detection(x[i1], x[i2], r[i1], r[i2], detection_factor) {
                    continue;
                }
                let p = PairState::gather(bodies, i1, i2, true);
                let m = Materials { all, of_body: bodies.material };
                pair_physics(&mut w.ix, k, &m, &p, ctx.iter, &ctx.law, false, was_real);
                fresh_here[j] = !was_real;
            }
        }
        // The block's real slots.
        let real = mask_of(w.ix.real[start..end].iter().copied());
        for j in set_bits(real) {
            let k = start + j;
            let fresh = if PHYSICS_HERE { fresh_here[j] } else { w.fresh[k] };
            incs[j] = if PLANAR {
                crate::planar::geometry(&mut w.ix, k, bodies, ctx.dt, fresh)
            } else {
                let (i1, i2) = (w.ix.id1[k] as usize, w.ix.id2[k] as usize);
                let rotations = !fresh && ctx.track_rotations && w.ix.moment_rotation_law[k];
                let p = PairState::gather(bodies, i1, i2, fresh || rotations);
                contact::update_geometry(&mut w.ix, k, &p, ctx.dt, fresh, rotations)
            };
        }
        w.outcome[start..end].fill(IDLE);
        for j in set_bits(real) {
            let k = start + j;
            let was_bond = if w.ix.cohesion_broken[k] { 0 } else { WAS_BOND };
            let (i1, i2) = (w.ix.id1[k] as usize, w.ix.id2[k] as usize);
            let outcome = if PLANAR {
                crate::planar::law(&mut w.ix, k, bodies, &incs[j], ctx.iter)
            } else {
                let p = PairState::gather(bodies, i1, i2, false);
                contact::apply_law(&mut w.ix, k, &p, &incs[j], ctx.dt, ctx.iter, &ctx.law)
            };
            w.outcome[k] = was_bond
                | match outcome {
                    LawOutcome::Keep(f, moment) if THREADED => {
                        let deferred = w.deferred[k];
                        if deferred != BOTH_ENDS {
                            if PLANAR {
                                add_ends_planar(sums, i1, i2, &f, BOTH_ENDS & !deferred);
                            } else {
                                add_ends(sums, i1, i2, &f, moment, BOTH_ENDS & !deferred);
                            }
                        }
                        match (deferred, moment) {
                            (0, _) => KEPT,
                            (_, None) => {
                                w.forces[k] = f;
                                KEPT
                            }
                            (_, Some(m)) => {
                                w.forces[k] = f;
                                w.moments[k] = m;
                                KEPT | HAS_MOMENT
                            }
                        }
                    }
                    LawOutcome::Keep(f, moment) => {
                        if PLANAR {
                            add_ends_planar(sums, i1, i2, &f, BOTH_ENDS);
                        } else {
                            add_ends(sums, i1, i2, &f, moment, BOTH_ENDS);
                        }
                        KEPT
                    }
                    LawOutcome::Erase => ERASED,
                };
            // An erased slot (reset later) or a bond broken in shear: an event to record.
            events += (w.outcome[k] & ERASED != 0 || (was_bond != 0 && w.ix.cohesion_broken[k])) as usize;
        }
    }
    events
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
            planar_kernel: true,
            scratch: LoopScratch::default(),
            pool: None,
            threads: 1,
        }
    }

    /// Runs the per-slot and per-body passes of each step on `threads` threads. The results do
    /// not depend on it: every slot and every body is computed alone, and the force sums onto
    /// bodies stay in container order on one thread.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), String> {
        self.pool = if threads <= 1 {
            None
        } else {
            Some(rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| e.to_string())?)
        };
        self.threads = threads.max(1);
        Ok(())
    }

    pub fn threads(&self) -> usize {
        self.threads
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

    /// YADE's `createInteraction(a, b)`: geometry and physics made now, at any distance, appended
    /// to the container. Returns the slot.
    pub fn create_interaction(&mut self, a: usize, b: usize) -> usize {
        let k = match self.interactions.find(a as u32, b as u32) {
            Some(k) => k,
            None => self.interactions.push_potential(a as u32, b as u32),
        };
        let (i1, i2) = (self.interactions.id1[k] as usize, self.interactions.id2[k] as usize);
        let p = PairState::gather(&self.bodies.kinematics(), i1, i2, true);
        // The increment of a geometry made outside the loop is not used: the next step remakes it.
        let _ = contact::update_geometry(&mut self.interactions.slots(), k, &p, self.dt, true, self.track_rotations);
        self.physics_functor(k, &p, false);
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

    fn physics_functor(&mut self, k: usize, p: &PairState, was_real: bool) {
        let cohesion_now = self.cohesion_now_active();
        let m = Materials { all: &self.materials, of_body: &self.bodies.material };
        pair_physics(&mut self.interactions.slots(), k, &m, p, self.iter, &self.law, cohesion_now, was_real);
    }

    pub fn step(&mut self) {
        self.in_pool(Self::step_here);
    }

    /// `steps` steps, the same as calling `step` that many times; on several threads it enters
    /// the pool once for all of them (entering costs a wake-up of a pool thread each time).
    pub fn run(&mut self, steps: u64) {
        self.in_pool(|s| (0..steps).for_each(|_| s.step_here()));
    }

    /// Runs `f` on a thread of the pool (if any), so that the step's parallel regions start
    /// from a pool thread that works on its own share instead of waiting for others.
    fn in_pool(&mut self, f: impl FnOnce(&mut Self) + Send) {
        match self.pool.take() {
            None => f(self),
            Some(pool) => {
                pool.install(|| f(self));
                self.pool = Some(pool);
            }
        }
    }

    fn step_here(&mut self) {
        let threaded = self.threads > 1;
        if self.collider.must_run(self.bodies.len()) {
            self.collider.run(&self.bodies, &mut self.interactions, self.aabb_enlarge_factor, self.iter);
        }
        let planar_forces = self.interaction_loop_here()
            && self.gravity.z == 0.0
            && self.loads.iter().all(|l| l.force.z == 0.0 && l.torque.x == 0.0 && l.torque.y == 0.0);
        let lf = Leapfrog {
            dt: self.dt,
            gravity: self.gravity,
            damping: self.damping,
            orientations: self.integrate_orientations || self.track_rotations,
            planar: planar_forces,
        };
        let moved = if threaded {
            self.body_pass(Some(lf))
        } else {
            for l in &self.loads {
                self.bodies.force[l.body] += l.force;
                self.bodies.torque[l.body] += l.torque;
            }
            lf.run(&mut BodyRange::all(&mut self.bodies), &self.collider)
        };
        self.collider.run_requested |= moved;
        self.iter += 1;
    }

    /// The bodies' part of a multi-threaded step, one range of bodies per thread: add the
    /// deferred contact terms in container order (after the contact pass's direct ones, which
    /// come earlier in that order), then the external loads, then move the bodies (with
    /// `integrate`). Returns whether a body left its collider margin.
    #[inline(never)]
    fn body_pass(&mut self, integrate: Option<Leapfrog>) -> bool {
        let n = self.interactions.len();
        let sc = &self.scratch;
        let slots = SlotForces {
            id1: &self.interactions.id1,
            id2: &self.interactions.id2,
            outcome: &sc.outcome[..n],
            deferred: &sc.deferred[..n],
            forces: &sc.forces[..n],
            moments: &sc.moments[..n],
        };
        let (loads, collider) = (&self.loads, &self.collider);
        let ranges = split_at_cuts(BodyRange::all(&mut self.bodies), &sc.body_bounds, |r, m| r.split_at(m));
        let parts: Vec<_> = ranges.into_iter().zip(&sc.part_slots).collect();
        let moved = std::sync::atomic::AtomicBool::new(false);
        let _ = run_parts(parts, |(mut r, list)| {
            let mut sums = ForceSums { first: r.first, force: &mut *r.force, torque: &mut *r.torque };
            slots.add_to(&mut sums, list);
            for l in loads {
                if sums.owns(l.body) {
                    sums.force[l.body - sums.first] += l.force;
                    sums.torque[l.body - sums.first] += l.torque;
                }
            }
            if let Some(lf) = integrate {
                if lf.run(&mut r, collider) {
                    moved.store(true, std::sync::atomic::Ordering::Relaxed);
                }
            }
        });
        moved.into_inner()
    }

    /// Remakes the threads' split of slots and bodies when the container changed (not every
    /// step: the real slots only drift between collider runs, and the split only balances the
    /// work; which shares are deferred depends on slot positions alone).
    fn refresh_thread_split(&mut self) {
        let key = (self.collider.runs, self.interactions.len(), self.bodies.len(), self.threads);
        if self.scratch.split_for == Some(key) {
            return;
        }
        self.make_contact_bounds();
        self.make_deferred();
        self.scratch.split_for = Some(key);
    }

    /// Cuts the container into ranges of equal numbers of real slots, one per thread.
    fn make_contact_bounds(&mut self) {
        let threads = self.threads;
        let sc = &mut self.scratch;
        if sc.real_shares.len() != threads {
            sc.real_shares = vec![1.0 / threads as f64; threads];
        }
        let real = &self.interactions.real;
        let total = real.iter().filter(|r| **r).count() as f64;
        let b = &mut sc.contact_bounds;
        b.clear();
        let (mut seen, mut part, mut cut) = (0.0, 1, sc.real_shares[0] * total);
        for (k, r) in real.iter().enumerate() {
            if part < threads && seen >= cut {
                b.push(k);
                cut += sc.real_shares[part] * total;
                part += 1;
            }
            seen += *r as u8 as f64;
        }
        while b.len() < threads - 1 {
            b.push(real.len());
        }
    }

    /// Moves the contact ranges' cuts towards equal finishing times, from the times of the last
    /// `BALANCE_STEPS` steps (the work of a slot differs between kernels and between real and
    /// potential slots, and the thread started second starts later). The split only balances
    /// the work: the results do not depend on it.
    fn balance_contact_ranges(&mut self, finished: &[f64]) {
        const BALANCE_STEPS: u32 = 32;
        let sc = &mut self.scratch;
        if sc.finish_times.len() != finished.len() {
            sc.finish_times = vec![0.0; finished.len()];
            sc.finish_steps = 0;
        }
        sc.finish_times.iter_mut().zip(finished).for_each(|(a, f)| *a += f);
        sc.finish_steps += 1;
        if sc.finish_steps < BALANCE_STEPS || sc.real_shares.len() != finished.len() {
            return;
        }
        let times = std::mem::take(&mut sc.finish_times);
        sc.finish_steps = 0;
        let (lo, hi) = times.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &t| (lo.min(t), hi.max(t)));
        if !(hi > 0.0) || (hi - lo) / hi < 0.03 {
            return;
        }
        // Each range's speed (share per second) predicts the shares that finish together; move
        // half way there.
        let speeds: Vec<f64> = sc.real_shares.iter().zip(&times).map(|(s, t)| s / t.max(1e-12)).collect();
        let sum: f64 = speeds.iter().sum();
        for (s, v) in sc.real_shares.iter_mut().zip(&speeds) {
            *s = 0.5 * *s + 0.5 * v / sum;
        }
        sc.split_for = None;
    }

    /// Thread t computes contact range t and owns body range t (its sums and its integration).
    /// A body's shares of the slots before its first slot in another thread's range are added
    /// by the contact pass at once, in container order; the later ones in `body_pass`, in
    /// container order after them. Slots are appended in sweep order and bodies are numbered in
    /// space order, so most shares are of the first kind (a cache line that changes core costs
    /// ~220 ns here).
    fn make_deferred(&mut self) {
        let (nb, threads) = (self.bodies.len(), self.threads);
        let ix = &self.interactions;
        let sc = &mut self.scratch;
        sc.body_bounds.clear();
        sc.body_bounds.extend((1..threads).map(|t| nb * t / threads));
        let owner = |b: u32| sc.body_bounds.partition_point(|&cut| cut <= b as usize);
        let range_of = |k: usize| sc.contact_bounds.partition_point(|&cut| cut <= k);
        let mut foreign_from = vec![usize::MAX; nb];
        for k in 0..ix.len() {
            for b in [ix.id1[k], ix.id2[k]] {
                if owner(b) != range_of(k) {
                    foreign_from[b as usize] = foreign_from[b as usize].min(k);
                }
            }
        }
        sc.deferred.clear();
        sc.part_slots.resize(threads, Vec::new());
        sc.part_slots.iter_mut().for_each(Vec::clear);
        for k in 0..ix.len() {
            let mut d = 0;
            for (end, b) in [(END1, ix.id1[k]), (END2, ix.id2[k])] {
                if k >= foreign_from[b as usize] {
                    d |= end;
                    let list = &mut sc.part_slots[owner(b)];
                    if list.last() != Some(&(k as u32)) {
                        list.push(k as u32);
                    }
                }
            }
            sc.deferred.push(d);
        }
    }

    /// YADE's interaction loop, in three passes that give the same numbers as one pass over the
    /// container: each pair's geometry and law read only the start-of-step bodies and the pair's
    /// own slot, so only the force sums onto bodies need container order.
    /// Public for the benchmarks of the contact kernel; a step calls it between the collider and
    /// the integrator.
    pub fn interaction_loop(&mut self) {
        self.in_pool(|s| {
            s.interaction_loop_here();
            if s.threads > 1 {
                s.body_pass(None);
            }
        });
    }

    /// Returns whether the planar kernel ran (every contact force and torque is in the plane).
    fn interaction_loop_here(&mut self) -> bool {
        let n = self.interactions.len();
        let threaded = self.threads > 1;
        let sc = &mut self.scratch;
        sc.fresh.clear();
        sc.fresh.resize(n, false);
        sc.outcome.resize(n, IDLE);
        if threaded {
            sc.forces.resize(n, ContactForces::default());
            sc.moments.resize(n, Vec3::ZERO);
        }
        // Without the setCohesionNow latch, physics is per slot: on several threads it goes into
        // the (parallel) contact pass; on one, its own pass keeps the contact loop lean.
        let physics_here = threaded && !self.set_cohesion_now;
        if !physics_here {
            self.physics_pass();
        }
        if threaded {
            self.refresh_thread_split();
        }
        let planar = self.planar_kernel && !self.track_rotations && crate::planar::is_planar(&self.bodies);
        let ctx = StepContext {
            dt: self.dt,
            iter: self.iter,
            law: self.law,
            track_rotations: self.track_rotations,
            planar,
            physics_here: physics_here.then_some((&self.materials[..], self.detection_factor)),
        };
        let sc = &mut self.scratch;
        let (fl, ml) = (sc.forces.len().min(n), sc.moments.len().min(n));
        let work = ContactWork {
            ix: self.interactions.slots(),
            fresh: &sc.fresh,
            deferred: if threaded { &sc.deferred[..n] } else { &[] },
            outcome: &mut sc.outcome[..n],
            forces: &mut sc.forces[..fl],
            moments: &mut sc.moments[..ml],
        };
        let (kin, sums) = self.bodies.kinematics_and_sums();
        // Thread t: contact range t, with the sums of body range t (see `make_deferred`).
        let contacts = |(mut w, mut sums): (ContactWork<'_>, ForceSums<'_>)| {
            sums.force.fill(Vec3::ZERO);
            sums.torque.fill(Vec3::ZERO);
            contact_pass(&mut w, &kin, &mut sums, &ctx)
        };
        let events = if threaded {
            let slots = split_at_cuts(work, &sc.contact_bounds, ContactWork::split_at);
            let parts: Vec<_> =
                slots.into_iter().zip(split_at_cuts(sums, &sc.body_bounds, ForceSums::split_at)).collect();
            let count = std::sync::atomic::AtomicUsize::new(0);
            let finished = run_parts(parts, |part| {
                count.fetch_add(contacts(part), std::sync::atomic::Ordering::Relaxed);
            });
            self.balance_contact_ranges(&finished);
            count.into_inner()
        } else {
            contacts((work, sums))
        };
        if events > 0 {
            self.record_events();
        }
        planar
    }

    /// Pass 1, in container order: potential pairs that come within reach get their physics, and
    /// bonds are assigned where asked. Rare after the first step; the setCohesionNow latch counts
    /// these calls, so they stay sequential.
    #[inline(never)]
    fn physics_pass(&mut self) {
        const GROUP: usize = 64;
        let all = self.set_cohesion_now;
        for start in (0..self.interactions.len()).step_by(GROUP) {
            let ix = &self.interactions;
            let end = (start + GROUP).min(ix.len());
            let (real, bond) = (&ix.real[start..end], &ix.init_cohesion[start..end]);
            // In container order, as the latch needs.
            for j in set_bits(mask_of(real.iter().zip(bond).map(|(&r, &c)| !r | c | all))) {
                let k = start + j;
                let was_real = self.interactions.real[k];
                let (i1, i2) = (self.interactions.id1[k] as usize, self.interactions.id2[k] as usize);
                let b = &self.bodies;
                if !was_real
                    && !contact::within_detection(
                        b.pos[i1],
                        b.pos[i2],
                        b.radius[i1],
                        b.radius[i2],
                        self.detection_factor,
                    )
                {
                    continue;
                }
                let p = PairState::gather(&self.bodies.kinematics(), i1, i2, true);
                self.physics_functor(k, &p, was_real);
                self.scratch.fresh[k] = !was_real;
            }
        }
    }

    /// Erased slots reset and broken bonds logged, in container order.
    fn record_events(&mut self) {
        for k in 0..self.interactions.len() {
            let outcome = self.scratch.outcome[k];
            let ix = &self.interactions;
            let was_bond = outcome & WAS_BOND != 0;
            let mode = match outcome & (KEPT | ERASED) {
                KEPT => (was_bond && ix.cohesion_broken[k]).then_some(BreakMode::Shear),
                ERASED => was_bond.then_some(BreakMode::Tension),
                _ => None,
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
