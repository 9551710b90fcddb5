//! wheelflat's benchmark (`make bench`): how fast the engine is on this machine, against the
//! project's performance targets.
//!
//! What it measures (wall clock, `std::time::Instant`; a short run is repeated and its median
//! kept, the repetitions are recorded in the JSON):
//! 1. one paper case (`Case::default()`: 15 m/s, 1.5 s, Δt = 40 µs) by the fast and by the literal
//!    method: the whole `wheelflat_core::solve` (which builds the track's Green's data on the way),
//!    `solve_moving` on an already sampled `MovingGreen` (the stepping plus, for the fast method,
//!    its fit), their ratios, and the fast method's time loop alone (`solve_planned` on a fitted
//!    `SpeedPlan`) per step; the fast whole solve with every output against the same without the
//!    track loads (a plan of `LoadSet::NONE`), their ratio the loads' cost; and the fast whole
//!    solve on the Timoshenko rail against the Euler one,
//!    the two run alternately (31 pairs), and the median of the pairs' ratios;
//! 2. building one track's Green's data, `TrackGreen::new`, and the extra cost of one new speed on
//!    a cached track: `TrackGreen::moving` at a speed not seen before plus the fast method's
//!    per-speed setup of the track convolution (`solver::track_fast::FastTrack::new`, the
//!    exponential fit); as an API-independent cross-check, `solve_moving` of a 10-step run at a
//!    new speed (all the per-run setup, almost no stepping). The literal whole solve over that
//!    setup (track data + new speed) is the largest fast/literal ratio any time loop could give;
//! 3. the bundled studies `studies/fig7.json`, `fig8.json` and `pad-design.json` through
//!    `wheelflat_sweep::sweep::run_sweep` in a rayon pool of 1 and of 2 threads, and of 1 thread
//!    confined to one core with the sweep's I/O thread (interleaved, each into a fresh temporary
//!    folder, median of 5), points per second and the speed-ups, per study and for fig7 + fig8
//!    together (the sum of the two medians). The target's speed-up is 2 threads over 1 thread;
//!    since a 1-thread sweep runs its file I/O on a second core, the ratio over 1 thread confined
//!    to one core is given beside it;
//! 4. the peak resident memory, wall time and points per second of a generated 100 000-point
//!    sweep (pad stiffness × static load × speed, 0.5 s simulated each) run by the release binary
//!    as a child process, `wheelflat sweep STUDY --out DIR --threads 2 --quiet`, read with
//!    `wait4`'s rusage for that child and `getrusage(RUSAGE_CHILDREN)` (ru_maxrss, KiB on Linux;
//!    the latter also covers the earlier `cargo build` child, so the table says which it is), and
//!    the child's VmHWM while its `parts/` folder exists (the peak before the output phase).
//!    `--quick` runs 10 000 points instead (fewer loads, same tracks and speeds). It runs twice:
//!    with every output, then naming only the contact force's summary fields (`fields`), so
//!    without the track loads; the ratio of their CPU times is the loads' cost in a sweep;
//! 5. the whole `wheelflat simulate` process on `studies/paper-15ms-72mm.json`, by the fast and by
//!    the literal method, run alternately (median of 15): the solve with everything around it that a
//!    user waits for (start-up, the case, `history.parquet`, `summary.json`, `history.svg`), and the
//!    ratio of the two.
//!
//! 5. `studies/speed-limits.json` at 1 and 2 threads and its runs against a plain grid (see
//!    `limits.rs`).
//! 7. the rail on discrete sleepers (see `discrete.rs`; `--only discrete` for it alone);
//! 8. rail roughness: one paper-case run on a rough rail over one on a smooth rail, and a 1 000-run
//!    ensemble at 2 threads (see `rough.rs`; `--only rough` for it alone, `--profile-rough [N]`
//!    for a profiler).
//!
//! The bogie part (after part 1): the bogie paper case by the fast method on a cached plan against
//! the one-wheel paper case, alternately, the pairs' median ratio (issue 22: at most 2×, on sleepers
//! 2.5×; see `bogie.rs`). `--only bogie` runs this part alone (no binary built, `bench-bogie.json`).
//!
//! It prints a plain table on stdout, progress on stderr, and writes `results/bench/bench.json`
//! (atomically) with the machine, the engine version, the date, every figure with its unit and
//! samples, each target with met/missed, and per section the load average, any concurrent
//! `rustc`/`cargo`, and the CPU that other processes used meanwhile (from /proc/stat; above 0.15
//! cores the section is flagged as disturbed, in the table too).
//!
//! Reproduce: from the workspace root, `make bench` (most of its time is the 100 000-point sweep),
//! or `cargo run --release -p wheelflat-bench -- --quick`. The wheelflat binary is rebuilt first
//! (`cargo build --release -p wheelflat`) so that parts 4 and 5 run the same engine; if that build fails, an existing binary is used and that is recorded.
//! Run on an idle machine: a concurrent build inflates every figure (see `load` in the JSON).
//!
//! `--profile-one [N]` runs only the paper case by the fast method N times (default 20) and prints
//! the times, then the medians of its parts (the track's Green's data, the moving Green's function,
//! the fit, the load kernels, the time loop) and the fit, for a profiler: `valgrind
//! --tool=callgrind target/release/wheelflat-bench --profile-one 3`, or `perf record -e cpu-clock
//! -g target/release/wheelflat-bench --profile-one`. `--rail timoshenko` runs it on the Timoshenko
//! rail.
//!
//! `--profile-bogie [N]` runs only the bogie paper case on a cached plan N times (default 200;
//! `--support discrete` on sleepers), and
//! prints its peaks and contact solves beside the one wheel's (with `WHEELFLAT_BENCH_FITS` set, the
//! cross kernels' fits at several heads too; with `WHEELFLAT_BENCH_SUMMARY` set, summary runs,
//! `solve_summary`, and one of the one wheel's last), for the same profilers (`valgrind
//! --tool=callgrind --toggle-collect='wheelflat_core::solver::bogie::solve'` counts the bogie's
//! runs alone; `--dump-after='wheelflat_core::solver::solve_summary'` gives each run its own
//! count).

mod bogie;
mod discrete;
mod limits;
mod rough;

use serde_json::{json, Map, Value};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use wheelflat_core::{Case, LoadSet, Method, MovingGreen, Problem, SolverMethod, TrackGreen};
use wheelflat_sweep::study::Study;
use wheelflat_sweep::sweep::{chunk_points, run_sweep, SweepOptions};

/// Repetitions of the single-case timings (fast, cheap ones).
const REPS_FAST: usize = 15;
/// Pairs of alternating runs for a ratio of two fast solves.
const REPS_PAIRED: usize = 31;
/// Repetitions of the literal method (several times slower).
const REPS_LITERAL: usize = 7;
/// Repetitions of each study configuration.
const REPS_STUDY: usize = 5;
/// Repetitions of each `wheelflat simulate` process.
const REPS_PROCESS: usize = 15;

/// `make bench`'s flags.
#[derive(clap::Parser)]
#[command(name = "wheelflat-bench", about = "wheelflat's benchmark: how fast the engine is on this machine")]
struct Args {
    /// The memory sweep with 10 000 points instead of 100 000.
    #[arg(long)]
    quick: bool,
    /// Only the paper case and this part: discrete (the rail on sleepers), rough (rail roughness),
    /// or bogie (the bogie against the one wheel, without the paper case).
    #[arg(long, value_name = "PART", value_parser = ["discrete", "rough", "bogie"], conflicts_with = "profile_one")]
    only: Option<String>,
    /// Only run the paper case by the fast method N times (for a profiler).
    #[arg(long, value_name = "N", num_args = 0..=1, default_missing_value = "20", conflicts_with = "quick")]
    profile_one: Option<usize>,
    /// Only time the parts of a smooth and a rough paper-case run N times each (for a profiler).
    #[arg(long, value_name = "N", num_args = 0..=1, default_missing_value = "20", conflicts_with_all = ["quick", "profile_one", "only"])]
    profile_rough: Option<usize>,
    /// With --profile-one: the rail of the paper case, "euler" (default) or "timoshenko".
    #[arg(long, value_name = "MODEL", default_value = "euler", requires = "profile_one")]
    rail: String,
    /// Only run the bogie paper case by the fast method on a cached plan N times (for a profiler).
    #[arg(long, value_name = "N", num_args = 0..=1, default_missing_value = "200", conflicts_with_all = ["quick", "profile_one", "only"])]
    profile_bogie: Option<usize>,
    /// With --profile-bogie: the track's support, "continuous" (default) or "discrete" (sleepers).
    #[arg(long, value_name = "SUPPORT", default_value = "continuous", value_parser = ["continuous", "discrete"], requires = "profile_bogie")]
    support: String,
}

fn main() {
    let args = <Args as clap::Parser>::parse();
    if let Some(n) = args.profile_bogie {
        let support = match args.support.as_str() {
            "discrete" => wheelflat_core::SupportModel::Discrete,
            _ => wheelflat_core::SupportModel::Continuous,
        };
        bogie::profile_bogie(n.max(1), support);
        return;
    }
    if let Some(n) = args.profile_one {
        let rail = match args.rail.as_str() {
            "euler" => wheelflat_core::RailModel::Euler,
            "timoshenko" => wheelflat_core::RailModel::Timoshenko,
            other => {
                eprintln!("wheelflat-bench: --rail {other}: expected \"euler\" or \"timoshenko\"");
                std::process::exit(2);
            }
        };
        profile_one(n.max(1), rail);
        return;
    }
    if let Some(n) = args.profile_rough {
        rough::profile_rough(n.max(1));
        return;
    }
    if let Err(e) = run(args.quick, args.only.as_deref()) {
        eprintln!("wheelflat-bench: {e}");
        std::process::exit(1);
    }
}

/// Only the paper case by the fast method on the given rail, N times: the profiler's workload; then
/// the medians of its parts (the track's Green's data, the moving Green's function, the fit, the
/// load kernels, the time loop).
fn profile_one(n: usize, rail: wheelflat_core::RailModel) {
    let case = Case { solver_method: SolverMethod::Fast, rail_model: rail, ..Case::default() };
    let (problem, method) = case.resolve().expect("the paper case is valid");
    let mut times = Vec::new();
    for _ in 0..n {
        let t = Instant::now();
        let s = wheelflat_core::solve(&problem, &method).expect("the paper case solves");
        times.push(t.elapsed().as_secs_f64());
        black_box(s.summary.peak_force_n);
    }
    let s = wheelflat_core::solve(&problem, &method).expect("the paper case solves");
    println!(
        "paper case, fast, {n} runs: median {:.3} ms (min {:.3}, max {:.3}); peak {:.2} kN",
        1e3 * median(&times),
        1e3 * min(&times),
        1e3 * max(&times),
        s.summary.peak_force_n / 1e3
    );
    let (v, dt, horizon) = (problem.speed_m_s(), method.time_step_s(), method.green_horizon_s());
    let (f_max, df) = (method.green_max_frequency_hz(), method.green_frequency_step_hz());
    let green = TrackGreen::new(problem.track(), f_max, df);
    let moving = green.moving(v, dt, horizon);
    let ms = |t: Vec<f64>| 1e3 * median(&t);
    let t_green = ms(time_reps(n, 1, || {
        black_box(TrackGreen::new(problem.track(), f_max, df));
    }));
    let t_moving = ms(time_reps(n, 1, || {
        black_box(green.moving(v, dt, horizon));
    }));
    let t_fit = ms(time_reps(n, 1, || {
        black_box(wheelflat_core::SpeedPlan::for_run(&problem, &method, moving.clone()).unwrap().fast_track());
    }));
    let t_loads = ms(time_reps(n, 1, || {
        black_box(wheelflat_core::solver::loads::LoadKernels::fast(&green, v, dt, horizon));
    }));
    let plan =
        wheelflat_core::SpeedPlan::for_run(&problem, &method, moving.clone()).expect("a plan for the paper case");
    let fit = plan.fast_track().fit().cloned();
    let t_loop = ms(time_reps(n, 1, || {
        black_box(wheelflat_core::solve_planned(&problem, &method, &plan).unwrap());
    }));
    println!(
        "parts (medians): Green's data {t_green:.3} ms, moving Green {t_moving:.3} ms, fit {t_fit:.3} ms, load kernels {t_loads:.3} ms, time loop without loads {t_loop:.3} ms"
    );
    println!("fit: {fit:?}");
}

// ---------------------------------------------------------------------------------------------
// Statistics and bookkeeping.

pub(crate) fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn min(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

/// Runs `f` `warmup` times untimed, then `reps` times timed; seconds.
pub(crate) fn time_reps(reps: usize, warmup: usize, mut f: impl FnMut()) -> Vec<f64> {
    for _ in 0..warmup {
        f();
    }
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect()
}

/// One reported figure.
struct Figure {
    key: String,
    label: String,
    value: f64,
    unit: &'static str,
    /// How the value was obtained ("median of 15", "single run", "ratio", ...).
    how: String,
    samples: Vec<f64>,
}

/// One performance target.
struct Target {
    key: String,
    label: String,
    measured: f64,
    unit: &'static str,
    /// "<=", "<", ">=", ">".
    op: &'static str,
    limit: f64,
    note: Option<String>,
}

impl Target {
    fn met(&self) -> bool {
        match self.op {
            "<=" => self.measured <= self.limit,
            "<" => self.measured < self.limit,
            ">=" => self.measured >= self.limit,
            ">" => self.measured > self.limit,
            _ => false,
        }
    }
}

#[derive(Default)]
pub(crate) struct Report {
    figures: Vec<Figure>,
    targets: Vec<Target>,
    load: Map<String, Value>,
    extra: Map<String, Value>,
    /// The running section and the CPU sample at its start.
    open: Option<(String, CpuSample)>,
}

impl Report {
    /// Records a figure; `scale` converts the samples (seconds) to `unit`.
    fn timed(&mut self, key: &str, label: &str, samples: &[f64], scale: f64, unit: &'static str) -> f64 {
        let scaled: Vec<f64> = samples.iter().map(|x| x * scale).collect();
        let value = median(&scaled);
        let how = if scaled.len() == 1 { "single run".to_string() } else { format!("median of {}", scaled.len()) };
        self.figures.push(Figure { key: key.to_string(), label: label.to_string(), value, unit, how, samples: scaled });
        value
    }

    fn derived(&mut self, key: &str, label: &str, value: f64, unit: &'static str, how: &str) -> f64 {
        self.figures.push(Figure {
            key: key.to_string(),
            label: label.to_string(),
            value,
            unit,
            how: how.to_string(),
            samples: vec![],
        });
        value
    }

    #[allow(clippy::too_many_arguments)]
    fn target(
        &mut self,
        key: &str,
        label: &str,
        measured: f64,
        unit: &'static str,
        op: &'static str,
        limit: f64,
        note: Option<String>,
    ) {
        self.targets.push(Target { key: key.to_string(), label: label.to_string(), measured, unit, op, limit, note });
    }

    /// Closes the running section (if any) and starts `name` (`None`: only close).
    ///
    /// Per section it records the load average and the concurrent compilers at its start, and
    /// the CPU that other processes used during it (cores, from /proc/stat less our own usage).
    fn section(&mut self, name: Option<&str>) {
        let now = CpuSample::take();
        if let Some((prev, start)) = self.open.take() {
            let other = now.other_cores_since(&start);
            if let Some(Value::Object(m)) = self.load.get_mut(&prev) {
                m.insert("other_processes_cpu_cores".into(), json!(other));
            }
            eprintln!("[bench] {prev}: other processes used {other:.2} CPU cores on average");
            if other > DISTURBED_CORES {
                eprintln!(
                    "[bench] warning: `{prev}` ran beside other work ({other:.2} cores); its figures may be inflated"
                );
            }
        }
        if let Some(name) = name {
            let l = machine_load();
            eprintln!(
                "[bench] {name}: load average {}, other rustc/cargo processes: {}",
                l["loadavg_1m"], l["compilers"]
            );
            self.load.insert(name.to_string(), l);
            self.open = Some((name.to_string(), now));
        }
    }

    /// The sections during which other processes used more than [`DISTURBED_CORES`].
    fn disturbed(&self) -> Vec<(String, f64)> {
        self.load
            .iter()
            .filter_map(|(k, v)| {
                v["other_processes_cpu_cores"].as_f64().filter(|&c| c > DISTURBED_CORES).map(|c| (k.clone(), c))
            })
            .collect()
    }
}

/// Above this average CPU use by other processes (cores) a section counts as disturbed.
const DISTURBED_CORES: f64 = 0.15;

/// The machine's busy CPU time and our own (with reaped children), in clock ticks.
struct CpuSample {
    at: Instant,
    busy: u64,
    own: u64,
}

impl CpuSample {
    fn take() -> CpuSample {
        let stat = std::fs::read_to_string("/proc/stat").unwrap_or_default();
        // cpu user nice system idle iowait irq softirq steal ...: all but idle and iowait are busy.
        let f: Vec<u64> =
            stat.lines().next().unwrap_or("").split_whitespace().skip(1).filter_map(|x| x.parse().ok()).collect();
        let busy = [0usize, 1, 2, 5, 6, 7].iter().filter_map(|&i| f.get(i)).sum();
        let me = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
        // After the ")" that ends the name: fields 3.. of proc(5); utime, stime, cutime, cstime are 14-17.
        let rest: Vec<u64> = me
            .rsplit_once(')')
            .map(|(_, r)| r.split_whitespace().map(|x| x.parse().unwrap_or(0)).collect())
            .unwrap_or_default();
        let own = (11..15).filter_map(|i| rest.get(i)).sum();
        CpuSample { at: Instant::now(), busy, own }
    }

    /// The average number of cores other processes kept busy since `start`.
    fn other_cores_since(&self, start: &CpuSample) -> f64 {
        // SAFETY: sysconf has no preconditions.
        let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
        let dt = (self.at - start.at).as_secs_f64().max(1e-3);
        let other = self.busy.saturating_sub(start.busy) as f64 - self.own.saturating_sub(start.own) as f64;
        (other / hz / dt).max(0.0)
    }
}

/// The 1-minute load average and the number of rustc/cargo processes other than our ancestors.
fn machine_load() -> Value {
    let loadavg = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let one: f64 = loadavg.split_whitespace().next().and_then(|s| s.parse().ok()).unwrap_or(f64::NAN);
    let ancestors = ancestors();
    let mut compilers = 0u64;
    if let Ok(dir) = std::fs::read_dir("/proc") {
        for e in dir.flatten() {
            let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
            if ancestors.contains(&pid) {
                continue;
            }
            let comm = std::fs::read_to_string(e.path().join("comm")).unwrap_or_default();
            let comm = comm.trim();
            if comm == "rustc" || comm == "cargo" {
                compilers += 1;
            }
        }
    }
    json!({"loadavg_1m": one, "compilers": compilers})
}

/// Our own pid and its ancestors (the `cargo run` that started us is no concurrent build).
fn ancestors() -> Vec<u32> {
    let mut out = vec![std::process::id()];
    let mut pid = std::process::id();
    for _ in 0..32 {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        // The field after the ")" that ends the command name: state, then ppid.
        let ppid = stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().nth(1))
            .and_then(|s| s.parse::<u32>().ok());
        match ppid {
            Some(p) if p > 1 => {
                out.push(p);
                pid = p;
            }
            _ => break,
        }
    }
    out
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .unwrap_or_default()
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, v)| v.trim().to_string())
        .unwrap_or_else(|| "unknown".to_string())
}

/// Now in UTC, ISO 8601 to the second.
fn utc_now() -> String {
    chrono::Utc::now().format("%Y-%m-%dT%H:%M:%SZ").to_string()
}

/// The workspace root: two levels above this crate, or the current folder.
fn workspace_root() -> PathBuf {
    let compiled = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    if compiled.join("studies").is_dir() {
        compiled.canonicalize().unwrap_or(compiled)
    } else {
        std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."))
    }
}

// ---------------------------------------------------------------------------------------------
// The measurements.

fn paper_case(solver: SolverMethod) -> (Problem, Method) {
    let case = Case { solver_method: solver, ..Case::default() };
    case.resolve().expect("the default case is valid")
}

/// The fast method's per-speed setup of the track convolution, as the public API has it now:
/// `wheelflat_core::solver::track_fast::FastTrack::new(&MovingGreen)`. This is the only place
/// that names it; if that API changes, change this function (part 2 also has an API-independent
/// cross-check, the 10-step run).
fn fast_track_setup(moving: &MovingGreen) -> bool {
    let track = wheelflat_core::solver::track_fast::FastTrack::new(moving);
    let direct = track.is_direct();
    black_box(track);
    direct
}

fn run(quick: bool, only: Option<&str>) -> Result<(), String> {
    let root = workspace_root();
    let started = Instant::now();
    let date = utc_now();
    let mut r = Report::default();
    eprintln!(
        "[bench] wheelflat {} on {} × {}, workspace {}",
        wheelflat_core::VERSION,
        nproc(),
        cpu_model(),
        root.display()
    );
    if only == Some("bogie") {
        // The bogie against the one wheel alone: no binary, no other part.
        r.section(Some("bogie"));
        bogie::bench_bogie(&mut r)?;
        r.section(None);
        return write_outputs(&r, &root, quick, 0, &date, started, "bench-bogie.json");
    }
    // The binary for parts 4 and 5, built (or found) first, so that its build does not disturb the timings.
    let binary = find_binary(&mut r)?;
    let tmp = std::env::temp_dir().join(format!("wheelflat-bench-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;

    r.section(Some("paper_case"));
    let paper = paper_case_section(&mut r)?;
    if only == Some("discrete") {
        r.section(Some("discrete"));
        discrete::bench_discrete(&mut r, paper.solve_fast_ms, &thread_pools(), &root, &tmp, quick)?;
        r.section(None);
        let _ = std::fs::remove_dir_all(&tmp);
        return write_outputs(&r, &root, quick, 0, &date, started, "bench-discrete.json");
    }
    if only == Some("rough") {
        r.section(Some("rough"));
        rough::bench_rough(&mut r, &thread_pools(), &tmp)?;
        r.section(None);
        let _ = std::fs::remove_dir_all(&tmp);
        return write_outputs(&r, &root, quick, 0, &date, started, "bench-rough.json");
    }
    r.section(Some("bogie"));
    bogie::bench_bogie(&mut r)?;
    r.section(Some("track_green"));
    track_green_section(&mut r, &paper)?;
    r.section(Some("studies"));
    studies_section(&mut r, &root, &tmp)?;
    r.section(Some("speed_limits"));
    limits::bench_limits(&mut r, &thread_pools(), &root, &tmp, quick)?;
    r.section(Some("memory_sweep"));
    let n_points = if quick { 10_000 } else { 100_000 };
    memory_section(&mut r, &binary, &tmp, n_points, quick)?;
    r.section(Some("simulate_process"));
    simulate_process_section(&mut r, &binary, &root, &tmp)?;
    r.section(Some("discrete"));
    discrete::bench_discrete(&mut r, paper.solve_fast_ms, &thread_pools(), &root, &tmp, quick)?;
    r.section(Some("rough"));
    rough::bench_rough(&mut r, &thread_pools(), &tmp)?;
    r.section(None);
    let _ = std::fs::remove_dir_all(&tmp);

    write_outputs(&r, &root, quick, n_points, &date, started, "bench.json")
}

/// What part 1 leaves for part 2: the paper case, its methods and track data, the literal solve.
struct PaperCase {
    problem: Problem,
    fast: Method,
    green: TrackGreen,
    solve_literal_ms: f64,
    speedup: f64,
    /// The whole fast solve (ms).
    solve_fast_ms: f64,
}

/// The paper case on the Timoshenko rail by the fast method, against the Euler one: the two whole
/// solves run alternately (after a warm-up of each), [`REPS_PAIRED`] pairs, and the target is the
/// median of the pairs' ratios: a change in the machine's load falls on both runs of a pair (the
/// ratio of the two medians swung from 1.07 to 1.32 between two runs with another core's worth of
/// work on the machine; the pairs' median stayed within 1.03-1.05, the ratio of the minima within
/// 1.04-1.09). The ratio of the minima is in the note.
fn timoshenko_paper_case(r: &mut Report) -> Result<(), String> {
    let (euler, fast) = paper_case(SolverMethod::Fast);
    let case = Case { rail_model: wheelflat_core::RailModel::Timoshenko, ..Case::default() };
    let (problem, timoshenko_fast) = case.resolve().expect("the Timoshenko paper case is valid");
    let (mut t_euler, mut t_timoshenko) = (Vec::new(), Vec::new());
    for rep in 0..REPS_PAIRED + 2 {
        for (p, m, samples) in [(&euler, &fast, &mut t_euler), (&problem, &timoshenko_fast, &mut t_timoshenko)] {
            let t = Instant::now();
            black_box(wheelflat_core::solve(p, m).unwrap());
            if rep >= 2 {
                samples.push(t.elapsed().as_secs_f64());
            }
        }
    }
    let pairs: Vec<f64> = t_timoshenko.iter().zip(&t_euler).map(|(t, e)| t / e).collect();
    let ratio_of_minima = min(&t_timoshenko) / min(&t_euler);
    r.timed(
        "paper_case_euler_fast_solve_interleaved",
        "paper case, Euler rail, fast: solve, alternating with the Timoshenko one",
        &t_euler,
        1e3,
        "ms",
    );
    r.timed(
        "paper_case_timoshenko_fast_solve",
        "paper case, Timoshenko rail, fast: solve (incl. track Green's data)",
        &t_timoshenko,
        1e3,
        "ms",
    );
    let green = TrackGreen::new(
        problem.track(),
        timoshenko_fast.green_max_frequency_hz(),
        timoshenko_fast.green_frequency_step_hz(),
    );
    let plan = wheelflat_core::SpeedPlan::for_run(
        &problem,
        &timoshenko_fast,
        green.moving(problem.speed_m_s(), timoshenko_fast.time_step_s(), timoshenko_fast.green_horizon_s()),
    )
    .map_err(|e| e.to_string())?;
    let fit = plan.fast_track().fit().map_err(|e| format!("the Timoshenko paper case has no fit: {e}"))?;
    let ratio = r.timed(
        "paper_case_timoshenko_ratio_pairs",
        "paper case, fast: Timoshenko / Euler solve, pair by pair",
        &pairs,
        1.0,
        "x",
    );
    let note = Some(format!(
        "median of {} alternating pairs' ratios (ratio of the minima {ratio_of_minima:.3}); its fit: {} terms, {} term counts tried (head {} taps)",
        pairs.len(),
        2 * fit.complex_pairs + fit.real_poles,
        fit.trials,
        fit.head
    ));
    r.target("paper_case_timoshenko_ratio", "paper case, fast: Timoshenko / Euler rail", ratio, "x", "<=", 1.2, note);
    Ok(())
}

/// Part 1: one paper case by both methods, whole and in parts.
fn paper_case_section(r: &mut Report) -> Result<PaperCase, String> {
    let (problem, fast) = paper_case(SolverMethod::Fast);
    let (_, literal) = paper_case(SolverMethod::Literal);
    let steps = (problem.end_time_s() / fast.time_step_s() - 1e-9).ceil();
    let check =
        wheelflat_core::solve(&problem, &fast).map_err(|e| format!("the paper case fails by the fast method: {e}"))?;
    let check_lit = wheelflat_core::solve(&problem, &literal)
        .map_err(|e| format!("the paper case fails by the literal method: {e}"))?;
    let peak_diff = (check.summary.peak_force_n - check_lit.summary.peak_force_n).abs();
    r.extra.insert(
        "paper_case".into(),
        json!({
            "steps": steps,
            "peak_force_n_fast": check.summary.peak_force_n,
            "peak_force_n_literal": check_lit.summary.peak_force_n,
            "peak_force_difference_n": peak_diff,
            "contact_solves_fast": check.solved_steps,
            "contact_solves_literal": check_lit.solved_steps,
        }),
    );
    eprintln!(
        "[bench] paper case: {steps} steps ({} contact solves fast, the rest in spans of idle rolling); peak {:.3} kN fast, {:.3} kN literal (difference {:.3e} N)",
        check.solved_steps,
        check.summary.peak_force_n / 1e3,
        check_lit.summary.peak_force_n / 1e3,
        peak_diff
    );
    let t = time_reps(REPS_FAST, 2, || {
        black_box(wheelflat_core::solve(&problem, &fast).unwrap());
    });
    let solve_fast =
        r.timed("paper_case_fast_solve", "paper case, fast: solve (incl. track Green's data)", &t, 1e3, "ms");
    // The same work without the track loads (bending moment, sleeper, pad and ballast): the
    // Green's data and a plan with no load kernels (`LoadSet::NONE`), then the whole history.
    let t = time_reps(REPS_FAST, 2, || {
        let green = TrackGreen::new(problem.track(), fast.green_max_frequency_hz(), fast.green_frequency_step_hz());
        let plan = wheelflat_core::SpeedPlan::from_parts_for(&green, None, &problem, &fast, LoadSet::NONE).unwrap();
        black_box(wheelflat_core::solve_planned(&problem, &fast, &plan).unwrap());
    });
    let without_loads = r.timed(
        "paper_case_fast_solve_without_loads",
        "paper case, fast: the same solve without the track loads",
        &t,
        1e3,
        "ms",
    );
    let loads_cost = r.derived(
        "paper_case_loads_cost",
        "paper case, fast: whole solve with / without the track loads",
        solve_fast / without_loads,
        "x",
        "ratio of medians",
    );
    r.target("paper_case_loads_cost", "the track loads' cost (fast, whole solve)", loads_cost, "x", "<=", 1.15, None);
    let t = time_reps(REPS_LITERAL, 1, || {
        black_box(wheelflat_core::solve(&problem, &literal).unwrap());
    });
    let solve_lit =
        r.timed("paper_case_literal_solve", "paper case, literal: solve (incl. track Green's data)", &t, 1e3, "ms");
    let green = TrackGreen::new(problem.track(), fast.green_max_frequency_hz(), fast.green_frequency_step_hz());
    let moving = green.moving(problem.speed_m_s(), fast.time_step_s(), fast.green_horizon_s());
    let t = time_reps(REPS_FAST, 2, || {
        black_box(wheelflat_core::solve_moving(&problem, &fast, &moving).unwrap());
    });
    let step_fast = r.timed(
        "paper_case_fast_stepping",
        "paper case, fast: solve_moving (cached MovingGreen, fit included)",
        &t,
        1e3,
        "ms",
    );
    let plan = wheelflat_core::SpeedPlan::for_run(&problem, &fast, moving.clone()).map_err(|e| e.to_string())?;
    plan.fast_track();
    let t = time_reps(REPS_FAST, 2, || {
        black_box(wheelflat_core::solve_planned(&problem, &fast, &plan).unwrap());
    });
    let time_loop = r.timed(
        "paper_case_fast_time_loop",
        "paper case, fast: solve_planned (cached plan: the time loop alone)",
        &t,
        1e3,
        "ms",
    );
    let t = time_reps(REPS_LITERAL, 1, || {
        black_box(wheelflat_core::solve_moving(&problem, &literal, &moving).unwrap());
    });
    let step_lit =
        r.timed("paper_case_literal_stepping", "paper case, literal: solve_moving (cached MovingGreen)", &t, 1e3, "ms");
    let ratio = r.derived(
        "paper_case_speedup_solve",
        "paper case: literal/fast, whole solve",
        solve_lit / solve_fast,
        "x",
        "ratio of medians",
    );
    r.derived(
        "paper_case_speedup_stepping",
        "paper case: literal/fast, solve_moving",
        step_lit / step_fast,
        "x",
        "ratio of medians",
    );
    r.derived(
        "paper_case_fast_ns_per_step",
        "paper case, fast: time loop per time step",
        time_loop * 1e6 / steps,
        "ns",
        "time-loop median / steps",
    );
    r.target(
        "paper_case_fast_ms",
        "one paper case, fast (whole solve, every output)",
        solve_fast,
        "ms",
        "<=",
        3.5,
        None,
    );
    timoshenko_paper_case(r)?;

    Ok(PaperCase { problem, fast, green, solve_literal_ms: solve_lit, speedup: ratio, solve_fast_ms: solve_fast })
}

/// Part 2: one track's Green's data, a new speed on it, and the bound they put on the speed-up.
fn track_green_section(r: &mut Report, paper: &PaperCase) -> Result<(), String> {
    let PaperCase { problem, fast, green, solve_literal_ms: solve_lit, speedup: ratio, .. } = paper;
    let (solve_lit, ratio) = (*solve_lit, *ratio);
    let t = time_reps(REPS_FAST, 1, || {
        black_box(TrackGreen::new(problem.track(), fast.green_max_frequency_hz(), fast.green_frequency_step_hz()));
    });
    let track_green_ms = r.timed("track_green_new", "TrackGreen::new (one track, 0-10 kHz step 10 Hz)", &t, 1e3, "ms");
    let new_speed = |k: usize| 15.0 + 0.0173 * (k + 1) as f64; // never the same speed twice
    let (mut t_moving, mut t_setup, mut t_total) = (Vec::new(), Vec::new(), Vec::new());
    let mut fallbacks = 0;
    for k in 0..REPS_FAST + 1 {
        let t0 = Instant::now();
        let m = green.moving(new_speed(k), fast.time_step_s(), fast.green_horizon_s());
        let t1 = Instant::now();
        let direct = fast_track_setup(&m);
        let t2 = Instant::now();
        black_box(&m);
        if k == 0 {
            continue; // warm-up
        }
        fallbacks += direct as usize;
        t_moving.push((t1 - t0).as_secs_f64());
        t_setup.push((t2 - t1).as_secs_f64());
        t_total.push((t2 - t0).as_secs_f64());
    }
    r.timed("new_speed_moving", "new speed: TrackGreen::moving", &t_moving, 1e3, "ms");
    r.timed("new_speed_fast_track_new", "new speed: FastTrack::new (exponential fit)", &t_setup, 1e3, "ms");
    let new_speed_ms =
        r.timed("new_speed_total", "new speed on a cached track: moving + FastTrack::new", &t_total, 1e3, "ms");
    r.extra.insert("fast_track_fallbacks_to_direct".into(), json!({"count": fallbacks, "of": REPS_FAST}));
    if fallbacks > 0 {
        eprintln!("[bench] warning: {fallbacks} of {REPS_FAST} new speeds fell back to the literal direct sum (no fit met the tolerance)");
    }
    // Cross-check independent of track_fast's API: a 10-step run at a new speed.
    // A 6 mm flat from t = 0, so that it crosses within the 10 steps (0.62 mm a step).
    let short = Case {
        speed_m_s: 15.5,
        flat_shape: wheelflat_core::FlatShape::None,
        flat_length_m: 0.0062,
        first_flat_time_s: 0.0,
        duration_s: 10.0 * fast.time_step_s(),
        ..Case::default()
    };
    let (short_p, short_m) = short.resolve().map_err(|e| format!("the 10-step case: {e}"))?;
    let short_moving = green.moving(short_p.speed_m_s(), short_m.time_step_s(), short_m.green_horizon_s());
    let t = time_reps(REPS_FAST, 1, || {
        black_box(wheelflat_core::solve_moving(&short_p, &short_m, &short_moving).unwrap());
    });
    r.timed("per_run_setup_10_steps", "per-run setup: solve_moving of a 10-step run (fast)", &t, 1e3, "ms");
    r.target("new_speed_ms", "a new speed on a cached track", new_speed_ms, "ms", "<", 1.0, None);
    // What the fast method does before its first step (the track's Green's data, the moving Green's
    // function and the fit) bounds the fast/literal ratio whatever its time loop costs.
    let setup = track_green_ms + new_speed_ms;
    let bound = r.derived(
        "paper_case_speedup_bound",
        "paper case: literal whole solve / fast setup (track data + new speed)",
        solve_lit / setup,
        "x",
        "the ratio with a zero-cost time loop",
    );
    let note = (bound < 20.0).then(|| {
        format!("cannot be met: the fast setup before the first step takes {setup:.2} ms, so even a zero-cost time loop gives at most {bound:.1}x")
    });
    r.target("paper_case_speedup", "fast vs literal (whole solve)", ratio, "x", ">=", 20.0, note);

    Ok(())
}

/// The pools the study timings run on: 1 thread, 2 threads, and 1 thread on one core.
/// The bundled study `studies/NAME.json` under the workspace `root`.
fn bundled_study(root: &Path, name: &str) -> Result<Study, String> {
    let path = root.join("studies").join(format!("{name}.json"));
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    Study::from_json_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// One sweep of `study` in `pool` into a fresh `out_dir`, removed after: its report and wall time (s).
fn timed_sweep(
    study: &Study,
    name: &str,
    pool: &rayon::ThreadPool,
    out_dir: &Path,
) -> Result<(wheelflat_sweep::sweep::SweepReport, f64), String> {
    let _ = std::fs::remove_dir_all(out_dir);
    let opts = SweepOptions { out_dir: out_dir.to_path_buf(), progress: false, resume: false, shard: None };
    let t0 = Instant::now();
    let report = pool.install(|| run_sweep(study, &opts)).map_err(|e| format!("{name}: {e}"))?;
    let wall = t0.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(out_dir);
    Ok((report, wall))
}

fn thread_pools() -> Vec<(&'static str, rayon::ThreadPool)> {
    let one_core = last_allowed_cpu();
    [("1 thread", 1usize, false), ("2 threads", 2, false), ("1 thread on one core", 1, true)]
        .iter()
        .map(|&(label, n, pin)| {
            let mut b = rayon::ThreadPoolBuilder::new().num_threads(n);
            if pin {
                b = b.start_handler(move |_| pin_to_cpu(one_core));
            }
            (label, b.build().expect("thread pool"))
        })
        .collect()
}

/// Part 3: the bundled studies at 1 and 2 threads and at 1 thread on one core.
fn studies_section(r: &mut Report, root: &Path, tmp: &Path) -> Result<(), String> {
    // 1 thread, 2 threads, and 1 thread with every thread of the run (its worker and the sweep's
    // I/O thread, which inherits the worker's CPU mask) confined to one core: the baseline of the
    // speed-up from one core to two, since an unconfined 1-thread run already does its file I/O on
    // the second core.
    let pools = thread_pools();
    let mut walls: Map<String, Value> = Map::new();
    let mut medians = std::collections::HashMap::new();
    for name in ["fig7", "fig8", "pad-design"] {
        let study = bundled_study(root, name)?;
        let points = study.count();
        let mut times: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for rep in 0..REPS_STUDY {
            for (slot, (threads, pool)) in pools.iter().enumerate() {
                let (report, wall) = timed_sweep(&study, name, pool, &tmp.join(format!("{name}-{slot}-{rep}")))?;
                if report.failures > 0 {
                    eprintln!("[bench] warning: {name}: {} of {} points failed", report.failures, report.points);
                }
                eprintln!("[bench] {name}: {threads}, run {}: {wall:.3} s ({points} points)", rep + 1);
                times[slot].push(wall);
            }
        }
        let key = |what: &str| format!("{}_{what}", name.replace('-', "_"));
        let w1 = r.timed(&key("wall_1t"), &format!("{name} ({points} points), 1 thread: wall"), &times[0], 1.0, "s");
        let w2 = r.timed(&key("wall_2t"), &format!("{name} ({points} points), 2 threads: wall"), &times[1], 1.0, "s");
        let wc = r.timed(
            &key("wall_1core"),
            &format!("{name} ({points} points), 1 thread on one core: wall"),
            &times[2],
            1.0,
            "s",
        );
        r.derived(
            &key("pps_1t"),
            &format!("{name}, 1 thread: points per second"),
            points as f64 / w1,
            "points/s",
            "points / median wall",
        );
        r.derived(
            &key("pps_2t"),
            &format!("{name}, 2 threads: points per second"),
            points as f64 / w2,
            "points/s",
            "points / median wall",
        );
        r.derived(&key("speedup"), &format!("{name}: 2 threads over 1 thread"), w1 / w2, "x", "ratio of medians");
        r.derived(
            &key("speedup_over_1core"),
            &format!("{name}: 2 threads over 1 thread on one core"),
            wc / w2,
            "x",
            "ratio of medians",
        );
        medians.insert(name, (w1, w2, wc));
        walls.insert(name.to_string(), json!({"points": points}));
    }
    let (a1, a2, ac) = medians["fig7"];
    let (b1, b2, bc) = medians["fig8"];
    r.derived("fig7_fig8_wall_1t", "fig7 + fig8, 1 thread: wall", a1 + b1, "s", "sum of the two medians");
    let both2 = r.derived("fig7_fig8_wall_2t", "fig7 + fig8, 2 threads: wall", a2 + b2, "s", "sum of the two medians");
    r.derived(
        "fig7_fig8_wall_1core",
        "fig7 + fig8, 1 thread on one core: wall",
        ac + bc,
        "s",
        "sum of the two medians",
    );
    let both_speedup = r.derived(
        "fig7_fig8_speedup",
        "fig7 + fig8: 2 threads over 1 thread",
        (a1 + b1) / (a2 + b2),
        "x",
        "ratio of the sums",
    );
    let over_core = r.derived(
        "fig7_fig8_speedup_over_1core",
        "fig7 + fig8: 2 threads over 1 thread on one core",
        (ac + bc) / (a2 + b2),
        "x",
        "ratio of the sums",
    );
    r.target("fig7_fig8_wall_2t", "fig7 + fig8 at 2 threads", both2, "s", "<", 3.0, None);
    let note = Some(format!(
        "2 threads over 1 thread; the 1-thread sweep's I/O thread uses the second core. Over 1 thread confined to one core: {over_core:.3}"
    ));
    r.target("fig7_fig8_speedup", "fig7 + fig8 2-thread speed-up", both_speedup, "x", ">=", 1.8, note);
    r.extra.insert("studies".into(), Value::Object(walls));

    Ok(())
}

/// Part 4: peak memory and throughput of a large sweep, run by the binary as a child process.
fn memory_section(r: &mut Report, binary: &Path, tmp: &Path, n_points: usize, quick: bool) -> Result<(), String> {
    let mem = memory_sweep(binary, tmp, n_points, false)?;
    // The same sweep naming only the contact force's fields (`fields` in the study): no track load.
    let bare = memory_sweep(binary, tmp, n_points, true)?;
    let label = format!("{n_points}-point sweep, 2 threads (binary)");
    let rss_mb = mem.rss_kib as f64 * 1024.0 / 1e6;
    r.derived("sweep_peak_rss", &format!("{label}: peak RSS"), rss_mb, "MB", "single run, wait4 ru_maxrss");
    // RUSAGE_CHILDREN is the largest of all our reaped children, the cargo build included: it
    // stands for the sweep only when it rose during the sweep.
    let children_how = if mem.rss_children_kib > mem.rss_children_before_kib {
        "getrusage, rose during the sweep: it is the sweep's"
    } else {
        "getrusage, max over all children (an earlier child, e.g. the cargo build, was larger)"
    };
    r.derived(
        "sweep_peak_rss_rusage_children",
        &format!("{label}: RUSAGE_CHILDREN ru_maxrss"),
        mem.rss_children_kib as f64 * 1024.0 / 1e6,
        "MB",
        children_how,
    );
    r.derived(
        "sweep_peak_rss_compute_phase",
        &format!("{label}: peak RSS before the outputs"),
        mem.compute_hwm_kib as f64 * 1024.0 / 1e6,
        "MB",
        "VmHWM while parts/ existed (solve + merge)",
    );
    r.derived("sweep_wall", &format!("{label}: wall"), mem.wall_s, "s", "single run");
    let pps = r.derived(
        "sweep_pps",
        &format!("{label}: points per second, every output"),
        n_points as f64 / mem.wall_s,
        "points/s",
        "points / wall",
    );
    r.derived("sweep_cpu", &format!("{label}: CPU time (user + system)"), mem.cpu_s, "s", "single run, rusage");
    let bare_pps = r.derived(
        "sweep_pps_without_loads",
        &format!("{label}: points per second, without the track loads (fields)"),
        n_points as f64 / bare.wall_s,
        "points/s",
        "points / wall",
    );
    r.derived(
        "sweep_cpu_without_loads",
        &format!("{label}: CPU time without the track loads"),
        bare.cpu_s,
        "s",
        "single run, rusage",
    );
    let cost = r.derived(
        "sweep_loads_cost",
        &format!("{label}: CPU with / without the track loads"),
        mem.cpu_s / bare.cpu_s,
        "x",
        "ratio of the two runs' CPU times (less sensitive to other processes than their walls)",
    );
    let note =
        if quick { Some(format!("--quick: measured on {n_points} points; the target is for 100 000")) } else { None };
    r.target("sweep_rss_mb", "100 000-point sweep peak RSS", rss_mb, "MB", "<", 300.0, note.clone());
    r.target(
        "sweep_pps",
        "100 000-point sweep at 2 threads, every output",
        pps,
        "points/s",
        ">=",
        2500.0,
        note.clone(),
    );
    let bare_note = Some(format!("without the loads: {bare_pps:.0} points/s"));
    r.target("sweep_loads_cost", "the track loads' cost in the sweep (CPU)", cost, "x", "<=", 1.15, bare_note);
    r.extra.insert(
        "memory_sweep".into(),
        json!({
            "points": n_points,
            "quick": quick,
            "grid": mem.grid,
            "command": mem.command,
            "child_stdout": mem.stdout,
            "without_loads": {"command": bare.command, "child_stdout": bare.stdout, "fields": BARE_FIELDS},
        }),
    );
    Ok(())
}

/// The summary fields of the sweep without the track loads: every field of the contact force.
const BARE_FIELDS: [&str; 8] = [
    "peak_force_n",
    "time_of_peak_s",
    "first_impact_peak_n",
    "max_force_n",
    "min_force_n",
    "loss_of_contact_s",
    "flat_passages",
    "dynamic_factor",
];

/// Part 5: the whole `wheelflat simulate` process on the paper case, fast and literal, run
/// alternately, each into its own folder: solve plus start-up, reading the case and writing
/// `history.parquet`, `summary.json` and `history.svg`.
fn simulate_process_section(r: &mut Report, binary: &Path, root: &Path, tmp: &Path) -> Result<(), String> {
    let fast_case = root.join("studies").join("paper-15ms-72mm.json");
    let text = std::fs::read_to_string(&fast_case).map_err(|e| format!("{}: {e}", fast_case.display()))?;
    let mut case: Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", fast_case.display()))?;
    case["solver_method"] = json!("literal");
    let literal_case = tmp.join("paper-15ms-72mm-literal.json");
    std::fs::write(&literal_case, case.to_string()).map_err(|e| format!("{}: {e}", literal_case.display()))?;
    let simulate = |case: &Path, out: &Path| -> Result<f64, String> {
        let t0 = Instant::now();
        let status = Command::new(binary)
            .arg("simulate")
            .arg(case)
            .arg("--out")
            .arg(out)
            .stdout(Stdio::null())
            .status()
            .map_err(|e| format!("{}: {e}", binary.display()))?;
        let wall = t0.elapsed().as_secs_f64();
        if !status.success() {
            return Err(format!("wheelflat simulate {} failed: {status}", case.display()));
        }
        Ok(wall)
    };
    let (mut fast, mut literal) = (Vec::new(), Vec::new());
    for rep in 0..REPS_PROCESS + 2 {
        let f = simulate(&fast_case, &tmp.join("simulate-fast"))?;
        let l = simulate(&literal_case, &tmp.join("simulate-literal"))?;
        if rep >= 2 {
            fast.push(f);
            literal.push(l);
        }
    }
    let f = r.timed("simulate_process_fast", "`wheelflat simulate` paper case, fast: whole process", &fast, 1e3, "ms");
    let l = r.timed(
        "simulate_process_literal",
        "`wheelflat simulate` paper case, literal: whole process",
        &literal,
        1e3,
        "ms",
    );
    let ratio = r.derived(
        "simulate_process_speedup",
        "`wheelflat simulate`: literal/fast, whole process",
        l / f,
        "x",
        "ratio of medians",
    );
    r.target(
        "simulate_process_speedup",
        "`wheelflat simulate`, fast vs literal (whole process)",
        ratio,
        "x",
        ">=",
        2.0,
        None,
    );
    Ok(())
}

/// Prints the table and writes `results/bench/bench.json`.
fn write_outputs(
    r: &Report,
    root: &Path,
    quick: bool,
    n_points: usize,
    date: &str,
    started: Instant,
    file: &str,
) -> Result<(), String> {
    // Output.
    print_table(r, quick, n_points, date);
    let json = to_json(r, quick, n_points, date, started.elapsed());
    let dir = root.join("results").join("bench");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join(file);
    let text = serde_json::to_string_pretty(&json).expect("json") + "\n";
    wheelflat_sweep::atomic::write_atomic(&path, text.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
    eprintln!("[bench] wrote {} ({:.0} s in all)", path.display(), started.elapsed().as_secs_f64());
    Ok(())
}

fn nproc() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// The release `wheelflat` binary next to this executable, rebuilt when cargo is at hand.
fn find_binary(r: &mut Report) -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate this executable: {e}"))?;
    let dir = exe.parent().ok_or("this executable has no folder")?.to_path_buf();
    let binary = dir.join(format!("wheelflat{}", std::env::consts::EXE_SUFFIX));
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let root = workspace_root();
    eprintln!("[bench] building the wheelflat binary: {cargo} build --release --locked -p wheelflat");
    let built = Command::new(&cargo)
        .args(["build", "--release", "--locked", "--quiet", "-p", "wheelflat"])
        .current_dir(&root)
        .stdin(Stdio::null())
        .status();
    let fresh = matches!(built, Ok(s) if s.success());
    if !binary.is_file() {
        return Err(format!(
            "{} is missing and `cargo build --release -p wheelflat` {}; build it, then run the benchmark again",
            binary.display(),
            match built {
                Ok(s) => format!("failed ({s})"),
                Err(e) => format!("could not start ({e})"),
            }
        ));
    }
    if !fresh {
        eprintln!(
            "[bench] warning: the build failed; using the existing {} (it may be older than the sources)",
            binary.display()
        );
    }
    r.extra.insert("binary".into(), json!({"path": binary.display().to_string(), "rebuilt": fresh}));
    Ok(binary)
}

struct MemoryRun {
    rss_kib: i64,
    rss_children_kib: i64,
    rss_children_before_kib: i64,
    /// VmHWM of the child at the last look while its `parts/` folder still existed.
    compute_hwm_kib: i64,
    wall_s: f64,
    cpu_s: f64,
    grid: Value,
    command: String,
    stdout: String,
}

/// The generated study: pad stiffness (10 tracks) × static load × speed (100), 0.5 s each.
fn memory_study(n_points: usize, bare: bool) -> (Value, Value) {
    let pads: Vec<f64> = (1..=10).map(|k| k as f64 * 1.0e8).collect();
    let speeds: Vec<f64> = (0..100).map(|k| 10.0 + 0.3 * k as f64).collect();
    let n_loads = n_points / (pads.len() * speeds.len());
    let loads: Vec<f64> = (0..n_loads).map(|k| 40_000.0 + k as f64 * (100_000.0 / n_loads as f64)).collect();
    let grid = json!({
        "pad_stiffness_n_m2": pads,
        "static_load_n": loads,
        "speed_m_s": speeds,
    });
    let mut study = json!({
        "name": format!("bench-memory-{n_points}"),
        "description": "wheelflat-bench: peak memory of a large sweep (pad stiffness x static load x speed, 0.5 s each)",
        "base": {"vehicle_model": "vehicle", "flat_shape": "rounded", "flat_length_m": 0.072, "flat_depth_m": 0.0006,
                 "duration_s": 0.5, "first_flat_time_s": 0.1},
        "grid": grid,
        "max_points": n_points,
    });
    if bare {
        study["name"] = json!(format!("bench-memory-{n_points}-without-loads"));
        study["fields"] = json!(BARE_FIELDS);
    }
    let summary = json!({
        "pad_stiffness_n_m2": {"from": pads[0], "to": pads[pads.len() - 1], "count": pads.len()},
        "static_load_n": {"from": loads[0], "to": loads[loads.len() - 1], "count": loads.len()},
        "speed_m_s": {"from": speeds[0], "to": speeds[speeds.len() - 1], "count": speeds.len()},
        "duration_s": 0.5,
    });
    (study, summary)
}

/// The last CPU this process may run on (CPU 0 is where the system's own work tends to land).
/// CPU affinity is Linux's (sched_getaffinity); elsewhere the bench runs without pinning.
#[cfg(target_os = "linux")]
fn last_allowed_cpu() -> usize {
    // SAFETY: cpu_set_t is plain data; sched_getaffinity only writes it.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    if unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) } == 0 {
        if let Some(cpu) = (0..libc::CPU_SETSIZE as usize).rev().find(|&c| unsafe { libc::CPU_ISSET(c, &set) }) {
            return cpu;
        }
    }
    0
}

/// Without Linux's CPU affinity there is no CPU to choose.
#[cfg(not(target_os = "linux"))]
fn last_allowed_cpu() -> usize {
    0
}

/// Confines the calling thread (and the threads it starts) to one CPU.
#[cfg(target_os = "linux")]
fn pin_to_cpu(cpu: usize) {
    // SAFETY: as above; sched_setaffinity only reads the set.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            eprintln!("[bench] warning: could not confine a thread to CPU {cpu}: {}", std::io::Error::last_os_error());
        }
    }
}

/// Without Linux's CPU affinity the "one core" run is not confined: it says so once.
#[cfg(not(target_os = "linux"))]
fn pin_to_cpu(_cpu: usize) {
    static SAID: std::sync::Once = std::sync::Once::new();
    SAID.call_once(|| eprintln!("[bench] note: CPU affinity is Linux-only; the one-core run is not pinned"));
}

/// The peak resident set so far of a live process (KiB), from /proc/PID/status.
fn vm_hwm_kib(pid: libc::pid_t) -> Option<i64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status.lines().find(|l| l.starts_with("VmHWM:"))?.split_whitespace().nth(1)?.parse().ok()
}

fn memory_sweep(binary: &Path, tmp: &Path, n_points: usize, bare: bool) -> Result<MemoryRun, String> {
    let (study, grid) = memory_study(n_points, bare);
    let n_points_label = if bare { format!("{n_points}-without-loads") } else { n_points.to_string() };
    let parsed = Study::from_json(study.clone()).map_err(|e| format!("the generated study: {e}"))?;
    assert_eq!(parsed.count(), n_points, "the generated grid has the asked size");
    let study_path = tmp.join(format!("bench-memory-{n_points_label}.json"));
    std::fs::write(&study_path, serde_json::to_string_pretty(&study).expect("json"))
        .map_err(|e| format!("{}: {e}", study_path.display()))?;
    let out = tmp.join(format!("bench-memory-{n_points_label}-out"));
    let _ = std::fs::remove_dir_all(&out);
    let stdout_path = tmp.join("memory-sweep.stdout");
    let stderr_path = tmp.join("memory-sweep.stderr");
    let file = |p: &Path| std::fs::File::create(p).map_err(|e| format!("{}: {e}", p.display()));
    let args = [
        "sweep".to_string(),
        study_path.display().to_string(),
        "--out".into(),
        out.display().to_string(),
        "--threads".into(),
        "2".into(),
        "--quiet".into(),
    ];
    let command = format!("{} {}", binary.display(), args.join(" "));
    eprintln!("[bench] memory sweep: {n_points_label} points: {command}");
    // SAFETY: rusage is plain data; zeroed is a valid value, and getrusage only writes it.
    let mut before: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut before) };
    let t0 = Instant::now();
    let child = Command::new(binary)
        .args(&args)
        .stdin(Stdio::null())
        .stdout(Stdio::from(file(&stdout_path)?))
        .stderr(Stdio::from(file(&stderr_path)?))
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", binary.display()))?;
    let pid = child.id() as libc::pid_t;
    let chunk = chunk_points(n_points);
    let mut status: libc::c_int = 0;
    // SAFETY: rusage is plain data; zeroed is a valid value.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let mut last_report = Instant::now();
    let mut compute_hwm_kib: i64 = 0;
    loop {
        // SAFETY: pid is our child, not yet reaped; status and usage are valid for writes.
        let got = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        if got == pid {
            break;
        }
        if got < 0 {
            return Err(format!("wait4 on the sweep: {}", std::io::Error::last_os_error()));
        }
        // The peak so far while the parts are there: the compute (and merge) phase's peak. The
        // rest of the run (the chart, the partitioned dataset) is the output phase.
        if out.join("parts").is_dir() {
            if let Some(kib) = vm_hwm_kib(pid) {
                compute_hwm_kib = compute_hwm_kib.max(kib);
            }
        }
        std::thread::sleep(Duration::from_millis(50));
        if last_report.elapsed() >= Duration::from_secs(10) {
            last_report = Instant::now();
            let parts = std::fs::read_dir(out.join("parts"))
                .map(|d| d.flatten().filter(|e| e.file_name().to_string_lossy().starts_with("part-")).count())
                .ok();
            match parts {
                Some(p) => eprintln!(
                    "[bench] memory sweep: {:.0} s, about {} of {n_points} points done",
                    t0.elapsed().as_secs_f64(),
                    (p * chunk).min(n_points)
                ),
                None => eprintln!("[bench] memory sweep: {:.0} s, writing the outputs", t0.elapsed().as_secs_f64()),
            }
        }
    }
    let wall_s = t0.elapsed().as_secs_f64();
    drop(child); // already reaped by wait4
    let stdout = std::fs::read_to_string(&stdout_path).unwrap_or_default();
    let stderr = std::fs::read_to_string(&stderr_path).unwrap_or_default();
    if !(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0) {
        return Err(format!("the memory sweep failed (wait status {status}): {}{}", stdout, stderr));
    }
    // SAFETY: as above.
    let mut children: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut children) };
    let _ = std::fs::remove_dir_all(&out);
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    eprintln!("[bench] memory sweep: done in {wall_s:.1} s, peak RSS {} KiB; {}", usage.ru_maxrss, stdout.trim());
    Ok(MemoryRun {
        rss_kib: usage.ru_maxrss,
        rss_children_kib: children.ru_maxrss,
        rss_children_before_kib: before.ru_maxrss,
        compute_hwm_kib,
        wall_s,
        cpu_s: tv(usage.ru_utime) + tv(usage.ru_stime),
        grid,
        command,
        stdout: stdout.trim().to_string(),
    })
}

// ---------------------------------------------------------------------------------------------
// Output.

fn fmt_value(v: f64) -> String {
    let a = v.abs();
    if !v.is_finite() {
        format!("{v}")
    } else if a >= 10_000.0 {
        format!("{v:.0}")
    } else if a >= 100.0 {
        format!("{v:.1}")
    } else if a >= 10.0 {
        format!("{v:.2}")
    } else if a >= 0.1 {
        format!("{v:.3}")
    } else {
        format!("{v:.4}")
    }
}

fn print_table(r: &Report, quick: bool, n_points: usize, date: &str) {
    println!(
        "wheelflat-bench: engine {}, {} CPU(s), {}, {}{}",
        wheelflat_core::VERSION,
        nproc(),
        cpu_model(),
        date,
        if quick { format!(", --quick ({n_points}-point memory sweep)") } else { String::new() }
    );
    println!();
    let w = r.figures.iter().map(|f| f.label.chars().count()).max().unwrap_or(10).max(11);
    println!("{:<w$}  {:>10}  {:<8}  how", "measurement", "value", "unit");
    println!("{}", "-".repeat(w + 40));
    for f in &r.figures {
        let spread = if f.samples.len() > 1 {
            format!(" (min {}, max {})", fmt_value(min(&f.samples)), fmt_value(max(&f.samples)))
        } else {
            String::new()
        };
        println!("{:<w$}  {:>10}  {:<8}  {}{}", f.label, fmt_value(f.value), f.unit, f.how, spread);
    }
    println!();
    let w = r.targets.iter().map(|t| t.label.chars().count()).max().unwrap_or(6).max(6);
    println!("{:<w$}  {:>10}  {:<8}  {:<10}  status", "target", "measured", "unit", "goal");
    println!("{}", "-".repeat(w + 46));
    for t in &r.targets {
        let goal = format!("{} {}", t.op, fmt_value(t.limit));
        let status = if t.met() { "met" } else { "MISSED" };
        let note = t.note.as_ref().map(|n| format!("  ({n})")).unwrap_or_default();
        println!("{:<w$}  {:>10}  {:<8}  {:<10}  {status}{note}", t.label, fmt_value(t.measured), t.unit, goal);
    }
    let busy = r.disturbed();
    if !busy.is_empty() {
        println!();
        let list: Vec<String> = busy.iter().map(|(k, c)| format!("{k} ({c:.2} cores)")).collect();
        println!(
            "warning: other processes used CPU during: {}; those figures may be inflated, rerun on an idle machine",
            list.join(", ")
        );
    }
}

fn to_json(r: &Report, quick: bool, n_points: usize, date: &str, elapsed: Duration) -> Value {
    let figures: Map<String, Value> = r
        .figures
        .iter()
        .map(|f| {
            (
                f.key.to_string(),
                json!({"label": f.label, "value": f.value, "unit": f.unit, "how": f.how, "samples": f.samples}),
            )
        })
        .collect();
    let targets: Map<String, Value> = r
        .targets
        .iter()
        .map(|t| {
            (
                t.key.to_string(),
                json!({
                    "label": t.label, "measured": t.measured, "unit": t.unit,
                    "target": format!("{} {}", t.op, t.limit), "op": t.op, "limit": t.limit,
                    "met": t.met(), "status": if t.met() { "met" } else { "missed" }, "note": t.note,
                }),
            )
        })
        .collect();
    json!({
        "benchmark": "wheelflat-bench",
        "engine_version": wheelflat_core::VERSION,
        "date_utc": date,
        "machine": {"nproc": nproc(), "cpu_model": cpu_model(), "os": std::env::consts::OS, "arch": std::env::consts::ARCH},
        "mode": {"quick": quick, "memory_sweep_points": n_points,
                 "repetitions": {"single_case_fast": REPS_FAST, "single_case_literal": REPS_LITERAL, "study": REPS_STUDY}},
        "figures": figures,
        "targets": targets,
        "details": r.extra,
        "load": r.load,
        "bench_wall_s": elapsed.as_secs_f64(),
    })
}
