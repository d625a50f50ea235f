//! Adaptive sampling: per-pixel error estimates and where the next samples go.
//!
//! After each round of samples the film's statistics give every pixel an
//! estimated error of its mean; this module turns those into decisions. The
//! decisions are pure functions of the (exact, fixed-point) film, so an
//! adaptive render is deterministic at any thread count.
//!
//! Error estimates ([`ErrorEstimate`]), all relative to the pixel's
//! brightness `D(L) = 10⁻⁴ + max(L, √L)` with `L = R + G + B` (relative
//! error for bright pixels, the perceptual `√L` of Blender Cycles for dark
//! ones, where `max(L, √L) = √L`):
//!
//! - `cycles`: the half-buffer estimate of Cycles (after Dammertz et al.
//!   2010, "A hierarchical automatic stopping condition for Monte Carlo
//!   global illumination"): `Σ_c |I_c − A_c| / D(L)`, with `I` the mean of all
//!   samples and `A` the mean of the class-A half ([`is_class_a`]). Its
//!   expectation is `√(2/π)` times the standard error, but it rests on one
//!   degree of freedom per channel and is very noisy.
//! - `variance`: the standard error of the pixel mean from the film's sum of
//!   squares, `Σ_c σ_c / D(L)` with `σ_c² = s_c² / n` (the sample variance over
//!   the sample count, [`PixelStats::variance_of_mean`]).
//! - `hybrid` (the default): the variance estimate with the per-sample
//!   variance and the brightness taken over the pixel's `(2r + 1)²`
//!   neighbourhood without the pixel (`r = 3` by default), optionally
//!   blended with the pixel's own at [`AdaptiveParams::self_weight`]
//!   (default 0). At weight 0 a pixel's sample count does not depend on its
//!   own samples directly, so stopping cannot bias it to first order (a
//!   pixel that happened to miss a rare bright path would otherwise look
//!   converged and stop low; one that caught it would get more samples and
//!   be pulled down: both bias the image dark). What is left is feedback
//!   through the rounds: a pixel's samples change its neighbours' counts,
//!   which change the precision of what the pixel's next estimate reads.
//!   Measured on cbox-spheres (docs/adaptive.md) it is about −0.3 % of the
//!   image mean with the 5×5 box and within the seeds' noise with 7×7,
//!   which spreads each pixel's influence over 48 neighbours.
//!
//! Neighbours of unconverged pixels stay active, so that a noisy region
//! cannot stop early because a few of its pixels look converged by chance:
//! the hybrid estimate's neighbourhood is a box-filter dilation, and any
//! estimate can further be dilated by a max filter of
//! [`AdaptiveParams::dilate_radius`] (Cycles' rule, 1 for the per-pixel
//! estimates).
//!
//! Budget allocation ([`allocate_budget`]): with the error of pixel `i`
//! falling as `s_i / √n_i` (`s_i` the per-sample error), the squared error
//! summed over the image, `Σ s_i² / n_i`, is smallest for a fixed total
//! `Σ n_i = N` at `n_i ∝ s_i`, bounded by the samples already taken and
//! `--max-spp` (water-filling); this is where the error per added sample,
//! `s_i² / n_i²`, falls fastest.
//!
//! ```
//! use quasar::film::adaptive::allocate_budget;
//! // Two pixels with 4 samples each; the second is 3× as noisy per sample.
//! let add = allocate_budget(&[1.0, 3.0], &[4, 4], 8, 64, 1);
//! assert_eq!(add.iter().sum::<u64>(), 8);
//! assert_eq!(add, vec![0, 8]); // the target is 4 : 12, proportional to 1 : 3
//! ```

use super::{Film, PixelStats};

/// Which per-pixel error estimate drives the decisions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorEstimate {
    /// The half-buffer estimate of Blender Cycles, `Σ|I − A| / D(L)`.
    Cycles,
    /// The standard error of the mean from the sum of squares.
    Variance,
    /// The variance estimate over the pixel's neighbourhood, the pixel
    /// itself left out.
    Hybrid,
}

impl ErrorEstimate {
    /// Parses `cycles`, `variance`, `hybrid`.
    pub fn parse(s: &str) -> Option<ErrorEstimate> {
        Some(match s {
            "cycles" => ErrorEstimate::Cycles,
            "variance" => ErrorEstimate::Variance,
            "hybrid" => ErrorEstimate::Hybrid,
            _ => return None,
        })
    }

    /// The name [`ErrorEstimate::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            ErrorEstimate::Cycles => "cycles",
            ErrorEstimate::Variance => "variance",
            ErrorEstimate::Hybrid => "hybrid",
        }
    }
}

/// How the error estimates are formed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveParams {
    /// The estimate.
    pub estimate: ErrorEstimate,
    /// Radius of the neighbourhood of [`ErrorEstimate::Hybrid`] (a
    /// `(2r + 1)²` box, the centre left out).
    pub smooth_radius: u32,
    /// Radius of the max-filter dilation of the estimate (0: none).
    pub dilate_radius: u32,
    /// Weight of the pixel's own per-sample variance in
    /// [`ErrorEstimate::Hybrid`] (the neighbourhood has `1 − self_weight`):
    /// 0 makes a pixel's sample count independent of its own samples.
    pub self_weight: f64,
}

impl Default for AdaptiveParams {
    fn default() -> Self {
        AdaptiveParams {
            estimate: ErrorEstimate::Hybrid,
            smooth_radius: 3,
            dilate_radius: 0,
            self_weight: 0.0,
        }
    }
}

/// Whether sample `index` of a pixel goes to the half buffer `A` of the
/// [`ErrorEstimate::Cycles`] estimate: the parity of the index's set bits.
///
/// Splitting on the lowest bit (even indices) would put every class-A
/// sample of a Sobol'-type sequence into the same half of every dimension
/// (the lowest index bit moves the first digit); the bit-parity split is the
/// kernel of a linear form over GF(2), so each half keeps one point of every
/// pair of the net's finest elementary intervals.
#[inline]
pub fn is_class_a(index: u32) -> bool {
    index.count_ones().is_multiple_of(2)
}

/// The floor ε of the relative error `v / (m² + ε)` of
/// [`ErrorEstimate::Hybrid`], as in the relMSE of
/// [`crate::study::metrics`]: black pixels do not take the whole budget.
pub const RELATIVE_EPSILON: f64 = 1e-2;

/// The brightness normaliser `D(L) = 10⁻⁴ + max(L, √L)`.
#[inline]
pub fn brightness_norm(l: f64) -> f64 {
    let l = l.max(0.0);
    1e-4 + l.max(l.sqrt())
}

fn mean_f64(p: &PixelStats) -> [f64; 3] {
    let m = p.mean();
    [m.x as f64, m.y as f64, m.z as f64]
}

/// Per-pixel *per-sample* errors `s_i`: the estimated error of pixel `i`'s
/// mean is `s_i / √n_i`. `full` holds all samples, `half` the class-A
/// samples (only [`ErrorEstimate::Cycles`] reads it). Dilation is applied.
pub fn per_sample_errors(full: &Film, half: &Film, params: &AdaptiveParams) -> Vec<f64> {
    let (w, h) = (full.width, full.height);
    let n_pix = w * h;
    let mut s = vec![0.0f64; n_pix];
    match params.estimate {
        ErrorEstimate::Cycles => {
            for ((si, p), a) in s.iter_mut().zip(&full.pixels).zip(&half.pixels) {
                if p.count < 2 || a.count == 0 || a.count == p.count {
                    continue;
                }
                let (mi, ma) = (mean_f64(p), mean_f64(a));
                let diff: f64 = (0..3).map(|c| (mi[c] - ma[c]).abs()).sum();
                let l: f64 = mi.iter().sum();
                *si = diff / brightness_norm(l) * (p.count as f64).sqrt();
            }
        }
        ErrorEstimate::Variance => {
            for (i, p) in full.pixels.iter().enumerate() {
                let v = p.variance_of_mean();
                let sd: f64 = (0..3).map(|c| (v[c] as f64).sqrt()).sum();
                let l: f64 = mean_f64(p).iter().sum();
                s[i] = sd / brightness_norm(l) * (p.count as f64).sqrt();
            }
        }
        ErrorEstimate::Hybrid => {
            // Per-sample variance and mean of every channel, averaged over
            // the neighbourhood without the centre and blended with the
            // pixel's own; the error is relative per channel with a floor
            // (the relMSE of `study::metrics`), Σ_c v_c / (m_c² + ε).
            let r = params.smooth_radius.max(1) as usize;
            let a = params.self_weight.clamp(0.0, 1.0);
            let mut terms = vec![0.0f64; n_pix];
            for c in 0..3 {
                let mut var = vec![0.0f64; n_pix];
                let mut mean = vec![0.0f64; n_pix];
                for (i, p) in full.pixels.iter().enumerate() {
                    var[i] = p.variance_of_mean()[c] as f64 * p.count as f64;
                    mean[i] = mean_f64(p)[c];
                }
                let nv = box_mean(&var, w, h, r, true);
                let nm = box_mean(&mean, w, h, r, true);
                for i in 0..n_pix {
                    let v = a * var[i] + (1.0 - a) * nv[i];
                    let m = a * mean[i] + (1.0 - a) * nm[i];
                    terms[i] += v / (m * m + RELATIVE_EPSILON);
                }
            }
            for (si, t) in s.iter_mut().zip(&terms) {
                *si = t.sqrt();
            }
        }
    }
    dilate(&s, w, h, params.dilate_radius as usize)
}

/// The mean of `v` over the `(2r + 1)²` box around each pixel, clipped to
/// the image; `exclude_centre` leaves the pixel itself out (for a 1×1 image
/// the pixel is kept: it has no neighbours).
pub fn box_mean(v: &[f64], w: usize, h: usize, r: usize, exclude_centre: bool) -> Vec<f64> {
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let (mut sum, mut n) = (0.0, 0usize);
            for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                    if exclude_centre && xx == x && yy == y {
                        continue;
                    }
                    sum += v[yy * w + xx];
                    n += 1;
                }
            }
            out[y * w + x] = if n > 0 { sum / n as f64 } else { v[y * w + x] };
        }
    }
    out
}

/// The maximum of `v` over the `(2r + 1)²` box around each pixel (Cycles'
/// re-activation of the neighbours of unconverged pixels).
pub fn dilate(v: &[f64], w: usize, h: usize, r: usize) -> Vec<f64> {
    if r == 0 {
        return v.to_vec();
    }
    // Separable: rows, then columns.
    let mut rows = vec![0.0f64; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut m = f64::MIN;
            for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                m = m.max(v[y * w + xx]);
            }
            rows[y * w + x] = m;
        }
    }
    let mut out = vec![0.0f64; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut m = f64::MIN;
            for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                m = m.max(rows[yy * w + x]);
            }
            out[y * w + x] = m;
        }
    }
    out
}

/// Samples to add to each pixel this round, in multiples of `granule`,
/// summing to exactly `round_total` (a multiple of `granule`), no pixel
/// going past `max_spp` (a multiple of `granule`).
///
/// The round moves every pixel the same fraction of the way to the
/// water-filling target for a final total of `Σ counts + round_total`
/// (`n_i = clamp(λ s_i, counts_i, max_spp)`, `λ` by bisection); fractions of
/// a granule go by largest remainder, ties to the lower pixel index. Pixels
/// with `s_i = 0` get nothing while others can take samples. All
/// arithmetic is sequential, so the result is deterministic.
///
/// # Panics
/// If `round_total` exceeds what `max_spp` leaves room for.
pub fn allocate_budget(
    s: &[f64],
    counts: &[u64],
    round_total: u64,
    max_spp: u64,
    granule: u64,
) -> Vec<u64> {
    allocate_towards(s, counts, round_total, round_total, max_spp, granule)
}

/// Like [`allocate_budget`], but the target is computed for a final total of
/// `Σ counts + final_extra` of which this round adds `round_total ≤
/// final_extra`: every pixel moves `round_total / final_extra` of the way to
/// its final target.
pub fn allocate_towards(
    s: &[f64],
    counts: &[u64],
    final_extra: u64,
    round_total: u64,
    max_spp: u64,
    granule: u64,
) -> Vec<u64> {
    let g = granule.max(1);
    assert!(
        round_total.is_multiple_of(g) && max_spp.is_multiple_of(g) && round_total <= final_extra
    );
    let room: u64 = counts.iter().map(|&c| max_spp.saturating_sub(c)).sum();
    assert!(final_extra <= room, "the budget exceeds max_spp");
    let n = counts.len();
    if round_total == 0 || n == 0 {
        return vec![0; n];
    }
    // Sanitised priorities; all zero: spread evenly.
    let mut pr: Vec<f64> = s
        .iter()
        .map(|&x| if x.is_finite() && x > 0.0 { x } else { 0.0 })
        .collect();
    let open = |i: usize| counts[i] < max_spp;
    if (0..n).all(|i| !open(i) || pr[i] == 0.0) {
        pr = vec![1.0; n];
    }
    let target_total = counts.iter().sum::<u64>() as f64 + final_extra as f64;
    let filled = |lambda: f64| -> f64 {
        (0..n)
            .map(|i| (lambda * pr[i]).clamp(counts[i] as f64, max_spp as f64))
            .sum()
    };
    // Bisection on λ for Σ clamp(λ s_i) = target.
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while filled(hi) < target_total && hi < 1e300 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if filled(mid) < target_total {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let frac = round_total as f64 / final_extra as f64;
    // Wanted additions, in granules.
    let want: Vec<f64> = (0..n)
        .map(|i| {
            let t = (hi * pr[i]).clamp(counts[i] as f64, max_spp as f64);
            (t - counts[i] as f64) * frac / g as f64
        })
        .collect();
    let cap: Vec<u64> = (0..n)
        .map(|i| max_spp.saturating_sub(counts[i]) / g)
        .collect();
    let mut add: Vec<u64> = (0..n)
        .map(|i| (want[i].floor() as u64).min(cap[i]))
        .collect();
    let units = round_total / g;
    let mut given: u64 = add.iter().sum();
    // Largest remainder first; then, if the bisection's rounding left
    // granules over, pixels with room in order of wanted samples.
    if given < units {
        let mut order: Vec<usize> = (0..n).filter(|&i| add[i] < cap[i]).collect();
        order.sort_by(|&a, &b| {
            let (ra, rb) = (want[a] - add[a] as f64, want[b] - add[b] as f64);
            rb.total_cmp(&ra).then(a.cmp(&b))
        });
        while given < units {
            let mut progressed = false;
            for &i in &order {
                if given == units {
                    break;
                }
                if add[i] < cap[i] {
                    add[i] += 1;
                    given += 1;
                    progressed = true;
                }
            }
            assert!(progressed, "no room left for the budget");
        }
    } else if given > units {
        // Floors can exceed the units only through bisection rounding:
        // take back from the smallest remainders.
        let mut order: Vec<usize> = (0..n).filter(|&i| add[i] > 0).collect();
        order.sort_by(|&a, &b| {
            let (ra, rb) = (want[a] - add[a] as f64, want[b] - add[b] as f64);
            ra.total_cmp(&rb).then(a.cmp(&b))
        });
        for &i in order.iter().cycle() {
            if given == units {
                break;
            }
            if add[i] > 0 {
                add[i] -= 1;
                given -= 1;
            }
        }
    }
    add.iter().map(|&a| a * g).collect()
}

/// Threshold mode: the pixels whose estimated error of the mean, `s_i /
/// √n_i`, is above `threshold` and that have room below `max_spp`.
/// (`s` is dilated already, so neighbours of unconverged pixels count as
/// unconverged.)
pub fn active_pixels(s: &[f64], counts: &[u64], threshold: f64, max_spp: u64) -> Vec<bool> {
    s.iter()
        .zip(counts)
        .map(|(&si, &n)| n < max_spp && (n == 0 || !(si / (n as f64).sqrt() <= threshold)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn allocation_is_exact_and_bounded() {
        let s: Vec<f64> = (0..97).map(|i| ((i * 37) % 11) as f64 * 0.3).collect();
        let counts: Vec<u64> = (0..97).map(|i| 4 + 4 * (i % 3) as u64).collect();
        for (total, g) in [(400, 4), (404, 4), (1000, 1), (97 * 8, 8)] {
            let add = allocate_budget(&s, &counts, total, 64, g);
            assert_eq!(add.iter().sum::<u64>(), total);
            for (a, c) in add.iter().zip(&counts) {
                assert!(a % g == 0 && a + c <= 64);
            }
        }
        // Filling every pixel to max_spp exactly.
        let room: u64 = counts.iter().map(|c| 64 - c).sum();
        let add = allocate_budget(&s, &counts, room, 64, 4);
        assert!(add.iter().zip(&counts).all(|(a, c)| a + c == 64));
    }

    #[test]
    fn allocation_follows_the_error() {
        // Target ∝ s: 1 : 4 for a final total of 2 × 40 = 80 → 16 : 64.
        let add = allocate_budget(&[1.0, 4.0], &[8, 8], 64, 1000, 1);
        assert_eq!(add, vec![8, 56]);
        // Zero everywhere: spread evenly.
        let add = allocate_budget(&[0.0; 4], &[2; 4], 8, 100, 1);
        assert_eq!(add, vec![2; 4]);
    }

    #[test]
    fn dilation_and_box_mean() {
        let mut v = vec![0.0; 25];
        v[12] = 1.0;
        let d = dilate(&v, 5, 5, 1);
        assert_eq!(d.iter().filter(|&&x| x == 1.0).count(), 9);
        let m = box_mean(&v, 5, 5, 1, true);
        assert_eq!(m[12], 0.0);
        assert!((m[6] - 1.0 / 8.0).abs() < 1e-12);
        assert_eq!(m[0], 0.0);
        // At the edge the box is clipped: pixel (1, 0) has 5 neighbours.
        let mut e = vec![0.0; 25];
        e[0] = 1.0;
        let m = box_mean(&e, 5, 5, 1, true);
        assert!((m[1] - 1.0 / 5.0).abs() < 1e-12);
        assert_eq!(m[0], 0.0);
    }

    #[test]
    fn class_a_halves_every_aligned_block() {
        // Every aligned pair of indices has one class-A member.
        for i in (0..1024u32).step_by(2) {
            assert_ne!(is_class_a(i), is_class_a(i + 1));
        }
    }
}
