//! The files a command leaves, beside the computation: a finished sweep's chart, dataset and
//! design answer; one run's history, summary and chart; the track's Green's function.
//!
//! These are what the `wheelflat` binary writes, as library functions, so that a program that
//! embeds the engine writes the same files.

use crate::error::{io_err, SweepError};
use crate::plot::{self, PlotError};
pub use crate::study::PEAK_REFINEMENT;
use crate::study::{metadata, Study};
use crate::table::{read_parquet, write_parquet_with, FloatEncoding, Kind, ParquetWriter, Table, TableError};
use crate::{atomic, report};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use wheelflat_core::case::MAX_GREEN_WORK;
use wheelflat_core::error::Shown;
use wheelflat_core::{Case, History, Method, Problem, Solution, Summary, TrackGreen};

/// Rows per row group of a history or a Green's function file.
const SERIES_ROW_GROUP: usize = 1 << 16;

/// What [`finish_outputs`] wrote besides the dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct Finished {
    /// `peaks.svg`, or `None` when there is nothing to draw (no numeric swept parameter, or no
    /// successful point): the table is complete all the same.
    pub chart: Option<PathBuf>,
    /// `choice.json`, when the study has `choose`.
    pub choice: Option<PathBuf>,
    /// The design answer, one line per speed band, for a person to read.
    pub choice_lines: Vec<String>,
    /// Why `map.svg` was not drawn, when the study has two numeric axes but the map does not apply
    /// (too many panels, say).
    pub map_note: Option<String>,
    /// `statistics.parquet`, when the study has a `statistics` block.
    pub statistics: Option<PathBuf>,
    /// `statistics.svg`, when it has one and there is something to draw (a numeric axis besides
    /// the realisations', a finite value).
    pub statistics_chart: Option<PathBuf>,
    /// `weld.svg`: P1 and P2 against speed, when some point ran over a dipped weld (a finite
    /// `p1_force_n`).
    pub weld_chart: Option<PathBuf>,
}

/// The chart of a dipped weld's P1 and P2 forces ([`draw_weld`]).
pub const WELD_CHART: &str = "weld.svg";

/// After `peaks.parquet`: the partitioned dataset, the chart, and the design answer if asked.
pub fn finish_outputs(study: &Study, dir: &Path) -> Result<Finished, SweepError> {
    let peaks = dir.join("peaks.parquet");
    let (table, _) = read_parquet(&peaks)?;
    crate::dataset::write_dataset(&table, &dir.join("dataset"), &metadata(study))?;
    let chart_path = dir.join("peaks.svg");
    let chart =
        draw_peaks(&table, &study.swept_names(), &study.name, &chart_path, "peak_force_n")?.then_some(chart_path);
    let map_path = dir.join(crate::map::MAP_FILE);
    let map_note = crate::map::sweep_map(&table, study, &map_path).map_err(|e| match e {
        crate::map::MapError::Input(m) => SweepError::Input(m),
        e => SweepError::Run(e.to_string()),
    })?;
    let weld_path = dir.join(WELD_CHART);
    let weld_chart = draw_weld(&table, &study.swept_names(), &study.name, &weld_path)?.then_some(weld_path);
    let mut finished = Finished {
        chart,
        choice: None,
        choice_lines: Vec::new(),
        map_note,
        statistics: None,
        statistics_chart: None,
        weld_chart,
    };
    if let Some(block) = &study.statistics {
        let stats = crate::statistics::statistics_table(&table, study, block);
        let path = dir.join(crate::statistics::STATISTICS_FILE);
        write_parquet_with(&path, &stats, &metadata(study), 1 << 16, FloatEncoding::Dictionary)?;
        finished.statistics = Some(path);
        let chart = dir.join(crate::statistics::STATISTICS_CHART);
        if crate::statistics::draw_statistics(&stats, study, block, &chart)? {
            finished.statistics_chart = Some(chart);
        }
    }
    if !study.choose.is_empty() {
        let (lines, doc) = report::choices(&table, &study.choose);
        finished.choice_lines = lines;
        let text = serde_json::to_string_pretty(&doc).expect("JSON values serialise") + "\n";
        let path = dir.join("choice.json");
        atomic::write_atomic(&path, text.as_bytes()).map_err(io_err(&path))?;
        finished.choice = Some(path);
    }
    Ok(finished)
}

/// Draws the peaks chart of a sweep's table at `path`; returns false, writing nothing, when there
/// is nothing to draw (no numeric swept parameter, or no successful point).
pub fn draw_peaks(table: &Table, swept: &[String], title: &str, path: &Path, field: &str) -> Result<bool, PlotError> {
    let series = report::series(table, swept, field);
    if series.iter().all(|s| s.x.is_empty()) {
        return Ok(false);
    }
    let what = if field == "peak_force_n" { "maximum contact force".to_string() } else { field.to_string() };
    plot::peaks_svg(path, &format!("{title}: {what}"), &series)?;
    Ok(true)
}

/// Draws P1 and P2 (kN) of a sweep over a dipped weld against its first numeric axis (speed), one
/// line each per combination of the other axes; returns false, writing nothing, when no point has
/// a finite `p1_force_n` (no dip, or no numeric axis).
pub fn draw_weld(table: &Table, swept: &[String], title: &str, path: &Path) -> Result<bool, PlotError> {
    let mut series = Vec::new();
    for (field, name) in [("p1_force_n", "P1"), ("p2_force_n", "P2")] {
        for mut s in report::series(table, swept, field) {
            s.label = if s.label == field { name.to_string() } else { format!("{name}: {}", s.label) };
            s.y.iter_mut().for_each(|y| *y /= 1e3);
            series.push(s);
        }
    }
    if !series.iter().any(|s| s.y.iter().any(|y| y.is_finite())) {
        return Ok(false);
    }
    let x = report::x_axis(table, swept).unwrap_or_default();
    let x_desc = crate::units::unit(&x).label();
    let notes = vec![
        "P1: largest maximum over the dip and 1 ms after it".to_string(),
        "P2: largest maximum in the 14 ms after that".to_string(),
        "(docs/irregularities.md)".to_string(),
    ];
    plot::lines_svg(
        path,
        &format!("{title}: P1 and P2 forces at the weld"),
        (&x_desc, "contact force (kN)"),
        &series,
        &notes,
    )?;
    Ok(true)
}

/// The history as a table: its columns, with their public names, in order.
pub fn history_table(history: &History) -> Table {
    let mut table = Table::new();
    for (name, values) in history.columns() {
        table.push_f64(name, values.to_vec());
    }
    table
}

/// The summary fields of docs/model.md, then the full case with its defaults filled in, the engine's
/// version and how peaks are refined: `summary.json`.
pub fn summary_json(case: &Case, summary: &Summary) -> Value {
    let mut m = serde_json::to_value(summary).expect("summary serialises");
    let obj = m.as_object_mut().expect("object");
    obj.insert("case".into(), Value::Object(case.to_json()));
    if case.support == wheelflat_core::SupportModel::Discrete {
        // Each sleeper: one mass ms·d on a pad (kr·d, cr·d) and on ballast (kb·d, cb·d).
        let d = case.sleeper_spacing_m;
        obj.insert(
            "per_sleeper".into(),
            json!({
                "sleeper_spacing_m": d,
                "sleeper_mass_kg": case.sleeper_mass_kg_m * d,
                "pad_stiffness_n_m": case.pad_stiffness_n_m2 * d,
                "pad_damping_n_s_m": case.pad_damping_n_s_m2 * d,
                "ballast_stiffness_n_m": case.ballast_stiffness_n_m2 * d,
                "ballast_damping_n_s_m": case.ballast_damping_n_s_m2 * d,
            }),
        );
    }
    obj.insert("engine_version".into(), json!(wheelflat_core::VERSION));
    obj.insert("peak_refinement".into(), json!(PEAK_REFINEMENT));
    m
}

/// Writes one run's files in `dir`: `history.parquet`, `summary.json` and `history.svg` (titled
/// `title`), each atomically; if the history cannot be written, neither is the rest.
///
/// The three are written side by side, each on its own thread, to their temporary names, then put
/// in place together with one fsync of the folder. Each fsync waits on the disk: side by side, the
/// waits overlap instead of adding up.
pub fn write_simulation(dir: &Path, title: &str, case: &Case, solution: &Solution) -> Result<(), SweepError> {
    let summary = summary_json(case, &solution.summary);
    let meta = vec![
        ("wheelflat.case".to_string(), Value::Object(case.to_json()).to_string()),
        ("wheelflat.summary".to_string(), summary.to_string()),
        ("wheelflat.engine_version".to_string(), wheelflat_core::VERSION.to_string()),
    ];
    let history_path = dir.join("history.parquet");
    // Straight from the history's columns, as `history_table` would hold them.
    let write_history = || -> Result<(PathBuf, PathBuf), TableError> {
        let columns = solution.history.columns();
        let schema: Vec<(String, Kind)> = columns.iter().map(|(name, _)| (name.to_string(), Kind::F64)).collect();
        let values: Vec<&[f64]> = columns.iter().map(|(_, v)| *v).collect();
        let mut writer = ParquetWriter::create_with(&history_path, &schema, &meta, FloatEncoding::ByteStreamSplit)?;
        writer.write_f64_columns(&values, SERIES_ROW_GROUP)?;
        writer.finish_staged()
    };
    let summary_path = dir.join("summary.json");
    let chart_path = dir.join("history.svg");
    let stage = |path: &Path, bytes: &[u8]| {
        atomic::write_temp(path, bytes).map_err(|source| SweepError::Io { path: path.display().to_string(), source })
    };
    let stage_summary = || {
        let text = serde_json::to_string_pretty(&summary).expect("JSON values serialise") + "\n";
        stage(&summary_path, text.as_bytes())
    };
    let stage_chart = || {
        let chart =
            plot::render_history(title, &solution.history).map_err(|message| plot::draw_error(&chart_path, message))?;
        stage(&chart_path, chart.as_bytes())
    };
    // Each thread's result; the small files' temporary paths, to put in place or to remove.
    let (written, summary_tmp, chart_tmp) = std::thread::scope(|scope| {
        let history = scope.spawn(write_history);
        let summary = scope.spawn(stage_summary);
        let chart = stage_chart();
        (history.join(), summary.join(), chart)
    });
    let written = written.expect("the history writer does not panic");
    let summary_tmp = summary_tmp.expect("the summary writer does not panic");
    // All three made durable at their temporary names, then put in place together, the history
    // first, with one fsync of the folder.
    let mut staged: Vec<(PathBuf, PathBuf)> = written.as_ref().ok().cloned().into_iter().collect();
    for (tmp, path) in [(&summary_tmp, &summary_path), (&chart_tmp, &chart_path)] {
        if let Ok(tmp) = tmp {
            staged.push((tmp.clone(), path.clone()));
        }
    }
    let failed = written.map(|_| ()).map_err(SweepError::from).and(summary_tmp.map(|_| ())).and(chart_tmp.map(|_| ()));
    if let Err(e) = failed {
        unstage(&staged);
        return Err(e);
    }
    atomic::commit_all(&staged).map_err(|(path, source)| {
        unstage(&staged);
        SweepError::Io { path: path.display().to_string(), source }
    })
}

/// Removes staged temporary files.
fn unstage(staged: &[(PathBuf, PathBuf)]) {
    for (tmp, _) in staged {
        let _ = std::fs::remove_file(tmp);
    }
}

/// The track's point Green's function g_w(0, 0, t) and the moving-contact one g_w(Vt, 0, t) at the
/// case's speed, sampled at the time step up to 0.9/df (the discrete transform has period 1/df;
/// its last tenth shows the image of t < 0).
#[derive(Debug, Clone, PartialEq)]
pub struct GreenSamples {
    /// t (s).
    pub t_s: Vec<f64>,
    /// g_w(0, 0, t) (m/(N·s)).
    pub green_m_n_s: Vec<f64>,
    /// g_w(Vt, 0, t) (m/(N·s)).
    pub moving_green_m_n_s: Vec<f64>,
}

/// The complex products [`GreenSamples::new`] computes: two functions, each at every sample up
/// to 0.9/df and each sample a sum over the frequencies up to the highest. It grows as 1/df².
pub fn green_samples_work(method: &Method) -> f64 {
    samples_work(method.green_frequency_step_hz(), method.time_step_s(), method.green_max_frequency_hz())
}

fn samples_work(df: f64, dt: f64, f_max: f64) -> f64 {
    let samples = (0.9 / df / dt).floor() + 1.0;
    let frequencies = f_max / df + 1.0;
    2.0 * samples * frequencies
}

/// The smallest frequency step whose samples cost at most [`MAX_GREEN_WORK`] and that divides
/// `f_max` a whole number of times (as a case requires): a round one (1, 1.25, 2, 2.5, 4 or 5
/// times a power of ten) when one of those divides it, else f_max/n for the largest such n.
fn smallest_allowed_step(dt: f64, f_max: f64) -> f64 {
    let fits = |df: f64| samples_work(df, dt, f_max) <= MAX_GREEN_WORK;
    let divides = |df: f64| {
        let n = f_max / df;
        (n - n.round()).abs() <= 1e-9 * n && n.round() >= 1.0
    };
    let round = (-3..=6).flat_map(|k| [1.0, 1.25, 2.0, 2.5, 4.0, 5.0].map(|m| m * 10f64.powi(k)));
    if let Some(df) = round.filter(|&df| fits(df) && divides(df)).reduce(f64::min) {
        return df;
    }
    let mut n = (f_max / (2.0 * 0.9 * f_max / (dt * MAX_GREEN_WORK)).sqrt()).floor().max(1.0);
    while n > 1.0 && !fits(f_max / n) {
        n -= 1.0;
    }
    f_max / n
}

/// Refuses a `wheelflat green` whose cost ([`green_samples_work`]) passes [`MAX_GREEN_WORK`],
/// the bound a sweep's moving Green's function has: the error names `green_frequency_step_hz`,
/// its value, and the smallest step that is allowed (and divides `green_max_frequency_hz`).
pub fn check_green_samples(method: &Method) -> Result<(), wheelflat_core::Error> {
    let work = green_samples_work(method);
    if work <= MAX_GREEN_WORK {
        return Ok(());
    }
    let (df, dt, f_max) = (method.green_frequency_step_hz(), method.time_step_s(), method.green_max_frequency_hz());
    let allowed = smallest_allowed_step(dt, f_max);
    Err(wheelflat_core::Error::invalid(
        "green_frequency_step_hz",
        df,
        format!(
            "`wheelflat green` samples g_w up to 0.9/df = {} s at time_step_s = {}: {work:.2e} products, more than the {MAX_GREEN_WORK:e} allowed: give a frequency step of at least {} Hz (or a longer time step)",
            (0.9 / df).shown(),
            dt.shown(),
            allowed.shown()
        ),
    ))
}

impl GreenSamples {
    /// The samples of `problem`'s track on the `sleepers` (its discrete support) for a force at
    /// `bay_position_m` from the sleeper behind it (in [0, spacing), the caller's check), from
    /// its moving Green's function at rest and at the problem's speed. What `wheelflat green`
    /// writes for a discrete track; errors of the track model are bad input.
    pub fn discrete(
        problem: &Problem,
        method: &Method,
        sleepers: wheelflat_core::Sleepers,
        bay_position_m: f64,
    ) -> Result<GreenSamples, SweepError> {
        use wheelflat_core::track::discrete::{DiscreteTrack, FrequencyGrid, FrequencyRule};
        let xi = bay_position_m;
        let input = |e: wheelflat_core::Error| SweepError::Input(e.to_string());
        let track = DiscreteTrack::new(*problem.track(), sleepers.sleeper_spacing_m, 0.0).map_err(input)?;
        let (f_max, df) = (method.green_max_frequency_hz(), method.green_frequency_step_hz());
        let grid = FrequencyGrid { max_frequency_hz: f_max, frequency_step_hz: df, rule: FrequencyRule::EdgeCorrected };
        let (dt, horizon) = (method.time_step_s(), method.green_horizon_s());
        let point = track.moving_green(0.0, dt, horizon, &grid, &[xi]).map_err(input)?.samples.remove(0);
        let moving =
            track.moving_green(problem.speed_m_s(), dt, horizon, &grid, &[xi]).map_err(input)?.samples.remove(0);
        let t_s: Vec<f64> = (0..point.len()).map(|k| k as f64 * dt).collect();
        Ok(GreenSamples { t_s, green_m_n_s: point, moving_green_m_n_s: moving })
    }

    /// Computes the samples of `problem`'s track on `method`'s frequency grid and time step;
    /// refused (bad input) when that costs more than [`check_green_samples`] allows.
    pub fn new(problem: &Problem, method: &Method) -> Result<GreenSamples, SweepError> {
        check_green_samples(method).map_err(|e| SweepError::Input(e.to_string()))?;
        let plan = TrackGreen::new(problem.track(), method.green_max_frequency_hz(), method.green_frequency_step_hz());
        let dt = method.time_step_s();
        let n = (0.9 / method.green_frequency_step_hz() / dt).floor() as usize;
        let t_s: Vec<f64> = (0..=n).map(|k| k as f64 * dt).collect();
        let green_m_n_s = t_s.iter().map(|&t| plan.green(0.0, t)).collect();
        let moving_green_m_n_s = t_s.iter().map(|&t| plan.green(problem.speed_m_s() * t, t)).collect();
        Ok(GreenSamples { t_s, green_m_n_s, moving_green_m_n_s })
    }

    /// The largest |g_w(0, 0, t)| and its time: Fig. 3's peak.
    pub fn peak(&self) -> GreenPeak {
        let (k, peak) =
            self.green_m_n_s
                .iter()
                .enumerate()
                .fold((0, 0.0_f64), |(bk, b), (k, &v)| if v.abs() > b { (k, v.abs()) } else { (bk, b) });
        GreenPeak { green_m_n_s: peak, time_s: self.t_s[k] }
    }

    /// The samples as `green.parquet`'s table: `t_s`, `green_m_n_s`, `moving_green_m_n_s`.
    pub fn table(&self) -> Table {
        let mut table = Table::new();
        table.push_f64("t_s", self.t_s.clone());
        table.push_f64("green_m_n_s", self.green_m_n_s.clone());
        table.push_f64("moving_green_m_n_s", self.moving_green_m_n_s.clone());
        table
    }
}

/// The peak of the point Green's function g_w(0, 0, t).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GreenPeak {
    /// Its magnitude (m/(N·s)).
    pub green_m_n_s: f64,
    /// When it occurs (s).
    pub time_s: f64,
}

/// Writes `green.parquet` in `dir`, with the case in its metadata.
pub fn write_green(dir: &Path, case: &Case, samples: &GreenSamples) -> Result<(), SweepError> {
    let meta = vec![("wheelflat.case".to_string(), Value::Object(case.to_json()).to_string())];
    let path = dir.join("green.parquet");
    write_parquet_with(&path, &samples.table(), &meta, SERIES_ROW_GROUP, FloatEncoding::ByteStreamSplit)?;
    Ok(())
}

/// What [`write_green_discrete`] computed, for the command to tell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteGreenWritten {
    /// ξ, the force's position past the sleeper behind it (m).
    pub bay_position_m: f64,
    /// The largest |g(ξ, ξ, t)| and its time.
    pub peak: GreenPeak,
    /// The frequency at which the point receptance at midspan peaks (Hz): the pinned-pinned one.
    pub midspan_peak_hz: f64,
}

/// `green` on discrete sleepers: `green.parquet` with the point Green's function g(ξ, ξ, t) and the
/// moving-contact one h(t; ξ) at the case's speed for a force at ξ (`bay_position_m` past the
/// sleeper behind it, 0 when not given), both by the edge-corrected transform over the horizon; and
/// `receptance.parquet` with the point receptance above a sleeper and at midspan on the case's
/// frequency grid.
pub fn write_green_discrete(
    dir: &Path,
    case: &Case,
    problem: &Problem,
    method: &Method,
    sleepers: wheelflat_core::Sleepers,
    bay_position_m: Option<f64>,
) -> Result<DiscreteGreenWritten, SweepError> {
    let d = sleepers.sleeper_spacing_m;
    let xi = bay_position_m.unwrap_or(0.0);
    if !(xi.is_finite() && (0.0..d).contains(&xi)) {
        return Err(SweepError::Input(format!(
            "--bay-position-m {}: must be in [0, sleeper_spacing_m) = [0, {}) m",
            xi.shown(),
            d.shown()
        )));
    }
    let samples = GreenSamples::discrete(problem, method, sleepers, xi)?;
    let peak = samples.peak();
    let mut meta = vec![("wheelflat.case".to_string(), Value::Object(case.to_json()).to_string())];
    meta.push(("wheelflat.bay_position_m".to_string(), xi.to_string()));
    let path = dir.join("green.parquet");
    write_parquet_with(&path, &samples.table(), &meta, SERIES_ROW_GROUP, FloatEncoding::ByteStreamSplit)?;
    // The point receptance above a sleeper and at midspan.
    let track = wheelflat_core::track::discrete::DiscreteTrack::new(*problem.track(), d, 0.0)
        .map_err(|e| SweepError::Input(e.to_string()))?;
    let (f_max, df) = (method.green_max_frequency_hz(), method.green_frequency_step_hz());
    let m_max = (f_max / df + 1e-9).floor() as usize;
    let f: Vec<f64> = (0..=m_max).map(|m| m as f64 * df).collect();
    let mut receptance = Table::new();
    receptance.push_f64("frequency_hz", f.clone());
    let mut midspan_peak = (0.0, 0.0_f64);
    for (name, x) in [("above_sleeper", 0.0), ("midspan", 0.5 * d)] {
        let g: Vec<_> = f.iter().map(|&f| track.receptance(x, x, 2.0 * std::f64::consts::PI * f)).collect();
        if name == "midspan" {
            midspan_peak =
                f.iter().zip(&g).fold((0.0, 0.0), |b, (&f, g)| if g.norm() > b.1 { (f, g.norm()) } else { b });
        }
        receptance.push_f64(&format!("receptance_{name}_re_m_n"), g.iter().map(|g| g.re).collect());
        receptance.push_f64(&format!("receptance_{name}_im_m_n"), g.iter().map(|g| g.im).collect());
        receptance.push_f64(&format!("receptance_{name}_abs_m_n"), g.iter().map(|g| g.norm()).collect());
    }
    let path = dir.join("receptance.parquet");
    write_parquet_with(&path, &receptance, &meta[..1], SERIES_ROW_GROUP, FloatEncoding::ByteStreamSplit)?;
    Ok(DiscreteGreenWritten { bay_position_m: xi, peak, midspan_peak_hz: midspan_peak.0 })
}
