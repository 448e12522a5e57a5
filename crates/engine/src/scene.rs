//! Bodies as structure of arrays, and the scene-wide settings of one simulation.

use crate::material::CohFrictMaterial;
use crate::math::{c_pow, Quat, Vec3};
use std::f64::consts::PI;

/// Blocked degrees of freedom as a bit set: `x y z` translations, `X Y Z` rotations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BlockedDofs(pub u8);

impl BlockedDofs {
    pub const NONE: BlockedDofs = BlockedDofs(0);
    pub const ALL: BlockedDofs = BlockedDofs(0b11_1111);

    /// Parses YADE's letters (`"xyzXYZ"`, `"zXY"`, ...). Returns the offending character on error.
    pub fn parse(s: &str) -> Result<Self, char> {
        let mut bits = 0u8;
        for c in s.chars() {
            bits |= match c {
                'x' => 1,
                'y' => 2,
                'z' => 4,
                'X' => 8,
                'Y' => 16,
                'Z' => 32,
                other => return Err(other),
            };
        }
        Ok(BlockedDofs(bits))
    }

    /// `parse`, with an error message, and a repeated letter rejected.
    pub fn parse_strict(s: &str) -> Result<Self, String> {
        let mut seen = BlockedDofs::NONE;
        for c in s.chars() {
            let one = BlockedDofs::parse(&c.to_string())
                .map_err(|c| format!("{s:?}: {c:?} is not one of YADE's letters \"xyzXYZ\""))?;
            if seen.0 & one.0 != 0 {
                return Err(format!("{s:?}: the letter {c:?} is given twice"));
            }
            seen.0 |= one.0;
        }
        Ok(seen)
    }

    #[inline]
    pub fn translation(self, axis: usize) -> bool {
        self.0 & (1 << axis) != 0
    }

    #[inline]
    pub fn rotation(self, axis: usize) -> bool {
        self.0 & (8 << axis) != 0
    }

    pub fn is_all(self) -> bool {
        self == Self::ALL
    }

    /// Neither in-plane translation (`x`, `y`) nor the spin (`Z`) blocked: what a planar step
    /// moves is free (a 2D layer's spheres, blocked `zXY`).
    #[inline]
    pub fn free_in_plane(self) -> bool {
        self.0 & 0b10_0011 == 0
    }

    /// YADE's letters, in the order `xyzXYZ`.
    pub fn letters(self) -> String {
        "xyzXYZ".chars().enumerate().filter(|&(i, _)| self.0 & (1 << i) != 0).map(|(_, c)| c).collect()
    }
}

/// Written and read as YADE's letters (`"zXY"`); a repeated letter is an error.
#[cfg(feature = "serde")]
impl serde::Serialize for BlockedDofs {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.letters())
    }
}

#[cfg(feature = "schema")]
impl schemars::JsonSchema for BlockedDofs {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "BlockedDofs".into()
    }
    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({"type": "string", "description": "YADE's blockedDOFs letters: x, y, z (translations), X, Y, Z (rotations), e.g. \"xyzXYZ\""})
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for BlockedDofs {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        BlockedDofs::parse_strict(&s).map_err(serde::de::Error::custom)
    }
}

/// Mass and inertia as `utils.sphere` computes them in Python (docs/model.md 5.2), with the same C `pow`
/// as Python's `**`.
pub fn sphere_mass_inertia(radius: f64, density: f64) -> (f64, f64) {
    let volume = (4.0 / 3.0) * PI * c_pow(radius, 3.0);
    let mass = volume * density;
    let inertia = ((2.0 / 5.0) * volume * c_pow(radius, 2.0)) * density;
    (mass, inertia)
}

/// A body's mass and (diagonal) inertia when they are not those of its contact radius: a
/// specimen whose contact radii are shrunk keeps the masses of its nominal spheres (YADE:
/// `state.mass` and `state.inertia` set after `utils.sphere`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereMass {
    pub mass: f64,
    pub inertia: f64,
}

impl SphereMass {
    /// Those of a sphere of `radius` and `density`, as `utils.sphere` computes them.
    pub fn of(radius: f64, density: f64) -> Self {
        let (mass, inertia) = sphere_mass_inertia(radius, density);
        SphereMass { mass, inertia }
    }
}

/// Every body is a sphere; each field is one array indexed by body id.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Debug, Default)]
pub struct Bodies {
    pub pos: Vec<Vec3>,
    pub vel: Vec<Vec3>,
    pub ang_vel: Vec<Vec3>,
    pub ori: Vec<Quat>,
    pub force: Vec<Vec3>,
    pub torque: Vec<Vec3>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    /// Diagonal of the inertia tensor (equal components for a sphere).
    pub inertia: Vec<f64>,
    pub material: Vec<usize>,
    pub blocked: Vec<BlockedDofs>,
    /// YADE's `state.densityScaling`: what density scaling multiplies the body's accelerations
    /// by (-1 until the stepper first sets it; read only with density scaling on). Absent from
    /// checkpoints written before it existed (then -1 for every body).
    #[cfg_attr(feature = "serde", serde(default))]
    pub density_scaling: Vec<f64>,
}

/// The start-of-step state the contact pass reads, borrowed apart from the force sums it may
/// write at the same time.
#[derive(Clone, Copy)]
pub struct Kinematics<'a> {
    pub pos: &'a [Vec3],
    pub vel: &'a [Vec3],
    pub ang_vel: &'a [Vec3],
    pub ori: &'a [Quat],
    pub radius: &'a [f64],
    pub material: &'a [usize],
}

impl<'a> Kinematics<'a> {
    /// The same columns, each cut to the length of `pos` (they are all that long): then one
    /// index check of a body serves every column, where the optimiser would otherwise check the
    /// index once per column it reads (in the contact pass's gathers, a fifth of its
    /// instructions).
    #[inline(always)]
    pub fn same_lengths(&self) -> Kinematics<'a> {
        let n = self.pos.len();
        Kinematics {
            pos: &self.pos[..n],
            vel: &self.vel[..n],
            ang_vel: &self.ang_vel[..n],
            ori: &self.ori[..n],
            radius: &self.radius[..n],
            material: &self.material[..n],
        }
    }
}

/// The force and torque sums of one range of bodies (`first` is the id of its first body).
pub struct ForceSums<'a> {
    pub first: usize,
    pub force: &'a mut [Vec3],
    pub torque: &'a mut [Vec3],
}

impl<'a> ForceSums<'a> {
    /// A view with the torques cut to the forces' length (they are that long): one index check
    /// of a body then serves both (see `Kinematics::same_lengths`).
    #[inline(always)]
    pub fn same_lengths(&mut self) -> ForceSums<'_> {
        let n = self.force.len();
        ForceSums { first: self.first, force: &mut self.force[..n], torque: &mut self.torque[..n] }
    }

    #[inline(always)]
    pub fn owns(&self, body: usize) -> bool {
        body.wrapping_sub(self.first) < self.force.len()
    }

    /// Bodies `..mid` and `mid..` of this range.
    pub fn split_at(self, mid: usize) -> (ForceSums<'a>, ForceSums<'a>) {
        let (f1, f2) = self.force.split_at_mut(mid);
        let (t1, t2) = self.torque.split_at_mut(mid);
        (
            ForceSums { first: self.first, force: f1, torque: t1 },
            ForceSums { first: self.first + mid, force: f2, torque: t2 },
        )
    }
}

/// What one body is made of when the scene is built.
#[derive(Clone, Debug)]
pub struct SphereSpec {
    pub pos: Vec3,
    pub radius: f64,
    pub material: usize,
    pub blocked: BlockedDofs,
    pub vel: Vec3,
    pub ang_vel: Vec3,
    /// None: those of `radius` and the material's density.
    pub mass: Option<SphereMass>,
}

impl SphereSpec {
    /// A free sphere at rest with its material's density: `pos` as nalgebra's `Vector3<f64>`,
    /// a `Vec3` or `[x, y, z]`.
    pub fn at(pos: impl Into<Vec3>, radius: f64, material: usize) -> Self {
        SphereSpec {
            pos: pos.into(),
            radius,
            material,
            blocked: BlockedDofs::NONE,
            vel: Vec3::ZERO,
            ang_vel: Vec3::ZERO,
            mass: None,
        }
    }
}

impl Bodies {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    pub fn kinematics(&self) -> Kinematics<'_> {
        Kinematics {
            pos: &self.pos,
            vel: &self.vel,
            ang_vel: &self.ang_vel,
            ori: &self.ori,
            radius: &self.radius,
            material: &self.material,
        }
    }

    /// The kinematics to read and the force sums to write, at once.
    pub fn kinematics_and_sums(&mut self) -> (Kinematics<'_>, ForceSums<'_>) {
        let Bodies { pos, vel, ang_vel, ori, radius, material, force, torque, .. } = self;
        (Kinematics { pos, vel, ang_vel, ori, radius, material }, ForceSums { first: 0, force, torque })
    }

    pub fn push(&mut self, s: &SphereSpec, materials: &[CohFrictMaterial]) -> usize {
        let m = s.mass.unwrap_or_else(|| SphereMass::of(s.radius, materials[s.material].density));
        let (mass, inertia) = (m.mass, m.inertia);
        self.pos.push(s.pos);
        self.vel.push(s.vel);
        self.ang_vel.push(s.ang_vel);
        self.ori.push(Quat::IDENTITY);
        self.force.push(Vec3::ZERO);
        self.torque.push(Vec3::ZERO);
        self.radius.push(s.radius);
        self.mass.push(mass);
        self.inertia.push(inertia);
        self.material.push(s.material);
        self.blocked.push(s.blocked);
        self.density_scaling.push(-1.0);
        self.pos.len() - 1
    }
}

/// A constant force and torque added to one body every step after the contacts (YADE's
/// ForceEngine / TorqueEngine, one per body, in list order). On spheres only: a wall is fixed.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug)]
pub struct ExternalLoad {
    pub body: usize,
    pub force: Vec3,
    pub torque: Vec3,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_p05_mass_and_inertia() {
        let (m, i) = sphere_mass_inertia(0.01, 2600.0);
        assert_eq!(m, 0.010890854532444618);
        assert_eq!(i, 4.356341812977847e-07);
    }

    #[test]
    fn blocked_dofs_letters() {
        let b = BlockedDofs::parse("zXY").unwrap();
        assert!(b.translation(2) && b.rotation(0) && b.rotation(1));
        assert!(!b.translation(0) && !b.rotation(2));
        assert!(BlockedDofs::parse("xyzXYZ").unwrap().is_all());
        assert_eq!(BlockedDofs::parse("xq"), Err('q'));
        assert_eq!(BlockedDofs::parse("Yzx").unwrap().letters(), "xzY");
        assert!(BlockedDofs::parse_strict("xxyz").unwrap_err().contains("given twice"));
        assert!(BlockedDofs::parse_strict("xq").unwrap_err().contains("'q'"));
    }
}
