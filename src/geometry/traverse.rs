//! Closest-hit and any-hit traversal of an obvhs CWBVH, driven by obvhs's own `traverse!`
//! macro, with the node test of the chosen [`Kernels`].
//!
//! obvhs's node test widens the 48 quantized child planes to `f32` one byte at a time and tests
//! four children per step. With AVX2 ([`cwbvh_node_hits_avx2`]) each plane array is one 8-byte
//! load widened in two instructions and the eight slab tests run in one register. Each lane does
//! exactly obvhs's arithmetic (unfused multiply and add, the same min/max order, entry clamped at
//! obvhs's `EPSILON`), so the children found, and therefore the images, are bit for bit those of
//! obvhs's own test, which is the portable kernel.

use glam::UVec2;
use obvhs::cwbvh::{CwBvh, node::CwBvhNode};

use super::accel::PrimitiveTest;
use crate::simd::Kernels;

/// The closest hit along `ray`: `test` gets the ray (its `tmax` at the nearest hit so far) and
/// a primitive position (`offset` plus the position in `bvh`'s leaf order) and returns the hit
/// distance (infinity for none). Returns the nearest distance below the initial `tmax`, if any.
#[inline(always)]
pub fn closest<K: Kernels>(
    kernels: K,
    bvh: &CwBvh,
    ray: &obvhs::ray::Ray,
    offset: usize,
    test: &mut impl PrimitiveTest,
) -> Option<f32> {
    let mut query = *ray;
    let mut state = bvh.new_traversal(ray.direction);
    let mut node: &CwBvhNode;
    let mut found = false;
    obvhs::traverse!(
        bvh,
        node,
        state,
        kernels.cwbvh_node_hits(node, &query, state.oct_inv4),
        {
            let t = test.distance(&query, offset + state.primitive_id as usize);
            if t < query.tmax {
                query.tmax = t;
                found = true;
            }
        }
    );
    found.then_some(query.tmax)
}

/// Whether `test` reports a distance below `ray.tmax` for some primitive (at `offset` plus its
/// position in `bvh`'s leaf order); stops at the first.
#[inline(always)]
pub fn any<K: Kernels>(
    kernels: K,
    bvh: &CwBvh,
    ray: &obvhs::ray::Ray,
    offset: usize,
    test: &mut impl PrimitiveTest,
) -> bool {
    let mut state = bvh.new_traversal(ray.direction);
    let mut node: &CwBvhNode;
    let mut occluded = false;
    'traversal: {
        obvhs::traverse!(
            bvh,
            node,
            state,
            kernels.cwbvh_node_hits(node, ray, state.oct_inv4),
            {
                if test.distance(ray, offset + state.primitive_id as usize) < ray.tmax {
                    occluded = true;
                    break 'traversal;
                }
            }
        );
    }
    occluded
}

/// obvhs's lower clamp of a child's entry distance (`cwbvh::node::EPSILON`, private there).
#[cfg(target_arch = "x86_64")]
const ENTRY_EPSILON: f32 = 0.0001;

/// The hit mask of obvhs's `CwBvhNode::intersect_ray` (children hit by `ray`, encoded for the
/// traversal order of octant `oct_inv4`), all eight children at once in AVX2 registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn cwbvh_node_hits_avx2(node: &CwBvhNode, ray: &obvhs::ray::Ray, oct_inv4: u32) -> u32 {
    use std::arch::x86_64::*;

    // obvhs's `compute_extent() * inv_direction` and `(p - origin) * inv_direction`, one axis
    // at a time: as scalars the node's corner is not loaded as one vector with the `imask` byte
    // beside it, which the traversal would then have to extract on its critical path.
    let extent = |e: u8| f32::from_bits((e as u32) << 23);
    let scale = glam::Vec3A::new(
        extent(node.e[0]) * ray.inv_direction.x,
        extent(node.e[1]) * ray.inv_direction.y,
        extent(node.e[2]) * ray.inv_direction.z,
    );
    let shift = glam::Vec3A::new(
        (node.p.x - ray.origin.x) * ray.inv_direction.x,
        (node.p.y - ray.origin.y) * ray.inv_direction.y,
        (node.p.z - ray.origin.z) * ray.inv_direction.z,
    );
    let widen = |bytes: u64| _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(bytes as i64));
    // The distances to one axis's near and far planes of all children: the ray's sign picks
    // which quantized plane comes first.
    let axis = |negative: bool, min: &[u8; 8], max: &[u8; 8], scale: f32, shift: f32| {
        let (near, far) = if negative { (max, min) } else { (min, max) };
        let distance = |plane: &[u8; 8]| {
            let q = _mm256_cvtepi32_ps(widen(u64::from_le_bytes(*plane)));
            _mm256_add_ps(
                _mm256_mul_ps(q, _mm256_set1_ps(scale)),
                _mm256_set1_ps(shift),
            )
        };
        (distance(near), distance(far))
    };
    let x = axis(
        ray.direction.x < 0.0,
        &node.child_min_x,
        &node.child_max_x,
        scale.x,
        shift.x,
    );
    let y = axis(
        ray.direction.y < 0.0,
        &node.child_min_y,
        &node.child_max_y,
        scale.y,
        shift.y,
    );
    let z = axis(
        ray.direction.z < 0.0,
        &node.child_min_z,
        &node.child_max_z,
        scale.z,
        shift.z,
    );
    let entry = _mm256_max_ps(x.0, _mm256_max_ps(y.0, z.0));
    let exit = _mm256_min_ps(x.1, _mm256_min_ps(y.1, z.1));
    let entry = _mm256_max_ps(entry, _mm256_set1_ps(ENTRY_EPSILON));
    let exit = _mm256_min_ps(exit, _mm256_set1_ps(ray.tmax));
    let hit = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(entry, exit));
    // Each hit child contributes its bits shifted to its index; missed or empty ones nothing.
    let (child_bits8, bit_index8) = node.get_child_and_index_bits(oct_inv4);
    let bits = _mm256_and_si256(
        _mm256_sllv_epi32(widen(child_bits8), widen(bit_index8)),
        hit,
    );
    let half = _mm_or_si128(
        _mm256_castsi256_si128(bits),
        _mm256_extracti128_si256::<1>(bits),
    );
    let quarter = _mm_or_si128(half, _mm_shuffle_epi32::<0b01_00_11_10>(half));
    let one = _mm_or_si128(quarter, _mm_shuffle_epi32::<0b10_11_00_01>(quarter));
    _mm_cvtsi128_si32(one) as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;
    use obvhs::{BvhBuildParams, cwbvh::builder::build_cwbvh_from_tris, triangle::Triangle};

    /// Every node against every ray, with one level's kernel.
    struct AllNodes<'a>(&'a CwBvh, &'a [obvhs::ray::Ray]);
    impl crate::simd::SimdWork for AllNodes<'_> {
        type Output = Vec<u32>;
        #[inline(always)]
        fn run<K: Kernels>(self, kernels: K) -> Vec<u32> {
            let AllNodes(bvh, rays) = self;
            rays.iter()
                .flat_map(|ray| {
                    let oct_inv4 = bvh.new_traversal(ray.direction).oct_inv4;
                    bvh.nodes
                        .iter()
                        .map(move |node| kernels.cwbvh_node_hits(node, ray, oct_inv4))
                })
                .collect()
        }
    }

    #[test]
    fn every_level_s_node_test_matches_obvhs_on_every_node() {
        // Oracle: obvhs's scalar node test, on every node of a BVH over random triangles, for
        // rays of every octant (and axis-parallel ones, with infinite inverse components); every
        // level this CPU supports must give its bits.
        let mut random = super::super::test_random(0x9e37_79b9);
        let triangles: Vec<Triangle> = (0..3000)
            .map(|_| {
                let c = Vec3A::new(random(), random(), random()) * 10.0;
                let mut corner = || c + Vec3A::new(random(), random(), random()) * 0.4;
                Triangle {
                    v0: corner(),
                    v1: corner(),
                    v2: corner(),
                }
            })
            .collect();
        let bvh = build_cwbvh_from_tris(
            &triangles,
            BvhBuildParams::very_fast_build(),
            &mut Default::default(),
        );
        let rays: Vec<obvhs::ray::Ray> = (0..400)
            .map(|i| {
                let origin = Vec3A::new(random(), random(), random()) * 14.0;
                let target = Vec3A::new(random(), random(), random()) * 10.0;
                let mut direction = target - origin;
                if i % 10 == 0 {
                    direction = Vec3A::new(0.0, 0.0, -1.0);
                }
                let direction = direction.normalize() + Vec3A::ZERO;
                let tmax = if i % 3 == 0 { 5.0 } else { f32::INFINITY };
                obvhs::ray::Ray::new(origin, direction, 0.0, tmax)
            })
            .collect();
        let expected: Vec<u32> = rays
            .iter()
            .flat_map(|ray| {
                let oct_inv4 = bvh.new_traversal(ray.direction).oct_inv4;
                bvh.nodes
                    .iter()
                    .map(move |node| node.intersect_ray_basic(ray, oct_inv4))
            })
            .collect();
        let levels = crate::simd::Simd::supported();
        for simd in &levels {
            let found = simd.dispatch(AllNodes(&bvh, &rays));
            assert!(found == expected, "{:?} differs from obvhs", simd.level());
        }
        let (compared, hits) = (expected.len(), expected.iter().filter(|&&m| m != 0).count());
        eprintln!("{compared} node tests agree at {} levels", levels.len());
        // A ray meets a handful of the 398 nodes; these rays meet about seven each.
        assert!(hits > 2000, "{hits} of {compared} nodes hit");
    }
}
