//! The solver on discrete sleepers (issue 14): every row of the independent solver's
//! `tests/data/reference/track/discrete.csv` and the discrete rows of `timoshenko.csv` through the
//! library, the static state above a sleeper and at midspan (`checks.csv`), the sleeper-passing
//! oscillation with no flat, the continuous limit of a short spacing, the interpolation across the
//! bay, and the fast method on sleepers being the literal one to rounding (its sleepers' forces
//! within their fits' bound).

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Instant;
use wheelflat_core::solver::track_discrete::DiscretePlan;
use wheelflat_core::{
    solve, solve_planned, Case, Method, Problem, Solution, SolverMethod, SpeedPlan, Summary, TrackGreen,
};

fn run(json: &str) -> Solution {
    let (p, m) = Case::from_json_str(json).expect("valid case").resolve().expect("resolves");
    solve(&p, &m).expect("solves")
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

fn reference_csv(name: &str) -> Vec<HashMap<String, String>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/reference/track").join(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (the reference tables live in tests/data/reference)", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines.map(|l| header.iter().cloned().zip(l.split(',').map(String::from)).collect()).collect()
}

/// The case of a reference row.
fn row_case(row: &HashMap<String, String>) -> String {
    format!(
        r#"{{"speed_m_s": {}, "flat_shape": "{}", "flat_length_m": {}, "flat_depth_m": {}, "static_load_n": {},
            "vehicle_model": "{}", "pad_stiffness_n_m2": {}, "flat_passages": {}, "rail_model": "{}",
            "support": "{}", "sleeper_spacing_m": {}, "sleeper_offset_m": {}}}"#,
        row["speed_m_s"],
        row["flat_shape"],
        row["flat_length_m"],
        row["flat_depth_m"],
        row["static_load_n"],
        row["vehicle_model"],
        row["pad_stiffness_n_m2"],
        row["flat_passages"],
        row["rail_model"],
        row["support"],
        row["sleeper_spacing_m"],
        row["sleeper_offset_m"],
    )
}

fn resolve(json: &str) -> (Problem, Method) {
    Case::from_json_str(json).expect("valid case").resolve().expect("resolves")
}

/// The speed plan of a case (on sleepers: its kernels over a bay).
fn plan(problem: &Problem, method: &Method) -> SpeedPlan {
    let green = TrackGreen::new(problem.track(), method.green_max_frequency_hz(), method.green_frequency_step_hz());
    SpeedPlan::from_green(&green, problem, method).expect("plan")
}

/// Every row of the independent FE solver's `discrete.csv` (Euler, d = 0.6 m, 5-40 m/s, offsets 0
/// and 0.3 m) and the discrete rows of `timoshenko.csv` (15, 25, 35 m/s, offset 0): the peak contact
/// force within 3%, the bending moment and the sleepers' rail-seat and ballast forces within 5%, as
/// the issue asks; asserted at several times the measured worst, with the corrected quadrature's
/// exact taps and the sleepers' forces' interpolation corrected: 0.372% (force, 30 m/s), 0.626%
/// (moment, 40 m/s), 0.351% (rail seat, 15 m/s), 0.073% (ballast, 35 m/s; before that correction
/// 0.362% and 0.091%); the product rule's were 0.136%, 0.300%, 0.407% and 0.112% (the reference is
/// a finite-element solver at 40 µs, with its own errors). The rows of one speed and rail share one
/// plan (it does not depend on the offset).
#[test]
fn every_discrete_row_of_the_references() {
    type Field = (&'static str, fn(&Summary) -> f64, f64);
    let fields: [Field; 4] = [
        ("peak_force_n", |s| s.peak_force_n, 0.015),
        ("peak_bending_moment_nm", |s| s.peak_bending_moment_nm, 0.03),
        ("peak_rail_seat_force_n", |s| s.peak_rail_seat_force_n, 0.045),
        ("peak_ballast_force_n", |s| s.peak_ballast_force_n, 0.015),
    ];
    let mut rows = reference_csv("discrete.csv");
    assert_eq!(rows.len(), 16);
    let timoshenko: Vec<_> =
        reference_csv("timoshenko.csv").into_iter().filter(|r| r["support"] == "discrete").collect();
    assert_eq!(timoshenko.len(), 3);
    rows.extend(timoshenko);
    let mut plans: HashMap<(String, String), SpeedPlan> = HashMap::new();
    let mut worst: HashMap<&str, (f64, String)> = HashMap::new();
    let mut worst_dt20: HashMap<&str, (f64, String)> = HashMap::new();
    let started = Instant::now();
    for row in &rows {
        let case = row["case"].as_str();
        let (problem, method) = resolve(&row_case(row));
        let key = (row["rail_model"].clone(), row["speed_m_s"].clone());
        let plan = plans.entry(key).or_insert_with(|| plan(&problem, &method));
        let s = solve_planned(&problem, &method, plan).expect("solves").summary;
        for (field, get, tolerance) in fields {
            let want: f64 = row[field].parse().unwrap_or_else(|_| panic!("{case}: {field}"));
            let got = get(&s);
            let d = rel(got, want);
            let dt20: f64 = row[&format!("{field}_dt20us")].parse().unwrap_or(f64::NAN);
            println!(
                "{case:<28} {field:<24} {got:>12.1} vs {want:>12.1}: {:+.3}% (20 us: {:+.3}%)",
                100.0 * (got / want - 1.0),
                100.0 * (got / dt20 - 1.0)
            );
            assert!(d < tolerance, "{case}: {field} = {got} vs the reference's {want}");
            let w = worst.entry(field).or_insert((0.0, String::new()));
            if d > w.0 {
                *w = (d, case.to_string());
            }
            let w = worst_dt20.entry(field).or_insert((0.0, String::new()));
            if rel(got, dt20) > w.0 {
                *w = (rel(got, dt20), case.to_string());
            }
        }
    }
    for (field, _, _) in fields {
        let (d, case) = &worst[field];
        let (d20, case20) = &worst_dt20[field];
        println!("worst {field}: {:.3}% ({case}); against the 20 us columns {:.3}% ({case20})", 100.0 * d, 100.0 * d20);
    }
    println!("{} rows, {} plans, {:.1} s", rows.len(), plans.len(), started.elapsed().as_secs_f64());
}

/// Statically, 100 kN above a sleeper and at midspan (the contact at 1 m/s, no flat, after the
/// start-up transient): the reference's exact periodic beam (`checks.csv`) gives 0.532425 and
/// 0.548870 mm, 12 105.3 and 16 380.4 N·m, and a rail-seat force of 49 984.7 N (the sleeper under
/// the load) and 41 634.7 N (either sleeper of the bay). Measured: −0.007% and +0.016% (deflection),
/// −0.02% and +0.06% (moment), see the printout for the rail-seat forces.
#[test]
fn static_state_above_a_sleeper_and_at_midspan() {
    let dt: f64 = 4e-5;
    let s = run(r#"{"flat_shape": "none", "duration_s": 1.5, "speed_m_s": 1.0, "support": "discrete"}"#);
    let h = &s.history;
    // x = V·t: above sleeper 2 at 1.2 s, midspan of bay 2 at 1.5 s.
    for (where_, t, w, m, seat) in
        [("above a sleeper", 1.2, 0.532425e-3, 12_105.3, 49_984.7), ("midspan", 1.5, 0.548870e-3, 16_380.4, 41_634.7)]
    {
        let i = (t / dt).round() as usize;
        let scale = 1e5 / h.contact_force_n[i];
        let got = [
            ("deflection", scale * h.rail_displacement_m[i], w, 2e-3),
            ("moment", scale * h.rail_bending_moment_nm[i], m, 6e-3),
            ("rail-seat force", scale * h.rail_seat_force_n[i], seat, 5e-3),
        ];
        for (name, got, want, tolerance) in got {
            println!("{where_}: {name} {got:.6e} vs {want:.6e}: {:+.4}%", 100.0 * (got / want - 1.0));
            assert!(rel(got, want) < tolerance, "{where_}: {name} {got} vs {want}");
        }
    }
}

/// With no flat the contact force oscillates at the sleeper-passing frequency V/d: 33.33 Hz at
/// 20 m/s on d = 0.6 m (Euler; the reference's amplitude is 376 N). The spectrum of P over the last
/// 0.6 s (20 periods) peaks there.
#[test]
fn no_flat_the_force_oscillates_at_the_sleeper_passing_frequency() {
    let dt: f64 = 4e-5;
    let s = run(r#"{"flat_shape": "none", "duration_s": 1.2, "speed_m_s": 20.0, "support": "discrete"}"#);
    let p = &s.history.contact_force_n;
    let n = (0.6 / dt).round() as usize;
    let tail = &p[p.len() - n..];
    let mean = tail.iter().sum::<f64>() / n as f64;
    let amplitude = |f: f64| {
        let (mut c, mut si) = (0.0, 0.0);
        for (k, x) in tail.iter().enumerate() {
            let phase = 2.0 * std::f64::consts::PI * f * k as f64 * dt;
            c += (x - mean) * phase.cos();
            si += (x - mean) * phase.sin();
        }
        2.0 * (c * c + si * si).sqrt() / n as f64
    };
    let (best, a) =
        (1..=300)
            .map(|k| (k as f64 / 0.6, amplitude(k as f64 / 0.6)))
            .fold((0.0, 0.0), |b, x| if x.1 > b.1 { x } else { b });
    println!("strongest component: {best:.2} Hz, {a:.1} N (reference 376 N)");
    assert!((best - 20.0 / 0.6).abs() < 0.01, "the strongest component is at {best} Hz");
    assert!(rel(a, 376.0) < 0.1, "amplitude {a} N");
}

/// As the spacing shrinks, the discrete track becomes the continuous one: the paper's flat at
/// 20 m/s, peak force and bending moment.
#[test]
fn a_short_spacing_approaches_the_continuous_track() {
    let base = r#""speed_m_s": 20.0, "flat_passages": 2"#;
    let continuous = run(&format!("{{{base}}}")).summary;
    let mut last = f64::INFINITY;
    for d in [0.6, 0.3, 0.1] {
        let s =
            run(&format!(r#"{{{base}, "support": "discrete", "sleeper_spacing_m": {d}, "sleeper_offset_m": 0.0}}"#))
                .summary;
        let (force, moment) = (
            rel(s.peak_force_n, continuous.peak_force_n),
            rel(s.peak_bending_moment_nm, continuous.peak_bending_moment_nm),
        );
        println!(
            "d = {d} m: peak force {:+.4}%, moment {:+.4}% from the continuous track",
            100.0 * force,
            100.0 * moment
        );
        assert!(force < last || force < 1e-3, "d = {d}: {force} after {last}");
        last = force;
        if d == 0.1 {
            assert!(force < 2e-3 && moment < 1e-2, "d = 0.1 m: force {force}, moment {moment}");
        }
    }
}

/// The linear interpolation across the bay converges in the positions per bay P: the peak force at
/// 30 m/s (where the passages differ most by where they strike) with 12, 24 and 48 positions.
/// Measured: 12 -> 24 moves it by 6.1e-4, 24 -> 48 by 2.9e-4: first order (the change halves), so
/// the error at the 24 positions used is about the last change, 3e-4 of the peak.
#[test]
fn the_interpolation_across_the_bay_converges() {
    let (problem, method) =
        resolve(r#"{"speed_m_s": 30.0, "flat_passages": 2, "support": "discrete", "sleeper_offset_m": 0.1}"#);
    let counts: Vec<usize> = std::env::var("POSITIONS")
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![12, 24, 48]);
    let peaks: Vec<f64> = counts
        .iter()
        .map(|&positions| {
            let t = problem.track();
            let (v, dt, h) = (problem.speed_m_s(), method.time_step_s(), method.green_horizon_s());
            let (f, df) = (method.green_max_frequency_hz(), method.green_frequency_step_hz());
            let q = method.time_quadrature();
            let plan = SpeedPlan::on_sleepers(DiscretePlan::new_for(q, t, v, dt, h, (f, df), positions).unwrap());
            solve_planned(&problem, &method, &plan).unwrap().summary.peak_force_n
        })
        .collect();
    let (d1, d2) = (rel(peaks[0], peaks[1]), rel(peaks[1], peaks[2]));
    println!("peaks {peaks:?} at {counts:?} positions: the first doubling moves {d1:.2e}, the second {d2:.2e}");
    assert!(d2 < 0.7 * d1, "no convergence: {d1} then {d2}");
    assert!(d2 < 1e-3, "{d2}");
}

/// On sleepers the fast method takes the displacement's and the moment's sums by FFT: the literal
/// method's numbers up to rounding, in every history column (relative to its largest value) and
/// every summary field. The sums agree to 10⁻¹⁵ (the unit tests of `track_discrete::fft`), but a
/// rounding's change moves a Newton iteration count of the contact, and the run carries it:
/// measured 1.3·10⁻⁹ (contact force; the moment 1.9·10⁻¹⁰) in the history, 2.7·10⁻¹⁰ in the summary.
#[test]
fn on_sleepers_fast_is_the_literal_method_to_rounding() {
    let (problem, method) =
        resolve(r#"{"speed_m_s": 25.0, "flat_passages": 2, "support": "discrete", "sleeper_offset_m": 0.45}"#);
    let plan = plan(&problem, &method);
    let literal = method.with_solver(SolverMethod::Literal);
    let fast = method.with_solver(SolverMethod::Fast);
    let a = solve_planned(&problem, &literal, &plan).unwrap();
    let b = solve_planned(&problem, &fast, &plan).unwrap();
    let mut worst_history = 0.0_f64;
    for ((name, x), (_, y)) in a.history.columns().into_iter().zip(b.history.columns()) {
        let scale = x.iter().filter(|v| v.is_finite()).fold(0.0_f64, |m, v| m.max(v.abs()));
        let mut worst = 0.0_f64;
        for (u, v) in x.iter().zip(y) {
            assert_eq!(u.is_nan(), v.is_nan(), "{name}: NaN in one method only");
            if u.is_finite() {
                worst = worst.max((u - v).abs() / scale);
            }
        }
        println!("{name}: fast within {worst:.1e} of literal");
        // The sleepers' forces by their fits: within the fits' bound (SLEEPER_TOLERANCE of the
        // static rail-seat force under the largest contact force; measured 1e-7); the rest to
        // rounding.
        let tolerance = if name.contains("rail_seat") || name.contains("sleeper_ballast") { 1e-5 } else { 1e-8 };
        assert!(worst < tolerance, "{name}: {worst:e}");
        worst_history = worst_history.max(worst);
    }
    let mut worst_summary = 0.0_f64;
    for ((name, u), v) in Summary::NAMES.iter().zip(a.summary.values()).zip(b.summary.values()) {
        assert_eq!(u.is_nan(), v.is_nan());
        if u.is_finite() && u != 0.0 {
            let d = rel(v, u);
            if *name == "peak_rail_seat_force_n" || *name == "peak_ballast_force_n" {
                assert!(d < 1e-5, "{name}: {d:e}");
            } else {
                worst_summary = worst_summary.max(d);
            }
        }
    }
    println!("fast/literal: history {worst_history:.1e}, summary {worst_summary:.1e}");
    assert!(worst_summary < 3e-9, "{worst_summary:e}");
}

/// Bad sleepers are refused, naming the field: a spacing not above 0, an offset outside
/// [0, spacing), a spacing the contact crosses in fewer than 4 time steps.
#[test]
fn bad_sleepers_are_refused() {
    for (json, field) in [
        (r#"{"support": "discrete", "sleeper_spacing_m": 0}"#, "sleeper_spacing_m"),
        (r#"{"support": "discrete", "sleeper_spacing_m": -0.6}"#, "sleeper_spacing_m"),
        (r#"{"support": "discrete", "sleeper_offset_m": 0.6}"#, "sleeper_offset_m"),
        (r#"{"support": "discrete", "sleeper_offset_m": -0.01}"#, "sleeper_offset_m"),
        (
            r#"{"support": "discrete", "speed_m_s": 40, "sleeper_spacing_m": 0.006, "sleeper_offset_m": 0}"#,
            "sleeper_spacing_m",
        ),
        (r#"{"support": "sleepers"}"#, "support"),
    ] {
        let e = Case::from_json_str(json).and_then(|c| c.resolve()).unwrap_err();
        println!("{json}: {e}");
        assert_eq!(e.field(), Some(field), "{json}");
    }
    // 4·V·Δt at 40 m/s is 6.4 mm: 6.5 mm is allowed.
    Case::from_json_str(
        r#"{"support": "discrete", "speed_m_s": 40, "sleeper_spacing_m": 0.0065, "sleeper_offset_m": 0}"#,
    )
    .unwrap()
    .resolve()
    .unwrap();
}

/// On the continuous track the sleepers' fields are NaN; on sleepers the per-metre pad and
/// ballast fields and the sleeper displacement are.
#[test]
fn the_fields_that_do_not_apply_are_nan() {
    let c = run(r#"{"duration_s": 0.3}"#);
    assert!(c.summary.peak_rail_seat_force_n.is_nan() && c.summary.peak_ballast_force_n.is_nan());
    assert!(c.history.rail_seat_force_n.iter().all(|x| x.is_nan()));
    assert!(c.summary.peak_pad_force_n_m.is_finite());
    let d = run(r#"{"duration_s": 0.3, "support": "discrete"}"#);
    assert!(d.summary.peak_pad_force_n_m.is_nan() && d.summary.peak_ballast_force_n_m.is_nan());
    assert!(d.history.sleeper_displacement_m.iter().all(|x| x.is_nan()));
    assert!(d.summary.peak_bending_moment_nm > 0.0 && d.summary.peak_rail_seat_force_n > 0.0);
    assert_eq!(d.history.rail_seat_force_n.len(), d.history.t_s.len());
}

/// Sleeper kernels tabulated for one track, time step and horizon are refused for another: a plan
/// on them would give another track's sleeper forces without any sign of it.
#[test]
fn sleeper_kernels_for_another_track_or_time_step_are_refused() {
    use std::sync::Arc;
    use wheelflat_core::solver::track_discrete::{SleeperKernels, BAY_POSITIONS};
    let resolve = |json: &str| wheelflat_core::Case::from_json_str(json).unwrap().resolve().unwrap();
    let base = r#""support": "discrete", "green_max_frequency_hz": 2000"#;
    let (problem, method) = resolve(&format!("{{{base}}}"));
    let (dt, horizon) = (method.time_step_s(), method.green_horizon_s());
    let (f_max, df) = (method.green_max_frequency_hz(), method.green_frequency_step_hz());
    // The default quadrature's (corrected): `SleeperKernels::for_run` of the case.
    let kernels = Arc::new(SleeperKernels::for_run(problem.track(), &method).unwrap());
    let product = Arc::new(SleeperKernels::new(problem.track(), dt, horizon, f_max, df, BAY_POSITIONS).unwrap());
    assert_eq!(product.quadrature(), wheelflat_core::track::Quadrature::Product);
    assert_eq!(kernels.quadrature(), wheelflat_core::track::Quadrature::Corrected);
    let plan = |json: &str| {
        let (p, m) = resolve(json);
        let green = wheelflat_core::TrackGreen::new(p.track(), m.green_max_frequency_hz(), m.green_frequency_step_hz());
        wheelflat_core::SpeedPlan::from_parts(&green, Some(kernels.clone()), &p, &m).map(|_| ())
    };
    // Another offset is the same track's part.
    assert!(plan(&format!(r#"{{{base}, "sleeper_offset_m": 0.3}}"#)).is_ok());
    let field = |json: String| match plan(&json) {
        Err(wheelflat_core::Error::InvalidParameter { field, .. }) => field,
        other => panic!("{json}: expected a refusal, got {other:?}"),
    };
    assert_eq!(field(format!(r#"{{{base}, "time_step_s": 5e-5}}"#)), "time_step_s, green_horizon_s");
    assert_eq!(field(format!(r#"{{{base}, "pad_stiffness_n_m2": 5e8}}"#)), "track");
    // Kernels tabulated for the other quadrature: refused, naming it.
    assert_eq!(field(format!(r#"{{{base}, "time_quadrature": "product"}}"#)), "time_quadrature");
    let (p, m) = resolve(&format!(r#"{{{base}, "time_quadrature": "product"}}"#));
    let green = wheelflat_core::TrackGreen::new(p.track(), m.green_max_frequency_hz(), m.green_frequency_step_hz());
    assert!(wheelflat_core::SpeedPlan::from_parts(&green, Some(product), &p, &m).is_ok());
}
