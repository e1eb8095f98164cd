//! Spheres and a numerically careful ray/sphere test.
//!
//! In RON: `Sphere(center: (-1.6, 1.0, 0.0), radius: 1.0, material: "red")`.
//!
//! The test follows Haines et al., "Precision Improvements for Ray/Sphere Intersection" (Ray
//! Tracing Gems, 2019): the discriminant is computed from the distance between the center and the
//! ray's closest point rather than as `b² − c`, and the second root from `c / q`, so that spheres
//! far from the ray origin, tiny and huge spheres, and tangent rays keep their precision. It is
//! evaluated in f64 (the inputs are f32), which removes the remaining cancellation in
//! `c = |o − center|² − r²` for large spheres: a 1000-unit ground sphere gives hit points accurate
//! to an ulp of the point itself, so shadow rays need only a tiny offset.

use glam::Vec3;
use obvhs::{Boundable, aabb::Aabb};

use super::Ray;

/// A sphere with a material index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Center in world space.
    pub center: Vec3,
    /// Radius, positive.
    pub radius: f32,
    /// Index into the scene's material list.
    pub material: u32,
}

impl Sphere {
    /// The nearest distance `t` in `(ray.tmin, ray.tmax)` at which `ray` meets the sphere, or
    /// infinity. `ray.direction` must be a unit vector.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray) -> f32 {
        let d = ray.direction.as_dvec3();
        let f = ray.origin.as_dvec3() - self.center.as_dvec3();
        let r = f64::from(self.radius);
        let b = -f.dot(d);
        let r2 = r * r;
        let c = f.length_squared() - r2;
        if c > 0.0 && b < 0.0 {
            // Starting outside and moving away from the center: both roots are behind.
            return f32::INFINITY;
        }
        // Vector from the center to the ray's closest approach.
        let closest = f + b * d;
        let discriminant = r2 - closest.length_squared();
        if discriminant < 0.0 {
            return f32::INFINITY;
        }
        let q = b + discriminant.sqrt().copysign(b);
        if q == 0.0 {
            // The ray starts on the sphere and is tangent to it.
            return f32::INFINITY;
        }
        let (t0, t1) = {
            let a = c / q;
            if a < q { (a, q) } else { (q, a) }
        };
        let (tmin, tmax) = (f64::from(ray.tmin), f64::from(ray.tmax));
        let t = if t0 > tmin && t0 < tmax {
            t0
        } else if t1 > tmin && t1 < tmax {
            t1
        } else {
            return f32::INFINITY;
        };
        // Rounding to f32 must not take t outside the interval.
        let t32 = t as f32;
        if t32 > ray.tmin && t32 < ray.tmax {
            t32
        } else {
            f32::INFINITY
        }
    }

    /// [`Sphere::intersect`] of each of `rays`' lanes: the same operations lane by lane, with
    /// selects for the early returns, so each answer is the same to the bit and the lanes run
    /// as vector instructions. Where every lane starts outside moving away or passes the
    /// sphere by, the square roots and divisions are skipped: most rays tested against a
    /// sphere near them miss it.
    #[inline(always)]
    // The lane index runs over several arrays at once.
    #[allow(clippy::needless_range_loop)]
    pub fn intersect_lanes(&self, rays: &SphereRays) -> [f32; SPHERE_RAYS] {
        let center = self.center.as_dvec3();
        let r = f64::from(self.radius);
        let r2 = r * r;
        let (mut b, mut c) = ([0.0f64; SPHERE_RAYS], [0.0f64; SPHERE_RAYS]);
        let mut discriminant = [0.0f64; SPHERE_RAYS];
        let mut all_miss = true;
        for l in 0..SPHERE_RAYS {
            let (dx, dy, dz) = (
                rays.direction[0][l],
                rays.direction[1][l],
                rays.direction[2][l],
            );
            let fx = rays.origin[0][l] - center.x;
            let fy = rays.origin[1][l] - center.y;
            let fz = rays.origin[2][l] - center.z;
            b[l] = -((fx * dx + fy * dy) + fz * dz);
            c[l] = (fx * fx + fy * fy + fz * fz) - r2;
            let (cx, cy, cz) = (fx + b[l] * dx, fy + b[l] * dy, fz + b[l] * dz);
            discriminant[l] = r2 - (cx * cx + cy * cy + cz * cz);
            // As the scalar test's early returns, NaN included.
            let away = c[l] > 0.0 && b[l] < 0.0;
            let outside = discriminant[l] < 0.0;
            all_miss &= away || outside;
        }
        let mut out = [f32::INFINITY; SPHERE_RAYS];
        if all_miss {
            return out;
        }
        for l in 0..SPHERE_RAYS {
            let (b, c, discriminant) = (b[l], c[l], discriminant[l]);
            let q = b + discriminant.sqrt().copysign(b);
            let a = c / q;
            let (t0, t1) = if a < q { (a, q) } else { (q, a) };
            let (tmin, tmax) = (f64::from(rays.tmin[l]), f64::from(rays.tmax[l]));
            let t = if t0 > tmin && t0 < tmax {
                t0
            } else if t1 > tmin && t1 < tmax {
                t1
            } else {
                f64::INFINITY
            };
            let t32 = t as f32;
            let away = c > 0.0 && b < 0.0;
            let outside = discriminant < 0.0;
            let hit = !away && !outside && q != 0.0 && t32 > rays.tmin[l] && t32 < rays.tmax[l];
            out[l] = if hit { t32 } else { f32::INFINITY };
        }
        out
    }

    /// The surface point nearest to `near` (a hit point computed as `o + t·d`) and the outward
    /// unit normal there, computed in f64 so the point is accurate to an ulp of itself.
    #[inline(always)]
    pub fn surface_point(&self, near: Vec3) -> (Vec3, Vec3) {
        let c = self.center.as_dvec3();
        let n = (near.as_dvec3() - c)
            .try_normalize()
            .unwrap_or(glam::DVec3::Z);
        ((c + f64::from(self.radius) * n).as_vec3(), n.as_vec3())
    }
}

/// Points near spheres, [`SPHERE_LANES`] at once, for
/// [`crate::simd::Kernels::surface_points`]: lane `l` holds a hit point computed as `o + t·d`
/// and the center and radius of the sphere hit. The kernels compute in f64, as
/// [`Sphere::surface_point`] does.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceLanes {
    /// The sphere's center, per axis.
    pub center: [[f32; SPHERE_LANES]; 3],
    /// The point near its surface, per axis.
    pub near: [[f32; SPHERE_LANES]; 3],
    /// The sphere's radius.
    pub radius: [f32; SPHERE_LANES],
}

/// Each lane's [`Sphere::surface_point`]: the point on the sphere and the outward unit normal,
/// per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoints {
    /// The point on the sphere.
    pub point: [[f32; SPHERE_LANES]; 3],
    /// The outward unit normal there.
    pub normal: [[f32; SPHERE_LANES]; 3],
}

impl SurfacePoints {
    /// Lane `l`'s point and normal.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> (Vec3, Vec3) {
        let (p, n) = (&self.point, &self.normal);
        (
            Vec3::new(p[0][l], p[1][l], p[2][l]),
            Vec3::new(n[0][l], n[1][l], n[2][l]),
        )
    }
}

/// The portable [`crate::simd::Kernels::surface_points`]: [`Sphere::surface_point`] lane by
/// lane.
#[inline(always)]
// The lane index runs over several arrays at once.
#[allow(clippy::needless_range_loop)]
pub fn surface_points_portable(lanes: &SurfaceLanes) -> SurfacePoints {
    let mut out = SurfacePoints {
        point: [[0.0; SPHERE_LANES]; 3],
        normal: [[0.0; SPHERE_LANES]; 3],
    };
    for l in 0..SPHERE_LANES {
        let (c, p) = (&lanes.center, &lanes.near);
        let sphere = Sphere {
            center: Vec3::new(c[0][l], c[1][l], c[2][l]),
            radius: lanes.radius[l],
            material: 0,
        };
        let (point, normal) = sphere.surface_point(Vec3::new(p[0][l], p[1][l], p[2][l]));
        for axis in 0..3 {
            out.point[axis][l] = point[axis];
            out.normal[axis][l] = normal[axis];
        }
    }
    out
}

/// How many points [`SurfaceLanes`] holds: four f64 lanes fill an AVX2 register.
pub const SPHERE_LANES: usize = 4;

/// How many rays [`Sphere::intersect_lanes`] tests at once: eight f64 lanes (two AVX2
/// registers), which with the early return for a sphere all of them miss measured faster than
/// four (docs/performance.md).
pub const SPHERE_RAYS: usize = 8;

/// Up to [`SPHERE_RAYS`] rays in f64 lanes, converted once for tests against many spheres.
/// Lanes past the rays given repeat the first ray; their answers mean nothing.
#[derive(Clone, Copy, Debug)]
pub struct SphereRays {
    origin: [[f64; SPHERE_RAYS]; 3],
    direction: [[f64; SPHERE_RAYS]; 3],
    tmin: [f32; SPHERE_RAYS],
    /// Each lane's interval end, which a closest-hit search lowers as it finds hits.
    pub tmax: [f32; SPHERE_RAYS],
}

impl SphereRays {
    /// The lanes of `rays` (one to [`SPHERE_RAYS`] of them).
    #[inline(always)]
    pub fn new(rays: &[Ray]) -> Self {
        let mut lanes = Self {
            origin: [[0.0; SPHERE_RAYS]; 3],
            direction: [[0.0; SPHERE_RAYS]; 3],
            tmin: [0.0; SPHERE_RAYS],
            tmax: [0.0; SPHERE_RAYS],
        };
        for l in 0..SPHERE_RAYS {
            let ray = &rays[if l < rays.len() { l } else { 0 }];
            for axis in 0..3 {
                lanes.origin[axis][l] = f64::from(ray.origin[axis]);
                lanes.direction[axis][l] = f64::from(ray.direction[axis]);
            }
            lanes.tmin[l] = ray.tmin;
            lanes.tmax[l] = ray.tmax;
        }
        lanes
    }
}

impl From<&Sphere> for Sphere {
    fn from(s: &Sphere) -> Self {
        *s
    }
}

impl Boundable for Sphere {
    /// The bounds, padded like triangles' (see [`super::Triangle`]).
    fn aabb(&self) -> Aabb {
        let extent = self.center.abs().max_element() + self.radius;
        let r =
            Vec3::splat(self.radius + extent * super::triangle::BOUNDS_PADDING + f32::MIN_POSITIVE);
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
        // A ray passing 0.9 off-center still hits.
        let off = Ray::new(Vec3::new(0.9, 0.0, 0.0), -Vec3::Z, f32::INFINITY);
        assert!(s.intersect(&off).is_finite());
    }

    #[test]
    fn tangent_and_near_tangent_rays_are_consistent() {
        // Rays along −z passing at distance h from the center of spheres of several sizes: a
        // hit exactly when h < r (up to rounding at h = r), never NaN, and the hit depth
        // matches sqrt(r² − h²).
        for &r in &[1e-4f32, 1.0, 1e3, 1e6] {
            for &k in &[0.0f32, 0.5, 0.999, 0.999_999, 1.0, 1.000_001, 1.001] {
                let h = k * r;
                let ray = Ray::new(Vec3::new(h, 0.0, 4.0 * r), -Vec3::Z, f32::INFINITY);
                let s = Sphere {
                    center: Vec3::ZERO,
                    radius: r,
                    material: 0,
                };
                let t = s.intersect(&ray);
                assert!(!t.is_nan(), "r {r}, k {k}");
                if k < 0.9999 {
                    let expected = 4.0 * r - (r * r - h * h).sqrt();
                    assert!(
                        (t - expected).abs() <= 1e-5 * r,
                        "r {r}, k {k}: {t} vs {expected}"
                    );
                } else if k > 1.000_000_5 {
                    assert!(t.is_infinite(), "r {r}, k {k}: {t}");
                }
            }
        }
    }

    #[test]
    fn lanes_answer_what_each_ray_answers_alone() {
        // Spheres tiny to huge, near and far; rays from outside, inside, on the surface,
        // tangent, away, and with intervals that end before, at and after the hits.
        let mut random = super::super::test_random(0x9e37_79b9);
        let mut rays = Vec::new();
        let mut spheres = Vec::new();
        for &scale in &[1e-4f32, 1.0, 1e3, 1e5] {
            let sphere = Sphere {
                center: Vec3::new(random(), random(), random()) * scale * 3.0,
                radius: scale * (0.5 + random().abs()),
                material: 0,
            };
            spheres.push(sphere);
            for k in 0..200 {
                let origin = match k % 4 {
                    0 => sphere.center + Vec3::new(random(), random(), random()) * scale * 6.0,
                    1 => {
                        sphere.center
                            + Vec3::new(random(), random(), random()) * sphere.radius * 0.5
                    }
                    2 => {
                        sphere
                            .surface_point(sphere.center + Vec3::new(random(), 1.0, random()))
                            .0
                    }
                    _ => Vec3::new(random(), random(), random()) * scale * 1e3,
                };
                let target =
                    sphere.center + Vec3::new(random(), random(), random()) * sphere.radius * 1.01;
                let direction = (target - origin).try_normalize().unwrap_or(Vec3::X);
                let tmax = match k % 3 {
                    0 => f32::INFINITY,
                    1 => (target - origin).length(),
                    _ => random().abs() * scale * 4.0,
                };
                let mut ray = Ray::new(origin, direction, tmax);
                ray.tmin = if k % 5 == 0 { tmax * 0.25 } else { 0.0 };
                rays.push(ray);
            }
        }
        let (mut hits, mut misses, mut missed_groups) = (0, 0, 0);
        for sphere in &spheres {
            // Whole groups that miss (which skip the roots) and groups with hits, both.
            let mut groups: Vec<&[Ray]> = rays.chunks(SPHERE_RAYS).collect();
            let far: Vec<Ray> = rays
                .iter()
                .map(|r| Ray::new(r.origin, -r.direction, r.tmax))
                .filter(|r| sphere.intersect(r).is_infinite())
                .collect();
            groups.extend(far.chunks(SPHERE_RAYS));
            for group in groups {
                let lanes = SphereRays::new(group);
                let got = sphere.intersect_lanes(&lanes);
                missed_groups += usize::from(got.iter().all(|t| t.is_infinite()));
                for (ray, t) in group.iter().zip(got) {
                    let want = sphere.intersect(ray);
                    assert_eq!(t.to_bits(), want.to_bits(), "{ray:?} {sphere:?}");
                    if want.is_finite() {
                        hits += 1;
                    } else {
                        misses += 1;
                    }
                }
            }
        }
        assert!(hits > 300 && misses > 300, "{hits} hits, {misses} misses");
        assert!(missed_groups > 20, "{missed_groups} groups missed whole");
    }

    #[test]
    fn miss_and_behind() {
        let miss = Ray::new(Vec3::new(0.0, 1.5, 5.0), -Vec3::Z, f32::INFINITY);
        assert!(unit().intersect(&miss).is_infinite());
        let behind = Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::Z, f32::INFINITY);
        assert!(unit().intersect(&behind).is_infinite());
    }

    /// Every level's `surface_points` of `lanes`.
    struct Project<'a>(&'a SurfaceLanes);

    impl crate::simd::SimdWork for Project<'_> {
        type Output = SurfacePoints;
        #[inline(always)]
        fn run<K: crate::simd::Kernels>(self, kernels: K) -> SurfacePoints {
            kernels.surface_points(self.0)
        }
    }

    #[test]
    fn surface_points_in_lanes_are_each_sphere_s_surface_point_at_every_level() {
        // Points near tiny, unit and huge spheres far from the origin, points at a center (no
        // direction: the +z fallback) and points just off the surface.
        let mut random = super::super::test_random(0x5eed_1234);
        let mut cases = Vec::new();
        for i in 0..400 {
            let radius = [1e-4, 0.7, 1.0, 1000.0, 3.5e4][i % 5];
            let center = Vec3::new(random(), random(), random()) * [1.0, 10.0, 1e4][i % 3];
            let sphere = Sphere {
                center,
                radius,
                material: 0,
            };
            let direction = Vec3::new(random(), random(), random()).normalize_or(Vec3::Y);
            let near = if i % 13 == 0 {
                center
            } else {
                center + direction * radius * (1.0 + 1e-5 * random())
            };
            cases.push((near, sphere));
        }
        for group in cases.chunks(SPHERE_LANES) {
            let mut lanes = SurfaceLanes {
                center: [[0.0; SPHERE_LANES]; 3],
                near: [[0.0; SPHERE_LANES]; 3],
                radius: [0.0; SPHERE_LANES],
            };
            for (l, (near, sphere)) in group.iter().enumerate() {
                for axis in 0..3 {
                    lanes.center[axis][l] = sphere.center[axis];
                    lanes.near[axis][l] = near[axis];
                }
                lanes.radius[l] = sphere.radius;
            }
            for simd in crate::simd::Simd::supported() {
                let points = simd.dispatch(Project(&lanes));
                for (l, (near, sphere)) in group.iter().enumerate() {
                    let (point, normal) = points.lane(l);
                    let (want_point, want_normal) = sphere.surface_point(*near);
                    let bits = |v: Vec3| v.to_array().map(f32::to_bits);
                    assert_eq!(
                        (bits(point), bits(normal)),
                        (bits(want_point), bits(want_normal)),
                        "{:?}, lane {l} of {near:?} on {sphere:?}",
                        simd.level()
                    );
                }
            }
        }
        assert_eq!(
            unit().surface_point(Vec3::ZERO),
            (Vec3::Z, Vec3::Z),
            "a point at the center takes the +z normal"
        );
    }
}
