//! Reading images: linear EXR (references, our own renders) and 8-bit sRGB PNG.

use std::path::Path;

use glam::Vec3;

use super::{ExrPart, Image, byte_table, srgb_to_linear};
use crate::scene::{InputError, InputErrorKind};

/// Reads an EXR image that is part of a larger one: its pixels (its data window), where it lies
/// (the display window's size and its first row) and its text attributes.
pub fn read_exr_part(path: &Path) -> Result<(Image, ExrPart), InputError> {
    let exr = read_exr_layer(path)?;
    let display = exr.attributes.display_window.size;
    let layer = &exr.layer_data.attributes;
    let attributes = layer
        .other
        .iter()
        .filter_map(|(name, value)| match value {
            exr::meta::attribute::AttributeValue::Text(text) => {
                Some((name.to_string(), text.to_string()))
            }
            _ => None,
        })
        .collect();
    let part = ExrPart {
        display: (display.width() as u32, display.height() as u32),
        first_row: layer.layer_position.y().max(0) as u32,
        attributes,
    };
    Ok((exr.layer_data.channel_data.pixels, part))
}

/// Reads the first RGB(A) layer of an EXR file as a linear image.
pub fn read_exr(path: &Path) -> Result<Image, InputError> {
    read_exr_layer(path).map(|exr| exr.layer_data.channel_data.pixels)
}

/// The first RGB(A) layer of an EXR file, as exr's image with the file's and the layer's
/// attributes.
type ExrLayer =
    exr::image::Image<exr::image::Layer<exr::image::SpecificChannels<Image, RgbaChannels>>>;

/// The channels exr finds for an RGB(A) layer.
type RgbaChannels = (
    exr::meta::attribute::ChannelDescription,
    exr::meta::attribute::ChannelDescription,
    exr::meta::attribute::ChannelDescription,
    Option<exr::meta::attribute::ChannelDescription>,
);

fn read_exr_layer(path: &Path) -> Result<ExrLayer, InputError> {
    exr::prelude::read_first_rgba_layer_from_file(
        path,
        |resolution, _| Image::new(resolution.width() as u32, resolution.height() as u32),
        |image: &mut Image, position, (r, g, b, _a): (f32, f32, f32, f32)| {
            image.set(position.x() as u32, position.y() as u32, Vec3::new(r, g, b));
        },
    )
    .map_err(|e| {
        InputError::new(
            InputErrorKind::Unreadable,
            path,
            format!("cannot read EXR image: {e}"),
        )
    })
}

/// Reads an image for comparison: linear EXR, or PNG decoded from sRGB to linear.
pub fn read_image(path: &Path) -> Result<Image, InputError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("exr") => read_exr(path),
        Some("png") => {
            let png = image::open(path)
                .map_err(|e| {
                    InputError::new(
                        InputErrorKind::Unreadable,
                        path,
                        format!("cannot read PNG image: {e}"),
                    )
                })?
                .to_rgb8();
            let mut out = Image::new(png.width(), png.height());
            let linear = byte_table(srgb_to_linear);
            for (x, y, p) in png.enumerate_pixels() {
                let c = p.0.map(|v| linear[v as usize]);
                out.set(x, y, Vec3::from_array(c));
            }
            Ok(out)
        }
        _ => Err(InputError::new(
            InputErrorKind::Unreadable,
            path,
            "unknown image extension: expected .exr or .png",
        )),
    }
}
