//! A small SVG line and point plot: axes with 1–2–5 ticks, a title, axis
//! labels, a legend. No fonts are measured (text is left to the viewer),
//! so it needs no system library: where text must fit, its extent is
//! estimated from the font size ([`text_width`]).

use std::fmt::Write;

use crate::xml::escape;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// One `<polyline>` through every point, in order.
    Line,
    /// One `<circle class="point">` per point.
    Points,
}

/// One series of a plot.
#[derive(Debug, Clone)]
pub struct Series {
    /// Its name in the legend.
    pub name: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates; a non-finite one is left out.
    pub y: Vec<f64>,
    /// How it is drawn.
    pub style: Style,
}

/// A plot: series on common axes.
#[derive(Debug, Clone, Default)]
pub struct Plot {
    /// The title, above the plot.
    pub title: String,
    /// The x axis's label.
    pub x_label: String,
    /// The y axis's label.
    pub y_label: String,
    /// The series, drawn in order.
    pub series: Vec<Series>,
    /// Horizontal lines across the plot: value and label (at its left end,
    /// clear of the legend).
    pub rules: Vec<(f64, String)>,
    /// Vertical lines across the plot: value and label.
    pub marks: Vec<(f64, String)>,
    /// The right end of the x axis, if not the data's (points beyond are
    /// kept in the file and clipped from view).
    pub x_max: Option<f64>,
}

/// Line colours, in order of the series.
const COLOURS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// The font size of axis and legend text (px), as the `<svg>` sets it.
const FONT_SIZE: f64 = 12.0;
/// The widest a character of the sans-serif font is taken to be, in ems:
/// above the average of common sans-serif faces (about 0.55), so that an
/// estimated extent holds the text.
const CHAR_WIDTH_EM: f64 = 0.62;

/// The width `text` is taken to take at [`FONT_SIZE`] (px), no font being
/// measured.
fn text_width(text: &str) -> f64 {
    text.chars().count() as f64 * CHAR_WIDTH_EM * FONT_SIZE
}

const WIDTH: f64 = 800.0;
const HEIGHT: f64 = 400.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 55.0;

impl Plot {
    /// A plot titled `title` with these axis labels and no series.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Plot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Plot::default()
        }
    }

    /// Adds a series.
    pub fn with(mut self, name: &str, x: Vec<f64>, y: Vec<f64>, style: Style) -> Self {
        self.series.push(Series {
            name: name.into(),
            x,
            y,
            style,
        });
        self
    }

    /// The plot as a standalone SVG document.
    pub fn svg(&self) -> String {
        format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{}",
            self.element("area")
        )
    }

    /// The plot as an `<svg>` element to inline in a page, its clip path
    /// named `clip_id` (unique in the page).
    pub fn element(&self, clip_id: &str) -> String {
        let finite = |v: &&f64| v.is_finite();
        let points = || {
            self.series.iter().flat_map(|s| {
                s.x.iter()
                    .zip(&s.y)
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
            })
        };
        let xs = points()
            .map(|(x, _)| *x)
            .chain(self.marks.iter().map(|m| m.0).filter(|v| finite(&v)));
        let ys = points()
            .map(|(_, y)| *y)
            .chain(self.rules.iter().map(|r| r.0).filter(|v| finite(&v)));
        let (x0, x1) = range(xs);
        let x1 = self.x_max.filter(|m| *m > x0).unwrap_or(x1);
        let (x0, x1) = if self.series.iter().any(|s| s.style == Style::Points) {
            pad(x0, x1)
        } else {
            (x0, x1)
        };
        let (y0, y1) = range(ys);
        let (y0, y1) = pad(y0, y1);
        let (pw, ph) = (WIDTH - LEFT - RIGHT, HEIGHT - TOP - BOTTOM);
        let sx = |x: f64| LEFT + (x - x0) / (x1 - x0) * pw;
        let sy = |y: f64| TOP + (y1 - y) / (y1 - y0) * ph;

        let mut out = String::new();
        let _ = writeln!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="{FONT_SIZE}">
<rect width="{WIDTH}" height="{HEIGHT}" fill="white"/>
<text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
            WIDTH / 2.0,
            escape(&self.title)
        );
        // Grid and ticks.
        for t in ticks(x0, x1) {
            let x = sx(t);
            let _ = writeln!(
                out,
                r##"<line x1="{x:.2}" y1="{TOP}" x2="{x:.2}" y2="{:.2}" stroke="#e5e5e5"/><text x="{x:.2}" y="{:.2}" text-anchor="middle">{}</text>"##,
                TOP + ph,
                TOP + ph + 16.0,
                tick_label(t)
            );
        }
        for t in ticks(y0, y1) {
            let y = sy(t);
            let _ = writeln!(
                out,
                r##"<line x1="{LEFT}" y1="{y:.2}" x2="{:.2}" y2="{y:.2}" stroke="#e5e5e5"/><text x="{:.2}" y="{:.2}" text-anchor="end">{}</text>"##,
                LEFT + pw,
                LEFT - 6.0,
                y + 4.0,
                tick_label(t)
            );
        }
        let _ = writeln!(
            out,
            r##"<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="#444"/>
<text x="{:.2}" y="{:.2}" text-anchor="middle">{}</text>
<text transform="translate(18 {:.2}) rotate(-90)" text-anchor="middle">{}</text>"##,
            LEFT + pw / 2.0,
            HEIGHT - 12.0,
            escape(&self.x_label),
            TOP + ph / 2.0,
            escape(&self.y_label)
        );
        for (value, label) in &self.rules {
            let y = sy(*value);
            let _ = writeln!(
                out,
                r##"<line class="rule" x1="{LEFT}" y1="{y:.2}" x2="{:.2}" y2="{y:.2}" stroke="#888" stroke-dasharray="4 3"/><text x="{:.2}" y="{:.2}" fill="#666">{}</text>"##,
                LEFT + pw,
                LEFT + 4.0,
                y - 3.0,
                escape(label)
            );
        }
        for (value, label) in &self.marks {
            let x = sx(*value);
            let _ = writeln!(
                out,
                r##"<line class="mark" x1="{x:.2}" y1="{TOP}" x2="{x:.2}" y2="{:.2}" stroke="#888" stroke-dasharray="4 3"/><text x="{:.2}" y="{:.2}" fill="#666">{}</text>"##,
                TOP + ph,
                x + 3.0,
                TOP + 12.0,
                escape(label)
            );
        }
        // Series, clipped to the plot area.
        let _ = writeln!(
            out,
            r#"<clipPath id="{clip_id}"><rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}"/></clipPath>
<g clip-path="url(#{clip_id})">"#
        );
        for (k, s) in self.series.iter().enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            let pts =
                s.x.iter()
                    .zip(&s.y)
                    .filter(|(x, y)| x.is_finite() && y.is_finite());
            match s.style {
                Style::Line => {
                    let mut coords = String::new();
                    for (x, y) in pts {
                        let _ = write!(coords, "{:.2},{:.2} ", sx(*x), sy(*y));
                    }
                    let _ = writeln!(
                        out,
                        r#"<polyline class="series" data-name="{}" fill="none" stroke="{colour}" stroke-width="1.5" points="{}"/>"#,
                        escape(&s.name),
                        coords.trim_end()
                    );
                }
                Style::Points => {
                    let _ = writeln!(out, r#"<g class="series" data-name="{}">"#, escape(&s.name));
                    for (x, y) in pts {
                        let _ = writeln!(
                            out,
                            r#"<circle class="point" cx="{:.2}" cy="{:.2}" r="4" fill="{colour}" fill-opacity="0.7"/>"#,
                            sx(*x),
                            sy(*y)
                        );
                    }
                    out.push_str("</g>\n");
                }
            }
        }
        out.push_str("</g>\n");
        // Legend, top right inside the plot: as far left as its longest
        // label needs to end 8 px inside the plot's right edge.
        if self.series.len() > 1 || self.series.iter().any(|s| !s.name.is_empty()) {
            let longest = self
                .series
                .iter()
                .map(|s| text_width(&s.name))
                .fold(0.0, f64::max);
            let x = (LEFT + pw - 8.0 - 26.0 - longest).max(LEFT + 4.0);
            for (k, s) in self.series.iter().enumerate() {
                let colour = COLOURS[k % COLOURS.len()];
                let y = TOP + 14.0 + 16.0 * k as f64;
                let _ = writeln!(
                    out,
                    r#"<line x1="{x:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke="{colour}" stroke-width="3"/><text x="{:.2}" y="{y:.2}">{}</text>"#,
                    y - 4.0,
                    x + 20.0,
                    y - 4.0,
                    x + 26.0,
                    escape(&s.name)
                );
            }
        }
        out.push_str("</svg>\n");
        out
    }
}

/// The smallest and largest of `values`; (0, 1) for none, widened when
/// they are equal.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        (0.0, 1.0)
    } else if hi - lo <= f64::EPSILON * lo.abs().max(1.0) {
        let d = lo.abs().max(1.0) * 0.5;
        (lo - d, hi + d)
    } else {
        (lo, hi)
    }
}

/// `[lo, hi]` with 5 % margins.
fn pad(lo: f64, hi: f64) -> (f64, f64) {
    let d = (hi - lo) * 0.05;
    (lo - d, hi + d)
}

/// Ticks at multiples of 1, 2 or 5 × 10^k, about six across `[lo, hi]`.
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let raw = (hi - lo) / 6.0;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * magnitude);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || a < 1e-12 {
        "0".into()
    } else if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.1e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_longest_legend_label_ends_inside_the_plot() {
        let long = "/tick.plant.payload_acceleration[0]";
        let svg = Plot::new("t", "x", "y")
            .with(long, vec![0.0, 1.0], vec![0.0, 1.0], Style::Line)
            .with(
                "/tick.reference.q[0]",
                vec![0.0, 1.0],
                vec![1.0, 0.0],
                Style::Line,
            )
            .svg();
        let label = format!(">{long}</text>");
        let at = svg.find(&label).unwrap();
        let x: f64 = svg[..at]
            .rsplit("<text x=\"")
            .next()
            .and_then(|rest| rest.split('"').next())
            .unwrap()
            .parse()
            .unwrap();
        // 36 characters at 12 px: about 268 px at 0.62 em each; x is
        // printed to 0.01 px, half of which is rounding.
        assert!(
            x + text_width(long) <= WIDTH - RIGHT - 8.0 + 0.005,
            "label at x = {x}"
        );
        assert!(x + text_width(long) > WIDTH / 2.0, "right-aligned: x = {x}");
    }

    #[test]
    fn ticks_are_round_and_inside() {
        assert_eq!(ticks(0.0, 1.0).len(), 6);
        let t = ticks(-3.7, 12.1);
        assert!(t.iter().all(|v| (-3.7..=12.1).contains(v)));
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(2e-5), "2.0e-5");
    }

    #[test]
    fn a_line_has_one_coordinate_pair_per_finite_point() {
        let svg = Plot::new("t", "x", "y")
            .with(
                "a",
                vec![0.0, 1.0, 2.0],
                vec![1.0, f64::NAN, 3.0],
                Style::Line,
            )
            .svg();
        let points = svg
            .split("points=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap();
        assert_eq!(points.split_whitespace().count(), 2);
    }
}
