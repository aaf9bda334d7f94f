//! Fixture trees in temporary directories, and running the real binaries on them.

use std::path::{Path, PathBuf};
use std::process::Command;

pub const GATE: &str = env!("CARGO_BIN_EXE_check_prose_code_drift");
pub const XTASK: &str = env!("CARGO_BIN_EXE_xtask");
pub const CHAPTERKIT: &str = env!("CARGO_BIN_EXE_chapterkit");

/// The demo chapter's directory inside a fixture tree.
pub const CH: &str = "chapter/ch-demo";

/// What a binary printed and how it exited.
#[derive(Debug)]
pub struct Output {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

/// A copy of a fixture tree in a temporary directory.
pub struct Tree {
    dir: tempfile::TempDir,
}

pub fn fixture_dir(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

pub fn run(bin: &str, args: &[&str], cwd: &Path) -> Output {
    let out = Command::new(bin).args(args).current_dir(cwd).output().unwrap();
    Output {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// The repository this test suite belongs to.
pub fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The real chapter's directory, relative to the repository root.
pub const REAL: &str = "chapter/ch4.2_corrections";

/// Where the page fixture's chapter takes the real chapter's templates, and the assets
/// (its stylesheet and script) they need.
pub const PAGE_TEMPLATES: &str = "chapter/ch-page/templates";
pub const PAGE_ASSETS: &str = "chapter/ch-page/assets";

/// Copy `from` into `to`, skipping build output.
pub fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let name = entry.file_name();
        if name == "target" || name == "outputs" {
            continue;
        }
        let target = to.join(&name);
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

impl Tree {
    /// An empty temporary tree.
    pub fn empty() -> Tree {
        Tree { dir: tempfile::tempdir().unwrap() }
    }

    /// A copy of the real chapter 4.2 with everything the gate reads: the chapter
    /// directory, the manifests and sources of the chapter/common crates, Cargo.lock and
    /// the ledger. When the chapter has no measured records yet, seeds 0, 1 and 2 get
    /// records made from the page fixture's (hand-written, dagger-shaped) metrics, with
    /// the artifact's default configuration and the code fingerprint of the code now,
    /// and the copy is rendered so its lock lists them. The flag says whether the records
    /// are the real ones.
    pub fn real_chapter() -> (Tree, bool) {
        let tree = Tree::empty();
        let repo = repo();
        copy_tree(&repo.join(REAL), &tree.path(REAL));
        for entry in std::fs::read_dir(repo.join("chapter/common")).unwrap() {
            let dir = entry.unwrap().path();
            let rel = dir.strip_prefix(repo).unwrap();
            if dir.join("Cargo.toml").exists() {
                tree.write(
                    &format!("{}/Cargo.toml", rel.display()),
                    std::fs::read(dir.join("Cargo.toml")).unwrap(),
                );
                copy_tree(&dir.join("src"), &tree.path(&format!("{}/src", rel.display())));
            }
        }
        // The workspace manifest and cargo configuration are measured inputs too.
        for file in ["Cargo.lock", "Cargo.toml", ".cargo/config.toml", "chapter/wallclock.csv"] {
            if repo.join(file).exists() {
                tree.write(file, std::fs::read(repo.join(file)).unwrap());
            }
        }
        let real = tree.path(&format!("{REAL}/measured/seed0.json")).exists();
        if !real {
            tree.synthesize_records();
            let out = tree.render(&[]);
            assert_eq!(
                out.code, 0,
                "the real chapter should render with synthesized records: {out:?}"
            );
        }
        (tree, real)
    }

    /// Records for seeds 0..2 of the real chapter (see [`Tree::real_chapter`]).
    fn synthesize_records(&self) {
        use chapterkit::measurement::{code, measured};
        use chapterkit::prose::coderef;
        let chapter = chapterkit::tree::load::load_all(self.root())
            .unwrap()
            .into_iter()
            .filter_map(Result::ok)
            .find(|c| c.dir.as_path() == Path::new(REAL))
            .expect("the real chapter loads");
        let inputs = code::inputs(&chapter).unwrap();
        let artifact = std::fs::read_to_string(self.root().join(&inputs.artifact)).unwrap();
        let index = coderef::Index::build(&inputs.artifact, &artifact, &[], Vec::new()).unwrap();
        std::fs::create_dir_all(self.path(&format!("{REAL}/measured"))).unwrap();
        for seed in 0..3u64 {
            let text = std::fs::read_to_string(
                fixture_dir("page").join(format!("chapter/ch-page/measured/seed{seed}.json")),
            )
            .unwrap();
            let mut record: measured::Record = serde_json::from_str(&text).unwrap();
            record.chapter = chapter.id().to_string();
            let config = record.metrics["config"].as_object_mut().unwrap();
            for flag in index.flags.iter().filter(|f| f.name != "--out") {
                let Some(default) = &flag.default else { continue };
                let value = default
                    .parse::<i64>()
                    .map(serde_json::Value::from)
                    .or_else(|_| default.parse::<f64>().map(serde_json::Value::from))
                    .or_else(|_| default.parse::<bool>().map(serde_json::Value::from))
                    .unwrap_or_else(|_| serde_json::Value::from(default.as_str()));
                config.insert(flag.name.trim_start_matches('-').replace('-', "_"), value);
            }
            config.insert("seed".into(), seed.into());
            let hash = measured::config_hash(&record.metrics["config"]);
            record.provenance.code = inputs.fingerprint(&hash);
            record.provenance.command = format!(
                "synthesized by the chapterkit test suite from tests/fixtures/page (not measured), seed {seed}"
            );
            self.write(&format!("{REAL}/{}", measured::key_of(seed)), record.to_json());
        }
    }

    /// A fresh copy of `tests/fixtures/<name>`. The `page` fixture's chapter is shaped
    /// like the real one and borrows its templates and assets (see
    /// tests/fixtures/page/README.md).
    pub fn fixture(name: &str) -> Tree {
        let dir = tempfile::tempdir().unwrap();
        copy_tree(&fixture_dir(name), dir.path());
        if name == "page" {
            copy_tree(&repo().join(REAL).join("templates"), &dir.path().join(PAGE_TEMPLATES));
            copy_tree(&repo().join(REAL).join("assets"), &dir.path().join(PAGE_ASSETS));
        }
        Tree { dir }
    }

    pub fn root(&self) -> &Path {
        self.dir.path()
    }

    pub fn path(&self, rel: &str) -> PathBuf {
        self.root().join(rel)
    }

    pub fn read(&self, rel: &str) -> String {
        std::fs::read_to_string(self.path(rel)).unwrap()
    }

    pub fn write(&self, rel: &str, content: impl AsRef<[u8]>) {
        let path = self.path(rel);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, content).unwrap();
    }

    /// Add `chapter/<id>/`: a copy of the `basic` fixture's chapter (meta, artifact, prose)
    /// under another id, without a lock.
    pub fn add_copy_of_demo(&self, id: &str) {
        for file in ["meta.yaml", "demo.rs", "prose/chapter.md"] {
            let text = self.read(&format!("{CH}/{file}"));
            self.write(
                &format!("chapter/{id}/{file}"),
                text.replace("id: ch-demo", &format!("id: {id}")),
            );
        }
    }

    /// Replace the one occurrence of `from` in `rel` with `to`.
    pub fn edit(&self, rel: &str, from: &str, to: &str) {
        let text = self.read(rel);
        assert_eq!(text.matches(from).count(), 1, "`{from}` must occur once in {rel}");
        self.write(rel, text.replacen(from, to, 1));
    }

    /// The 1-based line of the first line of `rel` that contains `needle`.
    pub fn line_of(&self, rel: &str, needle: &str) -> usize {
        self.read(rel)
            .lines()
            .position(|l| l.contains(needle))
            .unwrap_or_else(|| panic!("`{needle}` not in {rel}"))
            + 1
    }

    /// Run the gate on this tree (human format unless `args` says otherwise).
    pub fn gate(&self, args: &[&str]) -> Output {
        let root = self.root().to_str().unwrap().to_string();
        let mut all = vec!["--root", root.as_str()];
        all.extend_from_slice(args);
        run(GATE, &all, self.root())
    }

    /// Run the gate with `--format json`; the exit code and the findings.
    pub fn findings(&self) -> (i32, Vec<serde_json::Value>) {
        let out = self.gate(&["--format", "json"]);
        let value: serde_json::Value =
            serde_json::from_str(&out.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {out:?}"));
        (out.code, value["findings"].as_array().unwrap().clone())
    }

    /// `xtask render-chapter` on this tree, into `ROOT/site`.
    pub fn render(&self, ids: &[&str]) -> Output {
        let root = self.root().to_str().unwrap().to_string();
        let out = self.path("site").to_str().unwrap().to_string();
        let mut args = vec!["render-chapter", "--root", root.as_str(), "--out", out.as_str()];
        args.extend_from_slice(ids);
        run(XTASK, &args, self.root())
    }
}

/// Append `text` as a paragraph of `rel` (a prose file ending with a newline); its line.
pub fn append(tree: &Tree, rel: &str, text: &str) -> usize {
    let before = tree.read(rel);
    let line = before.lines().count() + 2;
    tree.write(rel, format!("{before}\n{text}\n"));
    line
}

/// Assert the gate failed with exactly one finding of `code` at `file:line`, whose
/// message mentions every string in `mentions`, and that the human output names the
/// same place. Returns the message.
pub fn assert_one(tree: &Tree, code: &str, file: &str, line: usize, mentions: &[&str]) -> String {
    let (exit, findings) = tree.findings();
    assert_eq!(exit, 1, "gate should fail: {findings:#?}");
    let matching: Vec<_> = findings.iter().filter(|f| f["code"] == code).collect();
    assert_eq!(matching.len(), 1, "one `{code}` finding expected: {findings:#?}");
    let f = matching[0];
    assert_eq!(f["file"], file, "{f:#?}");
    assert_eq!(f["line"], line, "{f:#?}");
    let message = f["message"].as_str().unwrap().to_string();
    for m in mentions {
        assert!(message.contains(m), "message should mention `{m}`: {message}");
    }
    assert!(message.contains("cargo xtask"), "message should give the fix command: {message}");

    let human = tree.gate(&[]);
    assert_eq!(human.code, 1);
    let prefix = format!("{file}:{line}");
    assert!(
        human
            .stdout
            .lines()
            .any(|l| l.starts_with(&prefix) && l.contains(&format!("error[{code}]"))),
        "human output should have `{prefix}: error[{code}]`: {}",
        human.stdout
    );
    message
}

/// Run `git ARGS` in `tree` (as a fixed author), and insist that it succeeds.
pub fn git(tree: &Tree, args: &[&str]) {
    let out = Command::new("git")
        .args(["-c", "user.name=chapterkit", "-c", "user.email=dev@chapterkit.invalid"])
        .args(args)
        .current_dir(tree.root())
        .output()
        .unwrap();
    assert!(out.status.success(), "git {args:?}: {}", String::from_utf8_lossy(&out.stderr));
}
