//! How long rendering and checking a generated course takes, in the profile it is built
//! in: `cargo run -p chapterkit --example course_timing -- [CHAPTERS] [RUNS]` (the default
//! dev profile, as authors run `cargo xtask render-chapter`; add `--release` for the
//! other). Defaults: 200 chapters, 3 runs; prints each run and the medians, and the sizes
//! of the search index and the one-page course.
//!
//! Each chapter is Python: an artifact of seven regions of twenty lines (list
//! comprehensions, comments, numbers: dense for the highlighter), a prose page with a
//! heading per region and the include directives, and a course file with two parts.

use std::path::Path;
use std::time::Instant;

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

fn generate(root: &Path, n: usize) {
    let ids: Vec<String> = (0..n).map(|i| format!("c{i:03}")).collect();
    let half = n / 2;
    write(
        &root.join("chapter/course.yaml"),
        &format!(
            "title: Generated\nparts:\n  - title: One\n    chapters: [{}]\n  - title: Two\n    chapters: [{}]\n",
            ids[..half].join(", "),
            ids[half..].join(", ")
        ),
    );
    for (i, id) in ids.iter().enumerate() {
        let dir = root.join("chapter").join(id);
        write(
            &dir.join("meta.yaml"),
            &format!("id: {id}\ntitle: Chapter {i}\nartifact: main.py\nobjectives:\n  - Read seven regions.\n"),
        );
        let mut code = String::new();
        let mut prose = format!("## Part {i}\n\n");
        for r in 0..7 {
            code.push_str(&format!("# --- region: r{r} ---\ndef f{r}(xs):\n"));
            for k in 0..18 {
                code.push_str(&format!(
                    "    y{k} = [x * {k} + {r} for x in xs if x % 3 != {}]  # step {k}\n",
                    k % 3
                ));
            }
            code.push_str("    return y0\n# --- endregion ---\n\n");
            prose.push_str(&format!(
                "### Step {r}\n\nSome text about step {r}.\n\n```\n[include-by-region: main.py#r{r}]\n```\n\n"
            ));
        }
        write(&dir.join("main.py"), &code);
        write(&dir.join("prose/chapter.md"), &prose);
    }
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(|a, b| a.total_cmp(b));
    xs[xs.len() / 2]
}

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(200, |a| a.parse().expect("CHAPTERS is a number"));
    let runs: usize = args.next().map_or(3, |a| a.parse().expect("RUNS is a number"));
    let tmp = tempfile::tempdir().unwrap();
    generate(tmp.path(), n);
    let out = tmp.path().join("site");
    let (mut render, mut gate) = (Vec::new(), Vec::new());
    for run in 0..runs {
        let start = Instant::now();
        let problems = chapterkit::cli::render_site(tmp.path(), &[], &out).unwrap().unwrap();
        let r = start.elapsed().as_secs_f64();
        assert!(problems.is_empty(), "{problems:?}");
        let start = Instant::now();
        let report = chapterkit::cli::check::run(tmp.path()).unwrap();
        let g = start.elapsed().as_secs_f64();
        assert!(report.is_clean() && report.chapters.len() == n, "{:?}", report.findings);
        eprintln!("run {}: render {r:.2} s, gate {g:.3} s", run + 1);
        render.push(r);
        gate.push(g);
    }
    // The search index every page loads, and the course on one page.
    for file in ["search-index.js", "print.html"] {
        let bytes = std::fs::metadata(out.join(file)).map_or(0, |m| m.len());
        eprintln!("{file}: {bytes} bytes");
    }
    let profile = if cfg!(debug_assertions) { "dev" } else { "release" };
    eprintln!(
        "{n} chapters, {profile} profile, {runs} runs: render median {:.2} s, gate median {:.3} s",
        median(render),
        median(gate)
    );
}
