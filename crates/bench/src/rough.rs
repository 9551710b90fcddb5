//! Part 8 of the bench: the cost of rail roughness (issue 23).
//!
//! - One run's cost with roughness against the same run without it: the paper case (15 m/s,
//!   1.5 s, fast) with and without `rail_roughness: "iso3095"`, each as a sweep runs a point:
//!   `Case::resolve` and `solve_summary` on a plan already cached for the speed (the run makes
//!   the rail's realisation when it first reads it). Rounds of three, [`REPS_PAIRED`] of them,
//!   timed in the thread's own CPU time (other sessions share the machine): the smooth run, a
//!   rough run on a new rail (a seed not seen before: its realisation made), and the same rough
//!   run again (its realisation found in the process's cache, as for a sweep's point that differs
//!   from another only in speed). The target (≤ 1.3×) is the median of the rounds' ratios of the
//!   new rail's run over the smooth one; the cached rail's ratio is beside it.
//! - A 1 000-run ensemble: the paper flat on the ISO 3095 rail, 50 seeds × 20 speeds (2-40 m/s),
//!   through `run_sweep` at 2 threads, once: wall time, CPU time and points per second.

use crate::Report;
use serde_json::json;
use std::hint::black_box;
use std::path::Path;
use wheelflat_core::case::RoughnessChoice;
use wheelflat_core::{Case, SolverMethod, SpeedPlan, TrackGreen};
use wheelflat_sweep::study::Study;

/// Rounds of a smooth and two rough runs.
const REPS_PAIRED: usize = 21;

/// The calling thread's CPU time (s).
pub(crate) fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid pointer to a timespec; CLOCK_THREAD_CPUTIME_ID is always available on Linux
    // and macOS.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

/// The process's CPU time, user + system, children not included (s).
pub(crate) fn process_cpu_s() -> f64 {
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: a valid pointer to a rusage.
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) };
    let tv = |t: libc::timeval| t.tv_sec as f64 + 1e-6 * t.tv_usec as f64;
    tv(ru.ru_utime) + tv(ru.ru_stime)
}

/// CPU seconds of `f`, on this thread.
fn cpu(f: impl FnOnce()) -> f64 {
    let t = thread_cpu_s();
    f();
    thread_cpu_s() - t
}

/// The paper case by the fast method, smooth (`None`) or on the ISO 3095 rail of a seed.
fn paper(seed: Option<u64>) -> Case {
    Case {
        solver_method: SolverMethod::Fast,
        rail_roughness: if seed.is_some() { RoughnessChoice::Iso3095 } else { RoughnessChoice::None },
        roughness_seed: seed.unwrap_or(0),
        ..Case::default()
    }
}

/// One point as a sweep runs it on a cached plan: the case resolved, then its summary (which
/// makes the rail's realisation, unless the process has it already).
fn one_run(case: &Case, plan: &SpeedPlan) -> f64 {
    let (problem, method) = case.resolve().expect("the paper case is valid");
    wheelflat_core::solve_summary(&problem, &method, plan).expect("the paper case solves").peak_force_n
}

/// Seeds no other part of the bench uses: each rough run of a new rail makes its realisation.
const FIRST_SEED: u64 = 1 << 40;

/// The parts' CPU times (ms, medians of `n`): `resolve`, making a realisation, and the summary
/// on a cached plan, smooth and rough; for a profiler (`--profile-rough N`).
pub fn profile_rough(n: usize) {
    let (problem, method) = paper(None).resolve().expect("the paper case is valid");
    let green = TrackGreen::new(problem.track(), method.green_max_frequency_hz(), method.green_frequency_step_hz());
    let plan = SpeedPlan::from_green(&green, &problem, &method).expect("a plan");
    let mut seed = FIRST_SEED;
    for rough in [false, true] {
        let case = paper(rough.then_some(0));
        let (p, m) = case.resolve().unwrap();
        let s = wheelflat_core::solve_planned(&p, &m, &plan).unwrap();
        let resolve: Vec<f64> = (0..n)
            .map(|_| {
                cpu(|| {
                    black_box(case.resolve().unwrap());
                })
            })
            .collect();
        // A new rail each time: the realisation made, not found.
        let realise: Vec<f64> = (0..if rough { n } else { 0 })
            .map(|_| {
                seed += 1;
                let (p, _) = paper(Some(seed)).resolve().unwrap();
                cpu(|| {
                    black_box(p.excitation().rail().roughness().map(|r| r.grid()[0]));
                })
            })
            .collect();
        let run: Vec<f64> = (0..n)
            .map(|_| {
                cpu(|| {
                    black_box(wheelflat_core::solve_summary(&p, &m, &plan).unwrap());
                })
            })
            .collect();
        let ms = |v: &[f64]| 1e3 * crate::median(v);
        println!(
            "{}: resolve {:.3} ms, a new realisation {:.3} ms, solve_summary on a cached plan {:.3} ms (its rail made); {} contact solves; peak {:.3} kN",
            if rough { "iso3095" } else { "smooth " },
            ms(&resolve),
            if rough { ms(&realise) } else { 0.0 },
            ms(&run),
            s.solved_steps,
            s.summary.peak_force_n / 1e3
        );
    }
}

/// The rough/smooth ratio of one run and the 1 000-run ensemble at 2 threads (the second pool).
pub fn bench_rough(r: &mut Report, pools: &[(&str, rayon::ThreadPool)], tmp: &Path) -> Result<(), String> {
    let smooth = paper(None);
    let (problem, method) = smooth.resolve().map_err(|e| format!("the paper case: {e}"))?;
    let green = TrackGreen::new(problem.track(), method.green_max_frequency_hz(), method.green_frequency_step_hz());
    let plan = SpeedPlan::from_green(&green, &problem, &method).map_err(|e| format!("the paper case's plan: {e}"))?;
    // Rounds of three: smooth, a new rail (its realisation made in the run), the same rail again
    // (found in the process's cache, as a sweep's point at another speed below the band limit).
    let (mut t_smooth, mut t_new, mut t_again) = (Vec::new(), Vec::new(), Vec::new());
    for rep in 0..REPS_PAIRED + 1 {
        let rough = paper(Some(FIRST_SEED + rep as u64));
        let a = cpu(|| {
            black_box(one_run(&smooth, &plan));
        });
        let b = cpu(|| {
            black_box(one_run(&rough, &plan));
        });
        let c = cpu(|| {
            black_box(one_run(&rough, &plan));
        });
        if rep >= 1 {
            t_smooth.push(a);
            t_new.push(b);
            t_again.push(c);
        }
    }
    let label = "paper case (15 m/s, 1.5 s), fast, on a cached plan: resolve + solve_summary, thread CPU";
    let ms_smooth = r.timed("rough_run_smooth", &format!("{label}: smooth rail"), &t_smooth, 1e3, "ms");
    let ms_new = r.timed("rough_run_new_rail", &format!("{label}: ISO 3095 rail, a new seed"), &t_new, 1e3, "ms");
    let ms_again = r.timed(
        "rough_run_cached_rail",
        &format!("{label}: ISO 3095 rail, its realisation already made"),
        &t_again,
        1e3,
        "ms",
    );
    let ratio = |t: &[f64]| -> Vec<f64> { t.iter().zip(&t_smooth).map(|(a, b)| a / b).collect() };
    let new_ratio =
        r.timed("rough_cost_ratio", "one run: rough (a new rail) / smooth, round by round", &ratio(&t_new), 1.0, "x");
    let again_ratio = r.timed(
        "rough_cost_ratio_cached_rail",
        "one run: rough (its rail already made) / smooth, round by round",
        &ratio(&t_again),
        1.0,
        "x",
    );
    eprintln!(
        "[bench] one paper-case run, CPU: smooth {ms_smooth:.2} ms, a new rough rail {ms_new:.2} ms ({new_ratio:.2}x), that rail again {ms_again:.2} ms ({again_ratio:.2}x)"
    );
    r.target(
        "rough_cost_ratio",
        "a run with roughness (a new rail) / one without",
        new_ratio,
        "x",
        "<=",
        1.3,
        Some(format!(
            "median of {REPS_PAIRED} rounds' ratios of thread CPU time; with the rail's realisation already made: {again_ratio:.2}x"
        )),
    );

    let study = ensemble_study()?;
    let points = study.count();
    let (threads, pool) = &pools[1];
    let cpu0 = process_cpu_s();
    let (report, wall) = crate::timed_sweep(&study, "rough-ensemble", pool, &tmp.join("rough-ensemble"))?;
    let cpu_s = process_cpu_s() - cpu0;
    if report.failures > 0 {
        return Err(format!("the roughness ensemble: {} points failed", report.failures));
    }
    let label = format!("roughness ensemble ({points} runs: 50 seeds x 20 speeds, paper flat, ISO 3095), {threads}");
    r.timed("rough_ensemble_wall_2t", &format!("{label}: wall"), &[wall], 1.0, "s");
    r.derived("rough_ensemble_cpu_2t", &format!("{label}: CPU (user + system)"), cpu_s, "s", "single run");
    r.derived(
        "rough_ensemble_points_per_s_2t",
        &format!("{label}: points per second"),
        points as f64 / wall,
        "points/s",
        "points / wall",
    );
    eprintln!("[bench] roughness ensemble: {points} points, {threads}: {wall:.2} s wall, {cpu_s:.2} s CPU");
    r.extra.insert("rough_ensemble".into(), json!({"points": points, "speeds": 20, "seeds": 50}));
    Ok(())
}

/// 50 seeds × 20 speeds of the paper flat on the ISO 3095 limit rail (every output), the speed the
/// fastest axis: a seed's points follow each other, and those that keep every line (2-34 m/s at
/// the defaults) share its realisation.
fn ensemble_study() -> Result<Study, String> {
    let text = json!({
        "name": "rough-ensemble",
        "description": "the bench's roughness ensemble: the paper's flat on the ISO 3095 rail, 50 seeds x 20 speeds",
        "base": {"flat_shape": "rounded", "flat_length_m": 0.072, "flat_depth_m": 0.0006, "rail_roughness": "iso3095"},
        "grid": {
            "roughness_seed": {"start": 0, "stop": 49, "step": 1},
            "speed_m_s": {"start": 2, "stop": 40, "step": 2}
        }
    })
    .to_string();
    Study::from_json_str(&text).map_err(|e| format!("the roughness ensemble: {e}"))
}
