//! The longest sleeper spacing on discrete sleepers: the Floquet solve over a bay holds while the
//! free rail's evanescent wave grows by at most e^15 across a bay (`MAX_BAY_GROWTH`) at every
//! frequency of the transform. A case past it is refused by name, value and range (it used to panic,
//! exit 101); at the bound the method keeps its digits, and a run there gives a physical result.

use wheelflat_core::track::discrete::{max_spacing_m, DiscreteTrack, FrequencyGrid, FrequencyRule, MAX_BAY_GROWTH};
use wheelflat_core::{solve, Case, Error, Rail, Timoshenko, Track};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

fn track() -> Track {
    *Case::default().resolve().unwrap().0.track()
}

fn section() -> Timoshenko {
    Timoshenko { rail_shear_modulus_pa: 8.1e10, rail_shear_coefficient: 0.4, rail_density_kg_m3: 7850.0 }
}

/// The default rail: E (Pa), I (m⁴), mr (kg/m).
const RAIL: (f64, f64, f64) = (2.1e11, 23.14e-6, 56.0);

/// The default static load P0 (N).
const P0_N: f64 = 1.0e5;

/// The bound for the default track's rail `rail` up to `f_max` (Hz).
fn bound(rail: &Rail, f_max: f64) -> f64 {
    max_spacing_m(rail, RAIL.0, RAIL.1, RAIL.2, f_max)
}

fn refusal(json: &str) -> (String, String, String) {
    match Case::from_json_str(json).expect("parses").resolve() {
        Err(Error::InvalidParameter { field, value, allowed }) => (field, value, allowed),
        other => panic!("{json}: expected a refusal, got {:?}", other.map(|_| ())),
    }
}

/// The issue's case, `{"support": "discrete", "sleeper_spacing_m": 3.0}`, is refused by name, value
/// and range; so is a Timoshenko rail just past its own (longer) bound, while 3.0 m is within it.
#[test]
fn a_spacing_past_the_bound_is_refused_by_name_value_and_range() {
    let (field, value, allowed) = refusal(r#"{"support": "discrete", "sleeper_spacing_m": 3.0}"#);
    println!("{field} = {value}: {allowed}");
    assert_eq!((field.as_str(), value.as_str()), ("sleeper_spacing_m", "3.0"));
    assert!(allowed.starts_with("must be in [0.0024, 1.027] m with the Euler rail"), "{allowed}");
    assert!(allowed.contains("green_max_frequency_hz = 10000.0 Hz"), "{allowed}");
    let (field, value, allowed) =
        refusal(r#"{"support": "discrete", "sleeper_spacing_m": 3.1, "rail_model": "timoshenko"}"#);
    assert_eq!((field.as_str(), value.as_str()), ("sleeper_spacing_m", "3.1"));
    assert!(allowed.starts_with("must be in [0.0024, 3.0292] m with the Timoshenko rail"), "{allowed}");
    // (A horizon given: the automatic one is validated for bays of 0.55-0.65 m, docs/numerics.md.)
    let case =
        r#"{"support": "discrete", "sleeper_spacing_m": 3.0, "rail_model": "timoshenko", "green_horizon_s": 0.06}"#;
    assert!(Case::from_json_str(case).unwrap().validate().is_ok());
    // A lower f_max allows longer bays (Euler: β grows as sqrt(f), so twice the spacing at a quarter).
    let case = r#"{"support": "discrete", "sleeper_spacing_m": 2.0, "green_max_frequency_hz": 2500,
                   "time_step_s": 2e-4, "green_frequency_step_hz": 10, "green_horizon_s": 0.06}"#;
    assert!(Case::from_json_str(case).unwrap().validate().is_ok());
    // The continuous track has no bays: the spacing is not bounded there.
    let case = r#"{"support": "continuous", "sleeper_spacing_m": 3.0}"#;
    assert!(Case::from_json_str(case).unwrap().validate().is_ok());
}

/// The bound is MAX_BAY_GROWTH over the evanescent wave's largest decay rate: Euler's β at f_max
/// (so it falls as 1/sqrt(f_max)); the Timoshenko rail's largest is below its cut-off (5.7 kHz), so
/// its bound is the same for any f_max above that, and longer than Euler's.
#[test]
fn the_bound_is_the_evanescent_waves_growth_across_a_bay() {
    let ei = RAIL.0 * RAIL.1;
    for f_max in [1000.0, 2500.0, 10_000.0] {
        let beta = (RAIL.2 * (TWO_PI * f_max).powi(2) / ei).powf(0.25);
        let d = bound(&Rail::Euler, f_max);
        assert!((d * beta / MAX_BAY_GROWTH - 1.0).abs() < 1e-12, "{f_max} Hz: {d} m, β = {beta}/m");
    }
    assert!((bound(&Rail::Euler, 2500.0) / bound(&Rail::Euler, 10_000.0) - 2.0).abs() < 1e-12);
    let timoshenko = Rail::Timoshenko(section());
    let (at_6, at_10) = (bound(&timoshenko, 6000.0), bound(&timoshenko, 10_000.0));
    println!("Timoshenko: {at_6} m up to 6 kHz, {at_10} m up to 10 kHz");
    // The largest rate, 4.95/m at 2.6 kHz, found on grids of 1 024 frequencies: within 10⁻⁵.
    assert!((at_6 / at_10 - 1.0).abs() < 1e-5 && (at_10 * 4.9517 / MAX_BAY_GROWTH - 1.0).abs() < 1e-4, "{at_10}");
    assert!(bound(&timoshenko, 1000.0) > bound(&Rail::Euler, 1000.0));
}

/// At the bound, on either rail, the method keeps its digits: reciprocity G(x, ξ) = G(ξ, x) on the
/// solver's 10 Hz grid to 10 kHz (measured: 4.2·10⁻⁶ Euler, 9.4·10⁻⁶ Timoshenko, of the point
/// receptance; ε·e^(1.6·15) is 6·10⁻⁶), and statically the sleepers carry the load.
#[test]
fn at_the_bound_the_method_keeps_its_digits_on_both_rails() {
    for rail in [Rail::Euler, Rail::Timoshenko(section())] {
        let d = bound(&rail, 10_000.0);
        let t = DiscreteTrack::new(track(), d, 0.0).unwrap().with_rail(rail).unwrap();
        let (xi, x) = (0.3 * d, 1.6 * d);
        let mut worst = 0.0_f64;
        for m in 0..=1000 {
            let omega = TWO_PI * 10.0 * m as f64;
            let (at, from) = (t.response(xi, omega), t.response(x, omega));
            let e = (at.displacement(x) - from.displacement(xi)).norm() / at.displacement(xi).norm();
            assert!(e.is_finite(), "{rail:?}, {} Hz: {e}", 10.0 * m as f64);
            worst = worst.max(e);
        }
        let r = t.response(0.0, 0.0);
        let carried: f64 = (-300..=300).map(|j| r.rail_seat_force(j).re).sum();
        println!("{rail:?}, d = {d} m: reciprocity within {worst:.2e}; the sleepers carry {carried} of the load");
        assert!(worst < 5e-5, "{rail:?}: {worst:e}");
        assert!((carried - 1.0).abs() < 1e-9, "{rail:?}: {carried}");
    }
}

/// The tabulations refuse a bay past the bound by name, as the case does, rather than panic; the
/// point response there does not panic either.
#[test]
fn the_kernels_refuse_a_bay_past_the_bound() {
    let t = DiscreteTrack::new(track(), 3.0, 0.0).unwrap();
    let grid =
        FrequencyGrid { max_frequency_hz: 10_000.0, frequency_step_hz: 10.0, rule: FrequencyRule::EdgeCorrected };
    match t.moving_green(15.0, 4e-5, 0.06, &grid, &[0.0]) {
        Err(Error::InvalidParameter { field, .. }) => assert_eq!(field, "sleeper_spacing_m"),
        other => panic!("expected a refusal, got {:?}", other.map(|_| ())),
    }
    match t.sleeper_force_green(4e-5, 0.06, &grid, &[0.0], &[0, 1]) {
        Err(Error::InvalidParameter { field, .. }) => assert_eq!(field, "sleeper_spacing_m"),
        other => panic!("expected a refusal, got {:?}", other.map(|_| ())),
    }
    for f in [1750.0, 5000.0, 10_000.0] {
        let _ = t.response(0.3, TWO_PI * f).displacement(0.3);
    }
}

/// The longest bay allowed with the Euler rail at 10 kHz runs (with the long horizon that its slow
/// pinned-pinned ringing, at 440 Hz, needs) and is physical: with no flat at 10 m/s the contact force
/// stays within the sleeper-passing ripple of the static load (measured 99.58-101.06 kN), and the
/// largest rail-seat force is the static one of a load above the sleeper (measured 0.61% above it).
#[test]
fn the_longest_allowed_bay_runs_and_is_physical() {
    let d = (bound(&Rail::Euler, 10_000.0) * 1e3).floor() / 1e3;
    let case = format!(
        r#"{{"support": "discrete", "sleeper_spacing_m": {d}, "green_horizon_s": 0.3, "green_frequency_step_hz": 2.5,
            "time_step_s": 5e-5, "speed_m_s": 10, "flat_shape": "none", "duration_s": 0.3}}"#
    );
    let (problem, method) = Case::from_json_str(&case).unwrap().resolve().expect("the longest bay is valid");
    let s = solve(&problem, &method).expect("the longest bay runs").summary;
    let p0 = P0_N;
    let seat = p0 * DiscreteTrack::new(track(), d, 0.0).unwrap().response(0.0, 0.0).rail_seat_force(0).re;
    println!(
        "d = {d} m: force {}-{} N, rail seat {} N against {seat} N statically above the sleeper",
        s.min_force_n, s.max_force_n, s.peak_rail_seat_force_n
    );
    assert!(s.min_force_n > 0.97 * p0 && s.max_force_n < 1.03 * p0, "{} {}", s.min_force_n, s.max_force_n);
    assert!((s.peak_rail_seat_force_n / seat - 1.0).abs() < 0.05, "{} against {seat}", s.peak_rail_seat_force_n);
    // A long bay carries most of the load on the sleeper under it: more than the 0.6 m bay's share.
    let short = p0 * DiscreteTrack::new(track(), 0.6, 0.0).unwrap().response(0.0, 0.0).rail_seat_force(0).re;
    assert!(seat > short && seat < p0, "{seat} {short}");
}
