//! A standalone SVG picture of a PushT state: walls, goal outline, T-block and pusher.
//!
//! Used for the chapter page's poster (shown when JavaScript is off) and for debugging. The
//! picture is a complete `<svg>` element with `role="img"`, a `<title>` and a `<desc>`
//! referenced by `aria-labelledby`, so screen readers announce it.

use core::fmt::Write;

use crate::geom::{self, GOAL, PUSHER_RADIUS, WALL_INNER, WALL_THICKNESS};
use crate::Pose;

/// Colours (colour-blind safe pair for block and pusher, grey for the scene).
const BLOCK_FILL: &str = "#4477aa";
const PUSHER_FILL: &str = "#ee6677";
const GOAL_STROKE: &str = "#228833";
const WALL_FILL: &str = "#bbbbbb";
const FLOOR_FILL: &str = "#f7f7f7";
const TEXT_FILL: &str = "#222222";

/// What to draw besides the state itself.
#[derive(Clone, Debug, PartialEq)]
pub struct SvgOptions {
    /// Width and height of the picture in pixels.
    pub size_px: u32,
    /// Draw a dashed circle of this radius (m) around the goal, e.g. the start region.
    pub start_circle: Option<f32>,
    /// Draw a legend naming the pusher, the T-block and the target.
    pub legend: bool,
    /// The picture's `<title>` (its accessible name).
    pub title: String,
    /// The picture's `<desc>` (its accessible description).
    pub description: String,
}

impl Default for SvgOptions {
    fn default() -> Self {
        SvgOptions {
            size_px: 320,
            start_circle: None,
            legend: true,
            title: "PushT state".to_string(),
            description: "A T-shaped block, a round pusher and the T-shaped target outline \
                          inside a square walled workspace."
                .to_string(),
        }
    }
}

/// Renders a state as a standalone SVG document (one `<svg>` element, no XML prolog).
///
/// Non-finite coordinates are drawn at 0 so the output is always well-formed.
pub fn render_svg(block: Pose, pusher: [f32; 2], opts: &SvgOptions) -> String {
    let size = opts.size_px.max(16) as f32;
    // World square shown: the walls' outer faces.
    let half = WALL_INNER + WALL_THICKNESS;
    let scale = size / (2.0 * half);
    let px = |p: [f32; 2]| -> (f32, f32) {
        let x = finite(p[0]);
        let y = finite(p[1]);
        ((x + half) * scale, (half - y) * scale)
    };
    let block = Pose { x: finite(block.x), y: finite(block.y), yaw: finite(block.yaw) };

    let mut s = String::with_capacity(2048);
    // Element ids for aria-labelledby, unique per picture so several pictures can sit inline
    // in one page: derived from what the picture shows.
    let id = format!(
        "pusht-{:016x}",
        fnv1a(&format!(
            "{}\u{0}{}\u{0}{:?}\u{0}{:?}\u{0}{:?}",
            opts.title, opts.description, block, pusher, opts.start_circle
        ))
    );
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{w}\" \
         viewBox=\"0 0 {w} {w}\" role=\"img\" aria-labelledby=\"{id}-title {id}-desc\">",
        w = fmt(size),
    );
    let _ = write!(
        s,
        "<title id=\"{id}-title\">{}</title><desc id=\"{id}-desc\">{}</desc>",
        escape(&opts.title),
        escape(&opts.description)
    );

    // Walls (the whole square), then the floor inside them.
    let _ = write!(
        s,
        "<rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{w}\" fill=\"{WALL_FILL}\"/>",
        w = fmt(size)
    );
    let (fx, fy) = px([-WALL_INNER, WALL_INNER]);
    let fw = 2.0 * WALL_INNER * scale;
    let _ = write!(
        s,
        "<rect x=\"{}\" y=\"{}\" width=\"{w}\" height=\"{w}\" fill=\"{FLOOR_FILL}\"/>",
        fmt(fx),
        fmt(fy),
        w = fmt(fw)
    );

    if let Some(r) = opts.start_circle.filter(|r| r.is_finite() && *r > 0.0) {
        let (cx, cy) = px([GOAL.x, GOAL.y]);
        let _ = write!(
            s,
            "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"none\" stroke=\"{TEXT_FILL}\" \
             stroke-width=\"1\" stroke-dasharray=\"4 4\" opacity=\"0.6\"/>",
            fmt(cx),
            fmt(cy),
            fmt(r * scale)
        );
    }

    // Goal outline, then the block, then the pusher on top.
    let _ = write!(
        s,
        "<polygon points=\"{}\" fill=\"none\" stroke=\"{GOAL_STROKE}\" stroke-width=\"2\" \
         stroke-dasharray=\"6 3\"/>",
        polygon(geom::t_outline_world(GOAL), &px)
    );
    let _ = write!(
        s,
        "<polygon points=\"{}\" fill=\"{BLOCK_FILL}\" stroke=\"{TEXT_FILL}\" stroke-width=\"1\"/>",
        polygon(geom::t_outline_world(block), &px)
    );
    let (cx, cy) = px(pusher);
    let _ = write!(
        s,
        "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"{PUSHER_FILL}\" stroke=\"{TEXT_FILL}\" \
         stroke-width=\"1\"/>",
        fmt(cx),
        fmt(cy),
        fmt(PUSHER_RADIUS * scale)
    );

    if opts.legend {
        let font = (size / 26.0).max(8.0);
        let x0 = WALL_THICKNESS * scale + 0.5 * font;
        let mut y = WALL_THICKNESS * scale + 1.2 * font;
        let entries = [
            ("pusher", PUSHER_FILL, false),
            ("T-block", BLOCK_FILL, false),
            ("target", GOAL_STROKE, true),
        ];
        let _ = write!(
            s,
            "<g font-family=\"sans-serif\" font-size=\"{}\" fill=\"{TEXT_FILL}\">",
            fmt(font)
        );
        for (label, colour, outline) in entries {
            let swatch = if outline {
                format!("fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\"")
            } else {
                format!("fill=\"{colour}\"")
            };
            let _ = write!(
                s,
                "<rect x=\"{}\" y=\"{}\" width=\"{w}\" height=\"{w}\" {swatch}/>\
                 <text x=\"{}\" y=\"{}\">{label}</text>",
                fmt(x0),
                fmt(y - 0.8 * font),
                fmt(x0 + 1.3 * font),
                fmt(y),
                w = fmt(0.8 * font)
            );
            y += 1.3 * font;
        }
        s.push_str("</g>");
    }

    s.push_str("</svg>");
    s
}

/// 64-bit FNV-1a: a stable, platform-independent hash for the element ids.
fn fnv1a(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn finite(v: f32) -> f32 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

/// Pixel coordinates with two decimals: short, and the same text on every platform.
fn fmt(v: f32) -> String {
    let r = (v * 100.0).round() / 100.0;
    let t = format!("{r:.2}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".to_string()
    } else {
        t.to_string()
    }
}

fn polygon(points: [[f32; 2]; 8], px: &dyn Fn([f32; 2]) -> (f32, f32)) -> String {
    let mut out = String::new();
    for (i, p) in points.iter().enumerate() {
        let (x, y) = px(*p);
        if i > 0 {
            out.push(' ');
        }
        let _ = write!(out, "{},{}", fmt(x), fmt(y));
    }
    out
}

/// Escapes text for XML character data and attribute values.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            // Characters XML 1.0 does not allow at all are dropped.
            c if (c as u32) < 0x20 && !matches!(c, '\t' | '\n' | '\r') => {}
            c => out.push(c),
        }
    }
    out
}
