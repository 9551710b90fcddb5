//! What a finished sweep tells: the curves of peak force against speed, and for a design study the
//! best value of one parameter in each speed band.

use crate::plot::Series;
use crate::sweep::STATUS_COLUMN;
use crate::table::{Column, Table};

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
        if status[r] != "ok" {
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

/// For each band of speeds, the value of `choose` (for example `pad_stiffness_n_m2`) whose worst
/// `peak_force_n` over the band and over the other swept parameters is the lowest.
///
/// Returns one line per band: (band low, band high, best value, its worst peak in the band).
pub fn best_by_band(table: &Table, choose: &str, bands_m_s: &[f64]) -> Vec<(f64, f64, f64, f64)> {
    let (Some(v), Some(c), Some(p), Some(status)) =
        (table.f64s("speed_m_s"), table.f64s(choose), table.f64s("peak_force_n"), table.strs(STATUS_COLUMN))
    else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for band in bands_m_s.windows(2) {
        let (lo, hi) = (band[0], band[1]);
        let last = hi == *bands_m_s.last().unwrap_or(&hi);
        let mut worst: Vec<(f64, f64)> = Vec::new();
        for r in 0..table.rows() {
            let inside = v[r] >= lo && (v[r] < hi || (last && v[r] <= hi));
            if status[r] != "ok" || !inside {
                continue;
            }
            match worst.iter_mut().find(|(x, _)| *x == c[r]) {
                Some(entry) => entry.1 = entry.1.max(p[r]),
                None => worst.push((c[r], p[r])),
            }
        }
        if let Some(&(best, peak)) = worst.iter().min_by(|a, b| a.1.total_cmp(&b.1)) {
            out.push((lo, hi, best, peak));
        }
    }
    out
}
