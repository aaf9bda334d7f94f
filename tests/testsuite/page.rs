//! The chapter page as a reader gets it: every section, every number filled in from the
//! measured records, the ledger, the exercises, the poster and the provenance; and the
//! real chapter 4.2 rendered the same way.

use crate::support::{run, Tree, XTASK};

const PAGE: &str = "chapter/ch-page";

/// Render and read the page, with tera's `&#x2F;` for `/` turned back into `/` so the
/// assertions read like the page does in a browser.
fn render_page(tree: &Tree, id: &str) -> String {
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    tree.read(&format!("site/{id}/index.html")).replace("&#x2F;", "/")
}

/// The text between the element with `id="<id>"` and the next `</section>` (or the end).
fn section<'a>(html: &'a str, id: &str) -> &'a str {
    let start = html.find(&format!("id=\"{id}\"")).unwrap_or_else(|| panic!("no #{id}"));
    let rest = &html[start..];
    &rest[..rest.find("</section>").unwrap_or(rest.len())]
}

/// Every `data-sha256` of a code panel, with its region.
fn panel_hashes(html: &str) -> Vec<(String, String)> {
    html.match_indices("<figure class=\"panel\"")
        .map(|(at, _)| {
            let tag = &html[at..at + html[at..].find('>').unwrap()];
            let attr = |name: &str| {
                let start = tag.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
                tag[start..start + tag[start..].find('"').unwrap()].to_string()
            };
            (attr("data-region"), attr("data-sha256"))
        })
        .collect()
}

/// Assert what every finished page must satisfy, whatever the chapter.
fn assert_complete(html: &str, lock: &str) {
    for id in [
        "see-it-work",
        "the-task",
        "chapter",
        "wall-clock",
        "rounds",
        "read-the-code",
        "colophon-title",
    ] {
        assert!(html.contains(&format!("id=\"{id}\"")), "section #{id} missing from the page");
    }
    assert!(!html.contains("{{") && !html.contains("{%"), "an unrendered template expression");
    assert!(!html.to_lowercase().contains("missing"), "the page says something is missing");
    // (The embedded demo's base64 is no text of the page.)
    let text: String = html
        .split("<script")
        .map(|part| part.split_once("</script>").map_or(part, |(_, after)| after))
        .collect();
    assert!(!text.contains("NaN") && !text.contains("inf%"), "a number did not format");
    let panels = panel_hashes(html);
    assert!(!panels.is_empty());
    for (region, hash) in panels {
        assert!(
            lock.contains(&format!("{region}: {hash}")),
            "panel #{region}'s {hash} is not the lock's"
        );
    }
}

#[test]
fn every_section_of_the_page_is_filled_from_the_records() {
    let tree = Tree::fixture("page");
    let html = render_page(&tree, "ch-page");
    assert_complete(&html, &tree.read(&format!("{PAGE}/chapter.lock")));

    // See it work: one chart per seed, the default shown, the others hidden until JS.
    let see = section(&html, "see-it-work");
    assert_eq!(
        see.matches("<svg").count(),
        9,
        "three charts (a wide and a narrow layout each) and three small multiples"
    );
    assert!(see.contains(r#"<div class="seed-view" data-seed="0">"#), "{see}");
    assert!(see.contains(r#"<div class="seed-view" data-seed="1" hidden>"#), "{see}");
    assert!(see.contains(r#"<fieldset class="seed-picker" hidden>"#), "no dead control without JS");
    assert!(see.contains(">selected</text>"));
    assert!(see.contains(">regressing</text>"));
    // Each seed's caption says its own facts; one y scale for every chart.
    assert!(
        see.contains(
            r#"<span class="seed-caption" data-seed="1" hidden>Recovery chart for seed 1:"#
        ),
        "{see}"
    );
    // The readout of seed 0, from the record: BC 10/200, DAgger 2 selected on validation,
    // DAgger 3 best on test (the winner's curse the readout warns about).
    for text in [
        "BC succeeds on 10 of 200 test episodes: 5.0%, 95% CI [2.7%, 9.0%]",
        "The round selected on validation, DAgger 2, succeeds on 62 of",
        "Its gain over BC is +26.0 points",
        "which excludes 0: the recovery is significant",
        "would have picked DAgger 3 and claimed\n      35.5%",
        "significant on 3 of\n  3 measured seeds",
    ] {
        assert!(see.contains(text), "readout lacks `{text}`:\n{see}");
    }
    assert!(
        see.contains("Seed 0: peak DAgger 3, 35.5%")
            && see.contains("Seed 1: peak DAgger 4, 33.0%")
    );

    // The poster is inlined as it is committed.
    let poster = tree.read(&format!("{PAGE}/demo/poster.svg"));
    assert!(section(&html, "the-task").contains(poster.trim()));

    // The wall-clock table: this chapter's tiers only, the pending one said to be so.
    let wall = section(&html, "wall-clock");
    assert!(wall.contains("<th scope=\"row\">x86_64-2core</th><td>31.50 min</td>"), "{wall}");
    assert!(wall.contains("aarch64-8core</th><td colspan=\"4\">not yet measured</td>"), "{wall}");
    assert!(!wall.contains("12.0 min"), "another chapter's row leaked: {wall}");
    assert!(wall.contains("fixture: written by hand for the page tests"), "the run-it command");

    // The measured round table is the artifact's own printout format.
    let rounds = section(&html, "rounds");
    assert!(
        rounds.contains(
            "BC            10/200    5.0%  [0.027, 0.090]     12/200     12/200      5123\n"
        ),
        "{rounds}"
    );
    assert!(rounds.contains("best on validation: DAgger 2 vs BC: +0.260"), "{rounds}");

    // The colophon: full record provenance and the gate line.
    let colophon = &html[html.find("class=\"colophon\"").unwrap()..];
    let record = tree.read(&format!("{PAGE}/measured/seed1.json"));
    let record: serde_json::Value = serde_json::from_str(&record).unwrap();
    let fingerprint = record["provenance"]["code"]["fingerprint"].as_str().unwrap();
    assert!(colophon.contains(fingerprint), "seed 1's code fingerprint");
    assert!(colophon.contains("measured 2026-01-02 at commit"), "{colophon}");
    assert!(colophon.contains("on Fixture CPU @ 2.0GHz (2 cores) with rustc 1.85.0 (fixture)"));
    assert!(colophon.contains("re-checks all of it on every\n  pull request"), "{colophon}");
}

#[test]
fn exercises_hide_their_answer_behind_a_prediction() {
    let tree = Tree::fixture("page");
    let html = render_page(&tree, "ch-page");
    let practice = section(&html, "practice");
    assert_eq!(practice.matches("<article class=\"exercise\"").count(), 2);
    assert_eq!(
        practice.matches("<details class=\"answer\">").count(),
        2,
        "answers work without JS"
    );
    assert_eq!(practice.matches("<form class=\"prediction\" hidden").count(), 2, "forms need JS");
    assert!(practice.contains("data-verdict=\"recovers\""));
    assert!(practice.contains("cargo test --release -p ch-page --test ex1_predict -- --ignored"));
    assert!(practice.contains("<code>bc_rate_max = 0.1</code>"), "thresholds from meta.yaml");
    // ex2's answer from the records: peaks differ between seeds, seed 0 is not monotonic.
    assert!(practice.contains("The peak moves between seeds"), "{practice}");
    assert!(
        practice.contains(
            "<tr><th scope=\"row\">0</th><td>DAgger 3</td><td>no</td><td>+6.5 points</td></tr>"
        ),
        "{practice}"
    );
    // Markup in exercise text is shown as text.
    tree.edit(
        &format!("{PAGE}/exercises/exercises.yaml"),
        "Tell a real recovery",
        "<b>Tell</b> a real recovery",
    );
    let html = render_page(&tree, "ch-page");
    assert!(!html.contains("<b>Tell</b>"));
}

#[test]
fn the_chapters_sections_are_styled_and_scripted_by_its_own_assets() {
    let tree = Tree::fixture("page");
    let html = render_page(&tree, "ch-page");
    assert!(html.contains(r#"<link rel="stylesheet" href="assets/chapter.css">"#), "{html}");
    assert!(html.contains(r#"<script src="assets/chapter.js" defer></script>"#), "{html}");
    // The tool's files cover what the tool renders; the markup only the chapter's
    // templates write is styled and wired by the chapter's own.
    let (tool_css, tool_js) =
        (tree.read("site/ch-page/style.css"), tree.read("site/ch-page/chapter.js"));
    let own_css = tree.read("site/ch-page/assets/chapter.css");
    let own_js = tree.read("site/ch-page/assets/chapter.js");
    for class in [".recovery", ".seed-picker", ".small-multiples", ".exercise", ".prediction"] {
        assert!(own_css.contains(class), "the chapter's stylesheet lacks `{class}`");
        assert!(!tool_css.contains(class), "the tool's style.css styles `{class}`");
    }
    for selector in ["figure.recovery", "article.exercise"] {
        assert!(own_js.contains(selector), "the chapter's script lacks `{selector}`");
        assert!(!tool_js.contains(selector), "the tool's chapter.js wires `{selector}`");
    }
    assert!(
        tool_css.contains(".panel") && tool_js.contains("figure.panel"),
        "the tool keeps its own"
    );
}

#[test]
fn rendering_the_page_twice_is_byte_identical() {
    let tree = Tree::fixture("page");
    let first = render_page(&tree, "ch-page");
    let second = render_page(&tree, "ch-page");
    assert_eq!(first, second);
}

#[test]
fn a_chapter_without_records_renders_and_says_so() {
    let tree = Tree::fixture("page");
    for seed in 0..3 {
        std::fs::remove_file(tree.path(&format!("{PAGE}/measured/seed{seed}.json"))).unwrap();
    }
    // Not measured at all: no way to measure it, no ledger rows (either would make it a
    // measured chapter, whose records are missing).
    let meta = tree.read(&format!("{PAGE}/meta.yaml"));
    let meta: Vec<&str> = meta
        .lines()
        .filter(|l| !l.starts_with("measure:") && !l.starts_with("  command:"))
        .collect();
    tree.write(&format!("{PAGE}/meta.yaml"), meta.join("\n") + "\n");
    let ledger = tree.read("chapter/wallclock.csv");
    let rows: Vec<&str> = ledger.lines().filter(|l| !l.starts_with("ch-page,")).collect();
    tree.write("chapter/wallclock.csv", rows.join("\n") + "\n");
    let html = render_page(&tree, "ch-page");
    assert!(section(&html, "see-it-work").contains("No measured records yet"), "{html}");
    assert!(section(&html, "rounds").contains("No measured rounds yet"));
    assert!(
        section(&html, "practice").contains("appears once the\n      chapter has measured records")
    );
    assert!(!html.contains("<svg class=\"chart"), "no chart without data");
    assert!(html.contains("cargo xtask measure"));
}

#[test]
fn unusable_inputs_fail_naming_the_file_and_the_fix() {
    // (file, from, to, what stderr mentions): every input of the page is the gate's, so
    // each problem is a finding (exit 1) that `check` reports too.
    let cases: [(&str, &str, &str, &[&str]); 5] = [
        (
            "measured/seed1.json",
            "\"best_on_val\": 3",
            "\"best_on_val\": 9",
            &["chapter/ch-page/templates/see_it_work.html", "prose-template", "sel.label"],
        ),
        (
            "measured/seed2.json",
            "\"chapter\": \"ch-page\"",
            "\"chapter\": \"ch-other\"",
            &["seed2.json", "for chapter `ch-other`"],
        ),
        (
            "demo/poster.svg",
            "</svg>",
            "",
            &["task.html", "inline_svg", "demo/poster.svg", "well-formed"],
        ),
        (
            "exercises/exercises.yaml",
            "id: ex2_investigate",
            "id: ex3_nothing",
            &["practice.html", "chapter_file", "exercises/ex3_nothing.rs"],
        ),
        (
            "../wallclock.csv",
            "ch-page,aarch64-8core,,,,,PENDING",
            "ch-page,aarch64-8core,,,,,LATER",
            &["chapter/wallclock.csv:4:", "LATER"],
        ),
    ];
    for (file, from, to, mentions) in cases {
        let tree = Tree::fixture("page");
        tree.edit(&format!("{PAGE}/{file}"), from, to);
        let out = tree.render(&[]);
        assert_eq!(out.code, 1, "{file}: {out:?}");
        for m in mentions {
            assert!(out.stderr.contains(m), "{file}: stderr should mention `{m}`: {}", out.stderr);
        }
        assert!(!tree.path("site/ch-page/index.html").exists(), "{file}: nothing is written");
        let check = tree.gate(&[]);
        let said = format!("{}{}", check.stdout, check.stderr);
        assert_eq!(check.code, 1, "{file}: {check:?}");
        assert!(said.contains(mentions[0]), "{file}: the gate reports it too: {said}");
    }
}

#[test]
fn the_real_chapter_renders_complete() {
    // Records made from the page fixture's metrics when the chapter has none yet.
    let (tree, _) = Tree::real_chapter();
    let root = tree.root();
    let out_dir = root.join("site");
    let out = run(
        XTASK,
        &["render-chapter", "--root", root.to_str().unwrap(), "--out", out_dir.to_str().unwrap()],
        root,
    );
    assert_eq!(out.code, 0, "{out:?}");
    let html = std::fs::read_to_string(out_dir.join("ch4.2-corrections/index.html"))
        .unwrap()
        .replace("&#x2F;", "/");
    let lock =
        std::fs::read_to_string(root.join("chapter/ch4.2_corrections/chapter.lock")).unwrap();
    assert_complete(&html, &lock);
    let again = run(
        XTASK,
        &["render-chapter", "--root", root.to_str().unwrap(), "--out", out_dir.to_str().unwrap()],
        root,
    );
    assert_eq!(again.code, 0, "{again:?}");
    let second = std::fs::read_to_string(out_dir.join("ch4.2-corrections/index.html")).unwrap();
    assert_eq!(html, second.replace("&#x2F;", "/"), "rendering twice gives the same bytes");
    assert!(html.contains("<h1>Corrections: Human-in-the-Loop Data</h1>"));
    assert!(section(&html, "practice").contains("--test ex1_predict -- --ignored"));
    assert!(section(&html, "see-it-work").contains(">selected</text>"));
    let poster = root.join("chapter/ch4.2_corrections/demo/poster.svg");
    if poster.exists() {
        let svg = std::fs::read_to_string(poster).unwrap();
        assert!(section(&html, "the-task").contains(svg.trim()), "the poster is inlined");
    }
}
