//! phongrt: a CPU ray tracer for Phong-shaded scenes.
//!
//! The pipeline, one module per stage: [`scene`] (parse and validate RON scene files, load
//! meshes) → [`geometry`] (primitives and obvhs BVHs) → [`shade`] (the stand-alone Phong shader)
//! → [`render`] (camera, tiles, sampling) → [`image`] (PNG and EXR output, comparison).
//! [`PreparedScene`] runs the whole pipeline from a scene file to an image; [`export`] writes
//! scenes for Mitsuba 3 and meshes as PLY; [`mod@bench`] and [`report`] measure speed and error;
//! [`sphere_demo`] is a second front end that reuses the shader without any ray tracing;
//! [`simd`] chooses the traversal's instruction set at run time; [`cli`] is the command line.
//!
//! ```
//! use phongrt::{PreparedScene, render::RenderOptions};
//!
//! let scene = PreparedScene::new(phongrt::scene::Scene::default_scene());
//! let output = scene.render(&RenderOptions::default())?;
//! assert_eq!((output.image.width, output.image.height), (320, 240));
//! // The sphere in the middle of the default scene is lit.
//! assert!(output.image.get(160, 120).max_element() > 0.05);
//! # Ok::<(), phongrt::Error>(())
//! ```
#![deny(unsafe_code)]
#![warn(missing_docs)]

#[forbid(unsafe_code)]
pub mod bench;
#[forbid(unsafe_code)]
pub mod cli;
#[forbid(unsafe_code)]
mod error;
#[forbid(unsafe_code)]
pub mod export;
#[forbid(unsafe_code)]
pub mod geometry;
#[forbid(unsafe_code)]
pub mod image;
#[forbid(unsafe_code)]
mod prepared;
#[forbid(unsafe_code)]
pub mod render;
#[forbid(unsafe_code)]
pub mod report;
#[forbid(unsafe_code)]
pub mod scene;
#[forbid(unsafe_code)]
pub mod shade;
#[forbid(unsafe_code)]
pub mod shard;
pub mod simd;
#[forbid(unsafe_code)]
pub mod sphere_demo;

pub use error::Error;
pub use prepared::PreparedScene;

/// `n noun` or `n nouns`, for messages and summaries.
pub(crate) fn counted(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}
