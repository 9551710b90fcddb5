//! Statistics over realisations: a sweep's points grouped by every swept parameter but the
//! study's `statistics.over` (one seed is one rail; the distribution is over rails), each group
//! summarised by its count, mean, standard deviation, quantiles, minimum and maximum
//! (`statistics.parquet`), and drawn as a median with a band (`statistics.svg`).
//!
//! The quantile q of n sorted values x₀ ≤ … ≤ x_{n−1} is linear between the order statistics at
//! (n − 1)·q (Hyndman and Fan's type 7, the default of numpy and R), so the 0 and 1 quantiles are
//! the minimum and the maximum. The standard deviation is the sample one (n − 1 in the
//! denominator), NaN for fewer than two values. Only points whose status is `ok` and whose value
//! is finite count.

use crate::columns::{Status, STATUS_COLUMN};
use crate::plot::{self, Band, PlotError};
use crate::report::x_axis;
use crate::study::{StatisticsBlock, Study};
use crate::table::{Column, Table};
use crate::units::unit;
use std::path::Path;

/// The statistics table's file in a sweep's folder.
pub const STATISTICS_FILE: &str = "statistics.parquet";
/// The statistics chart's file in a sweep's folder.
pub const STATISTICS_CHART: &str = "statistics.svg";
/// The column of a group's number of realisations (points with status `ok`).
pub const COUNT_COLUMN: &str = "count";

/// The column name of quantile `q` of `field`: `peak_force_n_p50`, `peak_force_n_p97_5`.
pub fn quantile_column(field: &str, q: f64) -> String {
    let pct = format!("{}", (q * 1e6).round() / 1e4);
    format!("{field}_p{}", pct.replace('.', "_"))
}

/// Quantile `q` of `sorted` (ascending, finite), linear between order statistics (type 7); NaN
/// when empty.
///
/// ```
/// use wheelflat_sweep::statistics::quantile;
/// let x = [1.0, 2.0, 3.0, 4.0];
/// assert_eq!(quantile(&x, 0.5), 2.5);
/// assert_eq!(quantile(&x, 0.0), 1.0);
/// assert_eq!(quantile(&x, 1.0), 4.0);
/// assert!((quantile(&x, 0.95) - 3.85).abs() < 1e-12);
/// ```
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        n => {
            let at = (n - 1) as f64 * q;
            let lo = at.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            sorted[lo] + (at - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

/// One field's statistics over one group's values.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldStatistics {
    /// The finite values counted.
    pub count: usize,
    /// Their mean.
    pub mean: f64,
    /// Their sample standard deviation (NaN below two values).
    pub std: f64,
    /// The block's quantiles, in its order.
    pub quantiles: Vec<f64>,
    /// The smallest value.
    pub min: f64,
    /// The largest value.
    pub max: f64,
}

impl FieldStatistics {
    /// The statistics of `values` (non-finite ones left out) at `quantiles`.
    pub fn of(values: &[f64], quantiles: &[f64]) -> FieldStatistics {
        let mut x: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        x.sort_by(f64::total_cmp);
        let n = x.len();
        let mean = if n == 0 { f64::NAN } else { x.iter().sum::<f64>() / n as f64 };
        let std =
            if n < 2 { f64::NAN } else { (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt() };
        FieldStatistics {
            count: n,
            mean,
            std,
            quantiles: quantiles.iter().map(|&q| quantile(&x, q)).collect(),
            min: x.first().copied().unwrap_or(f64::NAN),
            max: x.last().copied().unwrap_or(f64::NAN),
        }
    }
}

/// The groups of `table`'s rows: the rows of each combination of `by`'s values, in order of
/// first appearance (the grid's order).
fn groups(table: &Table, by: &[String]) -> Vec<Vec<usize>> {
    let key = |r: usize| -> Vec<String> {
        by.iter()
            .map(|n| match table.column(n) {
                Some(Column::F64(v)) => format!("{:e}", v[r]),
                Some(Column::Str(v)) => v[r].clone(),
                None => String::new(),
            })
            .collect()
    };
    let mut keys: Vec<Vec<String>> = Vec::new();
    let mut out: Vec<Vec<usize>> = Vec::new();
    for r in 0..table.rows() {
        let k = key(r);
        match keys.iter().position(|x| *x == k) {
            Some(i) => out[i].push(r),
            None => {
                keys.push(k);
                out.push(vec![r]);
            }
        }
    }
    out
}

/// The swept parameters a statistics row is keyed by: every swept name but `over`.
fn others(study: &Study, block: &StatisticsBlock) -> Vec<String> {
    study.swept_names().into_iter().filter(|n| *n != block.over).collect()
}

/// The statistics table of a finished sweep's `peaks` table: one row per combination of the swept
/// parameters other than `block.over`, holding those parameters, [`COUNT_COLUMN`] (the points
/// with status `ok`), and per field `<field>_mean`, `_std`, one `_p<percent>` per quantile
/// ([`quantile_column`]), `_min` and `_max`.
pub fn statistics_table(peaks: &Table, study: &Study, block: &StatisticsBlock) -> Table {
    let by = others(study, block);
    let status = peaks.strs(STATUS_COLUMN).unwrap_or(&[]);
    let ok = |r: &usize| status.get(*r).is_some_and(|s| Status::parse(s).is_ok());
    let all = groups(peaks, &by);
    let firsts: Vec<usize> = all.iter().map(|g| g[0]).collect();
    let groups: Vec<Vec<usize>> = all.into_iter().map(|g| g.into_iter().filter(ok).collect()).collect();
    let mut out = peaks.take(&firsts).select(&by);
    out.push_f64(COUNT_COLUMN, groups.iter().map(|g| g.len() as f64).collect());
    for field in &block.fields {
        let column = peaks.f64s(field).unwrap_or(&[]);
        let stats: Vec<FieldStatistics> = groups
            .iter()
            .map(|g| {
                let values: Vec<f64> = g.iter().filter_map(|&r| column.get(r).copied()).collect();
                FieldStatistics::of(&values, &block.quantiles)
            })
            .collect();
        out.push_f64(&format!("{field}_mean"), stats.iter().map(|s| s.mean).collect());
        out.push_f64(&format!("{field}_std"), stats.iter().map(|s| s.std).collect());
        for (k, &q) in block.quantiles.iter().enumerate() {
            out.push_f64(&quantile_column(field, q), stats.iter().map(|s| s.quantiles[k]).collect());
        }
        out.push_f64(&format!("{field}_min"), stats.iter().map(|s| s.min).collect());
        out.push_f64(&format!("{field}_max"), stats.iter().map(|s| s.max).collect());
    }
    out
}

/// Draws the first field of `stats` (a [`statistics_table`]) against the chart's x axis (speed
/// when swept): per combination of the remaining parameters, the median (the 0.5 quantile if asked,
/// else the mean) as a line, a band between the lowest and the highest quantile asked (or the
/// minimum and maximum when fewer than two are), and a lighter one from the minimum to the
/// maximum. Returns false, writing nothing, when there is no numeric axis to draw against or no
/// value to draw.
pub fn draw_statistics(stats: &Table, study: &Study, block: &StatisticsBlock, path: &Path) -> Result<bool, PlotError> {
    let by = others(study, block);
    let Some(x_name) = x_axis(stats, &by) else { return Ok(false) };
    let field = &block.fields[0];
    let shown = unit(field);
    let col = |name: &str| stats.f64s(name).map(|v| v.iter().map(|y| y * shown.scale).collect::<Vec<f64>>());
    let median = block.quantiles.iter().position(|&q| q == 0.5);
    let centre = match median {
        Some(k) => col(&quantile_column(field, block.quantiles[k])),
        None => col(&format!("{field}_mean")),
    };
    let (low_name, high_name) = match block.quantiles.as_slice() {
        [lo, .., hi] => (quantile_column(field, *lo), quantile_column(field, *hi)),
        _ => (format!("{field}_min"), format!("{field}_max")),
    };
    let (Some(xs), Some(centre), Some(low), Some(high), Some(min), Some(max)) = (
        stats.f64s(&x_name),
        centre,
        col(&low_name),
        col(&high_name),
        col(&format!("{field}_min")),
        col(&format!("{field}_max")),
    ) else {
        return Ok(false);
    };
    let rest: Vec<&String> = by.iter().filter(|n| **n != x_name).collect();
    let mut bands: Vec<Band> = Vec::new();
    for r in 0..stats.rows() {
        let label = if rest.is_empty() {
            field.clone()
        } else {
            rest.iter()
                .map(|n| match stats.column(n) {
                    Some(Column::F64(v)) => format!("{n}={}", crate::units::format_number(v[r])),
                    Some(Column::Str(v)) => format!("{n}={}", v[r]),
                    None => n.to_string(),
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        let i = match bands.iter().position(|b| b.label == label) {
            Some(i) => i,
            None => {
                bands.push(Band { label, ..Band::default() });
                bands.len() - 1
            }
        };
        let b = &mut bands[i];
        b.x.push(xs[r]);
        b.centre.push(centre[r]);
        b.low.push(low[r]);
        b.high.push(high[r]);
        b.min.push(min[r]);
        b.max.push(max[r]);
    }
    if bands.iter().all(|b| b.centre.iter().all(|y| !y.is_finite())) {
        return Ok(false);
    }
    let pct = |name: &str| name.rsplit_once("_p").map(|(_, p)| p.replace('_', ".")).unwrap_or_default();
    let band_text = match block.quantiles.as_slice() {
        [_, .., _] => format!("dark band: {}th to {}th percentile", pct(&low_name), pct(&high_name)),
        _ => "dark band: min to max".to_string(),
    };
    let counts = stats.f64s(COUNT_COLUMN).unwrap_or(&[]);
    let most = counts.iter().copied().fold(0.0, f64::max);
    let notes = vec![
        format!("line: {}", if median.is_some() { "median" } else { "mean" }),
        band_text,
        "light band: min to max".to_string(),
        format!("over {} ({} realisations)", block.over, most),
    ];
    let title = format!("{}: {} over {}", study.name, shown.words, block.over);
    plot::bands_svg(path, &title, (&unit(&x_name).label(), &shown.label()), &bands, &notes)?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_statistics_are_the_textbook_ones() {
        let s = FieldStatistics::of(&[4.0, f64::NAN, 1.0, 3.0, 2.0], &[0.0, 0.5, 0.95, 1.0]);
        assert_eq!(s.count, 4);
        assert_eq!(s.mean, 2.5);
        // Sample variance of 1..4: 5/3.
        assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        for (got, want) in s.quantiles.iter().zip([1.0, 2.5, 3.85, 4.0]) {
            assert!((got - want).abs() < 1e-12, "{:?}", s.quantiles);
        }
        assert_eq!((s.min, s.max), (1.0, 4.0));
        let one = FieldStatistics::of(&[7.0], &[0.5]);
        assert!(one.std.is_nan() && one.quantiles[0] == 7.0);
        assert!(FieldStatistics::of(&[], &[0.5]).mean.is_nan());
    }

    #[test]
    fn quantile_columns_name_the_percent() {
        assert_eq!(quantile_column("peak_force_n", 0.5), "peak_force_n_p50");
        assert_eq!(quantile_column("peak_force_n", 0.975), "peak_force_n_p97_5");
        assert_eq!(quantile_column("x", 0.0), "x_p0");
    }

    #[test]
    fn groups_are_every_combination_of_the_other_axes_in_grid_order() {
        let study = Study::from_json_str(
            r#"{"name": "s", "grid": {"speed_m_s": [10, 20], "flat_depth_m": [0.0005, 0.001]},
                "statistics": {"over": "flat_depth_m", "quantiles": [0.5]}}"#,
        )
        .unwrap();
        let mut t = Table::new();
        t.push_f64("speed_m_s", vec![10.0, 10.0, 20.0, 20.0]);
        t.push_f64("flat_depth_m", vec![0.0005, 0.001, 0.0005, 0.001]);
        t.push_f64("peak_force_n", vec![1.0, 3.0, 5.0, f64::NAN]);
        t.push_str(STATUS_COLUMN, vec!["ok".into(), "ok".into(), "ok".into(), "ok".into()]);
        let s = statistics_table(&t, &study, study.statistics.as_ref().unwrap());
        assert_eq!(s.f64s("speed_m_s").unwrap(), &[10.0, 20.0]);
        assert_eq!(s.f64s(COUNT_COLUMN).unwrap(), &[2.0, 2.0]);
        assert_eq!(s.f64s("peak_force_n_p50").unwrap(), &[2.0, 5.0]);
        assert_eq!(s.f64s("peak_force_n_max").unwrap(), &[3.0, 5.0]);
        assert!(s.column("flat_depth_m").is_none());
    }
}
