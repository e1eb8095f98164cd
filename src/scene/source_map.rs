//! Where each value of a RON document starts, by path (`objects[2].radius`), so validation
//! errors found after serde has parsed the file can still point at a line and column.
//!
//! This is a small structural scan, not a parser: it follows brackets, strings, comments and
//! `name:` fields, which is all that paths need. It runs only when an error is reported.

use std::collections::HashMap;

use super::error::Location;

/// Start positions of the values in a RON text, keyed by path.
#[derive(Debug, Default)]
pub struct SourceMap {
    positions: HashMap<String, Location>,
}

struct Scanner<'a> {
    chars: Vec<char>,
    index: usize,
    line: usize,
    column: usize,
    map: &'a mut HashMap<String, Location>,
}

impl SourceMap {
    /// Scans `text`.
    pub fn new(text: &str) -> Self {
        let mut positions = HashMap::new();
        let mut scanner = Scanner {
            chars: text.chars().collect(),
            index: 0,
            line: 1,
            column: 1,
            map: &mut positions,
        };
        scanner.value(String::new(), 0);
        Self { positions }
    }

    /// Where the value at `path` starts, or failing that its nearest enclosing value.
    pub fn locate(&self, path: &str) -> Option<Location> {
        let mut path = path;
        loop {
            if let Some(&l) = self.positions.get(path) {
                return Some(l);
            }
            let cut = path.rfind(['.', '['])?;
            path = &path[..cut];
        }
    }
}

impl Scanner<'_> {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.index).copied()
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.index += 1;
        if c == '\n' {
            self.line += 1;
            self.column = 1;
        } else {
            self.column += 1;
        }
        Some(c)
    }

    fn here(&self) -> Location {
        Location {
            line: self.line,
            column: self.column,
        }
    }

    fn skip_blank(&mut self) {
        loop {
            match self.peek() {
                Some(c) if c.is_whitespace() => {
                    self.bump();
                }
                Some('/') if self.chars.get(self.index + 1) == Some(&'/') => {
                    while let Some(c) = self.bump() {
                        if c == '\n' {
                            break;
                        }
                    }
                }
                Some('/') if self.chars.get(self.index + 1) == Some(&'*') => {
                    self.bump();
                    self.bump();
                    while let Some(c) = self.bump() {
                        if c == '*' && self.peek() == Some('/') {
                            self.bump();
                            break;
                        }
                    }
                }
                _ => return,
            }
        }
    }

    fn word(&mut self) -> String {
        let mut w = String::new();
        while let Some(c) = self.peek() {
            if c.is_alphanumeric() || matches!(c, '_' | '.' | '+' | '-') {
                w.push(c);
                self.bump();
            } else {
                break;
            }
        }
        w
    }

    fn string(&mut self) -> String {
        let mut s = String::new();
        self.bump();
        while let Some(c) = self.bump() {
            match c {
                '\\' => {
                    if let Some(e) = self.bump() {
                        s.push(e);
                    }
                }
                '"' => break,
                c => s.push(c),
            }
        }
        s
    }

    /// Scans one value at `path`; returns the string's text when the value was a string.
    fn value(&mut self, path: String, depth: usize) -> Option<String> {
        self.skip_blank();
        let here = self.here();
        self.map.entry(path.clone()).or_insert(here);
        if depth > 64 {
            return None;
        }
        let mut result = None;
        match self.peek()? {
            '"' => result = Some(self.string()),
            '(' | '[' | '{' => self.group(&path, depth),
            _ => {
                let w = self.word();
                if w.is_empty() {
                    self.bump();
                    return None;
                }
                self.skip_blank();
                if self.peek() == Some('(') {
                    self.group(&path, depth);
                }
            }
        }
        result
    }

    fn group(&mut self, path: &str, depth: usize) {
        let open = self.bump();
        let close = match open {
            Some('(') => ')',
            Some('[') => ']',
            _ => '}',
        };
        let mut position = 0;
        loop {
            self.skip_blank();
            match self.peek() {
                None => return,
                Some(c) if c == close => {
                    self.bump();
                    return;
                }
                Some(',') => {
                    self.bump();
                    continue;
                }
                _ => {}
            }
            let start = self.index;
            let item_path = |p: usize| match close {
                ']' => format!("{path}[{p}]"),
                _ => format!("{path}.{p}"),
            };
            if close == '}' {
                let key = self.value(format!("{path}{{{position}}}"), depth + 1);
                self.skip_blank();
                if self.peek() == Some(':') {
                    self.bump();
                    let key = key.unwrap_or_default();
                    self.value(format!("{path}[\"{key}\"]"), depth + 1);
                }
            } else {
                // `name: value` or a positional value.
                let save = (self.index, self.line, self.column);
                let here = self.here();
                let w = self.word();
                self.skip_blank();
                if !w.is_empty() && self.peek() == Some(':') {
                    self.bump();
                    let field = format!("{path}.{w}");
                    self.map.entry(format!("{field}:name")).or_insert(here);
                    self.value(field, depth + 1);
                } else {
                    (self.index, self.line, self.column) = save;
                    self.value(item_path(position), depth + 1);
                }
            }
            position += 1;
            if self.index == start {
                self.bump();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_point_at_values() {
        let text = "Scene(\n  film: (width: 3),\n  objects: [\n    Sphere(radius: -1.0, material: \"x\"),\n    // c\n    Sphere(radius: 2.0),\n  ],\n  materials: { \"red\": (kd: (1, 0, 0)) },\n)";
        let map = SourceMap::new(text);
        let at = |p: &str| map.locate(p).map(|l| (l.line, l.column));
        assert_eq!(at(".film.width"), Some((2, 17)));
        assert_eq!(at(".objects[0].radius"), Some((4, 20)));
        assert_eq!(at(".objects[1]"), Some((6, 5)));
        assert_eq!(at(".objects[1].radius"), Some((6, 20)));
        assert_eq!(at(".materials[\"red\"].kd"), Some((8, 28)));
        // Unknown paths fall back to the nearest enclosing value.
        assert_eq!(at(".objects[1].material"), Some((6, 5)));
    }
}
