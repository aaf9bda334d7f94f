//! Inline code in the prose that names the chapter's code must resolve against it.
//!
//! An inline code span is a code reference when it looks like one:
//!
//! - `name()` (or `Type::name()`): a function, method, macro or closure;
//! - `CamelCase`: a type (struct, enum, trait, alias, variant) or a name imported with
//!   `use`;
//! - `SCREAMING_CASE`: a constant or static;
//! - `snake_case_with_underscore`: any item, field, binding or import;
//! - `--flag` or `--flag VALUE`: a clap flag of the artifact; with a value, the flag's
//!   default (`default_value_t = ...` / `default_value = "..."`) must be that value;
//! - a path with `/` or a file extension (`.rs .json .csv .yaml .md .toml .safetensors
//!   .lock .py`), optionally with `#region`: a file or directory relative to the chapter
//!   directory or the repository root, a path under the artifact's `--out` default or
//!   `target/`, or a file name the artifact's code spells out as a string (a file it
//!   writes or reads).
//!
//! Symbols come from the whole artifact and every Rust source of the `chapter/common`
//! crates it uses, read with syn. Anything else in backticks (commands, prose words,
//! numbers, expressions) is not a reference.
//!
//! Entry points: [`Index::build`] and [`check`].

use crate::located::FileError;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use crate::paths::join_normal;
use crate::prose::document::Prose;
use crate::tree::chapter::Chapter;
use crate::tree::region;
use crate::tree::symbols::{self, Symbol, SymbolKind};

/// File extensions that make a backticked word a path.
const EXTENSIONS: [&str; 13] = [
    "rs",
    "json",
    "csv",
    "yaml",
    "yml",
    "md",
    "toml",
    "safetensors",
    "lock",
    "py",
    "html",
    "svg",
    "txt",
];

/// Functions of mathematics (`sqrt(acp)` is a formula, not the chapter's code).
const MATH: [&str; 20] = [
    "sqrt", "exp", "log", "ln", "sin", "cos", "tan", "tanh", "sigmoid", "softmax", "abs", "min",
    "max", "argmax", "argmin", "E", "P", "Var", "det", "arctan2",
];

/// Crates whose paths (`std::...`) are not the chapter's code.
const EXTERNAL: [&str; 4] = ["std", "core", "alloc", "crate"];

/// Everything the chapter's code defines, for resolving references.
#[derive(Debug, Clone, Default)]
pub struct Index {
    /// Name → the kinds of thing it names.
    symbols: BTreeMap<String, BTreeSet<SymbolKind>>,
    /// The artifact's clap flags.
    pub flags: Vec<Symbol>,
    /// Constants → their value's source text, when known.
    constants: BTreeMap<String, Option<String>>,
    /// String literals in the artifact.
    literals: BTreeSet<String>,
    /// Names of the chapter's own crates (the artifact's package and chapter/common).
    crates: BTreeSet<String>,
    /// The artifact, relative to the repository root.
    artifact: String,
    /// How many other source files were indexed.
    others: usize,
    /// Every identifier the chapter's code uses (its imports' names, attributes, calls),
    /// and the keys of its records: a name a reader of the code or the data sees.
    used: BTreeSet<String>,
    /// What the course's other chapters define: name → the chapter's id.
    siblings: BTreeMap<String, String>,
    /// The first segment of every literal that holds a `/` (a directory the code names).
    literal_dirs: BTreeSet<String>,
    /// The file name of every literal.
    literal_names: BTreeSet<String>,
    /// Every name-like word of every literal.
    literal_words: BTreeSet<String>,
    /// Every file and directory of the repository, by each of its path's tails
    /// (`envs/cartpole`, `cartpole`), when known.
    repo_paths: Option<std::sync::Arc<BTreeSet<String>>>,
    /// Every code-like word (with a `_` or a capital) of the artifact's text, comments
    /// included: a name the artifact mentions is one its reader finds there.
    mentioned: BTreeSet<String>,
}

/// A reference that does not resolve.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unresolved {
    /// 1-based line in the prose.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// The inline code, as written.
    pub code: String,
    /// Why it does not resolve (without the fix).
    pub reason: String,
}

/// What an inline code span refers to.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Reference {
    Function(String),
    Type(String),
    Constant(String),
    Symbol(String),
    Flag {
        name: String,
        value: Option<String>,
    },
    Path(String),
    /// `first::...::last`: names the chapter's code when `first` does.
    Qualified {
        first: String,
        last: String,
    },
}

/// Every code-like word of `text`: an identifier with a `_` or a capital letter.
fn code_words(text: &str) -> BTreeSet<String> {
    let words = text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'));
    let code_like =
        |w: &&str| is_ident(w) && (w.contains('_') || w.bytes().any(|b| b.is_ascii_uppercase()));
    words.filter(code_like).map(str::to_string).collect()
}

fn is_ident(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn classify(code: &str) -> Option<Reference> {
    let code = code.trim();
    if let Some(rest) = code.strip_prefix("--") {
        // `--flag VALUE` and `--flag=VALUE` alike.
        let (name, value) = match code.split_once('=') {
            Some((name, value)) if !name.contains(char::is_whitespace) => {
                (name, Some(value.trim().to_string()).filter(|v| !v.is_empty()))
            }
            _ => {
                let mut words = code.split_whitespace();
                let name = words.next()?;
                let value = words.next().map(str::to_string);
                if words.next().is_some() {
                    return None;
                }
                (name, value)
            }
        };
        let flag_ok = !rest.is_empty()
            && name[2..].bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-')
            && name.as_bytes().get(2).is_some_and(u8::is_ascii_alphanumeric);
        return flag_ok.then(|| Reference::Flag { name: name.to_string(), value });
    }
    if code.contains(char::is_whitespace) || code.contains("://") {
        return None;
    }
    // name(), Type::name(), value.name(...)
    if let Some(open) = code.find('(') {
        if !code.ends_with(')') {
            return None;
        }
        let callee = &code[..open];
        let last = callee.rsplit(['.', ':']).next().unwrap_or(callee);
        let first = callee.split([':', '.']).next().unwrap_or(callee);
        let segments_ok = callee.split("::").all(|s| s.split('.').all(is_ident));
        if !segments_ok || EXTERNAL.contains(&first) || MATH.contains(&callee) {
            return None;
        }
        return Some(Reference::Function(last.to_string()));
    }
    if code.contains("::") {
        let segments: Vec<&str> = code.split("::").collect();
        if !segments.iter().all(|s| is_ident(s)) || EXTERNAL.contains(&segments[0]) {
            return None;
        }
        return Some(Reference::Qualified {
            first: segments[0].to_string(),
            last: segments.last()?.to_string(),
        });
    }
    let (file, _) = code.split_once('#').unwrap_or((code, ""));
    let has_ext = Path::new(file)
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| EXTENSIONS.contains(&e))
        && file.len() > file.rfind('.').unwrap_or(0) + 1
        && !file.starts_with('.');
    let path_chars = file.bytes().all(|b| b.is_ascii_alphanumeric() || b"_.-/~".contains(&b));
    let slashed =
        file.contains('/') && file.split('/').filter(|s| !s.is_empty()).all(|s| s.len() >= 2);
    if path_chars && (has_ext || slashed) && !file.is_empty() {
        return Some(Reference::Path(code.to_string()));
    }
    if !is_ident(code) {
        return None;
    }
    let has_lower = code.bytes().any(|b| b.is_ascii_lowercase());
    let has_upper = code.bytes().any(|b| b.is_ascii_uppercase());
    let first_upper = code.as_bytes()[0].is_ascii_uppercase();
    if first_upper && has_lower && !code.contains('_') {
        Some(Reference::Type(code.to_string()))
    } else if first_upper && !has_lower && code.len() >= 2 {
        Some(Reference::Constant(code.to_string()))
    } else if !has_upper && code.trim_start_matches('_').contains('_') {
        Some(Reference::Symbol(code.to_string()))
    } else {
        None
    }
}

impl Index {
    /// Index the artifact (`artifact`, relative to the root, and its text) and the other
    /// Rust `sources` (path, text) of the chapter's code; `crates` are the names of the
    /// chapter's own packages. A source that does not parse is an error at its line.
    pub fn build(
        artifact: &str,
        artifact_text: &str,
        sources: &[(String, String)],
        crates: impl IntoIterator<Item = String>,
    ) -> Result<Index, FileError> {
        let mut index = Index {
            artifact: artifact.to_string(),
            others: sources.len(),
            crates: crates.into_iter().map(|c| c.replace('-', "_")).collect(),
            ..Index::default()
        };
        let symbols = symbols::symbols(artifact_text).map_err(|e| e.in_file(artifact))?;
        index.flags = symbols.iter().filter(|s| s.kind == SymbolKind::Flag).cloned().collect();
        index.add(symbols);
        for (path, text) in sources {
            let mut symbols = symbols::symbols(text).map_err(|e| e.in_file(path))?;
            // Only the artifact's own bindings and imports are the chapter's names.
            symbols.retain(|s| !matches!(s.kind, SymbolKind::Local | SymbolKind::Flag));
            index.add(symbols);
        }
        let (literals, used) = string_literals(artifact_text);
        index.literals = literals;
        index.used = used;
        index.used.extend(backticked(artifact_text));
        for (_, text) in sources {
            index.used.extend(string_literals(text).1);
        }
        index.mentioned = code_words(artifact_text);
        index.resolve_constant_defaults();
        Ok(index)
    }

    /// Index a Python artifact (`artifact`, relative to the root, and its text): its
    /// defs, classes, assigned names and parameters, argparse flags with their defaults,
    /// and its string literals. tree-sitter reads broken code too, so this cannot fail.
    pub fn build_python(artifact: &str, artifact_text: &str, tree: &tree_sitter::Tree) -> Index {
        let symbols = crate::tree::python::symbols(artifact_text, tree);
        let mut index = Index { artifact: artifact.to_string(), ..Index::default() };
        index.flags = symbols.iter().filter(|s| s.kind == SymbolKind::Flag).cloned().collect();
        index.add(symbols);
        index.literals = crate::tree::python::string_literals(artifact_text, tree);
        index.used = crate::tree::python::identifiers(artifact_text, tree);
        index.used.extend(backticked(artifact_text));
        index.mentioned = code_words(artifact_text);
        index.resolve_constant_defaults();
        index
    }

    /// Add what a Python module the artifact imports defines (a shared helper the
    /// measurement follows), as the module tree's files count for a Rust artifact; its
    /// flags are not the artifact's.
    pub fn add_python_module(&mut self, text: &str) {
        let tree = crate::tree::python::parse(text);
        let symbols = crate::tree::python::symbols(text, &tree);
        self.add(symbols.into_iter().filter(|s| s.kind != SymbolKind::Flag).collect());
        self.used.extend(crate::tree::python::identifiers(text, &tree));
        self.used.extend(backticked(text));
    }

    /// Add the names another file the chapter shows uses (a file a panel includes from),
    /// Python or Rust by `path`'s extension; a file that does not tokenize adds nothing.
    pub fn add_shown(&mut self, path: &str, text: &str) {
        if path.ends_with(".py") {
            let tree = crate::tree::python::parse(text);
            self.used.extend(crate::tree::python::identifiers(text, &tree));
            for s in crate::tree::python::symbols(text, &tree) {
                self.used.insert(s.name);
            }
        } else if path.ends_with(".rs") {
            self.used.extend(string_literals(text).1);
        }
    }

    /// Add names a reader of the chapter sees (its regions' names).
    pub fn add_names(&mut self, names: impl IntoIterator<Item = String>) {
        self.used.extend(names);
    }

    /// Add the keys of the chapter's records (`best_on_val`), at any depth.
    pub fn add_record_keys(&mut self, value: &serde_json::Value) {
        let mut stack = vec![value];
        while let Some(v) = stack.pop() {
            match v {
                serde_json::Value::Object(map) => {
                    for (k, v) in map {
                        self.used.insert(k.clone());
                        stack.push(v);
                    }
                }
                serde_json::Value::Array(items) => stack.extend(items),
                _ => {}
            }
        }
    }

    /// The names this chapter's code gives a reader of another chapter: what it defines
    /// and uses, the name-like words of its strings, and its flags (`--name`).
    pub fn course_names(&self) -> BTreeSet<String> {
        let mut out: BTreeSet<String> = self.symbols.keys().cloned().collect();
        out.extend(self.used.iter().cloned());
        out.extend(self.literal_words.iter().cloned());
        out.extend(self.flags.iter().map(|f| f.name.clone()));
        out
    }

    /// Set what the course's other chapters define (name → chapter id).
    pub fn set_siblings(&mut self, siblings: BTreeMap<String, String>) {
        self.siblings = siblings;
    }

    /// Set the repository's paths, by each of their tails (see [`path_tails`]).
    pub fn set_repo_paths(&mut self, paths: std::sync::Arc<BTreeSet<String>>) {
        self.repo_paths = Some(paths);
    }

    /// Whether a string of the code spells `name` (whole, or as a word of it), or the
    /// artifact's text mentions it (in a comment, say).
    fn spells(&self, name: &str) -> bool {
        self.literals.contains(name)
            || self.literal_words.contains(name)
            || self.mentioned.contains(name)
    }

    /// Whether `name` is the common stem of names the chapter has (`probe_mse` of
    /// `probe_mse_aligned` and `probe_mse_random`): a reader means the family.
    fn stems(&self, name: &str) -> bool {
        let prefix = format!("{name}_");
        let starts = |set: &BTreeSet<String>| {
            set.range(prefix.clone()..).next().is_some_and(|n| n.starts_with(&prefix))
        };
        name.contains('_')
            && (starts(&self.used) || starts(&self.literal_words) || starts(&self.mentioned))
    }

    /// Whether `name` is a Python module of the repository (`name.py` or a package).
    fn is_module(&self, name: &str) -> bool {
        self.repo_paths.as_ref().is_some_and(|p| {
            p.contains(&format!("{name}.py")) || p.contains(&format!("{name}/__init__.py"))
        })
    }

    /// The other chapter that defines `name`, if one does.
    pub fn sibling_of(&self, name: &str) -> Option<&str> {
        self.siblings.get(name).map(String::as_str)
    }

    /// A flag whose default is a constant's name (`default_value_t = EPOCHS`, `default=
    /// EPOCHS`) has that constant's value as its default.
    fn resolve_constant_defaults(&mut self) {
        for l in &self.literals {
            let l = l.trim_start_matches("./");
            if let Some((dir, _)) = l.split_once('/') {
                self.literal_dirs.insert(dir.to_string());
            }
            self.literal_dirs.insert(l.to_string());
            if let Some(name) = Path::new(l).file_name().and_then(|n| n.to_str()) {
                self.literal_names.insert(name.to_string());
            }
            // The names a string spells (`"modes_covered={n}"`, a log key, a timeline).
            for word in l.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')) {
                if word.contains('_') || word.bytes().any(|b| b.is_ascii_uppercase()) {
                    self.literal_words.insert(word.to_string());
                }
            }
        }
        let values: BTreeMap<String, String> = self
            .constants
            .iter()
            .filter_map(|(name, value)| Some((name.clone(), value.clone()?)))
            .collect();
        for flag in &mut self.flags {
            if let Some(value) = flag.default.as_ref().and_then(|d| values.get(d.trim())) {
                flag.default = Some(value.trim_matches('"').to_string());
            }
        }
    }

    fn add(&mut self, symbols: Vec<Symbol>) {
        for s in symbols {
            if s.kind == SymbolKind::Const {
                self.constants.insert(s.name.clone(), s.default.clone());
            }
            if s.kind != SymbolKind::Flag {
                self.symbols.entry(s.name).or_default().insert(s.kind);
            }
        }
    }

    /// The artifact's `--out` default, if it has that flag.
    fn out_default(&self) -> Option<&str> {
        self.flags.iter().find(|f| f.name == "--out").and_then(|f| f.default.as_deref())
    }

    fn resolves(&self, name: &str, kinds: &[SymbolKind]) -> bool {
        self.crates.contains(name)
            || self.used.contains(name)
            || self.siblings.contains_key(name)
            || self
                .symbols
                .get(name)
                .is_some_and(|k| kinds.is_empty() || kinds.iter().any(|w| k.contains(w)))
    }

    fn suggest(&self, name: &str) -> String {
        let best = self
            .symbols
            .keys()
            .map(|k| (strsim::levenshtein(name, k), k))
            .filter(|(d, k)| *d > 0 && *d <= (name.len() / 3).max(1) && k.len() > 1)
            .min();
        best.map(|(_, k)| format!("; did you mean `{k}`?")).unwrap_or_default()
    }

    fn scope(&self) -> String {
        match self.others {
            0 => format!("`{}`", self.artifact),
            n => format!("`{}` and the {n} sources of its chapter/common crates", self.artifact),
        }
    }
}

/// Every identifier source `text` writes in backticks (its comments name their own
/// code so: `` # `modes_covered` bins the samples ``).
fn backticked(text: &str) -> impl Iterator<Item = String> + '_ {
    text.split('`').skip(1).step_by(2).filter(|w| is_ident(w)).map(str::to_string)
}

/// Every string literal's value in Rust source `text`, and every identifier it uses.
fn string_literals(text: &str) -> (BTreeSet<String>, BTreeSet<String>) {
    // `collect_literals` recurses once per nested group: on the parse stack, whose span
    // map dies with its thread.
    crate::nesting::on_parse_stack(|| {
        let (mut out, mut idents) = (BTreeSet::new(), BTreeSet::new());
        if let Ok(stream) = text.parse::<proc_macro2::TokenStream>() {
            collect_literals(stream, &mut out, &mut idents);
        }
        (out, idents)
    })
}

fn collect_literals(
    stream: proc_macro2::TokenStream,
    out: &mut BTreeSet<String>,
    idents: &mut BTreeSet<String>,
) {
    for tt in stream {
        match tt {
            proc_macro2::TokenTree::Group(g) => collect_literals(g.stream(), out, idents),
            proc_macro2::TokenTree::Literal(lit) => {
                if let Ok(s) = syn::parse_str::<syn::LitStr>(&lit.to_string()) {
                    out.insert(s.value());
                }
            }
            proc_macro2::TokenTree::Ident(i) => {
                idents.insert(i.to_string());
            }
            proc_macro2::TokenTree::Punct(_) => {}
        }
    }
}

fn numbers_equal(a: &str, b: &str) -> bool {
    match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Why `reference` does not resolve, if it does not.
fn resolve(reference: &Reference, chapter: &Chapter, index: &Index) -> Option<String> {
    use SymbolKind as K;
    let missing = |name: &str, what: &str| {
        format!("names no {what} in {}{}", index.scope(), index.suggest(name))
    };
    match reference {
        Reference::Function(name) => (!index
            .resolves(name, &[K::Fn, K::Method, K::Macro, K::Local, K::Import]))
        .then(|| missing(name, "function")),
        Reference::Type(name) => (!index
            .resolves(name, &[K::Struct, K::Enum, K::Trait, K::TypeAlias, K::Variant, K::Import]))
        .then(|| missing(name, "type")),
        Reference::Constant(name) => (!index.resolves(name, &[K::Const, K::Static, K::Import])
            && !index.spells(name))
        .then(|| missing(name, "constant")),
        Reference::Symbol(name) => (!index.resolves(name, &[])
            && !index.spells(name)
            && !index.is_module(name)
            && !index.stems(name))
        .then(|| missing(name, "item, field or binding")),
        // A path into another crate's code (`rand::Rng`) is not the chapter's to check.
        Reference::Qualified { first, last } => (index.resolves(first, &[])
            && !index.resolves(last, &[]))
        .then(|| missing(last, "item")),
        // Another chapter's flag (`the primer's --naive`) is that chapter's to check.
        Reference::Flag { name, .. }
            if index.sibling_of(name).is_some() && !index.flags.iter().any(|f| &f.name == name) =>
        {
            None
        }
        Reference::Flag { name, value } => {
            let Some(flag) = index.flags.iter().find(|f| &f.name == name) else {
                let known: Vec<&str> = index.flags.iter().map(|f| f.name.as_str()).collect();
                let known = if known.is_empty() {
                    "it has no clap flags".to_string()
                } else {
                    format!("its flags: {}", known.join(", "))
                };
                return Some(format!(
                    "is not a flag of the artifact `{}` ({known})",
                    index.artifact
                ));
            };
            // A value the flag can take: its default, a number, a placeholder (`N`,
            // `PATH`, `<dir>`), a path, or a word the artifact's code spells out (a choice
            // it compares against).
            let value = value.as_ref()?;
            let placeholder = value.starts_with('<')
                || (value.bytes().any(|b| b.is_ascii_uppercase())
                    && !value.bytes().any(|b| b.is_ascii_lowercase()));
            let takes = flag.default.as_ref().is_some_and(|d| numbers_equal(d, value))
                || value.parse::<f64>().is_ok()
                || placeholder
                || value.contains('/')
                || index.literals.contains(value)
                || index.literals.contains(&value.replace('-', "_"))
                || index.sibling_of(value).is_some();
            (!takes).then(|| {
                let default = match &flag.default {
                    Some(d) => format!("defaults to `{d}`"),
                    None => "has no default".to_string(),
                };
                format!(
                    "gives a value the artifact never spells: `{name}` {default} in `{}` (line {}), and no string of the code is `{value}`",
                    index.artifact, flag.line
                )
            })
        }
        Reference::Path(code) => {
            let (file, region) = code.split_once('#').unwrap_or((code, ""));
            let file = file.trim_end_matches('/');
            let under = |prefix: &str| {
                let prefix = prefix.trim_end_matches('/');
                file == prefix || file.starts_with(&format!("{prefix}/"))
            };
            if index.out_default().is_some_and(under) || under("target") {
                return None;
            }
            // A path under a directory the code spells out (`Path("outputs") / ...`,
            // `"outputs/run.json"`), or whose file name a string of the code holds.
            let first = file.split('/').next().unwrap_or(file);
            let name = file.rsplit('/').next().unwrap_or(file);
            let spelt = file.contains('/') && index.literal_dirs.contains(first);
            let in_repo = index.repo_paths.as_ref().is_some_and(|p| p.contains(file));
            if in_repo && region.is_empty() {
                return None;
            }
            if region.is_empty() && (spelt || index.literal_names.contains(name)) {
                return None;
            }
            let candidates = [join_normal(&chapter.dir, file), join_normal(Path::new(""), file)];
            let found = candidates.into_iter().flatten().find(|p| chapter.root.join(p).exists());
            let named = index.literals.contains(file) || index.literal_names.contains(file);
            match found {
                Some(path) if !region.is_empty() => {
                    let bytes = std::fs::read(chapter.root.join(&path)).ok()?;
                    match region::parse(&path, &bytes) {
                        Ok(r) if r.get(region).is_some() => None,
                        Ok(r) => Some(format!(
                            "names a region `{file}` does not have (its regions: {})",
                            r.names().join(", ")
                        )),
                        Err(_) => None,
                    }
                }
                Some(_) => None,
                None if named && region.is_empty() => None,
                None => Some(format!(
                    "is neither in the chapter directory nor in the repository, and `{}` does not name it",
                    index.artifact
                )),
            }
        }
    }
}

/// The inline code spans of `prose` that are prose, not code: more than one word, none
/// of them code-like (no brackets, operators, flags, paths or `_` names), so not a
/// reference either (`` `21.5% of seeds` ``): their text and 1-based line and column. The
/// typed-number check reads their numbers as it reads the prose's.
pub fn prose_spans(prose: &Prose) -> Vec<(String, usize, usize)> {
    let code_like = |w: &str| {
        w.starts_with('-') && w.len() > 1 && !w[1..].starts_with(|c: char| c.is_ascii_digit())
            || w.contains([
                '(', ')', '[', ']', '{', '}', '=', '<', '>', ';', '/', '\\', '_', '`', '$',
            ])
            || w.contains("::")
    };
    prose
        .code_spans
        .iter()
        .filter(|s| {
            let words: Vec<&str> = s.code.split_whitespace().collect();
            words.len() > 1
                && words.iter().all(|w| !code_like(w))
                && words.iter().any(|w| w.chars().all(char::is_alphabetic))
                && classify(&s.code).is_none()
        })
        .map(|s| (s.code.clone(), s.line, s.column))
        .collect()
}

/// Every tail of every path of `paths` (`a/b/c` gives `a/b/c`, `b/c` and `c`), each
/// directory's with and without a trailing `/`.
pub fn path_tails<'p>(paths: impl IntoIterator<Item = &'p str>) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for path in paths {
        let path = path.trim_end_matches('/');
        let mut at = 0;
        loop {
            out.insert(path[at..].to_string());
            match path[at..].find('/') {
                Some(slash) => at += slash + 1,
                None => break,
            }
        }
    }
    out
}

/// The other chapter whose code `code` names (`step_once()` of the walk chapter), when the
/// chapter's own code does not name it: the page links the inline code to that chapter.
pub fn sibling_page<'i>(code: &str, index: &'i Index) -> Option<&'i str> {
    let name = match classify(code)? {
        Reference::Function(n)
        | Reference::Type(n)
        | Reference::Constant(n)
        | Reference::Symbol(n) => n,
        _ => return None,
    };
    let own = index.symbols.contains_key(&name) || index.used.contains(&name);
    (!own).then(|| index.sibling_of(&name)).flatten()
}

/// Whether a heading's text is the built-in section "Read the real thing" (the page's
/// guided reading of another project's code).
fn reads_another_project(heading: &str) -> bool {
    let words: String = heading
        .chars()
        .filter(|c| c.is_alphanumeric() || c.is_whitespace())
        .collect::<String>()
        .to_lowercase();
    words.split_whitespace().collect::<Vec<_>>() == ["read", "the", "real", "thing"]
}

/// Where the possessive of another project ends `before` (the prose up to an inline code
/// span), if it does: `llama.cpp's `, `` `pi0`'s ``, `onnxruntime's `, `PyTorch's `. An owner
/// after a determiner (`the policy's`, `the real library's`) is taken as a thing of the
/// chapter (its code is checked), and so is one that
/// names the chapter's own code (`` `dagger.rs`'s ``, `` `Expert`'s ``).
fn foreign_owner(before: &str, index: &Index) -> Option<usize> {
    const DETERMINERS: [&str; 14] = [
        "the", "a", "an", "our", "its", "this", "that", "each", "every", "your", "their", "his",
        "her", "whose",
    ];
    let rest = before.strip_suffix("'s ").or_else(|| before.strip_suffix("\u{2019}s "))?;
    let owner_start = rest.rfind(char::is_whitespace).map_or(0, |i| i + 1);
    let owner = rest[owner_start..].trim_matches(|c: char| c == '`' || c == '(' || c == '*');
    // `the policy's`, `the trained policy's`: a determiner, or an article two words back.
    let words_before: Vec<&str> = rest[..owner_start].split_whitespace().rev().take(2).collect();
    let artifact = Path::new(&index.artifact);
    let own_file = |f: Option<&std::ffi::OsStr>| f.is_some_and(|f| f == owner);
    // What the chapter defines is its own; what it imports is another project's.
    let defines =
        index.symbols.get(owner).is_some_and(|k| k.iter().any(|k| *k != SymbolKind::Import));
    let ours = own_file(artifact.file_name())
        || own_file(artifact.file_stem())
        || defines
        || index.crates.contains(owner);
    let lower: Vec<String> = words_before.iter().map(|w| w.to_ascii_lowercase()).collect();
    let determined = lower.first().is_some_and(|w| DETERMINERS.contains(&w.as_str()))
        || lower.get(1).is_some_and(|w| ["the", "a", "an"].contains(&w.as_str()));
    (!owner.is_empty() && !ours && !determined).then_some(before.len())
}

/// Whether `text` (prose between two inline code spans) ends a sentence or a paragraph.
fn sentence_ends(text: &str) -> bool {
    text.contains(". ") || text.contains(".\n") || text.contains("\n\n") || text.contains("? ")
}

/// `owner/name`: a repository of a code host, as prose names the project it reads.
fn is_repository(code: &str) -> bool {
    let mut parts = code.split('/');
    let (Some(owner), Some(name), None) = (parts.next(), parts.next(), parts.next()) else {
        return false;
    };
    let ok = |s: &str| {
        !s.is_empty() && s.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_.".contains(&b))
    };
    ok(owner) && ok(name) && !owner.starts_with('.') && !name.contains('.')
}

/// Every inline code span of `prose` that names the chapter's code and does not resolve.
///
/// Not references: inline code in a link to another site (that project's code), and,
/// in a section that reads another project (its heading is "Read the real thing", or it
/// names a repository `owner/name` that is no path here), what does not resolve from
/// there to the section's end.
pub fn check(prose: &Prose, chapter: &Chapter, index: &Index) -> Vec<Unresolved> {
    let mut out = Vec::new();
    let mut headings = prose.headings.iter().peekable();
    // The level of the heading under which another project's code is read, if it is.
    let (mut level, mut external): (usize, Option<usize>) = (1, None);
    // Where the possessive of another project was, while its sentence lasts.
    let mut owned_from: Option<usize> = None;
    for span in &prose.code_spans {
        while let Some((_, l, text)) = headings.next_if(|h| h.0 < span.span.start) {
            level = *l;
            if external.is_some_and(|e| *l <= e) {
                external = None;
            }
            if reads_another_project(text) {
                external = Some(*l);
            }
        }
        // Inline code in a link to another site is that project's code.
        if span.link.as_deref().is_some_and(|d| d.contains("://")) {
            continue;
        }
        // `llama.cpp's `Q8``: what follows a project's possessive, to the sentence's end,
        // is that project's code.
        let before = &prose.source[..span.span.start];
        if let Some(owner) = foreign_owner(before, index) {
            owned_from = Some(owner);
        } else if owned_from.is_some_and(|at| sentence_ends(&prose.source[at..span.span.start])) {
            owned_from = None;
        }
        let Some(reference) = classify(&span.code) else { continue };
        let Some(reason) = resolve(&reference, chapter, index) else { continue };
        if owned_from.is_some() {
            continue;
        }
        if matches!(reference, Reference::Path(_)) && is_repository(&span.code) {
            external = Some(external.map_or(level, |e| e.min(level)));
        }
        if external.is_some() {
            continue;
        }
        out.push(Unresolved {
            line: span.line,
            column: span.column,
            code: span.code.clone(),
            reason,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_looks_like_code() {
        let c = |s: &str| classify(s);
        assert_eq!(c("collect_bc_demos"), Some(Reference::Symbol("collect_bc_demos".into())));
        assert_eq!(c("train()"), Some(Reference::Function("train".into())));
        assert_eq!(c("Policy::act(&obs)"), Some(Reference::Function("act".into())));
        assert_eq!(c("WalkEnv"), Some(Reference::Type("WalkEnv".into())));
        assert_eq!(c("Z95"), Some(Reference::Constant("Z95".into())));
        assert_eq!(
            c("Normalizer::fit"),
            Some(Reference::Qualified { first: "Normalizer".into(), last: "fit".into() })
        );
        assert_eq!(
            c("--r-max 0.13"),
            Some(Reference::Flag { name: "--r-max".into(), value: Some("0.13".into()) })
        );
        assert_eq!(c("--smoke"), Some(Reference::Flag { name: "--smoke".into(), value: None }));
        assert_eq!(
            c("--break=compose-order"),
            Some(Reference::Flag { name: "--break".into(), value: Some("compose-order".into()) })
        );
        assert_eq!(c("sqrt(acp)"), None);
        assert_eq!(c("metrics.json"), Some(Reference::Path("metrics.json".into())));
        assert_eq!(c("chapter/common"), Some(Reference::Path("chapter/common".into())));
        assert_eq!(c("walk.rs#policy"), Some(Reference::Path("walk.rs#policy".into())));
        for not_code in [
            "geom",
            "cargo xtask measure",
            "k/n",
            "0.13",
            "std::f32::consts::PI",
            "Vec<Obs>",
            "x + 1",
            "--",
            "a",
            "loop",
            "ch4.2",
            "https://example.com/a.json",
            "--r-max 0.13 x",
            "std::mem::take()",
            "e.g.",
        ] {
            assert_eq!(c(not_code), None, "{not_code}");
        }
    }

    #[test]
    fn tails_and_repositories() {
        let tails = path_tails(["curriculum/common/envs/cartpole"]);
        for tail in
            ["curriculum/common/envs/cartpole", "common/envs/cartpole", "envs/cartpole", "cartpole"]
        {
            assert!(tails.contains(tail), "{tail}");
        }
        assert!(is_repository("someone/project"));
        for not_one in ["a/b/c", "models/unet.py", "/x", "k/"] {
            assert!(!is_repository(not_one), "{not_one}");
        }
        assert!(reads_another_project("Read the real thing"));
        assert!(!reads_another_project("Read this next"));
    }
}
