//! Reading triangle meshes from Wavefront OBJ (tobj, triangulated) and PLY, ASCII or binary
//! (ply-rs-bw). Vertex normals are kept when the file has them. Errors name the file and, for
//! text, the line.
//!
//! In a scene: `Mesh(path: "meshes/floor.obj", material: "shiny")`; the path is relative to the
//! scene file.

use std::borrow::Cow;
use std::io::Cursor;
use std::path::Path;

use glam::{DVec3, Vec3};
use ply_rs_bw::{
    parser::{Parser, Reader},
    ply::{DefaultElement, Encoding, Property, PropertyAccess, PropertyAccessResult},
};

use super::error::{InputError, InputErrorKind, Location};
use super::input_file::{Content, read_input_file};
use super::mtl::{self, MtlLibrary};
use super::ply_payload::{
    PLY_U, PLY_V, PlyPayload, is_index_list, read_binary_payload, vertex_slot,
};
use super::text_encoding::decode_text;

/// A mesh as read from a file: positions in f64 (before any transform), optional vertex normals
/// (one per position, or none) and triangles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Vertex positions.
    pub positions: Vec<DVec3>,
    /// Vertex normals as written in the file (not yet checked), or empty.
    pub normals: Vec<Vec3>,
    /// Triangles as vertex indices, all in range.
    pub faces: Vec<[u32; 3]>,
    /// Texture coordinates (one per position, or none).
    pub uvs: Vec<glam::Vec2>,
    /// The digest of the file it was read from (zero for a mesh made in code).
    pub digest: [u8; 16],
    /// OBJ `usemtl` groups, when materials were asked for: each group's material name (none
    /// before the first `usemtl`) and its faces, in order and covering all of them.
    pub groups: Vec<FaceGroup>,
    /// The material libraries the OBJ names (`mtllib`), read when materials were asked for.
    pub libraries: Vec<(std::path::PathBuf, Result<MtlLibrary, InputError>)>,
    /// Recoverable problems in the file, for the user to see.
    pub warnings: Vec<String>,
}

/// Faces of a mesh that share a material name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FaceGroup {
    /// The `usemtl` name, or none.
    pub material: Option<String>,
    /// The faces, as a range of `MeshData::faces`.
    pub faces: std::ops::Range<usize>,
}

/// Largest mesh file read, in bytes (4 GiB); larger files are refused before reading.
pub const MAX_MESH_FILE_BYTES: u64 = 4 << 30;

fn mesh_error(path: &Path, message: impl Into<String>) -> InputError {
    InputError::new(InputErrorKind::Mesh, path, message)
}

/// Reads the mesh at `path`, as OBJ or PLY by its extension (or, failing that, its first bytes).
pub fn load_mesh(path: &Path) -> Result<MeshData, InputError> {
    load_mesh_with(path, false)
}

/// [`load_mesh`], and when `materials` is true an OBJ's `usemtl` groups and material libraries.
pub fn load_mesh_with(path: &Path, materials: bool) -> Result<MeshData, InputError> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    // OBJ is text throughout; PLY text up to its binary payload.
    let content = match extension.as_deref() {
        Some("obj") => Content::Text,
        _ => Content::TextHeader,
    };
    let bytes = read_input_file(
        path,
        "mesh",
        MAX_MESH_FILE_BYTES,
        InputErrorKind::Mesh,
        content,
    )?;
    if bytes.is_empty() {
        return Err(mesh_error(path, "mesh file is empty"));
    }
    let mesh = match extension.as_deref() {
        Some("obj") => parse_obj_with(path, &bytes, materials)?,
        Some("ply") => parse_ply(path, &bytes)?,
        _ if bytes.starts_with(b"ply") => parse_ply(path, &bytes)?,
        _ => {
            return Err(mesh_error(
                path,
                "is not a mesh file this renderer reads: expected an .obj or .ply file",
            ));
        }
    };
    if mesh.faces.is_empty() {
        return Err(mesh_error(path, "mesh file has no triangles"));
    }
    Ok(MeshData {
        digest: super::input_file::digest(&bytes),
        ..mesh
    })
}

/// Parses OBJ text.
pub fn parse_obj(path: &Path, bytes: &[u8]) -> Result<MeshData, InputError> {
    parse_obj_with(path, bytes, false)
}

/// The name tobj is given for the material list of `usemtl` names (see [`parse_obj_with`]).
const NAMES_LIBRARY: &str = "\0phongrt usemtl names";

/// Parses OBJ text; with `materials`, also its `usemtl` groups and `mtllib` libraries.
fn parse_obj_with(path: &Path, bytes: &[u8], materials: bool) -> Result<MeshData, InputError> {
    let names_only =
        |word: &str| word.starts_with('#') || matches!(word, "o" | "g" | "s" | "usemtl" | "mtllib");
    let (text, reading) = decode_text(bytes, names_only).map_err(|at| {
        mesh_error(
            path,
            "OBJ file is not text (invalid UTF-8 outside names and comments)",
        )
        .at(Some(at))
    })?;
    let mut warnings: Vec<String> = reading.iter().map(|r| r.warning(path)).collect();
    let (vertex_lines, face_lines) = obj_counts(&text);
    check_memory(path, vertex_lines, face_lines)?;
    let scan = scan_obj_materials(path, &text, &mut warnings);
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    // tobj splits the faces into a model per `usemtl` only for names its material list holds:
    // it is given the names themselves as a library, and phongrt reads the real ones. (The
    // line naming that library is read ahead of the text, not copied in front of it.)
    let names_line = format!("mtllib {NAMES_LIBRARY}\n");
    let mut for_tobj = std::io::Read::chain(names_line.as_bytes(), scan.text.as_bytes());
    let names = &scan.names;
    let (models, _) = tobj::load_obj_buf(&mut for_tobj, &options, |p| {
        if p != Path::new(NAMES_LIBRARY) {
            return Err(tobj::LoadError::OpenFileFailed);
        }
        let list = names
            .iter()
            .map(|n| tobj::Material {
                name: n.clone(),
                ..Default::default()
            })
            .collect();
        let map = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i))
            .collect();
        Ok((list, map))
    })
    .map_err(|e| {
        let location = locate_obj_error(&text, &e);
        mesh_error(path, format!("malformed OBJ: {e}")).at(location)
    })?;
    let mut mesh = obj_models_to_mesh(path, &models)?;
    if materials {
        mesh.groups = face_groups(&models, names);
        let base = path.parent().unwrap_or(Path::new(""));
        mesh.libraries = scan
            .libraries
            .iter()
            .flat_map(|(rest, at)| {
                mtl::library_paths(base, rest).into_iter().map(move |file| {
                    let library = mtl::read_library(&file).map_err(|e| {
                        let mut e = e;
                        e.message = format!("{} (named by {}:{at})", e.message, path.display());
                        e
                    });
                    (file, library)
                })
            })
            .collect();
    }
    mesh.warnings = warnings;
    Ok(mesh)
}

/// What an OBJ says about materials, and its text with empty `usemtl` names replaced.
struct ObjMaterials<'a> {
    text: Cow<'a, str>,
    /// Distinct `usemtl` names, in order of appearance.
    names: Vec<String>,
    /// The rest of each `mtllib` line, and where it is.
    libraries: Vec<(String, Location)>,
}

fn scan_obj_materials<'a>(
    path: &Path,
    text: &'a str,
    warnings: &mut Vec<String>,
) -> ObjMaterials<'a> {
    let mut names: Vec<String> = Vec::new();
    let mut libraries = Vec::new();
    let mut unnamed_lines = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let Some((keyword, rest)) = mtl::split_keyword(line.trim()) else {
            continue;
        };
        let at = Location {
            line: i + 1,
            column: 1,
        };
        match keyword {
            "usemtl" => {
                let name = if rest.is_empty() {
                    unnamed_lines.push(i);
                    mtl::UNNAMED
                } else {
                    rest
                };
                if !names.iter().any(|n| n == name) {
                    names.push(name.to_string());
                }
            }
            "mtllib" if !rest.is_empty() => libraries.push((rest.to_string(), at)),
            _ => {}
        }
    }
    let text = if unnamed_lines.is_empty() {
        Cow::Borrowed(text)
    } else {
        warnings.push(format!(
            "{}:{}:1: `usemtl` without a name; it uses the material called `{}`",
            path.display(),
            unnamed_lines[0] + 1,
            mtl::UNNAMED
        ));
        let mut fixed = String::with_capacity(text.len() + 16 * unnamed_lines.len());
        for (i, line) in text.split_inclusive('\n').enumerate() {
            if unnamed_lines.binary_search(&i).is_ok() {
                fixed.push_str(&format!("usemtl {}\n", mtl::UNNAMED));
            } else {
                fixed.push_str(line);
            }
        }
        Cow::Owned(fixed)
    };
    ObjMaterials {
        text,
        names,
        libraries,
    }
}

/// The `usemtl` group of each of tobj's models, merged where neighbors share a material.
fn face_groups(models: &[tobj::Model], names: &[String]) -> Vec<FaceGroup> {
    let mut groups: Vec<FaceGroup> = Vec::new();
    let mut start = 0;
    for model in models {
        let count = model.mesh.indices.len() / 3;
        let material = model.mesh.material_id.and_then(|i| names.get(i).cloned());
        match groups.last_mut() {
            Some(last) if last.material == material => last.faces.end += count,
            _ => groups.push(FaceGroup {
                material,
                faces: start..start + count,
            }),
        }
        start += count;
    }
    groups.retain(|g| !g.faces.is_empty());
    groups
}

/// The number of vertices and (an upper estimate of) triangles in OBJ text, from its `v` and
/// `f` lines, for the memory check before tobj reads it.
fn obj_counts(text: &str) -> (u64, u64) {
    let (mut vertex_lines, mut face_lines) = (0u64, 0u64);
    for line in text.lines() {
        let line = line.trim_start();
        if line.starts_with("v ") {
            vertex_lines += 1;
        } else if line.starts_with("f ") {
            // A polygon line may hold several triangles; assume quads.
            face_lines += 2;
        }
    }
    (vertex_lines, face_lines)
}

/// tobj's models as one mesh; normals only when every model has them.
fn obj_models_to_mesh(path: &Path, models: &[tobj::Model]) -> Result<MeshData, InputError> {
    let mut mesh = MeshData::default();
    let mut all_have_normals = true;
    for model in models {
        let m = &model.mesh;
        let base = mesh.positions.len() as u64;
        let count = m.positions.len() / 3;
        mesh.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)),
        );
        all_have_normals &= m.normals.len() == m.positions.len();
        for tri in m.indices.chunks_exact(3) {
            if tri.iter().any(|&i| i as usize >= count) {
                return Err(mesh_error(
                    path,
                    "OBJ face refers to a vertex that does not exist",
                ));
            }
            mesh.faces
                .push([0, 1, 2].map(|k| (base + tri[k] as u64) as u32));
        }
    }
    if models
        .iter()
        .all(|m| m.mesh.texcoords.len() / 2 == m.mesh.positions.len() / 3)
        && !mesh.positions.is_empty()
    {
        for model in models {
            mesh.uvs.extend(
                model
                    .mesh
                    .texcoords
                    .chunks_exact(2)
                    .map(|t| glam::Vec2::new(t[0], t[1])),
            );
        }
    }
    if all_have_normals && !mesh.positions.is_empty() {
        for model in models {
            mesh.normals.extend(
                model
                    .mesh
                    .normals
                    .chunks_exact(3)
                    .map(|n| Vec3::new(n[0], n[1], n[2])),
            );
        }
    }
    Ok(mesh)
}

/// Finds the line of an OBJ that tobj rejected, by checking lines the way tobj does.
fn locate_obj_error(text: &str, error: &tobj::LoadError) -> Option<Location> {
    use tobj::LoadError as E;
    let (mut v, mut vn, mut vt) = (0i64, 0i64, 0i64);
    let floats = |rest: &[&str], n: usize| {
        rest.len() >= n && rest[..n].iter().all(|t| t.parse::<f32>().is_ok())
    };
    for (i, line) in text.lines().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        let Some((&head, rest)) = words.split_first() else {
            continue;
        };
        let bad = match head {
            "v" => {
                v += 1;
                matches!(error, E::PositionParseError) && !floats(rest, 3)
            }
            "vn" => {
                vn += 1;
                matches!(error, E::NormalParseError) && !floats(rest, 3)
            }
            "vt" => {
                vt += 1;
                matches!(error, E::TexcoordParseError) && !floats(rest, 1)
            }
            "f" => rest.iter().any(|corner| {
                let parts: Vec<&str> = corner.split('/').collect();
                let index = |k: usize, count: i64| -> Option<bool> {
                    let s = parts.get(k).filter(|s| !s.is_empty())?;
                    Some(match s.parse::<i64>() {
                        Ok(i) => {
                            let i = if i < 0 { count + i + 1 } else { i };
                            i < 1 || i > count
                        }
                        Err(_) => true,
                    })
                };
                match error {
                    E::FaceParseError | E::InvalidPolygon => {
                        parts.len() > 3 || parts[0].parse::<i64>().is_err() || rest.len() < 3
                    }
                    E::FaceVertexOutOfBounds => index(0, v).unwrap_or(false),
                    E::FaceTexCoordOutOfBounds => index(1, vt).unwrap_or(false),
                    E::FaceNormalOutOfBounds => index(2, vn).unwrap_or(false),
                    _ => false,
                }
            }),
            _ => false,
        };
        if bad {
            return Some(Location {
                line: i + 1,
                column: 1,
            });
        }
    }
    None
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(x) => x as f64,
        Property::UChar(x) => x as f64,
        Property::Short(x) => x as f64,
        Property::UShort(x) => x as f64,
        Property::Int(x) => x as f64,
        Property::UInt(x) => x as f64,
        Property::Float(x) => x as f64,
        Property::Double(x) => x,
        _ => return None,
    })
}

fn index_list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListInt(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUInt(v) => v.iter().map(|&x| x as i64).collect(),
        _ => return None,
    })
}

/// A PLY vertex as ply-rs-bw reads it (text payloads): x, y, z, nx, ny, nz, u and v, NaN
/// where absent.
struct PlyVertex([f64; 8]);

impl PropertyAccess for PlyVertex {
    fn new() -> Self {
        PlyVertex([f64::NAN; 8])
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        let Some(slot) = vertex_slot(name) else {
            return PropertyAccessResult::Ignored;
        };
        match scalar(&property) {
            Some(v) => {
                self.0[slot] = v;
                PropertyAccessResult::Set
            }
            None => PropertyAccessResult::Ignored,
        }
    }
}

/// A PLY face as ply-rs-bw reads it (text payloads): its vertex indices.
struct PlyFace(Option<Vec<i64>>);

impl PropertyAccess for PlyFace {
    fn new() -> Self {
        PlyFace(None)
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        if !is_index_list(name) {
            return PropertyAccessResult::Ignored;
        }
        self.0 = index_list(&property);
        PropertyAccessResult::Set
    }
}

/// Bytes of memory a mesh of this size needs while loading and rendering (file records,
/// positions, normals, faces, BVH), a deliberately generous estimate.
pub fn estimated_mesh_bytes(vertices: u64, faces: u64) -> u64 {
    vertices
        .saturating_mul(160)
        .saturating_add(faces.saturating_mul(400))
}

/// The memory this machine has free, from /proc/meminfo on Linux; `None` where that is not
/// available (then only the file size limit bounds a mesh).
#[cfg(target_os = "linux")]
pub fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// The memory this machine has free: not known on this platform, so only the file size limit
/// bounds a mesh.
#[cfg(not(target_os = "linux"))]
pub fn available_memory() -> Option<u64> {
    None
}

fn check_memory(path: &Path, vertices: u64, faces: u64) -> Result<(), InputError> {
    let need = estimated_mesh_bytes(vertices, faces);
    match available_memory() {
        Some(free) if need > free => Err(InputError::new(
            InputErrorKind::Limit,
            path,
            format!(
                "mesh of {vertices} vertices and {faces} faces needs about {} MiB, but only {} MiB of memory is free",
                need >> 20,
                free >> 20
            ),
        )),
        _ => Ok(()),
    }
}

/// Parses a PLY file (ASCII or binary). Polygons are split into triangle fans. The header's
/// element counts are checked against free memory before the payload is read.
pub fn parse_ply(path: &Path, bytes: &[u8]) -> Result<MeshData, InputError> {
    let mut warnings = Vec::new();
    let bytes = &*ply_header_comments(path, bytes, &mut warnings);
    let mut reader = Reader::new(Cursor::new(bytes));
    let header = Parser::<PlyVertex>::new()
        .read_header(&mut reader)
        .map_err(|e| ply_error(path, e))?;
    let has_normals = check_ply_header(path, &header)?;
    let has_uvs = header.elements.get("vertex").is_some_and(|v| {
        PLY_U.iter().any(|n| v.properties.get(*n).is_some())
            && PLY_V.iter().any(|n| v.properties.get(*n).is_some())
    });
    let count = |name: &str| header.elements.get(name).map_or(0, |e| e.count as u64);
    check_memory(path, count("vertex"), count("face"))?;
    let header_lines = bytes
        .split(|&b| b == b'\n')
        .position(|l| l.starts_with(b"end_header"))
        .map_or(0, |i| i + 1);
    let ascii = header.encoding == Encoding::Ascii;
    let payload = if ascii {
        read_ply_payload(path, &mut reader, &header)?
    } else {
        let start = bytes
            .split_inclusive(|&b| b == b'\n')
            .take(header_lines)
            .map(<[u8]>::len)
            .sum();
        read_binary_payload(&header, bytes, start)
            .map_err(|at| mesh_error(path, format!("binary PLY payload breaks off: {at}")))?
    };
    // The line of the record with this index among all elements' records (ASCII only).
    let record_location = |record: u64| {
        ascii.then_some(Location {
            line: header_lines + record as usize + 1,
            column: 1,
        })
    };
    // Vertices and faces are checked and converted at once: faces need only the vertex count.
    let (vertices, faces) = rayon::join(
        || ply_vertices(path, &payload, has_normals, has_uvs, &record_location),
        || ply_faces(path, &payload, &record_location),
    );
    let (positions, normals, uvs) = vertices?;
    let mut mesh = MeshData {
        positions,
        normals,
        uvs,
        faces: faces?,
        ..MeshData::default()
    };
    mesh.warnings = warnings;
    Ok(mesh)
}

/// The positions, normals and texture coordinates of a PLY file's vertices.
type PlyVertices = (Vec<DVec3>, Vec<Vec3>, Vec<glam::Vec2>);

/// The positions, normals and texture coordinates of a PLY file's vertices, each checked to
/// have a position.
fn ply_vertices(
    path: &Path,
    payload: &PlyPayload,
    has_normals: bool,
    has_uvs: bool,
    record_location: &(impl Fn(u64) -> Option<Location> + Sync),
) -> Result<PlyVertices, InputError> {
    let count = payload.vertices.len();
    let mut positions = Vec::with_capacity(count);
    let mut normals = Vec::with_capacity(if has_normals { count } else { 0 });
    let mut uvs = Vec::with_capacity(if has_uvs { count } else { 0 });
    for (i, v) in payload.vertices.iter().enumerate() {
        let [x, y, z, nx, ny, nz, tu, tv] = *v;
        if x.is_nan() && y.is_nan() && z.is_nan() {
            return Err(
                mesh_error(path, format!("PLY vertex {i} has no numeric x, y and z"))
                    .at(record_location(payload.first_vertex + i as u64)),
            );
        }
        positions.push(DVec3::new(x, y, z));
        if has_normals {
            normals.push(Vec3::new(nx as f32, ny as f32, nz as f32));
        }
        if has_uvs {
            uvs.push(glam::Vec2::new(tu as f32, tv as f32));
        }
    }
    Ok((positions, normals, uvs))
}

/// A PLY file's faces as triangles (polygons as fans), each index checked against the vertex
/// count.
fn ply_faces(
    path: &Path,
    payload: &PlyPayload,
    record_location: &(impl Fn(u64) -> Option<Location> + Sync),
) -> Result<Vec<[u32; 3]>, InputError> {
    let count = payload.vertices.len() as i64;
    // All indices at once (a loop the compiler vectorizes); the face of a bad one is looked
    // for only when there is one.
    let in_range = payload
        .indices
        .iter()
        .fold(true, |ok, &k| ok & (0..count).contains(&k));
    let mut faces = Vec::with_capacity(payload.faces.len());
    for (i, f) in payload.faces.iter().enumerate() {
        let Some(list) = f.clone().map(|r| &payload.indices[r]) else {
            return Err(mesh_error(
                path,
                format!("PLY face {i} has no integer list `vertex_indices`"),
            )
            .at(record_location(payload.first_face + i as u64)));
        };
        if !in_range && let Some(&bad) = list.iter().find(|&&k| !(0..count).contains(&k)) {
            return Err(mesh_error(
                path,
                format!("PLY face {i} refers to vertex {bad}, but the file has {count} vertices"),
            )
            .at(record_location(payload.first_face + i as u64)));
        }
        if let &[a, b, c] = list {
            faces.push([a as u32, b as u32, c as u32]);
            continue;
        }
        for k in 1..list.len().saturating_sub(1) {
            faces.push([list[0] as u32, list[k] as u32, list[k + 1] as u32]);
        }
    }
    Ok(faces)
}

/// `bytes` with header lines that start with no PLY keyword (free text some exporters write,
/// such as "Created by Blender3D 247") turned into comments, one warning for them all; the
/// lines stay where they were, so later locations are unchanged.
fn ply_header_comments<'a>(
    path: &Path,
    bytes: &'a [u8],
    warnings: &mut Vec<String>,
) -> Cow<'a, [u8]> {
    const KEYWORDS: [&[u8]; 7] = [
        b"ply",
        b"format",
        b"comment",
        b"obj_info",
        b"element",
        b"property",
        b"end_header",
    ];
    let mut free_text = Vec::new();
    let mut offset = 0;
    for (i, line) in bytes.split_inclusive(|&b| b == b'\n').enumerate() {
        let word = line
            .split(|b| b.is_ascii_whitespace())
            .find(|w| !w.is_empty())
            .unwrap_or(b"");
        if word == b"end_header" {
            break;
        }
        if i > 0 && !word.is_empty() && !KEYWORDS.contains(&word) {
            free_text.push((i, offset));
        }
        offset += line.len();
    }
    let Some(&(first, _)) = free_text.first() else {
        return Cow::Borrowed(bytes);
    };
    warnings.push(format!(
        "{}:{}:1: {} of the PLY header {} no keyword; read as comments",
        path.display(),
        first + 1,
        if free_text.len() == 1 {
            "1 line".to_string()
        } else {
            format!("{} lines", free_text.len())
        },
        if free_text.len() == 1 {
            "starts with"
        } else {
            "start with"
        },
    ));
    let mut fixed = Vec::with_capacity(bytes.len() + 8 * free_text.len());
    let mut copied = 0;
    for &(_, at) in &free_text {
        fixed.extend_from_slice(&bytes[copied..at]);
        fixed.extend_from_slice(b"comment ");
        copied = at;
    }
    fixed.extend_from_slice(&bytes[copied..]);
    Cow::Owned(fixed)
}

fn ply_error(path: &Path, e: ply_rs_bw::parser::ParseError) -> InputError {
    let location = e.line().map(|line| Location { line, column: 1 });
    mesh_error(path, format!("malformed PLY: {e}")).at(location)
}

/// Checks that the header has `vertex` elements with x, y and z and a `face` element; returns
/// whether the vertices have normals.
fn check_ply_header(path: &Path, header: &ply_rs_bw::ply::Header) -> Result<bool, InputError> {
    let vertex = header
        .elements
        .get("vertex")
        .ok_or_else(|| mesh_error(path, "PLY file has no `vertex` element"))?;
    if header.elements.get("face").is_none() {
        return Err(mesh_error(path, "PLY file has no `face` element"));
    }
    for axis in ["x", "y", "z"] {
        if vertex.properties.get(axis).is_none() {
            return Err(mesh_error(
                path,
                format!("PLY vertex element has no `{axis}` property"),
            ));
        }
    }
    Ok(["nx", "ny", "nz"]
        .iter()
        .all(|n| vertex.properties.get(*n).is_some()))
}

/// Reads every element's records of a text payload with ply-rs-bw; other elements are read and
/// dropped.
fn read_ply_payload(
    path: &Path,
    reader: &mut Reader<Cursor<&[u8]>>,
    header: &ply_rs_bw::ply::Header,
) -> Result<PlyPayload, InputError> {
    let located = |e| ply_error(path, e);
    let mut payload = PlyPayload::default();
    let mut records = 0u64;
    for element in header.elements.values() {
        match element.name.as_str() {
            "vertex" => {
                payload.first_vertex = records;
                let vertices = Parser::<PlyVertex>::new()
                    .read_payload_for_element(reader, element, header)
                    .map_err(located)?;
                payload.vertices = vertices.into_iter().map(|v| v.0).collect();
            }
            "face" => {
                payload.first_face = records;
                let faces = Parser::<PlyFace>::new()
                    .read_payload_for_element(reader, element, header)
                    .map_err(located)?;
                for face in faces {
                    payload.faces.push(face.0.map(|list| {
                        let first = payload.indices.len();
                        payload.indices.extend(list);
                        first..payload.indices.len()
                    }));
                }
            }
            _ => {
                Parser::<DefaultElement>::new()
                    .read_payload_for_element(reader, element, header)
                    .map_err(located)?;
            }
        }
        records += element.count as u64;
    }
    Ok(payload)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::Strategy;

    #[test]
    fn obj_quad_is_triangulated_with_normals() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\n";
        let mesh = parse_obj(Path::new("q.obj"), text.as_bytes()).unwrap();
        assert_eq!(mesh.faces.len(), 2);
        assert_eq!(mesh.normals.len(), mesh.positions.len());
        assert!(mesh.normals.iter().all(|n| *n == Vec3::Z));
    }

    #[test]
    fn obj_out_of_range_index_names_the_line() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nf 1 2 9\n";
        let e = parse_obj(Path::new("bad.obj"), text.as_bytes()).unwrap_err();
        assert_eq!(e.location.map(|l| l.line), Some(5), "{e}");
    }

    #[test]
    fn ascii_ply_with_quad() {
        let text = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
        let mesh = parse_ply(Path::new("q.ply"), text.as_bytes()).unwrap();
        assert_eq!(mesh.faces, vec![[0, 1, 2], [0, 2, 3]]);
        assert!(mesh.normals.is_empty());
    }

    #[test]
    fn binary_ply_round_trip() {
        let dir = std::env::temp_dir().join(format!("phongrt-ply-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.ply");
        let positions = [Vec3::ZERO, Vec3::X, Vec3::new(0.1, 0.7, -3.25)];
        let normals = [Vec3::Z, Vec3::Y, Vec3::X];
        crate::export::write_ply(&path, &positions, &normals, &[[0, 1, 2]]).unwrap();
        let mesh = load_mesh(&path).unwrap();
        assert_eq!(mesh.positions, positions.map(|p| p.as_dvec3()).to_vec());
        assert_eq!(mesh.normals, normals.to_vec());
        assert_eq!(mesh.faces, vec![[0, 1, 2]]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn truncated_binary_ply_names_the_element_and_record() {
        let dir = std::env::temp_dir().join(format!("phongrt-ply-cut-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.ply");
        let positions = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        crate::export::write_ply(&path, &positions, &[], &[[0, 1, 2], [0, 2, 3]]).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        // Each vertex is 12 bytes and each face 13 (a count byte and three u32).
        let payload = bytes.len() - 4 * 12 - 2 * 13;
        for (cut, expected) in [
            (payload + 5, "vertex 0 of 4"),
            (payload + 3 * 12 + 1, "vertex 3 of 4"),
            (payload + 4 * 12 + 13 + 2, "face 1 of 2"),
        ] {
            let e = parse_ply(&path, &bytes[..cut]).unwrap_err();
            assert!(e.message.contains(expected), "cut at {cut}: {e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn ply_out_of_range_index_names_the_line() {
        let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n3 0 1 7\n";
        let e = parse_ply(Path::new("bad.ply"), text.as_bytes()).unwrap_err();
        assert_eq!(e.location.map(|l| l.line), Some(13), "{e}");
        assert!(e.message.contains("vertex 7"), "{e}");
    }

    /// A PLY scalar type's name and size.
    const TYPES: [(&str, usize); 8] = [
        ("char", 1),
        ("uchar", 1),
        ("short", 2),
        ("ushort", 2),
        ("int", 4),
        ("uint", 4),
        ("float", 4),
        ("double", 8),
    ];

    /// One property of a generated PLY element: a name, a type index into `TYPES`, and for a
    /// list the length's type (an integer type) and the lengths' source.
    #[derive(Clone, Debug)]
    struct GenProperty {
        name: &'static str,
        item: usize,
        list: Option<usize>,
    }

    fn gen_property(names: &'static [&'static str]) -> impl Strategy<Value = GenProperty> {
        (
            proptest::sample::select(names),
            0..8usize,
            proptest::option::weighted(0.3, 0..6usize),
        )
            .prop_map(|(name, item, list)| GenProperty { name, item, list })
    }

    /// Elements (name, record count, properties) in file order.
    fn gen_elements() -> impl Strategy<Value = Vec<(&'static str, usize, Vec<GenProperty>)>> {
        const VERTEX: &[&str] = &[
            "x",
            "y",
            "z",
            "nx",
            "ny",
            "nz",
            "u",
            "v",
            "s",
            "texture_t",
            "red",
        ];
        const FACE: &[&str] = &["vertex_indices", "vertex_index", "flags"];
        const OTHER: &[&str] = &["vertex1", "weight", "x"];
        let vertex = (
            0..5usize,
            proptest::collection::vec(gen_property(VERTEX), 0..8),
        )
            .prop_map(|(n, p)| ("vertex", n, p));
        let face = (
            0..5usize,
            proptest::collection::vec(gen_property(FACE), 0..3),
        )
            .prop_map(|(n, p)| ("face", n, p));
        let other = (
            0..3usize,
            proptest::collection::vec(gen_property(OTHER), 0..3),
        )
            .prop_map(|(n, p)| ("edge", n, p));
        (vertex, face, proptest::option::of(other), 0..3usize).prop_map(|(v, f, o, at)| {
            let mut elements = vec![v, f];
            if let Some(o) = o {
                elements.insert(at.min(2), o);
            }
            elements
        })
    }

    /// A binary PLY file of `elements` (a property named twice in one element declared once),
    /// its values and list lengths taken from `noise`.
    fn binary_ply(
        elements: &[(&str, usize, Vec<GenProperty>)],
        big_endian: bool,
        noise: &[u8],
    ) -> Vec<u8> {
        let elements: Vec<(&str, usize, Vec<&GenProperty>)> = elements
            .iter()
            .map(|(name, count, properties)| {
                let mut seen = std::collections::HashSet::new();
                let unique = properties.iter().filter(|p| seen.insert(p.name)).collect();
                (*name, *count, unique)
            })
            .collect();
        let mut text = format!(
            "ply\nformat binary_{}_endian 1.0\n",
            if big_endian { "big" } else { "little" }
        );
        for (name, count, properties) in &elements {
            text += &format!("element {name} {count}\n");
            for p in properties {
                match p.list {
                    Some(c) => {
                        text += &format!(
                            "property list {} {} {}\n",
                            TYPES[c].0, TYPES[p.item].0, p.name
                        )
                    }
                    None => text += &format!("property {} {}\n", TYPES[p.item].0, p.name),
                }
            }
        }
        text += "end_header\n";
        let mut bytes = text.into_bytes();
        let mut noise = noise.iter().copied().cycle();
        for (_, count, properties) in &elements {
            for _ in 0..*count {
                for p in properties {
                    let values = match p.list {
                        Some(c) => {
                            let n = noise.next().unwrap_or(0) % 5;
                            let mut length = vec![0u8; TYPES[c].1];
                            length[if big_endian { TYPES[c].1 - 1 } else { 0 }] = n;
                            bytes.extend(length);
                            n as usize
                        }
                        None => 1,
                    };
                    for _ in 0..values * TYPES[p.item].1 {
                        bytes.push(noise.next().unwrap_or(0));
                    }
                }
            }
        }
        bytes
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 3_000, failure_persistence: None, ..Default::default() })]

        /// The binary payload reader against ply-rs-bw reading the same file: the same
        /// records, or both refusing the file when it is cut short.
        #[test]
        fn binary_payload_reads_as_ply_rs_bw_does(
            elements in gen_elements(),
            big_endian in proptest::bool::ANY,
            noise in proptest::collection::vec(proptest::num::u8::ANY, 1..64),
            cut in proptest::option::of(0..400usize),
        ) {
            let mut bytes = binary_ply(&elements, big_endian, &noise);
            let header_end = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
            if let Some(cut) = cut {
                let payload = bytes.len() - header_end;
                if payload == 0 {
                    return Ok(());
                }
                bytes.truncate(header_end + cut % payload);
            }
            let mut reader = Reader::new(Cursor::new(&bytes[..]));
            let header = Parser::<PlyVertex>::new().read_header(&mut reader).unwrap();
            let theirs = read_ply_payload(Path::new("p.ply"), &mut reader, &header);
            let ours = read_binary_payload(&header, &bytes, header_end);
            match (ours, theirs) {
                (Ok(ours), Ok(theirs)) => {
                    let bits = |p: &PlyPayload| -> Vec<[u64; 8]> {
                        p.vertices.iter().map(|v| v.map(f64::to_bits)).collect()
                    };
                    let lists = |p: &PlyPayload| -> Vec<Option<Vec<i64>>> {
                        p.faces.iter().map(|f| f.clone().map(|r| p.indices[r].to_vec())).collect()
                    };
                    proptest::prop_assert_eq!(bits(&ours), bits(&theirs));
                    proptest::prop_assert_eq!(lists(&ours), lists(&theirs));
                    proptest::prop_assert_eq!(ours.first_vertex, theirs.first_vertex);
                    proptest::prop_assert_eq!(ours.first_face, theirs.first_face);
                }
                (Err(_), Err(_)) => {}
                (ours, theirs) => proptest::prop_assert!(
                    false,
                    "ours {:?}, ply-rs-bw {:?}",
                    ours.map(|_| ()),
                    theirs.map(|_| ())
                ),
            }
        }
    }
}
