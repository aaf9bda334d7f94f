//! Named regions of a source file.
//!
//! A region is the exact bytes between two comment lines:
//!
//! ```text
//! // --- region: policy ---
//! ...code...
//! // --- endregion ---
//! ```
//!
//! `#` works in place of `//`. Names match `[A-Za-z0-9_.-]+`, are unique in a file, and
//! regions do not nest. The text is taken byte for byte (line endings are kept as they
//! are), so its fingerprint is stable across platforms. In a `.rs` file every region must
//! also be a complete sequence of Rust items or statements, and the symbols it defines are
//! indexed ([`crate::tree::symbols`]) for later cross-checks of the prose. Rust is parsed on
//! [`nesting::on_parse_stack`], after [`nesting::rust_depth`] has bounded how deep it nests.
//!
//! Entry point: [`parse`].

use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::located::line_of;
use crate::nesting;
use crate::tree::symbols::{self, Symbol};

/// Every region of one file, in file order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Regions {
    /// The file the regions were read from, as given to [`parse`].
    pub path: PathBuf,
    /// The regions, in the order they appear in the file.
    pub regions: Vec<Region>,
}

/// One named region.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Region {
    /// The region's name, e.g. `policy`.
    pub name: String,
    /// 1-based line of the `--- region: NAME ---` marker.
    pub start_line: usize,
    /// 1-based line of the `--- endregion ---` marker.
    pub end_line: usize,
    /// Byte range of the region's text in the file (markers excluded).
    pub span: Range<usize>,
    /// The region's text: the exact bytes between the markers.
    pub text: String,
    /// Symbols the region defines (Rust files only; empty otherwise).
    pub symbols: Vec<Symbol>,
}

/// A problem with the region markers of a file, or with a Rust region's syntax.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}:{line}: {kind}", path.display())]
pub struct RegionError {
    /// The file, as given to [`parse`].
    pub path: PathBuf,
    /// The 1-based line the problem is on.
    pub line: usize,
    /// What is wrong.
    pub kind: RegionErrorKind,
}

/// What is wrong with a file's regions. Each message ends with the fix.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RegionErrorKind {
    /// The file is not valid UTF-8; the error's line holds the first invalid byte.
    #[error("the file is not valid UTF-8; save it as UTF-8, then run `cargo xtask check`")]
    NotUtf8,
    /// A region marker appears while another region is still open.
    #[error("region `{name}` opens inside region `{outer}` (opened on line {outer_line}); regions do not nest: close `{outer}` with `--- endregion ---` first, then run `cargo xtask check`")]
    Nested {
        /// The inner region's name.
        name: String,
        /// The region that is still open.
        outer: String,
        /// Line where the outer region opened.
        outer_line: usize,
    },
    /// Two regions in one file share a name.
    #[error("region `{name}` is defined twice (first on line {first_line}); rename one of them, then run `cargo xtask check`")]
    Duplicate {
        /// The repeated name.
        name: String,
        /// Line of the first definition.
        first_line: usize,
    },
    /// A region opens and the file ends before its `endregion`.
    #[error("region `{name}` is never closed; add a `--- endregion ---` line after its last line, then run `cargo xtask check`")]
    Unclosed {
        /// The unclosed region.
        name: String,
    },
    /// An `endregion` marker with no region open.
    #[error("`--- endregion ---` without an open region; remove it or add the missing `--- region: NAME ---` above it, then run `cargo xtask check`")]
    StrayEnd,
    /// A comment line that is almost a region marker: another spelling (VS Code's
    /// `#region`), case, a missing colon or missing dashes.
    #[error("`{marker}` looks like a region marker but is not one, so it marks nothing; write `{write}` (lower case, three dashes on each side, a colon after `region`), then run `cargo xtask check`")]
    NearMiss {
        /// The line, trimmed.
        marker: String,
        /// The marker to write instead.
        write: String,
    },
    /// A region that is not code of its file: a marker lies inside a block comment or a
    /// string, or the region holds nothing but comments.
    #[error("region `{name}` is not code of the file: {why}; the page would show text that is never compiled or run, so move its markers around real code, then run `cargo xtask check`")]
    NotCode {
        /// The region.
        name: String,
        /// Where it lies.
        why: String,
    },
    /// A region marker whose name is not `[A-Za-z0-9_.-]+`.
    #[error("bad region marker `{marker}`: {reason}; write it as `--- region: NAME ---` with NAME made of A-Z a-z 0-9 _ . -, then run `cargo xtask check`")]
    BadName {
        /// The marker line, trimmed.
        marker: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A `.rs` file nests deeper than the parser may read (see [`crate::nesting`]).
    #[error("{}", crate::nesting::too_deep(*limit))]
    TooDeep {
        /// The limit, in [`crate::nesting::rust_depth`]'s units.
        limit: usize,
    },
    /// A region of a `.rs` file is not a sequence of whole items or statements.
    #[error("region `{name}` is not a complete sequence of Rust items or statements ({detail}); move its markers so it holds whole items or whole statements, then run `cargo xtask check`")]
    NotSyntax {
        /// The region.
        name: String,
        /// The parser's message.
        detail: String,
    },
}

impl RegionErrorKind {
    /// The stable finding code of this error, e.g. `region-nested`.
    pub fn code(&self) -> &'static str {
        match self {
            RegionErrorKind::NotUtf8 => "file-not-utf8",
            RegionErrorKind::Nested { .. } => "region-nested",
            RegionErrorKind::Duplicate { .. } => "region-duplicate",
            RegionErrorKind::Unclosed { .. } => "region-unclosed",
            RegionErrorKind::StrayEnd => "region-stray-end",
            RegionErrorKind::BadName { .. } => "region-bad-name",
            RegionErrorKind::NearMiss { .. } => "region-near-miss",
            RegionErrorKind::NotCode { .. } => "region-not-code",
            RegionErrorKind::NotSyntax { .. } => "region-not-syntax",
            RegionErrorKind::TooDeep { .. } => "code-too-deep",
        }
    }
}

impl RegionError {
    fn new(path: &Path, line: usize, kind: RegionErrorKind) -> RegionError {
        RegionError { path: path.to_path_buf(), line, kind }
    }

    /// The stable finding code of this error, e.g. `region-nested`.
    pub fn code(&self) -> &'static str {
        self.kind.code()
    }

    /// The 1-based line the error points at.
    pub fn line(&self) -> usize {
        self.line
    }
}

impl Regions {
    /// The region called `name`, if the file has one.
    pub fn get(&self, name: &str) -> Option<&Region> {
        self.regions.iter().find(|r| r.name == name)
    }

    /// The region names, in file order.
    pub fn names(&self) -> Vec<&str> {
        self.regions.iter().map(|r| r.name.as_str()).collect()
    }
}

impl Region {
    /// 1-based line of the region's first line of text.
    pub fn first_text_line(&self) -> usize {
        self.start_line + 1
    }
}

/// Parse the regions of the file at `path` whose content is `bytes`.
///
/// `path` is used for messages and to decide whether the file is Rust (`.rs`); the file
/// is not read again. Returns the first problem found.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<Regions, RegionError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        RegionError::new(path, line_of(bytes, e.valid_up_to()), RegionErrorKind::NotUtf8)
    })?;

    let mut regions: Vec<Region> = Vec::new();
    // Byte offsets of each region's two marker lines.
    let mut markers: Vec<(usize, usize)> = Vec::new();
    // (name, marker line, byte offset where the text starts, offset of the marker line)
    let mut open: Option<(String, usize, usize, usize)> = None;
    let mut offset = 0usize;
    for (index, line) in text.split_inclusive('\n').enumerate() {
        let line_no = index + 1;
        let line_start = offset;
        offset += line.len();
        let Some(marker) = classify(line, line_no == 1) else {
            continue;
        };
        match marker {
            Marker::Start(raw) => {
                let name = check_name(path, line_no, line, raw)?;
                if let Some((outer, outer_line, _, _)) = &open {
                    return Err(RegionError::new(
                        path,
                        line_no,
                        RegionErrorKind::Nested {
                            name,
                            outer: outer.clone(),
                            outer_line: *outer_line,
                        },
                    ));
                }
                if let Some(first) = regions.iter().find(|r| r.name == name) {
                    return Err(RegionError::new(
                        path,
                        line_no,
                        RegionErrorKind::Duplicate { name, first_line: first.start_line },
                    ));
                }
                open = Some((name, line_no, offset, line_start));
            }
            Marker::End => {
                let Some((name, start_line, text_start, marker_start)) = open.take() else {
                    return Err(RegionError::new(path, line_no, RegionErrorKind::StrayEnd));
                };
                markers.push((marker_start, line_start));
                regions.push(Region {
                    name,
                    start_line,
                    end_line: line_no,
                    span: text_start..line_start,
                    text: text[text_start..line_start].to_string(),
                    symbols: Vec::new(),
                });
            }
            Marker::NearMiss(write) => {
                return Err(RegionError::new(
                    path,
                    line_no,
                    RegionErrorKind::NearMiss { marker: line.trim().to_string(), write },
                ));
            }
        }
    }
    if let Some((name, line, _, _)) = open {
        return Err(RegionError::new(path, line, RegionErrorKind::Unclosed { name }));
    }
    check_code(path, text, &regions, &markers)?;

    if path.extension().is_some_and(|e| e == "rs") {
        // The whole file: every other reader of it (symbols, token hashes) parses it too.
        nesting::rust_depth(text).map_err(|deep| {
            RegionError::new(path, deep.line, RegionErrorKind::TooDeep { limit: deep.limit })
        })?;
        if !regions.is_empty() {
            nesting::on_parse_stack(|| {
                regions.iter_mut().try_for_each(|region| check_rust(path, region))
            })?;
        }
    }

    Ok(Regions { path: path.to_path_buf(), regions })
}

/// A marker line, classified.
enum Marker<'a> {
    /// `--- region: NAME ---`, with NAME as written (not yet validated).
    Start(&'a str),
    /// `--- endregion ---`.
    End,
    /// Almost a marker; the marker to write instead.
    NearMiss(String),
}

/// Classify one line (with its line ending). `first` strips a leading byte-order mark
/// for the purpose of recognising a marker on the first line.
fn classify(line: &str, first: bool) -> Option<Marker<'_>> {
    let line = if first { line.strip_prefix('\u{feff}').unwrap_or(line) } else { line };
    let t = line.trim();
    let (prefix, rest) = match t.strip_prefix("//") {
        Some(rest) => ("//", rest),
        None => ("#", t.strip_prefix('#')?),
    };
    if let Some(body) = rest.trim_start().strip_prefix("---") {
        let body = body.trim_start();
        if let Some(name) = body.strip_prefix("region:").and_then(|b| b.strip_suffix("---")) {
            return Some(Marker::Start(name.trim()));
        }
        if body.strip_prefix("endregion").is_some_and(|b| b.trim() == "---") {
            return Some(Marker::End);
        }
    }
    near_miss(prefix, rest).map(Marker::NearMiss)
}

/// The marker a comment (`rest`, after its `//` or `#`) almost is, if it is one: it says
/// `region` or `endregion` in any case, and either has dashes around it, VS Code's `#`
/// before it (`#region x`, `// #region x`), or is `region: NAME` or `endregion` alone.
/// Comments that only mention regions (`regions of interest`) are not markers.
fn near_miss(prefix: &str, rest: &str) -> Option<String> {
    let body = rest.trim();
    let dashes = body.starts_with('-');
    let vscode = body.starts_with('#') || (prefix == "#" && rest.starts_with(['r', 'R', 'e', 'E']));
    let core = body.trim_start_matches(|c: char| c == '-' || c == '#' || c.is_whitespace());
    let word_len = core.find(|c: char| !c.is_ascii_alphabetic()).unwrap_or(core.len());
    let (word, tail) = core.split_at(word_len);
    let fix = |marker: &str| format!("{prefix} --- {marker} ---");
    if word.eq_ignore_ascii_case("endregion") {
        let alone = tail.trim().trim_matches('-').trim().is_empty();
        return (dashes || vscode || alone).then(|| fix("endregion"));
    }
    if !word.eq_ignore_ascii_case("region") {
        return None;
    }
    let colon = tail.trim_start().starts_with(':');
    let name = tail.trim_start().trim_start_matches(':').trim().trim_end_matches('-').trim();
    if !(dashes || vscode || (colon && !name.contains(char::is_whitespace))) {
        return None;
    }
    let name = if name.is_empty() {
        "NAME".to_string()
    } else {
        name.split_whitespace().collect::<Vec<_>>().join("-")
    };
    Some(fix(&format!("region: {name}")))
}

fn check_name(path: &Path, line_no: usize, line: &str, raw: &str) -> Result<String, RegionError> {
    let valid = !raw.is_empty()
        && raw.bytes().all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'.' | b'-'));
    if valid {
        Ok(raw.to_string())
    } else {
        Err(RegionError::new(
            path,
            line_no,
            RegionErrorKind::BadName {
                marker: line.trim().to_string(),
                reason: if raw.is_empty() {
                    "the name is empty".to_string()
                } else {
                    format!("`{raw}` is not a valid region name")
                },
            },
        ))
    }
}

/// Text of a source file that is not code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum NotCode {
    /// `// ...` or `# ...`, to the end of the line.
    LineComment,
    /// `/* ... */` (nested).
    BlockComment,
    /// A string or character literal (Rust), or a string (Python, triple-quoted ones too).
    Literal,
}

/// Every region of a Rust or Python file is code of the file: neither of its markers lies
/// inside a block comment or a string, and (Rust) it holds something besides comments.
/// Other languages are not checked.
fn check_code(
    path: &Path,
    text: &str,
    regions: &[Region],
    markers: &[(usize, usize)],
) -> Result<(), RegionError> {
    let spans = match path.extension().and_then(|e| e.to_str()) {
        Some("rs") => rust_not_code(text),
        Some("py") => python_not_code(text),
        _ => return Ok(()),
    };
    let bytes = text.as_bytes();
    let enclosing = |at: usize| {
        let i = spans.partition_point(|(r, _)| r.end <= at);
        spans.get(i).filter(|(r, kind)| r.contains(&at) && *kind != NotCode::LineComment)
    };
    for (region, &(start, end)) in regions.iter().zip(markers) {
        let not_code = |line: usize, why: String| {
            RegionError::new(
                path,
                line,
                RegionErrorKind::NotCode { name: region.name.clone(), why },
            )
        };
        for (at, which) in [(start, "region"), (end, "endregion")] {
            // The marker's own comment characters, after the indentation.
            let at = at + bytes[at..].iter().take_while(|b| matches!(b, b' ' | b'\t')).count();
            if let Some((range, kind)) = enclosing(at) {
                let what = match kind {
                    NotCode::BlockComment => "a `/* */` comment",
                    _ => "a string",
                };
                let why = format!(
                    "its `{which}` marker lies inside {what} opened on line {}",
                    line_of(bytes, range.start)
                );
                return Err(not_code(region.start_line, why));
            }
        }
        // (In Python a string alone is still a statement.)
        let rust = path.extension().is_some_and(|e| e == "rs");
        if rust && !region.text.trim().is_empty() && !has_code(bytes, region.span.clone(), &spans) {
            let why = "it holds no code, only comments".to_string();
            return Err(not_code(region.start_line, why));
        }
    }
    Ok(())
}

/// Whether `span` of `bytes` has a non-blank byte outside every range of `spans`.
fn has_code(bytes: &[u8], span: Range<usize>, spans: &[(Range<usize>, NotCode)]) -> bool {
    let mut at = span.start;
    let mut i = spans.partition_point(|(r, _)| r.end <= at);
    while at < span.end {
        let next = spans.get(i).map_or(span.end, |(r, _)| r.start.clamp(at, span.end));
        if bytes[at..next].iter().any(|b| !b.is_ascii_whitespace()) {
            return true;
        }
        match spans.get(i) {
            Some((r, _)) if r.start < span.end => {
                at = r.end.max(next);
                i += 1;
            }
            _ => break,
        }
    }
    false
}

fn is_ident_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_' || b >= 0x80
}

/// The comments and literals of Rust source, in order: line and (nested) block comments,
/// strings (raw, byte and C strings too) and character literals, told from lifetimes.
fn rust_not_code(text: &str) -> Vec<(Range<usize>, NotCode)> {
    let b = text.as_bytes();
    let n = b.len();
    let to_eol = |i: usize| b[i..].iter().position(|&c| c == b'\n').map_or(n, |p| i + p);
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        let start = i;
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                i = to_eol(i);
                out.push((start..i, NotCode::LineComment));
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                let (mut depth, mut j) = (1usize, i + 2);
                while j < n && depth > 0 {
                    match (b[j], b.get(j + 1)) {
                        (b'/', Some(b'*')) => (depth, j) = (depth + 1, j + 2),
                        (b'*', Some(b'/')) => (depth, j) = (depth - 1, j + 2),
                        _ => j += 1,
                    }
                }
                i = j.min(n);
                out.push((start..i, NotCode::BlockComment));
            }
            b'"' => {
                let mut j = i + 1;
                while j < n && b[j] != b'"' {
                    j += if b[j] == b'\\' { 2 } else { 1 };
                }
                i = (j + 1).min(n);
                out.push((start..i, NotCode::Literal));
            }
            b'r' if raw_string_at(b, i).is_some() => {
                let hashes = raw_string_at(b, i).unwrap_or(0);
                let body = i + 1 + hashes + 1;
                let mut close = vec![b'"'];
                close.extend(std::iter::repeat_n(b'#', hashes));
                i = b[body.min(n)..]
                    .windows(close.len())
                    .position(|w| w == close.as_slice())
                    .map_or(n, |p| body + p + close.len());
                out.push((start..i, NotCode::Literal));
            }
            b'\'' => {
                // 'x', '\n', '\'' and '\u{..}' are characters; 'a (no closing quote
                // right after one character) is a lifetime or a label.
                if b.get(i + 1) == Some(&b'\\') {
                    let close = b[(i + 3).min(n)..].iter().position(|&c| c == b'\'' || c == b'\n');
                    i = close.map_or(n, |p| i + 3 + p + 1).min(n);
                    out.push((start..i, NotCode::Literal));
                } else {
                    let width = text[i + 1..].chars().next().map_or(0, char::len_utf8);
                    if width > 0 && b.get(i + 1 + width) == Some(&b'\'') {
                        i += width + 2;
                        out.push((start..i, NotCode::Literal));
                    } else {
                        i += 1;
                    }
                }
            }
            c if is_ident_byte(c) => {
                // A whole identifier, so a `b"`, `r"` or `'` inside one is not misread.
                while i < n
                    && is_ident_byte(b[i])
                    && !(b[i] == b'r' && raw_string_at(b, i).is_some())
                {
                    i += 1;
                }
                if i == start {
                    i += 1;
                }
            }
            _ => i += 1,
        }
    }
    out
}

/// If a raw string starts at the `r` at `i` (`r"`, `r#"`, also after `b` or `c`), how
/// many `#` it has.
fn raw_string_at(b: &[u8], i: usize) -> Option<usize> {
    let prefix_ok = match i.checked_sub(1).map(|p| b[p]) {
        None => true,
        Some(b'b' | b'c') => i < 2 || !is_ident_byte(b[i - 2]),
        Some(p) => !is_ident_byte(p),
    };
    if !prefix_ok || b.get(i) != Some(&b'r') {
        return None;
    }
    let hashes = b[i + 1..].iter().take_while(|&&c| c == b'#').count();
    (b.get(i + 1 + hashes) == Some(&b'"')).then_some(hashes)
}

/// The comments and strings of Python source, in order (`'...'`, `"..."`, and the
/// triple-quoted forms, whatever their prefix).
fn python_not_code(text: &str) -> Vec<(Range<usize>, NotCode)> {
    let b = text.as_bytes();
    let n = b.len();
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        let start = i;
        match b[i] {
            b'#' => {
                i = b[i..].iter().position(|&c| c == b'\n').map_or(n, |p| i + p);
                out.push((start..i, NotCode::LineComment));
            }
            q @ (b'"' | b'\'') => {
                let triple = b.get(i + 1) == Some(&q) && b.get(i + 2) == Some(&q);
                let mut j = if triple { i + 3 } else { i + 1 };
                loop {
                    match b.get(j) {
                        None => break,
                        Some(b'\\') => j += 2,
                        Some(b'\n') if !triple => break,
                        Some(&c) if c == q && !triple => {
                            j += 1;
                            break;
                        }
                        Some(&c)
                            if c == q && b.get(j + 1) == Some(&q) && b.get(j + 2) == Some(&q) =>
                        {
                            j += 3;
                            break;
                        }
                        Some(_) => j += 1,
                    }
                }
                i = j.min(n);
                out.push((start..i, NotCode::Literal));
            }
            _ => i += 1,
        }
    }
    out
}

/// Check that a Rust region is whole items or whole statements, and index its symbols.
fn check_rust(path: &Path, region: &mut Region) -> Result<(), RegionError> {
    let base = region.first_text_line();
    match symbols::of_region(&region.text, base) {
        Ok(found) => {
            region.symbols = found;
            Ok(())
        }
        Err(e) => Err(RegionError::new(
            path,
            e.line,
            RegionErrorKind::NotSyntax { name: region.name.clone(), detail: e.message },
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::symbols::SymbolKind;

    fn p(name: &str, text: &str) -> Result<Regions, RegionError> {
        parse(Path::new(name), text.as_bytes())
    }

    #[test]
    fn extracts_exact_text_between_markers() {
        let src = "a\n# --- region: one ---\nx = 1\r\ny = 2\n# --- endregion ---\nb\n";
        let regions = p("f.py", src).unwrap();
        assert_eq!(regions.names(), vec!["one"]);
        let r = &regions.regions[0];
        assert_eq!(r.text, "x = 1\r\ny = 2\n");
        assert_eq!((r.start_line, r.end_line), (2, 5));
        assert_eq!(&src[r.span.clone()], r.text);
    }

    #[test]
    fn slash_markers_and_indentation_are_accepted() {
        let src =
            "fn f() {\n    // --- region: body ---\n    let x = 1;\n    // --- endregion ---\n}\n";
        let regions = p("f.rs", src).unwrap();
        assert_eq!(regions.regions[0].text, "    let x = 1;\n");
    }

    #[test]
    fn empty_region_has_empty_text() {
        let regions = p("f.py", "# --- region: e ---\n# --- endregion ---\n").unwrap();
        assert_eq!(regions.regions[0].text, "");
    }

    #[test]
    fn endregion_on_last_line_without_newline() {
        let regions = p("f.py", "# --- region: e ---\nx\n# --- endregion ---").unwrap();
        assert_eq!(regions.regions[0].text, "x\n");
    }

    #[test]
    fn nested_is_an_error_at_the_inner_marker() {
        let err = p("f.py", "# --- region: a ---\n# --- region: b ---\n# --- endregion ---\n")
            .unwrap_err();
        assert_eq!(err.code(), "region-nested");
        assert_eq!(err.line(), 2);
        assert!(err.to_string().contains("f.py:2"), "{err}");
    }

    #[test]
    fn duplicate_unclosed_stray_and_bad_name() {
        let dup = p(
            "f.py",
            "# --- region: a ---\n# --- endregion ---\n# --- region: a ---\n# --- endregion ---\n",
        )
        .unwrap_err();
        assert_eq!((dup.code(), dup.line()), ("region-duplicate", 3));

        let unclosed = p("f.py", "x\n# --- region: a ---\ny\n").unwrap_err();
        assert_eq!((unclosed.code(), unclosed.line()), ("region-unclosed", 2));

        let stray = p("f.py", "x\n\n// --- endregion ---\n").unwrap_err();
        assert_eq!((stray.code(), stray.line()), ("region-stray-end", 3));

        let bad = p("f.py", "# --- region: two words ---\n").unwrap_err();
        assert_eq!((bad.code(), bad.line()), ("region-bad-name", 1));

        let empty = p("f.py", "\n# --- region:  ---\n").unwrap_err();
        assert_eq!((empty.code(), empty.line()), ("region-bad-name", 2));

        let unterminated = p("f.py", "# --- region: a\n").unwrap_err();
        assert_eq!(unterminated.code(), "region-near-miss");
    }

    #[test]
    fn near_misses_name_the_marker_to_write() {
        for (line, write) in [
            ("#region loop", "# --- region: loop ---"),
            ("// #region loop", "// --- region: loop ---"),
            ("// #endregion", "// --- endregion ---"),
            ("# region: loop", "# --- region: loop ---"),
            ("// --- region loop ---", "// --- region: loop ---"),
            ("// --- REGION: loop ---", "// --- region: loop ---"),
            ("// --- endregion", "// --- endregion ---"),
            ("// --- endregion loop ---", "// --- endregion ---"),
            ("# endregion", "# --- endregion ---"),
            ("// -- region: loop --", "// --- region: loop ---"),
        ] {
            let err = p("f.py", &format!("x\n{line}\n")).unwrap_err();
            assert_eq!((err.code(), err.line()), ("region-near-miss", 2), "{line}");
            assert!(err.to_string().contains(&format!("write `{write}`")), "{line}: {err}");
        }
        for not_a_marker in [
            "# regions of interest",
            "# Region of interest: the block",
            "// region: where the block sits",
            "// endregion of the map",
            "#!/usr/bin/env python3",
            "#[derive(Debug)]",
            "// the #region of interest",
        ] {
            assert!(p("f.py", &format!("{not_a_marker}\n")).unwrap().regions.is_empty());
        }
    }

    #[test]
    fn regions_in_comments_and_strings_are_not_code() {
        let ghost = "// --- region: g ---\nfn g() {}\n// --- endregion ---\n";
        for (src, why) in [
            (format!("/*\n{ghost}*/\n"), "comment opened on line 1"),
            (format!("fn f() {{}}\n/* a /* b */\n{ghost}*/\n"), "comment opened on line 2"),
            (format!("const S: &str = \"\n{ghost}\";\n"), "string opened on line 1"),
            (format!("const S: &[u8] = br##\"\"#\n{ghost}\"##;\n"), "string"),
            (
                "// --- region: g ---\n/* fn g() {} */\n// only\n// --- endregion ---\n".into(),
                "no code",
            ),
        ] {
            let err = p("f.rs", &src).unwrap_err();
            assert_eq!(err.code(), "region-not-code", "{src}");
            assert!(err.to_string().contains(why), "{src}: {err}");
        }
        let py = "def f():\n    \"\"\"Doc.\n    # --- region: g ---\n    # --- endregion ---\n    \"\"\"\n";
        assert_eq!(p("f.py", py).unwrap_err().code(), "region-not-code");
        let fine = "fn q<'a>(s: &'a str) -> char { let _ = (b'\"', '\\'', \"/*\", r\"x\"); '\"' }\n// --- region: g ---\nfn g() { /* a note */ }\n// --- endregion ---\n";
        assert_eq!(p("f.rs", fine).unwrap().names(), vec!["g"]);
        let fine_py =
            "s = 'it''s'  # \"\"\"\n# --- region: g ---\nx = \"#\"\n# --- endregion ---\n";
        assert_eq!(p("f.py", fine_py).unwrap().names(), vec!["g"]);
    }

    #[test]
    fn not_utf8_names_the_line() {
        let err = parse(Path::new("f.py"), b"ok\nalso ok\nbad \xff here\n").unwrap_err();
        assert_eq!((err.code(), err.line()), ("file-not-utf8", 3));
    }

    #[test]
    fn ordinary_comments_and_attributes_are_not_markers() {
        let src = "#[derive(Debug)]\n// --- a rule ---\n# region: not a marker\nstruct S;\n";
        assert!(p("f.rs", src).unwrap().regions.is_empty());
    }

    #[test]
    fn rust_region_cutting_a_function_is_rejected() {
        let src = "// --- region: half ---\nfn f() {\n    let x = 1;\n// --- endregion ---\n}\n";
        let err = p("f.rs", src).unwrap_err();
        assert_eq!(err.code(), "region-not-syntax");
        assert!(err.to_string().contains("`half`"), "{err}");
        assert!((2..=4).contains(&err.line()), "line {}", err.line());
    }

    #[test]
    fn rust_statements_are_accepted() {
        let src = "fn main() {\n// --- region: s ---\nlet x = 1;\nlet y = x + 1;\nprintln!(\"{y}\");\n// --- endregion ---\n}\n";
        assert_eq!(p("f.rs", src).unwrap().regions.len(), 1);
    }

    #[test]
    fn non_rust_files_are_not_syntax_checked() {
        let src = "# --- region: s ---\ndef f(:\n# --- endregion ---\n";
        assert!(p("f.py", src).is_ok());
    }

    #[test]
    fn rust_symbols_are_indexed_with_lines() {
        let src = r#"// --- region: all ---
/// Args.
#[derive(clap::Parser)]
struct Args {
    /// Seed.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    #[arg(long = "out-dir", default_value = "runs")]
    out: String,
    plain: bool,
}
enum Mode { Fast, Slow }
const N: usize = 3;
static S: u8 = 0;
type T = u8;
trait Tr { fn m(&self); }
impl Args { fn new() -> Self { todo!() } }
macro_rules! mac { () => {} }
fn collect_bc_demos() {}
// --- endregion ---
"#;
        let regions = p("f.rs", src).unwrap();
        let syms = &regions.regions[0].symbols;
        let find = |kind, name: &str| {
            syms.iter()
                .find(|s| s.kind == kind && s.name == name)
                .unwrap_or_else(|| panic!("{kind:?} {name} missing from {syms:#?}"))
        };
        assert_eq!(find(SymbolKind::Struct, "Args").line, 4);
        assert_eq!(find(SymbolKind::Field, "seed").parent.as_deref(), Some("Args"));
        let seed = find(SymbolKind::Flag, "--seed");
        assert_eq!((seed.line, seed.default.as_deref()), (7, Some("7")));
        assert_eq!(find(SymbolKind::Flag, "--out-dir").default.as_deref(), Some("runs"));
        assert!(!syms.iter().any(|s| s.name == "--plain"));
        find(SymbolKind::Enum, "Mode");
        assert_eq!(find(SymbolKind::Variant, "Slow").parent.as_deref(), Some("Mode"));
        find(SymbolKind::Const, "N");
        find(SymbolKind::Static, "S");
        find(SymbolKind::TypeAlias, "T");
        find(SymbolKind::Trait, "Tr");
        assert_eq!(find(SymbolKind::Method, "m").parent.as_deref(), Some("Tr"));
        assert_eq!(find(SymbolKind::Method, "new").parent.as_deref(), Some("Args"));
        find(SymbolKind::Macro, "mac");
        assert_eq!(find(SymbolKind::Fn, "collect_bc_demos").line, 19);
    }
}
