//! Errors in user input, each carrying the file and, where it came from text, line and column.

use std::fmt;
use std::path::{Path, PathBuf};

/// A line and column in a text file, both counted from 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Location {
    /// Line, from 1.
    pub line: usize,
    /// Column, from 1.
    pub column: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// What kind of mistake an [`InputError`] reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputErrorKind {
    /// The file could not be read.
    Unreadable,
    /// The text is not valid syntax for its format.
    Syntax,
    /// The text parses but a value is not allowed.
    Invalid,
    /// A mesh file is missing, malformed or unusable.
    Mesh,
    /// The work asked for exceeds a documented limit.
    Limit,
}

/// A mistake in something the user gave us: a scene file, a mesh file or an image to read.
/// Displays as `FILE:LINE:COLUMN: MESSAGE` (line and column where known).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct InputError {
    /// What kind of mistake.
    pub kind: InputErrorKind,
    /// The file concerned.
    pub file: PathBuf,
    /// Where in it, for text.
    pub location: Option<Location>,
    /// What is wrong, and what was expected.
    pub message: String,
}

impl InputError {
    /// An error with no position in the file.
    pub fn new(kind: InputErrorKind, file: &Path, message: impl Into<String>) -> Self {
        Self {
            kind,
            file: file.to_path_buf(),
            location: None,
            message: message.into(),
        }
    }

    /// The same error at `location`.
    pub fn at(mut self, location: Option<Location>) -> Self {
        self.location = location;
        self
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(location) = self.location {
            write!(f, ":{location}")?;
        }
        write!(f, ": {}", self.message)
    }
}

/// "; did you mean `X`?" for the candidate closest to `found` (fewest edits, transpositions
/// counting as one, at most a third of the name's length or 2), or nothing when none is close.
pub fn suggestion<'a>(found: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    let limit = (found.chars().count() / 3).max(2);
    let lower = found.to_lowercase();
    let best = candidates
        .into_iter()
        .map(|c| (strsim::damerau_levenshtein(&lower, &c.to_lowercase()), c))
        .filter(|(edits, _)| *edits <= limit)
        .min_by_key(|(edits, _)| *edits);
    match best {
        Some((_, name)) => format!("; did you mean `{name}`?"),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggests_the_closest_name() {
        assert_eq!(
            suggestion("radus", ["center", "radius", "material"]),
            "; did you mean `radius`?"
        );
        assert_eq!(suggestion("zzzz", ["center"]), "");
        assert_eq!(suggestion("rde", ["red", "blue"]), "; did you mean `red`?");
        assert_eq!(
            suggestion("inversesquared", ["InverseSquare", "Attenuation"]),
            "; did you mean `InverseSquare`?"
        );
    }

    #[test]
    fn display_has_file_line_column() {
        let e = InputError::new(InputErrorKind::Invalid, Path::new("a.ron"), "bad")
            .at(Some(Location { line: 3, column: 7 }));
        assert_eq!(e.to_string(), "a.ron:3:7: bad");
    }
}
