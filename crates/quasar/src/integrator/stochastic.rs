//! `stochastic`: stochastic ray tracing with a branching factor (Cook et
//! al. 1984; the lecture's "shoot B rays at every hit"): at each of the
//! first K surface interactions the path splits into B branches, each with
//! its own light sample and its own BSDF-sampled ray, weighted 1/B; beyond
//! depth K every branch continues as a single path. A camera sample thus
//! traces up to B^K paths. B = 1 is the path tracer, sample for sample.
//!
//! | parameter | type | default |
//! |---|---|---|
//! | `branching` | integer | 2: branches per vertex (B) |
//! | `branch_depth` | integer | 1: vertices that branch (K); B^K ≤ 4096 |
//! | … | | every parameter of [`super::path`] |
//!
//! Dimensions (DESIGN.md invariant 2, fixed budget): the tree has
//! n_d = B^min(d, K) vertices at depth d; every branch leaving a depth-d
//! vertex owns one 7-dimension bounce block, numbered level by level:
//! branch e (0 ≤ e < n_{d+1}) of depth d uses the block starting at
//! `CAMERA + 7 (Σ_{i<d} n_{i+1} + e)`. Branch c of vertex v is e = v B + c.
//! For B = 1 this is `dims::bounce(d)`, the path tracer's layout.
//!
//! ```
//! use quasar::integrator::stochastic::Branching;
//! use quasar::sampling::dims;
//! let path = Branching { factor: 1, depth: 3 };
//! assert_eq!(path.block(4, 0), dims::bounce(4));
//! let tree = Branching { factor: 2, depth: 2 };
//! // depth 0: branches 0, 1; depth 1: branches 0..4; then 4 per depth.
//! assert_eq!(tree.block(1, 0), dims::bounce(2));
//! assert_eq!(tree.block(2, 3), dims::CAMERA + dims::PER_BOUNCE * (2 + 4 + 3));
//! ```

use super::path::PathIntegrator;
use super::Counters;
use crate::geometry::Ray;
use crate::sampling::{dims, SampleStream};
use crate::scene::light::LightContext;
use crate::scene::Scene;
use glam::Vec3;

/// Largest number of leaves (B^K) a tree may have.
pub const MAX_LEAVES: u64 = 4096;

/// The shape of the tree a camera sample traces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Branching {
    /// Branches per branching vertex (B ≥ 1).
    pub factor: u32,
    /// Number of branching depths (K).
    pub depth: u32,
}

impl Branching {
    /// No branching: a path.
    pub const NONE: Branching = Branching {
        factor: 1,
        depth: 0,
    };

    /// Branches leaving a vertex at `depth` (0 = first hit).
    #[inline]
    pub fn branches_at(&self, depth: u32) -> u32 {
        if depth < self.depth {
            self.factor
        } else {
            1
        }
    }

    /// Vertices at depth `d` of the tree: B^min(d, K).
    #[inline]
    fn vertices(&self, d: u32) -> u64 {
        (self.factor as u64).pow(d.min(self.depth))
    }

    /// First dimension of branch `edge` leaving depth `depth`.
    #[inline]
    pub fn block(&self, depth: u32, edge: u32) -> u32 {
        if self.factor == 1 {
            return dims::bounce(depth);
        }
        self.tree_block(depth, edge)
    }

    /// [`Self::block`] in a tree (factor above 1), kept out of line so
    /// that a path's case inlines.
    fn tree_block(&self, depth: u32, edge: u32) -> u32 {
        // Σ_{i<d} n_{i+1}: a geometric series up to K, then n_K per depth.
        let k = self.depth;
        let b = self.factor as u64;
        let before: u64 = if depth <= k {
            (1..=depth as u64).map(|i| b.pow(i as u32)).sum()
        } else {
            (1..=k as u64).map(|i| b.pow(i as u32)).sum::<u64>()
                + (depth - k) as u64 * self.vertices(k)
        };
        let block = dims::CAMERA as u64 + dims::PER_BOUNCE as u64 * (before + edge as u64);
        block.min(u32::MAX as u64 - dims::PER_BOUNCE as u64) as u32
    }

    /// Checks 1 ≤ B and B^K ≤ [`MAX_LEAVES`].
    pub fn validate(&self) -> Result<(), String> {
        if self.factor == 0 {
            return Err("the branching factor must be at least 1".into());
        }
        let leaves = (self.factor as u64).checked_pow(self.depth);
        if leaves.is_none_or(|n| n > MAX_LEAVES) {
            return Err(format!(
                "branching {}^{} = more than {MAX_LEAVES} paths per camera sample",
                self.factor, self.depth
            ));
        }
        Ok(())
    }
}

/// Settings of the stochastic ray tracer: the path tracer's, and the tree.
#[derive(Clone, Debug)]
pub struct StochasticIntegrator {
    /// Everything but the branching.
    pub path: PathIntegrator,
    /// The tree.
    pub branching: Branching,
}

impl Default for StochasticIntegrator {
    fn default() -> Self {
        StochasticIntegrator {
            path: PathIntegrator::default(),
            branching: Branching {
                factor: 2,
                depth: 1,
            },
        }
    }
}

impl StochasticIntegrator {
    /// One tree's estimate of the radiance arriving along `ray`.
    pub fn radiance(
        &self,
        scene: &Scene,
        lights: &LightContext,
        ray: Ray,
        stream: &mut SampleStream,
        counters: &mut Counters,
    ) -> Vec3 {
        self.path
            .radiance_branching(scene, lights, ray, stream, counters, self.branching)
    }
}
