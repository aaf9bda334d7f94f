//! What reading the course's files finds wrong: a chapter's `meta.yaml`, its paths, the
//! region markers of its sources, and the course file.

use std::any::Any;

use crate::diagnostics::Kind;
use crate::tree::chapter::PathError;
use crate::tree::course::COURSE_FILE;
use crate::tree::region::RegionErrorKind;

/// The kinds of problem in the course's files.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TreeKind {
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
        /// Why the path does not resolve.
        error: PathError,
    },
    /// A path written in the chapter (include, artifact, or the chapter directory itself)
    /// leads outside the repository; the finding's chapter is the id, or the chapter
    /// directory when the id is unknown.
    PathEscape {
        /// How it escapes.
        error: PathError,
    },
    /// `chapter/course.yaml` is not a course file.
    CourseInvalid {
        /// What is wrong.
        message: String,
    },
}

impl Kind for TreeKind {
    fn code(&self) -> &'static str {
        match self {
            TreeKind::Region(kind) => kind.code(),
            TreeKind::MetaInvalid { .. } | TreeKind::ArtifactMissing { .. } => "meta-invalid",
            TreeKind::PathEscape { .. } => "include-path-escape",
            TreeKind::CourseInvalid { .. } => "course-invalid",
        }
    }

    fn message(&self, chapter: &str) -> String {
        match self {
            TreeKind::Region(kind) => kind.to_string(),
            TreeKind::MetaInvalid { message } => {
                format!("{message}; fix meta.yaml, then run `cargo xtask check`")
            }
            TreeKind::ArtifactMissing { error } => format!(
                "the artifact of chapter `{chapter}`: {error}, then run `cargo xtask check`"
            ),
            TreeKind::PathEscape { error } => {
                format!("in chapter `{chapter}`: {error}, then run `cargo xtask check`")
            }
            TreeKind::CourseInvalid { message } => {
                format!("{message}; fix {COURSE_FILE}, then run `cargo xtask check`")
            }
        }
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}
