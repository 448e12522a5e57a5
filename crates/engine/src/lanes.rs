//! Four f64 lanes: the same IEEE operation on four independent contacts at once. Each operation
//! is the scalar one per lane (the compiler makes it one vector instruction where it can), so a
//! lane's result is the scalar result, bit for bit.
//!
//! Why: a contact's geometry is one long chain (square root, then divisions), and one contact at
//! a time leaves the CPU waiting on it; four chains in the same instructions hide that latency.

use crate::math::Vec3;
use std::ops::{Add, Div, Mul, Neg, Sub};

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// Four lanes, as two SSE2 pairs on x86-64 (explicit, because left to itself the compiler pairs
/// a contact's x and y instead of four contacts, which keeps the square root and the divisions
/// one contact at a time); as an array elsewhere.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct F4(__m128d, __m128d);

#[cfg(not(target_arch = "x86_64"))]
#[derive(Clone, Copy, Debug)]
pub struct F4([f64; 4]);

/// SSE2 intrinsics, which every x86-64 CPU has (the target's baseline).
#[cfg(target_arch = "x86_64")]
macro_rules! sse2 {
    ($e:expr) => {{
        // SAFETY: SSE2 is part of x86-64 itself; these intrinsics are unsafe only because they
        // carry `#[target_feature(enable = "sse2")]`.
        #[allow(unused_unsafe)]
        unsafe {
            $e
        }
    }};
}

#[cfg(target_arch = "x86_64")]
impl F4 {
    #[inline(always)]
    pub fn new(l: [f64; 4]) -> Self {
        sse2!(F4(_mm_set_pd(l[1], l[0]), _mm_set_pd(l[3], l[2])))
    }

    #[inline(always)]
    pub fn lanes(self) -> [f64; 4] {
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        // SAFETY: each store writes the two f64 of a local array.
        unsafe {
            _mm_storeu_pd(a.as_mut_ptr(), self.0);
            _mm_storeu_pd(b.as_mut_ptr(), self.1);
        }
        [a[0], a[1], b[0], b[1]]
    }

    #[inline(always)]
    pub fn sqrt(self) -> Self {
        sse2!(F4(_mm_sqrt_pd(self.0), _mm_sqrt_pd(self.1)))
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl F4 {
    #[inline(always)]
    pub fn new(l: [f64; 4]) -> Self {
        F4(l)
    }

    #[inline(always)]
    pub fn lanes(self) -> [f64; 4] {
        self.0
    }

    #[inline(always)]
    pub fn sqrt(self) -> Self {
        F4(self.0.map(f64::sqrt))
    }
}

impl F4 {
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        F4::new([x; 4])
    }

    /// Lane l is `f(l)` (a gather).
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        F4::new([f(0), f(1), f(2), f(3)])
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt, $sse:ident) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                #[cfg(target_arch = "x86_64")]
                {
                    sse2!(F4($sse(self.0, o.0), $sse(self.1, o.1)))
                }
                #[cfg(not(target_arch = "x86_64"))]
                {
                    F4([0, 1, 2, 3].map(|i| self.0[i] $op o.0[i]))
                }
            }
        }
    };
}
lane_op!(Add, add, +, _mm_add_pd);
lane_op!(Sub, sub, -, _mm_sub_pd);
lane_op!(Mul, mul, *, _mm_mul_pd);
lane_op!(Div, div, /, _mm_div_pd);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        let l = self.lanes();
        F4::new([-l[0], -l[1], -l[2], -l[3]])
    }
}

/// Four lanes in one AVX register, for the code compiled for x86-64-v3 (`isa`): one `vdivpd` or
/// `vsqrtpd` for four contacts where `F4` needs two. Same IEEE operations per lane as `F4` and
/// the scalar code, so the same bits.
///
/// Only the v3 copies of the hot passes may make or use one: its methods are AVX instructions,
/// inlined into their caller, and run only where `isa::has_v3()` has said the CPU has AVX. Hence
/// not public: outside this crate nothing could keep that rule, and safe code must not be able
/// to run an AVX instruction on a CPU without it.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub(crate) struct F4x(__m256d);

/// An AVX intrinsic, in code that only the v3 copies reach (see `F4x`).
#[cfg(target_arch = "x86_64")]
macro_rules! avx {
    ($e:expr) => {{
        // SAFETY: `F4x` exists only in the v3 copies, which run only on a CPU with AVX.
        #[allow(unused_unsafe)]
        unsafe {
            $e
        }
    }};
}

#[cfg(target_arch = "x86_64")]
impl F4x {
    #[inline(always)]
    pub fn new(l: [f64; 4]) -> Self {
        avx!(F4x(_mm256_set_pd(l[3], l[2], l[1], l[0])))
    }

    #[inline(always)]
    pub fn lanes(self) -> [f64; 4] {
        let mut a = [0.0; 4];
        // SAFETY: the store writes the four f64 of a local array (and see `F4x`).
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) };
        a
    }

    #[inline(always)]
    pub fn sqrt(self) -> Self {
        avx!(F4x(_mm256_sqrt_pd(self.0)))
    }

    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        avx!(F4x(_mm256_set1_pd(x)))
    }

    /// Lane l is `f(l)` (a gather).
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        F4x::new([f(0), f(1), f(2), f(3)])
    }
}

#[cfg(target_arch = "x86_64")]
macro_rules! avx_op {
    ($tr:ident, $f:ident, $avx:ident) => {
        impl $tr for F4x {
            type Output = F4x;
            #[inline(always)]
            fn $f(self, o: F4x) -> F4x {
                avx!(F4x($avx(self.0, o.0)))
            }
        }
    };
}
#[cfg(target_arch = "x86_64")]
avx_op!(Add, add, _mm256_add_pd);
#[cfg(target_arch = "x86_64")]
avx_op!(Sub, sub, _mm256_sub_pd);
#[cfg(target_arch = "x86_64")]
avx_op!(Mul, mul, _mm256_mul_pd);
#[cfg(target_arch = "x86_64")]
avx_op!(Div, div, _mm256_div_pd);

#[cfg(target_arch = "x86_64")]
impl Neg for F4x {
    type Output = F4x;
    /// IEEE negation is a flip of the sign bit, as the scalar `-x` compiles to.
    #[inline(always)]
    fn neg(self) -> F4x {
        avx!(F4x(_mm256_xor_pd(self.0, _mm256_set1_pd(-0.0))))
    }
}

/// A number type the geometry kernels run on: one contact (`f64`) or four (`F4`, `F4x`), with
/// the same IEEE operations either way.
pub trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    fn splat(x: f64) -> Self;
    fn sqrt(self) -> Self;
    /// From `f(l)` for each lane l.
    fn gather(f: impl Fn(usize) -> f64) -> Self;
    /// The x and the y of `f(l)` for each lane l: the in-plane components of four vectors.
    #[inline(always)]
    fn gather_xy<'v>(f: impl Fn(usize) -> &'v Vec3) -> (Self, Self) {
        (Self::gather(|l| f(l).x), Self::gather(|l| f(l).y))
    }
}

/// A vector's x and y as one SSE2 pair (x low). `Vec3` is `repr(C)`: y follows x.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn load_xy(v: &Vec3) -> __m128d {
    // SAFETY: the 16 bytes read are `v`'s first two fields (and see `sse2!`).
    unsafe { _mm_loadu_pd(v as *const Vec3 as *const f64) }
}

impl Lane for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn gather(f: impl Fn(usize) -> f64) -> Self {
        f(0)
    }
}

impl Lane for F4 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F4::splat(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F4::sqrt(self)
    }
    #[inline(always)]
    fn gather(f: impl Fn(usize) -> f64) -> Self {
        F4::from_fn(f)
    }
    /// One load of each vector's pair, then lanes 0 and 1 unpacked into x and y, and 2 and 3.
    /// (Measured: `gather` of x and of y took twice the instructions.)
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn gather_xy<'v>(f: impl Fn(usize) -> &'v Vec3) -> (Self, Self) {
        let [a0, a1, a2, a3] = [0, 1, 2, 3].map(|l| load_xy(f(l)));
        sse2!((
            F4(_mm_unpacklo_pd(a0, a1), _mm_unpacklo_pd(a2, a3)),
            F4(_mm_unpackhi_pd(a0, a1), _mm_unpackhi_pd(a2, a3))
        ))
    }
}

/// Four lanes: `F4` (two SSE2 pairs, the baseline) or, in the v3 copies, `F4x` (one AVX
/// register). The contact pass takes the one its copy is compiled for.
pub trait Wide: Lane {
    /// The four lanes, lane 0 first.
    fn to_lanes(self) -> [f64; 4];
    /// Bit l set where lane l of `self < o` (false where either is NaN, as the scalar `<`).
    fn lt_mask(self, o: Self) -> u32;
    /// Bit l set where lane l of `self <= o` (false where either is NaN).
    fn le_mask(self, o: Self) -> u32;
    /// Lane l of `a` where bit l of `mask` is set, else of `b`.
    fn select(mask: u32, a: Self, b: Self) -> Self;
}

impl Wide for F4 {
    #[inline(always)]
    fn to_lanes(self) -> [f64; 4] {
        self.lanes()
    }
    #[inline(always)]
    fn lt_mask(self, o: Self) -> u32 {
        #[cfg(target_arch = "x86_64")]
        {
            sse2!((_mm_movemask_pd(_mm_cmplt_pd(self.0, o.0)) | _mm_movemask_pd(_mm_cmplt_pd(self.1, o.1)) << 2) as u32)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            (0..4).fold(0, |m, l| m | ((self.0[l] < o.0[l]) as u32) << l)
        }
    }
    #[inline(always)]
    fn le_mask(self, o: Self) -> u32 {
        #[cfg(target_arch = "x86_64")]
        {
            sse2!((_mm_movemask_pd(_mm_cmple_pd(self.0, o.0)) | _mm_movemask_pd(_mm_cmple_pd(self.1, o.1)) << 2) as u32)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            (0..4).fold(0, |m, l| m | ((self.0[l] <= o.0[l]) as u32) << l)
        }
    }
    #[inline(always)]
    fn select(mask: u32, a: Self, b: Self) -> Self {
        let (a, b) = (a.lanes(), b.lanes());
        F4::from_fn(|l| if mask >> l & 1 != 0 { a[l] } else { b[l] })
    }
}

#[cfg(target_arch = "x86_64")]
impl Lane for F4x {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F4x::splat(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F4x::sqrt(self)
    }
    #[inline(always)]
    fn gather(f: impl Fn(usize) -> f64) -> Self {
        F4x::from_fn(f)
    }
    /// One load of each vector's pair: lanes 0 and 2, and 1 and 3, in one register each, then
    /// unpacked into x and y.
    #[inline(always)]
    fn gather_xy<'v>(f: impl Fn(usize) -> &'v Vec3) -> (Self, Self) {
        let [a0, a1, a2, a3] = [0, 1, 2, 3].map(|l| load_xy(f(l)));
        avx!({
            let t0 = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(a0), a2);
            let t1 = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(a1), a3);
            (F4x(_mm256_unpacklo_pd(t0, t1)), F4x(_mm256_unpackhi_pd(t0, t1)))
        })
    }
}

#[cfg(target_arch = "x86_64")]
impl Wide for F4x {
    #[inline(always)]
    fn to_lanes(self) -> [f64; 4] {
        self.lanes()
    }
    /// Ordered, quiet: false for NaN, and no exception raised, as the scalar `<`.
    #[inline(always)]
    fn lt_mask(self, o: Self) -> u32 {
        avx!(_mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0)) as u32)
    }
    #[inline(always)]
    fn le_mask(self, o: Self) -> u32 {
        avx!(_mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0)) as u32)
    }
    /// A blend on the lanes' sign bits: lane l's 64 bits all set where bit l of `mask` is.
    #[inline(always)]
    fn select(mask: u32, a: Self, b: Self) -> Self {
        avx!({
            let bit = _mm256_set_epi64x(8, 4, 2, 1);
            let set = _mm256_cmpeq_epi64(_mm256_and_si256(_mm256_set1_epi64x(mask as i64), bit), bit);
            F4x(_mm256_blendv_pd(b.0, a.0, _mm256_castsi256_pd(set)))
        })
    }
}

/// A 3-vector of lanes, with `Vec3`'s operations in `Vec3`'s association.
#[derive(Clone, Copy)]
pub(crate) struct V3<T> {
    pub(crate) x: T,
    pub(crate) y: T,
    pub(crate) z: T,
}

impl<T: Lane> V3<T> {
    /// Lane l is `*f(l)`: x and y as one pair per lane (`Lane::gather_xy`), then z. (Against
    /// three gathers of one component each: 0.5% fewer instructions in a 3D step.)
    #[inline(always)]
    pub(crate) fn gather<'v>(f: impl Fn(usize) -> &'v Vec3) -> Self {
        let (x, y) = T::gather_xy(&f);
        V3 { x, y, z: T::gather(|l| f(l).z) }
    }

    #[inline(always)]
    pub(crate) fn add(self, o: Self) -> Self {
        V3 { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }

    #[inline(always)]
    pub(crate) fn sub(self, o: Self) -> Self {
        V3 { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }

    /// `s * v` (`Mul<Vec3> for f64`).
    #[inline(always)]
    pub(crate) fn scaled_by(self, s: T) -> Self {
        V3 { x: s * self.x, y: s * self.y, z: s * self.z }
    }

    /// `v * s` (`Mul<f64> for Vec3`).
    #[inline(always)]
    pub(crate) fn times(self, s: T) -> Self {
        V3 { x: self.x * s, y: self.y * s, z: self.z * s }
    }

    #[inline(always)]
    pub(crate) fn div(self, s: T) -> Self {
        V3 { x: self.x / s, y: self.y / s, z: self.z / s }
    }

    /// `Vec3::dot`: the first product plus the sum of the other two.
    #[inline(always)]
    pub(crate) fn dot(self, o: Self) -> T {
        self.x * o.x + (self.y * o.y + self.z * o.z)
    }

    /// `-v`.
    #[inline(always)]
    pub(crate) fn neg(self) -> Self {
        V3 { x: -self.x, y: -self.y, z: -self.z }
    }

    #[inline(always)]
    pub(crate) fn cross(self, o: Self) -> Self {
        V3 { x: self.y * o.z - self.z * o.y, y: self.z * o.x - self.x * o.z, z: self.x * o.y - self.y * o.x }
    }
}

impl<W: Wide> V3<W> {
    /// Lane l's vector.
    #[inline(always)]
    pub(crate) fn lane_vectors(self) -> [Vec3; 4] {
        let (x, y, z) = (self.x.to_lanes(), self.y.to_lanes(), self.z.to_lanes());
        std::array::from_fn(|l| Vec3::new(x[l], y[l], z[l]))
    }
}

impl From<Vec3> for V3<f64> {
    #[inline(always)]
    fn from(v: Vec3) -> Self {
        V3 { x: v.x, y: v.y, z: v.z }
    }
}

impl From<V3<f64>> for Vec3 {
    #[inline(always)]
    fn from(v: V3<f64>) -> Self {
        Vec3::new(v.x, v.y, v.z)
    }
}

#[cfg(test)]
mod tests {
    use super::{Wide, F4};

    macro_rules! check_lanes {
        ($t:ident) => {{
            let vals = [1.5, -0.0, 0.0, f64::NAN, f64::INFINITY, -3.25e-300, 7.0e300, 1.0 / 3.0];
            for &a in &vals {
                for &b in &vals {
                    let (xl, yl) = ([a, b, a, b], [b, a, a, b]);
                    let (x, y) = ($t::new(xl), $t::new(yl));
                    let same = |l: $t, f: &dyn Fn(f64, f64) -> f64| {
                        for (i, got) in l.lanes().into_iter().enumerate() {
                            let s = f(xl[i], yl[i]);
                            assert!(got.to_bits() == s.to_bits() || (got.is_nan() && s.is_nan()), "{a} {b}");
                        }
                    };
                    same(x + y, &|p, q| p + q);
                    same(x - y, &|p, q| p - q);
                    same(x * y, &|p, q| p * q);
                    same(x / y, &|p, q| p / q);
                    same(x.sqrt(), &|p, _| p.sqrt());
                    same(-x, &|p, _| -p);
                    same($t::splat(a), &|_, _| a);
                    same($t::from_fn(|l| yl[l]), &|_, q| q);
                    let mask = |f: &dyn Fn(f64, f64) -> bool| (0..4).fold(0, |m, l| m | (f(xl[l], yl[l]) as u32) << l);
                    assert_eq!(Wide::lt_mask(x, y), mask(&|p, q| p < q), "{a} < {b}");
                    assert_eq!(Wide::le_mask(x, y), mask(&|p, q| p <= q), "{a} <= {b}");
                    for m in 0..16u32 {
                        let got = <$t as Wide>::select(m, x, y).lanes().map(f64::to_bits);
                        let want: [u64; 4] =
                            std::array::from_fn(|l| if m >> l & 1 != 0 { xl[l] } else { yl[l] }.to_bits());
                        assert_eq!(got, want, "select {m:04b}");
                    }
                    // A sign-bit flip, NaN's payload too, as the scalar negation.
                    for (got, want) in (-x).lanes().into_iter().zip(xl) {
                        assert_eq!(got.to_bits(), (-want).to_bits());
                    }
                }
            }
        }};
    }

    /// Every lane equals the scalar operation, NaN, infinities, zeros of both signs included.
    #[test]
    fn lanes_are_the_scalar_operations() {
        check_lanes!(F4);
    }

    /// The same for the AVX lanes, on a CPU that has them (the only place they run).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_lanes_are_the_scalar_operations() {
        use super::F4x;
        if crate::isa::skip_without_v3("avx_lanes_are_the_scalar_operations") {
            return;
        }
        check_lanes!(F4x);
    }
}
