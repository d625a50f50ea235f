//! Piecewise-constant distributions in one and two dimensions, sampled by
//! inverting their cumulative distribution (pbrt-v4 §A.4.2, §A.5.2): the
//! marginal over rows, then the conditional over the chosen row's cells.
//!
//! The inversion starts from a guide table (Chen & Asau 1974; Devroye 1986,
//! §III.2.4 "indexed search"): entry `k` holds the first cell whose
//! cumulative weight passes `k / n` of the total, so `u` is bracketed by
//! entries `⌊u n⌋` and `⌊u n⌋ + 1`, usually one or two cells apart. The
//! search inside the bracket finds exactly the cell a binary search over
//! the whole table finds.
//!
//! Each guide entry carries its cell's cumulative sum and weight, so when
//! the cell drawn is one of the bracket's two ends the two adjacent guide
//! entries are all an inversion reads: one memory access, not the guide
//! entry and then the table it points into (two dependent cache misses,
//! most of the inversion's time). Only a cell strictly inside a wider
//! bracket is searched in the table: 13 % of the draws on matpreview's
//! environment map, whose 2D sampling misses the L1 cache 39 % less often
//! than with one table holding the guide (callgrind's cache model).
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

/// Asks for the cache line holding `x` (a hint; nothing off x86-64).
#[inline(always)]
pub(crate) fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch reads nothing architecturally.
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>((x as *const T).cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// Sanitized weights: negative and NaN weights count as 0.
fn clean(w: f32) -> f32 {
    if w > 0.0 && w.is_finite() {
        w
    } else {
        0.0
    }
}

/// Entry `i` of a table of `n` cells: the cumulative weight below cell
/// `i` and its weight (for the closing entry `n`: the total and 0). Side by
/// side, so a search reads the weight with the sums.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(16))]
struct Entry {
    cdf: f64,
    weight: f32,
}

/// Guide entry `k` of a table of `n` cells: `cell`, the first cell whose
/// cumulative weight passes `k / n` of the total (`n` when none), with that
/// cell's [`Entry`]. 16 bytes, so the two adjacent entries an inversion
/// reads share a cache line three times in four.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(16))]
struct Guide {
    cdf: f64,
    weight: f32,
    cell: u32,
}

/// One distribution's tables, borrowed (a whole 1D distribution or one row
/// of a 2D one).
#[derive(Clone, Copy)]
struct Table<'a> {
    /// `n + 1` entries.
    entry: &'a [Entry],
    /// `n + 1` guide entries.
    guide: &'a [Guide],
    /// `entry[n].cdf`.
    total: f64,
}

/// Appends the table of `weights` (`n + 1` entries: running sums from 0)
/// and its guide table (`n + 1`).
fn push_table(weights: &[f32], entry: &mut Vec<Entry>, guide: &mut Vec<Guide>) {
    let n = weights.len();
    let start = entry.len();
    let mut acc = 0.0f64;
    for &w in weights {
        entry.push(Entry {
            cdf: acc,
            weight: w,
        });
        acc += w as f64;
    }
    entry.push(Entry {
        cdf: acc,
        weight: 0.0,
    });
    let t = &entry[start..];
    // guide[k]: the first cell i with cdf[i + 1] > k / n · total (n when
    // none), the cell a search for that target returns.
    let mut i = 0usize;
    for k in 0..=n {
        let target = acc * k as f64 / n.max(1) as f64;
        while i < n && t[i + 1].cdf <= target {
            i += 1;
        }
        guide.push(Guide {
            cdf: t[i].cdf,
            weight: t[i].weight,
            cell: i as u32,
        });
    }
}

/// Inverts one table (`n >= 1` cells). Same contract as
/// [`Distribution1D::sample`]: the first cell whose upper bound `cdf[i +
/// 1]` exceeds the target (rather its nearest neighbour of positive weight,
/// for the last cells), as a binary search over the whole table finds it.
#[inline(always)]
fn invert(t: Table, u: f32) -> Option<(usize, f32, f32)> {
    let (n, total) = (t.entry.len() - 1, t.total);
    if !(total > 0.0) {
        return None;
    }
    let u = (u as f64).clamp(0.0, 1.0);
    let target = u * total;
    // The bucket of `target`, from `u` before the total is loaded: any
    // bucket gives the same cell, as the bracket is checked below. (A
    // table has fewer than 2³² cells: u32 conversions are the cheap ones.)
    let k = ((u * n as u32 as f64) as u32 as usize).min(n - 1);
    let &[a, b] = <&[Guide; 2]>::try_from(&t.guide[k..k + 2]).unwrap();
    let (lo, hi) = (a.cell as usize, b.cell as usize);
    // The cell is one of lo..=hi when cdf[lo] <= target < cdf[hi + 1].
    // Cell c's upper bound cdf[c + 1] is cdf[c] + weight[c], the very sum
    // push_table formed, so the two guide entries give the bounds of lo
    // and hi; only a cell strictly between them needs the table. Each case
    // has cdf[i] <= target < cdf[i + 1], so its weight is positive.
    let lo_ok = lo == 0 || a.cdf <= target;
    if lo_ok && lo < n {
        if a.cdf + a.weight as f64 > target {
            return Some(remainder(lo, a.cdf, a.weight, target, total));
        }
        if target < b.cdf {
            // cdf[lo + 1] <= target < cdf[hi]: one of lo + 1..hi.
            let i = lo + 1 + t.entry[lo + 2..hi + 1].partition_point(|e| e.cdf <= target);
            let e = t.entry[i];
            return Some(remainder(i, e.cdf, e.weight, target, total));
        }
        if hi < n && b.cdf + b.weight as f64 > target {
            return Some(remainder(hi, b.cdf, b.weight, target, total));
        }
    }
    // A bracket that rounding in the bucket index or zero weights at the
    // end spoil: the general search, between the guide entries when they
    // bracket the target, else over the whole table.
    let (lo, hi) = if lo_ok && (hi >= n || t.entry[hi + 1].cdf > target) {
        (lo, hi)
    } else {
        (0, n)
    };
    let mut i = (lo + t.entry[lo + 1..hi + 1].partition_point(|e| e.cdf <= target)).min(n - 1);
    while t.entry[i].weight == 0.0 && i > 0 {
        i -= 1;
    }
    while t.entry[i].weight == 0.0 {
        i += 1;
    }
    let e = t.entry[i];
    Some(remainder(i, e.cdf, e.weight, target, total))
}

/// Cell `i` (cumulative weight `cdf` below it, weight `w > 0`) holding
/// `target` of `total`: `(i, position of the target in the cell, w / total)`.
#[inline]
fn remainder(i: usize, cdf: f64, w: f32, target: f64, total: f64) -> (usize, f32, f32) {
    let w = w as f64;
    let frac = ((target - cdf) / w).clamp(0.0, 1.0 - f64::EPSILON / 2.0);
    let frac = (frac as f32).min(1.0 - f32::EPSILON / 2.0);
    (i, frac, (w / total) as f32)
}

/// A discrete distribution over `n` cells proportional to non-negative
/// weights, sampled with a reusable remainder.
#[derive(Clone, Debug, Default)]
pub struct Distribution1D {
    /// `n + 1` running sums (none for the default, empty distribution).
    entry: Vec<Entry>,
    guide: Vec<Guide>,
}

impl Distribution1D {
    /// The distribution of `weights` (negative and NaN weights count as 0).
    pub fn new(weights: &[f32]) -> Self {
        let weights: Vec<f32> = weights.iter().map(|&w| clean(w)).collect();
        let n = weights.len();
        let mut d = Distribution1D {
            entry: Vec::with_capacity(n + 1),
            guide: Vec::with_capacity(n + 1),
        };
        push_table(&weights, &mut d.entry, &mut d.guide);
        d
    }

    fn table(&self) -> Table<'_> {
        Table {
            entry: &self.entry,
            guide: &self.guide,
            total: self.total(),
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.entry.len().saturating_sub(1)
    }

    /// True when there are no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sum of the weights.
    pub fn total(&self) -> f64 {
        self.entry.last().map_or(0.0, |e| e.cdf)
    }

    /// Probability of cell `i` (0 when the total is 0).
    pub fn pmf(&self, i: usize) -> f32 {
        let t = self.total();
        if t > 0.0 {
            (self.entry[i].weight as f64 / t) as f32
        } else {
            0.0
        }
    }

    /// Prefetches the guide entry that [`Distribution1D::sample`] reads
    /// first for `u`.
    #[inline]
    pub fn prefetch(&self, u: f32) {
        let n = self.len();
        if n > 0 {
            // `invert`'s bucket.
            let k = (((u as f64).clamp(0.0, 1.0) * n as u32 as f64) as u32 as usize).min(n - 1);
            prefetch(&self.guide[k]);
        }
    }

    /// Chooses a cell with `u` in [0, 1): its index, the position of `u`
    /// within the cell's share of [0, 1) (a fresh uniform number) and its
    /// probability. Never returns a cell of zero weight when the total is
    /// positive. None when the total is 0.
    #[inline]
    pub fn sample(&self, u: f32) -> Option<(usize, f32, f32)> {
        if self.is_empty() {
            return None;
        }
        invert(self.table(), u)
    }
}

/// A piecewise-constant distribution over a `width × height` grid of cells
/// (row-major weights), sampled as a marginal over rows then a conditional
/// over columns. The rows' tables lie in one allocation each, row after row.
#[derive(Clone, Debug, Default)]
pub struct Distribution2D {
    width: usize,
    height: usize,
    /// `width + 1` entries per row.
    entry: Vec<Entry>,
    /// `width + 1` guide entries per row.
    guide: Vec<Guide>,
    /// Each row's sum (its last running sum), side by side.
    row_total: Vec<f64>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The distribution of `weights` (row-major, `width * height` long).
    pub fn new(weights: &[f32], width: usize, height: usize) -> Self {
        assert_eq!(weights.len(), width * height);
        let weights: Vec<f32> = weights.iter().map(|&w| clean(w)).collect();
        let mut entry = Vec::with_capacity((width + 1) * height);
        let mut guide = Vec::with_capacity((width + 1) * height);
        let mut row_total = Vec::with_capacity(height);
        for row in weights.chunks(width.max(1)).take(height) {
            push_table(row, &mut entry, &mut guide);
            row_total.push(entry.last().unwrap().cdf);
        }
        let totals: Vec<f32> = row_total.iter().map(|&t| t as f32).collect();
        Distribution2D {
            width,
            height,
            entry,
            guide,
            row_total,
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

    /// Row `j`'s table.
    fn row(&self, j: usize) -> Table<'_> {
        let s = self.width + 1;
        Table {
            entry: &self.entry[j * s..(j + 1) * s],
            guide: &self.guide[j * s..(j + 1) * s],
            total: self.row_total[j],
        }
    }

    /// Chooses a cell with `u` in [0, 1)²: (column, row), the position in
    /// the cell as fractions in [0, 1)², and the cell's probability. With a
    /// total of 0 every probability is 0 and the cell is (0, 0).
    pub fn sample(&self, u: Vec2) -> ((usize, usize), Vec2, f32) {
        let Some((j, fy, py)) = self.marginal.sample(u.y) else {
            return ((0, 0), u, 0.0);
        };
        let (i, fx, px) = invert(self.row(j), u.x).expect("row of positive weight");
        ((i, j), Vec2::new(fx, fy), px * py)
    }

    /// Prefetches the guide entry of the row that [`Distribution2D::sample`]
    /// chooses for `u` (the marginal's tables are small and cached; a row's
    /// guide entry, in a table of megabytes for an environment map, is not).
    #[inline]
    pub fn prefetch(&self, u: Vec2) {
        let Some((j, _, _)) = self.marginal.sample(u.y) else {
            return;
        };
        let n = self.width;
        // `invert`'s bucket.
        let k = (((u.x as f64).clamp(0.0, 1.0) * n as u32 as f64) as u32 as usize).min(n - 1);
        prefetch(&self.guide[j * (n + 1) + k]);
    }

    /// Probability of cell (`i`, `j`).
    pub fn pmf(&self, i: usize, j: usize) -> f32 {
        let t = self.total();
        if t > 0.0 {
            (self.entry[j * (self.width + 1) + i].weight as f64 / t) as f32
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
    fn reference(t: Table, u: f32) -> Option<(usize, f32, f32)> {
        let cdf: Vec<f64> = t.entry.iter().map(|e| e.cdf).collect();
        let weights: Vec<f32> = t.entry.iter().map(|e| e.weight).collect();
        let n = cdf.len() - 1;
        let total = cdf[n];
        assert_eq!(total.to_bits(), t.total.to_bits());
        if !(total > 0.0) {
            return None;
        }
        let target = (u as f64).clamp(0.0, 1.0) * total;
        let mut i = cdf[1..].partition_point(|&c| c <= target).min(n - 1);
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

    /// Uniform numbers, the ends, and the values on `t`'s cell boundaries
    /// (where the guide's bracket and the cell's bound meet).
    fn test_points(t: Table, rng: &mut Pcg32, count: usize) -> Vec<f32> {
        let mut us: Vec<f32> = (0..count).map(|_| rng.next_f32()).collect();
        us.extend([0.0, 1.0, 1.0 - f32::EPSILON, 0.5]);
        for e in t.entry.iter().take(200) {
            let u = (e.cdf / t.total) as f32;
            us.extend([
                u,
                f32::from_bits(u.to_bits().saturating_sub(1)),
                f32::from_bits(u.to_bits() + 1),
            ]);
        }
        us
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
            for u in test_points(d.table(), &mut rng, 20_000) {
                assert_eq!(d.sample(u), reference(d.table(), u), "u = {u}");
            }
        }
        assert!(Distribution1D::new(&[0.0, 0.0]).sample(0.3).is_none());
        assert!(Distribution1D::new(&[]).sample(0.3).is_none());
    }

    #[test]
    fn rows_find_the_binary_search_cell() {
        // Rows of a 2D table: smooth, with a sun, with zero runs, all zero.
        let (w, h) = (64, 5);
        let mut weights = vec![0.0f32; w * h];
        for i in 0..w {
            weights[i] = 1.0 + i as f32;
            weights[w + i] = if i == 20 { 1e6 } else { 1e-2 };
            weights[2 * w + i] = if i % 7 == 3 { 2.0 } else { 0.0 };
            weights[4 * w + i] = (i as f32 * 0.3).sin().max(0.0);
        }
        let d = Distribution2D::new(&weights, w, h);
        let mut rng = Pcg32::new(7, 2);
        for j in [0, 1, 2, 4] {
            let row = d.row(j);
            for u in test_points(row, &mut rng, 5000) {
                assert_eq!(invert(row, u), reference(row, u), "row {j}, u = {u}");
            }
        }
        assert!(invert(d.row(3), 0.5).is_none());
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
