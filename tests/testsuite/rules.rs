//! The course's rules (`rules:` in chapter/course.yaml): line caps, forbidden imports,
//! draft residue, warnings against errors, and the real chapter under the course's
//! doctrine.

use serde_json::Value;

use crate::support::{assert_one, Tree, CH, REAL};

const DEMO: &str = "chapter/ch-demo/demo.rs";
const HELPER: &str = "chapter/common/helper.py";
const PROSE: &str = "chapter/ch-demo/prose/chapter.md";
const META: &str = "chapter/ch-demo/meta.yaml";
const COURSE: &str = "chapter/course.yaml";

const FORBID: &str = "rules:\n  forbidden_imports: [hydra, omegaconf, pytorch_lightning, stable_baselines3, gym, gymnasium, transformers]\n";

/// Append `text` to `rel` (outside every region, so the lock stays valid).
fn append(tree: &Tree, rel: &str, text: &str) {
    let mut all = tree.read(rel);
    all.push_str(text);
    tree.write(rel, all);
}

/// The findings with `code`, as (file, line, message).
fn with_code(findings: &[Value], code: &str) -> Vec<(String, u64, String)> {
    findings
        .iter()
        .filter(|f| f["code"] == code)
        .map(|f| {
            (
                f["file"].as_str().unwrap().to_string(),
                f["line"].as_u64().unwrap(),
                f["message"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// The module a `forbidden-import` message names (it starts with it in backticks).
fn module_of(message: &str) -> &str {
    message.strip_prefix('`').and_then(|m| m.split('`').next()).unwrap()
}

fn lines_of(tree: &Tree, rel: &str) -> usize {
    tree.read(rel).lines().count()
}

#[test]
fn without_declared_rules_nothing_is_enforced() {
    let tree = Tree::fixture("basic");
    append(&tree, HELPER, "import gym\n# DRAFT - not publishable\n");
    append(&tree, PROSE, "\nDRAFT: BC reaches [measured].\n");
    let (code, findings) = tree.findings();
    assert_eq!((code, findings.len()), (0, 0), "{findings:#?}");
    tree.write(
        COURSE,
        "title: A course without rules\nparts:\n  - title: One\n    chapters: [ch-demo]\n",
    );
    let (code, findings) = tree.findings();
    assert_eq!((code, findings.len()), (0, 0), "{findings:#?}");
}

#[test]
fn hard_line_cap_fails_at_the_first_line_past_it() {
    let tree = Tree::fixture("basic");
    let n = lines_of(&tree, DEMO);
    // At the cap is allowed.
    tree.write(COURSE, format!("rules:\n  line_cap:\n    hard: {n}\n"));
    assert_eq!(tree.gate(&[]).code, 0);
    tree.write(COURSE, format!("rules:\n  line_cap:\n    hard: {}\n", n - 1));
    let message = assert_one(
        &tree,
        "line-cap",
        DEMO,
        n,
        &["demo.rs", &format!("{n} lines"), &format!("hard cap of {}", n - 1)],
    );
    assert!(message.contains("rules.line_cap.hard"), "{message}");
    // Rendering refuses exactly what the gate reports.
    let out = tree.render(&[]);
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stderr.contains(&format!("{DEMO}:{n}: error[line-cap]")), "{}", out.stderr);
}

#[test]
fn soft_line_cap_warns_in_every_format_and_passes() {
    let tree = Tree::fixture("basic");
    let n = lines_of(&tree, DEMO);
    let soft = n - 3;
    tree.write(COURSE, format!("rules:\n  line_cap: {{hard: {}, soft: {soft}}}\n", n + 10));
    let line = soft + 1;

    let human = tree.gate(&[]);
    assert_eq!(human.code, 0, "{human:?}");
    let expected = format!("{DEMO}:{line}: warning[line-cap-soft]: `demo.rs` has {n} lines");
    assert!(human.stdout.lines().any(|l| l.starts_with(&expected)), "{}", human.stdout);
    assert!(
        human.stdout.contains("checked 1 chapter: no drift and 1 warning(s)"),
        "{}",
        human.stdout
    );

    let github = tree.gate(&["--format", "github"]);
    assert_eq!(github.code, 0, "{github:?}");
    let expected =
        format!("::warning file={DEMO},line={line},title=line-cap-soft::`demo.rs` has {n} lines");
    assert!(github.stdout.lines().any(|l| l.starts_with(&expected)), "{}", github.stdout);
    assert!(!github.stdout.contains("::error"), "{}", github.stdout);

    let (code, findings) = tree.findings();
    assert_eq!((code, findings.len()), (0, 1), "{findings:#?}");
    assert_eq!(findings[0]["severity"], "warning");
    assert_eq!(findings[0]["code"], "line-cap-soft");
    assert_eq!(findings[0]["line"], line);

    // A warning does not stop rendering; it is shown.
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stderr.contains("warning[line-cap-soft]"), "{}", out.stderr);
    assert!(tree.path("site/ch-demo/index.html").is_file());
}

#[test]
fn a_warning_next_to_an_error_fails_and_both_carry_their_severity() {
    let tree = Tree::fixture("basic");
    let n = lines_of(&tree, DEMO);
    tree.write(
        COURSE,
        format!("rules:\n  line_cap: {{soft: {}}}\n  forbidden_imports: [gym]\n", n - 1),
    );
    append(&tree, HELPER, "import gym\n");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1, "{findings:#?}");
    let severities: Vec<(&str, &str)> = findings
        .iter()
        .map(|f| (f["code"].as_str().unwrap(), f["severity"].as_str().unwrap()))
        .collect();
    assert_eq!(severities, [("line-cap-soft", "warning"), ("forbidden-import", "error")]);
    let human = tree.gate(&[]);
    assert!(
        human.stdout.contains("checked 1 chapter: 1 finding(s) and 1 warning(s); fix them"),
        "{}",
        human.stdout
    );
    let github = tree.gate(&["--format", "github"]);
    assert_eq!(github.stdout.matches("::error ").count(), 1, "{}", github.stdout);
    assert_eq!(github.stdout.matches("::warning ").count(), 1, "{}", github.stdout);
}

#[test]
fn errors_keep_their_output_and_gain_a_json_severity() {
    let tree = Tree::fixture("basic");
    tree.edit(DEMO, "// --- region: unshown ---", "// --- region: setup ---");
    let human = tree.gate(&[]);
    assert!(
        human.stdout.contains(&format!("{DEMO}:33: error[region-duplicate]: ")),
        "{}",
        human.stdout
    );
    assert!(human.stdout.ends_with("finding(s); fix them, then run `cargo xtask check` again\n"));
    let github = tree.gate(&["--format", "github"]);
    assert!(github
        .stdout
        .starts_with(&format!("::error file={DEMO},line=33,title=region-duplicate::")));
    let (_, findings) = tree.findings();
    assert!(findings.iter().all(|f| f["severity"] == "error"), "{findings:#?}");
}

/// Every import form: the ones a line regex finds and the ones it would miss or invent.
#[test]
fn python_imports_are_read_from_the_code() {
    let tree = Tree::fixture("basic");
    tree.write(COURSE, FORBID);
    append(
        &tree,
        HELPER,
        concat!(
            "import os, gym\n",
            "import hydra as hy\n",
            "from omegaconf.dictconfig import DictConfig\n",
            "x = 1; import gymnasium\n",
            "def train():\n",
            "    if x:\n",
            "        from stable_baselines3 import PPO\n",
            "from pytorch_lightning import (\n",
            "    Trainer,\n",
            "    LightningModule,\n",
            ")\n",
            "import sys, \\\n",
            "    transformers\n",
            "# import hydra\n",
            "NOTE = \"from gym import Env\"\n",
            "DOC = '''\n",
            "import omegaconf\n",
            "'''\n",
            "from . import sibling\n",
            "from gymnastics import vault\n",
        ),
    );
    let (code, findings) = tree.findings();
    assert_eq!(code, 1);
    let found: Vec<(u64, String)> = with_code(&findings, "forbidden-import")
        .into_iter()
        .map(|(file, line, message)| {
            assert_eq!(file, HELPER);
            assert!(message.contains("cargo xtask check"), "{message}");
            (line, module_of(&message).to_string())
        })
        .collect();
    let at = |needle: &str| tree.line_of(HELPER, needle) as u64;
    let expected = vec![
        (at("import os, gym"), "gym".to_string()),
        (at("import hydra as hy"), "hydra".to_string()),
        (at("from omegaconf.dictconfig"), "omegaconf.dictconfig".to_string()),
        (at("import gymnasium"), "gymnasium".to_string()),
        (at("from stable_baselines3"), "stable_baselines3".to_string()),
        (at("from pytorch_lightning"), "pytorch_lightning".to_string()),
        (at("    transformers"), "transformers".to_string()),
    ];
    assert_eq!(found, expected, "{findings:#?}");
    // Located by column too, in the human format.
    let human = tree.gate(&[]);
    let line = at("x = 1; import gymnasium");
    assert!(
        human.stdout.contains(&format!("{HELPER}:{line}:15: error[forbidden-import]: `gymnasium`")),
        "{}",
        human.stdout
    );
}

#[test]
fn allow_imports_lifts_the_ban_for_one_chapter() {
    let tree = Tree::fixture("basic");
    tree.write(COURSE, FORBID);
    append(&tree, HELPER, "from transformers import AutoModel\nimport gym\n");
    append(&tree, META, "allow_imports: [transformers]\n");
    let (_, findings) = tree.findings();
    let found = with_code(&findings, "forbidden-import");
    assert_eq!(found.len(), 1, "{findings:#?}");
    assert_eq!(module_of(&found[0].2), "gym");
    assert!(found[0].2.contains("allow_imports: [gym]"), "{}", found[0].2);

    // Without the exception, transformers is reported.
    let text = tree.read(META).replace("allow_imports: [transformers]\n", "");
    tree.write(META, text);
    let (_, findings) = tree.findings();
    assert_eq!(with_code(&findings, "forbidden-import").len(), 2, "{findings:#?}");

    // A bad exception is a meta.yaml problem.
    append(&tree, META, "allow_imports: [\"not a module\"]\n");
    let line = tree.line_of(META, "allow_imports");
    assert_one(&tree, "meta-invalid", META, line, &["not a module", "allow_imports"]);
}

#[test]
fn rust_uses_extern_crates_and_dependencies() {
    let tree = Tree::fixture("basic");
    tree.write(COURSE, FORBID);
    append(
        &tree,
        DEMO,
        concat!(
            "\nuse gym::spaces::{Discrete, Box as B};\n",
            "extern crate omegaconf;\n",
            "fn extra() {\n",
            "    use hydra::main;\n",
            "}\n",
            "mod inner {\n",
            "    use ::gymnasium::Env;\n",
            "    use super::helper;\n",
            "}\n",
            "// use transformers::pipeline;\n",
            "const NOTE: &str = \"use transformers::pipeline;\";\n",
            "use std::collections::BTreeMap;\n",
        ),
    );
    let (_, findings) = tree.findings();
    let found: Vec<(u64, String)> = with_code(&findings, "forbidden-import")
        .into_iter()
        .map(|(file, line, message)| {
            assert_eq!(file, DEMO);
            (line, module_of(&message).to_string())
        })
        .collect();
    let at = |needle: &str| tree.line_of(DEMO, needle) as u64;
    assert_eq!(
        found,
        vec![
            (at("use gym::spaces"), "gym::spaces::Box".to_string()),
            (at("use gym::spaces"), "gym::spaces::Discrete".to_string()),
            (at("extern crate omegaconf"), "omegaconf".to_string()),
            (at("use hydra::main"), "hydra::main".to_string()),
            (at("use ::gymnasium"), "gymnasium::Env".to_string()),
        ],
        "{findings:#?}"
    );

    // The chapter crate's dependencies, by package name (a rename does not hide one).
    let manifest = format!("{CH}/Cargo.toml");
    tree.write(
        &manifest,
        "[package]\nname = \"demo\"\nversion = \"0.1.0\"\n\n[[bin]]\nname = \"demo\"\npath = \"demo.rs\"\n\n[dependencies]\nrand = \"0.8\"\nenvs = { package = \"gymnasium\", version = \"0.1\" }\n\n[dev-dependencies]\nhydra = \"1\"\n",
    );
    let (_, findings) = tree.findings();
    let deps: Vec<_> =
        with_code(&findings, "forbidden-import").into_iter().filter(|f| f.0 == manifest).collect();
    assert_eq!(deps.len(), 1, "{findings:#?}");
    assert_eq!(deps[0].1 as usize, tree.line_of(&manifest, "envs ="));
    assert!(
        deps[0].2.starts_with("`gymnasium`: a dependency of the chapter crate"),
        "{}",
        deps[0].2
    );
}

#[test]
fn draft_banners_and_placeholders_in_prose_and_meta() {
    let tree = Tree::fixture("basic");
    tree.write(COURSE, "rules:\n  draft_residue: true\n");
    tree.edit(PROSE, "## Setting up", "> DRAFT, not publishable\n\n## Setting up");
    let line = tree.line_of(PROSE, "DRAFT");
    assert_one(&tree, "draft-residue", PROSE, line, &["DRAFT", "banner"]);

    let tree = Tree::fixture("basic");
    tree.write(COURSE, "rules:\n  draft_residue: true\n");
    append(&tree, PROSE, "\nBC succeeds in [measured] of the episodes.\n");
    let line = tree.line_of(PROSE, "[measured]");
    assert_one(&tree, "draft-residue", PROSE, line, &["[measured]", "placeholder"]);

    let tree = Tree::fixture("basic");
    tree.write(COURSE, "rules:\n  draft_residue: true\n");
    tree.edit(META, "subtitle: Regions", "subtitle: Not publishable yet. Regions");
    let line = tree.line_of(META, "Not publishable");
    assert_one(&tree, "draft-residue", META, line, &["Not publishable"]);

    // A YAML comment never reaches the page: a banner in one is no finding.
    let tree = Tree::fixture("basic");
    tree.write(COURSE, "rules:\n  draft_residue: true\n");
    append(&tree, META, "# DRAFT: this page is not publishable yet.\nliterals: [] # DRAFT\n");
    let (code, findings) = tree.findings();
    assert_eq!(code, 0, "{findings:#?}");

    // Code the page shows gets the banner check; an index like `x[todo]` is code.
    let tree = Tree::fixture("basic");
    tree.write(COURSE, "rules:\n  draft_residue: true\n");
    append(&tree, HELPER, "# DRAFT\ntodo = 0\ny = [1][todo]\n");
    let (_, findings) = tree.findings();
    let found = with_code(&findings, "draft-residue");
    assert_eq!(found.len(), 1, "{findings:#?}");
    assert_eq!(
        (found[0].0.as_str(), found[0].1 as usize),
        (HELPER, tree.line_of(HELPER, "# DRAFT"))
    );
}

#[test]
fn draft_residue_in_the_exercises() {
    let tree = Tree::fixture("basic");
    tree.write(COURSE, "rules:\n  draft_residue: true\n");
    let exercises = format!("{CH}/exercises/exercises.yaml");
    tree.write(&exercises, "- id: ex1\n  title: Predict\n  answer: BC reaches [TBD].\n");
    let line = tree.line_of(&exercises, "[TBD]");
    assert_one(&tree, "draft-residue", &exercises, line, &["[TBD]"]);
}

#[test]
fn intentionally_omitted_keys_that_are_present() {
    let tree = Tree::fixture("basic");
    tree.write(COURSE, "rules:\n  draft_residue: true\n");
    tree.edit(
        META,
        "subtitle:",
        "# `subtitle` is intentionally omitted: the title says it all.\nsubtitle:",
    );
    let line = tree.line_of(META, "intentionally omitted");
    let present = tree.line_of(META, "subtitle: ");
    assert_one(
        &tree,
        "omitted-key-present",
        META,
        line,
        &["`subtitle`", &format!("line {present}")],
    );
    // A comment about a key the file really omits is fine.
    let text = tree.read(META).replace("subtitle: Regions, panels and a lock\n", "");
    tree.write(META, text);
    let (code, findings) = tree.findings();
    assert_eq!((code, findings.len()), (0, 0), "{findings:#?}");
}

#[test]
fn a_broken_course_file_is_reported_where_it_is_broken() {
    let tree = Tree::fixture("basic");
    tree.write(COURSE, "rules:\n  line_cap:\n    hard: 450\n    sofft: 400\n");
    let message = assert_one(&tree, "course-invalid", COURSE, 4, &["sofft", "chapter/course.yaml"]);
    assert!(message.contains("unknown field"), "{message}");
    let human = tree.gate(&[]);
    assert!(
        human.stdout.contains(&format!("{COURSE}:4:5: error[course-invalid]")),
        "{}",
        human.stdout
    );
    // Reported once, however many chapters there are.
    tree.add_copy_of_demo("ch-two");
    let (_, findings) = tree.findings();
    assert_eq!(findings.iter().filter(|f| f["code"] == "course-invalid").count(), 1);
    // Rendering refuses, and says so once.
    let out = tree.render(&[]);
    assert_eq!(out.code, 1, "{out:?}");
    assert_eq!(out.stderr.matches("error[course-invalid]").count(), 1, "{}", out.stderr);
    assert!(!tree.path("site/ch-demo/index.html").exists());

    // Without chapters it is still reported; an oversized file is refused unread.
    let empty = Tree::empty();
    empty.write(COURSE, format!("title: {}\n", "x".repeat(2 << 20)));
    let (code, findings) = empty.findings();
    assert_eq!(code, 1);
    assert_eq!(findings[0]["code"], "course-invalid");
    assert!(findings[0]["message"].as_str().unwrap().contains("larger than"));
}

#[test]
fn the_real_chapter_keeps_the_course_doctrine() {
    let (tree, _) = Tree::real_chapter();
    let doctrine = std::fs::read_to_string(crate::support::repo().join(COURSE)).unwrap();
    assert!(doctrine.contains("draft_residue: true"), "{doctrine}");
    tree.write(COURSE, &doctrine);
    let artifact = format!("{REAL}/dagger.rs");
    let n = lines_of(&tree, &artifact);
    let (code, findings) = tree.findings();
    assert_eq!(code, 0, "{findings:#?}");
    assert!(findings.iter().all(|f| f["severity"] == "warning"), "{findings:#?}");
    // Above the soft cap (400) it warns.
    assert_eq!(findings.len(), usize::from(n > 400), "{findings:#?}");

    // One comment line past the hard cap (450) fails at line 451: a comment changes no
    // fingerprint, so the cap is the only thing that stops it.
    let mut text = tree.read(&artifact);
    for _ in n..451 {
        text.push_str("// one line too many\n");
    }
    tree.write(&artifact, text);
    assert_one(&tree, "line-cap", &artifact, 451, &["451 lines", "hard cap of 450"]);
}

#[test]
fn a_python_chapter_is_held_to_the_same_rules() {
    let tree = Tree::empty();
    let ch = "chapter/ch-py";
    tree.write(
        &format!("{ch}/meta.yaml"),
        "id: ch-py\ntitle: A Python chapter\nartifact: lesson.py\nobjectives:\n  - train a policy\n",
    );
    tree.write(
        &format!("{ch}/lesson.py"),
        "import numpy as np\n\n# --- region: train ---\ndef train(x):\n    import gym; return np.mean(x)\n# --- endregion ---\n",
    );
    tree.write(
        &format!("{ch}/prose/chapter.md"),
        "## Training\n\n```\n[include-by-region: lesson.py#train]\n```\n",
    );
    assert_eq!(tree.render(&[]).code, 0);
    let (code, findings) = tree.findings();
    assert_eq!((code, findings.len()), (0, 0), "{findings:#?}");

    tree.write(COURSE, "rules:\n  line_cap: {hard: 5}\n  forbidden_imports: [gym]\n");
    let artifact = format!("{ch}/lesson.py");
    let (code, findings) = tree.findings();
    assert_eq!(code, 1);
    let codes: Vec<(&str, u64)> = findings
        .iter()
        .map(|f| (f["code"].as_str().unwrap(), f["line"].as_u64().unwrap()))
        .collect();
    assert_eq!(codes, [("forbidden-import", 5), ("line-cap", 6)], "{findings:#?}");
    assert!(findings.iter().all(|f| f["file"] == artifact.as_str()));
    assert_eq!(findings[0]["column"], 12);
}

/// A forbidden crate the chapter reaches through another crate, as the workspace's
/// Cargo.lock resolves it, is reached all the same: reported at the direct dependency,
/// with the chain.
#[test]
fn a_forbidden_crate_reached_through_the_lock_file() {
    let tree = Tree::fixture("basic");
    tree.write(COURSE, FORBID);
    let manifest = format!("{CH}/Cargo.toml");
    tree.write(
        &manifest,
        "[package]\nname = \"demo\"\nversion = \"0.1.0\"\n\n[[bin]]\nname = \"demo\"\npath = \"demo.rs\"\n\n[dependencies]\nhelperlib = { path = \"../common/helperlib\" }\n",
    );
    tree.write(
        "Cargo.lock",
        "version = 4\n\n[[package]]\nname = \"demo\"\nversion = \"0.1.0\"\ndependencies = [\"helperlib\"]\n\n[[package]]\nname = \"helperlib\"\nversion = \"0.1.0\"\ndependencies = [\"envwrap 0.2.0\"]\n\n[[package]]\nname = \"envwrap\"\nversion = \"0.2.0\"\ndependencies = [\"gymnasium\"]\n\n[[package]]\nname = \"gymnasium\"\nversion = \"0.1.0\"\n",
    );
    let (_, findings) = tree.findings();
    let deps: Vec<_> =
        with_code(&findings, "forbidden-import").into_iter().filter(|f| f.0 == manifest).collect();
    assert_eq!(deps.len(), 1, "{findings:#?}");
    assert_eq!(deps[0].1 as usize, tree.line_of(&manifest, "helperlib ="));
    assert_eq!(module_of(&deps[0].2), "helperlib → envwrap → gymnasium");
}

/// The residue words an author leaves (`TODO:`, `FIXME`, `XXX`, `TBD`, `WIP`, `[ TODO ]`)
/// in the prose and in the comments of a region the page shows.
#[test]
fn residue_words_in_the_prose_and_in_shown_code() {
    for text in
        ["TODO: say why", "FIXME later", "the XXX case", "results TBD", "[WIP] section", "[ TODO ]"]
    {
        let tree = Tree::fixture("basic");
        tree.write(COURSE, "rules:\n  draft_residue: true\n");
        append(&tree, PROSE, &format!("\n{text}\n"));
        let (_, findings) = tree.findings();
        let found = with_code(&findings, "draft-residue");
        assert_eq!(found.len(), 1, "{text}: {findings:#?}");
        assert_eq!(found[0].1 as usize, tree.line_of(PROSE, text), "{text}");
    }
    let tree = Tree::fixture("basic");
    tree.write(COURSE, "rules:\n  draft_residue: true\n");
    let shown = tree.read(DEMO);
    let region_line = shown.lines().find(|l| l.contains("--- region:")).unwrap().to_string();
    tree.edit(DEMO, &region_line, &format!("{region_line}\n// FIXME: the real loop"));
    let (_, findings) = tree.findings();
    let found = with_code(&findings, "draft-residue");
    assert!(
        found.iter().any(|f| f.0 == DEMO && f.1 as usize == tree.line_of(DEMO, "FIXME")),
        "{findings:#?}"
    );
}

/// Bare CR line ends count lines as LF and CRLF do.
#[test]
fn line_caps_count_every_line_end_alike() {
    for end in ["\n", "\r\n", "\r"] {
        let tree = Tree::fixture("basic");
        tree.write(COURSE, "rules:\n  line_cap:\n    hard: 5\n");
        let text = tree.read(DEMO);
        let lines = text.lines().count();
        tree.write(DEMO, text.lines().collect::<Vec<_>>().join(end) + end);
        let (_, findings) = tree.findings();
        let cap = with_code(&findings, "line-cap");
        assert_eq!(cap.len(), 1, "{end:?}: {findings:#?}");
        assert!(cap[0].2.contains(&format!("{lines} lines")), "{end:?}: {}", cap[0].2);
    }
}
