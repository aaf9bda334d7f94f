//! The course's rules (`rules:` in `chapter/course.yaml`, see [`crate::tree::course`]), checked
//! on every chapter next to the drift gate:
//!
//! - `line_cap`: the artifact's total number of lines against a hard cap (an error) and a
//!   soft cap (a warning);
//! - `forbidden_imports`: modules the chapter's code may not import, read from the code
//!   (Python through its syntax tree, Rust `use` and `extern crate` through syn) and from
//!   the chapter crate's `Cargo.toml` dependencies; `allow_imports` in a chapter's
//!   `meta.yaml` lifts the ban for that chapter;
//! - `draft_residue`: drafting leftovers in every text that reaches the page.
//!
//! With no course file, or no `rules:` in it, nothing is enforced.
//!
//! The course file itself is read with the chapters' shared inputs
//! ([`crate::model::snapshot::declared`]); entry point here: [`check`] (one chapter's
//! findings).

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use crate::diagnostics::{Finding, Kind, Severity};
use crate::located::line_column;
use crate::model::snapshot::Snapshot;
use crate::prose::document::PROSE_FILE;
use crate::tree::chapter::{Chapter, ReadError, Resolved};
use crate::tree::course::{Rules, COURSE_FILE};
use crate::tree::python;

/// How much of a file the rules look at for imports and residue (16 MiB); the line cap
/// counts every line, however long the file.
pub const MAX_BYTES: u64 = 16 << 20;

/// Placeholder tags that drafting leaves in text (matched in any case).
pub const PLACEHOLDERS: [&str; 5] = ["[measured]", "[tbd]", "[todo]", "[wip]", "[fixme]"];

/// Words an author leaves while drafting, in capitals and standing alone: in the page's
/// texts, and in the comments of the code regions a page shows.
pub const RESIDUE_WORDS: [&str; 5] = ["TODO", "FIXME", "XXX", "TBD", "WIP"];

/// A broken course rule.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RuleKind {
    /// The artifact has more lines than the hard cap.
    LineCap {
        /// The artifact as `meta.yaml` names it.
        artifact: String,
        /// Its lines.
        lines: usize,
        /// The cap.
        cap: usize,
    },
    /// The artifact has more lines than the soft cap (a warning).
    LineCapSoft {
        /// The artifact as `meta.yaml` names it.
        artifact: String,
        /// Its lines.
        lines: usize,
        /// The soft cap.
        cap: usize,
        /// The hard cap, when there is one.
        hard: Option<usize>,
    },
    /// The code imports (or the crate depends on) a module the course forbids.
    ForbiddenImport {
        /// The module as written (`gym.spaces`, `gym::spaces::Box`).
        module: String,
        /// The entry of `rules.forbidden_imports` it falls under.
        forbidden: String,
        /// Whether it is a `Cargo.toml` dependency rather than an import in code.
        dependency: bool,
    },
    /// Drafting residue: a banner or a placeholder tag.
    DraftResidue {
        /// The residue as it stands in the text.
        text: String,
        /// Whether it is a placeholder tag (else a banner).
        placeholder: bool,
    },
    /// A comment says a key is intentionally omitted, and the same file sets it.
    OmittedKeyPresent {
        /// The key.
        key: String,
        /// The line that sets it.
        present: usize,
    },
}

impl Kind for RuleKind {
    fn code(&self) -> &'static str {
        match self {
            RuleKind::LineCap { .. } => "line-cap",
            RuleKind::LineCapSoft { .. } => "line-cap-soft",
            RuleKind::ForbiddenImport { .. } => "forbidden-import",
            RuleKind::DraftResidue { .. } => "draft-residue",
            RuleKind::OmittedKeyPresent { .. } => "omitted-key-present",
        }
    }

    /// Whether it fails the gate: only the soft line cap warns.
    fn severity(&self) -> Severity {
        match self {
            RuleKind::LineCapSoft { .. } => Severity::Warning,
            _ => Severity::Error,
        }
    }

    fn message(&self, _chapter: &str) -> String {
        let check = "then run `cargo xtask check`";
        match self {
            RuleKind::LineCap { artifact, lines, cap } => format!(
                "`{artifact}` has {lines} lines, more than the course's hard cap of {cap} \
                 ({COURSE_FILE} rules.line_cap.hard); shorten it to {cap} lines or fewer so it \
                 stays one file a learner reads, {check}"
            ),
            RuleKind::LineCapSoft { artifact, lines, cap, hard } => {
                let hard = hard.map(|h| format!(", the hard cap {h}")).unwrap_or_default();
                format!(
                    "`{artifact}` has {lines} lines, more than the course's soft cap of {cap} \
                     ({COURSE_FILE} rules.line_cap.soft{hard}); this is a warning: shorten it \
                     when you can, {check}"
                )
            }
            RuleKind::ForbiddenImport { module, forbidden, dependency } => {
                let what =
                    if *dependency { "a dependency of the chapter crate" } else { "imported" };
                format!(
                    "`{module}`: {what}, but the course forbids `{forbidden}` ({COURSE_FILE} \
                     rules.forbidden_imports); write the lesson without it, or allow it for \
                     this chapter with `allow_imports: [{forbidden}]` in meta.yaml, {check}"
                )
            }
            RuleKind::DraftResidue { text, placeholder: true } => format!(
                "`{text}` is a drafting placeholder and would reach the page; put in the real \
                 content (a measured number comes from a binding such as `{{{{ default.best.rate \
                 | pct }}}}`), {check}"
            ),
            RuleKind::DraftResidue { text, placeholder: false } => format!(
                "`{text}`: a draft banner would reach the page; remove it once the chapter is \
                 ready to publish, {check}"
            ),
            RuleKind::OmittedKeyPresent { key, present } => format!(
                "the comment says `{key}` is intentionally omitted, but the file sets `{key}` at \
                 line {present}; remove the comment or the key, {check}"
            ),
        }
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

/// Every broken rule of `snapshot`'s chapter.
pub fn check(snapshot: &Snapshot, rules: &Rules) -> Result<Vec<Finding>, ReadError> {
    let mut out = Vec::new();
    if !rules.any() {
        return Ok(out);
    }
    let chapter = &snapshot.chapter;
    let artifact = chapter.resolve(&chapter.meta.artifact).ok();
    // The code the page shows: the artifact and every file the prose includes from, each
    // as the snapshot read and parsed it. An artifact whose regions it could not read
    // (already reported) is read here.
    let mut texts: BTreeMap<PathBuf, (Cow<'_, str>, Option<&tree_sitter::Tree>)> = BTreeMap::new();
    for file in snapshot.files.values() {
        let parsed = (Cow::Borrowed(file.text.as_str()), file.python.as_ref());
        texts.insert(file.resolved.repo_path.clone(), parsed);
    }
    if let Some(a) = artifact.as_ref().filter(|a| !texts.contains_key(&a.repo_path)) {
        if let Some(text) = read_text(&a.abs)? {
            texts.insert(a.repo_path.clone(), (Cow::Owned(text), None));
        }
    }

    if let (Some(cap), Some(a)) = (rules.line_cap, &artifact) {
        out.extend(line_cap(a, cap, &chapter.meta.artifact)?);
    }
    if !rules.forbidden_imports.is_empty() {
        let ban = Ban { forbidden: &rules.forbidden_imports, allowed: &chapter.meta.allow_imports };
        for (path, (text, tree)) in &texts {
            out.extend(forbidden_in_code(path, text, *tree, &ban));
        }
        out.extend(forbidden_dependencies(chapter, &ban)?);
    }
    if rules.draft_residue {
        for (path, (text, _)) in &texts {
            out.extend(residue(path, text, false));
        }
        for file in snapshot.files.values() {
            for region in &file.regions.regions {
                let path = &file.resolved.repo_path;
                out.extend(region_residue(path, &region.text, region.first_text_line()));
            }
        }
        for rel in page_texts(chapter) {
            let path = chapter.dir.join(&rel);
            // meta.yaml, the prose and the templates as the snapshot read them; the rest
            // from disk.
            let template = rel
                .strip_prefix(crate::prose::shortcodes::TEMPLATES_DIR)
                .ok()
                .and_then(|name| snapshot.templates.as_ref()?.files.get(name.to_str()?));
            let text = if rel == Path::new(crate::tree::chapter::META_FILE) {
                Cow::Borrowed(chapter.meta_text.as_str())
            } else if let Some(prose) =
                snapshot.prose.as_ref().filter(|_| rel == Path::new(PROSE_FILE))
            {
                Cow::Borrowed(prose.source.as_str())
            } else if let Some((_, text)) = template {
                Cow::Borrowed(text.as_str())
            } else {
                let Some(text) = read_text(&chapter.root.join(&path))? else { continue };
                Cow::Owned(text)
            };
            if rel.extension().is_some_and(|e| e == "yaml" || e == "yml") {
                // A YAML comment never reaches the page; its values may.
                out.extend(residue(&path, &without_comments(&text), true));
                out.extend(omitted_but_present(&path, &text));
            } else {
                out.extend(residue(&path, &text, true));
            }
        }
    }
    Ok(out)
}

/// The chapter's texts that can reach its page besides the code, relative to its
/// directory: the prose, meta.yaml, its templates, and the data and pictures they can
/// load (every `.yaml`, `.yml`, `.json`, `.svg` and `.md` outside `measured/`, which the
/// tool writes).
fn page_texts(chapter: &Chapter) -> Vec<PathBuf> {
    let mut out = vec![PathBuf::from(PROSE_FILE), PathBuf::from(crate::tree::chapter::META_FILE)];
    let dir = chapter.abs_dir();
    let walker = walkdir::WalkDir::new(&dir).max_depth(4).sort_by_file_name();
    for entry in walker.into_iter().filter_map(Result::ok) {
        let Ok(rel) = entry.path().strip_prefix(&dir) else { continue };
        let ext = rel.extension().and_then(|e| e.to_str()).unwrap_or("");
        let in_templates =
            rel.starts_with(crate::prose::shortcodes::TEMPLATES_DIR) && ext == "html";
        let data = matches!(ext, "yaml" | "yml" | "json" | "svg" | "md");
        if !entry.file_type().is_file()
            || rel.starts_with(crate::measurement::measured::MEASURED_DIR)
            || rel.starts_with("target")
            || out.iter().any(|p| p == rel)
            || !(in_templates || data)
        {
            continue;
        }
        out.push(rel.to_path_buf());
    }
    out
}

/// A file's text, at most [`MAX_BYTES`] of it; `None` when it does not exist or is not
/// UTF-8 (which the region or prose readers already report).
fn read_text(abs: &Path) -> Result<Option<String>, ReadError> {
    let io = |source| ReadError::Io { path: abs.to_path_buf(), source };
    let file = match std::fs::File::open(abs) {
        Ok(file) => file,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(io(source)),
    };
    let mut bytes = Vec::new();
    file.take(MAX_BYTES + 1).read_to_end(&mut bytes).map_err(io)?;
    let truncated = bytes.len() as u64 > MAX_BYTES;
    bytes.truncate(MAX_BYTES as usize);
    Ok(match String::from_utf8(bytes) {
        Ok(text) => Some(text),
        // The cut fell inside a character: keep what comes before it.
        Err(e) if truncated && e.utf8_error().error_len().is_none() => {
            let valid = e.utf8_error().valid_up_to();
            let mut bytes = e.into_bytes();
            bytes.truncate(valid);
            String::from_utf8(bytes).ok()
        }
        Err(_) => None,
    })
}

/// The total number of lines of the file at `abs`, however long it is (a last line
/// without a line end counts), read in blocks. LF, CRLF and a bare CR each end a line.
fn count_lines(abs: &Path) -> Result<usize, ReadError> {
    let io = |source| ReadError::Io { path: abs.to_path_buf(), source };
    let mut file = std::fs::File::open(abs).map_err(io)?;
    let mut block = vec![0u8; 64 * 1024];
    let (mut ends, mut last) = (0usize, b'\n');
    loop {
        let n = file.read(&mut block).map_err(io)?;
        if n == 0 {
            break;
        }
        for &b in &block[..n] {
            // A CR ends a line unless an LF follows it (then the LF does).
            if b == b'\n' || last == b'\r' {
                ends += 1;
            }
            last = b;
        }
    }
    if last == b'\r' {
        ends += 1;
        last = b'\n';
    }
    Ok(ends + usize::from(last != b'\n'))
}

fn rule(path: &Path, line: usize, column: Option<usize>, kind: RuleKind) -> Finding {
    Finding::new(path, line, kind).at_column(column)
}

fn line_cap(
    artifact: &Resolved,
    cap: crate::tree::course::LineCap,
    name: &str,
) -> Result<Option<Finding>, ReadError> {
    let lines = count_lines(&artifact.abs)?;
    let name = name.to_string();
    if let Some(hard) = cap.hard.filter(|&h| lines > h) {
        let kind = RuleKind::LineCap { artifact: name, lines, cap: hard };
        return Ok(Some(rule(&artifact.repo_path, hard + 1, None, kind)));
    }
    let Some(soft) = cap.soft.filter(|&s| lines > s) else { return Ok(None) };
    let kind = RuleKind::LineCapSoft { artifact: name, lines, cap: soft, hard: cap.hard };
    Ok(Some(rule(&artifact.repo_path, soft + 1, None, kind)))
}

/// The course's forbidden modules and the chapter's exceptions.
struct Ban<'a> {
    forbidden: &'a [String],
    allowed: &'a [String],
}

impl Ban<'_> {
    /// The forbidden entry `module` (dotted) falls under, unless the chapter allows it.
    /// Crate names compare with `-` and `_` alike.
    fn hit(&self, module: &str) -> Option<&str> {
        let norm = |s: &str| s.replace('-', "_");
        let module = norm(module);
        let under = |entry: &str| {
            let entry = norm(entry);
            module == entry || module.starts_with(&format!("{entry}."))
        };
        if self.allowed.iter().any(|a| under(a)) {
            return None;
        }
        self.forbidden.iter().find(|f| under(f)).map(String::as_str)
    }
}

/// Imports of `text` that the course forbids; `tree` is its syntax tree when it is Python
/// and already parsed.
fn forbidden_in_code(
    path: &Path,
    text: &str,
    tree: Option<&tree_sitter::Tree>,
    ban: &Ban<'_>,
) -> Vec<Finding> {
    let mut out = Vec::new();
    let found = |module: String, forbidden: &str, line: usize, column: usize| {
        let kind = RuleKind::ForbiddenImport {
            module,
            forbidden: forbidden.to_string(),
            dependency: false,
        };
        rule(path, line, Some(column), kind)
    };
    match path.extension().and_then(|e| e.to_str()) {
        Some("py") => {
            let parsed;
            let tree = match tree {
                Some(tree) => tree,
                None => {
                    parsed = python::parse(text);
                    &parsed
                }
            };
            for import in python::imports(text, tree) {
                // `from a import b` imports `a` and, when `b` is a module, `a.b`.
                let mut candidates = vec![import.module.clone()];
                candidates.extend(import.names.iter().map(|n| format!("{}.{n}", import.module)));
                if let Some((module, forbidden)) =
                    candidates.into_iter().find_map(|c| ban.hit(&c).map(|f| (c, f)))
                {
                    out.push(found(module, forbidden, import.line, import.column));
                }
            }
        }
        Some("rs") => {
            for (segments, line, column) in rust_uses(text) {
                if let Some(forbidden) = ban.hit(&segments.join(".")) {
                    out.push(found(segments.join("::"), forbidden, line, column));
                }
            }
        }
        _ => {}
    }
    out
}

/// Every path a Rust file brings in with `use` (each leaf of a use tree) or `extern crate`,
/// anywhere in the file (inside functions and modules too), as its segments with the
/// 1-based line and column of its first segment. Paths that start at `crate`, `self` or
/// `super` are the file's own. A file that does not parse yields nothing (its syntax is
/// reported by the region reader or the code fingerprint).
pub fn rust_uses(text: &str) -> Vec<(Vec<String>, usize, usize)> {
    use syn::visit::Visit;

    #[derive(Default)]
    struct Uses(Vec<(Vec<String>, usize, usize)>);

    fn leaves(tree: &syn::UseTree, prefix: &mut Vec<syn::Ident>, out: &mut Vec<Vec<syn::Ident>>) {
        match tree {
            syn::UseTree::Path(p) => {
                prefix.push(p.ident.clone());
                leaves(&p.tree, prefix, out);
                prefix.pop();
            }
            syn::UseTree::Name(n) => {
                let mut path = prefix.clone();
                path.push(n.ident.clone());
                out.push(path);
            }
            syn::UseTree::Rename(r) => {
                let mut path = prefix.clone();
                path.push(r.ident.clone());
                out.push(path);
            }
            syn::UseTree::Glob(_) => {
                if !prefix.is_empty() {
                    out.push(prefix.clone());
                }
            }
            syn::UseTree::Group(g) => {
                for tree in &g.items {
                    leaves(tree, prefix, out);
                }
            }
        }
    }

    impl Uses {
        fn push(&mut self, path: Vec<syn::Ident>) {
            let Some(first) = path.first() else { return };
            let name = first.to_string();
            if matches!(name.as_str(), "crate" | "self" | "super" | "Self") {
                return;
            }
            let start = first.span().start();
            let segments = path.iter().map(|i| i.to_string()).collect();
            self.0.push((segments, start.line, start.column + 1));
        }
    }

    impl<'ast> Visit<'ast> for Uses {
        fn visit_item_use(&mut self, item: &'ast syn::ItemUse) {
            let mut paths = Vec::new();
            leaves(&item.tree, &mut Vec::new(), &mut paths);
            for path in paths {
                self.push(path);
            }
        }

        fn visit_item_extern_crate(&mut self, item: &'ast syn::ItemExternCrate) {
            self.push(vec![item.ident.clone()]);
        }
    }

    let Ok(file) = syn::parse_file(text) else { return Vec::new() };
    let mut uses = Uses::default();
    uses.visit_file(&file);
    uses.0
}

/// The chapter crate's `[dependencies]` and `[build-dependencies]` (also under
/// `[target.*]`), by package name (a renamed dependency counts by its `package`).
fn forbidden_dependencies(chapter: &Chapter, ban: &Ban<'_>) -> Result<Vec<Finding>, ReadError> {
    let path = chapter.dir.join(crate::measurement::code::MANIFEST);
    let Some(text) = read_text(&chapter.root.join(&path))? else { return Ok(Vec::new()) };
    let mut out = Vec::new();
    let direct = dependencies(&text);
    for (package, offset) in &direct {
        if let Some(forbidden) = ban.hit(package) {
            let (line, column) = line_column(&text, *offset);
            let kind = RuleKind::ForbiddenImport {
                module: package.clone(),
                forbidden: forbidden.to_string(),
                dependency: true,
            };
            out.push(rule(&path, line, Some(column), kind));
        }
    }
    // What the direct dependencies bring in, as the workspace's Cargo.lock resolves it: a
    // forbidden crate reached through a `chapter/common` crate is reached all the same.
    let Some(lock) = read_text(&chapter.root.join("Cargo.lock"))? else { return Ok(out) };
    for (direct_name, offset) in &direct {
        if ban.hit(direct_name).is_some() {
            continue;
        }
        for chain in locked_closure(&lock, direct_name) {
            let Some(last) = chain.last() else { continue };
            if let Some(forbidden) = ban.hit(last) {
                let (line, column) = line_column(&text, *offset);
                let kind = RuleKind::ForbiddenImport {
                    module: chain.join(" → "),
                    forbidden: forbidden.to_string(),
                    dependency: true,
                };
                out.push(rule(&path, line, Some(column), kind));
            }
        }
    }
    Ok(out)
}

/// Every package `root` depends on in `lock` (a Cargo.lock), transitively, each as the
/// chain of names from `root` that first reaches it. A lock file that is not TOML yields
/// nothing.
fn locked_closure(lock: &str, root: &str) -> Vec<Vec<String>> {
    #[derive(serde::Deserialize)]
    struct Lock {
        #[serde(default)]
        package: Vec<Package>,
    }
    #[derive(serde::Deserialize)]
    struct Package {
        name: String,
        #[serde(default)]
        dependencies: Vec<String>,
    }
    let Ok(lock) = toml::from_str::<Lock>(lock) else { return Vec::new() };
    let mut deps: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for p in &lock.package {
        let names = p.dependencies.iter().filter_map(|d| d.split_whitespace().next());
        deps.entry(p.name.as_str()).or_default().extend(names);
    }
    let mut seen: std::collections::BTreeSet<&str> = [root].into_iter().collect();
    let mut queue = std::collections::VecDeque::from([vec![root.to_string()]]);
    let mut out = Vec::new();
    while let Some(chain) = queue.pop_front() {
        let last = chain.last().map(String::as_str).unwrap_or(root);
        for &next in deps.get(last).into_iter().flatten() {
            if seen.insert(next) {
                let mut longer = chain.clone();
                longer.push(next.to_string());
                out.push(longer.clone());
                queue.push_back(longer);
            }
        }
    }
    out
}

/// The normal and build dependencies of a manifest: each package name with the byte
/// offset of its key. A manifest that is not TOML yields nothing (the code fingerprint
/// reports it).
pub fn dependencies(text: &str) -> Vec<(String, usize)> {
    use toml::Spanned;
    type Table = BTreeMap<Spanned<String>, toml::Value>;

    #[derive(serde::Deserialize, Default)]
    #[serde(rename_all = "kebab-case")]
    struct Deps {
        #[serde(default)]
        dependencies: Table,
        #[serde(default)]
        build_dependencies: Table,
    }

    #[derive(serde::Deserialize)]
    #[serde(rename_all = "kebab-case")]
    struct Manifest {
        #[serde(default)]
        dependencies: Table,
        #[serde(default)]
        build_dependencies: Table,
        #[serde(default)]
        target: BTreeMap<String, Deps>,
    }

    let manifest = match toml::from_str::<Manifest>(text) {
        Ok(manifest) => manifest,
        Err(_) => return Vec::new(),
    };
    let top = Deps {
        dependencies: manifest.dependencies,
        build_dependencies: manifest.build_dependencies,
    };
    let mut out = Vec::new();
    let tables = std::iter::once(&top).chain(manifest.target.values());
    for table in tables.flat_map(|d| [&d.dependencies, &d.build_dependencies]) {
        for (key, value) in table {
            let package = value.get("package").and_then(|p| p.as_str()).unwrap_or(key.get_ref());
            out.push((package.to_string(), key.span().start));
        }
    }
    out.sort_by_key(|(_, offset)| *offset);
    out
}

/// Draft banners (the word `DRAFT` in capitals, or "not publishable") in `text`, and, when
/// `placeholders` (texts that are not code, where `x[todo]` cannot be an index),
/// placeholder tags ([`PLACEHOLDERS`]).
fn residue(path: &Path, text: &str, placeholders: bool) -> Vec<Finding> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let lower = line.to_ascii_lowercase();
        let mut push = |at: usize, len: usize, placeholder: bool| {
            let column = line[..at].chars().count() + 1;
            let text = line[at..at + len].to_string();
            out.push(rule(path, i + 1, Some(column), RuleKind::DraftResidue { text, placeholder }));
        };
        if let Some(at) = whole_word(line, "DRAFT") {
            push(at, "DRAFT".len(), false);
        } else if let Some(at) = lower.find("not publishable") {
            push(at, "not publishable".len(), false);
        }
        if placeholders {
            // `[ TODO ]` is `[todo]`.
            let squeezed = lower.replace("[ ", "[").replace(" ]", "]");
            for tag in PLACEHOLDERS {
                if lower.contains(tag) {
                    let at = lower.find(tag).unwrap_or(0);
                    push(at, tag.len(), true);
                } else if squeezed.contains(tag) {
                    let at = lower.find('[').unwrap_or(0);
                    let len = lower[at..].find(']').map_or(1, |e| e + 1);
                    push(at, len, true);
                }
            }
            push_words(line, &mut push);
        }
    }
    out
}

/// [`RESIDUE_WORDS`] in the lines of a code region (`first` the 1-based line of its first
/// line): its comments and strings reach the page with it.
fn region_residue(path: &Path, text: &str, first: usize) -> Vec<Finding> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut push = |at: usize, len: usize, placeholder: bool| {
            let column = line[..at].chars().count() + 1;
            let text = line[at..at + len].to_string();
            let kind = RuleKind::DraftResidue { text, placeholder };
            out.push(rule(path, first + i, Some(column), kind));
        };
        push_words(line, &mut push);
    }
    out
}

/// Each residue word of `line`, once, through `push(at, len, placeholder)`.
fn push_words(line: &str, push: &mut impl FnMut(usize, usize, bool)) {
    for word in RESIDUE_WORDS {
        // `[TODO]` is a placeholder tag, reported as one.
        let tagged = |at: usize| line[..at].trim_end().ends_with('[');
        if let Some(at) = whole_word(line, word).filter(|&at| !tagged(at)) {
            push(at, word.len(), true);
        }
    }
}

/// The byte offset of `word` in `line` where no letter, digit or `_` touches it.
fn whole_word(line: &str, word: &str) -> Option<usize> {
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    line.match_indices(word).map(|(at, _)| at).find(|&at| {
        let before = line[..at].chars().next_back().is_none_or(|c| !is_word(c));
        let after = line[at + word.len()..].chars().next().is_none_or(|c| !is_word(c));
        before && after
    })
}

/// Comments in a YAML file that say a key is "intentionally omitted" while the file sets
/// that key (at any depth).
fn omitted_but_present(path: &Path, text: &str) -> Vec<Finding> {
    const PHRASE: &str = "intentionally omitted";
    let Ok(value) = serde_yaml::from_str::<serde_yaml::Value>(text) else { return Vec::new() };
    let mut keys = Vec::new();
    yaml_keys(&value, &mut keys);
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let Some((code, comment)) = split_comment(line) else { continue };
        let lower = comment.to_ascii_lowercase();
        let Some(at) = lower.find(PHRASE) else { continue };
        let mut candidates: Vec<String> = Vec::new();
        // `key: value  # intentionally omitted`: the line's own key.
        if let Some(key) = code.trim_start().trim_start_matches("- ").split(':').next() {
            if !code.trim().is_empty() && code.contains(':') {
                candidates.push(key.trim().to_string());
            }
        }
        // Backticked names anywhere in the comment.
        candidates.extend(comment.split('`').skip(1).step_by(2).map(str::to_string));
        // The name just before the phrase ("`seed` is intentionally omitted", "seed:
        // intentionally omitted") and just after it ("intentionally omitted: seed").
        let fillers = ["is", "are", "was", "were", "been", "has", "have", "-", "—", ":", "("];
        let before = comment[..at]
            .split(|c: char| c.is_whitespace())
            .map(|w| w.trim_matches(|c: char| "`'\":,()".contains(c)))
            .rfind(|w| !w.is_empty() && !fillers.contains(&w.to_ascii_lowercase().as_str()));
        candidates.extend(before.map(str::to_string));
        let after = comment[at + PHRASE.len()..].trim_start();
        if let Some(rest) = after.strip_prefix(':') {
            let word = rest.split_whitespace().next().unwrap_or("");
            candidates.push(word.trim_matches(|c: char| "`'\":,()".contains(c)).to_string());
        }
        if let Some(key) = candidates.iter().find(|c| keys.contains(c)) {
            let present = key_line(text, key).unwrap_or(i + 1);
            let column = line[..line.len() - comment.len()].chars().count();
            let kind = RuleKind::OmittedKeyPresent { key: key.clone(), present };
            out.push(rule(path, i + 1, Some(column.max(1)), kind));
        }
    }
    out
}

/// Every string key of every mapping in `value`.
fn yaml_keys(value: &serde_yaml::Value, out: &mut Vec<String>) {
    match value {
        serde_yaml::Value::Mapping(map) => {
            for (k, v) in map {
                if let Some(k) = k.as_str() {
                    out.push(k.to_string());
                }
                yaml_keys(v, out);
            }
        }
        serde_yaml::Value::Sequence(items) => items.iter().for_each(|v| yaml_keys(v, out)),
        serde_yaml::Value::Tagged(tagged) => yaml_keys(&tagged.value, out),
        _ => {}
    }
}

/// A YAML line split into what stands before its comment and the comment's text (after
/// `#`); `None` when it has no comment. A `#` inside quotes or glued to a word is not one.
fn split_comment(line: &str) -> Option<(&str, &str)> {
    let mut quote: Option<char> = None;
    let mut previous = ' ';
    for (at, c) in line.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' && previous.is_whitespace() => {
                return Some((&line[..at], &line[at + 1..]));
            }
            None => {}
        }
        previous = c;
    }
    None
}

/// A YAML text with each comment removed (its lines kept, so lines and columns stay).
fn without_comments(text: &str) -> String {
    let lines: Vec<&str> =
        text.lines().map(|l| split_comment(l).map_or(l, |(code, _)| code)).collect();
    lines.join("\n")
}

/// The 1-based line where `key:` is set in a YAML text.
fn key_line(text: &str, key: &str) -> Option<usize> {
    text.lines()
        .position(|l| {
            let code = split_comment(l).map_or(l, |(code, _)| code);
            let code = code.trim_start().trim_start_matches("- ").trim_start();
            let code = code.trim_start_matches(['"', '\'']);
            code.strip_prefix(key).is_some_and(|rest| {
                rest.trim_start_matches(['"', '\'']).trim_start().starts_with(':')
            })
        })
        .map(|i| i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uses(text: &str) -> Vec<(String, usize)> {
        rust_uses(text).into_iter().map(|(s, l, _)| (s.join("::"), l)).collect()
    }

    #[test]
    fn rust_use_trees_and_extern_crates() {
        let text = "use gym::spaces::{Box as B, Discrete};\nuse std::io;\nextern crate hydra as h;\nfn f() {\n    use omegaconf::*;\n}\nmod m {\n    use super::x;\n    use crate::y;\n    use ::gymnasium::Env;\n}\n// use transformers::x;\nconst S: &str = \"use transformers::x;\";\n";
        assert_eq!(
            uses(text),
            [
                ("gym::spaces::Box".to_string(), 1),
                ("gym::spaces::Discrete".to_string(), 1),
                ("std::io".to_string(), 2),
                ("hydra".to_string(), 3),
                ("omegaconf".to_string(), 5),
                ("gymnasium::Env".to_string(), 10),
            ]
        );
        assert!(rust_uses("fn broken( {").is_empty());
    }

    #[test]
    fn manifest_dependencies_with_renames_and_targets() {
        let text = "[package]\nname = \"c\"\n\n[dependencies]\nrand = \"0.8\"\nenv = { package = \"gym\", version = \"1\" }\n\n[dev-dependencies]\nhydra = \"1\"\n\n[target.'cfg(unix)'.build-dependencies]\nomegaconf = \"2\"\n";
        let found: Vec<(String, usize)> =
            dependencies(text).into_iter().map(|(p, o)| (p, line_column(text, o).0)).collect();
        assert_eq!(
            found,
            [("rand".to_string(), 5), ("gym".to_string(), 6), ("omegaconf".to_string(), 12)]
        );
        assert!(dependencies("not = [toml").is_empty());
    }

    #[test]
    fn bans_cover_submodules_and_yield_to_exceptions() {
        let forbidden = ["gym".to_string(), "pytorch_lightning".to_string()];
        let allowed = ["gym.spaces".to_string()];
        let ban = Ban { forbidden: &forbidden, allowed: &allowed };
        assert_eq!(ban.hit("gym"), Some("gym"));
        assert_eq!(ban.hit("gym.envs"), Some("gym"));
        assert_eq!(ban.hit("gym.spaces.box"), None);
        assert_eq!(ban.hit("gymnasium"), None);
        assert_eq!(ban.hit("pytorch-lightning"), Some("pytorch_lightning"));
    }

    #[test]
    fn residue_banners_and_placeholders() {
        let found = residue(
            Path::new("p.md"),
            "# DRAFT - not publishable\nA DRAFTY word, DRAFT_MODE and draft are fine.\nBC reaches [measured] and [TODO].\nThis is Not Publishable yet.\n",
            true,
        );
        let got: Vec<(usize, String)> = found
            .iter()
            .map(|f| match f.kind_of::<RuleKind>() {
                Some(RuleKind::DraftResidue { text, .. }) => (f.line, text.clone()),
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(
            got,
            [
                (1, "DRAFT".to_string()),
                (3, "[measured]".to_string()),
                (3, "[TODO]".to_string()),
                (4, "Not Publishable".to_string())
            ]
        );
        assert!(residue(Path::new("a.py"), "x = y[todo]\n", false).is_empty());
    }

    #[test]
    fn omitted_comments_that_contradict_the_file() {
        let text = "id: x\n# `subtitle` is intentionally omitted\nsubtitle: S\n# phase: intentionally omitted (no phase)\n# course is intentionally omitted\nnested:\n  default_seed: 0  # intentionally omitted\n# intentionally omitted: title\n";
        let found: Vec<(usize, String, usize)> = omitted_but_present(Path::new("m.yaml"), text)
            .into_iter()
            .map(|f| match f.kind_of::<RuleKind>() {
                Some(RuleKind::OmittedKeyPresent { key, present }) => {
                    (f.line, key.clone(), *present)
                }
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(found, [(2, "subtitle".to_string(), 3), (7, "default_seed".to_string(), 7)]);
    }

    #[test]
    fn comments_in_yaml_lines() {
        assert_eq!(split_comment("a: 1 # c"), Some(("a: 1 ", " c")));
        assert_eq!(split_comment("a: \"x # y\""), None);
        assert_eq!(split_comment("a: b#c"), None);
        assert_eq!(split_comment("# all"), Some(("", " all")));
    }

    #[test]
    fn line_counts_and_long_files() {
        let tmp = tempfile::tempdir().unwrap();
        let file = tmp.path().join("a.rs");
        for (text, lines) in [("", 0), ("a\nb\n", 2), ("a\nb", 2), ("a\r\nb\r\n", 2)] {
            std::fs::write(&file, text).unwrap();
            assert_eq!(count_lines(&file).unwrap(), lines, "{text:?}");
        }
        // Past MAX_BYTES, every line is still counted, and the text is cut at a character.
        let lines = MAX_BYTES as usize / 3 + 10;
        let long = "é\n".repeat(lines);
        std::fs::write(&file, &long).unwrap();
        assert_eq!(count_lines(&file).unwrap(), lines);
        let text = read_text(&file).unwrap().unwrap();
        assert!(text.len() as u64 <= MAX_BYTES && long.starts_with(&text));
        std::fs::write(&file, b"\xff\xfe").unwrap();
        assert_eq!(read_text(&file).unwrap(), None);
        assert_eq!(read_text(&tmp.path().join("none")).unwrap(), None);
    }

    #[test]
    fn the_tools_own_page_templates_carry_no_residue() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("templates");
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let text = std::fs::read_to_string(&path).unwrap();
            let found = residue(&path, &text, true);
            assert!(found.is_empty(), "{}: {found:?}", path.display());
        }
    }
}
