//! Goodness-of-fit, normalization, energy and reciprocity tests of the
//! glossy and layered BSDFs (microfacet conductors, dielectrics, plastics).
//!
//! - Chi-square: `sample(wi)` histogrammed over the sphere against `pdf(wi,
//!   ·)` (the harness of `tests/common`), at several roughnesses, both
//!   distributions, anisotropic roughness, and incident angles down to
//!   grazing; each sample's pdf and weight must equal `pdf()` and
//!   `eval() / pdf()`.
//! - Normalization: the pdf integrates over the sphere to the fraction of
//!   samples that were not lost (a microfacet reflection below the horizon
//!   is declined), within 4 binomial standard errors plus the quadrature
//!   error: ≤ 1, and = 1 where nothing is lost.
//! - White furnace: with unit reflectances no BSDF returns more energy than
//!   it receives (the mean sample weight, 4 standard errors); a rough mirror
//!   converges to the smooth mirror as its roughness goes to 0.
//! - Reciprocity: f(wi, wo) / |cos θo| is symmetric for the reflection
//!   lobes; for refraction, radiance transport from wi to wo equals
//!   importance transport from wo to wi (the adjoint BSDF).
//!
//! Everything is seeded and deterministic.

use glam::{DVec3, Vec2, Vec3};
use quasar::sampling::pcg32::Pcg32;
use quasar::scene::bsdf::microfacet::{MicrofacetDistribution, MicrofacetType};
use quasar::scene::bsdf::{
    conductor_ior, Bsdf, BsdfContext, Plastic, RoughConductor, RoughDielectric, RoughPlastic,
    ThinDielectric, TransportMode,
};
use quasar::scene::texture::Texture;

mod common;
use common::*;

/// Number of chi-square tests in this file, for the Bonferroni correction:
/// roughconductor 18 + 6, roughdielectric 19, roughplastic 6, plastic 3.
const CHI2_TEST_COUNT: usize = 52;

/// Samples per chi-square test.
const SAMPLES: usize = 300_000;

use MicrofacetType::{Beckmann, Ggx};

/// A unit direction with cosine `cos` to +z (negative: below), at azimuth
/// `phi` (radians).
fn dir(cos: f32, phi: f32) -> Vec3 {
    let s = (1.0 - cos * cos).max(0.0).sqrt();
    Vec3::new(s * phi.cos(), s * phi.sin(), cos)
}

/// The chi-square test of `bsdf.sample(wi)` against `bsdf.pdf(wi, ·)` over
/// the sphere, for the non-delta lobes. Delta samples are dropped; the
/// non-delta pdf must integrate to the fraction of samples neither delta
/// nor declined, within 4 binomial standard errors plus the quadrature
/// error, and never above 1.
fn bsdf_chi2(name: &str, bsdf: &dyn Bsdf, ctx: BsdfContext, wi: Vec3, seed: u64) -> Chi2Outcome {
    let mut max_pdf_err = 0.0f64;
    let mut max_weight_err = 0.0f64;
    let mut worst_weight = String::new();
    let mut delta = 0usize;
    let test = Chi2::new(
        format!("{name}, wi = {wi:?}"),
        Domain::sphere(20, 40),
        SAMPLES,
        seed,
    )
    .integral_tol(f64::INFINITY)
    .max_bad_per_million(1_000_000);
    let mut outcome = test.run(
        |rng| {
            let u_lobe = rng.next_f32();
            let s = bsdf.sample(&ctx, wi, u_lobe, next_2d(rng))?;
            if s.delta {
                delta += 1;
                return None;
            }
            let pdf = bsdf.pdf(&ctx, wi, s.wo) as f64;
            max_pdf_err = max_pdf_err.max(rel_err(s.pdf as f64, pdf));
            let w = bsdf.eval(&ctx, wi, s.wo) / bsdf.pdf(&ctx, wi, s.wo);
            for c in 0..3 {
                let e = rel_err(s.weight[c] as f64, w[c] as f64);
                if e > max_weight_err {
                    max_weight_err = e;
                    worst_weight =
                        format!("wo = {:?}: weight {:?}, eval/pdf {w:?}", s.wo, s.weight);
                }
            }
            Some(s.wo.as_dvec3())
        },
        |wo| bsdf.pdf(&ctx, wi, wo.as_vec3()) as f64,
    );
    // What was declined (not delta) is lost; the pdf integrates to the
    // rest of the non-delta mass.
    let n = SAMPLES as f64;
    let lost = (outcome.declined - delta) as f64 / n;
    let delta_frac = delta as f64 / n;
    let mass = 1.0 - lost - delta_frac;
    let se = (lost * (1.0 - lost) / n).sqrt() + (delta_frac * (1.0 - delta_frac) / n).sqrt();
    // The midpoint rule on refined sub-grids: measured |error| ≤ 5e-4 on
    // the sharpest lobes tested here (alpha 0.1 at normal incidence).
    let quad_tol = 1e-3;
    if (outcome.integral - mass).abs() > 4.0 * se + quad_tol {
        outcome.failures.push(format!(
            "the pdf integrates to {:.5}, but {:.5} of the samples were kept (± {:.1e})",
            outcome.integral,
            mass,
            4.0 * se + quad_tol
        ));
    }
    if outcome.integral > 1.0 + quad_tol {
        outcome
            .failures
            .push(format!("the pdf integrates to {:.5} > 1", outcome.integral));
    }
    if outcome.zero_pdf > 0 {
        outcome
            .failures
            .push(format!("{} samples where pdf() is 0", outcome.zero_pdf));
    }
    // f32 evaluation of half-vectors at grazing angles: 1e-3 relative.
    if max_pdf_err > 1e-3 {
        outcome.failures.push(format!(
            "sample().pdf differs from pdf() by {max_pdf_err:.2e} (relative)"
        ));
    }
    if max_weight_err > 1e-3 {
        outcome.failures.push(format!(
            "sample().weight differs from eval() / pdf() by {max_weight_err:.2e}: {worst_weight}"
        ));
    }
    outcome.notes.push(format!(
        "lost {:.5}, delta {:.5}, pdf mass {:.5}",
        lost, delta_frac, outcome.integral
    ));
    outcome
}

fn gold_rough(kind: MicrofacetType, au: f32, av: f32) -> RoughConductor {
    let (eta, k) = conductor_ior::lookup("Au").unwrap();
    RoughConductor {
        alpha_u: au.into(),
        alpha_v: av.into(),
        eta: eta.into(),
        k: k.into(),
        ..RoughConductor::mirror(kind, au)
    }
}

const GRAZING: f32 = 0.05;

#[test]
fn chi2_roughconductor() {
    let mut seed = 100;
    let cases = [
        (Ggx, 0.1, 0.1),
        (Ggx, 0.5, 0.5),
        (Beckmann, 0.1, 0.1),
        (Beckmann, 0.5, 0.5),
        (Ggx, 0.1, 0.4),
        (Beckmann, 0.4, 0.1),
    ];
    for (kind, au, av) in cases {
        let b = gold_rough(kind, au, av);
        for cos in [0.9, 0.4, GRAZING] {
            let name = format!("roughconductor {kind:?} αu {au} αv {av}");
            bsdf_chi2(&name, &b, BsdfContext::default(), dir(cos, 0.7), seed).assert_pass();
            seed += 1;
        }
    }
}

#[test]
fn chi2_roughconductor_all_normals() {
    // sample_visible = false: normals drawn from D cos θm.
    let mut seed = 150;
    for (kind, au, av) in [(Ggx, 0.3, 0.3), (Beckmann, 0.3, 0.3), (Ggx, 0.2, 0.5)] {
        let mut b = gold_rough(kind, au, av);
        b.sample_visible = false;
        for cos in [0.8, 0.2] {
            let name = format!("roughconductor (all normals) {kind:?} αu {au} αv {av}");
            bsdf_chi2(&name, &b, BsdfContext::default(), dir(cos, -1.1), seed).assert_pass();
            seed += 1;
        }
    }
}

#[test]
fn chi2_roughdielectric() {
    let mut seed = 200;
    for (kind, au, av) in [(Ggx, 0.2, 0.2), (Beckmann, 0.4, 0.4), (Ggx, 0.1, 0.3)] {
        let mut b = RoughDielectric::new(kind, au, 1.5046, 1.000277);
        b.alpha_v = av.into();
        // Outside, outside grazing, inside, inside beyond the critical
        // angle (total internal reflection on most microfacets).
        for cos in [0.8, GRAZING, -0.9, -0.5] {
            let name = format!("roughdielectric {kind:?} αu {au} αv {av}");
            for mode in [TransportMode::Radiance, TransportMode::Importance] {
                let ctx = BsdfContext {
                    mode,
                    ..BsdfContext::default()
                };
                if mode == TransportMode::Importance && cos != 0.8 {
                    continue;
                }
                bsdf_chi2(&name, &b, ctx, dir(cos, 2.0), seed).assert_pass();
                seed += 1;
            }
        }
    }
    // An air bubble in water (eta < 1) and the widened sampling of all
    // normals.
    let b = RoughDielectric::new(Ggx, 0.3, 1.0, 1.333);
    for cos in [0.7, -0.6] {
        bsdf_chi2(
            "roughdielectric eta < 1",
            &b,
            BsdfContext::default(),
            dir(cos, 0.3),
            seed,
        )
        .assert_pass();
        seed += 1;
    }
    let mut b = RoughDielectric::new(Beckmann, 0.3, 1.5, 1.0);
    b.sample_visible = false;
    for cos in [0.6, -0.7] {
        bsdf_chi2(
            "roughdielectric (all normals)",
            &b,
            BsdfContext::default(),
            dir(cos, 1.0),
            seed,
        )
        .assert_pass();
        seed += 1;
    }
}

#[test]
fn chi2_roughplastic() {
    let mut seed = 300;
    for (kind, alpha, nonlinear) in [(Ggx, 0.1, false), (Beckmann, 0.3, true)] {
        let b = RoughPlastic::with(
            MicrofacetDistribution::new(kind, alpha, alpha, true),
            Texture::from(Vec3::new(0.2, 0.5, 0.8)),
            Texture::from(0.9),
            1.5,
            nonlinear,
        );
        for cos in [0.9, 0.3, GRAZING] {
            let name = format!("roughplastic {kind:?} α {alpha}");
            bsdf_chi2(&name, &b, BsdfContext::default(), dir(cos, -0.4), seed).assert_pass();
            seed += 1;
        }
    }
}

#[test]
fn chi2_plastic() {
    // The diffuse lobe against its pdf (the delta lobe's frequency is
    // checked by `plastic_specular_frequency`).
    let b = Plastic::new(Vec3::new(0.6, 0.3, 0.1), 1.49, 1.000277);
    for (seed, cos) in (350..).zip([1.0, 0.5, GRAZING]) {
        let wi = dir(cos, 0.2);
        bsdf_chi2("plastic", &b, BsdfContext::default(), wi, seed).assert_pass();
    }
}

/// Energy: the mean sample weight (= directional albedo) of `bsdf` from
/// `wi`, with its standard error.
fn albedo(bsdf: &dyn Bsdf, ctx: &BsdfContext, wi: Vec3, n: usize, seed: u64) -> (Vec3, Vec3) {
    let mut rng = Pcg32::new(seed, 11);
    let (mut sum, mut sum2) = (DVec3::ZERO, DVec3::ZERO);
    for _ in 0..n {
        let u_lobe = rng.next_f32();
        if let Some(s) = bsdf.sample(ctx, wi, u_lobe, next_2d(&mut rng)) {
            let w = s.weight.as_dvec3();
            assert!(w.is_finite() && w.min_element() >= 0.0, "{w:?}");
            sum += w;
            sum2 += w * w;
        }
    }
    let mean = sum / n as f64;
    let var = (sum2 / n as f64 - mean * mean).max(DVec3::ZERO);
    (mean.as_vec3(), (var / n as f64).map(f64::sqrt).as_vec3())
}

#[test]
fn white_furnace() {
    let importance = BsdfContext {
        mode: TransportMode::Importance,
        ..BsdfContext::default()
    };
    let white_plastic = Plastic::with(Texture::from(1.0), Texture::from(1.0), 1.5, false);
    let bsdfs: Vec<(String, Box<dyn Bsdf>, f32)> = vec![
        (
            "roughconductor GGX 0.3".into(),
            Box::new(RoughConductor::mirror(Ggx, 0.3)),
            0.0,
        ),
        (
            "roughconductor Beckmann 0.6".into(),
            Box::new(RoughConductor::mirror(Beckmann, 0.6)),
            0.0,
        ),
        (
            "roughdielectric GGX 0.3".into(),
            Box::new(RoughDielectric::new(Ggx, 0.3, 1.5, 1.0)),
            0.0,
        ),
        (
            "roughdielectric Beckmann 0.5".into(),
            Box::new(RoughDielectric::new(Beckmann, 0.5, 1.33, 1.0)),
            0.0,
        ),
        (
            "thindielectric".into(),
            Box::new(ThinDielectric::new(1.5, 1.0)),
            0.0,
        ),
        // Mitsuba's smooth plastic conserves energy only up to the error of
        // the polynomial fits of the diffuse Fresnel reflectance
        // (Egan & Hilgeman / d'Eon & Irving, ≤ 0.6 % here): allowed 1 %.
        ("plastic, white".into(), Box::new(white_plastic), 0.01),
        (
            "roughplastic GGX 0.2, white".into(),
            Box::new(RoughPlastic::with(
                MicrofacetDistribution::new(Ggx, 0.2, 0.2, true),
                Texture::from(1.0),
                Texture::from(1.0),
                1.5,
                false,
            )),
            0.01,
        ),
    ];
    let mut seed = 500;
    for (name, b, slack) in &bsdfs {
        for cos in [1.0, 0.7, 0.3, GRAZING, -0.4, -0.9] {
            let wi = dir(cos, 0.9);
            let (a, se) = albedo(b.as_ref(), &importance, wi, 200_000, seed);
            seed += 1;
            println!("{name}, cos θi {cos}: albedo {a:?} ± {se:?}");
            for c in 0..3 {
                assert!(
                    a[c] <= 1.0 + slack + 4.0 * se[c] + 1e-5,
                    "{name}, cos θi {cos}: albedo {a:?} ± {se:?} exceeds 1"
                );
            }
        }
    }
}

#[test]
fn rough_mirror_converges_to_the_mirror() {
    // Reflectance 1 (eta 0, k 1): as alpha → 0 the albedo → 1 and every
    // sample → the mirror direction (|wo - mirror| ~ alpha).
    let ctx = BsdfContext::default();
    for kind in [Ggx, Beckmann] {
        let mut prev_loss = f32::INFINITY;
        for alpha in [0.3f32, 0.1, 0.01, 1e-3] {
            let b = RoughConductor::mirror(kind, alpha);
            let wi = dir(0.6, 0.5);
            let mirror = Vec3::new(-wi.x, -wi.y, wi.z);
            let mut rng = Pcg32::new(600, 1);
            let (mut sum, mut max_dev) = (0.0f64, 0.0f32);
            let mut devs = Vec::new();
            let n = 50_000;
            for _ in 0..n {
                let u = rng.next_f32();
                if let Some(s) = b.sample(&ctx, wi, u, next_2d(&mut rng)) {
                    sum += s.weight.x as f64;
                    let d = (s.wo - mirror).length();
                    max_dev = max_dev.max(d);
                    devs.push(d);
                }
            }
            devs.sort_by(f32::total_cmp);
            let median = devs[devs.len() / 2];
            let loss = 1.0 - (sum / n as f64) as f32;
            println!(
                "{kind:?} α {alpha}: albedo loss {loss:.2e}, median |wo - mirror| {median:.2e}"
            );
            assert!(
                loss >= -1e-4,
                "{kind:?} α {alpha}: albedo above 1 by {}",
                -loss
            );
            assert!(loss <= prev_loss + 1e-4, "{kind:?} α {alpha}: loss grew");
            assert!(
                median < 2.0 * alpha,
                "{kind:?} α {alpha}: median deviation {median}"
            );
            if alpha <= 1e-3 {
                assert!(
                    loss < 1e-3,
                    "{kind:?}: albedo {} at α = {alpha}",
                    1.0 - loss
                );
            }
            prev_loss = loss;
        }
    }
}

#[test]
fn reciprocity() {
    let mut rng = Pcg32::new(700, 5);
    let reflection: Vec<(&str, Box<dyn Bsdf>)> = vec![
        ("roughconductor GGX", Box::new(gold_rough(Ggx, 0.3, 0.3))),
        (
            "roughconductor Beckmann aniso",
            Box::new(gold_rough(Beckmann, 0.1, 0.4)),
        ),
        (
            "roughdielectric",
            Box::new(RoughDielectric::new(Ggx, 0.25, 1.5, 1.0)),
        ),
        (
            "plastic",
            Box::new(Plastic::new(Vec3::new(0.5, 0.2, 0.8), 1.5, 1.0)),
        ),
        (
            "roughplastic",
            Box::new(RoughPlastic::new(
                Beckmann,
                0.2,
                Vec3::new(0.5, 0.2, 0.8),
                1.5,
                1.0,
            )),
        ),
    ];
    let ctx = BsdfContext::default();
    let importance = BsdfContext {
        mode: TransportMode::Importance,
        ..BsdfContext::default()
    };
    let mut checked = 0;
    for (name, b) in &reflection {
        for _ in 0..2000 {
            let a = warp_sphere(next_2d(&mut rng));
            let mut c = warp_sphere(next_2d(&mut rng));
            // Reflection pairs (same side), then for the dielectric also
            // transmission pairs.
            if a.z * c.z < 0.0 && !name.starts_with("roughdielectric") {
                c.z = -c.z;
            }
            if a.z.abs() < 1e-3 || c.z.abs() < 1e-3 {
                continue;
            }
            let (f_ac, f_ca) = if a.z * c.z > 0.0 {
                (
                    b.eval(&ctx, a, c) / c.z.abs(),
                    b.eval(&ctx, c, a) / a.z.abs(),
                )
            } else {
                // Transmission: the radiance BSDF from a to c is the
                // importance BSDF from c to a.
                (
                    b.eval(&ctx, a, c) / c.z.abs(),
                    b.eval(&importance, c, a) / a.z.abs(),
                )
            };
            for k in 0..3 {
                let (x, y) = (f_ac[k] as f64, f_ca[k] as f64);
                assert!(
                    (x - y).abs() <= 1e-3 * x.abs().max(y.abs()) + 1e-6,
                    "{name}: f({a:?}, {c:?}) = {x}, f({c:?}, {a:?}) = {y}"
                );
            }
            if f_ac.max_element() > 0.0 {
                checked += 1;
            }
        }
    }
    assert!(checked > 4000, "only {checked} non-zero pairs");
}

fn warp_sphere(u: Vec2) -> Vec3 {
    quasar::sampling::warp::square_to_uniform_sphere(u)
}

#[test]
fn thindielectric_lobes() {
    // Reflection frequency = 2R / (1 + R) (binomial, 4 standard errors),
    // transmission undeviated, weights 1, from both sides.
    let b = ThinDielectric::new(1.5, 1.0);
    let ctx = BsdfContext::default();
    let mut rng = Pcg32::new(800, 2);
    for cos in [1.0f32, 0.5, 0.1, -0.3, -0.95] {
        let wi = dir(cos, 1.3);
        let r = b.reflectance(cos) as f64;
        let n = 100_000;
        let mut reflected = 0;
        for _ in 0..n {
            let u = rng.next_f32();
            let s = b.sample(&ctx, wi, u, next_2d(&mut rng)).unwrap();
            assert!(s.delta && s.weight == Vec3::ONE && s.eta == 1.0);
            if s.wo.z * wi.z > 0.0 {
                reflected += 1;
                assert_eq!(s.wo, Vec3::new(-wi.x, -wi.y, wi.z));
            } else {
                assert_eq!(s.wo, -wi);
            }
        }
        let sigma = (n as f64 * r * (1.0 - r)).sqrt();
        assert!(
            (reflected as f64 - n as f64 * r).abs() <= 4.0 * sigma + 1.0,
            "cos {cos}: reflected {reflected}, expected {}",
            n as f64 * r
        );
    }
}

#[test]
fn plastic_specular_frequency() {
    // The delta lobe is chosen with the probability the pdf leaves to it.
    let b = Plastic::new(Vec3::new(0.6, 0.3, 0.1), 1.49, 1.000277);
    let ctx = BsdfContext::default();
    let mut rng = Pcg32::new(810, 2);
    for cos in [1.0f32, 0.5, GRAZING] {
        let wi = dir(cos, 0.2);
        // pdf of the diffuse lobe at the pole: (1 - p_spec) / π.
        let p_spec = 1.0 - b.pdf(&ctx, wi, Vec3::Z) as f64 * std::f64::consts::PI;
        let n = 100_000;
        let mut delta = 0;
        for _ in 0..n {
            let u = rng.next_f32();
            if let Some(s) = b.sample(&ctx, wi, u, next_2d(&mut rng)) {
                if s.delta {
                    delta += 1;
                    assert!((s.pdf as f64 - p_spec).abs() < 1e-5);
                }
            }
        }
        let sigma = (n as f64 * p_spec * (1.0 - p_spec)).sqrt();
        assert!((delta as f64 - n as f64 * p_spec).abs() <= 4.0 * sigma + 1.0);
    }
}
