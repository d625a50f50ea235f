//! Watertight ray–triangle intersection (Woop, Benthin & Wald 2013,
//! "Watertight Ray/Triangle Intersection", JCGT 2(1); the form of
//! pbrt-v4 §6.5.3 with its conservative bound on t).
//!
//! Rays crossing a shared edge or vertex hit at least one of the triangles
//! that share it, so light cannot leak through a closed mesh.

use glam::Vec3;

/// The per-ray part of the watertight test: the axis permutation that makes
/// z the dominant direction and the shear that aligns the ray with +z.
#[derive(Clone, Copy, Debug)]
pub struct RayShear {
    o: Vec3,
    k: [usize; 3],
    shear: Vec3,
}

impl RayShear {
    /// A placeholder for traversals that test no triangle (it is never
    /// read).
    pub(crate) const UNUSED: RayShear = RayShear {
        o: Vec3::ZERO,
        k: [0, 1, 2],
        shear: Vec3::ZERO,
    };

    /// Precomputes the shear of a ray with origin `o` and direction `d`.
    #[inline]
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Self::with_reads::<false>(o, d)
    }

    /// [`RayShear::new`] for occlusion queries: the same shear, its
    /// permuted components read from an array rather than through `Vec3`'s
    /// `Index` (a match on the axis). For rays of random direction (ambient
    /// occlusion, `bench rays`' shadow rays) those branches mispredict as
    /// often as the axis changes, which costs more than the array's loads
    /// (`bench rays`: the bunny's shadow rays +6 %, the Cornell box's
    /// +14 %); rays whose axis the branches predict lose (primary rays
    /// −6 %), so closest-hit queries, a camera's among them, keep `new`.
    #[inline]
    pub fn for_occlusion(o: Vec3, d: Vec3) -> Self {
        Self::with_reads::<true>(o, d)
    }

    #[inline(always)]
    fn with_reads<const ARRAY: bool>(o: Vec3, d: Vec3) -> Self {
        let a = d.abs();
        let kz = if a.x > a.y {
            if a.x > a.z {
                0
            } else {
                2
            }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let (dx, dy, dz) = if ARRAY {
            let c = d.to_array();
            (c[kx], c[ky], c[kz])
        } else {
            (d[kx], d[ky], d[kz])
        };
        RayShear {
            o,
            k: [kx, ky, kz],
            shear: Vec3::new(-dx / dz, -dy / dz, 1.0 / dz),
        }
    }

    /// The ray's origin.
    #[inline(always)]
    pub fn origin(&self) -> Vec3 {
        self.o
    }

    /// The axes that become x, y and z (z: the dominant direction).
    #[inline(always)]
    pub fn permutation(&self) -> [usize; 3] {
        self.k
    }

    /// The shear coefficients (-dx/dz, -dy/dz, 1/dz) after the permutation.
    #[inline(always)]
    pub fn shear(&self) -> Vec3 {
        self.shear
    }
}

#[inline]
fn gamma(n: i32) -> f32 {
    let e = f32::EPSILON * 0.5;
    (n as f32 * e) / (1.0 - n as f32 * e)
}

/// Intersects the sheared ray with triangle (p0, p1, p2) on (0, t_max).
/// Returns `(t, b1, b2)`, the hit point being `(1-b1-b2) p0 + b1 p1 + b2 p2`.
#[inline]
pub fn intersect(
    ray: &RayShear,
    t_max: f32,
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
) -> Option<(f32, f32, f32)> {
    let [kx, ky, kz] = ray.k;
    let permute = |p: Vec3| {
        let q = p - ray.o;
        Vec3::new(q[kx], q[ky], q[kz])
    };
    let (mut a, mut b, mut c) = (permute(p0), permute(p1), permute(p2));
    let s = ray.shear;
    a.x += s.x * a.z;
    a.y += s.y * a.z;
    b.x += s.x * b.z;
    b.y += s.y * b.z;
    c.x += s.x * c.z;
    c.y += s.y * c.z;

    let mut e0 = b.x * c.y - b.y * c.x;
    let mut e1 = c.x * a.y - c.y * a.x;
    let mut e2 = a.x * b.y - a.y * b.x;
    // An edge function that rounds to zero is recomputed in double
    // precision, so the sign decides consistently for neighbours.
    if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
        e0 = (b.x as f64 * c.y as f64 - b.y as f64 * c.x as f64) as f32;
        e1 = (c.x as f64 * a.y as f64 - c.y as f64 * a.x as f64) as f32;
        e2 = (a.x as f64 * b.y as f64 - a.y as f64 * b.x as f64) as f32;
    }
    if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
        return None;
    }
    let det = e0 + e1 + e2;
    if det == 0.0 {
        return None;
    }
    a.z *= s.z;
    b.z *= s.z;
    c.z *= s.z;
    let t_scaled = e0 * a.z + e1 * b.z + e2 * c.z;
    if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
        return None;
    }
    if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
        return None;
    }
    let inv_det = 1.0 / det;
    let t = t_scaled * inv_det;

    // Conservative lower bound on t (pbrt-v4 eq. 6.13): reject hits that
    // rounding could have put in front of the origin.
    let max_zt = a.z.abs().max(b.z.abs()).max(c.z.abs());
    let delta_z = gamma(3) * max_zt;
    let max_xt = a.x.abs().max(b.x.abs()).max(c.x.abs());
    let max_yt = a.y.abs().max(b.y.abs()).max(c.y.abs());
    let delta_x = gamma(5) * (max_xt + max_zt);
    let delta_y = gamma(5) * (max_yt + max_zt);
    let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    let max_e = e0.abs().max(e1.abs()).max(e2.abs());
    let delta_t =
        3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
    if t <= delta_t {
        return None;
    }
    Some((t, e1 * inv_det, e2 * inv_det))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_and_misses() {
        let (p0, p1, p2) = (
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        );
        let r = RayShear::new(Vec3::new(0.0, 0.0, 5.0), Vec3::new(0.0, 0.0, -1.0));
        let (t, b1, b2) = intersect(&r, f32::INFINITY, p0, p1, p2).unwrap();
        assert!((t - 5.0).abs() < 1e-6);
        let p = (1.0 - b1 - b2) * p0 + b1 * p1 + b2 * p2;
        assert!(p.length() < 1e-6);
        assert!(intersect(&r, 4.0, p0, p1, p2).is_none(), "beyond t_max");
        let miss = RayShear::new(Vec3::new(2.0, 0.0, 5.0), Vec3::new(0.0, 0.0, -1.0));
        assert!(intersect(&miss, f32::INFINITY, p0, p1, p2).is_none());
        let behind = RayShear::new(Vec3::new(0.0, 0.0, 5.0), Vec3::new(0.0, 0.0, 1.0));
        assert!(intersect(&behind, f32::INFINITY, p0, p1, p2).is_none());
    }

    #[test]
    fn shared_edge_is_watertight() {
        // Two triangles sharing the diagonal of a square; rays aimed exactly
        // at the diagonal hit at least one of them.
        let q = [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ];
        // Interior points of the shared diagonal (its ends are the mesh's
        // outer corners).
        for i in 1..1000 {
            let s = -1.0 + 2.0 * i as f32 / 1000.0;
            let o = Vec3::new(0.3, -0.2, 3.0);
            let d = (Vec3::new(s, s, 0.0) - o).normalize();
            let r = RayShear::new(o, d);
            let h = intersect(&r, f32::INFINITY, q[0], q[1], q[2]).is_some()
                || intersect(&r, f32::INFINITY, q[0], q[2], q[3]).is_some();
            assert!(h, "leak at s = {s}");
        }
    }
}
