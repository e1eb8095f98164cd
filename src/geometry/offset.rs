//! Where a shadow ray starts: robust origin offsets and the shadow-terminator fix.
//!
//! [`offset_ray_origin`] moves a hit point off its surface by a bound on the point's own
//! floating-point error, in the spirit of Wächter and Binder ("A Fast and Robust Method for
//! Avoiding Self-Intersection", Ray Tracing Gems, 2019): the error of a computed hit point is a
//! few ulps of the largest magnitude that went into computing it (the point itself, and for a
//! sphere its center and radius, for a triangle its vertices), so the point is moved along the
//! geometric normal by 64 ulps of that magnitude. The offset is relative, so it is the same at
//! every scale and every distance from the origin, and it does not grow with the size of the
//! scene (a 1000-unit ground sphere does not make small shadows shift).
//!
//! [`shadow_terminator_origin`] follows Hanika, "Hacking the Shadow Terminator" (Ray Tracing Gems
//! II, 2021): on smooth-shaded triangles, the shadow ray starts from the point that the vertex
//! normals' tangent planes predict, not from the flat triangle, so coarse meshes do not show the
//! jagged shadow steps at the terminator.

use glam::Vec3;

/// The offset as a fraction of the magnitude: 2⁻¹⁷, which is 64 ulps (2⁻²³ each).
const RELATIVE_OFFSET: f32 = 1.0 / 131_072.0;

/// `point` moved off its surface along the unit `normal` (which must point to the side the new
/// ray leaves on). `magnitude` is the largest absolute coordinate that went into computing
/// `point` (the point's own coordinates are included here).
#[inline(always)]
pub fn offset_ray_origin(point: Vec3, normal: Vec3, magnitude: f32) -> Vec3 {
    let scale = magnitude
        .max(point.abs().max_element())
        .max(f32::MIN_POSITIVE);
    point + normal * (scale * RELATIVE_OFFSET)
}

/// Hanika's shadow-ray origin for a smooth triangle: the hit point with barycentric weights
/// `weights`, lifted onto the surface that the vertex normals' tangent planes describe. Points
/// only move outward (along the normals); where the flat triangle already lies above a tangent
/// plane, that vertex contributes no lift. `normals` must be oriented to the same side as the
/// geometric normal used for the offset.
#[inline(always)]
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
        for &p in &[0.0f32, 1e-7, 1e-3, 0.5, 3.0, 1e3, 1e5, 1e7] {
            let point = Vec3::new(p, -p, p);
            let moved = offset_ray_origin(point, Vec3::Y, 0.0);
            assert!(moved.y > point.y, "{p}: {moved}");
            assert_eq!(moved.x, point.x);
            // Far more than rounding, far less than anything visible.
            let step = (moved.y - point.y) as f64;
            assert!(
                step >= 32.0 * f64::from(f32::EPSILON) * p as f64,
                "{p}: {step}"
            );
            assert!(step <= 1e-5 * (p as f64).max(1e-30), "{p}: {step}");
        }
    }

    #[test]
    fn terminator_lift_is_zero_for_flat_normals_and_positive_for_bulging_ones() {
        let vertices = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let weights = [1.0 / 3.0; 3];
        let point = Vec3::new(1.0 / 3.0, 1.0 / 3.0, 0.0);
        let flat = shadow_terminator_origin(point, vertices, [Vec3::Z; 3], weights);
        assert!((flat - point).length() < 1e-6, "{flat}");
        // Normals tilted away from the center, as on a sphere: the surface bulges out.
        let c = Vec3::new(1.0 / 3.0, 1.0 / 3.0, -1.0);
        let normals = vertices.map(|v| (v - c).normalize());
        let lifted = shadow_terminator_origin(point, vertices, normals, weights);
        assert!(lifted.z > 1e-3, "{lifted}");
    }
}
