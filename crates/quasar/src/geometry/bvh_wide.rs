//! A 4-wide BVH collapsed from the binary binned-SAH tree, traversed with
//! SIMD box tests (four children at once, [`super::simd::F4`]).
//!
//! Collapse: starting from a binary node's two children, the child with
//! the largest surface area is replaced by its own two children until a
//! node has four (Wald et al. 2008, "Getting rid of packets"; the BVH4 of
//! Embree). Leaves own a run of *slots*, padded to whole packets of
//! [`BLOCK`] primitives, which the caller fills with its primitive data in
//! slot order (see [`WideBvh::slots`]).
//!
//! Nodes are 112 bytes: the six box planes of the four children as SoA
//! lanes, and four 32-bit child references (an interior node's index, or a
//! leaf's first packet, packet count and a flag for non-triangle
//! primitives). Closest-hit traversal visits the hit children nearest
//! first, keeps their entry distances on the stack and skips entries that
//! a closer hit has made unreachable; the any-hit query (`occluded`) needs
//! no ordering and stops at the first blocker. Nothing is allocated and no
//! call is dynamic on the per-ray path: the leaf test is a generic closure.

use super::aabb::Aabb;
use super::bvh::{Bvh, BLOCK, MAX_LEAF, SAH_DEPTH};
use super::ray::Ray;
use super::simd::F4;
use std::mem::MaybeUninit;
use std::ops::Range;

/// Children per node.
pub const WIDTH: usize = 4;
const LEAF: u32 = 1 << 31;
const ANALYTIC: u32 = 1 << 30;
const COUNT_SHIFT: u32 = 26;
const START_MASK: u32 = (1 << COUNT_SHIFT) - 1;
/// A leaf without packets (unused child lanes).
const EMPTY: u32 = LEAF;
/// The far end of a box slab is scaled up by 1 + 2 gamma(3) so that
/// rounding never misses a box a watertight triangle test would hit
/// (pbrt-v4 §6.8.2), as in [`Aabb::hit`].
const SLAB_SCALE: f32 = 1.0 + 2.0 * 3.0 * f32::EPSILON;
/// Stack entries: at most `WIDTH - 1` per level plus one, and the tree is
/// at most `SAH_DEPTH + 32` levels deep (see [`super::bvh`]).
const STACK: usize = 256;
const _: () = assert!((WIDTH - 1) * (SAH_DEPTH + 33) < STACK);
const _: () = assert!(MAX_LEAF.div_ceil(BLOCK) < 1 << (30 - COUNT_SHIFT));

#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
struct Node4 {
    /// min x, max x, min y, max y, min z, max z of the four children.
    planes: [[f32; 4]; 6],
    child: [u32; 4],
}

/// A leaf as the traversal hands it to the caller's test.
#[derive(Clone, Copy, Debug)]
pub struct Leaf(u32);

impl Leaf {
    /// The leaf's packets (slot `4 p + lane` is lane `lane` of packet `p`).
    #[inline(always)]
    pub fn packets(self) -> Range<usize> {
        let start = (self.0 & START_MASK) as usize;
        let count = ((self.0 & !(LEAF | ANALYTIC)) >> COUNT_SHIFT) as usize;
        start..start + count
    }

    /// True when some of the leaf's primitives are not triangles (as told
    /// to [`WideBvh::build`]).
    #[inline(always)]
    pub fn has_analytic(self) -> bool {
        self.0 & ANALYTIC != 0
    }
}

/// The 4-wide BVH.
#[derive(Clone, Debug)]
pub struct WideBvh {
    nodes: Vec<Node4>,
    root: u32,
    slots: Vec<u32>,
    bounds: Aabb,
}

impl Default for WideBvh {
    fn default() -> Self {
        WideBvh {
            nodes: Vec::new(),
            root: EMPTY,
            slots: Vec::new(),
            bounds: Aabb::EMPTY,
        }
    }
}

/// The per-ray constants of the slab test.
struct RayBoxes {
    o: [F4; 3],
    inv_d: [F4; 3],
    near: [usize; 3],
    far: [usize; 3],
}

impl RayBoxes {
    #[inline(always)]
    fn new(ray: &Ray) -> Self {
        let inv = ray.d.recip();
        // By the sign of 1/d, so that d = -0 (1/d = -inf) picks max as near.
        let neg = [inv.x < 0.0, inv.y < 0.0, inv.z < 0.0];
        RayBoxes {
            o: [F4::splat(ray.o.x), F4::splat(ray.o.y), F4::splat(ray.o.z)],
            inv_d: [F4::splat(inv.x), F4::splat(inv.y), F4::splat(inv.z)],
            near: std::array::from_fn(|a| 2 * a + neg[a] as usize),
            far: std::array::from_fn(|a| 2 * a + 1 - neg[a] as usize),
        }
    }

    /// Entry distances and the mask of children the ray meets in
    /// [0, t_max].
    #[inline(always)]
    fn hit(&self, node: &Node4, t_max: f32) -> (F4, u32) {
        let p = &node.planes;
        let slab = |i: usize, a: usize| (F4::load(&p[i]) - self.o[a]) * self.inv_d[a];
        let (nx, ny, nz) = (
            slab(self.near[0], 0),
            slab(self.near[1], 1),
            slab(self.near[2], 2),
        );
        let (fx, fy, fz) = (
            slab(self.far[0], 0),
            slab(self.far[1], 1),
            slab(self.far[2], 2),
        );
        // `a.max(b)` yields b when a is NaN (0 · ∞ on a slab the ray lies
        // in), so such a slab drops out, as in `Aabb::hit`.
        let t0 = nx.max(ny.max(nz.max(F4::splat(0.0))));
        let t1 = fx.min(fy.min(fz.min(F4::splat(t_max)))) * F4::splat(SLAB_SCALE);
        (t0, t0.le(t1).bits())
    }
}

impl WideBvh {
    /// Collapses a binary BVH; `analytic(i)` tells whether build primitive
    /// `i` is something other than a triangle, so that its leaf is flagged.
    ///
    /// # Panics
    /// With more than 2^28 primitives (the leaf references' range).
    pub fn build(bvh: &Bvh, analytic: impl Fn(u32) -> bool) -> WideBvh {
        let mut w = WideBvh {
            nodes: Vec::with_capacity(bvh.nodes.len() / 3 + 1),
            root: EMPTY,
            slots: Vec::with_capacity(bvh.order.len() + bvh.order.len() / 4),
            bounds: bvh.bounds(),
        };
        assert!(
            bvh.order.len() < (1 << 28),
            "WideBvh: at most 2^28 primitives"
        );
        if !bvh.nodes.is_empty() {
            w.root = w.collapse(bvh, 0, &analytic);
        }
        w
    }

    fn collapse(&mut self, bvh: &Bvh, index: usize, analytic: &impl Fn(u32) -> bool) -> u32 {
        let node = &bvh.nodes[index];
        if node.count > 0 {
            let start = self.slots.len();
            let prims =
                &bvh.order[node.offset as usize..node.offset as usize + node.count as usize];
            let has_analytic = prims.iter().any(|&p| analytic(p));
            self.slots.extend_from_slice(prims);
            let packets = prims.len().div_ceil(BLOCK);
            self.slots.resize(start + packets * BLOCK, u32::MAX);
            return LEAF
                | if has_analytic { ANALYTIC } else { 0 }
                | (packets as u32) << COUNT_SHIFT
                | (start / BLOCK) as u32;
        }
        let mut kids = [index + 1, node.offset as usize, 0, 0];
        let mut k = 2;
        while k < WIDTH {
            // Open the interior child with the largest surface area.
            let best = (0..k)
                .filter(|&i| bvh.nodes[kids[i]].count == 0)
                .max_by(|&a, &b| {
                    let (sa, sb) = (
                        bvh.nodes[kids[a]].bounds.surface_area(),
                        bvh.nodes[kids[b]].bounds.surface_area(),
                    );
                    sa.total_cmp(&sb)
                });
            let Some(i) = best else { break };
            let c = kids[i];
            kids[i] = c + 1;
            kids[k] = bvh.nodes[c].offset as usize;
            k += 1;
        }
        let me = self.nodes.len();
        self.nodes.push(Node4 {
            planes: [
                [f32::INFINITY; 4],
                [f32::NEG_INFINITY; 4],
                [f32::INFINITY; 4],
                [f32::NEG_INFINITY; 4],
                [f32::INFINITY; 4],
                [f32::NEG_INFINITY; 4],
            ],
            child: [EMPTY; 4],
        });
        for (lane, &kid) in kids[..k].iter().enumerate() {
            let b = bvh.nodes[kid].bounds;
            let r = self.collapse(bvh, kid, analytic);
            let n = &mut self.nodes[me];
            for a in 0..3 {
                n.planes[2 * a][lane] = b.min[a];
                n.planes[2 * a + 1][lane] = b.max[a];
            }
            n.child[lane] = r;
        }
        me as u32
    }

    /// Build primitive of each slot, leaf by leaf; `u32::MAX` pads a leaf to
    /// whole packets.
    pub fn slots(&self) -> &[u32] {
        &self.slots
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Bytes held by the nodes.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node4>()
    }

    /// The bounds of everything in the hierarchy.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Closest-hit traversal: `leaf(l, t_max)` tests the leaf's primitives
    /// against the ray limited to `t_max` and returns the new, shorter
    /// `t_max` when it found a closer hit (the caller keeps the hit).
    #[inline]
    pub fn intersect<F>(&self, ray: &Ray, mut leaf: F)
    where
        F: FnMut(Leaf, f32) -> Option<f32>,
    {
        if self.root == EMPTY {
            return;
        }
        let r = RayBoxes::new(ray);
        let mut t_max = ray.t_max;
        let mut stack = [const { MaybeUninit::<(u32, f32)>::uninit() }; STACK];
        let mut sp = 0usize;
        let mut cur = self.root;
        loop {
            if cur & LEAF == 0 {
                let node = &self.nodes[cur as usize];
                let (t0, mut m) = r.hit(node, t_max);
                if m != 0 {
                    let d = t0.to_array();
                    let i0 = m.trailing_zeros() as usize;
                    m &= m - 1;
                    if m == 0 {
                        cur = node.child[i0];
                        continue;
                    }
                    let i1 = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let mut a = (node.child[i0], d[i0]);
                    let mut b = (node.child[i1], d[i1]);
                    if b.1 < a.1 {
                        std::mem::swap(&mut a, &mut b);
                    }
                    if m == 0 {
                        stack[sp].write(b);
                        sp += 1;
                        cur = a.0;
                        continue;
                    }
                    // Three or four children: sort far to near, push all
                    // but the nearest.
                    let mut e = [b, a, (0, 0.0), (0, 0.0)];
                    let mut n = 2;
                    while m != 0 {
                        let i = m.trailing_zeros() as usize;
                        m &= m - 1;
                        let mut j = n;
                        let c = (node.child[i], d[i]);
                        while j > 0 && e[j - 1].1 < c.1 {
                            e[j] = e[j - 1];
                            j -= 1;
                        }
                        e[j] = c;
                        n += 1;
                    }
                    for &c in &e[..n - 1] {
                        stack[sp].write(c);
                        sp += 1;
                    }
                    cur = e[n - 1].0;
                    continue;
                }
            } else if let Some(t) = leaf(Leaf(cur), t_max) {
                t_max = t;
            }
            // Pop the next entry a closer hit has not ruled out.
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                // SAFETY: entries below `sp` were written before.
                let (c, d) = unsafe { stack[sp].assume_init() };
                if d <= t_max * SLAB_SCALE {
                    cur = c;
                    break;
                }
            }
        }
    }

    /// Any-hit traversal: true as soon as `leaf(l, t_max)` reports a
    /// blocker among a leaf's primitives.
    #[inline]
    pub fn occluded<F>(&self, ray: &Ray, mut leaf: F) -> bool
    where
        F: FnMut(Leaf, f32) -> bool,
    {
        if self.root == EMPTY {
            return false;
        }
        let r = RayBoxes::new(ray);
        let mut stack = [const { MaybeUninit::<u32>::uninit() }; STACK];
        let mut sp = 0usize;
        let mut cur = self.root;
        loop {
            if cur & LEAF == 0 {
                let node = &self.nodes[cur as usize];
                let (_, mut m) = r.hit(node, ray.t_max);
                if m != 0 {
                    let first = m.trailing_zeros() as usize;
                    m &= m - 1;
                    while m != 0 {
                        stack[sp].write(node.child[m.trailing_zeros() as usize]);
                        sp += 1;
                        m &= m - 1;
                    }
                    cur = node.child[first];
                    continue;
                }
            } else if leaf(Leaf(cur), ray.t_max) {
                return true;
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            // SAFETY: entries below `sp` were written before.
            cur = unsafe { stack[sp].assume_init() };
        }
    }
}
