//! dempar's discrete-element engine: rigid spheres bonded by YADE 2023.02a's cohesive-frictional
//! contact law, implemented from `docs/model.md` so that a scene run here and in
//! YADE gives the same numbers, bit for bit on small scenes.
//!
//! The engine has no I/O; the driver crate reads cases and writes results.

// `!(a > b)` on floats is meant: a NaN takes the branch that YADE's `if (a > b)` leaves it in,
// or fails a check of the input (a `partial_cmp` would hide which way it goes).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod collide;
pub mod contact;
pub mod density_scaling;
pub mod geometry4;
pub mod integrate;
pub mod interactions;
pub mod isa;
pub mod lanes;
pub mod material;
pub mod math;
pub mod parallel;
pub mod planar;
pub mod scene;
pub mod settings;
pub mod simulation;
pub mod specimen;
pub mod stability;
pub mod stdsort;
pub mod team;
pub mod wall;

pub use material::CohFrictMaterial;
pub use math::{Quat, Vec3};
/// The linear-algebra crate of the public API, re-exported so that callers use the same version.
pub use nalgebra;
pub use scene::{BlockedDofs, ExternalLoad, SphereMass, SphereSpec};
pub use settings::{BondSettings, LawSettings, Settings};
pub use simulation::{BodyState, BondBreak, BondCohesion, BondStart, BreakMode, Simulation};
pub use wall::{FrictMaterial, WallSpec, Walls};
