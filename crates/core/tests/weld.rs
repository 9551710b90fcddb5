//! A dipped weld's P1 and P2 forces (docs/irregularities.md): against the independent reference's
//! dipped-weld rows, their trends with speed and depth, their absence without a dip, and the
//! bogie's trailing wheel meeting the same weld an axle spacing later.

use std::path::PathBuf;
use wheelflat_core::{Case, SolverMethod, Summary};

/// The summary of a run of `json` (a case's parameters), by its own method or the literal one.
fn run(json: &str, literal: bool) -> Summary {
    let (p, m) = Case::from_json_str(json).unwrap().resolve().unwrap();
    let m = if literal { m.with_solver(SolverMethod::Literal) } else { m };
    wheelflat_core::solve(&p, &m).unwrap().summary
}

/// A round wheel at `speed` over the cosine dip L × e at x0 = 5 m, until 20 ms after it.
fn weld(speed: f64, length_m: f64, depth_m: f64, extra: &str) -> Summary {
    let duration = (5.0 + length_m) / speed + 0.02;
    run(
        &format!(
            r#"{{"flat_shape": "none", "rail_dip_length_m": {length_m}, "rail_dip_depth_m": {depth_m},
                 "rail_dip_position_m": 5, "speed_m_s": {speed}, "duration_s": {duration}{extra}}}"#
        ),
        false,
    )
}

/// The reference's dipped-weld rows (case c: 0.5 m × 1 mm at x0 = 5 m, 10-40 m/s) give the first
/// two maxima of P after the wheel reaches the dip (prominence ≥ 0.5 % of P0). For this long dip
/// they are P1 and P2 by the windows of docs/irregularities.md: the forces within 0.2 %, the
/// times within two steps (80 µs).
#[test]
fn p1_and_p2_of_the_long_dip_are_the_references_first_two_peaks() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/reference/irregularity/irregularity.csv");
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut rows = 0;
    for line in lines.filter(|l| l.starts_with("c_dip")) {
        // The notes are quoted and hold commas.
        let (mut cells, mut cell, mut quoted) = (Vec::new(), String::new(), false);
        for c in line.chars() {
            match c {
                '"' => quoted = !quoted,
                ',' if !quoted => cells.push(std::mem::take(&mut cell)),
                c => cell.push(c),
            }
        }
        cells.push(cell);
        let get = |name: &str| cells[col(name)].parse::<f64>().unwrap();
        let (v, l, e, x0) =
            (get("speed_m_s"), get("rail_dip_length_m"), get("rail_dip_depth_m"), get("rail_dip_position_m"));
        assert_eq!(x0, 5.0);
        let s = weld(v, l, e, "");
        for (got, got_t, want, want_t) in [
            (s.p1_force_n, s.p1_time_s, get("first_peak_after_entry_n"), get("first_peak_after_entry_time_s")),
            (s.p2_force_n, s.p2_time_s, get("second_peak_after_entry_n"), get("second_peak_after_entry_time_s")),
        ] {
            println!("V = {v}: {got:.1} N at {got_t:.5} s, reference {want:.1} N at {want_t:.5} s");
            assert!((got / want - 1.0).abs() < 2e-3, "V = {v}: {got} vs {want}");
            assert!((got_t - want_t).abs() < 80e-6, "V = {v}: {got_t} vs {want_t}");
        }
        rows += 1;
    }
    assert_eq!(rows, 4);
}

/// What the two welds of studies/weld.json show (docs/irregularities.md's table), with numbers:
/// - the long dip (0.5 m × 1 mm): P1 > P2 at every speed, both rise with speed, P1 faster
///   (Jenkins' trend): from 15 to 35 m/s P1 gains 97 kN, P2 43 kN, nearly linearly (each 5 m/s
///   step of P1 within 30 % of the mean step: 26.5, 28.2, 24.3 and 18.1 kN);
/// - the short weld (50 mm × 0.2 mm): P1 is the contact resonance's peak, within about 1 ms of
///   the dip's start from 25 m/s on, and it grows with speed; P2 (the wheel and track on the
///   ballast) falls slowly with speed, the dip passing ever faster beside its period.
#[test]
fn p1_exceeds_p2_and_rises_with_speed() {
    let speeds = [15.0, 20.0, 25.0, 30.0, 35.0];
    let long: Vec<Summary> = speeds.iter().map(|&v| weld(v, 0.5, 0.001, "")).collect();
    for (v, s) in speeds.iter().zip(&long) {
        assert!(s.p1_force_n > s.p2_force_n + 5e3, "V = {v}: P1 {} P2 {}", s.p1_force_n, s.p2_force_n);
    }
    for w in long.windows(2) {
        assert!(w[1].p1_force_n > w[0].p1_force_n && w[1].p2_force_n > w[0].p2_force_n);
    }
    let gain = |f: fn(&Summary) -> f64| f(&long[4]) - f(&long[0]);
    let (p1_gain, p2_gain) = (gain(|s| s.p1_force_n), gain(|s| s.p2_force_n));
    println!("long dip, 15 to 35 m/s: P1 +{:.1} kN, P2 +{:.1} kN", p1_gain / 1e3, p2_gain / 1e3);
    assert!((95e3..99e3).contains(&p1_gain), "{p1_gain}");
    assert!((41e3..45e3).contains(&p2_gain), "{p2_gain}");
    let mean_step = p1_gain / 4.0;
    for w in long.windows(2) {
        let step = w[1].p1_force_n - w[0].p1_force_n;
        assert!((step / mean_step - 1.0).abs() < 0.3, "a P1 step of {step} beside a mean of {mean_step}");
    }
    let short: Vec<Summary> = [25.0, 30.0, 35.0, 40.0].iter().map(|&v| weld(v, 0.05, 0.0002, "")).collect();
    for (v, s) in [25.0, 30.0, 35.0, 40.0].iter().zip(&short) {
        let after_entry = s.p1_time_s - 5.0 / v;
        println!(
            "short weld, {v} m/s: P1 {:.1} kN at {:.2} ms, P2 {:.1} kN",
            s.p1_force_n / 1e3,
            1e3 * after_entry,
            s.p2_force_n / 1e3
        );
        assert!(after_entry > 0.0 && after_entry < 1.7e-3, "{after_entry}");
        assert!(s.p1_force_n > s.p2_force_n + 30e3);
    }
    for w in short.windows(2) {
        assert!(w[1].p1_force_n > w[0].p1_force_n && w[1].p2_force_n < w[0].p2_force_n);
    }
    // 40 m/s: P1 191.5 kN, P2 108.2 kN.
    assert!((short[3].p1_force_n - 191.5e3).abs() < 1e3 && (short[3].p2_force_n - 108.2e3).abs() < 1e3);
}

/// While the contact stays closed the model is linear in the rail's height but for the Hertz
/// spring's curvature: halving e of the short weld halves P1 − P0 to 1.5 % (0.505 at 20 m/s, 0.495
/// at 40 m/s), and P2 − P0 at 20 m/s (0.5125). (At 40 m/s P2 − P0 is only 4 kN, behind a
/// 90 kN P1 whose ringing the Hertz spring's curvature shapes: 0.557 there, not tested.)
#[test]
fn a_small_dips_forces_scale_with_its_depth() {
    let p0 = 100e3;
    for v in [20.0, 40.0] {
        let (a, b) = (weld(v, 0.05, 0.0001, ""), weld(v, 0.05, 0.00005, ""));
        let mut pairs = vec![(a.p1_force_n, b.p1_force_n)];
        if v == 20.0 {
            pairs.push((a.p2_force_n, b.p2_force_n));
        }
        for (x, y) in pairs {
            let ratio = (y - p0) / (x - p0);
            println!("V = {v}: (P - P0) at half the depth / at the depth = {ratio:.4}");
            assert!((ratio - 0.5).abs() < 0.015, "{ratio}");
        }
        assert!((a.p1_time_s - b.p1_time_s).abs() < 1e-5, "the same peak, to a quarter step");
    }
}

/// Without a dip, P1 and P2 are NaN (null in JSON); with one the run does not reach, too.
#[test]
fn no_dip_no_p1_or_p2() {
    let s = run(r#"{"flat_shape": "none", "speed_m_s": 20, "duration_s": 0.3}"#, false);
    assert!(s.p1_force_n.is_nan() && s.p1_time_s.is_nan() && s.p2_force_n.is_nan() && s.p2_time_s.is_nan());
    let flat = run(r#"{"speed_m_s": 20}"#, false);
    assert!(flat.p1_force_n.is_nan() && flat.peak_force_n > 150e3);
    let names = Summary::NAMES;
    assert!(["p1_force_n", "p1_time_s", "p2_force_n", "p2_time_s"].iter().all(|n| names.contains(n)));
}

/// The literal method gives the fast method's P1 and P2 (the fast method solves every step on the
/// dip and after it while P changes).
#[test]
fn both_methods_give_the_same_p1_and_p2() {
    for (l, e) in [(0.5, 0.001), (0.05, 0.0002)] {
        let json = format!(
            r#"{{"flat_shape": "none", "rail_dip_length_m": {l}, "rail_dip_depth_m": {e}, "rail_dip_position_m": 5, "speed_m_s": 30, "duration_s": 0.2}}"#
        );
        let (fast, literal) = (run(&json, false), run(&json, true));
        for (a, b) in [(fast.p1_force_n, literal.p1_force_n), (fast.p2_force_n, literal.p2_force_n)] {
            assert!((a / b - 1.0).abs() < 1e-4, "{a} vs {b}");
        }
        assert!((fast.p1_time_s - literal.p1_time_s).abs() < 1e-6);
    }
}

/// A bogie (two wheels a = 3 m apart on one rail): the trailing wheel meets the weld a/V after the
/// leading one. With the wheels round, `flat_wheel` says whose force the summary takes: the
/// trailing wheel's P1 comes a/V = 0.1 s later at 30 m/s (to a step), its size within 1 % of the
/// leading wheel's (the rail ahead of it already bent by the leading wheel 3 m away is all
/// that differs).
#[test]
fn the_bogies_trailing_wheel_meets_the_weld_an_axle_spacing_later() {
    let json = |wheel: &str| {
        format!(
            r#"{{"vehicle_model": "bogie", "flat_wheel": "{wheel}", "flat_shape": "none", "rail_dip_length_m": 0.05,
                 "rail_dip_depth_m": 0.0002, "rail_dip_position_m": 5, "speed_m_s": 30, "duration_s": 0.32,
                 "time_quadrature": "product", "green_max_frequency_hz": 10000}}"#
        )
    };
    let (lead, trail) = (run(&json("leading"), false), run(&json("trailing"), false));
    let later = trail.p1_time_s - lead.p1_time_s;
    println!(
        "leading P1 {:.1} kN at {:.5} s; trailing {:.1} kN at {:.5} s",
        lead.p1_force_n / 1e3,
        lead.p1_time_s,
        trail.p1_force_n / 1e3,
        trail.p1_time_s
    );
    assert!((later - 3.0 / 30.0).abs() < 40e-6, "{later}");
    assert!((trail.p1_force_n / lead.p1_force_n - 1.0).abs() < 0.01);
    assert!((lead.p1_time_s - 5.0 / 30.0) < 1.7e-3 && lead.p1_force_n > 140e3);
}
