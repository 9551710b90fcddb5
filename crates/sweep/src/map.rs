//! Peak-force maps: a heat map of a summary field over two swept axes, with a colour bar and
//! labelled contour lines.
//!
//! Cells are centred on the grid values and their edges lie half way between neighbouring values
//! (the outer edges half a neighbouring step out), so uneven grids are drawn as they are. The
//! colour scale is viridis (perceptually uniform, readable in grey print and with colour-vision
//! deficiency), one scale for every panel. Contours are drawn by marching squares on the lattice
//! of grid values with linear interpolation along each edge (a saddle is resolved by the mean of
//! its four corners); a level is crossed where one corner is above it and the next at or below,
//! as in a limit search. When the study has more axes than the two drawn, every combination of
//! the others gets its own panel (small multiples); the rows are never averaged. Failed points
//! (status not `ok`) are grey cells.
//!
//! The SVG is written by hand: every cell is a `<rect class="cell">` carrying its grid values and
//! field value (`data-x`, `data-y`, `data-value`, SI units), every level a `<path class="contour"
//! data-level="…">`, so the picture can be checked by a program as well as by eye.

use crate::atomic::write_atomic;
use crate::columns::{Status, EXCEEDED_VALUE_COLUMN, LIMIT_VALUE_COLUMN, STATUS_COLUMN};
pub use crate::study::{numeric_axes, MapBlock, MAP_KEYS};
use crate::study::{Axis, Study};
use crate::table::{read_parquet, Column, Table};
use crate::units::{format_number, unit, Unit};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;
use wheelflat_core::error::Shown;

/// The field a map shows unless told otherwise.
pub const DEFAULT_FIELD: &str = "peak_force_n";
/// The most panels a map draws; beyond, it is refused with the axes to fix.
pub const MAX_PANELS: usize = 16;
/// The map's file name in a sweep's output folder.
pub const MAP_FILE: &str = "map.svg";

/// Viridis (matplotlib's default colour map) at 0, 1/7, …, 1, interpolated linearly in RGB.
pub const VIRIDIS: [[u8; 3]; 8] = [
    [68, 1, 84],
    [70, 50, 127],
    [54, 92, 141],
    [39, 127, 143],
    [31, 162, 136],
    [74, 194, 110],
    [160, 219, 57],
    [254, 232, 37],
];

/// The colour of a cell without a value (a failed point).
pub const NO_VALUE_COLOUR: &str = "#d0d0d0";

/// The colour at `t` in [0, 1] (clamped) as `#rrggbb`.
pub fn viridis(t: f64) -> String {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let s = t * (VIRIDIS.len() - 1) as f64;
    let k = (s.floor() as usize).min(VIRIDIS.len() - 2);
    let f = s - k as f64;
    let c: Vec<u8> = (0..3)
        .map(|i| (VIRIDIS[k][i] as f64 + f * (VIRIDIS[k + 1][i] as f64 - VIRIDIS[k][i] as f64)).round() as u8)
        .collect();
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// Why a map could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The request does not fit the table (an axis or field that is not there, too many panels):
    /// bad input.
    #[error("{0}")]
    Input(String),
    /// The table could not be read or the map written.
    #[error("{path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// What to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct MapRequest {
    /// The x axis (a swept numeric parameter).
    pub x: String,
    /// The y axis.
    pub y: String,
    /// The field shown.
    pub field: String,
    /// The contour levels, in the field's SI unit.
    pub levels: Vec<f64>,
}

/// Parses `--levels 350000,400000`.
pub fn parse_levels(text: &str) -> std::result::Result<Vec<f64>, MapError> {
    text.split(',')
        .map(|s| s.trim())
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                MapError::Input(format!(
                    "--levels {text}: `{s}` is not a number; expected numbers separated by commas, in the field's SI unit (N for a force), for example 350000,400000"
                ))
            })
        })
        .collect()
}

/// One panel: the rows of one combination of the other axes.
struct Panel {
    title: String,
    xs: Vec<f64>,
    ys: Vec<f64>,
    /// `values[j][i]` at (xs[i], ys[j]); NaN where there is no value.
    values: Vec<Vec<f64>>,
    /// True where a row exists.
    present: Vec<Vec<bool>>,
}

/// Sorted distinct finite values.
fn distinct(mut v: Vec<f64>) -> Vec<f64> {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// Splits the table into panels (combinations of the other axes, in order of first appearance)
/// and lays each panel's rows on its grid.
fn panels(table: &Table, axes: &[Axis], req: &MapRequest) -> std::result::Result<Vec<Panel>, MapError> {
    let col = |n: &str| -> std::result::Result<&[f64], MapError> {
        table.f64s(n).ok_or_else(|| MapError::Input(format!("the table has no numeric column `{n}`")))
    };
    let (xs, ys, vs) = (col(&req.x)?, col(&req.y)?, col(&req.field)?);
    let status = table.strs(STATUS_COLUMN);
    let others: Vec<&Axis> = axes.iter().filter(|a| !a.names.contains(&req.x) && !a.names.contains(&req.y)).collect();
    let key = |r: usize| -> String {
        others
            .iter()
            .map(|a| {
                let n = &a.names[0];
                let shown = match table.column(n) {
                    Some(Column::F64(v)) => unit(n).show(v[r]),
                    Some(Column::Str(v)) => v[r].clone(),
                    None => String::new(),
                };
                format!("{} = {shown}", unit(n).words)
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut order: Vec<String> = Vec::new();
    let mut rows_of: Vec<Vec<usize>> = Vec::new();
    for r in 0..table.rows() {
        let k = key(r);
        match order.iter().position(|o| *o == k) {
            Some(i) => rows_of[i].push(r),
            None => {
                order.push(k);
                rows_of.push(vec![r]);
            }
        }
        if order.len() > MAX_PANELS {
            let names: Vec<&str> = others.iter().map(|a| a.names[0].as_str()).collect();
            return Err(MapError::Input(format!(
                "the map of {} × {} would need more than {MAX_PANELS} panels, one per combination of {}: fix {} (give {} in the study's base) or map other axes",
                req.x,
                req.y,
                names.join(", "),
                if names.len() > 1 { "some of them" } else { "it" },
                if names.len() > 1 { "them" } else { "it" }
            )));
        }
    }
    let mut out = Vec::new();
    for (title, rows) in order.into_iter().zip(rows_of) {
        let gx = distinct(rows.iter().map(|&r| xs[r]).collect());
        let gy = distinct(rows.iter().map(|&r| ys[r]).collect());
        let mut values = vec![vec![f64::NAN; gx.len()]; gy.len()];
        let mut present = vec![vec![false; gx.len()]; gy.len()];
        for &r in &rows {
            let (Some(i), Some(j)) = (gx.iter().position(|v| *v == xs[r]), gy.iter().position(|v| *v == ys[r])) else {
                continue;
            };
            if present[j][i] {
                return Err(MapError::Input(format!(
                    "two rows at {} = {}, {} = {}{}: the table has an axis the study does not name; a map never averages",
                    req.x,
                    xs[r].shown(),
                    req.y,
                    ys[r].shown(),
                    if title.is_empty() { String::new() } else { format!(" ({title})") }
                )));
            }
            present[j][i] = true;
            // `ok`, or a limit search's answer (`never exceeded`, `exceeded at from`), whose
            // missing value is NaN: a grid point's or a search's error is no value.
            let ok = status.is_none_or(|s| Status::parse(&s[r]).has_value());
            values[j][i] = if ok { vs[r] } else { f64::NAN };
        }
        out.push(Panel { title, xs: gx, ys: gy, values, present });
    }
    Ok(out)
}

/// Cell edges: half way between values, the outer ones half a neighbouring step out.
pub fn cell_edges(values: &[f64]) -> Vec<f64> {
    match values.len() {
        0 => Vec::new(),
        1 => {
            let half = if values[0] == 0.0 { 0.5 } else { 0.05 * values[0].abs() };
            vec![values[0] - half, values[0] + half]
        }
        n => {
            let mut e = Vec::with_capacity(n + 1);
            e.push(values[0] - 0.5 * (values[1] - values[0]));
            e.extend(values.windows(2).map(|w| 0.5 * (w[0] + w[1])));
            e.push(values[n - 1] + 0.5 * (values[n - 1] - values[n - 2]));
            e
        }
    }
}

/// About `count` round tick values covering [lo, hi].
fn ticks(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    if !(hi > lo) {
        return vec![lo];
    }
    let raw = (hi - lo) / count.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).map(|v| if v.abs() < 1e-12 * step { 0.0 } else { v }).collect()
}

/// One contour segment per square crossed, in the lattice's coordinates (x, y values).
pub fn contour_segments(xs: &[f64], ys: &[f64], values: &[Vec<f64>], level: f64) -> Vec<[(f64, f64); 2]> {
    let mut out = Vec::new();
    for j in 0..ys.len().saturating_sub(1) {
        for i in 0..xs.len().saturating_sub(1) {
            // Corners: bottom-left, bottom-right, top-right, top-left.
            let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let f: Vec<f64> = c.iter().map(|&(a, b)| values[b][a]).collect();
            if f.iter().any(|v| !v.is_finite()) {
                continue;
            }
            let above: Vec<bool> = f.iter().map(|v| *v > level).collect();
            // Edge k joins corner k and corner k+1: bottom, right, top, left.
            let cross = |k: usize| -> Option<(f64, f64)> {
                let (a, b) = (k, (k + 1) % 4);
                if above[a] == above[b] {
                    return None;
                }
                let t = (level - f[a]) / (f[b] - f[a]);
                let (pa, pb) = ((xs[c[a].0], ys[c[a].1]), (xs[c[b].0], ys[c[b].1]));
                Some((pa.0 + t * (pb.0 - pa.0), pa.1 + t * (pb.1 - pa.1)))
            };
            let points: Vec<(usize, (f64, f64))> = (0..4).filter_map(|k| cross(k).map(|p| (k, p))).collect();
            match points.len() {
                2 => out.push([points[0].1, points[1].1]),
                4 => {
                    // A saddle: isolate the two corners on the other side than the centre.
                    let centre_above = f.iter().sum::<f64>() / 4.0 > level;
                    for k in 0..4 {
                        if above[k] != centre_above {
                            let before = (k + 3) % 4; // the edge ending at corner k
                            out.push([points[before].1, points[k].1]);
                        }
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// Escapes text for SVG.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Dash patterns of the levels, in order.
const DASHES: [&str; 4] = ["", "9 5", "3 4", "12 4 3 4"];

/// Panel geometry (px).
const PLOT_W: f64 = 520.0;
const PLOT_H: f64 = 380.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 24.0;
const TOP: f64 = 34.0;
const BOTTOM: f64 = 58.0;
const TITLE_H: f64 = 44.0;
const BAR_W: f64 = 150.0;

/// A linear map from values to pixels.
#[derive(Clone, Copy)]
struct Scale {
    v0: f64,
    v1: f64,
    p0: f64,
    p1: f64,
}

impl Scale {
    fn at(&self, v: f64) -> f64 {
        self.p0 + (v - self.v0) / (self.v1 - self.v0) * (self.p1 - self.p0)
    }
}

/// The map as SVG text.
pub fn render(table: &Table, study: &Study, req: &MapRequest, title: &str) -> std::result::Result<String, MapError> {
    let panels = panels(table, &study.axes, req)?;
    let finite: Vec<f64> =
        panels.iter().flat_map(|p| p.values.iter().flatten().copied()).filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return Err(MapError::Input(format!("no point has a value of {}: nothing to map", req.field)));
    }
    let (mut lo, mut hi) = finite.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    if !(hi > lo) {
        let half = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
        (lo, hi) = (lo - half, hi + half);
    }
    let colour = |v: f64| if v.is_finite() { viridis((v - lo) / (hi - lo)) } else { NO_VALUE_COLOUR.to_string() };
    let (xu, yu, fu): (Unit, Unit, Unit) = (unit(&req.x), unit(&req.y), field_unit(study, &req.field));
    let n = panels.len();
    let cols = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(cols);
    let (pw, ph) = (LEFT + PLOT_W + RIGHT, TOP + PLOT_H + BOTTOM);
    let width = cols as f64 * pw + BAR_W;
    let height = TITLE_H + rows as f64 * ph;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif">"#
    );
    let _ = writeln!(s, r#"<rect x="0" y="0" width="{width}" height="{height}" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text class="title" x="{}" y="28" font-size="19" text-anchor="middle">{}</text>"#,
        width / 2.0,
        esc(title)
    );
    let level_text = |k: usize| fu.show(req.levels[k]);
    for (p, panel) in panels.iter().enumerate() {
        let (ox, oy) = ((p % cols) as f64 * pw, TITLE_H + (p / cols) as f64 * ph);
        let (x0, y0) = (ox + LEFT, oy + TOP);
        let (ex, ey) = (cell_edges(&panel.xs), cell_edges(&panel.ys));
        let sx = Scale { v0: ex[0], v1: ex[ex.len() - 1], p0: x0, p1: x0 + PLOT_W };
        let sy = Scale { v0: ey[0], v1: ey[ey.len() - 1], p0: y0 + PLOT_H, p1: y0 };
        let _ = writeln!(s, r#"<g class="panel" data-panel="{}">"#, esc(&panel.title));
        if !panel.title.is_empty() {
            let _ = writeln!(
                s,
                r#"<text x="{:.2}" y="{:.2}" font-size="15" text-anchor="middle">{}</text>"#,
                x0 + PLOT_W / 2.0,
                y0 - 10.0,
                esc(&panel.title)
            );
        }
        let _ = writeln!(s, r#"<g class="cells" shape-rendering="crispEdges">"#);
        for (j, &y) in panel.ys.iter().enumerate() {
            for (i, &x) in panel.xs.iter().enumerate() {
                if !panel.present[j][i] {
                    continue;
                }
                let v = panel.values[j][i];
                let (a, b) = (sx.at(ex[i]), sx.at(ex[i + 1]));
                let (c, d) = (sy.at(ey[j + 1]), sy.at(ey[j]));
                let _ = writeln!(
                    s,
                    r#"<rect class="cell" data-x="{x}" data-y="{y}" data-value="{v}" x="{a:.2}" y="{c:.2}" width="{:.2}" height="{:.2}" fill="{}"/>"#,
                    b - a,
                    d - c,
                    colour(v)
                );
            }
        }
        let _ = writeln!(s, "</g>");
        // Axes: frame, ticks, labels.
        let _ = writeln!(
            s,
            r#"<rect x="{x0:.2}" y="{y0:.2}" width="{PLOT_W}" height="{PLOT_H}" fill="none" stroke="black" stroke-width="1"/>"#
        );
        for t in ticks(ex[0] * xu.scale, ex[ex.len() - 1] * xu.scale, 8) {
            let px = sx.at(t / xu.scale);
            let _ = writeln!(
                s,
                r#"<line x1="{px:.2}" y1="{:.2}" x2="{px:.2}" y2="{:.2}" stroke="black"/><text x="{px:.2}" y="{:.2}" font-size="13" text-anchor="middle">{}</text>"#,
                y0 + PLOT_H,
                y0 + PLOT_H + 5.0,
                y0 + PLOT_H + 20.0,
                format_number(t)
            );
        }
        for t in ticks(ey[0] * yu.scale, ey[ey.len() - 1] * yu.scale, 7) {
            let py = sy.at(t / yu.scale);
            let _ = writeln!(
                s,
                r#"<line x1="{:.2}" y1="{py:.2}" x2="{x0:.2}" y2="{py:.2}" stroke="black"/><text x="{:.2}" y="{:.2}" font-size="13" text-anchor="end">{}</text>"#,
                x0 - 5.0,
                x0 - 8.0,
                py + 4.5,
                format_number(t)
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{:.2}" y="{:.2}" font-size="15" text-anchor="middle">{}</text>"#,
            x0 + PLOT_W / 2.0,
            y0 + PLOT_H + 44.0,
            esc(&xu.label())
        );
        let (lx, ly) = (ox + 22.0, y0 + PLOT_H / 2.0);
        let _ = writeln!(
            s,
            r#"<text x="{lx:.2}" y="{ly:.2}" font-size="15" text-anchor="middle" transform="rotate(-90 {lx:.2} {ly:.2})">{}</text>"#,
            esc(&yu.label())
        );
        // Contours, then their labels on top.
        let mut labels = Vec::new();
        for (k, &level) in req.levels.iter().enumerate() {
            let segments = contour_segments(&panel.xs, &panel.ys, &panel.values, level);
            let mut d = String::new();
            for [a, b] in &segments {
                let _ = write!(d, "M{:.2} {:.2}L{:.2} {:.2}", sx.at(a.0), sy.at(a.1), sx.at(b.0), sy.at(b.1));
            }
            let dash = DASHES[k % DASHES.len()];
            let dash = if dash.is_empty() { String::new() } else { format!(r#" stroke-dasharray="{dash}""#) };
            let _ = writeln!(
                s,
                r#"<path class="contour" data-level="{level}" d="{d}" fill="none" stroke="white" stroke-width="4" stroke-linecap="round" opacity="0.8"/>"#
            );
            let _ = writeln!(
                s,
                r#"<path class="contour-line" data-level="{level}" d="{d}" fill="none" stroke="black" stroke-width="1.8"{dash}/>"#
            );
            // The label at the segment nearest the panel's centre.
            let centre = (x0 + PLOT_W / 2.0, y0 + PLOT_H / 2.0);
            let nearest = segments
                .iter()
                .map(|[a, b]| ((sx.at(a.0) + sx.at(b.0)) / 2.0, (sy.at(a.1) + sy.at(b.1)) / 2.0))
                .min_by(|p, q| {
                    let dist = |r: &(f64, f64)| (r.0 - centre.0).powi(2) + (r.1 - centre.1).powi(2);
                    dist(p).total_cmp(&dist(q))
                });
            if let Some((lx, ly)) = nearest {
                labels.push((lx, ly, level_text(k)));
            }
        }
        for (lx, ly, text) in labels {
            let _ = writeln!(
                s,
                r#"<text class="contour-label" x="{lx:.2}" y="{:.2}" font-size="13" font-weight="bold" text-anchor="middle" stroke="white" stroke-width="4" paint-order="stroke">{}</text>"#,
                ly + 4.5,
                esc(&text)
            );
        }
        let _ = writeln!(s, "</g>");
    }
    // The colour bar: one scale for every panel, the levels marked on it.
    let (bx, by, bh) = (cols as f64 * pw + 20.0, TITLE_H + TOP, PLOT_H);
    let bar = Scale { v0: lo, v1: hi, p0: by + bh, p1: by };
    let _ = writeln!(s, r#"<g class="colour-bar">"#);
    let steps = 64;
    for k in 0..steps {
        let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
        let (top, bottom) = (by + bh * (1.0 - b), by + bh * (1.0 - a));
        let _ = writeln!(
            s,
            r#"<rect x="{bx:.2}" y="{top:.2}" width="22" height="{:.2}" fill="{}" stroke="none" shape-rendering="crispEdges"/>"#,
            bottom - top + 0.5,
            viridis((a + b) / 2.0)
        );
    }
    let _ = writeln!(s, r#"<rect x="{bx:.2}" y="{by:.2}" width="22" height="{bh}" fill="none" stroke="black"/>"#);
    for t in ticks(lo * fu.scale, hi * fu.scale, 7) {
        let py = bar.at(t / fu.scale);
        let _ = writeln!(
            s,
            r#"<line x1="{:.2}" y1="{py:.2}" x2="{:.2}" y2="{py:.2}" stroke="black"/><text x="{:.2}" y="{:.2}" font-size="13">{}</text>"#,
            bx + 22.0,
            bx + 27.0,
            bx + 30.0,
            py + 4.5,
            format_number(t)
        );
    }
    for (k, &level) in req.levels.iter().enumerate() {
        if level >= lo && level <= hi {
            let py = bar.at(level);
            let dash = DASHES[k % DASHES.len()];
            let dash = if dash.is_empty() { String::new() } else { format!(r#" stroke-dasharray="{dash}""#) };
            let _ = writeln!(
                s,
                r#"<line x1="{:.2}" y1="{py:.2}" x2="{:.2}" y2="{py:.2}" stroke="white" stroke-width="4"/><line x1="{:.2}" y1="{py:.2}" x2="{:.2}" y2="{py:.2}" stroke="black" stroke-width="1.8"{dash}/>"#,
                bx - 3.0,
                bx + 25.0,
                bx - 3.0,
                bx + 25.0
            );
        }
    }
    let (lx, ly) = (bx + 112.0, by + bh / 2.0);
    let _ = writeln!(
        s,
        r#"<text x="{lx:.2}" y="{ly:.2}" font-size="15" text-anchor="middle" transform="rotate(-90 {lx:.2} {ly:.2})">{}</text>"#,
        esc(&fu.label())
    );
    if panels.iter().any(|p| p.values.iter().flatten().zip(p.present.iter().flatten()).any(|(v, on)| *on && v.is_nan()))
    {
        let _ = writeln!(
            s,
            r#"<rect x="{bx:.2}" y="{:.2}" width="22" height="14" fill="{NO_VALUE_COLOUR}" stroke="black"/><text x="{:.2}" y="{:.2}" font-size="13">no value</text>"#,
            by + bh + 16.0,
            bx + 28.0,
            by + bh + 27.0
        );
    }
    let _ = writeln!(s, "</g>\n</svg>");
    Ok(s)
}

/// Reads a sweep's `peaks.parquet`, checks the request against it and writes the map.
pub fn map_file(
    peaks: &Path,
    x: &str,
    y: &str,
    field: Option<&str>,
    levels: &[f64],
    out: &Path,
) -> std::result::Result<(), MapError> {
    let (table, meta) = read_parquet(peaks).map_err(|e| MapError::Input(e.to_string()))?;
    let study_json = meta
        .iter()
        .find(|(k, _)| k == "wheelflat.study")
        .and_then(|(_, v)| serde_json::from_str::<Value>(v).ok())
        .ok_or_else(|| {
            MapError::Input(format!(
                "{}: no wheelflat.study metadata: not a file written by wheelflat sweep",
                peaks.display()
            ))
        })?;
    let study = Study::from_json(study_json)
        .map_err(|e| MapError::Input(format!("{}: its study does not parse: {e}", peaks.display())))?;
    let req = MapRequest {
        x: x.to_string(),
        y: y.to_string(),
        field: field.unwrap_or(DEFAULT_FIELD).to_string(),
        levels: levels.to_vec(),
    };
    check_request(&table, &study, &req).map_err(|m| MapError::Input(format!("{}: {m}", peaks.display())))?;
    let svg = render(&table, &study, &req, &map_title(&study, &req))?;
    write_atomic(out, svg.as_bytes())
        .map_err(|e| MapError::Io { path: out.display().to_string(), message: e.to_string() })
}

/// The unit of a field: from its name, or for a limit table's `limit_value` and `exceeded_value`
/// the searched parameter's (`speed limit (m/s)`).
pub fn field_unit(study: &Study, field: &str) -> Unit {
    match (&study.limit, field) {
        (Some(l), LIMIT_VALUE_COLUMN | EXCEEDED_VALUE_COLUMN) => {
            let p = unit(&l.parameter);
            let what = if field == LIMIT_VALUE_COLUMN { "limit" } else { "exceeded" };
            Unit { words: format!("{} {what}", p.words), ..p }
        }
        _ => unit(field),
    }
}

/// The title: the study, the field and the levels.
fn map_title(study: &Study, req: &MapRequest) -> String {
    let fu = field_unit(study, &req.field);
    let levels = if req.levels.is_empty() {
        String::new()
    } else {
        format!(", contours at {}", req.levels.iter().map(|l| fu.show(*l)).collect::<Vec<_>>().join(" and "))
    };
    format!("{}: {}{levels}", study.name, fu.words)
}

/// Checks that x and y are numeric swept parameters of different axes and that the field is a
/// numeric column.
fn check_request(table: &Table, study: &Study, req: &MapRequest) -> std::result::Result<(), String> {
    let numeric: Vec<String> =
        study.swept_names().into_iter().filter(|n| matches!(table.column(n), Some(Column::F64(_)))).collect();
    for (flag, name) in [("--x", &req.x), ("--y", &req.y)] {
        if !numeric.contains(name) {
            return Err(format!(
                "{flag} {name}: not a numeric swept parameter of this sweep; expected one of {}",
                if numeric.is_empty() { "(none)".to_string() } else { numeric.join(", ") }
            ));
        }
    }
    if req.x == req.y {
        return Err(format!("--x and --y are both {}: give two different axes", req.x));
    }
    if study.axes.iter().any(|a| a.names.contains(&req.x) && a.names.contains(&req.y)) {
        return Err(format!("{} and {} vary together (one zip group): they are one axis, not two", req.x, req.y));
    }
    if !matches!(table.column(&req.field), Some(Column::F64(_))) || req.field == "point" {
        let fields: Vec<&str> = wheelflat_core::Summary::NAMES.to_vec();
        return Err(format!(
            "--field {}: not a numeric field of the table; expected one of {}",
            req.field,
            fields.join(", ")
        ));
    }
    Ok(())
}

/// After a sweep: `map.svg` over the study's `map` block, or its first two numeric axes. Returns
/// a note instead when there is nothing to map (fewer than two numeric axes) or too many panels.
pub fn sweep_map(table: &Table, study: &Study, path: &Path) -> std::result::Result<Option<String>, MapError> {
    let block = study.map.clone().unwrap_or_default();
    let numeric = numeric_axes(&study.axes);
    let (Some(x), Some(y)) = (block.x.or(numeric.first().cloned()), block.y.or(numeric.get(1).cloned())) else {
        return Ok(None);
    };
    let req = MapRequest { x, y, field: block.field.unwrap_or(DEFAULT_FIELD.to_string()), levels: block.levels };
    if let Err(m) = check_request(table, study, &req) {
        return Ok(Some(format!("no map: {m}")));
    }
    match render(table, study, &req, &map_title(study, &req)) {
        Ok(svg) => {
            write_atomic(path, svg.as_bytes())
                .map_err(|e| MapError::Io { path: path.display().to_string(), message: e.to_string() })?;
            Ok(None)
        }
        Err(MapError::Input(m)) => Ok(Some(format!("no map: {m}"))),
        Err(e) => Err(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_control_points() {
        assert_eq!(viridis(0.0), "#440154");
        assert_eq!(viridis(1.0), "#fee825");
        assert_eq!(viridis(3.0 / 7.0), "#277f8f");
        assert_eq!(viridis(-1.0), viridis(0.0));
        assert_eq!(viridis(2.0), viridis(1.0));
    }

    #[test]
    fn edges_of_uneven_grids_are_midpoints() {
        assert_eq!(cell_edges(&[1.0, 2.0, 4.0]), vec![0.5, 1.5, 3.0, 5.0]);
        assert_eq!(cell_edges(&[10.0]), vec![9.5, 10.5]);
        assert_eq!(ticks(0.0, 1.0, 5), vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
    }

    /// A linear field is contoured exactly by marching squares: every segment's ends lie on the
    /// level line; a saddle is split by its centre.
    #[test]
    fn contours_of_a_linear_field_lie_on_the_level() {
        let xs = [0.0, 1.0, 3.0, 3.5, 6.0];
        let ys = [0.0, 0.5, 2.0, 4.0];
        let f = |x: f64, y: f64| 2.0 * x + 3.0 * y;
        let values: Vec<Vec<f64>> = ys.iter().map(|&y| xs.iter().map(|&x| f(x, y)).collect()).collect();
        let segments = contour_segments(&xs, &ys, &values, 7.0);
        assert!(segments.len() >= 3);
        for [a, b] in segments {
            assert!((f(a.0, a.1) - 7.0).abs() < 1e-12 && (f(b.0, b.1) - 7.0).abs() < 1e-12);
        }
        let saddle = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        assert_eq!(contour_segments(&[0.0, 1.0], &[0.0, 1.0], &saddle, 0.4).len(), 2);
        assert!(contour_segments(&[0.0, 1.0], &[0.0, 1.0], &saddle, 2.0).is_empty());
    }
}
