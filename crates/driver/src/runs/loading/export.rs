//! A loading run's state between two steps, written in YADE's words for a YADE window
//! (`dempar window`): every sphere's state, every real interaction in container order with its
//! ScGeom6D and CohFrictPhys attributes, the iteration, and what the recorder needs to go on
//! (the bonds at the start, the peak so far). yade-scripts/loading.py.tmpl (`start_window`)
//! builds the scene again from it and sets each value; what it does not get is recomputed by
//! YADE's next step (penetration depth, shear increment, twist, bending) or is of no effect
//! (docs/notes/2026-12-23-yade-from-our-state.md measured which).
//!
//! Floats go through serde_json, whose shortest round-trip form Python's json reads back to
//! the same double; quaternions as (w, x, y, z), the order YADE's Quaternion constructor takes.

use crate::results::loading::Peak;
use dempar_engine::math::Quat;
use dempar_engine::{Simulation, Vec3};
use serde::Serialize;

#[derive(Serialize)]
pub struct WindowState {
    /// `O.iter`: the steps done.
    pub iter: u64,
    /// `O.time`, as the recorder uses it (steps x dt; YADE's own sum of dt is read by nothing).
    pub time: f64,
    pub dt: f64,
    /// The last step of the window.
    pub end: u64,
    pub bonds_initial: usize,
    pub peak: Peak,
    /// The step after which both sides write dump.csv (a diagnosis), if any.
    pub dump_at: Option<u64>,
    /// GlobalStiffnessTimeStepper.previousDt, with density scaling on.
    #[serde(rename = "previousDt", skip_serializing_if = "Option::is_none")]
    pub previous_dt: Option<f64>,
    pub bodies: Vec<BodyState>,
    pub interactions: Vec<InteractionState>,
}

#[derive(Serialize)]
pub struct BodyState {
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    #[serde(rename = "angVel")]
    pub ang_vel: [f64; 3],
    pub ori: [f64; 4],
    pub mass: f64,
    pub inertia: f64,
    #[serde(rename = "blockedDOFs")]
    pub blocked: String,
    /// `state.densityScaling`, with density scaling on.
    #[serde(rename = "densityScaling", skip_serializing_if = "Option::is_none")]
    pub density_scaling: Option<f64>,
}

#[derive(Serialize)]
pub struct InteractionState {
    pub id1: u32,
    pub id2: u32,
    #[serde(rename = "iterMadeReal")]
    pub iter_made_real: u64,
    pub geom: Geom,
    pub phys: Phys,
}

/// ScGeom6D's persistent attributes, by their YADE names.
#[derive(Serialize)]
#[allow(non_snake_case)]
pub struct Geom {
    pub normal: [f64; 3],
    pub contactPoint: [f64; 3],
    pub initialOrientation1: [f64; 4],
    pub initialOrientation2: [f64; 4],
}

/// CohFrictPhys's attributes, by their YADE names (the generated script sets each one).
#[derive(Serialize)]
#[allow(non_snake_case)]
pub struct Phys {
    pub kn: f64,
    pub ks: f64,
    pub kr: f64,
    pub ktw: f64,
    pub tangensOfFrictionAngle: f64,
    pub maxRollPl: f64,
    pub maxTwistPl: f64,
    pub momentRotationLaw: bool,
    pub normalAdhesion: f64,
    pub shearAdhesion: f64,
    pub fragile: bool,
    pub cohesionBroken: bool,
    pub initCohesion: bool,
    pub cohesionDisablesFriction: bool,
    pub unp: f64,
    pub unpMax: f64,
    pub normalForce: [f64; 3],
    pub shearForce: [f64; 3],
    pub moment_twist: [f64; 3],
    pub moment_bending: [f64; 3],
}

fn v(a: Vec3) -> [f64; 3] {
    [a.x, a.y, a.z]
}

fn q(a: Quat) -> [f64; 4] {
    [a.w, a.x, a.y, a.z]
}

/// The state of `sim` (spheres only: a window refuses walls), its real interactions in order.
pub fn window_state(sim: &Simulation, end: u64, bonds_initial: usize, peak: Peak) -> WindowState {
    let b = sim.bodies();
    let scaled = sim.settings.density_scaling.is_some();
    let bodies = (0..b.len())
        .map(|i| BodyState {
            pos: v(b.pos[i]),
            vel: v(b.vel[i]),
            ang_vel: v(b.ang_vel[i]),
            ori: q(b.ori[i]),
            mass: b.mass[i],
            inertia: b.inertia[i],
            blocked: b.blocked[i].letters(),
            density_scaling: scaled.then(|| b.density_scaling[i]),
        })
        .collect();
    let ix = sim.interactions();
    let interactions = (0..ix.len())
        .filter(|&k| ix.real[k])
        .map(|k| InteractionState {
            id1: ix.id1[k],
            id2: ix.id2[k],
            iter_made_real: ix.iter_made_real[k],
            geom: Geom {
                normal: v(ix.normal[k]),
                contactPoint: v(ix.contact_point[k]),
                initialOrientation1: q(ix.init_ori1[k]),
                initialOrientation2: q(ix.init_ori2[k]),
            },
            phys: Phys {
                kn: ix.kn[k],
                ks: ix.ks[k],
                kr: ix.kr[k],
                ktw: ix.ktw[k],
                tangensOfFrictionAngle: ix.tan_friction[k],
                maxRollPl: ix.max_roll_pl[k],
                maxTwistPl: ix.max_twist_pl[k],
                momentRotationLaw: ix.moment_rotation_law[k],
                normalAdhesion: ix.normal_adhesion[k],
                shearAdhesion: ix.shear_adhesion[k],
                fragile: ix.fragile[k],
                cohesionBroken: ix.cohesion_broken[k],
                initCohesion: ix.init_cohesion[k],
                cohesionDisablesFriction: ix.cohesion_disables_friction[k],
                unp: ix.unp[k],
                unpMax: ix.unp_max[k],
                normalForce: v(ix.normal_force[k]),
                shearForce: v(ix.shear_force[k]),
                moment_twist: v(ix.moment_twist[k]),
                moment_bending: v(ix.moment_bending[k]),
            },
        })
        .collect();
    WindowState {
        iter: sim.iter(),
        time: sim.iter() as f64 * sim.settings.dt,
        dt: sim.settings.dt,
        end,
        bonds_initial,
        peak,
        dump_at: None,
        previous_dt: scaled.then(|| sim.stepper().previous_dt),
        bodies,
        interactions,
    }
}
