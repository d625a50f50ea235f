//! The adaptive render loop: rounds of samples, decisions between rounds.
//!
//! Round 0 gives every pixel `min_spp` samples. After each round the film's
//! statistics give every pixel an error estimate ([`crate::film::adaptive`])
//! and the next round's samples go where it is largest:
//!
//! - [`AdaptiveMode::Budget`]: exactly `width · height · avg_spp` samples in
//!   all; every round moves each pixel a fraction of the way to the
//!   water-filling target for the whole budget (the spent total grows by
//!   [`AdaptiveOptions::growth`] a round), the last round spends exactly what
//!   is left.
//! - [`AdaptiveMode::Threshold`]: pixels whose estimated error is below the
//!   threshold (after dilation) stop; the others grow by `growth` a round
//!   until `max_spp`.
//! - [`AdaptiveMode::Time`]: rounds of the budget rule, each spending
//!   `growth − 1` times what was spent, until the time limit (or `max_spp`
//!   everywhere).
//!
//! Pixel `p` always continues its own sample sequence: a round renders
//! samples `[n_p, n_p + a_p)` of it, so its samples are the same as in a
//! uniform render of `n_p + a_p` samples per pixel. Decisions read only the
//! exact fixed-point film between rounds, so the image is bit-identical at
//! any thread count (except in time mode, whose stopping point is the clock).
//!
//! With a splatting film (the default reconstruction) the decisions read
//! each pixel's own samples and the image is made of density-compensated
//! splats ([`crate::film::compensated_splat`]): every sample of pixel `p`
//! weighs `1 / n_p`, so that pixels with few samples next to pixels with
//! many are not pulled towards them.
//!
//! ```
//! use quasar::load::{load_scene_str, LoadOptions};
//! use quasar::render_adaptive::{render_adaptive, AdaptiveMode, AdaptiveOptions};
//! use std::sync::atomic::AtomicBool;
//!
//! let xml = r#"<scene version="3.0.0">
//!   <sensor type="perspective">
//!     <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
//!     <sampler type="independent"><integer name="sample_count" value="32"/></sampler>
//!   </sensor>
//!   <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
//!   <shape type="sphere"><point name="center" x="0" y="0" z="5"/></shape>
//! </scene>"#;
//! let loaded = load_scene_str(xml, "inline.xml".as_ref(), &LoadOptions::default()).unwrap();
//! let options = AdaptiveOptions::new(AdaptiveMode::Budget { avg_spp: 8 }, 4, 32);
//! let (film, stats, _) =
//!     render_adaptive(&loaded.job(), &options, &|_| {}, &mut |_, _| {}, &AtomicBool::new(false)).unwrap();
//! assert_eq!(stats.samples, 8 * 8 * 8);
//! assert_eq!(film.pixels.iter().map(|p| p.count).sum::<u64>(), 8 * 8 * 8);
//! ```

use crate::error::{Error, Result};
use crate::film::adaptive::{
    active_pixels, allocate_budget, allocate_towards, is_class_a, per_sample_errors, AdaptiveParams,
};
use crate::film::compensated_splat::CompensatedSplats;
use crate::film::splat::SplatKernel;
use crate::film::{Film, PixelStats};
use crate::integrator::Counters;
use crate::render::{sample_pixel, sample_splat, PixelSample, Progress, RenderJob, RenderStats};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// When an adaptive render stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AdaptiveMode {
    /// Exactly `width · height · avg_spp` samples.
    Budget {
        /// Average samples per pixel.
        avg_spp: u32,
    },
    /// Until every pixel's estimated relative error is below `threshold`
    /// (or it has `max_spp` samples).
    Threshold {
        /// The error threshold (as Cycles' noise threshold).
        threshold: f64,
    },
    /// Until [`AdaptiveOptions::time_limit`].
    Time,
}

/// Options of [`render_adaptive`].
#[derive(Clone, Debug)]
pub struct AdaptiveOptions {
    /// When to stop.
    pub mode: AdaptiveMode,
    /// Samples every pixel gets first (at least 2).
    pub min_spp: u32,
    /// Samples no pixel goes past.
    pub max_spp: u32,
    /// Every round's per-pixel additions are multiples of this (the pattern
    /// size of samplers whose prefixes are not well distributed); `min_spp`
    /// and `max_spp` must be multiples of it.
    pub granule: u32,
    /// Factor by which the samples spent grow each round (> 1).
    pub growth: f64,
    /// The error estimate.
    pub params: AdaptiveParams,
    /// Tile edge in pixels.
    pub tile_size: u32,
    /// Stop after this long (required in [`AdaptiveMode::Time`], optional
    /// in threshold mode, refused in budget mode).
    pub time_limit: Option<Duration>,
}

impl AdaptiveOptions {
    /// Defaults for `mode` (granule 1, growth 1.25, [`AdaptiveParams::default`],
    /// 16-pixel tiles, no time limit).
    pub fn new(mode: AdaptiveMode, min_spp: u32, max_spp: u32) -> Self {
        AdaptiveOptions {
            mode,
            min_spp,
            max_spp,
            granule: 1,
            growth: 1.25,
            params: AdaptiveParams::default(),
            tile_size: 16,
            time_limit: None,
        }
    }

    /// Checks the options for contradictions (an [`Error::Usage`] naming
    /// the flags).
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Usage(m));
        if self.min_spp < 2 {
            return bad(format!(
                "--min-spp must be at least 2 (an error estimate needs two samples), not {}",
                self.min_spp
            ));
        }
        if self.min_spp > self.max_spp {
            return bad(format!(
                "--min-spp {} is more than --max-spp {}",
                self.min_spp, self.max_spp
            ));
        }
        let g = self.granule.max(1);
        if !self.min_spp.is_multiple_of(g) || !self.max_spp.is_multiple_of(g) {
            return bad(format!(
                "--min-spp {} and --max-spp {} must be multiples of {g} with this sampler \
                 (its pattern size in adaptive rounds)",
                self.min_spp, self.max_spp
            ));
        }
        if !(self.growth > 1.0 && self.growth.is_finite()) {
            return bad(format!(
                "the round growth must exceed 1, not {}",
                self.growth
            ));
        }
        match self.mode {
            AdaptiveMode::Budget { avg_spp } => {
                if avg_spp < self.min_spp || avg_spp > self.max_spp {
                    return bad(format!(
                        "--budget {avg_spp} must lie between --min-spp {} and --max-spp {}",
                        self.min_spp, self.max_spp
                    ));
                }
                if self.time_limit.is_some() {
                    return bad(
                        "--budget spends an exact number of samples and --time-limit stops on the clock: \
                         give one of them"
                            .into(),
                    );
                }
            }
            AdaptiveMode::Threshold { threshold } => {
                if !(threshold > 0.0 && threshold.is_finite()) {
                    return bad(format!(
                        "--threshold must be a positive number, not {threshold}"
                    ));
                }
            }
            AdaptiveMode::Time => {
                if self.time_limit.is_none() {
                    return bad("adaptive time mode needs --time-limit".into());
                }
            }
        }
        Ok(())
    }
}

/// What happened in one round, for [`render_adaptive`]'s round callback.
#[derive(Clone, Copy, Debug)]
pub struct RoundInfo {
    /// Round number (0: the `min_spp` round).
    pub round: u32,
    /// Samples taken in all rounds so far.
    pub samples: u64,
    /// Pixels that got samples in this round.
    pub active_pixels: u64,
    /// Time since the start.
    pub elapsed: Duration,
}

/// A sample source for [`SampleSource::Pixel`]: sample `index` of pixel
/// `(x, y)` (film coordinates from the top left of the rendered region), a
/// pure function of its arguments; rays cast go into the counters.
pub type SampleFn<'a> = dyn Fn((u32, u32), u32, &mut Counters) -> PixelSample + Sync + 'a;

/// A splatting sample source for [`SampleSource::Splat`]: sample
/// `index` of pixel `(x, y)` as its film position (in pixels of the
/// adaptive film, inside the pixel) and radiance, or None for a NaN or
/// infinite sample.
pub type SplatFn<'a> = dyn Fn((u32, u32), u32, &mut Counters) -> Option<(Vec2, Vec3)> + Sync + 'a;

/// The samples of [`sample_adaptively`] and how they reach the film.
#[derive(Clone, Copy)]
pub enum SampleSource<'a, 'b> {
    /// One pixel per sample, with its filter weight.
    Pixel(&'a SampleFn<'b>),
    /// Splatted into the pixels of the filter's footprint.
    Splat(&'a SplatFn<'b>, &'a SplatKernel),
}

/// Renders `job` adaptively. `progress` is called from worker threads after
/// each tile; `on_round` after each round with the film so far; `cancel`
/// stops at the next tile. Returns the film (all samples), the statistics
/// and the number of rounds.
///
/// With a splatting film ([`crate::render::FilmSpec::splats`]) the samples
/// are splatted as in [`crate::render::render`] and the image is made of
/// the splats, while the decisions read each pixel's own samples (see
/// [`sample_adaptively`] with [`SampleSource::Splat`]); pixels of a crop window's margin are
/// sampled too and count in the budget, as in a uniform render.
pub fn render_adaptive(
    job: &RenderJob,
    options: &AdaptiveOptions,
    progress: &(dyn Fn(Progress) + Sync),
    on_round: &mut dyn FnMut(RoundInfo, &Film),
    cancel: &AtomicBool,
) -> Result<(Film, RenderStats, u32)> {
    let lights = crate::scene::light::LightContext {
        complete_light_pdfs: job.integrator.needs_complete_light_pdfs(),
        ..job.scene.light_context()
    };
    if !job.film.splats() {
        let (cw, ch) = job.film.crop_size;
        let (ox, oy) = job.film.crop_offset;
        let sample = |(x, y): (u32, u32), index: u32, counters: &mut Counters| {
            sample_pixel(job, &lights, (ox + x, oy + y), index, counters)
        };
        return sample_adaptively(
            (cw as usize, ch as usize),
            SampleSource::Pixel(&sample),
            options,
            progress,
            on_round,
            cancel,
        );
    }
    let ((rx, ry), (rw, rh)) = job.film.sample_region();
    let kernel = SplatKernel::new(&job.film.filter);
    let sample = |(x, y): (u32, u32), index: u32, counters: &mut Counters| {
        sample_splat(job, &lights, (rx + x, ry + y), index, counters)
            .map(|(pos, l)| (pos - Vec2::new(rx as f32, ry as f32), l))
    };
    // The region's edges inside the film are margins: splats clip there
    // only because the film's pixels beyond them are not kept.
    let (cx, cy) = (job.film.crop_offset.0 - rx, job.film.crop_offset.1 - ry);
    let (cw, ch) = job.film.crop_size;
    let whole = (cx, cy, cw, ch) == (0, 0, rw, rh);
    let crop = |f: &Film| f.crop(cx as usize, cy as usize, cw as usize, ch as usize);
    let mut cropped_rounds = |info: RoundInfo, f: &Film| {
        if whole {
            on_round(info, f)
        } else {
            on_round(info, &crop(f))
        }
    };
    let (film, stats, rounds) = sample_adaptively(
        (rw as usize, rh as usize),
        SampleSource::Splat(&sample, &kernel),
        options,
        progress,
        &mut cropped_rounds,
        cancel,
    )?;
    Ok((if whole { film } else { crop(&film) }, stats, rounds))
}

/// The adaptive loop of [`render_adaptive`] over any sample source of a
/// `width × height` film (tests and studies use synthetic integrands).
///
/// With [`SampleSource::Splat`] every sample is splatted into the pixels
/// of the kernel's footprint and the image is made of density-compensated
/// splats ([`crate::film::compensated_splat`]), while the error estimates
/// read each pixel's own samples (`Film::pixels`, weight 1 each).
pub fn sample_adaptively(
    (w, h): (usize, usize),
    source: SampleSource,
    options: &AdaptiveOptions,
    progress: &(dyn Fn(Progress) + Sync),
    on_round: &mut dyn FnMut(RoundInfo, &Film),
    cancel: &AtomicBool,
) -> Result<(Film, RenderStats, u32)> {
    options.validate()?;
    let start = Instant::now();
    let n_pix = (w * h) as u64;
    let mut film = match source {
        SampleSource::Pixel(_) => Film::new(w, h),
        SampleSource::Splat(..) => Film::new_splatted(w, h),
    };
    let mut half = Film::new(w, h);
    let g = options.granule.max(1) as u64;
    let (min_spp, max_spp) = (options.min_spp as u64, options.max_spp as u64);
    let total = match options.mode {
        AdaptiveMode::Budget { avg_spp } => n_pix * avg_spp as u64,
        _ => n_pix * max_spp,
    };
    let ctx = RoundContext {
        source,
        options,
        start,
        total,
        done: AtomicU64::new(0),
        rays: AtomicU64::new(0),
        vertices: AtomicU64::new(0),
        dropped: AtomicU64::new(0),
        stopped: AtomicBool::new(false),
        progress,
        cancel,
    };
    let mut counts = vec![0u64; w * h];
    let mut add = vec![min_spp; w * h];
    // Splatting: each pixel's splats, weighted by 1 / its samples taken.
    let mut splats = match source {
        SampleSource::Splat(_, kernel) => Some(CompensatedSplats::new(w, h, kernel)),
        SampleSource::Pixel(_) => None,
    };
    let mut taken = vec![0u64; w * h];
    let mut round = 0u32;
    loop {
        let active = add.iter().filter(|&&a| a > 0).count() as u64;
        if active == 0 {
            break;
        }
        ctx.run_round(
            &mut film,
            &mut half,
            splats.as_mut(),
            &mut taken,
            &counts,
            &add,
        );
        if let Some(sp) = &splats {
            film.splat = Some(sp.resolve(&taken));
        }
        // Sample indices taken (dropped NaN/Inf samples included, so a
        // pixel never renders an index twice).
        for (c, a) in counts.iter_mut().zip(&add) {
            *c += a;
        }
        on_round(
            RoundInfo {
                round,
                samples: ctx.done.load(Ordering::Relaxed),
                active_pixels: active,
                elapsed: start.elapsed(),
            },
            &film,
        );
        round += 1;
        if ctx.stopped.load(Ordering::Relaxed) {
            break;
        }
        let spent: u64 = counts.iter().sum();
        let s = per_sample_errors(&film, &half, &options.params);
        let room: u64 = counts.iter().map(|&c| max_spp.saturating_sub(c)).sum();
        add = match options.mode {
            AdaptiveMode::Budget { .. } => {
                let left = total - spent;
                let step = round_up(((spent as f64) * (options.growth - 1.0)) as u64, g);
                if step >= left {
                    // The last round: granules, then the remainder one by one.
                    let whole = left - left % g;
                    let mut a = allocate_budget(&s, &counts, whole, max_spp, g);
                    if !left.is_multiple_of(g) {
                        let c2: Vec<u64> = counts.iter().zip(&a).map(|(c, a)| c + a).collect();
                        let b = allocate_budget(&s, &c2, left % g, max_spp, 1);
                        a.iter_mut().zip(b).for_each(|(a, b)| *a += b);
                    }
                    a
                } else {
                    allocate_towards(&s, &counts, left - left % g, step, max_spp, g)
                }
            }
            AdaptiveMode::Threshold { threshold } => {
                let act = active_pixels(&s, &counts, threshold, max_spp);
                counts
                    .iter()
                    .zip(act)
                    .map(|(&c, a)| {
                        if a {
                            round_up(((c as f64) * (options.growth - 1.0)) as u64, g)
                                .min(max_spp - c)
                        } else {
                            0
                        }
                    })
                    .collect()
            }
            AdaptiveMode::Time => {
                let step = round_up(((spent as f64) * (options.growth - 1.0)) as u64, g)
                    .min(room - room % g);
                allocate_budget(&s, &counts, step, max_spp, g)
            }
        };
    }
    let stats = RenderStats {
        samples: ctx.done.load(Ordering::Relaxed),
        rays: ctx.rays.load(Ordering::Relaxed),
        vertices: ctx.vertices.load(Ordering::Relaxed),
        kernel_vertices: 0,
        dropped: ctx.dropped.load(Ordering::Relaxed),
        elapsed: start.elapsed(),
        stopped_early: ctx.stopped.load(Ordering::Relaxed)
            && !matches!(options.mode, AdaptiveMode::Time),
    };
    Ok((film, stats, round))
}

fn round_up(x: u64, g: u64) -> u64 {
    x.div_ceil(g).max(1) * g
}

struct RoundContext<'a, 'b> {
    source: SampleSource<'a, 'b>,
    options: &'a AdaptiveOptions,
    start: Instant,
    total: u64,
    done: AtomicU64,
    rays: AtomicU64,
    /// Path vertices that scattered.
    vertices: AtomicU64,
    dropped: AtomicU64,
    stopped: AtomicBool,
    progress: &'a (dyn Fn(Progress) + Sync),
    cancel: &'a AtomicBool,
}

impl RoundContext<'_, '_> {
    /// Renders samples `[counts_i, counts_i + add_i)` of every pixel `i`
    /// into `film` (all), `half` (class A) and `splats`; `taken` counts
    /// the sample indices each pixel has taken (dropped samples included).
    fn run_round(
        &self,
        film: &mut Film,
        half: &mut Film,
        mut splats: Option<&mut CompensatedSplats>,
        taken: &mut [u64],
        counts: &[u64],
        add: &[u64],
    ) {
        let (w, h) = (film.width as u32, film.height as u32);
        let ts = self.options.tile_size.max(1);
        let mut tiles = Vec::new();
        for y0 in (0..h).step_by(ts as usize) {
            for x0 in (0..w).step_by(ts as usize) {
                let (tw, th) = (ts.min(w - x0), ts.min(h - y0));
                let work: u64 = (y0..y0 + th)
                    .flat_map(|y| (x0..x0 + tw).map(move |x| (y * w + x) as usize))
                    .map(|i| add[i])
                    .sum();
                if work > 0 {
                    tiles.push((x0, y0, tw, th));
                }
            }
        }
        let splats_ref = splats.as_deref();
        let results: Vec<(usize, RoundTile)> = tiles
            .par_iter()
            .enumerate()
            .filter_map(|(ti, &(x0, y0, tw, th))| {
                let out_of_time = self
                    .options
                    .time_limit
                    .is_some_and(|l| self.start.elapsed() >= l);
                if self.cancel.load(Ordering::Relaxed) || out_of_time {
                    self.stopped.store(true, Ordering::Relaxed);
                    return None;
                }
                let mut counters = Counters::default();
                let (mut bad, mut n) = (0u64, 0u64);
                let mut own = Vec::with_capacity((tw * th) as usize);
                let block_len = splats_ref.map_or(0, CompensatedSplats::block_len);
                let mut blocks = vec![[0f64; 4]; block_len * (tw * th) as usize];
                for y in y0..y0 + th {
                    for x in x0..x0 + tw {
                        let i = (y * w + x) as usize;
                        let k = ((y - y0) * tw + x - x0) as usize;
                        let (mut all, mut a) = (PixelStats::default(), PixelStats::default());
                        let (s0, s1) = (counts[i] as u32, (counts[i] + add[i]) as u32);
                        for index in s0..s1 {
                            match self.source {
                                SampleSource::Pixel(sample) => {
                                    match sample((x, y), index, &mut counters) {
                                        PixelSample::Value(l, wt) => {
                                            all.add(l, wt);
                                            if is_class_a(index) {
                                                a.add(l, wt);
                                            }
                                        }
                                        PixelSample::Dropped => bad += 1,
                                    }
                                }
                                SampleSource::Splat(sample, kernel) => {
                                    match sample((x, y), index, &mut counters) {
                                        Some((pos, l)) => {
                                            all.add_unit_weight(l);
                                            if is_class_a(index) {
                                                a.add_unit_weight(l);
                                            }
                                            if let Some(sp) = splats_ref {
                                                let b =
                                                    &mut blocks[k * block_len..(k + 1) * block_len];
                                                sp.splat(kernel, b, (x, y), pos, l);
                                            }
                                        }
                                        None => bad += 1,
                                    }
                                }
                            }
                        }
                        n += add[i];
                        own.push((all, a));
                    }
                }
                self.rays.fetch_add(counters.rays, Ordering::Relaxed);
                self.vertices
                    .fetch_add(counters.vertices, Ordering::Relaxed);
                self.dropped.fetch_add(bad, Ordering::Relaxed);
                let d = self.done.fetch_add(n, Ordering::Relaxed) + n;
                (self.progress)(Progress {
                    samples_done: d,
                    samples_total: self.total,
                    rays: self.rays.load(Ordering::Relaxed),
                });
                Some((ti, RoundTile { own, blocks }))
            })
            .collect();
        for (ti, result) in results {
            let (x0, y0, tw, _) = tiles[ti];
            for (k, (all, a)) in result.own.iter().enumerate() {
                let (x, y) = (x0 + k as u32 % tw, y0 + k as u32 / tw);
                let i = (y * w + x) as usize;
                film.pixels[i].merge(all);
                half.pixels[i].merge(a);
                taken[i] += add[i];
                if let Some(sp) = splats.as_deref_mut() {
                    let n = sp.block_len();
                    if add[i] > 0 {
                        sp.add_block((x, y), &result.blocks[k * n..(k + 1) * n]);
                    }
                }
            }
        }
    }
}

/// One tile's samples in a round: each pixel's own statistics (all, class
/// A) and, when splatting, each pixel's block of splats.
struct RoundTile {
    own: Vec<(PixelStats, PixelStats)>,
    blocks: Vec<[f64; 4]>,
}
