//! The code fingerprint: are the measured numbers still from this code?
//!
//! Everything a measurement's build read is hashed ([`crate::measurement::compiled`] finds it): the
//! artifact, every source of the module trees and includes of the packages it builds,
//! their build scripts, each as the sha256 of its **token stream** — comments, doc
//! comments and formatting dropped, so a comment edit or `cargo fmt` leaves it unchanged,
//! while a changed literal, operator or identifier changes it; included data files by
//! their bytes; the build configuration (manifests, workspace, cargo config) by its
//! canonical form; every package the artifact builds by version and checksum (the
//! closure in `Cargo.lock`); and the run's configuration. The region hashes are what let
//! the gate name the part of the file that changed.
//!
//! Entry points: [`inputs`] (what the code is now) and [`Inputs::fingerprint`] (the
//! fingerprint of a run of it with a given configuration); [`token_hash`] hashes one
//! source text.

use crate::located::LineError;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use proc_macro2::{Delimiter, Spacing, TokenStream, TokenTree};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::measurement::cargo::{self, cargo_error, CodeError, Manifest};
use crate::measurement::compiled;
use crate::measurement::pyimports;
use crate::paths::{join_normal, slash};
use crate::tree::chapter::{Chapter, MeasureSpec};
use crate::tree::fingerprint::Fingerprint;
use crate::tree::python;
use crate::tree::region;

/// A chapter's package manifest, in its directory.
pub const MANIFEST: &str = "Cargo.toml";

/// The code fingerprint as a measured record stores it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CodeFingerprint {
    /// sha256 over everything below.
    pub fingerprint: String,
    /// Source file (relative to the repository root) → sha256 of its tokens (Rust) or
    /// bytes (anything else).
    pub files: BTreeMap<String, String>,
    /// Region of the artifact → sha256 of its tokens.
    pub regions: BTreeMap<String, String>,
    /// Package → version, for every package the artifact builds.
    pub dependencies: BTreeMap<String, String>,
    /// sha256 of the run's configuration (see [`crate::measurement::measured::config_hash`]).
    pub config: String,
}

/// What the code is now: everything of the fingerprint except the configuration.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Inputs {
    /// The artifact's package (`[package] name` of the chapter's `Cargo.toml`; the
    /// chapter id for a `measure: command` chapter).
    pub package: String,
    /// The binary built from the artifact (empty for a `measure: command` chapter).
    pub bin: String,
    /// The argv of a `measure: command` chapter (None: a cargo binary, built and run
    /// with `--seed N --out DIR`).
    pub command: Option<Vec<String>>,
    /// The artifact, relative to the repository root.
    pub artifact: String,
    /// As [`CodeFingerprint::files`].
    pub files: BTreeMap<String, String>,
    /// The sources of `files` the module walk found, other than the artifact: each is
    /// either read by the build or [`UNREAD`].
    pub walked: BTreeSet<String>,
    /// As [`CodeFingerprint::regions`].
    pub regions: BTreeMap<String, String>,
    /// 1-based line of each region's start marker in the artifact.
    pub region_lines: BTreeMap<String, usize>,
    /// As [`CodeFingerprint::dependencies`].
    pub dependencies: BTreeMap<String, String>,
    /// Every file and directory the inputs came from, relative to the root (for the
    /// record's dirty flag).
    pub paths: Vec<String>,
    /// The text of `Cargo.lock` (to point at a dependency's line).
    pub lock_text: String,
    /// The text of every Rust source in `files`, as it was read to be hashed (for the
    /// prose's symbol index, so no source is read twice).
    pub sources: BTreeMap<String, String>,
    /// A `measure:` chapter's Python imports, followed (empty for a Rust chapter).
    pub imports: pyimports::Walked,
}

/// One difference between a recorded fingerprint and the code now.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Change {
    /// A source file's hash differs, or the file was added or removed.
    File {
        /// Relative to the repository root.
        path: String,
        /// What happened to it.
        what: &'static str,
    },
    /// A region of the artifact differs, or was added or removed.
    Region {
        /// The region.
        name: String,
        /// What happened to it.
        what: &'static str,
    },
    /// A dependency's version differs, or it was added or removed.
    Dependency {
        /// The package.
        name: String,
        /// Its recorded version.
        was: Option<String>,
        /// Its version now.
        now: Option<String>,
    },
}

impl std::fmt::Display for Change {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Change::File { path, what } => write!(f, "`{path}` {what}"),
            Change::Region { name, what } => write!(f, "region `{name}` {what}"),
            Change::Dependency { name, was, now } => {
                // "1.0.2 <checksum>, 2.0.1 <checksum>" → "1.0.2, 2.0.1"
                let versions = |v: &Option<String>| match v {
                    None => "none".to_string(),
                    Some(v) => v
                        .split(", ")
                        .map(|one| one.split(' ').next().unwrap_or(one))
                        .collect::<Vec<_>>()
                        .join(", "),
                };
                let (a, b) = (versions(was), versions(now));
                if a == b {
                    write!(f, "{name} {a}: its source changed (checksum or git commit)")
                } else {
                    write!(f, "{name} {a} → {b}")
                }
            }
        }
    }
}

/// Compare two maps of hashes: what changed, was added, was removed.
fn map_changes<'a>(
    was: &'a BTreeMap<String, String>,
    now: &'a BTreeMap<String, String>,
) -> impl Iterator<Item = (&'a str, &'static str)> {
    let keys: BTreeSet<&String> = was.keys().chain(now.keys()).collect();
    keys.into_iter().filter_map(move |k| match (was.get(k), now.get(k)) {
        (Some(a), Some(b)) if a == b => None,
        (Some(_), Some(_)) => Some((k.as_str(), "changed")),
        (None, Some(_)) => Some((k.as_str(), "is new")),
        (Some(_), None) => Some((k.as_str(), "is gone")),
        (None, None) => None,
    })
}

impl CodeFingerprint {
    /// Everything that differs between this (recorded) fingerprint and `now`, regions
    /// first, then files, then dependencies. The configuration is compared elsewhere.
    pub fn changes(&self, now: &CodeFingerprint) -> Vec<Change> {
        let mut out: Vec<Change> = map_changes(&self.regions, &now.regions)
            .map(|(name, what)| Change::Region { name: name.to_string(), what })
            .collect();
        out.extend(
            map_changes(&self.files, &now.files)
                .map(|(path, what)| Change::File { path: path.to_string(), what }),
        );
        let names: BTreeSet<&String> =
            self.dependencies.keys().chain(now.dependencies.keys()).collect();
        for name in names {
            let (was, is) = (self.dependencies.get(name), now.dependencies.get(name));
            if was != is {
                out.push(Change::Dependency {
                    name: name.clone(),
                    was: was.cloned(),
                    now: is.cloned(),
                });
            }
        }
        out
    }
}

impl Inputs {
    /// The fingerprint of a run of this code with the configuration whose hash is
    /// `config`.
    pub fn fingerprint(&self, config: &str) -> CodeFingerprint {
        let mut h = Sha256::new();
        let mut line = |s: String| {
            h.update(s.as_bytes());
            h.update(b"\n");
        };
        line("chapterkit code fingerprint v1".to_string());
        for (k, v) in &self.files {
            line(format!("file {k} {v}"));
        }
        for (k, v) in &self.regions {
            line(format!("region {k} {v}"));
        }
        for (k, v) in &self.dependencies {
            line(format!("dependency {k} {v}"));
        }
        line(format!("config {config}"));
        let digest: [u8; 32] = h.finalize().into();
        CodeFingerprint {
            fingerprint: Fingerprint::from_digest(digest).hex(),
            files: self.files.clone(),
            regions: self.regions.clone(),
            dependencies: self.dependencies.clone(),
            config: config.to_string(),
        }
    }

    /// Where to point at a change: (file relative to the root, 1-based line).
    pub fn location(&self, change: &Change) -> (String, usize) {
        match change {
            Change::Region { name, .. } => {
                (self.artifact.clone(), self.region_lines.get(name).copied().unwrap_or(1))
            }
            Change::File { path, what } if *what != "is gone" => {
                (path.split('#').next().unwrap_or(path).to_string(), 1)
            }
            Change::File { .. } => (self.artifact.clone(), 1),
            Change::Dependency { name, now, .. } => {
                let line = now
                    .as_deref()
                    .and_then(|v| v.split(", ").next())
                    .and_then(|v| v.split(' ').next())
                    .map_or(1, |v| cargo::Lockfile::line_of(&self.lock_text, name, v));
                ("Cargo.lock".to_string(), line)
            }
        }
    }
}

/// Whether `chapter` is measured: its meta.yaml declares `measure:`, or its directory
/// holds a `Cargo.toml` (its artifact is a cargo binary that `cargo xtask measure` can
/// build and run).
pub fn is_measurable(chapter: &Chapter) -> bool {
    chapter.meta.measure.is_some() || chapter.abs_dir().join(MANIFEST).is_file()
}

/// The hash of a source of the measurement, by its language: Rust and Python by their
/// tokens (comments and layout dropped), anything else by its bytes.
pub fn source_hash(rel: &Path, bytes: &[u8]) -> Result<String, CodeError> {
    let ext = rel.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext != "rs" && ext != "py" {
        return Ok(Fingerprint::of(bytes).hex());
    }
    let text =
        std::str::from_utf8(bytes).map_err(|_| CodeError::at(rel, 1, "the source is not UTF-8"))?;
    if ext == "rs" {
        return rust_hash(rel, text);
    }
    python::token_hash(text).map(|f| f.hex()).map_err(|LineError { line, message }| {
        CodeError::at(
            rel,
            line,
            format!("cannot read its tokens: {message}; fix the Python syntax"),
        )
    })
}

/// A region's hash, by the language of its file (see [`source_hash`]).
fn region_hash(rel: &Path, r: &region::Region) -> Result<String, CodeError> {
    source_hash(rel, r.text.as_bytes()).map_err(|e| CodeError {
        path: e.path,
        line: r.start_line + e.line,
        message: e.message,
    })
}

/// The files of the repository at `root` that `pattern` (a glob written relative to the
/// chapter directory `dir`, which may climb out of it with `..` but not out of the
/// repository) matches, relative to the root, sorted. Symlinks are followed (a source is
/// hashed by its target's bytes); one that leads out of the repository is an error, as
/// are the repository's `.git` and `target` directories, which are never walked.
fn glob_files(
    root: &Path,
    dir: &Path,
    pattern: &str,
    at: (&Path, usize),
) -> Result<Vec<PathBuf>, CodeError> {
    let (meta_path, line) = at;
    let error = |message: String| CodeError::at(meta_path, line, message);
    if pattern.starts_with('/') || Path::new(pattern).has_root() {
        return Err(error(format!(
            "measure.sources `{pattern}` is an absolute path; write it relative to the chapter directory"
        )));
    }
    // The pattern relative to the root, `..` resolved by its text.
    let mut parts: Vec<String> =
        dir.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect();
    for part in pattern.split('/') {
        match part {
            "" | "." => {}
            ".." => {
                if parts.pop().is_none() {
                    return Err(error(format!(
                        "measure.sources `{pattern}` leaves the repository; name files inside it"
                    )));
                }
            }
            other => parts.push(other.to_string()),
        }
    }
    let full = parts.join("/");
    let glob = globset::Glob::new(&full)
        .map_err(|e| error(format!("measure.sources `{pattern}`: {e}; fix the glob")))?
        .compile_matcher();
    let literal = parts.iter().take_while(|p| !p.contains(['*', '?', '[', '{'])).count();
    let base: PathBuf = parts[..literal.min(parts.len().saturating_sub(1))].iter().collect();
    let real_root = root.canonicalize().unwrap_or_else(|_| root.to_path_buf());
    let mut out = Vec::new();
    if !root.join(&base).is_dir() {
        return Ok(out);
    }
    let walker = walkdir::WalkDir::new(root.join(&base))
        .follow_links(true)
        .sort_by_file_name()
        .into_iter()
        .filter_entry(|e| {
            e.depth() == 0 || !matches!(e.file_name().to_str(), Some(".git" | "target"))
        });
    for entry in walker {
        let entry = entry.map_err(|e| {
            error(format!("measure.sources `{pattern}`: cannot list the files it names ({e})"))
        })?;
        let Ok(rel) = entry.path().strip_prefix(root) else { continue };
        if !entry.file_type().is_file() || !glob.is_match(rel) {
            continue;
        }
        let real = entry.path().canonicalize().unwrap_or_else(|_| entry.path().to_path_buf());
        if !real.starts_with(&real_root) {
            return Err(CodeError::at(
                rel,
                1,
                format!(
                    "it is a source of the measurement (measure.sources `{pattern}`) and a symlink to {}, outside the repository; copy the file into the repository",
                    real.display()
                ),
            ));
        }
        out.push(rel.to_path_buf());
    }
    Ok(out)
}

/// What the code of a `measure: command` chapter is now: the artifact, every file its
/// `sources` globs match (anywhere in the repository), every file of the repository a
/// Python artifact's or source's imports bring in (followed transitively), the
/// artifact's regions, and the measure spec itself.
fn command_inputs(chapter: &Chapter, spec: &MeasureSpec) -> Result<Inputs, CodeError> {
    let root = &chapter.root;
    let meta_path = chapter.meta_path();
    let line = chapter.meta_line("measure");
    let artifact_rel = join_normal(&chapter.dir, &chapter.meta.artifact)
        .ok_or_else(|| CodeError::at(&meta_path, 1, "the artifact path leaves the repository"))?;
    let artifact = slash(&artifact_rel);
    if !root.join(&artifact_rel).is_file() {
        return Err(CodeError::at(
            &artifact_rel,
            1,
            "the artifact does not exist; fix `artifact` in meta.yaml",
        ));
    }
    let mut declared: BTreeSet<PathBuf> = BTreeSet::new();
    declared.insert(artifact_rel.clone());
    for pattern in &spec.sources {
        declared.extend(glob_files(root, &chapter.dir, pattern, (&meta_path, line))?);
    }
    // The Python files' imports, followed: absolute ones from the script's directory and
    // each directory above it up to the root (a chapter that puts its course's root on
    // `sys.path` imports its shared helpers from there).
    let starts: Vec<PathBuf> =
        declared.iter().filter(|p| p.extension().is_some_and(|e| e == "py")).cloned().collect();
    let mut search = Vec::new();
    let mut dir = artifact_rel.parent().map(Path::to_path_buf);
    while let Some(d) = dir {
        dir = d.parent().map(Path::to_path_buf);
        search.push(d);
    }
    let imports = pyimports::walk(root, &starts, &search)?;
    let mut files = BTreeMap::new();
    let mut paths = vec![slash(&meta_path)];
    let mut walked = BTreeSet::new();
    for rel in &declared {
        let bytes = std::fs::read(root.join(rel))
            .map_err(|e| CodeError::at(rel, 1, format!("cannot read it ({e})")))?;
        files.insert(slash(rel), source_hash(rel, &bytes)?);
        paths.push(slash(rel));
    }
    for (rel, text) in &imports.files {
        if files.contains_key(rel) {
            continue;
        }
        files.insert(rel.clone(), source_hash(Path::new(rel), text.as_bytes())?);
        walked.insert(rel.clone());
        paths.push(rel.clone());
    }
    let text = std::fs::read(root.join(&artifact_rel))
        .map_err(|e| CodeError::at(&artifact_rel, 1, format!("cannot read it ({e})")))?;
    let parsed = region::parse(&artifact_rel, &text)
        .map_err(|e| CodeError::at(&artifact_rel, e.line, e.kind.to_string()))?;
    let mut regions = BTreeMap::new();
    let mut region_lines = BTreeMap::new();
    for r in &parsed.regions {
        regions.insert(r.name.clone(), region_hash(&artifact_rel, r)?);
        region_lines.insert(r.name.clone(), r.start_line);
    }
    // The command and the globs are part of what was measured (the versions the chapter
    // declares are checked against the records' own, not hashed).
    let measured_spec = MeasureSpec { versions: BTreeMap::new(), ..spec.clone() };
    let spec_text = serde_json::to_string(&measured_spec).unwrap_or_default();
    files.insert(format!("{}#measure", slash(&meta_path)), Fingerprint::of(spec_text).hex());
    paths.sort();
    paths.dedup();
    Ok(Inputs {
        package: chapter.id().to_string(),
        bin: String::new(),
        command: Some(spec.command.clone()),
        artifact,
        files,
        regions,
        region_lines,
        dependencies: BTreeMap::new(),
        walked,
        paths,
        lock_text: String::new(),
        sources: BTreeMap::new(),
        imports,
    })
}

/// sha256 of the token stream of Rust source `text`, with comments, doc comments
/// (`#[doc = ...]` attributes) and whitespace dropped. An error gives the 1-based line
/// of a lexing problem (an unclosed delimiter or string).
pub fn token_hash(text: &str) -> Result<Fingerprint, LineError> {
    lex(text, |_| ()).map(|(hash, ())| hash)
}

/// Lex Rust source `text` once, on the parse stack: its [`token_hash`], and what `also`
/// makes of its tokens.
pub fn lex<T: Send>(
    text: &str,
    also: impl FnOnce(TokenStream) -> T + Send,
) -> Result<(Fingerprint, T), LineError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // A shebang line is not a token.
    let text = match text.strip_prefix("#!") {
        Some(rest) if !rest.trim_start().starts_with('[') => {
            &text[text.find('\n').map_or(text.len(), |i| i)..]
        }
        _ => text,
    };
    // `encode` recurses once per nested group; the thread's span map dies with it.
    crate::nesting::on_parse_stack(|| {
        let stream = text
            .parse::<TokenStream>()
            .map_err(|e| LineError::at(e.span().start().line.max(1), e.to_string()))?;
        crate::nesting::stream_depth(stream.clone()).map_err(|deep| {
            LineError::at(
                deep.line,
                region::RegionErrorKind::TooDeep { limit: deep.limit }.to_string(),
            )
        })?;
        let mut h = Sha256::new();
        encode(stream.clone(), &mut h);
        let digest: [u8; 32] = h.finalize().into();
        Ok((Fingerprint::from_digest(digest), also(stream)))
    })
}

/// The 1-based line in `now` of the first token that differs from `was` (comments and
/// layout do not count), for a Rust or Python source; None when the tokens are equal or
/// cannot be read.
pub fn first_changed_line(path: &str, was: &str, now: &str) -> Option<usize> {
    let tokens = |text: &str| -> Option<Vec<(String, usize)>> {
        if path.ends_with(".py") {
            return python::tokens(text).ok();
        }
        if !path.ends_with(".rs") {
            return None;
        }
        lex(text, |stream| {
            let mut out = Vec::new();
            flatten(stream, &mut out);
            out
        })
        .ok()
        .map(|(_, t)| t)
    };
    let (was, now) = (tokens(was)?, tokens(now)?);
    let first = was.iter().zip(&now).position(|(a, b)| a.0 != b.0);
    match first {
        Some(i) => Some(now[i].1),
        // One is a prefix of the other: the change is where the shorter ends.
        None if was.len() != now.len() => now.get(was.len()).or(now.last()).map(|t| t.1),
        None => None,
    }
}

/// The leaves of a token stream, in order, each with its line; doc comments dropped, as
/// [`encode`] drops them.
fn flatten(stream: TokenStream, out: &mut Vec<(String, usize)>) {
    let tokens: Vec<TokenTree> = stream.into_iter().collect();
    let mut i = 0;
    while i < tokens.len() {
        if let Some(skip) = doc_attribute(&tokens[i..]) {
            i += skip;
            continue;
        }
        let line = tokens[i].span().start().line;
        match &tokens[i] {
            TokenTree::Group(g) => {
                out.push((format!("{:?}(", g.delimiter()), line));
                flatten(g.stream(), out);
                out.push((format!("{:?})", g.delimiter()), g.span_close().start().line));
            }
            other => out.push((other.to_string(), line)),
        }
        i += 1;
    }
}

/// Rust's multi-character punctuation without `<` and `>`, longest first: a run of joint
/// punctuation is split into these greedily, so `a+-b` and `a + -b` hash alike while
/// `&&` and `& &` do not. `<` and `>` always stand alone (`Vec<Vec<u8>>` closes two
/// generics; no valid program tells `>>` from `> >` otherwise).
const OPERATORS: [&str; 16] = [
    "...", "..=", "::", "==", "!=", "&&", "||", "+=", "-=", "*=", "/=", "%=", "^=", "&=", "|=",
    "..",
];

fn encode(stream: TokenStream, h: &mut Sha256) {
    let tokens: Vec<TokenTree> = stream.into_iter().collect();
    let mut i = 0;
    let mut run = String::new();
    let flush = |run: &mut String, h: &mut Sha256| {
        let mut rest = run.as_str();
        while !rest.is_empty() {
            let op = OPERATORS.iter().find(|op| rest.starts_with(**op)).copied();
            let len = op.map_or_else(|| rest.chars().next().map_or(1, char::len_utf8), str::len);
            h.update(b"p");
            h.update(&rest.as_bytes()[..len]);
            h.update([0]);
            rest = &rest[len..];
        }
        run.clear();
    };
    while i < tokens.len() {
        if let Some(skip) = doc_attribute(&tokens[i..]) {
            flush(&mut run, h);
            i += skip;
            continue;
        }
        match &tokens[i] {
            TokenTree::Punct(p) if matches!(p.as_char(), '<' | '>') => {
                flush(&mut run, h);
                h.update([b'p', p.as_char() as u8, 0]);
            }
            TokenTree::Punct(p) => {
                run.push(p.as_char());
                if p.spacing() == Spacing::Alone {
                    flush(&mut run, h);
                }
            }
            other => {
                flush(&mut run, h);
                match other {
                    TokenTree::Ident(ident) => {
                        h.update(b"i");
                        h.update(ident.to_string().as_bytes());
                        h.update([0]);
                    }
                    TokenTree::Literal(lit) => {
                        h.update(b"l");
                        h.update(lit.to_string().as_bytes());
                        h.update([0]);
                    }
                    TokenTree::Group(group) => {
                        let (open, close) = match group.delimiter() {
                            Delimiter::Parenthesis => (b'(', b')'),
                            Delimiter::Brace => (b'{', b'}'),
                            Delimiter::Bracket => (b'[', b']'),
                            Delimiter::None => (b'<', b'>'),
                        };
                        h.update([b'g', open]);
                        encode(group.stream(), h);
                        h.update([b'g', close]);
                    }
                    TokenTree::Punct(_) => {}
                }
            }
        }
        i += 1;
    }
    flush(&mut run, h);
}

/// If `tokens` start with a doc comment in token form (`#[doc = "..."]` or
/// `#![doc = "..."]`), how many tokens it spans.
fn doc_attribute(tokens: &[TokenTree]) -> Option<usize> {
    let TokenTree::Punct(hash) = tokens.first()? else { return None };
    if hash.as_char() != '#' {
        return None;
    }
    let (bang, at) = match tokens.get(1)? {
        TokenTree::Punct(p) if p.as_char() == '!' => (true, 2),
        _ => (false, 1),
    };
    let TokenTree::Group(group) = tokens.get(at)? else { return None };
    if group.delimiter() != Delimiter::Bracket {
        return None;
    }
    let inner: Vec<TokenTree> = group.stream().into_iter().take(3).collect();
    match inner.as_slice() {
        [TokenTree::Ident(doc), TokenTree::Punct(eq), TokenTree::Literal(_)]
            if doc == "doc" && eq.as_char() == '=' =>
        {
            Some(if bang { 3 } else { 2 })
        }
        _ => None,
    }
}

/// The chapter's manifest and the binary built from its artifact.
pub fn package(chapter: &Chapter) -> Result<(Manifest, String), CodeError> {
    let rel = chapter.dir.join(MANIFEST);
    let manifest =
        cargo::manifest(&chapter.root.join(&rel)).map_err(|e| cargo_error(&chapter.root, e))?;
    let artifact = Path::new(&chapter.meta.artifact);
    let artifact = join_normal(Path::new(""), &chapter.meta.artifact)
        .unwrap_or_else(|| artifact.to_path_buf());
    let bin = manifest
        .bins
        .iter()
        .find(|(_, p)| join_normal(Path::new(""), p).as_deref() == Some(artifact.as_path()))
        .map(|(name, _)| name.clone())
        .or_else(|| (artifact == Path::new("src/main.rs")).then(|| manifest.name.clone()));
    let Some(bin) = bin else {
        return Err(CodeError::at(
            rel,
            1,
            format!(
                "no `[[bin]]` builds the artifact `{}`; add `[[bin]] name = \"...\" path = \"{}\"`",
                chapter.meta.artifact, chapter.meta.artifact
            ),
        ));
    };
    Ok((manifest, bin))
}

/// What the code of `chapter` is now. The chapter must be measurable
/// ([`is_measurable`]). For a Rust chapter, everything [`compiled::walk`] finds the build
/// reads; [`Inputs::with_build_reads`] then narrows it to what a real build read.
pub fn inputs(chapter: &Chapter) -> Result<Inputs, CodeError> {
    inputs_given(chapter, None)
}

/// [`inputs`], with the artifact's text when the caller has already read it (a Rust
/// artifact is then not read again).
pub fn inputs_given(chapter: &Chapter, artifact_text: Option<&str>) -> Result<Inputs, CodeError> {
    if let Some(spec) = &chapter.meta.measure {
        return command_inputs(chapter, spec);
    }
    let root = &chapter.root;
    let (manifest, bin) = package(chapter)?;
    let artifact_rel = join_normal(&chapter.dir, &chapter.meta.artifact).ok_or_else(|| {
        CodeError::at(chapter.meta_path(), 1, "the artifact path leaves the repository")
    })?;
    let artifact = slash(&artifact_rel);

    // Dependency versions come from the workspace's Cargo.lock.
    let (lock, lock_text) = workspace_lock(root)?;
    if lock.find(&manifest.name).is_none() {
        return Err(CodeError::at(
            "Cargo.lock",
            1,
            format!(
                "package `{}` is not in Cargo.lock; add the chapter to the workspace and run `cargo build`",
                manifest.name
            ),
        ));
    }

    let Compiled { files, walked, sources, dependencies } =
        compiled_files(root, &chapter.dir, &manifest, (&artifact_rel, artifact_text), &lock)?;
    let text = sources.get(&artifact).ok_or_else(|| {
        CodeError::at(&artifact_rel, 1, "the artifact is not the crate root of its `[[bin]]`")
    })?;

    // The artifact's regions, by their tokens.
    let regions_parsed = region::parse(&artifact_rel, text.as_bytes())
        .map_err(|e| CodeError::at(&artifact_rel, e.line, e.kind.to_string()))?;
    let mut regions = BTreeMap::new();
    let mut region_lines = BTreeMap::new();
    for r in &regions_parsed.regions {
        let hash = token_hash(&r.text).map_err(|LineError { line, message }| {
            CodeError::at(&artifact_rel, r.start_line + line, message)
        })?;
        regions.insert(r.name.clone(), hash.hex());
        region_lines.insert(r.name.clone(), r.start_line);
    }

    // The files whose uncommitted changes make a record dirty: exactly the inputs.
    let mut paths = vec!["Cargo.lock".to_string()];
    paths.extend(files.keys().filter_map(|k| k.split('#').next()).map(str::to_string));
    paths.sort();
    paths.dedup();

    Ok(Inputs {
        package: manifest.name,
        bin,
        command: None,
        artifact,
        files,
        walked,
        regions,
        region_lines,
        dependencies,
        paths,
        lock_text,
        sources,
        imports: pyimports::Walked::default(),
    })
}

/// The workspace's `Cargo.lock` under `root`, parsed, and its text.
pub fn workspace_lock(root: &Path) -> Result<(cargo::Lockfile, String), CodeError> {
    let text = std::fs::read_to_string(root.join("Cargo.lock")).map_err(|e| {
        CodeError::at(
            "Cargo.lock",
            1,
            format!("cannot read it ({e}); run `cargo generate-lockfile` at the repository root"),
        )
    })?;
    let lock =
        cargo::parse_lockfile(Path::new("Cargo.lock"), &text).map_err(|e| cargo_error(root, e))?;
    Ok((lock, text))
}

/// What a build of the package `manifest` (at `package_dir`) with the crate root
/// `crate_root` compiles, each source read and lexed once: see [`compiled_files`].
pub struct Compiled {
    /// As [`CodeFingerprint::files`]: every source, included file, build script and
    /// build configuration entry, hashed.
    pub files: BTreeMap<String, String>,
    /// The walked sources other than the crate root.
    pub walked: BTreeSet<String>,
    /// The text of every Rust source hashed (crate root and build scripts included).
    pub sources: BTreeMap<String, String>,
    /// As [`CodeFingerprint::dependencies`]: every package the build compiles, by its
    /// version and checksum (or source).
    pub dependencies: BTreeMap<String, String>,
}

/// Hash everything [`compiled::walk`] finds a build of `manifest`'s package reads, with
/// the crate root `crate_root` (and its text, when the caller has read it already), and
/// its dependencies from `lock`. The one way the tool fingerprints a Rust build: a
/// measured binary's and a demo's.
pub fn compiled_files(
    root: &Path,
    package_dir: &Path,
    manifest: &Manifest,
    (crate_root, known): (&Path, Option<&str>),
    lock: &cargo::Lockfile,
) -> Result<Compiled, CodeError> {
    // Every source the build reads, each read and lexed once: hashed, and scanned for
    // the modules and files it brings in.
    let mut files = BTreeMap::new();
    let mut sources = BTreeMap::new();
    let closure = |direct: &BTreeMap<String, BTreeSet<String>>| {
        lock.closure(&manifest.name, |name| direct.get(name).cloned())
            .into_keys()
            .collect::<BTreeSet<String>>()
    };
    let set =
        compiled::walk(root, package_dir, manifest, crate_root, closure, |file, dir, file_dir| {
            let text = match known {
                Some(text) if file == crate_root => text.to_string(),
                _ => read_text(root, file)?,
            };
            let (hash, references) =
                lex(&text, |stream| compiled::references(stream, dir, file_dir)).map_err(
                    |LineError { line, message }| {
                        CodeError::at(
                            file,
                            line,
                            format!("cannot read its tokens: {message}; fix the Rust syntax"),
                        )
                    },
                )?;
            files.insert(slash(file), hash.hex());
            sources.insert(slash(file), text);
            Ok(references)
        })?;
    let mut walked = BTreeSet::new();
    for (file, origin) in &set.sources {
        if let compiled::Origin::Include { rust: false, .. } = origin {
            let bytes = std::fs::read(root.join(file))
                .map_err(|e| CodeError::at(file, 1, format!("cannot read it ({e})")))?;
            files.insert(slash(file), Fingerprint::of(&bytes).hex());
        }
        if file != crate_root {
            walked.insert(slash(file));
        }
    }
    for script in &set.build_scripts {
        let text = read_text(root, script)?;
        files.insert(slash(script), rust_hash(script, &text)?);
        sources.insert(slash(script), text);
    }
    files.extend(set.config.clone());
    // Registry packages by version and checksum, git packages by their source (which
    // names the commit); path packages are covered by their files.
    let versions = lock.closure(&manifest.name, |name| set.direct.get(name).cloned());
    let mut dependencies = BTreeMap::new();
    for (name, joined) in versions {
        let described: Vec<String> = joined
            .split(", ")
            .map(|v| {
                let pkg = lock.packages.iter().find(|p| p.name == name && p.version == v);
                match pkg.and_then(|p| p.checksum.clone().or_else(|| p.source.clone())) {
                    Some(id) => format!("{v} {id}"),
                    None => v.to_string(),
                }
            })
            .collect();
        dependencies.insert(name, described.join(", "));
    }
    Ok(Compiled { files, walked, sources, dependencies })
}

/// The value [`CodeFingerprint::files`] holds for a source the module walk finds but the
/// build did not read (a module behind a `cfg` that was off): it is listed, not hashed.
pub const UNREAD: &str = "not read by the build";

impl Inputs {
    /// These inputs as a build that read exactly `read` (paths relative to the root, from
    /// its dep-info) saw them: walked sources it did not read are [`UNREAD`], and files it
    /// read that the walk did not find (an `include_str!` of a computed path, a build
    /// script's inputs) are hashed too.
    pub fn with_build_reads(
        mut self,
        root: &Path,
        read: &BTreeSet<String>,
    ) -> Result<Inputs, CodeError> {
        for f in &self.walked {
            if !read.contains(f) {
                self.files.insert(f.clone(), UNREAD.to_string());
            }
        }
        for f in read {
            if self.files.contains_key(f) || !root.join(f).is_file() {
                continue;
            }
            let bytes = std::fs::read(root.join(f))
                .map_err(|e| CodeError::at(f, 1, format!("cannot read it ({e})")))?;
            self.files.insert(f.clone(), source_hash(Path::new(f), &bytes)?);
            self.paths.push(f.clone());
        }
        Ok(self)
    }

    /// These inputs as the build that made `recorded` would see them now: what it read
    /// it reads again, what it did not read it still does not, and a source the walk
    /// finds that it never saw is new.
    /// For a `measure:` command, the interpreter and packages are the recorded ones (the
    /// tree does not say which are installed; the chapter's declared versions are
    /// checked against them on their own).
    pub fn as_recorded(
        mut self,
        root: &Path,
        recorded: &CodeFingerprint,
    ) -> Result<Inputs, CodeError> {
        if self.command.is_some() {
            self.dependencies = recorded.dependencies.clone();
        }
        let unread = |f: &String| recorded.files.get(f).is_some_and(|h| h == UNREAD);
        let mut read: BTreeSet<String> =
            self.walked.iter().filter(|f| !unread(f)).cloned().collect();
        read.extend(
            recorded
                .files
                .iter()
                .filter(|(k, v)| *v != UNREAD && !k.contains('#'))
                .map(|(k, _)| k.clone()),
        );
        self.with_build_reads(root, &read)
    }
}

fn read_text(root: &Path, rel: &Path) -> Result<String, CodeError> {
    let bytes = std::fs::read(root.join(rel))
        .map_err(|e| CodeError::at(rel, 1, format!("cannot read it ({e})")))?;
    String::from_utf8(bytes).map_err(|_| CodeError::at(rel, 1, "the source is not UTF-8"))
}

fn rust_hash(rel: &Path, text: &str) -> Result<String, CodeError> {
    token_hash(text).map(|f| f.hex()).map_err(|LineError { line, message }| {
        CodeError::at(rel, line, format!("cannot read its tokens: {message}; fix the Rust syntax"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn h(text: &str) -> String {
        token_hash(text).unwrap().hex()
    }

    const BASE: &str = "/// Doc.\nfn f(a: u32) -> u32 {\n    // why\n    a + 1\n}\n";

    #[test]
    fn comments_docs_and_formatting_do_not_count() {
        let base = h(BASE);
        assert_eq!(base, h("fn f(a:u32)->u32{a+1}"));
        assert_eq!(base, h("/** Other doc. */\nfn f(a: u32) -> u32 { /* c */ a + 1 }\n"));
        assert_eq!(base, h("//! Inner doc.\n#![doc = \"more\"]\nfn f(a: u32) -> u32 { a + 1 }"));
        assert_eq!(h("let x = a+-b;"), h("let x = a + -b;"));
        assert_eq!(h("Vec<Vec<u8>>"), h("Vec<Vec<u8> >"));
    }

    #[test]
    fn literals_operators_and_identifiers_count() {
        let base = h(BASE);
        assert_ne!(base, h("fn f(a: u32) -> u32 { a + 2 }"));
        assert_ne!(base, h("fn f(a: u32) -> u32 { a - 1 }"));
        assert_ne!(base, h("fn g(a: u32) -> u32 { a + 1 }"));
        assert_ne!(h("x && y"), h("x & &y"));
        assert_ne!(h("#[doc(hidden)] fn f() {}"), h("fn f() {}"));
        assert_ne!(h("let s = \"a\";"), h("let s = \"b\";"));
    }

    #[test]
    fn lexing_errors_name_the_line() {
        let LineError { line, .. } =
            token_hash("fn f() {\n    let s = 1;\n    (\n}\n").unwrap_err();
        assert!((1..=4).contains(&line), "{line}");
    }

    #[test]
    fn changes_are_listed_regions_first() {
        let inputs = |file: &str, region: &str, dep: &str| Inputs {
            package: "p".into(),
            bin: "p".into(),
            command: None,
            artifact: "a.rs".into(),
            files: [("a.rs".to_string(), file.to_string())].into(),
            regions: [("loop".to_string(), region.to_string())].into(),
            region_lines: [("loop".to_string(), 7)].into(),
            dependencies: [("rand".to_string(), dep.to_string())].into(),
            walked: BTreeSet::new(),
            paths: vec![],
            lock_text: String::new(),
            sources: BTreeMap::new(),
            imports: pyimports::Walked::default(),
        };
        let was = inputs("1", "1", "0.8.5").fingerprint("c");
        let now_inputs = inputs("2", "2", "0.8.6");
        let now = now_inputs.fingerprint("c");
        assert_ne!(was.fingerprint, now.fingerprint);
        let changes = was.changes(&now);
        let text: Vec<String> = changes.iter().map(ToString::to_string).collect();
        assert_eq!(text, vec!["region `loop` changed", "`a.rs` changed", "rand 0.8.5 → 0.8.6"]);
        assert_eq!(now_inputs.location(&changes[0]), ("a.rs".to_string(), 7));
        assert_eq!(was.changes(&inputs("1", "1", "0.8.5").fingerprint("d")), vec![]);
        assert_ne!(was.fingerprint, inputs("1", "1", "0.8.5").fingerprint("d").fingerprint);
    }
}
