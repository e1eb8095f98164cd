//! The renderer: camera rays per pixel, tiles spread over cores with rayon, progress and
//! cancellation.
//!
//! ```ron
//! film: (width: 320, height: 240, samples: 16),
//! ```
//!
//! A pixel's value is the average of camera rays spread over its area (a box filter) by
//! [`sampler::sample_offset`]. By default ([`Sampling::Adaptive`]) every pixel first gets one
//! ray through its center and only pixels at edges and boundaries get more; [`Sampling::Uniform`]
//! gives every pixel `film.samples`. Both passes read only the first pass's whole-image result and
//! sum samples in a fixed order, so the image is bit-identical whatever the thread count or tile
//! size. Each tile is rendered at the geometry's instruction set level ([`crate::simd`]), the
//! same bits at every level.

mod adaptive;
mod blocks;
mod camera;
mod integrator;
pub mod sampler;
mod tiles;

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use glam::Vec3;

pub use adaptive::colors_differ;
pub use blocks::BLOCK;
pub use camera::{Camera, Projection};
pub use integrator::RayCounts;
pub use tiles::{Tile, tiles};

use crate::geometry::{Geometry, Hit, PACKET, PacketLanes, Ray};
use crate::image::Image;
use crate::scene::Scene;
use crate::simd::{Kernels, SimdWork};
use blocks::TileBundles;
use integrator::{BlockShading, Integrator};
use sampler::SAMPLE_LANES;

/// The tile edge used when none is asked for.
pub const DEFAULT_TILE: u32 = 16;

/// The default refinement threshold of [`Sampling::Adaptive`].
pub const DEFAULT_ADAPTIVE_THRESHOLD: f32 = 0.05;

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
    /// to show the shadow-terminator artifact it removes).
    pub terminator_fix: bool,
    /// How samples are spent.
    pub sampling: Sampling,
    /// How much of the work is done for each camera ray.
    pub trace: Trace,
    /// Render only these film rows (`start..end`), as a shard of a larger job does; every
    /// pixel is the same as in a render of the whole film. `None` for the whole film.
    pub rows: Option<(u32, u32)>,
}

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
            trace: Trace::Full,
            rows: None,
        }
    }
}

/// How a render spends its samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampling {
    /// Exactly `film.samples` stratified samples in every pixel.
    Uniform,
    /// One sample at each pixel center; then more only in pixels where a neighbor saw another
    /// object or where the center differs from the mean of two opposite neighbors by more than
    /// `threshold · (max + 0.1)` in some channel (see [`colors_differ`]). Edges, silhouettes
    /// and shadow boundaries are refined; smooth regions keep their center sample, whose error
    /// against the box-filtered value is about a 24th of the second differences that stayed
    /// below the threshold. A refined pixel gets half of `film.samples` (at least 2) stratified
    /// samples, and all `film.samples` when those show a high contrast, so `film.samples` is the
    /// most any pixel gets.
    Adaptive {
        /// Relative color difference that triggers refinement.
        threshold: f32,
    },
}

/// How much of the work the renderer does for each camera ray. Anything but [`Trace::Full`] is
/// for measuring where the time goes (`phongrt bench`), through the renderer's own code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Trace {
    /// Closest hit, shading and shadow rays: the image.
    Full,
    /// Closest hit and shading, every light taken as visible: no shadow ray is traced.
    NoShadowRays,
    /// Closest hit only: white where a camera ray hits, the background where it misses.
    HitsOnly,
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
    /// Pixels that adaptive sampling refined beyond their center sample.
    pub refined_pixels: usize,
}

/// A rendered image and what it took.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    /// The linear RGB image: the whole film, or the rows asked for (see
    /// [`RenderOptions::rows`]).
    pub image: Image,
    /// Rays, tiles, time.
    pub stats: RenderStats,
}

/// Why a render stopped without an image.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RenderError {
    /// The cancel flag was set (Ctrl-C).
    #[error("interrupted; no image was written")]
    Interrupted,
    /// The thread pool could not be created.
    #[error("cannot start {0} worker threads")]
    Threads(usize),
    /// The rows asked for are not a nonempty range of the film's.
    #[error("rows {0}..{1} are not rows of a film {2} pixels high")]
    Rows(u32, u32, u32),
}

/// Renders `scene` with its `geometry` through `camera`.
pub fn render(
    scene: &Scene,
    geometry: &Geometry,
    camera: Camera,
    options: &RenderOptions,
) -> Result<RenderOutput, RenderError> {
    let film = scene.film;
    let (first, end) = options.rows.unwrap_or((0, film.height));
    if first >= end || end > film.height {
        return Err(RenderError::Rows(first, end, film.height));
    }
    let integrator = Integrator::new(scene, geometry, camera, options);
    let adaptive = match options.sampling {
        Sampling::Adaptive { threshold } if film.samples > 1 => Some(threshold),
        _ => None,
    };
    // The adaptive first pass also traces the rows just outside, whose centers the edge test
    // of the rows asked for compares against.
    let traced = match adaptive {
        Some(_) => first.saturating_sub(1)..(end + 1).min(film.height),
        None => first..end,
    };
    let tiles = tiles(film.width, traced.clone(), options.tile);
    let passes = if adaptive.is_some() { 2 } else { 1 };
    let start = Instant::now();
    let runner = tiles::Runner::new(options, passes * tiles.len())?;
    let mut image = Image::new(film.width, traced.end - traced.start);
    let mut rays = RayCounts::default();
    let mut refined_pixels = 0;
    let results = match adaptive {
        None => {
            // Each tile's pixels go into the image as soon as they are done, so that their
            // buffers are used again by the next tiles: held to the end, they were a second
            // film's worth of fresh pages for the kernel to clear.
            let pasted = std::sync::Mutex::new(&mut image);
            runner.run(&tiles, |_, tile| {
                let mut result = integrator.dispatch(tile, UniformPass);
                let pixels = std::mem::take(&mut result.pixels);
                let mut image = pasted.lock().unwrap_or_else(|e| e.into_inner());
                tile.paste(&mut image, traced.start, &pixels);
                result
            })?
        }
        Some(threshold) => {
            let pass = adaptive::Pass {
                threshold,
                rows: first..end,
                first_traced: traced.start,
            };
            adaptive::render(&integrator, &runner, &tiles, &pass, &mut image, &mut rays)?
        }
    };
    runner.finish();
    // Every pass has put its pixels into the image already.
    for result in results {
        rays += result.rays;
        refined_pixels += result.refined;
    }
    let image = image.rows(first - traced.start, end - first);
    Ok(RenderOutput {
        image,
        stats: RenderStats {
            rays,
            tiles: tiles.len(),
            seconds: start.elapsed().as_secs_f64(),
            threads: runner.threads(),
            refined_pixels,
        },
    })
}

/// What rendering one tile gives: its pixels row by row, the object seen at each pixel center
/// and the border pixels whose outer side sees another object (first adaptive pass only), the
/// pixels that replace their centers (second adaptive pass only), the rays traced and the
/// pixels refined.
struct TileResult {
    pixels: Vec<Vec3>,
    objects: Vec<u32>,
    /// Positions in the traced image and the colors that replace the centers there.
    replaced: Vec<(u32, Vec3)>,
    border_edges: Vec<(u32, u32)>,
    /// The tile's camera-ray bundles (first adaptive pass only, for the second to reuse).
    bundles: Option<TileBundles>,
    rays: RayCounts,
    refined: usize,
}

impl TileResult {
    fn pixels(pixels: Vec<Vec3>, rays: RayCounts, refined: usize) -> Self {
        Self {
            pixels,
            objects: Vec::new(),
            replaced: Vec::new(),
            border_edges: Vec::new(),
            bundles: None,
            rays,
            refined,
        }
    }
}

/// A pass over the tiles: what it does to one tile, with the kernels of the level it runs at.
/// [`Integrator::dispatch`] compiles each pass into a function of its own at each level: the
/// three passes inlined into one function per level took LLVM twice as long to optimize.
trait TilePass {
    /// Renders `tile`.
    fn render<K: Kernels>(
        self,
        integrator: &Integrator<K>,
        tile: &Tile,
        scratch: &mut TileScratch,
    ) -> TileResult;
}

/// `film.samples` uniform samples per pixel.
struct UniformPass;

impl TilePass for UniformPass {
    #[inline(always)]
    fn render<K: Kernels>(
        self,
        integrator: &Integrator<K>,
        tile: &Tile,
        scratch: &mut TileScratch,
    ) -> TileResult {
        uniform_tile(integrator, tile, scratch)
    }
}

impl Integrator<'_> {
    /// Renders `tile` for `pass` at the geometry's instruction set level.
    fn dispatch<P: TilePass>(&self, tile: &Tile, pass: P) -> TileResult {
        struct Work<'a, P>(&'a Integrator<'a>, &'a Tile, P, &'a mut TileScratch);
        impl<P: TilePass> SimdWork for Work<'_, P> {
            type Output = TileResult;
            #[inline(always)]
            fn run<K: Kernels>(self, kernels: K) -> TileResult {
                let Work(integrator, tile, pass, scratch) = self;
                pass.render(&integrator.with_kernels(kernels), tile, scratch)
            }
        }
        let simd = self.geometry.simd();
        SCRATCH.with(|cell| match cell.try_borrow_mut() {
            Ok(mut scratch) => simd.dispatch(Work(self, tile, pass, &mut scratch)),
            Err(_) => simd.dispatch(Work(self, tile, pass, &mut TileScratch::new())),
        })
    }
}

/// What rendering a tile needs besides its own pixels, kept by each worker thread from tile to
/// tile: made afresh, the packet lanes alone took longer to clear than a small tile's shading.
pub(super) struct TileScratch {
    /// A packet of refined pixels' camera rays, their hits and colors.
    rays: [Ray; PACKET],
    hits: [Option<Hit>; PACKET],
    colors: [(Vec3, u32); PACKET],
    /// A block's shading terms.
    shading: BlockShading,
    /// A packet's lanes.
    lanes: PacketLanes,
    /// Refinement's per-tile lists.
    refine: adaptive::RefineScratch,
    /// A tile's camera rays of one sample index, in block order, and their colors.
    tile_rays: Vec<Ray>,
    tile_colors: Vec<(Vec3, u32)>,
}

impl TileScratch {
    /// The tile's ray and color buffers, out of the scratch until they are put back: empty
    /// rays and `n` cleared colors. Moved out rather than borrowed in place, where the tile's
    /// loops reread each vector's pointer and length through the scratch.
    #[inline(always)]
    fn take_tile_buffers(&mut self, n: usize) -> (Vec<Ray>, Vec<(Vec3, u32)>) {
        let mut colors = std::mem::take(&mut self.tile_colors);
        colors.clear();
        colors.resize(n, (Vec3::ZERO, 0));
        (std::mem::take(&mut self.tile_rays), colors)
    }

    fn new() -> Self {
        Self {
            rays: [Ray::UNUSED; PACKET],
            hits: [None; PACKET],
            colors: [(Vec3::ZERO, 0); PACKET],
            shading: BlockShading::default(),
            lanes: PacketLanes::default(),
            refine: adaptive::RefineScratch::default(),
            tile_rays: Vec::new(),
            tile_colors: Vec::new(),
        }
    }
}

thread_local! {
    /// The worker thread's [`TileScratch`] (a tile never waits for another on its thread, so it
    /// is free whenever a tile starts; a fresh one otherwise).
    static SCRATCH: std::cell::RefCell<TileScratch> = std::cell::RefCell::new(TileScratch::new());
}

/// The camera rays of [`SAMPLE_LANES`] samples, lane `l` being sample `index[l]` of `count`
/// in pixel (`x[l]`, `y[l]`).
#[inline(always)]
fn sample_rays(
    camera: &Camera,
    (x, y): ([u32; SAMPLE_LANES], [u32; SAMPLE_LANES]),
    index: [u32; SAMPLE_LANES],
    count: u32,
) -> [Ray; SAMPLE_LANES] {
    let (u, v) = sampler::sample_offsets(x, y, index, count);
    let (mut fx, mut fy) = ([0.0; SAMPLE_LANES], [0.0; SAMPLE_LANES]);
    for l in 0..SAMPLE_LANES {
        (fx[l], fy[l]) = (x[l] as f32 + u[l], y[l] as f32 + v[l]);
    }
    camera.rays(fx, fy)
}

/// `film.samples` uniform samples per pixel: each sample index for the whole tile at once, so
/// that each block's rays of that index are traced together (summed in block order, put in
/// pixel order at the end).
#[inline(always)]
fn uniform_tile<K: Kernels>(
    integrator: &Integrator<K>,
    tile: &Tile,
    scratch: &mut TileScratch,
) -> TileResult {
    let samples = integrator.scene.film.samples;
    let mut counts = RayCounts::default();
    let n = tile.pixel_count();
    let bundles = TileBundles::new(integrator, tile);
    let mut sums = vec![Vec3::ZERO; n];
    let (mut rays, mut colors) = scratch.take_tile_buffers(n);
    for s in 0..samples {
        bundles.camera_rays(&integrator.camera, s, samples, &mut rays);
        bundles.colors(
            integrator,
            &rays,
            &mut colors,
            &mut counts,
            (&mut scratch.shading, &mut scratch.lanes),
        );
        for i in 0..n {
            sums[i] += colors[i].0;
        }
    }
    (scratch.tile_rays, scratch.tile_colors) = (rays, colors);
    let scale = 1.0 / samples as f32;
    let mut pixels = vec![Vec3::ZERO; n];
    for (sum, &at) in sums.iter().zip(bundles.order()) {
        pixels[at as usize] = *sum * scale;
    }
    TileResult::pixels(pixels, counts, 0)
}
