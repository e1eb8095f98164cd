//! Triangles and the watertight ray/triangle test of Woop, Benthin and Wald ("Watertight
//! Ray/Triangle Intersection", JCGT 2013).
//!
//! The ray is sheared so that it runs along +z through the origin; the triangle's 2D edge
//! functions are then evaluated exactly the same way for both triangles that share an edge, so a
//! ray through an edge or vertex of a closed mesh always hits one of them. Edge functions that
//! come out exactly zero are recomputed in f64, as the paper recommends.

use glam::{Vec3, Vec3A, Vec3Swizzles};
use obvhs::{Boundable, aabb::Aabb};

use super::Ray;

/// Per-ray constants of the watertight test: the dominant axis `kz`, the two others, and the
/// shear that maps the ray direction onto +z, as the three rows of the matrix that takes a vertex
/// (relative to the ray origin) to its sheared coordinates. Each row holds one coefficient 1 (or
/// `sz`), one `−sx` or `−sy` and a zero, so its dot product is exactly the paper's
/// `a[kx] − sx·a[kz]`, `a[ky] − sy·a[kz]` and `sz·a[kz]`, without indexing by axis per vertex.
#[derive(Clone, Copy, Debug)]
pub struct RayShear {
    pub(super) row_x: Vec3,
    pub(super) row_y: Vec3,
    pub(super) row_z: Vec3,
}

impl RayShear {
    /// The shear for a ray with the given (nonzero) direction.
    #[inline(always)]
    pub fn new(direction: Vec3) -> Self {
        let ShearAxes {
            kx,
            ky,
            kz,
            sx,
            sy,
            sz,
        } = ShearAxes::new(direction);
        // Two stores by index a row: glam's `select` over masks built per axis is a branch or
        // blend per component, and every ray that meets a triangle's box pays for the shear.
        let (mut row_x, mut row_y, mut row_z) = ([0.0f32; 3], [0.0f32; 3], [0.0f32; 3]);
        (row_x[kx], row_x[kz]) = (1.0, -sx);
        (row_y[ky], row_y[kz]) = (1.0, -sy);
        row_z[kz] = sz;
        Self {
            row_x: Vec3::from_array(row_x),
            row_y: Vec3::from_array(row_y),
            row_z: Vec3::from_array(row_z),
        }
    }
}

/// What a ray's [`RayShear`] is made of: its rows are zero but for `row_x[kx] = 1`,
/// `row_x[kz] = −sx`, `row_y[ky] = 1`, `row_y[kz] = −sy` and `row_z[kz] = sz`. Code that lays
/// the rows out elsewhere (in a packet's lanes) stores these directly, so that it never loads
/// an array just written one component at a time.
#[derive(Clone, Copy, Debug)]
pub(super) struct ShearAxes {
    /// The axes the triangle's vertices are sheared along, and the ray's dominant axis.
    pub kx: usize,
    /// See `kx`.
    pub ky: usize,
    /// See `kx`.
    pub kz: usize,
    /// The shear factors along `kx` and `ky`, and the scale along `kz`.
    pub sx: f32,
    /// See `sx`.
    pub sy: f32,
    /// See `sx`.
    pub sz: f32,
}

impl ShearAxes {
    /// The axes and factors for a ray with the given (nonzero) direction.
    #[inline(always)]
    pub fn new(direction: Vec3) -> Self {
        let d = direction;
        let abs = d.abs();
        let kz = if abs.x > abs.y {
            if abs.x > abs.z { 0 } else { 2 }
        } else if abs.y > abs.z {
            1
        } else {
            2
        };
        // kx = (kz + 1) mod 3 and ky = (kx + 1) mod 3, swapped when the ray runs along −kz
        // (which keeps the winding); the components along them read without indexing.
        let (mut kx, mut ky, mut dx, mut dy, dz) = match kz {
            0 => (1, 2, d.y, d.z, d.x),
            1 => (2, 0, d.z, d.x, d.y),
            _ => (0, 1, d.x, d.y, d.z),
        };
        if dz < 0.0 {
            (kx, ky, dx, dy) = (ky, kx, dy, dx);
        }
        let (sx, sy, sz) = (dx / dz, dy / dz, 1.0 / dz);
        Self {
            kx,
            ky,
            kz,
            sx,
            sy,
            sz,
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

/// A triangle's vertex coordinates stored by axis (`x` holds the three vertices' x), the layout
/// the watertight test computes on: each of its steps then handles the three vertices (or the
/// three edge functions) at once in one SIMD register.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackedTriangle {
    pub(super) x: Vec3A,
    pub(super) y: Vec3A,
    pub(super) z: Vec3A,
}

impl From<&Triangle> for PackedTriangle {
    fn from(t: &Triangle) -> Self {
        let [a, b, c] = t.vertices;
        Self {
            x: Vec3A::new(a.x, b.x, c.x),
            y: Vec3A::new(a.y, b.y, c.y),
            z: Vec3A::new(a.z, b.z, c.z),
        }
    }
}

impl From<&PackedTriangle> for Triangle {
    #[inline(always)]
    fn from(t: &PackedTriangle) -> Self {
        let (x, y, z) = (t.x, t.y, t.z);
        Self {
            vertices: [
                Vec3::new(x.x, y.x, z.x),
                Vec3::new(x.y, y.y, z.y),
                Vec3::new(x.z, y.z, z.z),
            ],
        }
    }
}

impl PackedTriangle {
    /// The watertight test of [`Triangle::intersect`]. Every lane computes what the scalar
    /// formulation computes, in the same order and without fused operations, so the edge
    /// functions are bit for bit those of the paper and a shared edge is judged identically by
    /// both of its triangles.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, shear: &RayShear) -> Option<TriangleHit> {
        let o = ray.origin;
        // Vertices relative to the ray origin: lanes (a, b, c).
        let (px, py, pz) = (
            self.x - Vec3A::splat(o.x),
            self.y - Vec3A::splat(o.y),
            self.z - Vec3A::splat(o.z),
        );
        let sheared = |row: Vec3| row.x * px + row.y * py + row.z * pz;
        let (xs, ys) = (sheared(shear.row_x), sheared(shear.row_y));
        // Edge functions (u, v, w) = (cx·by − cy·bx, ax·cy − ay·cx, bx·ay − by·ax).
        let mut uvw = xs.zxy() * ys.yzx() - ys.zxy() * xs.yzx();
        if uvw.cmpeq(Vec3A::ZERO).any() {
            let (x, y) = (xs.as_dvec3(), ys.as_dvec3());
            uvw = (x.zxy() * y.yzx() - y.zxy() * x.yzx()).as_vec3a();
        }
        if uvw.cmplt(Vec3A::ZERO).any() && uvw.cmpgt(Vec3A::ZERO).any() {
            return None;
        }
        let det = uvw.x + uvw.y + uvw.z;
        if det == 0.0 {
            return None;
        }
        let zs = sheared(shear.row_z);
        let t_scaled = uvw.x * zs.x + uvw.y * zs.y + uvw.z * zs.z;
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        if !(t > ray.tmin && t < ray.tmax) {
            return None;
        }
        Some(TriangleHit {
            t,
            b1: uvw.y * inv_det,
            b2: uvw.z * inv_det,
        })
    }
}

impl Triangle {
    /// The hit of `ray` (with its precomputed `shear`) in `(tmin, tmax)`, if any. Both sides of
    /// the triangle are hit. (The BVH tests the same thing on [`PackedTriangle`]s.)
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, shear: &RayShear) -> Option<TriangleHit> {
        PackedTriangle::from(self).intersect(ray, shear)
    }

    /// The unnormalized geometric normal `(v1 − v0) × (v2 − v0)`, computed in f64 so that thin
    /// triangles keep a reliable direction.
    #[inline(always)]
    pub fn normal(&self) -> Vec3 {
        let [a, b, c] = self.vertices.map(|p| p.as_dvec3());
        (b - a).cross(c - a).as_vec3()
    }

    /// The largest absolute coordinate of its vertices, which bounds the error of a point
    /// computed from them.
    #[inline(always)]
    pub fn magnitude(&self) -> f32 {
        let [a, b, c] = self.vertices;
        a.abs().max(b.abs()).max(c.abs()).max_element()
    }

    /// Twice the triangle's area, computed in f64; `None` when the triangle has no usable area:
    /// its f64 normal is zero or not finite, or rounds to zero in f32 (then
    /// [`Triangle::normal`] could not be normalized).
    pub fn double_area(&self) -> Option<f64> {
        let [a, b, c] = self.vertices.map(|p| p.as_dvec3());
        let n = (b - a).cross(c - a);
        let area = n.length();
        (area > 0.0 && area.is_finite() && n.as_vec3() != Vec3::ZERO).then_some(area)
    }

    /// The point with barycentric weights `(1 − b1 − b2, b1, b2)`.
    #[inline(always)]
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

impl Boundable for PackedTriangle {
    /// The bounds of [`Triangle`]'s, to the bit.
    fn aabb(&self) -> Aabb {
        Triangle::from(self).aabb()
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

    #[test]
    fn packing_keeps_every_vertex() {
        let t = Triangle {
            vertices: [
                Vec3::new(1.0, -2.0, 3.5),
                Vec3::new(-0.0, 7.25, f32::MIN_POSITIVE),
                Vec3::new(1e30, -1e-30, 0.1),
            ],
        };
        let back = Triangle::from(&PackedTriangle::from(&t));
        for (a, b) in back.vertices.iter().zip(&t.vertices) {
            assert_eq!(
                a.to_array().map(f32::to_bits),
                b.to_array().map(f32::to_bits)
            );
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

    /// The paper's scalar formulation, indexing vertices by axis, as the oracle for the packed
    /// three-lane test.
    fn scalar_edge_functions(t: &Triangle, ray: &Ray) -> ([f32; 3], [f32; 3]) {
        let d = ray.direction;
        let abs = d.abs();
        let kz = if abs.x > abs.y {
            if abs.x > abs.z { 0 } else { 2 }
        } else if abs.y > abs.z {
            1
        } else {
            2
        };
        let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let (sx, sy, sz) = (d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]);
        let p = t.vertices.map(|v| v - ray.origin);
        let x = p.map(|a| a[kx] - sx * a[kz]);
        let y = p.map(|a| a[ky] - sy * a[kz]);
        let z = p.map(|a| sz * a[kz]);
        let u = x[2] * y[1] - y[2] * x[1];
        let v = x[0] * y[2] - y[0] * x[2];
        let w = x[1] * y[0] - y[1] * x[0];
        ([u, v, w], z)
    }

    #[test]
    fn packed_test_is_bit_identical_to_the_scalar_formulation() {
        let mut random = super::super::test_random(0x9e37_79b9);
        let mut hits = 0;
        for _ in 0..20_000 {
            let t = Triangle {
                vertices: [0; 3].map(|_| Vec3::new(random(), random(), random())),
            };
            let origin = Vec3::new(random(), random(), random()) * 4.0;
            let direction = (Vec3::new(random(), random(), random()) * 0.5 - origin).normalize();
            let ray = Ray::new(origin, direction, f32::INFINITY);
            let ([u, v, w], z) = scalar_edge_functions(&t, &ray);
            let inside = !((u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0));
            let det = u + v + w;
            let expected = (inside && det != 0.0 && ![u, v, w].contains(&0.0))
                .then(|| {
                    let inv = 1.0 / det;
                    let t = (u * z[0] + v * z[1] + w * z[2]) * inv;
                    (t > 0.0).then_some(TriangleHit {
                        t,
                        b1: v * inv,
                        b2: w * inv,
                    })
                })
                .flatten();
            if [u, v, w].contains(&0.0) {
                continue; // the f64 fallback, covered by the watertightness tests
            }
            let got = PackedTriangle::from(&t).intersect(&ray, &ray.shear());
            assert_eq!(got, expected, "{t:?} {ray:?}");
            hits += got.is_some() as u32;
        }
        assert!(hits > 1000, "{hits} hits");
    }
}
