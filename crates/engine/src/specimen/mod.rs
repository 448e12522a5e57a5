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
pub use pack::{
    estimate_count, generate, generate_watched, PackingStats, Progress, Relaxation, SpecimenError, SpecimenParams,
    Stopped,
};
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

/// A packing: each sphere's centre, radius and phase (the generator's output, in columns).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Specimen {
    pub pos: Vec<Point>,
    pub radius: Vec<f64>,
    pub phase: Vec<Phase>,
}

impl Specimen {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
}

/// What a sphere is in the three-phase model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Phase {
    Aggregate,
    Matrix,
    /// Aggregate carrying a one-layer interfacial transitional zone (the zone acts in its
    /// contacts with the matrix).
    Itz,
}

impl Phase {
    pub const ALL: [Phase; 3] = [Phase::Aggregate, Phase::Matrix, Phase::Itz];

    pub fn name(self) -> &'static str {
        match self {
            Phase::Aggregate => "aggregate",
            Phase::Matrix => "matrix",
            Phase::Itz => "itz",
        }
    }

    pub fn parse(s: &str) -> Option<Phase> {
        Phase::ALL.into_iter().find(|p| p.name() == s)
    }
}
