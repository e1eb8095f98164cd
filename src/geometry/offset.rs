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
//! [`inset_from_edges`] keeps the origin inside its triangle: a hit on an edge, rounded an ulp
//! past it, is outside the plane of the neighboring face too, and where the two meet at a crease
//! the normal offset runs parallel to that plane, so the shadow ray would cross the neighbor
//! right away. The point is moved the same relative distance inward from every edge it is closer
//! to than that; the weights that distance takes are computed per triangle ahead of rendering
//! ([`edge_insets`]), so that a hit away from the edges costs three comparisons.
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
    point + normal * offset_distance(point, magnitude)
}

/// How far [`offset_ray_origin`] moves `point`, whose coordinates were computed from ones up to
/// `magnitude` in size.
#[inline(always)]
pub fn offset_distance(point: Vec3, magnitude: f32) -> f32 {
    let scale = magnitude
        .max(point.abs().max_element())
        .max(f32::MIN_POSITIVE);
    scale * RELATIVE_OFFSET
}

/// For each edge of the triangle `vertices` (edge k lies opposite vertex k), the weight of
/// vertex k at which a point lies 64 ulps of the largest vertex coordinate inside that edge: that
/// distance over the triangle's height above the edge, at most 1/3 (the centroid's weight).
/// Computed once per triangle, for [`inset_from_edges`], from twice the triangle's area in f64
/// ([`super::Triangle::double_area`]), which thin triangles need; the edges' lengths need no
/// such care.
pub fn edge_insets(vertices: [Vec3; 3], double_area: f64) -> [f32; 3] {
    let [a, b, c] = vertices;
    let magnitude = super::Triangle { vertices }
        .magnitude()
        .max(f32::MIN_POSITIVE);
    // The height above edge k is twice the area over the edge's length.
    let inset = (f64::from(magnitude * RELATIVE_OFFSET) / double_area) as f32;
    let lengths = Vec3::new((c - b).length(), (a - c).length(), (b - a).length());
    (lengths * inset).min(Vec3::splat(1.0 / 3.0)).to_array()
}

/// The point with barycentric `weights` on the triangle `vertices`, moved inside every edge it
/// lies within the inset of (the weights raised to the triangle's [`edge_insets`] and
/// renormalized). Points farther inside are the weighted point itself.
#[inline(always)]
pub fn inset_from_edges(vertices: [Vec3; 3], weights: [f32; 3], insets: [f32; 3]) -> Vec3 {
    let [a, b, c] = vertices;
    if weights[0] >= insets[0] && weights[1] >= insets[1] && weights[2] >= insets[2] {
        return a * weights[0] + b * weights[1] + c * weights[2];
    }
    let moved = [0, 1, 2].map(|k| weights[k].max(insets[k]));
    let sum = moved[0] + moved[1] + moved[2];
    (a * moved[0] + b * moved[1] + c * moved[2]) / sum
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

    fn area(vertices: [Vec3; 3]) -> f64 {
        super::super::Triangle { vertices }.double_area().unwrap()
    }

    /// Distances of `p` inside each edge of the triangle, in f64 (negative outside).
    fn inside_by(vertices: [Vec3; 3], p: Vec3) -> [f64; 3] {
        let [a, b, c] = vertices.map(|v| v.as_dvec3());
        let n = (b - a).cross(c - a);
        let p = p.as_dvec3();
        [(b, c), (c, a), (a, b)]
            .map(|(u, v)| (v - u).cross(p - u).dot(n) / n.length() / (v - u).length())
    }

    #[test]
    fn inset_moves_edge_points_inside_and_leaves_inner_points() {
        let scales = [1e-3f32, 1.0, 1e3, 1e5];
        for &s in &scales {
            let vertices = [
                Vec3::new(1.0, 1.0, -1.0),
                Vec3::new(1.0, 1.0, 1.0),
                Vec3::new(1.0, -1.0, 1.0),
            ]
            .map(|v| v * s + Vec3::new(0.3, -2.0, 0.7) * s);
            let magnitude = super::super::Triangle { vertices }.magnitude();
            let inset = f64::from(magnitude * RELATIVE_OFFSET);
            // On each edge, at a vertex and a little outside: at least the inset inside every edge.
            for weights in [
                [0.0, 0.5, 0.5],
                [0.5, 0.0, 0.5],
                [0.3, 0.7, 0.0],
                [1.0, 0.0, 0.0],
                [-1e-6, 0.6, 0.400001],
            ] {
                let p = inset_from_edges(vertices, weights, edge_insets(vertices, area(vertices)));
                let [a, b, c] = vertices.map(|v| v.as_dvec3());
                let plain = a * f64::from(weights[0])
                    + b * f64::from(weights[1])
                    + c * f64::from(weights[2]);
                let moved = (p.as_dvec3() - plain).length();
                assert!(
                    moved <= 3.0 * inset,
                    "{s} {weights:?}: moved {moved}, inset {inset}"
                );
                for d in inside_by(vertices, p) {
                    assert!(d >= 0.9 * inset, "{s} {weights:?}: {d} < {inset}");
                }
            }
            // Well inside: the weighted point itself.
            let weights = [0.2, 0.3, 0.5];
            let [a, b, c] = vertices;
            assert_eq!(
                inset_from_edges(vertices, weights, edge_insets(vertices, area(vertices))),
                a * 0.2 + b * 0.3 + c * 0.5
            );
        }
        // A triangle narrower than the inset gives its centroid.
        let tiny = [
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1e-7, 0.0),
            Vec3::new(1.0, 0.0, 1e-7),
        ];
        let centroid = (tiny[0] + tiny[1] + tiny[2]) / 3.0;
        let p = inset_from_edges(tiny, [1.0, 0.0, 0.0], edge_insets(tiny, area(tiny)));
        assert!((p - centroid).length() < 1e-7, "{p} {centroid}");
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
