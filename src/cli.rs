//! Commands and flags, and how errors become messages and exit codes.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use serde_json::{json, Value};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use wheelflat_core::{Case, TrackGreen};
use wheelflat_sweep::study::Study;
use wheelflat_sweep::sweep::{run_sweep, SweepError, SweepOptions};
use wheelflat_sweep::table::{read_parquet, write_parquet, Table};
use wheelflat_sweep::{atomic, plot, report};

#[derive(Parser)]
#[command(
    name = "wheelflat",
    version,
    about = "Impact force of a railway wheel flat on the rail (Green's-function model)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one case: history.parquet, summary.json and history.svg in the output folder.
    Simulate {
        /// The case file: one JSON object of MODEL.md's parameters.
        case: PathBuf,
        /// Output folder [default: results/<case file name>/].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the summary as one JSON object on stdout, and nothing else there.
        #[arg(long)]
        json: bool,
    },
    /// Write the track's point Green's function g_w(0,0,t) (Fig. 3) as green.parquet and print its peak.
    /// On a discrete track: for a force at --bay-position-m, and receptance.parquet above a
    /// sleeper and at midspan.
    Green {
        /// The case file (its track and Green's-function settings are used).
        case: PathBuf,
        /// Output folder [default: results/<case file name>/].
        #[arg(long)]
        out: Option<PathBuf>,
        /// On a discrete track, where in the bay the force acts: metres past the sleeper behind it,
        /// in [0, sleeper_spacing_m) [default: 0, above a sleeper].
        #[arg(long)]
        bay_position_m: Option<f64>,
    },
    /// Run a study: peaks.parquet and peaks.svg in the output folder.
    Sweep {
        /// The study file.
        study: PathBuf,
        /// Output folder [default: results/<study name>/].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads [default: all cores].
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Continue an interrupted sweep from its checkpoints.
        #[arg(long)]
        resume: bool,
        /// Compute only shard K of N (K from 0 to N−1), into shard-K-of-N.parquet.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
    },
    /// Redraw the chart of a sweep from its Parquet file.
    Plot {
        /// A peaks.parquet written by `wheelflat sweep` or `wheelflat merge`.
        peaks: PathBuf,
        /// The SVG to write [default: next to the Parquet file, with .svg].
        #[arg(long)]
        out: Option<PathBuf>,
        /// The summary field to draw against speed, for example peak_ballast_force_n_m.
        #[arg(long, default_value = "peak_force_n")]
        field: String,
    },
    /// Merge the shard files of a study's output folder into peaks.parquet.
    Merge {
        /// The study's output folder, holding shard-K-of-N.parquet files.
        dir: PathBuf,
    },
    /// Write a Slurm batch script that runs a study as a job array, then merges it.
    Slurm {
        /// The study file.
        study: PathBuf,
        /// Number of shards (array tasks).
        #[arg(long)]
        shards: usize,
        /// Slurm partition.
        #[arg(long)]
        partition: Option<String>,
        /// Time limit per task, in Slurm's format (e.g. 01:00:00).
        #[arg(long)]
        time: Option<String>,
        /// CPUs per task.
        #[arg(long, default_value_t = 1)]
        cpus_per_task: usize,
        /// Output folder [default: results/<study name>/].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Submit with sbatch and print the job ids.
        #[arg(long)]
        submit: bool,
    },
}

/// An error caused by the input: exit code 2.
#[derive(Debug)]
pub struct InputError(pub String);

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for InputError {}

/// Runs the command line; returns the exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("wheelflat: error: {e:#}");
            if e.downcast_ref::<InputError>().is_some() {
                2
            } else {
                1
            }
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate { case, out, json } => simulate(&case, out, json),
        Command::Green { case, out, bay_position_m } => green(&case, out, bay_position_m),
        Command::Sweep { study, out, threads, quiet, resume, shard } => {
            sweep(&study, out, threads, quiet, resume, shard)
        }
        Command::Plot { peaks, out, field } => plot_cmd(&peaks, out, &field),
        Command::Merge { dir } => crate::slurm::merge(&dir),
        Command::Slurm { study, shards, partition, time, cpus_per_task, out, submit } => {
            crate::slurm::slurm(&study, shards, partition, time, cpus_per_task, out, submit)
        }
    }
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| InputError(format!("{}: cannot read: {e}", path.display())).into())
}

/// Reads and checks a case file; every problem names the file.
pub fn load_case(path: &Path) -> Result<Case> {
    let text = read_text(path)?;
    let case = Case::from_json_str(&text).map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    case.resolve().map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    Ok(case)
}

/// Reads and checks a study file; every problem names the file.
pub fn load_study(path: &Path) -> Result<Study> {
    let text = read_text(path)?;
    Study::from_json_str(&text).map_err(|e| InputError(format!("{}: {e}", path.display())).into())
}

fn default_dir(out: Option<PathBuf>, name: &str) -> PathBuf {
    out.unwrap_or_else(|| Path::new("results").join(name))
}

fn stem(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "case".into())
}

fn writable(dir: &Path) -> Result<()> {
    atomic::check_writable(dir)
        .map_err(|e| InputError(format!("output folder {} is not writable: {e}", dir.display())).into())
}

fn simulate(path: &Path, out: Option<PathBuf>, print_json: bool) -> Result<()> {
    let case = load_case(path)?;
    let dir = default_dir(out, &stem(path));
    writable(&dir)?;
    let (problem, method) = case.resolve()?;
    // A horizon too short for this track's decay is known only once its Green's function is
    // computed; it is still bad input (exit 2), refused before the time-stepping.
    let solution = wheelflat_core::solve(&problem, &method).map_err(|e| {
        if e.is_input_error() {
            anyhow::Error::new(InputError(format!("{}: {e}", path.display())))
        } else {
            anyhow::Error::new(e).context(format!("{}: the run failed", path.display()))
        }
    })?;
    let mut table = Table::new();
    for (name, values) in solution.history.columns() {
        table.push_f64(name, values.to_vec());
    }
    let summary = summary_json(&case, &solution.summary);
    let meta = vec![
        ("wheelflat.case".to_string(), Value::Object(case.to_json()).to_string()),
        ("wheelflat.summary".to_string(), summary.to_string()),
        ("wheelflat.engine_version".to_string(), wheelflat_core::VERSION.to_string()),
    ];
    write_parquet(&dir.join("history.parquet"), &table, &meta, 1 << 16)?;
    let text = serde_json::to_string_pretty(&summary)? + "\n";
    atomic::write_atomic(&dir.join("summary.json"), text.as_bytes()).with_context(|| format!("{}", dir.display()))?;
    let title = format!(
        "{}: V = {} m/s, 2l = {} mm, e = {} mm",
        stem(path),
        case.speed_m_s,
        case.flat_length_m * 1e3,
        case.flat_depth() * 1e3
    );
    let col = |name: &str| table.f64s(name).expect("written above");
    plot::history_with_loads_svg(
        &dir.join("history.svg"),
        &title,
        col("t_s"),
        col("contact_force_n"),
        col("wheel_displacement_m"),
        col("rail_displacement_m"),
        col("body_displacement_m"),
        col("flat_drop_m"),
        Some(plot::TrackLoadsPlot {
            bending_moment_nm: col("rail_bending_moment_nm"),
            pad_force_n_m: col("pad_force_n_m"),
            ballast_force_n_m: col("ballast_force_n_m"),
        }),
    )?;
    if print_json {
        println!("{summary}");
    } else {
        let s = &solution.summary;
        println!(
            "peak {:.2} kN at {:.4} s, first impact {:.2} kN, min {:.2} kN, loss of contact {:.3} ms, {} passages",
            s.peak_force_n / 1e3,
            s.time_of_peak_s,
            s.first_impact_peak_n / 1e3,
            s.min_force_n / 1e3,
            s.loss_of_contact_s * 1e3,
            s.flat_passages
        );
        println!("wrote {}/history.parquet, summary.json, history.svg", dir.display());
    }
    Ok(())
}

/// The summary fields of MODEL.md, then the full case with its defaults filled in.
fn summary_json(case: &Case, s: &wheelflat_core::Summary) -> Value {
    let mut m = serde_json::to_value(s).expect("summary serialises");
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
    obj.insert("peak_refinement".into(), json!("parabola through the three samples around the extreme"));
    m
}

fn green(path: &Path, out: Option<PathBuf>, bay_position_m: Option<f64>) -> Result<()> {
    let case = load_case(path)?;
    let dir = default_dir(out, &stem(path));
    writable(&dir)?;
    let (problem, method) = case.resolve()?;
    if let wheelflat_core::Support::Discrete(sleepers) = problem.track.support {
        return green_discrete(&case, &problem, &method, sleepers, &dir, bay_position_m);
    }
    if let Some(x) = bay_position_m {
        return Err(InputError(format!("--bay-position-m {x}: only for a case with support = \"discrete\"")).into());
    }
    let plan = TrackGreen::new(&problem.track, method.green_max_frequency_hz, method.green_frequency_step_hz);
    // The discrete transform has period 1/df; its last tenth shows the image of t < 0, so stop before.
    let dt = method.time_step_s;
    let n = (0.9 / method.green_frequency_step_hz / dt).floor() as usize;
    let t: Vec<f64> = (0..=n).map(|k| k as f64 * dt).collect();
    let g: Vec<f64> = t.iter().map(|&t| plan.green(0.0, t)).collect();
    let moving: Vec<f64> = t.iter().map(|&t| plan.green(problem.speed_m_s * t, t)).collect();
    let (k, peak) =
        g.iter().enumerate().fold((0, 0.0_f64), |(bk, b), (k, &v)| if v.abs() > b { (k, v.abs()) } else { (bk, b) });
    let mut table = Table::new();
    table.push_f64("t_s", t.clone());
    table.push_f64("green_m_n_s", g);
    table.push_f64("moving_green_m_n_s", moving);
    let meta = vec![("wheelflat.case".to_string(), Value::Object(case.to_json()).to_string())];
    write_parquet(&dir.join("green.parquet"), &table, &meta, 1 << 16)?;
    println!("peak of g_w(0,0,t): {:.4} µm/(N·s) at t = {:.3} ms", peak * 1e6, t[k] * 1e3);
    println!("wrote {}/green.parquet", dir.display());
    Ok(())
}

/// `green` on discrete sleepers: green.parquet with the point Green's function g(ξ, ξ, t) and the
/// moving-contact one h(t; ξ) at the case's speed for a force at ξ (the bay position past the
/// sleeper behind it), both by the edge-corrected transform over the horizon; receptance.parquet
/// with the point receptance above a sleeper and at midspan on the case's frequency grid.
fn green_discrete(
    case: &Case,
    problem: &wheelflat_core::Problem,
    method: &wheelflat_core::Method,
    sleepers: wheelflat_core::Sleepers,
    dir: &Path,
    bay_position_m: Option<f64>,
) -> Result<()> {
    use wheelflat_core::track::discrete::{DiscreteTrack, FrequencyGrid, FrequencyRule};
    let d = sleepers.sleeper_spacing_m;
    let xi = bay_position_m.unwrap_or(0.0);
    if !(xi.is_finite() && (0.0..d).contains(&xi)) {
        return Err(InputError(format!("--bay-position-m {xi}: must be in [0, sleeper_spacing_m) = [0, {d}) m")).into());
    }
    let track = DiscreteTrack::new(problem.track, d, 0.0)?;
    let (f_max, df) = (method.green_max_frequency_hz, method.green_frequency_step_hz);
    let grid = FrequencyGrid { max_frequency_hz: f_max, frequency_step_hz: df, rule: FrequencyRule::EdgeCorrected };
    let (dt, horizon) = (method.time_step_s, method.green_horizon_s);
    let point = track.moving_green(0.0, dt, horizon, &grid, &[xi])?.samples.remove(0);
    let moving = track.moving_green(problem.speed_m_s, dt, horizon, &grid, &[xi])?.samples.remove(0);
    let t: Vec<f64> = (0..point.len()).map(|k| k as f64 * dt).collect();
    let (k, peak) = point
        .iter()
        .enumerate()
        .fold((0, 0.0_f64), |(bk, b), (k, &v)| if v.abs() > b { (k, v.abs()) } else { (bk, b) });
    let mut table = Table::new();
    table.push_f64("t_s", t.clone());
    table.push_f64("green_m_n_s", point);
    table.push_f64("moving_green_m_n_s", moving);
    let mut meta = vec![("wheelflat.case".to_string(), Value::Object(case.to_json()).to_string())];
    meta.push(("wheelflat.bay_position_m".to_string(), xi.to_string()));
    write_parquet(&dir.join("green.parquet"), &table, &meta, 1 << 16)?;
    // The point receptance above a sleeper and at midspan.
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
    write_parquet(&dir.join("receptance.parquet"), &receptance, &meta[..1], 1 << 16)?;
    println!(
        "peak of g(ξ,ξ,t) at ξ = {xi} m past a sleeper: {:.4} µm/(N·s) at t = {:.3} ms; midspan receptance peaks at {:.0} Hz",
        peak * 1e6,
        t[k] * 1e3,
        midspan_peak.0
    );
    println!("wrote {}/green.parquet, receptance.parquet", dir.display());
    Ok(())
}

/// Parses `K/N`.
pub fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let bad = || InputError(format!("--shard {s}: expected K/N with N ≥ 1 and 0 ≤ K < N, for example 0/4"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if n == 0 || k >= n {
        return Err(bad().into());
    }
    Ok((k, n))
}

fn sweep(
    path: &Path,
    out: Option<PathBuf>,
    threads: Option<usize>,
    quiet: bool,
    resume: bool,
    shard: Option<String>,
) -> Result<()> {
    let study = load_study(path)?;
    let shard = shard.as_deref().map(parse_shard).transpose()?;
    if threads == Some(0) {
        return Err(InputError("--threads 0: expected at least 1 thread".into()).into());
    }
    let dir = default_dir(out, &study.name);
    let opts =
        SweepOptions { out_dir: dir.clone(), progress: !quiet && std::io::stderr().is_terminal(), resume, shard };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
    let report = pool.install(|| run_sweep(&study, &opts)).map_err(|e| match e {
        SweepError::Input(m) => anyhow::Error::new(InputError(format!("{}: {m}", path.display()))),
        other => anyhow::Error::new(other).context(format!("{}: the sweep failed", path.display())),
    })?;
    if shard.is_none() {
        finish_outputs(&study, &dir)?;
    }
    println!(
        "{}: {} points, {} failed, {} computed, {} track Green's functions, {:.2} s wall; wrote {}{}",
        study.name,
        report.points,
        report.failures,
        report.computed,
        report.track_builds,
        report.wall_s,
        report.output.display(),
        if shard.is_none() { format!(" and {}", dir.join("peaks.svg").display()) } else { String::new() }
    );
    Ok(())
}

/// After peaks.parquet: the chart, the partitioned dataset, and the design answer if asked.
pub fn finish_outputs(study: &Study, dir: &Path) -> Result<()> {
    let peaks = dir.join("peaks.parquet");
    let (table, _) = read_parquet(&peaks)?;
    wheelflat_sweep::dataset::write_dataset(&table, &dir.join("dataset"), &wheelflat_sweep::sweep::metadata(study))?;
    draw_peaks(&table, &study.swept_names(), &study.name, &dir.join("peaks.svg"), "peak_force_n")?;
    if !study.choose.is_empty() {
        let (lines, doc) = report::choices(&table, &study.choose);
        for line in lines {
            println!("{line}");
        }
        let text = serde_json::to_string_pretty(&doc)? + "\n";
        atomic::write_atomic(&dir.join("choice.json"), text.as_bytes())?;
    }
    Ok(())
}

/// Draws the chart; a sweep with nothing to draw (no numeric axis, or no successful point) says so
/// on stderr and leaves the chart out, since its table is complete all the same.
fn draw_peaks(table: &Table, swept: &[String], title: &str, path: &Path, field: &str) -> Result<bool> {
    let series = report::series(table, swept, field);
    if series.iter().all(|s| s.x.is_empty()) {
        eprintln!("wheelflat: note: no chart: the sweep has no numeric swept parameter or no successful point");
        return Ok(false);
    }
    let what = if field == "peak_force_n" { "maximum contact force".to_string() } else { field.to_string() };
    plot::peaks_svg(path, &format!("{title}: {what}"), &series)?;
    Ok(true)
}

fn plot_cmd(peaks: &Path, out: Option<PathBuf>, field: &str) -> Result<()> {
    let (table, meta) = read_parquet(peaks).map_err(|e| InputError(e.to_string()))?;
    let fields: Vec<&str> =
        wheelflat_core::Summary::NAMES.iter().copied().filter(|n| table.f64s(n).is_some()).collect();
    if !fields.contains(&field) {
        return Err(InputError(format!(
            "--field {field}: not a summary field of {}: expected one of {}",
            peaks.display(),
            fields.join(", ")
        ))
        .into());
    }
    let swept: Vec<String> =
        meta.iter().find(|(k, _)| k == "wheelflat.swept").and_then(|(_, v)| serde_json::from_str(v).ok()).ok_or_else(
            || {
                InputError(format!(
                    "{}: no wheelflat.swept metadata: not a file written by wheelflat sweep",
                    peaks.display()
                ))
            },
        )?;
    let title = meta
        .iter()
        .find(|(k, _)| k == "wheelflat.study")
        .and_then(|(_, v)| serde_json::from_str::<Value>(v).ok())
        .and_then(|v| v.get("name").and_then(Value::as_str).map(String::from))
        .unwrap_or_else(|| stem(peaks));
    let path = out.unwrap_or_else(|| peaks.with_extension("svg"));
    if draw_peaks(&table, &swept, &title, &path, field)? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
