//! phongrt: a CPU ray tracer for Phong-shaded scenes.
//!
//! The pipeline, one module per stage: [`scene`] (parse and validate RON scene files) →
//! [`geometry`] (primitives and obvhs BVHs) → [`shade`] (the stand-alone Phong shader) →
//! [`render`] (camera, tiles, sampling) → [`image`] (PNG and EXR output). [`compare`] measures images against
//! references, [`mitsuba`] exports scenes for Mitsuba 3 and
//! [`sphere_demo`] is a second front end that
//! reuses the shader without any ray tracing; [`cli`] is the command line.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod bench;
pub mod cli;
pub mod compare;
pub mod geometry;
pub mod image;
pub mod meshgen;
pub mod mitsuba;
pub mod render;
pub mod report;
pub mod scene;
pub mod shade;
pub mod sphere_demo;
