//! From a camera ray to a colour: the closest hit, the surface frame at it (flat, smooth or
//! Gouraud normals, facing the viewer), and the shader, with shadow rays for visibility.

use glam::Vec3;

use super::Camera;
use crate::geometry::{
    Bundle, Geometry, Hit, HitKind, Ray, Shading, offset_ray_origin, shadow_terminator_origin,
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
        counts.camera += 1;
        let Some(hit) = self.geometry.closest_hit_among(ray, bundle) else {
            return (self.scene.background, 0);
        };
        (self.shade_hit(ray, hit, counts), self.object(hit))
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

    /// The colour of a hit: the surface frame there and the shader, with shadow rays.
    #[inline]
    fn shade_hit(&self, ray: &Ray, hit: Hit, counts: &mut RayCounts) -> Vec3 {
        let scene = self.scene;
        let view = -ray.direction;
        let shadows = scene.shadows;
        let geometry = self.geometry;
        // A shadow test from `origin` (offset along the geometric normal `ng` to the side of the
        // light); `ng` faces the viewer; `magnitude` bounds the coordinates the hit came from.
        let mut visible =
            |origin: Vec3, ng: Vec3, magnitude: f32, direction: Vec3, distance: f32| -> f32 {
                if !shadows {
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
                if geometry.occluded(&shadow_ray) {
                    0.0
                } else {
                    1.0
                }
            };
        match hit.kind {
            HitKind::Sphere(index) => {
                let sphere = geometry.sphere(index);
                // Re-projected onto the surface: more accurate than o + t·d.
                let (point, mut n) = sphere.surface_point(ray.at(hit.t));
                if n.dot(view) < 0.0 {
                    n = -n;
                }
                let material = &scene.materials[sphere.material as usize];
                // The f64 re-projection leaves an error of about an ulp of the point itself.
                let magnitude = 0.0;
                shade(
                    point,
                    n,
                    view,
                    material,
                    scene.ambient,
                    &scene.lights,
                    |_, l, d| visible(point, n, magnitude, l, d),
                )
            }
            HitKind::Triangle { index, b1, b2 } => {
                let (triangle, info) = geometry.triangle(index);
                let mesh = &geometry.meshes[info.mesh as usize];
                let material = &scene.materials[mesh.material as usize];
                let point = triangle.point(b1, b2);
                let mut ng = triangle.normal().normalize();
                let sign = if ng.dot(view) < 0.0 { -1.0 } else { 1.0 };
                ng *= sign;
                let weights = [1.0 - b1 - b2, b1, b2];
                let [v0, v1, v2] = triangle.vertices;
                let magnitude = v0.abs().max(v1.abs()).max(v2.abs()).max_element();
                let shading = mesh.effective_shading();
                if shading == Shading::Flat {
                    return shade(
                        point,
                        ng,
                        view,
                        material,
                        scene.ambient,
                        &scene.lights,
                        |_, l, d| visible(point, ng, magnitude, l, d),
                    );
                }
                let normals = mesh.face_normals(info.face as usize).map(|n| sign * n);
                let origin = if self.terminator_fix {
                    shadow_terminator_origin(point, triangle.vertices, normals, weights)
                } else {
                    point
                };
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
                        |_, l, d| visible(origin, ng, magnitude, l, d),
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
                    |_, l, d| visible(origin, ng, magnitude, l, d),
                )
            }
        }
    }
}
