//! Piecewise-constant distributions in one and two dimensions, sampled by
//! inverting their cumulative distribution (pbrt-v4 §A.4.2, §A.5.2): the
//! marginal over rows, then the conditional over the chosen row's cells.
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

/// A discrete distribution over `n` cells proportional to non-negative
/// weights, sampled with a reusable remainder.
#[derive(Clone, Debug, Default)]
pub struct Distribution1D {
    /// Running sums of the weights, `cdf[n] = total`.
    cdf: Vec<f64>,
    weights: Vec<f32>,
}

impl Distribution1D {
    /// The distribution of `weights` (negative and NaN weights count as 0).
    pub fn new(weights: &[f32]) -> Self {
        let weights: Vec<f32> = weights
            .iter()
            .map(|&w| if w > 0.0 && w.is_finite() { w } else { 0.0 })
            .collect();
        let mut cdf = Vec::with_capacity(weights.len() + 1);
        let mut acc = 0.0f64;
        cdf.push(0.0);
        for &w in &weights {
            acc += w as f64;
            cdf.push(acc);
        }
        Distribution1D { cdf, weights }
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
        let total = self.total();
        if !(total > 0.0) {
            return None;
        }
        let target = (u as f64).clamp(0.0, 1.0) * total;
        // The first cell whose upper bound exceeds the target.
        let mut i = self.cdf[1..]
            .partition_point(|&c| c <= target)
            .min(self.len() - 1);
        while self.weights[i] == 0.0 && i > 0 {
            i -= 1;
        }
        while self.weights[i] == 0.0 {
            i += 1;
        }
        let w = self.weights[i] as f64;
        let frac = ((target - self.cdf[i]) / w).clamp(0.0, 1.0 - f64::EPSILON / 2.0);
        let frac = (frac as f32).min(1.0 - f32::EPSILON / 2.0);
        Some((i, frac, (w / total) as f32))
    }
}

/// A piecewise-constant distribution over a `width × height` grid of cells
/// (row-major weights), sampled as a marginal over rows then a conditional
/// over columns.
#[derive(Clone, Debug, Default)]
pub struct Distribution2D {
    width: usize,
    height: usize,
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The distribution of `weights` (row-major, `width * height` long).
    pub fn new(weights: &[f32], width: usize, height: usize) -> Self {
        assert_eq!(weights.len(), width * height);
        let rows: Vec<Distribution1D> = weights
            .chunks(width.max(1))
            .map(Distribution1D::new)
            .collect();
        let marginal =
            Distribution1D::new(&rows.iter().map(|r| r.total() as f32).collect::<Vec<_>>());
        Distribution2D {
            width,
            height,
            rows,
            marginal,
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
        let (i, fx, px) = self.rows[j].sample(u.x).expect("row of positive weight");
        ((i, j), Vec2::new(fx, fy), px * py)
    }

    /// Probability of cell (`i`, `j`).
    pub fn pmf(&self, i: usize, j: usize) -> f32 {
        let t = self.total();
        if t > 0.0 {
            (self.rows[j].weights[i] as f64 / t) as f32
        } else {
            0.0
        }
    }
}
