//! Numbers typed by hand on a measured chapter's page.
//!
//! The check is an allowlist: every number in a text that reaches the page — the
//! prose (its paragraphs, headings, tables, HTML, link titles and image text, checked
//! claims' sentences), the text the chapter's templates render (a file's text or markdown
//! they show included), and meta.yaml's strings — must be printed from data by a template
//! expression, be a bare small integer (below 1000: a count, a chapter, a step), or be
//! declared on purpose (`{{ "95%" | lit }}`, or listed under `literals:` in meta.yaml).
//! The expanded text marks every print's output ([`crate::prose::document::BOUND_OPEN`]); what lies
//! outside the marks was typed.
//!
//! [`scan`] finds the numbers of a text: percentages (`21.5%`, `7,0 %`), decimals (`0.215`,
//! `.07`, `7,0`), thousands (`1,000`), fractions (`43/200`, `14 of 200`), durations
//! (`3 min`, `45 s`, with any space), magnitudes (`24k`), and integers of 1000 or more,
//! each with its sign. Versions (`0.8.5`), identifiers (`x86_64`, `ch4`, `3d`) and math
//! are not numbers. [`judge`] says which of them the page may not show.
//!
//! Entry points: [`scan`], [`markdown_texts`], [`html_texts`], [`mask`].

use crate::prose::html::{attribute, decode_entities};
use crate::prose::markers::{BOUND, PRINTED};
use crate::prose::quantity::{fixed, Quantity, QuantityValue};

/// What a typed number looks like.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Form {
    /// `X%` with `digits` decimals; `sign` is `+`, `-` or none.
    Percent {
        /// The digits as typed, without sign or `%`.
        text: String,
        /// Decimals shown.
        digits: usize,
        /// The sign typed, if any.
        sign: Option<char>,
    },
    /// A decimal with `digits` decimals.
    Decimal {
        /// The digits as typed, without sign.
        text: String,
        /// Decimals shown.
        digits: usize,
        /// The sign typed, if any.
        sign: Option<char>,
    },
    /// `k/n`.
    Fraction {
        /// Successes.
        k: u64,
        /// Trials.
        n: u64,
    },
    /// A number followed by a unit of time.
    Duration,
    /// Any other number that is not a bare small integer (`1,000`, `24k`, `2026`).
    Other,
}

/// A number found in the prose's text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Typed {
    /// Byte offset in the prose source.
    pub offset: usize,
    /// As typed (sign and unit included).
    pub text: String,
    /// What it is.
    pub form: Form,
}

/// A hand-typed number the gate reports.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Found {
    /// It equals a measured value: the bindings that give it (at most three) and how many
    /// more there are.
    Measured {
        /// As typed.
        typed: String,
        /// Bindings that print it, e.g. `{{ seed0.points[0].rate | pct(digits=1) }}`.
        bindings: Vec<String>,
        /// How many further bindings give the same text.
        more: usize,
    },
    /// It is a wall-clock figure that does not come from the ledger.
    Duration {
        /// As typed.
        typed: String,
    },
    /// Nothing binds it, and the chapter does not declare it.
    Unbound {
        /// As typed.
        typed: String,
    },
}

const UNITS: [&str; 14] = [
    "min", "mins", "minute", "minutes", "s", "sec", "secs", "second", "seconds", "h", "hr", "hrs",
    "hour", "hours",
];

/// Spaces that may stand between a number and its unit.
fn is_space(c: char) -> bool {
    matches!(c, ' ' | '\u{a0}' | '\u{2009}' | '\u{202f}' | '\u{2007}')
}

fn is_word(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// `text` with every printed value (between the bound marks; `depth` carries an open
/// mark from one text to the next) replaced by one [`PRINTED`].
pub fn mask(text: &str, depth: &mut usize) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            c if c == BOUND.open => {
                if *depth == 0 {
                    out.push(PRINTED);
                }
                *depth += 1;
            }
            c if c == BOUND.close => *depth = depth.saturating_sub(1),
            c if *depth == 0 => out.push(c),
            _ => {}
        }
    }
    out
}

/// Every number in `text` that is not a bare integer below 1000 (offsets relative to
/// `text`). Linear in the text's length.
pub fn scan(text: &str) -> Vec<Typed> {
    let chars: Vec<(usize, char)> = text.char_indices().collect();
    let at = |i: usize| chars.get(i).map(|&(_, c)| c);
    let byte = |k: usize| chars.get(k).map_or(text.len(), |&(b, _)| b);
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i].1;
        let prev = i.checked_sub(1).and_then(at);
        let leading_dot = c == '.'
            && at(i + 1).is_some_and(|d| d.is_ascii_digit())
            && prev.is_none_or(|p| !is_word(p) && p != '.');
        if !(c.is_ascii_digit() || leading_dot) {
            i += 1;
            continue;
        }
        // Inside an identifier or a path (`x86_64`, `ch4.2`, `4.2/x`): skip the word.
        if prev.is_some_and(|p| is_word(p) || matches!(p, '/' | '#' | '\\')) {
            while at(i).is_some_and(|c| is_word(c) || c == '.') {
                i += 1;
            }
            continue;
        }
        let start = i;
        let (mut dots, mut commas, mut decimals) = (0usize, 0usize, 0usize);
        while let Some(c) = at(i) {
            if c.is_ascii_digit() {
                i += 1;
            } else if matches!(c, '.' | ',') && at(i + 1).is_some_and(|d| d.is_ascii_digit()) {
                if c == '.' {
                    dots += 1;
                } else {
                    commas += 1;
                }
                i += 1;
                decimals = 0;
                while at(i).is_some_and(|d| d.is_ascii_digit()) {
                    i += 1;
                    decimals += 1;
                }
            } else {
                break;
            }
        }
        let end_digits = i;
        if dots >= 2 {
            continue; // a version, 0.8.5
        }
        let digits_text = text[byte(start)..byte(end_digits)].to_string();
        let (sign, sign_start) = match prev {
            Some(s @ ('+' | '-' | '\u{2212}' | '±'))
                if start < 2 || at(start - 2).is_none_or(|p| !is_word(p) && p != ')') =>
            {
                (Some(if s == '+' { '+' } else { '-' }), start - 1)
            }
            _ => (None, start),
        };
        let typed = |from: usize, to: usize| text[byte(from)..byte(to)].to_string();
        // A letter right after the digits: a unit, a magnitude, an ordinal or an identifier.
        let word = word_at(&chars, i);
        if !word.is_empty() {
            let end = i + word.chars().count();
            let alone = at(end).is_none_or(|c| !is_word(c));
            if UNITS.contains(&word.as_str()) && alone {
                out.push(Typed {
                    offset: byte(start),
                    text: typed(start, end),
                    form: Form::Duration,
                });
            } else if matches!(word.as_str(), "k" | "K" | "M" | "B") && alone {
                out.push(Typed {
                    offset: byte(sign_start),
                    text: typed(sign_start, end),
                    form: Form::Other,
                });
            }
            // `3d`, `2nd`, `v1`: not a number of the text.
            i = end;
            while at(i).is_some_and(is_word) {
                i += 1;
            }
            continue;
        }
        // k/n
        if at(i) == Some('/')
            && at(i + 1).is_some_and(|c| c.is_ascii_digit())
            && dots == 0
            && commas == 0
        {
            let mut j = i + 1;
            while at(j).is_some_and(|c| c.is_ascii_digit()) {
                j += 1;
            }
            let (k, n) = (digits_text.parse().ok(), text[byte(i + 1)..byte(j)].parse().ok());
            if let (Some(k), Some(n)) = (k, n) {
                out.push(Typed {
                    offset: byte(start),
                    text: typed(start, j),
                    form: Form::Fraction { k, n },
                });
            }
            i = j;
            continue;
        }
        // Optional space, then `%`, `‰` or a unit of time.
        let mut j = i;
        while at(j).is_some_and(is_space) && j < i + 2 {
            j += 1;
        }
        if matches!(at(j), Some('%' | '‰')) {
            let text_digits = digits_text.replace(',', ".");
            let digits = if dots + commas > 0 { decimals } else { 0 };
            out.push(Typed {
                offset: byte(sign_start),
                text: typed(sign_start, j + 1),
                form: Form::Percent { text: text_digits, digits, sign },
            });
            i = j + 1;
            continue;
        }
        let unit = word_at(&chars, j);
        if j > i && UNITS.contains(&unit.as_str()) {
            let end = j + unit.chars().count();
            if at(end).is_none_or(|c| !is_word(c)) {
                out.push(Typed {
                    offset: byte(start),
                    text: typed(start, end),
                    form: Form::Duration,
                });
                i = end;
                continue;
            }
        }
        // `14 of 200`, `14 out of 200`: a count.
        if dots == 0 && commas == 0 {
            let rest_from = byte(i);
            let mut rest_to = (rest_from + 24).min(text.len());
            while !text.is_char_boundary(rest_to) {
                rest_to -= 1;
            }
            let rest = &text[rest_from..rest_to];
            let words: Vec<&str> = rest.split_whitespace().collect();
            let of_at = match words.as_slice() {
                ["of", ..] => Some(1),
                ["out", "of", ..] => Some(2),
                _ => None,
            };
            if let Some(w) = of_at {
                let n_text: String = words.get(w).map_or(String::new(), |t| {
                    t.chars().take_while(|c| c.is_ascii_digit()).collect()
                });
                if let (Ok(k), Ok(n)) = (digits_text.parse::<u64>(), n_text.parse::<u64>()) {
                    // Find where N ends, in chars.
                    let mut j = i;
                    let mut seen = 0;
                    while seen < w && j < chars.len() {
                        while at(j).is_some_and(char::is_whitespace) {
                            j += 1;
                        }
                        while at(j).is_some_and(|c| !c.is_whitespace()) {
                            j += 1;
                        }
                        seen += 1;
                    }
                    while at(j).is_some_and(char::is_whitespace) {
                        j += 1;
                    }
                    let end = j + n_text.chars().count();
                    out.push(Typed {
                        offset: byte(start),
                        text: typed(start, end),
                        form: Form::Fraction { k, n },
                    });
                    i = end;
                    continue;
                }
            }
        }
        if dots > 0 || (commas > 0 && decimals != 3) {
            let digits = decimals;
            out.push(Typed {
                offset: byte(sign_start),
                text: typed(sign_start, end_digits),
                form: Form::Decimal { text: digits_text.replace(',', "."), digits, sign },
            });
            continue;
        }
        // An integer: bare and small, it is a count or a name; else it is a number.
        let value: Option<u64> = digits_text.replace(',', "").parse().ok();
        if sign.is_some() || commas > 0 || value.is_none_or(|v| v >= 1000) {
            out.push(Typed {
                offset: byte(sign_start),
                text: typed(sign_start, end_digits),
                form: Form::Other,
            });
        }
    }
    out
}

/// The word (letters only) starting at char index `i`, cut after 8 letters (longer than
/// any unit, so a longer word never equals one, and a long word is not read again).
fn word_at(chars: &[(usize, char)], i: usize) -> String {
    chars[i.min(chars.len())..]
        .iter()
        .map(|&(_, c)| c)
        .take_while(|c| c.is_alphabetic())
        .take(8)
        .collect()
}

/// The bindings that print `typed`'s text from `quantities`.
fn bindings_for(form: &Form, quantities: &[Quantity]) -> Vec<String> {
    let mut out: Vec<(bool, String)> = Vec::new();
    let sign_ok = |sign: Option<char>, v: f64| match sign {
        Some('+') => v >= 0.0,
        Some(_) => v < 0.0,
        None => true,
    };
    for q in quantities {
        let binding = match (form, &q.value) {
            (Form::Percent { text, digits, sign }, QuantityValue::Fraction(v))
                if sign_ok(*sign, *v) && fixed((v * 100.0).abs(), *digits) == *text =>
            {
                let filter = if q.interval { "ci_pct" } else { "pct" };
                format!("{{{{ {} | {filter}(digits={digits}) }}}}", q.path)
            }
            (
                Form::Decimal { text, digits, sign },
                QuantityValue::Fraction(v) | QuantityValue::Number(v),
            ) if sign_ok(*sign, *v) && fixed(v.abs(), *digits) == *text => {
                let filter = match (q.interval, sign.is_some()) {
                    (true, true) => "signed_ci",
                    (true, false) => "ci",
                    (false, true) => "signed",
                    (false, false) => "num",
                };
                format!("{{{{ {} | {filter}(digits={digits}) }}}}", q.path)
            }
            (Form::Fraction { k, n }, QuantityValue::Count { k: qk, n: qn, fields })
                if k == qk && n == qn =>
            {
                match fields {
                    None => format!("{{{{ {} | kn }}}}", q.path),
                    Some((fk, fn_)) => {
                        format!("{{{{ {p}.{fk} }}}}/{{{{ {p}.{fn_} }}}}", p = q.path)
                    }
                }
            }
            _ => continue,
        };
        if !out.iter().any(|(_, b)| *b == binding) {
            out.push((q.interval, binding));
        }
    }
    // The same kind of value first: a single value before an interval's bound (a stable
    // sort keeps the records' seed order within each kind).
    out.sort_by_key(|(interval, _)| *interval);
    out.into_iter().map(|(_, b)| b).collect()
}

/// What `t` is when the page may not show it as typed: a measured value (with the
/// bindings that print it), a wall-clock figure, or a number nothing binds. None when it
/// is declared in `literals` (as typed, sign and unit included).
pub fn judge(t: &Typed, quantities: &[Quantity], literals: &[String]) -> Option<Found> {
    if literals.iter().any(|l| l.trim() == t.text.trim()) {
        return None;
    }
    if t.form == Form::Duration {
        return Some(Found::Duration { typed: t.text.clone() });
    }
    let all = bindings_for(&t.form, quantities);
    if all.is_empty() {
        return Some(Found::Unbound { typed: t.text.clone() });
    }
    let more = all.len().saturating_sub(3);
    Some(Found::Measured {
        typed: t.text.clone(),
        bindings: all.into_iter().take(3).collect(),
        more,
    })
}

/// The texts of expanded markdown that reach the page, in order, each with the 1-based
/// line where it starts: every paragraph, heading, list item and table cell (inline HTML,
/// emphasis and escapes resolved, so `7.*0*%` and `7.0\%` read as typed), every HTML
/// block's text and its `title`/`alt`/`aria-label` attributes, link titles, and each
/// formula (`$...$`, `$$...$$`: a number in a formula is typed like any other). Code is not
/// text.
pub fn markdown_texts(markdown: &str) -> Vec<(String, usize)> {
    use pulldown_cmark::{Event, Parser, Tag, TagEnd};
    let mut out: Vec<(String, usize)> = Vec::new();
    let mut lines = crate::located::Locator::new(markdown);
    let mut current = String::new();
    let mut start_line = 1;
    let mut in_code = false;
    let flush = |current: &mut String, line: usize, out: &mut Vec<(String, usize)>| {
        if !current.trim().is_empty() {
            out.push((std::mem::take(current), line));
        }
        current.clear();
    };
    for (event, range) in
        Parser::new_ext(markdown, crate::prose::document::options()).into_offset_iter()
    {
        match event {
            Event::Start(Tag::CodeBlock(_)) => in_code = true,
            Event::End(TagEnd::CodeBlock) => in_code = false,
            Event::Start(Tag::Paragraph | Tag::Heading { .. } | Tag::Item | Tag::TableCell) => {
                flush(&mut current, start_line, &mut out);
                start_line = lines.locate(range.start).0;
            }
            Event::End(
                TagEnd::Paragraph | TagEnd::Heading(_) | TagEnd::Item | TagEnd::TableCell,
            ) => {
                flush(&mut current, start_line, &mut out);
            }
            Event::Start(Tag::Link { title, .. } | Tag::Image { title, .. })
                if !title.is_empty() =>
            {
                out.push((title.to_string(), lines.locate(range.start).0));
            }
            Event::Text(t) if !in_code => {
                if current.is_empty() {
                    start_line = lines.locate(range.start).0;
                }
                current.push_str(&t);
            }
            Event::SoftBreak | Event::HardBreak => current.push(' '),
            Event::Code(_) => current.push(' '),
            Event::InlineMath(m) | Event::DisplayMath(m) => {
                current.push(' ');
                out.push((m.to_string(), lines.locate(range.start).0));
            }
            Event::InlineHtml(h) => current.push_str(&html_texts(&h).join(" ")),
            Event::Html(h) => {
                let line = lines.locate(range.start).0;
                for text in html_texts(&h) {
                    out.push((text, line));
                }
            }
            _ => {}
        }
    }
    flush(&mut current, start_line, &mut out);
    out
}

/// The texts of an HTML fragment that reach the reader, in order: its text (entities
/// decoded; inline elements such as `<em>` do not split a number) and its `title`, `alt`
/// and `aria-label` attributes. Scripts, styles, `<code>` and `<pre>` are not text.
pub fn html_texts(html: &str) -> Vec<String> {
    const INLINE: [&str; 14] = [
        "em", "strong", "b", "i", "span", "a", "sub", "sup", "small", "mark", "abbr", "s", "u",
        "tspan",
    ];
    const SKIP: [&str; 4] = ["script", "style", "code", "pre"];
    let mut out = Vec::new();
    let mut current = String::new();
    let mut skip: Option<String> = None;
    let mut rest = html;
    while !rest.is_empty() {
        let Some(lt) = rest.find('<') else {
            if skip.is_none() {
                current.push_str(&decode_entities(rest));
            }
            break;
        };
        if skip.is_none() {
            current.push_str(&decode_entities(&rest[..lt]));
        }
        rest = &rest[lt..];
        let end = if rest.starts_with("<!--") {
            rest.find("-->").map_or(rest.len(), |e| e + 3)
        } else {
            rest.find('>').map_or(rest.len(), |e| e + 1)
        };
        let tag = &rest[..end];
        rest = &rest[end..];
        let closing = tag.starts_with("</");
        let name: String = tag
            .trim_start_matches('<')
            .trim_start_matches('/')
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric())
            .collect::<String>()
            .to_ascii_lowercase();
        if let Some(open) = &skip {
            if closing && *open == name {
                skip = None;
            }
            continue;
        }
        if !closing && SKIP.contains(&name.as_str()) && !tag.ends_with("/>") {
            skip = Some(name);
            continue;
        }
        if !INLINE.contains(&name.as_str()) {
            if !current.trim().is_empty() {
                out.push(std::mem::take(&mut current));
            }
            current.clear();
        }
        for attr in ["title", "alt", "aria-label"] {
            if let Some(value) = attribute(tag, attr) {
                out.push(decode_entities(&value));
            }
        }
    }
    if !current.trim().is_empty() {
        out.push(current);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn forms(text: &str) -> Vec<String> {
        scan(text).into_iter().map(|t| t.text).collect()
    }

    #[test]
    fn finds_every_number_that_is_not_a_bare_small_integer() {
        assert_eq!(
            forms("The base reaches 21.5% (43/200), step 2 +0.064 over it in 3.2 min; 45 s more."),
            vec!["21.5%", "43/200", "+0.064", "3.2 min", "45 s"]
        );
        // The forms a deny-list missed.
        assert_eq!(
            forms("7,0% and .07, 14 of 200, 9 out of 40, 3\u{2009}min, 1,000 runs, 24k frames in 2026"),
            vec!["7,0%", ".07", "14 of 200", "9 out of 40", "3\u{2009}min", "1,000", "24k", "2026"]
        );
        assert_eq!(forms("the 95% Wilson interval and a 95 % CI"), vec!["95%", "95 %"]);
        assert_eq!(forms("Chapter 4.2 is here."), vec!["4.2"]);
    }

    #[test]
    fn ignores_small_integers_versions_and_identifiers() {
        assert!(forms("Chapter 4 uses 200 starts, 3 seeds and 2nd tries.").is_empty());
        assert!(forms("rand 0.8.5 and v1.2.3 on ch4.2 x86_64 3d run_2 #4").is_empty());
    }

    #[test]
    fn printed_values_are_masked_across_texts() {
        let (o, c) = (BOUND.open, BOUND.close);
        let mut depth = 0;
        let first = mask(&format!("BC {o}21.5%{c} and 7.5%, then {o}a"), &mut depth);
        assert_eq!(forms(&first), vec!["7.5%"]);
        assert_eq!(depth, 1, "a mark still open");
        let second = mask(&format!("12.5%{c} typed 0.3"), &mut depth);
        assert_eq!(forms(&second), vec!["0.3"]);
        assert_eq!(depth, 0);
    }

    #[test]
    fn page_texts_resolve_markup_and_skip_code() {
        let md = "A *7.*0*%* rate, `0.5` in code, 7.5\\% escaped.\n\n<p title=\"at 0.25\">3.5 &#37; <code>9.9</code></p>\n\n```\n1.5\n```\n\n[x](http://a \"t 0.75\")\n";
        let texts: Vec<String> = markdown_texts(md).into_iter().map(|(t, _)| t).collect();
        let all: Vec<String> = texts.iter().flat_map(|t| forms(t)).collect();
        assert_eq!(all, vec!["7.0%", "7.5%", "0.25", "3.5 %", "0.75"], "{texts:?}");
        let html =
            "<svg><text>12.5%</text><text>1<tspan>.5</tspan></text></svg><script>0.5</script>";
        let all: Vec<String> = html_texts(html).iter().flat_map(|t| forms(t)).collect();
        assert_eq!(all, vec!["12.5%", "1.5"]);
    }

    #[test]
    fn declared_literals_pass() {
        let t = &scan("a 95% level")[0];
        assert_eq!(judge(t, &[], &["95%".to_string()]), None);
        assert_eq!(judge(t, &[], &[]), Some(Found::Unbound { typed: "95%".into() }));
    }

    #[test]
    fn matches_measured_values_at_the_precision_shown() {
        let q = |v, path: &str, interval| Quantity {
            value: QuantityValue::Fraction(v),
            path: path.into(),
            interval,
        };
        let quantities = vec![
            q(0.215, "seed0.bc.rate", false),
            q(0.0644, "seed0.best.diff", false),
            q(0.027, "seed0.bc.wilson", true),
            Quantity {
                value: QuantityValue::Count { k: 43, n: 200, fields: None },
                path: "seed0.bc".into(),
                interval: false,
            },
        ];
        let b = |form: Form| bindings_for(&form, &quantities);
        let pct = |t: &str, d| Form::Percent { text: t.into(), digits: d, sign: None };
        assert_eq!(b(pct("21.5", 1)), vec!["{{ seed0.bc.rate | pct(digits=1) }}"]);
        assert_eq!(b(pct("22", 0)), vec!["{{ seed0.bc.rate | pct(digits=0) }}"]);
        assert!(b(pct("21.6", 1)).is_empty());
        let dec = |t: &str, d, s| Form::Decimal { text: t.into(), digits: d, sign: s };
        assert_eq!(b(dec("0.064", 3, Some('+'))), vec!["{{ seed0.best.diff | signed(digits=3) }}"]);
        assert!(b(dec("0.064", 3, Some('-'))).is_empty());
        assert_eq!(b(dec("0.027", 3, None)), vec!["{{ seed0.bc.wilson | ci(digits=3) }}"]);
        assert_eq!(b(Form::Fraction { k: 43, n: 200 }), vec!["{{ seed0.bc | kn }}"]);
        assert!(b(Form::Fraction { k: 44, n: 200 }).is_empty());
    }
}
