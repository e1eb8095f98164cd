//! The AVX2 kernels: the node test of one ray against eight boxes, and the box and triangle
//! tests of a group of rays eight at a time, each computing exactly the bits of its portable
//! version in `crate::geometry`.
//!
//! They are `#[inline(always)]` functions without `#[target_feature]` (which would forbid
//! forced inlining): each is inlined into a function compiled for AVX2 or AVX-512 (`run_avx2` or
//! `run_avx512_groups`), where the intrinsics compile to single instructions. A `#[target_feature]`
//! function of their size was left out of line in the tile loop, a call per node.
//!
//! # Safety
//!
//! Each may be called only on a CPU with AVX2: its callers are the kernels of [`super::Avx2`]
//! and [`super::Avx512Groups`], whose values exist only on such CPUs.

use std::arch::x86_64::*;

use glam::Vec3;

use super::{from_lanes, to_lanes};
use crate::geometry::{
    BoxPlanes, LANES, LaneHits, LaneRays, LaneTriangleRays, Lanes, SurfaceLanes, SurfacePoints,
    WideNode, WideRay,
};
use crate::shade::{PointLanes, TowardsLanes};

/// [`crate::geometry::wide_node_hits_portable`] for all eight children at once in AVX2 registers.
#[inline(always)]
pub(super) unsafe fn wide_node_hits_avx2(node: &WideNode, ray: &WideRay) -> (u32, [f32; 8]) {
    // SAFETY: the caller proves the CPU has AVX2 (see the module).
    unsafe {
        let load = |plane: &[f32; 8]| from_lanes(*plane);
        let mut entry = [_mm256_setzero_ps(); 3];
        let mut exit = [_mm256_setzero_ps(); 3];
        for axis in 0..3 {
            let (first, second) = if ray.negative[axis] {
                (&node.max[axis], &node.min[axis])
            } else {
                (&node.min[axis], &node.max[axis])
            };
            let origin = _mm256_set1_ps(ray.origin[axis]);
            let inverse = _mm256_set1_ps(ray.inverse[axis]);
            entry[axis] = _mm256_mul_ps(_mm256_sub_ps(load(first), origin), inverse);
            exit[axis] = _mm256_mul_ps(_mm256_sub_ps(load(second), origin), inverse);
        }
        // `_mm256_max_ps(a, b)` is `a > b ? a : b`, as in the portable test.
        let enter = _mm256_max_ps(
            _mm256_max_ps(_mm256_max_ps(entry[0], entry[1]), entry[2]),
            _mm256_set1_ps(ray.tmin),
        );
        let leave = _mm256_min_ps(
            _mm256_min_ps(_mm256_min_ps(exit[0], exit[1]), exit[2]),
            _mm256_set1_ps(ray.tmax),
        );
        let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(enter, leave)) as u32;
        (mask, to_lanes(enter))
    }
}

/// [`crate::geometry::lanes_box_hits_portable`] in an AVX2 register: the eight lanes from
/// `from`, a bit each from bit 0.
#[inline(always)]
pub(super) unsafe fn lanes_box_hits_avx2(rays: &LaneRays, planes: &BoxPlanes, from: usize) -> u32 {
    assert!(from <= LANES - 8);
    // SAFETY: the caller proves the CPU has AVX2 (see the module).
    unsafe {
        let load = |lanes: &Lanes| _mm256_loadu_ps(lanes[from..from + 8].as_ptr());
        let mut entry = [_mm256_setzero_ps(); 3];
        let mut exit = [_mm256_setzero_ps(); 3];
        for axis in 0..3 {
            let origin = load(&rays.origin[axis]);
            let inverse = load(&rays.inverse[axis]);
            let first = _mm256_set1_ps(planes.first[axis]);
            let second = _mm256_set1_ps(planes.second[axis]);
            entry[axis] = _mm256_mul_ps(_mm256_sub_ps(first, origin), inverse);
            exit[axis] = _mm256_mul_ps(_mm256_sub_ps(second, origin), inverse);
        }
        // `_mm256_max_ps(a, b)` is `a > b ? a : b`, as in the portable test.
        let enter = _mm256_max_ps(
            _mm256_max_ps(_mm256_max_ps(entry[0], entry[1]), entry[2]),
            load(rays.tmin),
        );
        let leave = _mm256_min_ps(
            _mm256_min_ps(_mm256_min_ps(exit[0], exit[1]), exit[2]),
            load(rays.tmax),
        );
        _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(enter, leave)) as u32
    }
}

/// [`crate::geometry::lanes_triangle_portable`] in AVX2 registers: the eight lanes from
/// `from`, `active` and the lanes returned a bit each from bit 0.
#[inline(always)]
pub(super) unsafe fn lanes_triangle_avx2(
    rays: &LaneTriangleRays,
    vertices: &[[f32; 3]; 3],
    index: u32,
    from: usize,
    active: u32,
    best: &mut LaneHits,
) -> u32 {
    assert!(from <= LANES - 8);
    // SAFETY: the caller proves the CPU has AVX2 (see the module).
    unsafe {
        let load = |lanes: &Lanes| _mm256_loadu_ps(lanes[from..from + 8].as_ptr());
        let load_u32 = |lanes: &[u32; LANES]| {
            _mm256_loadu_si256(lanes[from..from + 8].as_ptr().cast::<__m256i>())
        };
        let store =
            |lanes: &mut Lanes, v: __m256| _mm256_storeu_ps(lanes[from..from + 8].as_mut_ptr(), v);
        let store_u32 = |lanes: &mut [u32; LANES], v: __m256| {
            _mm256_storeu_ps(lanes[from..from + 8].as_mut_ptr().cast::<f32>(), v)
        };
        let zero = _mm256_setzero_ps();
        // Vertices relative to the origins: p[axis][vertex].
        let mut p = [[zero; 3]; 3];
        for axis in 0..3 {
            let o = load(&rays.origin[axis]);
            for v in 0..3 {
                p[axis][v] = _mm256_sub_ps(_mm256_set1_ps(vertices[axis][v]), o);
            }
        }
        let row = |r: usize| {
            [
                load(&rays.rows[r][0]),
                load(&rays.rows[r][1]),
                load(&rays.rows[r][2]),
            ]
        };
        let sheared = |r: &[__m256; 3], v: usize| {
            _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(r[0], p[0][v]), _mm256_mul_ps(r[1], p[1][v])),
                _mm256_mul_ps(r[2], p[2][v]),
            )
        };
        let (rx, ry) = (row(0), row(1));
        let xs = [sheared(&rx, 0), sheared(&rx, 1), sheared(&rx, 2)];
        let ys = [sheared(&ry, 0), sheared(&ry, 1), sheared(&ry, 2)];
        let edge = |a: usize, b: usize| {
            _mm256_sub_ps(_mm256_mul_ps(xs[a], ys[b]), _mm256_mul_ps(ys[a], xs[b]))
        };
        let (u, v, w) = (edge(2, 1), edge(0, 2), edge(1, 0));
        let eq = |a| _mm256_cmp_ps::<_CMP_EQ_OQ>(a, zero);
        let lt = |a| _mm256_cmp_ps::<_CMP_LT_OQ>(a, zero);
        let gt = |a| _mm256_cmp_ps::<_CMP_GT_OQ>(a, zero);
        let any_zero = _mm256_or_ps(_mm256_or_ps(eq(u), eq(v)), eq(w));
        let any_negative = _mm256_or_ps(_mm256_or_ps(lt(u), lt(v)), lt(w));
        let any_positive = _mm256_or_ps(_mm256_or_ps(gt(u), gt(v)), gt(w));
        let det = _mm256_add_ps(_mm256_add_ps(u, v), w);
        let rz = row(2);
        let zs = [sheared(&rz, 0), sheared(&rz, 1), sheared(&rz, 2)];
        let t_scaled = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(u, zs[0]), _mm256_mul_ps(v, zs[1])),
            _mm256_mul_ps(w, zs[2]),
        );
        let inv_det = _mm256_div_ps(_mm256_set1_ps(1.0), det);
        let t = _mm256_mul_ps(t_scaled, inv_det);
        // The active lanes, as all-ones masks.
        let bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        let lane = _mm256_castsi256_ps(_mm256_cmpeq_epi32(
            _mm256_and_si256(_mm256_set1_epi32(active as i32), bit),
            bit,
        ));
        let best_t = load(&best.t);
        let best_index = load_u32(&best.index);
        // Positions are below 2³¹, so a signed comparison orders them.
        let lower = _mm256_castsi256_ps(_mm256_cmpgt_epi32(
            best_index,
            _mm256_set1_epi32(index as i32),
        ));
        let found = _mm256_castsi256_ps(load_u32(&best.found));
        let nearer = _mm256_or_ps(
            _mm256_cmp_ps::<_CMP_LT_OQ>(t, best_t),
            _mm256_and_ps(
                _mm256_and_ps(_mm256_cmp_ps::<_CMP_EQ_OQ>(t, best_t), found),
                lower,
            ),
        );
        let rejected = _mm256_or_ps(
            _mm256_or_ps(any_zero, _mm256_and_ps(any_negative, any_positive)),
            eq(det),
        );
        let take = _mm256_andnot_ps(
            rejected,
            _mm256_and_ps(
                _mm256_and_ps(lane, nearer),
                _mm256_cmp_ps::<_CMP_GT_OQ>(t, load(rays.tmin)),
            ),
        );
        if _mm256_movemask_ps(take) != 0 {
            let blend = |new: __m256, old: __m256| _mm256_blendv_ps(old, new, take);
            store(&mut best.t, blend(t, best_t));
            let (b1, b2) = (load(&best.b1), load(&best.b2));
            store(&mut best.b1, blend(_mm256_mul_ps(v, inv_det), b1));
            store(&mut best.b2, blend(_mm256_mul_ps(w, inv_det), b2));
            let index = _mm256_castsi256_ps(_mm256_set1_epi32(index as i32));
            store_u32(
                &mut best.index,
                blend(index, _mm256_castsi256_ps(best_index)),
            );
            store_u32(&mut best.found, _mm256_or_ps(found, take));
        }
        _mm256_movemask_ps(_mm256_and_ps(any_zero, lane)) as u32
    }
}

/// [`crate::geometry::surface_points_portable`] in AVX2 registers: four f64 lanes, with the
/// same operations in the same order, each correctly rounded as the scalar ones are.
#[inline(always)]
// The axis runs over several arrays at once.
#[allow(clippy::needless_range_loop)]
pub(super) unsafe fn surface_points_avx2(lanes: &SurfaceLanes) -> SurfacePoints {
    // SAFETY: the caller proves the CPU has AVX2 (see the module).
    unsafe {
        // f32 to f64 is exact, as `as_dvec3` is.
        let load = |v: &[f32; 4]| _mm256_cvtps_pd(_mm_loadu_ps(v.as_ptr()));
        let mut f = [_mm256_setzero_pd(); 3];
        for axis in 0..3 {
            f[axis] = _mm256_sub_pd(load(&lanes.near[axis]), load(&lanes.center[axis]));
        }
        let squared = _mm256_add_pd(
            _mm256_add_pd(_mm256_mul_pd(f[0], f[0]), _mm256_mul_pd(f[1], f[1])),
            _mm256_mul_pd(f[2], f[2]),
        );
        let rcp = _mm256_div_pd(_mm256_set1_pd(1.0), _mm256_sqrt_pd(squared));
        // `is_finite() && > 0`: |rcp| below infinity (false for NaN) and rcp above zero.
        let magnitude = _mm256_andnot_pd(_mm256_set1_pd(-0.0), rcp);
        let normalized = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_LT_OQ>(magnitude, _mm256_set1_pd(f64::INFINITY)),
            _mm256_cmp_pd::<_CMP_GT_OQ>(rcp, _mm256_setzero_pd()),
        );
        let radius = load(&lanes.radius);
        let mut out = SurfacePoints {
            point: [[0.0; 4]; 3],
            normal: [[0.0; 4]; 3],
        };
        for axis in 0..3 {
            let fallback = _mm256_set1_pd(if axis == 2 { 1.0 } else { 0.0 });
            let n = _mm256_blendv_pd(fallback, _mm256_mul_pd(f[axis], rcp), normalized);
            let point = _mm256_add_pd(load(&lanes.center[axis]), _mm256_mul_pd(radius, n));
            _mm_storeu_ps(out.point[axis].as_mut_ptr(), _mm256_cvtpd_ps(point));
            _mm_storeu_ps(out.normal[axis].as_mut_ptr(), _mm256_cvtpd_ps(n));
        }
        out
    }
}

/// [`crate::shade::towards_lanes_portable`] in AVX2 registers, the same operations in the same
/// order, each correctly rounded as the scalar ones are.
#[inline(always)]
pub(super) unsafe fn towards_lanes_avx2(points: &PointLanes, to: Vec3) -> TowardsLanes {
    // SAFETY: the caller proves the CPU has AVX2 (see the module).
    unsafe {
        let x = _mm256_sub_ps(_mm256_set1_ps(to.x), from_lanes(points[0]));
        let y = _mm256_sub_ps(_mm256_set1_ps(to.y), from_lanes(points[1]));
        let z = _mm256_sub_ps(_mm256_set1_ps(to.z), from_lanes(points[2]));
        let distance = length_ps(x, y, z);
        let valid = positive_finite_ps(distance);
        TowardsLanes {
            direction: [
                to_lanes(_mm256_div_ps(x, distance)),
                to_lanes(_mm256_div_ps(y, distance)),
                to_lanes(_mm256_div_ps(z, distance)),
            ],
            distance: to_lanes(distance),
            valid: _mm256_movemask_ps(valid) as u32,
        }
    }
}

/// [`crate::shade::normalize_lanes_portable`] in AVX2 registers, the same operations in the
/// same order.
#[inline(always)]
pub(super) unsafe fn normalize_lanes_avx2(v: &PointLanes) -> (PointLanes, u32) {
    // SAFETY: the caller proves the CPU has AVX2 (see the module).
    unsafe {
        let (x, y, z) = (from_lanes(v[0]), from_lanes(v[1]), from_lanes(v[2]));
        let rcp = _mm256_div_ps(_mm256_set1_ps(1.0), length_ps(x, y, z));
        let valid = positive_finite_ps(rcp);
        (
            [
                to_lanes(_mm256_mul_ps(x, rcp)),
                to_lanes(_mm256_mul_ps(y, rcp)),
                to_lanes(_mm256_mul_ps(z, rcp)),
            ],
            _mm256_movemask_ps(valid) as u32,
        )
    }
}

/// glam's `length` of eight vectors given component by component: `√((x·x + y·y) + z·z)`.
#[inline(always)]
unsafe fn length_ps(x: __m256, y: __m256, z: __m256) -> __m256 {
    // SAFETY: as for the kernels that call it.
    unsafe {
        _mm256_sqrt_ps(_mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(x, x), _mm256_mul_ps(y, y)),
            _mm256_mul_ps(z, z),
        ))
    }
}

/// The lanes of `v` above zero and finite (`v > 0.0 && v.is_finite()`, false for NaN), as a
/// mask of all-ones lanes.
#[inline(always)]
unsafe fn positive_finite_ps(v: __m256) -> __m256 {
    // SAFETY: as for the kernels that call it.
    unsafe {
        let magnitude = _mm256_andnot_ps(_mm256_set1_ps(-0.0), v);
        _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GT_OQ>(v, _mm256_setzero_ps()),
            _mm256_cmp_ps::<_CMP_LT_OQ>(magnitude, _mm256_set1_ps(f32::INFINITY)),
        )
    }
}

/// Prefetches every cache line of `item` into all cache levels. An SSE instruction, which every
/// x86-64 CPU has: unlike the kernels above it needs no AVX2, so it is a safe function.
#[inline(always)]
pub(super) fn prefetch<T: ?Sized>(item: &T) {
    let start = (item as *const T).cast::<i8>();
    for line in (0..size_of_val(item)).step_by(64) {
        // SAFETY: a prefetch never faults and reads nothing the program sees; the address lies
        // within `item`.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(start.add(line)) }
    }
}
