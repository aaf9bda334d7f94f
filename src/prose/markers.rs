//! The marks the tool writes into the prose between its passes and reads back out: each a
//! pair of characters of Unicode's private use area around a span the next pass must
//! know. The prose's expansion refuses a source that holds a protected or a bound mark,
//! so those are always the tool's.

/// The two characters around a marked span.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Marks {
    /// Before the span.
    pub open: char,
    /// After it.
    pub close: char,
}

/// Code the tera pass must not touch (inline code and code blocks), while it runs.
pub const PROTECTED: Marks = Marks { open: '\u{E000}', close: '\u{E001}' };

/// A section's place in the expanded prose, around the section's name.
pub const SECTION: Marks = Marks { open: '\u{E002}', close: '\u{E003}' };

/// The output of a print expression (`{{ ... }}`) in the marked expansion: what lies
/// between them was printed from data, not typed.
pub const BOUND: Marks = Marks { open: '\u{E005}', close: '\u{E006}' };

/// Inside a print's bound marks, first: the print's index among its template's print
/// expressions, between the two (which expression printed a span, for the gate's second
/// rendering).
pub const TAG: Marks = Marks { open: '\u{E008}', close: '\u{E009}' };

/// What a checked claim's `holds=` was, written after its sentence when the gate renders a
/// page from perturbed records ([`HOLDS`] true, [`HOLDS_NOT`] false).
pub const HOLDS: char = '\u{E00A}';

/// See [`HOLDS`].
pub const HOLDS_NOT: char = '\u{E00B}';

/// A stand-in for a printed value in a text the typed-number check reads: not a digit,
/// not a word.
pub const PRINTED: char = '\u{E007}';

impl Marks {
    /// `text` between the two marks.
    pub fn around(self, text: &str) -> String {
        format!("{}{text}{}", self.open, self.close)
    }

    /// Every span between the marks in `text`, in order (an open mark with no close
    /// ends the list).
    pub fn spans(self, text: &str) -> Vec<&str> {
        let mut out = Vec::new();
        let mut rest = text;
        while let Some(open) = rest.find(self.open) {
            let after = &rest[open + self.open.len_utf8()..];
            let Some(close) = after.find(self.close) else { break };
            out.push(&after[..close]);
            rest = &after[close + self.close.len_utf8()..];
        }
        out
    }

    /// `text` without these marks (what they marked stays).
    pub fn strip(self, text: &str) -> String {
        // Two searches for one character each, which the standard library runs with
        // memchr, not a loop over characters (as one search for either would be): a page
        // can embed megabytes (a demo's module).
        #[allow(clippy::collapsible_str_replace)]
        let text = text.replace(self.open, "").replace(self.close, "");
        text
    }

    /// `text` without these marks and what lies between them.
    pub fn remove(self, text: &str) -> String {
        if !text.contains(self.open) {
            return text.to_string();
        }
        let mut out = String::with_capacity(text.len());
        let mut rest = text;
        while let Some(open) = rest.find(self.open) {
            out.push_str(&rest[..open]);
            let after = &rest[open + self.open.len_utf8()..];
            match after.find(self.close) {
                Some(close) => rest = &after[close + self.close.len_utf8()..],
                None => {
                    rest = "";
                    break;
                }
            }
        }
        out.push_str(rest);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_between_marks() {
        let text =
            format!("a {} b {} {}", SECTION.around("x.html"), SECTION.around("y"), SECTION.open);
        assert_eq!(SECTION.spans(&text), ["x.html", "y"]);
        assert_eq!(BOUND.strip(&BOUND.around("21.5%")), "21.5%");
        let all = [
            PROTECTED.open,
            PROTECTED.close,
            SECTION.open,
            SECTION.close,
            BOUND.open,
            BOUND.close,
            TAG.open,
            TAG.close,
            HOLDS,
            HOLDS_NOT,
            PRINTED,
        ];
        assert!(all.iter().all(|c| ('\u{E000}'..='\u{F8FF}').contains(c)));
    }
}
