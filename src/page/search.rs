//! The text of a page as the course's search reads it: the body's HTML (the prose and the
//! sections its templates render) cut at its `h2`–`h4` headings, tags removed, character
//! references decoded, whitespace collapsed; what is code or drawing (`<pre>`, `<script>`,
//! `<style>`, `<svg>`, `<template>`, `<math>`'s annotations) left out, so the index stays
//! the size of the words a reader reads.
//!
//! Entry point: [`sections`].

use crate::prose::html;

/// Elements whose content is not searched.
const SKIPPED: &[&str] = &["pre", "script", "style", "svg", "template", "annotation", "button"];

/// The most characters of one section's text the index keeps.
pub const MAX_SECTION_CHARS: usize = 6000;

/// One stretch of a page: the id of the heading it starts at (None before the first) and
/// its text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Section {
    /// The heading's id.
    pub id: Option<String>,
    /// The text under it, up to the next heading.
    pub text: String,
}

/// The text of `body` (a page's HTML), cut at its headings.
pub fn sections(body: &str) -> Vec<Section> {
    let mut out = vec![Section { id: None, text: String::new() }];
    let mut skip: Option<String> = None;
    let mut heading = false;
    let mut rest = body;
    while !rest.is_empty() {
        let Some(lt) = rest.find('<') else {
            if skip.is_none() && !heading {
                push_text(&mut out, rest);
            }
            break;
        };
        if skip.is_none() && !heading {
            push_text(&mut out, &rest[..lt]);
        }
        rest = &rest[lt..];
        if rest.starts_with("<!--") {
            rest = rest.find("-->").map_or("", |e| &rest[e + 3..]);
            continue;
        }
        let end = rest.find('>').map_or(rest.len(), |e| e + 1);
        let tag = &rest[..end];
        rest = &rest[end..];
        let closing = tag.starts_with("</");
        let name = html::tag_name(tag);
        if let Some(skipped) = &skip {
            if closing && *skipped == name {
                skip = None;
            }
            continue;
        }
        if !closing && SKIPPED.contains(&name.as_str()) && !tag.ends_with("/>") {
            skip = Some(name);
            continue;
        }
        if matches!(name.as_str(), "h2" | "h3" | "h4") {
            if closing {
                heading = false;
            } else {
                heading = true;
                let id = html::attribute(tag, "id").map(|id| html::decode_entities(&id));
                out.push(Section { id, text: String::new() });
            }
            continue;
        }
        // A block boundary separates words.
        if is_block(&name) {
            if let Some(last) = out.last_mut() {
                last.text.push(' ');
            }
        }
    }
    for section in &mut out {
        let collapsed = section.text.split_whitespace().collect::<Vec<_>>().join(" ");
        let mut text: String = collapsed.chars().take(MAX_SECTION_CHARS).collect();
        if text.len() < collapsed.len() {
            text.push('…');
        }
        section.text = text;
    }
    out.retain(|s| s.id.is_some() || !s.text.is_empty());
    out
}

fn is_block(name: &str) -> bool {
    matches!(
        name,
        "p" | "li"
            | "div"
            | "section"
            | "figure"
            | "figcaption"
            | "td"
            | "th"
            | "tr"
            | "br"
            | "blockquote"
            | "table"
            | "caption"
            | "dt"
            | "dd"
            | "ul"
            | "ol"
            | "fieldset"
            | "legend"
            | "label"
            | "aside"
            | "details"
            | "summary"
            | "math"
            | "h5"
            | "h6"
    )
}

/// Append `raw` (text between tags) to the last section, decoded.
fn push_text(out: &mut [Section], raw: &str) {
    if let Some(last) = out.last_mut() {
        last.text.push_str(&html::decode_entities(raw));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_cut_at_headings_without_code_or_drawings() {
        let body = "<p>Before &amp; after.</p>\n<h2 id=\"one\">One</h2>\n<p>A <em>rate</em> is\ncounts.</p><pre><code>x = 1</code></pre><svg><text>9</text></svg><ul><li>Wilson</li><li>interval</li></ul>\n<h3 id=\"two\">Two</h3><table><tr><td>a</td><td>b</td></tr></table><!-- note -->";
        let got = sections(body);
        let texts: Vec<(Option<&str>, &str)> =
            got.iter().map(|s| (s.id.as_deref(), s.text.as_str())).collect();
        assert_eq!(
            texts,
            [
                (None, "Before & after."),
                (Some("one"), "A rate is counts. Wilson interval"),
                (Some("two"), "a b"),
            ]
        );
    }
}
