//! Adaptive sampling: the samples go where the variance is, the budget is
//! exact, pixels continue their own sample sequences, and the result does not
//! depend on the thread count.

use glam::Vec3;
use quasar::film::adaptive::{allocate_budget, per_sample_errors, AdaptiveParams, ErrorEstimate};
use quasar::film::Film;
use quasar::load::SamplerSpec;
use quasar::load::{load_cornell_box, LoadOptions, LoadedScene};
use quasar::render::{render, RenderOptions};
use quasar::render_adaptive::{render_adaptive, AdaptiveMode, AdaptiveOptions};
use quasar::sampling::pcg32::Pcg32;
use std::sync::atomic::AtomicBool;

/// A 32 × 16 film with `n` samples per pixel of mean 1; the left half has
/// standard deviation 10 (100× the variance of the right half's 1).
fn synthetic(n: u32, seed: u64) -> (Film, Film) {
    let (w, h) = (32, 16);
    let mut full = Film::new(w, h);
    let mut half = Film::new(w, h);
    let mut rng = Pcg32::new(seed, 1);
    for y in 0..h {
        for x in 0..w {
            let sd = if x < w / 2 { 10.0 } else { 1.0 };
            for i in 0..n {
                // Sum of uniforms: mean 0, variance 1 (Irwin–Hall, 12 terms).
                let z: f32 = (0..12).map(|_| rng.next_f32()).sum::<f32>() - 6.0;
                let l = Vec3::splat(1.0 + sd * z);
                full.add_sample(x, y, l, 1.0);
                if quasar::film::adaptive::is_class_a(i) {
                    half.add_sample(x, y, l, 1.0);
                }
            }
        }
    }
    (full, half)
}

#[test]
fn pixels_with_100x_the_variance_get_most_samples() {
    let n = 16u64;
    for estimate in [
        ErrorEstimate::Cycles,
        ErrorEstimate::Variance,
        ErrorEstimate::Hybrid,
    ] {
        let (full, half) = synthetic(n as u32, 3);
        let params = AdaptiveParams {
            estimate,
            ..AdaptiveParams::default()
        };
        let s = per_sample_errors(&full, &half, &params);
        let counts = vec![n; full.pixels.len()];
        let extra = full.pixels.len() as u64 * 48; // to 64 spp on average
        let add = allocate_budget(&s, &counts, extra, 1024, 1);
        assert_eq!(add.iter().sum::<u64>(), extra);
        let left: u64 = (0..full.pixels.len())
            .filter(|i| i % full.width < full.width / 2)
            .map(|i| add[i])
            .sum();
        // The optimum is n ∝ σ, 10 : 1, so ~91 % of the total goes left;
        // even the one-degree-of-freedom half-buffer estimate must put
        // most of the added samples there.
        let share = left as f64 / extra as f64;
        let want = if estimate == ErrorEstimate::Cycles {
            0.75
        } else {
            0.85
        };
        assert!(share > want, "{estimate:?}: {share}");
    }
}

fn small_cbox(spp: u32, sampler: &str) -> LoadedScene {
    let mut scene = load_cornell_box(&LoadOptions::default()).unwrap();
    scene.film.crop_offset = (100, 100);
    scene.film.crop_size = (13, 11);
    let spec = SamplerSpec {
        name: sampler.to_string(),
        spp,
        ..scene.sampler_spec.clone()
    };
    scene.set_sampler(spec).unwrap();
    scene
}

fn run_adaptive(scene: &LoadedScene, options: &AdaptiveOptions, threads: usize) -> Film {
    run_adaptive_stats(scene, options, threads).0
}

fn run_adaptive_stats(
    scene: &LoadedScene,
    options: &AdaptiveOptions,
    threads: usize,
) -> (Film, quasar::render::RenderStats) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let job = scene.job();
    let (film, stats, rounds) = pool
        .install(|| {
            render_adaptive(
                &job,
                options,
                &|_| {},
                &mut |_, _| {},
                &AtomicBool::new(false),
            )
        })
        .unwrap();
    assert!(rounds >= 2);
    assert_eq!(stats.dropped, 0);
    (film, stats)
}

#[test]
fn budget_is_exact_and_deterministic_at_any_thread_count() {
    let scene = small_cbox(64, "sobol");
    for estimate in [
        ErrorEstimate::Cycles,
        ErrorEstimate::Variance,
        ErrorEstimate::Hybrid,
    ] {
        let mut options = AdaptiveOptions::new(AdaptiveMode::Budget { avg_spp: 9 }, 4, 64);
        options.params.estimate = estimate;
        options.tile_size = 4;
        let (one, stats) = run_adaptive_stats(&scene, &options, 1);
        let three = run_adaptive(&scene, &options, 3);
        assert_eq!(one, three, "{estimate:?}: 1 vs 3 threads");
        // The splatting film samples the crop and its margin of 2 pixels
        // (the gaussian's), as a uniform render does: the budget covers them.
        assert_eq!(stats.samples, 17 * 15 * 9, "{estimate:?}");
        let total: u64 = one.pixels.iter().map(|p| p.count).sum();
        assert!(total > 13 * 11 * 4 && total < 17 * 15 * 9, "{estimate:?}");
        let (lo, hi) = one.sample_count_range();
        assert!(lo >= 4 && hi <= 64 && hi > lo, "{lo}..{hi}");
    }
    // Whole patterns of 4 (a non-progressive sampler), with a remainder:
    // 143 · (9 − 4) = 715 = 4 · 178 + 3.
    let mut scene = small_cbox(4, "stratified");
    scene.film.reconstruction = quasar::render::Reconstruction::Importance;
    let mut options = AdaptiveOptions::new(AdaptiveMode::Budget { avg_spp: 9 }, 4, 64);
    options.granule = 4;
    let film = run_adaptive(&scene, &options, 2);
    assert_eq!(
        film.pixels.iter().map(|p| p.count).sum::<u64>(),
        13 * 11 * 9
    );
    let off_pattern = film.pixels.iter().filter(|p| p.count % 4 != 0).count();
    assert!(off_pattern <= 3, "{off_pattern}");
}

#[test]
fn threshold_mode_is_deterministic_and_stops() {
    let scene = small_cbox(64, "independent");
    let mut options = AdaptiveOptions::new(AdaptiveMode::Threshold { threshold: 0.3 }, 4, 64);
    options.tile_size = 4;
    let one = run_adaptive(&scene, &options, 1);
    let two = run_adaptive(&scene, &options, 2);
    assert_eq!(one, two);
    let (lo, hi) = one.sample_count_range();
    assert!(lo >= 4 && hi <= 64 && lo < hi, "{lo}..{hi}");
}

#[test]
fn each_pixel_continues_its_own_sequence() {
    // Pixel p of the adaptive render holds exactly samples [0, n_p) of p:
    // the same statistics as a uniform render of n_p samples (with the
    // filter importance sampling adaptive renders use).
    let mut scene = small_cbox(32, "zsobol");
    scene.film.reconstruction = quasar::render::Reconstruction::Importance;
    let options = AdaptiveOptions::new(AdaptiveMode::Budget { avg_spp: 8 }, 4, 32);
    let film = run_adaptive(&scene, &options, 2);
    let job = scene.job();
    let mut counts: Vec<u64> = film.pixels.iter().map(|p| p.count).collect();
    counts.sort_unstable();
    counts.dedup();
    let mut checked = 0;
    for n in [
        counts[0],
        counts[counts.len() / 2],
        counts[counts.len() - 1],
    ] {
        let i = film.pixels.iter().position(|p| p.count == n).unwrap();
        let uniform = RenderOptions {
            sample_range: (0, n as u32),
            tile_size: 16,
            time_limit: None,
        };
        let (u, _) = render(&job, &uniform, &|_| {}, &AtomicBool::new(false));
        assert_eq!(u.pixels[i], film.pixels[i], "pixel {i} with {n} samples");
        checked += 1;
    }
    assert!(checked == 3 && counts.len() >= 3, "{counts:?}");
}

#[test]
fn contradictions_are_usage_errors() {
    let bad = [
        AdaptiveOptions::new(AdaptiveMode::Budget { avg_spp: 8 }, 16, 8),
        AdaptiveOptions::new(AdaptiveMode::Budget { avg_spp: 4 }, 8, 64),
        AdaptiveOptions::new(AdaptiveMode::Budget { avg_spp: 128 }, 8, 64),
        AdaptiveOptions::new(AdaptiveMode::Threshold { threshold: -1.0 }, 8, 64),
        AdaptiveOptions::new(
            AdaptiveMode::Threshold {
                threshold: f64::NAN,
            },
            8,
            64,
        ),
        AdaptiveOptions::new(AdaptiveMode::Time, 8, 64),
        AdaptiveOptions::new(AdaptiveMode::Budget { avg_spp: 8 }, 1, 64),
    ];
    for o in bad {
        assert!(
            matches!(o.validate(), Err(quasar::Error::Usage(_))),
            "{o:?}"
        );
    }
}
