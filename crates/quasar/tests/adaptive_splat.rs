//! Adaptive sampling with a splatting film.
//!
//! - With equal sample counts everywhere, the adaptive film's image is the
//!   uniform splatted render's (crop window included).
//! - Where the sample density changes at a radiance edge, the
//!   density-compensated splat keeps the filtered edge exact, and the
//!   plain splat (Σ f L / Σ f over all samples) of the same samples does
//!   not, so the test can fail.

use glam::{Vec2, Vec3};
use quasar::film::compensated_splat::CompensatedSplats;
use quasar::film::splat::SplatKernel;
use quasar::film::Filter;
use quasar::integrator::Counters;
use quasar::load::{load_cornell_box, LoadOptions, SamplerSpec};
use quasar::render::{render, RenderOptions};
use quasar::render_adaptive::{
    render_adaptive, sample_adaptively, AdaptiveMode, AdaptiveOptions, SampleSource,
};
use quasar::sampling::hash::hash_words;
use std::sync::atomic::AtomicBool;

const W: usize = 24;
const H: usize = 32;
/// Radiance left of x = EDGE is BRIGHT (no noise); right of it 1 plus
/// gaussian noise of standard deviation ½.
const EDGE: f32 = 12.0;
const BRIGHT: f32 = 10.0;

fn unit(words: &[u64]) -> f32 {
    (hash_words(words) >> 40) as f32 / (1u64 << 24) as f32
}

/// Sample `i` of pixel (x, y): a position stratified in 4×4 cells over
/// each 16 indices, and its radiance.
fn sample(x: u32, y: u32, i: u32, seed: u64) -> (Vec2, Vec3) {
    let k = [x as u64, y as u64, i as u64, seed];
    let cell = i % 16;
    let pos = Vec2::new(
        x as f32 + ((cell % 4) as f32 + unit(&[k[0], k[1], k[2], k[3], 1])) / 4.0,
        y as f32 + ((cell / 4) as f32 + unit(&[k[0], k[1], k[2], k[3], 2])) / 4.0,
    );
    // Gaussian noise on the right: its sample mean and sample variance are
    // independent, so a variance-based stopping rule adds no bias of its
    // own and only the reconstruction is tested.
    let l = if pos.x < EDGE {
        BRIGHT
    } else {
        let (u1, u2) = (
            unit(&[k[0], k[1], k[2], k[3], 3]),
            unit(&[k[0], k[1], k[2], k[3], 4]),
        );
        let z = (-2.0 * (1.0 - u1).ln()).sqrt() * (std::f32::consts::TAU * u2).cos();
        1.0 + 0.5 * z
    };
    (pos, Vec3::splat(l))
}

/// The exact filtered value of a pixel in column `cx`: ∫ f(c − x) L̄(x) dx
/// over ∫ f(c − x) dx on the film (L̄ = BRIGHT left of the edge, 1 right).
fn exact(kernel: &SplatKernel, cx: usize) -> f64 {
    let c = cx as f64 + 0.5;
    let (mut num, mut den) = (0.0, 0.0);
    let steps = 200_000;
    let r = kernel.radius() as f64;
    for s in 0..steps {
        let x = c - r + (s as f64 + 0.5) / steps as f64 * 2.0 * r;
        if x < 0.0 || x >= W as f64 {
            continue;
        }
        let f = kernel.eval_1d((c - x) as f32) as f64;
        num += f * if x < EDGE as f64 { BRIGHT as f64 } else { 1.0 };
        den += f;
    }
    num / den
}

/// The splat of samples `[0, counts_p)` of every pixel `p`, weighted by
/// `1 / counts_p` (compensated) or not (plain), as column means.
fn splat_columns(kernel: &SplatKernel, counts: &[u64], seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut film = CompensatedSplats::new(W, H, kernel);
    for y in 0..H as u32 {
        for x in 0..W as u32 {
            let mut block = film.empty_block();
            for i in 0..counts[y as usize * W + x as usize] as u32 {
                let (pos, l) = sample(x, y, i, seed);
                film.splat(kernel, &mut block, (x, y), pos, l);
            }
            film.add_block((x, y), &block);
        }
    }
    let compensated = film.resolve(counts);
    let plain = film.resolve(&vec![1; W * H]);
    let col = |px: &[quasar::film::SplatStats]| columns(&|i| px[i].mean().x as f64);
    (col(&compensated), col(&plain))
}

fn columns(value: &dyn Fn(usize) -> f64) -> Vec<f64> {
    (0..W)
        .map(|cx| (0..H).map(|y| value(y * W + cx)).sum::<f64>() / H as f64)
        .collect()
}

/// Mean and standard error over seeds of `f(seed)[cx]`, for every column.
fn over_seeds(seeds: u64, f: &dyn Fn(u64) -> Vec<f64>) -> Vec<(f64, f64)> {
    let runs: Vec<Vec<f64>> = (0..seeds).map(|s| f(40 + s)).collect();
    (0..W)
        .map(|cx| {
            let m = runs.iter().map(|r| r[cx]).sum::<f64>() / seeds as f64;
            let var = runs.iter().map(|r| (r[cx] - m).powi(2)).sum::<f64>() / (seeds - 1) as f64;
            (m, (var / seeds as f64).sqrt())
        })
        .collect()
}

/// Within four standard errors (and 2e-4 for the ratio estimator's
/// O(1/n) bias) of the exact filtered edge, on the columns whose
/// footprints reach it (10..14) and beyond.
fn assert_exact(kernel: &SplatKernel, what: &str, cols: &[(f64, f64)]) {
    for (cx, &(m, se)) in cols.iter().enumerate().take(20).skip(10) {
        let truth = exact(kernel, cx);
        assert!(se > 0.0 && se < 0.01, "{what}, column {cx}: se {se}");
        assert!(
            (m - truth).abs() < 4.0 * se + 2e-4 * truth,
            "{what}, column {cx}: {m:.4} ± {se:.4}, exact {truth:.4}"
        );
    }
}

#[test]
fn compensated_splatting_keeps_the_edge_where_density_steps() {
    let kernel = SplatKernel::new(&Filter::gaussian(0.5));
    // 16 samples a pixel on the bright side, 128 on the noisy one.
    let counts: Vec<u64> = (0..W * H)
        .map(|i| if i % W < W / 2 { 16 } else { 128 })
        .collect();
    let compensated = over_seeds(16, &|s| splat_columns(&kernel, &counts, s).0);
    let plain = over_seeds(16, &|s| splat_columns(&kernel, &counts, s).1);
    assert_exact(&kernel, "compensated", &compensated);
    // The plain splat leans to the dense, dark side by far more next to
    // the edge.
    for cx in [11, 12] {
        let truth = exact(&kernel, cx);
        let (p, se) = plain[cx];
        assert!(
            truth - p > 100.0 * se.max(compensated[cx].1),
            "column {cx}: plain {p:.4} ± {se:.4}, exact {truth:.4}"
        );
    }
}

#[test]
fn adaptive_splatting_keeps_the_edge() {
    // The default estimate (the neighbourhood, the pixel left out) adds no
    // stopping-rule bias of its own, so the adaptive film must be exact.
    let kernel = SplatKernel::new(&Filter::gaussian(0.5));
    let run = |seed: u64| {
        let source =
            move |(x, y): (u32, u32), i: u32, _: &mut Counters| Some(sample(x, y, i, seed));
        let mut options = AdaptiveOptions::new(AdaptiveMode::Budget { avg_spp: 64 }, 16, 1024);
        // Whole 4×4 patterns, so that every pixel's samples cover it evenly.
        options.granule = 16;
        let (film, stats, _) = sample_adaptively(
            (W, H),
            SampleSource::Splat(&source, &kernel),
            &options,
            &|_| {},
            &mut |_, _| {},
            &AtomicBool::new(false),
        )
        .unwrap();
        assert_eq!(stats.samples, (W * H * 64) as u64);
        let left = film.pixels[H / 2 * W].count;
        let right = film.pixels[H / 2 * W + W - 1].count;
        assert!(right > 4 * left, "counts {left} | {right}");
        columns(&|i| film.pixel_mean(i % W, i / W).x as f64)
    };
    assert_exact(&kernel, "adaptive", &over_seeds(16, &run));
}

#[test]
fn equal_counts_give_the_uniform_splatted_image() {
    // Threshold mode with a threshold every pixel meets: one round of
    // min_spp samples everywhere, so the 1 / n weights are all equal.
    let mut scene = load_cornell_box(&LoadOptions::default()).unwrap();
    scene.film.crop_offset = (100, 90);
    scene.film.crop_size = (13, 11);
    let spec = SamplerSpec {
        name: "sobol".to_string(),
        spp: 16,
        ..scene.sampler_spec.clone()
    };
    scene.set_sampler(spec).unwrap();
    let job = scene.job();
    assert!(job.film.splats());
    let options = AdaptiveOptions::new(AdaptiveMode::Threshold { threshold: 1e9 }, 16, 16);
    let (adaptive, stats, _) = render_adaptive(
        &job,
        &options,
        &|_| {},
        &mut |_, _| {},
        &AtomicBool::new(false),
    )
    .unwrap();
    // The crop and its 2-pixel margin were sampled.
    assert_eq!(stats.samples, 17 * 15 * 16);
    let (uniform, _) = render(
        &job,
        &RenderOptions {
            sample_range: (0, 16),
            tile_size: 8,
            time_limit: None,
        },
        &|_| {},
        &AtomicBool::new(false),
    );
    assert_eq!((adaptive.width, adaptive.height), (13, 11));
    assert_eq!(adaptive.pixels, uniform.pixels);
    let (a, u) = (adaptive.image(), uniform.image());
    let worst = a
        .pixels
        .iter()
        .flatten()
        .zip(u.pixels.iter().flatten())
        .map(|(a, u)| ((a - u).abs() / u.abs().max(1e-3)) as f64)
        .fold(0.0, f64::max);
    // Only the rounding of the f32 per-source sums differs.
    assert!(worst < 1e-5, "worst relative difference {worst}");
}
