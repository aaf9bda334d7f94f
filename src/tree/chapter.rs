//! Chapters: every `chapter/*/meta.yaml` of a repository, and paths inside a chapter.
//!
//! Entry points: [`find_root`], [`discover`], [`load`]; [`Chapter::resolve`] turns a path
//! written in a chapter (the artifact, an include directive) into a file that is
//! guaranteed to be inside the repository.

use std::collections::BTreeMap;
use std::io;
use std::path::{Component, Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Name of the hand-written chapter description in each chapter directory.
pub const META_FILE: &str = "meta.yaml";

/// Directory, under the repository root, that holds one directory per chapter.
pub const CHAPTERS_DIR: &str = "chapter";

/// The contents of `meta.yaml`. Unknown keys are errors (with a did-you-mean); free keys
/// for a chapter's own templates live under `extra:`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    /// Stable chapter id, e.g. `ch4.2`; names the output directory and the lock.
    pub id: String,
    /// Chapter title.
    pub title: String,
    /// The chapter's artifact: the code file the chapter teaches, relative to the
    /// chapter directory (e.g. `walk.py`).
    pub artifact: String,
    /// "By the end you can" objectives.
    pub objectives: Vec<String>,
    /// Optional subtitle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub subtitle: Option<String>,
    /// Optional course name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub course: Option<String>,
    /// Optional course phase, e.g. `Phase 4: data`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<String>,
    /// Modules this chapter may import although the course forbids them
    /// (`rules.forbidden_imports` in `chapter/course.yaml`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub allow_imports: Vec<String>,
    /// How to measure a chapter whose artifact is not a cargo binary.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measure: Option<MeasureSpec>,
    /// Files the artifact writes into `--out` that `cargo xtask measure` keeps, for the
    /// default seed, in `measured/` next to the records (e.g. trained weights), their
    /// sha256 in that seed's record. Plain file names.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub keep: Vec<String>,
    /// The seed the page shows first (0 when unset).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub default_seed: Option<u64>,
    /// Numbers the page shows as written on purpose (`"95%"`, `"0.13"`): the typed-number
    /// check lets them through, as it does `{{ "95%" | lit }}`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub literals: Vec<String>,
    /// Further experiments of the same artifact, by name: each runs it with more
    /// arguments and has its own records in `measured/<name>/`
    /// (`cargo xtask measure ID --experiment NAME`), bound as `experiments.NAME`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub experiments: BTreeMap<String, Experiment>,
    /// Free keys for the chapter's own templates (`meta.extra.KEY`).
    #[serde(default)]
    pub extra: BTreeMap<String, serde_yaml::Value>,
}

/// One entry of `experiments:` in meta.yaml: the artifact run with `args` after its own
/// (`--seed N --out DIR`, or the `measure:` command), once per seed of `seeds`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    /// The artifact's flags that make this experiment: `["--bc-demos", "400"]`. Each
    /// is `--name VALUE`, `--name=VALUE`, or a `--name` alone (a switch).
    pub args: Vec<String>,
    /// The seeds it runs for.
    pub seeds: Vec<u64>,
}

impl Experiment {
    /// The configuration the args set, as `(key, value)`: `--bc-demos 400` is
    /// `("bc_demos", "400")` (the key a clap or argparse artifact writes into its
    /// config), a switch is `"true"`.
    pub fn settings(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        let mut args = self.args.iter().peekable();
        while let Some(arg) = args.next() {
            let Some(flag) = arg.strip_prefix("--") else { continue };
            let (name, value) = match flag.split_once('=') {
                Some((name, value)) => (name, value.to_string()),
                None => match args.next_if(|next| !next.starts_with("--")) {
                    Some(value) => (flag, value.clone()),
                    None => (flag, "true".to_string()),
                },
            };
            out.push((config_key(name), value));
        }
        out
    }
}

/// The key an artifact's flag has in its config (`metrics.config`, as clap's and
/// argparse's names go): `--bc-demos` and `bc-demos` are `bc_demos`.
pub fn config_key(flag: &str) -> String {
    flag.trim_start_matches('-').replace('-', "_")
}

/// Whether `name` can name an experiment: `[a-z][a-z0-9_]*` (a directory and a binding).
fn is_experiment_name(name: &str) -> bool {
    name.starts_with(|c: char| c.is_ascii_lowercase())
        && name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
}

/// `measure:` in meta.yaml: the command that runs one seed, and the files its numbers
/// depend on.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasureSpec {
    /// The argv, run in the chapter directory; `{seed}` and `{out}` are replaced by the
    /// seed and by the directory the run must write `metrics.json` (and optionally
    /// `timings.json`) into.
    pub command: Vec<String>,
    /// Globs, relative to the chapter directory, of the files whose code the numbers
    /// depend on (the artifact is always one); anywhere in the repository.
    #[serde(default)]
    pub sources: Vec<String>,
    /// The versions the records must be measured with: `python` (the interpreter) and
    /// installed packages by distribution name, each a version or its prefix (`"3.11"`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub versions: BTreeMap<String, String>,
}

/// One chapter: its description and where it lives.
#[derive(Debug, Clone, PartialEq)]
pub struct Chapter {
    /// The repository root, canonical.
    pub root: PathBuf,
    /// The chapter directory relative to the root, e.g. `chapter/ch4.2_corrections`.
    pub dir: PathBuf,
    /// The parsed `meta.yaml`.
    pub meta: Meta,
    /// The text of `meta.yaml`, as read once (for the lines of its keys and values).
    pub meta_text: String,
}

/// A path written in a chapter, resolved and known to be inside the repository.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Resolved {
    /// The path relative to the chapter directory, normalised (`./a/../b.rs` is `b.rs`,
    /// `../common/x.rs` stays as it is). This is the key used in `chapter.lock`.
    pub key: String,
    /// The path relative to the repository root.
    pub repo_path: PathBuf,
    /// The absolute path.
    pub abs: PathBuf,
}

/// Why chapters could not be read at all (not a problem in their content).
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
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

/// Why a path written in a chapter cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PathError {
    /// The path is absolute; chapter paths are relative to the chapter directory.
    #[error("`{path}` is an absolute path; write it relative to the chapter directory")]
    Absolute {
        /// The path as written.
        path: String,
    },
    /// `..` components climb out of the repository.
    #[error(
        "`{path}` climbs out of the repository with `..`; point it at a file inside the repository"
    )]
    ParentEscape {
        /// The path as written.
        path: String,
    },
    /// The path goes through a symlink that leads outside the repository.
    #[error("`{path}` resolves through a symlink to {}, outside the repository; copy the file into the repository instead", target.display())]
    SymlinkEscape {
        /// The path as written.
        path: String,
        /// Where it really leads.
        target: PathBuf,
    },
    /// Nothing exists at the path (or it is not a file).
    #[error("`{path}` does not exist (looked for {}); fix the path or create the file", repo_path.display())]
    Missing {
        /// The path as written.
        path: String,
        /// Where it was looked for, relative to the repository root.
        repo_path: PathBuf,
    },
}

/// A problem loading a chapter.
#[derive(Debug, thiserror::Error)]
pub enum ChapterError {
    /// A file or directory could not be read (not a problem with its content).
    #[error("{}: {source}; check that it exists and is readable", path.display())]
    Io {
        /// The path that failed.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// `meta.yaml` is not valid YAML, lacks a required key, or has bad values: every
    /// problem one reading finds (all its unknown keys, all its strings YAML read as maps).
    #[error("{}", problems.iter().map(|p| format!("{}:{}:{}: {}; fix meta.yaml, then run `cargo xtask check`", path.display(), p.line, p.column, p.message)).collect::<Vec<_>>().join("\n"))]
    Meta {
        /// The `meta.yaml`, relative to the root.
        path: PathBuf,
        /// What is wrong, in the file's order; never empty.
        problems: Vec<MetaProblem>,
    },
    /// The chapter directory is a symlink that leads outside the repository.
    #[error("{}: the chapter directory resolves to {}, outside the repository; move the chapter into the repository", path.display(), target.display())]
    OutsideRoot {
        /// The chapter directory, relative to the root.
        path: PathBuf,
        /// Where it really leads.
        target: PathBuf,
    },
}

/// One problem of a `meta.yaml`, at its place.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetaProblem {
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What is wrong, and how to fix it.
    pub message: String,
}

/// The course root for a working directory: the nearest ancestor (or `cwd` itself)
/// holding `chapter/course.yaml` (the course file, which marks a course) or a `Cargo.toml`
/// with a `[workspace]` table; `cwd` when there is none.
pub fn find_root(cwd: &Path) -> PathBuf {
    for dir in cwd.ancestors() {
        if dir.join(crate::tree::course::COURSE_FILE).is_file() {
            return dir.to_path_buf();
        }
        let manifest = dir.join("Cargo.toml");
        if let Ok(text) = std::fs::read_to_string(&manifest) {
            if text.lines().any(|l| l.trim() == "[workspace]") {
                return dir.to_path_buf();
            }
        }
    }
    cwd.to_path_buf()
}

/// Every chapter directory under `root/chapter/` that holds a `meta.yaml`, relative to
/// `root`, sorted by name. A missing `chapter/` directory means no chapters.
pub fn discover(root: &Path) -> Result<Vec<PathBuf>, ReadError> {
    let base = root.join(CHAPTERS_DIR);
    if !base.is_dir() {
        return Ok(Vec::new());
    }
    let mut dirs = Vec::new();
    // Depth 2 is `chapter/<dir>/meta.yaml`. Symlinked chapter directories are followed
    // here and rejected by `load` if they lead outside the repository.
    let walker = walkdir::WalkDir::new(&base)
        .min_depth(2)
        .max_depth(2)
        .follow_links(true)
        .sort_by_file_name();
    for entry in walker {
        let entry = entry.map_err(|e| ReadError::Io {
            path: e.path().unwrap_or(&base).to_path_buf(),
            source: e.into_io_error().unwrap_or_else(|| io::Error::other("filesystem loop")),
        })?;
        if entry.file_name() == META_FILE && entry.file_type().is_file() {
            let dir = entry.path().parent().unwrap_or(&base);
            let rel = dir.strip_prefix(root).unwrap_or(dir).to_path_buf();
            dirs.push(rel);
        }
    }
    Ok(dirs)
}

/// Load the chapter in `dir` (relative to `root`, as [`discover`] gives it).
/// `root` must be canonical (see [`std::fs::canonicalize`]).
pub fn load(root: &Path, dir: &Path) -> Result<Chapter, ChapterError> {
    let abs_dir = root.join(dir);
    let real = abs_dir
        .canonicalize()
        .map_err(|source| ChapterError::Io { path: dir.to_path_buf(), source })?;
    if !real.starts_with(root) {
        return Err(ChapterError::OutsideRoot { path: dir.to_path_buf(), target: real });
    }
    let meta_path = dir.join(META_FILE);
    let text = std::fs::read(abs_dir.join(META_FILE))
        .map_err(|source| ChapterError::Io { path: meta_path.clone(), source })?;
    let meta = parse_meta(&meta_path, &text)?;
    let meta_text = String::from_utf8(text).unwrap_or_default();
    Ok(Chapter { root: root.to_path_buf(), dir: dir.to_path_buf(), meta, meta_text })
}

/// For serde's "duplicate field `KEY`" reported at the start of the mapping on line `from`:
/// the line and column of the key's second occurrence at that mapping's indentation.
fn duplicate_at(text: &str, message: &str, from: usize) -> Option<(usize, usize)> {
    let key = message.strip_prefix("duplicate field `")?.split('`').next()?;
    let mut seen = text.lines().enumerate().skip(from.saturating_sub(1)).filter(|(_, l)| {
        let t = l.trim_start();
        t.strip_prefix(key).is_some_and(|rest| rest.trim_start().starts_with(':'))
    });
    let (_, first) = seen.next()?;
    let indent = first.len() - first.trim_start().len();
    seen.find(|(_, l)| l.len() - l.trim_start().len() == indent).map(|(i, _)| (i + 1, indent + 1))
}

/// Parse the text of a `meta.yaml` (`path` is used for messages).
pub fn parse_meta(path: &Path, bytes: &[u8]) -> Result<Meta, ChapterError> {
    let meta_error = |line: usize, column: usize, message: String| ChapterError::Meta {
        path: path.to_path_buf(),
        problems: vec![MetaProblem { line, column, message }],
    };
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = crate::located::line_of(bytes, e.valid_up_to());
        meta_error(line, 1, "the file is not valid UTF-8".to_string())
    })?;
    let meta = read_meta(text)
        .map_err(|problems| ChapterError::Meta { path: path.to_path_buf(), problems })?;
    let key_line = |key: &str| {
        text.lines().position(|l| l.starts_with(&format!("{key}:"))).map_or(1, |i| i + 1)
    };
    if !is_valid_id(&meta.id) {
        return Err(meta_error(
            key_line("id"),
            1,
            format!(
                "id `{}` must be made of A-Z a-z 0-9 _ . - (it names the output directory)",
                meta.id
            ),
        ));
    }
    if let Some(bad) = meta.allow_imports.iter().find(|m| !crate::tree::course::is_module_name(m)) {
        return Err(meta_error(
            key_line("allow_imports"),
            1,
            format!("`{bad}` in allow_imports is not a module name (names like `transformers`)"),
        ));
    }
    if meta.artifact.trim().is_empty() {
        return Err(meta_error(key_line("artifact"), 1, "artifact is empty".to_string()));
    }
    if let Some(spec) = &meta.measure {
        let line = key_line("measure");
        if spec.command.is_empty() {
            return Err(meta_error(line, 1, "measure.command is empty; give the argv that runs one seed, e.g. [\"python3\", \"coin.py\", \"--seed\", \"{seed}\", \"--out\", \"{out}\"]".to_string()));
        }
        if !spec.command.iter().any(|a| a.contains("{out}")) {
            return Err(meta_error(line, 1, "measure.command never names `{out}`, the directory the run writes metrics.json into; add it to the argv".to_string()));
        }
        // `..` may climb out of the chapter (a course's shared helpers), not out of the
        // repository: that is checked where the globs are matched.
        if let Some(bad) = spec.sources.iter().find(|g| g.starts_with('/')) {
            return Err(meta_error(
                line,
                1,
                format!(
                    "measure.sources `{bad}` is an absolute path; write it relative to the chapter directory"
                ),
            ));
        }
    }
    for (name, experiment) in &meta.experiments {
        let line = text
            .lines()
            .position(|l| l.trim_start().starts_with(&format!("{name}:")))
            .map_or_else(|| key_line("experiments"), |i| i + 1);
        let problem = if !is_experiment_name(name) {
            Some(format!("experiment `{name}` must be named with a-z 0-9 _, starting with a letter (it names measured/{name}/ and `experiments.{name}`)"))
        } else if meta.keep.contains(name) {
            Some(format!("experiment `{name}` has the name of a file `keep:` keeps in measured/; rename one of them"))
        } else if experiment.seeds.is_empty() {
            Some(format!("experiment `{name}` has no seeds; give them, e.g. `seeds: [0]`"))
        } else if let Some(seed) = experiment
            .seeds
            .iter()
            .enumerate()
            .find_map(|(i, s)| experiment.seeds[..i].contains(s).then_some(s))
        {
            Some(format!("experiment `{name}` lists seed {seed} twice"))
        } else if let Some(bad) = experiment.args.first().filter(|a| !a.starts_with("--")) {
            Some(format!("experiment `{name}`'s args start with `{bad}`, not a flag; write them as [\"--name\", \"VALUE\", ...]"))
        } else if let Some((key, _)) =
            experiment.settings().into_iter().find(|(k, _)| k == "seed" || k == "out")
        {
            Some(format!("experiment `{name}` sets --{key}, which `cargo xtask measure` gives the artifact itself; remove it"))
        } else {
            None
        };
        if let Some(message) = problem {
            return Err(meta_error(line, 1, message));
        }
    }
    Ok(meta)
}

/// How many problems one reading of a `meta.yaml` reports at most.
const MAX_META_PROBLEMS: usize = 64;

/// `text` read as a [`Meta`], or every problem found on the way: each unknown key (with
/// the nearest key) and each string YAML read as a map (with the line quoted), found by
/// reading again with the problem's lines set aside; then the first other problem, when
/// it is the only one (a key missing because it was misspelled is the misspelling's
/// problem).
fn read_meta(text: &str) -> Result<Meta, Vec<MetaProblem>> {
    let mut lines: Vec<String> = text.split('\n').map(str::to_string).collect();
    let mut problems: Vec<MetaProblem> = Vec::new();
    loop {
        let current = lines.join("\n");
        let error = match serde_yaml::from_str::<Meta>(&current) {
            Ok(meta) if problems.is_empty() => return Ok(meta),
            Ok(_) => break,
            Err(e) => e,
        };
        let (line, column) = error.location().map(|l| (l.line(), l.column())).unwrap_or((1, 1));
        let text_of_error = error.to_string();
        let message = crate::located::without_location(&text_of_error);
        // A key given twice is reported at its mapping's start: point at the second one.
        let (line, column) = duplicate_at(&current, message, line).unwrap_or((line, column));
        // A problem found again: setting its lines aside did not get past it.
        let again = |problems: &[MetaProblem]| problems.iter().any(|p| p.line == line);
        let set_aside = if message.starts_with("unknown field `") && !again(&problems) {
            problems.push(MetaProblem { line, column, message: did_you_mean(message) });
            set_aside_block(&mut lines, line)
        } else if (message.contains("invalid type: map, expected a string")
            || message.starts_with("mapping values are not allowed"))
            && !again(&problems)
        {
            let (hint, done) = quote_map(&mut lines, line, message);
            problems.push(MetaProblem { line, column, message: hint });
            done
        } else {
            if problems.is_empty() {
                problems.push(MetaProblem { line, column, message: did_you_mean(message) });
            }
            break;
        };
        if !set_aside || problems.len() >= MAX_META_PROBLEMS {
            break;
        }
    }
    problems.sort_by_key(|p| (p.line, p.column));
    problems.dedup();
    Err(problems)
}

/// Line `line` (1-based) of `lines` and the lines under it that are indented deeper (its
/// value), emptied: a key set aside so the rest of the file can be read. False when there
/// is no such line.
fn set_aside_block(lines: &mut [String], line: usize) -> bool {
    let Some(first) = lines.get(line.wrapping_sub(1)) else { return false };
    if first.trim().is_empty() {
        return false;
    }
    let indent = first.len() - first.trim_start().len();
    lines[line - 1].clear();
    for l in lines.iter_mut().skip(line) {
        let deeper = l.len() - l.trim_start().len() > indent;
        if !(l.trim().is_empty() || deeper || l.trim_start().starts_with('#')) {
            break;
        }
        l.clear();
    }
    true
}

/// For serde's "`KEY`: invalid type: map, expected a string" at `line`: the problem with
/// the line to write (the text in double quotes), and whether the line was replaced by a
/// quoted string so the rest of the file can be read.
fn quote_map(lines: &mut [String], line: usize, message: &str) -> (String, bool) {
    let field = match message.split_once(": invalid type") {
        Some((field, _)) => field.to_string(),
        // `title: Part 1: the start`: the key of the line.
        None => {
            let line = lines.get(line.wrapping_sub(1)).map_or("", |l| l.trim_start());
            line.trim_start_matches("- ").split(':').next().unwrap_or("a value").to_string()
        }
    };
    let Some(written) = lines.get(line.wrapping_sub(1)).cloned() else {
        return (format!("{message}; a text holding `: ` must be quoted"), false);
    };
    let indent = &written[..written.len() - written.trim_start().len()];
    let body = written.trim_start();
    // The value: after a list item's `- `, or after the key's `: ` when the key is not
    // the value's own first word.
    let (lead, value) = match body.strip_prefix("- ") {
        Some(value) => ("- ".to_string(), value),
        None => match body.split_once(": ") {
            Some((key, value)) if !key.contains(' ') && value.contains(": ") => {
                (format!("{key}: "), value)
            }
            _ => (String::new(), body),
        },
    };
    // Without a trailing comment; with the lines that continue it (indented deeper).
    let mut value = value.split(" #").next().unwrap_or(value).trim_end().to_string();
    for next in lines.iter_mut().skip(line) {
        let deeper = next.len() - next.trim_start().len() > indent.len();
        if next.trim().is_empty() || !deeper || next.trim_start().starts_with('#') {
            break;
        }
        value.push(' ');
        value.push_str(next.split(" #").next().unwrap_or("").trim());
        next.clear();
    }
    let quoted = serde_json::to_string(&value).unwrap_or_else(|_| format!("\"{value}\""));
    let fixed = format!("{indent}{lead}{quoted}");
    let hint = format!(
        "`{field}` is text holding `: `, which YAML reads as a key and a value (a map); quote the whole text: `{}`",
        fixed.trim_start()
    );
    lines[line - 1] = fixed;
    (hint, true)
}

/// serde's "unknown field `subtitel`, expected one of `id`, ..." with the closest known
/// key suggested, and where free keys go.
fn did_you_mean(message: &str) -> String {
    let Some(rest) = message.strip_prefix("unknown field `") else {
        return message.to_string();
    };
    let Some((unknown, expected)) = rest.split_once('`') else { return message.to_string() };
    let known: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
    let closest = known
        .iter()
        .map(|k| (strsim::levenshtein(unknown, k), *k))
        .filter(|(d, k)| *d <= 2.max(k.len() / 3))
        .min();
    let hint = match closest {
        Some((_, k)) => format!("did you mean `{k}`? "),
        None => String::new(),
    };
    format!(
        "unknown key `{unknown}`; {hint}the keys are {}; put keys of your own under `extra:`",
        known.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ")
    )
}

fn is_valid_id(id: &str) -> bool {
    !id.is_empty()
        && !id.starts_with('.')
        && id.bytes().all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'.' | b'-'))
}

impl Chapter {
    /// The chapter's id.
    pub fn id(&self) -> &str {
        &self.meta.id
    }

    /// The chapter directory, absolute.
    pub fn abs_dir(&self) -> PathBuf {
        self.root.join(&self.dir)
    }

    /// `meta.yaml`, relative to the root.
    pub fn meta_path(&self) -> PathBuf {
        self.dir.join(META_FILE)
    }

    /// The 1-based line of `key:` in `meta.yaml` (1 if it cannot be found).
    pub fn meta_line(&self, key: &str) -> usize {
        let prefix = format!("{key}:");
        self.meta_text.lines().position(|l| l.starts_with(&prefix)).map_or(1, |i| i + 1)
    }

    /// Resolve `file`, written relative to the chapter directory, to a file inside the
    /// repository. Rejects absolute paths, `..` that leaves the repository, symlinks that
    /// lead out of it, and paths where no file exists.
    pub fn resolve(&self, file: &str) -> Result<Resolved, PathError> {
        let as_path = Path::new(file);
        if as_path.has_root() || file.starts_with('/') || file.starts_with('\\') {
            return Err(PathError::Absolute { path: file.to_string() });
        }
        // The key: normalised relative to the chapter directory.
        let mut key: Vec<String> = Vec::new();
        // The repository path: normalised relative to the root; never climbs above it.
        let mut repo: Vec<String> = self
            .dir
            .components()
            .filter_map(|c| match c {
                Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
                _ => None,
            })
            .collect();
        for component in as_path.components() {
            match component {
                Component::CurDir => {}
                Component::ParentDir => {
                    if repo.pop().is_none() {
                        return Err(PathError::ParentEscape { path: file.to_string() });
                    }
                    if key.last().is_some_and(|k| k != "..") {
                        key.pop();
                    } else {
                        key.push("..".to_string());
                    }
                }
                Component::Normal(s) => {
                    let s = s.to_string_lossy().into_owned();
                    repo.push(s.clone());
                    key.push(s);
                }
                Component::RootDir | Component::Prefix(_) => {
                    return Err(PathError::Absolute { path: file.to_string() });
                }
            }
        }
        let repo_path: PathBuf = repo.iter().collect();
        let abs = self.root.join(&repo_path);
        let missing =
            || PathError::Missing { path: file.to_string(), repo_path: repo_path.clone() };
        if key.is_empty() || std::fs::symlink_metadata(&abs).is_err() {
            return Err(missing());
        }
        match abs.canonicalize() {
            Ok(real) if !real.starts_with(&self.root) => {
                return Err(PathError::SymlinkEscape { path: file.to_string(), target: real });
            }
            Ok(real) if real.is_file() => {}
            // A dangling symlink, a directory, or unreadable.
            _ => return Err(missing()),
        }
        Ok(Resolved { key: key.join("/"), repo_path, abs })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "id: ch-demo\ntitle: Demo\nartifact: demo.rs\nobjectives:\n  - one\nsubtitle: Sub\nextra:\n  exercise_checks:\n    a: 1\n";

    #[test]
    fn meta_keeps_typed_and_extra_keys() {
        let meta = parse_meta(Path::new("m.yaml"), GOOD.as_bytes()).unwrap();
        assert_eq!(meta.id, "ch-demo");
        assert_eq!(meta.subtitle.as_deref(), Some("Sub"));
        assert_eq!(meta.course, None);
        assert!(meta.extra.contains_key("exercise_checks"));
    }

    #[test]
    fn unknown_keys_are_errors_with_a_did_you_mean() {
        let text = "id: x\ntitle: T\nartifact: a.rs\nobjectives: []\nsubtitel: S\n";
        let err = parse_meta(Path::new("m.yaml"), text.as_bytes()).unwrap_err();
        let ChapterError::Meta { problems, .. } = err else { panic!("{err}") };
        let MetaProblem { line, message, .. } = &problems[0];
        assert_eq!(*line, 5);
        assert!(message.contains("unknown key `subtitel`; did you mean `subtitle`?"), "{message}");
        assert!(message.contains("under `extra:`"), "{message}");
        let far = "id: x\ntitle: T\nartifact: a.rs\nobjectives: []\nzzzzzz: S\n";
        let err = parse_meta(Path::new("m.yaml"), far.as_bytes()).unwrap_err().to_string();
        assert!(!err.contains("did you mean"), "{err}");
    }

    #[test]
    fn every_unknown_key_and_every_string_read_as_a_map_at_once() {
        let text = "id: x\ntitle: T\nartifact: a.py\nobjectives:\n  - Read the loop\n  - Explain why: it halves\n  - Say it: twice,\n    then once more  # a note\nsubtitel: S\nphse: P\nsources:\n  - a.py\nsubtitle: Part 1: the start\n";
        let err = parse_meta(Path::new("m.yaml"), text.as_bytes()).unwrap_err();
        let ChapterError::Meta { problems, .. } = &err else { panic!("{err}") };
        let at = |needle: &str| text.lines().position(|l| l.contains(needle)).unwrap() + 1;
        let lines: Vec<usize> = problems.iter().map(|p| p.line).collect();
        assert_eq!(
            lines,
            [
                at("Explain why"),
                at("Say it"),
                at("subtitel"),
                at("phse"),
                at("sources"),
                at("Part 1")
            ],
            "{err}"
        );
        assert!(problems[5].message.contains(r#"`subtitle: "Part 1: the start"`"#), "{err}");
        assert!(problems[0].message.contains(r#"`- "Explain why: it halves"`"#), "{err}");
        assert!(problems[0].message.contains("objectives[1]"), "{err}");
        assert!(problems[1].message.contains(r#"`- "Say it: twice, then once more"`"#), "{err}");
        assert!(problems[2].message.contains("did you mean `subtitle`?"), "{err}");
        assert!(problems[3].message.contains("did you mean `phase`?"), "{err}");
        // Written as the hints say, the file reads.
        let fixed = text
            .replace("- Explain why: it halves", "- \"Explain why: it halves\"")
            .replace(
                "- Say it: twice,\n    then once more  # a note",
                "- \"Say it: twice, then once more\"",
            )
            .replace("subtitel", "subtitle")
            .replace("phse", "phase")
            .replace("sources:\n  - a.py\n", "")
            .replace("subtitle: Part 1: the start", "literals: []");
        let meta = parse_meta(Path::new("m.yaml"), fixed.as_bytes()).unwrap();
        assert_eq!(meta.objectives[1], "Explain why: it halves");
    }

    #[test]
    fn malformed_meta_reports_line_and_column() {
        let err = parse_meta(Path::new("m.yaml"), b"id: x\ntitle: [unclosed\nartifact: a.rs\n")
            .unwrap_err();
        let ChapterError::Meta { problems, .. } = err else { panic!("{err}") };
        assert!(problems[0].line >= 2, "{problems:?}");
        assert!(problems[0].column >= 1);
    }

    #[test]
    fn missing_key_and_bad_id_are_meta_errors() {
        let err =
            parse_meta(Path::new("m.yaml"), b"id: x\ntitle: T\nartifact: a.rs\n").unwrap_err();
        assert!(err.to_string().contains("objectives"), "{err}");
        let err = parse_meta(
            Path::new("m.yaml"),
            b"title: T\nid: ../up\nartifact: a.rs\nobjectives: []\n",
        )
        .unwrap_err();
        let ChapterError::Meta { problems, .. } = &err else { panic!("{err}") };
        assert_eq!(problems[0].line, 2, "{err}");
    }

    #[test]
    fn a_key_given_twice_is_reported_at_its_second_line() {
        let text = format!("{GOOD}id: again\n");
        let err = parse_meta(Path::new("m"), text.as_bytes()).unwrap_err();
        let ChapterError::Meta { problems, .. } = &err else { panic!("{err}") };
        let MetaProblem { line, message, .. } = &problems[0];
        assert_eq!(*line, text.lines().count(), "{err}");
        assert!(message.contains("duplicate field `id`"), "{err}");
    }

    fn chapter_in(root: &Path) -> Chapter {
        let root = root.canonicalize().unwrap();
        std::fs::create_dir_all(root.join("chapter/c/sub")).unwrap();
        std::fs::write(root.join("chapter/c/a.rs"), "").unwrap();
        std::fs::write(root.join("chapter/shared.py"), "").unwrap();
        Chapter {
            root,
            dir: PathBuf::from("chapter/c"),
            meta: parse_meta(Path::new("m"), GOOD.as_bytes()).unwrap(),
            meta_text: GOOD.to_string(),
        }
    }

    #[test]
    fn resolve_normalises_and_stays_inside() {
        let tmp = tempfile::tempdir().unwrap();
        let ch = chapter_in(tmp.path());
        assert_eq!(ch.resolve("./sub/../a.rs").unwrap().key, "a.rs");
        let shared = ch.resolve("../shared.py").unwrap();
        assert_eq!(shared.key, "../shared.py");
        assert_eq!(shared.repo_path, PathBuf::from("chapter/shared.py"));
        assert!(matches!(ch.resolve("../../../etc/passwd"), Err(PathError::ParentEscape { .. })));
        assert!(matches!(ch.resolve("/etc/passwd"), Err(PathError::Absolute { .. })));
        assert!(matches!(ch.resolve("nope.rs"), Err(PathError::Missing { .. })));
        assert!(matches!(ch.resolve("sub"), Err(PathError::Missing { .. })));
    }

    #[cfg(unix)]
    #[test]
    fn resolve_rejects_symlinks_out_of_the_repository() {
        let outside = tempfile::tempdir().unwrap();
        std::fs::write(outside.path().join("secret.py"), "x").unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let ch = chapter_in(tmp.path());
        std::os::unix::fs::symlink(outside.path().join("secret.py"), ch.abs_dir().join("link.py"))
            .unwrap();
        assert!(matches!(ch.resolve("link.py"), Err(PathError::SymlinkEscape { .. })));
    }

    #[test]
    fn find_root_walks_up_to_the_workspace() {
        let tmp = tempfile::tempdir().unwrap();
        std::fs::write(tmp.path().join("Cargo.toml"), "[workspace]\nmembers = []\n").unwrap();
        std::fs::create_dir_all(tmp.path().join("a/b")).unwrap();
        std::fs::write(tmp.path().join("a/Cargo.toml"), "[package]\nname = \"a\"\n").unwrap();
        assert_eq!(find_root(&tmp.path().join("a/b")), tmp.path());
        // A course inside the workspace is its own root.
        std::fs::create_dir_all(tmp.path().join("a/chapter/x")).unwrap();
        std::fs::write(tmp.path().join("a/chapter/course.yaml"), "title: A\n").unwrap();
        assert_eq!(find_root(&tmp.path().join("a/chapter/x")), tmp.path().join("a"));
    }
}
