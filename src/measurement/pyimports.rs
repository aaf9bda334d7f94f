//! A Python artifact's imports, followed the way the module walk follows a Rust crate's
//! `mod` files: every `import` and `from` of the artifact and of each source, resolved to
//! files of the repository (transitively), and the names that resolve to none of them,
//! which must be the standard library's or an installed package's.
//!
//! Entry points: [`walk`] (the files and the outside names, statically) and
//! [`installed`] (which outside names the interpreter can import, asked once per name).

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::measurement::cargo::CodeError;
use crate::paths::slash;
use crate::tree::python;

/// At most this many files are followed (a bound on a hostile tree).
const MAX_FILES: usize = 10_000;

/// What the import walk found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Walked {
    /// Every file of the repository the imports bring in (modules and the `__init__.py`
    /// of their packages), relative to the root by its real path (a symlink by its
    /// target), with its text; the start files too.
    pub files: BTreeMap<String, String>,
    /// Each module name (first component) that no file of the repository gives and the
    /// standard library does not have: where it is first imported (file, line). An
    /// import inside a `try:` that catches its failure is not listed.
    pub outside: BTreeMap<String, (String, usize)>,
    /// Relative imports that name no file: (file, line, what was written).
    pub unresolved: Vec<(String, usize, String)>,
}

/// The file a module `parts` is, looked for under `dir` (relative to `root`): the files
/// it brings in (each package's `__init__.py`, then the module), or None when its first
/// component is not under `dir`. A later component that is no file is an attribute.
fn find(root: &Path, dir: &Path, parts: &[&str]) -> Option<(Vec<PathBuf>, Option<PathBuf>)> {
    let mut files = Vec::new();
    let mut at = dir.to_path_buf();
    for (i, part) in parts.iter().enumerate() {
        let module = at.join(format!("{part}.py"));
        let package = at.join(part);
        if root.join(&module).is_file() {
            files.push(module);
            return Some((files, None));
        }
        if root.join(&package).is_dir() {
            let init = package.join("__init__.py");
            if root.join(&init).is_file() {
                files.push(init);
            } else if i == 0 && !has_python(&root.join(&package)) {
                return None; // a directory of the same name, not a package
            }
            at = package;
            continue;
        }
        if i == 0 {
            return None;
        }
        return Some((files, None));
    }
    Some((files, Some(at)))
}

/// Whether `dir` holds a `.py` file (a namespace package).
fn has_python(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries.flatten().any(|e| e.path().extension().is_some_and(|x| x == "py"))
    })
}

/// Follow the imports of `starts` (files relative to `root`), looking for absolute
/// imports in `search` (directories relative to the root, in order: the script's own,
/// then its parents up to the root, as a chapter that puts them on `sys.path` finds
/// them), then in the directories the sources put on `sys.path` by a literal name. A file
/// that leaves the repository through a symlink is an error.
pub fn walk(root: &Path, starts: &[PathBuf], search: &[PathBuf]) -> Result<Walked, CodeError> {
    let mut walked = Walked::default();
    // The directories the sources put on `sys.path` by name, relative to where the
    // program runs (the script's directory, the first of `search`).
    let mut search: Vec<PathBuf> = search.to_vec();
    let run_dir = search.first().cloned().unwrap_or_default();
    let mut queue: VecDeque<PathBuf> = starts.iter().cloned().collect();
    let mut seen: BTreeSet<PathBuf> = queue.iter().cloned().collect();
    while let Some(file) = queue.pop_front() {
        if walked.files.len() >= MAX_FILES {
            return Err(CodeError::at(
                &file,
                1,
                format!("the imports bring in more than {MAX_FILES} files; import less"),
            ));
        }
        let abs = root.join(&file);
        let real = abs
            .canonicalize()
            .map_err(|e| CodeError::at(&file, 1, format!("cannot read it ({e})")))?;
        let real_root = root.canonicalize().unwrap_or_else(|_| root.to_path_buf());
        if !real.starts_with(&real_root) {
            return Err(CodeError::at(
                &file,
                1,
                format!(
                    "it resolves through a symlink to {}, outside the repository; copy the file into the repository",
                    real.display()
                ),
            ));
        }
        let bytes = std::fs::read(&abs)
            .map_err(|e| CodeError::at(&file, 1, format!("cannot read it ({e})")))?;
        let text = String::from_utf8(bytes)
            .map_err(|_| CodeError::at(&file, 1, "the source is not UTF-8"))?;
        let tree = python::parse(&text);
        for added in python::path_insertions(&text, &tree) {
            if let Some(dir) = crate::paths::join_normal(&run_dir, &added) {
                if !search.contains(&dir) {
                    search.push(dir);
                }
            }
        }
        let here = file.parent().unwrap_or(Path::new("")).to_path_buf();
        let mut found: Vec<PathBuf> = Vec::new();
        for r in python::import_refs(&text, &tree) {
            let parts: Vec<&str> = r.module.split('.').filter(|p| !p.is_empty()).collect();
            let resolved = if r.level == 0 {
                search.iter().find_map(|dir| find(root, dir, &parts))
            } else {
                let mut base = here.clone();
                for _ in 1..r.level {
                    base = base.parent().map(Path::to_path_buf).unwrap_or_default();
                }
                match parts.is_empty() {
                    true => Some((Vec::new(), Some(base))),
                    false => find(root, &base, &parts),
                }
            };
            match resolved {
                Some((files, package)) => {
                    found.extend(files);
                    // `from PACKAGE import name`: a name may be a submodule.
                    if let Some(package) = package {
                        for name in &r.names {
                            if let Some((files, _)) = find(root, &package, &[name.as_str()]) {
                                found.extend(files);
                            } else if r.level > 0 && parts.is_empty() {
                                walked.unresolved.push((
                                    slash(&file),
                                    r.line,
                                    format!("from {} import {name}", ".".repeat(r.level)),
                                ));
                            }
                        }
                    }
                }
                None if r.level > 0 => walked.unresolved.push((
                    slash(&file),
                    r.line,
                    format!("from {}{} import ...", ".".repeat(r.level), r.module),
                )),
                None => {
                    let top = parts.first().copied().unwrap_or_default();
                    if !top.is_empty() && !python::is_stdlib(top) && !r.optional {
                        walked.outside.entry(top.to_string()).or_insert((slash(&file), r.line));
                    }
                }
            }
        }
        // Known by its real path (a symlink by its target), as a run's reads are.
        let key = real.strip_prefix(&real_root).map_or_else(|_| slash(&file), slash);
        walked.files.insert(key, text);
        for f in found {
            if seen.insert(f.clone()) {
                queue.push_back(f);
            }
        }
    }
    Ok(walked)
}

/// The interpreter a `measure:` command runs: its first word when that is a Python
/// (`python3`, `python3.11`, `.venv/bin/python`), else `python3`.
pub fn interpreter(command: &[String]) -> String {
    match command.first() {
        Some(first) if is_python(first) => first.clone(),
        _ => "python3".to_string(),
    }
}

/// Whether `program` names a Python interpreter.
pub fn is_python(program: &str) -> bool {
    let name = Path::new(program).file_name().and_then(|n| n.to_str()).unwrap_or("");
    name.starts_with("python") || name == "py"
}

/// What the interpreter said about each name, by (interpreter, name): whether it can
/// import it. Asked once per process.
static ASKED: Mutex<BTreeMap<(String, String), bool>> = Mutex::new(BTreeMap::new());

/// Which of `names` (top-level modules) `interpreter`, run in `dir`, can import without
/// importing them (`importlib.util.find_spec`). An error says why it could not be asked.
pub fn installed(
    interpreter: &str,
    dir: &Path,
    names: &[String],
) -> Result<BTreeMap<String, bool>, String> {
    let mut out = BTreeMap::new();
    let mut ask = Vec::new();
    {
        let asked = ASKED.lock().unwrap_or_else(|e| e.into_inner());
        for name in names {
            match asked.get(&(interpreter.to_string(), name.clone())) {
                Some(known) => {
                    out.insert(name.clone(), *known);
                }
                None => ask.push(name.clone()),
            }
        }
    }
    if ask.is_empty() {
        return Ok(out);
    }
    let script = "import importlib.util, sys\nfor n in sys.argv[1:]:\n    try:\n        ok = importlib.util.find_spec(n) is not None\n    except Exception:\n        ok = False\n    print(n, int(ok))\n";
    let output = std::process::Command::new(interpreter)
        // Not isolated: the run's own environment (its PYTHONPATH, its user site) is
        // what the gate asks about.
        .args(["-c", script])
        .args(&ask)
        .current_dir(dir)
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .output()
        .map_err(|e| format!("cannot run `{interpreter}` to ask whether it has them ({e})"))?;
    if !output.status.success() {
        return Err(format!("`{interpreter}` failed when asked whether it has them"));
    }
    let text = String::from_utf8_lossy(&output.stdout);
    let mut asked = ASKED.lock().unwrap_or_else(|e| e.into_inner());
    for line in text.lines() {
        if let Some((name, ok)) = line.rsplit_once(' ') {
            let ok = ok == "1";
            asked.insert((interpreter.to_string(), name.to_string()), ok);
            out.insert(name.to_string(), ok);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imports_resolve_to_repository_files_transitively() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path();
        let w = |rel: &str, text: &str| {
            let p = root.join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, text).unwrap();
        };
        w(
            "chapter/c/main.py",
            "import json\nimport numpy\nfrom shared.util import f\nfrom . import sib\nimport os\n",
        );
        w("chapter/c/json.py", "X = 1\n");
        w("chapter/c/sib.py", "from .missing import y\n");
        w("shared/__init__.py", "");
        w("shared/util.py", "from .deep import g\n");
        w("shared/deep.py", "import yaml\nimport sys\nsys.path.insert(0, \"lib\")\nimport extra\n");
        w("chapter/c/lib/extra.py", "E = 1\n");
        let search = [PathBuf::from("chapter/c"), PathBuf::from("chapter"), PathBuf::new()];
        let walked = walk(root, &[PathBuf::from("chapter/c/main.py")], &search).unwrap();
        let files: Vec<&str> = walked.files.keys().map(String::as_str).collect();
        assert_eq!(
            files,
            [
                "chapter/c/json.py",
                "chapter/c/lib/extra.py",
                "chapter/c/main.py",
                "chapter/c/sib.py",
                "shared/__init__.py",
                "shared/deep.py",
                "shared/util.py"
            ]
        );
        let outside: Vec<&str> = walked.outside.keys().map(String::as_str).collect();
        assert_eq!(outside, ["numpy", "yaml"]);
        assert_eq!(walked.unresolved.len(), 1, "{:?}", walked.unresolved);
        assert_eq!(walked.unresolved[0].0, "chapter/c/sib.py");
    }
}
