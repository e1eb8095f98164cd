//! The scene file's records exactly as written, before validation: what serde reads from RON.
//!
//! Numbers are read as f64 so that validation can move the world next to the camera before
//! rounding to f32. Every record denies unknown fields. The whole format:
//!
//! ```ron
//! Scene(
//!     camera: (position: (0.0, 2.0, 7.0), look_at: (0.0, 0.8, 0.0), up: (0.0, 1.0, 0.0), fov: 42.0),
//!     film: (width: 320, height: 240, samples: 16),
//!     background: (0.0, 0.0, 0.0),
//!     ambient: (0.02, 0.02, 0.02),
//!     shadows: true,
//!     materials: { "red": (ka: (1.0, 0.2, 0.2), kd: (0.75, 0.12, 0.1), ks: (0.0, 0.0, 0.0), exponent: 1.0) },
//!     objects: [
//!         Sphere(center: (-1.6, 1.0, 0.0), radius: 1.0, material: "red"),
//!         Mesh(path: "meshes/bunny.ply", material: "red", shading: Smooth,
//!              transform: [Scale((2.0, 2.0, 2.0)), Rotate(axis: (0.0, 1.0, 0.0), degrees: 30.0), Translate((0.0, 0.5, 0.0))]),
//!     ],
//!     lights: [
//!         Point(position: (3.0, 6.0, 4.0), color: (30.0, 30.0, 28.0), falloff: InverseSquare),
//!         Point(position: (-4.0, 3.0, 2.0), color: (0.6, 0.5, 0.4), falloff: Attenuation(constant: 1.0, linear: 0.1, quadratic: 0.01)),
//!         Directional(direction: (-0.4, -1.0, -0.6), color: (0.1, 0.1, 0.1)),
//!         Spot(position: (0.0, 5.5, 1.0), direction: (0.0, -1.0, -0.15), color: (45.0, 40.0, 35.0),
//!              cutoff: 32.0, beam: 22.0, falloff: InverseSquare),
//!     ],
//! )
//! ```
//!
//! | field | meaning | default |
//! |---|---|---|
//! | `camera.fov` | horizontal field of view, degrees, in (0, 180) | required |
//! | `camera.up` | up direction | `(0, 1, 0)` |
//! | `film.samples` | samples per pixel | 1 |
//! | `background`, `ambient` | color of rays that miss; ambient light | black |
//! | `shadows` | trace shadow rays | `true` |
//! | `ka`, `ks`, `exponent` | material ambient, specular, specular exponent | black, black, 1 |
//! | `falloff` | `InverseSquare` or `Attenuation(constant, linear, quadratic)` | none |
//! | `beam` | spot half-angle of full intensity, degrees | equal to `cutoff` |
//! | `shading` | `Flat`, `Smooth` or `Gouraud` | `Smooth` with vertex normals, else `Flat` |
//! | `transform` | `Scale`, `Rotate`, `Translate`, applied in order | identity |

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::geometry::Shading;

/// Three numbers: a point, direction or color.
pub type Triple = (f64, f64, f64);

/// The whole scene file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Scene")]
pub struct SceneDescription {
    /// The pinhole camera.
    pub camera: CameraDescription,
    /// Image size and sampling.
    pub film: FilmDescription,
    /// Color of rays that hit nothing.
    #[serde(default)]
    pub background: Option<Triple>,
    /// Ambient light color.
    #[serde(default)]
    pub ambient: Option<Triple>,
    /// Whether shadow rays are traced.
    #[serde(default = "yes")]
    pub shadows: bool,
    /// Materials by name; a name given twice is an error at its second place.
    #[serde(default, deserialize_with = "unique_material_names")]
    pub materials: BTreeMap<String, MaterialDescription>,
    /// Spheres and meshes.
    #[serde(default)]
    pub objects: Vec<ObjectDescription>,
    /// Lights.
    #[serde(default)]
    pub lights: Vec<LightDescription>,
}

fn yes() -> bool {
    true
}

fn unique_material_names<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> Result<BTreeMap<String, MaterialDescription>, D::Error> {
    unique_names(deserializer, "material")
}

/// A map of `what`s by name whose names must all differ: serde's own map keeps the last of two
/// entries with the same key without a word, and a later reference to the name would then be
/// reported instead of the duplicate.
fn unique_names<'de, D, V>(
    deserializer: D,
    what: &'static str,
) -> Result<BTreeMap<String, V>, D::Error>
where
    D: serde::Deserializer<'de>,
    V: Deserialize<'de>,
{
    struct Names<V>(&'static str, std::marker::PhantomData<V>);
    impl<'de, V: Deserialize<'de>> serde::de::Visitor<'de> for Names<V> {
        type Value = BTreeMap<String, V>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a map of names")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut map: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = BTreeMap::new();
            while let Some(name) = map.next_key::<String>()? {
                if out.contains_key(&name) {
                    return Err(serde::de::Error::custom(format!(
                        "{} `{name}` is defined twice: {} names must be unique",
                        self.0, self.0
                    )));
                }
                let value = map.next_value()?;
                out.insert(name, value);
            }
            Ok(out)
        }
    }
    deserializer.deserialize_map(Names(what, std::marker::PhantomData))
}

/// `camera: (position: .., look_at: .., up: .., fov: ..)`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Camera")]
pub struct CameraDescription {
    /// Eye position.
    pub position: Triple,
    /// Point looked at.
    pub look_at: Triple,
    /// Up direction, +y when left out.
    #[serde(default)]
    pub up: Option<Triple>,
    /// Horizontal field of view in degrees.
    pub fov: f64,
}

/// `film: (width: .., height: .., samples: ..)`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Film")]
pub struct FilmDescription {
    /// Image width in pixels.
    pub width: u64,
    /// Image height in pixels.
    pub height: u64,
    /// Samples per pixel, 1 when left out.
    #[serde(default)]
    pub samples: Option<u64>,
}

/// A material: `(ka: .., kd: .., ks: .., exponent: ..)`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Material")]
pub struct MaterialDescription {
    /// Ambient reflectance, black when left out.
    #[serde(default)]
    pub ka: Option<ColorDescription>,
    /// Diffuse reflectance.
    pub kd: ColorDescription,
    /// Specular reflectance, black when left out.
    #[serde(default)]
    pub ks: Option<ColorDescription>,
    /// Specular exponent, 1 when left out.
    #[serde(default)]
    pub exponent: Option<f64>,
    /// The specular exponent along the surface's v direction, for an anisotropic highlight
    /// (`exponent` is then the one along u); needs texture coordinates on meshes.
    #[serde(default)]
    pub exponent_v: Option<f64>,
    /// A bump map: `Bump(path: "heights.png", scale: 0.02)`.
    #[serde(default)]
    pub bump: Option<BumpDescription>,
}

/// A material color: `(r, g, b)`, or `Texture(path: "wood.png")` (an sRGB image, relative to
/// the scene file).
#[derive(Clone, Debug)]
pub enum ColorDescription {
    /// A constant color.
    Rgb(Triple),
    /// A color map.
    Texture(TextureDescription),
}

/// `Texture(path: "..")`.
#[derive(Clone, Debug)]
pub struct TextureDescription {
    /// The image file, relative to the scene file.
    pub path: String,
}

impl<'de> Deserialize<'de> for ColorDescription {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::{self, IgnoredAny, MapAccess, SeqAccess, Visitor};
        struct Color;
        impl<'de> Visitor<'de> for Color {
            type Value = ColorDescription;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a color (r, g, b) or Texture(path: \"...\")")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let size = &"a tuple of size 3 (r, g, b)";
                let r = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(0, size))?;
                let g = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(1, size))?;
                let b = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(2, size))?;
                if seq.next_element::<IgnoredAny>()?.is_some() {
                    return Err(de::Error::invalid_length(4, size));
                }
                Ok(ColorDescription::Rgb((r, g, b)))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut path = None;
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "path" if path.is_none() => path = Some(map.next_value()?),
                        "path" => return Err(de::Error::duplicate_field("path")),
                        other => return Err(de::Error::unknown_field(other, &["path"])),
                    }
                }
                let path = path.ok_or_else(|| de::Error::missing_field("path"))?;
                Ok(ColorDescription::Texture(TextureDescription { path }))
            }
        }
        deserializer.deserialize_any(Color)
    }
}

/// `Bump(path: "..", scale: ..)`: a height map (taken as stored, not as sRGB), its values in
/// [0, 1] times `scale` (scene units, 1 when left out) along the normal.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Bump")]
pub struct BumpDescription {
    /// The image file, relative to the scene file.
    pub path: String,
    /// Height of a texel value of 1.
    #[serde(default)]
    pub scale: Option<f64>,
}

/// An object in the `objects` list.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Object")]
pub enum ObjectDescription {
    /// `Sphere(center: .., radius: .., material: "..")`.
    Sphere {
        /// Center.
        center: Triple,
        /// Radius, positive.
        radius: f64,
        /// Material name.
        material: String,
    },
    /// `Mesh(path: "..", material: "..", shading: .., transform: [..])`.
    Mesh {
        /// OBJ or PLY file, relative to the scene file.
        path: String,
        /// Material name; without it, an OBJ's own materials (its `.mtl` libraries).
        #[serde(default)]
        material: Option<String>,
        /// Shading mode.
        #[serde(default)]
        shading: Option<Shading>,
        /// Transforms applied in order.
        #[serde(default)]
        transform: Vec<TransformDescription>,
    },
}

/// One step of a mesh transform.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Transform")]
pub enum TransformDescription {
    /// `Scale((x, y, z))`.
    Scale(Triple),
    /// `Rotate(axis: (x, y, z), degrees: a)`, counter-clockwise about the axis.
    Rotate {
        /// Rotation axis.
        axis: Triple,
        /// Angle in degrees.
        degrees: f64,
    },
    /// `Translate((x, y, z))`.
    Translate(Triple),
}

/// Distance falloff: `InverseSquare` or `Attenuation(constant: .., linear: .., quadratic: ..)`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Falloff")]
pub enum FalloffDescription {
    /// 1/d².
    InverseSquare,
    /// 1/(c + l·d + q·d²).
    Attenuation {
        /// Constant term.
        constant: f64,
        /// Linear term.
        linear: f64,
        /// Quadratic term.
        quadratic: f64,
    },
}

/// A light in the `lights` list.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Light")]
pub enum LightDescription {
    /// `Point(position: .., color: .., falloff: ..)`.
    Point {
        /// Position.
        position: Triple,
        /// Color.
        color: Triple,
        /// Falloff, none when left out.
        #[serde(default)]
        falloff: Option<FalloffDescription>,
    },
    /// `Directional(direction: .., color: ..)`; `direction` is where the light travels.
    Directional {
        /// Direction of travel.
        direction: Triple,
        /// Color.
        color: Triple,
    },
    /// `Spot(position: .., direction: .., color: .., cutoff: .., beam: .., falloff: ..)`.
    Spot {
        /// Position.
        position: Triple,
        /// Axis of the cone.
        direction: Triple,
        /// Color.
        color: Triple,
        /// Half-angle in degrees outside which the spot is dark, in (0, 90].
        cutoff: f64,
        /// Half-angle in degrees of full intensity, at most `cutoff`; `cutoff` when left out.
        #[serde(default)]
        beam: Option<f64>,
        /// Falloff, none when left out.
        #[serde(default)]
        falloff: Option<FalloffDescription>,
    },
}
