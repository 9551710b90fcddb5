//! What a finished sweep tells: the curves of a summary field against speed, and for a design study
//! the best value of one parameter in each speed band, by one or more summary fields.

use crate::columns::{Status, STATUS_COLUMN};
use crate::plot::Series;
use crate::study::Choose;
use crate::table::{Column, Table};
use serde_json::{json, Map, Value};

/// The x axis of a sweep's chart: speed when it is swept, else the first swept numeric axis.
pub fn x_axis(table: &Table, swept: &[String]) -> Option<String> {
    let numeric = |n: &String| matches!(table.column(n), Some(Column::F64(_)));
    if swept.iter().any(|n| n == "speed_m_s") {
        return Some("speed_m_s".to_string());
    }
    swept.iter().find(|n| numeric(n)).cloned()
}

fn cell(table: &Table, name: &str, row: usize) -> String {
    match table.column(name) {
        // 44000 stays 44000; 200000000 reads better as 2e8.
        Some(Column::F64(v)) if v[row] != 0.0 && !(1e-3..1e5).contains(&v[row].abs()) => format!("{:e}", v[row]),
        Some(Column::F64(v)) => format!("{}", v[row]),
        Some(Column::Str(v)) => v[row].clone(),
        None => String::new(),
    }
}

/// `y` against the x axis, one series per combination of the other swept parameters, in order of
/// first appearance; points whose status is not `ok` are left out.
pub fn series(table: &Table, swept: &[String], y: &str) -> Vec<Series> {
    let Some(x_name) = x_axis(table, swept) else { return Vec::new() };
    let (Some(xs), Some(ys), Some(status)) = (table.f64s(&x_name), table.f64s(y), table.strs(STATUS_COLUMN)) else {
        return Vec::new();
    };
    let others: Vec<&String> = swept.iter().filter(|n| **n != x_name).collect();
    let mut out: Vec<Series> = Vec::new();
    for r in 0..table.rows() {
        if !Status::parse(&status[r]).is_ok() {
            continue;
        }
        let label = if others.is_empty() {
            y.to_string()
        } else {
            others.iter().map(|n| format!("{n}={}", cell(table, n, r))).collect::<Vec<_>>().join(", ")
        };
        let i = match out.iter().position(|s| s.label == label) {
            Some(i) => i,
            None => {
                out.push(Series { label, x: Vec::new(), y: Vec::new() });
                out.len() - 1
            }
        };
        out[i].x.push(xs[r]);
        out[i].y.push(ys[r]);
    }
    for s in &mut out {
        let mut idx: Vec<usize> = (0..s.x.len()).collect();
        idx.sort_by(|&a, &b| s.x[a].total_cmp(&s.x[b]));
        (s.x, s.y) = (idx.iter().map(|&i| s.x[i]).collect(), idx.iter().map(|&i| s.y[i]).collect());
    }
    out
}

/// The summary fields a design answer reports for its chosen value (declared with the study, whose
/// runs compute them).
pub use crate::study::CRITERIA;

/// One speed band's answer to a [`Choose`].
#[derive(Debug, Clone, PartialEq)]
pub struct BandChoice {
    /// The band's lower edge (m/s).
    pub speed_from_m_s: f64,
    /// The band's upper edge (m/s).
    pub speed_to_m_s: f64,
    /// The chosen value of the parameter.
    pub value: f64,
    /// The worst (largest) value of the choice's field over the band for that value.
    pub worst: f64,
    /// For that value, the worst over the band of each of [`CRITERIA`] the table has.
    pub worst_of: Vec<(&'static str, f64)>,
}

/// For each band of speeds, the value of `choose.parameter` (for example `pad_stiffness_n_m2`)
/// whose worst `choose.field` (for example `peak_force_n`) over the band and over the other swept
/// parameters is the lowest; with, for that value, the worst of each of [`CRITERIA`] over the band.
/// Points whose status is not `ok` are left out; a band without points has no line.
pub fn best_by_band(table: &Table, choose: &Choose) -> Vec<BandChoice> {
    let (Some(v), Some(c), Some(y), Some(status)) =
        (table.f64s("speed_m_s"), table.f64s(&choose.parameter), table.f64s(&choose.field), table.strs(STATUS_COLUMN))
    else {
        return Vec::new();
    };
    let bands = &choose.speed_bands_m_s;
    let mut out = Vec::new();
    for band in bands.windows(2) {
        let (lo, hi) = (band[0], band[1]);
        let last = hi == *bands.last().unwrap_or(&hi);
        let inside = |r: usize| Status::parse(&status[r]).is_ok() && v[r] >= lo && (v[r] < hi || (last && v[r] <= hi));
        let mut worst: Vec<(f64, f64)> = Vec::new();
        for r in (0..table.rows()).filter(|&r| inside(r)) {
            match worst.iter_mut().find(|(x, _)| *x == c[r]) {
                Some(entry) => entry.1 = entry.1.max(y[r]),
                None => worst.push((c[r], y[r])),
            }
        }
        if let Some(&(best, peak)) = worst.iter().min_by(|a, b| a.1.total_cmp(&b.1)) {
            let worst_of = CRITERIA
                .iter()
                .filter_map(|&name| {
                    let col = table.f64s(name)?;
                    let w = (0..table.rows())
                        .filter(|&r| inside(r) && c[r] == best)
                        .map(|r| col[r])
                        .fold(f64::NEG_INFINITY, f64::max);
                    Some((name, w))
                })
                .collect();
            out.push(BandChoice { speed_from_m_s: lo, speed_to_m_s: hi, value: best, worst: peak, worst_of });
        }
    }
    out
}

/// A value with its unit, in kilo-units, as a line of the answer shows it.
fn shown(name: &str, value: f64) -> String {
    let (what, unit) = match name {
        "peak_force_n" => ("contact force", "kN"),
        "peak_bending_moment_nm" => ("bending moment", "kN·m"),
        "peak_pad_force_n_m" => ("pad force", "kN/m"),
        "peak_ballast_force_n_m" => ("ballast force", "kN/m"),
        _ => return format!("{name} {value}"),
    };
    format!("{what} {:.1} {unit}", value / 1e3)
}

/// The answers to a study's design questions: the printed lines and the `choice.json` document.
///
/// One question gives its answer as the document itself, `{"parameter", "field", "bands": [...]}`;
/// several give `{"choices": [...]}`, one such answer each, in the file's order. Each band holds
/// `speed_from_m_s`, `speed_to_m_s`, the chosen value under the parameter's name, then
/// `worst_<field>` and `worst_<criterion>` for each of [`CRITERIA`].
pub fn choices(table: &Table, choose: &[Choose]) -> (Vec<String>, Value) {
    let mut lines = Vec::new();
    let mut answers = Vec::new();
    for ch in choose {
        let bands: Vec<Value> = best_by_band(table, ch)
            .into_iter()
            .map(|b| {
                let mut m = Map::new();
                m.insert("speed_from_m_s".into(), json!(b.speed_from_m_s));
                m.insert("speed_to_m_s".into(), json!(b.speed_to_m_s));
                m.insert(ch.parameter.clone(), json!(b.value));
                m.insert(format!("worst_{}", ch.field), json!(b.worst));
                for (name, w) in &b.worst_of {
                    m.insert(format!("worst_{name}"), json!(w));
                }
                let costs: Vec<String> = b.worst_of.iter().map(|(n, w)| shown(n, *w)).collect();
                lines.push(format!(
                    "{}-{} m/s: lowest {} with {} = {} (worst over the band: {})",
                    b.speed_from_m_s,
                    b.speed_to_m_s,
                    ch.field,
                    ch.parameter,
                    b.value,
                    costs.join(", ")
                ));
                Value::Object(m)
            })
            .collect();
        answers.push(json!({"parameter": ch.parameter, "field": ch.field, "bands": bands}));
    }
    let doc = if answers.len() == 1 { answers.pop().expect("one") } else { json!({"choices": answers}) };
    (lines, doc)
}
