//! The two cargo files the code fingerprint needs: a package's `Cargo.toml` (its name, its
//! binaries, its normal and build dependencies) and the workspace's `Cargo.lock` (every
//! resolved package with its version and dependencies); and, for the check against a real
//! build, what `cargo build --message-format=json` and `cargo metadata` say about where
//! the build's dep-info files are.
//!
//! The cargo files are read with the `toml` crate into the few fields the fingerprint
//! needs. Anything that is not TOML is an error naming `file:line`.
//!
//! Entry points: [`manifest`], [`lockfile`], [`Messages`] and [`layout`].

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
    /// The line that lists it (1 when it cannot be told).
    pub line: usize,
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

/// The line of `text` (a cargo file) where `key` is set: `key = ...`, `key.x = ...` or
/// `[table.key]`; 1 when none is.
pub fn key_line(text: &str, key: &str) -> usize {
    text.lines()
        .position(|l| {
            let l = l.trim_start();
            l.starts_with(key) && l[key.len()..].trim_start().starts_with(['=', '.', ']'])
        })
        .map_or(1, |i| i + 1)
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
                line: key_line(text, &name),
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

/// A message of `cargo build --message-format=json` about a path package, as far as the
/// dep-info of the build needs: the binary, every other unit (its path dependencies'
/// libraries, build scripts), and each build script's run.
///
/// Cargo names a path package's units by the package's path relative to the workspace, so
/// checkouts of one repository that share a target directory share these units (and the
/// binary cargo copies up to `TARGET/release/BIN`): another checkout's build may rewrite
/// them as soon as this build is done. What rustc wrote for a unit lists the files
/// relative to the workspace; the `TARGET/release/BIN.d` cargo writes beside the binary
/// lists them with the absolute paths of whichever checkout built last, and every build
/// rewrites it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Message {
    /// The binary of the `[[bin]]` asked for, where cargo put it.
    Binary(PathBuf),
    /// Another unit of a path package.
    Unit(Unit),
    /// A path package's build script ran.
    ScriptRun {
        /// The package's directory.
        package_dir: PathBuf,
        /// The run's `OUT_DIR`.
        out_dir: PathBuf,
    },
}

/// One compiled unit of a path package.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unit {
    /// The crate's name as rustc names its files (`-` as `_`).
    pub crate_name: String,
    /// The files cargo reports it wrote.
    pub filenames: Vec<PathBuf>,
}

/// Reads cargo's JSON messages one line at a time, as cargo writes them.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Messages {
    /// Package id → its directory, for the build script runs (cargo reports a build
    /// script's compilation before its run).
    package_dirs: BTreeMap<String, PathBuf>,
}

impl Messages {
    /// The message of one line of cargo's output; `None` for a line that is not about a
    /// path package. `bin` is the `[[bin]]` that was asked for.
    pub fn read_line(&mut self, line: &str, bin: &str) -> Option<Message> {
        let message = serde_json::from_str::<serde_json::Value>(line).ok()?;
        let package = message["package_id"].as_str().filter(|p| p.starts_with("path+"))?;
        match message["reason"].as_str()? {
            "compiler-artifact" => {
                let target = &message["target"];
                let name = target["name"].as_str().unwrap_or_default();
                let is_bin =
                    target["kind"].as_array().is_some_and(|k| k.iter().any(|k| k == "bin"));
                if let Some(dir) =
                    message["manifest_path"].as_str().and_then(|m| Path::new(m).parent())
                {
                    self.package_dirs.insert(package.to_string(), dir.to_path_buf());
                }
                if let (true, true, Some(exe)) =
                    (is_bin, name == bin, message["executable"].as_str())
                {
                    return Some(Message::Binary(PathBuf::from(exe)));
                }
                let filenames = message["filenames"].as_array().into_iter().flatten();
                Some(Message::Unit(Unit {
                    crate_name: name.replace('-', "_"),
                    filenames: filenames.filter_map(|f| f.as_str()).map(PathBuf::from).collect(),
                }))
            }
            "build-script-executed" => Some(Message::ScriptRun {
                package_dir: self.package_dirs.get(package)?.clone(),
                out_dir: PathBuf::from(message["out_dir"].as_str()?),
            }),
            _ => None,
        }
    }
}

/// Whether `text` is a cargo unit's hash: 16 hexadecimal digits.
fn is_unit_hash(text: &str) -> bool {
    text.len() == 16 && text.bytes().all(|b| b.is_ascii_hexdigit())
}

/// A cargo unit's hash as it ends a file or directory name: `NAME-0123456789abcdef`.
fn unit_hash(name: &str) -> Option<&str> {
    name.rsplit_once('-').map(|(_, hash)| hash).filter(|hash| is_unit_hash(hash))
}

/// The dep-info file rustc wrote for the unit of the crate `crate_name` whose output is
/// `file`: `DIR/CRATE-HASH.d` beside `DIR/libCRATE-HASH.rlib` or `DIR/CRATE-HASH`, and
/// beside a build script's `build/PKG-HASH/build-script-build`,
/// `build/PKG-HASH/build_script_build-HASH.d`. `None` when the name has no hash.
pub fn unit_dep_info(crate_name: &str, file: &Path) -> Option<PathBuf> {
    let dir = file.parent()?;
    let stem = file.file_stem()?.to_str()?;
    let hash = unit_hash(stem).or_else(|| unit_hash(dir.file_name()?.to_str()?))?;
    Some(dir.join(format!("{crate_name}-{hash}.d")))
}

/// The unit in `deps` of the binary crate `crate_name` that `exe`, the binary cargo
/// reported (open), was copied up from: `deps/CRATE-HASH`, the same file on Unix (cargo
/// hard-links it), the same bytes elsewhere.
pub fn binary_unit(deps: &Path, crate_name: &str, exe: &std::fs::File) -> Option<PathBuf> {
    let mut candidates: Vec<PathBuf> = std::fs::read_dir(deps)
        .ok()?
        .filter_map(Result::ok)
        .filter(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let name = name.strip_suffix(std::env::consts::EXE_SUFFIX).unwrap_or(&name);
            name.strip_prefix(crate_name)
                .and_then(|rest| rest.strip_prefix('-'))
                .is_some_and(is_unit_hash)
        })
        .map(|e| e.path())
        .collect();
    candidates.sort();
    candidates.into_iter().find(|path| is_same_file(exe, path))
}

#[cfg(unix)]
fn is_same_file(file: &std::fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn is_same_file(file: &std::fs::File, path: &Path) -> bool {
    use std::io::{Read, Seek};
    let mut file = file;
    let mut bytes = Vec::new();
    let read =
        file.rewind().and_then(|()| file.read_to_end(&mut bytes)).and_then(|_| file.rewind());
    read.is_ok() && std::fs::read(path).is_ok_and(|b| b == bytes)
}

/// The paths a build script's run named with `cargo:rerun-if-changed=` (or
/// `cargo::rerun-if-changed=`), as written (relative to its package), from the `output`
/// file cargo keeps beside the run's `OUT_DIR`.
pub fn rerun_if_changed(out_dir: &Path) -> Vec<String> {
    let output = out_dir.with_file_name("output");
    let text = std::fs::read_to_string(output).unwrap_or_default();
    text.lines()
        .filter_map(|l| {
            l.strip_prefix("cargo::rerun-if-changed=")
                .or_else(|| l.strip_prefix("cargo:rerun-if-changed="))
        })
        .map(str::to_string)
        .collect()
}

/// Where a workspace builds, from `cargo metadata --format-version 1 --no-deps`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    /// The workspace root: rustc runs there, and its dep-info is relative to it.
    pub workspace_root: PathBuf,
    /// The target directory: the binaries cargo reports.
    pub target_dir: PathBuf,
    /// The build directory: the units (`deps/`, `build/`); the target directory unless
    /// `build.build-dir` says otherwise (a cargo too old to have one has none).
    pub build_dir: PathBuf,
}

/// Read `cargo metadata`'s JSON into a [`Layout`]; `None` when it lacks the fields.
pub fn layout(json: &str) -> Option<Layout> {
    let value: serde_json::Value = serde_json::from_str(json).ok()?;
    let path = |key: &str| value[key].as_str().map(PathBuf::from);
    let target_dir = path("target_directory")?;
    Some(Layout {
        workspace_root: path("workspace_root")?,
        build_dir: path("build_directory").unwrap_or_else(|| target_dir.clone()),
        target_dir,
    })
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

    #[test]
    fn messages_name_the_binary_and_the_path_units() {
        let lines = [
            r#"{"reason":"compiler-artifact","package_id":"registry+https://github.com/rust-lang/crates.io-index#rand@0.8.5","manifest_path":"/h/rand/Cargo.toml","target":{"kind":["lib"],"name":"rand"},"filenames":["/t/release/deps/librand-0123456789abcdef.rlib"],"executable":null}"#,
            r#"{"reason":"compiler-artifact","package_id":"path+file:///r/core#0.1.0","manifest_path":"/r/core/Cargo.toml","target":{"kind":["custom-build"],"name":"build-script-build"},"filenames":["/t/release/build/core-1111111111111111/build-script-build"],"executable":null}"#,
            r#"{"reason":"build-script-executed","package_id":"path+file:///r/core#0.1.0","out_dir":"/t/release/build/core-2222222222222222/out"}"#,
            r#"{"reason":"compiler-artifact","package_id":"path+file:///r/core#0.1.0","manifest_path":"/r/core/Cargo.toml","target":{"kind":["lib"],"name":"my-core"},"filenames":["/t/release/deps/libmy_core-3333333333333333.rlib"],"executable":null}"#,
            r#"{"reason":"compiler-artifact","package_id":"path+file:///r/app#0.1.0","manifest_path":"/r/app/Cargo.toml","target":{"kind":["bin"],"name":"app"},"filenames":["/t/release/app"],"executable":"/t/release/app"}"#,
            "not a message",
            r#"{"reason":"build-finished","success":true}"#,
        ];
        let mut reader = Messages::default();
        let got: Vec<Message> = lines.iter().filter_map(|l| reader.read_line(l, "app")).collect();
        let unit = |name: &str, file: &str| {
            Message::Unit(Unit { crate_name: name.to_string(), filenames: vec![file.into()] })
        };
        assert_eq!(
            got,
            vec![
                unit(
                    "build_script_build",
                    "/t/release/build/core-1111111111111111/build-script-build"
                ),
                Message::ScriptRun {
                    package_dir: "/r/core".into(),
                    out_dir: "/t/release/build/core-2222222222222222/out".into()
                },
                unit("my_core", "/t/release/deps/libmy_core-3333333333333333.rlib"),
                Message::Binary("/t/release/app".into()),
            ]
        );
    }

    #[test]
    fn each_unit_has_its_dep_info_beside_it() {
        let at = |name: &str, file: &str| unit_dep_info(name, Path::new(file));
        assert_eq!(
            at("my_core", "/t/release/deps/libmy_core-3333333333333333.rlib"),
            Some(PathBuf::from("/t/release/deps/my_core-3333333333333333.d"))
        );
        assert_eq!(
            at("app", "/t/release/deps/app-4444444444444444"),
            Some(PathBuf::from("/t/release/deps/app-4444444444444444.d"))
        );
        assert_eq!(
            at("build_script_build", "/t/release/build/core-1111111111111111/build-script-build"),
            Some(PathBuf::from(
                "/t/release/build/core-1111111111111111/build_script_build-1111111111111111.d"
            ))
        );
        assert_eq!(at("app", "/t/release/app"), None, "a copied-up binary names no unit");
    }

    #[test]
    fn the_binary_unit_is_the_file_cargo_copied_up() {
        let dir = tempfile::tempdir().unwrap();
        let deps = dir.path().join("deps");
        std::fs::create_dir(&deps).unwrap();
        let exe = std::env::consts::EXE_SUFFIX;
        for (name, bytes) in [
            (format!("app-aaaaaaaaaaaaaaaa{exe}"), "other"),
            (format!("app-bbbbbbbbbbbbbbbb{exe}"), "mine!"),
            ("app-bbbbbbbbbbbbbbbb.d".to_string(), "mine!"),
            (format!("app-helper{exe}"), "mine!"),
            (format!("apple-cccccccccccccccc{exe}"), "mine!"),
        ] {
            std::fs::write(deps.join(name), bytes).unwrap();
        }
        let unit = deps.join(format!("app-bbbbbbbbbbbbbbbb{exe}"));
        let copied_up = dir.path().join(format!("app{exe}"));
        std::fs::hard_link(&unit, &copied_up).unwrap();
        let open = std::fs::File::open(&copied_up).unwrap();
        assert_eq!(binary_unit(&deps, "app", &open), Some(unit));
        std::fs::write(dir.path().join("none"), "none!").unwrap();
        let none = std::fs::File::open(dir.path().join("none")).unwrap();
        assert_eq!(binary_unit(&deps, "app", &none), None);
    }

    #[test]
    fn build_script_runs_name_what_they_read_and_metadata_where_the_build_is() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("output"),
            "cargo:rerun-if-changed=data.txt\ncargo:rustc-cfg=x\ncargo::rerun-if-changed=build.rs\n",
        )
        .unwrap();
        assert_eq!(rerun_if_changed(&dir.path().join("out")), ["data.txt", "build.rs"]);

        let json = r#"{"workspace_root":"/r","target_directory":"/t","build_directory":"/b"}"#;
        let l = layout(json).unwrap();
        assert_eq!(
            (l.workspace_root, l.target_dir, l.build_dir),
            ("/r".into(), "/t".into(), "/b".into())
        );
        let older = layout(r#"{"workspace_root":"/r","target_directory":"/t"}"#).unwrap();
        assert_eq!(older.build_dir, PathBuf::from("/t"), "no build directory: the target's");
        assert_eq!(layout("{}"), None);
    }
}
