//! Triangle meshes in world space, with the normals the shader uses.
//!
//! In RON:
//!
//! ```ron
//! Mesh(path: "meshes/bunny.ply", material: "red", shading: Smooth,
//!      transform: [Scale((2.0, 2.0, 2.0)), Rotate(axis: (0.0, 1.0, 0.0), degrees: 30.0)])
//! ```
//!
//! `shading` is `Flat` (face normal), `Smooth` (Phong shading: interpolated vertex normals) or
//! `Gouraud` (the shader evaluated at the vertices, colors interpolated). When the file has no
//! vertex normals, [`Mesh::compute_vertex_normals`] makes angle-weighted ones.

use glam::{DVec3, Vec3};

/// How a mesh's surface normal, and so its shading, varies across each triangle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
pub enum Shading {
    /// One normal per face.
    #[default]
    Flat,
    /// Phong shading: vertex normals interpolated, the shader evaluated per hit.
    Smooth,
    /// Gouraud shading: the shader evaluated at the vertices and the colors interpolated.
    Gouraud,
}

/// A triangle mesh in world space.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, one per position; may be empty for flat meshes.
    pub normals: Vec<Vec3>,
    /// Vertex indices of each triangle.
    pub faces: Vec<[u32; 3]>,
    /// Texture coordinates, one per position; may be empty when no material needs them.
    pub uvs: Vec<glam::Vec2>,
    /// Index into the scene's material list.
    pub material: u32,
    /// How it is shaded (`Smooth` and `Gouraud` meshes have normals).
    pub shading: Shading,
}

/// Which mesh face a BVH triangle came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TriangleInfo {
    /// Index of the mesh in the scene.
    pub mesh: u32,
    /// Index of the face within the mesh.
    pub face: u32,
}

/// What cleaning a mesh found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MeshStats {
    /// Triangles with zero area (collinear or repeated vertices), left out of the BVH.
    pub degenerate_triangles: usize,
}

impl Mesh {
    /// The three vertex positions of a face.
    #[inline(always)]
    pub fn face_positions(&self, face: usize) -> [Vec3; 3] {
        self.faces[face].map(|i| self.positions[i as usize])
    }

    /// The three texture coordinates of a face (only for meshes with them).
    #[inline(always)]
    pub fn face_uvs(&self, face: usize) -> [glam::Vec2; 3] {
        self.faces[face].map(|i| self.uvs[i as usize])
    }

    /// The three vertex normals of a face (only for meshes with normals).
    #[inline(always)]
    pub fn face_normals(&self, face: usize) -> [Vec3; 3] {
        self.faces[face].map(|i| self.normals[i as usize])
    }

    /// Replaces the vertex normals with angle-weighted averages of the adjacent face normals
    /// (Thürmer and Wüthrich), computed in f64. Vertices touched only by degenerate faces get
    /// +z so that no normal is ever NaN.
    pub fn compute_vertex_normals(&mut self) {
        let mut sums = vec![DVec3::ZERO; self.positions.len()];
        for face in &self.faces {
            let p = face.map(|i| self.positions[i as usize].as_dvec3());
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            let Some(n) = n.try_normalize() else { continue };
            for k in 0..3 {
                let e1 = p[(k + 1) % 3] - p[k];
                let e2 = p[(k + 2) % 3] - p[k];
                let (Some(e1), Some(e2)) = (e1.try_normalize(), e2.try_normalize()) else {
                    continue;
                };
                let angle = libm::acos(e1.dot(e2).clamp(-1.0, 1.0));
                sums[face[k] as usize] += angle * n;
            }
        }
        self.normals = sums
            .into_iter()
            .map(|n| n.try_normalize().unwrap_or(DVec3::Z).as_vec3())
            .collect();
    }

    /// Replaces zero-length or non-finite vertex normals by computed ones and normalizes the
    /// rest; returns how many were replaced.
    pub fn repair_normals(&mut self) -> usize {
        if self.normals.is_empty() {
            return 0;
        }
        let bad: Vec<usize> = (0..self.normals.len())
            .filter(|&i| {
                let n = self.normals[i];
                !n.is_finite() || n.length_squared() < 1e-30
            })
            .collect();
        if !bad.is_empty() {
            let given = std::mem::take(&mut self.normals);
            self.compute_vertex_normals();
            let computed = std::mem::replace(&mut self.normals, given);
            for &i in &bad {
                self.normals[i] = computed[i];
            }
        }
        for n in &mut self.normals {
            *n = n.normalize();
        }
        bad.len()
    }
}

impl Mesh {
    /// Whether `point` lies inside the mesh: only a closed mesh has an inside (every edge of its
    /// faces, with vertices at the same position taken as one, shared by exactly two faces).
    /// Inside means that rays from the point cross the faces an odd number of times, which does
    /// not depend on how the faces are wound; three rays vote, so that one grazing an edge
    /// cannot decide.
    pub fn encloses(&self, point: Vec3) -> bool {
        let (lo, hi) = self.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        if !(point.cmpge(lo).all() && point.cmple(hi).all()) {
            return false;
        }
        // Directions in no axis plane, so that no ray runs along the faces of axis-aligned
        // meshes.
        let directions = [
            DVec3::new(0.577, 0.578, 0.576),
            DVec3::new(-0.267, 0.802, -0.534),
            DVec3::new(0.707, -0.316, 0.632),
        ];
        let odd = directions
            .iter()
            .filter(|&&d| self.crossings(point.as_dvec3(), d) % 2 == 1)
            .count();
        odd >= 2 && self.is_closed()
    }

    /// How many faces the ray from `origin` along `direction` crosses (Möller and Trumbore's
    /// test, in f64).
    fn crossings(&self, origin: DVec3, direction: DVec3) -> usize {
        self.faces
            .iter()
            .filter(|face| {
                let [a, b, c] = face.map(|i| self.positions[i as usize].as_dvec3());
                let (e1, e2) = (b - a, c - a);
                let p = direction.cross(e2);
                let det = e1.dot(p);
                if det == 0.0 {
                    return false;
                }
                let s = origin - a;
                let u = s.dot(p) / det;
                let q = s.cross(e1);
                let v = direction.dot(q) / det;
                let t = e2.dot(q) / det;
                u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0
            })
            .count()
    }

    /// Whether every edge is shared by exactly two faces, vertices at the same position taken
    /// as one (files repeat vertices along seams of normals or texture coordinates).
    pub fn is_closed(&self) -> bool {
        let mut welded = std::collections::HashMap::new();
        let ids: Vec<u32> = self
            .positions
            .iter()
            .map(|p| {
                let next = welded.len() as u32;
                *welded.entry(p.to_array().map(f32::to_bits)).or_insert(next)
            })
            .collect();
        let mut edges: std::collections::HashMap<(u32, u32), u32> =
            std::collections::HashMap::new();
        for face in &self.faces {
            let f = face.map(|i| ids[i as usize]);
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        !edges.is_empty() && edges.values().all(|&n| n == 2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_weighted_normals_of_a_cube_corner_point_outward() {
        // Three faces of a unit cube meeting at the origin corner, wound outward.
        let mut mesh = Mesh {
            positions: vec![
                Vec3::ZERO,
                Vec3::X,
                Vec3::Y,
                Vec3::Z,
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 1.0),
                Vec3::new(1.0, 0.0, 1.0),
            ],
            faces: vec![
                [0, 2, 1],
                [2, 4, 1],
                [0, 3, 2],
                [3, 5, 2],
                [0, 1, 3],
                [1, 6, 3],
            ],
            ..Default::default()
        };
        mesh.compute_vertex_normals();
        let expected = -Vec3::ONE.normalize();
        assert!(
            (mesh.normals[0] - expected).length() < 1e-6,
            "{}",
            mesh.normals[0]
        );
    }

    #[test]
    fn closed_meshes_enclose_their_inside_and_open_ones_nothing() {
        let cube = crate::scene::procedural::cube();
        let mut mesh = Mesh {
            positions: cube.positions.iter().map(|p| p.as_vec3()).collect(),
            faces: cube.faces,
            ..Default::default()
        };
        assert!(mesh.is_closed());
        assert!(mesh.encloses(Vec3::new(0.2, -0.3, 0.5)));
        assert!(mesh.encloses(Vec3::new(0.9, 0.9, -0.9)));
        assert!(!mesh.encloses(Vec3::new(1.1, 0.0, 0.0)));
        // Half the faces flipped: the same inside.
        for f in mesh.faces.iter_mut().step_by(2) {
            f.swap(1, 2);
        }
        assert!(mesh.encloses(Vec3::ZERO));
        // One face gone: open, so no inside.
        mesh.faces.pop();
        assert!(!mesh.is_closed());
        assert!(!mesh.encloses(Vec3::ZERO));
    }

    #[test]
    fn vertices_repeated_at_one_position_are_one_vertex_for_closedness() {
        // A tetrahedron whose four faces each have their own three vertices.
        let corners = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let mut mesh = Mesh::default();
        for f in faces {
            let base = mesh.positions.len() as u32;
            mesh.positions.extend(f.map(|k| corners[k]));
            mesh.faces.push([base, base + 1, base + 2]);
        }
        assert!(mesh.is_closed());
        assert!(mesh.encloses(Vec3::splat(0.2)));
        assert!(!mesh.encloses(Vec3::splat(0.4)));
    }

    #[test]
    fn bad_normals_are_replaced() {
        let mut mesh = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: vec![
                Vec3::ZERO,
                Vec3::new(f32::NAN, 0.0, 0.0),
                Vec3::new(0.0, 0.0, 2.0),
            ],
            faces: vec![[0, 1, 2]],
            ..Default::default()
        };
        assert_eq!(mesh.repair_normals(), 2);
        for n in &mesh.normals {
            assert!((*n - Vec3::Z).length() < 1e-6, "{n}");
        }
    }
}
