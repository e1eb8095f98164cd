//! One ray against up to eight triangles of a BVH leaf at once: the watertight test with the
//! triangles in the lanes of a register instead of one after another.
//!
//! A leaf holds up to six triangles (more only from a tree built elsewhere), and a ray that
//! traverses alone tests them all. The triangles are read from their packed copies
//! ([`PackedTriangle`], one row of the three vertices per axis) and transposed into lanes, so the
//! BVH keeps one copy of its triangles. Every lane computes what [`PackedTriangle::intersect`]
//! computes, in its order and without fused operations; a lane whose edge functions come out
//! exactly zero is reported instead, for the scalar test and its f64 recomputation. The callers
//! then take the hits in position order with the rules of their scalar tests, so a ray finds
//! exactly what it found triangle by triangle.

use std::ops::Range;

use super::accel::{PrimitiveTest, one_by_one};
use super::triangle::TriangleHit;
use super::{PackedTriangle, Ray, RayShear};
use crate::simd::Kernels;

/// Triangles one leaf test takes.
pub const LEAF_LANES: usize = 8;
/// Leaves of fewer triangles are tested one by one: the transposition costs more than it saves.
pub(super) const FEWEST_LEAF_LANES: usize = 3;

/// One ray as the leaf test sees it.
#[derive(Clone, Copy, Debug)]
pub struct LeafRay {
    /// Origin.
    pub origin: [f32; 3],
    /// The rows of the ray's watertight shear ([`RayShear`]), by row and axis.
    pub rows: [[f32; 3]; 3],
    /// Hits at or below this distance are not reported.
    pub tmin: f32,
    /// Hits at or beyond this distance are not reported.
    pub tmax: f32,
}

impl LeafRay {
    /// `ray` with its `shear`, asking about distances below `tmax`.
    #[inline(always)]
    pub(super) fn new(ray: &Ray, shear: &RayShear, tmax: f32) -> Self {
        Self {
            origin: ray.origin.to_array(),
            rows: [
                shear.row_x.to_array(),
                shear.row_y.to_array(),
                shear.row_z.to_array(),
            ],
            tmin: ray.tmin,
            tmax,
        }
    }
}

/// What one ray found among a leaf's triangles, lane `k` for its `k`-th triangle.
#[derive(Clone, Copy, Debug)]
pub struct LeafHits {
    /// Distances.
    pub t: [f32; LEAF_LANES],
    /// Weights of vertex 1.
    pub b1: [f32; LEAF_LANES],
    /// Weights of vertex 2.
    pub b2: [f32; LEAF_LANES],
    /// The triangles hit within the ray's interval, a bit each.
    pub hits: u32,
    /// The triangles with an edge function exactly zero, a bit each: these need the scalar
    /// test, and their lanes say nothing.
    pub zeros: u32,
}

impl LeafHits {
    /// The hit in lane `k`.
    #[inline(always)]
    pub(super) fn hit(&self, k: usize) -> TriangleHit {
        TriangleHit {
            t: self.t[k],
            b1: self.b1[k],
            b2: self.b2[k],
        }
    }
}

/// The positions of a leaf's triangles in runs of at most [`LEAF_LANES`], for the leaf test.
#[inline(always)]
pub(super) fn runs(positions: Range<usize>) -> impl Iterator<Item = Range<usize>> {
    let end = positions.end;
    positions
        .step_by(LEAF_LANES)
        .map(move |start| start..end.min(start + LEAF_LANES))
}

/// A scalar triangle test that the leaf test can stand in for.
pub(super) trait LeafTest: PrimitiveTest {
    /// The triangles, by position.
    fn triangles(&self) -> &[PackedTriangle];

    /// The ray as the scalar test would ask about the next triangle when the nearest so far is
    /// `tmax`.
    fn leaf_ray(&mut self, tmax: f32) -> LeafRay;

    /// What [`PrimitiveTest::distance`] does and gives for the triangle at `position` with
    /// the nearest so far `tmax`, given that the triangle's hit is `hit` and lies within the
    /// interval `leaf_ray` gave for a `tmax` at least this one.
    fn take(&mut self, tmax: f32, position: usize, hit: TriangleHit) -> f32;
}

/// [`PrimitiveTest::nearest`] through the leaf test, or with `FIRST` up to the first distance
/// below `tmax`: the same distance, and the same hits kept, as `distance` for each triangle in
/// turn ([`one_by_one`], which leaves of few triangles take).
#[inline(always)]
pub(super) fn nearest<K: Kernels, T: LeafTest, const FIRST: bool>(
    test: &mut T,
    kernels: K,
    mut tmax: f32,
    positions: Range<usize>,
) -> f32 {
    if positions.len() < FEWEST_LEAF_LANES {
        return one_by_one::<_, FIRST>(test, tmax, positions);
    }
    for run in runs(positions) {
        let ray = test.leaf_ray(tmax);
        let found = kernels.leaf_triangles(&ray, &test.triangles()[run.clone()]);
        let mut lanes = found.hits | found.zeros;
        while lanes != 0 {
            let k = lanes.trailing_zeros() as usize;
            lanes &= lanes - 1;
            let position = run.start + k;
            let t = if found.zeros >> k & 1 != 0 {
                test.distance(tmax, position)
            } else {
                test.take(tmax, position, found.hit(k))
            };
            if t < tmax {
                tmax = t;
                if FIRST {
                    return tmax;
                }
            }
        }
    }
    tmax
}

/// The portable leaf test of `ray` against `triangles` (one to [`LEAF_LANES`]):
/// [`PackedTriangle::intersect`]'s arithmetic for each.
#[inline(always)]
pub fn leaf_triangles_portable(ray: &LeafRay, triangles: &[PackedTriangle]) -> LeafHits {
    let mut out = LeafHits {
        t: [0.0; LEAF_LANES],
        b1: [0.0; LEAF_LANES],
        b2: [0.0; LEAF_LANES],
        hits: 0,
        zeros: 0,
    };
    for (k, triangle) in triangles.iter().enumerate().take(LEAF_LANES) {
        let rows = triangle.rows().map(|row| row.to_array());
        let mut p = [[0.0f32; 3]; 3];
        for axis in 0..3 {
            for v in 0..3 {
                p[axis][v] = rows[axis][v] - ray.origin[axis];
            }
        }
        let r = &ray.rows;
        let sheared =
            |row: usize, v: usize| r[row][0] * p[0][v] + r[row][1] * p[1][v] + r[row][2] * p[2][v];
        let xs = [sheared(0, 0), sheared(0, 1), sheared(0, 2)];
        let ys = [sheared(1, 0), sheared(1, 1), sheared(1, 2)];
        let u = xs[2] * ys[1] - ys[2] * xs[1];
        let v = xs[0] * ys[2] - ys[0] * xs[2];
        let w = xs[1] * ys[0] - ys[1] * xs[0];
        if u == 0.0 || v == 0.0 || w == 0.0 {
            out.zeros |= 1 << k;
            continue;
        }
        let outside = (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0);
        let det = u + v + w;
        let zs = [sheared(2, 0), sheared(2, 1), sheared(2, 2)];
        let t_scaled = u * zs[0] + v * zs[1] + w * zs[2];
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        out.t[k] = t;
        out.b1[k] = v * inv_det;
        out.b2[k] = w * inv_det;
        if !outside && det != 0.0 && t > ray.tmin && t < ray.tmax {
            out.hits |= 1 << k;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::geometry::Triangle;
    use crate::simd::{Kernels, Level, Simd, SimdWork};

    /// Every run of a list of triangles through one level's leaf test.
    struct AllRuns<'a>(&'a LeafRay, &'a [PackedTriangle]);

    impl SimdWork for AllRuns<'_> {
        type Output = Vec<LeafHits>;
        #[inline(always)]
        fn run<K: Kernels>(self, kernels: K) -> Self::Output {
            let AllRuns(ray, triangles) = self;
            (1..=LEAF_LANES)
                .flat_map(|n| triangles.chunks(n))
                .map(|run| kernels.leaf_triangles(ray, run))
                .collect()
        }
    }

    #[test]
    fn every_level_finds_the_scalar_tests_hits_lane_by_lane() {
        let mut random = crate::geometry::test_random(0x5eed_1eaf);
        let (mut checked, mut hits, mut zeros) = (0, 0, 0);
        for round in 0..400 {
            let origin = Vec3::new(random(), random(), random()) * 3.0;
            // Every fourth ray runs along +z, through a vertex of some triangles below, where
            // edge functions come out exactly zero.
            let direction = if round % 4 == 0 {
                Vec3::Z
            } else {
                Vec3::new(random(), random(), random()).normalize_or(Vec3::Z)
            };
            let ray = Ray {
                origin,
                direction,
                tmin: 1e-4,
                tmax: if round % 3 == 0 { 2.0 } else { f32::INFINITY },
            };
            let shear = ray.shear();
            // Triangles near the ray, some sharing an edge, some degenerate.
            let triangles: Vec<PackedTriangle> = (0..23)
                .map(|i| {
                    let along = origin + direction * (random() + 1.5);
                    let mut corner = || along + Vec3::new(random(), random(), random()) * 0.7;
                    let (mut a, b) = (corner(), corner());
                    if round % 4 == 0 && i % 2 == 0 {
                        a = Vec3::new(origin.x, origin.y, a.z);
                    }
                    let c = if i % 7 == 3 { a } else { corner() };
                    PackedTriangle::from(&Triangle {
                        vertices: [a, b, c],
                    })
                })
                .collect();
            let leaf_ray = LeafRay::new(&ray, &shear, ray.tmax);
            let expected: Vec<_> = (1..=LEAF_LANES).flat_map(|n| triangles.chunks(n)).collect();
            let portable = Simd::PORTABLE.dispatch(AllRuns(&leaf_ray, &triangles));
            for level in Level::ALL {
                let Some(simd) = Simd::new(level) else {
                    continue;
                };
                let found = simd.dispatch(AllRuns(&leaf_ray, &triangles));
                for (got, want) in found.iter().zip(&portable) {
                    assert_eq!((got.hits, got.zeros), (want.hits, want.zeros), "{level}");
                }
                assert_eq!(found.len(), expected.len());
                for (run, got) in expected.iter().zip(&found) {
                    let lanes = (1u32 << run.len()) - 1;
                    assert_eq!((got.hits | got.zeros) & !lanes, 0, "{level}");
                    for (k, triangle) in run.iter().enumerate() {
                        if got.zeros >> k & 1 != 0 {
                            assert!(got.hits >> k & 1 == 0, "{level}: lane {k}");
                            zeros += 1;
                            continue;
                        }
                        checked += 1;
                        match triangle.intersect(&ray, &shear) {
                            Some(h) => {
                                hits += 1;
                                assert!(got.hits >> k & 1 != 0, "{level}: lane {k} missed");
                                assert_eq!(got.hit(k), h, "{level}: lane {k}");
                            }
                            None => assert!(got.hits >> k & 1 == 0, "{level}: lane {k} hit"),
                        }
                    }
                }
            }
        }
        assert!(
            checked > 10_000 && hits > 500 && zeros > 100,
            "{checked} lanes, {hits} hits, {zeros} zeros"
        );
    }
}
