//! Commands and flags, and how errors become messages and exit codes. The work is the library's
//! (`wheelflat_sweep`): each command reads its input, calls it, and says what it did.

use anyhow::Result;
use clap::{Parser, Subcommand};
use serde_json::Value;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use wheelflat_core::Case;
use wheelflat_sweep::outputs::{self, Finished, GreenSamples};
use wheelflat_sweep::slurm::SlurmJob;
use wheelflat_sweep::study::Study;
use wheelflat_sweep::sweep::{run_sweep_and_finish, Shard, SweepError, SweepOptions};
use wheelflat_sweep::table::read_parquet;
use wheelflat_sweep::{atomic, merge};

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
        /// The case file: one JSON object of docs/model.md's parameters.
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
    /// Draw a heat map of a sweep's field over two swept axes, with contour lines.
    Map {
        /// A peaks.parquet written by `wheelflat sweep` or `wheelflat merge`.
        peaks: PathBuf,
        /// The x axis: a numeric swept parameter.
        #[arg(long)]
        x: String,
        /// The y axis: another numeric swept parameter.
        #[arg(long)]
        y: String,
        /// The field shown [default: peak_force_n].
        #[arg(long)]
        field: Option<String>,
        /// Contour levels in the field's SI unit (N for a force), separated by commas: 350000,400000.
        #[arg(long)]
        levels: Option<String>,
        /// The SVG to write [default: map.svg next to the Parquet file].
        #[arg(long)]
        out: Option<PathBuf>,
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
        Command::Map { peaks, x, y, field, levels, out } => map_cmd(&peaks, &x, &y, field, levels, out),
        Command::Merge { dir } => merge_cmd(&dir),
        Command::Slurm { study, shards, partition, time, cpus_per_task, out, submit } => {
            slurm_cmd(&study, SlurmJob { shards, partition, time, cpus_per_task }, out, submit)
        }
    }
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| InputError(format!("{}: cannot read: {e}", path.display())).into())
}

/// Reads and checks a case file; every problem names the file.
pub fn load_case(path: &Path) -> Result<Case> {
    let text = read_text(path)?;
    let mut case = Case::from_json_str(&text).map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    wheelflat_sweep::files::load_case_files(&mut case, wheelflat_sweep::files::base_of(path))
        .map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    case.resolve().map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    Ok(case)
}

/// Reads and checks a study file; every problem names the file.
pub fn load_study(path: &Path) -> Result<Study> {
    let text = read_text(path)?;
    let mut study = Study::from_json_str(&text).map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    // The files its points name, relative to the study file, as `simulate`'s to the case file.
    study
        .load_files(wheelflat_sweep::files::base_of(path))
        .map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    Ok(study)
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
    let title = format!(
        "{}: V = {} m/s, 2l = {} mm, e = {} mm",
        stem(path),
        case.speed_m_s,
        case.flat_length_m * 1e3,
        case.flat_depth() * 1e3
    );
    outputs::write_simulation(&dir, &title, &case, &solution).map_err(sweep_error)?;
    if print_json {
        println!("{}", outputs::summary_json(&case, &solution.summary));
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

fn green(path: &Path, out: Option<PathBuf>, bay_position_m: Option<f64>) -> Result<()> {
    let case = load_case(path)?;
    let dir = default_dir(out, &stem(path));
    writable(&dir)?;
    let (problem, method) = case.resolve()?;
    if let wheelflat_core::Support::Discrete(sleepers) = problem.track().support() {
        let written = outputs::write_green_discrete(&dir, &case, &problem, &method, sleepers, bay_position_m)
            .map_err(sweep_error)?;
        println!(
            "peak of g(ξ,ξ,t) at ξ = {} m past a sleeper: {:.4} µm/(N·s) at t = {:.3} ms; midspan receptance peaks at {:.0} Hz",
            written.bay_position_m,
            written.peak.green_m_n_s * 1e6,
            written.peak.time_s * 1e3,
            written.midspan_peak_hz
        );
        println!("wrote {}/green.parquet, receptance.parquet", dir.display());
        return Ok(());
    }
    if let Some(x) = bay_position_m {
        let x = wheelflat_core::error::Shown::shown(&x);
        return Err(InputError(format!("--bay-position-m {x}: only for a case with support = \"discrete\"")).into());
    }
    let samples = GreenSamples::new(&problem, &method).map_err(|e| match e {
        SweepError::Input(m) => anyhow::Error::new(InputError(format!("{}: {m}", path.display()))),
        other => sweep_error(other),
    })?;
    outputs::write_green(&dir, &case, &samples).map_err(sweep_error)?;
    let peak = samples.peak();
    println!("peak of g_w(0,0,t): {:.4} µm/(N·s) at t = {:.3} ms", peak.green_m_n_s * 1e6, peak.time_s * 1e3);
    println!("wrote {}/green.parquet", dir.display());
    Ok(())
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
    let shard: Option<Shard> = shard.as_deref().map(str::parse).transpose().map_err(InputError)?;
    if threads == Some(0) {
        return Err(InputError("--threads 0: expected at least 1 thread".into()).into());
    }
    let dir = default_dir(out, &study.name);
    let opts =
        SweepOptions { out_dir: dir.clone(), progress: !quiet && std::io::stderr().is_terminal(), resume, shard };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
    let failed = |e| match e {
        SweepError::Input(m) => anyhow::Error::new(InputError(format!("{}: {m}", path.display()))),
        // Another run holds the output: the message names the folder and its PID.
        e if e.is_input_error() => anyhow::Error::new(InputError(wheelflat_sweep::error_chain(&e))),
        other => anyhow::Error::new(other).context(format!("{}: the sweep failed", path.display())),
    };
    if study.limit.is_some() {
        let shard = shard.map(|s| (s.index, s.count));
        let opts = wheelflat_sweep::limit::LimitOptions { out_dir: dir, resume, shard };
        let report = pool.install(|| wheelflat_sweep::limit::run_limit_study(&study, &opts)).map_err(failed)?;
        println!("{}", report.text(&study.name));
        return Ok(());
    }
    let (report, finished) = pool.install(|| run_sweep_and_finish(&study, &opts)).map_err(failed)?;
    if let Some(finished) = &finished {
        say_finished(finished);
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

/// A library error as the command's error: the input's (exit 2) or the run's (exit 1).
fn sweep_error(e: SweepError) -> anyhow::Error {
    if e.is_input_error() {
        anyhow::Error::new(InputError(wheelflat_sweep::error_chain(&e)))
    } else {
        anyhow::Error::new(e)
    }
}

/// Says what a finished sweep or merge wrote besides its table: the design answer, or that there
/// is no chart.
fn say_finished(finished: &Finished) {
    if finished.chart.is_none() {
        no_chart_note();
    }
    if let Some(note) = &finished.map_note {
        eprintln!("wheelflat: note: {note}");
    }
    for line in &finished.choice_lines {
        println!("{line}");
    }
    if let Some(path) = &finished.statistics {
        eprintln!("wheelflat: statistics over realisations in {}", path.display());
        if finished.statistics_chart.is_none() {
            eprintln!("wheelflat: note: no statistics chart: no numeric axis besides the realisations' or no value");
        }
    }
    if let Some(path) = &finished.weld_chart {
        eprintln!("wheelflat: the weld's P1 and P2 forces in {}", path.display());
    }
}

fn no_chart_note() {
    eprintln!("wheelflat: note: no chart: the sweep has no numeric swept parameter or no successful point");
}

fn merge_cmd(dir: &Path) -> Result<()> {
    let report = merge::merge(dir).map_err(sweep_error)?;
    say_finished(&report.finished);
    println!("merged {} shards, {} points: wrote {}", report.shards, report.points, report.output.display());
    Ok(())
}

fn slurm_cmd(study_path: &Path, job: SlurmJob, out: Option<PathBuf>, submit: bool) -> Result<()> {
    let study = load_study(study_path)?;
    if study.limit.is_some() {
        let why = wheelflat_sweep::limit::refusal("slurm");
        return Err(InputError(format!("{}: {why}", study_path.display())).into());
    }
    // Every point is checked here, not on the cluster.
    study.check_points().map_err(|e| InputError(format!("{}: {e}", study_path.display())))?;
    job.check().map_err(sweep_error)?;
    let dir = default_dir(out, &study.name);
    writable(&dir)?;
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let (exe, study_abs, dir_abs) = (std::env::current_exe()?, abs(study_path), abs(&dir));
    let script = job.write_script(&dir, &study, &exe, &study_abs, &dir_abs).map_err(sweep_error)?;
    println!("{}", script.display());
    if submit {
        let ids = job.submit(&script, &exe, &dir_abs).map_err(sweep_error)?;
        println!("submitted array job {} and merge job {}", ids.array, ids.merge);
    }
    Ok(())
}

fn plot_cmd(peaks: &Path, out: Option<PathBuf>, field: &str) -> Result<()> {
    let (table, meta) = read_parquet(peaks).map_err(|e| InputError(wheelflat_sweep::error_chain(&e)))?;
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
    if outputs::draw_peaks(&table, &swept, &title, &path, field)? {
        println!("wrote {}", path.display());
    } else {
        no_chart_note();
    }
    Ok(())
}

fn map_cmd(
    peaks: &Path,
    x: &str,
    y: &str,
    field: Option<String>,
    levels: Option<String>,
    out: Option<PathBuf>,
) -> Result<()> {
    use wheelflat_sweep::map::{map_file, parse_levels, MapError, MAP_FILE};
    let input = |e: MapError| match e {
        MapError::Input(m) => anyhow::Error::new(InputError(m)),
        other => anyhow::Error::new(other),
    };
    let levels = levels.as_deref().map(parse_levels).transpose().map_err(input)?.unwrap_or_default();
    let path = out.unwrap_or_else(|| peaks.with_file_name(MAP_FILE));
    map_file(peaks, x, y, field.as_deref(), &levels, &path).map_err(input)?;
    println!("wrote {}", path.display());
    Ok(())
}
