//! What a chapter's own templates (`chapter/<dir>/templates/*.html`) and its prose can
//! call besides the data bindings, and the sections the prose places on the page.
//!
//! - `section(name="recovery.html")`, in the prose: renders the chapter template `name`
//!   there, with the same context as the prose, as a block of the page (it must stand
//!   alone in its paragraph).
//! - `interval_chart(points=LIST, id=..., title=..., ...)`: an SVG chart of proportions
//!   with their intervals (see [`crate::prose::chart`]); see [`interval_chart`] for the
//!   arguments.
//! - `load_data(path=...)`: a YAML or JSON file of the chapter, parsed.
//! - `inline_svg(path=...)`: an SVG file of the chapter, checked to be one `<svg>` element
//!   with no script, for inlining with `| safe`.
//! - `chapter_file(path=...)`: `path` itself, after checking that the chapter has it.
//! - `inline_script(path=...)` and `inline_base64(path=...)`: a file embedded in the page;
//!   `link_script(path=...)` and `link_base64(path=...)`: a file placed beside it, by URL
//!   (see [`embed`](crate::prose::embed)).
//! - the filter `markdown`: markdown to HTML, raw HTML escaped.
//!
//! Templates ending in `.html` are autoescaped. Every file a function reads is resolved
//! inside the repository (as include directives are) and read at most once per run.
//!
//! Entry points: [`Templates::load`] and [`tera()`].

use std::collections::{BTreeMap, HashMap};
use std::io;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use serde_json::Value;

use crate::prose::bindings;
use crate::prose::chart::{self, Chart, Labels, Point};
use crate::prose::markers::SECTION;
use crate::tree::chapter::Chapter;

/// The directory of a chapter's own templates, in its directory.
pub const TEMPLATES_DIR: &str = "templates";

/// The largest template or data file read.
pub const MAX_FILE: u64 = 1 << 20;

/// A chapter's own templates, by name (the file name).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Templates {
    /// Name → (path relative to the root, text).
    pub files: BTreeMap<String, (PathBuf, String)>,
}

/// Why a template could not be read.
#[derive(Debug, thiserror::Error)]
pub enum TemplateError {
    /// A file could not be read.
    #[error("{}: {source}; check that it is readable", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// A template is too large or not UTF-8.
    #[error("{}: {message}", path.display())]
    Unusable {
        /// The file, relative to the root.
        path: PathBuf,
        /// What is wrong, ending with the fix.
        message: String,
    },
}

impl Templates {
    /// Read `chapter/<dir>/templates/*.html` (none when the directory does not exist).
    pub fn load(chapter: &Chapter) -> Result<Templates, TemplateError> {
        let rel = chapter.dir.join(TEMPLATES_DIR);
        let dir = chapter.root.join(&rel);
        let entries = match std::fs::read_dir(&dir) {
            Ok(entries) => entries,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Templates::default()),
            Err(source) => return Err(TemplateError::Io { path: rel, source }),
        };
        let mut files = BTreeMap::new();
        for entry in entries {
            let entry = entry.map_err(|source| TemplateError::Io { path: rel.clone(), source })?;
            let name = entry.file_name().to_string_lossy().to_string();
            if !name.ends_with(".html") {
                continue;
            }
            let path = rel.join(&name);
            let meta = entry
                .metadata()
                .map_err(|source| TemplateError::Io { path: path.clone(), source })?;
            if meta.len() > MAX_FILE {
                return Err(TemplateError::Unusable {
                    path,
                    message: format!(
                        "{} bytes is larger than the {MAX_FILE} bytes a template may have; split it",
                        meta.len()
                    ),
                });
            }
            let bytes = std::fs::read(entry.path())
                .map_err(|source| TemplateError::Io { path: path.clone(), source })?;
            let text = String::from_utf8(bytes).map_err(|_| TemplateError::Unusable {
                path: path.clone(),
                message: "it is not valid UTF-8; save it as UTF-8".to_string(),
            })?;
            if let Some((line, tag)) = recursive_tag(&text) {
                return Err(TemplateError::Unusable {
                    path,
                    message: format!(
                        "line {line}: `{{% {tag} %}}`: a chapter template is one section, placed by the prose; it does not include, extend, import or define templates (which can recurse without end); place each section with `section(name=...)` instead"
                    ),
                });
            }
            files.insert(name, (path, text));
        }
        Ok(Templates { files })
    }
}

/// The first `{% include %}`, `{% extends %}`, `{% import %}` or `{% macro %}` tag of a
/// template: its line and its keyword.
fn recursive_tag(text: &str) -> Option<(usize, &'static str)> {
    let mut rest = text;
    let mut offset = 0;
    while let Some(at) = rest.find("{%") {
        let inner = rest[at + 2..].trim_start_matches(['-', ' ', '\t', '\n', '\r']);
        for tag in ["include", "extends", "import", "macro"] {
            if inner.starts_with(tag) {
                let line = crate::located::line_of(text.as_bytes(), offset + at);
                return Some((line, tag));
            }
        }
        offset += at + 2;
        rest = &rest[at + 2..];
    }
    None
}

type Args = HashMap<String, Value>;

fn arg<'a>(function: &str, args: &'a Args, name: &str) -> tera::Result<&'a Value> {
    args.get(name).ok_or_else(|| tera::Error::msg(format!("`{function}` needs `{name}=`")))
}

fn str_arg<'a>(function: &str, args: &'a Args, name: &str) -> tera::Result<&'a str> {
    arg(function, args, name)?
        .as_str()
        .ok_or_else(|| tera::Error::msg(format!("`{function}`: `{name}` must be a string")))
}

fn opt_index(function: &str, args: &Args, name: &str) -> tera::Result<Option<usize>> {
    match args.get(name) {
        None | Some(Value::Null) => Ok(None),
        Some(v) => v.as_u64().map(|i| Some(i as usize)).ok_or_else(|| {
            tera::Error::msg(format!("`{function}`: `{name}` must be a point's index, not {v}"))
        }),
    }
}

/// A chapter file's text, read at most once: the cache is shared by the functions of one
/// tera instance.
#[derive(Clone)]
struct Files {
    chapter: Chapter,
    cache: Arc<Mutex<BTreeMap<String, Result<String, String>>>>,
}

/// The data files `load_data` has read so far, by the path written: the text of each
/// reaches the page through the templates that print its values, so the typed-number
/// check reads them as it reads meta.yaml.
#[derive(Debug, Clone, Default)]
pub struct Loaded {
    data: Arc<Mutex<BTreeMap<String, (String, Value)>>>,
    linked: crate::prose::embed::Linked,
}

impl Loaded {
    /// Each data file read: its path as written, its text and its parsed value, in path
    /// order.
    pub fn files(&self) -> Vec<(String, String, Value)> {
        let files = self.data.lock().unwrap_or_else(|e| e.into_inner());
        files
            .iter()
            .map(|(path, (text, value))| (path.clone(), text.clone(), value.clone()))
            .collect()
    }

    /// The files `link_script` and `link_base64` placed beside the page.
    pub fn linked(&self) -> &crate::prose::embed::Linked {
        &self.linked
    }
}

impl Files {
    fn read(&self, function: &str, path: &str) -> tera::Result<String> {
        let mut cache = self.cache.lock().unwrap_or_else(|e| e.into_inner());
        let text = cache.entry(path.to_string()).or_insert_with(|| {
            let resolved = self.chapter.resolve(path).map_err(|e| e.to_string())?;
            let size = std::fs::metadata(&resolved.abs).map_err(|e| e.to_string())?.len();
            if size > MAX_FILE {
                return Err(format!("{size} bytes is more than the {MAX_FILE} bytes allowed"));
            }
            std::fs::read_to_string(&resolved.abs)
                .map_err(|e| format!("{}: {e}", resolved.repo_path.display()))
        });
        text.clone().map_err(|m| tera::Error::msg(format!("`{function}(path=\"{path}\")`: {m}")))
    }
}

/// `interval_chart`: `points` (a list of objects), `id` and `title` (strings); optional
/// `small` (bool), `label`, `value`, `ci` and `count` (the points' field names; defaults
/// `label`, `rate`, `wilson`, and `k`/`n` when present), `baseline`, `selected` and
/// `peak` (indices), `flagged` (a list of booleans, one per point), `ceiling` (an object
/// like a point; `false` or null for none), `y_max` (a rate the y axis reaches at least,
/// so that several charts share one scale) and the words: `y_label`, `x_label`,
/// `ci_label`, `baseline_label`, `selected_label`, `flagged_label`, `peak_label`,
/// `ceiling_label`.
pub fn interval_chart(args: &Args) -> tera::Result<Value> {
    const F: &str = "interval_chart";
    let field = |name: &str, default: &str| -> tera::Result<String> {
        match args.get(name) {
            None => Ok(default.to_string()),
            Some(v) => v
                .as_str()
                .map(str::to_string)
                .ok_or_else(|| tera::Error::msg(format!("`{F}`: `{name}` must be a field name"))),
        }
    };
    let (label_key, value_key, ci_key) =
        (field("label", "label")?, field("value", "rate")?, field("ci", "wilson")?);
    let to_point = |i: usize, v: &Value| -> tera::Result<Point> {
        let missing =
            |what: &str| tera::Error::msg(format!("`{F}`: point {i} has no number `{what}`"));
        let rate = v.get(&value_key).and_then(Value::as_f64).ok_or_else(|| missing(&value_key))?;
        let ci = v
            .get(&ci_key)
            .and_then(Value::as_array)
            .and_then(|a| Some([a.first()?.as_f64()?, a.get(1)?.as_f64()?]))
            .ok_or_else(|| missing(&ci_key))?;
        let label = match v.get(&label_key) {
            Some(Value::String(s)) => s.clone(),
            Some(other) => other.to_string(),
            None => i.to_string(),
        };
        let count = v.get("k").and_then(Value::as_u64).zip(v.get("n").and_then(Value::as_u64));
        if !rate.is_finite() || !ci.iter().all(|c| c.is_finite()) {
            return Err(tera::Error::msg(format!("`{F}`: point {i} is not finite")));
        }
        Ok(Point { label, count, rate, ci })
    };
    let points: Vec<Point> = arg(F, args, "points")?
        .as_array()
        .ok_or_else(|| tera::Error::msg(format!("`{F}`: `points` must be a list")))?
        .iter()
        .enumerate()
        .map(|(i, v)| to_point(i, v))
        .collect::<tera::Result<_>>()?;
    let flagged: Vec<usize> = match args.get("flagged") {
        None => Vec::new(),
        Some(Value::Array(flags)) => flags
            .iter()
            .enumerate()
            .filter(|(_, f)| f.as_bool() == Some(true))
            .map(|(i, _)| i)
            .collect(),
        Some(v) => {
            return Err(tera::Error::msg(format!(
                "`{F}`: `flagged` must be a list of true/false, not {v}"
            )))
        }
    };
    let ceiling = match args.get("ceiling") {
        None | Some(Value::Null) | Some(Value::Bool(false)) => None,
        Some(v) => Some(to_point(points.len(), v)?),
    };
    let word = |name: &str, default: &str| {
        args.get(&format!("{name}_label")).and_then(Value::as_str).unwrap_or(default).to_string()
    };
    let labels = Labels {
        y: word("y", "value"),
        x: word("x", ""),
        ci: word("ci", "CI"),
        baseline: word("baseline", "baseline"),
        selected: word("selected", "selected"),
        flagged: word("flagged", "flagged"),
        peak: word("peak", "Peak"),
        ceiling: word("ceiling", "ceiling"),
    };
    let (id, title) = (str_arg(F, args, "id")?, str_arg(F, args, "title")?);
    let chart = Chart {
        id,
        title,
        points: &points,
        baseline: opt_index(F, args, "baseline")?,
        selected: opt_index(F, args, "selected")?,
        flagged: &flagged,
        peak: opt_index(F, args, "peak")?,
        ceiling: ceiling.as_ref(),
        y_max: match args.get("y_max") {
            None | Some(Value::Null) => None,
            Some(v) => Some(v.as_f64().filter(|v| v.is_finite()).ok_or_else(|| {
                tera::Error::msg(format!("`{F}`: `y_max` must be a number (a rate), not {v}"))
            })?),
        },
        labels: &labels,
    };
    let small = args.get("small").and_then(Value::as_bool).unwrap_or(false);
    Ok(Value::String(if small { chart::small(&chart) } else { chart::full(&chart) }))
}

/// Markdown to HTML with raw HTML escaped (text from data files is prose, not markup).
pub fn markdown(text: &str) -> String {
    use pulldown_cmark::{Event, Parser};
    let events = Parser::new(text).map(|e| match e {
        Event::Html(h) | Event::InlineHtml(h) => Event::Text(h),
        other => other,
    });
    let mut html = String::new();
    pulldown_cmark::html::push_html(&mut html, events);
    html
}

/// Whether `text` is exactly one `<svg>` element in the SVG namespace, with no prolog,
/// doctype or script.
pub fn check_svg(text: &str) -> Result<(), String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("not well-formed XML: {e}"))?;
    let root = doc.root_element();
    if root.tag_name().name() != "svg"
        || root.tag_name().namespace() != Some("http://www.w3.org/2000/svg")
    {
        return Err(format!("the root element is <{}>, not an SVG <svg>", root.tag_name().name()));
    }
    if !text.trim_start().starts_with("<svg") {
        return Err(
            "it must start with `<svg` (no XML prolog, doctype or comment before it)".into()
        );
    }
    if let Some(node) = root.descendants().find(|n| {
        n.is_element()
            && (n.tag_name().name() == "script" || n.tag_name().name() == "foreignObject")
    }) {
        return Err(format!("it contains a <{}> element", node.tag_name().name()));
    }
    Ok(())
}

/// The tera instance a chapter's prose and templates are rendered with: the bindings'
/// filters and `claim`, the functions above, and the chapter's templates; and the record
/// of the data files its `load_data` reads. A template that does not parse is
/// [`TemplateError::Unusable`], naming it.
pub fn tera(
    chapter: &Chapter,
    templates: &Templates,
) -> Result<(tera::Tera, Loaded), TemplateError> {
    let mut tera = bindings::tera();
    tera.autoescape_on(vec![".html"]);
    // Every value a section prints is marked as printed from data; what a `| safe` print
    // shows (a file's text, markdown) is read by the typed-number check.
    for (name, (path, text)) in &templates.files {
        tera.add_raw_template(name, &crate::prose::document::mark_prints(text)).map_err(|e| {
            TemplateError::Unusable {
                path: path.clone(),
                message: crate::prose::document::error_chain(&e),
            }
        })?;
    }
    let names: Vec<String> = templates.files.keys().cloned().collect();
    let dir = chapter.dir.join(TEMPLATES_DIR).display().to_string();
    tera.register_function("section", move |a: &Args| {
        let name = str_arg("section", a, "name")?;
        if !names.iter().any(|n| n == name) {
            let known = if names.is_empty() { "none".to_string() } else { names.join(", ") };
            return Err(tera::Error::msg(format!(
                "`section`: the chapter has no template `{name}` in {dir}/ (it has: {known}); add it or fix the name"
            )));
        }
        Ok(Value::String(SECTION.around(name)))
    });
    // A chart is drawn from data: its numbers are printed, not typed.
    tera.register_function("interval_chart", |a: &Args| {
        let svg = interval_chart(a)?;
        Ok(Value::String(format!(
            "{}{}{}",
            crate::prose::markers::BOUND.open,
            svg.as_str().unwrap_or_default(),
            crate::prose::markers::BOUND.close
        )))
    });
    let loaded = Loaded::default();
    crate::prose::embed::register(&mut tera, chapter, &loaded.linked);
    let files = Files { chapter: chapter.clone(), cache: Arc::default() };
    let f = files.clone();
    let record = loaded.clone();
    tera.register_function("load_data", move |a: &Args| {
        let path = str_arg("load_data", a, "path")?;
        let text = f.read("load_data", path)?;
        let bad = |e: String| tera::Error::msg(format!("`load_data`: {path}: {e}"));
        let value: Value = if path.ends_with(".json") {
            serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?
        } else if path.ends_with(".yaml") || path.ends_with(".yml") {
            serde_yaml::from_str(&text).map_err(|e| bad(e.to_string()))?
        } else {
            return Err(bad("only .json, .yaml and .yml files can be loaded".to_string()));
        };
        let mut files = record.data.lock().unwrap_or_else(|e| e.into_inner());
        files.insert(path.to_string(), (text, value.clone()));
        Ok(value)
    });
    let f = files.clone();
    tera.register_function("inline_svg", move |a: &Args| {
        let path = str_arg("inline_svg", a, "path")?;
        let text = f.read("inline_svg", path)?;
        check_svg(&text).map_err(|e| tera::Error::msg(format!("`inline_svg`: {path}: {e}")))?;
        Ok(Value::String(text.trim().to_string()))
    });
    let f = files;
    tera.register_function("chapter_file", move |a: &Args| {
        let path = str_arg("chapter_file", a, "path")?;
        f.chapter
            .resolve(path)
            .map(|_| Value::String(path.to_string()))
            .map_err(|e| tera::Error::msg(format!("`chapter_file`: {e}")))
    });
    tera.register_filter("markdown", |v: &Value, _: &Args| {
        let text = v
            .as_str()
            .ok_or_else(|| tera::Error::msg(format!("`markdown` needs a string, not {v}")))?;
        Ok(Value::String(markdown(text)))
    });
    Ok((tera, loaded))
}

/// The names of the sections placed in `expanded`, in order of first appearance.
pub fn sections_in(expanded: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for name in SECTION.spans(expanded) {
        if !out.iter().any(|n| n == name) {
            out.push(name.to_string());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn sections_are_found_in_order_once() {
        let text = format!(
            "a {} b {} {}",
            SECTION.around("x.html"),
            SECTION.around("y.html"),
            SECTION.around("x.html")
        );
        assert_eq!(sections_in(&text), vec!["x.html", "y.html"]);
    }

    #[test]
    fn templates_that_could_recurse_are_found() {
        assert_eq!(
            recursive_tag("<p>{{ x }}</p>\n{%- include \"self.html\" %}"),
            Some((2, "include"))
        );
        assert_eq!(recursive_tag("{% macro m() %}{% endmacro %}"), Some((1, "macro")));
        assert_eq!(recursive_tag("{% if x %}{% for y in z %}{% endfor %}{% endif %}"), None);
    }

    #[test]
    fn interval_chart_reads_points_by_field_name() {
        let args: Args = [
            ("points".to_string(), json!([{"name": "a", "p": 0.2, "band": [0.1, 0.3]}])),
            ("id".to_string(), json!("c")),
            ("title".to_string(), json!("T")),
            ("label".to_string(), json!("name")),
            ("value".to_string(), json!("p")),
            ("ci".to_string(), json!("band")),
        ]
        .into();
        let svg = interval_chart(&args).unwrap();
        assert!(svg.as_str().unwrap().contains("data-label=\"a\" data-rate=\"0.2\""), "{svg}");
        let mut bad = args.clone();
        bad.insert("points".into(), json!([{"name": "a"}]));
        let err = interval_chart(&bad).unwrap_err().to_string();
        assert!(err.contains("point 0 has no number `p`"), "{err}");
    }

    #[test]
    fn svg_check_accepts_an_svg_and_refuses_the_rest() {
        let ok =
            r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1"><title>t</title></svg>"#;
        assert_eq!(check_svg(ok), Ok(()));
        for (bad, says) in [
            ("<svg xmlns=\"http://www.w3.org/2000/svg\"><g></svg>", "well-formed"),
            ("<html/>", "not an SVG"),
            ("<svg/>", "not an SVG"),
            ("<?xml version=\"1.0\"?><svg xmlns=\"http://www.w3.org/2000/svg\"/>", "start with"),
            ("<svg xmlns=\"http://www.w3.org/2000/svg\"><script>x()</script></svg>", "<script>"),
        ] {
            let err = check_svg(bad).unwrap_err();
            assert!(err.contains(says), "{bad}: {err}");
        }
    }
}
