//! The runtime choice of instruction set changes no bit of any image: every scene in scenes/
//! and scenes/hard/ is rendered at every level this CPU supports and compared with the
//! portable level, and the binary's `PHONGRT_SIMD=portable` gives the same file as its default.

mod common;

use std::process::Command;

use phongrt::PreparedScene;
use phongrt::render::RenderOptions;
use phongrt::simd::{Level, Simd};

fn bits(image: &phongrt::image::Image) -> Vec<u32> {
    image
        .pixels
        .iter()
        .flat_map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

#[test]
fn every_scene_is_bit_identical_at_every_supported_level() {
    let mut files = common::files_with_extension("scenes", "ron");
    files.extend(common::files_with_extension("scenes/hard", "ron"));
    let levels = Simd::supported();
    eprintln!(
        "levels: {:?}",
        levels.iter().map(|s| s.level()).collect::<Vec<_>>()
    );
    for file in &files {
        let scene = PreparedScene::load(file).unwrap_or_else(|e| panic!("{e}"));
        let render = |simd: Simd| {
            let image = scene
                .clone()
                .with_simd(simd)
                .render(&RenderOptions::default())
                .unwrap()
                .image;
            bits(&image)
        };
        let portable = render(Simd::PORTABLE);
        for &simd in &levels[1..] {
            assert!(
                render(simd) == portable,
                "{}: {} differs from portable",
                file.display(),
                simd.level()
            );
        }
    }
    assert!(files.len() >= 15, "{files:?}");
}

#[test]
fn the_environment_variable_forces_the_portable_level_in_the_binary() {
    let dir = std::env::temp_dir().join(format!("phongrt-simd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = common::root().join("scenes/meshes.ron");
    let run = |level: Option<Level>, name: &str| {
        let mut command = Command::new(env!("CARGO_BIN_EXE_phongrt"));
        command
            .arg("render")
            .arg(&scene)
            .arg("-o")
            .arg(dir.join(name));
        if let Some(level) = level {
            command.env("PHONGRT_SIMD", level.name());
        } else {
            command.env_remove("PHONGRT_SIMD");
        }
        let out = command.output().unwrap();
        assert!(out.status.success(), "{out:?}");
        std::fs::read(dir.join(name)).unwrap()
    };
    assert_eq!(
        run(None, "default.exr"),
        run(Some(Level::Portable), "portable.exr")
    );
    let bench = Command::new(env!("CARGO_BIN_EXE_phongrt"))
        .args(["bench", "--frames", "1", "--json"])
        .arg(common::root().join("scenes/spheres.ron"))
        .env("PHONGRT_SIMD", "portable")
        .output()
        .unwrap();
    let report: serde_json::Value = serde_json::from_slice(&bench.stdout).unwrap();
    assert_eq!(report["simd"], "portable");
    std::fs::remove_dir_all(&dir).unwrap();
}
