//! Turning parsed scene records into a [`Scene`]: every value checked, with a message that names
//! the field, the value and where it is in the file.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3, Vec3};

use super::description::{
    BumpDescription, ColorDescription, FalloffDescription, LightDescription, MaterialDescription,
    ObjectDescription, SceneDescription, TextureDescription, TransformDescription, Triple,
};
use super::error::{InputError, InputErrorKind, Location, suggestion};
use super::mesh_file::{FaceGroup, MeshData, load_mesh_with};
use super::mtl::MtlLibrary;
use super::obj_materials::{MaterialTable, split_by_material};
use super::source_map::SourceMap;
use super::texture_file::{TextureTable, TextureUse};
use super::transform::{compose, normal_matrix};
use super::{CameraSpec, Film, Scene};
use crate::geometry::{Mesh, Shading, Sphere};
use crate::shade::{ColorMaps, Falloff, Light, Material, SpotCone};

/// Largest image edge, in pixels.
pub const MAX_EDGE: u64 = 16384;
/// Largest number of samples per pixel.
pub const MAX_SAMPLES: u64 = 65536;
/// Largest number of camera rays in one image (width × height × samples).
pub const MAX_CAMERA_RAYS: u64 = 1 << 36;

/// Parses RON text into scene records; syntax errors carry RON's line and column.
pub fn parse(text: &str, path: &Path) -> Result<SceneDescription, InputError> {
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str::<SceneDescription>(text)
        .map_err(|e| {
            let hint = match &e.code {
                ron::Error::NoSuchStructField {
                    expected, found, ..
                } => suggestion(found, expected.iter().copied()),
                ron::Error::NoSuchEnumVariant {
                    expected, found, ..
                } => suggestion(found, expected.iter().copied()),
                _ => String::new(),
            };
            let message = match &e.code {
                ron::Error::IntegerOutOfBounds => {
                    "number out of range: expected a whole number from 0 to 18446744073709551615"
                        .to_string()
                }
                code => code.to_string(),
            };
            InputError::new(InputErrorKind::Syntax, path, format!("{message}{hint}")).at(Some(
                Location {
                    line: e.span.start.line,
                    column: e.span.start.col,
                },
            ))
        })
}

/// The validated `objects` list and the warnings it gave.
struct Objects {
    spheres: Vec<Sphere>,
    meshes: Vec<Mesh>,
    /// For each mesh, its place in `objects` (a mesh split by material has several meshes).
    mesh_objects: Vec<usize>,
    warnings: Vec<String>,
}

/// Checks scene records and builds the [`Scene`].
pub struct Validator<'a> {
    text: &'a str,
    path: &'a Path,
    base: &'a Path,
    map: Option<SourceMap>,
    origin: DVec3,
    /// The digests of the mesh files loaded so far, in order.
    inputs: Vec<u8>,
    /// The textures materials use.
    textures: TextureTable,
}

impl<'a> Validator<'a> {
    /// A validator for the scene text `text` from `path`, with meshes relative to `base`.
    pub fn new(text: &'a str, path: &'a Path, base: &'a Path) -> Self {
        Self {
            text,
            path,
            base,
            map: None,
            origin: DVec3::ZERO,
            inputs: Vec::new(),
            textures: TextureTable::default(),
        }
    }

    /// An error about the value at `field` (a path such as `.objects[2].radius`).
    fn error(&mut self, field: &str, message: impl Into<String>) -> InputError {
        let location = if self.text.is_empty() {
            None
        } else {
            let map = self.map.get_or_insert_with(|| SourceMap::new(self.text));
            map.locate(field)
        };
        InputError::new(InputErrorKind::Invalid, self.path, message.into()).at(location)
    }

    fn finite(&mut self, field: &str, name: &str, v: f64) -> Result<f64, InputError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.error(field, format!("{name} must be a finite number, got {v}")))
        }
    }

    fn triple(&mut self, field: &str, name: &str, t: Triple) -> Result<DVec3, InputError> {
        let v = DVec3::new(t.0, t.1, t.2);
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.error(
                field,
                format!(
                    "{name} must be finite numbers, got ({}, {}, {})",
                    t.0, t.1, t.2
                ),
            ))
        }
    }

    fn color(&mut self, field: &str, name: &str, t: Triple) -> Result<Vec3, InputError> {
        let v = self.triple(field, name, t)?;
        if v.min_element() < 0.0 {
            return Err(self.error(
                field,
                format!(
                    "{name} must not be negative, got ({}, {}, {})",
                    t.0, t.1, t.2
                ),
            ));
        }
        Ok(v.as_vec3())
    }

    fn direction(&mut self, field: &str, name: &str, t: Triple) -> Result<DVec3, InputError> {
        let v = self.triple(field, name, t)?;
        v.try_normalize().ok_or_else(|| {
            self.error(
                field,
                format!(
                    "{name} must not be zero-length, got ({}, {}, {})",
                    t.0, t.1, t.2
                ),
            )
        })
    }

    /// A point of the original world in the shifted, camera-centered one.
    fn point(&mut self, field: &str, name: &str, t: Triple) -> Result<Vec3, InputError> {
        Ok((self.triple(field, name, t)? - self.origin).as_vec3())
    }

    /// Checks everything and loads the meshes.
    pub fn scene(mut self, d: SceneDescription) -> Result<Scene, InputError> {
        let camera = self.camera(&d)?;
        let film = self.film(&d)?;
        let background = match d.background {
            Some(c) => self.color(".background", "background", c)?,
            None => Vec3::ZERO,
        };
        let ambient = match d.ambient {
            Some(c) => self.color(".ambient", "ambient", c)?,
            None => Vec3::ZERO,
        };
        let (mut materials, mut material_names) = self.materials(&d.materials)?;
        let Objects {
            spheres,
            meshes,
            mesh_objects,
            mut warnings,
        } = self.objects(
            &d.objects,
            MaterialTable::new(&mut materials, &mut material_names),
        )?;
        let mut lights = Vec::new();
        for (i, light) in d.lights.iter().enumerate() {
            lights.push(self.light(i, light)?);
        }
        warnings.extend(lights_inside_objects(
            &lights,
            &spheres,
            &meshes,
            &mesh_objects,
            &d.objects,
        ));
        Ok(Scene {
            path: self.path.to_path_buf(),
            camera,
            film,
            background,
            ambient,
            shadows: d.shadows,
            materials,
            material_names,
            spheres,
            meshes,
            lights,
            origin: self.origin,
            warnings,
            inputs: self.inputs_digest(),
            textures: std::mem::take(&mut self.textures.textures),
        })
    }

    /// The hex digest of the scene text's digest followed by its meshes' digests.
    fn inputs_digest(&self) -> String {
        let mut all = super::input_file::digest(self.text.as_bytes()).to_vec();
        all.extend(&self.inputs);
        all.extend(self.textures.digests.iter().flatten());
        super::input_file::digest(&all)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }

    /// The spheres and meshes of the `objects` list, and warnings about them.
    fn objects(
        &mut self,
        objects: &[ObjectDescription],
        mut table: MaterialTable,
    ) -> Result<Objects, InputError> {
        let mut spheres = Vec::new();
        let mut meshes = Vec::new();
        let mut mesh_objects = Vec::new();
        let mut warnings = Vec::new();
        for (i, object) in objects.iter().enumerate() {
            let field = format!(".objects[{i}]");
            match object {
                ObjectDescription::Sphere {
                    center,
                    radius,
                    material,
                } => {
                    let material = self.material_index(&field, material, table.scene_names())?;
                    spheres.push(self.sphere(&field, *center, *radius, material)?);
                }
                ObjectDescription::Mesh {
                    path,
                    material,
                    shading,
                    transform,
                } => {
                    let material = match material {
                        Some(name) => {
                            Some(self.material_index(&field, name, table.scene_names())?)
                        }
                        None => None,
                    };
                    let (mesh, groups, libraries) =
                        self.mesh(&field, path, transform, material.is_none(), &mut warnings)?;
                    let mut mesh = Mesh {
                        material: material.unwrap_or(0),
                        // Smooth when the file has vertex normals, else flat.
                        shading: shading.unwrap_or(if mesh.normals.is_empty() {
                            Shading::Flat
                        } else {
                            Shading::Smooth
                        }),
                        ..mesh
                    };
                    if material.is_some() {
                        self.check_uvs(&field, path, &mut mesh, &table)?;
                        meshes.push(mesh);
                        mesh_objects.push(i);
                        continue;
                    }
                    let file = self.base.join(path);
                    if groups.is_empty() {
                        return Err(self.error(
                            &format!("{field}.path"),
                            format!(
                                "`{path}` has no materials of its own (only OBJ files name .mtl libraries): give the mesh a `material`"
                            ),
                        ));
                    }
                    let parts = table
                        .resolve(
                            &file,
                            &groups,
                            &libraries,
                            &mut self.textures,
                            &mut warnings,
                        )
                        .map_err(|e| self.mesh_error(&field, e))?;
                    if mesh.normals.is_empty() && mesh.shading != Shading::Flat {
                        mesh.compute_vertex_normals();
                    }
                    for mut part in split_by_material(mesh, &parts) {
                        self.check_uvs(&field, path, &mut part, &table)?;
                        meshes.push(part);
                        mesh_objects.push(i);
                    }
                }
            }
        }
        for mesh in &mut meshes {
            if mesh.normals.is_empty() && mesh.shading != Shading::Flat {
                mesh.compute_vertex_normals();
            }
        }
        Ok(Objects {
            spheres,
            meshes,
            mesh_objects,
            warnings,
        })
    }

    /// That `mesh` (the file `path` of the object at `field`) has texture coordinates if its
    /// material has a texture; they are dropped when it has none.
    fn check_uvs(
        &mut self,
        field: &str,
        path: &str,
        mesh: &mut Mesh,
        table: &MaterialTable,
    ) -> Result<(), InputError> {
        let (material, name) = table.material(mesh.material);
        if !material.maps.any() {
            mesh.uvs = Vec::new();
            return Ok(());
        }
        if !mesh.uvs.is_empty() {
            return Ok(());
        }
        let message = format!(
            "`{path}` has no texture coordinates (`vt` in OBJ, `u` and `v` in PLY), but its material `{name}` needs them (for a texture, a bump map or exponent_v)"
        );
        Err(self.error(&format!("{field}.path"), message))
    }

    /// The sphere at `field`, with material index `material`.
    fn sphere(
        &mut self,
        field: &str,
        center: Triple,
        radius: f64,
        material: u32,
    ) -> Result<Sphere, InputError> {
        let center = self.point(&format!("{field}.center"), "sphere center", center)?;
        let r = self.finite(&format!("{field}.radius"), "radius", radius)?;
        if r <= 0.0 || (r as f32) <= 0.0 || !(r as f32).is_finite() {
            return Err(self.error(
                &format!("{field}.radius"),
                format!("sphere radius must be positive, got {radius}"),
            ));
        }
        Ok(Sphere {
            center,
            radius: r as f32,
            material,
        })
    }

    /// The mesh at `field`: its file loaded, transformed into the shifted world, its bad
    /// normals repaired (with a warning in `warnings`).
    #[allow(clippy::type_complexity)]
    fn mesh(
        &mut self,
        field: &str,
        path: &str,
        transform: &[TransformDescription],
        materials: bool,
        warnings: &mut Vec<String>,
    ) -> Result<
        (
            Mesh,
            Vec<FaceGroup>,
            Vec<(PathBuf, Result<MtlLibrary, InputError>)>,
        ),
        InputError,
    > {
        let m = compose(transform)
            .map_err(|(k, message)| self.error(&format!("{field}.transform[{k}]"), message))?;
        let file = self.base.join(path);
        let mut data = load_mesh_with(&file, materials).map_err(|e| self.mesh_error(field, e))?;
        self.inputs.extend(data.digest);
        warnings.append(&mut data.warnings);
        let groups = std::mem::take(&mut data.groups);
        let libraries = std::mem::take(&mut data.libraries);
        for (_, library) in &libraries {
            if let Ok(text) = library.as_ref().map(|l| &l.digest) {
                self.inputs.extend(text);
            }
        }
        let mut mesh = self.place_mesh(data, &m, &file, field)?;
        let bad = mesh.repair_normals();
        if bad > 0 {
            warnings.push(format!(
                "{}: {bad} vertex normals were zero-length or not finite and were recomputed",
                file.display()
            ));
        }
        Ok((mesh, groups, libraries))
    }

    /// A mesh file's error, pointed at from the scene's `path:` field too.
    fn mesh_error(&mut self, field: &str, mut e: InputError) -> InputError {
        let at = self.error(&format!("{field}.path"), "");
        if let Some(l) = at.location {
            e.message = format!(
                "{} (mesh of objects[{}] at {}:{})",
                e.message,
                field.trim_start_matches(".objects[").trim_end_matches(']'),
                self.path.display(),
                l
            );
        }
        e
    }

    fn camera(&mut self, d: &SceneDescription) -> Result<CameraSpec, InputError> {
        let c = &d.camera;
        let position = self.triple(".camera.position", "camera position", c.position)?;
        self.origin = position;
        let look_at = self.triple(".camera.look_at", "camera look_at", c.look_at)?;
        let Some(forward) = (look_at - position).try_normalize() else {
            return Err(self.error(
                ".camera.look_at",
                "camera look_at must differ from the camera position (the view direction is zero-length)",
            ));
        };
        let up = match c.up {
            Some(u) => self.direction(".camera.up", "camera up", u)?,
            None => DVec3::Y,
        };
        if forward.cross(up).length() < 1e-9 {
            return Err(self.error(
                ".camera.up",
                format!(
                    "camera up ({}, {}, {}) is parallel to the view direction from position to look_at",
                    up.x, up.y, up.z
                ),
            ));
        }
        let fov = self.finite(".camera.fov", "fov", c.fov)?;
        if !(fov > 0.0 && fov < 180.0) {
            return Err(self.error(
                ".camera.fov",
                format!("fov must be between 0 and 180 degrees (exclusive), got {fov}"),
            ));
        }
        Ok(CameraSpec {
            position: Vec3::ZERO,
            forward: forward.as_vec3(),
            up: up.as_vec3(),
            fov_degrees: fov as f32,
        })
    }

    fn film(&mut self, d: &SceneDescription) -> Result<Film, InputError> {
        let f = &d.film;
        let samples = f.samples.unwrap_or(1);
        for (field, name, v) in [
            (".film.width", "width", f.width),
            (".film.height", "height", f.height),
            (".film.samples", "samples", samples),
        ] {
            if v == 0 {
                return Err(self.error(field, format!("film {name} must be at least 1, got 0")));
            }
        }
        check_film_limits(f.width, f.height, samples).map_err(|(field, message)| {
            let mut e = self.error(field, message);
            e.kind = InputErrorKind::Limit;
            e
        })?;
        Ok(Film {
            width: f.width as u32,
            height: f.height as u32,
            samples: samples as u32,
        })
    }

    fn materials(
        &mut self,
        materials: &BTreeMap<String, MaterialDescription>,
    ) -> Result<(Vec<Material>, Vec<String>), InputError> {
        let mut list = Vec::new();
        let mut names = Vec::new();
        for (name, m) in materials {
            let field = format!(".materials[\"{name}\"]");
            let mut maps = ColorMaps::default();
            let ka = self.material_color(&field, "ka", m.ka.as_ref(), &mut maps.ka)?;
            let kd = self.material_color(&field, "kd", Some(&m.kd), &mut maps.kd)?;
            let ks = self.material_color(&field, "ks", m.ks.as_ref(), &mut maps.ks)?;
            let exponent = self.finite(
                &format!("{field}.exponent"),
                "exponent",
                m.exponent.unwrap_or(1.0),
            )?;
            if exponent < 0.0 {
                return Err(self.error(
                    &format!("{field}.exponent"),
                    format!("exponent must not be negative, got {exponent}"),
                ));
            }
            if let Some(pv) = m.exponent_v {
                let field = format!("{field}.exponent_v");
                let pv = self.finite(&field, "exponent_v", pv)?;
                if pv < 0.0 {
                    return Err(
                        self.error(&field, format!("exponent_v must not be negative, got {pv}"))
                    );
                }
                maps.exponent_v = Some(pv as f32);
            }
            if let Some(bump) = &m.bump {
                maps.bump = Some(self.bump(&field, bump)?);
            }
            list.push(Material {
                maps,
                ..Material::new(ka, kd, ks, exponent as f32)
            });
            names.push(name.clone());
        }
        Ok((list, names))
    }

    /// The bump map of the material at `field`: its texture (as data) and scale.
    fn bump(&mut self, field: &str, bump: &BumpDescription) -> Result<(u32, f32), InputError> {
        let field = format!("{field}.bump");
        let scale = self.finite(
            &format!("{field}.scale"),
            "bump scale",
            bump.scale.unwrap_or(1.0),
        )?;
        let texture = self.texture(&field, "bump map", &bump.path, TextureUse::Data)?;
        Ok((texture, scale as f32))
    }

    /// The texture at `path` (relative to the scene) for `usage`; an error at `field`, naming
    /// it as `what`, when it cannot be read.
    fn texture(
        &mut self,
        field: &str,
        what: &str,
        path: &str,
        usage: TextureUse,
    ) -> Result<u32, InputError> {
        let file = self.base.join(path);
        self.textures
            .load(&file, usage)
            .map_err(|e| self.error(field, format!("{what} `{path}`: {}", e.message)))
    }

    /// A material's color `name` at `field`: a constant (black when left out), or a texture,
    /// whose index goes to `map` (the constant is then unused).
    fn material_color(
        &mut self,
        field: &str,
        name: &str,
        color: Option<&ColorDescription>,
        map: &mut Option<u32>,
    ) -> Result<Vec3, InputError> {
        let field = format!("{field}.{name}");
        match color {
            None => Ok(Vec3::ZERO),
            Some(ColorDescription::Rgb(t)) => self.color(&field, name, *t),
            Some(ColorDescription::Texture(TextureDescription { path })) => {
                *map = Some(self.texture(&field, "texture", path, TextureUse::Color)?);
                Ok(Vec3::ZERO)
            }
        }
    }

    fn material_index(
        &mut self,
        field: &str,
        name: &str,
        names: &[String],
    ) -> Result<u32, InputError> {
        match names.iter().position(|n| n == name) {
            Some(i) => Ok(i as u32),
            None => {
                let known = if names.is_empty() {
                    "the scene defines no materials".to_string()
                } else {
                    format!(
                        "the scene defines {}",
                        names
                            .iter()
                            .map(|n| format!("`{n}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                };
                let hint = suggestion(name, names.iter().map(String::as_str));
                Err(self.error(
                    &format!("{field}.material"),
                    format!("unknown material `{name}`: {known}{hint}"),
                ))
            }
        }
    }

    /// Transforms mesh data into the shifted world and rounds it to f32.
    fn place_mesh(
        &mut self,
        data: MeshData,
        m: &glam::DMat4,
        file: &Path,
        field: &str,
    ) -> Result<Mesh, InputError> {
        let normal_m: DMat3 = normal_matrix(m);
        let mut positions = Vec::with_capacity(data.positions.len());
        for (i, p) in data.positions.iter().enumerate() {
            let q = m.transform_point3(*p) - self.origin;
            let q32 = q.as_vec3();
            if !q32.is_finite() {
                let e = InputError::new(
                    InputErrorKind::Mesh,
                    file,
                    format!(
                        "vertex {i} is not finite ({}, {}, {}) after transform",
                        p.x, p.y, p.z
                    ),
                );
                return Err(self.mesh_error(field, e));
            }
            positions.push(q32);
        }
        let normals = data
            .normals
            .iter()
            .map(|n| (normal_m * n.as_dvec3()).as_vec3())
            .collect();
        Ok(Mesh {
            positions,
            normals,
            faces: data.faces,
            uvs: data.uvs,
            material: 0,
            shading: Shading::Flat,
        })
    }

    fn falloff(
        &mut self,
        field: &str,
        f: &Option<FalloffDescription>,
    ) -> Result<Falloff, InputError> {
        Ok(match f {
            None => Falloff::None,
            Some(FalloffDescription::InverseSquare) => Falloff::InverseSquare,
            Some(FalloffDescription::Attenuation {
                constant,
                linear,
                quadratic,
            }) => {
                for (name, v) in [
                    ("constant", constant),
                    ("linear", linear),
                    ("quadratic", quadratic),
                ] {
                    let v = self.finite(&format!("{field}.falloff.{name}"), name, *v)?;
                    if v < 0.0 {
                        return Err(self.error(
                            &format!("{field}.falloff.{name}"),
                            format!("attenuation {name} must not be negative, got {v}"),
                        ));
                    }
                }
                if constant + linear + quadratic <= 0.0 {
                    return Err(self.error(
                        &format!("{field}.falloff"),
                        "attenuation constant, linear and quadratic are all zero: the light would be infinitely bright",
                    ));
                }
                Falloff::Attenuation {
                    constant: *constant as f32,
                    linear: *linear as f32,
                    quadratic: *quadratic as f32,
                }
            }
        })
    }

    /// A spot light's `cutoff` and `beam` (`cutoff` when left out), checked, in radians.
    fn spot_angles(
        &mut self,
        field: &str,
        cutoff: f64,
        beam: Option<f64>,
    ) -> Result<(f32, f32), InputError> {
        let f = |name: &str| format!("{field}.{name}");
        let cutoff = self.finite(&f("cutoff"), "cutoff", cutoff)?;
        if !(cutoff > 0.0 && cutoff <= 90.0) {
            return Err(self.error(
                &f("cutoff"),
                format!("spot cutoff must be in (0, 90] degrees, got {cutoff}"),
            ));
        }
        let beam = self.finite(&f("beam"), "beam", beam.unwrap_or(cutoff))?;
        if beam > cutoff {
            return Err(self.error(
                &f("beam"),
                format!("spot beam ({beam}) must not be greater than cutoff ({cutoff})"),
            ));
        }
        if beam < 0.0 {
            return Err(self.error(
                &f("beam"),
                format!("spot beam must not be negative, got {beam}"),
            ));
        }
        Ok((cutoff.to_radians() as f32, beam.to_radians() as f32))
    }

    fn light(&mut self, i: usize, light: &LightDescription) -> Result<Light, InputError> {
        let field = format!(".lights[{i}]");
        let f = |name: &str| format!("{field}.{name}");
        Ok(match light {
            LightDescription::Point {
                position,
                color,
                falloff,
            } => Light::Point {
                position: self.point(&f("position"), "light position", *position)?,
                color: self.color(&f("color"), "light color", *color)?,
                falloff: self.falloff(&field, falloff)?,
            },
            LightDescription::Directional { direction, color } => Light::Directional {
                direction: self
                    .direction(&f("direction"), "light direction", *direction)?
                    .as_vec3(),
                color: self.color(&f("color"), "light color", *color)?,
            },
            LightDescription::Spot {
                position,
                direction,
                color,
                cutoff,
                beam,
                falloff,
            } => {
                let (cutoff, beam) = self.spot_angles(&field, *cutoff, *beam)?;
                Light::Spot {
                    position: self.point(&f("position"), "light position", *position)?,
                    direction: self
                        .direction(&f("direction"), "spot direction", *direction)?
                        .as_vec3(),
                    color: self.color(&f("color"), "light color", *color)?,
                    cone: SpotCone::new(cutoff, beam),
                    falloff: self.falloff(&field, falloff)?,
                }
            }
        })
    }
}

/// Warnings for point and spot lights inside a sphere or a closed mesh: they light only its
/// inside.
fn lights_inside_objects(
    lights: &[Light],
    spheres: &[Sphere],
    meshes: &[Mesh],
    mesh_objects: &[usize],
    objects: &[ObjectDescription],
) -> Vec<String> {
    // Each sphere and mesh object with what to call it; a mesh split by material is tested
    // whole, its parts joined again.
    let sphere_names: Vec<String> = objects
        .iter()
        .enumerate()
        .filter(|(_, o)| matches!(o, ObjectDescription::Sphere { .. }))
        .map(|(i, _)| format!("objects[{i}] (a sphere)"))
        .collect();
    let mut parts_by_object: Vec<(usize, Vec<&Mesh>)> = Vec::new();
    for (mesh, &object) in meshes.iter().zip(mesh_objects) {
        match parts_by_object.last_mut() {
            Some((last, parts)) if *last == object => parts.push(mesh),
            _ => parts_by_object.push((object, vec![mesh])),
        }
    }
    let whole_meshes: Vec<(Cow<Mesh>, String)> = parts_by_object
        .into_iter()
        .map(|(object, parts)| {
            let ObjectDescription::Mesh { path, .. } = &objects[object] else {
                unreachable!("meshes come from Mesh objects")
            };
            let name = format!("objects[{object}] (the closed mesh `{path}`)");
            (joined(&parts), name)
        })
        .collect();
    let mut warnings = Vec::new();
    for (i, light) in lights.iter().enumerate() {
        let (Light::Point { position, .. } | Light::Spot { position, .. }) = *light else {
            continue;
        };
        let in_spheres = spheres
            .iter()
            .zip(&sphere_names)
            .filter(|(s, _)| (position - s.center).length() < s.radius);
        let in_meshes = whole_meshes.iter().filter(|(m, _)| m.encloses(position));
        let inside: Vec<&str> = in_spheres
            .map(|(_, n)| n.as_str())
            .chain(in_meshes.map(|(_, n)| n.as_str()))
            .collect();
        if !inside.is_empty() {
            warnings.push(format!(
                "lights[{i}] is inside {}: it lights only the inside",
                inside.join(" and ")
            ));
        }
    }
    warnings
}

/// The positions and faces of `parts` as one mesh (all `encloses` needs); the one part itself
/// when there is one.
fn joined<'a>(parts: &[&'a Mesh]) -> Cow<'a, Mesh> {
    if let [only] = parts {
        return Cow::Borrowed(*only);
    }
    let mut whole = Mesh::default();
    for part in parts {
        let base = whole.positions.len() as u32;
        whole.positions.extend(&part.positions);
        whole
            .faces
            .extend(part.faces.iter().map(|f| f.map(|i| base + i)));
    }
    Cow::Owned(whole)
}

/// Checks an image size and sample count against the documented limits; on failure names the
/// field and the number it would need.
pub fn check_film_limits(
    width: u64,
    height: u64,
    samples: u64,
) -> Result<(), (&'static str, String)> {
    if width > MAX_EDGE || height > MAX_EDGE {
        let field = if width > MAX_EDGE {
            ".film.width"
        } else {
            ".film.height"
        };
        return Err((
            field,
            format!("film {width}×{height} exceeds the limit of {MAX_EDGE} pixels on a side"),
        ));
    }
    if samples > MAX_SAMPLES {
        return Err((
            ".film.samples",
            format!("{samples} samples per pixel exceeds the limit of {MAX_SAMPLES}"),
        ));
    }
    let rays = width * height * samples;
    if rays > MAX_CAMERA_RAYS {
        return Err((
            ".film.samples",
            format!(
                "{width}×{height} at {samples} samples needs {rays} camera rays; the limit is {MAX_CAMERA_RAYS}"
            ),
        ));
    }
    Ok(())
}
