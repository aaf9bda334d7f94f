//! The installed program: `chapterkit` run from a directory outside any workspace, as an
//! author runs it after `cargo install`.

use crate::support::{run, CHAPTERKIT};

#[test]
fn init_makes_a_course_that_passes_the_gate_and_builds_from_anywhere_inside_it() {
    let dir = tempfile::tempdir().unwrap();
    let course = dir.path().join("counting");
    std::fs::create_dir(&course).unwrap();
    // Nothing above the temporary directory is a course or a workspace.
    assert!(!dir
        .path()
        .ancestors()
        .any(|a| a.join("Cargo.toml").exists() || a.join("chapter/course.yaml").exists()));
    let out = run(CHAPTERKIT, &["init", "--title", "Counting: a course"], &course);
    assert_eq!(out.code, 0, "{out:?}");
    for file in ["chapter/course.yaml", ".github/workflows/chapterkit.yml", ".gitignore"] {
        assert!(course.join(file).is_file(), "{file}: {out:?}");
    }
    assert!(out.stdout.contains("`chapterkit check`"), "{}", out.stdout);
    let workflow =
        std::fs::read_to_string(course.join(".github/workflows/chapterkit.yml")).unwrap();
    assert!(workflow.contains("run: chapterkit check --format github"), "{workflow}");

    let out = run(CHAPTERKIT, &["check"], &course);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stdout.contains("checked 1 chapter: no drift"), "{}", out.stdout);
    // From inside a chapter the root is found: the nearest chapter/course.yaml.
    let inside = course.join("chapter/01-welcome/prose");
    let out = run(CHAPTERKIT, &["build"], &inside);
    assert_eq!(out.code, 0, "{out:?}");
    let page = std::fs::read_to_string(course.join("target/site/welcome/index.html")).unwrap();
    assert!(page.contains("data-region=\"main\""), "the region's panel");
    let index = std::fs::read_to_string(course.join("target/site/index.html")).unwrap();
    assert!(index.contains("Counting: a course"), "{index}");

    // A second init writes nothing; a chapter's problem names chapterkit's commands.
    let out = run(CHAPTERKIT, &["init"], &course);
    assert_eq!(out.code, 2, "{out:?}");
    assert!(out.stderr.contains("chapterkit new"), "{}", out.stderr);
    let meta = course.join("chapter/01-welcome/meta.yaml");
    let text = std::fs::read_to_string(&meta).unwrap();
    std::fs::write(&meta, format!("{text}subtitel: x\n")).unwrap();
    let out = run(CHAPTERKIT, &["check"], &inside);
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stdout.contains("then run `chapterkit check`"), "{}", out.stdout);
    assert!(!out.stdout.contains("cargo xtask"), "{}", out.stdout);
}

#[test]
fn new_lists_the_chapter_in_the_part_it_names() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(CHAPTERKIT, &["init"], dir.path());
    assert_eq!(out.code, 0, "{out:?}");
    let course = dir.path().join("chapter/course.yaml");
    std::fs::write(&course, "title: T\nparts:\n  - title: Basics\n    chapters: [welcome]\n")
        .unwrap();
    let out = run(CHAPTERKIT, &["new", "02-rates", "--part", "Going further"], dir.path());
    assert_eq!(out.code, 0, "{out:?}");
    let out = run(CHAPTERKIT, &["new", "03-sums", "--part", "Basics"], dir.path());
    assert_eq!(out.code, 0, "{out:?}");
    let text = std::fs::read_to_string(&course).unwrap();
    assert_eq!(
        text,
        "title: T\nparts:\n  - title: Basics\n    chapters: [welcome, 03-sums]\n  - title: \"Going further\"\n    chapters: [02-rates]\n"
    );
    let out = run(CHAPTERKIT, &["check"], dir.path());
    assert_eq!(out.code, 0, "{out:?}");
}
