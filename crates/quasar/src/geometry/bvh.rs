//! A binned-SAH bounding volume hierarchy, flattened in depth-first order.
//!
//! Build: at each node, primitives are binned by centroid into 32 bins on
//! all three axes in one pass and split where the surface area heuristic
//! (Goldsmith & Salmon 1987; binning after Wald 2007) is cheapest. Leaf
//! costs count blocks of [`BLOCK`] primitives, the unit the SIMD triangle
//! test works in (as Embree's builders do), so leaves come out nearly full.
//! Subtrees with many primitives are built in parallel (`rayon::join`).
//! Below depth [`SAH_DEPTH`] splits are object medians, which halve, so the
//! tree is never deeper than `SAH_DEPTH + log2(n)` levels.
//!
//! This binary tree is the build stage of [`super::bvh_wide::WideBvh`], the
//! hierarchy rays traverse; its own traversal (near child first by the
//! ray's direction sign) is kept as a reference.

use super::aabb::Aabb;
use super::ray::Ray;
use glam::Vec3A;
use std::mem::MaybeUninit;

const BINS: usize = 32;
const _: () = assert!(BINS.is_power_of_two());
static HIST: [std::sync::atomic::AtomicUsize; 64] = [const { std::sync::atomic::AtomicUsize::new(0) }; 64];
/// Largest leaf, in primitives.
pub(crate) const MAX_LEAF: usize = 16;
/// Primitives per SIMD block (a triangle packet).
pub(crate) const BLOCK: usize = 4;
/// Cost of a traversal step relative to one block test. A lower cost
/// gives the wide collapse smaller binary leaves to work with (it cannot
/// split one): at ¼, two walls of a room no longer share a leaf whose box
/// spans the room, and the Cornell box renders with 5.6 % fewer
/// instructions (bunny box 2.0 %), but the bunny's build took 33.4 ms
/// instead of 26.3 (the target is 30): the binned split search is costly
/// for the many small nodes it adds. Kept at 1 until that search is cheaper.
const TRAVERSAL_COST_: f32 = 1.0;
#[allow(non_snake_case)]
fn TRAVERSAL_COST() -> f32 { static C: std::sync::OnceLock<f32> = std::sync::OnceLock::new(); *C.get_or_init(|| std::env::var("QTC").ok().and_then(|v| v.parse().ok()).unwrap_or(TRAVERSAL_COST_)) }
#[allow(non_snake_case)]
fn EXMAX() -> usize { static C: std::sync::OnceLock<usize> = std::sync::OnceLock::new(); *C.get_or_init(|| std::env::var("QEX").ok().and_then(|v| v.parse().ok()).unwrap_or(EXHAUSTIVE_MAX).min(EXHAUSTIVE_MAX)) }
/// Nodes of at most this many primitives are split by trying every
/// partition into two sets (`2^(n-1) - 1` of them).
const EXHAUSTIVE_MAX: usize = BLOCK;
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
        if std::env::var("QHIST").is_ok() {
            let h: Vec<usize> = HIST.iter().map(|a| a.swap(0, std::sync::atomic::Ordering::Relaxed)).collect();
            let leaves = nodes.iter().filter(|n| n.count > 0).count();
            eprintln!("nodes {} leaves {} hist {:?}", nodes.len(), leaves, h);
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
    HIST[n.min(63)].fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let leaf_cost = blocks(n as u32);
    let mid = if n <= 1 {
        None
    } else if depth >= SAH_DEPTH {
        (n > BLOCK).then(|| median_split(prims, &cb))
    } else if n <= EXMAX() {
        exhaustive_split(prims, &bounds, leaf_cost)
    } else {
        let binning = Binning::new(&cb, n);
        match best_split(prims, &binning, bounds.half_area()) {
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
    let Bins { counts, boxes } = &bins;
    let n = prims.len() as u32;
    // The least `A_L·blocks_L + A_R·blocks_R` (the SAH cost before the
    // constant traversal term and the division by the parent's area).
    let (mut best, mut best_axis, mut best_bin) = (f32::INFINITY, 0, 0);
    let mut right_cost = [0.0f32; BINS];
    for axis in 0..3 {
        if binning.scale[axis] == 0.0 {
            continue;
        }
        let counts = &counts[axis];
        // SAFETY: the sweeps read bins below `nb`, initialized above.
        let bin_box = |i: usize| unsafe { boxes[axis][i].assume_init() };
        // Sweep from the right to get suffix costs.
        let (mut acc, mut cnt) = (Box3A::EMPTY, 0u32);
        for i in (1..nb).rev() {
            acc = acc.union(bin_box(i));
            cnt += counts[i];
            right_cost[i] = acc.half_area() * blocks(cnt);
        }
        let (mut acc, mut cnt) = (Box3A::EMPTY, 0u32);
        for i in 1..nb {
            acc = acc.union(bin_box(i - 1));
            cnt += counts[i - 1];
            if cnt == 0 || cnt == n {
                continue;
            }
            let cost = acc.half_area() * blocks(cnt) + right_cost[i];
            if cost < best {
                (best, best_axis, best_bin) = (cost, axis, i);
            }
        }
    }
    (best < f32::INFINITY).then(|| Split {
        axis: best_axis,
        bin: best_bin as u32,
        cost: TRAVERSAL_COST() + best / parent_area,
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
    let (mut best, mut best_mask) = ((leaf_cost - TRAVERSAL_COST()) * parent_area, 0);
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
    let d = (b.min + b.max) - (a.min + a.max);
    let e = d.abs();
    let axis = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let lower = if d[axis] >= 0.0 { best_mask } else { full ^ best_mask };
    let mut tmp = [prims[0]; EXHAUSTIVE_MAX];
    let mut k = 0;
    for side in [true, false] {
        for (i, p) in prims.iter().enumerate() {
            if (lower & (1 << i) != 0) == side {
                tmp[k] = *p;
                k += 1;
            }
        }
        if side {
            // `k` is now the first set's size.
            best_mask = k;
        }
    }
    prims.copy_from_slice(&tmp[..n]);
    Some((best_mask, axis))
}
