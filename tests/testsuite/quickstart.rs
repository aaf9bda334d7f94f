//! The README's "Your first chapter" section, followed literally: its shell blocks run
//! in order in an empty directory, with `cargo xtask` being this build's `xtask`.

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
    assert_eq!(blocks.len(), 2, "the chapter, then measure-render-check: {blocks:#?}");
    let dir = tempfile::tempdir().unwrap();
    // `cargo xtask ARGS` is the alias of this repository; here it runs the built binary.
    let shim = format!(
        "set -euo pipefail\ncargo() {{ if [ \"$1\" = xtask ]; then shift; \"{XTASK}\" \"$@\"; else command cargo \"$@\"; fi; }}\n"
    );
    for block in &blocks {
        let out = Command::new("bash")
            .arg("-c")
            .arg(format!("{shim}{block}"))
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
    let out = run(XTASK, &["check"], dir.path());
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stdout.contains("hand-typed-number"), "{}", out.stdout);
    std::fs::write(&prose, text).unwrap();
    let coin = dir.path().join("chapter/hello/coin.py");
    let code = std::fs::read_to_string(&coin).unwrap();
    std::fs::write(&coin, code.replace("< 0.5", "< 0.25")).unwrap();
    let out = run(XTASK, &["check"], dir.path());
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stdout.contains("stale-measurement"), "{}", out.stdout);
}
