//! The Phong shader: materials, lights and the local shading formula, and nothing else.
//!
//! This module knows nothing about rays, BVHs, tiles or images. It takes a surface point, its unit
//! normal, the unit view vector, a [`Material`] and a list of [`Light`]s and returns a linear RGB
//! radiance, so any front end (the ray tracer in [`crate::render`], the pixel-by-pixel sphere in
//! [`crate::sphere_demo`]) can reuse it. Shadows enter through a [`Visibility`] supplied by the
//! caller, which is the only place a front end plugs its own geometry into the formula; a front
//! end that answers visibility for many points at once takes the terms of the sum instead
//! ([`shade_terms`] into a [`ShadingTerms`]) and adds each light's term times its visibility.
//! One that shades eight points at once takes them in lanes ([`Light::arriving_lanes`] and
//! [`reflected_lanes`], each lane to the bit what [`shade_light_oriented`] gives, spot cones
//! and anisotropic lobes included):
//!
//! ```text
//! L = ka ⊙ ambient + Σ_j V_j · s_j · att_j(d_j) · C_j ⊙ ( kd · max(n·l_j, 0) + ks · max(r_j·v, 0)^exponent )
//! r_j = 2(n·l_j)n − l_j,  the specular term counted only where n·l_j > 0
//! ```
//!
//! Scene files describe the same types in RON:
//!
//! ```ron
//! materials: { "shiny": (kd: (0.1, 0.2, 0.7), ks: (0.6, 0.6, 0.6), exponent: 80.0) },
//! lights: [ Point(position: (3.0, 6.0, 4.0), color: (30.0, 30.0, 28.0), falloff: InverseSquare) ],
//! ```

mod lanes;
mod light;
mod material;
mod phong;
mod power;
mod texture;

pub use lanes::{SampleLanes, ShadingLanes, reflected_lanes};
pub use light::{
    Falloff, Light, LightSample, POINT_LANES, PointLanes, SpotCone, TowardsLanes,
    normalize_lanes_portable, towards_lanes_portable,
};
pub use material::Material;
pub use phong::{
    LightTerm, ShadingTerms, ShadingVertex, Visibility, shade, shade_gouraud, shade_gouraud_terms,
    shade_light, shade_light_oriented, shade_oriented, shade_terms,
};
pub use texture::{ColorMaps, Texture, bumped_normal};
