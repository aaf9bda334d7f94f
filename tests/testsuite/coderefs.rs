//! Code references that know what prose is: inline code resolves against the chapter's
//! code and every file it shows, the course's other chapters, region names, record keys,
//! flags with values in both spellings and the paths the code spells; inline code in a
//! link to another site, or in a section that reads another project, is that project's;
//! `<code>...</code>` is code font that is no reference; inline code that is prose has
//! its numbers checked. What the chapter does not have still fires.

use crate::support::*;

const WALK: &str = "chapter/py-walk";
const DANCE: &str = "chapter/py-dance";
const DANCE_PROSE: &str = "chapter/py-dance/prose/chapter.md";

const WALK_PY: &str = r#""""A random walk on a line, one step at a time."""
import argparse
import json
from pathlib import Path


# --- region: stepping ---
def step_once(position, rng_value):
    # Move left or right by one.
    return position + (1 if rng_value > 0.5 else -1)
# --- endregion ---


# --- region: main ---
def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--mode", default="plain")
    parser.add_argument("--steps", type=int, default=100)
    args = parser.parse_args()
    # `drift_per_step` leans the walk to one side.
    drift = 0.1 if args.mode == "drunk-walk" else 0.0
    out = Path("runs") / "walk.json"
    out.write_text(json.dumps({"steps": args.steps, "drift": drift}))


if __name__ == "__main__":
    main()
# --- endregion ---
"#;

const DANCE_PY: &str = r#""""Turn in place: a dance of one move."""
import argparse
import math


# --- region: twirl ---
def twirl(angle, turns):
    # Spin by a whole number of turns.
    return angle + turns * 2 * math.pi
# --- endregion ---


# --- region: main ---
def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--turns", type=int, default=2)
    args = parser.parse_args()
    print(twirl(0.0, args.turns))


if __name__ == "__main__":
    main()
# --- endregion ---
"#;

/// Two unmeasured Python chapters: `py-walk` and `py-dance`, whose prose is `prose`.
fn course(prose: &str) -> Tree {
    let tree = Tree::empty();
    tree.write(
        &format!("{WALK}/meta.yaml"),
        "id: py-walk\ntitle: A walk\nartifact: walk.py\nobjectives:\n  - Take a step.\n",
    );
    tree.write(&format!("{WALK}/walk.py"), WALK_PY);
    tree.write(
        &format!("{WALK}/prose/chapter.md"),
        "## Stepping\n\n`step_once()` moves one step.\n\n```\n[include-by-region: walk.py#stepping]\n```\n",
    );
    tree.write(
        &format!("{DANCE}/meta.yaml"),
        "id: py-dance\ntitle: A dance\nartifact: dance.py\nobjectives:\n  - Turn around.\n",
    );
    tree.write(&format!("{DANCE}/dance.py"), DANCE_PY);
    tree.write(
        DANCE_PROSE,
        format!("## Turning\n\n`twirl()` turns.\n\n```\n[include-by-region: dance.py#twirl]\n```\n\n{prose}\n"),
    );
    tree
}

/// The `unresolved-code-ref` findings of the gate on `tree`: (file, line, message).
fn unresolved(tree: &Tree) -> Vec<(String, u64, String)> {
    let (_, findings) = tree.findings();
    findings
        .iter()
        .filter(|f| f["code"] == "unresolved-code-ref")
        .map(|f| {
            let s = |k: &str| f[k].as_str().unwrap_or_default().to_string();
            (s("file"), f["line"].as_u64().unwrap_or(0), s("message"))
        })
        .collect()
}

fn assert_none(tree: &Tree) {
    let found = unresolved(tree);
    assert!(found.is_empty(), "no unresolved-code-ref expected: {found:#?}");
}

/// The one `unresolved-code-ref` of `tree`, which mentions each of `mentions`.
fn assert_single(tree: &Tree, line: u64, mentions: &[&str]) {
    let found = unresolved(tree);
    assert_eq!(found.len(), 1, "one unresolved-code-ref expected: {found:#?}");
    let (file, at, message) = &found[0];
    assert_eq!((file.as_str(), *at), (DANCE_PROSE, line), "{message}");
    for m in mentions {
        assert!(message.contains(m), "message should mention `{m}`: {message}");
    }
}

#[test]
fn a_sibling_chapters_function_resolves_and_a_missing_one_still_fires() {
    assert_none(&course("The walk chapter's `step_once()` and `step_once` come back here."));
    let tree = course("Then `vanished_helper()` spins it.");
    assert_single(&tree, 9, &["vanished_helper()", "names no function", "dance.py"]);
}

#[test]
fn the_finding_names_the_escape_and_the_escape_is_no_reference() {
    let tree = course("Its `wobble_factor` sets the sway.");
    assert_single(&tree, 9, &["write it as `<code>wobble_factor</code>`"]);
    assert_none(&course("Its <code>wobble_factor</code> sets the sway."));
}

#[test]
fn inline_code_in_a_link_to_another_site_is_that_projects_code() {
    assert_none(&course(
        "The real library's [`Spinner.spin_forever()`](https://example.org/spinner) does more.",
    ));
    // Outside the link it is a reference, and the chapter has no such function.
    let tree = course("The real library's `Spinner.spin_forever()` does more.");
    assert_single(&tree, 9, &["spin_forever"]);
}

/// A project named in the possessive (`spinlib's`, `` `spin.cpp`'s ``) owns the code that
/// follows to the end of its sentence; the chapter's own file in the possessive, or an
/// owner after a determiner (`the walker's`), does not.
#[test]
fn code_in_another_projects_possessive_is_that_projects() {
    assert_none(&course(
        "This is spinlib's `spin_forever()` (and `spin_loop.py`, `SPIN_MAX`), and `spin.cpp`'s `Q8`.",
    ));
    // The next sentence is the chapter's again.
    let tree = course("This is spinlib's `spin_forever()`. Ours is `twirl_twice()`.");
    assert_single(&tree, 9, &["twirl_twice()"]);
    let tree = course("So the walker's `twirl_twice()` turns.");
    assert_single(&tree, 9, &["twirl_twice()"]);
}

/// A name the artifact mentions only in a comment, and the common stem of names it has,
/// are names its reader finds there.
#[test]
fn names_the_artifact_mentions_and_stems_resolve() {
    let tree = course("The `SPIN_LEDGER_VERSION` stamp.");
    let artifact = tree.read(&format!("{DANCE}/dance.py"));
    assert!(!artifact.contains("SPIN_LEDGER_VERSION"));
    assert_single(&tree, 9, &["SPIN_LEDGER_VERSION"]);
    tree.write(
        &format!("{DANCE}/dance.py"),
        format!("# writes the SPIN_LEDGER_VERSION stamp\n{artifact}"),
    );
    assert_none(&tree);
}

#[test]
fn a_section_that_reads_another_project_names_its_code() {
    let text = "## Read the real thing\n\nTheir `spin_many_times()` in `spinlib/core/spin.py` does it in bulk.\n\n## Next\n\nOurs is `twirl()`.";
    assert_none(&course(text));
    let text = "## Further\n\nThe project `someone/spinlib` has `spin_many_times()`.\n\n## Back home\n\nOurs is `twirl_twice()`.";
    let tree = course(text);
    assert_single(&tree, 15, &["twirl_twice()"]);
}

#[test]
fn flags_with_values_resolve_in_both_spellings() {
    assert_none(&course(
        "Run `--turns 5`, `--turns=3`, `--turns N` or `--turns=<n>`; the walk's `--mode drunk-walk` and `--mode=plain` too.",
    ));
    let tree = course("Run it with `--turns=lots`.");
    assert_single(&tree, 9, &["--turns=lots", "never spells", "defaults to `2`"]);
    let tree = course("Run it with `--spins=3`.");
    assert_single(&tree, 9, &["--spins=3", "is not a flag", "--turns"]);
}

#[test]
fn paths_the_code_spells_and_region_names_resolve() {
    tree_clean_with(
        WALK,
        "It writes `runs/walk.json` (`Path(\"runs\")`), in the `stepping` and `main` regions; `drift_per_step` leans it.",
    );
    let tree = course("It writes `nowhere/else.json`.");
    assert_single(&tree, 9, &["nowhere/else.json", "neither in the chapter directory"]);
}

/// Append `text` to `dir`'s prose and insist the gate finds no unresolved reference.
fn tree_clean_with(dir: &str, text: &str) {
    let tree = course("");
    append(&tree, &format!("{dir}/prose/chapter.md"), text);
    assert_none(&tree);
}

#[test]
fn math_in_inline_code_is_no_function() {
    assert_none(&course("Its reach grows as `sqrt(steps)` and `exp(-turns)`."));
}

const COIN: &str = "chapter/py-coin";
const COIN_PROSE: &str = "chapter/py-coin/prose/chapter.md";

#[test]
fn the_keys_of_the_chapters_records_resolve() {
    let tree = Tree::fixture("course");
    for seed in 0..3 {
        let path = format!("{COIN}/measured/seed{seed}.json");
        let mut record: serde_json::Value = serde_json::from_str(&tree.read(&path)).unwrap();
        record["metrics"]["longest_tail_run"] = 7.into();
        tree.write(&path, serde_json::to_string_pretty(&record).unwrap());
    }
    append(&tree, COIN_PROSE, "Its `longest_tail_run` is kept too.");
    let found: Vec<_> =
        tree.findings().1.into_iter().filter(|f| f["code"] == "unresolved-code-ref").collect();
    assert!(found.is_empty(), "{found:#?}");
    let line = append(&tree, COIN_PROSE, "Its `longest_head_run` is not.");
    let found: Vec<_> =
        tree.findings().1.into_iter().filter(|f| f["code"] == "unresolved-code-ref").collect();
    assert_eq!(found.len(), 1, "{found:#?}");
    assert_eq!(found[0]["line"], line);
}

#[test]
fn numbers_in_inline_code_that_is_prose_are_checked_like_prose() {
    let tree = Tree::fixture("course");
    let record: serde_json::Value =
        serde_json::from_str(&tree.read(&format!("{COIN}/measured/seed0.json"))).unwrap();
    let estimate = record["metrics"]["estimate"].as_f64().unwrap();
    let line = append(&tree, COIN_PROSE, &format!("It lands near `{estimate} of the flips`."));
    assert_one(&tree, "hand-typed-number", COIN_PROSE, line, &[&estimate.to_string()]);
}

/// Inline code that names a sibling chapter's code links to that chapter's page; the
/// chapter's own names, and code already in a link, are left as they are.
#[test]
fn a_sibling_chapters_name_links_to_its_page() {
    let tree = course("The walk chapter's `step_once()` steps; ours `twirl()`s; [`step_once`](https://example.org).");
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    let page = tree.read("site/py-dance/index.html");
    assert!(
        page.contains("<a href=\"../py-walk/index.html\"><code>step_once()</code></a>"),
        "{page}"
    );
    assert!(!page.contains("<a href=\"../py-walk/index.html\"><code>twirl()</code>"), "{page}");
    assert!(page.contains("<a href=\"https://example.org\"><code>step_once</code></a>"), "{page}");
}
