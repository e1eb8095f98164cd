//! Geometry: the primitives (spheres and triangles), their ray tests, the obvhs BVHs over them,
//! and the robust offsets that start shadow rays off a surface.
//!
//! The scene module hands over spheres and [`Mesh`]es already in world space; [`Geometry::build`]
//! puts each kind of primitive in its own CWBVH (two for very large sets, see [`Accel`]) so that
//! a scene without meshes never touches the triangle path and one without spheres never touches
//! the sphere path. [`Geometry::bundle`] finds the few primitives a block of camera rays can
//! meet (through a [`Frustum`]), which those rays then test without traversing.

mod accel;
mod bundle;
mod frustum;
mod mesh;
mod offset;
mod ray;
mod sphere;
mod traverse;
mod triangle;

pub use accel::{Accel, Geometry, Hit, HitKind, SPLIT_BUILD_MIN};
pub use bundle::{BUNDLE_PRIMITIVES, Bundle};
pub use frustum::Frustum;
pub use mesh::{Mesh, MeshStats, Shading, TriangleInfo};
pub use offset::{offset_ray_origin, shadow_terminator_origin};
pub use ray::Ray;
pub use sphere::Sphere;
pub use triangle::{PackedTriangle, RayShear, Triangle};

/// A deterministic xorshift generator of numbers in [−1, 1], for the geometry tests.
#[cfg(test)]
pub(crate) fn test_random(mut state: u32) -> impl FnMut() -> f32 {
    move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as f32 / u32::MAX as f32 * 2.0 - 1.0
    }
}
