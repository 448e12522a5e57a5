//! Four f64 lanes: the same IEEE operation on four independent contacts at once. Each operation
//! is the scalar one per lane (the compiler makes it one vector instruction where it can), so a
//! lane's result is the scalar result, bit for bit.
//!
//! Why: a contact's geometry is one long chain (square root, then divisions), and one contact at
//! a time leaves the CPU waiting on it; four chains in the same instructions hide that latency.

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

#[cfg(test)]
mod tests {
    use super::F4;

    /// Every lane equals the scalar operation, NaN, infinities, zeros of both signs included.
    #[test]
    fn lanes_are_the_scalar_operations() {
        let vals = [1.5, -0.0, 0.0, f64::NAN, f64::INFINITY, -3.25e-300, 7.0e300, 1.0 / 3.0];
        for &a in &vals {
            for &b in &vals {
                let (xl, yl) = ([a, b, a, b], [b, a, a, b]);
                let (x, y) = (F4::new(xl), F4::new(yl));
                let same = |l: F4, f: &dyn Fn(f64, f64) -> f64| {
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
            }
        }
    }
}
