//! `cargo xtask new <dir>`: a new chapter that renders and passes the gate at once.
//!
//! It writes `chapter/<dir>/` with `meta.yaml`, `prose/chapter.md` and a Python artifact
//! (`main.py`) with one region the prose shows, writes the chapter's `chapter.lock`, and,
//! when `chapter/course.yaml` has parts, adds the id to the last part (or to the part
//! `--part` names, which is added when the course has none of that title). Nothing is written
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
    /// The title of the part of `course.yaml` to list the chapter in [default: the last].
    pub part: Option<String>,
}

/// What was written.
#[derive(Debug, Clone)]
pub struct Created {
    /// The chapter's id.
    pub id: String,
    /// The files written, relative to the root.
    pub files: Vec<PathBuf>,
    /// The title of the part of `course.yaml` the id was added to, if it was.
    pub listed: Option<String>,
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
            Some(list_in_part(&text, &course, &id, opts.part.as_deref())?)
        }
        Ok(_) if opts.part.is_some() => {
            return refuse(format!(
                "--part needs parts in {COURSE_FILE}, and it has none; add `parts:` (a list of `{{title, chapters}}`) first, or run without --part"
            ))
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
    let listed = course_text.as_ref().map(|(_, part)| part.clone());
    if let Some((text, _)) = course_text {
        let path = opts.root.join(COURSE_FILE);
        if let Err(e) = crate::atomic::write(&path, text.as_bytes()) {
            let _ = std::fs::remove_dir_all(&dir);
            return Err(NewError::Io { path, source: e });
        }
        written.push(PathBuf::from(COURSE_FILE));
    }
    Ok(Created { id, files: written, listed })
}

/// `text` (a course file with parts, read as `course`) with `id` added to the `chapters`
/// of the part titled `part` (a new last part when there is none of that title; the last
/// part when `part` is None), keeping everything else as written; and the part's title.
fn list_in_part(
    text: &str,
    course: &course::Course,
    id: &str,
    part: Option<&str>,
) -> Result<(String, String), NewError> {
    let index = match part {
        None => course.parts.len() - 1,
        Some(title) => match course.parts.iter().position(|p| p.title == title) {
            Some(index) => index,
            None => return Ok((add_part(text, course, id, title)?, title.to_string())),
        },
    };
    let title = course.parts[index].title.clone();
    let lines: Vec<&str> = text.lines().collect();
    // The part's `- title:` line (the index-th), and its `chapters:` line after it.
    let starts: Vec<usize> = (0..lines.len())
        .filter(|&i| lines[i].trim_start().trim_start_matches("- ").starts_with("title:"))
        .filter(|&i| lines[i].trim_start().starts_with("- ") || lines[i].starts_with(' '))
        .collect();
    let from = if part.is_none() { 0 } else { starts.get(index).copied().unwrap_or(0) };
    let at = if part.is_none() {
        lines.iter().rposition(|l| l.trim_start().starts_with("chapters:"))
    } else {
        (from..lines.len()).find(|&i| lines[i].trim_start().starts_with("chapters:"))
    };
    let Some(at) = at else {
        return Err(NewError::Refused(format!(
            "{COURSE_FILE} has parts but no `chapters:` line for `{title}`; add the id by hand"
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
    checked(new, id, index).map(|text| (text, title))
}

/// `new`, a course file that should list `id` in its part `index`, if it does and reads.
fn checked(new: String, id: &str, index: usize) -> Result<String, NewError> {
    let parsed = course::parse(new.as_bytes())
        .map_err(|e| NewError::Refused(format!("adding `{id}` would break {COURSE_FILE}: {e}")))?;
    if !parsed.parts.get(index).is_some_and(|p| p.chapters.iter().any(|c| c == id)) {
        return Err(NewError::Refused(format!(
            "could not add `{id}` to its part of {COURSE_FILE}; add it by hand, or run without a course file"
        )));
    }
    Ok(new)
}

/// `text` (a course file with parts) with a last part titled `title` that lists `id`,
/// written after the last line of the `parts:` list, at the indentation of its items.
fn add_part(
    text: &str,
    course: &course::Course,
    id: &str,
    title: &str,
) -> Result<String, NewError> {
    let lines: Vec<&str> = text.lines().collect();
    let refuse = || {
        NewError::Refused(format!(
            "could not add a part `{title}` to {COURSE_FILE}; add it by hand, or pass the title of a part it has"
        ))
    };
    let start = lines.iter().position(|l| l.trim_end() == "parts:").ok_or_else(refuse)?;
    // The list's items are the lines after `parts:` until the next top-level key.
    let end = (start + 1..lines.len())
        .find(|&i| {
            let l = lines[i];
            !l.trim().is_empty() && !l.starts_with([' ', '-', '#'])
        })
        .unwrap_or(lines.len());
    let item = lines[start + 1..end]
        .iter()
        .find(|l| l.trim_start().starts_with("- "))
        .ok_or_else(refuse)?;
    let indent = &item[..item.len() - item.trim_start().len()];
    // The last line of the list that is not blank.
    let last = (start + 1..end).rev().find(|&i| !lines[i].trim().is_empty()).unwrap_or(start);
    let quoted = serde_json::to_string(title).unwrap_or_default();
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    out.insert(last + 1, format!("{indent}- title: {quoted}"));
    out.insert(last + 2, format!("{indent}  chapters: [{id}]"));
    let mut new = out.join("\n");
    new.push('\n');
    checked(new, id, course.parts.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn list(text: &str, id: &str, part: Option<&str>) -> String {
        let course = course::parse(text.as_bytes()).unwrap();
        list_in_part(text, &course, id, part).unwrap().0
    }

    #[test]
    fn the_id_joins_the_last_part_in_either_list_style() {
        let flow = "title: T\nparts:\n  - title: A\n    chapters: [a]\n  - title: B\n    chapters: [b, c]  \n";
        let out = list(flow, "d", None);
        assert!(out.contains("chapters: [b, c, d]"), "{out}");
        assert!(out.contains("chapters: [a]\n"));
        let block = "parts:\n  - title: A\n    chapters:\n      - a\n      - b\n\n# end\n";
        let out = list(block, "c", None);
        assert!(out.contains("      - b\n      - c\n"), "{out}");
    }

    #[test]
    fn the_id_joins_the_part_named_or_a_new_one() {
        let flow = "title: T\nparts:\n  - title: A\n    chapters: [a]\n  - title: B\n    chapters: [b]\nrules:\n  draft_residue: true\n";
        let out = list(flow, "d", Some("A"));
        assert!(out.contains("chapters: [a, d]\n  - title: B\n    chapters: [b]\n"), "{out}");
        let out = list(flow, "d", Some("Going further: rates"));
        assert!(
            out.contains(
                "    chapters: [b]\n  - title: \"Going further: rates\"\n    chapters: [d]\nrules:"
            ),
            "{out}"
        );
    }
}
