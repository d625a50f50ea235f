//! Four-lane single-precision vectors for the wide BVH and the triangle
//! packets: SSE2 through `std::arch` on x86-64 (part of that target's
//! baseline, so no runtime detection is needed and the code is always
//! safe to run), plain arrays elsewhere.
//!
//! Every operation is the IEEE operation of its scalar counterpart (no
//! fused multiply-add, no approximate reciprocal), so a computation
//! written lane-wise gives bit-identical results to the same computation
//! written with `f32`. `min` and `max` follow SSE's rule: `a.min(b)` is
//! `if a < b { a } else { b }`, so a NaN in `a` yields `b`.
//!
//! ```
//! use quasar::geometry::simd::F4;
//!
//! let a = F4::new([1.0, 2.0, 3.0, 4.0]);
//! let b = F4::splat(2.5);
//! assert_eq!((a * b).to_array(), [2.5, 5.0, 7.5, 10.0]);
//! assert_eq!(a.lt(b).bits(), 0b0011);
//! let t = F4::transpose([a, b, a, b]);
//! assert_eq!(t[1].to_array(), [2.0, 2.5, 2.0, 2.5]);
//! ```

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Sub};

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// Four `f32` lanes.
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub struct F4(
    #[cfg(target_arch = "x86_64")] __m128,
    #[cfg(not(target_arch = "x86_64"))] [f32; 4],
);

/// A four-lane mask (all ones or all zeros per lane).
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub struct M4(
    #[cfg(target_arch = "x86_64")] __m128,
    #[cfg(not(target_arch = "x86_64"))] [bool; 4],
);

// SAFETY (whole x86-64 section): SSE and SSE2 are part of the x86-64
// baseline, so these intrinsics are available on every CPU that runs the
// binary; loads and stores go through references to `[f32; 4]`.
#[cfg(target_arch = "x86_64")]
impl F4 {
    /// The lanes of an array.
    #[inline(always)]
    pub fn new(v: [f32; 4]) -> F4 {
        unsafe { F4(_mm_loadu_ps(v.as_ptr())) }
    }
    /// Loads an array.
    #[inline(always)]
    pub fn load(v: &[f32; 4]) -> F4 {
        unsafe { F4(_mm_loadu_ps(v.as_ptr())) }
    }
    /// All lanes `x`.
    #[inline(always)]
    pub fn splat(x: f32) -> F4 {
        unsafe { F4(_mm_set1_ps(x)) }
    }
    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f32; 4] {
        let mut out = [0.0f32; 4];
        unsafe { _mm_storeu_ps(out.as_mut_ptr(), self.0) };
        out
    }
    /// Lane-wise `if self < o { self } else { o }`.
    #[inline(always)]
    pub fn min(self, o: F4) -> F4 {
        unsafe { F4(_mm_min_ps(self.0, o.0)) }
    }
    /// Lane-wise `if self > o { self } else { o }`.
    #[inline(always)]
    pub fn max(self, o: F4) -> F4 {
        unsafe { F4(_mm_max_ps(self.0, o.0)) }
    }
    /// Lane-wise absolute value.
    #[inline(always)]
    pub fn abs(self) -> F4 {
        unsafe { F4(_mm_andnot_ps(_mm_set1_ps(-0.0), self.0)) }
    }
    /// Lane-wise `self` negated where `of`'s sign bit is set (exact).
    #[inline(always)]
    pub fn flip_sign(self, of: F4) -> F4 {
        unsafe { F4(_mm_xor_ps(self.0, _mm_and_ps(of.0, _mm_set1_ps(-0.0)))) }
    }
    /// Lane-wise `self < o`.
    #[inline(always)]
    pub fn lt(self, o: F4) -> M4 {
        unsafe { M4(_mm_cmplt_ps(self.0, o.0)) }
    }
    /// Lane-wise `self <= o`.
    #[inline(always)]
    pub fn le(self, o: F4) -> M4 {
        unsafe { M4(_mm_cmple_ps(self.0, o.0)) }
    }
    /// Lane-wise `self > o`.
    #[inline(always)]
    pub fn gt(self, o: F4) -> M4 {
        unsafe { M4(_mm_cmpgt_ps(self.0, o.0)) }
    }
    /// Lane-wise `self >= o`.
    #[inline(always)]
    pub fn ge(self, o: F4) -> M4 {
        unsafe { M4(_mm_cmpge_ps(self.0, o.0)) }
    }
    /// Lane-wise `self == o`.
    #[inline(always)]
    pub fn eq(self, o: F4) -> M4 {
        unsafe { M4(_mm_cmpeq_ps(self.0, o.0)) }
    }
    /// Lane-wise "is NaN".
    #[inline(always)]
    pub fn is_nan(self) -> M4 {
        unsafe { M4(_mm_cmpunord_ps(self.0, self.0)) }
    }
    /// Lane-wise `if m { a } else { b }`.
    #[inline(always)]
    pub fn select(m: M4, a: F4, b: F4) -> F4 {
        unsafe { F4(_mm_or_ps(_mm_and_ps(m.0, a.0), _mm_andnot_ps(m.0, b.0))) }
    }
}

#[cfg(target_arch = "x86_64")]
impl F4 {
    /// The transpose of four rows: lane `j` of result `i` is lane `i` of
    /// row `j` (`_MM_TRANSPOSE4_PS`).
    #[inline(always)]
    pub fn transpose(r: [F4; 4]) -> [F4; 4] {
        // SAFETY: SSE, in the x86-64 baseline; register operations only.
        unsafe {
            let t0 = _mm_unpacklo_ps(r[0].0, r[1].0);
            let t1 = _mm_unpacklo_ps(r[2].0, r[3].0);
            let t2 = _mm_unpackhi_ps(r[0].0, r[1].0);
            let t3 = _mm_unpackhi_ps(r[2].0, r[3].0);
            [
                F4(_mm_movelh_ps(t0, t1)),
                F4(_mm_movehl_ps(t1, t0)),
                F4(_mm_movelh_ps(t2, t3)),
                F4(_mm_movehl_ps(t3, t2)),
            ]
        }
    }
}

/// Lanes 0–2 are `x`, `y`, `z`; lane 3 is unspecified (glam leaves it so).
#[cfg(target_arch = "x86_64")]
impl From<glam::Vec3A> for F4 {
    #[inline(always)]
    fn from(v: glam::Vec3A) -> F4 {
        F4(__m128::from(v))
    }
}

#[cfg(target_arch = "x86_64")]
impl M4 {
    /// Bit `i` set where lane `i` is true.
    #[inline(always)]
    pub fn bits(self) -> u32 {
        unsafe { _mm_movemask_ps(self.0) as u32 }
    }
    /// Lane-wise `self && !o`.
    #[inline(always)]
    pub fn and_not(self, o: M4) -> M4 {
        unsafe { M4(_mm_andnot_ps(o.0, self.0)) }
    }
}

#[cfg(target_arch = "x86_64")]
macro_rules! binop {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                unsafe { F4($intr(self.0, o.0)) }
            }
        }
    };
}
#[cfg(target_arch = "x86_64")]
binop!(Add, add, _mm_add_ps);
#[cfg(target_arch = "x86_64")]
binop!(Sub, sub, _mm_sub_ps);
#[cfg(target_arch = "x86_64")]
binop!(Mul, mul, _mm_mul_ps);
#[cfg(target_arch = "x86_64")]
binop!(Div, div, _mm_div_ps);

#[cfg(target_arch = "x86_64")]
impl BitAnd for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitand(self, o: M4) -> M4 {
        unsafe { M4(_mm_and_ps(self.0, o.0)) }
    }
}
#[cfg(target_arch = "x86_64")]
impl BitOr for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitor(self, o: M4) -> M4 {
        unsafe { M4(_mm_or_ps(self.0, o.0)) }
    }
}

// The portable fallback: the same operations lane by lane.
#[cfg(not(target_arch = "x86_64"))]
impl F4 {
    /// The lanes of an array.
    #[inline(always)]
    pub fn new(v: [f32; 4]) -> F4 {
        F4(v)
    }
    /// Loads an array.
    #[inline(always)]
    pub fn load(v: &[f32; 4]) -> F4 {
        F4(*v)
    }
    /// All lanes `x`.
    #[inline(always)]
    pub fn splat(x: f32) -> F4 {
        F4([x; 4])
    }
    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f32; 4] {
        self.0
    }
    #[inline(always)]
    fn map2(self, o: F4, f: impl Fn(f32, f32) -> f32) -> F4 {
        F4(std::array::from_fn(|i| f(self.0[i], o.0[i])))
    }
    #[inline(always)]
    fn cmp(self, o: F4, f: impl Fn(f32, f32) -> bool) -> M4 {
        M4(std::array::from_fn(|i| f(self.0[i], o.0[i])))
    }
    /// Lane-wise `if self < o { self } else { o }`.
    #[inline(always)]
    pub fn min(self, o: F4) -> F4 {
        self.map2(o, |a, b| if a < b { a } else { b })
    }
    /// Lane-wise `if self > o { self } else { o }`.
    #[inline(always)]
    pub fn max(self, o: F4) -> F4 {
        self.map2(o, |a, b| if a > b { a } else { b })
    }
    /// Lane-wise absolute value.
    #[inline(always)]
    pub fn abs(self) -> F4 {
        F4(self.0.map(f32::abs))
    }
    /// Lane-wise `self` negated where `of`'s sign bit is set (exact).
    #[inline(always)]
    pub fn flip_sign(self, of: F4) -> F4 {
        self.map2(of, |a, b| if b.is_sign_negative() { -a } else { a })
    }
    /// Lane-wise `self < o`.
    #[inline(always)]
    pub fn lt(self, o: F4) -> M4 {
        self.cmp(o, |a, b| a < b)
    }
    /// Lane-wise `self <= o`.
    #[inline(always)]
    pub fn le(self, o: F4) -> M4 {
        self.cmp(o, |a, b| a <= b)
    }
    /// Lane-wise `self > o`.
    #[inline(always)]
    pub fn gt(self, o: F4) -> M4 {
        self.cmp(o, |a, b| a > b)
    }
    /// Lane-wise `self >= o`.
    #[inline(always)]
    pub fn ge(self, o: F4) -> M4 {
        self.cmp(o, |a, b| a >= b)
    }
    /// Lane-wise `self == o`.
    #[inline(always)]
    pub fn eq(self, o: F4) -> M4 {
        self.cmp(o, |a, b| a == b)
    }
    /// Lane-wise "is NaN".
    #[inline(always)]
    pub fn is_nan(self) -> M4 {
        M4(self.0.map(f32::is_nan))
    }
    /// Lane-wise `if m { a } else { b }`.
    #[inline(always)]
    pub fn select(m: M4, a: F4, b: F4) -> F4 {
        F4(std::array::from_fn(
            |i| if m.0[i] { a.0[i] } else { b.0[i] },
        ))
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl F4 {
    /// The transpose of four rows: lane `j` of result `i` is lane `i` of
    /// row `j`.
    #[inline(always)]
    pub fn transpose(r: [F4; 4]) -> [F4; 4] {
        std::array::from_fn(|i| F4(std::array::from_fn(|j| r[j].0[i])))
    }
}

/// Lanes 0–2 are `x`, `y`, `z`; lane 3 is unspecified (0 here).
#[cfg(not(target_arch = "x86_64"))]
impl From<glam::Vec3A> for F4 {
    #[inline(always)]
    fn from(v: glam::Vec3A) -> F4 {
        F4([v.x, v.y, v.z, 0.0])
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl M4 {
    /// Bit `i` set where lane `i` is true.
    #[inline(always)]
    pub fn bits(self) -> u32 {
        (0..4).map(|i| (self.0[i] as u32) << i).sum()
    }
    /// Lane-wise `self && !o`.
    #[inline(always)]
    pub fn and_not(self, o: M4) -> M4 {
        M4(std::array::from_fn(|i| self.0[i] && !o.0[i]))
    }
}

#[cfg(not(target_arch = "x86_64"))]
macro_rules! binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                self.map2(o, |a, b| a $op b)
            }
        }
    };
}
#[cfg(not(target_arch = "x86_64"))]
binop!(Add, add, +);
#[cfg(not(target_arch = "x86_64"))]
binop!(Sub, sub, -);
#[cfg(not(target_arch = "x86_64"))]
binop!(Mul, mul, *);
#[cfg(not(target_arch = "x86_64"))]
binop!(Div, div, /);

#[cfg(not(target_arch = "x86_64"))]
impl BitAnd for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitand(self, o: M4) -> M4 {
        M4(std::array::from_fn(|i| self.0[i] && o.0[i]))
    }
}
#[cfg(not(target_arch = "x86_64"))]
impl BitOr for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitor(self, o: M4) -> M4 {
        M4(std::array::from_fn(|i| self.0[i] || o.0[i]))
    }
}

/// What the lane-wise triangle test needs of a vector of `f32` lanes, so
/// that one generic test serves [`F4`] and the AVX2 `F8` of
/// [`super::simd8`] and both compute the same lanes bit for bit.
///
/// # Safety
/// [`Lanes::splat`] and [`Lanes::load_rows`] may only be called where the
/// type's instructions exist (always for [`F4`]; AVX2 for `F8`).
pub unsafe trait Lanes:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// The matching mask type.
    type Mask: Copy + BitAnd<Output = Self::Mask> + BitOr<Output = Self::Mask> + LaneMask;
    /// Number of lanes.
    const N: usize;
    /// All lanes `x`.
    ///
    /// # Safety
    /// The type's instructions must be available.
    unsafe fn splat(x: f32) -> Self;
    /// The row at byte `offset` of four-lane rows, lanes `4 i .. 4 i + 4`
    /// from row `offset / 16` of `rows[i]` (a byte offset, so that the
    /// offsets of one axis in the three vertices differ by constants the
    /// loads take as displacements).
    ///
    /// # Safety
    /// The type's instructions must be available, `offset` must be a
    /// multiple of 16 below `9 · 16`, and `rows` must hold `N / 4` rows.
    unsafe fn load_rows(rows: &[&[[f32; 4]; 9]], offset: usize) -> Self;
    /// Stores the lanes in the first `N` entries of `out`.
    fn store(self, out: &mut [f32; 8]);
    /// Lane `i` (`i < N`).
    fn lane(self, i: usize) -> f32;
    /// Lane-wise `if self < o { self } else { o }`.
    fn min(self, o: Self) -> Self;
    /// Lane-wise `if self > o { self } else { o }`.
    fn max(self, o: Self) -> Self;
    /// Lane-wise absolute value.
    fn abs(self) -> Self;
    /// Lane-wise `self` negated where `of`'s sign bit is set (exact).
    fn flip_sign(self, of: Self) -> Self;
    /// Lane-wise `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// Lane-wise `self <= o`.
    fn le(self, o: Self) -> Self::Mask;
    /// Lane-wise `self > o`.
    fn gt(self, o: Self) -> Self::Mask;
    /// Lane-wise `self >= o`.
    fn ge(self, o: Self) -> Self::Mask;
    /// Lane-wise `self == o`.
    fn eq(self, o: Self) -> Self::Mask;
    /// Lane-wise "is NaN".
    fn is_nan(self) -> Self::Mask;
}

/// The row at byte `offset` of `rows`.
///
/// # Safety
/// `offset` must be a multiple of 16 below `9 · 16`.
#[inline(always)]
pub(crate) unsafe fn row_at(rows: &[[f32; 4]; 9], offset: usize) -> *const [f32; 4] {
    (rows as *const [[f32; 4]; 9] as *const u8).add(offset) as *const [f32; 4]
}

/// What the triangle test needs of a lane mask.
pub trait LaneMask {
    /// Bit `i` set where lane `i` is true.
    fn bits(self) -> u32;
    /// Lane-wise `self && !o`.
    fn and_not(self, o: Self) -> Self;
}

// SAFETY: F4's instructions exist on every target (SSE2 is in the x86-64
// baseline; elsewhere they are plain arrays).
unsafe impl Lanes for F4 {
    type Mask = M4;
    const N: usize = 4;
    #[inline(always)]
    unsafe fn splat(x: f32) -> F4 {
        F4::splat(x)
    }
    #[inline(always)]
    unsafe fn load_rows(rows: &[&[[f32; 4]; 9]], offset: usize) -> F4 {
        F4::load(&*row_at(rows.get_unchecked(0), offset))
    }
    #[inline(always)]
    fn store(self, out: &mut [f32; 8]) {
        out[..4].copy_from_slice(&self.to_array());
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f32 {
        self.to_array()[i & 3]
    }
    #[inline(always)]
    fn min(self, o: F4) -> F4 {
        F4::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: F4) -> F4 {
        F4::max(self, o)
    }
    #[inline(always)]
    fn abs(self) -> F4 {
        F4::abs(self)
    }
    #[inline(always)]
    fn flip_sign(self, of: F4) -> F4 {
        F4::flip_sign(self, of)
    }
    #[inline(always)]
    fn lt(self, o: F4) -> M4 {
        F4::lt(self, o)
    }
    #[inline(always)]
    fn le(self, o: F4) -> M4 {
        F4::le(self, o)
    }
    #[inline(always)]
    fn gt(self, o: F4) -> M4 {
        F4::gt(self, o)
    }
    #[inline(always)]
    fn ge(self, o: F4) -> M4 {
        F4::ge(self, o)
    }
    #[inline(always)]
    fn eq(self, o: F4) -> M4 {
        F4::eq(self, o)
    }
    #[inline(always)]
    fn is_nan(self) -> M4 {
        F4::is_nan(self)
    }
}

impl LaneMask for M4 {
    #[inline(always)]
    fn bits(self) -> u32 {
        M4::bits(self)
    }
    #[inline(always)]
    fn and_not(self, o: M4) -> M4 {
        M4::and_not(self, o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_max_follow_the_sse_nan_rule() {
        let a = F4::new([f32::NAN, 1.0, 3.0, -0.0]);
        let b = F4::new([2.0, f32::NAN, 2.0, 0.0]);
        let mn = a.min(b).to_array();
        let mx = a.max(b).to_array();
        assert_eq!(mn[0], 2.0);
        assert!(mn[1].is_nan());
        assert_eq!(mn[2], 2.0);
        assert_eq!(mx[0], 2.0);
        assert!(mx[1].is_nan());
        assert_eq!(mx[2], 3.0);
        assert_eq!(a.is_nan().bits(), 0b0001);
        let s = F4::select(a.gt(b), F4::splat(1.0), F4::splat(0.0));
        assert_eq!(s.to_array(), [0.0, 0.0, 1.0, 0.0]);
        assert_eq!(
            F4::new([-1.0, 2.0, -0.0, 4.0]).abs().to_array(),
            [1.0, 2.0, 0.0, 4.0]
        );
    }
}
