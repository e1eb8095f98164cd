//! The Phong formula itself: one light at a time, and the sum over all lights.

use glam::Vec3;

use super::{Light, LightSample, Material};

/// The light reflected towards `view` from one light sample, before visibility:
/// `C ⊙ (kd · max(n·l, 0) + ks · max(r·v, 0)^exponent)` with `r = 2(n·l)n − l`, and zero where
/// `n·l ≤ 0`. `normal`, `view` and `sample.direction` are unit vectors.
#[inline(always)]
pub fn shade_light(material: &Material, normal: Vec3, view: Vec3, sample: &LightSample) -> Vec3 {
    reflected(material, normal, view, sample, Isotropic(material.exponent))
}

/// [`shade_light`] on a surface whose unit `tangent` (perpendicular to `normal`) is its u
/// direction, for anisotropic materials (notes §1.4: the exponent depends on the
/// parameterization): the exponent is `pu cos²φ + pv sin²φ` (Ashikhmin and Shirley), φ the
/// azimuth of the half vector h = (l + v)/|l + v| from the tangent, pu = `exponent`, pv =
/// `exponent_v`. Exactly [`shade_light`] when the material is isotropic or there is no tangent.
#[inline(always)]
pub fn shade_light_oriented(
    material: &Material,
    normal: Vec3,
    tangent: Option<Vec3>,
    view: Vec3,
    sample: &LightSample,
) -> Vec3 {
    match Anisotropic::of(material, normal, tangent) {
        Some(lobe) => reflected(material, normal, view, sample, lobe),
        None => shade_light(material, normal, view, sample),
    }
}

/// The specular exponent for a light direction and the view (a trait, so that the isotropic
/// lobe compiles to exactly its own code).
trait Exponent: Copy {
    fn exponent(&self, l: Vec3, view: Vec3) -> f32;
}

/// The same exponent in every direction.
#[derive(Clone, Copy)]
struct Isotropic(f32);

impl Exponent for Isotropic {
    #[inline(always)]
    fn exponent(&self, _: Vec3, _: Vec3) -> f32 {
        self.0
    }
}

/// `pu` along the tangent, `pv` across it, about `normal`.
#[derive(Clone, Copy)]
pub(super) struct Anisotropic {
    pub(super) pu: f32,
    pub(super) pv: f32,
    pub(super) normal: Vec3,
    pub(super) tangent: Vec3,
}

impl Anisotropic {
    /// The anisotropic lobe of `material` at a surface with `tangent`; none when it is
    /// isotropic (no `exponent_v`, or one equal to `exponent`) or there is no tangent.
    #[inline(always)]
    pub(super) fn of(material: &Material, normal: Vec3, tangent: Option<Vec3>) -> Option<Self> {
        match (material.anisotropic_exponent(), tangent) {
            (Some(pv), Some(tangent)) => Some(Self {
                pu: material.exponent,
                pv,
                normal,
                tangent,
            }),
            _ => None,
        }
    }
}

impl Exponent for Anisotropic {
    /// `pu cos²φ + pv sin²φ`, φ the azimuth of l + v about the normal from the tangent; the
    /// mean of the two where l + v lies along the normal (where r·v = 1 and the exponent does
    /// not matter).
    #[inline(always)]
    fn exponent(&self, l: Vec3, view: Vec3) -> f32 {
        let half = l + view;
        let (x, y) = (
            half.dot(self.tangent),
            half.dot(self.normal.cross(self.tangent)),
        );
        lobe_exponent(self.pu, self.pv, x, y)
    }
}

/// `pu cos²φ + pv sin²φ` for a half vector whose components along the tangent and across it
/// are `x` and `y`; the mean of the two where it has neither (or they overflow).
#[inline(always)]
pub(super) fn lobe_exponent(pu: f32, pv: f32, x: f32, y: f32) -> f32 {
    let across = x * x + y * y;
    if across <= 0.0 || !across.is_finite() {
        return 0.5 * (pu + pv);
    }
    (pu * x * x + pv * y * y) / across
}

/// The Phong reflection of one light sample with the exponent `lobe` gives.
#[inline(always)]
fn reflected(
    material: &Material,
    normal: Vec3,
    view: Vec3,
    sample: &LightSample,
    lobe: impl Exponent,
) -> Vec3 {
    let l = sample.direction;
    let n_dot_l = normal.dot(l);
    if n_dot_l <= 0.0 {
        return Vec3::ZERO;
    }
    let mut reflectance = material.kd * n_dot_l;
    if material.has_specular() {
        let r = 2.0 * n_dot_l * normal - l;
        let r_dot_v = r.dot(view).max(0.0);
        reflectance += material.ks * specular_power(r_dot_v, lobe.exponent(l, view));
    }
    sample.color * reflectance
}

/// `x^p` for `x` in [0, 1]: by repeated squaring when `p` is a whole number up to 1024 (the
/// usual case, several times faster than `powf`), else `powf`. Both give 1 for `p` = 0. (libm's
/// `powf` rather than the system's, whose result can depend on the CPU.)
#[inline(always)]
pub(super) fn specular_power(x: f32, p: f32) -> f32 {
    if squares_for(p) {
        whole_power(x, p as u32)
    } else {
        libm::powf(x, p)
    }
}

/// Whether [`specular_power`] takes `x^p` by repeated squaring: `p` a whole number up to 1024.
#[inline(always)]
pub(super) fn squares_for(p: f32) -> bool {
    // The whole-number test by conversion, which every CPU does in one instruction.
    (0.0..=1024.0).contains(&p) && (p as i32) as f32 == p
}

/// `x^n` by repeated squaring, multiplying in the order of `f32::powi` (compiler-builtins'
/// `__powisf2`, which it calls for an exponent known only at run time), so the bits are the
/// same, but inlined: the call and its loop sat in the middle of every specular term.
#[inline(always)]
pub(super) fn whole_power(x: f32, n: u32) -> f32 {
    let mut power = if n & 1 != 0 { x } else { 1.0 };
    let mut square = x;
    let mut rest = n >> 1;
    while rest != 0 {
        square *= square;
        if rest & 1 != 0 {
            power *= square;
        }
        rest >>= 1;
    }
    power
}

/// What a front end answers for the shader: how much of a light reaches the point being shaded
/// (1 = unoccluded, 0 = in shadow). Closures `|light_index, direction, distance| -> f32` are
/// visibilities.
pub trait Visibility {
    /// The visibility of light `light` (its index in the list) along the unit `direction`
    /// towards it, `distance` away (infinite for directional lights).
    fn visibility(&mut self, light: usize, direction: Vec3, distance: f32) -> f32;
}

impl<F: FnMut(usize, Vec3, f32) -> f32> Visibility for F {
    #[inline(always)]
    fn visibility(&mut self, light: usize, direction: Vec3, distance: f32) -> f32 {
        self(light, direction, distance)
    }
}

/// One light's share of the Phong sum at a point, before its visibility: what reaches the
/// point from light `light` if nothing lies along the unit `direction` within `distance`
/// (infinite for directional lights).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightTerm {
    /// The light's index in the list.
    pub light: usize,
    /// Unit direction towards the light.
    pub direction: Vec3,
    /// Distance to the light.
    pub distance: f32,
    /// What the light adds when visible.
    pub contribution: Vec3,
}

/// Where the shader puts the terms of its sum at one point: first the ambient term, then each
/// light's [`LightTerm`] in the lights' order, only for lights that would contribute. The
/// color is the ambient term plus, in that order, each term times its visibility. A front end
/// that answers visibility later (shadow rays traced together, for many points) records them;
/// [`shade`] adds each at once with a [`Visibility`].
pub trait ShadingTerms {
    /// The ambient term, which needs no visibility.
    fn ambient(&mut self, color: Vec3);
    /// One light's term.
    fn light(&mut self, term: LightTerm);
    /// What light `index` of the list, `light`, delivers at `point`: [`Light::illuminate`],
    /// unless the front end found the light's direction and distance there itself (then
    /// [`Light::arriving`] of them).
    #[inline(always)]
    fn light_sample(&mut self, index: usize, light: &Light, point: Vec3) -> Option<LightSample> {
        let _ = index;
        light.illuminate(point)
    }
}

/// The sum of the terms, each light's times its visibility, as they come.
struct Summed<V> {
    color: Vec3,
    visibility: V,
}

impl<V: Visibility> ShadingTerms for Summed<V> {
    #[inline(always)]
    fn ambient(&mut self, color: Vec3) {
        self.color = color;
    }

    #[inline(always)]
    fn light(&mut self, term: LightTerm) {
        let v = self
            .visibility
            .visibility(term.light, term.direction, term.distance);
        if v > 0.0 {
            self.color += v * term.contribution;
        }
    }
}

/// The full Phong formula at `point`: ambient plus every light's contribution, each multiplied by
/// its `visibility`. `visibility` is only asked about lights that would contribute, so a front
/// end pays for no shadow ray that cannot change the result.
#[inline(always)]
pub fn shade(
    point: Vec3,
    normal: Vec3,
    view: Vec3,
    material: &Material,
    ambient: Vec3,
    lights: &[Light],
    visibility: impl Visibility,
) -> Vec3 {
    shade_oriented(
        point, normal, None, view, material, ambient, lights, visibility,
    )
}

/// [`shade`] on a surface with unit `tangent` (its u direction), which anisotropic materials
/// need ([`shade_light_oriented`]); exactly [`shade`] for isotropic ones.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn shade_oriented(
    point: Vec3,
    normal: Vec3,
    tangent: Option<Vec3>,
    view: Vec3,
    material: &Material,
    ambient: Vec3,
    lights: &[Light],
    visibility: impl Visibility,
) -> Vec3 {
    let mut sum = Summed {
        color: Vec3::ZERO,
        visibility,
    };
    shade_terms(
        point, normal, tangent, view, material, ambient, lights, &mut sum,
    );
    sum.color
}

/// The terms of [`shade_oriented`]'s sum, into `terms`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn shade_terms(
    point: Vec3,
    normal: Vec3,
    tangent: Option<Vec3>,
    view: Vec3,
    material: &Material,
    ambient: Vec3,
    lights: &[Light],
    terms: &mut impl ShadingTerms,
) {
    terms.ambient(material.ka * ambient);
    match Anisotropic::of(material, normal, tangent) {
        Some(lobe) => light_terms(point, normal, view, material, lights, lobe, terms),
        None => {
            let lobe = Isotropic(material.exponent);
            light_terms(point, normal, view, material, lights, lobe, terms)
        }
    }
}

/// The lights' terms with the exponents `lobe` gives.
#[inline(always)]
fn light_terms(
    point: Vec3,
    normal: Vec3,
    view: Vec3,
    material: &Material,
    lights: &[Light],
    lobe: impl Exponent,
    terms: &mut impl ShadingTerms,
) {
    for (index, light) in lights.iter().enumerate() {
        let Some(sample) = terms.light_sample(index, light, point) else {
            continue;
        };
        let contribution = reflected(material, normal, view, &sample, lobe);
        if contribution == Vec3::ZERO {
            continue;
        }
        terms.light(LightTerm {
            light: index,
            direction: sample.direction,
            distance: sample.distance,
            contribution,
        });
    }
}

/// One vertex of a Gouraud-shaded triangle: where it is, its unit normal (facing the viewer's
/// side) and the unit vector from it towards the viewer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadingVertex {
    /// Vertex position.
    pub position: Vec3,
    /// Unit vertex normal.
    pub normal: Vec3,
    /// Unit view vector at the vertex.
    pub view: Vec3,
}

/// Gouraud shading: each light's contribution is evaluated at the three `vertices` and
/// interpolated with `weights` at `point`, then multiplied by the visibility of that light from
/// `point` (so shadows stay sharp per pixel rather than being interpolated from the vertices).
/// Ambient is constant over the triangle.
#[inline(always)]
pub fn shade_gouraud(
    point: Vec3,
    vertices: &[ShadingVertex; 3],
    weights: [f32; 3],
    material: &Material,
    ambient: Vec3,
    lights: &[Light],
    visibility: impl Visibility,
) -> Vec3 {
    let mut sum = Summed {
        color: Vec3::ZERO,
        visibility,
    };
    shade_gouraud_terms(
        point, vertices, weights, material, ambient, lights, &mut sum,
    );
    sum.color
}

/// The terms of [`shade_gouraud`]'s sum, into `terms`.
#[inline(always)]
pub fn shade_gouraud_terms(
    point: Vec3,
    vertices: &[ShadingVertex; 3],
    weights: [f32; 3],
    material: &Material,
    ambient: Vec3,
    lights: &[Light],
    terms: &mut impl ShadingTerms,
) {
    terms.ambient(material.ka * ambient);
    for (index, light) in lights.iter().enumerate() {
        let mut contribution = Vec3::ZERO;
        for (vertex, weight) in vertices.iter().zip(weights) {
            if let Some(sample) = light.illuminate(vertex.position) {
                contribution += weight * shade_light(material, vertex.normal, vertex.view, &sample);
            }
        }
        if contribution.cmple(Vec3::ZERO).all() {
            continue;
        }
        let Some((direction, distance)) = light.direction_from(point) else {
            continue;
        };
        terms.light(LightTerm {
            light: index,
            direction,
            distance,
            contribution: contribution.max(Vec3::ZERO),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shade::Falloff;

    fn material() -> Material {
        Material::new(
            Vec3::splat(0.5),
            Vec3::new(0.8, 0.4, 0.2),
            Vec3::splat(0.5),
            10.0,
        )
    }

    /// The terms of a sum as the shader gives them.
    #[derive(Default)]
    struct Recorded {
        ambient: Vec<Vec3>,
        lights: Vec<LightTerm>,
    }

    impl ShadingTerms for Recorded {
        fn ambient(&mut self, color: Vec3) {
            self.ambient.push(color);
        }
        fn light(&mut self, term: LightTerm) {
            self.lights.push(term);
        }
    }

    #[test]
    fn terms_are_the_ambient_then_each_contributing_light_s_shade_light() {
        let m = material();
        let (point, normal, view) = (Vec3::new(0.0, 0.0, 1.0), Vec3::Z, Vec3::new(0.6, 0.0, 0.8));
        let lights = [
            Light::Point {
                position: Vec3::new(1.0, 2.0, 4.0),
                color: Vec3::new(2.0, 1.0, 1.0),
                falloff: Falloff::InverseSquare,
            },
            // Behind the surface: no term.
            Light::Directional {
                direction: Vec3::Z,
                color: Vec3::ONE,
            },
            Light::Directional {
                direction: Vec3::new(0.0, -0.6, -0.8),
                color: Vec3::splat(0.5),
            },
        ];
        let ambient = Vec3::new(0.1, 0.2, 0.3);
        let mut terms = Recorded::default();
        shade_terms(point, normal, None, view, &m, ambient, &lights, &mut terms);
        assert_eq!(terms.ambient, [m.ka * ambient]);
        let indices: Vec<usize> = terms.lights.iter().map(|t| t.light).collect();
        assert_eq!(indices, [0, 2]);
        for term in &terms.lights {
            let sample = lights[term.light].illuminate(point).unwrap();
            assert_eq!(term.contribution, shade_light(&m, normal, view, &sample));
            assert_eq!(
                (term.direction, term.distance),
                (sample.direction, sample.distance)
            );
        }
        // The point light is (1, 2, 3) away: distance √14.
        assert!((terms.lights[0].distance - 14f32.sqrt()).abs() < 1e-6);
        assert!(terms.lights[1].distance.is_infinite());
    }

    #[test]
    fn head_on_light_gives_kd_plus_ks() {
        let light = Light::Point {
            position: Vec3::new(0.0, 0.0, 2.0),
            color: Vec3::ONE,
            falloff: Falloff::None,
        };
        let c = shade(
            Vec3::ZERO,
            Vec3::Z,
            Vec3::Z,
            &material(),
            Vec3::splat(0.1),
            &[light],
            |_, _, _| 1.0,
        );
        let expected = Vec3::splat(0.05) + Vec3::new(0.8, 0.4, 0.2) + Vec3::splat(0.5);
        assert!((c - expected).abs().max_element() < 1e-6, "{c}");
    }

    #[test]
    fn anisotropic_exponents_follow_the_half_vector_s_azimuth() {
        let m = Material {
            maps: crate::shade::ColorMaps {
                exponent_v: Some(4.0),
                ..Default::default()
            },
            ..Material::new(Vec3::ZERO, Vec3::ZERO, Vec3::ONE, 64.0)
        };
        let (n, t) = (Vec3::Z, Vec3::X);
        let light = |d: Vec3| LightSample {
            direction: d.normalize(),
            distance: 1.0,
            color: Vec3::ONE,
        };
        // The half vector tilted toward ±u (azimuth 0 or π): the exponent along u; toward ±v
        // (π/2): the one along v; at 45°, their mean.
        for (l, v, p) in [
            (Vec3::new(1.0, 0.0, 1.0), Vec3::new(0.2, 0.0, 1.0), 64.0),
            (Vec3::new(0.0, 1.0, 1.0), Vec3::new(0.0, 0.2, 1.0), 4.0),
            (Vec3::new(1.0, 1.0, 1.4), Vec3::new(0.2, 0.2, 1.0), 34.0),
        ] {
            let (sample, view) = (light(l), v.normalize());
            let r = 2.0 * n.dot(sample.direction) * n - sample.direction;
            let expected = r.dot(view).max(0.0).powf(p);
            let got = shade_light_oriented(&m, n, Some(t), view, &sample).x;
            assert!(
                (got - expected).abs() < 1e-4 * expected.max(1e-3),
                "{p}: {got} vs {expected}"
            );
        }
        // Without a tangent, or with equal exponents, exactly the isotropic lobe.
        let (sample, view) = (
            light(Vec3::new(0.3, 0.5, 1.0)),
            Vec3::new(-0.1, -0.3, 1.0).normalize(),
        );
        let isotropic = Material::new(Vec3::ZERO, Vec3::ZERO, Vec3::ONE, 64.0);
        assert_eq!(
            shade_light_oriented(&m, n, None, view, &sample),
            shade_light(&isotropic, n, view, &sample)
        );
        let equal = Material {
            maps: crate::shade::ColorMaps {
                exponent_v: Some(64.0),
                ..Default::default()
            },
            ..isotropic
        };
        assert_eq!(
            shade_light_oriented(&equal, n, Some(t), view, &sample),
            shade_light(&isotropic, n, view, &sample)
        );
    }

    #[test]
    fn specular_at_known_angle() {
        // Light at 45°, viewer at 45° on the other side: mirror direction, r·v = 1.
        // Viewer along the normal: r·v = cos 45°.
        let l = Vec3::new(1.0, 0.0, 1.0).normalize();
        let sample = LightSample {
            direction: l,
            distance: 1.0,
            color: Vec3::ONE,
        };
        let m = Material::new(Vec3::ZERO, Vec3::ZERO, Vec3::ONE, 4.0);
        let mirror = shade_light(&m, Vec3::Z, Vec3::new(-1.0, 0.0, 1.0).normalize(), &sample);
        assert!((mirror.x - 1.0).abs() < 1e-6);
        let normal_view = shade_light(&m, Vec3::Z, Vec3::Z, &sample);
        assert!((normal_view.x - 0.25).abs() < 1e-6, "{normal_view}"); // (√½)^4
    }

    #[test]
    fn no_light_from_behind_and_shadow_removes_light() {
        let light = Light::Directional {
            direction: Vec3::Z,
            color: Vec3::ONE,
        };
        let m = material();
        let behind = shade(
            Vec3::ZERO,
            Vec3::Z,
            Vec3::Z,
            &m,
            Vec3::ZERO,
            &[light],
            |_, _, _| 1.0,
        );
        assert_eq!(behind, Vec3::ZERO);
        let front = Light::Directional {
            direction: -Vec3::Z,
            color: Vec3::ONE,
        };
        let mut asked = 0;
        let shadowed = shade(
            Vec3::ZERO,
            Vec3::Z,
            Vec3::Z,
            &m,
            Vec3::ZERO,
            &[light, front],
            |_, _, _| {
                asked += 1;
                0.0
            },
        );
        assert_eq!(shadowed, Vec3::ZERO);
        assert_eq!(
            asked, 1,
            "visibility asked only for the light that contributes"
        );
    }

    #[test]
    fn whole_and_fractional_exponents_agree_with_powf() {
        for &x in &[0.0f32, 1e-3, 0.3, 0.9, 0.999, 1.0] {
            for &p in &[0.0f32, 1.0, 2.0, 7.0, 80.0, 1000.0, 2.5, 1e4] {
                let (a, b) = (specular_power(x, p), x.powf(p));
                assert!(
                    (a - b).abs() <= 1e-5 * b.max(1e-30) + 1e-30,
                    "{x}^{p}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn whole_powers_are_powi_to_the_bit() {
        let mut x = 0.0f32;
        while x <= 1.0 {
            for n in 0..=1024 {
                assert_eq!(
                    whole_power(x, n).to_bits(),
                    x.powi(n as i32).to_bits(),
                    "{x}^{n}"
                );
            }
            x += 0.0137;
        }
    }

    #[test]
    fn exponent_zero_and_huge_stay_finite() {
        let sample = LightSample {
            direction: Vec3::Z,
            distance: 1.0,
            color: Vec3::splat(1e6),
        };
        for exponent in [0.0, 1e4] {
            let m = Material::new(Vec3::ZERO, Vec3::ONE, Vec3::ONE, exponent);
            let c = shade_light(&m, Vec3::Z, Vec3::new(0.0, 1.0, 0.0), &sample);
            assert!(c.is_finite(), "{exponent}: {c}");
        }
    }

    #[test]
    fn gouraud_with_equal_vertices_equals_phong_at_the_vertex() {
        let light = Light::Directional {
            direction: Vec3::new(-0.3, -0.4, -1.0).normalize(),
            color: Vec3::ONE,
        };
        let m = material();
        let v = ShadingVertex {
            position: Vec3::ZERO,
            normal: Vec3::Z,
            view: Vec3::new(0.2, 0.1, 1.0).normalize(),
        };
        let phong = shade(
            v.position,
            v.normal,
            v.view,
            &m,
            Vec3::ONE,
            &[light],
            |_, _, _| 1.0,
        );
        let g = shade_gouraud(
            Vec3::ZERO,
            &[v; 3],
            [0.2, 0.3, 0.5],
            &m,
            Vec3::ONE,
            &[light],
            |_, _, _| 1.0,
        );
        assert!((g - phong).abs().max_element() < 1e-6, "{g} {phong}");
        // Interpolation is linear in the vertex colors: a dark vertex halves the color.
        let dark = ShadingVertex {
            normal: -Vec3::Z,
            ..v
        };
        let half = shade_gouraud(
            Vec3::ZERO,
            &[v, dark, v],
            [0.25, 0.5, 0.25],
            &m,
            Vec3::ZERO,
            &[light],
            |_, _, _| 1.0,
        );
        let full = shade(
            v.position,
            v.normal,
            v.view,
            &m,
            Vec3::ZERO,
            &[light],
            |_, _, _| 1.0,
        );
        assert!((half - 0.5 * full).abs().max_element() < 1e-6);
    }
}
