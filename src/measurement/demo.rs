//! A chapter's live demo: a crate in the chapter's `demo/` directory, built for
//! WebAssembly by `cargo xtask build-demo` and committed with its provenance, so that
//! rendering never needs the wasm target; and the gate's check (`stale-demo`) that the
//! committed build is still from the code the tree has.
//!
//! The provenance names every source the build compiled, hashed as the measured records
//! hash theirs ([`code::source_hash`]: Rust by its tokens, anything else by its bytes):
//! the demo crate's `Cargo.toml` and `src/`, and the same of every `chapter/common`
//! crate it depends on, transitively; plus the versions of every package it builds
//! (its closure in `Cargo.lock`), and the sha256 of the two files the build wrote.
//!
//! Entry points: [`check`] (the gate) and [`build`] (the command).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use base64::Engine as _;
use serde::{Deserialize, Serialize};

use crate::diagnostics::Finding;
use crate::measurement::cargo::{self, Manifest};
use crate::measurement::code::{self, MANIFEST};
use crate::measurement::finding::MeasurementKind;
use crate::tree::chapter::Chapter;
use crate::tree::fingerprint::Fingerprint;

/// The demo's directory in a chapter (the crate, its committed build, the poster).
pub const DEMO_DIR: &str = "demo";
/// The provenance of the committed build, in [`DEMO_DIR`].
pub const PROVENANCE_FILE: &str = "provenance.json";
/// The target the demo is built for.
pub const TARGET: &str = "wasm32-unknown-unknown";
/// The cargo profile of the build (the workspace's `[profile.wasm-demo]`: small).
pub const PROFILE: &str = "wasm-demo";
/// Set for the demo crate's own tests when `build-demo` runs them: tests that write the
/// expected values the wasm build is checked against write them then.
pub const WRITE_EXPECTED_ENV: &str = "CHAPTERKIT_DEMO_WRITE_EXPECTED";
/// The global the sibling script assigns the wasm's base64 to (`globalThis[...]`), so a
/// page opened from `file://` can load the module without `fetch`.
pub const SCRIPT_GLOBAL: &str = "chapterDemoWasm";

/// Version of [`Provenance`]'s layout.
const SCHEMA: u32 = 1;

/// What `build-demo` records about a build, in `demo/provenance.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// Layout version.
    pub schema: u32,
    /// The demo crate's package.
    pub package: String,
    /// The target it was built for.
    pub target: String,
    /// The module's file name in `demo/`.
    pub wasm: String,
    /// sha256 of the module.
    pub wasm_sha256: String,
    /// The sibling script's file name in `demo/`.
    pub script: String,
    /// sha256 of the script.
    pub script_sha256: String,
    /// Source (relative to the repository root) → sha256 of its tokens or bytes.
    pub files: BTreeMap<String, String>,
    /// Package → version, for every package the demo builds.
    pub dependencies: BTreeMap<String, String>,
    /// `rustc --version` of the build (informative; not compared).
    pub rustc: String,
}

/// Why the demo could not be built or its sources read.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// A source or cargo file could not be read.
    #[error(transparent)]
    Code(#[from] crate::measurement::cargo::CodeError),
    /// A file could not be read or written.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// What was being done.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A tool (rustup, cargo, rustc) failed or is missing.
    #[error("`{command}` failed: {message}")]
    Tool {
        /// The command line.
        command: String,
        /// What happened, ending with what to do.
        message: String,
    },
    /// No chapter has a demo crate (or not the one asked for).
    #[error("{0}")]
    NoDemo(String),
}

/// The demo crate's directory (relative to the root), when the chapter has one: a
/// `demo/Cargo.toml`.
pub fn crate_dir(chapter: &Chapter) -> Option<PathBuf> {
    let dir = chapter.dir.join(DEMO_DIR);
    chapter.root.join(&dir).join(MANIFEST).is_file().then_some(dir)
}

/// The demo's sources now: its package, and the `files` and `dependencies` of a
/// [`Provenance`].
pub struct Sources {
    /// The demo crate's manifest.
    pub manifest: Manifest,
    /// As [`Provenance::files`].
    pub files: BTreeMap<String, String>,
    /// As [`Provenance::dependencies`].
    pub dependencies: BTreeMap<String, String>,
}

/// Hash what a build of the demo crate at `dir` (relative to `root`) compiles, the way a
/// measured binary's inputs are hashed ([`code::compiled_files`]).
pub fn sources(root: &Path, dir: &Path) -> Result<Sources, DemoError> {
    let manifest = cargo::manifest(&root.join(dir).join(MANIFEST))
        .map_err(|e| crate::measurement::cargo::cargo_error(root, e))?;
    let (lock, _) = code::workspace_lock(root)?;
    let compiled =
        code::compiled_files(root, dir, &manifest, (&dir.join("src").join("lib.rs"), None), &lock)?;
    Ok(Sources { manifest, files: compiled.files, dependencies: compiled.dependencies })
}

/// The gate's findings for `chapter`'s demo: none without a demo crate; otherwise one
/// `stale-demo` when the committed build is missing, edited, or from other sources.
pub fn check(chapter: &Chapter) -> Vec<Finding> {
    let Some(dir) = crate_dir(chapter) else {
        return Vec::new();
    };
    let root = &chapter.root;
    let at = dir.join(PROVENANCE_FILE);
    let finding = |changes: Vec<String>| {
        vec![Finding::in_chapter(chapter.id(), &at, 1, MeasurementKind::StaleDemo { changes })]
    };
    let Ok(text) = std::fs::read_to_string(root.join(&at)) else {
        return finding(vec![format!(
            "`{}` is missing (the demo was never built)",
            crate::paths::slash(&at)
        )]);
    };
    let recorded: Provenance = match serde_json::from_str(&text) {
        Ok(p) => p,
        Err(e) => {
            let line = e.line().max(1);
            let what =
                format!("`{}`:{line} is not a provenance file ({e})", crate::paths::slash(&at));
            return finding(vec![what]);
        }
    };
    let mut changes = Vec::new();
    for (name, sha) in
        [(&recorded.wasm, &recorded.wasm_sha256), (&recorded.script, &recorded.script_sha256)]
    {
        let rel = dir.join(name);
        match std::fs::read(root.join(&rel)) {
            Ok(bytes) if Fingerprint::of(&bytes).hex() == *sha => {}
            Ok(_) => {
                changes.push(format!("`{}` was edited after the build", crate::paths::slash(&rel)))
            }
            Err(_) => changes.push(format!("`{}` is missing", crate::paths::slash(&rel))),
        }
    }
    match sources(root, &dir) {
        Ok(now) => changes.extend(differences(&recorded, &now)),
        Err(e) => changes.push(format!("its sources cannot be read ({e})")),
    }
    if changes.is_empty() {
        Vec::new()
    } else {
        finding(changes)
    }
}

/// What differs between a recorded build and the sources now: files, then versions.
pub fn differences(recorded: &Provenance, now: &Sources) -> Vec<String> {
    let mut out = Vec::new();
    let keys: BTreeSet<&String> = recorded.files.keys().chain(now.files.keys()).collect();
    for k in keys {
        match (recorded.files.get(k), now.files.get(k)) {
            (Some(a), Some(b)) if a == b => {}
            (Some(_), Some(_)) => out.push(format!("`{k}` changed")),
            (None, _) => out.push(format!("`{k}` is new")),
            (_, None) => out.push(format!("`{k}` is gone")),
        }
    }
    let names: BTreeSet<&String> =
        recorded.dependencies.keys().chain(now.dependencies.keys()).collect();
    for name in names {
        let (was, is) = (recorded.dependencies.get(name), now.dependencies.get(name));
        if was != is {
            let v = |v: Option<&String>| v.cloned().unwrap_or_else(|| "none".to_string());
            out.push(format!("{name} {} → {}", v(was), v(is)));
        }
    }
    out
}

/// Build `chapter`'s demo: add the rustup target when it is missing, build the crate's
/// library with [`PROFILE`] for [`TARGET`], write the module and its base64 script into the
/// chapter's `demo/`, run the demo crate's tests with [`WRITE_EXPECTED_ENV`] set (so the
/// native expectations the wasm is tested against are written from the same code), and
/// write the provenance last.
pub fn build(chapter: &Chapter) -> Result<Provenance, DemoError> {
    let root = &chapter.root;
    let dir = crate_dir(chapter).ok_or_else(|| {
        DemoError::NoDemo(format!(
            "chapter `{}` has no `{}/{DEMO_DIR}/{MANIFEST}`; add a cdylib crate there",
            chapter.id(),
            crate::paths::slash(&chapter.dir)
        ))
    })?;
    let before = sources(root, &dir)?;
    let package = before.manifest.name.clone();
    ensure_target()?;
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let built = build_module(root, &cargo, &package)?;
    let wasm = std::fs::read(&built).map_err(|source| DemoError::Io {
        action: "read the built module",
        path: built,
        source,
    })?;
    // Cargo names the module after the library: the package with `-` as `_`.
    let lib = package.replace('-', "_");
    let script = format!(
        "// The demo's WebAssembly module as base64, so a page opened from file:// can load it\n\
         // without fetch. Written by `cargo xtask build-demo`; do not edit.\n\
         globalThis.{SCRIPT_GLOBAL} = \"{}\";\n",
        // Standard base64 with padding (RFC 4648), what the browser's `atob` reads.
        base64::engine::general_purpose::STANDARD.encode(&wasm)
    );
    let (wasm_name, script_name) = (format!("{lib}.wasm"), format!("{lib}.js"));
    write(&root.join(&dir).join(&wasm_name), &wasm)?;
    write(&root.join(&dir).join(&script_name), script.as_bytes())?;

    let args = ["test", "-p", &package];
    let mut test = Command::new(&cargo);
    test.args(args).env(WRITE_EXPECTED_ENV, "1").current_dir(root);
    run(&mut test, &cargo, &args)?;

    let after = sources(root, &dir)?;
    if !differences(&provenance(&before, "", "", "", "", ""), &after).is_empty() {
        return Err(DemoError::Tool {
            command: format!("{cargo} build"),
            message: "the demo's sources changed during the build; run build-demo again".into(),
        });
    }
    let rustc = Command::new(std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into()))
        .arg("--version")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    let record = provenance(
        &after,
        &wasm_name,
        &Fingerprint::of(&wasm).hex(),
        &script_name,
        &Fingerprint::of(script.as_bytes()).hex(),
        &rustc,
    );
    let mut json = serde_json::to_string_pretty(&record).expect("strings and maps serialise");
    json.push('\n');
    write(&root.join(&dir).join(PROVENANCE_FILE), json.as_bytes())?;
    Ok(record)
}

fn provenance(
    sources: &Sources,
    wasm: &str,
    wasm_sha256: &str,
    script: &str,
    script_sha256: &str,
    rustc: &str,
) -> Provenance {
    Provenance {
        schema: SCHEMA,
        package: sources.manifest.name.clone(),
        target: TARGET.to_string(),
        wasm: wasm.to_string(),
        wasm_sha256: wasm_sha256.to_string(),
        script: script.to_string(),
        script_sha256: script_sha256.to_string(),
        files: sources.files.clone(),
        dependencies: sources.dependencies.clone(),
        rustc: rustc.to_string(),
    }
}

/// `cargo build --profile PROFILE --lib --target TARGET -p PACKAGE`; the module's path, as cargo
/// reports it (wherever the target directory is).
fn build_module(root: &Path, cargo: &str, package: &str) -> Result<PathBuf, DemoError> {
    let args = ["build", "--profile", PROFILE, "--lib", "--target", TARGET, "-p", package];
    let line = format!("{cargo} {}", args.join(" "));
    let tool = |message: String| DemoError::Tool { command: line.clone(), message };
    let out = Command::new(cargo)
        .args(args)
        .arg("--message-format=json-render-diagnostics")
        .current_dir(root)
        .stdin(Stdio::null())
        .stderr(Stdio::inherit())
        .output()
        .map_err(|e| tool(format!("cannot start it ({e})")))?;
    if !out.status.success() {
        return Err(tool(format!("it exited with {}; see its output above", out.status)));
    }
    let mut module = None;
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let Ok(message) = serde_json::from_str::<serde_json::Value>(line) else { continue };
        if message["reason"] != "compiler-artifact" || message["target"]["name"].is_null() {
            continue;
        }
        let files = message["filenames"].as_array().into_iter().flatten();
        if let Some(wasm) = files.filter_map(|f| f.as_str()).find(|f| f.ends_with(".wasm")) {
            module = Some(PathBuf::from(wasm));
        }
    }
    module.ok_or_else(|| tool(format!("it built no .wasm module; make `{package}` a cdylib")))
}

/// Adds [`TARGET`] with rustup when the active toolchain lacks it.
fn ensure_target() -> Result<(), DemoError> {
    let list = ["target", "list", "--installed"];
    let out = Command::new("rustup").args(list).stdin(Stdio::null()).output().map_err(|e| {
        DemoError::Tool {
            command: "rustup target list --installed".into(),
            message: format!("{e}; install rustup, or add the `{TARGET}` target to your toolchain"),
        }
    })?;
    if String::from_utf8_lossy(&out.stdout).lines().any(|l| l.trim() == TARGET) {
        return Ok(());
    }
    let add = ["target", "add", TARGET];
    run(Command::new("rustup").args(add), "rustup", &add)
}

fn run(command: &mut Command, program: &str, args: &[&str]) -> Result<(), DemoError> {
    let line = format!("{program} {}", args.join(" "));
    let status = command.stdin(Stdio::null()).status().map_err(|e| DemoError::Tool {
        command: line.clone(),
        message: format!("cannot start it ({e})"),
    })?;
    if status.success() {
        Ok(())
    } else {
        Err(DemoError::Tool {
            command: line,
            message: format!("it exited with {status}; see its output above"),
        })
    }
}

/// Writes `bytes` to a temporary file beside `path`, then renames it into place.
/// [`crate::atomic::write`], failing with the path.
fn write(path: &Path, bytes: &[u8]) -> Result<(), DemoError> {
    crate::atomic::write(path, bytes).map_err(|source| DemoError::Io {
        action: "write",
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tree with one chapter whose demo crate depends on one `chapter/common` crate.
    fn tree() -> (tempfile::TempDir, Chapter) {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().canonicalize().unwrap();
        let write = |rel: &str, text: &str| {
            let path = root.join(rel);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(path, text).unwrap();
        };
        write(
            "Cargo.toml",
            "[workspace]\nmembers = [\"chapter/x/demo\", \"chapter/common/env\"]\n",
        );
        write("Cargo.lock", "version = 4\n\n[[package]]\nname = \"d\"\nversion = \"0.1.0\"\ndependencies = [\"env\"]\n\n[[package]]\nname = \"env\"\nversion = \"0.1.0\"\n");
        write(
            "chapter/x/demo/Cargo.toml",
            "[package]\nname = \"d\"\n[dependencies]\nenv = { path = \"../../common/env\" }\n",
        );
        write("chapter/x/demo/src/lib.rs", "pub fn f() -> u32 { env::g() }\n");
        write("chapter/common/env/Cargo.toml", "[package]\nname = \"env\"\n");
        write("chapter/common/env/src/lib.rs", "pub fn g() -> u32 { 1 }\n");
        write("chapter/x/demo/d.wasm", "module");
        write("chapter/x/demo/d.js", "script");
        let meta_text = "id: x\ntitle: X\nartifact: a.rs\nobjectives: [o]\n".to_string();
        let meta =
            crate::tree::chapter::parse_meta(Path::new("meta.yaml"), meta_text.as_bytes()).unwrap();
        let chapter =
            Chapter { root: root.clone(), dir: PathBuf::from("chapter/x"), meta, meta_text };
        let now = sources(&root, Path::new("chapter/x/demo")).unwrap();
        let sha = |bytes: &str| Fingerprint::of(bytes).hex();
        let record = provenance(&now, "d.wasm", &sha("module"), "d.js", &sha("script"), "");
        write("chapter/x/demo/provenance.json", &serde_json::to_string(&record).unwrap());
        (tmp, chapter)
    }

    fn stale(chapter: &Chapter) -> Vec<String> {
        check(chapter)
            .into_iter()
            .map(|f| match f.kind_of::<MeasurementKind>() {
                Some(MeasurementKind::StaleDemo { changes }) => changes.join("; "),
                other => panic!("{other:?}"),
            })
            .collect()
    }

    #[test]
    fn the_gate_names_what_the_committed_build_is_not_from() {
        let (_tmp, chapter) = tree();
        let root = chapter.root.clone();
        assert_eq!(stale(&chapter), Vec::<String>::new());
        let files = sources(&root, Path::new("chapter/x/demo")).unwrap().files;
        let names: Vec<&str> = files.keys().map(String::as_str).collect();
        assert_eq!(
            names,
            [
                "Cargo.toml#workspace",
                "chapter/common/env/Cargo.toml#build",
                "chapter/common/env/src/lib.rs",
                "chapter/x/demo/Cargo.toml#build",
                "chapter/x/demo/src/lib.rs"
            ]
        );
        // A comment is not code; a changed literal in a dependency is.
        let dep = root.join("chapter/common/env/src/lib.rs");
        std::fs::write(&dep, "// why\npub fn g() -> u32 { 1 }\n").unwrap();
        assert_eq!(stale(&chapter), Vec::<String>::new());
        std::fs::write(&dep, "pub fn g() -> u32 { 2 }\n").unwrap();
        assert_eq!(stale(&chapter), ["`chapter/common/env/src/lib.rs` changed"]);
        // A feature switched on in a dependency's manifest is a change of what is built.
        let manifest = root.join("chapter/common/env/Cargo.toml");
        std::fs::write(
            &manifest,
            "[package]\nname = \"env\"\n[features]\ndefault = [\"fast\"]\nfast = []\n",
        )
        .unwrap();
        assert_eq!(
            stale(&chapter),
            ["`chapter/common/env/Cargo.toml#build` changed; `chapter/common/env/src/lib.rs` changed"]
        );
        std::fs::write(&manifest, "[package]\nname = \"env\"\n").unwrap();
        std::fs::write(root.join("chapter/x/demo/d.wasm"), "other").unwrap();
        std::fs::remove_file(root.join("chapter/x/demo/d.js")).unwrap();
        assert_eq!(
            stale(&chapter),
            ["`chapter/x/demo/d.wasm` was edited after the build; `chapter/x/demo/d.js` is missing; `chapter/common/env/src/lib.rs` changed"]
        );
        std::fs::remove_file(root.join("chapter/x/demo/provenance.json")).unwrap();
        assert_eq!(
            stale(&chapter),
            ["`chapter/x/demo/provenance.json` is missing (the demo was never built)"]
        );
    }

    #[test]
    fn differences_name_files_and_versions() {
        let sources = |file: &str, dep: &str| Sources {
            manifest: Manifest { name: "d".into(), ..Manifest::default() },
            files: [("a.rs".to_string(), file.to_string())].into(),
            dependencies: [("rand".to_string(), dep.to_string())].into(),
        };
        let was = provenance(&sources("1", "0.8.5"), "", "", "", "", "");
        assert!(differences(&was, &sources("1", "0.8.5")).is_empty());
        let changes = differences(&was, &sources("2", "0.8.6"));
        assert_eq!(changes, vec!["`a.rs` changed", "rand 0.8.5 → 0.8.6"]);
    }
}
