//! The wheel and rail irregularities (docs/irregularities.md): the exact rolling geometry of a
//! tread against the reference's facts (tests/data/reference/irregularity/README.md), the rail's
//! dip and profile, and the contact deflection δ = z_w − w − z_r + η through the solver.

use std::f64::consts::PI;
use std::path::PathBuf;
use wheelflat_core::{Case, Flat, FlatShape, Problem};

const R: f64 = 0.42;

fn profile_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/reference/irregularity/profiles").join(name)
}

/// A case with `json`'s parameters and the wheel profile's text loaded.
fn with_wheel(json: &str, text: &str) -> Problem {
    let mut case = Case::from_json_str(json).unwrap();
    case.load_file("wheel_profile_file", text).unwrap();
    case.resolve().unwrap().0
}

fn reference_wheel(name: &str, extra: &str) -> Problem {
    let text = std::fs::read_to_string(profile_path(name)).unwrap();
    with_wheel(&format!(r#"{{"flat_shape": "profile", "wheel_profile_file": "{name}"{extra}}}"#), &text)
}

/// Δr(θ) tabulated as CSV text at `n` angles over [0, 2π).
fn table_text(n: usize, dr: impl Fn(f64) -> f64) -> String {
    let mut s = String::from("angle_rad,radius_deviation_m\n");
    for i in 0..n {
        let th = 2.0 * PI * i as f64 / n as f64;
        s += &format!("{th:e},{:e}\n", dr(th));
    }
    s
}

/// A rounded flat read as Δr: −(e/2)(1 − cos(2πRθ/L)) for 0 ≤ Rθ ≤ L, finely tabulated there.
fn rounded_as_dr(length_m: f64, depth_m: f64) -> String {
    let mut s = String::from("angle_rad,radius_deviation_m\n");
    let n = 4000;
    let end = length_m / R;
    for i in 0..=n {
        let th = end * i as f64 / n as f64;
        let dr = -0.5 * depth_m * (1.0 - (2.0 * PI * R * th / length_m).cos());
        s += &format!("{th:e},{dr:e}\n");
    }
    s += "3.0,0\n";
    s
}

#[test]
fn a_chord_profile_rolls_as_the_fresh_flat() {
    let v = 10.0;
    let p = reference_wheel("wheel_chord_flat_72mm.csv", "");
    let fresh = Flat::new(FlatShape::Fresh, 0.072, Flat::fresh_depth(R, 0.072), R, 0.1).unwrap();
    let e = p.excitation();
    let mut worst = 0.0_f64;
    for i in 0..=20000 {
        let s = -0.01 + 0.09 * i as f64 / 20000.0;
        let t = 0.1 + s / v;
        worst = worst.max((e.drop_at(t, v) - fresh.drop_at(t, v)).abs());
    }
    assert!(worst < 1e-7, "the chord profile's drop is {worst:e} m from the fresh flat's");
    // The deepest point: R − sqrt(R² − l²) = 1.5457 mm at mid-flat.
    let o = e.outline().unwrap();
    assert!((o.max_drop_m() - 1.5457014e-3).abs() < 1e-7, "{}", o.max_drop_m());
    // The span the passages wait for, 2R·asin(l/R), and the rolled length of a turn, 0.09 mm short.
    assert!((p.flat().length_m() - 0.072088456025).abs() < 1e-9, "{}", p.flat().length_m());
    let short = 2.0 * PI * R - o.perimeter_m();
    assert!((short - (2.0 * R * (0.036 / R).asin() - 0.072)).abs() < 1e-9, "{short:e}");
    // Round elsewhere: the drop is exactly 0 half a turn on, and the idle check agrees.
    assert_eq!(e.drop_at(0.1 + 1.3 / v, v), 0.0);
    assert!(e.quiet_between(0.1 + 0.08 / v, 0.1 + 2.5 / v, v));
    assert!(!e.quiet_between(0.1 + 0.08 / v, 0.1 + 2.7 / v, v));
}

#[test]
fn a_rounded_flat_read_as_a_deviation_rides_higher_and_a_short_deep_one_is_bridged() {
    let json = r#"{"flat_shape": "profile", "wheel_profile_file": "dr.csv"}"#;
    // 72 mm × 0.6 mm: still 0.6 mm deep at mid-flat, but up to 0.135 mm above eq. 9 on the slopes.
    let p = with_wheel(json, &rounded_as_dr(0.072, 0.0006));
    let o = p.excitation().outline().unwrap();
    assert!((o.max_drop_m() - 0.0006).abs() < 2e-9, "{}", o.max_drop_m());
    let v = 10.0;
    let mut higher = 0.0_f64;
    for i in 0..=4000 {
        let s = 0.08 * i as f64 / 4000.0;
        let eq9 = if s <= 0.072 { 0.0003 * (1.0 - (2.0 * PI * s / 0.072).cos()) } else { 0.0 };
        higher = higher.max(eq9 - p.excitation().drop_at(0.1 + s / v, v));
    }
    assert!((higher - 0.135e-3).abs() < 0.005e-3, "rides {higher:e} m higher");
    // Concave outlines (2π²e/L² > 1/R): the wheel bridges the dip.
    for (l, e, bridged) in [(0.05, 0.001, 0.565e-3), (0.03, 0.0012, 0.245e-3)] {
        let p = with_wheel(json, &rounded_as_dr(l, e));
        let d = p.excitation().outline().unwrap().max_drop_m();
        assert!((d - bridged).abs() < 0.0015e-3, "{l} m × {e} m: the deepest drop is {d:e} m");
    }
}

#[test]
fn the_envelope_outline_has_the_rounded_flat_as_its_support_function() {
    // The envelope of h(c) = R − z_r(R·c) (the reference's table): its centre height with the
    // wheel turned by c is eq. 9 at R·c. Its centre travels ∫H dc, R·c less ∫z_r dc: 51 µm short at
    // the end of the flat, so that by position the drop is eq. 9 shifted by up to that.
    let p = reference_wheel("wheel_rounded_flat_72mm_0.6mm_envelope.csv", "");
    let o = p.excitation().outline().unwrap();
    let eq9 = |s: f64| if (0.0..=0.072).contains(&s) { 0.0003 * (1.0 - (2.0 * PI * s / 0.072).cos()) } else { 0.0 };
    let mut worst = 0.0_f64;
    for i in 0..=8000 {
        let s = -0.004 + 0.08 * i as f64 / 8000.0;
        worst = worst.max((R - o.height_at_angle(s / R) - eq9(s)).abs());
    }
    assert!(worst < 1e-9, "{worst:e}");
    // By position: the flat ends ∫z_r dc = (e/2)·(2l/R) = 51.4 µm early.
    let v = 15.0;
    let e = p.excitation();
    let early = 0.0003 * 0.072 / R;
    assert!(e.drop_at(0.1 + (0.072 - early - 2e-6) / v, v) > 0.0);
    assert_eq!(e.drop_at(0.1 + (0.072 - early + 2e-6) / v, v), 0.0);
}

#[test]
fn a_small_polygon_drops_by_minus_a_cos_and_lifts_by_its_second_order_term() {
    let (n, a) = (20u32, 1e-4);
    let p =
        Case::from_json_str(r#"{"flat_shape": "none", "wheel_polygon_order": 20, "wheel_polygon_amplitude_m": 1e-4}"#)
            .unwrap()
            .resolve()
            .unwrap()
            .0;
    let o = p.excitation().outline().unwrap();
    let nf = n as f64;
    // At the lowest point the drop is exactly −A.
    assert!((R - o.height_at_angle(0.0) + a).abs() < 1e-12);
    // Between, the second-order lift A²n²/(2R) = 4.76 µm where cos(nθ) = 0.
    let lift = a * a * nf * nf / (2.0 * R);
    assert!((lift - 4.762e-6).abs() < 1e-9);
    let at_zero = R - o.height_at_angle(PI / (2.0 * nf));
    assert!((at_zero + lift).abs() < 0.01 * lift, "{at_zero:e} vs {:e}", -lift);
    // Everywhere: the README's second-order formula, and a brute-force maximum over the outline.
    let mut worst_formula = 0.0_f64;
    let mut worst_brute = 0.0_f64;
    for i in 0..400 {
        let th = 2.0 * PI * i as f64 / (400.0 * nf);
        let (c, s) = ((nf * th).cos(), (nf * th).sin());
        let formula = -a * c - a * a * nf * nf * s * s / (2.0 * (R + a * nf * nf * c));
        let got = R - o.height_at_angle(th);
        worst_formula = worst_formula.max((got - formula).abs());
        let brute = (0..20001)
            .map(|k| {
                let psi = -0.02 + 0.04 * k as f64 / 20000.0;
                (R + a * (nf * (th + psi)).cos()) * psi.cos()
            })
            .fold(f64::MIN, f64::max);
        worst_brute = worst_brute.max((got - (R - brute)).abs());
    }
    assert!(worst_brute < 2e-9, "{worst_brute:e}");
    assert!(worst_formula < 0.05 * lift, "{worst_formula:e}");
    // The reference's table of the same polygon (36 000 points) rolls the same.
    let table = reference_wheel("wheel_polygon_n20_A0.1mm.csv", "");
    let t = table.excitation().outline().unwrap();
    let worst = (0..2000)
        .map(|i| (t.height_at_angle(i as f64 * 0.001) - o.height_at_angle(i as f64 * 0.001)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 2e-9, "{worst:e}");
    // With no quiet stretch the fast method's spans are never taken.
    assert!(!p.excitation().quiet_between(0.3, 0.3001, 20.0));
}

#[test]
fn the_tread_acts_from_t_0_and_repeats_every_rolled_turn() {
    let v = 30.0;
    let p = reference_wheel("wheel_chord_flat_72mm.csv", r#", "speed_m_s": 30"#);
    let e = p.excitation();
    let period = e.outline().unwrap().perimeter_m() / v;
    // Above 2πR/0.1 s = 26.4 m/s the flat meets the rail once before 0.1 s.
    for t in [0.1 + 0.001, 0.1 + 0.0012] {
        assert!(e.drop_at(t, v) > 1e-5);
        assert!((e.drop_at(t - period, v) - e.drop_at(t, v)).abs() < 1e-12);
    }
}
