//! Geometry: the primitives (spheres and triangles), their ray tests, the obvhs BVHs over them,
//! and the robust offsets that start shadow rays off a surface.
//!
//! The scene module hands over spheres and [`Mesh`]es already in world space; [`Geometry::build`]
//! puts each kind of primitive in its own wide BVH (two for very large sets, see [`Accel`]) so that
//! a scene without meshes never touches the triangle path and one without spheres never touches
//! the sphere path. [`Geometry::bundle`] finds the few primitives a block of camera rays can
//! meet (through a [`Frustum`]), which those rays then test without traversing
//! ([`Geometry::bundle_hits`]); the rays of other blocks traverse the BVHs together as a packet
//! ([`Geometry::packet_hits`]). All three ways find the same hit for a ray. A packet of shadow
//! rays tests only the spheres near it (inside its [`Beam`]). The queries run at
//! the instruction set level chosen once at run time ([`crate::simd`]).

mod accel;
mod beam;
mod bundle;
mod frustum;
mod mesh;
mod offset;
mod packet;
mod queries;
mod ray;
mod sphere;
mod triangle;
mod wide;

pub use accel::{Accel, SPLIT_BUILD_MIN};
pub use beam::{Beam, LANE_SPHERES};
pub use bundle::{BUNDLE_PRIMITIVES, Bundle};
pub use frustum::Frustum;
pub use mesh::{Mesh, MeshStats, Shading, TriangleInfo};
pub use offset::{
    edge_insets, inset_from_edges, offset_distance, offset_ray_origin, shadow_terminator_origin,
};
pub use packet::{
    BoxPlanes, LANES, LaneHits, LaneRays, LaneTriangleRays, Lanes, PACKET, PORTABLE_LANES,
    PacketLanes, lanes_box_hits_portable, lanes_triangle_portable,
};
pub use queries::{Geometry, Hit, HitKind};
pub use ray::Ray;
pub use sphere::{
    SPHERE_LANES, SPHERE_RAYS, Sphere, SphereRays, SurfaceLanes, SurfacePoints,
    surface_points_portable,
};
pub use triangle::{PackedTriangle, RayShear, Triangle};
pub use wide::{WideBvh, WideNode, WideRay, wide_node_hits_portable};

/// A deterministic xorshift generator of numbers in [−1, 1], for tests.
#[cfg(test)]
pub(crate) fn test_random(mut state: u32) -> impl FnMut() -> f32 {
    move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as f32 / u32::MAX as f32 * 2.0 - 1.0
    }
}
