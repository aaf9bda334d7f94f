//! Measuring soundly whatever meta.yaml says and whatever language the run is in: records
//! make a chapter measured, git checks use the enclosing repository, a record agrees with
//! its own name, and a Python run is observed (what it opened and imported is its
//! fingerprint) and followed (its local imports, wherever they lie in the repository).

use crate::support::*;

const COIN: &str = "chapter/py-coin";

/// Make the tree's directory `at` (relative to the tree, "" for its root) a git repository
/// with one commit of everything in the tree.
fn commit_all_at(tree: &Tree, at: &str) {
    let dir = tree.path(at);
    for args in [&["init", "-q"][..], &["add", "-A"], &["commit", "-q", "-m", "a course"]] {
        let out = std::process::Command::new("git")
            .args(["-c", "user.name=chapterkit", "-c", "user.email=dev@chapterkit.invalid"])
            .args(args)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(out.status.success(), "git {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
}

fn with_code<'a>(findings: &'a [serde_json::Value], code: &str) -> Vec<&'a serde_json::Value> {
    findings.iter().filter(|f| f["code"] == code).collect()
}

#[test]
fn records_make_a_chapter_measured_whatever_its_meta_yaml_says() {
    let tree = Tree::fixture("course");
    let meta = format!("{COIN}/meta.yaml");
    let text = tree.read(&meta);
    let without: String = text
        .lines()
        .filter(|l| !l.starts_with("measure:") && !l.starts_with("  "))
        .fold(String::new(), |mut out, l| {
            out.push_str(l);
            out.push('\n');
            out
        });
    assert!(!without.contains("command"), "{without}");
    tree.write(&meta, without);
    // A number typed by hand is still a measured chapter's finding.
    let prose = format!("{COIN}/prose/chapter.md");
    append(&tree, &prose, "Seed 0 came up heads 109/400 times.");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    let undeclared = with_code(&findings, "measure-undeclared");
    assert_eq!(undeclared.len(), 1, "{findings:#?}");
    assert_eq!(undeclared[0]["file"], meta.as_str());
    let message = undeclared[0]["message"].as_str().unwrap();
    assert!(message.contains("measured/seed0.json") && message.contains("`measure:`"), "{message}");
    assert!(!with_code(&findings, "hand-typed-number").is_empty(), "{findings:#?}");

    // The ledger row alone makes it measured too.
    std::fs::remove_dir_all(tree.path(&format!("{COIN}/measured"))).unwrap();
    let (_, findings) = tree.findings();
    let undeclared = with_code(&findings, "measure-undeclared");
    assert_eq!(undeclared.len(), 1, "{findings:#?}");
    assert!(undeclared[0]["message"].as_str().unwrap().contains("row(s) of the wall-clock ledger"));
}

#[test]
fn a_course_in_a_subdirectory_of_a_repository_is_checked_against_its_history() {
    let tree = Tree::empty();
    copy_tree(&fixture_dir("course"), &tree.path("courses/coin"));
    tree.write("README.md", "a monorepo\n");
    commit_all_at(&tree, "");
    let root = tree.path("courses/coin");
    let out = run(GATE, &["--root", root.to_str().unwrap(), "--format", "json"], &root);
    let value: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let findings = value["findings"].as_array().unwrap();
    // The fixture's records were measured outside any repository: dirty, commit unknown.
    let seed0 = format!("{COIN}/measured/seed0.json");
    let about = |what: &str| {
        findings.iter().any(|f| {
            f["code"] == "record-invalid"
                && f["file"] == seed0.as_str()
                && f["message"].as_str().unwrap().contains(what)
        })
    };
    assert!(about("dirty: true"), "{findings:#?}");
    assert!(about("not in this repository's history"), "{findings:#?}");
}

#[test]
fn a_record_copied_under_another_seed_is_record_invalid() {
    let tree = Tree::fixture("course");
    let text = tree.read(&format!("{COIN}/measured/seed0.json"));
    let copy = text.replacen("\"seed\": 0,\n  \"metrics\"", "\"seed\": 9,\n  \"metrics\"", 1);
    assert_ne!(copy, text);
    let rel = format!("{COIN}/measured/seed9.json");
    tree.write(&rel, &copy);
    let line = tree.line_of(&rel, "\"seed\": 9");
    assert_one(&tree, "record-invalid", &rel, line, &["named for seed 9", "says it ran seed 0"]);
}
