//! What a simulation is run with: YADE's engine and functor attributes, set by the caller and
//! read by the step. Apart from the state (bodies, interactions, iteration) and from the step's
//! scratch, as a physics library keeps its integration parameters apart from its state sets.
//!
//! Every default here is YADE 2023.02a's; the driver's case file takes its defaults from these.

use crate::math::Vec3;

/// The scene-wide settings of one simulation.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// `O.dt` (s).
    pub dt: f64,
    /// NewtonIntegrator.gravity.
    pub gravity: Vec3,
    /// NewtonIntegrator.damping: the non-viscous (Cundall) damping, 0.2 by default.
    pub damping: f64,
    pub law: LawSettings,
    /// InsertionSortCollider.verletDist: negative means that factor of the smallest radius.
    pub verlet_dist: f64,
    /// Ig2 interactionDetectionFactor, for pairs that are not real yet.
    pub detection_factor: f64,
    /// Bo1_Sphere_Aabb.aabbEnlargeFactor (<= 0 means 1).
    pub aabb_enlarge_factor: f64,
    /// Integrate orientations even without the moment law, which alone reads them (true, as
    /// YADE; a run that records no orientation can turn it off).
    pub integrate_orientations: bool,
    /// Take the planar kernel when the scene allows it (true; false only to measure what it saves).
    pub planar_kernel: bool,
    /// GlobalStiffnessTimeStepper with density scaling, and NewtonIntegrator.densityScaling
    /// (off by default, as in YADE). Absent from checkpoints written before it existed.
    #[cfg_attr(feature = "serde", serde(default))]
    pub density_scaling: Option<crate::density_scaling::DensityScaling>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            dt: 1e-8,
            gravity: Vec3::ZERO,
            damping: 0.2,
            law: LawSettings::default(),
            verlet_dist: -0.5,
            detection_factor: 1.0,
            aabb_enlarge_factor: -1.0,
            integrate_orientations: true,
            planar_kernel: true,
            density_scaling: None,
        }
    }
}

/// Options of the contact law and of the physics functor, named after YADE's attributes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct LawSettings {
    /// Law2.always_use_moment_law.
    pub always_use_moment_law: bool,
    /// Law2.useIncrementalForm.
    pub use_incremental_form: bool,
    /// Ip2.setCohesionOnNewContacts.
    pub cohesion_on_new_contacts: bool,
}

/// Per-bond options that YADE can only set on a physics after it exists.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct BondSettings {
    /// unpMax: 0 by default (docs/model.md, trap 3), which erases a non-fragile bond at its first yield.
    pub unp_max: f64,
    pub cohesion_disables_friction: bool,
}

impl Default for BondSettings {
    fn default() -> Self {
        BondSettings { unp_max: 0.0, cohesion_disables_friction: false }
    }
}
