//! Warps from the unit square to disks, hemispheres, spheres, cones and
//! triangles, and to linear and bilinear densities on the square, each with
//! its density (Shirley & Chiu 1997; pbrt-v4 §A.5).
//!
//! ```
//! use glam::Vec2;
//! use quasar::sampling::warp;
//! let d = warp::square_to_cosine_hemisphere(Vec2::new(0.3, 0.8));
//! assert!((d.length() - 1.0).abs() < 1e-6 && d.z >= 0.0);
//! assert!((warp::cosine_hemisphere_pdf(d) - d.z / std::f32::consts::PI).abs() < 1e-7);
//! ```

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_4, PI};

/// Shirley–Chiu concentric map of the square onto the unit disk.
#[inline]
pub fn square_to_uniform_disk_concentric(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    // θ = a or π/2 − a with |a| ≤ π/4, so (cos θ, sin θ) is (cos a, sin a)
    // or (sin a, cos a): the short polynomials of `sin_cos_quarter`, no
    // range reduction, and the same operations as the eight-lane kernel.
    if o.x.abs() > o.y.abs() {
        let (s, c) = sin_cos_quarter(FRAC_PI_4 * (o.y / o.x));
        Vec2::new(o.x * c, o.x * s)
    } else {
        let (s, c) = sin_cos_quarter(FRAC_PI_4 * (o.x / o.y));
        Vec2::new(o.y * s, o.y * c)
    }
}

/// `(sin a, cos a)` for `|a| ≤ π/4` (the concentric map's angles): the
/// single-precision minimax polynomials of Cephes' `sinf` and `cosf`
/// (Moshier 1989, for that interval), by Horner's rule in plain products
/// and sums (no fused multiply-add, so that the eight-lane kernel rounds
/// alike). Within 0.96 · 2⁻²⁴ of the exact values on the interval (the
/// unit test checks 2 · 2⁻²⁴).
#[inline(always)]
pub fn sin_cos_quarter(a: f32) -> (f32, f32) {
    let ([s0, s1, s2], [c0, c1, c2]) = (SIN_QUARTER, COS_QUARTER);
    let z = a * a;
    let s = ((s0 * z + s1) * z + s2) * z * a + a;
    let c = ((c0 * z + c1) * z + c2) * z * z - 0.5 * z + 1.0;
    (s, c)
}

/// The coefficients of [`sin_cos_quarter`]'s polynomials, highest power
/// first: sin a = a + a z (s₂ + z (s₁ + z s₀)), cos a = 1 − z / 2 +
/// z² (c₂ + z (c₁ + z c₀)), z = a². Shared with the eight-lane kernel's copy
/// of the evaluation, which must round alike.
pub(crate) const SIN_QUARTER: [f32; 3] = [-1.951_529_6e-4, 8.332_161e-3, -1.666_665_5e-1];
/// See [`SIN_QUARTER`].
pub(crate) const COS_QUARTER: [f32; 3] = [2.443_315_7e-5, -1.388_731_6e-3, 4.166_664_6e-2];

/// Density of [`square_to_uniform_disk_concentric`] per unit area.
#[inline]
pub fn uniform_disk_pdf() -> f32 {
    FRAC_1_PI
}

/// Cosine-weighted hemisphere about +z (Malley's method).
#[inline]
pub fn square_to_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = square_to_uniform_disk_concentric(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Density of [`square_to_cosine_hemisphere`] per unit solid angle.
#[inline]
pub fn cosine_hemisphere_pdf(w: Vec3) -> f32 {
    w.z.max(0.0) * FRAC_1_PI
}

/// Uniform hemisphere about +z.
#[inline]
pub fn square_to_uniform_hemisphere(u: Vec2) -> Vec3 {
    let z = u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = (2.0 * PI * u.y).sin_cos();
    Vec3::new(r * c, r * s, z)
}

/// Density of [`square_to_uniform_hemisphere`] per unit solid angle.
#[inline]
pub fn uniform_hemisphere_pdf(w: Vec3) -> f32 {
    if w.z >= 0.0 {
        0.5 * FRAC_1_PI
    } else {
        0.0
    }
}

/// Uniform sphere.
#[inline]
pub fn square_to_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = (2.0 * PI * u.y).sin_cos();
    Vec3::new(r * c, r * s, z)
}

/// Density of [`square_to_uniform_sphere`] per unit solid angle.
#[inline]
pub fn uniform_sphere_pdf() -> f32 {
    0.25 * FRAC_1_PI
}

/// Uniform cone about +z with half-angle `acos(cos_max)`.
#[inline]
pub fn square_to_uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let z = 1.0 - u.x * (1.0 - cos_max);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = (2.0 * PI * u.y).sin_cos();
    Vec3::new(r * c, r * s, z)
}

/// Density of [`square_to_uniform_cone`] per unit solid angle.
#[inline]
pub fn uniform_cone_pdf(cos_max: f32) -> f32 {
    1.0 / (2.0 * PI * (1.0 - cos_max))
}

/// Uniform barycentric coordinates (b1, b2) on a triangle (the square-root
/// parameterization, Osada et al. 2002): the point is
/// `(1 - b1 - b2) p0 + b1 p1 + b2 p2`.
#[inline]
pub fn square_to_uniform_triangle(u: Vec2) -> Vec2 {
    let t = (1.0 - u.x).max(0.0).sqrt();
    Vec2::new(1.0 - t, u.y * t)
}

/// Inverse CDF of the tent density `1 - |x|` on [-1, 1].
#[inline]
pub fn sample_tent(u: f32) -> f32 {
    if u < 0.5 {
        (2.0 * u).sqrt() - 1.0
    } else {
        1.0 - (2.0 - 2.0 * u).max(0.0).sqrt()
    }
}

/// Inverse CDF of the linear density on [0, 1] through `a` at 0 and `b` at
/// 1 (`a, b ≥ 0`, not both 0): `p(x) = 2((1 − x) a + x b) / (a + b)`. The
/// root of the CDF's quadratic in the form without cancellation (pbrt-v4
/// `SampleLinear`).
#[inline]
pub fn sample_linear(u: f32, a: f32, b: f32) -> f32 {
    if u == 0.0 && a == 0.0 {
        return 0.0;
    }
    let x = u * (a + b) / (a + (a * a + u * (b * b - a * a)).max(0.0).sqrt());
    x.min(1.0 - f32::EPSILON / 2.0)
}

/// Density of [`sample_linear`] at `x` in [0, 1].
#[inline]
pub fn linear_pdf(x: f32, a: f32, b: f32) -> f32 {
    if !(0.0..=1.0).contains(&x) || a + b == 0.0 {
        return 0.0;
    }
    2.0 * ((1.0 - x) * a + x * b) / (a + b)
}

/// The bilinear function through corner values `w` = [(0,0), (1,0), (0,1),
/// (1,1)] at `p` in [0, 1]².
#[inline]
pub fn bilinear(p: Vec2, w: [f32; 4]) -> f32 {
    (1.0 - p.x) * (1.0 - p.y) * w[0]
        + p.x * (1.0 - p.y) * w[1]
        + (1.0 - p.x) * p.y * w[2]
        + p.x * p.y * w[3]
}

/// A point of the unit square with density proportional to the bilinear
/// interpolation of the non-negative corner values `w` (order as
/// [`bilinear`]): the marginal in y is linear, then x given y is linear.
#[inline]
pub fn square_to_bilinear(u: Vec2, w: [f32; 4]) -> Vec2 {
    let y = sample_linear(u.y, w[0] + w[1], w[2] + w[3]);
    let x = sample_linear(
        u.x,
        (1.0 - y) * w[0] + y * w[2],
        (1.0 - y) * w[1] + y * w[3],
    );
    Vec2::new(x, y)
}

/// Density of [`square_to_bilinear`] at `p` (0 when every corner is 0).
#[inline]
pub fn bilinear_pdf(p: Vec2, w: [f32; 4]) -> f32 {
    let sum = w[0] + w[1] + w[2] + w[3];
    if !(sum > 0.0 && p.cmpge(Vec2::ZERO).all() && p.cmple(Vec2::ONE).all()) {
        return 0.0;
    }
    4.0 * bilinear(p, w) / sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_quarter_is_accurate() {
        let n = 200_000;
        let (mut es, mut ec) = (0.0f64, 0.0f64);
        for k in 0..=n {
            let a = (-1.0 + 2.0 * k as f32 / n as f32) * FRAC_PI_4;
            let (s, c) = sin_cos_quarter(a);
            es = es.max((s as f64 - (a as f64).sin()).abs());
            ec = ec.max((c as f64 - (a as f64).cos()).abs());
        }
        // 2 units of 2^-24 (half an ulp of 1 is 2^-24).
        let tol = 2.0 * (2.0f64).powi(-24);
        assert!(es <= tol && ec <= tol, "sin {es:e}, cos {ec:e}");
        assert_eq!(sin_cos_quarter(0.0), (0.0, 1.0));
    }

    #[test]
    fn disk_points_inside() {
        for i in 0..64 {
            for j in 0..64 {
                let u = Vec2::new(i as f32 / 63.0, j as f32 / 63.0);
                assert!(square_to_uniform_disk_concentric(u).length() <= 1.0 + 1e-6);
            }
        }
    }

    #[test]
    fn tent_inverse_cdf() {
        assert_eq!(sample_tent(0.5), 0.0);
        assert!((sample_tent(0.0) + 1.0).abs() < 1e-6);
        assert!((sample_tent(1.0) - 1.0).abs() < 1e-6);
        // CDF at x = -0.5 is 1/8.
        assert!((sample_tent(0.125) + 0.5).abs() < 1e-6);
    }

    #[test]
    fn cone_inside() {
        let c = 0.9;
        for i in 0..100 {
            let w = square_to_uniform_cone(Vec2::new(i as f32 / 100.0, 0.3), c);
            assert!(w.z >= c - 1e-6);
        }
    }
    #[test]
    fn linear_inverts_its_cdf() {
        for &(a, b) in &[(1.0f32, 3.0f32), (2.0, 0.0), (0.0, 5.0), (1.0, 1.0)] {
            for k in 0..=20 {
                let u = k as f32 / 20.0;
                let x = sample_linear(u, a, b);
                // CDF(x) = (a x + (b − a) x² / 2) · 2 / (a + b).
                let cdf = (a * x + 0.5 * (b - a) * x * x) * 2.0 / (a + b);
                assert!(
                    (cdf - u).abs() < 2e-6,
                    "a {a} b {b} u {u}: x {x}, cdf {cdf}"
                );
                assert!((0.0..1.0).contains(&x));
            }
        }
        // The density integrates to 1 (midpoint rule, exact for a line).
        let m: f32 = (0..10)
            .map(|i| linear_pdf((i as f32 + 0.5) / 10.0, 0.5, 2.0) / 10.0)
            .sum();
        assert!((m - 1.0).abs() < 1e-6);
    }

    #[test]
    fn bilinear_density_integrates_to_one_and_matches_its_samples() {
        let w = [0.0, 1.0, 3.0, 0.5];
        let n = 64;
        let mut mass = 0.0;
        for i in 0..n {
            for j in 0..n {
                let p = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                mass += bilinear_pdf(p, w) / (n * n) as f32;
            }
        }
        assert!((mass - 1.0).abs() < 1e-4, "{mass}");
        // The density times the warp's Jacobian determinant (central
        // differences) is 1: the samples have the density claimed.
        let h = 1e-3;
        for i in 1..10 {
            for j in 1..10 {
                let u = Vec2::new(i as f32 / 10.0, j as f32 / 10.0);
                let dx = (square_to_bilinear(u + Vec2::X * h, w)
                    - square_to_bilinear(u - Vec2::X * h, w))
                    / (2.0 * h);
                let dy = (square_to_bilinear(u + Vec2::Y * h, w)
                    - square_to_bilinear(u - Vec2::Y * h, w))
                    / (2.0 * h);
                let jac = (dx.x * dy.y - dx.y * dy.x).abs();
                let q = bilinear_pdf(square_to_bilinear(u, w), w) * jac;
                assert!((q - 1.0).abs() < 0.01, "u {u}: pdf × |J| = {q}");
            }
        }
    }
}
