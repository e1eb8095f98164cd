//! `phongrt merge PARTS... -o OUT.(exr|png)`: the parts that `phongrt render --shard I/N` wrote,
//! put together.

use std::path::PathBuf;

use super::AppError;
use crate::image::{check_output_path, write_image};

/// Arguments of `phongrt merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The parts (.exr), in any order.
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// The whole image, .png (sRGB) or .exr (linear float).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// `phongrt merge`.
pub fn run(args: &MergeArgs) -> Result<(), AppError> {
    let format = check_output_path(&args.output)?;
    let merged = crate::shard::merge(&args.parts)?;
    write_image(&merged.image, &args.output, format)?;
    let (image, count) = (&merged.image, merged.identity.shard.count);
    super::print(format_args!(
        "{}: merged {count} of {count} shards, all {} rows of {}x{}",
        args.output.display(),
        image.height,
        image.width,
        image.height
    ))
}
