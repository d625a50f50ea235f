//! The arc tangent and arc cosine of an environment map's
//! latitude–longitude coordinates, as polynomials: Moshier's Cephes
//! `atanf` and `asinf` (range reduction to |x| ≤ tan π/8 and |x| ≤ ½, a
//! degree-9 odd polynomial each; about 2e-7 relative error). The same IEEE
//! operations, in the same order and without fused multiply-adds, run in a
//! scalar and an eight-lane (AVX2) version, so a batch of directions gets
//! its coordinates eight at a time, bit for bit what the scalar code gives
//! (`EnvironmentMap::coords8`). glibc's `atan2f` and `acosf` were 8 % of the
//! time on lights-textures, and no vector version of them gives their bits.
//!
//! ```
//! use quasar::scene::light::equirect::{acos, atan2};
//! assert!((atan2(1.0, -1.0) - 0.75 * std::f32::consts::PI).abs() < 1e-6);
//! assert!((acos(0.3) - 0.3f32.acos()).abs() < 1e-6);
//! ```

use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// tan(π/8): above it the argument is reduced by π/4 (Cephes' reduction
/// above tan(3π/8) is not needed, the argument being at most 1).
const TAN_PI_8: f32 = 0.414_213_57;

/// atan on |x| ≤ tan(π/8) (Cephes `atanf`).
#[inline(always)]
fn atan_kernel(x: f32) -> f32 {
    let z = x * x;
    (((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1) * z * x + x
}

/// asin on |x| ≤ ½ (Cephes `asinf`), `z = x²`.
#[inline(always)]
fn asin_kernel(x: f32, z: f32) -> f32 {
    ((((4.216_32e-2 * z + 2.418_131e-2) * z + 4.547_002_6e-2) * z + 7.495_300_3e-2) * z
        + 1.666_675_2e-1)
        * z
        * x
        + x
}

/// The angle of (x, y) in [−π, π], as `y.atan2(x)` (within about 2e-7
/// relative; signed zeros as there).
#[inline]
pub fn atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    // a = min / max in [0, 1]: atan of it, then the octant.
    let (lo, hi) = if ay > ax { (ax, ay) } else { (ay, ax) };
    let a = if hi > 0.0 { lo / hi } else { 0.0 };
    let r = if a > TAN_PI_8 {
        FRAC_PI_4 + atan_kernel((a - 1.0) / (a + 1.0))
    } else {
        atan_kernel(a)
    };
    let r = if ay > ax { FRAC_PI_2 - r } else { r };
    // By the sign bits, as IEEE atan2 treats signed zeros (the +y pole,
    // (0, −0), is π, not 0).
    let r = if x.is_sign_negative() { PI - r } else { r };
    if y.is_sign_negative() {
        -r
    } else {
        r
    }
}

/// The arc cosine of `x` in [−1, 1], as `x.acos()` (within about 2e-7
/// relative; NaN outside).
#[inline]
pub fn acos(x: f32) -> f32 {
    let ax = x.abs();
    if ax > 0.5 {
        // acos |x| = 2 asin √((1 − |x|) / 2).
        let z = 0.5 * (1.0 - ax);
        let s = z.sqrt();
        let r = 2.0 * asin_kernel(s, z);
        if x < 0.0 {
            PI - r
        } else {
            r
        }
    } else {
        FRAC_PI_2 - asin_kernel(x, x * x)
    }
}

/// [`atan2`] and [`acos`] on eight lanes (AVX2).
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use super::*;
    use std::arch::x86_64::*;

    /// `x * x` and the polynomial of [`atan_kernel`].
    #[inline(always)]
    unsafe fn atan_kernel8(x: __m256) -> __m256 {
        let c = _mm256_set1_ps;
        let z = _mm256_mul_ps(x, x);
        let mut p = _mm256_sub_ps(_mm256_mul_ps(c(8.053_744_5e-2), z), c(1.387_768_6e-1));
        p = _mm256_add_ps(_mm256_mul_ps(p, z), c(1.997_771_1e-1));
        p = _mm256_sub_ps(_mm256_mul_ps(p, z), c(3.333_295e-1));
        _mm256_add_ps(_mm256_mul_ps(_mm256_mul_ps(p, z), x), x)
    }

    #[inline(always)]
    unsafe fn asin_kernel8(x: __m256, z: __m256) -> __m256 {
        let c = _mm256_set1_ps;
        let mut p = _mm256_add_ps(_mm256_mul_ps(c(4.216_32e-2), z), c(2.418_131e-2));
        p = _mm256_add_ps(_mm256_mul_ps(p, z), c(4.547_002_6e-2));
        p = _mm256_add_ps(_mm256_mul_ps(p, z), c(7.495_300_3e-2));
        p = _mm256_add_ps(_mm256_mul_ps(p, z), c(1.666_675_2e-1));
        _mm256_add_ps(_mm256_mul_ps(_mm256_mul_ps(p, z), x), x)
    }

    /// `b` where `m`, else `a`.
    #[inline(always)]
    unsafe fn sel(m: __m256, b: __m256, a: __m256) -> __m256 {
        _mm256_blendv_ps(a, b, m)
    }

    /// [`atan2`] of eight lanes.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn atan2_8(y: __m256, x: __m256) -> __m256 {
        let c = _mm256_set1_ps;
        let abs = |v| _mm256_andnot_ps(c(-0.0), v);
        let (ax, ay) = (abs(x), abs(y));
        let steep = _mm256_cmp_ps::<_CMP_GT_OQ>(ay, ax);
        let lo = sel(steep, ax, ay);
        let hi = sel(steep, ay, ax);
        let zero = _mm256_setzero_ps();
        let a = sel(
            _mm256_cmp_ps::<_CMP_GT_OQ>(hi, zero),
            _mm256_div_ps(lo, hi),
            zero,
        );
        let one = c(1.0);
        let reduced = _mm256_div_ps(_mm256_sub_ps(a, one), _mm256_add_ps(a, one));
        let far = _mm256_cmp_ps::<_CMP_GT_OQ>(a, c(TAN_PI_8));
        let r = sel(
            far,
            _mm256_add_ps(c(FRAC_PI_4), atan_kernel8(reduced)),
            atan_kernel8(a),
        );
        let r = sel(steep, _mm256_sub_ps(c(FRAC_PI_2), r), r);
        // blendv selects by the sign bit: that of x, then of y.
        let r = sel(x, _mm256_sub_ps(c(PI), r), r);
        sel(y, _mm256_xor_ps(r, c(-0.0)), r)
    }

    /// [`acos`] of eight lanes.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn acos8(x: __m256) -> __m256 {
        let c = _mm256_set1_ps;
        let ax = _mm256_andnot_ps(c(-0.0), x);
        let z = _mm256_mul_ps(c(0.5), _mm256_sub_ps(c(1.0), ax));
        let s = _mm256_sqrt_ps(z);
        let r = _mm256_mul_ps(c(2.0), asin_kernel8(s, z));
        let wide = sel(
            _mm256_cmp_ps::<_CMP_LT_OQ>(x, _mm256_setzero_ps()),
            _mm256_sub_ps(c(PI), r),
            r,
        );
        let near = _mm256_sub_ps(c(FRAC_PI_2), asin_kernel8(x, _mm256_mul_ps(x, x)));
        sel(_mm256_cmp_ps::<_CMP_GT_OQ>(ax, c(0.5)), wide, near)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::pcg32::Pcg32;

    /// Within 3e-7 of the angle (relative, and absolute near zero) over
    /// the whole circle and the whole of [−1, 1].
    #[test]
    fn close_to_the_library_functions() {
        let mut rng = Pcg32::new(5, 9);
        let mut worst = (0.0f64, 0.0f64);
        for k in 0..200_000 {
            let phi = (rng.next_f32() as f64 * 2.0 - 1.0) * std::f64::consts::PI;
            let r = 10f64.powf(rng.next_f32() as f64 * 6.0 - 3.0);
            let (y, x) = ((r * phi.sin()) as f32, (r * phi.cos()) as f32);
            let want = (y as f64).atan2(x as f64);
            let e = (atan2(y, x) as f64 - want).abs() / want.abs().max(1.0);
            worst.0 = worst.0.max(e);
            let v = if k % 2 == 0 {
                rng.next_f32() * 2.0 - 1.0
            } else {
                1.0 - rng.next_f32() * 1e-3
            };
            let want = (v as f64).acos();
            let e = (acos(v) as f64 - want).abs() / want.max(1e-3);
            worst.1 = worst.1.max(e);
        }
        assert!(worst.0 < 3e-7 && worst.1 < 3e-7, "{worst:?}");
        for (y, x, want) in [
            (0.0, 1.0, 0.0),
            (1.0, 0.0, FRAC_PI_2),
            (0.0, -1.0, PI),
            (-1.0, 0.0, -FRAC_PI_2),
            (0.0, -0.0, PI),
            (-0.0, -0.0, -PI),
            (-0.0, 1.0, -0.0),
        ] {
            let got = atan2(y, x);
            assert!((got - want).abs() <= 2.0 * f32::EPSILON, "{y} {x}");
            assert_eq!(got.is_sign_negative(), want.is_sign_negative());
        }
        assert_eq!((acos(1.0), acos(0.0)), (0.0, FRAC_PI_2));
        assert!((acos(-1.0) - PI).abs() <= f32::EPSILON && acos(1.5).is_nan());
    }

    /// The eight lanes give the scalar bits, edge cases included.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn lanes_are_the_scalar_functions() {
        use std::arch::x86_64::*;
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut rng = Pcg32::new(1, 4);
        let mut v: Vec<f32> = (0..80_000).map(|_| (rng.next_f32() - 0.5) * 4.0).collect();
        v.extend([
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            -0.5,
            TAN_PI_8,
            2.414_213_6,
            f32::NAN,
            f32::INFINITY,
            f32::MIN_POSITIVE,
            1e-30,
            0.999_999_9,
            -0.999_999_9,
            3.0,
            -3.0,
        ]);
        while !v.len().is_multiple_of(16) {
            v.push(0.25);
        }
        for w in v.chunks(16) {
            let (y, x) = (&w[..8], &w[8..]);
            let mut got = [[0.0f32; 8]; 3];
            // SAFETY: checked above.
            unsafe {
                let (ly, lx) = (_mm256_loadu_ps(y.as_ptr()), _mm256_loadu_ps(x.as_ptr()));
                _mm256_storeu_ps(got[0].as_mut_ptr(), x86::atan2_8(ly, lx));
                _mm256_storeu_ps(got[1].as_mut_ptr(), x86::atan2_8(lx, ly));
                _mm256_storeu_ps(got[2].as_mut_ptr(), x86::acos8(ly));
            }
            for k in 0..8 {
                let want = [atan2(y[k], x[k]), atan2(x[k], y[k]), acos(y[k])];
                for (g, w) in got.iter().zip(want) {
                    assert_eq!(g[k].to_bits(), w.to_bits(), "{} {}", y[k], x[k]);
                }
            }
        }
    }
}
