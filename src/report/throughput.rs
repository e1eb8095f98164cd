//! Raw throughput against Mitsuba 3: `phongrt report --throughput`.
//!
//! For every scene with a Mitsuba reference, renders it at 1920×1080 with 4 and with 64 uniform
//! samples per pixel and times the whole `phongrt render` process; right after each, at the
//! same sample count, it times Mitsuba 3 `llvm_ad_rgb`'s warm render of the exported scene at
//! that size (`reference/mitsuba_render.py --time`, one light at a time, as for the
//! speed-against-error report). `--repeat` such pairs: the verdict is the median of the pairs'
//! ratios, which a machine whose speed drifts over the run biases less than a ratio of two
//! medians taken minutes apart. Beside the median it gives the lowest and highest of the pairs'
//! ratios, so that a run on a noisy machine shows itself. Writes `throughput.csv` and
//! `throughput.md` (phongrt's time over Mitsuba's: at most 1 is as fast).

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::timing::{Runs, time_mitsuba, time_phongrt};
use super::{ReportOptions, internal, median, range};
use crate::Error;
use crate::export::export_mitsuba;
use crate::scene::Scene;

/// The film of the comparison.
pub const WIDTH: u32 = 1920;
/// The film of the comparison.
pub const HEIGHT: u32 = 1080;
/// The sample counts compared.
pub const SAMPLES: [u32; 2] = [4, 64];

/// One scene at one sample count, both renderers.
#[derive(Clone, Debug, Serialize)]
pub struct Throughput {
    /// Scene name.
    pub scene: String,
    /// Uniform samples per pixel.
    pub spp: u32,
    /// phongrt's whole process, median seconds.
    pub phongrt_seconds: f64,
    /// Mitsuba's warm render, median seconds.
    pub mitsuba_seconds: f64,
    /// The median over the pairs of phongrt's time over Mitsuba's right after it.
    pub ratio: f64,
    /// The lowest of the pairs' ratios.
    pub ratio_low: f64,
    /// The highest of the pairs' ratios.
    pub ratio_high: f64,
}

impl Throughput {
    /// Its fields in order, seconds with `seconds` decimals and ratios with `ratios`.
    fn cells(&self, seconds: usize, ratios: usize) -> [String; 7] {
        [
            self.scene.clone(),
            self.spp.to_string(),
            format!("{:.seconds$}", self.phongrt_seconds),
            format!("{:.seconds$}", self.mitsuba_seconds),
            format!("{:.ratios$}", self.ratio),
            format!("{:.ratios$}", self.ratio_low),
            format!("{:.ratios$}", self.ratio_high),
        ]
    }
}

/// Measures every referenced scene (or `options.scenes`); prints progress on stderr.
pub fn measure(options: &ReportOptions) -> Result<Vec<Throughput>, Error> {
    let (root, scenes, work) = super::setting(options)?;
    let mut out = Vec::new();
    for name in &scenes {
        let scene_path = root.join("scenes").join(format!("{name}.ron"));
        let mut scene = Scene::load(&scene_path)?;
        scene.film.width = WIDTH;
        scene.film.height = HEIGHT;
        let xml = export_mitsuba(&scene, &work.join(format!("throughput_{name}")))?;
        let image = work.join(format!("{name}_throughput.exr"));
        let size = format!("{WIDTH}x{HEIGHT}");
        for spp in SAMPLES {
            let spp_arg = spp.to_string();
            let args = ["--size", size.as_str(), "--samples", spp_arg.as_str()];
            let (mut phongrt, mut mitsuba, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
            for _ in 0..options.repeat.max(1) {
                let p = time_phongrt(&scene_path, &args, &image, Runs::exactly(1))?;
                let m = time_mitsuba(&xml, spp, &image, Runs::exactly(1))?;
                phongrt.push(p);
                mitsuba.push(m);
                ratios.push(p / m);
            }
            let (phongrt_seconds, mitsuba_seconds) = (median(phongrt), median(mitsuba));
            let (ratio_low, ratio_high) = range(ratios.iter().copied());
            let ratio = median(ratios);
            eprintln!(
                "{name} {WIDTH}x{HEIGHT} {spp} spp: phongrt {phongrt_seconds:.3} s, Mitsuba {mitsuba_seconds:.3} s, pairs' ratio {ratio:.3} ({ratio_low:.3}–{ratio_high:.3})"
            );
            out.push(Throughput {
                scene: name.clone(),
                spp,
                phongrt_seconds,
                mitsuba_seconds,
                ratio,
                ratio_low,
                ratio_high,
            });
        }
    }
    Ok(out)
}

/// The table in Markdown.
pub fn table(points: &[Throughput]) -> String {
    let mut out = String::from(
        "| scene | spp | phongrt, whole process (s) | Mitsuba 3 llvm_ad_rgb, warm render (s) | phongrt ÷ Mitsuba (median of pairs) | lowest–highest pair |\n|---|---|---|---|---|---|\n",
    );
    for p in points {
        let [scene, spp, phongrt, mitsuba, ratio, low, high] = p.cells(3, 2);
        let _ = writeln!(
            out,
            "| {scene} | {spp} | {phongrt} | {mitsuba} | {ratio} | {low}–{high} |"
        );
    }
    out
}

/// Measures and writes `throughput.csv` and `throughput.md` into `dir`; returns the table.
pub fn run(options: &ReportOptions, dir: &Path) -> Result<String, Error> {
    let points = measure(options)?;
    let mut csv = String::from(
        "scene,spp,phongrt_seconds,mitsuba_seconds,pair_ratio,pair_ratio_low,pair_ratio_high\n",
    );
    for p in &points {
        let _ = writeln!(csv, "{}", p.cells(6, 4).join(","));
    }
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| internal(format!("{}: {e}", path.display())))
    };
    write("throughput.csv", &csv)?;
    let table = table(&points);
    write(
        "throughput.md",
        &format!("{table}\n{}", super::machine_line()),
    )?;
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_gives_the_pairs_ratio_not_the_ratio_of_medians() {
        let points = [Throughput {
            scene: "s".into(),
            spp: 4,
            phongrt_seconds: 1.5,
            mitsuba_seconds: 0.5,
            ratio: 2.75,
            ratio_low: 2.5,
            ratio_high: 3.1,
        }];
        assert!(table(&points).contains("| s | 4 | 1.500 | 0.500 | 2.75 | 2.50–3.10 |"));
        assert_eq!(
            points[0].cells(6, 4).join(","),
            "s,4,1.500000,0.500000,2.7500,2.5000,3.1000"
        );
    }
}
