//! SAH-optimal collapse of a binary BVH into `W`-wide nodes.
//!
//! The greedy collapse (open the largest child until a node has `W`) leaves
//! small, half-empty nodes at the bottom of the tree. Here a dynamic
//! program over the binary tree (Ylitie, Karras and Laine 2017, "Efficient
//! incoherent ray traversal on GPUs through compressed wide BVHs", §4.1)
//! chooses, for every binary node, whether it becomes a wide node, a leaf
//! (a whole small subtree merged into one run of packets) or is dissolved
//! into its parent's child list, so that the surface-area cost of the wide
//! tree is the least among all wide trees whose nodes are binary nodes:
//!
//! - `C(n, 1) = min(leaf(n), A(n)·c_node + D(n, W))`,
//! - `C(n, i) = min(C(n, 1), D(n, i))` for `i > 1` (n as at most `i` roots),
//! - `D(n, j) = min over k of C(left, k) + C(right, j − k)`,
//!
//! with `leaf(n) = A(n)·c_pair·⌈packets / 2⌉`: the 8-wide traversal tests a
//! leaf's packets of [`BLOCK`] triangles two at a time. A merged leaf holds
//! the subtree's primitives, which are contiguous in the binary tree's
//! order, padded to whole packets only once at its end.

use super::bvh::{Bvh, BLOCK};
use std::ops::Range;

/// Relative costs of the collapse's surface area heuristic.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CollapseCosts {
    /// Testing one wide node (all its children's boxes).
    pub(crate) node: f32,
    /// Testing one pair of triangle packets.
    pub(crate) pair: f32,
    /// Most packets in a leaf.
    pub(crate) max_packets: usize,
}

/// The collapse plan: what each binary node becomes.
pub(crate) struct Collapse<const W: usize> {
    /// `C(n, i + 1)`.
    cost: Vec<[f32; W]>,
    /// The `k` of `D(n, i + 1)`'s minimum (unused for `i = 0`).
    split: Vec<[u8; W]>,
    /// Bit `i`: `C(n, i + 1)` is `C(n, 1)` (n stays one root).
    whole: Vec<u8>,
    /// Bit 0: as one root, n is a leaf.
    leaf: Vec<bool>,
    /// First primitive (position in the binary order) and count.
    range: Vec<(u32, u32)>,
}

impl<const W: usize> Collapse<W> {
    /// Plans the collapse of `bvh` (which must not be empty).
    pub(crate) fn new(bvh: &Bvh, c: &CollapseCosts) -> Self {
        const { assert!(W >= 2 && W <= 8) };
        let n = bvh.nodes.len();
        let mut plan = Collapse {
            cost: vec![[0.0; W]; n],
            split: vec![[0; W]; n],
            whole: vec![0; n],
            leaf: vec![false; n],
            range: vec![(0, 0); n],
        };
        let leaf_cost = |area: f32, prims: u32| {
            let packets = (prims as usize).div_ceil(BLOCK);
            area * c.pair * packets.div_ceil(2) as f32
        };
        // Children follow their parent, so a reverse sweep sees them first.
        for i in (0..n).rev() {
            let node = &bvh.nodes[i];
            let area = node.bounds.surface_area().max(0.0);
            if node.count > 0 {
                plan.cost[i] = [leaf_cost(area, node.count as u32); W];
                plan.whole[i] = u8::MAX;
                plan.leaf[i] = true;
                plan.range[i] = (node.offset, node.count as u32);
                continue;
            }
            let (l, r) = (i + 1, node.offset as usize);
            let (cl, cr) = (plan.cost[l], plan.cost[r]);
            plan.range[i] = (plan.range[l].0, plan.range[l].1 + plan.range[r].1);
            // D(i, j) for j = 2..=W.
            let mut d = [f32::INFINITY; W];
            for j in 2..=W {
                for k in 1..j {
                    let s = cl[k - 1] + cr[j - k - 1];
                    if s < d[j - 1] {
                        d[j - 1] = s;
                        plan.split[i][j - 1] = k as u8;
                    }
                }
            }
            let prims = plan.range[i].1;
            let as_leaf = if (prims as usize).div_ceil(BLOCK) <= c.max_packets {
                leaf_cost(area, prims)
            } else {
                f32::INFINITY
            };
            let as_node = area * c.node + d[W - 1];
            plan.leaf[i] = as_leaf <= as_node;
            let one = as_leaf.min(as_node);
            plan.cost[i][0] = one;
            plan.whole[i] = 1;
            for j in 2..=W {
                if d[j - 1] < one {
                    plan.cost[i][j - 1] = d[j - 1];
                } else {
                    plan.cost[i][j - 1] = one;
                    plan.whole[i] |= 1 << (j - 1);
                }
            }
        }
        plan
    }

    /// True when binary node `n`, as a root of the wide tree, is a leaf.
    pub(crate) fn is_leaf(&self, n: usize) -> bool {
        self.leaf[n]
    }

    /// Positions (in the binary order) of the primitives under `n`.
    pub(crate) fn prims(&self, n: usize) -> Range<usize> {
        let (first, count) = self.range[n];
        first as usize..(first + count) as usize
    }

    /// The children of `n` as a wide node (`n` must not be a leaf): up to
    /// `W` binary nodes, left to right; returns them and their count.
    pub(crate) fn children(&self, bvh: &Bvh, n: usize) -> ([usize; W], usize) {
        let mut out = [0usize; W];
        let mut len = 0;
        let k = self.split[n][W - 1] as usize;
        self.roots(bvh, n + 1, k, &mut out, &mut len);
        self.roots(bvh, bvh.nodes[n].offset as usize, W - k, &mut out, &mut len);
        (out, len)
    }

    /// Appends the at most `i` roots that represent `n`.
    fn roots(&self, bvh: &Bvh, n: usize, i: usize, out: &mut [usize; W], len: &mut usize) {
        if self.whole[n] >> (i - 1) & 1 != 0 {
            out[*len] = n;
            *len += 1;
        } else {
            let k = self.split[n][i - 1] as usize;
            self.roots(bvh, n + 1, k, out, len);
            self.roots(bvh, bvh.nodes[n].offset as usize, i - k, out, len);
        }
    }

    /// The plan's cost of the whole tree (`C(root, 1)`).
    #[cfg(test)]
    pub(crate) fn total_cost(&self) -> f32 {
        self.cost[0][0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;
    use crate::sampling::pcg32::Pcg32;
    use glam::Vec3;

    fn random_boxes(n: usize, seed: u64) -> Vec<Aabb> {
        let mut rng = Pcg32::new(seed, 1);
        (0..n)
            .map(|_| {
                let p = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 10.0;
                let e = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 0.2;
                Aabb { min: p, max: p + e }
            })
            .collect()
    }

    const COSTS: CollapseCosts = CollapseCosts {
        node: 1.0,
        pair: 1.5,
        max_packets: 8,
    };

    /// Walks the plan: every primitive under exactly one leaf, every node
    /// with 2..=W children, each child's range inside its parent's.
    fn walk<const W: usize>(
        bvh: &Bvh,
        plan: &Collapse<W>,
        n: usize,
        seen: &mut [u32],
        fill: &mut (usize, usize),
    ) {
        if plan.is_leaf(n) {
            let r = plan.prims(n);
            assert!(r.len().div_ceil(BLOCK) <= COSTS.max_packets);
            for p in r {
                seen[p] += 1;
            }
            return;
        }
        let (kids, k) = plan.children(bvh, n);
        assert!((2..=W).contains(&k), "{k} children");
        fill.0 += 1;
        fill.1 += k;
        let parent = plan.prims(n);
        let mut next = parent.start;
        for &c in &kids[..k] {
            let r = plan.prims(c);
            // Children are disjoint, left to right, and cover the parent.
            assert_eq!(r.start, next);
            next = r.end;
            walk(bvh, plan, c, seen, fill);
        }
        assert_eq!(next, parent.end);
    }

    /// (nodes, children) of the greedy collapse below binary node `n`.
    fn greedy_fill(bvh: &Bvh, n: usize) -> (usize, usize) {
        if bvh.nodes[n].count > 0 {
            return (0, 0);
        }
        let (kids, k) = crate::geometry::bvh_wide::collapse_children::<8>(bvh, n);
        kids[..k].iter().fold((1, k), |acc, &c| {
            let f = greedy_fill(bvh, c);
            (acc.0 + f.0, acc.1 + f.1)
        })
    }

    #[test]
    fn collapse_covers_every_primitive_once_and_fills_nodes() {
        for (n, seed) in [(1usize, 1u64), (7, 2), (100, 3), (5000, 4)] {
            let bvh = Bvh::build(&random_boxes(n, seed));
            let plan = Collapse::<8>::new(&bvh, &COSTS);
            let mut seen = vec![0u32; n];
            let mut fill = (0, 0);
            walk(&bvh, &plan, 0, &mut seen, &mut fill);
            assert!(seen.iter().all(|&s| s == 1), "n = {n}");
            if n == 5000 {
                let mean = fill.1 as f64 / fill.0 as f64;
                let greedy = greedy_fill(&bvh, 0);
                let greedy = greedy.1 as f64 / greedy.0 as f64;
                // These scattered boxes split down to binary leaves of one
                // or two at the build's traversal cost of ¼, and the plan
                // keeps some of those apart: 5.1 children a node against
                // the greedy collapse's 4.3 (over 6.5, and 1 more than
                // greedy, at a cost of 1; the bunny's 8-wide tree has 6.7
                // children a node at ¼, 6.6 at 1).
                assert!(
                    mean > 5.0 && mean > greedy + 0.5,
                    "fill {mean}, greedy {greedy}"
                );
            }
        }
    }

    #[test]
    fn collapse_is_no_costlier_than_the_binary_tree() {
        // The binary tree itself (two children a node, the binary leaves)
        // is one of the wide trees the program chooses among.
        let bvh = Bvh::build(&random_boxes(3000, 9));
        let plan = Collapse::<8>::new(&bvh, &COSTS);
        let mut binary = 0.0f64;
        for node in &bvh.nodes {
            let a = node.bounds.surface_area() as f64;
            binary += if node.count > 0 {
                a * COSTS.pair as f64 * (node.count as usize).div_ceil(BLOCK).div_ceil(2) as f64
            } else {
                a * COSTS.node as f64
            };
        }
        let wide = plan.total_cost() as f64;
        assert!(wide <= binary * (1.0 + 1e-5), "{wide} > {binary}");
        assert!(wide < 0.8 * binary, "{wide} vs {binary}");
    }
}
