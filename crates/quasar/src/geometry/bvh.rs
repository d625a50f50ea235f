//! A binned-SAH bounding volume hierarchy, flattened in depth-first order.
//!
//! Build: at each node, primitives are binned by centroid into up to 32
//! bins on all three axes in one pass and split where the surface area
//! heuristic (Goldsmith & Salmon 1987; binning after Wald 2007) is
//! cheapest; the three axes' sweeps over the bins run together in SIMD
//! lanes. Nodes of at most `EXHAUSTIVE_MAX` (4) primitives (half the nodes)
//! try every partition instead, which is exact and cheaper. Leaf
//! costs count blocks of `BLOCK` (4) primitives, the unit the SIMD triangle
//! test works in (as Embree's builders do), so leaves come out nearly full.
//! Subtrees with many primitives are built in parallel (`rayon::join`).
//! Below depth `SAH_DEPTH` (48) splits are object medians, which halve, so the
//! tree is never deeper than `SAH_DEPTH + log2(n)` levels.
//!
//! This binary tree is the build stage of [`super::bvh_wide::WideBvh`], the
//! hierarchy rays traverse; its own traversal (near child first by the
//! ray's direction sign) is kept as a reference.

use super::aabb::Aabb;
use super::ray::Ray;
use super::simd::F4;
use glam::Vec3A;
use std::mem::MaybeUninit;

const BINS: usize = 32;
const _: () = assert!(BINS.is_power_of_two());
/// Largest leaf, in primitives.
pub(crate) const MAX_LEAF: usize = 16;
/// Primitives per SIMD block (a triangle packet).
pub(crate) const BLOCK: usize = 4;
/// Cost of a traversal step relative to one block test. A lower cost
/// gives the wide collapse smaller binary leaves to work with (it cannot
/// split one, but it can merge a small subtree back into one leaf): at ¼,
/// two walls of a room no longer share a leaf whose box spans the room,
/// and the Cornell box renders with 5.1 % fewer instructions than at 1
/// (bunny box 4.5 %), images byte-identical, at 53.4 bytes a bunny
/// triangle instead of 53.0. It makes more small nodes to split (on the
/// bunny 37,063 binary nodes instead of 27,045, 15,552 of them of four
/// primitives instead of 7,877), which made the build 13 % costlier until
/// the search for small nodes got cheaper (`exhaustive_split`, the
/// three-axis sweep of `best_split`): the build now takes 9 % fewer
/// instructions than it did at 1. A cost of 0 renders 2 % faster still but
/// builds with 8 % more instructions than ¼ and 56.6 bytes a triangle.
/// See docs/performance.md ("Small-node split search").
const TRAVERSAL_COST: f32 = 0.25;
/// Nodes of at most this many primitives are split by trying every
/// partition into two sets (`2^(n-1) - 1` of them).
const EXHAUSTIVE_MAX: usize = BLOCK;
/// Nodes of at most this many primitives also try splitting their largest
/// primitives from the rest (see [`size_split`]).
const SIZE_SPLIT_MAX: usize = 32;
/// Subtrees at least this large are built in parallel.
const PARALLEL_MIN: usize = 4096;
/// Depth below which splits are object medians.
pub(crate) const SAH_DEPTH: usize = 48;

#[derive(Clone, Copy, Debug)]
pub(crate) struct Node {
    pub(crate) bounds: Aabb,
    /// Interior: index of the second child (the first follows the node).
    /// Leaf: index of the first primitive in `order`.
    pub(crate) offset: u32,
    /// Number of primitives; 0 for interior nodes.
    pub(crate) count: u16,
    pub(crate) axis: u8,
}

/// A BVH over primitives identified by their index in the build input.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    pub(crate) nodes: Vec<Node>,
    pub(crate) order: Vec<u32>,
}

/// A box in SIMD registers (the build's hot loops are unions of boxes).
#[derive(Clone, Copy)]
struct Box3A {
    min: Vec3A,
    max: Vec3A,
}

impl Box3A {
    const EMPTY: Box3A = Box3A {
        min: Vec3A::splat(f32::INFINITY),
        max: Vec3A::splat(f32::NEG_INFINITY),
    };

    #[inline(always)]
    fn union(self, o: Box3A) -> Box3A {
        Box3A {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    #[inline(always)]
    fn grow(self, p: Vec3A) -> Box3A {
        Box3A {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    #[inline(always)]
    fn half_area(&self) -> f32 {
        let e = (self.max - self.min).max(Vec3A::ZERO);
        e.x * e.y + e.y * e.z + e.z * e.x
    }

    fn to_aabb(self) -> Aabb {
        Aabb {
            min: self.min.into(),
            max: self.max.into(),
        }
    }
}

#[derive(Clone, Copy)]
struct BuildPrim {
    bounds: Box3A,
    index: u32,
}

impl BuildPrim {
    /// Twice the centroid (the factor 2 does not change any split).
    #[inline(always)]
    fn centroid(&self) -> Vec3A {
        self.bounds.min + self.bounds.max
    }
}

impl Bvh {
    /// Builds the hierarchy over `bounds` (one box per primitive).
    pub fn build(bounds: &[Aabb]) -> Bvh {
        let mut prims: Vec<BuildPrim> = bounds
            .iter()
            .enumerate()
            .filter(|(_, b)| !b.is_empty())
            .map(|(i, b)| BuildPrim {
                bounds: Box3A {
                    min: b.min.into(),
                    max: b.max.into(),
                },
                index: i as u32,
            })
            .collect();
        let mut nodes = Vec::with_capacity(node_capacity(prims.len()));
        if !prims.is_empty() {
            build_node(&mut nodes, &mut prims, 0, 0);
        }
        Bvh {
            nodes,
            order: prims.iter().map(|p| p.index).collect(),
        }
    }

    /// Puts per-primitive data into the order the leaves visit it, so that
    /// a leaf's primitives are contiguous in memory; afterwards the
    /// callbacks of [`Bvh::intersect`] receive positions in `items`.
    /// Primitives with empty bounds (never in the tree) are dropped.
    pub fn reorder<T: Clone>(&mut self, items: &[T]) -> Vec<T> {
        let out = self
            .order
            .iter()
            .map(|&i| items[i as usize].clone())
            .collect();
        for (i, o) in self.order.iter_mut().enumerate() {
            *o = i as u32;
        }
        out
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The bounds of everything in the hierarchy.
    pub fn bounds(&self) -> Aabb {
        self.nodes.first().map_or(Aabb::EMPTY, |n| n.bounds)
    }

    /// Finds the closest hit: `hit(prim, t_max)` tests primitive `prim`
    /// against the ray limited to `t_max` and returns its distance when it
    /// hits closer. Returns the closest primitive and its distance.
    #[inline]
    pub fn intersect<F>(&self, ray: &Ray, mut hit: F) -> Option<(u32, f32)>
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        if self.nodes.is_empty() {
            return None;
        }
        let inv_d = ray.d.recip();
        let neg = [ray.d.x < 0.0, ray.d.y < 0.0, ray.d.z < 0.0];
        let mut t_max = ray.t_max;
        let mut best = None;
        let mut stack = [0u32; 128];
        let mut sp = 0usize;
        let mut current = 0usize;
        loop {
            let node = &self.nodes[current];
            if node.bounds.hit(ray.o, inv_d, t_max).is_some() {
                if node.count > 0 {
                    let start = node.offset as usize;
                    for &prim in &self.order[start..start + node.count as usize] {
                        if let Some(t) = hit(prim, t_max) {
                            if t < t_max {
                                t_max = t;
                                best = Some((prim, t));
                            }
                        }
                    }
                } else {
                    // Near child first.
                    let (near, far) = if neg[node.axis as usize] {
                        (node.offset as usize, current + 1)
                    } else {
                        (current + 1, node.offset as usize)
                    };
                    stack[sp] = far as u32;
                    sp += 1;
                    current = near;
                    continue;
                }
            }
            if sp == 0 {
                break;
            }
            sp -= 1;
            current = stack[sp] as usize;
        }
        best
    }

    /// True when any primitive blocks the ray: `hit(prim, t_max)` says
    /// whether primitive `prim` meets the ray within `t_max`. Stops at the
    /// first blocker.
    #[inline]
    pub fn occluded<F>(&self, ray: &Ray, mut hit: F) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        if self.nodes.is_empty() {
            return false;
        }
        let inv_d = ray.d.recip();
        let mut stack = [0u32; 128];
        let mut sp = 0usize;
        let mut current = 0usize;
        loop {
            let node = &self.nodes[current];
            if node.bounds.hit(ray.o, inv_d, ray.t_max).is_some() {
                if node.count > 0 {
                    let start = node.offset as usize;
                    for &prim in &self.order[start..start + node.count as usize] {
                        if hit(prim, ray.t_max) {
                            return true;
                        }
                    }
                } else {
                    stack[sp] = node.offset;
                    sp += 1;
                    current += 1;
                    continue;
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            current = stack[sp] as usize;
        }
    }
}

#[derive(Clone, Copy)]
struct Split {
    axis: usize,
    bin: u32,
    cost: f32,
}

/// Number of blocks `n` primitives fill.
#[inline]
fn blocks(n: u32) -> f32 {
    n.div_ceil(BLOCK as u32) as f32
}

/// Maps centroids to bins along each axis.
struct Binning {
    min: Vec3A,
    scale: Vec3A,
    /// The last bin's index, as a float (for the clamp).
    last: Vec3A,
    /// Bins in use: fewer for small nodes, whose cost is otherwise the
    /// sweep over empty bins.
    bins: usize,
}

impl Binning {
    fn new(cb: &Box3A, n: usize) -> Binning {
        let bins = (4 + n / 4).min(BINS);
        let e = cb.max - cb.min;
        // Slightly under `bins` so that the maximum maps into the last bin.
        let k = bins as f32 * (1.0 - 1e-6);
        let s = |x: f32| if x > 0.0 { k / x } else { 0.0 };
        Binning {
            min: cb.min,
            scale: Vec3A::new(s(e.x), s(e.y), s(e.z)),
            last: Vec3A::splat((bins - 1) as f32),
            bins,
        }
    }

    /// The bin of centroid `c` on each axis.
    #[inline(always)]
    fn bins(&self, c: Vec3A) -> [usize; 3] {
        // Clamped before truncation (one `minps`): the offset is never
        // negative since `min` is the least centroid, and `minps` gives
        // its second operand, the last bin, for a NaN.
        let t = truncate(((c - self.min) * self.scale).min(self.last));
        t.map(|i| i as u32 as usize)
    }

    /// A test of whether a centroid falls below bin `bin` on `axis`: the
    /// same arithmetic as [`Binning::bins`] (for integer `bin` and the
    /// non-negative or NaN offset, `trunc(min(x, last)) < bin` iff
    /// `x < bin`), so a partition puts each primitive where it was binned;
    /// comparing all lanes and keeping one bit spares a branch on the axis.
    #[inline(always)]
    fn below(&self, axis: usize, bin: u32) -> impl Fn(Vec3A) -> bool + '_ {
        let mut t = [f32::INFINITY; 3];
        t[axis] = bin as f32;
        let t = Vec3A::from(t);
        let bit = 1 << axis;
        move |c| ((c - self.min) * self.scale).cmplt(t).bitmask() & bit != 0
    }
}

/// Lane-wise truncation to integers (one `cvttps2dq`; the saturating
/// `as usize` casts cost several instructions a lane).
#[inline(always)]
fn truncate(v: Vec3A) -> [i32; 3] {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{__m128, _mm_cvttps_epi32};
        // SAFETY: SSE2 is part of the x86-64 baseline; both types are 16
        // plain bytes.
        let i: [i32; 4] = unsafe { std::mem::transmute(_mm_cvttps_epi32(__m128::from(v))) };
        [i[0], i[1], i[2]]
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        [v.x as i32, v.y as i32, v.z as i32]
    }
}

/// Builds the subtree over `prims` (which start at `first` in the final
/// order) by appending its nodes to `nodes`; returns the subtree's root.
fn build_node(nodes: &mut Vec<Node>, prims: &mut [BuildPrim], first: usize, depth: usize) -> usize {
    let mut bounds = Box3A::EMPTY;
    let mut cb = Box3A::EMPTY;
    for p in prims.iter() {
        bounds = bounds.union(p.bounds);
        cb = cb.grow(p.centroid());
    }
    let node_index = nodes.len();
    nodes.push(Node {
        bounds: bounds.to_aabb(),
        offset: 0,
        count: 0,
        axis: 0,
    });
    let n = prims.len();
    let leaf_cost = blocks(n as u32);
    let mid = if n <= 1 {
        None
    } else if depth >= SAH_DEPTH {
        (n > BLOCK).then(|| median_split(prims, &cb))
    } else if n <= EXHAUSTIVE_MAX {
        exhaustive_split(prims, &bounds, leaf_cost)
    } else {
        let binning = Binning::new(&cb, n);
        let split = best_split(prims, &binning, bounds.half_area());
        let to_beat = match split {
            Some(ref s) if n > MAX_LEAF || s.cost < leaf_cost => s.cost,
            _ if n > MAX_LEAF => f32::INFINITY,
            _ => leaf_cost,
        };
        let by_size = (n <= SIZE_SPLIT_MAX && has_spanning_primitive(prims, &bounds))
            .then(|| size_split(prims, bounds.half_area(), to_beat))
            .flatten();
        match split {
            _ if by_size.is_some() => by_size,
            Some(s) if n > MAX_LEAF || s.cost < leaf_cost => {
                let below = binning.below(s.axis, s.bin);
                let m = partition(prims, |p| below(p.centroid()));
                Some((if m == 0 || m == n { n / 2 } else { m }, s.axis))
            }
            Some(_) => None,
            None if n > MAX_LEAF => Some(median_split(prims, &cb)),
            None => None,
        }
    };
    match mid {
        None => {
            let node = &mut nodes[node_index];
            node.offset = first as u32;
            node.count = n as u16;
        }
        Some((mid, axis)) => {
            let (left, right) = prims.split_at_mut(mid);
            let second = if n >= PARALLEL_MIN {
                let (l, r) = rayon::join(
                    || {
                        let mut v = Vec::with_capacity(node_capacity(left.len()));
                        build_node(&mut v, left, first, depth + 1);
                        v
                    },
                    || {
                        let mut v = Vec::with_capacity(node_capacity(right.len()));
                        build_node(&mut v, right, first + mid, depth + 1);
                        v
                    },
                );
                append(nodes, l);
                append(nodes, r)
            } else {
                build_node(nodes, left, first, depth + 1);
                build_node(nodes, right, first + mid, depth + 1)
            };
            let node = &mut nodes[node_index];
            node.offset = second as u32;
            node.axis = axis as u8;
        }
    }
    node_index
}

/// Room for the nodes of a subtree over `n` primitives: leaves average two
/// to five primitives, and a tree of `l` leaves has `2l - 1` nodes, so this
/// rarely grows (each growth copies the nodes so far).
fn node_capacity(n: usize) -> usize {
    n + 1
}

/// Appends a subtree built on its own, fixing its interior links; returns
/// the index of its root.
fn append(nodes: &mut Vec<Node>, sub: Vec<Node>) -> usize {
    let base = nodes.len();
    nodes.extend(sub.into_iter().map(|mut n| {
        if n.count == 0 {
            n.offset += base as u32;
        }
        n
    }));
    base
}

/// Primitive counts and bounds of the bins on each axis; only the bins in
/// use are initialized (filling all 3 x 32 boxes for every node was about
/// 5% of the build's instructions).
struct Bins {
    counts: [[u32; BINS]; 3],
    boxes: [[MaybeUninit<Box3A>; BINS]; 3],
}

impl Bins {
    /// Empties the first `nb` boxes (the others stay uninitialized).
    #[inline(always)]
    fn init(&mut self, nb: usize) {
        for axis_boxes in &mut self.boxes {
            for x in &mut axis_boxes[..nb] {
                x.write(Box3A::EMPTY);
            }
        }
    }

    /// Bins `prims`.
    fn add(&mut self, prims: &[BuildPrim], binning: &Binning) {
        for p in prims {
            let b = binning.bins(p.centroid());
            for (axis, &bin) in b.iter().enumerate() {
                // `Binning::bins` clamps to `nb - 1`; the mask (BINS is a
                // power of two) only spares the bounds check.
                let bin = bin & (BINS - 1);
                self.counts[axis][bin] += 1;
                let slot = &mut self.boxes[axis][bin];
                // SAFETY: bins below `nb` were initialized in `init`.
                slot.write(unsafe { slot.assume_init() }.union(p.bounds));
            }
        }
    }
}

/// The bins of one axis triple in structure-of-arrays form: lane `a` of
/// every vector belongs to axis `a` (lane 3 is unused), so the sweeps
/// below work on the three axes at once.
#[derive(Clone, Copy)]
struct BinsSoa {
    min: [F4; 3],
    max: [F4; 3],
    count: F4,
}

impl BinsSoa {
    #[inline(always)]
    fn empty() -> BinsSoa {
        BinsSoa {
            min: [F4::splat(f32::INFINITY); 3],
            max: [F4::splat(f32::NEG_INFINITY); 3],
            count: F4::splat(0.0),
        }
    }

    #[inline(always)]
    fn union(self, o: &BinsSoa) -> BinsSoa {
        BinsSoa {
            min: std::array::from_fn(|k| self.min[k].min(o.min[k])),
            max: std::array::from_fn(|k| self.max[k].max(o.max[k])),
            count: self.count + o.count,
        }
    }

    /// [`Box3A::half_area`] of each lane's box, with the same operations.
    #[inline(always)]
    fn half_area(&self) -> F4 {
        let e: [F4; 3] = std::array::from_fn(|k| (self.max[k] - self.min[k]).max(F4::splat(0.0)));
        e[0] * e[1] + e[1] * e[2] + e[2] * e[0]
    }

    /// `⌈count / BLOCK⌉` per lane: `(c + 1.5) / 4` is never within ⅛ of
    /// a half-integer, so rounding it to the nearest integer (adding and
    /// subtracting 2^23) gives the quotient rounded up, exactly for counts
    /// below 2^23 (beyond, at most one block off: only a cost estimate).
    #[inline(always)]
    fn blocks(&self) -> F4 {
        const { assert!(BLOCK == 4) };
        let magic = F4::splat(8_388_608.0);
        ((self.count + F4::splat(1.5)) * F4::splat(0.25) + magic) - magic
    }
}

/// The cheapest binned SAH split, in units of one block test.
fn best_split(prims: &[BuildPrim], binning: &Binning, parent_area: f32) -> Option<Split> {
    if parent_area <= 0.0 {
        return None;
    }
    let nb = binning.bins;
    let mut bins = Bins {
        counts: [[0; BINS]; 3],
        boxes: [[MaybeUninit::uninit(); BINS]; 3],
    };
    bins.init(nb);
    bins.add(prims, binning);
    // To structure-of-arrays form (lane 3 copies axis 2, unused).
    let Bins { counts: c, boxes } = &bins;
    let mut soa = [MaybeUninit::<BinsSoa>::uninit(); BINS];
    for (i, s) in soa[..nb].iter_mut().enumerate() {
        // SAFETY: bins below `nb` were initialized above.
        let b: [Box3A; 3] = std::array::from_fn(|a| unsafe { boxes[a][i].assume_init() });
        let [mx, my, mz, _] = F4::transpose([b[0].min, b[1].min, b[2].min, b[2].min].map(F4::from));
        let [xx, xy, xz, _] = F4::transpose([b[0].max, b[1].max, b[2].max, b[2].max].map(F4::from));
        s.write(BinsSoa {
            min: [mx, my, mz],
            max: [xx, xy, xz],
            count: F4::new([c[0][i] as f32, c[1][i] as f32, c[2][i] as f32, 0.0]),
        });
    }
    // SAFETY: the sweeps read bins below `nb`, written above.
    let soa = |i: usize| unsafe { soa[i].assume_init_ref() };
    // Sweep from the right for the suffix costs and counts.
    let mut right = [MaybeUninit::<(F4, F4)>::uninit(); BINS];
    let mut acc = BinsSoa::empty();
    for i in (1..nb).rev() {
        acc = acc.union(soa(i));
        right[i].write((acc.half_area() * acc.blocks(), acc.count));
    }
    // Then from the left: per axis, the least `A_L·blocks_L + A_R·blocks_R`
    // (the SAH cost before the constant traversal term and the division
    // by the parent's area) over splits with both sides non-empty, the
    // first such bin on ties. Axes whose centroids all coincide have every
    // primitive in bin 0, so none of their splits counts.
    let zero = F4::splat(0.0);
    let (mut best, mut best_bin) = (F4::splat(f32::INFINITY), zero);
    let mut acc = BinsSoa::empty();
    for (i, r) in right[..nb].iter().enumerate().skip(1) {
        acc = acc.union(soa(i - 1));
        // SAFETY: the right sweep wrote `right[1..nb]`.
        let (right_cost, right_count) = unsafe { r.assume_init() };
        let cost = acc.half_area() * acc.blocks() + right_cost;
        let better = acc.count.gt(zero) & right_count.gt(zero) & cost.lt(best);
        best = F4::select(better, cost, best);
        best_bin = F4::select(better, F4::splat(i as f32), best_bin);
    }
    let (best, best_bin) = (best.to_array(), best_bin.to_array());
    let mut axis = 0;
    for a in 1..3 {
        if best[a] < best[axis] {
            axis = a;
        }
    }
    (best[axis] < f32::INFINITY).then(|| Split {
        axis,
        bin: best_bin[axis] as u32,
        cost: TRAVERSAL_COST + best[axis] / parent_area,
    })
}

/// An object-median split along the widest centroid axis; returns the
/// split position and axis.
fn median_split(prims: &mut [BuildPrim], cb: &Box3A) -> (usize, usize) {
    let e = cb.max - cb.min;
    let axis = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let mid = prims.len() / 2;
    prims.select_nth_unstable_by(mid, |a, b| {
        a.centroid()[axis].total_cmp(&b.centroid()[axis])
    });
    (mid, axis)
}

/// Moves the elements satisfying `pred` to the front; returns their count.
/// Hoare's scheme: only misplaced pairs are swapped.
fn partition<T>(v: &mut [T], pred: impl Fn(&T) -> bool) -> usize {
    let (mut i, mut j) = (0, v.len());
    loop {
        while i < j && pred(&v[i]) {
            i += 1;
        }
        while i < j && !pred(&v[j - 1]) {
            j -= 1;
        }
        if i >= j {
            return i;
        }
        v.swap(i, j - 1);
        i += 1;
        j -= 1;
    }
}

/// True when a primitive's box spans at least 90 % of the node's box (`b`)
/// along two axes, as a wall does a room: then splitting by size may pay.
/// Among primitives of like size, as a mesh's, it rarely does (on the
/// bunny 2 % of the nodes pass), and the test is cheaper than the sort.
fn has_spanning_primitive(prims: &[BuildPrim], b: &Box3A) -> bool {
    let e = (b.max - b.min) * 0.9;
    prims
        .iter()
        .any(|p| ((p.bounds.max - p.bounds.min).cmpge(e).bitmask() & 7).count_ones() >= 2)
}

/// The split of `prims` into its `k` largest primitives (by the half area
/// of their boxes) and the rest, for the `k` of least SAH cost, when that
/// cost is below `to_beat` (in the units of [`Split::cost`]); `prims` is
/// then reordered into the two sets, as by [`place_sets`]. Centroid bins
/// cannot part a room's walls from what stands in it, whose centroids lie
/// between the walls': in the Cornell box, the walls and a box's faces
/// shared one leaf whose box is the room.
fn size_split(prims: &mut [BuildPrim], parent_area: f32, to_beat: f32) -> Option<(usize, usize)> {
    let n = prims.len();
    debug_assert!((2..=SIZE_SPLIT_MAX).contains(&n));
    if parent_area <= 0.0 {
        return None;
    }
    let mut order = [0u8; SIZE_SPLIT_MAX];
    let mut area = [0.0f32; SIZE_SPLIT_MAX];
    for (i, p) in prims.iter().enumerate() {
        order[i] = i as u8;
        area[i] = p.bounds.half_area();
    }
    let order = &mut order[..n];
    order.sort_unstable_by(|&a, &b| {
        area[b as usize]
            .total_cmp(&area[a as usize])
            .then(a.cmp(&b))
    });
    let bounds = |i: usize| prims[order[i] as usize].bounds;
    let mut right = [Box3A::EMPTY; SIZE_SPLIT_MAX];
    let mut acc = Box3A::EMPTY;
    for i in (1..n).rev() {
        acc = acc.union(bounds(i));
        right[i] = acc;
    }
    let (mut best, mut best_k) = ((to_beat - TRAVERSAL_COST) * parent_area, 0);
    let mut left = Box3A::EMPTY;
    for (k, r) in right.iter().enumerate().take(n).skip(1) {
        left = left.union(bounds(k - 1));
        let cost = left.half_area() * blocks(k as u32) + r.half_area() * blocks((n - k) as u32);
        if cost < best {
            (best, best_k) = (cost, k);
        }
    }
    if best_k == 0 {
        return None;
    }
    let (mut a, mut mask) = (Box3A::EMPTY, 0u32);
    for &i in &order[..best_k] {
        a = a.union(prims[i as usize].bounds);
        mask |= 1 << i;
    }
    let b = right[best_k];
    Some(place_sets::<SIZE_SPLIT_MAX>(prims, mask, a, b))
}

/// Puts the primitives of a set (`prims[i]` where bit `i` of `mask` is
/// set; `a` its box, `b` the box of the others) and the others into two
/// runs of `prims`, each in its order, the set whose centre lies lower
/// along the axis where the two centres lie farthest apart first (the
/// binary traversal visits the near child first by that axis). Returns the
/// first run's length and the axis. `prims` holds at most `N` (≤ 32).
fn place_sets<const N: usize>(
    prims: &mut [BuildPrim],
    mask: u32,
    a: Box3A,
    b: Box3A,
) -> (usize, usize) {
    const { assert!(N <= 32) };
    let n = prims.len();
    debug_assert!(n <= N);
    let d = (b.min + b.max) - (a.min + a.max);
    let e = d.abs();
    let axis = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let full = u32::MAX >> (32 - n);
    let lower = if d[axis] >= 0.0 { mask } else { full ^ mask };
    let mut tmp = [prims[0]; N];
    let mut k = 0;
    for side in [true, false] {
        for (i, p) in prims.iter().enumerate() {
            if (lower & (1 << i) != 0) == side {
                tmp[k] = *p;
                k += 1;
            }
        }
    }
    prims.copy_from_slice(&tmp[..n]);
    (lower.count_ones() as usize, axis)
}

/// The SAH-cheapest partition of a node of at most [`EXHAUSTIVE_MAX`]
/// primitives into two sets, found by trying all `2^(n-1) - 1` of them
/// (cheaper, for such nodes, than binning on three axes, and exact); puts
/// the first set first and returns its size and the axis along which the
/// sets' centers lie farthest apart (the first set lower), or `None` when
/// no partition costs less than `leaf_cost`.
fn exhaustive_split(
    prims: &mut [BuildPrim],
    bounds: &Box3A,
    leaf_cost: f32,
) -> Option<(usize, usize)> {
    // Every set is one block, so a split costs T + (A_L + A_R) / A_P.
    const { assert!(EXHAUSTIVE_MAX <= BLOCK) };
    let n = prims.len();
    debug_assert!((2..=EXHAUSTIVE_MAX).contains(&n));
    let parent_area = bounds.half_area();
    if parent_area <= 0.0 {
        return None;
    }
    let full = (1usize << n) - 1;
    // The box and half area of every subset, each box from a smaller
    // subset's and its lowest member's.
    let mut sub = [Box3A::EMPTY; 1 << EXHAUSTIVE_MAX];
    let mut area = [0.0f32; 1 << EXHAUSTIVE_MAX];
    for m in 1..full {
        sub[m] = sub[m & (m - 1)].union(prims[m.trailing_zeros() as usize].bounds);
        area[m] = sub[m].half_area();
    }
    // The last primitive is always in the second set.
    let (mut best, mut best_mask) = ((leaf_cost - TRAVERSAL_COST) * parent_area, 0);
    for m in 1..=(full >> 1) {
        let cost = area[m] + area[full ^ m];
        if cost < best {
            (best, best_mask) = (cost, m);
        }
    }
    if best_mask == 0 {
        return None;
    }
    let (a, b) = (sub[best_mask], sub[full ^ best_mask]);
    Some(place_sets::<EXHAUSTIVE_MAX>(prims, best_mask as u32, a, b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::pcg32::Pcg32;

    /// `n` random boxes; with `flat`, all centroids share their y (an axis
    /// with no split).
    fn random_prims(n: usize, seed: u64, flat: bool) -> Vec<BuildPrim> {
        let mut rng = Pcg32::new(seed, 7);
        let mut r3 = || Vec3A::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
        (0..n)
            .map(|i| {
                let mut c = r3() * 10.0;
                if flat {
                    c.y = 1.0;
                }
                let e = r3() * 0.5;
                BuildPrim {
                    bounds: Box3A {
                        min: c - e,
                        max: c + e,
                    },
                    index: i as u32,
                }
            })
            .collect()
    }

    fn node_bounds(prims: &[BuildPrim]) -> (Box3A, Box3A) {
        prims
            .iter()
            .fold((Box3A::EMPTY, Box3A::EMPTY), |(b, c), p| {
                (b.union(p.bounds), c.grow(p.centroid()))
            })
    }

    /// The binned split found axis by axis with scalar arithmetic.
    fn scalar_best_split(prims: &[BuildPrim], binning: &Binning, area: f32) -> Option<Split> {
        let nb = binning.bins;
        let mut counts = [[0u32; BINS]; 3];
        let mut boxes = [[Box3A::EMPTY; BINS]; 3];
        for p in prims {
            for (axis, &bin) in binning.bins(p.centroid()).iter().enumerate() {
                counts[axis][bin] += 1;
                boxes[axis][bin] = boxes[axis][bin].union(p.bounds);
            }
        }
        let mut best: Option<Split> = None;
        for axis in 0..3 {
            for i in 1..nb {
                let side = |r: std::ops::Range<usize>| {
                    r.fold((Box3A::EMPTY, 0), |(b, c), j| {
                        (b.union(boxes[axis][j]), c + counts[axis][j])
                    })
                };
                let ((lb, lc), (rb, rc)) = (side(0..i), side(i..nb));
                if lc == 0 || rc == 0 {
                    continue;
                }
                let cost = TRAVERSAL_COST
                    + (lb.half_area() * blocks(lc) + rb.half_area() * blocks(rc)) / area;
                if best.is_none_or(|b| cost < b.cost) {
                    best = Some(Split {
                        axis,
                        bin: i as u32,
                        cost,
                    });
                }
            }
        }
        best
    }

    #[test]
    fn simd_sweep_finds_the_scalar_sweeps_split() {
        for (seed, n) in [5, 9, 17, 40, 113, 500, 2000].into_iter().enumerate() {
            for flat in [false, true] {
                let prims = random_prims(n, seed as u64, flat);
                let (b, cb) = node_bounds(&prims);
                let binning = Binning::new(&cb, n);
                let got = best_split(&prims, &binning, b.half_area()).unwrap();
                let want = scalar_best_split(&prims, &binning, b.half_area()).unwrap();
                assert_eq!((got.axis, got.bin), (want.axis, want.bin), "n = {n}");
                assert_eq!(got.cost.to_bits(), want.cost.to_bits(), "n = {n}");
                if flat {
                    assert_ne!(got.axis, 1);
                }
            }
        }
    }

    #[test]
    fn blocks_in_lanes_match_the_integer_quotient() {
        for c in (0..5000u32).chain([(1 << 23) - 5, (1 << 23) - 1]) {
            let s = BinsSoa {
                count: F4::splat(c as f32),
                ..BinsSoa::empty()
            };
            assert_eq!(s.blocks().to_array()[0], blocks(c), "count {c}");
        }
    }

    #[test]
    fn exhaustive_split_finds_the_cheapest_partition() {
        for seed in 0..200u64 {
            let n = 2 + (seed % 3) as usize;
            let mut prims = random_prims(n, seed, false);
            let before: Vec<u32> = prims.iter().map(|p| p.index).collect();
            let (b, _) = node_bounds(&prims);
            let area = b.half_area();
            // Every assignment of the primitives to two non-empty sets.
            let cheapest = (1..(1u32 << n) - 1)
                .map(|m| {
                    let side = |inside: bool| {
                        (0..n)
                            .filter(|&i| (m & (1 << i) != 0) == inside)
                            .fold(Box3A::EMPTY, |acc, i| acc.union(prims[i].bounds))
                    };
                    side(true).half_area() + side(false).half_area()
                })
                .fold(f32::INFINITY, f32::min);
            let split = (cheapest < (1.0 - TRAVERSAL_COST) * area).then_some(());
            let got = exhaustive_split(&mut prims, &b, blocks(n as u32));
            assert_eq!(got.is_some(), split.is_some(), "seed {seed}");
            let mut after: Vec<u32> = prims.iter().map(|p| p.index).collect();
            after.sort();
            assert_eq!(after, before);
            if let Some((mid, axis)) = got {
                assert!((1..n).contains(&mid));
                let (l, _) = node_bounds(&prims[..mid]);
                let (r, _) = node_bounds(&prims[mid..]);
                assert_eq!(l.half_area() + r.half_area(), cheapest, "seed {seed}");
                // The first set lies lower along the node's axis.
                assert!(l.min[axis] + l.max[axis] <= r.min[axis] + r.max[axis]);
            }
        }
    }

    /// The five walls of a room and the six faces of a box standing in it
    /// (lifted off the floor a little): their centroids interleave along
    /// every axis, so no centroid bin parts them, and the size split beats
    /// the best bin.
    #[test]
    fn the_size_split_parts_a_room_from_what_stands_in_it() {
        let b = |min: [f32; 3], max: [f32; 3]| Box3A {
            min: Vec3A::from(min),
            max: Vec3A::from(max),
        };
        let mut boxes = vec![
            b([-1.0, -1.0, -1.0], [1.0, -1.0, 1.0]),
            b([-1.0, 1.0, -1.0], [1.0, 1.0, 1.0]),
            b([-1.0, -1.0, -1.0], [1.0, 1.0, -1.0]),
            b([-1.0, -1.0, -1.0], [-1.0, 1.0, 1.0]),
            b([1.0, -1.0, -1.0], [1.0, 1.0, 1.0]),
        ];
        let (lo, hi) = ([-0.3, -0.9, -0.2], [0.4, -0.3, 0.5]);
        for a in 0..3 {
            for side in [lo, hi] {
                let (mut min, mut max) = (lo, hi);
                (min[a], max[a]) = (side[a], side[a]);
                boxes.push(b(min, max));
            }
        }
        // Faces and walls interleaved, as a mesh may list them.
        let order = [5, 0, 6, 7, 1, 8, 2, 9, 3, 10, 4];
        let mut prims: Vec<BuildPrim> = order
            .iter()
            .map(|&i| BuildPrim {
                bounds: boxes[i],
                index: i as u32,
            })
            .collect();
        let (bounds, cb) = node_bounds(&prims);
        assert!(has_spanning_primitive(&prims, &bounds));
        let n = prims.len();
        let binned = best_split(&prims, &Binning::new(&cb, n), bounds.half_area()).unwrap();
        let (k, axis) = size_split(&mut prims, bounds.half_area(), binned.cost).unwrap();
        let walls = |p: &[BuildPrim]| p.iter().filter(|p| p.index < 5).count();
        // All five walls on one side (which fills its two blocks with the
        // box's largest faces), only faces on the other.
        let first = walls(&prims[..k]);
        assert!(
            0 < k && k < n && (first == 5 || first == 0),
            "k = {k}, {first} walls first"
        );
        // The lower set first along the axis returned.
        let centre = |p: &[BuildPrim]| {
            let b = p.iter().fold(Box3A::EMPTY, |a, p| a.union(p.bounds));
            (b.min + b.max)[axis]
        };
        assert!(centre(&prims[..k]) <= centre(&prims[k..]));
        // The primitives are all still there, and it finds no split below
        // its own cost (less a rounding margin).
        let mut ids: Vec<u32> = prims.iter().map(|p| p.index).collect();
        ids.sort();
        assert_eq!(ids, (0..11).collect::<Vec<u32>>());
        let area = |p: &[BuildPrim]| {
            p.iter()
                .fold(Box3A::EMPTY, |a, p| a.union(p.bounds))
                .half_area()
        };
        let cost = TRAVERSAL_COST
            + (area(&prims[..k]) * blocks(k as u32) + area(&prims[k..]) * blocks((n - k) as u32))
                / bounds.half_area();
        assert!(cost < binned.cost, "{cost} against {}", binned.cost);
        assert!(size_split(&mut prims, bounds.half_area(), cost - 1e-4).is_none());
    }

    /// Primitives of one size, as a mesh's, span no node, nor does a rod
    /// along one axis among them; a wall across two axes does.
    #[test]
    fn only_a_primitive_spanning_two_axes_asks_for_the_size_split() {
        let across = |min: Vec3A, max: Vec3A| BuildPrim {
            bounds: Box3A { min, max },
            index: 99,
        };
        for seed in 0..20u64 {
            let mut prims = random_prims(24, seed, false);
            let (bounds, _) = node_bounds(&prims);
            assert!(!has_spanning_primitive(&prims, &bounds), "seed {seed}");
            let (lo, hi) = (bounds.min, bounds.max);
            let mid = (lo + hi) * 0.5;
            prims.push(across(
                Vec3A::new(lo.x, mid.y, mid.z),
                Vec3A::new(hi.x, mid.y, mid.z),
            ));
            assert!(
                !has_spanning_primitive(&prims, &bounds),
                "seed {seed}, a rod"
            );
            prims.push(across(
                Vec3A::new(lo.x, mid.y, lo.z),
                Vec3A::new(hi.x, mid.y, hi.z),
            ));
            assert!(
                has_spanning_primitive(&prims, &bounds),
                "seed {seed}, a wall"
            );
        }
    }

    #[test]
    fn partition_puts_the_matching_elements_first() {
        let mut rng = Pcg32::new(3, 3);
        for n in 0..40 {
            let mut v: Vec<u32> = (0..n).map(|_| rng.next_u32() % 100).collect();
            let mut sorted = v.clone();
            let m = partition(&mut v, |&x| x < 37);
            assert!(v[..m].iter().all(|&x| x < 37) && v[m..].iter().all(|&x| x >= 37));
            v.sort();
            sorted.sort();
            assert_eq!(v, sorted);
        }
    }
}
