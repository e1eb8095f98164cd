//! The committed gallery in renders/ is what the code renders now: every PNG there (but the
//! measurements in renders/reference/ and renders/report/) is rendered afresh the way
//! renders/regenerate.sh makes it and must agree within relMSE 1e-4, and every scene in
//! scenes/ and scenes/hard/ has its picture. After a change that moves an image, run
//! `bash renders/regenerate.sh`.

mod common;

use std::path::{Path, PathBuf};

use common::root;
use phongrt::PreparedScene;
use phongrt::image::compare::{compare, side_by_side};
use phongrt::image::{Image, read_exr, read_image, srgb_to_linear};
use phongrt::render::RenderOptions;
use phongrt::sphere_demo::SphereDemo;

/// How a gallery image is made, from its path below renders/.
fn recipe(name: &str) -> Option<Image> {
    let render = |scene: &str, terminator_fix: bool| {
        let options = RenderOptions {
            terminator_fix,
            ..RenderOptions::default()
        };
        let scene = PreparedScene::load(&root().join(scene)).unwrap_or_else(|e| panic!("{e}"));
        scene.render(&options).unwrap().image
    };
    Some(match name {
        "sphere.png" => SphereDemo::new(256).draw(),
        "comparison/meshes.png" | "comparison/textured.png" => {
            let scene = name.strip_prefix("comparison/")?.strip_suffix(".png")?;
            let reference = format!("renders/reference/{scene}.exr");
            let reference = read_exr(&root().join(reference)).unwrap();
            side_by_side(&render(&format!("scenes/{scene}.ron"), true), &reference)
        }
        "hard/terminator_before.png" => render("scenes/hard/terminator.ron", false),
        "hard/terminator_after.png" => render("scenes/hard/terminator.ron", true),
        _ => {
            let scene = format!("scenes/{}.ron", name.strip_suffix(".png")?);
            if !root().join(&scene).is_file() {
                return None;
            }
            render(&scene, true)
        }
    })
}

/// `image` as its PNG would hold it: through 8-bit sRGB and back to linear.
fn through_png(image: &Image) -> Image {
    let bytes = image.to_srgb8();
    let mut out = Image::new(image.width, image.height);
    for (p, c) in out.pixels.iter_mut().zip(bytes.chunks_exact(3)) {
        *p = glam::Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32)
            .map(|v| srgb_to_linear(v / 255.0));
    }
    out
}

fn pngs_below(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            pngs_below(&path, out);
        } else if path.extension().is_some_and(|e| e == "png") {
            out.push(path);
        }
    }
}

#[test]
fn every_gallery_image_is_what_the_code_renders_now() {
    let renders = root().join("renders");
    let mut pngs = Vec::new();
    pngs_below(&renders, &mut pngs);
    pngs.retain(|p| {
        !p.starts_with(renders.join("reference")) && !p.starts_with(renders.join("report"))
    });
    pngs.sort();
    let mut failures = Vec::new();
    for png in &pngs {
        let name = png
            .strip_prefix(&renders)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let Some(fresh) = recipe(&name) else {
            failures.push(format!(
                "{name}: no recipe (add one here and in renders/regenerate.sh)"
            ));
            continue;
        };
        let committed = read_image(png).unwrap();
        match compare(&through_png(&fresh), &committed) {
            Some(m) if m.rel_mse <= 1e-4 => {}
            Some(m) => failures.push(format!(
                "{name}: relMSE {:.2e} against a fresh render",
                m.rel_mse
            )),
            None => failures.push(format!("{name}: size differs from a fresh render")),
        }
    }
    for scene in common::files_with_extension("scenes", "ron") {
        let png = renders
            .join(scene.file_stem().unwrap())
            .with_extension("png");
        if !pngs.contains(&png) {
            failures.push(format!("{}: no gallery image", scene.display()));
        }
    }
    for scene in common::files_with_extension("scenes/hard", "ron") {
        let stem = scene.file_stem().unwrap().to_string_lossy().into_owned();
        let names = if stem == "terminator" {
            vec![
                "terminator_before".to_string(),
                "terminator_after".to_string(),
            ]
        } else {
            vec![stem]
        };
        for name in names {
            if !pngs.contains(&renders.join("hard").join(format!("{name}.png"))) {
                failures.push(format!("{}: no gallery image {name}.png", scene.display()));
            }
        }
    }
    assert!(pngs.len() >= 20, "{pngs:?}");
    assert!(
        failures.is_empty(),
        "run `bash renders/regenerate.sh`:\n{}",
        failures.join("\n")
    );
}

#[test]
fn the_default_render_is_byte_for_byte_the_committed_one() {
    // `cargo run --release` overwrites renders/default.png: anything but the same bytes would
    // leave a fresh clone with a changed file.
    let image = PreparedScene::new(phongrt::scene::Scene::default_scene())
        .render(&RenderOptions::default())
        .unwrap()
        .image;
    let dir = std::env::temp_dir().join(format!("phongrt-gallery-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fresh = dir.join("default.png");
    phongrt::image::write_image(&image, &fresh, phongrt::image::ImageFormat::Png).unwrap();
    let same = std::fs::read(&fresh).unwrap()
        == std::fs::read(root().join("renders/default.png")).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(
        same,
        "renders/default.png is stale: run `bash renders/regenerate.sh`"
    );
}
