//! End-to-end checks of the renderer: furnace tests with known radiance,
//! determinism at any thread count, and exact merging of sample ranges.

use quasar::film::Film;
use quasar::load::{load_cornell_box, load_scene_str, LoadOptions, LoadedScene};
use quasar::render::{render, RenderOptions};
use std::sync::atomic::AtomicBool;

fn load(xml: &str) -> LoadedScene {
    load_scene_str(xml, "test.xml".as_ref(), &LoadOptions::default()).unwrap()
}

fn run(scene: &LoadedScene, range: (u32, u32), threads: usize) -> Film {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let options = RenderOptions {
        sample_range: range,
        tile_size: 8,
        time_limit: None,
    };
    let job = scene.job();
    let (film, stats) = pool.install(|| render(&job, &options, &|_| {}, &AtomicBool::new(false)));
    assert_eq!(stats.dropped, 0);
    film
}

/// Mean over pixels of one channel and its standard error, treating the
/// pixels as independent estimates.
fn mean_and_se(film: &Film, c: usize) -> (f64, f64) {
    let v: Vec<f64> = film.pixels.iter().map(|p| p.mean()[c] as f64).collect();
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

fn camera(res: u32, spp: u32, origin: &str, target: &str) -> String {
    format!(
        r#"<sensor type="perspective">
            <float name="fov" value="60"/>
            <transform name="to_world"><lookat origin="{origin}" target="{target}" up="0, 1, 0"/></transform>
            <sampler type="independent"><integer name="sample_count" value="{spp}"/><integer name="seed" value="3"/></sampler>
            <film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/>
                <rfilter type="box"/></film>
        </sensor>"#
    )
}

/// Inside a closed diffuse sphere of albedo ρ that emits Le everywhere, the
/// radiance is Le (1 + ρ + ρ² + …) = Le / (1 − ρ) in every direction. With
/// unlimited depth and Russian roulette the estimate must match within 3
/// standard errors: a biased termination rule or a wrong MIS weight fails.
#[test]
fn white_furnace_closed_sphere() {
    let (rho, le) = (0.8f64, 0.5f64);
    let xml = format!(
        r#"<scene version="3.0.0">
            <integrator type="path"><integer name="max_depth" value="-1"/><integer name="rr_depth" value="2"/></integrator>
            {}
            <shape type="sphere">
                <float name="radius" value="2"/>
                <boolean name="flip_normals" value="true"/>
                <bsdf type="diffuse"><rgb name="reflectance" value="{rho}"/></bsdf>
                <emitter type="area"><rgb name="radiance" value="{le}"/></emitter>
            </shape>
        </scene>"#,
        camera(24, 32, "0.3, 0.2, 0.1", "1, 0, 0")
    );
    let scene = load(&xml);
    let film = run(&scene, (0, 32), 2);
    let expected = le / (1.0 - rho);
    for c in 0..3 {
        let (m, se) = mean_and_se(&film, c);
        assert!(se > 0.0 && se < 0.05 * expected, "se {se}");
        assert!(
            (m - expected).abs() < 3.0 * se,
            "channel {c}: {m} vs {expected} (se {se})"
        );
    }
}

/// A convex diffuse object under a uniform environment L reflects ρ L at
/// every point (it sees the whole environment over each hemisphere).
#[test]
fn white_furnace_sphere_under_constant_environment() {
    let rho = 0.7f64;
    let xml = format!(
        r#"<scene version="3.0.0">
            {}
            <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
            <shape type="sphere">
                <float name="radius" value="1"/>
                <bsdf type="diffuse"><rgb name="reflectance" value="{rho}"/></bsdf>
            </shape>
        </scene>"#,
        camera(16, 64, "0, 0, 1.6", "0, 0, 0")
    );
    let scene = load(&xml);
    let film = run(&scene, (0, 64), 2);
    // fov 60 at distance 1.6 from a unit sphere: every pixel sees the sphere.
    for c in 0..3 {
        let (m, se) = mean_and_se(&film, c);
        assert!(
            (m - rho).abs() < 3.0 * se.max(1e-4),
            "channel {c}: {m} vs {rho} (se {se})"
        );
    }
}

/// Direct lighting only (max_depth 2) of a diffuse plane by a point light
/// straight above: L = ρ/π · I cos θ / r², checked at the image centre.
#[test]
fn point_light_direct_illumination_is_analytic() {
    let (rho, intensity, h) = (0.6f64, 10.0f64, 2.0f64);
    let xml = format!(
        r#"<scene version="3.0.0">
            <integrator type="path"><integer name="max_depth" value="2"/></integrator>
            <sensor type="perspective">
                <float name="fov" value="0.2"/>
                <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
                <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
                <film type="hdrfilm"><integer name="width" value="3"/><integer name="height" value="3"/><rfilter type="box"/></film>
            </sensor>
            <emitter type="point"><point name="position" x="0" y="0" z="{h}"/><rgb name="intensity" value="{intensity}"/></emitter>
            <shape type="rectangle"><transform name="to_world"><scale value="10"/></transform>
                <bsdf type="diffuse"><rgb name="reflectance" value="{rho}"/></bsdf></shape>
        </scene>"#
    );
    let scene = load(&xml);
    let film = run(&scene, (0, 4), 1);
    let expected = rho / std::f64::consts::PI * intensity / (h * h);
    let got = film.pixel_mean(1, 1).x as f64;
    // Over the centre pixel cos θ / r² varies by < 1e-5.
    assert!(
        (got - expected).abs() < 1e-4 * expected,
        "{got} vs {expected}"
    );
}

#[test]
fn bit_identical_at_one_and_two_threads_and_merge_is_exact() {
    let mut scene = load_cornell_box(&LoadOptions::default()).unwrap();
    scene.film.crop_offset = (96, 96);
    scene.film.crop_size = (40, 40);
    let one = run(&scene, (0, 8), 1);
    let two = run(&scene, (0, 8), 2);
    assert_eq!(one, two, "1 vs 2 threads");
    let mut merged = run(&scene, (0, 3), 2);
    merged.merge(&run(&scene, (3, 8), 1)).unwrap();
    assert_eq!(merged, one, "merge of [0,3) and [3,8)");
    let a: Vec<u32> = one
        .image()
        .pixels
        .iter()
        .flat_map(|p| p.map(f32::to_bits))
        .collect();
    let b: Vec<u32> = merged
        .image()
        .pixels
        .iter()
        .flat_map(|p| p.map(f32::to_bits))
        .collect();
    assert_eq!(a, b);
    // The raw accumulation round-trips bit for bit.
    let raw = one.to_raw();
    assert_eq!(Film::from_raw(&raw, "x".as_ref()).unwrap(), one);
}

#[test]
fn crop_renders_exactly_the_pixels_of_the_full_image() {
    let mut scene = load_cornell_box(&LoadOptions::default()).unwrap();
    scene.film.crop_offset = (100, 120);
    scene.film.crop_size = (8, 6);
    let crop = run(&scene, (0, 2), 2);
    scene.film.crop_offset = (96, 112);
    scene.film.crop_size = (16, 16);
    let bigger = run(&scene, (0, 2), 2);
    for y in 0..6 {
        for x in 0..8 {
            assert_eq!(crop.pixel_mean(x, y), bigger.pixel_mean(x + 4, y + 8));
        }
    }
}

/// The filter is truncated at the film's edge (Mitsuba's hdrfilm without
/// `sample_border`): samples landing off the film get weight 0 and the
/// pixel's estimate is renormalized by the weight that remains.
#[test]
fn filter_is_truncated_at_the_film_edge() {
    let mut scene = load_cornell_box(&LoadOptions::default()).unwrap();
    // Splatting: the corner pixel's footprint is cut by the film's two
    // edges half a pixel from its centre; the gaussian (σ = ½) has
    // Φ(1) = 0.84 of its mass beyond that on each axis, so the corner
    // gets about 0.84² = 0.71 of the centre's filter weight.
    let splat = run(&scene, (0, 16), 2).splat.expect("splatted film");
    let (corner, centre) = (splat[0].weight as f64, splat[128 * 256 + 128].weight as f64);
    assert!(
        corner > 0.55 * centre && corner < 0.87 * centre,
        "{corner} / {centre}"
    );
    scene.film.reconstruction = quasar::render::Reconstruction::Importance;
    let film = run(&scene, (0, 16), 2);
    let one = 1i128 << 40;
    let corner = film.pixels[0];
    assert_eq!(corner.count, 16);
    assert!(
        corner.weight < 16 * one && corner.weight > 0,
        "corner weight {}",
        corner.weight
    );
    let centre = film.pixels[128 * 256 + 128];
    assert_eq!(centre.count, 16);
    // Gaussian FIS weights are f/(pdf ∫f) ≈ 1 but not exactly 1.
    assert!((centre.weight as f64 / one as f64 - 16.0).abs() < 0.5);
}

/// Every sampler keeps the renderer's invariants on the Cornell box:
/// bit-identical images at 1 and 2 threads, and samples [0, a) and [a, b)
/// rendered separately and merged equal [0, b).
#[test]
fn every_sampler_is_deterministic_and_mergeable() {
    for &name in quasar::sampling::SAMPLER_NAMES {
        let mut scene = load_cornell_box(&LoadOptions::default()).unwrap();
        scene.film.crop_offset = (112, 120);
        scene.film.crop_size = (12, 10);
        let spec = quasar::load::SamplerSpec {
            name: name.into(),
            spp: 16,
            seed: 5,
            randomize: quasar::sampling::Randomize::Default,
            jitter: true,
        };
        scene.set_sampler(spec).unwrap();
        let one = run(&scene, (0, 16), 1);
        let two = run(&scene, (0, 16), 2);
        assert_eq!(one, two, "{name}: 1 vs 2 threads");
        let mut merged = run(&scene, (0, 5), 2);
        merged.merge(&run(&scene, (5, 16), 1)).unwrap();
        assert_eq!(merged, one, "{name}: merged ranges");
        assert!(one.pixels.iter().all(|p| p.count == 16));
    }
}
