//! ns per `EnvironmentMap::sample_eval` (next-event estimation) and per
//! `eval_pdf` (a BSDF-sampled ray escaping) on matpreview's 512 × 256
//! environment map, turned as in its scene (`cargo bench -p quasar --bench
//! envmap`), best of five runs of 400 000 calls. The tables stay in the
//! cache here, unlike in a render, where the BVH traversal between two light
//! samples evicts them: this times the arithmetic and the dependent loads,
//! not the misses. Pass `--json` for machine-readable output.

use glam::{Affine3A, Mat3, Vec2, Vec3};
use quasar::film::image_io::read_rgb;
use quasar::sampling::pcg32::Pcg32;
use quasar::scene::light::EnvironmentMap;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

const N: usize = 400_000;

/// Best of five runs of `f` over `N` calls, in ns per call.
fn time(mut f: impl FnMut(usize) -> f32) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let start = Instant::now();
        let mut acc = 0.0f32;
        for k in 0..N {
            acc += f(k);
        }
        black_box(acc);
        best = best.min(start.elapsed().as_secs_f64() * 1e9 / N as f64);
    }
    best
}

fn main() {
    let json = std::env::args().any(|a| a == "--json");
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes/matpreview/envmap.exr");
    let image = read_rgb(&path).expect("matpreview's envmap.exr");
    // The scene's to_world: rotate y by -180°, then its matrix.
    let m = Mat3::from_cols_array(&[
        -0.224951, -0.974370, 0.0, -0.000001, 0.0, 1.0, -0.974370, 0.224951, -0.000001,
    ]) * Mat3::from_rotation_y((-180.0f32).to_radians());
    let env = EnvironmentMap::new(
        image.width,
        image.height,
        image.pixels,
        3.0,
        Affine3A::from_mat3(m),
    );
    let mut rng = Pcg32::new(1, 2);
    let us: Vec<Vec2> = (0..N)
        .map(|_| Vec2::new(rng.next_f32(), rng.next_f32()))
        .collect();
    // Uniform directions: escaping rays come from every side.
    let ds: Vec<Vec3> = (0..N)
        .map(|_| {
            let z = 1.0 - 2.0 * rng.next_f32();
            let phi = 2.0 * std::f32::consts::PI * rng.next_f32();
            let r = (1.0 - z * z).max(0.0).sqrt();
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect();
    let sample = time(|k| {
        let (d, l, p) = env.sample_eval(us[k]).unwrap_or_default();
        d.x + l.x + p
    });
    let eval_pdf = time(|k| {
        let (l, p) = env.eval_pdf(ds[k]);
        l.x + p
    });
    if json {
        println!("{{\"sample_eval_ns\":{sample:.2},\"eval_pdf_ns\":{eval_pdf:.2}}}");
    } else {
        println!("sample_eval {sample:8.2} ns   eval_pdf {eval_pdf:8.2} ns");
    }
}
