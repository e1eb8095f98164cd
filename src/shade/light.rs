//! Light sources: point, directional and spot lights with optional distance falloff.

use glam::Vec3;

/// How a point or spot light's intensity falls off with distance `d`.
///
/// In RON: left out (no falloff), `InverseSquare` (1/d²) or
/// `Attenuation(constant: 1.0, linear: 0.1, quadratic: 0.01)` (1/(c + l·d + q·d²)).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Falloff {
    /// Intensity constant with distance.
    #[default]
    None,
    /// Physical falloff, 1/d².
    InverseSquare,
    /// The classic OpenGL attenuation 1/(c + l·d + q·d²).
    Attenuation {
        /// Constant term `c`.
        constant: f32,
        /// Linear term `l`.
        linear: f32,
        /// Quadratic term `q`.
        quadratic: f32,
    },
}

impl Falloff {
    /// The attenuation factor at distance `d`.
    #[inline(always)]
    pub fn factor(&self, d: f32) -> f32 {
        match *self {
            Falloff::None => 1.0,
            Falloff::InverseSquare => 1.0 / (d * d),
            Falloff::Attenuation {
                constant,
                linear,
                quadratic,
            } => 1.0 / (constant + d * (linear + d * quadratic)),
        }
    }

    /// [`Falloff::factor`] of each of `distances`, in a loop the compiler runs in vector lanes
    /// (the choice of falloff is the same for all of them).
    #[inline(always)]
    pub fn factor_lanes<const N: usize>(&self, distances: &[f32; N]) -> [f32; N] {
        let mut out = [1.0; N];
        // A plain index loop: an iterator adaptor could be compiled apart from the caller's
        // instruction set level.
        for l in 0..N {
            out[l] = self.factor(distances[l]);
        }
        out
    }
}

/// A light source, as the shader sees it.
///
/// In RON:
///
/// ```ron
/// Point(position: (3.0, 6.0, 4.0), color: (30.0, 30.0, 28.0), falloff: InverseSquare),
/// Directional(direction: (-0.4, -1.0, -0.6), color: (0.1, 0.1, 0.1)),
/// Spot(position: (0.0, 5.5, 1.0), direction: (0.0, -1.0, -0.15), color: (45.0, 40.0, 35.0),
///      cutoff: 32.0, beam: 22.0, falloff: InverseSquare),
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// A point light radiating equally in all directions.
    Point {
        /// Where the light is.
        position: Vec3,
        /// Its color `C`.
        color: Vec3,
        /// Its distance falloff.
        falloff: Falloff,
    },
    /// A light infinitely far away; `direction` is the unit direction in which the light travels.
    Directional {
        /// Unit direction of travel.
        direction: Vec3,
        /// Its color `C`.
        color: Vec3,
    },
    /// A point light restricted to a cone around `direction`.
    Spot {
        /// Where the light is.
        position: Vec3,
        /// Unit axis of the cone.
        direction: Vec3,
        /// Its color `C`.
        color: Vec3,
        /// The cone's half-angles.
        cone: SpotCone,
        /// Its distance falloff.
        falloff: Falloff,
    },
}

/// A spot light's cone: full intensity within `beam` of the axis, none beyond `cutoff`, and a
/// linear ramp in angle between. The cosines of both angles are kept too, so that only
/// directions on the ramp need an arc cosine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotCone {
    cutoff: f32,
    beam: f32,
    cos_cutoff: f32,
    cos_beam: f32,
}

impl SpotCone {
    /// The cone with half-angles `cutoff` and `beam` in radians, `beam ≤ cutoff`.
    pub fn new(cutoff: f32, beam: f32) -> Self {
        Self {
            cutoff,
            beam,
            cos_cutoff: libm::cosf(cutoff),
            cos_beam: libm::cosf(beam),
        }
    }

    /// Half-angle in radians outside which the spot is dark.
    pub fn cutoff(&self) -> f32 {
        self.cutoff
    }

    /// Half-angle in radians of full intensity.
    pub fn beam(&self) -> f32 {
        self.beam
    }

    /// The spot factor of a direction at cosine `cos_theta` from the axis: 1 inside `beam`, 0
    /// outside `cutoff` and `(cutoff − θ)/(cutoff − beam)` between.
    #[inline(always)]
    pub fn factor(&self, cos_theta: f32) -> f32 {
        if cos_theta >= self.cos_beam {
            1.0
        } else if cos_theta <= self.cos_cutoff {
            0.0
        } else {
            self.ramp(libm::acosf(cos_theta.clamp(-1.0, 1.0)))
        }
    }

    /// The ramp's factor at angle `theta` from the axis.
    #[inline(always)]
    fn ramp(&self, theta: f32) -> f32 {
        // Within an ulp of either edge the angle can round past it.
        ((self.cutoff - theta) / (self.cutoff - self.beam)).clamp(0.0, 1.0)
    }

    /// [`SpotCone::factor`] of each lane's cosine, to the bit: every lane computes the ramp
    /// with `acos_lanes` and keeps it, 1 or 0 by select, so the lanes run as vector
    /// instructions without a call per lane.
    #[inline(always)]
    // The lane index runs over several arrays at once.
    #[allow(clippy::needless_range_loop)]
    pub fn factor_lanes(&self, cos_theta: &[f32; POINT_LANES]) -> [f32; POINT_LANES] {
        let mut clamped = [0.0; POINT_LANES];
        for l in 0..POINT_LANES {
            clamped[l] = cos_theta[l].clamp(-1.0, 1.0);
        }
        let theta = acos_lanes(&clamped);
        let mut out = [0.0; POINT_LANES];
        for l in 0..POINT_LANES {
            let ramp = self.ramp(theta[l]);
            out[l] = if cos_theta[l] >= self.cos_beam {
                1.0
            } else if cos_theta[l] <= self.cos_cutoff {
                0.0
            } else {
                ramp
            };
        }
        out
    }
}

/// `libm::acosf` (FreeBSD's `e_acosf.c`) of each lane, to the bit: the same operations on the
/// same constants, each of its cases computed in every lane and the lane's own case kept by
/// select.
//
// The algorithm and its constants are FreeBSD's e_acosf.c, which carries this notice:
// Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved. Developed at SunPro, a Sun
// Microsystems, Inc. business. Permission to use, copy, modify, and distribute this software
// is freely granted, provided that this notice is preserved.
#[inline(always)]
// The lane index runs over several arrays at once.
// `x - x` is libm's own NaN for |x| > 1, payload included.
#[allow(
    clippy::needless_range_loop,
    clippy::excessive_precision,
    clippy::eq_op
)]
pub fn acos_lanes(x: &[f32; POINT_LANES]) -> [f32; POINT_LANES] {
    const PIO2_HI: f32 = 1.5707962513e+00;
    const PIO2_LO: f32 = 7.5497894159e-08;
    const P_S0: f32 = 1.6666586697e-01;
    const P_S1: f32 = -4.2743422091e-02;
    const P_S2: f32 = -8.6563630030e-03;
    const Q_S1: f32 = -7.0662963390e-01;
    let r = |z: f32| {
        let p = z * (P_S0 + z * (P_S1 + z * P_S2));
        let q = 1.0 + z * Q_S1;
        p / q
    };
    let tiny = f32::from_bits(0x0380_0000);
    let mut out = [0.0; POINT_LANES];
    for l in 0..POINT_LANES {
        let x = x[l];
        let hx = x.to_bits();
        let ix = hx & 0x7fff_ffff;
        let negative = (hx >> 31) != 0;
        // |x| < 0.5.
        let small = PIO2_HI - (x - (PIO2_LO - x * r(x * x)));
        // 0.5 ≤ |x| < 1: `(1 + x)·0.5` for negative x is `(1 − |x|)·0.5`, the same rounding.
        let z = (1.0 - f32::from_bits(ix)) * 0.5;
        let s = z.sqrt();
        let rz = r(z);
        let below = 2.0 * (PIO2_HI - (s + (rz * s - PIO2_LO)));
        let df = f32::from_bits(s.to_bits() & 0xffff_f000);
        let c = (z - df * df) / (s + df);
        let above = 2.0 * (df + (rz * s + c));
        let one = if negative { 2.0 * PIO2_HI + tiny } else { 0.0 };
        out[l] = if ix >= 0x3f80_0000 {
            if ix == 0x3f80_0000 {
                one
            } else {
                0.0 / (x - x)
            }
        } else if ix < 0x3f00_0000 {
            if ix <= 0x3280_0000 {
                PIO2_HI + tiny
            } else {
                small
            }
        } else if negative {
            below
        } else {
            above
        };
    }
    out
}

/// What one light delivers at a point: the unit direction towards it, the distance to it
/// (infinite for directional lights) and the color arriving, `s · att(d) · C`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit vector from the point towards the light, `l`.
    pub direction: Vec3,
    /// Distance to the light; `f32::INFINITY` for directional lights.
    pub distance: f32,
    /// The light's color scaled by spot factor and falloff.
    pub color: Vec3,
}

impl Light {
    /// The light arriving at `point`, or `None` where it delivers nothing (outside a spot's cone,
    /// or at the light's own position).
    #[inline(always)]
    pub fn illuminate(&self, point: Vec3) -> Option<LightSample> {
        let (direction, distance) = self.direction_from(point)?;
        self.arriving(direction, distance)
    }

    /// The light arriving along the unit `direction` towards it from `distance` away, as
    /// [`Light::direction_from`] gives them for a point: [`Light::illuminate`] for a front end
    /// that found the direction and distance itself (several points at once, as
    /// [`towards_lanes_portable`] does).
    #[inline(always)]
    pub fn arriving(&self, direction: Vec3, distance: f32) -> Option<LightSample> {
        self.arriving_with_falloff(direction, distance, self.falloff().factor(distance))
    }

    /// How the light falls off with distance: none for directional lights.
    #[inline(always)]
    pub fn falloff(&self) -> Falloff {
        match *self {
            Light::Point { falloff, .. } | Light::Spot { falloff, .. } => falloff,
            Light::Directional { .. } => Falloff::None,
        }
    }

    /// [`Light::arriving`] with the falloff factor at `distance` already found (by
    /// [`Falloff::factor_lanes`] of [`Light::falloff`], for several points at once).
    #[inline(always)]
    pub fn arriving_with_falloff(
        &self,
        direction: Vec3,
        distance: f32,
        factor: f32,
    ) -> Option<LightSample> {
        match *self {
            Light::Point { color, .. } => Some(LightSample {
                direction,
                distance,
                color: color * factor,
            }),
            Light::Directional { color, .. } => Some(LightSample {
                direction,
                distance,
                color,
            }),
            Light::Spot {
                direction: axis,
                color,
                cone,
                ..
            } => {
                let spot = cone.factor(axis.dot(-direction));
                if spot <= 0.0 {
                    return None;
                }
                Some(LightSample {
                    direction,
                    distance,
                    color: color * (spot * factor),
                })
            }
        }
    }

    /// Where the light is, for point and spot lights.
    #[inline(always)]
    pub fn position(&self) -> Option<Vec3> {
        match *self {
            Light::Point { position, .. } | Light::Spot { position, .. } => Some(position),
            Light::Directional { .. } => None,
        }
    }

    /// The unit direction from `point` towards the light and the distance to it (infinite for
    /// directional lights), whether or not the light reaches the point; `None` at the light's
    /// own position. This is what a front end aims a shadow ray along.
    #[inline(always)]
    pub fn direction_from(&self, point: Vec3) -> Option<(Vec3, f32)> {
        match *self {
            Light::Point { position, .. } | Light::Spot { position, .. } => {
                towards(point, position)
            }
            Light::Directional { direction, .. } => Some((-direction, f32::INFINITY)),
        }
    }
}

/// How many points [`towards_lanes_portable`] takes at once: eight f32 lanes fill an AVX2
/// register.
pub const POINT_LANES: usize = 8;

/// [`POINT_LANES`] points, component by component.
pub type PointLanes = [[f32; POINT_LANES]; 3];

/// From each of [`POINT_LANES`] points to one light position: the unit directions (component by
/// component), the distances, and which lanes have a direction (a bit each; not where a point
/// is at the light).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TowardsLanes {
    /// Unit direction towards the light.
    pub direction: PointLanes,
    /// Distance to the light.
    pub distance: [f32; POINT_LANES],
    /// The lanes that have a direction.
    pub valid: u32,
}

impl TowardsLanes {
    /// Lane `l` as [`Light::direction_from`] gives it.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Option<(Vec3, f32)> {
        if (self.valid >> l) & 1 == 0 {
            return None;
        }
        let d = &self.direction;
        Some((Vec3::new(d[0][l], d[1][l], d[2][l]), self.distance[l]))
    }
}

/// The unit direction and distance from each of `points` to `to`, each lane what
/// [`Light::direction_from`] gives for that point (`towards` lane by lane).
#[inline(always)]
// The lane index runs over several arrays at once.
#[allow(clippy::needless_range_loop)]
pub fn towards_lanes_portable(points: &PointLanes, to: Vec3) -> TowardsLanes {
    let mut out = TowardsLanes::default();
    for l in 0..POINT_LANES {
        let point = Vec3::new(points[0][l], points[1][l], points[2][l]);
        let Some((direction, distance)) = towards(point, to) else {
            continue;
        };
        out.valid |= 1 << l;
        for axis in 0..3 {
            out.direction[axis][l] = direction[axis];
        }
        out.distance[l] = distance;
    }
    out
}

/// Each of [`POINT_LANES`] vectors (component by component) times the reciprocal of its length,
/// as glam's `normalize` and `normalize_or` scale it, and which lanes that leaves finite (a bit
/// each; `normalize_or` takes its fallback in the others).
#[inline(always)]
pub fn normalize_lanes_portable(v: &PointLanes) -> (PointLanes, u32) {
    let mut out = [[0.0; POINT_LANES]; 3];
    let mut valid = 0;
    for l in 0..POINT_LANES {
        let vector = Vec3::new(v[0][l], v[1][l], v[2][l]);
        let rcp = vector.length_recip();
        valid |= ((rcp.is_finite() && rcp > 0.0) as u32) << l;
        let unit = vector * rcp;
        for axis in 0..3 {
            out[axis][l] = unit[axis];
        }
    }
    (out, valid)
}

/// Unit direction and distance from `from` to `to`, `None` when they coincide.
#[inline(always)]
fn towards(from: Vec3, to: Vec3) -> Option<(Vec3, f32)> {
    let offset = to - from;
    let distance = offset.length();
    if distance > 0.0 && distance.is_finite() {
        Some((offset / distance, distance))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn falloff_factors_in_lanes_are_each_distance_s_factor_to_the_bit() {
        let mut random = crate::geometry::test_random(0x5eed_f0ff);
        let attenuation = Falloff::Attenuation {
            constant: 0.3,
            linear: 0.07,
            quadratic: 0.011,
        };
        for falloff in [Falloff::None, Falloff::InverseSquare, attenuation] {
            for _ in 0..200 {
                let distances: [f32; POINT_LANES] =
                    std::array::from_fn(|_| (random() * 40.0 - 20.0).exp2());
                let lanes = falloff.factor_lanes(&distances);
                for l in 0..POINT_LANES {
                    assert_eq!(
                        lanes[l].to_bits(),
                        falloff.factor(distances[l]).to_bits(),
                        "{falloff:?} at {}",
                        distances[l]
                    );
                }
            }
        }
    }

    #[test]
    fn falloff_factors() {
        assert_eq!(Falloff::None.factor(7.0), 1.0);
        assert!((Falloff::InverseSquare.factor(4.0) - 1.0 / 16.0).abs() < 1e-7);
        let att = Falloff::Attenuation {
            constant: 1.0,
            linear: 0.5,
            quadratic: 0.25,
        };
        assert!((att.factor(2.0) - 1.0 / 3.0).abs() < 1e-7);
    }

    /// Cosines where `acosf` changes case, with their neighbours, then a stride through all
    /// floats from −1 to 1, and NaN and values outside.
    fn acos_inputs() -> Vec<f32> {
        let mut xs = vec![f32::NAN, -f32::NAN, 1.5, -1.5, f32::INFINITY, 0.0, -0.0];
        for bits in [
            0x3f80_0000u32,
            0x3f00_0000,
            0x3280_0000,
            0x3f7f_ffff,
            0x0000_0001,
        ] {
            for b in bits.saturating_sub(3)..=bits + 3 {
                let x = f32::from_bits(b);
                xs.extend([x, -x]);
            }
        }
        for b in (0..=0x3f80_0000u32).step_by(997) {
            let x = f32::from_bits(b);
            xs.extend([x, -x]);
        }
        xs
    }

    /// `lanes` of the inputs (lanes past the last input at `fill`) against `alone` of each, to
    /// the bit (any NaN for a NaN).
    fn check_lanes(
        fill: f32,
        lanes: impl Fn(&[f32; POINT_LANES]) -> [f32; POINT_LANES],
        alone: impl Fn(f32) -> f32,
        what: &str,
    ) {
        for chunk in acos_inputs().chunks(POINT_LANES) {
            let mut x = [fill; POINT_LANES];
            x[..chunk.len()].copy_from_slice(chunk);
            let got = lanes(&x);
            for l in 0..POINT_LANES {
                let want = alone(x[l]);
                assert!(
                    got[l].to_bits() == want.to_bits() || (got[l].is_nan() && want.is_nan()),
                    "{what} at {:e}: {:e} in lanes, {:e} alone",
                    x[l],
                    got[l],
                    want
                );
            }
        }
    }

    #[test]
    fn arc_cosines_in_lanes_are_libm_s_to_the_bit() {
        check_lanes(0.25, acos_lanes, libm::acosf, "acos");
    }

    #[test]
    fn spot_factors_in_lanes_are_each_cosine_s_factor_to_the_bit() {
        let cones = [
            SpotCone::new(30f32.to_radians(), 20f32.to_radians()),
            SpotCone::new(0.5, 0.5),
            SpotCone::new(3.0, 0.1),
            SpotCone::new(1e-3, 0.0),
        ];
        for cone in cones {
            let what = format!("{cone:?}");
            check_lanes(0.9, |c| cone.factor_lanes(c), |c| cone.factor(c), &what);
        }
    }

    #[test]
    fn spot_ramp_is_linear_in_angle() {
        let cone = SpotCone::new(30f32.to_radians(), 20f32.to_radians());
        assert_eq!(cone.factor(10f32.to_radians().cos()), 1.0);
        assert_eq!(cone.factor(31f32.to_radians().cos()), 0.0);
        let mid = cone.factor(25f32.to_radians().cos());
        assert!((mid - 0.5).abs() < 1e-4, "{mid}");
        let quarter = cone.factor(27.5f32.to_radians().cos());
        assert!((quarter - 0.25).abs() < 1e-4, "{quarter}");
    }

    #[test]
    fn spot_factor_falls_monotonically_from_one_to_zero_and_hard_edges_need_no_ramp() {
        for (cutoff, beam) in [(30.0f32, 20.0f32), (45.0, 45.0), (90.0, 0.0)] {
            let cone = SpotCone::new(cutoff.to_radians(), beam.to_radians());
            let mut previous = 1.0;
            for step in 0..=2000 {
                let angle = (step as f32 * 0.05).to_radians();
                let f = cone.factor(angle.cos());
                assert!(
                    (0.0..=1.0).contains(&f) && f <= previous,
                    "{cutoff}/{beam} at {angle}: {f}"
                );
                previous = f;
            }
            assert_eq!(cone.factor(1.0), 1.0);
            assert_eq!(cone.factor((cutoff + 0.5).to_radians().cos()), 0.0);
        }
    }

    #[test]
    fn directional_light_points_against_travel() {
        let light = Light::Directional {
            direction: Vec3::new(0.0, -1.0, 0.0),
            color: Vec3::ONE,
        };
        let s = light.illuminate(Vec3::ZERO).unwrap();
        assert_eq!(s.direction, Vec3::Y);
        assert!(s.distance.is_infinite());
    }

    /// Every level's `towards_lanes`.
    struct Aim<'a>(&'a PointLanes, Vec3);

    impl crate::simd::SimdWork for Aim<'_> {
        type Output = TowardsLanes;
        #[inline(always)]
        fn run<K: crate::simd::Kernels>(self, kernels: K) -> TowardsLanes {
            kernels.towards_lanes(self.0, self.1)
        }
    }

    #[test]
    fn directions_in_lanes_are_each_point_s_direction_from_at_every_level() {
        let light = Light::Point {
            position: Vec3::new(3.0, 6.0, 4.0),
            color: Vec3::ONE,
            falloff: Falloff::None,
        };
        let position = light.position().unwrap();
        let mut random = crate::geometry::test_random(0x2545_f491);
        let mut valid = 0;
        for group in 0..200 {
            let mut points = [[0.0; POINT_LANES]; 3];
            let mut expected = Vec::new();
            for l in 0..POINT_LANES {
                let scale = [1e-3, 1.0, 50.0, 1e4][(group + l) % 4];
                let mut point = Vec3::new(random(), random(), random()) * scale;
                if (group * POINT_LANES + l).is_multiple_of(17) {
                    point = position;
                }
                for axis in 0..3 {
                    points[axis][l] = point[axis];
                }
                expected.push(light.direction_from(point));
            }
            for simd in crate::simd::Simd::supported() {
                let got = simd.dispatch(Aim(&points, position));
                for (l, want) in expected.iter().enumerate() {
                    let bits = |a: Option<(Vec3, f32)>| {
                        a.map(|(d, t)| (d.to_array().map(f32::to_bits), t.to_bits()))
                    };
                    assert_eq!(
                        bits(got.lane(l)),
                        bits(*want),
                        "{:?}, lane {l}",
                        simd.level()
                    );
                }
            }
            valid += expected.iter().filter(|e| e.is_some()).count();
        }
        assert!(
            valid > 1400 && valid < 1600,
            "{valid} of 1600 points have a direction"
        );
    }

    /// Every level's `normalize_lanes`.
    struct Normalize<'a>(&'a PointLanes);

    impl crate::simd::SimdWork for Normalize<'_> {
        type Output = (PointLanes, u32);
        #[inline(always)]
        fn run<K: crate::simd::Kernels>(self, kernels: K) -> (PointLanes, u32) {
            kernels.normalize_lanes(self.0)
        }
    }

    #[test]
    fn normalized_lanes_are_glam_s_normalize_or_at_every_level() {
        let mut random = crate::geometry::test_random(0x9e37_79b9);
        let fallback = Vec3::new(0.25, -0.5, 2.0);
        let mut fallbacks = 0;
        for group in 0..200 {
            let mut v = [[0.0; POINT_LANES]; 3];
            let mut expected = Vec::new();
            for l in 0..POINT_LANES {
                let scale = [1e-23, 1e-3, 1.0, 1e5, 1e20][(group + l) % 5];
                let mut vector = Vec3::new(random(), random(), random()) * scale;
                if (group * POINT_LANES + l).is_multiple_of(23) {
                    vector = Vec3::ZERO;
                }
                for axis in 0..3 {
                    v[axis][l] = vector[axis];
                }
                expected.push(vector.normalize_or(fallback));
            }
            for simd in crate::simd::Simd::supported() {
                let (unit, valid) = simd.dispatch(Normalize(&v));
                for (l, want) in expected.iter().enumerate() {
                    let got = if (valid >> l) & 1 != 0 {
                        Vec3::new(unit[0][l], unit[1][l], unit[2][l])
                    } else {
                        fallback
                    };
                    assert_eq!(
                        got.to_array().map(f32::to_bits),
                        want.to_array().map(f32::to_bits),
                        "{:?}, lane {l}",
                        simd.level()
                    );
                }
            }
            fallbacks += expected.iter().filter(|&&e| e == fallback).count();
        }
        // Zero vectors and those whose squared length underflows or overflows take it.
        assert!(fallbacks > 400 && fallbacks < 900, "{fallbacks} fallbacks");
    }
}
