//! The drift gate's speed: `cargo bench -p chapterkit --bench gate`.
//!
//! Four cases: the fixture chapter (`tests/fixtures/basic`); the measured fixture chapter
//! (`tests/fixtures/measure`: three records, their code fingerprint, the ledger, the
//! bindings, typed numbers and code references); a generated tree of 200 copies of the
//! basic chapter (each with its own id and a freshly written lock), all in temporary
//! directories; and the repository's own chapters, read in place. Targets on a 2-core
//! machine: ≤ 50 ms for one chapter, ≤ 1 s for 200.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};

use chapterkit::{check, lock, snapshot};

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
    for chapter in snapshot::load_chapters(dir.path()).unwrap() {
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

criterion_group!(benches, gate);
criterion_main!(benches);
