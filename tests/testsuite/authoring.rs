//! What an author porting a chapter meets first: every problem of a `meta.yaml` in one
//! run, each with its fix; heading ids; template errors at the line that caused them;
//! YAML comments that are not page text.

use crate::support::{append, run, Tree, XTASK};

const PROSE: &str = "chapter/ch-demo/prose/chapter.md";
const META: &str = "chapter/ch-demo/meta.yaml";

#[test]
fn every_problem_of_a_meta_yaml_is_reported_in_one_run_with_its_fix() {
    let tree = Tree::fixture("basic");
    tree.edit(
        META,
        "  - tell from a fingerprint whether the code changed\n",
        "  - tell from a fingerprint whether the code changed\n  - Compare two runs: same seed, same bits\nsubtitel: Oops\nsumary: |\n  a block\n  of text\ndefault_sed: 1\n",
    );
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    let meta: Vec<(u64, String)> = findings
        .iter()
        .filter(|f| f["code"] == "meta-invalid")
        .map(|f| (f["line"].as_u64().unwrap(), f["message"].as_str().unwrap().to_string()))
        .collect();
    let lines: Vec<u64> = meta.iter().map(|m| m.0).collect();
    let at = |needle: &str| tree.line_of(META, needle) as u64;
    assert_eq!(
        lines,
        [at("Compare two runs"), at("subtitel"), at("sumary"), at("default_sed")],
        "{meta:#?}"
    );
    assert!(
        meta[0].1.contains(r#"quote the whole text: `- "Compare two runs: same seed, same bits"`"#),
        "{}",
        meta[0].1
    );
    assert!(meta[1].1.contains("did you mean `subtitle`?"), "{}", meta[1].1);
    assert!(meta[2].1.contains("unknown key `sumary`"), "{}", meta[2].1);
    assert!(meta[2].1.contains("under `extra:`"), "{}", meta[2].1);
    assert!(meta[3].1.contains("did you mean `default_seed`?"), "{}", meta[3].1);

    // The other commands say the same, not that the chapter does not exist.
    let root = tree.root().to_str().unwrap();
    let out = run(XTASK, &["render-chapter", "--root", root, "ch-demo"], tree.root());
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stderr.contains("did you mean `default_seed`?"), "{}", out.stderr);
    assert!(out.stderr.contains("did you mean `subtitle`?"), "{}", out.stderr);
}

#[test]
fn a_heading_id_is_the_heading_s_not_a_template_comment() {
    let tree = Tree::fixture("basic");
    append(&tree, PROSE, "## Results {#results}\n\nSee [the results](#results).");
    let (code, findings) = tree.findings();
    assert_eq!(code, 0, "{findings:#?}");
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    let page = tree.read("site/ch-demo/index.html");
    assert!(page.contains("<h2 id=\"results\">Results</h2>"), "{page}");
    assert!(!page.contains("{#results}"), "{page}");
}

#[test]
fn an_unclosed_template_comment_is_reported_where_it_opens() {
    let tree = Tree::fixture("basic");
    let line = append(&tree, PROSE, "A note {# that never closes.");
    append(&tree, PROSE, "More text.\n\nAnd more.");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    let f = findings.iter().find(|f| f["code"] == "prose-template").expect("prose-template");
    assert_eq!(f["line"].as_u64(), Some(line as u64), "{f:#?}");
    assert!(f["message"].as_str().unwrap().contains("`{#`"), "{f:#?}");
}

#[test]
fn a_prose_h1_is_a_finding_that_says_what_to_do() {
    let tree = Tree::fixture("basic");
    let text = tree.read(PROSE);
    tree.write(PROSE, format!("# 1.2: A demo chapter\n\n{text}\n# Another top\n"));
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    let h1: Vec<_> = findings.iter().filter(|f| f["code"] == "heading-h1").collect();
    assert_eq!(h1.len(), 2, "{findings:#?}");
    assert_eq!(h1[0]["line"], 1);
    assert!(h1[0]["message"].as_str().unwrap().contains("repeats the title: delete the line"));
    assert_eq!(h1[1]["line"], tree.line_of(PROSE, "# Another top") as u64);
    assert!(h1[1]["message"].as_str().unwrap().contains("`## Another top`"), "{:#?}", h1[1]);
}

#[test]
fn the_page_has_no_html_comment_and_no_built_in_heading_the_prose_has() {
    let tree = Tree::fixture("basic");
    append(
        &tree,
        PROSE,
        "<!-- a note to myself: check the loop -->\n\nText <!-- inline note --> goes on.\n\n## Read the real thing\n\nThe artifact is short; read it whole.\n\n## What's next?\n\nSee [below](#whats-next) and [the start](#setting-up).",
    );
    let (code, findings) = tree.findings();
    assert_eq!(code, 0, "{findings:#?}");
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    let page = tree.read("site/ch-demo/index.html");
    assert!(!page.contains("note to myself") && !page.contains("inline note"), "{page}");
    assert!(page.contains("Text  goes on."), "{page}");
    assert_eq!(
        page.matches(">Read the real thing</").count(),
        2,
        "a heading and its entry: {page}"
    );
    assert!(page.contains("<h2 id=\"read-the-real-thing\">Read the real thing</h2>"), "{page}");
    assert!(!page.contains("id=\"read-the-code\""), "{page}");
    assert!(page.contains("<h2 id=\"whats-next\">What's next?</h2>"), "{page}");

    // A slug of the old kind is no heading of the page.
    append(&tree, PROSE, "Or [here](#what-s-next).");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    let broken = findings.iter().find(|f| f["code"] == "link-broken").expect("link-broken");
    assert!(broken["message"].as_str().unwrap().contains("whats-next"), "{broken:#?}");
}
