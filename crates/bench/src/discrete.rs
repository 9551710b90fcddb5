//! Part 7 of the bench: the rail on discrete sleepers (issue 14), what each cost is and what
//! bounds it.
//!
//! - The track's part: the sleepers' force kernels (`SleeperKernels::new`), once per track, Δt and
//!   horizon: bounded by frequencies × positions × tabulated sleepers × lags; and for the fast
//!   method their exponential fits (`SleeperFits::new`): one SVD of every row's stacked Hankel
//!   matrix, then least squares per row for each term count tried.
//! - A new speed: the displacement and moment kernels over a bay (`DiscretePlan::with_sleepers`):
//!   bounded by frequencies × positions × lags, twice.
//! - The paper case on a cached plan (`solve_planned`, as a sweep runs every offset of a speed),
//!   against the continuous paper case's whole solve run beside it in each round (target ≤ 10×),
//!   and whole from scratch (`solve`). The literal method is bounded by its time-variant sums,
//!   steps × lags per kernel row (the displacement's in the loop, then the moment's and four
//!   sleepers' rail-seat and ballast forces); the fast method by the direct heads and the FFT
//!   blocks of the displacement and the moment, and the sleepers' heads and recursions. Both run
//!   alternately on the same plan (the pairs' ratio).
//! - `studies/track-models.json` (both rails × both supports) at 2 threads, once.

use crate::{time_reps, Report};
use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;
use wheelflat_core::solver::track_discrete::{DiscretePlan, SleeperFits, SleeperKernels};
use wheelflat_core::{Case, SpeedPlan, SupportModel};

/// Repetitions of the discrete tabulations and solves (each 0.1-1 s).
const REPS_DISCRETE: usize = 5;

/// Pairs of the discrete paper case on a cached plan, fast and literal alternately.
const REPS_DISCRETE_PAIRED: usize = 9;

/// Records a timing and says it at once (these take seconds).
fn timed(r: &mut Report, key: &str, label: &str, samples: &[f64]) -> f64 {
    let ms = r.timed(key, label, samples, 1e3, "ms");
    eprintln!("[bench] {label}: {ms:.1} ms");
    ms
}

/// Times the discrete paper case's parts against `continuous_ms`, the continuous paper case's whole
/// fast solve, and the track-models study at 2 threads (the second pool).
pub fn bench_discrete(
    r: &mut Report,
    continuous_ms: f64,
    pools: &[(&str, rayon::ThreadPool)],
    root: &Path,
    tmp: &Path,
    _quick: bool,
) -> Result<(), String> {
    let case = Case { support: SupportModel::Discrete, ..Case::default() };
    let (problem, method) = case.resolve().map_err(|e| format!("the discrete paper case: {e}"))?;
    let track = problem.track();
    let (f_max, df) = (method.green_max_frequency_hz(), method.green_frequency_step_hz());
    let t = time_reps(REPS_DISCRETE, 0, || {
        black_box(SleeperKernels::for_run(track, &method).unwrap());
    });
    timed(
        r,
        "discrete_track_sleeper_kernels",
        "discrete track's part: SleeperKernels::new (10 sleepers x 24 positions)",
        &t,
    );
    let kernels = Arc::new(
        SleeperKernels::for_run(track, &method)
            .map_err(|e| format!("the discrete paper case's sleeper kernels: {e}"))?,
    );
    let t = time_reps(REPS_DISCRETE.min(3), 0, || {
        black_box(SleeperFits::new(&kernels).unwrap());
    });
    timed(
        r,
        "discrete_track_sleeper_fits",
        "discrete track's part, fast method: SleeperFits::new (the sleeper kernels' exponential fits)",
        &t,
    );
    let fits = kernels.fits().map_err(|e| format!("the discrete paper case's sleeper fits: {e}"))?;
    eprintln!(
        "[bench] the sleeper fits: head {} lags, {} and {} terms (rail seat, ballast), bounds {:.1e} and {:.1e}",
        fits.head,
        fits.rail_seat.report.terms,
        fits.ballast.report.terms,
        fits.rail_seat.report.error_bound,
        fits.ballast.report.error_bound
    );
    let mut k = 0;
    let t = time_reps(REPS_DISCRETE, 0, || {
        k += 1; // never the same speed twice
        let v = problem.speed_m_s() + 0.0173 * k as f64;
        black_box(DiscretePlan::with_sleepers(track, v, f_max, df, kernels.clone()).unwrap());
    });
    timed(
        r,
        "discrete_new_speed",
        "discrete track, new speed: DiscretePlan::with_sleepers (displacement + moment, 24 positions)",
        &t,
    );
    let green = wheelflat_core::TrackGreen::new(track, f_max, df);
    let plan = SpeedPlan::from_parts(&green, Some(kernels), &problem, &method)
        .map_err(|e| format!("the discrete paper case's plan: {e}"))?;
    // The fast and the literal method on the same plan (it serves both on sleepers), alternately
    // after a warm-up of each: a change in the machine's load falls on both runs of a pair.
    // The continuous paper case's whole fast solve runs in each round too, for the target's ratio.
    let literal = method.with_solver(wheelflat_core::SolverMethod::Literal);
    let (continuous, continuous_method) =
        Case::default().resolve().map_err(|e| format!("the continuous paper case: {e}"))?;
    let (mut t_fast, mut t_literal, mut t_continuous) = (Vec::new(), Vec::new(), Vec::new());
    for rep in 0..REPS_DISCRETE_PAIRED + 1 {
        for (m, samples) in [(&method, &mut t_fast), (&literal, &mut t_literal)] {
            let t = Instant::now();
            black_box(wheelflat_core::solve_planned(&problem, m, &plan).unwrap());
            if rep >= 1 {
                samples.push(t.elapsed().as_secs_f64());
            }
        }
        let t = Instant::now();
        black_box(wheelflat_core::solve(&continuous, &continuous_method).unwrap());
        if rep >= 1 {
            t_continuous.push(t.elapsed().as_secs_f64());
        }
    }
    let planned_ms = timed(
        r,
        "discrete_paper_case_solve_planned",
        "discrete paper case, fast: solve_planned (plan cached, as a sweep over offsets)",
        &t_fast,
    );
    timed(
        r,
        "discrete_paper_case_solve_planned_literal",
        "discrete paper case, literal: solve_planned (the same plan, alternating with the fast one)",
        &t_literal,
    );
    let pairs: Vec<f64> = t_fast.iter().zip(&t_literal).map(|(f, l)| f / l).collect();
    let ratio = r.timed(
        "discrete_paper_case_fast_over_literal",
        "discrete paper case on a cached plan: fast / literal, pair by pair",
        &pairs,
        1.0,
        "x",
    );
    eprintln!("[bench] discrete paper case on a cached plan: fast / literal {ratio:.3} (median of the pairs)");
    let t = time_reps(REPS_DISCRETE.min(3), 0, || {
        black_box(wheelflat_core::solve(&problem, &method).unwrap());
    });
    timed(r, "discrete_paper_case_solve", "discrete paper case, fast: solve (whole, from scratch)", &t);
    // A one-off run pays for the fits: against the literal method's whole solve.
    let t = time_reps(REPS_DISCRETE.min(3), 0, || {
        black_box(wheelflat_core::solve(&problem, &literal).unwrap());
    });
    timed(r, "discrete_paper_case_solve_literal", "discrete paper case, literal: solve (whole, from scratch)", &t);
    // Each round's discrete run over the continuous one beside it: a change in the machine's load
    // falls on both.
    let mut rounds: Vec<f64> = t_fast.iter().zip(&t_continuous).map(|(d, c)| d / c).collect();
    rounds.sort_by(f64::total_cmp);
    let ratio = rounds[rounds.len() / 2];
    let note = Some(format!(
        "the median over {} rounds of the discrete fast run on a cached plan ({planned_ms:.1} ms at best) over the continuous paper case's whole fast solve beside it ({:.2} ms at best; {continuous_ms:.2} ms in the paper-case part)",
        rounds.len(),
        t_continuous.iter().fold(f64::INFINITY, |m, &x| m.min(x)) * 1e3
    ));
    r.target(
        "discrete_paper_case_ratio",
        "discrete on a cached plan / continuous paper case",
        ratio,
        "x",
        "<=",
        10.0,
        note,
    );

    let study = crate::bundled_study(root, "track-models")?;
    // Once, at 2 threads (the figure; the whole study takes minutes).
    let (threads, pool) = &pools[1];
    let (report, wall) = crate::timed_sweep(&study, "track-models", pool, &tmp.join("track-models"))?;
    eprintln!("[bench] track-models: {threads}: {wall:.1} s ({} points)", report.points);
    r.timed("track_models_2_threads", &format!("studies/track-models.json (316 points), {threads}"), &[wall], 1.0, "s");
    Ok(())
}
