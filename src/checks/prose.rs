//! The gate's checks of a chapter's page side, on its [`Snapshot`]: the numbers typed by
//! hand on every text that reaches the page, the prose's code references, and the
//! panels' provenance. (What the prose's expressions bind, and what its sections render,
//! is found as the snapshot is read.)

use std::collections::BTreeSet;
use std::path::PathBuf;

use crate::diagnostics::Finding;
use crate::measurement::code;
use crate::measurement::finding::MeasurementKind;
use crate::model::snapshot::Snapshot;
use crate::paths::slash;
use crate::prose::bindings::{self, Data};
use crate::prose::coderef;
use crate::prose::document::{DirectiveKind, Prose};
use crate::prose::finding::ProseKind;
use crate::prose::numbers::{self, Found};
use crate::prose::shortcodes::{Loaded, Templates};

/// The page side of `snap`'s chapter: its code references, its panels' provenance and
/// the numbers typed by hand on its page. Nothing to check when the prose or its
/// templates could not be read (that is reported already).
pub fn check(snap: &Snapshot) -> Vec<Finding> {
    let (Some(prose), Some(data), Some(templates), Some(loaded)) =
        (&snap.prose, &snap.data, &snap.templates, &snap.loaded)
    else {
        return Vec::new();
    };
    let mut findings = code_references(snap, prose);
    findings.extend(typed_numbers(snap, prose, data, templates, loaded));
    findings.extend(panels(snap, prose));
    findings
}

/// The code the prose names in inline code, against the artifact's symbols.
fn code_references(snap: &Snapshot, prose: &Prose) -> Vec<Finding> {
    let Some(index) = &snap.index else { return Vec::new() };
    let mut findings = Vec::new();
    for u in coderef::check(prose, &snap.chapter, index) {
        let kind = ProseKind::UnresolvedCodeRef { code: u.code, reason: u.reason };
        let finding = Finding::in_chapter(snap.id(), &prose.path, u.line, kind);
        findings.push(finding.at_column(Some(u.column)));
    }
    findings
}

/// panel-not-measured: in a measured chapter, a panel shows code the measurement read,
/// unless its directive says `unmeasured`.
fn panels(snap: &Snapshot, prose: &Prose) -> Vec<Finding> {
    let Some(inputs) = &snap.inputs else { return Vec::new() };
    let mut found = Vec::new();
    for directive in &prose.directives {
        let DirectiveKind::IncludeByRegion { file, region, unmeasured } = &directive.kind;
        let Ok(resolved) = snap.chapter.resolve(file) else { continue };
        let key = slash(&resolved.repo_path);
        // What the code is now, or what a record's run was observed to read.
        let recorded = snap.all_records().filter_map(|r| r.record.as_ref().ok());
        let read = inputs.files.get(&key).is_some_and(|h| h != code::UNREAD)
            || recorded
                .into_iter()
                .any(|r| r.provenance.code.files.get(&key).is_some_and(|h| h != code::UNREAD));
        if !read && !unmeasured {
            let region = region.clone().unwrap_or_default();
            let kind = ProseKind::PanelNotMeasured { file: file.clone(), region };
            found.push(Finding::in_chapter(snap.id(), &prose.path, directive.line, kind));
        }
    }
    found
}

/// Numbers typed by hand on a measured chapter's page: in the prose, in what its
/// sections render, and in meta.yaml's strings (see [`numbers`]).
fn typed_numbers(
    snap: &Snapshot,
    prose: &Prose,
    data: &Data,
    templates: &Templates,
    loaded: &Loaded,
) -> Vec<Finding> {
    let mut findings = Vec::new();
    if !snap.measurable {
        return findings;
    }
    let id = snap.id().to_string();
    let declared = &snap.chapter.meta.literals;
    // The literals meta.yaml declares, and those the prose and its templates print with
    // `lit`.
    let mut literals = declared.clone();
    literals.extend(numbers::lit_prints(&prose.source));
    for (_, text) in templates.files.values() {
        literals.extend(numbers::lit_prints(text));
    }
    let mut used: BTreeSet<String> = BTreeSet::new();
    let measured = numbers::Quantities::new(&data.quantities);
    let unmeasured = numbers::Quantities::new(&[]);
    let mut judge = |t: &numbers::Typed, quantities: &numbers::Quantities| {
        if numbers::is_declared(t, declared) {
            used.insert(t.text.trim().to_string());
        }
        numbers::judge_in(t, quantities, &literals)
    };
    let mut found: Vec<(PathBuf, usize, Option<usize>, Found, String)> = Vec::new();
    let mut source = SourceIndex::new(&prose.source);
    if let Some(marked) = &snap.marked {
        // The numbers of the prints that did not move with the records are read as typed.
        let (marked, mut printed) = snap
            .taint
            .as_ref()
            .map_or_else(|| (marked.clone(), Vec::new()), |t| t.prose_text(marked));
        let mut depth = 0;
        for shown in numbers::markdown_texts(&marked) {
            let (text, line) = (&shown.text, shown.line);
            let masked = numbers::mask(text, &mut depth);
            for t in numbers::scan(&masked) {
                // The numbers a print wrote come in order: the next few are the candidates.
                let from_print =
                    printed.iter().take(16).position(|(token, _)| t.text.contains(token.as_str()));
                let from_print =
                    from_print.map(|at| printed.drain(..=at).next_back().map_or(line, |p| p.1));
                if let Some(f) = judge(&t, &measured) {
                    // The expanded text can have fewer lines than the source (`-%}`
                    // trims newlines): the source line is the first from there on that
                    // shows the number as typed. A number a print wrote is at the print.
                    let (line, column) = match from_print {
                        Some(line) => (line, None),
                        None => source
                            .find(&t.text, line)
                            .map_or((line, None), |(line, column)| (line, Some(column))),
                    };
                    let place = if shown.in_code_block {
                        "in a code block typed into the prose; if the block only illustrates, \
                         say so on its fence: ```text example"
                    } else {
                        "in the prose"
                    };
                    found.push((prose.path.clone(), line, column, f, place.to_string()));
                }
            }
        }
    }
    // Inline code that is prose, not code: its numbers are typed by hand too.
    for (text, line, column) in coderef::prose_spans(prose) {
        for t in numbers::scan(&text) {
            if let Some(f) = judge(&t, &measured) {
                let column = text.find(&t.text).map(|c| column + 1 + c);
                let place = "in inline code that is prose".to_string();
                found.push((prose.path.clone(), line, column, f, place));
            }
        }
    }
    for (name, html) in &snap.marked_sections {
        let (path, text) = templates
            .files
            .get(name)
            .cloned()
            .unwrap_or_else(|| (prose.path.clone(), String::new()));
        let (html, mut printed) = snap
            .taint
            .as_ref()
            .map_or_else(|| (html.clone(), Vec::new()), |t| t.section_text(name, html));
        let mut depth = 0;
        for piece in numbers::html_texts(&html) {
            let masked = numbers::mask(&piece, &mut depth);
            for t in numbers::scan(&masked) {
                // The numbers a print wrote come in order: the next few are the candidates.
                let from_print =
                    printed.iter().take(16).position(|(token, _)| t.text.contains(token.as_str()));
                let from_print =
                    from_print.and_then(|at| printed.drain(..=at).next_back().map(|p| p.1));
                if let Some(f) = judge(&t, &measured) {
                    let line = from_print.unwrap_or_else(|| {
                        text.lines().position(|l| l.contains(&t.text)).map_or(1, |i| i + 1)
                    });
                    let place = if from_print.is_some() {
                        format!("printed by section `{name}` from no data: it stays the same when the records change")
                    } else if line == 1 && !text.contains(&t.text) {
                        format!("shown by section `{name}` from a file or text it prints")
                    } else {
                        format!("in section `{name}`")
                    };
                    found.push((path.clone(), line, None, f, place));
                }
            }
        }
    }
    // What the SVG images the page shows draw.
    for (path, svg) in &snap.images {
        for piece in numbers::html_texts(svg) {
            for t in numbers::scan(&piece) {
                if let Some(f) = judge(&t, &measured) {
                    let line = line_showing(svg, &t.text).unwrap_or(1);
                    let place = format!("drawn by the image `{}` the page shows", slash(path));
                    found.push((path.clone(), line, None, f, place));
                }
            }
        }
    }
    let meta = &snap.chapter.meta;
    let mut strings: Vec<(&str, String)> = vec![("title", meta.title.clone())];
    strings.extend(meta.subtitle.iter().map(|s| ("subtitle", s.clone())));
    strings.extend(meta.course.iter().map(|s| ("course", s.clone())));
    strings.extend(meta.phase.iter().map(|s| ("phase", s.clone())));
    strings.extend(meta.objectives.iter().map(|s| ("objectives", s.clone())));
    for (key, value) in &meta.extra {
        let mut texts = Vec::new();
        yaml_texts(value, &mut texts);
        strings.extend(texts.into_iter().map(|t| ("extra", format!("{key}: {t}"))));
    }
    let meta_text = &snap.chapter.meta_text;
    for (key, text) in strings {
        for t in numbers::scan(&text) {
            // meta.yaml cannot hold a binding: a number there is declared or not.
            if let Some(f) = judge(&t, &unmeasured) {
                let line =
                    line_showing(meta_text, &t.text).unwrap_or_else(|| snap.chapter.meta_line(key));
                found.push((
                    snap.chapter.meta_path(),
                    line,
                    None,
                    f,
                    format!("in meta.yaml `{key}`"),
                ));
            }
        }
    }
    // The data files the templates loaded: every value in them is typed by hand, and
    // a template prints it as it stands.
    for (written, text, value) in loaded.files() {
        let mut values = Vec::new();
        json_texts(&value, &mut values);
        for value in values {
            for t in numbers::scan(&value) {
                if let Some(f) = judge(&t, &unmeasured) {
                    let line = line_showing(&text, &t.text).unwrap_or(1);
                    let place = format!("in the data file `{written}`, which a section loads");
                    found.push((snap.chapter.dir.join(&written), line, None, f, place));
                }
            }
        }
    }
    // A section's prints computed from a literal.
    for (name, (path, text)) in &templates.files {
        let mut at = 0;
        while let Some(open) = text[at..].find("{{").map(|o| o + at) {
            let Some(close) = text[open..].find("}}").map(|c| c + open) else { break };
            let inner = text[open + 2..close].trim_matches('-').trim();
            if let Some(message) = bindings::literal_print(inner, bindings::names_anything) {
                let line = crate::located::line_of(text.as_bytes(), open);
                let kind =
                    ProseKind::BindingMisuse { message: format!("section `{name}`: {message}") };
                findings.push(Finding::in_chapter(&id, path, line, kind));
            }
            at = close + 2;
        }
    }
    // Only a page that rendered whole was read whole.
    let read_whole = snap.marked.is_some() && snap.marked_sections.len() == snap.sections.len();
    for literal in declared.iter().filter(|_| read_whole) {
        if !used.contains(literal.trim()) {
            let line = line_showing(&snap.chapter.meta_text, "literals:").unwrap_or(1);
            let kind = ProseKind::UnusedLiteral { literal: literal.clone() };
            findings.push(Finding::in_chapter(&id, snap.chapter.meta_path(), line, kind));
        }
    }
    if let Some(taint) = &snap.taint {
        for (path, line, message) in &taint.misuses {
            let kind = ProseKind::BindingMisuse { message: message.clone() };
            findings.push(Finding::in_chapter(&id, path, *line, kind));
        }
    }
    for (path, line, column, f, place) in found {
        let finding = match f {
            Found::Measured { typed, bindings, more } => {
                let kind = ProseKind::HandTypedNumber { typed, bindings, more };
                Finding::in_chapter(&id, &path, line, kind)
            }
            Found::Duration { typed } => {
                let kind = MeasurementKind::Wallclock {
                    message: format!(
                        "`{typed}` ({place}) is a wall-clock figure typed by hand; take it from the ledger with `{{{{ wallclock[0].wallclock_min | minutes }}}}` (the longest seed's run, per tier), then run `cargo xtask render-chapter {id}`"
                    ),
                };
                Finding::in_chapter(&id, &path, line, kind)
            }
            Found::Unbound { typed } => {
                let kind = ProseKind::UnboundNumber { typed, place };
                Finding::in_chapter(&id, &path, line, kind)
            }
        };
        findings.push(finding.at_column(column));
    }
    findings
}

/// Where a text shows in the prose's source, from a line on: each distinct text is
/// searched for once (its offsets kept), and at most [`SourceIndex::SEARCHES`] distinct
/// texts are, so a page of many numbers is located in linear time.
struct SourceIndex<'a> {
    source: &'a str,
    /// The byte offset of each line's start.
    starts: Vec<usize>,
    /// Text → the offsets where it shows.
    seen: std::collections::HashMap<String, Vec<usize>>,
}

impl<'a> SourceIndex<'a> {
    const SEARCHES: usize = 256;

    fn new(source: &'a str) -> Self {
        let starts =
            std::iter::once(0).chain(source.match_indices('\n').map(|(i, _)| i + 1)).collect();
        SourceIndex { source, starts, seen: Default::default() }
    }

    /// The 1-based line and column (in characters) of the first place at or after line
    /// `from` that shows `text`.
    fn find(&mut self, text: &str, from: usize) -> Option<(usize, usize)> {
        if !self.seen.contains_key(text) {
            if self.seen.len() >= Self::SEARCHES {
                return None;
            }
            let offsets = self.source.match_indices(text).map(|(i, _)| i).collect();
            self.seen.insert(text.to_string(), offsets);
        }
        let offsets = &self.seen[text];
        let start = self.starts.get(from.saturating_sub(1)).copied().unwrap_or(0);
        let at = offsets[offsets.partition_point(|&o| o < start)..].first().copied()?;
        let line = self.starts.partition_point(|&s| s <= at);
        let line_start = self.starts[line - 1];
        let column = self.source[line_start..at].chars().count() + 1;
        Some((line, column))
    }
}

/// Every scalar of a YAML value as text (numbers as YAML writes them), in order.
fn yaml_texts(value: &serde_yaml::Value, out: &mut Vec<String>) {
    match value {
        serde_yaml::Value::String(s) => out.push(s.clone()),
        serde_yaml::Value::Number(n) => out.push(n.to_string()),
        serde_yaml::Value::Sequence(items) => items.iter().for_each(|v| yaml_texts(v, out)),
        serde_yaml::Value::Mapping(m) => m.values().for_each(|v| yaml_texts(v, out)),
        serde_yaml::Value::Tagged(t) => yaml_texts(&t.value, out),
        _ => {}
    }
}

/// The 1-based line of a YAML or JSON file's `text` that shows `typed` outside a `#`
/// comment line.
fn line_showing(text: &str, typed: &str) -> Option<usize> {
    let shows = |l: &str| !l.trim_start().starts_with('#') && l.contains(typed);
    text.lines().position(shows).map(|i| i + 1)
}

/// Every string and number of a JSON value as text, in order (object keys included: a
/// template can print them too).
fn json_texts(value: &serde_json::Value, out: &mut Vec<String>) {
    match value {
        serde_json::Value::String(s) => out.push(s.clone()),
        serde_json::Value::Number(n) => out.push(n.to_string()),
        serde_json::Value::Array(items) => items.iter().for_each(|v| json_texts(v, out)),
        serde_json::Value::Object(map) => {
            for (k, v) in map {
                out.push(k.clone());
                json_texts(v, out);
            }
        }
        serde_json::Value::Bool(_) | serde_json::Value::Null => {}
    }
}

/// What a measured chapter's page needs from the chapter for [`surroundings`].
#[derive(Debug, Clone)]
pub struct Measured {
    /// The chapter's id.
    pub id: String,
    /// Every number its records give.
    pub quantities: Vec<crate::prose::quantity::Quantity>,
    /// Its `literals:`.
    pub literals: Vec<String>,
    /// Its meta.yaml, which the page around it shows parts of.
    pub meta: crate::tree::chapter::Meta,
}

/// A file the text around a chapter's page can come from: a course template, the course
/// file, a chapter's meta.yaml.
#[derive(Debug, Clone)]
pub struct Source {
    /// The file, relative to the repository root.
    pub path: PathBuf,
    /// Its text.
    pub text: String,
    /// Whether it is a course template (text it types is on every page).
    pub template: bool,
}

/// The numbers on a measured chapter's page that reached it from outside the chapter:
/// `html` is the page around it (the course's templates, its title, the other chapters'
/// titles in the navigation; [`crate::page::render::surroundings`]). A measured value of the
/// chapter there is `hand-typed-number` wherever it was typed; any other number is
/// `unbound-number` when a course template types it (another chapter's title is that
/// chapter's own business). Each finding is at the first of `sources` that shows it.
pub fn surroundings(chapter: &Measured, html: &str, sources: &[Source]) -> Vec<Finding> {
    let quantities = numbers::Quantities::new(&chapter.quantities);
    let mut findings = Vec::new();
    for text in numbers::html_texts(html) {
        for t in numbers::scan(&text) {
            let Some(found) = numbers::judge_in(&t, &quantities, &chapter.literals) else {
                continue;
            };
            let located = sources.iter().find_map(|s| {
                let at = s.text.find(&t.text)?;
                Some((s, crate::located::line_of(s.text.as_bytes(), at)))
            });
            let kind = match found {
                Found::Measured { typed, bindings, more } => {
                    ProseKind::HandTypedNumber { typed, bindings, more }
                }
                Found::Unbound { typed } | Found::Duration { typed } => {
                    let Some((source, _)) = located.filter(|(s, _)| s.template) else { continue };
                    let place = format!(
                        "typed in the course template `{}`, on the page of every chapter",
                        slash(&source.path)
                    );
                    ProseKind::UnboundNumber { typed, place }
                }
            };
            let (path, line) = located.map_or_else(
                || (sources.first().map(|s| s.path.clone()).unwrap_or_default(), 1),
                |(s, line)| (s.path.clone(), line),
            );
            findings.push(Finding::in_chapter(&chapter.id, path, line, kind));
        }
    }
    findings
}
