//! The wavefront path tracer (`integrator::wavefront`, the default) renders
//! exactly the image of the scalar one (`wavefront = false`): the same
//! fixed-point film sums, pixel by pixel, on scenes that take the
//! eight-wide kernel (the Cornell box, a diffuse bunny box) and on scenes
//! where many vertices take the scalar code (spheres, rough and smooth
//! BSDFs, textures, an environment map), with the independent and the
//! Sobol' samplers, at 1 and 2 threads, and with the switches the kernel
//! reads (Russian roulette, light sampler, radiance threshold) or leaves
//! to the scalar code (MIS, hemisphere, hidden emitters).

use quasar::film::Film;
use quasar::integrator::wavefront::Wavefront;
use quasar::integrator::{Counters, Integrator};
use quasar::load::{load_cornell_box, load_scene_file, load_scene_str, LoadOptions, LoadedScene};
use quasar::render::{render, RenderOptions};
use quasar::sampling::{make_sampler, SamplerConfig};
use std::sync::atomic::AtomicBool;

/// A crop of `size`² pixels in the middle of the film (the full film's
/// pixels, so the camera is unchanged).
fn cropped(mut s: LoadedScene, size: u32) -> LoadedScene {
    let (w, h) = (s.film.width, s.film.height);
    let size = size.min(w).min(h);
    s.film.crop_offset = ((w - size) / 2, (h - size) / 2);
    s.film.crop_size = (size, size);
    s
}

/// Whether the eight-wide kernel can run on this CPU.
fn simd8_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    return quasar::geometry::simd8::available();
    #[cfg(not(target_arch = "x86_64"))]
    return false;
}

fn scene_file(rel: &str) -> Option<LoadedScene> {
    let path = format!("{}/{rel}", env!("CARGO_MANIFEST_DIR"));
    if !std::path::Path::new(&path).is_file() {
        eprintln!("skipped: {path} is absent");
        return None;
    }
    Some(load_scene_file(path.as_ref(), &LoadOptions::default()).unwrap())
}

/// True (and a note) where `rel` (from the crate) is not there.
fn scene_file_absent(rel: &str) -> bool {
    let path = format!("{}/{rel}", env!("CARGO_MANIFEST_DIR"));
    let absent = !std::path::Path::new(&path).is_file();
    if absent {
        eprintln!("skipped: {path} is absent");
    }
    absent
}

fn set_sampler(s: &mut LoadedScene, name: &str, spp: u32) {
    let config = SamplerConfig {
        spp,
        seed: 5,
        resolution: (s.film.width, s.film.height),
        ..Default::default()
    };
    s.sampler = make_sampler(name, &config, &mut Vec::new()).unwrap();
}

fn render_with(s: &LoadedScene, wavefront: bool, spp: u32, threads: usize) -> Film {
    let mut it = s.integrator.clone();
    it.set("wavefront", if wavefront { "on" } else { "off" })
        .unwrap();
    let job = quasar::render::RenderJob {
        integrator: &it,
        ..s.job()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let options = RenderOptions {
        sample_range: (0, spp),
        tile_size: 16,
        time_limit: None,
    };
    pool.install(|| render(&job, &options, &|_| {}, &AtomicBool::new(false)))
        .0
}

/// Traces the pixels `tile` at the sample indices `indices` with the
/// wavefront (its kernel where the CPU has it): (vertices the kernel
/// shaded, all vertices, rays, paths handed back).
fn trace_tile(
    s: &LoadedScene,
    tile: (u32, u32, u32, u32),
    indices: std::ops::Range<u32>,
) -> (u64, u64, u64, usize) {
    let Integrator::Path(path) = &s.integrator else {
        panic!("the path integrator");
    };
    let lights = s.scene.light_context();
    let mut wf = Wavefront::new((tile.2 * tile.3) as usize, path, &s.scene);
    let mut counters = Counters::default();
    let mut n = 0;
    for index in indices {
        wf.trace_splat(
            path,
            &s.scene,
            &s.camera,
            (s.film.width, s.film.height),
            &lights,
            s.sampler.as_ref(),
            tile,
            index,
            &mut counters,
            |_, _| n += 1,
        );
    }
    (wf.kernel_vertices(), counters.vertices, counters.rays, n)
}

/// The wavefront film at 1 and 2 threads equals the scalar one, bit for
/// bit, and is not empty.
fn assert_same(name: &str, s: &LoadedScene, spp: u32) {
    let scalar = render_with(s, false, spp, 1);
    // Splatted (the filter's footprint) or filter-importance sampled.
    assert_eq!(scalar.splat.is_some(), s.film.splats(), "{name}");
    let lit = match &scalar.splat {
        Some(splat) => splat.iter().any(|c| c.sum.iter().any(|&v| v != 0)),
        None => scalar.pixels.iter().any(|p| p.sum.iter().any(|&v| v != 0)),
    };
    assert!(lit, "{name}: black");
    for threads in [1, 2] {
        let wave = render_with(s, true, spp, threads);
        assert!(
            wave.pixels == scalar.pixels,
            "{name}, {threads} threads: pixel sums differ"
        );
        assert!(
            wave.splat == scalar.splat,
            "{name}, {threads} threads: splat sums differ"
        );
    }
}

/// [`assert_same`] once for each set of integrator properties in
/// `options` (each applied to the scene's own settings, which are put back
/// afterwards).
fn assert_same_with(name: &str, s: &mut LoadedScene, spp: u32, options: &[&[(&str, &str)]]) {
    let base = s.integrator.clone();
    for opts in options {
        s.integrator = base.clone();
        for (k, v) in *opts {
            s.integrator.set(k, v).unwrap();
        }
        assert_same(&format!("{name} {opts:?}"), s, spp);
    }
    s.integrator = base;
}

/// The scene's own settings, then Russian roulette by reflectance from the
/// first bounce.
const BOTH_ROULETTES: &[&[(&str, &str)]] = &[&[], &[("rr", "reflectance"), ("rr_depth", "1")]];

#[test]
fn cornell_box_is_bit_identical() {
    let mut s = cropped(load_cornell_box(&LoadOptions::default()).unwrap(), 48);
    assert_same("cornell", &s, 3);
    set_sampler(&mut s, "sobol", 4);
    assert_same("cornell sobol", &s, 4);
    assert_same_with(
        "cornell",
        &mut s,
        2,
        &[
            &[("rr", "reflectance"), ("rr_depth", "1")],
            &[("light_sampler", "power"), ("max_depth", "4")],
            &[
                ("rr", "off"),
                ("max_depth", "5"),
                ("radiance_threshold", "0.05"),
            ],
            &[("mis", "balance"), ("hide_emitters", "true")],
            &[("hemisphere", "uniform")],
            &[("nee", "off")],
        ],
    );
}

#[test]
fn mixed_scenes_are_bit_identical() {
    for (rel, size) in [
        ("../../scenes/materials.xml", 40),
        ("../../scenes/envmap-hdr.xml", 40),
        ("../../scenes/lights-textures.xml", 40),
        ("../../scenes/bunny-box.xml", 40),
        ("../../../shared/scenes/cbox-spheres/scene.xml", 40),
        ("../../scenes/spot-sky.xml", 32),
        ("../../../shared/scenes/veach-mis/scene.xml", 32),
        // Environment-map tables by normal (the map sees to it).
        ("../../scenes/matpreview-diffuse.xml", 32),
        ("../../../shared/scenes/matpreview/scene.xml", 32),
    ] {
        let shared_map = "../../../shared/scenes/matpreview/envmap.exr";
        if rel.contains("matpreview") && scene_file_absent(shared_map) {
            continue;
        }
        let Some(s) = scene_file(rel) else {
            continue;
        };
        let mut s = cropped(s, size);
        assert_same(rel, &s, 2);
        set_sampler(&mut s, "sobol", 2);
        assert_same(&format!("{rel} sobol"), &s, 2);
    }
}

/// The Cornell box's vertices take the eight-wide kernel where the CPU
/// has it (the identity tests above would pass with no kernel at all).
#[test]
fn cornell_box_takes_the_kernel() {
    let s = load_cornell_box(&LoadOptions::default()).unwrap();
    let (kernel, _, rays, n) = trace_tile(&s, (120, 120, 16, 16), 0..1);
    assert_eq!(n, 256);
    let simd = simd8_available();
    if simd {
        assert!(
            kernel > 256,
            "only {kernel} vertices in the kernel, {rays} rays"
        );
    } else {
        assert_eq!(kernel, 0);
    }
    let scalar = Wavefront::scalar(256);
    assert_eq!(scalar.kernel_vertices(), 0);
}

/// Where no vertex can take the kernel (no diffuse surface) the render
/// loop traces path by path, since the batch alone only adds work; the
/// batch itself still gives each path exactly what `render::sample_splat`
/// gives it, there and where the kernel runs (a mesh emitter, an
/// environment map, delta lights, textures).
#[test]
fn the_batch_without_the_kernel_equals_path_by_path() {
    let mut scenes = vec![(
        "cornell-box".to_string(),
        load_cornell_box(&LoadOptions::default()).unwrap(),
        true,
    )];
    let no_diffuse = r#"<scene version="3.0.0">
  <sensor type="perspective">
    <transform name="to_world"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/></film>
  </sensor>
  <emitter type="point"><point name="position" x="0" y="3" z="3"/><rgb name="intensity" value="20"/></emitter>
  <shape type="sphere"><bsdf type="roughconductor"/></shape>
  <shape type="rectangle"><transform name="to_world"><translate z="-1"/><scale value="4"/></transform>
    <bsdf type="roughplastic"/></shape>
</scene>"#;
    let s = load_scene_str(
        no_diffuse,
        std::path::Path::new("."),
        &LoadOptions::default(),
    );
    // (Smooth plastic would take the kernel, rough plastic does not.)
    scenes.push(("no diffuse surface".to_string(), s.unwrap(), false));
    for rel in [
        "../../scenes/envmap-hdr.xml",
        "../../scenes/lights-textures.xml",
    ] {
        if let Some(s) = scene_file(rel) {
            scenes.push((rel.to_string(), s, true));
        }
    }
    for (name, s, kernel) in &scenes {
        let Integrator::Path(path) = &s.integrator else {
            panic!("{name}: the path integrator");
        };
        let job = s.job();
        let lights = s.scene.light_context();
        let simd = simd8_available();
        assert_eq!(
            Wavefront::new(64, path, &s.scene).has_kernel(),
            *kernel && simd,
            "{name}"
        );
        let (x0, y0) = (s.film.width / 2 - 4, s.film.height / 2 - 4);
        let mut wf = Wavefront::scalar(64);
        let mut counters = Counters::default();
        for index in 0..3 {
            let mut got = Vec::new();
            wf.trace_splat(
                path,
                &s.scene,
                &s.camera,
                (s.film.width, s.film.height),
                &lights,
                s.sampler.as_ref(),
                (x0, y0, 8, 8),
                index,
                &mut counters,
                |pos, l| got.push((pos, l)),
            );
            assert_eq!(got.len(), 64);
            for (k, &(pos, l)) in got.iter().enumerate() {
                let (px, py) = (x0 + k as u32 % 8, y0 + k as u32 / 8);
                let want =
                    quasar::render::sample_splat(&job, &lights, (px, py), index, &mut counters);
                let Some((wpos, wl)) = want else {
                    assert!(!l.is_finite(), "{name}: ({px}, {py}) dropped path by path");
                    continue;
                };
                assert_eq!(
                    (
                        pos.to_array().map(f32::to_bits),
                        l.to_array().map(f32::to_bits)
                    ),
                    (
                        wpos.to_array().map(f32::to_bits),
                        wl.to_array().map(f32::to_bits)
                    ),
                    "{name}: pixel ({px}, {py}), index {index}"
                );
            }
        }
    }
}

/// Where the film draws each sample's offset from the filter (spot-sky's
/// box filter; the Cornell box's Gaussian with filter importance sampling,
/// whose offsets leave the film at its edge) the wavefront gives each pixel
/// sample exactly `render::sample_pixel`'s radiance and weight, and its
/// kernel shades the vertices: on spot-sky the two-sided diffuse ground and
/// the diffuse cow, lit by a point light and a constant sky (lights the
/// kernel leaves to the scalar light sample).
#[test]
fn filter_sampled_two_sided_and_delta_lit_vertices_take_the_kernel() {
    let mut scenes = vec![];
    if let Some(s) = scene_file("../../scenes/spot-sky.xml") {
        assert!(!s.film.splats(), "spot-sky samples its box filter");
        scenes.push(("spot-sky", s));
    }
    let mut cornell = load_cornell_box(&LoadOptions::default()).unwrap();
    cornell.film.reconstruction = quasar::render::Reconstruction::Importance;
    scenes.push(("cornell-box, importance", cornell));
    for (name, s) in &scenes {
        let Integrator::Path(path) = &s.integrator else {
            panic!("{name}: the path integrator");
        };
        let job = s.job();
        let lights = s.scene.light_context();
        let mut wf = Wavefront::new(16 * 16, path, &s.scene);
        let mut counters = Counters::default();
        let mut off_film = 0;
        // A tile in the middle, one at the corner (samples off the film).
        let (w, h) = (s.film.width, s.film.height);
        for (x0, y0) in [(w / 2 - 8, h / 2 - 8), (w - 16, h - 16)] {
            for index in 0..2 {
                let mut got = Vec::new();
                wf.trace_pixels(
                    path,
                    &s.scene,
                    &s.camera,
                    &s.film.filter,
                    (w, h),
                    &lights,
                    s.sampler.as_ref(),
                    (x0, y0, 16, 16),
                    index,
                    &mut counters,
                    |l, weight| got.push((l, weight)),
                );
                assert_eq!(got.len(), 256);
                for (k, &(l, weight)) in got.iter().enumerate() {
                    let (px, py) = (x0 + k as u32 % 16, y0 + k as u32 / 16);
                    let want =
                        quasar::render::sample_pixel(&job, &lights, (px, py), index, &mut counters);
                    match want {
                        quasar::render::PixelSample::Value(wl, ww) => {
                            off_film += (ww == 0.0) as u32;
                            assert_eq!(
                                (l.to_array().map(f32::to_bits), weight.to_bits()),
                                (wl.to_array().map(f32::to_bits), ww.to_bits()),
                                "{name}: ({px}, {py}) sample {index}"
                            );
                        }
                        quasar::render::PixelSample::Dropped => {
                            assert!(
                                !(l.is_finite() && weight.is_finite()),
                                "{name}: ({px}, {py})"
                            );
                        }
                    }
                }
            }
        }
        if name.starts_with("cornell") {
            assert!(off_film > 0, "{name}: no sample left the film");
        }
        let kernel = wf.kernel_vertices();
        if simd8_available() {
            // Every camera ray of the middle tile hits a diffuse surface.
            assert!(
                kernel >= 2 * 256,
                "{name}: only {kernel} vertices in the kernel"
            );
        } else {
            assert_eq!(kernel, 0);
        }
    }
}

/// Two-sided diffuse surfaces with a textured front and a different back,
/// seen from both sides, lit by a sphere emitter (sampled by solid angle),
/// a spot light and an environment: bit-identical, with either roulette.
#[test]
fn two_sided_textured_surfaces_are_bit_identical() {
    let xml = r#"<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov" value="50"/>
    <transform name="to_world"><lookat origin="0.5,1,4" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="24"/>
      <rfilter type="gaussian"/></film>
  </sensor>
  <bsdf type="twosided" id="cards">
    <bsdf type="diffuse"><texture type="checkerboard" name="reflectance">
      <rgb name="color0" value="0.8, 0.2, 0.1"/><rgb name="color1" value="0.1, 0.6, 0.9"/>
      <transform name="to_uv"><scale value="4"/></transform></texture></bsdf>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.7, 0.4"/></bsdf>
  </bsdf>
  <shape type="rectangle"><transform name="to_world"><rotate y="1" angle="50"/></transform>
    <ref id="cards"/></shape>
  <shape type="rectangle"><transform name="to_world"><rotate y="1" angle="-130"/>
    <translate x="-0.6" z="-1"/></transform><ref id="cards"/></shape>
  <shape type="rectangle"><transform name="to_world"><rotate x="1" angle="-90"/>
    <translate y="-1"/><scale value="3"/></transform>
    <bsdf type="diffuse"/></shape>
  <shape type="sphere"><point name="center" x="1.2" y="1.3" z="0.5"/><float name="radius" value="0.3"/>
    <emitter type="area"><rgb name="radiance" value="8"/></emitter></shape>
  <emitter type="spot"><transform name="to_world"><lookat origin="-2,2,2" target="0,0,0"/></transform>
    <rgb name="intensity" value="10"/></emitter>
  <emitter type="constant"><rgb name="radiance" value="0.2"/></emitter>
</scene>"#;
    let mut s = load_scene_str(xml, std::path::Path::new("."), &LoadOptions::default()).unwrap();
    assert_same_with("two-sided cards", &mut s, 3, BOTH_ROULETTES);
    // The spot light sampled apart (the default: the kernel's vertices get
    // it from the scalar code as they are admitted) and in the light
    // choice, with the sky skipped or chosen.
    let choices: &[&[(&str, &str)]] = &[
        &[("delta_lights", "choose")],
        &[("light_sampler", "uniform")],
        &[("light_sampler", "uniform"), ("delta_lights", "choose")],
    ];
    assert_same_with("two-sided cards", &mut s, 3, choices);
}

/// Smooth plastic takes the kernel (constant reflectances: the default,
/// a coloured nonlinear one with a dimmer coating, one with a low relative
/// index, the floor's of 1.7); a textured plastic stays
/// with the scalar code. Lit by a rectangle (sampled by area in the
/// kernel), a point light and a sky: bit-identical with either roulette,
/// and the kernel shades the untextured plastics' vertices.
#[test]
fn smooth_plastic_is_bit_identical_and_takes_the_kernel() {
    let xml = |textured: bool| {
        let fourth = if textured {
            r#"<bsdf type="plastic"><texture type="checkerboard" name="diffuse_reflectance">
      <rgb name="color0" value="0.8, 0.2, 0.1"/><rgb name="color1" value="0.1, 0.6, 0.9"/></texture></bsdf>"#
        } else {
            r#"<bsdf type="plastic"><float name="int_ior" value="1.7"/></bsdf>"#
        };
        format!(
            r#"<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov" value="45"/>
    <transform name="to_world"><lookat origin="0,1.5,5" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="24"/></film>
  </sensor>
  <shape type="sphere"><point name="center" x="-1.1" y="0" z="0"/><float name="radius" value="0.5"/>
    <bsdf type="plastic"/></shape>
  <shape type="sphere"><point name="center" x="0" y="0" z="0"/><float name="radius" value="0.5"/>
    <bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.7, 0.2, 0.1"/>
      <rgb name="specular_reflectance" value="0.5, 0.6, 0.7"/><boolean name="nonlinear" value="true"/></bsdf></shape>
  <shape type="sphere"><point name="center" x="1.1" y="0" z="0"/><float name="radius" value="0.5"/>
    <bsdf type="plastic"><float name="int_ior" value="1.33"/><float name="ext_ior" value="1.2"/></bsdf></shape>
  <shape type="rectangle"><transform name="to_world"><rotate x="1" angle="-90"/>
    <translate y="-0.5"/><scale value="3"/></transform>{fourth}</shape>
  <shape type="rectangle"><transform name="to_world"><rotate x="1" angle="90"/>
    <translate y="2.5"/></transform><emitter type="area"><rgb name="radiance" value="6"/></emitter></shape>
  <emitter type="point"><point name="position" x="2" y="2" z="2"/><rgb name="intensity" value="5"/></emitter>
  <emitter type="constant"><rgb name="radiance" value="0.2"/></emitter>
</scene>"#
        )
    };
    for textured in [false, true] {
        let mut s = load_scene_str(
            &xml(textured),
            std::path::Path::new("."),
            &LoadOptions::default(),
        )
        .unwrap();
        let name = format!("plastic, textured {textured},");
        assert_same_with(&name, &mut s, 3, BOTH_ROULETTES);
        let (kernel, all, ..) = trace_tile(&s, (0, 0, 24, 24), 0..4);
        if !simd8_available() {
            assert_eq!(kernel, 0);
        } else if textured {
            // The textured floor's vertices (most of them) are scalar.
            assert!(kernel > 0 && kernel < all, "{kernel} of {all}");
        } else {
            assert_eq!(kernel, all, "every vertex in the kernel");
        }
    }
}
