//! Where a packet of rays can meet anything: a capsule, every point within `radius` of the
//! segment from `start` to `end`, that holds each ray from its origin to its end.
//!
//! Shadow rays towards one point light end near one point, and those towards a directional
//! light run parallel, so the capsule of a block's shadow rays is thin, and a sphere that lies
//! outside it is hit by none of them: [`super::Geometry::packet_occluded`] tests only the
//! spheres that [`Beam::may_meet`]. With more than [`LANE_SPHERES`] spheres, those are found
//! by walking the spheres' BVH with the capsule ([`spheres_in_beam`]), and a packet whose
//! capsule holds too many of them traverses the BVH ray by ray. The capsule is padded well
//! beyond the rounding of its own arithmetic and of the sphere test, so a sphere it leaves out
//! is one the test would find no hit on, and the answers are the same as testing every sphere.

use glam::{Vec3, Vec3A};

use super::accel::{Positions, Region};
use super::{Accel, Ray, Sphere};

/// The capsule's padding, relative to the magnitudes involved: several hundred times the f32
/// rounding of each step, and small enough to cull spheres a shadow ray passes at a distance.
const SLACK: f32 = 1e-4;

/// A capsule holding every ray of a packet, from its origin to its end.
#[derive(Clone, Copy, Debug)]
pub struct Beam {
    start: Vec3A,
    end: Vec3A,
    radius: f32,
    /// The largest coordinate or length involved, which the padding is relative to.
    scale: f32,
}

impl Beam {
    /// The capsule of `rays`, or `None` where it would hold nothing useful (no rays, or one
    /// starting before its origin). Rays longer than the distance to the far side of `bounds`
    /// (min, max; everything they could meet lies inside it), unbounded ones included, are
    /// followed only that far.
    #[inline(always)]
    pub fn new(rays: &[Ray], bounds: (Vec3, Vec3)) -> Option<Self> {
        let first = rays.first()?;
        let (mut low, mut high) = (Vec3A::from(first.origin), Vec3A::from(first.origin));
        let mut before_origin = false;
        for ray in rays {
            let o = Vec3A::from(ray.origin);
            low = low.min(o);
            high = high.max(o);
            before_origin |= ray.tmin < 0.0;
        }
        if before_origin {
            return None;
        }
        let (origin_mid, origin_radius) = ((low + high) * 0.5, (high - low).length() * 0.5);
        let (box_low, box_high) = (Vec3A::from(bounds.0), Vec3A::from(bounds.1));
        let (box_mid, box_radius) = (
            (box_low + box_high) * 0.5,
            (box_high - box_low).length() * 0.5,
        );
        // Every point of the bounds lies within this distance of every origin.
        let reach = (origin_radius + (box_mid - origin_mid).length() + box_radius) * (1.0 + SLACK);
        let (mut end_low, mut end_high) = (end(first, reach), end(first, reach));
        for ray in rays {
            let e = end(ray, reach);
            end_low = end_low.min(e);
            end_high = end_high.max(e);
        }
        let (end_mid, end_radius) = (
            (end_low + end_high) * 0.5,
            (end_high - end_low).length() * 0.5,
        );
        let scale = origin_mid.abs().max(end_mid.abs()).max_element().max(reach);
        Some(Self {
            start: origin_mid,
            end: end_mid,
            radius: origin_radius.max(end_radius),
            scale,
        })
    }

    /// Whether `sphere` may meet a ray of the packet: false only when it lies wholly outside
    /// the capsule, with room to spare for rounding.
    #[inline(always)]
    pub fn may_meet(&self, sphere: &Sphere) -> bool {
        self.may_meet_ball(Vec3A::from(sphere.center), sphere.radius)
    }

    /// Whether the ball of `radius` around `center` may meet the capsule.
    #[inline(always)]
    fn may_meet_ball(&self, center: Vec3A, radius: f32) -> bool {
        let axis = self.end - self.start;
        let along = axis.length_squared();
        let s = if along > 0.0 {
            ((center - self.start).dot(axis) / along).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let gap = (center - (self.start + s * axis)).length_squared();
        let padding = SLACK * (self.scale + center.abs().max_element() + radius + self.radius);
        let reach = radius + self.radius + padding;
        // A NaN anywhere keeps the ball.
        gap <= reach * reach || gap.is_nan() || reach.is_nan()
    }
}

/// The most spheres a packet's shadow rays test, [`SPHERE_RAYS`](super::SPHERE_RAYS) rays at
/// a time, rather than traverse their BVH ray by ray (on 48 spheres, keeping up to 8 left more
/// packets to single rays, and up to 32 saved nothing more); scenes with at most this many
/// spheres test each against the capsule without walking their BVH.
pub const LANE_SPHERES: usize = 16;

/// Nodes of the spheres' BVH that [`spheres_in_beam`] visits before it gives up, which bounds
/// the walk wasted where a capsule holds too many spheres (on 48 spheres, 8 cost more and 32
/// saved nothing).
const BEAM_NODES: usize = 16;

/// What a beam may reach of the spheres' BVH: boxes and spheres that may meet the capsule.
impl Region<Sphere> for Beam {
    #[inline(always)]
    fn may_reach_box(&self, min: Vec3, max: Vec3) -> bool {
        let (min, max) = (Vec3A::from(min), Vec3A::from(max));
        self.may_meet_ball((min + max) * 0.5, (max - min).length() * 0.5)
    }

    #[inline(always)]
    fn may_reach(&self, sphere: &Sphere) -> bool {
        self.may_meet(sphere)
    }
}

/// The BVH positions of the spheres that may meet one of `rays`: those inside the rays'
/// [`Beam`], found among at most [`LANE_SPHERES`] spheres directly and among more by walking
/// their BVH ([`Accel::gather`]), which finds every sphere a ray can hit. `None` when the rays
/// should traverse the BVH one by one instead: more than [`LANE_SPHERES`] spheres in the beam,
/// more than [`BEAM_NODES`] nodes to walk, or no beam (rays starting before their origin) with
/// more than [`LANE_SPHERES`] spheres.
#[inline(always)]
pub(super) fn spheres_in_beam(
    spheres: &Accel<Sphere>,
    rays: &[Ray],
) -> Option<Positions<LANE_SPHERES>> {
    let primitives = &spheres.primitives;
    let mut kept = Positions::default();
    let beam = Beam::new(rays, spheres.bounds());
    if primitives.len() <= LANE_SPHERES {
        // A plain index loop, as elsewhere in the per-packet code.
        #[allow(clippy::needless_range_loop)]
        for position in 0..primitives.len() {
            let may_meet = match &beam {
                Some(beam) => beam.may_meet(&primitives[position]),
                None => true,
            };
            if may_meet {
                kept.push(position, LANE_SPHERES);
            }
        }
        return Some(kept);
    }
    let beam = beam?;
    spheres
        .gather::<_, _, BEAM_NODES>(&beam, &mut kept, LANE_SPHERES)
        .then_some(kept)
}

/// Where `ray` ends, followed at most `reach` far.
#[inline(always)]
fn end(ray: &Ray, reach: f32) -> Vec3A {
    Vec3A::from(ray.origin) + ray.tmax.min(reach) * Vec3A::from(ray.direction)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::test_random;

    /// Packets like a block's shadow rays: origins scattered over a patch, towards a point
    /// light, along one direction, or anywhere.
    fn packets() -> Vec<Vec<Ray>> {
        let mut random = test_random(0x05ee_dbea);
        let mut out = Vec::new();
        for round in 0..300 {
            let scale = [1e-3_f32, 1.0, 1e3, 1e5][round % 4];
            let offset = Vec3::new(random(), random(), random()) * scale * 10.0;
            let light = offset + Vec3::new(random(), random() + 2.0, random()) * scale * 3.0;
            let parallel = Vec3::new(random(), 1.0, random()).normalize();
            let rays = (0..1 + round % 64)
                .map(|_| {
                    let o = offset + Vec3::new(random(), random() * 0.1, random()) * scale;
                    match round % 3 {
                        0 => {
                            let to = light - o;
                            Ray::new(o, to.normalize(), to.length() * 0.99)
                        }
                        1 => Ray::new(o, parallel, f32::INFINITY),
                        _ => Ray::new(
                            o,
                            Vec3::new(random(), random(), random()).normalize(),
                            random().abs() * scale * 20.0,
                        ),
                    }
                })
                .collect();
            out.push(rays);
        }
        out
    }

    #[test]
    fn culled_spheres_meet_none_of_the_rays() {
        let mut random = test_random(0x0ca7_501e);
        let (mut culled, mut kept) = (0, 0);
        for rays in packets() {
            let scale = rays[0].origin.abs().max_element().max(1e-3);
            let spheres: Vec<Sphere> = (0..40)
                .map(|_| Sphere {
                    center: rays[0].origin + Vec3::new(random(), random(), random()) * scale * 4.0,
                    radius: random().abs() * scale,
                    material: 0,
                })
                .collect();
            let bounds = spheres.iter().fold(
                (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |(lo, hi), s| (lo.min(s.center - s.radius), hi.max(s.center + s.radius)),
            );
            let beam = Beam::new(&rays, bounds).unwrap();
            for sphere in &spheres {
                if beam.may_meet(sphere) {
                    kept += 1;
                    continue;
                }
                culled += 1;
                for ray in &rays {
                    assert_eq!(sphere.intersect(ray), f32::INFINITY, "{sphere:?} {ray:?}");
                }
            }
        }
        // The test means something only if the capsule culls and keeps spheres.
        assert!(culled > 1000 && kept > 1000, "{culled} culled, {kept} kept");
    }

    #[test]
    fn spheres_found_through_the_bvh_include_every_sphere_a_ray_hits() {
        let mut random = test_random(0x0b5e_a3c4);
        let (mut answered, mut culled, mut too_many) = (0, 0, 0);
        for (round, rays) in packets().into_iter().enumerate() {
            let scale = rays[0].origin.abs().max_element().max(1e-3);
            // 12 to 400 spheres, from few enough to test directly to a deep tree, some of them
            // large beside small ones (as a ground sphere), so that node boxes are coarse.
            let count = [12, 40, 150, 400][round % 4];
            let spheres: Vec<Sphere> = (0..count)
                .map(|k| Sphere {
                    center: rays[0].origin + Vec3::new(random(), random(), random()) * scale * 6.0,
                    radius: random().abs() * scale * if k == 0 { 3.0 } else { 0.3 },
                    material: 0,
                })
                .collect();
            let accel = Accel::<Sphere>::build(&spheres).unwrap();
            let Some(kept) = spheres_in_beam(&accel, &rays) else {
                too_many += 1;
                continue;
            };
            answered += 1;
            culled += accel.len() - kept.len();
            for (position, sphere) in accel.primitives.iter().enumerate() {
                if kept.contains(&(position as u32)) {
                    continue;
                }
                for ray in &rays {
                    assert_eq!(sphere.intersect(ray), f32::INFINITY, "{sphere:?} {ray:?}");
                }
            }
        }
        // Meaningful only if packets get answers that leave spheres out, and others fall back.
        assert!(
            answered > 50 && culled > 5000 && too_many > 10,
            "{answered} answered, {culled} culled, {too_many} too many"
        );
    }

    #[test]
    fn spheres_grazed_by_a_ray_are_kept() {
        // A sphere a ray passes just inside its surface, at every scale and far from the origin.
        for scale in [1e-3_f32, 1.0, 1e3, 1e5] {
            let o = Vec3::new(3.0, -2.0, 7.0) * scale * 100.0;
            let d = Vec3::new(1.0, 2.0, -0.5).normalize();
            let ray = Ray::new(o, d, 10.0 * scale);
            let side = d.cross(Vec3::Z).normalize();
            let sphere = Sphere {
                center: ray.at(5.0 * scale) + side * scale * 0.999,
                radius: scale,
                material: 0,
            };
            assert!(sphere.intersect(&ray) < f32::INFINITY);
            let beam = Beam::new(&[ray], (sphere.center - scale, sphere.center + scale)).unwrap();
            assert!(beam.may_meet(&sphere));
        }
    }

    #[test]
    fn nothing_is_culled_for_rays_before_their_origin_or_non_finite_rays() {
        let mut ray = Ray::new(Vec3::ZERO, Vec3::X, 1.0);
        ray.tmin = -1.0;
        assert!(Beam::new(&[ray], (Vec3::splat(-1.0), Vec3::ONE)).is_none());
        let far = Sphere {
            center: Vec3::splat(50.0),
            radius: 1.0,
            material: 0,
        };
        let broken = Ray::new(Vec3::splat(f32::INFINITY), Vec3::X, 1.0);
        let beam = Beam::new(&[broken], (Vec3::splat(-100.0), Vec3::splat(100.0))).unwrap();
        assert!(beam.may_meet(&far));
    }
}
