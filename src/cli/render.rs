//! `phongrt render SCENE.ron -o OUT.png [-o OUT.exr] [options]`, and `phongrt` alone, which
//! renders the embedded default scene to `renders/default.png`.

use std::path::PathBuf;

use super::{AppError, CANCEL};
use crate::PreparedScene;
use crate::image::{ImageFormat, check_output_path, write_exr_part, write_image};
use crate::render::{self, RenderOptions, RenderStats, Sampling};
use crate::scene::{Film, Scene, check_film_limits};
use crate::shard::{PartIdentity, Shard, exr_part};

/// Arguments of `phongrt render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// The scene file (RON).
    pub scene: PathBuf,
    /// Output image, .png (sRGB) or .exr (linear float); may be given more than once.
    #[arg(short, long = "output", required = true)]
    pub outputs: Vec<PathBuf>,
    /// Exactly N uniform samples in every pixel (overrides the scene's film.samples and turns
    /// adaptive sampling off).
    #[arg(long)]
    pub samples: Option<u32>,
    /// Spend the scene's samples in every pixel instead of adaptively.
    #[arg(long)]
    pub uniform: bool,
    /// Adaptive sampling with at most N samples per pixel (overrides the scene's film.samples).
    #[arg(long, conflicts_with_all = ["samples", "uniform"])]
    pub max_samples: Option<u32>,
    /// Adaptive sampling's refinement threshold (relative color difference between
    /// neighboring pixel centers).
    #[arg(long, default_value_t = render::DEFAULT_ADAPTIVE_THRESHOLD)]
    pub threshold: f32,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Tile edge in pixels.
    #[arg(long, default_value_t = render::DEFAULT_TILE)]
    pub tile: u32,
    /// Film size WxH (overrides the scene, for quick previews).
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Start shadow rays on smooth meshes from the flat triangle (shows the shadow-terminator
    /// artifact that the default, Hanika's offset, removes).
    #[arg(long)]
    pub no_terminator_fix: bool,
    /// Render only part I of N (whole rows of 8x8 blocks, numbered from 0) into one .exr part;
    /// `phongrt merge` puts the parts together.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
}

impl Default for RenderArgs {
    /// The scene's own settings, written to `renders/default.png`.
    fn default() -> Self {
        Self {
            scene: PathBuf::new(),
            outputs: vec![PathBuf::from("renders/default.png")],
            samples: None,
            uniform: false,
            max_samples: None,
            threshold: render::DEFAULT_ADAPTIVE_THRESHOLD,
            threads: None,
            tile: render::DEFAULT_TILE,
            size: None,
            no_terminator_fix: false,
            shard: None,
        }
    }
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X', '×'])
        .ok_or_else(|| format!("expected WxH, e.g. 640x480, got `{s}`"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| format!("`{v}` is not a positive whole number"))
    };
    Ok((parse(w)?, parse(h)?))
}

/// `phongrt render`.
pub fn run(args: &RenderArgs) -> Result<(), AppError> {
    // Outputs first, so that a long render is never thrown away at the end.
    for o in &args.outputs {
        check_output_path(o)?;
    }
    render_scene(Scene::load(&args.scene)?, args)
}

/// `phongrt` with no command.
pub fn render_default() -> Result<(), AppError> {
    std::fs::create_dir_all("renders")
        .map_err(|e| AppError::Internal(format!("cannot create renders/: {e}")))?;
    render_scene(Scene::default_scene(), &RenderArgs::default())
}

impl RenderArgs {
    /// The film after `--samples`, `--max-samples` and `--size`, within the limits.
    fn film(&self, scene: &Film) -> Result<Film, AppError> {
        let mut film = *scene;
        if let Some(s) = self.samples.or(self.max_samples) {
            film.samples = s;
        }
        if let Some((w, h)) = self.size {
            (film.width, film.height) = (w, h);
        }
        if film.samples == 0 {
            return Err(AppError::Usage("--samples must be at least 1".into()));
        }
        check_film_limits(film.width as u64, film.height as u64, film.samples as u64)
            .map_err(|(_, m)| AppError::Usage(m))?;
        Ok(film)
    }

    /// The render options, checked.
    fn options(&self) -> Result<RenderOptions<'static>, AppError> {
        if self.threads == Some(0) {
            return Err(AppError::Usage("--threads must be at least 1".into()));
        }
        if self.tile == 0 {
            return Err(AppError::Usage("--tile must be at least 1".into()));
        }
        if !(self.threshold.is_finite() && self.threshold >= 0.0) {
            return Err(AppError::Usage(format!(
                "--threshold must be a number ≥ 0, got {}",
                self.threshold
            )));
        }
        // Uniform when asked for (`--uniform`, or an explicit `--samples N`), else adaptive.
        let sampling = if self.uniform || self.samples.is_some() {
            Sampling::Uniform
        } else {
            Sampling::Adaptive {
                threshold: self.threshold,
            }
        };
        Ok(RenderOptions {
            tile: self.tile,
            threads: self.threads,
            progress: true,
            cancel: Some(&CANCEL),
            terminator_fix: !self.no_terminator_fix,
            sampling,
            ..RenderOptions::default()
        })
    }
}

fn render_scene(mut scene: Scene, args: &RenderArgs) -> Result<(), AppError> {
    let formats = args
        .outputs
        .iter()
        .map(|o| check_output_path(o))
        .collect::<Result<Vec<ImageFormat>, _>>()?;
    scene.film = args.film(&scene.film)?;
    let mut options = args.options()?;
    let film = scene.film;
    if let Some(shard) = args.shard {
        if args.outputs.len() != 1 || formats[0] != ImageFormat::Exr {
            return Err(AppError::Usage(
                "--shard writes one part, an .exr: give one -o PART.exr and put the parts together with `phongrt merge`".into(),
            ));
        }
        options.rows = Some(shard.rows(film.height).map_err(AppError::Usage)?);
    }
    let start = std::time::Instant::now();
    let prepared = PreparedScene::new(scene);
    for w in prepared.warnings() {
        eprintln!("warning: {w}");
    }
    let output = prepared.render(&options)?;
    match (args.shard, options.rows) {
        (Some(shard), Some((first_row, _))) => {
            let identity = PartIdentity::new(&prepared.scene().inputs, &film, &options, shard);
            let part = exr_part(&identity, film.width, film.height, first_row);
            write_exr_part(&output.image, &args.outputs[0], &part)?;
        }
        _ => {
            for (o, f) in args.outputs.iter().zip(formats) {
                write_image(&output.image, o, f)?;
            }
        }
    }
    let names: Vec<String> = args
        .outputs
        .iter()
        .map(|o| o.display().to_string())
        .collect();
    // A shard's figures are of its own rows.
    let (shown, part) = match (args.shard, options.rows) {
        (Some(shard), Some((first, end))) => (
            Film {
                height: end - first,
                ..film
            },
            format!(" (shard {shard}: rows {first}..{end} of {})", film.height),
        ),
        _ => (film, String::new()),
    };
    let seconds = start.elapsed().as_secs_f64();
    super::print(format_args!(
        "{}: {}{part}",
        names.join(", "),
        summary(&shown, &output.stats, seconds)
    ))?;
    Ok(())
}

/// The one-line summary of a render.
pub fn summary(film: &Film, stats: &RenderStats, total_seconds: f64) -> String {
    let rays = (stats.rays.camera + stats.rays.shadow) as f64;
    let pixels = film.width as f64 * film.height as f64;
    let sampling =
        if stats.refined_pixels > 0 || stats.rays.camera < pixels as u64 * film.samples as u64 {
            format!(
                "{} spp adaptive ({:.1}% of pixels refined, {:.2} camera rays per pixel)",
                film.samples,
                100.0 * stats.refined_pixels as f64 / pixels,
                stats.rays.camera as f64 / pixels
            )
        } else {
            format!("{} spp", film.samples)
        };
    format!(
        "{}x{}, {}, {} tiles, {:.3} s ({:.3} s total), {:.0} tiles/s, {:.2} Mrays/s ({} camera + {} shadow rays, {})",
        film.width,
        film.height,
        sampling,
        stats.tiles,
        stats.seconds,
        total_seconds,
        stats.tiles as f64 / stats.seconds.max(1e-9),
        rays / stats.seconds.max(1e-9) / 1e6,
        stats.rays.camera,
        stats.rays.shadow,
        crate::counted(stats.threads, "thread"),
    )
}
