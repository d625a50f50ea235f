//! Four triangles stored lane by lane (SoA) and intersected at once with
//! the watertight test of [`super::triangle`], written lane-wise with
//! [`F4`] so that every lane computes exactly what the scalar test does
//! (same operations in the same order, no fused multiply-add): hits,
//! distances and barycentrics are bit-identical. The rare lane whose edge
//! function rounds to zero is handed to the scalar test, which redoes it in
//! double precision. Unused lanes hold NaN and never hit.
//!
//! ```
//! use glam::Vec3;
//! use quasar::geometry::triangle::RayShear;
//! use quasar::geometry::triangle_packet::{PacketRay, TrianglePacket};
//!
//! let tri = [Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
//! let packet = TrianglePacket::new([None, Some(tri), None, None]);
//! let shear = RayShear::new(Vec3::new(0.0, 0.0, 5.0), Vec3::new(0.0, 0.0, -1.0));
//! let ray = PacketRay::new(&shear);
//! let (lane, t, _) = packet.closest_hit(&ray, &shear, f32::INFINITY).unwrap();
//! assert_eq!((lane, t), (1, 5.0));
//! assert!(!packet.any_hit(&ray, &shear, 4.0));
//! ```

use super::simd::F4;
use super::triangle::{self, RayShear};
use glam::{Vec2, Vec3};

/// Lanes per packet.
pub const LANES: usize = 4;

/// Four triangles: `p[3 j + a][lane]` is coordinate `a` of vertex `j`.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub struct TrianglePacket {
    p: [[f32; 4]; 9],
}

/// The per-ray constants of the packet test (the shear of
/// [`RayShear`], broadcast to all lanes).
#[derive(Clone, Copy, Debug)]
pub struct PacketRay {
    k: [usize; 3],
    o: [F4; 3],
    s: [F4; 3],
}

impl PacketRay {
    /// Broadcasts a ray's shear.
    #[inline(always)]
    pub fn new(shear: &RayShear) -> Self {
        let (o, k, s) = (shear.origin(), shear.permutation(), shear.shear());
        PacketRay {
            k,
            o: [F4::splat(o[k[0]]), F4::splat(o[k[1]]), F4::splat(o[k[2]])],
            s: [F4::splat(s.x), F4::splat(s.y), F4::splat(s.z)],
        }
    }
}

/// What the lane-wise test found, before the lanes are ranked.
struct Lanes {
    /// Lanes hitting within the `t_max` the test was given.
    valid: u32,
    /// Lanes the scalar test must decide.
    fallback: u32,
    t: F4,
    t_scaled: F4,
    det: F4,
    b1: F4,
    b2: F4,
}

#[inline(always)]
fn gamma(n: i32) -> f32 {
    let e = f32::EPSILON * 0.5;
    (n as f32 * e) / (1.0 - n as f32 * e)
}

impl TrianglePacket {
    /// A packet of up to four triangles (`None`: an unused lane).
    pub fn new(tris: [Option<[Vec3; 3]>; 4]) -> Self {
        let mut p = [[f32::NAN; 4]; 9];
        for (lane, t) in tris.iter().enumerate() {
            if let Some(t) = t {
                for j in 0..3 {
                    for a in 0..3 {
                        p[3 * j + a][lane] = t[j][a];
                    }
                }
            }
        }
        TrianglePacket { p }
    }

    /// The vertices of lane `lane`, `None` if it is unused.
    #[inline]
    pub fn vertices(&self, lane: usize) -> Option<[Vec3; 3]> {
        let v = |j: usize| {
            Vec3::new(
                self.p[3 * j][lane],
                self.p[3 * j + 1][lane],
                self.p[3 * j + 2][lane],
            )
        };
        (!self.p[0][lane].is_nan()).then(|| [v(0), v(1), v(2)])
    }

    #[inline(always)]
    fn test(&self, r: &PacketRay, t_max: f32) -> Lanes {
        let [kx, ky, kz] = r.k;
        let p = &self.p;
        let ld = |j: usize, k: usize, a: usize| F4::load(&p[3 * j + k]) - r.o[a];
        let (mut ax, mut ay, mut az) = (ld(0, kx, 0), ld(0, ky, 1), ld(0, kz, 2));
        let (mut bx, mut by, mut bz) = (ld(1, kx, 0), ld(1, ky, 1), ld(1, kz, 2));
        let (mut cx, mut cy, mut cz) = (ld(2, kx, 0), ld(2, ky, 1), ld(2, kz, 2));
        let [sx, sy, sz] = r.s;
        ax = ax + sx * az;
        ay = ay + sy * az;
        bx = bx + sx * bz;
        by = by + sy * bz;
        cx = cx + sx * cz;
        cy = cy + sy * cz;

        let e0 = bx * cy - by * cx;
        let e1 = cx * ay - cy * ax;
        let e2 = ax * by - ay * bx;
        let zero = F4::splat(0.0);
        let unused = F4::load(&p[0]).is_nan();
        let fallback = (e0.eq(zero) | e1.eq(zero) | e2.eq(zero)).and_not(unused);
        let mut reject = unused | fallback;
        let neg = e0.lt(zero) | e1.lt(zero) | e2.lt(zero);
        let pos = e0.gt(zero) | e1.gt(zero) | e2.gt(zero);
        reject = reject | (neg & pos);
        let det = e0 + e1 + e2;
        reject = reject | det.eq(zero);
        az = az * sz;
        bz = bz * sz;
        cz = cz * sz;
        let t_scaled = e0 * az + e1 * bz + e2 * cz;
        let tmd = F4::splat(t_max) * det;
        reject = reject | (det.lt(zero) & (t_scaled.ge(zero) | t_scaled.lt(tmd)));
        reject = reject | (det.gt(zero) & (t_scaled.le(zero) | t_scaled.gt(tmd)));
        // Cheap exit: most packets a ray reaches it misses entirely.
        let fallback = fallback.bits();
        if reject.bits() == 0b1111 && fallback == 0 {
            return Lanes {
                valid: 0,
                fallback: 0,
                t: zero,
                t_scaled,
                det,
                b1: zero,
                b2: zero,
            };
        }
        let inv_det = F4::splat(1.0) / det;
        let t = t_scaled * inv_det;

        // Conservative lower bound on t, as in `triangle::intersect`.
        let max_zt = az.abs().max(bz.abs()).max(cz.abs());
        let delta_z = F4::splat(gamma(3)) * max_zt;
        let max_xt = ax.abs().max(bx.abs()).max(cx.abs());
        let max_yt = ay.abs().max(by.abs()).max(cy.abs());
        let g5 = F4::splat(gamma(5));
        let delta_x = g5 * (max_xt + max_zt);
        let delta_y = g5 * (max_yt + max_zt);
        let delta_e = F4::splat(2.0)
            * (F4::splat(gamma(2)) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let max_e = e0.abs().max(e1.abs()).max(e2.abs());
        let delta_t = F4::splat(3.0)
            * (F4::splat(gamma(3)) * max_e * max_zt + delta_e * max_zt + delta_z * max_e)
            * inv_det.abs();
        reject = reject | t.le(delta_t);
        Lanes {
            valid: !reject.bits() & 0b1111,
            fallback,
            t,
            t_scaled,
            det,
            b1: e1 * inv_det,
            b2: e2 * inv_det,
        }
    }

    #[inline(never)]
    #[cold]
    fn scalar_lane(&self, lane: usize, shear: &RayShear, t_max: f32) -> Option<(f32, f32, f32)> {
        let [a, b, c] = self.vertices(lane)?;
        triangle::intersect(shear, t_max, a, b, c)
    }

    /// The closest hit within `t_max`: `(lane, t, barycentrics)`. Lanes are
    /// taken in order as a loop calling [`triangle::intersect`] with a
    /// shrinking `t_max` takes them, so ties go to the lowest lane.
    #[inline(always)]
    pub fn closest_hit(
        &self,
        r: &PacketRay,
        shear: &RayShear,
        t_max: f32,
    ) -> Option<(usize, f32, Vec2)> {
        let l = self.test(r, t_max);
        let mut m = l.valid | l.fallback;
        if m == 0 {
            return None;
        }
        let (t, ts, det) = (l.t.to_array(), l.t_scaled.to_array(), l.det.to_array());
        let (b1, b2) = (l.b1.to_array(), l.b2.to_array());
        let mut best = None;
        let mut t_max = t_max;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            if l.fallback & (1 << i) != 0 {
                if let Some((t, b1, b2)) = self.scalar_lane(i, shear, t_max) {
                    if t < t_max {
                        t_max = t;
                        best = Some((i, t, Vec2::new(b1, b2)));
                    }
                }
                continue;
            }
            // Recheck the t_max test of `triangle::intersect` against the
            // t_max earlier lanes have lowered.
            let tmd = t_max * det[i];
            let beyond = if det[i] < 0.0 {
                ts[i] < tmd
            } else {
                ts[i] > tmd
            };
            if !beyond && t[i] < t_max {
                t_max = t[i];
                best = Some((i, t[i], Vec2::new(b1[i], b2[i])));
            }
        }
        best
    }

    /// True when some lane's triangle meets the ray within `t_max`.
    #[inline(always)]
    pub fn any_hit(&self, r: &PacketRay, shear: &RayShear, t_max: f32) -> bool {
        let l = self.test(r, t_max);
        if l.valid != 0 {
            return true;
        }
        let mut m = l.fallback;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            if self.scalar_lane(i, shear, t_max).is_some() {
                return true;
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::pcg32::Pcg32;

    /// Every lane answers exactly what the scalar test answers.
    #[test]
    fn lanes_match_the_scalar_test_bit_for_bit() {
        let mut rng = Pcg32::new(7, 3);
        let mut v = || Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - 1.0;
        let mut hits = 0;
        for _ in 0..20_000 {
            let tris: [[Vec3; 3]; 4] = std::array::from_fn(|_| [v(), v(), v()]);
            let o = v() * 3.0;
            let d = (v() - o).normalize();
            let t_max = if v().x > 0.0 { f32::INFINITY } else { 2.0 };
            let packet = TrianglePacket::new(tris.map(Some));
            let shear = RayShear::new(o, d);
            let r = PacketRay::new(&shear);
            let mut expect = None;
            let mut tm = t_max;
            for (i, [a, b, c]) in tris.iter().enumerate() {
                if let Some((t, b1, b2)) = triangle::intersect(&shear, tm, *a, *b, *c) {
                    if t < tm {
                        tm = t;
                        expect = Some((i, t, Vec2::new(b1, b2)));
                    }
                }
            }
            let got = packet.closest_hit(&r, &shear, t_max);
            assert_eq!(
                got.map(|g| (g.0, g.1.to_bits(), g.2.x.to_bits(), g.2.y.to_bits())),
                expect.map(|g| (g.0, g.1.to_bits(), g.2.x.to_bits(), g.2.y.to_bits()))
            );
            let any = tris
                .iter()
                .any(|[a, b, c]| triangle::intersect(&shear, t_max, *a, *b, *c).is_some());
            assert_eq!(packet.any_hit(&r, &shear, t_max), any);
            hits += expect.is_some() as u32;
        }
        assert!(hits > 2000, "{hits}");
    }

    #[test]
    fn unused_lanes_never_hit() {
        let packet = TrianglePacket::new([None; 4]);
        let shear = RayShear::new(Vec3::ZERO, Vec3::Z);
        let r = PacketRay::new(&shear);
        assert!(packet.closest_hit(&r, &shear, f32::INFINITY).is_none());
        assert!(!packet.any_hit(&r, &shear, f32::INFINITY));
    }
}
