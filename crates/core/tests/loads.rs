//! The track loads at the contact (rail bending moment, sleeper displacement, pad and ballast
//! forces per metre): their analytic static limits, the independent finite-element solver of
//! `tests/data/reference/track/track_response.csv`, and their convergence in Δt, f_max and df.

use std::collections::HashMap;
use std::path::PathBuf;
use wheelflat_core::{solve, Case, Solution, SolverMethod, Summary};

fn run(json: &str) -> Solution {
    let (p, m) = Case::from_json_str(json).expect("valid case").resolve().expect("resolves");
    solve(&p, &m).expect("solves")
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// Under a static load on the continuous track, once the start-up transient has died away, the
/// foundation is two springs in series, k_eq = kr·kb/(kr + kb), and the beam on it gives
/// M = P/(4β), pad force = ballast force = k_eq·w = Pβ/2 per metre and z_s = k_eq·w/kb, with
/// β = (k_eq/(4EI))^(1/4). At the defaults: 14.84 kN·m and 84.2 kN/m (the reference's checks.csv:
/// 14 842.04 N·m, 84 220.2 N/m). Measured, by the fast and the literal method: moment −0.007%,
/// pad −0.027% and −0.028%, ballast +0.064% and +0.061%, sleeper +0.053% and +0.051%; each is held
/// to about 10 times its error (the ballast and sleeper to the 0.5% they had, 8-9 times theirs).
#[test]
fn static_limits_are_the_beam_on_the_series_foundation() {
    for method in ["fast", "literal"] {
        let s = run(&format!(r#"{{"flat_shape": "none", "duration_s": 1.5, "solver_method": "{method}"}}"#));
        let (p, _) = Case::default().resolve().unwrap();
        let t = p.track();
        let h = &s.history;
        let last = h.t_s.len() - 1;
        let load = h.contact_force_n[last];
        let k_eq = t.static_foundation_stiffness();
        let beta = (k_eq / (4.0 * t.bending_stiffness())).powf(0.25);
        let w = t.static_deflection(load);
        let moment = load / (4.0 * beta);
        let force = load * beta / 2.0;
        let sleeper = k_eq * w / t.ballast_stiffness_n_m2();
        let at_defaults = 100_000.0;
        assert!(rel(at_defaults / (4.0 * beta), 14_842.04) < 1e-6 && rel(at_defaults * beta / 2.0, 84_220.2) < 1e-6);
        // (name, wheelflat, analytic, tolerance)
        let errors = [
            ("rail_bending_moment_nm", h.rail_bending_moment_nm[last], moment, 7e-4),
            ("pad_force_n_m", h.pad_force_n_m[last], force, 3e-3),
            ("ballast_force_n_m", h.ballast_force_n_m[last], force, 5e-3),
            ("sleeper_displacement_m", h.sleeper_displacement_m[last], sleeper, 5e-3),
        ];
        for (name, got, want, tolerance) in errors {
            println!("{method}: {name} {got:.6e} vs analytic {want:.6e}: {:+.4}%", 100.0 * (got / want - 1.0));
            assert!(rel(got, want) < tolerance, "{method}: {name} = {got} vs {want} (tolerance {tolerance:e})");
        }
    }
}

/// The loads are responses to a downward load: sagging moment and compressed pad and ballast under
/// the wheel, the sleeper pushed down; every column has a value at every step.
#[test]
fn signs_and_lengths_of_the_load_histories() {
    let s = run(r#"{"duration_s": 0.4}"#);
    let h = &s.history;
    let n = h.t_s.len();
    let columns: HashMap<&str, &[f64]> = h.columns().into_iter().collect();
    for name in ["rail_bending_moment_nm", "sleeper_displacement_m", "pad_force_n_m", "ballast_force_n_m"] {
        let v = columns[name];
        assert_eq!(v.len(), n, "{name}");
        assert!(v.iter().all(|x| x.is_finite()), "{name}");
        assert!(v[n - 1] > 0.0, "{name} at the end: {}", v[n - 1]);
        // At rest at t = 0 (P_0 = 0), to the FFT's rounding.
        let largest = v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        assert!(v[0].abs() <= 1e-14 * largest, "{name} at rest at t = 0: {}", v[0]);
    }
    let sm = &s.summary;
    assert!(sm.peak_bending_moment_nm > 0.0 && sm.peak_pad_force_n_m > 0.0 && sm.peak_ballast_force_n_m > 0.0);
    assert_eq!(sm.dynamic_factor, sm.peak_force_n / 100_000.0);
}

fn reference_csv() -> Vec<HashMap<String, String>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/reference/track/track_response.csv");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (the reference tables live in tests/data/reference)", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines.map(|l| header.iter().cloned().zip(l.split(',').map(String::from)).collect()).collect()
}

/// Every row of the independent finite-element solver's table (Euler rail, continuous foundation):
/// the dynamic rows through the library with the row's parameters, each load within 3%; the static
/// rows against the run with no flat at its end. Measured worst: 0.37% (the bending moment at
/// 40 m/s, where the reference's own time-step error is up to 0.34%), 0.35% for the pad force,
/// 0.06% for the ballast force.
#[test]
fn every_row_of_the_reference_track_response_within_3_percent() {
    type Field = (&'static str, fn(&Summary) -> f64);
    let fields: [Field; 4] = [
        ("peak_force_n", |s| s.peak_force_n),
        ("peak_bending_moment_nm", |s| s.peak_bending_moment_nm),
        ("peak_pad_force_n_m", |s| s.peak_pad_force_n_m),
        ("peak_ballast_force_n_m", |s| s.peak_ballast_force_n_m),
    ];
    let mut worst: HashMap<&str, (f64, String)> = HashMap::new();
    let mut note = |field: &'static str, case: &str, got: f64, want: f64| {
        let d = rel(got, want);
        println!("{case:<36} {field:<24} {got:>14.2} vs {want:>14.2}: {:+.3}%", 100.0 * (got / want - 1.0));
        assert!(d < 0.03, "{case}: {field} = {got} vs the reference's {want}");
        let w = worst.entry(field).or_insert((0.0, String::new()));
        if d > w.0 {
            *w = (d, case.to_string());
        }
    };
    let rows = reference_csv();
    assert_eq!(rows.len(), 12);
    let mut statics = 0;
    for row in &rows {
        let case = row["case"].as_str();
        let num = |k: &str| row[k].parse::<f64>().unwrap_or_else(|_| panic!("{case}: {k} = {:?}", row[k]));
        if row["flat_shape"] == "none" {
            // Static rows: 100 kN, no flat, after the start-up transient.
            let h = run(r#"{"flat_shape": "none", "duration_s": 1.5}"#).history;
            let last = h.t_s.len() - 1;
            let scale = num("static_load_n") / h.contact_force_n[last];
            note("peak_bending_moment_nm", case, scale * h.rail_bending_moment_nm[last], num("peak_bending_moment_nm"));
            if !row["peak_pad_force_n_m"].is_empty() {
                note("peak_pad_force_n_m", case, scale * h.pad_force_n_m[last], num("peak_pad_force_n_m"));
            }
            statics += 1;
            continue;
        }
        let json = format!(
            r#"{{"speed_m_s": {}, "flat_shape": "{}", "flat_length_m": {}, "flat_depth_m": {}, "static_load_n": {},
                "vehicle_model": "{}", "pad_stiffness_n_m2": {}, "flat_passages": {}}}"#,
            row["speed_m_s"],
            row["flat_shape"],
            row["flat_length_m"],
            row["flat_depth_m"],
            row["static_load_n"],
            row["vehicle_model"],
            row["pad_stiffness_n_m2"],
            row["flat_passages"]
        );
        let s = run(&json).summary;
        for (field, get) in fields {
            note(field, case, get(&s), num(field));
        }
    }
    assert_eq!(statics, 2);
    let mut names: Vec<_> = worst.into_iter().collect();
    names.sort_by(|a, b| a.0.cmp(b.0));
    for (field, (d, case)) in names {
        println!("worst {field}: {:.3}% ({case})", 100.0 * d);
    }
}

/// Halving Δt, doubling f_max (at Δt = 20 µs, as Nyquist requires) or halving df each moves the
/// steady peaks of the loads by little, each held to about 10 times its measured change:
/// moment 5.0e-4, 1.7e-4, 3.1e-9; pad force 1.7e-4, 7.1e-5, 2.2e-9; ballast force 1.4e-4, 6.1e-5,
/// 1.4e-10 (halving Δt, doubling f_max, halving df).
#[test]
fn the_load_peaks_converge_in_time_step_and_frequency_grid() {
    let peaks = |extra: &str| {
        let s = run(&format!(r#"{{"duration_s": 0.5 {extra}}}"#)).summary;
        [s.peak_bending_moment_nm, s.peak_pad_force_n_m, s.peak_ballast_force_n_m]
    };
    let names = ["peak_bending_moment_nm", "peak_pad_force_n_m", "peak_ballast_force_n_m"];
    // Per load: the tolerances of halving Δt, doubling f_max and halving df.
    let tolerances = [[5e-3, 2e-3, 3e-8], [2e-3, 7e-4, 2e-8], [1.5e-3, 6e-4, 1.5e-9]];
    let base = peaks("");
    let half_dt = peaks(r#", "time_step_s": 2e-5"#);
    let double_f = peaks(r#", "time_step_s": 2e-5, "green_max_frequency_hz": 20000"#);
    let half_df = peaks(r#", "green_frequency_step_hz": 5"#);
    for i in 0..3 {
        let changes = [
            ("halving Δt", rel(half_dt[i], base[i])),
            ("doubling f_max", rel(double_f[i], half_dt[i])),
            ("halving df", rel(half_df[i], base[i])),
        ];
        for ((what, d), tolerance) in changes.into_iter().zip(tolerances[i]) {
            println!("{}: {what} changes it by {:.3e}", names[i], d);
            assert!(d < tolerance, "{}: {what}: {d:e} (tolerance {tolerance:e})", names[i]);
        }
    }
}

/// The literal and fast methods give the same loads: the fast method convolves by FFT kernels
/// whose tail is summed over the frequencies below 3 kHz only, so they differ by that and by the
/// contact force's own difference (measured 2.5·10⁻⁶ at most on both cases).
#[test]
fn literal_and_fast_loads_agree_on_the_paper_case_and_a_flat_with_loss_of_contact() {
    for json in ["{}", r#"{"speed_m_s": 20, "flat_length_m": 0.12, "flat_depth_m": 0.0016, "duration_s": 0.6}"#] {
        let (p, m) = Case::from_json_str(json).unwrap().resolve().unwrap();
        let a = solve(&p, &m.with_solver(SolverMethod::Literal)).unwrap();
        let b = solve(&p, &m.with_solver(SolverMethod::Fast)).unwrap();
        let fields = [
            (a.summary.peak_bending_moment_nm, b.summary.peak_bending_moment_nm),
            (a.summary.peak_pad_force_n_m, b.summary.peak_pad_force_n_m),
            (a.summary.peak_ballast_force_n_m, b.summary.peak_ballast_force_n_m),
        ];
        let worst = fields.iter().map(|(x, y)| rel(*y, *x)).fold(0.0_f64, f64::max);
        let dp = rel(b.summary.peak_force_n, a.summary.peak_force_n);
        println!("{json}: load peaks differ by {worst:.2e} at most, the contact force by {dp:.2e}");
        assert!(worst < 3e-5, "{json}: {worst:e}");
    }
}

/// Green's data of another track or another frequency grid is refused, not silently used.
#[test]
fn solve_with_refuses_green_data_of_another_track_or_grid() {
    let (p, m) = Case::from_json_str(r#"{"duration_s": 0.2}"#).unwrap().resolve().unwrap();
    let right = wheelflat_core::TrackGreen::new(p.track(), m.green_max_frequency_hz(), m.green_frequency_step_hz());
    assert!(wheelflat_core::solve_with(&p, &m, &right).is_ok());
    let other_track = *Case::from_json_str(r#"{"pad_stiffness_n_m2": 2e8}"#).unwrap().resolve().unwrap().0.track();
    let wrong = wheelflat_core::TrackGreen::new(&other_track, m.green_max_frequency_hz(), m.green_frequency_step_hz());
    let err = wheelflat_core::solve_with(&p, &m, &wrong).unwrap_err();
    assert!(err.to_string().contains("another track"), "{err}");
    let wrong =
        wheelflat_core::TrackGreen::new(p.track(), m.green_max_frequency_hz(), 2.0 * m.green_frequency_step_hz());
    let err = wheelflat_core::solve_with(&p, &m, &wrong).unwrap_err();
    assert!(err.to_string().contains("another frequency grid"), "{err}");
}

/// Only the loads asked are computed: a plan of some loads, or a summary asking for some, gives
/// NaN for the others and the same bits as a run of every load for the rest, by both methods and
/// on both supports; a history keeps its columns' length, NaN where not computed.
#[test]
fn the_loads_not_asked_are_nan_and_the_rest_bit_identical() {
    use wheelflat_core::{solve_planned, solve_summary, solve_summary_for, LoadSet, SpeedPlan, TrackGreen};
    let summary_bits = |s: &Summary| s.values().map(f64::to_bits);
    for json in [
        r#"{"duration_s": 0.3, "first_flat_time_s": 0.05}"#,
        r#"{"duration_s": 0.3, "first_flat_time_s": 0.05, "solver_method": "literal"}"#,
        r#"{"duration_s": 0.15, "first_flat_time_s": 0.02, "support": "discrete", "speed_m_s": 30}"#,
    ] {
        let (p, m) = Case::from_json_str(json).unwrap().resolve().unwrap();
        let green = TrackGreen::new(p.track(), m.green_max_frequency_hz(), m.green_frequency_step_hz());
        let plan = SpeedPlan::from_green(&green, &p, &m).unwrap();
        let all = solve_summary(&p, &m, &plan).unwrap();
        assert!(all.flat_passages >= 2 && all.peak_bending_moment_nm > 0.0, "{json}: {all:?}");
        let none = solve_summary_for(&p, &m, &plan, LoadSet::NONE).unwrap();
        let (a, b) = (summary_bits(&all), summary_bits(&none));
        for (k, name) in Summary::NAMES.iter().enumerate() {
            if LoadSet::SUMMARY_FIELDS.contains(name) {
                assert!(f64::from_bits(b[k]).is_nan(), "{json}: {name}");
            } else {
                assert_eq!(a[k], b[k], "{json}: {name}");
            }
        }
        // One load asked: that one to the bit.
        let moment = LoadSet { bending_moment: true, ..LoadSet::NONE };
        let one = solve_summary_for(&p, &m, &plan, moment).unwrap();
        assert_eq!(one.peak_bending_moment_nm.to_bits(), all.peak_bending_moment_nm.to_bits(), "{json}");
        assert!(one.peak_pad_force_n_m.is_nan() && one.peak_rail_seat_force_n.is_nan(), "{json}");
        // A plan of some loads: the history has every column, NaN where it has no kernel.
        let some = LoadSet { pad_force: true, ..LoadSet::NONE };
        let partial = SpeedPlan::from_parts_for(&green, None, &p, &m, some).unwrap();
        let h = solve_planned(&p, &m, &partial).unwrap();
        let whole = solve_planned(&p, &m, &plan).unwrap();
        assert_eq!(summary_bits(&h.summary)[0], summary_bits(&whole.summary)[0]);
        let n = h.history.t_s.len();
        for (name, column) in h.history.columns() {
            assert_eq!(column.len(), n, "{json}: {name}");
        }
        // The literal method's plan keeps every kernel, one on sleepers too; the fast one on the
        // continuous track only the pad's.
        let continuous = matches!(p.track().support(), wheelflat_core::Support::Continuous);
        if m.solver() == SolverMethod::Fast && continuous {
            assert_eq!(partial.loads(), LoadSet { pad_force: true, ..LoadSet::NONE });
            assert!(h.history.rail_bending_moment_nm.iter().all(|x| x.is_nan()), "{json}");
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&h.history.pad_force_n_m), bits(&whole.history.pad_force_n_m), "{json}");
            assert_eq!(h.summary.peak_pad_force_n_m.to_bits(), all.peak_pad_force_n_m.to_bits());
        }
        // And the whole history's summary is the summary run's, bit for bit.
        assert_eq!(summary_bits(&whole.summary), summary_bits(&all), "{json}");
    }
}
