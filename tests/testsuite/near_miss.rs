//! Input that almost means something: region markers and include directives written
//! nearly right are findings that name the exact text to write, and a region must be real
//! code of its file, not the inside of a comment or a string.

use crate::support::Tree;

const DEMO: &str = "chapter/ch-demo/demo.rs";
const PROSE: &str = "chapter/ch-demo/prose/chapter.md";

/// The gate's findings with `code`, after checking that it exited 1.
fn findings_of(tree: &Tree, code: &str) -> Vec<serde_json::Value> {
    let (exit, findings) = tree.findings();
    assert_eq!(exit, 1, "the gate should report: {findings:#?}");
    findings.into_iter().filter(|f| f["code"] == code).collect()
}

const HELPER: &str = "chapter/common/helper.py";

/// Append `lines` to `file` of a fresh basic tree (in the file's own line ending).
fn with_appended(file: &str, lines: &str) -> Tree {
    let tree = Tree::fixture("basic");
    let text = tree.read(file);
    let lines = if text.contains("\r\n") { lines.replace('\n', "\r\n") } else { lines.to_string() };
    tree.write(file, text + &lines);
    tree
}

/// Exactly one finding of `code`, at `file:line`, whose message quotes `quote`.
fn assert_one_finding(tree: &Tree, code: &str, file: &str, line: usize, quote: &str) {
    let found = findings_of(tree, code);
    assert_eq!(found.len(), 1, "one `{code}` expected: {found:#?}");
    assert_eq!(
        (found[0]["file"].as_str(), found[0]["line"].as_u64()),
        (Some(file), Some(line as u64))
    );
    let message = found[0]["message"].as_str().unwrap();
    assert!(message.contains(quote), "the message should quote {quote}: {message}");
    assert!(message.contains("cargo xtask check"), "{message}");
}

#[test]
fn near_miss_region_markers_name_the_marker_to_write() {
    let cases = [
        (DEMO, "// #region extra", "`// --- region: extra ---`"),
        (DEMO, "// #endregion", "`// --- endregion ---`"),
        (DEMO, "// --- region extra ---", "`// --- region: extra ---`"),
        (DEMO, "// --- endregion", "`// --- endregion ---`"),
        (DEMO, "// --- Region: extra ---", "`// --- region: extra ---`"),
        (DEMO, "// --- ENDREGION ---", "`// --- endregion ---`"),
        (DEMO, "// region: extra", "`// --- region: extra ---`"),
        (DEMO, "// --- region: extra", "`// --- region: extra ---`"),
        (HELPER, "# region: extra", "`# --- region: extra ---`"),
        (HELPER, "#region extra", "`# --- region: extra ---`"),
        (HELPER, "#endregion", "`# --- endregion ---`"),
        (HELPER, "  #  --- region:extra", "`# --- region: extra ---`"),
    ];
    for (file, marker, write) in cases {
        let tree = with_appended(file, &format!("\n{marker}\n"));
        let line = tree.read(file).lines().count();
        assert_one_finding(&tree, "region-near-miss", file, line, write);
    }
}

#[test]
fn comments_that_only_mention_regions_are_not_markers() {
    let tree = with_appended(
        DEMO,
        "\n// Regions: see the loop above.\n// region: where the block sits\n// --- a rule ---\n// the #region of interest\n",
    );
    let out = tree.gate(&[]);
    assert_eq!(out.code, 0, "{out:?}");
}

#[test]
fn a_region_inside_a_comment_or_a_string_is_not_code() {
    let ghost = "// --- region: ghost ---\nfn ghost() {}\n// --- endregion ---\n";
    let cases = [
        (DEMO, format!("\n/*\n{ghost}*/\n"), "comment"),
        (DEMO, format!("\n/* outer /* nested */\n{ghost}*/\n"), "comment"),
        (DEMO, format!("\nconst S: &str = \"\n{ghost}\";\n"), "string"),
        (DEMO, format!("\nconst S: &str = r#\"\"\n{ghost}\"#;\n"), "string"),
        (DEMO, "\n// --- region: ghost ---\n/*\nfn ghost() {}\n*/\n// --- endregion ---\n".to_string(), "no code"),
        (
            HELPER,
            "\n\"\"\"Docs.\n# --- region: ghost ---\ndef ghost(): pass\n# --- endregion ---\n\"\"\"\n".to_string(),
            "string",
        ),
        (HELPER, "\nx = '''\n# --- region: ghost ---\n# --- endregion ---\n'''\n".to_string(), "string"),
    ];
    for (file, text, what) in cases {
        let tree = with_appended(file, &text);
        let line = tree.line_of(file, "region: ghost");
        assert_one_finding(&tree, "region-not-code", file, line, what);
    }
}

#[test]
fn lifetimes_chars_and_strings_before_a_region_are_code() {
    let tree = with_appended(
        DEMO,
        "\n#[allow(dead_code)]\nfn quote<'a>(_s: &'a str) -> (char, &'static str, &'a str) {\n    ('\"', r#\"/* \"# , \"\\\" /*\")\n}\n// --- region: extra ---\n#[allow(dead_code)]\nfn extra() {}\n// --- endregion ---\n",
    );
    let (exit, findings) = tree.findings();
    let codes: Vec<&str> = findings.iter().map(|f| f["code"].as_str().unwrap()).collect();
    assert_eq!((exit, codes), (1, vec!["region-unlocked"]), "{findings:#?}");
}

/// The fixture's include of `demo.rs#loop`, as the prose has it.
const LOOP: &str = "```\n[include-by-region: demo.rs#loop]\n```";

#[test]
fn include_directive_near_misses_name_the_directive_to_write() {
    let cases = [
        "```\n[ include-by-region: demo.rs#loop]\n```",
        "```\n[include-by-region demo.rs#loop]\n```",
        "```\n[Include-By-Region: demo.rs#loop]\n```",
        "```\n[include_by_region: demo.rs#loop]\n```",
        "```\n[include-by-region: demo.rs#loop\n```",
        "```\ninclude-by-region: demo.rs#loop\n```",
        "    [include-by-region: demo.rs#loop]",
        "```\n[include-by-region: demo.rs#loop]\nprintln!(\"{total}\");\n```",
        "~~~rust\nlet x = 1;\n  [include-by-region: demo.rs#loop]  \n~~~",
        "[include-by-region: demo.rs#loop]",
        "> [include-by-region: demo.rs#loop]",
    ];
    for case in cases {
        let tree = Tree::fixture("basic");
        tree.edit(PROSE, LOOP, case);
        let line = tree.line_of(PROSE, "demo.rs#loop");
        assert_one_finding(
            &tree,
            "include-near-miss",
            PROSE,
            line,
            "`[include-by-region: demo.rs#loop]`",
        );
    }
}

#[test]
fn the_directive_quoted_in_inline_code_is_not_a_near_miss() {
    let tree = Tree::fixture("basic");
    tree.edit(
        PROSE,
        "## The loop\n",
        "## The loop\n\nA panel is `[include-by-region: FILE#REGION]` alone in a fence.\n",
    );
    let out = tree.gate(&[]);
    assert_eq!(out.code, 0, "{out:?}");
}
