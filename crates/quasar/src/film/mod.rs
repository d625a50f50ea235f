//! The film: per-pixel sample statistics, pixel filters and image files.
//!
//! Each pixel keeps the weighted sum of its samples, the sum of their
//! squares, the sum of weights and the sample count (DESIGN.md invariant
//! 5). The sums are kept in 128-bit fixed point (2^-40 resolution):
//! integer addition is associative, so a pixel's value does not depend on
//! the order in which its samples arrive — images are bit-identical at any
//! thread count, and `merge` of sample ranges equals one run over their
//! union, exactly.
//!
//! ```
//! use glam::Vec3;
//! use quasar::film::Film;
//! let mut a = Film::new(2, 1);
//! let mut b = Film::new(2, 1);
//! a.add_sample(0, 0, Vec3::new(1.0, 2.0, 3.0), 1.0);
//! b.add_sample(0, 0, Vec3::new(3.0, 2.0, 1.0), 1.0);
//! a.merge(&b).unwrap();
//! assert_eq!(a.pixel_mean(0, 0), Vec3::splat(2.0));
//! ```

pub mod adaptive;
pub mod compensated_splat;
pub mod filter;
pub mod filter_table;
pub mod image_io;
pub mod splat;
pub mod spp_map;

pub use filter::Filter;
pub use splat::SplatStats;

use crate::error::{Error, Location, Result};
use glam::Vec3;
use image_io::{ChannelData, ChannelImage, RgbImage};
use std::path::Path;

const FIX_SCALE: f64 = (1u64 << 40) as f64;

/// Scaled values below this in magnitude convert to fixed point through
/// an i64 ([`to_fixed`]).
const I64_FIXED_LIMIT: f64 = 9.0e18;

/// 1 in fixed point: `to_fixed(1.0)`.
const FIX_ONE: i128 = 1 << 40;

/// `(v · 2^40).round() as i128`, without the library calls for `round`
/// and the i128 conversion where the value fits an i64 (every sample):
/// adding ½ − 2⁻⁵⁴ with the sign of y and truncating is `round`'s rule
/// (half away from zero) for every double: the sum's own rounding carries
/// exactly the ties and nothing below them across the next integer.
#[inline]
pub(crate) fn to_fixed(v: f64) -> i128 {
    let y = v * FIX_SCALE;
    if y.abs() < I64_FIXED_LIMIT {
        // SAFETY: |y + ½| < 9e18 + 1 < 2^63, finite (NaN fails the test
        // above): in i64's range, where the saturating `as` checks nothing.
        unsafe { (y + HALF_BELOW.copysign(y)).to_int_unchecked::<i64>() as i128 }
    } else {
        to_fixed_wide(y)
    }
}

/// [`to_fixed`] of `2 P` values where every one fits an i64 (the path of
/// every sample), None otherwise: on x86-64 the scaling, range test and
/// rounding offset take two lanes an SSE2 operation (the same IEEE
/// operations, so the same integers) and one branch for all.
#[inline(always)]
fn to_fixed_i64_pairs<const P: usize>(v: [[f64; 2]; P]) -> Option<[[i64; 2]; P]> {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of x86-64; the intrinsics read registers.
        unsafe {
            let sign = _mm_set1_pd(-0.0);
            let scale = _mm_set1_pd(FIX_SCALE);
            let limit = _mm_set1_pd(I64_FIXED_LIMIT);
            let y = v.map(|v| _mm_mul_pd(_mm_set_pd(v[1], v[0]), scale));
            // |y| < limit, false for NaN.
            let all = y
                .iter()
                .fold(_mm_castsi128_pd(_mm_set1_epi32(-1)), |all, &y| {
                    _mm_and_pd(all, _mm_cmplt_pd(_mm_andnot_pd(sign, y), limit))
                });
            if _mm_movemask_pd(all) != 0b11 {
                return None;
            }
            let half = _mm_set1_pd(HALF_BELOW);
            Some(y.map(|y| {
                let r = _mm_add_pd(y, _mm_or_pd(_mm_and_pd(sign, y), half));
                [_mm_cvttsd_si64(r), _mm_cvttsd_si64(_mm_unpackhi_pd(r, r))]
            }))
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let mut q = [[0i64; 2]; P];
        for (q, v) in q.iter_mut().flatten().zip(v.iter().flatten()) {
            let y = v * FIX_SCALE;
            if !(y.abs() < I64_FIXED_LIMIT) {
                return None;
            }
            // SAFETY: as in `to_fixed`.
            *q = unsafe { (y + HALF_BELOW.copysign(y)).to_int_unchecked::<i64>() };
        }
        Some(q)
    }
}

/// [`to_fixed`] beyond an i64 (saturating, NaN to 0), out of the hot path.
#[cold]
#[inline(never)]
fn to_fixed_wide(y: f64) -> i128 {
    y.round() as i128
}

/// The largest double below ½.
const HALF_BELOW: f64 = 0.5 - 1.0 / (1u64 << 54) as f64;

#[inline]
pub(crate) fn from_fixed(v: i128) -> f64 {
    v as f64 / FIX_SCALE
}

/// `a.saturating_add(b)` for `b ≥ 0` (a sum of squares' term), where
/// only the positive overflow can happen: one overflow branch instead of
/// the signed saturation's selects.
#[inline]
fn add_nonnegative(a: i128, b: i128) -> i128 {
    debug_assert!(b >= 0);
    a.checked_add(b).unwrap_or(i128::MAX)
}

/// The statistics of one pixel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelStats {
    /// Σ w L per channel (fixed point).
    pub sum: [i128; 3],
    /// Σ (w L)² per channel (fixed point).
    pub sum_sq: [i128; 3],
    /// Σ w (fixed point).
    pub weight: i128,
    /// Number of samples.
    pub count: u64,
}

impl PixelStats {
    /// Adds one sample already in fixed point: its weighted radiance `s`,
    /// the squares `q` (≥ 0) and its weight.
    #[inline(always)]
    fn add_fixed(&mut self, s: [i64; 3], q: [i64; 3], weight: i128) {
        for c in 0..3 {
            self.sum[c] += s[c] as i128;
            self.sum_sq[c] = add_nonnegative(self.sum_sq[c], q[c] as i128);
        }
        self.weight += weight;
        self.count += 1;
    }

    /// Adds a sample of radiance `l` with filter weight `w`.
    #[inline]
    pub fn add(&mut self, l: Vec3, w: f32) {
        let x = [0, 1, 2].map(|c| (w * l[c]) as f64);
        let v = [
            [x[0], x[1]],
            [x[2], w as f64],
            [x[0] * x[0], x[1] * x[1]],
            [x[2] * x[2], 0.0],
        ];
        if let Some([[s0, s1], [s2, w], [q0, q1], [q2, _]]) = to_fixed_i64_pairs(v) {
            self.add_fixed([s0, s1, s2], [q0, q1, q2], w as i128);
            return;
        }
        for c in 0..3 {
            let x = (w * l[c]) as f64;
            self.sum[c] += to_fixed(x);
            self.sum_sq[c] = self.sum_sq[c].saturating_add(to_fixed(x * x));
        }
        self.weight += to_fixed(w as f64);
        self.count += 1;
    }

    /// [`PixelStats::add`] with weight 1 (a splatted sample's own
    /// statistics): the same sums, without the products by 1 and with the
    /// weight's fixed-point 1 as a constant.
    #[inline]
    pub fn add_unit_weight(&mut self, l: Vec3) {
        let x = [0, 1, 2].map(|c| l[c] as f64);
        let v = [
            [x[0], x[1]],
            [x[2], x[0] * x[0]],
            [x[1] * x[1], x[2] * x[2]],
        ];
        if let Some([[s0, s1], [s2, q0], [q1, q2]]) = to_fixed_i64_pairs(v) {
            self.add_fixed([s0, s1, s2], [q0, q1, q2], FIX_ONE);
            return;
        }
        for c in 0..3 {
            let x = l[c] as f64;
            self.sum[c] += to_fixed(x);
            self.sum_sq[c] = self.sum_sq[c].saturating_add(to_fixed(x * x));
        }
        self.weight += FIX_ONE;
        self.count += 1;
    }

    /// Adds another pixel's statistics.
    #[inline]
    pub fn merge(&mut self, o: &PixelStats) {
        for c in 0..3 {
            self.sum[c] += o.sum[c];
            self.sum_sq[c] = self.sum_sq[c].saturating_add(o.sum_sq[c]);
        }
        self.weight += o.weight;
        self.count += o.count;
    }

    /// The pixel's estimate Σ w L / Σ w (0 without samples).
    pub fn mean(&self) -> Vec3 {
        if self.weight == 0 {
            return Vec3::ZERO;
        }
        let w = from_fixed(self.weight);
        Vec3::new(
            (from_fixed(self.sum[0]) / w) as f32,
            (from_fixed(self.sum[1]) / w) as f32,
            (from_fixed(self.sum[2]) / w) as f32,
        )
    }

    /// Estimated variance of [`PixelStats::mean`]: the sample variance of
    /// w L divided by n, over the squared mean weight.
    pub fn variance_of_mean(&self) -> Vec3 {
        let n = self.count as f64;
        if self.count < 2 || self.weight == 0 {
            return Vec3::ZERO;
        }
        let mean_w = from_fixed(self.weight) / n;
        let mut v = Vec3::ZERO;
        for c in 0..3 {
            let m = from_fixed(self.sum[c]) / n;
            let var = ((from_fixed(self.sum_sq[c]) / n - m * m) * n / (n - 1.0)).max(0.0);
            v[c] = (var / n / (mean_w * mean_w)) as f32;
        }
        v
    }
}

/// A width × height grid of [`PixelStats`], row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Pixel statistics of each pixel's own samples.
    pub pixels: Vec<PixelStats>,
    /// Splatted sums, for films reconstructed by splatting
    /// ([`splat`]); the image is then made of these.
    pub splat: Option<Vec<SplatStats>>,
}

impl Film {
    /// An empty film.
    pub fn new(width: usize, height: usize) -> Film {
        Film {
            width,
            height,
            pixels: vec![PixelStats::default(); width * height],
            splat: None,
        }
    }

    /// An empty film reconstructed by splatting.
    pub fn new_splatted(width: usize, height: usize) -> Film {
        Film {
            splat: Some(vec![SplatStats::default(); width * height]),
            ..Film::new(width, height)
        }
    }

    /// The estimate of pixel index `i` (row-major).
    #[inline]
    fn mean_at(&self, i: usize) -> Vec3 {
        match &self.splat {
            Some(s) => s[i].mean(),
            None => self.pixels[i].mean(),
        }
    }

    /// Adds a sample to pixel (x, y).
    #[inline]
    pub fn add_sample(&mut self, x: usize, y: usize, l: Vec3, w: f32) {
        self.pixels[y * self.width + x].add(l, w);
    }

    /// The estimate of pixel (x, y).
    pub fn pixel_mean(&self, x: usize, y: usize) -> Vec3 {
        self.mean_at(y * self.width + x)
    }

    /// The `w × h` window at `(x0, y0)` of this film (statistics and
    /// splats); it must lie inside the film.
    pub fn crop(&self, x0: usize, y0: usize, w: usize, h: usize) -> Film {
        assert!(
            x0 + w <= self.width && y0 + h <= self.height,
            "crop outside the film"
        );
        let window = |i: usize| (y0 + i / w) * self.width + x0 + i % w;
        Film {
            width: w,
            height: h,
            pixels: (0..w * h).map(|i| self.pixels[window(i)]).collect(),
            splat: self
                .splat
                .as_ref()
                .map(|s| (0..w * h).map(|i| s[window(i)]).collect()),
        }
    }

    /// Adds another film of the same size (samples of other ranges).
    pub fn merge(&mut self, other: &Film) -> Result<()> {
        if (self.width, self.height) != (other.width, other.height) {
            return Err(Error::Usage(format!(
                "cannot merge a {}x{} film into a {}x{} one",
                other.width, other.height, self.width, self.height
            )));
        }
        match (&mut self.splat, &other.splat) {
            (Some(a), Some(b)) => a.iter_mut().zip(b).for_each(|(a, b)| a.merge(b)),
            (None, None) => {}
            _ => {
                return Err(Error::Usage(
                    "cannot merge a splatted film with a filter-importance-sampled one".into(),
                ))
            }
        }
        for (a, b) in self.pixels.iter_mut().zip(&other.pixels) {
            a.merge(b);
        }
        Ok(())
    }

    /// The image of pixel estimates.
    pub fn image(&self) -> RgbImage {
        RgbImage {
            width: self.width,
            height: self.height,
            pixels: (0..self.pixels.len())
                .map(|i| self.mean_at(i).to_array())
                .collect(),
        }
    }

    /// Per-pixel sample counts: (fewest, most).
    pub fn sample_count_range(&self) -> (u64, u64) {
        self.pixels.iter().fold((u64::MAX, 0), |(lo, hi), p| {
            (lo.min(p.count), hi.max(p.count))
        })
    }

    /// The image as EXR channels: R, G, B, plus `variance.R/G/B` (variance
    /// of each pixel's mean) and `spp` when asked for.
    pub fn channels(&self, variance: bool, spp: bool) -> ChannelImage {
        let img = self.image();
        let mut channels = Vec::new();
        for (c, name) in ["R", "G", "B"].iter().enumerate() {
            channels.push((
                name.to_string(),
                ChannelData::F32(img.pixels.iter().map(|p| p[c]).collect()),
            ));
        }
        if variance {
            let vars: Vec<Vec3> = self.pixels.iter().map(|p| p.variance_of_mean()).collect();
            for (c, name) in ["variance.R", "variance.G", "variance.B"]
                .iter()
                .enumerate()
            {
                channels.push((
                    name.to_string(),
                    ChannelData::F32(vars.iter().map(|v| v[c]).collect()),
                ));
            }
        }
        if spp {
            channels.push((
                "spp".to_string(),
                ChannelData::F32(self.pixels.iter().map(|p| p.count as f32).collect()),
            ));
        }
        ChannelImage {
            width: self.width,
            height: self.height,
            channels,
        }
    }

    /// The raw accumulation as EXR channels: the preview R, G, B and every
    /// 128-bit sum split into four 32-bit words (`sum.R.0` … `sum.R.3`,
    /// least significant first), so that [`Film::from_raw`] restores the
    /// film bit for bit.
    pub fn to_raw(&self) -> ChannelImage {
        let mut img = self.channels(false, false);
        let mut push_wide = |name: &str, get: &dyn Fn(&PixelStats) -> u128, words: usize| {
            for w in 0..words {
                let data = self
                    .pixels
                    .iter()
                    .map(|p| (get(p) >> (32 * w)) as u32)
                    .collect();
                img.channels
                    .push((format!("{name}.{w}"), ChannelData::U32(data)));
            }
        };
        for (c, ch) in ["R", "G", "B"].iter().enumerate() {
            push_wide(&format!("sum.{ch}"), &|p| p.sum[c] as u128, 4);
            push_wide(&format!("sumsq.{ch}"), &|p| p.sum_sq[c] as u128, 4);
        }
        push_wide("weight", &|p| p.weight as u128, 4);
        push_wide("count", &|p| p.count as u128, 2);
        if let Some(splat) = &self.splat {
            let mut push_splat = |name: String, get: &dyn Fn(&SplatStats) -> i128| {
                for w in 0..4 {
                    let data = splat.iter().map(|p| (get(p) as u128 >> (32 * w)) as u32);
                    img.channels
                        .push((format!("{name}.{w}"), ChannelData::U32(data.collect())));
                }
            };
            for (c, ch) in ["R", "G", "B"].iter().enumerate() {
                push_splat(format!("splat.sum.{ch}"), &|p| p.sum[c]);
            }
            push_splat("splat.weight".into(), &|p| p.weight);
        }
        img
    }

    /// Restores a film written by [`Film::to_raw`]; `path` names the file
    /// in errors.
    pub fn from_raw(img: &ChannelImage, path: &Path) -> Result<Film> {
        let get = |name: &str| -> Result<&Vec<u32>> {
            img.channels
                .iter()
                .find(|(n, _)| n == name)
                .and_then(|(_, d)| match d {
                    ChannelData::U32(v) => Some(v),
                    ChannelData::F32(_) => None,
                })
                .ok_or_else(|| {
                    Error::input(
                        Location::file(path),
                        format!("not a raw accumulation file (no uint channel '{name}'); render with --raw to write one"),
                    )
                })
        };
        let wide = |name: &str, words: usize| -> Result<Vec<u128>> {
            let mut out = vec![0u128; img.width * img.height];
            for w in 0..words {
                for (o, &v) in out.iter_mut().zip(get(&format!("{name}.{w}"))?) {
                    *o |= (v as u128) << (32 * w);
                }
            }
            Ok(out)
        };
        let mut film = Film::new(img.width, img.height);
        for (c, ch) in ["R", "G", "B"].iter().enumerate() {
            for (p, v) in film.pixels.iter_mut().zip(wide(&format!("sum.{ch}"), 4)?) {
                p.sum[c] = v as i128;
            }
            for (p, v) in film.pixels.iter_mut().zip(wide(&format!("sumsq.{ch}"), 4)?) {
                p.sum_sq[c] = v as i128;
            }
        }
        for (p, v) in film.pixels.iter_mut().zip(wide("weight", 4)?) {
            p.weight = v as i128;
        }
        for (p, v) in film.pixels.iter_mut().zip(wide("count", 2)?) {
            p.count = v as u64;
        }
        let splatted = img.channels.iter().any(|(n, _)| n == "splat.weight.0");
        if splatted {
            let mut splat = vec![SplatStats::default(); img.width * img.height];
            for (c, ch) in ["R", "G", "B"].iter().enumerate() {
                for (p, v) in splat.iter_mut().zip(wide(&format!("splat.sum.{ch}"), 4)?) {
                    p.sum[c] = v as i128;
                }
            }
            for (p, v) in splat.iter_mut().zip(wide("splat.weight", 4)?) {
                p.weight = v as i128;
            }
            film.splat = Some(splat);
        }
        Ok(film)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference rule `to_fixed` must reproduce bit for bit.
    fn reference(v: f64) -> i128 {
        (v * FIX_SCALE).round() as i128
    }

    #[test]
    fn to_fixed_rounds_half_away_from_zero_like_round() {
        let mut ys = vec![
            0.0f64, -0.0, 0.5, -0.5, 1.5, -1.5, 2.5, 1e-300, 9.0e18, 8.99e18,
        ];
        // Integers, ties and their neighbours at every magnitude.
        for e in 0..63 {
            let k = (1u64 << e) as f64;
            for y in [k, k + 0.5, k - 0.5, k + 1.0, k + 1.5] {
                for z in [y, y.next_up(), y.next_down()] {
                    ys.extend([z, -z]);
                }
            }
        }
        let mut rng = crate::sampling::pcg32::Pcg32::new(7, 3);
        for _ in 0..200_000 {
            // f32 radiance, its f64 square, and raw doubles of any exponent.
            let x = f32::from_bits(rng.next_u32() & 0x7fff_ffff);
            if x.is_finite() {
                let x = x as f64 * if rng.next_f32() < 0.5 { -1.0 } else { 1.0 };
                ys.extend([x * FIX_SCALE, x * x * FIX_SCALE]);
            }
            let k = (rng.next_u32() as u64) << (rng.next_u32() % 31);
            ys.push(k as f64 + 0.5 * (rng.next_u32() % 3) as f64);
        }
        let vs: Vec<f64> = ys.iter().map(|y| y / FIX_SCALE).collect();
        for &v in &vs {
            assert_eq!(to_fixed(v), reference(v), "v = {v:e}");
        }
        // Eight at a time: the same integers where all fit an i64, None
        // where one does not.
        let (mut some, mut none) = (0, 0);
        for (k, chunk) in vs.chunks_exact(8).enumerate() {
            let mut v: [f64; 8] = chunk.try_into().unwrap();
            if k % 2 == 0 {
                // Mostly in range, as samples are.
                for x in &mut v {
                    *x = x.clamp(-1e6, 1e6);
                }
            }
            let pairs = [[v[0], v[1]], [v[2], v[3]], [v[4], v[5]], [v[6], v[7]]];
            match to_fixed_i64_pairs(pairs) {
                Some(q) => {
                    some += 1;
                    for (q, v) in q.iter().flatten().zip(v) {
                        assert_eq!(*q as i128, reference(v), "v = {v:e}");
                    }
                }
                None => {
                    none += 1;
                    assert!(v.iter().any(|&v| !((v * FIX_SCALE).abs() < 9.0e18)));
                }
            }
        }
        assert!(some > 1000 && none > 1000, "{some} {none}");
    }

    #[test]
    fn add_equals_the_per_value_rule() {
        // `add` as first written: `to_fixed` value by value.
        fn add_reference(s: &mut PixelStats, l: Vec3, w: f32) {
            for c in 0..3 {
                let x = (w * l[c]) as f64;
                s.sum[c] += to_fixed(x);
                s.sum_sq[c] = s.sum_sq[c].saturating_add(to_fixed(x * x));
            }
            s.weight += to_fixed(w as f64);
            s.count += 1;
        }
        let mut rng = crate::sampling::pcg32::Pcg32::new(8, 1);
        let (mut a, mut b) = (PixelStats::default(), PixelStats::default());
        for k in 0..20_000 {
            let mut c = || match rng.next_u32() % 4 {
                // Any finite f32, mostly radiance-sized.
                0 => f32::from_bits(rng.next_u32() % 0x7f80_0000),
                _ => 10.0 * rng.next_f32(),
            };
            let l = Vec3::new(c(), c(), if k % 7 == 0 { 0.0 } else { c() });
            let w = [1.0, -0.25, 1.7, 0.0][k % 4];
            a.add(l, w);
            add_reference(&mut b, l, w);
            assert_eq!(a, b, "sample {k}: {l} {w}");
        }
    }

    #[test]
    fn unit_weight_add_equals_add_with_weight_one() {
        assert_eq!(to_fixed(1.0), FIX_ONE);
        let mut rng = crate::sampling::pcg32::Pcg32::new(5, 9);
        let (mut a, mut b) = (PixelStats::default(), PixelStats::default());
        for k in 0..10_000 {
            let mut c = || f32::from_bits(rng.next_u32() % 0x7f80_0000);
            let l = Vec3::new(c(), c(), if k % 7 == 0 { 0.0 } else { c() });
            a.add(l, 1.0);
            b.add_unit_weight(l);
            assert_eq!(a, b, "sample {k}: {l}");
        }
    }
}
