//! The obvhs CWBVHs over spheres and triangles, and the two queries the renderer asks:
//! closest hit (camera rays) and any hit (shadow rays).
//!
//! Primitives are stored in the order of the BVH's leaves, so a traversal reads them
//! sequentially; [`Accel::original_index`] maps back to the input order. Large sets
//! ([`SPLIT_BUILD_MIN`] primitives or more) get two CWBVHs over the halves either side of the
//! median centroid, built on two cores; a closest hit visits the nearer half first. Triangles
//! are also kept as [`PackedTriangle`]s, the layout the ray test computes on.

use std::time::{Duration, Instant};

use glam::Vec3;
use obvhs::{
    Boundable, BvhBuildParams,
    bvh2::reinsertion::ReinsertionOptimizer,
    cwbvh::{CwBvh, builder::build_cwbvh, bvh2_to_cwbvh::bvh2_to_cwbvh},
    ploc::PlocBuilder,
};
use rayon::prelude::*;

use super::{Mesh, MeshStats, PackedTriangle, Ray, Sphere, Triangle, TriangleInfo, traverse};

/// Primitive counts from which a BVH is built as two halves, one per core: the build takes half
/// the wall time (102k triangles: 44 -> 21 ms on 2 cores) for a few percent more traversal.
/// The split depends only on the primitives, never on the thread count, so images do not either.
pub const SPLIT_BUILD_MIN: usize = 32_768;

/// CWBVHs over one kind of primitive, with the primitives in BVH order: one BVH, or for large
/// sets ([`SPLIT_BUILD_MIN`]) two over the halves on either side of the centroids' median along
/// their longest axis, built in parallel. Positions run over the parts in turn.
#[derive(Clone, Debug)]
pub struct Accel<P> {
    pub(super) parts: Vec<Part>,
    pub(super) primitives: Vec<P>,
    /// For each BVH position, the primitive's input position.
    original: Vec<u32>,
}

/// One CWBVH and where its primitives start among the accel's positions.
#[derive(Clone, Debug)]
pub(super) struct Part {
    pub(super) bvh: CwBvh,
    pub(super) offset: usize,
}

impl<P: Boundable + Clone + Send + Sync> Accel<P> {
    /// Builds the BVHs; `None` when there is nothing to build them over.
    pub fn build(primitives: &[P]) -> Option<Self> {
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
        let built: Vec<(CwBvh, Vec<u32>)> = groups
            .into_par_iter()
            .map(|group| {
                let subset: Vec<P> = group
                    .iter()
                    .map(|&i| primitives[i as usize].clone())
                    .collect();
                let bvh = if split {
                    build_large(&subset)
                } else {
                    // very_fast_build: measured on the 102k-triangle torus, frames are as fast
                    // as with medium_build (0.51 s vs 0.53 s single-threaded) and the build
                    // takes 0.055 s, not 0.071.
                    let mut build_time = Duration::ZERO;
                    build_cwbvh(&subset, BvhBuildParams::very_fast_build(), &mut build_time)
                };
                let order = bvh
                    .primitive_indices
                    .iter()
                    .map(|&k| group[k as usize])
                    .collect();
                (bvh, order)
            })
            .collect();
        let mut accel = Self {
            parts: Vec::with_capacity(built.len()),
            primitives: Vec::with_capacity(primitives.len()),
            original: Vec::with_capacity(primitives.len()),
        };
        for (bvh, order) in built {
            accel.parts.push(Part {
                bvh,
                offset: accel.primitives.len(),
            });
            accel
                .primitives
                .extend(order.iter().map(|&i| primitives[i as usize].clone()));
            accel.original.extend(order);
        }
        Some(accel)
    }
}

/// obvhs's `very_fast_build` of a large set, without ordering each node's children by ray
/// octant while converting to a CWBVH: that ordering is a fifth of the build's instructions
/// (46 M of 240 M for the two halves of the 102k-triangle torus) and saves only 1.6% of
/// traversal, so a whole `big_mesh` render at 24 spp takes 2.5% fewer instructions without it
/// (callgrind, one thread: 1 169 M → 1 140 M). The hits are the same either way.
fn build_large<P: Boundable>(primitives: &[P]) -> CwBvh {
    let params = BvhBuildParams::very_fast_build();
    let mut bvh2 = PlocBuilder::with_capacity(primitives.len()).build(
        params.ploc_search_distance,
        primitives,
        (0..primitives.len() as u32).collect(),
        params.sort_precision,
        params.search_depth_threshold,
    );
    ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio, None);
    bvh2_to_cwbvh(&bvh2, params.max_prims_per_leaf.clamp(1, 3), false, false)
}

/// The primitives (by input position) on either side of the median of their centroids along the
/// longest axis of the centroids' bounds.
fn split_at_median<P: Boundable + Sync>(primitives: &[P]) -> (Vec<u32>, Vec<u32>) {
    let centres: Vec<_> = primitives.par_iter().map(|p| p.aabb().center()).collect();
    let bounds = centres
        .iter()
        .fold(obvhs::aabb::Aabb::empty(), |mut b, &c| *b.extend(c));
    let axis = bounds.largest_axis();
    let key: Vec<f32> = centres.iter().map(|c| c[axis]).collect();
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
    #[inline]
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
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let b = self.parts.iter().fold(obvhs::aabb::Aabb::empty(), |b, p| {
            b.union(&p.bvh.total_aabb)
        });
        (b.min.into(), b.max.into())
    }

    /// Closest-hit traversal: `hit` is called with the current ray and a BVH position and
    /// returns the distance of its hit (infinity for none); the ray's `tmax` shrinks to each hit.
    /// Parts are visited nearest first and skipped once their bounds lie beyond the nearest hit.
    #[inline]
    fn closest(&self, ray: &Ray, mut hit: impl FnMut(&obvhs::ray::Ray, usize) -> f32) {
        let mut query = ray.to_obvhs();
        let mut visit = |part: &Part, query: &mut obvhs::ray::Ray| {
            if let Some(t) = traverse::closest(&part.bvh, query, |r, id| hit(r, part.offset + id)) {
                query.tmax = t;
            }
        };
        match self.parts.as_slice() {
            [only] => visit(only, &mut query),
            [first, second] => {
                let (a, b) = (
                    first.bvh.total_aabb.intersect_ray(&query),
                    second.bvh.total_aabb.intersect_ray(&query),
                );
                let (near, far, far_entry) = if b < a {
                    (second, first, a)
                } else {
                    (first, second, b)
                };
                visit(near, &mut query);
                if far_entry < query.tmax {
                    visit(far, &mut query);
                }
            }
            parts => {
                for part in parts {
                    visit(part, &mut query);
                }
            }
        }
    }

    /// Any-hit traversal: whether `hit` reports a distance below the ray's `tmax` for some
    /// primitive.
    #[inline]
    fn any(&self, ray: &Ray, mut hit: impl FnMut(usize) -> f32) -> bool {
        let query = ray.to_obvhs();
        self.parts.iter().any(|part| {
            (self.parts.len() == 1 || part.bvh.total_aabb.intersect_ray(&query) < query.tmax)
                && traverse::any(&part.bvh, &query, |id| hit(part.offset + id))
        })
    }
}

/// What a closest-hit query found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HitKind {
    /// The sphere at this BVH position.
    Sphere(u32),
    /// The triangle at this BVH position, with the barycentric weights of its vertices 1 and 2.
    Triangle {
        /// BVH position of the triangle.
        index: u32,
        /// Weight of vertex 1.
        b1: f32,
        /// Weight of vertex 2.
        b2: f32,
    },
}

/// A closest hit: distance and primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the ray.
    pub t: f32,
    /// What was hit.
    pub kind: HitKind,
}

/// All of a scene's geometry: one BVH per primitive kind, either absent when the scene has none.
#[derive(Clone, Debug)]
pub struct Geometry {
    pub(super) spheres: Option<Accel<Sphere>>,
    pub(super) triangles: Option<Accel<Triangle>>,
    /// The triangles in BVH order again, laid out for the ray test.
    pub(super) packed: Vec<PackedTriangle>,
    /// For each triangle in BVH order, its mesh and face.
    triangle_info: Vec<TriangleInfo>,
    /// The meshes, with their normals, in scene order.
    pub meshes: Vec<Mesh>,
    /// What building found in the meshes.
    pub mesh_stats: MeshStats,
    /// Seconds spent building the BVHs.
    pub build_seconds: f64,
}

impl Geometry {
    /// Builds the BVHs over `spheres` and the faces of `meshes`. Degenerate (zero-area or
    /// non-finite) triangles are left out and counted in [`Geometry::mesh_stats`].
    pub fn build(spheres: &[Sphere], meshes: Vec<Mesh>) -> Self {
        let start = Instant::now();
        let mut stats = MeshStats::default();
        let mut triangles = Vec::new();
        let mut info = Vec::new();
        for (m, mesh) in meshes.iter().enumerate() {
            // In parallel (in order): the f64 degeneracy test is a tenth of a large build.
            let faces: Vec<Option<Triangle>> = (0..mesh.faces.len())
                .into_par_iter()
                .map(|f| {
                    let triangle = Triangle {
                        vertices: mesh.face_positions(f),
                    };
                    (!triangle.is_degenerate()).then_some(triangle)
                })
                .collect();
            for (f, triangle) in faces.into_iter().enumerate() {
                let Some(triangle) = triangle else {
                    stats.degenerate_triangles += 1;
                    continue;
                };
                triangles.push(triangle);
                info.push(TriangleInfo {
                    mesh: m as u32,
                    face: f as u32,
                });
            }
        }
        let spheres = Accel::build(spheres);
        let triangles = Accel::build(&triangles);
        let triangle_info = match &triangles {
            Some(t) => (0..t.len() as u32)
                .map(|i| info[t.original_index(i) as usize])
                .collect(),
            None => Vec::new(),
        };
        let packed = triangles.as_ref().map_or_else(Vec::new, |t| {
            t.primitives.iter().map(PackedTriangle::from).collect()
        });
        Self {
            spheres,
            triangles,
            packed,
            triangle_info,
            meshes,
            mesh_stats: stats,
            build_seconds: start.elapsed().as_secs_f64(),
        }
    }

    /// Whether there are any triangles.
    pub fn has_triangles(&self) -> bool {
        self.triangles.is_some()
    }

    /// Number of spheres and of (non-degenerate) triangles.
    pub fn counts(&self) -> (usize, usize) {
        (
            self.spheres.as_ref().map_or(0, Accel::len),
            self.triangles.as_ref().map_or(0, Accel::len),
        )
    }

    /// The sphere at a BVH position from a [`Hit`].
    #[inline]
    pub fn sphere(&self, index: u32) -> &Sphere {
        self.spheres
            .as_ref()
            .expect("a sphere hit implies spheres")
            .get(index)
    }

    /// The triangle at a BVH position from a [`Hit`], with its mesh and face.
    #[inline]
    pub fn triangle(&self, index: u32) -> (&Triangle, TriangleInfo) {
        let t = self
            .triangles
            .as_ref()
            .expect("a triangle hit implies triangles")
            .get(index);
        (t, self.triangle_info[index as usize])
    }

    /// The nearest hit along `ray` in `(tmin, tmax)`.
    #[inline]
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut tmax = ray.tmax;
        if let Some(triangles) = &self.triangles {
            let shear = ray.shear();
            triangles.closest(ray, |r, id| {
                let query = Ray {
                    tmax: r.tmax,
                    ..*ray
                };
                match self.packed[id].intersect(&query, &shear) {
                    Some(h) => {
                        best = Some(Hit {
                            t: h.t,
                            kind: HitKind::Triangle {
                                index: id as u32,
                                b1: h.b1,
                                b2: h.b2,
                            },
                        });
                        h.t
                    }
                    None => f32::INFINITY,
                }
            });
            if let Some(h) = best {
                tmax = h.t;
            }
        }
        if let Some(spheres) = &self.spheres {
            let query = Ray { tmax, ..*ray };
            spheres.closest(&query, |r, id| {
                let t = spheres.primitives[id].intersect(&Ray {
                    tmax: r.tmax,
                    ..*ray
                });
                if t < r.tmax {
                    best = Some(Hit {
                        t,
                        kind: HitKind::Sphere(id as u32),
                    });
                }
                t
            });
        }
        best
    }

    /// Whether anything lies along `ray` in `(tmin, tmax)`.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        if let Some(spheres) = &self.spheres
            && spheres.any(ray, |id| spheres.primitives[id].intersect(ray))
        {
            return true;
        }
        if let Some(triangles) = &self.triangles {
            let shear = ray.shear();
            return triangles.any(ray, |id| {
                self.packed[id]
                    .intersect(ray, &shear)
                    .map_or(f32::INFINITY, |h| h.t)
            });
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(x: f32) -> Sphere {
        Sphere {
            center: Vec3::new(x, 0.0, 0.0),
            radius: 0.5,
            material: 0,
        }
    }

    #[test]
    fn closest_hit_picks_the_nearest_of_many() {
        let spheres: Vec<Sphere> = (0..50).map(|i| sphere(i as f32 * 2.0)).collect();
        let g = Geometry::build(&spheres, Vec::new());
        let ray = Ray::new(Vec3::new(-10.0, 0.0, 0.0), Vec3::X, f32::INFINITY);
        let hit = g.closest_hit(&ray).unwrap();
        assert!((hit.t - 9.5).abs() < 1e-5, "{hit:?}");
        let HitKind::Sphere(i) = hit.kind else {
            panic!("expected a sphere")
        };
        assert_eq!(g.sphere(i).center.x, 0.0);
        // A ray starting between spheres 3 and 4 hits sphere 4.
        let ray = Ray::new(Vec3::new(7.0, 0.0, 0.0), Vec3::X, f32::INFINITY);
        assert!((g.closest_hit(&ray).unwrap().t - 0.5).abs() < 1e-5);
        assert!(g.occluded(&ray));
        let short = Ray::new(Vec3::new(7.0, 0.0, 0.0), Vec3::X, 0.4);
        assert!(!g.occluded(&short));
    }

    #[test]
    fn axis_parallel_rays_with_negative_zero_components_hit() {
        let spheres: Vec<Sphere> = (0..3).map(|i| sphere(i as f32 * 3.0)).collect();
        let g = Geometry::build(&spheres, Vec::new());
        for (origin, direction) in [
            (Vec3::new(0.0, 0.0, 5.0), -Vec3::Z),
            (Vec3::new(0.0, 5.0, 0.0), -Vec3::Y),
            (Vec3::new(20.0, 0.0, 0.0), -Vec3::X),
        ] {
            let ray = Ray::new(origin, direction, f32::INFINITY);
            assert!(g.closest_hit(&ray).is_some(), "{origin} {direction}");
            assert!(g.occluded(&ray), "{origin} {direction}");
        }
    }

    #[test]
    fn single_triangle_and_sphere_in_front() {
        let mesh = Mesh {
            positions: vec![
                Vec3::new(-1.0, -1.0, -5.0),
                Vec3::new(1.0, -1.0, -5.0),
                Vec3::new(0.0, 1.0, -5.0),
            ],
            faces: vec![[0, 1, 2], [0, 0, 1]],
            ..Default::default()
        };
        let g = Geometry::build(&[], vec![mesh.clone()]);
        assert_eq!(g.mesh_stats.degenerate_triangles, 1);
        let ray = Ray::new(Vec3::ZERO, -Vec3::Z, f32::INFINITY);
        let hit = g.closest_hit(&ray).unwrap();
        assert!((hit.t - 5.0).abs() < 1e-6);
        let s = Sphere {
            center: Vec3::new(0.0, 0.0, -2.0),
            radius: 0.5,
            material: 0,
        };
        let g = Geometry::build(&[s], vec![mesh]);
        assert!((g.closest_hit(&ray).unwrap().t - 1.5).abs() < 1e-6);
    }

    #[test]
    fn split_bvh_finds_what_testing_every_triangle_finds() {
        // 40 000 triangles: built as two halves. Oracle: the ray test on every triangle.
        let data = crate::meshgen::torus(1.0, 0.35, 200, 100);
        let mesh = Mesh {
            positions: data.positions.iter().map(|p| p.as_vec3()).collect(),
            faces: data.faces.clone(),
            ..Default::default()
        };
        let triangles: Vec<Triangle> = (0..mesh.faces.len())
            .map(|f| Triangle {
                vertices: mesh.face_positions(f),
            })
            .collect();
        assert!(triangles.len() >= SPLIT_BUILD_MIN);
        let g = Geometry::build(&[], vec![mesh]);
        let accel = g.triangles.as_ref().unwrap();
        assert_eq!(accel.parts.len(), 2);
        let mut random = super::super::test_random(0x2545_f491);
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..3000 {
            let origin = Vec3::new(random(), random(), random()) * 3.0 + Vec3::new(0.0, 0.0, 2.5);
            let target = Vec3::new(random(), random(), random()) * 1.4;
            let ray = Ray::new(origin, (target - origin).normalize(), f32::INFINITY);
            let shear = ray.shear();
            let nearest = triangles
                .iter()
                .filter_map(|t| t.intersect(&ray, &shear))
                .map(|h| h.t)
                .fold(f32::INFINITY, f32::min);
            let found = g.closest_hit(&ray).map_or(f32::INFINITY, |h| h.t);
            assert_eq!(found, nearest, "ray from {origin} to {target}");
            assert_eq!(g.occluded(&ray), nearest.is_finite());
            if nearest.is_finite() {
                hits += 1;
                // A segment that ends before the nearest hit is unoccluded.
                let short = Ray::new(ray.origin, ray.direction, nearest * 0.999);
                assert!(!g.occluded(&short));
            } else {
                misses += 1;
            }
        }
        assert!(hits > 500 && misses > 500, "{hits} hits, {misses} misses");
    }
}
