//! The renderer: camera rays per pixel, tiles spread over cores with rayon, progress and
//! cancellation.
//!
//! ```ron
//! film: (width: 320, height: 240, samples: 16),
//! ```
//!
//! Each pixel averages `samples` camera rays spread over its area (a box filter) by
//! [`sampler::sample_offset`]; samples are summed in a fixed order, so the image is bit-identical
//! whatever the thread count or tile size.

mod camera;
mod integrator;
pub mod sampler;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;

pub use camera::{Camera, Projection};
pub use integrator::{Integrator, RayCounts};

use crate::geometry::Geometry;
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
}

impl Default for RenderOptions<'_> {
    fn default() -> Self {
        Self {
            tile: DEFAULT_TILE,
            threads: None,
            progress: false,
            cancel: None,
            terminator_fix: true,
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

/// Renders `scene` through `camera` at `samples` per pixel.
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
    let bar = if options.progress {
        let bar = indicatif::ProgressBar::new(tiles.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} rendering [{bar:40}] {pos}/{len} tiles, {elapsed} elapsed, ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let start = Instant::now();
    let work = || {
        tiles
            .par_iter()
            .map(|tile| {
                if options.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                    return None;
                }
                let result = render_tile(&integrator, tile, film.samples);
                bar.inc(1);
                Some(result)
            })
            .collect::<Option<Vec<_>>>()
    };
    let (results, threads) = match options.threads {
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|_| RenderError::Threads(n))?;
            (pool.install(work), n)
        }
        None => (work(), rayon::current_num_threads()),
    };
    bar.finish_and_clear();
    let results = results.ok_or(RenderError::Interrupted)?;
    let mut image = Image::new(film.width, film.height);
    let mut rays = RayCounts::default();
    for (tile, (pixels, counts)) in tiles.iter().zip(results) {
        rays += counts;
        for row in 0..tile.height {
            for col in 0..tile.width {
                let p = pixels[(row * tile.width + col) as usize];
                image.set(tile.x + col, tile.y + row, p);
            }
        }
    }
    Ok((
        image,
        RenderStats {
            rays,
            tiles: tiles.len(),
            seconds: start.elapsed().as_secs_f64(),
            threads,
        },
    ))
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

/// One tile's pixels, row by row, and the rays it traced.
fn render_tile(integrator: &Integrator, tile: &Tile, samples: u32) -> (Vec<Vec3>, RayCounts) {
    let mut counts = RayCounts::default();
    let mut pixels = Vec::with_capacity((tile.width * tile.height) as usize);
    let inv = 1.0 / samples as f32;
    for y in tile.y..tile.y + tile.height {
        for x in tile.x..tile.x + tile.width {
            let mut sum = Vec3::ZERO;
            for s in 0..samples {
                let (u, v) = sampler::sample_offset(x, y, s, samples);
                let ray = integrator.camera.ray(x as f32 + u, y as f32 + v);
                sum += integrator.trace(&ray, &mut counts);
            }
            pixels.push(sum * inv);
        }
    }
    (pixels, counts)
}
