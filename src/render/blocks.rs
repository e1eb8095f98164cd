//! The camera rays of a tile, block by block: one bundle per 8 × 8 block of pixels it covers,
//! so that a block whose rays can meet only a few primitives tests those directly (see
//! [`crate::geometry::Bundle`]), and the rays of every other block traced as one packet (see
//! [`crate::geometry::Geometry::packet_hits`]). Blocks are fixed on the film, whatever the tile
//! size, and neither path's hit depends on the other rays traced with it, so a pixel's rays
//! never depend on how the image was cut into tiles. Each block's hits are then shaded
//! together, its shadow rays towards each light traced as one packet.

use glam::Vec3;

use super::integrator::BlockShading;
use super::{Integrator, RayCounts, Tile};
use crate::geometry::{Bundle, PACKET, PacketLanes, Ray};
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

    /// The colors seen along `rays`, one per pixel of `tile` in [`Tile::pixels`] order, and
    /// the objects they hit (see [`Integrator::trace_object`]), into `colors`: block by block,
    /// the nearest hits by the block's bundle or as one packet, then the block's colors with
    /// its shadow rays in packets ([`Integrator::block_colors`]), with a block's shading scratch
    /// and packet lanes (reused across calls: they take a few kilobytes to clear).
    #[inline(always)]
    pub(super) fn colors<K: Kernels>(
        &self,
        integrator: &Integrator<K>,
        tile: &Tile,
        rays: &[Ray],
        colors: &mut [(Vec3, u32)],
        counts: &mut RayCounts,
        (shading, lanes): (&mut BlockShading, &mut PacketLanes),
    ) {
        let geometry = integrator.geometry;
        let kernels = integrator.kernels();
        let mut block_rays = [Ray::new(Vec3::ZERO, Vec3::Z, 0.0); PACKET];
        let mut block_hits = [None; PACKET];
        let mut block_colors = [(Vec3::ZERO, 0); PACKET];
        let mut at = [0usize; PACKET];
        let (x_end, y_end) = (tile.x + tile.width, tile.y + tile.height);
        let mut y0 = tile.y;
        while y0 < y_end {
            let y1 = ((y0 / BLOCK + 1) * BLOCK).min(y_end);
            let mut x0 = tile.x;
            while x0 < x_end {
                let x1 = ((x0 / BLOCK + 1) * BLOCK).min(x_end);
                let mut n = 0;
                for y in y0..y1 {
                    for x in x0..x1 {
                        let i = ((y - tile.y) * tile.width + (x - tile.x)) as usize;
                        (block_rays[n], at[n]) = (rays[i], i);
                        n += 1;
                    }
                }
                geometry.camera_hits_with(
                    kernels,
                    &block_rays[..n],
                    self.at(x0, y0),
                    &mut block_hits[..n],
                    lanes,
                );
                integrator.block_colors(
                    &block_rays[..n],
                    &block_hits[..n],
                    &mut block_colors[..n],
                    counts,
                    shading,
                    lanes,
                );
                for k in 0..n {
                    colors[at[k]] = block_colors[k];
                }
                x0 = x1;
            }
            y0 = y1;
        }
    }
}
