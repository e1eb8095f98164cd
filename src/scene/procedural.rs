//! Procedural meshes for scenes and tests: icospheres, tori and cubes, written as PLY by
//! `phongrt mesh SHAPE ... -o FILE.ply`.
//!
//! ```text
//! phongrt mesh icosphere --subdivisions 1 -o scenes/meshes/ico80.ply     # 80 faces
//! phongrt mesh torus --segments 320 --rings 160 -o scenes/meshes/torus100k.ply  # 102 400 faces
//! phongrt mesh cube -o scenes/hard/meshes/cube.ply                       # 12 faces
//! ```
//!
//! Icospheres and tori carry their exact analytic normals; the cube has none (flat).

use glam::DVec3;

use crate::scene::mesh_file::MeshData;

/// The faces of the icosahedron whose vertices [`icosphere`] lists, counter-clockwise seen
/// from outside.
#[rustfmt::skip]
const ICOSAHEDRON_FACES: [[u32; 3]; 20] = [
    [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
    [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
    [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
    [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
];

/// The unit icosphere: an icosahedron with each face split into 4, `subdivisions` times
/// (20·4ⁿ faces), vertices on the unit sphere, normals radial.
pub fn icosphere(subdivisions: u32) -> MeshData {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut positions: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut faces = ICOSAHEDRON_FACES.to_vec();
    for _ in 0..subdivisions {
        let mut midpoints = std::collections::HashMap::new();
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<DVec3>| -> u32 {
            let key = (a.min(b), a.max(b));
            *midpoints.entry(key).or_insert_with(|| {
                positions.push(((positions[a as usize] + positions[b as usize]) * 0.5).normalize());
                positions.len() as u32 - 1
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for [a, b, c] in faces {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    let normals = positions.iter().map(|p| p.as_vec3()).collect();
    MeshData {
        positions,
        normals,
        faces,
        ..MeshData::default()
    }
}

/// A torus around the y axis with radii `major` and `minor`, `segments` × `rings` quads split
/// into 2·segments·rings triangles, with analytic normals.
pub fn torus(major: f64, minor: f64, segments: u32, rings: u32) -> MeshData {
    let (segments, rings) = (segments.max(3), rings.max(3));
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for i in 0..segments {
        let u = i as f64 / segments as f64 * std::f64::consts::TAU;
        let (su, cu) = libm::sincos(u);
        for j in 0..rings {
            let v = j as f64 / rings as f64 * std::f64::consts::TAU;
            let (sv, cv) = libm::sincos(v);
            let n = DVec3::new(cu * cv, sv, su * cv);
            positions.push(DVec3::new(cu * major, 0.0, su * major) + minor * n);
            normals.push(n.as_vec3());
        }
    }
    let index = |i: u32, j: u32| (i % segments) * rings + (j % rings);
    let mut faces = Vec::new();
    for i in 0..segments {
        for j in 0..rings {
            let (a, b, c, d) = (
                index(i, j),
                index(i + 1, j),
                index(i + 1, j + 1),
                index(i, j + 1),
            );
            faces.push([a, c, b]);
            faces.push([a, d, c]);
        }
    }
    MeshData {
        positions,
        normals,
        faces,
        ..MeshData::default()
    }
}

/// The cube [−1, 1]³ as 12 outward-wound triangles, without normals.
pub fn cube() -> MeshData {
    let positions = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 != 0 { 1.0 } else { -1.0 },
                if i & 2 != 0 { 1.0 } else { -1.0 },
                if i & 4 != 0 { 1.0 } else { -1.0 },
            )
        })
        .collect();
    let faces = vec![
        [0, 2, 3],
        [0, 3, 1], // z = −1
        [4, 5, 7],
        [4, 7, 6], // z = +1
        [0, 1, 5],
        [0, 5, 4], // y = −1
        [2, 6, 7],
        [2, 7, 3], // y = +1
        [0, 4, 6],
        [0, 6, 2], // x = −1
        [1, 3, 7],
        [1, 7, 5], // x = +1
    ];
    MeshData {
        positions,
        normals: Vec::new(),
        faces,
        ..MeshData::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_face_counts_and_closure() {
        for (n, faces) in [(0, 20), (1, 80), (2, 320)] {
            let m = icosphere(n);
            assert_eq!(m.faces.len(), faces);
            // Closed: V − E + F = 2 with E = 3F/2.
            let v = m.positions.len() as i64;
            assert_eq!(v - 3 * faces as i64 / 2 + faces as i64, 2);
            assert!(m.positions.iter().all(|p| (p.length() - 1.0).abs() < 1e-12));
        }
    }

    #[test]
    fn outward_winding() {
        for m in [icosphere(1), cube(), torus(2.0, 0.5, 8, 6)] {
            let centroid_out = m.faces.iter().all(|f| {
                let p = f.map(|i| m.positions[i as usize]);
                let n = (p[1] - p[0]).cross(p[2] - p[0]);
                let c = (p[0] + p[1] + p[2]) / 3.0;
                // For the torus, "outward" is away from the tube's center line.
                let core = DVec3::new(c.x, 0.0, c.z).normalize() * 2.0;
                let reference = if m.faces.len() == 96 { c - core } else { c };
                n.dot(reference) > 0.0
            });
            assert!(centroid_out);
        }
    }
}
