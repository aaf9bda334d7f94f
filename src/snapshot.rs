//! A snapshot of what one chapter shows, read from the working tree: its artifact and
//! every file its prose includes from, split into regions, plus the prose itself.
//!
//! Rendering and checking both start from a snapshot, so they compute fingerprints along
//! one code path. Problems in the chapter's content become [`Finding`]s; only I/O failures
//! are errors.
//!
//! Entry point: [`take`].

use crate::located::LineError;
use std::collections::{BTreeMap, BTreeSet};
use std::io;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::bindings::{self, Data, Problem};
use crate::chapter::{self, Chapter, ChapterError, PathError, Resolved};
use crate::code::{self, slash, Inputs};
use crate::coderef;
use crate::finding::{Finding, FindingKind};
use crate::ledger::{self, Ledger, Row, Status};
use crate::measured::{self, RecordFile};
use crate::numbers::{self, Found};
use crate::page::{self, Page, PageError};
use crate::prose::{self, DirectiveKind, Prose, ProseErrorKind};
use crate::region::{self, Regions};
use crate::rules;
use crate::shortcodes::{self, TemplateError, Templates};

/// One file the chapter shows, with its regions.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SourceFile {
    /// Where the file is.
    pub resolved: Resolved,
    /// Its regions.
    pub regions: Regions,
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
    git: Option<Git>,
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
    /// What its code is now, when it is measured and that could be computed.
    pub inputs: Option<Inputs>,
    /// Its rows of the wall-clock ledger.
    pub rows: Vec<Row>,
    /// The chapter's own templates' output for each section the prose places, by name.
    pub sections: BTreeMap<String, String>,
    /// The built-in page's data, when it could be built.
    pub page: Option<Page>,
    /// Problems found while reading, in the order they were found.
    pub findings: Vec<Finding>,
}

/// Why chapters could not be read at all (not a problem in their content).
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    /// The root directory does not exist or is not a directory.
    #[error("{}: not a directory; pass an existing repository root with --root DIR", path.display())]
    Root {
        /// The root given.
        path: PathBuf,
    },
    /// A file or directory could not be read.
    #[error("{}: {source}; check that it is readable", path.display())]
    Io {
        /// What failed.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
}

/// Load every chapter under `root`, in discovery order. A chapter whose `meta.yaml` cannot
/// be used comes back as a finding, and so does a second chapter with an id already taken.
pub fn load_chapters(root: &Path) -> Result<Vec<Result<Chapter, Finding>>, SnapshotError> {
    let root = root.canonicalize().map_err(|_| SnapshotError::Root { path: root.to_path_buf() })?;
    if !root.is_dir() {
        return Err(SnapshotError::Root { path: root });
    }
    let io = |e: ChapterError| match e {
        ChapterError::Io { path, source } => SnapshotError::Io { path, source },
        other => {
            SnapshotError::Io { path: PathBuf::new(), source: io::Error::other(other.to_string()) }
        }
    };
    let dirs = chapter::discover(&root).map_err(io)?;
    let mut seen: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut out = Vec::with_capacity(dirs.len());
    for dir in dirs {
        let meta_path = dir.join(chapter::META_FILE);
        match chapter::load(&root, &dir) {
            Ok(ch) => {
                if let Some(first) = seen.get(ch.id()) {
                    let message = format!(
                        "id `{}` is already used by {}; give each chapter its own id",
                        ch.id(),
                        first.display()
                    );
                    let line = ch.meta_line("id");
                    out.push(Err(Finding::new(
                        meta_path,
                        line,
                        FindingKind::MetaInvalid { message },
                    )));
                } else {
                    seen.insert(ch.id().to_string(), meta_path);
                    out.push(Ok(ch));
                }
            }
            Err(ChapterError::Meta { path, line, column, message }) => {
                let mut finding = Finding::new(path, line, FindingKind::MetaInvalid { message });
                finding.column = Some(column);
                out.push(Err(finding));
            }
            Err(ChapterError::OutsideRoot { path, target }) => {
                let chapter = path.display().to_string();
                let error = PathError::SymlinkEscape { path: chapter.clone(), target };
                out.push(Err(Finding::new(
                    meta_path,
                    1,
                    FindingKind::PathEscape { chapter, error },
                )));
            }
            Err(e @ ChapterError::Io { .. }) => return Err(io(e)),
        }
    }
    Ok(out)
}

/// What every chapter of a course reads alike, read once for all of them: the course's
/// rules (`chapter/course.yaml`) and the wall-clock ledger.
#[derive(Debug, Clone)]
pub struct Shared {
    /// The declared rules, or why the course file cannot be read.
    rules: Result<crate::course::Rules, Finding>,
    /// The ledger.
    ledger: Ledger,
    /// The git history, asked once (it is a process per question).
    git: Option<Git>,
}

/// Read what the chapters of the tree at `root` share.
pub fn shared(root: &Path) -> Result<Shared, SnapshotError> {
    let ledger = ledger::load(root)
        .map_err(|source| SnapshotError::Io { path: PathBuf::from(ledger::LEDGER_FILE), source })?;
    Ok(Shared { rules: rules::declared(root)?, ledger, git: Git::of(root) })
}

/// Read `chapter`'s artifact, prose and included files from the tree, and check the
/// course's rules on them. It runs on one parse thread
/// ([`crate::nesting::on_parse_stack`]), which every parser inside shares.
pub fn take(chapter: Chapter) -> Result<Snapshot, SnapshotError> {
    let shared = shared(&chapter.root)?;
    take_in(chapter, &shared)
}

/// [`take`], with the course's shared inputs already read.
pub fn take_in(chapter: Chapter, shared: &Shared) -> Result<Snapshot, SnapshotError> {
    crate::nesting::on_parse_stack(|| {
        let mut snap = read(chapter, &shared.ledger, shared.git.clone())?;
        match &shared.rules {
            Ok(declared) => {
                let found = rules::check(&snap, declared)?;
                snap.findings.extend(found);
            }
            Err(finding) => snap.findings.push(finding.clone()),
        }
        Ok(snap)
    })
}

/// Snapshots of `chapters`, taken on every core and returned in their order (each is its
/// own work: the result does not depend on the thread count).
pub fn take_all(chapters: Vec<Chapter>, shared: &Shared) -> Vec<Result<Snapshot, SnapshotError>> {
    crate::cores::map_in_order(chapters, |chapter| take_in(chapter, shared))
}

fn read(chapter: Chapter, ledger: &Ledger, git: Option<Git>) -> Result<Snapshot, SnapshotError> {
    let mut snap = Snapshot {
        chapter,
        artifact: None,
        prose: None,
        expanded: None,
        marked: None,
        marked_sections: BTreeMap::new(),
        git,
        files: BTreeMap::new(),
        broken: BTreeSet::new(),
        measurable: false,
        records: Vec::new(),
        views: BTreeMap::new(),
        inputs: None,
        rows: Vec::new(),
        sections: BTreeMap::new(),
        page: None,
        findings: Vec::new(),
    };
    let id = snap.chapter.id().to_string();

    // The artifact.
    let artifact = snap.chapter.meta.artifact.clone();
    match snap.chapter.resolve(&artifact) {
        Ok(resolved) => {
            snap.artifact = Some(resolved.key.clone());
            snap.read_file(resolved)?;
        }
        Err(error) => {
            let line = snap.chapter.meta_line("artifact");
            let kind = match error {
                PathError::Missing { .. } => {
                    FindingKind::ArtifactMissing { chapter: id.clone(), error }
                }
                _ => FindingKind::PathEscape { chapter: id.clone(), error },
            };
            snap.findings.push(Finding::new(snap.chapter.meta_path(), line, kind));
        }
    }

    // What was measured, and from which code.
    let index = snap.measurements(ledger)?;

    // The prose and its directives.
    let prose_path = snap.chapter.dir.join(prose::PROSE_FILE);
    let bytes = match std::fs::read(snap.chapter.root.join(&prose_path)) {
        Ok(bytes) => Some(bytes),
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            snap.findings.push(Finding::new(
                &prose_path,
                1,
                FindingKind::ProseMissing { chapter: id.clone() },
            ));
            None
        }
        Err(source) => return Err(SnapshotError::Io { path: prose_path, source }),
    };
    let Some(bytes) = bytes else { return Ok(snap) };
    let prose = match prose::parse(&prose_path, &bytes) {
        Ok(prose) => prose,
        Err(e) => {
            snap.findings.push(Finding::new(&e.path, e.line, FindingKind::Prose(e.kind)));
            return Ok(snap);
        }
    };
    for directive in &prose.directives {
        let DirectiveKind::IncludeByRegion { file, region, .. } = &directive.kind;
        let at = |kind| Finding::new(&prose_path, directive.line, kind);
        let resolved = match snap.chapter.resolve(file) {
            Ok(resolved) => resolved,
            Err(error @ PathError::Missing { .. }) => {
                snap.findings
                    .push(at(FindingKind::IncludeUnknownFile { chapter: id.clone(), error }));
                continue;
            }
            Err(error) => {
                snap.findings.push(at(FindingKind::PathEscape { chapter: id.clone(), error }));
                continue;
            }
        };
        let key = resolved.key.clone();
        if !snap.files.contains_key(&key) && !snap.broken.contains(&key) {
            snap.read_file(resolved)?;
        }
        if let Some(source) = snap.files.get(&key) {
            if source.regions.get(region).is_none() {
                let known = source.regions.names().iter().map(|s| s.to_string()).collect();
                snap.findings.push(at(FindingKind::IncludeUnknownRegion {
                    chapter: id.clone(),
                    file: file.clone(),
                    region: region.clone(),
                    known,
                }));
            }
        }
    }

    for near in &prose.near_misses {
        let kind = FindingKind::IncludeNearMiss {
            chapter: id.clone(),
            written: near.written.clone(),
            write: near.write.clone(),
            why: near.why,
        };
        snap.findings.push(Finding::new(&prose_path, near.line, kind));
    }

    // The page's data.
    match page::build(&snap) {
        Ok(page) => snap.page = Some(page),
        Err(PageError::Io { path, source }) => return Err(SnapshotError::Io { path, source }),
        Err(PageError::Meta { path, line, message }) => {
            snap.push(path, line, FindingKind::MetaInvalid { message })
        }
    }

    // The chapter's templates, the data bindings, typed numbers and code references.
    let templates = match Templates::load(&snap.chapter) {
        Ok(templates) => templates,
        Err(TemplateError::Io { path, source }) => return Err(SnapshotError::Io { path, source }),
        Err(TemplateError::Unusable { path, message }) => {
            snap.push(path, 1, FindingKind::Prose(ProseErrorKind::Template { message }));
            snap.prose = Some(prose);
            return Ok(snap);
        }
    };
    let mut tera = match shortcodes::tera(&snap.chapter, &templates) {
        Ok(tera) => tera,
        Err((path, message)) => {
            snap.push(path, 1, FindingKind::Prose(ProseErrorKind::Template { message }));
            snap.prose = Some(prose);
            return Ok(snap);
        }
    };
    let rows: Vec<&Row> = snap.rows.iter().collect();
    let data = Data::new(&snap.chapter.meta, &snap.views, &rows);
    snap.check_prose(&prose, &data, &mut tera, index.as_ref());
    snap.render_sections(&prose, &data, &templates, &tera);
    snap.check_typed_numbers(&prose, &data, &templates);
    snap.check_panels(&prose);
    snap.prose = Some(prose);
    Ok(snap)
}

impl Snapshot {
    fn push(&mut self, path: impl Into<PathBuf>, line: usize, kind: FindingKind) {
        self.findings.push(Finding::new(path, line, kind));
    }

    /// Read the records, the code now and the ledger rows; check the records against the
    /// code and the rows against the records. Returns the code-reference index of the
    /// artifact (None when it is not Rust or does not parse).
    fn measurements(&mut self, ledger: &Ledger) -> Result<Option<coderef::Index>, SnapshotError> {
        let id = self.id().to_string();
        let dir = self.chapter.dir.clone();
        self.measurable = code::is_measurable(&self.chapter);
        self.records = measured::load(&self.chapter).map_err(|source| SnapshotError::Io {
            path: dir.join(measured::MEASURED_DIR),
            source,
        })?;
        for r in &self.records {
            match &r.record {
                Ok(record) => {
                    self.views.insert(r.seed, bindings::view(record));
                }
                Err(LineError { line, message }) => self.findings.push(Finding::new(
                    &r.repo_path,
                    *line,
                    FindingKind::RecordInvalid {
                        chapter: id.clone(),
                        record: r.key.clone(),
                        message: message.clone(),
                    },
                )),
            }
        }
        // An artifact whose regions cannot be read is reported once, by its own finding.
        let artifact_broken = self.artifact.as_ref().is_some_and(|k| self.broken.contains(k));
        if self.measurable && !artifact_broken {
            match code::inputs(&self.chapter) {
                Ok(inputs) => self.inputs = Some(inputs),
                Err(e) => self.push(
                    e.path.clone(),
                    e.line,
                    FindingKind::CodeUnreadable { chapter: id.clone(), message: e.message },
                ),
            }
        }

        // The symbols of the artifact and of the chapter/common sources it builds.
        let index = self.index()?;
        if self.measurable {
            self.check_staleness(index.as_ref());
            self.check_records();
        }
        self.check_ledger(ledger, index.as_ref());
        if self.measurable {
            self.check_rows_against_records();
        }
        Ok(index)
    }

    fn index(&mut self) -> Result<Option<coderef::Index>, SnapshotError> {
        let Some(key) = self.artifact.clone() else { return Ok(None) };
        let Some(file) = self.files.get(&key) else { return Ok(None) };
        if file.resolved.abs.extension().is_some_and(|e| e == "py") {
            let text = std::fs::read_to_string(&file.resolved.abs).map_err(|source| {
                SnapshotError::Io { path: file.resolved.repo_path.clone(), source }
            })?;
            return Ok(Some(coderef::Index::build_python(&slash(&file.resolved.repo_path), &text)));
        }
        if file.resolved.abs.extension().is_none_or(|e| e != "rs") {
            return Ok(None);
        }
        let read = |path: &Path| {
            std::fs::read_to_string(path)
                .map_err(|source| SnapshotError::Io { path: path.to_path_buf(), source })
        };
        let artifact_path = file.resolved.repo_path.clone();
        let artifact_text = read(&file.resolved.abs)?;
        let artifact = slash(&artifact_path);
        let mut sources = Vec::new();
        let mut crates = Vec::new();
        if let Some(inputs) = &self.inputs {
            for path in inputs.files.keys().filter(|p| p.ends_with(".rs") && **p != artifact) {
                sources.push((path.clone(), read(&self.chapter.root.join(path))?));
            }
            crates.push(inputs.package.clone());
            crates.extend(inputs.dependencies.keys().cloned());
        }
        match coderef::Index::build(&artifact, &artifact_text, &sources, crates) {
            Ok(index) => Ok(Some(index)),
            Err((path, line, message)) => {
                // A region's syntax is reported by its own finding; report the rest once.
                if !self.findings.iter().any(|f| f.code() == "region-not-syntax") {
                    let message = format!(
                        "its symbols cannot be read for the prose's code references ({message})"
                    );
                    let id = self.id().to_string();
                    self.push(path, line, FindingKind::CodeUnreadable { chapter: id, message });
                }
                Ok(None)
            }
        }
    }

    /// stale-measurement: each record's fingerprint against the code now, and its
    /// configuration against the artifact's defaults.
    fn check_staleness(&mut self, index: Option<&coderef::Index>) {
        let Some(inputs) = &self.inputs else { return };
        // Records with the same changes are reported together.
        let mut groups: BTreeMap<Vec<String>, (Vec<String>, PathBuf, usize)> = BTreeMap::new();
        let mut unreadable = None;
        let git = self.git.clone();
        for r in &self.records {
            let Ok(record) = &r.record else { continue };
            let recorded = &record.provenance.code;
            // What that build read, as it is now.
            let seen = match inputs.clone().as_recorded(&self.chapter.root, recorded) {
                Ok(seen) => seen,
                Err(e) => {
                    unreadable = Some(e);
                    break;
                }
            };
            let now = seen.fingerprint(&recorded.config);
            let changes = recorded.changes(&now);
            let mut text: Vec<String> = changes.iter().map(ToString::to_string).collect();
            let mut at = changes.first().map(|c| seen.location(c));
            // A changed source: the line of its first changed token, from the recorded
            // commit's copy of it when the history has one.
            if let Some(code::Change::File { path, what: "changed" }) = changes.first() {
                let now_text = std::fs::read_to_string(self.chapter.root.join(path)).ok();
                let was_text = git.as_ref().and_then(|g| g.show(&record.provenance.commit, path));
                if let (Some(was_text), Some(now_text)) = (was_text, now_text) {
                    if let Some(line) = code::first_changed_line(path, &was_text, &now_text) {
                        at = Some((path.clone(), line));
                    }
                }
            }
            let config = record.config().cloned().unwrap_or(Value::Null);
            if measured::config_hash(&config) != recorded.config {
                text.push(
                    "its configuration hash is not the hash of its metrics' config".to_string(),
                );
            } else if now.fingerprint != recorded.fingerprint && changes.is_empty() {
                text.push("its fingerprint does not match its own parts".to_string());
            }
            let flags = index.map(|i| i.flags.as_slice()).unwrap_or_default();
            let mismatches = measured::config_mismatches(&config, flags);
            if !mismatches.is_empty() {
                if at.is_none() {
                    let first = mismatches[0].split(' ').next().unwrap_or("").replace('_', "-");
                    let line =
                        flags.iter().find(|f| f.name == format!("--{first}")).map_or(1, |f| f.line);
                    at = Some((inputs.artifact.clone(), line));
                }
                text.push(format!(
                    "it ran with another configuration than the artifact's defaults ({})",
                    mismatches.join(", ")
                ));
            }
            if text.is_empty() {
                continue;
            }
            let (path, line) = at.unwrap_or_else(|| (slash(&r.repo_path), 1));
            let entry = groups.entry(text).or_insert((Vec::new(), PathBuf::from(path), line));
            entry.0.push(r.key.clone());
        }
        let id = self.id().to_string();
        if let Some(e) = unreadable {
            let kind = FindingKind::CodeUnreadable { chapter: id.clone(), message: e.message };
            self.push(e.path, e.line, kind);
        }
        for (changes, (records, path, line)) in groups {
            self.push(
                path,
                line,
                FindingKind::StaleMeasurement { chapter: id.clone(), records, changes },
            );
        }
    }

    /// record-invalid: what a record says must hold together. Its counts and rates agree
    /// (`k <= n`, a sibling `rate` is `k / n`), its intervals are ordered, every record of
    /// the chapter comes from one commit and one code fingerprint, and, in a git work tree
    /// with its full history, each is clean (`dirty: false`) and its commit is in the
    /// history.
    fn check_records(&mut self) {
        let id = self.id().to_string();
        let git = self.git.clone();
        let mut findings = Vec::new();
        let usable: Vec<(&RecordFile, &measured::Record)> = self
            .records
            .iter()
            .filter_map(|r| r.record.as_ref().ok().map(|rec| (r, rec)))
            .collect();
        let first = usable.first().map(|(_, r)| r);
        for (file, record) in &usable {
            let text = std::fs::read_to_string(self.chapter.root.join(&file.repo_path))
                .unwrap_or_default();
            let line_of =
                |needle: &str| text.lines().position(|l| l.contains(needle)).map_or(1, |i| i + 1);
            let mut problems: Vec<(usize, String)> = Vec::new();
            let mut inconsistent = Vec::new();
            consistency(&record.metrics, "metrics", &mut inconsistent);
            problems.extend(inconsistent.into_iter().map(|m| (line_of("\"metrics\":"), m)));
            let p = &record.provenance;
            if !ledger::is_date(&p.date) {
                problems.push((
                    line_of("\"date\":"),
                    format!("its date {:?} is not a date (YYYY-MM-DD); measure again", p.date),
                ));
            }
            if let Some(first) = first {
                if p.commit != first.provenance.commit {
                    problems.push((line_of("\"commit\":"), format!("it was measured at commit {} and {} at {}: every seed of a chapter comes from one run of one commit", short(&p.commit), first_key(&usable), short(&first.provenance.commit))));
                }
                if p.code.fingerprint != first.provenance.code.fingerprint {
                    problems.push((line_of("\"fingerprint\":"), format!("its code fingerprint differs from {}'s: every seed of a chapter is measured on the same code", first_key(&usable))));
                }
            }
            if let Some(git) = &git {
                if p.dirty {
                    problems.push((line_of("\"dirty\":"), "it was measured with uncommitted changes to the measured inputs (`dirty: true`); commit them, then measure again".to_string()));
                }
                if !git.has_commit(&p.commit) {
                    problems.push((
                        line_of("\"commit\":"),
                        format!(
                            "its commit {} is not in this repository's history",
                            short(&p.commit)
                        ),
                    ));
                }
            }
            for (line, message) in problems {
                findings.push(Finding::new(
                    &file.repo_path,
                    line,
                    FindingKind::RecordInvalid {
                        chapter: id.clone(),
                        record: file.key.clone(),
                        message,
                    },
                ));
            }
        }
        self.findings.extend(findings);
    }

    /// wallclock: the records were written with a MEASURED row (`cargo xtask measure`
    /// writes both), so one MEASURED row says what they say: their commit, their date and
    /// the longest seed's wall time in minutes. Rows of other tiers come from other runs.
    fn check_rows_against_records(&mut self) {
        let id = self.id().to_string();
        let records: Vec<&measured::Record> =
            self.records.iter().filter_map(|r| r.record.as_ref().ok()).collect();
        let Some(first) = records.first() else { return };
        let longest = records.iter().map(|r| r.provenance.wall_seconds).fold(0.0, f64::max);
        let minutes = ledger::minutes(longest);
        let p = &first.provenance;
        let measured: Vec<&Row> =
            self.rows.iter().filter(|r| r.status == Status::Measured).collect();
        let agrees =
            |r: &&Row| r.commit == p.commit && r.date == p.date && r.wallclock_min == minutes;
        if measured.is_empty() || measured.iter().any(agrees) {
            return;
        }
        let row = measured[0];
        let message = format!(
            "no MEASURED row of `{id}` says what its records say (commit {}, date {}, the longest seed {minutes} min; the row of tier `{}` says {}, {}, {} min); the ledger is written by `cargo xtask measure {id}`, never by hand",
            short(&p.commit),
            p.date,
            row.tier,
            short(&row.commit),
            row.date,
            row.wallclock_min
        );
        self.push(ledger::LEDGER_FILE, row.line, FindingKind::Wallclock { chapter: id, message });
    }

    /// wallclock: the chapter's rows follow the rules and, for a measured chapter, match
    /// its records (and a measured chapter has at least one).
    fn check_ledger(&mut self, ledger: &Ledger, index: Option<&coderef::Index>) {
        let id = self.id().to_string();
        let file = PathBuf::from(ledger::LEDGER_FILE);
        let wallclock = |message: String| FindingKind::Wallclock { chapter: id.clone(), message };
        let mut findings = Vec::new();
        for p in &ledger.problems {
            match &p.chapter {
                Some(c) if *c == id => findings.push((p.line, wallclock(p.message.clone()))),
                None => findings.push((
                    p.line,
                    FindingKind::Wallclock { chapter: String::new(), message: p.message.clone() },
                )),
                Some(_) => {}
            }
        }
        self.rows = ledger.rows_of(&id).cloned().collect();
        if !self.measurable {
            for (line, kind) in findings {
                self.push(file.clone(), line, kind);
            }
            return;
        }
        let has_problem_row =
            ledger.problems.iter().any(|p| p.chapter.as_deref() == Some(id.as_str()));
        if self.rows.is_empty() && !has_problem_row && ledger.problems.iter().all(|p| p.line != 1) {
            let (line, what) = match &ledger.text {
                None => (1, format!("{} does not exist", ledger::LEDGER_FILE)),
                Some(text) => (
                    text.lines().count().max(1),
                    format!("{} has no row for it", ledger::LEDGER_FILE),
                ),
            };
            findings.push((
                line,
                wallclock(format!(
                    "chapter `{id}` is measured, but {what}; run `cargo xtask measure {id}` (it writes the row), or add `{id},{},,,,,PENDING` to record that it is still to be measured",
                    ledger::default_tier()
                )),
            ));
        }
        // The configuration the records ran with.
        let hashes: BTreeSet<&str> = self
            .records
            .iter()
            .filter_map(|r| r.record.as_ref().ok())
            .map(|r| r.provenance.code.config.as_str())
            .collect();
        let flags = index.map(|i| i.flags.as_slice()).unwrap_or_default();
        let off_default = self.records.iter().filter_map(|r| r.record.as_ref().ok()).any(|r| {
            !measured::config_mismatches(r.config().unwrap_or(&Value::Null), flags).is_empty()
        });
        for row in self.rows.iter().filter(|r| r.status == Status::Measured) {
            let problem = if hashes.is_empty() {
                Some("the chapter has no measured records".to_string())
            } else if !hashes.contains(row.config_hash.as_str()) {
                Some(format!(
                    "its config_hash {}… is not the configuration of the measured records ({})",
                    &row.config_hash[..row.config_hash.len().min(10)],
                    hashes
                        .iter()
                        .map(|h| format!("{}…", &h[..h.len().min(10)]))
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            } else if off_default {
                Some("the records it comes from ran with another configuration than the artifact's defaults".to_string())
            } else {
                None
            };
            if let Some(problem) = problem {
                findings.push((
                    row.line,
                    wallclock(format!(
                        "the MEASURED row of `{id}` on tier `{}` no longer matches the artifact: {problem}; rerun `cargo xtask measure {id} --tier {}` and commit chapter/wallclock.csv",
                        row.tier, row.tier
                    )),
                ));
            }
        }
        for (line, kind) in findings {
            self.push(file.clone(), line, kind);
        }
    }

    /// The prose's bindings, claims, typed numbers and code references.
    fn check_prose(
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
    fn problem_kind(&self, problem: Problem) -> FindingKind {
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
                    let problem = bindings::classify(&message, "", data)
                        .unwrap_or(Problem::Template { message: message.replace('\u{1}', "") });
                    let kind = self.problem_kind(problem);
                    self.push(path, line, kind);
                }
            }
        }
    }

    /// The code references of the prose.
    fn check_numbers_and_code(&mut self, prose: &Prose, index: Option<&coderef::Index>) {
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
    fn check_panels(&mut self, prose: &Prose) {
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
    fn check_typed_numbers(&mut self, prose: &Prose, data: &Data, templates: &Templates) {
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
        for (key, text) in strings {
            for t in numbers::scan(&text) {
                // meta.yaml cannot hold a binding: a number there is declared or not.
                if let Some(f) = numbers::judge(&t, &[], &literals) {
                    let meta_text =
                        std::fs::read_to_string(self.chapter.abs_dir().join("meta.yaml"))
                            .unwrap_or_default();
                    let line = meta_text
                        .lines()
                        .position(|l| !l.trim_start().starts_with('#') && l.contains(&t.text))
                        .map_or_else(|| self.chapter.meta_line(key), |i| i + 1);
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

    /// Read one file's regions, recording it as parsed or broken.
    fn read_file(&mut self, resolved: Resolved) -> Result<(), SnapshotError> {
        let bytes = std::fs::read(&resolved.abs)
            .map_err(|source| SnapshotError::Io { path: resolved.repo_path.clone(), source })?;
        match region::parse(&resolved.repo_path, &bytes) {
            Ok(regions) => {
                self.files.insert(resolved.key.clone(), SourceFile { resolved, regions });
            }
            Err(e) => {
                self.findings.push(Finding::new(&e.path, e.line, FindingKind::Region(e.kind)));
                self.broken.insert(resolved.key);
            }
        }
        Ok(())
    }

    /// The chapter id.
    pub fn id(&self) -> &str {
        self.chapter.id()
    }

    /// Whether the snapshot found no problems but warnings.
    pub fn is_clean(&self) -> bool {
        self.findings.iter().all(|f| !f.is_error())
    }
}

/// The first 10 digits of a commit.
fn short(commit: &str) -> &str {
    &commit[..commit.len().min(10)]
}

/// The key of the first usable record, for messages.
fn first_key(usable: &[(&RecordFile, &measured::Record)]) -> String {
    usable.first().map_or_else(String::new, |(f, _)| f.key.clone())
}

/// Problems inside a record's metrics that no run could write: a count's `k` above its
/// `n`, a `rate` beside them that is not `k / n`, an interval whose bounds are reversed.
fn consistency(value: &Value, path: &str, out: &mut Vec<String>) {
    match value {
        Value::Object(fields) => {
            let k = fields.get("k").and_then(Value::as_u64);
            let n = fields.get("n").and_then(Value::as_u64);
            if let (Some(k), Some(n)) = (k, n) {
                if k > n {
                    out.push(format!("{path} has k = {k} above n = {n}"));
                }
                let rate = fields.get("rate").and_then(Value::as_f64);
                if let Some(rate) = rate.filter(|_| n > 0) {
                    if (rate - k as f64 / n as f64).abs() > 1e-9 {
                        out.push(format!("{path}.rate is {rate}, but k / n is {k}/{n}"));
                    }
                }
            }
            for (key, item) in fields {
                consistency(item, &format!("{path}.{key}"), out);
            }
        }
        Value::Array(items) => {
            if let [Some(lo), Some(hi)] =
                [items.first(), items.get(1)].map(|v| v.and_then(Value::as_f64))
            {
                if items.len() == 2 && lo > hi {
                    out.push(format!(
                        "{path} is an interval [{lo}, {hi}] with its bounds reversed"
                    ));
                }
            }
            for (i, item) in items.iter().enumerate() {
                consistency(item, &format!("{path}[{i}]"), out);
            }
        }
        _ => {}
    }
}

/// The repository's git history, when the root is a git work tree with all of it.
#[derive(Debug, Clone)]
struct Git {
    root: PathBuf,
}

impl Git {
    fn of(root: &Path) -> Option<Git> {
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
        let top = ask(&["rev-parse", "--show-toplevel"])?;
        // Only the repository the root is: a tree copied inside another is not its history.
        let same = Path::new(&top).canonicalize().ok()? == root.canonicalize().ok()?;
        let shallow = ask(&["rev-parse", "--is-shallow-repository"]).as_deref() == Some("true");
        (same && !shallow).then(|| Git { root: root.to_path_buf() })
    }

    /// The text of `path` (relative to the root) at `commit`, if the history has it.
    fn show(&self, commit: &str, path: &str) -> Option<String> {
        if !(commit.len() >= 7 && commit.bytes().all(|b| b.is_ascii_hexdigit())) {
            return None;
        }
        let out = std::process::Command::new("git")
            .args(["show", &format!("{commit}:{path}")])
            .current_dir(&self.root)
            .stdin(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .output()
            .ok()
            .filter(|o| o.status.success())?;
        String::from_utf8(out.stdout).ok()
    }

    fn has_commit(&self, commit: &str) -> bool {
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
