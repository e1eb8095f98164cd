//! Scene input: RON parsing, validation, and the mesh files a scene refers to.
//!
//! [`Scene::load`] reads a scene file (see [`description`] for the whole format), checks every
//! value, loads its meshes and returns a [`Scene`] ready for the geometry stage. On the way it
//! moves the world so that the camera sits at the origin, in f64, before rounding to f32: far
//! from the origin f32 cannot even represent the input (an ulp at 1e5 is about 0.008), next to
//! the camera it keeps the precision where the image needs it.
//!
//! ```ron
//! Scene(
//!     camera: (position: (0.0, 1.0, 5.0), look_at: (0.0, 1.0, 0.0), fov: 40.0),
//!     film: (width: 320, height: 240, samples: 4),
//!     materials: { "red": (kd: (0.8, 0.1, 0.1)) },
//!     objects: [ Sphere(center: (0.0, 1.0, 0.0), radius: 1.0, material: "red") ],
//!     lights: [ Point(position: (3.0, 5.0, 4.0), color: (40.0, 40.0, 40.0), falloff: InverseSquare) ],
//! )
//! ```

pub mod description;
mod error;
mod input_file;
pub mod mesh_file;
pub mod mtl;
mod obj_materials;
mod ply_payload;
pub mod procedural;
mod source_map;
mod text_encoding;
pub mod texture_file;
pub mod transform;
mod validate;

use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3};

pub use error::{InputError, InputErrorKind, Location, suggestion};
pub use source_map::SourceMap;
pub use validate::{
    MAX_CAMERA_RAYS, MAX_EDGE, MAX_SAMPLES, check_film_limits, parse as parse_description,
};

use crate::geometry::{Mesh, Sphere};
use crate::shade::{Light, Material};

/// The scene compiled into the binary, rendered by `phongrt` with no arguments; the same text
/// as `scenes/default.ron`.
pub const DEFAULT_SCENE: &str = include_str!("../../scenes/default.ron");

/// Largest scene file read, in bytes.
pub const MAX_SCENE_FILE_BYTES: u64 = 64 << 20;

/// The pinhole camera, in the shifted world where it sits at the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSpec {
    /// Eye position (the origin, unless a front end places the camera itself).
    pub position: Vec3,
    /// Unit viewing direction.
    pub forward: Vec3,
    /// Unit up direction as given (not yet orthogonalised).
    pub up: Vec3,
    /// Horizontal field of view, degrees.
    pub fov_degrees: f32,
}

/// Image size and sampling.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Samples per pixel.
    pub samples: u32,
}

/// A validated scene, ready for the geometry stage.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The scene file, for messages.
    pub path: PathBuf,
    /// The camera.
    pub camera: CameraSpec,
    /// Image size and sampling.
    pub film: Film,
    /// Color of rays that hit nothing.
    pub background: Vec3,
    /// Ambient light.
    pub ambient: Vec3,
    /// Whether shadow rays are traced.
    pub shadows: bool,
    /// Materials, indexed by the objects.
    pub materials: Vec<Material>,
    /// Material names, in the same order.
    pub material_names: Vec<String>,
    /// Spheres.
    pub spheres: Vec<Sphere>,
    /// Meshes, in world space with the normals the shader uses.
    pub meshes: Vec<Mesh>,
    /// Lights.
    pub lights: Vec<Light>,
    /// Where the original world's origin moved to: original = shifted + `origin`.
    pub origin: DVec3,
    /// Recoverable problems found while loading, for the user to see.
    pub warnings: Vec<String>,
    /// A 128-bit digest (XXH3), in hex, of the scene text and the files of every mesh it loads: what a render
    /// of it was made from.
    pub inputs: String,
    /// The textures materials' maps index.
    pub textures: Vec<crate::shade::Texture>,
}

impl Scene {
    /// Reads, validates and loads the scene file at `path`, with its meshes.
    pub fn load(path: &Path) -> Result<Scene, InputError> {
        let bytes = input_file::read_input_file(
            path,
            "scene",
            MAX_SCENE_FILE_BYTES,
            InputErrorKind::Unreadable,
            input_file::Content::Text,
        )?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let at = input_file::location_of(e.as_bytes(), e.utf8_error().valid_up_to());
            InputError::new(InputErrorKind::Syntax, path, "scene file is not UTF-8 text")
                .at(Some(at))
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_ron(&text, path, base)
    }

    /// Parses and validates scene text; `path` names it in messages and `base` is the folder
    /// that mesh paths are relative to.
    pub fn from_ron(text: &str, path: &Path, base: &Path) -> Result<Scene, InputError> {
        let text = input_file::without_bom(text);
        let description = validate::parse(text, path)?;
        validate::Validator::new(text, path, base).scene(description)
    }

    /// Validates scene records built or changed in code (tests move and scale whole scenes this
    /// way); `path` names the scene in messages and `base` is the folder mesh paths are relative
    /// to. Messages carry no line numbers, since there is no text.
    pub fn from_description(
        description: description::SceneDescription,
        path: &Path,
        base: &Path,
    ) -> Result<Scene, InputError> {
        validate::Validator::new("", path, base).scene(description)
    }

    /// The embedded default scene.
    pub fn default_scene() -> Scene {
        Self::from_ron(
            DEFAULT_SCENE,
            Path::new("scenes/default.ron"),
            Path::new("scenes"),
        )
        .expect("the embedded default scene is valid (checked by a test)")
    }

    /// Every triangle in the scene's meshes.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.faces.len()).sum()
    }
}
