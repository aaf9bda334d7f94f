//! `cargo xtask new <dir>`: a new chapter that renders and passes the gate at once.
//!
//! It writes `chapter/<dir>/` with `meta.yaml`, `prose/chapter.md` and a Python artifact
//! (`main.py`) with one region the prose shows, writes the chapter's `chapter.lock`, and,
//! when `chapter/course.yaml` has parts, adds the id to the last part. Nothing is written
//! when any of it cannot be: the directory exists, the id is taken or not an id, or the
//! course file cannot take the id.
//!
//! Entry point: [`new_chapter`].

use std::io;
use std::path::{Path, PathBuf};

use crate::model::lock::{self, Mode};
use crate::model::snapshot;
use crate::tree::chapter::{self, ChapterError, ReadError, CHAPTERS_DIR};
use crate::tree::course::{self, COURSE_FILE};

/// What to scaffold.
#[derive(Debug, Clone)]
pub struct NewChapter {
    /// The repository root.
    pub root: PathBuf,
    /// The directory name under `chapter/`.
    pub dir: String,
    /// The id [default: the directory name].
    pub id: Option<String>,
    /// The title [default: the directory name in words].
    pub title: Option<String>,
}

/// What was written.
#[derive(Debug, Clone)]
pub struct Created {
    /// The chapter's id.
    pub id: String,
    /// The files written, relative to the root.
    pub files: Vec<PathBuf>,
    /// Whether the id was added to `course.yaml`.
    pub listed: bool,
}

/// Why nothing was written.
#[derive(Debug, thiserror::Error)]
pub enum NewError {
    /// A bad argument or a conflict with the tree.
    #[error("{0}")]
    Refused(String),
    /// The tree could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The chapters' directories could not be listed, or the new chapter does not load.
    #[error("{0}")]
    Chapter(#[from] ChapterError),
    /// A file could not be read or written.
    #[error("{}: {source}; check that the directory is writable", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
}

fn is_name(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with('.')
        && s.chars().all(|c| c.is_ascii_alphanumeric() || "._-".contains(c))
}

/// Scaffold the chapter `opts` describes (see the module docs).
pub fn new_chapter(opts: &NewChapter) -> Result<Created, NewError> {
    let refuse = |m: String| Err(NewError::Refused(m));
    let root = opts.root.canonicalize().map_err(|_| {
        NewError::Refused(format!(
            "{}: not a directory; pass an existing repository root with --root DIR",
            opts.root.display()
        ))
    })?;
    let opts = &NewChapter { root, ..opts.clone() };
    if !is_name(&opts.dir) {
        return refuse(format!(
            "`{}` is not a directory name (letters, digits, `.`, `_`, `-`); pass a name like `05-rates`",
            opts.dir
        ));
    }
    let id = opts.id.clone().unwrap_or_else(|| opts.dir.clone());
    if !is_name(&id) {
        return refuse(format!(
            "`{id}` is not an id (letters, digits, `.`, `_`, `-`); pass --id ID"
        ));
    }
    let title = opts.title.clone().unwrap_or_else(|| {
        let words =
            opts.dir.trim_start_matches(|c: char| c.is_ascii_digit() || c == '-' || c == '_');
        let words = words.replace(['-', '_'], " ");
        let mut chars = words.chars();
        match chars.next() {
            Some(c) => c.to_uppercase().chain(chars).collect(),
            None => format!("Chapter {id}"),
        }
    });
    if title.contains('\n') || title.trim().is_empty() {
        return refuse("the title must be one non-empty line; pass --title TEXT".to_string());
    }
    let rel_dir = Path::new(CHAPTERS_DIR).join(&opts.dir);
    let dir = opts.root.join(&rel_dir);
    if dir.exists() {
        return refuse(format!("{} already exists; pick another directory", rel_dir.display()));
    }
    let io_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| NewError::Io { path, source }
    };
    for existing in chapter::discover(&opts.root)? {
        if let Ok(ch) = chapter::load(&opts.root, &existing) {
            if ch.id() == id {
                return refuse(format!(
                    "id `{id}` is already used by {}; pass another with --id ID",
                    existing.display()
                ));
            }
        }
    }
    // The course file with the id added, checked before anything is written.
    let course_text = match course::load_text(&opts.root) {
        Ok(Some((course, text))) if !course.parts.is_empty() => {
            Some(list_in_last_part(&text, &id)?)
        }
        Ok(_) => None,
        Err(e) => return refuse(format!("{e}; fix the course file first")),
    };

    let quoted_title = serde_json::to_string(&title).unwrap_or_default();
    let files: Vec<(PathBuf, String)> = vec![
        (
            rel_dir.join(chapter::META_FILE),
            format!(
                "id: {id}\ntitle: {quoted_title}\nartifact: main.py\nobjectives:\n  - Read the code of this chapter region by region.\n"
            ),
        ),
        (
            rel_dir.join("main.py"),
            "\"\"\"The chapter's program.\"\"\"\n\n\n# --- region: main ---\ndef main():\n    print(\"hello from the chapter\")\n# --- endregion ---\n\n\nif __name__ == \"__main__\":\n    main()\n".to_string(),
        ),
        (
            rel_dir.join(crate::prose::document::PROSE_FILE),
            "## The program\n\nThe whole program is one function, `main()`:\n\n```\n[include-by-region: main.py#main]\n```\n".to_string(),
        ),
    ];
    let mut written = Vec::new();
    let result = (|| {
        for (rel, text) in &files {
            let path = opts.root.join(rel);
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent).map_err(io_err(parent))?;
            }
            crate::atomic::write(&path, text.as_bytes()).map_err(io_err(&path))?;
            written.push(rel.clone());
        }
        let chapter = chapter::load(&opts.root, &rel_dir)
            .map_err(|e| NewError::Refused(format!("the new chapter does not load: {e}")))?;
        let snap = snapshot::take(chapter)?;
        lock::sync(&snap, Mode::Write)
            .map_err(|e| NewError::Io { path: e.path, source: e.source })?;
        written.push(rel_dir.join(lock::LOCK_FILE));
        Ok::<(), NewError>(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_dir_all(&dir);
        return Err(e);
    }
    let listed = course_text.is_some();
    if let Some(text) = course_text {
        let path = opts.root.join(COURSE_FILE);
        if let Err(e) = crate::atomic::write(&path, text.as_bytes()) {
            let _ = std::fs::remove_dir_all(&dir);
            return Err(NewError::Io { path, source: e });
        }
        written.push(PathBuf::from(COURSE_FILE));
    }
    Ok(Created { id, files: written, listed })
}

/// `text` (a course file with parts) with `id` added to its last part's `chapters`,
/// keeping everything else as written.
fn list_in_last_part(text: &str, id: &str) -> Result<String, NewError> {
    let lines: Vec<&str> = text.lines().collect();
    let Some(at) = lines.iter().rposition(|l| l.trim_start().starts_with("chapters:")) else {
        return Err(NewError::Refused(format!(
            "{COURSE_FILE} has parts but no `chapters:` line; add the id by hand"
        )));
    };
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    let line = lines[at].trim_end();
    if let Some(open) = line.find('[') {
        let inner = line[open + 1..].trim_end_matches(']').trim();
        let new = if inner.is_empty() { id.to_string() } else { format!("{inner}, {id}") };
        out[at] = format!("{}[{new}]", &line[..open]);
    } else {
        // A block list: after its last item, at its indentation.
        let mut last = at;
        let mut indent = format!("{}  ", &line[..line.len() - line.trim_start().len()]);
        for (i, l) in lines.iter().enumerate().skip(at + 1) {
            if l.trim_start().starts_with("- ") && !l.trim_start().starts_with("- title:") {
                last = i;
                indent = l[..l.len() - l.trim_start().len()].to_string();
            } else if !l.trim().is_empty() {
                break;
            }
        }
        out.insert(last + 1, format!("{indent}- {id}"));
    }
    let mut new = out.join("\n");
    new.push('\n');
    let parsed = course::parse(new.as_bytes())
        .map_err(|e| NewError::Refused(format!("adding `{id}` would break {COURSE_FILE}: {e}")))?;
    if !parsed.parts.last().is_some_and(|p| p.chapters.iter().any(|c| c == id)) {
        return Err(NewError::Refused(format!(
            "could not add `{id}` to the last part of {COURSE_FILE}; add it by hand, or run without a course file"
        )));
    }
    Ok(new)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_id_joins_the_last_part_in_either_list_style() {
        let flow = "title: T\nparts:\n  - title: A\n    chapters: [a]\n  - title: B\n    chapters: [b, c]  \n";
        let out = list_in_last_part(flow, "d").unwrap();
        assert!(out.contains("chapters: [b, c, d]"), "{out}");
        assert!(out.contains("chapters: [a]\n"));
        let block = "parts:\n  - title: A\n    chapters:\n      - a\n      - b\n\n# end\n";
        let out = list_in_last_part(block, "c").unwrap();
        assert!(out.contains("      - b\n      - c\n"), "{out}");
    }
}
