//! Server-side SVG charts for the chapter page: the recovery chart (success rate per round
//! with Wilson whiskers) and its small multiple (one seed's curve and its peak).
//!
//! Every chart is a complete `<svg>` element with `role="img"`, a `<title>` and a `<desc>`
//! that spells out every plotted value, so a screen reader (and a reader without the
//! picture) gets the same numbers. Each plotted round carries `data-round`, `data-rate`
//! and `data-ci` attributes holding the values it was drawn from. Coordinates are printed
//! with two decimals and everything is drawn in a fixed order, so the same data gives the
//! same bytes.
//!
//! Entry points: [`recovery`] and [`small_multiple`], both over a [`Chart`].

use std::fmt::Write;

/// One plotted round: a success rate with its 95% Wilson interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// The round's name, e.g. `BC` or `DAgger 2`.
    pub label: String,
    /// Successes.
    pub k: usize,
    /// Episodes.
    pub n: usize,
    /// k / n.
    pub rate: f64,
    /// The 95% Wilson interval of the rate.
    pub ci: [f64; 2],
}

/// What a chart of one seed shows. `rounds[0]` is the baseline (BC): its rate is drawn as
/// the floor.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart<'a> {
    /// Prefix for the element ids inside the SVG; unique on the page.
    pub id: &'a str,
    /// The chart's accessible name.
    pub title: &'a str,
    /// The rounds, in order.
    pub rounds: &'a [Point],
    /// The round marked "best · selected" (chosen on the validation split).
    pub selected: usize,
    /// Rounds after the selected one that are marked as regressing.
    pub regressing: &'a [usize],
    /// The round with the highest test rate (ties: the earliest).
    pub peak: usize,
    /// A measured ceiling to draw as a line, when the data has one.
    pub ceiling: Option<&'a Point>,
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
pub fn recovery(chart: &Chart) -> String {
    let (w, h) = (600.0, 360.0);
    let (left, right, top, bottom) = (56.0, 96.0, 40.0, 72.0);
    let frame = Frame::new(chart, w, h, [left, right, top, bottom]);
    let mut s = String::with_capacity(8 * 1024);
    open_svg(&mut s, chart, "chart chart-recovery", w, h);

    // Grid and y axis.
    let _ = write!(s, "<g class=\"axis\" font-size=\"13\" fill=\"{MUTED}\">");
    for tick in frame.ticks() {
        let _ = write!(
            s,
            "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{RULE}\" stroke-width=\"1\"/>\
             <text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}%</text>",
            n(left),
            n(w - right),
            n(left - 8.0),
            n(frame.y_raw(tick) + 4.5),
            (tick * 100.0).round(),
            y = n(frame.y_raw(tick)),
        );
    }
    let _ = write!(
        s,
        "<text x=\"16\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 16 {})\">test success rate</text>",
        n(top + frame.plot_h / 2.0),
        n(top + frame.plot_h / 2.0)
    );
    for (i, p) in chart.rounds.iter().enumerate() {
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
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">round</text></g>",
        n(left + frame.plot_w / 2.0),
        n(h - 10.0)
    );

    // The floor and the ceiling, labelled at the right edge.
    if let Some(bc) = chart.rounds.first() {
        reference_line(
            &mut s,
            &frame,
            bc.rate,
            FLOOR,
            "6 4",
            &format!("BC floor {}", pct(bc.rate)),
        );
    }
    if let Some(c) = chart.ceiling {
        reference_line(&mut s, &frame, c.rate, CEILING, "2 3", &format!("ceiling {}", pct(c.rate)));
    }

    // The curve, then each round on top of it.
    let _ = write!(
        s,
        "<polyline class=\"curve\" fill=\"none\" stroke=\"{CURVE}\" stroke-width=\"2\" points=\"{}\"/>",
        frame.polyline()
    );
    for (i, p) in chart.rounds.iter().enumerate() {
        let regressing = chart.regressing.contains(&i);
        let selected = i == chart.selected;
        let (x, y, lo, hi) = (frame.x(i), frame.y(p.rate), frame.y(p.ci[0]), frame.y(p.ci[1]));
        let mut class = String::from("round");
        if selected {
            class.push_str(" selected");
        }
        if regressing {
            class.push_str(" regressing");
        }
        let _ = write!(
            s,
            "<g class=\"{class}\" data-round=\"{}\" data-rate=\"{}\" data-ci=\"{} {}\">\
             <title>{}</title>",
            escape(&p.label),
            p.rate,
            p.ci[0],
            p.ci[1],
            escape(&point_text(p))
        );
        let colour = if regressing { REGRESS } else { CURVE };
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
        if regressing {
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
                 <text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"13\" font-weight=\"600\" fill=\"{INK}\">best · selected</text>",
                n(x),
                n(y),
                n(x),
                n(hi - 8.0)
            );
        }
        if regressing {
            // Under the round's name, where no line or label of the plot can cross it.
            let _ = write!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"12\" fill=\"{REGRESS}\">regressing</text>",
                n(x),
                n(h - bottom + 36.0)
            );
        }
        s.push_str("</g>");
    }
    s.push_str("</svg>");
    s
}

/// One seed's curve, small: whiskers, the floor, and the peak round marked (the page names
/// it in the caption under the picture).
pub fn small_multiple(chart: &Chart) -> String {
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
             <text x=\"26\" y=\"{}\" text-anchor=\"end\">{}%</text>",
            n(w - 10.0),
            n(frame.y_raw(tick) + 4.0),
            (tick * 100.0).round(),
            y = n(frame.y_raw(tick)),
        );
    }
    // Name the first and the last round under the axis.
    let last = chart.rounds.len().saturating_sub(1);
    for i in if last > 0 { vec![0, last] } else { vec![0] } {
        if let Some(p) = chart.rounds.get(i) {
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
    if let Some(bc) = chart.rounds.first() {
        let y = n(frame.y(bc.rate));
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
    for (i, p) in chart.rounds.iter().enumerate() {
        let (x, y) = (n(frame.x(i)), n(frame.y(p.rate)));
        let (lo, hi) = (n(frame.y(p.ci[0])), n(frame.y(p.ci[1])));
        let peak = i == chart.peak;
        let _ = write!(
            s,
            "<g class=\"round{}\" data-round=\"{}\" data-rate=\"{}\" data-ci=\"{} {}\"><title>{}</title>\
             <line x1=\"{x}\" y1=\"{lo}\" x2=\"{x}\" y2=\"{hi}\" stroke=\"{CURVE}\" stroke-width=\"1\"/>\
             <circle cx=\"{x}\" cy=\"{y}\" r=\"{}\" fill=\"{}\" stroke=\"{CURVE}\" stroke-width=\"1.5\"/></g>",
            if peak { " peak" } else { "" },
            escape(&p.label),
            p.rate,
            p.ci[0],
            p.ci[1],
            escape(&point_text(p)),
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
            .rounds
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

    /// Centre of round `i`'s band.
    fn x(&self, i: usize) -> f64 {
        let band = self.plot_w / self.chart.rounds.len().max(1) as f64;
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
        let points: Vec<String> = (0..self.chart.rounds.len())
            .map(|i| format!("{},{}", n(self.x(i)), n(self.y(self.chart.rounds[i].rate))))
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
    let mut parts: Vec<String> = chart.rounds.iter().map(point_text).collect();
    if let Some(p) = chart.rounds.get(chart.selected) {
        parts.push(format!("Marked best and selected (on the validation split): {}", p.label));
    }
    let regressing: Vec<&str> = chart
        .regressing
        .iter()
        .filter_map(|&i| chart.rounds.get(i).map(|p| p.label.as_str()))
        .collect();
    if !regressing.is_empty() {
        parts.push(format!("Regressing after it: {}", regressing.join(", ")));
    }
    if let Some(p) = chart.rounds.get(chart.peak) {
        parts.push(format!("Peak on test: {}", p.label));
    }
    if let Some(bc) = chart.rounds.first() {
        parts.push(format!("Dashed line: the BC floor at {}", pct(bc.rate)));
    }
    match chart.ceiling {
        Some(c) => parts.push(format!("Dotted line: the ceiling, {}", point_text(c))),
        None => parts.push("No ceiling line: the records measure none".to_string()),
    }
    parts.join(". ") + "."
}

/// `DAgger 1: 35/200 = 17.5%, 95% Wilson CI [13.0%, 23.5%]`.
fn point_text(p: &Point) -> String {
    format!(
        "{}: {}/{} = {}, 95% Wilson CI [{}, {}]",
        p.label,
        p.k,
        p.n,
        pct(p.rate),
        pct(p.ci[0]),
        pct(p.ci[1])
    )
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

/// Escape text for XML character data and attribute values.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c if (c as u32) < 0x20 && !matches!(c, '\t' | '\n' | '\r') => {}
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(label: &str, k: usize) -> Point {
        let rate = k as f64 / 200.0;
        Point { label: label.into(), k, n: 200, rate, ci: [rate - 0.03, rate + 0.04] }
    }

    fn rounds() -> Vec<Point> {
        vec![point("BC", 10), point("DAgger 1", 35), point("DAgger 2", 62), point("D<3>", 50)]
    }

    fn chart(rounds: &[Point]) -> Chart<'_> {
        Chart {
            id: "t",
            title: "Seed 0",
            rounds,
            selected: 2,
            regressing: &[3],
            peak: 2,
            ceiling: None,
        }
    }

    #[test]
    fn recovery_marks_selected_regressing_and_floor() {
        let rounds = rounds();
        let svg = recovery(&chart(&rounds));
        assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""), "{svg}");
        assert!(svg.ends_with("</svg>"));
        assert_eq!(svg.matches("<g class=\"round").count(), 4);
        assert_eq!(svg.matches("best · selected").count(), 1);
        assert!(
            svg.contains("<g class=\"round selected\" data-round=\"DAgger 2\" data-rate=\"0.31\"")
        );
        assert!(svg.contains("<g class=\"round regressing\" data-round=\"D&lt;3&gt;\""), "{svg}");
        assert!(svg.contains(">regressing</text>"));
        assert!(svg.contains(">BC floor 5.0%</text>"));
        assert!(svg.contains("No ceiling line"), "the description says there is no ceiling");
        assert!(!svg.contains("D<3>"), "labels are escaped");
    }

    #[test]
    fn description_lists_every_value() {
        let rounds = rounds();
        let svg = recovery(&chart(&rounds));
        let desc = &svg[svg.find("<desc").unwrap()..svg.find("</desc>").unwrap()];
        for text in ["BC: 10/200 = 5.0%", "DAgger 1: 35/200 = 17.5%", "DAgger 2: 62/200 = 31.0%"] {
            assert!(desc.contains(text), "{desc}");
        }
        assert!(desc.contains("Regressing after it: D&lt;3&gt;"), "{desc}");
    }

    #[test]
    fn a_ceiling_is_drawn_when_given() {
        let rounds = rounds();
        let ceiling = point("expert-coverage MLP", 120);
        let mut c = chart(&rounds);
        c.ceiling = Some(&ceiling);
        let svg = recovery(&c);
        assert!(svg.contains(">ceiling 60.0%</text>"), "{svg}");
        // The axis grows to hold the ceiling's interval (64% -> 80%, the grid being 20%).
        assert!(svg.contains(">80%</text>"), "{svg}");
    }

    #[test]
    fn higher_rates_plot_higher_and_coordinates_are_short() {
        let rounds = rounds();
        let c = chart(&rounds);
        let frame = Frame::new(&c, 600.0, 360.0, [56.0, 96.0, 40.0, 72.0]);
        assert!(frame.y(0.31) < frame.y(0.05));
        assert_eq!(frame.y_max, 0.4);
        assert_eq!(frame.ticks(), vec![0.0, 0.1, 0.2, 0.3, 0.4]);
        assert_eq!(n(1.0 / 3.0), "0.33");
        assert_eq!(n(-0.001), "0");
        assert_eq!(n(f64::NAN), "0");
    }

    #[test]
    fn small_multiple_names_the_peak() {
        let rounds = rounds();
        let svg = small_multiple(&chart(&rounds));
        assert_eq!(svg.matches("class=\"round peak\"").count(), 1);
        assert!(svg.contains("<g class=\"round peak\" data-round=\"DAgger 2\""), "{svg}");
        assert!(svg.contains("Peak on test: DAgger 2."), "the description names the peak");
    }

    #[test]
    fn same_data_same_bytes() {
        let rounds = rounds();
        assert_eq!(recovery(&chart(&rounds)), recovery(&chart(&rounds)));
    }
}
