//! Server-side SVG interval charts: a list of proportions (rates in [0, 1]), each with its
//! interval, drawn as points with whiskers along a curve; and a small version of the same
//! picture for small multiples.
//!
//! Every chart is a complete `<svg>` element with `role="img"`, a `<title>` and a `<desc>`
//! that spells out every plotted value, so a screen reader (and a reader without the
//! picture) gets the same numbers. Each point carries `data-label`, `data-rate` and
//! `data-ci` attributes holding the values it was drawn from. Coordinates are printed
//! with two decimals and everything is drawn in a fixed order, so the same data gives the
//! same bytes. Every word on the chart comes from its [`Labels`].
//!
//! Entry points: [`full`] and [`small`], both over a [`Chart`].

use std::fmt::Write;

/// One plotted point: a proportion with its interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// The point's name on the x axis.
    pub label: String,
    /// Successes and trials, when the value is a count's rate (for the description).
    pub count: Option<(u64, u64)>,
    /// The value, in [0, 1].
    pub rate: f64,
    /// Its interval.
    pub ci: [f64; 2],
}

/// The words a chart shows; each mark is drawn only when the chart has it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Labels {
    /// The y axis.
    pub y: String,
    /// The x axis.
    pub x: String,
    /// The interval's name in descriptions, e.g. `95% Wilson CI`.
    pub ci: String,
    /// The baseline's line, e.g. `floor` (its value is appended).
    pub baseline: String,
    /// The selected point's mark.
    pub selected: String,
    /// The flagged points' mark.
    pub flagged: String,
    /// The peak's name in the description.
    pub peak: String,
    /// The ceiling line's name.
    pub ceiling: String,
}

/// What one chart shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart<'a> {
    /// Prefix for the element ids inside the SVG; unique on the page.
    pub id: &'a str,
    /// The chart's accessible name.
    pub title: &'a str,
    /// The points, in order.
    pub points: &'a [Point],
    /// The point whose value is drawn as a dashed reference line.
    pub baseline: Option<usize>,
    /// The point marked with `labels.selected`.
    pub selected: Option<usize>,
    /// The points marked with `labels.flagged`.
    pub flagged: &'a [usize],
    /// The point drawn larger in the small chart.
    pub peak: Option<usize>,
    /// A reference value to draw as a dotted line.
    pub ceiling: Option<&'a Point>,
    /// A rate the y axis reaches at least (rounded up as the chart's own), so that charts
    /// drawn side by side or one after another share a scale.
    pub y_max: Option<f64>,
    /// The words.
    pub labels: &'a Labels,
}

/// Colours: a blue curve, text and rules in near-black and grey, and a red that is only
/// ever used together with a hollow marker and a text label (never colour alone).
const INK: &str = "#1b1f24";
const MUTED: &str = "#4d5661";
const RULE: &str = "#d0d7de";
const CURVE: &str = "#0b5cad";
const FLOOR: &str = "#7a4a00";
const CEILING: &str = "#1d6b34";
const REGRESS: &str = "#b3261e";

/// One layout of the full chart, in user units (the SVG scales to its box, so a unit is
/// about a CSS pixel where the layout is shown).
struct Layout {
    /// The id suffix and the class of this layout's `<svg>`.
    name: &'static str,
    w: f64,
    plot_h: f64,
    left: f64,
    right: f64,
    top: f64,
    /// The y axis's name: across the top left (true) or rotated beside the axis.
    y_title_on_top: bool,
}

/// For a screen that has 600 units and more for the chart.
const WIDE: Layout = Layout {
    name: "wide",
    w: 600.0,
    plot_h: 248.0,
    left: 56.0,
    right: 96.0,
    top: 40.0,
    y_title_on_top: false,
};
/// For a phone: 340 units (a 375px screen's column is about 350px), the same type sizes.
const NARROW: Layout = Layout {
    name: "narrow",
    w: 340.0,
    plot_h: 210.0,
    left: 46.0,
    right: 66.0,
    top: 40.0,
    y_title_on_top: true,
};

/// The type sizes: every word on a chart is at least [`TEXT`] units high.
const TEXT: f64 = 12.0;
const TICK: f64 = 13.0;
const MARK: f64 = 13.0;

/// The full chart twice: a wide layout and a narrow one for a phone, each a complete
/// `<svg>` (classes `chart-wide` and `chart-narrow`; the page's style shows one), with the
/// same marks and the same words at the same type size. Labels are placed where they
/// cover no point, whisker or other label (see [`Placer`]).
pub fn full(chart: &Chart) -> String {
    let mut s = full_in(chart, &WIDE);
    s.push_str(&full_in(chart, &NARROW));
    s
}

fn full_in(chart: &Chart, layout: &Layout) -> String {
    let (w, left, right, top) = (layout.w, layout.left, layout.right, layout.top);
    let count = chart.points.len().max(1);
    let band = (w - left - right) / count as f64;
    // The points' names: on one line when each fits its band; else on two alternating
    // rows when each fits two bands; else broken at spaces.
    let widest = chart.points.iter().map(|p| text_width(&p.label, TEXT, false)).fold(0.0, f64::max);
    let stagger = widest > band - 8.0 && widest <= 2.0 * band - 10.0;
    let names: Vec<Vec<String>> = chart
        .points
        .iter()
        .map(|p| {
            if widest <= band - 8.0 || stagger {
                vec![p.label.clone()]
            } else {
                p.label.split_whitespace().map(str::to_string).collect()
            }
        })
        .collect();
    let name_lines =
        if stagger { 2.2 } else { names.iter().map(Vec::len).max().unwrap_or(1).max(1) as f64 };
    let flag_under =
        !chart.flagged.is_empty() && text_width(&chart.labels.flagged, TEXT, false) <= band - 6.0;
    let legend = !chart.flagged.is_empty() && !flag_under;
    let name_y = top + layout.plot_h + 18.0;
    let flag_y = name_y + 14.0 * (name_lines - 1.0) + 16.0;
    let x_title_y = if flag_under { flag_y } else { name_y + 14.0 * (name_lines - 1.0) } + 20.0;
    let legend_y = x_title_y + 20.0;
    let h = (if legend { legend_y } else { x_title_y } + 10.0).round();
    let bottom = h - top - layout.plot_h;
    let frame = Frame::new(chart, w, h, [left, right, top, bottom]);
    let mut s = String::with_capacity(8 * 1024);
    let id = if layout.name == WIDE.name {
        chart.id.to_string()
    } else {
        format!("{}-{}", chart.id, layout.name)
    };
    open_svg(&mut s, chart, &id, &format!("chart chart-intervals chart-{}", layout.name), w, h);
    let mut placer = Placer::new([left + 2.0, 2.0, w - 2.0, top + layout.plot_h]);

    // Grid and y axis.
    let _ = write!(s, "<g class=\"axis\" font-size=\"{}\" fill=\"{MUTED}\">", n(TICK));
    for tick in frame.ticks() {
        let _ = write!(
            s,
            "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{RULE}\" stroke-width=\"1\"/>\
             <text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
            n(left),
            n(w - right),
            n(left - 8.0),
            n(frame.y_raw(tick) + 4.5),
            scale_label(tick),
            y = n(frame.y_raw(tick)),
        );
    }
    if layout.y_title_on_top {
        let title_y = 16.0;
        placer.block(Rect::text(4.0, title_y, &chart.labels.y, TICK, false, Anchor::Start), HARD);
        let _ = write!(s, "<text x=\"4\" y=\"{}\">{}</text>", n(title_y), escape(&chart.labels.y));
    } else {
        let _ = write!(
            s,
            "<text x=\"16\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 16 {})\">{}</text>",
            n(top + frame.plot_h / 2.0),
            n(top + frame.plot_h / 2.0),
            escape(&chart.labels.y)
        );
    }
    for (i, lines) in names.iter().enumerate() {
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" fill=\"{INK}\">",
            n(frame.x(i)),
            n(name_y + if stagger && i % 2 == 1 { 17.0 } else { 0.0 }),
        );
        for (k, line) in lines.iter().enumerate() {
            if k == 0 {
                s.push_str(&escape(line));
            } else {
                let _ =
                    write!(s, "<tspan x=\"{}\" dy=\"14\">{}</tspan>", n(frame.x(i)), escape(line));
            }
        }
        s.push_str("</text>");
    }
    let _ = write!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text></g>",
        n(left + frame.plot_w / 2.0),
        n(x_title_y),
        escape(&chart.labels.x)
    );

    // The baseline and the ceiling, labelled at the right edge (their value on a second
    // line when the margin is too narrow for one), kept apart when their values are close.
    let mut references: Vec<(f64, &str, &str, String, String)> = Vec::new();
    if let Some(base) = chart.baseline.and_then(|i| chart.points.get(i)) {
        references.push((base.rate, FLOOR, "6 4", chart.labels.baseline.clone(), pct(base.rate)));
    }
    if let Some(c) = chart.ceiling {
        references.push((c.rate, CEILING, "2 3", chart.labels.ceiling.clone(), pct(c.rate)));
    }
    let mut taken: Vec<Rect> = Vec::new();
    for (rate, colour, dash, name, value) in &references {
        let y = frame.y(*rate);
        let x1 = frame.left + frame.plot_w;
        let one = format!("{name} {value}");
        let lines = if text_width(&one, TEXT, false) <= right - 8.0 {
            vec![one]
        } else {
            vec![name.clone(), value.clone()]
        };
        // The first line's baseline: beside the line, moved down past a label above.
        let mut base = y + 4.0 - 7.0 * (lines.len() as f64 - 1.0);
        let height = 14.0 * (lines.len() as f64 - 1.0);
        let rect_at = |b: f64| Rect {
            x0: x1 + 6.0,
            y0: b - ASCENT * TEXT,
            x1: w,
            y1: b + height + DESCENT * TEXT,
        };
        while taken.iter().any(|r| r.overlap(&rect_at(base)) > 0.0) {
            base += 2.0;
        }
        taken.push(rect_at(base));
        placer.block(rect_at(base), HARD);
        placer.block(Rect { x0: frame.left, y0: y - 1.0, x1, y1: y + 1.0 }, LINE);
        let _ = write!(
            s,
            "<g class=\"reference\"><line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{colour}\" \
             stroke-width=\"1.5\" stroke-dasharray=\"{dash}\"/>\
             <text x=\"{}\" y=\"{}\" font-size=\"{}\" fill=\"{colour}\">",
            n(frame.left),
            n(x1),
            n(x1 + 6.0),
            n(base),
            n(TEXT),
            y = n(y),
        );
        for (k, line) in lines.iter().enumerate() {
            if k == 0 {
                s.push_str(&escape(line));
            } else {
                let _ =
                    write!(s, "<tspan x=\"{}\" dy=\"14\">{}</tspan>", n(x1 + 6.0), escape(line));
            }
        }
        s.push_str("</text></g>");
    }

    // What labels must not cover: every point, its whisker, the curve.
    let coords: Vec<(f64, f64, f64, f64)> = (0..chart.points.len())
        .map(|i| {
            let p = &chart.points[i];
            (frame.x(i), frame.y(p.rate), frame.y(p.ci[0]), frame.y(p.ci[1]))
        })
        .collect();
    for (i, &(x, y, lo, hi)) in coords.iter().enumerate() {
        let r = if chart.selected == Some(i) { 11.0 } else { 6.5 };
        placer.block(Rect { x0: x - r, y0: y - r, x1: x + r, y1: y + r }, HARD);
        placer.block(Rect { x0: x - 1.5, y0: hi, x1: x + 1.5, y1: lo }, WHISKER);
        for end in [lo, hi] {
            placer.block(Rect { x0: x - 6.5, y0: end - 1.5, x1: x + 6.5, y1: end + 1.5 }, WHISKER);
        }
        if let Some(&(x2, y2, _, _)) = coords.get(i + 1) {
            let steps = (((x2 - x).powi(2) + (y2 - y).powi(2)).sqrt() / 4.0).ceil().max(1.0);
            for k in 0..=(steps as usize) {
                let t = k as f64 / steps;
                let (cx, cy) = (x + t * (x2 - x), y + t * (y2 - y));
                placer.block(Rect { x0: cx - 1.5, y0: cy - 1.5, x1: cx + 1.5, y1: cy + 1.5 }, LINE);
            }
        }
    }
    // The selected mark first, then each point's value.
    let selected_at = chart.selected.and_then(|i| coords.get(i)).map(|&(x, _, lo, hi)| {
        let word = &chart.labels.selected;
        let candidates = [
            (x, hi - 7.0, Anchor::Middle),
            (x - 6.0, hi - 7.0, Anchor::Start),
            (x + 6.0, hi - 7.0, Anchor::End),
            (x, lo + 16.0, Anchor::Middle),
            (x - 6.0, lo + 16.0, Anchor::Start),
            (x + 6.0, lo + 16.0, Anchor::End),
            (x, hi - 22.0, Anchor::Middle),
            (x, lo + 31.0, Anchor::Middle),
        ];
        // Kept well apart from the other points' values, so that it reads as this point's.
        placer.place(&candidates, word, MARK, true, 12.0)
    });
    let value_at: Vec<(f64, f64, Anchor)> = coords
        .iter()
        .enumerate()
        .map(|(i, &(x, y, lo, hi))| {
            let d = if chart.selected == Some(i) { 14.0 } else { 9.0 };
            let candidates = [
                (x + d, y + 4.0, Anchor::Start),
                (x - d, y + 4.0, Anchor::End),
                (x + d, y - 6.0, Anchor::Start),
                (x - d, y - 6.0, Anchor::End),
                (x + d, y + 15.0, Anchor::Start),
                (x - d, y + 15.0, Anchor::End),
                (x, hi - 6.0, Anchor::Middle),
                (x, lo + 15.0, Anchor::Middle),
                (x, hi - 20.0, Anchor::Middle),
                (x, lo + 29.0, Anchor::Middle),
            ];
            placer.place(&candidates, &pct(chart.points[i].rate), TEXT, false, 2.0)
        })
        .collect();

    // The curve, then each point on top of it.
    let _ = write!(
        s,
        "<polyline class=\"curve\" fill=\"none\" stroke=\"{CURVE}\" stroke-width=\"2\" points=\"{}\"/>",
        frame.polyline()
    );
    for (i, p) in chart.points.iter().enumerate() {
        let flagged = chart.flagged.contains(&i);
        let selected = chart.selected == Some(i);
        let (x, y, lo, hi) = coords[i];
        let mut class = String::from("point");
        if selected {
            class.push_str(" selected");
        }
        if flagged {
            class.push_str(" flagged");
        }
        let _ = write!(
            s,
            "<g class=\"{class}\" data-label=\"{}\" data-rate=\"{}\" data-ci=\"{} {}\">\
             <title>{}</title>",
            escape(&p.label),
            p.rate,
            p.ci[0],
            p.ci[1],
            escape(&point_text(p, &chart.labels.ci))
        );
        let colour = if flagged { REGRESS } else { CURVE };
        let _ = write!(
            s,
            "<line x1=\"{x}\" y1=\"{lo}\" x2=\"{x}\" y2=\"{hi}\" stroke=\"{colour}\" stroke-width=\"1.5\"/>\
             <line x1=\"{}\" y1=\"{lo}\" x2=\"{}\" y2=\"{lo}\" stroke=\"{colour}\" stroke-width=\"1.5\"/>\
             <line x1=\"{}\" y1=\"{hi}\" x2=\"{}\" y2=\"{hi}\" stroke=\"{colour}\" stroke-width=\"1.5\"/>",
            n(x - 6.0),
            n(x + 6.0),
            n(x - 6.0),
            n(x + 6.0),
            x = n(x),
            lo = n(lo),
            hi = n(hi),
        );
        if flagged {
            let _ = write!(
                s,
                "<circle cx=\"{}\" cy=\"{}\" r=\"5\" fill=\"#ffffff\" stroke=\"{REGRESS}\" stroke-width=\"2\"/>",
                n(x),
                n(y)
            );
        } else {
            let _ = write!(s, "<circle cx=\"{}\" cy=\"{}\" r=\"5\" fill=\"{CURVE}\"/>", n(x), n(y));
        }
        let (vx, vy, anchor) = value_at[i];
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"{}\"{} font-size=\"{}\" fill=\"{INK}\">{}</text>",
            n(vx),
            n(vy),
            anchor.attr(),
            n(TEXT),
            pct(p.rate)
        );
        if let (true, Some((sx, sy, anchor))) = (selected, selected_at) {
            let _ = write!(
                s,
                "<circle cx=\"{}\" cy=\"{}\" r=\"9.5\" fill=\"none\" stroke=\"{INK}\" stroke-width=\"1.5\"/>\
                 <text x=\"{}\" y=\"{}\"{} font-size=\"{}\" font-weight=\"600\" fill=\"{INK}\">{}</text>",
                n(x),
                n(y),
                n(sx),
                n(sy),
                anchor.attr(),
                n(MARK),
                escape(&chart.labels.selected)
            );
        }
        if flagged && flag_under {
            // Under the point's name, where no line or label of the plot can cross it.
            let _ = write!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"{}\" fill=\"{REGRESS}\">{}</text>",
                n(x),
                n(flag_y),
                n(TEXT),
                escape(&chart.labels.flagged)
            );
        }
        s.push_str("</g>");
    }
    if legend {
        // Too narrow to name each flagged point: the hollow marker, named once.
        let _ = write!(
            s,
            "<g class=\"legend\"><circle cx=\"{}\" cy=\"{}\" r=\"5\" fill=\"#ffffff\" stroke=\"{REGRESS}\" stroke-width=\"2\"/>\
             <text x=\"{}\" y=\"{}\" font-size=\"{}\" fill=\"{REGRESS}\">{}</text></g>",
            n(left + 7.0),
            n(legend_y - 4.0),
            n(left + 18.0),
            n(legend_y),
            n(TEXT),
            escape(&chart.labels.flagged)
        );
    }
    s.push_str("</svg>");
    s
}

/// How far a line of text reaches above and below its baseline, in ems (a generous
/// font's: the box a browser gives a text element).
const ASCENT: f64 = 0.96;
const DESCENT: f64 = 0.26;

/// How much covering each kind of mark costs a label, per unit of area.
const HARD: f64 = 1000.0;
const WHISKER: f64 = 100.0;
const LINE: f64 = 3.0;

/// The width of `text` at `size`, from a wide sans-serif's advances (DejaVu Sans, the
/// widest common system font), so a label takes no less room than it will.
fn text_width(text: &str, size: f64, bold: bool) -> f64 {
    let em: f64 = text
        .chars()
        .map(|c| match c {
            '0'..='9' => 0.64,
            '.' | ',' | ':' | ';' | ' ' | '·' | '\'' | '|' => 0.33,
            'i' | 'j' | 'l' | 'I' => 0.30,
            'f' | 't' | 'r' => 0.42,
            'm' | 'w' | 'M' | 'W' => 0.98,
            '%' => 0.96,
            c if c.is_uppercase() => 0.76,
            _ => 0.64,
        })
        .sum();
    em * size * if bold { 1.08 } else { 1.0 }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Anchor {
    Start,
    Middle,
    End,
}

impl Anchor {
    fn attr(self) -> &'static str {
        match self {
            Anchor::Start => "",
            Anchor::Middle => " text-anchor=\"middle\"",
            Anchor::End => " text-anchor=\"end\"",
        }
    }
}

/// A box in user units.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    /// The box of one line of `text` with its baseline at (`x`, `y`).
    fn text(x: f64, y: f64, text: &str, size: f64, bold: bool, anchor: Anchor) -> Rect {
        let w = text_width(text, size, bold);
        let x0 = match anchor {
            Anchor::Start => x,
            Anchor::Middle => x - w / 2.0,
            Anchor::End => x - w,
        };
        Rect { x0, y0: y - ASCENT * size, x1: x0 + w, y1: y + DESCENT * size }
    }

    fn overlap(&self, other: &Rect) -> f64 {
        let w = self.x1.min(other.x1) - self.x0.max(other.x0);
        let h = self.y1.min(other.y1) - self.y0.max(other.y0);
        if w > 0.0 && h > 0.0 {
            w * h
        } else {
            0.0
        }
    }

    fn inside(&self, [x0, y0, x1, y1]: [f64; 4]) -> bool {
        self.x0 >= x0 && self.y0 >= y0 && self.x1 <= x1 && self.y1 <= y1
    }
}

/// Places labels one by one: each at the first of its candidate positions that covers
/// nothing, else at the one that covers least (weighted by what it covers); a placed
/// label is then covered by no later one.
struct Placer {
    /// Where a label may go: x0, y0, x1, y1.
    area: [f64; 4],
    blocked: Vec<(Rect, f64)>,
}

impl Placer {
    fn new(area: [f64; 4]) -> Placer {
        Placer { area, blocked: Vec::new() }
    }

    fn block(&mut self, rect: Rect, weight: f64) {
        self.blocked.push((rect, weight));
    }

    fn place(
        &mut self,
        candidates: &[(f64, f64, Anchor)],
        text: &str,
        size: f64,
        bold: bool,
        air: f64,
    ) -> (f64, f64, Anchor) {
        let mut best: Option<(f64, usize)> = None;
        for (k, &(x, y, anchor)) in candidates.iter().enumerate() {
            let rect = Rect::text(x, y, text, size, bold, anchor);
            let outside = if rect.inside(self.area) { 0.0 } else { 1e9 };
            let cost: f64 = outside
                + self.blocked.iter().map(|(r, weight)| r.overlap(&rect) * weight).sum::<f64>();
            if best.is_none_or(|(c, _)| cost < c) {
                best = Some((cost, k));
            }
            if cost == 0.0 {
                break;
            }
        }
        let (x, y, anchor) = candidates[best.map_or(0, |(_, k)| k)];
        // Air around a placed label (`air` on either side).
        let r = Rect::text(x, y, text, size, bold, anchor);
        self.block(Rect { x0: r.x0 - air, y0: r.y0 - 1.0, x1: r.x1 + air, y1: r.y1 + 1.0 }, HARD);
        (x, y, anchor)
    }
}

/// The same curve, small: whiskers, the baseline, and the peak drawn larger (the page names
/// it in the caption under the picture).
pub fn small(chart: &Chart) -> String {
    // Small enough that two fit side by side on a phone at their own size, so the words
    // keep the type size of the full chart.
    let (w, h) = (160.0, 100.0);
    let (left, right) = (34.0, 8.0);
    let frame = Frame::new(chart, w, h, [left, right, 8.0, 20.0]);
    let mut s = String::with_capacity(4 * 1024);
    open_svg(&mut s, chart, chart.id, "chart chart-small", w, h);
    let _ = write!(s, "<g font-size=\"{}\" fill=\"{MUTED}\">", n(TEXT));
    let ticks = frame.ticks();
    for tick in [ticks[0], ticks[ticks.len() - 1]] {
        let _ = write!(
            s,
            "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{RULE}\"/>\
             <text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
            n(left),
            n(w - right),
            n(left - 4.0),
            n(frame.y_raw(tick) + 4.0),
            scale_label(tick),
            y = n(frame.y_raw(tick)),
        );
    }
    // Name the first and the last point under the axis, each inside the picture: the first
    // from its point rightwards, the last leftwards, when they do not meet.
    let last = chart.points.len().saturating_sub(1);
    let first_end = chart.points.first().map_or(0.0, |p| {
        let x = (frame.x(0) - 6.0).max(2.0);
        let _ = write!(s, "<text x=\"{}\" y=\"{}\">{}</text>", n(x), n(h - 4.0), escape(&p.label));
        x + text_width(&p.label, TEXT, false)
    });
    if let (true, Some(p)) = (last > 0, chart.points.get(last)) {
        let x = (frame.x(last) + 6.0).min(w - 2.0);
        if x - text_width(&p.label, TEXT, false) > first_end + 4.0 {
            let _ = write!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
                n(x),
                n(h - 4.0),
                escape(&p.label)
            );
        }
    }
    s.push_str("</g>");
    if let Some(base) = chart.baseline.and_then(|i| chart.points.get(i)) {
        let y = n(frame.y(base.rate));
        let _ = write!(
            s,
            "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{FLOOR}\" stroke-dasharray=\"4 3\"/>",
            n(left),
            n(w - right)
        );
    }
    let _ = write!(
        s,
        "<polyline fill=\"none\" stroke=\"{CURVE}\" stroke-width=\"1.5\" points=\"{}\"/>",
        frame.polyline()
    );
    for (i, p) in chart.points.iter().enumerate() {
        let (x, y) = (n(frame.x(i)), n(frame.y(p.rate)));
        let (lo, hi) = (n(frame.y(p.ci[0])), n(frame.y(p.ci[1])));
        let peak = chart.peak == Some(i);
        let _ = write!(
            s,
            "<g class=\"point{}\" data-label=\"{}\" data-rate=\"{}\" data-ci=\"{} {}\"><title>{}</title>\
             <line x1=\"{x}\" y1=\"{lo}\" x2=\"{x}\" y2=\"{hi}\" stroke=\"{CURVE}\" stroke-width=\"1\"/>\
             <circle cx=\"{x}\" cy=\"{y}\" r=\"{}\" fill=\"{}\" stroke=\"{CURVE}\" stroke-width=\"1.5\"/></g>",
            if peak { " peak" } else { "" },
            escape(&p.label),
            p.rate,
            p.ci[0],
            p.ci[1],
            escape(&point_text(p, &chart.labels.ci)),
            if peak { "4.5" } else { "2.5" },
            if peak { INK } else { CURVE },
        );
    }
    s.push_str("</svg>");
    s
}

/// The plot area and the mapping from data to user units.
struct Frame<'a> {
    chart: &'a Chart<'a>,
    left: f64,
    top: f64,
    plot_w: f64,
    plot_h: f64,
    /// The top of the y axis (a rate).
    y_max: f64,
}

impl<'a> Frame<'a> {
    fn new(chart: &'a Chart<'a>, w: f64, h: f64, [left, right, top, bottom]: [f64; 4]) -> Self {
        let highest = chart
            .points
            .iter()
            .chain(chart.ceiling)
            .map(|p| p.ci[1].max(p.rate))
            .chain(chart.y_max)
            .fold(0.0, f64::max);
        // Round up to the next 10% with some head room, at least 20%, at most 100%; above
        // 60% the grid is every 20%, so round up to an even number of tenths.
        let mut tenths = ((highest + 0.04) * 10.0).ceil().clamp(2.0, 10.0);
        if tenths > 6.0 && tenths % 2.0 == 1.0 {
            tenths += 1.0;
        }
        let y_max = tenths / 10.0;
        Frame { chart, left, top, plot_w: w - left - right, plot_h: h - top - bottom, y_max }
    }

    /// Centre of point `i`'s band.
    fn x(&self, i: usize) -> f64 {
        let band = self.plot_w / self.chart.points.len().max(1) as f64;
        self.left + (i as f64 + 0.5) * band
    }

    /// y of a rate, clamped into the plot.
    fn y(&self, rate: f64) -> f64 {
        let rate = if rate.is_finite() { rate.clamp(0.0, self.y_max) } else { 0.0 };
        self.y_raw(rate)
    }

    fn y_raw(&self, rate: f64) -> f64 {
        self.top + self.plot_h * (1.0 - rate / self.y_max)
    }

    /// Grid values: every 10% up to 60%, every 20% above.
    fn ticks(&self) -> Vec<f64> {
        let step = if self.y_max <= 0.6 { 1 } else { 2 };
        let tenths = (self.y_max * 10.0).round() as usize;
        (0..=tenths).step_by(step).map(|t| t as f64 / 10.0).collect()
    }

    fn polyline(&self) -> String {
        let points: Vec<String> = (0..self.chart.points.len())
            .map(|i| format!("{},{}", n(self.x(i)), n(self.y(self.chart.points[i].rate))))
            .collect();
        points.join(" ")
    }
}

fn open_svg(s: &mut String, chart: &Chart, id: &str, class: &str, w: f64, h: f64) {
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"{class}\" width=\"{w}\" height=\"{h}\" \
         viewBox=\"0 0 {w} {h}\" role=\"img\" aria-labelledby=\"{id}-title {id}-desc\" \
         font-family=\"system-ui, sans-serif\">\
         <title id=\"{id}-title\">{}</title><desc id=\"{id}-desc\">{}</desc>",
        escape(chart.title),
        escape(&describe(chart)),
        w = n(w),
        h = n(h),
    );
}

/// The chart in words: every plotted value, the marks, and the reference lines.
fn describe(chart: &Chart) -> String {
    let labels = chart.labels;
    let mut parts: Vec<String> = chart.points.iter().map(|p| point_text(p, &labels.ci)).collect();
    if let Some(p) = chart.selected.and_then(|i| chart.points.get(i)) {
        parts.push(format!("Marked {}: {}", labels.selected, p.label));
    }
    let flagged: Vec<&str> = chart
        .flagged
        .iter()
        .filter_map(|&i| chart.points.get(i).map(|p| p.label.as_str()))
        .collect();
    if !flagged.is_empty() {
        parts.push(format!("Marked {}: {}", labels.flagged, flagged.join(", ")));
    }
    if let Some(p) = chart.peak.and_then(|i| chart.points.get(i)) {
        parts.push(format!("{}: {}", labels.peak, p.label));
    }
    if let Some(base) = chart.baseline.and_then(|i| chart.points.get(i)) {
        parts.push(format!("Dashed line: {} at {}", labels.baseline, pct(base.rate)));
    }
    if let Some(c) = chart.ceiling {
        parts.push(format!("Dotted line: {}, {}", labels.ceiling, point_text(c, &labels.ci)));
    }
    parts.join(". ") + "."
}

/// `step 1: 35/200 = 17.5%, 95% CI [13.0%, 23.5%]` (the count when there is one).
fn point_text(p: &Point, ci: &str) -> String {
    let count = p.count.map_or(String::new(), |(k, n)| format!("{k}/{n} = "));
    format!("{}: {count}{}, {ci} [{}, {}]", p.label, pct(p.rate), pct(p.ci[0]), pct(p.ci[1]))
}

/// A tick of the y axis, as a percentage: marked as printed (the scale is the tool's, not
/// a number typed on the page), inside the chart's own marks.
fn scale_label(tick: f64) -> String {
    crate::prose::markers::BOUND.around(&format!("{}%", (tick * 100.0).round()))
}

/// A rate as a percentage with one decimal: `0.175` → `17.5%`.
pub fn pct(rate: f64) -> String {
    format!("{:.1}%", 100.0 * rate)
}

/// A coordinate with at most two decimals, the same text on every platform.
fn n(v: f64) -> String {
    let v = if v.is_finite() { (v * 100.0).round() / 100.0 } else { 0.0 };
    let t = format!("{v:.2}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".to_string()
    } else {
        t.to_string()
    }
}

/// Escape text for XML character data and attribute values: `&`, `<`, `>`, `"` and `'`
/// escaped, and the control characters XML 1.0 forbids dropped.
fn escape(text: &str) -> String {
    let allowed: String =
        text.chars().filter(|&c| c >= ' ' || matches!(c, '\t' | '\n' | '\r')).collect();
    let mut out = String::with_capacity(allowed.len());
    // Writing to a String cannot fail.
    let _ = pulldown_cmark_escape::escape_html(&mut out, &allowed);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(label: &str, k: u64) -> Point {
        let rate = k as f64 / 200.0;
        Point { label: label.into(), count: Some((k, 200)), rate, ci: [rate - 0.03, rate + 0.03] }
    }

    fn labels() -> Labels {
        Labels {
            y: "success rate".into(),
            x: "step".into(),
            ci: "95% CI".into(),
            baseline: "floor".into(),
            selected: "chosen".into(),
            flagged: "worse".into(),
            peak: "Peak".into(),
            ceiling: "ceiling".into(),
        }
    }

    #[test]
    fn full_marks_selected_flagged_and_baseline_with_the_given_words() {
        let points = vec![point("A", 10), point("B", 40), point("C", 60), point("D<3>", 50)];
        let labels = labels();
        let chart = Chart {
            id: "c",
            title: "T",
            points: &points,
            baseline: Some(0),
            selected: Some(2),
            flagged: &[3],
            peak: Some(2),
            ceiling: None,
            y_max: None,
            labels: &labels,
        };
        let svg = full(&chart);
        assert!(svg.starts_with("<svg"), "{svg}");
        assert!(svg.contains("<g class=\"point selected\" data-label=\"C\""), "{svg}");
        assert!(svg.contains("<g class=\"point flagged\" data-label=\"D&lt;3&gt;\""), "{svg}");
        assert!(svg.contains(">worse</text>") && svg.contains(">chosen</text>"), "{svg}");
        assert!(svg.contains(">floor 5.0%</text>"), "{svg}");
        assert!(svg.contains("B: 40/200 = 20.0%, 95% CI [17.0%, 23.0%]"), "{svg}");
        assert!(!svg.contains("Dotted line"), "no ceiling, no line: {svg}");
        assert_eq!(full(&chart), svg, "the same data gives the same bytes");
    }

    #[test]
    fn labels_are_escaped_for_xml_and_lose_control_characters() {
        let points = vec![point("A \"q\" & 'b'\u{1}", 10)];
        let labels = labels();
        let chart = Chart {
            id: "c",
            title: "T",
            points: &points,
            baseline: None,
            selected: None,
            flagged: &[],
            peak: None,
            ceiling: None,
            y_max: None,
            labels: &labels,
        };
        let svg = full(&chart);
        assert!(svg.contains("data-label=\"A &quot;q&quot; &amp; &#39;b&#39;\""), "{svg}");
        assert!(!svg.contains('\u{1}'), "{svg}");
    }

    #[test]
    fn marks_are_drawn_only_when_given() {
        let points = vec![point("A", 10), point("B", 40)];
        let labels = labels();
        let ceiling = point("top", 120);
        let chart = Chart {
            id: "c",
            title: "T",
            points: &points,
            baseline: None,
            selected: None,
            flagged: &[],
            peak: None,
            ceiling: Some(&ceiling),
            y_max: None,
            labels: &labels,
        };
        let svg = full(&chart);
        assert!(!svg.contains("selected") && !svg.contains("flagged"), "{svg}");
        assert!(!svg.contains("Dashed line"), "{svg}");
        assert!(svg.contains(">ceiling 60.0%</text>"), "{svg}");
        let small_svg = small(&Chart { peak: Some(1), ..chart });
        assert!(small_svg.contains("<g class=\"point peak\" data-label=\"B\""), "{small_svg}");
    }

    /// The estimated box of every `<text>` of `svg` (one line each) and of every circle.
    fn boxes(svg: &str) -> (Vec<(String, Rect)>, Vec<Rect>) {
        let doc = roxmltree::Document::parse(svg).unwrap();
        let num = |n: roxmltree::Node, a: &str| n.attribute(a).map(|v| v.parse::<f64>().unwrap());
        let mut texts = Vec::new();
        let mut circles = Vec::new();
        for node in doc.descendants().filter(|n| n.is_element()) {
            match node.tag_name().name() {
                "text" if node.attribute("transform").is_none() => {
                    let size = node.ancestors().find_map(|a| num(a, "font-size")).unwrap_or(TEXT);
                    let anchor = match node.attribute("text-anchor") {
                        Some("middle") => Anchor::Middle,
                        Some("end") => Anchor::End,
                        _ => Anchor::Start,
                    };
                    let text: String = node
                        .children()
                        .filter(|c| c.is_text())
                        .map(|c| c.text().unwrap())
                        .collect();
                    let bold = node.attribute("font-weight").is_some();
                    let (x, y) = (num(node, "x").unwrap(), num(node, "y").unwrap());
                    texts.push((text.clone(), Rect::text(x, y, &text, size, bold, anchor)));
                }
                "circle" => {
                    let (x, y, r) = (
                        num(node, "cx").unwrap(),
                        num(node, "cy").unwrap(),
                        num(node, "r").unwrap(),
                    );
                    circles.push(Rect { x0: x - r, y0: y - r, x1: x + r, y1: y + r });
                }
                _ => {}
            }
        }
        (texts, circles)
    }

    #[test]
    fn labels_cover_no_point_and_no_other_label_even_when_points_crowd() {
        // Close rates, the selected point between higher ones, flagged points beside it.
        let points: Vec<Point> = [40, 46, 44, 45, 47, 43]
            .iter()
            .enumerate()
            .map(|(i, &k)| point(&format!("step {i}"), k))
            .collect();
        let labels = labels();
        let ceiling = point("top", 50);
        let chart = Chart {
            id: "c",
            title: "T",
            points: &points,
            baseline: Some(0),
            selected: Some(2),
            flagged: &[2, 5],
            peak: Some(4),
            ceiling: Some(&ceiling),
            y_max: None,
            labels: &labels,
        };
        let both = full(&chart);
        let at = both.find("</svg>").unwrap() + "</svg>".len();
        for svg in [&both[..at], &both[at..]] {
            assert!(svg.starts_with("<svg"), "{svg}");
            let (texts, circles) = boxes(svg);
            assert!(texts.iter().any(|(t, _)| t == "chosen"), "{svg}");
            for (k, (a, ra)) in texts.iter().enumerate() {
                for (b, rb) in &texts[k + 1..] {
                    assert_eq!(ra.overlap(rb), 0.0, "`{a}` and `{b}` overlap in {svg}");
                }
                for c in &circles {
                    assert_eq!(ra.overlap(c), 0.0, "`{a}` covers a point in {svg}");
                }
            }
        }
    }

    #[test]
    fn charts_given_one_y_max_share_their_scale() {
        let labels = labels();
        let low = vec![point("A", 10), point("B", 20)];
        let high = vec![point("A", 10), point("B", 90)];
        let ticks = |points: &[Point], y_max| {
            let chart = Chart {
                id: "c",
                title: "T",
                points,
                baseline: None,
                selected: None,
                flagged: &[],
                peak: None,
                ceiling: None,
                y_max,
                labels: &labels,
            };
            let svg = small(&chart);
            svg.matches("text-anchor=\"end\">").count();
            svg[svg.find("<g").unwrap()..svg.find("</g>").unwrap()].to_string()
        };
        assert_ne!(ticks(&low, None), ticks(&high, None), "each its own scale");
        assert_eq!(ticks(&low, Some(0.5)), ticks(&high, Some(0.5)), "one scale");
    }
}
