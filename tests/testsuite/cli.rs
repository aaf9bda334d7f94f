//! Exit codes and usage of the two binaries.

use crate::support::{run, Tree, GATE, XTASK};

#[test]
fn bad_usage_exits_2() {
    let tree = Tree::fixture("basic");
    assert_eq!(tree.gate(&["--format", "xml"]).code, 2);
    assert_eq!(run(GATE, &["--no-such-flag"], tree.root()).code, 2);
    assert_eq!(run(XTASK, &["no-such-command"], tree.root()).code, 2);
}

#[test]
fn missing_root_exits_2_with_a_message() {
    let tree = Tree::fixture("basic");
    let missing = tree.path("does-not-exist");
    let out = run(GATE, &["--root", missing.to_str().unwrap()], tree.root());
    assert_eq!(out.code, 2, "{out:?}");
    assert!(out.stderr.contains("does-not-exist"), "{out:?}");
    assert!(out.stderr.contains("--root"), "{out:?}");
}

#[test]
fn help_exits_0_and_no_arguments_shows_help() {
    let tree = Tree::fixture("basic");
    assert_eq!(run(GATE, &["--help"], tree.root()).code, 0);
    let bare = run(XTASK, &[], tree.root());
    assert!(bare.stderr.contains("render-chapter"), "{bare:?}");
}

#[test]
fn xtask_check_is_the_same_gate() {
    let tree = Tree::fixture("basic");
    let root = tree.root().to_str().unwrap();
    let out = run(XTASK, &["check", "--root", root], tree.root());
    assert_eq!(out.code, 0, "{out:?}");
    tree.edit("chapter/ch-demo/demo.rs", "\"hello\"", "\"hellp\"");
    let out = run(XTASK, &["check", "--root", root, "--format", "json"], tree.root());
    assert_eq!(out.code, 1);
    assert!(out.stdout.contains("region-changed"), "{out:?}");
}

#[test]
fn root_defaults_to_the_workspace_above_the_cwd() {
    let tree = Tree::fixture("basic");
    tree.write("Cargo.toml", "[workspace]\nmembers = []\n");
    tree.edit("chapter/ch-demo/demo.rs", "\"hello\"", "\"hellp\"");
    let out = run(GATE, &[], &tree.path("chapter/ch-demo/prose"));
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stdout.contains("chapter/ch-demo/demo.rs:4"), "{out:?}");
}

#[test]
fn render_unknown_id_exits_2() {
    let tree = Tree::fixture("basic");
    let out = tree.render(&["ch-nope"]);
    assert_eq!(out.code, 2, "{out:?}");
    assert!(out.stderr.contains("ch-nope") && out.stderr.contains("ch-demo"), "{out:?}");
}

#[test]
fn an_empty_tree_is_clean() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(GATE, &["--root", dir.path().to_str().unwrap()], dir.path());
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stdout.contains("checked 0 chapters"), "{out:?}");
}
