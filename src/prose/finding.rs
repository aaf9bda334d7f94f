//! What reading and binding the prose finds wrong: the document, its include directives,
//! its bindings and claims, the numbers it types and the code it names.

use std::any::Any;

use crate::diagnostics::{render_fix, Kind};
use crate::prose::document::ProseErrorKind;
use crate::tree::chapter::PathError;

/// The kinds of problem in the prose.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ProseKind {
    /// The prose is not UTF-8, or its template expressions do not render.
    Prose(ProseErrorKind),
    /// The chapter has no `prose/chapter.md`.
    ProseMissing,
    /// The prose has a `# ` heading: a second h1 beside the page's title.
    HeadingH1 {
        /// The heading's text.
        text: String,
        /// The page's title (meta.yaml's `title`).
        title: String,
    },
    /// An include directive names a file that does not exist.
    IncludeUnknownFile {
        /// Why the path does not resolve.
        error: PathError,
    },
    /// A line of the prose is almost an include directive, and would be printed as it
    /// stands instead of becoming a code panel.
    IncludeNearMiss {
        /// The line as written.
        written: String,
        /// The directive to write.
        write: String,
        /// Why it is not a directive.
        why: &'static str,
    },
    /// An include directive names a region the file does not have.
    IncludeUnknownRegion {
        /// The file as written in the directive.
        file: String,
        /// The region as written; None when the directive names none.
        region: Option<String>,
        /// The regions the file does have.
        known: Vec<String>,
    },
    /// The prose binds to a seed or field that no record has.
    MissingMeasurement {
        /// The expression.
        expression: String,
        /// Why it has no value.
        reason: String,
    },
    /// A number typed in the prose equals a measured value.
    HandTypedNumber {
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
        /// The file as written.
        file: String,
        /// The region.
        region: String,
    },
    /// A number typed by hand on a measured chapter's page that nothing binds and the
    /// chapter does not declare.
    UnboundNumber {
        /// The number as typed.
        typed: String,
        /// Where on the page it is (the prose, a section, a meta.yaml key).
        place: String,
    },
    /// A checked claim is false for the current records.
    FalseClaim {
        /// The claim's text.
        text: String,
    },
    /// A template expression misuses the data: a claim whose `holds=` does not depend on
    /// measured data, or a `set` that rebinds a name the tool provides.
    BindingMisuse {
        /// What is wrong, ending with what to write instead.
        message: String,
    },
    /// A number declared under `literals:` in meta.yaml that the page never shows.
    UnusedLiteral {
        /// The literal as declared.
        literal: String,
    },
    /// Inline code names the chapter's code, and does not resolve.
    UnresolvedCodeRef {
        /// The inline code.
        code: String,
        /// Why it does not resolve.
        reason: String,
    },
}

impl Kind for ProseKind {
    fn code(&self) -> &'static str {
        match self {
            ProseKind::ProseMissing => "prose-missing",
            ProseKind::HeadingH1 { .. } => "heading-h1",
            ProseKind::Prose(kind) => kind.code(),
            ProseKind::IncludeUnknownFile { .. } => "include-unknown-file",
            ProseKind::IncludeUnknownRegion { .. } => "include-unknown-region",
            ProseKind::IncludeNearMiss { .. } => "include-near-miss",
            ProseKind::MissingMeasurement { .. } => "missing-measurement",
            ProseKind::HandTypedNumber { .. } => "hand-typed-number",
            ProseKind::UnboundNumber { .. } => "unbound-number",
            ProseKind::PanelNotMeasured { .. } => "panel-not-measured",
            ProseKind::FalseClaim { .. } => "false-claim",
            ProseKind::BindingMisuse { .. } => "binding-misuse",
            ProseKind::UnresolvedCodeRef { .. } => "unresolved-code-ref",
            ProseKind::UnusedLiteral { .. } => "unused-literal",
        }
    }

    fn message(&self, chapter: &str) -> String {
        match self {
            ProseKind::ProseMissing => format!(
                "chapter `{chapter}` has no prose/chapter.md; write it, then {}",
                render_fix(chapter)
            ),
            ProseKind::HeadingH1 { text, title } => {
                // `# 0.3: The title` repeats it too.
                let fix = if text.to_lowercase().contains(&title.trim().to_lowercase()) {
                    "it repeats the title: delete the line".to_string()
                } else {
                    format!("delete the line if it is the title (set `title:` in meta.yaml), or make it a section: `## {text}`")
                };
                format!(
                    "`# {text}` is a second h1: the page's one h1 is meta.yaml's title, \"{title}\"; {fix}, then run `cargo xtask check`"
                )
            }
            ProseKind::Prose(kind) => kind.to_string(),
            ProseKind::IncludeUnknownFile { error } => format!(
                "include directive in chapter `{chapter}`: {error}, then run `cargo xtask check`"
            ),
            ProseKind::IncludeNearMiss { written, write, why } => format!(
                "`{written}` in chapter `{chapter}` is almost an include directive, but {why}; \
                 write `{write}` alone in a fenced block (a line of three backticks above and \
                 below it), then run `cargo xtask check`"
            ),
            ProseKind::IncludeUnknownRegion { file, region, known } => {
                let known = if known.is_empty() {
                    "it has no regions".to_string()
                } else {
                    format!("its regions: {}", known.join(", "))
                };
                match region {
                    None => format!(
                        "include directive in chapter `{chapter}` names `{file}` but no region \
                         ({known}); write it as `[include-by-region: {file}#REGION]`, then run \
                         `cargo xtask check`"
                    ),
                    Some(region) => format!(
                        "include directive in chapter `{chapter}`: `{file}` has no region \
                         `{region}` ({known}); fix the directive or add the region, then run \
                         `cargo xtask check`"
                    ),
                }
            }
            ProseKind::MissingMeasurement { expression, reason } => format!(
                "`{{{{ {expression} }}}}` binds to a measurement that does not exist: {reason}; \
                 bind to a recorded seed and field, or measure it with `cargo xtask measure \
                 {chapter} --seeds ...`"
            ),
            ProseKind::HandTypedNumber { typed, bindings, more } => {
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
            ProseKind::PanelNotMeasured { file, region } => format!(
                "the panel shows `{file}#{region}`, and the measurement did not read `{file}`, so \
                 the panel could show other code than the code that made the numbers; show a \
                 region of a measured file, or write `[include-by-region: {file}#{region} \
                 unmeasured]`, which says so on the page, then run `cargo xtask render-chapter \
                 {chapter}`"
            ),
            ProseKind::UnboundNumber { typed, place } => format!(
                "`{typed}` ({place}) is a number typed by hand on a measured chapter's page, and no \
                 record gives it; print a measured value with a binding, or declare a number you \
                 mean as written with `{{{{ \"{typed}\" | lit }}}}` or under `literals:` in meta.yaml, \
                 then run `cargo xtask render-chapter {chapter}`"
            ),
            ProseKind::FalseClaim { text } => format!(
                "the claim \"{text}\" is false for the current measured records; rewrite the \
                 sentence and its `holds=` to what the data shows, then run \
                 `cargo xtask render-chapter {chapter}`"
            ),
            ProseKind::BindingMisuse { message } => {
                format!("{message}, then run `cargo xtask render-chapter {chapter}`")
            }
            ProseKind::UnusedLiteral { literal } => format!(
                "`{literal}` is declared under `literals:` in chapter `{chapter}`'s meta.yaml, and \
                 the page never shows it; take it out of `literals:` (a declared number that is \
                 not on the page can later pass a hand-typed one unseen)"
            ),
            ProseKind::UnresolvedCodeRef { code, reason } => format!(
                "`{code}` {reason}; fix the reference, or, if it is not the chapter's code, \
                 write it as `<code>{code}</code>` (code font, not a reference), then run \
                 `cargo xtask render-chapter {chapter}`"
            ),
        }
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}
