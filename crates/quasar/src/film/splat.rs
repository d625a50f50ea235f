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

// The table's n + 1 entries are a power of two, so that masking an index
// that is at most n by n leaves it unchanged (and drops the bounds check).
const _: () = assert!((MITSUBA_FILTER_RESOLUTION + 1).is_power_of_two());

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
    /// [`margin_of_radius`] of the radius.
    margin: u32,
    is_box: bool,
    /// `n / r`, n = [`MITSUBA_FILTER_RESOLUTION`]: the step index is
    /// ⌊|x| · n / r⌋, with the f32 quotient as Mitsuba computes it.
    scale: f32,
    /// The n steps and the 0 from r on.
    table: [f32; MITSUBA_FILTER_RESOLUTION + 1],
}

impl SplatKernel {
    /// Tabulates `filter`.
    pub fn new(filter: &Filter) -> SplatKernel {
        let radius = filter.radius();
        let n = MITSUBA_FILTER_RESOLUTION;
        let mut table = [0.0; MITSUBA_FILTER_RESOLUTION + 1];
        for (i, t) in table.iter_mut().take(n).enumerate() {
            *t = filter.eval_1d(radius * i as f32 / n as f32);
        }
        SplatKernel {
            radius,
            margin: margin_of_radius(radius),
            is_box: matches!(filter, Filter::Box { .. }),
            scale: n as f32 / radius,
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
        if !(a < self.radius) {
            // Outside the support (or NaN).
            return 0.0;
        }
        // Mitsuba's index: ⌊|x| · n / r⌋, at most n (the 0 entry).
        // SAFETY: 0 ≤ a < r, so a · n / r < n + 1 is finite and in u32's
        // range.
        let i = unsafe { (a * self.scale).to_int_unchecked::<u32>() as usize };
        self.table[i.min(MITSUBA_FILTER_RESOLUTION)]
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

/// The pixels of one axis that a sample at `p` reaches (p − r − ½ < q <
/// p + r − ½, on a film of `n` pixels and in the buffer's `len` pixels
/// from `lo_buf`): the first one and how many, with their filter weights
/// in `w`.
#[inline(always)]
fn footprint<const N: usize>(
    kernel: &SplatKernel,
    p: f32,
    n: u32,
    lo_buf: i64,
    len: usize,
    w: &mut [f32; N],
) -> (i64, usize) {
    let r = kernel.radius;
    let lo = (floor_i64(p - r - 0.5) + 1).max(0).max(lo_buf);
    let hi = (ceil_i64(p + r - 0.5) - 1)
        .min(n as i64 - 1)
        .min(lo_buf + len as i64 - 1);
    let count = (hi - lo + 1).clamp(0, N as i64) as usize;
    // Four at a time where (lo + k) as f32 = lo as f32 + k (exact below 2^24).
    #[cfg(target_arch = "x86_64")]
    if N.is_multiple_of(4) && (0..1 << 23).contains(&lo) {
        let mut c = 0;
        while c < count {
            w[c..c + 4].copy_from_slice(&eval_4(kernel, (lo + c as i64) as f32, p));
            c += 4;
        }
        return (lo, count);
    }
    for (k, wk) in w.iter_mut().enumerate().take(count) {
        *wk = kernel.eval_1d((lo + k as i64) as f32 + 0.5 - p);
    }
    (lo, count)
}

/// [`SplatKernel::eval_1d`] at the centres of pixels `q0 + k`, k = 0‥3,
/// from a sample at `p`: lane for lane the same f32 operations (SSE2).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn eval_4(kernel: &SplatKernel, q0: f32, p: f32) -> [f32; 4] {
    use std::arch::x86_64::*;
    let mut w = [0f32; 4];
    // SAFETY: SSE2 is part of x86-64; the loads and stores are of local
    // 16-byte arrays.
    unsafe {
        let q = _mm_add_ps(_mm_set1_ps(q0), _mm_setr_ps(0.0, 1.0, 2.0, 3.0));
        let x = _mm_sub_ps(_mm_add_ps(q, _mm_set1_ps(0.5)), _mm_set1_ps(p));
        let a = _mm_andnot_ps(_mm_set1_ps(-0.0), x);
        let r = _mm_set1_ps(kernel.radius);
        let out = if kernel.is_box {
            _mm_and_ps(_mm_cmple_ps(a, r), _mm_set1_ps(1.0))
        } else {
            // Inside the support a · n / r < n + 1, whose truncation the
            // min by n leaves alone up to n; min (n for NaN) bounds the rest.
            let n = _mm_set1_ps(MITSUBA_FILTER_RESOLUTION as f32);
            let i = _mm_cvttps_epi32(_mm_min_ps(_mm_mul_ps(a, _mm_set1_ps(kernel.scale)), n));
            let mut idx = [0u32; 4];
            _mm_storeu_si128(idx.as_mut_ptr().cast(), i);
            let [w0, w1, w2, w3] = idx.map(|i| kernel.table[i as usize]);
            _mm_and_ps(_mm_cmplt_ps(a, r), _mm_setr_ps(w0, w1, w2, w3))
        };
        _mm_storeu_ps(w.as_mut_ptr(), out);
    }
    w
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
    /// The CPU has AVX ([`SplatTile::splat_8_avx`]).
    #[cfg(target_arch = "x86_64")]
    avx: bool,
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
            #[cfg(target_arch = "x86_64")]
            avx: std::arch::is_x86_feature_detected!("avx"),
        }
    }

    /// Adds the pending splats to the fixed-point sums. Called after each
    /// sample index of the tile: the f64 sums then hold one index's
    /// samples of the tile's pixels in a fixed order, so the result does
    /// not depend on how the sample range is split (one fixed-point
    /// conversion per cell and index instead of per splat).
    pub fn flush(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if self.avx {
            // SAFETY: the CPU has AVX (checked in `new`).
            unsafe { self.flush_avx() };
            return;
        }
        self.flush_scalar();
    }

    /// [`SplatTile::flush`] without SIMD.
    fn flush_scalar(&mut self) {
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

    /// [`SplatTile::flush`] with a cell's four sums in one 256-bit
    /// register: the zero test, the scaling and `to_fixed`'s rounding
    /// offset are one operation each, the same IEEE operations; only the
    /// conversions to i64 are per lane (AVX has none for f64 lanes). A cell
    /// with a sum beyond an i64 takes `to_fixed` lane by lane.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn flush_avx(&mut self) {
        use super::{FIX_SCALE, HALF_BELOW, I64_FIXED_LIMIT};
        use std::arch::x86_64::*;
        let zero = _mm256_setzero_pd();
        let sign = _mm256_set1_pd(-0.0);
        for (c, p) in self.cells.iter_mut().zip(self.pending.iter_mut()) {
            // SAFETY: `DVec4` is `repr(C)`, four f64.
            let v = unsafe { _mm256_loadu_pd((p as *const DVec4).cast()) };
            // `!=` as `DVec4`'s: a lane unequal to 0 (or NaN).
            if _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_NEQ_UQ>(v, zero)) != 0 {
                let y = _mm256_mul_pd(v, _mm256_set1_pd(FIX_SCALE));
                let small = _mm256_cmp_pd::<_CMP_LT_OQ>(
                    _mm256_andnot_pd(sign, y),
                    _mm256_set1_pd(I64_FIXED_LIMIT),
                );
                if _mm256_movemask_pd(small) == 0b1111 {
                    let half = _mm256_or_pd(_mm256_and_pd(sign, y), _mm256_set1_pd(HALF_BELOW));
                    let r = _mm256_add_pd(y, half);
                    let (lo, hi) = (_mm256_castpd256_pd128(r), _mm256_extractf128_pd::<1>(r));
                    // Each lane is finite and below 2^63 in magnitude
                    // (checked above), as in `to_fixed`.
                    let q = [
                        _mm_cvttsd_si64(lo),
                        _mm_cvttsd_si64(_mm_unpackhi_pd(lo, lo)),
                        _mm_cvttsd_si64(hi),
                        _mm_cvttsd_si64(_mm_unpackhi_pd(hi, hi)),
                    ];
                    for (sum, q) in c.sum.iter_mut().zip(q) {
                        *sum += q as i128;
                    }
                    c.weight += q[3] as i128;
                } else {
                    for (sum, v) in c.sum.iter_mut().zip([p.x, p.y, p.z]) {
                        *sum += to_fixed(v);
                    }
                    c.weight += to_fixed(p.w);
                }
            }
            *p = DVec4::ZERO;
        }
    }

    /// Splats radiance `l` at film position `pos` (in pixels) into every
    /// pixel of the film within the filter's support.
    #[inline]
    pub fn splat(&mut self, kernel: &SplatKernel, pos: Vec2, l: Vec3) {
        // A sample of pixel p reaches p ± margin, at most 2m + 1 pixels on
        // an axis: 8-wide weights (no memset of the 34-wide ones) up to m = 3.
        if kernel.margin <= 3 {
            #[cfg(target_arch = "x86_64")]
            if self.avx {
                // SAFETY: the CPU has AVX (checked in `new`).
                unsafe { self.splat_8_avx(kernel, pos, l) };
                return;
            }
            self.splat_n::<8>(kernel, pos, l);
        } else {
            self.splat_n::<MAX_FOOTPRINT>(kernel, pos, l);
        }
    }

    /// `splat_n::<8>` compiled for AVX: each cell's widening and f64
    /// additions are one 256-bit operation each (the same IEEE
    /// operations, so the same sums).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn splat_8_avx(&mut self, kernel: &SplatKernel, pos: Vec2, l: Vec3) {
        use std::arch::x86_64::*;
        // SAFETY: this function has AVX.
        let Some((start, fx, wy)) = (unsafe { self.footprint_4x4_avx(kernel, pos) }) else {
            self.splat_n::<8>(kernel, pos, l);
            return;
        };
        // (f L, f), f = fx[i] · wy[j], added to the 4 × 4 cells from
        // `start` (row j at `start + j w`): per cell the f32 products of
        // `splat_n`'s loop, one 128-bit multiply, widened by one conversion
        // and added by one 256-bit f64 addition (glam's `DVec4` is four
        // scalars), so the same IEEE operations and sums. Written here, not
        // in a function of its own: a `target_feature` function is not
        // inlined for sure, and the call cost a tenth of the splat.
        let w = self.w;
        // One bounds check for the 16 cells.
        let cells = &mut self.pending[start..start + 3 * w + 4];
        let base = cells.as_mut_ptr().cast::<f64>();
        let l1 = _mm_setr_ps(l.x, l.y, l.z, 1.0);
        for (j, &fy) in wy.iter().enumerate() {
            if fy == 0.0 {
                continue;
            }
            let f = _mm_mul_ps(fx, _mm_set1_ps(fy));
            // SAFETY: cells j w .. j w + 4 of `cells` (j ≤ 3); `DVec4` is
            // `repr(C)`, four f64.
            unsafe {
                let row = base.add(4 * j * w);
                // A macro, not a closure: the intrinsics need this
                // function's target feature.
                macro_rules! add {
                    ($k:expr, $lane:expr) => {
                        let v = _mm256_cvtps_pd(_mm_mul_ps(l1, _mm_shuffle_ps::<$lane>(f, f)));
                        let p = row.add(4 * $k);
                        _mm256_storeu_pd(p, _mm256_add_pd(_mm256_loadu_pd(p), v));
                    };
                }
                add!(0, 0x00);
                add!(1, 0x55);
                add!(2, 0xaa);
                add!(3, 0xff);
            }
        }
    }

    /// The footprint of a sample at `pos` when it is 4 × 4 pixels inside
    /// the buffer and the film (the gaussian of radius 2 away from the
    /// edges): the first cell and the x and y weights, both axes in one
    /// go, as `footprint` computes them (`floor_i64`/`ceil_i64` in i32
    /// lanes, exact below 2^23; the same f32 operations for the weights);
    /// None for any other footprint.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    #[inline]
    unsafe fn footprint_4x4_avx(
        &self,
        kernel: &SplatKernel,
        pos: Vec2,
    ) -> Option<(usize, std::arch::x86_64::__m128, [f32; 4])> {
        use std::arch::x86_64::*;
        const LIMIT: f32 = (1 << 22) as f32;
        if !(pos.x >= 0.0 && pos.y >= 0.0 && pos.x < LIMIT && pos.y < LIMIT) {
            return None;
        }
        let r = kernel.radius;
        // [x, y] − r − ½ and [x, y] + r − ½ (p − r = p + (−r) exactly).
        let p = _mm_setr_ps(pos.x, pos.y, pos.x, pos.y);
        let e = _mm_sub_ps(_mm_add_ps(p, _mm_setr_ps(-r, -r, r, r)), _mm_set1_ps(0.5));
        let t = _mm_cvttps_epi32(e);
        let tf = _mm_cvtepi32_ps(t);
        // Masks are −1: floor = t − (tf > e), ceil = t + (tf < e).
        let floor = _mm_add_epi32(t, _mm_castps_si128(_mm_cmpgt_ps(tf, e)));
        let ceil = _mm_sub_epi32(t, _mm_castps_si128(_mm_cmplt_ps(tf, e)));
        let (lo_x, lo_y) = (
            _mm_cvtsi128_si32(floor) as i64 + 1,
            _mm_extract_epi32::<1>(floor) as i64 + 1,
        );
        let (hi_x, hi_y) = (
            _mm_extract_epi32::<2>(ceil) as i64 - 1,
            _mm_extract_epi32::<3>(ceil) as i64 - 1,
        );
        let inside = hi_x - lo_x == 3
            && hi_y - lo_y == 3
            && lo_x >= self.x0.max(0)
            && lo_y >= self.y0.max(0)
            && hi_x < (self.film.0 as i64).min(self.x0 + self.w as i64)
            && hi_y < (self.film.1 as i64).min(self.y0 + self.h as i64);
        if !inside {
            return None;
        }
        // Pixel centres q + ½ − p, x in the low lanes, y in the high.
        let q = _mm256_add_ps(
            _mm256_cvtepi32_ps(_mm256_setr_epi32(
                lo_x as i32,
                lo_x as i32,
                lo_x as i32,
                lo_x as i32,
                lo_y as i32,
                lo_y as i32,
                lo_y as i32,
                lo_y as i32,
            )),
            _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 0.0, 1.0, 2.0, 3.0),
        );
        let x = _mm256_sub_ps(
            _mm256_add_ps(q, _mm256_set1_ps(0.5)),
            _mm256_setr_ps(pos.x, pos.x, pos.x, pos.x, pos.y, pos.y, pos.y, pos.y),
        );
        let a = _mm256_andnot_ps(_mm256_set1_ps(-0.0), x);
        let rv = _mm256_set1_ps(r);
        let w = if kernel.is_box {
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(a, rv), _mm256_set1_ps(1.0))
        } else {
            // As `eval_4`: the index is at most n (NaN: n), a valid entry.
            let n = _mm256_set1_ps(MITSUBA_FILTER_RESOLUTION as f32);
            let i = _mm256_cvttps_epi32(_mm256_min_ps(
                _mm256_mul_ps(a, _mm256_set1_ps(kernel.scale)),
                n,
            ));
            let mut idx = [0u32; 8];
            _mm256_storeu_si256(idx.as_mut_ptr().cast(), i);
            let t = idx.map(|i| kernel.table[i as usize & MITSUBA_FILTER_RESOLUTION]);
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_LT_OQ>(a, rv),
                _mm256_loadu_ps(t.as_ptr()),
            )
        };
        let mut fy = [0f32; 4];
        _mm_storeu_ps(fy.as_mut_ptr(), _mm256_extractf128_ps::<1>(w));
        let start = (lo_y - self.y0) as usize * self.w + (lo_x - self.x0) as usize;
        Some((start, _mm256_castps256_ps128(w), fy))
    }

    /// [`SplatTile::splat`] with footprints of at most `N` pixels an axis.
    #[inline(always)]
    fn splat_n<const N: usize>(&mut self, kernel: &SplatKernel, pos: Vec2, l: Vec3) {
        let mut wx = [0f32; N];
        let mut wy = [0f32; N];
        let (qx, nx) = footprint(kernel, pos.x, self.film.0, self.x0, self.w, &mut wx);
        let (qy, ny) = footprint(kernel, pos.y, self.film.1, self.y0, self.h, &mut wy);
        // (f L, f) per cell: the f32 products, widened and added in f64.
        let l1 = Vec4::new(l.x, l.y, l.z, 1.0);
        let start = (qy - self.y0) as usize * self.w + (qx - self.x0) as usize;
        if nx == 4 && ny == 4 {
            // The usual footprint (the gaussian of radius 2 away from the
            // edges), unrolled: the same products and sums as below.
            for (j, &fy) in wy[..4].iter().enumerate() {
                if fy == 0.0 {
                    continue;
                }
                let row = &mut self.pending[start + j * self.w..][..4];
                for (p, &fx) in row.iter_mut().zip(&wx[..4]) {
                    *p += (l1 * (fx * fy)).as_dvec4();
                }
            }
            return;
        }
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

    /// The splat as first written: every weight by `eval_1d`, in the same
    /// order, into the same f64 cells.
    fn splat_reference(t: &mut SplatTile, k: &SplatKernel, pos: Vec2, l: Vec3) {
        let axis = |p: f32, n: u32, lo_buf: i64, len: usize| {
            let lo = (floor_i64(p - k.radius - 0.5) + 1).max(0).max(lo_buf);
            let hi = (ceil_i64(p + k.radius - 0.5) - 1)
                .min(n as i64 - 1)
                .min(lo_buf + len as i64 - 1);
            let w: Vec<f32> = (lo..=hi).map(|q| k.eval_1d(q as f32 + 0.5 - p)).collect();
            (lo, w)
        };
        let (qx, wx) = axis(pos.x, t.film.0, t.x0, t.w);
        let (qy, wy) = axis(pos.y, t.film.1, t.y0, t.h);
        let l1 = Vec4::new(l.x, l.y, l.z, 1.0);
        for (j, &fy) in wy.iter().enumerate() {
            for (i, &fx) in wx.iter().enumerate() {
                let c = (qy + j as i64 - t.y0) as usize * t.w + (qx + i as i64 - t.x0) as usize;
                t.pending[c] += (l1 * (fx * fy)).as_dvec4();
            }
        }
    }

    #[test]
    fn every_splat_path_gives_the_reference_sums() {
        let mut rng = crate::sampling::pcg32::Pcg32::new(3, 8);
        for name in [
            "gaussian",
            "tent",
            "mitchell",
            "lanczos",
            "box:radius=1.5",
            "gaussian:stddev=1.2",
        ] {
            let k = SplatKernel::new(&Filter::parse(name).unwrap());
            // A tile at the film's corner (clipped) and one inside.
            for origin in [(0, 0), (9, 5)] {
                let film = (24, 20);
                let new = || SplatTile::new(origin, (7, 6), &k, film);
                let (mut fast, mut wide, mut reference) = (new(), new(), new());
                for round in 0..3 {
                    for _ in 0..200 {
                        let px = origin.0 + rng.next_u32() % 7;
                        let py = origin.1 + rng.next_u32() % 6;
                        let pos = Vec2::new(px as f32 + rng.next_f32(), py as f32 + rng.next_f32());
                        let l = Vec3::new(rng.next_f32(), 3.0 * rng.next_f32(), 0.25);
                        fast.splat(&k, pos, l);
                        wide.splat_n::<MAX_FOOTPRINT>(&k, pos, l);
                        splat_reference(&mut reference, &k, pos, l);
                    }
                    for t in [&mut fast, &mut wide, &mut reference] {
                        t.flush();
                    }
                    assert!(reference.cells.iter().any(|c| c.weight != 0));
                    assert_eq!(
                        fast.cells, reference.cells,
                        "{name} at {origin:?}, round {round}"
                    );
                    assert_eq!(wide.cells, reference.cells, "{name} wide, round {round}");
                }
                if k.margin <= 3 {
                    // The SSE path, where `fast` took the AVX one.
                    let (mut sse, mut r2) = (new(), new());
                    for _ in 0..200 {
                        let pos = Vec2::new(
                            origin.0 as f32 + 7.0 * rng.next_f32(),
                            origin.1 as f32 + 6.0 * rng.next_f32(),
                        );
                        sse.splat_n::<8>(&k, pos, Vec3::ONE);
                        splat_reference(&mut r2, &k, pos, Vec3::ONE);
                    }
                    sse.flush();
                    r2.flush();
                    assert_eq!(sse.cells, r2.cells, "{name} SSE");
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_4x4_fast_path_takes_interior_gaussian_samples() {
        // `every_splat_path_gives_the_reference_sums` checks its sums; this
        // checks that it is the path taken away from the edges, and not
        // at them.
        if !std::arch::is_x86_feature_detected!("avx") {
            return;
        }
        let k = SplatKernel::new(&Filter::parse("gaussian").unwrap());
        let t = SplatTile::new((8, 8), (8, 8), &k, (32, 32));
        let fast = |x: f32, y: f32| unsafe { t.footprint_4x4_avx(&k, Vec2::new(x, y)) }.is_some();
        assert!(fast(10.3, 12.7) && fast(8.0, 15.99));
        // Footprints clipped by the buffer (margin 2 around 8..16: pixels
        // 6..18), off the film, of 3 pixels (p − r − ½ an integer) and NaN
        // take the general path.
        assert!(!fast(6.3, 10.0) && !fast(10.0, 17.7) && !fast(-0.5, 10.0));
        assert!(!fast(10.5, 10.25) && !fast(f32::NAN, 10.0));
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_flush_equals_the_scalar_flush() {
        if !std::arch::is_x86_feature_detected!("avx") {
            return;
        }
        let k = SplatKernel::new(&Filter::parse("gaussian").unwrap());
        let mut rng = crate::sampling::pcg32::Pcg32::new(9, 4);
        let (mut a, mut b) = (
            SplatTile::new((0, 0), (6, 5), &k, (6, 5)),
            SplatTile::new((0, 0), (6, 5), &k, (6, 5)),
        );
        let specials = [
            0.0,
            -0.0,
            1e-13,
            -1e-13,
            0.5 / FIX,
            1.5 / FIX,
            -2.5 / FIX,
            9e6,
            -8.5e6,
            1e7,
            1e300,
        ];
        const FIX: f64 = (1u64 << 40) as f64;
        for round in 0..20 {
            for (pa, pb) in a.pending.iter_mut().zip(b.pending.iter_mut()) {
                let mut lane = || match rng.next_u32() % 3 {
                    0 => specials[(rng.next_u32() % specials.len() as u32) as usize],
                    1 => 0.0,
                    _ => (rng.next_f32() as f64 - 0.3) * 10f64.powi(rng.next_u32() as i32 % 9 - 4),
                };
                *pa = DVec4::new(lane(), lane(), lane(), lane());
                *pb = *pa;
            }
            a.flush();
            b.flush_scalar();
            assert_eq!(a.cells, b.cells, "round {round}");
            assert!(a.pending.iter().all(|p| *p == DVec4::ZERO));
        }
        assert!(a.cells.iter().any(|c| c.weight != 0));
    }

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
