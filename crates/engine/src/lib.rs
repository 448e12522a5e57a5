//! dempar's discrete-element engine: rigid spheres bonded by YADE 2023.02a's cohesive-frictional
//! contact law, implemented from `docs/model.md` so that a scene run here and in
//! YADE gives the same numbers, bit for bit on small scenes.
//!
//! The engine has no I/O; the driver crate reads cases and writes results.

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
