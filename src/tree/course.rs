//! The course file, `chapter/course.yaml` (optional): what holds for every chapter of the
//! course: its `rules:` (see [`crate::checks::rules`]), and its `title` and `parts`, the order of
//! its chapters on the site (see [`crate::page::site`]).
//!
//! The file is hand-written and may be hostile: it is read up to [`MAX_BYTES`], parsed
//! strictly (an unknown key is an error), and every problem comes back as a
//! [`CourseError`] with its line and column.
//!
//! Entry point: [`load`].

use std::io::{self, Read};
use std::path::{Path, PathBuf};

use serde::Deserialize;

/// The course file, relative to the repository root.
pub const COURSE_FILE: &str = "chapter/course.yaml";

/// The largest course file read (1 MiB); a larger one is an error, not a slow run.
pub const MAX_BYTES: u64 = 1 << 20;

/// The contents of `chapter/course.yaml`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Course {
    /// The course's title.
    #[serde(default)]
    pub title: Option<String>,
    /// Where the site is served (`https://example.org/course/`): the rendered site then
    /// has a `sitemap.xml`, and its 404 page links from there.
    #[serde(default)]
    pub base_url: Option<String>,
    /// The course's parts, in order.
    #[serde(default)]
    pub parts: Vec<Part>,
    /// The rules every chapter must keep; none when absent.
    #[serde(default)]
    pub rules: Rules,
}

/// One part of the course: a title and the ids of its chapters, in order.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Part {
    /// The part's title.
    pub title: String,
    /// The ids of its chapters (`meta.yaml` `id`).
    pub chapters: Vec<String>,
}

/// The course's rules (`rules:`). Every rule is off unless declared.
#[derive(Debug, Clone, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rules {
    /// Caps on the artifact's total number of lines.
    #[serde(default)]
    pub line_cap: Option<LineCap>,
    /// Modules chapter code may not import (`a` forbids `a` and `a.b`); a chapter's
    /// `allow_imports` in `meta.yaml` lifts the ban for that chapter.
    #[serde(default)]
    pub forbidden_imports: Vec<String>,
    /// Whether drafting residue is reported in every text that reaches the page.
    #[serde(default)]
    pub draft_residue: bool,
}

/// `rules.line_cap`: more than `hard` lines is an error, more than `soft` a warning.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineCap {
    /// The most lines an artifact may have.
    #[serde(default)]
    pub hard: Option<usize>,
    /// The most lines before a warning.
    #[serde(default)]
    pub soft: Option<usize>,
}

/// Why the course file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CourseError {
    /// It exists but cannot be read (not a problem with its content).
    #[error("{}: {source}; check that it is readable", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// Its content is not a course file.
    #[error("{COURSE_FILE}:{line}:{column}: {message}")]
    Invalid {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
}

impl Rules {
    /// Whether any rule is declared.
    pub fn any(&self) -> bool {
        self.line_cap.is_some() || !self.forbidden_imports.is_empty() || self.draft_residue
    }
}

/// Read `root/chapter/course.yaml`; `Ok(None)` when there is none.
pub fn load(root: &Path) -> Result<Option<Course>, CourseError> {
    Ok(load_text(root)?.map(|(course, _)| course))
}

/// [`load`], with the file's text (to point at the line of a value).
pub fn load_text(root: &Path) -> Result<Option<(Course, String)>, CourseError> {
    let path = root.join(COURSE_FILE);
    if let (Ok(real), Ok(root)) = (path.canonicalize(), root.canonicalize()) {
        if !real.starts_with(&root) {
            let message = format!(
                "it resolves through a symlink to {}, outside the repository; keep the course file in the repository",
                real.display()
            );
            return Err(CourseError::Invalid { line: 1, column: 1, message });
        }
    }
    let file = match std::fs::File::open(&path) {
        Ok(file) => file,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(CourseError::Io { path: PathBuf::from(COURSE_FILE), source }),
    };
    let mut bytes = Vec::new();
    file.take(MAX_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|source| CourseError::Io { path: PathBuf::from(COURSE_FILE), source })?;
    if bytes.len() as u64 > MAX_BYTES {
        return Err(CourseError::Invalid {
            line: 1,
            column: 1,
            message: format!(
                "the file is larger than {} KiB; a course file is a short hand-written description",
                MAX_BYTES / 1024
            ),
        });
    }
    let course = parse(&bytes)?;
    Ok(Some((course, String::from_utf8_lossy(&bytes).into_owned())))
}

/// Parse the bytes of a course file.
pub fn parse(bytes: &[u8]) -> Result<Course, CourseError> {
    let invalid = |line: usize, column: usize, message: String| CourseError::Invalid {
        line,
        column,
        message,
    };
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = crate::located::line_of(bytes, e.valid_up_to());
        invalid(line, 1, "the file is not valid UTF-8".to_string())
    })?;
    // An empty file (or one of comments only) declares nothing.
    if text.lines().all(|l| l.trim().is_empty() || l.trim_start().starts_with('#')) {
        return Ok(Course::default());
    }
    let course: Course = serde_yaml::from_str(text).map_err(|e| {
        let (line, column) = e.location().map(|l| (l.line(), l.column())).unwrap_or((1, 1));
        invalid(line, column, crate::located::without_location(&e.to_string()).to_string())
    })?;
    let key_line = |key: &str| {
        text.lines()
            .position(|l| l.trim_start().starts_with(&format!("{key}:")))
            .map_or(1, |i| i + 1)
    };
    if let Some(cap) = course.rules.line_cap {
        for (key, value) in [("hard", cap.hard), ("soft", cap.soft)] {
            if value == Some(0) {
                let message =
                    format!("rules.line_cap.{key} is 0; give the most lines an artifact may have");
                return Err(invalid(key_line(key), 1, message));
            }
        }
        if cap.hard.is_none() && cap.soft.is_none() {
            let message = "rules.line_cap sets neither `hard` nor `soft`".to_string();
            return Err(invalid(key_line("line_cap"), 1, message));
        }
        if let (Some(hard), Some(soft)) = (cap.hard, cap.soft) {
            if soft > hard {
                let message = format!(
                    "rules.line_cap.soft ({soft}) is above rules.line_cap.hard ({hard}); the soft cap warns before the hard one fails"
                );
                return Err(invalid(key_line("soft"), 1, message));
            }
        }
    }
    for module in &course.rules.forbidden_imports {
        if !is_module_name(module) {
            let line = text
                .lines()
                .position(|l| l.contains(module.as_str()))
                .map_or_else(|| key_line("forbidden_imports"), |i| i + 1);
            let message = format!(
                "`{module}` in rules.forbidden_imports is not a module name (names like `gym` or `torch.distributed`)"
            );
            return Err(invalid(line, 1, message));
        }
    }
    Ok(course)
}

/// A dotted module (or crate) name: `gym`, `torch.distributed`, `pytorch-lightning`.
pub fn is_module_name(name: &str) -> bool {
    !name.is_empty()
        && name.split('.').all(|part| {
            let mut chars = part.chars();
            chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn invalid(text: &str) -> (usize, usize, String) {
        match parse(text.as_bytes()) {
            Err(CourseError::Invalid { line, column, message }) => (line, column, message),
            other => panic!("expected an invalid course file, got {other:?}"),
        }
    }

    #[test]
    fn a_full_course_file_parses() {
        let text = "title: Robots\nparts:\n  - title: One\n    chapters: [a, b]\nrules:\n  line_cap: {hard: 450, soft: 400}\n  forbidden_imports: [gym, torch.distributed]\n  draft_residue: true\n";
        let course = parse(text.as_bytes()).unwrap();
        assert_eq!(course.title.as_deref(), Some("Robots"));
        assert_eq!(course.parts[0].chapters, ["a", "b"]);
        assert_eq!(course.rules.line_cap, Some(LineCap { hard: Some(450), soft: Some(400) }));
        assert_eq!(course.rules.forbidden_imports, ["gym", "torch.distributed"]);
        assert!(course.rules.draft_residue && course.rules.any());
    }

    #[test]
    fn no_rules_declares_nothing() {
        assert!(!parse(b"title: Robots\n").unwrap().rules.any());
        assert!(!parse(b"# nothing yet\n\n").unwrap().rules.any());
        assert!(!parse(b"").unwrap().rules.any());
    }

    #[test]
    fn unknown_keys_are_errors_with_their_place() {
        let (line, column, message) = invalid("rules:\n  line_cap:\n    hard: 10\n    sfot: 5\n");
        assert_eq!((line, column), (4, 5), "{message}");
        assert!(message.contains("sfot"), "{message}");
        let (line, _, message) = invalid("title: T\nrulez: {}\n");
        assert_eq!(line, 2, "{message}");
    }

    #[test]
    fn bad_values_are_errors_at_their_line() {
        let (line, _, message) = invalid("rules:\n  line_cap:\n    hard: 10\n    soft: 20\n");
        assert_eq!(line, 4);
        assert!(message.contains("above"), "{message}");
        let (line, _, _) = invalid("rules:\n  forbidden_imports:\n    - gym\n    - \"a b\"\n");
        assert_eq!(line, 4);
        let (line, _, _) = invalid("rules:\n  line_cap: {}\n");
        assert_eq!(line, 2);
        let (line, _, _) = invalid("rules:\n  line_cap:\n    hard: 0\n");
        assert_eq!(line, 3);
        let (line, _, message) = invalid("rules:\n  draft_residue: maybe\n");
        assert_eq!(line, 2, "{message}");
        let (line, _, _) = invalid("title: ok\n\u{0}\n");
        assert!(line >= 1);
        assert!(matches!(parse(b"title: \xff\n"), Err(CourseError::Invalid { line: 1, .. })));
    }

    #[test]
    fn an_oversized_file_is_refused_without_parsing_it() {
        let tmp = tempfile::tempdir().unwrap();
        assert!(load(tmp.path()).unwrap().is_none());
        std::fs::create_dir_all(tmp.path().join("chapter")).unwrap();
        let big = format!("title: {}\n", "x".repeat(MAX_BYTES as usize));
        std::fs::write(tmp.path().join(COURSE_FILE), big).unwrap();
        let err = load(tmp.path()).unwrap_err();
        assert!(err.to_string().contains("larger than"), "{err}");
    }

    #[cfg(unix)]
    #[test]
    fn a_course_file_outside_the_repository_is_refused() {
        let outside = tempfile::tempdir().unwrap();
        std::fs::write(outside.path().join("course.yaml"), "rules: {}\n").unwrap();
        let tmp = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(tmp.path().join("chapter")).unwrap();
        std::os::unix::fs::symlink(
            outside.path().join("course.yaml"),
            tmp.path().join(COURSE_FILE),
        )
        .unwrap();
        let err = load(tmp.path()).unwrap_err();
        assert!(err.to_string().contains("outside the repository"), "{err}");
    }

    #[test]
    fn the_readme_example_is_a_course_file_with_the_declared_doctrine() {
        let readme = include_str!("../../README.md");
        let section = &readme[readme.find("## Course rules").unwrap()..];
        let block = section.split("```yaml\n").nth(1).unwrap().split("```").next().unwrap();
        let example = parse(block.as_bytes()).unwrap();
        let ours = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join(COURSE_FILE)).unwrap();
        assert_eq!(example.rules, parse(&ours).unwrap().rules);
    }

    #[test]
    fn module_names() {
        assert!(is_module_name("gym") && is_module_name("torch.distributed"));
        assert!(is_module_name("pytorch-lightning") && is_module_name("_x"));
        assert!(!is_module_name("") && !is_module_name("a..b") && !is_module_name("1x"));
        assert!(!is_module_name("a b") && !is_module_name(".rel"));
    }
}
