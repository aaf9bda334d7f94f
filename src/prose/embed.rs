//! Two template functions that embed a chapter's files in its page, so the page works
//! from `file://` with no network (a live demo's module, glue and weights):
//!
//! - `inline_script(path=...)`: a JavaScript file's text, for `<script>{{ ... | safe }}</script>`;
//!   refused if it could close or comment out the script element early;
//! - `inline_base64(path=...)`: any file's bytes as standard base64.
//!
//! Both take `optional=true` to give an empty string for a file that does not exist (a
//! file a later step writes, such as weights not measured yet). Files may be up to
//! [`MAX_EMBED`] bytes.

use std::collections::HashMap;

use base64::Engine as _;
use serde_json::Value;

use crate::tree::chapter::Chapter;

/// The largest file embedded (4 MiB).
pub const MAX_EMBED: u64 = 4 << 20;

type Args = HashMap<String, Value>;

/// Registers `inline_script` and `inline_base64` for `chapter`'s templates.
pub fn register(tera: &mut tera::Tera, chapter: &Chapter) {
    let ch = chapter.clone();
    tera.register_function("inline_script", move |a: &Args| {
        let Some(bytes) = read(&ch, "inline_script", a)? else {
            return Ok(Value::String(String::new()));
        };
        let text =
            String::from_utf8(bytes).map_err(|_| fail("inline_script", a, "it is not UTF-8"))?;
        let lower = text.to_ascii_lowercase();
        if lower.contains("</script") || lower.contains("<!--") {
            let why = "it contains `</script` or `<!--`, which would end the page's <script> early";
            return Err(fail("inline_script", a, why));
        }
        Ok(Value::String(text))
    });
    let ch = chapter.clone();
    tera.register_function("inline_base64", move |a: &Args| {
        let bytes = read(&ch, "inline_base64", a)?;
        // Standard base64 with padding (RFC 4648), what the browser's `atob` reads.
        let text = bytes.map(|b| base64::engine::general_purpose::STANDARD.encode(b));
        Ok(Value::String(text.unwrap_or_default()))
    });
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

    fn render(chapter: &Chapter, template: &str) -> String {
        let mut tera = tera::Tera::default();
        register(&mut tera, chapter);
        tera.render_str(template, &tera::Context::new()).unwrap()
    }

    #[test]
    fn inline_base64_is_what_atob_reads() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().canonicalize().unwrap();
        std::fs::create_dir_all(root.join("chapter/x")).unwrap();
        // The standard alphabet's last two digits (`+`, `/`) and padding.
        std::fs::write(root.join("chapter/x/w.bin"), [0xfb, 0xff, b'f', b'o']).unwrap();
        let meta_text = "id: x\ntitle: X\nartifact: a.rs\nobjectives: [o]\n".to_string();
        let meta =
            crate::tree::chapter::parse_meta(Path::new("meta.yaml"), meta_text.as_bytes()).unwrap();
        let chapter = Chapter { root, dir: PathBuf::from("chapter/x"), meta, meta_text };
        let template = r#"{{ inline_base64(path="w.bin") | safe }}"#;
        assert_eq!(render(&chapter, template), "+/9mbw==");
        let missing = r#"[{{ inline_base64(path="none.bin", optional=true) }}]"#;
        assert_eq!(render(&chapter, missing), "[]");
    }
}
