//! Property tests: fingerprints are sha256 of the exact bytes, the region parser and the
//! prose scanner never panic nor overflow the stack, whatever the input (nested as deep as
//! you like), and the code fingerprint sees tokens, not layout.

use std::path::Path;

use chapterkit::measurement::code;
use chapterkit::nesting;
use chapterkit::prose::{document as prose, numbers};
use chapterkit::tree::fingerprint::Fingerprint;
use chapterkit::tree::{region, symbols};
use proptest::prelude::*;
use sha2::{Digest, Sha256};

fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Lines that are not region markers: any text, any line ending.
fn body() -> impl Strategy<Value = String> {
    let line = ("[^\n]{0,40}", prop_oneof![Just("\n"), Just("\r\n")]);
    prop::collection::vec(line, 0..8).prop_map(|lines| {
        lines
            .into_iter()
            .map(|(text, end)| format!("{text}{end}"))
            .filter(|l| {
                let t = l.trim();
                !((t.starts_with('#') || t.starts_with("//")) && t.contains("---"))
            })
            .collect()
    })
}

proptest! {
    #[test]
    fn fingerprint_is_sha256_of_the_exact_region_bytes(body in body(), name in "[A-Za-z0-9_.-]{1,12}") {
        let file = format!("before\n# --- region: {name} ---\n{body}# --- endregion ---\nafter\n");
        // Not `.py`: in Python, random text may open a string that holds the end marker.
        let regions = region::parse(Path::new("f.txt"), file.as_bytes()).unwrap();
        let r = regions.get(&name).unwrap();
        prop_assert_eq!(&r.text, &body);
        prop_assert_eq!(Fingerprint::of(&r.text).hex(), sha256_hex(body.as_bytes()));
    }

    #[test]
    fn parser_never_panics_on_random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let _ = region::parse(Path::new("f.py"), &bytes);
        let _ = region::parse(Path::new("f.rs"), &bytes);
    }

    #[test]
    fn parser_never_panics_on_marker_soup(
        lines in prop::collection::vec(
            prop_oneof![
                Just("// --- region: a ---".to_string()),
                Just("# --- region: b ---".to_string()),
                Just("// --- endregion ---".to_string()),
                Just("# --- endregion".to_string()),
                Just("// --- region: ---".to_string()),
                Just("// --- region: x".to_string()),
                Just("fn f() {".to_string()),
                Just("}".to_string()),
                Just("let x = 1;".to_string()),
                "[ -~]{0,20}",
            ],
            0..20,
        ),
        crlf in any::<bool>(),
    ) {
        let text = lines.join(if crlf { "\r\n" } else { "\n" });
        for path in ["f.rs", "f.py"] {
            if let Ok(regions) = region::parse(Path::new(path), text.as_bytes()) {
                for r in &regions.regions {
                    prop_assert_eq!(&text[r.span.clone()], r.text.as_str());
                }
            }
        }
    }

    #[test]
    fn token_hash_ignores_whitespace_and_comments_between_tokens(
        separators in prop::collection::vec(
            prop_oneof![
                Just(" "), Just("\n"), Just("\t"), Just("\r\n"), Just("  "),
                Just(" /* a note */ "), Just(" // a note\n"), Just("\n/// a doc line\n"),
            ],
            SAMPLE_TOKENS.len(),
        ),
    ) {
        let original: String = SAMPLE_TOKENS.join(" ");
        let mut edited = String::new();
        for (token, sep) in SAMPLE_TOKENS.iter().zip(&separators) {
            edited.push_str(token);
            edited.push_str(sep);
        }
        prop_assert_eq!(code::token_hash(&original).unwrap(), code::token_hash(&edited).unwrap());
    }

    #[test]
    fn token_hash_sees_every_token(at in 0..SAMPLE_TOKENS.len(), replacement in "[a-z]{1,6}|[0-9]{1,4}") {
        let original = SAMPLE_TOKENS.join(" ");
        let mut tokens = SAMPLE_TOKENS.to_vec();
        prop_assume!(tokens[at] != replacement && !"(){}".contains(tokens[at]));
        tokens[at] = &replacement;
        let edited = tokens.join(" ");
        prop_assert_ne!(code::token_hash(&original).unwrap(), code::token_hash(&edited).unwrap());
    }
}

/// A small Rust source as its tokens (separated by at least one space in the original).
const SAMPLE_TOKENS: [&str; 31] = [
    "fn", "rate", "(", "k", ":", "u64", ",", "n", ":", "u64", ")", "->", "f64", "{", "let", "x",
    "=", "k", "as", "f64", "*", "0.5", ";", "x", "/", "(", "n", "as", "f64", ")", "}",
];

/// Pieces of markdown, template syntax, directives and numbers, to be glued at random.
fn prose_piece() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("{{".to_string()),
        Just("}}".to_string()),
        Just("{%".to_string()),
        Just("%}".to_string()),
        Just("{% if true %}".to_string()),
        Just("{% endif %}".to_string()),
        Just("{% raw %}".to_string()),
        Just("{#".to_string()),
        Just("`".to_string()),
        Just("```\n".to_string()),
        Just("\n    ".to_string()),
        Just("\n\n".to_string()),
        Just("> ".to_string()),
        Just("- ".to_string()),
        Just("[include-by-region: a.rs#x]".to_string()),
        Just("[ Include_by region a.rs".to_string()),
        Just("(".to_string()),
        Just(")".to_string()),
        Just("[".to_string()),
        Just("](".to_string()),
        Just("\"".to_string()),
        Just("'".to_string()),
        Just("21.5%".to_string()),
        Just("+0.064".to_string()),
        Just("43/200".to_string()),
        Just("3 min".to_string()),
        Just("1.2.3".to_string()),
        Just("\u{e9}\u{a0}\u{2212}".to_string()),
        Just("\u{e000}".to_string()),
        Just("claim(text=\"7.0%\", holds=x)".to_string()),
        "[ -~]{0,12}",
    ]
}

/// Parse `text` as prose and run every scan the gate runs on it, the tera pass included
/// (on the parse stack, as the gate does).
fn scan_prose(text: &str) -> Result<(), TestCaseError> {
    match prose::parse(Path::new("chapter.md"), text.as_bytes()) {
        Ok(parsed) => {
            for e in parsed.expressions() {
                prop_assert!(parsed.source.get(e.span.clone()).is_some());
            }
            for n in &parsed.near_misses {
                prop_assert!(n.write.starts_with("[include-by-region: ") && n.write.ends_with(']'));
            }
            let _ = numbers::markdown_texts(&parsed.source);
            let _ = nesting::on_parse_stack(|| parsed.expand(&tera::Context::new()));
        }
        Err(e) => prop_assert!(
            matches!(e.kind.code(), "file-not-utf8" | "prose-too-deep" | "prose-template"),
            "{e}"
        ),
    }
    for found in numbers::scan(text) {
        prop_assert!(text[found.offset..].starts_with(&found.text));
    }
    Ok(())
}

/// Rust source that nests `depth` deep in one of several ways.
fn nested_rust(kind: usize, depth: usize) -> String {
    match kind {
        0 => format!("{}1{}", "(".repeat(depth), ")".repeat(depth)),
        1 => vec!["1"; depth.max(1)].join(" + "),
        2 => format!("{{ {}0 }}", "- ".repeat(depth)),
        3 => format!("{}1{}", "[".repeat(depth), "]".repeat(depth)),
        4 => format!("{{ let _x: {}u8{} = 0; 1 }}", "Vec<".repeat(depth), ">".repeat(depth)),
        5 => format!("{}1{}", "{".repeat(depth), "}".repeat(depth)),
        _ => format!("{{ let f = {}1; 1 }}", "|x| ".repeat(depth)),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn prose_scanner_never_panics(pieces in prop::collection::vec(prose_piece(), 0..60)) {
        scan_prose(&pieces.concat())?;
    }

    #[test]
    fn prose_scanner_survives_any_nesting(kind in 0..6usize, depth in 0..5000usize) {
        let text = match kind {
            0 => format!("x {{{{ {}1{} }}}} y", "(".repeat(depth), ")".repeat(depth)),
            1 => format!("{}x{}", "{% if true %}".repeat(depth), "{% endif %}".repeat(depth)),
            2 => format!("{}x{}", "[".repeat(depth), "]".repeat(depth)),
            3 => format!("{}21.5%\n", "> ".repeat(depth)),
            // (Each item indents further: keep the text's size linear in the depth.)
            4 => (0..depth / 20).map(|i| format!("{}- 0.5\n", "  ".repeat(i))).collect(),
            _ => format!("{}0.5{}", "*_".repeat(depth), "_*".repeat(depth)),
        };
        scan_prose(&text)?;
    }

    #[test]
    fn region_parser_survives_any_nesting(kind in 0..7usize, depth in 0..20_000usize) {
        let text = format!(
            "fn main() {{\n// --- region: deep ---\nlet _v = {};\n// --- endregion ---\n}}\n",
            nested_rust(kind, depth)
        );
        // Each reader either reads it or refuses it; none may crash.
        let _ = symbols::symbols(&text);
        let _ = code::token_hash(&text);
        if let Err(e) = region::parse(Path::new("f.rs"), text.as_bytes()) {
            prop_assert!(matches!(e.code(), "code-too-deep" | "region-not-syntax"), "{e}");
        }
    }

    #[test]
    fn region_parser_never_panics_on_comment_and_string_soup(
        lines in prop::collection::vec(
            prop_oneof![
                Just("// --- region: a ---".to_string()),
                Just("# --- region: b ---".to_string()),
                Just("// --- endregion ---".to_string()),
                Just("# --- endregion ---".to_string()),
                Just("#region c".to_string()),
                Just("// --- Region d".to_string()),
                Just("/*".to_string()),
                Just("*/".to_string()),
                Just("\"".to_string()),
                Just("r#\"".to_string()),
                Just("\"#".to_string()),
                Just("'".to_string()),
                Just("'\\'".to_string()),
                Just("\"\"\"".to_string()),
                Just("'''".to_string()),
                Just("fn f<'a>() {}".to_string()),
                "[ -~]{0,20}",
            ],
            0..24,
        ),
    ) {
        let text = lines.join("\n");
        for path in ["f.rs", "f.py"] {
            if let Ok(regions) = region::parse(Path::new(path), text.as_bytes()) {
                for r in &regions.regions {
                    prop_assert_eq!(&text[r.span.clone()], r.text.as_str());
                }
            }
        }
    }
}

/// Space between a number's parts: the spaces a unit may follow, other whitespace, and
/// runs long enough to reach past how far a count (`14 of 200`) is looked for.
fn number_spaces() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => Just(" ".to_string()),
        3 => "[ \u{a0}\u{2009}\u{202f}\u{2007}\u{3000}\t\n]{0,4}",
        1 => " {5,24}",
    ]
}

/// What may follow a number's digits: `%`, a unit or a magnitude (after space or not),
/// `/n`, `of N` and its near misses, letters, or a dot, comma, `)` or `-`.
fn number_suffix() -> impl Strategy<Value = String> {
    let words = vec![
        "min", "mins", "minute", "minutes", "s", "sec", "secs", "second", "seconds", "h", "hr",
        "hrs", "hour", "hours", "minutesx", "ms", "k", "K", "M", "B", "nd", "d", "x", "e", "of",
        "out",
    ];
    let of = vec!["of", "out of", "out\u{3000}of", "out  of", "often", "outof", "of,"];
    prop_oneof![
        2 => Just(String::new()),
        2 => (number_spaces(), prop::sample::select(vec!["%", "\u{2030}"])).prop_map(|(s, m)| s + m),
        2 => (number_spaces(), prop::sample::select(words)).prop_map(|(s, w)| s + w),
        1 => "/[0-9]{0,5}",
        2 => (number_spaces(), prop::sample::select(of), number_spaces(), "[0-9]{0,12}[a-z.]?")
            .prop_map(|(a, of, b, n)| format!("{a}{of}{b}{n}")),
        1 => "[a-zA-Z_]{1,3}",
        1 => prop::sample::select(vec![".", ",", ")", "-"]).prop_map(str::to_string),
    ]
}

/// A number as it may be typed: a sign, digits (or none: `.07`; or more than a u64
/// holds) with dots and commas between digits, then a suffix.
fn typed_number() -> impl Strategy<Value = String> {
    let sign = prop::sample::select(vec!["", "", "+", "-", "\u{2212}", "\u{b1}"]);
    let whole = prop_oneof![6 => "[0-9]{1,4}", 1 => Just(String::new()), 1 => "[0-9]{15,21}"];
    let parts = prop::collection::vec(("[.,]", "[0-9]{1,4}"), 0..3);
    (sign, whole, parts, number_suffix()).prop_map(|(sign, whole, parts, suffix)| {
        let parts: String = parts.into_iter().map(|(sep, d)| sep + &d).collect();
        format!("{sign}{whole}{parts}{suffix}")
    })
}

/// Text between numbers: signs, units, `/`, `%`, `of`, dots, commas, spaces, letters,
/// identifiers' marks, digits of other scripts (`٣`, `०`, `０`, `²`), multi-byte
/// characters and the mark of a printed value.
fn number_filler() -> impl Strategy<Value = String> {
    let fixed = vec![
        "0",
        "999",
        "1000",
        "18446744073709551616",
        "+",
        "-",
        "\u{2212}",
        "\u{b1}",
        "min",
        "s",
        "k",
        "/",
        "%",
        "\u{2030}",
        "of",
        "out",
        ".",
        ",",
        "..",
        " ",
        "\u{a0}",
        "\u{3000}",
        "\n",
        "_",
        "(",
        ")",
        "#",
        "\\",
        "\u{663}",
        "\u{966}",
        "\u{ff10}",
        "\u{b2}",
        "\u{216b}",
        "\u{e9}",
        "\u{65e5}\u{672c}",
        "\u{1f600}",
        "\u{301}",
        "\u{e007}",
    ];
    prop_oneof![
        4 => prop::sample::select(fixed).prop_map(str::to_string),
        1 => "[a-zA-Z]{1,3}",
        1 => "[ -~]{0,6}",
        1 => any::<char>().prop_map(String::from),
    ]
}

/// The numbers `scan` finds in `text`, each checked against its text: in order, where its
/// offset says, and with a form its text bears out.
fn check_typed_numbers(text: &str) -> Result<(), TestCaseError> {
    let mut end = 0;
    for t in numbers::scan(text) {
        prop_assert!(t.offset >= end, "{t:?} overlaps the number before it in {text:?}");
        prop_assert!(text[t.offset..].starts_with(&t.text), "{t:?} is not at its offset");
        end = t.offset + t.text.len();
        check_form(&t)?;
    }
    Ok(())
}

/// The signs a typed number may start with.
const SIGNS: [char; 4] = ['+', '-', '\u{2212}', '\u{b1}'];

fn check_form(t: &numbers::Typed) -> Result<(), TestCaseError> {
    // The form is of the number as a reader sees it (digits of any script as ASCII).
    let shown = numbers::normalize(&t.text);
    let unsigned = shown.trim_start_matches(SIGNS);
    prop_assert!(unsigned.starts_with(|c: char| c.is_ascii_digit() || c == '.'), "{t:?}");
    match &t.form {
        numbers::Form::Percent { text, digits, sign } => {
            let number = unsigned.trim_end_matches(['%', '\u{2030}']).trim_end_matches("pp");
            let number = number.trim_end();
            prop_assert_eq!(&number.replace(',', "."), text, "{:?}", t);
            prop_assert_eq!(*digits, text.rsplit_once('.').map_or(0, |(_, d)| d.len()));
            prop_assert_eq!(sign.is_some(), unsigned.len() < shown.len(), "{:?}", t);
        }
        numbers::Form::Decimal { text, digits, sign } => {
            let number = unsigned.trim_end_matches('x');
            prop_assert_eq!(&number.replace(',', "."), text, "{:?}", t);
            prop_assert_eq!(Some(*digits), text.rsplit_once('.').map(|(_, d)| d.len()));
            prop_assert_eq!(sign.is_some(), unsigned.len() < shown.len(), "{:?}", t);
        }
        numbers::Form::Scientific { value, .. } => {
            let number: Result<f64, _> = shown.replace('\u{2212}', "-").parse();
            prop_assert_eq!(number.ok(), Some(*value), "{:?}", t);
        }
        numbers::Form::Fraction { k, n } => {
            prop_assert_eq!(unsigned, &shown, "a count has no sign");
            let runs: Vec<&str> =
                shown.split(|c: char| !c.is_ascii_digit()).filter(|r| !r.is_empty()).collect();
            prop_assert_eq!(runs.len(), 2, "{:?}", t);
            prop_assert_eq!((runs[0].parse(), runs[1].parse()), (Ok(*k), Ok(*n)), "{:?}", t);
        }
        numbers::Form::Duration => {
            prop_assert_eq!(unsigned, &shown, "a duration has no sign");
            prop_assert!(shown.ends_with(char::is_alphabetic), "{t:?}");
        }
        numbers::Form::Other => {
            prop_assert!(shown.ends_with(|c: char| c.is_ascii_digit() || "kKMB".contains(c)));
        }
    }
    Ok(())
}

proptest! {
    #[test]
    fn typed_numbers_sit_at_their_offsets_with_forms_their_text_bears_out(
        pieces in prop::collection::vec(
            prop_oneof![3 => typed_number(), 2 => number_filler()],
            0..24,
        ),
    ) {
        check_typed_numbers(&pieces.concat())?;
    }
}
