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

use super::simd::{LaneMask, Lanes, F4};
#[cfg(target_arch = "x86_64")]
use super::simd8::F8;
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
/// [`RayShear`], broadcast to all lanes of `V`: [`F4`] for one packet, the
/// AVX2 `F8` for two packets at once).
#[derive(Clone, Copy, Debug)]
pub struct PacketRay<V: Lanes = F4> {
    k: [usize; 3],
    o: [V; 3],
    s: [V; 3],
}

impl PacketRay<F4> {
    /// Broadcasts a ray's shear.
    #[inline(always)]
    pub fn new(shear: &RayShear) -> Self {
        // SAFETY: F4's instructions exist everywhere.
        unsafe { Self::broadcast(shear) }
    }
}

impl<V: Lanes> PacketRay<V> {
    /// Broadcasts a ray's shear to `V`'s lanes.
    ///
    /// # Safety
    /// `V`'s instructions must exist (see [`Lanes`]).
    #[inline(always)]
    pub(crate) unsafe fn broadcast(shear: &RayShear) -> Self {
        let (o, k, s) = (shear.origin(), shear.permutation(), shear.shear());
        PacketRay {
            k,
            o: [V::splat(o[k[0]]), V::splat(o[k[1]]), V::splat(o[k[2]])],
            s: [V::splat(s.x), V::splat(s.y), V::splat(s.z)],
        }
    }
}

/// What the lane-wise test found, before the lanes are ranked.
struct LaneHits<V: Lanes> {
    /// Lanes hitting within the `t_max` the test was given.
    valid: u32,
    /// Lanes the scalar test must decide.
    fallback: u32,
    t: V,
    t_scaled: V,
    det: V,
    b1: V,
    b2: V,
}

#[inline(always)]
fn gamma(n: i32) -> f32 {
    let e = f32::EPSILON * 0.5;
    (n as f32 * e) / (1.0 - n as f32 * e)
}

/// The watertight test of [`triangle::intersect`] on `V::N` lanes, lanes
/// `4 i ..` from packet `rows[i]`.
///
/// # Safety
/// `V`'s instructions must exist.
#[inline(always)]
unsafe fn test<V: Lanes>(rows: &[&[[f32; 4]; 9]], r: &PacketRay<V>, t_max: f32) -> LaneHits<V> {
    let [kx, ky, kz] = r.k;
    let ld = |j: usize, k: usize, a: usize| V::load_rows(rows, 3 * j + k) - r.o[a];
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
    let zero = V::splat(0.0);
    let unused = V::load_rows(rows, 0).is_nan();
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
    let tmd = V::splat(t_max) * det;
    reject = reject | (det.lt(zero) & (t_scaled.ge(zero) | t_scaled.lt(tmd)));
    reject = reject | (det.gt(zero) & (t_scaled.le(zero) | t_scaled.gt(tmd)));
    let all = (1u32 << V::N) - 1;
    // Cheap exit: most packets a ray reaches it misses entirely.
    let fallback = fallback.bits();
    if reject.bits() == all && fallback == 0 {
        return LaneHits {
            valid: 0,
            fallback: 0,
            t: zero,
            t_scaled,
            det,
            b1: zero,
            b2: zero,
        };
    }
    let inv_det = V::splat(1.0) / det;
    let t = t_scaled * inv_det;

    // Conservative lower bound on t, as in `triangle::intersect`.
    let max_zt = az.abs().max(bz.abs()).max(cz.abs());
    let delta_z = V::splat(gamma(3)) * max_zt;
    let max_xt = ax.abs().max(bx.abs()).max(cx.abs());
    let max_yt = ay.abs().max(by.abs()).max(cy.abs());
    let g5 = V::splat(gamma(5));
    let delta_x = g5 * (max_xt + max_zt);
    let delta_y = g5 * (max_yt + max_zt);
    let delta_e = V::splat(2.0)
        * (V::splat(gamma(2)) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    let max_e = e0.abs().max(e1.abs()).max(e2.abs());
    let delta_t = V::splat(3.0)
        * (V::splat(gamma(3)) * max_e * max_zt + delta_e * max_zt + delta_z * max_e)
        * inv_det.abs();
    reject = reject | t.le(delta_t);
    LaneHits {
        valid: !reject.bits() & all,
        fallback,
        t,
        t_scaled,
        det,
        b1: e1 * inv_det,
        b2: e2 * inv_det,
    }
}

/// The scalar test of lane `lane` of `rows` (lanes whose edge function
/// rounds to zero).
#[inline(never)]
#[cold]
fn scalar_lane(
    rows: &[&[[f32; 4]; 9]],
    lane: usize,
    shear: &RayShear,
    t_max: f32,
) -> Option<(f32, f32, f32)> {
    let [a, b, c] = vertices_of(rows[lane / LANES], lane % LANES)?;
    triangle::intersect(shear, t_max, a, b, c)
}

fn vertices_of(p: &[[f32; 4]; 9], lane: usize) -> Option<[Vec3; 3]> {
    let v = |j: usize| Vec3::new(p[3 * j][lane], p[3 * j + 1][lane], p[3 * j + 2][lane]);
    (!p[0][lane].is_nan()).then(|| [v(0), v(1), v(2)])
}

/// The closest hit of `V::N` lanes within `t_max`: `(lane, t,
/// barycentrics)`, lanes taken in order as a loop calling
/// [`triangle::intersect`] with a shrinking `t_max` takes them.
///
/// # Safety
/// `V`'s instructions must exist.
#[inline(always)]
unsafe fn closest<V: Lanes>(
    rows: &[&[[f32; 4]; 9]],
    r: &PacketRay<V>,
    shear: &RayShear,
    t_max: f32,
) -> Option<(usize, f32, Vec2)> {
    let l = test(rows, r, t_max);
    let mut m = l.valid | l.fallback;
    if m == 0 {
        return None;
    }
    let mut t = [0.0f32; 8];
    let mut ts = [0.0f32; 8];
    let mut det = [0.0f32; 8];
    let mut b1 = [0.0f32; 8];
    let mut b2 = [0.0f32; 8];
    l.t.store(&mut t);
    l.t_scaled.store(&mut ts);
    l.det.store(&mut det);
    l.b1.store(&mut b1);
    l.b2.store(&mut b2);
    let mut best = None;
    let mut t_max = t_max;
    while m != 0 {
        let i = m.trailing_zeros() as usize;
        m &= m - 1;
        if l.fallback & (1 << i) != 0 {
            if let Some((t, b1, b2)) = scalar_lane(rows, i, shear, t_max) {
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
///
/// # Safety
/// `V`'s instructions must exist.
#[inline(always)]
unsafe fn any<V: Lanes>(
    rows: &[&[[f32; 4]; 9]],
    r: &PacketRay<V>,
    shear: &RayShear,
    t_max: f32,
) -> bool {
    let l = test(rows, r, t_max);
    if l.valid != 0 {
        return true;
    }
    let mut m = l.fallback;
    while m != 0 {
        let i = m.trailing_zeros() as usize;
        m &= m - 1;
        if scalar_lane(rows, i, shear, t_max).is_some() {
            return true;
        }
    }
    false
}

impl TrianglePacket {
    /// A packet whose four lanes are unused.
    pub const EMPTY: TrianglePacket = TrianglePacket {
        p: [[f32::NAN; 4]; 9],
    };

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
        vertices_of(&self.p, lane)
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
        // SAFETY: F4's instructions exist everywhere.
        unsafe { closest(&[&self.p], r, shear, t_max) }
    }

    /// True when some lane's triangle meets the ray within `t_max`.
    #[inline(always)]
    pub fn any_hit(&self, r: &PacketRay, shear: &RayShear, t_max: f32) -> bool {
        // SAFETY: F4's instructions exist everywhere.
        unsafe { any(&[&self.p], r, shear, t_max) }
    }

    /// [`TrianglePacket::closest_hit`] of two packets at once, on eight
    /// AVX2 lanes (lanes 4..8 are `pair[1]`'s): the same answer as testing
    /// `pair[0]` and then `pair[1]` with the lowered `t_max`.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub unsafe fn closest_hit_pair(
        pair: [&TrianglePacket; 2],
        r: &PacketRay<F8>,
        shear: &RayShear,
        t_max: f32,
    ) -> Option<(usize, f32, Vec2)> {
        closest(&[&pair[0].p, &pair[1].p], r, shear, t_max)
    }

    /// [`TrianglePacket::any_hit`] of two packets at once (AVX2).
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub unsafe fn any_hit_pair(
        pair: [&TrianglePacket; 2],
        r: &PacketRay<F8>,
        shear: &RayShear,
        t_max: f32,
    ) -> bool {
        any(&[&pair[0].p, &pair[1].p], r, shear, t_max)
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

    /// Two packets on eight AVX2 lanes answer what the two packets answer
    /// one after the other.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn pairs_match_two_packets() {
        use crate::geometry::simd8::{self, F8};
        if !simd8::available() {
            return;
        }
        let mut rng = Pcg32::new(9, 4);
        let mut v = || Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - 1.0;
        let mut hits = 0;
        for i in 0..20_000 {
            let tris: [Option<[Vec3; 3]>; 8] =
                std::array::from_fn(|l| (l < 5 || i % 2 == 0).then(|| [v(), v(), v()]));
            let a = TrianglePacket::new(std::array::from_fn(|l| tris[l]));
            let b = TrianglePacket::new(std::array::from_fn(|l| tris[4 + l]));
            let o = v() * 3.0;
            let d = (v() - o).normalize();
            let t_max = if v().x > 0.0 { f32::INFINITY } else { 2.0 };
            let shear = RayShear::new(o, d);
            let r4 = PacketRay::new(&shear);
            let mut expect = a.closest_hit(&r4, &shear, t_max);
            let t1 = expect.map_or(t_max, |h| h.1);
            if let Some((lane, t, c)) = b.closest_hit(&r4, &shear, t1) {
                expect = Some((lane + 4, t, c));
            }
            // SAFETY: AVX2 was detected.
            let (got, any) = unsafe {
                let r8 = PacketRay::<F8>::broadcast(&shear);
                (
                    TrianglePacket::closest_hit_pair([&a, &b], &r8, &shear, t_max),
                    TrianglePacket::any_hit_pair([&a, &b], &r8, &shear, t_max),
                )
            };
            let bits = |h: Option<(usize, f32, Vec2)>| {
                h.map(|h| (h.0, h.1.to_bits(), h.2.x.to_bits(), h.2.y.to_bits()))
            };
            assert_eq!(bits(got), bits(expect));
            assert_eq!(
                any,
                a.any_hit(&r4, &shear, t_max) || b.any_hit(&r4, &shear, t_max)
            );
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
