//! The drift gate's speed: `cargo bench -p chapterkit --bench gate`.
//!
//! The gate, four cases: the fixture chapter (`tests/fixtures/basic`); the measured fixture chapter
//! (`tests/fixtures/measure`: three records, their code fingerprint, the ledger, the
//! bindings, typed numbers and code references); a generated tree of 200 copies of the
//! basic chapter (each with its own id and a freshly written lock), all in temporary
//! directories; and the repository's own chapters, read in place. Targets on a 2-core
//! machine: ≤ 50 ms for one chapter, ≤ 1 s for 200.
//!
//! The prose scan, two sizes: parsing 256 KB and 1 MB of generated prose and scanning it
//! for typed numbers, which must grow linearly with the prose (target: ≤ 1 s per MB in a
//! release build).

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};

use chapterkit::cli::check;
use chapterkit::model::lock;
use chapterkit::model::snapshot;
use chapterkit::prose::quantity::{Quantity, QuantityValue};
use chapterkit::prose::{document as prose, numbers};
use chapterkit::tree::load;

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

fn fixture() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/basic"))
}

/// A tree with `n` copies of the fixture chapter, every lock up to date.
fn generated_tree(n: usize) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let chapters = dir.path().join("chapter");
    copy_dir(&fixture().join("chapter/common"), &chapters.join("common"));
    let template = fixture().join("chapter/ch-demo");
    for i in 0..n {
        let ch = chapters.join(format!("ch{i:03}"));
        copy_dir(&template, &ch);
        let meta = std::fs::read_to_string(ch.join("meta.yaml")).unwrap();
        std::fs::write(ch.join("meta.yaml"), meta.replace("id: ch-demo", &format!("id: ch{i:03}")))
            .unwrap();
    }
    for chapter in load::load_all(dir.path()).unwrap() {
        let snap = snapshot::take(chapter.unwrap()).unwrap();
        lock::sync(&snap, lock::Mode::Write).unwrap();
    }
    let report = check::run(dir.path()).unwrap();
    assert!(report.is_clean() && report.chapters.len() == n, "{:?}", report.findings);
    dir
}

fn gate(c: &mut Criterion) {
    let one = tempfile::tempdir().unwrap();
    copy_dir(fixture(), one.path());
    assert!(check::run(one.path()).unwrap().is_clean());
    let many = generated_tree(200);
    let measured = tempfile::tempdir().unwrap();
    copy_dir(&fixture().parent().unwrap().join("measure"), measured.path());
    assert!(check::run(measured.path()).unwrap().is_clean());
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));

    let mut group = c.benchmark_group("gate");
    group.bench_function("1 chapter", |b| b.iter(|| check::run(one.path()).unwrap()));
    group.bench_function("1 measured chapter", |b| b.iter(|| check::run(measured.path()).unwrap()));
    group.bench_function("the repository", |b| b.iter(|| check::run(repo).unwrap()));
    group.sample_size(10);
    group.bench_function("200 chapters", |b| b.iter(|| check::run(many.path()).unwrap()));
    group.finish();
}

/// About `bytes` of chapter-like prose: typed numbers of every form, inline code, template
/// expressions (a claim among them), links with titles, headings and code blocks.
fn big_prose(bytes: usize) -> String {
    let section = "## Round {{ n_records }}\n\n\
        BC reaches 21.5% (43/200) with `collect_bc_demos()`, and DAgger gains +0.064 over it \
        ({{ seed0.bc.rate | pct }}, 95% Wilson interval); see [the loop](https://example.com/a.json \
        \"title 0.5\") for the 3 seeds of 200 starts, rand 0.8.5 and 1,000 frames in 45 s.\n\n\
        {{ claim(text=\"the gain of 0.064 is significant\", holds=all_significant) }} at 7.0%.\n\n\
        ```rust\nlet rate = 0.215; // 21.5%\n```\n\n";
    section.repeat(bytes / section.len() + 1)
}

fn prose_scan(c: &mut Criterion) {
    let quantities: Vec<Quantity> = [0.215, 0.064, 0.07, 0.5]
        .iter()
        .map(|&v| Quantity {
            value: QuantityValue::Fraction(v),
            path: "seed0.bc.rate".to_string(),
            interval: false,
        })
        .collect();
    let mut group = c.benchmark_group("prose scan");
    group.sample_size(10);
    for (name, bytes) in [("256 KB", 256 << 10), ("1 MB", 1 << 20)] {
        let text = big_prose(bytes);
        group.bench_function(name, |b| {
            b.iter(|| {
                let parsed = prose::parse(Path::new("chapter.md"), text.as_bytes()).unwrap();
                let mut depth = 0;
                let mut found = Vec::new();
                for t in numbers::markdown_texts(&parsed.source) {
                    for typed in numbers::scan(&numbers::mask(&t.text, &mut depth)) {
                        found.extend(numbers::judge(&typed, &quantities, &[]));
                    }
                }
                found
            })
        });
    }
    group.finish();
}

criterion_group!(benches, gate, prose_scan);
criterion_main!(benches);
