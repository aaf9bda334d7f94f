//! Reading Python code: the syntax tree from tree-sitter's Python grammar (which keeps
//! comments, strings and every token with its position), and what the rules need from it.
//!
//! Entry points: [`parse`] (the tree, parsed once per file and handed to each reader of it), [`imports`] (every
//! module a file imports), [`token_hash`] (the code fingerprint of a Python source) and
//! [`symbols`] (what the prose's code references can name).

use std::collections::{BTreeMap, BTreeSet};

use crate::located::LineError;

/// One module a Python file imports.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Import {
    /// The module as written, dots joined without spaces: `a.b` for `import a.b as c` and
    /// for `from a.b import c`.
    pub module: String,
    /// For `from MODULE import x, y`: `x` and `y` (empty for `import` and for `*`).
    pub names: Vec<String>,
    /// 1-based line of the module's name.
    pub line: usize,
    /// 1-based column (in characters) of the module's name.
    pub column: usize,
}

/// The syntax tree of `source`. tree-sitter recovers from syntax errors (the broken part
/// becomes an `ERROR` node), so a tree always comes back.
pub fn parse(source: &str) -> tree_sitter::Tree {
    let mut parser = tree_sitter::Parser::new();
    parser
        .set_language(&tree_sitter_python::LANGUAGE.into())
        .expect("the bundled Python grammar matches the tree-sitter runtime");
    parser.parse(source, None).expect("a parser with a language and no cancellation returns a tree")
}

/// Every module `source` imports, in source order: `import a, b.c as d`, `from a.b import
/// (c, d)` (over any number of lines, with backslash continuations), statements after `;`
/// and inside functions, classes and conditionals, and `__import__("a")` /
/// `importlib.import_module("a")` with a literal name. Relative imports (`from . import
/// x`, `from .a import b`) and `from __future__ import ...` name no installed module and
/// are skipped; text in strings and comments is never an import.
pub fn imports(source: &str, tree: &tree_sitter::Tree) -> Vec<Import> {
    imports_within(source, tree, 0)
}

/// How deep `exec("...")` of code that itself execs is followed.
const MAX_EXEC_DEPTH: usize = 2;

fn imports_within(source: &str, tree: &tree_sitter::Tree, depth: usize) -> Vec<Import> {
    let bytes = source.as_bytes();
    let known = Constants::of(tree, bytes);
    let mut out = Vec::new();
    each_node(tree, |node| match node.kind() {
        "import_statement" => {
            let mut names = node.walk();
            for name in node.children_by_field_name("name", &mut names) {
                let dotted = match name.kind() {
                    "aliased_import" => name.child_by_field_name("name"),
                    _ => Some(name),
                };
                if let Some(dotted) = dotted {
                    out.push(import_at(source, dotted, dotted_text(dotted, bytes), Vec::new()));
                }
            }
        }
        "import_from_statement" => {
            if let Some(module) =
                node.child_by_field_name("module_name").filter(|m| m.kind() == "dotted_name")
            {
                let mut walk = node.walk();
                let names = node
                    .children_by_field_name("name", &mut walk)
                    .filter_map(|name| match name.kind() {
                        "aliased_import" => name.child_by_field_name("name"),
                        _ => Some(name),
                    })
                    .map(|dotted| dotted_text(dotted, bytes))
                    .collect();
                out.push(import_at(source, module, dotted_text(module, bytes), names));
            }
        }
        "call" => {
            if let Some(found) = dynamic_import(node, bytes, &known) {
                out.push(import_at(source, found.0, found.1, Vec::new()));
            }
            // `exec("import x")`: the code a constant string holds imports too.
            if let Some((at, code)) =
                executed(node, bytes, &known).filter(|_| depth < MAX_EXEC_DEPTH)
            {
                let inner = parse(&code);
                for import in imports_within(&code, &inner, depth + 1) {
                    out.push(import_at(source, at, import.module, import.names));
                }
            }
        }
        _ => {}
    });
    out
}

/// What a module's names are bound to when the code can tell without running it: names
/// assigned a constant string (each once, or always the same), and the local names of
/// `importlib.import_module` (`from importlib import import_module as load`).
#[derive(Debug, Default)]
struct Constants {
    strings: BTreeMap<String, Option<String>>,
    import_module: BTreeSet<String>,
}

impl Constants {
    fn of(tree: &tree_sitter::Tree, bytes: &[u8]) -> Constants {
        let mut known = Constants::default();
        known.import_module.extend(["import_module".to_string(), "__import__".to_string()]);
        // A name assigned from an earlier one (`B = A + "x"`) is known in source order; the
        // second pass unbinds a name whose source turned out to be assigned twice.
        for _ in 0..2 {
            each_node(tree, |node| match node.kind() {
                "assignment" => {
                    let (Some(left), Some(right)) =
                        (node.child_by_field_name("left"), node.child_by_field_name("right"))
                    else {
                        return;
                    };
                    let Ok(name) = left.utf8_text(bytes) else { return };
                    if left.kind() != "identifier" {
                        return;
                    }
                    let value = const_string(right, bytes, &known);
                    let entry = known.strings.entry(name.to_string()).or_insert(value.clone());
                    if *entry != value {
                        *entry = None;
                    }
                }
                "import_from_statement" => {
                    let module = node.child_by_field_name("module_name");
                    if module.and_then(|m| m.utf8_text(bytes).ok()) != Some("importlib") {
                        return;
                    }
                    let mut walk = node.walk();
                    for name in node.children_by_field_name("name", &mut walk) {
                        let (Some(n), Some(alias)) =
                            (name.child_by_field_name("name"), name.child_by_field_name("alias"))
                        else {
                            continue;
                        };
                        if n.utf8_text(bytes).ok() == Some("import_module") {
                            if let Ok(alias) = alias.utf8_text(bytes) {
                                known.import_module.insert(alias.to_string());
                            }
                        }
                    }
                }
                _ => {}
            });
        }
        known
    }
}

/// The longest string [`const_string`] computes, and how deep it looks: a module name is
/// short, and hostile code (`A + A` doubling, a thousand nested `+`) is bounded.
const MAX_CONST_LEN: usize = 1024;
const MAX_CONST_DEPTH: usize = 32;

/// The value of a string expression the code fixes without running: a plain literal,
/// adjacent literals, `+` of such, parentheses, and a name bound once to one of them.
fn const_string(node: tree_sitter::Node<'_>, bytes: &[u8], known: &Constants) -> Option<String> {
    const_string_within(node, bytes, known, 0).filter(|s| s.len() <= MAX_CONST_LEN)
}

fn const_string_within(
    node: tree_sitter::Node<'_>,
    bytes: &[u8],
    known: &Constants,
    depth: usize,
) -> Option<String> {
    if depth > MAX_CONST_DEPTH {
        return None;
    }
    let const_string = |n, b, k| const_string_within(n, b, k, depth + 1);
    match node.kind() {
        "string" => plain_string(node, bytes),
        "concatenated_string" => {
            let mut walk = node.walk();
            let parts: Option<Vec<String>> =
                node.named_children(&mut walk).map(|c| plain_string(c, bytes)).collect();
            parts.map(|p| p.concat())
        }
        "binary_operator" => {
            let op = node.child_by_field_name("operator")?.utf8_text(bytes).ok()?;
            let left = node.child_by_field_name("left")?;
            let right = node.child_by_field_name("right")?;
            (op == "+").then_some(())?;
            let (l, r) = (const_string(left, bytes, known)?, const_string(right, bytes, known)?);
            (l.len() + r.len() <= MAX_CONST_LEN).then(|| l + &r)
        }
        "parenthesized_expression" => const_string(node.named_child(0)?, bytes, known),
        "identifier" => known.strings.get(node.utf8_text(bytes).ok()?)?.clone(),
        _ => None,
    }
}

/// A string literal's text when it has no interpolation and no escapes.
fn plain_string(node: tree_sitter::Node<'_>, bytes: &[u8]) -> Option<String> {
    if node.kind() != "string" {
        return None;
    }
    let mut walk = node.walk();
    let parts: Vec<_> = node.named_children(&mut walk).collect();
    match parts.as_slice() {
        [start, end] if start.kind() == "string_start" && end.kind() == "string_end" => {
            Some(String::new())
        }
        [start, content, end]
            if start.kind() == "string_start"
                && content.kind() == "string_content"
                && end.kind() == "string_end"
                && !start.utf8_text(bytes).ok()?.to_ascii_lowercase().contains('f') =>
        {
            content.utf8_text(bytes).ok().map(str::to_string)
        }
        _ => None,
    }
}

/// `exec(CODE)` or `eval(CODE)` with a constant string: where its argument is, and the code.
fn executed<'t>(
    call: tree_sitter::Node<'t>,
    bytes: &[u8],
    known: &Constants,
) -> Option<(tree_sitter::Node<'t>, String)> {
    let function = call.child_by_field_name("function")?.utf8_text(bytes).ok()?;
    if !matches!(function, "exec" | "eval" | "builtins.exec" | "builtins.eval") {
        return None;
    }
    let first = call.child_by_field_name("arguments")?.named_child(0)?;
    Some((first, const_string(first, bytes, known)?))
}

/// One import statement's reference to a module, as the import walk follows it: where
/// the module is looked for (`level` dots: 0 is absolute, 1 the file's own package, ...),
/// the dotted module (empty for `from . import x`) and the names a `from` imports (each
/// may be a submodule).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ImportRef {
    /// Leading dots of a relative import (0: absolute).
    pub level: usize,
    /// The module's dotted name after the dots (may be empty for a relative import).
    pub module: String,
    /// For `from MODULE import x, y`: `x` and `y` (empty for `import` and for `*`).
    pub names: Vec<String>,
    /// 1-based line of the statement.
    pub line: usize,
    /// Inside a `try:` whose handlers catch `ImportError` (or anything), in its body or a
    /// handler: the program runs without it (or imports an alternative), so not finding
    /// it is no problem.
    pub optional: bool,
}

/// Every module `source` refers to by an import, relative ones included, for the import
/// walk: what [`imports`] finds, and `from . import x` / `from .a import b` with their
/// level. `__future__` is not a module.
pub fn import_refs(source: &str, tree: &tree_sitter::Tree) -> Vec<ImportRef> {
    let bytes = source.as_bytes();
    let mut out = Vec::new();
    for import in imports(source, tree) {
        if import.module == "__future__" {
            continue;
        }
        out.push(ImportRef {
            level: 0,
            module: import.module,
            names: import.names,
            line: import.line,
            optional: false,
        });
    }
    each_node(tree, |node| {
        if node.kind() != "import_from_statement" {
            return;
        }
        let Some(module) = node.child_by_field_name("module_name") else { return };
        if module.kind() != "relative_import" {
            return;
        }
        let prefix = module.utf8_text(bytes).unwrap_or_default();
        let level = prefix.chars().take_while(|c| *c == '.').count();
        let mut walk = module.walk();
        let name = module
            .named_children(&mut walk)
            .find(|c| c.kind() == "dotted_name")
            .map(|d| dotted_text(d, bytes))
            .unwrap_or_default();
        let mut walk = node.walk();
        let names = node
            .children_by_field_name("name", &mut walk)
            .filter_map(|name| match name.kind() {
                "aliased_import" => name.child_by_field_name("name"),
                _ => Some(name),
            })
            .map(|dotted| dotted_text(dotted, bytes))
            .collect();
        out.push(ImportRef {
            level,
            module: name,
            names,
            line: node.start_position().row + 1,
            optional: false,
        });
    });
    // Which imports sit in a `try:` that catches their failure.
    let mut optional_lines = std::collections::BTreeSet::new();
    each_node(tree, |node| {
        if node.kind() != "try_statement" {
            return;
        }
        let mut walk = node.walk();
        let catches = node.children(&mut walk).any(|c| {
            c.kind() == "except_clause" && {
                let text = c.utf8_text(bytes).unwrap_or_default();
                let head = text.split(':').next().unwrap_or_default();
                head.trim() == "except"
                    || ["ImportError", "ModuleNotFoundError", "Exception", "BaseException"]
                        .iter()
                        .any(|e| head.contains(e))
            }
        });
        // Its body and its handlers: the imports of each are the others' alternatives.
        if catches {
            optional_lines.insert((node.start_position().row + 1, node.end_position().row + 1));
        }
    });
    for r in &mut out {
        r.optional = optional_lines.iter().any(|(a, b)| (*a..=*b).contains(&r.line));
    }
    out.sort_by_key(|r| r.line);
    out
}

/// The directories `source` puts on `sys.path` by a plain string literal
/// (`sys.path.insert(0, "lib")`, `sys.path.append("../shared")`), as written: relative
/// ones are relative to the directory the program runs in.
pub fn path_insertions(source: &str, tree: &tree_sitter::Tree) -> Vec<String> {
    let bytes = source.as_bytes();
    let mut out = Vec::new();
    each_node(tree, |node| {
        if node.kind() != "call" {
            return;
        }
        let Some(function) = node.child_by_field_name("function") else { return };
        let name = function.utf8_text(bytes).unwrap_or_default();
        if !matches!(name, "sys.path.insert" | "sys.path.append") {
            return;
        }
        let Some(arguments) = node.child_by_field_name("arguments") else { return };
        let mut walk = arguments.walk();
        let last = arguments.named_children(&mut walk).last();
        if let Some(value) =
            last.filter(|a| a.kind() == "string").and_then(|a| string_value(a, bytes))
        {
            out.push(value);
        }
    });
    out
}

/// The modules of Python's standard library (the union of `sys.stdlib_module_names` of
/// Python 3.10 to 3.13, private ones left out): an import of one needs no file of the
/// repository and no installed package.
pub const STDLIB: &[&str] = &[
    "__future__",
    "abc",
    "aifc",
    "antigravity",
    "argparse",
    "array",
    "ast",
    "asynchat",
    "asyncio",
    "asyncore",
    "atexit",
    "audioop",
    "base64",
    "bdb",
    "binascii",
    "binhex",
    "bisect",
    "builtins",
    "bz2",
    "cProfile",
    "calendar",
    "cgi",
    "cgitb",
    "chunk",
    "cmath",
    "cmd",
    "code",
    "codecs",
    "codeop",
    "collections",
    "colorsys",
    "compileall",
    "concurrent",
    "configparser",
    "contextlib",
    "contextvars",
    "copy",
    "copyreg",
    "crypt",
    "csv",
    "ctypes",
    "curses",
    "dataclasses",
    "datetime",
    "dbm",
    "decimal",
    "difflib",
    "dis",
    "distutils",
    "doctest",
    "email",
    "encodings",
    "ensurepip",
    "enum",
    "errno",
    "faulthandler",
    "fcntl",
    "filecmp",
    "fileinput",
    "fnmatch",
    "fractions",
    "ftplib",
    "functools",
    "gc",
    "genericpath",
    "getopt",
    "getpass",
    "gettext",
    "glob",
    "graphlib",
    "grp",
    "gzip",
    "hashlib",
    "heapq",
    "hmac",
    "html",
    "http",
    "idlelib",
    "imaplib",
    "imghdr",
    "imp",
    "importlib",
    "inspect",
    "io",
    "ipaddress",
    "itertools",
    "json",
    "keyword",
    "lib2to3",
    "linecache",
    "locale",
    "logging",
    "lzma",
    "mailbox",
    "mailcap",
    "marshal",
    "math",
    "mimetypes",
    "mmap",
    "modulefinder",
    "msilib",
    "msvcrt",
    "multiprocessing",
    "netrc",
    "nis",
    "nntplib",
    "nt",
    "ntpath",
    "nturl2path",
    "numbers",
    "opcode",
    "operator",
    "optparse",
    "os",
    "ossaudiodev",
    "pathlib",
    "pdb",
    "pickle",
    "pickletools",
    "pipes",
    "pkgutil",
    "platform",
    "plistlib",
    "poplib",
    "posix",
    "posixpath",
    "pprint",
    "profile",
    "pstats",
    "pty",
    "pwd",
    "py_compile",
    "pyclbr",
    "pydoc",
    "pydoc_data",
    "pyexpat",
    "queue",
    "quopri",
    "random",
    "re",
    "readline",
    "reprlib",
    "resource",
    "rlcompleter",
    "runpy",
    "sched",
    "secrets",
    "select",
    "selectors",
    "shelve",
    "shlex",
    "shutil",
    "signal",
    "site",
    "smtpd",
    "smtplib",
    "sndhdr",
    "socket",
    "socketserver",
    "spwd",
    "sqlite3",
    "sre_compile",
    "sre_constants",
    "sre_parse",
    "ssl",
    "stat",
    "statistics",
    "string",
    "stringprep",
    "struct",
    "subprocess",
    "sunau",
    "symtable",
    "sys",
    "sysconfig",
    "syslog",
    "tabnanny",
    "tarfile",
    "telnetlib",
    "tempfile",
    "termios",
    "textwrap",
    "this",
    "threading",
    "time",
    "timeit",
    "tkinter",
    "token",
    "tokenize",
    "tomllib",
    "trace",
    "traceback",
    "tracemalloc",
    "tty",
    "turtle",
    "turtledemo",
    "types",
    "typing",
    "unicodedata",
    "unittest",
    "urllib",
    "uu",
    "uuid",
    "venv",
    "warnings",
    "wave",
    "weakref",
    "webbrowser",
    "winreg",
    "winsound",
    "wsgiref",
    "xdrlib",
    "xml",
    "xmlrpc",
    "zipapp",
    "zipfile",
    "zipimport",
    "zlib",
    "zoneinfo",
];

/// Whether `top` (a module's first component) is a module of the standard library.
pub fn is_stdlib(top: &str) -> bool {
    STDLIB.contains(&top)
}

/// Call `f` on every node of `tree`, depth first, in source order. The walk uses the
/// tree's cursor, not recursion, so deep nesting cannot overflow the stack.
fn each_node<'t>(tree: &'t tree_sitter::Tree, mut f: impl FnMut(tree_sitter::Node<'t>)) {
    let mut cursor = tree.walk();
    loop {
        f(cursor.node());
        if cursor.goto_first_child() {
            continue;
        }
        loop {
            if cursor.goto_next_sibling() {
                break;
            }
            if !cursor.goto_parent() {
                return;
            }
        }
    }
}

/// One step of [`walk_code`]: a token, or a named node opening or closing.
enum Step<'a> {
    Token(&'a str, usize),
    Open(&'static str),
    Close,
}

/// Walk the syntax tree of `text` in order, comments left out, giving each step to `f`.
/// Docstrings and f-strings are kept: `__doc__` is a value the running program can read
/// (`argparse.ArgumentParser(description=__doc__)`). A syntax error gives its 1-based
/// line.
fn walk_code(text: &str, mut f: impl FnMut(Step<'_>)) -> Result<(), LineError> {
    let tree = parse(text);
    let bytes = text.as_bytes();
    let mut cursor = tree.walk();
    loop {
        let node = cursor.node();
        if node.is_error() || node.is_missing() {
            let what = if node.is_missing() { "something is missing" } else { "a syntax error" };
            return Err(LineError::at(node.start_position().row + 1, format!("{what} here")));
        }
        let skip = node.kind() == "comment";
        if !skip {
            if node.child_count() == 0 {
                f(Step::Token(
                    node.utf8_text(bytes).unwrap_or_default(),
                    node.start_position().row + 1,
                ));
            } else if node.is_named() {
                f(Step::Open(node.kind()));
            }
            if node.child_count() > 0 && cursor.goto_first_child() {
                continue;
            }
        }
        loop {
            if cursor.goto_next_sibling() {
                break;
            }
            if !cursor.goto_parent() {
                return Ok(());
            }
            if cursor.node().is_named() {
                f(Step::Close);
            }
        }
    }
}

/// sha256 of the syntax tree of Python source `text`, with comments dropped (docstrings
/// are code: `__doc__` is a runtime value): every named node's kind with its children in brackets, every token's text.
/// Layout that does not change the tree (spacing, line breaks inside brackets, blank
/// lines) leaves it unchanged; a changed literal, operator, name or block structure
/// changes it. A syntax error gives its 1-based line.
pub fn token_hash(text: &str) -> Result<crate::tree::fingerprint::Fingerprint, LineError> {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    h.update(b"python tree v2\n");
    walk_code(text, |step| match step {
        Step::Token(t, _) => {
            h.update(t.as_bytes());
            h.update([0]);
        }
        Step::Open(kind) => {
            h.update(kind.as_bytes());
            h.update(b"(");
        }
        Step::Close => h.update(b")"),
    })?;
    let digest: [u8; 32] = h.finalize().into();
    Ok(crate::tree::fingerprint::Fingerprint::from_digest(digest))
}

/// The tokens [`token_hash`] hashes, in order, each with its 1-based line: where two
/// versions of a source first differ.
pub fn tokens(text: &str) -> Result<Vec<(String, usize)>, LineError> {
    let mut out = Vec::new();
    walk_code(text, |step| {
        if let Step::Token(t, line) = step {
            out.push((t.to_string(), line));
        }
    })?;
    Ok(out)
}

/// What a Python source defines, as the prose's code references see it: every `def`
/// (a method when inside a class), every `class`, every name assigned (a constant when
/// it is SCREAMING_CASE at the top level), every parameter, and every argparse flag
/// (`add_argument("--name", ..., default=VALUE)`) with its default's source text.
pub fn symbols(text: &str, tree: &tree_sitter::Tree) -> Vec<crate::tree::symbols::Symbol> {
    use crate::tree::symbols::{Symbol, SymbolKind};
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let symbol = |kind, name: &str, parent: Option<String>, node: tree_sitter::Node<'_>| Symbol {
        kind,
        name: name.to_string(),
        parent,
        line: node.start_position().row + 1,
        default: None,
    };
    let class_of = |node: tree_sitter::Node<'_>| {
        let mut up = node.parent();
        while let Some(p) = up {
            if p.kind() == "class_definition" {
                return p
                    .child_by_field_name("name")
                    .and_then(|n| n.utf8_text(bytes).ok())
                    .map(str::to_string);
            }
            if p.kind() == "function_definition" {
                return None;
            }
            up = p.parent();
        }
        None
    };
    each_node(tree, |node| {
        let name_of = |field: &str| {
            node.child_by_field_name(field).and_then(|n| n.utf8_text(bytes).ok().map(|t| (n, t)))
        };
        match node.kind() {
            "function_definition" => {
                if let Some((n, name)) = name_of("name") {
                    let parent = class_of(node);
                    let kind = if parent.is_some() { SymbolKind::Method } else { SymbolKind::Fn };
                    out.push(symbol(kind, name, parent, n));
                }
            }
            "class_definition" => {
                if let Some((n, name)) = name_of("name") {
                    out.push(symbol(SymbolKind::Struct, name, None, n));
                }
            }
            "assignment" | "augmented_assignment" => {
                if let Some((n, name)) = name_of("left").filter(|(n, _)| n.kind() == "identifier") {
                    let top = node
                        .parent()
                        .and_then(|p| p.parent())
                        .is_some_and(|m| m.kind() == "module");
                    let screaming = name.chars().any(|c| c.is_ascii_uppercase())
                        && !name.chars().any(|c| c.is_ascii_lowercase());
                    let kind = if top && screaming { SymbolKind::Const } else { SymbolKind::Local };
                    out.push(symbol(kind, name, None, n));
                }
            }
            "identifier" if node.parent().is_some_and(|p| p.kind() == "parameters") => {
                if let Ok(name) = node.utf8_text(bytes) {
                    out.push(symbol(SymbolKind::Local, name, None, node));
                }
            }
            "typed_parameter" | "default_parameter" | "typed_default_parameter" => {
                let name = node
                    .child_by_field_name("name")
                    .or_else(|| node.named_child(0))
                    .filter(|n| n.kind() == "identifier");
                if let Some(n) = name {
                    if let Ok(text) = n.utf8_text(bytes) {
                        out.push(symbol(SymbolKind::Local, text, None, n));
                    }
                }
            }
            "call" => {
                if let Some(flag) = argparse_flag(node, bytes) {
                    out.push(flag);
                }
            }
            _ => {}
        }
    });
    out
}

/// `….add_argument("--name", ..., default=VALUE)`: the flag, with `VALUE`'s source text
/// as its default (a string literal without its quotes).
fn argparse_flag(
    call: tree_sitter::Node<'_>,
    bytes: &[u8],
) -> Option<crate::tree::symbols::Symbol> {
    let function = call.child_by_field_name("function")?;
    if function.kind() != "attribute"
        || function.child_by_field_name("attribute")?.utf8_text(bytes).ok()? != "add_argument"
    {
        return None;
    }
    let arguments = call.child_by_field_name("arguments")?;
    let mut walk = arguments.walk();
    let mut name = None;
    let mut default = None;
    for arg in arguments.named_children(&mut walk) {
        match arg.kind() {
            "string" => {
                let text = string_value(arg, bytes)?;
                if text.starts_with("--") && name.is_none() {
                    name = Some((text, arg));
                }
            }
            "keyword_argument" => {
                let key = arg.child_by_field_name("name")?.utf8_text(bytes).ok()?;
                let value = arg.child_by_field_name("value")?;
                if key == "default" {
                    default = Some(match value.kind() {
                        "string" => string_value(value, bytes)?,
                        _ => value.utf8_text(bytes).ok()?.to_string(),
                    });
                }
            }
            _ => {}
        }
    }
    let (name, node) = name?;
    Some(crate::tree::symbols::Symbol {
        kind: crate::tree::symbols::SymbolKind::Flag,
        name,
        parent: None,
        line: node.start_position().row + 1,
        default,
    })
}

/// A plain string literal's value (no interpolation or escapes), or None.
fn string_value(node: tree_sitter::Node<'_>, bytes: &[u8]) -> Option<String> {
    let mut walk = node.walk();
    let parts: Vec<_> = node.named_children(&mut walk).collect();
    match parts.as_slice() {
        [start, content, end]
            if start.kind() == "string_start"
                && content.kind() == "string_content"
                && end.kind() == "string_end" =>
        {
            content.utf8_text(bytes).ok().map(str::to_string)
        }
        [start, end] if start.kind() == "string_start" && end.kind() == "string_end" => {
            Some(String::new())
        }
        _ => None,
    }
}

/// Every plain string literal's value in Python source `text` (file names it reads or
/// writes, for the prose's path references).
pub fn string_literals(text: &str, tree: &tree_sitter::Tree) -> std::collections::BTreeSet<String> {
    let bytes = text.as_bytes();
    let mut out = std::collections::BTreeSet::new();
    each_node(tree, |node| {
        if node.kind() == "string" {
            if let Some(v) = string_value(node, bytes) {
                out.insert(v);
            }
        }
    });
    out
}

/// Every identifier Python source `text` uses (names, attributes, keywords of calls, its
/// imports' included), and every word with a `_` of its strings' text (f-strings too: a
/// key it writes, `f"{split}_modes_covered"`): the names a reader of the code sees.
pub fn identifiers(text: &str, tree: &tree_sitter::Tree) -> std::collections::BTreeSet<String> {
    let bytes = text.as_bytes();
    let mut out = std::collections::BTreeSet::new();
    each_node(tree, |node| match node.kind() {
        "identifier" => {
            if let Ok(name) = node.utf8_text(bytes) {
                out.insert(name.to_string());
            }
        }
        "string_content" => {
            let text = node.utf8_text(bytes).unwrap_or_default();
            for word in text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')) {
                let word = word.trim_matches('_');
                if word.contains('_') {
                    out.insert(word.to_string());
                }
            }
        }
        _ => {}
    });
    out
}

/// `a.b` from a `dotted_name` node: its identifiers joined by dots, whatever spacing,
/// comments or line continuations stand between them.
fn dotted_text(node: tree_sitter::Node<'_>, bytes: &[u8]) -> String {
    let mut walk = node.walk();
    let parts: Vec<&str> = node
        .named_children(&mut walk)
        .filter(|c| c.kind() == "identifier")
        .filter_map(|c| c.utf8_text(bytes).ok())
        .collect();
    if parts.is_empty() {
        node.utf8_text(bytes).unwrap_or_default().to_string()
    } else {
        parts.join(".")
    }
}

/// `__import__(NAME)`, `importlib.import_module(NAME)` (through any alias of `importlib`
/// or of `import_module`) with a name the code fixes without running it (a literal, a
/// concatenation, a name bound to one): where the name is, and the module.
fn dynamic_import<'t>(
    call: tree_sitter::Node<'t>,
    bytes: &[u8],
    known: &Constants,
) -> Option<(tree_sitter::Node<'t>, String)> {
    let function = call.child_by_field_name("function")?;
    let name = function.utf8_text(bytes).ok()?;
    let last = name.rsplit('.').next().unwrap_or(name);
    let through_module = name.contains('.') && last == "import_module";
    if !through_module && !known.import_module.contains(name) {
        return None;
    }
    let first = call.child_by_field_name("arguments")?.named_child(0)?;
    let text = const_string(first, bytes, known)?;
    crate::tree::course::is_module_name(&text).then_some((first, text))
}

fn import_at(
    source: &str,
    node: tree_sitter::Node<'_>,
    module: String,
    names: Vec<String>,
) -> Import {
    let start = node.start_position();
    let line_start = node.start_byte() - start.column;
    let column =
        source.get(line_start..node.start_byte()).map_or(start.column, |s| s.chars().count()) + 1;
    Import { module, names, line: start.row + 1, column }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn modules(source: &str) -> Vec<(String, usize)> {
        imports(source, &parse(source)).into_iter().map(|i| (i.module, i.line)).collect()
    }

    fn m(pairs: &[(&str, usize)]) -> Vec<(String, usize)> {
        pairs.iter().map(|(s, l)| (s.to_string(), *l)).collect()
    }

    #[test]
    fn plain_aliased_and_dotted_imports() {
        assert_eq!(
            modules("import a, b\nimport c as d\nimport e.f.g as h, i\n"),
            m(&[("a", 1), ("b", 1), ("c", 2), ("e.f.g", 3), ("i", 3)])
        );
    }

    #[test]
    fn from_imports_keep_their_names() {
        let text = "from a.b import c, d as e\nfrom x import *\n";
        let found = imports(text, &parse(text));
        assert_eq!(found[0].module, "a.b");
        assert_eq!(found[0].names, ["c", "d"]);
        assert_eq!((found[0].line, found[0].column), (1, 6));
        assert_eq!(found[1].module, "x");
        assert!(found[1].names.is_empty());
    }

    #[test]
    fn statements_after_semicolons_and_inside_blocks() {
        let source = "x = 1; import gym\ndef f():\n    if True:\n        from hydra import main\nclass C:\n    import omegaconf as oc\ntry:\n    import gymnasium\nexcept ImportError:\n    pass\n";
        assert_eq!(
            modules(source),
            m(&[("gym", 1), ("hydra", 4), ("omegaconf", 6), ("gymnasium", 8)])
        );
    }

    #[test]
    fn parenthesised_and_continued_imports() {
        let source = "from transformers import (\n    AutoModel,\n    # a comment\n    AutoTokenizer,\n)\nimport os, \\\n    gym\nfrom a \\\n    . b import c\n";
        let found = imports(source, &parse(source));
        assert_eq!(found[0].module, "transformers");
        assert_eq!(found[0].names, ["AutoModel", "AutoTokenizer"]);
        assert_eq!((found[1].module.as_str(), found[1].line), ("os", 6));
        assert_eq!((found[2].module.as_str(), found[2].line), ("gym", 7));
        assert_eq!(found[3].module, "a.b");
    }

    #[test]
    fn strings_comments_relative_and_future_imports_are_not_imports() {
        let source = "# import gym\ns = \"import hydra\"\nt = '''\nfrom omegaconf import x\n'''\ndef f():\n    \"\"\"import gymnasium\"\"\"\nfrom . import sibling\nfrom .pkg import mod\nfrom __future__ import annotations\nprint('from gym import Env')\n";
        assert_eq!(modules(source), m(&[]));
    }

    #[test]
    fn dynamic_imports_with_literal_names() {
        let source = "import importlib\nm = importlib.import_module(\"gym\")\nn = __import__('hydra')\no = __import__(name)\np = __import__(f\"{x}\")\n";
        assert_eq!(modules(source), m(&[("importlib", 1), ("gym", 2), ("hydra", 3)]));
    }

    #[test]
    fn dynamic_imports_with_names_the_code_fixes() {
        let source = "import importlib as il\nfrom importlib import import_module as load\nA = \"tor\"\nB = A + \"ch\"\nil.import_module(B)\nload(\"gym\" \"nasium\")\n__import__((\"hy\" + \"dra\"))\nexec(\"import omegaconf\")\nC = input()\n__import__(C)\n";
        let found = modules(source);
        for (module, line) in [("torch", 5), ("gymnasium", 6), ("hydra", 7), ("omegaconf", 8)] {
            assert!(found.contains(&(module.to_string(), line)), "{module}: {found:?}");
        }
        assert_eq!(found.len(), 6, "{found:?}"); // importlib twice, and the four
                                                 // Hostile shapes stay bounded: a name doubled sixty times, a thousand nested `+`.
        let mut doubling = "A0 = \"x\"\n".to_string();
        for i in 1..60 {
            doubling.push_str(&format!("A{i} = A{} + A{}\n", i - 1, i - 1));
        }
        doubling.push_str("__import__(A59)\n");
        assert_eq!(modules(&doubling), m(&[]));
        let nested = format!("__import__({}\"x\"{})\n", "(\"a\" + ".repeat(1000), ")".repeat(1000));
        assert_eq!(modules(&nested), m(&[]));
    }

    #[test]
    fn broken_code_still_yields_its_imports() {
        let source = "import gym\ndef broken(:\n    pass\nimport hydra\n";
        let found = modules(source);
        assert!(found.contains(&("gym".to_string(), 1)), "{found:?}");
        assert!(found.contains(&("hydra".to_string(), 4)), "{found:?}");
    }

    #[test]
    fn token_hash_ignores_comments_docstrings_and_layout_but_not_code() {
        let base =
            "\"\"\"Doc.\"\"\"\nX = 1\n\ndef f(a, b):\n    \"\"\"Add.\"\"\"\n    return a + b\n";
        let h = |s: &str| token_hash(s).unwrap();
        let same = [
            "\"\"\"Another doc.\"\"\"\nX = 1  # one\n\n\n\ndef f(a,\n      b):\n    \"\"\"Add.\"\"\"\n    # add them\n    return a+b\n",
            "X = 1\ndef f(a, b):\n    return (a + b)\n",
        ];
        assert_eq!(
            h(same[0].replace("Another doc.", "Doc.").as_str()),
            h(base),
            "comments and spacing"
        );
        assert_ne!(h(same[0]), h(base), "a docstring is `__doc__`, a runtime value");
        let f = |doc: &str| h(&format!("def f():\n    f\"{doc}\"\n    return 1\n"));
        assert_ne!(f("one {x}"), f("two {x}"), "an f-string statement is code");
        assert_ne!(h(same[1]), h(base), "added brackets are code");
        for changed in [
            base.replace("X = 1", "X = 2"),
            base.replace("a + b", "a - b"),
            base.replace("def f", "def g"),
        ] {
            assert_ne!(h(&changed), h(base), "{changed}");
        }
        let moved = "for i in range(3):\n    x = i\n    y = x\n";
        let out_of_loop = "for i in range(3):\n    x = i\ny = x\n";
        assert_ne!(h(moved), h(out_of_loop), "indentation is block structure");
        let err = token_hash("def f(:\n    pass\n").unwrap_err();
        assert_eq!(err.line, 1, "{err:?}");
    }

    #[test]
    fn symbols_name_defs_classes_constants_and_argparse_flags() {
        let source = "ROLLS = 10\nrate = 0.5\nclass Coin:\n    def flip(self, n):\n        heads = 0\n        return heads\n\ndef main(seed: int = 0):\n    p.add_argument(\"--flips\", type=int, default=400)\n    p.add_argument(\"--out\", default=\"out\")\n    p.add_argument(\"-v\", \"--verbose\", action=\"store_true\")\n";
        let found: Vec<(String, crate::tree::symbols::SymbolKind, Option<String>)> =
            symbols(source, &parse(source))
                .into_iter()
                .map(|s| (s.name, s.kind, s.default))
                .collect();
        use crate::tree::symbols::SymbolKind as K;
        for want in [
            ("ROLLS".to_string(), K::Const, None),
            ("rate".to_string(), K::Local, None),
            ("Coin".to_string(), K::Struct, None),
            ("flip".to_string(), K::Method, None),
            ("heads".to_string(), K::Local, None),
            ("main".to_string(), K::Fn, None),
            ("seed".to_string(), K::Local, None),
            ("--flips".to_string(), K::Flag, Some("400".to_string())),
            ("--out".to_string(), K::Flag, Some("out".to_string())),
            ("--verbose".to_string(), K::Flag, None),
        ] {
            assert!(found.contains(&want), "{want:?} in {found:?}");
        }
        assert!(string_literals(source, &parse(source)).contains("out"));
    }

    #[test]
    fn import_refs_keep_relative_imports_and_optional_ones() {
        let source = "from __future__ import annotations\nimport json\nfrom . import helper\nfrom ..pkg.mod import f, g\ntry:\n    import tomli\nexcept ImportError:\n    import tomllib as tomli\n";
        let refs = import_refs(source, &parse(source));
        let got: Vec<(usize, &str, Vec<&str>, usize, bool)> = refs
            .iter()
            .map(|r| {
                (
                    r.level,
                    r.module.as_str(),
                    r.names.iter().map(String::as_str).collect(),
                    r.line,
                    r.optional,
                )
            })
            .collect();
        assert_eq!(
            got,
            vec![
                (0, "json", vec![], 2, false),
                (1, "", vec!["helper"], 3, false),
                (2, "pkg.mod", vec!["f", "g"], 4, false),
                (0, "tomli", vec![], 6, true),
                (0, "tomllib", vec![], 8, true),
            ]
        );
        assert!(is_stdlib("json") && is_stdlib("__future__") && !is_stdlib("numpy"));
    }

    #[test]
    fn columns_count_characters() {
        let text = "é = 1; import gym\n";
        let found = imports(text, &parse(text));
        assert_eq!((found[0].line, found[0].column), (1, 15));
    }
}
