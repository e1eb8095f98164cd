//! Adaptive sampling: one ray through every pixel center, then more samples only where the
//! centers show an edge (see [`super::Sampling::Adaptive`]).
//!
//! A pixel is refined when one of its 8 neighbors saw a different object, or when its center
//! is not close to the mean of two opposite neighbors (horizontally, vertically or diagonally):
//! a second difference, which is what separates a pixel's box-filtered value from its center
//! value (about (f_xx + f_yy)/24 in pixel units), so linear gradients are never refined and
//! edges and shadow boundaries always are. Border pixels have no neighbor beyond the image, so
//! the first pass also traces one probe at the middle of each outer side.

use glam::Vec3;

use super::sampler::SAMPLE_LANES;
use super::tiles::{Runner, Tile};
use super::{Integrator, RayCounts, RenderError, TileResult, TileScratch};
use crate::geometry::PACKET;
use crate::image::Image;
use crate::simd::Kernels;

use super::blocks::TileBundles;

/// Relative spread of a refined pixel's first half of samples above which it gets the second
/// half: `max − min > 0.5 · (max + 0.1)` in some channel, as where an edge meets a dark
/// background.
const HIGH_CONTRAST: f32 = 0.5;

/// What the adaptive passes are asked for.
pub(super) struct Pass {
    /// The refinement threshold.
    pub threshold: f32,
    /// The film rows whose pixels are wanted.
    pub rows: std::ops::Range<u32>,
    /// The first film row the tiles cover (the row above `rows`, when there is one).
    pub first_traced: u32,
}

/// Both adaptive passes over `tiles` (the rows asked for and one more above and below where the
/// film has them); writes the first pass's pixels into `image` (whose first row is the first
/// traced row) and its rays into `rays`, and returns the second pass's tiles.
pub(super) fn render(
    integrator: &Integrator,
    runner: &Runner,
    tiles: &[Tile],
    pass: &Pass,
    image: &mut Image,
    rays: &mut RayCounts,
) -> Result<Vec<TileResult>, RenderError> {
    let width = integrator.scene.film.width;
    let threshold = pass.threshold;
    let mut first = runner.run(tiles, |_, tile| {
        integrator.dispatch(tile, super::Pass::Centers { threshold })
    })?;
    // The second pass reuses the first's bundles, tile by tile.
    let bundles: Vec<Option<TileBundles>> = first.iter_mut().map(|r| r.bundles.take()).collect();
    let mut objects = vec![0u32; image.pixels.len()];
    let mut border_edges = vec![false; image.pixels.len()];
    let at = |x: u32, y: u32| ((y - pass.first_traced) * width + x) as usize;
    for (tile, result) in tiles.iter().zip(first) {
        *rays += result.rays;
        for &(x, y) in &result.border_edges {
            border_edges[at(x, y)] = true;
        }
        tile.paste(image, pass.first_traced, &result.pixels);
        tile.paste_rows(&mut objects, width, pass.first_traced, &result.objects);
    }
    let centers = Centers {
        image,
        objects: &objects,
        border_edges: &border_edges,
    };
    runner.run(tiles, |index, tile| {
        let refine = super::Pass::Refine {
            pass,
            centers: &centers,
            bundles: bundles[index].as_ref(),
        };
        integrator.dispatch(tile, refine)
    })
}

/// The first pass over the traced rows: pixel-center colors and objects. Its image's rows are
/// the traced rows; where it ends, the film ends or lies outside the rows asked for.
pub(super) struct Centers<'a> {
    image: &'a Image,
    objects: &'a [u32],
    /// Border pixels whose probe beyond the image edge saw another object or color.
    border_edges: &'a [bool],
}

impl Centers<'_> {
    /// Whether pixel (`x`, `y`) needs more than its center sample (see the module docs).
    #[inline(always)]
    fn need_refinement(&self, x: usize, y: usize, threshold: f32) -> bool {
        let (w, h) = (self.image.width as usize, self.image.height as usize);
        let here = y * w + x;
        if self.border_edges[here] {
            return true;
        }
        // The neighbor at (dx, dy) of a border pixel; one beyond the image counts as the pixel
        // itself (same object, same color). Inside the image no bounds need checking.
        let interior = x > 0 && y > 0 && x + 1 < w && y + 1 < h;
        let at = |dx: isize, dy: isize| -> usize {
            let (nx, ny) = (x as isize + dx, y as isize + dy);
            if nx < 0 || ny < 0 || nx >= w as isize || ny >= h as isize {
                here
            } else {
                ny as usize * w + nx as usize
            }
        };
        // The 8 neighbors row by row: above (left, middle, right), left, right, below.
        let around = if interior {
            [
                here - w - 1,
                here - w,
                here - w + 1,
                here - 1,
                here + 1,
                here + w - 1,
                here + w,
                here + w + 1,
            ]
        } else {
            [
                at(-1, -1),
                at(0, -1),
                at(1, -1),
                at(-1, 0),
                at(1, 0),
                at(-1, 1),
                at(0, 1),
                at(1, 1),
            ]
        };
        let object = self.objects[here];
        let mut other_object = false;
        for n in around {
            other_object |= self.objects[n] != object;
        }
        if other_object {
            return true;
        }
        // Opposite neighbors: horizontally, vertically and along both diagonals.
        let pixels = &self.image.pixels;
        let color = pixels[here];
        for (a, b) in [(3, 4), (1, 6), (0, 7), (5, 2)] {
            let mean = 0.5 * (pixels[around[a]] + pixels[around[b]]);
            if colors_differ(color, mean, threshold) {
                return true;
            }
        }
        false
    }
}

/// Whether two colors disagree by more than `threshold`, relative to `max(a, b) + 0.1` per
/// channel (the same 0.1 floor as relMSE's `b² + 0.01`).
#[inline(always)]
pub fn colors_differ(a: Vec3, b: Vec3, threshold: f32) -> bool {
    (a - b)
        .abs()
        .cmpgt(threshold * (a.max(b) + Vec3::splat(0.1)))
        .any()
}

/// Pass 1: one sample at each pixel center and the object it hit, and for border pixels a probe
/// at the middle of each outer side.
#[inline(always)]
pub(super) fn center_tile<K: Kernels>(
    integrator: &Integrator<K>,
    tile: &Tile,
    threshold: f32,
    scratch: &mut TileScratch,
) -> TileResult {
    let film = integrator.scene.film;
    let mut rays = RayCounts::default();
    let n = tile.pixel_count();
    let (mut pixels, mut objects) = (vec![Vec3::ZERO; n], vec![0; n]);
    let mut border_edges = Vec::new();
    let bundles = TileBundles::new(integrator, tile);
    let mut centers = Vec::with_capacity(n);
    // Sample 0 of 1 is the pixel's center.
    bundles.camera_rays(&integrator.camera, 0, 1, &mut centers);
    let mut by_block = vec![(Vec3::ZERO, 0); n];
    bundles.colors(
        integrator,
        &centers,
        &mut by_block,
        &mut rays,
        (&mut scratch.shading, &mut scratch.lanes),
    );
    for (&(color, object), &at) in by_block.iter().zip(bundles.order()) {
        (pixels[at as usize], objects[at as usize]) = (color, object);
    }
    for (i, (x, y)) in tile.pixels().enumerate() {
        let (color, object) = (pixels[i], objects[i]);
        // Only pixels on the film's border have outer sides.
        if x > 0 && y > 0 && x + 1 < film.width && y + 1 < film.height {
            continue;
        }
        let bundle = bundles.at(x, y);
        let outer_sides = [
            (x == 0, (0.0, 0.5)),
            (x + 1 == film.width, (1.0, 0.5)),
            (y == 0, (0.5, 0.0)),
            (y + 1 == film.height, (0.5, 1.0)),
        ];
        for (outer, (u, v)) in outer_sides {
            if !outer {
                continue;
            }
            let probe = integrator.camera.ray(x as f32 + u, y as f32 + v);
            let (probe_color, probe_object) = integrator.trace_object(&probe, bundle, &mut rays);
            if probe_object != object || colors_differ(probe_color, color, threshold) {
                border_edges.push((x, y));
                break;
            }
        }
    }
    TileResult {
        pixels,
        objects,
        border_edges,
        bundles: Some(bundles),
        rays,
        refined: 0,
    }
}

/// Pass 2: refined pixels get stratified samples (see [`refined_pixel`]); the others keep their
/// center sample.
#[inline(always)]
pub(super) fn refine_tile<K: Kernels>(
    integrator: &Integrator<K>,
    tile: &Tile,
    pass: &Pass,
    centers: &Centers,
    bundles: Option<&TileBundles>,
    scratch: &mut TileScratch,
) -> TileResult {
    let mut rays = RayCounts::default();
    let mut refined = 0;
    let mut pixels = Vec::with_capacity(tile.pixel_count());
    for (x, y) in tile.pixels() {
        let local = y - pass.first_traced;
        // Rows outside those asked for were traced only for their centers.
        let wanted = pass.rows.contains(&y);
        if wanted && centers.need_refinement(x as usize, local as usize, pass.threshold) {
            refined += 1;
            let bundle = bundles.and_then(|b| b.at(x, y));
            let pixel = (x, y);
            pixels.push(refined_pixel(integrator, pixel, bundle, &mut rays, scratch));
        } else {
            pixels.push(centers.image.get(x, local));
        }
    }
    TileResult::pixels(pixels, rays, refined)
}

impl TileScratch {
    /// The colors of samples `indices` (at most [`PACKET`]) of `film.samples` in `pixel`: the
    /// camera rays together (against the block's `bundle` where it has one, else as a packet),
    /// then shaded together with their shadow rays towards each light as one packet.
    #[inline(always)]
    fn colors<K: Kernels>(
        &mut self,
        integrator: &Integrator<K>,
        (x, y): (u32, u32),
        indices: std::ops::Range<u32>,
        bundle: Option<&crate::geometry::Bundle>,
        counts: &mut RayCounts,
    ) -> &[(Vec3, u32)] {
        let samples = integrator.scene.film.samples;
        let n = indices.len();
        let mut k = 0;
        while k < n {
            let mut index = [indices.start + k as u32; SAMPLE_LANES];
            for (l, i) in index.iter_mut().enumerate() {
                *i += l as u32;
            }
            let lane_rays = super::sample_rays(
                &integrator.camera,
                ([x; SAMPLE_LANES], [y; SAMPLE_LANES]),
                index,
                samples,
            );
            let lanes = SAMPLE_LANES.min(n - k);
            self.rays[k..k + lanes].copy_from_slice(&lane_rays[..lanes]);
            k += SAMPLE_LANES;
        }
        // A pixel's rays are as coherent as rays get: traced together.
        integrator.geometry.camera_hits_with(
            integrator.kernels(),
            &self.rays[..n],
            bundle,
            &mut self.hits[..n],
            &mut self.lanes,
        );
        integrator.block_colors(
            &self.rays[..n],
            &self.hits[..n],
            &mut self.colors[..n],
            counts,
            &mut self.shading,
            &mut self.lanes,
        );
        &self.colors[..n]
    }
}

/// A refined pixel: the first half of its `film.samples` stratified samples (at least 2), and
/// when they show a high contrast (some channel's spread above [`HIGH_CONTRAST`]` · (max +
/// 0.1)`) the other half too. The samples are a prefix of the pixel's Sobol sequence either way,
/// so both counts stay stratified.
#[inline(always)]
fn refined_pixel<K: Kernels>(
    integrator: &Integrator<K>,
    pixel: (u32, u32),
    bundle: Option<&crate::geometry::Bundle>,
    rays: &mut RayCounts,
    scratch: &mut TileScratch,
) -> Vec3 {
    let samples = integrator.scene.film.samples;
    let first = (samples / 2).max(2).min(samples);
    let mut sum = Vec3::ZERO;
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let mut s = 0;
    while s < first {
        let end = first.min(s + PACKET as u32);
        for &(color, _) in scratch.colors(integrator, pixel, s..end, bundle, rays) {
            (lo, hi) = (lo.min(color), hi.max(color));
            sum += color;
        }
        s = end;
    }
    if !colors_differ(lo, hi, HIGH_CONTRAST) {
        return sum * (1.0 / first as f32);
    }
    while s < samples {
        let end = samples.min(s + PACKET as u32);
        for &(color, _) in scratch.colors(integrator, pixel, s..end, bundle, rays) {
            sum += color;
        }
        s = end;
    }
    sum * (1.0 / samples as f32)
}
