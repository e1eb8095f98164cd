//! The renderer: camera rays per pixel, tiles spread over cores with rayon, progress and
//! cancellation.
//!
//! ```ron
//! film: (width: 320, height: 240, samples: 16),
//! ```
//!
//! A pixel's value is the average of camera rays spread over its area (a box filter) by
//! [`sampler::sample_offset`]. By default ([`Sampling::Adaptive`]) every pixel first gets one
//! ray through its centre and only pixels at edges and boundaries get the full `samples`;
//! [`Sampling::Uniform`] gives every pixel `samples`. Both passes read only the first pass's
//! whole-image result and sum samples in a fixed order, so the image is bit-identical whatever
//! the thread count or tile size.

mod blocks;
mod camera;
mod integrator;
pub mod sampler;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;

pub use blocks::{BLOCK, TileBundles};
pub use camera::{Camera, Projection};
pub use integrator::{Integrator, RayCounts};

use crate::geometry::{Bundle, Geometry};
use crate::image::Image;
use crate::scene::Scene;

/// The tile edge used when none is asked for.
pub const DEFAULT_TILE: u32 = 16;

/// How to render.
#[derive(Clone, Copy, Debug)]
pub struct RenderOptions<'a> {
    /// Tile edge in pixels.
    pub tile: u32,
    /// Worker threads; `None` for all cores.
    pub threads: Option<usize>,
    /// Show a progress bar on stderr (only drawn when stderr is a terminal).
    pub progress: bool,
    /// Set to stop the render early.
    pub cancel: Option<&'a AtomicBool>,
    /// Start shadow rays on smooth meshes from Hanika's lifted point (on by default; off only
    /// to show the shadow-terminator artefact it removes).
    pub terminator_fix: bool,
    /// How samples are spent.
    pub sampling: Sampling,
}

/// How a render spends its samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampling {
    /// Exactly `film.samples` stratified samples in every pixel.
    Uniform,
    /// One sample at each pixel centre; then more only in pixels where a neighbour saw another
    /// object or where the centre differs from the mean of two opposite neighbours by more than
    /// `threshold · (max + 0.1)` in some channel (see [`colours_differ`]). Edges, silhouettes
    /// and shadow boundaries are refined; smooth regions keep their centre sample, whose error
    /// against the box-filtered value is about a 24th of the second differences that stayed
    /// below the threshold. A refined pixel gets half of `film.samples` (at least 2) stratified
    /// samples, and all `film.samples` when those show a high contrast (see [`HIGH_CONTRAST`]),
    /// so `film.samples` is the most any pixel gets.
    Adaptive {
        /// Relative colour difference that triggers refinement.
        threshold: f32,
    },
}

/// The default refinement threshold of [`Sampling::Adaptive`].
pub const DEFAULT_ADAPTIVE_THRESHOLD: f32 = 0.05;

/// Relative spread of a refined pixel's first half of samples above which it gets the second
/// half: `max − min > 0.5 · (max + 0.1)` in some channel. Measured on `meshes` against its
/// Mitsuba reference: all refined pixels at 16 samples, 2.29 camera rays per pixel, relMSE
/// 6.6e-5; 8 samples, then 16 at high contrast, 1.72 rays per pixel, 8.1e-5.
const HIGH_CONTRAST: f32 = 0.5;

impl Default for RenderOptions<'_> {
    fn default() -> Self {
        Self {
            tile: DEFAULT_TILE,
            threads: None,
            progress: false,
            cancel: None,
            terminator_fix: true,
            sampling: Sampling::Adaptive {
                threshold: DEFAULT_ADAPTIVE_THRESHOLD,
            },
        }
    }
}

/// What a render did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderStats {
    /// Rays traced.
    pub rays: RayCounts,
    /// Tiles rendered.
    pub tiles: usize,
    /// Wall-clock seconds of the render alone.
    pub seconds: f64,
    /// Threads used.
    pub threads: usize,
    /// Pixels that adaptive sampling refined beyond their centre sample.
    pub refined_pixels: usize,
}

/// Why a render stopped without an image.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RenderError {
    /// The cancel flag was set (Ctrl-C).
    #[error("interrupted")]
    Interrupted,
    /// The thread pool could not be created.
    #[error("cannot start {0} worker threads")]
    Threads(usize),
}

/// A rectangle of pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
}

/// The tiles covering a `width` × `height` image, row by row.
pub fn tiles(width: u32, height: u32, edge: u32) -> Vec<Tile> {
    let edge = edge.max(1);
    let mut out = Vec::new();
    for y in (0..height).step_by(edge as usize) {
        for x in (0..width).step_by(edge as usize) {
            out.push(Tile {
                x,
                y,
                width: edge.min(width - x),
                height: edge.min(height - y),
            });
        }
    }
    out
}

/// Renders `scene` through `camera`.
pub fn render_with_camera(
    scene: &Scene,
    geometry: &Geometry,
    camera: Camera,
    options: &RenderOptions,
) -> Result<(Image, RenderStats), RenderError> {
    let film = scene.film;
    let integrator = Integrator {
        scene,
        geometry,
        camera,
        terminator_fix: options.terminator_fix,
    };
    let tiles = tiles(film.width, film.height, options.tile);
    let adaptive = match options.sampling {
        Sampling::Adaptive { threshold } if film.samples > 1 => Some(threshold),
        _ => None,
    };
    let passes = if adaptive.is_some() { 2 } else { 1 };
    let bar = progress_bar(options.progress, (passes * tiles.len()) as u64);
    let start = Instant::now();
    // A pool of its own only when the global one (all cores) has the wrong size.
    let pool = match options.threads {
        Some(n) if n != rayon::current_num_threads() => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|_| RenderError::Threads(n))?,
        ),
        _ => None,
    };
    let threads = options.threads.unwrap_or_else(rayon::current_num_threads);
    // Runs `f` on every tile (and its position in `tiles`) in parallel, in the pool, with
    // progress and cancellation.
    let each_tile =
        |f: &(dyn Fn(usize, &Tile) -> TileResult + Sync)| -> Result<Vec<TileResult>, RenderError> {
            let work = || {
                tiles
                    .par_iter()
                    .enumerate()
                    .map(|(index, tile)| {
                        if options.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                            return None;
                        }
                        let result = f(index, tile);
                        bar.inc(1);
                        Some(result)
                    })
                    .collect::<Option<Vec<_>>>()
            };
            let results = match &pool {
                Some(pool) => pool.install(work),
                None => work(),
            };
            results.ok_or(RenderError::Interrupted)
        };
    let mut image = Image::new(film.width, film.height);
    let mut rays = RayCounts::default();
    let mut refined = 0;
    let results = match adaptive {
        None => each_tile(&|_, tile| uniform_tile(&integrator, tile, film.samples))?,
        Some(threshold) => {
            let mut first = each_tile(&|_, tile| centre_tile(&integrator, tile, threshold))?;
            // The second pass reuses the first's bundles, tile by tile.
            let bundles: Vec<Option<TileBundles>> = first
                .iter_mut()
                .map(|result| result.bundles.take())
                .collect();
            let mut ids = vec![0u32; image.pixels.len()];
            let mut border_edges = vec![false; image.pixels.len()];
            for (tile, result) in tiles.iter().zip(first) {
                rays += result.rays;
                for &(x, y) in &result.border_edges {
                    border_edges[(y * film.width + x) as usize] = true;
                }
                paste(&mut image, tile, &result.pixels);
                for (k, id) in result.objects.iter().enumerate() {
                    let (x, y) = (
                        tile.x + k as u32 % tile.width,
                        tile.y + k as u32 / tile.width,
                    );
                    ids[(y * film.width + x) as usize] = *id;
                }
            }
            let centres = ImageView {
                image: &image,
                objects: &ids,
                border_edges: &border_edges,
            };
            each_tile(&|index, tile| {
                let bundles = bundles[index].as_ref();
                refine_tile(
                    &integrator,
                    tile,
                    film.samples,
                    threshold,
                    &centres,
                    bundles,
                )
            })?
        }
    };
    bar.finish_and_clear();
    for (tile, result) in tiles.iter().zip(results) {
        rays += result.rays;
        refined += result.refined;
        paste(&mut image, tile, &result.pixels);
    }
    Ok((
        image,
        RenderStats {
            rays,
            tiles: tiles.len(),
            seconds: start.elapsed().as_secs_f64(),
            threads,
            refined_pixels: refined,
        },
    ))
}

fn progress_bar(show: bool, length: u64) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(length);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} rendering [{bar:40}] {pos}/{len} tiles, {elapsed} elapsed, ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar
}

/// What rendering one tile gives: its pixels row by row, the object seen at each pixel centre
/// and the border pixels whose outer side sees another object (first adaptive pass only), the
/// rays traced and the pixels refined.
struct TileResult {
    pixels: Vec<Vec3>,
    objects: Vec<u32>,
    border_edges: Vec<(u32, u32)>,
    /// The tile's camera-ray bundles (first adaptive pass only, for the second to reuse).
    bundles: Option<TileBundles>,
    rays: RayCounts,
    refined: usize,
}

fn paste(image: &mut Image, tile: &Tile, pixels: &[Vec3]) {
    for row in 0..tile.height {
        for col in 0..tile.width {
            image.set(
                tile.x + col,
                tile.y + row,
                pixels[(row * tile.width + col) as usize],
            );
        }
    }
}

/// The first adaptive pass over the whole image: pixel-centre colours and objects.
struct ImageView<'a> {
    image: &'a Image,
    objects: &'a [u32],
    /// Border pixels whose probe beyond the image edge saw another object.
    border_edges: &'a [bool],
}

impl ImageView<'_> {
    /// Whether pixel (`x`, `y`) needs more than its centre sample (see [`refine_tile`]).
    #[inline]
    fn needs_refinement(&self, x: usize, y: usize, threshold: f32) -> bool {
        let (w, h) = (self.image.width as usize, self.image.height as usize);
        let here = y * w + x;
        if self.border_edges[here] {
            return true;
        }
        // The neighbour at (dx, dy); one beyond the image counts as the pixel itself (same
        // object, same colour). Inside the image no bounds need checking.
        let interior = x > 0 && y > 0 && x + 1 < w && y + 1 < h;
        let at = |dx: isize, dy: isize| -> usize {
            if interior {
                (here as isize + dy * w as isize + dx) as usize
            } else {
                let (nx, ny) = (x as isize + dx, y as isize + dy);
                if nx < 0 || ny < 0 || nx >= w as isize || ny >= h as isize {
                    here
                } else {
                    ny as usize * w + nx as usize
                }
            }
        };
        let object = self.objects[here];
        const AROUND: [(isize, isize); 8] = [
            (-1, -1),
            (0, -1),
            (1, -1),
            (-1, 0),
            (1, 0),
            (-1, 1),
            (0, 1),
            (1, 1),
        ];
        if AROUND
            .iter()
            .any(|&(dx, dy)| self.objects[at(dx, dy)] != object)
        {
            return true;
        }
        let colour = self.image.pixels[here];
        [(1, 0), (0, 1), (1, 1), (1, -1)].iter().any(|&(dx, dy)| {
            let mean = 0.5 * (self.image.pixels[at(-dx, -dy)] + self.image.pixels[at(dx, dy)]);
            colours_differ(colour, mean, threshold)
        })
    }
}

/// Renders `scene` through its own camera.
pub fn render(
    scene: &Scene,
    geometry: &Geometry,
    options: &RenderOptions,
) -> Result<(Image, RenderStats), RenderError> {
    let camera = Camera::perspective(&scene.camera, scene.film.width, scene.film.height);
    render_with_camera(scene, geometry, camera, options)
}

/// `samples` uniform samples per pixel.
fn uniform_tile(integrator: &Integrator, tile: &Tile, samples: u32) -> TileResult {
    let mut rays = RayCounts::default();
    let mut pixels = Vec::with_capacity((tile.width * tile.height) as usize);
    let bundles = TileBundles::new(integrator, tile);
    for y in tile.y..tile.y + tile.height {
        for x in tile.x..tile.x + tile.width {
            pixels.push(pixel(
                integrator,
                x,
                y,
                samples,
                bundles.at(x, y),
                &mut rays,
            ));
        }
    }
    TileResult {
        pixels,
        objects: Vec::new(),
        border_edges: Vec::new(),
        bundles: None,
        rays,
        refined: 0,
    }
}

/// The box-filtered value of pixel (`x`, `y`) from `samples` stratified samples.
#[inline]
fn pixel(
    integrator: &Integrator,
    x: u32,
    y: u32,
    samples: u32,
    bundle: Option<&Bundle>,
    rays: &mut RayCounts,
) -> Vec3 {
    let sum: Vec3 = (0..samples)
        .map(|s| sample(integrator, x, y, s, samples, bundle, rays))
        .sum();
    sum * (1.0 / samples as f32)
}

/// A refined pixel: the first half of its `samples` stratified samples (at least 2), and when
/// they show a high contrast (some channel's spread above [`HIGH_CONTRAST`]` · (max + 0.1)`, as
/// at an edge against a dark background) the other half too. The samples are a prefix of the pixel's Sobol
/// sequence either way, so both counts stay stratified.
#[inline]
fn refined_pixel(
    integrator: &Integrator,
    x: u32,
    y: u32,
    samples: u32,
    bundle: Option<&Bundle>,
    rays: &mut RayCounts,
) -> Vec3 {
    let first = (samples / 2).max(2).min(samples);
    let mut sum = Vec3::ZERO;
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for s in 0..first {
        let colour = sample(integrator, x, y, s, samples, bundle, rays);
        (lo, hi) = (lo.min(colour), hi.max(colour));
        sum += colour;
    }
    if !colours_differ(lo, hi, HIGH_CONTRAST) {
        return sum * (1.0 / first as f32);
    }
    for s in first..samples {
        sum += sample(integrator, x, y, s, samples, bundle, rays);
    }
    sum * (1.0 / samples as f32)
}

/// Sample `index` of `count` in pixel (`x`, `y`): the colour along its camera ray.
#[inline]
fn sample(
    integrator: &Integrator,
    x: u32,
    y: u32,
    index: u32,
    count: u32,
    bundle: Option<&Bundle>,
    rays: &mut RayCounts,
) -> Vec3 {
    let (u, v) = sampler::sample_offset(x, y, index, count);
    let ray = integrator.camera.ray(x as f32 + u, y as f32 + v);
    integrator.trace_object(&ray, bundle, rays).0
}

/// Adaptive pass 1: one sample at each pixel centre, and the object it hit.
fn centre_tile(integrator: &Integrator, tile: &Tile, threshold: f32) -> TileResult {
    let mut rays = RayCounts::default();
    let n = (tile.width * tile.height) as usize;
    let (mut pixels, mut objects) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut border_edges = Vec::new();
    let film = integrator.scene.film;
    let bundles = TileBundles::new(integrator, tile);
    for y in tile.y..tile.y + tile.height {
        for x in tile.x..tile.x + tile.width {
            let bundle = bundles.at(x, y);
            let ray = integrator.camera.ray(x as f32 + 0.5, y as f32 + 0.5);
            let (color, object) = integrator.trace_object(&ray, bundle, &mut rays);
            pixels.push(color);
            objects.push(object);
            // A pixel on the image border has no neighbour beyond it to reveal an edge or a
            // shadow boundary that crosses its outer half, so it looks there itself: one probe
            // ray at the middle of each outer side (2·(width + height) rays in all), refining
            // the pixel when the probe sees another object or a colour differing by more than
            // `threshold` (as the second-difference test would across a neighbour).
            let outer_sides = [
                (x == 0, (0.0, 0.5)),
                (x + 1 == film.width, (1.0, 0.5)),
                (y == 0, (0.5, 0.0)),
                (y + 1 == film.height, (0.5, 1.0)),
            ];
            if outer_sides.iter().any(|&(outer, (u, v))| {
                outer && {
                    let probe = integrator.camera.ray(x as f32 + u, y as f32 + v);
                    let (probe_color, probe_object) =
                        integrator.trace_object(&probe, bundle, &mut rays);
                    probe_object != object || colours_differ(probe_color, color, threshold)
                }
            }) {
                border_edges.push((x, y));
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

/// Whether two pixel-centre colours disagree by more than `threshold`, relative to
/// `max(a, b) + 0.1` per channel (the same 0.1 floor as relMSE's `b² + 0.01`).
#[inline]
pub fn colours_differ(a: Vec3, b: Vec3, threshold: f32) -> bool {
    (a - b)
        .abs()
        .cmpgt(threshold * (a.max(b) + Vec3::splat(0.1)))
        .any()
}

/// Adaptive pass 2: a pixel gets stratified samples (see [`refined_pixel`]) when any of its 8 neighbours saw
/// a different object, or when its centre is not close to the mean of two opposite neighbours
/// (horizontally, vertically or diagonally) — a second difference, which is what separates a
/// pixel's box-filtered value from its centre value (about (f_xx + f_yy)/24 in pixel units), so
/// linear gradients are never refined and edges and shadow boundaries always are; a border
/// pixel is also refined when its probe beyond the image edge disagreed (see `centre_tile`). The
/// other pixels keep their centre sample.
fn refine_tile(
    integrator: &Integrator,
    tile: &Tile,
    samples: u32,
    threshold: f32,
    centres: &ImageView,
    bundles: Option<&TileBundles>,
) -> TileResult {
    let mut rays = RayCounts::default();
    let mut refined = 0;
    let mut pixels = Vec::with_capacity((tile.width * tile.height) as usize);
    for y in tile.y..tile.y + tile.height {
        for x in tile.x..tile.x + tile.width {
            if centres.needs_refinement(x as usize, y as usize, threshold) {
                refined += 1;
                let bundle = bundles.and_then(|b| b.at(x, y));
                pixels.push(refined_pixel(integrator, x, y, samples, bundle, &mut rays));
            } else {
                pixels.push(centres.image.get(x, y));
            }
        }
    }
    TileResult {
        pixels,
        objects: Vec::new(),
        border_edges: Vec::new(),
        bundles: None,
        rays,
        refined,
    }
}
