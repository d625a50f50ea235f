//! Goodness-of-fit tests of the sampling routines, the tests pbrt-v4 and
//! Mitsuba 3 (`mitsuba.chi2.ChiSquareTest`) run on theirs.
//!
//! Each test draws many directions from a sampling routine with a
//! fixed-seed [`Pcg32`], histograms them on a grid of bins of equal solid
//! angle (uniform in `1 - cos θ` and in `φ` about an axis), integrates the
//! density the routine claims over every bin (midpoint rule on a sub-grid),
//! pools the bins whose expected count is below 5 and runs Pearson's
//! chi-square test. A test fails when its p-value is below
//! `0.01 / CHI2_TEST_COUNT` (Bonferroni), when the claimed density does not
//! integrate to the expected mass, when a sample falls where the claimed
//! density is zero or outside the binned domain, or when a sample's own
//! pdf / weight disagrees with `pdf()` / `eval() / pdf()`.
//!
//! Delta BSDFs have no density to bin: their sampled directions are checked
//! against the law of reflection and Snell's law, and the frequency of
//! reflection against the Fresnel reflectance (binomial, 4 standard errors).
//!
//! Everything is seeded, so the tests are deterministic: they never flake,
//! and `harness_rejects_wrong_densities` shows that they can fail.

use glam::{Affine3A, DVec3, Quat, Vec2, Vec3};
use quasar::geometry::ray::Ray;
use quasar::geometry::shape::{Disk, Sphere, TriangleMesh};
use quasar::geometry::triangle::RayShear;
use quasar::geometry::{Shape, ShapeGeometry};
use quasar::sampling::pcg32::Pcg32;
use quasar::sampling::warp;
use quasar::scene::bsdf::fresnel::fresnel_dielectric;
use quasar::scene::bsdf::{
    Bsdf, BsdfContext, Diffuse, SmoothConductor, SmoothDielectric, TransportMode, TwoSided,
};
use std::f64::consts::PI;
use std::sync::Arc;

mod common;
use common::*;

/// Number of chi-square tests in this file (the calls of [`Chi2::run`] whose
/// outcome must pass), for the Bonferroni correction.
const CHI2_TEST_COUNT: usize = 22;

// ---------------------------------------------------------------------------
// 0. The harness rejects wrong densities (so the tests below can fail).

#[test]
fn harness_rejects_wrong_densities() {
    let dom = Domain::sphere(20, 40);
    let sample = |rng: &mut Pcg32| Some(warp::square_to_cosine_hemisphere(next_2d(rng)).as_dvec3());
    // The right density passes (not counted in CHI2_TEST_COUNT: a
    // control).
    let ok = Chi2::new("control: cosine hemisphere", dom, 200_000, 900)
        .max_bad_per_million(10)
        .run(sample, |w| w.z.max(0.0) / PI);
    ok.assert_pass();
    // The density scaled by 1.05: it integrates to 1.05.
    let scaled = Chi2::new("cosine pdf × 1.05", dom, 200_000, 900)
        .max_bad_per_million(10)
        .run(sample, |w| 1.05 * w.z.max(0.0) / PI);
    println!("{}", scaled.report());
    assert!(scaled.failures.len() >= 2, "{:?}", scaled.failures);
    assert!(scaled.p_value < 1e-12);
    // cos² θ instead of cos θ (normalized: 3 cos² θ / 2π): the histogram
    // disagrees.
    let squared = Chi2::new("cos² pdf", dom, 200_000, 900)
        .max_bad_per_million(10)
        .run(sample, |w| 1.5 * w.z.max(0.0).powi(2) / PI);
    println!("{}", squared.report());
    assert!((squared.integral - 1.0).abs() < 1e-3);
    assert!(squared.p_value < 1e-12, "{}", squared.report());
    // A uniform hemisphere claimed to be cosine-distributed.
    let uniform = Chi2::new("uniform hemisphere claimed cosine", dom, 200_000, 901).run(
        |rng| Some(warp::square_to_uniform_hemisphere(next_2d(rng)).as_dvec3()),
        |w| w.z.max(0.0) / PI,
    );
    assert!(uniform.p_value < 1e-12, "{}", uniform.report());
    // A sampler leaking into the lower hemisphere is caught.
    let leak = Chi2::new("leaking sampler", dom, 200_000, 902).run(
        |rng| Some(warp::square_to_uniform_sphere(next_2d(rng)).as_dvec3()),
        |w| if w.z >= 0.0 { 0.5 / PI } else { 0.0 },
    );
    assert!(
        leak.zero_pdf > 0 && leak.p_value < 1e-12,
        "{}",
        leak.report()
    );
}

// ---------------------------------------------------------------------------
// 1. Warps. The midpoint rule in (1 - cos θ, φ) is exact for these densities
// (linear in cos θ, or constant, with the support's boundary on a bin edge),
// so the pdf integral over the domain is checked to 1e-6 (rounding).

#[test]
fn warp_cosine_hemisphere() {
    Chi2::new(
        "warp: cosine hemisphere",
        Domain::sphere(20, 40),
        1_000_000,
        1,
    )
    .integral_tol(1e-6)
    // u.x = 0 or u.y = 0 maps to the rim z = 0, where the pdf is 0.
    .max_bad_per_million(2)
    .run(
        |rng| Some(warp::square_to_cosine_hemisphere(next_2d(rng)).as_dvec3()),
        |w| warp::cosine_hemisphere_pdf(w.as_vec3()) as f64,
    )
    .assert_pass();
}

#[test]
fn warp_uniform_hemisphere() {
    Chi2::new(
        "warp: uniform hemisphere",
        Domain::sphere(20, 40),
        1_000_000,
        2,
    )
    .integral_tol(1e-6)
    .run(
        |rng| Some(warp::square_to_uniform_hemisphere(next_2d(rng)).as_dvec3()),
        |w| warp::uniform_hemisphere_pdf(w.as_vec3()) as f64,
    )
    .assert_pass();
}

#[test]
fn warp_uniform_sphere() {
    Chi2::new("warp: uniform sphere", Domain::sphere(20, 40), 1_000_000, 3)
        .integral_tol(1e-6)
        .run(
            |rng| Some(warp::square_to_uniform_sphere(next_2d(rng)).as_dvec3()),
            |_| warp::uniform_sphere_pdf() as f64,
        )
        .assert_pass();
}

#[test]
fn warp_uniform_cone() {
    for (i, cos_max) in [0.3f32, 0.95].into_iter().enumerate() {
        // The domain is the cone itself, binned finely; a sample outside
        // it fails the test.
        let c = cos_max as f64;
        Chi2::new(
            format!("warp: uniform cone cos_max = {cos_max}"),
            Domain::cap(DVec3::Z, 1.0 - c, 20, 40),
            1_000_000,
            10 + i as u64,
        )
        .integral_tol(1e-6)
        .run(
            |rng| Some(warp::square_to_uniform_cone(next_2d(rng), cos_max).as_dvec3()),
            // Support z >= cos_max, up to f32 rounding of z.
            |w| {
                if w.z >= c - 1e-6 {
                    warp::uniform_cone_pdf(cos_max) as f64
                } else {
                    0.0
                }
            },
        )
        .assert_pass();
    }
}

// ---------------------------------------------------------------------------
// 2. Non-delta BSDFs: the distribution of `sample`, against `pdf`; and
// every sample's pdf and weight against `pdf` and `eval / pdf`.

/// The chi-square test of `bsdf.sample(wi)` against `bsdf.pdf(wi, ·)` over
/// the whole sphere.
fn bsdf_chi2(name: &str, bsdf: &dyn Bsdf, wi: Vec3, seed: u64) -> Chi2Outcome {
    let ctx = BsdfContext::default();
    let mut max_pdf_err = 0.0f64;
    let mut max_weight_err = 0.0f64;
    let mut outcome = Chi2::new(
        format!("{name}, wi = {wi:?}"),
        Domain::sphere(20, 40),
        1_000_000,
        seed,
    )
    .integral_tol(1e-6)
    // The rim of the concentric map (u = 0) gives wo.z = 0 and is declined.
    .max_bad_per_million(2)
    .run(
        |rng| {
            let u_lobe = rng.next_f32();
            let s = bsdf.sample(&ctx, wi, u_lobe, next_2d(rng))?;
            assert!(!s.delta, "a non-delta BSDF returned a delta sample");
            let pdf = bsdf.pdf(&ctx, wi, s.wo) as f64;
            max_pdf_err = max_pdf_err.max(rel_err(s.pdf as f64, pdf));
            let w = bsdf.eval(&ctx, wi, s.wo) / bsdf.pdf(&ctx, wi, s.wo);
            for c in 0..3 {
                max_weight_err = max_weight_err.max(rel_err(s.weight[c] as f64, w[c] as f64));
            }
            Some(s.wo.as_dvec3())
        },
        |wo| bsdf.pdf(&ctx, wi, wo.as_vec3()) as f64,
    );
    if max_pdf_err > 1e-5 {
        outcome.failures.push(format!(
            "sample().pdf differs from pdf() by {max_pdf_err:.2e} (relative)"
        ));
    }
    if max_weight_err > 1e-5 {
        outcome.failures.push(format!(
            "sample().weight differs from eval() / pdf() by {max_weight_err:.2e} (relative)"
        ));
    }
    outcome
}

#[test]
fn bsdf_diffuse() {
    let bsdf = Diffuse::new(Vec3::new(0.2, 0.5, 0.8));
    let incident = [
        Vec3::Z,
        Vec3::new(0.3, -0.5, 0.6).normalize(),
        // Grazing.
        Vec3::new(-0.7, 0.7, 0.01).normalize(),
    ];
    for (i, wi) in incident.into_iter().enumerate() {
        bsdf_chi2("diffuse", &bsdf, wi, 20 + i as u64).assert_pass();
    }
    // One-sided: nothing is sampled from below.
    let mut rng = Pcg32::new(29, 1);
    for _ in 0..1000 {
        let s = bsdf.sample(
            &BsdfContext::default(),
            Vec3::new(0.0, 0.6, -0.8),
            0.5,
            next_2d(&mut rng),
        );
        assert!(s.is_none());
    }
}

#[test]
fn bsdf_twosided_diffuse() {
    let bsdf = TwoSided {
        front: Arc::new(Diffuse::new(Vec3::splat(0.7))),
        back: Arc::new(Diffuse::new(Vec3::new(0.1, 0.4, 0.9))),
    };
    let incident = [
        Vec3::new(0.0, 0.0, -1.0),
        // From below, grazing.
        Vec3::new(0.8, 0.55, -0.02).normalize(),
        // From above: the front BSDF.
        Vec3::new(-0.2, 0.1, 0.9).normalize(),
    ];
    for (i, wi) in incident.into_iter().enumerate() {
        let o = bsdf_chi2("twosided diffuse", &bsdf, wi, 30 + i as u64);
        o.assert_pass();
    }
}

// ---------------------------------------------------------------------------
// 3. Delta BSDFs.

/// Fresnel reflectance of unpolarized light (textbook form, double
/// precision): from index `n_i` into `n_t` at incident cosine `cos_i > 0`.
fn fresnel_reference(cos_i: f64, n_i: f64, n_t: f64) -> f64 {
    let sin_t = n_i / n_t * (1.0 - cos_i * cos_i).max(0.0).sqrt();
    if sin_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t * sin_t).sqrt();
    let rs = (n_i * cos_i - n_t * cos_t) / (n_i * cos_i + n_t * cos_t);
    let rp = (n_t * cos_i - n_i * cos_t) / (n_t * cos_i + n_i * cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// Samples a smooth dielectric with interior index `n_int` and exterior
/// `n_ext` from `wi` and checks directions, weights and lobe frequencies.
fn check_dielectric(n_int: f32, n_ext: f32, wi: Vec3, seed: u64) {
    let bsdf = SmoothDielectric::new(n_int, n_ext);
    let wi = wi.normalize();
    // Physical indices on the side of wi and of the transmitted direction.
    let (n_wi, n_wo) = if wi.z > 0.0 {
        (n_ext as f64, n_int as f64)
    } else {
        (n_int as f64, n_ext as f64)
    };
    let cos_i = wi.z.abs() as f64;
    let r_ref = fresnel_reference(cos_i, n_wi, n_wo);
    let (r_lib, ..) = fresnel_dielectric(wi.z, bsdf.eta);
    assert!(
        (r_lib as f64 - r_ref).abs() < 2e-5,
        "fresnel_dielectric({}, {}) = {r_lib}, reference {r_ref}",
        wi.z,
        bsdf.eta
    );
    let label = format!("dielectric {n_int}/{n_ext}, wi = {wi:?}");
    let n = 200_000usize;
    let mut rng = Pcg32::new(seed, 7);
    for mode in [TransportMode::Radiance, TransportMode::Importance] {
        let ctx = BsdfContext {
            mode,
            ..BsdfContext::default()
        };
        let mut reflected = 0usize;
        for _ in 0..n {
            let u_lobe = rng.next_f32();
            let s = bsdf
                .sample(&ctx, wi, u_lobe, next_2d(&mut rng))
                .unwrap_or_else(|| panic!("{label}: no sample"));
            assert!(s.delta, "{label}: not a delta sample");
            assert!(
                (s.wo.length() - 1.0).abs() < 1e-5,
                "{label}: |wo| = {}",
                s.wo.length()
            );
            if s.wo.z * wi.z > 0.0 {
                reflected += 1;
                let mirror = Vec3::new(-wi.x, -wi.y, wi.z);
                assert!(
                    (s.wo - mirror).length() < 1e-6,
                    "{label}: reflected {:?}",
                    s.wo
                );
                assert!(
                    (s.weight - Vec3::ONE).abs().max_element() < 1e-6,
                    "{label}: {:?}",
                    s.weight
                );
                assert!(
                    (s.pdf as f64 - r_ref).abs() < 2e-5,
                    "{label}: pdf {}",
                    s.pdf
                );
                assert_eq!(s.eta, 1.0, "{label}");
            } else {
                assert!(
                    s.wo.z * wi.z < 0.0,
                    "{label}: wo = {:?} on the interface",
                    s.wo
                );
                // Snell: n_wi sin θi = n_wo sin θo, in the plane of
                // incidence, on the other side of the normal.
                let wo = s.wo.as_dvec3();
                let w = wi.as_dvec3();
                let sin_i = (w.x * w.x + w.y * w.y).sqrt();
                let sin_o = (wo.x * wo.x + wo.y * wo.y).sqrt();
                assert!(
                    (n_wi * sin_i - n_wo * sin_o).abs() < 1e-5,
                    "{label}: Snell {wo:?}"
                );
                let tangent = -(n_wi / n_wo) * DVec3::new(w.x, w.y, 0.0);
                assert!(
                    (DVec3::new(wo.x, wo.y, 0.0) - tangent).length() < 1e-5,
                    "{label}: not in the plane of incidence: {wo:?}"
                );
                // Radiance is scaled by (n_wi / n_wo)² (L / n² is invariant).
                let factor = match mode {
                    TransportMode::Radiance => (n_wi / n_wo).powi(2),
                    TransportMode::Importance => 1.0,
                };
                for c in 0..3 {
                    assert!(
                        rel_err(s.weight[c] as f64, factor) < 1e-5,
                        "{label} {mode:?}: transmitted weight {:?}, expected {factor}",
                        s.weight
                    );
                }
                assert!(
                    (s.pdf as f64 - (1.0 - r_ref)).abs() < 2e-5,
                    "{label}: pdf {}",
                    s.pdf
                );
                assert!(
                    rel_err(s.eta as f64, n_wo / n_wi) < 1e-5,
                    "{label}: eta {}",
                    s.eta
                );
            }
        }
        // Reflection is chosen with probability R: binomial, 4 standard
        // errors (exactly always at total internal reflection).
        let mean = n as f64 * r_ref;
        let sigma = (n as f64 * r_ref * (1.0 - r_ref)).sqrt();
        println!(
            "{label} {mode:?}: reflected {reflected} of {n}, expected {mean:.1} ± {sigma:.1} (R = {r_ref:.6})"
        );
        if r_ref >= 1.0 {
            assert_eq!(reflected, n, "{label}: total internal reflection refracted");
        } else {
            assert!(
                (reflected as f64 - mean).abs() <= 4.0 * sigma + 1.0,
                "{label}: reflected {reflected} of {n}, expected {mean:.1} ± {sigma:.1}"
            );
        }
    }
}

#[test]
fn bsdf_smooth_dielectric() {
    let (glass, air) = (1.5046f32, 1.000277f32);
    let critical = (air / glass) as f64; // sin of the critical angle inside glass
    let mut seed = 40;
    // From outside (air), then from inside the glass (eta_ti > 1), the
    // last two beyond the critical angle (total internal reflection).
    let cosines_out = [1.0f32, 0.8, 0.5, 0.2, 0.03];
    let sins_in = [
        0.0f32,
        0.3,
        0.6,
        (critical * 0.98) as f32,
        (critical * 1.02) as f32,
        0.95,
    ];
    for c in cosines_out {
        let s = (1.0 - c * c).max(0.0).sqrt();
        check_dielectric(glass, air, Vec3::new(0.6 * s, -0.8 * s, c), seed);
        seed += 1;
    }
    for s in sins_in {
        let c = (1.0 - s * s).sqrt();
        check_dielectric(glass, air, Vec3::new(-0.8 * s, 0.6 * s, -c), seed);
        seed += 1;
    }
}

#[test]
fn bsdf_smooth_dielectric_eta_below_one() {
    // An air bubble in water: interior index below exterior (eta < 1), so
    // total internal reflection happens on the outside (+z) and
    // transmission always from inside (-z).
    let (int_ior, ext_ior) = (1.0f32, 1.333f32);
    let critical = (int_ior / ext_ior) as f64;
    let mut seed = 60;
    for s in [
        0.0f32,
        0.4,
        (critical * 0.98) as f32,
        (critical * 1.02) as f32,
        0.9,
    ] {
        let c = (1.0 - s * s).sqrt();
        check_dielectric(int_ior, ext_ior, Vec3::new(s, 0.0, c), seed);
        seed += 1;
    }
    for s in [0.0f32, 0.5, 0.9, 0.999] {
        let c = (1.0 - s * s).sqrt();
        check_dielectric(int_ior, ext_ior, Vec3::new(0.0, -s, -c), seed);
        seed += 1;
    }
}

#[test]
fn bsdf_smooth_conductor_mirror() {
    let bsdf = SmoothConductor::mirror(Vec3::ONE);
    let ctx = BsdfContext::default();
    let mut rng = Pcg32::new(70, 3);
    for c in [1.0f32, 0.7, 0.2, 0.01] {
        let s = (1.0 - c * c).sqrt();
        let wi = Vec3::new(0.28 * s, 0.96 * s, c);
        for _ in 0..10_000 {
            let u_lobe = rng.next_f32();
            let smp = bsdf
                .sample(&ctx, wi, u_lobe, next_2d(&mut rng))
                .expect("mirror sample");
            assert!(smp.delta);
            assert!(
                (smp.wo - Vec3::new(-wi.x, -wi.y, wi.z)).length() < 1e-6,
                "{:?}",
                smp.wo
            );
            assert!(
                (smp.weight - Vec3::ONE).abs().max_element() < 1e-5,
                "{:?}",
                smp.weight
            );
            assert_eq!(smp.pdf, 1.0);
        }
        // Nothing from below, no density for non-delta queries.
        assert!(bsdf.sample(&ctx, -wi, 0.5, Vec2::splat(0.5)).is_none());
        assert_eq!(bsdf.pdf(&ctx, wi, Vec3::new(-wi.x, -wi.y, wi.z)), 0.0);
    }
}

// ---------------------------------------------------------------------------
// 4. Shape sampling as seen from a point: the directions of
// `Shape::sample_from(r, u)` against the density obtained by tracing each
// direction against the shape and calling `Shape::pdf_from` at the hit.

fn shape(geometry: ShapeGeometry) -> Shape {
    Shape {
        geometry,
        flip_normals: false,
        bsdf: 0,
        light: None,
        name: String::new(),
    }
}

fn sphere(center: Vec3, radius: f32) -> Shape {
    shape(ShapeGeometry::Sphere(Sphere {
        center,
        radius,
        to_object: Affine3A::from_translation(-center),
    }))
}

/// Density per unit solid angle at `r` of sampling direction `d` with
/// [`Shape::sample_from`]: the sum over the primitives the ray hits of
/// `pdf_from` at the hit. Every primitive reports at most one hit (the
/// nearest for the sphere, which is sampled by its visible cone from
/// outside and by area from inside, where one hit is all there is), so for
/// area-sampled meshes this sums the densities of all the points along the
/// ray, as area sampling produces them.
fn traced_pdf(shape: &Shape, r: Vec3, d: DVec3) -> f64 {
    let d = d.as_vec3().normalize();
    let ray = Ray::new(r, d);
    let shear = RayShear::new(r, d);
    (0..shape.primitive_count())
        .filter_map(|i| {
            let (t, coords) = shape.intersect(i, &ray, &shear, f32::INFINITY)?;
            let hit = shape.surface(i, &ray, t, coords);
            Some(shape.pdf_from(r, hit.p, hit.n) as f64)
        })
        .sum()
}

/// Runs `test` on the directions of `shape.sample_from(r)` against the
/// traced density; also checks that each sample's pdf equals `pdf_from` at
/// the sampled point.
fn shape_chi2(test: Chi2, shape: &Shape, r: Vec3) -> Chi2Outcome {
    let mut max_pdf_err = 0.0f64;
    let mut outcome = test.run(
        |rng| {
            let s = shape.sample_from(r, next_2d(rng))?;
            let pdf = shape.pdf_from(r, s.p, s.n) as f64;
            max_pdf_err = max_pdf_err.max(rel_err(s.pdf as f64, pdf));
            Some((s.p.as_dvec3() - r.as_dvec3()).normalize())
        },
        |d| traced_pdf(shape, r, d),
    );
    if max_pdf_err > 1e-4 {
        outcome.failures.push(format!(
            "ShapeSample::pdf differs from pdf_from by {max_pdf_err:.2e} (relative)"
        ));
    }
    outcome
}

/// `1 - cos θmax` of the cone a sphere subtends at `r`, in double precision
/// and without cancellation.
fn sphere_cone_u_max(center: Vec3, radius: f32, r: Vec3) -> f64 {
    let sin2 = (radius as f64).powi(2) / (center.as_dvec3() - r.as_dvec3()).length_squared();
    sin2 / (1.0 + (1.0 - sin2).sqrt())
}

/// The cone a sphere subtends at `r`, binned.
fn sphere_cone(center: Vec3, radius: f32, r: Vec3) -> Domain {
    let axis = (center.as_dvec3() - r.as_dvec3()).normalize();
    Domain::cap(axis, sphere_cone_u_max(center, radius, r), 20, 40)
}

/// Samples per test of a shape.
const SHAPE_SAMPLES: usize = 1_000_000;

// Sampled points are rounded to f32 in world space, so a few directions
// land just outside the silhouette where the traced ray misses the shape
// (pdf 0): a band of relative width ~ulp(|p|) / size along the outline.
// Counted, and allowed up to this many per million samples.
const SILHOUETTE_ROUNDING_PER_MILLION: usize = 5;

#[test]
fn shape_sphere_from_outside() {
    let center = Vec3::new(1.0, 2.0, -0.5);
    let radius = 0.8f32;
    let axis = Vec3::new(0.36, -0.48, 0.8);
    // Close (a wide cone), mid range, and far enough (sin² θmax < sin² 1.5°)
    // for the small-angle branch.
    for (i, dist) in [1.3f32, 4.0, 40.0].into_iter().enumerate() {
        let r = center + dist * radius * axis;
        let s = sphere(center, radius);
        let test = Chi2::new(
            format!("sphere from outside at {dist} radii, r = {r:?}"),
            sphere_cone(center, radius, r),
            SHAPE_SAMPLES,
            80 + i as u64,
        )
        // The harness integrates the traced pdf over the cone to ~1e-6; the
        // library computes 1 - cos θmax as sin² θmax / (1 + cos θmax).
        .integral_tol(2e-5)
        .max_bad_per_million(SILHOUETTE_ROUNDING_PER_MILLION);
        shape_chi2(test, &s, r).assert_pass();
    }
}

/// A sphere of radius 0.01 seen from distance 10: sin² θmax = 1e-6, deep in
/// the small-angle branch, where 1 - cos θmax = 5e-7 is below 9 ulp of 1 in
/// f32. A point at distance 10 is rounded to 1e-6 = 1e-4 radii, so ~1e-4 of
/// the samples lie within rounding of the silhouette.
fn tiny_far_sphere() -> (Shape, Vec3, Vec3, f32) {
    let center = Vec3::new(-3.0, 4.0, 6.0);
    let radius = 0.01f32;
    let r = center - 10.0 * Vec3::new(0.48, 0.6, 0.64);
    (sphere(center, radius), r, center, radius)
}

#[test]
fn shape_sphere_tiny_far_directions() {
    // The sampled directions against the exact density, uniform over the
    // cone computed in double precision: the sampling itself is right.
    let (s, r, center, radius) = tiny_far_sphere();
    let u_max = sphere_cone_u_max(center, radius, r);
    let domain = sphere_cone(center, radius, r);
    let axis = domain.basis.n;
    Chi2::new(
        "tiny far sphere: directions vs exact cone density",
        domain,
        SHAPE_SAMPLES,
        89,
    )
    .integral_tol(1e-6)
    .max_bad_per_million(50)
    .run(
        |rng| {
            let smp = s.sample_from(r, next_2d(rng))?;
            Some((smp.p.as_dvec3() - r.as_dvec3()).normalize())
        },
        |d| {
            let (x, y) = (d.cross(axis).length_squared(), d.dot(axis));
            if y > 0.0 && x / (1.0 + y) <= u_max {
                1.0 / (2.0 * PI * u_max)
            } else {
                0.0
            }
        },
    )
    .assert_pass();
}

/// Regression: the cone pdf from an f32 cos θmax was 6.8 % off here.
#[test]
fn shape_sphere_tiny_far() {
    let (s, r, center, radius) = tiny_far_sphere();
    let test = Chi2::new(
        format!("tiny far sphere, r = {r:?}"),
        sphere_cone(center, radius, r),
        SHAPE_SAMPLES,
        90,
    )
    .integral_tol(1e-4)
    .max_bad_per_million(50);
    shape_chi2(test, &s, r).assert_pass();
}

#[test]
fn shape_sphere_from_inside() {
    let center = Vec3::new(0.5, -1.0, 2.0);
    let radius = 1.5f32;
    let s = sphere(center, radius);
    let r = center + Vec3::new(0.6, 0.3, -0.9);
    // Area sampling: every direction is covered, the density varies with
    // the distance to the wall and its slope; smooth, so the midpoint rule
    // on 4 × 4 sub-bins is good to ~3e-5 (measured ∫pdf = 0.999976; the
    // bins around the pole of the domain converge slowest).
    let test = Chi2::new(
        format!("sphere from inside, r = {r:?}"),
        Domain::sphere(20, 40),
        SHAPE_SAMPLES,
        91,
    )
    .integral_tol(1e-4);
    shape_chi2(test, &s, r).assert_pass();
}

/// The bounding cap (about the direction to their centroid, widened by 5 %)
/// of the points `pts` seen from `r`.
fn cap_of_points(r: Vec3, pts: &[Vec3]) -> Domain {
    let r = r.as_dvec3();
    let centroid = pts.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / pts.len() as f64;
    Domain::bounding_cap(
        (centroid - r).normalize(),
        pts.iter().map(|p| (p.as_dvec3() - r).normalize()),
        0.05,
        20,
        40,
    )
}

/// A test of a mesh or a disk: the outline of the direction density and the
/// projected edges between triangles (where it jumps) cut bins, which the
/// harness integrates on finer grids; the pdf integral is then good to
/// ~1e-4 (measured |∫pdf - 1| ≤ 5.3e-5).
fn outline_test(name: String, domain: Domain, seed: u64) -> Chi2 {
    Chi2::new(name, domain, SHAPE_SAMPLES, seed)
        .sub(8)
        .integral_tol(2e-4)
        .max_bad_per_million(SILHOUETTE_ROUNDING_PER_MILLION)
}

/// A mesh sampled by solid angle wherever that is well conditioned
/// (`EmitterSampling::SolidAngle`; the default, `Auto`, uses area sampling
/// below 0.2 sr).
fn solid_angle_mesh(
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
    indices: Vec<[u32; 3]>,
) -> TriangleMesh {
    let mut m = TriangleMesh::new(positions, normals, uvs, indices);
    m.sampling = quasar::geometry::mesh_solid_angle::EmitterSampling::SolidAngle;
    m
}

/// A unit square of two triangles, tilted; its normal points away from
/// the test point (-0.3, 0.2, 0.1).
fn tilted_square(scale: f32, offset: Vec3) -> Vec<Vec3> {
    let to_world = Affine3A::from_scale_rotation_translation(
        Vec3::splat(scale),
        Quat::from_euler(glam::EulerRot::XYZ, 0.5, -0.3, 0.2),
        Vec3::new(0.4, -0.2, 2.0) + offset,
    );
    [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]
        .iter()
        .map(|&(x, y)| to_world.transform_point3(Vec3::new(x, y, 0.0)))
        .collect()
}

#[test]
fn shape_mesh_rectangle() {
    // Seen obliquely from its emitting side (flip_normals turns it towards
    // r), from mid range (Ω = 0.12 sr, by solid angle) and from close by
    // (Ω = 2.4 sr), for both triangles' windings.
    let r = Vec3::new(-0.3, 0.2, 0.1);
    for (i, (scale, offset)) in [(1.0, Vec3::ZERO), (3.0, Vec3::new(0.0, 0.0, -1.2))]
        .into_iter()
        .enumerate()
    {
        let positions = tilted_square(scale, offset);
        let mesh = solid_angle_mesh(positions.clone(), None, None, vec![[0, 1, 2], [0, 2, 3]]);
        let mut s = shape(ShapeGeometry::Mesh(mesh));
        s.flip_normals = true;
        let test = outline_test(
            format!("mesh: rectangle ×{scale}, r = {r:?}"),
            cap_of_points(r, &positions),
            92 + 10 * i as u64,
        );
        shape_chi2(test, &s, r).assert_pass();
    }
}

#[test]
fn shape_mesh_rectangle_from_behind() {
    // Seen from behind, a flat emitter has nothing to sample (it emits on
    // its front only) and the density of its points is zero.
    let positions = tilted_square(1.0, Vec3::ZERO);
    let mesh = solid_angle_mesh(positions.clone(), None, None, vec![[0, 1, 2], [0, 2, 3]]);
    let s = shape(ShapeGeometry::Mesh(mesh));
    let r = Vec3::new(-0.3, 0.2, 0.1);
    let n = (positions[1] - positions[0]).cross(positions[2] - positions[0]);
    assert!((positions[0] - r).dot(n) > 0.0, "r is behind");
    let mut rng = Pcg32::new(1, 2);
    for _ in 0..1000 {
        assert!(s.sample_from(r, next_2d(&mut rng)).is_none());
    }
    let c = positions.iter().sum::<Vec3>() / 4.0;
    assert_eq!(s.pdf_from(r, c, n.normalize()), 0.0);
}

#[test]
fn shape_mesh_far_rectangle_by_area() {
    // Far enough (Ω ≈ 5e-4 sr < MIN_SOLID_ANGLE) to be sampled by area:
    // the density is area sampling's, both sides count.
    let positions = tilted_square(0.05, Vec3::ZERO);
    let mesh = solid_angle_mesh(positions.clone(), None, None, vec![[0, 1, 2], [0, 2, 3]]);
    let mut s = shape(ShapeGeometry::Mesh(mesh));
    s.flip_normals = true;
    let r = Vec3::new(-0.3, 0.2, 0.1);
    let ShapeGeometry::Mesh(m) = &s.geometry else {
        unreachable!()
    };
    assert!(quasar::geometry::mesh_solid_angle::facing_solid_angles(m, true, r).is_none());
    let test = outline_test(
        format!("mesh: far rectangle, r = {r:?}"),
        cap_of_points(r, &positions),
        112,
    );
    shape_chi2(test, &s, r).assert_pass();
}

#[test]
fn shape_mesh_small_triangle_by_solid_angle() {
    // Just above MIN_SOLID_ANGLE (Ω ≈ 2e-3 sr): the spherical map is
    // still exact to the sampled point's rounding.
    let positions = tilted_square(0.14, Vec3::ZERO);
    let mesh = solid_angle_mesh(positions.clone(), None, None, vec![[0, 2, 1]]);
    let s = shape(ShapeGeometry::Mesh(mesh));
    let r = Vec3::new(-0.3, 0.2, 0.1);
    let ShapeGeometry::Mesh(m) = &s.geometry else {
        unreachable!()
    };
    let (_, total) = quasar::geometry::mesh_solid_angle::facing_solid_angles(m, false, r)
        .expect("by solid angle");
    println!("Ω = {total}");
    assert!(total < 3e-3, "{total}");
    let test = outline_test(
        format!("mesh: small triangle, r = {r:?}"),
        cap_of_points(r, &positions[..3]),
        113,
    );
    shape_chi2(test, &s, r).assert_pass();
}

#[test]
fn shape_mesh_quad_with_vertex_normals() {
    // With vertex normals every triangle is sampled (the side is decided
    // per point), seen here from behind the face winding.
    let positions = tilted_square(1.0, Vec3::ZERO);
    let n = (positions[1] - positions[0])
        .cross(positions[2] - positions[0])
        .normalize();
    // Tilted by about 3° (the face normal itself would be dropped as
    // carrying nothing, `TriangleMesh::new`).
    let normals = vec![(n + 0.05 * n.any_orthonormal_vector()).normalize(); 4];
    let mesh = solid_angle_mesh(
        positions.clone(),
        Some(normals),
        None,
        vec![[0, 1, 2], [0, 2, 3]],
    );
    let s = shape(ShapeGeometry::Mesh(mesh));
    let r = Vec3::new(-0.3, 0.2, 0.1);
    let test = outline_test(
        format!("mesh: quad with vertex normals, r = {r:?}"),
        cap_of_points(r, &positions),
        114,
    );
    shape_chi2(test, &s, r).assert_pass();
}

#[test]
fn shape_mesh_tetrahedron() {
    // A closed irregular tetrahedron: four triangles of different areas;
    // every direction that hits it crosses two of them (front and back),
    // both sampled by area.
    let o = Vec3::new(0.5, -0.3, 2.5);
    let positions = vec![
        o,
        o + Vec3::new(1.2, 0.0, 0.0),
        o + Vec3::new(0.1, 0.9, 0.0),
        o + Vec3::new(0.3, 0.2, 0.7),
    ];
    let indices = vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
    let mesh = solid_angle_mesh(positions.clone(), None, None, indices);
    let s = shape(ShapeGeometry::Mesh(mesh));
    let r = Vec3::new(0.1, 0.2, -0.3);
    let test = outline_test(
        format!("mesh: tetrahedron, r = {r:?}"),
        cap_of_points(r, &positions),
        93,
    );
    shape_chi2(test, &s, r).assert_pass();
}

#[test]
fn shape_mesh_bent_strip() {
    // An open, non-planar strip of five triangles of different areas.
    let positions = vec![
        Vec3::new(-1.0, 0.0, 3.0),
        Vec3::new(-1.0, 0.6, 3.4),
        Vec3::new(-0.2, 0.1, 2.2),
        Vec3::new(0.1, 0.9, 2.8),
        Vec3::new(0.7, -0.2, 3.1),
        Vec3::new(1.2, 1.1, 3.9),
        Vec3::new(0.2, 0.3, 4.5),
    ];
    let indices = vec![[0, 2, 1], [1, 2, 3], [2, 4, 3], [3, 4, 5], [3, 5, 6]];
    let mesh = solid_angle_mesh(positions.clone(), None, None, indices);
    let s = shape(ShapeGeometry::Mesh(mesh));
    let r = Vec3::new(0.0, 0.2, 0.0);
    let test = outline_test(
        format!("mesh: bent strip, r = {r:?}"),
        cap_of_points(r, &positions),
        94,
    );
    shape_chi2(test, &s, r).assert_pass();
}

#[test]
fn shape_disk() {
    // An elliptical disk (non-uniform scale), tilted, seen from both sides:
    // area sampling uses |cos θ|.
    let to_world = Affine3A::from_scale_rotation_translation(
        Vec3::new(0.8, 0.5, 1.0),
        Quat::from_euler(glam::EulerRot::XYZ, -0.7, 0.4, 0.0),
        Vec3::new(0.3, 0.5, 2.0),
    );
    let disk = Disk::new(to_world);
    let s = shape(ShapeGeometry::Disk(disk.clone()));
    let rim: Vec<Vec3> = (0..2000)
        .map(|i| {
            let a = 2.0 * std::f32::consts::PI * i as f32 / 2000.0;
            to_world.transform_point3(Vec3::new(a.cos(), a.sin(), 0.0))
        })
        .collect();
    let sides = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.5, 2.5, 4.0)];
    let centre = to_world.transform_point3(Vec3::ZERO);
    assert!((sides[0] - centre).dot(disk.normal) * (sides[1] - centre).dot(disk.normal) < 0.0);
    for (i, r) in sides.into_iter().enumerate() {
        let test = outline_test(
            format!("disk, r = {r:?}"),
            cap_of_points(r, &rim),
            95 + i as u64,
        );
        shape_chi2(test, &s, r).assert_pass();
    }
}
