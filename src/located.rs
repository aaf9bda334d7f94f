//! An error at a line of a text: what the parsers of sources, locks and records return,
//! before the caller knows which file (and so which finding) it belongs to; and the same
//! error once it does.

use std::path::PathBuf;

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
