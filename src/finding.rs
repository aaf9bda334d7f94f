//! What the gate reports: a [`Finding`] is a stable code, a `file:line`, and a message
//! that ends with the command that fixes it.
//!
//! To add a kind of finding: add a variant (with a doc line) to [`FindingKind`], give it
//! a code in [`FindingKind::code`] and a message in [`FindingKind::message`], produce it
//! where the problem is detected, and add a test under `tests/testsuite/`.

use std::fmt;
use std::path::PathBuf;

use crate::chapter::PathError;
use crate::fingerprint::Fingerprint;
use crate::prose::ProseErrorKind;
use crate::region::RegionErrorKind;

/// One problem the gate found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Finding {
    /// The file the problem is in, relative to the repository root.
    pub path: PathBuf,
    /// 1-based line in that file.
    pub line: usize,
    /// 1-based column, when known.
    pub column: Option<usize>,
    /// What the problem is.
    pub kind: FindingKind,
}

/// The kinds of problem. Each has a stable code ([`FindingKind::code`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FindingKind {
    /// Region markers are malformed, a Rust region is not a syntactic unit, or a file that
    /// regions are read from is not UTF-8.
    Region(RegionErrorKind),
    /// `meta.yaml` is malformed, lacks a required key, has a bad value, or repeats the id
    /// of another chapter.
    MetaInvalid {
        /// What is wrong.
        message: String,
    },
    /// The artifact named in `meta.yaml` does not exist.
    ArtifactMissing {
        /// The chapter id.
        chapter: String,
        /// Why the path does not resolve.
        error: PathError,
    },
    /// The chapter has no `prose/chapter.md`.
    ProseMissing {
        /// The chapter id.
        chapter: String,
    },
    /// The prose is not UTF-8, or its template expressions do not render.
    Prose(ProseErrorKind),
    /// An include directive names a file that does not exist.
    IncludeUnknownFile {
        /// The chapter id.
        chapter: String,
        /// Why the path does not resolve.
        error: PathError,
    },
    /// An include directive names a region the file does not have.
    IncludeUnknownRegion {
        /// The chapter id.
        chapter: String,
        /// The file as written in the directive.
        file: String,
        /// The region as written (empty when the directive has no `#REGION`).
        region: String,
        /// The regions the file does have.
        known: Vec<String>,
    },
    /// A path written in the chapter (include, artifact, or the chapter directory itself)
    /// leads outside the repository.
    PathEscape {
        /// The chapter id, or the chapter directory when the id is unknown.
        chapter: String,
        /// How it escapes.
        error: PathError,
    },
    /// The chapter has no `chapter.lock`.
    LockMissing {
        /// The chapter id.
        chapter: String,
    },
    /// `chapter.lock` cannot be read as a lock.
    LockInvalid {
        /// The chapter id.
        chapter: String,
        /// What is wrong.
        message: String,
    },
    /// A region's fingerprint differs from the one in `chapter.lock`.
    RegionChanged {
        /// The chapter id.
        chapter: String,
        /// The file, relative to the chapter directory.
        file: String,
        /// The region.
        region: String,
        /// The fingerprint in the lock.
        locked: Fingerprint,
        /// The fingerprint now.
        current: Fingerprint,
    },
    /// A region exists but `chapter.lock` does not list it.
    RegionUnlocked {
        /// The chapter id.
        chapter: String,
        /// The file, relative to the chapter directory.
        file: String,
        /// The region.
        region: String,
        /// Its fingerprint now.
        current: Fingerprint,
    },
    /// `chapter.lock` lists a region that no longer exists.
    RegionLost {
        /// The chapter id.
        chapter: String,
        /// The file, relative to the chapter directory.
        file: String,
        /// The region.
        region: String,
    },
}

impl FindingKind {
    /// The stable, kebab-case code of this kind of finding.
    pub fn code(&self) -> &'static str {
        match self {
            FindingKind::Region(kind) => kind.code(),
            FindingKind::MetaInvalid { .. } | FindingKind::ArtifactMissing { .. } => "meta-invalid",
            FindingKind::ProseMissing { .. } => "prose-missing",
            FindingKind::Prose(kind) => kind.code(),
            FindingKind::IncludeUnknownFile { .. } => "include-unknown-file",
            FindingKind::IncludeUnknownRegion { .. } => "include-unknown-region",
            FindingKind::PathEscape { .. } => "include-path-escape",
            FindingKind::LockMissing { .. } => "lock-missing",
            FindingKind::LockInvalid { .. } => "lock-invalid",
            FindingKind::RegionChanged { .. } => "region-changed",
            FindingKind::RegionUnlocked { .. } => "region-unlocked",
            FindingKind::RegionLost { .. } => "region-lost",
        }
    }

    /// What is wrong and what to do, ending with the fix command.
    pub fn message(&self) -> String {
        let render = |chapter: &str| {
            format!("run `cargo xtask render-chapter {chapter}` and commit chapter.lock")
        };
        match self {
            FindingKind::Region(kind) => kind.to_string(),
            FindingKind::MetaInvalid { message } => {
                format!("{message}; fix meta.yaml, then run `cargo xtask check`")
            }
            FindingKind::ArtifactMissing { chapter, error } => format!(
                "the artifact of chapter `{chapter}`: {error}, then run `cargo xtask check`"
            ),
            FindingKind::ProseMissing { chapter } => format!(
                "chapter `{chapter}` has no prose/chapter.md; write it, then {}",
                render(chapter)
            ),
            FindingKind::Prose(kind) => kind.to_string(),
            FindingKind::IncludeUnknownFile { chapter, error } => format!(
                "include directive in chapter `{chapter}`: {error}, then run `cargo xtask check`"
            ),
            FindingKind::IncludeUnknownRegion { chapter, file, region, known } => {
                let known = if known.is_empty() {
                    "it has no regions".to_string()
                } else {
                    format!("its regions: {}", known.join(", "))
                };
                if region.is_empty() {
                    format!(
                        "include directive in chapter `{chapter}` names `{file}` but no region \
                         ({known}); write it as `[include-by-region: {file}#REGION]`, then run \
                         `cargo xtask check`"
                    )
                } else {
                    format!(
                        "include directive in chapter `{chapter}`: `{file}` has no region \
                         `{region}` ({known}); fix the directive or add the region, then run \
                         `cargo xtask check`"
                    )
                }
            }
            FindingKind::PathEscape { chapter, error } => {
                format!("in chapter `{chapter}`: {error}, then run `cargo xtask check`")
            }
            FindingKind::LockMissing { chapter } => {
                format!("chapter `{chapter}` has no chapter.lock; {}", render(chapter))
            }
            FindingKind::LockInvalid { chapter, message } => {
                format!("chapter.lock of `{chapter}` is invalid: {message}; {}", render(chapter))
            }
            FindingKind::RegionChanged { chapter, file, region, locked, current } => format!(
                "region `{region}` of `{file}` differs from chapter.lock (locked {}, now {}); \
                 re-read the prose around its panel, then {}",
                locked.short(),
                current.short(),
                render(chapter)
            ),
            FindingKind::RegionUnlocked { chapter, file, region, current } => format!(
                "region `{region}` of `{file}` ({}) is not in chapter.lock; {}",
                current.short(),
                render(chapter)
            ),
            FindingKind::RegionLost { chapter, file, region } => format!(
                "chapter.lock lists region `{region}` of `{file}`, which the chapter no longer \
                 has; fix any prose that showed it, then {}",
                render(chapter)
            ),
        }
    }
}

impl Finding {
    /// A finding at `path:line`.
    pub fn new(path: impl Into<PathBuf>, line: usize, kind: FindingKind) -> Finding {
        Finding { path: path.into(), line, column: None, kind }
    }

    /// The stable code.
    pub fn code(&self) -> &'static str {
        self.kind.code()
    }

    /// The message, ending with the fix.
    pub fn message(&self) -> String {
        self.kind.message()
    }

    /// `path:line` or `path:line:column`.
    pub fn location(&self) -> String {
        match self.column {
            Some(c) => format!("{}:{}:{c}", self.path.display(), self.line),
            None => format!("{}:{}", self.path.display(), self.line),
        }
    }
}

impl fmt::Display for Finding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: error[{}]: {}", self.location(), self.code(), self.message())
    }
}
