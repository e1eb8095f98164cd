//! The Phong formula at [`POINT_LANES`] points at once: each lane is exactly what
//! [`shade_light_oriented`](super::shade_light_oriented) gives for its point (anisotropic
//! lobes included), the same operations in the same order, so that a front end can shade a
//! group of points in vector registers without changing a bit. Plain loops over lanes, which
//! the compiler turns into vector code at each instruction set level the caller is compiled
//! for.
//!
//! ```text
//! lane l:  C_l ⊙ ( kd_l · (n_l·l_l) + ks_l · max(r_l·v_l, 0)^p_l ),  a term only where n_l·l_l > 0
//! ```

use glam::Vec3;

use super::light::{Light, POINT_LANES, PointLanes, TowardsLanes};
use super::material::Material;
use super::phong::{Anisotropic, lobe_exponent, squares_for, whole_power};
use super::power::powf_lanes;

/// What the shader needs of [`POINT_LANES`] surface points, component by component: unit
/// normals and view vectors, and the materials' diffuse and specular coefficients and exponents.
#[derive(Clone, Copy, Debug, Default)]
pub struct ShadingLanes {
    /// Unit shading normal.
    pub normal: PointLanes,
    /// Unit vector towards the viewer.
    pub view: PointLanes,
    /// Diffuse reflectance.
    pub kd: PointLanes,
    /// Specular reflectance.
    pub ks: PointLanes,
    /// Specular exponent (read only where `ks` is not black); `pu` where the lobe is
    /// anisotropic.
    pub exponent: [f32; POINT_LANES],
    /// The lanes with an anisotropic lobe (a bit each), whose exponent depends on the light.
    pub anisotropic: u32,
    /// Where the lobe is anisotropic: the unit tangent (the u direction).
    pub tangent: PointLanes,
    /// Where the lobe is anisotropic: normal × tangent.
    pub across: PointLanes,
    /// Where the lobe is anisotropic: the exponent across the tangent, `pv`.
    pub exponent_v: [f32; POINT_LANES],
}

impl ShadingLanes {
    /// Puts point `l`'s unit `normal`, unit `view` vector and `material` into lane `l`.
    #[inline(always)]
    pub fn set(&mut self, l: usize, normal: Vec3, view: Vec3, material: &Material) {
        for axis in 0..3 {
            self.normal[axis][l] = normal[axis];
            self.view[axis][l] = view[axis];
            self.kd[axis][l] = material.kd[axis];
            self.ks[axis][l] = material.ks[axis];
        }
        self.exponent[l] = material.exponent;
        self.anisotropic &= !(1 << l);
    }

    /// [`ShadingLanes::set`] for a surface with unit `tangent` (its u direction), which an
    /// anisotropic `material` reads as [`shade_light_oriented`](super::shade_light_oriented)
    /// does.
    #[inline(always)]
    pub fn set_oriented(
        &mut self,
        l: usize,
        normal: Vec3,
        tangent: Option<Vec3>,
        view: Vec3,
        material: &Material,
    ) {
        self.set(l, normal, view, material);
        // `set` already gave the lane `exponent`, the lobe's exponent along u.
        if let Some(lobe) = Anisotropic::of(material, normal, tangent) {
            self.orient(l, lobe.tangent, lobe.pv);
        }
    }

    /// Gives lane `l`, already [`set`](ShadingLanes::set) with its exponent along the u
    /// direction, an anisotropic lobe with unit `tangent` (that u direction) and exponent `pv`
    /// across it, as [`ShadingLanes::set_oriented`] does.
    #[inline(always)]
    pub fn orient(&mut self, l: usize, tangent: Vec3, pv: f32) {
        let normal = Vec3::new(self.normal[0][l], self.normal[1][l], self.normal[2][l]);
        let across = normal.cross(tangent);
        for axis in 0..3 {
            self.tangent[axis][l] = tangent[axis];
            self.across[axis][l] = across[axis];
        }
        self.exponent_v[l] = pv;
        self.anisotropic |= 1 << l;
    }
}

/// One light's [`LightSample`](super::LightSample)s at [`POINT_LANES`] points: unit directions
/// towards it, distances and arriving colors, and the lanes it reaches (a bit each).
#[derive(Clone, Copy, Debug, Default)]
pub struct SampleLanes {
    /// Unit direction towards the light.
    pub direction: PointLanes,
    /// Distance to the light (infinite for directional lights).
    pub distance: [f32; POINT_LANES],
    /// Its color scaled by spot factor and falloff.
    pub color: PointLanes,
    /// The lanes the light reaches.
    pub arriving: u32,
}

impl Light {
    /// What the light delivers at [`POINT_LANES`] points whose directions and distances to it
    /// are `towards`, with its falloff `factors` at those distances: each lane
    /// [`Light::arriving_with_falloff`] of its direction, distance and factor (none where
    /// `towards` has no direction). A directional light reads neither: its direction and color
    /// are the same in every lane.
    #[inline(always)]
    // The lane index runs over several arrays at once.
    #[allow(clippy::needless_range_loop)]
    pub fn arriving_lanes(
        &self,
        towards: &TowardsLanes,
        factors: &[f32; POINT_LANES],
    ) -> SampleLanes {
        let all = (1u32 << POINT_LANES) - 1;
        match *self {
            Light::Directional { direction, color } => SampleLanes {
                direction: [0, 1, 2].map(|axis| [-direction[axis]; POINT_LANES]),
                distance: [f32::INFINITY; POINT_LANES],
                color: [0, 1, 2].map(|axis| [color[axis]; POINT_LANES]),
                arriving: all,
            },
            Light::Point { color, .. } => {
                let mut out = SampleLanes {
                    direction: towards.direction,
                    distance: towards.distance,
                    arriving: towards.valid & all,
                    ..SampleLanes::default()
                };
                for l in 0..POINT_LANES {
                    for axis in 0..3 {
                        out.color[axis][l] = color[axis] * factors[l];
                    }
                }
                out
            }
            Light::Spot {
                direction: axis,
                color,
                cone,
                ..
            } => {
                let mut out = SampleLanes {
                    direction: towards.direction,
                    distance: towards.distance,
                    arriving: 0,
                    ..SampleLanes::default()
                };
                let d = &towards.direction;
                let mut cosines = [0.0; POINT_LANES];
                for l in 0..POINT_LANES {
                    let direction = Vec3::new(d[0][l], d[1][l], d[2][l]);
                    cosines[l] = axis.dot(-direction);
                }
                let spots = cone.factor_lanes(&cosines);
                for l in 0..POINT_LANES {
                    let spot = spots[l];
                    let scale = spot * factors[l];
                    for c in 0..3 {
                        out.color[c][l] = color[c] * scale;
                    }
                    // `spot <= 0` delivers nothing in the scalar light (NaN goes on).
                    out.arriving |= u32::from(spot > 0.0 || spot.is_nan()) << l;
                }
                out.arriving &= towards.valid;
                out
            }
        }
    }
}

/// The reflected light of one light's `samples` at the points of `surfaces`, lane by lane
/// [`shade_light`](super::shade_light), and the lanes where it is a term of the sum: the
/// light reaches the point, n·l > 0 and the result is not black (as
/// [`shade_terms`](super::shade_terms) skips the others).
#[inline(always)]
// The lane index runs over several arrays at once.
#[allow(clippy::needless_range_loop)]
pub fn reflected_lanes(surfaces: &ShadingLanes, samples: &SampleLanes) -> (PointLanes, u32) {
    let (n, l, v) = (&surfaces.normal, &samples.direction, &surfaces.view);
    let mut n_dot_l = [0.0; POINT_LANES];
    let mut r_dot_v = [0.0; POINT_LANES];
    let mut specular = 0u32;
    let mut lit = 0u32;
    for k in 0..POINT_LANES {
        // Vec3::dot's order: (x + y) + z.
        n_dot_l[k] = n[0][k] * l[0][k] + n[1][k] * l[1][k] + n[2][k] * l[2][k];
        let twice = 2.0 * n_dot_l[k];
        let r = [0, 1, 2].map(|axis| twice * n[axis][k] - l[axis][k]);
        r_dot_v[k] = (r[0] * v[0][k] + r[1] * v[1][k] + r[2] * v[2][k]).max(0.0);
        // `n_dot_l <= 0` returns black in the scalar shader (NaN goes on).
        lit |= u32::from(n_dot_l[k] > 0.0 || n_dot_l[k].is_nan()) << k;
        let ks = &surfaces.ks;
        specular |= u32::from(ks[0][k] != 0.0 || ks[1][k] != 0.0 || ks[2][k] != 0.0) << k;
    }
    let mut exponent = surfaces.exponent;
    if surfaces.anisotropic & specular != 0 {
        let (t, b) = (&surfaces.tangent, &surfaces.across);
        for k in 0..POINT_LANES {
            if (surfaces.anisotropic >> k) & 1 == 0 {
                continue;
            }
            let half = [0, 1, 2].map(|axis| l[axis][k] + v[axis][k]);
            let x = half[0] * t[0][k] + half[1] * t[1][k] + half[2] * t[2][k];
            let y = half[0] * b[0][k] + half[1] * b[1][k] + half[2] * b[2][k];
            exponent[k] = lobe_exponent(surfaces.exponent[k], surfaces.exponent_v[k], x, y);
        }
    }
    let power = powers(&r_dot_v, &exponent, specular);
    let mut out = [[0.0; POINT_LANES]; 3];
    let mut terms = 0u32;
    for k in 0..POINT_LANES {
        let mut nonzero = false;
        for axis in 0..3 {
            let mut reflectance = surfaces.kd[axis][k] * n_dot_l[k];
            if (specular >> k) & 1 != 0 {
                reflectance += surfaces.ks[axis][k] * power[k];
            }
            out[axis][k] = samples.color[axis][k] * reflectance;
            nonzero |= out[axis][k] != 0.0;
        }
        terms |= u32::from(nonzero) << k;
    }
    (out, terms & lit & samples.arriving)
}

/// `x^p` lane by lane as [`specular_power`](super::phong::specular_power) gives it, for the
/// lanes in `used` (the others are left at 1): by repeated squaring in lanes when every used
/// exponent is a whole number it squares for, else libm's `powf` in lanes for the fractional
/// ones and the others lane by lane.
#[inline(always)]
// The lane index runs over several arrays at once.
#[allow(clippy::needless_range_loop)]
fn powers(x: &[f32; POINT_LANES], p: &[f32; POINT_LANES], used: u32) -> [f32; POINT_LANES] {
    let mut fractional = 0u32;
    let mut n = [0u32; POINT_LANES];
    for l in 0..POINT_LANES {
        if (used >> l) & 1 != 0 {
            fractional |= u32::from(!squares_for(p[l])) << l;
            n[l] = p[l] as u32;
        }
    }
    let mut power = [1.0; POINT_LANES];
    if fractional != 0 {
        // libm's powf in lanes for the fractional exponents, as `specular_power` takes it.
        let powf = powf_lanes(x, p, fractional);
        for l in 0..POINT_LANES {
            if (fractional >> l) & 1 != 0 {
                power[l] = powf[l];
            } else if (used >> l) & 1 != 0 {
                power[l] = whole_power(x[l], n[l]);
            }
        }
        return power;
    }
    // `whole_power`'s squarings, run in every lane as long as the largest exponent needs: a
    // lane whose bits are used up multiplies nothing more in.
    let mut square = *x;
    let mut rest = [0u32; POINT_LANES];
    let mut highest = 0;
    for l in 0..POINT_LANES {
        power[l] = if n[l] & 1 != 0 { x[l] } else { 1.0 };
        rest[l] = n[l] >> 1;
        highest |= rest[l];
    }
    for _ in 0..32 - highest.leading_zeros() {
        for l in 0..POINT_LANES {
            square[l] *= square[l];
            power[l] = if rest[l] & 1 != 0 {
                power[l] * square[l]
            } else {
                power[l]
            };
            rest[l] >>= 1;
        }
    }
    power
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shade::{Falloff, LightSample, SpotCone, shade_light_oriented};

    /// A small deterministic generator (no dependency on the order tests run in).
    struct Numbers(u64);

    impl Numbers {
        fn next(&mut self) -> f32 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (self.0 >> 40) as f32 / (1u64 << 24) as f32
        }
        fn unit(&mut self) -> Vec3 {
            loop {
                let v = Vec3::new(self.next(), self.next(), self.next()) * 2.0 - 1.0;
                if v.length_squared() > 1e-3 {
                    return v.normalize();
                }
            }
        }
    }

    /// Materials that take every branch: no specular, whole and fractional exponents, zero.
    fn materials() -> [Material; 5] {
        let kd = Vec3::new(0.7, 0.2, 0.1);
        [
            Material::new(Vec3::ZERO, kd, Vec3::ZERO, 7.5),
            Material::new(Vec3::ZERO, kd, Vec3::splat(0.5), 80.0),
            Material::new(Vec3::ZERO, kd, Vec3::new(0.3, 0.0, 0.0), 1.0),
            Material::new(Vec3::ZERO, Vec3::ZERO, Vec3::splat(0.4), 1024.0),
            Material::new(Vec3::ZERO, kd, Vec3::splat(0.2), 0.0),
        ]
    }

    fn fractional() -> Material {
        Material::new(Vec3::ZERO, Vec3::splat(0.3), Vec3::splat(0.6), 12.25)
    }

    /// Anisotropic lobes: stretched across and along the tangent, and a whole `pu` with a
    /// fractional `pv`.
    fn anisotropic() -> [Material; 3] {
        [(4.0, 400.0), (400.0, 4.0), (16.0, 2.5)].map(|(pu, pv)| {
            let mut m = Material::new(Vec3::ZERO, Vec3::splat(0.3), Vec3::splat(0.6), pu);
            m.maps.exponent_v = Some(pv);
            m
        })
    }

    /// Every lane of `reflected_lanes` against `shade_light_oriented` of the same point, to the
    /// bit, with the term mask where `shade_terms` keeps a term.
    fn check(light: &Light, seed: u64, materials: &[Material]) {
        let mut numbers = Numbers(seed);
        for round in 0..200 {
            let mut surfaces = ShadingLanes::default();
            let mut points = [[0.0; POINT_LANES]; 3];
            let mut inputs = Vec::new();
            for l in 0..POINT_LANES {
                let normal = numbers.unit();
                // Views on both sides, and exactly along the normal now and then.
                let view = if round % 7 == 0 {
                    normal
                } else {
                    numbers.unit()
                };
                let material = materials[(l + round) % materials.len()];
                // A tangent perpendicular to the normal, and none now and then.
                let t = numbers.unit();
                let tangent = (round % 5 != 3)
                    .then(|| (t - normal * normal.dot(t)).try_normalize())
                    .flatten();
                surfaces.set_oriented(l, normal, tangent, view, &material);
                let point = Vec3::new(numbers.next(), numbers.next(), numbers.next()) * 8.0 - 4.0;
                for axis in 0..3 {
                    points[axis][l] = point[axis];
                }
                inputs.push((point, normal, tangent, view, material));
            }
            let position = light.position().unwrap_or(Vec3::ZERO);
            let towards = crate::shade::towards_lanes_portable(&points, position);
            let factors = light.falloff().factor_lanes(&towards.distance);
            for simd in crate::simd::Simd::supported() {
                let (samples, (out, terms)) =
                    simd.dispatch(Reflect(&surfaces, light, &towards, &factors));
                let level = simd.level();
                compare(&inputs, &samples, &out, terms, light, (round, level));
            }
        }
    }

    /// Every level's samples and reflection.
    struct Reflect<'a>(
        &'a ShadingLanes,
        &'a Light,
        &'a TowardsLanes,
        &'a [f32; POINT_LANES],
    );

    impl crate::simd::SimdWork for Reflect<'_> {
        type Output = (SampleLanes, (PointLanes, u32));
        #[inline(always)]
        fn run<K: crate::simd::Kernels>(self, _: K) -> Self::Output {
            let Reflect(surfaces, light, towards, factors) = self;
            let samples = light.arriving_lanes(towards, factors);
            (samples, reflected_lanes(surfaces, &samples))
        }
    }

    /// Each lane of one level's answer against the scalar shader's.
    fn compare(
        inputs: &[(Vec3, Vec3, Option<Vec3>, Vec3, Material)],
        samples: &SampleLanes,
        out: &PointLanes,
        terms: u32,
        light: &Light,
        (round, level): (usize, impl std::fmt::Debug + Copy),
    ) {
        {
            for (l, &(point, normal, tangent, view, material)) in inputs.iter().enumerate() {
                let expected: Option<LightSample> = light.illuminate(point);
                let term = expected
                    .map(|s| {
                        (
                            s,
                            shade_light_oriented(&material, normal, tangent, view, &s),
                        )
                    })
                    .filter(|(_, c)| *c != Vec3::ZERO);
                assert_eq!(
                    (terms >> l) & 1 != 0,
                    term.is_some(),
                    "lane {l}, round {round}, {level:?}"
                );
                let Some((sample, contribution)) = term else {
                    continue;
                };
                let got = Vec3::new(out[0][l], out[1][l], out[2][l]);
                let bits = |v: Vec3| v.to_array().map(f32::to_bits);
                assert_eq!(bits(got), bits(contribution), "lane {l}, {level:?}");
                let lane_direction = Vec3::new(
                    samples.direction[0][l],
                    samples.direction[1][l],
                    samples.direction[2][l],
                );
                assert_eq!(lane_direction, sample.direction);
                assert_eq!(samples.distance[l].to_bits(), sample.distance.to_bits());
            }
        }
    }

    #[test]
    fn each_lane_is_shade_light_of_its_point_to_the_bit() {
        let lights = [
            Light::Point {
                position: Vec3::new(0.5, 6.0, 1.0),
                color: Vec3::new(30.0, 28.0, 25.0),
                falloff: Falloff::InverseSquare,
            },
            Light::Point {
                position: Vec3::new(-2.0, 1.0, 0.0),
                color: Vec3::ONE,
                falloff: Falloff::Attenuation {
                    constant: 1.0,
                    linear: 0.1,
                    quadratic: 0.01,
                },
            },
            Light::Directional {
                direction: Vec3::new(-0.4, -1.0, -0.6).normalize(),
                color: Vec3::new(0.3, 0.2, 0.1),
            },
            Light::Spot {
                position: Vec3::new(0.0, 5.0, 0.0),
                direction: Vec3::new(0.0, -1.0, 0.2).normalize(),
                color: Vec3::splat(40.0),
                // Wide enough that the ramp and the outside both occur among the points.
                cone: SpotCone::new(0.6, 0.3),
                falloff: Falloff::None,
            },
        ];
        for (i, light) in lights.iter().enumerate() {
            check(light, 17 + i as u64, &materials());
        }
    }

    #[test]
    fn a_fractional_exponent_in_one_lane_gives_every_lane_its_own_power() {
        let light = Light::Directional {
            direction: Vec3::new(0.1, -1.0, 0.3).normalize(),
            color: Vec3::ONE,
        };
        let mut mixed = materials().to_vec();
        mixed.push(fractional());
        check(&light, 5, &mixed);
        check(&light, 6, &[fractional()]);
    }

    #[test]
    fn anisotropic_lobes_in_lanes_are_each_point_s_lobe_to_the_bit() {
        let light = Light::Point {
            position: Vec3::new(0.5, 6.0, 1.0),
            color: Vec3::new(30.0, 28.0, 25.0),
            falloff: Falloff::InverseSquare,
        };
        let mut mixed = materials().to_vec();
        mixed.extend(anisotropic());
        check(&light, 7, &mixed);
        check(&light, 8, &anisotropic());
    }

    #[test]
    fn a_point_at_the_light_gets_no_term() {
        let light = Light::Point {
            position: Vec3::new(1.0, 2.0, 3.0),
            color: Vec3::ONE,
            falloff: Falloff::None,
        };
        let position = light.position().unwrap();
        let points = [0, 1, 2].map(|axis| [position[axis]; POINT_LANES]);
        let towards = crate::shade::towards_lanes_portable(&points, position);
        let samples = light.arriving_lanes(&towards, &[1.0; POINT_LANES]);
        let mut surfaces = ShadingLanes::default();
        for l in 0..POINT_LANES {
            surfaces.set(l, Vec3::Y, Vec3::Y, &materials()[1]);
        }
        assert_eq!(reflected_lanes(&surfaces, &samples).1, 0);
    }
}
