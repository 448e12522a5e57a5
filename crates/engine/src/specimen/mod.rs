//! Specimens of the paper: gradings, random packings in one layer (2D) or in 3D, the prism and
//! dog-bone shapes, phases, and the initial bond list.

pub mod grading;
pub mod pack;
pub mod rng;
pub mod shape;

pub use grading::Grading;
pub use pack::{
    bond_pairs, contact_radii, estimate_count, generate, overlap_stats, remove_overlaps, OverlapStats, PackingStats,
    Phase, Relaxation, Specimen, SpecimenError, SpecimenParams,
};
pub use shape::Shape;
