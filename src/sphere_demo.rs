//! A second front end for the shader: the seed assignment's shaded sphere, drawn pixel by pixel
//! from the sphere's equation, with no rays and no BVH.
//!
//! `phongrt sphere -o renders/sphere.png` draws it. For each pixel center (x, y) on an
//! orthographic film looking down −z, the point on the unit sphere is (x, y, √(1 − x² − y²)), its
//! normal is the point itself and the view vector is +z; [`crate::shade::shade`] does the rest.
//! [`SphereDemo::scene`] describes the same picture for the ray tracer, so a test can check that
//! both front ends agree.

use std::path::PathBuf;

use glam::Vec3;

use crate::geometry::Sphere;
use crate::image::Image;
use crate::render::{Camera, Projection};
use crate::scene::{CameraSpec, Film, Scene};
use crate::shade::{Falloff, Light, Material, shade};

/// The demo's film covers [−HALF_WIDTH, HALF_WIDTH]² around the unit sphere.
pub const HALF_WIDTH: f32 = 1.25;

/// The sphere, its material and its lights.
#[derive(Clone, Debug)]
pub struct SphereDemo {
    /// Film edge in pixels (the film is square).
    pub size: u32,
    /// The sphere's material.
    pub material: Material,
    /// Lights.
    pub lights: Vec<Light>,
    /// Ambient light.
    pub ambient: Vec3,
    /// Color outside the sphere.
    pub background: Vec3,
}

impl SphereDemo {
    /// The assignment's picture: a red plastic sphere with a white highlight, lit by a point
    /// light up and to the left, a dim directional fill light, and a little ambient light.
    pub fn new(size: u32) -> Self {
        Self {
            size,
            material: Material::new(
                Vec3::new(0.8, 0.1, 0.1),
                Vec3::new(0.7, 0.1, 0.1),
                Vec3::splat(0.5),
                40.0,
            ),
            lights: vec![
                Light::Point {
                    position: Vec3::new(-3.0, 3.0, 4.0),
                    color: Vec3::splat(1.0),
                    falloff: Falloff::None,
                },
                Light::Directional {
                    direction: Vec3::new(1.0, 0.5, -1.0).normalize(),
                    color: Vec3::new(0.1, 0.1, 0.2),
                },
            ],
            ambient: Vec3::splat(0.05),
            background: Vec3::ZERO,
        }
    }

    /// The world position of pixel (`px`, `py`)'s center on the film plane.
    fn film_point(&self, px: u32, py: u32) -> (f32, f32) {
        let s = self.size as f32;
        let x = (2.0 * (px as f32 + 0.5) / s - 1.0) * HALF_WIDTH;
        let y = (1.0 - 2.0 * (py as f32 + 0.5) / s) * HALF_WIDTH;
        (x, y)
    }

    /// Draws the sphere from its equation.
    pub fn draw(&self) -> Image {
        let mut image = Image::new(self.size, self.size);
        for py in 0..self.size {
            for px in 0..self.size {
                let (x, y) = self.film_point(px, py);
                let r2 = x * x + y * y;
                let color = if r2 <= 1.0 {
                    let point = Vec3::new(x, y, (1.0 - r2).sqrt());
                    shade(
                        point,
                        point,
                        Vec3::Z,
                        &self.material,
                        self.ambient,
                        &self.lights,
                        |_, _, _| 1.0,
                    )
                } else {
                    self.background
                };
                image.set(px, py, color);
            }
        }
        image
    }

    /// The same picture as a scene for the ray tracer, with the orthographic camera to render it
    /// through (shadows off: a lone sphere cannot shadow itself).
    pub fn scene(&self) -> (Scene, Camera) {
        let camera = Camera::new(
            Vec3::new(0.0, 0.0, 10.0),
            -Vec3::Z,
            Vec3::Y,
            Projection::Orthographic {
                half_width: HALF_WIDTH,
            },
            self.size,
            self.size,
        );
        let scene = Scene {
            path: PathBuf::from("<sphere demo>"),
            camera: CameraSpec {
                position: camera.position,
                forward: camera.forward,
                up: camera.up,
                fov_degrees: 90.0,
            },
            film: Film {
                width: self.size,
                height: self.size,
                samples: 1,
            },
            background: self.background,
            ambient: self.ambient,
            shadows: false,
            materials: vec![self.material],
            material_names: vec!["sphere".into()],
            spheres: vec![Sphere {
                center: Vec3::ZERO,
                radius: 1.0,
                material: 0,
            }],
            meshes: Vec::new(),
            lights: self.lights.clone(),
            origin: glam::DVec3::ZERO,
            warnings: Vec::new(),
            inputs: String::new(),
            textures: Vec::new(),
        };
        (scene, camera)
    }
}
