//! Text files written by other tools (OBJ, MTL) in the encodings they come in: UTF-8, UTF-16
//! with a byte-order mark (Windows editors), and UTF-8 with stray Latin-1 bytes in names and
//! comments (older exporters). Where the odd bytes cannot change what the file means, the
//! text is read on and the caller warns; elsewhere it is refused with the line.

use std::borrow::Cow;

use super::error::Location;
use super::input_file::{location_of, without_bom};

/// How text that was not plain UTF-8 was read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reading {
    /// UTF-16 (little- or big-endian) with a byte-order mark.
    Utf16,
    /// Lines that are not UTF-8 read as Latin-1: how many, and where the first odd byte is.
    Latin1 { lines: usize, first: Location },
}

impl Reading {
    /// The warning for a file read this way.
    pub fn warning(&self, file: &std::path::Path) -> String {
        match self {
            Reading::Utf16 => format!(
                "{}: read as UTF-16 (it has a UTF-16 byte-order mark)",
                file.display()
            ),
            Reading::Latin1 { lines, first } => format!(
                "{}:{first}: {} not UTF-8; read as Latin-1 (only names and comments are affected)",
                file.display(),
                if *lines == 1 {
                    "1 line is".to_string()
                } else {
                    format!("{lines} lines are")
                },
            ),
        }
    }
}

/// Whether `bytes` start with a UTF-16 byte-order mark.
pub fn has_utf16_bom(bytes: &[u8]) -> bool {
    bytes.starts_with(&[0xff, 0xfe]) || bytes.starts_with(&[0xfe, 0xff])
}

/// `bytes` as text. UTF-16 with a byte-order mark is decoded. Otherwise, lines that are not
/// UTF-8 are read as Latin-1 when `names_only(first_word)` says such a line only names
/// something or comments; any other such line is refused with its location.
pub fn decode_text<'a>(
    bytes: &'a [u8],
    names_only: impl Fn(&str) -> bool,
) -> Result<(Cow<'a, str>, Option<Reading>), Location> {
    if has_utf16_bom(bytes) {
        return decode_utf16(bytes).map(|t| (Cow::Owned(t), Some(Reading::Utf16)));
    }
    if let Ok(text) = std::str::from_utf8(bytes) {
        return Ok((Cow::Borrowed(without_bom(text)), None));
    }
    let mut text = String::with_capacity(bytes.len() + 16);
    let (mut lines, mut first, mut offset) = (0, None, 0);
    for line in bytes.split_inclusive(|&b| b == b'\n') {
        match std::str::from_utf8(line) {
            Ok(s) => text.push_str(s),
            Err(e) => {
                let at = location_of(bytes, offset + e.valid_up_to());
                let latin1: String = line.iter().map(|&b| b as char).collect();
                let word = latin1.split_whitespace().next().unwrap_or("");
                if !names_only(word) {
                    return Err(at);
                }
                lines += 1;
                first.get_or_insert(at);
                text.push_str(&latin1);
            }
        }
        offset += line.len();
    }
    let first = first.expect("invalid UTF-8 lies on some line");
    let text = match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    };
    Ok((Cow::Owned(text), Some(Reading::Latin1 { lines, first })))
}

/// UTF-16 after its byte-order mark; an unpaired surrogate or an odd byte at the end is refused
/// at its line.
fn decode_utf16(bytes: &[u8]) -> Result<String, Location> {
    let little = bytes[0] == 0xff;
    let units: Vec<u16> = bytes[2..]
        .chunks(2)
        .map(|c| match (c, little) {
            ([a, b], true) => u16::from_le_bytes([*a, *b]),
            ([a, b], false) => u16::from_be_bytes([*a, *b]),
            _ => 0xdc00, // a lone trailing byte: refused below as an unpaired surrogate
        })
        .collect();
    let mut text = String::with_capacity(units.len());
    let mut line = 1;
    for unit in char::decode_utf16(units.iter().copied()) {
        match unit {
            Ok(c) => {
                if c == '\n' {
                    line += 1;
                }
                text.push(c);
            }
            Err(_) => return Err(Location { line, column: 1 }),
        }
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(word: &str) -> bool {
        matches!(word, "#" | "usemtl" | "o" | "g")
    }

    #[test]
    fn utf8_is_borrowed_and_its_bom_dropped() {
        let (text, how) = decode_text("\u{feff}v 1 2 3\n".as_bytes(), names).unwrap();
        assert_eq!((text.as_ref(), how), ("v 1 2 3\n", None));
        assert!(matches!(text, Cow::Borrowed(_)));
    }

    #[test]
    fn utf16_with_a_bom_either_way_round() {
        let source = "# é\nv 1 2 3\n";
        let le: Vec<u8> = [0xff, 0xfe]
            .into_iter()
            .chain(source.encode_utf16().flat_map(u16::to_le_bytes))
            .collect();
        let be: Vec<u8> = [0xfe, 0xff]
            .into_iter()
            .chain(source.encode_utf16().flat_map(u16::to_be_bytes))
            .collect();
        for bytes in [le, be] {
            let (text, how) = decode_text(&bytes, names).unwrap();
            assert_eq!((text.as_ref(), how), (source, Some(Reading::Utf16)));
        }
        // An unpaired surrogate on line 2.
        let mut bad: Vec<u8> = vec![0xff, 0xfe];
        bad.extend("a\nb".encode_utf16().flat_map(u16::to_le_bytes));
        bad.extend(0xd800u16.to_le_bytes());
        assert_eq!(
            decode_text(&bad, names),
            Err(Location { line: 2, column: 1 })
        );
    }

    #[test]
    fn latin1_only_in_names_and_comments() {
        let bytes = b"v 0 0 0\nusemtl Terraind\xe6k\n# caf\xe9\nf 1 1 1\n";
        let (text, how) = decode_text(bytes, names).unwrap();
        assert!(text.contains("usemtl Terraindæk\n# café\n"), "{text}");
        assert_eq!(
            how,
            Some(Reading::Latin1 {
                lines: 2,
                first: Location {
                    line: 2,
                    column: 16
                }
            })
        );
        let bytes = b"v 0 0 0\nv 1 \xe9 0\n";
        assert_eq!(
            decode_text(bytes, names),
            Err(Location { line: 2, column: 5 })
        );
    }
}
