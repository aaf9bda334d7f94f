//! Render a chapter to `OUT/<id>/index.html` (with `style.css`, `chapter.js` and a copy of
//! its `assets/`), then write its `chapter.lock`; render the course's index to
//! `OUT/index.html`.
//!
//! The templates, css and js in `templates/` are compiled into the binary with
//! `include_str!`, so the tool works from any directory; a course overrides any of them
//! by name from `chapter/templates/` (as a Zola theme's templates are overridden). A
//! chapter's own templates are rendered by the snapshot (see [`shortcodes`]), so the gate
//! sees their problems; this module places their output.
//!
//! [`shortcodes`]: crate::prose::shortcodes Tera autoescapes every value;
//! code is highlighted server-side by syntect into class-based spans (syntect escapes
//! every character). The output has no timestamps and everything in it is sorted, so
//! rendering twice gives the same bytes.
//!
//! Entry points: [`render_chapter`] and [`render_index`], with a [`RenderContext`] built
//! once per run.

use std::collections::BTreeMap;
use std::io;
use std::path::{Path, PathBuf};

use serde::Serialize;
use syntect::html::{ClassStyle, ClassedHTMLGenerator};
use syntect::parsing::SyntaxSet;
use syntect::util::LinesWithEndings;

use crate::diagnostics::Finding;
use crate::model::lock::{self, Lock, Mode};
use crate::model::snapshot::{Snapshot, SourceFile};
use crate::page::content;
use crate::page::site::{self, Nav, Site};
use crate::prose::document::DirectiveKind;
use crate::prose::finding::ProseKind;
use crate::tree::fingerprint::Fingerprint;
use crate::tree::region::Region;

const BASE_HTML: &str = include_str!("../../templates/base.html");
const CHAPTER_HTML: &str = include_str!("../../templates/chapter.html");
const PANEL_HTML: &str = include_str!("../../templates/panel.html");
const WALLCLOCK_HTML: &str = include_str!("../../templates/wallclock.html");
const INDEX_HTML: &str = include_str!("../../templates/index.html");
const NOT_FOUND_HTML: &str = include_str!("../../templates/404.html");
const PRINT_HTML: &str = include_str!("../../templates/print.html");
const STYLE_CSS: &str = include_str!("../../templates/style.css");
const CHAPTER_JS: &str = include_str!("../../templates/chapter.js");
const SEARCH_JS: &str = include_str!("../../templates/search.js");

/// Ids the built-in page uses itself, which a heading of the prose may not take.
pub const RESERVED_IDS: &[&str] = &[
    "content",
    "chapter",
    "objectives-title",
    "wall-clock",
    "read-the-code",
    "read-title",
    "colophon-title",
    "provenance",
];

/// Class prefix for highlighted code, so theme classes cannot clash with the page's.
const CLASS_STYLE: ClassStyle = ClassStyle::SpacedPrefixed { prefix: "hl-" };

/// Where highlighted code is kept between renders, under the repository root (build
/// output: `cargo clean` clears it, and it is never committed).
pub const HIGHLIGHT_CACHE: &str = "target/chapterkit/highlight";

/// The syntect theme the page's code colours come from, in the light scheme.
const THEME: &str = "InspiredGitHub";
/// The syntect theme of the dark scheme.
const DARK_THEME: &str = "base16-ocean.dark";

/// Everything a render run loads once: templates, syntaxes, the stylesheet.
pub struct RenderContext {
    tera: tera::Tera,
    syntaxes: SyntaxSet,
    css: String,
    /// Highlighted code from earlier runs (see [`HIGHLIGHT_CACHE`]), and what makes this
    /// binary's highlighting its own.
    cache: Option<(PathBuf, String)>,
    /// The directory chapters are rendered into (`<id>/index.html` below it).
    pub out_dir: PathBuf,
}

/// What rendering one chapter wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rendered {
    /// The page.
    pub index: PathBuf,
    /// The lock, relative to the repository root.
    pub lock: PathBuf,
    /// How many code panels the page has.
    pub panels: usize,
    /// How many regions the lock lists.
    pub regions: usize,
    /// The chapter as the course's one page shows it.
    pub print: PrintChapter,
}

/// One chapter of the course's one page (see [`render_print`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct PrintChapter {
    /// `meta.yaml` `id`, the chapter's anchor on the page.
    pub id: String,
    /// Its number, as its page shows it.
    pub number: String,
    /// Its title, subtitle and objectives.
    pub title: String,
    /// See [`PrintChapter::title`].
    pub subtitle: Option<String>,
    /// See [`PrintChapter::title`].
    pub objectives: Vec<String>,
    /// Its page's article, not yet scoped (see [`crate::page::print::scope`]).
    pub body: String,
    /// Whether it has its own stylesheet (`assets/chapter.css`).
    pub stylesheet: bool,
}

/// Why a chapter could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The chapter has problems the gate reports; nothing was written.
    #[error("chapter `{chapter}` has {} problem(s); fix them (see above), then run `cargo xtask render-chapter {chapter}` again", findings.len())]
    Findings {
        /// The chapter id.
        chapter: String,
        /// The problems.
        findings: Vec<Finding>,
    },
    /// An output file could not be written.
    #[error("{}: {source}; check that the directory is writable", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// A built-in template failed to render (a bug in `templates/`).
    #[error("template `{name}` failed: {message}; fix templates/{name} and rebuild")]
    Template {
        /// The template.
        name: String,
        /// Tera's explanation.
        message: String,
    },
    /// Syntax highlighting failed.
    #[error("highlighting `{file}#{region}` failed: {message}; report it with the region's text")]
    Highlight {
        /// The file.
        file: String,
        /// The region.
        region: String,
        /// Syntect's explanation.
        message: String,
    },
}

/// The built-in templates, by name.
pub const BUILT_IN: [(&str, &str); 7] = [
    ("base.html", BASE_HTML),
    ("chapter.html", CHAPTER_HTML),
    ("panel.html", PANEL_HTML),
    ("wallclock.html", WALLCLOCK_HTML),
    ("index.html", INDEX_HTML),
    ("404.html", NOT_FOUND_HTML),
    ("print.html", PRINT_HTML),
];

/// Where a course overrides built-in templates, under the repository root.
pub const OVERRIDES_DIR: &str = "chapter/templates";

/// A chapter's own stylesheet and script, in its `assets/`: when a chapter has them, its
/// page links them after the tool's `style.css` and `chapter.js`, for the markup of its
/// own sections.
pub const OWN_STYLESHEET: &str = "chapter.css";
/// See [`OWN_STYLESHEET`].
pub const OWN_SCRIPT: &str = "chapter.js";

impl RenderContext {
    /// Load the templates (the built-in ones, with `root`'s overrides), the syntax
    /// definitions and the theme, once per run.
    pub fn new(out_dir: impl Into<PathBuf>, root: &Path) -> Result<RenderContext, RenderError> {
        let (tera, _) = load_templates(root)?;
        let themes = syntect::highlighting::ThemeSet::load_defaults();
        let theme_css = match (themes.themes.get(THEME), themes.themes.get(DARK_THEME)) {
            (Some(light), Some(dark)) => crate::page::theme::code_css(light, dark, CLASS_STYLE)
                .map_err(|message| RenderError::Template { name: "style.css".into(), message })?,
            _ => String::new(),
        };
        let css = format!(
            "{STYLE_CSS}\n/* Code colours: generated from the {THEME} (light) and {DARK_THEME} (dark) syntect themes, each colour at WCAG AA contrast on the code's background. */\n{theme_css}"
        );
        // The cache belongs to this very binary: another build (another syntect, other
        // grammars) highlights afresh.
        let cache = std::env::current_exe()
            .and_then(std::fs::metadata)
            .ok()
            .and_then(|m| {
                let modified = m.modified().ok()?.duration_since(std::time::UNIX_EPOCH).ok()?;
                Some(format!("{}:{}:{}", m.len(), modified.as_nanos(), THEME))
            })
            .map(|identity| (root.join(HIGHLIGHT_CACHE), identity));
        Ok(RenderContext {
            tera,
            syntaxes: SyntaxSet::load_defaults_newlines(),
            css,
            cache,
            out_dir: out_dir.into(),
        })
    }

    /// Highlight `text` (a region of `file`) as class-based HTML; every character escaped.
    fn highlight(&self, file: &str, region: &Region) -> Result<String, RenderError> {
        let ext = Path::new(file).extension().and_then(|e| e.to_str()).unwrap_or("");
        let syntax = self
            .syntaxes
            .find_syntax_by_extension(ext)
            .unwrap_or_else(|| self.syntaxes.find_syntax_plain_text());
        self.highlight_with(syntax, &region.text).map_err(|message| RenderError::Highlight {
            file: file.to_string(),
            region: region.name.clone(),
            message,
        })
    }

    /// Highlight a fenced block of the prose whose language is `lang` (a name or an
    /// extension syntect knows: `python`, `py`, `rust`); None for a language it does not.
    fn highlight_fenced(&self, lang: &str, code: &str) -> Option<String> {
        let syntax = self.syntaxes.find_syntax_by_token(lang)?;
        self.highlight_with(syntax, code).ok()
    }

    fn highlight_with(
        &self,
        syntax: &syntect::parsing::SyntaxReference,
        text: &str,
    ) -> Result<String, String> {
        // Highlighting is most of a render's time, and most code has not changed since the
        // last render: the same text, syntax and binary give the same HTML.
        let cached = self.cache.as_ref().map(|(dir, identity)| {
            let key = Fingerprint::of(format!("{identity}\0{}\0{text}", syntax.name)).hex();
            dir.join(&key[..2]).join(&key)
        });
        if let Some(html) = cached.as_ref().and_then(|p| std::fs::read_to_string(p).ok()) {
            return Ok(html);
        }
        let html = self.highlight_fresh(syntax, text)?;
        if let Some(path) = cached {
            // Best effort, atomic: a failed write costs the next run a highlight, no more.
            if let Some(dir) = path.parent() {
                let tmp = path.with_extension(format!("tmp{}", std::process::id()));
                let written = std::fs::create_dir_all(dir)
                    .and_then(|_| std::fs::write(&tmp, &html))
                    .and_then(|_| std::fs::rename(&tmp, &path));
                if written.is_err() {
                    let _ = std::fs::remove_file(&tmp);
                }
            }
        }
        Ok(html)
    }

    fn highlight_fresh(
        &self,
        syntax: &syntect::parsing::SyntaxReference,
        text: &str,
    ) -> Result<String, String> {
        let mut generator =
            ClassedHTMLGenerator::new_with_class_style(syntax, &self.syntaxes, CLASS_STYLE);
        for line in LinesWithEndings::from(text) {
            generator
                .parse_html_for_line_which_includes_newline(line)
                .map_err(|e| e.to_string())?;
        }
        Ok(generator.finalize())
    }

    fn render_template(&self, name: &str, context: &tera::Context) -> Result<String, RenderError> {
        render_with(&self.tera, name, context)
    }
}

fn render_with(
    tera: &tera::Tera,
    name: &str,
    context: &tera::Context,
) -> Result<String, RenderError> {
    tera.render(name, context)
        .map_err(|e| RenderError::Template { name: name.to_string(), message: chain(&e) })
}

/// The built-in templates with `root`'s overrides, and the overrides' paths (relative to
/// `root`) and texts: what renders a page, without the syntaxes and styles a page with
/// code needs.
pub fn load_templates(root: &Path) -> Result<(tera::Tera, Vec<(PathBuf, String)>), RenderError> {
    let mut templates: Vec<(String, String)> =
        BUILT_IN.iter().map(|(n, t)| (n.to_string(), t.to_string())).collect();
    let mut overrides = Vec::new();
    for (name, text) in &mut templates {
        let path = Path::new(OVERRIDES_DIR).join(name.as_str());
        match std::fs::read_to_string(root.join(&path)) {
            Ok(own) => {
                *text = own.clone();
                overrides.push((path, own));
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(source) => return Err(RenderError::Io { path: root.join(path), source }),
        }
    }
    let mut tera = tera::Tera::default();
    // Autoescaping is on for `.html` templates (tera's default).
    tera.add_raw_templates(templates.iter().map(|(n, t)| (n.as_str(), t.as_str())))
        .map_err(|e| RenderError::Template { name: "chapter.html".into(), message: chain(&e) })?;
    Ok((tera, overrides))
}

fn chain(e: &dyn std::error::Error) -> String {
    let mut parts = vec![e.to_string()];
    let mut source = e.source();
    while let Some(s) = source {
        parts.push(s.to_string());
        source = s.source();
    }
    parts.join(": ")
}

#[derive(Serialize)]
struct Panel<'a> {
    id: String,
    file: &'a str,
    region: &'a str,
    first: usize,
    last: usize,
    hash: String,
    short: String,
    code: String,
    unmeasured: bool,
}

#[derive(Serialize)]
struct ColophonFile {
    file: String,
    artifact: bool,
    regions: Vec<ColophonRegion>,
}

#[derive(Serialize)]
struct ColophonRegion {
    name: String,
    first: usize,
    last: usize,
    hash: String,
    /// The id of the first panel that shows the region, if any.
    panel: Option<String>,
}

/// Render `snapshot`'s chapter into `ctx.out_dir/<id>/` with the course links of `nav`,
/// copy its assets there, then write its `chapter.lock`. Refuses (writing nothing) when
/// `findings` (what reading and checking the chapter found) hold an error.
pub fn render_chapter(
    ctx: &RenderContext,
    snapshot: &Snapshot,
    findings: &[Finding],
    nav: &Nav,
) -> Result<Rendered, RenderError> {
    let id = snapshot.id().to_string();
    let refuse = |findings: Vec<Finding>| RenderError::Findings { chapter: id.clone(), findings };
    if findings.iter().any(Finding::is_error) {
        return Err(refuse(findings.iter().filter(|f| f.is_error()).cloned().collect()));
    }
    let (Some(expanded), Some(prose)) = (&snapshot.expanded, &snapshot.prose) else {
        return Err(refuse(Vec::new()));
    };

    // Panels, in page order; `shown` remembers the first panel of each region.
    let mut shown: BTreeMap<(String, String), String> = BTreeMap::new();
    let mut count = 0usize;
    let mut highlight = |lang: &str, code: &str| ctx.highlight_fenced(lang, code);
    let content = content::render(
        expanded,
        &snapshot.sections,
        RESERVED_IDS,
        |kind| {
            let Some((source, region)) = shown_region(snapshot, kind) else {
                let DirectiveKind::IncludeByRegion { file, region, .. } = kind;
                let (file, region, known) = (file.clone(), region.clone(), Vec::new());
                let kind = ProseKind::IncludeUnknownRegion { file, region, known };
                return Err(refuse(vec![Finding::in_chapter(&id, &prose.path, 1, kind)]));
            };
            count += 1;
            let panel_id = format!("panel-{count}");
            shown
                .entry((source.resolved.key.clone(), region.name.clone()))
                .or_insert(panel_id.clone());
            let DirectiveKind::IncludeByRegion { unmeasured, .. } = kind;
            panel(ctx, source, region, panel_id, *unmeasured)
        },
        &mut highlight,
        &|code| {
            let index = snapshot.index.as_ref()?;
            let id = crate::prose::coderef::sibling_page(code, index)?;
            Some(format!("../{id}/index.html"))
        },
    )?;
    let (body, toc) = (content.body, content.toc);
    let colophon = colophon(snapshot, &shown);
    let lock = Lock::compute(snapshot);

    // The chapter's number as the course shows it (its id without a course around it).
    let number = nav.current.as_ref().map_or(snapshot.id(), |e| e.number.as_str());
    let page = PageContext {
        meta: &snapshot.chapter.meta,
        number,
        nav,
        body: &body,
        toc: &toc,
        colophon: &colophon,
        data: serde_json::to_value(crate::page::data::build(snapshot)).unwrap_or_default(),
        assets: own_assets(&snapshot.chapter.abs_dir().join(site::ASSETS_DIR)),
    };
    let html = ctx.render_template("chapter.html", &page.context())?;

    let dir = ctx.out_dir.join(&id);
    let io_error = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RenderError::Io { path, source }
    };
    std::fs::create_dir_all(&dir).map_err(io_error(&dir))?;
    let index = dir.join("index.html");
    for (path, bytes) in [
        (index.clone(), html.as_bytes()),
        (dir.join("style.css"), ctx.css.as_bytes()),
        (dir.join("chapter.js"), CHAPTER_JS.as_bytes()),
    ] {
        crate::atomic::write(&path, bytes).map_err(io_error(&path))?;
    }
    copy_assets(&snapshot.chapter.abs_dir().join(site::ASSETS_DIR), &dir.join(site::ASSETS_DIR))?;
    write_linked(snapshot, &dir)?;
    lock::sync(snapshot, Mode::Write)
        .map_err(|e| RenderError::Io { path: e.path, source: e.source })?;
    let meta = &snapshot.chapter.meta;
    let print = PrintChapter {
        id: id.clone(),
        number: number.to_string(),
        title: meta.title.clone(),
        subtitle: meta.subtitle.clone(),
        objectives: meta.objectives.clone(),
        body,
        stylesheet: own_assets(&snapshot.chapter.abs_dir().join(site::ASSETS_DIR))["stylesheet"]
            .is_string(),
    };
    Ok(Rendered {
        index,
        lock: snapshot.chapter.dir.join(lock::LOCK_FILE),
        panels: count,
        regions: lock.regions.values().map(|r| r.len()).sum(),
        print,
    })
}

/// What a chapter page's template is given.
struct PageContext<'a> {
    meta: &'a crate::tree::chapter::Meta,
    number: &'a str,
    nav: &'a Nav,
    body: &'a str,
    toc: &'a [crate::page::toc::Heading],
    colophon: &'a [ColophonFile],
    data: serde_json::Value,
    assets: serde_json::Value,
}

impl PageContext<'_> {
    fn context(&self) -> tera::Context {
        let mut context = tera::Context::new();
        context.insert("meta", self.meta);
        context.insert("body", self.body);
        context.insert("colophon", self.colophon);
        context.insert("version", env!("CARGO_PKG_VERSION"));
        context.insert("toc", self.toc);
        context.insert("toc_tree", &crate::page::toc::nest(self.toc));
        // The slugs of the page's own headings: a built-in section the prose has is left out.
        let own: Vec<String> = self.toc.iter().map(|h| crate::page::toc::slug(&h.text)).collect();
        context.insert("own_headings", &own);
        context.insert("nav", self.nav);
        context.insert("number", self.number);
        context.insert("page", &self.data);
        context.insert("assets", &self.assets);
        context
    }
}

/// The page around a chapter, as its reader gets it, with nothing of the chapter's own in
/// it: the course's templates (with its overrides) rendering the navigation, the sidebar
/// and the course's title, while the chapter's body, table of contents, colophon and data
/// are empty, its meta.yaml strings blank, and every chapter number the tool prints blank.
/// What text is left reached the page from outside the chapter.
pub fn surroundings(
    templates: &tera::Tera,
    meta: &crate::tree::chapter::Meta,
    nav: &Nav,
) -> Result<String, RenderError> {
    let blank = crate::tree::chapter::Meta {
        title: String::new(),
        subtitle: None,
        course: None,
        phase: None,
        objectives: Vec::new(),
        ..meta.clone()
    };
    let mut nav = nav.clone();
    let entries = nav.parts.iter_mut().flat_map(|p| p.chapters.iter_mut());
    for entry in entries.chain(&mut nav.prev).chain(&mut nav.next).chain(&mut nav.current) {
        entry.number.clear();
        if entry.id == meta.id {
            entry.title.clear();
            entry.subtitle = None;
        }
    }
    let page = PageContext {
        meta: &blank,
        number: "",
        nav: &nav,
        body: "",
        toc: &[],
        colophon: &[],
        data: serde_json::json!({
            "artifact": { "repo_path": "", "lines": 0 },
            "records": [],
            "experiments": [],
            "measure_command": "",
            "wallclock": { "rows": [], "file": "" },
        }),
        assets: serde_json::json!({}),
    };
    render_with(templates, "chapter.html", &page.context())
}

/// The source file and the region an include directive shows (None when the directive
/// only appears after the tera pass, produced by a template expression: directives were
/// validated on the original source, and such a one is not allowed).
fn shown_region<'s>(
    snapshot: &'s Snapshot,
    kind: &DirectiveKind,
) -> Option<(&'s SourceFile, &'s Region)> {
    let DirectiveKind::IncludeByRegion { file, region, .. } = kind;
    let source = snapshot.files.get(&snapshot.chapter.resolve(file).ok()?.key)?;
    Some((source, source.regions.get(region.as_deref()?)?))
}

/// One code panel: `region` of `source`, highlighted, with its fingerprint.
fn panel(
    ctx: &RenderContext,
    source: &SourceFile,
    region: &Region,
    id: String,
    unmeasured: bool,
) -> Result<String, RenderError> {
    let fp = Fingerprint::of(&region.text);
    let panel = Panel {
        id,
        file: &source.resolved.key,
        region: &region.name,
        first: region.first_text_line(),
        last: region.end_line.saturating_sub(1).max(region.first_text_line()),
        hash: fp.hex(),
        short: fp.short(),
        code: ctx.highlight(&source.resolved.key, region)?,
        unmeasured,
    };
    let context = tera::Context::from_serialize(&panel)
        .map_err(|e| RenderError::Template { name: "panel.html".into(), message: chain(&e) })?;
    ctx.render_template("panel.html", &context)
}

/// The colophon: every region the lock records, shown or not (`shown`: the first panel of
/// each region, by file and name), the artifact first, then the other files in key order.
fn colophon(snapshot: &Snapshot, shown: &BTreeMap<(String, String), String>) -> Vec<ColophonFile> {
    let mut colophon: Vec<ColophonFile> = snapshot
        .files
        .iter()
        .map(|(key, file)| ColophonFile {
            file: key.clone(),
            artifact: snapshot.artifact.as_deref() == Some(key.as_str()),
            regions: file
                .regions
                .regions
                .iter()
                .map(|r| ColophonRegion {
                    name: r.name.clone(),
                    first: r.first_text_line(),
                    last: r.end_line.saturating_sub(1).max(r.first_text_line()),
                    hash: Fingerprint::of(&r.text).hex(),
                    panel: shown.get(&(key.clone(), r.name.clone())).cloned(),
                })
                .collect(),
        })
        .collect();
    colophon.sort_by_key(|f| !f.artifact);
    colophon
}

/// What `chapter.html` links of the chapter's `assets/` (the directory `dir`): its own
/// stylesheet and script, by file name, each only when it is a file (a symlink is not
/// copied, so it is not linked either).
fn own_assets(dir: &Path) -> serde_json::Value {
    let present = |name: &'static str| {
        std::fs::symlink_metadata(dir.join(name)).is_ok_and(|m| m.is_file()).then_some(name)
    };
    serde_json::json!({ "stylesheet": present(OWN_STYLESHEET), "script": present(OWN_SCRIPT) })
}

/// Copy the files under `from` (a chapter's `assets/`) to `to`, in name order, after
/// removing what an earlier render left in `to`. Symlinks are not followed or copied.
fn copy_assets(from: &Path, to: &Path) -> Result<(), RenderError> {
    let io_error = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RenderError::Io { path, source }
    };
    if to.exists() {
        std::fs::remove_dir_all(to).map_err(io_error(to))?;
    }
    if !from.is_dir() {
        return Ok(());
    }
    for entry in walkdir::WalkDir::new(from).sort_by_file_name() {
        let entry = entry.map_err(|e| RenderError::Io {
            path: from.to_path_buf(),
            source: e.into_io_error().unwrap_or_else(|| io::Error::other("filesystem loop")),
        })?;
        if !entry.file_type().is_file() {
            continue;
        }
        let rel = entry.path().strip_prefix(from).unwrap_or(entry.path());
        let target = to.join(rel);
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(io_error(parent))?;
        }
        let bytes = std::fs::read(entry.path()).map_err(io_error(entry.path()))?;
        crate::atomic::write(&target, &bytes).map_err(io_error(&target))?;
    }
    Ok(())
}

/// Write the files the chapter's templates linked (`link_script`, `link_base64`) into
/// `dir/files/`, after removing what an earlier render left there.
fn write_linked(snapshot: &Snapshot, dir: &Path) -> Result<(), RenderError> {
    let to = dir.join(crate::prose::embed::LINKED_DIR);
    if to.exists() {
        std::fs::remove_dir_all(&to)
            .map_err(|source| RenderError::Io { path: to.clone(), source })?;
    }
    let linked = snapshot.loaded.as_ref().map(|l| l.linked().files()).unwrap_or_default();
    for (url, bytes) in linked {
        let path = dir.join(&url);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .map_err(|source| RenderError::Io { path: parent.to_path_buf(), source })?;
        }
        crate::atomic::write(&path, &bytes).map_err(|source| RenderError::Io { path, source })?;
    }
    Ok(())
}

/// The site map a search engine reads, written when the course gives its `base_url`.
pub const SITEMAP: &str = "sitemap.xml";

/// `sitemap.xml`: the index and every chapter's page, in course order, under `base` (no
/// dates, so the same course gives the same bytes).
fn sitemap(base: &str, site: &Site) -> String {
    let escape = |s: &str| {
        s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
    };
    let mut out = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<urlset xmlns=\"http://www.sitemaps.org/schemas/sitemap/0.9\">\n",
    );
    out.push_str(&format!("  <url><loc>{}index.html</loc></url>\n", escape(base)));
    for entry in site.order() {
        out.push_str(&format!(
            "  <url><loc>{}{}/index.html</loc></url>\n",
            escape(base),
            escape(&entry.id)
        ));
    }
    out.push_str("</urlset>\n");
    out
}

/// Render the course's index, `ctx.out_dir/index.html` (with its `style.css`, and the
/// search: `search.js` and the index of every heading, `search-index.js`): the
/// course's title and parts, each chapter linked with its title, subtitle and how many
/// objectives it has.
pub fn render_index(ctx: &RenderContext, site: &Site) -> Result<PathBuf, RenderError> {
    let mut context = tera::Context::new();
    context.insert("course", &site.title);
    context.insert("parts", &site.parts);
    context.insert("version", env!("CARGO_PKG_VERSION"));
    // base.html's title block reads `meta.title`.
    context.insert("meta", &serde_json::json!({ "title": site.title }));
    let html = ctx.render_template("index.html", &context)?;
    let dir = &ctx.out_dir;
    std::fs::create_dir_all(dir).map_err(|source| RenderError::Io { path: dir.clone(), source })?;
    let index = dir.join("index.html");
    // A script, not JSON: a page opened from disk may not fetch a file next to it.
    let entries = serde_json::to_string(&site.search)
        .map_err(|e| RenderError::Template {
            name: "search-index.js".into(),
            message: e.to_string(),
        })?
        .replace("</", "<\\/");
    let search_index = format!("window.CHAPTERKIT_SEARCH = {entries};\n");
    // The page a host shows for an address the site does not have: its links from the
    // site's base URL when the course gives one (the page may be served at any depth),
    // else from the site's root.
    let root = site.base_url.as_ref().map_or(String::new(), |url| {
        url.split_once("://")
            .and_then(|(_, rest)| rest.find('/').map(|at| rest[at..].to_string()))
            .unwrap_or_else(|| "/".to_string())
    });
    context.insert("root", &root);
    let not_found = ctx.render_template("404.html", &context)?;
    let sitemap_path = dir.join(SITEMAP);
    if let Some(base) = &site.base_url {
        crate::atomic::write(&sitemap_path, sitemap(base, site).as_bytes())
            .map_err(|source| RenderError::Io { path: sitemap_path.clone(), source })?;
    } else if sitemap_path.exists() {
        std::fs::remove_file(&sitemap_path)
            .map_err(|source| RenderError::Io { path: sitemap_path.clone(), source })?;
    }
    for (path, bytes) in [
        (index.clone(), html.as_bytes()),
        (dir.join("404.html"), not_found.as_bytes()),
        (dir.join("style.css"), ctx.css.as_bytes()),
        (dir.join("chapter.js"), CHAPTER_JS.as_bytes()),
        (dir.join("search.js"), SEARCH_JS.as_bytes()),
        (dir.join("search-index.js"), search_index.as_bytes()),
    ] {
        crate::atomic::write(&path, bytes).map_err(|source| RenderError::Io { path, source })?;
    }
    Ok(index)
}

/// The course on one page, `ctx.out_dir/print.html`: `chapters` (every chapter of `site`,
/// in course order) with their titles, objectives and text, for printing or a PDF (see
/// [`crate::page::print`]).
pub fn render_print(
    ctx: &RenderContext,
    site: &Site,
    chapters: &[PrintChapter],
) -> Result<PathBuf, RenderError> {
    let ids: Vec<&str> = chapters.iter().map(|c| c.id.as_str()).collect();
    let scoped: Vec<PrintChapter> = chapters
        .iter()
        .map(|c| PrintChapter {
            body: crate::page::print::scope(&c.body, &c.id, &ids),
            ..c.clone()
        })
        .collect();
    let mut context = tera::Context::new();
    context.insert("course", &site.title);
    context.insert("chapters", &scoped);
    context.insert("version", env!("CARGO_PKG_VERSION"));
    context.insert("meta", &serde_json::json!({ "title": site.title }));
    let html = ctx.render_template("print.html", &context)?;
    let path = ctx.out_dir.join(PRINT);
    crate::atomic::write(&path, html.as_bytes())
        .map_err(|source| RenderError::Io { path: path.clone(), source })?;
    Ok(path)
}

/// The course on one page, in the site's root.
pub const PRINT: &str = "print.html";
