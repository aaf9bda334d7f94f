//! Template functions that give a chapter's page its files (a live demo's module, glue and
//! weights), either embedded in the page or linked beside it; both work from `file://`
//! with no network, since neither needs `fetch`:
//!
//! - `inline_script(path=...)`: a JavaScript file's text, for `<script>{{ ... | safe }}</script>`;
//!   refused if it could close or comment out the script element early;
//! - `inline_base64(path=...)`: any file's bytes as standard base64;
//! - `link_script(path=...)`: a JavaScript file copied beside the page, under
//!   [`LINKED_DIR`]`/`, its name fingerprinted with its sha256; returns its URL relative to
//!   the page, for `<script src>` (or a script the page adds later);
//! - `link_base64(path=...)`: any file as a script beside the page that sets
//!   `globalThis.chapterFiles[URL]` to the file's bytes in base64, `URL` being what the
//!   function returns (the script's own URL relative to the page).
//!
//! All take `optional=true` to give an empty string for a file that does not exist (a
//! file a later step writes, such as weights not measured yet). Files may be up to
//! [`MAX_EMBED`] bytes. A linked file's name changes whenever its bytes do, so a browser
//! never runs a stale copy, and the page's bytes still fingerprint everything it loads.

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex};

use base64::Engine as _;
use serde_json::Value;
use sha2::{Digest, Sha256};

use crate::tree::chapter::Chapter;

/// The largest file embedded or linked (4 MiB).
pub const MAX_EMBED: u64 = 4 << 20;

type Args = HashMap<String, Value>;

/// The directory, beside a chapter's page, that its linked files are written to.
pub const LINKED_DIR: &str = "files";

/// The files `link_script` and `link_base64` gave the page so far: each one's URL
/// relative to the page (under [`LINKED_DIR`]) and the bytes to write there.
#[derive(Debug, Clone, Default)]
pub struct Linked(Arc<Mutex<BTreeMap<String, Arc<Vec<u8>>>>>);

impl Linked {
    /// Each linked file: its URL relative to the page and its bytes, in URL order.
    pub fn files(&self) -> Vec<(String, Arc<Vec<u8>>)> {
        let files = self.0.lock().unwrap_or_else(|e| e.into_inner());
        files.iter().map(|(url, bytes)| (url.clone(), bytes.clone())).collect()
    }

    fn add(&self, url: &str, bytes: Vec<u8>) {
        let mut files = self.0.lock().unwrap_or_else(|e| e.into_inner());
        files.entry(url.to_string()).or_insert_with(|| Arc::new(bytes));
    }
}

/// The URL a linked file gets: `files/<name>-<16 hex digits of the sha256 of bytes>.js`,
/// `<name>` being the file's name without a `.js` extension.
fn linked_url(path: &str, bytes: &[u8]) -> String {
    let name = path.rsplit('/').next().unwrap_or(path);
    let name = name.strip_suffix(".js").unwrap_or(name);
    let hash = Sha256::digest(bytes);
    let hex: String = hash[..8].iter().map(|b| format!("{b:02x}")).collect();
    format!("{LINKED_DIR}/{name}-{hex}.js")
}

/// A script's text: refused when it is not UTF-8 or could end an inline `<script>` early.
fn script_text(function: &str, a: &Args, bytes: Vec<u8>) -> tera::Result<String> {
    let text = String::from_utf8(bytes).map_err(|_| fail(function, a, "it is not UTF-8"))?;
    let lower = text.to_ascii_lowercase();
    if lower.contains("</script") || lower.contains("<!--") {
        let why = "it contains `</script` or `<!--`, which would end the page's <script> early";
        return Err(fail(function, a, why));
    }
    Ok(text)
}

/// Registers `inline_script`, `inline_base64`, `link_script` and `link_base64` for
/// `chapter`'s templates; the linked files are recorded in `linked`.
pub fn register(tera: &mut tera::Tera, chapter: &Chapter, linked: &Linked) {
    let ch = chapter.clone();
    tera.register_function("inline_script", move |a: &Args| {
        let Some(bytes) = read(&ch, "inline_script", a)? else {
            return Ok(Value::String(String::new()));
        };
        Ok(Value::String(script_text("inline_script", a, bytes)?))
    });
    let ch = chapter.clone();
    tera.register_function("inline_base64", move |a: &Args| {
        let bytes = read(&ch, "inline_base64", a)?;
        // Standard base64 with padding (RFC 4648), what the browser's `atob` reads.
        let text = bytes.map(|b| base64::engine::general_purpose::STANDARD.encode(b));
        Ok(Value::String(text.unwrap_or_default()))
    });
    let (ch, record) = (chapter.clone(), linked.clone());
    tera.register_function("link_script", move |a: &Args| {
        let Some(bytes) = read(&ch, "link_script", a)? else {
            return Ok(Value::String(String::new()));
        };
        let text = script_text("link_script", a, bytes)?;
        let url = linked_url(str_path(a), text.as_bytes());
        record.add(&url, text.into_bytes());
        Ok(Value::String(url))
    });
    let (ch, record) = (chapter.clone(), linked.clone());
    tera.register_function("link_base64", move |a: &Args| {
        let Some(bytes) = read(&ch, "link_base64", a)? else {
            return Ok(Value::String(String::new()));
        };
        let url = linked_url(str_path(a), &bytes);
        let text = base64::engine::general_purpose::STANDARD.encode(&bytes);
        // The URL is JSON-quoted, and base64 has no character a script string escapes.
        let key = Value::String(url.clone());
        let script = format!(
            "(globalThis.chapterFiles = globalThis.chapterFiles || {{}})[{key}] = \"{text}\";\n"
        );
        record.add(&url, script.into_bytes());
        Ok(Value::String(url))
    });
}

fn str_path(a: &Args) -> &str {
    a.get("path").and_then(Value::as_str).unwrap_or("")
}

fn fail(function: &str, a: &Args, why: &str) -> tera::Error {
    let path = a.get("path").and_then(Value::as_str).unwrap_or("");
    tera::Error::msg(format!("`{function}(path=\"{path}\")`: {why}"))
}

/// The file's bytes; None when it is missing and `optional=true`.
fn read(chapter: &Chapter, function: &str, a: &Args) -> tera::Result<Option<Vec<u8>>> {
    let path = a
        .get("path")
        .and_then(Value::as_str)
        .ok_or_else(|| tera::Error::msg(format!("`{function}` needs `path`, a string")))?;
    let optional = match a.get("optional") {
        None => false,
        Some(Value::Bool(b)) => *b,
        Some(v) => {
            return Err(fail(function, a, &format!("`optional` must be true or false, not {v}")))
        }
    };
    // Nothing is read for a missing optional file, so it cannot escape the repository.
    if optional && !chapter.abs_dir().join(path).exists() {
        return Ok(None);
    }
    let resolved = chapter.resolve(path).map_err(|e| fail(function, a, &e.to_string()))?;
    let meta = std::fs::metadata(&resolved.abs)
        .map_err(|e| fail(function, a, &format!("cannot read it ({e})")))?;
    if meta.len() > MAX_EMBED {
        let why = format!("{} bytes is more than the {MAX_EMBED} bytes allowed", meta.len());
        return Err(fail(function, a, &why));
    }
    let bytes = std::fs::read(&resolved.abs)
        .map_err(|e| fail(function, a, &format!("cannot read it ({e})")))?;
    Ok(Some(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::{Path, PathBuf};

    fn render_linked(chapter: &Chapter, template: &str, linked: &Linked) -> tera::Result<String> {
        let mut tera = tera::Tera::default();
        register(&mut tera, chapter, linked);
        tera.render_str(template, &tera::Context::new())
    }

    fn render(chapter: &Chapter, template: &str) -> String {
        render_linked(chapter, template, &Linked::default()).unwrap()
    }

    /// A chapter `x` in a temporary repository, with `w.bin` (the standard alphabet's last
    /// two digits, `+` and `/`, and padding) and `g.js`.
    fn chapter() -> (tempfile::TempDir, Chapter) {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().canonicalize().unwrap();
        std::fs::create_dir_all(root.join("chapter/x/demo")).unwrap();
        std::fs::write(root.join("chapter/x/w.bin"), [0xfb, 0xff, b'f', b'o']).unwrap();
        std::fs::write(root.join("chapter/x/demo/g.js"), "globalThis.g = 1;\n").unwrap();
        let meta_text = "id: x\ntitle: X\nartifact: a.rs\nobjectives: [o]\n".to_string();
        let meta =
            crate::tree::chapter::parse_meta(Path::new("meta.yaml"), meta_text.as_bytes()).unwrap();
        (tmp, Chapter { root, dir: PathBuf::from("chapter/x"), meta, meta_text })
    }

    #[test]
    fn linked_files_are_named_by_their_bytes_and_recorded_for_the_page() {
        let (_tmp, chapter) = chapter();
        let linked = Linked::default();
        let template = r#"{{ link_script(path="demo/g.js") }} {{ link_base64(path="w.bin") }}"#;
        let urls = render_linked(&chapter, template, &linked).unwrap();
        let (script, weights) = urls.split_once(' ').unwrap();
        assert!(script.starts_with("files/g-") && script.ends_with(".js"), "{script}");
        assert!(weights.starts_with("files/w.bin-") && weights.ends_with(".js"), "{weights}");
        let files = linked.files();
        assert_eq!(files.len(), 2);
        let text = |url: &str| {
            let found = files.iter().find(|(u, _)| u == url).unwrap();
            String::from_utf8(found.1.to_vec()).unwrap()
        };
        assert_eq!(text(script), "globalThis.g = 1;\n");
        let expected = format!(
            "(globalThis.chapterFiles = globalThis.chapterFiles || {{}})[\"{weights}\"] = \"+/9mbw==\";\n"
        );
        assert_eq!(text(weights), expected);
        // Other bytes, another name: a browser never runs a stale copy.
        std::fs::write(chapter.abs_dir().join("demo/g.js"), "globalThis.g = 2;\n").unwrap();
        let again = render_linked(&chapter, template, &Linked::default()).unwrap();
        assert_ne!(again.split_once(' ').unwrap().0, script);
        // A missing optional file links nothing; a missing required one is an error that
        // names the function and the path.
        let linked = Linked::default();
        let none = r#"[{{ link_base64(path="none.bin", optional=true) }}]"#;
        assert_eq!(render_linked(&chapter, none, &linked).unwrap(), "[]");
        assert!(linked.files().is_empty());
        let err = render_linked(&chapter, r#"{{ link_script(path="none.js") }}"#, &linked);
        let message = format!("{:?}", err.unwrap_err());
        assert!(message.contains("link_script(path=\\\"none.js\\\")"), "{message}");
    }

    #[test]
    fn inline_base64_is_what_atob_reads() {
        let (_tmp, chapter) = chapter();
        let template = r#"{{ inline_base64(path="w.bin") | safe }}"#;
        assert_eq!(render(&chapter, template), "+/9mbw==");
        let missing = r#"[{{ inline_base64(path="none.bin", optional=true) }}]"#;
        assert_eq!(render(&chapter, missing), "[]");
    }
}
