//! Specimens of the paper: gradings, random packings in one layer (2D) or in 3D, the prism and
//! dog-bone shapes, phases, and the initial bond list.

pub mod contacts;
pub mod grading;
mod grid;
pub mod pack;
mod relax;
pub mod rng;
pub mod shape;

pub use contacts::{bond_pairs, contact_radii, overlap_stats, remove_overlaps, OverlapStats};
pub use grading::Grading;
pub use pack::{estimate_count, generate, PackingStats, Phase, Relaxation, Specimen, SpecimenError, SpecimenParams};
pub use shape::Shape;

#[cfg(test)]
mod tests;
