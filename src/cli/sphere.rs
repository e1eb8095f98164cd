//! `phongrt sphere -o renders/sphere.png [--size N]`: the shader's second front end.

use std::path::PathBuf;

use super::AppError;
use crate::image::{check_output_path, write_image};
use crate::scene::MAX_EDGE;
use crate::sphere_demo::SphereDemo;

/// Arguments of `phongrt sphere`.
#[derive(Debug, clap::Args)]
pub struct SphereArgs {
    /// Output image (.png or .exr).
    #[arg(short, long, default_value = "renders/sphere.png")]
    pub output: PathBuf,
    /// Image edge in pixels.
    #[arg(long, default_value_t = 256)]
    pub size: u32,
}

/// `phongrt sphere`.
pub fn run(args: &SphereArgs) -> Result<(), AppError> {
    let format = check_output_path(&args.output)?;
    if args.size == 0 || args.size as u64 > MAX_EDGE {
        return Err(AppError::Usage(format!(
            "--size must be between 1 and {MAX_EDGE}"
        )));
    }
    let image = SphereDemo::new(args.size).draw();
    write_image(&image, &args.output, format)?;
    super::print(format_args!(
        "{}: {size}x{size} sphere drawn from its equation",
        args.output.display(),
        size = args.size
    ))?;
    Ok(())
}
