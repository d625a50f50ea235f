//! Four triangles stored lane by lane (SoA) and intersected at once with
//! the watertight test of [`super::triangle`], written lane-wise with
//! [`F4`] so that every lane computes exactly what the scalar test does
//! (the same arithmetic in the same order, no fused multiply-add; the
//! rejection tests regrouped into fewer instructions that decide the same):
//! hits, distances and barycentrics are bit-identical. The rare lane whose
//! edge function rounds to zero, or whose determinant overflows to NaN, is
//! handed to the scalar test, which redoes it in double precision. Unused
//! lanes hold NaN and never hit.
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
    /// Byte offsets of the permuted axes' rows in a packet (16 `k`).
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
        let (o, k, s) = (
            shear.origin().to_array(),
            shear.permutation(),
            shear.shear(),
        );
        debug_assert!(k.iter().all(|&a| a < 3));
        // SAFETY: `RayShear` permutes the axes 0, 1, 2.
        let ok = |a: usize| V::splat(*o.get_unchecked(*k.get_unchecked(a)));
        PacketRay {
            k: k.map(|a| 16 * a),
            o: [ok(0), ok(1), ok(2)],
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
    // SAFETY: the axes' offsets are below 3 · 16 (see `PacketRay::broadcast`).
    let ld = |j: usize, k: usize, a: usize| V::load_rows(rows, 48 * j + k) - r.o[a];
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
    let det = e0 + e1 + e2;
    // Lanes with an edge function of zero, and the rare used lanes whose
    // determinant is NaN (overflowing products), go to the scalar test
    // (unused lanes, all NaN, are rejected with them, never tested).
    // On every other lane no edge function is zero or NaN, so the scalar
    // test's sign rejection (some e < 0 and some e > 0) is `mixed`, the
    // determinant has the edge functions' common sign (never zero), and
    // its two t_max tests become one after flipping t_scaled and
    // t_max · det by that sign (exact): the same decisions, fewer
    // instructions.
    let scalar = e0.eq(zero) | e1.eq(zero) | e2.eq(zero) | det.is_nan();
    let fallback = scalar.and_not(unused);
    let (e_min, e_max) = (e0.min(e1).min(e2), e0.max(e1).max(e2));
    let mixed = e_min.lt(zero) & e_max.gt(zero);
    az = az * sz;
    bz = bz * sz;
    cz = cz * sz;
    let t_scaled = e0 * az + e1 * bz + e2 * cz;
    let ts = t_scaled.flip_sign(det);
    let tmd = V::splat(t_max) * det.abs();
    let mut reject = scalar | mixed | ts.le(zero) | ts.gt(tmd);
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
    // The largest |e| is that of the smallest or the largest e (the same
    // value as the scalar test's maximum; lanes with NaN are rejected).
    let max_e = e_min.abs().max(e_max.abs());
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
    if l.valid | l.fallback == 0 {
        return None;
    }
    // The loop below takes the first lane it accepts at the given t_max
    // (whose `beyond` test `test` has already passed) only if its t is
    // below t_max, and later lanes only with a smaller t: with no
    // fallback and one such lane, that lane is the answer.
    let mut m = l.valid & l.t.lt(V::splat(t_max)).bits() | l.fallback;
    if m & m.wrapping_sub(1) == 0 && l.fallback == 0 {
        if m == 0 {
            return None;
        }
        let i = m.trailing_zeros() as usize;
        return Some((i, l.t.lane(i), Vec2::new(l.b1.lane(i), l.b2.lane(i))));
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

    /// The same triangle in several lanes (equal t and barycentrics): the
    /// first of them wins, on four lanes and on eight, as in the scalar
    /// loop; a ranking that took the last, or any lane of the minimal t,
    /// fails.
    #[test]
    // Off x86-64 there is no 8-lane pair whose answer `expect` checks.
    #[cfg_attr(
        not(target_arch = "x86_64"),
        allow(unused_variables, unused_assignments)
    )]
    fn ties_go_to_the_lowest_lane() {
        let mut rng = Pcg32::new(11, 5);
        let mut v = || Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - 1.0;
        let lane_sets: [&[usize]; 5] = [&[1, 3], &[0, 2, 3], &[2, 4], &[3, 5, 6], &[5, 7]];
        let mut checked = 0;
        for i in 0..4000 {
            let tri = [v(), v(), v()];
            let set = lane_sets[i % lane_sets.len()];
            // The other lanes: unused or a random triangle.
            let tris: [Option<[Vec3; 3]>; 8] = std::array::from_fn(|l| {
                if set.contains(&l) {
                    Some(tri)
                } else {
                    (l % 2 == 0).then(|| [v(), v(), v()])
                }
            });
            let o = v() * 3.0;
            let d = ((tri[0] + tri[1] + tri[2]) / 3.0 - o).normalize();
            let shear = RayShear::new(o, d);
            let mut expect = None;
            let mut tm = f32::INFINITY;
            for (l, t) in tris.iter().enumerate() {
                if let Some((t, b1, b2)) =
                    t.and_then(|[a, b, c]| triangle::intersect(&shear, tm, a, b, c))
                {
                    if t < tm {
                        tm = t;
                        expect = Some((l, t.to_bits(), b1.to_bits(), b2.to_bits()));
                    }
                }
            }
            let bits = |h: Option<(usize, f32, Vec2)>| {
                h.map(|h| (h.0, h.1.to_bits(), h.2.x.to_bits(), h.2.y.to_bits()))
            };
            let a = TrianglePacket::new(std::array::from_fn(|l| tris[l]));
            let r4 = PacketRay::new(&shear);
            if set[0] < 4 && set[1] < 4 {
                let mut e4 = None;
                let mut tm = f32::INFINITY;
                for (l, t) in tris[..4].iter().enumerate() {
                    if let Some((t, b1, b2)) =
                        t.and_then(|[a, b, c]| triangle::intersect(&shear, tm, a, b, c))
                    {
                        if t < tm {
                            tm = t;
                            e4 = Some((l, t.to_bits(), b1.to_bits(), b2.to_bits()));
                        }
                    }
                }
                assert_eq!(bits(a.closest_hit(&r4, &shear, f32::INFINITY)), e4);
                checked += e4.is_some_and(|e| e.0 == set[0]) as u32;
            }
            #[cfg(target_arch = "x86_64")]
            if crate::geometry::simd8::available() {
                let b = TrianglePacket::new(std::array::from_fn(|l| tris[4 + l]));
                // SAFETY: AVX2 was detected.
                let got = unsafe {
                    let r8 = PacketRay::<crate::geometry::simd8::F8>::broadcast(&shear);
                    TrianglePacket::closest_hit_pair([&a, &b], &r8, &shear, f32::INFINITY)
                };
                assert_eq!(bits(got), expect);
                checked += expect.is_some_and(|e| e.0 == set[0]) as u32;
            }
        }
        // Most rays aimed at the duplicated triangle hit it first.
        assert!(checked > 2000, "{checked}");
    }

    /// Lanes whose edge functions overflow (NaN determinant) answer what
    /// the scalar test answers too, `any_hit` included (where the scalar
    /// test reports a NaN distance as a hit).
    #[test]
    fn overflowing_lanes_match_the_scalar_test() {
        let mut rng = Pcg32::new(13, 8);
        let mut v = || Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - 1.0;
        let (mut nan_any, mut hits) = (0, 0);
        for i in 0..4000 {
            // Vertices near 1e19-1e20: the edge functions' products overflow.
            let big = [1e19f32, 3e19, 1e20][i % 3];
            let tris: [[Vec3; 3]; 4] = std::array::from_fn(|l| {
                let s = if l % 2 == 0 { big } else { 1.0 };
                [v() * s, v() * s, v() * s]
            });
            let o = v();
            let d = (v() - o).normalize();
            let shear = RayShear::new(o, d);
            let r = PacketRay::new(&shear);
            let packet = TrianglePacket::new(tris.map(Some));
            let mut expect = None;
            let mut tm = f32::INFINITY;
            for (l, [a, b, c]) in tris.iter().enumerate() {
                if let Some((t, b1, b2)) = triangle::intersect(&shear, tm, *a, *b, *c) {
                    if t < tm {
                        tm = t;
                        expect = Some((l, t.to_bits(), b1.to_bits(), b2.to_bits()));
                    }
                }
            }
            let got = packet.closest_hit(&r, &shear, f32::INFINITY);
            assert_eq!(
                got.map(|g| (g.0, g.1.to_bits(), g.2.x.to_bits(), g.2.y.to_bits())),
                expect
            );
            let any = tris
                .iter()
                .any(|[a, b, c]| triangle::intersect(&shear, f32::INFINITY, *a, *b, *c).is_some());
            assert_eq!(packet.any_hit(&r, &shear, f32::INFINITY), any);
            nan_any += tris.iter().any(|[a, b, c]| {
                triangle::intersect(&shear, f32::INFINITY, *a, *b, *c).is_some_and(|h| h.0.is_nan())
            }) as u32;
            hits += expect.is_some() as u32;
        }
        assert!(nan_any > 100 && hits > 100, "{nan_any} {hits}");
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
