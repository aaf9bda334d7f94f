//! Taint by value: which numbers of a page were printed from the records, found by
//! rendering the page again from perturbed records and comparing what changed.
//!
//! A print expression's output is "printed from data" only when it moves with the data:
//! the gate renders the prose and every section it places once from the real records and
//! then from [`PRINT_DRAWS`] copies of them in which every measured number is moved
//! ([`perturb`]). A number of a print's output that is the same in every rendering does not
//! come from the records, whatever the expression says (`{{ seed0.x * 0 + 0.273 | pct }}`,
//! a `{% for %}` over a literal list): the typed-number check reads it as typed
//! ([`Taint::rewrite`]). A checked claim whose `holds=` never changes under
//! [`CLAIM_DRAWS`] stronger perturbations (signs and order change too) does not test the
//! data. And the prose is rendered once more with every number typed inside its
//! expressions moved (the records as they are): a print whose output then changes shows a
//! number computed from a literal (`{% set k = 109 %}{{ k / n | pct }}`,
//! `num(scale=1.1009)`).
//!
//! Spans are matched across renderings by their order and by the index of the print that
//! wrote them ([`TAG`]); a rendering whose spans do not line up (a loop ran another number
//! of times, a filter failed) says nothing, and is left out.
//!
//! Entry point: [`analyse`].

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde_json::Value;

use crate::measurement::ledger::Row;
use crate::prose::bindings::{observe_claims, Data, TopLevelSets};
use crate::prose::document::{mark_prints, ExpressionKind, MarkedTemplate, Prose};
use crate::prose::markers::{BOUND, HOLDS, HOLDS_NOT, SECTION, TAG};
use crate::prose::shortcodes::Templates;
use crate::tree::chapter::Meta;

/// Renderings from records whose numbers are moved while keeping their sign and order of
/// magnitude (a rate stays a rate), for the printed numbers.
pub const PRINT_DRAWS: u64 = 3;

/// Renderings from records moved further (signs and order change), for the claims.
pub const CLAIM_DRAWS: u64 = 8;

/// How a draw moves the records' numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strength {
    /// Every number times a factor of its own, in [1.6, 2.4], [0.3, 0.6] or [1.1, 3.0] as
    /// the draw goes; whole numbers below 10 (indices, small counts) stay.
    Print,
    /// Every number drawn anew (a rate anywhere in [-1, 1], a count from 0 to twice it,
    /// anything else within twice its size, either sign), and each verdict (a boolean)
    /// flipped with probability one half; in odd draws whole numbers below 10 move too.
    Claim,
}

/// A deterministic number in [0, 1) for `salt` and `path` (splitmix64 of an FNV hash).
fn unit(salt: u64, path: &str) -> f64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325 ^ salt.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    for b in path.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    let mut z = h.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// `value` (a record's view) with every number moved for draw `salt`; `provenance` and the
/// top-level `seed` stay. In an object with whole-number `k` and `n`, a field equal to
/// `k / n` moves with them (a rate and its count stay consistent).
pub fn perturb(value: &Value, salt: u64, strength: Strength) -> Value {
    moved(value, salt, strength, "", true)
}

fn moved(value: &Value, salt: u64, strength: Strength, path: &str, top: bool) -> Value {
    match value {
        Value::Number(n) => {
            let u = unit(salt, path);
            // The print draws scale up, down, and across both, each value by its own
            // factor (so a value's rank among its neighbours can change, an argmax with
            // it), and far enough that at least one draw moves any value the page prints
            // to a digit or two.
            let factor = match strength {
                Strength::Print => match salt % 3 {
                    0 => 1.6 + 0.8 * u,
                    1 => 0.3 + 0.3 * u,
                    _ => 1.1 + 1.9 * u,
                },
                Strength::Claim => -1.0 + 3.0 * u,
            };
            if let Some(i) = n.as_i64().filter(|_| !n.is_f64()) {
                let small = i.abs() < 10;
                if small && (strength == Strength::Print || salt % 2 == 0) {
                    return value.clone();
                }
                if small {
                    return Value::from((u * 10.0) as i64);
                }
                // A claim draw draws a count anew, anywhere from 0 to twice it.
                let f = if strength == Strength::Print { factor } else { 2.0 * u };
                let mut to = (i as f64 * f).round() as i64;
                if to == i {
                    to = i + 1;
                }
                return Value::from(to);
            }
            if let Some(u64v) = n.as_u64().filter(|_| !n.is_f64()) {
                return Value::from(u64v.saturating_add(1 + u64v / 3));
            }
            let x = n.as_f64().unwrap_or(0.0);
            let to = match strength {
                Strength::Print if x == 0.0 => factor * 0.1 + 0.05,
                Strength::Print => x * factor,
                // A claim draw draws a value anew: a rate anywhere in [-1, 1], anything else
                // anywhere within twice its size, either sign. A claim about a large
                // effect then fails in some draws, as one about the data should.
                Strength::Claim if x.abs() <= 1.0 => 2.0 * u - 1.0,
                Strength::Claim => x * (4.0 * u - 2.0),
            };
            serde_json::Number::from_f64(to).map_or(Value::Null, Value::Number)
        }
        // A measured verdict flips in half the claim draws (a claim over verdicts alone is
        // a test of the data too); a print draw keeps it, so control flow stays the same.
        Value::Bool(b) if strength == Strength::Claim => Value::Bool(*b ^ (unit(salt, path) < 0.5)),
        Value::Array(items) => Value::Array(
            items
                .iter()
                .enumerate()
                .map(|(i, v)| moved(v, salt, strength, &format!("{path}[{i}]"), false))
                .collect(),
        ),
        Value::Object(fields) => {
            let mut out = serde_json::Map::new();
            for (key, v) in fields {
                let keep = top && (key == "provenance" || key == "seed");
                let child = if keep {
                    v.clone()
                } else {
                    moved(v, salt, strength, &format!("{path}.{key}"), false)
                };
                out.insert(key.clone(), child);
            }
            // A rate beside its count moves with the count.
            let count = |m: &serde_json::Map<String, Value>| {
                let k = m.get("k").and_then(Value::as_f64)?;
                let n = m.get("n").and_then(Value::as_f64).filter(|n| *n > 0.0)?;
                Some((k, n))
            };
            if let (Some((k, n)), Some((k2, n2))) = (count(fields), count(&out)) {
                for (key, v) in fields {
                    let is_rate =
                        v.as_f64().is_some_and(|r| v.is_f64() && (r - k / n).abs() < 1e-9);
                    if is_rate {
                        let rate = serde_json::Number::from_f64(k2 / n2)
                            .map_or(Value::Null, Value::Number);
                        out.insert(key.clone(), rate);
                    }
                }
            }
            Value::Object(out)
        }
        other => other.clone(),
    }
}

/// One print's output in a marked rendering.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Span {
    /// The index of the print expression that wrote it (the template's or the prose's
    /// own numbering), when it carries one.
    pub print: Option<usize>,
    /// The number tokens of its text, in order (digit runs, with `.` or `,` between
    /// digits).
    pub numbers: Vec<String>,
    /// The claims' `holds=` values it wrote, in order.
    pub holds: Vec<bool>,
    /// Whether it places a section (left as it is).
    pub section: bool,
}

/// The number tokens of `text`: maximal runs of digits (any script), with a `.` or `,`
/// between two digits.
pub fn number_tokens(text: &str) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let chars: Vec<(usize, char)> = text.char_indices().collect();
    let mut i = 0;
    while i < chars.len() {
        if !chars[i].1.is_numeric() {
            i += 1;
            continue;
        }
        let start = chars[i].0;
        let mut j = i + 1;
        while j < chars.len() {
            let c = chars[j].1;
            let joins =
                (c == '.' || c == ',') && chars.get(j + 1).is_some_and(|n| n.1.is_numeric());
            if c.is_numeric() {
                j += 1;
            } else if joins {
                j += 2;
            } else {
                break;
            }
        }
        let end = chars.get(j).map_or(text.len(), |c| c.0);
        out.push(start..end);
        i = j;
    }
    out
}

/// The top-level spans of a marked text (between [`BOUND`] marks; marks inside a span,
/// such as a chart's own, belong to it), each with its text.
fn raw_spans(marked: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut depth = 0usize;
    let mut start = 0;
    for (i, c) in marked.char_indices() {
        if c == BOUND.open {
            if depth == 0 {
                start = i + c.len_utf8();
            }
            depth += 1;
        } else if c == BOUND.close && depth > 0 {
            depth -= 1;
            if depth == 0 {
                out.push((start, i));
            }
        }
    }
    out
}

/// The plain text of a span: without its tag, holds marks and inner marks.
fn span_text(text: &str) -> String {
    plain_and_inner(text).0
}

/// The plain text of a span, and the byte ranges of it that lay inside marks of their own
/// (what the tool itself marked as printed inside a print's output: a chart's scale).
fn plain_and_inner(text: &str) -> (String, Vec<std::ops::Range<usize>>) {
    let text = TAG.remove(text);
    let mut plain = String::with_capacity(text.len());
    let mut inner = Vec::new();
    let mut depth = 0usize;
    let mut start = 0;
    for c in text.chars() {
        if c == BOUND.open {
            if depth == 0 {
                start = plain.len();
            }
            depth += 1;
        } else if c == BOUND.close {
            depth = depth.saturating_sub(1);
            if depth == 0 {
                inner.push(start..plain.len());
            }
        } else if c != HOLDS && c != HOLDS_NOT {
            plain.push(c);
        }
    }
    (plain, inner)
}

/// A bare whole number below 1000, which the page may show as typed anyway (the seed
/// count in "3 of 3" stays what the records' number of seeds is).
fn is_small_whole(token: &str) -> bool {
    token.len() <= 3 && token.bytes().all(|b| b.is_ascii_digit())
}

/// The spans of a marked rendering, in order. A span without a tag (the rest of a print
/// after a claim's sentence) belongs to the print before it.
pub fn spans(marked: &str) -> Vec<Span> {
    let mut out: Vec<Span> = Vec::new();
    let mut last = None;
    for (start, end) in raw_spans(marked) {
        let text = &marked[start..end];
        let print = TAG.spans(text).first().and_then(|t| t.parse::<usize>().ok()).or(last);
        last = print;
        let plain = span_text(text);
        let numbers = number_tokens(&plain).into_iter().map(|r| plain[r].to_string()).collect();
        let holds = text
            .chars()
            .filter_map(|c| (c == HOLDS).then_some(true).or((c == HOLDS_NOT).then_some(false)))
            .collect();
        out.push(Span { print, numbers, holds, section: text.contains(SECTION.open) });
    }
    out
}

/// What the renderings say of one rendering's spans (the real one's), span by span.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Verdicts {
    /// Per span, per number token: whether it was the same in every rendering from
    /// perturbed records that lined up (`None` when none did, or the span's tokens
    /// differ in count).
    pub constant: Vec<Option<Vec<bool>>>,
    /// How many renderings from perturbed records lined up.
    pub lined_up: usize,
    /// Per span, the index of the print that wrote it.
    pub prints: Vec<Option<usize>>,
}

/// Compare the real rendering's spans with each perturbed one's.
pub fn compare(real: &[Span], draws: &[Vec<Span>]) -> Verdicts {
    let lines_up = |d: &Vec<Span>| {
        d.len() == real.len() && d.iter().zip(real).all(|(a, b)| a.print == b.print)
    };
    let valid: Vec<&Vec<Span>> = draws.iter().filter(|d| lines_up(d)).collect();
    let constant = real
        .iter()
        .enumerate()
        .map(|(i, span)| {
            if valid.is_empty() || span.section {
                return None;
            }
            let mut same = vec![true; span.numbers.len()];
            for draw in &valid {
                let other = &draw[i].numbers;
                if other.len() != span.numbers.len() {
                    return None;
                }
                for (j, s) in same.iter_mut().enumerate() {
                    *s &= other[j] == span.numbers[j];
                }
            }
            Some(same)
        })
        .collect();
    Verdicts { constant, lined_up: valid.len(), prints: real.iter().map(|s| s.print).collect() }
}

/// The prints (by index) whose claims wrote the same `holds=` in the real rendering and
/// every perturbed one that lined up, when at least two did.
pub fn constant_claims(real: &[Span], draws: &[Vec<Span>]) -> Vec<usize> {
    let lines_up = |d: &Vec<Span>| {
        d.len() == real.len()
            && d.iter().zip(real).all(|(a, b)| a.print == b.print && a.holds.len() == b.holds.len())
    };
    let valid: Vec<&Vec<Span>> = draws.iter().filter(|d| lines_up(d)).collect();
    if valid.len() < 2 {
        return Vec::new();
    }
    let mut out = Vec::new();
    for (i, span) in real.iter().enumerate() {
        let Some(print) = span.print else { continue };
        if span.holds.is_empty() || out.contains(&print) {
            continue;
        }
        if valid.iter().all(|d| d[i].holds == span.holds) {
            out.push(print);
        }
    }
    out
}

/// The prints (by index) whose numbers changed between two renderings from the same
/// records, the second with the numbers typed in the expressions moved.
pub fn changed_prints(real: &[Span], moved: &[Span]) -> Vec<usize> {
    if moved.len() != real.len() || moved.iter().zip(real).any(|(a, b)| a.print != b.print) {
        return Vec::new();
    }
    let mut out = Vec::new();
    for (a, b) in real.iter().zip(moved) {
        if let Some(print) = a.print {
            if a.numbers != b.numbers && !out.contains(&print) {
                out.push(print);
            }
        }
    }
    out
}

/// `marked` with the numbers [`compare`] found constant taken out of the bound marks, so
/// the typed-number check reads them as typed; every other number stays marked.
pub fn rewrite(marked: &str, verdicts: &Verdicts) -> String {
    rewrite_noting(marked, verdicts).0
}

/// [`rewrite`], and each number it took out of the marks with the index of the print that
/// wrote it, in order.
pub fn rewrite_noting(marked: &str, verdicts: &Verdicts) -> (String, Vec<(String, Option<usize>)>) {
    let mut noted = Vec::new();
    let mut out = String::with_capacity(marked.len());
    let mut at = 0;
    for (i, (start, end)) in raw_spans(marked).into_iter().enumerate() {
        let open = start - BOUND.open.len_utf8();
        let close = end + BOUND.close.len_utf8();
        out.push_str(&marked[at..open]);
        at = close;
        let text = &marked[start..end];
        let flags = verdicts.constant.get(i).and_then(Option::as_ref);
        let (plain, inner) = plain_and_inner(text);
        let tokens = number_tokens(&plain);
        let typed = |range: &std::ops::Range<usize>, constant: bool| {
            let token = &plain[range.clone()];
            // A zero that stays (a peak minus itself) is taken as printed.
            let zero = token.chars().all(|c| matches!(c, '0' | '.' | ','));
            constant
                && !zero
                && !is_small_whole(token)
                && !inner.iter().any(|r| r.contains(&range.start))
        };
        match flags {
            Some(flags)
                if flags.len() == tokens.len()
                    && tokens.iter().zip(flags).any(|(r, c)| typed(r, *c)) =>
            {
                let mut from = 0;
                for (range, constant) in tokens.into_iter().zip(flags) {
                    out.push_str(&plain[from..range.start]);
                    if typed(&range, *constant) {
                        out.push_str(&plain[range.clone()]);
                        noted.push((
                            plain[range.clone()].to_string(),
                            verdicts.prints.get(i).copied().flatten(),
                        ));
                    } else {
                        out.push_str(&BOUND.around(&plain[range.clone()]));
                    }
                    from = range.end;
                }
                out.push_str(&plain[from..]);
            }
            _ => out.push_str(&marked[open..close]),
        }
    }
    out.push_str(&marked[at..]);
    (out, noted)
}

/// The numbers typed inside a template's expressions (prints and `set`s), as byte ranges
/// of `src`, that [`move_literals`] moves: not the values of `digits=`, `width=` and
/// similar arguments, not an index (`rounds[0]`), not a whole number below 10, and not 100
/// or 1000 (a scale).
pub fn literal_ranges(src: &str) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut at = 0;
    while let Some(found) = src[at..].find('{') {
        let open = at + found;
        let close = match src.get(open..open + 2) {
            Some("{{") => "}}",
            Some("{%") => "%}",
            _ => {
                at = open + 1;
                continue;
            }
        };
        let Some(end) = src[open + 2..].find(close).map(|e| open + 2 + e) else { break };
        let inner = &src[open + 2..end];
        let is_set = close == "%}" && {
            let word = inner.trim_matches('-').split_whitespace().next().unwrap_or("");
            word == "set" || word == "set_global"
        };
        if close == "}}" || is_set {
            for r in literals_in(inner) {
                out.push(open + 2 + r.start..open + 2 + r.end);
            }
        }
        at = end + 2;
    }
    out
}

fn literals_in(expr: &str) -> Vec<std::ops::Range<usize>> {
    let bytes = expr.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let mut quote: Option<u8> = None;
    while i < bytes.len() {
        let b = bytes[i];
        if let Some(q) = quote {
            if b == q {
                quote = None;
            }
            i += 1;
            continue;
        }
        if matches!(b, b'"' | b'\'' | b'`') {
            quote = Some(b);
            i += 1;
            continue;
        }
        let word_before = i > 0 && (bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_');
        if !b.is_ascii_digit() || word_before {
            i += 1;
            continue;
        }
        let start = i;
        while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.' || bytes[i] == b'_')
        {
            i += 1;
        }
        if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
            i += 1;
            if i < bytes.len() && (bytes[i] == b'-' || bytes[i] == b'+') {
                i += 1;
            }
            while i < bytes.len() && bytes[i].is_ascii_digit() {
                i += 1;
            }
        }
        let text = &expr[start..i];
        let before = expr[..start].trim_end();
        let argument =
            before.ends_with('=') && !before.ends_with("==") && !before.ends_with("!=") && {
                let name = before[..before.len() - 1].trim_end();
                let name = &name[name
                    .rfind(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .map_or(0, |p| p + 1)..];
                matches!(
                    name,
                    "digits"
                        | "width"
                        | "right"
                        | "start"
                        | "end"
                        | "step"
                        | "length"
                        | "attribute"
                )
            };
        let index = before.ends_with('[') && {
            let ahead = before[..before.len() - 1].trim_end();
            ahead.ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == ']' || c == ')')
        };
        let whole = text.parse::<u64>().ok();
        let exempt = argument || index || whole.is_some_and(|w| w < 10 || w == 100 || w == 1000);
        if !exempt {
            out.push(start..i);
        }
    }
    out
}

/// `src` with the numbers at `ranges` moved (times 1.37, as many decimals as written plus
/// two).
pub fn move_literals(src: &str, ranges: &[std::ops::Range<usize>]) -> String {
    let mut out = String::with_capacity(src.len() + ranges.len() * 4);
    let mut at = 0;
    for r in ranges {
        out.push_str(&src[at..r.start]);
        let text = src[r.clone()].replace('_', "");
        match text.parse::<f64>() {
            Ok(v) => {
                let decimals = text.split('.').nth(1).map_or(0, str::len) + 2;
                out.push_str(&format!("{:.*}", decimals, v * 1.37 + 0.01));
            }
            Err(_) => out.push_str(&src[r.clone()]),
        }
        at = r.end;
    }
    out.push_str(&src[at..]);
    out
}

/// What [`analyse`] reads: the chapter's prose and sections as the gate rendered them, and
/// what it rendered them with.
pub struct Input<'a> {
    /// The prose.
    pub prose: &'a Prose,
    /// The chapter's templates.
    pub templates: &'a Templates,
    /// The tera instance the prose and its sections were rendered with.
    pub tera: &'a tera::Tera,
    /// The chapter's meta.yaml.
    pub meta: &'a Meta,
    /// Each record's view, by seed.
    pub views: &'a Views,
    /// Each experiment's views.
    pub experiments: &'a BTreeMap<String, Views>,
    /// The chapter's ledger rows.
    pub rows: &'a [&'a Row],
    /// The sections the prose places.
    pub sections: Vec<String>,
}

/// What the renderings found.
#[derive(Debug, Clone, Default)]
pub struct Taint {
    /// The prose's spans.
    pub prose: Verdicts,
    /// Each section's spans.
    pub sections: BTreeMap<String, Verdicts>,
    /// Expressions whose output does not depend on the data the way they claim: the
    /// file, the line and what is wrong.
    pub misuses: Vec<(PathBuf, usize, String)>,
    /// The line of each of the prose's prints, by index.
    pub prose_lines: Vec<usize>,
    /// The line of each print of each section's template, by index.
    pub section_lines: BTreeMap<String, Vec<usize>>,
}

fn located(noted: Vec<(String, Option<usize>)>, lines: &[usize]) -> Vec<(String, usize)> {
    noted
        .into_iter()
        .map(|(token, print)| (token, print.and_then(|p| lines.get(p).copied()).unwrap_or(1)))
        .collect()
}

impl Taint {
    /// The prose's marked expansion, its constant numbers unmarked ([`rewrite`]), and
    /// each of those numbers with the line of the print that wrote it.
    pub fn prose_text(&self, marked: &str) -> (String, Vec<(String, usize)>) {
        let (text, noted) = rewrite_noting(marked, &self.prose);
        (text, located(noted, &self.prose_lines))
    }

    /// A section's marked rendering, its constant numbers unmarked, and each of those
    /// numbers with the line of its template's print that wrote it.
    pub fn section_text(&self, name: &str, marked: &str) -> (String, Vec<(String, usize)>) {
        match self.sections.get(name) {
            Some(v) => {
                let (text, noted) = rewrite_noting(marked, v);
                let lines = self.section_lines.get(name).cloned().unwrap_or_default();
                (text, located(noted, &lines))
            }
            None => (marked.to_string(), Vec::new()),
        }
    }
}

/// One rendering of the prose and its sections: their spans (`None` where it failed).
struct Rendering {
    prose: Option<Vec<Span>>,
    sections: BTreeMap<String, Option<Vec<Span>>>,
}

/// The name the prose's marked template has in the analysis's tera instance.
const PROSE_TEMPLATE: &str = "__chapterkit_prose__";

/// `tera` with `prose`'s marked template added under [`PROSE_TEMPLATE`] (parsed once for
/// every rendering), or `None` when it cannot be made.
fn with_prose<'a>(prose: &'a Prose, tera: &mut tera::Tera) -> Option<MarkedTemplate<'a>> {
    let template = prose.marked_template().ok()?;
    tera.add_raw_template(PROSE_TEMPLATE, &template.template).ok()?;
    Some(template)
}

fn render(
    input: &Input,
    prose: Option<&MarkedTemplate>,
    tera: &tera::Tera,
    data: &Data,
) -> Rendering {
    let prose_spans = prose
        .and_then(|p| p.render_named(tera, PROSE_TEMPLATE, &data.context).ok())
        .map(|t| spans(&t));
    let sections = input
        .sections
        .iter()
        .map(|name| (name.clone(), tera.render(name, &data.context).ok().map(|t| spans(&t))))
        .collect();
    Rendering { prose: prose_spans, sections }
}

fn perturbed(input: &Input, salt: u64, strength: Strength) -> Data {
    let views = perturb_all(input.views, salt, strength);
    let experiments = input
        .experiments
        .iter()
        .map(|(name, v)| {
            // Each experiment moves its own way (the same field of two experiments by
            // different factors); a multiple of 3 keeps the draw's kind.
            let own = (unit(salt, name) * 1e6) as u64 * 3 + 9;
            (name.clone(), perturb_all(v, salt.wrapping_add(own), strength))
        })
        .collect();
    // The ledger's minutes are measured too.
    let rows: Vec<Row> = input
        .rows
        .iter()
        .map(|r| {
            let mut row = (*r).clone();
            if let Ok(m) = row.wallclock_min.parse::<f64>() {
                let moved = perturb(
                    &serde_json::json!({ "m": m }),
                    salt.wrapping_add(3 * 0x5eed),
                    strength,
                );
                row.wallclock_min =
                    moved["m"].as_f64().map_or(row.wallclock_min, |v| v.to_string());
            }
            row
        })
        .collect();
    let rows: Vec<&Row> = rows.iter().collect();
    Data::new(input.meta, &views, &experiments, &rows)
}

/// How many evaluations [`lone_claims`] spends at most (a set or a claim, once per
/// context): enough for every claim of a real chapter many times over, and a bound on a
/// hostile page of thousands of sets and claims. Claims past it are tested with the page.
const LONE_CLAIM_BUDGET: usize = 4000;

/// The prose's top-level claims, each evaluated on its own with the `set`s before it,
/// from the real records and from each of `draws`: those whose `holds=` never changed
/// (when at least two draws rendered), as (file, line, how it is shown); and the indices
/// of every print so tested (the first ones, within [`LONE_CLAIM_BUDGET`]).
fn lone_claims(
    prose: &Prose,
    tera: &mut tera::Tera,
    real: &Data,
    draws: &[Data],
) -> (Vec<(PathBuf, usize, String)>, Vec<usize>) {
    // The real data's context first, then each draw's; the sets before a claim hold for it.
    let contexts = std::iter::once(real).chain(draws).map(|d| d.context.clone()).collect();
    let mut sets = TopLevelSets::new(contexts);
    let holds_of = |tera: &mut tera::Tera, sets: &TopLevelSets, i: usize, text: &str| {
        let out = sets.render(tera, i, text).ok()?;
        Some(out.chars().filter(|c| *c == HOLDS || *c == HOLDS_NOT).map(|c| c == HOLDS).collect())
    };
    let mut found = Vec::new();
    let mut tested = Vec::new();
    let mut index = 0usize;
    let mut spent = 0usize;
    for e in prose.expressions() {
        let text = &prose.source[e.span.clone()];
        spent += draws.len() + 1;
        if spent > LONE_CLAIM_BUDGET {
            break;
        }
        sets.read(tera, &e, text);
        if e.kind != ExpressionKind::Print {
            continue;
        }
        let print = index;
        index += 1;
        if sets.depth() > 0 || !e.inner.contains("claim(") {
            continue;
        }
        let Some(real_holds): Option<Vec<bool>> = holds_of(tera, &sets, 0, text) else { continue };
        if real_holds.is_empty() {
            continue;
        }
        tested.push(print);
        let answers: Vec<Vec<bool>> =
            (1..=draws.len()).filter_map(|i| holds_of(tera, &sets, i, text)).collect();
        if answers.len() >= 2 && answers.iter().all(|a| *a == real_holds) {
            found.push((prose.path.clone(), e.line, format!("`{{{{ {} }}}}`", e.inner)));
        }
    }
    (found, tested)
}

/// The 1-based line of each print a template's marked source tags, by index.
fn tagged_lines(marked_source: &str) -> Vec<usize> {
    let mut out = Vec::new();
    let mut line = 1;
    for c in marked_source.chars() {
        if c == '\n' {
            line += 1;
        } else if c == TAG.open {
            out.push(line);
        }
    }
    out
}

/// Render the chapter's page again from perturbed records, and with the numbers typed in
/// its expressions moved, and compare (see the module's documentation).
pub fn analyse(input: &Input) -> Taint {
    let mut tera = input.tera.clone();
    observe_claims(&mut tera);
    let marked = with_prose(input.prose, &mut tera);
    let real_data = Data::new(input.meta, input.views, input.experiments, input.rows);
    let real = render(input, marked.as_ref(), &tera, &real_data);
    let prints: Vec<_> =
        input.prose.expressions().into_iter().filter(|e| e.kind == ExpressionKind::Print).collect();
    let template_lines: BTreeMap<&String, Vec<usize>> = input
        .templates
        .files
        .iter()
        .map(|(name, (_, text))| (name, tagged_lines(&mark_prints(text))))
        .collect();
    let place = |section: Option<&String>, print: usize| -> (PathBuf, usize, String) {
        match section {
            None => {
                let e = prints.get(print);
                let shown = e.map_or(String::new(), |e| format!("`{{{{ {} }}}}`", e.inner));
                (input.prose.path.clone(), e.map_or(1, |e| e.line), shown)
            }
            Some(name) => {
                let path = input
                    .templates
                    .files
                    .get(name)
                    .map_or(input.prose.path.clone(), |f| f.0.clone());
                let line =
                    template_lines.get(name).and_then(|l| l.get(print)).copied().unwrap_or(1);
                (path, line, format!("a print of section `{name}`"))
            }
        }
    };
    let mut taint = Taint {
        prose_lines: prints.iter().map(|e| e.line).collect(),
        section_lines: template_lines.iter().map(|(k, v)| ((*k).clone(), v.clone())).collect(),
        ..Taint::default()
    };

    let prints_draws: Vec<Rendering> = (0..PRINT_DRAWS)
        .map(|d| render(input, marked.as_ref(), &tera, &perturbed(input, d, Strength::Print)))
        .collect();
    if let Some(real_spans) = &real.prose {
        let draws: Vec<Vec<Span>> = prints_draws.iter().filter_map(|r| r.prose.clone()).collect();
        taint.prose = compare(real_spans, &draws);
    }
    for (name, spans) in &real.sections {
        let Some(real_spans) = spans else { continue };
        let draws: Vec<Vec<Span>> =
            prints_draws.iter().filter_map(|r| r.sections.get(name).cloned().flatten()).collect();
        taint.sections.insert(name.clone(), compare(real_spans, &draws));
    }

    // Claims under stronger perturbations: each of the prose's own claims on its own
    // (with the `set`s before it), so that a draw that breaks another part of the page
    // still tests it; the claims inside blocks and sections on the whole rendering.
    let claim_data: Vec<Data> =
        (0..CLAIM_DRAWS).map(|d| perturbed(input, 100 + d, Strength::Claim)).collect();
    let (mut claims, alone) = lone_claims(input.prose, &mut tera, &real_data, &claim_data);
    let claims_at = |c: Vec<usize>| c.into_iter().filter(|p| !alone.contains(p));
    // The whole page again only when a claim stands where it alone cannot be tested.
    let claims_in_blocks =
        input.prose.expressions().iter().filter(|e| e.inner.contains("claim(")).count()
            > alone.len();
    let claims_in_sections = input.templates.files.values().any(|(_, t)| t.contains("claim("));
    let claim_draws: Vec<Rendering> = if claims_in_blocks || claims_in_sections {
        claim_data.iter().map(|data| render(input, marked.as_ref(), &tera, data)).collect()
    } else {
        Vec::new()
    };
    if let Some(real_spans) = &real.prose {
        let draws: Vec<Vec<Span>> = claim_draws.iter().filter_map(|r| r.prose.clone()).collect();
        claims.extend(claims_at(constant_claims(real_spans, &draws)).map(|p| place(None, p)));
    }
    for (name, spans) in &real.sections {
        let Some(real_spans) = spans else { continue };
        let draws: Vec<Vec<Span>> =
            claim_draws.iter().filter_map(|r| r.sections.get(name).cloned().flatten()).collect();
        claims
            .extend(constant_claims(real_spans, &draws).into_iter().map(|p| place(Some(name), p)));
    }
    for (path, line, shown) in claims {
        let message = format!(
            "the claim in {shown} gave the same answer on every one of {CLAIM_DRAWS} renderings from perturbed records, so its `holds=` does not test the data (it holds whatever was measured); write `holds=` as a test of the records that could fail"
        );
        taint.misuses.push((path, line, message));
    }

    // The numbers typed in expressions, moved.
    let mut ranges = Vec::new();
    for e in input.prose.expressions() {
        let source = &input.prose.source[e.span.clone()];
        let is_set = e.kind == ExpressionKind::Tag
            && matches!(e.inner.split_whitespace().next(), Some("set" | "set_global"));
        if e.kind == ExpressionKind::Print || is_set {
            for r in literals_in(source) {
                ranges.push(e.span.start + r.start..e.span.start + r.end);
            }
        }
    }
    let mut moved_tera = tera.clone();
    let mut any_moved = !ranges.is_empty();
    for (name, (_, text)) in &input.templates.files {
        let r = literal_ranges(text);
        if !r.is_empty() {
            any_moved = true;
            let marked = mark_prints(&move_literals(text, &r));
            if moved_tera.add_raw_template(name, &marked).is_err() {
                any_moved = false;
            }
        }
    }
    if any_moved {
        let source = move_literals(&input.prose.source, &ranges);
        let moved_prose = crate::prose::document::parse(&input.prose.path, source.as_bytes()).ok();
        let moved_prose = moved_prose.unwrap_or_else(|| input.prose.clone());
        let moved_marked = with_prose(&moved_prose, &mut moved_tera);
        let moved = render(input, moved_marked.as_ref(), &moved_tera, &real_data);
        let mut found = Vec::new();
        if let (Some(a), Some(b)) = (&real.prose, &moved.prose) {
            found.extend(changed_prints(a, b).into_iter().map(|p| place(None, p)));
        }
        for (name, spans) in &real.sections {
            if let (Some(a), Some(Some(b))) = (spans, moved.sections.get(name)) {
                found.extend(changed_prints(a, b).into_iter().map(|p| place(Some(name), p)));
            }
        }
        for (path, line, shown) in found {
            let message = format!(
                "{shown} prints a number that changes when the numbers typed inside the expressions change, so it shows a number computed from one typed by hand (a `set`, a `scale=` or an operand); have the artifact write the value into its records and print that, or declare a number you mean as written with `{{{{ \"...\" | lit }}}}`"
            );
            taint.misuses.push((path, line, message));
        }
    }
    taint
}

/// The perturbed views of every record: seed → view, and each experiment's.
pub type Views = BTreeMap<u64, Value>;

/// `views` perturbed for draw `salt`.
pub fn perturb_all(views: &Views, salt: u64, strength: Strength) -> Views {
    views
        .iter()
        .map(|(seed, v)| (*seed, perturb(v, salt.wrapping_add(seed.wrapping_mul(93)), strength)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn perturbing_moves_every_measured_number_and_keeps_counts_consistent() {
        let view = json!({"seed": 3, "rounds": [{"k": 9, "n": 200, "rate": 0.045, "frames": 3197}],
                          "best": 4, "provenance": {"cores": 2}});
        let p = perturb(&view, 1, Strength::Print);
        assert_eq!(p["seed"], 3);
        assert_eq!(p["best"], 4, "small whole numbers stay in a print draw");
        assert_eq!(p["provenance"], view["provenance"]);
        let r = &p["rounds"][0];
        assert_ne!(r["frames"], 3197);
        assert_ne!(r["n"], 200);
        let rate = r["rate"].as_f64().unwrap();
        assert!((rate - r["k"].as_f64().unwrap() / r["n"].as_f64().unwrap()).abs() < 1e-12);
        assert_ne!(perturb(&view, 1, Strength::Claim), perturb(&view, 2, Strength::Claim));
    }

    #[test]
    fn spans_carry_their_print_and_numbers() {
        let marked = format!(
            "a {} b {}",
            BOUND.around(&format!("{}27.3% [1,000]", TAG.around("0"))),
            BOUND.around(&format!("{}x{}", TAG.around("1"), HOLDS))
        );
        let s = spans(&marked);
        assert_eq!(s[0].print, Some(0));
        assert_eq!(s[0].numbers, ["27.3", "1,000"]);
        assert_eq!(s[1].holds, [true]);
    }

    #[test]
    fn constant_numbers_leave_the_marks_and_the_rest_stay() {
        let real = format!("x {} y", BOUND.around(&format!("{}27.3% of 12.5", TAG.around("0"))));
        let moved = format!("x {} y", BOUND.around(&format!("{}27.3% of 19.1", TAG.around("0"))));
        let verdicts = compare(&spans(&real), &[spans(&moved)]);
        assert_eq!(verdicts.constant, [Some(vec![true, false])]);
        let out = rewrite(&real, &verdicts);
        assert_eq!(out, format!("x 27.3% of {} y", BOUND.around("12.5")));
        // A draw that does not line up says nothing.
        let other = format!("{}{}", moved, BOUND.around(&TAG.around("1")));
        assert_eq!(compare(&spans(&real), &[spans(&other)]).constant, [None]);
    }

    #[test]
    fn literals_in_expressions_but_not_indices_digits_or_scales() {
        let src = "{{ seed0.rounds[4].rate * 100 | num(digits=1, scale=1.1009) }} {% set k = 109 %}{% if x > 0.5 %}{{ \"0.7\" }}{{ 2.5e-1 }}";
        let moved: Vec<&str> = literal_ranges(src).into_iter().map(|r| &src[r]).collect();
        assert_eq!(moved, ["1.1009", "109", "2.5e-1"]);
        assert_eq!(move_literals("{{ 109 }}", &literal_ranges("{{ 109 }}")), "{{ 149.34 }}");
    }

    #[test]
    fn claims_that_never_change_and_prints_that_move_with_literals() {
        let span = |print, holds: Vec<bool>, n: &str| Span {
            print: Some(print),
            numbers: vec![n.to_string()],
            holds,
            section: false,
        };
        let real = vec![span(0, vec![true], "1"), span(1, vec![true], "2")];
        let draws = vec![
            vec![span(0, vec![true], "1"), span(1, vec![false], "3")],
            vec![span(0, vec![true], "1"), span(1, vec![true], "2")],
        ];
        assert_eq!(constant_claims(&real, &draws), [0]);
        assert_eq!(changed_prints(&real, &draws[0]), [1]);
    }
}
