//! SVG charts: peak force against speed for a sweep, and the time history of one run.
//!
//! Charts are drawn with plotters' SVG backend into a string (text stays `<text>` elements, so no
//! fonts are needed), then written with [`write_atomic`]. Long histories are thinned for drawing:
//! per pixel column only the smallest and the largest sample are kept, in time order, so every
//! local extreme stays visible while the file stays small. Non-finite samples are not drawn; a line
//! is broken where they occur.

use crate::atomic::write_atomic;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use wheelflat_core::History;

/// One line of a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The legend text.
    pub label: String,
    /// The abscissae, in the chart's x unit.
    pub x: Vec<f64>,
    /// The ordinates, in the chart's y unit; NaN values are not drawn.
    pub y: Vec<f64>,
}

/// Why a chart could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The data cannot be drawn (nothing to draw, mismatched lengths) or the drawing failed.
    #[error("{path}: {message}")]
    Draw {
        /// The chart's output path.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// The chart could not be written. The message names the file; the cause is the source, so
    /// that a printed chain of causes says each once.
    #[error("{path}")]
    Io {
        /// The chart's output path.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// Line colours (Tableau 10): distinct, and readable on white.
const PALETTE: [RGBColor; 10] = [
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

/// The font of every text; SVG viewers substitute their own sans-serif face.
const FONT: &str = "sans-serif";
/// Title font size (plotters units; the SVG backend writes 1/1.24 of it as px).
const TITLE_SIZE: u32 = 24;
/// Axis-description font size (plotters units).
const DESC_SIZE: u32 = 18;
/// Tick-label and legend font size (plotters units).
const LABEL_SIZE: u32 = 16;
/// A generous estimate of the width of one legend character at [`LABEL_SIZE`] (px).
const LEGEND_CHAR_PX: u32 = 8;
/// Series with more finite points than this are drawn without markers.
const MAX_MARKERS: usize = 200;
/// Line width (px).
const LINE_WIDTH: u32 = 2;

/// The most series one chart draws: one per distinct colour of the palette. Past it, a chart is
/// drawn as small multiples (one panel per series, the same axes), never as lines that share a
/// colour; a sweep with two numeric axes also has its heat map ([`crate::map`]).
pub const MAX_SERIES: usize = PALETTE.len();

/// The colour of series `i`.
fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// The marker shapes, cycled with a period prime to the palette's so series stay distinguishable in
/// grey print too.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Marker {
    Circle,
    Triangle,
    Square,
    Cross,
}

/// The marker of series `i`.
fn marker(i: usize) -> Marker {
    [Marker::Circle, Marker::Triangle, Marker::Square, Marker::Cross][i % 4]
}

/// A chart with linear f64 axes.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// How one legend entry is drawn.
struct LegendEntry {
    label: String,
    colour: RGBColor,
    marker: Option<Marker>,
    dashed: bool,
}

/// Peak force against speed: one line with markers per series, legend, axis labels with units;
/// more series than [`MAX_SERIES`] (the palette's colours) as small multiples, one panel each.
///
/// `x` is the speed (m/s) and `y` the peak force (N), drawn in kN. The y axis starts at 0 (or
/// lower, if a value is negative). Non-finite points are skipped, breaking the line. The legend
/// sits to the right of the plot, so it never covers data.
///
/// Errors: no series, a series whose `x` and `y` lengths differ, no finite point at all
/// ([`PlotError::Draw`]); the file cannot be written ([`PlotError::Io`]).
pub fn peaks_svg(path: &Path, title: &str, series: &[Series]) -> Result<(), PlotError> {
    let svg = render_peaks(title, series).map_err(|message| draw_error(path, message))?;
    write(path, &svg)
}

/// The time history of one run, as the paper's Figs. 4 and 5.
///
/// Top panel: the contact force (kN) against time (s). Bottom panel: the wheel, rail (under the
/// wheel) and body displacements and the flat's drop (mm, downward positive, as given) against time
/// (s), with a legend. Every column drawn must have the length of `t_s`, except
/// `body_displacement_m`, which may also be empty; an empty or all-zero body (the wheel-only model,
/// which has no body) draws no body line and no body legend entry. Histories of any length are
/// thinned to about two points per pixel column, keeping every local extreme. Non-finite samples are
/// skipped, breaking the line.
///
/// Errors: no samples, mismatched lengths, no finite sample ([`PlotError::Draw`]); the file cannot
/// be written ([`PlotError::Io`]).
pub fn history_svg(path: &Path, title: &str, history: &History) -> Result<(), PlotError> {
    let svg = render_history(title, history).map_err(|message| draw_error(path, message))?;
    write(path, &svg)
}

/// A [`PlotError::Draw`] for `path`.
pub(crate) fn draw_error(path: &Path, message: String) -> PlotError {
    PlotError::Draw { path: path.display().to_string(), message }
}

/// Writes the finished SVG atomically.
pub(crate) fn write(path: &Path, svg: &str) -> Result<(), PlotError> {
    write_atomic(path, svg.as_bytes()).map_err(|source| PlotError::Io { path: path.display().to_string(), source })
}

/// Turns any plotters error into a message.
fn msg<E: std::fmt::Display>(e: E) -> String {
    format!("drawing failed: {e}")
}

/// The smallest and largest finite values, if any.
fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values.into_iter().filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Widens `(lo, hi)` by `fraction` of its span on each side; a zero span gets a unit-scaled one.
fn padded(lo: f64, hi: f64, fraction: f64) -> (f64, f64) {
    let span = hi - lo;
    if span > 0.0 {
        (lo - fraction * span, hi + fraction * span)
    } else {
        let half = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - half, hi + half)
    }
}

/// A value range for a force axis: from 0 (or the lowest value, if negative) to a little above the
/// highest value.
fn from_zero(lo: f64, hi: f64) -> (f64, f64) {
    let lo = lo.min(0.0);
    let hi = hi.max(0.0);
    if hi > lo {
        (lo - if lo < 0.0 { 0.05 * (hi - lo) } else { 0.0 }, hi + 0.08 * (hi - lo))
    } else {
        (0.0, 1.0)
    }
}

/// The pixel column being collected by [`thin`]: its number and the (index, value) of its smallest
/// and largest sample.
struct Column {
    col: i64,
    min: (usize, f64),
    max: (usize, f64),
}

/// Splits `(x, y)` into runs of finite points and, when there are more points than twice
/// `columns`, keeps per column of the `x` range `[x_lo, x_hi]` only the smallest and the largest
/// `y`, in their original order. Every local extreme wider than a column survives.
fn thin(x: &[f64], y: &[f64], x_lo: f64, x_hi: f64, columns: usize) -> Vec<Vec<(f64, f64)>> {
    let columns = columns.max(1);
    let decimate = x.len() > 2 * columns && x_hi > x_lo;
    let scale = columns as f64 / (x_hi - x_lo);
    let mut runs = Vec::new();
    let mut run: Vec<(f64, f64)> = Vec::new();
    let mut bucket: Option<Column> = None;
    let flush = |bucket: &mut Option<Column>, run: &mut Vec<(f64, f64)>| {
        if let Some(Column { min: (i_min, _), max: (i_max, _), .. }) = bucket.take() {
            let (a, b) = if i_min <= i_max { (i_min, i_max) } else { (i_max, i_min) };
            run.push((x[a], y[a]));
            if b != a {
                run.push((x[b], y[b]));
            }
        }
    };
    for (i, (&xi, &yi)) in x.iter().zip(y).enumerate() {
        if !(xi.is_finite() && yi.is_finite()) {
            flush(&mut bucket, &mut run);
            if !run.is_empty() {
                runs.push(std::mem::take(&mut run));
            }
            continue;
        }
        if !decimate {
            run.push((xi, yi));
            continue;
        }
        // Truncation is the floor here: below x_lo it is clamped to column 0 either way.
        let col = (((xi - x_lo) * scale) as i64).clamp(0, columns as i64 - 1);
        match &mut bucket {
            Some(c) if c.col == col => {
                if yi < c.min.1 {
                    c.min = (i, yi);
                }
                if yi > c.max.1 {
                    c.max = (i, yi);
                }
            }
            _ => {
                flush(&mut bucket, &mut run);
                bucket = Some(Column { col, min: (i, yi), max: (i, yi) });
            }
        }
    }
    flush(&mut bucket, &mut run);
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

/// Draws one thinned series: its line runs and, optionally, markers at its points.
fn draw_runs<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    runs: &[Vec<(f64, f64)>],
    colour: RGBColor,
    dashed: bool,
    marker: Option<Marker>,
) -> Result<(), String> {
    let line = colour.stroke_width(LINE_WIDTH);
    for run in runs {
        if dashed {
            chart.draw_series(DashedLineSeries::new(run.iter().copied(), 8, 5, line)).map_err(msg)?;
        } else {
            chart.draw_series(LineSeries::new(run.iter().copied(), line)).map_err(msg)?;
        }
    }
    let Some(marker) = marker else { return Ok(()) };
    let points = runs.iter().flatten().copied();
    let fill = colour.filled();
    match marker {
        Marker::Circle => chart.draw_series(points.map(|p| Circle::new(p, 4, fill))).map(|_| ()),
        Marker::Triangle => chart.draw_series(points.map(|p| TriangleMarker::new(p, 5, fill))).map(|_| ()),
        Marker::Square => chart
            .draw_series(points.map(|p| EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], fill)))
            .map(|_| ()),
        Marker::Cross => chart.draw_series(points.map(|p| Cross::new(p, 4, colour.stroke_width(2)))).map(|_| ()),
    }
    .map_err(msg)
}

/// Draws a marker centred at pixel `(x, y)` of `area`.
fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    m: Marker,
    colour: RGBColor,
) -> Result<(), String> {
    let fill = colour.filled();
    match m {
        Marker::Circle => area.draw(&Circle::new(at, 4, fill)),
        Marker::Triangle => area.draw(&TriangleMarker::new(at, 5, fill)),
        Marker::Square => area.draw(&(EmptyElement::at(at) + Rectangle::new([(-4, -4), (4, 4)], fill))),
        Marker::Cross => area.draw(&Cross::new(at, 4, colour.stroke_width(2))),
    }
    .map_err(msg)
}

/// Draws a legend in `area`, its first entry at height `top` (px from the area's top).
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    top: i32,
    entries: &[LegendEntry],
) -> Result<(), String> {
    let text = TextStyle::from((FONT, LABEL_SIZE).into_font()).color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    let row = LABEL_SIZE as i32 + 10;
    for (k, e) in entries.iter().enumerate() {
        let y = top + row / 2 + k as i32 * row;
        let line = e.colour.stroke_width(LINE_WIDTH);
        if e.dashed {
            area.draw(&PathElement::new(vec![(8, y), (16, y)], line)).map_err(msg)?;
            area.draw(&PathElement::new(vec![(22, y), (30, y)], line)).map_err(msg)?;
        } else {
            area.draw(&PathElement::new(vec![(6, y), (32, y)], line)).map_err(msg)?;
        }
        if let Some(m) = e.marker {
            draw_marker(area, (19, y), m, e.colour)?;
        }
        area.draw(&Text::new(e.label.clone(), (40, y), text.clone())).map_err(msg)?;
    }
    Ok(())
}

/// [`draw_legend`], then `notes` one per row under it, after a blank row.
fn draw_legend_with_notes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    top: i32,
    entries: &[LegendEntry],
    notes: &[String],
) -> Result<(), String> {
    draw_legend(area, top, entries)?;
    let text = TextStyle::from((FONT, LABEL_SIZE).into_font()).color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    let row = LABEL_SIZE as i32 + 10;
    for (k, note) in notes.iter().enumerate() {
        let y = top + row / 2 + (entries.len() + 1 + k) as i32 * row;
        area.draw(&Text::new(note.clone(), (6, y), text.clone())).map_err(msg)?;
    }
    Ok(())
}

/// The legend width (px) that fits the longest label.
fn legend_width(labels: impl IntoIterator<Item = usize>) -> u32 {
    let longest = labels.into_iter().max().unwrap_or(0) as u32;
    (50 + longest * LEGEND_CHAR_PX).clamp(130, 900)
}

/// The axes' ranges of a line chart of `series` (y divided by `y_scale`): x padded by 4%, y from
/// zero; an error for no series, a series of mismatched lengths, or no finite point.
fn series_ranges(series: &[Series], y_scale: f64) -> Result<AxesRanges, String> {
    if series.is_empty() {
        return Err("no series to plot".into());
    }
    for s in series {
        if s.x.len() != s.y.len() {
            return Err(format!("series \"{}\": {} x values but {} y values", s.label, s.x.len(), s.y.len()));
        }
    }
    let finite = || series.iter().flat_map(|s| s.x.iter().zip(&s.y)).filter(|(x, y)| x.is_finite() && y.is_finite());
    let (x_lo, x_hi) = finite_range(finite().map(|(x, _)| *x)).ok_or("no finite point to plot")?;
    let (y_lo, y_hi) = finite_range(finite().map(|(_, y)| *y / y_scale)).ok_or("no finite point to plot")?;
    Ok(AxesRanges { x: padded(x_lo, x_hi, 0.04), y: from_zero(y_lo, y_hi) })
}

/// A chart's axes: (low, high) of x and of y.
struct AxesRanges {
    x: (f64, f64),
    y: (f64, f64),
}

/// The peaks chart as SVG text.
fn render_peaks(title: &str, series: &[Series]) -> Result<String, String> {
    let descs = ("speed (m/s)", "peak contact force (kN)");
    if series.len() > MAX_SERIES {
        return render_small_multiples(title, descs, series, 1000.0, &[]);
    }
    let AxesRanges { x: (x_lo, x_hi), y: (y_lo, y_hi) } = series_ranges(series, 1000.0)?;

    let legend_w = legend_width(series.iter().map(|s| s.label.chars().count()));
    let (plot_w, height) = (900u32, 600u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (plot_w + legend_w, height)).into_drawing_area();
        root.fill(&WHITE).map_err(msg)?;
        let root = root.titled(title, (FONT, TITLE_SIZE)).map_err(msg)?;
        let (left, right) = root.split_horizontally(plot_w);
        let mut chart = chart(&left, (x_lo..x_hi, "speed (m/s)"), (y_lo..y_hi, "peak contact force (kN)"), 70)?;
        let columns = chart.plotting_area().dim_in_pixel().0 as usize;
        let mut entries = Vec::new();
        for (i, s) in series.iter().enumerate() {
            let y_kn: Vec<f64> = s.y.iter().map(|y| y / 1000.0).collect();
            let runs = thin(&s.x, &y_kn, x_lo, x_hi, columns);
            let points: usize = runs.iter().map(Vec::len).sum();
            let m = (points <= MAX_MARKERS).then(|| marker(i));
            draw_runs(&mut chart, &runs, colour(i), false, m)?;
            entries.push(LegendEntry {
                label: s.label.clone(),
                colour: colour(i),
                marker: Some(marker(i)),
                dashed: false,
            });
        }
        let top = chart.plotting_area().get_base_pixel().1 - right.get_base_pixel().1;
        draw_legend(&right, top, &entries)?;
        root.present().map_err(msg)?;
    }
    Ok(svg)
}

/// Lines with markers against a numeric x, for any quantity: one line per series, a legend to the
/// right with `notes` (lines of text) under it (more series than [`MAX_SERIES`]: small
/// multiples, the notes under them), the axis descriptions as given. Values are drawn
/// as given (already in display units); the y axis starts at 0 when every value is positive.
/// Errors as [`peaks_svg`].
pub fn lines_svg(
    path: &Path,
    title: &str,
    (x_desc, y_desc): (&str, &str),
    series: &[Series],
    notes: &[String],
) -> Result<(), PlotError> {
    let svg = render_lines(title, x_desc, y_desc, series, notes).map_err(|message| draw_error(path, message))?;
    write(path, &svg)
}

/// One band of a statistics chart ([`bands_svg`]): a centre line, a band between `low` and
/// `high`, and a lighter one between `min` and `max`, all at the abscissae `x`, in display units.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Band {
    /// The legend text.
    pub label: String,
    /// The abscissae.
    pub x: Vec<f64>,
    /// The centre line (a median or a mean).
    pub centre: Vec<f64>,
    /// The dark band's lower edge.
    pub low: Vec<f64>,
    /// The dark band's upper edge.
    pub high: Vec<f64>,
    /// The light band's lower edge.
    pub min: Vec<f64>,
    /// The light band's upper edge.
    pub max: Vec<f64>,
}

/// Bands against a numeric x: per band, the light band (min to max), the dark band (low to high)
/// and the centre line with markers, in the band's colour, sorted by x; the legend and `notes` to
/// the right. At most [`MAX_SERIES`] bands are drawn (a note says how many more the table has).
/// A point with a non-finite edge leaves a gap in that band. Errors as [`peaks_svg`].
pub fn bands_svg(
    path: &Path,
    title: &str,
    (x_desc, y_desc): (&str, &str),
    bands: &[Band],
    notes: &[String],
) -> Result<(), PlotError> {
    let svg = render_bands(title, x_desc, y_desc, bands, notes).map_err(|message| draw_error(path, message))?;
    write(path, &svg)
}

/// The bands chart as SVG text.
fn render_bands(title: &str, x_desc: &str, y_desc: &str, bands: &[Band], notes: &[String]) -> Result<String, String> {
    let mut notes = notes.to_vec();
    if bands.len() > MAX_SERIES {
        notes.push(format!("{} more combinations in the table", bands.len() - MAX_SERIES));
    }
    let shown = &bands[..bands.len().min(MAX_SERIES)];
    // The axes from every edge (the widest is min to max).
    let edges: Vec<Series> = shown
        .iter()
        .flat_map(|b| {
            [&b.min, &b.max, &b.centre].map(|y| Series { label: b.label.clone(), x: b.x.clone(), y: y.clone() })
        })
        .collect();
    for b in shown {
        let n = b.x.len();
        if [&b.centre, &b.low, &b.high, &b.min, &b.max].iter().any(|v| v.len() != n) {
            return Err(format!("band \"{}\": its columns differ in length", b.label));
        }
    }
    let AxesRanges { x: (x_lo, x_hi), y: (y_lo, y_hi) } = series_ranges(&edges, 1.0)?;
    let legend_w = legend_width(
        shown.iter().map(|b| b.label.chars().count()).chain(notes.iter().map(|n| n.chars().count().saturating_sub(5))),
    );
    let (plot_w, height) = (900u32, 600u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (plot_w + legend_w, height)).into_drawing_area();
        root.fill(&WHITE).map_err(msg)?;
        let root = root.titled(title, (FONT, TITLE_SIZE)).map_err(msg)?;
        let (left, right) = root.split_horizontally(plot_w);
        let mut chart = chart(&left, (x_lo..x_hi, x_desc), (y_lo..y_hi, y_desc), 70)?;
        let mut entries = Vec::new();
        // Every band first, then every line, so that no band covers another's line.
        let sorted = |b: &Band| {
            let mut order: Vec<usize> = (0..b.x.len()).collect();
            order.sort_by(|&p, &q| b.x[p].total_cmp(&b.x[q]));
            order
        };
        for (i, b) in shown.iter().enumerate() {
            let order = sorted(b);
            for (lo, hi, alpha) in [(&b.min, &b.max, 0.12), (&b.low, &b.high, 0.3)] {
                // One polygon per run of finite edges: up along the upper edge, back along the lower.
                let finite = |k: &usize| [b.x[*k], lo[*k], hi[*k]].iter().all(|v| v.is_finite());
                for run in order.split(|k| !finite(k)).filter(|r| !r.is_empty()) {
                    let mut outline: Vec<(f64, f64)> = run.iter().map(|&k| (b.x[k], hi[k])).collect();
                    outline.extend(run.iter().rev().map(|&k| (b.x[k], lo[k])));
                    chart.draw_series(std::iter::once(Polygon::new(outline, colour(i).mix(alpha)))).map_err(msg)?;
                }
            }
        }
        for (i, b) in shown.iter().enumerate() {
            let order = sorted(b);
            let xs: Vec<f64> = order.iter().map(|&k| b.x[k]).collect();
            let ys: Vec<f64> = order.iter().map(|&k| b.centre[k]).collect();
            let runs = thin(&xs, &ys, x_lo, x_hi, usize::MAX / 4);
            draw_runs(&mut chart, &runs, colour(i), false, Some(marker(i)))?;
            entries.push(LegendEntry {
                label: b.label.clone(),
                colour: colour(i),
                marker: Some(marker(i)),
                dashed: false,
            });
        }
        let top = chart.plotting_area().get_base_pixel().1 - right.get_base_pixel().1;
        draw_legend_with_notes(&right, top, &entries, &notes)?;
        root.present().map_err(msg)?;
    }
    Ok(svg)
}

/// The lines chart as SVG text.
fn render_lines(
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[Series],
    notes: &[String],
) -> Result<String, String> {
    if series.len() > MAX_SERIES {
        return render_small_multiples(title, (x_desc, y_desc), series, 1.0, notes);
    }
    let AxesRanges { x: (x_lo, x_hi), y: (y_lo, y_hi) } = series_ranges(series, 1.0)?;
    let legend_w = legend_width(
        series.iter().map(|s| s.label.chars().count()).chain(notes.iter().map(|n| n.chars().count().saturating_sub(5))),
    );
    let (plot_w, height) = (900u32, 600u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (plot_w + legend_w, height)).into_drawing_area();
        root.fill(&WHITE).map_err(msg)?;
        let root = root.titled(title, (FONT, TITLE_SIZE)).map_err(msg)?;
        let (left, right) = root.split_horizontally(plot_w);
        let mut chart = chart(&left, (x_lo..x_hi, x_desc), (y_lo..y_hi, y_desc), 70)?;
        let mut entries = Vec::new();
        for (i, s) in series.iter().enumerate() {
            let runs = thin(&s.x, &s.y, x_lo, x_hi, usize::MAX / 4);
            draw_runs(&mut chart, &runs, colour(i), false, Some(marker(i)))?;
            entries.push(LegendEntry {
                label: s.label.clone(),
                colour: colour(i),
                marker: Some(marker(i)),
                dashed: false,
            });
        }
        let top = chart.plotting_area().get_base_pixel().1 - right.get_base_pixel().1;
        draw_legend_with_notes(&right, top, &entries, notes)?;
        root.present().map_err(msg)?;
    }
    Ok(svg)
}

/// More series than [`MAX_SERIES`] as small multiples: one panel per series, titled by its label,
/// in a grid of about as many columns as rows, every panel on the same axes (y divided by
/// `y_scale`) so that they compare at a glance; `notes` under the grid.
fn render_small_multiples(
    title: &str,
    (x_desc, y_desc): (&str, &str),
    series: &[Series],
    y_scale: f64,
    notes: &[String],
) -> Result<String, String> {
    let AxesRanges { x: (x_lo, x_hi), y: (y_lo, y_hi) } = series_ranges(series, y_scale)?;
    let n = series.len();
    let cols = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(cols);
    let (panel_w, panel_h) = (380u32, 280u32);
    let row_px = LABEL_SIZE + 10;
    let notes_h = if notes.is_empty() { 0 } else { 10 + notes.len() as u32 * row_px };
    // A panel's title: its label, one line per `name=value` (a long label would run into the
    // next panel's).
    let title_lines = series.iter().map(|s| s.label.split(", ").count()).max().unwrap_or(1) as u32;
    let title_px = title_lines * row_px;
    let panel_h = panel_h + title_px;
    let (width, height) = (cols as u32 * panel_w, 50 + rows as u32 * panel_h + notes_h);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(msg)?;
        let root = root.titled(title, (FONT, TITLE_SIZE)).map_err(msg)?;
        let (grid, below) = root.split_vertically(rows as u32 * panel_h);
        let panels = grid.split_evenly((rows, cols));
        let centred =
            TextStyle::from((FONT, LABEL_SIZE).into_font()).color(&BLACK).pos(Pos::new(HPos::Center, VPos::Top));
        for (s, area) in series.iter().zip(&panels) {
            let (head, area) = area.split_vertically(6 + title_lines * row_px);
            for (k, part) in s.label.split(", ").enumerate() {
                let at = (panel_w as i32 / 2, 4 + k as i32 * row_px as i32);
                head.draw(&Text::new(part.to_string(), at, centred.clone())).map_err(msg)?;
            }
            let mut chart = chart_with_ticks(&area, (x_lo..x_hi, x_desc), (y_lo..y_hi, y_desc), 60, (5, 5))?;
            let columns = chart.plotting_area().dim_in_pixel().0 as usize;
            let y: Vec<f64> = s.y.iter().map(|y| y / y_scale).collect();
            let runs = thin(&s.x, &y, x_lo, x_hi, columns);
            let points: usize = runs.iter().map(Vec::len).sum();
            draw_runs(&mut chart, &runs, colour(0), false, (points <= MAX_MARKERS).then_some(Marker::Circle))?;
        }
        let text =
            TextStyle::from((FONT, LABEL_SIZE).into_font()).color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
        for (k, note) in notes.iter().enumerate() {
            let y = 10 + row_px as i32 / 2 + k as i32 * row_px as i32;
            below.draw(&Text::new(note.clone(), (12, y), text.clone())).map_err(msg)?;
        }
        root.present().map_err(msg)?;
    }
    Ok(svg)
}

/// A chart on `area` with the x and y ranges and descriptions, its grid and tick labels drawn;
/// `y_label_px` is the room for the y tick labels.
fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    (x, x_desc): (std::ops::Range<f64>, &str),
    (y, y_desc): (std::ops::Range<f64>, &str),
    y_label_px: u32,
) -> Result<Chart<'a, DB>, String> {
    chart_with_ticks(area, (x, x_desc), (y, y_desc), y_label_px, (10, 8))
}

/// [`chart`] with `(x, y)` tick labels.
fn chart_with_ticks<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    (x, x_desc): (std::ops::Range<f64>, &str),
    (y, y_desc): (std::ops::Range<f64>, &str),
    y_label_px: u32,
    (x_ticks, y_ticks): (usize, usize),
) -> Result<Chart<'a, DB>, String> {
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(y_label_px)
        .build_cartesian_2d(x, y)
        .map_err(msg)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .axis_desc_style((FONT, DESC_SIZE))
        .label_style((FONT, LABEL_SIZE))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(240, 240, 240))
        .x_labels(x_ticks)
        .y_labels(y_ticks)
        .draw()
        .map_err(msg)?;
    Ok(chart)
}

/// The history chart as SVG text.
pub(crate) fn render_history(title: &str, history: &History) -> Result<String, String> {
    let History {
        t_s,
        contact_force_n,
        wheel_displacement_m: wheel_m,
        rail_displacement_m: rail_m,
        body_displacement_m: body_m,
        flat_drop_m,
        rail_bending_moment_nm,
        pad_force_n_m,
        ballast_force_n_m,
        ..
    } = history;
    // A history without the load columns (built by hand) draws no loads panel.
    let loads = (!rail_bending_moment_nm.is_empty()).then_some(TrackLoadsPlot {
        bending_moment_nm: rail_bending_moment_nm,
        pad_force_n_m,
        ballast_force_n_m,
    });
    render_history_parts(title, t_s, contact_force_n, wheel_m, rail_m, body_m, flat_drop_m, loads)
}

/// The track loads at the contact for the history chart's third panel, SI values sampled at its
/// `t_s`.
#[derive(Debug, Clone, Copy)]
struct TrackLoadsPlot<'a> {
    /// The rail's bending moment (N·m), sagging positive.
    bending_moment_nm: &'a [f64],
    /// The pad force per metre (N/m), compression positive.
    pad_force_n_m: &'a [f64],
    /// The ballast force per metre (N/m), compression positive.
    ballast_force_n_m: &'a [f64],
}

/// [`render_history`] on the columns: a third panel when `loads` is given and has finite samples,
/// the rail's bending moment (kN·m, left axis) and the pad and ballast forces per metre (kN/m,
/// right axis) against time.
#[allow(clippy::too_many_arguments)]
fn render_history_parts(
    title: &str,
    t_s: &[f64],
    contact_force_n: &[f64],
    wheel_m: &[f64],
    rail_m: &[f64],
    body_m: &[f64],
    flat_drop_m: &[f64],
    loads: Option<TrackLoadsPlot>,
) -> Result<String, String> {
    let n = t_s.len();
    if n == 0 {
        return Err("the history has no samples".into());
    }
    let named = [
        ("contact force", contact_force_n),
        ("wheel", wheel_m),
        ("rail", rail_m),
        ("body", body_m),
        ("flat drop", flat_drop_m),
    ];
    for (name, v) in named {
        if v.len() != n && !(name == "body" && v.is_empty()) {
            return Err(format!("{} time samples but {} {name} samples", n, v.len()));
        }
    }
    let (t_lo, t_hi) = finite_range(t_s.iter().copied()).ok_or("no finite time to plot")?;
    let (t_lo, t_hi) = if t_hi > t_lo { (t_lo, t_hi) } else { padded(t_lo, t_hi, 0.0) };
    let kn: Vec<f64> = contact_force_n.iter().map(|f| f / 1000.0).collect();
    let (f_lo, f_hi) =
        finite_range(t_s.iter().zip(&kn).filter(|(t, _)| t.is_finite()).map(|(_, f)| *f)).unwrap_or((0.0, 1.0));
    let (f_lo, f_hi) = from_zero(f_lo, f_hi);

    // Wheel, rail, body, flat drop: label, mm values, colour, dashed.
    let mm = |v: &[f64]| v.iter().map(|m| m * 1000.0).collect::<Vec<f64>>();
    let mut lines = vec![("wheel", mm(wheel_m), colour(0), false), ("rail under wheel", mm(rail_m), colour(1), true)];
    if body_m.iter().any(|&b| b != 0.0) {
        lines.push(("body", mm(body_m), colour(2), false));
    }
    lines.push(("flat drop", mm(flat_drop_m), colour(3), false));
    let (d_lo, d_hi) = finite_range(
        lines.iter().flat_map(|(_, v, _, _)| t_s.iter().zip(v).filter(|(t, _)| t.is_finite()).map(|(_, d)| *d)),
    )
    .ok_or("no finite displacement to plot")?;
    let (d_lo, d_hi) = padded(d_lo, d_hi, 0.06);

    let entries: Vec<LegendEntry> = lines
        .iter()
        .map(|(label, _, c, dashed)| LegendEntry {
            label: label.to_string(),
            colour: *c,
            marker: None,
            dashed: *dashed,
        })
        .collect();
    let force_entry = [LegendEntry { label: "contact force".into(), colour: BLACK, marker: None, dashed: false }];

    // The loads' panel: moment in kN·m, pad and ballast forces in kN/m; none without finite loads.
    let mut loads_panel = None;
    if let Some(l) = loads {
        for (name, v) in [
            ("bending moment", l.bending_moment_nm),
            ("pad force", l.pad_force_n_m),
            ("ballast force", l.ballast_force_n_m),
        ] {
            if v.len() != n {
                return Err(format!("{n} time samples but {} {name} samples", v.len()));
            }
        }
        let k = |v: &[f64]| v.iter().map(|x| x / 1000.0).collect::<Vec<f64>>();
        let moment = k(l.bending_moment_nm);
        let forces = [
            ("pad force (kN/m)", k(l.pad_force_n_m), colour(4)),
            ("ballast force (kN/m)", k(l.ballast_force_n_m), colour(5)),
        ];
        let in_time =
            |v: &[f64]| t_s.iter().zip(v).filter(|(t, _)| t.is_finite()).map(|(_, x)| *x).collect::<Vec<f64>>();
        let m_range = finite_range(in_time(&moment));
        let q_range = finite_range(forces.iter().flat_map(|(_, v, _)| in_time(v)));
        if let (Some(m), Some(q)) = (m_range, q_range) {
            loads_panel = Some((moment, forces, padded(m.0, m.1, 0.06), padded(q.0, q.1, 0.06)));
        }
    }
    let load_entries: Vec<LegendEntry> = match &loads_panel {
        None => Vec::new(),
        Some((_, forces, _, _)) => std::iter::once(LegendEntry {
            label: "bending moment (kN·m)".into(),
            colour: BLACK,
            marker: None,
            dashed: false,
        })
        .chain(forces.iter().map(|(label, _, c)| LegendEntry {
            label: label.to_string(),
            colour: *c,
            marker: None,
            dashed: true,
        }))
        .collect(),
    };
    let legend_w =
        legend_width(entries.iter().chain(&force_entry).chain(&load_entries).map(|e| e.label.chars().count()));
    let panels = if loads_panel.is_some() { 3 } else { 2 };
    let (plot_w, height) = (1000u32, 40 + 410 * panels);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (plot_w + legend_w, height)).into_drawing_area();
        root.fill(&WHITE).map_err(msg)?;
        let root = root.titled(title, (FONT, TITLE_SIZE)).map_err(msg)?;
        let (left, right) = root.split_horizontally(plot_w);
        let panel_h = left.dim_in_pixel().1 / panels;
        let (top_area, bottom_area) = left.split_vertically(panel_h);
        let (top_legend, bottom_legend) = right.split_vertically(panel_h);
        let (bottom_area, loads_area) = bottom_area.split_vertically(panel_h);
        let (bottom_legend, loads_legend) = bottom_legend.split_vertically(panel_h);

        let mut force = chart(&top_area, (t_lo..t_hi, "time (s)"), (f_lo..f_hi, "contact force (kN)"), 75)?;
        let columns = force.plotting_area().dim_in_pixel().0 as usize;
        draw_runs(&mut force, &thin(t_s, &kn, t_lo, t_hi, columns), force_entry[0].colour, false, None)?;
        let top = force.plotting_area().get_base_pixel().1 - top_legend.get_base_pixel().1;
        draw_legend(&top_legend, top, &force_entry)?;

        let mut disp =
            chart(&bottom_area, (t_lo..t_hi, "time (s)"), (d_lo..d_hi, "displacement (mm, downward positive)"), 75)?;
        let columns = disp.plotting_area().dim_in_pixel().0 as usize;
        for (_, v, c, dashed) in &lines {
            draw_runs(&mut disp, &thin(t_s, v, t_lo, t_hi, columns), *c, *dashed, None)?;
        }
        let top = disp.plotting_area().get_base_pixel().1 - bottom_legend.get_base_pixel().1;
        draw_legend(&bottom_legend, top, &entries)?;

        if let Some((moment, forces, (m_lo, m_hi), (q_lo, q_hi))) = &loads_panel {
            let mut loads = ChartBuilder::on(&loads_area)
                .margin(12)
                .x_label_area_size(50)
                .y_label_area_size(75)
                .right_y_label_area_size(75)
                .build_cartesian_2d(t_lo..t_hi, *m_lo..*m_hi)
                .map_err(msg)?
                .set_secondary_coord(t_lo..t_hi, *q_lo..*q_hi);
            loads
                .configure_mesh()
                .x_desc("time (s)")
                .y_desc("bending moment (kN·m, sagging positive)")
                .axis_desc_style((FONT, DESC_SIZE))
                .label_style((FONT, LABEL_SIZE))
                .bold_line_style(RGBColor(215, 215, 215))
                .light_line_style(RGBColor(240, 240, 240))
                .x_labels(10)
                .y_labels(8)
                .draw()
                .map_err(msg)?;
            loads
                .configure_secondary_axes()
                .y_desc("pad, ballast force (kN/m, compression positive)")
                .axis_desc_style((FONT, DESC_SIZE))
                .label_style((FONT, LABEL_SIZE))
                .y_labels(8)
                .draw()
                .map_err(msg)?;
            let columns = loads.plotting_area().dim_in_pixel().0 as usize;
            draw_runs(&mut loads, &thin(t_s, moment, t_lo, t_hi, columns), BLACK, false, None)?;
            for (_, v, c) in forces {
                for run in thin(t_s, v, t_lo, t_hi, columns) {
                    loads
                        .draw_secondary_series(DashedLineSeries::new(run, 8, 5, c.stroke_width(LINE_WIDTH)))
                        .map_err(msg)?;
                }
            }
            let top = loads.plotting_area().get_base_pixel().1 - loads_legend.get_base_pixel().1;
            draw_legend(&loads_legend, top, &load_entries)?;
        }
        root.present().map_err(msg)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// A fresh folder under the system temp folder.
    fn temp_folder(name: &str) -> PathBuf {
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos();
        let dir = std::env::temp_dir().join(format!("wheelflat-plot-{name}-{}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn assert_svg(text: &str) {
        let head = text.trim_start();
        assert!(head.starts_with("<svg") || head.starts_with("<?xml"), "not SVG: {}", &head[..head.len().min(80)]);
        assert!(text.trim_end().ends_with("</svg>"));
    }

    fn sample_series() -> Vec<Series> {
        let speeds: Vec<f64> = (1..=12).map(|k| 5.0 * k as f64).collect();
        let labels = ["vehicle", "wheel_only", "static_load_n=44000, pad_stiffness_n_m2=2e8"];
        labels
            .iter()
            .enumerate()
            .map(|(i, l)| Series {
                label: l.to_string(),
                x: speeds.clone(),
                y: speeds
                    .iter()
                    .enumerate()
                    .map(|(k, v)| if i == 1 && k == 4 { f64::NAN } else { 100_000.0 + (i as f64 + 1.0) * 4000.0 * v })
                    .collect(),
            })
            .collect()
    }

    /// A synthetic history of `n` samples: an impact, vibration, a flat drop.
    fn sample_history(n: usize) -> History {
        let dt = 0.1 / n as f64;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let drop: Vec<f64> = t
            .iter()
            .map(|&t| if (0.02..0.025).contains(&t) { 1e-3 * (1.0 - ((t - 0.0225) / 0.0025).powi(2)) } else { 0.0 })
            .collect();
        let force: Vec<f64> = t
            .iter()
            .map(|&t| {
                let s = t - 0.025;
                if s < 0.0 {
                    100e3
                } else {
                    (100e3 + 250e3 * (-s / 0.004).exp() * (2.0 * std::f64::consts::PI * 900.0 * s).sin()).max(0.0)
                }
            })
            .collect();
        let rail: Vec<f64> = force.iter().map(|f| 1.0e-3 * f / 100e3).collect();
        let wheel: Vec<f64> = rail.iter().zip(&drop).map(|(r, d)| r + d + 5e-5).collect();
        let body: Vec<f64> = t.iter().map(|&t| 2e-3 + 1e-4 * (2.0 * std::f64::consts::PI * 5.0 * t).sin()).collect();
        history(t, force, wheel, rail, body, drop)
    }

    /// A history of the columns the chart draws.
    fn history(
        t: Vec<f64>,
        force: Vec<f64>,
        wheel: Vec<f64>,
        rail: Vec<f64>,
        body: Vec<f64>,
        drop: Vec<f64>,
    ) -> History {
        History {
            t_s: t,
            contact_force_n: force,
            wheel_displacement_m: wheel,
            rail_displacement_m: rail,
            body_displacement_m: body,
            flat_drop_m: drop,
            ..History::default()
        }
    }

    #[test]
    fn peaks_svg_has_labels_and_legend() {
        let dir = temp_folder("peaks");
        let path = dir.join("peaks.svg");
        let series = sample_series();
        peaks_svg(&path, "Peak force & speed <test>", &series).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_svg(&text);
        for s in &series {
            assert!(text.contains(&s.label), "legend label {} missing", s.label);
        }
        assert!(text.contains("speed (m/s)"));
        assert!(text.contains("peak contact force (kN)"));
        assert!(text.contains("Peak force &amp; speed &lt;test&gt;"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn history_svg_is_small_and_labelled() {
        let dir = temp_folder("history");
        let path = dir.join("history.svg");
        let h = sample_history(400_000);
        history_svg(&path, "history", &h).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_svg(&text);
        assert!(text.len() < 2_000_000, "history SVG is {} bytes", text.len());
        for label in [
            "contact force",
            "wheel",
            "rail under wheel",
            "body",
            "flat drop",
            "time (s)",
            "contact force (kN)",
            "displacement (mm, downward positive)",
        ] {
            assert!(text.contains(label), "{label} missing");
        }
        // Wheel-only: no body line, whether the body is given as empty or as zeros.
        for body in [vec![], vec![0.0; h.t_s.len()]] {
            let wheel_only = History { body_displacement_m: body, ..h.clone() };
            history_svg(&path, "wheel only", &wheel_only).unwrap();
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(text.contains("flat drop") && !text.contains("body"));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_loads_panel_has_both_axes_and_is_left_out_without_loads() {
        let dir = temp_folder("loads");
        let path = dir.join("history.svg");
        let mut h = sample_history(50_000);
        h.rail_bending_moment_nm = h.contact_force_n.iter().map(|p| 0.15 * p).collect();
        h.pad_force_n_m = h.contact_force_n.iter().map(|p| 0.85 * p).collect();
        h.ballast_force_n_m = h.contact_force_n.iter().map(|p| 0.9 * p).collect();
        history_svg(&path, "loads", &h).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_svg(&text);
        for label in [
            "bending moment (kN·m, sagging positive)",
            "pad, ballast force (kN/m, compression positive)",
            "pad force (kN/m)",
            "ballast force (kN/m)",
        ] {
            assert!(text.contains(label), "{label} missing");
        }
        // NaN loads (a run without them) draw no panel; loads of another length are an error.
        let mut none = h.clone();
        let nan = vec![f64::NAN; h.t_s.len()];
        (none.rail_bending_moment_nm, none.pad_force_n_m, none.ballast_force_n_m) = (nan.clone(), nan.clone(), nan);
        history_svg(&path, "no loads", &none).unwrap();
        assert!(!std::fs::read_to_string(&path).unwrap().contains("bending moment"));
        let mut short = h.clone();
        short.rail_bending_moment_nm.pop();
        let err = history_svg(&path, "t", &short).unwrap_err();
        assert!(err.to_string().contains("bending moment samples"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn thinning_keeps_extremes_and_breaks_at_nan() {
        let n = 100_000;
        let x: Vec<f64> = (0..n).map(|k| k as f64).collect();
        let mut y = vec![0.0; n];
        y[12_345] = 7.0;
        y[54_321] = -3.0;
        y[80_000] = f64::NAN;
        let runs = thin(&x, &y, 0.0, (n - 1) as f64, 500);
        assert_eq!(runs.len(), 2);
        let points: Vec<(f64, f64)> = runs.concat();
        assert!(points.len() <= 2 * 500 + 2);
        assert!(points.contains(&(12_345.0, 7.0)));
        assert!(points.contains(&(54_321.0, -3.0)));
        assert!(points.windows(2).all(|w| w[0].0 < w[1].0), "order kept");
        // Short series are not thinned.
        let runs = thin(&[1.0, 2.0, 3.0], &[1.0, f64::NAN, 3.0], 1.0, 3.0, 500);
        assert_eq!(runs, vec![vec![(1.0, 1.0)], vec![(3.0, 3.0)]]);
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let dir = temp_folder("errors");
        let path = dir.join("x.svg");
        assert!(matches!(peaks_svg(&path, "t", &[]), Err(PlotError::Draw { .. })));
        let nan = Series { label: "nan".into(), x: vec![1.0, 2.0], y: vec![f64::NAN, f64::NAN] };
        assert!(matches!(peaks_svg(&path, "t", &[nan]), Err(PlotError::Draw { .. })));
        let uneven = Series { label: "uneven".into(), x: vec![1.0, 2.0], y: vec![1.0] };
        assert!(matches!(peaks_svg(&path, "t", &[uneven]), Err(PlotError::Draw { .. })));
        assert!(matches!(history_svg(&path, "t", &History::default()), Err(PlotError::Draw { .. })));
        let uneven = history(vec![0.0, 1.0], vec![1.0], vec![1.0], vec![1.0], vec![1.0], vec![1.0]);
        assert!(matches!(history_svg(&path, "t", &uneven), Err(PlotError::Draw { .. })));
        assert!(!path.exists());

        // A path whose parent is a regular file cannot be written.
        let file = dir.join("not-a-folder");
        std::fs::write(&file, b"x").unwrap();
        let bad = file.join("peaks.svg");
        let err = peaks_svg(&bad, "t", &sample_series()).unwrap_err();
        assert!(matches!(err, PlotError::Io { .. }), "{err}");
        assert!(err.to_string().contains("peaks.svg"));
        assert!(matches!(history_svg(&bad, "t", &sample_history(1000)), Err(PlotError::Io { .. })));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A `<polyline>` of an SVG: its stroke colour, its width and its points (px).
    #[derive(Debug)]
    struct Polyline {
        stroke: String,
        width: String,
        points: Vec<(f64, f64)>,
    }

    /// The value of attribute `name` in the element text `el`.
    fn attr<'a>(el: &'a str, name: &str) -> Option<&'a str> {
        let start = el.find(&format!(" {name}=\""))? + name.len() + 3;
        Some(&el[start..start + el[start..].find('"')?])
    }

    /// Every polyline of an SVG.
    fn polylines(svg: &str) -> Vec<Polyline> {
        svg.split("<polyline")
            .skip(1)
            .map(|rest| {
                let el = &rest[..rest.find("/>").unwrap()];
                let points = attr(el, "points").unwrap().split_whitespace().map(|p| {
                    let (x, y) = p.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                });
                Polyline {
                    stroke: attr(el, "stroke").unwrap().to_string(),
                    width: attr(el, "stroke-width").unwrap().to_string(),
                    points: points.collect(),
                }
            })
            .collect()
    }

    /// The texts of an SVG, in order.
    fn texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .map(|rest| {
                let body = &rest[rest.find('>').unwrap() + 1..];
                body[..body.find("</text>").unwrap()].trim().to_string()
            })
            .collect()
    }

    /// The hex of a palette colour, as plotters writes it.
    fn hex(c: RGBColor) -> String {
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }

    /// The data lines of a chart: polylines of the line width with more than the two points of a
    /// legend entry, or lying in the plot area left of the legend.
    fn data_lines(svg: &str, plot_right_px: f64) -> Vec<Polyline> {
        polylines(svg)
            .into_iter()
            .filter(|p| p.width == LINE_WIDTH.to_string() && p.points.iter().all(|(x, _)| *x < plot_right_px))
            .collect()
    }

    /// What the peaks chart draws: each series as one line of its own colour (the NaN breaks the
    /// second into two runs), every point inside the plot area (the box of the axes), the
    /// legend's labels in order at the right, the axis descriptions, and the highest point at
    /// the top of the data: 100 kN + 3·4 kN/(m/s)·60 m/s = 340 kN, drawn above 300 kN's tick.
    #[test]
    fn the_peaks_chart_draws_each_series_in_its_own_colour_inside_the_axes() {
        let series = sample_series();
        let svg = render_peaks("t", &series).unwrap();
        // The axes: the y axis is the black vertical line at the plot's left, the x axis the
        // horizontal one at its bottom.
        let black: Vec<Polyline> = polylines(&svg).into_iter().filter(|p| p.stroke == "#000000").collect();
        let y_axis = black
            .iter()
            .find(|p| p.points.len() == 2 && p.points[0].0 == p.points[1].0 && p.points[1].1 - p.points[0].1 > 300.0)
            .unwrap();
        let (left, top, bottom) = (y_axis.points[0].0, y_axis.points[0].1, y_axis.points[1].1);
        let lines = data_lines(&svg, 900.0);
        let colours: Vec<String> = lines.iter().map(|l| l.stroke.clone()).collect();
        assert_eq!(colours, vec![hex(PALETTE[0]), hex(PALETTE[1]), hex(PALETTE[1]), hex(PALETTE[2])], "{lines:?}");
        // 12 points, the second series' fifth missing: 12, 4 + 7, 12.
        let counts: Vec<usize> = lines.iter().map(|l| l.points.len()).collect();
        assert_eq!(counts, vec![12, 4, 7, 12]);
        for l in &lines {
            for &(x, y) in &l.points {
                assert!(x >= left && x <= 900.0 && y >= top && y <= bottom, "({x}, {y}) outside the plot area");
            }
            // Speed increases to the right.
            assert!(l.points.windows(2).all(|w| w[1].0 > w[0].0));
        }
        // The legend: one entry per series, in order, right of the plot.
        let t = texts(&svg);
        let labels: Vec<&String> = t.iter().filter(|x| series.iter().any(|s| &s.label == *x)).collect();
        assert_eq!(labels, series.iter().map(|s| &s.label).collect::<Vec<_>>());
        assert!(t.contains(&"speed (m/s)".to_string()) && t.contains(&"peak contact force (kN)".to_string()));
        // Where the highest point is drawn, read on the y ticks (the texts right-aligned left of
        // the y axis): 100 kN + 3·4 kN/(m/s)·60 m/s = 820 kN, within a pixel.
        let ticks: Vec<(f64, f64)> = svg
            .split("<text")
            .skip(1)
            .filter(|el| el.contains("text-anchor=\"end\""))
            .filter_map(|el| {
                let value: f64 = el[el.find('>').unwrap() + 1..el.find("</text>").unwrap()].trim().parse().ok()?;
                Some((value, attr(el, "y")?.parse().ok()?))
            })
            .collect();
        assert!(ticks.len() >= 3, "{ticks:?}");
        let ((v0, y0), (v1, y1)) = (ticks[0], ticks[ticks.len() - 1]);
        let at = |kn: f64| y0 + (kn - v0) * (y1 - y0) / (v1 - v0);
        let top_point = lines[3].points.iter().copied().fold((0.0, f64::MAX), |a, p| if p.1 < a.1 { p } else { a });
        assert_eq!(top_point, *lines[3].points.last().unwrap(), "the highest is the fastest");
        assert!(
            (top_point.1 - at(820.0)).abs() <= 1.0,
            "820 kN drawn at {} px, the ticks say {}",
            top_point.1,
            at(820.0)
        );
        assert!((lines[0].points[0].1 - at(120.0)).abs() <= 1.0, "series 1 at 5 m/s: 120 kN");
    }

    /// More series than colours are small multiples: one panel, one line and one title per
    /// series, all lines of one colour, no two series in one panel.
    #[test]
    fn more_series_than_colours_are_small_multiples() {
        let speeds: Vec<f64> = (1..=8).map(|k| 5.0 * k as f64).collect();
        let series: Vec<Series> = (0..MAX_SERIES + 2)
            .map(|i| Series {
                label: format!("offset={i}"),
                x: speeds.clone(),
                y: speeds.iter().map(|v| 1e5 + 1e3 * (v + i as f64)).collect(),
            })
            .collect();
        let svg = render_peaks("many", &series).unwrap();
        let lines = data_lines(&svg, f64::MAX);
        assert_eq!(lines.len(), series.len());
        assert!(lines.iter().all(|l| l.stroke == hex(PALETTE[0]) && l.points.len() == 8));
        let t = texts(&svg);
        for s in &series {
            assert_eq!(t.iter().filter(|x| **x == s.label).count(), 1, "{} titles one panel", s.label);
        }
        // 12 panels in 4 columns of 380 px and 3 rows: each line inside its own panel's column.
        let width: f64 = attr(&svg[..svg.find('>').unwrap()], "width").unwrap().parse().unwrap();
        assert_eq!(width, 4.0 * 380.0);
        for (i, l) in lines.iter().enumerate() {
            let col = (i % 4) as f64;
            assert!(l.points.iter().all(|(x, _)| *x >= col * 380.0 && *x < (col + 1.0) * 380.0), "panel {i}");
        }
        // Up to the palette's size, one chart: as many lines as series, each its own colour.
        let ten = render_peaks("ten", &series[..MAX_SERIES]).unwrap();
        let lines = data_lines(&ten, 900.0);
        let mut colours: Vec<String> = lines.iter().map(|l| l.stroke.clone()).collect();
        colours.dedup();
        assert_eq!(colours.len(), MAX_SERIES);
    }

    #[test]
    fn single_point_and_flat_data_draw() {
        let one = Series { label: "one".into(), x: vec![20.0], y: vec![150_000.0] };
        let svg = render_peaks("one point", &[one]).unwrap();
        // One point: no line, one marker (a circle, series 0), inside the drawing.
        assert!(data_lines(&svg, 900.0).iter().all(|l| l.points.len() <= 1));
        let circles: Vec<&str> = svg.split("<circle").skip(1).collect();
        assert_eq!(
            circles.iter().filter(|c| c.contains(&hex(PALETTE[0]))).count(),
            2,
            "the point and its legend marker"
        );
        let zeros = vec![0.0; 10];
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let flat = history(t, zeros.clone(), zeros.clone(), zeros.clone(), zeros.clone(), zeros);
        let svg = render_history("flat", &flat).unwrap();
        assert!(texts(&svg).contains(&"contact force (kN)".to_string()));
    }
}
