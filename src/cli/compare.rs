//! `phongrt compare OURS REF [--heatmap H.png] [--side-by-side S.png] [--json]`.

use std::path::PathBuf;

use super::AppError;
use crate::image::compare::{compare, heatmap, side_by_side};
use crate::image::{check_output_path, read_image, write_image};

/// Arguments of `phongrt compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// Our image (.exr, or .png).
    pub ours: PathBuf,
    /// The reference image (.exr, or .png).
    pub reference: PathBuf,
    /// Write the FLIP error map here (.png).
    #[arg(long)]
    pub heatmap: Option<PathBuf>,
    /// Write ours, the reference and the heatmap side by side here (.png).
    #[arg(long)]
    pub side_by_side: Option<PathBuf>,
    /// Print the measures as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `phongrt compare`.
pub fn run(args: &CompareArgs) -> Result<(), AppError> {
    let pictures = [(&args.heatmap, false), (&args.side_by_side, true)];
    for (path, _) in &pictures {
        if let Some(path) = path {
            check_output_path(path)?;
        }
    }
    let a = read_image(&args.ours)?;
    let b = read_image(&args.reference)?;
    let metrics = compare(&a, &b).ok_or_else(|| {
        AppError::Usage(format!(
            "{} is {}x{} but {} is {}x{}",
            args.ours.display(),
            a.width,
            a.height,
            args.reference.display(),
            b.width,
            b.height
        ))
    })?;
    for (path, triple) in pictures {
        if let Some(path) = path {
            let picture = if triple {
                side_by_side(&a, &b)
            } else {
                heatmap(&a, &b)
            };
            write_image(&picture, path, check_output_path(path)?)?;
        }
    }
    if args.json {
        super::print(format_args!(
            "{}",
            serde_json::to_string(&metrics).map_err(|e| AppError::Internal(e.to_string()))?
        ))?;
    } else {
        super::print(format_args!(
            "relMSE {:.3e}  RMSE {:.3e}  PSNR {:.2} dB  bad pixels {:.4}%  mean FLIP {:.4}  ({} pixels)",
            metrics.rel_mse,
            metrics.rmse,
            metrics.psnr,
            metrics.bad_pixel_share * 100.0,
            metrics.mean_flip,
            metrics.pixels
        ))?;
    }
    Ok(())
}
