//! What the page's markdown gets beyond CommonMark: `$...$` and `$$...$$` as MathML
//! (rendered here, so the page needs no script for them), `@/<id>` and `@/<id>#<slug>`
//! links resolved to the chapter's page, and fenced code with a language highlighted as
//! the code panels are. The checks of the same things (a formula that does not parse, a
//! link that points nowhere) are [`crate::page::site`]'s.
//!
//! Entry point: [`finish`], applied to the page's events by [`crate::prose::document::to_html_with`].

use pulldown_cmark::{CodeBlockKind, CowStr, Event, Tag, TagEnd};
use pulldown_latex::config::DisplayMode;
use pulldown_latex::{push_mathml, Parser, RenderConfig, Storage};

/// How deep a formula's groups (`{...}`) may nest. The LaTeX parser scans a group's
/// content once per level it is nested in, so a hostile nest (`\frac{\frac{...` thousands
/// deep) would take time quadratic in its length; no formula a reader can read nests
/// this deep.
pub const MAX_FORMULA_DEPTH: usize = 32;

/// `latex` as a MathML `<math>` element (`display` for a block formula), or why it does
/// not parse.
pub fn mathml(latex: &str, display: bool) -> Result<String, String> {
    let (mut depth, mut deepest) = (0usize, 0usize);
    let mut escaped = false;
    for b in latex.bytes() {
        match b {
            b'{' if !escaped => depth += 1,
            b'}' if !escaped => depth = depth.saturating_sub(1),
            _ => {}
        }
        deepest = deepest.max(depth);
        escaped = b == b'\\' && !escaped;
    }
    if deepest > MAX_FORMULA_DEPTH {
        return Err(format!(
            "its groups `{{...}}` nest {deepest} deep, more than the {MAX_FORMULA_DEPTH} the page renders; write it flatter"
        ));
    }
    let storage = Storage::new();
    let mut events = Vec::new();
    for event in Parser::new(latex, &storage) {
        match event {
            Ok(event) => events.push(event),
            Err(e) => {
                // The parser's explanation is its first line; a drawing of the context follows.
                let text = e.to_string();
                let first = text.lines().next().unwrap_or_default().trim();
                return Err(first.trim_end_matches('.').to_string());
            }
        }
    }
    let config = RenderConfig {
        display_mode: if display { DisplayMode::Block } else { DisplayMode::Inline },
        ..RenderConfig::default()
    };
    let mut out = String::new();
    push_mathml(&mut out, events.into_iter().map(Ok::<_, std::fmt::Error>), config)
        .map_err(|e| e.to_string())?;
    Ok(out)
}

/// `@/<id>` → `../<id>/index.html`, `@/<id>#<slug>` → `../<id>/index.html#<slug>`; any
/// other link as it is.
pub fn resolve_link(dest: &str) -> Option<String> {
    let rest = dest.strip_prefix("@/")?;
    let (id, fragment) = match rest.split_once('#') {
        Some((id, f)) => (id, format!("#{f}")),
        None => (rest, String::new()),
    };
    Some(format!("../{}/index.html{fragment}", id.trim_end_matches('/')))
}

/// The language of a fenced block's info string (its first word), if it has one.
fn language(info: &str) -> Option<&str> {
    let word = info.split(|c: char| c.is_whitespace() || c == ',' || c == '{').next()?;
    (!word.is_empty() && word.chars().all(|c| c.is_ascii_alphanumeric() || "+-_#.".contains(c)))
        .then_some(word)
}

/// The page's events with formulas as MathML, `@/` links resolved, and each fenced block
/// whose language `highlight` knows replaced by its highlighted HTML (`highlight` gets
/// the language and the code, and returns the HTML of the code's lines, escaped).
pub fn finish<'a>(
    events: Vec<Event<'a>>,
    highlight: &mut dyn FnMut(&str, &str) -> Option<String>,
) -> Vec<Event<'a>> {
    let mut out = Vec::with_capacity(events.len());
    // A fenced block with a language, held back: its opening event, language and code.
    let mut held: Option<(Event<'a>, String, String)> = None;
    for event in events {
        if let Some((_, _, code)) = &mut held {
            match event {
                Event::Text(text) => code.push_str(&text),
                Event::End(TagEnd::CodeBlock) => {
                    let Some((start, lang, code)) = held.take() else { continue };
                    match highlight(&lang, &code) {
                        Some(html) => out.push(Event::Html(
                            format!(
                                "<pre class=\"hl-code\"><code class=\"language-{lang}\">{html}</code></pre>\n"
                            )
                            .into(),
                        )),
                        None => {
                            out.push(start);
                            out.push(Event::Text(code.into()));
                            out.push(Event::End(TagEnd::CodeBlock));
                        }
                    }
                }
                _ => {}
            }
            continue;
        }
        match event {
            Event::Start(Tag::CodeBlock(CodeBlockKind::Fenced(info))) => {
                match language(&info).map(str::to_string) {
                    Some(lang) => {
                        let start = Event::Start(Tag::CodeBlock(CodeBlockKind::Fenced(info)));
                        held = Some((start, lang, String::new()));
                    }
                    None => out.push(Event::Start(Tag::CodeBlock(CodeBlockKind::Fenced(info)))),
                }
            }
            Event::Start(Tag::Link { link_type, dest_url, title, id }) => {
                let dest_url = resolve_link(&dest_url).map_or(dest_url, CowStr::from);
                out.push(Event::Start(Tag::Link { link_type, dest_url, title, id }));
            }
            Event::InlineMath(formula) => out.push(Event::InlineHtml(math_html(&formula, false))),
            Event::DisplayMath(formula) => out.push(Event::InlineHtml(math_html(&formula, true))),
            other => out.push(other),
        }
    }
    out
}

/// A formula's MathML, or (when it does not parse; the gate reports it) its text as code.
fn math_html(formula: &str, display: bool) -> CowStr<'static> {
    match mathml(formula, display) {
        Ok(html) => html.into(),
        Err(_) => {
            let mut html = String::from("<code class=\"math-error\">");
            // Writing to a String cannot fail.
            let _ = pulldown_cmark_escape::escape_html_body_text(&mut html, formula);
            html.push_str("</code>");
            html.into()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formulas_become_mathml_and_malformed_ones_are_errors() {
        let html = mathml("p = k/n", false).unwrap();
        assert!(html.starts_with("<math") && html.contains("<mi>k</mi>"), "{html}");
        assert!(mathml("\\frac{a}{b}", true).unwrap().contains("display=\"block\""));
        assert!(mathml("\\frac{a}{", false).is_err());
        assert!(mathml("\\nosuchcommand", false).is_err());
        // Nested as deep as a reader can read is a formula; a hostile nest is an error.
        let nest = |depth: usize| format!("{}1{}", "\\frac{".repeat(depth), "}{2}".repeat(depth));
        assert!(mathml(&nest(MAX_FORMULA_DEPTH - 1), false).is_ok());
        let deep = mathml(&nest(5000), false).unwrap_err();
        assert!(deep.contains("nest 5000 deep"), "{deep}");
        // Escaped braces do not nest.
        assert!(mathml(&"\\{".repeat(100), false).is_ok());
    }

    #[test]
    fn a_malformed_formula_is_shown_as_escaped_code() {
        let html = math_html("a<b & 'c' \"d\" \\frac{", false);
        assert_eq!(&*html, "<code class=\"math-error\">a&lt;b &amp; 'c' \"d\" \\frac{</code>");
    }

    #[test]
    fn links_to_chapters_resolve_to_their_pages() {
        assert_eq!(resolve_link("@/ch2").as_deref(), Some("../ch2/index.html"));
        assert_eq!(resolve_link("@/ch2#results").as_deref(), Some("../ch2/index.html#results"));
        assert_eq!(resolve_link("../ch2/index.html"), None);
    }

    #[test]
    fn fenced_blocks_with_a_language_are_highlighted() {
        let md = "```python\nx = 1\n```\n\n```\nplain\n```\n\n```nosuch\ny\n```\n";
        let mut seen = Vec::new();
        let html = crate::prose::document::to_html_with(
            md,
            |_| Ok::<_, ()>(String::new()),
            |events| {
                Ok(finish(events, &mut |lang, code| {
                    seen.push((lang.to_string(), code.to_string()));
                    (lang == "python").then(|| "<span>x = 1</span>\n".to_string())
                }))
            },
        )
        .unwrap();
        assert!(html.contains("<code class=\"language-python\"><span>x = 1</span>"), "{html}");
        assert!(html.contains("<pre><code>plain\n</code></pre>"), "{html}");
        assert!(html.contains("<code class=\"language-nosuch\">y\n</code>"), "{html}");
        assert_eq!(seen.len(), 2);
    }
}
