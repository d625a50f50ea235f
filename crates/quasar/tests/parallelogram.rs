//! Pairs of triangles intersected as one parallelogram (the default,
//! `LoadOptions::triangles_only = false`) find what the two triangles
//! find: on the Cornell box (rectangles and cubes: 36 triangles, 18
//! parallelograms) random rays from inside the room and from its surfaces
//! hit the same shape at the same point as the watertight triangle test,
//! with every BVH layout this CPU runs; the BVH's answers equal a brute-force
//! loop's bit for bit; and a room of rectangles and a cube renders the same
//! image, within the standard error, either way.

use glam::{Vec2, Vec3};
use quasar::geometry::bvh_wide::BvhWidth;
use quasar::geometry::ray::spawn_ray;
use quasar::geometry::Ray;
use quasar::load::{load_cornell_box, load_scene_str, LoadOptions, LoadedScene};
use quasar::sampling::pcg32::Pcg32;
use quasar::sampling::warp::square_to_uniform_sphere;
use quasar::scene::Scene;

mod film_stats;
use film_stats::{deviation, render_independent};

fn options(triangles_only: bool) -> LoadOptions {
    LoadOptions {
        triangles_only,
        ..Default::default()
    }
}

/// The Cornell box's geometry rebuilt with `width`, with or without
/// parallelograms (no lights: only ray queries are asked of it).
fn cornell(width: BvhWidth, parallelograms: bool) -> Scene {
    let loaded = load_cornell_box(&LoadOptions::default()).unwrap();
    let s = &loaded.scene;
    Scene::with_accel(
        s.shapes.clone(),
        s.bsdfs.clone(),
        Vec::new(),
        width,
        parallelograms,
    )
}

/// Rays from random points inside the room's box in uniform directions,
/// and rays leaving the surface points the first ones hit (the path
/// tracer's rays), a third of each with a short `t_max`.
fn rays(scene: &Scene, n: usize) -> Vec<Ray> {
    let b = scene.bounds();
    let mut rng = Pcg32::new(11, 4);
    let mut out = Vec::with_capacity(2 * n);
    for i in 0..n {
        let u = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
        let o = b.min + (0.02 + 0.96 * u) * b.extent();
        let d = square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()));
        let mut ray = Ray::new(o, d);
        if i % 3 == 0 {
            ray.t_max = b.extent().length() * rng.next_f32();
        }
        out.push(ray);
        if let Some(its) = scene.intersect(&Ray::new(o, d)) {
            let mut d2 = square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()));
            if d2.dot(its.hit.n) * d.dot(its.hit.n) > 0.0 {
                d2 = -d2; // back to the side the first ray came from
            }
            out.push(spawn_ray(its.hit.p, its.hit.n, d2));
        }
    }
    out
}

#[test]
fn the_cornell_box_is_eighteen_parallelograms() {
    let width = BvhWidth::fastest();
    assert_eq!(cornell(width, true).primitive_count(), 18);
    assert_eq!(cornell(width, false).primitive_count(), 36);
}

#[test]
fn parallelograms_hit_what_their_triangles_hit() {
    for width in [BvhWidth::Four, BvhWidth::Eight] {
        if !width.is_available() {
            eprintln!("skipping: this CPU does not run {width:?}");
            continue;
        }
        let (quads, tris) = (cornell(width, true), cornell(width, false));
        let rays = rays(&tris, 20_000);
        let (mut hits, mut differ) = (0, 0);
        for (i, ray) in rays.iter().enumerate() {
            match (quads.intersect(ray), tris.intersect(ray)) {
                (None, None) => {}
                (Some(q), Some(t)) => {
                    hits += 1;
                    // The boxes' bottoms lie in the floor's plane: a ray from
                    // inside a box meets both at one distance, and either may
                    // win the tie. Elsewhere the shape and normal must agree.
                    let same_point = (q.hit.p - t.hit.p).length() < 1e-4
                        && (q.t - t.t).abs() <= 1e-5 * t.t.max(1.0);
                    let same_surface = q.shape == t.shape && (q.hit.n - t.hit.n).length() < 1e-5;
                    let coplanar = q.hit.n.dot(t.hit.n).abs() > 0.99999;
                    if !same_point || !(same_surface || coplanar) {
                        differ += 1;
                        eprintln!("ray {i}: {:?} against {:?}", (q.shape, q.t), (t.shape, t.t));
                    }
                }
                (q, t) => {
                    differ += 1;
                    eprintln!("ray {i}: {:?} against {:?}", q.map(|h| h.t), t.map(|h| h.t));
                }
            }
            // Occlusion agrees with the closest hit of the same scene.
            assert_eq!(
                quads.occluded(ray),
                quads.intersect(ray).is_some(),
                "ray {i}"
            );
        }
        eprintln!(
            "{width:?}: {hits} hits of {} rays, {differ} differ",
            rays.len()
        );
        assert!(hits > rays.len() / 2, "{hits} hits");
        // A ray through an edge shared by two parallelograms may be decided
        // differently by their separate roundings; none did here.
        assert!(differ <= 2, "{differ} rays differ");
    }
}

#[test]
fn the_bvh_with_parallelograms_matches_brute_force() {
    for width in [BvhWidth::Four, BvhWidth::Eight] {
        if !width.is_available() {
            continue;
        }
        let scene = cornell(width, true);
        let (mut hits, mut ties) = (0, 0);
        for (i, ray) in rays(&scene, 5_000).iter().enumerate() {
            let fast = scene.intersect(ray);
            let slow = scene.intersect_brute_force(ray);
            match (fast, slow) {
                (None, None) => {}
                (Some(f), Some((s, _, t))) => {
                    assert_eq!(f.t.to_bits(), t.to_bits(), "ray {i}: distance");
                    // Where a box's bottom and the floor tie (rays from
                    // inside a box), the BVH's order and the loop's may
                    // pick either.
                    hits += 1;
                    ties += (f.shape != s) as u32;
                }
                (f, s) => panic!("ray {i}: bvh {:?} vs brute force {:?}", f.map(|h| h.t), s),
            }
            assert_eq!(scene.occluded(ray), slow.is_some(), "ray {i}: occlusion");
        }
        eprintln!("{width:?}: {hits} hits, {ties} ties between coplanar shapes");
        assert!(
            hits > 5_000 && ties * 100 < hits,
            "{hits} hits, {ties} ties"
        );
    }
}

/// A closed room of rectangles with a cube and a rectangle light: every
/// surface a parallelogram.
const ROOM: &str = r#"<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="70"/>
        <transform name="to_world">
            <lookat origin="0, 0, 0.95" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="32"/>
            <integer name="height" value="32"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.7"/></bsdf>
    <shape type="rectangle"><ref id="white"/>
        <transform name="to_world"><rotate x="1" angle="-90"/><translate y="-1"/></transform></shape>
    <shape type="rectangle"><ref id="white"/>
        <transform name="to_world"><rotate x="1" angle="90"/><translate y="1"/></transform></shape>
    <shape type="rectangle"><ref id="white"/>
        <transform name="to_world"><translate z="-1"/></transform></shape>
    <shape type="rectangle"><ref id="white"/>
        <transform name="to_world"><rotate y="1" angle="180"/><translate z="1"/></transform></shape>
    <shape type="rectangle"><bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.1, 0.1"/></bsdf>
        <transform name="to_world"><rotate y="1" angle="90"/><translate x="-1"/></transform></shape>
    <shape type="rectangle"><bsdf type="diffuse"><rgb name="reflectance" value="0.1, 0.6, 0.1"/></bsdf>
        <transform name="to_world"><rotate y="1" angle="-90"/><translate x="1"/></transform></shape>
    <shape type="cube"><ref id="white"/>
        <transform name="to_world"><scale value="0.3"/><rotate y="1" angle="30"/><translate x="0.3" y="-0.7" z="-0.3"/></transform></shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.25"/><rotate x="1" angle="90"/><translate y="0.99"/></transform>
        <emitter type="area"><rgb name="radiance" value="15"/></emitter>
    </shape>
</scene>"#;

fn room(triangles_only: bool) -> LoadedScene {
    load_scene_str(ROOM, "room.xml".as_ref(), &options(triangles_only)).unwrap()
}

#[test]
fn a_room_of_parallelograms_renders_as_its_triangles_do() {
    let (mut quads, mut tris) = (room(false), room(true));
    assert_eq!(quads.scene.primitive_count(), 7 + 6);
    assert_eq!(tris.scene.primitive_count(), 2 * (7 + 6));
    let a = render_independent(&mut quads, 256, 1);
    let b = render_independent(&mut tris, 256, 2);
    let (whole, block) = deviation(&a, &b, 8);
    eprintln!("parallelograms - triangles: {whole:+.2} SE, worst 8x8 block {block:.2} SE");
    assert!(
        whole.abs() < 3.0 && block < 4.0,
        "{whole:+.2} SE, block {block:.2}"
    );
    // The same seed gives an image close to the triangles' (the same paths
    // but where a rounding differs), far closer than independent noise.
    let c = render_independent(&mut quads, 256, 2);
    let (same_whole, _) = deviation(&c, &b, 8);
    assert!(same_whole.abs() < 0.5, "same seed: {same_whole:+.2} SE");
}
