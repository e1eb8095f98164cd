//! Speed against error: `phongrt report [--mitsuba] [-o renders/report]`.
//!
//! For every scene with a Mitsuba reference (`renders/reference/NAME.exr`), renders it at a range
//! of sample counts, adaptively and uniformly, timing the whole `phongrt render` process (parse,
//! BVH build, render, EXR write; median of `--repeat` runs, more for renders too short for that
//! many to add up to half a second), and measures each image against the reference. With
//! `--mitsuba` it also times Mitsuba 3 (`reference/mitsuba_render.py --time`: `llvm_ad_rgb`,
//! render only, after a warm-up render, synchronised; runs counted the same way) on the exported
//! scene at the same sample counts, in the same run. It writes `speed_vs_error.csv`,
//! `speed_vs_error.png` and `summary.md` (the time each renderer needs to reach relMSE ≤ 1e-4,
//! and the ratio) into the output folder. Mitsuba's independent sampler has relMSE ∝ 1/spp, so
//! its time to the bound is read off its longest run as t·relMSE/bound.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use timing::{Runs, time_mitsuba, time_phongrt};

use crate::Error;
use crate::export::export_mitsuba;
use crate::image::compare::{Metrics, compare};
use crate::image::{Image, read_exr, read_image};
use crate::scene::Scene;

/// The error bound the report measures time to.
pub const REL_MSE_BOUND: f64 = 1e-4;
/// The bad-pixel bound the summary's last column also asks of phongrt.
pub const BAD_PIXEL_BOUND: f64 = 1e-3;
/// Each timing's runs add up to at least this (within its most runs), beyond `--repeat`.
pub const MIN_TIMED_SECONDS: f64 = 0.5;

/// One measured point.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    /// Scene name.
    pub scene: String,
    /// `phongrt` or `mitsuba`.
    pub renderer: String,
    /// `adaptive`, `uniform` (phongrt) or `independent` (Mitsuba).
    pub mode: String,
    /// Samples per pixel (the maximum, for adaptive).
    pub spp: u32,
    /// Median seconds.
    pub seconds: f64,
    /// relMSE against the reference.
    pub rel_mse: f64,
    /// Share of bad pixels.
    pub bad_pixel_share: f64,
}

/// What to measure.
#[derive(Clone, Debug)]
pub struct ReportOptions {
    /// Scene names (empty: every scene with a reference).
    pub scenes: Vec<String>,
    /// Sample counts.
    pub samples: Vec<u32>,
    /// Runs per point (the median is kept).
    pub repeat: usize,
    /// Also time Mitsuba 3.
    pub mitsuba: bool,
    /// Output folder.
    pub output: PathBuf,
}

pub mod throughput;
mod timing;

pub(super) fn internal(e: impl std::fmt::Display) -> Error {
    Error::Measurement(e.to_string())
}

pub(super) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

pub(super) fn referenced_scenes(root: &Path) -> Result<Vec<String>, Error> {
    let mut names: Vec<String> = std::fs::read_dir(root.join("renders/reference"))
        .map_err(|e| internal(format!("renders/reference: {e}")))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "exr"))
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    names.sort();
    Ok(names)
}

fn metrics(image: &Path, reference: &Image) -> Result<Metrics, Error> {
    let ours = read_image(image)?;
    compare(&ours, reference).ok_or_else(|| internal("image and reference differ in size"))
}

/// The repository root (the current folder), the scenes `options` asks for (every scene with
/// a reference when none), and the work folder `target/report`, created.
pub(super) fn setting(options: &ReportOptions) -> Result<(PathBuf, Vec<String>, PathBuf), Error> {
    let root = std::env::current_dir().map_err(internal)?;
    let scenes = if options.scenes.is_empty() {
        referenced_scenes(&root)?
    } else {
        options.scenes.clone()
    };
    let work = root.join("target/report");
    std::fs::create_dir_all(&work).map_err(internal)?;
    Ok((root, scenes, work))
}

/// Measures every point; prints progress on stderr.
pub fn measure(options: &ReportOptions) -> Result<Vec<Point>, Error> {
    let (root, scenes, work) = setting(options)?;
    let mut points = Vec::new();
    for name in &scenes {
        points.extend(measure_scene(name, &root, &work, options)?);
    }
    Ok(points)
}

/// The points of scene `name` (`root/scenes/NAME.ron`, its reference in
/// `root/renders/reference/`), rendering into `work`.
fn measure_scene(
    name: &str,
    root: &Path,
    work: &Path,
    options: &ReportOptions,
) -> Result<Vec<Point>, Error> {
    let scene_path = root.join("scenes").join(format!("{name}.ron"));
    let reference = read_exr(&root.join("renders/reference").join(format!("{name}.exr")))?;
    let image = work.join(format!("{name}.exr"));
    let mitsuba = if options.mitsuba {
        let scene = Scene::load(&scene_path)?;
        let xml = export_mitsuba(&scene, &work.join(format!("mitsuba_{name}")))?;
        Some((xml, work.join(format!("{name}_mitsuba.exr"))))
    } else {
        None
    };
    let point = |renderer: &str, mode: &str, spp: u32, seconds: f64, m: Metrics| {
        eprintln!(
            "{name} {renderer} {mode} {spp} spp: {seconds:.4} s, relMSE {:.2e}",
            m.rel_mse
        );
        Point {
            scene: name.to_string(),
            renderer: renderer.into(),
            mode: mode.into(),
            spp,
            seconds,
            rel_mse: m.rel_mse,
            bad_pixel_share: m.bad_pixel_share,
        }
    };
    // Both renderers at one sample count, then the next: a burst of load on this shared
    // machine then falls on both rather than on one renderer's whole curve.
    let runs = Runs {
        at_least: options.repeat,
        seconds: MIN_TIMED_SECONDS,
    };
    let mut points = Vec::new();
    for &spp in &options.samples {
        for (mode, flag) in [("adaptive", "--max-samples"), ("uniform", "--samples")] {
            let spp_arg = spp.to_string();
            let seconds = time_phongrt(&scene_path, &[flag, &spp_arg], &image, runs)?;
            points.push(point(
                "phongrt",
                mode,
                spp,
                seconds,
                metrics(&image, &reference)?,
            ));
        }
        if let Some((xml, image)) = &mitsuba {
            let seconds = time_mitsuba(xml, spp, image, runs)?;
            let m = metrics(image, &reference)?;
            points.push(point("mitsuba", "independent", spp, seconds, m));
        }
    }
    // Listed by renderer and mode, each by sample count.
    points.sort_by_key(|p| match (p.renderer.as_str(), p.mode.as_str()) {
        ("phongrt", "adaptive") => 0,
        ("phongrt", _) => 1,
        _ => 2,
    });
    Ok(points)
}

/// phongrt's fastest point with relMSE ≤ [`REL_MSE_BOUND`] (the criterion Mitsuba's time is read
/// off by), and with `bad_pixels` also a bad-pixel share within that bound.
pub fn phongrt_point_at_bound<'a>(
    points: &'a [Point],
    scene: &str,
    mode: &str,
    bad_pixels: Option<f64>,
) -> Option<&'a Point> {
    points
        .iter()
        .filter(|p| p.scene == scene && p.renderer == "phongrt" && p.mode == mode)
        .filter(|p| p.rel_mse <= REL_MSE_BOUND)
        .filter(|p| bad_pixels.is_none_or(|b| p.bad_pixel_share <= b))
        .min_by(|a, b| a.seconds.total_cmp(&b.seconds))
}

/// phongrt's time to relMSE ≤ [`REL_MSE_BOUND`]: its fastest point within it.
pub fn phongrt_time_to_bound(points: &[Point], scene: &str, mode: &str) -> Option<f64> {
    phongrt_point_at_bound(points, scene, mode, None).map(|p| p.seconds)
}

/// Mitsuba's time to relMSE ≤ bound, from its longest run: t · relMSE / bound.
pub fn mitsuba_time_to_bound(points: &[Point], scene: &str) -> Option<f64> {
    points
        .iter()
        .filter(|p| p.scene == scene && p.renderer == "mitsuba")
        .max_by_key(|p| p.spp)
        .map(|p| p.seconds * p.rel_mse / REL_MSE_BOUND)
}

/// The summary table in Markdown.
pub fn summary(points: &[Point]) -> String {
    let mut scenes: Vec<&str> = points.iter().map(|p| p.scene.as_str()).collect();
    scenes.dedup();
    let mut out = String::from(
        "| scene | phongrt adaptive (s) | phongrt uniform (s) | Mitsuba 3 llvm_ad_rgb (s) | Mitsuba ÷ phongrt | phongrt bad pixels there | phongrt adaptive, also ≤ 0.1% bad (s) |\n|---|---|---|---|---|---|---|\n",
    );
    let show = |t: Option<f64>| t.map_or("—".to_string(), |t| format!("{t:.3}"));
    for scene in scenes {
        let adaptive = phongrt_point_at_bound(points, scene, "adaptive", None);
        let uniform = phongrt_point_at_bound(points, scene, "uniform", None);
        let strict = phongrt_point_at_bound(points, scene, "adaptive", Some(BAD_PIXEL_BOUND));
        let mitsuba = mitsuba_time_to_bound(points, scene);
        let best = [adaptive, uniform]
            .into_iter()
            .flatten()
            .min_by(|a, b| a.seconds.total_cmp(&b.seconds));
        let ratio = match (mitsuba, best) {
            (Some(m), Some(b)) => format!("{:.1}×", m / b.seconds),
            _ => "—".into(),
        };
        let bad = best.map_or("—".to_string(), |b| {
            format!("{:.3}% ({} spp)", 100.0 * b.bad_pixel_share, b.spp)
        });
        let _ = writeln!(
            out,
            "| {scene} | {} | {} | {} | {ratio} | {bad} | {} |",
            show(adaptive.map(|p| p.seconds)),
            show(uniform.map(|p| p.seconds)),
            show(mitsuba),
            show(strict.map(|p| p.seconds)),
        );
    }
    out
}

/// Writes the CSV.
pub fn write_csv(points: &[Point], path: &Path) -> Result<(), Error> {
    let mut csv = String::from("scene,renderer,mode,spp,seconds,rel_mse,bad_pixel_share\n");
    for p in points {
        let _ = writeln!(
            csv,
            "{},{},{},{},{:.6},{:.6e},{:.6e}",
            p.scene, p.renderer, p.mode, p.spp, p.seconds, p.rel_mse, p.bad_pixel_share
        );
    }
    std::fs::write(path, csv).map_err(|e| internal(format!("{}: {e}", path.display())))
}

/// Registers a system sans-serif font for plot labels; false when none is found.
pub fn register_plot_font() -> bool {
    let candidates = [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/TTF/DejaVuSans.ttf",
        "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    ];
    for path in candidates {
        if let Ok(bytes) = std::fs::read(path) {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font(
                "sans-serif",
                plotters::style::FontStyle::Normal,
                bytes,
            )
            .is_ok()
            {
                return true;
            }
        }
    }
    false
}

/// Plots seconds against relMSE, one panel per scene, log-log, with the bound as a line.
pub fn plot(points: &[Point], path: &Path) -> Result<(), Error> {
    use plotters::prelude::*;
    let has_font = register_plot_font();
    let mut scenes: Vec<&str> = points.iter().map(|p| p.scene.as_str()).collect();
    scenes.dedup();
    let columns = 3usize;
    let rows = scenes.len().div_ceil(columns).max(1);
    let root =
        BitMapBackend::new(path, (420 * columns as u32, 320 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(internal)?;
    for (scene, panel) in scenes.iter().zip(root.split_evenly((rows, columns)).iter()) {
        let mine: Vec<&Point> = points.iter().filter(|p| p.scene == *scene).collect();
        plot_panel(panel, scene, &mine, has_font)?;
    }
    root.present().map_err(internal)?;
    Ok(())
}

/// A plotted curve: the points of one renderer and mode.
struct Curve {
    renderer: &'static str,
    mode: &'static str,
    rgb: (u8, u8, u8),
    label: &'static str,
}

const CURVES: [Curve; 3] = [
    Curve {
        renderer: "phongrt",
        mode: "adaptive",
        rgb: (200, 60, 30),
        label: "phongrt adaptive",
    },
    Curve {
        renderer: "phongrt",
        mode: "uniform",
        rgb: (230, 150, 40),
        label: "phongrt uniform",
    },
    Curve {
        renderer: "mitsuba",
        mode: "independent",
        rgb: (40, 90, 200),
        label: "Mitsuba 3",
    },
];

/// The smallest and largest of `values`.
pub(super) fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    })
}

/// One scene's panel: seconds against relMSE for each renderer and mode, and the bound.
fn plot_panel(
    panel: &plotters::drawing::DrawingArea<
        plotters::prelude::BitMapBackend,
        plotters::coord::Shift,
    >,
    scene: &str,
    points: &[&Point],
    has_font: bool,
) -> Result<(), Error> {
    use plotters::prelude::*;
    let (tmin, tmax) = range(points.iter().map(|p| p.seconds));
    let (emin, emax) = range(points.iter().map(|p| p.rel_mse).chain([REL_MSE_BOUND]));
    let mut builder = ChartBuilder::on(panel);
    builder
        .margin(12)
        .x_label_area_size(if has_font { 32 } else { 0 })
        .y_label_area_size(if has_font { 56 } else { 0 });
    if has_font {
        builder.caption(scene, ("sans-serif", 18));
    }
    let mut chart = builder
        .build_cartesian_2d(
            (tmin * 0.7..tmax * 1.4).log_scale(),
            (emin * 0.5..emax * 2.0).log_scale(),
        )
        .map_err(internal)?;
    if has_font {
        chart
            .configure_mesh()
            .x_desc("seconds")
            .y_desc("relMSE")
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&|v| format!("{v:.2}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(internal)?;
    }
    chart
        .draw_series(LineSeries::new(
            [(tmin * 0.7, REL_MSE_BOUND), (tmax * 1.4, REL_MSE_BOUND)],
            BLACK.mix(0.4),
        ))
        .map_err(internal)?;
    for curve in CURVES {
        let (r, g, b) = curve.rgb;
        let mut ordered: Vec<&&Point> = points
            .iter()
            .filter(|p| p.renderer == curve.renderer && p.mode == curve.mode)
            .collect();
        ordered.sort_by_key(|p| p.spp);
        let label = has_font.then_some(curve.label);
        plot_curve(&mut chart, &ordered, RGBColor(r, g, b), label)?;
    }
    if has_font {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(internal)?;
    }
    Ok(())
}

/// One renderer's points, joined in the order given, labelled with `label` in the legend.
fn plot_curve(
    chart: &mut plotters::chart::ChartContext<
        '_,
        plotters::prelude::BitMapBackend<'_>,
        plotters::coord::cartesian::Cartesian2d<
            plotters::coord::combinators::LogCoord<f64>,
            plotters::coord::combinators::LogCoord<f64>,
        >,
    >,
    points: &[&&Point],
    color: plotters::style::RGBColor,
    label: Option<&str>,
) -> Result<(), Error> {
    use plotters::prelude::*;
    if points.is_empty() {
        return Ok(());
    }
    let pts: Vec<(f64, f64)> = points.iter().map(|p| (p.seconds, p.rel_mse)).collect();
    let drawn = chart
        .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
        .map_err(internal)?;
    if let Some(label) = label {
        drawn.label(label).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
        });
    }
    chart
        .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
        .map_err(internal)?;
    Ok(())
}

/// Reads points back from a CSV written by [`write_csv`].
pub fn read_csv(path: &Path) -> Result<Vec<Point>, Error> {
    let text =
        std::fs::read_to_string(path).map_err(|e| internal(format!("{}: {e}", path.display())))?;
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, line)| {
            let f: Vec<&str> = line.split(',').collect();
            let bad = || {
                internal(format!(
                    "{}:{}: expected 7 comma-separated fields",
                    path.display(),
                    i + 2
                ))
            };
            if f.len() != 7 {
                return Err(bad());
            }
            let num = |k: usize| f[k].parse::<f64>().map_err(|_| bad());
            Ok(Point {
                scene: f[0].into(),
                renderer: f[1].into(),
                mode: f[2].into(),
                spp: f[3].parse().map_err(|_| bad())?,
                seconds: num(4)?,
                rel_mse: num(5)?,
                bad_pixel_share: num(6)?,
            })
        })
        .collect()
}

/// The machine a report measured on, as a line under its table: the CPU's model, its logical
/// cores and the instruction-set level phongrt's kernels ran at, so that runs on different
/// machines are not read as a before and after.
pub fn machine_line() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            info.lines().find_map(|line| {
                let (key, value) = line.split_once(':')?;
                (key.trim() == "model name").then(|| value.trim().to_string())
            })
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let best = crate::simd::Simd::supported()
        .last()
        .copied()
        .unwrap_or(crate::simd::Simd::PORTABLE)
        .level()
        .name();
    format!(
        "Measured on {cpu}, {cores} logical cores; phongrt's kernels at {} (the best this CPU has: {best}).\n",
        crate::simd::Simd::detect().level().name()
    )
}

/// Runs the whole report; with `replot`, redraws the plot and summary from the existing CSV.
pub fn run(options: &ReportOptions, replot: bool) -> Result<(), Error> {
    std::fs::create_dir_all(&options.output).map_err(internal)?;
    let csv = options.output.join("speed_vs_error.csv");
    let points = if replot {
        read_csv(&csv)?
    } else {
        let points = measure(options)?;
        write_csv(&points, &csv)?;
        points
    };
    plot(&points, &options.output.join("speed_vs_error.png"))?;
    let table = summary(&points);
    // A replot does not know where its CSV was measured.
    let text = if replot {
        table.clone()
    } else {
        format!("{table}\n{}", machine_line())
    };
    std::fs::write(options.output.join("summary.md"), &text).map_err(internal)?;
    println!(
        "Time to reach relMSE ≤ 1e-4 (phongrt: whole process, its fastest point within the bound; Mitsuba: render only, t·relMSE/1e-4 from its longest run):\n{table}"
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_machine_line_names_the_cpu_cores_and_the_kernels_level() {
        let line = machine_line();
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert!(
            line.contains(&format!(", {cores} logical cores;")),
            "{line}"
        );
        let level = crate::simd::Simd::detect().level().name();
        assert!(line.contains(&format!("kernels at {level} ")), "{line}");
        assert!(
            line.ends_with(").\n") && line.lines().count() == 1,
            "{line}"
        );
        assert!(!line.starts_with("Measured on ,"), "{line}");
    }

    fn point(renderer: &str, mode: &str, spp: u32, seconds: f64, rel_mse: f64) -> Point {
        Point {
            scene: "s".into(),
            renderer: renderer.into(),
            mode: mode.into(),
            spp,
            seconds,
            rel_mse,
            bad_pixel_share: 0.0,
        }
    }

    #[test]
    fn times_to_bound() {
        let points = [
            point("phongrt", "adaptive", 4, 0.02, 3e-4),
            point("phongrt", "adaptive", 16, 0.05, 5e-5),
            point("phongrt", "adaptive", 64, 0.2, 1e-5),
            point("mitsuba", "independent", 16, 0.1, 4e-4),
            point("mitsuba", "independent", 256, 1.6, 2.5e-5),
        ];
        assert_eq!(phongrt_time_to_bound(&points, "s", "adaptive"), Some(0.05));
        assert_eq!(phongrt_time_to_bound(&points, "s", "uniform"), None);
        // From the longest run: 1.6 s × 2.5e-5 / 1e-4 = 0.4 s.
        assert!((mitsuba_time_to_bound(&points, "s").unwrap() - 0.4).abs() < 1e-12);
        assert!(
            summary(&points).contains("| s | 0.050 | — | 0.400 | 8.0× | 0.000% (16 spp) | 0.050 |"),
            "{}",
            summary(&points)
        );
        // The bad-pixel column: a point within relMSE but not the bad-pixel bound is skipped.
        let mut strict = points.to_vec();
        strict[1].bad_pixel_share = 2e-3;
        assert_eq!(phongrt_time_to_bound(&strict, "s", "adaptive"), Some(0.05));
        let found = phongrt_point_at_bound(&strict, "s", "adaptive", Some(BAD_PIXEL_BOUND));
        assert_eq!(found.map(|p| p.spp), Some(64));
    }
}
