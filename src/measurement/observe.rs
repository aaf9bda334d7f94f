//! What a Python run read, observed as it runs: the way cargo's dep-info says what rustc
//! read, an audit hook the tool puts on the run's `PYTHONPATH` (a `sitecustomize` module,
//! which Python imports at startup) reports every file each Python process of the run
//! opens for reading and every module it imports, and at the end the interpreter's
//! version and the versions of the installed packages it imported.
//!
//! Entry points: [`Observer::new`] (the hook, in the run's directory), [`Observer::apply`]
//! (a seed's command under it) and [`Observer::collect`] (what every process reported).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The environment variable that tells the hook where to report.
pub const REPORT_ENV: &str = "CHAPTERKIT_PY_READS";

/// The hook. Each process appends lines to its own report (`reads-<pid>.txt`), line by
/// line, so a crash loses nothing: `R path` a file opened for reading (or an extension
/// module imported), `W path` one opened only for writing, `V version` the interpreter's version, `X prefix` one of its
/// prefixes (files under them are the environment, not the course), `P dist version`
/// an installed distribution a module came from, and `END` once it exits normally.
const HOOK: &str = r#"# Written by chapterkit for one measured run: reports what the run reads.
import os as _os
import sys as _sys

_dir = _os.environ.get("CHAPTERKIT_PY_READS")
if _dir:
    _out = open(_os.path.join(_dir, "reads-%d.txt" % _os.getpid()), "a", buffering=1, encoding="utf-8")
    # The threads inside the hook (its own writes are no reads); any other thread's
    # events are reported meanwhile.
    import _thread
    _busy = set()

    def _say(line):
        _out.write(line.replace("\n", " ") + "\n")

    def _hook(event, args):
        if event not in ("open", "import"):
            return
        me = _thread.get_ident()
        if me in _busy:
            return
        _busy.add(me)
        try:
            if event == "open":
                path, mode, flags = args
                if isinstance(path, bytes):
                    path = _os.fsdecode(path)
                if not isinstance(path, str):
                    return
                if mode is not None:
                    writes = any(c in mode for c in "wax") and "r" not in mode and "+" not in mode
                else:
                    writes = isinstance(flags, int) and flags & 3 == _os.O_WRONLY
                _say(("W " if writes else "R ") + _os.path.abspath(path))
            elif len(args) > 1 and isinstance(args[1], str):
                _say("R " + _os.path.abspath(args[1]))
        except Exception:
            pass
        finally:
            _busy.discard(me)

    def _end():
        _busy.add(_thread.get_ident())
        try:
            import platform
            _say("V " + platform.python_version())
            for p in sorted({_sys.prefix, _sys.base_prefix, _sys.exec_prefix}):
                _say("X " + _os.path.abspath(p))
            # The installed packages the program imported: those loaded after startup
            # (a `.pth` file's imports are the environment's), and those the sources
            # import by name.
            named = set(_os.environ.get("CHAPTERKIT_PY_IMPORTS", "").split(","))
            tops = set()
            for name, module in list(_sys.modules.items()):
                top = name.split(".")[0]
                if name in _startup and top not in named:
                    continue
                f = getattr(module, "__file__", None) or ""
                parts = f.replace("\\", "/").split("/")
                if "site-packages" in parts or "dist-packages" in parts:
                    tops.add(top)
            try:
                from importlib import metadata
                dists = metadata.packages_distributions()
            except Exception:
                metadata, dists = None, {}
            for top in sorted(tops):
                for dist in dists.get(top, [top]):
                    try:
                        _say("P %s %s" % (dist, metadata.version(dist)))
                    except Exception:
                        _say("P %s unknown" % dist)
            _say("END")
        except Exception as e:
            _say("ERROR " + repr(e))

    _startup = set(_sys.modules)
    import atexit as _atexit
    _atexit.register(_end)
    _sys.addaudithook(_hook)

# This module shadows the environment's own `sitecustomize`, if it has one: run it.
_here = _os.path.dirname(_os.path.abspath(__file__))
for _p in _sys.path:
    _file = _os.path.join(_p or ".", "sitecustomize.py")
    if _os.path.abspath(_p or ".") != _here and _os.path.isfile(_file):
        try:
            import runpy as _runpy
            _runpy.run_path(_file, run_name="sitecustomize")
        except Exception as _e:
            _sys.stderr.write("Error in sitecustomize (%s): %r\n" % (_file, _e))
        break
"#;

/// The hook of one measured run: its module and where its processes report.
#[derive(Debug, Clone)]
pub struct Observer {
    /// The directory put first on `PYTHONPATH` (holds `sitecustomize.py`).
    hook_dir: PathBuf,
    /// Where every process of every seed reports.
    reports: PathBuf,
    /// Where the runs keep their bytecode (never the course tree).
    pycache: PathBuf,
}

/// What the processes of a run reported, together.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Observed {
    /// How many Python processes reported.
    pub processes: usize,
    /// How many of them reached their end (`END`).
    pub ended: usize,
    /// Every file opened for reading or imported, absolute, as reported, except those
    /// the same process had written first (the run's own outputs, read back).
    pub read: BTreeSet<PathBuf>,
    /// Every file a process opened for writing before it read it.
    pub written: BTreeSet<PathBuf>,
    /// The interpreters' versions.
    pub python: BTreeSet<String>,
    /// The interpreters' prefixes (their environment).
    pub prefixes: BTreeSet<PathBuf>,
    /// Installed distribution → version, of the modules the run imported.
    pub packages: BTreeMap<String, String>,
}

impl Observer {
    /// The hook for a run whose directory is `run_dir` (created if need be).
    pub fn new(run_dir: &Path) -> std::io::Result<Observer> {
        let base = run_dir.join("observe");
        let observer = Observer {
            hook_dir: base.join("hook"),
            reports: base.join("reports"),
            pycache: base.join("pycache"),
        };
        for dir in [&observer.hook_dir, &observer.reports, &observer.pycache] {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(observer.hook_dir.join("sitecustomize.py"), HOOK)?;
        Ok(observer)
    }

    /// `command` run under the hook: it first on `PYTHONPATH`, reporting here, bytecode
    /// neither read from nor written into the course tree; `imports` are the modules the
    /// sources import from outside the repository, whose versions it reports.
    pub fn apply(&self, command: &mut Command, imports: &[String]) {
        let mut path = std::ffi::OsString::from(self.hook_dir.as_os_str());
        if let Some(existing) = std::env::var_os("PYTHONPATH").filter(|p| !p.is_empty()) {
            path.push(if cfg!(windows) { ";" } else { ":" });
            path.push(existing);
        }
        command
            .env("PYTHONPATH", path)
            .env(REPORT_ENV, &self.reports)
            .env("PYTHONPYCACHEPREFIX", &self.pycache)
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .env("CHAPTERKIT_PY_IMPORTS", imports.join(","));
    }

    /// What every process reported.
    pub fn collect(&self) -> std::io::Result<Observed> {
        let mut observed = Observed::default();
        let mut entries: Vec<PathBuf> =
            std::fs::read_dir(&self.reports)?.flatten().map(|e| e.path()).collect();
        entries.sort();
        for report in entries {
            let text = std::fs::read_to_string(&report)?;
            observed.processes += 1;
            // This process's files, in the order it opened them.
            let (mut read, mut wrote) = (BTreeSet::new(), BTreeSet::new());
            for line in text.lines() {
                let (tag, rest) = line.split_once(' ').unwrap_or((line, ""));
                match tag {
                    "R" => {
                        let path = PathBuf::from(rest);
                        if !wrote.contains(&path) {
                            read.insert(path);
                        }
                    }
                    "W" => {
                        let path = PathBuf::from(rest);
                        if !read.contains(&path) {
                            wrote.insert(path);
                        }
                    }
                    "V" => {
                        observed.python.insert(rest.to_string());
                    }
                    "X" => {
                        observed.prefixes.insert(PathBuf::from(rest));
                    }
                    "P" => {
                        if let Some((dist, version)) = rest.split_once(' ') {
                            observed.packages.insert(dist.to_string(), version.to_string());
                        }
                    }
                    "END" => observed.ended += 1,
                    _ => {}
                }
            }
            observed.read.extend(read);
            observed.written.extend(wrote);
        }
        // A file one process wrote and another read back is the run's output too.
        let written = observed.written.clone();
        observed.read.retain(|f| !written.contains(f));
        Ok(observed)
    }

    /// The run's own files (the hook, its reports, its bytecode), which are not inputs.
    pub fn own(&self) -> PathBuf {
        self.hook_dir.parent().map_or_else(|| self.hook_dir.clone(), Path::to_path_buf)
    }
}

impl Observed {
    /// The files of the repository at `root` the run read, relative to it and by their
    /// real path (a symlink by its target): not the environment's (under a prefix, or in
    /// a `site-packages`), not under `skip` (the run's own directory), and not
    /// directories. Files outside the repository are the toolchain's, recorded by
    /// version, not hashed.
    pub fn in_repository(&self, root: &Path, skip: &[PathBuf]) -> BTreeSet<String> {
        let real_root = root.canonicalize().unwrap_or_else(|_| root.to_path_buf());
        let prefixes: Vec<PathBuf> =
            self.prefixes.iter().map(|p| p.canonicalize().unwrap_or_else(|_| p.clone())).collect();
        let skip: Vec<PathBuf> =
            skip.iter().map(|p| p.canonicalize().unwrap_or_else(|_| p.clone())).collect();
        let mut out = BTreeSet::new();
        for file in &self.read {
            let Ok(real) = file.canonicalize() else { continue }; // opened but absent
            if !real.is_file() || !real.starts_with(&real_root) {
                continue;
            }
            if prefixes.iter().chain(&skip).any(|p| real.starts_with(p)) {
                continue;
            }
            let environment = real.components().any(|c| {
                let c = c.as_os_str();
                c == "site-packages" || c == "dist-packages"
            });
            if environment {
                continue;
            }
            if let Ok(rel) = real.strip_prefix(&real_root) {
                out.insert(crate::paths::slash(rel));
            }
        }
        out
    }
}
