//! Writing meshes as binary PLY files, the layout Mitsuba's `ply` shape and phongrt's own
//! loader read: `phongrt mesh torus -o torus.ply` and `phongrt export-mitsuba` use it.

use std::path::Path;

use glam::Vec3;
use ply_rs_bw::ply::{DefaultElement, Encoding, Property};

/// Writes a binary little-endian PLY with float positions, float normals (when `normals` is not
/// empty) and `vertex_indices` faces: the layout Mitsuba's `ply` shape reads.
pub fn write_ply(
    path: &Path,
    positions: &[Vec3],
    normals: &[Vec3],
    faces: &[[u32; 3]],
) -> std::io::Result<()> {
    write_ply_with_uvs(path, positions, normals, &[], faces)
}

/// [`write_ply`] with texture coordinates `u`, `v` when `uvs` is not empty.
pub fn write_ply_with_uvs(
    path: &Path,
    positions: &[Vec3],
    normals: &[Vec3],
    uvs: &[glam::Vec2],
    faces: &[[u32; 3]],
) -> std::io::Result<()> {
    use ply_rs_bw::ply::{Addable, ElementDef, Ply, PropertyDef, PropertyType, ScalarType};
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = Encoding::BinaryLittleEndian;
    let mut vertex = ElementDef::new("vertex".to_string());
    let mut names = vec!["x", "y", "z"];
    if !normals.is_empty() {
        names.extend(["nx", "ny", "nz"]);
    }
    if !uvs.is_empty() {
        names.extend(["u", "v"]);
    }
    for name in &names {
        vertex.properties.add(PropertyDef::new(
            name.to_string(),
            PropertyType::Scalar(ScalarType::Float),
        ));
    }
    ply.header.elements.add(vertex);
    let mut face = ElementDef::new("face".to_string());
    face.properties.add(PropertyDef::new(
        "vertex_indices".to_string(),
        PropertyType::List(ScalarType::UChar, ScalarType::UInt),
    ));
    ply.header.elements.add(face);
    let vertices = positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut e = DefaultElement::new();
            let mut values = vec![p.x, p.y, p.z];
            if let Some(n) = normals.get(i) {
                values.extend([n.x, n.y, n.z]);
            }
            if let Some(t) = uvs.get(i) {
                values.extend([t.x, t.y]);
            }
            for (name, v) in names.iter().zip(values) {
                e.insert(name.to_string(), Property::Float(v));
            }
            e
        })
        .collect();
    ply.payload.insert("vertex".to_string(), vertices);
    let face_list = faces
        .iter()
        .map(|f| {
            let mut e = DefaultElement::new();
            e.insert("vertex_indices".to_string(), Property::ListUInt(f.to_vec()));
            e
        })
        .collect();
    ply.payload.insert("face".to_string(), face_list);
    let mut bytes = Vec::new();
    ply_rs_bw::writer::Writer::new().write_ply(&mut bytes, &mut ply)?;
    std::fs::write(path, bytes)
}
