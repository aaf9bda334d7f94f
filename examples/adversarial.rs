//! How long the gate takes on hostile input, shape by shape: `cargo run -p chapterkit
//! --example adversarial -- [KB] [SHAPE]` (the default dev profile, the debug build authors run
//! the gate in). Each shape is written at KB kilobytes (default 1024) into a copy of the
//! measured fixture chapter (`tests/fixtures/measure`: records, bindings, typed numbers,
//! code references), and the real gate runs on it once; the example prints the seconds
//! per megabyte (SHAPE: only the shapes whose name holds it). Target: at most 1 s per MB for every shape on a 2-core machine.
//!
//! The shapes: `{% set %}` and print pairs; `{% set %}` and claim pairs; typed numbers split by emphasis; nested block
//! quotes; nested emphasis; nested `\frac`; many measured quantities against many typed
//! numbers; and Python brackets nested deep around many identifiers.

use std::path::Path;
use std::time::Instant;

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

/// `unit` repeated to `bytes` (at least once).
fn repeat(unit: &str, bytes: usize) -> String {
    unit.repeat((bytes / unit.len()).max(1))
}

/// A nest of `open` … `close` around `core`, `bytes` long in all.
fn nest(open: &str, core: &str, close: &str, bytes: usize) -> String {
    let depth = (bytes / (open.len() + close.len())).max(1);
    format!("{}{core}{}", open.repeat(depth), close.repeat(depth))
}

const CHAPTER: &str = "chapter/ch-tiny";

/// A file of the shape: its path in the fixture, its text, and whether it is appended to
/// the file there (else it replaces it).
type File = (String, String, bool);

fn main() {
    let kb: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(1024);
    let only = std::env::args().nth(2).unwrap_or_default();
    let bytes = kb * 1024;
    let fixture = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/measure"));
    let prose = |text: String| (format!("{CHAPTER}/prose/chapter.md"), text, true);
    let shapes: Vec<(&str, Vec<File>)> = vec![
        (
            "set and print pairs",
            vec![prose(repeat("{% set a = seed0.rounds[0].rate %}{{ a | pct }}\n", bytes))],
        ),
        (
            "set and claim pairs",
            vec![prose(repeat(
                "{% set a = seed0.rounds[0].rate %}{{ claim(text=\"BC scored\", holds=a > 0) }}\n",
                bytes,
            ))],
        ),
        ("emphasis-split numbers", vec![prose(repeat("a rate of 7.*0*% and ", bytes))]),
        ("nested block quotes", vec![prose(nest("> ", "7.0%", "", bytes))]),
        ("nested emphasis", vec![prose(nest("*_", "7.0%", "_*", bytes))]),
        ("nested \\frac", vec![prose(format!("${}$", nest("\\frac{", "1", "}{2}", bytes)))]),
        ("typed numbers", vec![prose(repeat("BC got 7.5% and 0.0751 of 14/200. ", bytes))]),
        (
            "measured quantities",
            vec![(
                format!("{CHAPTER}/measured/seed0.json"),
                {
                    let record = std::fs::read_to_string(
                        fixture.join(format!("{CHAPTER}/measured/seed0.json")),
                    )
                    .unwrap();
                    let mut value: serde_json::Value = serde_json::from_str(&record).unwrap();
                    let n = bytes / 40;
                    let extra: Vec<f64> =
                        (0..n).map(|i| (i as f64 + 0.5) / (n as f64 + 1.0)).collect();
                    value["metrics"]["extra"] = serde_json::json!(extra);
                    serde_json::to_string(&value).unwrap()
                },
                false,
            )],
        ),
        (
            "python brackets",
            vec![(
                format!("{CHAPTER}/deep.py"),
                repeat(&format!("x = {}\n", nest("[", "alpha, beta", "]", 200)), bytes),
                false,
            )],
        ),
    ];
    println!("shape                      size     seconds   s/MB");
    for (name, files) in shapes.into_iter().filter(|s| s.0.contains(only.as_str())) {
        let dir = tempfile::tempdir().unwrap();
        copy_dir(fixture, dir.path());
        for (rel, text, append) in &files {
            let path = dir.path().join(rel);
            let mut all = if *append {
                std::fs::read_to_string(&path).unwrap_or_default()
            } else {
                String::new()
            };
            all.push_str("\n\n");
            all.push_str(text);
            std::fs::write(&path, all).unwrap();
        }
        let size: usize = files.iter().map(|f| f.1.len()).sum();
        let start = Instant::now();
        let report = chapterkit::cli::check::run(dir.path());
        let seconds = start.elapsed().as_secs_f64();
        let findings = report.map(|r| r.findings.len()).unwrap_or(0);
        let mb = size as f64 / (1024.0 * 1024.0);
        println!(
            "{name:<26} {:>5} KB {seconds:>8.2}   {:>5.2}   ({findings} findings)",
            size / 1024,
            seconds / mb
        );
    }
}
