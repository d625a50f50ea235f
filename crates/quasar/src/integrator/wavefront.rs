//! The wavefront execution of the `path` integrator: the paths of one tile
//! at one sample index advance together, one bounce a step, and the
//! shading of the common case (a diffuse or smooth plastic surface, under
//! any light) runs eight paths at a time (`integrator/shade8.rs`). Films that splat and
//! films that draw each sample's offset from the filter are both served
//! (`trace_splat`, `trace_pixels`).
//!
//! Every path computes exactly what [`super::path`]'s scalar tracer does:
//! its samples come from its own [`SampleStream`] (a pure function of
//! pixel, index and dimension, so batching changes no value), each lane
//! of the eight-wide kernel performs the scalar code's IEEE operations in
//! the same order, its contributions reach its radiance in the scalar
//! order, and the paths are handed to the film in the tile's (y, x) order.
//! The image is therefore bit-identical to the scalar tracer's
//! (`tests/wavefront.rs`). Every vertex the kernel does not cover (other
//! BSDFs, settings other than the defaults) runs the scalar code for that
//! lane.
//!
//! Ray queries stay per lane (`Scene::intersect_shading`,
//! `Scene::occluded`): the paths of a bounce are incoherent. What is
//! batched instead is work whose latency a lane-by-lane loop cannot hide:
//! the camera rays (eight in AVX lanes, `Camera::generate_rays`), the
//! kernel's light samples (taken at the start of each of its runs, an
//! environment map's in passes that prefetch its tables, a sphere light's
//! eight in AVX lanes) and the
//! environment lookups of escaped paths (`environment`). Each is a pure
//! function of its lane's values, so the batches change no value either.
//!
//! ```
//! use quasar::integrator::{Integrator, PathIntegrator};
//! let mut it = Integrator::default();
//! it.set("wavefront", "off").unwrap(); // the scalar tracer, path by path
//! assert!(matches!(it, Integrator::Path(PathIntegrator { wavefront: false, .. })));
//! ```

use super::path::{PathIntegrator, PathState, Tracer};
use super::shade8::Kernel;
use super::stochastic::Branching;
use super::Counters;
use crate::film::filter::Filter;
use crate::geometry::Ray;
use crate::sampling::{dims, SampleStream, Sampler};
use crate::scene::camera::Camera;
use crate::scene::light::{EnvCoords, LightContext};
use crate::scene::Scene;
use glam::{Vec2, Vec3};

/// One path of the batch.
#[derive(Clone, Copy)]
pub(crate) struct Lane {
    /// The ray of the next segment.
    pub(crate) ray: Ray,
    /// The path's state leaving its last vertex.
    pub(crate) st: PathState,
    /// The radiance gathered so far.
    pub(crate) l: Vec3,
}

/// The paths of one tile at one sample index, and their scratch space:
/// allocated once (the render loop keeps one per worker) and reused for every
/// tile and index.
pub struct Wavefront<'a> {
    streams: Vec<SampleStream<'a>>,
    lanes: Vec<Lane>,
    /// Film positions (pixels) of the lanes' camera samples, and their
    /// filter weights (1 where samples are splatted; 0 for a position off
    /// the film, whose lane traces nothing).
    pos: Vec<Vec2>,
    weight: Vec<f32>,
    /// The camera samples (film position in [0, 1]², lens) and their rays.
    film_pos: Vec<Vec2>,
    lens: Vec<Vec2>,
    rays: Vec<Ray>,
    /// Lanes that escaped towards infinite lights this bounce, and their
    /// directions' coordinates on the environment maps.
    escaped: Vec<u32>,
    coords: Vec<EnvCoords>,
    active: Vec<u32>,
    next: Vec<u32>,
    kernel: Option<Kernel>,
}

impl<'a> Wavefront<'a> {
    /// Room for `n` paths; the eight-wide kernel where the CPU has AVX2 and
    /// the integrator's settings are the ones it implements.
    pub fn new(n: usize, integrator: &PathIntegrator, scene: &Scene) -> Self {
        Self::with_kernel(n, Kernel::new(integrator, n, scene))
    }

    /// The same as [`Wavefront::new`], without the eight-wide kernel: every
    /// vertex by the scalar code, in lockstep (for measurements and tests).
    pub fn scalar(n: usize) -> Self {
        Self::with_kernel(n, None)
    }

    fn with_kernel(n: usize, kernel: Option<Kernel>) -> Self {
        Wavefront {
            streams: Vec::with_capacity(n),
            lanes: Vec::with_capacity(n),
            pos: Vec::with_capacity(n),
            weight: Vec::with_capacity(n),
            film_pos: Vec::with_capacity(n),
            lens: Vec::with_capacity(n),
            rays: Vec::with_capacity(n),
            escaped: Vec::with_capacity(ESCAPED_BATCH),
            coords: Vec::new(),
            active: Vec::with_capacity(n),
            next: Vec::with_capacity(n),
            kernel,
        }
    }

    /// Whether the eight-wide kernel runs: the CPU has AVX2 and FMA, the
    /// settings are those it implements, and the scene has a diffuse
    /// surface (one- or two-sided, constant or textured) or a smooth
    /// plastic with constant reflectances. Without it the
    /// lockstep batch only adds work, so the render loop then traces path
    /// by path (the same image).
    pub fn has_kernel(&self) -> bool {
        self.kernel.is_some()
    }

    /// Vertices the eight-wide kernel has shaded (0 without it).
    pub fn kernel_vertices(&self) -> u64 {
        self.kernel.as_ref().map_or(0, |k| k.admitted)
    }

    /// Traces sample `index` of the pixels `(x0..x0 + w, y0..y0 + h)` and
    /// hands each path's film position and radiance (maybe not finite) to
    /// `emit`, in (y, x) order: what [`crate::render::sample_splat`] computes
    /// pixel by pixel.
    #[allow(clippy::too_many_arguments)]
    pub fn trace_splat(
        &mut self,
        it: &PathIntegrator,
        scene: &Scene,
        camera: &Camera,
        film_size: (u32, u32),
        lights: &LightContext,
        sampler: &'a dyn Sampler,
        tile: (u32, u32, u32, u32),
        index: u32,
        counters: &mut Counters,
        mut emit: impl FnMut(Vec2, Vec3),
    ) {
        let args = (it, scene, camera, film_size, lights, sampler);
        self.trace(args, None, tile, index, counters, |pos, _, l| emit(pos, l));
    }

    /// Traces sample `index` of the pixels `(x0..x0 + w, y0..y0 + h)`, the
    /// film offset drawn from `filter` (filter importance sampling), and
    /// hands each path's radiance (maybe not finite) and filter weight to
    /// `emit`, in (y, x) order: what [`crate::render::sample_pixel`]
    /// computes pixel by pixel (radiance and weight zero for a position off
    /// the film).
    #[allow(clippy::too_many_arguments)]
    pub fn trace_pixels(
        &mut self,
        it: &PathIntegrator,
        scene: &Scene,
        camera: &Camera,
        filter: &Filter,
        film_size: (u32, u32),
        lights: &LightContext,
        sampler: &'a dyn Sampler,
        tile: (u32, u32, u32, u32),
        index: u32,
        counters: &mut Counters,
        mut emit: impl FnMut(Vec3, f32),
    ) {
        let args = (it, scene, camera, film_size, lights, sampler);
        self.trace(args, Some(filter), tile, index, counters, |_, w, l| {
            emit(l, w)
        });
    }

    /// [`Self::trace_splat`] (no filter) or [`Self::trace_pixels`]
    /// (inlined into each: out of line it cost the Cornell box 2 % more
    /// instructions).
    #[allow(clippy::type_complexity)]
    #[inline(always)]
    fn trace(
        &mut self,
        (it, scene, camera, film_size, lights, sampler): (
            &PathIntegrator,
            &Scene,
            &Camera,
            (u32, u32),
            &LightContext,
            &'a dyn Sampler,
        ),
        filter: Option<&Filter>,
        (x0, y0, w, h): (u32, u32, u32, u32),
        index: u32,
        counters: &mut Counters,
        mut emit: impl FnMut(Vec2, f32, Vec3),
    ) {
        let scale = Vec2::new(1.0 / film_size.0 as f32, 1.0 / film_size.1 as f32);
        self.streams.clear();
        self.lanes.clear();
        self.film_pos.clear();
        self.lens.clear();
        self.rays.clear();
        self.pos.clear();
        self.weight.clear();
        self.active.clear();
        for y in 0..h {
            for x in 0..w {
                let (px, py) = (x0 + x, y0 + y);
                let mut stream = SampleStream::new(sampler, (px, py), index);
                // `sample_splat`'s and `sample_pixel`'s camera samples.
                let (pos, film_pos, weight, on) = match filter {
                    None => {
                        let pos = Vec2::new(px as f32, py as f32) + stream.next_2d();
                        (pos, pos * scale, 1.0, true)
                    }
                    Some(f) => {
                        let (offset, weight) = f.sample(stream.next_2d());
                        let centre = Vec2::new(px as f32 + 0.5, py as f32 + 0.5);
                        let film_pos = (centre + offset) * scale;
                        let on =
                            film_pos.cmpge(Vec2::ZERO).all() && film_pos.cmplt(Vec2::ONE).all();
                        (Vec2::ZERO, film_pos, if on { weight } else { 0.0 }, on)
                    }
                };
                let lens = stream.next_2d();
                stream.seek(dims::CAMERA);
                // Off the film nothing is traced (radiance and weight 0).
                if it.max_depth != 0 && on {
                    self.active.push(self.streams.len() as u32);
                }
                self.film_pos.push(film_pos);
                self.lens.push(lens);
                self.streams.push(stream);
                self.pos.push(pos);
                self.weight.push(weight);
            }
        }
        // The camera rays, eight at a time.
        camera.generate_rays(&self.film_pos, &self.lens, &mut self.rays);
        // Field by field into the lanes' memory: a whole `Lane` built on the
        // stack first is copied back in 16-byte loads that wait on the
        // ray's overlapping stores (a failed store-to-load forward), and
        // filling the lanes before writing their fields doubles the stores
        // (spot-sky, whose paths are short, 5 % slower).
        let n = self.rays.len();
        self.lanes.reserve(n);
        for (slot, ray) in self.lanes.spare_capacity_mut().iter_mut().zip(&self.rays) {
            let p = slot.as_mut_ptr();
            // SAFETY: `p` points to a lane's uninitialized memory; each field
            // is written once, with no read.
            unsafe {
                std::ptr::addr_of_mut!((*p).ray).write(*ray);
                std::ptr::addr_of_mut!((*p).st).write(PathState::camera(ray));
                std::ptr::addr_of_mut!((*p).l).write(Vec3::ZERO);
            }
        }
        // SAFETY: the first `n` lanes were written above (`lanes` was
        // cleared, and `reserve` made room for `n`).
        unsafe { self.lanes.set_len(n) };
        let max_depth = if it.max_depth < 0 {
            u32::MAX
        } else {
            it.max_depth as u32
        };
        // Escaped paths are batched where an environment map is among the
        // infinite lights (its cache misses); otherwise they are finished
        // at once.
        let env_batch = scene
            .infinite_lights
            .iter()
            .any(|&li| scene.lights[li as usize].as_envmap().is_some());
        let mut its = crate::scene::Intersection::UNSET;
        while !self.active.is_empty() {
            self.next.clear();
            if let Some(k) = &mut self.kernel {
                k.begin();
            }
            for &i in &self.active {
                let lane = &mut self.lanes[i as usize];
                let mut t = Tracer {
                    it,
                    scene,
                    lights,
                    stream: &mut self.streams[i as usize],
                    counters,
                    branching: Branching::NONE,
                    max_depth,
                };
                let mut escaped = false;
                if !t.hit(&lane.ray, &lane.st, &mut lane.l, &mut escaped, &mut its) {
                    if escaped && !env_batch {
                        Tracer::environment(
                            it,
                            scene,
                            lights,
                            &lane.ray,
                            &lane.st,
                            &mut lane.l,
                            None,
                        );
                    } else if escaped {
                        self.escaped.push(i);
                        if self.escaped.len() == ESCAPED_BATCH {
                            let batch = (&mut self.escaped, &mut self.coords);
                            environment(it, scene, lights, &mut self.lanes, batch);
                        }
                    }
                    continue;
                }
                if let Some(k) = &mut self.kernel {
                    if k.admit(scene, lights, i, &its, lane, t.stream) {
                        if k.delta_apart() {
                            // The scalar code's delta-light samples, in its
                            // order: before the kernel's light sample.
                            t.delta_lights_at(&its, -lane.ray.d, &lane.st, &mut lane.l);
                        }
                        if k.is_full() {
                            k.run(scene, lights, &mut self.lanes, &mut self.next, counters);
                            k.begin();
                        }
                        continue;
                    }
                }
                let (wi_world, st) = (-lane.ray.d, lane.st);
                // A tracer of its own for the (rare) scalar vertex: the one
                // above never has its address taken, so it stays in registers.
                let mut t = Tracer {
                    stream: t.stream,
                    counters: t.counters,
                    ..t
                };
                if let Some((r, s)) = t.scatter_path(&its, wi_world, &st, &mut lane.l) {
                    lane.ray = r;
                    lane.st = s;
                    self.next.push(i);
                }
            }
            if let Some(k) = &mut self.kernel {
                k.run(scene, lights, &mut self.lanes, &mut self.next, counters);
            }
            if !self.escaped.is_empty() {
                let batch = (&mut self.escaped, &mut self.coords);
                environment(it, scene, lights, &mut self.lanes, batch);
            }
            std::mem::swap(&mut self.active, &mut self.next);
        }
        for ((lane, &pos), &weight) in self.lanes.iter().zip(&self.pos).zip(&self.weight) {
            emit(pos, weight, lane.l);
        }
    }
}

/// Adds the infinite lights' radiance to the paths in `escaped` (their last
/// contribution, so its place among the other lanes' work changes nothing),
/// in two passes: every direction's map coordinates first (eight at a
/// time where there is one map, `coords8`), their texels prefetched, then the
/// lookups, so that the cache misses of a large environment map overlap.
#[inline(never)]
fn environment(
    it: &PathIntegrator,
    scene: &Scene,
    lights: &LightContext,
    lanes: &mut [Lane],
    (escaped, coords): (&mut Vec<u32>, &mut Vec<EnvCoords>),
) {
    coords.clear();
    if !coords8(scene, lanes, escaped, coords) {
        for &i in escaped.iter() {
            Tracer::environment_coords(scene, &lanes[i as usize].ray, coords);
        }
    }
    let mut c = coords.iter().copied();
    for &i in escaped.iter() {
        let lane = &mut lanes[i as usize];
        Tracer::environment(
            it,
            scene,
            lights,
            &lane.ray,
            &lane.st,
            &mut lane.l,
            Some(&mut c),
        );
    }
    escaped.clear();
}

/// The map coordinates of the `escaped` lanes' directions, eight at a time,
/// appended to `coords`, where the scene has one environment map (the
/// common case) and the CPU AVX2; false (nothing appended) elsewhere.
#[cfg(target_arch = "x86_64")]
fn coords8(scene: &Scene, lanes: &[Lane], escaped: &[u32], coords: &mut Vec<EnvCoords>) -> bool {
    if !std::arch::is_x86_feature_detected!("avx2") {
        return false;
    }
    let mut maps = scene
        .infinite_lights
        .iter()
        .filter_map(|&li| scene.lights[li as usize].as_envmap());
    let (Some(env), None) = (maps.next(), maps.next()) else {
        return false;
    };
    for chunk in escaped.chunks(8) {
        let d = std::array::from_fn(|k| lanes[chunk[k.min(chunk.len() - 1)] as usize].ray.d);
        // SAFETY: the CPU has AVX2.
        let c = unsafe { env.coords8_prefetched(&d) };
        coords.extend_from_slice(&c[..chunk.len()]);
    }
    true
}

#[cfg(not(target_arch = "x86_64"))]
fn coords8(_: &Scene, _: &[Lane], _: &[u32], _: &mut Vec<EnvCoords>) -> bool {
    false
}

/// Escaped paths whose environment lookups are batched (`environment`).
const ESCAPED_BATCH: usize = 32;
