//! SVG charts (plotters): lines in one or more panels stacked over a shared x axis, with shaded
//! bands around lines and markers, and a histogram of bars on log-log axes. The one plotting
//! helper of the workspace: `frictionmon plot` and the experiment report (`tests/src/report.rs`)
//! both draw through it.
//!
//! Each line is decimated to the pixel columns of its plot ([`super::decimate`]: the smallest
//! and largest point per column, so spikes survive); a non-finite point breaks it. The
//! SVG is rendered in memory and written at once, so a failure names the file and the OS
//! error.
//!
//! ```no_run
//! use frictionmon::plot::{lines, Series};
//! let pts: Vec<(f64, f64)> = (0..90_000).map(|i| (i as f64 / 3000.0, (i as f64).sin())).collect();
//! lines(
//!     std::path::Path::new("sine.svg"),
//!     "a sine",
//!     "time [s]",
//!     "value [-]",
//!     &[Series { label: "sin", points: pts }],
//! )
//! .unwrap();
//! ```

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::decimate;

/// One named line of (x, y) points, sorted by x; a non-finite point breaks it (a gap).
#[derive(Debug, Clone, PartialEq)]
pub struct Series<'a> {
    /// Legend entry.
    pub label: &'a str,
    /// The points.
    pub points: Vec<(f64, f64)>,
}

/// One plot of a [`panels`] chart: its lines, bands and markers, and the y axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel<'a> {
    /// Y axis description, with the unit (`"tau_f [Nm]"`).
    pub y_label: &'a str,
    /// The lines.
    pub series: &'a [Series<'a>],
    /// A fixed y range (`(0.0, 1.05)` for rho); `None`: that of the lines and markers, padded
    /// by 5 % (the bands are cut to it).
    pub y_range: Option<(f64, f64)>,
    /// Shaded ranges around some of the lines, drawn under them.
    pub bands: &'a [Band],
    /// Points drawn as black crosses over the lines, one legend entry per [`Series`].
    pub markers: &'a [Series<'a>],
}

/// A shaded range around one line of a [`Panel`] (an uncertainty): in the line's colour, light,
/// without a legend entry of its own.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// The line: its index in [`Panel::series`].
    pub series: usize,
    /// (x, lower, upper), sorted by x; a non-finite point breaks the band.
    pub points: Vec<(f64, f64, f64)>,
}

/// One bar of a [`histogram`]: `count` values in `[lo, hi)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bar {
    /// Lower edge (> 0: the x axis is logarithmic).
    pub lo: f64,
    /// Upper edge.
    pub hi: f64,
    /// Values in the bar (>= 1 to be drawn: the y axis is logarithmic).
    pub count: f64,
}

/// Chart width [px].
pub const WIDTH: u32 = 800;
/// Height of a one-panel chart [px]; a chart of n panels is `n * PANEL_HEIGHT - (n - 1) * 40`.
pub const PANEL_HEIGHT: u32 = 400;

/// tab10: ten colours told apart also in print.
const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Writes `series` as lines to `path` (800 x 400 px), axes labelled with units. A title of
/// several lines (`\n`) has its first in 18 px, the others in 13 px.
pub fn lines(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), String> {
    panels(
        path,
        title,
        x_label,
        &[Panel {
            y_label,
            series,
            y_range: None,
            bands: &[],
            markers: &[],
        }],
    )
}

fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    (lo <= hi).then_some((lo, hi))
}

/// `(lo, hi)` widened by 5 % (or, when flat, by 10 % of its magnitude, at least 1e-9).
fn padded((lo, hi): (f64, f64)) -> (f64, f64) {
    let pad = if hi > lo {
        (hi - lo) * 0.05
    } else {
        (lo.abs() * 0.1).max(1e-9)
    };
    (lo - pad, hi + pad)
}

/// Writes `panels` stacked vertically over one x axis (the range of all their points) to
/// `path`, `title` above them; each panel has its own y axis and legend, and every line its
/// own colour.
pub fn panels(path: &Path, title: &str, x_label: &str, panels: &[Panel]) -> Result<(), String> {
    let all = || panels.iter().flat_map(|p| p.series.iter());
    let x = finite_range(all().flat_map(|s| s.points.iter().map(|p| p.0)))
        .ok_or_else(|| format!("{}: no data to plot", path.display()))?;
    let (x0, x1) = if x.1 > x.0 { x } else { padded(x) };
    let n = panels.len().max(1) as u32;
    let height = n * PANEL_HEIGHT - (n - 1) * 40;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, height)).into_drawing_area();
        let e = |e: DrawingAreaErrorKind<_>| format!("{}: {e}", path.display());
        root.fill(&WHITE).map_err(e)?;
        let body = titled(&root, title).map_err(e)?;
        let areas = body.split_evenly((panels.len().max(1), 1));
        let mut colour = 0;
        for (panel, area) in panels.iter().zip(&areas) {
            draw_panel(area, panel, (x0, x1), x_label, &mut colour).map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    std::fs::write(path, svg).map_err(|e| format!("{}: {e}", path.display()))
}

/// `title` above the rest of `area`: its first line in 18 px, the others (after `\n`) in 13 px.
fn titled<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    let mut rest = area.clone();
    for (i, line) in title.lines().enumerate() {
        rest = rest.titled(line, ("sans-serif", if i == 0 { 18 } else { 13 }))?;
    }
    Ok(rest)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    (x0, x1): (f64, f64),
    x_label: &str,
    colour: &mut usize,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (y0, y1) = panel.y_range.unwrap_or_else(|| {
        padded(
            finite_range(
                panel
                    .series
                    .iter()
                    .chain(panel.markers)
                    .flat_map(|s| s.points.iter().map(|p| p.1)),
            )
            .unwrap_or((0.0, 1.0)),
        )
    });
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .margin_right(30)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(panel.y_label)
        .draw()?;
    let columns = chart.plotting_area().dim_in_pixel().0 as usize;
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    // Every line that has a point takes the next colour.
    let colours: Vec<Option<RGBColor>> = panel
        .series
        .iter()
        .map(|s| {
            s.points.iter().any(finite).then(|| {
                *colour += 1;
                COLOURS[(*colour - 1) % COLOURS.len()]
            })
        })
        .collect();
    for band in panel.bands {
        let Some(Some(c)) = colours.get(band.series) else {
            continue;
        };
        for segment in band
            .points
            .split(|p| !(p.0.is_finite() && p.1.is_finite() && p.2.is_finite()))
        {
            let outline = band_outline(segment, (x0, x1), (y0, y1), columns);
            if outline.len() > 2 {
                chart.draw_series(std::iter::once(Polygon::new(outline, c.mix(0.2).filled())))?;
            }
        }
    }
    for (s, c) in panel.series.iter().zip(&colours) {
        let Some(c) = *c else { continue };
        let mut labelled = false;
        for segment in s.points.split(|p| !finite(p)) {
            let points = decimate(segment, x0, x1, columns);
            if points.is_empty() {
                continue;
            }
            let drawn = chart.draw_series(LineSeries::new(points, c))?;
            if !labelled {
                drawn
                    .label(s.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
                labelled = true;
            }
        }
    }
    let cross = BLACK.stroke_width(2);
    for s in panel.markers {
        let points: Vec<(f64, f64)> = s.points.iter().copied().filter(finite).collect();
        if points.is_empty() {
            continue;
        }
        chart
            .draw_series(points.into_iter().map(|p| Cross::new(p, 5, cross)))?
            .label(s.label)
            .legend(move |(x, y)| Cross::new((x + 10, y), 5, cross));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// The outline of a band of (x, lower, upper) points to fill: the upper edge forward, the lower
/// back, each decimated to `columns` over `[x0, x1]` and cut to `[y0, y1]`.
fn band_outline(
    points: &[(f64, f64, f64)],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    columns: usize,
) -> Vec<(f64, f64)> {
    let edge = |y: fn(&(f64, f64, f64)) -> f64| {
        let edge: Vec<(f64, f64)> = points.iter().map(|p| (p.0, y(p).clamp(y0, y1))).collect();
        decimate(&edge, x0, x1, columns)
    };
    let mut outline = edge(|p| p.1.max(p.2));
    outline.extend(edge(|p| p.1.min(p.2)).into_iter().rev());
    outline
}

/// Writes `bars` (one legend entry, `label`) to `path` (800 x 400 px) on logarithmic axes:
/// x from the lowest to the highest edge, widened to cover `x_span` at least (so histograms
/// of different runs compare), y from 0.5 to twice the largest count. Bars with an edge at
/// or below 0 or a count below 1 are left out.
pub fn histogram(
    path: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    label: &str,
    bars: &[Bar],
    x_span: (f64, f64),
) -> Result<(), String> {
    let bars: Vec<Bar> = bars
        .iter()
        .copied()
        .filter(|b| b.lo > 0.0 && b.hi > b.lo && b.count >= 1.0 && b.hi.is_finite())
        .collect();
    let (x0, x1) = finite_range(bars.iter().flat_map(|b| [b.lo, b.hi]))
        .ok_or_else(|| format!("{}: no data to plot", path.display()))?;
    let (x0, x1) = (x0.min(x_span.0), x1.max(x_span.1));
    let top = bars.iter().fold(1.0f64, |a, b| a.max(b.count)) * 2.0;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, PANEL_HEIGHT)).into_drawing_area();
        let e = |e: DrawingAreaErrorKind<_>| format!("{}: {e}", path.display());
        root.fill(&WHITE).map_err(e)?;
        let body = titled(&root, title).map_err(e)?;
        let mut chart = ChartBuilder::on(&body)
            .margin(10)
            .margin_right(30)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((x0..x1).log_scale(), (0.5..top).log_scale())
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&|v| format!("{v}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(e)?;
        let c = COLOURS[0];
        chart
            .draw_series(
                bars.iter()
                    .map(|b| Rectangle::new([(b.lo, 0.5), (b.hi, b.count)], c.filled())),
            )
            .map_err(e)?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], c.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
        root.present().map_err(e)?;
    }
    std::fs::write(path, svg).map_err(|e| format!("{}: {e}", path.display()))
}
