//! The page's table of contents: every `<h2>`, `<h3>` and `<h4>` of the chapter gets a
//! stable id (a slug of its text, unless it has one), and the list of them. The prose's
//! headings are given theirs as its events are read ([`Toc::heading`], from
//! [`crate::page::content`]); HTML written as HTML (sections) through [`Toc::anchor_html`].

use std::collections::BTreeSet;

use serde::Serialize;

/// One entry of the table of contents.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Heading {
    /// The `id` attribute.
    pub id: String,
    /// The heading's text, tags removed (still HTML-escaped).
    pub text: String,
    /// 2, 3 or 4.
    pub level: u8,
    /// Whether it is in a section its template hides until a script shows it (a live
    /// demo): its entry is hidden too, and shown with it.
    pub hidden: bool,
}

/// `text` as an id, the way GitHub makes a heading's anchor: lowercase; letters and digits
/// of any script, `_` and `-` kept; each space a `-`; everything else (punctuation,
/// apostrophes, symbols) dropped: `What's next?` → `whats-next`, `A - B` → `a---b`.
/// A text with nothing left is `section`.
pub fn slug(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.trim().chars().flat_map(char::to_lowercase) {
        if c.is_alphanumeric() || c == '_' || c == '-' {
            out.push(c);
        } else if c.is_whitespace() {
            out.push('-');
        }
    }
    if out.is_empty() {
        "section".to_string()
    } else {
        out
    }
}

/// `html` with text stripped of tags and of the character references a slug cannot use.
fn plain(html: &str) -> String {
    let mut out = String::with_capacity(html.len());
    let mut in_tag = false;
    for c in html.chars() {
        match c {
            '<' => in_tag = true,
            '>' => in_tag = false,
            c if !in_tag => out.push(c),
            _ => {}
        }
    }
    out
}

/// Where the next `<h2>`–`<h4>` opening tag starts in `html`, and its level.
fn next_heading(html: &str) -> Option<(usize, u8)> {
    let mut from = 0;
    while let Some(at) = html[from..].find("<h") {
        let at = from + at;
        let bytes = html.as_bytes();
        if let (Some(&level), Some(&after)) = (bytes.get(at + 2), bytes.get(at + 3)) {
            if (b'2'..=b'4').contains(&level) && (after == b'>' || after == b' ') {
                return Some((at, level - b'0'));
            }
        }
        from = at + 2;
    }
    None
}

/// The headings of a page, in order, as its content is read: each `<h2>`, `<h3>` and
/// `<h4>` gets a stable id, a slug of its text unless it has one, never an id already
/// taken (a second "Results" becomes `results-1`).
#[derive(Debug, Clone)]
pub struct Toc {
    used: BTreeSet<String>,
    /// The headings so far.
    pub headings: Vec<Heading>,
    /// Whether the HTML being anchored is a hidden section's.
    in_hidden: bool,
}

impl Toc {
    /// A table of contents whose ids avoid `taken` (the ids the page itself uses).
    pub fn new(taken: &[&str]) -> Toc {
        let used = taken.iter().map(|s| s.to_string()).collect();
        Toc { used, headings: Vec::new(), in_hidden: false }
    }

    /// A heading of level `level` whose content is `inner` (HTML), with the id written
    /// for it (`explicit`, as its HTML attribute says it) or none: the id it has.
    pub fn heading(&mut self, level: u8, explicit: Option<&str>, inner: &str) -> String {
        let id = match explicit {
            Some(id) => id.to_string(),
            None => {
                let text = plain(inner);
                let text = text.replace("&quot;", "\"").replace("&lt;", "<").replace("&gt;", ">");
                let base = slug(text.replace("&#39;", "'").replace("&amp;", "&").trim());
                let mut id = base.clone();
                let mut n = 1;
                while self.used.contains(&id) {
                    id = format!("{base}-{n}");
                    n += 1;
                }
                id
            }
        };
        self.used.insert(id.clone());
        self.headings.push(Heading {
            id: id.clone(),
            text: plain(inner).trim().to_string(),
            level,
            hidden: self.in_hidden,
        });
        id
    }

    /// `html` (written as HTML: a section, raw HTML in the prose) with an id on every
    /// `<h2>`, `<h3>` and `<h4>` that has none; its headings join the table of contents.
    pub fn anchor_html(&mut self, html: &str) -> String {
        // A section whose outermost element is `hidden` hides its headings.
        let first = crate::prose::html::start_tags(html).into_iter().next();
        self.in_hidden = first.is_some_and(|tag| {
            let attrs = tag.trim_start_matches('<').trim_end_matches('>').trim_end_matches('/');
            attrs.split_whitespace().skip(1).any(|a| a == "hidden" || a.starts_with("hidden="))
        });
        let out = self.anchor_html_in(html);
        self.in_hidden = false;
        out
    }

    fn anchor_html_in(&mut self, html: &str) -> String {
        let mut out = String::with_capacity(html.len() + 64);
        let mut rest = html;
        while let Some((at, level)) = next_heading(rest) {
            let after = &rest[at + 3..];
            let Some(close) = after.find('>') else { break };
            let attrs = &after[..close];
            let body_start = close + 1;
            let end_tag = format!("</h{level}>");
            let Some(end) = after[body_start..].find(&end_tag) else { break };
            let inner = &after[body_start..body_start + end];
            out.push_str(&rest[..at]);
            let explicit =
                attrs.find("id=\"").map(|i| attrs[i + 4..].split('"').next().unwrap_or_default());
            let id = self.heading(level, explicit, inner);
            if explicit.is_some() {
                out.push_str(&format!("<h{level}{attrs}>"));
            } else {
                out.push_str(&format!("<h{level} id=\"{id}\"{attrs}>"));
            }
            out.push_str(inner);
            out.push_str(&end_tag);
            rest = &after[body_start + end + end_tag.len()..];
        }
        out.push_str(rest);
        out
    }
}

/// `html` with an id on every `<h2>`, `<h3>` and `<h4>` that has none (see [`Toc`]), and
/// those headings in order.
pub fn anchor_headings(html: &str, taken: &[&str]) -> (String, Vec<Heading>) {
    let mut toc = Toc::new(taken);
    let out = toc.anchor_html(html);
    (out, toc.headings)
}

/// One entry of the nested table of contents: a heading and the headings under it (those
/// of a deeper level up to the next one of its level or higher).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Entry<'a> {
    /// The heading.
    #[serde(flatten)]
    pub heading: &'a Heading,
    /// The headings under it.
    pub children: Vec<Entry<'a>>,
}

/// `headings` (in page order) nested by level: an `<h3>` under the `<h2>` before it, an
/// `<h4>` under the `<h3>` (or the `<h2>`) before it.
pub fn nest(headings: &[Heading]) -> Vec<Entry<'_>> {
    fn under<'a>(headings: &'a [Heading], next: &mut usize, level: u8) -> Vec<Entry<'a>> {
        let mut out = Vec::new();
        while let Some(heading) = headings.get(*next).filter(|h| h.level > level) {
            *next += 1;
            let children = under(headings, next, heading.level);
            out.push(Entry { heading, children });
        }
        out
    }
    under(headings, &mut 0, 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_are_lowercase_words_joined_by_dashes() {
        assert_eq!(
            slug("Why behaviour cloning dies of covariate shift"),
            "why-behaviour-cloning-dies-of-covariate-shift"
        );
        assert_eq!(slug("Walks: ask the oracle!"), "walks-ask-the-oracle");
        assert_eq!(slug("  ***  "), "section");
        // As GitHub makes them: apostrophes and punctuation dropped, each space a dash,
        // `_` and `-` kept, letters of any script kept.
        assert_eq!(slug("What's next"), "whats-next");
        assert_eq!(slug("What\u{2019}s next?"), "whats-next");
        assert_eq!(slug("Chapter 4.2: the (honest) ceiling"), "chapter-42-the-honest-ceiling");
        assert_eq!(slug("A - B"), "a---b");
        assert_eq!(slug("snake_case and kebab-case"), "snake_case-and-kebab-case");
        assert_eq!(slug("Über die Fehler: Straße"), "über-die-fehler-straße");
        assert_eq!(slug("Ошибки и 误差"), "ошибки-и-误差");
        assert_eq!(slug("C++ & Rust"), "c--rust");
    }

    #[test]
    fn a_hidden_sections_headings_are_hidden_entries() {
        let mut toc = Toc::new(&[]);
        toc.anchor_html("<section id=\"demo\" class=\"x\" hidden><h2>Try it</h2></section>");
        toc.anchor_html("<section class=\"hidden-text\"><h2>Shown</h2></section>");
        toc.anchor_html("<div data-hidden=\"no\"><h3>Also shown</h3></div>");
        let hidden: Vec<bool> = toc.headings.iter().map(|h| h.hidden).collect();
        assert_eq!(hidden, vec![true, false, false]);
    }

    #[test]
    fn headings_get_ids_and_keep_theirs() {
        let html = "<h2>Results</h2><p>x</p><h2 id=\"mine\">Mine</h2><h3>Deep</h3><h2>Results</h2><h2>Run <code>it</code></h2><h4>Deep</h4><h5>Not</h5><header>x</header>";
        let (out, toc) = anchor_headings(html, &["run-it"]);
        assert_eq!(
            out,
            "<h2 id=\"results\">Results</h2><p>x</p><h2 id=\"mine\">Mine</h2><h3 id=\"deep\">Deep</h3><h2 id=\"results-1\">Results</h2><h2 id=\"run-it-1\">Run <code>it</code></h2><h4 id=\"deep-1\">Deep</h4><h5>Not</h5><header>x</header>"
        );
        let ids: Vec<&str> = toc.iter().map(|h| h.id.as_str()).collect();
        assert_eq!(ids, vec!["results", "mine", "deep", "results-1", "run-it-1", "deep-1"]);
        assert_eq!(toc[4].text, "Run it");
        let levels: Vec<u8> = toc.iter().map(|h| h.level).collect();
        assert_eq!(levels, vec![2, 2, 3, 2, 2, 4]);
    }

    #[test]
    fn the_table_of_contents_nests_by_level() {
        let h = |id: &str, level| Heading { id: id.into(), text: id.into(), level, hidden: false };
        let headings =
            [h("a", 2), h("a1", 3), h("a1x", 4), h("a2", 3), h("b", 2), h("bx", 4), h("by", 3)];
        let tree = nest(&headings);
        let shape: Vec<(&str, Vec<(&str, usize)>)> = tree
            .iter()
            .map(|e| {
                (
                    e.heading.id.as_str(),
                    e.children.iter().map(|c| (c.heading.id.as_str(), c.children.len())).collect(),
                )
            })
            .collect();
        assert_eq!(
            shape,
            vec![("a", vec![("a1", 1), ("a2", 0)]), ("b", vec![("bx", 0), ("by", 0)])]
        );
        assert!(nest(&[]).is_empty());
    }
}
