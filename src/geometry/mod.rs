//! Geometry: the primitives (spheres and triangles), their ray tests, the obvhs BVHs over them,
//! and the robust offsets that start shadow rays off a surface.
//!
//! The scene module hands over spheres and [`Mesh`]es already in world space; [`Geometry::build`]
//! puts each kind of primitive in its own CWBVH (two for very large sets, see [`Accel`]) so that
//! a scene without meshes never touches the triangle path and one without spheres never touches
//! the sphere path.

mod accel;
mod mesh;
mod offset;
mod ray;
mod sphere;
mod triangle;

pub use accel::{Accel, Geometry, Hit, HitKind, SPLIT_BUILD_MIN};
pub use mesh::{Mesh, MeshStats, Shading, TriangleInfo};
pub use offset::{offset_ray_origin, shadow_terminator_origin};
pub use ray::Ray;
pub use sphere::Sphere;
pub use triangle::{PackedTriangle, RayShear, Triangle};
