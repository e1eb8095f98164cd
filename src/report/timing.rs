//! Timing whole `phongrt render` processes and Mitsuba 3's warm renders, for the reports.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

use super::{internal, median};
use crate::Error;

/// Times `phongrt render` as a whole process.
pub(super) fn time_phongrt(
    scene: &Path,
    args: &[&str],
    out: &Path,
    repeat: usize,
) -> Result<f64, Error> {
    let exe = std::env::current_exe().map_err(internal)?;
    let mut times = Vec::new();
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        let status = Command::new(&exe)
            .arg("render")
            .arg(scene)
            .args(args)
            .arg("-o")
            .arg(out)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .map_err(internal)?;
        times.push(start.elapsed().as_secs_f64());
        if !status.success() {
            return Err(internal(format!(
                "phongrt render {} failed",
                scene.display()
            )));
        }
    }
    Ok(median(times))
}

/// Times Mitsuba on the exported scene; returns its median render seconds.
pub(super) fn time_mitsuba(xml: &Path, spp: u32, out: &Path, repeat: usize) -> Result<f64, Error> {
    let output = Command::new("python3")
        .arg("reference/mitsuba_render.py")
        .arg(xml)
        .arg(out)
        .args([
            "--time",
            "--spp",
            &spp.to_string(),
            "--repeat",
            &repeat.max(1).to_string(),
        ])
        .stderr(Stdio::inherit())
        .output()
        .map_err(|e| {
            internal(format!(
                "cannot run python3 reference/mitsuba_render.py: {e}"
            ))
        })?;
    if !output.status.success() {
        return Err(internal(
            "reference/mitsuba_render.py failed (is `mitsuba` installed?)",
        ));
    }
    let text = String::from_utf8_lossy(&output.stdout);
    let json: serde_json::Value = serde_json::from_str(text.lines().last().unwrap_or(""))
        .map_err(|e| internal(format!("unexpected output from mitsuba_render.py: {e}")))?;
    json["median_seconds"]
        .as_f64()
        .ok_or_else(|| internal("mitsuba_render.py gave no median_seconds"))
}
