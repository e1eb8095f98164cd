//! Where a shadow ray starts: robust origin offsets and the shadow-terminator fix.
//!
//! [`offset_ray_origin`] follows Wächter and Binder, "A Fast and Robust Method for Avoiding
//! Self-Intersection" (Ray Tracing Gems, 2019): the hit point is moved along the geometric normal
//! by a fixed number of ulps of its own coordinates, which is proportional to the floating-point
//! error of the point, so it works at every distance from the origin. Near the origin, where ulps
//! become tiny, it moves by a small multiple of the scene's size instead, so the method is also
//! invariant under scaling the scene.
//!
//! [`shadow_terminator_origin`] follows Hanika, "Hacking the Shadow Terminator" (Ray Tracing Gems
//! II, 2021): on smooth-shaded triangles, the shadow ray starts from the point that the vertex
//! normals' tangent planes predict, not from the flat triangle, so coarse meshes do not show the
//! jagged shadow steps at the terminator.

use glam::{IVec3, Vec3};

/// Ulps moved along the normal, per unit of normal component.
const INT_SCALE: f32 = 256.0;
/// Below this fraction of the scene size a coordinate is moved by a float offset instead.
const ORIGIN_FRACTION: f32 = 1.0 / 32.0;
/// The float offset, as a fraction of the scene size.
const FLOAT_FRACTION: f32 = 1.0 / 65536.0;

/// `point` moved off its surface along the unit `normal` (which must point to the side the new
/// ray leaves on). `scene_scale` is the size of the scene's bounds.
#[inline]
pub fn offset_ray_origin(point: Vec3, normal: Vec3, scene_scale: f32) -> Vec3 {
    let int_offset = (INT_SCALE * normal).as_ivec3();
    let bits = IVec3::new(
        point.x.to_bits() as i32,
        point.y.to_bits() as i32,
        point.z.to_bits() as i32,
    );
    let moved = |bits: i32, p: f32, o: i32| -> f32 {
        f32::from_bits(if p < 0.0 { bits - o } else { bits + o } as u32)
    };
    let p_int = Vec3::new(
        moved(bits.x, point.x, int_offset.x),
        moved(bits.y, point.y, int_offset.y),
        moved(bits.z, point.z, int_offset.z),
    );
    let origin = ORIGIN_FRACTION * scene_scale;
    let float_offset = FLOAT_FRACTION * scene_scale;
    let pick = |p: f32, pi: f32, n: f32| {
        if p.abs() < origin {
            p + float_offset * n
        } else {
            pi
        }
    };
    Vec3::new(
        pick(point.x, p_int.x, normal.x),
        pick(point.y, p_int.y, normal.y),
        pick(point.z, p_int.z, normal.z),
    )
}

/// Hanika's shadow-ray origin for a smooth triangle: the hit point with barycentric weights
/// `weights`, lifted onto the surface that the vertex normals' tangent planes describe. Points
/// only move outward (along the normals); where the flat triangle already lies above a tangent
/// plane, that vertex contributes no lift. `normals` must be oriented to the same side as the
/// geometric normal used for the offset.
#[inline]
pub fn shadow_terminator_origin(
    point: Vec3,
    vertices: [Vec3; 3],
    normals: [Vec3; 3],
    weights: [f32; 3],
) -> Vec3 {
    // Each vertex k predicts the point projected onto its tangent plane where the flat point lies
    // below it; with weights summing to one, Σ w_k (P − below_k n_k) is P minus this lift.
    let mut lift = Vec3::ZERO;
    for k in 0..3 {
        let below = (point - vertices[k]).dot(normals[k]).min(0.0);
        lift -= weights[k] * below * normals[k];
    }
    point + lift
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_moves_off_the_surface_at_every_magnitude() {
        for &p in &[0.0f32, 1e-3, 0.5, 3.0, 1e3, 1e5] {
            let point = Vec3::new(p, p, p);
            let moved = offset_ray_origin(point, Vec3::Y, 10.0);
            assert!(moved.y > point.y, "{p}: {moved}");
            assert_eq!(moved.x, point.x);
        }
    }

    #[test]
    fn terminator_lift_is_zero_for_flat_normals_and_positive_for_bulging_ones() {
        let vertices = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let weights = [1.0 / 3.0; 3];
        let point = Vec3::new(1.0 / 3.0, 1.0 / 3.0, 0.0);
        let flat = shadow_terminator_origin(point, vertices, [Vec3::Z; 3], weights);
        assert!((flat - point).length() < 1e-6, "{flat}");
        // Normals tilted away from the centre, as on a sphere: the surface bulges out.
        let c = Vec3::new(1.0 / 3.0, 1.0 / 3.0, -1.0);
        let normals = vertices.map(|v| (v - c).normalize());
        let lifted = shadow_terminator_origin(point, vertices, normals, weights);
        assert!(lifted.z > 1e-3, "{lifted}");
    }
}
