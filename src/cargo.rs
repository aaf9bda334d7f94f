//! The two cargo files the code fingerprint needs: a package's `Cargo.toml` (its name, its
//! binaries, its normal and build dependencies) and the workspace's `Cargo.lock` (every
//! resolved package with its version and dependencies).
//!
//! Both are read by small line-oriented parsers that understand exactly the TOML that
//! cargo writes and that manifests use in practice (tables, arrays of tables, strings,
//! inline tables, multi-line arrays). Anything they cannot read is an error naming
//! `file:line`.
//!
//! Entry points: [`manifest`] and [`lockfile`].

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What the fingerprint needs from a `Cargo.toml`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Manifest {
    /// `[package] name`.
    pub name: String,
    /// Every `[[bin]]`: (name, path as written).
    pub bins: Vec<(String, String)>,
    /// Normal and build dependencies (not dev-dependencies), any target.
    pub dependencies: Vec<Dependency>,
}

/// One dependency of a manifest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Dependency {
    /// The package's name (`package = "..."` when renamed, else the key).
    pub package: String,
    /// `path = "..."`, relative to the manifest's directory, for path dependencies.
    pub path: Option<String>,
}

/// One `[[package]]` of a `Cargo.lock`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LockedPackage {
    /// Its name.
    pub name: String,
    /// Its version.
    pub version: String,
    /// `source`, absent for workspace and path packages.
    pub source: Option<String>,
    /// Its dependencies as cargo writes them: `name`, `name version` or
    /// `name version (source)`.
    pub dependencies: Vec<String>,
}

/// A parsed `Cargo.lock`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Lockfile {
    /// Every package, in file order.
    pub packages: Vec<LockedPackage>,
}

/// A cargo file that cannot be read or understood.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}:{line}: {message}", path.display())]
pub struct CargoError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line (1 when the whole file is the problem).
    pub line: usize,
    /// What is wrong, ending with what to do.
    pub message: String,
}

/// A `key = value` line (or the lines of one multi-line value), with its table.
struct Entry {
    /// The current table header, e.g. `dependencies` or `target.'cfg(unix)'.dependencies`.
    table: String,
    /// Whether the header was `[[...]]`, and which occurrence of it this is.
    array_index: Option<usize>,
    key: String,
    value: String,
    line: usize,
}

/// Read `key = value` entries of TOML text, joining multi-line arrays.
fn entries(path: &Path, text: &str) -> Result<Vec<Entry>, CargoError> {
    let error =
        |line: usize, message: String| CargoError { path: path.to_path_buf(), line, message };
    let mut out = Vec::new();
    let mut table = String::new();
    let mut array_index: Option<usize> = None;
    let mut arrays: BTreeMap<String, usize> = BTreeMap::new();
    let mut lines = text.lines().enumerate();
    while let Some((i, raw)) = lines.next() {
        let line_no = i + 1;
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            continue;
        }
        if let Some(rest) = line.strip_prefix("[[") {
            let name = rest.strip_suffix("]]").ok_or_else(|| {
                error(line_no, format!("malformed table header `{line}`; write it as `[[name]]`"))
            })?;
            table = name.trim().to_string();
            let n = arrays.entry(table.clone()).or_insert(0);
            array_index = Some(*n);
            *n += 1;
            continue;
        }
        if let Some(rest) = line.strip_prefix('[') {
            let name = rest.strip_suffix(']').ok_or_else(|| {
                error(line_no, format!("malformed table header `{line}`; write it as `[name]`"))
            })?;
            table = name.trim().to_string();
            array_index = None;
            continue;
        }
        let Some((key, value)) = split_key_value(line) else {
            return Err(error(
                line_no,
                format!("cannot read `{}`; expected `key = value`", line.trim()),
            ));
        };
        let mut value = value.to_string();
        // Multi-line arrays and triple-quoted strings continue until they close.
        while open_brackets(&value) > 0 || value.matches("\"\"\"").count() % 2 == 1 {
            let Some((_, next)) = lines.next() else {
                return Err(error(line_no, format!("the value of `{key}` is never closed")));
            };
            value.push('\n');
            value.push_str(strip_comment(next));
        }
        out.push(Entry {
            table: table.clone(),
            array_index,
            key: key.to_string(),
            value: value.trim().to_string(),
            line: line_no,
        });
    }
    Ok(out)
}

/// The line without a `#` comment (a `#` inside a string is kept).
fn strip_comment(line: &str) -> &str {
    let mut in_string = false;
    let mut escaped = false;
    for (i, c) in line.char_indices() {
        match c {
            '\\' if in_string => escaped = !escaped,
            '"' if !escaped => in_string = !in_string,
            '#' if !in_string => return &line[..i],
            _ => escaped = false,
        }
        if c != '\\' {
            escaped = false;
        }
    }
    line
}

/// Split `key = value` at the first `=` outside quotes.
fn split_key_value(line: &str) -> Option<(&str, &str)> {
    let mut in_string = false;
    for (i, c) in line.char_indices() {
        match c {
            '"' | '\'' => in_string = !in_string,
            '=' if !in_string => {
                let key = line[..i].trim();
                return (!key.is_empty()).then(|| (key, line[i + 1..].trim()));
            }
            _ => {}
        }
    }
    None
}

/// `[` minus `]` outside strings.
fn open_brackets(value: &str) -> i64 {
    let mut depth = 0i64;
    let mut in_string = false;
    for c in value.chars() {
        match c {
            '"' => in_string = !in_string,
            '[' if !in_string => depth += 1,
            ']' if !in_string => depth -= 1,
            _ => {}
        }
    }
    depth
}

/// The contents of a basic string value `"..."` (no escapes beyond `\"` and `\\`).
fn string_value(value: &str) -> Option<String> {
    let inner = value.trim().strip_prefix('"')?.strip_suffix('"')?;
    Some(inner.replace("\\\"", "\"").replace("\\\\", "\\"))
}

/// Every string in an array value `["a", "b"]`.
fn string_array(value: &str) -> Option<Vec<String>> {
    let inner = value.trim().strip_prefix('[')?.strip_suffix(']')?;
    let mut out = Vec::new();
    for part in inner.split(',') {
        let part = part.trim();
        if part.is_empty() {
            continue;
        }
        out.push(string_value(part)?);
    }
    Some(out)
}

/// The string value of `key` in an inline table `{ a = "x", b = 1 }`.
fn inline_string(value: &str, key: &str) -> Option<String> {
    let inner = value.trim().strip_prefix('{')?.strip_suffix('}')?;
    for part in inner.split(',') {
        if let Some((k, v)) = split_key_value(part.trim()) {
            if k == key {
                return string_value(v);
            }
        }
    }
    None
}

/// Whether a table name holds dependencies that are part of a normal build.
fn dependency_table(table: &str) -> Option<Option<&str>> {
    // `dependencies`, `build-dependencies`, `target.X.dependencies`, and the sub-table
    // forms `dependencies.NAME` / `target.X.dependencies.NAME` (the Some(name) case).
    let parts: Vec<&str> = table.split('.').collect();
    let kinds = ["dependencies", "build-dependencies"];
    match parts.as_slice() {
        [kind] if kinds.contains(kind) => Some(None),
        [kind, name] if kinds.contains(kind) => Some(Some(name)),
        ["target", .., kind] if kinds.contains(kind) => Some(None),
        ["target", .., kind, name] if kinds.contains(kind) => Some(Some(name)),
        _ => None,
    }
}

/// Read the `Cargo.toml` at `path`.
pub fn manifest(path: &Path) -> Result<Manifest, CargoError> {
    let text = std::fs::read_to_string(path).map_err(|e| CargoError {
        path: path.to_path_buf(),
        line: 1,
        message: format!("cannot read it ({e}); check that it exists and is readable"),
    })?;
    parse_manifest(path, &text)
}

/// Parse `Cargo.toml` text (`path` is used for messages).
pub fn parse_manifest(path: &Path, text: &str) -> Result<Manifest, CargoError> {
    let mut manifest = Manifest::default();
    let mut bins: BTreeMap<usize, (String, String)> = BTreeMap::new();
    // Sub-table dependencies: name -> (package, path).
    let mut sub: BTreeMap<String, (Option<String>, Option<String>)> = BTreeMap::new();
    for entry in entries(path, text)? {
        match (entry.table.as_str(), entry.key.as_str()) {
            ("package", "name") => {
                manifest.name = string_value(&entry.value).ok_or_else(|| CargoError {
                    path: path.to_path_buf(),
                    line: entry.line,
                    message: "`name` must be a string".to_string(),
                })?;
            }
            ("bin", key @ ("name" | "path")) => {
                let slot = bins.entry(entry.array_index.unwrap_or(0)).or_default();
                let value = string_value(&entry.value).unwrap_or_default();
                if key == "name" {
                    slot.0 = value;
                } else {
                    slot.1 = value;
                }
            }
            (table, key) => match dependency_table(table) {
                Some(None) => {
                    // `name = "1"`, `name = { ... }` or `name.workspace = true`.
                    let name = key.split('.').next().unwrap_or(key).trim_matches('"');
                    let package = inline_string(&entry.value, "package");
                    let dep_path = inline_string(&entry.value, "path");
                    manifest.dependencies.push(Dependency {
                        package: package.unwrap_or_else(|| name.to_string()),
                        path: dep_path,
                    });
                }
                Some(Some(name)) => {
                    let slot = sub.entry(name.trim_matches('"').to_string()).or_default();
                    match key {
                        "package" => slot.0 = string_value(&entry.value),
                        "path" => slot.1 = string_value(&entry.value),
                        _ => {}
                    }
                }
                None => {}
            },
        }
    }
    for (name, (package, dep_path)) in sub {
        manifest.dependencies.push(Dependency { package: package.unwrap_or(name), path: dep_path });
    }
    manifest.bins = bins.into_values().collect();
    if manifest.name.is_empty() {
        return Err(CargoError {
            path: path.to_path_buf(),
            line: 1,
            message: "it has no `[package] name`; measure needs the chapter's own package"
                .to_string(),
        });
    }
    Ok(manifest)
}

/// Read the `Cargo.lock` at `path`.
pub fn lockfile(path: &Path) -> Result<Lockfile, CargoError> {
    let text = std::fs::read_to_string(path).map_err(|e| CargoError {
        path: path.to_path_buf(),
        line: 1,
        message: format!(
            "cannot read it ({e}); run `cargo generate-lockfile` at the workspace root"
        ),
    })?;
    parse_lockfile(path, &text)
}

/// Parse `Cargo.lock` text (`path` is used for messages).
pub fn parse_lockfile(path: &Path, text: &str) -> Result<Lockfile, CargoError> {
    let mut packages: BTreeMap<usize, (LockedPackage, usize)> = BTreeMap::new();
    for entry in entries(path, text)? {
        if entry.table != "package" {
            continue;
        }
        let index = entry.array_index.unwrap_or(0);
        let (pkg, _) = packages.entry(index).or_insert_with(|| {
            (
                LockedPackage {
                    name: String::new(),
                    version: String::new(),
                    source: None,
                    dependencies: Vec::new(),
                },
                entry.line,
            )
        });
        let bad = || CargoError {
            path: path.to_path_buf(),
            line: entry.line,
            message: format!(
                "cannot read `{}`; regenerate the file with `cargo generate-lockfile`",
                entry.key
            ),
        };
        match entry.key.as_str() {
            "name" => pkg.name = string_value(&entry.value).ok_or_else(bad)?,
            "version" => pkg.version = string_value(&entry.value).ok_or_else(bad)?,
            "source" => pkg.source = Some(string_value(&entry.value).ok_or_else(bad)?),
            "dependencies" => pkg.dependencies = string_array(&entry.value).ok_or_else(bad)?,
            _ => {}
        }
    }
    let mut out = Vec::with_capacity(packages.len());
    for (pkg, line) in packages.into_values() {
        if pkg.name.is_empty() || pkg.version.is_empty() {
            return Err(CargoError {
                path: path.to_path_buf(),
                line,
                message: "a `[[package]]` without name or version; regenerate the file with \
                          `cargo generate-lockfile`"
                    .to_string(),
            });
        }
        out.push(pkg);
    }
    Ok(Lockfile { packages: out })
}

impl Lockfile {
    /// The package a dependency entry (`name`, `name version`, `name version (source)`)
    /// refers to.
    pub fn find(&self, entry: &str) -> Option<&LockedPackage> {
        let mut parts = entry.split_whitespace();
        let name = parts.next()?;
        let version = parts.next();
        self.packages.iter().find(|p| p.name == name && version.is_none_or(|v| p.version == v))
    }

    /// The 1-based line of `name = "NAME"` followed by `version = "VERSION"` in `text`.
    pub fn line_of(text: &str, name: &str, version: &str) -> usize {
        let lines: Vec<&str> = text.lines().collect();
        let want_name = format!("name = \"{name}\"");
        let want_version = format!("version = \"{version}\"");
        lines
            .windows(2)
            .position(|w| w[0].trim() == want_name && w[1].trim() == want_version)
            .map_or(1, |i| i + 1)
    }

    /// The transitive closure of what `root` (a workspace package) needs to build:
    /// name → version. `direct` filters a workspace package's locked dependencies to its
    /// normal and build dependencies (the lock also lists dev-dependencies of workspace
    /// members); it is asked for each workspace package reached.
    pub fn closure(
        &self,
        root: &str,
        mut direct: impl FnMut(&str) -> Option<BTreeSet<String>>,
    ) -> BTreeMap<String, String> {
        let mut out: BTreeMap<String, String> = BTreeMap::new();
        let mut seen: BTreeSet<(String, String)> = BTreeSet::new();
        let mut stack: Vec<&LockedPackage> = self.find(root).into_iter().collect();
        while let Some(pkg) = stack.pop() {
            if !seen.insert((pkg.name.clone(), pkg.version.clone())) {
                continue;
            }
            let keep = if pkg.source.is_none() { direct(&pkg.name) } else { None };
            for dep in &pkg.dependencies {
                let name = dep.split_whitespace().next().unwrap_or(dep);
                if keep.as_ref().is_some_and(|k| !k.contains(name)) {
                    continue;
                }
                if let Some(found) = self.find(dep) {
                    stack.push(found);
                }
            }
            if pkg.name != root {
                let version = match out.get(&pkg.name) {
                    // Two versions of one package: record both.
                    Some(v) if *v != pkg.version => {
                        let mut both: Vec<&str> = v.split(", ").collect();
                        both.push(&pkg.version);
                        both.sort_unstable();
                        both.dedup();
                        both.join(", ")
                    }
                    _ => pkg.version.clone(),
                };
                out.insert(pkg.name.clone(), version);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MANIFEST: &str = r#"[package]
name = "walk" # the chapter
version = "0.1.0"
description = "a # in a string"

[[bin]]
name = "walk"
path = "walk.rs"

[dependencies]
geom = { path = "../common/geom" }
clap.workspace = true
rayon = "1"
renamed = { package = "real-name", version = "2" }
features = { version = "1", features = [
    "a",
    "b",
] }

[dependencies.sub]
path = "../sub"

[target.'cfg(unix)'.dependencies]
libc = "0.2"

[build-dependencies]
cc = "1"

[dev-dependencies]
tempfile = "3"
"#;

    #[test]
    fn manifest_dependencies_bins_and_name() {
        let m = parse_manifest(Path::new("Cargo.toml"), MANIFEST).unwrap();
        assert_eq!(m.name, "walk");
        assert_eq!(m.bins, vec![("walk".to_string(), "walk.rs".to_string())]);
        let names: Vec<&str> = m.dependencies.iter().map(|d| d.package.as_str()).collect();
        assert_eq!(
            names,
            vec!["geom", "clap", "rayon", "real-name", "features", "libc", "cc", "sub"]
        );
        assert_eq!(m.dependencies[0].path.as_deref(), Some("../common/geom"));
        assert_eq!(m.dependencies[7].path.as_deref(), Some("../sub"));
    }

    #[test]
    fn manifest_errors_name_the_line() {
        let err =
            parse_manifest(Path::new("C.toml"), "[package]\nname = \"x\"\nwhat\n").unwrap_err();
        assert_eq!(err.line, 3, "{err}");
        let err = parse_manifest(Path::new("C.toml"), "[package]\nversion = \"1\"\n").unwrap_err();
        assert!(err.message.contains("name"), "{err}");
        let err = parse_manifest(Path::new("C.toml"), "[package\nname = \"x\"\n").unwrap_err();
        assert_eq!(err.line, 1, "{err}");
    }

    const LOCK: &str = r#"# This file is automatically @generated by Cargo.
version = 4

[[package]]
name = "app"
version = "0.1.0"
dependencies = [
 "dev-only",
 "lib",
 "rand 0.8.5",
]

[[package]]
name = "lib"
version = "0.1.0"
dependencies = [
 "rand 0.9.0",
]

[[package]]
name = "rand"
version = "0.8.5"
source = "registry+https://github.com/rust-lang/crates.io-index"
dependencies = [
 "rand_core",
]

[[package]]
name = "rand"
version = "0.9.0"
source = "registry+https://github.com/rust-lang/crates.io-index"

[[package]]
name = "rand_core"
version = "0.6.4"
source = "registry+https://github.com/rust-lang/crates.io-index"

[[package]]
name = "dev-only"
version = "1.0.0"
source = "registry+https://github.com/rust-lang/crates.io-index"
"#;

    #[test]
    fn closure_follows_the_lock_and_drops_dev_dependencies() {
        let lock = parse_lockfile(Path::new("Cargo.lock"), LOCK).unwrap();
        assert_eq!(lock.packages.len(), 6);
        assert_eq!(lock.find("rand 0.9.0").unwrap().version, "0.9.0");
        let closure = lock.closure("app", |name| match name {
            "app" => Some(["lib".to_string(), "rand".to_string()].into()),
            _ => None,
        });
        let got: Vec<(&str, &str)> =
            closure.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
        assert_eq!(got, vec![("lib", "0.1.0"), ("rand", "0.8.5, 0.9.0"), ("rand_core", "0.6.4")]);
        assert_eq!(Lockfile::line_of(LOCK, "rand", "0.9.0"), 29);
    }

    #[test]
    fn lock_errors_name_the_line() {
        let err =
            parse_lockfile(Path::new("Cargo.lock"), "[[package]]\nname = \"a\"\n").unwrap_err();
        assert_eq!(err.line, 2, "{err}");
        let err =
            parse_lockfile(Path::new("Cargo.lock"), "[[package]]\ndependencies = [\n \"a\",\n")
                .unwrap_err();
        assert_eq!(err.line, 2, "{err}");
    }
}
