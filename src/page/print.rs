//! The course on one page, `OUT/print.html` (as mdBook's print.html): every chapter's
//! title, objectives and text in course order, with the print stylesheet, for printing or
//! saving as a PDF. A chapter's text is its page's article with every id scoped to the
//! chapter (`<id>--<name>`, so two chapters' "Results" stay two anchors), its links and
//! images rewritten to work from the site's root (a link to another chapter's page or
//! heading goes to that chapter on this page), and its scripts left out: the page is
//! static, as the chapter's page reads without JavaScript.
//!
//! Entry point: [`scope`], used by [`crate::page::render`].

/// Attributes whose value is a list of ids.
const ID_LISTS: &[&str] =
    &["id", "for", "aria-labelledby", "aria-describedby", "aria-controls", "aria-owns"];
/// Attributes whose value is a URL.
const URLS: &[&str] = &["href", "src", "xlink:href", "poster"];

/// `html` (the article of chapter `id`'s page) for the one-page course whose chapters are
/// `chapters`: ids scoped, URLs from the site's root, no `<script>` elements.
pub fn scope(html: &str, id: &str, chapters: &[&str]) -> String {
    let html = without_scripts(html);
    let mut out = String::with_capacity(html.len() + html.len() / 16);
    let mut rest = html.as_str();
    while let Some(lt) = rest.find('<') {
        out.push_str(&rest[..lt]);
        rest = &rest[lt..];
        let opens_tag = rest[1..].chars().next().is_some_and(|c| c.is_ascii_alphabetic());
        let Some(end) = opens_tag.then(|| tag_end(rest)).flatten() else {
            out.push('<');
            rest = &rest[1..];
            continue;
        };
        out.push_str(&rewrite_tag(&rest[..end], id, chapters));
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

/// `html` without its `<script>…</script>` elements (a chapter's embedded data and code).
fn without_scripts(html: &str) -> String {
    let mut out = String::with_capacity(html.len());
    let mut rest = html;
    while let Some(at) = rest.find("<script") {
        out.push_str(&rest[..at]);
        match rest[at..].find("</script>") {
            Some(end) => rest = &rest[at + end + "</script>".len()..],
            None => {
                rest = "";
            }
        }
    }
    out.push_str(rest);
    out
}

/// Where the tag that starts `text` (at its `<`) ends, after its `>`: quoted values may
/// hold a `>`.
fn tag_end(text: &str) -> Option<usize> {
    let mut quote: Option<char> = None;
    for (i, c) in text.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '>') => return Some(i + 1),
            _ => {}
        }
    }
    None
}

/// One start tag with its attributes' ids and URLs rewritten.
fn rewrite_tag(tag: &str, id: &str, chapters: &[&str]) -> String {
    let mut out = String::with_capacity(tag.len() + 32);
    let mut rest = tag;
    // `name="value"`, double-quoted as the page's templates, pulldown-cmark and syntect
    // write them.
    while let Some(eq) = rest.find("=\"") {
        let name_start = rest[..eq].rfind(|c: char| c.is_whitespace()).map_or(0, |i| i + 1);
        let name = &rest[name_start..eq];
        let value_start = eq + 2;
        let Some(len) = rest[value_start..].find('"') else { break };
        let value = &rest[value_start..value_start + len];
        out.push_str(&rest[..value_start]);
        out.push_str(&rewrite_value(name, value, id, chapters));
        out.push('"');
        rest = &rest[value_start + len + 1..];
    }
    out.push_str(rest);
    out
}

fn rewrite_value(name: &str, value: &str, id: &str, chapters: &[&str]) -> String {
    let name = name.to_ascii_lowercase();
    if ID_LISTS.contains(&name.as_str()) {
        return value
            .split(' ')
            .map(|v| if v.is_empty() { String::new() } else { format!("{id}--{v}") })
            .collect::<Vec<_>>()
            .join(" ");
    }
    if URLS.contains(&name.as_str()) {
        return url(value, id, chapters);
    }
    // An SVG paint or clip that points at an element of the page.
    value.replace("url(#", &format!("url(#{id}--"))
}

/// A URL of chapter `id`'s page, as seen from the site's root.
fn url(value: &str, id: &str, chapters: &[&str]) -> String {
    if let Some(fragment) = value.strip_prefix('#') {
        return format!("#{id}--{fragment}");
    }
    let external = value.starts_with('/')
        || value.split_once(':').is_some_and(|(scheme, _)| {
            !scheme.is_empty()
                && scheme.chars().all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
        });
    if external || value.is_empty() {
        return value.to_string();
    }
    // Another chapter's page (`../<other>/index.html#x`), or this one's (`index.html#x`):
    // to that chapter on this page.
    let (page, fragment) = value.split_once('#').map_or((value, None), |(p, f)| (p, Some(f)));
    let target = match page.strip_prefix("../") {
        Some(other) => other.strip_suffix("/index.html").or_else(|| other.strip_suffix('/')),
        None => (page == "index.html" || page.is_empty()).then_some(id),
    };
    if let Some(chapter) = target.filter(|c| chapters.contains(c)) {
        return match fragment {
            Some(f) if !f.is_empty() => format!("#{chapter}--{f}"),
            _ => format!("#{chapter}"),
        };
    }
    match value.strip_prefix("../") {
        Some(from_root) => from_root.to_string(),
        None => format!("{id}/{value}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_scoped_and_urls_work_from_the_root() {
        let chapters = ["one", "two"];
        let html = concat!(
            r##"<h2 id="results">Results</h2><a href="#results">here</a> "##,
            r#"<a href="../two/index.html#setup">there</a> <a href="../two/index.html">two</a> "#,
            r#"<img src="assets/p.png" alt="a > b"> <a href="https://example.org/x">out</a> "#,
            r#"<a href="../index.html">index</a> <label for="x">x</label>"#,
            r#"<svg aria-labelledby="t d"><rect fill="url(#g)"/></svg>"#,
            r#"<script>var a = "<b id=\"q\">";</script><code>id="kept"</code> a < b"#,
        );
        assert_eq!(
            scope(html, "one", &chapters),
            concat!(
                r##"<h2 id="one--results">Results</h2><a href="#one--results">here</a> "##,
                r##"<a href="#two--setup">there</a> <a href="#two">two</a> "##,
                r##"<img src="one/assets/p.png" alt="a > b"> <a href="https://example.org/x">out</a> "##,
                r##"<a href="index.html">index</a> <label for="one--x">x</label>"##,
                r##"<svg aria-labelledby="one--t one--d"><rect fill="url(#one--g)"/></svg>"##,
                r##"<code>id="kept"</code> a < b"##,
            )
        );
    }
}
