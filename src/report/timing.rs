//! Timing whole `phongrt render` processes and Mitsuba 3's warm renders, for the reports.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

use super::{internal, median};
use crate::Error;

/// How many times to run a render for one timing: at least `at_least`, and while the runs
/// so far add up to less than `seconds`, more, up to [`Runs::MAX`]. A render of a few
/// milliseconds moves by as much between runs as between sample counts; only many runs
/// give it a stable median.
#[derive(Clone, Copy, Debug)]
pub(super) struct Runs {
    pub(super) at_least: usize,
    pub(super) seconds: f64,
}

impl Runs {
    /// The most runs of one timing.
    pub(super) const MAX: usize = 50;

    /// Exactly `n` runs (at least one).
    pub(super) fn exactly(n: usize) -> Self {
        Self {
            at_least: n,
            seconds: 0.0,
        }
    }

    /// Whether another run is due after `times`.
    fn more(&self, times: &[f64]) -> bool {
        times.len() < self.at_least.max(1)
            || (times.len() < Self::MAX && times.iter().sum::<f64>() < self.seconds)
    }
}

/// Times `phongrt render` as a whole process; the median of `runs`.
pub(super) fn time_phongrt(
    scene: &Path,
    args: &[&str],
    out: &Path,
    runs: Runs,
) -> Result<f64, Error> {
    let exe = std::env::current_exe().map_err(internal)?;
    let mut times = Vec::new();
    while runs.more(&times) {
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

/// Times Mitsuba on the exported scene; returns its median render seconds of `runs`.
pub(super) fn time_mitsuba(xml: &Path, spp: u32, out: &Path, runs: Runs) -> Result<f64, Error> {
    let output = Command::new("python3")
        .arg("reference/mitsuba_render.py")
        .arg(xml)
        .arg(out)
        .args([
            "--time",
            "--spp",
            &spp.to_string(),
            "--repeat",
            &runs.at_least.max(1).to_string(),
            "--min-seconds",
            &runs.seconds.to_string(),
            "--max-repeat",
            &Runs::MAX.to_string(),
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

#[cfg(test)]
mod tests {
    use super::*;

    /// How many runs `runs` asks for when every run takes `each` seconds.
    fn count(runs: Runs, each: f64) -> usize {
        let mut times = Vec::new();
        while runs.more(&times) {
            times.push(each);
        }
        times.len()
    }

    #[test]
    fn short_renders_run_until_their_runs_add_up_and_long_ones_run_the_least() {
        let runs = Runs {
            at_least: 5,
            seconds: 0.5,
        };
        assert_eq!(count(runs, 1.0), 5);
        assert_eq!(count(runs, 0.04), 13);
        assert_eq!(count(runs, 0.001), Runs::MAX);
        assert_eq!(count(Runs::exactly(1), 0.001), 1);
        assert_eq!(count(Runs::exactly(0), 0.001), 1);
    }
}
