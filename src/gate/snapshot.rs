//! A snapshot of what one chapter shows, read from the working tree: its artifact and
//! every file its prose includes from, split into regions, plus the prose itself.
//!
//! Rendering and checking both start from a snapshot, so they compute fingerprints along
//! one code path. Problems in the chapter's content become [`Finding`]s; only I/O failures
//! are errors.
//!
//! Entry point: [`take`].

use crate::located::{FileError, LineError};
use std::collections::{BTreeMap, BTreeSet};
use std::io;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::gate::finding::{Finding, FindingKind};
use crate::gate::rules;
use crate::measurement::code::{self, slash, Inputs};
use crate::measurement::ledger::{self, Ledger, Row};
use crate::measurement::measured::{self, RecordFile};
use crate::page::model::{self as page, Page, PageError};
use crate::prose::bindings::{self, Data};
use crate::prose::coderef;
use crate::prose::document::{self as prose, DirectiveKind, Prose, ProseErrorKind};
use crate::prose::shortcodes::{self, TemplateError, Templates};
use crate::tree::chapter::{self, Chapter, ChapterError, PathError, Resolved};
use crate::tree::python;
use crate::tree::region::{self, Regions};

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
    pub(super) git: Option<Git>,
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
    rules: Result<crate::tree::course::Rules, Finding>,
    /// The ledger.
    ledger: Ledger,
    /// The git history, asked once (it is a process per question).
    pub(super) git: Option<Git>,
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
        experiments: BTreeMap::new(),
        experiment_views: BTreeMap::new(),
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
    let made = Templates::load(&snap.chapter).and_then(|templates| {
        let (tera, loaded) = shortcodes::tera(&snap.chapter, &templates)?;
        Ok((templates, tera, loaded))
    });
    let (templates, mut tera, loaded) = match made {
        Ok(made) => made,
        Err(TemplateError::Io { path, source }) => return Err(SnapshotError::Io { path, source }),
        Err(TemplateError::Unusable { path, message }) => {
            snap.push(path, 1, FindingKind::Prose(ProseErrorKind::Template { message }));
            snap.prose = Some(prose);
            return Ok(snap);
        }
    };
    let rows: Vec<&Row> = snap.rows.iter().collect();
    let data = Data::new(&snap.chapter.meta, &snap.views, &snap.experiment_views, &rows);
    snap.check_prose(&prose, &data, &mut tera, index.as_ref());
    snap.render_sections(&prose, &data, &templates, &tera);
    snap.check_typed_numbers(&prose, &data, &templates, &loaded);
    snap.check_panels(&prose);
    snap.prose = Some(prose);
    Ok(snap)
}

impl Snapshot {
    /// The chapter's records, then each experiment's.
    pub fn all_records(&self) -> impl Iterator<Item = &RecordFile> {
        self.records.iter().chain(self.experiments.values().flatten())
    }

    pub(super) fn push(&mut self, path: impl Into<PathBuf>, line: usize, kind: FindingKind) {
        self.findings.push(Finding::new(path, line, kind));
    }

    /// Read the records, the code now and the ledger rows; check the records against the
    /// code and the rows against the records. Returns the code-reference index of the
    /// artifact (None when it is not Rust or does not parse).
    fn measurements(&mut self, ledger: &Ledger) -> Result<Option<coderef::Index>, SnapshotError> {
        let id = self.id().to_string();
        let dir = self.chapter.dir.clone();
        self.measurable = code::is_measurable(&self.chapter);
        let measured = measured::load_all(&self.chapter).map_err(|source| SnapshotError::Io {
            path: dir.join(measured::MEASURED_DIR),
            source,
        })?;
        (self.records, self.experiments) = (measured.records, measured.experiments);
        for name in measured.undeclared {
            let key = format!("{}/{name}/", measured::MEASURED_DIR);
            self.push(
                dir.join(&key),
                1,
                FindingKind::RecordInvalid {
                    chapter: id.clone(),
                    record: key.clone(),
                    message: format!("it holds records of an experiment `{name}` that meta.yaml does not declare; declare it under `experiments:` or delete {key}"),
                },
            );
        }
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
        }
        // An artifact whose regions cannot be read is reported once, by its own finding.
        let artifact_broken = self.artifact.as_ref().is_some_and(|k| self.broken.contains(k));
        if self.measurable && !artifact_broken {
            let text =
                self.artifact.as_ref().and_then(|k| self.files.get(k)).map(|f| f.text.as_str());
            match code::inputs_given(&self.chapter, text) {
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
        if let Some(tree) = &file.python {
            let path = slash(&file.resolved.repo_path);
            return Ok(Some(coderef::Index::build_python(&path, &file.text, tree)));
        }
        if file.resolved.abs.extension().is_none_or(|e| e != "rs") {
            return Ok(None);
        }
        let read = |path: &Path| {
            std::fs::read_to_string(path)
                .map_err(|source| SnapshotError::Io { path: path.to_path_buf(), source })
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

    /// Read one file's regions, recording it as parsed or broken.
    fn read_file(&mut self, resolved: Resolved) -> Result<(), SnapshotError> {
        let bytes = std::fs::read(&resolved.abs)
            .map_err(|source| SnapshotError::Io { path: resolved.repo_path.clone(), source })?;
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

/// The repository's git history, when the root is a git work tree with all of it.
#[derive(Debug, Clone)]
pub(super) struct Git {
    root: PathBuf,
}

impl Git {
    pub(super) fn of(root: &Path) -> Option<Git> {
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
    pub(super) fn show(&self, commit: &str, path: &str) -> Option<String> {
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

    pub(super) fn has_commit(&self, commit: &str) -> bool {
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
