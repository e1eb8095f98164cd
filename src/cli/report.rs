//! `phongrt report [--mitsuba] [--scenes a,b] [--samples 1,2,4] [--repeat 5] [-o DIR]`.

use std::path::PathBuf;

use super::AppError;
use crate::report::ReportOptions;

/// Arguments of `phongrt report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// Scenes (names in scenes/), default: all with a reference in renders/reference.
    #[arg(long, value_delimiter = ',')]
    pub scenes: Vec<String>,
    /// Sample counts (steps of about √2, so the time to the error bound is read off closely).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1,2,4,6,8,12,16,24,32,48,64"
    )]
    pub samples: Vec<u32>,
    /// Runs per point, at least; renders too short for that many to take half a second run
    /// more (up to 50). The median is kept.
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    /// Also time Mitsuba 3 (needs `pip install mitsuba`) in the same run.
    #[arg(long)]
    pub mitsuba: bool,
    /// Measure nothing: redraw the plot and summary from the folder's speed_vs_error.csv.
    #[arg(long)]
    pub replot: bool,
    /// Instead: raw throughput against Mitsuba 3 at 1920x1080 with 4 and 64 uniform samples
    /// (throughput.csv, throughput.md; needs Mitsuba).
    #[arg(long, conflicts_with = "replot")]
    pub throughput: bool,
    /// Output folder.
    #[arg(short, long, default_value = "renders/report")]
    pub output: PathBuf,
}

/// `phongrt report`.
pub fn run(args: &ReportArgs) -> Result<(), AppError> {
    if args.samples.contains(&0) {
        return Err(AppError::Usage("--samples must all be at least 1".into()));
    }
    let options = ReportOptions {
        scenes: args.scenes.clone(),
        samples: args.samples.clone(),
        repeat: args.repeat,
        mitsuba: args.mitsuba,
        output: args.output.clone(),
    };
    if args.throughput {
        std::fs::create_dir_all(&args.output)
            .map_err(|e| AppError::Internal(format!("{}: {e}", args.output.display())))?;
        let table = crate::report::throughput::run(&options, &args.output)?;
        super::print(format_args!(
            "phongrt's whole process against Mitsuba 3's warm render, 1920x1080, uniform samples:\n{table}"
        ))?;
    } else {
        crate::report::run(&options, args.replot)?;
    }
    Ok(())
}
