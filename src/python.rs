//! Reading Python code: the syntax tree from tree-sitter's Python grammar (which keeps
//! comments, strings and every token with its position), and what the rules need from it.
//!
//! Entry points: [`parse`] (the tree, for any reader of Python) and [`imports`] (every
//! module a file imports).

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
pub fn imports(source: &str) -> Vec<Import> {
    let tree = parse(source);
    let bytes = source.as_bytes();
    let mut out = Vec::new();
    let mut cursor = tree.walk();
    // A depth-first walk with the cursor: no recursion, so deep nesting cannot overflow.
    loop {
        let node = cursor.node();
        match node.kind() {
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
                if let Some(found) = dynamic_import(node, bytes) {
                    out.push(import_at(source, found.0, found.1, Vec::new()));
                }
            }
            _ => {}
        }
        if cursor.goto_first_child() {
            continue;
        }
        loop {
            if cursor.goto_next_sibling() {
                break;
            }
            if !cursor.goto_parent() {
                return out;
            }
        }
    }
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

/// `__import__("a")`, `importlib.import_module("a")` or `import_module("a")` with a plain
/// string literal as the first argument: the literal's node and its text.
fn dynamic_import<'t>(
    call: tree_sitter::Node<'t>,
    bytes: &[u8],
) -> Option<(tree_sitter::Node<'t>, String)> {
    let function = call.child_by_field_name("function")?;
    let name = function.utf8_text(bytes).ok()?;
    if !matches!(name, "__import__" | "importlib.import_module" | "import_module") {
        return None;
    }
    let arguments = call.child_by_field_name("arguments")?;
    let first = arguments.named_child(0)?;
    if first.kind() != "string" {
        return None;
    }
    let mut walk = first.walk();
    let parts: Vec<_> = first.named_children(&mut walk).collect();
    // string_start, one string_content, string_end: no interpolation, no escapes.
    let content = match parts.as_slice() {
        [start, content, end]
            if start.kind() == "string_start"
                && content.kind() == "string_content"
                && end.kind() == "string_end" =>
        {
            *content
        }
        _ => return None,
    };
    let text = content.utf8_text(bytes).ok()?;
    crate::course::is_module_name(text).then(|| (content, text.to_string()))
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
        imports(source).into_iter().map(|i| (i.module, i.line)).collect()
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
        let found = imports("from a.b import c, d as e\nfrom x import *\n");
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
        let found = imports(source);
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
    fn broken_code_still_yields_its_imports() {
        let source = "import gym\ndef broken(:\n    pass\nimport hydra\n";
        let found = modules(source);
        assert!(found.contains(&("gym".to_string(), 1)), "{found:?}");
        assert!(found.contains(&("hydra".to_string(), 4)), "{found:?}");
    }

    #[test]
    fn columns_count_characters() {
        let found = imports("é = 1; import gym\n");
        assert_eq!((found[0].line, found[0].column), (1, 15));
    }
}
