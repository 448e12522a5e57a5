//! One explicit step pipeline, in YADE's engine order (docs/model.md 1.1): reset forces, collider (when
//! activated), interaction loop (geometry, physics, law per pair in container order), external
//! loads, integrator, then `iter += 1`.

mod bonding;
#[cfg(feature = "serde")]
pub mod checkpoint;
mod contact_loop;
mod physics;
mod shares;
mod threads;

pub use bonding::{BondCohesion, BondStart};

use contact_loop::{contact_pass, ContactWork, LeftShare};
use physics::{CohesionLatch, Materials, SlotPhysics};

use crate::collide::Collider;
use crate::density_scaling::{self, StepperState, StiffnessSums};
use crate::integrate::{BodyRange, Leapfrog};
use crate::interactions::Interactions;
use crate::material::CohFrictMaterial;
use crate::math::Vec3;
use crate::parallel::{run_parts, split_at_cuts};
use crate::scene::{Bodies, ExternalLoad, ForceSums, SphereSpec};
use crate::settings::{LawSettings, Settings};
use crate::wall::{WallSpec, WallView, Walls};

/// How a bond ended.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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

#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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

/// One sphere's state, as `Simulation::body` gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyState {
    pub pos: nalgebra::Vector3<f64>,
    pub vel: nalgebra::Vector3<f64>,
    pub ang_vel: nalgebra::Vector3<f64>,
    pub ori: nalgebra::UnitQuaternion<f64>,
    pub force: nalgebra::Vector3<f64>,
    pub torque: nalgebra::Vector3<f64>,
}

/// A scene and its stepping. Its bodies, walls, interactions, loads and breaks are read through
/// views (`bodies()`, ...) and changed only by the named mutations below, so that what a step
/// caches about them between steps (`planar_known`, the collider's bounds) is kept right where
/// they change, not re-checked at every entry point.
pub struct Simulation {
    /// What the scene is run with (YADE's attributes); the caller may change them between steps
    /// (nothing is cached from them across steps).
    pub settings: Settings,
    pub(crate) bodies: Bodies,
    /// Walls, bodies `bodies.len()..` (see `add_wall`).
    pub(crate) walls: Walls,
    pub(crate) interactions: Interactions,
    /// Constant forces and torques (ForceEngine / TorqueEngine).
    pub(crate) loads: Vec<ExternalLoad>,
    /// Bonds broken so far, in the order they broke.
    pub(crate) breaks: Vec<BondBreak>,
    /// Fixed at construction: what each body is made of decides the run-wide choices below.
    materials: Vec<CohFrictMaterial>,
    collider: Collider,
    /// Number of completed steps (YADE's `O.iter`).
    iter: u64,
    cohesion_now: CohesionLatch,
    /// Run-wide: does any material use the moment law? Decided once from the materials, which
    /// cannot change afterwards.
    track_rotations: bool,
    /// Per-slot scratch of one step's interaction loop (kept to avoid reallocating).
    scratch: LoopScratch,
    /// The bodies are planar without looking: the last step moved them with the planar
    /// integrator (which leaves every out-of-plane component as it was) and nothing has changed
    /// them since (cleared by the mutations of bodies).
    planar_known: bool,
    /// Worker threads for the collider's, contact and integration passes; None: this thread
    /// only.
    team: Option<crate::team::Team>,
    threads: usize,
    /// The team's threads that have computed a part of a contact pass (bit i: thread i).
    workers_seen: u64,
    /// GlobalStiffnessTimeStepper's memory, with density scaling on (`settings.density_scaling`).
    stepper: StepperState,
    /// The stepper's per-body sums (scratch).
    stiffness: StiffnessSums,
}

/// One step's per-slot results, passed from the contact pass to the accumulation pass.
#[derive(Clone, Debug, Default)]
struct LoopScratch {
    /// Became real in this step's physics pass.
    fresh: Vec<bool>,
    /// `IDLE`, `KEPT` or `ERASED`, with `WAS_BOND` when it was a bond before the law ran. Written
    /// for every wall slot, and for a sphere slot only with an event for `record_events` (a kept
    /// sphere slot that did not break reads `IDLE`, as nothing else reads it).
    outcome: Vec<u8>,
    /// On several threads, each thread's kept contacts with a deferred end, in container order
    /// (the threads' ranges ascend, so the lists in turn are too).
    left: Vec<Vec<LeftShare>>,
    /// On several threads: which contact shares are added by the bodies' pass (`shares`).
    shares: shares::DeferredShares,
    /// On several threads: where the ranges of bodies end (`threads - 1` cuts).
    body_bounds: Vec<usize>,
    /// On several threads: `body_cuts`'s columns, kept between splits.
    body_cut: threads::BodyCutScratch,
    /// On several threads: where the contact pass's ranges of slots end (at `real_shares` of
    /// the real slots).
    contact_bounds: Vec<usize>,
    /// On several threads: each contact range's share of the real slots, balanced by timing.
    real_shares: Vec<f64>,
    /// On several threads: when each contact range finished, summed since the last balancing.
    finish_times: Vec<f64>,
    finish_steps: u32,
    /// What the split was made for: the container's layout changes, slots, bodies, threads.
    split_for: Option<(u64, usize, usize, usize)>,
    /// Splits made from the whole container, and followed through its changes.
    splits_made: u64,
    splits_followed: u64,
}

const IDLE: u8 = 0;
const KEPT: u8 = 1;
const ERASED: u8 = 2;
const WAS_BOND: u8 = 4;
/// In a `LeftShare`'s ends: its moment is the moment law's.
const HAS_MOMENT: u8 = 8;
/// An event for `record_events`: erased, or a bond broken in shear.
const EVENT: u8 = 16;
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
    /// The last step took the planar kernel too, and nothing has changed the bodies or the
    /// slots since (`planar_known`): then every real sphere slot that is not new holds the out-of-plane parts the planar geometry writes (the contact point's
    /// z is its first body's, which a planar step does not move; the normal's z is +0), and
    /// they are not written again (see `planar::geometry4`).
    planar_z_kept: bool,
    /// The physics of new contacts and of bonds to assign is made in the contact pass, by each
    /// thread for its range (no setCohesionNow latch to count calls in order); otherwise the
    /// physics pass made it.
    physics_here: Option<(&'a [CohFrictMaterial], f64)>,
    walls: WallView<'a>,
}

impl Simulation {
    pub fn new(materials: Vec<CohFrictMaterial>, spheres: &[SphereSpec], settings: Settings) -> Self {
        let mut bodies = Bodies::default();
        for s in spheres {
            bodies.push(s, &materials);
        }
        let track_rotations = materials.iter().any(|m| m.moment_rotation_law);
        Simulation {
            settings,
            walls: Walls { first: bodies.len(), ..Default::default() },
            bodies,
            interactions: Interactions::default(),
            loads: Vec::new(),
            breaks: Vec::new(),
            materials,
            collider: Collider::default(),
            iter: 0,
            cohesion_now: CohesionLatch::default(),
            track_rotations,
            scratch: LoopScratch::default(),
            planar_known: false,
            team: None,
            threads: 1,
            workers_seen: 0,
            stepper: StepperState::default(),
            stiffness: StiffnessSums::default(),
        }
    }

    pub fn materials(&self) -> &[CohFrictMaterial] {
        &self.materials
    }

    /// The spheres' columns, bodies `0..bodies().len()`.
    pub fn bodies(&self) -> &Bodies {
        &self.bodies
    }

    /// The walls, bodies `walls().first..`.
    pub fn walls(&self) -> &Walls {
        &self.walls
    }

    /// The interaction container, in YADE's order.
    pub fn interactions(&self) -> &Interactions {
        &self.interactions
    }

    /// The constant forces and torques added every step.
    pub fn loads(&self) -> &[ExternalLoad] {
        &self.loads
    }

    /// The bonds broken so far, in the order they broke.
    pub fn breaks(&self) -> &[BondBreak] {
        &self.breaks
    }

    /// Replaces the constant loads (YADE: ForceEngine / TorqueEngine), added from the next step.
    pub fn set_loads(&mut self, loads: Vec<ExternalLoad>) {
        assert!(loads.iter().all(|l| l.body < self.bodies.len()), "a load on a body that is not a sphere");
        self.loads = loads;
    }

    /// Replaces the interaction container with `ix`, one taken from this simulation
    /// (`interactions().clone()`) and perhaps edited: for benchmarks that time one pass again
    /// from the same state, and tests that give a slot a state of their own. What the step
    /// caches of the container (its pair index, the threads' split) and of the slots' geometry
    /// (`planar_known`) is made again.
    pub fn set_interactions(&mut self, ix: &Interactions) {
        self.interactions.clone_from(ix);
        self.interactions.rebuild_index();
        self.collider.untrack();
        self.scratch.split_for = None;
        self.planar_known = false;
    }

    /// Sets sphere `id`'s velocity (YADE: `b.state.vel = ...` between runs).
    pub fn set_velocity(&mut self, id: usize, vel: Vec3) {
        self.bodies.vel[id] = vel;
        self.planar_known = false;
    }

    /// Sets sphere `id`'s blocked degrees of freedom (YADE: `b.state.blockedDOFs`).
    pub fn set_blocked(&mut self, id: usize, blocked: crate::scene::BlockedDofs) {
        self.bodies.blocked[id] = blocked;
        self.planar_known = false;
    }

    /// Moves spheres: `place(id, &mut position)` for each (YADE: `b.state.pos = ...` between
    /// runs). As in YADE, the collider learns of it when the next step's move finds a body
    /// beyond its margin.
    pub fn move_bodies(&mut self, mut place: impl FnMut(usize, &mut Vec3)) {
        for (id, p) in self.bodies.pos.iter_mut().enumerate() {
            place(id, p);
        }
        self.planar_known = false;
    }

    /// Completed steps (YADE's `O.iter`).
    pub fn iter(&self) -> u64 {
        self.iter
    }

    /// Whether the last step took the planar kernel (for tests and diagnostics; see `planar`).
    pub fn last_step_was_planar(&self) -> bool {
        self.planar_known
    }

    /// GlobalStiffnessTimeStepper's memory (read with density scaling on).
    pub fn stepper(&self) -> &StepperState {
        &self.stepper
    }

    /// The broad phase, for diagnostics (how often it ran).
    pub fn collider(&self) -> &Collider {
        &self.collider
    }

    /// Whether the collider sorts a one-layer scene's z bounds at every run, as YADE does, instead
    /// of only when a pair could come of it (`Collider::run`); the pairs are the same either way.
    pub fn set_collider_sorts_z_always(&mut self, always: bool) {
        self.collider.sort_z_always = always;
    }

    /// Runs the per-slot and per-body passes of each step on `threads` threads. The results do
    /// not depend on it: every slot and every body is computed alone, and the force sums onto
    /// bodies stay in container order on one thread.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), String> {
        self.team = if threads <= 1 { None } else { Some(crate::team::Team::new(threads).map_err(|e| e.to_string())?) };
        self.threads = threads.max(1);
        self.workers_seen = 0;
        Ok(())
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    /// How many threads have computed a part of a step's contact pass so far: measured, not
    /// the number asked for (1 on one thread, where there is no team).
    pub fn threads_seen(&self) -> usize {
        if self.team.is_none() {
            return 1;
        }
        self.workers_seen.count_ones() as usize
    }

    /// On several threads, how often the threads' split was made from the whole container and
    /// how often it followed the container's changes (`shares`), so far.
    pub fn thread_splits(&self) -> (u64, u64) {
        (self.scratch.splits_made, self.scratch.splits_followed)
    }

    /// Appends a wall (YADE: `O.bodies.append(utils.wall(...))` after all spheres). Returns its
    /// body id: the number of spheres plus the number of walls before it. Its contacts, found
    /// by the collider from the next step on, go into the same container as the spheres'; its
    /// reactions are summed in `walls.force` and `walls.torque`.
    pub fn add_wall(&mut self, spec: &WallSpec) -> usize {
        self.walls.first = self.bodies.len();
        self.walls.push(spec)
    }

    /// The force and torque of this step's contacts on body `id`, sphere or wall (YADE's
    /// `O.forces.f(id)`, `O.forces.t(id)`).
    pub fn force_on(&self, id: usize) -> (Vec3, Vec3) {
        if self.walls.is_wall(id) {
            let w = id - self.walls.first;
            (self.walls.force[w], self.walls.torque[w])
        } else {
            (self.bodies.force[id], self.bodies.torque[id])
        }
    }

    /// Sphere `id`'s state in nalgebra's types, for callers of the engine (copied out of the
    /// columns, exactly). Its force and torque are those of the last step's contacts and loads.
    pub fn body(&self, id: usize) -> BodyState {
        let b = &self.bodies;
        BodyState {
            pos: b.pos[id].into(),
            vel: b.vel[id].into(),
            ang_vel: b.ang_vel[id].into(),
            ori: b.ori[id].into(),
            force: b.force[id].into(),
            torque: b.torque[id].into(),
        }
    }

    pub fn step(&mut self) {
        self.run(1);
    }

    /// `steps` steps, the same as calling `step` that many times; on several threads it installs
    /// the team once for all of them.
    pub fn run(&mut self, steps: u64) {
        self.with_team(|s| (0..steps).for_each(|_| s.step_here()));
    }

    /// `run(steps)` with `observe` shown the state after each step, as a YADE engine placed
    /// after the integrator sees it (this step's forces, the moved bodies). It may only read, so
    /// that the steps inside one run keep what `run` saves between them.
    pub fn run_observed(&mut self, steps: u64, mut observe: impl FnMut(&Simulation)) {
        self.with_team(|s| {
            for _ in 0..steps {
                s.step_here();
                observe(s);
            }
        });
    }

    /// Runs `f` with the team (if any) installed: this thread forks the step's parallel regions
    /// to it and works on a share of each itself (`parallel::run_parts`).
    fn with_team(&mut self, f: impl FnOnce(&mut Self)) {
        match self.team.take() {
            None => f(self),
            Some(team) => {
                team.install(|| f(self));
                self.team = Some(team);
            }
        }
    }

    fn step_here(&mut self) {
        let threaded = self.threads > 1;
        if self.collider.must_run(self.bodies.len() + self.walls.len()) {
            // Each thread boxes the bodies it moved (see `collide::boxes`).
            if threaded {
                self.collider.body_cuts.clone_from(&self.scratch.body_bounds);
            } else {
                self.collider.body_cuts.clear();
            }
            self.collider.run(&self.bodies, &self.walls, &mut self.interactions, &self.settings, self.iter);
        }
        let planar_forces = self.interaction_loop_here()
            && self.settings.gravity.z == 0.0
            && self.loads.iter().all(|l| l.force.z == 0.0 && l.torque.x == 0.0 && l.torque.y == 0.0);
        // GlobalStiffnessTimeStepper, between the interaction loop and the integrator: this
        // step's contacts give each body its scale, and the integrator (and the walls) move
        // with the step it sets (the geometry above used the one before).
        let scaling = self.settings.density_scaling;
        if let Some(ds) = scaling.filter(|d| d.runs_at(self.iter, self.stepper.computed_once)) {
            let (stepper, sums) = (&mut self.stepper, &mut self.stiffness);
            self.settings.dt =
                density_scaling::run(&ds, stepper, sums, &mut self.bodies, &self.interactions, &self.materials);
        }
        let lf = Leapfrog {
            dt: self.settings.dt,
            gravity: self.settings.gravity,
            damping: self.settings.damping,
            orientations: self.settings.integrate_orientations || self.track_rotations,
            planar: planar_forces,
            scaled: scaling.is_some(),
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
        let walls_moved = self.move_walls();
        self.collider.run_requested |= moved | walls_moved;
        self.planar_known = planar_forces;
        self.iter += 1;
    }

    /// NewtonIntegrator on the walls: fixed, so each moves with its velocity (`x += v dt`).
    /// Returns whether one left its collider margin.
    fn move_walls(&mut self) -> bool {
        let (dt, w) = (self.settings.dt, &mut self.walls);
        let (refs, sweeps) = self.collider.margins(w.first, w.len());
        let mut moved = false;
        for i in 0..w.len() {
            w.pos[i] = w.pos[i] + w.vel[i] * dt;
            if let (Some(&x0), Some(&sweep)) = (refs.get(i), sweeps.get(i)) {
                moved |= crate::collide::beyond_margin(w.pos[i], x0, sweep);
            }
        }
        moved
    }

    /// YADE's interaction loop, in three passes that give the same numbers as one pass over the
    /// container: each pair's geometry and law read only the start-of-step bodies and the pair's
    /// own slot, so only the force sums onto bodies need container order.
    /// Public for the benchmarks of the contact kernel; a step calls it between the collider and
    /// the integrator.
    pub fn interaction_loop(&mut self) {
        self.with_team(|s| {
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
        // Without the setCohesionNow latch, physics is per slot: on several threads each thread
        // makes its range's (in `contact_pass`); on one, its own pass.
        let physics_here = threaded && !self.cohesion_now.set;
        // (From the start-of-step state, which the physics pass does not change.)
        let planar = self.settings.planar_kernel
            && !self.track_rotations
            && (self.planar_known || crate::planar::is_planar(&self.bodies))
            && self.walls.in_plane();
        let sc = &mut self.scratch;
        sc.outcome.resize(n, IDLE);
        sc.left.resize_with(if threaded { self.threads } else { 0 }, Vec::new);
        if physics_here {
            // Each thread's physics writes its range's flags.
            sc.fresh.resize(n, false);
        } else {
            sc.fresh.clear();
            sc.fresh.resize(n, false);
            self.physics_pass(planar);
        }
        if threaded {
            self.refresh_thread_split();
        }
        // ForceResetter for the walls (the spheres' sums are reset by their contact range).
        self.walls.force.fill(Vec3::ZERO);
        self.walls.torque.fill(Vec3::ZERO);
        let Walls { first, pos, vel, axis, sense, material, force: wall_force, torque: wall_torque } = &mut self.walls;
        let walls = WallView { first: *first, pos, vel, axis, sense, material };
        let ctx = StepContext {
            dt: self.settings.dt,
            iter: self.iter,
            law: self.settings.law,
            track_rotations: self.track_rotations,
            planar,
            planar_z_kept: planar && self.planar_known,
            physics_here: physics_here.then_some((&self.materials[..], self.settings.detection_factor)),
            walls,
        };
        let sc = &mut self.scratch;
        let work = ContactWork {
            ix: self.interactions.slots(),
            fresh: &mut sc.fresh[..n],
            deferred: if threaded { &sc.shares.deferred[..n] } else { &[] },
            outcome: &mut sc.outcome[..n],
            left: None,
        };
        // On several threads the walls' shares are deferred (see `add_wall_shares`).
        let mut wall_sums = ForceSums { first: *first, force: wall_force, torque: wall_torque };
        let (kin, sums) = self.bodies.kinematics_and_sums();
        // Thread t: contact range t, with the sums of body range t (see `shares`).
        let contacts = |(mut w, mut sums): (ContactWork<'_>, ForceSums<'_>), wall_sums: &mut ForceSums<'_>| {
            sums.force.fill(Vec3::ZERO);
            sums.torque.fill(Vec3::ZERO);
            contact_pass(&mut w, &kin, &mut sums, wall_sums, &ctx)
        };
        let events = if threaded {
            let mut slots = split_at_cuts(work, &sc.contact_bounds, ContactWork::split_at);
            for (part, list) in slots.iter_mut().zip(sc.left.iter_mut()) {
                list.clear();
                part.left = Some(list);
            }
            let parts: Vec<_> =
                slots.into_iter().zip(split_at_cuts(sums, &sc.body_bounds, ForceSums::split_at)).collect();
            let count = std::sync::atomic::AtomicUsize::new(0);
            let first_wall = wall_sums.first;
            let (finished, workers) = run_parts(parts, |part| {
                let mut none = ForceSums { first: first_wall, force: &mut [], torque: &mut [] };
                count.fetch_add(contacts(part, &mut none), std::sync::atomic::Ordering::Relaxed);
            });
            self.workers_seen |= workers;
            self.balance_contact_ranges(&finished);
            self.add_wall_shares();
            count.into_inner()
        } else {
            contacts((work, sums), &mut wall_sums)
        };
        if events > 0 {
            self.record_events();
        }
        planar
    }

    /// Erased slots reset and broken bonds logged, in container order.
    fn record_events(&mut self) {
        let outcomes = &self.scratch.outcome[..self.interactions.len()];
        // Eight slots at a time past those with no event (most of them).
        const EVENTS8: u64 = u64::from_ne_bytes([EVENT; 8]);
        let mut next = 0;
        while next < outcomes.len() {
            let k = next;
            if let Some(eight) = outcomes.get(k..k + 8) {
                if u64::from_ne_bytes(eight.try_into().unwrap()) & EVENTS8 == 0 {
                    next += 8;
                    continue;
                }
            }
            next += 1;
            let outcome = outcomes[k];
            if outcome & EVENT == 0 {
                continue;
            }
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

    /// What YADE 2023.02a's `O.save` then `O.load` leave of a simulation, as measured on its
    /// checkpoints: only the real interactions, in their container order (the potential ones
    /// are not saved), and a collider that starts again with a full sort and sweep at the next
    /// step, as at step 0. Applied at the steps where a YADE run resumed, it keeps our run
    /// comparable with that run bit for bit past the resume.
    pub fn reload_as_yade(&mut self) {
        self.interactions.keep_only_real();
        self.collider.restart();
        // The stepper's computedOnce is not saved: it runs at the next step whatever its interval.
        self.stepper.computed_once = false;
    }

    /// What a YADE 2023.02a scene built again from this state by a generated script has (the
    /// windows of `dempar window`): the real interactions only, as after `reload_as_yade`, but
    /// bodies with no bound, so the collider's first run gives every body a new box with the
    /// smallest sweep (`Collider::forget`). Measured: with the sweep history kept, our first
    /// collider run of a small tension window made 702 pairs where YADE's made 594.
    pub fn rebuild_as_yade(&mut self) {
        self.interactions.keep_only_real();
        self.collider.forget();
        // A new stepper, given the bodies' scales and previousDt, but not computedOnce.
        self.stepper.computed_once = false;
    }
}
