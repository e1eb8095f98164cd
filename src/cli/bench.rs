//! `phongrt bench SCENE.ron [--frames N] [--threads N] [--uniform] [--json]`.

use std::path::PathBuf;

use super::{AppError, CANCEL};
use crate::render::{RenderOptions, Sampling};

/// Arguments of `phongrt bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// The scene file (RON).
    pub scene: PathBuf,
    /// Frames measured (after one warm-up frame), at all threads and at one.
    #[arg(long, default_value_t = 5)]
    pub frames: usize,
    /// Threads for the "all threads" runs (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Spend the scene's samples in every pixel instead of adaptively.
    #[arg(long)]
    pub uniform: bool,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `phongrt bench`.
pub fn run(args: &BenchArgs) -> Result<(), AppError> {
    if args.threads == Some(0) || args.frames == 0 {
        return Err(AppError::Usage(
            "--threads and --frames must be at least 1".into(),
        ));
    }
    let mut options = RenderOptions {
        cancel: Some(&CANCEL),
        ..RenderOptions::default()
    };
    if args.uniform {
        options.sampling = Sampling::Uniform;
    }
    let report = crate::bench::run(&args.scene, args.frames, args.threads, &options)?;
    if args.json {
        super::print(format_args!("{}", super::json(&report)?))?;
    } else {
        super::print(format_args!("{}", crate::bench::format(&report)))?;
    }
    Ok(())
}
