//! A chapter's page content, from one pass over its expanded prose (as Zola's
//! `render_content`): the body's HTML, with the code panels in place of the include
//! directives, the sections its templates rendered in their places and an id on every
//! heading, and the table of contents. Rendering and the gate's outline of the page both
//! take it from here, so the ids a link is checked against are the ids the page has.
//!
//! Entry point: [`render`].

use std::collections::BTreeMap;

use pulldown_cmark::{CowStr, Event, Tag, TagEnd};

use crate::page::markup;
use crate::page::toc::{Heading, Toc};
use crate::prose::document::{self as prose, DirectiveKind};
use crate::prose::markers::SECTION;

/// What one pass over the prose yields.
#[derive(Debug, Clone)]
pub struct Content {
    /// The body's HTML.
    pub body: String,
    /// Its `h2`–`h4` headings in page order, the prose's and the sections' alike.
    pub toc: Vec<Heading>,
}

/// The content of `expanded` (the prose after the tera pass) with `sections` (each
/// section's HTML, by name) in their places: `panel` gives each include directive's
/// HTML, `highlight` each fenced block's (see [`markup::finish`]), and no heading takes
/// one of the `reserved` ids.
pub fn render<E>(
    expanded: &str,
    sections: &BTreeMap<String, String>,
    reserved: &[&str],
    panel: impl FnMut(&DirectiveKind) -> Result<String, E>,
    highlight: &mut dyn FnMut(&str, &str) -> Option<String>,
    code_link: &dyn Fn(&str) -> Option<String>,
) -> Result<Content, E> {
    let events = coalesce(markup::finish(prose::events(expanded, panel)?, highlight));
    let mut toc = Toc::new(reserved);
    // Each section's place, in page order, with its HTML as anchored there.
    let mut placed: Vec<(String, String)> = Vec::new();
    let mut out = Vec::with_capacity(events.len());
    let mut events = events.into_iter();
    // How many links are open around the event: inline code in one is not linked again.
    let mut in_links = 0usize;
    while let Some(event) = events.next() {
        match event {
            Event::Start(Tag::Link { .. }) => {
                in_links += 1;
                out.push(event);
            }
            Event::End(TagEnd::Link) => {
                in_links = in_links.saturating_sub(1);
                out.push(event);
            }
            // Inline code that names another chapter's code links to that chapter.
            Event::Code(code) if in_links == 0 => match code_link(&code) {
                Some(url) => {
                    let link_type = pulldown_cmark::LinkType::Inline;
                    let (title, id) = (CowStr::from(""), CowStr::from(""));
                    let dest_url = CowStr::from(url);
                    out.push(Event::Start(Tag::Link { link_type, dest_url, title, id }));
                    out.push(Event::Code(code));
                    out.push(Event::End(TagEnd::Link));
                }
                None => out.push(Event::Code(code)),
            },
            Event::Start(Tag::Heading { level, id, classes, attrs })
                if (2..=4).contains(&(level as u8)) =>
            {
                let inner: Vec<Event> = events
                    .by_ref()
                    .take_while(|e| !matches!(e, Event::End(TagEnd::Heading(_))))
                    .collect();
                let mut html = String::new();
                pulldown_cmark::html::push_html(&mut html, inner.iter().cloned());
                // The id as the page writes it (escaped), as an id of HTML is read.
                let explicit = id.as_deref().map(escape);
                let given = toc.heading(level as u8, explicit.as_deref(), &html);
                let id = Some(id.unwrap_or_else(|| CowStr::from(given)));
                out.push(Event::Start(Tag::Heading { level, id, classes, attrs }));
                out.extend(inner);
                out.push(Event::End(TagEnd::Heading(level)));
            }
            // The author's HTML comments are notes to themselves: not on the page.
            Event::Html(html) => {
                out.push(Event::Html(toc.anchor_html(&without_comments(&html)).into()))
            }
            Event::InlineHtml(html) => {
                out.push(Event::InlineHtml(toc.anchor_html(&without_comments(&html)).into()))
            }
            Event::Text(text) => {
                for name in SECTION.spans(&text) {
                    if let Some(html) = sections.get(name) {
                        placed.push((name.to_string(), toc.anchor_html(html)));
                    }
                }
                out.push(Event::Text(text));
            }
            other => out.push(other),
        }
    }
    let mut body = String::with_capacity(expanded.len() * 2);
    pulldown_cmark::html::push_html(&mut body, out.into_iter());
    Ok(Content { body: place(&body, &placed), toc: toc.headings })
}

/// `events` with each run of consecutive texts, and of consecutive HTML, as one event (the
/// same HTML: text is escaped character by character, HTML written as it is), so a
/// section's mark and a heading written as HTML are each read whole.
fn coalesce(events: Vec<Event<'_>>) -> Vec<Event<'_>> {
    let mut out: Vec<Event> = Vec::with_capacity(events.len());
    for event in events {
        match (out.last_mut(), event) {
            (Some(Event::Text(a)), Event::Text(b)) => *a = format!("{a}{b}").into(),
            (Some(Event::Html(a)), Event::Html(b)) => *a = format!("{a}{b}").into(),
            (Some(Event::InlineHtml(a)), Event::InlineHtml(b)) => *a = format!("{a}{b}").into(),
            (_, event) => out.push(event),
        }
    }
    out
}

/// `body` with each section's mark replaced by its HTML, in page order: a paragraph that
/// holds only the mark becomes the section (a section is a block of its own).
fn place(body: &str, placed: &[(String, String)]) -> String {
    let mut out =
        String::with_capacity(body.len() + placed.iter().map(|p| p.1.len()).sum::<usize>());
    let mut rest = body;
    for (name, html) in placed {
        let mark = SECTION.around(name);
        let Some(at) = rest.find(&mark) else { continue };
        let whole = rest[..at].ends_with("<p>") && rest[at + mark.len()..].starts_with("</p>");
        let (start, end) = if whole {
            (at - "<p>".len(), at + mark.len() + "</p>".len())
        } else {
            (at, at + mark.len())
        };
        out.push_str(&rest[..start]);
        out.push_str(html);
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

/// `html` without its comments (`<!-- ... -->`; one left open runs to the end, as a
/// browser reads it).
fn without_comments(html: &str) -> std::borrow::Cow<'_, str> {
    if !html.contains("<!--") {
        return std::borrow::Cow::Borrowed(html);
    }
    let mut out = String::with_capacity(html.len());
    let mut rest = html;
    while let Some(open) = rest.find("<!--") {
        out.push_str(&rest[..open]);
        rest = match rest[open + 4..].find("-->") {
            Some(close) => &rest[open + 4 + close + 3..],
            None => "",
        };
    }
    out.push_str(rest);
    std::borrow::Cow::Owned(out)
}

/// `text` as pulldown-cmark writes an attribute's value.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let _ = pulldown_cmark_escape::escape_html(&mut out, text);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn content(md: &str, sections: &[(&str, &str)]) -> Content {
        let sections = sections.iter().map(|(n, h)| (n.to_string(), h.to_string())).collect();
        render(
            md,
            &sections,
            &["colophon"],
            |_| Ok::<_, ()>("<pre>panel</pre>\n".into()),
            &mut |_, _| None,
            &|_| None,
        )
        .unwrap()
    }

    #[test]
    fn headings_get_ids_in_page_order_with_the_sections() {
        let mark = |n: &str| SECTION.around(n);
        let md = format!(
            "## Results\n\n{}\n\n## Results {{#mine}}\n\n### Colophon\n\nsee {} inline\n\n## Results\n",
            mark("s.html"),
            mark("t.html")
        );
        let c = content(&md, &[("s.html", "<h2>Results</h2>\n"), ("t.html", "<b>T</b>")]);
        let ids: Vec<&str> = c.toc.iter().map(|h| h.id.as_str()).collect();
        assert_eq!(ids, ["results", "results-1", "mine", "colophon-1", "results-2"]);
        assert!(c.body.contains("<h2 id=\"results\">Results</h2>\n<h2 id=\"results-1\">Results</h2>\n\n<h2 id=\"mine\">"), "{}", c.body);
        assert!(c.body.contains("<p>see <b>T</b> inline</p>"), "{}", c.body);
        assert!(!c.body.contains(SECTION.open), "{}", c.body);
    }

    #[test]
    fn headings_in_html_and_panels_are_anchored_too() {
        let md = "```\n[include-by-region: a.rs#x]\n```\n\n<div>\n<h3>Raw one</h3>\n</div>\n\n#### Code `x` & more\n";
        let c = content(md, &[]);
        assert!(c.body.starts_with("<pre>panel</pre>\n"), "{}", c.body);
        assert!(c.body.contains("<h3 id=\"raw-one\">Raw one</h3>"), "{}", c.body);
        // As GitHub makes it: the `&` dropped, each of the spaces around it a dash.
        assert_eq!(c.toc[1].id, "code-x--more");
        assert_eq!(c.toc[1].text, "Code x &amp; more");
    }
}
