//! A ray with the per-ray constants that the triangle and box tests share.

use glam::Vec3;

use super::triangle::RayShear;

/// A ray `origin + t · direction` for `t` in `(tmin, tmax)`; `direction` is a unit vector.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: Vec3,
    /// Unit direction.
    pub direction: Vec3,
    /// Hits at or below this distance are ignored.
    pub tmin: f32,
    /// Hits at or beyond this distance are ignored.
    pub tmax: f32,
}

impl Ray {
    /// A ray that meets nothing (an empty interval), for buffers of rays before they are filled.
    pub const UNUSED: Ray = Ray {
        origin: Vec3::ZERO,
        direction: Vec3::Z,
        tmin: 0.0,
        tmax: 0.0,
    };

    /// A ray from `origin` along the unit vector `direction` up to `tmax`.
    #[inline(always)]
    pub fn new(origin: Vec3, direction: Vec3, tmax: f32) -> Self {
        Self {
            origin,
            direction,
            tmin: 0.0,
            tmax,
        }
    }

    /// The point at distance `t`.
    #[inline(always)]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.direction
    }

    /// The shear constants of the watertight triangle test for this ray.
    #[inline(always)]
    pub fn shear(&self) -> RayShear {
        RayShear::new(self.direction)
    }
}
