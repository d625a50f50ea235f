//! Spherical triangles: the solid angle a planar triangle subtends at a
//! point, and uniform sampling of the directions inside it.
//!
//! - Solid angle: Van Oosterom & Strackee 1983, "The Solid Angle of a Plane
//!   Triangle", tan(Ω/2) = |A·(B×C)| / (abc + (A·B)c + (A·C)b + (B·C)a)
//!   for the vertices A, B, C relative to the point (a = |A|, ...).
//! - Sampling: Arvo 1995, "Stratified Sampling of Spherical Triangles":
//!   u₀ picks the area Â = u₀ Ω of a sub-triangle sharing the vertex A and
//!   the edge direction AB, whose third vertex Ĉ lies on the arc AC; u₁
//!   picks the point on the arc from B to Ĉ so that the density is uniform
//!   in solid angle. The map is continuous and area-preserving, so it keeps
//!   the stratification of (u₀, u₁).
//!
//! ```
//! use glam::{DVec3, Vec2, Vec3};
//! use quasar::sampling::spherical_triangle::{solid_angle, SphericalTriangle};
//! // One octant of the sphere: a triangle through the three axes.
//! let (a, b, c) = (Vec3::X, Vec3::Y, Vec3::Z);
//! let omega = solid_angle(a, b, c, a.dot(b.cross(c)));
//! assert!((omega - std::f32::consts::PI / 2.0).abs() < 1e-6);
//! let tri = SphericalTriangle::from_vertices(DVec3::X, DVec3::Y, DVec3::Z).unwrap();
//! let w = tri.sample(Vec2::new(0.3, 0.6));
//! assert!((w.length() - 1.0).abs() < 1e-5 && w.min_element() >= 0.0);
//! ```

use glam::{DVec3, Vec2, Vec3};

/// The solid angle the triangle with vertices `a`, `b`, `c` (relative to
/// the viewpoint, any length) subtends, given their triple product
/// `triple = a · (b × c)` (Van Oosterom & Strackee 1983).
///
/// The caller passes the triple product because it can compute it without
/// cancellation: for a small or distant triangle a·(b×c) from the three
/// long vectors loses the digits that a·((b−a)×(c−a)) = a·N, with the
/// triangle's unnormalized normal N, keeps.
#[inline]
pub fn solid_angle(a: Vec3, b: Vec3, c: Vec3, triple: f32) -> f32 {
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    // atan2 keeps the quadrant where the denominator is negative (Ω > π).
    2.0 * triple.abs().atan2(den)
}

/// A spherical triangle ready for [`SphericalTriangle::sample`]: its unit
/// vertices, the sine and cosine of its interior angle α at `a`, and its
/// area.
///
/// In double precision: in f32, Arvo's map places points near the edges
/// of a small triangle off by ~1e-6 rad (cos θ near 1 keeps 6e-8 absolute
/// precision, so θ keeps 6e-8 / θ), which put 4–5 samples in 10⁴ outside
/// the triangles of the shape tests (`tests/chi2.rs`); in f64 the error is
/// below the f32 rounding of the sampled point. No angle is computed: the
/// map needs only sin α, cos α and the sine and cosine of the sampled
/// area, so a sample costs one `sin_cos` (the area comes from
/// [`solid_angle`], which the caller has already computed to choose the
/// triangle).
#[derive(Clone, Copy, Debug)]
pub struct SphericalTriangle {
    a: DVec3,
    b: DVec3,
    c: DVec3,
    sin_alpha: f64,
    cos_alpha: f64,
    area: f64,
}

impl SphericalTriangle {
    /// The triangle with unit vertices `a`, `b`, `c` and solid angle
    /// `area` (from [`solid_angle`]); None when it is degenerate.
    #[inline]
    pub fn new(a: DVec3, b: DVec3, c: DVec3, area: f64) -> Option<Self> {
        let triple = a.dot(b.cross(c)).abs();
        let (ab, ac, bc) = (a.dot(b), a.dot(c), b.dot(c));
        // α is the angle between the planes of the arcs ab and ac, whose
        // normals a×b and a×c have (a×b)·(a×c) = b·c − (a·b)(a·c) and
        // |(a×b)×(a×c)| = |a·(b×c)|.
        let norm = (a.cross(b).length_squared() * a.cross(c).length_squared()).sqrt();
        if !(area > 0.0) || !(triple > 0.0) || !(norm > 0.0) {
            return None;
        }
        Some(SphericalTriangle {
            a,
            b,
            c,
            sin_alpha: triple / norm,
            cos_alpha: (bc - ab * ac) / norm,
            area,
        })
    }

    /// The triangle with unit vertices `a`, `b`, `c`, its solid angle
    /// computed here.
    pub fn from_vertices(a: DVec3, b: DVec3, c: DVec3) -> Option<Self> {
        let triple = a.dot(b.cross(c));
        let area = 2.0 * triple.abs().atan2(1.0 + a.dot(b) + a.dot(c) + b.dot(c));
        Self::new(a, b, c, area)
    }

    /// Area (solid angle).
    #[inline]
    pub fn area(&self) -> f64 {
        self.area
    }

    /// A unit direction uniformly distributed over the triangle (Arvo 1995,
    /// §2–3). Density 1 / area per unit solid angle.
    #[inline]
    pub fn sample(&self, u: Vec2) -> DVec3 {
        let (a, b, c) = (self.a, self.b, self.c);
        let (sin_a, cos_a) = (self.sin_alpha, self.cos_alpha);
        // The sub-triangle of area Â: s, t = sin, cos (Â − α).
        let (sin_ah, cos_ah) = (u.x as f64 * self.area).sin_cos();
        let s = sin_ah * cos_a - cos_ah * sin_a;
        let t = cos_ah * cos_a + sin_ah * sin_a;
        let uu = t - cos_a;
        let vv = s + sin_a * a.dot(b);
        // q = cos of the arc length from a to Ĉ.
        let q = ((vv * t - uu * s) * cos_a - vv) / ((vv * s + uu * t) * sin_a);
        let q = if q.is_finite() {
            q.clamp(-1.0, 1.0)
        } else {
            1.0
        };
        let c_hat = q * a + (1.0 - q * q).max(0.0).sqrt() * orthonormal_part(c, a);
        // The point on the arc from b towards Ĉ, uniform in area:
        // cos θ = 1 − u₁ (1 − Ĉ·b), with 1 − Ĉ·b = |Ĉ − b|² / 2 and
        // sin² θ = (1 − cos θ)(1 + cos θ), which do not cancel near b.
        let h = u.y as f64 * 0.5 * (c_hat - b).length_squared();
        let sin_theta = (h * (2.0 - h)).max(0.0).sqrt();
        // Unit by construction (b ⟂ the unit orthonormal part).
        (1.0 - h) * b + sin_theta * orthonormal_part(c_hat, b)
    }
}

/// The unit component of `v` orthogonal to the unit vector `n` (zero if
/// `v` is parallel to `n`).
#[inline]
fn orthonormal_part(v: DVec3, n: DVec3) -> DVec3 {
    (v - v.dot(n) * n).normalize_or_zero()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::pcg32::Pcg32;

    use std::f32::consts::PI;

    #[test]
    fn solid_angle_of_known_triangles() {
        // The octant, and half of a square face of a cube seen from its
        // centre (a face subtends 4π/6).
        let o = solid_angle(Vec3::X, Vec3::Y, Vec3::Z, 1.0);
        assert!((o - PI / 2.0).abs() < 1e-6, "{o}");
        let (a, b, c) = (
            Vec3::new(-1.0, -1.0, 1.0),
            Vec3::new(1.0, -1.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
        );
        let o = solid_angle(a, b, c, a.dot(b.cross(c)));
        assert!((o - 4.0 * PI / 12.0).abs() < 1e-6, "{o}");
        // Girard's theorem agrees: the area is α + β + γ − π, the angles
        // between the arcs' tangents at the vertices.
        let d = |v: Vec3| v.as_dvec3().normalize();
        let (a, b, c) = (d(a), d(b), d(c));
        let angle = |v: DVec3, p: DVec3, q: DVec3| {
            orthonormal_part(p, v)
                .dot(orthonormal_part(q, v))
                .clamp(-1.0, 1.0)
                .acos()
        };
        let girard = angle(a, b, c) + angle(b, c, a) + angle(c, a, b) - std::f64::consts::PI;
        let t = SphericalTriangle::from_vertices(a, b, c).unwrap();
        assert!(
            (t.area() - girard).abs() < 1e-12,
            "{} vs {girard}",
            t.area()
        );
        assert!((girard as f32 - o).abs() < 1e-6, "{girard} vs {o}");
    }

    #[test]
    fn samples_lie_inside_the_triangle() {
        // Every sampled direction is on the positive side of the three
        // planes through the origin and an edge, and the corners of the
        // square map to the vertices.
        let mut rng = Pcg32::new(5, 9);
        for _ in 0..200 {
            let mut v = || {
                Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()).as_dvec3() * 2.0
                    - DVec3::ONE
            };
            let (a, b, c) = (v().normalize(), v().normalize(), v().normalize());
            let Some(t) = SphericalTriangle::from_vertices(a, b, c) else {
                continue;
            };
            let s = a.dot(b.cross(c)).signum();
            for k in 0..64 {
                let u = Vec2::new((k % 8) as f32 / 7.0, (k / 8) as f32 / 7.0);
                let w = t.sample(u);
                for (p, q) in [(a, b), (b, c), (c, a)] {
                    assert!(s * w.dot(p.cross(q)) > -1e-12, "{a} {b} {c} {u}: {w}");
                }
            }
            assert!((t.sample(Vec2::new(0.6, 0.0)) - b).length() < 1e-3);
            assert!((t.sample(Vec2::new(0.0, 1.0)) - a).length() < 1e-3);
            assert!((t.sample(Vec2::new(1.0, 1.0)) - c).length() < 1e-3);
        }
    }
}
