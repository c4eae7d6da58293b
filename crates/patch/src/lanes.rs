//! Two f64 lanes computed together: the x and y coordinates of points, or one quantity at
//! two parameters, in one SSE2 register.
//!
//! Every operation is the IEEE-754 operation of each lane, without fused multiply–add, so
//! that lane arithmetic gives bit for bit the results of the same expression on scalars: the
//! rounding-error bounds stated for scalar code hold unchanged. With SSE2 (part of the x86-64
//! baseline) the lanes are an `__m128d`, through `safe_arch`, whose wrappers are selected by
//! `cfg(target_feature)` (`std::arch` intrinsics can be called safely only from
//! `#[target_feature]` functions, and calling those needs `unsafe`); elsewhere they are a
//! pair of scalars. Left to itself, LLVM vectorises the scalar bicubic sum by pairing
//! coordinates across points (z of one with x of the next), which needs more shuffles.

use glam::DVec3;

#[cfg(all(
    any(target_arch = "x86", target_arch = "x86_64"),
    target_feature = "sse2"
))]
pub(crate) use sse2::F64x2;

#[cfg(not(all(
    any(target_arch = "x86", target_arch = "x86_64"),
    target_feature = "sse2"
)))]
pub(crate) use scalar::F64x2;

#[cfg(all(
    any(target_arch = "x86", target_arch = "x86_64"),
    target_feature = "sse2"
))]
mod sse2 {
    use std::ops::{Add, Mul, Sub};

    use safe_arch::{
        add_m128d, add_m128d_s, get_f64_from_m128d_s, m128d, mul_m128d, mul_m128d_s, set_m128d,
        set_splat_m128d, sub_m128d, unpack_high_m128d, unpack_low_m128d,
    };

    /// Two f64 lanes, `lo` and `hi`.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F64x2(m128d);

    impl F64x2 {
        #[inline(always)]
        pub(crate) fn new(lo: f64, hi: f64) -> Self {
            Self(set_m128d(hi, lo))
        }

        #[inline(always)]
        pub(crate) fn splat(x: f64) -> Self {
            Self(set_splat_m128d(x))
        }

        #[inline(always)]
        pub(crate) fn lo(self) -> f64 {
            get_f64_from_m128d_s(self.0)
        }

        #[inline(always)]
        pub(crate) fn hi(self) -> f64 {
            get_f64_from_m128d_s(unpack_high_m128d(self.0, self.0))
        }

        /// (self.lo, other.lo).
        #[inline(always)]
        pub(crate) fn zip_lo(self, other: Self) -> Self {
            Self(unpack_low_m128d(self.0, other.0))
        }

        /// (self.lo, self.lo).
        #[inline(always)]
        pub(crate) fn splat_lo(self) -> Self {
            Self(unpack_low_m128d(self.0, self.0))
        }

        /// (self.hi, self.hi).
        #[inline(always)]
        pub(crate) fn splat_hi(self) -> Self {
            Self(unpack_high_m128d(self.0, self.0))
        }

        /// (self.lo · other.lo, self.hi): the product of the low lanes only.
        #[inline(always)]
        pub(crate) fn mul_lo(self, other: Self) -> Self {
            Self(mul_m128d_s(self.0, other.0))
        }

        /// (self.lo + other.lo, self.hi): the sum of the low lanes only.
        #[inline(always)]
        pub(crate) fn add_lo(self, other: Self) -> Self {
            Self(add_m128d_s(self.0, other.0))
        }
    }

    impl Add for F64x2 {
        type Output = Self;
        #[inline(always)]
        fn add(self, other: Self) -> Self {
            Self(add_m128d(self.0, other.0))
        }
    }

    impl Sub for F64x2 {
        type Output = Self;
        #[inline(always)]
        fn sub(self, other: Self) -> Self {
            Self(sub_m128d(self.0, other.0))
        }
    }

    impl Mul for F64x2 {
        type Output = Self;
        #[inline(always)]
        fn mul(self, other: Self) -> Self {
            Self(mul_m128d(self.0, other.0))
        }
    }
}

#[cfg(not(all(
    any(target_arch = "x86", target_arch = "x86_64"),
    target_feature = "sse2"
)))]
mod scalar {
    use std::ops::{Add, Mul, Sub};

    /// Two f64 lanes, `lo` and `hi`.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F64x2([f64; 2]);

    impl F64x2 {
        #[inline(always)]
        pub(crate) fn new(lo: f64, hi: f64) -> Self {
            Self([lo, hi])
        }

        #[inline(always)]
        pub(crate) fn splat(x: f64) -> Self {
            Self([x, x])
        }

        #[inline(always)]
        pub(crate) fn lo(self) -> f64 {
            self.0[0]
        }

        #[inline(always)]
        pub(crate) fn hi(self) -> f64 {
            self.0[1]
        }

        /// (self.lo, other.lo).
        #[inline(always)]
        pub(crate) fn zip_lo(self, other: Self) -> Self {
            Self([self.0[0], other.0[0]])
        }

        /// (self.lo, self.lo).
        #[inline(always)]
        pub(crate) fn splat_lo(self) -> Self {
            Self([self.0[0], self.0[0]])
        }

        /// (self.hi, self.hi).
        #[inline(always)]
        pub(crate) fn splat_hi(self) -> Self {
            Self([self.0[1], self.0[1]])
        }

        /// (self.lo · other.lo, self.hi): the product of the low lanes only.
        #[inline(always)]
        pub(crate) fn mul_lo(self, other: Self) -> Self {
            Self([self.0[0] * other.0[0], self.0[1]])
        }

        /// (self.lo + other.lo, self.hi): the sum of the low lanes only.
        #[inline(always)]
        pub(crate) fn add_lo(self, other: Self) -> Self {
            Self([self.0[0] + other.0[0], self.0[1]])
        }
    }

    impl Add for F64x2 {
        type Output = Self;
        #[inline(always)]
        fn add(self, other: Self) -> Self {
            Self([self.0[0] + other.0[0], self.0[1] + other.0[1]])
        }
    }

    impl Sub for F64x2 {
        type Output = Self;
        #[inline(always)]
        fn sub(self, other: Self) -> Self {
            Self([self.0[0] - other.0[0], self.0[1] - other.0[1]])
        }
    }

    impl Mul for F64x2 {
        type Output = Self;
        #[inline(always)]
        fn mul(self, other: Self) -> Self {
            Self([self.0[0] * other.0[0], self.0[1] * other.0[1]])
        }
    }
}

impl From<f64> for F64x2 {
    /// Both lanes `x`.
    #[inline(always)]
    fn from(x: f64) -> Self {
        Self::splat(x)
    }
}

impl F64x2 {
    /// (p.x, p.y).
    #[inline(always)]
    pub(crate) fn xy(p: DVec3) -> Self {
        Self::new(p.x, p.y)
    }
}
