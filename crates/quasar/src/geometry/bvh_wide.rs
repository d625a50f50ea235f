//! Wide BVHs collapsed from the binary binned-SAH tree, traversed with
//! SIMD box tests, and the triangle packets of their leaves.
//!
//! Two node layouts, chosen once when the hierarchy is built
//! ([`BvhWidth`]): 4-wide nodes tested with [`super::simd::F4`] (SSE2, the
//! x86-64 baseline; plain arrays on other targets), and on x86-64 CPUs with
//! AVX2 the 8-wide nodes of [`super::bvh8`]. Both are built from the same
//! binary tree and give the same hits.
//!
//! Collapse: starting from a binary node's two children, the child with
//! the largest surface area is replaced by its own two children until a
//! node has four (Wald et al. 2008, "Getting rid of packets"; the BVH4 of
//! Embree). Leaves own a run of *slots*, padded to whole packets of
//! `BLOCK` (4) primitives ([`WideBvh::slots`]); the triangles of the slots
//! are stored as [`TrianglePacket`]s in slot order.
//!
//! 4-wide nodes are 112 bytes: the six box planes of the four children as
//! SoA lanes, and four 32-bit child references (an interior node's index,
//! or a leaf's first packet, packet count and a flag for non-triangle
//! primitives). Closest-hit traversal visits the hit children nearest
//! first, keeps their entry distances on the stack and skips entries that
//! a closer hit has made unreachable; the any-hit query (`occluded`) needs
//! no ordering and stops at the first blocker. Nothing is allocated and no
//! call is dynamic on the per-ray path; only leaves holding analytic
//! shapes call back into the caller.
//!
//! ```
//! use glam::Vec3;
//! use quasar::geometry::bvh_wide::{BvhWidth, WideBvh};
//! use quasar::geometry::triangle::RayShear;
//! use quasar::geometry::{Aabb, Bvh, Ray};
//!
//! let tris = [[Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)]];
//! let boxes: Vec<Aabb> = tris.iter().map(|t| t.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p))).collect();
//! let binary = Bvh::build(&boxes);
//! for width in [BvhWidth::Four, BvhWidth::fastest()] {
//!     let bvh = WideBvh::build(&binary, width, |p| Some(tris[p as usize]));
//!     let ray = Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::new(0.0, 0.0, -1.0));
//!     let shear = RayShear::new(ray.o, ray.d);
//!     let (slot, t, _) = bvh.closest_hit(&ray, &shear, |_, _| None).unwrap();
//!     assert_eq!((bvh.slots()[slot], t), (0, 5.0));
//!     assert!(bvh.occluded(&ray, &shear, |_, _| false));
//! }
//! ```

use super::aabb::Aabb;
use super::bvh::{Bvh, BLOCK, MAX_LEAF, SAH_DEPTH};
#[cfg(target_arch = "x86_64")]
use super::bvh8::Bvh8;
#[cfg(target_arch = "x86_64")]
use super::parallelogram::ParallelogramPair;
use super::parallelogram::{Parallelogram, ParallelogramPacket};
use super::ray::Ray;
use super::simd::F4;
use super::triangle::RayShear;
use super::triangle_packet::{PacketRay, TrianglePacket, LANES};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::mem::MaybeUninit;
use std::ops::Range;

/// Children per 4-wide node.
pub const WIDTH: usize = 4;
pub(crate) const LEAF: u32 = 1 << 31;
const ANALYTIC: u32 = 1 << 30;
/// The leaf holds no triangle: its packets' triangle tests are skipped.
const NO_TRIANGLES: u32 = 1 << 29;
/// The leaf holds parallelograms ([`Quads`]).
const QUADS: u32 = 1 << 28;
const COUNT_SHIFT: u32 = 24;
const START_MASK: u32 = (1 << COUNT_SHIFT) - 1;
/// A leaf without packets (unused child lanes).
pub(crate) const EMPTY: u32 = LEAF;
/// The far end of a box slab is scaled up by 1 + 2 gamma(3) so that
/// rounding never misses a box a watertight triangle test would hit
/// (pbrt-v4 §6.8.2), as in [`Aabb::hit`].
pub(crate) const SLAB_SCALE: f32 = 1.0 + 2.0 * 3.0 * f32::EPSILON;
/// Stack entries: at most `WIDTH - 1` per level plus one, and the tree is
/// at most `SAH_DEPTH + 32` levels deep (see [`super::bvh`]).
const STACK: usize = 256;
const _: () = assert!((WIDTH - 1) * (SAH_DEPTH + 33) < STACK);
// A leaf that mixes parallelograms with other primitives takes a packet
// more (see `make_leaf_of`).
const _: () = assert!(MAX_LEAF.div_ceil(BLOCK) + 1 < 1 << (28 - COUNT_SHIFT));
/// Most packets a leaf reference holds.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) const MAX_LEAF_PACKETS: usize = (1 << (28 - COUNT_SHIFT)) - 1;
/// Set in the slot a closest-hit query returns when the hit is a
/// parallelogram's; its coordinates are then the parallelogram's `(u, v)`
/// ([`super::parallelogram::Parallelogram::triangle_coords`] turns them into
/// a triangle's barycentrics).
pub const QUAD_HIT: usize = 1 << (usize::BITS - 2);

/// The parallelograms of the leaves that hold some: per triangle packet,
/// the index of its parallelogram packet (the same slots; `u32::MAX` where
/// none of its lanes is a parallelogram).
///
/// In an 8-wide BVH every leaf's parallelogram packets come in pairs (an
/// odd run is padded with an empty packet), and `pairs[k]` holds packets
/// `2 k` and `2 k + 1` as eight lanes (the traversal's loads), which are
/// then all it keeps: `packets` is emptied.
#[derive(Clone, Debug, Default)]
pub(crate) struct Quads {
    pub(crate) index: Vec<u32>,
    pub(crate) packets: Vec<ParallelogramPacket>,
    #[cfg(target_arch = "x86_64")]
    pub(crate) pairs: Vec<ParallelogramPair>,
}

impl Quads {
    /// Packet `p`'s parallelograms, or the empty packet (a 4-wide BVH).
    ///
    /// # Safety
    /// `p` must be a packet of the hierarchy.
    #[inline(always)]
    pub(crate) unsafe fn packet(&self, p: usize) -> &ParallelogramPacket {
        match self.packets.get(*self.index.get_unchecked(p) as usize) {
            Some(q) => q,
            None => &ParallelogramPacket::EMPTY,
        }
    }

    /// The pair of packets `p` and `p + 1`, where `p` is an even offset into
    /// a leaf's parallelogram packets of an 8-wide BVH.
    ///
    /// # Safety
    /// As stated.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(crate) unsafe fn pair(&self, p: usize) -> &ParallelogramPair {
        let k = *self.index.get_unchecked(p);
        debug_assert!(k.is_multiple_of(2), "packet {p} starts no pair");
        self.pairs.get_unchecked((k >> 1) as usize)
    }

    /// True when the hierarchy holds parallelograms.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(crate) fn any(&self) -> bool {
        !self.index.is_empty()
    }
}
const _: () = assert!(BLOCK == LANES);

#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub(crate) struct Node4 {
    /// min x, max x, min y, max y, min z, max z of the four children.
    planes: [[f32; 4]; 6],
    child: [u32; 4],
}

/// A leaf as the traversal hands it to the caller's test.
#[derive(Clone, Copy, Debug)]
pub struct Leaf(pub(crate) u32);

impl Leaf {
    /// The leaf's packets (slot `4 p + lane` is lane `lane` of packet `p`).
    #[inline(always)]
    pub fn packets(self) -> Range<usize> {
        let start = (self.0 & START_MASK) as usize;
        let count = ((self.0 & !(LEAF | ANALYTIC | NO_TRIANGLES | QUADS)) >> COUNT_SHIFT) as usize;
        start..start + count
    }

    /// The packets whose triangles the traversal tests: none where the
    /// leaf holds only analytic primitives.
    #[inline(always)]
    pub fn triangle_packets(self) -> Range<usize> {
        let r = self.packets();
        if self.0 & NO_TRIANGLES != 0 {
            r.start..r.start
        } else {
            r
        }
    }

    /// The leaf's packets split where its parallelograms start: the
    /// packets to test for triangles, then those to test for
    /// parallelograms (the leaf's primitives are ordered so, see
    /// `make_leaf_of`; `index` is [`Quads::index`]).
    ///
    /// # Safety
    /// The leaf must be one of the hierarchy `index` belongs to.
    #[inline(always)]
    pub(crate) unsafe fn split(self, index: &[u32]) -> (Range<usize>, Range<usize>) {
        let r = self.packets();
        if self.0 & QUADS == 0 {
            return (self.triangle_packets(), r.end..r.end);
        }
        let mut q = r.start;
        while q < r.end && *index.get_unchecked(q) == u32::MAX {
            q += 1;
        }
        let t = if self.0 & NO_TRIANGLES != 0 {
            r.start
        } else {
            q
        };
        (r.start..t, q..r.end)
    }

    /// True when some of the leaf's primitives are neither triangles nor
    /// parallelograms (the caller's test).
    #[inline(always)]
    pub fn has_analytic(self) -> bool {
        self.0 & ANALYTIC != 0
    }
}

/// The node layout of a [`WideBvh`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BvhWidth {
    /// 4-wide nodes, SSE2 (portable code off x86-64).
    Four,
    /// 8-wide nodes, AVX2 (x86-64 CPUs that have AVX2 and FMA; elsewhere
    /// a request for it builds [`BvhWidth::Four`]).
    Eight,
}

impl BvhWidth {
    /// The fastest layout this CPU runs.
    pub fn fastest() -> BvhWidth {
        if Self::Eight.is_available() {
            BvhWidth::Eight
        } else {
            BvhWidth::Four
        }
    }

    /// True when this CPU runs the layout.
    pub fn is_available(self) -> bool {
        match self {
            BvhWidth::Four => true,
            #[cfg(target_arch = "x86_64")]
            BvhWidth::Eight => super::simd8::available(),
            #[cfg(not(target_arch = "x86_64"))]
            BvhWidth::Eight => false,
        }
    }
}

#[derive(Clone, Debug)]
enum Nodes {
    Four {
        nodes: Vec<Node4>,
        root: u32,
    },
    /// Only built where AVX2 and FMA were detected.
    #[cfg(target_arch = "x86_64")]
    Eight(Bvh8),
}

/// A wide BVH with the triangles of its leaves.
#[derive(Clone, Debug)]
pub struct WideBvh {
    nodes: Nodes,
    slots: Vec<u32>,
    packets: Vec<TrianglePacket>,
    quads: Quads,
    /// Some leaf holds a triangle (else the traversal skips their tests and
    /// the ray's shear).
    has_triangles: bool,
    bounds: Aabb,
}

impl Default for WideBvh {
    fn default() -> Self {
        WideBvh {
            nodes: Nodes::Four {
                nodes: Vec::new(),
                root: EMPTY,
            },
            slots: Vec::new(),
            packets: Vec::new(),
            quads: Quads::default(),
            has_triangles: false,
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

/// What a build primitive is, for the leaf that holds it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum PrimKind {
    Triangle,
    Quad,
    /// Tested by the caller (spheres, disks).
    Analytic,
}

/// Appends the slots of binary leaf `index` (padded to whole packets) and
/// returns its leaf reference.
pub(crate) fn make_leaf(
    bvh: &Bvh,
    index: usize,
    slots: &mut Vec<u32>,
    analytic: &impl Fn(u32) -> PrimKind,
) -> u32 {
    let node = &bvh.nodes[index];
    let first = node.offset as usize;
    make_leaf_of(
        bvh,
        first..first + node.count as usize,
        slots,
        analytic,
        false,
    )
}

/// Appends the slots of the primitives at positions `range` of the binary
/// order (padded to whole packets) and returns their leaf reference.
///
/// With `pairs` (the 8-wide BVH), a leaf's parallelograms fill an even
/// number of packets.
pub(crate) fn make_leaf_of(
    bvh: &Bvh,
    range: Range<usize>,
    slots: &mut Vec<u32>,
    kind: &impl Fn(u32) -> PrimKind,
    pairs: bool,
) -> u32 {
    let start = slots.len();
    let prims = &bvh.order[range];
    let (mut triangles, mut quads) = (0, 0);
    for &p in prims {
        match kind(p) {
            PrimKind::Triangle => triangles += 1,
            PrimKind::Quad => quads += 1,
            PrimKind::Analytic => {}
        }
    }
    if quads > 0 && quads < prims.len() {
        // The other primitives first, then the parallelograms from a packet
        // of their own on: the triangle tests stop at the first
        // parallelogram packet, and those tests start there
        // ([`Leaf::split`]).
        slots.extend(prims.iter().filter(|&&p| kind(p) != PrimKind::Quad));
        slots.resize(
            start + (slots.len() - start).div_ceil(BLOCK) * BLOCK,
            u32::MAX,
        );
        slots.extend(prims.iter().filter(|&&p| kind(p) == PrimKind::Quad));
    } else {
        slots.extend_from_slice(prims);
    }
    let mut packets = (slots.len() - start).div_ceil(BLOCK);
    if pairs && quads > 0 && quads.div_ceil(BLOCK) % 2 == 1 {
        packets += 1;
    }
    slots.resize(start + packets * BLOCK, u32::MAX);
    LEAF | if triangles + quads < prims.len() {
        ANALYTIC
    } else {
        0
    } | if triangles == 0 { NO_TRIANGLES } else { 0 }
        | if quads > 0 { QUADS } else { 0 }
        | (packets as u32) << COUNT_SHIFT
        | (start / BLOCK) as u32
}

/// The up to `W` binary nodes that become the children of interior binary
/// node `index`: the interior child with the largest surface area is
/// opened until there are `W`.
pub(crate) fn collapse_children<const W: usize>(bvh: &Bvh, index: usize) -> ([usize; W], usize) {
    // Surface area of each kid that can be opened, -1 for leaves.
    let area = |n: usize| {
        let node = &bvh.nodes[n];
        if node.count == 0 {
            node.bounds.surface_area()
        } else {
            -1.0
        }
    };
    let mut kids = [0usize; W];
    let mut areas = [-1.0f32; W];
    (kids[0], kids[1]) = (index + 1, bvh.nodes[index].offset as usize);
    (areas[0], areas[1]) = (area(kids[0]), area(kids[1]));
    let mut k = 2;
    while k < W {
        // The last of the largest, as `Iterator::max_by` picks.
        let mut best = None;
        for i in (0..k).rev() {
            if areas[i] >= 0.0 && best.is_none_or(|b: usize| areas[i] > areas[b]) {
                best = Some(i);
            }
        }
        let Some(i) = best else { break };
        let c = kids[i];
        (kids[i], kids[k]) = (c + 1, bvh.nodes[c].offset as usize);
        (areas[i], areas[k]) = (area(kids[i]), area(kids[k]));
        k += 1;
    }
    (kids, k)
}

fn collapse4(
    nodes: &mut Vec<Node4>,
    bvh: &Bvh,
    index: usize,
    slots: &mut Vec<u32>,
    analytic: &impl Fn(u32) -> PrimKind,
) -> u32 {
    if bvh.nodes[index].count > 0 {
        return make_leaf(bvh, index, slots, analytic);
    }
    let (kids, k) = collapse_children::<WIDTH>(bvh, index);
    let me = nodes.len();
    nodes.push(Node4 {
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
        let r = collapse4(nodes, bvh, kid, slots, analytic);
        let n = &mut nodes[me];
        for a in 0..3 {
            n.planes[2 * a][lane] = b.min[a];
            n.planes[2 * a + 1][lane] = b.max[a];
        }
        n.child[lane] = r;
    }
    me as u32
}

impl WideBvh {
    /// Collapses a binary BVH to `width` (or to [`BvhWidth::Four`] where
    /// this CPU does not run `width`); `triangle(i)` gives the vertices of
    /// build primitive `i`, `None` for a primitive that is not a triangle
    /// (its leaf is flagged for the caller's test).
    ///
    /// # Panics
    /// With more than 2^26 primitives (the leaf references' range).
    pub fn build(
        bvh: &Bvh,
        width: BvhWidth,
        triangle: impl Fn(u32) -> Option<[Vec3; 3]> + Sync,
    ) -> WideBvh {
        Self::build_impl(bvh, width, triangle, |_| None, false)
    }

    /// [`WideBvh::build`] where `quad(i)` gives the parallelogram of build
    /// primitive `i` (for which `triangle(i)` is `None`): parallelograms are
    /// tested by the hierarchy, in packets of four like the triangles, and
    /// a hit on one is returned with [`QUAD_HIT`] set in its slot.
    ///
    /// # Panics
    /// With more than 2^26 primitives (the leaf references' range).
    pub fn build_with_quads(
        bvh: &Bvh,
        width: BvhWidth,
        triangle: impl Fn(u32) -> Option<[Vec3; 3]> + Sync,
        quad: impl Fn(u32) -> Option<Parallelogram>,
    ) -> WideBvh {
        Self::build_impl(bvh, width, triangle, quad, true)
    }

    /// The builds above; without `with_quads` no primitive is a
    /// parallelogram and their packets are not gathered.
    fn build_impl(
        bvh: &Bvh,
        width: BvhWidth,
        triangle: impl Fn(u32) -> Option<[Vec3; 3]> + Sync,
        quad: impl Fn(u32) -> Option<Parallelogram>,
        with_quads: bool,
    ) -> WideBvh {
        assert!(
            bvh.order.len() < (1 << 26),
            "WideBvh: at most 2^26 primitives"
        );
        let analytic = |p: u32| {
            if triangle(p).is_some() {
                PrimKind::Triangle
            } else if quad(p).is_some() {
                PrimKind::Quad
            } else {
                PrimKind::Analytic
            }
        };
        let mut slots = Vec::with_capacity(bvh.order.len() + bvh.order.len() / 4);
        let nodes = match width {
            #[cfg(target_arch = "x86_64")]
            BvhWidth::Eight if width.is_available() => {
                Nodes::Eight(Bvh8::build(bvh, &mut slots, &analytic))
            }
            _ => {
                let mut nodes = Vec::with_capacity(bvh.nodes.len() / 3 + 1);
                let root = if bvh.nodes.is_empty() {
                    EMPTY
                } else {
                    collapse4(&mut nodes, bvh, 0, &mut slots, &analytic)
                };
                Nodes::Four { nodes, root }
            }
        };
        #[cfg(target_arch = "x86_64")]
        let pairs = matches!(nodes, Nodes::Eight(_));
        #[cfg(not(target_arch = "x86_64"))]
        let pairs = false;
        // In parallel: on the bunny this gather is a tenth of the build.
        let packets = slots
            .par_chunks(LANES)
            .map(|c| {
                TrianglePacket::new(std::array::from_fn(|l| {
                    (c[l] != u32::MAX).then(|| triangle(c[l])).flatten()
                }))
            })
            .collect();
        let mut quads = Quads::default();
        if with_quads {
            for c in slots.chunks(LANES) {
                let mut packet = ParallelogramPacket::EMPTY;
                let mut any = false;
                for (lane, &p) in c.iter().enumerate() {
                    if let Some(q) = (p != u32::MAX).then(|| quad(p)).flatten() {
                        packet.set(lane, &q);
                        any = true;
                    }
                }
                // In an 8-wide BVH the packet after an odd run is its
                // padding (`make_leaf_of`), an empty packet of the run.
                let pad = pairs && quads.packets.len() % 2 == 1;
                quads.index.push(if any || pad {
                    quads.packets.push(packet);
                    quads.packets.len() as u32 - 1
                } else {
                    u32::MAX
                });
            }
        }
        if quads.packets.is_empty() {
            quads.index = Vec::new();
        }
        #[cfg(target_arch = "x86_64")]
        if pairs {
            debug_assert!(quads.packets.len() % 2 == 0);
            quads.pairs = quads
                .packets
                .chunks_exact(2)
                .map(|p| ParallelogramPair::new(&p[0], &p[1]))
                .collect();
            quads.packets = Vec::new();
        }
        let has_triangles = bvh.order.iter().any(|&p| analytic(p) == PrimKind::Triangle);
        WideBvh {
            nodes,
            slots,
            packets,
            quads,
            has_triangles,
            bounds: bvh.bounds(),
        }
    }

    /// The node layout in use.
    pub fn width(&self) -> BvhWidth {
        match self.nodes {
            Nodes::Four { .. } => BvhWidth::Four,
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(_) => BvhWidth::Eight,
        }
    }

    /// Build primitive of each slot, leaf by leaf; `u32::MAX` pads a leaf to
    /// whole packets.
    pub fn slots(&self) -> &[u32] {
        &self.slots
    }

    /// The triangle packets, four slots each (NaN lanes for padding and
    /// primitives that are not triangles).
    pub fn packets(&self) -> &[TrianglePacket] {
        &self.packets
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        match &self.nodes {
            Nodes::Four { nodes, .. } => nodes.len(),
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(b) => b.node_count(),
        }
    }

    /// True when the traversal prefetches children's nodes and packets
    /// (8-wide hierarchies over large meshes, whose data misses the
    /// caches).
    pub fn prefetches(&self) -> bool {
        match &self.nodes {
            Nodes::Four { .. } => false,
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(b) => b.prefetches(),
        }
    }

    /// Mean number of children of an interior node (the node fill).
    pub fn mean_fill(&self) -> f64 {
        match &self.nodes {
            Nodes::Four { nodes, .. } => {
                let kids: usize = nodes
                    .iter()
                    .map(|n| n.child.iter().filter(|&&c| c != EMPTY).count())
                    .sum();
                kids as f64 / nodes.len().max(1) as f64
            }
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(b) => b.mean_fill(),
        }
    }

    /// Bytes held by the nodes.
    pub fn memory_bytes(&self) -> usize {
        match &self.nodes {
            Nodes::Four { nodes, .. } => nodes.len() * std::mem::size_of::<Node4>(),
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(b) => b.memory_bytes(),
        }
    }

    /// Bytes held by the triangle and parallelogram packets.
    pub fn packet_bytes(&self) -> usize {
        self.packets.len() * std::mem::size_of::<TrianglePacket>()
            + self.quads.index.len() * 4
            + self.quads.packets.len() * std::mem::size_of::<ParallelogramPacket>()
            + self.quad_pair_bytes()
    }

    #[cfg(target_arch = "x86_64")]
    fn quad_pair_bytes(&self) -> usize {
        self.quads.pairs.len() * std::mem::size_of::<ParallelogramPair>()
    }

    #[cfg(not(target_arch = "x86_64"))]
    fn quad_pair_bytes(&self) -> usize {
        0
    }

    /// The bounds of everything in the hierarchy.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// The closest hit `(slot, t, barycentrics)` within the ray's `t_max`
    /// among the triangles and what `analytic(leaf, t_max)` reports (the
    /// closest of a leaf's non-triangle primitives within `t_max`, by
    /// slot) for the leaves that hold some. `shear` is the ray's.
    #[inline]
    pub fn closest_hit<F>(
        &self,
        ray: &Ray,
        shear: &RayShear,
        analytic: F,
    ) -> Option<(usize, f32, Vec2)>
    where
        F: FnMut(Leaf, f32) -> Option<(usize, f32, Vec2)>,
    {
        self.closest_hit_by(ray, || *shear, analytic)
    }

    /// [`WideBvh::closest_hit`] with the ray's shear made by `shear()`, where
    /// the hierarchy holds triangles (a scene of parallelograms and
    /// analytic shapes needs none).
    #[inline]
    pub fn closest_hit_by<S, F>(
        &self,
        ray: &Ray,
        shear: S,
        analytic: F,
    ) -> Option<(usize, f32, Vec2)>
    where
        S: Fn() -> RayShear,
        F: FnMut(Leaf, f32) -> Option<(usize, f32, Vec2)>,
    {
        match &self.nodes {
            Nodes::Four { nodes, root } => {
                self.closest4(nodes, *root, ray, &self.shear_if_needed(shear), analytic)
            }
            // SAFETY: `Nodes::Eight` is only built where AVX2 and FMA were
            // detected, and `self.packets` are its leaves' packets; without
            // triangles the shear is not read.
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(b) => unsafe {
                let (p, q) = (&self.packets, &self.quads);
                match (self.has_triangles, q.any()) {
                    (true, false) => b.closest_hit::<true, false, S, F>(ray, shear, p, q, analytic),
                    (true, true) => b.closest_hit::<true, true, S, F>(ray, shear, p, q, analytic),
                    (false, _) => b.closest_hit::<false, true, S, F>(ray, shear, p, q, analytic),
                }
            },
        }
    }

    /// True when a triangle or (`analytic(leaf, t_max)`) a non-triangle
    /// primitive blocks the ray on (0, t_max).
    #[inline]
    pub fn occluded<F>(&self, ray: &Ray, shear: &RayShear, analytic: F) -> bool
    where
        F: FnMut(Leaf, f32) -> bool,
    {
        self.occluded_by(ray, || *shear, analytic)
    }

    /// [`WideBvh::occluded`] with the shear made as in
    /// [`WideBvh::closest_hit_by`].
    #[inline]
    pub fn occluded_by<S, F>(&self, ray: &Ray, shear: S, analytic: F) -> bool
    where
        S: Fn() -> RayShear,
        F: FnMut(Leaf, f32) -> bool,
    {
        match &self.nodes {
            Nodes::Four { nodes, root } => {
                self.occluded4(nodes, *root, ray, &self.shear_if_needed(shear), analytic)
            }
            // SAFETY: as in `closest_hit_by`.
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(b) => unsafe {
                let (p, q) = (&self.packets, &self.quads);
                match (self.has_triangles, q.any()) {
                    (true, false) => b.occluded::<true, false, S, F>(ray, shear, p, q, analytic),
                    (true, true) => b.occluded::<true, true, S, F>(ray, shear, p, q, analytic),
                    (false, _) => b.occluded::<false, true, S, F>(ray, shear, p, q, analytic),
                }
            },
        }
    }

    /// `shear()` where the hierarchy holds triangles, a placeholder the
    /// traversal never reads elsewhere.
    #[inline(always)]
    fn shear_if_needed(&self, shear: impl Fn() -> RayShear) -> RayShear {
        if self.has_triangles {
            shear()
        } else {
            RayShear::UNUSED
        }
    }

    /// Out of line, so that the 8-wide path of [`WideBvh::closest_hit_by`]
    /// does not carry the 4-wide traversal's stack frame.
    #[inline(never)]
    fn closest4<F>(
        &self,
        nodes: &[Node4],
        root: u32,
        ray: &Ray,
        shear: &RayShear,
        mut analytic: F,
    ) -> Option<(usize, f32, Vec2)>
    where
        F: FnMut(Leaf, f32) -> Option<(usize, f32, Vec2)>,
    {
        let pray = PacketRay::new(shear);
        let mut best = None;
        self.traverse_closest(nodes, root, ray, |leaf, t_max| {
            let mut t_max = t_max;
            let mut found = false;
            // SAFETY: the leaf is this hierarchy's.
            let (tris, quads) = unsafe { leaf.split(&self.quads.index) };
            for p in tris {
                if let Some((lane, t, c)) = self.packets[p].closest_hit(&pray, shear, t_max) {
                    t_max = t;
                    best = Some((p * LANES + lane, t, c));
                    found = true;
                }
            }
            for p in quads {
                // SAFETY: `p` is a packet of the hierarchy.
                let q = unsafe { self.quads.packet(p) };
                if let Some((lane, t, u, v)) = q.closest(ray, t_max) {
                    t_max = t;
                    best = Some(((p * LANES + lane) | QUAD_HIT, t, Vec2::new(u, v)));
                    found = true;
                }
            }
            if leaf.has_analytic() {
                if let Some(h) = analytic(leaf, t_max) {
                    t_max = h.1;
                    best = Some(h);
                    found = true;
                }
            }
            found.then_some(t_max)
        });
        best
    }

    /// Out of line, as [`WideBvh::closest4`].
    #[inline(never)]
    fn occluded4<F>(
        &self,
        nodes: &[Node4],
        root: u32,
        ray: &Ray,
        shear: &RayShear,
        mut analytic: F,
    ) -> bool
    where
        F: FnMut(Leaf, f32) -> bool,
    {
        let pray = PacketRay::new(shear);
        self.traverse_any(nodes, root, ray, |leaf, t_max| {
            // SAFETY: the leaf is this hierarchy's, `p` one of its packets.
            let (tris, mut quads) = unsafe { leaf.split(&self.quads.index) };
            tris.into_iter()
                .any(|p| self.packets[p].any_hit(&pray, shear, t_max))
                || quads.any(|p| unsafe { self.quads.packet(p) }.any(ray, t_max))
                || (leaf.has_analytic() && analytic(leaf, t_max))
        })
    }

    /// Closest-hit traversal: `leaf(l, t_max)` tests the leaf's primitives
    /// against the ray limited to `t_max` and returns the new, shorter
    /// `t_max` when it found a closer hit (the caller keeps the hit).
    #[inline(always)]
    fn traverse_closest<F>(&self, nodes: &[Node4], root: u32, ray: &Ray, mut leaf: F)
    where
        F: FnMut(Leaf, f32) -> Option<f32>,
    {
        if root == EMPTY {
            return;
        }
        let r = RayBoxes::new(ray);
        let mut t_max = ray.t_max;
        let mut stack = [const { MaybeUninit::<(u32, f32)>::uninit() }; STACK];
        let mut sp = 0usize;
        let mut cur = root;
        loop {
            if cur & LEAF == 0 {
                let node = &nodes[cur as usize];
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
    #[inline(always)]
    fn traverse_any<F>(&self, nodes: &[Node4], root: u32, ray: &Ray, mut leaf: F) -> bool
    where
        F: FnMut(Leaf, f32) -> bool,
    {
        if root == EMPTY {
            return false;
        }
        let r = RayBoxes::new(ray);
        let mut stack = [const { MaybeUninit::<u32>::uninit() }; STACK];
        let mut sp = 0usize;
        let mut cur = root;
        loop {
            if cur & LEAF == 0 {
                let node = &nodes[cur as usize];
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
