//! The BVH finds exactly the hits a brute-force loop over all primitives
//! finds, on random rays over a real mesh (the Stanford bunny), with every
//! node layout this CPU runs; and the 4-wide and 8-wide layouts find the
//! very same hits, on the bunny and on a subdivided bunny large enough for
//! the 8-wide traversal's prefetching path.

use glam::{Vec2, Vec3};
use quasar::geometry::bvh_wide::BvhWidth;
use quasar::geometry::shape::TriangleMesh;
use quasar::geometry::{Ray, Shape, ShapeGeometry};
use quasar::load::mesh::load_obj;
use quasar::sampling::pcg32::Pcg32;
use quasar::sampling::warp::square_to_uniform_sphere;
use quasar::scene::Scene;
use std::path::Path;

/// Splits each triangle into four at its edge midpoints.
fn subdivide(positions: &[Vec3], indices: &[[u32; 3]]) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut p = Vec::with_capacity(indices.len() * 6);
    let mut ix = Vec::with_capacity(indices.len() * 4);
    for &[a, b, c] in indices {
        let [a, b, c] = [a, b, c].map(|i| positions[i as usize]);
        let base = p.len() as u32;
        p.extend_from_slice(&[a, b, c, 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)]);
        let [a, b, c, ab, bc, ca] = std::array::from_fn(|i| base + i as u32);
        ix.extend_from_slice(&[[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    (p, ix)
}

fn bunny_scene(width: BvhWidth) -> Option<Scene> {
    bunny_scene_subdivided(width, 0)
}

/// The bunny, each triangle split into four `times` times.
fn bunny_scene_subdivided(width: BvhWidth, times: u32) -> Option<Scene> {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/meshes/stanford-bunny.obj"
    ));
    if !path.exists() {
        eprintln!("skipping: {} is absent", path.display());
        return None;
    }
    let m = load_obj(path).unwrap();
    let (mut positions, mut indices) = (m.positions, m.indices);
    for _ in 0..times {
        (positions, indices) = subdivide(&positions, &indices);
    }
    let mesh = TriangleMesh::new(positions, None, None, indices);
    let mut shapes = vec![Shape {
        geometry: ShapeGeometry::Mesh(mesh),
        flip_normals: false,
        bsdf: 0,
        light: None,
        name: "bunny".into(),
    }];
    // And a few analytic shapes among the triangles.
    shapes.push(Shape {
        geometry: ShapeGeometry::Sphere(quasar::geometry::shape::Sphere {
            center: Vec3::new(0.0, 0.1, 0.0),
            radius: 0.03,
            to_object: glam::Affine3A::IDENTITY,
        }),
        flip_normals: false,
        bsdf: 0,
        light: None,
        name: "sphere".into(),
    });
    // Triangles only: midpoint subdivision makes a quarter of the
    // triangles pairs that form parallelograms, which would leave the
    // subdivided mesh below the prefetching threshold and test the
    // parallelograms (`tests/parallelogram.rs` does) instead of the
    // triangles.
    Some(Scene::with_accel(shapes, vec![], vec![], width, false))
}

/// Rays from around the mesh's box: half aimed at a point of the box (so
/// that most hit), half uniform on the sphere; a third with a short t_max.
fn bunny_rays(scene: &Scene, n: usize) -> Vec<Ray> {
    let b = scene.bounds();
    let mut rng = Pcg32::new(1, 2);
    (0..n)
        .map(|i| {
            let u = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            let o = b.min - 0.2 * b.extent() + u * 1.4 * b.extent();
            let d = if i % 2 == 0 {
                let t =
                    b.min + Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * b.extent();
                (t - o).normalize()
            } else {
                square_to_uniform_sphere(Vec2::new(rng.next_f32(), rng.next_f32()))
            };
            let mut ray = Ray::new(o, d);
            if i % 3 == 0 {
                ray.t_max = 0.5 * b.extent().length() * rng.next_f32();
            }
            ray
        })
        .collect()
}

fn matches_brute_force(width: BvhWidth, n: usize) {
    if !width.is_available() {
        eprintln!("skipping: this CPU does not run {width:?}");
        return;
    }
    let Some(scene) = bunny_scene(width) else {
        return;
    };
    assert_eq!(scene.bvh_width(), width);
    assert!(scene.primitive_count() > 60_000);
    if width == BvhWidth::Eight {
        // The SAH collapse fills the nodes (2,135 of 6.64 children; the
        // greedy collapse it replaced gave 4,310 nodes).
        let fill = scene.bvh().mean_fill();
        assert!(fill > 6.3, "mean node fill {fill}");
        assert!(
            scene.bvh().node_count() < 2_600,
            "{} nodes",
            scene.bvh().node_count()
        );
    }
    let mut hits = 0;
    for (i, ray) in bunny_rays(&scene, n).iter().enumerate() {
        let fast = scene.intersect(ray);
        let slow = scene.intersect_brute_force(ray);
        match (fast, slow) {
            (None, None) => {}
            (Some(f), Some((s, _, t))) => {
                hits += 1;
                assert_eq!(f.t, t, "ray {i}: distance");
                assert_eq!(f.shape, s, "ray {i}: shape");
            }
            (f, s) => panic!("ray {i}: bvh {:?} vs brute force {:?}", f.map(|h| h.t), s),
        }
        assert_eq!(scene.occluded(ray), slow.is_some(), "ray {i}: occlusion");
    }
    assert!(hits > n / 4, "only {hits} hits");
}

#[test]
fn bvh_matches_brute_force_on_the_bunny() {
    matches_brute_force(BvhWidth::Four, 3000);
}

#[test]
fn bvh8_matches_brute_force_on_the_bunny() {
    // Fewer rays: `four_and_eight_wide_find_identical_hits` covers more.
    matches_brute_force(BvhWidth::Eight, 1000);
}

/// Same distance, shape, primitive and barycentrics, bit for bit.
#[test]
fn four_and_eight_wide_find_identical_hits() {
    identical_hits(0, 20_000, 5_000);
}

/// The same on 278k triangles, where the 8-wide traversal prefetches.
#[test]
fn four_and_eight_wide_find_identical_hits_when_prefetching() {
    identical_hits(1, 5_000, 1_250);
}

fn identical_hits(subdivisions: u32, n: usize, min_hits: u32) {
    if !BvhWidth::Eight.is_available() {
        eprintln!("skipping: this CPU does not run the 8-wide BVH");
        return;
    }
    let (Some(four), Some(eight)) = (
        bunny_scene_subdivided(BvhWidth::Four, subdivisions),
        bunny_scene_subdivided(BvhWidth::Eight, subdivisions),
    ) else {
        return;
    };
    assert!(!four.bvh().prefetches());
    assert_eq!(eight.bvh().prefetches(), subdivisions > 0);
    let key = |h: Option<quasar::scene::RawHit>| {
        h.map(|h| {
            (
                h.t.to_bits(),
                h.shape,
                h.prim,
                h.coords.x.to_bits(),
                h.coords.y.to_bits(),
            )
        })
    };
    let mut hits = 0;
    for (i, ray) in bunny_rays(&four, n).iter().enumerate() {
        let (a, b) = (key(four.closest_hit(ray)), key(eight.closest_hit(ray)));
        assert_eq!(a, b, "ray {i}");
        assert_eq!(four.occluded(ray), eight.occluded(ray), "ray {i}");
        hits += a.is_some() as u32;
    }
    assert!(hits > min_hits, "only {hits} hits");
}
