//! The Timoshenko rail (`rail_model = "timoshenko"`): its closed-form receptance against an
//! independent wavenumber integral, below and above the shear cut-off (measured within 3.3·10⁻⁶,
//! the quadrature's own error; asserted 3·10⁻⁵); its Euler limit; the
//! independent solver's static checks (`tests/data/reference/track/checks.csv`); and convergence.

use num_complex::Complex64;
use std::f64::consts::PI;
use wheelflat_core::{solve, Case, Rail, Track};

fn case(json: &str) -> Case {
    Case::from_json_str(json).expect("valid case")
}

fn timoshenko_track() -> Track {
    *case(r#"{"rail_model": "timoshenko"}"#).resolve().unwrap().0.track()
}

/// (1/π)∫₀^∞ f(k) dk by Simpson's rule after k = c·tan(u), which maps the line onto [0, π/2) with a
/// finite integrand at its end (both integrands here fall as 1/k²).
fn line_integral(f: impl Fn(f64) -> Complex64) -> Complex64 {
    let (c, n) = (10.0, 400_000);
    let h = 0.5 * PI / n as f64;
    let mut sum = Complex64::new(0.0, 0.0);
    for i in 0..n {
        // The end point u = π/2 (k = ∞) is left out: its weight is h/3 of a finite value, below 10⁻⁶
        // of the integral; the rule is otherwise Simpson's.
        let u = i as f64 * h;
        let w = if i == 0 {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let k = c * u.tan();
        sum += w * f(k) * c / (u.cos() * u.cos());
    }
    sum * h / 3.0 / PI
}

#[test]
fn receptance_and_moment_match_the_wavenumber_integral_below_and_above_the_shear_cut_off() {
    let t = timoshenko_track();
    let Rail::Timoshenko(rail) = t.rail() else { panic!("not a Timoshenko rail") };
    let shear = rail.shear_stiffness_n(t.rail_mass_kg_m());
    let ei = t.bending_stiffness();
    let cutoff = rail.cutoff_hz(t.rail_mass_kg_m(), t.rail_second_moment_m4());
    assert!((cutoff - 5677.2).abs() < 0.1, "shear cut-off {cutoff} Hz");
    for f in [0.0, 70.0, 400.0, 1500.0, 4000.0, 6500.0, 9500.0] {
        let om = 2.0 * PI * f;
        // The Timoshenko beam's dynamic stiffness with e^(ikx): D(k) = κGA k² + a − (κGA k)²/(EI k² + b),
        // after θ is eliminated; the moment is M = EI·κGA·k²/(EI k² + b)·W.
        let a = t.foundation_stiffness(om) - t.rail_mass_kg_m() * om * om;
        let b = shear - rail.rotary_inertia_kg_m(t.rail_second_moment_m4()) * om * om;
        let d = |k: f64| shear * k * k + a - (shear * k).powi(2) / (ei * k * k + b);
        let w = line_integral(|k| 1.0 / d(k));
        let m = line_integral(|k| ei * shear * k * k / (ei * k * k + b) / d(k));
        let closed_w = t.receptance(0.0, om);
        let closed_m: Complex64 = t.moment_terms(om).iter().sum();
        let (ew, em) = ((w - closed_w).norm() / closed_w.norm(), (m - closed_m).norm() / closed_m.norm());
        println!("f = {f} Hz: receptance {ew:.1e}, moment {em:.1e}");
        assert!(ew < 3e-5, "f = {f}: receptance {w} vs {closed_w}");
        assert!(em < 3e-5, "f = {f}: moment {m} vs {closed_m}");
    }
}

#[test]
fn static_deflection_and_moment_equal_the_independent_solver() {
    // checks.csv: the static Timoshenko track under 100 kN, w = 0.585267 mm and M = 14 418.2 N·m
    // (8.7% and −2.9% against Euler's 0.538256 mm and 14 842.0 N·m).
    let t = timoshenko_track();
    let w = t.static_deflection(1e5);
    let m = 1e5 * t.moment_terms(0.0).iter().sum::<Complex64>().re;
    assert!((w / 0.585267e-3 - 1.0).abs() < 1e-5, "static deflection {w}");
    assert!((m / 14418.2 - 1.0).abs() < 1e-5, "static moment {m}");
    let euler = *Case::default().resolve().unwrap().0.track();
    assert!((w / euler.static_deflection(1e5) - 1.087).abs() < 1e-3);
}

#[test]
fn a_stiff_shear_and_no_rotary_inertia_give_the_euler_rail() {
    let euler = case("{}").resolve().unwrap().0;
    let stiff = case(r#"{"rail_model": "timoshenko", "rail_shear_modulus_pa": 8.1e18, "rail_density_kg_m3": 7.85e-6}"#);
    let stiff_problem = stiff.resolve().unwrap().0;
    for f in [0.0, 100.0, 1000.0, 5000.0, 10_000.0] {
        let om = 2.0 * PI * f;
        let (g_e, g_t) = (euler.track().receptance(0.0, om), stiff_problem.track().receptance(0.0, om));
        let (m_e, m_t): (Complex64, Complex64) =
            (euler.track().moment_terms(om).iter().sum(), stiff_problem.track().moment_terms(om).iter().sum());
        // Measured at most 1.7·10⁻¹⁰, for both.
        assert!((g_t - g_e).norm() < 2e-9 * g_e.norm(), "f = {f}: {g_t} vs {g_e}");
        assert!((m_t - m_e).norm() < 2e-9 * m_e.norm(), "f = {f}: {m_t} vs {m_e}");
    }
    let run = |c: &Case| {
        let (p, m) = c.resolve().unwrap();
        solve(&p, &m).unwrap().summary.peak_force_n
    };
    let (e, t) = (run(&case(r#"{"duration_s": 0.5}"#)), {
        let mut c = stiff.clone();
        c.duration_s = 0.5;
        run(&c)
    });
    // Measured 7.7·10⁻¹².
    assert!((t / e - 1.0).abs() < 1e-10, "peak force: Timoshenko limit {t}, Euler {e}");
}

#[test]
fn timoshenko_peak_force_converges_in_time_step_and_frequency_grid() {
    // Measured at 15 m/s: halving Δt moves the peak by 4·10⁻⁴, doubling f_max (at 20 µs) by 2.4·10⁻⁴,
    // halving df by 10⁻⁹.
    let peak = |extra: &str| {
        let (p, m) = case(&format!(r#"{{"rail_model": "timoshenko", "duration_s": 0.5 {extra}}}"#)).resolve().unwrap();
        solve(&p, &m).unwrap().summary.peak_force_n
    };
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    let base = peak("");
    let half_dt = peak(r#", "time_step_s": 2e-5"#);
    assert!(rel(half_dt, base) < 4e-3, "halving Δt: {base} -> {half_dt}");
    let double_f = peak(r#", "time_step_s": 2e-5, "green_max_frequency_hz": 20000"#);
    assert!(rel(double_f, half_dt) < 2.5e-3, "doubling f_max: {half_dt} -> {double_f}");
    let half_df = peak(r#", "green_frequency_step_hz": 5"#);
    assert!(rel(half_df, base) < 1e-8, "halving df: {base} -> {half_df}");
}

#[test]
fn the_fast_method_fits_the_timoshenko_kernel_at_every_speed_of_track_models() {
    // With the Euler rail's fit settings, 29 of these 79 speeds fell back to the direct sum. With
    // the Timoshenko rail's (a 128-tap head, doubled when no fit) none does: measured 40 after 128
    // taps (the paper case's 15 m/s among them), 38 after 256, one after 512.
    let mut heads = std::collections::BTreeMap::new();
    for i in 2..=80 {
        let v = 0.5 * i as f64;
        let (p, m) = case(&format!(r#"{{"rail_model": "timoshenko", "speed_m_s": {v}}}"#)).resolve().unwrap();
        let green = wheelflat_core::TrackGreen::new(p.track(), m.green_max_frequency_hz(), m.green_frequency_step_hz());
        let plan =
            wheelflat_core::SpeedPlan::for_run(&p, &m, green.moving(v, m.time_step_s(), m.green_horizon_s())).unwrap();
        let fit = plan.fast_track().fit();
        assert!(fit.is_ok(), "{v} m/s: {fit:?}");
        let head = fit.unwrap().head;
        *heads.entry(head).or_insert(0) += 1;
        if v == 15.0 {
            // The paper case steps with the Euler rail's head: what keeps its cost near the Euler one.
            assert_eq!(head, 128, "{fit:?}");
        }
    }
    println!("speeds per head: {heads:?}");
    assert!(heads.get(&128).copied().unwrap_or(0) >= 30, "{heads:?}");
}
