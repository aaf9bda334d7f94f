//! Fixture trees in temporary directories, and running the real binaries on them.

use std::path::{Path, PathBuf};
use std::process::Command;

pub const GATE: &str = env!("CARGO_BIN_EXE_check_prose_code_drift");
pub const XTASK: &str = env!("CARGO_BIN_EXE_xtask");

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

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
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

impl Tree {
    /// A fresh copy of `tests/fixtures/<name>`.
    pub fn fixture(name: &str) -> Tree {
        let dir = tempfile::tempdir().unwrap();
        copy_dir(&fixture_dir(name), dir.path());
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
