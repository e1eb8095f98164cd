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
