//! `xtask render-chapter`: the page, its escaping, determinism, and the lock it writes.

use crate::support::{Tree, CH};

fn page(tree: &Tree) -> String {
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    tree.read("site/ch-demo/index.html")
}

#[test]
fn script_and_comment_in_a_region_render_as_text() {
    let tree = Tree::fixture("basic");
    let html = page(&tree);
    assert!(html.contains("&lt;/script&gt;&lt;script&gt;alert(1)&lt;/script&gt;"), "{html}");
    assert!(html.contains("&lt;!-- not a comment --&gt; &amp; done"), "{html}");
    assert!(!html.contains("<script>alert"), "raw markup leaked");
    assert!(!html.contains("<!-- not a comment"), "raw comment leaked");
    // The only script elements are the page's own and the course's search.
    assert_eq!(html.matches("<script").count(), 3, "{html}");
    assert!(html.contains(r#"<script src="chapter.js" defer></script>"#));
    assert!(html.contains(r#"<script src="../search-index.js" defer></script>"#));
    assert!(html.contains(r#"<script src="../search.js" data-search-root="../" defer></script>"#));
}

#[test]
fn panels_show_file_region_and_fingerprint() {
    let tree = Tree::fixture("basic");
    let html = page(&tree);
    let lock = tree.read(&format!("{CH}/chapter.lock"));
    let setup = lock
        .lines()
        .find_map(|l| l.trim().strip_prefix("setup: "))
        .expect("setup in lock")
        .to_string();
    assert!(html.contains(&format!(r#"data-sha256="{setup}""#)), "{html}");
    assert!(html.contains(&format!(r#"title="sha256:{setup}""#)), "{html}");
    assert!(html.contains(&format!(">sha256:{}…<", &setup[..10])), "{html}");
    assert!(html.contains(r#"<span class="panel-region">#setup</span>"#), "{html}");
    assert!(html.contains(r#"<span class="panel-file">demo.rs</span>"#), "{html}");
    // Four directives, four panels; the copy button is added by chapter.js, not the HTML.
    assert_eq!(html.matches(r#"<figure class="panel""#).count(), 4);
    assert!(!html.contains("<button"), "the page must be complete without JS");
    assert!(tree.read("site/ch-demo/chapter.js").contains("navigator.clipboard"));
}

#[test]
fn header_and_colophon() {
    let tree = Tree::fixture("basic");
    let html = page(&tree);
    assert!(html.starts_with("<!DOCTYPE html>\n<html lang=\"en\">"));
    for text in [
        "<h1>A demo chapter</h1>",
        "Regions, panels and a lock",
        "Fixture course",
        "Phase 0: tooling",
        // Numbered by its place in the course: its id (`ch-demo`) carries no number.
        "<span class=\"chapter-id\">Chapter 1</span>",
        "<title>1 · A demo chapter · Fixture course</title>",
        "<code>demo.rs</code>",
        "By the end you can",
        "<li>read a region of real code on the page</li>",
    ] {
        assert!(html.contains(text), "header should contain {text}");
    }
    // The colophon lists every region, shown or not, with its full fingerprint.
    let colophon = &html[html.find("class=\"colophon\"").unwrap()..];
    let lock = tree.read(&format!("{CH}/chapter.lock"));
    for line in lock.lines().filter(|l| l.starts_with("    ")) {
        let (region, hash) = line.trim().split_once(": ").unwrap();
        assert!(colophon.contains(&format!("<code>#{region}</code>")), "{region} missing");
        assert!(colophon.contains(hash), "{region}'s hash missing");
    }
    assert!(colophon.contains("not shown"), "`unshown` is not shown");
    // Prose bindings were rendered from meta.
    assert!(html.contains("The chapter ch-demo starts"), "{html}");
    assert!(html.contains("default seed is 0."), "{html}");
    // Code in the prose is not a template, and a fenced block with a language is
    // highlighted as the panels are.
    let block = &html[html.find("<code class=\"language-rust\">").expect("a highlighted block")..];
    let block = &block[..block.find("</pre>").unwrap()];
    assert!(block.contains("<span class=\"hl-"), "{block}");
    let text: String =
        block.split('<').map(|part| part.split_once('>').map_or(part, |p| p.1)).collect();
    assert!(text.contains("println!(&quot;{{}}&quot;, x); // {% not a tag %}"), "{text}");
}

#[test]
fn page_has_no_external_resources() {
    let tree = Tree::fixture("basic");
    let html = page(&tree);
    let css = tree.read("site/ch-demo/style.css");
    for text in [&html, &css] {
        assert!(!text.contains("http://") && !text.contains("https://"), "external URL found");
    }
    assert!(css.contains("@media print"));
    assert!(css.contains(".hl-"), "syntax colours are in the stylesheet");
}

#[test]
fn rendering_twice_is_byte_identical() {
    let tree = Tree::fixture("basic");
    let first = page(&tree);
    let first_css = tree.read("site/ch-demo/style.css");
    let first_lock = tree.read(&format!("{CH}/chapter.lock"));
    let second = page(&tree);
    assert_eq!(first, second);
    assert_eq!(first_css, tree.read("site/ch-demo/style.css"));
    assert_eq!(first_lock, tree.read(&format!("{CH}/chapter.lock")));
    // The committed fixture lock is exactly what render writes.
    let committed = std::fs::read_to_string(
        crate::support::fixture_dir("basic").join("chapter/ch-demo/chapter.lock"),
    )
    .unwrap();
    assert_eq!(first_lock, committed);
}

#[test]
fn lock_is_written_atomically_with_a_header_and_sorted_keys() {
    let tree = Tree::fixture("basic");
    std::fs::remove_file(tree.path(&format!("{CH}/chapter.lock"))).unwrap();
    page(&tree);
    let lock = tree.read(&format!("{CH}/chapter.lock"));
    assert!(lock.starts_with("# Generated by `cargo xtask render-chapter`. Do not edit by hand."));
    let top: Vec<&str> = lock
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with(' '))
        .map(|l| l.split(':').next().unwrap())
        .collect();
    assert_eq!(top, vec!["chapter", "measured", "regions"]);
    let leftovers: Vec<_> = std::fs::read_dir(tree.path(CH))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn crlf_regions_hash_their_crlf_bytes() {
    let tree = Tree::fixture("basic");
    let helper = std::fs::read(tree.path("chapter/common/helper.py")).unwrap();
    assert!(helper.windows(2).any(|w| w == b"\r\n"), "the fixture must keep its CRLF lines");
    // Computed outside this code: `sed -n '3,4p' chapter/common/helper.py | sha256sum`.
    let expected = "6e0a8f5f73106a97f1e98b3c354c1081dfd8a06791dc006a37f4945751412646";
    page(&tree);
    let lock = tree.read(&format!("{CH}/chapter.lock"));
    assert!(lock.contains(&format!("crlf: {expected}")), "{lock}");
    // The same text with LF endings has another fingerprint, so converting the file drifts.
    let lf = String::from_utf8(helper).unwrap().replace("\r\n", "\n");
    tree.write("chapter/common/helper.py", lf);
    let (code, findings) = tree.findings();
    assert_eq!(code, 1);
    assert_eq!(findings[0]["code"], "region-changed", "{findings:#?}");
}

#[test]
fn render_refuses_a_chapter_with_problems_and_writes_nothing() {
    let tree = Tree::fixture("basic");
    std::fs::remove_file(tree.path(&format!("{CH}/chapter.lock"))).unwrap();
    tree.edit(&format!("{CH}/prose/chapter.md"), "demo.rs#loop", "demo.rs#nope");
    let out = tree.render(&[]);
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stderr.contains("include-unknown-region"), "{out:?}");
    assert!(out.stderr.contains("chapter/ch-demo/prose/chapter.md:"), "{out:?}");
    assert!(!tree.path("site/ch-demo/index.html").exists());
    assert!(!tree.path(&format!("{CH}/chapter.lock")).exists());
}

#[test]
fn render_by_id_renders_only_that_chapter() {
    let tree = Tree::fixture("basic");
    tree.add_copy_of_demo("ch-other");
    let out = tree.render(&["ch-other"]);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(tree.path("site/ch-other/index.html").exists());
    assert!(!tree.path("site/ch-demo/index.html").exists());
}

#[test]
fn a_chapters_own_stylesheet_and_script_are_linked_after_the_tools() {
    let tree = Tree::fixture("basic");
    // Without them the page links the tool's files only.
    let html = page(&tree);
    assert!(!html.contains("assets/"), "{html}");

    tree.write(&format!("{CH}/assets/chapter.css"), ".mine { color: #123456; }\n");
    tree.write(&format!("{CH}/assets/chapter.js"), "document.body.dataset.mine = \"yes\";\n");
    tree.write(&format!("{CH}/assets/other.js"), "// a file to download, not to run\n");
    let html = page(&tree);
    let head = &html[..html.find("</head>").unwrap()];
    assert!(
        head.contains(concat!(
            "<link rel=\"stylesheet\" href=\"style.css\">\n",
            "<link rel=\"stylesheet\" href=\"assets/chapter.css\">\n"
        )),
        "the chapter's stylesheet comes after the tool's: {head}"
    );
    assert!(
        html.contains(concat!(
            "<script src=\"chapter.js\" defer></script>\n",
            "<script src=\"assets/chapter.js\" defer></script>\n"
        )),
        "the chapter's script runs after the tool's: {html}"
    );
    assert!(!html.contains("other.js"), "only chapter.js is loaded: {html}");
    assert_eq!(tree.read("site/ch-demo/assets/chapter.css"), ".mine { color: #123456; }\n");
    assert!(tree.path("site/ch-demo/assets/other.js").is_file(), "other assets are copied");

    // One of them alone is linked alone, and the next render drops the other's link.
    std::fs::remove_file(tree.path(&format!("{CH}/assets/chapter.css"))).unwrap();
    let html = page(&tree);
    assert!(!html.contains("assets/chapter.css"), "{html}");
    assert!(html.contains("<script src=\"assets/chapter.js\" defer></script>"), "{html}");
    assert!(!tree.path("site/ch-demo/assets/chapter.css").exists());
}

#[cfg(unix)]
#[test]
fn a_symlinked_stylesheet_is_neither_copied_nor_linked() {
    let tree = Tree::fixture("basic");
    tree.write("elsewhere.css", "body { color: red; }\n");
    std::fs::create_dir_all(tree.path(&format!("{CH}/assets"))).unwrap();
    std::os::unix::fs::symlink(
        tree.path("elsewhere.css"),
        tree.path(&format!("{CH}/assets/chapter.css")),
    )
    .unwrap();
    let html = page(&tree);
    assert!(!html.contains("assets/chapter.css"), "a link to a file the site lacks: {html}");
    assert!(!tree.path("site/ch-demo/assets/chapter.css").exists());
}

#[test]
fn linked_files_are_written_beside_the_page_and_replaced_when_they_change() {
    let tree = Tree::fixture("basic");
    tree.write(&format!("{CH}/demo/big.js"), "globalThis.big = \"one\";\n");
    tree.write(&format!("{CH}/demo/w.bin"), "weights");
    tree.write(
        &format!("{CH}/templates/load.html"),
        concat!(
            "<div id=\"load\" data-module=\"{{ link_script(path=\"demo/big.js\") }}\"",
            " data-w=\"{{ link_base64(path=\"demo/w.bin\") }}\"",
            " data-none=\"{{ link_base64(path=\"demo/none.bin\", optional=true) }}\"></div>\n"
        ),
    );
    let prose = format!("{CH}/prose/chapter.md");
    tree.write(&prose, tree.read(&prose) + "\n{{ section(name=\"load.html\") }}\n");
    let html = page(&tree);
    let attr = |html: &str, name: &str| {
        let at = html.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        html[at..at + html[at..].find('"').unwrap()].replace("&#x2F;", "/")
    };
    let (module, weights) = (attr(&html, "data-module"), attr(&html, "data-w"));
    assert!(module.starts_with("files/big-") && module.ends_with(".js"), "{module}");
    assert_eq!(attr(&html, "data-none"), "");
    assert_eq!(tree.read(&format!("site/ch-demo/{module}")), "globalThis.big = \"one\";\n");
    let script = tree.read(&format!("site/ch-demo/{weights}"));
    assert!(script.contains(&format!("[\"{weights}\"] = \"d2VpZ2h0cw==\";")), "{script}");
    // The page holds the URLs, not the files.
    assert!(!html.contains("globalThis.big") && !html.contains("d2VpZ2h0cw"), "{html}");

    // Other bytes, another name; the old file goes.
    tree.write(&format!("{CH}/demo/big.js"), "globalThis.big = \"two\";\n");
    let html = page(&tree);
    let changed = attr(&html, "data-module");
    assert_ne!(changed, module);
    assert!(tree.path(&format!("site/ch-demo/{changed}")).is_file());
    assert!(!tree.path(&format!("site/ch-demo/{module}")).exists(), "a stale copy was left");
}
