//! Piecewise-constant distributions in one and two dimensions, sampled by
//! inverting their cumulative distribution (pbrt-v4 §A.4.2, §A.5.2): the
//! marginal over rows, then the conditional over the chosen row's cells.
//!
//! The inversion starts from a guide table (Chen & Asau 1974; Devroye 1986,
//! §III.2.4 "indexed search"): entry `k` holds the first cell whose
//! cumulative weight passes `k / n` of the total, so `u` is bracketed by
//! entries `⌊u n⌋` and `⌊u n⌋ + 1`, usually one or two cells apart. The
//! search inside the bracket finds exactly the cell a binary search over
//! the whole table finds, in a few cache lines instead of `log2 n` scattered
//! ones (an environment map's rows are 4 KiB of `f64` each).
//!
//! ```
//! use glam::Vec2;
//! use quasar::sampling::distribution::Distribution2D;
//! let d = Distribution2D::new(&[1.0, 3.0, 0.0, 0.0], 2, 2);
//! let (cell, frac, p) = d.sample(Vec2::new(0.9, 0.5));
//! assert_eq!(cell, (1, 0));
//! assert!((p - 0.75).abs() < 1e-6 && frac.x < 1.0);
//! assert_eq!(d.pmf(1, 1), 0.0);
//! ```

use glam::Vec2;

/// Sanitized weights: negative and NaN weights count as 0.
fn clean(w: f32) -> f32 {
    if w > 0.0 && w.is_finite() {
        w
    } else {
        0.0
    }
}

/// Appends the running sums of `weights` (`n + 1` values from 0) to `cdf`
/// and the guide table (`n + 1` entries) to `guide`.
fn push_tables(weights: &[f32], cdf: &mut Vec<f64>, guide: &mut Vec<u32>) {
    let n = weights.len();
    let start = cdf.len();
    let mut acc = 0.0f64;
    cdf.push(0.0);
    for &w in weights {
        acc += w as f64;
        cdf.push(acc);
    }
    let cdf = &cdf[start..];
    // guide[k]: the first cell i with cdf[i + 1] > k / n · total (n when
    // none), the cell a search for that target returns.
    let mut i = 0usize;
    for k in 0..=n {
        let t = acc * k as f64 / n.max(1) as f64;
        while i < n && cdf[i + 1] <= t {
            i += 1;
        }
        guide.push(i as u32);
    }
}

/// Inverts one table: `cdf` (`n + 1` running sums), `weights` (`n`),
/// `guide` (`n + 1`). Same contract as [`Distribution1D::sample`].
#[inline]
fn invert(cdf: &[f64], weights: &[f32], guide: &[u32], u: f32) -> Option<(usize, f32, f32)> {
    let n = weights.len();
    let total = cdf[n];
    if !(total > 0.0) {
        return None;
    }
    let target = (u as f64).clamp(0.0, 1.0) * total;
    // The first cell whose upper bound exceeds the target, searched between
    // the guide entries that bracket it (checked, so rounding in the
    // bucket index can only cost a full search, never a different cell).
    let k = ((target / total * n as f64) as usize).min(n - 1);
    let (mut lo, mut hi) = (guide[k] as usize, guide[k + 1] as usize);
    if !((lo == 0 || cdf[lo] <= target) && (hi >= n || cdf[hi + 1] > target)) {
        (lo, hi) = (0, n);
    }
    let mut i = (lo + cdf[lo + 1..hi + 1].partition_point(|&c| c <= target)).min(n - 1);
    while weights[i] == 0.0 && i > 0 {
        i -= 1;
    }
    while weights[i] == 0.0 {
        i += 1;
    }
    let w = weights[i] as f64;
    let frac = ((target - cdf[i]) / w).clamp(0.0, 1.0 - f64::EPSILON / 2.0);
    let frac = (frac as f32).min(1.0 - f32::EPSILON / 2.0);
    Some((i, frac, (w / total) as f32))
}

/// A discrete distribution over `n` cells proportional to non-negative
/// weights, sampled with a reusable remainder.
#[derive(Clone, Debug, Default)]
pub struct Distribution1D {
    /// Running sums of the weights, `cdf[n] = total`.
    cdf: Vec<f64>,
    weights: Vec<f32>,
    /// Guide table, `n + 1` entries (see the module docs).
    guide: Vec<u32>,
}

impl Distribution1D {
    /// The distribution of `weights` (negative and NaN weights count as 0).
    pub fn new(weights: &[f32]) -> Self {
        let weights: Vec<f32> = weights.iter().map(|&w| clean(w)).collect();
        let mut cdf = Vec::with_capacity(weights.len() + 1);
        let mut guide = Vec::with_capacity(weights.len() + 1);
        push_tables(&weights, &mut cdf, &mut guide);
        Distribution1D {
            cdf,
            weights,
            guide,
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// True when there are no cells.
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// Sum of the weights.
    pub fn total(&self) -> f64 {
        self.cdf.last().copied().unwrap_or(0.0)
    }

    /// Probability of cell `i` (0 when the total is 0).
    pub fn pmf(&self, i: usize) -> f32 {
        let t = self.total();
        if t > 0.0 {
            (self.weights[i] as f64 / t) as f32
        } else {
            0.0
        }
    }

    /// Chooses a cell with `u` in [0, 1): its index, the position of `u`
    /// within the cell's share of [0, 1) (a fresh uniform number) and its
    /// probability. Never returns a cell of zero weight when the total is
    /// positive. None when the total is 0.
    pub fn sample(&self, u: f32) -> Option<(usize, f32, f32)> {
        if self.weights.is_empty() {
            return None;
        }
        invert(&self.cdf, &self.weights, &self.guide, u)
    }
}

/// A piecewise-constant distribution over a `width × height` grid of cells
/// (row-major weights), sampled as a marginal over rows then a conditional
/// over columns. The rows' tables lie in one allocation each (cumulative
/// sums, weights, guides), row after row.
#[derive(Clone, Debug, Default)]
pub struct Distribution2D {
    width: usize,
    height: usize,
    /// `width + 1` running sums per row.
    row_cdf: Vec<f64>,
    /// `width + 1` guide entries per row.
    row_guide: Vec<u32>,
    /// The weights, row-major.
    weights: Vec<f32>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The distribution of `weights` (row-major, `width * height` long).
    pub fn new(weights: &[f32], width: usize, height: usize) -> Self {
        assert_eq!(weights.len(), width * height);
        let weights: Vec<f32> = weights.iter().map(|&w| clean(w)).collect();
        let mut row_cdf = Vec::with_capacity((width + 1) * height);
        let mut row_guide = Vec::with_capacity((width + 1) * height);
        let mut totals = Vec::with_capacity(height);
        for row in weights.chunks(width.max(1)).take(height) {
            push_tables(row, &mut row_cdf, &mut row_guide);
            totals.push(*row_cdf.last().unwrap() as f32);
        }
        Distribution2D {
            width,
            height,
            row_cdf,
            row_guide,
            weights,
            marginal: Distribution1D::new(&totals),
        }
    }

    /// Grid size (columns, rows).
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Sum of all weights.
    pub fn total(&self) -> f64 {
        self.marginal.total()
    }

    /// Chooses a cell with `u` in [0, 1)²: (column, row), the position in
    /// the cell as fractions in [0, 1)², and the cell's probability. With a
    /// total of 0 every probability is 0 and the cell is (0, 0).
    pub fn sample(&self, u: Vec2) -> ((usize, usize), Vec2, f32) {
        let Some((j, fy, py)) = self.marginal.sample(u.y) else {
            return ((0, 0), u, 0.0);
        };
        let (w, s) = (self.width, self.width + 1);
        let (i, fx, px) = invert(
            &self.row_cdf[j * s..(j + 1) * s],
            &self.weights[j * w..(j + 1) * w],
            &self.row_guide[j * s..(j + 1) * s],
            u.x,
        )
        .expect("row of positive weight");
        ((i, j), Vec2::new(fx, fy), px * py)
    }

    /// Probability of cell (`i`, `j`).
    pub fn pmf(&self, i: usize, j: usize) -> f32 {
        let t = self.total();
        if t > 0.0 {
            (self.weights[j * self.width + i] as f64 / t) as f32
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::pcg32::Pcg32;

    /// The cell a plain binary search over the whole table picks (the
    /// inversion before guide tables).
    fn reference(d: &Distribution1D, u: f32) -> Option<(usize, f32, f32)> {
        let total = d.total();
        if !(total > 0.0) {
            return None;
        }
        let target = (u as f64).clamp(0.0, 1.0) * total;
        let mut i = d.cdf[1..]
            .partition_point(|&c| c <= target)
            .min(d.len() - 1);
        while d.weights[i] == 0.0 && i > 0 {
            i -= 1;
        }
        while d.weights[i] == 0.0 {
            i += 1;
        }
        let w = d.weights[i] as f64;
        let frac = ((target - d.cdf[i]) / w).clamp(0.0, 1.0 - f64::EPSILON / 2.0);
        let frac = (frac as f32).min(1.0 - f32::EPSILON / 2.0);
        Some((i, frac, (w / total) as f32))
    }

    #[test]
    fn guide_table_finds_the_binary_search_cell() {
        let mut rng = Pcg32::new(3, 5);
        // Smooth, peaked (an HDR sun), sparse with zero runs, and tiny.
        let n = 1000;
        let smooth: Vec<f32> = (0..n).map(|i| 1.0 + (i as f32 * 0.01).sin()).collect();
        let mut peaked = vec![1e-3f32; n];
        peaked[400] = 1e5;
        peaked[401] = 3e4;
        let sparse: Vec<f32> = (0..n)
            .map(|i| if i % 97 < 90 { 0.0 } else { i as f32 })
            .collect();
        for weights in [smooth, peaked, sparse, vec![2.0], vec![0.0, 5.0, 0.0]] {
            let d = Distribution1D::new(&weights);
            let mut us: Vec<f32> = (0..20_000).map(|_| rng.next_f32()).collect();
            // The ends and values on cell boundaries.
            us.extend([0.0, 1.0, 1.0 - f32::EPSILON, 0.5]);
            for k in 0..weights.len().min(200) {
                us.push((d.cdf[k + 1] / d.total()) as f32);
            }
            for u in us {
                assert_eq!(d.sample(u), reference(&d, u), "u = {u}");
            }
        }
        assert!(Distribution1D::new(&[0.0, 0.0]).sample(0.3).is_none());
        assert!(Distribution1D::new(&[]).sample(0.3).is_none());
    }

    #[test]
    fn rows_sample_their_own_cells() {
        let d = Distribution2D::new(&[0.0, 1.0, 0.0, 2.0, 0.0, 0.0, 5.0, 0.0, 0.0], 3, 3);
        let mut rng = Pcg32::new(1, 1);
        for _ in 0..1000 {
            let ((i, j), f, p) = d.sample(Vec2::new(rng.next_f32(), rng.next_f32()));
            assert!(matches!((i, j), (1, 0) | (0, 1) | (0, 2)), "{i},{j}");
            assert!((p - d.pmf(i, j)).abs() < 1e-6 && f.x < 1.0 && f.y < 1.0);
        }
    }
}
