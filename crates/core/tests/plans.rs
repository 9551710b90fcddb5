//! A speed plan carries what it was made for ([`PlanKey`]) and is refused, with
//! [`Error::PlanMismatch`] naming what differs and both values, by a run with another speed, time
//! step, horizon, frequency grid or track; the plan that matches gives `solve`'s bits.

use wheelflat_core::{solve, solve_planned, solve_summary, Case, Error, Method, PlanKey, Problem, Solution, SpeedPlan};
use wheelflat_core::{Summary, TrackGreen};

fn resolve(json: &str) -> (Problem, Method) {
    Case::from_json_str(json).expect("valid case").resolve().unwrap_or_else(|e| panic!("{json}: {e}"))
}

fn plan(problem: &Problem, method: &Method) -> SpeedPlan {
    let green = TrackGreen::new(problem.track(), method.green_max_frequency_hz(), method.green_frequency_step_hz());
    SpeedPlan::from_green(&green, problem, method).expect("plan")
}

fn mismatch(field: &str, plan: &str, run: &str) -> Error {
    Error::PlanMismatch { field: field.into(), plan: plan.into(), run: run.into() }
}

/// Every history column and the summary, bit for bit.
fn bits(s: &Solution) -> Vec<u64> {
    let columns = s.history.columns().into_iter().flat_map(|(_, c)| c.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    columns.chain(s.summary.values().map(f64::to_bits)).chain([s.solved_steps as u64]).collect()
}

fn summary_bits(s: &Summary) -> Vec<u64> {
    s.values().map(f64::to_bits).to_vec()
}

const SHORT: &str = r#""duration_s": 0.2"#;

/// On the continuous foundation, for both methods: another speed and another Δt are refused; the
/// plan made for the run gives `solve`'s bits, whole and summary alone.
#[test]
fn a_plan_for_another_speed_or_time_step_is_refused_on_the_continuous_track() {
    for solver in ["fast", "literal"] {
        let (problem, method) = resolve(&format!(r#"{{"speed_m_s": 20, "solver_method": "{solver}", {SHORT}}}"#));
        let plan = plan(&problem, &method);
        assert_eq!(plan.key(), &PlanKey::for_run(&problem, &method));
        assert_eq!(plan.key().speed_m_s(), 20.0);
        assert_eq!(plan.key().time_step_s(), 4e-5);

        let (faster, m) = resolve(&format!(r#"{{"speed_m_s": 25, "solver_method": "{solver}", {SHORT}}}"#));
        assert_eq!(solve_planned(&faster, &m, &plan).unwrap_err(), mismatch("speed_m_s", "20.0", "25.0"));
        assert_eq!(solve_summary(&faster, &m, &plan).unwrap_err(), mismatch("speed_m_s", "20.0", "25.0"));

        let finer = format!(r#"{{"speed_m_s": 20, "time_step_s": 2e-5, "solver_method": "{solver}", {SHORT}}}"#);
        let (p, finer) = resolve(&finer);
        assert_eq!(solve_planned(&p, &finer, &plan).unwrap_err(), mismatch("time_step_s", "0.00004", "0.00002"));

        let longer = format!(r#"{{"speed_m_s": 20, "green_horizon_s": 0.08, "solver_method": "{solver}", {SHORT}}}"#);
        let (p, longer) = resolve(&longer);
        assert_eq!(solve_planned(&p, &longer, &plan).unwrap_err(), mismatch("green_horizon_s", "0.06", "0.08"));

        let (stiffer, m) = resolve(&format!(
            r#"{{"speed_m_s": 20, "pad_stiffness_n_m2": 5e8, "solver_method": "{solver}", {SHORT}}}"#
        ));
        let e = solve_planned(&stiffer, &m, &plan).unwrap_err();
        assert!(matches!(&e, Error::PlanMismatch { field, .. } if field == "track"), "{e}");
        assert!(
            e.to_string().contains("pad_stiffness_n_m2: 400000000.0") && e.to_string().contains("500000000.0"),
            "{e}"
        );

        // The matching plan: solve's bits (solve makes the same plan on the way).
        let planned = solve_planned(&problem, &method, &plan).unwrap();
        assert_eq!(bits(&planned), bits(&solve(&problem, &method).unwrap()));
        assert_eq!(summary_bits(&solve_summary(&problem, &method, &plan).unwrap()), summary_bits(&planned.summary));
    }
}

/// On sleepers, where the kernels are for the plan's speed and the forces' placement follows the
/// run's: another speed or Δt is refused. One plan serves every sleeper offset (its track is keyed
/// at offset 0), with `solve`'s bits at each.
#[test]
fn a_plan_for_another_speed_or_time_step_is_refused_on_sleepers() {
    let sleepers = r#""support": "discrete", "first_flat_time_s": 0.01, "duration_s": 0.05"#;
    let (problem, method) = resolve(&format!(r#"{{"speed_m_s": 20, {sleepers}}}"#));
    let plan = plan(&problem, &method);
    assert!(plan.discrete().is_some());
    assert_eq!(plan.key(), &PlanKey::for_run(&problem, &method));

    let (faster, m) = resolve(&format!(r#"{{"speed_m_s": 20.5, {sleepers}}}"#));
    assert_eq!(solve_planned(&faster, &m, &plan).unwrap_err(), mismatch("speed_m_s", "20.0", "20.5"));
    let (p, finer) = resolve(&format!(r#"{{"speed_m_s": 20, "time_step_s": 3e-5, {sleepers}}}"#));
    assert_eq!(solve_summary(&p, &finer, &plan).unwrap_err(), mismatch("time_step_s", "0.00004", "0.00003"));
    let (p, m) = resolve(&format!(r#"{{"speed_m_s": 20, "sleeper_spacing_m": 0.65, {sleepers}}}"#));
    let e = solve_planned(&p, &m, &plan).unwrap_err();
    assert!(matches!(&e, Error::PlanMismatch { field, .. } if field == "track"), "{e}");
    // A continuous track is another track.
    let (p, m) = resolve(r#"{"speed_m_s": 20, "first_flat_time_s": 0.01, "duration_s": 0.05}"#);
    assert!(matches!(solve_planned(&p, &m, &plan), Err(Error::PlanMismatch { .. })));

    for offset in [0.0, 0.3] {
        let (p, m) = resolve(&format!(r#"{{"speed_m_s": 20, "sleeper_offset_m": {offset}, {sleepers}}}"#));
        let planned = solve_planned(&p, &m, &plan).unwrap();
        assert_eq!(bits(&planned), bits(&solve(&p, &m).unwrap()), "offset {offset} m");
    }
}

/// A plan around a moving Green's function sampled at another Δt than the run's is not made; the
/// one sampled for the run gives `solve_moving`'s bits.
#[test]
fn a_moving_green_function_of_another_time_step_makes_no_plan() {
    let (problem, method) = resolve(&format!("{{{SHORT}}}"));
    let green = TrackGreen::new(problem.track(), method.green_max_frequency_hz(), method.green_frequency_step_hz());
    let (v, horizon) = (problem.speed_m_s(), method.green_horizon_s());
    let coarse = green.moving(v, 5e-5, horizon);
    assert_eq!(
        SpeedPlan::for_run(&problem, &method, coarse).unwrap_err(),
        mismatch("time_step_s", "0.00005", "0.00004")
    );
    let moving = green.moving(v, method.time_step_s(), horizon);
    let plan = SpeedPlan::for_run(&problem, &method, moving.clone()).unwrap();
    let planned = solve_planned(&problem, &method, &plan).unwrap();
    assert_eq!(bits(&planned), bits(&wheelflat_core::solve_moving(&problem, &method, &moving).unwrap()));
}

/// A moving Green's function over another horizon than the run's makes no plan, and neither does
/// one for a track on sleepers, whose kernels vary over a bay (`solve_moving` would otherwise run
/// the continuous model on it without a word).
#[test]
fn a_moving_green_function_of_another_horizon_or_for_sleepers_makes_no_plan() {
    let (problem, method) = resolve(&format!("{{{SHORT}}}"));
    let green = TrackGreen::new(problem.track(), method.green_max_frequency_hz(), method.green_frequency_step_hz());
    let (v, dt) = (problem.speed_m_s(), method.time_step_s());
    let short = green.moving(v, dt, 0.03);
    match SpeedPlan::for_run(&problem, &method, short).unwrap_err() {
        Error::PlanMismatch { field, run, .. } => {
            assert_eq!((field.as_str(), run.as_str()), ("green_horizon_s", "0.06"))
        }
        other => panic!("{other}"),
    }
    let (on_sleepers, m) = resolve(&format!(r#"{{{SHORT}, "support": "discrete"}}"#));
    let moving = green.moving(v, dt, m.green_horizon_s());
    match SpeedPlan::for_run(&on_sleepers, &m, moving.clone()).unwrap_err() {
        Error::PlanMismatch { field, .. } => assert_eq!(field, "support"),
        other => panic!("{other}"),
    }
    assert!(matches!(wheelflat_core::solve_moving(&on_sleepers, &m, &moving).unwrap_err(), Error::PlanMismatch { .. }));
}
