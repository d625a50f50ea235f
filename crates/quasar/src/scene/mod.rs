//! The scene: shapes with their BSDFs and emitters, the BVH over them, and
//! the camera that looks at them.

pub mod bsdf;
pub mod camera;
mod cie_tables;
pub mod light;
pub mod spectrum;
pub mod texture;

use crate::geometry::bvh_wide::BvhWidth;
use crate::geometry::bvh_wide::{Leaf, QUAD_HIT};
use crate::geometry::parallelogram::Parallelogram;
use crate::geometry::sphere_packet::SpherePacket;
use crate::geometry::triangle::RayShear;
use crate::geometry::triangle_packet::LANES;
use crate::geometry::{Aabb, Bvh, Ray, Shape, ShapeGeometry, SurfaceHit, WideBvh};
use bsdf::Bsdf;
use glam::{Vec2, Vec3};
use light::{DeltaLights, Light, LightContext, LightDistribution, LightSampler, LightSamples};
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

impl Intersection {
    /// A placeholder for [`Scene::intersect_shading_into`] to write over.
    pub(crate) const UNSET: Intersection = Intersection {
        t: 0.0,
        shape: u32::MAX,
        hit: SurfaceHit {
            p: Vec3::ZERO,
            n: Vec3::Z,
            shading: crate::geometry::frame::Frame {
                s: Vec3::X,
                t: Vec3::Y,
                n: Vec3::Z,
            },
            uv: Vec2::ZERO,
        },
    };
}

/// Shapes, materials and lights, with a BVH for ray queries.
#[derive(Debug)]
pub struct Scene {
    /// Shapes; `Shape::bsdf` and `Shape::light` index the lists below.
    /// A shape's material, and the materials themselves, are read into
    /// per-shape tables when the scene is built (`uv_needed`, `diffuse`):
    /// to change them, build a new scene.
    pub shapes: Vec<Shape>,
    /// Materials.
    pub bsdfs: Vec<Arc<dyn Bsdf>>,
    /// Emitters.
    pub lights: Vec<Box<dyn Light>>,
    /// The light choice of each [`LightSampler`] (in its declaration
    /// order): over every light, over the lights other than the delta
    /// lights (when those are sampled apart, [`DeltaLights`]), and the
    /// probability-1 distribution of the lights other than the delta lights
    /// sampled at every vertex ([`LightSamples::All`]).
    light_choice: [[LightDistribution; 3]; 3],
    /// Per [`LightSampler`], how many lights other than the delta lights it
    /// gives a probability (what [`Scene::samples_every_light`] and
    /// [`Scene::samples_delta_lights_apart`] decide on, per vertex).
    nondelta_chosen: [usize; 3],
    /// Indices of the delta lights (point, spot, directional).
    pub delta_lights: Vec<u32>,
    /// Indices of lights at infinity.
    pub infinite_lights: Vec<u32>,
    /// (shape, primitive) per BVH slot; `NO_PRIM` pads a leaf to whole
    /// packets.
    prims: Vec<(u32, u32)>,
    /// The BVH, with the triangle vertices of its slots in SIMD packets
    /// (NaN lanes for analytic shapes and padding), so that a leaf's
    /// triangles are read without indirection.
    bvh: WideBvh,
    /// Per triangle packet, a bit per lane that holds an analytic
    /// primitive: the leaves that hold some are mostly triangles, and
    /// testing each lane for a triangle cost more than the sphere tests.
    analytic_lanes: Vec<u8>,
    /// Per triangle packet (and one past the last): the first packet from
    /// it on that holds an analytic primitive (`u32::MAX` where none), so a
    /// leaf's analytic packets are found without reading the others.
    next_analytic: Vec<u32>,
    /// Per triangle packet whose analytic lanes are all spheres: its index
    /// in `sphere_packets` (`u32::MAX` elsewhere), whose lanes are tested
    /// at once (a single sphere alone: its test stops at a negative
    /// discriminant).
    sphere_packet: Vec<u32>,
    sphere_packets: Vec<SpherePacket>,
    /// Pairs of mesh triangles intersected as one parallelogram
    /// ([`Parallelogram`], tested by the BVH): the slot of such a pair
    /// names its first triangle, and `slot_quad` the index of the pair here.
    quads: Vec<Quad>,
    /// Per slot, its index in `quads` (`u32::MAX` where none; empty where
    /// `quads` is).
    slot_quad: Vec<u32>,
    /// Per shape: its BSDF reads uv ([`Bsdf::reads_uv`]), so a hit needs it.
    uv_needed: Vec<bool>,
    /// Per shape: its BSDF when that is a [`bsdf::Diffuse`] (a copy, the
    /// same parameters), so the integrators reach the commonest material
    /// without a dynamic call ([`Scene::diffuse_bsdf`]).
    diffuse: Vec<Option<bsdf::Diffuse>>,
    /// Per shape: the index of its plane's environment-map sampling table
    /// ([`light::EnvironmentMap::add_plane`]), [`BY_NORMAL`] where it
    /// samples by its normal's cell, [`NO_ENV_TABLE`] where the map alone
    /// ([`Scene::env_table`]).
    env_table: Vec<u8>,
    /// Per shape: its BSDF lets light through undeviated
    /// ([`Bsdf::straight_transmittance`]).
    sheet: Vec<bool>,
    /// The sheets' bounding boxes, padded (none: the scene has no sheet):
    /// a stopped shadow ray that meets none of them was stopped by an
    /// opaque surface, with no closest-hit query to tell.
    sheet_boxes: Vec<Aabb>,
    prim_count: usize,
    bounds: Aabb,
}

/// Pads `Scene::prims` where a leaf has no primitive.
const NO_PRIM: (u32, u32) = (u32::MAX, u32::MAX);

/// Two triangles of a mesh intersected as one parallelogram.
#[derive(Clone, Copy, Debug)]
struct Quad {
    shape: u32,
    /// The first triangle (the one its slot names) and the second.
    tris: [u32; 2],
    geometry: Parallelogram,
}

/// The pairs of consecutive triangles `(2 k, 2 k + 1)` of `shape` that form
/// parallelograms, as `(first triangle, parallelogram)`: what a
/// `rectangle`, a `cube` and an OBJ file's quads are made of. None unless
/// at least [`MIN_PAIRED`] of the mesh's triangles pair up: a leaf that
/// mixes parallelograms with triangles runs both tests and stores both
/// packets (a midpoint-subdivided mesh pairs a quarter of its triangles:
/// the 1.1M-triangle bunny then took 72.5 instead of 52.7 bytes a
/// triangle, and its incoherent rays a third more time).
fn parallelogram_pairs(shape: &Shape) -> Vec<(u32, Parallelogram)> {
    let ShapeGeometry::Mesh(m) = &shape.geometry else {
        return Vec::new();
    };
    let pairs: Vec<(u32, Parallelogram)> = (0..m.indices.len() / 2)
        .filter_map(|k| {
            let q =
                Parallelogram::of_triangles(&m.positions, m.indices[2 * k], m.indices[2 * k + 1])?;
            Some((2 * k as u32, q))
        })
        .collect();
    if (2 * pairs.len()) as f64 >= MIN_PAIRED * m.indices.len() as f64 {
        pairs
    } else {
        Vec::new()
    }
}

/// Least share of a mesh's triangles in parallelogram pairs for the mesh
/// to be intersected as parallelograms ([`parallelogram_pairs`]).
const MIN_PAIRED: f64 = 0.9;

/// Least share of a scene's BVH primitives that parallelograms must be for
/// the scene to use them: a leaf's check for them costs a few instructions
/// on every leaf a ray visits, which a floor among a mesh's thousands of
/// triangles does not repay (`scenes/spot-sky.xml`: 5.7 M instructions
/// more at 1 spp with its floor as one parallelogram).
const MIN_QUAD_SHARE: f64 = 0.25;

/// Bytes the ray-casting structures take.
#[derive(Clone, Copy, Debug, Default)]
pub struct AccelMemory {
    /// BVH nodes.
    pub nodes: usize,
    /// Triangle packets (vertices in SIMD layout).
    pub triangles: usize,
    /// The (shape, primitive) index of each slot.
    pub indices: usize,
}

impl AccelMemory {
    /// Everything together.
    pub fn total(&self) -> usize {
        self.nodes + self.triangles + self.indices
    }
}

/// A closest hit before its surface geometry is computed.
#[derive(Clone, Copy, Debug)]
pub struct RawHit {
    /// Distance along the ray.
    pub t: f32,
    /// Index of the shape hit.
    pub shape: u32,
    /// Index of the primitive within the shape.
    pub prim: u32,
    /// Primitive coordinates (barycentrics b1, b2 for triangles).
    pub coords: Vec2,
}

impl Scene {
    /// Builds the BVH (the fastest layout this CPU runs) and the light
    /// distribution.
    pub fn new(
        shapes: Vec<Shape>,
        bsdfs: Vec<Arc<dyn Bsdf>>,
        lights: Vec<Box<dyn Light>>,
    ) -> Scene {
        Self::with_bvh_width(shapes, bsdfs, lights, BvhWidth::fastest())
    }

    /// [`Scene::new`] with a chosen BVH layout (for tests and benchmarks;
    /// every layout gives the same hits).
    pub fn with_bvh_width(
        shapes: Vec<Shape>,
        bsdfs: Vec<Arc<dyn Bsdf>>,
        lights: Vec<Box<dyn Light>>,
        width: BvhWidth,
    ) -> Scene {
        Self::with_accel(shapes, bsdfs, lights, width, true)
    }

    /// [`Scene::with_bvh_width`], with the pairs of triangles that form
    /// parallelograms intersected as one primitive where `parallelograms`
    /// (the default; off, every triangle is tested as a triangle, with the
    /// watertight test).
    pub fn with_accel(
        shapes: Vec<Shape>,
        bsdfs: Vec<Arc<dyn Bsdf>>,
        mut lights: Vec<Box<dyn Light>>,
        width: BvhWidth,
        parallelograms: bool,
    ) -> Scene {
        let env_table = add_env_tables(&shapes, &bsdfs, &mut lights);
        let mut prims = Vec::new();
        let mut boxes = Vec::new();
        let mut quads = Vec::new();
        // Per build primitive, its index in `quads` (u32::MAX: none).
        let mut prim_quad = Vec::new();
        let mut shape_pairs: Vec<Vec<(u32, Parallelogram)>> = shapes
            .iter()
            .map(|shape| {
                if parallelograms {
                    parallelogram_pairs(shape)
                } else {
                    Vec::new()
                }
            })
            .collect();
        // Where parallelograms are a small part of the primitives, the
        // traversal's check for them in every leaf costs more than they save.
        let paired: usize = shape_pairs.iter().map(Vec::len).sum();
        let all: usize = shapes
            .iter()
            .map(|sh| sh.primitive_count() as usize)
            .sum::<usize>()
            - paired;
        if (paired as f64) < MIN_QUAD_SHARE * all as f64 {
            shape_pairs.iter_mut().for_each(Vec::clear);
        }
        for ((s, shape), pairs) in shapes.iter().enumerate().zip(shape_pairs) {
            if pairs.is_empty() {
                for i in 0..shape.primitive_count() {
                    let b = shape.primitive_bounds(i);
                    if b.min.is_finite() && b.max.is_finite() {
                        prims.push((s as u32, i));
                        boxes.push(b);
                        prim_quad.push(u32::MAX);
                    }
                }
                continue;
            }
            let mut pairs = pairs.into_iter().peekable();
            let mut i = 0;
            while i < shape.primitive_count() {
                let quad = pairs.next_if(|&(first, _)| first == i);
                let b = match quad {
                    Some(_) => shape
                        .primitive_bounds(i)
                        .union(shape.primitive_bounds(i + 1)),
                    None => shape.primitive_bounds(i),
                };
                if b.min.is_finite() && b.max.is_finite() {
                    prims.push((s as u32, i));
                    boxes.push(b);
                    prim_quad.push(match quad {
                        Some((_, geometry)) => {
                            quads.push(Quad {
                                shape: s as u32,
                                tris: [i, i + 1],
                                geometry,
                            });
                            quads.len() as u32 - 1
                        }
                        None => u32::MAX,
                    });
                }
                i += if quad.is_some() { 2 } else { 1 };
            }
        }
        let binary = Bvh::build(&boxes);
        let triangle_of = |p: u32| -> Option<[Vec3; 3]> {
            if prim_quad[p as usize] != u32::MAX {
                return None;
            }
            let (s, i) = prims[p as usize];
            match &shapes[s as usize].geometry {
                ShapeGeometry::Mesh(m) => {
                    let [a, b, c] = m.indices[i as usize];
                    Some([
                        m.positions[a as usize],
                        m.positions[b as usize],
                        m.positions[c as usize],
                    ])
                }
                _ => None,
            }
        };
        let quad_of = |p: u32| {
            quads
                .get(prim_quad[p as usize] as usize)
                .map(|q| q.geometry)
        };
        let bvh = if quads.is_empty() {
            WideBvh::build(&binary, width, triangle_of)
        } else {
            WideBvh::build_with_quads(&binary, width, triangle_of, quad_of)
        };
        drop(binary);
        let slots = bvh.slots();
        let prim_count = prims.len();
        let prims: Vec<(u32, u32)> = slots
            .iter()
            .map(|&p| prims.get(p as usize).copied().unwrap_or(NO_PRIM))
            .collect();
        let slot_quad: Vec<u32> = if quads.is_empty() {
            Vec::new()
        } else {
            slots
                .iter()
                .map(|&p| prim_quad.get(p as usize).copied().unwrap_or(u32::MAX))
                .collect()
        };
        let analytic_lanes: Vec<u8> = bvh
            .packets()
            .iter()
            .enumerate()
            .map(|(p, packet)| {
                (0..LANES)
                    .filter(|&lane| {
                        let slot = p * LANES + lane;
                        prims[slot] != NO_PRIM
                            && slot_quad.get(slot).is_none_or(|&q| q == u32::MAX)
                            && packet.vertices(lane).is_none()
                    })
                    .fold(0u8, |m, lane| m | 1 << lane)
            })
            .collect();
        let (mut sphere_packet, mut sphere_packets) = (Vec::new(), Vec::new());
        for (p, &lanes) in analytic_lanes.iter().enumerate() {
            let sphere = |lane: usize| {
                let (s, _) = prims[p * LANES + lane];
                match &shapes[s as usize].geometry {
                    ShapeGeometry::Sphere(sp) => Some(sp),
                    _ => None,
                }
            };
            let all = (0..LANES).filter(|&l| lanes >> l & 1 != 0);
            if lanes == 0 || !all.clone().all(|l| sphere(l).is_some()) {
                sphere_packet.push(u32::MAX);
                continue;
            }
            let mut packet = SpherePacket::default();
            for l in all {
                let sp = sphere(l).expect("a sphere");
                packet.set(l, sp.center, sp.radius);
            }
            sphere_packet.push(sphere_packets.len() as u32);
            sphere_packets.push(packet);
        }
        let mut next_analytic = vec![u32::MAX; analytic_lanes.len() + 1];
        for p in (0..analytic_lanes.len()).rev() {
            next_analytic[p] = if analytic_lanes[p] != 0 {
                p as u32
            } else {
                next_analytic[p + 1]
            };
        }
        let bounds = bvh.bounds();
        let infinite_lights = (0..lights.len() as u32)
            .filter(|&i| lights[i as usize].is_infinite())
            .collect();
        let uv_needed = shapes
            .iter()
            .map(|sh| bsdfs.get(sh.bsdf as usize).is_none_or(|b| b.reads_uv()))
            .collect();
        let diffuse = shapes
            .iter()
            .map(|sh| {
                let b = bsdfs.get(sh.bsdf as usize)?;
                b.as_diffuse().cloned()
            })
            .collect();
        let sheet: Vec<bool> = shapes
            .iter()
            .map(|sh| {
                bsdfs.get(sh.bsdf as usize).is_some_and(|b| {
                    b.straight_transmittance(&bsdf::BsdfContext::default(), 1.0)
                        .is_some()
                })
            })
            .collect();
        let sheet_boxes = shapes
            .iter()
            .zip(&sheet)
            .filter(|(_, &is)| is)
            .map(|(sh, _)| {
                let b = (0..sh.primitive_count())
                    .fold(Aabb::EMPTY, |b, i| b.union(sh.primitive_bounds(i)));
                let pad = Vec3::splat(1e-4) + b.extent() * 1e-3;
                Aabb {
                    min: b.min - pad,
                    max: b.max + pad,
                }
            })
            .collect();
        let mut scene = Scene {
            shapes,
            bsdfs,
            lights,
            light_choice: Default::default(),
            nondelta_chosen: [0; 3],
            delta_lights: Vec::new(),
            infinite_lights,
            prims,
            bvh,
            analytic_lanes,
            next_analytic,
            sphere_packet,
            sphere_packets,
            quads,
            slot_quad,
            uv_needed,
            diffuse,
            env_table,
            sheet,
            sheet_boxes,
            prim_count,
            bounds,
        };
        let ctx = scene.light_context();
        let powers: Vec<f32> = scene.lights.iter().map(|l| l.power(&ctx)).collect();
        let constant: Vec<bool> = scene
            .lights
            .iter()
            .map(|l| l.is_constant_environment())
            .collect();
        let delta: Vec<bool> = scene.lights.iter().map(|l| l.is_delta()).collect();
        scene.delta_lights = (0..delta.len() as u32)
            .filter(|&i| delta[i as usize])
            .collect();
        for s in [
            LightSampler::SkipConstant,
            LightSampler::Uniform,
            LightSampler::Power,
        ] {
            scene.light_choice[s as usize] = [
                s.distribution(&powers, &constant),
                s.distribution_without(&powers, &constant, &delta),
                s.every(&powers, &constant, &delta),
            ];
            scene.nondelta_chosen[s as usize] =
                scene.light_choice[s as usize][2].every_light().count();
        }
        scene
    }

    /// The light choice of `sampler` over every light.
    #[inline]
    pub fn light_selection(&self, sampler: LightSampler) -> &LightDistribution {
        &self.light_choice[sampler as usize][0]
    }

    /// The light choice of `sampler` over the lights other than the delta
    /// lights, for when those are sampled apart.
    #[inline]
    pub fn light_selection_without_delta(&self, sampler: LightSampler) -> &LightDistribution {
        &self.light_choice[sampler as usize][1]
    }

    /// The lights other than the delta lights that `sampler` gives a
    /// probability, each with probability 1 (for [`LightSamples::All`]).
    #[inline]
    pub fn light_selection_every(&self, sampler: LightSampler) -> &LightDistribution {
        &self.light_choice[sampler as usize][2]
    }

    /// Whether next-event estimation with `sampler` and `samples` takes a
    /// sample of every light at each vertex: where at least two lights
    /// other than the delta lights take part (with one, `one` is the same
    /// estimator).
    #[inline]
    pub fn samples_every_light(&self, sampler: LightSampler, samples: LightSamples) -> bool {
        let m = self.nondelta_chosen[sampler as usize];
        samples.all(m + self.delta_lights.len()) && m >= 2
    }

    /// Whether next-event estimation with `sampler` and `delta` samples
    /// every delta light at each vertex apart from the light choice. Not
    /// where it would make no difference: without delta lights, or with
    /// one that the choice over every light gives probability 1 anyway.
    #[inline]
    pub fn samples_delta_lights_apart(&self, sampler: LightSampler, delta: DeltaLights) -> bool {
        let n = self.delta_lights.len();
        let others = self.nondelta_chosen[sampler as usize] > 0;
        delta.all(n) && n >= 1 && (n >= 2 || others)
    }

    /// The environment-map sampling table ([`light::EnvironmentMap::table`])
    /// that serves the vertex `its` seen from direction `wi_world` (towards
    /// the viewer), where its shape's BSDF reflects only: its plane's where
    /// the shape is one of the planes with a table and is seen from the
    /// side its normal points to, else the cell of its shading normal
    /// turned towards the viewer ([`light::normal_tables`]);
    /// [`light::NO_TABLE`] on other surfaces.
    #[inline]
    pub fn env_table(&self, its: &Intersection, wi_world: Vec3) -> u16 {
        match self.env_table[its.shape as usize] {
            NO_ENV_TABLE => light::NO_TABLE,
            k if k != BY_NORMAL && wi_world.dot(its.hit.n) > 0.0 => k as u16,
            _ => {
                let n = its.hit.shading.n;
                let n = if wi_world.dot(n) < 0.0 { -n } else { n };
                light::NORMAL_TABLES + light::normal_tables::octahedral_cell(n) as u16
            }
        }
    }

    /// The BSDF of shape `s` if it is a [`bsdf::Diffuse`]: what
    /// [`Bsdf::as_diffuse`] gives, without the dynamic call.
    #[inline]
    pub fn diffuse_bsdf(&self, s: u32) -> Option<&bsdf::Diffuse> {
        self.diffuse[s as usize].as_ref()
    }

    /// Bounds of all finite geometry.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Number of primitives (triangles, spheres, disks) in the BVH.
    pub fn primitive_count(&self) -> usize {
        self.prim_count
    }

    /// Bytes the BVH and its triangle data take.
    pub fn accel_memory(&self) -> AccelMemory {
        AccelMemory {
            nodes: self.bvh.memory_bytes(),
            triangles: self.bvh.packet_bytes(),
            indices: self.prims.len() * std::mem::size_of::<(u32, u32)>(),
        }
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
            complete_light_pdfs: false,
        }
    }

    /// The closest hit along the ray, with its whole surface geometry.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Intersection> {
        self.intersect_with(ray, |_| true)
    }

    /// [`Scene::intersect`] for shading: the uv is left at zero where the
    /// shape's BSDF reads no texture ([`Bsdf::reads_uv`]; a sphere's `atan2`
    /// and `acos`, a mesh's uv interpolation saved). What the integrators
    /// use.
    #[inline]
    pub fn intersect_shading(&self, ray: &Ray) -> Option<Intersection> {
        self.intersect_with(ray, |s| self.uv_needed[s])
    }

    /// [`Scene::intersect_shading`] written into `its` (left as it was
    /// where nothing is hit, and false returned): the surface is then built
    /// in its final place, where a returned `Option` is built on the stack
    /// and copied, its 16-byte loads waiting on the narrower stores that
    /// wrote it (a failed store-to-load forward).
    #[inline(always)]
    pub fn intersect_shading_into(&self, ray: &Ray, its: &mut Intersection) -> bool {
        let Some(h) = self.closest_hit(ray) else {
            return false;
        };
        let s = h.shape as usize;
        its.t = h.t;
        its.shape = h.shape;
        its.hit = self.shapes[s].surface_with(h.prim, ray, h.t, h.coords, self.uv_needed[s]);
        true
    }

    #[inline(always)]
    fn intersect_with(&self, ray: &Ray, uv: impl Fn(usize) -> bool) -> Option<Intersection> {
        let h = self.closest_hit(ray)?;
        let s = h.shape as usize;
        let hit = self.shapes[s].surface_with(h.prim, ray, h.t, h.coords, uv(s));
        Some(Intersection {
            t: h.t,
            shape: h.shape,
            hit,
        })
    }

    /// The closest hit along the ray, without its surface geometry (what a
    /// ray-casting benchmark measures).
    #[inline(always)]
    pub fn closest_hit(&self, ray: &Ray) -> Option<RawHit> {
        let (slot, t, coords) = self.bvh.closest_hit_by(
            ray,
            || RayShear::new(ray.o, ray.d),
            |leaf, t_max| self.analytic_closest(leaf, ray, t_max),
        )?;
        if slot & QUAD_HIT != 0 {
            let q = &self.quads[self.slot_quad[slot & !QUAD_HIT] as usize];
            let (second, coords) = q.geometry.triangle_coords(coords.x, coords.y);
            return Some(RawHit {
                t,
                shape: q.shape,
                prim: q.tris[second as usize],
                coords,
            });
        }
        let (shape, prim) = self.prims[slot];
        Some(RawHit {
            t,
            shape,
            prim,
            coords,
        })
    }

    /// True when something blocks the ray on (0, t_max).
    #[inline(always)]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.bvh.occluded_by(
            ray,
            || RayShear::for_occlusion(ray.o, ray.d),
            |leaf, t_max| self.analytic_closest(leaf, ray, t_max).is_some(),
        )
    }

    /// Whether shape `s` lets light through undeviated (a thin dielectric
    /// sheet, [`Bsdf::straight_transmittance`]).
    #[inline]
    pub fn is_sheet(&self, s: u32) -> bool {
        self.sheet[s as usize]
    }

    /// The fraction of light that reaches the end of the shadow ray `ray`
    /// from its origin: 1 where nothing is in the way, 0 where an opaque
    /// surface is; through thin dielectric sheets (at most
    /// `max_sheets` of them), the product of their straight transmittances,
    /// the light that the path tracer's BSDF samples would carry through
    /// them undeviated (next-event estimation through window panes). In a
    /// scene without sheets, [`Scene::occluded`] alone.
    pub fn transmittance(&self, ray: &Ray, max_sheets: u32) -> Vec3 {
        if !self.occluded(ray) {
            return Vec3::ONE;
        }
        if self.sheet_boxes.is_empty() || max_sheets == 0 {
            return Vec3::ZERO;
        }
        let inv_d = ray.d.recip();
        if !self
            .sheet_boxes
            .iter()
            .any(|b| b.hit(ray.o, inv_d, ray.t_max).is_some())
        {
            return Vec3::ZERO;
        }
        let end = ray.t_max.is_finite().then(|| ray.o + ray.d * ray.t_max);
        let (mut ray, mut t, mut crossed) = (*ray, Vec3::ONE, 0u32);
        loop {
            let Some(its) = self.intersect_shading(&ray) else {
                return t;
            };
            if !self.sheet[its.shape as usize] || crossed >= max_sheets {
                return Vec3::ZERO;
            }
            let shape = &self.shapes[its.shape as usize];
            let ctx = bsdf::BsdfContext {
                uv: its.hit.uv,
                ..Default::default()
            };
            let cos = ray.d.normalize().dot(its.hit.shading.n);
            let Some(tr) = self.bsdfs[shape.bsdf as usize].straight_transmittance(&ctx, cos) else {
                return Vec3::ZERO;
            };
            t *= tr;
            crossed += 1;
            if t == Vec3::ZERO {
                return t;
            }
            let o = crate::geometry::ray::offset_origin(its.hit.p, its.hit.n, ray.d);
            ray = match end {
                Some(end) => Ray {
                    o,
                    d: end - o,
                    t_max: 1.0,
                },
                None => Ray {
                    o,
                    d: ray.d,
                    t_max: f32::INFINITY,
                },
            };
        }
    }

    /// The wide BVH (for statistics: node count, fill, memory).
    pub fn bvh(&self) -> &WideBvh {
        &self.bvh
    }

    /// The BVH layout in use.
    pub fn bvh_width(&self) -> BvhWidth {
        self.bvh.width()
    }

    /// The closest of a leaf's analytic primitives within `t_max`.
    #[cold]
    #[inline(never)]
    fn analytic_closest(
        &self,
        leaf: Leaf,
        ray: &Ray,
        mut t_max: f32,
    ) -> Option<(usize, f32, Vec2)> {
        let mut best = None;
        let packets = leaf.packets();
        let mut next = self.next_analytic[packets.start] as usize;
        while next < packets.end {
            let p = next;
            next = self.next_analytic[p + 1] as usize;
            if let Some(packet) = self.sphere_packets.get(self.sphere_packet[p] as usize) {
                // The same answer as the loop below (`sphere_packet.rs`).
                let lanes = self.analytic_lanes[p];
                let hit = if lanes.count_ones() == 1 {
                    let lane = lanes.trailing_zeros() as usize;
                    packet.closest_lane(lane, ray, t_max).map(|t| (lane, t))
                } else {
                    packet.closest(ray, t_max)
                };
                if let Some((lane, t)) = hit {
                    t_max = t;
                    best = Some((p * LANES + lane, t, Vec2::ZERO));
                }
                continue;
            }
            if let Some(hit) = self.analytic_lanes_closest(p, ray, t_max) {
                t_max = hit.1;
                best = Some(hit);
            }
        }
        best
    }

    /// The closest of packet `p`'s analytic lanes within `t_max`, lane by
    /// lane (out of line: inlined, the shapes' tests put their set-up in
    /// front of every leaf's search, most of which need none).
    #[inline(never)]
    fn analytic_lanes_closest(
        &self,
        p: usize,
        ray: &Ray,
        mut t_max: f32,
    ) -> Option<(usize, f32, Vec2)> {
        // Analytic lanes are never triangles, which alone read the shear.
        let shear = &RayShear::new(ray.o, ray.d);
        let mut best = None;
        let mut lanes = self.analytic_lanes[p];
        while lanes != 0 {
            let lane = lanes.trailing_zeros() as usize;
            lanes &= lanes - 1;
            let slot = p * LANES + lane;
            let (s, i) = self.prims[slot];
            if let Some((t, c)) = self.shapes[s as usize].intersect(i, ray, shear, t_max) {
                if t < t_max {
                    t_max = t;
                    best = Some((slot, t, c));
                }
            }
        }
        best
    }

    /// Intersects by testing every primitive (for tests of the BVH).
    pub fn intersect_brute_force(&self, ray: &Ray) -> Option<(u32, u32, f32)> {
        let shear = RayShear::new(ray.o, ray.d);
        let mut best: Option<(u32, u32, f32)> = None;
        for (slot, &(s, i)) in self.prims.iter().enumerate() {
            if (s, i) == NO_PRIM {
                continue;
            }
            let t_max = best.map_or(ray.t_max, |b| b.2);
            let quad = self
                .slot_quad
                .get(slot)
                .and_then(|&q| self.quads.get(q as usize));
            if let Some(q) = quad {
                if let Some((t, u, v)) = q.geometry.intersect(ray, t_max) {
                    let (second, _) = q.geometry.triangle_coords(u, v);
                    best = Some((s, q.tris[second as usize], t));
                }
            } else if let Some((t, _)) = self.shapes[s as usize].intersect(i, ray, &shear, t_max) {
                best = Some((s, i, t));
            }
        }
        best
    }
}

/// Largest angle (radians) between two triangles' normals that
/// [`plane_normal`] takes for one plane.
const PLANE_TOLERANCE: f32 = 1e-5;

/// Least [`light::normal_tables::BlockGrid::removable_variance`] (of a
/// plane's normal, or averaged over the cells of normals) for which an
/// environment map gets plane or normal tables: below it their lookups
/// cost more time than the variance they remove saves.
const MIN_REMOVABLE_VARIANCE: f64 = 0.05;

/// Bytes of plane tables an environment map may add (each is a copy of
/// the map: 16 bytes a texel and its sampling distribution).
const PLANE_TABLE_BUDGET: usize = 64 << 20;

/// `Scene::env_table` of a shape that samples environment maps by its
/// normal's cell, and of one that samples them alone.
const BY_NORMAL: u8 = 254;
const NO_ENV_TABLE: u8 = 255;

/// Whether `shape`'s BSDF reflects only (and light samples serve it).
fn reflects_only(shape: &Shape, bsdfs: &[Arc<dyn Bsdf>]) -> bool {
    bsdfs
        .get(shape.bsdf as usize)
        .is_some_and(|b| !b.is_delta() && b.reflects_only())
}

/// The unit normal (`flip_normals` applied) and the area of a planar
/// shape: a flat mesh all of whose triangles face one way, or a disk.
fn plane_normal(shape: &Shape) -> Option<(Vec3, f32)> {
    let n = match &shape.geometry {
        ShapeGeometry::Mesh(m) if m.normals.is_none() => {
            let mut n0: Option<Vec3> = None;
            for &[a, b, c] in &m.indices {
                let p = |i: u32| m.positions[i as usize];
                let f = (p(b) - p(a)).cross(p(c) - p(a)).normalize_or_zero();
                if f == Vec3::ZERO {
                    continue;
                }
                match n0 {
                    None => n0 = Some(f),
                    Some(n) if f.dot(n) > 0.0 && f.cross(n).length() <= PLANE_TOLERANCE => {}
                    Some(_) => return None,
                }
            }
            n0?
        }
        ShapeGeometry::Disk(d) => d.normal.normalize_or_zero(),
        _ => return None,
    };
    let n = if shape.flip_normals { -n } else { n };
    n.is_finite().then_some((n, shape.area()))
}

/// Gives the environment map among `lights` (where there is exactly one)
/// sampling tables for the planes of the largest planar reflecting shapes
/// ([`light::EnvironmentMap::add_plane`], at most [`light::MAX_PLANES`]
/// and [`PLANE_TABLE_BUDGET`] bytes) and, where other reflecting shapes
/// remain, its tables by normal; returns each shape's `Scene::env_table`.
fn add_env_tables(
    shapes: &[Shape],
    bsdfs: &[Arc<dyn Bsdf>],
    lights: &mut [Box<dyn Light>],
) -> Vec<u8> {
    let mut index = vec![NO_ENV_TABLE; shapes.len()];
    let mut maps = lights.iter_mut().filter_map(|l| l.as_envmap_mut());
    let (Some(env), None) = (maps.next(), maps.next()) else {
        return index;
    };
    // Planes: (normal, total area, shapes), shapes of one normal together.
    let mut planes: Vec<(Vec3, f32, Vec<usize>)> = Vec::new();
    for (s, shape) in shapes.iter().enumerate() {
        if !reflects_only(shape, bsdfs) {
            continue;
        }
        index[s] = BY_NORMAL;
        let Some((n, area)) = plane_normal(shape) else {
            continue;
        };
        match planes
            .iter_mut()
            .find(|(m, _, _)| n.dot(*m) > 0.0 && n.cross(*m).length() <= PLANE_TOLERANCE)
        {
            Some(plane) => {
                plane.1 += area;
                plane.2.push(s);
            }
            None => planes.push((n, area, vec![s])),
        }
    }
    planes.sort_by(|a, b| b.1.total_cmp(&a.1));
    let grid = env.block_grid();
    let useful = |v: f64| v >= MIN_REMOVABLE_VARIANCE;
    let (w, h) = env.resolution();
    let table_bytes = (w + 1) * h * 16 + w * h * 12;
    let most = light::MAX_PLANES.min(PLANE_TABLE_BUDGET / table_bytes.max(1));
    for (n, _, members) in planes.into_iter().take(most) {
        if !useful(grid.removable_variance(n)) {
            continue;
        }
        if let Some(k) = env.add_plane(n) {
            for s in members {
                index[s] = k;
            }
        }
    }
    // The planes' back sides sample by normal too.
    let by_normal = index.iter().any(|&k| k != NO_ENV_TABLE);
    if !(by_normal && useful(grid.mean_removable_variance()) && env.add_normal_tables(grid)) {
        for k in index.iter_mut().filter(|k| **k == BY_NORMAL) {
            *k = NO_ENV_TABLE;
        }
    }
    index
}
