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

fn is_ident(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn classify(code: &str) -> Option<Reference> {
    let code = code.trim();
    if let Some(rest) = code.strip_prefix("--") {
        let mut words = code.split_whitespace();
        let name = words.next()?;
        let value = words.next().map(str::to_string);
        let flag_ok = !rest.is_empty()
            && name[2..].bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-')
            && name.as_bytes().get(2).is_some_and(u8::is_ascii_alphanumeric);
        return (flag_ok && words.next().is_none())
            .then(|| Reference::Flag { name: name.to_string(), value });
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
        if !segments_ok || EXTERNAL.contains(&first) {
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
        index.literals = string_literals(artifact_text);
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
    }

    /// A flag whose default is a constant's name (`default_value_t = EPOCHS`, `default=
    /// EPOCHS`) has that constant's value as its default.
    fn resolve_constant_defaults(&mut self) {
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

/// Every string literal's value in Rust source `text`.
fn string_literals(text: &str) -> BTreeSet<String> {
    // `collect_literals` recurses once per nested group: on the parse stack, whose span
    // map dies with its thread.
    crate::nesting::on_parse_stack(|| {
        let mut out = BTreeSet::new();
        if let Ok(stream) = text.parse::<proc_macro2::TokenStream>() {
            collect_literals(stream, &mut out);
        }
        out
    })
}

fn collect_literals(stream: proc_macro2::TokenStream, out: &mut BTreeSet<String>) {
    for tt in stream {
        match tt {
            proc_macro2::TokenTree::Group(g) => collect_literals(g.stream(), out),
            proc_macro2::TokenTree::Literal(lit) => {
                if let Ok(s) = syn::parse_str::<syn::LitStr>(&lit.to_string()) {
                    out.insert(s.value());
                }
            }
            _ => {}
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
        Reference::Constant(name) => (!index.resolves(name, &[K::Const, K::Static, K::Import]))
            .then(|| missing(name, "constant")),
        Reference::Symbol(name) => {
            (!index.resolves(name, &[])).then(|| missing(name, "item, field or binding"))
        }
        // A path into another crate's code (`rand::Rng`) is not the chapter's to check.
        Reference::Qualified { first, last } => (index.resolves(first, &[])
            && !index.resolves(last, &[]))
        .then(|| missing(last, "item")),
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
            let value = value.as_ref()?;
            match &flag.default {
                Some(default) if numbers_equal(default, value) => None,
                Some(default) => Some(format!(
                    "quotes a default the artifact does not have: `{name}` defaults to `{default}` in `{}` (line {})",
                    index.artifact, flag.line
                )),
                None => Some(format!(
                    "quotes a default the artifact does not have: `{name}` has no default in `{}` (line {})",
                    index.artifact, flag.line
                )),
            }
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
            let candidates = [join_normal(&chapter.dir, file), join_normal(Path::new(""), file)];
            let found = candidates.into_iter().flatten().find(|p| chapter.root.join(p).exists());
            let named = index.literals.contains(file)
                || index
                    .literals
                    .iter()
                    .any(|l| Path::new(l).file_name().and_then(|n| n.to_str()) == Some(file));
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

/// Every inline code span of `prose` that names the chapter's code and does not resolve.
pub fn check(prose: &Prose, chapter: &Chapter, index: &Index) -> Vec<Unresolved> {
    let mut out = Vec::new();
    for span in &prose.code_spans {
        let Some(reference) = classify(&span.code) else { continue };
        if let Some(reason) = resolve(&reference, chapter, index) {
            out.push(Unresolved {
                line: span.line,
                column: span.column,
                code: span.code.clone(),
                reason,
            });
        }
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
}
