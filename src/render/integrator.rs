//! From a camera ray to a colour: the closest hit, the surface frame at it (flat, smooth or
//! Gouraud normals, facing the viewer), and the shader, with shadow rays for visibility.

use glam::Vec3;

use super::Camera;
use crate::geometry::{
    Bundle, Frustum, Geometry, Hit, HitKind, Ray, Shading, offset_ray_origin,
    shadow_terminator_origin,
};
use crate::scene::Scene;
use crate::shade::{ShadingVertex, shade, shade_gouraud};

/// Rays traced, for statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    /// Camera (primary) rays.
    pub camera: u64,
    /// Shadow rays.
    pub shadow: u64,
}

impl std::ops::AddAssign for RayCounts {
    fn add_assign(&mut self, o: Self) {
        self.camera += o.camera;
        self.shadow += o.shadow;
    }
}

/// Shadow rays to point and spot lights end this fraction (2⁻¹⁶) of the distance short of the
/// light, so a light lying on a surface is not shadowed by that surface.
const SHADOW_RAY_SHORTENING: f32 = 1.0 / 65_536.0;

/// Everything a ray needs to find its colour.
pub struct Integrator<'a> {
    /// The scene: materials, lights, background.
    pub scene: &'a Scene,
    /// Its geometry.
    pub geometry: &'a Geometry,
    /// The camera, for view vectors at Gouraud vertices.
    pub camera: Camera,
    /// Whether smooth and Gouraud meshes start shadow rays from Hanika's lifted point.
    pub terminator_fix: bool,
}

impl Integrator<'_> {
    /// The colour seen along `ray`.
    #[inline]
    pub fn trace(&self, ray: &Ray, counts: &mut RayCounts) -> Vec3 {
        self.trace_object(ray, None, counts).0
    }

    /// The colour seen along `ray` and which object it hit: 0 for none, then spheres (by BVH
    /// position) and meshes (by scene position) numbered from 1. A camera ray of a [`Bundle`]
    /// tests only the bundle's primitives (the same hit, see [`Geometry::closest_hit_in`]).
    #[inline]
    pub fn trace_object(
        &self,
        ray: &Ray,
        bundle: Option<&Bundle>,
        counts: &mut RayCounts,
    ) -> (Vec3, u32) {
        let hit = self.camera_hit(ray, bundle, counts);
        self.shade_camera_hit(ray, hit, None, counts)
    }

    /// The nearest hit of camera ray `ray` (counted as one), among `bundle`'s primitives when
    /// it is a ray of that bundle.
    #[inline]
    pub fn camera_hit(
        &self,
        ray: &Ray,
        bundle: Option<&Bundle>,
        counts: &mut RayCounts,
    ) -> Option<Hit> {
        counts.camera += 1;
        self.geometry.closest_hit_among(ray, bundle)
    }

    /// The colour and object (as [`Integrator::trace_object`]) of camera ray `ray` with its
    /// nearest hit; shadow rays test only the primitives of `shadows` (made by
    /// [`Integrator::shadow_bundles`] from hits that include this one) where it has a bundle
    /// for the light.
    #[inline]
    pub fn shade_camera_hit(
        &self,
        ray: &Ray,
        hit: Option<Hit>,
        shadows: Option<&ShadowBundles>,
        counts: &mut RayCounts,
    ) -> (Vec3, u32) {
        let Some(hit) = hit else {
            return (self.scene.background, 0);
        };
        (self.shade_hit(ray, hit, shadows, counts), self.object(hit))
    }

    /// Bundles for the shadow rays of `hits` (camera rays and their nearest hits): for each
    /// point or spot light, the primitives that the pyramid from the light over the box
    /// around the shadow rays' origins may touch (see [`Frustum::over_box`]). `None` when the
    /// scene has no shadows or no light has a bundle.
    pub fn shadow_bundles<'r>(
        &self,
        hits: impl Iterator<Item = (&'r Ray, Hit)>,
    ) -> Option<ShadowBundles> {
        if !self.scene.shadows {
            return None;
        }
        let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        let mut scale = 0.0f32;
        for (ray, hit) in hits {
            let origin = self.shadow_origin(ray, hit);
            (lo, hi) = (lo.min(origin.point), hi.max(origin.point));
            scale = scale.max(origin.magnitude).max(origin.point.abs().max_element());
        }
        if !(lo.cmple(hi).all() && scale.is_finite()) {
            return None;
        }
        // Shadow rays start at most 2⁻¹⁷·scale off these points (`offset_ray_origin`) and run
        // parallel to the line from them to the light: eight times that is the slack.
        let tolerance = scale * (1.0 / 16_384.0);
        let (lo, hi) = (lo - Vec3::splat(tolerance), hi + Vec3::splat(tolerance));
        let bundles: Vec<Option<Bundle>> = self
            .scene
            .lights
            .iter()
            .map(|light| {
                let apex = light.position()?;
                self.geometry
                    .bundle(&Frustum::over_box(apex, lo, hi, tolerance)?)
            })
            .collect();
        bundles
            .iter()
            .any(Option::is_some)
            .then_some(ShadowBundles(bundles))
    }

    /// Where the shadow rays of a camera ray's hit start, before the offset off the surface:
    /// the re-projected point on a sphere, the hit point on a flat triangle, Hanika's lifted
    /// point on a smooth or Gouraud one (unless the terminator fix is off); with the geometric
    /// normal facing the viewer and the magnitude that bounds the coordinates it came from.
    #[inline]
    fn shadow_origin(&self, ray: &Ray, hit: Hit) -> ShadowOrigin {
        let view = -ray.direction;
        match hit.kind {
            HitKind::Sphere(index) => {
                let (point, mut n) = self.geometry.sphere(index).surface_point(ray.at(hit.t));
                if n.dot(view) < 0.0 {
                    n = -n;
                }
                // The f64 re-projection leaves an error of about an ulp of the point itself.
                ShadowOrigin {
                    point,
                    normal: n,
                    magnitude: 0.0,
                }
            }
            HitKind::Triangle { index, b1, b2 } => {
                let (triangle, info) = self.geometry.triangle(index);
                let mesh = &self.geometry.meshes[info.mesh as usize];
                let point = triangle.point(b1, b2);
                let mut ng = triangle.normal().normalize();
                let sign = if ng.dot(view) < 0.0 { -1.0 } else { 1.0 };
                ng *= sign;
                let [v0, v1, v2] = triangle.vertices;
                let magnitude = v0.abs().max(v1.abs()).max(v2.abs()).max_element();
                let point = if mesh.effective_shading() != Shading::Flat && self.terminator_fix {
                    let normals = mesh.face_normals(info.face as usize).map(|n| sign * n);
                    let weights = [1.0 - b1 - b2, b1, b2];
                    shadow_terminator_origin(point, triangle.vertices, normals, weights)
                } else {
                    point
                };
                ShadowOrigin {
                    point,
                    normal: ng,
                    magnitude,
                }
            }
        }
    }

    /// The object number of a hit (see [`Integrator::trace_object`]).
    #[inline]
    fn object(&self, hit: Hit) -> u32 {
        match hit.kind {
            HitKind::Sphere(index) => 1 + index,
            HitKind::Triangle { index, .. } => {
                let (spheres, _) = self.geometry.counts();
                1 + spheres as u32 + self.geometry.triangle(index).1.mesh
            }
        }
    }

    /// The colour of a hit: the surface frame there and the shader, with shadow rays (testing
    /// only a light's bundle in `shadows` where there is one).
    #[inline]
    fn shade_hit(
        &self,
        ray: &Ray,
        hit: Hit,
        shadows: Option<&ShadowBundles>,
        counts: &mut RayCounts,
    ) -> Vec3 {
        let scene = self.scene;
        let view = -ray.direction;
        let shadows_on = scene.shadows;
        let geometry = self.geometry;
        let ShadowOrigin {
            point: origin,
            normal: ng,
            magnitude,
        } = self.shadow_origin(ray, hit);
        // A shadow test towards light `light` from `origin`, offset along the geometric normal
        // `ng` (which faces the viewer) to the side of the light.
        let mut visible = |light: usize, direction: Vec3, distance: f32| -> f32 {
            if !shadows_on {
                return 1.0;
            }
            counts.shadow += 1;
            let side = if ng.dot(direction) >= 0.0 { ng } else { -ng };
            let start = offset_ray_origin(origin, side, magnitude);
            let tmax = if distance.is_finite() {
                distance * (1.0 - SHADOW_RAY_SHORTENING)
            } else {
                f32::INFINITY
            };
            let shadow_ray = Ray::new(start, direction, tmax);
            let occluded = match shadows.and_then(|s| s.0[light].as_ref()) {
                Some(bundle) => geometry.occluded_in(&shadow_ray, bundle),
                None => geometry.occluded(&shadow_ray),
            };
            if occluded { 0.0 } else { 1.0 }
        };
        match hit.kind {
            HitKind::Sphere(index) => {
                let sphere = geometry.sphere(index);
                let material = &scene.materials[sphere.material as usize];
                // The shadow origin is the re-projected surface point, more accurate than
                // o + t·d, and its normal faces the viewer.
                shade(
                    origin,
                    ng,
                    view,
                    material,
                    scene.ambient,
                    &scene.lights,
                    &mut visible,
                )
            }
            HitKind::Triangle { index, b1, b2 } => {
                let (triangle, info) = geometry.triangle(index);
                let mesh = &geometry.meshes[info.mesh as usize];
                let material = &scene.materials[mesh.material as usize];
                let point = triangle.point(b1, b2);
                let weights = [1.0 - b1 - b2, b1, b2];
                let shading = mesh.effective_shading();
                if shading == Shading::Flat {
                    return shade(
                        point,
                        ng,
                        view,
                        material,
                        scene.ambient,
                        &scene.lights,
                        &mut visible,
                    );
                }
                // `ng` faces the viewer; the vertex normals are turned the same way.
                let sign = if triangle.normal().dot(ng) < 0.0 { -1.0 } else { 1.0 };
                let normals = mesh.face_normals(info.face as usize).map(|n| sign * n);
                if shading == Shading::Gouraud {
                    let vertices = [0, 1, 2].map(|k| ShadingVertex {
                        position: triangle.vertices[k],
                        normal: normals[k],
                        view: self.camera.view_from(triangle.vertices[k]),
                    });
                    return shade_gouraud(
                        point,
                        &vertices,
                        weights,
                        material,
                        scene.ambient,
                        &scene.lights,
                        &mut visible,
                    );
                }
                let interpolated =
                    weights[0] * normals[0] + weights[1] * normals[1] + weights[2] * normals[2];
                let mut n = interpolated.normalize_or(ng);
                if n.dot(view) < 0.0 {
                    n = -n;
                }
                shade(
                    point,
                    n,
                    view,
                    material,
                    scene.ambient,
                    &scene.lights,
                    &mut visible,
                )
            }
        }
    }
}

/// Where a hit's shadow rays start (see [`Integrator::shadow_origin`]).
#[derive(Clone, Copy, Debug)]
struct ShadowOrigin {
    /// The point the offset starts from.
    point: Vec3,
    /// The unit geometric normal, facing the viewer.
    normal: Vec3,
    /// The largest coordinate magnitude the point came from (0: the point's own).
    magnitude: f32,
}

/// For each light of the scene, the bundle its shadow rays from a block of hits test (see
/// [`Integrator::shadow_bundles`]); `None` for lights whose rays traverse the BVHs.
#[derive(Clone, Debug)]
pub struct ShadowBundles(Vec<Option<Bundle>>);
