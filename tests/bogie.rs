//! The bogie (two wheels on one rail, `vehicle_model: "bogie"`): the independent finite-element
//! solver's runs (`tests/data/reference/vehicle/bogie.csv`) through `simulate`, the static
//! superposition, a long axle spacing, the flat on either wheel, and the two methods against each
//! other.

mod common;
use common::*;
use serde_json::{json, Value};
use wheelflat_core::{solve, Case, Solution};

/// Solves a bogie case given as JSON (the default bogie, with the reference's Hertz constant).
fn bogie(extra: Value) -> Solution {
    let mut case = json!({"vehicle_model": "bogie", "hertz_constant_n_m1_5": 8.431831446e10});
    case.as_object_mut().unwrap().extend(extra.as_object().unwrap().clone());
    let (problem, method) = Case::from_json(&case).unwrap().resolve().unwrap();
    solve(&problem, &method).unwrap()
}

#[test]
fn every_continuous_reference_run_through_simulate() {
    // The flat wheel's peak within 2%; the other wheel's peak, the bending moment and the
    // foundation's forces within 3% (issue 22).
    let fields = [
        ("peak_force_n", 0.02),
        ("other_wheel_peak_force_n", 0.03),
        ("other_wheel_min_force_n", 0.03),
        ("peak_bending_moment_nm", 0.03),
        ("peak_pad_force_n_m", 0.03),
        ("peak_ballast_force_n_m", 0.03),
    ];
    reference_runs("continuous", 10, &fields);
}

#[test]
fn every_discrete_reference_run_through_simulate() {
    // On sleepers (d = 0.6 m, offset 0): the flat wheel's peak within 2%; the other wheel's peak,
    // the bending moment and the sleepers' largest forces (from both wheels) within 3%.
    let fields = [
        ("peak_force_n", 0.02),
        ("other_wheel_peak_force_n", 0.03),
        ("other_wheel_min_force_n", 0.03),
        ("peak_bending_moment_nm", 0.03),
        ("peak_rail_seat_force_n", 0.03),
        ("peak_ballast_force_n", 0.03),
    ];
    reference_runs("discrete", 8, &fields);
}

/// Every reference row on `support` (`count` of them) through `simulate`, each of `fields` within
/// its tolerance; prints the worst of each.
fn reference_runs(support: &str, count: usize, fields: &[(&str, f64)]) {
    let rows: Vec<_> = read_csv(&reference().join("vehicle").join("bogie.csv"))
        .into_iter()
        .filter(|r| r["support"] == support)
        .collect();
    assert_eq!(rows.len(), count, "the reference's rows on {support}");
    let dir = tempfile::tempdir().unwrap();
    let mut worst = vec![(0.0_f64, String::new()); fields.len()];
    for r in &rows {
        let num = |k: &str| r[k].parse::<f64>().unwrap();
        let case = json!({
            "vehicle_model": "bogie", "speed_m_s": num("speed_m_s"), "flat_shape": r["flat_shape"],
            "flat_length_m": num("flat_length_m"), "flat_depth_m": num("flat_depth_m"),
            "flat_wheel": r["flat_wheel"], "static_load_n": num("static_load_n"),
            "hertz_constant_n_m1_5": num("hertz_constant_n_m1_5"), "flat_passages": num("flat_passages"),
            "axle_spacing_m": num("axle_spacing_m"), "body_mass_kg": num("body_mass_kg"),
            "primary_stiffness_n_m": num("primary_stiffness_n_m"), "primary_damping_n_s_m": num("primary_damping_n_s_m"),
            "bogie_mass_kg": num("bogie_mass_kg"), "bogie_pitch_inertia_kg_m2": num("bogie_pitch_inertia_kg_m2"),
            "secondary_stiffness_n_m": num("secondary_stiffness_n_m"),
            "secondary_damping_n_s_m": num("secondary_damping_n_s_m"), "rail_model": r["rail_model"],
            "time_step_s": num("time_step_s"), "support": r["support"],
        });
        let mut case = case;
        if support == "discrete" {
            let sleepers =
                json!({"sleeper_spacing_m": num("sleeper_spacing_m"), "sleeper_offset_m": num("sleeper_offset_m")});
            case.as_object_mut().unwrap().extend(sleepers.as_object().unwrap().clone());
        }
        let file = dir.path().join(format!("{}.json", r["case"]));
        std::fs::write(&file, case.to_string()).unwrap();
        let text = ok(&["simulate", &s(&file), "--out", &s(&dir.path().join(&r["case"])), "--json"]);
        let summary: Value = serde_json::from_str(text.trim()).unwrap();
        for ((field, _), w) in fields.iter().zip(worst.iter_mut()) {
            println!("{}: {field} {} against {}", r["case"], summary[*field], r[*field]);
            let d = rel(summary[*field].as_f64().unwrap(), num(field));
            if !(d <= w.0) {
                *w = (d, r["case"].clone());
            }
        }
    }
    for ((field, tol), (d, case)) in fields.iter().zip(&worst) {
        println!("{field}: worst {:.3}% ({case})", 100.0 * d);
        assert!(*d <= *tol, "{field}: {:.3}% off at {case} (at most {}%)", 100.0 * d, 100.0 * tol);
    }
}

#[test]
fn at_rest_each_wheel_carries_its_load_on_the_superposed_deflection() {
    // No flat, 1 m/s: the static state. Both wheels carry P0 exactly (the run starts in
    // equilibrium), and the rail under each is the beam on its foundation under both loads,
    // w(0) + w(a), the closed form (the classical κ/(2k)·e^(−κx)(cos κx + sin κx)): by the
    // corrected quadrature (the default) within 5·10⁻⁵, the cut at f_max extrapolated (measured
    // 3.0·10⁻⁵ at 10 kHz, 1.6·10⁻⁵ at 20 kHz); by the product rule within the inverse transform's
    // cut, which shrinks as f_max grows (0.17% at 10 kHz, 0.06% at 20 kHz).
    let (kr, kb, ei, p0) = (4.0e8_f64, 2.57e8_f64, 2.1e11 * 23.14e-6, 1.0e5);
    let k = kr * kb / (kr + kb);
    let kappa = (k / (4.0 * ei)).powf(0.25);
    let w = |x: f64| p0 * kappa / (2.0 * k) * (-kappa * x).exp() * ((kappa * x).cos() + (kappa * x).sin());
    let expected = w(0.0) + w(3.0);
    for quadrature in ["corrected", "product"] {
        let mut errors = Vec::new();
        for (f_max, dt) in [(10_000.0, 4.0e-5), (20_000.0, 2.0e-5)] {
            let s = bogie(json!({"speed_m_s": 1.0, "flat_shape": "none", "duration_s": 0.2,
                "green_max_frequency_hz": f_max, "time_step_s": dt, "time_quadrature": quadrature}));
            let b = s.history.bogie.as_ref().unwrap();
            for (p, q) in s.history.contact_force_n.iter().zip(&b.other_wheel_contact_force_n) {
                assert!((p / p0 - 1.0).abs() < 1e-12 && (q / p0 - 1.0).abs() < 1e-12, "{p} and {q} N at rest");
            }
            let (w_flat, w_other) = (s.history.rail_displacement_m[10], b.other_wheel_rail_displacement_m[10]);
            // The two wheels see the same deflection, to the moving load's asymmetry at 1 m/s.
            assert!((w_flat / w_other - 1.0).abs() < 1e-4, "{w_flat} against {w_other}");
            errors.push(w_flat / expected - 1.0);
        }
        println!("{quadrature}: rail deflection against w(0) + w(a) = {expected:e} m: {errors:?}");
        if quadrature == "corrected" {
            assert!(errors.iter().all(|e| e.abs() < 5e-5), "{errors:?}");
        } else {
            assert!(errors[0].abs() < 2e-3, "{errors:?}");
        }
        assert!(errors[1].abs() < errors[0].abs(), "the error falls with f_max: {errors:?}");
        // And it is the superposition, not one load: w(a) is −0.4% of w(0) here.
        assert!((errors[0] - (w(0.0) / expected - 1.0)).abs() > 2e-3);
    }
}

#[test]
fn far_apart_the_round_wheel_feels_nothing_of_the_impact() {
    // The same vehicle in wheel coordinates (Jf scaled with a²): a 30 m spacing leaves the flat
    // wheel's peak as it is, and the round wheel's dynamic force, which comes through the rail,
    // all but vanishes (the reference solver: ±35 kN to ±0.07 kN at 40 m/s).
    let swing = |s: &Solution| {
        let q = &s.history.bogie.as_ref().unwrap().other_wheel_contact_force_n;
        let from = q.len() / 4;
        q[from..].iter().fold(f64::NEG_INFINITY, |m, x| m.max(x.abs() - 1.0e5))
    };
    let near = bogie(json!({"speed_m_s": 40.0, "flat_passages": 2}));
    let far = bogie(json!({"speed_m_s": 40.0, "flat_passages": 2, "axle_spacing_m": 30.0,
        "bogie_pitch_inertia_kg_m2": 4744.0 * 100.0}));
    println!("round wheel's largest |P − P0|: {} N at 3 m, {} N at 30 m", swing(&near), swing(&far));
    assert!(swing(&near) > 2.0e4, "{}", swing(&near));
    assert!(swing(&far) < 5.0e-3 * swing(&near), "{} against {}", swing(&far), swing(&near));
    let change = far.summary.peak_force_n / near.summary.peak_force_n - 1.0;
    assert!(change.abs() < 1e-3, "the flat wheel's peak moves by {change:e}");
}

#[test]
fn the_flat_on_either_wheel_hits_alike_and_the_methods_agree() {
    for v in [20.0, 40.0] {
        let lead = bogie(json!({"speed_m_s": v, "flat_passages": 2}));
        let trail = bogie(json!({"speed_m_s": v, "flat_passages": 2, "flat_wheel": "trailing"}));
        let d = trail.summary.peak_force_n / lead.summary.peak_force_n - 1.0;
        // The reference solver: within 2e-5 on the flat wheel; the round wheel by up to 1.3%.
        assert!(d.abs() < 1e-3, "{v} m/s: the flat wheel's peak moves by {d:e}");
        let literal = bogie(json!({"speed_m_s": v, "flat_passages": 2, "solver_method": "literal"}));
        for (a, b, what) in [
            (lead.summary.peak_force_n, literal.summary.peak_force_n, "peak_force_n"),
            (
                lead.summary.other_wheel_peak_force_n,
                literal.summary.other_wheel_peak_force_n,
                "other_wheel_peak_force_n",
            ),
            (lead.summary.peak_bending_moment_nm, literal.summary.peak_bending_moment_nm, "peak_bending_moment_nm"),
        ] {
            assert!((a / b - 1.0).abs() < 1e-4, "{v} m/s {what}: fast {a}, literal {b}");
        }
    }
}

#[test]
fn a_bad_axle_spacing_is_refused_naming_it() {
    let case = Case::from_json(&json!({"vehicle_model": "bogie", "axle_spacing_m": -1.0})).unwrap();
    let e = case.resolve().unwrap_err().to_string();
    assert!(e.contains("axle_spacing_m") && e.contains("(0, 100]"), "{e}");
}

/// A bogie case on sleepers (d = 0.6 m) given as JSON, as [`bogie`].
fn on_sleepers(extra: Value) -> Solution {
    let mut case = json!({"support": "discrete", "sleeper_spacing_m": 0.6});
    case.as_object_mut().unwrap().extend(extra.as_object().unwrap().clone());
    bogie(case)
}

#[test]
fn on_sleepers_at_rest_each_wheel_carries_its_load_on_the_superposed_deflection() {
    // No flat, 1 m/s, the sleepers at 0.3 m + j·0.6 m and a = 2.72 m: the leading wheel at
    // midspan, the trailing one 2 cm past its sleeper. Both carry P0 at t = 0, and the rail under
    // each is the single load's static deflection at its place plus the other load's at the
    // spacing, from the periodic track's own receptance at 0 Hz (DiscreteTrack::receptance).
    let (p0, a, offset) = (1.0e5, 2.72, 0.3);
    let s = on_sleepers(json!({"speed_m_s": 1.0, "flat_shape": "none", "duration_s": 0.2,
        "sleeper_offset_m": offset, "axle_spacing_m": a}));
    let b = s.history.bogie.as_ref().unwrap();
    let (p, q) = (s.history.contact_force_n[0], b.other_wheel_contact_force_n[0]);
    assert!((p / p0 - 1.0).abs() < 1e-12 && (q / p0 - 1.0).abs() < 1e-12, "{p} and {q} N at t = 0");
    // Rolling at 1 m/s over 20 cm the forces stay at P0 to the rail's slow change under them.
    for (p, q) in s.history.contact_force_n.iter().zip(&b.other_wheel_contact_force_n) {
        assert!((p / p0 - 1.0).abs() < 1e-3 && (q / p0 - 1.0).abs() < 1e-3, "{p} and {q} N rolling slowly");
    }
    let case =
        Case::from_json(&json!({"support": "discrete", "sleeper_spacing_m": 0.6, "sleeper_offset_m": offset})).unwrap();
    let (problem, _) = case.resolve().unwrap();
    let track = wheelflat_core::track::discrete::DiscreteTrack::new(*problem.track(), 0.6, offset).unwrap();
    let g = |x: f64, xi: f64| track.receptance(x, xi, 0.0).re;
    let lead = p0 * (g(0.0, 0.0) + g(0.0, -a));
    let trail = p0 * (g(-a, -a) + g(-a, 0.0));
    let one = [p0 * g(0.0, 0.0), p0 * g(-a, -a)];
    let (w_lead, w_trail) = (s.history.rail_displacement_m[0], b.other_wheel_rail_displacement_m[0]);
    let errors = [w_lead / lead - 1.0, w_trail / trail - 1.0];
    println!("under the leading wheel {w_lead:e} m against {lead:e} m (one load: {:e}), trailing {w_trail:e} m against {trail:e} m (one load: {:e}): {errors:?}", one[0], one[1]);
    assert!(errors.iter().all(|e| e.abs() < 1e-3), "{errors:?}");
    // The places differ: midspan deflects more than above a sleeper, by more than the error.
    assert!((w_lead / w_trail - 1.0).abs() > 1e-3, "{w_lead} against {w_trail}");
    // And it is the superposition, not one load: the other's load lifts the rail by more than the error.
    for (w, one) in [(w_lead, one[0]), (w_trail, one[1])] {
        assert!((w / one - 1.0).abs() > 2e-3, "{w} against one load's {one}");
    }
}

#[test]
fn on_sleepers_the_methods_agree_on_both_wheels() {
    for v in [20.0, 40.0] {
        let fast = on_sleepers(json!({"speed_m_s": v, "flat_passages": 2}));
        let literal = on_sleepers(json!({"speed_m_s": v, "flat_passages": 2, "solver_method": "literal"}));
        for (what, a, b) in [
            ("peak_force_n", fast.summary.peak_force_n, literal.summary.peak_force_n),
            (
                "other_wheel_peak_force_n",
                fast.summary.other_wheel_peak_force_n,
                literal.summary.other_wheel_peak_force_n,
            ),
            ("other_wheel_min_force_n", fast.summary.other_wheel_min_force_n, literal.summary.other_wheel_min_force_n),
            ("peak_bending_moment_nm", fast.summary.peak_bending_moment_nm, literal.summary.peak_bending_moment_nm),
            ("peak_rail_seat_force_n", fast.summary.peak_rail_seat_force_n, literal.summary.peak_rail_seat_force_n),
        ] {
            println!("{v} m/s {what}: fast {a}, literal {b}");
            assert!((a / b - 1.0).abs() < 1e-4, "{v} m/s {what}: fast {a}, literal {b}");
        }
    }
}

#[test]
fn timoshenko_on_sleepers_far_apart_the_flat_wheel_hits_as_alone() {
    // A Timoshenko rail on sleepers at 40 m/s: with a 30 m spacing (Jf scaled with a²) the flat's
    // effect on the round wheel all but vanishes (what is left of its swing is the sleepers'
    // passing, the same without the flat) and the flat wheel's peak is that at 3 m to 3·10⁻³ (the
    // flat wheel leads, at the same places over the sleepers either way), and near the one-wheel
    // vehicle's on the same track.
    let swing = |s: &Solution| {
        let q = &s.history.bogie.as_ref().unwrap().other_wheel_contact_force_n;
        let from = q.len() / 4;
        q[from..].iter().fold(f64::NEG_INFINITY, |m, x| m.max(x.abs() - 1.0e5))
    };
    let timoshenko = json!({"speed_m_s": 40.0, "flat_passages": 2, "rail_model": "timoshenko"});
    let near = on_sleepers(timoshenko.clone());
    let mut far_case = timoshenko.clone();
    far_case.as_object_mut().unwrap().extend(
        json!({"axle_spacing_m": 30.0, "bogie_pitch_inertia_kg_m2": 4744.0 * 100.0}).as_object().unwrap().clone(),
    );
    let far = on_sleepers(far_case.clone());
    far_case.as_object_mut().unwrap().insert("flat_shape".to_string(), json!("none"));
    let far_round = on_sleepers(far_case);
    let round = |s: &Solution| s.history.bogie.as_ref().unwrap().other_wheel_contact_force_n.clone();
    let (with_flat, without) = (round(&far), round(&far_round));
    let from = with_flat.len() / 4;
    let effect = with_flat[from..].iter().zip(&without[from..]).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    let mut alone = timoshenko.clone();
    alone.as_object_mut().unwrap().extend(
        json!({"vehicle_model": "vehicle", "support": "discrete", "sleeper_spacing_m": 0.6,
            "hertz_constant_n_m1_5": 8.431831446e10})
        .as_object()
        .unwrap()
        .clone(),
    );
    let (problem, method) = Case::from_json(&alone).unwrap().resolve().unwrap();
    let one = solve(&problem, &method).unwrap();
    println!(
        "round wheel's largest |P − P0|: {} N at 3 m, {} N at 30 m, of which the flat's {effect} N; flat wheel's peak {} N (30 m: {} N, one wheel {} N)",
        swing(&near),
        swing(&far),
        near.summary.peak_force_n,
        far.summary.peak_force_n,
        one.summary.peak_force_n
    );
    assert!(swing(&near) > 2.0e4, "{}", swing(&near));
    // Measured: 1.3 kN against 25 kN (on the continuous track far less: the waves near the
    // pinned-pinned frequency travel far between sleepers).
    assert!(effect < 0.1 * swing(&near), "{effect} against {}", swing(&near));
    // Measured: +0.16% (the waves that reach the round wheel and come back).
    let change = far.summary.peak_force_n / near.summary.peak_force_n - 1.0;
    assert!(change.abs() < 3e-3, "the flat wheel's peak moves by {change:e}");
    // Measured −2.5%: the vehicles differ (a primary suspension and a frame against the paper's
    // suspension and body), and at 40 m/s on sleepers the flat leaves the rail and lands where the
    // wheel's fall takes it (on the Euler rail the study's table gives −0.3%).
    let alone = far.summary.peak_force_n / one.summary.peak_force_n - 1.0;
    assert!(alone.abs() < 0.05, "the bogie's flat wheel far from the other against one wheel: {alone:e}");
}
