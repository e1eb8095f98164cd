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
            let theta = libm::acosf(cos_theta.clamp(-1.0, 1.0));
            // Within an ulp of either edge the angle can round past it.
            ((self.cutoff - theta) / (self.cutoff - self.beam)).clamp(0.0, 1.0)
        }
    }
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
        match *self {
            Light::Point {
                position,
                color,
                falloff,
            } => {
                let (direction, distance) = towards(point, position)?;
                Some(LightSample {
                    direction,
                    distance,
                    color: color * falloff.factor(distance),
                })
            }
            Light::Directional { direction, color } => Some(LightSample {
                direction: -direction,
                distance: f32::INFINITY,
                color,
            }),
            Light::Spot {
                position,
                direction: axis,
                color,
                cone,
                falloff,
            } => {
                let (direction, distance) = towards(point, position)?;
                let spot = cone.factor(axis.dot(-direction));
                if spot <= 0.0 {
                    return None;
                }
                Some(LightSample {
                    direction,
                    distance,
                    color: color * (spot * falloff.factor(distance)),
                })
            }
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
}
