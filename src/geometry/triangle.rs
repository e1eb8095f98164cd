//! Triangles and the watertight ray/triangle test of Woop, Benthin and Wald ("Watertight
//! Ray/Triangle Intersection", JCGT 2013).
//!
//! The ray is sheared so that it runs along +z through the origin; the triangle's 2D edge
//! functions are then evaluated exactly the same way for both triangles that share an edge, so a
//! ray through an edge or vertex of a closed mesh always hits one of them. Edge functions that
//! come out exactly zero are recomputed in f64, as the paper recommends.

use glam::Vec3;
use obvhs::{Boundable, aabb::Aabb};

use super::Ray;

/// Per-ray constants of the watertight test: the dominant axis `kz`, the two others, and the
/// shear that maps the ray direction onto +z, as the three rows of the matrix that takes a vertex
/// (relative to the ray origin) to its sheared coordinates. Each row holds one coefficient 1 (or
/// `sz`), one `−sx` or `−sy` and a zero, so its dot product is exactly the paper's
/// `a[kx] − sx·a[kz]`, `a[ky] − sy·a[kz]` and `sz·a[kz]`, without indexing by axis per vertex.
#[derive(Clone, Copy, Debug)]
pub struct RayShear {
    row_x: Vec3,
    row_y: Vec3,
    row_z: Vec3,
}

impl RayShear {
    /// The shear for a ray with the given (nonzero) direction.
    #[inline]
    pub fn new(direction: Vec3) -> Self {
        let abs = direction.abs();
        let kz = if abs.x > abs.y {
            if abs.x > abs.z { 0 } else { 2 }
        } else if abs.y > abs.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if direction[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let (sx, sy, sz) = (
            direction[kx] / direction[kz],
            direction[ky] / direction[kz],
            1.0 / direction[kz],
        );
        let mut row_x = Vec3::ZERO;
        row_x[kx] = 1.0;
        row_x[kz] = -sx;
        let mut row_y = Vec3::ZERO;
        row_y[ky] = 1.0;
        row_y[kz] = -sy;
        let mut row_z = Vec3::ZERO;
        row_z[kz] = sz;
        Self {
            row_x,
            row_y,
            row_z,
        }
    }
}

/// A triangle given by its three vertices in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// The vertices, counter-clockwise seen from the front.
    pub vertices: [Vec3; 3],
}

/// Where a ray meets a triangle: its distance and the barycentric weights of vertices 1 and 2
/// (vertex 0 has `1 − b1 − b2`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    /// Distance along the ray.
    pub t: f32,
    /// Weight of vertex 1.
    pub b1: f32,
    /// Weight of vertex 2.
    pub b2: f32,
}

impl Triangle {
    /// The hit of `ray` (with its precomputed `shear`) in `(tmin, tmax)`, if any. Both sides of
    /// the triangle are hit.
    #[inline]
    pub fn intersect(&self, ray: &Ray, shear: &RayShear) -> Option<TriangleHit> {
        let a = self.vertices[0] - ray.origin;
        let b = self.vertices[1] - ray.origin;
        let c = self.vertices[2] - ray.origin;
        let (ax, ay) = (shear.row_x.dot(a), shear.row_y.dot(a));
        let (bx, by) = (shear.row_x.dot(b), shear.row_y.dot(b));
        let (cx, cy) = (shear.row_x.dot(c), shear.row_y.dot(c));
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v == 0.0 || w == 0.0 {
            let (ax, ay, bx, by, cx, cy) = (
                f64::from(ax),
                f64::from(ay),
                f64::from(bx),
                f64::from(by),
                f64::from(cx),
                f64::from(cy),
            );
            u = (cx * by - cy * bx) as f32;
            v = (ax * cy - ay * cx) as f32;
            w = (bx * ay - by * ax) as f32;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let (az, bz, cz) = (shear.row_z.dot(a), shear.row_z.dot(b), shear.row_z.dot(c));
        let t_scaled = u * az + v * bz + w * cz;
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        if !(t > ray.tmin && t < ray.tmax) {
            return None;
        }
        Some(TriangleHit {
            t,
            b1: v * inv_det,
            b2: w * inv_det,
        })
    }

    /// The unnormalised geometric normal `(v1 − v0) × (v2 − v0)`, computed in f64 so that thin
    /// triangles keep a reliable direction.
    #[inline]
    pub fn normal(&self) -> Vec3 {
        let [a, b, c] = self.vertices.map(|p| p.as_dvec3());
        (b - a).cross(c - a).as_vec3()
    }

    /// Whether the triangle has no usable area: its f64 normal is zero or not finite, or rounds
    /// to zero in f32 (then [`Triangle::normal`] could not be normalised).
    pub fn is_degenerate(&self) -> bool {
        let [a, b, c] = self.vertices.map(|p| p.as_dvec3());
        let n = (b - a).cross(c - a);
        let area = n.length();
        !(area > 0.0 && area.is_finite()) || n.as_vec3() == Vec3::ZERO
    }

    /// The point with barycentric weights `(1 − b1 − b2, b1, b2)`.
    #[inline]
    pub fn point(&self, b1: f32, b2: f32) -> Vec3 {
        let [a, b, c] = self.vertices;
        a * (1.0 - b1 - b2) + b * b1 + c * b2
    }
}

impl Boundable for Triangle {
    /// The bounds, padded by 2⁻¹⁸ of the largest coordinate (32 ulps). The BVH's slab test
    /// rounds too, and without the padding a ray through an edge shared by two axis-aligned
    /// triangles (whose boxes are flat) can miss both boxes: a leak in a closed mesh.
    fn aabb(&self) -> Aabb {
        let [a, b, c] = self.vertices;
        let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
        let pad =
            Vec3::splat(lo.abs().max(hi.abs()).max_element() * BOUNDS_PADDING + f32::MIN_POSITIVE);
        Aabb::new((lo - pad).into(), (hi + pad).into())
    }
}

/// Relative padding of primitive bounds: 2⁻¹⁸, 32 ulps.
pub(crate) const BOUNDS_PADDING: f32 = 1.0 / 262_144.0;

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> Triangle {
        Triangle {
            vertices: [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
        }
    }

    fn hit(origin: Vec3, direction: Vec3) -> Option<TriangleHit> {
        let ray = Ray::new(origin, direction.normalize(), f32::INFINITY);
        tri().intersect(&ray, &ray.shear())
    }

    #[test]
    fn barycentrics_of_a_known_point() {
        let h = hit(Vec3::new(0.25, 0.5, 2.0), -Vec3::Z).unwrap();
        assert!((h.t - 2.0).abs() < 1e-6);
        assert!(
            (h.b1 - 0.25).abs() < 1e-6 && (h.b2 - 0.5).abs() < 1e-6,
            "{h:?}"
        );
        let back = hit(Vec3::new(0.25, 0.5, -2.0), Vec3::Z).unwrap();
        assert!((back.b1 - 0.25).abs() < 1e-6 && (back.b2 - 0.5).abs() < 1e-6);
    }

    #[test]
    fn misses_outside() {
        assert!(hit(Vec3::new(0.75, 0.75, 2.0), -Vec3::Z).is_none());
        assert!(hit(Vec3::new(-0.1, 0.5, 2.0), -Vec3::Z).is_none());
    }

    #[test]
    fn shared_edge_is_hit_by_one_side_or_both() {
        // Second triangle shares the edge (1,0)-(0,1).
        let other = Triangle {
            vertices: [
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
        };
        for i in 0..=64 {
            let s = i as f32 / 64.0;
            let direction = Vec3::new(0.1, -0.2, -1.0).normalize();
            let on_edge = Vec3::new(s, 1.0 - s, 0.0);
            let origin = on_edge - direction * (3.0 / direction.z.abs());
            let ray = Ray::new(origin, direction, f32::INFINITY);
            let shear = ray.shear();
            let a = tri().intersect(&ray, &shear).is_some();
            let b = other.intersect(&ray, &shear).is_some();
            assert!(a || b, "ray {i} leaked through the shared edge");
        }
    }
}
