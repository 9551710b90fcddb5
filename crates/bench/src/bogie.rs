//! The bench's bogie part (issue 22): the bogie paper case (`Case::default()` with
//! `vehicle_model: "bogie"`, the flat on the leading wheel) by the fast method on a cached,
//! prepared plan (as every run of a sweep after a speed's first), against the one-wheel paper case
//! on its own, run alternately ([`REPS_BOGIE_PAIRED`] pairs after a warm-up); the target is the
//! median of the pairs' ratios: at most 2× on the continuous foundation, 2.5× on sleepers. Both
//! the whole history (`solve_planned`) and the summary alone (`solve_summary`, a sweep's run).
//!
//! On sleepers the same pairs run once the case accepts a bogie there; until then the line says
//! it is skipped and why (the case's own refusal), and no target is recorded.
//!
//! `--profile-bogie [N]` runs only the bogie's runs, for a profiler.

use crate::{median, time_reps, Report};
use serde_json::json;
use std::hint::black_box;
use std::time::Instant;
use wheelflat_core::{Case, Method, Problem, SolverMethod, SpeedPlan, SupportModel, TrackGreen, VehicleModel};

/// Pairs of alternating runs, bogie and one wheel, per support.
const REPS_BOGIE_PAIRED: usize = 15;

/// The bogie part: the bogie against the one wheel on the continuous foundation and on sleepers.
pub(crate) fn bench_bogie(r: &mut Report) -> Result<(), String> {
    for (support, name, limit) in
        [(SupportModel::Continuous, "continuous", 2.0), (SupportModel::Discrete, "discrete", 2.5)]
    {
        let case = Case { support, ..Case::default() };
        let bogie_case = Case { vehicle_model: VehicleModel::Bogie, solver_method: SolverMethod::Fast, ..case.clone() };
        if let Err(e) = bogie_case.resolve() {
            eprintln!("[bench] bogie on {name} support: skipped ({e})");
            r.extra.insert(format!("bogie_{name}"), json!({"skipped": e.to_string()}));
            continue;
        }
        let (bogie, bogie_method, bogie_plan) = planned(VehicleModel::Bogie, case.clone());
        let (one, one_method, one_plan) = planned(VehicleModel::Vehicle, case);
        let check = wheelflat_core::solve_planned(&bogie, &bogie_method, &bogie_plan)
            .map_err(|e| format!("the bogie paper case ({name}) fails: {e}"))?;
        let one_check = wheelflat_core::solve_planned(&one, &one_method, &one_plan)
            .map_err(|e| format!("the paper case ({name}) fails: {e}"))?;
        r.extra.insert(
            format!("bogie_{name}"),
            json!({
                "peak_force_n": check.summary.peak_force_n,
                "other_wheel_peak_force_n": check.summary.other_wheel_peak_force_n,
                "contact_solves": check.solved_steps,
                "one_wheel_peak_force_n": one_check.summary.peak_force_n,
                "one_wheel_contact_solves": one_check.solved_steps,
            }),
        );
        for (what, summary_only) in [("solve_planned", false), ("solve_summary", true)] {
            let run = |p: &Problem, m: &Method, plan: &SpeedPlan| {
                let t = Instant::now();
                if summary_only {
                    black_box(wheelflat_core::solve_summary(p, m, plan).unwrap());
                } else {
                    black_box(wheelflat_core::solve_planned(p, m, plan).unwrap());
                }
                t.elapsed().as_secs_f64()
            };
            let (mut t_bogie, mut t_one) = (Vec::new(), Vec::new());
            for rep in 0..REPS_BOGIE_PAIRED + 1 {
                let (b, o) = (run(&bogie, &bogie_method, &bogie_plan), run(&one, &one_method, &one_plan));
                if rep > 0 {
                    t_bogie.push(b);
                    t_one.push(o);
                }
            }
            let pairs: Vec<f64> = t_bogie.iter().zip(&t_one).map(|(b, o)| b / o).collect();
            let key = |k: &str| format!("bogie_{name}_{what}_{k}");
            let b = r.timed(
                &key("bogie"),
                &format!("bogie paper case, {name}, fast, cached plan: {what}"),
                &t_bogie,
                1e3,
                "ms",
            );
            let o = r.timed(
                &key("one_wheel"),
                &format!("one-wheel paper case, {name}, fast, cached plan: {what}"),
                &t_one,
                1e3,
                "ms",
            );
            let ratio =
                r.timed(&key("ratio"), &format!("bogie / one wheel, {name}, {what}, pair by pair"), &pairs, 1.0, "x");
            eprintln!(
                "[bench] bogie, {name}, {what}: {b:.2} ms against one wheel {o:.2} ms, {ratio:.2}x (pairs' median)"
            );
            if !summary_only {
                let note = Some(format!(
                    "median of {} alternating pairs' ratios; {} contact solves against {}",
                    pairs.len(),
                    check.solved_steps,
                    one_check.solved_steps
                ));
                r.target(
                    &format!("bogie_{name}_ratio"),
                    &format!("bogie / one wheel, {name}, fast (cached plan)"),
                    ratio,
                    "x",
                    "<=",
                    limit,
                    note,
                );
            }
        }
    }
    Ok(())
}

/// The paper case with a bogie (or without), by the fast method, and its prepared plan.
fn planned(vehicle_model: VehicleModel, case: Case) -> (Problem, Method, SpeedPlan) {
    let case = Case { vehicle_model, solver_method: SolverMethod::Fast, ..case };
    let (problem, method) = case.resolve().expect("the paper case is valid");
    let green = TrackGreen::new(problem.track(), method.green_max_frequency_hz(), method.green_frequency_step_hz());
    let plan = SpeedPlan::from_green(&green, &problem, &method).expect("a plan for the paper case");
    plan.prepare(&method);
    (problem, method, plan)
}

/// Only the bogie paper case on a cached plan, N times, on `support`: the profiler's workload.
pub(crate) fn profile_bogie(n: usize, support: SupportModel) {
    let case = Case { support, ..Case::default() };
    let (problem, method, plan) = planned(VehicleModel::Bogie, case.clone());
    // With WHEELFLAT_BENCH_SUMMARY set, summary runs (`solve_summary`, a sweep's) instead.
    let summary_only = std::env::var_os("WHEELFLAT_BENCH_SUMMARY").is_some();
    let times = time_reps(n, 1, || {
        if summary_only {
            black_box(wheelflat_core::solve_summary(&problem, &method, &plan).unwrap());
        } else {
            black_box(wheelflat_core::solve_planned(&problem, &method, &plan).unwrap());
        }
    });
    let s = wheelflat_core::solve_planned(&problem, &method, &plan).unwrap();
    let (one, one_method, one_plan) = planned(VehicleModel::Vehicle, case);
    let t0 = Instant::now();
    black_box(wheelflat_core::solve_planned(&one, &one_method, &one_plan).unwrap());
    println!(
        "bogie paper case, fast, cached plan, {n} runs: median {:.3} ms; peak {:.2} kN, other wheel {:.2} kN, {} contact solves (one wheel, once: {:.3} ms)",
        1e3 * median(&times),
        s.summary.peak_force_n / 1e3,
        s.summary.other_wheel_peak_force_n / 1e3,
        s.solved_steps,
        1e3 * t0.elapsed().as_secs_f64()
    );
    let o = wheelflat_core::solve_planned(&one, &one_method, &one_plan).unwrap();
    println!("one wheel: {} contact solves, peak {:.2} kN", o.solved_steps, o.summary.peak_force_n / 1e3);
    if summary_only {
        black_box(wheelflat_core::solve_summary(&one, &one_method, &one_plan).unwrap());
    }
    if std::env::var_os("WHEELFLAT_BENCH_FITS").is_some() {
        cross_fits(&problem, &method);
    }
}

/// The cross kernels' fits at several heads (a diagnostic).
fn cross_fits(problem: &Problem, method: &Method) {
    use wheelflat_core::solver::track_fast::{FastTrack, FitSettings};
    let green = TrackGreen::new(problem.track(), method.green_max_frequency_hz(), method.green_frequency_step_hz());
    let (v, dt, horizon) = (problem.speed_m_s(), method.time_step_s(), method.green_horizon_s());
    for offset in [3.0, -3.0, 0.0] {
        let mut k =
            green.moving_at_offset(&[wheelflat_core::Response::RailDisplacement], v, dt, horizon, offset).remove(0);
        let sum: f64 = k.samples.iter().sum();
        let sign = if sum < 0.0 { -1.0 } else { 1.0 };
        k.samples.iter_mut().for_each(|h| *h *= sign);
        let first: Vec<String> = k.samples.iter().take(4).map(|x| format!("{x:.3e}")).collect();
        println!("offset {offset} m: sign {sign}, taps sum {sum:.4e}, first samples {first:?}");
        for head in [8, 16, 32, 64, 128] {
            let settings = FitSettings { head, longest_head: head, ..FitSettings::for_track(problem.track()) };
            let t = FastTrack::with_settings(&k, &settings);
            println!("  head {head}: {:?}", t.fit());
        }
    }
}
