//! Closest-hit and any-hit traversal of an obvhs CWBVH, driven by obvhs's own `traverse!`
//! macro, with a node test that checks all eight children at once.
//!
//! obvhs 0.4's node test widens the 48 quantised child planes to `f32` one byte at a time and
//! tests four children per step; on the 642-triangle `meshes` scene it was a third of all
//! instructions. With AVX2 (the build targets x86-64-v3) each plane array is one 8-byte load
//! widened in two instructions and the eight slab tests run in one register. Each lane does
//! exactly obvhs's arithmetic (unfused multiply and add, the same min/max order, entry clamped
//! at obvhs's `EPSILON`), so the children found, and therefore the images, are bit for bit those
//! of obvhs's `ray_traverse`. Without AVX2 obvhs's own node test is used.

use glam::UVec2;
use obvhs::cwbvh::{CwBvh, node::CwBvhNode};

/// obvhs's lower clamp of a child's entry distance (`cwbvh::node::EPSILON`, private there).
const ENTRY_EPSILON: f32 = 0.0001;

/// The closest hit along `ray`: `hit` gets the ray (its `tmax` at the nearest hit so far) and a
/// primitive position in `bvh`'s leaf order and returns the hit distance (infinity for none).
/// Returns the nearest distance below the initial `tmax`, if any.
#[inline]
pub fn closest(
    bvh: &CwBvh,
    ray: &obvhs::ray::Ray,
    mut hit: impl FnMut(&obvhs::ray::Ray, usize) -> f32,
) -> Option<f32> {
    let mut query = *ray;
    let mut state = bvh.new_traversal(ray.direction);
    let mut node: &CwBvhNode;
    let mut found = false;
    obvhs::traverse!(
        bvh,
        node,
        state,
        intersect_node(node, &query, state.oct_inv4),
        {
            let t = hit(&query, state.primitive_id as usize);
            if t < query.tmax {
                query.tmax = t;
                found = true;
            }
        }
    );
    found.then_some(query.tmax)
}

/// Whether `hit` reports a distance below `ray.tmax` for some primitive (by position in `bvh`'s
/// leaf order); stops at the first.
#[inline]
pub fn any(bvh: &CwBvh, ray: &obvhs::ray::Ray, mut hit: impl FnMut(usize) -> f32) -> bool {
    let mut state = bvh.new_traversal(ray.direction);
    let mut node: &CwBvhNode;
    let mut occluded = false;
    'traversal: {
        obvhs::traverse!(
            bvh,
            node,
            state,
            intersect_node(node, ray, state.oct_inv4),
            {
                if hit(state.primitive_id as usize) < ray.tmax {
                    occluded = true;
                    break 'traversal;
                }
            }
        );
    }
    occluded
}

/// The hit mask of obvhs's `CwBvhNode::intersect_ray` (children hit by `ray`, encoded for the
/// traversal order of octant `oct_inv4`), all eight children at once in AVX2 registers
/// (safe_arch's safe wrappers of the intrinsics).
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
#[inline(always)]
fn intersect_node(node: &CwBvhNode, ray: &obvhs::ray::Ray, oct_inv4: u32) -> u32 {
    use safe_arch::*;

    let scale = node.compute_extent() * ray.inv_direction;
    let shift = (glam::Vec3A::from(node.p) - ray.origin) * ray.inv_direction;
    let widen =
        |bytes: u64| convert_to_i16_m256i_from_lower8_u8_m128i(set_i64_m128i_s(bytes as i64));
    // The distances to one axis's near and far planes of all children: the ray's sign picks
    // which quantised plane comes first.
    let axis = |negative: bool, min: &[u8; 8], max: &[u8; 8], scale: f32, shift: f32| {
        let (near, far) = if negative { (max, min) } else { (min, max) };
        let distance = |plane: &[u8; 8]| {
            let q = convert_to_m256_from_i32_m256i(widen(u64::from_le_bytes(*plane)));
            add_m256(mul_m256(q, set_splat_m256(scale)), set_splat_m256(shift))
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
    let entry = max_m256(x.0, max_m256(y.0, z.0));
    let exit = min_m256(x.1, min_m256(y.1, z.1));
    let entry = max_m256(entry, set_splat_m256(ENTRY_EPSILON));
    let exit = min_m256(exit, set_splat_m256(ray.tmax));
    let hit = cast_to_m256i_from_m256(cmp_op_mask_m256::<{ cmp_op!(LessEqualOrdered) }>(
        entry, exit,
    ));
    // Each hit child contributes its bits shifted to its index; missed or empty ones nothing.
    let (child_bits8, bit_index8) = node.get_child_and_index_bits(oct_inv4);
    let bits = bitand_m256i(
        shl_each_u32_m256i(widen(child_bits8), widen(bit_index8)),
        hit,
    );
    let half = bitor_m128i(
        cast_to_m128i_from_m256i(bits),
        extract_m128i_m256i::<1>(bits),
    );
    let quarter = bitor_m128i(half, shuffle_ai_f32_all_m128i::<0b01_00_11_10>(half));
    let one = bitor_m128i(quarter, shuffle_ai_f32_all_m128i::<0b10_11_00_01>(quarter));
    get_i32_from_m128i_s(one) as u32
}

/// Without AVX2: obvhs's own node test.
#[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
#[inline(always)]
fn intersect_node(node: &CwBvhNode, ray: &obvhs::ray::Ray, oct_inv4: u32) -> u32 {
    node.intersect_ray(ray, oct_inv4)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;
    use obvhs::{BvhBuildParams, cwbvh::builder::build_cwbvh_from_tris, triangle::Triangle};

    #[test]
    fn node_test_matches_obvhs_on_every_node() {
        // Oracle: obvhs's own node test, on every node of a BVH over random triangles, for rays
        // of every octant (and axis-parallel ones, with infinite inverse components).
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
        let mut compared = 0;
        let mut hits = 0;
        for i in 0..400 {
            let origin = Vec3A::new(random(), random(), random()) * 14.0;
            let target = Vec3A::new(random(), random(), random()) * 10.0;
            let mut direction = target - origin;
            if i % 10 == 0 {
                direction = Vec3A::new(0.0, 0.0, -1.0);
            }
            let direction = direction.normalize() + Vec3A::ZERO;
            let tmax = if i % 3 == 0 { 5.0 } else { f32::INFINITY };
            let ray = obvhs::ray::Ray::new(origin, direction, 0.0, tmax);
            let oct_inv4 = bvh.new_traversal(ray.direction).oct_inv4;
            for node in &bvh.nodes {
                let expected = node.intersect_ray(&ray, oct_inv4);
                assert_eq!(intersect_node(node, &ray, oct_inv4), expected, "{node:?}");
                compared += 1;
                hits += (expected != 0) as usize;
            }
        }
        // A ray meets a handful of the 398 nodes; these rays meet about seven each.
        assert!(hits > 2000, "{hits} of {compared} nodes hit");
    }
}
