//! The parallel render loop: tiles × sample ranges, a progress callback and
//! cancellation.
//!
//! Work is split into passes of a few samples per pixel over tiles; the
//! (pass, tile) items are handed out in order to the threads of one
//! parallel region, without a barrier between passes. Every sample is a
//! pure function of (pixel, index, dimension, seed) and the film adds in
//! exact fixed point, so the image does not depend on the thread count or
//! on how the sample range is split.

use crate::film::splat::{self, SplatKernel, SplatTile};
use crate::film::{Film, Filter, PixelStats};
use crate::integrator::wavefront::Wavefront;
use crate::integrator::{Counters, Integrator};
use crate::sampling::{dims, SampleStream, Sampler};
use crate::scene::camera::Camera;
use crate::scene::Scene;
use glam::Vec2;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The film's geometry (Mitsuba's `hdrfilm`): full size, crop window and
/// reconstruction filter.
#[derive(Clone, Debug)]
pub struct FilmSpec {
    /// Full film width.
    pub width: u32,
    /// Full film height.
    pub height: u32,
    /// Crop window offset (x, y).
    pub crop_offset: (u32, u32),
    /// Crop window size (width, height); the rendered image has this size.
    pub crop_size: (u32, u32),
    /// Pixel filter.
    pub filter: Filter,
    /// How the filter is applied.
    pub reconstruction: Reconstruction,
}

/// How samples become pixel values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Reconstruction {
    /// Each sample is added to every pixel in the filter's support,
    /// weighted by the filter ([`crate::film::splat`]; Mitsuba 3, the
    /// default; adaptive renders weight each pixel's splats by 1 / its
    /// samples, [`crate::film::compensated_splat`]). Lower per-pixel
    /// variance; neighbouring pixels correlate.
    #[default]
    Splat,
    /// Filter importance sampling (Ernst et al. 2006; pbrt-v4): each
    /// sample's offset is drawn from the filter and belongs to one pixel,
    /// so pixels are independent (DESIGN.md invariant 4).
    Importance,
}

impl Reconstruction {
    /// Parses `splat` or `importance`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "splat" => Ok(Reconstruction::Splat),
            "importance" => Ok(Reconstruction::Importance),
            _ => Err(format!("unknown filter mode '{s}' (splat, importance)")),
        }
    }
}

impl FilmSpec {
    /// A film without crop, reconstructed by splatting.
    pub fn new(width: u32, height: u32, filter: Filter) -> Self {
        FilmSpec {
            width,
            height,
            crop_offset: (0, 0),
            crop_size: (width, height),
            filter,
            reconstruction: Reconstruction::Splat,
        }
    }

    /// True when samples are splatted: asked for, and the filter reaches
    /// beyond the sample's pixel (a box of radius ½ splats into its own
    /// pixel only, which is exactly filter importance sampling).
    pub fn splats(&self) -> bool {
        self.reconstruction == Reconstruction::Splat
            && !matches!(self.filter, Filter::None)
            && splat::margin(&self.filter) > 0
    }

    /// The pixels whose samples are taken: the crop window, grown by the
    /// splat margin (clipped to the film) so that a crop's pixels equal
    /// the full image's. Offset and size, full-film coordinates.
    pub fn sample_region(&self) -> ((u32, u32), (u32, u32)) {
        let m = if self.splats() {
            splat::margin(&self.filter)
        } else {
            0
        };
        let (ox, oy) = self.crop_offset;
        let (cw, ch) = self.crop_size;
        let x0 = ox.saturating_sub(m);
        let y0 = oy.saturating_sub(m);
        let x1 = (ox + cw + m).min(self.width.max(ox + cw));
        let y1 = (oy + ch + m).min(self.height.max(oy + ch));
        ((x0, y0), (x1 - x0, y1 - y0))
    }
}

/// What to render.
pub struct RenderJob<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The camera.
    pub camera: &'a Camera,
    /// The film.
    pub film: &'a FilmSpec,
    /// The sampler.
    pub sampler: &'a dyn Sampler,
    /// The integrator.
    pub integrator: &'a Integrator,
}

/// How to render it.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Samples `[start, end)` of every pixel.
    pub sample_range: (u32, u32),
    /// Tile edge in pixels.
    pub tile_size: u32,
    /// Stop after this long (the image so far is kept).
    pub time_limit: Option<Duration>,
}

/// Progress reported while rendering.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Pixel samples done.
    pub samples_done: u64,
    /// Pixel samples planned.
    pub samples_total: u64,
    /// Rays cast so far.
    pub rays: u64,
}

/// What a render did.
#[derive(Clone, Debug, Default)]
pub struct RenderStats {
    /// Pixel samples taken.
    pub samples: u64,
    /// Rays cast.
    pub rays: u64,
    /// Path vertices that scattered, and those the wavefront's eight-lane
    /// kernel shaded (`Counters`).
    pub vertices: u64,
    pub kernel_vertices: u64,
    /// Samples dropped because they were NaN or infinite.
    pub dropped: u64,
    /// Wall-clock time.
    pub elapsed: Duration,
    /// True when cancelled or out of time before the end.
    pub stopped_early: bool,
}

struct Tile {
    x0: u32,
    y0: u32,
    w: u32,
    h: u32,
}

/// Renders the job; `progress` is called from worker threads after each
/// tile pass; setting `cancel` stops the render at the next tile, keeping
/// what was done.
pub fn render(
    job: &RenderJob,
    options: &RenderOptions,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &AtomicBool,
) -> (Film, RenderStats) {
    let start = Instant::now();
    let spec = job.film;
    let (cw, ch) = spec.crop_size;
    let splats = spec.splats();
    let mut film = if splats {
        Film::new_splatted(cw as usize, ch as usize)
    } else {
        Film::new(cw as usize, ch as usize)
    };
    // Tiles in full-film coordinates over the pixels whose samples count.
    let ((rx, ry), (rw, rh)) = spec.sample_region();
    let ts = options.tile_size.max(1);
    let mut tiles = Vec::new();
    for y0 in (ry..ry + rh).step_by(ts as usize) {
        for x0 in (rx..rx + rw).step_by(ts as usize) {
            tiles.push(Tile {
                x0,
                y0,
                w: ts.min(rx + rw - x0),
                h: ts.min(ry + rh - y0),
            });
        }
    }
    let (s0, s1) = options.sample_range;
    let total = (s1.saturating_sub(s0)) as u64 * rw as u64 * rh as u64;
    let done = AtomicU64::new(0);
    let rays = AtomicU64::new(0);
    let vertices = AtomicU64::new(0);
    let kernel_vertices = AtomicU64::new(0);
    let dropped = AtomicU64::new(0);
    let stopped = AtomicBool::new(false);
    let lights = crate::scene::light::LightContext {
        complete_light_pdfs: job.integrator.needs_complete_light_pdfs(),
        ..job.scene.light_context()
    };
    let kernel = splats.then(|| SplatKernel::new(&spec.filter));
    // Passes of a few samples keep progress and cancellation responsive.
    let pass = ((s1.saturating_sub(s0)) / 8).clamp(1, 16);
    let passes = (s1.saturating_sub(s0)).div_ceil(pass) as usize;
    // One parallel region over the work items (pass, tile), handed out in
    // pass-major order by a counter: no barrier between passes. Each tile
    // keeps its sums across passes (allocated once, by the worker that
    // first renders it) and they reach the film once, at the end; the
    // fixed-point sums do not depend on the order of the additions. The
    // lock only waits when one tile's pass outlasts all the other tiles'.
    let accums: Vec<Mutex<Option<TileResult>>> = tiles.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let items = passes * tiles.len();
    let worker = || {
        // The worker's wavefront (and its kernel's tables), built once and
        // reused for every tile it renders.
        let mut wf = wavefront(job, (ts * ts) as usize);
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            if k >= items {
                return;
            }
            let out_of_time = options.time_limit.is_some_and(|l| start.elapsed() >= l);
            if cancel.load(Ordering::Relaxed) || out_of_time {
                stopped.store(true, Ordering::Relaxed);
                return;
            }
            let (p, ti) = (k / tiles.len(), k % tiles.len());
            let s = s0 + p as u32 * pass;
            let e = (s + pass).min(s1);
            let tile = &tiles[ti];
            let mut counters = Counters::default();
            let mut bad = 0u64;
            {
                let mut acc = accums[ti].lock().unwrap_or_else(|e| e.into_inner());
                let acc = acc.get_or_insert_with(|| TileResult::new(spec, kernel.as_ref(), tile));
                render_tile(
                    job,
                    &lights,
                    kernel.as_ref(),
                    tile,
                    (s, e),
                    acc,
                    &mut counters,
                    &mut bad,
                    &mut wf,
                );
            }
            rays.fetch_add(counters.rays, Ordering::Relaxed);
            vertices.fetch_add(counters.vertices, Ordering::Relaxed);
            kernel_vertices.fetch_add(counters.kernel_vertices, Ordering::Relaxed);
            dropped.fetch_add(bad, Ordering::Relaxed);
            let n = (e - s) as u64 * tile.w as u64 * tile.h as u64;
            let d = done.fetch_add(n, Ordering::Relaxed) + n;
            progress(Progress {
                samples_done: d,
                samples_total: total,
                rays: rays.load(Ordering::Relaxed),
            });
        }
    };
    (0..rayon::current_num_threads())
        .into_par_iter()
        .for_each(|_| worker());
    let (ox, oy) = (spec.crop_offset.0 as i64, spec.crop_offset.1 as i64);
    let crop_index = |x: i64, y: i64| {
        let (x, y) = (x - ox, y - oy);
        (x >= 0 && y >= 0 && x < cw as i64 && y < ch as i64).then_some((y * cw as i64 + x) as usize)
    };
    // Fixed-point sums: the order of these additions does not matter.
    for (t, acc) in tiles.iter().zip(accums) {
        let Some(result) = acc.into_inner().unwrap_or_else(|e| e.into_inner()) else {
            continue;
        };
        for y in 0..t.h {
            for x in 0..t.w {
                if let Some(i) = crop_index((t.x0 + x) as i64, (t.y0 + y) as i64) {
                    film.pixels[i].merge(&result.own[(y * t.w + x) as usize]);
                }
            }
        }
        if let (Some(buf), Some(dst)) = (&result.splat, &mut film.splat) {
            for ((x, y), c) in buf.cells() {
                if let Some(i) = crop_index(x, y) {
                    dst[i].merge(c);
                }
            }
        }
    }
    let stats = RenderStats {
        samples: done.load(Ordering::Relaxed),
        rays: rays.load(Ordering::Relaxed),
        vertices: vertices.load(Ordering::Relaxed),
        kernel_vertices: kernel_vertices.load(Ordering::Relaxed),
        dropped: dropped.load(Ordering::Relaxed),
        elapsed: start.elapsed(),
        stopped_early: stopped.load(Ordering::Relaxed),
    };
    (film, stats)
}

/// A tile's samples: each pixel's own statistics and, when splatting, the
/// splats of the tile and its margin.
struct TileResult {
    own: Vec<PixelStats>,
    splat: Option<SplatTile>,
}

impl TileResult {
    fn new(spec: &FilmSpec, kernel: Option<&SplatKernel>, tile: &Tile) -> Self {
        TileResult {
            own: vec![PixelStats::default(); (tile.w * tile.h) as usize],
            splat: kernel.map(|k| {
                SplatTile::new(
                    (tile.x0, tile.y0),
                    (tile.w, tile.h),
                    k,
                    (spec.width, spec.height),
                )
            }),
        }
    }
}

/// A wavefront for tiles of up to `n` pixels, where the integrator is
/// `path` with `wavefront` on and the eight-lane kernel has vertices to
/// shade (without it the lockstep batch only adds work).
fn wavefront<'a>(
    job: &RenderJob<'a>,
    n: usize,
) -> Option<(&'a crate::integrator::PathIntegrator, Wavefront<'a>)> {
    let Integrator::Path(path) = job.integrator else {
        return None;
    };
    let wf = path.wavefront.then(|| Wavefront::new(n, path, job.scene))?;
    wf.has_kernel().then_some((path, wf))
}

/// Adds samples `[s0, s1)` of the tile's pixels to `acc`, through the
/// wavefront in `wf` where there is one ([`wavefront`]; it is moved out
/// for the tile and back: a local the compiler keeps in registers, where
/// one behind a reference cost the Cornell box 11.8 M more instructions).
#[allow(clippy::too_many_arguments)]
fn render_tile<'a>(
    job: &RenderJob<'a>,
    lights: &crate::scene::light::LightContext,
    kernel: Option<&SplatKernel>,
    tile: &Tile,
    (s0, s1): (u32, u32),
    acc: &mut TileResult,
    counters: &mut Counters,
    dropped: &mut u64,
    wf: &mut Option<(&'a crate::integrator::PathIntegrator, Wavefront<'a>)>,
) {
    let own = &mut acc.own;
    match (kernel, &mut acc.splat) {
        (Some(k), Some(buf)) => {
            if let Some((path, mut wavefront)) = wf.take() {
                // The same paths in lockstep, splatted in the same order.
                for index in s0..s1 {
                    let mut i = 0;
                    wavefront.trace_splat(
                        path,
                        job.scene,
                        job.camera,
                        (job.film.width, job.film.height),
                        lights,
                        job.sampler,
                        (tile.x0, tile.y0, tile.w, tile.h),
                        index,
                        counters,
                        |pos, l| {
                            if l.is_finite() {
                                own[i].add_unit_weight(l);
                                buf.splat(k, pos, l);
                            } else {
                                *dropped += 1;
                            }
                            i += 1;
                        },
                    );
                    buf.flush();
                }
                *wf = Some((path, wavefront));
                return;
            }
            // Index by index, so that each flush holds one index's splats.
            for index in s0..s1 {
                for y in 0..tile.h {
                    for x in 0..tile.w {
                        let (px, py) = (tile.x0 + x, tile.y0 + y);
                        match sample_splat(job, lights, (px, py), index, counters) {
                            Some((pos, l)) => {
                                own[(y * tile.w + x) as usize].add_unit_weight(l);
                                buf.splat(k, pos, l);
                            }
                            None => *dropped += 1,
                        }
                    }
                }
                buf.flush();
            }
        }
        _ => {
            if let Some((path, mut wavefront)) = wf.take() {
                // The wavefront, index by index: each pixel still gets its
                // samples in index order, so its sums are the same.
                for index in s0..s1 {
                    let mut i = 0;
                    wavefront.trace_pixels(
                        path,
                        job.scene,
                        job.camera,
                        &job.film.filter,
                        (job.film.width, job.film.height),
                        lights,
                        job.sampler,
                        (tile.x0, tile.y0, tile.w, tile.h),
                        index,
                        counters,
                        |l, w| {
                            if l.is_finite() && w.is_finite() {
                                own[i].add(l, w);
                            } else {
                                *dropped += 1;
                            }
                            i += 1;
                        },
                    );
                }
                *wf = Some((path, wavefront));
                return;
            }
            for y in 0..tile.h {
                for x in 0..tile.w {
                    // Pixel coordinates on the full film, so that a crop
                    // renders exactly the pixels of the full image.
                    let (px, py) = (tile.x0 + x, tile.y0 + y);
                    let stats = &mut own[(y * tile.w + x) as usize];
                    for index in s0..s1 {
                        match sample_pixel(job, lights, (px, py), index, counters) {
                            PixelSample::Value(l, w) => stats.add(l, w),
                            PixelSample::Dropped => *dropped += 1,
                        }
                    }
                }
            }
        }
    }
}

/// Sample `index` of pixel `(px, py)` for splatting: its film position (in
/// pixels, uniform over the pixel) and radiance, or None for a NaN or
/// infinite sample. Uses the same sample dimensions as [`sample_pixel`].
pub fn sample_splat(
    job: &RenderJob,
    lights: &crate::scene::light::LightContext,
    (px, py): (u32, u32),
    index: u32,
    counters: &mut Counters,
) -> Option<(Vec2, glam::Vec3)> {
    let mut stream = SampleStream::new(job.sampler, (px, py), index);
    let pos = Vec2::new(px as f32, py as f32) + stream.next_2d();
    let lens = stream.next_2d();
    let l = trace_camera_ray(
        job,
        lights,
        pos * film_scale(job),
        lens,
        &mut stream,
        counters,
    );
    l.is_finite().then_some((pos, l))
}

/// 1 / film size: pixel coordinates to the camera's [0, 1)² film position.
#[inline]
fn film_scale(job: &RenderJob) -> Vec2 {
    Vec2::new(1.0 / job.film.width as f32, 1.0 / job.film.height as f32)
}

/// The radiance along the camera ray through `film_pos` ([0, 1)²) and
/// `lens`, with the stream moved past the camera's dimensions.
#[inline]
fn trace_camera_ray(
    job: &RenderJob,
    lights: &crate::scene::light::LightContext,
    film_pos: Vec2,
    lens: Vec2,
    stream: &mut SampleStream,
    counters: &mut Counters,
) -> glam::Vec3 {
    stream.seek(dims::CAMERA);
    let ray = job.camera.generate_ray(film_pos, lens);
    job.integrator
        .radiance(job.scene, lights, ray, stream, counters)
}

/// One sample of a pixel: its radiance and filter weight, or a dropped
/// (NaN or infinite) sample.
#[derive(Clone, Copy, Debug)]
pub enum PixelSample {
    /// Radiance and filter weight (weight 0 for a film position off the
    /// film).
    Value(glam::Vec3, f32),
    /// A NaN or infinite sample, not to be added to the film.
    Dropped,
}

/// Sample `index` of pixel `(px, py)` (full-film coordinates): a pure
/// function of pixel, index and the sampler's seed.
pub fn sample_pixel(
    job: &RenderJob,
    lights: &crate::scene::light::LightContext,
    (px, py): (u32, u32),
    index: u32,
    counters: &mut Counters,
) -> PixelSample {
    let mut stream = SampleStream::new(job.sampler, (px, py), index);
    let (offset, weight) = job.film.filter.sample(stream.next_2d());
    let lens = stream.next_2d();
    let film_pos = (Vec2::new(px as f32 + 0.5, py as f32 + 0.5) + offset) * film_scale(job);
    // Like Mitsuba's hdrfilm (sample_border = false), the filter is
    // truncated at the film's edge and renormalized: a sample off the film
    // counts with weight 0.
    if !(film_pos.cmpge(Vec2::ZERO).all() && film_pos.cmplt(Vec2::ONE).all()) {
        return PixelSample::Value(glam::Vec3::ZERO, 0.0);
    }
    let l = trace_camera_ray(job, lights, film_pos, lens, &mut stream, counters);
    if l.is_finite() && weight.is_finite() {
        PixelSample::Value(l, weight)
    } else {
        PixelSample::Dropped
    }
}
