//! The materials of a mesh given without `material`: per OBJ `usemtl` group, the scene's
//! material of that name when there is one (so a scene can override a library's material), else
//! the library's (`Ka`, `Kd`, `Ks`, `Ns` → `ka`, `kd`, `ks`, `exponent`), else a gray default,
//! with a warning. The mesh is then split into one mesh per material.
//!
//! ```ron
//! materials: { "Wood": (kd: (0.5, 0.3, 0.1)) },   // replaces the .mtl's `Wood`
//! objects: [ Mesh(path: "meshes/table.obj", shading: Smooth) ],
//! ```

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::Vec3;

use super::error::InputError;
use super::mesh_file::FaceGroup;
use super::mtl::{MtlLibrary, MtlMaterial};
use super::texture_file::{TextureTable, TextureUse};
use crate::geometry::Mesh;
use crate::shade::Material;

/// The name of the material faces get when no library or scene material has their name.
pub const DEFAULT_NAME: &str = "(default)";

/// The default material's diffuse reflectance (the MTL format's default `Kd`).
pub const DEFAULT_KD: f32 = 0.8;

/// A library material, with defaults where a statement is missing: black `Ka` and `Ks`, `Kd`
/// 0.8, exponent 1. Its texture maps are read into `textures`; one that cannot be read is
/// left out with a warning (the constant color is used), since an asset's missing image
/// should not stop a render.
fn from_mtl(
    m: &MtlMaterial,
    library: &Path,
    textures: &mut TextureTable,
    warnings: &mut Vec<String>,
) -> Material {
    let mut material = Material::new(
        m.ka.unwrap_or(Vec3::ZERO),
        m.kd.unwrap_or(Vec3::splat(DEFAULT_KD)),
        m.ks.unwrap_or(Vec3::ZERO),
        m.ns.unwrap_or(1.0),
    );
    let slots = [
        &mut material.maps.ka,
        &mut material.maps.kd,
        &mut material.maps.ks,
    ];
    for ((slot, map), name) in slots.into_iter().zip(&m.maps).zip(["Ka", "Kd", "Ks"]) {
        let Some((file, at)) = map else { continue };
        match textures.load(file, TextureUse::Color) {
            Ok(i) => *slot = Some(i),
            Err(e) => warnings.push(format!(
                "{}:{at}: material `{}`: map_{name} left out: {e}; {name} is used instead",
                library.display(),
                m.name
            )),
        }
    }
    if let Some((file, scale, at)) = &m.bump {
        match textures.load(file, TextureUse::Data) {
            Ok(i) => material.maps.bump = Some((i, *scale)),
            Err(e) => warnings.push(format!(
                "{}:{at}: material `{}`: bump map left out: {e}",
                library.display(),
                m.name
            )),
        }
    }
    material
}

/// The scene's material list, growing with the library materials meshes use.
pub struct MaterialTable<'a> {
    materials: &'a mut Vec<Material>,
    names: &'a mut Vec<String>,
    /// How many of `names` the scene file defined (the only ones that override).
    scene_count: usize,
    /// Library materials already added, by library file and name.
    added: BTreeMap<(PathBuf, String), u32>,
    /// Library files whose warnings were shown.
    warned: BTreeSet<PathBuf>,
    default: Option<u32>,
}

impl<'a> MaterialTable<'a> {
    /// A table over the scene's own materials.
    pub fn new(materials: &'a mut Vec<Material>, names: &'a mut Vec<String>) -> Self {
        let scene_count = names.len();
        Self {
            materials,
            names,
            scene_count,
            added: BTreeMap::new(),
            warned: BTreeSet::new(),
            default: None,
        }
    }

    /// The material index of each of `groups` of the OBJ at `obj`, whose libraries are
    /// `libraries` (read, or why not); warnings go to `warnings`. A library material with a
    /// value that could not be read is an error once a group uses it.
    pub fn resolve(
        &mut self,
        obj: &Path,
        groups: &[FaceGroup],
        libraries: &[(PathBuf, Result<MtlLibrary, InputError>)],
        textures: &mut TextureTable,
        warnings: &mut Vec<String>,
    ) -> Result<Vec<(u32, Range<usize>)>, InputError> {
        for (file, library) in libraries {
            if !self.warned.insert(file.clone()) {
                continue;
            }
            match library {
                Ok(library) => warnings.extend(library.warnings.iter().cloned()),
                Err(e) => warnings.push(format!(
                    "{e}; the materials it defines fall back to the scene's or `{DEFAULT_NAME}`"
                )),
            }
        }
        let mut unnamed = 0;
        let mut undefined: Vec<&str> = Vec::new();
        let mut parts = Vec::with_capacity(groups.len());
        for group in groups {
            let index = match &group.material {
                None => {
                    unnamed += group.faces.len();
                    self.default_material()
                }
                Some(name) => match self.names[..self.scene_count]
                    .iter()
                    .position(|n| n == name)
                {
                    Some(i) => i as u32,
                    None => match self.library_material(name, libraries, textures, warnings)? {
                        Some(i) => i,
                        None => {
                            if !undefined.contains(&name.as_str()) {
                                undefined.push(name);
                            }
                            self.default_material()
                        }
                    },
                },
            };
            parts.push((index, group.faces.clone()));
        }
        if unnamed > 0 {
            warnings.push(format!(
                "{}: {unnamed} face{} no `usemtl` material; {} the gray `{DEFAULT_NAME}` (kd {DEFAULT_KD})",
                obj.display(),
                if unnamed == 1 { " has" } else { "s have" },
                if unnamed == 1 { "it gets" } else { "they get" },
            ));
        }
        if !undefined.is_empty() {
            let list: Vec<String> = undefined.iter().map(|n| format!("`{n}`")).collect();
            warnings.push(format!(
                "{}: no material library it names and no scene material defines {}; those faces get the gray `{DEFAULT_NAME}` (kd {DEFAULT_KD})",
                obj.display(),
                list.join(", ")
            ));
        }
        Ok(parts)
    }

    /// The first definition of `name` among `libraries`, added to the table.
    fn library_material(
        &mut self,
        name: &str,
        libraries: &[(PathBuf, Result<MtlLibrary, InputError>)],
        textures: &mut TextureTable,
        warnings: &mut Vec<String>,
    ) -> Result<Option<u32>, InputError> {
        for (file, library) in libraries {
            let Ok(library) = library else { continue };
            let Some(m) = library.materials.iter().find(|m| m.name == name) else {
                continue;
            };
            if let Some(e) = &m.error {
                return Err(e.clone());
            }
            let key = (file.clone(), name.to_string());
            if let Some(&i) = self.added.get(&key) {
                return Ok(Some(i));
            }
            let material = from_mtl(m, file, textures, warnings);
            let i = self.push(material, name.to_string());
            self.added.insert(key, i);
            return Ok(Some(i));
        }
        Ok(None)
    }

    /// The materials the scene file defines, in order.
    pub fn scene_names(&self) -> &[String] {
        &self.names[..self.scene_count]
    }

    /// The material at `index` and its name.
    pub fn material(&self, index: u32) -> (&Material, &str) {
        (&self.materials[index as usize], &self.names[index as usize])
    }

    fn default_material(&mut self) -> u32 {
        if let Some(i) = self.default {
            return i;
        }
        let kd = Vec3::splat(DEFAULT_KD);
        let i = self.push(
            Material::new(Vec3::ZERO, kd, Vec3::ZERO, 1.0),
            DEFAULT_NAME.to_string(),
        );
        self.default = Some(i);
        i
    }

    fn push(&mut self, material: Material, name: String) -> u32 {
        self.materials.push(material);
        self.names.push(name);
        (self.materials.len() - 1) as u32
    }
}

/// `mesh` as one mesh per material: the faces of `parts` that share a material, with just the
/// vertices they use (normals already computed on the whole mesh, so shading does not change
/// where materials meet).
pub fn split_by_material(mesh: Mesh, parts: &[(u32, Range<usize>)]) -> Vec<Mesh> {
    let mut by_material: BTreeMap<u32, Vec<Range<usize>>> = BTreeMap::new();
    for (material, faces) in parts {
        by_material
            .entry(*material)
            .or_default()
            .push(faces.clone());
    }
    if by_material.len() == 1 {
        let material = *by_material.keys().next().expect("one material");
        return vec![Mesh { material, ..mesh }];
    }
    let mut meshes = Vec::with_capacity(by_material.len());
    for (material, ranges) in by_material {
        let mut remap = vec![u32::MAX; mesh.positions.len()];
        let mut part = Mesh {
            material,
            shading: mesh.shading,
            ..Mesh::default()
        };
        for range in ranges {
            for face in &mesh.faces[range] {
                let face = face.map(|v| {
                    let slot = &mut remap[v as usize];
                    if *slot == u32::MAX {
                        *slot = part.positions.len() as u32;
                        part.positions.push(mesh.positions[v as usize]);
                        if !mesh.normals.is_empty() {
                            part.normals.push(mesh.normals[v as usize]);
                        }
                        if !mesh.uvs.is_empty() {
                            part.uvs.push(mesh.uvs[v as usize]);
                        }
                    }
                    *slot
                });
                part.faces.push(face);
            }
        }
        meshes.push(part);
    }
    meshes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Shading;

    #[test]
    fn a_split_keeps_every_face_with_its_vertices_and_normals() {
        let positions: Vec<Vec3> = (0..6).map(|i| Vec3::new(i as f32, 0.0, 1.0)).collect();
        let normals: Vec<Vec3> = (0..6).map(|i| Vec3::new(0.0, i as f32, 1.0)).collect();
        let faces = vec![[0, 1, 2], [2, 3, 4], [3, 4, 5]];
        let mesh = Mesh {
            positions: positions.clone(),
            normals: normals.clone(),
            faces: faces.clone(),
            uvs: Vec::new(),
            material: 0,
            shading: Shading::Smooth,
        };
        let parts = split_by_material(mesh, &[(7, 0..1), (3, 1..2), (7, 2..3)]);
        assert_eq!(parts.len(), 2);
        let mut seen = Vec::new();
        for part in &parts {
            assert_eq!(part.shading, Shading::Smooth);
            for face in &part.faces {
                let p = face.map(|v| part.positions[v as usize]);
                let n = face.map(|v| part.normals[v as usize]);
                let original = faces
                    .iter()
                    .position(|f| f.map(|v| positions[v as usize]) == p)
                    .expect("a face of the original");
                assert_eq!(n, faces[original].map(|v| normals[v as usize]));
                seen.push((original, part.material));
            }
        }
        seen.sort();
        assert_eq!(seen, [(0, 7), (1, 3), (2, 7)]);
        assert_eq!(
            parts[0].positions.len(),
            3,
            "only the vertices material 3 uses"
        );
    }
}
