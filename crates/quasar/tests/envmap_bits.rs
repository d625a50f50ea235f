//! The environment map's sampling, radiance and density, bit for bit
//! against the straightforward formulas they were first written as
//! (sampling: the radiance and density at the point drawn, which agree with
//! a lookup along the sampled direction up to its rounding)
//! (`Reference` below: texels as RGB, luminances recomputed, `floor`, `%`
//! and divisions by the width, a plain binary search over each cumulative
//! table). The fast versions (guide tables whose entries carry their cells,
//! texels with their luminance, padded rows) must change no result: images
//! are compared byte for byte across such changes. Both densities are
//! checked: the compensated one the map samples by default (luminance
//! above the map's mean, MIS compensation) and the full one.

// `!(x > 0.0)` is the NaN-rejecting test the library writes.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{Affine3A, Mat3, Vec2, Vec3};
use quasar::film::image_io::read_rgb;
use quasar::sampling::pcg32::Pcg32;
use quasar::sampling::warp;
// The map's arc tangent and arc cosine (polynomials, `equirect`) are part
// of its definition, as the formulas below are.
use quasar::scene::light::equirect::{acos, atan2};
use quasar::scene::light::{luminance, EnvironmentMap, LightContext};
use std::f32::consts::PI;
use std::path::Path;

/// A piecewise-constant distribution inverted by binary search.
struct Table {
    cdf: Vec<f64>,
    weight: Vec<f32>,
}

impl Table {
    fn new(weights: &[f32]) -> Self {
        let weight: Vec<f32> = weights
            .iter()
            .map(|&w| if w > 0.0 && w.is_finite() { w } else { 0.0 })
            .collect();
        let mut cdf = vec![0.0f64];
        for &w in &weight {
            cdf.push(cdf.last().unwrap() + w as f64);
        }
        Table { cdf, weight }
    }

    fn invert(&self, u: f32) -> Option<(usize, f32, f32)> {
        let n = self.weight.len();
        let total = self.cdf[n];
        if !(total > 0.0) {
            return None;
        }
        let target = (u as f64).clamp(0.0, 1.0) * total;
        let mut i = self.cdf[1..].partition_point(|&c| c <= target).min(n - 1);
        while self.weight[i] == 0.0 && i > 0 {
            i -= 1;
        }
        while self.weight[i] == 0.0 {
            i += 1;
        }
        let w = self.weight[i] as f64;
        let frac = ((target - self.cdf[i]) / w).clamp(0.0, 1.0 - f64::EPSILON / 2.0);
        let frac = (frac as f32).min(1.0 - f32::EPSILON / 2.0);
        Some((i, frac, (w / total) as f32))
    }
}

/// The environment map as first written.
struct Reference {
    width: usize,
    height: usize,
    texels: Vec<Vec3>,
    to_world: Mat3,
    to_local: Mat3,
    rows: Vec<Table>,
    marginal: Table,
    boundary_cos: Vec<f32>,
    integral: f64,
    /// The luminance the sampling follows is `max(0, L − mean)`
    /// (`None`: L itself).
    mean: Option<f32>,
}

impl Reference {
    fn new(
        width: usize,
        height: usize,
        texels: &[[f32; 3]],
        scale: f32,
        m: Affine3A,
        compensate: bool,
    ) -> Self {
        let texels: Vec<Vec3> = texels.iter().map(|&t| Vec3::from(t) * scale).collect();
        let full: Vec<f32> = texels.iter().map(|&t| luminance(t).max(0.0)).collect();
        let rows = height - 1;
        let pi = std::f64::consts::PI;
        let dphi = 2.0 * pi / width as f64;
        let integrate = |lum: &[f32]| {
            let mut weights = vec![0.0f32; width * rows];
            let mut integral = 0.0f64;
            for j in 0..rows {
                let band =
                    (pi * j as f64 / rows as f64).cos() - (pi * (j + 1) as f64 / rows as f64).cos();
                let omega = dphi * band;
                for i in 0..width {
                    let i1 = (i + 1) % width;
                    let m = 0.25
                        * (lum[j * width + i]
                            + lum[j * width + i1]
                            + lum[(j + 1) * width + i]
                            + lum[(j + 1) * width + i1]) as f64;
                    weights[j * width + i] = (m * omega) as f32;
                    integral += m * omega;
                }
            }
            (weights, integral)
        };
        let (mut weights, mut integral) = integrate(&full);
        let mean = (integral / (4.0 * pi)) as f32;
        let above: Vec<f32> = full.iter().map(|&l| (l - mean).max(0.0)).collect();
        let mean = (compensate && above.iter().any(|&l| l > 0.0)).then_some(mean);
        if mean.is_some() {
            (weights, integral) = integrate(&above);
        }
        let row_tables: Vec<Table> = weights.chunks(width).map(Table::new).collect();
        let totals: Vec<f32> = row_tables.iter().map(|t| t.cdf[width] as f32).collect();
        let to_world = Mat3::from(m.matrix3);
        Reference {
            width,
            height,
            texels,
            to_world,
            to_local: to_world.inverse(),
            rows: row_tables,
            marginal: Table::new(&totals),
            boundary_cos: (0..=rows)
                .map(|j| (PI * j as f32 / rows as f32).cos())
                .collect(),
            integral,
            mean,
        }
    }

    /// The luminance the sampling follows for a texel.
    fn sampled_luminance(&self, t: Vec3) -> f32 {
        let l = luminance(t).max(0.0);
        match self.mean {
            Some(mean) => (l - mean).max(0.0),
            None => l,
        }
    }

    fn coords(&self, d: Vec3) -> (f32, f32, f32) {
        let v = (self.to_local * d).normalize_or_zero();
        let u = atan2(v.x, -v.z) * (0.5 / PI) - 0.5 / self.width as f32;
        let u = u - u.floor();
        let z = v.y.clamp(-1.0, 1.0);
        let t = acos(z) / PI;
        (if u >= 1.0 { 0.0 } else { u }, t, z)
    }

    fn corners(&self, i: usize, j: usize) -> [Vec3; 4] {
        let (w, i1) = (self.width, (i + 1) % self.width);
        [
            self.texels[j * w + i],
            self.texels[j * w + i1],
            self.texels[(j + 1) * w + i],
            self.texels[(j + 1) * w + i1],
        ]
    }

    fn eval_pdf(&self, d: Vec3) -> (Vec3, f32) {
        let (us, t, z) = self.coords(d);
        let x = us * self.width as f32;
        let y = t * (self.height - 1) as f32;
        let i = (x as usize).min(self.width - 1);
        let j = (y as usize).min(self.height - 2);
        let (fx, fy) = (x - i as f32, y - j as f32);
        let c = self.corners(i, j);
        let radiance =
            (c[0] * (1.0 - fx) + c[1] * fx) * (1.0 - fy) + (c[2] * (1.0 - fx) + c[3] * fx) * fy;
        if !(self.integral > 0.0) {
            return (radiance, 0.0);
        }
        let (c0, c1) = (self.boundary_cos[j], self.boundary_cos[j + 1]);
        let yc = ((c0 - z) / (c0 - c1)).clamp(0.0, 1.0);
        let lum = c.map(|t| self.sampled_luminance(t));
        let b = warp::bilinear(Vec2::new(fx.clamp(0.0, 1.0), yc), lum);
        (radiance, (b as f64 / self.integral) as f32)
    }

    fn sample_eval(&self, u: Vec2) -> Option<(Vec3, Vec3, f32)> {
        let (j, fy, py) = self.marginal.invert(u.y)?;
        let (i, fx, px) = self.rows[j].invert(u.x).unwrap();
        if !(px * py > 0.0) {
            return None;
        }
        let lum = self.corners(i, j).map(|t| self.sampled_luminance(t));
        let f = warp::square_to_bilinear(Vec2::new(fx, fy), lum);
        let us = (i as f32 + f.x) / self.width as f32;
        let (c0, c1) = (self.boundary_cos[j], self.boundary_cos[j + 1]);
        let cos_theta = (c0 + f.y * (c1 - c0)).clamp(-1.0, 1.0);
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        let phi = 2.0 * PI * (us + 0.5 / self.width as f32);
        let (s, c) = phi.sin_cos();
        let local = Vec3::new(s * sin_theta, cos_theta, -c * sin_theta);
        let d = (self.to_world * local).normalize();
        // Radiance (bilinear in u and t = θ / π) and density (the corners'
        // luminance interpolated at the sampled point) where it was drawn.
        let c = self.corners(i, j);
        let t = acos(cos_theta) / PI;
        let fy = (t * (self.height - 1) as f32 - j as f32).clamp(0.0, 1.0);
        let fx = f.x;
        let radiance =
            (c[0] * (1.0 - fx) + c[1] * fx) * (1.0 - fy) + (c[2] * (1.0 - fx) + c[3] * fx) * fy;
        let pdf = (warp::bilinear(f, lum) as f64 / self.integral) as f32;
        (pdf > 0.0).then_some((d, radiance, pdf))
    }
}

fn bits(v: Vec3) -> [u32; 3] {
    v.to_array().map(f32::to_bits)
}

/// `count` samples and `count` directions (uniform, and along the poles,
/// the seam and the axes) give the same bits from both.
fn check(width: usize, height: usize, texels: &[[f32; 3]], scale: f32, m: Affine3A, count: usize) {
    let env = EnvironmentMap::new(width, height, texels.to_vec(), scale, m);
    let complete = LightContext {
        shapes: &[],
        scene_center: Vec3::ZERO,
        scene_radius: 1.0,
        complete_light_pdfs: true,
    };
    for compensated in [true, false] {
        let map = if compensated {
            &env
        } else {
            env.for_context(&complete)
        };
        let r = Reference::new(width, height, texels, scale, m, compensated);
        assert_eq!(map.is_compensated(), r.mean.is_some());
        check_map(map, &r, m, count);
    }
}

fn check_map(env: &EnvironmentMap, r: &Reference, m: Affine3A, count: usize) {
    let (width, height) = (r.width, r.height);
    let mut rng = Pcg32::new(width as u64, height as u64);
    let mut us: Vec<Vec2> = (0..count)
        .map(|_| Vec2::new(rng.next_f32(), rng.next_f32()))
        .collect();
    us.extend([Vec2::ZERO, Vec2::ONE, Vec2::new(1.0 - f32::EPSILON, 0.5)]);
    for u in us {
        let (a, b) = (env.sample_eval(u), r.sample_eval(u));
        assert_eq!(a.is_some(), b.is_some(), "u = {u}");
        if let (Some(a), Some(b)) = (a, b) {
            assert_eq!(
                (bits(a.0), bits(a.1), a.2.to_bits()),
                (bits(b.0), bits(b.1), b.2.to_bits()),
                "sample at u = {u}: {a:?} vs {b:?}"
            );
            // What a ray along the sampled direction finds: the same up
            // to the rounding of the direction (through `atan2`, a
            // position error of about 1e-7 · u · W texels: at most 9.1e-4
            // relative on matpreview's 512-wide map). At the poles every
            // column is the same direction, and the lookup takes one.
            let (l, p) = r.eval_pdf(a.0);
            if (r.to_local * a.0).y.abs() < 1.0 {
                let rel = (a.1 - l).abs().max_element() / a.1.max(l).max_element();
                // Compensated, the samples gather at the sun's edge, where
                // the radiance changes by 10⁴ across a texel: the same
                // position error costs more there.
                let bound = if r.mean.is_some() { 1e-2 } else { 2e-3 };
                assert!(rel <= bound, "radiance at u = {u}: {a:?} vs {l}");
                // Compensated, relative to the uniform density where the
                // density is below it: near 0 inside a patch it is steep
                // relative to its value.
                let scale = if r.mean.is_some() {
                    a.2.max(p).max(0.25 / PI)
                } else {
                    a.2.max(p)
                };
                assert!(
                    (a.2 - p).abs() <= 2e-3 * scale,
                    "pdf at u = {u}: {a:?} vs {p}"
                );
            }
        }
    }
    let mut ds: Vec<Vec3> = (0..count)
        .map(|_| {
            let z = 1.0 - 2.0 * rng.next_f32();
            let phi = 2.0 * PI * rng.next_f32();
            let s = (1.0 - z * z).max(0.0).sqrt();
            Vec3::new(s * phi.cos(), z, s * phi.sin())
        })
        .collect();
    for d in [Vec3::X, Vec3::Y, Vec3::Z] {
        ds.extend([d, -d, m.transform_vector3(d), -m.transform_vector3(d)]);
    }
    // Around the seam: u = 0 lies at local −z.
    for k in -4..=4 {
        let e = k as f32 * 1e-7;
        ds.push(m.transform_vector3(Vec3::new(e, 0.3, -1.0)));
    }
    ds.push(Vec3::ZERO);
    for d in ds {
        let (a, b) = (env.eval_pdf(d), r.eval_pdf(d));
        assert_eq!(
            (bits(a.0), a.1.to_bits()),
            (bits(b.0), b.1.to_bits()),
            "direction {d}: {a:?} vs {b:?}"
        );
        assert_eq!(bits(env.eval(d)), bits(b.0), "eval at {d}");
        assert_eq!(env.pdf(d).to_bits(), b.1.to_bits(), "pdf at {d}");
    }
}

/// A sky with a sun, a black band and a negative texel.
fn synthetic(width: usize, height: usize) -> Vec<[f32; 3]> {
    let mut rng = Pcg32::new(11, 13);
    (0..width * height)
        .map(|k| {
            let (x, y) = (k % width, k / width);
            let mut c = [
                0.2 + 0.1 * rng.next_f32(),
                0.3 + 0.05 * (y as f32),
                0.5 * rng.next_f32(),
            ];
            if (x == width / 3 || x == width / 3 + 1) && y == height / 4 {
                c = [5e3, 4e3, 3e3];
            }
            if y == height * 2 / 3 {
                c = [0.0; 3];
            }
            if k == 5 {
                c = [-1.0, 0.5, 0.2];
            }
            c
        })
        .collect()
}

#[test]
fn synthetic_maps_match_the_reference_bit_for_bit() {
    let turned = Affine3A::from_rotation_x(0.4) * Affine3A::from_rotation_y(1.1);
    // A power-of-two width (products for the divisions) and an odd one.
    for (w, h) in [(64, 32), (37, 19), (1, 2), (2, 3)] {
        let texels = synthetic(w, h);
        for m in [Affine3A::IDENTITY, turned] {
            check(w, h, &texels, 1.5, m, 20_000);
        }
    }
    // All black: no sampling, zero density.
    check(8, 4, &[[0.0; 3]; 32], 1.0, Affine3A::IDENTITY, 100);
}

#[test]
fn matpreview_map_matches_the_reference_bit_for_bit() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes/matpreview/envmap.exr");
    let image = read_rgb(&path).expect("matpreview's envmap.exr");
    // The scene's to_world (a turn, as the loader keeps it).
    let m = Mat3::from_cols_array(&[
        -0.224951, -0.974370, 0.0, -0.000001, 0.0, 1.0, -0.974370, 0.224951, -0.000001,
    ]) * Mat3::from_rotation_y(PI);
    let m = Affine3A::from_mat3(m);
    check(image.width, image.height, &image.pixels, 3.0, m, 50_000);
}
