//! Phong material coefficients.

use glam::{Vec2, Vec3};

use super::{ColorMaps, Texture};

/// The Phong reflectance of a surface: ambient `ka`, diffuse `kd`, specular `ks` and the
/// specular `exponent`.
///
/// In RON (`ka`, `ks` default to black, `exponent` to 1):
///
/// ```ron
/// "shiny": (kd: (0.1, 0.2, 0.7), ks: (0.6, 0.6, 0.6), exponent: 80.0)
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Ambient reflectance, multiplied with the scene's ambient light.
    pub ka: Vec3,
    /// Lambertian diffuse reflectance.
    pub kd: Vec3,
    /// Specular reflectance.
    pub ks: Vec3,
    /// Specular exponent `p` in `max(r·v, 0)^p`.
    pub exponent: f32,
    /// Which colors come from textures instead (see [`Material::textured`]).
    pub maps: ColorMaps,
}

impl Material {
    /// A material with the given coefficients.
    pub fn new(ka: Vec3, kd: Vec3, ks: Vec3, exponent: f32) -> Self {
        Self {
            ka,
            kd,
            ks,
            exponent,
            maps: ColorMaps::default(),
        }
    }

    /// This material at texture coordinates `uv`: each mapped color replaced by its texture's
    /// value there (`textures` is the scene's list the maps index).
    #[inline(always)]
    pub fn textured(&self, textures: &[Texture], uv: Vec2) -> Material {
        let at = |map: Option<u32>, constant: Vec3| match map {
            Some(i) => textures[i as usize].sample(uv),
            None => constant,
        };
        Material {
            ka: at(self.maps.ka, self.ka),
            kd: at(self.maps.kd, self.kd),
            ks: at(self.maps.ks, self.ks),
            ..*self
        }
    }

    /// Whether the specular lobe contributes at all; when it does not, the shader skips it.
    #[inline(always)]
    pub fn has_specular(&self) -> bool {
        self.ks != Vec3::ZERO
    }

    /// The exponent across the u direction where the specular exponent depends on the
    /// direction: an `exponent_v` that differs from `exponent` along u; none for an isotropic
    /// lobe.
    #[inline(always)]
    pub fn anisotropic_exponent(&self) -> Option<f32> {
        self.maps.exponent_v.filter(|&pv| pv != self.exponent)
    }

    /// Whether the diffuse lobe contributes at all.
    #[inline(always)]
    pub fn has_diffuse(&self) -> bool {
        self.kd != Vec3::ZERO
    }
}
