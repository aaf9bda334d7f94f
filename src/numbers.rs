//! Numbers typed by hand in the prose.
//!
//! The prose's own text (outside fenced and indented code, inline code, template
//! expressions and link destinations; the text of checked claims included) is scanned
//! for:
//!
//! - percentages `21.5%` (and `+6.4%`), compared with every measured rate, interval
//!   bound and difference ×100 at the precision shown;
//! - decimals `0.215` (and `+0.064`), compared with the same values, and other measured
//!   decimals, at the precision shown;
//! - fractions `43/200`, compared with every measured count (`k`/`n` fields);
//! - durations `3 min`, `45 s`, `1.5 hours`: a wall-clock figure must come from the
//!   ledger, so every typed duration is reported.
//!
//! Bare integers are never checked (chapter numbers, years, counts), nor are numbers with
//! two dots (versions). A percentage followed within three words by `interval`, `CI` or
//! `confidence` is a confidence level (`95% Wilson interval`), not a measurement.
//!
//! Entry point: [`check`].

use crate::bindings::{fixed, Quantity, QuantityValue};
use crate::prose::{self, ExpressionKind, Prose};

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
}

const UNITS: [&str; 14] = [
    "min", "mins", "minute", "minutes", "s", "sec", "secs", "second", "seconds", "h", "hr", "hrs",
    "hour", "hours",
];

const CONFIDENCE: [&str; 5] = ["interval", "intervals", "ci", "cis", "confidence"];

fn is_word(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Every number of interest in `text` (offsets relative to `text`).
pub fn scan(text: &str) -> Vec<Typed> {
    let chars: Vec<(usize, char)> = text.char_indices().collect();
    let at = |i: usize| chars.get(i).map(|&(_, c)| c);
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i].1;
        let prev = i.checked_sub(1).and_then(at);
        if !c.is_ascii_digit()
            || prev.is_some_and(|p| is_word(p) || matches!(p, '.' | '/' | ',' | '#'))
        {
            i += 1;
            continue;
        }
        let start = i;
        while at(i).is_some_and(|c| c.is_ascii_digit()) {
            i += 1;
        }
        let mut frac = 0usize;
        if at(i) == Some('.') && at(i + 1).is_some_and(|c| c.is_ascii_digit()) {
            i += 1;
            while at(i).is_some_and(|c| c.is_ascii_digit()) {
                i += 1;
                frac += 1;
            }
        }
        let end_digits = i;
        // Versions (1.2.3), identifiers (3d), paths (4.2/x) and thousands (1,000) are not
        // measurements.
        let next = at(i);
        if next.is_some_and(|c| is_word(c) && !c.is_ascii_digit())
            && !UNITS.iter().any(|u| word_at(&chars, i) == *u)
        {
            i += 1;
            continue;
        }
        if next == Some('.') && at(i + 1).is_some_and(|c| c.is_ascii_digit()) {
            while at(i).is_some_and(|c| c.is_ascii_digit() || c == '.') {
                i += 1;
            }
            continue;
        }
        if next == Some(',') && at(i + 1).is_some_and(|c| c.is_ascii_digit()) {
            i += 1;
            continue;
        }
        let byte = |k: usize| chars.get(k).map_or(text.len(), |&(b, _)| b);
        let digits_text = &text[byte(start)..byte(end_digits)];
        let (sign, sign_start) = match prev {
            Some(s @ ('+' | '-' | '\u{2212}'))
                if start < 2 || at(start - 2).is_none_or(|p| !is_word(p) && p != ')') =>
            {
                (Some(if s == '+' { '+' } else { '-' }), start - 1)
            }
            _ => (None, start),
        };
        // k/n
        if next == Some('/') && at(i + 1).is_some_and(|c| c.is_ascii_digit()) && frac == 0 {
            let mut j = i + 1;
            while at(j).is_some_and(|c| c.is_ascii_digit()) {
                j += 1;
            }
            let tail_ok = at(j).is_none_or(|c| !is_word(c) && c != '/' && c != '.')
                || (at(j) == Some('.') && !at(j + 1).is_some_and(|c| c.is_ascii_digit()));
            let (k, n) = (digits_text.parse().ok(), text[byte(i + 1)..byte(j)].parse().ok());
            if let (true, Some(k), Some(n)) = (tail_ok, k, n) {
                out.push(Typed {
                    offset: byte(start),
                    text: text[byte(start)..byte(j)].to_string(),
                    form: Form::Fraction { k, n },
                });
            }
            i = j;
            continue;
        }
        // Optional space, then `%` or a unit of time.
        let mut j = i;
        if at(j) == Some(' ') || at(j) == Some('\u{a0}') {
            j += 1;
        }
        if at(j) == Some('%') {
            // The next three words, within a short window (a word longer than the window
            // is none of the confidence words, and the window keeps the scan linear).
            let (from, mut to) = (byte(j + 1), (byte(j + 1) + 64).min(text.len()));
            while !text.is_char_boundary(to) {
                to -= 1;
            }
            let after = text[from..to].split_whitespace().take(3).any(|w| {
                let w: String = w.chars().filter(|c| c.is_alphanumeric()).collect();
                CONFIDENCE.contains(&w.to_lowercase().as_str())
            });
            if !after {
                out.push(Typed {
                    offset: byte(sign_start),
                    text: text[byte(sign_start)..byte(j + 1)].to_string(),
                    form: Form::Percent { text: digits_text.to_string(), digits: frac, sign },
                });
            }
            i = j + 1;
            continue;
        }
        let word = word_at(&chars, j);
        if UNITS.contains(&word.as_str()) {
            let end = j + word.chars().count();
            out.push(Typed {
                offset: byte(start),
                text: text[byte(start)..byte(end)].to_string(),
                form: Form::Duration,
            });
            i = end;
            continue;
        }
        if frac > 0 {
            out.push(Typed {
                offset: byte(sign_start),
                text: text[byte(sign_start)..byte(end_digits)].to_string(),
                form: Form::Decimal { text: digits_text.to_string(), digits: frac, sign },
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

/// Every hand-typed measured number and wall-clock figure in `prose`, with its 1-based
/// line and column.
pub fn check(prose: &Prose, quantities: &[Quantity]) -> Vec<(usize, usize, Found)> {
    // In source order and disjoint, so the one that may hold an offset is found by search.
    let expressions = prose.expressions();
    let in_expression = |offset: usize| {
        let i = expressions.partition_point(|e| e.span.end <= offset);
        expressions.get(i).is_some_and(|e| e.span.contains(&offset))
    };
    let mut typed: Vec<Typed> = Vec::new();
    for range in &prose.text {
        let text = &prose.source[range.clone()];
        typed.extend(
            scan(text)
                .into_iter()
                .map(|t| Typed { offset: t.offset + range.start, ..t })
                .filter(|t| !in_expression(t.offset)),
        );
    }
    // The text of checked claims reaches the page too.
    for e in expressions.iter().filter(|e| e.kind == ExpressionKind::Print) {
        if let Some((start, end)) = claim_text(&prose.source, e.span.clone()) {
            let text = &prose.source[start..end];
            typed.extend(scan(text).into_iter().map(|t| Typed { offset: t.offset + start, ..t }));
        }
    }
    typed.sort_by_key(|t| t.offset);
    typed.dedup_by_key(|t| t.offset);
    let mut out = Vec::new();
    let mut lines = prose::Locator::new(&prose.source);
    for t in typed {
        let found = match &t.form {
            Form::Duration => Found::Duration { typed: t.text.clone() },
            form => {
                let all = bindings_for(form, quantities);
                if all.is_empty() {
                    continue;
                }
                let more = all.len().saturating_sub(3);
                Found::Measured {
                    typed: t.text.clone(),
                    bindings: all.into_iter().take(3).collect(),
                    more,
                }
            }
        };
        let (line, column) = lines.locate(t.offset);
        out.push((line, column, found));
    }
    out
}

/// The byte range of the string given as `text=` to a `claim(...)` in `span`.
fn claim_text(source: &str, span: std::ops::Range<usize>) -> Option<(usize, usize)> {
    let expr = &source[span.clone()];
    let call = expr.find("claim(")?;
    let arg = expr[call..].find("text")? + call;
    let rest = &expr[arg + 4..];
    let eq = rest.find('=')?;
    if !rest[..eq].trim().is_empty() {
        return None;
    }
    let after = &rest[eq + 1..];
    let quote_at = after.find(|c: char| !c.is_whitespace())?;
    let quote = after[quote_at..].chars().next()?;
    if !matches!(quote, '"' | '\'' | '`') {
        return None;
    }
    let body_start = span.start + arg + 4 + eq + 1 + quote_at + 1;
    let body_len = source[body_start..span.end].find(quote)?;
    Some((body_start, body_start + body_len))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn forms(text: &str) -> Vec<String> {
        scan(text).into_iter().map(|t| t.text).collect()
    }

    #[test]
    fn finds_percentages_decimals_fractions_and_durations() {
        assert_eq!(
            forms("The base reaches 21.5% (43/200), step 2 +0.064 over it in 3.2 min; 45 s more."),
            vec!["21.5%", "43/200", "+0.064", "3.2 min", "45 s"]
        );
    }

    #[test]
    fn ignores_integers_versions_ids_and_confidence_levels() {
        assert!(forms("Chapter 4 in 2026 uses 200 starts.").is_empty());
        assert!(forms("rand 0.8.5 and v1.2.3 on ch4.2 x86_64 3d").is_empty());
        assert!(forms("the 95% Wilson interval and a 95 % CI").is_empty());
        assert_eq!(forms("Chapter 4.2 is here."), vec!["4.2"]);
        assert_eq!(forms("a 1,000 runs; 3 seeds"), Vec::<String>::new());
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

    #[test]
    fn claim_text_is_found() {
        let src = "x {{ claim(text=\"BC gets 21.5%\", holds=true) }}";
        let (s, e) = claim_text(src, 2..src.len()).unwrap();
        assert_eq!(&src[s..e], "BC gets 21.5%");
    }
}
