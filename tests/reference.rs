//! Every scene with a committed Mitsuba 3 reference (renders/reference/NAME.exr, made by
//! reference/make_references.sh) is rendered at its own sample count and compared: relMSE at
//! most 1e-4 and at most 0.1% bad pixels, both with the default adaptive sampling and with
//! uniform sampling. Mitsuba itself is not needed.

mod common;

use common::root;
use phongrt::PreparedScene;
use phongrt::image::compare::compare;
use phongrt::image::read_exr;
use phongrt::render::{RenderOptions, Sampling};
use phongrt::scene::Scene;

#[test]
fn every_referenced_scene_matches_mitsuba() {
    let references = common::files_with_extension("renders/reference", "exr");
    assert!(references.len() >= 5, "{references:?}");
    let mut failures = Vec::new();
    eprintln!("| scene | spp | sampling | camera rays/pixel | relMSE | bad pixels | mean FLIP |");
    eprintln!("|---|---|---|---|---|---|---|");
    for reference in references {
        let name = reference
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let scene = Scene::load(&root().join("scenes").join(format!("{name}.ron")))
            .unwrap_or_else(|e| panic!("{e}"));
        let theirs = read_exr(&reference).unwrap();
        for sampling in [RenderOptions::default().sampling, Sampling::Uniform] {
            let options = RenderOptions {
                sampling,
                ..Default::default()
            };
            let rendered = PreparedScene::new(scene.clone()).render(&options).unwrap();
            let (ours, stats) = (rendered.image, rendered.stats);
            let m = compare(&ours, &theirs).expect("same size");
            let label = if sampling == Sampling::Uniform {
                "uniform"
            } else {
                "adaptive"
            };
            eprintln!(
                "| {name} | {} | {label} | {:.2} | {:.2e} | {:.4}% | {:.4} |",
                scene.film.samples,
                stats.rays.camera as f64 / ours.pixels.len() as f64,
                m.rel_mse,
                m.bad_pixel_share * 100.0,
                m.mean_flip
            );
            if m.rel_mse > 1e-4 || m.bad_pixel_share > 1e-3 {
                failures.push(format!("{name} ({label}): {m:?}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
