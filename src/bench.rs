//! Benchmarks a user runs: `phongrt bench SCENE.ron [--frames N] [--threads N] [--json]`.
//!
//! Loads the scene and builds its BVHs (timed), renders one warm-up frame, then `frames` frames
//! with all threads and `frames` with one, and reports per-frame medians and spreads of seconds,
//! tiles/s, camera and shadow rays/s and rays per pixel, the thread scaling, and a breakdown of
//! where a frame's time goes (measured single-threaded on one centre sample per pixel:
//! primary-ray traversal, shadow-ray traversal, and shading with everything else).

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::geometry::{Bundle, Geometry, Ray};
use crate::render::{self, Camera, Integrator, RayCounts, RenderOptions, TileBundles};
use crate::scene::{InputError, Scene};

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
    /// Share of the time in camera-ray generation and closest-hit traversal.
    pub primary_traversal: f64,
    /// Share in shadow-ray any-hit traversal.
    pub shadow_traversal: f64,
    /// Share in shading, sampling and everything else.
    pub shading_and_rest: f64,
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

/// Runs the benchmark.
pub fn run(
    path: &Path,
    frames: usize,
    threads: Option<usize>,
    options: &RenderOptions,
) -> Result<BenchReport, crate::cli::AppError> {
    let start = Instant::now();
    let mut scene = Scene::load(path).map_err(InputError::into_app)?;
    let load_seconds = start.elapsed().as_secs_f64();
    let geometry = Geometry::build(&scene.spheres, std::mem::take(&mut scene.meshes));
    let all = threads.unwrap_or_else(rayon::current_num_threads);
    let frame = |threads: usize| -> Result<render::RenderStats, crate::cli::AppError> {
        let o = RenderOptions {
            threads: Some(threads),
            progress: false,
            ..*options
        };
        Ok(render::render(&scene, &geometry, &o)?.1)
    };
    let warm = frame(all)?;
    let measure = |threads: usize| -> Result<FrameStats, crate::cli::AppError> {
        let mut runs = Vec::new();
        for _ in 0..frames.max(1) {
            runs.push(frame(threads)?);
        }
        let per = |f: &dyn Fn(&render::RenderStats) -> f64| {
            Spread::of(&runs.iter().map(f).collect::<Vec<_>>())
        };
        Ok(FrameStats {
            threads,
            seconds: per(&|s| s.seconds),
            tiles_per_second: per(&|s| s.tiles as f64 / s.seconds),
            camera_rays_per_second: per(&|s| s.rays.camera as f64 / s.seconds),
            shadow_rays_per_second: per(&|s| s.rays.shadow as f64 / s.seconds),
            mrays_per_second: per(&|s| (s.rays.camera + s.rays.shadow) as f64 / s.seconds / 1e6),
        })
    };
    let all_threads = measure(all)?;
    let one_thread = measure(1)?;
    let pixels = scene.film.width as f64 * scene.film.height as f64;
    Ok(BenchReport {
        scene: path.display().to_string(),
        film: (scene.film.width, scene.film.height, scene.film.samples),
        primitives: geometry.counts(),
        load_seconds,
        bvh_build_seconds: geometry.build_seconds,
        tiles: warm.tiles,
        camera_rays: warm.rays.camera,
        shadow_rays: warm.rays.shadow,
        camera_rays_per_pixel: warm.rays.camera as f64 / pixels,
        shadow_rays_per_pixel: warm.rays.shadow as f64 / pixels,
        thread_scaling: one_thread.seconds.median / all_threads.seconds.median,
        all_threads,
        one_thread,
        breakdown: breakdown(&scene, &geometry, options.terminator_fix),
    })
}

/// Times, single-threaded over one centre sample per pixel (camera rays in the renderer's
/// bundles, see [`TileBundles`]): camera rays with closest hit only; the same plus a shadow ray
/// to every light from every hit (no shading); and full tracing.
fn breakdown(scene: &Scene, geometry: &Geometry, terminator_fix: bool) -> Breakdown {
    let camera = Camera::perspective(&scene.camera, scene.film.width, scene.film.height);
    let integrator = Integrator {
        scene,
        geometry,
        camera,
        terminator_fix,
    };
    // Every pixel-centre ray, block by block as the renderer bundles them.
    let each_camera_ray = |f: &mut dyn FnMut(&Ray, Option<&Bundle>)| {
        for tile in render::tiles(scene.film.width, scene.film.height, render::BLOCK) {
            let bundles = TileBundles::new(&integrator, &tile);
            for y in tile.y..tile.y + tile.height {
                for x in tile.x..tile.x + tile.width {
                    let ray = camera.ray(x as f32 + 0.5, y as f32 + 0.5);
                    f(&ray, bundles.at(x, y));
                }
            }
        }
    };
    let time = |f: &mut dyn FnMut()| {
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let t = Instant::now();
            f();
            best = best.min(t.elapsed().as_secs_f64());
        }
        best
    };
    let mut sink = 0u64;
    let primary = time(&mut || {
        each_camera_ray(&mut |r, bundle| {
            sink += geometry.closest_hit_among(r, bundle).is_some() as u64;
        })
    });
    let shadows = scene.shadows;
    let with_shadows = time(&mut || {
        each_camera_ray(&mut |r, bundle| {
            if let Some(h) = geometry.closest_hit_among(r, bundle)
                && shadows
            {
                let p = r.at(h.t);
                for light in &scene.lights {
                    if let Some((l, d)) = light.direction_from(p) {
                        let start = crate::geometry::offset_ray_origin(
                            p - r.direction * (1e-4 * h.t),
                            l,
                            0.0,
                        );
                        sink += geometry.occluded(&Ray::new(start, l, d)) as u64;
                    }
                }
            }
        })
    });
    let full = time(&mut || {
        let mut counts = RayCounts::default();
        each_camera_ray(&mut |r, bundle| {
            sink += integrator
                .trace_object(r, bundle, &mut counts)
                .0
                .x
                .to_bits() as u64
                & 1;
        })
    });
    std::hint::black_box(sink);
    let full = full.max(with_shadows).max(1e-12);
    Breakdown {
        primary_traversal: primary / full,
        shadow_traversal: (with_shadows - primary).max(0.0) / full,
        shading_and_rest: (full - with_shadows).max(0.0) / full,
    }
}

/// The human-readable report.
pub fn format(r: &BenchReport) -> String {
    let line = |name: &str, s: &FrameStats| {
        format!(
            "  {name} ({} threads): {:.4} s/frame (min {:.4}, max {:.4}), {:.0} tiles/s, {:.2}M camera rays/s, {:.2}M shadow rays/s, {:.2} Mrays/s\n",
            s.threads,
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
        "{}: {}x{} at {} spp, {} spheres + {} triangles\n  load {:.4} s, BVH build {:.4} s\n  per frame: {} tiles, {} camera rays ({:.2}/pixel), {} shadow rays ({:.2}/pixel)\n{}{}  thread scaling: {:.2}x\n  time split: {:.0}% primary traversal, {:.0}% shadow traversal, {:.0}% shading and the rest",
        r.scene,
        r.film.0,
        r.film.1,
        r.film.2,
        r.primitives.0,
        r.primitives.1,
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
        100.0 * r.breakdown.primary_traversal,
        100.0 * r.breakdown.shadow_traversal,
        100.0 * r.breakdown.shading_and_rest,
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
