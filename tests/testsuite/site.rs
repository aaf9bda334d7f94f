//! The course as one site (`tests/fixtures/site`: five Python chapters in two parts, an
//! image under `assets/`, formulas, links between chapters with anchors and a fenced
//! Python block): the index, prev/next, headings, links, assets and math, and each
//! problem's finding.

use crate::support::*;

const ORDER: [&str; 5] =
    ["count-intro", "count-loops", "count-rates", "count-sums", "count-review"];
const INTRO: &str = "chapter/01-intro/prose/chapter.md";
const RATES: &str = "chapter/03-rates/prose/chapter.md";
const COURSE: &str = "chapter/course.yaml";

fn site() -> Tree {
    Tree::fixture("site")
}

fn rendered(tree: &Tree) {
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
}

/// The `href` of the first `<a class="CLASS"` of `html`.
fn href_of(html: &str, class: &str) -> Option<String> {
    let at = html.find(&format!("class=\"{class}\""))?;
    let tag = &html[at..at + html[at..].find('>')?];
    let href = &tag[tag.find("href=\"")? + 6..];
    Some(href[..href.find('"')?].replace("&#x2F;", "/"))
}

#[test]
fn the_index_lists_every_chapter_in_course_order_with_its_parts() {
    let tree = site();
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
    assert!(gate.stdout.contains("checked 5 chapters: no drift"), "{}", gate.stdout);
    rendered(&tree);
    let index = tree.read("site/index.html");
    assert!(index.contains("<title>Counting things</title>"), "{index}");
    let at = |needle: &str| index.find(needle).unwrap_or_else(|| panic!("{needle}: {index}"));
    let positions: Vec<usize> =
        ORDER.iter().map(|id| at(&format!("href=\"{id}/index.html\""))).collect();
    assert!(positions.windows(2).all(|w| w[0] < w[1]), "course order: {positions:?}");
    assert!(at("<h2>Basics</h2>") < positions[0]);
    assert!(positions[1] < at("<h2>Going further</h2>"));
    assert!(at("<h2>Going further</h2>") < positions[2]);
    assert!(index.contains("Counting with loops"));
    assert!(index.contains("From counts to proportions"), "a subtitle");
    assert_eq!(index.matches("2 objectives").count(), 5);
    assert!(tree.path("site/style.css").is_file());
}

#[test]
fn prev_and_next_chain_every_page_and_each_links_the_index() {
    let tree = site();
    rendered(&tree);
    for (i, id) in ORDER.iter().enumerate() {
        let html = tree.read(&format!("site/{id}/index.html"));
        assert_eq!(href_of(&html, "course-nav-index").as_deref(), Some("../index.html"), "{id}");
        let prev = i.checked_sub(1).map(|p| format!("../{}/index.html", ORDER[p]));
        let next = ORDER.get(i + 1).map(|n| format!("../{n}/index.html"));
        assert_eq!(href_of(&html, "course-nav-prev"), prev, "{id}'s previous");
        assert_eq!(href_of(&html, "course-nav-next"), next, "{id}'s next");
    }
}

/// Every `href="..."` inside the first element of `html` that starts with `open`, up to
/// `close`.
fn hrefs_in(html: &str, open: &str, close: &str) -> Vec<String> {
    let at = html.find(open).unwrap_or_else(|| panic!("{open}: {html}"));
    let block = &html[at..at + html[at..].find(close).expect("closed")];
    block
        .split("href=\"")
        .skip(1)
        .map(|rest| rest[..rest.find('"').unwrap()].replace("&#x2F;", "/"))
        .collect()
}

#[test]
fn every_page_has_a_sidebar_of_the_course_whose_links_resolve_and_a_breadcrumb() {
    let tree = site();
    rendered(&tree);
    for (i, id) in ORDER.iter().enumerate() {
        let html = tree.read(&format!("site/{id}/index.html"));
        let links = hrefs_in(&html, "<nav class=\"sidebar\"", "</nav>");
        let mut expected = vec!["../index.html".to_string()];
        expected.extend(ORDER.iter().map(|o| format!("../{o}/index.html")));
        expected.push("../print.html".to_string());
        assert_eq!(links, expected, "{id}'s sidebar");
        for link in &links {
            let target = tree.path(&format!("site/{id}")).join(link);
            assert!(target.is_file(), "{id}: {link} does not resolve");
        }
        let current = format!(
            "<a href=\"../{id}/index.html\" aria-current=\"page\"><span class=\"sidebar-number\">{}</span>",
            i + 1
        );
        assert_eq!(html.matches("aria-current=\"page\"><span").count(), 1, "{id}");
        assert!(html.contains(&current), "{id} is marked in its sidebar: {html}");
        assert!(html.contains("<p class=\"sidebar-part\">Basics</p>"), "{id}");
        let part = if i < 2 { "Basics" } else { "Going further" };
        let crumbs = hrefs_in(&html, "<nav class=\"breadcrumb\"", "</nav>");
        assert_eq!(crumbs, ["../index.html", "index.html"], "{id}");
        assert!(html.contains(&format!("<li>{part}</li>")), "{id}'s part in the breadcrumb");
        assert!(html.contains(&format!("<span class=\"chapter-id\">Chapter {}</span>", i + 1)));
        assert!(!html.contains(&format!("Chapter {id}")), "{id}: the slug is not the kicker");
    }
    let index = tree.read("site/index.html");
    assert!(
        index.contains(
            "<span class=\"chapter-number\">3</span> <span class=\"chapter-title\">Rates</span>"
        ),
        "{index}"
    );
}

#[test]
fn the_stylesheet_has_both_colour_schemes_and_every_page_the_script_of_the_toggle() {
    let tree = site();
    rendered(&tree);
    let css = tree.read("site/count-intro/style.css");
    assert!(css
        .contains("@media (prefers-color-scheme: dark) {\n  :root:not([data-theme=\"light\"]) {"));
    assert!(css.contains(":root[data-theme=\"dark\"] {"), "the toggle's dark scheme");
    assert!(css.contains("@layer code-light, code-dark;"), "code colours of both schemes");
    assert!(css.contains(":root[data-theme=\"dark\"] .hl-comment"), "dark code colours");
    assert!(!css.contains("background-color: #ffffff"), "the code's background is the page's");
    assert_eq!(css, tree.read("site/style.css"), "one stylesheet for the site");
    assert!(tree.read("site/index.html").contains("<script src=\"chapter.js\" defer></script>"));
    assert!(tree.read("site/chapter.js").contains("chapterkit-theme"));
}

#[test]
fn a_404_page_and_with_a_base_url_a_sitemap() {
    let tree = site();
    rendered(&tree);
    let sitemap = tree.read("site/sitemap.xml");
    let mut expected = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<urlset xmlns=\"http://www.sitemaps.org/schemas/sitemap/0.9\">\n  <url><loc>https://counting.example.org/index.html</loc></url>\n");
    for id in ORDER {
        expected.push_str(&format!(
            "  <url><loc>https://counting.example.org/{id}/index.html</loc></url>\n"
        ));
    }
    expected.push_str("</urlset>\n");
    assert_eq!(sitemap, expected);
    let not_found = tree.read("site/404.html");
    assert!(not_found.contains("<title>Page not found · Counting things</title>"), "{not_found}");
    assert!(
        not_found.contains("<link rel=\"stylesheet\" href=\"&#x2F;style.css\">"),
        "{not_found}"
    );
    for id in ORDER {
        assert!(
            not_found.contains(&format!("href=\"&#x2F;{id}/index.html\"")),
            "{id}: {not_found}"
        );
    }
    // Without a base URL: no sitemap (an earlier one is removed), and links from the root.
    tree.edit(COURSE, "base_url: https://counting.example.org/\n", "");
    rendered(&tree);
    assert!(!tree.path("site/sitemap.xml").exists());
    let not_found = tree.read("site/404.html");
    assert!(not_found.contains("<link rel=\"stylesheet\" href=\"style.css\">"), "{not_found}");
    assert!(not_found.contains("href=\"count-intro/index.html\""), "{not_found}");
}

#[test]
fn headings_links_assets_math_and_fenced_code_render() {
    let tree = site();
    rendered(&tree);
    let intro = tree.read("site/count-intro/index.html");
    assert!(intro.contains("<h3 id=\"a-first-example\">"), "h3 gets a slug");
    assert!(intro.contains("<a href=\"#a-first-example\">A first example</a>"), "and a toc entry");
    assert!(intro.contains("href=\"../count-rates/index.html#from-counts-to-rates\""), "@/ link");
    assert!(intro.contains("<img src=\"assets/boxes.svg\""));
    assert_eq!(
        std::fs::read(tree.path("site/count-intro/assets/boxes.svg")).unwrap(),
        std::fs::read(tree.path("chapter/01-intro/assets/boxes.svg")).unwrap(),
        "the asset is copied next to the page"
    );
    let python = &intro[intro.find("<code class=\"language-python\">").expect("highlighted")..];
    assert!(python[..python.find("</pre>").unwrap()].contains("<span class=\"hl-"), "{python}");
    let rates = tree.read("site/count-rates/index.html");
    assert!(rates.contains("<math display=\"inline\"><mi>p</mi><mo>=</mo>"), "{rates}");
    assert!(rates.contains("<math display=\"block\">") && rates.contains("<mfrac>"), "{rates}");
    assert!(!rates.contains("$p"), "no raw TeX left");
    let review = tree.read("site/count-review/index.html");
    assert!(review.contains("href=\"https://docs.python.org/3/\""), "http links are left alone");
    // The search: every heading of every chapter, in course order, and the script.
    let search = tree.read("site/search-index.js");
    assert!(search.starts_with("window.CHAPTERKIT_SEARCH = ["), "{search}");
    // Each heading with the text under it (the section's words, not its code or formulas'
    // TeX), the chapter with its subtitle and objectives, its colophon with its regions.
    let entry = r#"{"c":"Rates","t":"From counts to rates","u":"count-rates/index.html#from-counts-to-rates","x":"A rate is a count over a total:"#;
    assert!(search.contains(entry), "{search}");
    let chapter = r#"{"c":"Rates","t":"Rates","u":"count-rates/index.html","x":"From counts to proportions Read one region of count-rates.py. Run it."}"#;
    assert!(search.contains(chapter), "{search}");
    let colophon = r#"{"c":"Rates","t":"Colophon","u":"count-rates/index.html#colophon-title","x":"Every region of the code this chapter shows, with its fingerprint. count-rates.py: #count."}"#;
    assert!(search.contains(colophon), "{search}");
    assert!(!search.contains("def count"), "no code in the index");
    assert!(search.find("count-intro/").unwrap() < search.find("count-review/").unwrap());
    assert!(tree.path("site/search.js").is_file());
    assert!(review.contains("<script src=\"../search.js\""));
}

#[test]
fn rendering_the_site_twice_gives_the_same_bytes() {
    let tree = site();
    rendered(&tree);
    let first = snapshot_dir(&tree.path("site"));
    // A stale file in an assets copy does not survive the next render.
    tree.write("site/count-intro/assets/stale.txt", "old");
    rendered(&tree);
    assert_eq!(first, snapshot_dir(&tree.path("site")));
}

fn snapshot_dir(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let rel = path.strip_prefix(dir).unwrap().display().to_string();
                out.push((rel, std::fs::read(&path).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// A chapter template's links are checked like the prose's, at the template's line; its
/// own element ids are places a link may name.
#[test]
fn a_sections_links_are_checked_at_the_template() {
    let tree = site();
    let template = "chapter/02-loops/templates/aside.html";
    tree.write(
        template,
        "<aside id=\"aside\">\n<p>See <a href=\"#aside\">this</a> and\n<a href=\"@/count-sum\">the sums</a>.</p>\n</aside>\n",
    );
    let prose = "chapter/02-loops/prose/chapter.md";
    tree.write(prose, tree.read(prose) + "\n{{ section(name=\"aside.html\") }}\n");
    assert_one(&tree, "link-broken", template, 3, &["@/count-sum", "count-sums"]);
    tree.edit(template, "@/count-sum\"", "@/count-sums\"");
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
}

#[test]
fn a_broken_link_names_the_slugs_or_ids_that_exist() {
    let tree = site();
    tree.edit(INTRO, "@/count-rates#from-counts-to-rates", "@/count-rates#to-rates");
    let line = tree.line_of(INTRO, "#to-rates");
    let message = assert_one(
        &tree,
        "link-broken",
        INTRO,
        line,
        &["@/count-rates#to-rates", "from-counts-to-rates"],
    );
    assert!(message.contains("count-rates"), "{message}");
    let out = tree.render(&[]);
    assert_eq!(out.code, 1, "rendering refuses the chapter: {out:?}");
    assert!(!tree.path("site/count-intro/index.html").exists());

    let tree = site();
    tree.edit(INTRO, "[loops](@/count-loops)", "[loops](@/count-loop)");
    let line = tree.line_of(INTRO, "@/count-loop)");
    assert_one(&tree, "link-broken", INTRO, line, &["count-loop", "count-loops, count-rates"]);

    let tree = site();
    tree.edit("chapter/02-loops/prose/chapter.md", "../count-sums/index.html", "../ch9/index.html");
    let line = tree.line_of("chapter/02-loops/prose/chapter.md", "../ch9/");
    assert_one(&tree, "link-broken", "chapter/02-loops/prose/chapter.md", line, &["ch9"]);

    let tree = site();
    tree.edit("chapter/02-loops/prose/chapter.md", "@/count-intro#what-we-count", "#nowhere");
    let line = tree.line_of("chapter/02-loops/prose/chapter.md", "#nowhere");
    assert_one(
        &tree,
        "link-broken",
        "chapter/02-loops/prose/chapter.md",
        line,
        &["#nowhere", "loops"],
    );
}

#[test]
fn a_missing_asset_is_a_finding_at_the_image() {
    let tree = site();
    std::fs::remove_file(tree.path("chapter/01-intro/assets/boxes.svg")).unwrap();
    let line = tree.line_of(INTRO, "assets/boxes.svg");
    assert_one(&tree, "asset-missing", INTRO, line, &["chapter/01-intro/assets/boxes.svg"]);

    let tree = site();
    tree.edit(INTRO, "(assets/boxes.svg)", "(boxes.svg)");
    let line = tree.line_of(INTRO, "(boxes.svg)");
    assert_one(&tree, "link-broken", INTRO, line, &["chapter/01-intro/assets", "assets/boxes.svg"]);
}

#[test]
fn a_malformed_formula_is_a_finding_at_its_line() {
    let tree = site();
    tree.edit(RATES, "\\frac{n - k}{n}", "\\farc{n - k}{n}");
    let line = tree.line_of(RATES, "\\farc");
    assert_one(&tree, "math-invalid", RATES, line, &["\\farc{n - k}{n}"]);
    assert_eq!(tree.render(&["count-rates"]).code, 1);
}

#[test]
fn the_course_file_lists_each_chapter_once() {
    let tree = site();
    tree.edit(COURSE, "[count-intro, count-loops]", "[count-intro]");
    let line = tree.line_of(COURSE, "parts:");
    assert_one(&tree, "course-chapter-missing", COURSE, line, &["count-loops", "chapter/02-loops"]);

    let tree = site();
    tree.edit(COURSE, "[count-intro, count-loops]", "[count-intro, count-loops, count-intro]");
    let line = tree.line_of(COURSE, "count-intro, count-loops, count-intro");
    assert_one(&tree, "course-id-duplicate", COURSE, line, &["count-intro"]);

    let tree = site();
    tree.edit(COURSE, "count-review]", "count-review, count-extra]");
    let line = tree.line_of(COURSE, "count-extra");
    let message = assert_one(&tree, "course-id-unknown", COURSE, line, &["count-extra"]);
    assert!(message.contains("count-review"), "names the ids that exist: {message}");
    let out = tree.render(&[]);
    assert_eq!(out.code, 1, "{out:?}");
    assert!(!tree.path("site/index.html").exists(), "no index from a broken outline");
}

#[test]
fn without_parts_the_chapters_follow_their_directories() {
    let tree = site();
    tree.write(COURSE, "title: Counting things\n");
    // Directory order (01-intro, 02-loops, ...) is the course order here too.
    rendered(&tree);
    let index = tree.read("site/index.html");
    assert!(!index.contains("<h2>Basics</h2>"));
    let positions: Vec<usize> =
        ORDER.iter().map(|id| index.find(&format!("href=\"{id}/index.html\"")).unwrap()).collect();
    assert!(positions.windows(2).all(|w| w[0] < w[1]), "{positions:?}");
    std::fs::remove_file(tree.path(COURSE)).unwrap();
    rendered(&tree);
    assert!(tree.read("site/index.html").contains("<title>Chapters</title>"));
}

fn new_chapter(tree: &Tree, args: &[&str]) -> Output {
    let root = tree.root().to_str().unwrap().to_string();
    let mut all = vec!["new", "--root", root.as_str()];
    all.extend_from_slice(args);
    run(XTASK, &all, tree.root())
}

#[test]
fn a_new_chapter_renders_passes_the_gate_and_joins_the_last_part() {
    let tree = site();
    let out = new_chapter(&tree, &["06-products", "--id", "count-products", "--title", "Products"]);
    assert_eq!(out.code, 0, "{out:?}");
    let meta = tree.read("chapter/06-products/meta.yaml");
    assert!(meta.contains("id: count-products") && meta.contains("title: \"Products\""), "{meta}");
    assert!(tree.read(COURSE).contains("[count-rates, count-sums, count-review, count-products]"));
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
    assert!(gate.stdout.contains("checked 6 chapters: no drift"), "{}", gate.stdout);
    rendered(&tree);
    let review = tree.read("site/count-review/index.html");
    assert_eq!(
        href_of(&review, "course-nav-next").as_deref(),
        Some("../count-products/index.html")
    );
    assert!(tree.read("site/count-products/index.html").contains("class=\"panel\""));

    // A taken directory or id writes nothing.
    let course = tree.read(COURSE);
    let again = new_chapter(&tree, &["06-products"]);
    assert_eq!(again.code, 2, "{again:?}");
    assert!(again.stderr.contains("already exists"), "{}", again.stderr);
    let taken = new_chapter(&tree, &["07-other", "--id", "count-intro"]);
    assert_eq!(taken.code, 2, "{taken:?}");
    assert!(taken.stderr.contains("already used by chapter/01-intro"), "{}", taken.stderr);
    assert!(!tree.path("chapter/07-other").exists());
    assert_eq!(tree.read(COURSE), course);
}

#[test]
fn a_new_chapter_in_a_course_without_a_course_file() {
    let tree = Tree::empty();
    let out = new_chapter(&tree, &["01-first-steps"]);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(tree.read("chapter/01-first-steps/meta.yaml").contains("title: \"First steps\""));
    assert!(!tree.path(COURSE).exists());
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
    rendered(&tree);
    assert!(tree.read("site/index.html").contains("href=\"01-first-steps/index.html\""));
}

/// A heading's id comes from the one pass that renders the page, so the gate checks a link
/// against the id the page really has, even for a heading whose text is a formula.
#[test]
fn a_link_to_a_heading_with_a_formula_uses_the_pages_id() {
    let tree = site();
    append(&tree, RATES, "\n## The share $\\frac{k}{n}$\n\nSee [the share](#the-share-kn).\n");
    let gate = tree.gate(&[]);
    assert_eq!(gate.code, 0, "the gate knows the page's id: {gate:?}");
    rendered(&tree);
    let html = tree.read("site/count-rates/index.html");
    assert!(html.contains("<h2 id=\"the-share-kn\">The share <math"), "{html}");
    assert!(html.contains("href=\"#the-share-kn\""), "{html}");
    // The formula's LaTeX is not the id: a link to it is broken, and says what exists.
    tree.edit(RATES, "(#the-share-kn)", "(#the-share-frac-k-n)");
    let line = tree.line_of(RATES, "#the-share-frac-k-n");
    assert_one(&tree, "link-broken", RATES, line, &["the-share-kn"]);
}

#[test]
fn the_course_on_one_page_holds_every_chapter_in_order() {
    let tree = site();
    rendered(&tree);
    let print = tree.read("site/print.html");
    let mut from = 0;
    for id in ORDER {
        let tag = format!("<article class=\"print-chapter\" id=\"{id}\"");
        let at = print[from..].find(&tag).unwrap_or_else(|| panic!("{id} in order: {print}"));
        from += at + tag.len();
    }
    assert_eq!(print.matches("<article class=\"print-chapter\"").count(), ORDER.len());
    // The chapters' anchors are scoped, their images from the root, no scripts.
    assert!(print.contains("id=\"count-rates--from-counts-to-rates\""), "{print}");
    assert!(print.contains("href=\"#count-rates--from-counts-to-rates\""), "{print}");
    assert!(print.contains("src=\"count-intro/assets/"), "{print}");
    assert!(!print.contains("<script"), "{print}");
    assert!(tree.read("site/index.html").contains("href=\"print.html\""));
    assert!(tree.read("site/count-loops/index.html").contains("href=\"../print.html\""));
    rendered(&tree);
    assert_eq!(tree.read("site/print.html"), print, "the same course gives the same bytes");
    // Rendering one chapter leaves the page of the whole course as it was.
    tree.edit(INTRO, "Counting is the first thing", "Counting is the very first thing");
    let out = tree.render(&["count-intro"]);
    assert_eq!(out.code, 0, "{out:?}");
    assert_eq!(tree.read("site/print.html"), print);
    rendered(&tree);
    assert!(tree.read("site/print.html").contains("Counting is the very first thing"));
}
