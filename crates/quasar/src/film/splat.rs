//! Splatting reconstruction: each sample is added to every pixel whose
//! filter support covers it, weighted by the filter, and a pixel's value is
//! Σ f L / Σ f (Mitsuba 3's `ImageBlock::put`; pbrt-v3's film).
//!
//! At equal samples per pixel this has lower per-pixel variance than filter
//! importance sampling, because every pixel averages the samples of its
//! whole footprint: on the Cornell box with Mitsuba's default gaussian
//! (stddev 0.5, radius 2) the per-pixel relative variance at 16 spp is 3.5×
//! lower (0.0050 against 0.0172), while with a box filter the two are the
//! same (0.0167 against 0.0166). The price is correlated neighbouring
//! pixels and a ratio estimator (consistent, biased by O(1/n)). The own
//! statistics of each pixel (its samples' sum of squares and count) are
//! still kept for the variance layer and the sample counts.
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::film::{splat::{SplatKernel, SplatTile}, Filter};
//! let k = SplatKernel::new(&Filter::parse("tent").unwrap());
//! // A 1×1 tile at (4, 4) with its margin of one pixel for the tent.
//! let mut tile = SplatTile::new((4, 4), (1, 1), &k, (16, 16));
//! tile.splat(&k, Vec2::new(4.5, 4.5), Vec3::ONE);
//! tile.flush();
//! // The pixel's own centre gets weight 1, its neighbours 0.
//! assert_eq!(tile.at(4, 4).unwrap().mean(), Vec3::ONE);
//! assert_eq!(tile.at(5, 4).unwrap().weight, 0);
//! ```

use super::{to_fixed, Filter};
use glam::{DVec4, Vec2, Vec3, Vec4};

/// The splatted sums of one pixel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SplatStats {
    /// Σ f L per channel (fixed point, as [`super::PixelStats`]).
    pub sum: [i128; 3],
    /// Σ f (fixed point).
    pub weight: i128,
}

impl SplatStats {
    /// Adds radiance `l` with filter weight `w`.
    #[inline]
    pub fn add(&mut self, l: Vec3, w: f32) {
        for c in 0..3 {
            self.sum[c] += to_fixed((w * l[c]) as f64);
        }
        self.weight += to_fixed(w as f64);
    }

    /// Adds another pixel's sums.
    #[inline]
    pub fn merge(&mut self, o: &SplatStats) {
        for c in 0..3 {
            self.sum[c] += o.sum[c];
        }
        self.weight += o.weight;
    }

    /// Σ f L / Σ f (0 where no sample reached the pixel).
    pub fn mean(&self) -> Vec3 {
        if self.weight == 0 {
            return Vec3::ZERO;
        }
        let w = super::from_fixed(self.weight);
        Vec3::new(
            (super::from_fixed(self.sum[0]) / w) as f32,
            (super::from_fixed(self.sum[1]) / w) as f32,
            (super::from_fixed(self.sum[2]) / w) as f32,
        )
    }
}

/// Pixels beyond a sample's own pixel that its splat can reach, on each
/// side: a sample in [x, x+1) reaches the pixel q when |q + ½ − x| < r.
pub fn margin(filter: &Filter) -> u32 {
    margin_of_radius(filter.radius())
}

pub(crate) fn margin_of_radius(radius: f32) -> u32 {
    (radius - 0.5).ceil().max(0.0) as u32
}

/// Steps of [`SplatKernel`]'s table over [0, radius]: Mitsuba 3's
/// `MI_FILTER_RESOLUTION`.
pub const MITSUBA_FILTER_RESOLUTION: usize = 31;

/// The 1D filter as Mitsuba 3 splats it on the CPU
/// (`ReconstructionFilter::eval_discretized` in `ImageBlock::put`): a
/// staircase of [`MITSUBA_FILTER_RESOLUTION`] steps over [0, r], each the
/// filter's value at its lower end, and 0 from r on. For the default
/// gaussian (stddev ½, r = 2) a step is 0.065 pixels, and a neighbour's
/// weight is up to a quarter above the exact filter's, so an exact kernel
/// renders a visibly different image at sharp, bright edges: next to the
/// Cornell box's light it was 4 % darker than Mitsuba's reference (5.5
/// standard errors over a 16 × 16 block), and matches it with the
/// staircase. Checked against Mitsuba 3.9.1's `eval_discretized` for the
/// gaussian, tent, Mitchell, Lanczos and Catmull–Rom filters. The box is
/// evaluated exactly.
#[derive(Clone, Debug)]
pub struct SplatKernel {
    radius: f32,
    is_box: bool,
    table: Vec<f32>,
}

impl SplatKernel {
    /// Tabulates `filter`.
    pub fn new(filter: &Filter) -> SplatKernel {
        let radius = filter.radius();
        let n = MITSUBA_FILTER_RESOLUTION;
        let table = (0..n)
            .map(|i| filter.eval_1d(radius * i as f32 / n as f32))
            .chain([0.0])
            .collect();
        SplatKernel {
            radius,
            is_box: matches!(filter, Filter::Box { .. }),
            table,
        }
    }

    /// The filter's support half width.
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// The 1D filter at offset x.
    #[inline]
    pub fn eval_1d(&self, x: f32) -> f32 {
        let a = x.abs();
        if self.is_box {
            return (a <= self.radius) as u8 as f32;
        }
        if a >= self.radius {
            return 0.0;
        }
        // Mitsuba's index: ⌊|x| · n / r⌋, at most n (the 0 entry). The u32
        // conversion is cheaper than usize's.
        let n = MITSUBA_FILTER_RESOLUTION;
        let i = ((a * (n as f32 / self.radius)) as u32 as usize).min(n);
        self.table[i]
    }
}

/// `x.floor() as i64` for finite x, without the library call `floor` is
/// on x86-64 without SSE4.1: truncation, then one step down where it
/// rounded up (exact: a non-integer f32 is below 2^23, where i64 → f32 is
/// exact).
#[inline]
fn floor_i64(x: f32) -> i64 {
    let i = x as i64;
    i - ((i as f32) > x) as i64
}

/// `x.ceil() as i64` for finite x (as [`floor_i64`]).
#[inline]
fn ceil_i64(x: f32) -> i64 {
    let i = x as i64;
    i + ((i as f32) < x) as i64
}

/// The longest footprint on one axis (radius ≤ 16).
pub(crate) const MAX_FOOTPRINT: usize = 34;

/// The splats of one tile's samples: the tile and a margin around it, in
/// full-film pixel coordinates, clipped to the film.
#[derive(Clone, Debug)]
pub struct SplatTile {
    x0: i64,
    y0: i64,
    w: usize,
    h: usize,
    film: (u32, u32),
    cells: Vec<SplatStats>,
    /// This sample index's splats in f64 (R, G, B, weight), added to
    /// `cells` in fixed point by [`SplatTile::flush`].
    pending: Vec<DVec4>,
}

impl SplatTile {
    /// The buffer for a tile at `origin` of `size` pixels (full-film
    /// coordinates) on a film of `film` pixels.
    pub fn new(
        origin: (u32, u32),
        size: (u32, u32),
        kernel: &SplatKernel,
        film: (u32, u32),
    ) -> Self {
        let m = margin_of_radius(kernel.radius) as i64;
        let (w, h) = (
            size.0 as usize + 2 * m as usize,
            size.1 as usize + 2 * m as usize,
        );
        SplatTile {
            x0: origin.0 as i64 - m,
            y0: origin.1 as i64 - m,
            w,
            h,
            film,
            cells: vec![SplatStats::default(); w * h],
            pending: vec![DVec4::ZERO; w * h],
        }
    }

    /// Adds the pending splats to the fixed-point sums. Called after each
    /// sample index of the tile: the f64 sums then hold one index's
    /// samples of the tile's pixels in a fixed order, so the result does
    /// not depend on how the sample range is split (one fixed-point
    /// conversion per cell and index instead of per splat).
    pub fn flush(&mut self) {
        for (c, p) in self.cells.iter_mut().zip(self.pending.iter_mut()) {
            if *p != DVec4::ZERO {
                for (sum, v) in c.sum.iter_mut().zip([p.x, p.y, p.z]) {
                    *sum += to_fixed(v);
                }
                c.weight += to_fixed(p.w);
            }
            *p = DVec4::ZERO;
        }
    }

    /// Splats radiance `l` at film position `pos` (in pixels) into every
    /// pixel of the film within the filter's support.
    #[inline]
    pub fn splat(&mut self, kernel: &SplatKernel, pos: Vec2, l: Vec3) {
        let r = kernel.radius;
        let axis = |p: f32, n: u32, lo_buf: i64, len: usize, w: &mut [f32; MAX_FOOTPRINT]| {
            // Pixels q with p − r − ½ < q < p + r − ½, on the film and in the buffer.
            let lo = (floor_i64(p - r - 0.5) + 1).max(0).max(lo_buf);
            let hi = (ceil_i64(p + r - 0.5) - 1)
                .min(n as i64 - 1)
                .min(lo_buf + len as i64 - 1);
            let count = (hi - lo + 1).clamp(0, MAX_FOOTPRINT as i64) as usize;
            for (k, wk) in w.iter_mut().enumerate().take(count) {
                *wk = kernel.eval_1d((lo + k as i64) as f32 + 0.5 - p);
            }
            (lo, count)
        };
        let mut wx = [0f32; MAX_FOOTPRINT];
        let mut wy = [0f32; MAX_FOOTPRINT];
        let (qx, nx) = axis(pos.x, self.film.0, self.x0, self.w, &mut wx);
        let (qy, ny) = axis(pos.y, self.film.1, self.y0, self.h, &mut wy);
        // (f L, f) per cell: the f32 products, widened and added in f64.
        let l1 = Vec4::new(l.x, l.y, l.z, 1.0);
        for (j, &fy) in wy.iter().enumerate().take(ny) {
            if fy == 0.0 {
                continue;
            }
            let row = (qy + j as i64 - self.y0) as usize * self.w;
            let start = row + (qx - self.x0) as usize;
            for (p, &fx) in self.pending[start..start + nx].iter_mut().zip(&wx) {
                *p += (l1 * (fx * fy)).as_dvec4();
            }
        }
    }

    /// The sums of full-film pixel (x, y), if it lies in the buffer
    /// (after [`SplatTile::flush`]).
    pub fn at(&self, x: u32, y: u32) -> Option<&SplatStats> {
        let (dx, dy) = (x as i64 - self.x0, y as i64 - self.y0);
        (dx >= 0 && dy >= 0 && (dx as usize) < self.w && (dy as usize) < self.h)
            .then(|| &self.cells[dy as usize * self.w + dx as usize])
    }

    /// Every cell with its full-film pixel coordinates.
    pub fn cells(&self) -> impl Iterator<Item = ((i64, i64), &SplatStats)> {
        self.cells.iter().enumerate().map(|(i, c)| {
            (
                (self.x0 + (i % self.w) as i64, self.y0 + (i / self.w) as i64),
                c,
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_floor_and_ceil_match_the_library() {
        let mut xs = vec![0.0f32, -0.0, 0.5, -0.5, 1.0, -1.0, 2.5, -2.5, 1e-30, -1e-30];
        xs.extend([8388607.5, -8388607.5, 8388608.0, 16777217.0, 1e12, -1e12]);
        let mut rng = crate::sampling::pcg32::Pcg32::new(1, 2);
        for _ in 0..100_000 {
            xs.push((rng.next_f32() - 0.5) * 5000.0);
        }
        for k in -2000..2000 {
            let x = k as f32 / 8.0;
            xs.extend([
                x,
                f32::from_bits(x.to_bits() + 1),
                f32::from_bits(x.to_bits().max(1) - 1),
            ]);
        }
        for x in xs {
            assert_eq!(floor_i64(x), x.floor() as i64, "floor {x}");
            assert_eq!(ceil_i64(x), x.ceil() as i64, "ceil {x}");
        }
    }
    #[test]
    fn kernel_is_mitsubas_discretized_filter() {
        // Mitsuba 3.9.1 scalar_rgb: mitsuba.load_dict({'type': NAME})
        // .eval_discretized(x) at these x.
        let xs = [0.0f32, 0.2, 0.5, 0.77, 1.0, 1.3, 1.9, 2.5];
        let want: [(&str, [f32; 8]); 4] = [
            (
                "gaussian",
                [
                    0.9992471,
                    0.9273499,
                    0.6649566,
                    0.3648362,
                    0.1532613,
                    0.03545692,
                    0.0005745846,
                    0.0,
                ],
            ),
            (
                "tent",
                [1.0, 0.8064516, 0.516129, 0.2580645, 0.0, 0.0, 0.0, 0.0],
            ),
            (
                "mitchell",
                [
                    0.888889,
                    0.822426,
                    0.5884403,
                    0.2985988,
                    0.07320635,
                    -0.02888266,
                    -0.004714137,
                    0.0,
                ],
            ),
            (
                "lanczos",
                [
                    1.0, 0.933089, 0.6292405, 0.3661519, 0.02786585, -0.1347533, -0.0409162,
                    0.02871919,
                ],
            ),
        ];
        for (name, values) in want {
            let k = SplatKernel::new(&Filter::parse(name).unwrap());
            for (&x, &v) in xs.iter().zip(&values) {
                for x in [x, -x] {
                    let got = k.eval_1d(x);
                    assert!(
                        (got - v).abs() <= 2e-6,
                        "{name} at {x}: {got} vs Mitsuba's {v}"
                    );
                }
            }
        }
    }
}
