//! Color maps: images of linear RGB looked up by texture coordinates (u, v), with bilinear
//! filtering and repeat wrapping. (u, v) = (0, 0) is the image's bottom-left corner and (1, 1)
//! its top-right (the OBJ convention); texel centers lie at ((i + ½)/width, (j + ½)/height).
//!
//! ```ron
//! "wood": (kd: Texture(path: "textures/wood.png"), ks: (0.2, 0.2, 0.2), exponent: 30.0)
//! ```

use glam::{Vec2, Vec3};

/// A texture: `width × height` linear RGB texels, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Texels, row by row from the top.
    pub texels: Vec<Vec3>,
}

impl Texture {
    /// The bilinearly filtered color at `uv`, wrapping around at the edges.
    #[inline(always)]
    pub fn sample(&self, uv: Vec2) -> Vec3 {
        let (w, h) = (self.width as f32, self.height as f32);
        // Continuous texel coordinates with row 0 at the top; texel centers at whole numbers.
        let x = uv.x * w - 0.5;
        let y = (1.0 - uv.y) * h - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (c0, c1) = wrapped_pair(x0, self.width);
        let (r0, r1) = wrapped_pair(y0, self.height);
        let at = |c: u32, r: u32| self.texels[(r * self.width + c) as usize];
        let top = at(c0, r0) * (1.0 - fx) + at(c1, r0) * fx;
        let bottom = at(c0, r1) * (1.0 - fx) + at(c1, r1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// The texel index that the whole number `i` wraps to among `n`: `i.rem_euclid(n)`, computed on
/// integers where `i` fits in one (f32 remainders are a software routine), which is exact as
/// that remainder is, and without the integer division where `i` already lies in `0..n`.
#[inline(always)]
fn wrapped(i: f32, n: u32) -> u32 {
    let index = if i.abs() < 16_777_216.0 {
        let i = i as i32;
        // Four divisions a lookup, each of them as slow as a dozen multiplications.
        if i >= 0 && (i as u32) < n {
            i as u32
        } else {
            i.rem_euclid(n as i32) as u32
        }
    } else {
        i.rem_euclid(n as f32) as u32
    };
    index.min(n - 1)
}

/// `(wrapped(i, n), wrapped(i + 1, n))` for a whole number `i`: where both are exact below
/// 2²⁴, the second is the first plus one, wrapped, without a second remainder.
#[inline(always)]
fn wrapped_pair(i: f32, n: u32) -> (u32, u32) {
    let first = wrapped(i, n);
    if i.abs() < 16_777_215.0 {
        (first, if first + 1 == n { 0 } else { first + 1 })
    } else {
        (first, wrapped(i + 1.0, n))
    }
}

/// What of a material depends on the surface's parameterization: colors from textures (indices
/// into the scene's texture list), a bump map, an anisotropic exponent.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ColorMaps {
    /// Ambient reflectance map.
    pub ka: Option<u32>,
    /// Diffuse reflectance map.
    pub kd: Option<u32>,
    /// Specular reflectance map.
    pub ks: Option<u32>,
    /// A height map and the height of its value 1, which perturb the shading normal.
    pub bump: Option<(u32, f32)>,
    /// The specular exponent along the surface's v direction, for anisotropic materials (the
    /// material's `exponent` is then the one along u).
    pub exponent_v: Option<f32>,
}

impl ColorMaps {
    /// Whether anything depends on the parameterization: a texture, a bump map or an
    /// anisotropic exponent.
    #[inline(always)]
    pub fn any(&self) -> bool {
        self.reads_uv() || self.exponent_v.is_some()
    }

    /// Whether a texture or the bump map is looked up, and so hits need their texture
    /// coordinates (an anisotropic lobe needs only the tangents).
    #[inline(always)]
    pub fn reads_uv(&self) -> bool {
        self.ka.is_some() || self.kd.is_some() || self.ks.is_some() || self.bump.is_some()
    }
}

impl Texture {
    /// The gradient (∂h/∂u, ∂h/∂v) of the first channel at `uv`, by central differences one
    /// texel apart.
    #[inline(always)]
    pub fn gradient(&self, uv: Vec2) -> Vec2 {
        let (du, dv) = (1.0 / self.width as f32, 1.0 / self.height as f32);
        let h = |u: f32, v: f32| self.sample(Vec2::new(u, v)).x;
        Vec2::new(
            (h(uv.x + du, uv.y) - h(uv.x - du, uv.y)) / (2.0 * du),
            (h(uv.x, uv.y + dv) - h(uv.x, uv.y - dv)) / (2.0 * dv),
        )
    }
}

/// The shading normal `n` perturbed by a height field whose gradient in (u, v) is `gradient`
/// (already times the bump scale), on a surface with tangents `dpdu`, `dpdv`: Blinn's bump
/// mapping without the curvature terms, n + (h_u (n × ∂p/∂v) − h_v (n × ∂p/∂u)) / |∂p/∂u × ∂p/∂v|,
/// normalized: the normal of p + h·m with m = ∂p/∂u × ∂p/∂v normalized, seen from the side of
/// `n` (so a surface seen from behind shows its bumps as dents). Exactly `n` where the height
/// field is flat or the tangents are degenerate.
#[inline(always)]
pub fn bumped_normal(n: Vec3, dpdu: Vec3, dpdv: Vec3, gradient: Vec2) -> Vec3 {
    let cross = dpdu.cross(dpdv);
    let area = cross.length();
    if gradient == Vec2::ZERO || area == 0.0 || !area.is_finite() {
        return n;
    }
    let offset = (gradient.x * n.cross(dpdv) - gradient.y * n.cross(dpdu)) / area;
    let bumped = (n + offset).normalize_or_zero();
    if bumped == Vec3::ZERO || !bumped.is_finite() {
        return n;
    }
    bumped
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2×2: red, green on top; blue, white below.
    fn quad() -> Texture {
        Texture {
            width: 2,
            height: 2,
            texels: vec![Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE],
        }
    }

    #[test]
    fn bumps_seen_from_behind_are_the_same_surface() {
        let (dpdu, dpdv) = (Vec3::new(2.0, 0.0, 0.1), Vec3::new(0.0, 0.3, -2.0));
        let n = dpdu.cross(dpdv).normalize();
        let g = Vec2::new(0.7, -0.4);
        let front = bumped_normal(n, dpdu, dpdv, g);
        let back = bumped_normal(-n, dpdu, dpdv, g);
        assert!((front + back).length() < 1e-6, "{front} {back}");
        assert!((front - n).length() > 0.1);
        assert_eq!(bumped_normal(n, dpdu, dpdv, Vec2::ZERO), n);
        assert_eq!(bumped_normal(n, Vec3::ZERO, dpdv, g), n);
    }

    #[test]
    fn wrapping_is_the_f32_remainder() {
        let specials = [
            0.0,
            -0.0,
            -1.0,
            16_777_214.0,
            -16_777_214.0,
            16_777_215.0,
            -16_777_215.0,
            -16_777_216.0,
            16_777_216.0,
            -3e9,
            4e12,
            f32::MAX,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        for n in [1, 2, 3, 7, 64, 1000, 4096, 65_535] {
            let whole = (-3000..3000).map(|i| i as f32);
            for i in whole.chain(specials) {
                let f32_remainder = (i.rem_euclid(n as f32) as u32).min(n - 1);
                assert_eq!(wrapped(i, n), f32_remainder, "{i} mod {n}");
                let pair = (wrapped(i, n), wrapped(i + 1.0, n));
                assert_eq!(wrapped_pair(i, n), pair, "{i} and the next mod {n}");
            }
        }
    }

    #[test]
    fn texel_centers_give_their_texels_and_the_top_row_is_v_one() {
        let t = quad();
        assert_eq!(t.sample(Vec2::new(0.25, 0.75)), Vec3::X);
        assert_eq!(t.sample(Vec2::new(0.75, 0.75)), Vec3::Y);
        assert_eq!(t.sample(Vec2::new(0.25, 0.25)), Vec3::Z);
        assert_eq!(t.sample(Vec2::new(0.75, 0.25)), Vec3::ONE);
    }

    #[test]
    fn bilinear_between_centers_and_repeat_across_edges() {
        let t = quad();
        let middle = t.sample(Vec2::new(0.5, 0.5));
        assert!((middle - (Vec3::X + Vec3::Y + Vec3::Z + Vec3::ONE) / 4.0).length() < 1e-6);
        // u = 0 lies halfway between the left column and (wrapped) the right one.
        let edge = t.sample(Vec2::new(0.0, 0.75));
        assert!((edge - (Vec3::X + Vec3::Y) / 2.0).length() < 1e-6);
        // A whole period later, the same color.
        for (u, v) in [(0.3, 0.6), (0.9, 0.1)] {
            let a = t.sample(Vec2::new(u, v));
            let b = t.sample(Vec2::new(u + 3.0, v - 2.0));
            assert!((a - b).length() < 1e-5, "{a} {b}");
        }
    }
}
