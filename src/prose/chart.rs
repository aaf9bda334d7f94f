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

/// The full chart: 600 × 360 user units, scaled to the page's width by CSS.
pub fn full(chart: &Chart) -> String {
    let (w, h) = (600.0, 360.0);
    let (left, right, top, bottom) = (56.0, 96.0, 40.0, 72.0);
    let frame = Frame::new(chart, w, h, [left, right, top, bottom]);
    let mut s = String::with_capacity(8 * 1024);
    open_svg(&mut s, chart, "chart chart-intervals", w, h);

    // Grid and y axis.
    let _ = write!(s, "<g class=\"axis\" font-size=\"13\" fill=\"{MUTED}\">");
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
    let _ = write!(
        s,
        "<text x=\"16\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 16 {})\">{}</text>",
        n(top + frame.plot_h / 2.0),
        n(top + frame.plot_h / 2.0),
        escape(&chart.labels.y)
    );
    for (i, p) in chart.points.iter().enumerate() {
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" fill=\"{INK}\">{}</text>",
            n(frame.x(i)),
            n(h - bottom + 20.0),
            escape(&p.label)
        );
    }
    let _ = write!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text></g>",
        n(left + frame.plot_w / 2.0),
        n(h - 10.0),
        escape(&chart.labels.x)
    );

    // The baseline and the ceiling, labelled at the right edge.
    if let Some(base) = chart.baseline.and_then(|i| chart.points.get(i)) {
        let label = format!("{} {}", chart.labels.baseline, pct(base.rate));
        reference_line(&mut s, &frame, base.rate, FLOOR, "6 4", &label);
    }
    if let Some(c) = chart.ceiling {
        let label = format!("{} {}", chart.labels.ceiling, pct(c.rate));
        reference_line(&mut s, &frame, c.rate, CEILING, "2 3", &label);
    }

    // The curve, then each point on top of it.
    let _ = write!(
        s,
        "<polyline class=\"curve\" fill=\"none\" stroke=\"{CURVE}\" stroke-width=\"2\" points=\"{}\"/>",
        frame.polyline()
    );
    for (i, p) in chart.points.iter().enumerate() {
        let flagged = chart.flagged.contains(&i);
        let selected = chart.selected == Some(i);
        let (x, y, lo, hi) = (frame.x(i), frame.y(p.rate), frame.y(p.ci[0]), frame.y(p.ci[1]));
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
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"{}\" font-size=\"12\" fill=\"{INK}\">{}</text>",
            n(x + 9.0),
            n(y - 6.0),
            pct(p.rate)
        );
        if selected {
            let _ = write!(
                s,
                "<circle cx=\"{}\" cy=\"{}\" r=\"9.5\" fill=\"none\" stroke=\"{INK}\" stroke-width=\"1.5\"/>\
                 <text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"13\" font-weight=\"600\" fill=\"{INK}\">{}</text>",
                n(x),
                n(y),
                n(x),
                n(hi - 8.0),
                escape(&chart.labels.selected)
            );
        }
        if flagged {
            // Under the point's name, where no line or label of the plot can cross it.
            let _ = write!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"12\" fill=\"{REGRESS}\">{}</text>",
                n(x),
                n(h - bottom + 36.0),
                escape(&chart.labels.flagged)
            );
        }
        s.push_str("</g>");
    }
    s.push_str("</svg>");
    s
}

/// The same curve, small: whiskers, the baseline, and the peak drawn larger (the page names
/// it in the caption under the picture).
pub fn small(chart: &Chart) -> String {
    let (w, h) = (220.0, 120.0);
    let frame = Frame::new(chart, w, h, [30.0, 10.0, 10.0, 22.0]);
    let mut s = String::with_capacity(4 * 1024);
    open_svg(&mut s, chart, "chart chart-small", w, h);
    let _ = write!(s, "<g font-size=\"11\" fill=\"{MUTED}\">");
    let ticks = frame.ticks();
    for tick in [ticks[0], ticks[ticks.len() - 1]] {
        let _ = write!(
            s,
            "<line x1=\"30\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{RULE}\"/>\
             <text x=\"26\" y=\"{}\" text-anchor=\"end\">{}</text>",
            n(w - 10.0),
            n(frame.y_raw(tick) + 4.0),
            scale_label(tick),
            y = n(frame.y_raw(tick)),
        );
    }
    // Name the first and the last point under the axis.
    let last = chart.points.len().saturating_sub(1);
    for i in if last > 0 { vec![0, last] } else { vec![0] } {
        if let Some(p) = chart.points.get(i) {
            let _ = write!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                n(frame.x(i)),
                n(h - 6.0),
                escape(&p.label)
            );
        }
    }
    s.push_str("</g>");
    if let Some(base) = chart.baseline.and_then(|i| chart.points.get(i)) {
        let y = n(frame.y(base.rate));
        let _ = write!(
            s,
            "<line x1=\"30\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{FLOOR}\" stroke-dasharray=\"4 3\"/>",
            n(w - 10.0)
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

fn open_svg(s: &mut String, chart: &Chart, class: &str, w: f64, h: f64) {
    let id = chart.id;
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

fn reference_line(s: &mut String, frame: &Frame, rate: f64, colour: &str, dash: &str, label: &str) {
    let y = frame.y(rate);
    let x2 = frame.left + frame.plot_w;
    let _ = write!(
        s,
        "<g class=\"reference\"><line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{colour}\" \
         stroke-width=\"1.5\" stroke-dasharray=\"{dash}\"/>\
         <text x=\"{}\" y=\"{}\" font-size=\"12\" fill=\"{colour}\">{}</text></g>",
        n(frame.left),
        n(x2),
        n(x2 + 6.0),
        n(y + 4.0),
        escape(label),
        y = n(y),
    );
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
            labels: &labels,
        };
        let svg = full(&chart);
        assert!(!svg.contains("selected") && !svg.contains("flagged"), "{svg}");
        assert!(!svg.contains("Dashed line"), "{svg}");
        assert!(svg.contains(">ceiling 60.0%</text>"), "{svg}");
        let small_svg = small(&Chart { peak: Some(1), ..chart });
        assert!(small_svg.contains("<g class=\"point peak\" data-label=\"B\""), "{small_svg}");
    }
}
