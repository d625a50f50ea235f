//! Quasar's BSDFs against Mitsuba 3's own values: each BSDF of the fixture
//! `tests/data/mitsuba_bsdf_values.json` (written by
//! `benchmarks/mitsuba_bsdf_values.py` with Mitsuba 3.9.1, `scalar_rgb`) is
//! loaded from the same XML by Quasar's loader and evaluated at the same
//! direction pairs; `eval` (f cos θo) and `pdf` must agree.
//!
//! Tolerances, relative: GGX models 0.2 % (f32 rounding and the 32² or 128²
//! quadrature of roughplastic's tables, which Quasar computes with its own
//! visible-normal warp); Beckmann models 1 %, because Mitsuba evaluates
//! Smith's G1 with a rational fit (< 0.35 % error per G1, G = G1 G1, and
//! the visible-normal pdf carries one G1) where Quasar uses the exact
//! erf form.

use glam::Vec3;
use quasar::load::mitsuba::{load_scene_str, LoadOptions};
use quasar::scene::bsdf::BsdfContext;
use std::path::Path;

#[test]
fn bsdfs_match_mitsuba() {
    let text = include_str!("data/mitsuba_bsdf_values.json");
    let data: serde_json::Value = serde_json::from_str(text).unwrap();
    let v3 = |v: &serde_json::Value| {
        let a: Vec<f32> = v
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        Vec3::new(a[0], a[1], a[2])
    };
    let ctx = BsdfContext::default();
    let mut failures = Vec::new();
    for entry in data["bsdfs"].as_array().unwrap() {
        let xml = entry["xml"].as_str().unwrap();
        let scene = format!(r#"<scene version="3.0.0"><shape type="sphere">{xml}</shape></scene>"#);
        let loaded = load_scene_str(&scene, Path::new("fixture.xml"), &LoadOptions::default())
            .unwrap_or_else(|e| panic!("{xml}: {e}"));
        let bsdf = &loaded.scene.bsdfs[loaded.scene.shapes[0].bsdf as usize];
        let tol = if xml.contains("ggx") { 2e-3 } else { 1e-2 };
        let (mut worst_f, mut worst_p) = (0.0f64, 0.0f64);
        let pairs = entry["pairs"].as_array().unwrap();
        // Values are compared relative to the largest of the pair and, as a
        // floor, to 1e-3 of the BSDF's largest value over all pairs (deep
        // in a lobe's tail both are rounding noise).
        let peak_f = pairs
            .iter()
            .map(|p| v3(&p[2]).max_element())
            .fold(0.0, f32::max) as f64;
        let peak_p = pairs
            .iter()
            .map(|p| p[3].as_f64().unwrap())
            .fold(0.0, f64::max);
        for p in pairs {
            let (wi, wo, f_ref, pdf_ref) =
                (v3(&p[0]), v3(&p[1]), v3(&p[2]), p[3].as_f64().unwrap());
            let f = bsdf.eval(&ctx, wi, wo);
            let pdf = bsdf.pdf(&ctx, wi, wo) as f64;
            for c in 0..3 {
                let (a, b) = (f[c] as f64, f_ref[c] as f64);
                let e = (a - b).abs() / a.abs().max(b.abs()).max(1e-3 * peak_f).max(1e-12);
                worst_f = worst_f.max(e);
                if e > tol {
                    failures.push(format!(
                        "{xml}\n  wi {wi:?} wo {wo:?}: eval {f:?}, Mitsuba {f_ref:?}"
                    ));
                }
            }
            let e =
                (pdf - pdf_ref).abs() / pdf.abs().max(pdf_ref.abs()).max(1e-3 * peak_p).max(1e-12);
            worst_p = worst_p.max(e);
            if e > tol {
                failures.push(format!(
                    "{xml}\n  wi {wi:?} wo {wo:?}: pdf {pdf}, Mitsuba {pdf_ref}"
                ));
            }
        }
        println!("{xml}\n  max relative difference: eval {worst_f:.2e}, pdf {worst_p:.2e}");
    }
    assert!(
        failures.is_empty(),
        "{} mismatches:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
