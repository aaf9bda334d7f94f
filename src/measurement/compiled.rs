//! What the compiler reads to build a measured Rust binary, found without building it.
//!
//! The code fingerprint ([`crate::measurement::code`]) hashes what this module lists. Starting from the
//! chapter's package, it follows what cargo and rustc would follow:
//!
//! - **Packages**: the chapter's package, then every normal and build dependency with a
//!   `path` (wherever it lies in the repository, or inherited from
//!   `[workspace.dependencies]`), and every `[patch]` with a `path` for a package the
//!   binary builds. A path outside the repository is an error: nothing could check it.
//! - **Sources**: from each crate root (the binary's file, the package's library), the
//!   module tree (`mod name;` with cargo's file rules and `#[path]`), and the files that
//!   `include!`, `include_str!` and `include_bytes!` name. A module or an inline module
//!   marked exactly `#[cfg(test)]` is not compiled into the binary and is skipped; any
//!   other `cfg` is followed, and the build's own dep-info ([`dep_info`]) then says whether
//!   the file was read. Each package's build script is always an input.
//! - **Build configuration**, each entry by the sha256 of its canonical JSON (so comments
//!   and layout do not count): each package manifest without what the binary's build
//!   ignores (dev-dependencies, tests, benches, examples, descriptive metadata); the
//!   workspace manifest's `[workspace]` (without its member list), `[patch]`, `[replace]`
//!   and `[profile.release]`; the repository's `.cargo/config.toml` (without `[alias]` and
//!   the job count); and a `rust-toolchain` file.
//!
//! Entry point: [`walk`]. [`dep_info`] reads the `.d` files a build writes.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use proc_macro2::{Delimiter, TokenStream, TokenTree};

use crate::measurement::cargo::{self, Manifest};
use crate::measurement::cargo::{cargo_error, CodeError};
use crate::paths::{join_normal, slash};
use crate::tree::fingerprint::Fingerprint;

/// What a measured binary's build reads, as [`walk`] finds it.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CompileSet {
    /// Every source file of the module trees and every included file, relative to the
    /// root, with the line of the `mod` or `include…!` that brought it in (0 for a crate
    /// root).
    pub sources: BTreeMap<PathBuf, Origin>,
    /// Build scripts, relative to the root.
    pub build_scripts: BTreeSet<PathBuf>,
    /// Build configuration entry (`FILE#part`) → sha256 of its canonical form.
    pub config: BTreeMap<String, String>,
    /// Each path package reached → its normal and build dependencies' package names.
    pub direct: BTreeMap<String, BTreeSet<String>>,
}

/// How a source file joined the build.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// A crate root (the binary, or a package's library).
    Root,
    /// A `mod name;` at this line of that file.
    Module { from: PathBuf, line: usize },
    /// An `include!` (Rust, hashed by its tokens) or `include_str!`/`include_bytes!` (by
    /// its bytes) at this line of that file.
    Include { from: PathBuf, line: usize, rust: bool },
}

/// A reference from one source to another file, found in its tokens.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Reference {
    /// `mod name;`: the directory that holds the module's file, its name, and a
    /// `#[path]` (relative to `path_base`) if it has one.
    Module { dir: PathBuf, name: String, path: Option<String>, path_base: PathBuf, line: usize },
    /// `include!("...")`, `include_str!` or `include_bytes!`, relative to the file.
    Include { path: String, rust: bool, line: usize },
}

/// Where a file's own submodules live: `dir/name.rs` for a crate root or a `mod.rs`,
/// `dir/stem/name.rs` for any other file.
fn module_dir(file: &Path, is_root: bool) -> PathBuf {
    let dir = file.parent().unwrap_or(Path::new("")).to_path_buf();
    let stem = file.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    if is_root || stem == "mod" {
        dir
    } else {
        dir.join(stem)
    }
}

/// The references in one file's tokens. `dir` is where its submodules live and `file_dir`
/// the directory that holds the file (where `#[path]` and includes are relative to).
pub fn references(stream: TokenStream, dir: &Path, file_dir: &Path) -> Vec<Reference> {
    let mut out = Vec::new();
    scan(stream, dir, file_dir, true, &mut out);
    out
}

fn scan(stream: TokenStream, dir: &Path, file_dir: &Path, top: bool, out: &mut Vec<Reference>) {
    let tokens: Vec<TokenTree> = stream.into_iter().collect();
    // The outer attributes seen since the last item began.
    let mut cfg_test = false;
    let mut path_attr: Option<String> = None;
    let mut i = 0;
    while i < tokens.len() {
        match &tokens[i] {
            TokenTree::Punct(p) if p.as_char() == '#' => {
                let inner =
                    matches!(tokens.get(i + 1), Some(TokenTree::Punct(b)) if b.as_char() == '!');
                let at = if inner { i + 2 } else { i + 1 };
                if let Some(TokenTree::Group(g)) = tokens.get(at) {
                    if g.delimiter() == Delimiter::Bracket {
                        let text: String =
                            g.stream().to_string().chars().filter(|c| !c.is_whitespace()).collect();
                        if !inner && text == "cfg(test)" {
                            cfg_test = true;
                        }
                        if let Some(value) = text.strip_prefix("path=") {
                            path_attr = Some(unquote(value));
                        }
                        // `#![cfg(test)]` at a file's top: the whole file is test code.
                        if inner && text == "cfg(test)" && top {
                            return;
                        }
                        i = at + 1;
                        continue;
                    }
                }
                i += 1;
            }
            TokenTree::Ident(id) if id == "mod" => {
                let name = match tokens.get(i + 1) {
                    Some(TokenTree::Ident(n)) => n.to_string().trim_start_matches("r#").to_string(),
                    _ => {
                        i += 1;
                        continue;
                    }
                };
                let line = id.span().start().line;
                match tokens.get(i + 2) {
                    Some(TokenTree::Punct(semi)) if semi.as_char() == ';' => {
                        if !cfg_test {
                            out.push(Reference::Module {
                                dir: dir.to_path_buf(),
                                name,
                                path: path_attr.take(),
                                path_base: if top {
                                    file_dir.to_path_buf()
                                } else {
                                    dir.to_path_buf()
                                },
                                line,
                            });
                        }
                        i += 3;
                    }
                    Some(TokenTree::Group(body)) if body.delimiter() == Delimiter::Brace => {
                        if !cfg_test {
                            let inner_dir = match path_attr.take() {
                                Some(p) => dir.join(p),
                                None => dir.join(&name),
                            };
                            scan(body.stream(), &inner_dir, file_dir, false, out);
                        }
                        i += 3;
                    }
                    _ => i += 2,
                }
                cfg_test = false;
                path_attr = None;
            }
            TokenTree::Ident(id)
                if id == "include" || id == "include_str" || id == "include_bytes" =>
            {
                let bang =
                    matches!(tokens.get(i + 1), Some(TokenTree::Punct(b)) if b.as_char() == '!');
                if let (true, Some(TokenTree::Group(args))) = (bang, tokens.get(i + 2)) {
                    let first = args.stream().into_iter().next();
                    if let Some(TokenTree::Literal(lit)) = first {
                        let text = lit.to_string();
                        if cfg_test {
                            // test-only code: not in the binary
                        } else if text.starts_with('"')
                            || text.starts_with("r\"")
                            || text.starts_with("r#")
                        {
                            out.push(Reference::Include {
                                path: unquote(&text),
                                rust: id == "include",
                                line: id.span().start().line,
                            });
                        }
                    } else {
                        scan(args.stream(), dir, file_dir, false, out);
                    }
                    i += 3;
                    continue;
                }
                i += 1;
            }
            TokenTree::Group(g) => {
                // A function body, a macro's input, an impl: references can be anywhere.
                // A `#[cfg(test)]` item's body is skipped with it.
                if !cfg_test {
                    scan(g.stream(), dir, file_dir, false, out);
                }
                if g.delimiter() == Delimiter::Brace {
                    cfg_test = false;
                    path_attr = None;
                }
                i += 1;
            }
            TokenTree::Punct(p) if p.as_char() == ';' => {
                cfg_test = false;
                path_attr = None;
                i += 1;
            }
            _ => i += 1,
        }
    }
}

/// The text of a string literal token (`"a\\b"`, `r"a"`, `r#"a"#`), escapes undone for
/// the common ones.
fn unquote(lit: &str) -> String {
    let raw = lit.trim_start_matches('r').trim_matches('#');
    let inner = raw.strip_prefix('"').and_then(|s| s.strip_suffix('"')).unwrap_or(raw);
    if lit.starts_with('r') {
        inner.to_string()
    } else {
        inner.replace("\\\\", "\\").replace("\\\"", "\"")
    }
}

/// Everything the build of `bin_path` (the artifact, relative to the root) in the package
/// at `package_dir` reads. `uses` names every package the binary builds, given the path
/// packages' direct dependencies (the lock's closure). `source` lexes one Rust file and
/// returns its references (it is [`crate::measurement::code`]'s hashing pass, so each file is read and
/// lexed once).
pub fn walk(
    root: &Path,
    package_dir: &Path,
    manifest: &Manifest,
    bin_path: &Path,
    uses: impl Fn(&BTreeMap<String, BTreeSet<String>>) -> BTreeSet<String>,
    mut source: impl FnMut(&Path, &Path, &Path) -> Result<Vec<Reference>, CodeError>,
) -> Result<CompileSet, CodeError> {
    let mut set = CompileSet::default();
    let (root_manifest, root_text) = read_toml(root, Path::new("Cargo.toml"))?;
    let mut crate_roots: Vec<PathBuf> = vec![bin_path.to_path_buf()];
    let mut seen =
        set.add_packages(root, (package_dir, manifest), &root_manifest, &mut crate_roots)?;
    // `[patch]`es with a path replace a package wherever it is used; their files count
    // when the binary builds that package (the caller filters by the lock's closure).
    let used = uses(&set.direct);
    set.add_patches(root, (&root_manifest, &root_text), &used, &mut seen, &mut crate_roots)?;
    for crate_root in crate_roots {
        set.add_sources(root, crate_root, &mut source)?;
    }
    set.add_workspace_config(root, &root_manifest)?;
    Ok(set)
}

impl CompileSet {
    /// Take in the chapter's package (at `dir`, relative to the root, with manifest `m`)
    /// and every path dependency it reaches, each once; the packages' directories.
    fn add_packages(
        &mut self,
        root: &Path,
        (dir, m): (&Path, &Manifest),
        root_manifest: &toml::Value,
        crate_roots: &mut Vec<PathBuf>,
    ) -> Result<BTreeSet<PathBuf>, CodeError> {
        let workspace_deps = root_manifest
            .get("workspace")
            .and_then(|w| w.get("dependencies"))
            .and_then(|d| d.as_table())
            .cloned()
            .unwrap_or_default();
        let mut queue: Vec<(PathBuf, Manifest)> = vec![(dir.to_path_buf(), m.clone())];
        let mut seen: BTreeSet<PathBuf> = [dir.to_path_buf()].into();
        while let Some((dir, m)) = queue.pop() {
            self.add_package(root, &dir, &m, crate_roots)?;
            for dep in &m.dependencies {
                let Some(dep_dir) = dependency_dir(&dir, dep, &workspace_deps)? else {
                    continue;
                };
                if seen.insert(dep_dir.clone()) {
                    let dep_manifest = cargo::manifest(&root.join(&dep_dir).join("Cargo.toml"))
                        .map_err(|e| cargo_error(root, e))?;
                    queue.push((dep_dir, dep_manifest));
                }
            }
        }
        Ok(seen)
    }

    /// Take in the package at `dir` (relative to the root) with manifest `m`: its direct
    /// dependencies, its manifest's build part, its build script, and its library as a
    /// crate root to walk.
    fn add_package(
        &mut self,
        root: &Path,
        dir: &Path,
        m: &Manifest,
        crate_roots: &mut Vec<PathBuf>,
    ) -> Result<(), CodeError> {
        self.direct
            .insert(m.name.clone(), m.dependencies.iter().map(|d| d.package.clone()).collect());
        let manifest_rel = dir.join("Cargo.toml");
        let value = toml::Value::Table(m.document.clone());
        self.config
            .insert(format!("{}#build", slash(&manifest_rel)), canonical(&package_part(&value)));
        crate_roots.extend(library_root(root, dir, &value));
        self.build_scripts.extend(build_script(root, dir, &value));
        Ok(())
    }

    /// Take in every `[patch]` with a path of the workspace manifest `root_manifest` (with
    /// its text `root_text`) for a
    /// package of `used` that is not in `seen` (the packages taken in).
    fn add_patches(
        &mut self,
        root: &Path,
        (root_manifest, root_text): (&toml::Value, &str),
        used: &BTreeSet<String>,
        seen: &mut BTreeSet<PathBuf>,
        crate_roots: &mut Vec<PathBuf>,
    ) -> Result<(), CodeError> {
        let Some(patches) = root_manifest.get("patch").and_then(|p| p.as_table()) else {
            return Ok(());
        };
        let root_manifest_rel = Path::new("Cargo.toml");
        for table in patches.values().filter_map(|t| t.as_table()) {
            for (key, spec) in table {
                let Some(p) = spec.get("path").and_then(|p| p.as_str()) else { continue };
                let Some(dep_dir) = join_normal(Path::new(""), p) else {
                    return Err(CodeError::at(
                        root_manifest_rel,
                        cargo::key_line(root_text, key),
                        format!("the patch `{key}` lies outside the repository; move it into the repository"),
                    ));
                };
                if seen.contains(&dep_dir) {
                    continue;
                }
                let m = cargo::manifest(&root.join(&dep_dir).join("Cargo.toml"))
                    .map_err(|e| cargo_error(root, e))?;
                if !used.contains(&m.name) {
                    continue;
                }
                seen.insert(dep_dir.clone());
                self.add_package(root, &dep_dir, &m, crate_roots)?;
            }
        }
        Ok(())
    }

    /// Take in the module tree and includes of the crate whose root is `crate_root`,
    /// each Rust file's references from `source`.
    fn add_sources(
        &mut self,
        root: &Path,
        crate_root: PathBuf,
        source: &mut impl FnMut(&Path, &Path, &Path) -> Result<Vec<Reference>, CodeError>,
    ) -> Result<(), CodeError> {
        let mut stack = vec![(crate_root, Origin::Root)];
        while let Some((file, origin)) = stack.pop() {
            if self.sources.contains_key(&file) {
                continue;
            }
            let is_root = matches!(origin, Origin::Root);
            let rust = match &origin {
                Origin::Include { rust, .. } => *rust,
                _ => true,
            };
            let file_dir = file.parent().unwrap_or(Path::new("")).to_path_buf();
            self.sources.insert(file.clone(), origin);
            if !rust {
                continue;
            }
            let dir = module_dir(&file, is_root);
            for reference in source(&file, &dir, &file_dir)? {
                stack.push(referenced(root, &file, &file_dir, reference)?);
            }
        }
        Ok(())
    }

    /// Take in the workspace's own build settings: its manifest's `[workspace]` (without
    /// the member list), `[patch]`, `[replace]` and `[profile.release]`, the repository's
    /// `.cargo/config.toml` (without `[alias]` and the job count), and a `rust-toolchain`
    /// file.
    fn add_workspace_config(
        &mut self,
        root: &Path,
        root_manifest: &toml::Value,
    ) -> Result<(), CodeError> {
        let mut workspace = serde_json::Map::new();
        if let Some(ws) = root_manifest.get("workspace").and_then(|w| w.as_table()) {
            let mut ws = ws.clone();
            for k in ["members", "exclude", "default-members", "metadata"] {
                ws.remove(k);
            }
            workspace.insert("workspace".into(), to_json(&toml::Value::Table(ws)));
        }
        for k in ["patch", "replace"] {
            if let Some(v) = root_manifest.get(k) {
                workspace.insert(k.into(), to_json(v));
            }
        }
        if let Some(v) = root_manifest.get("profile").and_then(|p| p.get("release")) {
            workspace.insert("profile.release".into(), to_json(v));
        }
        self.config.insert(
            "Cargo.toml#workspace".to_string(),
            hash_json(&serde_json::Value::Object(workspace)),
        );
        for name in [".cargo/config.toml", ".cargo/config"] {
            let rel = PathBuf::from(name);
            if root.join(&rel).is_file() {
                let (mut value, _) = read_toml(root, &rel)?;
                if let Some(t) = value.as_table_mut() {
                    t.remove("alias");
                    if let Some(build) = t.get_mut("build").and_then(|b| b.as_table_mut()) {
                        build.remove("jobs");
                    }
                }
                self.config.insert(format!("{name}#build"), canonical(&value));
            }
        }
        for name in ["rust-toolchain.toml", "rust-toolchain"] {
            if let Ok(bytes) = std::fs::read(root.join(name)) {
                self.config.insert(name.to_string(), Fingerprint::of(&bytes).hex());
            }
        }
        Ok(())
    }
}

/// The directory (relative to the root) of the dependency `dep` of the package at `dir`
/// when it is a path dependency (its own `path`, or the workspace's for `workspace =
/// true`); `None` for a registry or git dependency, which the lock's checksum or commit
/// covers.
fn dependency_dir(
    dir: &Path,
    dep: &cargo::Dependency,
    workspace_deps: &toml::Table,
) -> Result<Option<PathBuf>, CodeError> {
    let written = match (&dep.path, dep.workspace) {
        (Some(p), _) => Some((dir.to_path_buf(), p.clone())),
        (None, true) => workspace_deps
            .get(&dep.key)
            .and_then(|d| d.get("path"))
            .and_then(|p| p.as_str())
            .map(|p| (PathBuf::new(), p.to_string())),
        (None, false) => None,
    };
    let Some((base, written)) = written else { return Ok(None) };
    let Some(dep_dir) = join_normal(&base, &written) else {
        let manifest_rel = dir.join("Cargo.toml");
        return Err(CodeError::at(
            &manifest_rel,
            dep.line,
            format!(
                "the path dependency `{}` lies outside the repository, where no record could be checked; move it into the repository",
                dep.key
            ),
        ));
    };
    Ok(Some(dep_dir))
}

/// The file `reference` (in `file`, which lies in `file_dir`) names, and how it joins the
/// build.
fn referenced(
    root: &Path,
    file: &Path,
    file_dir: &Path,
    reference: Reference,
) -> Result<(PathBuf, Origin), CodeError> {
    match reference {
        Reference::Module { dir, name, path, path_base, line } => {
            let found = match path {
                Some(p) => join_normal(&path_base, &p).filter(|f| root.join(f).is_file()),
                None => [dir.join(format!("{name}.rs")), dir.join(&name).join("mod.rs")]
                    .into_iter()
                    .find(|f| root.join(f).is_file()),
            };
            let Some(found) = found else {
                return Err(CodeError::at(
                    file,
                    line,
                    format!(
                        "module `{name}` has no file (looked for {}); add it or remove the `mod`",
                        slash(&dir.join(format!("{name}.rs")))
                    ),
                ));
            };
            Ok((found, Origin::Module { from: file.to_path_buf(), line }))
        }
        Reference::Include { path, rust, line } => {
            let Some(found) = join_normal(file_dir, &path) else {
                return Err(CodeError::at(
                    file,
                    line,
                    format!("`{path}` lies outside the repository, where no record could be checked; move the file into the repository"),
                ));
            };
            if !root.join(&found).is_file() {
                return Err(CodeError::at(
                    file,
                    line,
                    format!("the included file `{}` does not exist", slash(&found)),
                ));
            }
            Ok((found, Origin::Include { from: file.to_path_buf(), line, rust }))
        }
    }
}

/// A package manifest without what the binary's build ignores.
fn package_part(value: &toml::Value) -> toml::Value {
    let mut v = value.clone();
    if let Some(t) = v.as_table_mut() {
        for k in ["dev-dependencies", "test", "bench", "example", "badges"] {
            t.remove(k);
        }
        if let Some(targets) = t.get_mut("target").and_then(|x| x.as_table_mut()) {
            for (_, spec) in targets.iter_mut() {
                if let Some(spec) = spec.as_table_mut() {
                    spec.remove("dev-dependencies");
                }
            }
        }
        if let Some(p) = t.get_mut("package").and_then(|x| x.as_table_mut()) {
            for k in [
                "description",
                "authors",
                "license",
                "license-file",
                "readme",
                "homepage",
                "repository",
                "documentation",
                "keywords",
                "categories",
                "metadata",
                "publish",
                "exclude",
                "include",
            ] {
                p.remove(k);
            }
        }
    }
    v
}

fn library_root(root: &Path, dir: &Path, value: &toml::Value) -> Option<PathBuf> {
    let declared = value.get("lib").and_then(|l| l.get("path")).and_then(|p| p.as_str());
    let path = match declared {
        Some(p) => join_normal(dir, p)?,
        None => dir.join("src").join("lib.rs"),
    };
    root.join(&path).is_file().then_some(path)
}

fn build_script(root: &Path, dir: &Path, value: &toml::Value) -> Option<PathBuf> {
    let declared = value.get("package").and_then(|p| p.get("build"));
    let path = match declared {
        Some(toml::Value::Boolean(false)) => return None,
        Some(toml::Value::String(p)) => join_normal(dir, p)?,
        _ => dir.join("build.rs"),
    };
    root.join(&path).is_file().then_some(path)
}

/// A TOML file, with its text (for the line of a key).
fn read_toml(root: &Path, rel: &Path) -> Result<(toml::Value, String), CodeError> {
    let text = std::fs::read_to_string(root.join(rel))
        .map_err(|e| CodeError::at(rel, 1, format!("cannot read it ({e})")))?;
    let value = toml::from_str::<toml::Value>(&text).map_err(|e| {
        let line = e.span().map_or(1, |s| text[..s.start.min(text.len())].lines().count().max(1));
        CodeError::at(rel, line, format!("it is not valid TOML ({}); fix it", e.message()))
    })?;
    Ok((value, text))
}

fn to_json(value: &toml::Value) -> serde_json::Value {
    serde_json::to_value(value).unwrap_or(serde_json::Value::Null)
}

fn hash_json(value: &serde_json::Value) -> String {
    // serde_json's maps are sorted, so equal configurations give equal text.
    Fingerprint::of(value.to_string().as_bytes()).hex()
}

fn canonical(value: &toml::Value) -> String {
    hash_json(&to_json(value))
}

/// The files a dep-info file lists, as written: rustc's (`deps/BIN-HASH.d`, relative to
/// the workspace root where it ran, or absolute) or cargo's (`release/BIN.d`, absolute).
/// The format is make's: `target: dep dep …`, with `\ ` for a space in a path; rustc's
/// `# env-dep:` lines are comments.
pub fn dep_info(text: &str) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = rules(text).flat_map(|(_, deps)| paths(deps)).collect();
    out.sort();
    out.dedup();
    out
}

/// Whether the dep-info `text` rustc wrote is whole: rustc ends it with an empty rule
/// (`file:`) for each file it lists, so a file that another build is rewriting (empty, or
/// cut short) lists none, or lacks one.
pub fn dep_info_is_whole(text: &str) -> bool {
    let listed = dep_info(text);
    let ended: BTreeSet<PathBuf> = rules(text)
        .filter(|(_, deps)| deps.trim().is_empty())
        .flat_map(|(target, _)| paths(target))
        .collect();
    !listed.is_empty() && listed.iter().all(|f| ended.contains(f))
}

/// Each rule of a dep-info text: its target and its dependencies, as written.
fn rules(text: &str) -> impl Iterator<Item = (&str, &str)> {
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| find_target_colon(l).map(|colon| (&l[..colon], &l[colon + 1..])))
}

/// The paths of a dep-info rule's side: separated by spaces, `\ ` a space in a path.
fn paths(side: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut current = String::new();
    let mut chars = side.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek().is_some_and(|n| *n == ' ' || *n == '\\' || *n == '#') => {
                current.push(chars.next().unwrap_or(' '));
            }
            ' ' | '\t' => {
                if !current.is_empty() {
                    out.push(PathBuf::from(std::mem::take(&mut current)));
                }
            }
            _ => current.push(c),
        }
    }
    if !current.is_empty() {
        out.push(PathBuf::from(current));
    }
    out
}

/// The `:` that ends a dep-info line's target (not one inside an escaped path).
fn find_target_colon(line: &str) -> Option<usize> {
    let bytes = line.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'\\' => i += 2,
            b':' if bytes.get(i + 1).is_none_or(|b| *b == b' ' || *b == b'\t') => return Some(i),
            _ => i += 1,
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refs(text: &str) -> Vec<Reference> {
        references(text.parse().unwrap(), Path::new("d"), Path::new("d"))
    }

    #[test]
    fn modules_includes_and_test_code() {
        let found = refs(
            "mod a;\n#[cfg(test)]\nmod tests;\n#[path = \"x/y.rs\"]\npub(crate) mod b;\n\
             #[cfg(not(test))] mod c;\nmod inline { mod deep; }\n\
             #[cfg(test)] mod t { const X: &str = include_str!(\"t.txt\"); }\n\
             fn f() { let s = include_str!(\"data.txt\"); include!(\"gen.rs\"); }\n",
        );
        let names: Vec<String> = found
            .iter()
            .map(|r| match r {
                Reference::Module { dir, name, path, .. } => {
                    format!("mod {}/{name} {}", slash(dir), path.clone().unwrap_or_default())
                }
                Reference::Include { path, rust, line } => format!("include {path} {rust} {line}"),
            })
            .collect();
        assert_eq!(
            names,
            vec![
                "mod d/a ",
                "mod d/b x/y.rs",
                "mod d/c ",
                "mod d/inline/deep ",
                "include data.txt false 9",
                "include gen.rs true 9",
            ]
        );
    }

    #[test]
    fn a_test_only_file_has_no_references() {
        assert_eq!(refs("#![cfg(test)]\nmod a;\n"), vec![]);
    }

    #[test]
    fn rustcs_dep_info_is_whole_with_an_empty_rule_for_each_file() {
        let whole = "/t/deps/app-0123456789abcdef.d: src/main.rs src/a\\ b.rs\n\n\
                     /t/deps/app-0123456789abcdef: src/main.rs src/a\\ b.rs\n\n\
                     src/main.rs:\nsrc/a\\ b.rs:\n\n# env-dep:X=1\n";
        assert!(dep_info_is_whole(whole));
        let cut = whole.find("src/a\\ b.rs:").unwrap();
        assert!(!dep_info_is_whole(&whole[..cut]), "cut before the last file's rule");
        assert!(!dep_info_is_whole(&whole[..20]));
        assert!(!dep_info_is_whole(""));
    }

    #[test]
    fn dep_info_lists_every_file_once() {
        let text = "/t/release/app: /r/src/main.rs /r/a\\ b.rs /r/src/main.rs\n\n/r/src/main.rs:\n# env-dep:X=a: b\n";
        assert_eq!(
            dep_info(text),
            vec![PathBuf::from("/r/a b.rs"), PathBuf::from("/r/src/main.rs")]
        );
    }
}
