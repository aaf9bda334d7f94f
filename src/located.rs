//! An error at a line of a text: what the parsers of sources, locks and records return,
//! before the caller knows which file (and so which finding) it belongs to.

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
}
