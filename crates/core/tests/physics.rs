//! The model's analytic limits and the paper's track and vehicle numbers (docs/model.md), checked on
//! the library. The paper's impact forces are checked through the binary in the root `tests/`.

use wheelflat_core::vehicle::{ExactStepper, GreenSum};
use wheelflat_core::{solve, Case, SolverMethod, TrackGreen, Vehicle};

fn case(json: &str) -> Case {
    Case::from_json_str(json).expect("valid case")
}

fn default_plan() -> (wheelflat_core::Problem, wheelflat_core::Method, TrackGreen) {
    let (p, m) = Case::default().resolve().unwrap();
    let g = TrackGreen::new(p.track(), m.green_max_frequency_hz(), m.green_frequency_step_hz());
    (p, m, g)
}

#[test]
fn fig3_point_green_function_peak_and_decay() {
    let (_, m, g) = default_plan();
    let dt = m.time_step_s();
    let samples: Vec<(f64, f64)> = (0..2250).map(|k| (k as f64 * dt, g.green(0.0, k as f64 * dt))).collect();
    let peak = samples.iter().fold(0.0_f64, |a, s| a.max(s.1.abs()));
    // Paper: 5.15 µm/(N·s); docs/model.md: 5.18 with the per-metre track values.
    assert!((peak / 5.15e-6 - 1.0).abs() < 0.01, "peak {peak}");
    let late = samples.iter().filter(|s| s.0 > 0.06).fold(0.0_f64, |a, s| a.max(s.1.abs()));
    assert!(late < 1e-3 * peak, "|g_w| after 60 ms is {late}, peak {peak}");
}

#[test]
fn receptance_matches_the_wavenumber_integral() {
    // G(0, ω) = (1/2π) ∫ dk / (EI k⁴ + k_f(ω) − mr ω²): an independent route to eq. 18.
    let (p, _, _) = default_plan();
    let t = p.track();
    for f in [0.0, 70.0, 400.0, 1500.0] {
        let om = 2.0 * std::f64::consts::PI * f;
        let d0 = t.foundation_stiffness(om) - t.rail_mass_kg_m() * om * om;
        let ei = t.bending_stiffness();
        let (kmax, n) = (400.0, 400_000);
        let dk = kmax / n as f64;
        let mut sum = num_complex::Complex64::new(0.0, 0.0);
        for i in 0..=n {
            let k = i as f64 * dk;
            let w = if i == 0 || i == n { 0.5 } else { 1.0 };
            sum += w / (ei * k.powi(4) + d0);
        }
        let integral = sum * dk / std::f64::consts::PI; // both halves of the line
        let closed = t.receptance(0.0, om);
        // Measured at most 8.1·10⁻⁷ (the trapezoid rule's error at this dk).
        assert!((integral - closed).norm() < 1e-5 * closed.norm(), "f = {f}: {integral} vs {closed}");
    }
}

fn transient_frequency_hz(p: &[f64], t: &[f64], p0: f64, until: f64) -> f64 {
    // Mean period between upward crossings of P0 before `until`.
    let ups: Vec<f64> = (1..t.len())
        .filter(|&i| t[i] < until && p[i - 1] < p0 && p[i] >= p0)
        .map(|i| t[i - 1] + (t[i] - t[i - 1]) * (p0 - p[i - 1]) / (p[i] - p[i - 1]))
        .collect();
    assert!(ups.len() >= 3, "too few oscillations: {ups:?}");
    (ups.len() - 1) as f64 / (ups[ups.len() - 1] - ups[0])
}

#[test]
fn static_limit_start_up_frequency_and_settling() {
    let c = case(r#"{"flat_shape": "none", "duration_s": 1.5}"#);
    let (p, m) = c.resolve().unwrap();
    let s = solve(&p, &m).unwrap();
    let h = &s.history;
    let p0 = p.vehicle().static_load_n();
    let last = h.t_s.len() - 1;
    let settled = h.contact_force_n[last];
    // Measured 4.5·10⁻⁶.
    assert!((settled / p0 - 1.0).abs() < 5e-5, "P settles to {settled}");
    // The moving load at 15 m/s is far below the track's critical speed: the static deflection.
    let w = h.rail_displacement_m[last];
    let analytic = p.track().static_deflection(p0);
    assert!((w / analytic - 1.0).abs() < 5e-3, "rail deflection {w} vs analytic {analytic}");
    // The start-up transient rings at the wheel-on-rail frequency, about 70 Hz.
    let f = transient_frequency_hz(&h.contact_force_n, &h.t_s, p0, 0.09);
    assert!((f - 70.0).abs() < 5.0, "start-up transient at {f} Hz");
}

#[test]
fn flat_passages_start_at_first_flat_time_and_recur_every_revolution() {
    let (p, m) = Case::default().resolve().unwrap();
    let s = solve(&p, &m).unwrap();
    let h = &s.history;
    let starts: Vec<f64> = (1..h.t_s.len())
        .filter(|&i| h.flat_drop_m[i - 1] == 0.0 && h.flat_drop_m[i] > 0.0)
        .map(|i| h.t_s[i - 1])
        .collect();
    assert!((starts[0] - 0.1).abs() < m.time_step_s(), "first passage at {}", starts[0]);
    for w in starts.windows(2) {
        assert!((w[1] - w[0] - 0.1759).abs() < 1e-4, "passage interval {}", w[1] - w[0]);
    }
    assert_eq!(s.summary.flat_passages as usize, starts.len());
}

#[test]
fn convergence_in_time_step_and_frequency_grid() {
    let peak = |extra: &str| {
        let (p, m) = case(&format!(r#"{{"duration_s": 0.5 {extra}}}"#)).resolve().unwrap();
        solve(&p, &m).unwrap().summary.peak_force_n
    };
    let base = peak("");
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    let half_dt = peak(r#", "time_step_s": 2e-5"#);
    // Measured: halving Δt moves the peak by 2.6·10⁻⁴, doubling f_max (at 20 µs) by 4.6·10⁻⁵,
    // halving df by 2.7·10⁻¹⁰.
    assert!(rel(half_dt, base) < 3e-3, "halving Δt: {base} -> {half_dt}");
    // Doubling f_max needs Δt ≤ 1/(2 f_max): compare at Δt = 20 µs.
    let double_f = peak(r#", "time_step_s": 2e-5, "green_max_frequency_hz": 20000"#);
    assert!(rel(double_f, half_dt) < 5e-4, "doubling f_max: {half_dt} -> {double_f}");
    let half_df = peak(r#", "green_frequency_step_hz": 5"#);
    assert!(rel(half_df, base) < 3e-9, "halving df: {base} -> {half_df}");
}

#[test]
fn fresh_flat_depth_and_growth_with_length() {
    let r: f64 = 0.42;
    let mut last = 0.0;
    for length in [0.03, 0.05, 0.072] {
        let (p, m) = case(&format!(r#"{{"flat_shape": "fresh", "flat_length_m": {length}, "duration_s": 0.5}}"#))
            .resolve()
            .unwrap();
        let l = length / 2.0;
        let e = r - (r * r - l * l).sqrt();
        assert!((p.flat().depth_m() - e).abs() < 1e-12 * e);
        assert!((p.flat().drop_in_passage(l) - e).abs() < 1e-12 * e, "mid-chord drop");
        assert_eq!(p.flat().drop_in_passage(0.0), 0.0);
        assert!(p.flat().drop_in_passage(length).abs() < 1e-15);
        let s = solve(&p, &m).unwrap();
        let max_drop = s.history.flat_drop_m.iter().fold(0.0_f64, |a, &x| a.max(x));
        // Sampled every VΔt = 0.6 mm, the largest sampled drop is within a sample of the depth.
        assert!(max_drop <= e * (1.0 + 1e-12) && max_drop > e * 0.97, "sampled max drop {max_drop} vs {e}");
        assert!(s.summary.peak_force_n > last, "impact force must rise with flat length");
        last = s.summary.peak_force_n;
    }
    // 2l = 72 mm: 1.54 mm deep (docs/model.md).
    assert!((wheelflat_core::Flat::fresh_depth(0.42, 0.072) - 1.54e-3).abs() < 0.01e-3);
}

fn vehicles() -> Vec<Vehicle> {
    let base = *Case::default().resolve().unwrap().0.vehicle();
    let (mw, mb, k) = (base.wheel_mass_kg(), base.body_mass_kg(), base.suspension_stiffness_n_m());
    let critical = 2.0 * (k * mw * mb / (mw + mb)).sqrt();
    let with = |model, c| Vehicle::new(model, base.static_load_n(), mw, mb, k, c).unwrap();
    let vehicle = wheelflat_core::VehicleModel::Vehicle;
    vec![
        base,                                // over-damped (the default)
        with(vehicle, critical),             // critically damped
        with(vehicle, 0.999_999 * critical), // near β = 0
        with(vehicle, 0.1 * critical),       // under-damped
        with(wheelflat_core::VehicleModel::WheelOnly, base.suspension_damping_n_s_m()),
    ]
}

/// A force history with a step, a ramp and oscillation, as a contact force looks.
fn force(n: usize) -> Vec<f64> {
    (0..=n)
        .map(|i| if i == 0 { 0.0 } else { 1.0e5 + 4.0e4 * ((i as f64) * 0.05).sin() - 2.0e4 * (i % 37) as f64 / 37.0 })
        .collect()
}

#[test]
fn vehicle_green_sum_equals_the_direct_sum_of_eq22() {
    let dt = 4e-5;
    let n = 400;
    let p = force(n);
    for v in vehicles() {
        let mut sum = GreenSum::new(&v, dt);
        for step in 1..=n {
            let at = sum.advance(p[step]);
            let (zb, zw) = (at.body_m, at.wheel_m);
            // Eq. 22 directly: Σᵢ ∫ g(tₙ − τ) u(τ) dτ, u = P0 − P and g linear in each step.
            let u = |i: usize| v.static_load_n() - p[i];
            let g = |k: usize| v.green_matrix(k as f64 * dt);
            let (mut db, mut dw) = (0.0, 0.0);
            for i in 1..=step {
                let (ga, gb) = (g(step - i + 1), g(step - i));
                let w = |r: usize| {
                    dt / 6.0
                        * (2.0 * ga[r][1] * u(i - 1) + ga[r][1] * u(i) + gb[r][1] * u(i - 1) + 2.0 * gb[r][1] * u(i))
                };
                db += w(0);
                dw += w(1);
            }
            let scale = dw.abs().max(1e-12);
            assert!((zw - dw).abs() < 1e-9 * scale, "{:?} step {step}: {zw} vs {dw}", v.suspension_damping_n_s_m());
            assert!((zb - db).abs() < 1e-9 * scale, "body, step {step}: {zb} vs {db}");
        }
    }
}

#[test]
fn vehicle_exact_stepper_and_green_sum_agree_to_second_order() {
    // The two differ only by the linear interpolation of g_v inside a step: O(Δt²).
    for v in vehicles() {
        let err = |dt: f64| {
            let n = (0.05 / dt).round() as usize;
            let (mut a, mut b) = (GreenSum::new(&v, dt), ExactStepper::new(&v, dt));
            let mut worst = 0.0_f64;
            for i in 1..=n {
                let p = 1.0e5 * (1.0 + 0.3 * (2.0 * std::f64::consts::PI * 70.0 * i as f64 * dt).sin());
                let (x, y) = (a.advance(p).wheel_m, b.advance(p).wheel_m);
                worst = worst.max((x - y).abs());
            }
            worst
        };
        let (e1, e2) = (err(4e-5), err(2e-5));
        eprintln!("c = {}: {e1:e} -> {e2:e}", v.suspension_damping_n_s_m());
        // The wheel moves about 1 mm under these forces: agreement to a few parts per million.
        assert!(e1 < 1e-8, "difference {e1} m at Δt = 40 µs");
        assert!(e2 < 0.3 * e1 || e1 < 1e-14, "not second order: {e1} -> {e2}");
    }
}

#[test]
fn literal_and_fast_methods_agree_on_the_paper_case() {
    let (p, m) = Case::default().resolve().unwrap();
    let lit = solve(&p, &m.with_solver(SolverMethod::Literal)).unwrap().summary;
    let fast = solve(&p, &m.with_solver(SolverMethod::Fast)).unwrap().summary;
    // Measured 1.6·10⁻⁶.
    let d = (fast.peak_force_n / lit.peak_force_n - 1.0).abs();
    assert!(d < 2e-5, "fast {} N, literal {} N: {d:e}", fast.peak_force_n, lit.peak_force_n);
}
