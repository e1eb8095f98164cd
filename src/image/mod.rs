//! Images: a linear RGB float buffer, its output as PNG (sRGB, clamped) or EXR (linear float),
//! always written to a temporary file and renamed into place so that an existing image is never
//! replaced by a broken one, reading images back, and comparing them ([`compare`]).
//!
//! On the command line: `phongrt render scene.ron -o out.png -o out.exr`.

pub mod compare;
mod input;
mod output;

use glam::Vec3;

pub use input::{read_exr, read_exr_part, read_image};
pub use output::{
    ExrPart, ImageFormat, OutputError, check_output_path, write_exr_part, write_image,
};

/// A linear RGB image, row by row from the top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels, `width * height`, row-major.
    pub pixels: Vec<Vec3>,
}

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![Vec3::ZERO; width as usize * height as usize],
        }
    }

    /// The pixel at column `x`, row `y`.
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Sets the pixel at column `x`, row `y`.
    #[inline]
    pub fn set(&mut self, x: u32, y: u32, value: Vec3) {
        self.pixels[y as usize * self.width as usize + x as usize] = value;
    }

    /// The `count` rows from row `first` on, as an image of their own.
    pub fn rows(mut self, first: u32, count: u32) -> Image {
        if first == 0 && count == self.height {
            return self;
        }
        let w = self.width as usize;
        let pixels = self
            .pixels
            .drain(first as usize * w..(first + count) as usize * w);
        Image {
            width: self.width,
            height: count,
            pixels: pixels.collect(),
        }
    }

    /// 8-bit sRGB bytes, RGB interleaved, values clamped to [0, 1] first.
    pub fn to_srgb8(&self) -> Vec<u8> {
        self.pixels
            .iter()
            .flat_map(|p| {
                p.to_array()
                    .map(|c| (linear_to_srgb(c) * 255.0 + 0.5) as u8)
            })
            .collect()
    }
}

/// The sRGB transfer curve of a linear value, clamped to [0, 1]; NaN maps to 0.
#[inline]
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * libm::powf(c, 1.0 / 2.4) - 0.055
    }
}

/// The inverse of the sRGB transfer curve.
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        libm::powf((c + 0.055) / 1.055, 2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_curve_known_values() {
        assert_eq!(linear_to_srgb(0.0), 0.0);
        assert!((linear_to_srgb(1.0) - 1.0).abs() < 1e-6);
        assert!((linear_to_srgb(0.18) - 0.4614).abs() < 1e-3);
        assert_eq!(linear_to_srgb(7.0), linear_to_srgb(1.0));
        assert_eq!(linear_to_srgb(f32::NAN), 0.0);
        for c in [0.0, 0.001, 0.04, 0.2, 0.5, 1.0] {
            assert!((srgb_to_linear(linear_to_srgb(c)) - c).abs() < 1e-6, "{c}");
        }
    }
}
