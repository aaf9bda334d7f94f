//! A snapshot of what one chapter shows, read from the working tree: its artifact and
//! every file its prose includes from, split into regions, plus the prose itself.
//!
//! Rendering and checking both start from a snapshot, so they compute fingerprints along
//! one code path. Problems in the chapter's content become [`Finding`]s; only I/O failures
//! are errors.
//!
//! Entry point: [`take`].

use std::collections::{BTreeMap, BTreeSet};
use std::io;
use std::path::{Path, PathBuf};

use crate::chapter::{self, Chapter, ChapterError, PathError, Resolved};
use crate::finding::{Finding, FindingKind};
use crate::prose::{self, DirectiveKind, Prose};
use crate::region::{self, Regions};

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
    /// Every file whose regions were read, by key.
    pub files: BTreeMap<String, SourceFile>,
    /// Keys of files that exist but whose regions could not be read (already reported).
    pub broken: BTreeSet<String>,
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

/// Read `chapter`'s artifact, prose and included files from the tree.
pub fn take(chapter: Chapter) -> Result<Snapshot, SnapshotError> {
    let mut snap = Snapshot {
        chapter,
        artifact: None,
        prose: None,
        expanded: None,
        files: BTreeMap::new(),
        broken: BTreeSet::new(),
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
        let DirectiveKind::IncludeByRegion { file, region } = &directive.kind;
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

    // The data-binding pass; today its context is the chapter's meta.
    let mut context = tera::Context::new();
    context.insert("meta", &snap.chapter.meta);
    match prose.expand(&context) {
        Ok(expanded) => snap.expanded = Some(expanded),
        Err(e) => snap.findings.push(Finding::new(&e.path, e.line, FindingKind::Prose(e.kind))),
    }
    snap.prose = Some(prose);
    Ok(snap)
}

impl Snapshot {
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

    /// Whether the snapshot found no problems.
    pub fn is_clean(&self) -> bool {
        self.findings.is_empty()
    }
}
