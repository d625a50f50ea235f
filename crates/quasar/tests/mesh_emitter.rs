//! Sampling triangle-mesh emitters by solid angle
//! (`geometry::mesh_solid_angle`): the irradiance a polygon emitter gives at
//! a point against Lambert's closed form, for near and far points, and the
//! variance against area sampling (converted to solid angle) at the same
//! points.
//!
//! Lambert (1760; Arvo 1995, "Applications of Irradiance Tensors"): a
//! polygon of radiance L seen from a point with unit normal n, wholly above
//! its tangent plane, gives E = L/2 · Σ_i γ_i (n · unit(e_i × e_{i+1})), e_i
//! the unit directions to the vertices, γ_i the angle between e_i and
//! e_{i+1} (vertices ordered so that the sum is positive).

use glam::{DVec3, Vec2, Vec3};
use quasar::geometry::mesh_solid_angle::{facing_solid_angles, EmitterSampling, AUTO_SOLID_ANGLE};
use quasar::geometry::shape::TriangleMesh;
use quasar::geometry::{Shape, ShapeGeometry};
use quasar::sampling::pcg32::Pcg32;

/// Lambert's irradiance (for L = 1) from the polygon `verts` at `r`, normal
/// `n`, in double precision.
fn lambert_irradiance(verts: &[Vec3], r: Vec3, n: Vec3) -> f64 {
    let (r, n) = (r.as_dvec3(), n.as_dvec3());
    let e: Vec<DVec3> = verts
        .iter()
        .map(|v| (v.as_dvec3() - r).normalize())
        .collect();
    let sum: f64 = (0..e.len())
        .map(|i| {
            let (a, b) = (e[i], e[(i + 1) % e.len()]);
            let gamma = a.cross(b).length().atan2(a.dot(b));
            gamma * n.dot(a.cross(b).normalize())
        })
        .sum();
    0.5 * sum.abs()
}

/// Mean and standard error of the irradiance estimator cos θ / pdf over
/// `n` samples drawn by `sample` (which gives the sampled point and its
/// density per unit solid angle at `r`).
fn estimate(
    n: usize,
    seed: u64,
    r: Vec3,
    normal: Vec3,
    mut sample: impl FnMut(Vec2) -> Option<(Vec3, f32)>,
) -> (f64, f64) {
    let mut rng = Pcg32::new(seed, 3);
    let (mut s1, mut s2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let u = Vec2::new(rng.next_f32(), rng.next_f32());
        let x = match sample(u) {
            Some((p, pdf)) if pdf > 0.0 => {
                let cos = (p - r).normalize().dot(normal).max(0.0);
                (cos / pdf) as f64
            }
            _ => 0.0,
        };
        s1 += x;
        s2 += x * x;
    }
    let mean = s1 / n as f64;
    let var = (s2 / n as f64 - mean * mean).max(0.0);
    (mean, (var / n as f64).sqrt())
}

/// A flat emitter (no vertex normals) facing -z: the quad `verts` (in
/// order) as two triangles.
fn quad(verts: &[Vec3; 4], sampling: EmitterSampling) -> Shape {
    let mut mesh = TriangleMesh::new(verts.to_vec(), None, None, vec![[0, 1, 2], [0, 2, 3]]);
    mesh.sampling = sampling;
    Shape {
        geometry: ShapeGeometry::Mesh(mesh),
        flip_normals: false,
        bsdf: 0,
        light: None,
        name: String::new(),
    }
}

/// A unit square light at height `h` above the origin, offset by `x`
/// sideways, normal -z (towards the receivers below).
fn square_light(h: f32, x: f32) -> [Vec3; 4] {
    [
        Vec3::new(x - 0.5, -0.5, h),
        Vec3::new(x - 0.5, 0.5, h),
        Vec3::new(x + 0.5, 0.5, h),
        Vec3::new(x + 0.5, -0.5, h),
    ]
}

/// Receivers: (light height, sideways offset, receiver normal).
fn cases() -> Vec<(f32, f32, Vec3)> {
    vec![
        // Close: Ω ≈ 2.3 sr and 0.9 sr, head-on and tilted.
        (0.25, 0.0, Vec3::Z),
        (0.5, 0.6, Vec3::new(0.6, 0.0, 0.8)),
        // Mid range: Ω ≈ 0.2 sr, a wall-like receiver.
        (1.5, 1.5, Vec3::new(1.0, 0.0, 0.2).normalize()),
        // Far: Ω ≈ 4e-3 sr (solid angle), and 2.5e-4 sr (area fallback).
        (15.0, 2.0, Vec3::Z),
        (60.0, 10.0, Vec3::new(0.1, 0.2, 1.0).normalize()),
    ]
}

const SAMPLES: usize = 200_000;

#[test]
fn irradiance_matches_lambert_near_and_far() {
    for (k, (h, x, n)) in cases().into_iter().enumerate() {
        let verts = square_light(h, x);
        let light = quad(&verts, EmitterSampling::SolidAngle);
        let r = Vec3::ZERO;
        let exact = lambert_irradiance(&verts, r, n);
        let (mean, se) = estimate(SAMPLES, 10 + k as u64, r, n, |u| {
            light.sample_from(r, u).map(|s| (s.p, s.pdf))
        });
        println!("h {h} x {x}: E = {exact:.6}, estimate {mean:.6} ± {se:.2e}");
        assert!(
            (mean - exact).abs() < 4.0 * se + 1e-6 * exact,
            "h {h} x {x} n {n}: {mean} ± {se} vs Lambert {exact}"
        );
    }
}

#[test]
fn solid_angle_sampling_has_less_variance_close_to_the_light() {
    // Area sampling converted to solid angle, d² / (A cos θ_l), as the
    // reference strategy, at the same points and with the same samples.
    for (k, (h, x, n)) in cases().into_iter().enumerate() {
        let verts = square_light(h, x);
        let light = quad(&verts, EmitterSampling::SolidAngle);
        let r = Vec3::ZERO;
        let ShapeGeometry::Mesh(m) = &light.geometry else {
            unreachable!()
        };
        let by_solid_angle = facing_solid_angles(m, false, r).is_some();
        let area = light.area();
        let seed = 20 + k as u64;
        let (m_sa, se_sa) = estimate(SAMPLES, seed, r, n, |u| {
            light.sample_from(r, u).map(|s| (s.p, s.pdf))
        });
        let (m_a, se_a) = estimate(SAMPLES, seed, r, n, |u| {
            let (p, ln) = light.sample_area(u);
            let d = p - r;
            let cos_l = (-d.normalize()).dot(ln);
            (cos_l > 0.0).then(|| (p, d.length_squared() / (area * cos_l)))
        });
        let ratio = (se_sa / se_a).powi(2);
        println!(
            "h {h} x {x}: by solid angle {by_solid_angle}, variance ratio {ratio:.3} \
             ({m_sa:.6} ± {se_sa:.2e} vs {m_a:.6} ± {se_a:.2e})"
        );
        // Both are unbiased: they agree within their errors.
        assert!((m_sa - m_a).abs() < 4.0 * (se_sa * se_sa + se_a * se_a).sqrt());
        if !by_solid_angle {
            // The fallback is area sampling itself.
            assert!((ratio - 1.0).abs() < 1e-6, "{ratio}");
        } else if h <= 0.5 {
            // Close to the light only cos θ at the receiver is left to
            // vary: measured ratios 0.041 and 0.011 here. The sample variance
            // of 2e5 samples is good to a few percent, so 0.5 is a margin
            // of many standard errors.
            assert!(ratio < 0.5, "h {h}: variance ratio {ratio}");
        } else {
            assert!(ratio < 1.0, "h {h}: variance ratio {ratio}");
        }
    }
}

#[test]
fn auto_uses_solid_angle_close_to_the_light_only() {
    // The default strategy: by solid angle where the light subtends at
    // least AUTO_SOLID_ANGLE, by area (the same samples as `sample_area`)
    // elsewhere; `Area` never uses solid angle.
    for (h, x, _) in cases() {
        let verts = square_light(h, x);
        let light = quad(&verts, EmitterSampling::Auto);
        let ShapeGeometry::Mesh(m) = &light.geometry else {
            unreachable!()
        };
        let r = Vec3::ZERO;
        let omega = facing_solid_angles(m, false, r).map(|(_, t)| t);
        let exact = {
            let mut sa = m.clone();
            sa.sampling = EmitterSampling::SolidAngle;
            facing_solid_angles(&sa, false, r).map_or(0.0, |(_, t)| t)
        };
        // The estimate decides; it is within 20 % of Ω for these squares.
        if exact > 1.2 * AUTO_SOLID_ANGLE {
            assert!(omega.is_some(), "h {h}: Ω = {exact}");
        } else if exact < 0.8 * AUTO_SOLID_ANGLE {
            assert!(omega.is_none(), "h {h}: Ω = {exact}");
            let u = Vec2::new(0.3, 0.7);
            assert_eq!(light.sample_from(r, u).unwrap().p, light.sample_area(u).0);
        }
        let mut area = m.clone();
        area.sampling = EmitterSampling::Area;
        assert!(facing_solid_angles(&area, false, r).is_none());
    }
}
