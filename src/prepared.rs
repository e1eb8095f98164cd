//! From a scene to an image in two calls: [`PreparedScene::load`] reads and validates a scene
//! file, loads its meshes and builds their BVHs; [`PreparedScene::render`] renders it.
//!
//! ```no_run
//! # fn main() -> Result<(), phongrt::Error> {
//! let scene = phongrt::PreparedScene::load("scenes/spheres.ron".as_ref())?;
//! let output = scene.render(&phongrt::render::RenderOptions::default())?;
//! phongrt::image::write_image(&output.image, "spheres.exr".as_ref(), phongrt::image::ImageFormat::Exr)?;
//! # Ok(())
//! # }
//! ```

use std::path::Path;

use crate::geometry::Geometry;
use crate::render::{Camera, RenderError, RenderOptions, RenderOutput};
use crate::scene::{InputError, Scene};
use crate::simd::Simd;

/// A validated scene with its geometry built, ready to render any number of times.
#[derive(Clone, Debug)]
pub struct PreparedScene {
    scene: Scene,
    geometry: Geometry,
}

impl PreparedScene {
    /// Reads, validates and loads the scene file at `path` and builds its BVHs.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        Ok(Self::new(Scene::load(path)?))
    }

    /// Builds the BVHs of a scene already loaded (and perhaps changed: a film size, samples).
    pub fn new(scene: Scene) -> Self {
        let geometry = Geometry::build(&scene.spheres, &scene.meshes);
        Self { scene, geometry }
    }

    /// The same scene, traced at `simd`'s instruction set level (the image is the same).
    pub fn with_simd(mut self, simd: Simd) -> Self {
        self.geometry = self.geometry.with_simd(simd);
        self
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Its geometry.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// Recoverable problems found while loading and building, for the user to see.
    pub fn warnings(&self) -> Vec<String> {
        let mut warnings = self.scene.warnings.clone();
        let degenerate = self.geometry.mesh_stats.degenerate_triangles;
        if degenerate > 0 {
            warnings.push(format!(
                "{degenerate} degenerate (zero-area) triangles were skipped"
            ));
        }
        warnings
    }

    /// Renders the scene through its own camera.
    pub fn render(&self, options: &RenderOptions) -> Result<RenderOutput, RenderError> {
        let film = self.scene.film;
        let camera = Camera::perspective(&self.scene.camera, film.width, film.height);
        self.render_with_camera(camera, options)
    }

    /// Renders the scene through `camera` (a front end's own, such as an orthographic one).
    pub fn render_with_camera(
        &self,
        camera: Camera,
        options: &RenderOptions,
    ) -> Result<RenderOutput, RenderError> {
        crate::render::render(&self.scene, &self.geometry, camera, options)
    }
}
