//! Parallelograms: two triangles of a mesh that share an edge and whose
//! four corners form a parallelogram (a `rectangle`, a face of a `cube`,
//! a quad of an OBJ file), intersected as one planar primitive.
//!
//! The ray meets the plane at `t = (n · p0 − n · o) / (n · d)`; the point's
//! parallelogram coordinates are `u = a · (o + t d) − a · p0` and likewise
//! `v` with `b`, where `a` and `b` are the dual vectors of the edges
//! (`a · e1 = 1`, `a · e2 = 0`, `b · e1 = 0`, `b · e2 = 1`), and it is inside
//! where both lie in [0, 1]. All of it is precomputed but the ray's dot
//! products: about 25 operations per four parallelograms (eight
//! triangles), against about 60 per four triangles for the watertight test
//! of [`super::triangle`]. The price is watertightness: two parallelograms
//! that share an edge decide it each with their own rounding, so a ray
//! through the edge itself may pass between them (as through Mitsuba 3's
//! analytic `rectangle`); the plane test's error is far below the ray
//! origin offset ([`super::ray::RAY_EPSILON`]), so a ray leaving the
//! surface does not hit it again. [`ParallelogramPacket`] tests four lanes
//! at once with exactly the scalar test's operations, so both give the
//! same hits bit for bit.
//!
//! A hit reports the triangle it lies in, with that triangle's
//! barycentrics, so that shading reconstructs the surface from the mesh as
//! for a triangle hit.
//!
//! ```
//! use glam::Vec3;
//! use quasar::geometry::parallelogram::{Parallelogram, ParallelogramPacket};
//! use quasar::geometry::Ray;
//!
//! // A unit square in the z = 0 plane, as the triangles (0, 1, 2), (2, 3, 0).
//! let v = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0), Vec3::new(1.0, 1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
//! let quad = Parallelogram::of_triangles(&v, [0, 1, 2], [2, 3, 0]).unwrap();
//! let mut packet = ParallelogramPacket::default();
//! packet.set(1, &quad);
//! let ray = Ray::new(Vec3::new(0.25, 0.75, 2.0), Vec3::new(0.0, 0.0, -1.0));
//! let (lane, t, u, v) = packet.closest(&ray, f32::INFINITY).unwrap();
//! assert_eq!((lane, t), (1, 2.0));
//! // Which triangle, and its barycentrics.
//! let (second, b) = quad.triangle_coords(u, v);
//! assert!(second);
//! assert!((b - glam::Vec2::new(0.5, 0.25)).abs().max_element() < 1e-6);
//! ```

use super::ray::Ray;
use super::simd::{LaneMask, Lanes, F4};
#[cfg(target_arch = "x86_64")]
use super::simd8::F8;
use glam::{Vec2, Vec3};

/// Lanes of a packet (those of a triangle packet).
pub const LANES: usize = super::triangle_packet::LANES;

/// Largest distance of a triangle pair's fourth corner from the
/// parallelogram of the first triangle, relative to the longer edge, for
/// the pair to be taken as one: the rounding of a transformed rectangle's
/// corners (a few ulps), not a real quadrilateral's skew.
const CORNER_TOLERANCE: f32 = 1e-5;

/// A parallelogram `p0 + u e1 + v e2`, `u, v ∈ [0, 1]`, made of two
/// triangles of a mesh, with the plane and dual vectors of its test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Parallelogram {
    /// The corner of the first triangle that the second does not share.
    pub p0: Vec3,
    /// The edges from `p0`: to the first triangle's next corner, and to its
    /// last.
    pub e1: Vec3,
    /// See `e1`.
    pub e2: Vec3,
    /// `e1 × e2` (not normalized) and `n · p0`.
    n: Vec3,
    n0: f32,
    /// The dual vectors of the edges and their products with `p0`.
    a: Vec3,
    a0: f32,
    b: Vec3,
    b0: f32,
    /// Per triangle, the roles of its corners 1 and 2: their positions in
    /// the table of weights of [`Parallelogram::triangle_coords`] (the
    /// first triangle's four, then the second's).
    roles: [[u8; 2]; 2],
}

/// `(x · y)` as the packet computes it: `(x.x y.x + x.y y.y) + x.z y.z`,
/// no fused multiply-add.
#[inline(always)]
fn dot(x: Vec3, y: Vec3) -> f32 {
    (x.x * y.x + x.y * y.y) + x.z * y.z
}

impl Parallelogram {
    /// The parallelogram of triangles `t0` and `t1` (vertex indices into
    /// `positions`), when they share an edge (two indices) and the corner
    /// of `t1` off it lies where the parallelogram of `t0` puts its fourth
    /// corner (within [`CORNER_TOLERANCE`]); `None` otherwise, or where the
    /// parallelogram is degenerate.
    pub fn of_triangles(positions: &[Vec3], t0: [u32; 3], t1: [u32; 3]) -> Option<Parallelogram> {
        let shared = |i: u32| t1.contains(&i);
        if t0.iter().filter(|&&i| shared(i)).count() != 2
            || t1[0] == t1[1]
            || t1[1] == t1[2]
            || t1[0] == t1[2]
        {
            return None;
        }
        // t0 from its corner off the shared edge: (c, c + 1, c + 2).
        let c = (0..3).find(|&k| !shared(t0[k]))?;
        let (i0, i1, i2) = (t0[c], t0[(c + 1) % 3], t0[(c + 2) % 3]);
        let q = *t1.iter().find(|&&i| i != i1 && i != i2)?;
        let pos = |i: u32| positions.get(i as usize).copied();
        let (p0, p1, p2, pq) = (pos(i0)?, pos(i1)?, pos(i2)?, pos(q)?);
        let (e1, e2) = (p1 - p0, p2 - p0);
        let scale = e1.length().max(e2.length());
        if !(scale > 0.0 && scale.is_finite())
            || (pq - (p1 + e2)).length() > CORNER_TOLERANCE * scale
        {
            return None;
        }
        let n = e1.cross(e2);
        let nn = n.length_squared();
        if !(nn > 0.0 && nn.is_finite()) {
            return None;
        }
        let a = e2.cross(n) / nn;
        let b = n.cross(e1) / nn;
        if !(a.is_finite() && b.is_finite()) {
            return None;
        }
        // Roles: 0 = p0, 1 = p1, 2 = p2, 3 = the fourth corner q.
        let role = |i: u32| -> u8 {
            if i == i0 {
                0
            } else if i == i1 {
                1
            } else if i == i2 {
                2
            } else {
                3
            }
        };
        Some(Parallelogram {
            p0,
            e1,
            e2,
            n,
            n0: dot(n, p0),
            a,
            a0: dot(a, p0),
            b,
            b0: dot(b, p0),
            roles: [
                [role(t0[1]), role(t0[2])],
                [4 + role(t1[1]), 4 + role(t1[2])],
            ],
        })
    }

    /// The ray's hit `(t, u, v)` within (0, `t_max`): the operations of one
    /// lane of [`ParallelogramPacket::closest`].
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<(f32, f32, f32)> {
        let den = dot(self.n, ray.d);
        let t = (self.n0 - dot(self.n, ray.o)) / den;
        let u = (dot(self.a, ray.o) - self.a0) + t * dot(self.a, ray.d);
        let v = (dot(self.b, ray.o) - self.b0) + t * dot(self.b, ray.d);
        let inside = t > 0.0 && t < t_max && (0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v);
        inside.then_some((t, u, v))
    }

    /// Which of the two triangles the point `(u, v)` lies in (false: the
    /// first, whose corners are `p0`, `p0 + e1`, `p0 + e2`), and its
    /// barycentrics `(b1, b2)`, the weights of that triangle's corners 1
    /// and 2 in the mesh's order.
    #[inline]
    pub fn triangle_coords(&self, u: f32, v: f32) -> (bool, Vec2) {
        let second = u + v > 1.0;
        // The weights of p0, p1, p2 and q at the point, in the first
        // triangle (q carries none) and in the second (p0 none). Both are
        // computed and the triangle's roles pick two: half of all hits
        // take each triangle, so a branch would mispredict half the time.
        let w = [1.0 - u - v, u, v, 0.0, 0.0, 1.0 - v, 1.0 - u, u + v - 1.0];
        let r = self.roles[second as usize];
        (
            second,
            Vec2::new(w[(r[0] & 7) as usize], w[(r[1] & 7) as usize]),
        )
    }
}

/// Four parallelograms, lane by lane (structure of arrays); an unused lane
/// holds NaN, which no ray hits.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub struct ParallelogramPacket {
    /// n x, n y, n z, n · p0, a x, a y, a z, a · p0, b x, b y, b z, b · p0.
    rows: [[f32; LANES]; 12],
}

impl Default for ParallelogramPacket {
    fn default() -> Self {
        ParallelogramPacket {
            rows: [[f32::NAN; LANES]; 12],
        }
    }
}

impl ParallelogramPacket {
    /// Puts `q` in `lane`.
    pub fn set(&mut self, lane: usize, q: &Parallelogram) {
        let v = [
            q.n.x, q.n.y, q.n.z, q.n0, q.a.x, q.a.y, q.a.z, q.a0, q.b.x, q.b.y, q.b.z, q.b0,
        ];
        for (row, x) in self.rows.iter_mut().zip(v) {
            row[lane] = x;
        }
    }

    /// A packet without parallelograms (every lane NaN).
    pub const EMPTY: ParallelogramPacket = ParallelogramPacket {
        rows: [[f32::NAN; LANES]; 12],
    };

    /// The nearest lane hit within (0, `t_max`), as `(lane, t, u, v)`
    /// (ties to the lowest lane, as a loop over the lanes with
    /// [`Parallelogram::intersect`] lowering `t_max` finds).
    #[inline]
    pub fn closest(&self, ray: &Ray, t_max: f32) -> Option<(usize, f32, f32, f32)> {
        nearest(self.test(ray, t_max))
    }

    /// True when some lane is hit within (0, `t_max`).
    #[inline]
    pub fn any(&self, ray: &Ray, t_max: f32) -> bool {
        self.test(ray, t_max).0 != 0
    }

    /// The lanes hit within (0, `t_max`), and their `t`, `u`, `v`.
    #[inline(always)]
    fn test(&self, ray: &Ray, t_max: f32) -> (u32, F4, F4, F4) {
        // SAFETY: F4's instructions exist everywhere.
        unsafe { test_rows(|i| F4::load(&self.rows[i]), ray, t_max) }
    }
}

/// The test of the lanes whose row `i` (of a packet's twelve) `r(i)` loads.
///
/// # Safety
/// `V`'s instructions must exist.
#[inline(always)]
unsafe fn test_rows<V: Lanes>(r: impl Fn(usize) -> V, ray: &Ray, t_max: f32) -> (u32, V, V, V) {
    let (o, d) = (ray.o, ray.d);
    let (ox, oy, oz) = (V::splat(o.x), V::splat(o.y), V::splat(o.z));
    let (dx, dy, dz) = (V::splat(d.x), V::splat(d.y), V::splat(d.z));
    // The scalar `dot`'s order: (x x' + y y') + z z'.
    let dot_o = |i: usize| (r(i) * ox + r(i + 1) * oy) + r(i + 2) * oz;
    let dot_d = |i: usize| (r(i) * dx + r(i + 1) * dy) + r(i + 2) * dz;
    let t = (r(3) - dot_o(0)) / dot_d(0);
    let u = (dot_o(4) - r(7)) + t * dot_d(4);
    let v = (dot_o(8) - r(11)) + t * dot_d(8);
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    let m = t.gt(zero) & t.lt(V::splat(t_max)) & u.ge(zero) & u.le(one) & v.ge(zero) & v.le(one);
    (m.bits(), t, u, v)
}

/// The hit lane of least `t` (the lowest on ties) of a test's answer.
#[inline(always)]
fn nearest<V: Lanes>((mut m, t, u, v): (u32, V, V, V)) -> Option<(usize, f32, f32, f32)> {
    if m == 0 {
        return None;
    }
    let mut best = m.trailing_zeros() as usize;
    m &= m - 1;
    if m == 0 {
        return Some((best, t.lane(best), u.lane(best), v.lane(best)));
    }
    let mut ts = [0.0f32; 8];
    t.store(&mut ts);
    while m != 0 {
        let l = m.trailing_zeros() as usize;
        m &= m - 1;
        if ts[l] < ts[best] {
            best = l;
        }
    }
    Some((best, ts[best], u.lane(best), v.lane(best)))
}

/// Two packets' parallelograms as eight lanes, row by row (the first
/// packet's four lanes, then the second's): what the 8-wide BVH tests at
/// once, each row one aligned 32-byte load instead of two halves joined.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub(crate) struct ParallelogramPair {
    rows: [[f32; 2 * LANES]; 12],
}

#[cfg(target_arch = "x86_64")]
impl ParallelogramPair {
    /// The lanes of `a`, then those of `b`.
    pub(crate) fn new(a: &ParallelogramPacket, b: &ParallelogramPacket) -> Self {
        ParallelogramPair {
            rows: std::array::from_fn(|i| {
                std::array::from_fn(|l| {
                    if l < LANES {
                        a.rows[i][l]
                    } else {
                        b.rows[i][l - LANES]
                    }
                })
            }),
        }
    }

    /// [`ParallelogramPacket::closest`] of the two packets, lanes `0..4`
    /// the first's.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[inline(always)]
    pub(crate) unsafe fn closest(&self, ray: &Ray, t_max: f32) -> Option<(usize, f32, f32, f32)> {
        nearest(self.test(ray, t_max))
    }

    /// True when a lane of either packet is hit within (0, `t_max`).
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[inline(always)]
    pub(crate) unsafe fn any(&self, ray: &Ray, t_max: f32) -> bool {
        self.test(ray, t_max).0 != 0
    }

    #[inline(always)]
    unsafe fn test(&self, ray: &Ray, t_max: f32) -> (u32, F8, F8, F8) {
        // SAFETY: the caller's AVX2; rows are 32-byte aligned.
        test_rows(
            |i| unsafe { F8::load(self.rows.get_unchecked(i)) },
            ray,
            t_max,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::pcg32::Pcg32;

    fn square(z: f32) -> ([Vec3; 4], [u32; 3], [u32; 3]) {
        (
            [
                Vec3::new(-1.0, -1.0, z),
                Vec3::new(1.0, -1.0, z),
                Vec3::new(1.0, 1.0, z),
                Vec3::new(-1.0, 1.0, z),
            ],
            [0, 1, 2],
            [2, 3, 0],
        )
    }

    #[test]
    fn detects_pairs_and_rejects_others() {
        let (v, t0, t1) = square(0.0);
        assert!(Parallelogram::of_triangles(&v, t0, t1).is_some());
        // The second triangle in another rotation, or the first.
        assert!(Parallelogram::of_triangles(&v, t0, [0, 2, 3]).is_some());
        assert!(Parallelogram::of_triangles(&v, [1, 2, 0], [3, 0, 2]).is_some());
        // Sharing an edge, but the fourth corner elsewhere.
        assert!(Parallelogram::of_triangles(&v, t0, [0, 1, 3]).is_none());
        assert!(Parallelogram::of_triangles(&v, t0, t0).is_none());
        let mut skew = v;
        skew[3].x += 0.01;
        assert!(Parallelogram::of_triangles(&skew, t0, t1).is_none());
        let flat = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::X];
        assert!(Parallelogram::of_triangles(&flat, t0, t1).is_none());
        assert!(Parallelogram::of_triangles(&v, t0, [2, 3, 9]).is_none());
    }

    /// The barycentrics reproduce the hit point on the triangle reported.
    #[test]
    fn coords_are_the_triangles_barycentrics() {
        let mut rng = Pcg32::new(7, 1);
        let v = [
            Vec3::new(0.3, -1.0, 2.0),
            Vec3::new(1.9, -0.2, 2.5),
            Vec3::new(1.2, 1.4, 3.0),
            Vec3::new(-0.4, 0.6, 2.5),
        ];
        // The fourth corner of the parallelogram with corner v1.
        let v3 = v[0] + v[2] - v[1];
        let v = [v[0], v[1], v[2], v3];
        for (t0, t1) in [
            ([0, 1, 2], [2, 3, 0]),
            ([1, 2, 0], [0, 2, 3]),
            ([2, 0, 1], [3, 0, 2]),
        ] {
            let q = Parallelogram::of_triangles(&v, t0, t1).expect("a parallelogram");
            for _ in 0..1000 {
                let (u, w) = (rng.next_f32(), rng.next_f32());
                let p = q.p0 + u * q.e1 + w * q.e2;
                let (second, b) = q.triangle_coords(u, w);
                let tri = if second { t1 } else { t0 };
                let [a, bb, c] = tri.map(|i| v[i as usize]);
                let back = (1.0 - b.x - b.y) * a + b.x * bb + b.y * c;
                assert!((back - p).length() < 1e-5, "{back} {p}");
                assert!(b.min_element() >= -1e-6 && b.x + b.y <= 1.0 + 1e-6);
            }
        }
    }

    /// A lane's hit: `(lane, t, u, v)`.
    type Hit = (usize, f32, f32, f32);

    /// Random parallelograms in `packets`' lanes (about a seventh of the
    /// lanes left empty), a ray and a `t_max`, and the hit of the scalar
    /// loop over all the lanes: `(lane, t, u, v)`, lanes `4 j ..` packet
    /// `j`'s.
    fn random_case<const P: usize>(
        rng: &mut Pcg32,
        packets: &mut [ParallelogramPacket; P],
    ) -> (Ray, f32, Option<Hit>) {
        let mut r = || rng.next_f32() * 2.0 - 1.0;
        let mut quads = vec![None; P * LANES];
        for (i, slot) in quads.iter_mut().enumerate() {
            if r() < -0.7 {
                continue;
            }
            let p0 = Vec3::new(r(), r(), r());
            let (e1, e2) = (Vec3::new(r(), r(), r()), Vec3::new(r(), r(), r()));
            let v = [p0, p0 + e1, p0 + e1 + e2, p0 + e2];
            if let Some(q) = Parallelogram::of_triangles(&v, [0, 1, 3], [3, 1, 2]) {
                packets[i / LANES].set(i % LANES, &q);
                *slot = Some(q);
            }
        }
        let ray = Ray::new(
            Vec3::new(r(), r(), r()) * 3.0,
            Vec3::new(r(), r(), r()).normalize(),
        );
        let t_max = if r() < 0.0 { f32::INFINITY } else { 2.0 + r() };
        let mut best: Option<Hit> = None;
        for (lane, q) in quads.iter().enumerate() {
            let lim = best.map_or(t_max, |b| b.1);
            if let Some((t, u, v)) = q.and_then(|q| q.intersect(&ray, lim)) {
                best = Some((lane, t, u, v));
            }
        }
        (ray, t_max, best)
    }

    fn bits(h: Option<Hit>) -> Option<(usize, u32, u32, u32)> {
        h.map(|h| (h.0, h.1.to_bits(), h.2.to_bits(), h.3.to_bits()))
    }

    /// The eight lanes of a pair find the scalar loop's hit over both
    /// packets, bit for bit.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn pair_equals_scalar_loop() {
        if !super::super::simd8::available() {
            return;
        }
        let mut rng = Pcg32::new(5, 3);
        let mut hits = 0;
        for _ in 0..4000 {
            let mut packets = [ParallelogramPacket::default(); 2];
            let (ray, t_max, best) = random_case(&mut rng, &mut packets);
            let pair = ParallelogramPair::new(&packets[0], &packets[1]);
            // SAFETY: AVX2 was detected above.
            let (got, any) = unsafe { (pair.closest(&ray, t_max), pair.any(&ray, t_max)) };
            assert_eq!(bits(got), bits(best));
            assert_eq!(any, best.is_some());
            hits += best.is_some() as u32;
        }
        assert!(hits > 100, "{hits} hits");
    }

    /// Packet lanes answer what the scalar test answers, bit for bit.
    #[test]
    fn packet_equals_scalar_loop() {
        let mut rng = Pcg32::new(3, 5);
        for _ in 0..2000 {
            let mut packet = [ParallelogramPacket::default()];
            let (ray, t_max, best) = random_case(&mut rng, &mut packet);
            assert_eq!(bits(packet[0].closest(&ray, t_max)), bits(best));
            assert_eq!(packet[0].any(&ray, t_max), best.is_some());
        }
    }

    /// A ray through the middle of the square hits it; one outside, or
    /// leaving the plane, does not.
    #[test]
    fn hits_and_misses() {
        let (v, t0, t1) = square(1.0);
        let q = Parallelogram::of_triangles(&v, t0, t1).unwrap();
        let down = Vec3::new(0.0, 0.0, -1.0);
        assert_eq!(
            q.intersect(&Ray::new(Vec3::new(0.5, 0.5, 3.0), down), f32::INFINITY)
                .map(|h| h.0),
            Some(2.0)
        );
        assert!(q
            .intersect(&Ray::new(Vec3::new(1.5, 0.5, 3.0), down), f32::INFINITY)
            .is_none());
        assert!(q
            .intersect(&Ray::new(Vec3::new(0.5, 0.5, 3.0), down), 1.5)
            .is_none());
        assert!(q
            .intersect(&Ray::new(Vec3::new(0.5, 0.5, 3.0), -down), f32::INFINITY)
            .is_none());
        // Leaving the surface from an offset origin: no self-hit.
        let p = Vec3::new(0.3, -0.2, 1.0);
        let o = crate::geometry::ray::offset_origin(p, Vec3::Z, Vec3::new(0.6, 0.0, 0.8));
        assert!(q
            .intersect(&Ray::new(o, Vec3::new(0.6, 0.0, 0.8)), f32::INFINITY)
            .is_none());
    }
}
