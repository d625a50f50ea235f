//! Eight-lane single-precision vectors (AVX2 through `std::arch`) for the
//! 8-wide BVH of [`super::bvh8`], x86-64 only.
//!
//! AVX2 is not in the x86-64 baseline, so every way to make an [`F8`] is
//! an `unsafe fn` whose contract is that the CPU has AVX2 (checked once,
//! with `is_x86_feature_detected!`, when the BVH is built). A value of the
//! type is therefore the proof that its instructions exist, and the
//! operations on it are safe. They are `#[inline(always)]` and meant to be
//! used inside `#[target_feature(enable = "avx2,fma")]` functions, where
//! the intrinsics inline to single instructions.
//!
//! As in [`super::simd`], every operation is the IEEE operation of its
//! scalar counterpart (no fused multiply-add), so lane-wise code gives the
//! same bits as the four-lane and the scalar code.

use super::simd::{row_at, LaneMask, Lanes};
use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Sub};

/// Eight `f32` lanes.
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub struct F8(__m256);

/// An eight-lane mask (all ones or all zeros per lane).
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub struct M8(__m256);

/// True when the CPU runs the 8-wide code (AVX2 and FMA).
pub fn available() -> bool {
    is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
}

// SAFETY (the operations below): an `F8` or `M8` exists only where AVX2
// does (see the module documentation).
impl F8 {
    /// Loads eight aligned lanes.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[inline(always)]
    pub unsafe fn load(v: &[f32; 8]) -> F8 {
        F8(_mm256_loadu_ps(v.as_ptr()))
    }

    /// `self · b + c` with one rounding (fused multiply-add). Not used by
    /// the triangle test, whose lanes must round as the scalar code does;
    /// the box test of [`super::bvh8`] bounds its error itself.
    #[inline(always)]
    pub fn mul_add(self, b: F8, c: F8) -> F8 {
        // SAFETY: `F8`s exist where AVX2 and FMA were detected.
        F8(unsafe { _mm256_fmadd_ps(self.0, b.0, c.0) })
    }

    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f32; 8] {
        let mut out = [0.0f32; 8];
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) };
        out
    }
}

impl M8 {
    /// Bit `i` set where lane `i` is true.
    #[inline(always)]
    pub fn bits(self) -> u32 {
        unsafe { _mm256_movemask_ps(self.0) as u32 }
    }
}

// SAFETY: the contract of `Lanes` is the contract of this module.
unsafe impl Lanes for F8 {
    type Mask = M8;
    const N: usize = 8;
    #[inline(always)]
    unsafe fn splat(x: f32) -> F8 {
        F8(_mm256_set1_ps(x))
    }
    #[inline(always)]
    unsafe fn load_rows(rows: &[&[[f32; 4]; 9]], offset: usize) -> F8 {
        F8(_mm256_loadu2_m128(
            row_at(rows.get_unchecked(1), offset) as *const f32,
            row_at(rows.get_unchecked(0), offset) as *const f32,
        ))
    }
    #[inline(always)]
    fn store(self, out: &mut [f32; 8]) {
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) };
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f32 {
        // One lane-crossing permute instead of a store and a load.
        unsafe {
            _mm256_cvtss_f32(_mm256_permutevar8x32_ps(
                self.0,
                _mm256_set1_epi32(i as i32),
            ))
        }
    }
    #[inline(always)]
    fn min(self, o: F8) -> F8 {
        unsafe { F8(_mm256_min_ps(self.0, o.0)) }
    }
    #[inline(always)]
    fn max(self, o: F8) -> F8 {
        unsafe { F8(_mm256_max_ps(self.0, o.0)) }
    }
    #[inline(always)]
    fn abs(self) -> F8 {
        unsafe { F8(_mm256_andnot_ps(_mm256_set1_ps(-0.0), self.0)) }
    }
    #[inline(always)]
    fn flip_sign(self, of: F8) -> F8 {
        unsafe {
            F8(_mm256_xor_ps(
                self.0,
                _mm256_and_ps(of.0, _mm256_set1_ps(-0.0)),
            ))
        }
    }
    #[inline(always)]
    fn lt(self, o: F8) -> M8 {
        unsafe { M8(_mm256_cmp_ps::<_CMP_LT_OQ>(self.0, o.0)) }
    }
    #[inline(always)]
    fn le(self, o: F8) -> M8 {
        unsafe { M8(_mm256_cmp_ps::<_CMP_LE_OQ>(self.0, o.0)) }
    }
    #[inline(always)]
    fn gt(self, o: F8) -> M8 {
        unsafe { M8(_mm256_cmp_ps::<_CMP_GT_OQ>(self.0, o.0)) }
    }
    #[inline(always)]
    fn ge(self, o: F8) -> M8 {
        unsafe { M8(_mm256_cmp_ps::<_CMP_GE_OQ>(self.0, o.0)) }
    }
    #[inline(always)]
    fn eq(self, o: F8) -> M8 {
        unsafe { M8(_mm256_cmp_ps::<_CMP_EQ_OQ>(self.0, o.0)) }
    }
    #[inline(always)]
    fn is_nan(self) -> M8 {
        unsafe { M8(_mm256_cmp_ps::<_CMP_UNORD_Q>(self.0, self.0)) }
    }
}

impl LaneMask for M8 {
    #[inline(always)]
    fn bits(self) -> u32 {
        M8::bits(self)
    }
    #[inline(always)]
    fn and_not(self, o: M8) -> M8 {
        unsafe { M8(_mm256_andnot_ps(o.0, self.0)) }
    }
}

macro_rules! binop {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for F8 {
            type Output = F8;
            #[inline(always)]
            fn $f(self, o: F8) -> F8 {
                unsafe { F8($intr(self.0, o.0)) }
            }
        }
    };
}
binop!(Add, add, _mm256_add_ps);
binop!(Sub, sub, _mm256_sub_ps);
binop!(Mul, mul, _mm256_mul_ps);
binop!(Div, div, _mm256_div_ps);

impl BitAnd for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitand(self, o: M8) -> M8 {
        unsafe { M8(_mm256_and_ps(self.0, o.0)) }
    }
}
impl BitOr for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitor(self, o: M8) -> M8 {
        unsafe { M8(_mm256_or_ps(self.0, o.0)) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_match_f4_rules() {
        if !available() {
            return;
        }
        // SAFETY: AVX2 was detected.
        unsafe {
            let a = F8::load(&[f32::NAN, 1.0, 3.0, -0.0, 1.0, 2.0, -5.0, 0.5]);
            let b = F8::load(&[2.0, f32::NAN, 2.0, 0.0, 1.0, 3.0, 4.0, 0.25]);
            let mn = a.min(b).to_array();
            let mx = a.max(b).to_array();
            assert_eq!(mn[0], 2.0);
            assert!(mn[1].is_nan());
            assert_eq!(mx[2], 3.0);
            assert_eq!(&mn[4..], &[1.0, 2.0, -5.0, 0.25]);
            assert_eq!(a.is_nan().bits(), 0b0000_0001);
            assert_eq!(a.lt(b).bits(), 0b0110_0000);
            assert_eq!(a.le(b).bits(), 0b0111_1000);
            assert_eq!(a.eq(b).bits(), 0b0001_1000);
            assert_eq!((a * b - a).to_array()[4], 0.0);
            assert_eq!(a.abs().to_array()[6], 5.0);
            // Every lane, NaNs by their bits (a's NaN has its sign bit clear).
            let f = b.flip_sign(a).to_array();
            assert_eq!(
                f.map(f32::to_bits),
                [2.0f32, f32::NAN, 2.0, -0.0, 1.0, 3.0, -4.0, 0.25].map(f32::to_bits)
            );
            assert_eq!(
                std::array::from_fn::<u32, 8, _>(|i| b.lane(i).to_bits()),
                b.to_array().map(f32::to_bits)
            );
            let rows = [[[1.0f32, 2.0, 3.0, 4.0]; 9], [[5.0f32, 6.0, 7.0, 8.0]; 9]];
            let r = F8::load_rows(&[&rows[0], &rows[1]], 3 * 16).to_array();
            assert_eq!(r, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
        }
    }
}
