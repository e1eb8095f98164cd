//! The command line: `phongrt [render|sphere|compare|export-mitsuba|bench|report|mesh] ...`.
//!
//! `main.rs` only calls [`main`]; each subcommand is a function here that reads its arguments,
//! calls the library and prints a summary. Exit status: 0 on success, 2 for bad input (scene,
//! mesh, image or output path), 1 for an internal failure, 130 when interrupted.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Parser, Subcommand};

use crate::geometry::Geometry;
use crate::image::{ImageFormat, OutputError, check_output_path, write_image};
use crate::render::{self, RenderError, RenderOptions, RenderStats};
use crate::scene::{InputError, Scene};
use crate::sphere_demo::SphereDemo;

/// Set by Ctrl-C; renders stop at the next tile.
pub static CANCEL: AtomicBool = AtomicBool::new(false);

/// phongrt: a CPU ray tracer for Phong-shaded scenes.
///
/// With no command, renders the embedded default scene to renders/default.png.
#[derive(Debug, Parser)]
#[command(version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render a scene file to PNG and/or EXR.
    Render(RenderArgs),
    /// Draw the assignment's shaded sphere from its equation (no ray tracing).
    Sphere {
        /// Output image (.png or .exr).
        #[arg(short, long, default_value = "renders/sphere.png")]
        output: PathBuf,
        /// Image edge in pixels.
        #[arg(long, default_value_t = 256)]
        size: u32,
    },
    /// Compare an image with a reference: relMSE, RMSE, PSNR, bad pixels, mean FLIP.
    Compare {
        /// Our image (.exr, or .png).
        ours: PathBuf,
        /// The reference image (.exr, or .png).
        reference: PathBuf,
        /// Write the FLIP error map here (.png).
        #[arg(long)]
        heatmap: Option<PathBuf>,
        /// Write ours, the reference and the heatmap side by side here (.png).
        #[arg(long)]
        side_by_side: Option<PathBuf>,
        /// Print the measures as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Benchmark a scene: BVH build time, per-frame speed, thread scaling, time split.
    Bench {
        /// The scene file (RON).
        scene: PathBuf,
        /// Frames measured (after one warm-up frame), at all threads and at one.
        #[arg(long, default_value_t = 5)]
        frames: usize,
        /// Threads for the "all threads" runs (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Spend the scene's samples in every pixel instead of adaptively.
        #[arg(long)]
        uniform: bool,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Speed against error for every scene with a Mitsuba reference (CSV, plot, summary).
    Report {
        /// Scenes (names in scenes/), default: all with a reference in renders/reference.
        #[arg(long, value_delimiter = ',')]
        scenes: Vec<String>,
        /// Sample counts (steps of about √2, so the time to the error bound is read off closely).
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "1,2,4,6,8,12,16,24,32,48,64"
        )]
        samples: Vec<u32>,
        /// Runs per point; the median is kept.
        #[arg(long, default_value_t = 5)]
        repeat: usize,
        /// Also time Mitsuba 3 (needs `pip install mitsuba`) in the same run.
        #[arg(long)]
        mitsuba: bool,
        /// Measure nothing: redraw the plot and summary from the folder's speed_vs_error.csv.
        #[arg(long)]
        replot: bool,
        /// Output folder.
        #[arg(short, long, default_value = "renders/report")]
        output: PathBuf,
    },
    /// Write a Mitsuba 3 scene (XML plus PLY meshes) that describes the same image.
    ExportMitsuba {
        /// The scene file (RON).
        scene: PathBuf,
        /// Output folder (created if missing).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Write a procedural mesh (icosphere, torus, cube) as a PLY file.
    Mesh {
        /// The shape.
        #[command(subcommand)]
        shape: MeshShape,
        /// Output .ply file.
        #[arg(short, long, global = true, default_value = "mesh.ply")]
        output: PathBuf,
    },
}

/// The shapes `phongrt mesh` makes.
#[derive(Debug, Subcommand)]
pub enum MeshShape {
    /// Unit icosphere with 20·4ⁿ faces and radial normals.
    Icosphere {
        /// Subdivision steps n.
        #[arg(long, default_value_t = 2)]
        subdivisions: u32,
    },
    /// Torus around the y axis with 2·segments·rings faces and analytic normals.
    Torus {
        /// Distance from the centre to the tube's centre line.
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
    /// Adaptive sampling's refinement threshold (relative colour difference between
    /// neighbouring pixel centres).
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
    /// artefact that the default, Hanika's offset, removes).
    #[arg(long)]
    pub no_terminator_fix: bool,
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

/// Everything that can end a command early.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// Bad input: exit status 2.
    #[error("{0}")]
    Input(#[from] InputError),
    /// A bad command-line value: exit status 2.
    #[error("{0}")]
    Usage(String),
    /// An image could not be written: exit status 1.
    #[error("{0}")]
    Output(#[from] OutputError),
    /// Ctrl-C: exit status 130.
    #[error("interrupted; no image was written")]
    Interrupted,
    /// Anything else: exit status 1.
    #[error("{0}")]
    Internal(String),
}

impl From<RenderError> for AppError {
    fn from(e: RenderError) -> Self {
        match e {
            RenderError::Interrupted => AppError::Interrupted,
            RenderError::Threads(_) => AppError::Usage(e.to_string()),
        }
    }
}

impl AppError {
    /// The process exit status for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            AppError::Input(_) | AppError::Usage(_) => 2,
            AppError::Output(_) | AppError::Internal(_) => 1,
            AppError::Interrupted => 130,
        }
    }
}

/// Runs the command line and returns the exit status. A panic (a bug, never bad input) is
/// reported in one line without a backtrace and exits with status 1.
pub fn main() -> i32 {
    let cli = Cli::parse();
    let _ = ctrlc::set_handler(|| CANCEL.store(true, Ordering::SeqCst));
    std::panic::set_hook(Box::new(|info| {
        let message = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        eprintln!("internal error: {message} (this is a bug in phongrt; please report it)");
    }));
    match std::panic::catch_unwind(|| run(cli)) {
        Ok(Ok(())) => 0,
        Ok(Err(e)) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
        Err(_) => 1,
    }
}

/// Runs one parsed command.
pub fn run(cli: Cli) -> Result<(), AppError> {
    match cli.command {
        None => render_default(),
        Some(Command::Render(args)) => render_command(&args),
        Some(Command::Sphere { output, size }) => sphere_command(&output, size),
        Some(Command::Mesh { shape, output }) => mesh_command(&shape, &output),
        Some(Command::Compare {
            ours,
            reference,
            heatmap,
            side_by_side,
            json,
        }) => compare_command(
            &ours,
            &reference,
            heatmap.as_deref(),
            side_by_side.as_deref(),
            json,
        ),
        Some(Command::Bench {
            scene,
            frames,
            threads,
            uniform,
            json,
        }) => {
            if threads == Some(0) || frames == 0 {
                return Err(AppError::Usage(
                    "--threads and --frames must be at least 1".into(),
                ));
            }
            let options = RenderOptions {
                sampling: if uniform {
                    render::Sampling::Uniform
                } else {
                    RenderOptions::default().sampling
                },
                cancel: Some(&CANCEL),
                ..RenderOptions::default()
            };
            let report = crate::bench::run(&scene, frames, threads, &options)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report)
                        .map_err(|e| AppError::Internal(e.to_string()))?
                );
            } else {
                println!("{}", crate::bench::format(&report));
            }
            Ok(())
        }
        Some(Command::Report {
            scenes,
            samples,
            repeat,
            mitsuba,
            replot,
            output,
        }) => {
            if samples.contains(&0) {
                return Err(AppError::Usage("--samples must all be at least 1".into()));
            }
            crate::report::run(
                &crate::report::ReportOptions {
                    scenes,
                    samples,
                    repeat,
                    mitsuba,
                    output,
                },
                replot,
            )
        }
        Some(Command::ExportMitsuba { scene, output }) => {
            let scene = Scene::load(&scene)?;
            let xml = crate::mitsuba::export(&scene, &output).map_err(InputError::from)?;
            println!("{}", xml.display());
            Ok(())
        }
    }
}

fn render_default() -> Result<(), AppError> {
    let output = PathBuf::from("renders/default.png");
    std::fs::create_dir_all("renders")
        .map_err(|e| AppError::Internal(format!("cannot create renders/: {e}")))?;
    let scene = Scene::default_scene();
    render_scene(scene, &[output], &RenderArgsTail::default())
}

/// The render flags that apply after the scene is loaded.
#[derive(Debug, Default)]
struct RenderArgsTail {
    samples: Option<u32>,
    threads: Option<usize>,
    tile: Option<u32>,
    size: Option<(u32, u32)>,
    no_terminator_fix: bool,
    uniform: bool,
    threshold: Option<f32>,
    max_samples: Option<u32>,
}

impl RenderArgsTail {
    /// Uniform when asked for (`--uniform`, or an explicit `--samples N`), else adaptive.
    fn sampling(&self) -> render::Sampling {
        if self.uniform || self.samples.is_some() {
            render::Sampling::Uniform
        } else {
            render::Sampling::Adaptive {
                threshold: self.threshold.unwrap_or(render::DEFAULT_ADAPTIVE_THRESHOLD),
            }
        }
    }
}

fn render_command(args: &RenderArgs) -> Result<(), AppError> {
    // Check outputs first, so a long render is never thrown away at the end.
    for o in &args.outputs {
        check_output_path(o)?;
    }
    let scene = Scene::load(&args.scene)?;
    render_scene(
        scene,
        &args.outputs,
        &RenderArgsTail {
            samples: args.samples,
            threads: args.threads,
            tile: Some(args.tile),
            size: args.size,
            no_terminator_fix: args.no_terminator_fix,
            uniform: args.uniform,
            threshold: Some(args.threshold),
            max_samples: args.max_samples,
        },
    )
}

fn apply_overrides(scene: &mut Scene, tail: &RenderArgsTail) -> Result<(), AppError> {
    if let Some(s) = tail.samples.or(tail.max_samples) {
        scene.film.samples = s;
    }
    if let Some((w, h)) = tail.size {
        scene.film.width = w;
        scene.film.height = h;
    }
    if scene.film.samples == 0 {
        return Err(AppError::Usage("--samples must be at least 1".into()));
    }
    crate::scene::check_film_limits(
        scene.film.width as u64,
        scene.film.height as u64,
        scene.film.samples as u64,
    )
    .map_err(|(_, m)| AppError::Usage(m))?;
    if tail.threads == Some(0) {
        return Err(AppError::Usage("--threads must be at least 1".into()));
    }
    if tail.tile == Some(0) {
        return Err(AppError::Usage("--tile must be at least 1".into()));
    }
    if let Some(t) = tail.threshold
        && !(t.is_finite() && t >= 0.0)
    {
        return Err(AppError::Usage(format!(
            "--threshold must be a number ≥ 0, got {t}"
        )));
    }
    Ok(())
}

fn render_scene(
    mut scene: Scene,
    outputs: &[PathBuf],
    tail: &RenderArgsTail,
) -> Result<(), AppError> {
    let formats = outputs
        .iter()
        .map(|o| check_output_path(o))
        .collect::<Result<Vec<ImageFormat>, _>>()?;
    apply_overrides(&mut scene, tail)?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let start = std::time::Instant::now();
    let geometry = Geometry::build(&scene.spheres, std::mem::take(&mut scene.meshes));
    if geometry.mesh_stats.degenerate_triangles > 0 {
        eprintln!(
            "warning: {} degenerate (zero-area) triangles were skipped",
            geometry.mesh_stats.degenerate_triangles
        );
    }
    let options = RenderOptions {
        tile: tail.tile.unwrap_or(render::DEFAULT_TILE),
        threads: tail.threads,
        progress: true,
        cancel: Some(&CANCEL),
        terminator_fix: !tail.no_terminator_fix,
        sampling: tail.sampling(),
    };
    let (image, stats) = render::render(&scene, &geometry, &options)?;
    for (o, f) in outputs.iter().zip(formats) {
        write_image(&image, o, f)?;
    }
    let names: Vec<String> = outputs.iter().map(|o| o.display().to_string()).collect();
    println!(
        "{}: {}",
        names.join(", "),
        summary(&scene, &stats, start.elapsed().as_secs_f64())
    );
    Ok(())
}

/// The one-line summary of a render.
pub fn summary(scene: &Scene, stats: &RenderStats, total_seconds: f64) -> String {
    let rays = (stats.rays.camera + stats.rays.shadow) as f64;
    let pixels = scene.film.width as f64 * scene.film.height as f64;
    let sampling = if stats.refined_pixels > 0
        || stats.rays.camera < pixels as u64 * scene.film.samples as u64
    {
        format!(
            "{} spp adaptive ({:.1}% of pixels refined, {:.2} camera rays per pixel)",
            scene.film.samples,
            100.0 * stats.refined_pixels as f64 / pixels,
            stats.rays.camera as f64 / pixels
        )
    } else {
        format!("{} spp", scene.film.samples)
    };
    format!(
        "{}x{}, {}, {} tiles, {:.3} s ({:.3} s total), {:.0} tiles/s, {:.2} Mrays/s ({} camera + {} shadow rays, {} threads)",
        scene.film.width,
        scene.film.height,
        sampling,
        stats.tiles,
        stats.seconds,
        total_seconds,
        stats.tiles as f64 / stats.seconds.max(1e-9),
        rays / stats.seconds.max(1e-9) / 1e6,
        stats.rays.camera,
        stats.rays.shadow,
        stats.threads,
    )
}

fn sphere_command(output: &Path, size: u32) -> Result<(), AppError> {
    let format = check_output_path(output)?;
    if size == 0 || size as u64 > crate::scene::MAX_EDGE {
        return Err(AppError::Usage(format!(
            "--size must be between 1 and {}",
            crate::scene::MAX_EDGE
        )));
    }
    let image = SphereDemo::new(size).draw();
    write_image(&image, output, format)?;
    println!(
        "{}: {size}x{size} sphere drawn from its equation",
        output.display()
    );
    Ok(())
}

fn mesh_command(shape: &MeshShape, output: &Path) -> Result<(), AppError> {
    use crate::meshgen;
    let mesh = match *shape {
        MeshShape::Icosphere { subdivisions } if subdivisions > 9 => {
            return Err(AppError::Usage(
                "--subdivisions is at most 9 (5 million faces)".into(),
            ));
        }
        MeshShape::Icosphere { subdivisions } => meshgen::icosphere(subdivisions),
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
            meshgen::torus(major, minor, segments, rings)
        }
        MeshShape::Cube => meshgen::cube(),
    };
    let positions: Vec<glam::Vec3> = mesh.positions.iter().map(|p| p.as_vec3()).collect();
    crate::scene::mesh_file::write_ply(output, &positions, &mesh.normals, &mesh.faces)
        .map_err(|e| AppError::Internal(format!("{}: cannot write mesh: {e}", output.display())))?;
    println!(
        "{}: {} vertices, {} triangles",
        output.display(),
        positions.len(),
        mesh.faces.len()
    );
    Ok(())
}

fn compare_command(
    ours: &Path,
    reference: &Path,
    heatmap: Option<&Path>,
    side_by_side: Option<&Path>,
    json: bool,
) -> Result<(), AppError> {
    use crate::compare;
    let pictures: Vec<(&Path, bool)> = heatmap
        .map(|p| (p, false))
        .into_iter()
        .chain(side_by_side.map(|p| (p, true)))
        .collect();
    for (path, _) in &pictures {
        check_output_path(path)?;
    }
    let a = compare::read_image(ours)?;
    let b = compare::read_image(reference)?;
    let metrics = compare::compare(&a, &b).ok_or_else(|| {
        AppError::Usage(format!(
            "{} is {}x{} but {} is {}x{}",
            ours.display(),
            a.width,
            a.height,
            reference.display(),
            b.width,
            b.height
        ))
    })?;
    for (path, triple) in pictures {
        let picture = if triple {
            compare::side_by_side(&a, &b)
        } else {
            compare::heatmap(&a, &b)
        };
        write_image(&picture, path, check_output_path(path)?)?;
    }
    if json {
        println!(
            "{}",
            serde_json::to_string(&metrics).map_err(|e| AppError::Internal(e.to_string()))?
        );
    } else {
        println!(
            "relMSE {:.3e}  RMSE {:.3e}  PSNR {:.2} dB  bad pixels {:.4}%  mean FLIP {:.4}  ({} pixels)",
            metrics.rel_mse,
            metrics.rmse,
            metrics.psnr,
            metrics.bad_pixel_share * 100.0,
            metrics.mean_flip,
            metrics.pixels
        );
    }
    Ok(())
}
