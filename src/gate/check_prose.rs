//! The gate's checks of a chapter's page side, run as its [`Snapshot`] is read: the prose
//! through tera with the data bindings (claims, missing data, misused bindings), the
//! sections its templates render, the numbers typed by hand on every text that reaches the
//! page, the prose's code references, and the panels' provenance.

use std::path::PathBuf;

use crate::gate::finding::{Finding, FindingKind};
use crate::gate::snapshot::Snapshot;
use crate::measurement::code::{self, slash};
use crate::prose::bindings::{self, Data, Problem};
use crate::prose::coderef;
use crate::prose::document::{self as prose, DirectiveKind, Prose, ProseErrorKind};
use crate::prose::numbers::{self, Found};
use crate::prose::shortcodes::{self, Loaded, Templates};

impl Snapshot {
    /// The prose's bindings, claims, typed numbers and code references.
    pub(super) fn check_prose(
        &mut self,
        prose: &Prose,
        data: &Data,
        tera: &mut tera::Tera,
        index: Option<&coderef::Index>,
    ) {
        let path = prose.path.clone();
        let (expanded, problems) = bindings::expand(prose, data, tera);
        for located in problems {
            let mut finding = Finding::new(&path, located.line, self.problem_kind(located.problem));
            finding.column = located.column;
            self.findings.push(finding);
        }
        self.expanded = expanded.as_deref().map(prose::unmark);
        self.marked = expanded;
        self.check_numbers_and_code(prose, index);
    }

    /// The finding for a problem of the prose's (or a section's) expressions.
    pub(super) fn problem_kind(&self, problem: Problem) -> FindingKind {
        let id = self.id().to_string();
        match problem {
                Problem::Missing { expression, reason } => {
                    FindingKind::MissingMeasurement { chapter: id.clone(), expression, reason }
                }
                Problem::FalseClaim { text } => FindingKind::FalseClaim { chapter: id.clone(), text },
                Problem::Pending { expression } => FindingKind::Wallclock {
                    chapter: id.clone(),
                    message: format!(
                        "`{{{{ {expression} }}}}` shows the wall-clock of a PENDING ledger row, which has no number yet; measure that tier with `cargo xtask measure {id} --tier TIER`, or bind a MEASURED row"
                    ),
                },
                Problem::Misuse { message } => FindingKind::BindingMisuse { chapter: id.clone(), message },
                Problem::Template { message } => FindingKind::Prose(ProseErrorKind::Template { message }),
        }
    }

    /// Render each section the expanded prose places, with the prose's context; a
    /// section's problems are findings at its template.
    pub(super) fn render_sections(
        &mut self,
        prose: &Prose,
        data: &Data,
        templates: &Templates,
        tera: &tera::Tera,
    ) {
        let Some(expanded) = &self.expanded else { return };
        for name in shortcodes::sections_in(expanded) {
            match tera.render(&name, &data.context) {
                Ok(html) => {
                    self.sections.insert(name.clone(), prose::unmark(&html));
                    self.marked_sections.insert(name, html);
                }
                Err(e) => {
                    let message = prose::error_chain(&e);
                    let path =
                        templates.files.get(&name).map_or(prose.path.clone(), |f| f.0.clone());
                    let line = template_line(&message);
                    let problem =
                        bindings::classify(&e, "", data).unwrap_or(Problem::Template { message });
                    let kind = self.problem_kind(problem);
                    self.push(path, line, kind);
                }
            }
        }
    }

    /// The code references of the prose.
    pub(super) fn check_numbers_and_code(&mut self, prose: &Prose, index: Option<&coderef::Index>) {
        let id = self.id().to_string();
        let path = prose.path.clone();
        if let Some(index) = index {
            for u in coderef::check(prose, &self.chapter, index) {
                let mut finding = Finding::new(
                    &path,
                    u.line,
                    FindingKind::UnresolvedCodeRef {
                        chapter: id.clone(),
                        code: u.code,
                        reason: u.reason,
                    },
                );
                finding.column = Some(u.column);
                self.findings.push(finding);
            }
        }
    }

    /// panel-not-measured: in a measured chapter, a panel shows code the measurement read,
    /// unless its directive says `unmeasured`.
    pub(super) fn check_panels(&mut self, prose: &Prose) {
        let Some(inputs) = &self.inputs else { return };
        let mut found = Vec::new();
        for directive in &prose.directives {
            let DirectiveKind::IncludeByRegion { file, region, unmeasured } = &directive.kind;
            let Ok(resolved) = self.chapter.resolve(file) else { continue };
            let key = slash(&resolved.repo_path);
            let read = inputs.files.get(&key).is_some_and(|h| h != code::UNREAD);
            if !read && !unmeasured {
                found.push(Finding::new(
                    &prose.path,
                    directive.line,
                    FindingKind::PanelNotMeasured {
                        chapter: self.id().to_string(),
                        file: file.clone(),
                        region: region.clone(),
                    },
                ));
            }
        }
        self.findings.extend(found);
    }

    /// Numbers typed by hand on a measured chapter's page: in the prose, in what its
    /// sections render, and in meta.yaml's strings (see [`numbers`]).
    pub(super) fn check_typed_numbers(
        &mut self,
        prose: &Prose,
        data: &Data,
        templates: &Templates,
        loaded: &Loaded,
    ) {
        if !self.measurable {
            return;
        }
        let id = self.id().to_string();
        let literals = self.chapter.meta.literals.clone();
        let mut found: Vec<(PathBuf, usize, Option<usize>, Found, String)> = Vec::new();
        let source_lines: Vec<&str> = prose.source.lines().collect();
        if let Some(marked) = &self.marked {
            let mut depth = 0;
            for (text, line) in numbers::markdown_texts(marked) {
                let masked = numbers::mask(&text, &mut depth);
                for t in numbers::scan(&masked) {
                    if let Some(f) = numbers::judge(&t, &data.quantities, &literals) {
                        // The expanded text can have fewer lines than the source (`-%}`
                        // trims newlines): the source line is the first from there on that
                        // shows the number as typed.
                        let (line, column) = source_lines
                            .iter()
                            .enumerate()
                            .skip(line.saturating_sub(1))
                            .find_map(|(i, l)| l.find(&t.text).map(|c| (i + 1, Some(c + 1))))
                            .unwrap_or((line, None));
                        found.push((
                            prose.path.clone(),
                            line,
                            column,
                            f,
                            "in the prose".to_string(),
                        ));
                    }
                }
            }
        }
        for (name, html) in &self.marked_sections {
            let (path, text) = templates
                .files
                .get(name)
                .cloned()
                .unwrap_or_else(|| (prose.path.clone(), String::new()));
            let mut depth = 0;
            for piece in numbers::html_texts(html) {
                let masked = numbers::mask(&piece, &mut depth);
                for t in numbers::scan(&masked) {
                    if let Some(f) = numbers::judge(&t, &data.quantities, &literals) {
                        let line =
                            text.lines().position(|l| l.contains(&t.text)).map_or(1, |i| i + 1);
                        let place = if line == 1 && !text.contains(&t.text) {
                            format!("shown by section `{name}` from a file or text it prints")
                        } else {
                            format!("in section `{name}`")
                        };
                        found.push((path.clone(), line, None, f, place));
                    }
                }
            }
        }
        let meta = &self.chapter.meta;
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
        let meta_text = &self.chapter.meta_text;
        for (key, text) in strings {
            for t in numbers::scan(&text) {
                // meta.yaml cannot hold a binding: a number there is declared or not.
                if let Some(f) = numbers::judge(&t, &[], &literals) {
                    let line = line_showing(meta_text, &t.text)
                        .unwrap_or_else(|| self.chapter.meta_line(key));
                    found.push((
                        self.chapter.meta_path(),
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
                    if let Some(f) = numbers::judge(&t, &[], &literals) {
                        let line = line_showing(&text, &t.text).unwrap_or(1);
                        let place = format!("in the data file `{written}`, which a section loads");
                        found.push((self.chapter.dir.join(&written), line, None, f, place));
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
                    let line = text[..open].matches('\n').count() + 1;
                    let kind = FindingKind::BindingMisuse {
                        chapter: id.clone(),
                        message: format!("section `{name}`: {message}"),
                    };
                    self.findings.push(Finding::new(path, line, kind));
                }
                at = close + 2;
            }
        }
        for (path, line, column, f, place) in found {
            let kind = match f {
                Found::Measured { typed, bindings, more } => {
                    FindingKind::HandTypedNumber { chapter: id.clone(), typed, bindings, more }
                }
                Found::Duration { typed } => FindingKind::Wallclock {
                    chapter: id.clone(),
                    message: format!(
                        "`{typed}` ({place}) is a wall-clock figure typed by hand; take it from the ledger with `{{{{ wallclock[0].wallclock_min | minutes }}}}` (the longest seed's run, per tier), then run `cargo xtask render-chapter {id}`"
                    ),
                },
                Found::Unbound { typed } => FindingKind::UnboundNumber { chapter: id.clone(), typed, place },
            };
            let mut finding = Finding::new(&path, line, kind);
            finding.column = column;
            self.findings.push(finding);
        }
    }
}

/// The line tera names in a template error (`--> 3:5`), or 1.
fn template_line(message: &str) -> usize {
    message
        .find("--> ")
        .and_then(|at| {
            let digits: String =
                message[at + 4..].chars().take_while(|c| c.is_ascii_digit()).collect();
            digits.parse().ok()
        })
        .unwrap_or(1)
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
