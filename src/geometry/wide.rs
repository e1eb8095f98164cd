//! An 8-wide BVH with float child boxes for the CPU, collapsed from obvhs's binary BVH, and its
//! closest-hit and any-hit traversals.
//!
//! obvhs's CWBVH is built for GPUs: child boxes quantized to bytes (80 bytes a node) and a
//! traversal that keeps its state in bit masks. On a CPU the masks cost more than the memory they
//! save, so the binary tree obvhs builds is collapsed here instead, each node with its eight
//! child boxes as exact floats, one array per plane ([`WideNode`]). The traversal goes on into the
//! nearest child a ray entered, keeps the others on a stack with the distance at which it
//! entered them, and drops a child whose entry lies beyond the nearest hit so far. Any-hit
//! traversal tests the leaves it enters at once.
//!
//! The node test is one of the [`Kernels`]: eight slab tests at once in AVX2, or a loop that
//! does exactly the same arithmetic, so every level finds the same children.

use super::Ray;
use super::accel::PrimitiveTest;
use crate::simd::Kernels;

/// A child slot with nothing in it.
pub(super) const EMPTY: u32 = u32::MAX;
/// Set in a child slot that holds a leaf: `LEAF | first << 4 | count`.
pub(super) const LEAF: u32 = 1 << 31;

/// The leaf-order positions of the primitives in the leaf child slot `leaf`
/// (`LEAF | first << 4 | count`).
#[inline(always)]
pub(super) fn leaf_primitives(leaf: u32) -> std::ops::Range<usize> {
    let first = ((leaf & !LEAF) >> 4) as usize;
    first..first + (leaf & 0xf) as usize
}

/// Eight child boxes, one array per plane (`min[axis][child]`), and what each child is.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct WideNode {
    /// The children's lower planes, by axis.
    pub min: [[f32; 8]; 3],
    /// The children's upper planes, by axis.
    pub max: [[f32; 8]; 3],
    /// Each child: a node index, a leaf (`LEAF | first << 4 | count`), or `EMPTY`.
    pub(super) child: [u32; 8],
}

/// A BVH of [`WideNode`]s; node 0 is the root.
#[derive(Clone, Debug, Default)]
pub struct WideBvh {
    pub(super) nodes: Vec<WideNode>,
}

/// Most primitives a binary subtree may hold to become one leaf. Six rather than fewer: a
/// scattered ray then meets a small subtree's triangles without a node test above them, while
/// a coherent packet's extra triangle tests about cancel what it saves on nodes.
pub(super) const MAX_LEAF: usize = 6;
/// Most primitives a leaf slot can name (`count` has four bits); binary leaves of up to this
/// many are taken whole.
pub(super) const LEAF_CAPACITY: usize = 15;

impl WideBvh {
    /// The 8-wide layout of obvhs's binary BVH `bvh2`, with its exact float boxes, and the
    /// order of its primitives (as `bvh2`'s primitive indices) in which the leaves hold them;
    /// `None` for an empty tree or one with a leaf of more than fifteen primitives.
    ///
    /// Each node takes the children of its binary subtree: the largest by surface area is
    /// opened until there are eight or only binary leaves are left, the way Embree and tinybvh
    /// collapse a binary tree. A child then left with at most six primitives (`MAX_LEAF`)
    /// becomes a leaf, any other child a node. Empty slots cost nothing in an eight-wide node
    /// test, so opening small children pays: their leaves get smaller boxes.
    pub fn from_bvh2(bvh2: &obvhs::bvh2::Bvh2) -> Option<(Self, Vec<u32>)> {
        let tree = &bvh2.nodes;
        let mut order = Vec::with_capacity(bvh2.primitive_indices.len());
        let root = tree.first()?;
        let empty = WideNode {
            min: [[f32::INFINITY; 8]; 3],
            max: [[f32::NEG_INFINITY; 8]; 3],
            child: [EMPTY; 8],
        };
        let mut walk = Vec::new();
        // A binary leaf, or a subtree small enough, becomes one leaf slot.
        let mut is_leaf = |n: u32| tree[n as usize].is_leaf() || holds_few(tree, n, &mut walk);
        // A wide node holds up to eight of the binary tree's nodes below it.
        let mut nodes = Vec::with_capacity(tree.len() / 7 + 1);
        nodes.push(empty);
        let mut gather = Vec::new();
        let mut pending = if is_leaf(0) {
            set_child(
                &mut nodes[0],
                0,
                &root.aabb,
                leaf(bvh2, 0, &mut order, &mut gather)?,
            );
            Vec::new()
        } else {
            vec![(0u32, 0u32)]
        };
        // (binary node, wide node it becomes), children before siblings' subtrees.
        while let Some((b, w)) = pending.pop() {
            let first = tree[b as usize].first_index;
            let mut children = [0u32; 8];
            children[..2].copy_from_slice(&[first, first + 1]);
            let mut n = 2;
            while n < 8 {
                let mut widest = None;
                let mut area = f32::NEG_INFINITY;
                for (i, &c) in children[..n].iter().enumerate() {
                    let node = &tree[c as usize];
                    if !node.is_leaf() {
                        let a = node.aabb.half_area();
                        if a > area {
                            (area, widest) = (a, Some(i));
                        }
                    }
                }
                let Some(i) = widest else { break };
                let opened = tree[children[i] as usize].first_index;
                children[i] = opened;
                children[n] = opened + 1;
                n += 1;
            }
            let inner = pending.len();
            for (slot, &c) in children[..n].iter().enumerate() {
                let child = if is_leaf(c) {
                    leaf(bvh2, c, &mut order, &mut gather)?
                } else {
                    nodes.push(empty);
                    pending.push((c, nodes.len() as u32 - 1));
                    nodes.len() as u32 - 1
                };
                set_child(&mut nodes[w as usize], slot, &tree[c as usize].aabb, child);
            }
            // Reversed to be popped in slot order, so leaves follow the nodes' slots depth first.
            pending[inner..].reverse();
        }
        Some((Self { nodes }, order))
    }
}

/// Puts a child with box `bounds` into `slot` of `node`.
fn set_child(node: &mut WideNode, slot: usize, bounds: &obvhs::aabb::Aabb, child: u32) {
    for axis in 0..3 {
        node.min[axis][slot] = bounds.min[axis];
        node.max[axis][slot] = bounds.max[axis];
    }
    node.child[slot] = child;
}

/// Whether the binary subtree under node `n` holds at most [`MAX_LEAF`] primitives. Every
/// binary leaf holds at least one, so such a subtree has at most `2 · MAX_LEAF − 1` nodes:
/// the walk stops there instead of counting a large subtree to its leaves.
fn holds_few(tree: &[obvhs::bvh2::node::Bvh2Node], n: u32, walk: &mut Vec<u32>) -> bool {
    walk.clear();
    walk.push(n);
    let (mut nodes, mut primitives) = (0, 0);
    while let Some(n) = walk.pop() {
        nodes += 1;
        if nodes > 2 * MAX_LEAF - 1 {
            return false;
        }
        let node = &tree[n as usize];
        if node.is_leaf() {
            primitives += node.prim_count as usize;
            if primitives > MAX_LEAF {
                return false;
            }
        } else {
            walk.extend([node.first_index, node.first_index + 1]);
        }
    }
    true
}

/// The leaf slot for the primitives under binary node `n`, appended to `order`; `None` when a
/// binary leaf there holds more than [`LEAF_CAPACITY`] primitives.
fn leaf(
    bvh2: &obvhs::bvh2::Bvh2,
    n: u32,
    order: &mut Vec<u32>,
    walk: &mut Vec<u32>,
) -> Option<u32> {
    let first = order.len() as u32;
    walk.push(n);
    while let Some(n) = walk.pop() {
        let node = &bvh2.nodes[n as usize];
        if node.is_leaf() {
            if node.prim_count as usize > LEAF_CAPACITY {
                return None;
            }
            let prims = node.first_index as usize..(node.first_index + node.prim_count) as usize;
            order.extend_from_slice(&bvh2.primitive_indices[prims]);
        } else {
            walk.push(node.first_index + 1);
            walk.push(node.first_index);
        }
    }
    Some(LEAF | first << 4 | (order.len() as u32 - first))
}

/// What the node test needs of a ray: where it starts, the inverse of its direction, which
/// plane of each axis it meets first, and the interval it is asked about.
#[derive(Clone, Copy, Debug)]
pub struct WideRay {
    /// Origin.
    pub origin: [f32; 3],
    /// 1 / direction, per axis (infinite for a zero component).
    pub inverse: [f32; 3],
    /// Whether the ray runs towards −axis, per axis (then it meets `max` first).
    pub negative: [bool; 3],
    /// Start of the interval.
    pub tmin: f32,
    /// End of the interval.
    pub tmax: f32,
}

impl WideRay {
    /// Where the ray enters `bounds` (the node test's arithmetic for one box); above `tmax`
    /// when it misses.
    #[inline(always)]
    pub fn entry(&self, bounds: &obvhs::aabb::Aabb) -> f32 {
        let max = |a: f32, b: f32| if a > b { a } else { b };
        let min = |a: f32, b: f32| if a < b { a } else { b };
        let (mut enter, mut leave) = (self.tmin, f32::INFINITY);
        for axis in 0..3 {
            let (first, second) = if self.negative[axis] {
                (bounds.max[axis], bounds.min[axis])
            } else {
                (bounds.min[axis], bounds.max[axis])
            };
            enter = max((first - self.origin[axis]) * self.inverse[axis], enter);
            leave = min((second - self.origin[axis]) * self.inverse[axis], leave);
        }
        if enter <= leave { enter } else { f32::INFINITY }
    }

    /// The node-test form of `ray`. A `-0.0` direction component counts as `+0.0`: its sign
    /// would pick the far plane as the near one and miss boxes the ray runs through.
    #[inline(always)]
    pub fn new(ray: &Ray) -> Self {
        let d = ray.direction + glam::Vec3::ZERO;
        let inverse = d.recip().to_array();
        Self {
            origin: ray.origin.to_array(),
            inverse,
            negative: [d.x < 0.0, d.y < 0.0, d.z < 0.0],
            tmin: ray.tmin,
            tmax: ray.tmax,
        }
    }
}

/// The portable node test: for each of the eight children, whether `ray` meets its box in
/// `[tmin, tmax]` (a bit per child) and where it enters it. Exactly the arithmetic of
/// `wide_node_hits_avx2`: `(plane − origin) · inverse` per plane, then the largest entry
/// and smallest exit, with `max`/`min` that return the second operand when either is NaN.
#[inline(always)]
pub fn wide_node_hits_portable(node: &WideNode, ray: &WideRay) -> (u32, [f32; 8]) {
    let max = |a: f32, b: f32| if a > b { a } else { b };
    let min = |a: f32, b: f32| if a < b { a } else { b };
    let mut near = [0.0f32; 8];
    let mut mask = 0;
    for (c, near) in near.iter_mut().enumerate() {
        let mut entry = [0.0f32; 3];
        let mut exit = [0.0f32; 3];
        for axis in 0..3 {
            let (first, second) = if ray.negative[axis] {
                (node.max[axis][c], node.min[axis][c])
            } else {
                (node.min[axis][c], node.max[axis][c])
            };
            entry[axis] = (first - ray.origin[axis]) * ray.inverse[axis];
            exit[axis] = (second - ray.origin[axis]) * ray.inverse[axis];
        }
        let enter = max(max(max(entry[0], entry[1]), entry[2]), ray.tmin);
        let leave = min(min(min(exit[0], exit[1]), exit[2]), ray.tmax);
        *near = enter;
        mask |= ((enter <= leave) as u32) << c;
    }
    (mask, near)
}

/// A traversal stack: the first entries in an array, cheap to set up for every ray, the rest (a
/// deep tree, seldom) in a vector that allocates only when it is used.
pub(super) struct Stack<E> {
    near: [E; 32],
    far: Vec<E>,
    len: usize,
}

impl<E: Copy + Default> Stack<E> {
    #[inline(always)]
    pub(super) fn new(first: E) -> Self {
        // A constant (all-zero) fill is a few vector stores, where a fill with `first` is a
        // loop of 32 stores, and a stack is set up for every ray.
        let mut stack = Self {
            near: [E::default(); 32],
            far: Vec::new(),
            len: 1,
        };
        stack.near[0] = first;
        stack
    }

    #[inline(always)]
    pub(super) fn push(&mut self, e: E) {
        if self.len < 32 {
            self.near[self.len] = e;
        } else {
            self.far.push(e);
        }
        self.len += 1;
    }

    #[inline(always)]
    pub(super) fn pop(&mut self) -> Option<E> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        if self.len < 32 {
            Some(self.near[self.len])
        } else {
            self.far.pop()
        }
    }
}

/// The nearest hit along `ray` among `bvh`'s primitives (`offset` plus their position in its
/// leaf order), asking `test` for each primitive the ray may meet; the nearest distance below
/// `ray.tmax`, if any.
#[inline(always)]
pub fn closest<K: Kernels>(
    kernels: K,
    bvh: &WideBvh,
    ray: &WideRay,
    offset: usize,
    test: &mut impl PrimitiveTest,
) -> Option<f32> {
    closest_below(kernels, bvh, 0, ray, offset, test)
}

/// [`closest`] in the subtree under `start` (a child slot's contents: a node index or a leaf).
#[inline(always)]
pub(super) fn closest_below<K: Kernels>(
    kernels: K,
    bvh: &WideBvh,
    start: u32,
    ray: &WideRay,
    offset: usize,
    test: &mut impl PrimitiveTest,
) -> Option<f32> {
    let mut query = *ray;
    let mut found = false;
    let mut stack = Stack::new((start, f32::NEG_INFINITY));
    // The nearest child a node test entered is visited next without going through the stack
    // (it was the one popped next); its entry lies below `tmax`, as the test asked.
    let mut next = stack.pop();
    while let Some((child, entry)) = next {
        if entry > query.tmax {
            next = stack.pop();
            continue;
        }
        if child & LEAF != 0 {
            for k in leaf_primitives(child) {
                let t = test.distance(query.tmax, offset + k);
                if t < query.tmax {
                    query.tmax = t;
                    found = true;
                }
            }
            next = stack.pop();
            continue;
        }
        let node = &bvh.nodes[child as usize];
        let (mask, near) = kernels.wide_node_hits(node, &query);
        next = descend(kernels, bvh, &mut stack, node, mask, &near);
    }
    found.then_some(query.tmax)
}

/// Pushes the children in `mask` but the nearest onto `stack` with their entry distances, in
/// slot order, and returns what the traversal visits next: that nearest child, or where
/// `mask` is empty the top of the stack.
#[inline(always)]
fn descend<K: Kernels, E: StackEntry>(
    kernels: K,
    bvh: &WideBvh,
    stack: &mut Stack<E>,
    node: &WideNode,
    mask: u32,
    near: &[f32; 8],
) -> Option<E> {
    if mask == 0 {
        return stack.pop();
    }
    let mut nearest = mask.trailing_zeros() as usize;
    let mut bits = mask & (mask - 1);
    while bits != 0 {
        let c = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let (far, close) = if near[c] < near[nearest] {
            (nearest, c)
        } else {
            (c, nearest)
        };
        let child = node.child[far];
        // Popped later, maybe much later: its node is on its way by then.
        if child & LEAF == 0 {
            kernels.prefetch(&bvh.nodes[child as usize]);
        }
        stack.push(E::new(child, near[far]));
        nearest = close;
    }
    Some(E::new(node.child[nearest], near[nearest]))
}

/// A traversal stack entry: a child slot's contents, with or without its entry distance.
trait StackEntry: Copy + Default {
    fn new(child: u32, entry: f32) -> Self;
}

impl StackEntry for (u32, f32) {
    #[inline(always)]
    fn new(child: u32, entry: f32) -> Self {
        (child, entry)
    }
}

impl StackEntry for u32 {
    #[inline(always)]
    fn new(child: u32, _: f32) -> Self {
        child
    }
}

/// Whether `test` reports a distance below `ray.tmax` for some primitive of `bvh` (`offset`
/// plus its position in leaf order); stops at the first.
#[inline(always)]
pub fn any<K: Kernels>(
    kernels: K,
    bvh: &WideBvh,
    ray: &WideRay,
    offset: usize,
    test: &mut impl PrimitiveTest,
) -> bool {
    any_below(kernels, bvh, 0, ray, offset, test)
}

/// [`any`] in the subtree under `start` (a child slot's contents: a node index or a leaf).
#[inline(always)]
pub(super) fn any_below<K: Kernels>(
    kernels: K,
    bvh: &WideBvh,
    start: u32,
    ray: &WideRay,
    offset: usize,
    test: &mut impl PrimitiveTest,
) -> bool {
    let query = *ray;
    let mut stack = Stack::new(start);
    // The nearest inner child entered is visited next without going through the stack.
    let mut next = stack.pop();
    while let Some(child) = next {
        if child & LEAF != 0 {
            if any_in_leaf(child, &query, offset, test) {
                return true;
            }
            next = stack.pop();
            continue;
        }
        let node = &bvh.nodes[child as usize];
        let (mask, near) = kernels.wide_node_hits(node, &query);
        // Leaves entered are tested at once, not pushed and popped: any hit gives the answer,
        // so the order of the tests does not change it.
        let mut inner = 0;
        let mut bits = mask;
        while bits != 0 {
            let c = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let child = node.child[c];
            if child & LEAF == 0 {
                inner |= 1 << c;
            } else if any_in_leaf(child, &query, offset, test) {
                return true;
            }
        }
        next = descend(kernels, bvh, &mut stack, node, inner, &near);
    }
    false
}

/// Whether `test` reports a distance below `ray.tmax` for a primitive of the leaf child slot
/// `leaf` (whose positions start at `offset`).
#[inline(always)]
fn any_in_leaf(leaf: u32, ray: &WideRay, offset: usize, test: &mut impl PrimitiveTest) -> bool {
    for k in leaf_primitives(leaf) {
        if test.distance(ray.tmax, offset + k) < ray.tmax {
            return true;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::simd::{Simd, SimdWork};

    /// Every node of `bvh` against every ray, with one level's kernel.
    struct AllNodes<'a>(&'a WideBvh, &'a [WideRay]);

    impl SimdWork for AllNodes<'_> {
        type Output = Vec<(u32, [u32; 8])>;
        #[inline(always)]
        fn run<K: Kernels>(self, kernels: K) -> Self::Output {
            let AllNodes(bvh, rays) = self;
            rays.iter()
                .flat_map(|ray| {
                    bvh.nodes.iter().map(move |node| {
                        let (mask, near) = kernels.wide_node_hits(node, ray);
                        (mask, near.map(f32::to_bits))
                    })
                })
                .collect()
        }
    }

    /// `count` triangles of edges up to 0.4 somewhere in a 10-wide cube.
    fn small_triangles(
        random: &mut impl FnMut() -> f32,
        count: usize,
    ) -> Vec<super::super::Triangle> {
        (0..count)
            .map(|_| {
                let c = Vec3::new(random(), random(), random()) * 10.0;
                let mut corner = || c + Vec3::new(random(), random(), random()) * 0.4;
                super::super::Triangle {
                    vertices: [corner(), corner(), corner()],
                }
            })
            .collect()
    }

    /// Checks that `bvh`'s leaves hold each of `boxes`' indices once, in `order`, and that every
    /// child box holds what lies under it; returns the largest leaf.
    fn check_layout(bvh: &WideBvh, order: &[u32], boxes: &[obvhs::aabb::Aabb]) -> usize {
        let mut seen = vec![0u32; boxes.len()];
        let mut largest = 0;
        let mut visits = vec![0u32; bvh.nodes.len()];
        let mut pending = vec![0usize];
        let contains = |node: &WideNode, slot: usize, b: &obvhs::aabb::Aabb| {
            (0..3).all(|a| node.min[a][slot] <= b.min[a] && b.max[a] <= node.max[a][slot])
        };
        while let Some(n) = pending.pop() {
            visits[n] += 1;
            let node = &bvh.nodes[n];
            for slot in 0..8 {
                let child = node.child[slot];
                if child == EMPTY {
                    continue;
                }
                if child & LEAF != 0 {
                    let prims = leaf_primitives(child);
                    largest = largest.max(prims.len());
                    for k in prims {
                        seen[order[k] as usize] += 1;
                        assert!(contains(node, slot, &boxes[order[k] as usize]));
                    }
                } else {
                    let inner = &bvh.nodes[child as usize];
                    for c in 0..8 {
                        if inner.child[c] != EMPTY {
                            let b = obvhs::aabb::Aabb::new(
                                Vec3::new(inner.min[0][c], inner.min[1][c], inner.min[2][c]).into(),
                                Vec3::new(inner.max[0][c], inner.max[1][c], inner.max[2][c]).into(),
                            );
                            assert!(contains(node, slot, &b));
                        }
                    }
                    pending.push(child as usize);
                }
            }
        }
        assert!(seen.iter().all(|&s| s == 1), "each primitive in one leaf");
        assert!(visits.iter().all(|&v| v == 1), "each node reached once");
        largest
    }

    /// The primitives in the leaves under node `n`.
    fn primitives_under(bvh: &WideBvh, n: u32) -> usize {
        let node = &bvh.nodes[n as usize];
        let children = node.child.iter().filter(|&&c| c != EMPTY);
        children
            .map(|&c| match c & LEAF {
                0 => primitives_under(bvh, c),
                _ => leaf_primitives(c).len(),
            })
            .sum()
    }

    #[test]
    fn a_binary_leaf_too_large_for_a_leaf_slot_gives_no_tree() {
        use obvhs::bvh2::{Bvh2, node::Bvh2Node};
        let unit = obvhs::aabb::Aabb::new(Vec3::ZERO.into(), Vec3::ONE.into());
        let tree = |left: u32| Bvh2 {
            nodes: vec![
                Bvh2Node {
                    aabb: unit,
                    prim_count: 0,
                    first_index: 1,
                    ..Default::default()
                },
                Bvh2Node {
                    aabb: unit,
                    prim_count: left,
                    first_index: 0,
                    ..Default::default()
                },
                Bvh2Node {
                    aabb: unit,
                    prim_count: 1,
                    first_index: left,
                    ..Default::default()
                },
            ],
            primitive_indices: (0..=left).collect(),
            ..Default::default()
        };
        let (bvh, order) = WideBvh::from_bvh2(&tree(LEAF_CAPACITY as u32)).unwrap();
        assert_eq!(primitives_under(&bvh, 0), LEAF_CAPACITY + 1);
        assert_eq!(order.len(), LEAF_CAPACITY + 1);
        assert!(WideBvh::from_bvh2(&tree(LEAF_CAPACITY as u32 + 1)).is_none());
    }

    #[test]
    fn collapsed_trees_hold_every_primitive_once_inside_their_boxes() {
        let mut random = super::super::test_random(0x9e37_79b9);
        for count in [1, 2, 3, 4, 9, 700] {
            let triangles = small_triangles(&mut random, count);
            let boxes: Vec<_> = triangles.iter().map(obvhs::Boundable::aabb).collect();
            let params = obvhs::BvhBuildParams::very_fast_build();
            let ploc = obvhs::ploc::PlocBuilder::with_capacity(count).build(
                params.ploc_search_distance,
                &triangles,
                (0..count as u32).collect(),
                params.sort_precision,
                params.search_depth_threshold,
            );
            let (bvh, order) = WideBvh::from_bvh2(&ploc).unwrap();
            assert!(check_layout(&bvh, &order, &boxes) <= MAX_LEAF);
            // A child small enough to be a leaf is one.
            for node in &bvh.nodes {
                for &child in &node.child {
                    if child != EMPTY && child & LEAF == 0 {
                        assert!(primitives_under(&bvh, child) > MAX_LEAF, "{count}");
                    }
                }
            }
            // obvhs's own binary build merges leaves of up to eight primitives.
            let mut time = std::time::Duration::ZERO;
            let merged = obvhs::bvh2::builder::build_bvh2(&triangles, params, &mut time);
            let (bvh, order) = WideBvh::from_bvh2(&merged).unwrap();
            assert!(check_layout(&bvh, &order, &boxes) <= LEAF_CAPACITY);
        }
    }

    #[test]
    fn every_level_s_node_test_gives_the_portable_bits() {
        // Random triangles' BVH; rays of every octant, axis-parallel ones (infinite inverse)
        // and ones starting exactly on a child's plane (0 · ∞ = NaN in the slab test).
        let mut random = super::super::test_random(0x1234_5678);
        let triangles = small_triangles(&mut random, 2000);
        let accel = super::super::Accel::<super::super::PackedTriangle>::build(&triangles).unwrap();
        let bvh = &accel.parts[0].wide;
        let on_plane = bvh.nodes[0].min[0][0];
        let rays: Vec<WideRay> = (0..300)
            .map(|i| {
                let mut origin = Vec3::new(random(), random(), random()) * 14.0;
                let mut direction =
                    (Vec3::new(random(), random(), random()) * 10.0 - origin).normalize();
                if i % 7 == 0 {
                    direction = Vec3::new(0.0, -1.0, 0.0);
                }
                if i % 11 == 0 {
                    origin.x = on_plane;
                    direction = Vec3::new(0.0, 0.6, -0.8);
                }
                let tmax = if i % 3 == 0 { 6.0 } else { f32::INFINITY };
                WideRay::new(&Ray::new(origin, direction, tmax))
            })
            .collect();
        let portable = Simd::PORTABLE.dispatch(AllNodes(bvh, &rays));
        let hits = portable.iter().filter(|(mask, _)| *mask != 0).count();
        assert!(hits > 1000, "{hits} node tests hit");
        for simd in Simd::supported() {
            assert!(
                simd.dispatch(AllNodes(bvh, &rays)) == portable,
                "{:?} differs from portable",
                simd.level()
            );
        }
    }
}
