//! The error of library calls that span several stages ([`crate::PreparedScene`], benchmarks,
//! reports): one variant per stage's own error type. Exit statuses are the command line's
//! business (`phongrt::cli`), not the library's.

use crate::export::ExportError;
use crate::image::OutputError;
use crate::render::RenderError;
use crate::scene::InputError;

/// Any failure of a library call that spans several stages.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Something the user gave is wrong: a scene, a mesh, an image to read.
    #[error(transparent)]
    Input(#[from] InputError),
    /// An image could not be written, or its path cannot take one.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A render stopped without an image.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// A Mitsuba export failed.
    #[error(transparent)]
    Export(#[from] ExportError),
    /// Parts do not make a film.
    #[error(transparent)]
    Merge(#[from] crate::shard::MergeError),
    /// A measurement could not be taken: a program it runs failed, or a file it writes could
    /// not be written.
    #[error("{0}")]
    Measurement(String),
}
