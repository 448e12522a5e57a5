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

/// A point or displacement of the specimen code: nalgebra's vector. Its norms are taken by
/// [`norm`] and [`squared_norm`], which add the squares as x² + (y² + z²), the order every
/// recorded specimen (and its stamp) was made with, where nalgebra's own `norm` adds left to
/// right and can differ in the last bit.
pub type Point = nalgebra::Vector3<f64>;

/// x² + (y² + z²).
#[inline]
pub fn squared_norm(v: &Point) -> f64 {
    v.x * v.x + (v.y * v.y + v.z * v.z)
}

/// The square root of [`squared_norm`].
#[inline]
pub fn norm(v: &Point) -> f64 {
    squared_norm(v).sqrt()
}

#[cfg(test)]
mod tests;
