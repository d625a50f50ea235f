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
//! ones (an environment map's rows are 4 KiB of `f64` each). Each cell's
//! sum, weight and guide entry share 16 bytes, so those lines are few.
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

/// One entry of a table of `n` cells: the cumulative weight below cell
/// `i`, cell `i`'s weight (0 for the closing entry `n`, whose `cdf` is the
/// total) and guide entry `i`. Side by side, the bracket check, the search
/// and the remainder read the same one or two cache lines instead of one in
/// each of three parallel arrays: on matpreview-diffuse's environment map
/// the row inversions miss the L1 cache 15 % less often (callgrind's cache
/// model), for 10 % more instructions in the inversion.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(16))]
struct Entry {
    cdf: f64,
    weight: f32,
    guide: u32,
}

/// Appends the table of `weights` (`n + 1` entries): running sums from 0
/// and the guide table.
fn push_table(weights: &[f32], table: &mut Vec<Entry>) {
    let n = weights.len();
    let start = table.len();
    let mut acc = 0.0f64;
    for &w in weights {
        table.push(Entry {
            cdf: acc,
            weight: w,
            guide: 0,
        });
        acc += w as f64;
    }
    table.push(Entry {
        cdf: acc,
        weight: 0.0,
        guide: 0,
    });
    let t = &mut table[start..];
    // guide[k]: the first cell i with cdf[i + 1] > k / n · total (n when
    // none), the cell a search for that target returns.
    let mut i = 0usize;
    for k in 0..=n {
        let target = acc * k as f64 / n.max(1) as f64;
        while i < n && t[i + 1].cdf <= target {
            i += 1;
        }
        t[k].guide = i as u32;
    }
}

/// Inverts one table (`n + 1` entries, `n >= 1`). Same contract as
/// [`Distribution1D::sample`].
#[inline]
fn invert(table: &[Entry], u: f32) -> Option<(usize, f32, f32)> {
    let n = table.len() - 1;
    let total = table[n].cdf;
    if !(total > 0.0) {
        return None;
    }
    let target = (u as f64).clamp(0.0, 1.0) * total;
    // The first cell whose upper bound exceeds the target, searched between
    // the guide entries that bracket it (checked, so rounding in the
    // bucket index can only cost a full search, never a different cell).
    let k = ((target / total * n as f64) as usize).min(n - 1);
    let (mut lo, mut hi) = (table[k].guide as usize, table[k + 1].guide as usize);
    if !((lo == 0 || table[lo].cdf <= target) && (hi >= n || table[hi + 1].cdf > target)) {
        (lo, hi) = (0, n);
    }
    let mut i = (lo + table[lo + 1..hi + 1].partition_point(|e| e.cdf <= target)).min(n - 1);
    while table[i].weight == 0.0 && i > 0 {
        i -= 1;
    }
    while table[i].weight == 0.0 {
        i += 1;
    }
    let w = table[i].weight as f64;
    let frac = ((target - table[i].cdf) / w).clamp(0.0, 1.0 - f64::EPSILON / 2.0);
    let frac = (frac as f32).min(1.0 - f32::EPSILON / 2.0);
    Some((i, frac, (w / total) as f32))
}

/// A discrete distribution over `n` cells proportional to non-negative
/// weights, sampled with a reusable remainder.
#[derive(Clone, Debug, Default)]
pub struct Distribution1D {
    /// `n + 1` entries (none for the default, empty distribution).
    table: Vec<Entry>,
}

impl Distribution1D {
    /// The distribution of `weights` (negative and NaN weights count as 0).
    pub fn new(weights: &[f32]) -> Self {
        let weights: Vec<f32> = weights.iter().map(|&w| clean(w)).collect();
        let mut table = Vec::with_capacity(weights.len() + 1);
        push_table(&weights, &mut table);
        Distribution1D { table }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.table.len().saturating_sub(1)
    }

    /// True when there are no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sum of the weights.
    pub fn total(&self) -> f64 {
        self.table.last().map_or(0.0, |e| e.cdf)
    }

    /// Probability of cell `i` (0 when the total is 0).
    pub fn pmf(&self, i: usize) -> f32 {
        let t = self.total();
        if t > 0.0 {
            (self.table[i].weight as f64 / t) as f32
        } else {
            0.0
        }
    }

    /// Chooses a cell with `u` in [0, 1): its index, the position of `u`
    /// within the cell's share of [0, 1) (a fresh uniform number) and its
    /// probability. Never returns a cell of zero weight when the total is
    /// positive. None when the total is 0.
    pub fn sample(&self, u: f32) -> Option<(usize, f32, f32)> {
        if self.is_empty() {
            return None;
        }
        invert(&self.table, u)
    }
}

/// A piecewise-constant distribution over a `width × height` grid of cells
/// (row-major weights), sampled as a marginal over rows then a conditional
/// over columns. The rows' tables lie in one allocation, row after row.
#[derive(Clone, Debug, Default)]
pub struct Distribution2D {
    width: usize,
    height: usize,
    /// `width + 1` entries per row.
    rows: Vec<Entry>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The distribution of `weights` (row-major, `width * height` long).
    pub fn new(weights: &[f32], width: usize, height: usize) -> Self {
        assert_eq!(weights.len(), width * height);
        let weights: Vec<f32> = weights.iter().map(|&w| clean(w)).collect();
        let mut rows = Vec::with_capacity((width + 1) * height);
        let mut totals = Vec::with_capacity(height);
        for row in weights.chunks(width.max(1)).take(height) {
            push_table(row, &mut rows);
            totals.push(rows.last().unwrap().cdf as f32);
        }
        Distribution2D {
            width,
            height,
            rows,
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
        let s = self.width + 1;
        let (i, fx, px) =
            invert(&self.rows[j * s..(j + 1) * s], u.x).expect("row of positive weight");
        ((i, j), Vec2::new(fx, fy), px * py)
    }

    /// Probability of cell (`i`, `j`).
    pub fn pmf(&self, i: usize, j: usize) -> f32 {
        let t = self.total();
        if t > 0.0 {
            (self.rows[j * (self.width + 1) + i].weight as f64 / t) as f32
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
        let cdf: Vec<f64> = d.table.iter().map(|e| e.cdf).collect();
        let weights: Vec<f32> = d.table.iter().map(|e| e.weight).collect();
        let mut i = cdf[1..].partition_point(|&c| c <= target).min(d.len() - 1);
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
                us.push((d.table[k + 1].cdf / d.total()) as f32);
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
