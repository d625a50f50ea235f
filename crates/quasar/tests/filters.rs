//! Pixel filters: chi-square goodness of fit of filter importance sampling
//! against each filter's shape |f| (Mitchell and Lanczos have negative
//! lobes, sampled by |f| with signed weights), the weights' sign and mean,
//! and a rendered edge: a box filter at 16 jittered samples antialiases it,
//! `none` (every sample at the pixel centre) gives the staircase.

use glam::Vec2;
use quasar::film::Filter;
use quasar::load::{load_scene_str, LoadOptions};
use quasar::render::{render, RenderOptions};
use quasar::sampling::pcg32::Pcg32;
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::sync::atomic::AtomicBool;

const BINS: usize = 24;
const SAMPLES: usize = 400_000;

fn filters() -> Vec<(&'static str, Filter)> {
    vec![
        (
            "mitchell B=C=1/3",
            Filter::mitchell(1.0 / 3.0, 1.0 / 3.0, 2.0),
        ),
        ("catmull-rom", Filter::mitchell(0.0, 0.5, 2.0)),
        ("mitchell B=1 C=0 r=1.5", Filter::mitchell(1.0, 0.0, 1.5)),
        ("lanczos tau=3", Filter::lanczos(3.0, 3.0)),
        ("lanczos tau=2 r=1.5", Filter::lanczos(2.0, 1.5)),
        ("gaussian", Filter::gaussian(0.5)),
        ("tent", Filter::Tent { radius: 1.0 }),
    ]
}

/// ∫ |f| over each of the BINS equal bins of [-r, r] (midpoint rule on a
/// fine sub-grid), for the 1D filter f(x) = eval((x, 0)) / eval((0, 0)).
fn bin_masses(filter: &Filter) -> Vec<f64> {
    let r = filter.radius() as f64;
    let f0 = filter.eval(Vec2::ZERO) as f64;
    let sub = 512;
    let h = 2.0 * r / (BINS * sub) as f64;
    (0..BINS)
        .map(|i| {
            (0..sub)
                .map(|j| {
                    let x = -r + ((i * sub + j) as f64 + 0.5) * h;
                    (filter.eval(Vec2::new(x as f32, 0.0)) as f64 / f0).abs() * h
                })
                .sum()
        })
        .collect()
}

/// ∫ f g / ∫ f over the support (midpoint rule).
fn filtered_average(filter: &Filter, g: impl Fn(Vec2) -> f64) -> f64 {
    let r = filter.radius();
    let n = 600;
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for i in 0..n {
        for j in 0..n {
            let p = Vec2::new(
                -r + 2.0 * r * (i as f32 + 0.5) / n as f32,
                -r + 2.0 * r * (j as f32 + 0.5) / n as f32,
            );
            let f = filter.eval(p) as f64;
            num += f * g(p);
            den += f;
        }
    }
    num / den
}

fn pearson_p(observed: &[u64], expected: &[f64]) -> f64 {
    // Pool the bins expecting fewer than 5 samples into one cell.
    let (mut chi2, mut cells, mut po, mut pe) = (0.0, 0usize, 0.0, 0.0);
    for (&o, &e) in observed.iter().zip(expected) {
        if e < 5.0 {
            po += o as f64;
            pe += e;
        } else {
            chi2 += (o as f64 - e).powi(2) / e;
            cells += 1;
        }
    }
    if pe > 0.0 {
        chi2 += (po - pe).powi(2) / pe.max(1e-9);
        cells += 1;
    }
    let dist = ChiSquared::new((cells - 1) as f64).unwrap();
    1.0 - dist.cdf(chi2)
}

#[test]
fn filter_importance_sampling_chi2() {
    let list = filters();
    let alpha = 0.01 / list.len() as f64; // Bonferroni
    for (k, (name, filter)) in list.iter().enumerate() {
        let r = filter.radius();
        let mut rng = Pcg32::new(k as u64, 7);
        let mut hist = vec![0u64; BINS * BINS];
        let (mut wsum, mut wsq) = (0.0f64, 0.0f64);
        // The filtered average of g, Σ w g / Σ w as the film computes it.
        let g = |p: Vec2| ((p.x * 1.3).cos() + p.y * p.y) as f64;
        let mut wg = Vec::with_capacity(SAMPLES);
        for _ in 0..SAMPLES {
            let u = Vec2::new(rng.next_f32(), rng.next_f32());
            let (o, w) = filter.sample(u);
            assert!(
                o.abs().max_element() <= r * (1.0 + 1e-5),
                "{name}: {o} outside"
            );
            let f = filter.eval(o);
            assert!(
                f * w >= 0.0,
                "{name}: weight {w} has the wrong sign for f = {f} at {o}"
            );
            wsum += w as f64;
            wsq += (w as f64).powi(2);
            wg.push((w as f64, w as f64 * g(o)));
            let bin = |x: f32| (((x + r) / (2.0 * r) * BINS as f32) as usize).min(BINS - 1);
            hist[bin(o.y) * BINS + bin(o.x)] += 1;
        }
        let m = bin_masses(filter);
        let total: f64 = m.iter().sum();
        let expected: Vec<f64> = (0..BINS * BINS)
            .map(|i| m[i / BINS] * m[i % BINS] / (total * total) * SAMPLES as f64)
            .collect();
        let p = pearson_p(&hist, &expected);
        // The weights are f / (p ∫f ∫f): their mean is 1.
        let n = SAMPLES as f64;
        let mean = wsum / n;
        let se = ((wsq / n - mean * mean) / n).sqrt();
        let ratio = wg.iter().map(|x| x.1).sum::<f64>() / wsum;
        // Delta-method standard error of the ratio estimator.
        let se_ratio = (wg.iter().map(|x| (x.1 - ratio * x.0).powi(2)).sum::<f64>() / n).sqrt()
            / (mean * n.sqrt());
        let exact = filtered_average(filter, g);
        println!("{name}: p = {p:.4}, mean weight {mean:.5} ± {se:.5}, filtered g {ratio:.5} ± {se_ratio:.5} (exact {exact:.5})");
        assert!(
            (ratio - exact).abs() < 4.0 * se_ratio,
            "{name}: filtered average {ratio} vs {exact}"
        );
        assert!(p > alpha, "{name}: chi-square p = {p}");
        assert!(
            (mean - 1.0).abs() < 4.0 * se + 1e-4,
            "{name}: mean weight {mean} ± {se}"
        );
    }
}

/// The harness can fail: Mitchell's samples do not fit the tent's shape.
#[test]
fn chi2_rejects_a_wrong_shape() {
    let sampled = Filter::mitchell(1.0 / 3.0, 1.0 / 3.0, 2.0);
    let claimed = Filter::Tent { radius: 2.0 };
    let mut rng = Pcg32::new(1, 1);
    let mut hist = vec![0u64; BINS * BINS];
    for _ in 0..SAMPLES {
        let (o, _) = sampled.sample(Vec2::new(rng.next_f32(), rng.next_f32()));
        let bin = |x: f32| (((x + 2.0) / 4.0 * BINS as f32) as usize).min(BINS - 1);
        hist[bin(o.y) * BINS + bin(o.x)] += 1;
    }
    let m = bin_masses(&claimed);
    let total: f64 = m.iter().sum();
    let expected: Vec<f64> = (0..BINS * BINS)
        .map(|i| m[i / BINS] * m[i % BINS] / (total * total) * SAMPLES as f64)
        .collect();
    assert!(pearson_p(&hist, &expected) < 1e-6);
}

#[test]
fn filter_names_parse() {
    for spec in [
        "box",
        "box:radius=1",
        "tent",
        "gaussian:stddev=0.3",
        "mitchell",
        "mitchell:b=0,c=0.5",
        "lanczos",
        "lanczos:tau=2,radius=2",
        "lanczos:lobes=2",
        "none",
    ] {
        Filter::parse(spec).unwrap_or_else(|e| panic!("{spec}: {e}"));
    }
    for bad in [
        "sinc",
        "box:stddev=1",
        "mitchell:b",
        "lanczos:tau=-1",
        "box:radius=100",
        "gaussian:stddev=nan",
    ] {
        assert!(Filter::parse(bad).is_err(), "{bad} parsed");
    }
    assert_eq!(Filter::None.sample(Vec2::new(0.9, 0.1)), (Vec2::ZERO, 1.0));
}

/// A lit half-plane whose edge is tilted 20° from the vertical, seen
/// straight on. Per row, the sum of pixel values is the lit width, a linear
/// function of the row for an antialiased image; the pixel-centre image
/// quantizes it to whole pixels (residual ≈ 1/√12 px about the line).
#[test]
fn box_filter_antialiases_an_edge_that_none_jaggies() {
    let n = 48;
    let scene = |filter: &str, sampler: &str| {
        let xml = edge_scene_xml(n, filter, (sampler, 16, 0), "1", 9.3969);
        load_scene_str(&xml, "edge.xml".as_ref(), &LoadOptions::default()).unwrap()
    };
    let residual = |filter: &str| -> (f64, bool) {
        let s = scene(filter, "stratified");
        let opts = RenderOptions {
            sample_range: (0, 16),
            tile_size: 8,
            time_limit: None,
        };
        let (film, _) = render(&s.job(), &opts, &|_| {}, &AtomicBool::new(false));
        let binary = film.pixels.iter().all(|p| {
            let v = p.mean().x;
            v == 0.0 || v == 1.0
        });
        // Rows away from the film border (where the filter is truncated).
        let rows: Vec<(f64, f64)> = (2..n - 2)
            .map(|y| {
                let w: f64 = (0..n).map(|x| film.pixel_mean(x, y).x as f64).sum();
                (y as f64, w)
            })
            .collect();
        let k = rows.len() as f64;
        let (mx, my) = (
            rows.iter().map(|r| r.0).sum::<f64>() / k,
            rows.iter().map(|r| r.1).sum::<f64>() / k,
        );
        let slope = rows.iter().map(|r| (r.0 - mx) * (r.1 - my)).sum::<f64>()
            / rows.iter().map(|r| (r.0 - mx).powi(2)).sum::<f64>();
        let rms = (rows
            .iter()
            .map(|r| (r.1 - my - slope * (r.0 - mx)).powi(2))
            .sum::<f64>()
            / k)
            .sqrt();
        assert!(
            slope.abs() > 0.2,
            "{filter}: the edge is not tilted (slope {slope})"
        );
        (rms, binary)
    };
    let (boxed, box_binary) = residual("box");
    let (none, none_binary) = residual("none");
    println!("lit width about its line: box {boxed:.3} px, none {none:.3} px");
    assert!(none_binary, "none: pixels must be all or nothing");
    assert!(!box_binary, "box: edge pixels must be partial");
    assert!(none > 0.2, "none: expected the staircase, residual {none}");
    assert!(
        boxed < 0.08,
        "box: expected a smooth edge, residual {boxed}"
    );
}

/// An n×n view of the tilted edge of a large rectangle emitting
/// `radiance` (direct emission only) whose centre is moved `x` to the
/// right: at x = 9.3969 the edge crosses the view, at x = 0 the rectangle
/// covers it.
fn edge_scene_xml(
    n: usize,
    filter: &str,
    (sampler, spp, seed): (&str, u32, u64),
    radiance: &str,
    x: f32,
) -> String {
    format!(
        r#"<scene version="3.0.0">
          <integrator type="path"><integer name="max_depth" value="1"/></integrator>
          <sensor type="perspective">
            <float name="fov" value="30"/>
            <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
            <sampler type="{sampler}"><integer name="sample_count" value="{spp}"/>
              <integer name="seed" value="{seed}"/></sampler>
            <film type="hdrfilm"><integer name="width" value="{n}"/><integer name="height" value="{n}"/>
              <rfilter type="{filter}"/></film>
          </sensor>
          <shape type="rectangle">
            <transform name="to_world">
              <scale value="10"/><rotate z="1" angle="20"/><translate x="{x}" y="3.4202"/>
            </transform>
            <emitter type="area"><rgb name="radiance" value="{radiance}"/></emitter>
          </shape>
        </scene>"#
    )
}

/// Splatting and filter importance sampling estimate the same filtered
/// image: on a tilted emitter edge, with the gaussian and the tent, the
/// 8×8 block means of the two agree within 4.5 standard errors (from each
/// pixel's own-sample variance, which is what the block mean of either
/// estimate averages), and a constant emitter gives exactly its radiance
/// in every splatted pixel (Σ f L / Σ f, also at the truncated border).
#[test]
fn splatting_and_filter_importance_sampling_agree() {
    use quasar::render::Reconstruction;
    let n = 32;
    let opts = RenderOptions {
        sample_range: (0, 64),
        tile_size: 8,
        time_limit: None,
    };
    let render_mode = |filter: &str, offset: f32, mode: Reconstruction, seed: u64| {
        let src = edge_scene_xml(n, filter, ("independent", 64, seed), "2, 1, 0.5", offset);
        let mut s = load_scene_str(&src, "edge.xml".as_ref(), &LoadOptions::default()).unwrap();
        s.film.reconstruction = mode;
        let (film, _) = render(&s.job(), &opts, &|_| {}, &AtomicBool::new(false));
        film
    };
    // Constant radiance: the rectangle covers the whole view.
    let flat = render_mode("gaussian", 0.0, Reconstruction::Splat, 1);
    assert!(flat.splat.is_some());
    for y in 0..n {
        for x in 0..n {
            let v = flat.pixel_mean(x, y);
            assert!(
                (v - glam::Vec3::new(2.0, 1.0, 0.5)).abs().max_element() < 1e-5,
                "{x},{y}: {v}"
            );
        }
    }
    for filter in ["gaussian", "tent"] {
        let a = render_mode(filter, 9.3969, Reconstruction::Splat, 3);
        let b = render_mode(filter, 9.3969, Reconstruction::Importance, 4);
        assert!(a.splat.is_some() && b.splat.is_none());
        let mut worst = 0.0f64;
        let mut tested = 0;
        for by in (0..n).step_by(8) {
            for bx in (0..n).step_by(8) {
                let (mut da, mut va) = (0.0f64, 0.0f64);
                for y in by..by + 8 {
                    for x in bx..bx + 8 {
                        da += (a.pixel_mean(x, y).x - b.pixel_mean(x, y).x) as f64;
                        let i = y * n + x;
                        va += (a.pixels[i].variance_of_mean().x + b.pixels[i].variance_of_mean().x)
                            as f64;
                    }
                }
                if va > 0.0 {
                    tested += 1;
                    worst = worst.max(da.abs() / va.sqrt());
                }
            }
        }
        assert!(tested >= 4, "{filter}: only {tested} blocks with noise");
        assert!(worst < 4.5, "{filter}: a block differs by {worst:.2} SE");
        // Splatting averages each pixel over its footprint: the
        // difference of two independent renders (pure noise) is smaller
        // (expected 2.25x in variance for the tent, about 3.5x for the
        // gaussian; asserted with margin for the ~80 noisy edge pixels).
        let noise = |mode: Reconstruction| -> f64 {
            let (u, v) = (
                render_mode(filter, 9.3969, mode, 11),
                render_mode(filter, 9.3969, mode, 12),
            );
            (0..n * n)
                .map(|i| {
                    ((u.pixel_mean(i % n, i / n).x - v.pixel_mean(i % n, i / n).x) as f64).powi(2)
                })
                .sum()
        };
        let (ns, ni) = (
            noise(Reconstruction::Splat),
            noise(Reconstruction::Importance),
        );
        assert!(
            ni > 0.0 && ns < ni / 1.5,
            "{filter}: splat noise {ns:.3e}, importance {ni:.3e}"
        );
    }
}
