//! The code colours of the page in both colour schemes: syntect's class-based CSS for a
//! light and a dark theme, each colour darkened (light) or lightened (dark) until it reads
//! at WCAG AA contrast (4.5:1) on the code panels' background, the dark theme's rules
//! (in a later cascade layer) applied when the reader's system prefers dark (`prefers-color-scheme`) unless the page
//! was switched to light, or when it was switched to dark (`<html data-theme="dark">`).
//!
//! Entry point: [`code_css`].

use syntect::highlighting::Theme;
use syntect::html::{css_for_theme_with_class_style, ClassStyle};

/// The contrast every code colour reaches, a little above WCAG AA's 4.5:1 so rounding
/// never takes it below.
pub const MIN_CONTRAST: f64 = 4.6;

/// The code panels' background in the light scheme (`--panel-bg` of `style.css`).
pub const LIGHT_PANEL: [u8; 3] = [0xf6, 0xf8, 0xfa];
/// The code panels' background in the dark scheme (`--panel-bg` of `style.css`).
pub const DARK_PANEL: [u8; 3] = [0x16, 0x1b, 0x22];

/// The CSS of the code colours: `light`'s rules as they are, `dark`'s inside
/// `@media (prefers-color-scheme: dark)` for a page not switched to light and again for a
/// page switched to dark; backgrounds are left to the page's own.
pub fn code_css(light: &Theme, dark: &Theme, style: ClassStyle) -> Result<String, String> {
    let light_css = css_for_theme_with_class_style(light, style).map_err(|e| e.to_string())?;
    let dark_css = css_for_theme_with_class_style(dark, style).map_err(|e| e.to_string())?;
    // In cascade layers, the dark one last: where its rules apply they win over the light
    // theme's, whatever either selector's specificity.
    let mut out = String::from("@layer code-light, code-dark;\n@layer code-light {\n");
    out.push_str(&adjust(&light_css, LIGHT_PANEL, ""));
    out.push_str("}\n@layer code-dark {\n@media (prefers-color-scheme: dark) {\n");
    out.push_str(&adjust(&dark_css, DARK_PANEL, ":root:not([data-theme=\"light\"]) "));
    out.push_str("}\n");
    out.push_str(&adjust(&dark_css, DARK_PANEL, ":root[data-theme=\"dark\"] "));
    out.push_str("}\n");
    Ok(out)
}

/// `css` (syntect's) with every selector prefixed by `prefix`, every `color` brought to
/// [`MIN_CONTRAST`] on `background`, background colours and comments dropped.
fn adjust(css: &str, background: [u8; 3], prefix: &str) -> String {
    let mut out = String::new();
    let mut in_comment = false;
    for line in css.lines() {
        let trimmed = line.trim();
        if in_comment || trimmed.starts_with("/*") {
            in_comment = !trimmed.ends_with("*/");
            continue;
        }
        if trimmed.is_empty() || trimmed.starts_with("background") {
            continue;
        }
        if trimmed == "}" {
            out.push_str("}\n");
            continue;
        }
        if let Some(selectors) = trimmed.strip_suffix('{') {
            let prefixed: Vec<String> =
                selectors.split(',').map(|s| format!("{prefix}{}", s.trim())).collect();
            out.push_str(&prefixed.join(", "));
            out.push_str(" {\n");
        } else if let Some(value) = trimmed.strip_prefix("color:") {
            let value = value.trim().trim_end_matches(';');
            match parse_hex(value) {
                Some(colour) => {
                    let [r, g, b] = readable(colour, background);
                    out.push_str(&format!(" color: #{r:02x}{g:02x}{b:02x};\n"));
                }
                None => out.push_str(&format!(" {trimmed}\n")),
            }
        } else {
            out.push_str(&format!(" {trimmed}\n"));
        }
    }
    out
}

fn parse_hex(value: &str) -> Option<[u8; 3]> {
    let hex = value.strip_prefix('#')?;
    // syntect writes #rrggbb, or #rrggbbaa for a colour with transparency.
    if hex.len() != 6 && hex.len() != 8 {
        return None;
    }
    let byte = |i: usize| u8::from_str_radix(hex.get(i..i + 2)?, 16).ok();
    Some([byte(0)?, byte(2)?, byte(4)?])
}

/// WCAG's relative luminance of an sRGB colour.
pub fn luminance([r, g, b]: [u8; 3]) -> f64 {
    let channel = |c: u8| {
        let c = f64::from(c) / 255.0;
        if c <= 0.03928 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    0.2126 * channel(r) + 0.7152 * channel(g) + 0.0722 * channel(b)
}

/// WCAG's contrast ratio of two colours (1 to 21).
pub fn contrast(a: [u8; 3], b: [u8; 3]) -> f64 {
    let (la, lb) = (luminance(a), luminance(b));
    (la.max(lb) + 0.05) / (la.min(lb) + 0.05)
}

/// `colour`, mixed step by step towards black (on a light background) or white (on a
/// dark one) until it reaches [`MIN_CONTRAST`] on `background`; unchanged when it does.
pub fn readable(colour: [u8; 3], background: [u8; 3]) -> [u8; 3] {
    let target: f64 = if luminance(background) > 0.5 { 0.0 } else { 255.0 };
    let mut out = colour;
    for step in 1..=20 {
        if contrast(out, background) >= MIN_CONTRAST {
            break;
        }
        let t = f64::from(step) / 20.0;
        out = colour.map(|c| (f64::from(c) + (target - f64::from(c)) * t).round() as u8);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contrast_is_wcags() {
        assert!((contrast([0, 0, 0], [255, 255, 255]) - 21.0).abs() < 1e-9);
        assert!((contrast([0x77, 0x77, 0x77], [255, 255, 255]) - 4.48).abs() < 0.01);
    }

    #[test]
    fn every_colour_is_made_readable_on_both_backgrounds() {
        for colour in
            [[0x96, 0x98, 0x96], [0xff, 0xff, 0x00], [0x00, 0x86, 0xb3], [0x20, 0x20, 0x20]]
        {
            for background in [LIGHT_PANEL, DARK_PANEL] {
                let out = readable(colour, background);
                assert!(contrast(out, background) >= MIN_CONTRAST, "{colour:?} on {background:?}");
            }
        }
        // A colour that already reads is left alone.
        assert_eq!(readable([0x18, 0x36, 0x91], LIGHT_PANEL), [0x18, 0x36, 0x91]);
    }

    #[test]
    fn the_dark_rules_are_scoped_and_backgrounds_dropped() {
        let css = ".hl-code {\n color: #323232;\n background-color: #ffffff;\n}\n\n.hl-a, .hl-b.hl-c {\n color: #969896;\nfont-style: italic;\n}\n";
        let out = adjust(css, DARK_PANEL, ":root[data-theme=\"dark\"] ");
        assert!(
            out.contains(
                ":root[data-theme=\"dark\"] .hl-a, :root[data-theme=\"dark\"] .hl-b.hl-c {"
            ),
            "{out}"
        );
        assert!(!out.contains("background"), "{out}");
        assert!(out.contains("font-style: italic;"), "{out}");
    }
}
