//! Cameras: the pinhole camera of scene files, and an orthographic one for front ends that need it.
//!
//! In RON: `camera: (position: (0.0, 2.0, 7.0), look_at: (0.0, 0.8, 0.0), up: (0.0, 1.0, 0.0), fov: 42.0)`.
//! `fov` is the horizontal field of view. Pixel (0, 0) is the top-left; +x in the image is the
//! camera's right (`forward × up`).

use std::ops::{Div, Mul, Sub};

use glam::{Vec3, Vec4};

use crate::geometry::{Frustum, Ray};
use crate::scene::CameraSpec;

/// How rays leave the film.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// A pinhole at `position`; `tan_half_fov` is tan(fov/2) for the horizontal fov.
    Perspective {
        /// tan of half the horizontal field of view.
        tan_half_fov: f32,
    },
    /// Parallel rays along `forward`; the film is `half_width` wide each side of `position`.
    Orthographic {
        /// Half the film's width in world units.
        half_width: f32,
    },
}

/// A camera with an orthonormal frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye (perspective) or film center (orthographic).
    pub position: Vec3,
    /// Unit viewing direction.
    pub forward: Vec3,
    /// Unit right vector, `forward × up`.
    pub right: Vec3,
    /// Unit up vector, orthogonal to `forward` and `right`.
    pub up: Vec3,
    /// The projection.
    pub projection: Projection,
    width: f32,
    height: f32,
}

impl Camera {
    /// The pinhole camera of a scene, for a `width` × `height` film.
    pub fn perspective(spec: &CameraSpec, width: u32, height: u32) -> Self {
        let tan_half_fov = libm::tanf(spec.fov_degrees.to_radians() * 0.5);
        Self::new(
            spec.position,
            spec.forward,
            spec.up,
            Projection::Perspective { tan_half_fov },
            width,
            height,
        )
    }

    /// A camera with the given frame and projection.
    pub fn new(
        position: Vec3,
        forward: Vec3,
        up: Vec3,
        projection: Projection,
        width: u32,
        height: u32,
    ) -> Self {
        let forward = forward.normalize();
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        Self {
            position,
            forward,
            right,
            up,
            projection,
            width: width as f32,
            height: height as f32,
        }
    }

    /// The ray through film position (`x`, `y`) in pixels, measured from the top-left corner.
    #[inline(always)]
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        self.rays([x], [y])[0]
    }

    /// [`Camera::ray`] through `N` film positions at once, four lanes of [`Vec4`] at a time (the
    /// same operations per lane, so the same bits; loops over arrays became scalar code).
    #[inline(always)]
    pub fn rays<const N: usize>(&self, x: [f32; N], y: [f32; N]) -> [Ray; N] {
        let mut rays = [Ray::new(self.position, self.forward, f32::INFINITY); N];
        let mut start = 0;
        while start < N {
            let lanes = (N - start).min(4);
            let (mut xs, mut ys) = ([0.0f32; 4], [0.0f32; 4]);
            xs[..lanes].copy_from_slice(&x[start..start + lanes]);
            ys[..lanes].copy_from_slice(&y[start..start + lanes]);
            let (origin, direction) = self.four_rays(Vec4::from(xs), Vec4::from(ys));
            let origin = [
                origin[0].to_array(),
                origin[1].to_array(),
                origin[2].to_array(),
            ];
            let direction = [
                direction[0].to_array(),
                direction[1].to_array(),
                direction[2].to_array(),
            ];
            for l in 0..lanes {
                let ray = &mut rays[start + l];
                ray.origin = Vec3::new(origin[0][l], origin[1][l], origin[2][l]);
                ray.direction = Vec3::new(direction[0][l], direction[1][l], direction[2][l]);
            }
            start += 4;
        }
        rays
    }

    /// The origins and directions (x, y and z lanes) of the rays through four film positions.
    #[inline(always)]
    fn four_rays(&self, x: Vec4, y: Vec4) -> ([Vec4; 3], [Vec4; 3]) {
        let (right, up, forward, position) = (self.right, self.up, self.forward, self.position);
        let (sx, sy) = self.film_coordinates(x, y);
        let film = [
            sx * right.x + sy * up.x,
            sx * right.y + sy * up.y,
            sx * right.z + sy * up.z,
        ];
        let mut origin = [
            Vec4::splat(position.x),
            Vec4::splat(position.y),
            Vec4::splat(position.z),
        ];
        let mut direction = [
            Vec4::splat(forward.x),
            Vec4::splat(forward.y),
            Vec4::splat(forward.z),
        ];
        match self.projection {
            Projection::Perspective { tan_half_fov } => {
                let d = [
                    forward.x + tan_half_fov * film[0],
                    forward.y + tan_half_fov * film[1],
                    forward.z + tan_half_fov * film[2],
                ];
                // Vec3::normalize's operations: 1 / sqrt of (x² + y²) + z².
                let length = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let scale = Vec4::ONE / length;
                direction = [d[0] * scale, d[1] * scale, d[2] * scale];
            }
            Projection::Orthographic { half_width } => {
                // `position + half_width * offset`, component by component.
                origin = [
                    position.x + half_width * film[0],
                    position.y + half_width * film[1],
                    position.z + half_width * film[2],
                ];
            }
        }
        (origin, direction)
    }

    /// The film coordinates of film position (`x`, `y`) in pixels: the film's width runs from
    /// −1 to 1, its height is scaled by the aspect ratio. Also lane by lane, for `T` = [`Vec4`].
    #[inline(always)]
    fn film_coordinates<T>(&self, x: T, y: T) -> (T, T)
    where
        T: Div<f32, Output = T> + Sub<f32, Output = T> + Mul<f32, Output = T>,
        f32: Mul<T, Output = T> + Sub<T, Output = T>,
    {
        let sx = 2.0 * x / self.width - 1.0;
        let sy = (1.0 - 2.0 * y / self.height) * (self.height / self.width);
        (sx, sy)
    }

    /// The offset from the film center of film position (`x`, `y`), with the film's width
    /// running from −1 to 1 (and its height scaled by the aspect ratio), along `right` and `up`.
    #[inline(always)]
    fn film_offset(&self, x: f32, y: f32) -> Vec3 {
        let (sx, sy) = self.film_coordinates(x, y);
        sx * self.right + sy * self.up
    }

    /// The pyramid holding every camera ray through film positions in `x0..=x1` × `y0..=y1`
    /// (perspective cameras only: orthographic rays share no apex).
    pub fn frustum(&self, x0: f32, y0: f32, x1: f32, y1: f32) -> Option<Frustum> {
        let Projection::Perspective { tan_half_fov } = self.projection else {
            return None;
        };
        let edge = |x: f32, y: f32| self.forward + tan_half_fov * self.film_offset(x, y);
        Frustum::new(
            self.position,
            [edge(x0, y0), edge(x1, y0), edge(x1, y1), edge(x0, y1)],
        )
    }

    /// The unit vector from `point` towards the viewer.
    #[inline(always)]
    pub fn view_from(&self, point: Vec3) -> Vec3 {
        match self.projection {
            Projection::Perspective { .. } => (self.position - point).normalize_or(-self.forward),
            Projection::Orthographic { .. } => -self.forward,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        let spec = CameraSpec {
            position: Vec3::ZERO,
            forward: -Vec3::Z,
            up: Vec3::Y,
            fov_degrees: 90.0,
        };
        Camera::perspective(&spec, 200, 100)
    }

    /// A ray of [`Camera::rays`], whatever its lane and the lane count, has the bits of the
    /// ray made with [`Vec3`] operations: `forward + tan · offset` normalized, or the film
    /// point `position + half_width · offset` looking along `forward`.
    #[test]
    fn rays_in_lanes_have_the_bits_of_vec3_rays() {
        let (position, forward, up) = (
            Vec3::new(0.3, 2.0, 7.5),
            Vec3::new(0.1, -0.3, -1.0),
            Vec3::Y,
        );
        for projection in [
            Projection::Perspective { tan_half_fov: 0.41 },
            Projection::Orthographic { half_width: 3.7 },
        ] {
            let c = Camera::new(position, forward, up, projection, 333, 201);
            let at = |l: usize| (l as f32 * 41.37 + 0.25, 200.9 - l as f32 * 23.11);
            let expected = |x: f32, y: f32| {
                let offset = c.film_offset(x, y);
                match projection {
                    Projection::Perspective { tan_half_fov } => {
                        (c.position, (c.forward + tan_half_fov * offset).normalize())
                    }
                    Projection::Orthographic { half_width } => {
                        (c.position + half_width * offset, c.forward)
                    }
                }
            };
            let check = |rays: &[Ray]| {
                for (l, ray) in rays.iter().enumerate() {
                    let (origin, direction) = expected(at(l).0, at(l).1);
                    assert_eq!(
                        ray.origin.to_array().map(f32::to_bits),
                        origin.to_array().map(f32::to_bits)
                    );
                    assert_eq!(
                        ray.direction.to_array().map(f32::to_bits),
                        direction.to_array().map(f32::to_bits)
                    );
                    assert_eq!((ray.tmin, ray.tmax), (0.0, f32::INFINITY));
                }
            };
            check(&c.rays([at(0).0], [at(0).1]));
            check(&c.rays(
                std::array::from_fn::<f32, 6, _>(|l| at(l).0),
                std::array::from_fn(|l| at(l).1),
            ));
            check(&c.rays(
                std::array::from_fn::<f32, 8, _>(|l| at(l).0),
                std::array::from_fn(|l| at(l).1),
            ));
        }
    }

    #[test]
    fn center_and_edges_follow_the_horizontal_fov() {
        let c = camera();
        let center = c.ray(100.0, 50.0);
        assert!((center.direction - -Vec3::Z).length() < 1e-6);
        // The right edge of the film is at 45° for a 90° horizontal fov.
        let right = c.ray(200.0, 50.0).direction;
        assert!(
            (right - Vec3::new(1.0, 0.0, -1.0).normalize()).length() < 1e-6,
            "{right}"
        );
        // The top edge is at atan(0.5): half the width, since the film is 2:1.
        let top = c.ray(100.0, 0.0).direction;
        assert!(
            (top - Vec3::new(0.0, 0.5, -1.0).normalize()).length() < 1e-6,
            "{top}"
        );
    }

    #[test]
    fn image_x_is_camera_right() {
        let c = camera();
        assert!(c.right.x > 0.99);
        assert!(c.ray(150.0, 50.0).direction.x > 0.0);
    }
}
