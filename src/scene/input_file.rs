//! Reading the files a user names (scene files, meshes) safely: only regular files, never more
//! than a limit (even when a file grows while it is read), never more than the free memory,
//! and text that is not text refused before the whole of it is read.

use std::io::Read;
use std::path::Path;

use super::error::{InputError, InputErrorKind, Location};
use super::mesh_file::available_memory;

/// How much of a file is looked at before the rest is read.
const SNIFF_BYTES: usize = 64 << 10;

/// What a file must hold to be read at all.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Content {
    /// Text throughout: no NUL byte anywhere.
    Text,
    /// Text up to a binary payload (a PLY header): no NUL byte in the first 64 KiB before the
    /// payload begins.
    TextHeader,
    /// Binary data (an image): any bytes.
    Binary,
}

/// Reads the whole input file of the given `kind` ("scene", "mesh") at `path`, of at most
/// `limit` bytes. Refused with an error of `error_kind` (`Limit` for sizes): anything but a
/// regular file or a link to one (directories, devices, FIFOs, sockets), a file over `limit`
/// or over the free memory, one that grows past its size while it is read, and one whose first
/// 64 KiB are not the text `content` says (a NUL byte: binary data or a sparse file's hole).
pub fn read_input_file(
    path: &Path,
    kind: &str,
    limit: u64,
    error_kind: InputErrorKind,
    content: Content,
) -> Result<Vec<u8>, InputError> {
    let error = |m: String| InputError::new(error_kind, path, m);
    let limit_error = |m: String| InputError::new(InputErrorKind::Limit, path, m);
    let metadata =
        std::fs::metadata(path).map_err(|e| error(format!("cannot open {kind} file: {e}")))?;
    if metadata.is_dir() {
        return Err(error(format!("is a directory, not a {kind} file")));
    }
    if !metadata.is_file() {
        return Err(error(format!(
            "is not a regular file (a device, FIFO or socket), so it cannot be a {kind} file"
        )));
    }
    let size = metadata.len();
    if size > limit {
        return Err(limit_error(format!(
            "{kind} file is {size} bytes; the limit is {limit}"
        )));
    }
    if let Some(free) = available_memory()
        && size > free / 2
    {
        return Err(limit_error(format!(
            "{kind} file is {} MiB, more than half of the {} MiB of memory that is free",
            size >> 20,
            free >> 20
        )));
    }
    let file =
        std::fs::File::open(path).map_err(|e| error(format!("cannot read {kind} file: {e}")))?;
    // Past its size at open plus one byte: a file that grows while it is read is noticed.
    let mut reader = file.take(size + 1);
    let mut bytes = Vec::with_capacity(size.min(SNIFF_BYTES as u64) as usize);
    let read = |reader: &mut std::io::Take<std::fs::File>, bytes: &mut Vec<u8>, n: u64| {
        reader
            .by_ref()
            .take(n)
            .read_to_end(bytes)
            .map_err(|e| error(format!("cannot read {kind} file: {e}")))
    };
    read(&mut reader, &mut bytes, SNIFF_BYTES as u64)?;
    check_text(path, kind, &bytes, content, error_kind)?;
    read(&mut reader, &mut bytes, u64::MAX)?;
    if bytes.len() as u64 > size {
        return Err(limit_error(format!(
            "{kind} file grew while it was read (it was {size} bytes when opened)"
        )));
    }
    Ok(bytes)
}

/// Refuses a NUL byte in the text part of `head` (the first bytes of a file), with its line.
fn check_text(
    path: &Path,
    kind: &str,
    head: &[u8],
    content: Content,
    error_kind: InputErrorKind,
) -> Result<(), InputError> {
    let text = match content {
        Content::Text => head,
        Content::TextHeader => {
            let end = find(head, b"end_header").unwrap_or(head.len());
            &head[..end]
        }
        Content::Binary => return Ok(()),
    };
    // UTF-16 text is full of NUL bytes; its readers decode it.
    if super::text_encoding::has_utf16_bom(text) {
        return Ok(());
    }
    let Some(nul) = text.iter().position(|&b| b == 0) else {
        return Ok(());
    };
    // ASCII in UTF-16 without a byte-order mark: every other byte NUL.
    let utf16 = text.len() >= 8
        && text
            .iter()
            .skip(nul % 2)
            .step_by(2)
            .take(64)
            .all(|&b| b == 0);
    let why = if utf16 {
        "it looks like UTF-16 without a byte-order mark: save it as UTF-8"
    } else {
        "binary data, or a sparse file's hole"
    };
    Err(InputError::new(
        error_kind,
        path,
        format!("{kind} file holds a NUL byte where text was expected ({why})"),
    )
    .at(Some(location_of(text, nul))))
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

/// The line and column of byte `offset` in `bytes` (columns counted in bytes).
pub fn location_of(bytes: &[u8], offset: usize) -> Location {
    let before = &bytes[..offset];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let column = offset
        - before
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |i| i + 1)
        + 1;
    Location { line, column }
}

/// The 128-bit XXH3 hash of `bytes`: a digest to tell inputs apart (not to resist forgery),
/// at a cost next to nothing beside reading the file.
pub fn digest(bytes: &[u8]) -> [u8; 16] {
    xxhash_rust::xxh3::xxh3_128(bytes).to_le_bytes()
}

/// `text` without a leading UTF-8 byte-order mark, which some editors write.
pub fn without_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locations_count_lines_and_columns_from_one() {
        let text = b"ab\ncd\nef";
        assert_eq!(location_of(text, 0), Location { line: 1, column: 1 });
        assert_eq!(location_of(text, 4), Location { line: 2, column: 2 });
        assert_eq!(location_of(text, 6), Location { line: 3, column: 1 });
    }

    #[test]
    fn byte_order_marks_are_dropped() {
        assert_eq!(without_bom("\u{feff}Scene("), "Scene(");
        assert_eq!(without_bom("Scene("), "Scene(");
    }
}
