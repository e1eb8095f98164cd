//! Helpers shared by the integration tests: render RON text or scene files, and an independent
//! f64 pinhole camera for computing expected pixels.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3};
use phongrt::PreparedScene;
use phongrt::image::Image;
use phongrt::render::RenderOptions;
use phongrt::scene::Scene;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The files in `dir` (relative to the repository root) ending in `.ext`, sorted.
pub fn files_with_extension(dir: &str, ext: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
        .unwrap_or_else(|e| panic!("{dir}: {e}"))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    files
}

/// Parses scene text whose mesh paths are relative to `tests/data`.
pub fn scene_from(text: &str) -> Scene {
    Scene::from_ron(text, Path::new("test.ron"), &root().join("tests/data"))
        .unwrap_or_else(|e| panic!("test scene is invalid: {e}"))
}

/// Renders a scene with default options.
pub fn render_scene(scene: &Scene) -> Image {
    render_scene_with(scene, &RenderOptions::default())
}

/// Renders a scene with the given options.
pub fn render_scene_with(scene: &Scene, options: &RenderOptions) -> Image {
    PreparedScene::new(scene.clone())
        .render(options)
        .expect("render")
        .image
}

/// Renders scene text (see [`scene_from`]).
pub fn render_text(text: &str) -> Image {
    render_scene(&scene_from(text))
}

/// Where the ray from `eye` along the unit direction `d` first meets the unit sphere at the
/// origin (`|eye + t d|² = 1`), and the discriminant `b² − c` of that equation, which shrinks to
/// zero at the silhouette; `None` when the ray misses or grazes it.
pub fn unit_sphere_hit(eye: DVec3, d: DVec3) -> Option<(DVec3, f64)> {
    let (b, c) = (eye.dot(d), eye.length_squared() - 1.0);
    let disc = b * b - c;
    (disc > 0.0).then(|| (eye + d * (-b - disc.sqrt()), disc))
}

/// An f64 pinhole camera written independently of the renderer's, from the documented
/// conventions: horizontal fov, pixel (0, 0) top-left, image +x = forward × up.
pub struct TestCamera {
    pub eye: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    tan: f64,
    width: f64,
    height: f64,
}

impl TestCamera {
    pub fn new(
        eye: DVec3,
        look_at: DVec3,
        up: DVec3,
        fov_deg: f64,
        width: u32,
        height: u32,
    ) -> Self {
        let forward = (look_at - eye).normalize();
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        Self {
            eye,
            forward,
            right,
            up,
            tan: (fov_deg.to_radians() / 2.0).tan(),
            width: width as f64,
            height: height as f64,
        }
    }

    /// Unit direction through the center of pixel (`x`, `y`).
    pub fn direction(&self, x: u32, y: u32) -> DVec3 {
        let sx = (2.0 * (x as f64 + 0.5) / self.width - 1.0) * self.tan;
        let sy = (1.0 - 2.0 * (y as f64 + 0.5) / self.height) * self.tan * self.height / self.width;
        (self.forward + sx * self.right + sy * self.up).normalize()
    }
}

/// The largest absolute channel difference between a pixel and an expected color.
pub fn diff(a: Vec3, b: DVec3) -> f64 {
    (a.as_dvec3() - b).abs().max_element()
}

/// A fresh temporary directory `phongrt-NAME-PID` holding `quad.obj`: the square y = 0,
/// |x|, |z| ≤ 1, with texture coordinates u = (x + 1)/2, v = (1 − z)/2.
pub fn dir_with_uv_quad(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("phongrt-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("quad.obj"),
        "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nvt 0 1\nvt 1 1\nvt 1 0\nvt 0 0\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n",
    )
    .unwrap();
    dir
}

/// The scene `text` as if it were `dir/scene.ron`.
pub fn scene_in(dir: &Path, text: &str) -> Scene {
    Scene::from_ron(text, &dir.join("scene.ron"), dir).unwrap_or_else(|e| panic!("{e}"))
}
