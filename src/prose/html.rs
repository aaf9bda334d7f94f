//! Reading the HTML a chapter's templates write (its sections): start tags and their
//! attributes, and text with its character references decoded. Enough for what the tool
//! asks of that HTML (the ids, links and images a section holds, the text it shows), not a
//! full HTML parser.

/// Every start tag of `html`, in order, as written from `<` to `>`: comments are skipped,
/// and so is the content of `<script>` and `<style>` (text, not tags).
pub fn start_tags(html: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = html;
    while let Some(lt) = rest.find('<') {
        rest = &rest[lt..];
        if rest.starts_with("<!--") {
            rest = rest.find("-->").map_or("", |e| &rest[e + 3..]);
            continue;
        }
        let end = rest.find('>').map_or(rest.len(), |e| e + 1);
        let tag = &rest[..end];
        rest = &rest[end..];
        let name = tag_name(tag);
        if name.is_empty() || tag.starts_with("</") {
            continue;
        }
        out.push(tag);
        if (name == "script" || name == "style") && !tag.ends_with("/>") {
            let close = format!("</{name}");
            rest = rest.to_ascii_lowercase().find(&close).map_or("", |c| &rest[c..]);
        }
    }
    out
}

/// The element name of a tag written from `<` to `>`, in lower case, for a start tag and a
/// closing one alike (`<Pre class=x>` and `</pre>` are both `pre`); empty for `<!...>`.
pub fn tag_name(tag: &str) -> String {
    let name = tag.trim_start_matches('<').trim_start_matches('/');
    name.chars().take_while(|c| c.is_ascii_alphanumeric()).collect::<String>().to_ascii_lowercase()
}

/// The value of attribute `name` in an HTML start tag.
pub fn attribute(tag: &str, name: &str) -> Option<String> {
    let lower = tag.to_ascii_lowercase();
    let mut from = 0;
    while let Some(found) = lower[from..].find(name) {
        let at = from + found;
        from = at + name.len();
        let before_ok = lower[..at].ends_with(|c: char| c.is_whitespace());
        let after = lower[from..].trim_start();
        if !before_ok || !after.starts_with('=') {
            continue;
        }
        let value_at = tag.len() - after.len() + 1;
        let value = tag[value_at..].trim_start();
        let quote = value.chars().next()?;
        if quote == '"' || quote == '\'' {
            let body = &value[1..];
            return Some(body[..body.find(quote).unwrap_or(body.len())].to_string());
        }
        return Some(
            value.split(|c: char| c.is_whitespace() || c == '>').next().unwrap_or("").to_string(),
        );
    }
    None
}

/// `text` with HTML's character references decoded (the named ones that matter for
/// numbers, and every numeric one).
pub fn decode_entities(text: &str) -> String {
    if !text.contains('&') {
        return text.to_string();
    }
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(amp) = rest.find('&') {
        out.push_str(&rest[..amp]);
        rest = &rest[amp..];
        let Some(semi) = rest[..rest.len().min(12)].find(';') else {
            out.push('&');
            rest = &rest[1..];
            continue;
        };
        let name = &rest[1..semi];
        let decoded = match name {
            "amp" => Some('&'),
            "lt" => Some('<'),
            "gt" => Some('>'),
            "quot" => Some('"'),
            "apos" => Some('\''),
            "nbsp" => Some('\u{a0}'),
            "thinsp" => Some('\u{2009}'),
            "percnt" => Some('%'),
            "period" => Some('.'),
            "comma" => Some(','),
            "minus" => Some('\u{2212}'),
            _ => name
                .strip_prefix("#x")
                .or_else(|| name.strip_prefix("#X"))
                .and_then(|h| u32::from_str_radix(h, 16).ok())
                .or_else(|| name.strip_prefix('#').and_then(|d| d.parse().ok()))
                .and_then(char::from_u32),
        };
        match decoded {
            Some(c) => {
                out.push(c);
                rest = &rest[semi + 1..];
            }
            None => {
                out.push('&');
                rest = &rest[1..];
            }
        }
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn start_tags_skip_comments_and_script_text() {
        let html = "<p id=\"a\">x</p><!-- <a href=\"no\"> --><script>if (a<b) { s = '<a href=\"js\">'; }</script><img src='i.svg' alt=x>";
        let tags = start_tags(html);
        assert_eq!(tags, ["<p id=\"a\">", "<script>", "<img src='i.svg' alt=x>"]);
        assert_eq!(attribute(tags[0], "id").as_deref(), Some("a"));
        assert_eq!(attribute(tags[2], "src").as_deref(), Some("i.svg"));
        assert_eq!(attribute(tags[2], "alt").as_deref(), Some("x"));
        assert_eq!(attribute("<a data-href=\"d\" href=\"h\">", "href").as_deref(), Some("h"));
    }

    #[test]
    fn character_references_are_decoded() {
        assert_eq!(
            decode_entities("a &amp; b &#x2F; &#47; &lt;&gt; &bogus; &"),
            "a & b / / <> &bogus; &"
        );
    }
}
