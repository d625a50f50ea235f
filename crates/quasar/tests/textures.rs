//! Tests of textures, uv coordinates and spectra against values measured
//! with Mitsuba 3.9.1 (scalar_rgb, Python): `bitmap` with every filter and
//! wrap mode, sRGB decoding and `raw`, `to_uv`; `checkerboard`; the uv
//! coordinates of the built-in shapes at ray hits; `<spectrum>` to RGB for
//! reflectances and emitters. Plus bad input naming the element.

use glam::{Vec2, Vec3};
use quasar::geometry::Ray;
use quasar::load::{load_scene_str, LoadOptions};
use quasar::scene::bsdf::BsdfContext;
use quasar::scene::spectrum::{spectrum_to_rgb, SpectrumUse};
use quasar::scene::texture::{Checkerboard, Texture, UvTransform};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("quasar-textures-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The 4×3 8-bit RGB PNG of the measurements: texel (x, y) = (60x + 10,
/// 100y + 20, (37x + 91y) mod 256).
fn write_probe_png() -> PathBuf {
    // One file per call: tests run in parallel and must not read a file
    // another is writing.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = tmp(&format!("probe{k}.png"));
    let mut bytes = Vec::new();
    for y in 0..3u32 {
        for x in 0..4u32 {
            bytes.extend([
                (x * 60 + 10) as u8,
                (y * 100 + 20) as u8,
                ((x * 37 + y * 91) % 256) as u8,
            ]);
        }
    }
    image::RgbImage::from_raw(4, 3, bytes)
        .unwrap()
        .save(&path)
        .unwrap();
    path
}

/// The uv points of the measurements.
const UVS: [[f32; 2]; 9] = [
    [0.1, 0.1],
    [0.5, 0.5],
    [0.9, 0.2],
    [-0.3, 0.4],
    [1.3, 1.7],
    [0.125, 0.1666667],
    [0.0, 0.0],
    [0.99, 0.99],
    [-1.2, -0.05],
];

/// `mitsuba.load_dict({'type': 'bitmap', 'filename': <probe.png>,
/// 'filter_type': F, 'wrap_mode': W, 'raw': R}).eval(si)` with `si.uv` at
/// [`UVS`], keyed "F-W-R"; "to_uv" is bilinear/repeat with `to_uv =
/// ScalarTransform4f().scale([2, 3, 1]).translate([0.1, 0.2, 0])`;
/// "checker" a checkerboard of (0.1, 0.2, 0.3) / (0.9, 0.8, 0.7) with
/// `to_uv` scale 8.
#[rustfmt::skip]
const MITSUBA_TEXTURES: &[(&str, &[[f32; 3]; 9])] = &[
    ("bilinear-repeat-False", &[[0.054223537, 0.14873502, 0.097287975], [0.14223698, 0.18782076, 0.29606128], [0.46372962, 0.025077937, 0.18296023], [0.31073487, 0.13357316, 0.33708537], [0.043782815, 0.5045447, 0.454714], [0.0030352697, 0.0069954176, 1.0912357e-08], [0.25897658, 0.36134452, 0.16131127], [0.27945185, 0.38260543, 0.15968476], [0.42741078, 0.4676492, 0.054553226]]),
    ("bilinear-repeat-True", &[[0.10980394, 0.2352941, 0.16619608], [0.3921569, 0.47058827, 0.57450986], [0.6745099, 0.11764706, 0.42745104], [0.5803922, 0.35294122, 0.5835295], [0.20392154, 0.70588255, 0.6725492], [0.039215688, 0.07843142, 3.7223685e-08], [0.39215687, 0.47058827, 0.32352942], [0.42039213, 0.49411768, 0.326011], [0.67450976, 0.5882353, 0.20313725]]),
    ("bilinear-mirror-False", &[[0.00303527, 0.006995399, 0.0], [0.14223698, 0.18782076, 0.29606128], [0.51491785, 0.025077937, 0.20212671], [0.043782834, 0.13357316, 0.13162614], [0.31073493, 0.07932547, 0.23360139], [0.0030352697, 0.0069954176, 1.0912357e-08], [0.00303527, 0.006995399, 0.0], [0.51491785, 0.71569353, 0.018500237], [0.42741078, 0.006995399, 0.13181604]]),
    ("bilinear-mirror-True", &[[0.039215688, 0.078431375, 0.0], [0.3921569, 0.47058827, 0.57450986], [0.74509805, 0.11764706, 0.47098044], [0.20392159, 0.35294122, 0.35137257], [0.58039224, 0.23529398, 0.4764705], [0.039215688, 0.07843142, 3.7223685e-08], [0.039215688, 0.078431375, 0.0], [0.74509805, 0.86274517, 0.14509805], [0.67450976, 0.078431375, 0.3917647]]),
    ("bilinear-clamp-False", &[[0.00303527, 0.006995399, 0.0], [0.14223698, 0.18782076, 0.29606128], [0.51491785, 0.025077937, 0.20212671], [0.00303527, 0.13357316, 0.0732316], [0.51491785, 0.7156936, 0.018500237], [0.0030352697, 0.0069954176, 1.0912357e-08], [0.00303527, 0.006995399, 0.0], [0.51491785, 0.71569353, 0.018500237], [0.00303527, 0.006995399, 0.0]]),
    ("bilinear-clamp-True", &[[0.039215688, 0.078431375, 0.0], [0.3921569, 0.47058827, 0.57450986], [0.74509805, 0.11764706, 0.47098044], [0.039215688, 0.35294122, 0.24980395], [0.74509805, 0.8627451, 0.14509805], [0.039215688, 0.07843142, 3.7223685e-08], [0.039215688, 0.078431375, 0.0], [0.74509805, 0.86274517, 0.14509805], [0.039215688, 0.078431375, 0.0]]),
    ("nearest-repeat-False", &[[0.00303527, 0.006995399, 0.0], [0.22322789, 0.18782076, 0.37626213], [0.51491785, 0.006995399, 0.15896088], [0.22322789, 0.18782076, 0.37626213], [0.061246067, 0.7156936, 0.7083759], [0.00303527, 0.006995399, 0.0], [0.00303527, 0.006995399, 0.0], [0.51491785, 0.7156936, 0.018500237], [0.51491785, 0.7156936, 0.018500237]]),
    ("nearest-repeat-True", &[[0.039215688, 0.078431375, 0.0], [0.50980395, 0.47058827, 0.64705884], [0.74509805, 0.078431375, 0.43529415], [0.50980395, 0.47058827, 0.64705884], [0.27450982, 0.86274517, 0.8588236], [0.039215688, 0.078431375, 0.0], [0.039215688, 0.078431375, 0.0], [0.74509805, 0.86274517, 0.14509805], [0.74509805, 0.86274517, 0.14509805]]),
    ("nearest-mirror-False", &[[0.00303527, 0.006995399, 0.0], [0.22322789, 0.18782076, 0.37626213], [0.51491785, 0.006995399, 0.15896088], [0.061246067, 0.18782076, 0.21586041], [0.22322789, 0.006995399, 0.0684782], [0.00303527, 0.006995399, 0.0], [0.00303527, 0.006995399, 0.0], [0.51491785, 0.7156936, 0.018500237], [0.51491785, 0.006995399, 0.15896088]]),
    ("nearest-mirror-True", &[[0.039215688, 0.078431375, 0.0], [0.50980395, 0.47058827, 0.64705884], [0.74509805, 0.078431375, 0.43529415], [0.27450982, 0.47058827, 0.5019608], [0.50980395, 0.078431375, 0.2901961], [0.039215688, 0.078431375, 0.0], [0.039215688, 0.078431375, 0.0], [0.74509805, 0.86274517, 0.14509805], [0.74509805, 0.078431375, 0.43529415]]),
    ("nearest-clamp-False", &[[0.00303527, 0.006995399, 0.0], [0.22322789, 0.18782076, 0.37626213], [0.51491785, 0.006995399, 0.15896088], [0.00303527, 0.18782076, 0.10461656], [0.51491785, 0.7156936, 0.018500237], [0.00303527, 0.006995399, 0.0], [0.00303527, 0.006995399, 0.0], [0.51491785, 0.7156936, 0.018500237], [0.00303527, 0.006995399, 0.0]]),
    ("nearest-clamp-True", &[[0.039215688, 0.078431375, 0.0], [0.50980395, 0.47058827, 0.64705884], [0.74509805, 0.078431375, 0.43529415], [0.039215688, 0.47058827, 0.35686275], [0.74509805, 0.86274517, 0.14509805], [0.039215688, 0.078431375, 0.0], [0.039215688, 0.078431375, 0.0], [0.74509805, 0.86274517, 0.14509805], [0.039215688, 0.078431375, 0.0]]),
    ("to_uv", &[[0.07744425, 0.57395387, 0.51473016], [0.02049852, 0.14873526, 0.11243253], [0.25897655, 0.02507796, 0.10629422], [0.20702969, 0.66290635, 0.09977609], [0.4274108, 0.5045447, 0.2182947], [0.1098406, 0.14873473, 0.12596732], [0.02049851, 0.34618267, 0.2585813], [0.015841661, 0.29867458, 0.21133167], [0.4274108, 0.16069695, 0.4671376]]),
    ("checker", &[[0.1, 0.2, 0.3], [0.1, 0.2, 0.3], [0.9, 0.8, 0.7], [0.9, 0.8, 0.7], [0.9, 0.8, 0.7], [0.1, 0.2, 0.3], [0.1, 0.2, 0.3], [0.1, 0.2, 0.3], [0.9, 0.8, 0.7]]),
];

/// The reflectance a diffuse BSDF built by the loader has at `uv`.
fn reflectance(xml_texture: &str) -> impl Fn(Vec2) -> Vec3 {
    let xml = format!(
        r#"<scene version="3.0.0"><shape type="sphere"><bsdf type="diffuse">{xml_texture}</bsdf></shape></scene>"#
    );
    let loaded = load_scene_str(&xml, "t.xml".as_ref(), &LoadOptions::default()).unwrap();
    let bsdf = loaded.scene.bsdfs[0].clone();
    move |uv| {
        let ctx = BsdfContext {
            uv,
            ..Default::default()
        };
        bsdf.eval(&ctx, Vec3::Z, Vec3::Z) * std::f32::consts::PI
    }
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol
}

#[test]
fn bitmap_and_checkerboard_lookups_match_mitsuba() {
    let png = write_probe_png();
    for &(key, want) in MITSUBA_TEXTURES {
        let texture = match key {
            "checker" => r#"<texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.1, 0.2, 0.3"/><rgb name="color1" value="0.9, 0.8, 0.7"/>
                <transform name="to_uv"><scale x="8" y="8"/></transform></texture>"#
                .to_string(),
            "to_uv" => format!(
                r#"<texture type="bitmap" name="reflectance"><string name="filename" value="{}"/>
                <transform name="to_uv"><translate x="0.1" y="0.2"/><scale x="2" y="3"/></transform></texture>"#,
                png.display()
            ),
            _ => {
                let mut parts = key.split('-');
                let (filter, wrap, raw) = (
                    parts.next().unwrap(),
                    parts.next().unwrap(),
                    parts.next().unwrap().to_lowercase(),
                );
                format!(
                    r#"<texture type="bitmap" name="reflectance"><string name="filename" value="{}"/>
                    <string name="filter_type" value="{filter}"/><string name="wrap_mode" value="{wrap}"/>
                    <boolean name="raw" value="{raw}"/></texture>"#,
                    png.display()
                )
            }
        };
        let eval = reflectance(&texture);
        for (uv, w) in UVS.iter().zip(want.iter()) {
            let got = eval(Vec2::from(*uv));
            assert!(
                close(got, Vec3::from(*w), 2e-6),
                "{key} at uv {uv:?}: {got} against Mitsuba's {w:?}"
            );
        }
    }
}

#[test]
fn eval_1_of_a_bitmap_is_its_luminance() {
    // Mitsuba 3.9.1: bitmap(probe.png, raw, nearest).eval_1 at uv (0.9, 0.2)
    // = 0.24596648, the luminance of (0.745098, 0.0784314, 0.435294).
    let t = Texture::Bitmap(std::sync::Arc::new(
        quasar::scene::texture::BitmapTexture::new(
            1,
            1,
            vec![[0.745098, 0.0784314, 0.435294]],
            quasar::scene::texture::FilterType::Nearest,
            quasar::scene::texture::WrapMode::Repeat,
            UvTransform::IDENTITY,
        ),
    ));
    assert!((t.eval_1(Vec2::new(0.9, 0.2)) - 0.24596648).abs() < 1e-6);
    assert!((Texture::from(Vec3::new(0.2, 0.4, 0.9)).eval_1(Vec2::ZERO) - 0.5).abs() < 1e-6);
}

#[test]
fn referenced_textures_are_shared() {
    let png = write_probe_png();
    let xml = format!(
        r#"<scene version="3.0.0">
        <texture type="bitmap" id="t"><string name="filename" value="{}"/></texture>
        <shape type="sphere"><bsdf type="diffuse"><ref name="reflectance" id="t"/></bsdf></shape>
        <shape type="disk"><bsdf type="diffuse"><ref name="reflectance" id="t"/></bsdf></shape>
        </scene>"#,
        png.display()
    );
    let loaded = load_scene_str(&xml, "t.xml".as_ref(), &LoadOptions::default()).unwrap();
    assert_eq!(loaded.scene.bsdfs.len(), 2);
    let ctx = BsdfContext {
        uv: Vec2::new(0.3, 0.6),
        ..Default::default()
    };
    let a = loaded.scene.bsdfs[0].eval(&ctx, Vec3::Z, Vec3::Z);
    let b = loaded.scene.bsdfs[1].eval(&ctx, Vec3::Z, Vec3::Z);
    assert_eq!(a, b);
    assert!(a.max_element() > 0.0);
}

#[test]
fn checkerboard_mean_and_max() {
    let c = Texture::Checkerboard(Checkerboard {
        color0: Vec3::new(1.0, 0.0, 0.5),
        color1: Vec3::new(0.0, 1.0, 0.5),
        to_uv: UvTransform::IDENTITY,
    });
    assert_eq!(c.mean(), Vec3::new(0.5, 0.5, 0.5));
    assert_eq!(c.max_value(), 1.0);
    assert!(!c.is_constant());
    // The mean of eval over [0, 1]² on a fine grid is the mean.
    let n = 200;
    let mut acc = Vec3::ZERO;
    for j in 0..n {
        for i in 0..n {
            acc += c.eval(Vec2::new(
                (i as f32 + 0.5) / n as f32,
                (j as f32 + 0.5) / n as f32,
            ));
        }
    }
    assert!(close(acc / (n * n) as f32, c.mean(), 1e-4));
}

/// A ray (origin, direction) and the uv Mitsuba reports at its hit.
type UvHit = ([f32; 3], [f32; 3], [f32; 2]);

/// Ray hits on Mitsuba's shapes, `scene.ray_intersect(Ray3f(o, d)).uv`
/// (Mitsuba 3.9.1): (origin, direction, uv). Shapes as Mitsuba XML.
#[rustfmt::skip]
const MITSUBA_SHAPE_UVS: &[(&str, &[UvHit])] = &[
    (
        r#"<shape type="sphere"><point name="center" x="0.5" y="0" z="0"/><float name="radius" value="2"/></shape>"#,
        &[
        ([0.3, 0.4, 5.0], [0.0, 0.0, -1.0], [0.3237918, 0.07178314]),
        ([5.0, 0.3, 0.2], [-1.0, 0.0, 0.0], [0.02408535, 0.4681157]),
        ([0.2, -5.0, 0.3], [0.0, 1.0, 0.0], [0.7257599, 0.4520726]),
        ([-0.3, 0.2, -5.0], [0.0, 0.0, 1.0], [0.4610104, 0.8647219]),
        ([-5.0, 0.1, -0.4], [1.0, 0.0, 0.0], [0.4918746, 0.5640942]),
        ([0.1, 5.0, -0.2], [0.0, -1.0, 0.0], [0.2822108, 0.5318843])],
    ),
    (
        r#"<shape type="rectangle"/>"#,
        &[
        ([0.3, 0.4, 5.0], [0.0, 0.0, -1.0], [0.65, 0.7]),
        ([-0.3, 0.2, -5.0], [0.0, 0.0, 1.0], [0.35, 0.6])],
    ),
    (
        r#"<shape type="rectangle"><transform name="to_world"><scale value="2"/><rotate x="1" angle="-90"/></transform></shape>"#,
        &[
        ([0.2, -5.0, 0.3], [0.0, 1.0, 0.0], [0.5500001, 0.425]),
        ([0.1, 5.0, -0.2], [0.0, -1.0, 0.0], [0.525, 0.55])],
    ),
    (
        r#"<shape type="disk"/>"#,
        &[
        ([0.3, 0.4, 5.0], [0.0, 0.0, -1.0], [0.5000001, 0.1475837]),
        ([-0.3, 0.2, -5.0], [0.0, 0.0, 1.0], [0.3605551, 0.4064164])],
    ),
    (
        r#"<shape type="cube"/>"#,
        &[
        ([0.3, 0.4, 5.0], [0.0, 0.0, -1.0], [0.7, 0.65]),
        ([5.0, 0.3, 0.2], [-1.0, 0.0, 0.0], [0.65, 0.4]),
        ([0.2, -5.0, 0.3], [0.0, 1.0, 0.0], [0.65, 0.6]),
        ([-0.3, 0.2, -5.0], [0.0, 0.0, 1.0], [0.4, 0.35]),
        ([-5.0, 0.1, -0.4], [1.0, 0.0, 0.0], [0.55, 0.3]),
        ([0.1, 5.0, -0.2], [0.0, -1.0, 0.0], [0.45, 0.6])],
    ),
];

#[test]
fn shape_uvs_match_mitsuba() {
    for &(shape, hits) in MITSUBA_SHAPE_UVS {
        let xml = format!(r#"<scene version="3.0.0">{shape}</scene>"#);
        let loaded = load_scene_str(&xml, "t.xml".as_ref(), &LoadOptions::default()).unwrap();
        for &(o, d, uv) in hits {
            let ray = Ray::new(Vec3::from(o), Vec3::from(d));
            let its = loaded
                .scene
                .intersect(&ray)
                .unwrap_or_else(|| panic!("{shape}: no hit from {o:?}"));
            let got = its.hit.uv;
            assert!(
                (got - Vec2::from(uv)).abs().max_element() < 1e-5,
                "{shape} from {o:?}: uv {got} against Mitsuba's {uv:?}"
            );
        }
    }
}

/// `<spectrum name=... value=...>` as Mitsuba 3.9.1 (scalar_rgb) loads it,
/// read back with `mitsuba.traverse`: (value, as a diffuse reflectance, as
/// a point light's intensity).
#[rustfmt::skip]
const MITSUBA_SPECTRA: &[(&str, [f32; 3], [f32; 3])] = &[
    ("400:0.1, 500:0.8, 600:0.3, 700:0.9", [0.284288, 0.61385, 0.46843], [0.386138, 0.578101, 0.415127]),
    // Out of gamut: a reflectance is clipped to [0, 1], an emitter only below 0.
    ("400:2, 500:3, 700:2", [1.0, 1.0, 1.0], [2.7422, 2.69974, 2.25917]),
    ("400:0, 450:0, 451:1, 470:1, 471:0, 700:0", [0.000979432, 0.0, 0.375481], [0.000728415, 0.0, 0.317985]),
    ("400:3, 700:2", [1.0, 1.0, 1.0], [2.65877, 2.39384, 2.59663]),
];

#[test]
fn spectra_to_rgb_match_mitsuba() {
    for &(value, refl, emit) in MITSUBA_SPECTRA {
        let r = reflectance(&format!(
            r#"<spectrum name="reflectance" value="{value}"/>"#
        ))(Vec2::ZERO);
        assert!(
            close(r, Vec3::from(refl), 2e-5),
            "{value}: reflectance {r} vs {refl:?}"
        );
        let xml = format!(
            r#"<scene version="3.0.0"><emitter type="point"><spectrum name="intensity" value="{value}"/>
            <point name="position" x="0" y="0" z="1"/></emitter></scene>"#
        );
        let loaded = load_scene_str(&xml, "t.xml".as_ref(), &LoadOptions::default()).unwrap();
        let ctx = loaded.scene.light_context();
        let s = loaded.scene.lights[0]
            .sample_li(&ctx, Vec3::ZERO, Vec2::ZERO)
            .unwrap();
        let tol = 2e-5 * Vec3::from(emit).max_element().max(1.0);
        assert!(
            close(s.radiance, Vec3::from(emit), tol),
            "{value}: intensity {} vs {emit:?}",
            s.radiance
        );
    }
    // Unbounded non-emissive parameters (Mitsuba's roughconductor eta, k):
    // D65-weighted, not clipped above 1.
    for (pairs, want) in [
        (
            vec![(400.0, 1.5), (700.0, 2.5)],
            [2.29716, 1.97609, 1.62841],
        ),
        (
            vec![(400.0, 3.0), (700.0, 2.0)],
            [2.18188, 2.52281, 2.84869],
        ),
        (
            vec![(400.0, 0.2), (700.0, 0.5)],
            [0.440313, 0.342888, 0.239794],
        ),
    ] {
        let got = spectrum_to_rgb(&pairs, SpectrumUse::Unbounded);
        assert!(
            close(got, Vec3::from(want), 5e-5),
            "{pairs:?}: {got} vs {want:?}"
        );
    }
    // A spectrum file holding the first spectrum.
    let file = tmp("s.spd");
    std::fs::write(&file, "# comment\n400 0.1\n500 0.8\n\n600 0.3\n700 0.9\n").unwrap();
    let r = reflectance(&format!(
        r#"<spectrum name="reflectance" filename="{}"/>"#,
        file.display()
    ))(Vec2::ZERO);
    assert!(close(r, Vec3::new(0.284288, 0.61385, 0.46843), 2e-5), "{r}");
    // One value or three in <rgb>.
    let r = reflectance(r#"<rgb name="reflectance" value="0.25"/>"#)(Vec2::ZERO);
    assert!(close(r, Vec3::splat(0.25), 1e-6));
}

fn load_error(xml: &str) -> String {
    match load_scene_str(xml, "bad.xml".as_ref(), &LoadOptions::default()) {
        Ok(_) => panic!("loaded: {xml}"),
        Err(e) => {
            assert!(e.is_bad_input(), "{e}");
            e.to_string()
        }
    }
}

#[test]
fn bad_texture_input_is_an_error_naming_the_element() {
    let bsdf = |t: &str| {
        format!(
            r#"<scene version="3.0.0"><shape type="sphere"><bsdf type="diffuse">{t}</bsdf></shape></scene>"#
        )
    };
    let e = load_error(&bsdf(
        r#"<texture type="bitmap" name="reflectance"><string name="filename" value="missing.png"/></texture>"#,
    ));
    assert!(
        e.contains("bad.xml:1") && e.contains("missing.png") && e.contains("bitmap"),
        "{e}"
    );
    let png = write_probe_png();
    let e = load_error(&bsdf(&format!(
        r#"<texture type="bitmap" name="reflectance"><string name="filename" value="{}"/>
        <string name="wrap_mode" value="wrap"/></texture>"#,
        png.display()
    )));
    assert!(e.contains("wrap_mode") && e.contains("'wrap'"), "{e}");
    let e = load_error(&bsdf(&format!(
        r#"<texture type="bitmap" name="reflectance"><string name="filename" value="{}"/>
        <string name="filter_type" value="trilinear"/></texture>"#,
        png.display()
    )));
    assert!(e.contains("filter_type"), "{e}");
    let e = load_error(&bsdf(r#"<texture type="voronoi" name="reflectance"/>"#));
    assert!(e.contains("voronoi"), "{e}");
    let e = load_error(&bsdf(
        r#"<spectrum name="reflectance" value="400:0.5, 300:0.2"/>"#,
    ));
    assert!(e.contains("increase"), "{e}");
}
