//! Benchmarks a user runs: `phongrt bench SCENE.ron [--frames N] [--threads N] [--json]`.
//!
//! Loads the scene and builds its BVHs (timed), renders one warm-up frame, then `frames` frames
//! with all threads and `frames` with one, and reports per-frame medians and spreads of seconds,
//! tiles/s, camera and shadow rays/s and rays per pixel, the thread scaling, and where a frame's
//! time goes. The split is measured through the renderer itself, single-threaded, on one center
//! sample per pixel: camera rays finding their hits only ([`Trace::HitsOnly`]), then with
//! shading ([`Trace::NoShadowRays`]), then everything; the differences are the shares.

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::render::{RenderOptions, RenderStats, Sampling, Trace};
use crate::scene::Scene;
use crate::simd::Level;
use crate::{Error, PreparedScene};

/// Median, minimum and maximum of repeated measurements.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Spread {
    /// Median.
    pub median: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (not empty).
    pub fn of(values: &[f64]) -> Self {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let median = if v.len() % 2 == 1 {
            v[v.len() / 2]
        } else {
            0.5 * (v[v.len() / 2 - 1] + v[v.len() / 2])
        };
        Self {
            median,
            min: v[0],
            max: v[v.len() - 1],
        }
    }
}

/// Per-frame measurements at one thread count.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct FrameStats {
    /// Threads used.
    pub threads: usize,
    /// Seconds per frame.
    pub seconds: Spread,
    /// Tiles per second.
    pub tiles_per_second: Spread,
    /// Camera rays per second.
    pub camera_rays_per_second: Spread,
    /// Shadow rays per second.
    pub shadow_rays_per_second: Spread,
    /// Million rays (camera + shadow) per second.
    pub mrays_per_second: Spread,
}

/// Where a frame's time goes.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Breakdown {
    /// Share of the time in tiles, sampling, camera rays and their closest hits.
    pub camera_rays: f64,
    /// Share in shading.
    pub shading: f64,
    /// Share in shadow rays.
    pub shadow_rays: f64,
}

/// Everything `phongrt bench` reports.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// The scene file.
    pub scene: String,
    /// Width, height, samples per pixel.
    pub film: (u32, u32, u32),
    /// Spheres and triangles in the BVHs.
    pub primitives: (usize, usize),
    /// The instruction set the traversal ran on.
    pub simd: Level,
    /// Seconds to parse and validate the scene and load its meshes.
    pub load_seconds: f64,
    /// Seconds to build the BVHs.
    pub bvh_build_seconds: f64,
    /// Tiles per frame.
    pub tiles: usize,
    /// Camera rays per frame.
    pub camera_rays: u64,
    /// Shadow rays per frame.
    pub shadow_rays: u64,
    /// Camera rays per pixel.
    pub camera_rays_per_pixel: f64,
    /// Shadow rays per pixel.
    pub shadow_rays_per_pixel: f64,
    /// Frames with all threads.
    pub all_threads: FrameStats,
    /// Frames with one thread.
    pub one_thread: FrameStats,
    /// Median speed-up of all threads over one.
    pub thread_scaling: f64,
    /// Where the time goes.
    pub breakdown: Breakdown,
}

/// Runs the benchmark of the scene file at `path` with render `options` (whose `threads` and
/// `progress` it sets itself).
pub fn run(
    path: &Path,
    frames: usize,
    threads: Option<usize>,
    options: &RenderOptions,
) -> Result<BenchReport, Error> {
    let start = Instant::now();
    let scene = Scene::load(path)?;
    let load_seconds = start.elapsed().as_secs_f64();
    let prepared = PreparedScene::new(scene);
    let all = threads.unwrap_or_else(rayon::current_num_threads);
    let frame = |threads: usize| -> Result<RenderStats, Error> {
        let o = RenderOptions {
            threads: Some(threads),
            progress: false,
            ..*options
        };
        Ok(prepared.render(&o)?.stats)
    };
    let warm = frame(all)?;
    let measure = |threads: usize| -> Result<FrameStats, Error> {
        let runs = (0..frames.max(1))
            .map(|_| frame(threads))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(FrameStats::of(threads, &runs))
    };
    let all_threads = measure(all)?;
    let one_thread = measure(1)?;
    let film = prepared.scene().film;
    let pixels = film.width as f64 * film.height as f64;
    Ok(BenchReport {
        scene: path.display().to_string(),
        film: (film.width, film.height, film.samples),
        primitives: prepared.geometry().counts(),
        simd: prepared.geometry().simd().level(),
        load_seconds,
        bvh_build_seconds: prepared.geometry().build_seconds,
        tiles: warm.tiles,
        camera_rays: warm.rays.camera,
        shadow_rays: warm.rays.shadow,
        camera_rays_per_pixel: warm.rays.camera as f64 / pixels,
        shadow_rays_per_pixel: warm.rays.shadow as f64 / pixels,
        thread_scaling: one_thread.seconds.median / all_threads.seconds.median,
        all_threads,
        one_thread,
        breakdown: breakdown(&prepared, options)?,
    })
}

impl FrameStats {
    /// The spreads of `runs` at `threads` threads.
    fn of(threads: usize, runs: &[RenderStats]) -> Self {
        let per =
            |f: &dyn Fn(&RenderStats) -> f64| Spread::of(&runs.iter().map(f).collect::<Vec<_>>());
        FrameStats {
            threads,
            seconds: per(&|s| s.seconds),
            tiles_per_second: per(&|s| s.tiles as f64 / s.seconds),
            camera_rays_per_second: per(&|s| s.rays.camera as f64 / s.seconds),
            shadow_rays_per_second: per(&|s| s.rays.shadow as f64 / s.seconds),
            mrays_per_second: per(&|s| (s.rays.camera + s.rays.shadow) as f64 / s.seconds / 1e6),
        }
    }
}

/// Where the time of a single-threaded render of the pixel centers goes, from the fastest of
/// three renders at each [`Trace`] level.
fn breakdown(prepared: &PreparedScene, options: &RenderOptions) -> Result<Breakdown, Error> {
    let mut scene = prepared.scene().clone();
    scene.film.samples = 1;
    let centers = PreparedScene::new(scene).with_simd(prepared.geometry().simd());
    let time = |trace: Trace| -> Result<f64, Error> {
        let o = RenderOptions {
            threads: Some(1),
            progress: false,
            sampling: Sampling::Uniform,
            trace,
            ..*options
        };
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            best = best.min(centers.render(&o)?.stats.seconds);
        }
        Ok(best)
    };
    let hits = time(Trace::HitsOnly)?;
    let shaded = time(Trace::NoShadowRays)?.max(hits);
    let full = time(Trace::Full)?.max(shaded).max(1e-12);
    Ok(Breakdown {
        camera_rays: hits / full,
        shading: (shaded - hits) / full,
        shadow_rays: (full - shaded) / full,
    })
}

/// The human-readable report.
pub fn format(r: &BenchReport) -> String {
    let line = |name: &str, s: &FrameStats| {
        format!(
            "  {name} ({}): {:.4} s/frame (min {:.4}, max {:.4}), {:.0} tiles/s, {:.2}M camera rays/s, {:.2}M shadow rays/s, {:.2} Mrays/s\n",
            crate::counted(s.threads, "thread"),
            s.seconds.median,
            s.seconds.min,
            s.seconds.max,
            s.tiles_per_second.median,
            s.camera_rays_per_second.median / 1e6,
            s.shadow_rays_per_second.median / 1e6,
            s.mrays_per_second.median
        )
    };
    format!(
        "{}: {}x{} at {} spp, {} + {} triangles, {} traversal\n  load {:.4} s, BVH build {:.4} s\n  per frame: {} tiles, {} camera rays ({:.2}/pixel), {} shadow rays ({:.2}/pixel)\n{}{}  thread scaling: {:.2}x\n  time split (one thread, pixel centers): {:.0}% camera rays and the rest, {:.0}% shading, {:.0}% shadow rays",
        r.scene,
        r.film.0,
        r.film.1,
        r.film.2,
        crate::counted(r.primitives.0, "sphere"),
        r.primitives.1,
        r.simd,
        r.load_seconds,
        r.bvh_build_seconds,
        r.tiles,
        r.camera_rays,
        r.camera_rays_per_pixel,
        r.shadow_rays,
        r.shadow_rays_per_pixel,
        line("all threads", &r.all_threads),
        line("one thread", &r.one_thread),
        r.thread_scaling,
        100.0 * r.breakdown.camera_rays,
        100.0 * r.breakdown.shading,
        100.0 * r.breakdown.shadow_rays,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_of_known_values() {
        let s = Spread::of(&[3.0, 1.0, 2.0, 10.0]);
        assert_eq!((s.median, s.min, s.max), (2.5, 1.0, 10.0));
        assert_eq!(Spread::of(&[4.0]).median, 4.0);
    }
}
