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
        let column = |i: f32| (i.rem_euclid(w) as u32).min(self.width - 1);
        let row = |j: f32| (j.rem_euclid(h) as u32).min(self.height - 1);
        let (c0, c1, r0, r1) = (column(x0), column(x0 + 1.0), row(y0), row(y0 + 1.0));
        let at = |c: u32, r: u32| self.texels[(r * self.width + c) as usize];
        let top = at(c0, r0) * (1.0 - fx) + at(c1, r0) * fx;
        let bottom = at(c0, r1) * (1.0 - fx) + at(c1, r1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// Which of a material's colors come from textures: indices into the scene's texture list.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ColorMaps {
    /// Ambient reflectance map.
    pub ka: Option<u32>,
    /// Diffuse reflectance map.
    pub kd: Option<u32>,
    /// Specular reflectance map.
    pub ks: Option<u32>,
}

impl ColorMaps {
    /// Whether any color is a texture (and so hits need texture coordinates).
    #[inline(always)]
    pub fn any(&self) -> bool {
        self.ka.is_some() || self.kd.is_some() || self.ks.is_some()
    }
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
