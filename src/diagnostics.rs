//! What the tool reports, the ground floor every layer builds on: a [`Finding`] is a
//! stable code, a `file:line`, the chapter it is about and a message that ends with the
//! command that fixes it.
//!
//! Each layer names its own kinds of finding in an enum that implements [`Kind`]:
//! [`crate::tree::finding::TreeKind`] (chapters and course files),
//! [`crate::measurement::finding::MeasurementKind`] (records, code, ledger, demos),
//! [`crate::prose::finding::ProseKind`] (the prose and its bindings),
//! [`crate::model::lock::LockKind`] (the lock), [`crate::checks::rules::RuleKind`] (the
//! course's rules) and [`crate::page::site::SiteKind`] (the course as a site).
//!
//! To add a kind of finding: add a variant (with a doc line) to the enum of the layer that
//! detects it, give it a code and a message there, produce it where the problem is
//! detected, and add a test under `tests/testsuite/`. Every finding is an error unless its
//! kind's [`Kind::severity`] says it is a warning (printed, but the gate passes and
//! rendering goes on).

use std::any::Any;
use std::fmt;
use std::path::PathBuf;
use std::sync::Arc;

/// The program the tool runs as, which every message names in its fix commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Program {
    /// `cargo xtask ...`, a repository's alias (the messages' own words).
    Xtask,
    /// The installed `chapterkit ...`.
    Chapterkit,
}

static PROGRAM: std::sync::OnceLock<Program> = std::sync::OnceLock::new();

/// Say which program runs (once, first thing in `main`): messages then name its commands.
pub fn set_program(program: Program) {
    let _ = PROGRAM.set(program);
}

/// `text` (a message naming `cargo xtask` commands) in the words of the program that
/// runs: as it is for `cargo xtask`, with `chapterkit build` and `chapterkit CMD` for the
/// installed program.
pub fn spoken(text: &str) -> std::borrow::Cow<'_, str> {
    if PROGRAM.get() != Some(&Program::Chapterkit) || !text.contains("cargo xtask") {
        return std::borrow::Cow::Borrowed(text);
    }
    std::borrow::Cow::Owned(
        text.replace("cargo xtask render-chapter", "chapterkit build")
            .replace("cargo xtask", "chapterkit"),
    )
}

/// How much a finding matters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// The gate fails and rendering refuses the chapter.
    Error,
    /// Printed, but neither the gate nor rendering fails on it.
    Warning,
}

impl Severity {
    /// `error` or `warning`, as the output formats spell it.
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
        }
    }
}

/// A layer's kinds of finding.
pub trait Kind: fmt::Debug + Send + Sync + 'static {
    /// The stable, kebab-case code of this kind of finding.
    fn code(&self) -> &'static str;
    /// What is wrong and what to do, ending with the fix command; `chapter` is the id of
    /// the chapter the finding is about (empty when it is about none).
    fn message(&self, chapter: &str) -> String;
    /// Whether the finding fails the gate or only warns.
    fn severity(&self) -> Severity {
        Severity::Error
    }
    /// The kind as [`Any`], so code that knows the layer can look inside.
    fn as_any(&self) -> &dyn Any;
}

/// One problem found in the tree.
#[derive(Debug, Clone)]
pub struct Finding {
    /// The file the problem is in, relative to the repository root.
    pub path: PathBuf,
    /// 1-based line in that file.
    pub line: usize,
    /// 1-based column, when known.
    pub column: Option<usize>,
    /// The chapter it is about (its id, or its directory when the id is not known), when
    /// it is about one.
    pub chapter: Option<String>,
    /// What the problem is.
    pub kind: Arc<dyn Kind>,
}

impl Finding {
    /// A finding at `path:line` about no chapter in particular.
    pub fn new(path: impl Into<PathBuf>, line: usize, kind: impl Kind) -> Finding {
        Finding { path: path.into(), line, column: None, chapter: None, kind: Arc::new(kind) }
    }

    /// A finding at `path:line` about `chapter`.
    pub fn in_chapter(
        chapter: &str,
        path: impl Into<PathBuf>,
        line: usize,
        kind: impl Kind,
    ) -> Finding {
        Finding { chapter: Some(chapter.to_string()), ..Finding::new(path, line, kind) }
    }

    /// The same finding at `column`.
    pub fn at_column(self, column: Option<usize>) -> Finding {
        Finding { column, ..self }
    }

    /// The stable code.
    pub fn code(&self) -> &'static str {
        self.kind.code()
    }

    /// The message, ending with the fix.
    pub fn message(&self) -> String {
        let message = self.kind.message(self.chapter.as_deref().unwrap_or(""));
        match spoken(&message) {
            std::borrow::Cow::Borrowed(_) => message,
            std::borrow::Cow::Owned(said) => said,
        }
    }

    /// Whether it fails the gate or only warns.
    pub fn severity(&self) -> Severity {
        self.kind.severity()
    }

    /// Whether it fails the gate (and stops rendering).
    pub fn is_error(&self) -> bool {
        self.severity() == Severity::Error
    }

    /// Its kind, when it is one of `K`'s.
    pub fn kind_of<K: Kind>(&self) -> Option<&K> {
        self.kind.as_any().downcast_ref::<K>()
    }

    /// `path:line` or `path:line:column`.
    pub fn location(&self) -> String {
        match self.column {
            Some(c) => format!("{}:{}:{c}", self.path.display(), self.line),
            None => format!("{}:{}", self.path.display(), self.line),
        }
    }
}

/// Two findings are the same when they say the same thing at the same place.
impl PartialEq for Finding {
    fn eq(&self, other: &Finding) -> bool {
        (&self.path, self.line, self.column, self.code(), self.message())
            == (&other.path, other.line, other.column, other.code(), other.message())
    }
}

impl Eq for Finding {}

impl fmt::Display for Finding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let severity = self.severity().as_str();
        write!(f, "{}: {severity}[{}]: {}", self.location(), self.code(), self.message())
    }
}

/// `findings` in the order the tool reports them: by file, line, code and message.
pub fn sort(findings: &mut [Finding]) {
    // Each message is made once, not once per comparison.
    findings.sort_by_cached_key(|f| (f.path.clone(), f.line, f.code(), f.message()));
}

/// The first `n` of `items`, joined with `; `, and how many more there are.
pub fn first_of(items: &[String], n: usize) -> String {
    let mut text = items.iter().take(n).cloned().collect::<Vec<_>>().join("; ");
    if items.len() > n {
        text.push_str(&format!("; and {} more", items.len() - n));
    }
    text
}

/// The fix that re-renders `chapter` and records what its page shows.
pub fn render_fix(chapter: &str) -> String {
    format!("run `cargo xtask render-chapter {chapter}` and commit chapter.lock")
}
