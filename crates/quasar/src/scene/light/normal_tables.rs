//! Environment-map sampling tables for receivers of known normal: the
//! map's light samples at a reflecting surface follow the map times the
//! clamped cosine to the surface normal, approximately, instead of the map
//! alone.
//!
//! Every reflected-radiance integral at a point of normal `n` has the
//! factor `max(0, n · ω)`; a map sampled by its luminance alone sends
//! about half its samples below the horizon, where they count nothing, and
//! spreads the rest without regard to the cosine. Product sampling of the
//! map and the cosine (Clarberg, Jarosz, Akenine-Möller and Jensen 2005)
//! removes both. Here the product is tabulated once per cell of normals:
//!
//! - the map's bilinear patches are grouped into blocks (at most 64 × 32);
//! - the unit sphere of normals is cut into [`CELLS`] cells by the
//!   octahedral map (an `R × R` grid, `R` = [`RESOLUTION`]);
//! - cell `k`'s table chooses block `b` with probability proportional to
//!   `W_b c_k(b)`, `W_b` the block's share of the map's sampled luminance
//!   and `c_k(b)` the largest cosine between the cell's centre normal and
//!   a direction of the block; within the block, the patch and the point
//!   follow the map as before.
//!
//! The density is then the map's own density times a per-block ratio,
//! `c_k(b) / Σ_b' (W_b' c_k(b')) · Σ_b' W_b'`, so evaluating it for MIS is
//! the map's lookup and one more read. Where a table's density is zero
//! (blocks wholly below the cell normal's horizon) BSDF sampling alone
//! estimates the integral with MIS weight 1: the estimator is unbiased for
//! any table, and a point whose normal lies near its cell's edge only
//! loses a little of the gain. Where the map gains little (a smooth sky
//! whose light above its mean lies high up) the tables cost more time than
//! they save, so the scene builds them only where the variance they remove
//! ([`BlockGrid::removable_variance`]) is large enough.
//!
//! Trade-offs: 256 tables of 2,048 blocks take about 19 MB whatever the
//! map's size (512 blocks: 5 MB, and 6–7 % more relMSE on the
//! matpreviews); each sample reads one more table entry and the block's
//! own table, and more samples pass the horizon and trace their shadow ray
//! (14 % more rays on matpreview): the matpreviews take 13–16 % more time
//! on 2 threads, and their relMSE falls by 39 % and 49 % at 32 spp
//! (`docs/performance.md`, round 14).
//!
//! ```
//! use glam::Vec3;
//! use quasar::scene::light::normal_tables::{octahedral_cell, cell_normal, CELLS};
//! let k = octahedral_cell(Vec3::Z);
//! assert!(k < CELLS && cell_normal(k).dot(Vec3::Z) > 0.98);
//! assert_ne!(octahedral_cell(-Vec3::Z), k);
//! ```

use crate::sampling::distribution::Distribution1D;
use glam::{DVec3, Mat3, Vec2, Vec3};

/// Cells per side of the octahedral grid of normals.
pub const RESOLUTION: usize = 16;
/// Cells of normals, each with its own table.
pub const CELLS: usize = RESOLUTION * RESOLUTION;
/// Most blocks across and down the map's patches.
const BLOCKS_X: usize = 64;
const BLOCKS_Y: usize = 32;

/// The octahedral cell (`0..CELLS`) of unit normal `n` (Praun and Hoppe
/// 2003's octahedral map: the L1-normalized vector, its lower half folded
/// over the diagonals).
#[inline]
pub fn octahedral_cell(n: Vec3) -> usize {
    let l1 = n.x.abs() + n.y.abs() + n.z.abs();
    let (mut x, mut y) = (n.x / l1, n.y / l1);
    if n.z < 0.0 {
        let (ax, ay) = (x.abs(), y.abs());
        x = (1.0 - ay).copysign(x);
        y = (1.0 - ax).copysign(y);
    }
    let r = RESOLUTION as f32;
    // NaN converts to 0: a degenerate normal gets cell 0 (any table is
    // unbiased).
    let i = (((x + 1.0) * 0.5 * r) as usize).min(RESOLUTION - 1);
    let j = (((y + 1.0) * 0.5 * r) as usize).min(RESOLUTION - 1);
    j * RESOLUTION + i
}

/// The unit normal at the centre of octahedral cell `k`.
pub fn cell_normal(k: usize) -> Vec3 {
    let r = RESOLUTION as f64;
    let x = ((k % RESOLUTION) as f64 + 0.5) / r * 2.0 - 1.0;
    let y = ((k / RESOLUTION) as f64 + 0.5) / r * 2.0 - 1.0;
    let z = 1.0 - x.abs() - y.abs();
    let (x, y) = if z < 0.0 {
        ((1.0 - y.abs()).copysign(x), (1.0 - x.abs()).copysign(y))
    } else {
        (x, y)
    };
    DVec3::new(x, y, z).normalize().as_vec3()
}

/// One cell's table: the choice of a block and each block's density ratio.
#[derive(Clone, Debug)]
pub struct NormalTable {
    choice: Distribution1D,
    ratio: Vec<f32>,
}

/// The tables of every cell of normals over one map's patches.
#[derive(Clone, Debug)]
pub struct NormalTables {
    /// Blocks across and down.
    bw: usize,
    /// First patch column and row of each block (and one past the last).
    col0: Vec<usize>,
    row0: Vec<usize>,
    /// The block of each patch column and row.
    col_block: Vec<u32>,
    row_block: Vec<u32>,
    /// Each block's patches (row-major) distributed as the map's weights,
    /// with the block's width: one table, so that a sample reads one or
    /// two cache lines of it (a 2D table, marginal and rows apart, reads
    /// four or five).
    blocks: Vec<(Distribution1D, u32)>,
    tables: Vec<NormalTable>,
}

/// A map's patches grouped into blocks, with what the tables need of each.
pub struct BlockGrid {
    bw: usize,
    col0: Vec<usize>,
    row0: Vec<usize>,
    /// Per block: its patches' sampling weights (row-major) and width.
    weights: Vec<(Vec<f32>, usize)>,
    /// Per block: the sum of its sampling weights, of its full luminance
    /// weights, its centre direction (world) and angular radius.
    mass: Vec<f64>,
    full: Vec<f64>,
    cone: Vec<(DVec3, f64)>,
}

impl BlockGrid {
    /// The blocks of a map of `width × rows` patches of sampling weights
    /// `weights` and luminance weights `full` (both row-major, luminance
    /// times solid angle), patch (i, j) spanning φ from `2π (i + ½) / width`
    /// to `2π (i + 1½) / width` and θ from `π j / rows` to `π (j + 1) / rows`
    /// in the map's frame, turned to the world by `to_world`.
    pub fn new(weights: &[f32], full: &[f32], width: usize, rows: usize, to_world: Mat3) -> Self {
        let (bw, bh) = (BLOCKS_X.min(width), BLOCKS_Y.min(rows));
        let col0: Vec<usize> = (0..=bw).map(|c| c * width / bw).collect();
        let row0: Vec<usize> = (0..=bh).map(|r| r * rows / bh).collect();
        let to_world = to_world.as_dmat3();
        let dir = |phi: f64, theta: f64| {
            let (s, c) = phi.sin_cos();
            to_world * DVec3::new(s * theta.sin(), theta.cos(), -c * theta.sin())
        };
        let mut grid = BlockGrid {
            bw,
            col0: col0.clone(),
            row0: row0.clone(),
            weights: Vec::with_capacity(bw * bh),
            mass: Vec::with_capacity(bw * bh),
            full: Vec::with_capacity(bw * bh),
            cone: Vec::with_capacity(bw * bh),
        };
        let (pi, wf, rf) = (std::f64::consts::PI, width as f64, rows as f64);
        for r in 0..bh {
            for c in 0..bw {
                let (i0, i1, j0, j1) = (col0[c], col0[c + 1], row0[r], row0[r + 1]);
                let cells = |v: &[f32]| -> Vec<f32> {
                    (j0..j1)
                        .flat_map(|j| (i0..i1).map(move |i| j * width + i))
                        .map(|k| v[k].max(0.0))
                        .collect()
                };
                let w = cells(weights);
                grid.mass.push(w.iter().map(|&x| x as f64).sum());
                grid.full.push(cells(full).iter().map(|&x| x as f64).sum());
                grid.weights.push((w, i1 - i0));
                let phi = |i: usize| 2.0 * pi * (i as f64 + 0.5) / wf;
                let (phi0, phi1) = (phi(i0), phi(i1));
                let (th0, th1) = (pi * j0 as f64 / rf, pi * j1 as f64 / rf);
                let centre = dir(0.5 * (phi0 + phi1), 0.5 * (th0 + th1)).normalize();
                // The largest angle to the centre over a grid on the block
                // (its corners and edges among them), with a margin.
                let mut radius = 0.0f64;
                for a in 0..=4 {
                    for b in 0..=4 {
                        let p = dir(
                            phi0 + (phi1 - phi0) * a as f64 / 4.0,
                            th0 + (th1 - th0) * b as f64 / 4.0,
                        );
                        radius = radius.max(p.normalize().dot(centre).clamp(-1.0, 1.0).acos());
                    }
                }
                grid.cone.push((centre, radius * 1.05 + 1e-3));
            }
        }
        grid
    }

    /// The variance that sampling by the map times the cosine to `n`
    /// removes from the light samples' estimate of the irradiance at a
    /// point of normal `n`, relative to the irradiance squared, from the
    /// blocks' sums (their centres' cosines): `(I Σ W c² − (Σ W c)²) / E²`,
    /// `W` the blocks' sampling weights, `I` their sum, `E = Σ F c` the
    /// irradiance by the full luminance `F`. It ignores occlusion and BSDF
    /// sampling, which share the rest; 0 where the map sends nothing.
    pub fn removable_variance(&self, n: Vec3) -> f64 {
        let n = n.as_dvec3();
        let (mut i, mut wc, mut wcc, mut e) = (0.0, 0.0, 0.0, 0.0);
        for ((&w, &f), &(centre, _)) in self.mass.iter().zip(&self.full).zip(&self.cone) {
            let c = n.dot(centre).max(0.0);
            i += w;
            wc += w * c;
            wcc += w * c * c;
            e += f * c;
        }
        if e > 0.0 {
            ((i * wcc - wc * wc) / (e * e)).max(0.0)
        } else {
            0.0
        }
    }

    /// [`BlockGrid::removable_variance`] averaged over the cells of normals.
    pub fn mean_removable_variance(&self) -> f64 {
        (0..CELLS)
            .map(|k| self.removable_variance(cell_normal(k)))
            .sum::<f64>()
            / CELLS as f64
    }
}

impl NormalTables {
    /// The tables of the blocks of `grid`; None where its weights are all
    /// zero.
    pub fn new(grid: BlockGrid) -> Option<Self> {
        let width = *grid.col0.last().expect("a column");
        let rows = *grid.row0.last().expect("a row");
        let bw = grid.bw;
        let bh = grid.row0.len() - 1;
        let mut col_block = vec![0u32; width];
        for c in 0..bw {
            col_block[grid.col0[c]..grid.col0[c + 1]].fill(c as u32);
        }
        let mut row_block = vec![0u32; rows];
        for r in 0..bh {
            row_block[grid.row0[r]..grid.row0[r + 1]].fill(r as u32);
        }
        let total: f64 = grid.mass.iter().sum();
        if !(total > 0.0) {
            return None;
        }
        let pi = std::f64::consts::PI;
        let tables = (0..CELLS)
            .map(|k| {
                let n = cell_normal(k).as_dvec3();
                let bound: Vec<f64> = grid
                    .cone
                    .iter()
                    .map(|&(centre, radius)| {
                        let a = n.dot(centre).clamp(-1.0, 1.0).acos() - radius;
                        if a <= 0.0 {
                            1.0
                        } else if a >= 0.5 * pi {
                            0.0
                        } else {
                            a.cos()
                        }
                    })
                    .collect();
                let weighted: Vec<f64> = bound.iter().zip(&grid.mass).map(|(c, m)| c * m).collect();
                let z = weighted.iter().sum::<f64>() / total;
                let w32: Vec<f32> = weighted.iter().map(|&x| x as f32).collect();
                // A block whose weight rounds to 0 in f32 is never chosen:
                // its density is 0 too.
                let ratio = bound
                    .iter()
                    .zip(&w32)
                    .map(|(&c, &w)| {
                        if z > 0.0 && w > 0.0 {
                            (c / z) as f32
                        } else {
                            0.0
                        }
                    })
                    .collect();
                NormalTable {
                    choice: Distribution1D::new(&w32),
                    ratio,
                }
            })
            .collect();
        let blocks = grid
            .weights
            .iter()
            .map(|(w, bw)| (Distribution1D::new(w), *bw as u32))
            .collect();
        Some(NormalTables {
            bw,
            col0: grid.col0,
            row0: grid.row0,
            col_block,
            row_block,
            blocks,
            tables,
        })
    }

    /// Cell `k`'s table.
    #[inline]
    pub fn table(&self, k: usize) -> &NormalTable {
        &self.tables[k]
    }

    /// The block of patch (`i`, `j`).
    #[inline]
    fn block(&self, i: usize, j: usize) -> usize {
        self.row_block[j] as usize * self.bw + self.col_block[i] as usize
    }

    /// The ratio of `t`'s density to the map's at a point of patch
    /// (`i`, `j`).
    #[inline]
    pub fn ratio(&self, t: &NormalTable, i: usize, j: usize) -> f32 {
        t.ratio[self.block(i, j)]
    }

    /// Prefetches the entry of `t`'s block choice that `u` reads first.
    #[inline]
    pub fn prefetch(&self, t: &NormalTable, u: Vec2) {
        t.choice.prefetch(u.x);
    }

    /// Chooses `t`'s block for `u` and prefetches the entry of the block's
    /// table that [`NormalTables::sample`] then reads (the second of a
    /// batch's passes: the choice's entry was prefetched in the first).
    #[inline]
    pub fn prefetch_block(&self, t: &NormalTable, u: Vec2) {
        if let Some((b, _, _)) = t.choice.sample(u.x) {
            self.blocks[b].0.prefetch(u.y);
        }
    }

    /// The patch that `t` chooses with `u`: (column, row), the position in
    /// it, and the ratio of `t`'s density to the map's there (0 where `t`
    /// samples nothing).
    #[inline]
    pub fn sample(&self, t: &NormalTable, u: Vec2) -> ((usize, usize), Vec2, f32) {
        let Some((b, ux, _)) = t.choice.sample(u.x) else {
            return ((0, 0), u, 0.0);
        };
        let (block, bw) = &self.blocks[b];
        let Some((k, uy, _)) = block.sample(u.y) else {
            return ((0, 0), u, 0.0);
        };
        let (i, j) = (k % *bw as usize, k / *bw as usize);
        let (c, r) = (b % self.bw, b / self.bw);
        (
            (self.col0[c] + i, self.row0[r] + j),
            Vec2::new(ux, uy),
            t.ratio[b],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cell_normal_lies_in_its_cell() {
        for k in 0..CELLS {
            let n = cell_normal(k);
            assert!((n.length() - 1.0).abs() < 1e-6);
            assert_eq!(octahedral_cell(n), k, "cell {k}: {n}");
        }
        // The poles and the axes fall in cells whose normal is near them.
        for n in [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z] {
            assert!(cell_normal(octahedral_cell(n)).dot(n) > 0.95, "{n}");
        }
    }

    #[test]
    fn removable_variance_is_that_of_uniform_sampling_on_a_constant_map() {
        // A constant map sampled uniformly over the sphere estimates the
        // irradiance π L with relative variance 4π · (2π/3) / π² − 1 = 5/3,
        // all of which the cosine removes.
        let (w, rows) = (256, 128);
        let weights: Vec<f32> = (0..rows)
            .flat_map(|j| {
                let (t0, t1) = (
                    std::f64::consts::PI * j as f64 / rows as f64,
                    std::f64::consts::PI * (j + 1) as f64 / rows as f64,
                );
                let omega = (t0.cos() - t1.cos()) * 2.0 * std::f64::consts::PI / w as f64;
                std::iter::repeat_n(omega as f32, w)
            })
            .collect();
        let grid = BlockGrid::new(&weights, &weights, w, rows, Mat3::IDENTITY);
        for n in [Vec3::Y, Vec3::new(0.3, -0.5, 0.81).normalize()] {
            let v = grid.removable_variance(n);
            assert!((v - 5.0 / 3.0).abs() < 0.05, "{n}: {v}");
        }
        let tables = NormalTables::new(grid).expect("light");
        // Where a block faces the normal head on (c = 1) the density is
        // 4π / π = 4 times the map's uniform one for the exact cosine
        // (its mean over the sphere is ¼), a little less with the blocks'
        // bounds, which exceed the cosine.
        let t = tables.table(octahedral_cell(Vec3::Y));
        let top = tables.ratio(t, 0, 0);
        assert!(top > 3.0 && top < 4.0, "{top}");
        assert_eq!(tables.ratio(t, 0, rows - 1), 0.0);
    }
}
