//! The tool's layers import only downward, and no module imports itself round a circle:
//! read from the `crate::` paths of every file under `src/` (the binaries aside), as cargo
//! would see them if each layer were a crate.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The layers, bottom first, in the order the data flows. Modules of one layer do not
/// import each other (`checks` and `page` stand side by side); a module imports only from
/// the layers below its own. A new top-level module must be placed here.
const LAYERS: &[&[&str]] = &[
    &["atomic", "cores", "diagnostics", "located", "nesting", "paths"],
    &["tree"],
    &["measurement"],
    &["prose"],
    &["model"],
    &["checks", "page"],
    &["cli"],
];

/// Module path (`checks::rules`) → the module paths it names.
type Graph = BTreeMap<String, BTreeSet<String>>;

/// The text of `source` without its comment lines and trailing `//` comments (so a doc
/// link to a module above is not an import).
fn code_of(source: &str) -> String {
    let mut out = String::new();
    for line in source.lines() {
        let code = match line.find("//") {
            // A `//` inside a string (a URL) is kept: only one after the code's last quote.
            Some(at) if line[..at].matches('"').count() % 2 == 0 => &line[..at],
            _ => line,
        };
        out.push_str(code);
        out.push('\n');
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Every path `crate::a::b` in `code`, with the members of a `use crate::a::{b, c::d}`
/// group as paths of their own.
fn crate_paths(code: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(at) = rest.find("crate::") {
        let preceded = rest[..at].chars().next_back().is_some_and(is_ident);
        rest = &rest[at + "crate::".len()..];
        if preceded {
            continue;
        }
        let mut path = Vec::new();
        let mut tail = rest;
        loop {
            let len = tail.find(|c: char| !is_ident(c)).unwrap_or(tail.len());
            if len == 0 {
                break;
            }
            path.push(tail[..len].to_string());
            tail = &tail[len..];
            match tail.strip_prefix("::") {
                Some(next) => tail = next,
                None => break,
            }
        }
        if let Some(group) = tail.strip_prefix('{') {
            let inner = &group[..group.find('}').unwrap_or(group.len())];
            for member in inner.split(',') {
                let first: String = member.trim().chars().take_while(|c| is_ident(*c)).collect();
                if !first.is_empty() && first != "self" {
                    let mut p = path.clone();
                    p.push(first);
                    out.push(p);
                }
            }
        }
        out.push(path);
    }
    out
}

/// The module graph of the library under `src`.
fn graph(src: &Path) -> Graph {
    let mut sources = BTreeMap::new();
    for entry in walkdir(src) {
        let rel = entry.strip_prefix(src).unwrap();
        if rel.starts_with("bin") || rel == Path::new("lib.rs") {
            continue;
        }
        let name = rel.with_extension("").to_string_lossy().replace(['/', '\\'], "::");
        sources.insert(name, std::fs::read_to_string(&entry).unwrap());
    }
    let modules: BTreeSet<String> = sources.keys().cloned().collect();
    let mut graph = Graph::new();
    for (name, source) in &sources {
        let mut named = BTreeSet::new();
        for path in crate_paths(&code_of(source)) {
            // The longest prefix that is a module: `tree::chapter::Chapter` → `tree::chapter`.
            let module =
                (1..=path.len()).rev().map(|n| path[..n].join("::")).find(|m| modules.contains(m));
            if let Some(module) = module.filter(|m| m != name) {
                named.insert(module);
            }
        }
        graph.insert(name.clone(), named);
    }
    graph
}

fn walkdir(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            out.extend(walkdir(&path));
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
    out
}

fn layer_of(module: &str) -> Option<usize> {
    let top = module.split("::").next().unwrap_or(module);
    LAYERS.iter().position(|layer| layer.contains(&top))
}

/// Every import that runs sideways or up, as `from → to`.
fn wrong_way(graph: &Graph) -> Vec<String> {
    let mut out = Vec::new();
    for (from, named) in graph {
        for to in named {
            let (top_from, top_to) = (from.split("::").next(), to.split("::").next());
            if top_from == top_to {
                continue;
            }
            if layer_of(to) >= layer_of(from) {
                out.push(format!("{from} → {to}"));
            }
        }
    }
    out
}

/// A circle of imports, if the graph has one.
fn circle(graph: &Graph) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &Graph,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|n| n == node) {
            let mut found = path[at..].to_vec();
            found.push(node.to_string());
            return Some(found);
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(found) = visit(next, graph, path, done) {
                return Some(found);
            }
        }
        path.pop();
        done.insert(node.to_string());
        None
    }
    let mut done = BTreeSet::new();
    graph.keys().find_map(|start| visit(start, graph, &mut Vec::new(), &mut done))
}

#[test]
fn every_module_has_a_layer_and_imports_only_downward_without_circles() {
    let graph = graph(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"));
    assert!(graph.len() > 40, "the library's modules were not found: {:?}", graph.keys());
    let unplaced: Vec<&String> = graph.keys().filter(|m| layer_of(m).is_none()).collect();
    assert!(unplaced.is_empty(), "modules in no layer of LAYERS: {unplaced:?}");
    let wrong = wrong_way(&graph);
    assert!(wrong.is_empty(), "imports that run sideways or up a layer:\n{}", wrong.join("\n"));
    assert_eq!(circle(&graph), None, "modules that import each other round a circle");
}

#[test]
fn the_check_sees_upward_imports_and_circles() {
    let source = "use crate::tree::chapter::{Chapter, finding::X};\n// crate::cli::Error\nfn f() { crate::checks::rules::check(); let s = \"http://x\"; }\n";
    let paths: Vec<String> = crate_paths(&code_of(source)).iter().map(|p| p.join("::")).collect();
    assert_eq!(
        paths,
        [
            "tree::chapter::Chapter",
            "tree::chapter::finding",
            "tree::chapter",
            "checks::rules::check"
        ]
    );
    let mut graph = Graph::new();
    let edge = |graph: &mut Graph, a: &str, b: &str| {
        graph.entry(a.to_string()).or_default().insert(b.to_string());
    };
    edge(&mut graph, "tree::region", "tree::symbols");
    edge(&mut graph, "tree::symbols", "diagnostics");
    edge(&mut graph, "page::site", "model::snapshot");
    assert!(wrong_way(&graph).is_empty());
    assert_eq!(circle(&graph), None);
    edge(&mut graph, "tree::symbols", "tree::region");
    edge(&mut graph, "model::snapshot", "page::data");
    edge(&mut graph, "page::site", "checks::rules");
    assert_eq!(wrong_way(&graph), ["model::snapshot → page::data", "page::site → checks::rules"]);
    assert_eq!(
        circle(&graph),
        Some(vec!["tree::region".into(), "tree::symbols".into(), "tree::region".into()])
    );
}
