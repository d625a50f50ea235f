//! Eight sphere-light samples at once (AVX2): uniform directions in the
//! cone a sphere subtends (`shape::sample_sphere_cone`, pbrt-v4 §6.2.4) and
//! what an area light makes of them (`AreaLight::sample_li`).
//!
//! A sample is a chain of eight square roots and eleven divisions, which a
//! lane-by-lane loop pays on the one scalar divider; eight lanes share
//! each instruction here. Every lane performs the scalar code's IEEE
//! operations in the same order (no fused multiply-add, the cone's
//! density in double precision as there), and its cosine and sine of φ
//! are the scalar `cosf` and `sinf` values its caller passes in, so each
//! sample is bit for bit the scalar one (`tests` below, and
//! `tests/wavefront.rs` through the kernel that uses it).
//!
//! ```
//! # #[cfg(target_arch = "x86_64")] {
//! use quasar::geometry::sphere_cone8::{SphereLight, ConeLanes};
//! use glam::{Vec2, Vec3};
//! if std::arch::is_x86_feature_detected!("avx2") {
//!     let light = SphereLight::new(Vec3::new(0.0, 2.0, 0.0), 0.5, false, Vec3::ONE);
//!     let mut lanes = ConeLanes::default();
//!     for k in 0..8 {
//!         lanes.set(k, &light, Vec3::ZERO, Vec2::new(0.1 * k as f32, 0.3));
//!     }
//!     // SAFETY: the CPU has AVX2.
//!     let out = unsafe { lanes.sample() };
//!     assert_eq!(out.inside, 0); // the origin is outside the sphere
//!     assert!(out.pdf.iter().all(|&p| p > 0.0));
//! }
//! # }
//! ```

use glam::{Vec2, Vec3};
use std::arch::x86_64::*;
use std::f32::consts::PI;

/// A sphere that emits a constant radiance (an area light on a sphere).
#[derive(Clone, Copy, Debug)]
pub struct SphereLight {
    center: Vec3,
    radius: f32,
    /// `radius * radius`, as the scalar code computes it.
    r2: f32,
    /// The shape's `flip_normals`.
    flip: bool,
    radiance: Vec3,
}

impl SphereLight {
    /// The light of a sphere of `center` and `radius` (normals flipped
    /// where `flip`) emitting `radiance`.
    pub fn new(center: Vec3, radius: f32, flip: bool, radiance: Vec3) -> Self {
        SphereLight {
            center,
            radius,
            r2: radius * radius,
            flip,
            radiance,
        }
    }

    /// The emitted radiance.
    pub fn radiance(&self) -> Vec3 {
        self.radiance
    }
}

/// Eight samples' inputs, lane by lane.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
pub struct ConeLanes {
    r: [[f32; 8]; 3],
    c: [[f32; 8]; 3],
    radius: [f32; 8],
    r2: [f32; 8],
    /// -1 where the normals are flipped, 1 elsewhere.
    flip: [f32; 8],
    /// 1 where the light's radiance is not zero, 0 elsewhere.
    emits: [f32; 8],
    ux: [f32; 8],
    /// cos φ, sin φ of φ = 2π u.y (the scalar `cosf`, `sinf`).
    cos_phi: [f32; 8],
    sin_phi: [f32; 8],
}

/// Eight samples: the point, its normal, the unit direction towards it and
/// the density per unit solid angle; `usable` has bit k where lane k's
/// sample is one the scalar code keeps (radiance and density not zero),
/// `inside` where the reference point lies in the sphere, which the
/// scalar code samples by area instead (the lane's other outputs are then
/// meaningless).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
pub struct ConeSamples {
    /// Points on the spheres.
    pub p: [[f32; 8]; 3],
    /// Their normals (flipped with the shape's normals).
    pub n: [[f32; 8]; 3],
    /// Unit directions from the reference points.
    pub wi: [[f32; 8]; 3],
    /// Densities per unit solid angle.
    pub pdf: [f32; 8],
    /// Lanes whose sample the scalar code keeps.
    pub usable: u8,
    /// Lanes whose reference point is inside the sphere.
    pub inside: u8,
}

impl ConeLanes {
    /// Lane `k`: a sample of `light` seen from `r` with the square sample
    /// `u`.
    #[inline]
    pub fn set(&mut self, k: usize, light: &SphereLight, r: Vec3, u: Vec2) {
        for a in 0..3 {
            self.r[a][k] = r[a];
            self.c[a][k] = light.center[a];
        }
        self.radius[k] = light.radius;
        self.r2[k] = light.r2;
        self.flip[k] = if light.flip { -1.0 } else { 1.0 };
        self.emits[k] = if light.radiance != Vec3::ZERO {
            1.0
        } else {
            0.0
        };
        self.ux[k] = u.x;
        let phi = 2.0 * PI * u.y;
        self.cos_phi[k] = phi.cos();
        self.sin_phi[k] = phi.sin();
    }

    /// The eight samples.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    pub unsafe fn sample(&self) -> ConeSamples {
        let ld = |x: &[f32; 8]| _mm256_load_ps(x.as_ptr());
        let splat = |x: f32| _mm256_set1_ps(x);
        let (add, sub, mul, div) = (
            |a, b| _mm256_add_ps(a, b),
            |a, b| _mm256_sub_ps(a, b),
            |a, b| _mm256_mul_ps(a, b),
            |a, b| _mm256_div_ps(a, b),
        );
        let sqrt = |a| _mm256_sqrt_ps(a);
        // `x.max(0.0)`: 0 where x is NaN, as f32::max gives.
        let max0 = |a| _mm256_max_ps(a, _mm256_setzero_ps());
        let sel = |m: __m256, a: __m256, b: __m256| _mm256_blendv_ps(b, a, m);
        let (one, zero) = (splat(1.0), _mm256_setzero_ps());
        // glam's dot: (x x' + y y') + z z'.
        let dot = |a: [__m256; 3], b: [__m256; 3]| {
            add(add(mul(a[0], b[0]), mul(a[1], b[1])), mul(a[2], b[2]))
        };

        let r = [ld(&self.r[0]), ld(&self.r[1]), ld(&self.r[2])];
        let c = [ld(&self.c[0]), ld(&self.c[1]), ld(&self.c[2])];
        let (radius, r2) = (ld(&self.radius), ld(&self.r2));
        let to_center = [sub(c[0], r[0]), sub(c[1], r[1]), sub(c[2], r[2])];
        let d2 = dot(to_center, to_center);
        let inside = _mm256_cmp_ps::<_CMP_LE_OQ>(d2, mul(r2, splat(1.0 + 1e-4)));
        let dist = sqrt(d2);
        let sin2_max = div(r2, d2);
        let sin_max = sqrt(sin2_max);
        let cos_max = sqrt(max0(sub(one, div(r2, d2))));
        let ux = ld(&self.ux);
        let cc = add(mul(sub(cos_max, one), ux), one);
        // sin² θmax < sin² 1.5°: the series form.
        let small = _mm256_cmp_ps::<_CMP_LT_OQ>(sin2_max, splat(0.000_685_23));
        let sin2_small = mul(sin2_max, ux);
        let sin2_theta = sel(small, sin2_small, sub(one, mul(cc, cc)));
        let cos_theta = sel(small, sqrt(sub(one, sin2_small)), cc);
        let cos_alpha = add(
            div(sin2_theta, sin_max),
            mul(cos_theta, sqrt(max0(sub(one, div(sin2_theta, sin2_max))))),
        );
        let sin_alpha = sqrt(max0(sub(one, mul(cos_alpha, cos_alpha))));
        // Frame::from_normal(to_center / dist).
        let nz = [
            div(to_center[0], dist),
            div(to_center[1], dist),
            div(to_center[2], dist),
        ];
        let sign_bit = splat(-0.0);
        let sign = _mm256_or_ps(one, _mm256_and_ps(nz[2], sign_bit));
        let a = div(splat(-1.0), add(sign, nz[2]));
        let b = mul(mul(nz[0], nz[1]), a);
        let fs = [
            add(one, mul(mul(mul(sign, nz[0]), nz[0]), a)),
            mul(sign, b),
            _mm256_xor_ps(mul(sign, nz[0]), sign_bit),
        ];
        let ft = [
            b,
            add(sign, mul(mul(nz[1], nz[1]), a)),
            _mm256_xor_ps(nz[1], sign_bit),
        ];
        // to_world(-w), w = (sin α cos φ, sin α sin φ, cos α).
        let neg = |v| _mm256_xor_ps(v, sign_bit);
        let w = [
            neg(mul(sin_alpha, ld(&self.cos_phi))),
            neg(mul(sin_alpha, ld(&self.sin_phi))),
            neg(cos_alpha),
        ];
        let n: [__m256; 3] =
            std::array::from_fn(|i| add(add(mul(fs[i], w[0]), mul(ft[i], w[1])), mul(nz[i], w[2])));
        let p: [__m256; 3] = std::array::from_fn(|i| add(c[i], mul(radius, n[i])));
        // sphere_cone_pdf in double precision, four lanes at a time.
        let pdf_half = |s: __m128, d: __m128| {
            let sin2 = _mm256_div_pd(_mm256_cvtps_pd(s), _mm256_cvtps_pd(d));
            let one = _mm256_set1_pd(1.0);
            let cos = _mm256_sqrt_pd(_mm256_max_pd(_mm256_sub_pd(one, sin2), _mm256_setzero_pd()));
            let x = _mm256_div_pd(sin2, _mm256_add_pd(one, cos));
            let tau = _mm256_set1_pd(2.0 * std::f64::consts::PI);
            _mm256_cvtpd_ps(_mm256_div_pd(one, _mm256_mul_pd(tau, x)))
        };
        let pdf = _mm256_set_m128(
            pdf_half(
                _mm256_extractf128_ps::<1>(r2),
                _mm256_extractf128_ps::<1>(d2),
            ),
            pdf_half(_mm256_castps256_ps128(r2), _mm256_castps256_ps128(d2)),
        );
        // sample_sphere_from: the flipped normal, the distance.
        let flip = ld(&self.flip);
        let n = [mul(n[0], flip), mul(n[1], flip), mul(n[2], flip)];
        let d = [sub(p[0], r[0]), sub(p[1], r[1]), sub(p[2], r[2])];
        let dist = sqrt(dot(d, d));
        // AreaLight::sample_li and the kernel's `usable`.
        let wi = [div(d[0], dist), div(d[1], dist), div(d[2], dist)];
        let facing =
            _mm256_cmp_ps::<_CMP_GT_OQ>(dot(n, [neg(wi[0]), neg(wi[1]), neg(wi[2])]), zero);
        let ok = _mm256_and_ps(
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GT_OQ>(dist, zero),
                _mm256_cmp_ps::<_CMP_GT_OQ>(pdf, zero),
            ),
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_LT_OQ>(pdf, splat(f32::INFINITY)),
                _mm256_and_ps(facing, _mm256_cmp_ps::<_CMP_GT_OQ>(ld(&self.emits), zero)),
            ),
        );
        let mut out = ConeSamples::default();
        let st = |dst: &mut [f32; 8], v| _mm256_store_ps(dst.as_mut_ptr(), v);
        for i in 0..3 {
            st(&mut out.p[i], p[i]);
            st(&mut out.n[i], n[i]);
            st(&mut out.wi[i], wi[i]);
        }
        st(&mut out.pdf, pdf);
        out.inside = _mm256_movemask_ps(inside) as u8;
        out.usable = _mm256_movemask_ps(ok) as u8 & !out.inside;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::shape::{Shape, ShapeGeometry, Sphere};
    use crate::sampling::pcg32::Pcg32;
    use crate::scene::light::{AreaLight, Light, LightContext};
    use glam::Affine3A;

    /// Every lane gives `AreaLight::sample_li`'s sample bit for bit (or its
    /// None), for spheres near and far, tiny and large, flipped or not,
    /// from points outside and inside.
    #[test]
    fn lanes_are_the_scalar_samples() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut rng = Pcg32::new(3, 5);
        let mut u = || rng.next_f32();
        let (mut kept, mut inside) = (0, 0);
        for case in 0..4000 {
            let center = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 10.0;
            let radius = 10f32.powf(4.0 * u() - 3.0);
            let flip = case % 3 == 0;
            let radiance = if case % 17 == 0 {
                Vec3::ZERO
            } else {
                Vec3::new(1.0, 2.0, 3.0)
            };
            let shapes = vec![Shape {
                geometry: ShapeGeometry::Sphere(Sphere {
                    center,
                    radius,
                    to_object: Affine3A::IDENTITY,
                }),
                flip_normals: flip,
                bsdf: 0,
                light: Some(0),
                name: String::new(),
            }];
            let ctx = LightContext {
                shapes: &shapes,
                scene_center: Vec3::ZERO,
                scene_radius: 10.0,
                complete_light_pdfs: false,
            };
            let area = AreaLight { shape: 0, radiance };
            let light = SphereLight::new(center, radius, flip, radiance);
            let mut lanes = ConeLanes::default();
            let mut refs = Vec::new();
            for k in 0..8 {
                let r = match k {
                    // On the axis, at the surface and inside.
                    0 => center + Vec3::new(0.0, 0.0, 3.0 * radius),
                    1 if case % 5 == 0 => center + Vec3::new(0.3, -0.2, 0.1) * radius,
                    _ => Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 30.0,
                };
                let s = Vec2::new(u(), u());
                lanes.set(k, &light, r, s);
                refs.push((r, s));
            }
            // SAFETY: checked above.
            let out = unsafe { lanes.sample() };
            for (k, &(r, s)) in refs.iter().enumerate() {
                let want = area
                    .sample_li(&ctx, r, s)
                    .filter(|ls| ls.radiance != Vec3::ZERO && ls.pdf > 0.0);
                let d2 = (center - r).length_squared();
                if d2 <= radius * radius * (1.0 + 1e-4) {
                    assert_ne!(out.inside & 1 << k, 0, "case {case} lane {k}");
                    inside += 1;
                    continue;
                }
                assert_eq!(out.inside & 1 << k, 0);
                let got = (out.usable & 1 << k != 0).then(|| {
                    let v = |a: &[[f32; 8]; 3]| Vec3::new(a[0][k], a[1][k], a[2][k]);
                    (v(&out.p), v(&out.n), v(&out.wi), out.pdf[k])
                });
                let bits = |v: Vec3| v.to_array().map(f32::to_bits);
                assert_eq!(
                    got.map(|(p, n, wi, pdf)| (bits(p), bits(n), bits(wi), pdf.to_bits())),
                    want.map(|ls| (bits(ls.p), bits(ls.n), bits(ls.wi), ls.pdf.to_bits())),
                    "case {case} lane {k}"
                );
                kept += got.is_some() as u32;
            }
        }
        assert!(kept > 10_000 && inside > 500, "{kept} {inside}");
    }
}
