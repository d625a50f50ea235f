//! The scene: shapes with their BSDFs and emitters, the BVH over them, and
//! the camera that looks at them.

pub mod bsdf;
pub mod camera;
mod cie_tables;
pub mod light;
pub mod spectrum;
pub mod texture;

use crate::geometry::triangle::{self, RayShear};
use crate::geometry::{Aabb, Bvh, Ray, Shape, ShapeGeometry, SurfaceHit};
use bsdf::Bsdf;
use glam::{Vec2, Vec3};
use light::{Light, LightContext, LightDistribution};
use std::sync::Arc;

/// A ray's closest hit.
#[derive(Clone, Copy, Debug)]
pub struct Intersection {
    /// Distance along the ray.
    pub t: f32,
    /// Index of the shape hit.
    pub shape: u32,
    /// Surface geometry at the hit.
    pub hit: SurfaceHit,
}

/// Shapes, materials and lights, with a BVH for ray queries.
#[derive(Debug)]
pub struct Scene {
    /// Shapes; `Shape::bsdf` and `Shape::light` index the lists below.
    pub shapes: Vec<Shape>,
    /// Materials.
    pub bsdfs: Vec<Arc<dyn Bsdf>>,
    /// Emitters.
    pub lights: Vec<Box<dyn Light>>,
    /// Light selection probabilities (proportional to power).
    pub light_distribution: LightDistribution,
    /// Indices of lights at infinity.
    pub infinite_lights: Vec<u32>,
    /// (shape, primitive) per BVH position.
    prims: Vec<(u32, u32)>,
    /// Triangle vertices per BVH position (unused for analytic shapes),
    /// so that a leaf's triangles are read without indirection.
    triangles: Vec<[Vec3; 3]>,
    bvh: Bvh,
    bounds: Aabb,
}

impl Scene {
    /// Builds the BVH and the light distribution.
    pub fn new(
        shapes: Vec<Shape>,
        bsdfs: Vec<Arc<dyn Bsdf>>,
        lights: Vec<Box<dyn Light>>,
    ) -> Scene {
        let mut prims = Vec::new();
        let mut boxes = Vec::new();
        for (s, shape) in shapes.iter().enumerate() {
            for i in 0..shape.primitive_count() {
                let b = shape.primitive_bounds(i);
                if b.min.is_finite() && b.max.is_finite() {
                    prims.push((s as u32, i));
                    boxes.push(b);
                }
            }
        }
        let mut bvh = Bvh::build(&boxes);
        let prims = bvh.reorder(&prims);
        let triangles = prims
            .iter()
            .map(|&(s, i)| match &shapes[s as usize].geometry {
                ShapeGeometry::Mesh(m) => {
                    let [a, b, c] = m.indices[i as usize];
                    [
                        m.positions[a as usize],
                        m.positions[b as usize],
                        m.positions[c as usize],
                    ]
                }
                _ => [Vec3::NAN; 3],
            })
            .collect();
        let bounds = bvh.bounds();
        let infinite_lights = (0..lights.len() as u32)
            .filter(|&i| lights[i as usize].is_infinite())
            .collect();
        let mut scene = Scene {
            shapes,
            bsdfs,
            lights,
            light_distribution: LightDistribution::default(),
            infinite_lights,
            prims,
            triangles,
            bvh,
            bounds,
        };
        let ctx = scene.light_context();
        let powers: Vec<f32> = scene.lights.iter().map(|l| l.power(&ctx)).collect();
        scene.light_distribution = LightDistribution::new(&powers);
        scene
    }

    /// Bounds of all finite geometry.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Number of primitives (triangles, spheres, disks) in the BVH.
    pub fn primitive_count(&self) -> usize {
        self.prims.len()
    }

    /// What lights need to know of the scene.
    pub fn light_context(&self) -> LightContext<'_> {
        let (center, radius) = if self.bounds.is_empty() {
            (Vec3::ZERO, 1.0)
        } else {
            (self.bounds.center(), 0.5 * self.bounds.extent().length())
        };
        LightContext {
            shapes: &self.shapes,
            scene_center: center,
            scene_radius: radius,
        }
    }

    /// The closest hit along the ray.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Intersection> {
        let shear = RayShear::new(ray.o, ray.d);
        let mut coords = Vec2::ZERO;
        let (prim, t) = self.bvh.intersect(ray, |p, t_max| {
            let (t, c) = self.intersect_primitive(p, ray, &shear, t_max)?;
            coords = c;
            Some(t)
        })?;
        // `coords` belongs to the last accepted hit, which is the closest.
        let (s, i) = self.prims[prim as usize];
        let hit = self.shapes[s as usize].surface(i, ray, t, coords);
        Some(Intersection { t, shape: s, hit })
    }

    /// True when something blocks the ray on (0, t_max).
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        let shear = RayShear::new(ray.o, ray.d);
        self.bvh.occluded(ray, |p, t_max| {
            self.intersect_primitive(p, ray, &shear, t_max).is_some()
        })
    }

    #[inline(always)]
    fn intersect_primitive(
        &self,
        p: u32,
        ray: &Ray,
        shear: &RayShear,
        t_max: f32,
    ) -> Option<(f32, Vec2)> {
        let [a, b, c] = self.triangles[p as usize];
        if !a.x.is_nan() {
            return triangle::intersect(shear, t_max, a, b, c)
                .map(|(t, b1, b2)| (t, Vec2::new(b1, b2)));
        }
        let (s, i) = self.prims[p as usize];
        self.shapes[s as usize].intersect(i, ray, shear, t_max)
    }

    /// Intersects by testing every primitive (for tests of the BVH).
    pub fn intersect_brute_force(&self, ray: &Ray) -> Option<(u32, u32, f32)> {
        let shear = RayShear::new(ray.o, ray.d);
        let mut best: Option<(u32, u32, f32)> = None;
        for &(s, i) in &self.prims {
            let t_max = best.map_or(ray.t_max, |b| b.2);
            if let Some((t, _)) = self.shapes[s as usize].intersect(i, ray, &shear, t_max) {
                best = Some((s, i, t));
            }
        }
        best
    }
}
