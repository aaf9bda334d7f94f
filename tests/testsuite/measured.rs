//! The gate on measured numbers: records against the code (stale-measurement), against
//! the lock (record-changed), the prose's bindings (missing-measurement), typed numbers
//! (hand-typed-number), claims (false-claim), code references (unresolved-code-ref) and
//! the wall-clock ledger (wallclock). Most cases use `tests/fixtures/measure`, whose
//! records were written by `cargo xtask measure`; the rest a copy of the real chapter.

use crate::support::{append, assert_one, Tree, REAL};

const TINY: &str = "chapter/ch-tiny/tiny.rs";
const CORE: &str = "chapter/common/tinycore/src/lib.rs";
const PROSE: &str = "chapter/ch-tiny/prose/chapter.md";
const META: &str = "chapter/ch-tiny/meta.yaml";
const LEDGER: &str = "chapter/wallclock.csv";
const SEED0: &str = "chapter/ch-tiny/measured/seed0.json";
const LOCK: &str = "chapter/ch-tiny/chapter.lock";

fn fixture() -> Tree {
    Tree::fixture("measure")
}

/// The finding codes, sorted.
fn codes(tree: &Tree) -> Vec<String> {
    let (_, findings) = tree.findings();
    let mut codes: Vec<String> =
        findings.iter().map(|f| f["code"].as_str().unwrap().to_string()).collect();
    codes.sort();
    codes
}

fn record(tree: &Tree, seed: u64) -> serde_json::Value {
    serde_json::from_str(&tree.read(&format!("chapter/ch-tiny/measured/seed{seed}.json"))).unwrap()
}

#[test]
fn the_measured_fixture_is_clean() {
    let tree = fixture();
    let out = tree.gate(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    // Its page states the claim and shows bound numbers.
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    let html = tree.read("site/ch-tiny/index.html");
    assert!(html.contains("the recovery is significant on every seed"), "{html}");
    let bc = &record(&tree, 0)["metrics"]["rounds"][0];
    let kn = format!("{}/{}", bc["k"], bc["n"]);
    assert!(html.contains(&format!("succeeds on {kn} test starts")), "{html}");
}

#[test]
fn a_literal_edit_asks_to_remeasure_naming_the_region() {
    let tree = fixture();
    tree.edit(TINY, "let bc_k = n / 20 +", "let bc_k = n / 19 +");
    assert_eq!(codes(&tree), vec!["region-changed", "stale-measurement"]);
    let line = tree.line_of(TINY, "region: loop");
    let message = assert_one(
        &tree,
        "stale-measurement",
        TINY,
        line,
        &[
            "measured/seed0.json, measured/seed1.json, measured/seed2.json",
            "region `loop` changed",
            "`chapter/ch-tiny/tiny.rs` changed",
            "cargo xtask measure ch-tiny",
        ],
    );
    assert!(!message.contains("region `setup`"), "only the loop changed: {message}");
}

#[test]
fn comment_and_formatting_edits_ask_to_rerender_not_remeasure() {
    let tree = fixture();
    tree.edit(
        TINY,
        "    // --- region: loop ---\n",
        "    // --- region: loop ---\n    // BC starts low.\n",
    );
    tree.edit(CORE, "/// Wilson score interval", "/// The Wilson score interval");
    tree.edit(
        CORE,
        "    let (k, n) = (k as f64, n as f64);",
        "    let (k, n) =\n        (k as f64,   n as f64); // floats",
    );
    let message =
        assert_one(&tree, "region-changed", TINY, tree.line_of(TINY, "region: loop"), &["loop"]);
    assert!(message.contains("cargo xtask render-chapter ch-tiny"), "{message}");
    assert_eq!(codes(&tree), vec!["region-changed"], "a comment is not a re-measure");
    assert_eq!(tree.render(&[]).code, 0);
    assert_eq!(tree.gate(&[]).code, 0);
}

#[test]
fn an_edit_to_a_common_crate_names_the_file() {
    let tree = fixture();
    tree.edit(CORE, "(centre - half).max(0.0)", "(centre - half).max(0.01)");
    assert_one(
        &tree,
        "stale-measurement",
        CORE,
        1,
        &["`chapter/common/tinycore/src/lib.rs` changed", "cargo xtask measure ch-tiny"],
    );
    assert_eq!(codes(&tree), vec!["stale-measurement"]);
}

#[test]
fn a_dependency_version_is_part_of_the_fingerprint() {
    let tree = fixture();
    tree.edit(
        "Cargo.lock",
        "name = \"tinycore\"\nversion = \"0.1.0\"",
        "name = \"tinycore\"\nversion = \"0.2.0\"",
    );
    let line = tree.line_of("Cargo.lock", "name = \"tinycore\"");
    assert_one(&tree, "stale-measurement", "Cargo.lock", line, &["tinycore 0.1.0 → 0.2.0"]);
}

#[test]
fn a_remeasure_without_a_rerender_is_record_changed() {
    let tree = fixture();
    let text = tree.read(SEED0);
    // What a rerun on another machine changes without touching the ledger's figures.
    let at = text.find("\"cpu\": ").unwrap();
    let end = at + text[at..].find(',').unwrap();
    tree.write(SEED0, format!("{}\"cpu\": \"another CPU\"{}", &text[..at], &text[end..]));
    let message =
        assert_one(&tree, "record-changed", SEED0, 1, &["measured/seed0.json", "locked sha256:"]);
    assert!(message.contains("cargo xtask render-chapter ch-tiny"), "{message}");
    assert_eq!(codes(&tree), vec!["record-changed"], "the numbers are still from this code");
    assert_eq!(tree.render(&[]).code, 0);
    assert_eq!(tree.gate(&[]).code, 0);
}

#[test]
fn a_record_the_lock_lists_but_the_tree_lost_is_record_changed() {
    let tree = fixture();
    let copy = tree.read("chapter/ch-tiny/measured/seed2.json");
    std::fs::remove_file(tree.path("chapter/ch-tiny/measured/seed2.json")).unwrap();
    let line = tree.line_of(LOCK, "measured/seed2.json:");
    assert_one(&tree, "record-changed", LOCK, line, &["measured/seed2.json", "no longer exists"]);
    // And a record the lock does not know.
    let tree = fixture();
    tree.write("chapter/ch-tiny/measured/seed3.json", copy.replace("\"seed\": 2", "\"seed\": 3"));
    assert_one(
        &tree,
        "record-changed",
        "chapter/ch-tiny/measured/seed3.json",
        1,
        &["not in chapter.lock"],
    );
}

#[test]
fn a_broken_record_is_record_invalid() {
    let tree = fixture();
    tree.edit(SEED0, "\"schema\": 1", "\"schema\": 2");
    assert_one(&tree, "record-invalid", SEED0, 2, &["schema 2", "cargo xtask measure ch-tiny"]);
    let tree = fixture();
    tree.write(SEED0, "{\n  \"schema\": 1,\n");
    let (_, findings) = tree.findings();
    assert!(
        findings.iter().any(|f| f["code"] == "record-invalid" && f["file"] == SEED0),
        "{findings:#?}"
    );
}

#[test]
fn binding_a_seed_or_field_no_record_has_is_missing_measurement() {
    let tree = fixture();
    let line = append(&tree, PROSE, "Seed 7 reaches {{ seed7.bc.rate | pct }}.");
    assert_one(
        &tree,
        "missing-measurement",
        PROSE,
        line,
        &["seed7", "0, 1, 2", "cargo xtask measure"],
    );
    let tree = fixture();
    let line = append(&tree, PROSE, "And {{ default.bc.nope }}.");
    assert_one(&tree, "missing-measurement", PROSE, line, &["default.bc.nope"]);
    let tree = fixture();
    let line = append(&tree, PROSE, "BC's gain over itself: {{ seed0.rounds.0.diff | signed }}.");
    assert_one(&tree, "missing-measurement", PROSE, line, &["seed0.rounds.0.diff", "null"]);
}

#[test]
fn a_number_typed_by_hand_names_its_binding() {
    let bc = &record(&fixture(), 0)["metrics"]["rounds"][0];
    let rate = bc["rate"].as_f64().unwrap();
    let cases = [
        (format!("{:.1}%", rate * 100.0), "{{ seed0.rounds[0].rate | pct(digits=1) }}".to_string()),
        (format!("{}/{}", bc["k"], bc["n"]), "{{ seed0.rounds[0] | kn }}".to_string()),
        (
            format!("{:.3}", bc["wilson"][1].as_f64().unwrap()),
            "{{ seed0.rounds[0].wilson | ci(digits=3) }}".to_string(),
        ),
    ];
    for (typed, binding) in cases {
        let tree = fixture();
        let line = append(&tree, PROSE, &format!("On seed 0, BC gets {typed} here."));
        assert_one(&tree, "hand-typed-number", PROSE, line, &[&format!("`{typed}`"), &binding]);
    }
    // Inside a claim's text too.
    let tree = fixture();
    let typed = format!("{:.1}%", rate * 100.0);
    let line = append(
        &tree,
        PROSE,
        &format!("{{{{ claim(text=\"BC gets {typed}\", holds=seed0.rounds[0].k < 1000) }}}}"),
    );
    assert_one(&tree, "hand-typed-number", PROSE, line, &[&typed]);
}

/// Every form of a number typed by hand, wherever it reaches the page, is a finding: the
/// check is an allowlist, not a list of formats.
#[test]
fn every_number_on_the_page_is_bound_small_or_declared() {
    let prose_cases = [
        ("7,0% of the runs", "7,0%"),
        ("a rate of .07", ".07"),
        ("it solved 14 of 200 starts", "14 of 200"),
        ("a rate of 7.*0*%", "7.0%"),
        ("a rate of 7.0\\%", "7.0%"),
        ("a rate of 7&#46;5%", "7.5%"),
        ("<p>7.5% in an HTML block</p>", "7.5%"),
        ("[a link](https://example.com \"with 7.5% in its title\")", "7.5%"),
        ("a run of 3\u{2009}min", "3\u{2009}min"),
        ("the 90% CI", "90%"),
        ("24k frames", "24k"),
        ("before, BC got 11.5%", "11.5%"),
        ("in a formula, $\\hat p = 0.075$", "0.075"),
        ("$$p = 14/200$$", "14/200"),
    ];
    for (text, typed) in prose_cases {
        let tree = fixture();
        append(&tree, PROSE, text);
        let (code, findings) = tree.findings();
        assert_eq!(code, 1, "{text}: {findings:#?}");
        let found = findings.iter().any(|f| {
            matches!(f["code"].as_str(), Some("unbound-number" | "hand-typed-number" | "wallclock"))
                && f["message"].as_str().unwrap().contains(&format!("`{typed}`"))
        });
        assert!(found, "{text}: {findings:#?}");
    }
    // A print computed from a literal, or a name set from one, is a misuse.
    for text in ["{{ \"7.0%\" }}", "{{ 0.07 | pct }}", "{% set r = \"7.0%\" %}rate {{ r }}"] {
        let tree = fixture();
        append(&tree, PROSE, text);
        let (_, findings) = tree.findings();
        assert!(findings.iter().any(|f| f["code"] == "binding-misuse"), "{text}: {findings:#?}");
    }
    // meta.yaml's strings reach the page.
    let tree = fixture();
    tree.edit(META, "title: ", "subtitle: \"BC at 7.5%\"\ntitle: ");
    let (_, findings) = tree.findings();
    assert!(
        findings.iter().any(|f| f["code"] == "unbound-number" && f["file"] == META),
        "{findings:#?}"
    );
    // Declared numbers pass, inline or in meta.yaml.
    let tree = fixture();
    append(&tree, PROSE, "A {{ \"90%\" | lit }} interval, and 0.1375 m as the radius.");
    tree.write(
        META,
        tree.read(META).replace("literals: [\"95%\"]", "literals: [\"95%\", \"0.1375\"]"),
    );
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
}

/// The rate BC measured on seed 0 of the fixture, as `pct` prints it.
fn bc_rate(tree: &Tree) -> String {
    let rate = record(tree, 0)["metrics"]["rounds"][0]["rate"].as_f64().unwrap();
    format!("{:.1}%", rate * 100.0)
}

/// Whether `findings` has one of `code` whose message holds `text`.
fn has(findings: &[serde_json::Value], code: &str, text: &str) -> bool {
    findings
        .iter()
        .any(|f| f["code"] == code && f["message"].as_str().unwrap_or_default().contains(text))
}

/// A number is printed from data when it moves with the data: the gate renders the page
/// again from perturbed records, and a print whose number stays is read as typed, whatever
/// its expression looks like.
#[test]
fn a_print_that_does_not_move_with_the_records_is_typed() {
    let cases = [
        "{{ seed0.rounds[0].rate * 0 + 0.273 | pct }}",
        "{% for x in [0.273] %}{{ x | pct }}{% endfor %}",
        "{{ seed0.rounds[0].label ~ \" at 27.3%\" }}",
    ];
    for text in cases {
        let tree = fixture();
        append(&tree, PROSE, &format!("A rate: {text}."));
        let (code, findings) = tree.findings();
        assert_eq!(code, 1, "{text}: {findings:#?}");
        assert!(has(&findings, "unbound-number", "`27.3%`"), "{text}: {findings:#?}");
    }
    // A print that does move passes, however it is computed.
    let tree = fixture();
    append(&tree, PROSE, "BC in points: {{ seed0.rounds[0].rate * 100 | num(digits=1) }}.");
    assert_eq!(tree.gate(&[]).code, 0);
}

/// A print that moves with the records but also with a number typed in an expression shows
/// a number computed from one typed by hand.
#[test]
fn a_print_computed_from_a_typed_operand_is_a_misuse() {
    let cases = [
        "{% set k = 109 %}{{ k / seed0.rounds[0].n | pct }}",
        "{{ seed0.rounds[0].rate | pct(scale=1.1009) }}",
        "{{ (seed0.rounds[0].k + 37) / seed0.rounds[0].n | pct }}",
    ];
    for text in cases {
        let tree = fixture();
        append(&tree, PROSE, &format!("A rate: {text}."));
        let (_, findings) = tree.findings();
        assert!(
            has(&findings, "binding-misuse", "typed inside the expressions"),
            "{text}: {findings:#?}"
        );
    }
}

/// A claim whose `holds=` gives the same answer whatever the records say does not test them.
#[test]
fn a_claim_that_holds_whatever_was_measured_is_a_misuse() {
    for holds in ["seed0.rounds[0].rate == seed0.rounds[0].rate", "seed0.rounds[0].n > -1"] {
        let tree = fixture();
        append(&tree, PROSE, &format!("{{{{ claim(text=\"It holds.\", holds={holds}) }}}}"));
        let (_, findings) = tree.findings();
        assert!(
            has(&findings, "binding-misuse", "does not test the data"),
            "{holds}: {findings:#?}"
        );
    }
}

/// Past the budget of claims tested one at a time, a claim that does not test the data is
/// still found, by the whole page's renderings.
#[test]
fn a_misused_claim_after_many_others_is_still_found() {
    let tree = fixture();
    let honest = "{{ claim(text=\"BC is below half.\", holds=seed0.rounds[0].rate < 0.5) }}\n";
    let misuse =
        "{{ claim(text=\"It holds.\", holds=seed0.rounds[0].rate == seed0.rounds[0].rate) }}";
    append(&tree, PROSE, &format!("{}{misuse}", honest.repeat(600)));
    let (_, findings) = tree.findings();
    let misuses: Vec<_> = findings.iter().filter(|f| f["code"] == "binding-misuse").collect();
    assert_eq!(misuses.len(), 1, "{misuses:#?}");
    assert!(has(&findings, "binding-misuse", "does not test the data"), "{findings:#?}");
}

/// A declared literal that a record gives at the precision shown is a measured value typed
/// by hand; a declared literal the page never shows is a finding.
#[test]
fn declared_literals_cannot_stand_for_measured_values() {
    let tree = fixture();
    let rate = bc_rate(&tree);
    append(&tree, PROSE, &format!("BC got {rate}.\n\nAnd {{{{ \"{rate}\" | lit }}}} again."));
    tree.write(
        META,
        tree.read(META).replace("literals: [\"95%\"]", &format!("literals: [\"95%\", \"{rate}\"]")),
    );
    let (_, findings) = tree.findings();
    let typed = findings.iter().filter(|f| f["code"] == "hand-typed-number").count();
    assert_eq!(typed, 2, "{findings:#?}");
    let tree = fixture();
    tree.write(
        META,
        tree.read(META).replace("literals: [\"95%\"]", "literals: [\"95%\", \"0.4242\"]"),
    );
    let (_, findings) = tree.findings();
    assert!(has(&findings, "unused-literal", "`0.4242`"), "{findings:#?}");
}

/// A data file that a section loads is typed by hand, however plainly the section prints
/// its values: its numbers are checked as meta.yaml's are.
#[test]
fn numbers_in_a_loaded_data_file_are_checked() {
    let tree = fixture();
    tree.write(
        "chapter/ch-tiny/templates/facts.html",
        "{%- set facts = load_data(path=\"data/facts.yaml\") %}<p>{{ facts.note }}</p>",
    );
    append(&tree, PROSE, "{{ section(name=\"facts.html\") }}");
    tree.write("chapter/ch-tiny/data/facts.yaml", "# notes\nnote: a plain sentence\n");
    let out = tree.gate(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    tree.write("chapter/ch-tiny/data/facts.yaml", "# notes\nnote: BC reaches 7.5% here\n");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    let hit = findings.iter().find(|f| f["code"] == "unbound-number").expect("an unbound-number");
    assert_eq!(hit["file"], "chapter/ch-tiny/data/facts.yaml", "{hit:#?}");
    assert_eq!(hit["line"], 2, "{hit:#?}");
    assert!(hit["message"].as_str().unwrap().contains("`7.5%`"), "{hit:#?}");
}

#[test]
fn numbers_that_are_not_measurements_pass() {
    let tree = fixture();
    let rate = record(&tree, 0)["metrics"]["rounds"][0]["rate"].as_f64().unwrap();
    append(
        &tree,
        PROSE,
        &format!(
            "Chapter {{{{ \"4.2\" | lit }}}} ({{{{ \"2026\" | lit }}}}) reports the 95% Wilson interval \
             of 200 episodes in 3 seeds; the code says `{rate}`, and so does [a link](https://example.com/{rate})."
        ),
    );
    let out = tree.gate(&[]);
    assert_eq!(out.code, 0, "{out:?}");
}

#[test]
fn a_claim_the_data_no_longer_supports_is_false_claim() {
    let tree = fixture();
    tree.edit(
        PROSE,
        "holds=seed0.rounds[seed0.best_on_val].significant and",
        "holds=seed0.rounds[0].rate > 0.5 and",
    );
    let line = tree.line_of(PROSE, "claim(text=");
    assert_one(
        &tree,
        "false-claim",
        PROSE,
        line,
        &["\"the recovery is significant on every seed\""],
    );
    let out = tree.render(&[]);
    assert_eq!(out.code, 1, "{out:?}");
    assert!(
        out.stderr.contains("false-claim") && out.stderr.contains("significant on every seed"),
        "{out:?}"
    );
}

#[test]
fn ledger_rows_that_break_the_rules_are_wallclock_findings() {
    let row = fixture().read(LEDGER).lines().nth(1).unwrap().to_string();
    let fields: Vec<&str> = row.split(',').collect();
    let with = |i: usize, v: &str| {
        let mut f = fields.clone();
        f[i] = v;
        f.join(",")
    };
    let cases = [
        (with(2, "soon"), "wallclock_min `soon`"),
        (with(2, "2"), "wallclock_min `2`"),
        (with(5, "2026-13-01"), "date"),
        (with(6, "DONE"), "neither MEASURED nor PENDING"),
        (format!("{},{},3.0,,,,PENDING", fields[0], fields[1]), "PENDING row carries no numbers"),
        (format!("{row},extra"), "8 fields"),
    ];
    for (bad, mention) in cases {
        let tree = fixture();
        tree.edit(LEDGER, &row, &bad);
        assert_one(&tree, "wallclock", LEDGER, 2, &[mention]);
    }
    let tree = fixture();
    tree.write(LEDGER, format!("{}{row}\n", tree.read(LEDGER)));
    assert_one(&tree, "wallclock", LEDGER, 3, &["second row", "line 2"]);
    let tree = fixture();
    tree.edit(LEDGER, "chapter,tier,wallclock_min", "chapter,tier,minutes");
    assert_one(&tree, "wallclock", LEDGER, 1, &["header"]);
}

#[test]
fn a_ledger_row_of_no_chapter_is_a_wallclock_finding() {
    let tree = fixture();
    tree.write(
        LEDGER,
        format!("{}ch-gone,x86_64-2core,,,,,PENDING\nch-gone,t,x,,,,MEASURED\n", tree.read(LEDGER)),
    );
    let (_, findings) = tree.findings();
    let lines: Vec<(u64, bool)> = findings
        .iter()
        .filter(|f| f["code"] == "wallclock")
        .map(|f| {
            (
                f["line"].as_u64().unwrap(),
                f["message"].as_str().unwrap().contains("no chapter has id `ch-gone`"),
            )
        })
        .collect();
    assert_eq!(lines, vec![(3, true), (4, false)], "{findings:#?}");
}

#[test]
fn a_measured_row_must_match_the_records_configuration() {
    let tree = fixture();
    let row = tree.read(LEDGER).lines().nth(1).unwrap().to_string();
    let hash = row.split(',').nth(3).unwrap().to_string();
    tree.edit(LEDGER, &hash, &"0".repeat(64));
    assert_one(
        &tree,
        "wallclock",
        LEDGER,
        2,
        &[
            "no longer matches the artifact",
            "config_hash 0000000000…",
            "cargo xtask measure ch-tiny",
        ],
    );
}

#[test]
fn a_measured_chapter_without_a_ledger_row_is_a_wallclock_finding() {
    let tree = fixture();
    tree.write(LEDGER, "chapter,tier,wallclock_min,config_hash,commit,date,status\n");
    // The prose's wall-clock binding has no row either.
    let (_, findings) = tree.findings();
    let f = findings.iter().find(|f| f["file"] == LEDGER).expect("a ledger finding");
    assert_eq!((f["code"].as_str(), f["line"].as_u64()), (Some("wallclock"), Some(1)));
    assert!(f["message"].as_str().unwrap().contains("has no row for it"), "{f}");
    let tree = fixture();
    std::fs::remove_file(tree.path(LEDGER)).unwrap();
    let (_, findings) = tree.findings();
    assert!(
        findings
            .iter()
            .any(|f| f["message"].as_str().unwrap().contains("wallclock.csv does not exist")),
        "{findings:#?}"
    );
}

#[test]
fn a_pending_row_has_no_figure_to_show() {
    let tree = fixture();
    let row = tree.read(LEDGER).lines().nth(1).unwrap().to_string();
    let tier = row.split(',').nth(1).unwrap().to_string();
    tree.edit(LEDGER, &row, &format!("ch-tiny,{tier},,,,,PENDING"));
    let line = tree.line_of(PROSE, "wallclock[0].wallclock_min");
    assert_one(&tree, "wallclock", PROSE, line, &["PENDING", "cargo xtask measure ch-tiny"]);
}

#[test]
fn a_wall_clock_figure_typed_in_the_prose_is_a_wallclock_finding() {
    let tree = fixture();
    let line = append(&tree, PROSE, "A full run takes about 3 min on a laptop.");
    assert_one(
        &tree,
        "wallclock",
        PROSE,
        line,
        &["`3 min`", "wallclock[0].wallclock_min | minutes"],
    );
}

#[test]
fn inline_code_that_names_missing_code_is_unresolved() {
    let cases = [
        ("`collect_stuff()` gathers them.", "names no function", ""),
        ("`Lcgg` draws them.", "names no type", "did you mean `Lcg`?"),
        ("`NO_SUCH_CONST` sets it.", "names no constant", ""),
        ("`round_jsn` formats it.", "names no item", "did you mean `round_json`?"),
        ("It writes `results.json`.", "neither in the chapter directory", ""),
        ("See `tiny.rs#nope`.", "does not have (its regions: setup, loop, verdict)", ""),
        ("Run it with `--rounds 3`.", "is not a flag", ""),
    ];
    for (text, reason, suggestion) in cases {
        let tree = fixture();
        let line = append(&tree, PROSE, text);
        assert_one(&tree, "unresolved-code-ref", PROSE, line, &[reason, suggestion]);
    }
}

#[test]
fn inline_code_that_names_real_code_resolves() {
    let tree = fixture();
    append(
        &tree,
        PROSE,
        "`wilson()`, `newcombe()`, `Lcg`, `Lcg::below()`, `Z95`, `DEFAULT_EPISODES`, `parse_args()`, \
         `round_json`, `sleep_ms`, `tinycore`, `tiny.rs#verdict`, `measured/seed1.json`, \
         `Cargo.toml`, `chapter/common/tinycore`, `outputs/ch-tiny`, `policy.safetensors`, \
         `target/release/tiny`, `std::fs::write()`, `cargo xtask measure`, `k/n`, `Vec<u64>`.",
    );
    let out = tree.gate(&[]);
    assert_eq!(out.code, 0, "{out:?}");
}

// ---------------------------------------------------------------------------------------
// The real chapter.

const DAGGER: &str = "chapter/ch4.2_corrections/dagger.rs";
const REAL_PROSE: &str = "chapter/ch4.2_corrections/prose/chapter.md";

/// The codes of the findings about `file`.
fn codes_in(tree: &Tree, file: &str) -> Vec<String> {
    let (_, findings) = tree.findings();
    let mut codes: Vec<String> = findings
        .iter()
        .filter(|f| f["file"] == file)
        .map(|f| f["code"].as_str().unwrap().to_string())
        .collect();
    codes.sort();
    codes
}

/// The byte range of region `name`'s text in `text`.
fn region_text(text: &str, name: &str) -> std::ops::Range<usize> {
    let start = text.find(&format!("// --- region: {name} ---")).unwrap();
    let start = start + text[start..].find('\n').unwrap() + 1;
    let end = start + text[start..].find("// --- endregion ---").unwrap();
    start..end
}

#[test]
fn the_real_chapter_comment_edit_asks_to_rerender_and_literal_edit_to_remeasure() {
    let (tree, _) = Tree::real_chapter();
    assert_eq!(
        codes_in(&tree, DAGGER),
        Vec::<String>::new(),
        "the real chapter's code should be clean"
    );
    let original = tree.read(DAGGER);
    let range = region_text(&original, "loop");

    // A comment inside the `loop` region: the text fingerprint changes, the tokens do not.
    let mut text = original.clone();
    text.insert_str(range.start, "    // A note for the reader.\n");
    tree.write(DAGGER, &text);
    assert_eq!(codes_in(&tree, DAGGER), vec!["region-changed"]);

    // A literal inside it: re-measure.
    let body = &original[range.clone()];
    let (at, len) = body
        .match_indices(|c: char| c.is_ascii_digit())
        .map(|(i, _)| i)
        .find(|&i| {
            let line_start = body[..i].rfind('\n').map_or(0, |n| n + 1);
            let line = &body[line_start..i];
            let prev = body[..i].chars().last().unwrap_or(' ');
            !line.contains("//") && !prev.is_alphanumeric() && prev != '_' && prev != '.'
        })
        .map(|i| (i, body[i..].chars().take_while(|c| c.is_ascii_digit()).count()))
        .expect("an integer literal in the loop region");
    let literal: u64 = body[at..at + len].parse().unwrap();
    let mut text = original.clone();
    text.replace_range(range.start + at..range.start + at + len, &(literal + 1).to_string());
    tree.write(DAGGER, &text);
    assert_eq!(codes_in(&tree, DAGGER), vec!["region-changed", "stale-measurement"]);
    let (_, findings) = tree.findings();
    let stale = findings.iter().find(|f| f["code"] == "stale-measurement").unwrap();
    let message = stale["message"].as_str().unwrap();
    assert!(message.contains("region `loop` changed"), "{message}");
    assert!(message.contains("cargo xtask measure ch4.2-corrections"), "{message}");
    assert_eq!(
        stale["line"].as_u64().unwrap() as usize,
        tree.line_of(DAGGER, "// --- region: loop ---")
    );
}

#[test]
fn the_real_chapter_flags_resolve_with_their_defaults() {
    let (tree, _) = Tree::real_chapter();
    assert_eq!(codes_in(&tree, REAL_PROSE), Vec::<String>::new(), "the real prose should be clean");
    let text = tree.read(DAGGER);
    let index = chapterkit::prose::coderef::Index::build(DAGGER, &text, &[], Vec::new()).unwrap();
    let flag = index
        .flags
        .iter()
        .find(|f| f.default.as_deref().is_some_and(|d| d.parse::<u64>().is_ok()))
        .expect("a flag with a whole-number default");
    let default: u64 = flag.default.as_deref().unwrap().parse().unwrap();
    let name = flag.name.clone();

    let with = |code: &str| {
        let (tree, _) = Tree::real_chapter();
        let line = append(&tree, REAL_PROSE, &format!("Run it with `{code}`."));
        (tree, line)
    };
    // A run with another value (either spelling) is no claim about the default.
    for code in [
        format!("{name} {default}"),
        format!("{name} {}", default + 1),
        format!("{name}={default}"),
    ] {
        let (good, _) = with(&code);
        assert_eq!(codes_in(&good, REAL_PROSE), Vec::<String>::new(), "{code}");
    }
    let (bad, line) = with(&format!("{name} no-such-value"));
    assert_one(
        &bad,
        "unresolved-code-ref",
        REAL_PROSE,
        line,
        &[&format!("`{name}` defaults to `{default}`"), "never spells"],
    );
    let (unknown, line) = with("--no-such-flag");
    assert_one(&unknown, "unresolved-code-ref", REAL_PROSE, line, &["is not a flag", &name]);
}

#[test]
fn the_real_chapter_records_of_another_configuration_are_stale() {
    use chapterkit::measurement::measured;
    let (tree, _) = Tree::real_chapter();
    let path = format!("{REAL}/measured/seed0.json");
    let mut record: measured::Record = serde_json::from_str(&tree.read(&path)).unwrap();
    let config = record.metrics["config"].as_object_mut().unwrap();
    let (key, value) = config
        .iter()
        .find(|(k, v)| *k != "seed" && v.as_u64().is_some_and(|n| n > 1))
        .map(|(k, v)| (k.clone(), v.as_u64().unwrap()))
        .expect("a whole-number setting");
    config.insert(key.clone(), (value - 1).into());
    // Its hash is consistent: the record says honestly what it ran.
    let hash = measured::config_hash(&record.metrics["config"]);
    let chapter = chapterkit::tree::load::load_all(tree.root())
        .unwrap()
        .into_iter()
        .filter_map(Result::ok)
        .next()
        .unwrap();
    record.provenance.code =
        chapterkit::measurement::code::inputs(&chapter).unwrap().fingerprint(&hash);
    tree.write(&path, record.to_json());
    let (_, findings) = tree.findings();
    let stale =
        findings.iter().find(|f| f["code"] == "stale-measurement").expect("stale-measurement");
    let message = stale["message"].as_str().unwrap();
    assert!(message.contains(&format!("{key} = {} (default {value})", value - 1)), "{message}");
    assert!(message.contains("measured/seed0.json was measured"), "{message}");
}

#[test]
fn the_real_chapter_numbers_cannot_be_typed_or_edited_by_hand() {
    let (tree, _) = Tree::real_chapter();
    let path = format!("{REAL}/measured/seed0.json");
    let record: serde_json::Value = serde_json::from_str(&tree.read(&path)).unwrap();
    let bc = &record["metrics"]["rounds"][0];
    // A number from the record typed into the prose.
    let typed = chapterkit::prose::bindings::pct(bc["rate"].as_f64().unwrap(), 1);
    let line = append(&tree, REAL_PROSE, &format!("Behaviour cloning managed {typed} on seed 0."));
    assert_one(
        &tree,
        "hand-typed-number",
        REAL_PROSE,
        line,
        &["{{ seed0.rounds[0].rate | pct(digits=1) }}"],
    );

    // A record edited by hand: the page no longer shows what was rendered.
    let (tree, _) = Tree::real_chapter();
    let mut edited = record.clone();
    edited["metrics"]["rounds"][0]["k"] = (bc["k"].as_u64().unwrap() + 1).into();
    tree.write(&path, serde_json::to_string_pretty(&edited).unwrap() + "\n");
    let (_, findings) = tree.findings();
    assert!(
        findings.iter().any(|f| f["code"] == "record-changed" && f["file"] == path.as_str()),
        "{findings:#?}"
    );

    // A claim the records do not support.
    let (tree, _) = Tree::real_chapter();
    let line = append(
        &tree,
        REAL_PROSE,
        "{{ claim(text=\"BC never fails\", holds=seed0.rounds.0.rate == 1) }}",
    );
    assert_one(&tree, "false-claim", REAL_PROSE, line, &["\"BC never fails\""]);
}

/// A measured chapter's panel shows code the measurement read, or says on the page that
/// it does not.
#[test]
fn a_panel_of_a_file_the_measurement_did_not_read_is_flagged_or_marked() {
    let tree = fixture();
    // A stale copy of the loop, kept beside the artifact.
    let copy = "chapter/ch-tiny/notes/loop.txt";
    tree.write(copy, "# --- region: loop ---\nks.push(k + 1);\n# --- endregion ---\n");
    let line = append(&tree, PROSE, "```\n[include-by-region: notes/loop.txt#loop]\n```");
    assert_one(
        &tree,
        "panel-not-measured",
        PROSE,
        line + 1,
        &["notes/loop.txt#loop", "unmeasured"],
    );
    tree.edit(PROSE, "notes/loop.txt#loop]", "notes/loop.txt#loop unmeasured]");
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    // (tera writes `/` in attributes as `&#x2F;`)
    let page = tree.read("site/ch-tiny/index.html").replace("&#x2F;", "/");
    let at = page.find("notes/loop.txt\" data-region=\"loop\"").expect("the panel");
    let panel = &page[at..];
    let head = &panel[..panel.find("</figcaption>").unwrap()];
    assert!(head.contains("not the measured code"), "{head}");
    assert_eq!(tree.gate(&[]).code, 0);
}

/// A template asks for more work than any page needs: a finding at its line, never a
/// panic, an abort or minutes.
#[test]
fn templates_that_ask_for_unbounded_work_are_findings() {
    let cases = [
        "{{ \"x\" | pad(width=65536) }}",
        "{{ range(end=1000000000) | length }}",
        "{% for i in range(end=10000) %}{% for j in range(end=10000) %}{% endfor %}{% endfor %}",
    ];
    for text in cases {
        let tree = fixture();
        append(&tree, PROSE, text);
        let (code, findings) = tree.findings();
        assert_eq!(code, 1, "{text}: {findings:#?}");
        assert!(has(&findings, "prose-template", "at most"), "{text}: {findings:#?}");
    }
}

/// A template comment with an apostrophe in it (`the chapter's`) ends at its `#}`: the
/// prints after it are still prints, and a number typed after it is still read.
#[test]
fn a_comment_with_an_apostrophe_hides_nothing() {
    let tree = fixture();
    let prose = tree.read(PROSE);
    tree.write(PROSE, format!("{{#- the chapter's own names, set once #}}\n{prose}"));
    let rate = bc_rate(&tree);
    append(&tree, PROSE, &format!("BC got {rate} by hand."));
    let (_, findings) = tree.findings();
    assert!(has(&findings, "hand-typed-number", &format!("`{rate}`")), "{findings:#?}");
}

/// A code block typed into the prose is read like prose (sample output typed by hand is
/// where a stale number hides most often), unless its fence says `example`; so are an HTML
/// `<pre>` printout, the values a form control shows and a style's `content:`. A block
/// whose numbers are printed from the records passes.
#[test]
fn sample_output_typed_by_hand_is_read_like_prose() {
    let cases = [
        ("```\n$ cargo run\nBC     0.4375 0.4375\n```", "`0.4375`", "code block"),
        ("~~~text\nrate: 0.4375\n~~~", "`0.4375`", "code block"),
        ("    indented: 0.4375", "`0.4375`", "code block"),
        ("<pre>a printout: 0.4375</pre>", "`0.4375`", "the prose"),
        ("<p><input value=\"0.4375\"></p>", "`0.4375`", "the prose"),
        ("<style>.x::after { content: \"0.4375\"; }</style>", "`0.4375`", "the prose"),
    ];
    for (text, typed, place) in cases {
        let tree = fixture();
        append(&tree, PROSE, text);
        let (code, findings) = tree.findings();
        assert_eq!(code, 1, "{text}: {findings:#?}");
        assert!(has(&findings, "unbound-number", typed), "{text}: {findings:#?}");
        assert!(has(&findings, "unbound-number", place), "{text}: {findings:#?}");
    }
    // A measured value typed into a block is a hand-typed number, at its line.
    let tree = fixture();
    let rate = bc_rate(&tree);
    append(&tree, PROSE, &format!("```\nBC {rate}\n```"));
    let (_, findings) = tree.findings();
    assert!(has(&findings, "hand-typed-number", &format!("`{rate}`")), "{findings:#?}");
    // Declared as an example, printed from the records, or hidden: nothing to find.
    for text in [
        "```text example\nBC 0.4375\n```",
        "```python,example\nlr = 0.4375\n```",
        "<pre class=\"example\">0.4375</pre>",
        "```\nBC {{ seed0.rounds[0].rate | pct }}\n```",
        "<input type=\"hidden\" value=\"0.4375\">",
        "<select><option value=\"0.4375\">slow</option></select>",
    ] {
        let tree = fixture();
        append(&tree, PROSE, text);
        let gate = tree.gate(&[]);
        assert_eq!(gate.code, 0, "{text}: {gate:?}");
    }
}

/// The page around a measured chapter is read too: a measured value typed into the course's
/// title, or any number a course template types, reaches the page from outside the
/// chapter's prose and is found there.
#[test]
fn numbers_from_outside_the_chapter_that_reach_its_page_are_read() {
    let tree = fixture();
    let rate = bc_rate(&tree);
    let course = "chapter/course.yaml";
    tree.write(course, format!("title: \"Tiny, where BC gets {rate}\"\nparts:\n  - title: All\n    chapters: [ch-tiny]\n"));
    let (_, findings) = tree.findings();
    let hit = findings.iter().find(|f| f["code"] == "hand-typed-number");
    let hit = hit.unwrap_or_else(|| panic!("a hand-typed-number: {findings:#?}"));
    assert_eq!(hit["file"], course, "{hit:#?}");
    assert!(hit["message"].as_str().unwrap().contains(&format!("`{rate}`")), "{hit:#?}");
    // A course template's own words, typed by hand, are on every chapter's page.
    let tree = fixture();
    let base = std::fs::read_to_string(crate::support::repo().join("templates/base.html")).unwrap();
    let base = base.replace(
        "<main id=\"content\">",
        "<p>Updated for 0.4375 of the runs</p>\n<main id=\"content\">",
    );
    tree.write("chapter/templates/base.html", &base);
    let (_, findings) = tree.findings();
    let hit = findings.iter().find(|f| f["code"] == "unbound-number");
    let hit = hit.unwrap_or_else(|| panic!("an unbound-number: {findings:#?}"));
    assert_eq!(hit["file"], "chapter/templates/base.html", "{hit:#?}");
    assert_eq!(hit["line"], base.lines().position(|l| l.contains("0.4375")).unwrap() + 1);
    // The chapter's own title and number, and the course's plain words, are not found twice.
    let tree = fixture();
    tree.write(course, "title: Tiny course\nparts:\n  - title: All\n    chapters: [ch-tiny]\n");
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
}

/// An SVG file the page shows as an image draws its text for the reader: a number typed
/// in it is read like prose, at its line in the file.
#[test]
fn an_svg_image_the_page_shows_is_read() {
    let svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 100 20\">\n<text x=\"10.5\" y=\"15\">BC: 0.4375</text>\n</svg>\n";
    for shown in [
        "![the result](assets/result.svg)",
        "<p><img src=\"assets/result.svg\" alt=\"the result\"></p>",
    ] {
        let tree = fixture();
        tree.write("chapter/ch-tiny/assets/result.svg", svg);
        append(&tree, PROSE, shown);
        let (_, findings) = tree.findings();
        let hit = findings.iter().find(|f| f["code"] == "unbound-number");
        let hit = hit.unwrap_or_else(|| panic!("{shown}: an unbound-number: {findings:#?}"));
        assert_eq!(hit["file"], "chapter/ch-tiny/assets/result.svg", "{hit:#?}");
        assert_eq!(hit["line"], 2, "{hit:#?}");
        assert!(hit["message"].as_str().unwrap().contains("`0.4375`"), "{hit:#?}");
    }
    // Coordinates are not text; an image with no number in its text passes.
    let tree = fixture();
    tree.write("chapter/ch-tiny/assets/result.svg", svg.replace("BC: 0.4375", "BC"));
    append(&tree, PROSE, "![the result](assets/result.svg)");
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
}
