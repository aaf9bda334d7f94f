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

const DICE: &str = "chapter/ch-dice";

/// The measured Python fixture, after checking that Python is here to run it: a test
/// that needs Python fails saying so, never passes without it.
fn dice() -> Tree {
    let ok = std::process::Command::new("python3")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(ok, "this test runs Python: install python3 (on PATH) to run it");
    Tree::fixture("pyshared")
}

fn root_of(tree: &Tree) -> String {
    tree.root().to_str().unwrap().to_string()
}

/// The one stale-measurement finding of the gate on `tree`: its message.
fn stale(tree: &Tree) -> String {
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    let stale = with_code(&findings, "stale-measurement");
    assert_eq!(stale.len(), 1, "{findings:#?}");
    stale[0]["message"].as_str().unwrap().to_string()
}

#[test]
fn the_python_fixture_is_clean_and_its_records_name_what_the_run_read() {
    let tree = dice();
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
    let record: serde_json::Value =
        serde_json::from_str(&tree.read(&format!("{DICE}/measured/seed0.json"))).unwrap();
    let files = record["provenance"]["code"]["files"].as_object().unwrap();
    for file in [
        "chapter/ch-dice/dice.py",
        "chapter/ch-dice/warmup.py",
        "chapter/common/__init__.py",
        "chapter/common/stats.py",
        "chapter/common/faces.json",
    ] {
        assert!(files.contains_key(file), "{file} in {files:#?}");
    }
    let deps = &record["provenance"]["code"]["dependencies"];
    assert!(deps["python"].as_str().is_some_and(|v| v.starts_with("3.")), "{deps}");
}

#[test]
fn a_shared_helper_outside_the_chapter_is_fingerprinted() {
    let tree = dice();
    tree.edit("chapter/common/stats.py", "Z95 = 1.959964", "Z95 = 1.96");
    let message = stale(&tree);
    assert!(message.contains("`chapter/common/stats.py` changed"), "{message}");
    // A comment is not code.
    let tree = dice();
    tree.edit("chapter/common/stats.py", "# The Wilson", "# The Wilson (1927)");
    assert_eq!(tree.gate(&[]).code, 0);
}

#[test]
fn a_shadowing_local_module_is_fingerprinted() {
    let tree = dice();
    tree.write(
        &format!("{DICE}/json.py"),
        "def load(f):\n    return {\"faces\": 6, \"target\": 1}\n",
    );
    let message = stale(&tree);
    assert!(message.contains("`chapter/ch-dice/json.py` is new"), "{message}");
}

#[test]
fn a_second_script_and_a_data_file_the_run_opened_are_fingerprinted() {
    // warmup.py is run with runpy and faces.json opened: no import names them.
    for (file, from, to) in [
        (format!("{DICE}/warmup.py"), "DISCARD = 3", "DISCARD = 4"),
        ("chapter/common/faces.json".to_string(), "\"target\": 6", "\"target\": 1"),
    ] {
        let tree = dice();
        tree.edit(&file, from, to);
        let message = stale(&tree);
        assert!(message.contains(&format!("`{file}` changed")), "{message}");
    }
}

#[test]
fn changed_and_verify_see_what_the_run_read() {
    let tree = dice();
    commit_all_at(&tree, "");
    let root = root_of(&tree);
    let changed = || {
        let out = run(XTASK, &["changed", "--since", "HEAD", "--root", &root], tree.root());
        assert_eq!(out.code, 0, "{out:?}");
        out.stdout.lines().map(str::to_string).collect::<Vec<_>>()
    };
    assert!(changed().is_empty());
    tree.edit(&format!("{DICE}/warmup.py"), "DISCARD = 3", "DISCARD = 5");
    assert_eq!(changed(), vec!["ch-dice"], "a file only the run opened");
    let out = run(
        XTASK,
        &["measure", "ch-dice", "--root", &root, "--seeds", "0", "--verify"],
        tree.root(),
    );
    assert_eq!(out.code, 1, "{out:?}");
    let all = format!("{}{}", out.stdout, out.stderr);
    assert!(all.contains("provenance.code.files.chapter/ch-dice/warmup.py"), "{all}");
}

#[test]
fn verify_reproduces_the_python_fixture() {
    let tree = dice();
    let root = root_of(&tree);
    let out = run(XTASK, &["measure", "ch-dice", "--root", &root, "--verify"], tree.root());
    assert_eq!(out.code, 0, "{out:?}");
}

#[test]
fn a_docstring_is_code_for_the_fingerprint() {
    let tree = dice();
    tree.edit(
        &format!("{DICE}/dice.py"),
        "\"\"\"Roll a die many times",
        "\"\"\"Roll a fair die many times",
    );
    let message = stale(&tree);
    assert!(message.contains("`chapter/ch-dice/dice.py` changed"), "{message}");
}

#[test]
fn compiled_python_in_the_tree_is_refused() {
    for rel in [
        format!("{DICE}/__pycache__/stats.cpython-311.pyc"),
        "chapter/common/stats.pyc".to_string(),
    ] {
        let tree = dice();
        tree.write(&rel, b"\x00not really bytecode");
        let (code, findings) = tree.findings();
        assert_eq!(code, 1, "{findings:#?}");
        let found = with_code(&findings, "bytecode-in-tree");
        assert_eq!(found.len(), 1, "{rel}: {findings:#?}");
        let root = root_of(&tree);
        let out = run(XTASK, &["measure", "ch-dice", "--root", &root, "--seeds", "0"], tree.root());
        assert_eq!(out.code, 2, "{out:?}");
        assert!(out.stderr.contains("compiled Python"), "{out:?}");
        assert_eq!(
            tree.read(&format!("{DICE}/measured/seed0.json")),
            std::fs::read_to_string(fixture_dir("pyshared").join(DICE).join("measured/seed0.json"))
                .unwrap(),
            "nothing written"
        );
    }
}

#[test]
fn an_import_that_resolves_to_nothing_is_a_finding() {
    let tree = dice();
    let artifact = format!("{DICE}/dice.py");
    tree.edit(
        &artifact,
        "import runpy\n",
        "import runpy\nimport nosuch_package_zq\nimport setuptools\n",
    );
    let line = tree.line_of(&artifact, "import nosuch_package_zq");
    let (_, findings) = tree.findings();
    let unresolved = with_code(&findings, "import-unresolved");
    assert_eq!(unresolved.len(), 1, "setuptools is installed, the other is not: {findings:#?}");
    assert_eq!(unresolved[0]["file"], artifact.as_str());
    assert_eq!(unresolved[0]["line"], line);
    assert!(unresolved[0]["message"].as_str().unwrap().contains("nosuch_package_zq"));
    // A relative import of no file, in a shared helper.
    let tree = dice();
    tree.edit("chapter/common/stats.py", "import math\n", "import math\nfrom .gone import x\n");
    let (_, findings) = tree.findings();
    let unresolved = with_code(&findings, "import-unresolved");
    assert_eq!(unresolved.len(), 1, "{findings:#?}");
    assert_eq!(unresolved[0]["file"], "chapter/common/stats.py");
}

#[test]
fn a_record_measured_with_other_versions_than_declared_is_stale() {
    let tree = dice();
    let meta = format!("{DICE}/meta.yaml");
    tree.write(&meta, format!("{}  versions:\n    python: \"2.7\"\n", tree.read(&meta)));
    let message = stale(&tree);
    assert!(message.contains("declares python 2.7"), "{message}");
    let tree = dice();
    let version = {
        let record: serde_json::Value =
            serde_json::from_str(&tree.read(&format!("{DICE}/measured/seed0.json"))).unwrap();
        record["provenance"]["code"]["dependencies"]["python"].as_str().unwrap().to_string()
    };
    let minor: String = version.split('.').take(2).collect::<Vec<_>>().join(".");
    tree.write(&meta, format!("{}  versions:\n    python: \"{minor}\"\n", tree.read(&meta)));
    assert_eq!(tree.gate(&[]).code, 0, "{minor} is {version}'s prefix");
}

#[test]
fn sources_may_name_files_anywhere_in_the_repository_but_not_outside() {
    let tree = dice();
    let meta = format!("{DICE}/meta.yaml");
    tree.edit(&meta, "\"../common/faces.json\"]", "\"../../../outside.json\"]");
    let (_, findings) = tree.findings();
    assert!(
        findings.iter().any(|f| f["code"] == "code-unreadable"
            && f["message"].as_str().unwrap().contains("leaves the repository")),
        "{findings:#?}"
    );
}

#[cfg(unix)]
#[test]
fn a_symlinked_source_is_hashed_by_its_target() {
    let tree = dice();
    let meta = format!("{DICE}/meta.yaml");
    tree.edit(&meta, "\"../common/faces.json\"]", "\"../common/faces.json\", \"extra/*.txt\"]");
    tree.write("chapter/common/notes.txt", "one\n");
    std::fs::create_dir_all(tree.path(&format!("{DICE}/extra"))).unwrap();
    std::os::unix::fs::symlink("../../common/notes.txt", tree.path(&format!("{DICE}/extra/n.txt")))
        .unwrap();
    let message = stale(&tree);
    assert!(message.contains("`chapter/ch-dice/extra/n.txt` is new"), "{message}");
}

/// Run `bin ARGS` in `tree` with `PYTHONPATH` set to `path`.
fn run_with_path(bin: &str, args: &[&str], tree: &Tree, path: &std::path::Path) -> Output {
    let out = std::process::Command::new(bin)
        .args(args)
        .current_dir(tree.root())
        .env("PYTHONPATH", path)
        .output()
        .unwrap();
    Output {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

#[test]
fn an_installed_package_the_sources_import_is_recorded_with_its_version() {
    let tree = dice();
    // An installed distribution of our own, outside the repository.
    let env = tempfile::tempdir().unwrap();
    let site = env.path().join("site-packages");
    std::fs::create_dir_all(site.join("zqdice")).unwrap();
    std::fs::create_dir_all(site.join("zqdice-1.2.3.dist-info")).unwrap();
    std::fs::write(site.join("zqdice/__init__.py"), "BONUS = 0\n").unwrap();
    std::fs::write(
        site.join("zqdice-1.2.3.dist-info/METADATA"),
        "Metadata-Version: 2.1\nName: zqdice\nVersion: 1.2.3\n",
    )
    .unwrap();
    std::fs::write(site.join("zqdice-1.2.3.dist-info/top_level.txt"), "zqdice\n").unwrap();
    let artifact = format!("{DICE}/dice.py");
    tree.edit(&artifact, "import runpy\n", "import runpy\nimport zqdice\n");
    let root = root_of(&tree);

    // Not installed for the gate's Python: a finding at the import.
    let (_, findings) = tree.findings();
    let unresolved = with_code(&findings, "import-unresolved");
    assert_eq!(unresolved.len(), 1, "{findings:#?}");
    assert_eq!(unresolved[0]["line"], tree.line_of(&artifact, "import zqdice"));

    // Installed: measured, its version in every record, and the gate is clean.
    let out = run_with_path(XTASK, &["measure", "ch-dice", "--root", &root], &tree, &site);
    assert_eq!(out.code, 0, "{out:?}");
    let record: serde_json::Value =
        serde_json::from_str(&tree.read(&format!("{DICE}/measured/seed1.json"))).unwrap();
    assert_eq!(record["provenance"]["code"]["dependencies"]["zqdice"], "1.2.3", "{record:#}");
    let files = record["provenance"]["code"]["files"].as_object().unwrap();
    assert!(files.keys().all(|f| !f.contains("zqdice")), "an installed package is not hashed");
    let out = run_with_path(
        XTASK,
        &["render-chapter", "--root", &root, "--out", &format!("{root}/site")],
        &tree,
        &site,
    );
    assert_eq!(out.code, 0, "{out:?}");
    let gate = run_with_path(GATE, &["--root", &root], &tree, &site);
    assert_eq!(gate.code, 0, "{gate:?}");

    // A chapter that declares another version: the records are stale.
    let meta = format!("{DICE}/meta.yaml");
    tree.write(&meta, format!("{}  versions:\n    zqdice: \"1.2.4\"\n", tree.read(&meta)));
    let gate = run_with_path(GATE, &["--root", &root], &tree, &site);
    assert_eq!(gate.code, 1, "{gate:?}");
    assert!(
        gate.stdout.contains(
            "measured with zqdice 1.2.3, and meta.yaml's `measure.versions` declares zqdice 1.2.4"
        ),
        "{}",
        gate.stdout
    );
}

#[test]
fn a_python_run_that_switches_the_hook_off_is_refused() {
    let tree = dice();
    let meta = format!("{DICE}/meta.yaml");
    tree.edit(&meta, "[\"python3\", \"dice.py\"", "[\"python3\", \"-I\", \"dice.py\"");
    let before = tree.read(&format!("{DICE}/measured/seed0.json"));
    let root = root_of(&tree);
    let out = run(XTASK, &["measure", "ch-dice", "--root", &root, "--seeds", "0"], tree.root());
    assert_eq!(out.code, 2, "{out:?}");
    assert!(out.stderr.contains("no Python process of it reported what it read"), "{out:?}");
    assert_eq!(tree.read(&format!("{DICE}/measured/seed0.json")), before, "nothing written");
}

#[test]
fn measuring_a_course_in_a_subdirectory_of_a_repository_records_its_commit_clean() {
    let tree = dice();
    let course = "courses/dice";
    let inner = Tree::empty();
    copy_tree(tree.root(), inner.path(course).as_path());
    inner.write("README.md", "a monorepo\n");
    commit_all_at(&inner, "");
    let root = inner.path(course);
    let root = root.to_str().unwrap();
    let out = run(XTASK, &["measure", "ch-dice", "--root", root], inner.root());
    assert_eq!(out.code, 0, "{out:?}");
    let record: serde_json::Value =
        serde_json::from_str(&inner.read(&format!("{course}/{DICE}/measured/seed0.json"))).unwrap();
    assert_eq!(record["provenance"]["dirty"], false, "{record:#}");
    assert_ne!(record["provenance"]["commit"], "unknown");
    let out = run(
        XTASK,
        &["render-chapter", "--root", root, "--out", &format!("{root}/../site")],
        inner.root(),
    );
    assert_eq!(out.code, 0, "{out:?}");
    let gate = run(GATE, &["--root", root], inner.root());
    assert_eq!(gate.code, 0, "a commit of the enclosing repository's history: {gate:?}");
}

#[test]
fn a_panel_of_a_file_only_the_run_read_is_measured_code() {
    let tree = dice();
    let warmup = format!("{DICE}/warmup.py");
    tree.edit(
        &warmup,
        "DISCARD = 3\n",
        "# --- region: discard ---\nDISCARD = 3\n# --- endregion ---\n",
    );
    let prose = format!("{DICE}/prose/chapter.md");
    append(&tree, &prose, "```\n[include-by-region: warmup.py#discard]\n```");
    // The region's markers are comments: the records stay valid; the panel is new.
    let (_, findings) = tree.findings();
    assert!(with_code(&findings, "panel-not-measured").is_empty(), "{findings:#?}");
    assert!(with_code(&findings, "stale-measurement").is_empty(), "{findings:#?}");
}

#[test]
fn a_file_the_run_writes_and_reads_back_is_its_output_not_an_input() {
    let tree = dice();
    let artifact = format!("{DICE}/dice.py");
    tree.edit(
        &artifact,
        "    sixes = roll(",
        "    (HERE / \"cache.txt\").write_text(\"warm\")\n    assert (HERE / \"cache.txt\").read_text() == \"warm\"\n    sixes = roll(",
    );
    let root = root_of(&tree);
    let out = run(XTASK, &["measure", "ch-dice", "--root", &root, "--seeds", "0,1,2"], tree.root());
    assert_eq!(out.code, 0, "{out:?}");
    let record: serde_json::Value =
        serde_json::from_str(&tree.read(&format!("{DICE}/measured/seed0.json"))).unwrap();
    let files = record["provenance"]["code"]["files"].as_object().unwrap();
    assert!(!files.contains_key("chapter/ch-dice/cache.txt"), "{files:#?}");
    assert!(files.contains_key("chapter/ch-dice/warmup.py"), "{files:#?}");
    // A checkout without the cache: the records still stand.
    std::fs::remove_file(tree.path(&format!("{DICE}/cache.txt"))).unwrap();
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
}
