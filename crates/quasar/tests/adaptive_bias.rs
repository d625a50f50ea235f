//! The bias of adaptive stopping rules, on a synthetic image whose exact
//! mean is known: the left half is 1 plus rare fireflies (10 with
//! probability 1/100, so the fireflies carry 1/11 of its mean), the right
//! half smooth, and every sample an independent hash of (pixel, index,
//! seed). A rule that reads a pixel's own samples stops the pixels that
//! have not caught a firefly yet, low; the default estimate (the
//! neighbourhood without the pixel) must keep the image mean within four
//! standard errors of the truth, and the own-pixel variance rule must not
//! (so the test can fail).

use glam::Vec3;
use quasar::film::adaptive::{per_sample_errors, AdaptiveParams, ErrorEstimate};
use quasar::film::Film;
use quasar::integrator::Counters;
use quasar::render::PixelSample;
use quasar::render_adaptive::{sample_adaptively, AdaptiveMode, AdaptiveOptions, SampleSource};
use quasar::sampling::hash::hash_words;
use std::sync::atomic::AtomicBool;

const W: usize = 64;
const H: usize = 32;
const FIREFLY: f64 = 10.0;
const P: f64 = 0.01;
/// The exact image mean: (1 + P · FIREFLY + 1) / 2.
const TRUTH: f64 = (1.0 + P * FIREFLY + 1.0) / 2.0;

fn value(x: u32, y: u32, index: u32, seed: u64) -> f64 {
    let u =
        (hash_words(&[x as u64, y as u64, index as u64, seed]) >> 11) as f64 / (1u64 << 53) as f64;
    if (x as usize) < W / 2 {
        // 1 + a firefly with probability P (u < P), else exactly 1.
        if u < P {
            1.0 + FIREFLY
        } else {
            1.0
        }
    } else {
        0.5 + u
    }
}

/// The relative error of the image mean of an adaptive render with
/// `params` (budget 32 spp, first 8) and seed `seed`.
fn mean_error(params: AdaptiveParams, seed: u64) -> f64 {
    let sample = move |(x, y): (u32, u32), i: u32, _: &mut Counters| {
        PixelSample::Value(Vec3::splat(value(x, y, i, seed) as f32), 1.0)
    };
    let mut options = AdaptiveOptions::new(AdaptiveMode::Budget { avg_spp: 32 }, 8, 512);
    options.params = params;
    let (film, stats, _) = sample_adaptively(
        (W, H),
        SampleSource::Pixel(&sample),
        &options,
        &|_| {},
        &mut |_, _| {},
        &AtomicBool::new(false),
    )
    .unwrap();
    assert_eq!(stats.samples, (W * H * 32) as u64);
    let mean = film.pixels.iter().map(|p| p.mean().x as f64).sum::<f64>() / (W * H) as f64;
    mean / TRUTH - 1.0
}

/// Mean and standard error of the relative error over `seeds`.
fn bias(params: AdaptiveParams, seeds: u64) -> (f64, f64) {
    let e: Vec<f64> = (0..seeds).map(|s| mean_error(params, 100 + s)).collect();
    let m = e.iter().sum::<f64>() / seeds as f64;
    let var = e.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (seeds - 1) as f64;
    (m, (var / seeds as f64).sqrt())
}

#[test]
fn default_estimate_keeps_the_image_mean() {
    let (m, se) = bias(AdaptiveParams::default(), 12);
    // One seed's standard error of the mean is about 0.2 % (the left half's
    // per-sample variance P·FIREFLY², over W·H·32 samples), so se ≈ 0.06 %.
    assert!(se > 0.0 && se < 0.002, "se {se}");
    assert!(m.abs() < 4.0 * se, "default: bias {m:+.5} ± {se:.5}");
}

#[test]
fn own_pixel_variance_rule_is_biased_low() {
    let params = AdaptiveParams {
        estimate: ErrorEstimate::Variance,
        ..AdaptiveParams::default()
    };
    let (m, se) = bias(params, 8);
    assert!(m < -8.0 * se, "variance: bias {m:+.5} ± {se:.5}");
}

#[test]
fn default_estimate_ignores_the_pixels_own_samples() {
    // Changing one pixel's samples leaves its own estimate unchanged (the
    // reason the default is unbiased) and moves its neighbours'.
    let fill = |firefly_at: Option<usize>| {
        let mut f = Film::new(W, H);
        for y in 0..H {
            for x in 0..W {
                for i in 0..16u32 {
                    let mut v = value(x as u32, y as u32, i, 7);
                    if firefly_at == Some(y * W + x) && i == 3 {
                        v += 1000.0;
                    }
                    f.add_sample(x, y, Vec3::splat(v as f32), 1.0);
                }
            }
        }
        f
    };
    let k = 10 * W + 5;
    let (a, b) = (fill(None), fill(Some(k)));
    let params = AdaptiveParams::default();
    assert_eq!(params.self_weight, 0.0);
    let (sa, sb) = (
        per_sample_errors(&a, &a, &params),
        per_sample_errors(&b, &b, &params),
    );
    assert_eq!(sa[k], sb[k]);
    assert!(sb[k + 1] > 2.0 * sa[k + 1]);
}
