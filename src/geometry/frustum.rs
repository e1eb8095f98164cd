//! Which primitives a bundle of rays from one point can meet: the four planes of a pyramid
//! from the camera through a block of pixels, and a conservative test of boxes against it.
//!
//! The renderer traverses each BVH once per block of pixels with this pyramid (see
//! [`super::Geometry::bundle`]); when only a few primitives can be met, each camera ray of the
//! block tests just those instead of traversing the BVH again.

use glam::Vec3;

/// The pyramid with apex `origin` spanned by four edge directions: every ray from the apex
/// whose direction is a positive combination of them lies inside it.
#[derive(Clone, Copy, Debug)]
pub struct Frustum {
    origin: Vec3,
    /// Inward normals of the four side planes (all through `origin`).
    normals: [Vec3; 4],
}

/// Relative slack of the plane tests: rays rounded to f32 stray from the ideal pyramid by a few
/// units in the last place (10⁻⁷ of their length); boxes are only culled when they lie beyond a
/// plane by more than 10⁻⁵ of their distance from the apex, a hundred times that.
const SLACK: f32 = 1e-5;

impl Frustum {
    /// The pyramid from `origin` through `edges`, four directions in cyclic order (either way
    /// round); `None` when they do not span a proper pyramid (parallel or degenerate edges).
    pub fn new(origin: Vec3, edges: [Vec3; 4]) -> Option<Self> {
        // Each edge's unit direction once: every plane below checks all four.
        let units = edges.map(Vec3::normalize_or_zero);
        let center = units.iter().sum::<Vec3>();
        let mut normals = [Vec3::ZERO; 4];
        for (i, normal) in normals.iter_mut().enumerate() {
            let n = edges[i].cross(edges[(i + 1) % 4]).normalize_or_zero();
            // Inward: the pyramid's central direction lies on the positive side.
            let n = if n.dot(center) < 0.0 { -n } else { n };
            // Every edge must lie on the inner side too, or the corners were not cyclic.
            if n == Vec3::ZERO || !n.is_finite() || units.iter().any(|&e| n.dot(e) < -SLACK) {
                return None;
            }
            *normal = n;
        }
        Some(Self { origin, normals })
    }

    /// Whether the box `min`..`max` may meet the pyramid. False only when the whole box lies
    /// outside one side plane (by more than the slack): then no ray of the bundle can reach it.
    #[inline(always)]
    pub fn may_touch(&self, min: Vec3, max: Vec3) -> bool {
        let center = 0.5 * (min + max) - self.origin;
        let half = 0.5 * (max - min);
        // The box corner farthest along each normal.
        let farthest = self.normals.map(|n| n.dot(center) + n.abs().dot(half));
        // A box with its farthest corners inside every plane is kept without the slack, whose
        // two square roots only a box outside a plane needs.
        if farthest.iter().all(|&f| f >= 0.0) {
            return true;
        }
        let reach = center.length() + half.length();
        farthest.iter().all(|&f| f >= -SLACK * reach)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pyramid looking down −z with a 90° square opening.
    fn pyramid() -> Frustum {
        let edges = [
            Vec3::new(-1.0, -1.0, -1.0),
            Vec3::new(1.0, -1.0, -1.0),
            Vec3::new(1.0, 1.0, -1.0),
            Vec3::new(-1.0, 1.0, -1.0),
        ];
        Frustum::new(Vec3::ZERO, edges).expect("a proper pyramid")
    }

    #[test]
    fn boxes_inside_across_and_outside_the_pyramid() {
        let f = pyramid();
        let cube = |c: Vec3, r: f32| (c - Vec3::splat(r), c + Vec3::splat(r));
        let inside = cube(Vec3::new(0.0, 0.0, -5.0), 0.5);
        let across_side = cube(Vec3::new(5.0, 0.0, -5.0), 0.5);
        let beside = cube(Vec3::new(7.0, 0.0, -5.0), 0.5);
        let behind_apex = cube(Vec3::new(0.0, 0.0, 5.0), 0.5);
        let around_apex = cube(Vec3::ZERO, 0.1);
        assert!(f.may_touch(inside.0, inside.1));
        assert!(f.may_touch(across_side.0, across_side.1));
        assert!(!f.may_touch(beside.0, beside.1));
        assert!(!f.may_touch(behind_apex.0, behind_apex.1));
        assert!(f.may_touch(around_apex.0, around_apex.1));
    }

    #[test]
    fn every_ray_of_the_bundle_reaches_only_boxes_that_may_be_touched() {
        // Oracle: points on rays through the opening (positive combinations of the edges) lie
        // in boxes around them, which must never be culled; boxes well outside always are.
        let f = pyramid();
        let mut random = super::super::test_random(0x51ed_270b);
        for _ in 0..10_000 {
            let (u, v) = (random(), random());
            let t = 1.0 + 50.0 * (random() + 1.0);
            let point = t * Vec3::new(u, v, -1.0);
            let r = 1e-3 * t;
            assert!(f.may_touch(point - Vec3::splat(r), point + Vec3::splat(r)));
            let outside = t * Vec3::new(1.5 + u.abs(), v, -1.0);
            assert!(!f.may_touch(outside - Vec3::splat(r), outside + Vec3::splat(r)));
        }
    }

    #[test]
    fn degenerate_edges_give_no_pyramid() {
        let d = Vec3::new(0.0, 0.0, -1.0);
        assert!(Frustum::new(Vec3::ZERO, [d, d, d, d]).is_none());
        // Not cyclic: the edges cross over.
        let edges = [
            Vec3::new(-1.0, -1.0, -1.0),
            Vec3::new(1.0, 1.0, -1.0),
            Vec3::new(1.0, -1.0, -1.0),
            Vec3::new(-1.0, 1.0, -1.0),
        ];
        assert!(Frustum::new(Vec3::ZERO, edges).is_none());
    }
}
