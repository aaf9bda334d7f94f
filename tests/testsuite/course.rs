//! A course of chapters that are not ch4.2: an unmeasured Python chapter (`py-hello`), a
//! measured Python chapter run by `measure: command` (`py-coin`, stdlib only), and a
//! measured Rust chapter with metrics of another shape (`rs-mean`). Each renders with
//! only the generic page, passes the gate, and each kind of drift is caught.

use crate::support::*;

const HELLO: &str = "chapter/py-hello";
const COIN: &str = "chapter/py-coin";
const MEAN: &str = "chapter/rs-mean";

fn course() -> Tree {
    Tree::fixture("course")
}

/// Make the tree a git repository with one commit of everything in it.
fn commit_all(tree: &Tree) {
    for args in [&["init", "-q"][..], &["add", "-A"], &["commit", "-q", "-m", "a course"]] {
        git(tree, args);
    }
}

#[test]
fn every_chapter_renders_with_the_generic_page_and_the_gate_is_clean() {
    let tree = course();
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
    assert!(gate.stdout.contains("checked 3 chapters: no drift"), "{}", gate.stdout);
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    for id in ["py-hello", "py-coin", "rs-mean"] {
        let html = tree.read(&format!("site/{id}/index.html"));
        for absent in ["PushT", "poster", "See it work", "measured rounds", "Bonferroni"] {
            assert!(!html.contains(absent), "{id}: `{absent}` is ch4.2's, not the tool's");
        }
        assert!(html.contains("class=\"toc\""), "{id}: a table of contents");
        assert!(html.contains("id=\"colophon-title\""), "{id}: a colophon");
    }
    let hello = tree.read("site/py-hello/index.html");
    assert!(!hello.contains("How long it takes"), "no ledger rows, no wall-clock table");
    assert!(!hello.contains("Where the numbers come from"), "no records, no provenance");
    assert!(hello.contains("<a href=\"#saying-hello\">Saying hello</a>"), "{hello}");
    assert!(hello.contains("<h2 id=\"saying-hello\">"), "headings get their slug");
    let coin = tree.read("site/py-coin/index.html");
    let record: serde_json::Value =
        serde_json::from_str(&tree.read(&format!("{COIN}/measured/seed0.json"))).unwrap();
    let heads = &record["metrics"]["heads"];
    assert!(coin.contains(&format!("{}/{}", heads["k"], heads["n"])), "the bound count");
    assert!(coin.contains("How long it takes"), "ledger rows, a wall-clock table");
    assert!(coin.contains("Where the numbers come from"));
    let mean = tree.read("site/rs-mean/index.html");
    let record: serde_json::Value =
        serde_json::from_str(&tree.read(&format!("{MEAN}/measured/seed0.json"))).unwrap();
    let shown = format!("{:.3}", record["metrics"]["mean"].as_f64().unwrap());
    assert!(mean.contains(&shown), "the bound mean {shown}");
}

#[test]
fn a_region_edit_is_region_changed_in_python_and_rust() {
    for (dir, file, from, to, region) in [
        (HELLO, "hello.py", "    # Say hello to someone.", "    # Greet someone.", "greet"),
        (
            COIN,
            "coin.py",
            "    rng = random.Random(seed)",
            "    rng = random.Random(seed)  # own stream",
            "estimate",
        ),
        (
            MEAN,
            "mean.rs",
            "/// The mean of `rolls` die rolls",
            "/// The average of `rolls` die rolls",
            "estimate",
        ),
    ] {
        let tree = course();
        let rel = format!("{dir}/{file}");
        tree.edit(&rel, from, to);
        let line = tree.line_of(&rel, &format!("region: {region}"));
        assert_one(&tree, "region-changed", &rel, line, &[&format!("region `{region}`")]);
        let (_, findings) = tree.findings();
        assert!(
            findings.iter().all(|f| f["code"] != "stale-measurement"),
            "{rel}: a comment is not code: {findings:#?}"
        );
    }
}

#[test]
fn a_literal_edit_is_stale_and_a_comment_edit_outside_regions_is_not() {
    for (dir, file, literal, comment) in [
        (
            COIN,
            "coin.py",
            ("Z95 = 1.959964", "Z95 = 1.96"),
            ("import argparse", "import argparse  # flags"),
        ),
        (
            MEAN,
            "mean.rs",
            ("const ROLLS: u64 = 1000;", "const ROLLS: u64 = 999;"),
            ("/// Rolls per run.", "/// How many rolls."),
        ),
    ] {
        let rel = format!("{dir}/{file}");
        let tree = course();
        tree.edit(&rel, literal.0, literal.1);
        let (code, findings) = tree.findings();
        assert_eq!(code, 1, "{rel}: {findings:#?}");
        let stale: Vec<_> = findings.iter().filter(|f| f["code"] == "stale-measurement").collect();
        assert_eq!(stale.len(), 1, "{rel}: {findings:#?}");
        assert!(stale[0]["message"].as_str().unwrap().contains(&format!("`{rel}` changed")));

        let tree = course();
        tree.edit(&rel, comment.0, comment.1);
        let gate = tree.gate(&[]);
        assert_eq!(gate.code, 0, "{rel}: a comment edit is not stale: {gate:?}");
    }
}

#[test]
fn a_typed_number_is_hand_typed_in_every_kind_of_chapter() {
    let tree = course();
    let record: serde_json::Value =
        serde_json::from_str(&tree.read(&format!("{COIN}/measured/seed0.json"))).unwrap();
    let estimate = record["metrics"]["estimate"].as_f64().unwrap();
    let typed = format!("{:.1}%", estimate * 100.0);
    let prose = format!("{COIN}/prose/chapter.md");
    let line = append(&tree, &prose, &format!("So the coin lands heads {typed} of the time."));
    assert_one(
        &tree,
        "hand-typed-number",
        &prose,
        line,
        &[&format!("`{typed}`"), "{{ seed0.estimate | pct(digits=1) }}"],
    );

    let tree = course();
    let record: serde_json::Value =
        serde_json::from_str(&tree.read(&format!("{MEAN}/measured/seed0.json"))).unwrap();
    let typed = format!("{:.2}", record["metrics"]["mean"].as_f64().unwrap());
    let prose = format!("{MEAN}/prose/chapter.md");
    let line = append(&tree, &prose, &format!("About {typed} per roll."));
    assert_one(&tree, "hand-typed-number", &prose, line, &["{{ seed0.mean | num(digits=2) }}"]);
}

#[test]
fn bad_code_references_are_unresolved_in_python_and_rust() {
    for (dir, text, mentions) in [
        (HELLO, "It calls `does_not_exist()`.", vec!["does_not_exist()", "hello.py"]),
        (COIN, "Run it with `--loud`.", vec!["--loud", "--flips"]),
        (COIN, "Run it with `--flips=lots`.", vec!["--flips=lots", "`400`", "never spells"]),
        (MEAN, "It rolls `ROLLZ` times.", vec!["ROLLZ", "did you mean `ROLLS`?"]),
    ] {
        let tree = course();
        let prose = format!("{dir}/prose/chapter.md");
        let line = append(&tree, &prose, text);
        assert_one(&tree, "unresolved-code-ref", &prose, line, &mentions);
    }
    // What the artifacts do have resolves: defs, argparse flags with their defaults, file
    // names the code spells out.
    let tree = course();
    let prose = format!("{COIN}/prose/chapter.md");
    append(&tree, &prose, "`wilson()` and `flip()`, `Z95`, `--bias 0.3`, `--out`, `metrics.json`.");
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
}

#[test]
fn measuring_a_python_chapter_runs_its_command_and_verify_reproduces_it() {
    let tree = course();
    let root = tree.root().to_str().unwrap().to_string();
    let out = run(XTASK, &["measure", "py-coin", "--root", &root, "--verify"], tree.root());
    assert_eq!(out.code, 0, "{out:?}");
    assert!(
        out.stdout.contains("verified 3 record(s)") || out.stderr.contains("verified"),
        "{out:?}"
    );
    tree.edit(
        &format!("{COIN}/coin.py"),
        "add_argument(\"--bias\", type=float, default=0.3)",
        "add_argument(\n        \"--bias\", type=float, default=0.3  # the coin's truth\n    )",
    );
    let out = run(
        XTASK,
        &["measure", "py-coin", "--root", &root, "--seeds", "0", "--verify"],
        tree.root(),
    );
    assert_eq!(out.code, 0, "layout is not code: {out:?}");
}

#[test]
fn a_record_that_does_not_hold_together_is_record_invalid() {
    let tree = Tree::fixture("measure");
    let rel = "chapter/ch-tiny/measured/seed1.json";
    let text = tree.read(rel);
    let mut record: serde_json::Value = serde_json::from_str(&text).unwrap();
    let k = record["metrics"]["rounds"][0]["k"].as_u64().unwrap();
    record["metrics"]["rounds"][0]["k"] = (k + 1).into();
    tree.write(rel, serde_json::to_string_pretty(&record).unwrap() + "\n");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1);
    let invalid: Vec<_> = findings.iter().filter(|f| f["code"] == "record-invalid").collect();
    assert_eq!(invalid.len(), 1, "{findings:#?}");
    let message = invalid[0]["message"].as_str().unwrap();
    assert!(message.contains("metrics.rounds[0].rate") && message.contains("k / n"), "{message}");

    // Reversed interval bounds.
    let tree = Tree::fixture("measure");
    let mut record: serde_json::Value = serde_json::from_str(&text).unwrap();
    let ci = record["metrics"]["rounds"][0]["wilson"].clone();
    record["metrics"]["rounds"][0]["wilson"] = serde_json::json!([ci[1], ci[0]]);
    tree.write(rel, serde_json::to_string_pretty(&record).unwrap() + "\n");
    let (_, findings) = tree.findings();
    assert!(
        findings.iter().any(|f| f["code"] == "record-invalid"
            && f["message"].as_str().unwrap().contains("bounds reversed")),
        "{findings:#?}"
    );
}

#[test]
fn a_ledger_row_that_does_not_say_what_its_records_say_is_wallclock() {
    let tree = course();
    let ledger = "chapter/wallclock.csv";
    let text = tree.read(ledger);
    let row = text.lines().find(|l| l.starts_with("py-coin,")).unwrap().to_string();
    let fields: Vec<&str> = row.split(',').collect();
    let edited = format!("{},{},9.99,{}", fields[0], fields[1], fields[3..].join(","));
    tree.edit(ledger, &row, &edited);
    let line = tree.line_of(ledger, "py-coin,");
    assert_one(&tree, "wallclock", ledger, line, &["9.99 min", "longest seed", "never by hand"]);
}

#[test]
fn in_a_git_repository_records_must_be_clean_and_from_its_history() {
    let tree = course();
    commit_all(&tree);
    // The fixture's records were measured outside any repository: dirty, commit unknown.
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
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
fn changed_lists_the_measured_chapters_whose_inputs_or_records_differ() {
    let tree = course();
    commit_all(&tree);
    let changed = || {
        let root = tree.root().to_str().unwrap().to_string();
        let out = run(XTASK, &["changed", "--since", "HEAD", "--root", &root], tree.root());
        assert_eq!(out.code, 0, "{out:?}");
        out.stdout.lines().map(str::to_string).collect::<Vec<_>>()
    };
    assert!(changed().is_empty(), "nothing changed");
    tree.edit(&format!("{HELLO}/prose/chapter.md"), "Saying hello", "Saying hi");
    assert!(changed().is_empty(), "prose is not a measured input");
    tree.edit(&format!("{COIN}/coin.py"), "Z95 = 1.959964", "Z95 = 1.96");
    assert_eq!(changed(), vec!["py-coin"]);
    tree.write(&format!("{MEAN}/measured/seed1.json"), "{}\n");
    assert_eq!(changed(), vec!["py-coin", "rs-mean"]);
}

#[test]
fn a_ledger_row_of_a_chapter_whose_meta_is_broken_says_to_fix_the_meta() {
    let tree = course();
    tree.edit(&format!("{COIN}/meta.yaml"), "title: A coin's bias", "title: [broken");
    let (_, findings) = tree.findings();
    let row = findings.iter().find(|f| f["code"] == "wallclock").expect("the row is reported");
    let message = row["message"].as_str().unwrap();
    assert!(message.contains("fix that meta.yaml first"), "{message}");
    assert!(findings.iter().any(|f| f["code"] == "meta-invalid"), "{findings:#?}");
}

/// py-coin with an experiment `many` (ten times the flips), its prose binding it.
fn course_with_experiment() -> Tree {
    let tree = course();
    append(
        &tree,
        &format!("{COIN}/meta.yaml"),
        "experiments:\n  many:\n    args: [\"--flips\", \"4000\"]\n    seeds: [0]\n",
    );
    append(
        &tree,
        &format!("{COIN}/prose/chapter.md"),
        "\nWith ten times the flips: {{ experiments.many.seed0.heads | kn }} heads.\n",
    );
    tree
}

fn measure_experiment(tree: &Tree, extra: &[&str]) -> Output {
    let root = tree.root().to_str().unwrap().to_string();
    let mut args = vec!["measure", "py-coin", "--root", &root, "--experiment", "many"];
    args.extend(extra);
    run(XTASK, &args, tree.root())
}

#[test]
fn an_experiment_is_measured_into_its_own_records_and_bound_in_the_prose() {
    let tree = course_with_experiment();
    let prose = format!("{COIN}/prose/chapter.md");
    // Declared but not measured: the binding says what to run.
    let line = tree.line_of(&prose, "experiments.many");
    let message = assert_one(&tree, "missing-measurement", &prose, line, &["many"]);
    assert!(message.contains("--experiment many"), "{message}");

    let own: Vec<String> =
        (0..3).map(|s| tree.read(&format!("{COIN}/measured/seed{s}.json"))).collect();
    let ledger = tree.read("chapter/wallclock.csv");
    let out = measure_experiment(&tree, &[]);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stdout.contains("measured/many/seed0.json"), "{out:?}");
    for (s, before) in own.iter().enumerate() {
        let now = tree.read(&format!("{COIN}/measured/seed{s}.json"));
        assert_eq!(&now, before, "the chapter's own records are not touched");
    }
    assert_eq!(tree.read("chapter/wallclock.csv"), ledger, "an experiment writes no ledger row");
    let record: serde_json::Value =
        serde_json::from_str(&tree.read(&format!("{COIN}/measured/many/seed0.json"))).unwrap();
    assert_eq!(record["metrics"]["config"]["flips"], 4000);
    let heads = &record["metrics"]["heads"];
    assert!(record["provenance"]["command"].as_str().unwrap().ends_with("--flips 4000"));

    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    let html = tree.read("site/py-coin/index.html");
    assert!(html.contains(&format!("{}/{} heads", heads["k"], heads["n"])), "the bound count");
    assert!(html.contains("Experiment many, seed 0"), "the colophon names the record");
    assert!(tree.read(&format!("{COIN}/chapter.lock")).contains("measured/many/seed0.json"));
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");

    // --verify reruns the experiment and finds the same record.
    let out = measure_experiment(&tree, &["--verify"]);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stdout.contains("verified 1 record(s)"), "{out:?}");
    // The chapter's --verify checks its records, then every experiment's.
    let root = tree.root().to_str().unwrap().to_string();
    let out = run(XTASK, &["measure", "py-coin", "--root", &root, "--verify"], tree.root());
    assert_eq!(out.code, 0, "{out:?}");
    let after = out.stdout.split("experiment many:").collect::<Vec<_>>();
    assert_eq!(after.len(), 2, "{out:?}");
    assert!(after[0].contains("verified 3 record(s)") && after[1].contains("verified 1 record(s)"));
    let record = format!("{COIN}/measured/many/seed0.json");
    let committed = tree.read(&record);
    let k = heads["k"].as_u64().unwrap();
    tree.write(
        &record,
        committed.replacen(&format!("\"k\": {k}"), &format!("\"k\": {}", k + 1), 1),
    );
    let out = run(XTASK, &["measure", "py-coin", "--root", &root, "--verify"], tree.root());
    assert_eq!(out.code, 1, "a changed experiment record fails the chapter's --verify: {out:?}");
    assert!(
        out.stdout.contains(&format!("metrics.heads.k: committed {}, now {k}", k + 1)),
        "{out:?}"
    );
    tree.write(&record, committed);

    // Typing its count by hand is caught like any measured number.
    let typed = format!("Ten times the flips gave {}/{} heads.", heads["k"], heads["n"]);
    let line = append(&tree, &prose, &typed);
    assert_one(&tree, "hand-typed-number", &prose, line, &["experiments.many.seed0.heads"]);
}

#[test]
fn an_experiment_record_goes_stale_with_the_code_and_with_its_args() {
    let tree = course_with_experiment();
    assert_eq!(measure_experiment(&tree, &[]).code, 0);
    assert_eq!(tree.render(&[]).code, 0);
    // A literal edit: every record of the chapter is stale, the experiment's too.
    let rel = format!("{COIN}/coin.py");
    tree.edit(&rel, "Z95 = 1.959964", "Z95 = 1.96");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    let stale: Vec<_> = findings.iter().filter(|f| f["code"] == "stale-measurement").collect();
    assert!(
        stale.iter().any(|f| f["message"].as_str().unwrap().contains("measured/many/seed0.json")),
        "{findings:#?}"
    );
    tree.edit(&rel, "Z95 = 1.96", "Z95 = 1.959964");
    assert_eq!(tree.gate(&[]).code, 0);

    // Other args in meta.yaml than the record ran with.
    tree.edit(&format!("{COIN}/meta.yaml"), "\"4000\"", "\"2000\"");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    let stale: Vec<_> = findings.iter().filter(|f| f["code"] == "stale-measurement").collect();
    assert_eq!(stale.len(), 1, "{findings:#?}");
    let message = stale[0]["message"].as_str().unwrap();
    assert!(message.contains("flips = 4000 (the experiment sets 2000)"), "{message}");
    assert!(!message.contains("measured/seed0.json"), "the chapter's own records are fine");

    // Records of an experiment meta.yaml no longer declares are not silently kept.
    tree.edit(&format!("{COIN}/meta.yaml"), "  many:", "  more:");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    assert!(
        findings.iter().any(|f| f["code"] == "record-invalid"
            && f["message"]
                .as_str()
                .unwrap()
                .contains("experiment `many` that meta.yaml does not declare")),
        "{findings:#?}"
    );
    tree.edit(&format!("{COIN}/meta.yaml"), "  more:", "  many:");

    // A record edited by hand after rendering is no longer the page's.
    tree.edit(&format!("{COIN}/meta.yaml"), "\"2000\"", "\"4000\"");
    let record = format!("{COIN}/measured/many/seed0.json");
    tree.edit(&record, "\"schema\": 1", "\"schema\": 1 ");
    assert_one(&tree, "record-changed", &record, 1, &["measured/many/seed0.json"]);
}

#[test]
fn experiments_measures_every_experiment_and_nothing_else() {
    let tree = course_with_experiment();
    append(
        &tree,
        &format!("{COIN}/meta.yaml"),
        "  fair:\n    args: [\"--bias\", \"0.5\"]\n    seeds: [0, 1]\n",
    );
    let own = tree.read(&format!("{COIN}/measured/seed0.json"));
    let root = tree.root().to_str().unwrap().to_string();
    let out = run(XTASK, &["measure", "py-coin", "--root", &root, "--experiments"], tree.root());
    assert_eq!(out.code, 0, "{out:?}");
    for (name, seed) in [("fair", 0), ("fair", 1), ("many", 0)] {
        let record = tree.read(&format!("{COIN}/measured/{name}/seed{seed}.json"));
        assert!(record.contains(&format!("\"seed\": {seed}")), "{name} seed {seed}");
    }
    assert!(tree.read(&format!("{COIN}/measured/fair/seed1.json")).contains("\"bias\": 0.5"));
    assert_eq!(tree.read(&format!("{COIN}/measured/seed0.json")), own);
    assert_eq!(tree.render(&[]).code, 0);
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");

    // A chapter without experiments has nothing to run.
    let out = run(XTASK, &["measure", "rs-mean", "--root", &root, "--experiments"], tree.root());
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stdout.contains("declares no experiments"), "{out:?}");
}

#[test]
fn experiments_that_cannot_run_are_clear_errors() {
    let tree = course_with_experiment();
    let root = tree.root().to_str().unwrap().to_string();
    let out =
        run(XTASK, &["measure", "py-coin", "--root", &root, "--experiment", "few"], tree.root());
    assert_eq!(out.code, 2, "{out:?}");
    assert!(out.stderr.contains("no experiment `few` (its experiments: many)"), "{out:?}");
    let meta = format!("{COIN}/meta.yaml");
    for (from, to, says) in [
        ("seeds: [0]", "seeds: []", "has no seeds"),
        ("seeds: [0]", "seeds: [1, 1]", "lists seed 1 twice"),
        ("[\"--flips\", \"4000\"]", "[\"--flips\", \"4000\", \"--seed\", \"3\"]", "sets --seed"),
        ("  many:", "  Many:", "must be named with a-z"),
        ("literals: [\"95%\"]", "keep: [many]\nliterals: [\"95%\"]", "has the name of a file"),
    ] {
        let tree = course_with_experiment();
        tree.edit(&meta, from, to);
        // Reported at the experiment's name.
        let line = tree.line_of(&meta, "any:");
        let message = assert_one(&tree, "meta-invalid", &meta, line, &[says]);
        assert!(message.contains(says), "{message}");
    }
}

#[test]
fn stale_records_name_the_one_command_that_reruns_them_all() {
    let tree = course_with_experiment();
    assert_eq!(measure_experiment(&tree, &[]).code, 0);
    assert_eq!(tree.render(&[]).code, 0);
    let rel = format!("{COIN}/coin.py");
    tree.edit(&rel, "Z95 = 1.959964", "Z95 = 1.96");
    let (_, findings) = tree.findings();
    let stale: Vec<&str> = findings
        .iter()
        .filter(|f| f["code"] == "stale-measurement")
        .map(|f| f["message"].as_str().unwrap())
        .collect();
    assert!(!stale.is_empty(), "{findings:#?}");
    for message in &stale {
        assert!(message.contains("`cargo xtask measure py-coin --all`"), "{message}");
    }
    // That command reruns the chapter's seeds and its experiment: nothing is stale after.
    let root = tree.root().to_str().unwrap().to_string();
    let out = run(XTASK, &["measure", "py-coin", "--root", &root, "--all"], tree.root());
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stdout.contains("measured/seed0.json"), "{out:?}");
    assert!(out.stdout.contains("measured/many/seed0.json"), "{out:?}");
    assert_eq!(tree.render(&[]).code, 0);
    let (code, findings) = tree.findings();
    assert_eq!(code, 0, "{findings:#?}");
}

#[test]
fn measure_refuses_uncommitted_inputs_before_any_seed_runs_unless_it_is_a_draft() {
    let tree = course();
    git(&tree, &["init", "-q"]);
    git(&tree, &["add", "-A"]);
    git(&tree, &["commit", "-q", "-m", "course"]);
    let records = format!("{COIN}/measured/seed0.json");
    let before = tree.read(&records);
    let rel = format!("{COIN}/coin.py");
    tree.edit(&rel, "Z95 = 1.959964", "Z95 = 1.96");
    let root = tree.root().to_str().unwrap().to_string();
    let measure = |extra: &[&str]| {
        let mut args = vec!["measure", "py-coin", "--root", root.as_str()];
        args.extend_from_slice(extra);
        run(XTASK, &args, tree.root())
    };
    let out = measure(&[]);
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stderr.contains("uncommitted changes"), "{out:?}");
    assert!(out.stderr.contains(&rel), "names the file: {out:?}");
    assert!(out.stderr.contains("--draft"), "{out:?}");
    assert!(!out.stderr.contains("measuring py-coin"), "no seed ran: {out:?}");
    assert_eq!(tree.read(&records), before);

    // A draft is measured, says so, and the gate reports it until measured from a commit.
    let out = measure(&["--draft"]);
    assert_eq!(out.code, 0, "{out:?}");
    let record: serde_json::Value = serde_json::from_str(&tree.read(&records)).unwrap();
    assert_eq!(record["provenance"]["dirty"], true, "{record}");
    assert_eq!(tree.render(&[]).code, 1, "rendering refuses draft records");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    assert!(
        findings.iter().any(|f| f["code"] == "record-invalid"
            && f["message"].as_str().unwrap().contains("dirty: true")),
        "{findings:#?}"
    );
}

#[test]
fn every_command_says_a_meta_yaml_is_broken_not_that_its_chapter_does_not_exist() {
    let tree = course();
    tree.edit(&format!("{COIN}/meta.yaml"), "title:", "titel:");
    let root = tree.root().to_str().unwrap().to_string();
    for args in [
        vec!["measure", "py-coin", "--root", root.as_str()],
        vec!["measure", "py-coin", "--root", root.as_str(), "--experiments"],
        vec!["measure", "--root", root.as_str()],
        vec!["render-chapter", "--root", root.as_str(), "py-coin"],
        vec!["build-demo", "--root", root.as_str(), "py-coin"],
        vec!["check", "--root", root.as_str()],
    ] {
        let out = run(XTASK, &args, tree.root());
        assert_ne!(out.code, 0, "{args:?}: {out:?}");
        let said = format!("{}{}", out.stdout, out.stderr);
        assert!(said.contains(&format!("{COIN}/meta.yaml:")), "{args:?}: {said}");
        assert!(said.contains("did you mean `title`?"), "{args:?}: {said}");
    }
}
