//! `cargo xtask serve`: the authoring loop. Render the course, serve it on 127.0.0.1
//! (loopback only), watch `chapter/` (prose, code, meta, assets, the course's templates and
//! course file), re-render what changed and reload the open page.
//!
//! A change inside one chapter's directory re-renders that chapter (and the index); any
//! other change under `chapter/` re-renders everything. The files rendering writes in the
//! tree (`chapter.lock` and the temporary files of atomic writes) are not changes. The
//! findings of the last render are printed in the terminal and shown on every served
//! page, instead of stopping the server. The reload script and the findings are added to
//! pages as they are served; the files in `OUT` are exactly what `render-chapter` writes.
//!
//! Entry point: [`run`].

use std::collections::BTreeSet;
use std::path::{Component, Path, PathBuf};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

use notify::event::ModifyKind;
use notify::{EventKind, RecursiveMode, Watcher};

use crate::model::lock::LOCK_FILE;
use crate::tree::chapter::{self, CHAPTERS_DIR};

/// The path the page polls for the site's version.
const VERSION_PATH: &str = "/__chapterkit/version";

/// What the server shows: the site's version (one more per render) and the last
/// render's findings.
#[derive(Debug, Default)]
struct State {
    version: u64,
    findings: Vec<String>,
}

/// Why `serve` stopped (it runs until an error).
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The port could not be bound.
    #[error("cannot listen on 127.0.0.1:{port}: {message}; pass another --port")]
    Listen {
        /// The port asked for.
        port: u16,
        /// The server's explanation.
        message: String,
    },
    /// The bound socket has no IP address.
    #[error("the server on 127.0.0.1:{port} has no IP address; pass another --port")]
    NoAddress {
        /// The port asked for.
        port: u16,
    },
    /// The file watcher could not start, or not watch the chapters.
    #[error("cannot watch{}: {source}", path.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    Watch {
        /// The directory, when the watcher started but could not watch it.
        path: Option<PathBuf>,
        /// The watcher's error.
        source: notify::Error,
    },
    /// The watcher's channel closed.
    #[error("the watcher stopped")]
    Stopped,
}

/// Render with `render` (chapter ids, all when empty → the findings as text), serve
/// `out_dir` on `127.0.0.1:port` (0: any free port; the address is printed), and
/// re-render on every change under `root/chapter/`. Returns only on an error.
pub fn run(
    root: &Path,
    out_dir: &Path,
    port: u16,
    mut render: impl FnMut(&[String]) -> Vec<String>,
) -> Result<(), ServeError> {
    let state = Arc::new(Mutex::new(State::default()));
    let update = |state: &Arc<Mutex<State>>, findings: Vec<String>| {
        for f in &findings {
            eprintln!("{f}");
        }
        if findings.is_empty() {
            eprintln!("serve: rendered, no findings");
        } else {
            eprintln!("serve: {} finding(s), shown on the page too", findings.len());
        }
        if let Ok(mut s) = state.lock() {
            s.version += 1;
            s.findings = findings;
        }
    };
    update(&state, render(&[]));

    let server = tiny_http::Server::http(("127.0.0.1", port))
        .map_err(|e| ServeError::Listen { port, message: e.to_string() })?;
    let addr = server.server_addr().to_ip().ok_or(ServeError::NoAddress { port })?;
    println!(
        "serving http://{addr}/ (watching {}; Ctrl-C to stop)",
        root.join(CHAPTERS_DIR).display()
    );
    let served = out_dir.to_path_buf();
    let shared = Arc::clone(&state);
    std::thread::spawn(move || {
        for request in server.incoming_requests() {
            let response = respond(&served, request.url(), &shared);
            let _ = request.respond(response);
        }
    });

    let (tx, rx) = mpsc::channel::<PathBuf>();
    let mut watcher = notify::recommended_watcher(move |event: notify::Result<notify::Event>| {
        // Rendering reads every file: only writes, creations, renames and removals count.
        let written = |kind: &EventKind| {
            matches!(
                kind,
                EventKind::Create(_)
                    | EventKind::Remove(_)
                    | EventKind::Modify(
                        ModifyKind::Data(_) | ModifyKind::Name(_) | ModifyKind::Any
                    )
            )
        };
        if let Ok(event) = event.as_ref().map(|e| (written(&e.kind), e)) {
            if !event.0 {
                return;
            }
            for path in event.1.paths.clone() {
                let _ = tx.send(path);
            }
        }
    })
    .map_err(|source| ServeError::Watch { path: None, source })?;
    let chapters = root.join(CHAPTERS_DIR);
    watcher
        .watch(&chapters, RecursiveMode::Recursive)
        .map_err(|source| ServeError::Watch { path: Some(chapters.clone()), source })?;

    while let Ok(first) = rx.recv() {
        // Gather the burst of events an editor's save makes.
        let mut paths = vec![first];
        while let Ok(more) = rx.recv_timeout(Duration::from_millis(150)) {
            paths.push(more);
        }
        let paths: Vec<PathBuf> = paths
            .into_iter()
            .filter(|p| is_change(p))
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect();
        if paths.is_empty() {
            continue;
        }
        let ids = changed_chapters(root, &paths);
        eprintln!(
            "serve: changed {}; rendering {}",
            paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
            if ids.is_empty() { "everything".to_string() } else { ids.join(", ") }
        );
        update(&state, render(&ids));
    }
    Err(ServeError::Stopped)
}

/// Whether a changed path is an author's change (not a file rendering writes).
fn is_change(path: &Path) -> bool {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    name != LOCK_FILE && !(name.starts_with('.') && name.contains(".tmp"))
}

/// The ids of the chapters whose directories hold every changed path; empty (everything)
/// when a path is outside every chapter's directory.
fn changed_chapters(root: &Path, paths: &[PathBuf]) -> Vec<String> {
    let Ok(real_root) = root.canonicalize() else { return Vec::new() };
    let mut ids = BTreeSet::new();
    let dirs = chapter::discover(&real_root).unwrap_or_default();
    for path in paths {
        let rel = path.strip_prefix(&real_root).or_else(|_| path.strip_prefix(root));
        let Some(dir) = rel.ok().and_then(|rel| dirs.iter().find(|d| rel.starts_with(d))) else {
            return Vec::new();
        };
        match chapter::load(&real_root, dir) {
            Ok(ch) => {
                ids.insert(ch.id().to_string());
            }
            Err(_) => return Vec::new(),
        }
    }
    ids.into_iter().collect()
}

/// The response to a request for `url`: the version, or a file of `out_dir` (an HTML
/// page with the reload script and the findings added).
fn respond(
    out_dir: &Path,
    url: &str,
    state: &Mutex<State>,
) -> tiny_http::Response<std::io::Cursor<Vec<u8>>> {
    let (version, findings) = match state.lock() {
        Ok(s) => (s.version, s.findings.clone()),
        Err(_) => (0, Vec::new()),
    };
    let path = url.split(['?', '#']).next().unwrap_or("/");
    if path == VERSION_PATH {
        return with_type(tiny_http::Response::from_string(version.to_string()), "text/plain");
    }
    let not_found = || {
        with_type(tiny_http::Response::from_string("not found").with_status_code(404), "text/plain")
    };
    let rel = Path::new(path.trim_start_matches('/'));
    if rel.components().any(|c| !matches!(c, Component::Normal(_))) {
        return not_found();
    }
    let mut file = out_dir.join(rel);
    if file.is_dir() {
        file = file.join("index.html");
    }
    let Ok(bytes) = std::fs::read(&file) else { return not_found() };
    let ext = file.extension().and_then(|e| e.to_str()).unwrap_or("");
    let kind = match ext {
        "html" => "text/html; charset=utf-8",
        "css" => "text/css; charset=utf-8",
        "js" => "text/javascript; charset=utf-8",
        "svg" => "image/svg+xml",
        "png" => "image/png",
        "jpg" | "jpeg" => "image/jpeg",
        "json" => "application/json",
        _ => "application/octet-stream",
    };
    if ext != "html" {
        return with_type(tiny_http::Response::from_data(bytes), kind);
    }
    let html = String::from_utf8_lossy(&bytes);
    let extra = live(version, &findings);
    let html = match html.rfind("</body>") {
        Some(at) => format!("{}{extra}{}", &html[..at], &html[at..]),
        None => format!("{html}{extra}"),
    };
    with_type(tiny_http::Response::from_string(html), kind)
}

fn with_type(
    response: tiny_http::Response<std::io::Cursor<Vec<u8>>>,
    kind: &str,
) -> tiny_http::Response<std::io::Cursor<Vec<u8>>> {
    match tiny_http::Header::from_bytes(&b"Content-Type"[..], kind.as_bytes()) {
        Ok(header) => response.with_header(header),
        Err(_) => response,
    }
}

/// What a served page gets: the last render's findings (when there are any) and the
/// script that reloads the page when the site's version changes.
fn live(version: u64, findings: &[String]) -> String {
    let mut out = String::new();
    if !findings.is_empty() {
        let mut text = String::new();
        // Writing to a String cannot fail.
        let _ = pulldown_cmark_escape::escape_html_body_text(&mut text, &findings.join("\n"));
        out.push_str(&format!(
            "<aside class=\"serve-findings\" style=\"position:fixed;left:0;right:0;bottom:0;max-height:40vh;overflow:auto;margin:0;padding:0.75rem 1rem;background:#fff4f4;border-top:3px solid #b00020;font:0.85rem/1.4 monospace;z-index:1000\"><strong>{} finding(s); the page shows the last render without them</strong><pre style=\"white-space:pre-wrap;margin:0.5rem 0 0\">{text}</pre></aside>\n",
            findings.len()
        ));
    }
    out.push_str(&format!(
        "<script>(function () {{ var seen = \"{version}\"; function poll() {{ fetch(\"{VERSION_PATH}\", {{ cache: \"no-store\" }}).then(function (r) {{ return r.text(); }}).then(function (v) {{ if (v !== seen) {{ location.reload(); }} else {{ setTimeout(poll, 300); }} }}, function () {{ setTimeout(poll, 1000); }}); }} setTimeout(poll, 300); }})();</script>\n"
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_rendering_writes_are_not_changes() {
        assert!(!is_change(Path::new("chapter/a/chapter.lock")));
        assert!(!is_change(Path::new("chapter/a/.chapter.lock.tmp123")));
        assert!(is_change(Path::new("chapter/a/prose/chapter.md")));
    }

    #[test]
    fn pages_get_the_reload_script_and_the_findings() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("a")).unwrap();
        std::fs::write(dir.path().join("a/index.html"), "<html><body><p>x</p></body></html>")
            .unwrap();
        let state =
            Mutex::new(State { version: 3, findings: vec!["a.md:1: error[x]: <bad>".into()] });
        let mut body = String::new();
        let response = respond(dir.path(), "/a/", &state);
        std::io::Read::read_to_string(&mut response.into_reader(), &mut body).unwrap();
        assert!(body.contains("var seen = \"3\""), "{body}");
        assert!(
            body.contains("error[x]: &lt;bad&gt;") && body.ends_with("</body></html>"),
            "{body}"
        );
        let response = respond(dir.path(), "/../etc/passwd", &state);
        assert_eq!(response.status_code().0, 404);
        let mut version = String::new();
        std::io::Read::read_to_string(
            &mut respond(dir.path(), VERSION_PATH, &state).into_reader(),
            &mut version,
        )
        .unwrap();
        assert_eq!(version, "3");
    }
}
