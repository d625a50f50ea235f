//! An 8-wide BVH traversed with AVX2 (x86-64 CPUs that have it; the
//! 4-wide SSE2 hierarchy of [`super::bvh_wide`] is the fallback).
//!
//! The binary tree is collapsed by the SAH-optimal dynamic program of
//! `geometry/wide_collapse.rs` (Ylitie et al. 2017): it fills the nodes
//! (bunny: 2,135 nodes of 6.6 children, where the greedy collapse of the
//! 4-wide layout gave 4,310) and merges small bottom subtrees into leaves
//! of up to eight packets, their cost counted in pairs of packets. Nodes
//! are 224 bytes: the six box planes of the eight children as one AVX
//! register each and eight 32-bit child references (the leaf references
//! of [`super::bvh_wide::Leaf`]). The slab test is one fused
//! multiply-add a plane, made conservative per ray (see `RayBoxes`).
//!
//! The traversal functions are `#[target_feature(enable = "avx2,fma")]`
//! with the leaf test inlined: a leaf's triangle packets are tested two at
//! a time on eight lanes ([`TrianglePacket::closest_hit_pair`]), the same
//! lane-wise watertight test as the 4-wide path, so hits are bit-identical
//! to the scalar test. Closest-hit traversal sorts the hit children by
//! entry distance (distance bits and child index in one `u64`, which
//! orders as the distance since distances are non-negative), pushes all
//! but the nearest and skips stack entries a closer hit has put out of
//! reach. On large meshes (see `PREFETCH_MIN_PRIMITIVES`), whose nodes and
//! packets miss the caches, the traversal prefetches the nodes and the
//! leaf packets of all the children a ray meets as soon as their parent's
//! box test is done, so that their cache misses overlap with the work on
//! the nearest child instead of following one another (1.1M triangles:
//! incoherent and shadow rays about a quarter faster; on the bunny, whose
//! data stays in the caches, the prefetches only cost time, so it
//! traverses without). Nothing is allocated and nothing is called
//! dynamically per ray; only the rare leaves holding analytic shapes call
//! back into the caller.

use super::aabb::Aabb;
use super::bvh::{Bvh, SAH_DEPTH};
use super::bvh_wide::{
    make_leaf_of, Leaf, PrimKind, Quads, EMPTY, LEAF, MAX_LEAF_PACKETS, QUAD_HIT, SLAB_SCALE,
};
use super::ray::Ray;
use super::simd::Lanes;
use super::simd8::F8;
use super::triangle::RayShear;
use super::triangle_packet::{PacketRay, TrianglePacket, LANES};
use super::wide_collapse::{Collapse, CollapseCosts};
use glam::{Vec2, Vec3A};
use std::mem::MaybeUninit;

/// The collapse's costs, in units of one node test: a pair of packets
/// (the watertight test on eight lanes) costs about one and a half node
/// tests; the instruction counts per ray hardly move between 1 and 4.
const COSTS: CollapseCosts = CollapseCosts {
    node: 1.0,
    pair: 1.5,
    max_packets: 8,
};
const _: () = assert!(COSTS.max_packets <= MAX_LEAF_PACKETS);

/// Children per node.
pub const WIDTH: usize = 8;
/// Stack entries: at most `WIDTH - 1` per level plus one; a collapsed
/// level consumes at least one binary level, and the binary tree is at
/// most `SAH_DEPTH + 32` levels deep.
const STACK: usize = (WIDTH - 1) * (SAH_DEPTH + 33) + 1;

#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
struct Node8 {
    /// min x, max x, min y, max y, min z, max z of the eight children.
    planes: [[f32; 8]; 6],
    child: [u32; 8],
}

/// The 8-wide node hierarchy (the leaves' slots live in the caller's
/// [`super::WideBvh`]).
#[derive(Clone, Debug)]
pub(crate) struct Bvh8 {
    nodes: Vec<Node8>,
    root: u32,
    /// Traverse with software prefetching (large hierarchies, see
    /// [`PREFETCH_MIN_PRIMITIVES`]).
    prefetch: bool,
}

/// Hierarchies over at least this many primitives (about 9 MB of triangle
/// packets, four times a core's L2 cache) are traversed with software
/// prefetching; below it, where the data stays in the caches, the prefetch
/// instructions only cost time.
const PREFETCH_MIN_PRIMITIVES: usize = 1 << 18;

/// Bytes of one row of [`Node8::planes`].
const ROW: usize = 4 * WIDTH;

/// Largest `|1/d|` the slab test uses (see [`RayBoxes::new`]).
const MAX_INV_D: f32 = 1.8e19; // about 2^64

/// The per-ray constants of the slab test.
///
/// The slab distances are one fused multiply-add each, `t = p · (1/d) −
/// o · (1/d)`, instead of the `(p − o) · (1/d)` of the 4-wide layout. The
/// product is exact inside the FMA, so besides the final rounding (a
/// relative error, covered with the reciprocal's by [`SLAB_SCALE`]) the
/// only error is the rounding of `o · (1/d)`, at most `2^-24 |o / d|`.
/// The constant is moved by four times that bound, up for the near planes
/// and down for the far planes, so the computed near distance is at most
/// the exact one times `1 + 2^-23`, the far one at least the exact one
/// times `1 - 2^-23` (`1/d` rounded included), and the test, with the
/// same [`SLAB_SCALE`], never misses a box the exact ray meets (the bound
/// the 4-wide test keeps too). `|1/d|` is clamped to [`MAX_INV_D`] (a zero
/// component would give `∞ − ∞`); with the shift's floor of
/// `2^-22 · |1/d|` (world units: `2^-22`, the `max(|o|, 1)` below) that
/// still holds for distances under about `10^12`.
struct RayBoxes {
    inv_d: [F8; 3],
    /// `−(o · 1/d)` moved down (near planes) and up (far planes).
    near_c: [F8; 3],
    far_c: [F8; 3],
    /// Byte offsets in `Node8::planes` of the near planes (x, y, z) and
    /// then the far planes.
    rows: &'static [usize; 6],
}

/// [`RayBoxes::rows`] by the sign bits of `1/d` (bit `a`: axis `a`
/// negative, where the max plane is the near one): a table, cheaper than
/// the bit arithmetic per ray.
const PLANE_ROWS: [[usize; 6]; 8] = {
    let mut t = [[0; 6]; 8];
    let mut m = 0;
    while m < 8 {
        let mut a = 0;
        while a < 3 {
            let neg = (m >> a) & 1;
            t[m][a] = ROW * (2 * a + neg);
            t[m][3 + a] = ROW * (2 * a + 1 - neg);
            a += 1;
        }
        m += 1;
    }
    t
};

impl RayBoxes {
    /// # Safety
    /// The CPU must have AVX2.
    #[inline(always)]
    unsafe fn new(ray: &Ray) -> Self {
        let inv = Vec3A::from(ray.d).recip();
        // By the sign of 1/d, so that d = -0 (1/d = -inf) picks max as near.
        // (The sign bit: it differs from `1/d < 0` only where 1/d is -0 or
        // NaN, where both planes give the same distances, ±0 or NaN.)
        let neg = inv.is_negative_bitmask() as usize & 7;
        let inv = inv.clamp(Vec3A::splat(-MAX_INV_D), Vec3A::splat(MAX_INV_D));
        let o = Vec3A::from(ray.o);
        let q = o * inv;
        let slack = Vec3A::splat(2.0 * f32::EPSILON) * inv.abs() * o.abs().max(Vec3A::ONE);
        let (nc, fc) = (-q - slack, slack - q);
        let s3 = |v: Vec3A| [F8::splat(v.x), F8::splat(v.y), F8::splat(v.z)];
        RayBoxes {
            inv_d: s3(inv),
            near_c: s3(nc),
            far_c: s3(fc),
            // SAFETY: `neg < 8`.
            rows: unsafe { PLANE_ROWS.get_unchecked(neg) },
        }
    }

    /// Entry distances and the mask of children the ray meets in
    /// [0, t_max], conservatively.
    #[inline(always)]
    fn hit(&self, node: &Node8, t_max: f32) -> (F8, u32) {
        let p = node.planes.as_ptr() as *const u8;
        // SAFETY: `self` holds `F8`s, so the CPU has AVX2; the offsets are
        // those of rows of `planes`.
        let ld = |off: usize| unsafe { F8::load(&*(p.add(off) as *const [f32; 8])) };
        let splat = |x: f32| unsafe { F8::splat(x) };
        let near = |a: usize| ld(self.rows[a]).mul_add(self.inv_d[a], self.near_c[a]);
        let far = |a: usize| ld(self.rows[3 + a]).mul_add(self.inv_d[a], self.far_c[a]);
        let (nx, ny, nz) = (near(0), near(1), near(2));
        let (fx, fy, fz) = (far(0), far(1), far(2));
        let t0 = nx.max(ny.max(nz.max(splat(0.0))));
        let t1 = fx.min(fy.min(fz.min(splat(t_max)))) * splat(SLAB_SCALE);
        (t0, t0.le(t1).bits())
    }
}

/// A stack entry: the entry distance's bits above the child reference.
#[inline(always)]
fn entry(d: f32, child: u32) -> u64 {
    (d.to_bits() as u64) << 32 | child as u64
}

#[inline(always)]
fn entry_distance(e: u64) -> f32 {
    f32::from_bits((e >> 32) as u32)
}

/// The nearest of the hit children `m` (entry distances `t0`), the others
/// pushed far to near.
///
/// Packets `p` and `p + 1` of a leaf ending at `end`, the second an empty
/// packet where the leaf has an odd count (the leaf tests take pairs).
///
/// # Safety
/// `p < end <= packets.len()`.
#[inline(always)]
unsafe fn packet_pair(packets: &[TrianglePacket], p: usize, end: usize) -> [&TrianglePacket; 2] {
    let second = if p + 1 < end {
        packets.get_unchecked(p + 1)
    } else {
        &TrianglePacket::EMPTY
    };
    [packets.get_unchecked(p), second]
}

/// # Safety
/// `stack` must have room for `WIDTH - 1` more entries above `sp`.
#[inline(always)]
unsafe fn descend(
    node: &Node8,
    t0: F8,
    mut m: u32,
    stack: &mut [MaybeUninit<u64>; STACK],
    sp: &mut usize,
) -> u32 {
    let i0 = m.trailing_zeros() as usize;
    m &= m - 1;
    if m == 0 {
        return node.child[i0];
    }
    let d = t0.to_array();
    let i1 = m.trailing_zeros() as usize;
    m &= m - 1;
    let mut a = entry(d[i0], node.child[i0]);
    let mut b = entry(d[i1], node.child[i1]);
    if b < a {
        std::mem::swap(&mut a, &mut b);
    }
    stack.get_unchecked_mut(*sp).write(b);
    *sp += 1;
    if m == 0 {
        return a as u32;
    }
    // Three or more: insertion-sort them onto the stack, far to near, and
    // take the nearest off the top.
    let base = *sp - 1;
    stack.get_unchecked_mut(*sp).write(a);
    *sp += 1;
    while m != 0 {
        let i = m.trailing_zeros() as usize;
        m &= m - 1;
        let c = entry(d[i], node.child[i]);
        let mut j = *sp;
        // SAFETY: entries base..sp were written above.
        while j > base && stack.get_unchecked(j - 1).assume_init() < c {
            *stack.get_unchecked_mut(j) = *stack.get_unchecked(j - 1);
            j -= 1;
        }
        stack.get_unchecked_mut(j).write(c);
        *sp += 1;
    }
    *sp -= 1;
    stack.get_unchecked(*sp).assume_init() as u32
}

/// [`descend`] for the any-hit query, whose answer does not depend on the
/// order: the nearest hit child is next, as in [`descend`], the others are
/// pushed unsorted (the same order where two children are hit, the most
/// common case; a full sort costs more than it saves here).
///
/// # Safety
/// `stack` must have room for `WIDTH - 1` more entries above `sp`.
#[inline(always)]
unsafe fn descend_any(
    node: &Node8,
    t0: F8,
    mut m: u32,
    stack: &mut [MaybeUninit<u64>; STACK],
    sp: &mut usize,
) -> u32 {
    let mut near = m.trailing_zeros() as usize;
    m &= m - 1;
    if m == 0 {
        return *node.child.get_unchecked(near);
    }
    let d = t0.to_array();
    while m != 0 {
        let mut i = m.trailing_zeros() as usize;
        m &= m - 1;
        if d.get_unchecked(i) < d.get_unchecked(near) {
            std::mem::swap(&mut i, &mut near);
        }
        stack
            .get_unchecked_mut(*sp)
            .write(*node.child.get_unchecked(i) as u64);
        *sp += 1;
    }
    *node.child.get_unchecked(near)
}

/// Asks the cache for the cache lines holding the `bytes` bytes at `p` (a
/// hint: it never faults, whatever the address).
#[inline(always)]
fn prefetch<T>(p: *const T, bytes: usize) {
    use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
    let p = p as *const i8;
    // From the start of `p`'s line to the line of its last byte.
    let skew = p as usize & 63;
    let mut off = 0;
    while off < bytes + skew {
        // SAFETY: a prefetch is a hint that reads nothing and never faults
        // (SSE, in the x86-64 baseline); `wrapping_add`/`wrapping_sub`
        // keep the pointer arithmetic defined.
        unsafe { _mm_prefetch(p.wrapping_add(off).wrapping_sub(skew), _MM_HINT_T0) };
        off += 64;
    }
}

impl Bvh8 {
    /// Prefetches what the children of `node` in mask `m` reference: the
    /// node, or the leaf's packets (at most `COSTS.max_packets`).
    #[inline(always)]
    fn prefetch_children(&self, node: &Node8, mut m: u32, packets: &[TrianglePacket]) {
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            // SAFETY: `i < 8`.
            let c = unsafe { *node.child.get_unchecked(i) };
            if c & LEAF == 0 {
                let n = self.nodes.as_ptr().wrapping_add(c as usize);
                prefetch(n, std::mem::size_of::<Node8>());
            } else {
                let r = Leaf(c).packets();
                prefetch(
                    packets.as_ptr().wrapping_add(r.start),
                    r.len() * std::mem::size_of::<TrianglePacket>(),
                );
            }
        }
    }

    /// Collapses a binary BVH, appending the leaves' slots to `slots`.
    pub(crate) fn build(
        bvh: &Bvh,
        slots: &mut Vec<u32>,
        analytic: &impl Fn(u32) -> PrimKind,
    ) -> Bvh8 {
        let mut w = Bvh8 {
            nodes: Vec::with_capacity(bvh.nodes.len() / 10 + 1),
            root: EMPTY,
            prefetch: bvh.order.len() >= PREFETCH_MIN_PRIMITIVES,
        };
        if !bvh.nodes.is_empty() {
            let plan = Collapse::<WIDTH>::new(bvh, &COSTS);
            w.root = w.collapse(bvh, &plan, 0, slots, analytic);
        }
        w
    }

    fn collapse(
        &mut self,
        bvh: &Bvh,
        plan: &Collapse<WIDTH>,
        index: usize,
        slots: &mut Vec<u32>,
        analytic: &impl Fn(u32) -> PrimKind,
    ) -> u32 {
        if plan.is_leaf(index) {
            return make_leaf_of(bvh, plan.prims(index), slots, analytic, true);
        }
        let (kids, k) = plan.children(bvh, index);
        let me = self.nodes.len();
        self.nodes.push(Node8 {
            planes: [
                [f32::INFINITY; 8],
                [f32::NEG_INFINITY; 8],
                [f32::INFINITY; 8],
                [f32::NEG_INFINITY; 8],
                [f32::INFINITY; 8],
                [f32::NEG_INFINITY; 8],
            ],
            child: [EMPTY; 8],
        });
        for (lane, &kid) in kids[..k].iter().enumerate() {
            let b: Aabb = bvh.nodes[kid].bounds;
            let r = self.collapse(bvh, plan, kid, slots, analytic);
            let n = &mut self.nodes[me];
            for a in 0..3 {
                n.planes[2 * a][lane] = b.min[a];
                n.planes[2 * a + 1][lane] = b.max[a];
            }
            n.child[lane] = r;
        }
        me as u32
    }

    /// Mean number of children of the interior nodes.
    pub(crate) fn mean_fill(&self) -> f64 {
        let kids: usize = self
            .nodes
            .iter()
            .map(|n| n.child.iter().filter(|&&c| c != EMPTY).count())
            .sum();
        kids as f64 / self.nodes.len().max(1) as f64
    }

    /// True when the traversal prefetches (see [`PREFETCH_MIN_PRIMITIVES`]).
    pub(crate) fn prefetches(&self) -> bool {
        self.prefetch
    }

    /// Number of nodes.
    pub(crate) fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Bytes held by the nodes.
    pub(crate) fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node8>()
    }

    /// The closest hit `(slot, t, barycentrics)` among the triangles of
    /// `packets` and what `analytic(leaf, t_max)` finds in leaves holding
    /// analytic shapes.
    ///
    /// # Safety
    /// The CPU must have AVX2 and FMA, and `packets` must be those of the
    /// leaves this hierarchy was built with (the slots of
    /// [`Bvh8::build`], in packets of four).
    #[target_feature(enable = "avx2,fma")]
    pub(crate) unsafe fn closest_hit<const TRIANGLES: bool, const QUADS: bool, S, F>(
        &self,
        ray: &Ray,
        shear: S,
        packets: &[TrianglePacket],
        quads: &Quads,
        analytic: F,
    ) -> Option<(usize, f32, Vec2)>
    where
        S: Fn() -> RayShear,
        F: FnMut(Leaf, f32) -> Option<(usize, f32, Vec2)>,
    {
        // Made here, not by the caller: its set-up then inlines, and a
        // hierarchy without triangles makes none.
        let shear = &if TRIANGLES { shear() } else { RayShear::UNUSED };
        if self.prefetch {
            self.closest_hit_with::<true, TRIANGLES, QUADS, F>(ray, shear, packets, quads, analytic)
        } else {
            self.closest_hit_with::<false, TRIANGLES, QUADS, F>(
                ray, shear, packets, quads, analytic,
            )
        }
    }

    /// [`Bvh8::closest_hit`], prefetching where `PREFETCH`.
    ///
    /// # Safety
    /// As for [`Bvh8::closest_hit`].
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn closest_hit_with<const PREFETCH: bool, const TRIANGLES: bool, const QUADS: bool, F>(
        &self,
        ray: &Ray,
        shear: &RayShear,
        packets: &[TrianglePacket],
        quads: &Quads,
        mut analytic: F,
    ) -> Option<(usize, f32, Vec2)>
    where
        F: FnMut(Leaf, f32) -> Option<(usize, f32, Vec2)>,
    {
        if self.root == EMPTY {
            return None;
        }
        let r = RayBoxes::new(ray);
        // Without triangles the broadcast is unused, and optimized away.
        let pray = PacketRay::<F8>::broadcast(shear);
        let mut t_max = ray.t_max;
        // The best hit's slot (`NONE`: none yet), its t being `t_max`:
        // plain locals, which stay in registers, where an `Option` would
        // live in the return slot and be copied in and out of every leaf.
        const NONE: usize = usize::MAX;
        let (mut best, mut best_c) = (NONE, Vec2::ZERO);
        let mut stack = [const { MaybeUninit::<u64>::uninit() }; STACK];
        let mut sp = 0usize;
        let mut cur = self.root;
        loop {
            if cur & LEAF == 0 {
                // SAFETY: interior references are indices `collapse` pushed.
                let node = self.nodes.get_unchecked(cur as usize);
                let (t0, m) = r.hit(node, t_max);
                if m != 0 {
                    if PREFETCH {
                        self.prefetch_children(node, m, packets);
                    }
                    cur = descend(node, t0, m, &mut stack, &mut sp);
                    continue;
                }
            } else {
                let leaf = Leaf(cur);
                // Without parallelograms every leaf holding analytic shapes
                // alone is rare: its NaN packets are tested as before.
                let (range, quad_range) = if QUADS {
                    leaf.split(&quads.index)
                } else {
                    (leaf.packets(), 0..0)
                };
                let mut p = range.start;
                while TRIANGLES && p < range.end {
                    // SAFETY: leaf ranges lie in `packets` (the contract).
                    let pair = packet_pair(packets, p, range.end);
                    if let Some((lane, t, c)) =
                        TrianglePacket::closest_hit_pair(pair, &pray, shear, t_max)
                    {
                        t_max = t;
                        (best, best_c) = (p * LANES + lane, c);
                    }
                    p += 2;
                }
                if QUADS {
                    let range = quad_range;
                    let mut p = range.start;
                    while p < range.end {
                        // SAFETY: `p` is an even offset into the leaf's
                        // parallelogram packets (`Quads::pairs`).
                        if let Some((lane, t, u, v)) = quads.pair(p).closest(ray, t_max) {
                            t_max = t;
                            (best, best_c) = ((p * LANES + lane) | QUAD_HIT, Vec2::new(u, v));
                        }
                        p += 2;
                    }
                }
                if leaf.has_analytic() {
                    if let Some((slot, t, c)) = analytic(leaf, t_max) {
                        t_max = t;
                        (best, best_c) = (slot, c);
                    }
                }
            }
            // Pop the next entry a closer hit has not ruled out.
            loop {
                if sp == 0 {
                    return (best != NONE).then_some((best, t_max, best_c));
                }
                sp -= 1;
                // SAFETY: entries below `sp` were written before.
                let e = stack.get_unchecked(sp).assume_init();
                if entry_distance(e) <= t_max * SLAB_SCALE {
                    cur = e as u32;
                    break;
                }
            }
        }
    }

    /// True as soon as a triangle of `packets`, or `analytic(leaf, t_max)`
    /// in a leaf holding analytic shapes, blocks the ray.
    ///
    /// # Safety
    /// The CPU must have AVX2 and FMA, and `packets` must be those of the
    /// leaves this hierarchy was built with (the slots of
    /// [`Bvh8::build`], in packets of four).
    #[target_feature(enable = "avx2,fma")]
    pub(crate) unsafe fn occluded<const TRIANGLES: bool, const QUADS: bool, S, F>(
        &self,
        ray: &Ray,
        shear: S,
        packets: &[TrianglePacket],
        quads: &Quads,
        analytic: F,
    ) -> bool
    where
        S: Fn() -> RayShear,
        F: FnMut(Leaf, f32) -> bool,
    {
        // As in `closest_hit`.
        let shear = &if TRIANGLES { shear() } else { RayShear::UNUSED };
        if self.prefetch {
            self.occluded_with::<true, TRIANGLES, QUADS, F>(ray, shear, packets, quads, analytic)
        } else {
            self.occluded_with::<false, TRIANGLES, QUADS, F>(ray, shear, packets, quads, analytic)
        }
    }

    /// [`Bvh8::occluded`], prefetching where `PREFETCH`.
    ///
    /// # Safety
    /// As for [`Bvh8::occluded`].
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn occluded_with<const PREFETCH: bool, const TRIANGLES: bool, const QUADS: bool, F>(
        &self,
        ray: &Ray,
        shear: &RayShear,
        packets: &[TrianglePacket],
        quads: &Quads,
        mut analytic: F,
    ) -> bool
    where
        F: FnMut(Leaf, f32) -> bool,
    {
        if self.root == EMPTY {
            return false;
        }
        let r = RayBoxes::new(ray);
        // As in `closest_hit_with`.
        let pray = PacketRay::<F8>::broadcast(shear);
        let t_max = ray.t_max;
        let mut stack = [const { MaybeUninit::<u64>::uninit() }; STACK];
        let mut sp = 0usize;
        let mut cur = self.root;
        loop {
            if cur & LEAF == 0 {
                // SAFETY: interior references are indices `collapse` pushed.
                let node = self.nodes.get_unchecked(cur as usize);
                let (t0, m) = r.hit(node, t_max);
                if m != 0 {
                    if PREFETCH {
                        self.prefetch_children(node, m, packets);
                    }
                    cur = descend_any(node, t0, m, &mut stack, &mut sp);
                    continue;
                }
            } else {
                let leaf = Leaf(cur);
                // Without parallelograms every leaf holding analytic shapes
                // alone is rare: its NaN packets are tested as before.
                let (range, quad_range) = if QUADS {
                    leaf.split(&quads.index)
                } else {
                    (leaf.packets(), 0..0)
                };
                let mut p = range.start;
                while TRIANGLES && p < range.end {
                    // SAFETY: leaf ranges lie in `packets` (the contract).
                    let pair = packet_pair(packets, p, range.end);
                    if TrianglePacket::any_hit_pair(pair, &pray, shear, t_max) {
                        return true;
                    }
                    p += 2;
                }
                if QUADS {
                    let range = quad_range;
                    let mut p = range.start;
                    while p < range.end {
                        // SAFETY: as in `closest_hit_with`.
                        if quads.pair(p).any(ray, t_max) {
                            return true;
                        }
                        p += 2;
                    }
                }
                if leaf.has_analytic() && analytic(leaf, t_max) {
                    return true;
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            // SAFETY: entries below `sp` were written before.
            cur = stack.get_unchecked(sp).assume_init() as u32;
        }
    }
}
