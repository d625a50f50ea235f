//! The light sampler (`light_sampler = skip-constant | uniform | power`):
//! every choice is unbiased, and uniform choice does not starve a weak
//! light close to what it lights (the failure of choosing by power that
//! Veach's MIS scene shows); leaving a constant environment to BSDF
//! sampling (`skip-constant`, the default) agrees with uniform choice and
//! has lower variance, also without MIS and with the sky the only light;
//! taking every delta light at each vertex (`delta_lights = all`, the
//! default with up to four) agrees with choosing among them and has lower
//! variance; so does an environment map's MIS compensation against its
//! full density, which direct lighting by light samples alone still gets.
//!
//! The scene of the first test: a floor lit from far above by a large rectangle
//! (3,000× the power of the other light, but a tenth of its irradiance
//! below it) and, close to the floor, a small sphere, which is what lights
//! most of the pixels.
//!
//! "Unbiased": the two images agree, whole-image mean within 3 standard
//! errors and every 8×8 block within 4 (independent seeds, standard errors
//! from the films' per-pixel variance). "Not starved": the summed
//! per-pixel variance of the floor by power is more than 10× that of
//! uniform choice (measured: about 350×).

use quasar::film::Film;
use quasar::load::{load_scene_str, LoadOptions, LoadedScene};

mod film_stats;
use film_stats::{deviation, render_independent};

const BLOCK: usize = 8;

const SCENE: &str = r#"<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world">
            <lookat origin="0, 3, 3" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="32"/>
            <integer name="height" value="32"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="3"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="10"/>
            <rotate x="1" angle="90"/>
            <translate y="400"/>
        </transform>
        <emitter type="area"><rgb name="radiance" value="100"/></emitter>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="1" z="0"/>
        <float name="radius" value="0.1"/>
        <emitter type="area"><rgb name="radiance" value="100"/></emitter>
    </shape>
</scene>"#;

fn scene() -> LoadedScene {
    load_scene_str(SCENE, "light_sampler.xml".as_ref(), &LoadOptions::default()).unwrap()
}

fn run(scene: &mut LoadedScene, sampler: &str, integrator: &str, spp: u32, seed: u64) -> Film {
    let mut it = quasar::integrator::Integrator::with_name(integrator, &scene.integrator).unwrap();
    it.set("light_sampler", sampler).unwrap();
    if integrator == "path" {
        // One light chosen a vertex: the choice is what this test is about.
        it.set("light_samples", "one").unwrap();
    }
    scene.integrator = it;
    render_independent(scene, spp, seed)
}

/// Σ of the channel-mean variance of the pixel mean over the pixels where
/// the camera sees the floor (mean below 1 in `uniform`): a pixel the
/// sphere covers in part has the variance of its coverage, which no light
/// sampler changes.
fn floor_variance(film: &Film, uniform: &Film) -> f64 {
    film.pixels
        .iter()
        .zip(&uniform.pixels)
        .filter(|(_, u)| u.mean().max_element() < 1.0)
        .map(|(p, _)| {
            let v = p.variance_of_mean();
            (v.x + v.y + v.z) as f64 / 3.0
        })
        .sum()
}

#[test]
fn uniform_and_power_agree_and_uniform_does_not_starve_the_weak_light() {
    let mut s = scene();
    for integrator in ["path", "direct"] {
        let uniform = run(&mut s, "uniform", integrator, 1024, 1);
        let power = run(&mut s, "power", integrator, 1024, 2);
        let (whole, block) = deviation(&power, &uniform, BLOCK);
        let ratio = floor_variance(&power, &uniform) / floor_variance(&uniform, &uniform);
        eprintln!(
            "{integrator}: power - uniform {whole:+.2} SE, worst block {block:.2} SE; \
             variance power / uniform {ratio:.1}"
        );
        assert!(
            whole.abs() < 3.0 && block < 4.0,
            "{integrator}: the light samplers disagree: {whole:+.2} SE, block {block:.2} SE"
        );
        assert!(
            ratio > 10.0,
            "{integrator}: power choice should starve the near light: variance ratio {ratio:.2}"
        );
    }
}

#[test]
fn the_default_is_uniform_without_a_constant_environment_and_bad_names_are_errors() {
    let s = scene();
    let p = s
        .scene
        .light_selection(quasar::scene::light::LightSampler::Power);
    let u = s
        .scene
        .light_selection(quasar::scene::light::LightSampler::default());
    // Far rectangle: 100 · 400 m² · π; sphere: 100 · 4π 0.1² · π.
    assert!(p.pmf(0) > 0.999 && (u.pmf(0) - 0.5).abs() < 1e-6);
    let mut it = quasar::integrator::Integrator::default();
    let err = it.set("light_sampler", "bvh").unwrap_err();
    assert!(err.contains("skip-constant, uniform or power"), "{err}");
}

/// The path integrator of `max_depth` segments and a 32 × 32 camera of
/// field of view `fov` at `origin` looking at `target` (XML).
fn path_and_camera(max_depth: u32, fov: u32, origin: &str, target: &str) -> String {
    format!(
        r#"<integrator type="path"><integer name="max_depth" value="{max_depth}"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="{fov}"/>
        <transform name="to_world">
            <lookat origin="{origin}" target="{target}" up="0, 1, 0"/>
        </transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="32"/>
            <integer name="height" value="32"/>
            <rfilter type="box"/>
        </film>
    </sensor>"#
    )
}

/// A diffuse floor with a rough plastic sphere on it, `max_depth`
/// segments, lit by `lights` (XML).
fn floor_and_sphere(max_depth: u32, lights: &str, path: &std::path::Path) -> LoadedScene {
    let head = path_and_camera(max_depth, 45, "0, 2.5, 4", "0, 0.3, 0");
    let xml = format!(
        r#"<scene version="3.0.0">
    {head}
    <shape type="rectangle">
        <transform name="to_world"><scale value="4"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="0.7" z="0"/>
        <float name="radius" value="0.7"/>
        <bsdf type="roughplastic"><float name="alpha" value="0.2"/></bsdf>
    </shape>
    {lights}
</scene>"#
    );
    load_scene_str(&xml, path, &LoadOptions::default()).unwrap()
}

/// The floor and sphere under a sky (`constant`), with or without a point
/// light above.
fn sky_scene(point_light: bool) -> LoadedScene {
    let point = if point_light {
        r#"<emitter type="point"><point name="position" x="1" y="4" z="1"/>
           <rgb name="intensity" value="20"/></emitter>"#
    } else {
        ""
    };
    let lights =
        format!(r#"<emitter type="constant"><rgb name="radiance" value="0.8"/></emitter>{point}"#);
    floor_and_sphere(4, &lights, "sky.xml".as_ref())
}

/// Σ over the pixels of the channel-mean variance of the pixel mean.
fn total_variance(film: &Film) -> f64 {
    film.pixels
        .iter()
        .map(|p| {
            let v = p.variance_of_mean();
            (v.x + v.y + v.z) as f64 / 3.0
        })
        .sum()
}

/// `test` and `reference` (independent renders of one scene by two
/// estimators) agree within 3 standard errors over the image and 4 per
/// block, and `test`'s summed variance is below `reference`'s by more than
/// the factor `least`.
fn assert_agree_and_lower(test: &Film, reference: &Film, what: &str, least: f64) {
    let (whole, block) = deviation(test, reference, BLOCK);
    let ratio = total_variance(reference) / total_variance(test);
    eprintln!("{what}: {whole:+.2} SE, worst block {block:.2} SE; variance ratio {ratio:.2}");
    assert!(
        whole.abs() < 3.0 && block < 4.0,
        "{what}: the estimators disagree: {whole:+.2} SE, block {block:.2} SE"
    );
    assert!(
        ratio > least,
        "{what}: variance ratio {ratio:.2}, expected above {least}"
    );
}

/// Renders `s` with `integrator` (from the scene's settings) and the
/// properties `set`, 256 independent samples a pixel.
fn render_with(s: &mut LoadedScene, integrator: &str, set: &[(&str, &str)], seed: u64) -> Film {
    let mut it = quasar::integrator::Integrator::with_name(integrator, &s.integrator).unwrap();
    for (k, v) in set {
        it.set(k, v).unwrap();
    }
    s.integrator = it;
    render_independent(s, 256, seed)
}

#[test]
fn skipping_the_constant_environment_agrees_with_uniform_choice_and_lowers_the_variance() {
    // (scene, integrator, MIS, least variance ratio uniform / skip-constant)
    let cases = [
        (true, "path", "power", 3.0),
        (true, "direct", "power", 1.5),
        (true, "path", "off", 10.0),
        (false, "path", "power", 1.5),
    ];
    for (point, integrator, mis, least) in cases {
        let mut s = sky_scene(point);
        // The point light in the light choice, so that only the sky's
        // treatment differs (`direct` always chooses among every light).
        let delta: &[(&str, &str)] = if integrator == "path" {
            &[("delta_lights", "choose")]
        } else {
            &[]
        };
        let mut run = |sampler: &str, seed: u64| {
            let set = [delta, &[("light_sampler", sampler), ("mis", mis)]].concat();
            render_with(&mut s, integrator, &set, seed)
        };
        let uniform = run("uniform", 1);
        let skip = run("skip-constant", 2);
        let what =
            format!("point light {point}, {integrator}, mis {mis}: skip-constant against uniform");
        assert_agree_and_lower(&skip, &uniform, &what, least);
    }
    // The sky alone: no light is ever chosen, so no shadow ray is traced.
    let s = sky_scene(false);
    let skip = s
        .scene
        .light_selection(quasar::scene::light::LightSampler::SkipConstant);
    assert_eq!((skip.sample(0.3), skip.pmf(0)), (None, 0.0));
    let uniform = s
        .scene
        .light_selection(quasar::scene::light::LightSampler::Uniform);
    assert_eq!(uniform.sample(0.3), Some((0, 1.0)));
}

/// The floor and sphere under two point lights, a spot light and a
/// sphere light, without a sky.
fn delta_scene() -> LoadedScene {
    let lights = r#"<shape type="sphere">
        <point name="center" x="-1.6" y="1.6" z="0.8"/>
        <float name="radius" value="0.6"/>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <emitter type="point"><point name="position" x="1" y="4" z="1"/>
        <rgb name="intensity" value="20"/></emitter>
    <emitter type="point"><point name="position" x="-2" y="1.5" z="-1"/>
        <rgb name="intensity" value="4"/></emitter>
    <emitter type="spot">
        <transform name="to_world"><lookat origin="2, 3, -1" target="0, 0, 0"/></transform>
        <rgb name="intensity" value="15"/>
    </emitter>"#;
    floor_and_sphere(4, lights, "delta.xml".as_ref())
}

#[test]
fn taking_every_delta_light_agrees_with_choosing_and_lowers_the_variance() {
    use quasar::scene::light::{DeltaLights, LightSampler};
    let s = delta_scene();
    // Apart, the choice is the area light's alone; `auto` is `all` here.
    assert!(s
        .scene
        .samples_delta_lights_apart(LightSampler::SkipConstant, DeltaLights::Auto));
    assert!(!s
        .scene
        .samples_delta_lights_apart(LightSampler::SkipConstant, DeltaLights::Choose));
    let apart = s
        .scene
        .light_selection_without_delta(LightSampler::SkipConstant);
    assert_eq!(apart.sample(0.7), Some((0, 1.0)));
    for mis in ["power", "off"] {
        let mut s = delta_scene();
        let choose = render_with(
            &mut s,
            "path",
            &[("delta_lights", "choose"), ("mis", mis)],
            3,
        );
        let all = render_with(&mut s, "path", &[("delta_lights", "all"), ("mis", mis)], 4);
        assert_agree_and_lower(
            &all,
            &choose,
            &format!("mis {mis}: all against choose"),
            2.0,
        );
    }
    let mut it = quasar::integrator::Integrator::default();
    let err = it.set("delta_lights", "some").unwrap_err();
    assert!(err.contains("auto, all or choose"), "{err}");
}

/// The floor and sphere under an environment map with a small hot spot
/// (a sun) over a dimmer sky gradient, written as a PFM next to the scene;
/// `max_depth` segments.
fn envmap_scene(max_depth: u32) -> LoadedScene {
    use quasar::film::image_io::{write_pfm, RgbImage};
    let dir = std::env::temp_dir().join(format!("quasar-light-sampler-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (w, h) = (32usize, 16usize);
    let mut pixels = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let sky = [0.3 + 0.04 * y as f32, 0.4, 0.6 - 0.03 * y as f32];
            pixels.push(if (x == 9 || x == 10) && y == 4 {
                [60.0, 50.0, 40.0]
            } else {
                sky
            });
        }
    }
    write_pfm(
        &dir.join("sky.pfm"),
        &RgbImage {
            width: w,
            height: h,
            pixels,
        },
    )
    .unwrap();
    let lights = r#"<emitter type="envmap"><string name="filename" value="sky.pfm"/></emitter>"#;
    floor_and_sphere(max_depth, lights, &dir.join("envmap.xml"))
}

#[test]
fn mis_compensation_agrees_with_the_full_density_and_lowers_the_variance() {
    let s = envmap_scene(4);
    let env = s.scene.lights[0].as_envmap().expect("the map");
    assert!(env.is_compensated());
    for mis in ["power", "off"] {
        let mut s = envmap_scene(4);
        let full = render_with(
            &mut s,
            "path",
            &[("mis_compensation", "false"), ("mis", mis)],
            5,
        );
        let compensated = render_with(
            &mut s,
            "path",
            &[("mis_compensation", "true"), ("mis", mis)],
            6,
        );
        let what = format!("mis {mis}: compensated against full density");
        assert_agree_and_lower(&compensated, &full, &what, 3.0);
    }
    // Direct light by light samples alone needs the full density (the
    // compensated one leaves most of the sky out): `direct` with
    // `bsdf_samples = 0` against the path tracer's direct light.
    let mut path = envmap_scene(2);
    let reference = render_independent(&mut path, 256, 7);
    let mut direct = envmap_scene(2);
    let mut it = quasar::integrator::Integrator::with_name("direct", &direct.integrator).unwrap();
    it.set("bsdf_samples", "0").unwrap();
    direct.integrator = it;
    assert!(direct.integrator.needs_complete_light_pdfs());
    let light_only = render_independent(&mut direct, 256, 8);
    let (whole, block) = deviation(&light_only, &reference, BLOCK);
    eprintln!("direct by light samples - path: {whole:+.2} SE, worst block {block:.2} SE");
    assert!(
        whole.abs() < 3.0 && block < 4.0,
        "direct light by light samples disagrees: {whole:+.2} SE, block {block:.2} SE"
    );
}

/// The floor and sphere under an environment map with a sun above the
/// horizon and a bright band below it (light that the floor never sees
/// and the sphere's lower half does), as a PFM next to the scene.
fn hemisphere_envmap_scene(max_depth: u32) -> LoadedScene {
    use quasar::film::image_io::{write_pfm, RgbImage};
    let dir = std::env::temp_dir().join(format!("quasar-env-tables-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (w, h) = (32usize, 16usize);
    let mut pixels = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            pixels.push(if (x == 9 || x == 10) && y == 4 {
                [60.0, 50.0, 40.0]
            } else if y == 12 && x < 16 {
                [8.0, 8.0, 6.0]
            } else {
                [0.3 + 0.04 * y as f32, 0.4, 0.6 - 0.03 * y as f32]
            });
        }
    }
    let image = RgbImage {
        width: w,
        height: h,
        pixels,
    };
    write_pfm(&dir.join("ground.pfm"), &image).unwrap();
    let lights = r#"<emitter type="envmap"><string name="filename" value="ground.pfm"/></emitter>"#;
    floor_and_sphere(max_depth, lights, &dir.join("env_tables.xml"))
}

#[test]
fn envmap_tables_agree_with_the_map_alone_and_lower_the_variance() {
    let s = hemisphere_envmap_scene(3);
    let env = s.scene.lights[0].as_envmap().expect("the map");
    assert_eq!(env.plane_count(), 1, "the floor's table");
    assert!(env.has_normal_tables(), "the sphere's tables");
    // 1024 samples a pixel: the MIS weights of BSDF samples that find the
    // map read the table the vertex sampled from; with the map's own
    // density there the images differ by 6 SE.
    let render = |s: &mut LoadedScene, tables: &str, mis: &str, seed: u64| {
        let mut it = quasar::integrator::Integrator::with_name("path", &s.integrator).unwrap();
        it.set("envmap_cosine", tables).unwrap();
        it.set("mis", mis).unwrap();
        s.integrator = it;
        render_independent(s, 1024, seed)
    };
    for mis in ["power", "off"] {
        let mut s = hemisphere_envmap_scene(3);
        let alone = render(&mut s, "false", mis, 9);
        let tables = render(&mut s, "true", mis, 10);
        let what = format!("mis {mis}: plane and normal tables against the map alone");
        assert_agree_and_lower(&tables, &alone, &what, 3.0);
    }
}

/// A floor lit by a sphere light through a horizontal window pane
/// (`thindielectric`) that covers half of it, and by a point light beside;
/// `max_depth` segments.
fn pane_scene(max_depth: u32) -> LoadedScene {
    let head = path_and_camera(max_depth, 50, "0, 3, 3", "0, 0, 0");
    let xml = format!(
        r#"<scene version="3.0.0">
    {head}
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="1.5" y="3"/><rotate x="1" angle="-90"/><translate x="-1.5" y="1"/>
        </transform>
        <bsdf type="thindielectric"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.5" y="2.5" z="0"/>
        <float name="radius" value="0.5"/>
        <emitter type="area"><rgb name="radiance" value="6"/></emitter>
    </shape>
    <emitter type="point"><point name="position" x="2" y="2" z="1"/>
        <rgb name="intensity" value="2"/></emitter>
</scene>"#
    );
    load_scene_str(&xml, "pane.xml".as_ref(), &LoadOptions::default()).unwrap()
}

#[test]
fn a_pane_passes_its_straight_transmittance_to_shadow_rays() {
    use glam::Vec3;
    use quasar::geometry::Ray;
    let s = pane_scene(6);
    // Up through the pane at normal incidence: T = 1 − 2R / (1 + R), R the
    // Fresnel reflectance of bk7 (1.5046) in air (1.000277).
    let eta = 1.5046f64 / 1.000277;
    let r = ((eta - 1.0) / (eta + 1.0)).powi(2);
    let want = (1.0 - 2.0 * r / (1.0 + r)) as f32;
    let up = Ray {
        o: Vec3::new(-1.0, 0.01, 0.3),
        d: Vec3::new(0.0, 2.0, 0.0),
        t_max: 1.0,
    };
    let t = s.scene.transmittance(&up, 1);
    assert!(
        (t - Vec3::splat(want)).abs().max_element() < 1e-5,
        "{t} vs {want}"
    );
    assert_eq!(
        s.scene.transmittance(&up, 0),
        Vec3::ZERO,
        "no sheet allowed"
    );
    // Beside the pane nothing is in the way; into the floor, it is opaque.
    let beside = Ray {
        o: Vec3::new(1.0, 0.01, 0.3),
        ..up
    };
    assert_eq!(s.scene.transmittance(&beside, 1), Vec3::ONE);
    let down = Ray {
        o: Vec3::new(-1.0, 1.5, 0.3),
        d: Vec3::new(0.0, -2.0, 0.0),
        t_max: 1.0,
    };
    assert_eq!(s.scene.transmittance(&down, 5), Vec3::ZERO);
}

#[test]
fn shadow_rays_through_panes_agree_with_stopping_there_and_lower_the_variance() {
    // max_depth 3: a shadow ray may cross the pane only where a path
    // through it could still reach the light: from a floor point seen
    // directly (camera → floor → pane → light), not from one seen through
    // the pane (camera → pane → floor → pane → light is 4 segments), so
    // the variance hardly changes there, and a crossing allowed one
    // segment too deep would add light the other estimator does not have.
    for (depth, least) in [(3, 0.9), (6, 1.5)] {
        for mis in ["power", "off"] {
            let mut s = pane_scene(depth);
            let set = |v| [("sheet_shadows", v), ("mis", mis)];
            let blocked = render_with(&mut s, "path", &set("false"), 11);
            let through = render_with(&mut s, "path", &set("true"), 12);
            let what = format!("max_depth {depth}, mis {mis}: shadow rays through the pane");
            assert_agree_and_lower(&through, &blocked, &what, least);
        }
    }
}

/// The floor and sphere under three sphere lights of different sizes.
fn area_lights_scene() -> LoadedScene {
    let lights = r#"<shape type="sphere">
        <point name="center" x="-1.6" y="1.6" z="0.8"/>
        <float name="radius" value="0.5"/>
        <emitter type="area"><rgb name="radiance" value="3"/></emitter>
    </shape>
    <shape type="sphere">
        <point name="center" x="1.5" y="2.5" z="-0.5"/>
        <float name="radius" value="0.15"/>
        <emitter type="area"><rgb name="radiance" value="40"/></emitter>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.3" y="3" z="1.5"/>
        <float name="radius" value="0.3"/>
        <emitter type="area"><rgb name="radiance" value="8"/></emitter>
    </shape>"#;
    floor_and_sphere(4, lights, "area.xml".as_ref())
}

#[test]
fn sampling_every_light_agrees_with_choosing_one_and_lowers_the_variance() {
    use quasar::scene::light::{LightSampler, LightSamples};
    let s = area_lights_scene();
    assert!(s
        .scene
        .samples_every_light(LightSampler::SkipConstant, LightSamples::Auto));
    assert!(!s
        .scene
        .samples_every_light(LightSampler::SkipConstant, LightSamples::One));
    let every = s.scene.light_selection_every(LightSampler::SkipConstant);
    assert_eq!(every.every_light().collect::<Vec<_>>(), [0, 1, 2]);
    // One light besides the sky: `all` would be `one`, and is not taken.
    let sky = sky_scene(true);
    assert!(!sky
        .scene
        .samples_every_light(LightSampler::SkipConstant, LightSamples::All));
    for mis in ["power", "off"] {
        let mut s = area_lights_scene();
        let one = render_with(&mut s, "path", &[("light_samples", "one"), ("mis", mis)], 9);
        let all = render_with(
            &mut s,
            "path",
            &[("light_samples", "all"), ("mis", mis)],
            10,
        );
        assert_agree_and_lower(&all, &one, &format!("mis {mis}: all against one"), 1.2);
    }
    let mut it = quasar::integrator::Integrator::default();
    let err = it.set("light_samples", "two").unwrap_err();
    assert!(err.contains("auto, all or one"), "{err}");
}
