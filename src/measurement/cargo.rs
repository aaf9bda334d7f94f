//! The two cargo files the code fingerprint needs: a package's `Cargo.toml` (its name, its
//! binaries, its normal and build dependencies) and the workspace's `Cargo.lock` (every
//! resolved package with its version and dependencies).
//!
//! Both are read with the `toml` crate into the few fields the fingerprint needs.
//! Anything that is not TOML is an error naming `file:line`.
//!
//! Entry points: [`manifest`] and [`lockfile`].

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What the fingerprint needs from a `Cargo.toml`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Manifest {
    /// `[package] name`.
    pub name: String,
    /// Every `[[bin]]`: (name, path as written).
    pub bins: Vec<(String, String)>,
    /// Normal and build dependencies (not dev-dependencies), any target.
    pub dependencies: Vec<Dependency>,
    /// The whole manifest, for what the build reads beyond these (features, profiles,
    /// the library's and build script's paths).
    pub document: toml::Table,
}

/// One dependency of a manifest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Dependency {
    /// The key it is listed under.
    pub key: String,
    /// The package's name (`package = "..."` when renamed, else the key).
    pub package: String,
    /// `path = "..."`, relative to the manifest's directory, for path dependencies.
    pub path: Option<String>,
    /// `workspace = true`: the rest is in the workspace's `[workspace.dependencies]`.
    pub workspace: bool,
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
    /// `checksum`, for registry packages.
    pub checksum: Option<String>,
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

/// A cargo file as TOML, with only what the fingerprint needs (other keys are ignored).
mod raw {
    use std::collections::BTreeMap;

    use serde::Deserialize;

    #[derive(Deserialize, Default)]
    pub struct Manifest {
        pub package: Option<Package>,
        #[serde(default)]
        pub bin: Vec<Bin>,
        #[serde(flatten)]
        pub dependencies: DependencyTables,
        #[serde(default)]
        pub target: BTreeMap<String, DependencyTables>,
    }

    #[derive(Deserialize, Default)]
    pub struct DependencyTables {
        #[serde(default)]
        pub dependencies: BTreeMap<String, Dependency>,
        #[serde(default, rename = "build-dependencies")]
        pub build_dependencies: BTreeMap<String, Dependency>,
    }

    #[derive(Deserialize)]
    pub struct Package {
        pub name: Option<toml::Value>,
    }

    #[derive(Deserialize)]
    pub struct Bin {
        pub name: Option<String>,
        pub path: Option<String>,
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    pub enum Dependency {
        Version(#[allow(dead_code)] String),
        Table { package: Option<String>, path: Option<String>, workspace: Option<bool> },
    }

    #[derive(Deserialize)]
    pub struct Lockfile {
        #[serde(default)]
        pub package: Vec<Package1>,
    }

    #[derive(Deserialize)]
    pub struct Package1 {
        pub name: Option<String>,
        pub version: Option<String>,
        pub source: Option<String>,
        pub checksum: Option<String>,
        #[serde(default)]
        pub dependencies: Vec<String>,
    }
}

/// A TOML error as a [`CargoError`] at its line.
fn toml_error(path: &Path, text: &str, e: &toml::de::Error, fix: &str) -> CargoError {
    let line = e.span().map_or(1, |span| text[..span.start.min(text.len())].lines().count().max(1));
    let line = match e.span() {
        Some(span) if text[..span.start.min(text.len())].ends_with('\n') => line + 1,
        _ => line,
    };
    CargoError {
        path: path.to_path_buf(),
        line,
        message: format!("{}; {fix}", e.message().trim_end_matches('\n')),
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
    let error = |e: toml::de::Error| toml_error(path, text, &e, "fix the manifest's TOML");
    let document: toml::Table = toml::from_str(text).map_err(error)?;
    let raw: raw::Manifest = toml::from_str(text).map_err(error)?;
    let name = match raw.package.and_then(|p| p.name) {
        Some(toml::Value::String(name)) => name,
        Some(_) => {
            let line =
                text.lines().position(|l| l.trim_start().starts_with("name")).map_or(1, |i| i + 1);
            return Err(CargoError {
                path: path.to_path_buf(),
                line,
                message: "`name` must be a string".to_string(),
            });
        }
        None => String::new(),
    };
    let bins = raw
        .bin
        .into_iter()
        .map(|b| (b.name.unwrap_or_default(), b.path.unwrap_or_default()))
        .collect();
    let mut manifest = Manifest { name, bins, dependencies: Vec::new(), document };
    let tables = std::iter::once(raw.dependencies).chain(raw.target.into_values());
    for t in tables {
        for (name, dep) in t.dependencies.into_iter().chain(t.build_dependencies) {
            let (package, dep_path, workspace) = match dep {
                raw::Dependency::Version(_) => (None, None, None),
                raw::Dependency::Table { package, path, workspace } => (package, path, workspace),
            };
            manifest.dependencies.push(Dependency {
                package: package.unwrap_or_else(|| name.clone()),
                key: name,
                path: dep_path,
                workspace: workspace.unwrap_or(false),
            });
        }
    }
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
    let fix = "regenerate the file with `cargo generate-lockfile`";
    let raw: raw::Lockfile = toml::from_str(text).map_err(|e| toml_error(path, text, &e, fix))?;
    let mut packages = Vec::with_capacity(raw.package.len());
    for (i, pkg) in raw.package.into_iter().enumerate() {
        let (Some(name), Some(version)) = (pkg.name, pkg.version) else {
            let line = text
                .lines()
                .enumerate()
                .filter(|(_, l)| l.trim() == "[[package]]")
                .nth(i)
                .map_or(1, |(n, _)| n + 1);
            return Err(CargoError {
                path: path.to_path_buf(),
                line,
                message: format!("a `[[package]]` without name or version; {fix}"),
            });
        };
        packages.push(LockedPackage {
            name,
            version,
            source: pkg.source,
            checksum: pkg.checksum,
            dependencies: pkg.dependencies,
        });
    }
    Ok(Lockfile { packages })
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

/// Why the code fingerprint cannot be computed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}:{line}: {message}", path.display())]
pub struct CodeError {
    /// The file, relative to the repository root.
    pub path: PathBuf,
    /// 1-based line.
    pub line: usize,
    /// What is wrong, ending with what to do.
    pub message: String,
}

impl CodeError {
    pub fn at(path: impl Into<PathBuf>, line: usize, message: impl Into<String>) -> CodeError {
        CodeError { path: path.into(), line, message: message.into() }
    }
}

/// A cargo file's error, its path relative to the repository `root`.
pub fn cargo_error(root: &Path, e: CargoError) -> CodeError {
    let path = e.path.strip_prefix(root).map(Path::to_path_buf).unwrap_or(e.path);
    CodeError { path, line: e.line, message: e.message }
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
        let mut names: Vec<&str> = m.dependencies.iter().map(|d| d.package.as_str()).collect();
        names.sort();
        assert_eq!(
            names,
            vec!["cc", "clap", "features", "geom", "libc", "rayon", "real-name", "sub"]
        );
        let path_of =
            |p: &str| m.dependencies.iter().find(|d| d.package == p).unwrap().path.clone();
        assert_eq!(path_of("geom").as_deref(), Some("../common/geom"));
        assert_eq!(path_of("sub").as_deref(), Some("../sub"));
        assert_eq!(path_of("rayon"), None);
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
        assert_eq!(err.line, 1, "the package's header: {err}");
        let err =
            parse_lockfile(Path::new("Cargo.lock"), "[[package]]\ndependencies = [\n \"a\",\n")
                .unwrap_err();
        assert_eq!(err.line, 3, "where the `]` is missing: {err}");
        assert!(err.message.contains("unclosed array"), "{err}");
    }
}
