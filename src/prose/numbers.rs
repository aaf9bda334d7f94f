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

use std::collections::HashMap;

use crate::prose::html::{attribute, decode_entities};
use crate::prose::markers::{BOUND, PRINTED};
use crate::prose::quantity::{fixed, Quantity, QuantityValue};

/// What a typed number looks like.
#[derive(Debug, Clone, PartialEq)]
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
    /// Scientific notation, `2.725e-1`: its value and significant digits.
    Scientific {
        /// The value.
        value: f64,
        /// Significant digits of the mantissa.
        significant: usize,
    },
    /// Any other number that is not a bare small integer (`1,000`, `24k`, `2026`).
    Other,
}

/// A number found in the prose's text.
#[derive(Debug, Clone, PartialEq)]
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

const UNITS: [&str; 15] = [
    "min", "mins", "minute", "minutes", "s", "sec", "secs", "second", "seconds", "h", "hr", "hrs",
    "hour", "hours", "ms",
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
    let (normal, map) = normalize_mapped(text);
    let mut scanner = Scanner::new(&normal);
    let mut out = Vec::new();
    while scanner.skip_to_number() {
        out.extend(scanner.number());
    }
    if !map.is_empty() {
        // Quote each number as typed, where it was typed.
        for t in &mut out {
            let (from, to) = (map[t.offset], map[t.offset + t.text.len()]);
            t.offset = from;
            t.text = text[from..to].to_string();
        }
    }
    out
}

/// The zero of each script's decimal digits (besides ASCII) that [`normalize`] reads as
/// ASCII: Arabic-Indic and its extended form, N'Ko, the Indic scripts, Thai, Lao, Tibetan,
/// Myanmar, Khmer, Mongolian, and the mathematical digits.
const ZEROS: [u32; 27] = [
    0x660, 0x6F0, 0x7C0, 0x966, 0x9E6, 0xA66, 0xAE6, 0xB66, 0xBE6, 0xC66, 0xCE6, 0xD66, 0xDE6,
    0xE50, 0xED0, 0xF20, 0x1040, 0x1090, 0x17E0, 0x1810, 0x1D7CE, 0x1D7D8, 0x1D7E2, 0x1D7EC,
    0x1D7F6, 0xA8D0, 0xA900,
];

/// Characters that show nothing, and may split a number unseen.
fn is_invisible(c: char) -> bool {
    matches!(c, '\u{AD}' | '\u{34F}' | '\u{180E}' | '\u{200B}'..='\u{200F}' | '\u{2060}'..='\u{2064}' | '\u{FEFF}')
}

/// `text` as a reader sees its numbers: full-width forms folded (as NFKC folds them),
/// decimal digits of any script as ASCII digits, invisible characters removed, the
/// fraction and division slashes as `/`, and `\frac{109}{400}` (or `\tfrac`, `\dfrac`)
/// as `109/400`. Linear in the text.
pub fn normalize(text: &str) -> String {
    normalize_mapped(text).0
}

/// [`normalize`], and for every byte of the result (and its end) the byte of `text` it
/// came from, so a number found in the result is quoted as typed.
fn normalize_mapped(text: &str) -> (String, Vec<usize>) {
    let plain = text.is_ascii() && !text.contains("frac{");
    if plain {
        return (text.to_string(), Vec::new());
    }
    let mut out = String::with_capacity(text.len());
    let mut map = Vec::with_capacity(text.len() + 1);
    let emit = |c: char, from: usize, out: &mut String, map: &mut Vec<usize>| {
        let before = out.len();
        out.push(c);
        map.extend(std::iter::repeat_n(from, out.len() - before));
    };
    for (at, c) in text.char_indices() {
        if is_invisible(c) {
            continue;
        }
        let code = c as u32;
        // Only what bears on numbers is folded (the full-width forms, as NFKC folds them):
        // the rest, spaces included, stays as typed. A vulgar fraction (`½×` on a speed
        // control) and a superscript stay.
        let full_width = ('\u{FF01}'..='\u{FF5E}').contains(&c);
        let folded = if full_width {
            char::from_u32(code - 0xFEE0).unwrap_or(c)
        } else if let Some(zero) = ZEROS.iter().find(|z| (**z..*z + 10).contains(&code)) {
            char::from(b'0' + (code - zero) as u8)
        } else if matches!(c, '\u{2044}' | '\u{2215}') {
            '/'
        } else {
            c
        };
        emit(folded, at, &mut out, &mut map);
    }
    map.push(text.len());
    fold_fracs(&out, &map)
}

/// `\frac{K}{N}` with whole `K` and `N` as `K/N` (the first digit standing for the
/// command, the slash for `}{`); anything else as it stands. `map` gives each byte's
/// origin, and the result's.
fn fold_fracs(text: &str, map: &[usize]) -> (String, Vec<usize>) {
    if !text.contains("frac{") {
        return (text.to_string(), map.to_vec());
    }
    let mut out = String::with_capacity(text.len());
    let mut out_map = Vec::with_capacity(map.len());
    let copy = |from: usize, to: usize, out: &mut String, out_map: &mut Vec<usize>| {
        out.push_str(&text[from..to]);
        out_map.extend_from_slice(&map[from..to]);
    };
    let mut at = 0;
    while let Some(found) = text[at..].find("frac{").map(|f| f + at) {
        let open = found + 5;
        let command = ["\\frac{", "\\tfrac{", "\\dfrac{"]
            .iter()
            .find(|p| text[..open].ends_with(*p))
            .map(|p| open - p.len());
        let whole = |s: &str| s.bytes().take_while(u8::is_ascii_digit).count();
        let k = whole(&text[open..]);
        let n_at = open + k + 2;
        let n = if k > 0 && text[open + k..].starts_with("}{") { whole(&text[n_at..]) } else { 0 };
        match command.filter(|_| n > 0 && text[n_at + n..].starts_with('}')) {
            Some(start) => {
                copy(at, start, &mut out, &mut out_map);
                out.push_str(&text[open..open + k]);
                out_map.push(map[start]);
                out_map.extend_from_slice(&map[open + 1..open + k]);
                out.push('/');
                out_map.push(map[open + k]);
                out.push_str(&text[n_at..n_at + n]);
                out_map.extend_from_slice(&map[n_at..n_at + n]);
                at = n_at + n + 1;
            }
            None => {
                copy(at, open, &mut out, &mut out_map);
                at = open;
            }
        }
    }
    copy(at, text.len(), &mut out, &mut out_map);
    out_map.push(map[text.len()]);
    (out, out_map)
}

/// A reader of one text's numbers, left to right. Positions are char indices into
/// `chars`; `i` is the next char to read. [`Scanner::number`] reads a run of digits, then
/// asks one method per form whether the text after it is that form. A form found moves
/// `i` past it; a percent, duration or count not found leaves `i` at the end of the
/// digits, so the next form looks at the same text.
struct Scanner<'a> {
    text: &'a str,
    chars: Vec<(usize, char)>,
    i: usize,
}

/// A run of digits as read: `4`, `1,000`, `21.5`, `.07`, `0.8.5`, with the sign typed
/// before it.
struct Digits {
    /// Where the run starts (a digit, or the dot of `.07`).
    start: usize,
    /// Where it ends.
    end: usize,
    /// The run as typed.
    text: String,
    /// Dots in it, each before a digit.
    dots: usize,
    /// Commas in it, each between digits.
    commas: usize,
    /// Digits after the last `.` or `,` (0 without one).
    decimals: usize,
    /// `+`, or `-` for `-`, `−` and `±`, when typed right before the run.
    sign: Option<char>,
    /// Where the sign is, or `start` without one.
    signed_start: usize,
}

impl Digits {
    /// Digits only: a count, or the `k` of `k/n`.
    fn is_whole(&self) -> bool {
        self.dots == 0 && self.commas == 0
    }
}

impl<'a> Scanner<'a> {
    fn new(text: &'a str) -> Self {
        Scanner { text, chars: text.char_indices().collect(), i: 0 }
    }

    fn at(&self, i: usize) -> Option<char> {
        self.chars.get(i).map(|&(_, c)| c)
    }

    fn is_digit_at(&self, i: usize) -> bool {
        self.at(i).is_some_and(|c| c.is_ascii_digit())
    }

    /// The byte offset of char `i` (the text's length past its end).
    fn byte(&self, i: usize) -> usize {
        self.chars.get(i).map_or(self.text.len(), |&(b, _)| b)
    }

    /// A number found from char `from` to char `to`.
    fn typed(&self, from: usize, to: usize, form: Form) -> Typed {
        let (offset, end) = (self.byte(from), self.byte(to));
        Typed { offset, text: self.text[offset..end].to_string(), form }
    }

    /// The first char at or after `i` that is not `skip`.
    fn after(&self, mut i: usize, skip: impl Fn(char) -> bool) -> usize {
        while self.at(i).is_some_and(&skip) {
            i += 1;
        }
        i
    }

    /// Whether a word ends at `i`: a unit or a magnitude must stand alone (`24k`, not
    /// `24k_2`).
    fn ends_word(&self, i: usize) -> bool {
        self.at(i).is_none_or(|c| !is_word(c))
    }

    /// The letters starting at `i`, cut after 8 (longer than any unit, so a longer word
    /// never equals one, and a long word is not read twice).
    fn letters_at(&self, i: usize) -> String {
        self.chars[i.min(self.chars.len())..]
            .iter()
            .map(|&(_, c)| c)
            .take_while(|c| c.is_alphabetic())
            .take(8)
            .collect()
    }

    /// Moves `i` to the start of the next number; false at the end of the text. A digit
    /// inside an identifier or a path (`x86_64`, `ch4.2`, `a/4.2`, `#4`) starts none:
    /// the whole word is passed over.
    fn skip_to_number(&mut self) -> bool {
        while self.i < self.chars.len() {
            if !self.starts_number(self.i) {
                self.i += 1;
            } else if self.in_identifier(self.i) {
                self.i = self.after(self.i, |c| is_word(c) || c == '.');
            } else {
                return true;
            }
        }
        false
    }

    /// A digit, or the dot of `.07` (not after a word or a dot: `x.5` and `..5` are no
    /// decimals).
    fn starts_number(&self, i: usize) -> bool {
        let leading_dot = self.at(i) == Some('.')
            && self.is_digit_at(i + 1)
            && self.before(i).is_none_or(|p| !is_word(p) && p != '.');
        self.is_digit_at(i) || leading_dot
    }

    fn before(&self, i: usize) -> Option<char> {
        i.checked_sub(1).and_then(|p| self.at(p))
    }

    fn in_identifier(&self, i: usize) -> bool {
        self.before(i).is_some_and(|p| is_word(p) || matches!(p, '/' | '#' | '\\'))
    }

    /// The number that starts at `i`, if the text after its digits makes it one the page
    /// may need to check; `i` moves past what was read either way.
    fn number(&mut self) -> Option<Typed> {
        let digits = self.digits();
        if digits.dots >= 2 {
            return None; // a version, 0.8.5
        }
        if self.names_a_part(digits.signed_start) {
            // "chapter 4.3", "§2.1", "Python 3.11": a name of a part or a version.
            self.i = self.after(self.i, |c| is_word(c) || c == '.');
            return None;
        }
        if let Some(sci) = self.exponent(&digits) {
            return Some(sci);
        }
        let word = self.letters_at(self.i);
        if !word.is_empty() {
            return self.word_after(&digits, &word);
        }
        if digits.is_whole() {
            // `43/200`, `109 / 400`.
            let slash = self.after_spaces(self.i);
            let n_at = self.after_spaces(slash + 1);
            if self.at(slash) == Some('/') && self.is_digit_at(n_at) {
                self.i = n_at - 1;
                return self.fraction(&digits);
            }
        }
        self.percent(&digits)
            .or_else(|| self.spaced_duration(&digits))
            .or_else(|| self.count(&digits))
            .or_else(|| self.decimal(&digits))
            .or_else(|| self.integer(&digits))
    }

    /// Whether the word right before `start` (one space between at most, or `§` right
    /// before) names a part of a course or a program's version, whose number is a name,
    /// not a measurement.
    fn names_a_part(&self, start: usize) -> bool {
        const PARTS: [&str; 16] = [
            "chapter", "chapters", "ch", "section", "sections", "sec", "part", "phase", "lesson",
            "unit", "module", "version", "python", "rust", "edition", "v",
        ];
        let mut j = start;
        if j > 0 && self.at(j - 1) == Some('§') {
            return true;
        }
        if j > 0 && self.at(j - 1).is_some_and(is_space) {
            j -= 1;
        }
        if j > 0 && self.at(j - 1) == Some('§') {
            return true;
        }
        let end = j;
        while j > 0 && self.at(j - 1).is_some_and(char::is_alphabetic) {
            j -= 1;
        }
        if j == end || end - j > 8 {
            return false;
        }
        let word: String =
            self.chars[j..end].iter().map(|&(_, c)| c.to_ascii_lowercase()).collect();
        let word = word.trim_end_matches('.');
        PARTS.contains(&word)
    }

    /// Scientific notation after `digits` (`2.725e-1`, `1.8E15`): the exponent is read and
    /// the number is its value.
    fn exponent(&mut self, digits: &Digits) -> Option<Typed> {
        // A mantissa with a comma (`0,5e3`) is not read as one: the comma could be a
        // decimal or a thousands mark, and the number is read as its parts instead.
        if !matches!(self.at(self.i), Some('e' | 'E')) || digits.text.contains(',') {
            return None;
        }
        let mut j = self.i + 1;
        if matches!(self.at(j), Some('+' | '-' | '\u{2212}')) {
            j += 1;
        }
        if !self.is_digit_at(j) {
            return None;
        }
        let end = self.after(j, |c| c.is_ascii_digit());
        if !self.ends_word(end) {
            return None;
        }
        let typed = self.typed(digits.signed_start, end, Form::Other);
        let text = typed.text.replace('\u{2212}', "-");
        // Read before moving on: a text that is no number leaves the scanner where it was.
        let value: f64 = text.parse().ok()?;
        self.i = end;
        let mantissa = digits.text.replace(',', "");
        let significant = mantissa
            .trim_start_matches(['0', '.'])
            .chars()
            .filter(char::is_ascii_digit)
            .count()
            .max(1);
        Some(Typed { form: Form::Scientific { value, significant }, ..typed })
    }

    /// The run of digits at `i`, with `.` or `,` between digits (`1,000.5`, `.07`), and
    /// the sign before it; `i` moves to its end.
    fn digits(&mut self) -> Digits {
        let start = self.i;
        let (mut dots, mut commas, mut decimals) = (0, 0, 0);
        self.i = self.after(self.i, |c| c.is_ascii_digit());
        while let Some(sep @ ('.' | ',')) = self.at(self.i) {
            if !self.is_digit_at(self.i + 1) {
                break; // the end of a sentence or a list: `4.`, `4, 5`
            }
            if sep == ',' && dots > 0 {
                break; // a list: `[0.231,0.318]`
            }
            if sep == '.' {
                dots += 1;
            } else {
                commas += 1;
            }
            let from = self.i + 1;
            self.i = self.after(from, |c| c.is_ascii_digit());
            decimals = self.i - from;
        }
        let (sign, signed_start) = self.sign_before(start);
        let text = self.text[self.byte(start)..self.byte(self.i)].to_string();
        Digits { start, end: self.i, text, dots, commas, decimals, sign, signed_start }
    }

    /// The sign typed right before `start`, and where it is. After a word or `)` it is an
    /// operator, not a sign (`n-1`, `(a+b)-2`).
    fn sign_before(&self, start: usize) -> (Option<char>, usize) {
        let operand_before =
            start.checked_sub(2).and_then(|p| self.at(p)).is_some_and(|p| is_word(p) || p == ')');
        match self.before(start) {
            Some(s @ ('+' | '-' | '\u{2212}' | '±')) if !operand_before => {
                (Some(if s == '+' { '+' } else { '-' }), start - 1)
            }
            _ => (None, start),
        }
    }

    /// Digits with a `word` (letters) right after them: a unit of time (`3.2min`), a
    /// magnitude (`24k`), or an ordinal or an identifier (`2nd`, `3d`, `4x4`), which is no
    /// number of the text. The whole word is read.
    fn word_after(&mut self, digits: &Digits, word: &str) -> Option<Typed> {
        let end = self.i + word.chars().count();
        let alone = self.ends_word(end);
        self.i = self.after(end, is_word);
        if !alone {
            return None;
        }
        if UNITS.contains(&word) {
            // A duration's sign is not part of it.
            Some(self.typed(digits.start, end, Form::Duration))
        } else if word == "pp" {
            // Percentage points.
            let form = Form::Percent {
                text: digits.text.replace(',', "."),
                digits: digits.decimals,
                sign: digits.sign,
            };
            Some(self.typed(digits.signed_start, end, form))
        } else if word == "x" && !digits.is_whole() {
            // A ratio, `1.1x`.
            let form = Form::Decimal {
                text: digits.text.replace(',', "."),
                digits: digits.decimals,
                sign: digits.sign,
            };
            Some(self.typed(digits.signed_start, end, form))
        } else if matches!(word, "k" | "K" | "M" | "B") {
            Some(self.typed(digits.signed_start, end, Form::Other))
        } else {
            None
        }
    }

    /// `k/n` (`43/200`), at the `/` after `k`. A `k` or `n` too large for a u64 is read
    /// and dropped.
    fn fraction(&mut self, digits: &Digits) -> Option<Typed> {
        let n_start = self.i + 1;
        let end = self.after(n_start, |c| c.is_ascii_digit());
        self.i = end;
        let n_text = &self.text[self.byte(n_start)..self.byte(end)];
        let (k, n) = (digits.text.parse().ok()?, n_text.parse().ok()?);
        Some(self.typed(digits.start, end, Form::Fraction { k, n }))
    }

    /// Up to two spaces after `i`: where a `%` or a unit may stand (`95 %`, `3 min`).
    fn after_spaces(&self, i: usize) -> usize {
        let mut j = i;
        while self.at(j).is_some_and(is_space) && j < i + 2 {
            j += 1;
        }
        j
    }

    /// `21.5%`, `7,0 %`, `3‰`: a percentage, its decimals as typed (a comma read as a
    /// dot).
    fn percent(&mut self, digits: &Digits) -> Option<Typed> {
        let mark = self.after_spaces(self.i);
        if !matches!(self.at(mark), Some('%' | '‰')) {
            return None;
        }
        self.i = mark + 1;
        let form = Form::Percent {
            text: digits.text.replace(',', "."),
            digits: digits.decimals,
            sign: digits.sign,
        };
        Some(self.typed(digits.signed_start, self.i, form))
    }

    /// `3 min`, `45\u{2009}s`: a unit of time after a space (a unit right after the digits
    /// was read as their word).
    fn spaced_duration(&mut self, digits: &Digits) -> Option<Typed> {
        let unit_start = self.after_spaces(self.i);
        let unit = self.letters_at(unit_start);
        let end = unit_start + unit.chars().count();
        if !UNITS.contains(&unit.as_str()) || !self.ends_word(end) {
            return None;
        }
        self.i = end;
        Some(self.typed(digits.start, end, Form::Duration))
    }

    /// `14 of 200`, `14 out of 200`, `14 of the 200`, `14 heads out of 200`: a count, as a
    /// fraction. Only the next 40 bytes are
    /// read, so a scan stays linear however the text goes on; an `N` cut there is read as
    /// far as it goes.
    fn count(&mut self, digits: &Digits) -> Option<Typed> {
        if !digits.is_whole() {
            return None;
        }
        let from = self.byte(self.i);
        let mut to = (from + 40).min(self.text.len());
        while !self.text.is_char_boundary(to) {
            to -= 1;
        }
        let words: Vec<&str> = self.text[from..to].split_whitespace().collect();
        let n_word = match words.as_slice() {
            ["of", "the", ..] => 2,
            ["of", ..] => 1,
            ["out", "of", "the", ..] => 3,
            ["out", "of", ..] => 2,
            [w, "out", "of", ..] if w.chars().all(char::is_alphabetic) => 3,
            _ => return None,
        };
        let n_text: String = words
            .get(n_word)
            .map_or(String::new(), |w| w.chars().take_while(|c| c.is_ascii_digit()).collect());
        let (k, n) = (digits.text.parse().ok()?, n_text.parse().ok()?);
        let end = self.after_words(self.i, n_word) + n_text.len();
        self.i = end;
        Some(self.typed(digits.start, end, Form::Fraction { k, n }))
    }

    /// Where the word after the first `count` words from `i` starts (words are separated
    /// by whitespace).
    fn after_words(&self, i: usize, count: usize) -> usize {
        let mut j = i;
        for _ in 0..count {
            j = self.after(j, char::is_whitespace);
            j = self.after(j, |c| !c.is_whitespace());
        }
        self.after(j, char::is_whitespace)
    }

    /// `0.215`, `+0.064`, `.07`, `7,0`: a dot, or a comma that does not group thousands
    /// (`1,000` is an integer), makes a decimal.
    fn decimal(&self, digits: &Digits) -> Option<Typed> {
        if digits.dots == 0 && (digits.commas == 0 || digits.decimals == 3) {
            return None;
        }
        let form = Form::Decimal {
            text: digits.text.replace(',', "."),
            digits: digits.decimals,
            sign: digits.sign,
        };
        Some(self.typed(digits.signed_start, digits.end, form))
    }

    /// An integer: bare and small, it is a count or a name (none); signed, grouped
    /// (`1,000`) or 1000 and more (`2026`), it is a number.
    fn integer(&self, digits: &Digits) -> Option<Typed> {
        let value: Option<u64> = digits.text.replace(',', "").parse().ok();
        let bare = digits.sign.is_none() && digits.commas == 0;
        let bare_and_small = bare && value.is_some_and(|v| v < 1000);
        // A year (`2011`, the 2026 of a date) names a time, not a measurement.
        let year =
            bare && digits.text.len() == 4 && value.is_some_and(|v| (1900..=2100).contains(&v));
        if bare_and_small || year {
            return None;
        }
        Some(self.typed(digits.signed_start, digits.end, Form::Other))
    }
}

/// A chapter's measured quantities, indexed by the text each prints at a precision as
/// the typed numbers ask for them: finding what a typed number equals is a lookup, not a
/// pass over every quantity (a page of many numbers over records of many values stays
/// linear).
pub struct Quantities<'a> {
    all: &'a [Quantity],
    /// (form, digits) → printed text → the quantities' indices, in order.
    index: std::cell::RefCell<HashMap<(u8, usize), Printed>>,
}

/// Printed text → the indices of the quantities that print it.
type Printed = HashMap<String, Vec<usize>>;

impl<'a> Quantities<'a> {
    /// The index over `all` (built as it is asked).
    pub fn new(all: &'a [Quantity]) -> Self {
        Quantities { all, index: Default::default() }
    }

    /// The indices of the quantities that print as `form` does.
    fn candidates(&self, form: &Form) -> Vec<usize> {
        let (key, text) = match form {
            Form::Percent { text, digits, .. } => ((0, *digits), text.clone()),
            Form::Decimal { text, digits, .. } => ((1, *digits), text.clone()),
            Form::Scientific { value, significant } => {
                ((2, *significant), format!("{:.*e}", significant - 1, value))
            }
            Form::Fraction { k, n } => ((3, 0), format!("{k}/{n}")),
            Form::Duration | Form::Other => return Vec::new(),
        };
        let mut index = self.index.borrow_mut();
        let texts = index.entry(key).or_insert_with(|| {
            let mut texts: HashMap<String, Vec<usize>> = HashMap::new();
            for (i, q) in self.all.iter().enumerate() {
                let shown = match (key.0, &q.value) {
                    (0, QuantityValue::Fraction(v)) => fixed((v * 100.0).abs(), key.1),
                    (1, QuantityValue::Fraction(v) | QuantityValue::Number(v)) => {
                        fixed(v.abs(), key.1)
                    }
                    (2, QuantityValue::Fraction(v) | QuantityValue::Number(v)) => {
                        format!("{:.*e}", key.1.max(1) - 1, v)
                    }
                    (3, QuantityValue::Count { k, n, .. }) => format!("{k}/{n}"),
                    _ => continue,
                };
                texts.entry(shown).or_default().push(i);
            }
            texts
        });
        texts.get(&text).cloned().unwrap_or_default()
    }
}

/// The bindings that print `typed`'s text from `quantities`.
fn bindings_for(form: &Form, quantities: &Quantities) -> Vec<String> {
    let mut out: Vec<(bool, String)> = Vec::new();
    let sign_ok = |sign: Option<char>, v: f64| match sign {
        Some('+') => v >= 0.0,
        Some(_) => v < 0.0,
        None => true,
    };
    for q in quantities.candidates(form).into_iter().map(|i| &quantities.all[i]) {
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
            (
                Form::Scientific { value, significant },
                QuantityValue::Fraction(v) | QuantityValue::Number(v),
            ) if format!("{:.*e}", significant - 1, v)
                == format!("{:.*e}", significant - 1, value) =>
            {
                format!("{{{{ {} | sci(digits={}) }}}}", q.path, significant)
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
/// is declared in `literals` (as typed, sign and unit included) and no record gives it.
pub fn judge(t: &Typed, quantities: &[Quantity], literals: &[String]) -> Option<Found> {
    judge_in(t, &Quantities::new(quantities), literals)
}

/// [`judge`], against an index of the quantities made once for many numbers.
pub fn judge_in(t: &Typed, quantities: &Quantities, literals: &[String]) -> Option<Found> {
    let declared = is_declared(t, literals);
    if t.form == Form::Duration {
        return (!declared).then(|| Found::Duration { typed: t.text.clone() });
    }
    // A declared number that a record gives at the precision shown is a measured value
    // typed by hand all the same: declaring it would keep it on the page after the records
    // move.
    let all = bindings_for(&t.form, quantities);
    if all.is_empty() {
        return (!declared).then(|| Found::Unbound { typed: t.text.clone() });
    }
    let more = all.len().saturating_sub(3);
    Some(Found::Measured {
        typed: t.text.clone(),
        bindings: all.into_iter().take(3).collect(),
        more,
    })
}

/// Whether `t` is declared in `literals` (as typed, sign and unit included).
pub fn is_declared(t: &Typed, literals: &[String]) -> bool {
    literals.iter().any(|l| l.trim() == t.text.trim())
}

/// The literals a template text declares with `{{ "..." | lit }}`, in order.
pub fn lit_prints(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut at = 0;
    while let Some(open) = text[at..].find("{{").map(|o| o + at) {
        let Some(close) = text[open..].find("}}").map(|c| c + open) else { break };
        let inner = text[open + 2..close].trim_matches('-').trim();
        let parts: Vec<&str> = inner.split('|').map(str::trim).collect();
        if parts.len() == 2 && parts[1] == "lit" {
            out.push(parts[0].trim_matches(['"', '\'', '`']).to_string());
        }
        at = close + 2;
    }
    out
}

/// A text of the prose that reaches the page, with the 1-based line of the expanded
/// markdown where it starts.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ProseText {
    pub text: String,
    pub line: usize,
    /// Whether it is a line of a code block typed into the prose (not a code panel).
    pub in_code_block: bool,
}

/// The texts of expanded markdown that reach the page, in order, each with the 1-based
/// line where it starts: every paragraph, heading, list item and table cell (inline HTML,
/// emphasis and escapes resolved, so `7.*0*%` and `7.0\%` read as typed), every HTML
/// block's text and its `title`/`alt`/`aria-label` attributes, link titles, and each
/// formula (`$...$`, `$$...$$`: a number in a formula is typed like any other), and every
/// line of a code block typed into the prose (sample output typed by hand is the commonest
/// place for a stale number): only a code panel's directive and a block whose info string
/// says `example` (` ```text example `) are not text. Inline code is not text here.
pub fn markdown_texts(markdown: &str) -> Vec<ProseText> {
    use pulldown_cmark::{CodeBlockKind, Event, Parser, Tag, TagEnd};
    let mut out: Vec<ProseText> = Vec::new();
    let mut lines = crate::located::Locator::new(markdown);
    let mut current = String::new();
    let mut start_line = 1;
    let mut in_code = false;
    let mut typed_block = false;
    let text = |text: String, line: usize| ProseText { text, line, in_code_block: false };
    let flush = |current: &mut String, line: usize, out: &mut Vec<ProseText>| {
        if !current.trim().is_empty() {
            out.push(text(std::mem::take(current), line));
        }
        current.clear();
    };
    for (event, range) in
        Parser::new_ext(markdown, crate::prose::document::options()).into_offset_iter()
    {
        match event {
            Event::Start(Tag::CodeBlock(kind)) => {
                flush(&mut current, start_line, &mut out);
                let example = match &kind {
                    CodeBlockKind::Fenced(info) => info
                        .split(|c: char| c.is_whitespace() || matches!(c, ',' | '{' | '}' | '.'))
                        .any(|word| word.eq_ignore_ascii_case("example")),
                    CodeBlockKind::Indented => false,
                };
                in_code = true;
                typed_block = !example;
            }
            Event::End(TagEnd::CodeBlock) => (in_code, typed_block) = (false, false),
            Event::Text(t) if typed_block => {
                let normalized = t.to_ascii_lowercase().replace('_', "-");
                if normalized.contains("include-by-region") {
                    continue;
                }
                let first = lines.locate(range.start).0;
                for (i, text) in t.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
                    let text = text.to_string();
                    out.push(ProseText { text, line: first + i, in_code_block: true });
                }
            }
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
                out.push(text(title.to_string(), lines.locate(range.start).0));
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
                out.push(text(m.to_string(), lines.locate(range.start).0));
            }
            Event::InlineHtml(h) => current.push_str(&html_texts(&h).join(" ")),
            Event::Html(h) => {
                let line = lines.locate(range.start).0;
                for shown in html_texts(&h) {
                    out.push(text(shown, line));
                }
            }
            _ => {}
        }
    }
    flush(&mut current, start_line, &mut out);
    out
}

/// The texts of an HTML fragment that reach the reader, in order: its text (entities
/// decoded; inline elements such as `<em>` do not split a number), its `title`, `alt` and
/// `aria-label` attributes, the attributes a control shows (an `<input>`'s `value` and
/// `placeholder`, an `<option>`'s `label`), a `<pre>` block's text (a printout typed by hand
/// is text; `<pre class="example">` declares an illustration), and the strings a `<style>`
/// block's `content:` properties draw. Scripts, the rest of a style, and inline `<code>`
/// outside a `<pre>` are not text.
pub fn html_texts(html: &str) -> Vec<String> {
    use crate::prose::html::tag_name;
    const INLINE: [&str; 15] = [
        "em", "strong", "b", "i", "span", "a", "sub", "sup", "small", "mark", "abbr", "s", "u",
        "tspan", "code",
    ];
    let mut out = Vec::new();
    let mut current = String::new();
    // The element whose content is skipped (inline code, an example's `<pre>`), and how
    // many `<pre>` blocks are open around the text.
    let mut skip: Option<String> = None;
    let mut pre = 0usize;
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
        let name = tag_name(tag);
        if let Some(open) = &skip {
            if closing && *open == name {
                skip = None;
            }
            continue;
        }
        if !closing && (name == "script" || name == "style") && !tag.ends_with("/>") {
            // Their content is not markup: it runs to the closing tag.
            let close = rest.to_ascii_lowercase().find(&format!("</{name}")).unwrap_or(rest.len());
            if name == "style" {
                out.extend(css_content_strings(&rest[..close]));
            }
            rest = &rest[close..];
            continue;
        }
        let class = attribute(tag, "class").unwrap_or_default();
        let example = class.split_whitespace().any(|c| c == "example");
        if !closing && name == "pre" && !tag.ends_with("/>") {
            if example {
                skip = Some(name);
                continue;
            }
            pre += 1;
        }
        if closing && name == "pre" {
            pre = pre.saturating_sub(1);
        }
        if !closing && name == "code" && pre == 0 && !tag.ends_with("/>") {
            skip = Some(name);
            continue;
        }
        if !INLINE.contains(&name.as_str()) {
            if !current.trim().is_empty() {
                out.push(std::mem::take(&mut current));
            }
            current.clear();
        }
        if closing {
            continue;
        }
        let shown: &[&str] = match name.as_str() {
            "input" if attribute(tag, "type").is_some_and(|t| t.eq_ignore_ascii_case("hidden")) => {
                &[]
            }
            "input" => &["value", "placeholder"],
            "textarea" => &["placeholder"],
            "option" | "optgroup" => &["label"],
            _ => &[],
        };
        for attr in ["title", "alt", "aria-label"].iter().chain(shown) {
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

/// The strings a style sheet's `content:` declarations draw on the page, in order.
fn css_content_strings(css: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(found) = css[from..].find("content") {
        let at = from + found;
        from = at + "content".len();
        let word_start = !css[..at].ends_with(|c: char| c.is_ascii_alphanumeric() || c == '-');
        let after = css[from..].trim_start();
        if !word_start || !after.starts_with(':') {
            continue;
        }
        let value = &after[1..];
        let value = &value[..value.find([';', '}']).unwrap_or(value.len())];
        let mut rest = value;
        while let Some(q) = rest.find(['"', '\'']) {
            let quote = rest.as_bytes()[q] as char;
            let body = &rest[q + 1..];
            let close = body.find(quote).unwrap_or(body.len());
            out.push(body[..close].to_string());
            rest = body.get(close + 1..).unwrap_or("");
        }
    }
    out
}

#[cfg(test)]
mod tests {
    /// The numbers of `text`, as a reader sees them ([`normalize`]).
    fn texts(text: &str) -> Vec<String> {
        scan(text).into_iter().map(|t| normalize(&t.text)).collect()
    }

    #[test]
    fn numbers_of_every_shape_a_page_can_show() {
        assert_eq!(texts("p = 2.725e-1 and 1.8E-15"), ["2.725e-1", "1.8E-15"]);
        assert_eq!(texts("a gain of 2.75pp, 1.1x faster, 187ms"), ["2.75pp", "1.1x", "187ms"]);
        assert_eq!(texts("[0.231,0.318]"), ["0.231", "0.318"]);
        assert_eq!(texts("109 / 400 and 109\u{2044}400"), ["109 / 400", "109/400"]);
        assert_eq!(
            texts("109 heads out of 400, 109 of the 400"),
            ["109 heads out of 400", "109 of the 400"]
        );
        assert_eq!(
            texts("\u{FF12}\u{FF17}.\u{FF13}% and \u{0662}\u{0667}.\u{0663}%"),
            ["27.3%", "27.3%"]
        );
        assert_eq!(texts("27.\u{200B}3%"), ["27.3%"]);
        assert_eq!(texts("$\\frac{109}{400}$"), ["109/400"]);
        assert!(matches!(scan("2.725e-1")[0].form, Form::Scientific { significant: 4, .. }));
        // Quoted as typed, where typed.
        let t = &scan("so $\\frac{109}{400}$ and \u{FF12}\u{FF17}.\u{FF13}%")[..];
        assert_eq!(t[0].text, "\\frac{109}{400}");
        assert_eq!(t[1].text, "\u{FF12}\u{FF17}.\u{FF13}%");
    }

    #[test]
    fn names_of_parts_years_and_versions_are_not_numbers() {
        let none = [
            "see chapter 0.1",
            "Chapter 4.3 builds on it",
            "in section 2.3",
            "\u{a7}2.1",
            "ch1.4",
            "Ross et al. (2011)",
            "on 2026-12-18",
            "Python 3.11",
            "version 1.2",
        ];
        for text in none {
            assert!(scan(text).is_empty(), "{text}: {:?}", scan(text));
        }
        assert_eq!(texts("a rate of 4.3"), ["4.3"]);
    }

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
            forms("7,0% and .07, 14 of 200, 9 out of 40, 3\u{2009}min, 1,000 runs, 24k frames in 3026"),
            vec!["7,0%", ".07", "14 of 200", "9 out of 40", "3\u{2009}min", "1,000", "24k", "3026"]
        );
        assert_eq!(forms("the 95% Wilson interval and a 95 % CI"), vec!["95%", "95 %"]);
        assert!(forms("Chapter 4.2 is here.").is_empty(), "a chapter's number names it");
    }

    #[test]
    fn reads_each_form_with_its_sign_and_decimals() {
        let found: Vec<(String, Form)> =
            scan("\u{2212}0.50 and n-1000, +24k, 3\u{2030}, -3 min, 7 out of 9")
                .into_iter()
                .map(|t| (t.text, t.form))
                .collect();
        let decimal = Form::Decimal { text: "0.50".into(), digits: 2, sign: Some('-') };
        let permille = Form::Percent { text: "3".into(), digits: 0, sign: None };
        assert_eq!(
            found,
            vec![
                ("\u{2212}0.50".into(), decimal),
                ("1000".into(), Form::Other), // `n-1000`: an operator, not a sign
                ("+24k".into(), Form::Other),
                ("3\u{2030}".into(), permille),
                ("3 min".into(), Form::Duration), // a duration's sign is not part of it
                ("7 out of 9".into(), Form::Fraction { k: 7, n: 9 }),
            ]
        );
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
        let md = "A *7.*0*%* rate, `0.5` in code, 7.5\\% escaped.\n\n<p title=\"at 0.25\">3.5 &#37; <code>9.9</code></p>\n\n```\n1.5\n```\n\n```text example\n2.5\n```\n\n```\n[include-by-region: a.rs#x0.5]\n```\n\n[x](http://a \"t 0.75\")\n";
        let texts = markdown_texts(md);
        let all: Vec<String> = texts.iter().flat_map(|t| forms(&t.text)).collect();
        assert_eq!(all, vec!["7.0%", "7.5%", "0.25", "3.5 %", "1.5", "0.75"], "{texts:?}");
        let block = texts.iter().find(|t| t.text == "1.5").unwrap();
        assert!(block.in_code_block);
        assert_eq!(block.line, 6);
        let html =
            "<svg><text>12.5%</text><text>1<tspan>.5</tspan></text></svg><script>0.5</script>";
        let all: Vec<String> = html_texts(html).iter().flat_map(|t| forms(t)).collect();
        assert_eq!(all, vec!["12.5%", "1.5"]);
        let html = "<pre>0.25 <code>0.35</code></pre><pre class=\"a example\">0.45</pre>\
            <style>p::before { content: 'at 0.55' } .c { color: red }</style>\
            <input value=\"0.65\"><input type=hidden value=\"0.75\"><option label=\"0.85\">";
        let all: Vec<String> = html_texts(html).iter().flat_map(|t| forms(t)).collect();
        assert_eq!(all, vec!["0.25", "0.35", "0.55", "0.65", "0.85"]);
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
        let index = Quantities::new(&quantities);
        let b = |form: Form| bindings_for(&form, &index);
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
