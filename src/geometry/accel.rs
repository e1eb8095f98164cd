//! The wide BVHs over one kind of primitive, collapsed from obvhs's binary trees, and their
//! closest-hit and any-hit traversals.
//!
//! Primitives are stored in the order of the BVH's leaves, so a traversal reads them
//! sequentially; [`Accel::original_index`] maps back to the input order. Large sets
//! ([`SPLIT_BUILD_MIN`] primitives or more) get two BVHs over the halves either side of the
//! median centroid, built on two cores; a closest hit visits the nearer half first.

use glam::Vec3;
use obvhs::{
    Boundable, BvhBuildParams, bvh2::reinsertion::ReinsertionOptimizer, ploc::PlocBuilder,
};
use rayon::prelude::*;

use super::{Ray, WideBvh, WideRay, wide};
use crate::simd::Kernels;

/// Primitive counts from which a BVH is built as two halves, one per core: the build takes about
/// half the wall time for a few percent more traversal. The split depends only on the
/// primitives, never on the thread count, so images do not either.
pub const SPLIT_BUILD_MIN: usize = 32_768;

/// Wide BVHs over one kind of primitive, with the primitives in BVH order in the form `P` that the
/// ray tests read: one BVH, or for large sets ([`SPLIT_BUILD_MIN`]) two over the halves on
/// either side of the centroids' median along their longest axis, built in parallel. Positions
/// run over the parts in turn.
#[derive(Clone, Debug)]
pub struct Accel<P> {
    pub(super) parts: Vec<Part>,
    /// The primitives in BVH order, the only copy kept.
    pub(super) primitives: Vec<P>,
    /// For each BVH position, the primitive's input position.
    original: Vec<u32>,
    /// The bounds of all parts, as (min, max).
    bounds: (Vec3, Vec3),
}

/// One BVH and where its primitives start among the accel's positions.
#[derive(Clone, Debug)]
pub(super) struct Part {
    /// The 8-wide tree with float child boxes, which the traversals and gathers walk.
    pub(super) wide: WideBvh,
    /// The bounds of the whole part.
    pub(super) bounds: obvhs::aabb::Aabb,
    pub(super) offset: usize,
}

impl<P> Accel<P> {
    /// Builds the BVHs over `primitives`, kept in BVH order as `P`; `None` when there is
    /// nothing to build them over.
    pub fn build<I>(primitives: &[I]) -> Option<Self>
    where
        I: Boundable + Clone + Send + Sync,
        P: for<'a> From<&'a I>,
    {
        if primitives.is_empty() {
            return None;
        }
        let split = primitives.len() >= SPLIT_BUILD_MIN;
        let groups = if split {
            let (low, high) = split_at_median(primitives);
            vec![low, high]
        } else {
            vec![(0..primitives.len() as u32).collect()]
        };
        let built: Vec<(WideBvh, obvhs::aabb::Aabb, Vec<u32>)> = groups
            .into_par_iter()
            .map(|group| {
                let subset: Vec<I> = group
                    .iter()
                    .map(|&i| primitives[i as usize].clone())
                    .collect();
                let (wide, bounds, order) = build_wide(&subset);
                let order = order.iter().map(|&k| group[k as usize]).collect();
                (wide, bounds, order)
            })
            .collect();
        let mut accel = Self {
            parts: Vec::with_capacity(built.len()),
            primitives: Vec::with_capacity(primitives.len()),
            original: Vec::with_capacity(primitives.len()),
            bounds: (Vec3::ZERO, Vec3::ZERO),
        };
        let mut all = obvhs::aabb::Aabb::empty();
        for (wide, bounds, order) in built {
            all = all.union(&bounds);
            accel.parts.push(Part {
                wide,
                bounds,
                offset: accel.primitives.len(),
            });
            accel
                .primitives
                .extend(order.iter().map(|&i| P::from(&primitives[i as usize])));
            accel.original.extend(order);
        }
        accel.bounds = (all.min.into(), all.max.into());
        Some(accel)
    }
}

/// The wide BVH over `primitives` from obvhs's `very_fast_build` binary tree (PLOC and
/// reinsertion), its bounds, and the primitives' order in its leaves. obvhs's slower presets
/// build longer and give no faster frames, through its CWBVH and through this wide BVH alike
/// (docs/performance.md).
fn build_wide<P: Boundable>(primitives: &[P]) -> (WideBvh, obvhs::aabb::Aabb, Vec<u32>) {
    let params = BvhBuildParams::very_fast_build();
    let mut bvh2 = PlocBuilder::with_capacity(primitives.len()).build(
        params.ploc_search_distance,
        primitives,
        (0..primitives.len() as u32).collect(),
        params.sort_precision,
        params.search_depth_threshold,
    );
    ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio, None);
    let (wide, order) =
        WideBvh::from_bvh2(&bvh2).expect("PLOC builds a non-empty tree with a primitive a leaf");
    (wide, bvh2.nodes[0].aabb, order)
}

/// The primitives (by input position) on either side of the median of their centroids along the
/// longest axis of the centroids' bounds.
fn split_at_median<P: Boundable + Sync>(primitives: &[P]) -> (Vec<u32>, Vec<u32>) {
    let centers: Vec<_> = primitives.par_iter().map(|p| p.aabb().center()).collect();
    let bounds = centers
        .iter()
        .fold(obvhs::aabb::Aabb::empty(), |mut b, &c| *b.extend(c));
    let axis = bounds.largest_axis();
    let key: Vec<f32> = centers.iter().map(|c| c[axis]).collect();
    let mut indices: Vec<u32> = (0..primitives.len() as u32).collect();
    let middle = indices.len() / 2;
    indices.select_nth_unstable_by(middle, |&a, &b| {
        key[a as usize].total_cmp(&key[b as usize]).then(a.cmp(&b))
    });
    let high = indices.split_off(middle);
    (indices, high)
}

impl<P> Accel<P> {
    /// The primitive at BVH position `index`.
    #[inline(always)]
    pub fn get(&self, index: u32) -> &P {
        &self.primitives[index as usize]
    }

    /// The input position of the primitive at BVH position `index`.
    pub fn original_index(&self, index: u32) -> u32 {
        self.original[index as usize]
    }

    /// Number of primitives.
    pub fn len(&self) -> usize {
        self.primitives.len()
    }

    /// Whether there are none (never true for a built `Accel`).
    pub fn is_empty(&self) -> bool {
        self.primitives.is_empty()
    }

    /// The bounds of everything in it, as (min, max).
    #[inline(always)]
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }

    /// Closest-hit traversal: `test` is asked for the distance of each primitive the ray may
    /// meet (infinity for a miss), with the ray's `tmax` at the nearest hit so far. Parts are
    /// visited nearest first and skipped once their bounds lie beyond the nearest hit.
    #[inline(always)]
    pub(super) fn closest<K: Kernels>(&self, kernels: K, ray: &Ray, test: &mut impl PrimitiveTest) {
        let mut query = WideRay::new(ray);
        let mut visit = |part: &Part, query: &mut WideRay| {
            if let Some(t) = wide::closest(kernels, &part.wide, query, part.offset, test) {
                query.tmax = t;
            }
        };
        match self.parts.as_slice() {
            [only] => visit(only, &mut query),
            [first, second] => {
                // The nearer half first; the other only when its box starts before the hit.
                let (a, b) = (query.entry(&first.bounds), query.entry(&second.bounds));
                let (near, far, far_entry) = if b < a {
                    (second, first, a)
                } else {
                    (first, second, b)
                };
                visit(near, &mut query);
                // Also at an entry equal to the hit: a triangle there at the same distance
                // with a lower position would win.
                if far_entry <= query.tmax {
                    visit(far, &mut query);
                }
            }
            _ => unreachable!("an Accel has one part or two halves"),
        }
    }

    /// Whether rays gain from going through it as packets: a packet shares node tests between
    /// its rays, which pays only where a ray visits more than the root.
    #[inline(always)]
    pub(super) fn packets_pay(&self) -> bool {
        self.parts.len() > 1 || self.parts[0].wide.nodes.len() > 1
    }

    /// Any-hit traversal: whether `test` reports a distance below the ray's `tmax` for some
    /// primitive.
    #[inline(always)]
    pub(super) fn any<K: Kernels>(
        &self,
        kernels: K,
        ray: &Ray,
        test: &mut impl PrimitiveTest,
    ) -> bool {
        let query = WideRay::new(ray);
        // A loop rather than `Iterator::any`, which would not be inlined into the caller's
        // instruction set level.
        for part in &self.parts {
            let reached = self.parts.len() == 1 || query.entry(&part.bounds) < query.tmax;
            if reached && wide::any(kernels, &part.wide, &query, part.offset, test) {
                return true;
            }
        }
        false
    }
}

/// A region of space whose primitives [`Accel::gather`] collects: a bundle's frustum, a shadow
/// packet's beam. Both tests may answer true for what lies outside, never false for what lies
/// inside.
pub(super) trait Region<P> {
    /// Whether the region may reach into the box from `min` to `max`.
    fn may_reach_box(&self, min: Vec3, max: Vec3) -> bool;
    /// Whether the region may reach `primitive` itself.
    fn may_reach(&self, primitive: &P) -> bool;
}

/// Up to `N` BVH positions, as [`Accel::gather`] collects them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Positions<const N: usize> {
    ids: [u32; N],
    len: usize,
}

impl<const N: usize> Default for Positions<N> {
    fn default() -> Self {
        Self {
            ids: [0; N],
            len: 0,
        }
    }
}

impl<const N: usize> Positions<N> {
    /// Adds `position` while fewer than `room` (at most `N`) are held; false when full.
    #[inline(always)]
    pub(super) fn push(&mut self, position: usize, room: usize) -> bool {
        if self.len >= room.min(N) {
            return false;
        }
        self.ids[self.len] = position as u32;
        self.len += 1;
        true
    }
}

impl<const N: usize> std::ops::Deref for Positions<N> {
    type Target = [u32];
    #[inline(always)]
    fn deref(&self) -> &[u32] {
        &self.ids[..self.len]
    }
}

impl<P> Accel<P> {
    /// Adds to `out` the positions of the primitives in leaves whose boxes `region` may reach
    /// and which it may reach themselves, walking at most `NODES` nodes; false when more than
    /// `room` would be held or more nodes would be walked. Every primitive inside the region is
    /// among them, since its box lies inside the boxes of all the nodes above it.
    #[inline(always)]
    pub(super) fn gather<R: Region<P>, const N: usize, const NODES: usize>(
        &self,
        region: &R,
        out: &mut Positions<N>,
        room: usize,
    ) -> bool {
        let mut visited = 0;
        let mut stack = [0u32; NODES];
        for part in &self.parts {
            let nodes = &part.wide.nodes;
            if nodes.is_empty() {
                continue;
            }
            let mut depth = 1;
            stack[0] = 0;
            while depth > 0 {
                depth -= 1;
                visited += 1;
                if visited > NODES {
                    return false;
                }
                let node = &nodes[stack[depth] as usize];
                for c in 0..8 {
                    let child = node.child[c];
                    if child == wide::EMPTY {
                        continue;
                    }
                    let min = Vec3::new(node.min[0][c], node.min[1][c], node.min[2][c]);
                    let max = Vec3::new(node.max[0][c], node.max[1][c], node.max[2][c]);
                    if !region.may_reach_box(min, max) {
                        continue;
                    }
                    if child & wide::LEAF != 0 {
                        for k in wide::leaf_primitives(child) {
                            let position = part.offset + k;
                            if region.may_reach(&self.primitives[position])
                                && !out.push(position, room)
                            {
                                return false;
                            }
                        }
                    } else {
                        if depth == NODES {
                            return false;
                        }
                        stack[depth] = child;
                        depth += 1;
                    }
                }
            }
        }
        true
    }
}

/// What a traversal asks of the primitives it reaches: the distance along the ray (with the
/// traversal's current `tmax`) at which it meets the primitive at `position` among the accel's
/// primitives, or infinity. A trait with an always-inlined method rather than a closure, so
/// that the test is compiled into the traversal loop at its instruction set level.
pub(super) trait PrimitiveTest {
    /// The distance to the primitive at `position` below `tmax` (the nearest hit so far), or
    /// infinity.
    fn distance(&mut self, tmax: f32, position: usize) -> f32;
}
