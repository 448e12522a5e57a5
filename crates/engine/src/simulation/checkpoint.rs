//! A simulation's whole state between two steps, to save and to resume from: what the next steps
//! read (bodies, walls, the interaction container in its order, the collider's sorted bounds and
//! sweep margins, the setCohesionNow latch, the settings, the iteration, the break log). The
//! materials, the threads and the step's scratch are not in it: a resumed simulation is built
//! from the same case, then given the state, and goes on bit for bit (tests/determinism.rs).

use super::{physics::CohesionLatch, BondBreak, Simulation};
use crate::collide::Collider;
use crate::density_scaling::StepperState;
use crate::interactions::Interactions;
use crate::scene::{Bodies, ExternalLoad};
use crate::settings::Settings;
use crate::wall::Walls;

/// The state, borrowed for writing (`Simulation::state`).
#[derive(serde::Serialize)]
pub struct StateRef<'a> {
    bodies_count: usize,
    walls_count: usize,
    iter: u64,
    settings: &'a Settings,
    bodies: &'a Bodies,
    walls: &'a Walls,
    interactions: &'a Interactions,
    loads: &'a [ExternalLoad],
    breaks: &'a [BondBreak],
    collider: &'a Collider,
    cohesion_now: &'a CohesionLatch,
    planar_known: bool,
    stepper: &'a StepperState,
}

/// The state, read back (the same fields as `StateRef`).
#[derive(serde::Deserialize)]
pub struct State {
    bodies_count: usize,
    walls_count: usize,
    iter: u64,
    settings: Settings,
    bodies: Bodies,
    walls: Walls,
    interactions: Interactions,
    loads: Vec<ExternalLoad>,
    breaks: Vec<BondBreak>,
    collider: Collider,
    cohesion_now: CohesionLatch,
    planar_known: bool,
    /// (Absent from checkpoints written before density scaling existed: then never run.)
    #[serde(default)]
    stepper: StepperState,
}

impl State {
    /// The iteration it was saved at.
    pub fn iter(&self) -> u64 {
        self.iter
    }
}

impl Simulation {
    /// Everything the next steps read, for a checkpoint.
    pub fn state(&self) -> StateRef<'_> {
        StateRef {
            bodies_count: self.bodies.len(),
            walls_count: self.walls.len(),
            iter: self.iter,
            settings: &self.settings,
            bodies: &self.bodies,
            walls: &self.walls,
            interactions: &self.interactions,
            loads: &self.loads,
            breaks: &self.breaks,
            collider: &self.collider,
            cohesion_now: &self.cohesion_now,
            planar_known: self.planar_known,
            stepper: &self.stepper,
        }
    }

    /// Replaces this simulation's state (one built from the same scene) with `s`. Refused when
    /// the body or wall counts differ: then it is another scene's.
    pub fn resume(&mut self, s: State) -> Result<(), String> {
        if s.bodies_count != self.bodies.len() || s.walls_count != self.walls.len() {
            return Err(format!(
                "the checkpoint has {} spheres and {} walls, this scene {} and {}",
                s.bodies_count,
                s.walls_count,
                self.bodies.len(),
                self.walls.len()
            ));
        }
        if s.bodies.pos.len() != s.bodies_count || s.walls.pos.len() != s.walls_count {
            return Err("the checkpoint's columns are not as long as its counts".into());
        }
        self.iter = s.iter;
        self.settings = s.settings;
        self.bodies = s.bodies;
        let n = self.bodies.len();
        self.bodies.density_scaling.resize(n, -1.0);
        self.walls = s.walls;
        self.interactions = s.interactions;
        self.interactions.rebuild_index();
        self.loads = s.loads;
        self.breaks = s.breaks;
        self.collider = s.collider;
        self.cohesion_now = s.cohesion_now;
        self.planar_known = s.planar_known;
        self.stepper = s.stepper;
        // The step's scratch (and the thread split cached in it) is made again.
        self.scratch = Default::default();
        Ok(())
    }
}
