//! All of a scene's geometry and the queries the renderer asks of it: the closest hit of a camera
//! ray and whether a shadow ray is blocked.
//!
//! Each kind of primitive has its own BVHs ([`Accel`]), so a scene without meshes never enters
//! the triangle path and one without spheres never the sphere path. The queries run through
//! [`Simd::dispatch`] at the level chosen when the geometry was built.

use std::time::Instant;

use rayon::prelude::*;

use super::accel::PrimitiveTest;
use super::beam::spheres_in_beam;
use super::{
    Accel, Mesh, MeshStats, PackedTriangle, PacketLanes, Ray, RayShear, SPHERE_RAYS, Sphere,
    SphereRays, Triangle, TriangleInfo, edge_insets,
};
use crate::simd::{Kernels, Simd, SimdWork};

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

/// The fewest triangles whose shading data are asked for ahead (see
/// [`Geometry::mesh_data_outgrows_cache`]); below it the data sit in the caches and the passes
/// would only add instructions.
pub const SHADING_PREFETCH_TRIANGLES: usize = 32_768;

/// What shading reads of a triangle besides its vertices, kept together so that one cache line
/// brings it.
#[derive(Clone, Copy, Debug)]
struct TriangleRecord {
    info: TriangleInfo,
    insets: [f32; 3],
}

/// All of a scene's geometry: one set of BVHs per primitive kind, either absent when the scene
/// has none.
#[derive(Clone, Debug)]
pub struct Geometry {
    pub(super) spheres: Option<Accel<Sphere>>,
    /// The triangles, in BVH order as the ray test reads them.
    pub(super) triangles: Option<Accel<PackedTriangle>>,
    /// For each triangle in BVH order, its mesh and face and its edge insets.
    triangle_records: Vec<TriangleRecord>,
    /// The instruction set the queries run on.
    simd: Simd,
    /// What building found in the meshes.
    pub mesh_stats: MeshStats,
    /// Seconds spent building the BVHs.
    pub build_seconds: f64,
}

impl Geometry {
    /// Builds the BVHs over `spheres` and the faces of `meshes`, for the instruction set
    /// [`Simd::detect`] chooses. Degenerate (zero-area or non-finite) triangles are left out and
    /// counted in [`Geometry::mesh_stats`].
    pub fn build(spheres: &[Sphere], meshes: &[Mesh]) -> Self {
        let start = Instant::now();
        let mut stats = MeshStats::default();
        // Sized once: on a large mesh, memory the kernel must clear is much of the build.
        let faces: usize = meshes.iter().map(|m| m.faces.len()).sum();
        let mut triangles = Vec::with_capacity(faces);
        let mut records = Vec::with_capacity(faces);
        for (m, mesh) in meshes.iter().enumerate() {
            let triangle = |f: usize| Triangle {
                vertices: mesh.face_positions(f),
            };
            let record = |f: usize, insets: [f32; 3]| TriangleRecord {
                info: TriangleInfo {
                    mesh: m as u32,
                    face: f as u32,
                },
                insets,
            };
            // In parallel (in order): the f64 areas are a tenth of a large build.
            let insets: Vec<Option<[f32; 3]>> = (0..mesh.faces.len())
                .into_par_iter()
                .map(|f| {
                    let t = triangle(f);
                    t.double_area().map(|area| edge_insets(t.vertices, area))
                })
                .collect();
            let degenerate = insets.par_iter().filter(|i| i.is_none()).count();
            stats.degenerate_triangles += degenerate;
            if degenerate == 0 {
                // Every face is a triangle, so both lists fill in parallel, in place and in
                // order.
                triangles.par_extend((0..mesh.faces.len()).into_par_iter().map(triangle));
                records.par_extend(
                    insets
                        .into_par_iter()
                        .enumerate()
                        .map(|(f, insets)| record(f, insets.unwrap_or_default())),
                );
                continue;
            }
            for (f, insets) in insets.into_iter().enumerate() {
                if let Some(insets) = insets {
                    triangles.push(triangle(f));
                    records.push(record(f, insets));
                }
            }
        }
        let spheres = Accel::build(spheres);
        let triangles = Accel::build(&triangles);
        // In parallel: on a large mesh the gather waits on a cache miss per triangle.
        let triangle_records = match &triangles {
            Some(t) => (0..t.len() as u32)
                .into_par_iter()
                .map(|i| records[t.original_index(i) as usize])
                .collect(),
            None => Vec::new(),
        };
        Self {
            spheres,
            triangles,
            triangle_records,
            simd: Simd::detect(),
            mesh_stats: stats,
            build_seconds: start.elapsed().as_secs_f64(),
        }
    }

    /// The same geometry, queried at `simd`'s level.
    pub fn with_simd(mut self, simd: Simd) -> Self {
        self.simd = simd;
        self
    }

    /// The instruction set the queries run on.
    pub fn simd(&self) -> Simd {
        self.simd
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
    #[inline(always)]
    pub fn sphere(&self, index: u32) -> &Sphere {
        self.spheres
            .as_ref()
            .expect("a sphere hit implies spheres")
            .get(index)
    }

    /// The triangles in BVH order (none without triangles).
    #[inline(always)]
    pub(super) fn packed(&self) -> &[PackedTriangle] {
        self.triangles.as_ref().map_or(&[], |t| &t.primitives)
    }

    /// The triangle at a BVH position from a [`Hit`], with its mesh and face. Its vertices come
    /// from the ray test's copy, which the hit has just brought into the cache.
    #[inline(always)]
    pub fn triangle(&self, index: u32) -> (Triangle, TriangleInfo) {
        (
            Triangle::from(&self.packed()[index as usize]),
            self.triangle_records[index as usize].info,
        )
    }

    /// The [`edge_insets`] of the triangle at a BVH position from a [`Hit`].
    #[inline(always)]
    pub fn edge_insets(&self, index: u32) -> [f32; 3] {
        self.triangle_records[index as usize].insets
    }

    /// The mesh and face of the triangle at a BVH position from a [`Hit`].
    #[inline(always)]
    pub fn triangle_info(&self, index: u32) -> TriangleInfo {
        self.triangle_records[index as usize].info
    }

    /// Whether the mesh data that shading reads (each triangle's mesh and face, the face's
    /// indices, the vertex normals: some 30 bytes a triangle) outgrow a core's L2 cache
    /// (512 KiB to 1 MiB on current x86 cores), so that asking for them ahead pays
    /// ([`SHADING_PREFETCH_TRIANGLES`]).
    #[inline(always)]
    pub(crate) fn mesh_data_outgrows_cache(&self) -> bool {
        self.triangle_records.len() >= SHADING_PREFETCH_TRIANGLES
    }

    /// Asks the CPU for the mesh, face and edge insets of the triangle at a BVH position ahead
    /// of its use.
    #[inline(always)]
    pub(crate) fn prefetch_triangle_info<K: Kernels>(&self, kernels: K, index: u32) {
        kernels.prefetch(&self.triangle_records[index as usize]);
    }

    /// The nearest hit along `ray` in `(tmin, tmax)`, by traversing the BVHs.
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        self.simd.dispatch(ClosestHit(self, ray))
    }

    /// Whether anything lies along `ray` in `(tmin, tmax)`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.simd.dispatch(Occluded(self, ray))
    }

    /// [`Geometry::closest_hit`] with `kernels`, compiled into its caller (a call per ray would
    /// cost more than the traversal of a small scene saves by being shared).
    #[inline(always)]
    pub(crate) fn closest_hit_with<K: Kernels>(&self, kernels: K, ray: &Ray) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        if let Some(triangles) = &self.triangles {
            let mut test = NearestTriangle {
                packed: &triangles.primitives,
                ray,
                shear: LazyShear::default(),
                best: None,
            };
            triangles.closest(kernels, ray, &mut test);
            best = test.best;
        }
        self.nearest_sphere_after(kernels, ray, best)
    }

    /// The nearest hit along `ray`: `best` (the nearest triangle hit, if any) or a sphere
    /// before it.
    #[inline(always)]
    fn nearest_sphere_after<K: Kernels>(
        &self,
        kernels: K,
        ray: &Ray,
        best: Option<Hit>,
    ) -> Option<Hit> {
        let Some(spheres) = &self.spheres else {
            return best;
        };
        let query = Ray {
            tmax: best.map_or(ray.tmax, |h| h.t),
            ..*ray
        };
        let mut test = NearestSphere {
            spheres: &spheres.primitives,
            ray,
            best,
        };
        spheres.closest(kernels, &query, &mut test);
        test.best
    }

    /// The nearest hits of `rays` (at most [`super::PACKET`] camera rays, one block's) into
    /// `out`: the hits [`Geometry::closest_hit`] finds, with the triangles traced as one packet
    /// (a few rays, and rays through a BVH of one node, are traced one by one).
    pub fn packet_hits(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        let lanes = &mut PacketLanes::default();
        self.simd.dispatch(PacketHits(self, rays, out, lanes))
    }

    /// [`Geometry::packet_hits`] with `kernels` and the packet's scratch `lanes`.
    #[inline(always)]
    pub(crate) fn packet_hits_with<K: Kernels>(
        &self,
        kernels: K,
        rays: &[Ray],
        out: &mut [Option<Hit>],
        lanes: &mut PacketLanes,
    ) {
        kernels.apart(PacketHits(self, rays, out, lanes))
    }

    /// [`Geometry::packet_hits_with`], compiled into its caller.
    #[inline(always)]
    fn packet_hits_inlined<K: Kernels>(
        &self,
        kernels: K,
        rays: &[Ray],
        out: &mut [Option<Hit>],
        lanes: &mut PacketLanes,
    ) {
        let triangles = match &self.triangles {
            Some(t) if rays.len() >= super::packet::FEWEST_RAYS && t.packets_pay() => t,
            _ => {
                for i in 0..rays.len() {
                    out[i] = self.closest_hit_with(kernels, &rays[i]);
                }
                return;
            }
        };
        super::packet::trace_triangles(kernels, triangles, rays, out, lanes);
        if self.spheres.is_some() {
            for i in 0..rays.len() {
                out[i] = self.nearest_sphere_after(kernels, &rays[i], out[i]);
            }
        }
    }

    /// Whether rays gain from [`Geometry::packet_hits`] and [`Geometry::packet_occluded`]:
    /// where the triangles' BVH has more than its root (otherwise each ray is traced alone
    /// anyway).
    #[inline(always)]
    pub fn packets_pay(&self) -> bool {
        self.triangles.as_ref().is_some_and(|t| t.packets_pay())
    }

    /// Whether anything lies along each of `rays` (at most [`super::PACKET`] shadow rays, one
    /// block's towards one light), into `out`: what [`Geometry::occluded`] answers, with the
    /// triangles traced as one packet whose rays retire at their first hit (a few rays, and
    /// rays through a BVH of one node, are traced one by one) and the spheres inside the
    /// rays' [`Beam`](super::Beam), when there are at most
    /// [`LANE_SPHERES`](super::LANE_SPHERES) of them, tested against [`SPHERE_RAYS`] rays at
    /// once.
    pub fn packet_occluded(&self, rays: &[Ray], out: &mut [bool]) {
        let lanes = &mut PacketLanes::default();
        self.simd.dispatch(PacketOccluded(self, rays, out, lanes))
    }

    /// [`Geometry::packet_occluded`] with `kernels` and the packet's scratch `lanes`.
    #[inline(always)]
    pub(crate) fn packet_occluded_with<K: Kernels>(
        &self,
        kernels: K,
        rays: &[Ray],
        out: &mut [bool],
        lanes: &mut PacketLanes,
    ) {
        kernels.apart(PacketOccluded(self, rays, out, lanes))
    }

    /// [`Geometry::packet_occluded_with`], compiled into its caller.
    #[inline(always)]
    fn packet_occluded_inlined<K: Kernels>(
        &self,
        kernels: K,
        rays: &[Ray],
        out: &mut [bool],
        lanes: &mut PacketLanes,
    ) {
        match &self.triangles {
            Some(t) if rays.len() >= super::packet::FEWEST_RAYS && t.packets_pay() => {
                super::packet::trace_triangles(kernels, t, rays, out, lanes);
            }
            Some(t) => {
                for i in 0..rays.len() {
                    out[i] = self.any_triangle(kernels, t, &rays[i]);
                }
            }
            None => out.fill(false),
        }
        let Some(spheres) = &self.spheres else {
            return;
        };
        if let Some(near) = spheres_in_beam(spheres, rays) {
            any_sphere_lanes(&spheres.primitives, &near, rays, out);
            return;
        }
        for i in 0..rays.len() {
            if !out[i] {
                out[i] = any_sphere(kernels, spheres, &rays[i]);
            }
        }
    }

    /// Whether shadow rays gain from going through [`Geometry::packet_occluded`] together: where
    /// the triangles go as packets ([`Geometry::packets_pay`]), or where there are spheres, of
    /// which a packet tests only those inside its [`Beam`](super::Beam), [`SPHERE_RAYS`] rays
    /// at a time. (Triangles whose BVH is only its root, a floor or a gem, gain nothing from a
    /// packet, whose bookkeeping costs about what such a ray costs alone.)
    #[inline(always)]
    pub fn shadow_packets_pay(&self) -> bool {
        self.packets_pay() || self.spheres.is_some()
    }

    /// [`Geometry::occluded`] with `kernels`, compiled into its caller (as
    /// [`Geometry::closest_hit_with`]).
    #[inline(always)]
    pub(crate) fn occluded_with<K: Kernels>(&self, kernels: K, ray: &Ray) -> bool {
        if let Some(spheres) = &self.spheres
            && any_sphere(kernels, spheres, ray)
        {
            return true;
        }
        self.triangles
            .as_ref()
            .is_some_and(|t| self.any_triangle(kernels, t, ray))
    }

    /// Whether one of the `triangles` (this geometry's) lies along `ray`, by its traversal.
    #[inline(always)]
    fn any_triangle<K: Kernels>(
        &self,
        kernels: K,
        triangles: &Accel<PackedTriangle>,
        ray: &Ray,
    ) -> bool {
        let mut test = AnyTriangle {
            packed: &triangles.primitives,
            ray,
            shear: LazyShear::default(),
        };
        triangles.any(kernels, ray, &mut test)
    }
}

/// [`Geometry::closest_hit`]'s work, for [`Simd::dispatch`].
struct ClosestHit<'a>(&'a Geometry, &'a Ray);

impl SimdWork for ClosestHit<'_> {
    type Output = Option<Hit>;
    #[inline(always)]
    fn run<K: Kernels>(self, kernels: K) -> Option<Hit> {
        self.0.closest_hit_with(kernels, self.1)
    }
}

/// [`Geometry::occluded`]'s work.
struct Occluded<'a>(&'a Geometry, &'a Ray);

impl SimdWork for Occluded<'_> {
    type Output = bool;
    #[inline(always)]
    fn run<K: Kernels>(self, kernels: K) -> bool {
        self.0.occluded_with(kernels, self.1)
    }
}

/// [`Geometry::packet_hits_with`]'s work, for [`Simd::dispatch`] and [`Kernels::apart`].
struct PacketHits<'a>(
    &'a Geometry,
    &'a [Ray],
    &'a mut [Option<Hit>],
    &'a mut PacketLanes,
);

impl SimdWork for PacketHits<'_> {
    type Output = ();
    #[inline(always)]
    fn run<K: Kernels>(self, kernels: K) {
        self.0.packet_hits_inlined(kernels, self.1, self.2, self.3)
    }
}

/// [`Geometry::packet_occluded_with`]'s work.
struct PacketOccluded<'a>(&'a Geometry, &'a [Ray], &'a mut [bool], &'a mut PacketLanes);

impl SimdWork for PacketOccluded<'_> {
    type Output = ();
    #[inline(always)]
    fn run<K: Kernels>(self, kernels: K) {
        self.0
            .packet_occluded_inlined(kernels, self.1, self.2, self.3)
    }
}

/// Whether one of `spheres` lies along `ray`, by its traversal.
#[inline(always)]
fn any_sphere<K: Kernels>(kernels: K, spheres: &Accel<Sphere>, ray: &Ray) -> bool {
    let mut test = AnySphere {
        spheres: &spheres.primitives,
        ray,
    };
    spheres.any(kernels, ray, &mut test)
}

/// Whether a triangle hit at distance `t` and BVH position `index` replaces `best`: when it is
/// nearer, or as near with a lower position. That makes the nearest hit the same whatever order
/// the triangles are tested in (one ray's traversal, a bundle, a packet).
#[inline(always)]
pub(super) fn nearer_triangle(t: f32, index: u32, best: Option<Hit>) -> bool {
    match best {
        None => true,
        Some(Hit {
            t: best_t,
            kind: HitKind::Triangle {
                index: best_index, ..
            },
        }) => t < best_t || (t == best_t && index < best_index),
        Some(Hit { t: best_t, .. }) => t < best_t,
    }
}

/// Sets `occluded[i]` where one of the spheres at `positions` lies along `rays[i]`, testing
/// each against [`SPHERE_RAYS`] rays at once; a group stops once all its rays are occluded.
#[inline(always)]
fn any_sphere_lanes(spheres: &[Sphere], positions: &[u32], rays: &[Ray], occluded: &mut [bool]) {
    let mut start = 0;
    while start < rays.len() {
        let end = rays.len().min(start + SPHERE_RAYS);
        let group = &mut occluded[start..end];
        let lanes = SphereRays::new(&rays[start..end]);
        // The group's occluded rays as bits in a register: the flags in memory, set one by one
        // after each sphere, were read back before the next.
        let all = (1u32 << group.len()) - 1;
        let mut blocked = 0u32;
        for (l, &occluded) in group.iter().enumerate() {
            blocked |= u32::from(occluded) << l;
        }
        for &position in positions {
            if blocked & all == all {
                break;
            }
            let t = spheres[position as usize].intersect_lanes(&lanes);
            for (l, &t) in t.iter().enumerate() {
                blocked |= u32::from(t < f32::INFINITY) << l;
            }
        }
        for (l, occluded) in group.iter_mut().enumerate() {
            *occluded = (blocked >> l) & 1 != 0;
        }
        start = end;
    }
}

/// A ray's [`RayShear`], found when a triangle test first needs it: most shadow rays in a scene
/// with a floor meet no triangle's box, and need none.
#[derive(Clone, Copy, Default)]
struct LazyShear(Option<RayShear>);

impl LazyShear {
    /// The shear of `ray`, the ray every call of this one asks about.
    #[inline(always)]
    fn of(&mut self, ray: &Ray) -> RayShear {
        match self.0 {
            Some(shear) => shear,
            None => {
                let shear = ray.shear();
                self.0 = Some(shear);
                shear
            }
        }
    }
}

/// The nearest triangle hit so far along `ray`.
struct NearestTriangle<'a> {
    packed: &'a [PackedTriangle],
    ray: &'a Ray,
    shear: LazyShear,
    best: Option<Hit>,
}

impl PrimitiveTest for NearestTriangle<'_> {
    #[inline(always)]
    fn distance(&mut self, tmax: f32, position: usize) -> f32 {
        // Once a hit is found, one step above it, so that a triangle at the same distance is
        // seen too.
        let query = Ray {
            tmax: if self.best.is_some() {
                tmax.next_up()
            } else {
                tmax
            },
            ..*self.ray
        };
        match self.packed[position].intersect(&query, &self.shear.of(self.ray)) {
            Some(h) => {
                if nearer_triangle(h.t, position as u32, self.best) {
                    self.best = Some(Hit {
                        t: h.t,
                        kind: HitKind::Triangle {
                            index: position as u32,
                            b1: h.b1,
                            b2: h.b2,
                        },
                    });
                }
                h.t
            }
            None => f32::INFINITY,
        }
    }
}

/// The nearest hit so far along `ray`, among spheres after the triangles.
struct NearestSphere<'a> {
    spheres: &'a [Sphere],
    ray: &'a Ray,
    best: Option<Hit>,
}

impl PrimitiveTest for NearestSphere<'_> {
    #[inline(always)]
    fn distance(&mut self, tmax: f32, position: usize) -> f32 {
        let t = self.spheres[position].intersect(&Ray { tmax, ..*self.ray });
        if t < tmax {
            self.best = Some(Hit {
                t,
                kind: HitKind::Sphere(position as u32),
            });
        }
        t
    }
}

/// Any triangle along the shadow ray `ray`.
struct AnyTriangle<'a> {
    packed: &'a [PackedTriangle],
    ray: &'a Ray,
    shear: LazyShear,
}

impl PrimitiveTest for AnyTriangle<'_> {
    #[inline(always)]
    fn distance(&mut self, _: f32, position: usize) -> f32 {
        self.packed[position]
            .intersect(self.ray, &self.shear.of(self.ray))
            .map_or(f32::INFINITY, |h| h.t)
    }
}

/// Any sphere along the shadow ray `ray`.
struct AnySphere<'a> {
    spheres: &'a [Sphere],
    ray: &'a Ray,
}

impl PrimitiveTest for AnySphere<'_> {
    #[inline(always)]
    fn distance(&mut self, _: f32, position: usize) -> f32 {
        self.spheres[position].intersect(self.ray)
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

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
        let g = Geometry::build(&spheres, &[]);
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
        let g = Geometry::build(&spheres, &[]);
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
        let g = Geometry::build(&[], std::slice::from_ref(&mesh));
        assert_eq!(g.mesh_stats.degenerate_triangles, 1);
        let ray = Ray::new(Vec3::ZERO, -Vec3::Z, f32::INFINITY);
        let hit = g.closest_hit(&ray).unwrap();
        assert!((hit.t - 5.0).abs() < 1e-6);
        let s = Sphere {
            center: Vec3::new(0.0, 0.0, -2.0),
            radius: 0.5,
            material: 0,
        };
        let g = Geometry::build(&[s], &[mesh]);
        assert!((g.closest_hit(&ray).unwrap().t - 1.5).abs() < 1e-6);
    }

    #[test]
    fn split_bvh_finds_what_testing_every_triangle_finds() {
        // 40 000 triangles: built as two halves. Oracle: the ray test on every triangle.
        let data = crate::scene::procedural::torus(1.0, 0.35, 200, 100);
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
        assert!(triangles.len() >= super::super::SPLIT_BUILD_MIN);
        let g = Geometry::build(&[], &[mesh]);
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
