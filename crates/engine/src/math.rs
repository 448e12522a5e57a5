//! 3-vectors and quaternions whose every operation is evaluated in the order YADE's Eigen build
//! uses (docs/model.md 0). The engine's public API speaks nalgebra (`Vector3<f64>`,
//! `UnitQuaternion<f64>`: the conversions below copy components, so they are exact), but the
//! columns and kernels keep these types: bit-for-bit parity depends on the association of each
//! sum, and nalgebra's `dot` associates a 3-vector's products left to right where Eigen's
//! unrolled reduction adds the last two first (`nalgebra_dot_is_not_eigens` below).

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
/// `repr(C)`: the lanes read x and y as one pair (`lanes::Lane::gather_xy`).
#[repr(C)]
pub struct Vec3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Vec3 {
    pub const ZERO: Vec3 = Vec3 { x: 0.0, y: 0.0, z: 0.0 };

    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vec3 { x, y, z }
    }

    pub fn from_array(a: [f64; 3]) -> Self {
        Vec3::new(a[0], a[1], a[2])
    }

    pub fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }

    pub fn get(self, axis: usize) -> f64 {
        match axis {
            0 => self.x,
            1 => self.y,
            _ => self.z,
        }
    }

    pub fn set(&mut self, axis: usize, value: f64) {
        match axis {
            0 => self.x = value,
            1 => self.y = value,
            _ => self.z = value,
        }
    }

    /// Eigen's unrolled reduction: the first product plus the sum of the other two.
    #[inline]
    pub fn dot(self, o: Vec3) -> f64 {
        self.x * o.x + (self.y * o.y + self.z * o.z)
    }

    #[inline]
    pub fn squared_norm(self) -> f64 {
        self.dot(self)
    }

    #[inline]
    pub fn norm(self) -> f64 {
        self.squared_norm().sqrt()
    }

    /// Divides each component by the norm (a division, not a multiplication by the reciprocal).
    #[inline]
    pub fn normalized(self) -> Vec3 {
        self / self.norm()
    }

    #[inline]
    pub fn cross(self, o: Vec3) -> Vec3 {
        Vec3::new(self.y * o.z - self.z * o.y, self.z * o.x - self.x * o.z, self.x * o.y - self.y * o.x)
    }

    /// Eigen's `stableNorm()` of a quaternion's vector part: scaled by the largest component
    /// (multiplying by its reciprocal) before squaring. Eigen sums these squares as a
    /// dynamic-size vectorised reduction, `(y0^2 + y1^2) + y2^2`, not in the fixed-size order
    /// of [`Vec3::dot`]; both orders were tried against YADE 2023.02a and only this one matches.
    pub fn stable_norm(self) -> f64 {
        let m = self.max_abs();
        if m == 0.0 || m.is_nan() {
            return m;
        }
        let inv = 1.0 / m;
        let y = self * inv;
        m * ((y.x * y.x + y.y * y.y) + y.z * y.z).sqrt()
    }

    /// Largest absolute component.
    #[inline]
    pub fn max_abs(self) -> f64 {
        self.x.abs().max(self.y.abs()).max(self.z.abs())
    }

    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    #[inline]
    fn add(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl AddAssign for Vec3 {
    #[inline]
    fn add_assign(&mut self, o: Vec3) {
        *self = *self + o;
    }
}

impl Sub for Vec3 {
    type Output = Vec3;
    #[inline]
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl SubAssign for Vec3 {
    #[inline]
    fn sub_assign(&mut self, o: Vec3) {
        *self = *self - o;
    }
}

impl Neg for Vec3 {
    type Output = Vec3;
    #[inline]
    fn neg(self) -> Vec3 {
        Vec3::new(-self.x, -self.y, -self.z)
    }
}

impl Mul<f64> for Vec3 {
    type Output = Vec3;
    #[inline]
    fn mul(self, s: f64) -> Vec3 {
        Vec3::new(self.x * s, self.y * s, self.z * s)
    }
}

impl Mul<Vec3> for f64 {
    type Output = Vec3;
    #[inline]
    fn mul(self, v: Vec3) -> Vec3 {
        Vec3::new(self * v.x, self * v.y, self * v.z)
    }
}

impl Div<f64> for Vec3 {
    type Output = Vec3;
    #[inline]
    fn div(self, s: f64) -> Vec3 {
        Vec3::new(self.x / s, self.y / s, self.z / s)
    }
}

/// Unit quaternion `(w, x, y, z)` for orientations.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quat {
    pub w: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Default for Quat {
    fn default() -> Self {
        Quat::IDENTITY
    }
}

impl Quat {
    pub const IDENTITY: Quat = Quat { w: 1.0, x: 0.0, y: 0.0, z: 0.0 };

    pub const fn new(w: f64, x: f64, y: f64, z: f64) -> Self {
        Quat { w, x, y, z }
    }

    pub fn conj(self) -> Quat {
        Quat::new(self.w, -self.x, -self.y, -self.z)
    }

    /// Norm paired in Eigen's storage order `(x, y, z, w)`.
    pub fn norm(self) -> f64 {
        ((self.x * self.x + self.y * self.y) + (self.z * self.z + self.w * self.w)).sqrt()
    }

    pub fn normalized(self) -> Quat {
        let n = self.norm();
        Quat::new(self.w / n, self.x / n, self.y / n, self.z / n)
    }

    /// `w = cos(theta/2)`, `xyz = sin(theta/2) * axis`.
    pub fn from_angle_axis(theta: f64, axis: Vec3) -> Quat {
        let half = 0.5 * theta;
        let s = half.sin();
        Quat::new(half.cos(), s * axis.x, s * axis.y, s * axis.z)
    }

    /// Angle in `[0, pi]` and unit axis; `(0, x)` for the identity. As Eigen's AngleAxis, the
    /// norm of the vector part falls back to the stable norm below machine epsilon: bending
    /// angles of ~1e-22 rad occur in bonded specimens at rest, and there the two norms differ
    /// by an ulp (found on the 45-sphere lattice at step 2, interaction (24,25), bending.y).
    pub fn to_angle_axis(self) -> (f64, Vec3) {
        let v = Vec3::new(self.x, self.y, self.z);
        let mut s = v.norm();
        if s < f64::EPSILON {
            s = v.stable_norm();
        }
        if s != 0.0 {
            let theta = 2.0 * s.atan2(self.w.abs());
            let axis = if self.w < 0.0 { (-v) / s } else { v / s };
            (theta, axis)
        } else {
            (0.0, Vec3::new(1.0, 0.0, 0.0))
        }
    }
}

impl Mul for Quat {
    type Output = Quat;
    /// Hamilton product, each component written out left to right.
    fn mul(self, b: Quat) -> Quat {
        let a = self;
        Quat::new(
            a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
            a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y + a.y * b.w + a.z * b.x - a.x * b.z,
            a.w * b.z + a.z * b.w + a.x * b.y - a.y * b.x,
        )
    }
}

impl From<nalgebra::Vector3<f64>> for Vec3 {
    #[inline]
    fn from(v: nalgebra::Vector3<f64>) -> Vec3 {
        Vec3::new(v.x, v.y, v.z)
    }
}

impl From<Vec3> for nalgebra::Vector3<f64> {
    #[inline]
    fn from(v: Vec3) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::new(v.x, v.y, v.z)
    }
}

impl From<[f64; 3]> for Vec3 {
    #[inline]
    fn from(a: [f64; 3]) -> Vec3 {
        Vec3::from_array(a)
    }
}

impl From<nalgebra::UnitQuaternion<f64>> for Quat {
    #[inline]
    fn from(q: nalgebra::UnitQuaternion<f64>) -> Quat {
        Quat::new(q.w, q.i, q.j, q.k)
    }
}

impl From<Quat> for nalgebra::UnitQuaternion<f64> {
    /// Unchecked: the integrator keeps orientations normalised in YADE's arithmetic, and
    /// renormalising here in nalgebra's would change their last bits.
    #[inline]
    fn from(q: Quat) -> nalgebra::UnitQuaternion<f64> {
        nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z))
    }
}

/// C's `pow`, as Python's `**` calls it. The exponent is hidden from the optimizer, which would
/// otherwise turn `powf(x, 2.0)` into `x * x`: glibc's pow(x, 2) is not always the correctly
/// rounded square (for r = 0.001153130379927686 it is one ulp above r*r, which changed a
/// sphere's inertia against YADE's).
#[inline]
pub fn c_pow(x: f64, y: f64) -> f64 {
    x.powf(std::hint::black_box(y))
}

/// -1, 0 or +1, with `sign(0) = 0`.
#[inline]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_uses_eigen_association() {
        // (a0*b0) + ((a1*b1) + (a2*b2)) differs from the left-to-right sum for these values.
        let a = Vec3::new(1.0, 1e-16, 1e-16);
        let left_to_right = (1.0 + 1e-16) + 1e-16;
        assert_eq!(left_to_right, 1.0);
        assert_eq!(a.dot(Vec3::new(1.0, 1.0, 1.0)), 1.0 + 2e-16);
    }

    #[test]
    fn nalgebra_dot_is_not_eigens() {
        // Why the kernels keep Vec3: the same values as above, summed left to right by nalgebra.
        let (a, b) = (nalgebra::Vector3::new(1.0, 1e-16, 1e-16), nalgebra::Vector3::new(1.0, 1.0, 1.0));
        assert_eq!(a.dot(&b), 1.0);
        assert_eq!(Vec3::from(a).dot(Vec3::from(b)), 1.0 + 2e-16);
    }

    #[test]
    fn nalgebra_conversions_are_exact() {
        let v = Vec3::new(0.1, -2.5e-17, f64::MIN_POSITIVE);
        let n: nalgebra::Vector3<f64> = v.into();
        assert_eq!(Vec3::from(n), v);
        let q = Quat::from_angle_axis(0.3, Vec3::new(0.6, 0.0, 0.8)).normalized();
        let u: nalgebra::UnitQuaternion<f64> = q.into();
        assert_eq!(Quat::from(u), q);
        assert!((u.angle() - 0.3).abs() < 1e-15, "the same rotation in nalgebra's terms");
    }

    #[test]
    fn angle_axis_round_trip_and_sign() {
        let q = Quat::from_angle_axis(0.3, Vec3::new(0.0, 0.0, 1.0));
        let (t, u) = q.to_angle_axis();
        assert!((t - 0.3).abs() < 1e-15);
        assert_eq!(u, Vec3::new(0.0, 0.0, 1.0));
        let neg = Quat::new(-q.w, -q.x, -q.y, -q.z);
        let (t2, u2) = neg.to_angle_axis();
        assert!((t2 - 0.3).abs() < 1e-15);
        assert_eq!(u2, u);
        assert_eq!(Quat::IDENTITY.to_angle_axis(), (0.0, Vec3::new(1.0, 0.0, 0.0)));
    }

    #[test]
    fn c_pow_is_the_c_library_pow() {
        let r = 0.001153130379927686f64;
        assert_eq!(c_pow(r, 2.0), 1.3297096731121694e-06, "Python's r**2");
        assert_eq!(r * r, 1.3297096731121692e-06);
    }

    #[test]
    fn sign_of_zero_is_zero() {
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(sign(-0.0), 0.0);
        assert_eq!(sign(-2.0), -1.0);
    }
}
