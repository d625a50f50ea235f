//! Rendering a scene with independent samples and comparing two renders by
//! their block means in standard errors, shared by the test files that
//! check an estimator for bias (`integrators.rs`, `light_sampler.rs`): the
//! standard errors come from the films' per-pixel variance, and the two
//! renders must use different seeds (independent).

#![allow(dead_code)]

use quasar::film::Film;
use quasar::load::LoadedScene;
use quasar::render::{render, RenderOptions};
use std::sync::atomic::AtomicBool;

/// Renders `scene` with its integrator, `spp` independent samples a pixel
/// and `seed`; no sample may be dropped.
pub fn render_independent(scene: &mut LoadedScene, spp: u32, seed: u64) -> Film {
    let mut spec = scene.sampler_spec.clone();
    spec.name = "independent".into();
    spec.spp = spp;
    spec.seed = seed;
    scene.set_sampler(spec).unwrap();
    let options = RenderOptions {
        sample_range: (0, spp),
        tile_size: 8,
        time_limit: None,
    };
    let job = scene.job();
    let (film, stats) = render(&job, &options, &|_| {}, &AtomicBool::new(false));
    assert_eq!(stats.dropped, 0);
    film
}

/// Mean of the channel average over the pixels of a region and its
/// standard error; the channels of a pixel are correlated, so their
/// standard errors are added (an upper bound), pixels are independent.
pub fn region(film: &Film, x0: usize, y0: usize, w: usize, h: usize) -> (f64, f64) {
    let (mut m, mut v) = (0.0f64, 0.0f64);
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            let p = &film.pixels[y * film.width + x];
            let (mean, var) = (p.mean(), p.variance_of_mean());
            m += (mean.x + mean.y + mean.z) as f64 / 3.0;
            let sd = (var.x.sqrt() + var.y.sqrt() + var.z.sqrt()) as f64 / 3.0;
            v += sd * sd;
        }
    }
    let n = (w * h) as f64;
    (m / n, v.sqrt() / n)
}

/// (whole-image deviation, largest deviation of a `block`×`block` mean),
/// in standard errors, signed for the whole image (test − reference).
pub fn deviation(test: &Film, reference: &Film, block: usize) -> (f64, f64) {
    let z = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0) / (a.1 * a.1 + b.1 * b.1).sqrt().max(1e-12);
    let (w, h) = (test.width, test.height);
    let whole = z(region(test, 0, 0, w, h), region(reference, 0, 0, w, h));
    let mut worst = 0.0f64;
    for by in (0..h).step_by(block) {
        for bx in (0..w).step_by(block) {
            let d = z(
                region(test, bx, by, block, block),
                region(reference, bx, by, block, block),
            );
            worst = worst.max(d.abs());
        }
    }
    (whole, worst)
}
