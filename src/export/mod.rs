//! Writing scenes and meshes for other programs: Mitsuba 3 scenes ([`mitsuba`]) and PLY meshes
//! ([`ply`]).

pub mod mitsuba;
pub mod ply;

pub use mitsuba::{ExportError, export_mitsuba};
pub use ply::{write_ply, write_ply_with_uvs};
