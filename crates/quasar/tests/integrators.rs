//! Unbiasedness of every integrator switch: each unbiased combination
//! (stochastic B = 1, 2, 4; RR throughput and reflectance; uniform and
//! cosine hemisphere; NEE off; MIS power, balance, off; the `direct`
//! strategies against path tracing of depth 2) must render the same image
//! as the path tracer, on the Cornell box and on a glossy scene
//! (cbox-spheres: a mirror and a glass sphere). "The same": the
//! whole-image mean within 3 standard errors and every 8×8 block mean
//! within 4, the standard errors from the films' per-pixel variance (the
//! two renders use different seeds, so they are independent). The biased
//! switches (`--rr off` at a small depth, a radiance threshold) must show
//! a bias, darker, of more than 6 standard errors.

use quasar::film::Film;
use quasar::integrator::Integrator;
use quasar::load::{load_cornell_box, load_scene_file, LoadOptions, LoadedScene};

mod film_stats;
use film_stats::{deviation, region, render_independent};

const RES: u32 = 32;
const BLOCK: usize = 8;

fn small(mut s: LoadedScene) -> LoadedScene {
    s.film.width = RES;
    s.film.height = RES;
    s.film.crop_offset = (0, 0);
    s.film.crop_size = (RES, RES);
    s.film.filter = quasar::film::Filter::Box { radius: 0.5 };
    let (fov, axis) = s.fov;
    s.camera.set_aspect(1.0, fov, axis);
    s
}

fn cornell() -> LoadedScene {
    small(load_cornell_box(&LoadOptions::default()).unwrap())
}

/// cbox-spheres from `../shared` (None, and the caller skips, where the
/// checkout has no `../shared`).
fn glossy() -> Option<LoadedScene> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/scenes/cbox-spheres/scene.xml"
    );
    if !std::path::Path::new(path).is_file() {
        eprintln!("skipped: {path} is absent");
        return None;
    }
    let mut s = small(load_scene_file(path.as_ref(), &LoadOptions::default()).unwrap());
    s.integrator.set("max_depth", "6").unwrap();
    Some(s)
}

/// Renders `scene` with `integrator`, `spp` independent samples, `seed`.
fn run(scene: &mut LoadedScene, integrator: &Integrator, spp: u32, seed: u64) -> Film {
    scene.integrator = integrator.clone();
    render_independent(scene, spp, seed)
}

fn with(base: &Integrator, name: &str, opts: &[(&str, &str)]) -> Integrator {
    let mut it = Integrator::with_name(name, base).unwrap();
    for (k, v) in opts {
        it.set(k, v).unwrap();
    }
    it.validate().unwrap();
    it
}

/// Integrator options, as (name, value) pairs.
type Options = &'static [(&'static str, &'static str)];

/// The unbiased combinations, as (label, integrator name, options).
const UNBIASED: &[(&str, &str, Options)] = &[
    (
        "stochastic B=1",
        "stochastic",
        &[("branching", "1"), ("branch_depth", "3")],
    ),
    (
        "stochastic B=2 K=2",
        "stochastic",
        &[("branching", "2"), ("branch_depth", "2")],
    ),
    (
        "stochastic B=4 K=1",
        "stochastic",
        &[("branching", "4"), ("branch_depth", "1")],
    ),
    (
        "rr throughput from depth 1",
        "path",
        &[("rr", "throughput"), ("rr_depth", "1")],
    ),
    (
        "rr reflectance from depth 2",
        "path",
        &[("rr", "reflectance"), ("rr_depth", "2")],
    ),
    ("hemisphere uniform", "path", &[("hemisphere", "uniform")]),
    ("hemisphere cosine", "path", &[("hemisphere", "cosine")]),
    ("nee off", "path", &[("nee", "off")]),
    ("mis balance", "path", &[("mis", "balance")]),
    ("mis off", "path", &[("mis", "off")]),
    (
        "stochastic B=2, uniform, mis off, rr reflectance",
        "stochastic",
        &[
            ("branching", "2"),
            ("hemisphere", "uniform"),
            ("mis", "off"),
            ("rr", "reflectance"),
        ],
    ),
];

fn check_unbiased(mut scene: LoadedScene, spp_ref: u32, spp: u32, what: &str) {
    let base = scene.integrator.clone();
    let reference = run(&mut scene, &base, spp_ref, 1);
    let mut failures = Vec::new();
    for (label, name, opts) in UNBIASED {
        let it = with(&base, name, opts);
        // Branching multiplies the paths per sample: fewer samples.
        let n = match &it {
            Integrator::Stochastic(s) => (spp / s.branching.factor.pow(s.branching.depth)).max(4),
            _ => spp,
        };
        let film = run(&mut scene, &it, n, 2);
        let (whole, block) = deviation(&film, &reference, BLOCK);
        eprintln!("{what}: {label}: image {whole:+.2} SE, worst block {block:.2} SE");
        if whole.abs() > 3.0 || block > 4.0 {
            failures.push(format!(
                "{label}: image {whole:+.2} SE, block {block:.2} SE"
            ));
        }
    }
    assert!(failures.is_empty(), "{what}: biased: {failures:?}");
}

#[test]
fn unbiased_switches_cornell_box() {
    check_unbiased(cornell(), 256, 128, "cornell box");
}

#[test]
fn unbiased_switches_glossy_scene() {
    if let Some(scene) = glossy() {
        check_unbiased(scene, 256, 128, "cbox-spheres");
    }
}

/// Stochastic ray tracing with B = 1 is the path tracer sample for sample.
#[test]
fn branching_one_is_the_path_tracer_bit_for_bit() {
    let mut scene = cornell();
    let base = scene.integrator.clone();
    let path = run(&mut scene, &base, 8, 5);
    let tree = run(
        &mut scene,
        &with(
            &base,
            "stochastic",
            &[("branching", "1"), ("branch_depth", "4")],
        ),
        8,
        5,
    );
    assert_eq!(path, tree);
}

/// `direct` by each strategy equals path tracing cut at depth 2 (emission
/// plus one bounce). Light sampling alone cannot see emitters in mirrors
/// and glass: it must be darker on the glossy scene.
#[test]
fn direct_strategies_match_depth_two_paths() {
    // k = 1: the glossy scene, when ../shared has it.
    for (k, mut scene) in [Some(cornell()), glossy()]
        .into_iter()
        .enumerate()
        .filter_map(|(k, s)| Some((k, s?)))
    {
        let base = with(&scene.integrator.clone(), "path", &[("max_depth", "2")]);
        let reference = run(&mut scene, &base, 256, 1);
        for (label, opts) in [
            ("mis power", vec![]),
            ("mis balance", vec![("mis", "balance")]),
            ("mis off", vec![("mis", "off")]),
            ("light only", vec![("bsdf_samples", "0")]),
            ("bsdf only", vec![("nee", "off")]),
            (
                "2 + 3 samples",
                vec![("emitter_samples", "2"), ("bsdf_samples", "3")],
            ),
        ] {
            let it = with(&base, "direct", &opts);
            let film = run(&mut scene, &it, 128, 2);
            let (whole, block) = deviation(&film, &reference, BLOCK);
            eprintln!("direct {label}: image {whole:+.2} SE, block {block:.2} SE");
            if k == 1 && label == "light only" {
                assert!(
                    whole < -4.0,
                    "light sampling sees the light in a mirror: {whole}"
                );
                continue;
            }
            assert!(
                whole.abs() <= 3.0 && block <= 4.0,
                "direct {label}: {whole} {block}"
            );
        }
    }
}

/// Cutting paths short loses light: `rr off` at depth 3 and a radiance
/// threshold are darker than the unbiased path tracer.
#[test]
fn biased_switches_are_darker() {
    let mut scene = cornell();
    let base = scene.integrator.clone();
    let reference = run(&mut scene, &base, 128, 1);
    for (label, opts) in [
        (
            "rr off, max depth 3",
            vec![("rr", "off"), ("max_depth", "3")],
        ),
        (
            "radiance threshold 0.6",
            vec![("radiance_threshold", "0.6")],
        ),
    ] {
        let film = run(&mut scene, &with(&base, "path", &opts), 128, 2);
        let (whole, _) = deviation(&film, &reference, BLOCK);
        eprintln!("{label}: image {whole:+.2} SE");
        assert!(
            whole < -6.0,
            "{label}: expected a darker image, got {whole:+.2} SE"
        );
    }
}

/// Ambient occlusion: 1 where nothing is within the distance, the same
/// expectation for both hemisphere densities, less with a longer reach.
#[test]
fn ambient_occlusion() {
    let mut scene = cornell();
    let base = scene.integrator.clone();
    let short = run(
        &mut scene,
        &with(&base, "ao", &[("ray_length", "1e-4")]),
        4,
        1,
    );
    for p in &short.pixels {
        let m = p.mean();
        // Every sample is 1 (hit, unoccluded) or 0 (escaped camera ray).
        assert!(
            (m.x * 4.0 - (m.x * 4.0).round()).abs() < 1e-5 && m.x <= 1.0,
            "{m}"
        );
    }
    let cos = run(
        &mut scene,
        &with(&base, "ao", &[("shading_samples", "4")]),
        64,
        1,
    );
    let uni = run(
        &mut scene,
        &with(
            &base,
            "ao",
            &[("shading_samples", "4"), ("hemisphere", "uniform")],
        ),
        64,
        2,
    );
    let (whole, block) = deviation(&uni, &cos, BLOCK);
    assert!(
        whole.abs() <= 3.0 && block <= 4.0,
        "ao uniform vs cosine: {whole} {block}"
    );
    let near = run(
        &mut scene,
        &with(&base, "ao", &[("ray_length", "0.3")]),
        64,
        3,
    );
    assert!(
        region(&near, 0, 0, RES as usize, RES as usize).0
            > region(&cos, 0, 0, RES as usize, RES as usize).0 + 0.05
    );
}

/// The AOVs at the first hit: the back wall's albedo, unit normals, and
/// depth growing towards the back wall's centre from its corners.
#[test]
fn first_hit_aovs() {
    use quasar::integrator::aov::{render_aovs, Aov};
    let mut scene = cornell();
    let base = scene.integrator.clone();
    let film = run(&mut scene, &base, 4, 1);
    let job = scene.job();
    let aovs = render_aovs(&job, &film, 0, &[Aov::Albedo, Aov::Normal, Aov::Depth]);
    let names: Vec<&str> = aovs.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        ["albedo.R", "albedo.G", "albedo.B", "normal.X", "normal.Y", "normal.Z", "depth.Z"]
    );
    let n = RES as usize;
    let c = (n / 2) * n + n / 2; // centre: the back wall
    let white = [0.885809f32, 0.698859, 0.666422];
    for k in 0..3 {
        assert!(
            (aovs[k].1[c] - white[k]).abs() < 1e-5,
            "albedo {k}: {}",
            aovs[k].1[c]
        );
    }
    assert!(
        aovs[5].1[c] > 0.99,
        "back wall normal faces the camera: {}",
        aovs[5].1[c]
    );
    let depth = &aovs[6].1;
    // The back wall's centre is farther than the front edge of the left wall.
    assert!(depth[c] > depth[(n / 2) * n] && depth[(n / 2) * n] > 0.0);
}

/// The switches in the scene file: `<integrator>` properties by their
/// option names and `<rfilter>` with Mitsuba's parameter names; a bad
/// value is an error naming the file and line.
#[test]
fn switches_from_the_scene_file() {
    use quasar::load::load_scene_str;
    let scene = |integrator: &str, filter: &str| {
        format!(
            r#"<scene version="3.0.0">
              {integrator}
              <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/>{filter}</film></sensor>
            </scene>"#
        )
    };
    let load = |xml: &str| load_scene_str(xml, "s.xml".as_ref(), &LoadOptions::default());
    let s = load(&scene(
        r#"<integrator type="stochastic"><integer name="branching" value="4"/><integer name="branch_depth" value="2"/>
             <string name="rr" value="reflectance"/><string name="hemisphere" value="uniform"/>
             <boolean name="nee" value="false"/><string name="mis" value="balance"/><integer name="max_depth" value="6"/></integrator>"#,
        r#"<rfilter type="mitchell"><float name="B" value="0.5"/><float name="C" value="0.25"/></rfilter>"#,
    ))
    .unwrap();
    let Integrator::Stochastic(st) = &s.integrator else {
        panic!("{:?}", s.integrator)
    };
    assert_eq!((st.branching.factor, st.branching.depth), (4, 2));
    assert_eq!(st.path.rr.name(), "reflectance");
    assert_eq!(st.path.hemisphere.name(), "uniform");
    assert!(!st.path.nee);
    assert_eq!(st.path.mis.name(), "balance");
    assert!(
        matches!(s.film.filter, quasar::film::Filter::Mitchell { b, c, .. } if b == 0.5 && c == 0.25)
    );
    let s = load(&scene(
        r#"<integrator type="direct"><integer name="emitter_samples" value="0"/></integrator>"#,
        r#"<rfilter type="lanczos"><integer name="lobes" value="2"/></rfilter>"#,
    ))
    .unwrap();
    assert!(
        matches!(&s.integrator, Integrator::Direct(d) if d.emitter_samples == 0 && d.bsdf_samples == 1)
    );
    assert!(matches!(s.film.filter, quasar::film::Filter::Lanczos { tau, .. } if tau == 2.0));
    let s = load(&scene(
        r#"<integrator type="ao"><float name="ray_length" value="0.5"/></integrator>"#,
        r#"<rfilter type="catmullrom"/>"#,
    ))
    .unwrap();
    assert!(matches!(&s.integrator, Integrator::Ao(a) if a.ray_length == 0.5));
    for bad in [
        r#"<integrator type="path"><string name="rr" value="bogus"/></integrator>"#,
        r#"<integrator type="stochastic"><integer name="branching" value="0"/></integrator>"#,
        r#"<integrator type="path"><string name="rr" value="off"/></integrator>"#,
        r#"<integrator type="bdpt"/>"#,
    ] {
        let e = load(&scene(bad, ""))
            .err()
            .unwrap_or_else(|| panic!("{bad} loaded"));
        assert!(e.to_string().contains("s.xml"), "{e}");
    }
}
