//! Every scene with a committed Mitsuba 3 reference (renders/reference/NAME.exr, made by
//! reference/make_references.sh) is rendered at its own sample count and compared: relMSE at
//! most 1e-4 and at most 0.1% bad pixels. Mitsuba itself is not needed.

mod common;

use common::{render_scene, root};
use phongrt::compare::compare;
use phongrt::image::read_exr;
use phongrt::scene::Scene;

#[test]
fn every_referenced_scene_matches_mitsuba() {
    let dir = root().join("renders/reference");
    let mut references: Vec<_> = std::fs::read_dir(&dir)
        .expect("renders/reference exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "exr"))
        .collect();
    references.sort();
    assert!(references.len() >= 5, "{references:?}");
    let mut failures = Vec::new();
    eprintln!("| scene | spp | relMSE | bad pixels | mean FLIP |");
    eprintln!("|---|---|---|---|---|");
    for reference in references {
        let name = reference
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let scene = Scene::load(&root().join("scenes").join(format!("{name}.ron")))
            .unwrap_or_else(|e| panic!("{e}"));
        let ours = render_scene(&scene);
        let theirs = read_exr(&reference).unwrap();
        let m = compare(&ours, &theirs).expect("same size");
        eprintln!(
            "| {name} | {} | {:.2e} | {:.4}% | {:.4} |",
            scene.film.samples,
            m.rel_mse,
            m.bad_pixel_share * 100.0,
            m.mean_flip
        );
        if m.rel_mse > 1e-4 || m.bad_pixel_share > 1e-3 {
            failures.push(format!("{name}: {m:?}"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
