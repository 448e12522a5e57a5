//! How a run is judged: the trajectory comparison, a boundary stress, a closed form, the
//! loading metrics' tolerances.

use super::default_true;
use serde::{Deserialize, Serialize};

use std::collections::BTreeMap;

/// How the two engines' traces are judged.
#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CompareEntry {
    /// Largest relative difference allowed in any traced quantity (0: bit for bit).
    #[serde(default)]
    pub trajectory_rel_tol: f64,
    /// Whether the trajectory comparison decides the verdict (otherwise it is reported only).
    #[serde(default = "default_true")]
    pub require_trajectory: bool,
    /// A boundary stress `-sum(f[axis] over bodies)/area` compared step by step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boundary_stress: Option<BoundaryStressEntry>,
    /// Loading tests: tolerances that replace the defaults of `case::tolerances`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub tolerances: BTreeMap<String, f64>,
    /// A closed-form check of the run, besides the comparison of the two engines.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub closed_form: Option<ClosedFormEntry>,
}

impl Default for CompareEntry {
    fn default() -> Self {
        CompareEntry {
            trajectory_rel_tol: 0.0,
            require_trajectory: true,
            boundary_stress: None,
            tolerances: Default::default(),
            closed_form: None,
        }
    }
}

/// The closed forms a run is checked against. Each case states its formula in `formula`
/// (the text is the documentation; the code computes it from the case's own parameters).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(tag = "check", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClosedFormEntry {
    /// Two unbonded spheres meeting head-on along the line of their centres, no damping:
    /// contact time pi sqrt(m*/kn), largest overlap v0 sqrt(m*/kn), restitution 1.
    HeadOnImpact { formula: String },
    /// One sphere under gravity only, no damping: the integrator's x_n = x0 + n v0 dt +
    /// g dt^2 n (n + 1) / 2, and x0 + v0 t + g t^2 / 2 within g dt t.
    FreeFall { formula: String },
    /// A bonded pair pulled apart at constant speed v (sphere 0 fixed, sphere 1 driven): the
    /// bond breaks when kn times the elongation reaches T r_min^2, at t = T r_min^2 / (kn v).
    BondedTensileBreak { formula: String },
    /// A bonded pair, sphere 0 fixed and sphere 1 free along the line of centres, set moving
    /// at v0 with YADE's local (non-viscous) damping d: the force is scaled by (1 - d) while
    /// the sphere speeds up and by (1 + d) while it slows down, so its first excursion is
    /// v0 sqrt(m / ((1 + d) kn)) and each half cycle's amplitude is sqrt((1 - d) / (1 + d)) of
    /// the one before.
    LocalDamping { formula: String },
    /// An unbonded pair at a fixed overlap, sphere 1 driven across the line of centres at v:
    /// the shear force grows by ks v dt alpha a step, alpha = (r1 + r2) / d being YADE's
    /// ratchetting factor (docs/model.md 2.3), until it reaches Fn tan(phi), where it slides.
    FrictionOnset { formula: String },
    /// A bonded pair at an overlap (Fn > 0), sphere 1 driven across the line of centres: the
    /// bond holds a shear force up to C r_min^2 + Fn tan(phi), then breaks in shear and carries
    /// on, not erased, as a contact sliding at Fn tan(phi) (docs/model.md 4.3).
    BondedShearBreak { formula: String },
    /// A straight chain of bonded spheres, the first fixed, a constant force F along the chain
    /// on the last, brought to rest by local damping: every bond carries F, and the end moves
    /// by F times the sum of 1/kn (springs in series).
    StaticChain { formula: String },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BoundaryStressEntry {
    pub bodies: Vec<usize>,
    pub axis: Axis,
    pub area: f64,
    pub rel_tol: f64,
    /// Compare only up to (excluding) the first bond failure.
    #[serde(default)]
    pub until_first_break: bool,
}
