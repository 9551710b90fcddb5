//! The accuracy of the default numerics (issue 21 §2): a Δt and f_max refinement study of the peak
//! force and the track loads' peaks, on the paper's flat, one flat passage per run.
//!
//! The reference is the corrected quadrature refined to Δt = 10 µs and f_max = 40 kHz; the study
//! shows that it is converged (its last refinement moves every peak by far less than the target),
//! that the defaults are within 0.1% of it at every speed tried for both rails and both methods,
//! and that the paper's product rule at the paper's settings is not (which is why the default
//! changed), while a run pinned to it keeps the engine 0.3.0's bits.

use wheelflat_core::{solve, Case, Summary};

fn summary(json: &str) -> Summary {
    let (p, m) = Case::from_json_str(json).expect("valid case").resolve().expect("resolves");
    solve(&p, &m).expect("solves").summary
}

/// The peaks the target is about: the force and the three loads at the contact.
fn peaks(s: &Summary) -> [(&'static str, f64); 4] {
    [
        ("peak_force_n", s.peak_force_n),
        ("peak_bending_moment_nm", s.peak_bending_moment_nm),
        ("peak_pad_force_n_m", s.peak_pad_force_n_m),
        ("peak_ballast_force_n_m", s.peak_ballast_force_n_m),
    ]
}

/// The largest relative difference of the peaks, and which.
fn worst(a: &Summary, b: &Summary) -> (f64, &'static str) {
    peaks(a).iter().zip(peaks(b)).map(|((n, x), (_, y))| ((x / y - 1.0).abs(), *n)).fold((0.0, ""), |m, e| {
        if e.0 > m.0 {
            e
        } else {
            m
        }
    })
}

fn run(speed: f64, rail: &str, extra: &str) -> Summary {
    summary(&format!(r#"{{"speed_m_s": {speed}, "flat_passages": 1, "rail_model": "{rail}"{extra}}}"#))
}

#[test]
fn the_defaults_are_within_a_thousandth_of_the_converged_peaks() {
    // Measured (worst of the four peaks, either method): Euler 0.002% at 10 m/s, 0.036% at 25 m/s,
    // 0.057% at 40 m/s (the bending moment); Timoshenko 0.002%, 0.005%, 0.011%.
    for rail in ["euler", "timoshenko"] {
        for speed in [10.0, 25.0, 40.0] {
            let fine = run(speed, rail, r#", "time_step_s": 1e-5, "green_max_frequency_hz": 40000"#);
            // The reference is converged: from Δt = 20 µs at 20 kHz to 10 µs at 40 kHz every peak
            // moves by at most 0.03% (measured 0.005-0.027%).
            let half = run(speed, rail, r#", "time_step_s": 2e-5, "green_max_frequency_hz": 20000"#);
            let (step, which) = worst(&half, &fine);
            assert!(step < 3e-4, "{rail} {speed} m/s: the reference's last refinement moves {which} by {step:e}");
            for method in ["fast", "literal"] {
                let default = run(speed, rail, &format!(r#", "solver_method": "{method}""#));
                let (error, which) = worst(&default, &fine);
                println!("{rail} {speed} m/s {method}: {which} off by {:.4}%", 100.0 * error);
                assert!(error < 1e-3, "{rail} {speed} m/s {method}: {which} off by {:.4}%", 100.0 * error);
            }
        }
    }
}

#[test]
fn the_paper_product_rule_is_off_at_speed_and_pinned_keeps_its_bits() {
    // The engine 0.3.0 at its defaults (the product rule, 40 µs, 10 kHz) at 40 m/s: its peak force
    // as that engine printed it, bit for bit.
    let pinned = run(40.0, "euler", r#", "time_quadrature": "product", "green_max_frequency_hz": 10000"#);
    assert_eq!(pinned.peak_force_n, 298376.749431901);
    assert_eq!(pinned.peak_bending_moment_nm, 29983.343715186464);
    let fine = run(40.0, "euler", r#", "time_step_s": 1e-5, "green_max_frequency_hz": 40000"#);
    // +0.82% on the force, +0.70% on the moment against the converged value.
    let (error, which) = worst(&pinned, &fine);
    assert!(error > 5e-3, "{which}: {error:e}");
    // And the corrected quadrature with the old numbers pinned too (40 µs, 10 kHz) is within 0.05%.
    let corrected = run(40.0, "euler", r#", "green_max_frequency_hz": 10000"#);
    assert!((corrected.peak_force_n / fine.peak_force_n - 1.0).abs() < 5e-4);
}

/// A fresh flat's corners kink the contact force inside a step; at 40 µs and 10 kHz its peaks were
/// up to 0.22% off, so the automatic settings take 20 µs and 20 kHz for it from 10 m/s on.
#[test]
fn a_fresh_flat_at_the_automatic_settings_is_within_a_thousandth() {
    // Measured (worst of the four peaks): 40 mm at 20 m/s 0.218% at 40 µs and 10 kHz, 0.019% at
    // the automatic 20 µs and 20 kHz; 80 mm at 40 m/s 0.143% at 40 µs and 10 kHz (0.195% at
    // 40 µs and 20 kHz, the earlier automatic settings there), 0.040%.
    for (length, speed, was) in [(0.04, 20.0, 2e-3), (0.08, 40.0, 1.2e-3)] {
        let fresh = |extra: &str| {
            let json = format!(
                r#"{{"speed_m_s": {speed}, "flat_passages": 1, "flat_shape": "fresh", "flat_length_m": {length}{extra}}}"#
            );
            let case = Case::from_json_str(&json).expect("valid case");
            (case.time_step_s(), case.max_frequency_hz(), summary(&json))
        };
        let (dt, f_max, automatic) = fresh("");
        assert_eq!((dt, f_max), (2e-5, 20_000.0), "the automatic settings of a fresh flat");
        let (_, _, fine) = fresh(r#", "time_step_s": 1e-5, "green_max_frequency_hz": 40000"#);
        let (error, which) = worst(&automatic, &fine);
        println!("fresh {length} m at {speed} m/s: {which} off by {:.4}%", 100.0 * error);
        assert!(error < 1e-3, "fresh {length} m at {speed} m/s: {which} off by {:.4}%", 100.0 * error);
        // The paper's settings pinned: what the rule is for.
        let (dt, _, pinned) = fresh(r#", "time_step_s": 4e-5, "green_max_frequency_hz": 10000"#);
        assert_eq!(dt, 4e-5);
        let (error, which) = worst(&pinned, &fine);
        assert!(error > was, "fresh {length} m at {speed} m/s, 40 µs pinned: {which} off by {:.4}%", 100.0 * error);
    }
}

#[test]
fn each_part_of_the_corrected_quadrature_converges_faster_than_the_product_rule() {
    // Δt alone at 10 kHz, 40 m/s: the product rule's error falls as Δt² (+0.81% at 40 µs), the
    // corrected one's is already 0.003% at 40 µs (its Δt error is of higher order).
    let at = |dt: f64, q: &str| {
        run(
            40.0,
            "euler",
            &format!(r#", "time_step_s": {dt}, "green_max_frequency_hz": 10000, "time_quadrature": "{q}""#),
        )
        .peak_force_n
    };
    let (p40, p20, p10) = (at(4e-5, "product"), at(2e-5, "product"), at(1e-5, "product"));
    let ratio = (p40 - p20) / (p20 - p10);
    assert!((ratio - 4.0).abs() < 0.5, "product rule: second order in Δt, steps' ratio {ratio}");
    let (c40, c10) = (at(4e-5, "corrected"), at(1e-5, "corrected"));
    assert!((c40 / c10 - 1.0).abs() < 1e-4, "corrected: {c40} at 40 µs, {c10} at 10 µs");
    assert!((p40 / p10 - 1.0).abs() > 3e-3, "product: {p40} at 40 µs, {p10} at 10 µs");
}

/// The corrected taps cost the fast method nothing in its time loop: their body (past the
/// extrapolated sharp start, `EXTRAPOLATED_LAGS`) is fitted by as few exponential terms as the
/// product rule's, on both rails (extrapolating the body too had needed twice the terms on the
/// Euler rail and found no fit at all on the Timoshenko rail).
#[test]
fn the_corrected_taps_fit_with_as_few_terms_as_the_product_rules() {
    use wheelflat_core::solver::track_fast::{FastTrack, FitSettings};
    use wheelflat_core::track::{Quadrature, EXTRAPOLATED_LAGS};
    use wheelflat_core::TrackGreen;
    for rail in ["euler", "timoshenko"] {
        for speed in [5.0, 15.0, 40.0] {
            let case = format!(r#"{{"speed_m_s": {speed}, "rail_model": "{rail}"}}"#);
            let (problem, method) = Case::from_json_str(&case).unwrap().resolve().unwrap();
            let settings = FitSettings::for_track(problem.track());
            assert!(EXTRAPOLATED_LAGS <= settings.head, "the fitted body starts after the extrapolated lags");
            let green =
                TrackGreen::new(problem.track(), method.green_max_frequency_hz(), method.green_frequency_step_hz());
            let terms = |q: Quadrature| {
                let moving = green.moving_with(q, speed, method.time_step_s(), method.green_horizon_s());
                let fast = FastTrack::with_settings(&moving, &settings);
                let report = fast.fit().unwrap_or_else(|e| panic!("{rail} at {speed} m/s, {q:?}: no fit: {e}")).clone();
                report.real_poles + 2 * report.complex_pairs
            };
            let (corrected, product) = (terms(Quadrature::Corrected), terms(Quadrature::Product));
            assert!(
                corrected <= product + 4,
                "{rail} at {speed} m/s: {corrected} real terms for the corrected taps, {product} for the product rule's"
            );
        }
    }
}

/// The peaks of a bogie's run the target is about: both wheels' forces and the three loads at the
/// flat wheel.
fn bogie_peaks(s: &Summary) -> [(&'static str, f64); 5] {
    [
        ("peak_force_n", s.peak_force_n),
        ("other_wheel_peak_force_n", s.other_wheel_peak_force_n),
        ("peak_bending_moment_nm", s.peak_bending_moment_nm),
        ("peak_pad_force_n_m", s.peak_pad_force_n_m),
        ("peak_ballast_force_n_m", s.peak_ballast_force_n_m),
    ]
}

/// The largest relative difference of a bogie's peaks, and which.
fn bogie_worst(a: &Summary, b: &Summary) -> (f64, &'static str) {
    bogie_peaks(a).iter().zip(bogie_peaks(b)).map(|((n, x), (_, y))| ((x / y - 1.0).abs(), *n)).fold(
        (0.0, ""),
        |m, e| {
            if e.0 > m.0 {
                e
            } else {
                m
            }
        },
    )
}

fn bogie(speed: f64, rail: &str, extra: &str) -> Summary {
    run(speed, rail, &format!(r#", "vehicle_model": "bogie"{extra}"#))
}

#[test]
fn a_bogie_at_the_defaults_is_within_a_thousandth_of_the_converged_peaks() {
    // The flat leading, on the continuous foundation. Measured (worst of the five peaks, the fast
    // method, against Δt = 10 µs at 40 kHz): Euler 0.038% at 10 m/s, 0.063% at 25 m/s, 0.046%
    // at 40 m/s (each the bending moment); Timoshenko 0.003%, 0.002%, 0.015% (the round wheel's
    // peak at 40 m/s). The last case has the axle spacing at 2 m: at 40 m/s the rail under the
    // trailing wheel passes the leading wheel's impulse's place at 50 ms, inside the horizon, where
    // the cross kernel's taps are split at its kink.
    let cases = [
        ("euler", 10.0, ""),
        ("euler", 25.0, ""),
        ("euler", 40.0, ""),
        ("timoshenko", 10.0, ""),
        ("timoshenko", 25.0, ""),
        ("timoshenko", 40.0, ""),
        ("euler", 40.0, r#", "axle_spacing_m": 2.0"#),
    ];
    for (rail, speed, extra) in cases {
        let fine = bogie(speed, rail, &format!(r#", "time_step_s": 1e-5, "green_max_frequency_hz": 40000{extra}"#));
        // The reference is converged: from Δt = 20 µs at 20 kHz to 10 µs at 40 kHz every peak
        // moves by at most 0.03% (measured at most 0.018%).
        let half = bogie(speed, rail, &format!(r#", "time_step_s": 2e-5, "green_max_frequency_hz": 20000{extra}"#));
        let (step, which) = bogie_worst(&half, &fine);
        assert!(step < 3e-4, "{rail} {speed} m/s{extra}: the reference's last refinement moves {which} by {step:e}");
        let fast = bogie(speed, rail, extra);
        let literal = bogie(speed, rail, &format!(r#", "solver_method": "literal"{extra}"#));
        for (method, default) in [("fast", &fast), ("literal", &literal)] {
            let (error, which) = bogie_worst(default, &fine);
            println!("bogie, {rail} {speed} m/s{extra} {method}: {which} off by {:.4}%", 100.0 * error);
            assert!(error < 1e-3, "bogie, {rail} {speed} m/s{extra} {method}: {which} off by {:.4}%", 100.0 * error);
        }
        // The two methods agree within 10⁻⁴ on both wheels' peaks and the moment.
        for (name, f, l) in [
            ("peak_force_n", fast.peak_force_n, literal.peak_force_n),
            ("other_wheel_peak_force_n", fast.other_wheel_peak_force_n, literal.other_wheel_peak_force_n),
            ("peak_bending_moment_nm", fast.peak_bending_moment_nm, literal.peak_bending_moment_nm),
        ] {
            assert!((f / l - 1.0).abs() < 1e-4, "bogie, {rail} {speed} m/s{extra}: {name} {f} fast, {l} literal");
        }
    }
}

#[test]
fn a_bogie_by_the_product_rule_is_off_at_speed_and_pinned_keeps_its_bits() {
    // The bogie by the product rule at 10 kHz (its numerics before the corrected quadrature, and
    // studies/bogie.json's): the bits it gave then, and +0.84% on the flat wheel's peak against
    // the converged value at 40 m/s.
    let product = r#", "time_quadrature": "product", "green_max_frequency_hz": 10000"#;
    let pinned = bogie(40.0, "euler", product);
    assert_eq!(pinned.peak_force_n, 299533.8132237669);
    assert_eq!(pinned.other_wheel_peak_force_n, 125111.9560176433);
    assert_eq!(pinned.peak_bending_moment_nm, 30234.234317059563);
    let fine = bogie(40.0, "euler", r#", "time_step_s": 1e-5, "green_max_frequency_hz": 40000"#);
    let error = pinned.peak_force_n / fine.peak_force_n - 1.0;
    assert!(error > 5e-3, "the product rule's peak {:.3}% off", 100.0 * error);
}

/// The cross kernels need no extrapolation of the frequency cut: away from the load they have no
/// sharp start, so what the cut leaves out of them is the high frequencies' waves, which a force
/// as smooth as an impact's hardly excites. Measured on the response to a raised-cosine pulse of
/// 1 ms (the paper's flat passes in 1.8 ms at 40 m/s) at 40 m/s, relative to the own kernel's
/// peak response: the own kernel's (extrapolated) changes by 7·10⁻⁵ (Euler) and 1.6·10⁻⁴
/// (Timoshenko) from 10 to 20 kHz, the cross kernels' by at most 3·10⁻⁵ at any doubling, and not
/// as a power of f_max (the Euler rail's from 20 to 40 kHz is larger than from 10 to 20).
#[test]
fn a_bogies_cross_kernels_need_no_extrapolation_of_the_frequency_cut() {
    use wheelflat_core::track::{Quadrature, Response};
    use wheelflat_core::TrackGreen;
    for rail in ["euler", "timoshenko"] {
        let (problem, method) =
            Case::from_json_str(&format!(r#"{{"rail_model": "{rail}"}}"#)).unwrap().resolve().unwrap();
        let (dt, horizon, a, v) = (method.time_step_s(), method.green_horizon_s(), 3.0, 40.0);
        let width = (1.0e-3 / dt).round() as usize;
        let pulse: Vec<f64> =
            (0..=width).map(|j| 0.5 * (1.0 - (2.0 * std::f64::consts::PI * j as f64 / width as f64).cos())).collect();
        let response = |f_max: f64, offset: f64| -> Vec<f64> {
            let green = TrackGreen::new(problem.track(), f_max, method.green_frequency_step_hz());
            let k = if offset == 0.0 {
                green.moving_with(Quadrature::Corrected, v, dt, horizon)
            } else {
                let mut k = green.moving_at_offset_with(
                    Quadrature::Corrected,
                    &[Response::RailDisplacement],
                    v,
                    dt,
                    horizon,
                    offset,
                );
                k.remove(0)
            };
            let taps = k.taps.unwrap();
            (0..taps.len()).map(|n| (0..=n.min(width)).map(|j| pulse[j] * taps[n - j]).sum()).collect()
        };
        let peak = response(40_000.0, 0.0).iter().fold(0.0_f64, |m, y| m.max(y.abs()));
        let change = |offset: f64, lo: f64, hi: f64| {
            let (y, z) = (response(lo, offset), response(hi, offset));
            y.iter().zip(z).fold(0.0_f64, |m, (y, z)| m.max((y - z).abs())) / peak
        };
        for offset in [0.0, a, -a] {
            let changes = [change(offset, 10_000.0, 20_000.0), change(offset, 20_000.0, 40_000.0)];
            println!("{rail}, offset {offset} m: 10 → 20 kHz {:.2e}, 20 → 40 kHz {:.2e}", changes[0], changes[1]);
            if offset != 0.0 {
                // At most 0.005% of the own response (measured at most 0.003%) however the band grows:
                // a twentieth of the target, and no power of f_max to extrapolate by.
                for c in changes {
                    assert!(c < 5e-5, "{rail}, offset {offset} m: the cross kernel's response changes by {c:e}");
                }
            }
        }
    }
}

/// The peaks a run on sleepers reports: the force, the bending moment and the sleepers' largest
/// rail-seat and ballast forces.
fn sleeper_peaks(s: &Summary) -> [(&'static str, f64); 4] {
    [
        ("peak_force_n", s.peak_force_n),
        ("peak_bending_moment_nm", s.peak_bending_moment_nm),
        ("peak_rail_seat_force_n", s.peak_rail_seat_force_n),
        ("peak_ballast_force_n", s.peak_ballast_force_n),
    ]
}

/// The refinement study on discrete sleepers (Euler and Timoshenko rails, 10, 25 and 40 m/s, the
/// paper flat, one passage): the defaults (the corrected quadrature's exact taps of the bay's and
/// the sleepers' kernels, the force's interpolation corrected for the contact, the moment and the
/// sleepers' forces, Δt = 40 µs, f_max = 10 kHz) against the reference Δt = 20 µs at
/// f_max = 25 kHz (the sleepers' kernels are sampled, so Δt ≤ 1/(2 f_max); 25 kHz is about the
/// highest the default 0.6 m bay allows the Euler rail), whose own refinement to 10 µs moves every
/// peak by at most 0.04% (measured, docs/numerics.md: too slow to run here).
///
/// Measured against 10 µs at 25 kHz: within 0.1% but for the Timoshenko rail's bending moment at
/// 40 m/s (−0.135%; −0.095% against this reference) and its rail-seat force there (+0.102%;
/// +0.060%): the moment's frequency cut (−0.08%)
/// and a Δt residual (−0.06%) not found yet, the rail-seat force's cut (+0.09%). Those two are
/// asserted within 0.2%, so that the test holds them where they are. The Euler rail's rail-seat
/// force at 40 m/s, −0.15% before its interpolation was corrected, is −0.02%.
#[test]
fn on_sleepers_the_defaults_are_within_a_thousandth_but_the_timoshenko_rails_two_peaks_at_40_m_s() {
    let run = |speed: f64, rail: &str, extra: &str| {
        let s = summary(&format!(
            r#"{{"speed_m_s": {speed}, "flat_passages": 1, "rail_model": "{rail}", "support": "discrete"{extra}}}"#
        ));
        sleeper_peaks(&s)
    };
    let reference = r#", "time_step_s": 2e-5, "green_max_frequency_hz": 25000"#;
    for rail in ["euler", "timoshenko"] {
        for speed in [10.0, 25.0, 40.0] {
            let converged = run(speed, rail, reference);
            // The literal method is the fast one to 10⁻⁶ on sleepers (`discrete_solver.rs`): once.
            let methods: &[&str] = if speed == 40.0 && rail == "euler" { &["fast", "literal"] } else { &["fast"] };
            for method in methods {
                let default = run(speed, rail, &format!(r#", "solver_method": "{method}""#));
                for ((name, got), (_, want)) in default.iter().zip(converged) {
                    let error = got / want - 1.0;
                    println!("{rail} {speed} m/s {method}: {name} {:+.4}%", 100.0 * error);
                    let known = speed == 40.0
                        && rail == "timoshenko"
                        && matches!(*name, "peak_rail_seat_force_n" | "peak_bending_moment_nm");
                    let tolerance = if known { 2e-3 } else { 1e-3 };
                    assert!(
                        error.abs() < tolerance,
                        "{rail} {speed} m/s {method}: {name} off by {:+.4}%",
                        100.0 * error
                    );
                }
            }
        }
    }
}

/// Where the rule for a tread with corners applies, and where it does not.
#[test]
fn the_automatic_time_step_is_the_papers_but_for_a_fresh_flat_at_speed() {
    let settings = |json: &str| {
        let case = Case::from_json_str(json).expect("valid case");
        (case.time_step_s(), case.max_frequency_hz())
    };
    assert_eq!(settings(r#"{"speed_m_s": 40}"#), (4e-5, 20_000.0));
    assert_eq!(settings(r#"{"speed_m_s": 20}"#), (4e-5, 10_000.0));
    assert_eq!(settings(r#"{"speed_m_s": 9.9, "flat_shape": "fresh"}"#), (4e-5, 10_000.0));
    assert_eq!(settings(r#"{"speed_m_s": 10, "flat_shape": "fresh"}"#), (2e-5, 20_000.0));
    // Pinned: an explicit step, or the product rule, keeps the paper's numerics.
    assert_eq!(settings(r#"{"speed_m_s": 20, "flat_shape": "fresh", "time_step_s": 4e-5}"#), (4e-5, 20_000.0));
    assert_eq!(settings(r#"{"speed_m_s": 20, "flat_shape": "fresh", "time_quadrature": "product"}"#), (4e-5, 10_000.0));
    // On sleepers too, where the bay allows 20 kHz (the longest bay falls as the band rises:
    // 0.73 m for the Euler rail at 20 kHz, 1.03 m at 10 kHz); past it the band stays 10 kHz.
    assert_eq!(settings(r#"{"speed_m_s": 20, "flat_shape": "fresh", "support": "discrete"}"#), (2e-5, 20_000.0));
    let long = r#"{"speed_m_s": 20, "flat_shape": "fresh", "support": "discrete", "sleeper_spacing_m": 0.8}"#;
    assert_eq!(settings(long), (2e-5, 10_000.0));
    assert_eq!(settings(r#"{"speed_m_s": 20, "support": "discrete"}"#), (4e-5, 10_000.0));
    // The method takes it, and the summary's case echoes it.
    let case = Case::from_json_str(r#"{"speed_m_s": 20, "flat_shape": "fresh"}"#).expect("valid case");
    assert_eq!(case.resolve().expect("resolves").1.time_step_s(), 2e-5);
    assert_eq!(case.to_json()["time_step_s"], 2e-5);
}

/// The peaks of a bogie's run on sleepers: both wheels' forces, and the bending moment and the
/// sleepers' largest rail-seat and ballast forces at the flat wheel (from both wheels' forces).
fn bogie_sleeper_peaks(s: &Summary) -> [(&'static str, f64); 5] {
    [
        ("peak_force_n", s.peak_force_n),
        ("other_wheel_peak_force_n", s.other_wheel_peak_force_n),
        ("peak_bending_moment_nm", s.peak_bending_moment_nm),
        ("peak_rail_seat_force_n", s.peak_rail_seat_force_n),
        ("peak_ballast_force_n", s.peak_ballast_force_n),
    ]
}

/// The refinement study of a bogie on sleepers (d = 0.6 m, the flat leading, one passage, Euler
/// and Timoshenko rails at 10, 25 and 40 m/s): the defaults (the corrected quadrature, as for one
/// wheel: the exact taps of the own, cross and sleepers' kernels and the force's interpolation
/// corrected at both wheels and in the moment; Δt = 40 µs, f_max = 10 kHz) against Δt = 20 µs at
/// f_max = 25 kHz, by the literal method (its sums are the fast method's to the rounding and it
/// needs no fit: the quicker reference).
///
/// Measured against Δt = 10 µs at 25 kHz (docs/numerics.md; too slow to run here), of which this
/// reference is within 0.062%: within 0.1% but for the Timoshenko rail's moment at 40 m/s
/// (−0.210%; −0.148% against this reference) and at 10 m/s (−0.113%; −0.075%), the frequency
/// cut's residual (the one wheel's moment at 40 m/s is off likewise). The sleepers' forces are
/// convolved from each wheel's corrected force (the Euler rail's rail-seat force at 40 m/s:
/// −0.040%, −0.055% against this reference; −0.159% and −0.150% before). The one peak off by
/// more than 0.1% here is asserted within its measured bound, named.
#[test]
fn a_bogie_on_sleepers_at_the_defaults_is_within_a_thousandth_but_the_timoshenko_moment_at_40_m_s() {
    let run = |speed: f64, rail: &str, extra: &str| {
        let s = summary(&format!(
            r#"{{"speed_m_s": {speed}, "flat_passages": 1, "rail_model": "{rail}", "support": "discrete",
                "vehicle_model": "bogie"{extra}}}"#
        ));
        bogie_sleeper_peaks(&s)
    };
    let reference = r#", "time_step_s": 2e-5, "green_max_frequency_hz": 25000, "solver_method": "literal""#;
    // The peaks the frequency cut leaves off by more than 0.1% (the one wheel's too: the
    // sleepers' kernels do not extrapolate it yet), each with its measured error against this
    // reference and a bound just above it.
    let known: &[(&str, f64, &str, f64)] = &[("timoshenko", 40.0, "peak_bending_moment_nm", 1.7e-3)];
    for rail in ["euler", "timoshenko"] {
        for speed in [10.0, 25.0, 40.0] {
            let converged = run(speed, rail, reference);
            // The literal method is the fast one to 10⁻⁷ on sleepers: once, and both wheels'
            // peaks within 10⁻⁴.
            let methods: &[&str] = if speed == 40.0 && rail == "euler" { &["fast", "literal"] } else { &["fast"] };
            let mut by_method = Vec::new();
            for method in methods {
                let default = run(speed, rail, &format!(r#", "solver_method": "{method}""#));
                for ((name, got), (_, want)) in default.iter().zip(converged) {
                    let error = got / want - 1.0;
                    println!("bogie on sleepers, {rail} {speed} m/s {method}: {name} {:+.4}%", 100.0 * error);
                    let tolerance =
                        known.iter().find(|k| (k.0, k.1, k.2) == (rail, speed, *name)).map_or(1e-3, |k| k.3);
                    assert!(
                        error.abs() < tolerance,
                        "bogie on sleepers, {rail} {speed} m/s {method}: {name} off by {:+.4}%",
                        100.0 * error
                    );
                }
                by_method.push(default);
            }
            if let [fast, literal] = &by_method[..] {
                for ((name, f), (_, l)) in fast.iter().zip(literal).take(2) {
                    assert!((f / l - 1.0).abs() < 1e-4, "{rail} {speed} m/s: {name} {f} fast, {l} literal");
                }
            }
        }
    }
}

/// A bogie on sleepers pinned to the product rule keeps its bits (its numerics before the
/// corrected quadrature, and studies/bogie.json's), and the defaults move its peaks.
#[test]
fn a_bogie_on_sleepers_by_the_product_rule_keeps_its_bits() {
    let case = r#"{"speed_m_s": 40, "flat_passages": 1, "support": "discrete", "vehicle_model": "bogie"}"#;
    let pinned = summary(&case.replace('}', r#", "time_quadrature": "product"}"#));
    assert_eq!(pinned.peak_force_n, 297131.4804566217);
    assert_eq!(pinned.other_wheel_peak_force_n, 133902.34111084766);
    assert_eq!(pinned.peak_bending_moment_nm, 31169.83090013948);
    assert_eq!(pinned.peak_rail_seat_force_n, 146086.0546730395);
    let default = summary(case);
    let change = default.peak_force_n / pinned.peak_force_n - 1.0;
    assert!(change < -2e-3, "the corrected quadrature moves the flat wheel's peak by {change:e}");
}
