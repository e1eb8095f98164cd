//! Wavefront material libraries (`.mtl`), which hold exactly Phong's coefficients: `Ka`, `Kd`,
//! `Ks` and `Ns` become a material's `ka`, `kd`, `ks` and `exponent`. A mesh given without
//! `material` takes them from its OBJ, per `usemtl` group:
//!
//! ```ron
//! Mesh(path: "meshes/crate.obj")   // materials from the .mtl files the OBJ names
//! ```
//!
//! Read here rather than by tobj, whose reader refuses a whole library for one thing phongrt
//! does not use (a material with an empty name); this one keeps the line of every value, for
//! messages. `map_Ka`, `map_Kd` and `map_Ks` are color textures that replace `Ka`, `Kd`, `Ks`.
//! `bump`/`map_bump` (with `-bm` for its scale) is a height map for bump mapping. Statements
//! phongrt does not model (`d`, `Tr`, `illum`, `Ni`, ...) are counted for one warning per file. A value that is not a number is refused only when a
//! mesh uses its material.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::Vec3;

use super::error::{InputError, InputErrorKind, Location};
use super::input_file::{Content, read_input_file};
use super::text_encoding::decode_text;

/// Largest material library read, in bytes.
const MAX_MTL_BYTES: u64 = 64 << 20;

/// The name given to a material whose `newmtl` (or `usemtl`) names nothing.
pub const UNNAMED: &str = "(unnamed)";

/// One material of a library, as written.
#[derive(Clone, Debug, PartialEq)]
pub struct MtlMaterial {
    /// Its name (`newmtl`).
    pub name: String,
    /// `Ka`, `Kd`, `Ks` and `Ns` where given.
    pub ka: Option<Vec3>,
    /// Diffuse reflectance.
    pub kd: Option<Vec3>,
    /// Specular reflectance.
    pub ks: Option<Vec3>,
    /// Specular exponent.
    pub ns: Option<f32>,
    /// `map_Ka`, `map_Kd`, `map_Ks`: the image file (relative to the library) and the line.
    pub maps: [Option<(PathBuf, Location)>; 3],
    /// `bump` or `map_bump`: the height map, its `-bm` scale (1 when not given) and the line.
    pub bump: Option<(PathBuf, f32, Location)>,
    /// The first statement of it that could not be read, for when a mesh uses it.
    pub error: Option<InputError>,
}

/// A material library: its materials by name, and what reading it warned about.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MtlLibrary {
    /// The materials, in file order.
    pub materials: Vec<MtlMaterial>,
    /// Warnings to show when a mesh uses the library.
    pub warnings: Vec<String>,
    /// The digest of the file, part of what a render was made from.
    pub digest: [u8; 16],
}

/// Reads the library at `path`.
pub fn read_library(path: &Path) -> Result<MtlLibrary, InputError> {
    let bytes = read_input_file(
        path,
        "material library",
        MAX_MTL_BYTES,
        InputErrorKind::Mesh,
        Content::Text,
    )?;
    let names_only = |word: &str| {
        word.starts_with('#')
            || word == "newmtl"
            || word.starts_with("map_")
            || word == "bump"
            || word == "disp"
            || word == "decal"
            || word == "refl"
    };
    let (text, reading) = decode_text(&bytes, names_only).map_err(|at| {
        InputError::new(
            InputErrorKind::Mesh,
            path,
            "material library is not text (invalid UTF-8 outside names and comments)",
        )
        .at(Some(at))
    })?;
    let mut library = parse_library(path, &text);
    library.digest = super::input_file::digest(&bytes);
    if let Some(reading) = reading {
        library.warnings.insert(0, reading.warning(path));
    }
    Ok(library)
}

/// Parses library text.
pub fn parse_library(path: &Path, text: &str) -> MtlLibrary {
    let mut library = MtlLibrary::default();
    let mut ignored: BTreeMap<String, usize> = BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        let at = Location {
            line: i + 1,
            column: 1,
        };
        let line = line.trim();
        let Some((keyword, rest)) = split_keyword(line) else {
            continue;
        };
        if keyword.starts_with('#') {
            continue;
        }
        if keyword == "newmtl" {
            let name = if rest.is_empty() {
                library.warnings.push(format!(
                    "{}:{at}: `newmtl` without a name; the material is called `{UNNAMED}`",
                    path.display()
                ));
                UNNAMED.to_string()
            } else {
                rest.to_string()
            };
            library.materials.push(MtlMaterial {
                name,
                ka: None,
                kd: None,
                ks: None,
                ns: None,
                maps: [None, None, None],
                bump: None,
                error: None,
            });
            continue;
        }
        let Some(material) = library.materials.last_mut() else {
            *ignored.entry(keyword.to_string()).or_default() += 1;
            continue;
        };
        let bad = |what: &str| {
            Some(
                InputError::new(
                    InputErrorKind::Mesh,
                    path,
                    format!(
                        "material `{}`: {keyword} {what}, got `{rest}`",
                        material.name
                    ),
                )
                .at(Some(at)),
            )
        };
        let error = match keyword {
            "Ka" | "Kd" | "Ks" => match color(rest) {
                Some(c) => {
                    *match keyword {
                        "Ka" => &mut material.ka,
                        "Kd" => &mut material.kd,
                        _ => &mut material.ks,
                    } = Some(c);
                    None
                }
                None if rest.starts_with("spectral") || rest.starts_with("xyz") => {
                    *ignored
                        .entry(format!(
                            "{keyword} {}",
                            rest.split_whitespace().next().unwrap_or("")
                        ))
                        .or_default() += 1;
                    None
                }
                None => bad("takes one or three finite, non-negative numbers"),
            },
            "map_Ka" | "map_Kd" | "map_Ks" => match map_file(rest) {
                Some(file) => {
                    let slot = ["map_Ka", "map_Kd", "map_Ks"]
                        .iter()
                        .position(|k| *k == keyword)
                        .expect("one of the three");
                    let base = path.parent().unwrap_or(Path::new(""));
                    material.maps[slot] = Some((base.join(file), at));
                    None
                }
                None => bad("names no image file"),
            },
            "bump" | "map_bump" => match map_file(rest) {
                Some(file) => {
                    let words: Vec<&str> = rest.split_whitespace().collect();
                    let scale = words
                        .iter()
                        .position(|w| *w == "-bm")
                        .and_then(|i| words.get(i + 1))
                        .and_then(|w| w.parse::<f32>().ok())
                        .filter(|s| s.is_finite())
                        .unwrap_or(1.0);
                    let base = path.parent().unwrap_or(Path::new(""));
                    material.bump = Some((base.join(file), scale, at));
                    None
                }
                None => bad("names no image file"),
            },
            "Ns" => match rest.parse::<f32>() {
                Ok(p) if p.is_finite() && p >= 0.0 => {
                    material.ns = Some(p);
                    None
                }
                _ => bad("takes one finite, non-negative number"),
            },
            _ => {
                *ignored.entry(keyword.to_string()).or_default() += 1;
                None
            }
        };
        if material.error.is_none() {
            material.error = error;
        }
    }
    if !ignored.is_empty() {
        let total: usize = ignored.values().sum();
        let list: Vec<String> = ignored.iter().map(|(k, n)| format!("{k} ×{n}")).collect();
        library.warnings.push(format!(
            "{}: {total} statement{} phongrt does not model {} ignored: {}",
            path.display(),
            if total == 1 { "" } else { "s" },
            if total == 1 { "was" } else { "were" },
            list.join(", ")
        ));
    }
    library
}

/// The image file of a texture statement: its last word, after options such as `-s 1 1 1`
/// or `-bm 0.5` (file names with spaces are not supported by the format's option syntax).
fn map_file(rest: &str) -> Option<&str> {
    rest.split_whitespace()
        .last()
        .filter(|w| !w.starts_with('-'))
}

/// The keyword of a statement line (trimmed at the start) and the rest, trimmed; `None` for a
/// blank line. OBJ lines are split the same way.
pub(super) fn split_keyword(line: &str) -> Option<(&str, &str)> {
    let keyword = line.split_whitespace().next()?;
    Some((keyword, line[keyword.len()..].trim()))
}

/// `r g b` or `r` (all three channels), finite and non-negative.
fn color(rest: &str) -> Option<Vec3> {
    let values: Vec<f32> = rest
        .split_whitespace()
        .map(|w| w.parse::<f32>().ok().filter(|v| v.is_finite() && *v >= 0.0))
        .collect::<Option<_>>()?;
    match values.as_slice() {
        [v] => Some(Vec3::splat(*v)),
        [r, g, b] => Some(Vec3::new(*r, *g, *b)),
        _ => None,
    }
}

/// The library files an OBJ's `mtllib` statement names, relative to the OBJ's directory `base`:
/// the whole rest of the line when that file exists (names may hold spaces), else each word.
pub fn library_paths(base: &Path, rest: &str) -> Vec<PathBuf> {
    let whole = base.join(rest);
    if whole.exists() || !rest.contains(char::is_whitespace) {
        return vec![whole];
    }
    rest.split_whitespace().map(|w| base.join(w)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phong_coefficients_and_what_is_ignored() {
        let text = "# exported\nnewmtl red\nKa 0.1 0.1 0.1\nKd 0.8 0.1 0.1\nKs 0.5\nNs 32\nd 1\nillum 2\n\nnewmtl \nKd 0 0 1\nd 0.5\nmap_Kd wood.png\n";
        let library = parse_library(Path::new("a.mtl"), text);
        let red = &library.materials[0];
        assert_eq!(red.name, "red");
        assert_eq!(red.ka, Some(Vec3::splat(0.1)));
        assert_eq!(red.kd, Some(Vec3::new(0.8, 0.1, 0.1)));
        assert_eq!(red.ks, Some(Vec3::splat(0.5)));
        assert_eq!(red.ns, Some(32.0));
        assert_eq!(library.materials[1].name, UNNAMED);
        assert_eq!(library.materials[1].kd, Some(Vec3::new(0.0, 0.0, 1.0)));
        let (file, at) = library.materials[1].maps[1].clone().unwrap();
        assert_eq!((file, at.line), (PathBuf::from("wood.png"), 13));
        assert_eq!(
            library.warnings,
            [
                "a.mtl:10:1: `newmtl` without a name; the material is called `(unnamed)`",
                "a.mtl: 3 statements phongrt does not model were ignored: d ×2, illum ×1",
            ]
        );
    }

    #[test]
    fn unreadable_values_are_kept_with_their_line() {
        let library = parse_library(Path::new("a.mtl"), "newmtl x\nKd 1 oops 0\nNs -3\n");
        let error = library.materials[0].error.as_ref().unwrap();
        assert_eq!(error.location, Some(Location { line: 2, column: 1 }));
        assert!(
            error.message.contains("material `x`: Kd takes"),
            "{}",
            error.message
        );
    }
}
