//! Four spheres tested against one ray at once: the analytic primitives
//! of a BVH packet, in structure-of-arrays form.
//!
//! Each lane performs exactly the IEEE operations of the scalar sphere
//! test (`shape::intersect_sphere`, pbrt-v4's robust quadratic: the large
//! root `q / a`, the small one `c / q` only where `c` is surely not zero),
//! with selects instead of branches, four lanes in SSE on x86-64 (lane by
//! lane with the scalar test elsewhere); the answer is the one the scalar
//! loop over the lanes gives
//! (the nearest hit, ties to the lowest lane). A sequential loop lowers
//! `t_max` after each hit, the packet tests every lane against the `t_max`
//! it was given: the two agree, since a root at or beyond the lowered
//! `t_max` is rejected by both (the second root is never nearer).
//!
//! ```
//! use glam::Vec3;
//! use quasar::geometry::sphere_packet::SpherePacket;
//! use quasar::geometry::Ray;
//! let mut p = SpherePacket::default();
//! p.set(0, Vec3::new(0.0, 0.0, -5.0), 1.0);
//! p.set(2, Vec3::new(0.0, 0.0, -3.0), 1.0);
//! let ray = Ray::new(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0));
//! assert_eq!(p.closest(&ray, f32::INFINITY), Some((2, 2.0)));
//! assert_eq!(p.closest(&ray, 1.5), None);
//! ```

use super::ray::Ray;
use super::shape::sphere_hit;
use glam::Vec3;

/// Lanes of a packet (those of a triangle packet).
const LANES: usize = super::triangle_packet::LANES;

/// Up to four spheres, lane by lane; a lane without a sphere has a NaN
/// centre, which no ray hits.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub struct SpherePacket {
    cx: [f32; LANES],
    cy: [f32; LANES],
    cz: [f32; LANES],
    /// The squared radii (`radius * radius`, as the scalar test computes).
    r2: [f32; LANES],
}

impl Default for SpherePacket {
    fn default() -> Self {
        SpherePacket {
            cx: [f32::NAN; LANES],
            cy: [f32::NAN; LANES],
            cz: [f32::NAN; LANES],
            r2: [f32::NAN; LANES],
        }
    }
}

impl SpherePacket {
    /// Puts the sphere of `center` and `radius` in `lane`.
    pub fn set(&mut self, lane: usize, center: Vec3, radius: f32) {
        self.cx[lane] = center.x;
        self.cy[lane] = center.y;
        self.cz[lane] = center.z;
        self.r2[lane] = radius * radius;
    }

    /// The nearest hit in `(0, t_max)`: its lane and t (ties to the lowest
    /// lane). Out of line: inlined into the leaf's search, its set-up
    /// cost more than the call (callgrind, cbox-spheres: 12.3 M more
    /// instructions in 1,358 M).
    #[inline(never)]
    pub fn closest(&self, ray: &Ray, t_max: f32) -> Option<(usize, f32)> {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: SSE2 is part of x86-64.
        unsafe {
            use std::arch::x86_64::*;
            // The least root, then the lowest lane holding it: the loop's
            // answer (roots are below t_max or ∞, never NaN), without its
            // chain of compares and branches.
            let t = self.roots_sse(ray, t_max);
            let m = _mm_min_ps(t, _mm_shuffle_ps::<0b10_11_00_01>(t, t));
            let m = _mm_min_ps(m, _mm_shuffle_ps::<0b01_00_11_10>(m, m));
            let least = _mm_cvtss_f32(m);
            if !(least < t_max) {
                return None;
            }
            let lane = _mm_movemask_ps(_mm_cmpeq_ps(t, m)).trailing_zeros() as usize;
            Some((lane, least))
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let t = self.roots(ray, t_max);
            let mut best: Option<(usize, f32)> = None;
            for (k, &tk) in t.iter().enumerate() {
                if tk < best.map_or(t_max, |(_, b)| b) {
                    best = Some((k, tk));
                }
            }
            best
        }
    }

    /// The hit of lane `k` alone in `(0, t_max)`: the scalar test, which
    /// stops at a negative discriminant (cheaper than the packet where a
    /// packet holds one sphere). Out of line, as [`Self::closest`].
    #[inline(never)]
    pub fn closest_lane(&self, k: usize, ray: &Ray, t_max: f32) -> Option<f32> {
        sphere_hit(self.offset(k, ray), ray.d, self.r2[k], t_max)
    }

    /// The ray's origin relative to lane `k`'s centre.
    #[inline(always)]
    fn offset(&self, k: usize, ray: &Ray) -> Vec3 {
        Vec3::new(
            ray.o.x - self.cx[k],
            ray.o.y - self.cy[k],
            ray.o.z - self.cz[k],
        )
    }

    /// Each lane's hit in `(0, t_max)`, ∞ where it misses: the scalar test's
    /// operations, lane by lane.
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
    fn roots(&self, ray: &Ray, t_max: f32) -> [f32; LANES] {
        std::array::from_fn(|k| {
            sphere_hit(self.offset(k, ray), ray.d, self.r2[k], t_max).unwrap_or(f32::INFINITY)
        })
    }

    /// [`Self::roots`] in SSE: the same operations, four lanes at once.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    unsafe fn roots_sse(&self, ray: &Ray, t_max: f32) -> std::arch::x86_64::__m128 {
        use std::arch::x86_64::*;
        let d = ray.d;
        let a = d.length_squared();
        let inv_a = 1.0 / a;
        let (dx, dy, dz) = (_mm_set1_ps(d.x), _mm_set1_ps(d.y), _mm_set1_ps(d.z));
        let ld = |r: &[f32; LANES]| _mm_load_ps(r.as_ptr());
        let ox = _mm_sub_ps(_mm_set1_ps(ray.o.x), ld(&self.cx));
        let oy = _mm_sub_ps(_mm_set1_ps(ray.o.y), ld(&self.cy));
        let oz = _mm_sub_ps(_mm_set1_ps(ray.o.z), ld(&self.cz));
        let dot = |x: __m128, y: __m128, z: __m128, u: __m128, v: __m128, w: __m128| {
            _mm_add_ps(
                _mm_add_ps(_mm_mul_ps(x, u), _mm_mul_ps(y, v)),
                _mm_mul_ps(z, w),
            )
        };
        let sign = _mm_set1_ps(-0.0);
        let b = _mm_xor_ps(dot(ox, oy, oz, dx, dy, dz), sign);
        let r2 = ld(&self.r2);
        let s = _mm_mul_ps(b, _mm_set1_ps(inv_a));
        let (lx, ly, lz) = (
            _mm_add_ps(ox, _mm_mul_ps(s, dx)),
            _mm_add_ps(oy, _mm_mul_ps(s, dy)),
            _mm_add_ps(oz, _mm_mul_ps(s, dz)),
        );
        let disc = _mm_mul_ps(_mm_set1_ps(a), _mm_sub_ps(r2, dot(lx, ly, lz, lx, ly, lz)));
        // Most rays that reach a packet miss all its spheres: then, as the
        // scalar test stops at a negative discriminant, so does this, before
        // the square root and the division (the answer is ∞ either way).
        let (zero, inf) = (_mm_setzero_ps(), _mm_set1_ps(f32::INFINITY));
        let any = _mm_cmpge_ps(disc, zero);
        if _mm_movemask_ps(any) == 0 {
            return inf;
        }
        // sqrt(disc).copysign(b)
        let root = _mm_or_ps(_mm_andnot_ps(sign, _mm_sqrt_ps(disc)), _mm_and_ps(sign, b));
        let q = _mm_add_ps(b, root);
        let o2 = dot(ox, oy, oz, ox, oy, oz);
        let c = _mm_sub_ps(o2, r2);
        let c_err = _mm_mul_ps(_mm_set1_ps(4.0 * f32::EPSILON), _mm_add_ps(o2, r2));
        let t_large = _mm_mul_ps(q, _mm_set1_ps(inv_a));
        let sel =
            |m: __m128, x: __m128, y: __m128| _mm_or_ps(_mm_and_ps(m, x), _mm_andnot_ps(m, y));
        let t_small = sel(
            _mm_cmpgt_ps(_mm_andnot_ps(sign, c), c_err),
            _mm_div_ps(c, q),
            _mm_set1_ps(-1.0),
        );
        let swap = _mm_cmplt_ps(t_large, t_small);
        let t0 = sel(swap, t_large, t_small);
        let t1 = sel(swap, t_small, t_large);
        let tm = _mm_set1_ps(t_max);
        let inside = |t: __m128| _mm_and_ps(_mm_cmpgt_ps(t, zero), _mm_cmplt_ps(t, tm));
        let hit = sel(inside(t0), t0, sel(inside(t1), t1, inf));
        sel(any, hit, inf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::shape::{intersect_sphere, Sphere};
    use crate::sampling::pcg32::Pcg32;
    use glam::Affine3A;

    /// The packet answers what the scalar loop over its lanes answers, bit
    /// for bit: random spheres (some lanes empty), rays from outside, from
    /// inside and from points on the surfaces, short and long `t_max`.
    #[test]
    fn packet_equals_the_scalar_loop() {
        let mut rng = Pcg32::new(7, 11);
        let mut u = || rng.next_f32();
        let mut hits = 0;
        for case in 0..20_000 {
            let mut p = SpherePacket::default();
            let mut spheres: Vec<Option<Sphere>> = vec![None; LANES];
            for (lane, s) in spheres.iter_mut().enumerate() {
                if u() < 0.8 {
                    let center = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 8.0;
                    // Radii from 1e-3 to 1e3.
                    let radius = 10f32.powf(6.0 * u() - 3.0);
                    p.set(lane, center, radius);
                    *s = Some(Sphere {
                        center,
                        radius,
                        to_object: Affine3A::IDENTITY,
                    });
                }
            }
            let dir = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5);
            let dir = if case % 3 == 0 { dir } else { dir.normalize() };
            let origin = match (case % 4, spheres[0].as_ref()) {
                // On the first sphere's surface.
                (0, Some(s)) => s.center + s.radius * dir.normalize(),
                _ => Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 20.0,
            };
            let ray = Ray::new(origin, dir);
            let t_max = if case % 5 == 0 {
                20.0 * u()
            } else {
                f32::INFINITY
            };
            let mut want = None;
            let mut tm = t_max;
            for (lane, s) in spheres.iter().enumerate() {
                if let Some(t) = s.as_ref().and_then(|s| intersect_sphere(s, &ray, tm)) {
                    if t < tm {
                        tm = t;
                        want = Some((lane, t));
                    }
                }
            }
            let got = p.closest(&ray, t_max);
            for (lane, s) in spheres.iter().enumerate() {
                if let Some(s) = s {
                    assert_eq!(
                        p.closest_lane(lane, &ray, t_max).map(f32::to_bits),
                        intersect_sphere(s, &ray, t_max).map(f32::to_bits),
                        "case {case}, lane {lane}"
                    );
                }
            }
            // SAFETY: SSE2 is part of x86-64.
            #[cfg(target_arch = "x86_64")]
            assert_eq!(
                p.roots(&ray, t_max).map(f32::to_bits),
                unsafe {
                    std::mem::transmute::<std::arch::x86_64::__m128, [f32; LANES]>(
                        p.roots_sse(&ray, t_max),
                    )
                }
                .map(f32::to_bits),
                "case {case}"
            );
            assert_eq!(
                got.map(|(l, t)| (l, t.to_bits())),
                want.map(|(l, t)| (l, t.to_bits())),
                "case {case}"
            );
            hits += got.is_some() as u32;
        }
        // Both answers occur often.
        assert!((4_000..16_000).contains(&hits), "{hits} hits");
    }
}
