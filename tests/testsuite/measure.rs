//! `cargo xtask measure` on `tests/fixtures/measure`: it builds the fixture's tiny artifact
//! (about a second), runs it per seed, and writes records and the ledger row, or with
//! `--verify` compares; a failed or killed run writes nothing.
//!
//! The real chapter's run takes minutes; it is behind `#[ignore]`:
//! `cargo test -p chapterkit --test testsuite -- --ignored measure::the_real_chapter`.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

use crate::shard::{record_files, without_minutes, without_times};
use crate::support::{repo, run, Output, Tree, XTASK};

const MEASURED: &str = "chapter/ch-tiny/measured";
const LEDGER: &str = "chapter/wallclock.csv";

fn measure(tree: &Tree, args: &[&str]) -> Output {
    let root = tree.root().to_str().unwrap().to_string();
    let mut all = vec!["measure", "ch-tiny", "--root", root.as_str()];
    all.extend_from_slice(args);
    run(XTASK, &all, tree.root())
}

/// Every file of the measured records and the ledger, with its bytes.
fn snapshot(tree: &Tree) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(tree.path(MEASURED))
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap())
        })
        .collect();
    files.push((LEDGER.to_string(), std::fs::read(tree.path(LEDGER)).unwrap()));
    files.sort();
    files
}

fn metrics(tree: &Tree, seed: u64) -> serde_json::Value {
    let text = tree.read(&format!("{MEASURED}/seed{seed}.json"));
    serde_json::from_str::<serde_json::Value>(&text).unwrap()["metrics"].clone()
}

#[test]
fn measure_writes_records_and_one_ledger_row_per_tier() {
    let tree = Tree::fixture("measure");
    let committed: Vec<serde_json::Value> = (0..3).map(|s| metrics(&tree, s)).collect();
    std::fs::remove_dir_all(tree.path(MEASURED)).unwrap();
    let ledger_before = tree.read(LEDGER);

    let out = measure(&tree, &["--seeds", "0,1,2", "--jobs", "2", "--tier", "test-tier"]);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stderr.contains("seed 2: done"), "progress on stderr: {out:?}");
    assert!(out.stdout.contains("cargo xtask render-chapter ch-tiny"), "{out:?}");
    for seed in 0..3 {
        // Same seed, same machine class: the same numbers as the committed records.
        assert_eq!(metrics(&tree, seed), committed[seed as usize], "seed {seed}");
        let text = tree.read(&format!("{MEASURED}/seed{seed}.json"));
        assert!(text.ends_with("}\n"), "a trailing newline");
        let record: serde_json::Value = serde_json::from_str(&text).unwrap();
        let at = |key: &str| text.find(&format!("\n  \"{key}\": ")).unwrap_or(usize::MAX);
        let order: Vec<usize> =
            ["schema", "chapter", "seed", "metrics", "provenance"].map(at).to_vec();
        assert!(order.windows(2).all(|w| w[0] < w[1]), "stable key order: {text}");
        let p = &record["provenance"];
        for key in ["command", "rustc", "target", "cpu", "date", "commit"] {
            assert!(!p[key].as_str().unwrap().is_empty(), "provenance.{key}");
        }
        assert!(p["cores"].as_u64().unwrap() >= 1);
        assert!(p["wall_seconds"].as_f64().unwrap() > 0.0);
        assert!(p["code"]["files"]["chapter/common/tinycore/src/lib.rs"].is_string(), "{p}");
        assert!(p["code"]["regions"]["loop"].is_string(), "{p}");
        assert_eq!(p["code"]["dependencies"]["tinycore"], "0.1.0");
        assert!(p["command"].as_str().unwrap().ends_with(&format!("--seed {seed}")), "{p}");
    }
    // A row for the new tier, the other rows as they were.
    let ledger = tree.read(LEDGER);
    assert!(ledger.starts_with(&ledger_before), "{ledger}");
    assert_eq!(ledger.lines().filter(|l| l.starts_with("ch-tiny,test-tier,")).count(), 1);
    assert!(ledger.lines().last().unwrap().ends_with(",MEASURED"), "{ledger}");
    // Again: the row is updated, never duplicated.
    assert_eq!(measure(&tree, &["--seeds", "0,1,2", "--tier", "test-tier"]).code, 0);
    let again = tree.read(LEDGER);
    assert_eq!(again.lines().count(), ledger.lines().count(), "{again}");
    // Records changed (dates, wall times): re-render and the gate is green.
    assert_eq!(tree.render(&[]).code, 0);
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
}

#[test]
fn verify_compares_field_by_field_and_writes_nothing() {
    let tree = Tree::fixture("measure");
    let before = snapshot(&tree);
    let out = measure(&tree, &["--verify"]);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stdout.contains("verified 3 record(s)"), "{out:?}");
    assert_eq!(snapshot(&tree), before, "--verify writes nothing");

    // A committed number that the loop does not reproduce.
    let path = format!("{MEASURED}/seed1.json");
    let mut record: serde_json::Value = serde_json::from_str(&tree.read(&path)).unwrap();
    let k = record["metrics"]["rounds"][1]["k"].as_u64().unwrap();
    record["metrics"]["rounds"][1]["k"] = (k + 1).into();
    tree.write(&path, serde_json::to_string_pretty(&record).unwrap() + "\n");
    let before = snapshot(&tree);
    let out = measure(&tree, &["--verify"]);
    assert_eq!(out.code, 1, "{out:?}");
    let line = format!("seed1: metrics.rounds[1].k: committed {}, now {k}", k + 1);
    assert!(out.stdout.contains(&line), "the diff names the field: {out:?}");
    assert_eq!(snapshot(&tree), before);
}

#[test]
fn a_killed_run_leaves_the_committed_records_byte_identical() {
    let tree = Tree::fixture("measure");
    let before = snapshot(&tree);
    let root = tree.root().to_str().unwrap().to_string();
    let mut child = Command::new(XTASK)
        .args([
            "measure",
            "ch-tiny",
            "--root",
            &root,
            "--seeds",
            "0,1",
            "--jobs",
            "1",
            "--",
            "--sleep-ms",
            "60000",
        ])
        .current_dir(tree.root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut seen = String::new();
    let pid = loop {
        let mut line = String::new();
        assert!(stderr.read_line(&mut line).unwrap() > 0, "measure ended early: {seen}");
        seen.push_str(&line);
        if let Some(rest) = line.split("started (pid ").nth(1) {
            break rest.split(',').next().unwrap().to_string();
        }
    };
    let killed = Command::new("kill").args(["-KILL", &pid]).status().unwrap();
    assert!(killed.success());
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut rest).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(1), "{seen}{rest}");
    assert!(rest.contains("seed 0 failed (killed by signal 9); nothing was written"), "{rest}");
    assert_eq!(snapshot(&tree), before, "the committed records and ledger are untouched");
}

#[test]
fn a_failing_run_writes_nothing_and_shows_its_stderr() {
    let tree = Tree::fixture("measure");
    let before = snapshot(&tree);
    let out = measure(&tree, &["--seeds", "0", "--", "--fail"]);
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stderr.contains("seed 0 failed (exit code 2)"), "{out:?}");
    assert!(out.stderr.contains("asked to fail (--fail)"), "the run's own stderr: {out:?}");
    assert_eq!(snapshot(&tree), before);
}

#[test]
fn measure_refuses_what_it_cannot_measure() {
    let tree = Tree::fixture("measure");
    let root = tree.root().to_str().unwrap();
    let out = run(XTASK, &["measure", "ch-nope", "--root", root], tree.root());
    assert_eq!(out.code, 2, "{out:?}");
    assert!(out.stderr.contains("ch-nope") && out.stderr.contains("ch-tiny"), "{out:?}");
    let out = run(XTASK, &["measure", "--root", root, "--seeds", "1,1"], tree.root());
    assert_eq!(out.code, 2, "{out:?}");
    assert!(out.stderr.contains("twice"), "{out:?}");
    let basic = Tree::fixture("basic");
    let root = basic.root().to_str().unwrap();
    let out = run(XTASK, &["measure", "ch-demo", "--root", root], basic.root());
    assert_eq!(out.code, 2, "{out:?}");
    assert!(out.stderr.contains("has no Cargo.toml"), "{out:?}");
}

/// The real chapter, every default seed, compared with its committed records. It takes
/// minutes: `cargo test -p chapterkit --test testsuite -- --ignored measure::the_real_chapter`.
#[test]
#[ignore]
fn the_real_chapter_reproduces_its_committed_records() {
    let root = repo().to_str().unwrap();
    let out = run(XTASK, &["measure", "ch4.2-corrections", "--root", root, "--verify"], repo());
    assert_eq!(out.code, 0, "{out:?}");
}

/// Two checkouts of one tree measured at once, by two processes, through one
/// `CARGO_TARGET_DIR`. Cargo names a path package's compiled units by their path relative
/// to the workspace, so the two checkouts share units, and cargo rewrites the dep-info
/// beside the shared binary (`release/tiny.d`) with the paths of whichever built last:
/// each run must still record what its own build read, as a run alone records it.
#[test]
fn two_checkouts_measured_at_once_through_one_target_dir_record_what_their_build_read() {
    let started = std::time::Instant::now();
    let args = ["--seeds", "0,1,2", "--jobs", "2", "--tier", "test-tier"];
    let measure_in = |tree: &Tree, target: &std::path::Path| {
        let root = tree.root().to_str().unwrap().to_string();
        Command::new(XTASK)
            .args(["measure", "ch-tiny", "--root", &root])
            .args(args)
            .env("CARGO_TARGET_DIR", target)
            .current_dir(tree.root())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let finish = |child: std::process::Child| {
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(0), "{stderr}");
    };

    let alone = Tree::fixture("measure");
    let own_target = tempfile::tempdir().unwrap();
    finish(measure_in(&alone, own_target.path()));

    let (a, b) = (Tree::fixture("measure"), Tree::fixture("measure"));
    let shared = tempfile::tempdir().unwrap();
    let (first, second) = (measure_in(&a, shared.path()), measure_in(&b, shared.path()));
    finish(first);
    finish(second);

    let expected = record_files(&alone);
    for tree in [&a, &b] {
        let got = record_files(tree);
        for (name, text) in &got {
            let record: serde_json::Value = serde_json::from_str(text).unwrap();
            let files = record["provenance"]["code"]["files"].as_object().unwrap();
            for (file, hash) in files {
                assert_ne!(hash, "not read by the build", "{name}: {file} was read by the build");
            }
            assert_eq!(without_times(text), without_times(&expected[name]), "{name}");
        }
        assert_eq!(got.len(), expected.len());
        assert_eq!(without_minutes(&tree.read(LEDGER)), without_minutes(&alone.read(LEDGER)));
    }
    eprintln!("two checkouts at once, and one alone: {:.1} s", started.elapsed().as_secs_f64());
}

/// The record says what the build read, from the dep-info rustc wrote for each unit: a
/// module behind a `cfg` that is off is walked but not read, and is listed as such; the
/// path dependency's library is read and hashed.
#[test]
fn a_module_behind_a_cfg_that_is_off_is_recorded_as_not_read() {
    let tree = Tree::fixture("measure");
    tree.edit(
        "chapter/ch-tiny/tiny.rs",
        "use std::path::PathBuf;",
        "#[cfg(any())]\nmod never;\nuse std::path::PathBuf;",
    );
    tree.write("chapter/ch-tiny/never.rs", "pub fn f() {}\n");
    let shard = tempfile::tempdir().unwrap();
    let dir = shard.path().join("s");
    let out = measure(&tree, &["--seeds", "0", "--records-out", dir.to_str().unwrap()]);
    assert_eq!(out.code, 0, "{out:?}");
    let text = std::fs::read_to_string(dir.join("ch-tiny/seed0.json")).unwrap();
    let record: serde_json::Value = serde_json::from_str(&text).unwrap();
    let files = &record["provenance"]["code"]["files"];
    assert_eq!(files["chapter/ch-tiny/never.rs"], "not read by the build", "{files}");
    let lib = files["chapter/common/tinycore/src/lib.rs"].as_str().unwrap();
    assert_eq!(lib.len(), 64, "hashed: {files}");
}

/// Two checkouts of different code measured one after the other through one
/// `CARGO_TARGET_DIR`, the second edited before the first was built (so its sources are
/// older than the first build): each records the numbers of its own code, as it does
/// measured alone. (Sharing units, cargo judged the second's fresh by file times and
/// handed it the first's binary.)
#[test]
fn checkouts_of_different_code_through_one_target_dir_each_measure_their_own_code() {
    let args = ["--seeds", "0", "--tier", "test-tier"];
    let measure_in = |tree: &Tree, target: &std::path::Path| {
        let root = tree.root().to_str().unwrap().to_string();
        let out = Command::new(XTASK)
            .args(["measure", "ch-tiny", "--root", &root])
            .args(args)
            .env("CARGO_TARGET_DIR", target)
            .current_dir(tree.root())
            .stdin(Stdio::null())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    };
    let salted = |tree: &Tree| {
        let artifact = "chapter/ch-tiny/tiny.rs";
        tree.edit(artifact, "Lcg::new(config.seed);", "Lcg::new(config.seed + 17);");
    };
    let (a, b) = (Tree::fixture("measure"), Tree::fixture("measure"));
    salted(&b);
    let alone = Tree::fixture("measure");
    salted(&alone);
    let own_target = tempfile::tempdir().unwrap();
    measure_in(&alone, own_target.path());

    let shared = tempfile::tempdir().unwrap();
    measure_in(&a, shared.path());
    measure_in(&b, shared.path());
    let metrics = |tree: &Tree| {
        let record: serde_json::Value =
            serde_json::from_str(&tree.read("chapter/ch-tiny/measured/seed0.json")).unwrap();
        record["metrics"].clone()
    };
    assert_ne!(metrics(&a), metrics(&b), "the two checkouts' code gives other numbers");
    assert_eq!(metrics(&b), metrics(&alone), "the second checkout ran its own code");
}
