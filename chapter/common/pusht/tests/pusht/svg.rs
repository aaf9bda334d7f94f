use pusht::{render_svg, Pose, SvgOptions};

/// The poster example, included for its `poster_svg`.
#[path = "../../examples/poster.rs"]
mod poster_example;

/// A small XML well-formedness check: one root element, properly nested and closed tags,
/// well-formed attributes (quoted, unique per element), known entity references only, no
/// stray `<` or `&` in text. Returns the element names in document order.
fn check_well_formed(doc: &str) -> Result<Vec<String>, String> {
    let b = doc.as_bytes();
    let mut i = 0;
    let mut stack: Vec<String> = Vec::new();
    let mut names = Vec::new();
    let mut roots = 0;
    let is_name_char = |c: u8| c.is_ascii_alphanumeric() || matches!(c, b'-' | b'_' | b':' | b'.');
    let check_text = |t: &str, at: usize| -> Result<(), String> {
        let mut rest = t;
        while let Some(k) = rest.find('&') {
            let tail = &rest[k..];
            let end = tail.find(';').ok_or(format!("bare & at {at}"))?;
            let ent = &tail[1..end];
            let ok = matches!(ent, "amp" | "lt" | "gt" | "quot" | "apos")
                || (ent.starts_with('#') && ent.len() > 1);
            if !ok {
                return Err(format!("unknown entity &{ent}; at {at}"));
            }
            rest = &tail[end + 1..];
        }
        if t.contains('<') {
            return Err(format!("stray < at {at}"));
        }
        Ok(())
    };
    while i < b.len() {
        if b[i] != b'<' {
            let end = doc[i..].find('<').map_or(b.len(), |k| i + k);
            let text = &doc[i..end];
            if stack.is_empty() && !text.trim().is_empty() {
                return Err(format!("text outside the root at {i}"));
            }
            check_text(text, i)?;
            i = end;
            continue;
        }
        let close = doc[i..].find('>').ok_or(format!("unclosed tag at {i}"))? + i;
        let inner = &doc[i + 1..close];
        if let Some(name) = inner.strip_prefix('/') {
            let open = stack.pop().ok_or(format!("</{name}> with nothing open at {i}"))?;
            if open != name.trim() {
                return Err(format!("</{name}> closes <{open}> at {i}"));
            }
        } else {
            let self_closing = inner.ends_with('/');
            let body = inner.trim_end_matches('/');
            let name_end = body.bytes().position(|c| !is_name_char(c)).unwrap_or(body.len());
            let name = &body[..name_end];
            if name.is_empty() {
                return Err(format!("empty tag name at {i}"));
            }
            // Attributes: name="value" pairs separated by whitespace.
            let mut rest = body[name_end..].trim_start();
            let mut seen = Vec::new();
            while !rest.is_empty() {
                let eq = rest.find('=').ok_or(format!("attribute without value in <{name}>"))?;
                let an = rest[..eq].trim();
                if an.is_empty() || !an.bytes().all(is_name_char) {
                    return Err(format!("bad attribute name {an:?} in <{name}>"));
                }
                if seen.contains(&an) {
                    return Err(format!("duplicate attribute {an} in <{name}>"));
                }
                seen.push(an);
                let after = rest[eq + 1..].trim_start();
                let q = after.chars().next().ok_or("attribute without value")?;
                if q != '"' && q != '\'' {
                    return Err(format!("unquoted attribute {an} in <{name}>"));
                }
                let vend = after[1..].find(q).ok_or(format!("unterminated {an}"))? + 1;
                check_text(&after[1..vend], i)?;
                rest = after[vend + 1..].trim_start();
            }
            if stack.is_empty() {
                roots += 1;
            }
            names.push(name.to_string());
            if !self_closing {
                stack.push(name.to_string());
            }
        }
        i = close + 1;
    }
    if let Some(open) = stack.pop() {
        return Err(format!("<{open}> never closed"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements"));
    }
    Ok(names)
}

#[test]
fn the_checker_rejects_broken_documents() {
    for bad in [
        "<svg><g></svg>",
        "<svg>a & b</svg>",
        "<svg x=1></svg>",
        "<svg x=\"1\" x=\"2\"></svg>",
        "<svg></svg><svg></svg>",
        "<svg><title>1 < 2</title></svg>",
        "<svg",
    ] {
        assert!(check_well_formed(bad).is_err(), "accepted {bad:?}");
    }
    assert!(check_well_formed("<svg a=\"&amp;\"><g/>x &lt; y</svg>").is_ok());
}

#[test]
fn render_svg_is_well_formed_accessible_svg() {
    let opts = SvgOptions {
        size_px: 400,
        start_circle: Some(0.13),
        legend: true,
        title: "Start <near> & \"far\"".to_string(),
        description: "The block's start; it's 'close'.".to_string(),
    };
    let svg = render_svg(Pose { x: 0.12, y: -0.08, yaw: 0.9 }, [-0.2, 0.1], &opts);
    let names = check_well_formed(&svg).unwrap_or_else(|e| panic!("{e}\n{svg}"));
    assert_eq!(names[0], "svg");
    assert!(names.contains(&"title".to_string()) && names.contains(&"desc".to_string()));
    assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
    assert!(svg.contains("viewBox=\"0 0 400 400\""));
    assert!(svg.contains("role=\"img\""));
    // aria-labelledby names the title's and the description's ids.
    let labelled = svg.split("aria-labelledby=\"").nth(1).and_then(|r| r.split('"').next());
    let ids: Vec<&str> = labelled.expect("aria-labelledby").split(' ').collect();
    assert_eq!(ids.len(), 2);
    assert!(svg.contains(&format!("<title id=\"{}\">", ids[0])));
    assert!(svg.contains(&format!("<desc id=\"{}\">", ids[1])));
    assert!(svg.contains("Start &lt;near&gt; &amp; &quot;far&quot;"));
    for label in ["pusher", "T-block", "target"] {
        assert!(svg.contains(&format!(">{label}</text>")), "legend lacks {label}");
    }
    assert!(svg.contains("stroke-dasharray=\"4 4\""), "start circle drawn");
    // Block, goal: two T polygons of 8 points each.
    assert_eq!(svg.matches("<polygon").count(), 2);
}

#[test]
fn different_pictures_get_different_element_ids() {
    let opts = SvgOptions::default();
    let at = |x: f32| render_svg(Pose { x, y: 0.0, yaw: 0.0 }, [0.2, 0.2], &opts);
    let id = |svg: &str| {
        svg.split("<title id=\"").nth(1).unwrap().split('"').next().unwrap().to_string()
    };
    assert_ne!(id(&at(0.0)), id(&at(0.1)), "two pictures in one page must not share ids");
    assert_eq!(at(0.1), at(0.1), "the same state renders the same text");
}

#[test]
fn render_svg_without_extras_and_with_bad_numbers_is_still_well_formed() {
    let opts = SvgOptions { legend: false, start_circle: Some(f32::NAN), ..SvgOptions::default() };
    let svg = render_svg(Pose { x: f32::NAN, y: f32::INFINITY, yaw: 0.3 }, [f32::NAN, 0.0], &opts);
    check_well_formed(&svg).unwrap_or_else(|e| panic!("{e}\n{svg}"));
    assert!(!svg.contains("NaN") && !svg.contains("inf"));
    assert!(!svg.contains("<text"));
    assert!(!svg.contains("stroke-dasharray=\"4 4\""));
}

#[test]
fn render_svg_places_the_goal_at_the_centre_and_y_up() {
    let svg = render_svg(
        Pose { x: 0.0, y: 0.0, yaw: 0.0 },
        [0.0, 0.3],
        &SvgOptions { size_px: 430, legend: false, ..SvgOptions::default() },
    );
    // 430 px over 0.86 m: 500 px per metre, the origin at (215, 215); y = 0.3 is 65 px from
    // the top.
    assert!(svg.contains("cx=\"215\" cy=\"65\""), "{svg}");
}

#[test]
fn committed_chapter_poster_is_current_and_well_formed() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../ch4.2_corrections/demo/poster.svg");
    let committed = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let fresh = poster_example::poster_svg();
    assert!(
        committed == fresh,
        "{} is stale: regenerate it with \
         `cargo run -p pusht --example poster > chapter/ch4.2_corrections/demo/poster.svg`",
        path.display()
    );
    check_well_formed(&committed).unwrap_or_else(|e| panic!("{e}\n{committed}"));
    assert!(committed.contains("stroke-dasharray"), "the demos' start circle is drawn dashed");
    for label in ["pusher", "T-block", "target"] {
        assert!(committed.contains(&format!(">{label}</text>")), "legend names the {label}");
    }
}
