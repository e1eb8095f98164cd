//! Export to Mitsuba 3: `phongrt export-mitsuba SCENE.ron -o DIR/` writes `DIR/scene.xml` and the
//! meshes it needs (`DIR/meshes/*.ply`, with exactly the positions and normals phongrt shades
//! with), describing the same image for Mitsuba's `direct` integrator.
//!
//! Mitsuba's lights are radiometric, so intensities are scaled by π: a `Point` with
//! `InverseSquare` falloff becomes a `point` emitter of intensity π·color, `Directional` a
//! `directional` emitter of irradiance π·color, `Spot` a `spot` of intensity π·color with
//! `cutoff_angle` = cutoff and `beam_width` = beam. Materials with ks = 0 become `diffuse` with
//! reflectance kd; others use the `phongrt` BSDF that `reference/mitsuba_render.py` registers,
//! whose `eval` is (kd·cosθ_o + ks·max(reflect(wi)·wo, 0)^exponent)/π. Every BSDF is wrapped in
//! `twosided`. The world is exported as phongrt holds it, moved so the camera is at the origin.
//!
//! What Mitsuba cannot express is refused with a message naming it: lights with no falloff or
//! `Attenuation` falloff, ambient light, a background color (in Mitsuba it would light the
//! scene), and `Gouraud` meshes.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::geometry::{Mesh, Shading, Sphere};
use crate::scene::Scene;
use crate::shade::{Falloff, Light, Material};

/// Why a scene cannot be exported, or the export could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The scene uses something Mitsuba 3 has no equivalent of.
    #[error("{file}: cannot export to Mitsuba: {what}")]
    Unsupported {
        /// The scene file.
        file: PathBuf,
        /// What, by name.
        what: String,
    },
    /// Writing the files failed.
    #[error("{path}: cannot write: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

fn v3(v: Vec3) -> String {
    format!("{:?}, {:?}, {:?}", v.x, v.y, v.z)
}

fn rgb(name: &str, c: Vec3) -> String {
    format!("<rgb name=\"{name}\" value=\"{}\"/>", v3(c))
}

/// Checks that every part of `scene` has a Mitsuba equivalent.
pub fn check_exportable(scene: &Scene) -> Result<(), ExportError> {
    let unsupported = |what: String| ExportError::Unsupported {
        file: scene.path.clone(),
        what,
    };
    for (i, light) in scene.lights.iter().enumerate() {
        let (kind, falloff) = match light {
            Light::Point { falloff, .. } => ("Point", *falloff),
            Light::Spot { falloff, .. } => ("Spot", *falloff),
            Light::Directional { .. } => continue,
        };
        match falloff {
            Falloff::InverseSquare => {}
            Falloff::None => {
                return Err(unsupported(format!(
                    "lights[{i}] ({kind}) has no falloff; Mitsuba's {} emitter always falls off as 1/d² (use falloff: InverseSquare)",
                    kind.to_lowercase()
                )));
            }
            Falloff::Attenuation { .. } => {
                return Err(unsupported(format!(
                    "lights[{i}] ({kind}) has Attenuation falloff, which Mitsuba cannot express (use falloff: InverseSquare)"
                )));
            }
        }
    }
    let uses_ambient = scene.ambient != Vec3::ZERO
        && scene
            .materials
            .iter()
            .any(|m| m.ka != Vec3::ZERO || m.maps.ka.is_some());
    if uses_ambient {
        return Err(unsupported(format!(
            "ambient light ({}) has no Mitsuba equivalent",
            v3(scene.ambient)
        )));
    }
    if scene.background != Vec3::ZERO {
        return Err(unsupported(format!(
            "background ({}) has no Mitsuba equivalent that would not also light the scene",
            v3(scene.background)
        )));
    }
    if let Some(i) = scene.materials.iter().position(|m| m.maps.bump.is_some()) {
        return Err(unsupported(format!(
            "material `{}` has a bump map, which Mitsuba's bumpmap BSDF does not evaluate the same way",
            scene.material_names[i]
        )));
    }
    for (i, mesh) in scene.meshes.iter().enumerate() {
        if mesh.shading == Shading::Gouraud {
            return Err(unsupported(format!(
                "objects: mesh {i} uses Gouraud shading, which Mitsuba cannot express"
            )));
        }
    }
    Ok(())
}

/// Writes `scene` as `dir/scene.xml` plus `dir/meshes/mesh_N.ply`; returns the XML's path.
pub fn export_mitsuba(scene: &Scene, dir: &Path) -> Result<PathBuf, ExportError> {
    check_exportable(scene)?;
    let write_error = |path: &Path, e: std::io::Error| ExportError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let meshes_dir = dir.join("meshes");
    std::fs::create_dir_all(&meshes_dir).map_err(|e| write_error(&meshes_dir, e))?;
    let mut xml = format!(
        "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<!-- Exported by phongrt from {} -->\n<scene version=\"3.0.0\">\n",
        scene.path.display()
    );
    xml.push_str(&integrator_and_sensor(scene));
    if !scene.textures.is_empty() {
        let textures_dir = dir.join("textures");
        std::fs::create_dir_all(&textures_dir).map_err(|e| write_error(&textures_dir, e))?;
        for (i, t) in scene.textures.iter().enumerate() {
            // Linear EXR: Mitsuba reads exactly the texels phongrt filters.
            let image = crate::image::Image {
                width: t.width,
                height: t.height,
                pixels: t.texels.clone(),
            };
            let file = textures_dir.join(format!("texture_{i}.exr"));
            crate::image::write_image(&image, &file, crate::image::ImageFormat::Exr).map_err(
                |e| ExportError::Write {
                    path: file.clone(),
                    message: e.to_string(),
                },
            )?;
        }
    }
    for (i, m) in scene.materials.iter().enumerate() {
        xml.push_str(&material(i, &scene.material_names[i], m));
    }
    for s in &scene.spheres {
        let textured = scene.materials[s.material as usize].maps.any();
        xml.push_str(&sphere(s, textured));
    }
    for (i, mesh) in scene.meshes.iter().enumerate() {
        let file = meshes_dir.join(format!("mesh_{i}.ply"));
        let normals: &[Vec3] = if mesh.shading == Shading::Flat {
            &[]
        } else {
            &mesh.normals
        };
        // Mitsuba's bitmap puts v = 0 at the image's top row, phongrt (and OBJ) at the bottom.
        let uvs: Vec<glam::Vec2> = mesh
            .uvs
            .iter()
            .map(|t| glam::Vec2::new(t.x, 1.0 - t.y))
            .collect();
        super::write_ply_with_uvs(&file, &mesh.positions, normals, &uvs, &mesh.faces)
            .map_err(|e| write_error(&file, e))?;
        xml.push_str(&ply_shape(i, mesh));
    }
    for (i, light) in scene.lights.iter().enumerate() {
        let _ = writeln!(xml, "  {}", emitter(i, light));
    }
    xml.push_str("</scene>\n");
    let path = dir.join("scene.xml");
    std::fs::write(&path, xml).map_err(|e| write_error(&path, e))?;
    Ok(path)
}

/// The `direct` integrator (one emitter sample, no BSDF sample) and the perspective sensor.
fn integrator_and_sensor(scene: &Scene) -> String {
    let (film, cam) = (scene.film, scene.camera);
    let target = cam.position + cam.forward;
    format!(
        "  <integrator type=\"direct\">\n    <integer name=\"emitter_samples\" value=\"1\"/>\n    <integer name=\"bsdf_samples\" value=\"0\"/>\n  </integrator>\n  <sensor type=\"perspective\">\n    <string name=\"fov_axis\" value=\"x\"/>\n    <float name=\"fov\" value=\"{:?}\"/>\n    <transform name=\"to_world\">\n      <lookat origin=\"{}\" target=\"{}\" up=\"{}\"/>\n    </transform>\n    <sampler type=\"independent\">\n      <integer name=\"sample_count\" value=\"{}\"/>\n    </sampler>\n    <film type=\"hdrfilm\">\n      <integer name=\"width\" value=\"{}\"/>\n      <integer name=\"height\" value=\"{}\"/>\n      <string name=\"pixel_format\" value=\"rgb\"/>\n      <string name=\"component_format\" value=\"float32\"/>\n      <rfilter type=\"box\"/>\n    </film>\n  </sensor>\n",
        cam.fov_degrees,
        v3(cam.position),
        v3(target),
        v3(cam.up),
        film.samples,
        film.width,
        film.height
    )
}

/// Material `index` (named `name`): `diffuse` without a specular lobe, else the `phongrt` BSDF;
/// two-sided either way.
fn material(index: usize, name: &str, m: &Material) -> String {
    let color = |name: &str, map: Option<u32>, constant: Vec3| match map {
        Some(t) => format!(
            "<texture type=\"bitmap\" name=\"{name}\">\n        <string name=\"filename\" value=\"textures/texture_{t}.exr\"/>\n        <boolean name=\"raw\" value=\"true\"/>\n        <string name=\"filter_type\" value=\"bilinear\"/>\n        <string name=\"wrap_mode\" value=\"repeat\"/>\n      </texture>"
        ),
        None => rgb(name, constant),
    };
    let inner = if m.has_specular() || m.maps.ks.is_some() {
        // Anisotropic: the exponent along Mitsuba's shading frame's s axis (∂p/∂u) is
        // `exponent`, along t `exponent_v`.
        let exponent_v = m.maps.exponent_v.unwrap_or(m.exponent);
        format!(
            "<bsdf type=\"phongrt\">\n      {}\n      {}\n      <float name=\"exponent\" value=\"{:?}\"/>\n      <float name=\"exponent_v\" value=\"{:?}\"/>\n    </bsdf>",
            color("kd", m.maps.kd, m.kd),
            color("ks", m.maps.ks, m.ks),
            m.exponent,
            exponent_v
        )
    } else {
        format!(
            "<bsdf type=\"diffuse\">\n      {}\n    </bsdf>",
            color("reflectance", m.maps.kd, m.kd)
        )
    };
    format!(
        "  <!-- material \"{}\" -->\n  <bsdf type=\"twosided\" id=\"material_{index}\">\n    {inner}\n  </bsdf>\n",
        name.replace("--", "- -")
    )
}

/// A sphere; a textured one is placed by a `to_world` that turns Mitsuba's z axis (its
/// poles) to +y and its y axis to −z, which gives phongrt's latitude-longitude mapping.
fn sphere(s: &Sphere, textured: bool) -> String {
    if textured {
        let (c, r) = (s.center, s.radius);
        return format!(
            "  <shape type=\"sphere\">\n    <transform name=\"to_world\">\n      <matrix value=\"{r:?} 0 0 {:?} 0 0 {r:?} {:?} 0 {:?} 0 {:?} 0 0 0 1\"/>\n    </transform>\n    <ref id=\"material_{}\"/>\n  </shape>\n",
            c.x, c.y, -r, c.z, s.material
        );
    }
    format!(
        "  <shape type=\"sphere\">\n    <point name=\"center\" value=\"{}\"/>\n    <float name=\"radius\" value=\"{:?}\"/>\n    <ref id=\"material_{}\"/>\n  </shape>\n",
        v3(s.center),
        s.radius,
        s.material
    )
}

/// Mesh `index`, whose PLY file is `meshes/mesh_{index}.ply`.
fn ply_shape(index: usize, mesh: &Mesh) -> String {
    format!(
        "  <shape type=\"ply\">\n    <string name=\"filename\" value=\"meshes/mesh_{index}.ply\"/>\n    <boolean name=\"face_normals\" value=\"{}\"/>\n    <ref id=\"material_{}\"/>\n  </shape>\n",
        mesh.shading == Shading::Flat,
        mesh.material
    )
}

/// Light `index` as an emitter, its intensity scaled by π.
fn emitter(index: usize, light: &Light) -> String {
    let pi = std::f32::consts::PI;
    match *light {
        Light::Point {
            position, color, ..
        } => format!(
            "<emitter type=\"point\" id=\"light_{index}\">\n    <point name=\"position\" value=\"{}\"/>\n    {}\n  </emitter>",
            v3(position),
            rgb("intensity", pi * color)
        ),
        Light::Directional { direction, color } => format!(
            "<emitter type=\"directional\" id=\"light_{index}\">\n    <vector name=\"direction\" value=\"{}\"/>\n    {}\n  </emitter>",
            v3(direction),
            rgb("irradiance", pi * color)
        ),
        Light::Spot {
            position,
            direction,
            color,
            cone,
            ..
        } => {
            let up = if direction.x.abs() < 0.9 {
                Vec3::X
            } else {
                Vec3::Y
            };
            format!(
                "<emitter type=\"spot\" id=\"light_{index}\">\n    <transform name=\"to_world\">\n      <lookat origin=\"{}\" target=\"{}\" up=\"{}\"/>\n    </transform>\n    {}\n    <float name=\"cutoff_angle\" value=\"{:?}\"/>\n    <float name=\"beam_width\" value=\"{:?}\"/>\n  </emitter>",
                v3(position),
                v3(position + direction),
                v3(up),
                rgb("intensity", pi * color),
                cone.cutoff().to_degrees(),
                cone.beam().to_degrees()
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(lights: &str, extra: &str) -> Result<Scene, crate::scene::InputError> {
        Scene::from_ron(
            &format!(
                "Scene(camera: (position: (0.0, 0.0, 5.0), look_at: (0.0, 0.0, 0.0), fov: 30.0),
                       film: (width: 8, height: 8), {extra}
                       materials: {{ \"m\": (kd: (0.5, 0.5, 0.5), ks: (0.1, 0.1, 0.1), exponent: 5.0) }},
                       objects: [ Sphere(center: (0.0, 0.0, 0.0), radius: 1.0, material: \"m\") ],
                       lights: [ {lights} ])"
            ),
            Path::new("t.ron"),
            Path::new("."),
        )
    }

    #[test]
    fn refuses_what_mitsuba_cannot_express_naming_it() {
        let refusal = |lights: &str| {
            let scene = scene(lights, "").unwrap();
            check_exportable(&scene).unwrap_err().to_string()
        };
        let e = refusal("Point(position: (0.0, 2.0, 0.0), color: (1.0, 1.0, 1.0))");
        assert!(
            e.contains("lights[0] (Point)") && e.contains("no falloff"),
            "{e}"
        );
        let e = refusal(
            "Spot(position: (0.0, 2.0, 0.0), direction: (0.0, -1.0, 0.0), color: (1.0, 1.0, 1.0), cutoff: 20.0, falloff: Attenuation(constant: 1.0, linear: 0.0, quadratic: 1.0))",
        );
        assert!(
            e.contains("lights[0] (Spot)") && e.contains("Attenuation"),
            "{e}"
        );
        let ok = scene(
            "Directional(direction: (0.0, -1.0, 0.0), color: (1.0, 1.0, 1.0))",
            "ambient: (0.1, 0.1, 0.1),",
        )
        .unwrap();
        assert!(
            check_exportable(&ok).is_ok(),
            "ambient with ka = 0 contributes nothing"
        );
    }

    #[test]
    fn intensities_are_scaled_by_pi() {
        let s = scene(
            "Point(position: (0.0, 2.0, 0.0), color: (1.0, 2.0, 0.5), falloff: InverseSquare)",
            "",
        )
        .unwrap();
        let dir = std::env::temp_dir().join(format!("phongrt-mitsuba-{}", std::process::id()));
        let xml = std::fs::read_to_string(export_mitsuba(&s, &dir).unwrap()).unwrap();
        let pi = std::f32::consts::PI;
        let expected = format!("value=\"{:?}, {:?}, {:?}\"", pi, 2.0 * pi, 0.5 * pi);
        assert!(xml.contains(&expected), "{xml}");
        assert!(xml.contains("type=\"phongrt\""));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
