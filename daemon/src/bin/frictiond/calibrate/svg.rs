//! A friction curve as SVG, written by hand: data points and fitted lines on linear axes with
//! ticks, a grid, axis labels and a legend. frictionmon's plot helper (plotters) draws lines
//! only, and depending on the monitor would put its terminal and WebSocket crates into the
//! daemon's build; a scatter plot is a hundred lines of text.

use std::fmt::Write;

/// One layer of a [`Chart`].
pub enum Layer<'a> {
    /// Dots of `radius` px.
    Points {
        /// Legend entry.
        label: String,
        /// (x, y).
        points: &'a [(f64, f64)],
        /// Radius [px].
        radius: f64,
        /// CSS colour.
        colour: &'a str,
        /// Fill opacity, 0 to 1.
        opacity: f64,
    },
    /// Polylines (each piece drawn apart: a jump at v = 0 is no line).
    Line {
        /// Legend entry.
        label: String,
        /// The pieces, each sorted by x.
        pieces: Vec<Vec<(f64, f64)>>,
        /// CSS colour.
        colour: &'a str,
        /// Dashed.
        dashed: bool,
    },
}

/// A chart of layers on one pair of axes.
pub struct Chart<'a> {
    /// Title line.
    pub title: String,
    /// X axis, with unit.
    pub x_label: &'a str,
    /// Y axis, with unit.
    pub y_label: &'a str,
    /// Drawn in order, listed in the legend.
    pub layers: Vec<Layer<'a>>,
}

const WIDTH: f64 = 800.0;
const HEIGHT: f64 = 520.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 50.0;
const BOTTOM: f64 = 60.0;

/// The chart as an SVG document.
pub fn render(chart: &Chart) -> String {
    let all = chart
        .layers
        .iter()
        .flat_map(|l| -> Box<dyn Iterator<Item = &(f64, f64)>> {
            match l {
                Layer::Points { points, .. } => Box::new(points.iter()),
                Layer::Line { pieces, .. } => Box::new(pieces.iter().flatten()),
            }
        });
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in all.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
    }
    // Friction is odd in v: symmetric axes, zero included, 5 % of padding.
    let xm = x0.abs().max(x1.abs()).max(1e-9) * 1.05;
    let ym = y0.abs().max(y1.abs()).max(1e-9) * 1.05;
    let (x0, x1, y0, y1) = (-xm, xm, -ym, ym);
    let (pw, ph) = (WIDTH - LEFT - RIGHT, HEIGHT - TOP - BOTTOM);
    let sx = |x: f64| LEFT + (x - x0) / (x1 - x0) * pw;
    let sy = |y: f64| TOP + (y1 - y) / (y1 - y0) * ph;

    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="28" text-anchor="middle" font-size="15">{}</text>"#,
        WIDTH / 2.0,
        escape(&chart.title)
    );
    for (v, major) in ticks(x0, x1) {
        let x = sx(v);
        let _ = writeln!(
            s,
            r##"<line x1="{x:.1}" y1="{TOP}" x2="{x:.1}" y2="{:.1}" stroke="{}"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{major}</text>"##,
            TOP + ph,
            if v == 0.0 { "#888" } else { "#e4e4e4" },
            TOP + ph + 16.0
        );
    }
    for (v, major) in ticks(y0, y1) {
        let y = sy(v);
        let _ = writeln!(
            s,
            r##"<line x1="{LEFT}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{}"/><text x="{:.1}" y="{:.1}" text-anchor="end">{major}</text>"##,
            LEFT + pw,
            if v == 0.0 { "#888" } else { "#e4e4e4" },
            LEFT - 6.0,
            y + 4.0
        );
    }
    let _ = writeln!(
        s,
        r#"<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
        LEFT + pw / 2.0,
        HEIGHT - 18.0,
        escape(chart.x_label)
    );
    let _ = writeln!(
        s,
        r#"<text transform="translate(22 {:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
        TOP + ph / 2.0,
        escape(chart.y_label)
    );
    for layer in &chart.layers {
        match layer {
            Layer::Points {
                points,
                radius,
                colour,
                opacity,
                ..
            } => {
                let _ = writeln!(s, r#"<g fill="{colour}" fill-opacity="{opacity}">"#);
                for &(x, y) in points
                    .iter()
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                {
                    let _ = writeln!(
                        s,
                        r#"<circle cx="{:.1}" cy="{:.1}" r="{radius}"/>"#,
                        sx(x),
                        sy(y)
                    );
                }
                s.push_str("</g>\n");
            }
            Layer::Line {
                pieces,
                colour,
                dashed,
                ..
            } => {
                for piece in pieces {
                    let pts: Vec<String> = piece
                        .iter()
                        .map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y)))
                        .collect();
                    let _ = writeln!(
                        s,
                        r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="2"{}/>"#,
                        pts.join(" "),
                        if *dashed {
                            r#" stroke-dasharray="6 4""#
                        } else {
                            ""
                        }
                    );
                }
            }
        }
    }
    // Legend, top left (friction is negative there only for v < 0: the corner is free).
    for (k, layer) in chart.layers.iter().enumerate() {
        let y = TOP + 18.0 + 18.0 * k as f64;
        let x = LEFT + 12.0;
        let (label, mark) = match layer {
            Layer::Points {
                label,
                colour,
                radius,
                ..
            } => (
                label,
                format!(
                    r#"<circle cx="{:.1}" cy="{:.1}" r="{}" fill="{colour}"/>"#,
                    x + 8.0,
                    y - 4.0,
                    radius.max(3.0)
                ),
            ),
            Layer::Line {
                label,
                colour,
                dashed,
                ..
            } => (
                label,
                format!(
                    r#"<line x1="{x:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-width="2"{}/>"#,
                    y - 4.0,
                    x + 16.0,
                    y - 4.0,
                    if *dashed {
                        r#" stroke-dasharray="6 4""#
                    } else {
                        ""
                    }
                ),
            ),
        };
        let _ = writeln!(
            s,
            r#"{mark}<text x="{:.1}" y="{y:.1}">{}</text>"#,
            x + 24.0,
            escape(label)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// Tick positions in [lo, hi] on a 1-2-5 grid, about 8 of them, with their labels.
fn ticks(lo: f64, hi: f64) -> Vec<(f64, String)> {
    let raw = (hi - lo) / 8.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * mag);
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            (v, format!("{v:.decimals$}"))
        })
        .collect()
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_span_the_range() {
        let t = ticks(-0.55, 0.55);
        // 1.1 / 8 = 0.1375: steps of 0.2.
        assert_eq!(t.first().map(|t| t.1.as_str()), Some("-0.4"));
        assert_eq!(t.last().map(|t| t.1.as_str()), Some("0.4"));
        assert!(t.iter().any(|(v, l)| *v == 0.0 && l == "0.0"));
        assert!(t.len() >= 5 && t.len() <= 12);
    }

    #[test]
    fn a_chart_is_one_svg_with_every_layer() {
        let pts = [(0.1, 1.0), (-0.1, -1.0)];
        let svg = render(&Chart {
            title: "motor 1 <test>".into(),
            x_label: "v [rad/s]",
            y_label: "tau [Nm]",
            layers: vec![
                Layer::Points {
                    label: "data".into(),
                    points: &pts,
                    radius: 2.0,
                    colour: "grey",
                    opacity: 0.5,
                },
                Layer::Line {
                    label: "fit".into(),
                    pieces: vec![vec![(0.0, 0.5), (0.1, 1.0)]],
                    colour: "red",
                    dashed: true,
                },
            ],
        });
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert_eq!(svg.matches("<circle").count(), 2 + 1);
        assert_eq!(svg.matches("<polyline").count(), 1);
        assert!(svg.contains("motor 1 &lt;test&gt;"));
    }
}
