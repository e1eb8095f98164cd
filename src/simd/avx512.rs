//! The AVX-512 kernels: the box and triangle tests of a group of sixteen rays in one register,
//! each computing exactly the bits of its portable version in `crate::geometry` (the same
//! operations in the same order, each correctly rounded; comparisons go to mask registers).
//!
//! Like the AVX2 kernels they are `#[inline(always)]` functions without `#[target_feature]`,
//! inlined into the packet traversals that `run_avx512_groups` compiles for AVX-512 (the
//! [`super::Avx512Groups`] kernels). The rest of a tile at the AVX-512 level is compiled for
//! AVX2, since LLVM left the sphere tests' lane loops scalar under AVX-512
//! (docs/performance.md); there, outside [`super::Kernels::groups`], the AVX2 group tests serve.
//!
//! # Safety
//!
//! Each may be called only on a CPU with AVX-512 F: their caller is the kernels of
//! [`super::Avx512Groups`], whose values exist only on such CPUs.

use std::arch::x86_64::*;

use crate::geometry::{BoxPlanes, LANES, LaneHits, LaneRays, LaneTriangleRays, Lanes};

const _: () = assert!(LANES == 16, "a group is one register of sixteen f32");

/// [`crate::geometry::lanes_box_hits_portable`] in one AVX-512 register.
#[inline(always)]
pub(super) unsafe fn lanes_box_hits_avx512(
    rays: &LaneRays,
    planes: &BoxPlanes,
    from: usize,
) -> u32 {
    assert_eq!(from, 0, "one register holds the whole group");
    // SAFETY: the caller proves the CPU has AVX-512 F (see the module); a `Lanes` is sixteen
    // f32s.
    unsafe {
        let load = |lanes: &Lanes| _mm512_loadu_ps(lanes.as_ptr());
        let mut entry = [_mm512_setzero_ps(); 3];
        let mut exit = [_mm512_setzero_ps(); 3];
        for axis in 0..3 {
            let origin = load(&rays.origin[axis]);
            let inverse = load(&rays.inverse[axis]);
            let first = _mm512_set1_ps(planes.first[axis]);
            let second = _mm512_set1_ps(planes.second[axis]);
            entry[axis] = _mm512_mul_ps(_mm512_sub_ps(first, origin), inverse);
            exit[axis] = _mm512_mul_ps(_mm512_sub_ps(second, origin), inverse);
        }
        // `_mm512_max_ps(a, b)` is `a > b ? a : b`, as in the portable test.
        let enter = _mm512_max_ps(
            _mm512_max_ps(_mm512_max_ps(entry[0], entry[1]), entry[2]),
            load(rays.tmin),
        );
        let leave = _mm512_min_ps(
            _mm512_min_ps(_mm512_min_ps(exit[0], exit[1]), exit[2]),
            load(rays.tmax),
        );
        _mm512_cmp_ps_mask::<_CMP_LE_OQ>(enter, leave) as u32
    }
}

/// [`crate::geometry::lanes_triangle_portable`] in AVX-512 registers.
#[inline(always)]
pub(super) unsafe fn lanes_triangle_avx512(
    rays: &LaneTriangleRays,
    vertices: &[[f32; 3]; 3],
    index: u32,
    from: usize,
    active: u32,
    best: &mut LaneHits,
) -> u32 {
    assert_eq!(from, 0, "one register holds the whole group");
    // SAFETY: as for `lanes_box_hits_avx512`; the u32 arrays are sixteen lanes too.
    unsafe {
        let load = |lanes: &Lanes| _mm512_loadu_ps(lanes.as_ptr());
        let load_u32 = |lanes: &[u32; LANES]| _mm512_loadu_epi32(lanes.as_ptr().cast::<i32>());
        let zero = _mm512_setzero_ps();
        // Vertices relative to the origins: p[axis][vertex].
        let mut p = [[zero; 3]; 3];
        for axis in 0..3 {
            let o = load(&rays.origin[axis]);
            for v in 0..3 {
                p[axis][v] = _mm512_sub_ps(_mm512_set1_ps(vertices[axis][v]), o);
            }
        }
        let row = |r: usize| {
            [
                load(&rays.rows[r][0]),
                load(&rays.rows[r][1]),
                load(&rays.rows[r][2]),
            ]
        };
        let sheared = |r: &[__m512; 3], v: usize| {
            _mm512_add_ps(
                _mm512_add_ps(_mm512_mul_ps(r[0], p[0][v]), _mm512_mul_ps(r[1], p[1][v])),
                _mm512_mul_ps(r[2], p[2][v]),
            )
        };
        let (rx, ry) = (row(0), row(1));
        let xs = [sheared(&rx, 0), sheared(&rx, 1), sheared(&rx, 2)];
        let ys = [sheared(&ry, 0), sheared(&ry, 1), sheared(&ry, 2)];
        let edge = |a: usize, b: usize| {
            _mm512_sub_ps(_mm512_mul_ps(xs[a], ys[b]), _mm512_mul_ps(ys[a], xs[b]))
        };
        let (u, v, w) = (edge(2, 1), edge(0, 2), edge(1, 0));
        let eq = |a| _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(a, zero);
        let lt = |a| _mm512_cmp_ps_mask::<_CMP_LT_OQ>(a, zero);
        let gt = |a| _mm512_cmp_ps_mask::<_CMP_GT_OQ>(a, zero);
        let any_zero = eq(u) | eq(v) | eq(w);
        let any_negative = lt(u) | lt(v) | lt(w);
        let any_positive = gt(u) | gt(v) | gt(w);
        let det = _mm512_add_ps(_mm512_add_ps(u, v), w);
        let rz = row(2);
        let zs = [sheared(&rz, 0), sheared(&rz, 1), sheared(&rz, 2)];
        let t_scaled = _mm512_add_ps(
            _mm512_add_ps(_mm512_mul_ps(u, zs[0]), _mm512_mul_ps(v, zs[1])),
            _mm512_mul_ps(w, zs[2]),
        );
        let inv_det = _mm512_div_ps(_mm512_set1_ps(1.0), det);
        let t = _mm512_mul_ps(t_scaled, inv_det);
        let lane = active as __mmask16;
        let best_t = load(&best.t);
        let best_index = load_u32(&best.index);
        // Positions are below 2³¹, so a signed comparison orders them.
        let lower = _mm512_cmpgt_epi32_mask(best_index, _mm512_set1_epi32(index as i32));
        let found = load_u32(&best.found);
        let was_found = _mm512_test_epi32_mask(found, found);
        let nearer = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(t, best_t)
            | (_mm512_cmp_ps_mask::<_CMP_EQ_OQ>(t, best_t) & was_found & lower);
        let rejected = any_zero | (any_negative & any_positive) | eq(det);
        let take = !rejected & lane & nearer & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(t, load(rays.tmin));
        if take != 0 {
            // Blended and stored whole, so that the next triangle's full loads are forwarded
            // from these stores.
            let store = |lanes: &mut Lanes, new: __m512, old: __m512| {
                _mm512_storeu_ps(lanes.as_mut_ptr(), _mm512_mask_blend_ps(take, old, new))
            };
            let store_u32 = |lanes: &mut [u32; LANES], new: __m512i, old: __m512i| {
                _mm512_storeu_epi32(
                    lanes.as_mut_ptr().cast::<i32>(),
                    _mm512_mask_blend_epi32(take, old, new),
                )
            };
            store(&mut best.t, t, best_t);
            let (b1, b2) = (load(&best.b1), load(&best.b2));
            store(&mut best.b1, _mm512_mul_ps(v, inv_det), b1);
            store(&mut best.b2, _mm512_mul_ps(w, inv_det), b2);
            store_u32(&mut best.index, _mm512_set1_epi32(index as i32), best_index);
            store_u32(&mut best.found, _mm512_set1_epi32(-1), found);
        }
        (any_zero & lane) as u32
    }
}
