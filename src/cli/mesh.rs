//! `phongrt mesh (icosphere|torus|cube) [options] -o FILE.ply`: procedural meshes.

use std::path::PathBuf;

use super::AppError;
use crate::export::write_ply;
use crate::scene::procedural;

/// Arguments of `phongrt mesh`.
#[derive(Debug, clap::Args)]
pub struct MeshArgs {
    /// The shape.
    #[command(subcommand)]
    pub shape: MeshShape,
    /// Output .ply file.
    #[arg(short, long, global = true, default_value = "mesh.ply")]
    pub output: PathBuf,
}

/// The shapes `phongrt mesh` makes.
#[derive(Debug, clap::Subcommand)]
pub enum MeshShape {
    /// Unit icosphere with 20·4ⁿ faces and radial normals.
    Icosphere {
        /// Subdivision steps n.
        #[arg(long, default_value_t = 2)]
        subdivisions: u32,
    },
    /// Torus around the y axis with 2·segments·rings faces and analytic normals.
    Torus {
        /// Distance from the center to the tube's center line.
        #[arg(long, default_value_t = 1.0)]
        major: f64,
        /// Tube radius.
        #[arg(long, default_value_t = 0.35)]
        minor: f64,
        /// Steps around the y axis.
        #[arg(long, default_value_t = 64)]
        segments: u32,
        /// Steps around the tube.
        #[arg(long, default_value_t = 32)]
        rings: u32,
    },
    /// The cube [−1, 1]³, 12 faces, no normals.
    Cube,
}

/// `phongrt mesh`.
pub fn run(args: &MeshArgs) -> Result<(), AppError> {
    let mesh = match args.shape {
        MeshShape::Icosphere { subdivisions } if subdivisions > 9 => {
            return Err(AppError::Usage(
                "--subdivisions is at most 9 (5 million faces)".into(),
            ));
        }
        MeshShape::Icosphere { subdivisions } => procedural::icosphere(subdivisions),
        MeshShape::Torus {
            major,
            minor,
            segments,
            rings,
        } => {
            if (segments as u64) * (rings as u64) > 1 << 24 {
                return Err(AppError::Usage(
                    "--segments × --rings is at most 16777216".into(),
                ));
            }
            procedural::torus(major, minor, segments, rings)
        }
        MeshShape::Cube => procedural::cube(),
    };
    let positions: Vec<glam::Vec3> = mesh.positions.iter().map(|p| p.as_vec3()).collect();
    let output = &args.output;
    write_ply(output, &positions, &mesh.normals, &mesh.faces)
        .map_err(|e| AppError::Internal(format!("{}: cannot write mesh: {e}", output.display())))?;
    super::print(format_args!(
        "{}: {} vertices, {} triangles",
        output.display(),
        positions.len(),
        mesh.faces.len()
    ))?;
    Ok(())
}
