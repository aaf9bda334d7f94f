//! The code fingerprint is what the compiler read: on `tests/fixtures/measure`, each
//! kind of measured input the build can read is added, measured (the records now include
//! it), changed so that the numbers change, and then proven stale twice: by the gate
//! (`stale-measurement`, naming the input) and by `cargo xtask measure --verify` (the loop
//! no longer reproduces the committed numbers). Each case builds the tiny fixture twice,
//! a few seconds.

use crate::support::{run, Output, Tree, XTASK};

const CH: &str = "chapter/ch-tiny";
const ARTIFACT: &str = "chapter/ch-tiny/tiny.rs";
/// Where tiny.rs seeds its generator: each case adds a salt from the input it tests.
const SEED_LINE: &str = "let mut rng = Lcg::new(config.seed);";

fn xtask(tree: &Tree, args: &[&str]) -> Output {
    let root = tree.root().to_str().unwrap().to_string();
    let mut all: Vec<&str> = args.to_vec();
    all.extend(["--root", root.as_str()]);
    run(XTASK, &all, tree.root())
}

/// Measure and render `tree`, and check the gate is clean: the input is now measured.
fn measure_clean(tree: &Tree) {
    let out = xtask(tree, &["measure", "ch-tiny", "--seeds", "0,1,2"]);
    assert_eq!(out.code, 0, "{out:?}");
    let out = tree.render(&["ch-tiny"]);
    assert_eq!(out.code, 0, "{out:?}");
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "measured, the tree is clean: {gate:?}");
}

/// After `change`, the gate reports stale records naming each of `names`, and
/// `--verify` says the loop gives other numbers.
fn assert_stale_and_verify_agrees(tree: &Tree, names: &[&str]) {
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    let stale: Vec<_> = findings.iter().filter(|f| f["code"] == "stale-measurement").collect();
    assert_eq!(stale.len(), 1, "{findings:#?}");
    let message = stale[0]["message"].as_str().unwrap();
    for name in names {
        assert!(message.contains(name), "the finding names `{name}`: {message}");
    }
    let out = xtask(tree, &["measure", "ch-tiny", "--verify"]);
    assert_eq!(out.code, 1, "--verify must see the numbers move: {out:?}");
    assert!(out.stdout.contains("committed"), "{out:?}");
}

fn salted(tree: &Tree, salt: &str) {
    tree.edit(ARTIFACT, SEED_LINE, &format!("let mut rng = Lcg::new(config.seed + {salt});"));
}

#[test]
fn a_module_file_of_the_artifact() {
    let tree = Tree::fixture("measure");
    tree.edit(ARTIFACT, "use tinycore::", "mod salt;\nuse tinycore::");
    salted(&tree, "salt::SALT");
    tree.write(&format!("{CH}/salt.rs"), "/// Added to every seed.\npub const SALT: u64 = 0;\n");
    // A test-only module is not compiled into the binary: it never makes records stale.
    tree.edit(ARTIFACT, "mod salt;", "mod salt;\n#[cfg(test)]\nmod checks;");
    tree.write(&format!("{CH}/checks.rs"), "#[test]\nfn t() {}\n");
    measure_clean(&tree);
    tree.write(&format!("{CH}/checks.rs"), "#[test]\nfn t() { assert!(true) }\n");
    assert_eq!(tree.gate(&[]).code, 0, "test code is not a measured input");
    tree.edit(&format!("{CH}/salt.rs"), "SALT: u64 = 0", "SALT: u64 = 1");
    assert_stale_and_verify_agrees(&tree, &["`chapter/ch-tiny/salt.rs` changed"]);
}

#[test]
fn a_build_script_of_the_chapter_crate() {
    let tree = Tree::fixture("measure");
    tree.write(
        &format!("{CH}/build.rs"),
        "fn main() {\n    println!(\"cargo:rustc-env=TINY_SALT=0\");\n}\n",
    );
    salted(&tree, "env!(\"TINY_SALT\").parse::<u64>().unwrap()");
    measure_clean(&tree);
    tree.edit(&format!("{CH}/build.rs"), "TINY_SALT=0", "TINY_SALT=3");
    assert_stale_and_verify_agrees(&tree, &["`chapter/ch-tiny/build.rs` changed"]);
}

#[test]
fn a_path_dependency_outside_the_common_crates() {
    let tree = Tree::fixture("measure");
    tree.write(
        "vendor/salty/Cargo.toml",
        "[package]\nname = \"salty\"\nversion = \"0.1.0\"\nedition = \"2021\"\n",
    );
    tree.write("vendor/salty/src/lib.rs", "pub const SALT: u64 = 0;\n");
    tree.edit(
        &format!("{CH}/Cargo.toml"),
        "[dependencies]\n",
        "[dependencies]\nsalty = { path = \"../../vendor/salty\" }\n",
    );
    salted(&tree, "salty::SALT");
    measure_clean(&tree);
    tree.edit("vendor/salty/src/lib.rs", "SALT: u64 = 0", "SALT: u64 = 2");
    assert_stale_and_verify_agrees(&tree, &["`vendor/salty/src/lib.rs` changed"]);
}

#[test]
fn a_data_file_read_with_include_str() {
    let tree = Tree::fixture("measure");
    tree.write(&format!("{CH}/data/salt.txt"), "0\n");
    salted(&tree, "include_str!(\"data/salt.txt\").trim().parse::<u64>().unwrap()");
    measure_clean(&tree);
    tree.write(&format!("{CH}/data/salt.txt"), "5\n");
    assert_stale_and_verify_agrees(&tree, &["`chapter/ch-tiny/data/salt.txt` changed"]);
}

#[test]
fn a_cargo_feature_switched_on() {
    let tree = Tree::fixture("measure");
    let lib = "chapter/common/tinycore/src/lib.rs";
    tree.write(lib, tree.read(lib) + "\n/// Added to every seed.\npub const SALT: u64 = if cfg!(feature = \"salty\") { 7 } else { 0 };\n");
    tree.edit(
        "chapter/common/tinycore/Cargo.toml",
        "[dependencies]",
        "[features]\nsalty = []\n\n[dependencies]",
    );
    salted(&tree, "tinycore::SALT");
    measure_clean(&tree);
    tree.edit(
        &format!("{CH}/Cargo.toml"),
        "tinycore = { path = \"../common/tinycore\" }",
        "tinycore = { path = \"../common/tinycore\", features = [\"salty\"] }",
    );
    assert_stale_and_verify_agrees(&tree, &["`chapter/ch-tiny/Cargo.toml#build` changed"]);
}

#[test]
fn rustflags_in_the_cargo_config() {
    let tree = Tree::fixture("measure");
    salted(&tree, "if cfg!(tiny_salt) { 9 } else { 0 }");
    // The cfg is declared, so rustc's check-cfg lint stays quiet.
    tree.write(
        &format!("{CH}/Cargo.toml"),
        tree.read(&format!("{CH}/Cargo.toml"))
            + "\n[lints.rust]\nunexpected_cfgs = { level = \"allow\" }\n",
    );
    measure_clean(&tree);
    tree.write(
        ".cargo/config.toml",
        "# Tuning.\n[build]\nrustflags = [\"--cfg\", \"tiny_salt\"]\n",
    );
    assert_stale_and_verify_agrees(&tree, &["`.cargo/config.toml#build` is new"]);
    // The environment's flags are refused: the tree would not say what was measured.
    let root = tree.root().to_str().unwrap().to_string();
    let out = std::process::Command::new(XTASK)
        .args(["measure", "ch-tiny", "--verify", "--root", &root])
        .env("RUSTFLAGS", "--cfg tiny_salt")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("RUSTFLAGS is set"), "{out:?}");
}

#[test]
fn a_patch_that_keeps_the_version() {
    let tree = Tree::fixture("measure");
    // A registry dependency the workspace's own build has already downloaded.
    let version = registry_version("libm");
    tree.edit(
        &format!("{CH}/Cargo.toml"),
        "[dependencies]\n",
        &format!("[dependencies]\nlibm = \"={version}\"\n"),
    );
    salted(&tree, "libm::floor(0.5) as u64");
    lockfile(&tree);
    measure_clean(&tree);
    // The same package and version, from other source files.
    tree.write(
        "vendor/libm/Cargo.toml",
        format!("[package]\nname = \"libm\"\nversion = \"{version}\"\nedition = \"2021\"\n"),
    );
    tree.write("vendor/libm/src/lib.rs", "pub fn floor(_x: f64) -> f64 {\n    4.0\n}\n");
    tree.write(
        "Cargo.toml",
        tree.read("Cargo.toml") + "\n[patch.crates-io]\nlibm = { path = \"vendor/libm\" }\n",
    );
    lockfile(&tree);
    assert_stale_and_verify_agrees(
        &tree,
        &["`Cargo.toml#workspace` changed", "`vendor/libm/src/lib.rs` is new", "libm"],
    );
}

#[test]
fn a_changed_source_is_pointed_at_its_first_changed_token() {
    let tree = Tree::fixture("measure");
    let git = |args: &[&str]| crate::support::git(&tree, args);
    git(&["init", "-q"]);
    git(&["add", "-A"]);
    git(&["commit", "-q", "-m", "fixture"]);
    measure_clean(&tree);
    git(&["add", "-A"]);
    git(&["commit", "-q", "-m", "measured"]);
    let lib = "chapter/common/tinycore/src/lib.rs";
    tree.edit(lib, "/// z for a two-sided 95% interval.", "/// z, two-sided.");
    tree.edit(lib, "1.959963985", "1.96");
    let (_, findings) = tree.findings();
    let stale: Vec<_> = findings.iter().filter(|f| f["code"] == "stale-measurement").collect();
    assert_eq!(stale.len(), 1, "{findings:#?}");
    assert_eq!(stale[0]["file"], lib, "{findings:#?}");
    assert_eq!(
        stale[0]["line"],
        tree.line_of(lib, "1.96"),
        "the literal's line, not the comment's"
    );
}

/// The version of `name` in this repository's own Cargo.lock.
fn registry_version(name: &str) -> String {
    let lock = std::fs::read_to_string(crate::support::repo().join("Cargo.lock")).unwrap();
    let at = lock.find(&format!("name = \"{name}\"\n")).unwrap();
    let rest = &lock[at..];
    let v = rest.lines().nth(1).unwrap();
    v.trim_start_matches("version = \"").trim_end_matches('"').to_string()
}

/// Resolve the fixture's lock without the network, from what cargo has cached.
fn lockfile(tree: &Tree) {
    let out = std::process::Command::new(env!("CARGO"))
        .args(["generate-lockfile", "--offline"])
        .current_dir(tree.root())
        .output()
        .unwrap();
    assert!(out.status.success(), "cargo generate-lockfile --offline: {out:?}");
}

/// A path dependency that leaves the repository cannot be fingerprinted: the gate says so
/// at the line of the manifest that lists it.
#[test]
fn a_path_dependency_outside_the_repository_is_reported_at_its_line() {
    let tree = Tree::fixture("measure");
    let manifest = format!("{CH}/Cargo.toml");
    tree.edit(
        &manifest,
        "[dependencies]\n",
        "[dependencies]\nfaraway = { path = \"../../../../faraway\" }\n",
    );
    let gate = tree.gate(&["--format", "json"]);
    assert_eq!(gate.code, 1, "{gate:?}");
    let report: serde_json::Value = serde_json::from_str(&gate.stdout).unwrap();
    let line = tree.line_of(&manifest, "faraway = ");
    let found = report["findings"].as_array().unwrap().iter().any(|f| {
        f["code"] == "code-unreadable"
            && f["file"] == manifest.as_str()
            && f["line"] == line
            && f["message"].as_str().unwrap().contains("`faraway` lies outside the repository")
    });
    assert!(found, "{}", gate.stdout);
}
