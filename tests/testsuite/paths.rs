//! Include paths must stay inside the repository.

use crate::support::{assert_one, Tree};

const PROSE: &str = "chapter/ch-demo/prose/chapter.md";

#[test]
fn parent_dirs_out_of_the_repository_are_rejected() {
    let tree = Tree::fixture("basic");
    tree.edit(PROSE, "demo.rs#loop", "../../../outside.py#loop");
    let line = tree.line_of(PROSE, "outside.py");
    assert_one(&tree, "include-path-escape", PROSE, line, &["../../../outside.py", "`..`"]);
}

#[test]
fn absolute_paths_are_rejected() {
    let tree = Tree::fixture("basic");
    let abs = tree.path("chapter/ch-demo/demo.rs");
    let directive = format!("{}#loop", abs.display());
    tree.edit(PROSE, "demo.rs#loop", &directive);
    let line = tree.line_of(PROSE, &directive);
    assert_one(&tree, "include-path-escape", PROSE, line, &["absolute"]);
}

#[cfg(unix)]
#[test]
fn symlinks_out_of_the_repository_are_rejected() {
    let outside = tempfile::tempdir().unwrap();
    std::fs::write(outside.path().join("x.py"), "# --- region: loop ---\n# --- endregion ---\n")
        .unwrap();
    let tree = Tree::fixture("basic");
    std::os::unix::fs::symlink(outside.path().join("x.py"), tree.path("chapter/ch-demo/link.py"))
        .unwrap();
    tree.edit(PROSE, "demo.rs#loop", "link.py#loop");
    let line = tree.line_of(PROSE, "link.py#loop");
    assert_one(&tree, "include-path-escape", PROSE, line, &["link.py", "symlink"]);
}

#[cfg(unix)]
#[test]
fn symlinks_inside_the_repository_are_fine() {
    let tree = Tree::fixture("basic");
    std::os::unix::fs::symlink(
        tree.path("chapter/ch-demo/demo.rs"),
        tree.path("chapter/ch-demo/alias.rs"),
    )
    .unwrap();
    tree.edit(PROSE, "demo.rs#loop", "alias.rs#loop");
    let (code, findings) = tree.findings();
    // alias.rs is a new file for the lock, so its regions are unlocked: no path finding.
    assert_eq!(code, 1);
    assert!(findings.iter().all(|f| f["code"] == "region-unlocked"), "{findings:#?}");
    assert_eq!(tree.render(&[]).code, 0);
    assert_eq!(tree.gate(&[]).code, 0);
}

#[test]
fn artifact_outside_the_repository_is_rejected() {
    let tree = Tree::fixture("basic");
    tree.edit("chapter/ch-demo/meta.yaml", "artifact: demo.rs", "artifact: ../../../demo.rs");
    assert_one(&tree, "include-path-escape", "chapter/ch-demo/meta.yaml", 6, &["demo.rs"]);
}
