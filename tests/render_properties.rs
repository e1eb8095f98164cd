//! Invariants of whole renders: determinism across threads and tiles, finite pixels in every
//! shipped scene, and agreement between the ray tracer and the equation-drawn sphere.

mod common;

use common::{render_scene, render_scene_with, root};
use phongrt::PreparedScene;
use phongrt::render::{RenderOptions, Sampling};
use phongrt::scene::{DEFAULT_SCENE, Scene};
use phongrt::sphere_demo::SphereDemo;

#[test]
fn bit_identical_across_thread_counts_and_tile_sizes() {
    let mut scene = Scene::load(&root().join("scenes/spot_shadow.ron")).unwrap();
    scene.film.samples = 16;
    let bits = |i: &phongrt::image::Image| -> Vec<u32> {
        i.pixels
            .iter()
            .flat_map(|p| p.to_array().map(f32::to_bits))
            .collect()
    };
    // One thread with 8-pixel tiles is the baseline; all threads (None), 32-pixel tiles, an odd
    // thread count with 16-pixel tiles, and 5-pixel tiles that cut the 8x8 blocks (so that a
    // block's refined pixels are traced in other groups) must give the same bits, adaptive and
    // uniform.
    for sampling in [RenderOptions::default().sampling, Sampling::Uniform] {
        let render = |threads: Option<usize>, tile: u32| {
            render_scene_with(
                &scene,
                &RenderOptions {
                    tile,
                    threads,
                    sampling,
                    ..Default::default()
                },
            )
        };
        let baseline = bits(&render(Some(1), 8));
        assert_eq!(
            baseline,
            bits(&render(None, 32)),
            "{sampling:?}: all threads, tile 32"
        );
        assert_eq!(
            baseline,
            bits(&render(Some(3), 16)),
            "{sampling:?}: 3 threads, tile 16"
        );
        assert_eq!(
            baseline,
            bits(&render(Some(2), 5)),
            "{sampling:?}: 2 threads, tile 5"
        );
    }
}

#[test]
fn every_shipped_scene_renders_finite_pixels() {
    let files = common::files_with_extension("scenes", "ron");
    assert!(files.len() >= 6, "{files:?}");
    for file in files {
        let scene = Scene::load(&file).unwrap_or_else(|e| panic!("{e}"));
        let image = render_scene(&scene);
        let bad = image.pixels.iter().filter(|p| !p.is_finite()).count();
        assert_eq!(bad, 0, "{}: {bad} non-finite pixels", file.display());
        assert!(
            image.pixels.iter().all(|p| p.min_element() >= 0.0),
            "{}",
            file.display()
        );
    }
}

#[test]
fn embedded_default_scene_is_the_shipped_file() {
    let shipped = std::fs::read_to_string(root().join("scenes/default.ron")).unwrap();
    assert_eq!(shipped, DEFAULT_SCENE);
    let scene = Scene::default_scene();
    assert!(!scene.spheres.is_empty() && !scene.lights.is_empty());
}

#[test]
fn ray_traced_sphere_matches_the_equation_drawn_one() {
    let demo = SphereDemo::new(129);
    let drawn = demo.draw();
    let (scene, camera) = demo.scene();
    let traced = PreparedScene::new(scene)
        .render_with_camera(camera, &RenderOptions::default())
        .unwrap()
        .image;
    let mut silhouette_mismatches = 0;
    let mut compared = 0;
    for (a, b) in drawn.pixels.iter().zip(&traced.pixels) {
        let on_a = *a != demo.background;
        let on_b = *b != demo.background;
        if on_a != on_b {
            silhouette_mismatches += 1;
            continue;
        }
        compared += 1;
        let d = (*a - *b).abs().max_element();
        assert!(d < 1e-4, "{a} vs {b}");
    }
    assert!(compared > 10_000);
    assert!(silhouette_mismatches <= 4, "{silhouette_mismatches}");
}

#[test]
fn edges_in_the_outer_half_of_border_pixels_are_antialiased() {
    // A wall whose edge lies a fifth of the way into the left column (camera: 90° fov, 20 px
    // wide, wall 10 units away, so column 0 spans x ∈ [−10, −9] there and the edge is at
    // x = −9.8). The box-filtered value of column 0 is 0.2 × the wall's 0.5; its center, and
    // every neighbor's, sees the black background, so only the border probe can notice.
    let image = common::render_text(&wall_scene(-29.8));
    for y in 0..20 {
        let edge = image.get(0, y);
        assert!(
            (edge - glam::Vec3::splat(0.1)).abs().max_element() < 0.015,
            "column 0, row {y}: {edge} (expected 0.1)"
        );
        assert_eq!(image.get(1, y), glam::Vec3::ZERO, "column 1, row {y}");
    }
}

#[test]
fn refined_pixels_get_the_second_half_of_their_samples_only_at_high_contrast() {
    // A wall (ambient 0.5) whose edge lies 0.3 of the way into column 10 of a 20-pixel-wide
    // view (90° fov, wall 10 units away: column c spans x ∈ [c − 10, c − 9]). Columns 9 and 10
    // see different objects at their centers, so both are refined; column 9's samples all see
    // the wall (no contrast: 32 of 64 samples), column 10's see wall and background (64).
    let scene = PreparedScene::new(common::scene_from(&wall_scene(-19.7)));
    let rendered = scene.render(&RenderOptions::default()).expect("render");
    let (image, stats) = (rendered.image, rendered.stats);
    assert_eq!(stats.refined_pixels, 40);
    // First pass: every center plus one probe per outer side of the border pixels.
    let first_pass = 20 * 20 + 2 * (20 + 20);
    assert_eq!(stats.rays.camera, first_pass + 40 * 32 + 20 * 32);
    for y in 0..20 {
        assert_eq!(image.get(9, y), glam::Vec3::splat(0.5), "row {y}");
        let edge = image.get(10, y);
        assert!(
            (edge - glam::Vec3::splat(0.15)).abs().max_element() < 0.01,
            "column 10, row {y}: {edge} (expected 0.15)"
        );
    }
}

/// A 20×20-pixel view (90° fov, 64 samples) of a wall 10 units away lit by ambient 0.5 alone,
/// moved `x` along x; column c sees x ∈ [c − 10, c − 9] of the wall's plane, whose 40-unit-wide
/// plane then ends at x = `x` + 20.
fn wall_scene(x: f32) -> String {
    format!(
        r#"Scene(
        camera: (position: (0.0, 0.0, 0.0), look_at: (0.0, 0.0, -1.0), fov: 90.0),
        film: (width: 20, height: 20, samples: 64),
        ambient: (0.5, 0.5, 0.5),
        materials: {{ "wall": (ka: (1.0, 1.0, 1.0), kd: (0.0, 0.0, 0.0)) }},
        objects: [ Mesh(path: "plane.obj", material: "wall", shading: Flat,
            transform: [Rotate(axis: (1.0, 0.0, 0.0), degrees: 90.0), Translate(({x:?}, 0.0, -10.0))]) ],
        lights: [],
    )"#
    )
}

#[test]
fn a_band_of_rows_renders_every_pixel_as_the_whole_film_does() {
    // Oracle: the same rows of a render of the whole film, bit for bit, with both sampling modes
    // and bands that start and end inside 8×8 blocks, at the film's edges and in the middle.
    for name in ["spot_shadow", "meshes"] {
        let scene = PreparedScene::load(&root().join(format!("scenes/{name}.ron"))).unwrap();
        let height = scene.scene().film.height;
        for sampling in [RenderOptions::default().sampling, Sampling::Uniform] {
            let options = RenderOptions {
                sampling,
                ..Default::default()
            };
            let whole = scene.render(&options).unwrap().image;
            for (first, end) in [
                (0, 8),
                (8, 40),
                (37, 38),
                (height - 13, height),
                (0, height),
            ] {
                let band = scene
                    .render(&RenderOptions {
                        rows: Some((first, end)),
                        ..options
                    })
                    .unwrap()
                    .image;
                let expected = whole.clone().rows(first, end - first);
                let bits = |i: &phongrt::image::Image| -> Vec<u32> {
                    i.pixels
                        .iter()
                        .flat_map(|p| p.to_array().map(f32::to_bits))
                        .collect()
                };
                assert!(
                    bits(&band) == bits(&expected),
                    "{name} {sampling:?} rows {first}..{end}"
                );
            }
        }
    }
}
