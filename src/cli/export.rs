//! `phongrt export-mitsuba SCENE.ron -o DIR/`.

use std::path::PathBuf;

use super::AppError;
use crate::export::export_mitsuba;
use crate::scene::Scene;

/// Arguments of `phongrt export-mitsuba`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The scene file (RON).
    pub scene: PathBuf,
    /// Output folder (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// `phongrt export-mitsuba`.
pub fn run(args: &ExportArgs) -> Result<(), AppError> {
    let scene = Scene::load(&args.scene)?;
    let xml = export_mitsuba(&scene, &args.output)?;
    super::print(format_args!("{}", xml.display()))?;
    Ok(())
}
