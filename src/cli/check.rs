//! The drift gate: walk every chapter and report what no longer matches.
//!
//! For each chapter: its `meta.yaml`, the region markers (and Rust syntax) of its artifact
//! and of every file its prose includes from, the include directives, the tera pass, and
//! the fingerprints against `chapter.lock`. The gate never highlights code or writes
//! anything.
//!
//! Entry point: [`run`]; print the [`Report`] with [`Report::write`].

use std::io::{self, Write};
use std::path::Path;

use crate::checks::prose::{Measured, Source};
use crate::diagnostics::Finding;
use crate::measurement::finding::MeasurementKind;
use crate::measurement::ledger::{self, Ledger};
use crate::model::lock::{self, Mode};
use crate::model::snapshot::{self, Shared};
use crate::page::site::{self, Outline};
use crate::tree::chapter::{Chapter, ReadError};
use crate::tree::finding::TreeKind;

/// What the gate found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Report {
    /// The ids of the chapters checked (or their directories, when `meta.yaml` is
    /// unreadable), in discovery order.
    pub chapters: Vec<String>,
    /// Every finding, sorted by file, line and code.
    pub findings: Vec<Finding>,
}

/// Why the gate could not run at all (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    /// The chapters could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A lock could not be read.
    #[error(transparent)]
    Lock(#[from] lock::LockError),
}

/// The gate's output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// `file:line: error[code]: message` (`warning[code]` for a warning), then a summary
    /// line.
    Human,
    /// GitHub workflow annotations: `::error file=...,line=...,title=code::message`
    /// (`::warning ...` for a warning).
    Github,
    /// One JSON object:
    /// `{"chapters": [...], "findings": [{severity, code, file, line, column, message}]}`.
    Json,
}

/// One chapter through the gate: what reading it finds, what the checks find, its lock,
/// its demo and its kept files; and its outline, for the course's site checks.
fn check_chapter(chapter: Chapter, shared: &Shared) -> Result<Checked, CheckError> {
    let snap = snapshot::take_in(chapter, shared)?;
    let mut findings = crate::checks::chapter(&snap, shared)?;
    findings.extend(lock::sync(&snap, Mode::Check)?);
    findings.extend(crate::measurement::demo::check(&snap.chapter));
    findings.extend(crate::measurement::kept::check(&snap.chapter, &snap.records));
    let outline = site::outline(&snap, crate::page::render::RESERVED_IDS);
    let measured = snap.data.as_ref().filter(|_| snap.measurable).map(|data| Measured {
        id: snap.id().to_string(),
        quantities: data.quantities.clone(),
        literals: snap.chapter.meta.literals.clone(),
        meta: snap.chapter.meta.clone(),
    });
    let meta = Source {
        path: snap.chapter.meta_path(),
        text: snap.chapter.meta_text.clone(),
        template: false,
    };
    Ok(Checked { id: snap.id().to_string(), findings, outline, measured, meta })
}

/// What the gate keeps of a chapter once its own checks ran: for the course's checks.
struct Checked {
    id: String,
    findings: Vec<Finding>,
    outline: Outline,
    measured: Option<Measured>,
    meta: Source,
}

/// The numbers that reach each measured chapter's page from outside it (see
/// [`crate::checks::prose::surroundings`]): each page rendered around an empty chapter;
/// `metas` are every chapter's meta.yaml, where a title in the navigation is typed.
fn surroundings(
    root: &Path,
    shared: &Shared,
    site: &site::Site,
    measured: &[Measured],
    metas: Vec<Source>,
) -> Vec<Finding> {
    if measured.is_empty() {
        return Vec::new();
    }
    // A course template that does not load is the site render's to report.
    let Ok((templates, overrides)) = crate::page::render::load_templates(root) else {
        return Vec::new();
    };
    let mut sources: Vec<Source> =
        overrides.into_iter().map(|(path, text)| Source { path, text, template: true }).collect();
    if let Some((_, text)) = &shared.course {
        let path = std::path::PathBuf::from(crate::tree::course::COURSE_FILE);
        sources.push(Source { path, text: text.clone(), template: false });
    }
    sources.extend(metas);
    let mut findings = Vec::new();
    for chapter in measured {
        let nav = site.nav(&chapter.id);
        let Ok(html) = crate::page::render::surroundings(&templates, &chapter.meta, &nav) else {
            continue;
        };
        findings.extend(crate::checks::prose::surroundings(chapter, &html, &sources));
    }
    findings
}

/// Run the gate over every chapter under `root`.
pub fn run(root: &Path) -> Result<Report, CheckError> {
    let mut report = Report::default();
    let mut outlines = Vec::new();
    let mut chapters = Vec::new();
    for loaded in crate::tree::load::load_all(root)? {
        match loaded {
            Ok(ch) => chapters.push(ch),
            Err(findings) => {
                let dir = findings
                    .first()
                    .and_then(|f| f.path.parent())
                    .map(|p| p.display().to_string())
                    .unwrap_or_default();
                report.chapters.push(dir);
                report.findings.extend(findings);
            }
        }
    }
    // The course file and the ledger are read once; the chapters on every core.
    let root = root.canonicalize().map_err(|_| ReadError::Root { path: root.into() })?;
    let shared = snapshot::shared(&root)?;
    let checked = crate::cores::map_in_order(chapters, |chapter| check_chapter(chapter, &shared));
    let (mut measured, mut metas) = (Vec::new(), Vec::new());
    for checked in checked {
        let checked = checked?;
        report.chapters.push(checked.id);
        report.findings.extend(checked.findings);
        outlines.push(checked.outline);
        measured.extend(checked.measured);
        metas.push(checked.meta);
    }
    let broken = report.findings.iter().any(|f| {
        matches!(
            f.kind_of::<TreeKind>(),
            Some(TreeKind::MetaInvalid { .. } | TreeKind::ArtifactMissing { .. })
        )
    });
    report.findings.extend(ledger_rows_of_no_chapter(&shared.ledger, &report.chapters, broken));
    // The course as a site: its order, the links between its pages, assets and formulas.
    let site = site::survey(shared.course.as_ref(), &outlines);
    report.findings.extend(surroundings(&root, &shared, &site, &measured, metas));
    report.findings.extend(site.findings);
    // Every chapter reports a broken course file; report it here when there is none.
    if report.chapters.is_empty() {
        if let Err(finding) = &shared.rules {
            report.findings.push(finding.clone());
        }
    }
    crate::diagnostics::sort(&mut report.findings);
    report.findings.dedup();
    Ok(report)
}

/// The ledger's rows that belong to no chapter of the tree (the chapters report their
/// own rows): a broken row, or a row for an id no chapter has.
/// `broken`: a chapter's meta.yaml could not be read, so its id is not known.
fn ledger_rows_of_no_chapter(ledger: &Ledger, known: &[String], broken: bool) -> Vec<Finding> {
    let unknown = |c: &str| !known.iter().any(|k| k == c);
    let finding = |line: usize, message: String| {
        Finding::new(ledger::LEDGER_FILE, line, MeasurementKind::Wallclock { message })
    };
    let mut out = Vec::new();
    for p in &ledger.problems {
        match &p.chapter {
            Some(c) if unknown(c) => out.push(finding(p.line, p.message.clone())),
            // The header is reported by every measured chapter; report it here when none is.
            None if known.is_empty() => out.push(finding(p.line, p.message.clone())),
            _ => {}
        }
    }
    for row in ledger.rows.iter().filter(|r| unknown(&r.chapter)) {
        let message = if broken {
            format!(
                "no chapter has id `{}`, and a chapter's meta.yaml cannot be read (reported above): fix that meta.yaml first, then run `cargo xtask check`",
                row.chapter
            )
        } else {
            format!(
                "no chapter has id `{}`; fix the id or remove the row, then run `cargo xtask check`",
                row.chapter
            )
        };
        out.push(finding(row.line, message));
    }
    out
}

impl Report {
    /// Whether nothing but warnings was found (the gate passes).
    pub fn is_clean(&self) -> bool {
        self.errors() == 0
    }

    /// How many findings fail the gate.
    pub fn errors(&self) -> usize {
        self.findings.iter().filter(|f| f.is_error()).count()
    }

    /// Print the report in `format`.
    pub fn write(&self, format: Format, out: &mut dyn Write) -> io::Result<()> {
        match format {
            Format::Human => {
                for f in &self.findings {
                    writeln!(out, "{f}")?;
                }
                writeln!(out, "{}", self.summary())
            }
            Format::Github => {
                for f in &self.findings {
                    let mut props = format!(
                        "file={},line={}",
                        escape_property(&f.path.display().to_string()),
                        f.line
                    );
                    if let Some(col) = f.column {
                        props.push_str(&format!(",col={col}"));
                    }
                    props.push_str(&format!(",title={}", escape_property(f.code())));
                    let command = f.severity().as_str();
                    writeln!(out, "::{command} {props}::{}", escape_data(&f.message()))?;
                }
                writeln!(out, "{}", self.summary())
            }
            Format::Json => {
                let findings: Vec<serde_json::Value> = self
                    .findings
                    .iter()
                    .map(|f| {
                        serde_json::json!({
                            "severity": f.severity().as_str(),
                            "code": f.code(),
                            "file": f.path.display().to_string(),
                            "line": f.line,
                            "column": f.column,
                            "message": f.message(),
                        })
                    })
                    .collect();
                let value = serde_json::json!({ "chapters": self.chapters, "findings": findings });
                writeln!(out, "{value}")
            }
        }
    }

    /// One line: how many chapters, findings and warnings.
    pub fn summary(&self) -> String {
        let n = self.chapters.len();
        let chapters = if n == 1 { "1 chapter".to_string() } else { format!("{n} chapters") };
        let warnings = match self.findings.len() - self.errors() {
            0 => String::new(),
            w => format!(" and {w} warning(s)"),
        };
        let summary = match self.errors() {
            0 if warnings.is_empty() => format!("checked {chapters}: no drift"),
            0 => format!("checked {chapters}: no drift{warnings} (warnings do not fail the gate)"),
            k => format!(
                "checked {chapters}: {k} finding(s){warnings}; fix them, then run `cargo xtask check` again"
            ),
        };
        crate::diagnostics::spoken(&summary).into_owned()
    }
}

/// Escape workflow-command data (the message).
fn escape_data(s: &str) -> String {
    s.replace('%', "%25").replace('\r', "%0D").replace('\n', "%0A")
}

/// Escape a workflow-command property value.
fn escape_property(s: &str) -> String {
    escape_data(s).replace(':', "%3A").replace(',', "%2C")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn workflow_escaping() {
        assert_eq!(escape_data("50%\nnext"), "50%25%0Anext");
        assert_eq!(escape_property("a:b,c"), "a%3Ab%2Cc");
    }

    #[test]
    fn missing_root_is_an_error_and_an_empty_tree_is_clean() {
        assert!(matches!(
            run(Path::new("/nonexistent/chapterkit-root")),
            Err(CheckError::Read(ReadError::Root { .. }))
        ));
        let tmp = tempfile::tempdir().unwrap();
        let report = run(tmp.path()).unwrap();
        assert!(report.is_clean());
        assert_eq!(report.summary(), "checked 0 chapters: no drift");
    }
}
