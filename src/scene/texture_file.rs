//! Reading texture images (PNG, JPEG) for materials: color maps are decoded from sRGB to linear,
//! data maps (heights) are taken as they are. Each file is read once per scene however many
//! materials use it, and its texels count against the free memory like a mesh's.
//!
//! ```ron
//! "wood": (kd: Texture(path: "textures/wood.png"))   // relative to the scene file
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::Vec3;

use super::error::{InputError, InputErrorKind};
use super::input_file::{Content, read_input_file};
use super::mesh_file::available_memory;
use crate::shade::Texture;

/// Largest texture edge, in texels.
pub const MAX_TEXTURE_EDGE: u32 = 16384;

/// How a texture's numbers are meant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum TextureUse {
    /// A color: stored in sRGB, decoded to linear.
    Color,
    /// Data such as heights: taken as stored, scaled to [0, 1].
    Data,
}

/// The textures a scene loads, each once.
#[derive(Debug, Default)]
pub struct TextureTable {
    /// The textures, indexed by materials' maps.
    pub textures: Vec<Texture>,
    /// The digests of their files, in the same order.
    pub digests: Vec<[u8; 16]>,
    loaded: BTreeMap<(PathBuf, TextureUse), u32>,
}

impl TextureTable {
    /// The index of the texture at `path` read for `usage`, reading it the first time.
    pub fn load(&mut self, path: &Path, usage: TextureUse) -> Result<u32, InputError> {
        let key = (path.to_path_buf(), usage);
        if let Some(&i) = self.loaded.get(&key) {
            return Ok(i);
        }
        let (texture, digest) = read_texture_with_digest(path, usage)?;
        self.textures.push(texture);
        self.digests.push(digest);
        let i = (self.textures.len() - 1) as u32;
        self.loaded.insert(key, i);
        Ok(i)
    }
}

fn texture_error(path: &Path, message: impl Into<String>) -> InputError {
    InputError::new(InputErrorKind::Unreadable, path, message)
}

/// Largest texture file read, in bytes.
const MAX_TEXTURE_FILE_BYTES: u64 = 1 << 30;

/// Reads the image at `path` as a texture.
pub fn read_texture(path: &Path, usage: TextureUse) -> Result<Texture, InputError> {
    read_texture_with_digest(path, usage).map(|(t, _)| t)
}

/// [`read_texture`], and the digest of the file.
fn read_texture_with_digest(
    path: &Path,
    usage: TextureUse,
) -> Result<(Texture, [u8; 16]), InputError> {
    let bytes = read_input_file(
        path,
        "texture",
        MAX_TEXTURE_FILE_BYTES,
        InputErrorKind::Unreadable,
        Content::Binary,
    )?;
    let reader = || {
        image::ImageReader::new(std::io::Cursor::new(&bytes))
            .with_guessed_format()
            .map_err(|e| texture_error(path, format!("cannot read texture: {e}")))
    };
    let (width, height) = reader()?.into_dimensions().map_err(|e| {
        texture_error(
            path,
            format!("is not a PNG or JPEG image phongrt can read: {e}"),
        )
    })?;
    if width == 0 || height == 0 || width > MAX_TEXTURE_EDGE || height > MAX_TEXTURE_EDGE {
        return Err(texture_error(
            path,
            format!(
                "texture is {width}×{height}; each side must be 1 to {MAX_TEXTURE_EDGE} texels"
            ),
        ));
    }
    // The decoded image and the linear texels, before either is made.
    let needed = width as u64 * height as u64 * (4 + 12);
    if let Some(free) = available_memory()
        && needed > free / 2
    {
        return Err(InputError::new(
            InputErrorKind::Limit,
            path,
            format!(
                "a {width}×{height} texture needs {} MiB, more than half of the {} MiB free",
                needed >> 20,
                free >> 20
            ),
        ));
    }
    let image = reader()?.decode().map_err(|e| {
        texture_error(
            path,
            format!("is not a PNG or JPEG image phongrt can read: {e}"),
        )
    })?;
    let decode: fn(f32) -> f32 = match usage {
        TextureUse::Color => crate::image::srgb_to_linear,
        TextureUse::Data => |v| v,
    };
    let texels = linear_texels(image, decode);
    let texture = Texture {
        width,
        height,
        texels,
    };
    Ok((texture, super::input_file::digest(&bytes)))
}

/// The texels of `image`, each channel mapped by `decode`. Images of 8 bits go through a table
/// of the 256 values, which gives the same numbers as the float image without a `powf` per
/// channel: RGB and RGBA through `decode(v / 255)`, gray through the image crate's own gray to
/// float conversion of each value (which differs from v / 255 by an ulp for some). Other
/// layouts take the float image.
fn linear_texels(image: image::DynamicImage, decode: fn(f32) -> f32) -> Vec<Vec3> {
    let gray = match image {
        image::DynamicImage::ImageRgb8(image) => return rgb8_texels(&image, decode),
        image::DynamicImage::ImageRgba8(_) => return rgb8_texels(&image.into_rgb8(), decode),
        image::DynamicImage::ImageLuma8(image) => image,
        image::DynamicImage::ImageLumaA8(_) => image.into_luma8(),
        other => return float_texels(&other.into_rgb32f(), decode),
    };
    let ramp = image::GrayImage::from_raw(256, 1, (0..=255).collect())
        .expect("a 256 × 1 ramp holds 256 values");
    let table = float_texels(&image::DynamicImage::ImageLuma8(ramp).into_rgb32f(), decode);
    let mut texels = Vec::with_capacity(gray.pixels().len());
    for p in gray.pixels() {
        texels.push(table[p[0] as usize]);
    }
    texels
}

/// The texels of an 8-bit RGB image, each channel mapped by `decode` through a table.
fn rgb8_texels(image: &image::RgbImage, decode: fn(f32) -> f32) -> Vec<Vec3> {
    let table = crate::image::byte_table(decode);
    let mut texels = Vec::with_capacity(image.pixels().len());
    for p in image.pixels() {
        texels.push(Vec3::new(
            table[p[0] as usize],
            table[p[1] as usize],
            table[p[2] as usize],
        ));
    }
    texels
}

/// The texels of a float RGB image, each channel mapped by `decode`.
fn float_texels(image: &image::Rgb32FImage, decode: fn(f32) -> f32) -> Vec<Vec3> {
    let mut texels = Vec::with_capacity(image.pixels().len());
    for p in image.pixels() {
        texels.push(Vec3::new(decode(p[0]), decode(p[1]), decode(p[2])));
    }
    texels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colors_are_decoded_and_data_is_not() {
        let dir = std::env::temp_dir().join(format!("phongrt-texture-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.png");
        // Row 0 (top): mid gray, white; row 1: black, red.
        let image =
            image::RgbImage::from_raw(2, 2, vec![128, 128, 128, 255, 255, 255, 0, 0, 0, 255, 0, 0])
                .unwrap();
        image.save(&path).unwrap();
        let color = read_texture(&path, TextureUse::Color).unwrap();
        let data = read_texture(&path, TextureUse::Data).unwrap();
        // 50% sRGB gray is 21.6% linear.
        assert!((color.texels[0].x - 0.215_861).abs() < 1e-5);
        assert!((data.texels[0].x - 128.0 / 255.0).abs() < 1e-6);
        assert_eq!(color.texels[3], Vec3::X);
        let mut table = TextureTable::default();
        assert_eq!(table.load(&path, TextureUse::Color).unwrap(), 0);
        assert_eq!(table.load(&path, TextureUse::Data).unwrap(), 1);
        assert_eq!(table.load(&path, TextureUse::Color).unwrap(), 0);
        std::fs::write(&path, "not an image").unwrap();
        assert!(read_texture(&path, TextureUse::Color).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn texels_match_decoding_the_float_image() {
        // Every 8-bit value in each channel, in each 8-bit layout.
        let values: Vec<u8> = (0..=255).collect();
        let rgb: Vec<u8> = values.iter().flat_map(|&v| [v, 255 - v, v / 2]).collect();
        let rgba: Vec<u8> = values
            .iter()
            .flat_map(|&v| [v, 255 - v, v / 3, v])
            .collect();
        let images = [
            image::DynamicImage::ImageLuma8(image::GrayImage::from_raw(256, 1, values).unwrap()),
            image::DynamicImage::ImageRgb8(image::RgbImage::from_raw(256, 1, rgb).unwrap()),
            image::DynamicImage::ImageRgba8(image::RgbaImage::from_raw(256, 1, rgba).unwrap()),
        ];
        let images = images.into_iter().chain([image::DynamicImage::ImageLumaA8(
            image::GrayAlphaImage::from_raw(256, 1, (0..=255).flat_map(|v| [v, 255 - v]).collect())
                .unwrap(),
        )]);
        for image in images {
            for decode in [crate::image::srgb_to_linear as fn(f32) -> f32, |v| v] {
                let table = linear_texels(image.clone(), decode);
                let float = image.to_rgb32f();
                for (t, p) in table.iter().zip(float.pixels()) {
                    let want = Vec3::new(decode(p[0]), decode(p[1]), decode(p[2]));
                    assert_eq!(
                        t.to_array().map(f32::to_bits),
                        want.to_array().map(f32::to_bits),
                        "{:?}",
                        image.color()
                    );
                }
            }
        }
    }
}
