//! The camera-ray bundles of a tile: one per 8 × 8 block of pixels it covers, so that a block
//! whose rays can meet only a few primitives tests those directly (see
//! [`crate::geometry::Bundle`]). Blocks are fixed on the film, whatever the tile size, so a
//! pixel's rays never depend on how the image was cut into tiles.

use super::{Integrator, Tile};
use crate::geometry::Bundle;
use crate::simd::Kernels;

/// Edge of a block in pixels.
pub const BLOCK: u32 = 8;

/// The bundles of the blocks a tile covers (`None` for blocks whose rays traverse the BVHs).
pub(super) struct TileBundles {
    first_column: u32,
    first_row: u32,
    columns: u32,
    bundles: Vec<Option<Bundle>>,
}

impl TileBundles {
    /// The bundles of the blocks under `tile`.
    #[inline(always)]
    pub(super) fn new<K: Kernels>(integrator: &Integrator<K>, tile: &Tile) -> Self {
        let (first_column, first_row) = (tile.x / BLOCK, tile.y / BLOCK);
        let columns = (tile.x + tile.width).div_ceil(BLOCK) - first_column;
        let rows = (tile.y + tile.height).div_ceil(BLOCK) - first_row;
        let mut bundles = Vec::with_capacity((columns * rows) as usize);
        for row in first_row..first_row + rows {
            for column in first_column..first_column + columns {
                let (x0, y0) = ((column * BLOCK) as f32, (row * BLOCK) as f32);
                let size = BLOCK as f32;
                bundles.push(
                    integrator
                        .camera
                        .frustum(x0, y0, x0 + size, y0 + size)
                        .and_then(|f| integrator.geometry.bundle(&f)),
                );
            }
        }
        Self {
            first_column,
            first_row,
            columns,
            bundles,
        }
    }

    /// The bundle of the block holding pixel (`x`, `y`), which must lie in the tile.
    #[inline(always)]
    pub(super) fn at(&self, x: u32, y: u32) -> Option<&Bundle> {
        let (column, row) = (x / BLOCK - self.first_column, y / BLOCK - self.first_row);
        self.bundles[(row * self.columns + column) as usize].as_ref()
    }
}
