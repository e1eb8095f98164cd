//! Tiles of the image and the parallel loop over them: rayon, a progress bar, cancellation.

use std::sync::atomic::{AtomicBool, Ordering};

use glam::Vec3;
use rayon::prelude::*;

use super::{RenderError, RenderOptions};
use crate::image::Image;

/// A rectangle of pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
}

impl Tile {
    /// Its pixels as (column, row), row by row.
    pub fn pixels(&self) -> impl Iterator<Item = (u32, u32)> + use<> {
        let Tile {
            x,
            y,
            width,
            height,
        } = *self;
        (y..y + height).flat_map(move |row| (x..x + width).map(move |column| (column, row)))
    }

    /// Number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Copies `pixels` (row by row, as [`Tile::pixels`] lists them) into `image`, whose first
    /// row is film row `first_row`.
    pub fn paste(&self, image: &mut Image, first_row: u32, pixels: &[Vec3]) {
        self.paste_rows(&mut image.pixels, image.width, first_row, pixels);
    }

    /// Copies `values` (row by row, as [`Tile::pixels`] lists them; none or all of them) into
    /// `rows`, row-major rows `width` long whose first is film row `first_row`.
    pub fn paste_rows<T: Copy>(&self, rows: &mut [T], width: u32, first_row: u32, values: &[T]) {
        let (width, tile_width) = (width as usize, self.width as usize);
        for (r, row) in values.chunks_exact(tile_width).enumerate() {
            let start = (self.y - first_row) as usize * width + r * width + self.x as usize;
            rows[start..start + tile_width].copy_from_slice(row);
        }
    }
}

/// The tiles covering film rows `rows` of a film `width` pixels wide, row by row.
pub fn tiles(width: u32, rows: std::ops::Range<u32>, edge: u32) -> Vec<Tile> {
    let edge = edge.max(1);
    let mut out = Vec::new();
    for y in rows.clone().step_by(edge as usize) {
        for x in (0..width).step_by(edge as usize) {
            out.push(Tile {
                x,
                y,
                width: edge.min(width - x),
                height: edge.min(rows.end - y),
            });
        }
    }
    out
}

/// Runs work on every tile in parallel, in the thread pool asked for, with a progress bar and
/// cancellation.
pub(super) struct Runner<'a> {
    pool: Option<rayon::ThreadPool>,
    threads: usize,
    bar: indicatif::ProgressBar,
    cancel: Option<&'a AtomicBool>,
}

impl<'a> Runner<'a> {
    /// A runner for `steps` tile renders in all.
    pub(super) fn new(options: &RenderOptions<'a>, steps: usize) -> Result<Self, RenderError> {
        // A pool of its own only when the global one (all cores) has the wrong size.
        let pool = match options.threads {
            Some(n) if n != rayon::current_num_threads() => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|_| RenderError::Threads(n))?,
            ),
            _ => None,
        };
        Ok(Self {
            pool,
            threads: options.threads.unwrap_or_else(rayon::current_num_threads),
            bar: progress_bar(options.progress, steps as u64),
            cancel: options.cancel,
        })
    }

    /// Threads that run the tiles.
    pub(super) fn threads(&self) -> usize {
        self.threads
    }

    /// `f(index, tile)` for every tile, in tile order; stops early when cancelled.
    pub(super) fn run<R: Send>(
        &self,
        tiles: &[Tile],
        f: impl Fn(usize, &Tile) -> R + Sync,
    ) -> Result<Vec<R>, RenderError> {
        let work = || {
            tiles
                .par_iter()
                .enumerate()
                .map(|(index, tile)| {
                    if self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                        return None;
                    }
                    let result = f(index, tile);
                    self.bar.inc(1);
                    Some(result)
                })
                .collect::<Option<Vec<_>>>()
        };
        let results = match &self.pool {
            Some(pool) => pool.install(work),
            None => work(),
        };
        results.ok_or(RenderError::Interrupted)
    }

    /// Clears the progress bar.
    pub(super) fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

fn progress_bar(show: bool, length: u64) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(length);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} rendering [{bar:40}] {pos}/{len} tiles, {elapsed} elapsed, ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_cover_the_image_once() {
        let tiles = tiles(37, 0..20, 16);
        let mut seen = vec![0; 37 * 20];
        for tile in &tiles {
            for (x, y) in tile.pixels() {
                seen[(y * 37 + x) as usize] += 1;
            }
        }
        assert!(seen.iter().all(|&n| n == 1));
        assert_eq!(tiles.len(), 3 * 2);
    }
}
