//! Density-compensated splatting, for films whose pixels have different
//! sample counts (adaptive sampling).
//!
//! A splatted pixel is Σ f L / Σ f over the samples in its footprint
//! ([`super::splat`]). When the neighbouring pixels have `n_p` samples
//! each, that ratio weights each neighbour by its sample density, so a
//! pixel next to a densely sampled one leans towards it: on the Cornell box
//! with spheres, adaptive sampling puts few samples on the flat, bright
//! light and many on the noisy ceiling beside it, and the plainly splatted
//! image came out 0.59 % too dark, nearly all of it at the light's edge.
//! Weighting every sample of pixel `p` by the reciprocal of its final
//! density, `1 / n_p`, removes that: pixel `q` is
//!
//! `Σ_p (1/n_p) Σ_{s ∈ p} f(q − x_s) L_s  /  Σ_p (1/n_p) Σ_{s ∈ p} f(q − x_s)`,
//!
//! which is the ordinary splat where all `n_p` are equal. Because `n_p` is
//! known only when sampling stops, each source pixel keeps its own splat
//! sums for every pixel of its footprint, `(2m + 1)²` cells of four f32
//! (m the splat margin: 400 bytes per pixel for Mitsuba's gaussian), and
//! [`CompensatedSplats::resolve`] weights them at the end.
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use quasar::film::{compensated_splat::CompensatedSplats, splat::SplatKernel, Filter};
//! let k = SplatKernel::new(&Filter::parse("tent").unwrap());
//! let mut film = CompensatedSplats::new(3, 1, &k);
//! let mut block = film.empty_block();
//! // Pixel 0 (bright) has one sample, pixel 1 (dark) has three.
//! film.splat(&k, &mut block, (0, 0), Vec2::new(0.9, 0.5), Vec3::ONE);
//! film.add_block((0, 0), &block);
//! for _ in 0..3 {
//!     let mut block = film.empty_block();
//!     film.splat(&k, &mut block, (1, 0), Vec2::new(1.1, 0.5), Vec3::ZERO);
//!     film.add_block((1, 0), &block);
//! }
//! let pixels = film.resolve(&[1, 3, 0]);
//! // The two samples are 0.4 and 0.6 from pixel 0's centre: the tent's
//! // weights there decide, whatever the counts (about 0.6 and 0.4; the
//! // kernel is Mitsuba's 31-step staircase of the tent).
//! let (a, b) = (k.eval_1d(0.4), k.eval_1d(0.6));
//! assert!((a - 0.6).abs() < 0.02 && (b - 0.4).abs() < 0.02);
//! assert!((pixels[0].mean().x - a / (a + b)).abs() < 1e-6);
//! ```

use super::splat::{margin_of_radius, SplatKernel, SplatStats, MAX_FOOTPRINT};
use super::to_fixed;
use glam::{Vec2, Vec3};

/// Each pixel's splats into its footprint, weighted by `1 / n_p` on
/// [`CompensatedSplats::resolve`].
#[derive(Clone, Debug)]
pub struct CompensatedSplats {
    width: usize,
    height: usize,
    margin: usize,
    /// `(2m + 1)²` cells (R, G, B, weight) per source pixel, row-major by
    /// offset `(dx, dy) ∈ [−m, m]²`.
    cells: Vec<[f32; 4]>,
}

impl CompensatedSplats {
    /// An empty `width × height` film for `kernel`.
    pub fn new(width: usize, height: usize, kernel: &SplatKernel) -> Self {
        let margin = margin_of_radius(kernel.radius()) as usize;
        let k = 2 * margin + 1;
        CompensatedSplats {
            width,
            height,
            margin,
            cells: vec![[0.0; 4]; width * height * k * k],
        }
    }

    /// Cells of one source pixel's block, `(2m + 1)²`.
    pub fn block_len(&self) -> usize {
        (2 * self.margin + 1) * (2 * self.margin + 1)
    }

    /// A zeroed block of one source pixel's cells, in f64, to splat a
    /// round's samples into.
    pub fn empty_block(&self) -> Vec<[f64; 4]> {
        vec![[0.0; 4]; self.block_len()]
    }

    /// Splats radiance `l` at film position `pos` (pixels), a sample of
    /// source pixel `p`, into `block`.
    #[inline]
    pub fn splat(
        &self,
        kernel: &SplatKernel,
        block: &mut [[f64; 4]],
        p: (u32, u32),
        pos: Vec2,
        l: Vec3,
    ) {
        let m = self.margin as i64;
        let k = 2 * self.margin + 1;
        let axis = |q0: u32, x: f32, n: usize, w: &mut [f32]| {
            for (j, wj) in w.iter_mut().enumerate() {
                let q = q0 as i64 + j as i64 - m;
                *wj = if q < 0 || q >= n as i64 {
                    0.0
                } else {
                    kernel.eval_1d(q as f32 + 0.5 - x)
                };
            }
        };
        let mut wx = [0f32; MAX_FOOTPRINT];
        let mut wy = [0f32; MAX_FOOTPRINT];
        axis(p.0, pos.x, self.width, &mut wx[..k]);
        axis(p.1, pos.y, self.height, &mut wy[..k]);
        for (j, &fy) in wy[..k].iter().enumerate() {
            if fy == 0.0 {
                continue;
            }
            for (i, &fx) in wx[..k].iter().enumerate() {
                let f = fx * fy;
                let c = &mut block[j * k + i];
                c[0] += (f * l.x) as f64;
                c[1] += (f * l.y) as f64;
                c[2] += (f * l.z) as f64;
                c[3] += f as f64;
            }
        }
    }

    /// Adds a block of splats of source pixel `p`. Each pixel's blocks
    /// must arrive in the same order in every run (the adaptive loop adds
    /// one per round) for the f32 sums to be reproducible.
    pub fn add_block(&mut self, p: (u32, u32), block: &[[f64; 4]]) {
        let n = self.block_len();
        let i = (p.1 as usize * self.width + p.0 as usize) * n;
        for (c, b) in self.cells[i..i + n].iter_mut().zip(block) {
            for (c, &b) in c.iter_mut().zip(b) {
                *c += b as f32;
            }
        }
    }

    /// The film's splat sums with every source pixel `p` weighted by
    /// `1 / counts[p]` (pixels without samples add nothing).
    pub fn resolve(&self, counts: &[u64]) -> Vec<SplatStats> {
        let (w, h) = (self.width, self.height);
        let m = self.margin as i64;
        let k = 2 * self.margin + 1;
        let n = self.block_len();
        let mut acc = vec![[0f64; 4]; w * h];
        for py in 0..h {
            for px in 0..w {
                let src = py * w + px;
                if counts[src] == 0 {
                    continue;
                }
                let inv = 1.0 / counts[src] as f64;
                let block = &self.cells[src * n..(src + 1) * n];
                for j in 0..k {
                    let qy = py as i64 + j as i64 - m;
                    if qy < 0 || qy >= h as i64 {
                        continue;
                    }
                    for i in 0..k {
                        let qx = px as i64 + i as i64 - m;
                        if qx < 0 || qx >= w as i64 {
                            continue;
                        }
                        let a = &mut acc[qy as usize * w + qx as usize];
                        for (a, &c) in a.iter_mut().zip(&block[j * k + i]) {
                            *a += c as f64 * inv;
                        }
                    }
                }
            }
        }
        acc.iter()
            .map(|a| SplatStats {
                sum: [to_fixed(a[0]), to_fixed(a[1]), to_fixed(a[2])],
                weight: to_fixed(a[3]),
            })
            .collect()
    }
}
