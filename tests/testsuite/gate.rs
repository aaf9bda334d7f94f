//! The drift gate: one test per failure mode, plus the clean and round-trip cases.

use crate::support::{assert_one, Tree, CH};

const DEMO: &str = "chapter/ch-demo/demo.rs";
const PROSE: &str = "chapter/ch-demo/prose/chapter.md";
const META: &str = "chapter/ch-demo/meta.yaml";
const LOCK: &str = "chapter/ch-demo/chapter.lock";

#[test]
fn clean_fixture_passes() {
    let tree = Tree::fixture("basic");
    let out = tree.gate(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stdout.contains("checked 1 chapter: no drift"), "{out:?}");
    let (code, findings) = tree.findings();
    assert_eq!((code, findings.len()), (0, 0));
}

#[test]
fn region_nested() {
    let tree = Tree::fixture("basic");
    tree.edit(DEMO, "const GREETING", "// --- region: inner ---\nconst GREETING");
    let line = tree.line_of(DEMO, "region: inner");
    assert_one(&tree, "region-nested", DEMO, line, &["inner", "setup"]);
}

#[test]
fn region_duplicate() {
    let tree = Tree::fixture("basic");
    tree.edit(DEMO, "// --- region: unshown ---", "// --- region: setup ---");
    assert_one(&tree, "region-duplicate", DEMO, 33, &["setup", "line 4"]);
}

#[test]
fn region_unclosed() {
    let tree = Tree::fixture("basic");
    let text = tree.read(DEMO);
    let cut = text.rfind("// --- endregion ---").unwrap();
    tree.write(DEMO, &text[..cut]);
    assert_one(&tree, "region-unclosed", DEMO, 33, &["unshown"]);
}

#[test]
fn region_stray_end() {
    let tree = Tree::fixture("basic");
    tree.edit(DEMO, "fn main() {\n", "// --- endregion ---\nfn main() {\n");
    assert_one(&tree, "region-stray-end", DEMO, 22, &["endregion"]);
}

#[test]
fn region_bad_name() {
    let tree = Tree::fixture("basic");
    tree.edit(DEMO, "region: unshown", "region: not shown");
    assert_one(&tree, "region-bad-name", DEMO, 33, &["not shown"]);
}

#[test]
fn file_not_utf8() {
    let tree = Tree::fixture("basic");
    let mut bytes = tree.read(DEMO).into_bytes();
    let at = tree.read(DEMO).find("hello").unwrap();
    bytes[at] = 0xff;
    tree.write(DEMO, bytes);
    assert_one(&tree, "file-not-utf8", DEMO, 12, &["UTF-8"]);
}

#[test]
fn region_not_syntax() {
    let tree = Tree::fixture("basic");
    // Move the end marker into the middle of `tricky`, cutting the function in half.
    tree.edit(DEMO, "    \"</script>", "// --- endregion ---\n    \"</script>");
    tree.edit(DEMO, "}\n// --- endregion ---\n\nfn main", "}\n\nfn main");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1);
    let f = findings.iter().find(|f| f["code"] == "region-not-syntax").expect("region-not-syntax");
    assert_eq!(f["file"], DEMO);
    let line = f["line"].as_u64().unwrap() as usize;
    assert!((16..=18).contains(&line), "line {line} should be inside the region");
    assert!(f["message"].as_str().unwrap().contains("`html`"), "{f}");
}

#[test]
fn meta_invalid_names_line_and_column() {
    let tree = Tree::fixture("basic");
    tree.edit(META, "title: A demo chapter", "title: [unclosed");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1);
    let f = &findings[0];
    assert_eq!((f["code"].as_str(), f["file"].as_str()), (Some("meta-invalid"), Some(META)));
    assert!(f["line"].as_u64().unwrap() >= 2, "{f}");
    assert!(f["column"].as_u64().is_some(), "{f}");
    let human = tree.gate(&[]);
    let loc = format!("{META}:{}:{}:", f["line"], f["column"]);
    assert!(human.stdout.contains(&loc), "human output should name {loc}: {}", human.stdout);
}

#[test]
fn meta_missing_key() {
    let tree = Tree::fixture("basic");
    tree.edit(META, "artifact: demo.rs\n", "");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1);
    assert_eq!(findings[0]["code"], "meta-invalid");
    assert!(findings[0]["message"].as_str().unwrap().contains("artifact"), "{findings:#?}");
}

#[test]
fn prose_missing() {
    let tree = Tree::fixture("basic");
    std::fs::remove_file(tree.path(PROSE)).unwrap();
    assert_one(&tree, "prose-missing", PROSE, 1, &["ch-demo", "prose/chapter.md"]);
}

#[test]
fn prose_template_error_points_at_the_prose_line() {
    let tree = Tree::fixture("basic");
    tree.edit(PROSE, "{{ meta.default_seed }}", "{{ meta.default_seed | }}");
    assert_one(&tree, "prose-template", PROSE, 4, &[]);
}

#[test]
fn include_unknown_file() {
    let tree = Tree::fixture("basic");
    tree.edit(PROSE, "demo.rs#loop", "missing.rs#loop");
    let line = tree.line_of(PROSE, "missing.rs#loop");
    assert_one(&tree, "include-unknown-file", PROSE, line, &["missing.rs"]);
}

#[test]
fn include_unknown_region() {
    let tree = Tree::fixture("basic");
    tree.edit(PROSE, "demo.rs#loop", "demo.rs#lop");
    let line = tree.line_of(PROSE, "demo.rs#lop");
    assert_one(&tree, "include-unknown-region", PROSE, line, &["lop", "demo.rs", "loop"]);
}

#[test]
fn lock_missing() {
    let tree = Tree::fixture("basic");
    std::fs::remove_file(tree.path(LOCK)).unwrap();
    let message = assert_one(&tree, "lock-missing", LOCK, 1, &["ch-demo"]);
    assert!(message.contains("cargo xtask render-chapter ch-demo"), "{message}");
}

#[test]
fn lock_invalid() {
    let tree = Tree::fixture("basic");
    tree.edit(LOCK, "    loop: 1b3f", "    loop: zz3f");
    assert_one(&tree, "lock-invalid", LOCK, 10, &["loop"]);
}

#[test]
fn region_changed_prints_both_fingerprints_and_rerender_fixes_it() {
    let tree = Tree::fixture("basic");
    tree.edit(DEMO, "\"hello\"", "\"hellp\"");
    let message = assert_one(
        &tree,
        "region-changed",
        DEMO,
        4,
        &["setup", "sha256:646559fc62…", "cargo xtask render-chapter ch-demo"],
    );
    // The new short fingerprint is printed too: two `sha256:` forms in one message.
    assert_eq!(message.matches("sha256:").count(), 2, "{message}");
    let (_, findings) = tree.findings();
    assert_eq!(findings.len(), 1, "only the edited region drifts: {findings:#?}");

    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    assert_eq!(tree.gate(&[]).code, 0);
}

#[test]
fn region_unlocked() {
    let tree = Tree::fixture("basic");
    tree.write(
        DEMO,
        tree.read(DEMO) + "\n// --- region: extra ---\nfn extra() {}\n// --- endregion ---\n",
    );
    let line = tree.line_of(DEMO, "region: extra");
    assert_one(&tree, "region-unlocked", DEMO, line, &["extra", "not in chapter.lock"]);
}

#[test]
fn region_lost_points_at_the_lock_entry() {
    let tree = Tree::fixture("basic");
    tree.edit(DEMO, "// --- region: unshown ---\n", "");
    let text = tree.read(DEMO);
    let cut = text.rfind("// --- endregion ---").unwrap();
    tree.write(DEMO, &text[..cut]);
    let line = tree.line_of(LOCK, "unshown:");
    assert_one(&tree, "region-lost", LOCK, line, &["unshown", "demo.rs"]);
}

#[test]
fn comment_outside_every_region_leaves_the_gate_green() {
    let tree = Tree::fixture("basic");
    tree.edit(DEMO, "fn main() {\n", "// A comment between regions.\nfn main() {\n");
    tree.edit(DEMO, "//! Run: cargo run", "//! Usage: cargo run");
    let out = tree.gate(&[]);
    assert_eq!(out.code, 0, "{out:?}");
}

#[test]
fn github_format_emits_annotations() {
    let tree = Tree::fixture("basic");
    tree.edit(DEMO, "\"hello\"", "\"hellp\"");
    let out = tree.gate(&["--format", "github"]);
    assert_eq!(out.code, 1);
    let line = out.stdout.lines().next().unwrap();
    assert!(
        line.starts_with(&format!("::error file={DEMO},line=4,title=region-changed::")),
        "{line}"
    );
}

#[test]
fn several_chapters_are_checked_in_order() {
    let tree = Tree::fixture("basic");
    // A second chapter that is a copy of the first under another id, without a lock.
    tree.add_copy_of_demo("ch-other");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1);
    let codes: Vec<_> = findings.iter().map(|f| f["code"].as_str().unwrap()).collect();
    // The copy includes `../common/helper.py` too, so it resolves; only the lock is missing.
    assert_eq!(codes, vec!["lock-missing"], "{findings:#?}");
    assert_eq!(findings[0]["file"], "chapter/ch-other/chapter.lock");
}

#[test]
fn duplicate_chapter_ids_are_meta_errors() {
    let tree = Tree::fixture("basic");
    for file in ["meta.yaml", "demo.rs", "prose/chapter.md"] {
        tree.write(&format!("chapter/ch-twin/{file}"), tree.read(&format!("{CH}/{file}")));
    }
    let (code, findings) = tree.findings();
    assert_eq!(code, 1);
    let f = findings.iter().find(|f| f["code"] == "meta-invalid").expect("meta-invalid");
    assert_eq!(f["file"], "chapter/ch-twin/meta.yaml");
    assert!(f["message"].as_str().unwrap().contains("already used"), "{f}");
}
