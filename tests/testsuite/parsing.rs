//! Hostile and near-miss input to the parsers: deeply nested code and templates end in a
//! finding, never a crash.

use crate::support::{Tree, CH};

const DEMO: &str = "chapter/ch-demo/demo.rs";
const PROSE: &str = "chapter/ch-demo/prose/chapter.md";
const TINY: &str = "chapter/ch-tiny/tiny.rs";

/// The gate's findings with `code`, after checking that it exited 1 (not a crash).
fn findings_of(tree: &Tree, code: &str) -> Vec<serde_json::Value> {
    let (exit, findings) = tree.findings();
    assert_eq!(exit, 1, "the gate should report, not crash: {findings:#?}");
    findings.into_iter().filter(|f| f["code"] == code).collect()
}

fn parens(n: usize) -> String {
    format!("{}1{}", "(".repeat(n), ")".repeat(n))
}

fn sum(terms: usize) -> String {
    vec!["1"; terms].join(" + ")
}

#[test]
fn seven_hundred_parentheses_in_a_shown_region_are_read_and_rendered() {
    let tree = Tree::fixture("basic");
    tree.edit(
        DEMO,
        "const GREETING: &str = \"hello\";",
        &format!(
            "const GREETING: &str = \"hello\";\n#[allow(dead_code)]\nconst DEEP: u32 = {};\n#[allow(dead_code)]\nconst SUM: u32 = {};",
            parens(700),
            sum(1500)
        ),
    );
    let render = tree.render(&[]);
    assert_eq!(render.code, 0, "700 parentheses are ordinary (if odd) Rust: {render:?}");
    let out = tree.gate(&[]);
    assert_eq!(out.code, 0, "{out:?}");
}

#[test]
fn a_const_of_twenty_thousand_terms_is_a_finding() {
    let tree = Tree::fixture("basic");
    tree.write(DEMO, tree.read(DEMO) + &format!("\nconst DEEP: u32 = {};\n", sum(20_000)));
    let line = tree.line_of(DEMO, "const DEEP");
    let found = findings_of(&tree, "code-too-deep");
    assert_eq!(found.len(), 1, "{found:#?}");
    assert_eq!(found[0]["file"], DEMO);
    assert_eq!(found[0]["line"], line, "{found:#?}");
    let message = found[0]["message"].as_str().unwrap();
    assert!(message.contains("4000") && message.contains("cargo xtask check"), "{message}");
}

#[test]
fn deep_nesting_inside_a_region_is_a_finding() {
    let tree = Tree::fixture("basic");
    tree.edit(
        DEMO,
        "const GREETING: &str = \"hello\";",
        &format!("const GREETING: &str = \"hello\";\nconst DEEP: u32 = {};", parens(5000)),
    );
    let found = findings_of(&tree, "code-too-deep");
    assert_eq!(found.len(), 1, "{found:#?}");
    assert_eq!(found[0]["line"], tree.line_of(DEMO, "const DEEP"));
}

#[test]
fn deep_nesting_in_a_measured_artifact_is_one_finding() {
    let tree = Tree::fixture("measure");
    tree.write(TINY, tree.read(TINY) + &format!("\nconst DEEP: u64 = {};\n", sum(20_000)));
    let (exit, findings) = tree.findings();
    assert_eq!(exit, 1, "{findings:#?}");
    let codes: Vec<&str> = findings.iter().map(|f| f["code"].as_str().unwrap()).collect();
    assert!(codes.contains(&"code-too-deep"), "{findings:#?}");
    assert!(!codes.contains(&"code-unreadable"), "reported once: {findings:#?}");
}

#[test]
fn deep_template_expressions_are_a_finding() {
    for deep in [
        format!("Deep {{{{ {} }}}}.", parens(2000)),
        format!("{}x{}", "{% if true %}".repeat(2000), "{% endif %}".repeat(2000)),
    ] {
        let tree = Tree::fixture("basic");
        tree.write(PROSE, tree.read(PROSE) + "\n" + &deep + "\n");
        let line = tree.read(PROSE).lines().count();
        let found = findings_of(&tree, "prose-too-deep");
        assert_eq!(found.len(), 1, "{found:#?}");
        assert_eq!(found[0]["file"], PROSE);
        assert_eq!(found[0]["line"], line, "{found:#?}");
        let render = tree.render(&[]);
        assert_eq!(render.code, 1, "render refuses it without crashing: {render:?}");
    }
    // Ordinary nesting still renders.
    let tree = Tree::fixture("basic");
    let _ = CH;
    tree.write(PROSE, tree.read(PROSE) + "\nSmall {{ (((1 + 2) * 3)) }}.\n");
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
}

#[test]
fn a_macro_in_the_prose_is_refused_before_it_can_recurse() {
    let tree = Tree::fixture("basic");
    let recursive = "{% macro m(n) %}{{ self::m(n=n) }}{% endmacro m %}";
    tree.write(PROSE, tree.read(PROSE) + "\n" + recursive + "\n\nX {{ self::m(n=1) }}\n");
    let line = tree.line_of(PROSE, "{% macro");
    let found = findings_of(&tree, "prose-template");
    assert_eq!(found.len(), 1, "{found:#?}");
    assert_eq!(found[0]["line"], line);
    assert!(found[0]["message"].as_str().unwrap().contains("macro"), "{found:#?}");
}
