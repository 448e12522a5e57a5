//! How an explicit sphere list is bonded, and the pair table's per-phase bond parameters.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Default, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, tag = "method", rename_all = "snake_case")]
pub enum Bonds {
    /// No bonding step; contacts are frictional unless `law.cohesion_on_new_contacts`.
    #[default]
    None,
    /// Ig2.interactionDetectionFactor = Bo1.aabbEnlargeFactor = factor and setCohesionNow for
    /// step 0; both factors back to 1 afterwards (docs/model.md 1.6).
    DetectionFactor { factor: f64 },
    /// `createInteraction(a, b)` before step 0, at any distance, each made cohesive.
    /// `stress_free`: each bond's `unp` set so that it starts unloaded: `true` or
    /// `"penetration_depth"` (unp = i.geom.penetrationDepth, the initial overlap), or
    /// `"radii_minus_distance"` (unp = -(x2 - x1).norm() + r1 + r2, as many scripts write it;
    /// it can differ from penetrationDepth by an ulp). `unp`: one value per pair instead.
    Explicit {
        pairs: Vec<[usize; 2]>,
        #[serde(default)]
        stress_free: StressFree,
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        unp: Vec<f64>,
        /// One physics per pair, set on `i.phys` after `createInteraction` (kn, ks in N/m,
        /// tan_friction, normal_adhesion and shear_adhesion in N, fragile): the bond is then
        /// cohesive at once, as in a script that sets them. Without: initCohesion, from the
        /// two materials (Ip2).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        physics: Vec<dempar_engine::material::BondPhysics>,
        /// One unpMax per pair, set on `i.phys.unpMax` after `bond_settings` (m; negative: no
        /// limit; 0, YADE's default: a non-fragile bond is erased at its first tensile yield).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        unp_max: Vec<f64>,
        /// How the listed pairs become cohesive without `physics`: `"init_cohesion"` (the
        /// default: `i.phys.initCohesion = True` on each) or `"set_cohesion_now"`
        /// (`Ip2.setCohesionNow = True` once the list is made: step 0 bonds every contact the
        /// physics functor visits, listed or found by the collider then).
        #[serde(default)]
        cohesion: BondCohesionRule,
        /// After the bonding step, the real interactions must be exactly these pairs.
        #[serde(default)]
        check_set: bool,
    },
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BondCohesionRule {
    #[default]
    InitCohesion,
    SetCohesionNow,
}

/// How an explicit bond list starts unloaded: not at all (`false`), or by one of two rules.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum StressFree {
    Flag(bool),
    Rule(StressFreeRule),
}

impl<'de> Deserialize<'de> for StressFree {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = serde_json::Value::deserialize(d)?;
        match &v {
            serde_json::Value::Bool(b) => Ok(StressFree::Flag(*b)),
            serde_json::Value::String(s) if s == "penetration_depth" => {
                Ok(StressFree::Rule(StressFreeRule::PenetrationDepth))
            }
            serde_json::Value::String(s) if s == "radii_minus_distance" => {
                Ok(StressFree::Rule(StressFreeRule::RadiiMinusDistance))
            }
            _ => Err(serde::de::Error::custom(format!(
                "stress_free = {v}: expected true, false, \"penetration_depth\" or \"radii_minus_distance\""
            ))),
        }
    }
}

impl Default for StressFree {
    fn default() -> Self {
        StressFree::Flag(false)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum StressFreeRule {
    PenetrationDepth,
    RadiiMinusDistance,
}

impl StressFree {
    /// The rule, if the bonds start unloaded (`true` is penetrationDepth).
    pub fn rule(self) -> Option<StressFreeRule> {
        match self {
            StressFree::Flag(false) => None,
            StressFree::Flag(true) => Some(StressFreeRule::PenetrationDepth),
            StressFree::Rule(r) => Some(r),
        }
    }
}

/// Bond parameters of one pair of phases (the paper's E_c, nu_c, friction angle, C and T).
#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PairEntry {
    /// Two phase names ("aggregate", "matrix", "itz") or "*" for any.
    pub phases: [String; 2],
    pub young: f64,
    pub poisson: f64,
    pub friction_angle_deg: f64,
    /// C: shear adhesion = C * min(r)^2.
    pub cohesion: f64,
    /// T: normal adhesion = T * min(r)^2.
    pub tension: f64,
}
