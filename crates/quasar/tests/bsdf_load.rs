//! Loading the glossy and layered BSDFs from Mitsuba XML: parameters reach
//! the BSDF, and bad parameters are errors naming the file, line and
//! element.

use glam::{Vec2, Vec3};
use quasar::error::Error;
use quasar::load::mitsuba::{load_scene_str, named_ior, LoadOptions, LoadedScene};
use quasar::scene::bsdf::BsdfContext;
use std::path::Path;

fn load(bsdf: &str) -> Result<LoadedScene, Error> {
    let xml =
        format!("<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n{bsdf}\n</shape>\n</scene>");
    load_scene_str(&xml, Path::new("test.xml"), &LoadOptions::default())
}

/// The error's message, checked to point at line 3 (the BSDF) of test.xml.
fn err(bsdf: &str) -> String {
    match load(bsdf) {
        Ok(_) => panic!("{bsdf}: loaded"),
        Err(e) => {
            let s = e.to_string();
            assert!(s.contains("test.xml") && s.contains(":3"), "{s}");
            s
        }
    }
}

fn albedo(bsdf: &str) -> Vec3 {
    let s = load(bsdf).unwrap();
    s.scene.bsdfs[s.scene.shapes[0].bsdf as usize].albedo(&BsdfContext::default())
}

#[test]
fn every_new_plugin_loads() {
    for b in [
        r#"<bsdf type="roughconductor"/>"#,
        r#"<bsdf type="roughconductor"><string name="distribution" value="GGX"/><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.3"/><string name="material" value="Cr"/></bsdf>"#,
        r#"<bsdf type="roughdielectric"><string name="int_ior" value="Diamond"/></bsdf>"#,
        r#"<bsdf type="thindielectric"><float name="int_ior" value="1.33"/></bsdf>"#,
        r#"<bsdf type="plastic"><boolean name="nonlinear" value="true"/></bsdf>"#,
        r#"<bsdf type="roughplastic"><string name="distribution" value="ggx"/><float name="alpha" value="0.3"/></bsdf>"#,
        r#"<bsdf type="conductor"><rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9, 2.4, 2.1"/></bsdf>"#,
    ] {
        let s = load(b).unwrap_or_else(|e| panic!("{b}: {e}"));
        let bsdf = &s.scene.bsdfs[s.scene.shapes[0].bsdf as usize];
        let smp = bsdf.sample(
            &BsdfContext::default(),
            Vec3::new(0.0, 0.6, 0.8),
            0.5,
            Vec2::splat(0.4),
        );
        assert!(smp.is_some(), "{b}: no sample");
    }
}

#[test]
fn conductor_materials_and_mirror() {
    // Gold reflects red more than blue at normal incidence; "none" and no
    // parameters are the perfect mirror.
    let au = albedo(r#"<bsdf type="conductor"><string name="material" value="Au"/></bsdf>"#);
    assert!(au.x > 0.9 && au.z < 0.5, "{au:?}");
    let rough_au =
        albedo(r#"<bsdf type="roughconductor"><string name="material" value="Au"/></bsdf>"#);
    assert!((rough_au - au).abs().max_element() < 1e-6);
    assert_eq!(albedo(r#"<bsdf type="conductor"/>"#), Vec3::ONE);
    assert_eq!(
        albedo(r#"<bsdf type="roughconductor"><string name="material" value="none"/></bsdf>"#),
        Vec3::ONE
    );
}

#[test]
fn named_iors_are_case_insensitive_and_complete() {
    assert_eq!(named_ior("BK7"), Some(1.5046));
    assert_eq!(named_ior("Water Ice"), Some(1.31));
    // Mitsuba 3.9.1's ior.h has 23 entries.
    let names = [
        "vacuum",
        "helium",
        "hydrogen",
        "air",
        "carbon dioxide",
        "water",
        "acetone",
        "ethanol",
        "carbon tetrachloride",
        "glycerol",
        "benzene",
        "silicone oil",
        "bromine",
        "water ice",
        "fused quartz",
        "pyrex",
        "acrylic glass",
        "polypropylene",
        "bk7",
        "sodium chloride",
        "amber",
        "pet",
        "diamond",
    ];
    assert!(names.iter().all(|n| named_ior(n).is_some()));
    assert!(named_ior("unobtainium").is_none());
}

#[test]
fn bad_parameters_are_errors() {
    let e =
        err(r#"<bsdf type="roughconductor"><string name="distribution" value="phong"/></bsdf>"#);
    assert!(e.contains("phong") && e.contains("ggx"), "{e}");
    let e = err(r#"<bsdf type="roughconductor"><float name="alpha" value="-0.1"/></bsdf>"#);
    assert!(e.contains("alpha"), "{e}");
    let e = err(r#"<bsdf type="roughdielectric"><float name="alpha" value="nan"/></bsdf>"#);
    assert!(e.contains("alpha"), "{e}");
    let e = err(r#"<bsdf type="roughconductor"><float name="alpha_u" value="0.1"/></bsdf>"#);
    assert!(e.contains("alpha_v"), "{e}");
    let e = err(
        r#"<bsdf type="roughconductor"><float name="alpha" value="0.1"/><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.1"/></bsdf>"#,
    );
    assert!(e.contains("not both"), "{e}");
    let e = err(r#"<bsdf type="conductor"><string name="material" value="Unobtainium"/></bsdf>"#);
    assert!(e.contains("Unobtainium") && e.contains("Au"), "{e}");
    let e = err(
        r#"<bsdf type="roughconductor"><string name="material" value="Au"/><rgb name="eta" value="1"/></bsdf>"#,
    );
    assert!(e.contains("not both"), "{e}");
    let e = err(
        r#"<bsdf type="roughplastic"><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.3"/></bsdf>"#,
    );
    assert!(e.contains("anisotropic"), "{e}");
    let e = err(r#"<bsdf type="plastic"><float name="int_ior" value="1.000277"/></bsdf>"#);
    assert!(e.contains("differ"), "{e}");
    let e =
        err(r#"<bsdf type="roughdielectric"><string name="int_ior" value="glass-ish"/></bsdf>"#);
    assert!(e.contains("glass-ish"), "{e}");
    let e = err(r#"<bsdf type="mask"/>"#);
    assert!(e.contains("mask"), "{e}");
}
