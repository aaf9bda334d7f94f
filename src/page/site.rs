//! The course as one site: the order of its chapters (the parts of `chapter/course.yaml`,
//! or directory order without them), each chapter's outline (its headings, links, images
//! and formulas), and the checks that need every chapter at once.
//!
//! | check | code |
//! |---|---|
//! | a chapter that no part of `course.yaml` lists | `course-chapter-missing` |
//! | an id listed twice in `course.yaml` | `course-id-duplicate` |
//! | an id in `course.yaml` that no chapter has | `course-id-unknown` |
//! | a link to a chapter or heading that does not exist | `link-broken` |
//! | an image or link to a file `assets/` does not have | `asset-missing` |
//! | a formula that does not parse | `math-invalid` |
//!
//! The site's pages sit at `OUT/index.html` and `OUT/<id>/index.html`; a chapter's assets
//! (`chapter/<dir>/assets/`) are copied to `OUT/<id>/assets/`. A link is written as
//! `@/<id>` or `@/<id>#<slug>`, or as a path relative to the page (`../<id>/index.html`,
//! `assets/diagram.svg`); `http(s):` and other schemes are left alone.
//!
//! Entry points: [`outline`] for one chapter, [`survey`] for the course.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::diagnostics::{Finding, Kind};
use crate::model::snapshot::Snapshot;
use crate::page::content;
use crate::page::markup;
use crate::page::search;
use crate::page::toc::Heading;
use crate::prose::document::{self as prose, DirectiveKind};
use crate::prose::html;
use crate::prose::shortcodes;
use crate::tree::course::{Course, COURSE_FILE};

/// Where a chapter's files for the page live, inside its directory and next to its page.
pub const ASSETS_DIR: &str = "assets";

/// What is wrong with the course as a site. Each message ends with the fix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SiteKind {
    /// A chapter (the finding's) no part of `course.yaml` lists.
    ChapterMissing {
        /// Its directory.
        dir: String,
    },
    /// An id listed a second time.
    IdDuplicate {
        /// The id.
        id: String,
        /// The line of its first listing.
        first: usize,
    },
    /// An id no chapter has.
    IdUnknown {
        /// The id.
        id: String,
        /// The ids that exist.
        known: Vec<String>,
    },
    /// A link to a page or heading the site does not have (in the finding's chapter).
    LinkBroken {
        /// The link as written.
        link: String,
        /// What is missing, with what exists.
        reason: String,
    },
    /// An image or link to a file the chapter's `assets/` does not have.
    AssetMissing {
        /// The link as written.
        link: String,
        /// The file it needs, relative to the repository root.
        path: String,
    },
    /// A formula that does not parse as LaTeX math.
    MathInvalid {
        /// The formula.
        formula: String,
        /// The parser's explanation.
        message: String,
    },
}

impl Kind for SiteKind {
    fn code(&self) -> &'static str {
        match self {
            SiteKind::ChapterMissing { .. } => "course-chapter-missing",
            SiteKind::IdDuplicate { .. } => "course-id-duplicate",
            SiteKind::IdUnknown { .. } => "course-id-unknown",
            SiteKind::LinkBroken { .. } => "link-broken",
            SiteKind::AssetMissing { .. } => "asset-missing",
            SiteKind::MathInvalid { .. } => "math-invalid",
        }
    }

    fn message(&self, chapter: &str) -> String {
        match self {
            SiteKind::ChapterMissing { dir } => format!(
                "chapter `{chapter}` ({dir}) is in no part of {COURSE_FILE}; add `{chapter}` to a part's `chapters`, then run `cargo xtask check`"
            ),
            SiteKind::IdDuplicate { id, first } => format!(
                "`{id}` is listed again (first on line {first}); list each chapter once, then run `cargo xtask check`"
            ),
            SiteKind::IdUnknown { id, known } => format!(
                "no chapter has id `{id}` (known: {}); fix the id or remove it, then run `cargo xtask check`",
                list(known)
            ),
            SiteKind::LinkBroken { link, reason } => format!(
                "link `{link}`: {reason}; fix the link, then run `cargo xtask render-chapter {chapter}`"
            ),
            SiteKind::AssetMissing { link, path } => format!(
                "`{link}` needs {path}, which does not exist; add the file or fix the path, then run `cargo xtask render-chapter {chapter}`"
            ),
            SiteKind::MathInvalid { formula, message } => format!(
                "the formula `{formula}` does not parse: {message}; fix the LaTeX, then run `cargo xtask render-chapter {chapter}`"
            ),
        }
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

fn list(items: &[String]) -> String {
    if items.is_empty() {
        "none".to_string()
    } else {
        items.join(", ")
    }
}

/// One chapter as the site lists it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Entry {
    /// `meta.yaml` `id`.
    pub id: String,
    /// `meta.yaml` `title`.
    pub title: String,
    /// `meta.yaml` `subtitle`.
    pub subtitle: Option<String>,
    /// How many objectives it has.
    pub objectives: usize,
    /// Its number as the site shows it (`4.2`): the one its id starts with (`ch4.2-…`),
    /// else its place in the course's order (1-based).
    pub number: String,
}

/// One part of the course.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Part {
    /// Its title (none when the course has no parts).
    pub title: Option<String>,
    /// Its chapters, in order.
    pub chapters: Vec<Entry>,
}

/// A link or image of the prose.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Link {
    /// The destination as written.
    pub dest: String,
    /// The file it is written in, relative to the root: the prose, or one of the
    /// chapter's templates.
    pub file: PathBuf,
    /// 1-based line in that file.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// Whether it is an image.
    pub image: bool,
}

/// What the site needs to know of one chapter.
#[derive(Debug, Clone)]
pub struct Outline {
    /// How the index lists it.
    pub entry: Entry,
    /// Its directory, relative to the repository root.
    pub dir: PathBuf,
    /// Its directory on disk.
    pub abs_dir: PathBuf,
    /// Its prose, relative to the repository root.
    pub prose: PathBuf,
    /// The headings of its page (h2–h4), in order.
    pub headings: Vec<Heading>,
    /// Every id a link into the page may name.
    pub anchors: BTreeSet<String>,
    /// Its links and images.
    pub links: Vec<Link>,
    /// Its formulas that do not parse.
    pub findings: Vec<Finding>,
    /// `meta.yaml` `course`: the course's name, for a course file without a title.
    pub course: Option<String>,
    /// The page's text for the search, cut at its headings.
    pub text: Vec<search::Section>,
    /// What the search finds the chapter itself by: its subtitle and objectives.
    pub about: String,
    /// What the search finds its colophon by: the files and regions of its code.
    pub colophon: String,
}

/// The course: its title, its parts, and what is wrong with it.
#[derive(Debug, Clone)]
pub struct Site {
    /// The course's title.
    pub title: String,
    /// Its parts, in order.
    pub parts: Vec<Part>,
    /// Problems of the course file and of the chapters' links.
    pub findings: Vec<Finding>,
    /// Every heading of every chapter, in course order, for the search.
    pub search: Vec<SearchEntry>,
    /// `course.yaml`'s `base_url`, ending in `/`.
    pub base_url: Option<String>,
}

/// One heading as the search finds it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SearchEntry {
    /// The chapter's title.
    #[serde(rename = "c")]
    pub chapter: String,
    /// The heading's text.
    #[serde(rename = "t")]
    pub text: String,
    /// `<id>/index.html#<slug>`, from the site's root.
    #[serde(rename = "u")]
    pub url: String,
    /// The text under the heading (for a chapter's own entry: its subtitle, objectives,
    /// regions and the text before its first heading).
    #[serde(rename = "x")]
    pub body: String,
}

/// Where a chapter's page links: the index, the chapters before and after it, and every
/// chapter of the course (the sidebar).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Nav {
    /// The course's title.
    pub course: String,
    /// The index, relative to the page.
    pub index: String,
    /// The chapter before.
    pub prev: Option<Entry>,
    /// The chapter after.
    pub next: Option<Entry>,
    /// The chapter itself, as the course lists it.
    pub current: Option<Entry>,
    /// The title of the part it is in, if the course has parts.
    pub part: Option<String>,
    /// The course's parts and chapters, in order.
    pub parts: Vec<Part>,
}

/// The outline of `snapshot`'s chapter: `reserved` are the ids the page itself uses.
pub fn outline(snapshot: &Snapshot, reserved: &[&str]) -> Outline {
    let chapter = &snapshot.chapter;
    let meta = &chapter.meta;
    let mut anchors: BTreeSet<String> = reserved.iter().map(|s| s.to_string()).collect();
    // The headings as the page gives them their ids: from the same pass that renders it
    // (without highlighting, which does not change them).
    let mut headings = Vec::new();
    let mut text = Vec::new();
    if let Some(expanded) = &snapshot.expanded {
        let none = |_: &DirectiveKind| Ok::<_, std::convert::Infallible>(String::new());
        let Ok(content) = content::render(
            expanded,
            &snapshot.sections,
            reserved,
            none,
            &mut |_, _| None,
            &|_| None,
        );
        headings = content.toc;
        text = search::sections(&content.body);
    }
    anchors.extend(headings.iter().map(|h| h.id.clone()));
    let mut links = Vec::new();
    let mut findings = Vec::new();
    let prose_path = chapter.dir.join(prose::PROSE_FILE);
    // The prose's links and formulas, where the author wrote them.
    if let Some(prose) = &snapshot.prose {
        anchors.extend((1..=prose.directives.len()).map(|n| format!("panel-{n}")));
        for link in &prose.links {
            let (dest, file) = (link.dest.clone(), prose_path.clone());
            let (line, column, image) = (link.line, link.column, link.image);
            links.push(Link { dest, file, line, column, image });
        }
        for formula in &prose.formulas {
            if formula.latex.contains("{{") || formula.latex.contains("{%") {
                continue;
            }
            if let Err(message) = markup::mathml(&formula.latex, false) {
                let kind = SiteKind::MathInvalid { formula: formula.latex.clone(), message };
                let finding = Finding::in_chapter(&meta.id, &prose_path, formula.line, kind);
                findings.push(finding.at_column(Some(formula.column)));
            }
        }
    }
    // The links and images of the chapter's sections, at their templates' lines; the ids
    // a section gives its elements are places a link may name.
    for (name, html) in &snapshot.sections {
        let file = chapter.dir.join(shortcodes::TEMPLATES_DIR).join(name);
        let template = snapshot.templates.as_ref().and_then(|t| t.files.get(name));
        let source = template.map_or("", |(_, text)| text.as_str());
        for tag in html::start_tags(html) {
            if let Some(id) = html::attribute(tag, "id") {
                anchors.insert(html::decode_entities(&id));
            }
            for (attr, image) in [("href", false), ("src", true)] {
                let Some(value) = html::attribute(tag, attr) else { continue };
                let value = html::decode_entities(&value);
                if value.is_empty()
                    || value.starts_with("data:")
                    || value.starts_with("javascript:")
                {
                    continue;
                }
                let line = source.lines().position(|l| l.contains(&value)).map_or(1, |i| i + 1);
                links.push(Link { dest: value, file: file.clone(), line, column: 1, image });
            }
        }
    }
    Outline {
        entry: Entry {
            id: meta.id.clone(),
            title: meta.title.clone(),
            subtitle: meta.subtitle.clone(),
            objectives: meta.objectives.len(),
            number: id_number(&meta.id).unwrap_or_default(),
        },
        dir: chapter.dir.clone(),
        abs_dir: chapter.abs_dir(),
        prose: prose_path,
        headings,
        anchors,
        links,
        findings,
        course: meta.course.clone(),
        text,
        about: about(snapshot),
        colophon: colophon_words(snapshot),
    }
}

/// The words the search finds a chapter by beyond its pages' text: its subtitle and its
/// objectives.
fn about(snapshot: &Snapshot) -> String {
    let meta = &snapshot.chapter.meta;
    let mut words: Vec<String> = meta.subtitle.iter().cloned().collect();
    words.extend(meta.objectives.iter().cloned());
    words.join(" ")
}

/// What the colophon lists: every file of the chapter's code with its regions.
fn colophon_words(snapshot: &Snapshot) -> String {
    let mut words =
        vec!["Every region of the code this chapter shows, with its fingerprint.".to_string()];
    for (key, file) in &snapshot.files {
        let regions: Vec<String> =
            file.regions.regions.iter().map(|r| format!("#{}", r.name)).collect();
        words.push(format!("{key}: {}.", regions.join(", ")));
    }
    words.join(" ")
}

/// The number an id starts with: `ch4.2-corrections` → `4.2`, `ch12` → `12`; None for an id
/// that does not start with `ch` and a digit.
fn id_number(id: &str) -> Option<String> {
    let rest = id.strip_prefix("ch").or_else(|| id.strip_prefix("CH"))?;
    let len = rest.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(rest.len());
    let number = rest[..len].trim_end_matches('.');
    let starts = number.chars().next().is_some_and(|c| c.is_ascii_digit());
    let followed = rest[len..].chars().next().is_none_or(|c| !c.is_alphanumeric());
    (starts && followed && !number.contains("..")).then(|| number.to_string())
}

/// The course of `course` (the course file and its text, None without a usable one) with
/// `outlines` (every chapter, in directory order): the order of `course.yaml` (a broken
/// course file is reported with the rules, and the chapters keep directory order), its
/// problems, and every broken link.
pub fn survey(course: Option<&(Course, String)>, outlines: &[Outline]) -> Site {
    let by_id: BTreeMap<&str, &Outline> =
        outlines.iter().map(|o| (o.entry.id.as_str(), o)).collect();
    let mut findings = Vec::new();
    // The course file's title; else the course every chapter's meta.yaml names, when they
    // agree; else "Chapters".
    let named: BTreeSet<&str> = outlines.iter().filter_map(|o| o.course.as_deref()).collect();
    let common = match (named.len(), outlines.iter().all(|o| o.course.is_some())) {
        (1, true) => named.first().map(|s| s.to_string()),
        _ => None,
    };
    let title = course
        .as_ref()
        .and_then(|(c, _)| c.title.clone())
        .or(common)
        .unwrap_or_else(|| "Chapters".to_string());
    let mut parts: Vec<Part> = Vec::new();
    match course {
        Some((c, text)) if !c.parts.is_empty() => {
            let mut listed: BTreeMap<&str, usize> = BTreeMap::new();
            let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
            for part in &c.parts {
                let mut chapters = Vec::new();
                for id in &part.chapters {
                    let n = seen.entry(id.as_str()).or_insert(0);
                    let line = id_line(text, id, *n);
                    *n += 1;
                    let at = |kind| Finding::new(COURSE_FILE, line, kind);
                    if let Some(&first) = listed.get(id.as_str()) {
                        findings.push(at(SiteKind::IdDuplicate { id: id.clone(), first }));
                        continue;
                    }
                    listed.insert(id, line);
                    match by_id.get(id.as_str()) {
                        Some(o) => chapters.push(o.entry.clone()),
                        None => findings.push(at(SiteKind::IdUnknown {
                            id: id.clone(),
                            known: outlines.iter().map(|o| o.entry.id.clone()).collect(),
                        })),
                    }
                }
                parts.push(Part { title: Some(part.title.clone()), chapters });
            }
            let parts_line =
                text.lines().position(|l| l.starts_with("parts:")).map_or(1, |i| i + 1);
            let mut unlisted = Vec::new();
            for o in outlines.iter().filter(|o| !listed.contains_key(o.entry.id.as_str())) {
                let kind = SiteKind::ChapterMissing { dir: o.dir.display().to_string() };
                findings.push(Finding::in_chapter(&o.entry.id, COURSE_FILE, parts_line, kind));
                unlisted.push(o.entry.clone());
            }
            if !unlisted.is_empty() {
                parts.push(Part { title: None, chapters: unlisted });
            }
        }
        _ => parts.push(Part {
            title: None,
            chapters: outlines.iter().map(|o| o.entry.clone()).collect(),
        }),
    }
    for o in outlines {
        findings.extend(o.findings.iter().cloned());
        for link in &o.links {
            if let Some(kind) = check_link(o, &link.dest, link.image, &by_id) {
                let finding = Finding::in_chapter(&o.entry.id, &link.file, link.line, kind);
                findings.push(finding.at_column(Some(link.column)));
            }
        }
    }
    // A chapter whose id carries no number is numbered by its place in the course.
    for (i, entry) in parts.iter_mut().flat_map(|p| p.chapters.iter_mut()).enumerate() {
        if entry.number.is_empty() {
            entry.number = (i + 1).to_string();
        }
    }
    let mut search = Vec::new();
    for entry in parts.iter().flat_map(|p| p.chapters.iter()) {
        let Some(o) = by_id.get(entry.id.as_str()) else { continue };
        let under = |id: Option<&str>| {
            o.text.iter().find(|s| s.id.as_deref() == id).map_or("", |s| s.text.as_str())
        };
        let before = under(None);
        let body =
            if before.is_empty() { o.about.clone() } else { format!("{} {before}", o.about) };
        search.push(SearchEntry {
            chapter: entry.title.clone(),
            text: entry.title.clone(),
            url: format!("{}/index.html", entry.id),
            body: body.trim().to_string(),
        });
        for h in &o.headings {
            search.push(SearchEntry {
                chapter: entry.title.clone(),
                text: html::decode_entities(&h.text),
                url: format!("{}/index.html#{}", entry.id, h.id),
                body: under(Some(&h.id)).to_string(),
            });
        }
        // The page's own colophon, unless the prose has one: where its regions are listed.
        if !o.headings.iter().any(|h| crate::page::toc::slug(&h.text) == "colophon") {
            search.push(SearchEntry {
                chapter: entry.title.clone(),
                text: "Colophon".to_string(),
                url: format!("{}/index.html#colophon-title", entry.id),
                body: o.colophon.clone(),
            });
        }
    }
    let base_url = course
        .and_then(|(c, _)| c.base_url.as_deref())
        .map(str::trim)
        .filter(|u| !u.is_empty())
        .map(|u| if u.ends_with('/') { u.to_string() } else { format!("{u}/") });
    Site { title, parts, findings, search, base_url }
}

/// The line of the `nth` (0-based) listing of `id` in the course file's text.
fn id_line(text: &str, id: &str, nth: usize) -> usize {
    let mut count = 0;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start().trim_start_matches("- ");
        if trimmed.starts_with("title:") || trimmed.starts_with('#') {
            continue;
        }
        let words =
            line.split(|c: char| !(c.is_alphanumeric() || "_.-".contains(c))).filter(|w| *w == id);
        for _ in words {
            if count == nth {
                return i + 1;
            }
            count += 1;
        }
    }
    1
}

/// Whether `dest` is left alone: a URL with a scheme (`https:`, `mailto:`) or `//host`.
fn external(dest: &str) -> bool {
    if dest.starts_with("//") {
        return true;
    }
    match dest.find(':') {
        Some(i) => {
            let scheme = &dest[..i];
            !scheme.is_empty()
                && scheme.chars().all(|c| c.is_ascii_alphanumeric() || "+.-".contains(c))
                && !scheme.contains('/')
        }
        None => false,
    }
}

/// What is wrong with the link `dest` of `from`'s prose, if anything.
fn check_link(
    from: &Outline,
    dest: &str,
    image: bool,
    chapters: &BTreeMap<&str, &Outline>,
) -> Option<SiteKind> {
    if external(dest) || dest.contains("{{") {
        return None;
    }
    let broken = |reason: String| Some(SiteKind::LinkBroken { link: dest.to_string(), reason });
    let known_ids = || chapters.keys().map(|s| s.to_string()).collect::<Vec<_>>();
    let check_anchor = |target: &Outline, fragment: Option<&str>| {
        let fragment = fragment.filter(|f| !f.is_empty())?;
        if target.anchors.contains(fragment) {
            return None;
        }
        let slugs: Vec<String> = target.headings.iter().map(|h| h.id.clone()).collect();
        broken(format!(
            "chapter `{}` has no heading `#{fragment}` (its headings: {})",
            target.entry.id,
            list(&slugs)
        ))
    };
    let (path, fragment) = match dest.split_once('#') {
        Some((p, f)) => (p, Some(f)),
        None => (dest, None),
    };
    let path = path.split('?').next().unwrap_or_default();
    if let Some(id) = path.strip_prefix("@/") {
        let id = id.trim_end_matches('/');
        return match chapters.get(id) {
            Some(target) => check_anchor(target, fragment),
            None => broken(format!("no chapter has id `{id}` (known: {})", list(&known_ids()))),
        };
    }
    if path.is_empty() {
        return check_anchor(from, fragment);
    }
    if path.starts_with('/') {
        return broken(
            "a path from the server's root depends on where the site is served; write `@/<id>` or a path relative to the page".to_string(),
        );
    }
    // Resolve against the page's directory, `OUT/<id>/`.
    let mut segments: Vec<&str> = vec![from.entry.id.as_str()];
    for segment in path.split('/') {
        match segment {
            "" | "." => {}
            ".." => {
                if segments.pop().is_none() {
                    return broken("it leads outside the site".to_string());
                }
            }
            s => segments.push(s),
        }
    }
    let site_files = ["index.html", "style.css", "chapter.js", "search.js", "search-index.js"];
    match segments.as_slice() {
        [] => None,
        [file] if site_files.contains(file) => None,
        [id] | [id, "index.html"] => match chapters.get(id) {
            Some(target) => check_anchor(target, fragment),
            None if image => missing_asset(from, dest, &segments),
            None => broken(format!(
                "the site has no page `{id}` (its chapters: {})",
                list(&known_ids())
            )),
        },
        [id, file] if chapters.contains_key(id) && site_files.contains(file) => None,
        [id, dir, rest @ ..] if *dir == ASSETS_DIR && !rest.is_empty() => match chapters.get(id) {
            Some(target) => {
                let file = target.abs_dir.join(ASSETS_DIR).join(rest.join("/"));
                if std::fs::symlink_metadata(&file).is_ok_and(|m| m.is_file()) {
                    None
                } else {
                    Some(SiteKind::AssetMissing {
                        link: dest.to_string(),
                        path: target
                            .dir
                            .join(ASSETS_DIR)
                            .join(rest.join("/"))
                            .display()
                            .to_string(),
                    })
                }
            }
            None => {
                broken(format!("the site has no chapter `{id}` (known: {})", list(&known_ids())))
            }
        },
        _ => missing_asset(from, dest, &segments),
    }
}

/// A relative link that is neither a page nor a file of `assets/`.
fn missing_asset(from: &Outline, dest: &str, segments: &[&str]) -> Option<SiteKind> {
    let rest = segments.iter().skip(1).copied().collect::<Vec<_>>().join("/");
    Some(SiteKind::LinkBroken {
        link: dest.to_string(),
        reason: format!(
            "the site has no such file; put it in {} and write `{ASSETS_DIR}/{rest}`, or link a chapter with `@/<id>`",
            from.dir.join(ASSETS_DIR).display()
        ),
    })
}

impl Site {
    /// Every chapter, in course order.
    pub fn order(&self) -> Vec<&Entry> {
        self.parts.iter().flat_map(|p| p.chapters.iter()).collect()
    }

    /// The links of chapter `id`'s page.
    pub fn nav(&self, id: &str) -> Nav {
        let order = self.order();
        let at = order.iter().position(|e| e.id == id);
        Nav {
            course: self.title.clone(),
            index: "../index.html".to_string(),
            prev: at.and_then(|i| i.checked_sub(1)).map(|i| order[i].clone()),
            next: at.and_then(|i| order.get(i + 1)).map(|e| (*e).clone()),
            current: at.map(|i| order[i].clone()),
            part: self
                .parts
                .iter()
                .find(|p| p.chapters.iter().any(|e| e.id == id))
                .and_then(|p| p.title.clone()),
            parts: self.parts.clone(),
        }
    }

    /// The findings that concern `prose` (a chapter's prose file).
    pub fn findings_of<'a>(&'a self, prose: &'a Path) -> impl Iterator<Item = &'a Finding> + 'a {
        self.findings.iter().filter(move |f| f.path == prose)
    }

    /// The findings of the course file.
    pub fn course_findings(&self) -> impl Iterator<Item = &Finding> {
        self.findings.iter().filter(|f| f.path == Path::new(COURSE_FILE))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn external_links_are_left_alone() {
        assert!(external("https://example.org/a#b") && external("mailto:a@b.c"));
        assert!(external("//cdn.example.org/x.js"));
        assert!(!external("../ch2/index.html") && !external("@/ch2") && !external("a/b:c"));
    }

    #[test]
    fn a_chapters_number_comes_from_its_id() {
        assert_eq!(id_number("ch4.2-corrections").as_deref(), Some("4.2"));
        assert_eq!(id_number("ch12").as_deref(), Some("12"));
        assert_eq!(id_number("ch3.").as_deref(), Some("3"));
        for id in ["ch-demo", "count-intro", "chapter1", "ch4x", "ch..2"] {
            assert_eq!(id_number(id), None, "{id}");
        }
    }

    #[test]
    fn ids_are_found_at_their_listing() {
        let text = "title: a\nparts:\n  - title: one a\n    chapters: [a, b]\n  - title: two\n    chapters:\n      - a\n";
        assert_eq!(id_line(text, "a", 0), 4);
        assert_eq!(id_line(text, "a", 1), 7);
        assert_eq!(id_line(text, "b", 0), 4);
    }
}
