//! `chapterkit init [DIR]`: a new course that renders and passes the gate at once.
//!
//! It writes `chapter/course.yaml` (the course's title; the file also marks the course's
//! root, which every command finds from the current directory), one chapter (as `new`
//! writes it), a CI workflow that installs chapterkit and runs the gate, and a
//! `.gitignore` for the build output when there is none. Nothing is written when `DIR`
//! already holds a `chapter/` directory or a workflow of that name.
//!
//! Entry point: [`run`].

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::cli::new::{self, NewChapter, NewError};
use crate::cli::Error;
use crate::tree::chapter::CHAPTERS_DIR;
use crate::tree::course::COURSE_FILE;

/// The CI workflow `init` writes.
pub const WORKFLOW_FILE: &str = ".github/workflows/chapterkit.yml";

/// The first chapter's directory under `chapter/`, and its id.
const FIRST_DIR: &str = "01-welcome";
const FIRST_ID: &str = "welcome";

/// The workflow: install chapterkit from the repository variable `CHAPTERKIT_GIT`, then
/// run the gate with GitHub annotations.
const WORKFLOW: &str = r#"name: chapterkit

# The drift gate on every push and pull request: it fails when the shown code, the prose
# and the measured numbers drift apart. Set the repository variable CHAPTERKIT_GIT
# (Settings > Secrets and variables > Actions > Variables) to the git URL chapterkit is
# installed from.

on:
  push:
  pull_request:

jobs:
  gate:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
        with:
          fetch-depth: 0 # the gate checks that every record's commit is in the history
      - uses: dtolnay/rust-toolchain@stable
      - name: install chapterkit
        env:
          CHAPTERKIT_GIT: ${{ vars.CHAPTERKIT_GIT }}
        run: |
          if [ -z "$CHAPTERKIT_GIT" ]; then
            echo "::error::set the repository variable CHAPTERKIT_GIT to the git URL chapterkit is installed from"
            exit 1
          fi
          cargo install --locked --git "$CHAPTERKIT_GIT" --bin chapterkit chapterkit
      - name: the gate
        run: chapterkit check --format github
"#;

/// `dir`'s name in words, capitalised: `my-course` → "My course".
fn title_of(dir: &Path) -> String {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let words = name.replace(['-', '_'], " ");
    let words = words.trim();
    let mut chars = words.chars();
    match chars.next() {
        Some(c) => c.to_uppercase().chain(chars).collect(),
        None => "Chapters".to_string(),
    }
}

/// Start a course in `dir` (default: the current directory) titled `title` (default: the
/// directory's name in words), and say what was written.
pub fn run(dir: Option<PathBuf>, title: Option<String>) -> Result<ExitCode, Error> {
    let dir = match dir {
        Some(dir) => dir,
        None => std::env::current_dir().map_err(Error::Cwd)?,
    };
    let refuse = |m: String| Err(Error::New(NewError::Refused(m)));
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| Error::New(NewError::Io { path, source })
    };
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let dir = dir.canonicalize().map_err(io(&dir))?;
    if dir.join(CHAPTERS_DIR).exists() {
        return refuse(format!(
            "{} already has a {CHAPTERS_DIR}/ directory; add a chapter to the course with `chapterkit new DIR`, or init another directory",
            dir.display()
        ));
    }
    if dir.join(WORKFLOW_FILE).exists() {
        return refuse(format!(
            "{} already exists; move it away, or init another directory",
            dir.join(WORKFLOW_FILE).display()
        ));
    }
    let title = title.unwrap_or_else(|| title_of(&dir));
    if title.contains('\n') || title.trim().is_empty() {
        return refuse("the title must be one non-empty line; pass --title TEXT".to_string());
    }
    let quoted = serde_json::to_string(&title).unwrap_or_default();
    let course = format!(
        "# The course: its title, optionally its parts (the order of the site) and the rules\n# every chapter keeps; see chapterkit's README (The course as a site, Course rules).\ntitle: {quoted}\n# parts:\n#   - title: Basics\n#     chapters: [{FIRST_ID}]\n"
    );
    let mut files: Vec<(PathBuf, String)> =
        vec![(PathBuf::from(COURSE_FILE), course), (PathBuf::from(WORKFLOW_FILE), WORKFLOW.into())];
    if !dir.join(".gitignore").exists() {
        files.push((PathBuf::from(".gitignore"), "/target\n**/outputs/\n".to_string()));
    }
    let mut written = Vec::new();
    let result = (|| {
        for (rel, text) in &files {
            let path = dir.join(rel);
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent).map_err(io(parent))?;
            }
            crate::atomic::write(&path, text.as_bytes()).map_err(io(&path))?;
            written.push(rel.clone());
        }
        let created = new::new_chapter(&NewChapter {
            root: dir.clone(),
            dir: FIRST_DIR.to_string(),
            id: Some(FIRST_ID.to_string()),
            title: Some("Welcome".to_string()),
            part: None,
        })?;
        written.extend(created.files);
        Ok::<(), Error>(())
    })();
    if let Err(e) = result {
        // Nothing of the course stays: what this run wrote goes.
        for rel in &written {
            let _ = std::fs::remove_file(dir.join(rel));
        }
        let _ = std::fs::remove_dir_all(dir.join(CHAPTERS_DIR));
        return Err(e);
    }
    for file in &written {
        say!("wrote {}", file.display());
    }
    say!(
        "started the course `{title}` in {}: run `cargo xtask check` there (the gate, which {WORKFLOW_FILE} runs in CI), `cargo xtask serve` to write with the page open, and `cargo xtask new DIR` for the next chapter",
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}
