//! A snapshot of what one chapter shows, read from the working tree: its artifact and
//! every file its prose includes from, split into regions, its measured records and the
//! code they were measured from, its ledger rows, and the prose before and after the
//! template pass, with the sections its templates render.
//!
//! Checking ([`crate::checks`]) and rendering ([`crate::page`]) both start from a
//! snapshot, so they see the same files read once. What reading finds wrong (a file that
//! does not parse, a directive that names nothing, an expression with no data) is kept as
//! [`Finding`]s; only I/O failures are errors.
//!
//! Entry points: [`shared`] (what every chapter reads alike), then [`take_in`] per
//! chapter.

use std::collections::{BTreeMap, BTreeSet};
use std::io;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::diagnostics::{Finding, Kind};
use crate::located::{FileError, LineError};
use crate::measurement::code::{self, Inputs};
use crate::measurement::finding::MeasurementKind;
use crate::measurement::ledger::{self, Ledger, Row};
use crate::measurement::measured::{self, RecordFile, MEASURED_DIR};
use crate::measurement::pyimports;
use crate::paths::slash;
use crate::prose::bindings::{self, Data, Problem};
use crate::prose::coderef;
use crate::prose::document::{self as prose, DirectiveKind, Prose, ProseErrorKind};
use crate::prose::finding::ProseKind;
use crate::prose::shortcodes::{self, Loaded, TemplateError, Templates};
use crate::prose::taint::{self, Taint};
use crate::tree::chapter::{Chapter, PathError, ReadError, Resolved};
use crate::tree::course::{self, Course, CourseError, Rules, COURSE_FILE};
use crate::tree::finding::TreeKind;
use crate::tree::python;
use crate::tree::region::{self, RegionErrorKind, Regions};

/// What `cargo xtask measure` is called as, for messages and the page.
pub const MEASURE_COMMAND: &str = "cargo xtask measure";

/// The most template expressions one chapter's prose may hold (a real chapter has a few
/// hundred).
pub const MAX_EXPRESSIONS: usize = 4_000;

/// One file the chapter shows, with its regions: read and parsed once for every check.
#[derive(Debug, Clone)]
pub struct SourceFile {
    /// Where the file is.
    pub resolved: Resolved,
    /// Its regions.
    pub regions: Regions,
    /// Its text.
    pub text: String,
    /// Its syntax tree, for a Python file.
    pub python: Option<tree_sitter::Tree>,
}

/// What one chapter shows, as read from the tree.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// The chapter.
    pub chapter: Chapter,
    /// The artifact's key (path relative to the chapter directory), when it resolved.
    pub artifact: Option<String>,
    /// The parsed prose, when it exists and is UTF-8.
    pub prose: Option<Prose>,
    /// The prose after the tera pass, when that succeeded.
    pub expanded: Option<String>,
    /// [`Snapshot::expanded`] with each print's output marked ([`prose::BOUND_OPEN`]).
    pub marked: Option<String>,
    /// [`Snapshot::sections`] with each print's output marked.
    pub marked_sections: BTreeMap<String, String>,
    /// The tree's git history, when it has one.
    pub git: Option<Git>,
    /// Every file whose regions were read, by key.
    pub files: BTreeMap<String, SourceFile>,
    /// Keys of files that exist but whose regions could not be read (already reported).
    pub broken: BTreeSet<String>,
    /// Whether the chapter is measured (its directory holds a `Cargo.toml`).
    pub measurable: bool,
    /// Its measured records, by seed.
    pub records: Vec<RecordFile>,
    /// The views of the usable records (see [`bindings::view`]), by seed.
    pub views: BTreeMap<u64, Value>,
    /// The records of each experiment meta.yaml declares, by name, by seed.
    pub experiments: BTreeMap<String, Vec<RecordFile>>,
    /// Their usable records' views, by name, by seed.
    pub experiment_views: BTreeMap<String, BTreeMap<u64, Value>>,
    /// What its code is now, when it is measured and that could be computed.
    pub inputs: Option<Inputs>,
    /// The symbols of the artifact and of the sources it builds, for the prose's code
    /// references (None when it is not Rust or Python, or does not parse).
    pub index: Option<coderef::Index>,
    /// Its rows of the wall-clock ledger.
    pub rows: Vec<Row>,
    /// The seed the page shows first: `default_seed` in meta.yaml, else the first record's
    /// (None without usable records).
    pub default_seed: Option<u64>,
    /// The data the prose and the sections are rendered with, when the templates loaded.
    pub data: Option<Data>,
    /// The chapter's templates, when they loaded.
    pub templates: Option<Templates>,
    /// The data files the templates loaded while rendering the sections.
    pub loaded: Option<Loaded>,
    /// The chapter's own templates' output for each section the prose places, by name.
    pub sections: BTreeMap<String, String>,
    /// Problems found while reading, in the order they were found.
    pub findings: Vec<Finding>,
    /// What rendering the page again from perturbed records found (a measured chapter's,
    /// when its prose rendered).
    pub taint: Option<Taint>,
    /// The SVG files of the chapter a measured page shows as images (`![..](x.svg)`,
    /// `<img src>` in the prose or a section), relative to the repository root, with
    /// their text: what they draw reaches the reader like prose.
    pub images: Vec<(PathBuf, String)>,
}

/// The largest SVG image the gate reads for the numbers it draws.
pub const MAX_IMAGE_BYTES: u64 = 1 << 20;

/// What every chapter of a course reads alike, read once for all of them: the course file
/// (`chapter/course.yaml`: its rules, title and parts) and the wall-clock ledger.
#[derive(Debug, Clone)]
pub struct Shared {
    /// The course file and its text, when there is one and it can be read.
    pub course: Option<(Course, String)>,
    /// The declared rules, or why the course file cannot be read.
    pub rules: Result<Rules, Finding>,
    /// The ledger.
    pub ledger: Ledger,
    /// The git history, asked once (it is a process per question).
    pub git: Option<Git>,
    /// What each chapter's artifact defines, by chapter id (see [`defined_by_chapter`]).
    pub defined: Vec<(String, BTreeSet<String>)>,
    /// The repository's files and directories, by every tail of their paths (see
    /// [`coderef::path_tails`]).
    pub paths: std::sync::Arc<BTreeSet<String>>,
}

/// Read what the chapters of the tree at `root` share.
pub fn shared(root: &Path) -> Result<Shared, ReadError> {
    let ledger = ledger::load(root)
        .map_err(|source| ReadError::Io { path: PathBuf::from(ledger::LEDGER_FILE), source })?;
    let (course, rules) = match course::load_text(root) {
        Ok(course) => {
            let rules = course.as_ref().map(|(c, _)| c.rules.clone()).unwrap_or_default();
            (course, Ok(rules))
        }
        // A course file that cannot be used declares no rules, and is reported.
        Err(CourseError::Invalid { line, column, message }) => {
            let finding = Finding::new(COURSE_FILE, line, TreeKind::CourseInvalid { message });
            (None, Err(finding.at_column(Some(column))))
        }
        Err(CourseError::Io { path, source }) => return Err(ReadError::Io { path, source }),
    };
    Ok(Shared {
        course,
        rules,
        ledger,
        git: Git::of(root),
        defined: defined_by_chapter(root),
        paths: std::sync::Arc::new(coderef::path_tails(
            repository_paths(root).iter().map(String::as_str),
        )),
    })
}

/// Every file and directory under `root`, relative to it with `/`, but for hidden ones,
/// `target/` and `node_modules/` (build output). What cannot be read is left out.
fn repository_paths(root: &Path) -> Vec<String> {
    let skip = |e: &walkdir::DirEntry| {
        let name = e.file_name().to_string_lossy();
        e.depth() > 0 && (name.starts_with('.') || name == "target" || name == "node_modules")
    };
    walkdir::WalkDir::new(root)
        .min_depth(1)
        .into_iter()
        .filter_entry(|e| !skip(e))
        .filter_map(Result::ok)
        .filter_map(|e| e.path().strip_prefix(root).ok().map(slash))
        .collect()
}

/// The names each chapter's artifact gives a reader (see
/// [`coderef::Index::course_names`]), by chapter id, for the prose of the others. A chapter, artifact or
/// source that cannot be read defines nothing here (it is reported by its own chapter).
fn defined_by_chapter(root: &Path) -> Vec<(String, BTreeSet<String>)> {
    let Ok(loaded) = crate::tree::load::load_all(root) else { return Vec::new() };
    let mut out = Vec::new();
    for chapter in loaded.into_iter().flatten() {
        let Ok(resolved) = chapter.resolve(&chapter.meta.artifact) else { continue };
        let Ok(text) = std::fs::read_to_string(&resolved.abs) else { continue };
        let artifact = slash(&resolved.repo_path);
        let index = if artifact.ends_with(".py") {
            let tree = python::parse(&text);
            Some(coderef::Index::build_python(&artifact, &text, &tree))
        } else if artifact.ends_with(".rs") {
            crate::nesting::on_parse_stack(|| {
                coderef::Index::build(&artifact, &text, &[], Vec::new()).ok()
            })
        } else {
            None
        };
        if let Some(index) = index {
            out.push((chapter.id().to_string(), index.course_names()));
        }
    }
    out
}

/// [`take_in`], reading the shared inputs for this one chapter.
pub fn take(chapter: Chapter) -> Result<Snapshot, ReadError> {
    let shared = shared(&chapter.root)?;
    take_in(chapter, &shared)
}

/// Read `chapter`'s artifact, records, prose and included files from the tree. It runs on
/// one parse thread ([`crate::nesting::on_parse_stack`]), which every parser inside
/// shares.
pub fn take_in(chapter: Chapter, shared: &Shared) -> Result<Snapshot, ReadError> {
    crate::nesting::on_parse_stack(|| read(chapter, shared))
}

fn read(chapter: Chapter, shared: &Shared) -> Result<Snapshot, ReadError> {
    let mut snap = Snapshot {
        chapter,
        artifact: None,
        prose: None,
        expanded: None,
        marked: None,
        marked_sections: BTreeMap::new(),
        git: shared.git.clone(),
        files: BTreeMap::new(),
        broken: BTreeSet::new(),
        measurable: false,
        records: Vec::new(),
        views: BTreeMap::new(),
        experiments: BTreeMap::new(),
        experiment_views: BTreeMap::new(),
        inputs: None,
        index: None,
        rows: Vec::new(),
        default_seed: None,
        data: None,
        templates: None,
        loaded: None,
        sections: BTreeMap::new(),
        findings: Vec::new(),
        taint: None,
        images: Vec::new(),
    };
    snap.read_artifact()?;
    snap.measurements(&shared.ledger)?;
    snap.index_the_rest(shared);
    let Some(prose) = snap.read_prose()? else { return Ok(snap) };
    snap.default_seed();
    snap.expand_through_templates(prose)?;
    Ok(snap)
}

impl Snapshot {
    /// The artifact `meta.yaml` names, and its regions.
    fn read_artifact(&mut self) -> Result<(), ReadError> {
        let artifact = self.chapter.meta.artifact.clone();
        match self.chapter.resolve(&artifact) {
            Ok(resolved) => {
                self.artifact = Some(resolved.key.clone());
                self.read_file(resolved)?;
            }
            Err(error) => {
                let line = self.chapter.meta_line("artifact");
                let kind = match error {
                    PathError::Missing { .. } => TreeKind::ArtifactMissing { error },
                    _ => TreeKind::PathEscape { error },
                };
                self.push(self.chapter.meta_path(), line, kind);
            }
        }
        Ok(())
    }

    /// The prose, its directives and every file they include from (None when there is no
    /// prose, or it does not parse: reported).
    fn read_prose(&mut self) -> Result<Option<Prose>, ReadError> {
        let prose_path = self.chapter.dir.join(prose::PROSE_FILE);
        let bytes = match std::fs::read(self.chapter.root.join(&prose_path)) {
            Ok(bytes) => bytes,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                self.push(&prose_path, 1, ProseKind::ProseMissing);
                return Ok(None);
            }
            Err(source) => return Err(ReadError::Io { path: prose_path, source }),
        };
        let prose = match prose::parse(&prose_path, &bytes) {
            Ok(prose) => prose,
            Err(e) => {
                self.push(&e.path, e.line, ProseKind::Prose(e.kind));
                return Ok(None);
            }
        };
        for directive in &prose.directives {
            let DirectiveKind::IncludeByRegion { file, region, .. } = &directive.kind;
            let resolved = match self.chapter.resolve(file) {
                Ok(resolved) => resolved,
                Err(error @ PathError::Missing { .. }) => {
                    let kind = ProseKind::IncludeUnknownFile { error };
                    self.push(&prose_path, directive.line, kind);
                    continue;
                }
                Err(error) => {
                    self.push(&prose_path, directive.line, TreeKind::PathEscape { error });
                    continue;
                }
            };
            let key = resolved.key.clone();
            if !self.files.contains_key(&key) && !self.broken.contains(&key) {
                self.read_file(resolved)?;
            }
            if let Some(source) = self.files.get(&key) {
                if region.as_deref().and_then(|r| source.regions.get(r)).is_none() {
                    let known = source.regions.names().iter().map(|s| s.to_string()).collect();
                    let kind = ProseKind::IncludeUnknownRegion {
                        file: file.clone(),
                        region: region.clone(),
                        known,
                    };
                    self.push(&prose_path, directive.line, kind);
                }
            }
        }
        for (line, text) in &prose.h1 {
            let title = self.chapter.meta.title.clone();
            self.push(&prose_path, *line, ProseKind::HeadingH1 { text: text.clone(), title });
        }
        for near in &prose.near_misses {
            let kind = ProseKind::IncludeNearMiss {
                written: near.written.clone(),
                write: near.write.clone(),
                why: near.why,
            };
            self.push(&prose_path, near.line, kind);
        }
        Ok(Some(prose))
    }

    /// The chapter's templates, and the prose and its sections through them.
    fn expand_through_templates(&mut self, prose: Prose) -> Result<(), ReadError> {
        // Bounded by construction: a page of more expressions than any chapter needs is a
        // finding, not minutes of evaluation.
        let expressions = prose.expressions();
        if let Some(past) = expressions.get(MAX_EXPRESSIONS) {
            let message = format!(
                "the prose has {} template expressions, more than the {MAX_EXPRESSIONS} the gate evaluates on one page; split the chapter, or loop over the data instead of writing one expression per value",
                expressions.len()
            );
            let kind = ProseKind::Prose(ProseErrorKind::Template { message });
            self.push(prose.path.clone(), past.line, kind);
            self.prose = Some(prose);
            return Ok(());
        }
        let made = Templates::load(&self.chapter).and_then(|templates| {
            let (tera, loaded) = shortcodes::tera(&self.chapter, &templates)?;
            Ok((templates, tera, loaded))
        });
        let (templates, mut tera, loaded) = match made {
            Ok(made) => made,
            Err(TemplateError::Io { path, source }) => return Err(ReadError::Io { path, source }),
            Err(TemplateError::Unusable { path, message }) => {
                self.push(path, 1, ProseKind::Prose(ProseErrorKind::Template { message }));
                self.prose = Some(prose);
                return Ok(());
            }
        };
        let rows: Vec<&Row> = self.rows.iter().collect();
        let data = Data::new(&self.chapter.meta, &self.views, &self.experiment_views, &rows);
        self.expand(&prose, &data, &mut tera);
        self.render_sections(&prose, &data, &templates, &tera);
        let has_records =
            !self.views.is_empty() || self.experiment_views.values().any(|v| !v.is_empty());
        if self.measurable && has_records && self.marked.is_some() {
            let rows: Vec<&Row> = self.rows.iter().collect();
            let input = taint::Input {
                prose: &prose,
                templates: &templates,
                tera: &tera,
                meta: &self.chapter.meta,
                views: &self.views,
                experiments: &self.experiment_views,
                rows: &rows,
                sections: self.marked_sections.keys().cloned().collect(),
            };
            let found = taint::analyse(&input);
            self.taint = Some(found);
        }
        if self.measurable {
            self.images = self.svg_images(&prose)?;
        }
        self.data = Some(data);
        self.templates = Some(templates);
        self.loaded = Some(loaded);
        self.prose = Some(prose);
        Ok(())
    }

    /// The chapter's SVG files that the prose and its sections show as images, each read
    /// once (a missing one is the site check's to report; one over [`MAX_IMAGE_BYTES`] is
    /// not read).
    fn svg_images(&self, prose: &Prose) -> Result<Vec<(PathBuf, String)>, ReadError> {
        let from_prose = prose.links.iter().filter(|l| l.image).map(|l| l.dest.clone());
        // `<img>` in the prose's HTML, and in what its sections render.
        let html = self.expanded.iter().chain(self.sections.values());
        let from_html = html.flat_map(|html| {
            let tags = crate::prose::html::start_tags(html);
            let images = tags.into_iter().filter(|t| crate::prose::html::tag_name(t) == "img");
            images.filter_map(|t| crate::prose::html::attribute(t, "src")).collect::<Vec<_>>()
        });
        let mut seen = BTreeSet::new();
        let mut images = Vec::new();
        for dest in from_prose.chain(from_html) {
            let local = !dest.contains(':') && !dest.starts_with('/');
            let path = dest.split(['#', '?']).next().unwrap_or_default();
            if !local || !path.to_ascii_lowercase().ends_with(".svg") || path.contains("..") {
                continue;
            }
            let rel = self.chapter.dir.join(path);
            if !seen.insert(rel.clone()) {
                continue;
            }
            let abs = self.chapter.abs_dir().join(path);
            match std::fs::metadata(&abs) {
                Ok(m) if m.is_file() && m.len() <= MAX_IMAGE_BYTES => {}
                _ => continue,
            }
            let text = std::fs::read(&abs)
                .map_err(|source| ReadError::Io { path: rel.clone(), source })?;
            images.push((rel, String::from_utf8_lossy(&text).into_owned()));
        }
        Ok(images)
    }

    /// The chapter's records, then each experiment's.
    pub fn all_records(&self) -> impl Iterator<Item = &RecordFile> {
        self.records.iter().chain(self.experiments.values().flatten())
    }

    /// Record a problem found while reading, about this chapter.
    fn push(&mut self, path: impl Into<PathBuf>, line: usize, kind: impl Kind) {
        self.findings.push(Finding::in_chapter(self.chapter.id(), path, line, kind));
    }

    /// Read the records, the code now, its symbols and the ledger rows.
    fn measurements(&mut self, ledger: &Ledger) -> Result<(), ReadError> {
        let dir = self.chapter.dir.clone();
        let declared = code::is_measurable(&self.chapter);
        let measured = measured::load_all(&self.chapter)
            .map_err(|source| ReadError::Io { path: dir.join(MEASURED_DIR), source })?;
        self.rows = ledger.rows_of(self.chapter.id()).cloned().collect();
        // Records, or a ledger row, make a chapter measured whatever its meta.yaml says:
        // the page shows them, so they are checked, and they must be re-measurable.
        let evidence = measured::evidence(&measured, self.rows.len());
        self.measurable = declared || !evidence.is_empty();
        if !declared && !evidence.is_empty() {
            let kind = MeasurementKind::MeasureUndeclared { evidence };
            self.push(self.chapter.meta_path(), 1, kind);
        }
        (self.records, self.experiments) = (measured.records, measured.experiments);
        for name in measured.undeclared {
            let key = format!("{MEASURED_DIR}/{name}/");
            let kind = MeasurementKind::RecordInvalid {
                record: key.clone(),
                message: format!("it holds records of an experiment `{name}` that meta.yaml does not declare; declare it under `experiments:` or delete {key}"),
            };
            self.push(dir.join(&key), 1, kind);
        }
        let mut invalid = Vec::new();
        let experiments = self.experiments.iter().map(|(name, rs)| (Some(name), rs));
        for (experiment, records) in std::iter::once((None, &self.records)).chain(experiments) {
            for r in records {
                match &r.record {
                    Ok(record) => {
                        let views = match experiment {
                            Some(name) => self.experiment_views.entry(name.clone()).or_default(),
                            None => &mut self.views,
                        };
                        views.insert(r.seed, bindings::view(record));
                    }
                    Err(LineError { line, message }) => {
                        let kind = MeasurementKind::RecordInvalid {
                            record: r.key.clone(),
                            message: message.clone(),
                        };
                        invalid.push((r.repo_path.clone(), *line, kind));
                    }
                }
            }
        }
        for (path, line, kind) in invalid {
            self.push(path, line, kind);
        }
        // An artifact whose regions cannot be read is reported once, by its own finding.
        let artifact_broken = self.artifact.as_ref().is_some_and(|k| self.broken.contains(k));
        if declared && !artifact_broken {
            let text =
                self.artifact.as_ref().and_then(|k| self.files.get(k)).map(|f| f.text.as_str());
            match code::inputs_given(&self.chapter, text) {
                Ok(inputs) => {
                    self.imports_found(&inputs);
                    self.inputs = Some(inputs);
                }
                Err(e) => {
                    let kind = MeasurementKind::CodeUnreadable { message: e.message };
                    self.push(e.path.clone(), e.line, kind);
                }
            }
        }

        // The symbols of the artifact and of the chapter/common sources it builds.
        self.index = self.index()?;
        Ok(())
    }

    /// import-unresolved: a relative import of the measured Python code that names no
    /// file, and a module that is no file of the repository, not the standard library's
    /// and not one the chapter's interpreter has installed.
    fn imports_found(&mut self, inputs: &Inputs) {
        let walked = &inputs.imports;
        for (file, line, written) in &walked.unresolved {
            let kind = MeasurementKind::ImportUnresolved {
                module: written.clone(),
                why: "no file of the repository is that module (relative to the importing file's package)".to_string(),
            };
            self.push(file, *line, kind);
        }
        if walked.outside.is_empty() {
            return;
        }
        let command = inputs.command.clone().unwrap_or_default();
        let interpreter = pyimports::interpreter(&command);
        let names: Vec<String> = walked.outside.keys().cloned().collect();
        let answer = pyimports::installed(&interpreter, &self.chapter.abs_dir(), &names);
        for (name, (file, line)) in &walked.outside {
            let why = match &answer {
                Ok(found) if found.get(name) == Some(&true) => continue,
                Ok(_) => format!("it is no file of the repository (looked for from the script's directory up to the root), no module of the standard library, and `{interpreter}` has no such package installed"),
                Err(e) => format!("it is no file of the repository nor of the standard library, and {e}"),
            };
            let kind = MeasurementKind::ImportUnresolved { module: name.clone(), why };
            self.push(file, *line, kind);
        }
    }

    /// Add to the code references' index what else a reader means by a name: what the
    /// other files the chapter shows use, their regions' names, its records' keys and what
    /// the course's other chapters define.
    fn index_the_rest(&mut self, shared: &Shared) {
        let Some(index) = &mut self.index else { return };
        for (key, file) in &self.files {
            if Some(key) != self.artifact.as_ref() {
                index.add_shown(&slash(&file.resolved.repo_path), &file.text);
            }
            index.add_names(file.regions.names().into_iter().map(str::to_string));
        }
        let records = self.records.iter().chain(self.experiments.values().flatten());
        for record in records.filter_map(|r| r.record.as_ref().ok()) {
            index.add_record_keys(&record.metrics);
        }
        let mut siblings = BTreeMap::new();
        for (id, names) in shared.defined.iter().filter(|(id, _)| id != self.chapter.id()) {
            for name in names {
                siblings.entry(name.clone()).or_insert_with(|| id.clone());
            }
        }
        index.set_siblings(siblings);
        index.set_repo_paths(shared.paths.clone());
    }

    fn index(&mut self) -> Result<Option<coderef::Index>, ReadError> {
        let Some(key) = self.artifact.clone() else { return Ok(None) };
        let Some(file) = self.files.get(&key) else { return Ok(None) };
        if let Some(tree) = &file.python {
            let path = slash(&file.resolved.repo_path);
            let mut index = coderef::Index::build_python(&path, &file.text, tree);
            // The modules its imports bring in, as the measurement follows them.
            // (An unmeasured chapter's imports are walked here, as a measurement would;
            // a walk that fails brings in nothing, and the measurement reports it.)
            let walked = match &self.inputs {
                Some(inputs) => Some(inputs.imports.clone()),
                None => {
                    let start = file.resolved.repo_path.clone();
                    let search: Vec<PathBuf> =
                        start.ancestors().skip(1).map(Path::to_path_buf).collect();
                    pyimports::walk(&self.chapter.root, &[start], &search).ok()
                }
            };
            for (module, text) in walked.iter().flat_map(|w| &w.files) {
                if *module != path {
                    index.add_python_module(text);
                }
            }
            return Ok(Some(index));
        }
        if file.resolved.abs.extension().is_none_or(|e| e != "rs") {
            return Ok(None);
        }
        let read = |path: &Path| {
            std::fs::read_to_string(path)
                .map_err(|source| ReadError::Io { path: path.to_path_buf(), source })
        };
        let artifact_text = &file.text;
        let artifact = slash(&file.resolved.repo_path);
        let mut sources = Vec::new();
        let mut crates = Vec::new();
        if let Some(inputs) = &self.inputs {
            // Each source as the fingerprint read it; a file it hashed by its bytes (an
            // `include_bytes!` of a `.rs`) is read here.
            for path in inputs.files.keys().filter(|p| p.ends_with(".rs") && **p != artifact) {
                let text = match inputs.sources.get(path) {
                    Some(text) => text.clone(),
                    None => read(&self.chapter.root.join(path))?,
                };
                sources.push((path.clone(), text));
            }
            crates.push(inputs.package.clone());
            crates.extend(inputs.dependencies.keys().cloned());
        }
        match coderef::Index::build(&artifact, artifact_text, &sources, crates) {
            Ok(index) => Ok(Some(index)),
            Err(FileError { path, line, message }) => {
                // A region's syntax is reported by its own finding; report the rest once.
                let not_syntax = |f: &Finding| {
                    matches!(
                        f.kind_of::<TreeKind>(),
                        Some(TreeKind::Region(RegionErrorKind::NotSyntax { .. }))
                    )
                };
                if !self.findings.iter().any(not_syntax) {
                    let message = format!(
                        "its symbols cannot be read for the prose's code references ({message})"
                    );
                    self.push(path, line, MeasurementKind::CodeUnreadable { message });
                }
                Ok(None)
            }
        }
    }

    /// The seed the page shows first, which must be one that was measured.
    fn default_seed(&mut self) {
        let chapter = &self.chapter;
        let seeds: Vec<u64> =
            self.records.iter().filter(|f| f.record.is_ok()).map(|f| f.seed).collect();
        let default_seed = chapter.meta.default_seed.or(seeds.first().copied());
        if let (Some(seed), false) = (default_seed, seeds.is_empty()) {
            if !seeds.contains(&seed) {
                let message = format!(
                    "default_seed is {seed} but {} has no seed{seed}.json; run `{MEASURE_COMMAND} {} --seeds {seed}` or pick a measured seed",
                    chapter.dir.join(MEASURED_DIR).display(),
                    chapter.id()
                );
                let line = chapter.meta_line("default_seed");
                self.push(chapter.meta_path(), line, TreeKind::MetaInvalid { message });
                return;
            }
        }
        self.default_seed = default_seed.filter(|_| !seeds.is_empty());
    }

    /// The prose through tera with the data bindings: the expanded text the page shows,
    /// and each expression's problem (missing data, a false claim, a misused binding).
    fn expand(&mut self, prose: &Prose, data: &Data, tera: &mut tera::Tera) {
        let (expanded, problems) = bindings::expand(prose, data, tera);
        for located in problems {
            let finding = self.problem(&prose.path, located.line, located.problem);
            self.findings.push(finding.at_column(located.column));
        }
        self.expanded = expanded.as_deref().map(prose::unmark);
        self.marked = expanded;
    }

    /// The finding for a problem of the prose's (or a section's) expressions.
    fn problem(&self, path: &Path, line: usize, problem: Problem) -> Finding {
        let id = self.id();
        match problem {
            Problem::Missing { expression, reason } => Finding::in_chapter(
                id,
                path,
                line,
                ProseKind::MissingMeasurement { expression, reason },
            ),
            Problem::FalseClaim { text } => {
                Finding::in_chapter(id, path, line, ProseKind::FalseClaim { text })
            }
            Problem::Pending { expression } => Finding::in_chapter(
                id,
                path,
                line,
                MeasurementKind::Wallclock {
                    message: format!(
                        "`{{{{ {expression} }}}}` shows the wall-clock of a PENDING ledger row, which has no number yet; measure that tier with `cargo xtask measure {id} --tier TIER`, or bind a MEASURED row"
                    ),
                },
            ),
            Problem::Misuse { message } => {
                Finding::in_chapter(id, path, line, ProseKind::BindingMisuse { message })
            }
            Problem::Template { message } => Finding::in_chapter(
                id,
                path,
                line,
                ProseKind::Prose(ProseErrorKind::Template { message }),
            ),
        }
    }

    /// Render each section the expanded prose places, with the prose's context; a
    /// section's problems are findings at its template.
    fn render_sections(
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
                    let finding = self.problem(&path, line, problem);
                    self.findings.push(finding);
                }
            }
        }
    }

    /// Read one file's regions, recording it as parsed or broken.
    fn read_file(&mut self, resolved: Resolved) -> Result<(), ReadError> {
        let bytes = std::fs::read(&resolved.abs)
            .map_err(|source| ReadError::Io { path: resolved.repo_path.clone(), source })?;
        match region::parse(&resolved.repo_path, &bytes) {
            Ok(regions) => {
                // The region parser accepts UTF-8 only.
                let text = String::from_utf8(bytes).unwrap_or_default();
                let python = resolved
                    .abs
                    .extension()
                    .is_some_and(|e| e == "py")
                    .then(|| python::parse(&text));
                let file = SourceFile { resolved, regions, text, python };
                self.files.insert(file.resolved.key.clone(), file);
            }
            Err(e) => {
                self.push(&e.path, e.line, TreeKind::Region(e.kind));
                self.broken.insert(resolved.key);
            }
        }
        Ok(())
    }

    /// The chapter id.
    pub fn id(&self) -> &str {
        self.chapter.id()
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

/// The git history of the repository the root lies in, when it has all of it.
#[derive(Debug, Clone)]
pub struct Git {
    root: PathBuf,
}

impl Git {
    pub fn of(root: &Path) -> Option<Git> {
        let ask = |args: &[&str]| {
            std::process::Command::new("git")
                .args(args)
                .current_dir(root)
                .stdin(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .output()
                .ok()
                .filter(|o| o.status.success())
                .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        };
        // The repository the root lies in, at whatever depth (a course in a subdirectory
        // of a monorepo is checked against the monorepo's history), unless the root is
        // ignored by it (a copy under a build directory is not of its history).
        let top = ask(&["rev-parse", "--show-toplevel"])?;
        let (top, here) = (Path::new(&top).canonicalize().ok()?, root.canonicalize().ok()?);
        if !here.starts_with(&top) {
            return None;
        }
        if here != top && ask(&["check-ignore", "-q", "."]).is_some() {
            return None;
        }
        let shallow = ask(&["rev-parse", "--is-shallow-repository"]).as_deref() == Some("true");
        (!shallow).then(|| Git { root: root.to_path_buf() })
    }

    /// The text of `path` (relative to the root) at `commit`, if the history has it.
    pub fn show(&self, commit: &str, path: &str) -> Option<String> {
        if !(commit.len() >= 7 && commit.bytes().all(|b| b.is_ascii_hexdigit())) {
            return None;
        }
        let out = std::process::Command::new("git")
            // `./` makes the path relative to the root, wherever the top level is.
            .args(["show", &format!("{commit}:./{path}")])
            .current_dir(&self.root)
            .stdin(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .output()
            .ok()
            .filter(|o| o.status.success())?;
        String::from_utf8(out.stdout).ok()
    }

    pub fn has_commit(&self, commit: &str) -> bool {
        commit.len() >= 7
            && commit.bytes().all(|b| b.is_ascii_hexdigit())
            && std::process::Command::new("git")
                .args(["cat-file", "-e", &format!("{commit}^{{commit}}")])
                .current_dir(&self.root)
                .stdin(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .status()
                .is_ok_and(|s| s.success())
    }
}
