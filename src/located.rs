//! Positions in a text and errors at them: the line (and column) of a byte offset; an
//! error at a line of a text, what the parsers of sources, locks and records return
//! before the caller knows which file (and so which finding) it belongs to; and the same
//! error once it does.

use std::path::PathBuf;

/// 1-based line of byte `offset` in `bytes` (clamped to their end). The bytes need not be
/// UTF-8 (the line where a file stops being UTF-8 is one of these).
pub fn line_of(bytes: &[u8], offset: usize) -> usize {
    bytes[..offset.min(bytes.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

/// 1-based line and column (in characters) of byte `offset` in `text` (clamped to the
/// text, and down to a character boundary). To locate many offsets of one text, use a
/// [`Locator`].
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    Locator::new(text).locate(offset)
}

/// Turns byte offsets of one source into 1-based lines and columns (in characters). Asked
/// in increasing order, it reads the source once in all; an offset before the last one
/// asked starts again from the top.
#[derive(Debug, Clone)]
pub struct Locator<'a> {
    source: &'a str,
    /// The byte offset reached, and its line and column.
    at: usize,
    line: usize,
    column: usize,
}

impl<'a> Locator<'a> {
    /// A locator at the start of `source`.
    pub fn new(source: &'a str) -> Locator<'a> {
        Locator { source, at: 0, line: 1, column: 1 }
    }

    /// The line and column of byte `offset` (clamped to the source, and down to a
    /// character boundary).
    pub fn locate(&mut self, offset: usize) -> (usize, usize) {
        let mut offset = offset.min(self.source.len());
        while !self.source.is_char_boundary(offset) {
            offset -= 1;
        }
        if offset < self.at {
            *self = Locator::new(self.source);
        }
        for &b in &self.source.as_bytes()[self.at..offset] {
            if b == b'\n' {
                self.line += 1;
                self.column = 1;
            } else if b & 0xC0 != 0x80 {
                // Not a UTF-8 continuation byte: a new character.
                self.column += 1;
            }
        }
        self.at = offset;
        (self.line, self.column)
    }

    /// The line of byte `offset`.
    pub fn line(&mut self, offset: usize) -> usize {
        self.locate(offset).0
    }
}

/// What is wrong at a 1-based line of a text.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct LineError {
    /// 1-based line.
    pub line: usize,
    /// What is wrong there.
    pub message: String,
}

impl LineError {
    /// An error at `line`.
    pub fn at(line: usize, message: impl Into<String>) -> LineError {
        LineError { line, message: message.into() }
    }

    /// The error, in the file at `path`.
    pub fn in_file(self, path: impl Into<PathBuf>) -> FileError {
        FileError { path: path.into(), line: self.line, message: self.message }
    }
}

/// What is wrong at a 1-based line of a file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}:{line}: {message}", path.display())]
pub struct FileError {
    /// The file, relative to the repository root.
    pub path: PathBuf,
    /// 1-based line.
    pub line: usize,
    /// What is wrong there.
    pub message: String,
}

/// A serde error's message without the " at line L column C" serde_yaml and serde_json
/// append (the location is reported on its own).
pub fn without_location(message: &str) -> &str {
    message.split(" at line ").next().unwrap_or(message)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_locator_agrees_with_counting_from_the_top() {
        let src = "ab\n\u{e9}t\u{e9}\n\nxyz";
        let mut locator = Locator::new(src);
        for offset in (0..=src.len()).chain([3, 0, 9, 100]) {
            let offset = offset.min(src.len());
            if !src.is_char_boundary(offset) {
                continue;
            }
            let before = &src[..offset];
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            assert_eq!(locator.locate(offset), (line, column), "offset {offset}");
        }
    }

    #[test]
    fn lines_and_columns_of_offsets() {
        let text = "ab\n\u{e9}t\n";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 5), (2, 2));
        // Inside `é`: down to its first byte.
        assert_eq!(line_column(text, 4), (2, 1));
        assert_eq!(line_column(text, 100), (3, 1));
        assert_eq!(line_of(b"a\n\xfe\n", 2), 2);
        assert_eq!(line_of(b"a\n", 100), 2);
    }
}
