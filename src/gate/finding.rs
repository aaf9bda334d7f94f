//! What the gate reports: a [`Finding`] is a stable code, a `file:line`, and a message
//! that ends with the command that fixes it.
//!
//! To add a kind of finding: add a variant (with a doc line) to [`FindingKind`], give it
//! a code in [`FindingKind::code`] and a message in [`FindingKind::message`], produce it
//! where the problem is detected, and add a test under `tests/testsuite/`. Every finding
//! is an error unless [`FindingKind::severity`] says it is a warning (printed, but the gate
//! passes and rendering goes on). The course's rules have their kinds in
//! [`crate::gate::rules::RuleKind`].

use std::fmt;
use std::path::PathBuf;

use crate::prose::document::ProseErrorKind;
use crate::tree::chapter::PathError;
use crate::tree::fingerprint::Fingerprint;
use crate::tree::region::RegionErrorKind;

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
    /// A line of the prose is almost an include directive, and would be printed as it
    /// stands instead of becoming a code panel.
    IncludeNearMiss {
        /// The chapter id.
        chapter: String,
        /// The line as written.
        written: String,
        /// The directive to write.
        write: String,
        /// Why it is not a directive.
        why: &'static str,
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
    /// Measured records were measured on other code (or another configuration) than the
    /// chapter has now.
    StaleMeasurement {
        /// The chapter id.
        chapter: String,
        /// The stale records, relative to the chapter directory.
        records: Vec<String>,
        /// What changed: files, regions, dependency versions, configuration.
        changes: Vec<String>,
    },
    /// A file the chapter keeps next to its records (`keep:` in meta.yaml) is missing or
    /// differs from the sha256 its record holds.
    KeptFileChanged {
        /// The chapter id.
        chapter: String,
        /// The kept file, relative to the chapter directory.
        file: String,
        /// The record that holds its sha256, relative to the chapter directory.
        record: String,
        /// What happened to it.
        what: &'static str,
    },
    /// The chapter's committed WebAssembly demo was built from other code than the tree
    /// has, or its build files are missing or were edited after the build.
    StaleDemo {
        /// The chapter id.
        chapter: String,
        /// What differs: changed, new or gone sources, or the build files themselves.
        changes: Vec<String>,
    },
    /// A measured record differs from the one the page was rendered from, or the lock
    /// and the records disagree on which records exist.
    RecordChanged {
        /// The chapter id.
        chapter: String,
        /// The record, relative to the chapter directory.
        record: String,
        /// What differs.
        detail: String,
    },
    /// A measured record cannot be read as one.
    RecordInvalid {
        /// The chapter id.
        chapter: String,
        /// The record, relative to the chapter directory.
        record: String,
        /// What is wrong.
        message: String,
    },
    /// The code fingerprint of a measured chapter cannot be computed.
    CodeUnreadable {
        /// The chapter id.
        chapter: String,
        /// What is wrong.
        message: String,
    },
    /// The prose binds to a seed or field that no record has.
    MissingMeasurement {
        /// The chapter id.
        chapter: String,
        /// The expression.
        expression: String,
        /// Why it has no value.
        reason: String,
    },
    /// A number typed in the prose equals a measured value.
    HandTypedNumber {
        /// The chapter id.
        chapter: String,
        /// The number as typed.
        typed: String,
        /// Bindings that give it.
        bindings: Vec<String>,
        /// How many more bindings give it.
        more: usize,
    },
    /// A measured chapter's panel shows a file the measurement did not read, and the
    /// directive does not say `unmeasured`.
    PanelNotMeasured {
        /// The chapter id.
        chapter: String,
        /// The file as written.
        file: String,
        /// The region.
        region: String,
    },
    /// A number typed by hand on a measured chapter's page that nothing binds and the
    /// chapter does not declare.
    UnboundNumber {
        /// The chapter id.
        chapter: String,
        /// The number as typed.
        typed: String,
        /// Where on the page it is (the prose, a section, a meta.yaml key).
        place: String,
    },
    /// A checked claim is false for the current records.
    FalseClaim {
        /// The chapter id.
        chapter: String,
        /// The claim's text.
        text: String,
    },
    /// A template expression misuses the data: a claim whose `holds=` does not depend on
    /// measured data, or a `set` that rebinds a name the tool provides.
    BindingMisuse {
        /// The chapter id.
        chapter: String,
        /// What is wrong, ending with what to write instead.
        message: String,
    },
    /// Inline code names the chapter's code, and does not resolve.
    UnresolvedCodeRef {
        /// The chapter id.
        chapter: String,
        /// The inline code.
        code: String,
        /// Why it does not resolve.
        reason: String,
    },
    /// The wall-clock ledger breaks a rule, is stale, lacks the chapter, or the prose
    /// shows a wall-clock figure that does not come from it.
    Wallclock {
        /// The chapter id (empty for a problem with the file as a whole).
        chapter: String,
        /// What is wrong, ending with the fix.
        message: String,
    },
    /// A course rule of `chapter/course.yaml` is broken (see [`crate::gate::rules`]).
    Rule(crate::gate::rules::RuleKind),
    /// The course as a site is broken: its outline, a link, an asset or a formula (see
    /// [`crate::page::site`]).
    Site(crate::page::site::SiteKind),
}

impl FindingKind {
    /// Whether the finding fails the gate or only warns.
    pub fn severity(&self) -> Severity {
        match self {
            FindingKind::Rule(kind) => kind.severity(),
            _ => Severity::Error,
        }
    }

    /// The stable, kebab-case code of this kind of finding.
    pub fn code(&self) -> &'static str {
        match self {
            FindingKind::Region(kind) => kind.code(),
            FindingKind::MetaInvalid { .. } | FindingKind::ArtifactMissing { .. } => "meta-invalid",
            FindingKind::ProseMissing { .. } => "prose-missing",
            FindingKind::Prose(kind) => kind.code(),
            FindingKind::IncludeUnknownFile { .. } => "include-unknown-file",
            FindingKind::IncludeUnknownRegion { .. } => "include-unknown-region",
            FindingKind::IncludeNearMiss { .. } => "include-near-miss",
            FindingKind::PathEscape { .. } => "include-path-escape",
            FindingKind::LockMissing { .. } => "lock-missing",
            FindingKind::LockInvalid { .. } => "lock-invalid",
            FindingKind::RegionChanged { .. } => "region-changed",
            FindingKind::RegionUnlocked { .. } => "region-unlocked",
            FindingKind::RegionLost { .. } => "region-lost",
            FindingKind::StaleMeasurement { .. } => "stale-measurement",
            FindingKind::StaleDemo { .. } => "stale-demo",
            FindingKind::KeptFileChanged { .. } => "kept-file-changed",
            FindingKind::RecordChanged { .. } => "record-changed",
            FindingKind::RecordInvalid { .. } => "record-invalid",
            FindingKind::CodeUnreadable { .. } => "code-unreadable",
            FindingKind::MissingMeasurement { .. } => "missing-measurement",
            FindingKind::HandTypedNumber { .. } => "hand-typed-number",
            FindingKind::UnboundNumber { .. } => "unbound-number",
            FindingKind::PanelNotMeasured { .. } => "panel-not-measured",
            FindingKind::FalseClaim { .. } => "false-claim",
            FindingKind::BindingMisuse { .. } => "binding-misuse",
            FindingKind::UnresolvedCodeRef { .. } => "unresolved-code-ref",
            FindingKind::Wallclock { .. } => "wallclock",
            FindingKind::Rule(kind) => kind.code(),
            FindingKind::Site(kind) => kind.code(),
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
            FindingKind::IncludeNearMiss { chapter, written, write, why } => format!(
                "`{written}` in chapter `{chapter}` is almost an include directive, but {why}; \
                 write `{write}` alone in a fenced block (a line of three backticks above and \
                 below it), then run `cargo xtask check`"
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
            FindingKind::StaleMeasurement { chapter, records, changes } => format!(
                "{} {} measured on other code than the chapter has now: {}; rerun the loop with \
                 `cargo xtask measure {chapter}`, then run `cargo xtask render-chapter {chapter}` \
                 and commit measured/, chapter/wallclock.csv and chapter.lock",
                records.join(", "),
                if records.len() == 1 { "was" } else { "were" },
                first_of(changes, 12)
            ),
            FindingKind::KeptFileChanged { chapter, file, record, what } => format!(
                "{file} {what} {record}; files a run keeps are \
                 written only by `cargo xtask measure {chapter}`: rerun it and commit measured/, \
                 or restore the file with git"
            ),
            FindingKind::StaleDemo { chapter, changes } => format!(
                "the committed demo build does not match the tree: {}; rebuild it with \
                 `cargo xtask build-demo {chapter}` and commit the chapter's demo/",
                first_of(changes, 12)
            ),
            FindingKind::RecordChanged { chapter, record, detail } => format!(
                "{record} {detail}; re-read the prose's numbers against it, then {}",
                render(chapter)
            ),
            FindingKind::RecordInvalid { chapter, record, message } => format!(
                "{record} is not a usable measured record: {message}; records are written only \
                 by the tool: run `cargo xtask measure {chapter}`"
            ),
            FindingKind::CodeUnreadable { chapter, message } => format!(
                "the code fingerprint of chapter `{chapter}` cannot be computed: {message}; fix \
                 it, then run `cargo xtask check`"
            ),
            FindingKind::MissingMeasurement { chapter, expression, reason } => format!(
                "`{{{{ {expression} }}}}` binds to a measurement that does not exist: {reason}; \
                 bind to a recorded seed and field, or measure it with `cargo xtask measure \
                 {chapter} --seeds ...`"
            ),
            FindingKind::HandTypedNumber { chapter, typed, bindings, more } => {
                let more = match more {
                    0 => String::new(),
                    n => format!(" (or {n} more)"),
                };
                format!(
                    "`{typed}` is typed by hand but is a measured value; write {}{more} instead, \
                     so it follows the records, then run `cargo xtask render-chapter {chapter}`",
                    bindings.join(" or ")
                )
            }
            FindingKind::PanelNotMeasured { chapter, file, region } => format!(
                "the panel shows `{file}#{region}`, and the measurement did not read `{file}`, so \
                 the panel could show other code than the code that made the numbers; show a \
                 region of a measured file, or write `[include-by-region: {file}#{region} \
                 unmeasured]`, which says so on the page, then run `cargo xtask render-chapter \
                 {chapter}`"
            ),
            FindingKind::UnboundNumber { chapter, typed, place } => format!(
                "`{typed}` ({place}) is a number typed by hand on a measured chapter's page, and no \
                 record gives it; print a measured value with a binding, or declare a number you \
                 mean as written with `{{{{ \"{typed}\" | lit }}}}` or under `literals:` in meta.yaml, \
                 then run `cargo xtask render-chapter {chapter}`"
            ),
            FindingKind::FalseClaim { chapter, text } => format!(
                "the claim \"{text}\" is false for the current measured records; rewrite the \
                 sentence and its `holds=` to what the data shows, then run \
                 `cargo xtask render-chapter {chapter}`"
            ),
            FindingKind::BindingMisuse { chapter, message } => {
                format!("{message}, then run `cargo xtask render-chapter {chapter}`")
            }
            FindingKind::UnresolvedCodeRef { chapter, code, reason } => format!(
                "`{code}` {reason}; fix the reference (or take it out of backticks if it is not \
                 code), then run `cargo xtask render-chapter {chapter}`"
            ),
            FindingKind::Wallclock { message, .. } => message.clone(),
            FindingKind::Rule(kind) => kind.message(),
            FindingKind::Site(kind) => kind.message(),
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

    /// Whether it fails the gate or only warns.
    pub fn severity(&self) -> Severity {
        self.kind.severity()
    }

    /// Whether it fails the gate (and stops rendering).
    pub fn is_error(&self) -> bool {
        self.severity() == Severity::Error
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
        let severity = self.severity().as_str();
        write!(f, "{}: {severity}[{}]: {}", self.location(), self.code(), self.message())
    }
}

/// The first `n` of `items`, joined, and how many more there are.
fn first_of(items: &[String], n: usize) -> String {
    let mut text = items.iter().take(n).cloned().collect::<Vec<_>>().join("; ");
    if items.len() > n {
        text.push_str(&format!("; and {} more", items.len() - n));
    }
    text
}
