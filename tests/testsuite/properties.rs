//! Property tests: fingerprints are sha256 of the exact bytes, the parser never panics,
//! whatever the input, and the code fingerprint sees tokens, not layout.

use std::path::Path;

use chapterkit::code;
use chapterkit::fingerprint::Fingerprint;
use chapterkit::region;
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
