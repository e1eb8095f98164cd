//! Spheres and a numerically careful ray/sphere test.
//!
//! In RON: `Sphere(center: (-1.6, 1.0, 0.0), radius: 1.0, material: "red")`.
//!
//! The test follows Haines et al., "Precision Improvements for Ray/Sphere Intersection" (Ray
//! Tracing Gems, 2019): the discriminant is computed from the distance between the centre and the
//! ray's closest point rather than as `b² − c`, and the second root from `c / q`, so that spheres
//! far from the ray origin, tiny and huge spheres, and tangent rays keep their precision.

use glam::Vec3;
use obvhs::{Boundable, aabb::Aabb};

use super::Ray;

/// A sphere with a material index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre in world space.
    pub center: Vec3,
    /// Radius, positive.
    pub radius: f32,
    /// Index into the scene's material list.
    pub material: u32,
}

impl Sphere {
    /// The nearest distance `t` in `(ray.tmin, ray.tmax)` at which `ray` meets the sphere, or
    /// infinity. `ray.direction` must be a unit vector.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> f32 {
        let f = ray.origin - self.center;
        let b = -f.dot(ray.direction);
        let r2 = self.radius * self.radius;
        // Vector from the centre to the ray's closest approach.
        let closest = f + b * ray.direction;
        let discriminant = r2 - closest.length_squared();
        if discriminant < 0.0 {
            return f32::INFINITY;
        }
        let c = f.length_squared() - r2;
        let q = b + discriminant.sqrt().copysign(b);
        if q == 0.0 {
            // The ray starts on the sphere and is tangent to it.
            return f32::INFINITY;
        }
        let (t0, t1) = {
            let a = c / q;
            if a < q { (a, q) } else { (q, a) }
        };
        if t0 > ray.tmin && t0 < ray.tmax {
            t0
        } else if t1 > ray.tmin && t1 < ray.tmax {
            t1
        } else {
            f32::INFINITY
        }
    }

    /// The outward unit normal at a point near the surface.
    #[inline]
    pub fn normal_at(&self, point: Vec3) -> Vec3 {
        (point - self.center).normalize_or(Vec3::Z)
    }
}

impl Boundable for Sphere {
    fn aabb(&self) -> Aabb {
        let r = Vec3::splat(self.radius);
        Aabb::new((self.center - r).into(), (self.center + r).into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Sphere {
        Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
            material: 0,
        }
    }

    #[test]
    fn head_on_hit_distance() {
        let ray = Ray::new(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z, f32::INFINITY);
        assert!((unit().intersect(&ray) - 4.0).abs() < 1e-6);
    }

    #[test]
    fn from_inside_hits_far_side() {
        let ray = Ray::new(Vec3::ZERO, Vec3::X, f32::INFINITY);
        assert!((unit().intersect(&ray) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn far_sphere_keeps_precision() {
        let s = Sphere {
            center: Vec3::new(0.0, 0.0, -1e5),
            radius: 1.0,
            material: 0,
        };
        let ray = Ray::new(Vec3::ZERO, -Vec3::Z, f32::INFINITY);
        let t = s.intersect(&ray);
        assert!((t - (1e5 - 1.0)).abs() < 0.02, "{t}");
        // A ray passing 0.9 off-centre still hits.
        let off = Ray::new(Vec3::new(0.9, 0.0, 0.0), -Vec3::Z, f32::INFINITY);
        assert!(s.intersect(&off).is_finite());
    }

    #[test]
    fn miss_and_behind() {
        let miss = Ray::new(Vec3::new(0.0, 1.5, 5.0), -Vec3::Z, f32::INFINITY);
        assert!(unit().intersect(&miss).is_infinite());
        let behind = Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::Z, f32::INFINITY);
        assert!(unit().intersect(&behind).is_infinite());
    }
}
