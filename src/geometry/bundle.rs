//! Closest hits for a bundle of camera rays: the BVHs are traversed once with the bundle's
//! [`Frustum`], and when that reaches only a few primitives every ray of the bundle tests just
//! those, without a traversal of its own.
//!
//! A ray's hit always lies inside the boxes of every BVH node above the primitive it hits, and
//! inside the frustum, so the primitives whose boxes the frustum may touch include every one a
//! ray of the bundle can hit: the direct tests find the same nearest hit as a traversal. Between
//! triangles at exactly the same distance both take the one with the lower BVH position (and a
//! sphere wins over a triangle only when it is nearer), so the choice does not depend on the
//! order of the tests either.

use obvhs::Boundable;

use super::accel::{Positions, Region};
use super::{Frustum, Geometry, Hit, HitKind, PacketLanes, Ray, SPHERE_RAYS, SphereRays};
use crate::simd::{Kernels, SimdWork};

/// The most primitives a bundle's rays test directly: a rejected triangle or sphere costs a
/// fraction of a wide node visit, so direct tests pay even for a few dozen primitives.
pub const BUNDLE_PRIMITIVES: usize = 32;

/// Bundles with fewer triangles than this test them ray by ray: setting up eight rays a
/// register costs more than a few scalar tests.
const BUNDLE_LANE_TRIANGLES: usize = 4;

/// Nodes a frustum traversal visits before it gives up: a bundle that meets more of a BVH than
/// this has more primitives than [`BUNDLE_PRIMITIVES`] in all but contrived cases.
const BUNDLE_NODES: usize = 32;

/// A lane that has met none of a bundle's spheres.
const NO_SPHERE: u32 = u32::MAX;

/// The primitives (BVH positions) a bundle of rays may hit, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Bundle {
    spheres: Positions<BUNDLE_PRIMITIVES>,
    triangles: Positions<BUNDLE_PRIMITIVES>,
}

/// What a frustum may reach of a BVH: the leaves whose boxes it may touch, and in them the
/// primitives whose own (unquantized) boxes it may touch too.
impl<P: Boundable> Region<P> for Frustum {
    #[inline(always)]
    fn may_reach_box(&self, min: glam::Vec3, max: glam::Vec3) -> bool {
        self.may_touch(min, max)
    }

    #[inline(always)]
    fn may_reach(&self, primitive: &P) -> bool {
        // Child boxes are quantized to a grid of a 255th of the node's extent: next to a huge
        // primitive (a ground sphere), a small one's box can be many times its size.
        let own = primitive.aabb();
        self.may_touch(own.min.into(), own.max.into())
    }
}

impl Geometry {
    /// The primitives that rays from the frustum's apex inside it may hit, when there are at
    /// most [`BUNDLE_PRIMITIVES`]; `None` when the rays should traverse the BVHs instead.
    #[inline(always)]
    pub fn bundle(&self, frustum: &Frustum) -> Option<Bundle> {
        let mut bundle = Bundle::default();
        if let Some(spheres) = &self.spheres
            && !spheres.gather::<_, _, BUNDLE_NODES>(
                frustum,
                &mut bundle.spheres,
                BUNDLE_PRIMITIVES,
            )
        {
            return None;
        }
        if let Some(triangles) = &self.triangles {
            let room = BUNDLE_PRIMITIVES - bundle.spheres.len();
            if !triangles.gather::<_, _, BUNDLE_NODES>(frustum, &mut bundle.triangles, room) {
                return None;
            }
        }
        Some(bundle)
    }

    /// The nearest hit of a camera ray: by direct tests of its `bundle`'s primitives when the ray
    /// belongs to one, else by traversing the BVHs.
    pub fn camera_ray_hit(&self, ray: &Ray, bundle: Option<&Bundle>) -> Option<Hit> {
        struct Work<'a>(&'a Geometry, &'a Ray, Option<&'a Bundle>);
        impl SimdWork for Work<'_> {
            type Output = Option<Hit>;
            #[inline(always)]
            fn run<K: Kernels>(self, kernels: K) -> Option<Hit> {
                self.0.camera_ray_hit_with(kernels, self.1, self.2)
            }
        }
        self.simd().dispatch(Work(self, ray, bundle))
    }

    /// The nearest hit along `ray`, a ray of `bundle`'s frustum, among the bundle's primitives:
    /// the hit [`Geometry::closest_hit`] finds, by direct tests.
    pub fn closest_hit_in_bundle(&self, ray: &Ray, bundle: &Bundle) -> Option<Hit> {
        self.camera_ray_hit(ray, Some(bundle))
    }

    /// [`Geometry::camera_ray_hit`] with `kernels`, compiled where it is called.
    #[inline(always)]
    pub(crate) fn camera_ray_hit_with<K: Kernels>(
        &self,
        kernels: K,
        ray: &Ray,
        bundle: Option<&Bundle>,
    ) -> Option<Hit> {
        match bundle {
            Some(bundle) => self.test_bundle(ray, bundle),
            None => self.closest_hit_with(kernels, ray),
        }
    }

    /// The nearest hits of a block's camera `rays` (at most [`super::PACKET`]) into `out`:
    /// against the block's `bundle` where it has one ([`Geometry::bundle_hits_with`]), else as
    /// a packet ([`Geometry::packet_hits_with`]).
    #[inline(always)]
    pub(crate) fn camera_hits_with<K: Kernels>(
        &self,
        kernels: K,
        rays: &[Ray],
        bundle: Option<&Bundle>,
        out: &mut [Option<Hit>],
        lanes: &mut PacketLanes,
    ) {
        match bundle {
            Some(bundle) => self.bundle_hits_with(kernels, rays, bundle, out, lanes),
            None => self.packet_hits_with(kernels, rays, out, lanes),
        }
    }

    /// [`Geometry::closest_hit_in_bundle`], compiled where it is called.
    #[inline(always)]
    fn test_bundle(&self, ray: &Ray, bundle: &Bundle) -> Option<Hit> {
        let mut best = [self.nearest_bundle_triangle(ray, bundle)];
        self.nearest_bundle_spheres(std::slice::from_ref(ray), bundle, &mut best);
        best[0]
    }

    /// The nearest hit along `ray`, a ray of `bundle`'s frustum, among the bundle's triangles.
    #[inline(always)]
    fn nearest_bundle_triangle(&self, ray: &Ray, bundle: &Bundle) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut tmax = ray.tmax;
        if !bundle.triangles.is_empty() {
            let packed = self.packed();
            let shear = ray.shear();
            for &id in &bundle.triangles[..] {
                let query = Ray {
                    tmax: if best.is_some() { tmax.next_up() } else { tmax },
                    ..*ray
                };
                if let Some(h) = packed[id as usize].intersect(&query, &shear)
                    && super::queries::nearer_triangle(h.t, id, best)
                {
                    tmax = h.t;
                    best = Some(Hit {
                        t: h.t,
                        kind: HitKind::Triangle {
                            index: id,
                            b1: h.b1,
                            b2: h.b2,
                        },
                    });
                }
            }
        }
        best
    }

    /// The nearest hit of each of `rays`, rays of `bundle`'s frustum, into `out`: the hit
    /// already there (its nearest triangle hit, if any) or one of the bundle's spheres before
    /// it, [`SPHERE_RAYS`] rays at a time. (Lanes past the rays repeat the first; their
    /// answers go nowhere.)
    #[inline(always)]
    fn nearest_bundle_spheres(&self, rays: &[Ray], bundle: &Bundle, out: &mut [Option<Hit>]) {
        let Some(spheres) = &self.spheres else {
            return;
        };
        if bundle.spheres.is_empty() {
            return;
        }
        let mut start = 0;
        while start < rays.len() {
            let end = rays.len().min(start + SPHERE_RAYS);
            let mut lanes = SphereRays::new(&rays[start..end]);
            for l in 0..end - start {
                if let Some(h) = out[start + l] {
                    lanes.tmax[l] = h.t;
                }
            }
            // Each lane's nearest sphere so far, chosen by select in all lanes at once: a lane
            // stored alone would hold up the next sphere's vector load of the lanes' `tmax`.
            let mut nearest = [NO_SPHERE; SPHERE_RAYS];
            for &id in &bundle.spheres[..] {
                let t = spheres.primitives[id as usize].intersect_lanes(&lanes);
                for l in 0..SPHERE_RAYS {
                    let nearer = t[l] < lanes.tmax[l];
                    lanes.tmax[l] = if nearer { t[l] } else { lanes.tmax[l] };
                    nearest[l] = if nearer { id } else { nearest[l] };
                }
            }
            for l in 0..end - start {
                if nearest[l] != NO_SPHERE {
                    out[start + l] = Some(Hit {
                        t: lanes.tmax[l],
                        kind: HitKind::Sphere(nearest[l]),
                    });
                }
            }
            start = end;
        }
    }

    /// The nearest hits of `rays` (at most [`super::PACKET`], rays of `bundle`'s frustum) into
    /// `out`: the distances [`Geometry::closest_hit`] finds, with the bundle's triangles tested
    /// against a group of rays at once (the packet's rule for equal distances), then its spheres
    /// against [`SPHERE_RAYS`] rays at once.
    pub fn bundle_hits(&self, rays: &[Ray], bundle: &Bundle, out: &mut [Option<Hit>]) {
        let lanes = &mut PacketLanes::default();
        self.simd()
            .dispatch(BundleHits(self, rays, bundle, out, lanes))
    }

    /// [`Geometry::bundle_hits`] with `kernels` and the packet's scratch `lanes`.
    #[inline(always)]
    pub(crate) fn bundle_hits_with<K: Kernels>(
        &self,
        kernels: K,
        rays: &[Ray],
        bundle: &Bundle,
        out: &mut [Option<Hit>],
        lanes: &mut PacketLanes,
    ) {
        kernels.apart(BundleHits(self, rays, bundle, out, lanes))
    }

    /// [`Geometry::bundle_hits_with`], compiled into its caller.
    #[inline(always)]
    fn bundle_hits_inlined<K: Kernels>(
        &self,
        kernels: K,
        rays: &[Ray],
        bundle: &Bundle,
        out: &mut [Option<Hit>],
        lanes: &mut PacketLanes,
    ) {
        if bundle.triangles.is_empty() {
            out[..rays.len()].fill(None);
        } else if rays.len() < super::packet::FEWEST_RAYS
            || bundle.triangles.len() < BUNDLE_LANE_TRIANGLES
        {
            for i in 0..rays.len() {
                out[i] = self.nearest_bundle_triangle(&rays[i], bundle);
            }
        } else {
            super::packet::bundle_triangles(
                kernels,
                self.packed(),
                &bundle.triangles,
                rays,
                out,
                lanes,
            );
        }
        self.nearest_bundle_spheres(rays, bundle, out);
    }
}

/// [`Geometry::bundle_hits_with`]'s work, for [`crate::simd::Simd::dispatch`] and
/// [`Kernels::apart`].
struct BundleHits<'a>(
    &'a Geometry,
    &'a [Ray],
    &'a Bundle,
    &'a mut [Option<Hit>],
    &'a mut PacketLanes,
);

impl SimdWork for BundleHits<'_> {
    type Output = ();
    #[inline(always)]
    fn run<K: Kernels>(self, kernels: K) {
        self.0
            .bundle_hits_inlined(kernels, self.1, self.2, self.3, self.4)
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::geometry::{Mesh, Sphere};

    /// The 8×8 blocks of a 64×64 film whose film position (`x`, `y`) looks along
    /// `direction(x, y)` from the origin: each block's frustum and rays through its pixels'
    /// corners and centers (its own edges included).
    fn blocks(direction: impl Fn(f32, f32) -> Vec3) -> Vec<(Frustum, Vec<Ray>)> {
        let mut out = Vec::new();
        for by in 0..8 {
            for bx in 0..8 {
                let (x0, y0) = (bx as f32 * 8.0, by as f32 * 8.0);
                let edges = [
                    direction(x0, y0),
                    direction(x0 + 8.0, y0),
                    direction(x0 + 8.0, y0 + 8.0),
                    direction(x0, y0 + 8.0),
                ];
                let rays = (0..=16)
                    .flat_map(|k| (0..=16).map(move |j| (k, j)))
                    .map(|(k, j)| {
                        let d = direction(x0 + k as f32 * 0.5, y0 + j as f32 * 0.5);
                        Ray::new(Vec3::ZERO, d.normalize(), f32::INFINITY)
                    })
                    .collect();
                out.push((Frustum::new(Vec3::ZERO, edges).unwrap(), rays));
            }
        }
        out
    }

    /// Spheres and a mesh of small triangles scattered in front of the origin.
    fn scattered(spheres: usize, triangles: usize) -> Geometry {
        let mut random = super::super::test_random(0x2545_f491);
        let sphere_list: Vec<Sphere> = (0..spheres)
            .map(|_| Sphere {
                center: Vec3::new(random() * 4.0, random() * 4.0, -6.0 + random() * 3.0),
                radius: 0.2 + 0.3 * random().abs(),
                material: 0,
            })
            .collect();
        let mut mesh = Mesh::default();
        for _ in 0..triangles {
            let c = Vec3::new(random() * 4.0, random() * 4.0, -6.0 + random() * 3.0);
            let base = mesh.positions.len() as u32;
            for _ in 0..3 {
                mesh.positions
                    .push(c + 0.6 * Vec3::new(random(), random(), random()));
            }
            mesh.faces.push([base, base + 1, base + 2]);
        }
        let meshes = if triangles > 0 {
            vec![mesh]
        } else {
            Vec::new()
        };
        Geometry::build(&sphere_list, &meshes)
    }

    #[test]
    fn bundles_find_the_hits_of_a_full_traversal() {
        // Oracle: closest_hit's own traversal, for rays of many small frustums (8×8 blocks of a
        // 64×64 image looking down −z) over scenes with few and with many primitives.
        let mut bundled_rays = 0;
        for (spheres, triangles) in [(3, 0), (0, 5), (6, 40), (40, 400)] {
            let g = scattered(spheres, triangles);
            let direction = |x: f32, y: f32| Vec3::new(x / 32.0 - 1.0, 1.0 - y / 32.0, -1.0);
            for (frustum, rays) in blocks(direction) {
                let Some(bundle) = g.bundle(&frustum) else {
                    continue;
                };
                for ray in &rays {
                    assert_eq!(g.closest_hit_in_bundle(ray, &bundle), g.closest_hit(ray));
                    bundled_rays += 1;
                }
                // Eight rays at a time: the same distances, at every level.
                for simd in crate::simd::Simd::supported() {
                    let g = g.clone().with_simd(simd);
                    for block in rays.chunks(super::super::PACKET) {
                        let mut hits = vec![None; block.len()];
                        g.bundle_hits(block, &bundle, &mut hits);
                        for (ray, hit) in block.iter().zip(&hits) {
                            let single = g.closest_hit(ray);
                            assert_eq!(hit.map(|h| h.t), single.map(|h| h.t), "{ray:?}");
                        }
                    }
                }
            }
        }
        assert!(
            bundled_rays > 10_000,
            "{bundled_rays} rays took the bundle path"
        );
    }

    #[test]
    fn bundles_inside_a_closed_cube_never_leak() {
        // A camera at the center of the 12-triangle cube, looking at a corner so that the rays
        // of the middle blocks run exactly through edges and the vertex: every bundled ray
        // hits, at the traversal's distance (which face of an edge wins may differ).
        let cube = crate::scene::procedural::cube();
        let mesh = Mesh {
            positions: cube.positions.iter().map(|p| p.as_vec3()).collect(),
            faces: cube.faces,
            ..Mesh::default()
        };
        let g = Geometry::build(&[], &[mesh]);
        let forward = Vec3::ONE.normalize();
        let right = forward.cross(Vec3::Y).normalize();
        let up = right.cross(forward);
        let direction = |x: f32, y: f32| forward + (x / 32.0 - 1.0) * right + (1.0 - y / 32.0) * up;
        let mut bundled = 0;
        for (frustum, rays) in blocks(direction) {
            let bundle = g.bundle(&frustum).expect("12 triangles fit a bundle");
            for block in rays.chunks(super::super::PACKET) {
                let mut hits = vec![None; block.len()];
                g.bundle_hits(block, &bundle, &mut hits);
                for (ray, hit) in block.iter().zip(&hits) {
                    let traversed = g.closest_hit(ray).map(|h| h.t);
                    assert!(hit.is_some(), "a packet ray leaks out of the cube: {ray:?}");
                    assert_eq!(hit.map(|h| h.t), traversed);
                }
            }
            for ray in rays {
                let (direct, traversed) =
                    (g.closest_hit_in_bundle(&ray, &bundle), g.closest_hit(&ray));
                let (Some(direct), Some(traversed)) = (direct, traversed) else {
                    panic!("a ray leaks out of the cube: {ray:?}");
                };
                assert_eq!(direct.t, traversed.t);
                bundled += 1;
            }
        }
        assert_eq!(bundled, 64 * 17 * 17);
    }

    #[test]
    fn many_primitives_in_view_give_no_bundle() {
        let g = scattered(40, 400);
        let edges = [
            Vec3::new(-1.0, -1.0, -1.0),
            Vec3::new(1.0, -1.0, -1.0),
            Vec3::new(1.0, 1.0, -1.0),
            Vec3::new(-1.0, 1.0, -1.0),
        ];
        assert!(
            g.bundle(&Frustum::new(Vec3::ZERO, edges).unwrap())
                .is_none()
        );
    }
}
