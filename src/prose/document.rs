//! The chapter's prose: `prose/chapter.md`, CommonMark with include directives.
//!
//! An include directive is a fenced code block whose only line is
//! `[include-by-region: FILE#REGION]`; it becomes a code panel. Directives are parsed into
//! a typed model ([`Directive`]) with their byte span and line before anything uses them.
//!
//! The pipeline: [`parse`] reads the source and finds the directives (lines refer to the
//! original file); [`Prose::expand`] renders the source through tera with a context the
//! caller supplies (the seam for data bindings), leaving code blocks, inline code and
//! directives untouched; [`to_html`] turns the expanded markdown into HTML, asking the
//! caller for each directive's panel.

use std::ops::Range;
use std::path::{Path, PathBuf};

use pulldown_cmark::{CodeBlockKind, Event, LinkType, Options, Parser, Tag, TagEnd};

use crate::located::{line_of, Locator};
use crate::nesting;
use crate::prose::markers::{BOUND, HOLDS, HOLDS_NOT, PROTECTED, TAG};

/// Where the prose lives inside a chapter directory.
pub const PROSE_FILE: &str = "prose/chapter.md";

/// The include directive's opening text.
const INCLUDE: &str = "[include-by-region:";

/// A template's source with each print expression (`{{ ... }}`) between the [`BOUND`]
/// marks, except a `| safe` print: what it shows (a file's text, markdown)
/// was typed, and the typed-number check reads it. A `{{-` or `-}}` keeps trimming the
/// whitespace it trims. `{% raw %}` blocks are left alone.
pub fn mark_prints(src: &str) -> String {
    let mut out = String::with_capacity(src.len() + 64);
    let mut at = 0;
    let mut raw = false;
    let mut index = 0usize;
    while let Some(found) = src[at..].find('{') {
        let open = at + found;
        let (is_print, close) = match src.get(open..open + 2) {
            Some("{{") => (true, "}}"),
            Some("{%") | Some("{#") => {
                (false, if &src[open..open + 2] == "{%" { "%}" } else { "#}" })
            }
            _ => {
                out.push_str(&src[at..open + 1]);
                at = open + 1;
                continue;
            }
        };
        let Some(end) = src[open + 2..].find(close).map(|e| open + 2 + e + 2) else { break };
        let inner = src[open + 2..end - 2].trim_matches('-').trim();
        if !is_print {
            let word = inner.split_whitespace().next().unwrap_or("");
            if word == "raw" {
                raw = true;
            } else if word == "endraw" {
                raw = false;
            }
            out.push_str(&src[at..end]);
            at = end;
            continue;
        }
        // A `safe` print anywhere in the filter chain (`| safe | trim`, `|  safe`).
        let safe = inner.split('|').skip(1).any(|f| f.trim() == "safe");
        if raw || safe {
            out.push_str(&src[at..end]);
            at = end;
            continue;
        }
        // The open mark before any whitespace `{{-` trims, the close mark after any `-}}` trims.
        let mark_at = if src[open..].starts_with("{{-") {
            src[..open].trim_end().len().max(at)
        } else {
            open
        };
        out.push_str(&src[at..mark_at]);
        out.push(BOUND.open);
        out.push_str(&TAG.around(&index.to_string()));
        index += 1;
        out.push_str(&src[mark_at..end]);
        let after = if src[..end].ends_with("-}}") {
            src.len() - src[end..].trim_start().len()
        } else {
            end
        };
        out.push_str(&src[end..after]);
        out.push(BOUND.close);
        at = after;
    }
    out.push_str(&src[at..]);
    out
}

/// The characters the tool writes between its passes, which a prose may not hold.
const RESERVED: [char; 8] = [
    PROTECTED.open,
    PROTECTED.close,
    BOUND.open,
    BOUND.close,
    TAG.open,
    TAG.close,
    HOLDS,
    HOLDS_NOT,
];

/// `text` without the [`BOUND_OPEN`] and [`BOUND_CLOSE`] marks.
pub fn unmark(text: &str) -> String {
    // Two searches for one character each, which the standard library runs with memchr,
    // not a loop over characters (as one search for either would be): a page can embed
    // megabytes (a demo's module), and this runs on every page the gate checks.
    let text = TAG.remove(text);
    BOUND.strip(&text)
}

/// A parsed `prose/chapter.md`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Prose {
    /// The file, as given to [`parse`].
    pub path: PathBuf,
    /// The original source.
    pub source: String,
    /// Every directive, in source order.
    pub directives: Vec<Directive>,
    /// Byte ranges the tera pass must not touch: code blocks and inline code.
    protected: Vec<Range<usize>>,
    /// Every inline code span, in source order.
    pub code_spans: Vec<CodeSpan>,
    /// Byte ranges of the prose's own text: paragraphs, headings, list items and table
    /// cells, outside code, HTML and autolinks (link destinations are never text).
    pub text: Vec<Range<usize>>,
    /// Lines that are almost include directives, and would be printed as they stand.
    pub near_misses: Vec<NearMiss>,
    /// Every link and image, in source order (not e-mail autolinks).
    pub links: Vec<SourceLink>,
    /// Every `# ` heading (level 1, which only the page's title may be): its line and its
    /// text as written.
    pub h1: Vec<(usize, String)>,
    /// Every `$...$` and `$$...$$` formula, in source order.
    pub formulas: Vec<Formula>,
    /// Every heading, in source order: its byte offset, its level (1 to 6) and its first
    /// line's text as written.
    pub headings: Vec<(usize, usize, String)>,
}

/// A link or an image of the prose, where it is written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SourceLink {
    /// The destination as written.
    pub dest: String,
    /// Whether it is an image.
    pub image: bool,
    /// 1-based line and column of its start.
    pub line: usize,
    /// See [`SourceLink::line`].
    pub column: usize,
}

/// A formula of the prose, where it is written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Formula {
    /// The LaTeX, without its `$` delimiters.
    pub latex: String,
    /// 1-based line and column of its start.
    pub line: usize,
    /// See [`Formula::line`].
    pub column: usize,
}

/// A line of the prose that is almost an include directive: misspelt (a stray space, no
/// colon, another case, `_` for `-`, a missing bracket), or right but where it does not
/// make a panel (in an indented code block, in a fenced block with other lines, or in a
/// paragraph).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NearMiss {
    /// 1-based line.
    pub line: usize,
    /// The line as written, trimmed.
    pub written: String,
    /// The directive to write instead.
    pub write: String,
    /// Why it is not a directive.
    pub why: &'static str,
}

/// An inline code span of the prose.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CodeSpan {
    /// The code, as pulldown-cmark reads it (backticks and padding removed).
    pub code: String,
    /// Byte span in the original source, backticks included.
    pub span: Range<usize>,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (in characters).
    pub column: usize,
    /// The destination of the link it is in, if it is in one.
    pub link: Option<String>,
}

/// A template expression of the prose: `{{ ... }}`, `{% ... %}` or `{# ... #}`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Expression {
    /// Which of the three it is.
    pub kind: ExpressionKind,
    /// Byte span in the original source, delimiters included.
    pub span: Range<usize>,
    /// The text between the delimiters (without `-` whitespace control), trimmed.
    pub inner: String,
    /// 1-based line of its start.
    pub line: usize,
    /// 1-based column (in characters) of its start.
    pub column: usize,
}

/// The kinds of template expression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExpressionKind {
    /// `{{ ... }}`: prints a value.
    Print,
    /// `{% ... %}`: a statement (`if`, `for`, `set`, ...).
    Tag,
    /// `{# ... #}`: a comment.
    Comment,
}

/// One directive in the prose.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Directive {
    /// What the directive asks for.
    pub kind: DirectiveKind,
    /// Byte span of the whole fenced block in the original source.
    pub span: Range<usize>,
    /// 1-based line of the directive text in the original source.
    pub line: usize,
}

/// The kinds of directive.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum DirectiveKind {
    /// `[include-by-region: FILE#REGION]`: show region REGION of FILE (relative to the
    /// chapter directory) as a code panel.
    /// `[include-by-region: FILE#REGION unmeasured]` says on the page that the panel is not
    /// code the measurement ran (a measured chapter's panels must otherwise be).
    IncludeByRegion {
        /// The file as written.
        file: String,
        /// The region name as written; None when the directive names none (no `#REGION`).
        region: Option<String>,
        /// Marked `unmeasured`.
        unmeasured: bool,
    },
}

/// A problem with the prose itself.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}:{line}: {kind}", path.display())]
pub struct ProseError {
    /// The prose file.
    pub path: PathBuf,
    /// 1-based line in the original source.
    pub line: usize,
    /// What is wrong.
    pub kind: ProseErrorKind,
}

/// What is wrong with the prose. Each message ends with the fix.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProseErrorKind {
    /// The file is not valid UTF-8.
    #[error("the prose is not valid UTF-8; save it as UTF-8, then run `cargo xtask check`")]
    NotUtf8,
    /// A template expression, or the nesting of template blocks, is larger than the
    /// template parser may read (see [`crate::nesting`]).
    #[error("{what} than chapterkit reads ({limit}); the template parser recurses on each, so split it: compute the value in the artifact or bind a part with `{{% set %}}`, then run `cargo xtask check`")]
    TooDeep {
        /// What is too large, e.g. "this expression has more tokens".
        what: &'static str,
        /// The limit.
        limit: usize,
    },
    /// The prose defines a template macro: a macro may call itself without end.
    #[error("the prose defines a `{{% macro %}}`, and a macro may call itself without end; write the text out, or compute it in the artifact, then run `cargo xtask check`")]
    Macro,
    /// The tera pass (data bindings) failed.
    #[error("the prose's template expressions do not render: {message}; fix the `{{{{ }}}}` / `{{% %}}` expression, then run `cargo xtask check`")]
    Template {
        /// Tera's explanation, all causes joined.
        message: String,
    },
}

impl ProseErrorKind {
    /// The stable finding code.
    pub fn code(&self) -> &'static str {
        match self {
            ProseErrorKind::NotUtf8 => "file-not-utf8",
            ProseErrorKind::Template { .. } => "prose-template",
            ProseErrorKind::TooDeep { .. } => "prose-too-deep",
            ProseErrorKind::Macro => "prose-template",
        }
    }
}

/// Why [`Prose::render_marked`] failed.
#[derive(Debug)]
pub enum RenderError {
    /// The prose cannot go through tera (it holds a reserved character): why, at a line.
    Prose {
        /// 1-based line in the prose.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Tera failed to render it.
    Render {
        /// 1-based line in the prose.
        line: usize,
        /// Tera's error, with its causes.
        error: tera::Error,
    },
}

/// The markdown extensions the chapter uses (every pass uses the same set; `$...$` and
/// `$$...$$` are math).
pub fn options() -> Options {
    Options::ENABLE_TABLES
        | Options::ENABLE_FOOTNOTES
        | Options::ENABLE_STRIKETHROUGH
        | Options::ENABLE_HEADING_ATTRIBUTES
        | Options::ENABLE_MATH
}

/// Parse the prose at `path` whose content is `bytes`: check it is UTF-8 and find its
/// directives and code.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<Prose, ProseError> {
    let source = std::str::from_utf8(bytes).map_err(|e| ProseError {
        path: path.to_path_buf(),
        line: line_of(bytes, e.valid_up_to()),
        kind: ProseErrorKind::NotUtf8,
    })?;
    let mut directives = Vec::new();
    let (mut directive_lines, mut span_lines) = (Locator::new(source), Locator::new(source));
    let mut protected = Vec::new();
    let mut code_spans = Vec::new();
    let mut text_ranges = Vec::new();
    // Inside a code block, or inside an autolink (whose text is its URL).
    let (mut in_code, mut in_autolink) = (false, 0usize);
    // The code block being read: (span, whether fenced, text, offset of its first text).
    let mut block: Option<(Range<usize>, bool, String, Option<usize>)> = None;
    let mut near_misses = Vec::new();
    let mut near_lines = Locator::new(source);
    let (mut links, mut formulas, mut link_lines) = (Vec::new(), Vec::new(), Locator::new(source));
    let mut h1 = Vec::new();
    let mut headings = Vec::new();
    // The destinations of the links being read, innermost last.
    let mut in_links: Vec<String> = Vec::new();
    for (event, range) in Parser::new_ext(source, options()).into_offset_iter() {
        match &event {
            Event::Start(Tag::Link { dest_url, .. }) => in_links.push(dest_url.to_string()),
            Event::End(TagEnd::Link) => {
                in_links.pop();
            }
            _ => {}
        }
        match &event {
            Event::Start(Tag::Link { link_type, dest_url, .. })
                if *link_type != LinkType::Email =>
            {
                let (line, column) = link_lines.locate(range.start);
                links.push(SourceLink { dest: dest_url.to_string(), image: false, line, column });
            }
            Event::Start(Tag::Image { dest_url, .. }) => {
                let (line, column) = link_lines.locate(range.start);
                links.push(SourceLink { dest: dest_url.to_string(), image: true, line, column });
            }
            Event::InlineMath(latex) | Event::DisplayMath(latex) => {
                let (line, column) = link_lines.locate(range.start);
                formulas.push(Formula { latex: latex.to_string(), line, column });
            }
            _ => {}
        }
        match event {
            // `## Results {#results}`: the heading's id, which the tera pass must not read
            // as a template comment.
            Event::Start(Tag::Heading { level, .. }) => {
                protected.extend(heading_attributes(source, range.clone()));
                let first = source[range.clone()].lines().next().unwrap_or("");
                let text = first.trim().trim_matches('#').trim().to_string();
                headings.push((range.start, level as usize, text));
                if level == pulldown_cmark::HeadingLevel::H1 {
                    let first = source[range.clone()].lines().next().unwrap_or("");
                    let text = first.trim().trim_matches('#').trim().to_string();
                    h1.push((link_lines.locate(range.start).0, text));
                }
            }
            Event::Start(Tag::CodeBlock(kind)) => {
                protected.push(range.clone());
                in_code = true;
                let fenced = matches!(kind, CodeBlockKind::Fenced(_));
                block = Some((range, fenced, String::new(), None));
            }
            Event::Start(Tag::Paragraph) => {
                let why = "outside a fenced block it is printed as text";
                near_misses.extend(near_misses_in(source, range, &mut near_lines, why));
            }
            Event::Start(Tag::Link { link_type: LinkType::Autolink | LinkType::Email, .. }) => {
                in_autolink += 1;
            }
            Event::End(TagEnd::Link) if in_autolink > 0 => in_autolink -= 1,
            Event::Text(text) => {
                if let Some((_, _, body, first)) = &mut block {
                    body.push_str(&text);
                    first.get_or_insert(range.start);
                }
                if !in_code && in_autolink == 0 {
                    text_ranges.push(range);
                }
            }
            Event::End(TagEnd::CodeBlock) => {
                in_code = false;
                if let Some((span, fenced, body, first)) = block.take() {
                    match directive_in(&body) {
                        Some(kind) if fenced => {
                            let at = first.unwrap_or(span.start);
                            let line = directive_lines.line(at);
                            directives.push(Directive { kind, line, span });
                        }
                        _ => {
                            let why = if !fenced {
                                "an indented code block prints it as code"
                            } else if body.lines().filter(|l| !l.trim().is_empty()).count() > 1 {
                                "it shares its fenced block with other lines, so the block is printed as code"
                            } else {
                                "it is not written exactly, so the block is printed as code"
                            };
                            near_misses.extend(near_misses_in(source, span, &mut near_lines, why));
                        }
                    }
                }
            }
            Event::Code(code) => {
                let (line, column) = span_lines.locate(range.start);
                code_spans.push(CodeSpan {
                    code: code.to_string(),
                    span: range.clone(),
                    line,
                    column,
                    link: in_links.last().cloned(),
                });
                protected.push(range);
            }
            _ => {}
        }
    }
    protected.sort_by_key(|r| r.start);
    let prose = Prose {
        path: path.to_path_buf(),
        source: source.to_string(),
        directives,
        protected,
        code_spans,
        text: text_ranges,
        near_misses,
        links,
        h1,
        formulas,
        headings,
    };
    prose.check_nesting()?;
    Ok(prose)
}

/// The byte range of a heading's attribute block (`{#id}`, `{#id .class}`) at the end of
/// the first line of the heading at `range`, as pulldown-cmark reads it (a trailing tera
/// comment `{# ... #}` is not one).
fn heading_attributes(source: &str, range: Range<usize>) -> Option<Range<usize>> {
    let text = &source[range.clone()];
    let line = text.split('\n').next().unwrap_or(text).trim_end_matches('\r');
    let line = line.trim_end().trim_end_matches('#').trim_end();
    let open = line.rfind('{')?;
    let block = &line[open..];
    let inner = block.strip_prefix('{')?.strip_suffix('}')?;
    if !inner.trim_start().starts_with(['#', '.']) || inner.ends_with('#') || inner.contains('{') {
        return None;
    }
    Some(range.start + open..range.start + open + block.len())
}

/// Tags that open a block, and the tags that close one.
const BLOCK_OPEN: [&str; 5] = ["if", "for", "macro", "block", "filter"];
const BLOCK_CLOSE: [&str; 5] = ["endif", "endfor", "endmacro", "endblock", "endfilter"];

impl Prose {
    /// Every template expression within [`nesting::TEMPLATE_TOKENS`] tokens, template
    /// blocks nested at most [`nesting::TEMPLATE_BLOCKS`] deep, and no macro (whose calls
    /// could recurse without end).
    fn check_nesting(&self) -> Result<(), ProseError> {
        let too_deep = |line: usize, what: &'static str, limit: usize| ProseError {
            path: self.path.clone(),
            line,
            kind: ProseErrorKind::TooDeep { what, limit },
        };
        let mut open = 0usize;
        for e in self.expressions() {
            if e.kind == ExpressionKind::Comment {
                continue;
            }
            if let Err(limit) = nesting::template_tokens(&e.inner) {
                return Err(too_deep(e.line, "this template expression has more tokens", limit));
            }
            let word = e.inner.split_whitespace().next().unwrap_or("");
            if e.kind == ExpressionKind::Tag && word == "macro" {
                return Err(ProseError {
                    path: self.path.clone(),
                    line: e.line,
                    kind: ProseErrorKind::Macro,
                });
            }
            if e.kind == ExpressionKind::Tag && BLOCK_OPEN.contains(&word) {
                open += 1;
                if open > nesting::TEMPLATE_BLOCKS {
                    return Err(too_deep(
                        e.line,
                        "template blocks (`{% if %}`, `{% for %}`, ...) nest deeper",
                        nesting::TEMPLATE_BLOCKS,
                    ));
                }
            } else if e.kind == ExpressionKind::Tag && BLOCK_CLOSE.contains(&word) {
                open = open.saturating_sub(1);
            }
        }
        Ok(())
    }
}

/// The lines of `source[range]` that look like an include directive, each with the
/// directive to write and `why` it is not one.
fn near_misses_in(
    source: &str,
    range: Range<usize>,
    lines: &mut Locator<'_>,
    why: &'static str,
) -> Vec<NearMiss> {
    let mut out = Vec::new();
    let mut at = range.start;
    for line in source[range].split_inclusive('\n') {
        let written = line.trim().trim_start_matches(|c: char| c == '>' || c.is_whitespace());
        if let Some(write) = directive_to_write(written) {
            let line = lines.line(at);
            out.push(NearMiss { line, written: written.to_string(), write, why });
        }
        at += line.len();
    }
    out
}

/// If `line` (trimmed) looks like an include directive, the directive it means: the words
/// `include by region` in any case, with `-`, `_` or spaces between them, then `:` (or
/// a `[` before them), then the target.
fn directive_to_write(line: &str) -> Option<String> {
    let bracket = line.starts_with('[');
    let mut letters = 0usize;
    let mut end = None;
    // Match "includebyregion" over the letters, skipping separators.
    let word = b"includebyregion";
    for (i, c) in line.char_indices().skip(usize::from(bracket)) {
        if c.is_whitespace() || c == '-' || c == '_' {
            continue;
        }
        if letters < word.len() && c.eq_ignore_ascii_case(&char::from(word[letters])) {
            letters += 1;
            if letters == word.len() {
                end = Some(i + c.len_utf8());
                break;
            }
            continue;
        }
        return None;
    }
    let rest = &line[end?..];
    if !bracket && !rest.trim_start().starts_with(':') {
        return None;
    }
    let target = rest.trim_start().trim_start_matches(':').trim();
    let target = target.split(']').next().unwrap_or("").trim();
    let target = if target.is_empty() { "FILE#REGION" } else { target };
    Some(format!("{INCLUDE} {target}]"))
}

/// The directive a fenced block's text holds, if its only line is one.
fn directive_in(body: &str) -> Option<DirectiveKind> {
    let line = body.trim();
    if line.contains('\n') {
        return None;
    }
    let inner = line.strip_prefix(INCLUDE)?.strip_suffix(']')?.trim();
    let (file, region) = inner.split_once('#').unwrap_or((inner, ""));
    let region = region.trim();
    let (region, unmeasured) = match region.strip_suffix("unmeasured") {
        Some(name) if name.ends_with(char::is_whitespace) => (name.trim_end(), true),
        _ => (region, false),
    };
    Some(DirectiveKind::IncludeByRegion {
        file: file.trim().to_string(),
        region: (!region.is_empty()).then(|| region.to_string()),
        unmeasured,
    })
}

impl Prose {
    /// Render the prose through tera (autoescape off: the output is markdown) with
    /// `context` and a plain tera. Code blocks, inline code and directives pass through
    /// unchanged.
    pub fn expand(&self, context: &tera::Context) -> Result<String, ProseError> {
        self.expand_with(&mut tera::Tera::default(), context)
    }

    /// [`Prose::expand`] with `tera`, which brings its own filters and functions (it must
    /// not autoescape the one-off template).
    pub fn expand_with(
        &self,
        tera: &mut tera::Tera,
        context: &tera::Context,
    ) -> Result<String, ProseError> {
        self.expand_marked(tera, context).map(|text| unmark(&text))
    }

    /// [`Prose::expand_with`], with each print expression's output between
    /// [`BOUND_OPEN`] and [`BOUND_CLOSE`]: the gate's typed-number check reads what lies
    /// outside them. A `{{-` or `-}}` keeps trimming the whitespace it trims, as the marks
    /// sit beyond that whitespace.
    pub fn expand_marked(
        &self,
        tera: &mut tera::Tera,
        context: &tera::Context,
    ) -> Result<String, ProseError> {
        self.render_marked(tera, context).map_err(|e| {
            let (line, message) = match e {
                RenderError::Prose { line, message } => (line, message),
                RenderError::Render { line, error } => (line, error_chain(&error)),
            };
            ProseError { path: self.path.clone(), line, kind: ProseErrorKind::Template { message } }
        })
    }

    /// [`Prose::expand_marked`], failing with tera's own error (whose causes a filter's
    /// caller may read) and its line.
    pub fn render_marked(
        &self,
        tera: &mut tera::Tera,
        context: &tera::Context,
    ) -> Result<String, RenderError> {
        self.marked_template()?.render_with(tera, context)
    }

    /// The prose as the tera template [`Prose::render_marked`] renders: with its marks,
    /// and its code taken out. Made once, it can be rendered many times.
    pub fn marked_template(&self) -> Result<MarkedTemplate<'_>, RenderError> {
        let error = |line: usize, message: String| RenderError::Prose { line, message };
        if let Some(at) = self.source.find(|c| RESERVED.contains(&c)) {
            return Err(error(
                line_of(self.source.as_bytes(), at),
                "the characters U+E000, U+E001, U+E005, U+E006 and U+E008 to U+E00B are reserved"
                    .to_string(),
            ));
        }
        // Where the marks go, in source offsets.
        let src = self.source.as_str();
        let mut marks: Vec<(usize, String)> = Vec::new();
        let prints = self.expressions().into_iter().filter(|e| e.kind == ExpressionKind::Print);
        for (index, e) in prints.enumerate() {
            let mut open = e.span.start;
            if src[open..].starts_with("{{-") {
                open = src[..open].trim_end().len();
            }
            let mut close = e.span.end;
            if src[..close].ends_with("-}}") {
                close = src.len() - src[close..].trim_start().len();
            }
            // The print's index after its open mark: which expression printed a span.
            marks.push((open, format!("{}{}", BOUND.open, TAG.around(&index.to_string()))));
            marks.push((close, BOUND.close.to_string()));
        }
        marks.sort_by_key(|m| m.0);
        let mut marks = marks.into_iter().peekable();
        let mut push = |template: &mut String, from: usize, to: usize| {
            let mut at = from;
            while let Some((p, c)) = marks.peek() {
                let p = *p;
                if p > to || (p == to && to < src.len()) {
                    break;
                }
                let p = p.max(at);
                template.push_str(&src[at..p]);
                template.push_str(c);
                at = p;
                marks.next();
            }
            template.push_str(&src[at..to]);
        };
        // Replace every protected range with a token (its number between the two reserved
        // characters) followed by as many newlines as it has, so tera's line numbers are
        // the original file's.
        let mut template = String::with_capacity(self.source.len());
        let mut originals: Vec<&str> = Vec::with_capacity(self.protected.len());
        let mut at = 0;
        for range in &self.protected {
            if range.start < at {
                continue;
            }
            push(&mut template, at, range.start);
            let original = &self.source[range.clone()];
            template.push(PROTECTED.open);
            template.push_str(&originals.len().to_string());
            template.push(PROTECTED.close);
            template.extend(std::iter::repeat_n('\n', original.matches('\n').count()));
            originals.push(original);
            at = range.end;
        }
        push(&mut template, at, src.len());
        let mut originals: Vec<String> = originals.into_iter().map(str::to_string).collect();
        let template = protect_text(&template, &mut originals);
        Ok(MarkedTemplate { prose: self, template, originals })
    }
}

/// A prose made into its marked tera template ([`Prose::marked_template`]).
pub struct MarkedTemplate<'a> {
    prose: &'a Prose,
    /// The template's text.
    pub template: String,
    originals: Vec<String>,
}

impl MarkedTemplate<'_> {
    /// Render it with `context`, the template given to tera as text.
    pub fn render_with(
        &self,
        tera: &mut tera::Tera,
        context: &tera::Context,
    ) -> Result<String, RenderError> {
        let rendered = tera.render_str(&self.template, context).map_err(|e| self.error(e))?;
        Ok(restore(&rendered, &self.originals))
    }

    /// Render it with `context`, from the template `name` that `tera` already holds
    /// (this template added under that name: parsed once for many renderings).
    pub fn render_named(
        &self,
        tera: &tera::Tera,
        name: &str,
        context: &tera::Context,
    ) -> Result<String, RenderError> {
        let rendered = tera.render(name, context).map_err(|e| self.error(e))?;
        Ok(restore(&rendered, &self.originals))
    }

    fn error(&self, e: tera::Error) -> RenderError {
        let message = error_chain(&e);
        // Tera reports an expression left open at the end of the file: point at its start.
        if message.starts_with("Failed to parse") {
            if let Some((line, open, close)) = self.prose.unclosed() {
                let message = format!(
                    "`{open}` opens a template expression that is never closed with `{close}`; close it, or write `{{% raw %}}{open}{{% endraw %}}` to show it as text"
                );
                return RenderError::Prose { line, message };
            }
        }
        let line = tera_line(&message)
            .or_else(|| self.prose.line_of_named(&self.template, &message))
            .unwrap_or(1);
        RenderError::Render { line, error: e }
    }
}

impl Prose {
    /// Every template expression outside code, in source order. The body of a
    /// `{% raw %}` block is not scanned.
    pub fn expressions(&self) -> Vec<Expression> {
        let src = self.source.as_str();
        let mut out = Vec::new();
        let mut at = 0;
        let mut protected = self.protected.iter().peekable();
        let mut raw = false;
        let mut lines = Locator::new(src);
        while let Some(found) = src[at..].find('{') {
            let open = at + found;
            while protected.peek().is_some_and(|r| r.end <= open) {
                protected.next();
            }
            if let Some(r) = protected.peek().filter(|r| r.start <= open) {
                at = r.end;
                continue;
            }
            let (kind, close) = match src[open..].get(..2) {
                Some("{{") => (ExpressionKind::Print, "}}"),
                Some("{%") => (ExpressionKind::Tag, "%}"),
                Some("{#") => (ExpressionKind::Comment, "#}"),
                _ => {
                    at = open + 1;
                    continue;
                }
            };
            let Some(end) = find_close(src, open + 2, close) else { break };
            let inner = src[open + 2..end - 2].trim_matches('-').trim().to_string();
            if kind == ExpressionKind::Tag {
                let word = inner.split_whitespace().next().unwrap_or("");
                if raw {
                    raw = word != "endraw";
                    at = end;
                    continue;
                }
                raw = word == "raw";
            } else if raw {
                at = end;
                continue;
            }
            let (line, column) = lines.locate(open);
            out.push(Expression { kind, span: open..end, inner, line, column });
            at = end;
        }
        out
    }

    /// The first template expression outside code that opens and never closes: its line,
    /// its opening and the closing it lacks.
    fn unclosed(&self) -> Option<(usize, &'static str, &'static str)> {
        let src = self.source.as_str();
        let mut at = 0;
        let mut protected = self.protected.iter().peekable();
        while let Some(found) = src[at..].find('{') {
            let open = at + found;
            while protected.peek().is_some_and(|r| r.end <= open) {
                protected.next();
            }
            if let Some(r) = protected.peek().filter(|r| r.start <= open) {
                at = r.end;
                continue;
            }
            let (opening, close) = match src[open..].get(..2) {
                Some("{{") => ("{{", "}}"),
                Some("{%") => ("{%", "%}"),
                Some("{#") => ("{#", "#}"),
                _ => {
                    at = open + 1;
                    continue;
                }
            };
            match find_close(src, open + 2, close) {
                Some(end) => at = end,
                None => return Some((line_of(src.as_bytes(), open), opening, close)),
            }
        }
        None
    }

    /// For a render-time error such as "Variable `meta.x` not found", the line of the
    /// first template expression that mentions the named thing.
    fn line_of_named(&self, template: &str, message: &str) -> Option<usize> {
        let start = message.find('`')? + 1;
        let name = &message[start..start + message[start..].find('`')?];
        let mut at = 0;
        while let Some(found) = template[at..].find('{') {
            let open = at + found;
            let rest = &template[open..];
            if rest.starts_with("{{") || rest.starts_with("{%") {
                let close = rest.find('}').map_or(template.len(), |c| open + c);
                if template[open..close].contains(name) {
                    return Some(line_of(template.as_bytes(), open));
                }
            }
            at = open + 1;
        }
        None
    }
}

/// `rendered` with every protection token put back to its original text, in one pass (a
/// token may appear any number of times: a loop repeats it, a false `if` drops it).
/// `template` with every long run of plain text between its expressions replaced by a
/// token, as code is ([`PROTECTED`], its newlines kept so tera's line numbers stay the
/// file's, its leading and trailing whitespace left for `{{-` and `-}}` to trim): tera then
/// parses the expressions, not the prose around them, and a page of a megabyte renders
/// as fast as its expressions do. The runs are appended to `originals`.
fn protect_text(template: &str, originals: &mut Vec<String>) -> String {
    const LONG: usize = 64;
    let mut out = String::with_capacity(template.len() / 2);
    let protect = |chunk: &str, out: &mut String, originals: &mut Vec<String>| {
        let core = chunk.trim();
        if core.len() < LONG || core.contains([PROTECTED.open, PROTECTED.close]) {
            out.push_str(chunk);
            return;
        }
        let lead = chunk.len() - chunk.trim_start().len();
        out.push_str(&chunk[..lead]);
        out.push(PROTECTED.open);
        out.push_str(&originals.len().to_string());
        out.push(PROTECTED.close);
        out.extend(std::iter::repeat_n('\n', core.matches('\n').count()));
        out.push_str(&chunk[lead + core.len()..]);
        originals.push(core.to_string());
    };
    let mut at = 0;
    let mut raw = false;
    while let Some(found) = template[at..].find('{').map(|f| f + at) {
        let close = match template.get(found..found + 2) {
            Some("{{") => "}}",
            Some("{%") => "%}",
            Some("{#") => "#}",
            _ => {
                // A lone brace is text: the run goes on to the next expression.
                let rest = &template[found + 1..];
                let next_expr = ["{{", "{%", "{#"].iter().filter_map(|d| rest.find(d)).min();
                let end = next_expr.map_or(template.len(), |n| n + found + 1);
                if raw {
                    out.push_str(&template[at..end]);
                } else {
                    protect(&template[at..end], &mut out, originals);
                }
                at = end;
                continue;
            }
        };
        if raw {
            out.push_str(&template[at..found]);
        } else {
            protect(&template[at..found], &mut out, originals);
        }
        let Some(close_at) = template[found + 2..].find(close).map(|e| found + 2 + e) else {
            // An expression never closed: tera reports it; the rest stays as it is.
            out.push_str(&template[found..]);
            at = template.len();
            break;
        };
        let end = close_at + 2;
        let inner = template[found + 2..close_at].trim_matches('-').trim();
        let word = inner.split_whitespace().next().unwrap_or("");
        if close == "%}" && word == "raw" {
            raw = true;
        } else if close == "%}" && word == "endraw" {
            raw = false;
        }
        out.push_str(&template[found..end]);
        at = end;
    }
    if raw {
        out.push_str(&template[at..]);
    } else {
        protect(&template[at..], &mut out, originals);
    }
    out
}

fn restore(rendered: &str, originals: &[String]) -> String {
    let mut out = String::with_capacity(rendered.len());
    let mut rest = rendered;
    while let Some(open) = rest.find(PROTECTED.open) {
        out.push_str(&rest[..open]);
        let after = &rest[open + PROTECTED.open.len_utf8()..];
        let token = after
            .find(PROTECTED.close)
            .and_then(|close| Some((close, originals.get(after[..close].parse::<usize>().ok()?)?)));
        let Some((close, original)) = token else {
            // Not a token of ours (the source has none of these characters): keep it.
            out.push(PROTECTED.open);
            rest = after;
            continue;
        };
        out.push_str(original);
        // The newlines that stood in for the original's own.
        let mut tail = &after[close + PROTECTED.close.len_utf8()..];
        for _ in 0..original.matches('\n').count() {
            match tail.strip_prefix('\n') {
                Some(t) => tail = t,
                None => break,
            }
        }
        rest = tail;
    }
    out.push_str(rest);
    out
}

/// The end (exclusive) of the expression whose body starts at `from` and that `close`
/// ends, skipping quoted strings.
fn find_close(src: &str, from: usize, close: &str) -> Option<usize> {
    // A comment holds prose, not strings: an apostrophe in it (`the chapter's`) opens
    // nothing, and the first `#}` ends it, as tera reads it.
    if close == "#}" {
        return src.get(from..)?.find(close).map(|e| from + e + close.len());
    }
    let bytes = src.as_bytes();
    let mut quote: Option<u8> = None;
    let mut i = from;
    while i < bytes.len() {
        let b = bytes[i];
        match quote {
            Some(q) if b == q => quote = None,
            Some(_) => {}
            None if matches!(b, b'"' | b'\'' | b'`') => quote = Some(b),
            None if bytes[i..].starts_with(close.as_bytes()) => return Some(i + close.len()),
            None => {}
        }
        i += 1;
    }
    None
}

/// Tera's error and all its causes, joined.
pub fn error_chain(e: &tera::Error) -> String {
    let mut parts = vec![e.to_string()];
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        parts.push(s.to_string());
        source = s.source();
    }
    parts.join(": ").replace('\n', " ").split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The line in a tera parse error (`--> L:C`), if it has one.
pub fn tera_line(message: &str) -> Option<usize> {
    let after = &message[message.find("--> ")? + 4..];
    let digits: String = after.chars().take_while(char::is_ascii_digit).collect();
    digits.parse().ok()
}

/// Turn expanded markdown into HTML. Each include directive is replaced by the HTML that
/// `panel` returns for it; everything else is CommonMark as usual.
pub fn to_html<E>(
    markdown: &str,
    panel: impl FnMut(&DirectiveKind) -> Result<String, E>,
) -> Result<String, E> {
    to_html_with(markdown, panel, Ok)
}

/// [`to_html`], with `finish` applied to the page's events (directives already replaced)
/// before they become HTML.
pub fn to_html_with<'a, E>(
    markdown: &'a str,
    panel: impl FnMut(&DirectiveKind) -> Result<String, E>,
    finish: impl FnOnce(Vec<Event<'a>>) -> Result<Vec<Event<'a>>, E>,
) -> Result<String, E> {
    let events = finish(events(markdown, panel)?)?;
    let mut html = String::with_capacity(markdown.len() * 2);
    pulldown_cmark::html::push_html(&mut html, events.into_iter());
    Ok(html)
}

/// The events of expanded markdown, each include directive's fenced block replaced by
/// the HTML that `panel` returns for it.
pub fn events<'a, E>(
    markdown: &'a str,
    mut panel: impl FnMut(&DirectiveKind) -> Result<String, E>,
) -> Result<Vec<Event<'a>>, E> {
    let mut events: Vec<Event<'_>> = Vec::new();
    // Events of the fenced block being read, held back until we know what it is.
    let mut held: Option<(Vec<Event<'_>>, String)> = None;
    for event in Parser::new_ext(markdown, options()) {
        match event {
            Event::Start(Tag::CodeBlock(CodeBlockKind::Fenced(info))) => {
                held = Some((
                    vec![Event::Start(Tag::CodeBlock(CodeBlockKind::Fenced(info)))],
                    String::new(),
                ));
            }
            Event::End(TagEnd::CodeBlock) if held.is_some() => {
                let (mut block, body) = held.take().unwrap_or_default();
                match directive_in(&body) {
                    Some(kind) => events.push(Event::Html(panel(&kind)?.into())),
                    None => {
                        block.push(Event::End(TagEnd::CodeBlock));
                        events.extend(block);
                    }
                }
            }
            other => match &mut held {
                Some((block, body)) => {
                    if let Event::Text(t) = &other {
                        body.push_str(t);
                    }
                    block.push(other);
                }
                None => events.push(other),
            },
        }
    }
    Ok(events)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(src: &str) -> Prose {
        parse(Path::new("chapter.md"), src.as_bytes()).unwrap()
    }

    #[test]
    fn finds_directives_with_original_lines() {
        let src = "# T\n\nText.\n\n```\n[include-by-region: walk.rs#policy]\n```\n\n~~~rust\n  [include-by-region: ../x.py#a-b.c]  \n~~~\n";
        let prose = p(src);
        let kinds: Vec<_> = prose.directives.iter().map(|d| (d.kind.clone(), d.line)).collect();
        assert_eq!(
            kinds,
            vec![
                (
                    DirectiveKind::IncludeByRegion {
                        file: "walk.rs".into(),
                        region: Some("policy".into()),
                        unmeasured: false,
                    },
                    6
                ),
                (
                    DirectiveKind::IncludeByRegion {
                        file: "../x.py".into(),
                        region: Some("a-b.c".into()),
                        unmeasured: false,
                    },
                    10
                ),
            ]
        );
        assert_eq!(
            &src[prose.directives[0].span.clone()],
            "```\n[include-by-region: walk.rs#policy]\n```"
        );
    }

    #[test]
    fn a_block_with_more_lines_is_ordinary_code_and_a_near_miss() {
        let prose = p("```\n[include-by-region: a.rs#x]\nmore\n```\n");
        assert!(prose.directives.is_empty());
        assert_eq!(prose.near_misses.len(), 1);
        assert_eq!(prose.near_misses[0].line, 2);
    }

    #[test]
    fn near_misses_give_the_directive_to_write() {
        for (written, write) in [
            ("[ include-by-region: a.rs#x]", "[include-by-region: a.rs#x]"),
            ("[include-by-region a.rs#x]", "[include-by-region: a.rs#x]"),
            ("[INCLUDE_BY_REGION: a.rs#x]", "[include-by-region: a.rs#x]"),
            ("[include by region: a.rs#x", "[include-by-region: a.rs#x]"),
            ("include-by-region: a.rs#x", "[include-by-region: a.rs#x]"),
            ("[include-by-region:]", "[include-by-region: FILE#REGION]"),
        ] {
            assert_eq!(directive_to_write(written).as_deref(), Some(write), "{written}");
        }
        for not_one in ["Include by region is the way.", "[include] x", "[link](include-by-region)"]
        {
            assert_eq!(directive_to_write(not_one), None, "{not_one}");
        }
        let src = "Text.\n\n    [include-by-region: a.rs#x]\n\n> [include-by-region: b.rs#y]\n\n```\n[include-by-region: c.rs#z]\n```\n";
        let prose = p(src);
        let lines: Vec<usize> = prose.near_misses.iter().map(|n| n.line).collect();
        assert_eq!(lines, vec![3, 5]);
        assert_eq!(prose.directives.len(), 1);
    }

    #[test]
    fn expand_binds_text_but_not_code() {
        let src = "Seed {{ meta.id }}.\n\n```rust\nformat!(\"{{}}\")\n```\n\nInline `{{x}}` stays.\n\n```\n[include-by-region: a.rs#r]\n```\n";
        let mut ctx = tera::Context::new();
        ctx.insert("meta", &serde_json::json!({"id": "ch-1"}));
        let out = p(src).expand(&ctx).unwrap();
        assert_eq!(out, src.replace("{{ meta.id }}", "ch-1"));
    }

    #[test]
    fn template_errors_point_at_the_original_line() {
        let src = "```\nmulti\nline\ncode\n```\n\nok\n\nbad {{ 1 + }} here\n\nmore text\n";
        let err = p(src).expand(&tera::Context::new()).unwrap_err();
        assert_eq!(err.kind.code(), "prose-template");
        assert_eq!(err.line, 9, "{err}");
    }

    #[test]
    fn unknown_variables_point_at_the_expression() {
        let src = "```\n{{ fine }}\n```\n\nA {{ meta.id }}.\n\nB {{ meta.nope }}.\n";
        let mut ctx = tera::Context::new();
        ctx.insert("meta", &serde_json::json!({"id": "ch-1"}));
        let err = p(src).expand(&ctx).unwrap_err();
        assert_eq!(err.line, 7, "{err}");
        assert!(err.to_string().contains("meta.nope"), "{err}");
    }

    #[test]
    fn to_html_replaces_directives_and_escapes_code() {
        let md = "Hi\n\n```\n[include-by-region: a.rs#r]\n```\n\n```\n<b>\n```\n";
        let html = to_html(md, |k| {
            let DirectiveKind::IncludeByRegion { file, region, .. } = k;
            Ok::<_, ()>(format!("<figure>{file}#{}</figure>", region.as_deref().unwrap_or("")))
        })
        .unwrap();
        assert!(html.contains("<figure>a.rs#r</figure>"), "{html}");
        assert!(html.contains("&lt;b&gt;"), "{html}");
    }

    #[test]
    fn protected_code_comes_back_however_often_the_template_prints_it() {
        let src = "{% for i in [1, 2] %}- `a{{i}}`\n{% endfor %}{% if false %}`gone`{% endif %}\n\n```\nx\ny\n```\n";
        let out = p(src).expand(&tera::Context::new()).unwrap();
        assert_eq!(out, "- `a{{i}}`\n- `a{{i}}`\n\n\n```\nx\ny\n```\n");
    }

    #[test]
    fn an_unclosed_expression_before_non_ascii_text_is_no_panic() {
        assert!(p("{% x \u{e9} and more").expressions().is_empty());
        assert_eq!(p("{{ \"\u{e9}\" }} \u{e9}").expressions().len(), 1);
    }

    #[test]
    fn not_utf8_is_an_error_with_a_line() {
        let err = parse(Path::new("c.md"), b"a\n\xfe\n").unwrap_err();
        assert_eq!((err.kind.code(), err.line), ("file-not-utf8", 2));
    }
}
