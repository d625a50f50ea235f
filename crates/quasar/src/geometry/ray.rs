//! Rays and robust spawning of secondary rays.

use glam::Vec3;

/// A ray `o + t d` for `t` in (0, `t_max`).
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Origin.
    pub o: Vec3,
    /// Direction (normalized for camera and scattered rays).
    pub d: Vec3,
    /// Far end of the ray's parameter range.
    pub t_max: f32,
}

/// Relative offset of spawned ray origins, as Mitsuba 3's
/// `math::RayEpsilon` (89 ulp of 1 in single precision).
pub const RAY_EPSILON: f32 = 89.0 * f32::EPSILON / 2.0;
/// Shadow rays stop this fraction short of their target.
pub const SHADOW_EPSILON: f32 = RAY_EPSILON * 10.0;

impl Ray {
    /// A ray with unbounded extent.
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Ray {
            o,
            d,
            t_max: f32::INFINITY,
        }
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + t * self.d
    }
}

/// Offsets `p` off its surface (geometric normal `n`) to the side `d`
/// points to, by an amount relative to the magnitude of `p` so that the new
/// ray cannot hit the surface it leaves (no acne) however far from the
/// origin it lies.
///
/// `p − n m` is computed as `p + n (−m)`, the same IEEE result, without a
/// branch.
#[inline]
pub fn offset_origin(p: Vec3, n: Vec3, d: Vec3) -> Vec3 {
    let mag = (1.0 + max_abs(p)) * RAY_EPSILON;
    let mag = if d.dot(n) >= 0.0 { mag } else { -mag };
    p + n * mag
}

/// max(|p.x|, |p.y|, |p.z|) by comparisons (one `maxss` each), where
/// `f32::max` adds a NaN check to each: the same value for every `p`
/// without a NaN component (a NaN component makes the offset origin NaN
/// either way).
#[inline]
fn max_abs(p: Vec3) -> f32 {
    let a = p.abs();
    let m = if a.x > a.y { a.x } else { a.y };
    if m > a.z {
        m
    } else {
        a.z
    }
}

/// A ray leaving the surface at `p` (geometric normal `n`) in direction `d`.
#[inline]
pub fn spawn_ray(p: Vec3, n: Vec3, d: Vec3) -> Ray {
    Ray::new(offset_origin(p, n, d), d)
}

/// A shadow ray from the surface at `p` (normal `n`) to `target`, which
/// stops just short of the target; `target_n` (zero for points without a
/// surface) offsets the target off its own surface too.
#[inline]
pub fn spawn_ray_to(p: Vec3, n: Vec3, target: Vec3, target_n: Vec3) -> Ray {
    let d0 = target - p;
    let o = offset_origin(p, n, d0);
    let t = if target_n == Vec3::ZERO {
        target
    } else {
        offset_origin(target, target_n, o - target)
    };
    let d = t - o;
    Ray {
        o,
        d,
        t_max: 1.0 - SHADOW_EPSILON,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::pcg32::Pcg32;

    /// `offset_origin` as first written.
    fn offset_origin_reference(p: Vec3, n: Vec3, d: Vec3) -> Vec3 {
        let mag = (1.0 + p.abs().max_element()) * RAY_EPSILON;
        let offset = n * mag;
        if d.dot(n) >= 0.0 {
            p + offset
        } else {
            p - offset
        }
    }

    #[test]
    fn offset_origin_equals_the_reference_bit_for_bit() {
        let mut rng = Pcg32::new(5, 17);
        let special = [
            0.0f32,
            -0.0,
            1.0,
            -1.0,
            1e-30,
            -1e30,
            f32::INFINITY,
            f32::MIN_POSITIVE,
        ];
        let value = |rng: &mut Pcg32| -> f32 {
            match rng.next_u32() % 4 {
                0 => special[(rng.next_u32() % special.len() as u32) as usize],
                // Magnitudes from 1e-6 to 1e6, both signs.
                1 => (rng.next_f32() - 0.5) * 10f32.powi(rng.next_u32() as i32 % 13 - 6),
                2 => f32::from_bits(rng.next_u32() & !0x4000_0000), // any finite bits below 2
                _ => rng.next_f32() * 4.0 - 2.0,
            }
        };
        let bits = |v: Vec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        for _ in 0..200_000 {
            let p = Vec3::new(value(&mut rng), value(&mut rng), value(&mut rng));
            let n = Vec3::new(value(&mut rng), value(&mut rng), value(&mut rng));
            let d = Vec3::new(value(&mut rng), value(&mut rng), value(&mut rng));
            let (a, b) = (offset_origin(p, n, d), offset_origin_reference(p, n, d));
            assert_eq!(bits(a), bits(b), "p {p} n {n} d {d}");
            assert_eq!(max_abs(p).to_bits(), p.abs().max_element().to_bits());
        }
    }
}
