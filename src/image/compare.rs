//! Image comparison: the error measures that decide whether a render is right, as a user-facing
//! command: `phongrt compare OURS.exr REF.exr [--heatmap FILE.png] [--json]`.
//!
//! | measure | definition |
//! |---|---|
//! | relMSE | mean over pixels and channels of (a − b)² / (b² + 0.01), on linear values |
//! | RMSE | root mean squared difference of linear values |
//! | PSNR | 10·log10(1 / MSE) of the sRGB-encoded values in [0, 1] |
//! | bad pixels | share of pixels where some sRGB channel differs by more than 0.1 |
//! | mean FLIP | NVIDIA ꟻLIP (LDR, on the sRGB images, 67 pixels per degree), averaged |
//!
//! The heatmap is the ꟻLIP error map through the magma color map.

use serde::Serialize;

use super::{Image, byte_table, linear_to_srgb, srgb_to_linear};

/// How far one image is from a reference.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Relative mean squared error.
    pub rel_mse: f64,
    /// Root mean squared error.
    pub rmse: f64,
    /// Peak signal-to-noise ratio of the sRGB images, dB (infinite when equal).
    pub psnr: f64,
    /// Share (0–1) of pixels with an sRGB channel off by more than 0.1.
    pub bad_pixel_share: f64,
    /// Mean ꟻLIP error (0–1).
    pub mean_flip: f64,
    /// Pixels compared.
    pub pixels: usize,
}

/// Threshold on an sRGB channel difference that makes a pixel "bad".
pub const BAD_PIXEL_THRESHOLD: f32 = 0.1;

/// Compares `ours` with `reference`; `None` when their sizes differ.
pub fn compare(ours: &Image, reference: &Image) -> Option<Metrics> {
    if (ours.width, ours.height) != (reference.width, reference.height) {
        return None;
    }
    let (mut rel, mut sq, mut srgb_sq) = (0.0f64, 0.0f64, 0.0f64);
    let mut bad = 0usize;
    for (a, b) in ours.pixels.iter().zip(&reference.pixels) {
        let mut is_bad = false;
        for c in 0..3 {
            let (x, y) = (a[c] as f64, b[c] as f64);
            let d = x - y;
            rel += d * d / (y * y + 0.01);
            sq += d * d;
            let (sx, sy) = (linear_to_srgb(a[c]), linear_to_srgb(b[c]));
            let ds = (sx - sy) as f64;
            srgb_sq += ds * ds;
            is_bad |= (sx - sy).abs() > BAD_PIXEL_THRESHOLD;
        }
        bad += is_bad as usize;
    }
    let n = ours.pixels.len().max(1) as f64;
    let srgb_mse = srgb_sq / (3.0 * n);
    Some(Metrics {
        rel_mse: rel / (3.0 * n),
        rmse: (sq / (3.0 * n)).sqrt(),
        psnr: if srgb_mse > 0.0 {
            10.0 * (1.0 / srgb_mse).log10()
        } else {
            f64::INFINITY
        },
        bad_pixel_share: bad as f64 / n,
        mean_flip: flip_pool(ours, reference).mean() as f64,
        pixels: ours.pixels.len(),
    })
}

fn flip_error_map(ours: &Image, reference: &Image) -> nv_flip::FlipImageFloat {
    let a = nv_flip::FlipImageRgb8::with_data(ours.width, ours.height, &ours.to_srgb8());
    let b =
        nv_flip::FlipImageRgb8::with_data(reference.width, reference.height, &reference.to_srgb8());
    nv_flip::flip(b, a, nv_flip::DEFAULT_PIXELS_PER_DEGREE)
}

fn flip_pool(ours: &Image, reference: &Image) -> nv_flip::FlipPool {
    nv_flip::FlipPool::from_image(&flip_error_map(ours, reference))
}

/// The ꟻLIP error map through the magma color map, as a linear image (so that writing it as
/// PNG gives back the color map's bytes).
pub fn heatmap(ours: &Image, reference: &Image) -> Image {
    let bytes = flip_error_map(ours, reference)
        .apply_color_lut(&nv_flip::magma_lut())
        .to_vec();
    let mut map = Image::new(ours.width, ours.height);
    let linear = byte_table(srgb_to_linear);
    for (p, c) in map.pixels.iter_mut().zip(bytes.chunks_exact(3)) {
        *p = glam::Vec3::new(
            linear[c[0] as usize],
            linear[c[1] as usize],
            linear[c[2] as usize],
        );
    }
    map
}

/// Ours, the reference and the heatmap side by side, for a picture of a comparison.
pub fn side_by_side(ours: &Image, reference: &Image) -> Image {
    let map = heatmap(ours, reference);
    let (w, h) = (ours.width, ours.height);
    let mut out = Image::new(3 * w, h);
    for (k, image) in [ours, reference, &map].into_iter().enumerate() {
        for y in 0..h {
            for x in 0..w {
                out.set(k as u32 * w + x, y, image.get(x, y));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn identical_images_have_zero_error() {
        let mut a = Image::new(16, 16);
        a.set(3, 4, Vec3::new(0.5, 0.2, 0.9));
        let m = compare(&a, &a).unwrap();
        assert_eq!((m.rel_mse, m.rmse, m.bad_pixel_share), (0.0, 0.0, 0.0));
        assert!(m.psnr.is_infinite());
        assert!(m.mean_flip < 1e-6);
    }

    #[test]
    fn known_differences() {
        // Reference 0.1 everywhere, ours 0.2 in one pixel of four, one channel.
        let mut reference = Image::new(2, 2);
        reference.pixels.fill(Vec3::splat(0.1));
        let mut ours = reference.clone();
        ours.set(0, 0, Vec3::new(0.2, 0.1, 0.1));
        let m = compare(&ours, &reference).unwrap();
        let expected_rel = (0.01 / (0.01 + 0.01)) / 12.0;
        assert!((m.rel_mse - expected_rel).abs() < 1e-9, "{}", m.rel_mse);
        assert!((m.rmse - (0.01f64 / 12.0).sqrt()).abs() < 1e-7);
        // sRGB(0.2) − sRGB(0.1) ≈ 0.484 − 0.349 > 0.1: one bad pixel of four.
        assert_eq!(m.bad_pixel_share, 0.25);
        assert!(compare(&ours, &Image::new(3, 2)).is_none());
    }
}
