//! The README's "Your first chapter" section, followed literally: its shell blocks run
//! in order in an empty directory outside any workspace, with this build's `chapterkit`
//! on the PATH.

use std::process::Command;

use crate::support::*;

/// The shell blocks (```` ```sh ```` or ````` ````sh `````) of the README section that
/// starts with `heading`, in order.
fn shell_blocks(readme: &str, heading: &str) -> Vec<String> {
    let start = readme.find(heading).expect("the README has the section");
    let mut blocks = Vec::new();
    let mut lines = readme[start + heading.len()..].lines();
    while let Some(line) = lines.next() {
        if line.starts_with("## ") {
            break;
        }
        let fence: String = line.chars().take_while(|&c| c == '`').collect();
        if fence.len() >= 3 {
            let body: Vec<&str> = lines.by_ref().take_while(|l| l.trim_end() != fence).collect();
            if line[fence.len()..].trim() == "sh" {
                blocks.push(body.join("\n"));
            }
        }
    }
    blocks
}

#[test]
fn the_readme_quickstart_works_as_written() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let blocks = shell_blocks(&readme, "## Your first chapter, in five minutes");
    assert_eq!(
        blocks.len(),
        3,
        "init and check, the chapter, then measure-build-check: {blocks:#?}"
    );
    // An empty directory outside any workspace, with the built `chapterkit` on the PATH as
    // `cargo install` puts it there.
    let dir = tempfile::tempdir().unwrap();
    assert!(!dir.path().ancestors().any(|a| a.join("Cargo.toml").exists()));
    let bin = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink(CHAPTERKIT, bin.path().join("chapterkit")).unwrap();
    let path = format!("{}:{}", bin.path().display(), std::env::var("PATH").unwrap_or_default());
    for block in &blocks {
        let out = Command::new("bash")
            .arg("-c")
            .arg(format!("set -euo pipefail\n{block}"))
            .env("PATH", &path)
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{block}\nstdout: {}\nstderr: {}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert!(dir.path().join(".github/workflows/chapterkit.yml").is_file());
    let page = std::fs::read_to_string(dir.path().join("target/site/hello/index.html")).unwrap();
    let record: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("chapter/hello/measured/seed0.json")).unwrap(),
    )
    .unwrap();
    let heads = record["metrics"]["heads"].as_u64().unwrap();
    assert!(page.contains(&format!("counted {heads} heads")), "the page shows the measured count");
    assert!(page.contains("data-region=\"flip\""), "the region's panel");

    // What the README says the gate does: a typed rate and a changed literal fail it.
    let prose = dir.path().join("chapter/hello/prose/chapter.md");
    let text = std::fs::read_to_string(&prose).unwrap();
    let rate = record["metrics"]["rate"].as_f64().unwrap();
    std::fs::write(&prose, format!("{text}\nThe rate was {:.1}%.\n", rate * 100.0)).unwrap();
    let out = run(CHAPTERKIT, &["check"], dir.path());
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stdout.contains("hand-typed-number"), "{}", out.stdout);
    std::fs::write(&prose, text).unwrap();
    let coin = dir.path().join("chapter/hello/coin.py");
    let code = std::fs::read_to_string(&coin).unwrap();
    std::fs::write(&coin, code.replace("< 0.5", "< 0.25")).unwrap();
    let out = run(CHAPTERKIT, &["check"], dir.path());
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stdout.contains("stale-measurement"), "{}", out.stdout);
    assert!(out.stdout.contains("`chapterkit measure hello`"), "{}", out.stdout);
}
