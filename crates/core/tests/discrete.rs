//! The rail on discrete sleepers (issue 14): the periodic track's receptance, moment and sleeper
//! forces against the independent solver's exact periodic beam (`tests/data/reference/track/checks.csv`),
//! the analytic pinned-pinned frequency, the continuous track as the spacing shrinks, reciprocity,
//! periodicity, and Heckl's route (the free rail with the sleeper reactions) on a truncated track.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use std::f64::consts::PI;
use wheelflat_core::track::discrete::{ContactQuantity, DiscreteTrack, FrequencyGrid, FrequencyRule};
use wheelflat_core::{Case, Rail, Timoshenko, Track, TrackGreen};

fn track() -> Track {
    *Case::default().resolve().unwrap().0.track()
}

fn discrete(d: f64, offset: f64) -> DiscreteTrack {
    DiscreteTrack::new(track(), d, offset).unwrap()
}

fn omega(f_hz: f64) -> f64 {
    2.0 * PI * f_hz
}

fn trapezoid(max_frequency_hz: f64, frequency_step_hz: f64) -> FrequencyGrid {
    FrequencyGrid { max_frequency_hz, frequency_step_hz, rule: FrequencyRule::Trapezoid }
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

#[test]
fn static_deflection_moment_and_sleeper_forces_equal_the_exact_periodic_beam() {
    // checks.csv, B1_discrete_static (d = 0.6 m, 100 kN), "infinite periodic beam, exact".
    let p = 1e5;
    let t = discrete(0.6, 0.0);
    let mut worst = 0.0_f64;
    for (xi, w_ref, m_ref, seat_ref) in
        [(0.0, 0.5324248493e-3, 12105.30429, 49984.72558), (0.3, 0.5488696819e-3, 16380.36323, 41634.74519)]
    {
        let r = t.response(xi, 0.0);
        let w = p * r.displacement(xi);
        let m = p * r.bending_moment(xi);
        // The largest rail-seat and ballast forces: the sleeper under the load, or the two beside it.
        let seat = (-3..=3).map(|j| (p * r.rail_seat_force(j)).re).fold(0.0, f64::max);
        let ballast = (-3..=3).map(|j| (p * r.ballast_force(j)).re).fold(0.0, f64::max);
        let errors = [rel(w.re, w_ref), rel(m.re, m_ref), rel(seat, seat_ref), rel(ballast, seat_ref)];
        println!(
            "ξ = {xi}: w = {:.10e} m, M = {:.5} N·m, seat = {seat:.5} N, ballast = {ballast:.5} N; errors {errors:?}",
            w.re, m.re
        );
        for (v, what) in [(w, "w"), (m, "M")] {
            assert!(v.im.abs() < 1e-12 * v.re, "{what} is not real at ω = 0: {v}");
        }
        worst = errors.iter().fold(worst, |a, &e| a.max(e));
        // Statics: the sleepers carry the load, every sleeper to infinity.
        let total: Complex64 = (-60..=60).map(|j| r.rail_seat_force(j)).sum();
        assert!((total - 1.0).norm() < 1e-12, "Σ rail-seat forces = {total} of the load");
    }
    // The reference gives 10 digits: measured within 1.3e-10 of them.
    assert!(worst < 1e-9, "worst relative error {worst:e}");
    // Midspan on a pad is softer than above the sleeper, and both straddle the continuous track.
    let continuous = track().static_deflection(p);
    assert!(0.5324e-3 < continuous && continuous < 0.5489e-3);
}

#[test]
fn static_deflection_tends_to_the_continuous_track_as_the_spacing_shrinks() {
    // checks.csv, B1_discrete_to_continuous: the exact periodic beam at d = 0.3 … 0.0375 m, above a
    // sleeper and at midspan, and the continuous track's analytic 0.5382555733 mm.
    let continuous = 0.5382555733e-3;
    assert!(rel(track().static_deflection(1e5), continuous) < 1e-9);
    let rows = [
        (0.3, 0.5379729653e-3, 0.5387930116e-3),
        (0.15, 0.5382397021e-3, 0.5382868418e-3),
        (0.075, 0.5382546111e-3, 0.53825749e-3),
        (0.0375, 0.5382555136e-3, 0.5382556925e-3),
    ];
    let mut worst = 0.0_f64;
    let mut last_gap = f64::INFINITY;
    for (d, sleeper_ref, mid_ref) in rows {
        let t = discrete(d, 0.0);
        let above = 1e5 * t.receptance(0.0, 0.0, 0.0).re;
        let mid = 1e5 * t.receptance(d / 2.0, d / 2.0, 0.0).re;
        let errors = [rel(above, sleeper_ref), rel(mid, mid_ref)];
        let gap = (rel(above, continuous)).max(rel(mid, continuous));
        println!("d = {d}: above {above:.10e}, midspan {mid:.10e}; errors {errors:?}; off continuous {gap:.2e}");
        worst = errors.iter().fold(worst, |a, &e| a.max(e));
        // The gap falls as d⁴ (each halving: 16 times or more; 3.6e-6/2.2e-7 is 16.1).
        assert!(gap < last_gap / 14.0, "d = {d}: {gap:e} after {last_gap:e}");
        last_gap = gap;
    }
    // The reference's last digit (0.53825749 has 8): measured 1.2e-9 at most.
    assert!(worst < 1e-8, "worst relative error {worst:e}");
}

#[test]
fn receptance_equals_the_reference_transfer_matrices_up_to_2_khz() {
    // checks.csv, B3_discrete_receptance: the exact periodic beam, d = 0.6 m, point receptance.
    let t = discrete(0.6, 0.0);
    let rows: [(f64, [f64; 2], [f64; 2]); 7] = [
        (0.0, [5.324248493e-09, 0.0], [5.488696819e-09, 0.0]),
        (100.0, [6.567041091e-09, -1.832954275e-09], [6.74034875e-09, -1.821012752e-09]),
        (300.0, [2.834549812e-10, -2.176385494e-09], [5.363929122e-10, -2.097923216e-09]),
        (500.0, [1.005197361e-10, -2.248303167e-09], [4.088926601e-10, -2.351029811e-09]),
        (800.0, [-6.135040096e-10, -1.00162936e-09], [-3.78673607e-10, -1.164013339e-09]),
        (1500.0, [-1.053500628e-10, -2.187859298e-10], [-4.775852744e-10, -3.267132507e-10]),
        (2000.0, [-1.128188528e-10, -2.040005671e-10], [-2.278593846e-10, -1.923007333e-10]),
    ];
    let mut worst = 0.0_f64;
    for (f, above, mid) in rows {
        for (xi, r) in [(0.0, above), (0.3, mid)] {
            let g = t.receptance(xi, xi, omega(f));
            let r = Complex64::new(r[0], r[1]);
            let e = (g - r).norm() / r.norm();
            println!("{f} Hz, ξ = {xi}: {g:.9e} against {r:.9e}: {e:.1e}");
            worst = worst.max(e);
        }
    }
    // 10 digits given: measured 2.4e-10 at most.
    assert!(worst < 2e-9, "worst relative error {worst:e}");
}

#[test]
fn the_midspan_receptance_peaks_at_the_pinned_pinned_frequency() {
    let t = discrete(0.6, 0.0);
    let tr = track();
    let f_pp = (PI / 0.6_f64).powi(2) * (tr.bending_stiffness() / tr.rail_mass_kg_m()).sqrt() / (2.0 * PI);
    assert!((f_pp - 1285.330128).abs() < 1e-5, "{f_pp}");
    let scan = |step: f64, xi: f64| -> Vec<(f64, f64)> {
        (0..=(600.0 / step) as usize)
            .map(|i| 1000.0 + i as f64 * step)
            .map(|f| (f, t.receptance(xi, xi, omega(f)).norm()))
            .collect()
    };
    let argmax = |s: &[(f64, f64)]| s.iter().fold((0.0, 0.0), |a, &b| if b.1 > a.1 { b } else { a }).0;
    let argmin = |s: &[(f64, f64)]| s.iter().fold((0.0, f64::INFINITY), |a, &b| if b.1 < a.1 { b } else { a }).0;
    // checks.csv, B3_pinned_pinned: the midspan peak at 1285 Hz on a 1 Hz (TM) and a 5 Hz (FE)
    // grid, and the minimum above the sleeper at 1400 Hz on the 5 Hz grid.
    for step in [1.0, 5.0] {
        let mid = scan(step, 0.3);
        let above = scan(step, 0.0);
        println!("{step} Hz grid: midspan peak at {} Hz, above-sleeper minimum at {} Hz", argmax(&mid), argmin(&above));
        assert_eq!(argmax(&mid), 1285.0);
    }
    assert_eq!(argmin(&scan(5.0, 0.0)), 1400.0);
    assert_eq!(argmin(&scan(1.0, 0.0)), 1398.0);
    // At f_pp the sleepers are nodes of an undamped mode, so f_pp is a band edge of an undamped
    // wave: the midspan receptance grows as |f − f_pp|^(−1/2) while above the sleeper it stays
    // finite. So √|f − f_pp|·|G_mid| tends to one constant from both sides, which pins f_pp.
    let scaled = |delta: f64| delta.abs().sqrt() * t.receptance(0.3, 0.3, omega(f_pp + delta)).norm();
    let limit = scaled(-1e-6);
    for delta in [-1e-4, -1e-3, 1e-6, 1e-4, 1e-3] {
        let e = rel(scaled(delta), limit);
        println!("f_pp {delta:+e} Hz: √|Δf|·|G_mid| = {:.6e} ({e:.1e} off)", scaled(delta));
        assert!(e < 2e-2, "Δf = {delta}: {e}");
    }
    // The second edge, 4·f_pp = 5141 Hz (sin(2πx/d): nodes at the sleepers and at midspan): singular
    // at a quarter of the bay, finite at midspan.
    let quarter = |delta: f64| delta.abs().sqrt() * t.receptance(0.15, 0.15, omega(4.0 * f_pp + delta)).norm();
    let mid = |delta: f64| t.receptance(0.3, 0.3, omega(4.0 * f_pp + delta)).norm();
    for delta in [-1e-4, 1e-6, 1e-4] {
        let (eq, em) = (rel(quarter(delta), quarter(-1e-6)), rel(mid(delta), mid(-1e-6)));
        println!("4·f_pp {delta:+e} Hz: √|Δf|·|G_quarter| {eq:.1e} off, |G_mid| {em:.1e} off");
        assert!(eq < 5e-3 && em < 5e-3, "{eq} {em}");
    }
    let above = |delta: f64| t.receptance(0.0, 0.0, omega(f_pp + delta)).norm();
    println!("|G_above| at f_pp ∓ 1e-6 Hz: {:.9e}, {:.9e}", above(-1e-6), above(1e-6));
    // A √|Δf| cusp (the singular wave's amplitude at the sleeper vanishes as fast as its
    // coefficient grows): 8e-5 apart at ±1e-6 Hz, 0.8e-5 at ±1e-8 Hz.
    for (delta, tol) in [(1e-6, 1e-3), (1e-8, 1e-4)] {
        let e = rel(above(-delta), above(delta));
        println!("  ±{delta:e} Hz: {e:.1e} apart");
        assert!(e < tol, "{e}");
    }
    // The ratio at 1285 Hz (0.33 Hz off the edge) is 28.2; the FE's 11.6 (checks.csv, "information")
    // lies between 1285 and 1289 Hz here (28.2 and 10.6): its finite mesh cuts the divergence off.

    let ratio = |f: f64| t.receptance(0.3, 0.3, omega(f)).norm() / t.receptance(0.0, 0.0, omega(f)).norm();
    println!("|G_mid|/|G_above| = {:.2} at 1285 Hz, {:.2} at 1289 Hz", ratio(1285.0), ratio(1289.0));
    assert!(ratio(1289.0) < 11.586 && 11.586 < ratio(1285.0));
}

#[test]
fn a_small_spacing_approaches_the_continuous_receptance() {
    let tr = track();
    let mut last = f64::INFINITY;
    for d in [0.1, 0.05, 0.025] {
        let t = discrete(d, 0.37 * d);
        let mut worst = 0.0_f64;
        for f in [0.0, 50.0, 100.0, 300.0, 1000.0, 2000.0, 5000.0, 10_000.0] {
            let om = omega(f);
            for (x, xi) in [(0.0, 0.0), (0.5 * d, 0.5 * d), (0.7, 0.0), (0.3 * d, 1.0), (-1.3, 0.2)] {
                let e = (t.receptance(x, xi, om) - tr.receptance(x - xi, om)).norm() / tr.receptance(0.0, om).norm();
                worst = worst.max(e);
            }
        }
        println!("d = {d}: max |G_discrete − G_continuous| = {worst:.2e} of the point receptance, 0-10 kHz");
        assert!(worst < last / 10.0, "d = {d}: {worst:e} after {last:e}");
        last = worst;
    }
    // d = 0.05 m: measured 2.1e-5 (0.1 m: 4.0e-4, 0.025 m: 1.3e-6).
    assert!(last < 1.3e-5);
}

#[test]
fn reciprocity_and_periodicity_hold() {
    for (d, offset) in [(0.6, 0.0), (0.6, 0.21), (0.45, 0.3)] {
        let t = discrete(d, offset);
        for f in [0.0, 60.0, 300.0, 1285.0, 3000.0, 10_000.0] {
            let om = omega(f);
            let mut worst_recip = 0.0_f64;
            let mut worst_period = 0.0_f64;
            for (x, xi) in [(0.13, 1.71), (-2.4, 0.45), (0.31, 0.29), (offset, offset + 0.5 * d), (5.0, -0.7)] {
                let scale = t.receptance(x, x, om).norm().max(t.receptance(xi, xi, om).norm());
                let g = t.receptance(x, xi, om);
                worst_recip = worst_recip.max((g - t.receptance(xi, x, om)).norm() / scale);
                for shift in [d, -3.0 * d] {
                    worst_period = worst_period.max((g - t.receptance(x + shift, xi + shift, om)).norm() / scale);
                }
            }
            println!("d = {d}, offset {offset}, {f} Hz: reciprocity {worst_recip:.1e}, periodicity {worst_period:.1e}");
            // Measured: 9e-14 up to 1.3 kHz, 3e-13 at 3 kHz, 4e-10 at 10 kHz (the evanescent wave
            // grows e^(βd) = 3600 times across a bay there, and so does any rounding in its
            // direction); periodicity 5e-13.
            let tol = if f <= 1300.0 {
                1e-12
            } else if f <= 3000.0 {
                3e-12
            } else {
                5e-9
            };
            assert!(worst_recip < tol, "reciprocity {worst_recip:e}");
            assert!(worst_period < 5e-12, "periodicity {worst_period:e}");
        }
    }
}

#[test]
fn the_bending_moment_is_minus_ei_times_the_curvature() {
    let t = discrete(0.6, 0.1);
    let ei = track().bending_stiffness();
    for f in [0.0, 200.0, 1000.0, 4000.0] {
        let r = t.response(0.55, omega(f));
        let mut worst = 0.0_f64;
        for x in [0.25, 0.4, 0.62, 1.0, -0.3, 2.0] {
            let h = 1e-3;
            let curv = (r.displacement(x + h) - 2.0 * r.displacement(x) + r.displacement(x - h)) / (h * h);
            let m = r.bending_moment(x);
            worst = worst.max((m + ei * curv).norm() / r.bending_moment(0.55).norm());
        }
        println!("{f} Hz: |M + EI·G''| ≤ {worst:.1e} of the moment under the load");
        // Second differences at h = 1 mm: O(h²) ≈ 1e-6, plus rounding ε/h² ≈ 1e-10.
        assert!(worst < 1e-5, "{f} Hz: {worst:e}");
    }
}

#[test]
fn the_sleeper_forces_balance_the_load_and_the_rails_inertia() {
    // Σ_j R_j = F + mr·ω²·∫w dx (the rail's equation integrated over x), and on every sleeper
    // pad − ballast = −ms·d·ω²·z (its mass).
    let tr = track();
    let d = 0.6;
    let t = discrete(d, 0.0);
    for f in [0.0, 40.0, 150.0, 700.0, 2500.0] {
        let om = omega(f);
        let r = t.response(0.17, om);
        // Enough bays for the least damped wave (at 2500 Hz: 60 bays leave 2e-4, 120 leave 2e-7).
        let bays = 300;
        let per_bay = 240;
        let h = d / per_bay as f64;
        // Simpson's rule bay by bay (the field is smooth inside each bay).
        let mut integral = Complex64::new(0.0, 0.0);
        for j in -bays..bays {
            let x0 = t.sleeper_position_m(j);
            for k in 0..per_bay {
                let a = x0 + k as f64 * h;
                // Split at the load so each piece is smooth.
                let cuts: Vec<f64> = if a < 0.17 && 0.17 < a + h { vec![a, 0.17, a + h] } else { vec![a, a + h] };
                for w in cuts.windows(2) {
                    let (u, v) = (w[0], w[1]);
                    integral += (r.displacement(u) + 4.0 * r.displacement((u + v) / 2.0) + r.displacement(v - 1e-15))
                        * ((v - u) / 6.0);
                }
            }
        }
        let seats: Complex64 = (-bays..bays).map(|j| r.rail_seat_force(j)).sum();
        let expected = 1.0 + tr.rail_mass_kg_m() * om * om * integral;
        let e = (seats - expected).norm() / seats.norm().max(1.0);
        println!("{f} Hz: Σ R_j = {seats:.6e}, 1 + mr·ω²·∫w = {expected:.6e} ({e:.1e})");
        // Measured 4e-11 at most (2500 Hz: the far bays' share).
        assert!(e < 5e-10, "{f} Hz: {e:e}");
        for j in [-1, 0, 1, 4] {
            let z = r.sleeper_displacement(j);
            let inertia = -tr.sleeper_mass_kg_m() * d * om * om * z;
            let residual = r.rail_seat_force(j) - r.ballast_force(j) - inertia;
            assert!(residual.norm() <= 1e-12 * r.rail_seat_force(0).norm(), "sleeper {j}: {residual}");
        }
    }
}

/// Heckl's route, independently: the free Euler rail's Green's function
/// G₀(x) = −(e^(−β|x|) + i·e^(−iβ|x|))/(4EIβ³), β⁴ = mr·ω²/EI, and the reactions R_j = K_s·w_j of
/// the 2n + 1 sleepers nearest the load: w_j + K_s·Σₖ G₀(x_j − x_k)·w_k = G₀(x_j − ξ).
/// Returns G(x, ξ) and the reactions R_j = K_s·w_j, j = −n..=n.
fn heckl(tr: &Track, d: f64, n: i64, x: f64, xi: f64, om: f64) -> (Complex64, Vec<Complex64>) {
    let ei = tr.bending_stiffness();
    let beta = (tr.rail_mass_kg_m() * om * om / ei).sqrt().sqrt();
    let i = Complex64::i();
    let g0 = |x: f64| -((-beta * x.abs()).exp() + i * (-i * beta * x.abs()).exp()) / (4.0 * ei * beta.powi(3));
    let ks = d * tr.foundation_stiffness(om);
    let m = (2 * n + 1) as usize;
    let pos = |k: usize| (k as i64 - n) as f64 * d;
    let a = DMatrix::from_fn(
        m,
        m,
        |r, c| if r == c { Complex64::new(1.0, 0.0) } else { Complex64::new(0.0, 0.0) } + ks * g0(pos(r) - pos(c)),
    );
    let b = DVector::from_fn(m, |r, _| g0(pos(r) - xi));
    let w = a.lu().solve(&b).expect("regular");
    let g = g0(x - xi) - (0..m).map(|k| ks * g0(x - pos(k)) * w[k]).sum::<Complex64>();
    (g, w.iter().map(|w| ks * w).collect())
}

#[test]
fn heckls_free_rail_with_the_sleeper_reactions_agrees_on_a_long_truncated_track() {
    let tr = track();
    let t = discrete(0.6, 0.0);
    let mut worst = 0.0_f64;
    for f in [20.0, 100.0, 300.0, 800.0, 1500.0, 3000.0, 8000.0] {
        let om = omega(f);
        let ((near, _), (far, reactions)) = (heckl(&tr, 0.6, 150, 0.1, 0.35, om), heckl(&tr, 0.6, 300, 0.1, 0.35, om));
        let exact = t.receptance(0.1, 0.35, om);
        // The rail-seat forces are Heckl's reactions, sleeper by sleeper.
        let r = t.response(0.35, om);
        let largest = r.rail_seat_force(0).norm().max(r.rail_seat_force(1).norm());
        let seats = (-5..=5)
            .map(|j: i64| (r.rail_seat_force(j) - reactions[(j + 300) as usize]).norm() / largest)
            .fold(0.0, f64::max);
        println!("   rail-seat forces of sleepers −5..5 against Heckl's reactions: {seats:.1e} of the largest");
        worst = worst.max(seats);
        let e = (far - exact).norm() / exact.norm();
        let truncation = (near - far).norm() / exact.norm();
        println!(
            "{f} Hz: Heckl, 601 sleepers {far:.9e}, exact {exact:.9e}: {e:.1e} (150 → 300 a side: {truncation:.1e})"
        );
        worst = worst.max(e);
    }
    // Measured 2.7e-13 at most for G, 7.1e-12 for the sleeper forces (8 kHz): the truncation (the
    // damped waves' decay over 300 bays) and Heckl's own cancellation of 1/β³ terms.
    assert!(worst < 7e-11, "{worst:e}");
}

#[test]
fn bad_spacing_or_offset_is_refused_naming_the_field() {
    for (d, offset, field) in [
        (0.0, 0.0, "sleeper_spacing_m"),
        (-0.6, 0.0, "sleeper_spacing_m"),
        (f64::NAN, 0.0, "sleeper_spacing_m"),
        (f64::INFINITY, 0.0, "sleeper_spacing_m"),
        (0.6, 0.6, "sleeper_offset_m"),
        (0.6, -0.01, "sleeper_offset_m"),
        (0.6, f64::NAN, "sleeper_offset_m"),
    ] {
        let e = DiscreteTrack::new(track(), d, offset).unwrap_err();
        assert_eq!(e.field(), Some(field), "{e}");
        assert!(e.is_input_error());
        println!("{e}");
    }
    assert!(DiscreteTrack::new(track(), 0.6, 0.599).is_ok());
}

#[test]
fn the_moving_green_function_with_a_small_spacing_is_the_continuous_one() {
    // d = 0.05 m: the pinned-pinned frequency is 185 kHz, far above f_max; on the default grid the
    // tabulated h(s; ξ) must be TrackGreen's h(s) wherever the force acted in the bay.
    let tr = track();
    let (dt, horizon, f_max, df) = (4e-5, 0.06, 10_000.0, 10.0);
    let continuous = TrackGreen::new(&tr, f_max, df);
    let d = 0.05;
    let t = discrete(d, 0.01);
    let positions = [0.01, 0.01 + 0.25 * d, 0.01 + 0.5 * d, 3.7];
    let mut worst = 0.0_f64;
    for v in [0.0, 15.0, 40.0] {
        let h = t.moving_green(v, dt, horizon, &trapezoid(f_max, df), &positions).unwrap();
        let c = continuous.moving(v, dt, horizon);
        assert_eq!(h.samples[0].len(), c.samples.len());
        for (xi, row) in positions.iter().zip(&h.samples) {
            let e = row.iter().zip(&c.samples).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / c.peak();
            println!("V = {v} m/s, ξ = {xi}: max |h − h_continuous| = {e:.1e} of the peak");
            worst = worst.max(e);
        }
    }
    // Measured 2.9e-6 (above a sleeper).
    assert!(worst < 3e-5, "{worst:e}");
}

#[test]
fn the_moving_green_functions_time_integral_at_rest_is_the_static_receptance() {
    let tr = track();
    let t = discrete(0.6, 0.0);
    let integral = |row: &[f64], dt: f64| dt * (row.iter().sum::<f64>() - 0.5 * (row[0] + row[row.len() - 1]));
    // Over one whole period of the discrete transform, T = 1/df, the lags integrate every frequency
    // but 0 away: ∫h ds = G(ξ, ξ, 0) to rounding, wherever ξ is in the bay.
    let positions = [0.0, 0.15, 0.3, 0.45];
    let (dt, f_max, df) = (1e-4, 5000.0, 20.0);
    let h = t.moving_green(0.0, dt, 1.0 / df, &trapezoid(f_max, df), &positions).unwrap();
    for (xi, row) in positions.iter().zip(&h.samples) {
        let (i, g) = (integral(row, dt), t.receptance(*xi, *xi, 0.0).re);
        println!("T = 1/df, ξ = {xi}: ∫h ds = {i:.10e}, G(ξ, ξ, 0) = {g:.10e} ({:.1e})", rel(i, g));
        assert!(rel(i, g) < 1e-13, "{}", rel(i, g));
    }
    // On the default grid and horizon (60 ms), the part of g beyond T is left out: 0.17% on the
    // continuous track, 0.16% above a sleeper and 0.34% at midspan (the pinned-pinned wave, undamped,
    // decays slowly). At 1 cm/s it is the same to 1e-4.
    let (dt, horizon, f_max, df) = (4e-5, 0.06, 10_000.0, 10.0);
    let continuous = TrackGreen::new(&tr, f_max, df).moving(0.0, dt, horizon);
    let c = rel(integral(&continuous.samples, dt), tr.receptance(0.0, 0.0).re);
    println!("continuous: ∫h ds off G(0, 0) by {c:.2e}");
    for v in [0.0, 0.01] {
        let h = t.moving_green(v, dt, horizon, &trapezoid(f_max, df), &[0.0, 0.3]).unwrap();
        for (xi, row) in [0.0, 0.3].iter().zip(&h.samples) {
            let (i, g) = (integral(row, dt), t.receptance(*xi, *xi, 0.0).re);
            println!(
                "V = {v} m/s, T = {horizon} s, ξ = {xi}: ∫h ds = {i:.6e}, G(ξ, ξ, 0) = {g:.6e} ({:.2e})",
                rel(i, g)
            );
            assert!(rel(i, g) < 5e-3, "{}", rel(i, g));
        }
    }
    assert!(c < 2.5e-3);
}

#[test]
fn the_moving_green_function_is_periodic_in_the_load_position_and_refuses_bad_input() {
    let t = discrete(0.6, 0.2);
    let (dt, horizon, f_max, df) = (1e-4, 0.03, 5000.0, 20.0);
    let h = t.moving_green(20.0, dt, horizon, &trapezoid(f_max, df), &[0.35, 0.35 + 0.6, 0.35 - 1.8]).unwrap();
    let peak = h.samples[0].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    for row in &h.samples[1..] {
        let e = row.iter().zip(&h.samples[0]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / peak;
        assert!(e < 1e-10, "{e:e}");
    }
    for (args, field) in [
        ((-1.0, dt, horizon, f_max, df), "speed_m_s"),
        ((f64::NAN, dt, horizon, f_max, df), "speed_m_s"),
        ((20.0, 0.0, horizon, f_max, df), "time_step_s"),
        ((20.0, 0.1, horizon, f_max, df), "time_step_s"),
        ((20.0, dt, -1.0, f_max, df), "green_horizon_s"),
        ((20.0, dt, horizon, f64::INFINITY, df), "green_max_frequency_hz"),
        ((20.0, dt, horizon, f_max, 0.0), "green_frequency_step_hz"),
        ((20.0, dt, horizon, f_max, 2.0 * f_max), "green_frequency_step_hz"),
    ] {
        let e = t.moving_green(args.0, args.1, args.2, &trapezoid(args.3, args.4), &[0.0]).unwrap_err();
        assert_eq!(e.field(), Some(field), "{e}");
    }
}

fn timoshenko(d: f64, offset: f64) -> DiscreteTrack {
    // The reference's section (reference/track/README.md): G = 8.1e10 Pa, κ = 0.4, ρ = 7850 kg/m³.
    let section = Timoshenko { rail_shear_modulus_pa: 8.1e10, rail_shear_coefficient: 0.4, rail_density_kg_m3: 7850.0 };
    discrete(d, offset).with_rail(Rail::Timoshenko(section)).unwrap()
}

#[test]
fn timoshenko_static_state_and_receptance_equal_the_exact_periodic_beam() {
    // checks.csv, B1_discrete_static and B3_discrete_receptance, Timoshenko, d = 0.6 m.
    let p = 1e5;
    let t = timoshenko(0.6, 0.0);
    let mut worst = 0.0_f64;
    for (xi, w_ref, m_ref, seat_ref) in
        [(0.0, 0.5636310308e-3, 11420.05548, 52914.40179), (0.3, 0.6180400148e-3, 16232.94563, 42164.04712)]
    {
        let r = t.response(xi, 0.0);
        let seat = (-3..=3).map(|j| (p * r.rail_seat_force(j)).re).fold(0.0, f64::max);
        let ballast = (-3..=3).map(|j| (p * r.ballast_force(j)).re).fold(0.0, f64::max);
        let (w, m) = (p * r.displacement(xi).re, p * r.bending_moment(xi).re);
        let errors = [rel(w, w_ref), rel(m, m_ref), rel(seat, seat_ref), rel(ballast, seat_ref)];
        println!("Timoshenko, ξ = {xi}: w = {w:.10e} m, M = {m:.5} N·m, seat = {seat:.5} N; errors {errors:?}");
        worst = errors.iter().fold(worst, |a, &e| a.max(e));
    }
    let rows: [(f64, [f64; 2], [f64; 2]); 7] = [
        (0.0, [5.636310308e-09, 0.0], [6.180400148e-09, 0.0]),
        (100.0, [6.926702523e-09, -1.895265221e-09], [7.512505193e-09, -1.865323477e-09]),
        (300.0, [3.226947415e-10, -2.384250394e-09], [1.168901326e-09, -2.258610646e-09]),
        (500.0, [1.557494336e-11, -2.343744418e-09], [9.48496389e-10, -2.872162186e-09]),
        (800.0, [-6.16591492e-10, -8.73977021e-10], [4.600677513e-11, -1.653965671e-09]),
        (1500.0, [-3.834433685e-12, -4.325452145e-10], [-3.2446115e-10, -4.276008308e-10]),
        (2000.0, [-6.126010513e-11, -3.157910256e-10], [-1.695810129e-10, -2.953881663e-10]),
    ];
    for (f, above, mid) in rows {
        for (xi, r) in [(0.0, above), (0.3, mid)] {
            let g = t.receptance(xi, xi, omega(f));
            let r = Complex64::new(r[0], r[1]);
            let e = (g - r).norm() / r.norm();
            println!("Timoshenko, {f} Hz, ξ = {xi}: {g:.9e} against {r:.9e}: {e:.1e}");
            worst = worst.max(e);
        }
    }
    assert!(worst < 2e-9, "worst relative error {worst:e}");
}

#[test]
fn timoshenko_static_deflection_tends_to_the_continuous_track() {
    // checks.csv, B1_discrete_to_continuous, Timoshenko: the exact periodic beam at d = 0.3 … 0.0375 m
    // and the continuous Timoshenko track's 0.5852668494 mm (a wavenumber integral).
    let continuous = 0.5852668494e-3;
    let rows = [
        (0.3, 0.5810667691e-3, 0.5910336856e-3),
        (0.15, 0.5842869969e-3, 0.5865785988e-3),
        (0.075, 0.5850260502e-3, 0.5855870983e-3),
        (0.0375, 0.5852069058e-3, 0.5853464383e-3),
    ];
    let mut worst = 0.0_f64;
    let mut last_gap = f64::INFINITY;
    for (d, sleeper_ref, mid_ref) in rows {
        let t = timoshenko(d, 0.0);
        let above = 1e5 * t.receptance(0.0, 0.0, 0.0).re;
        let mid = 1e5 * t.receptance(d / 2.0, d / 2.0, 0.0).re;
        let errors = [rel(above, sleeper_ref), rel(mid, mid_ref)];
        let gap = rel(above, continuous).max(rel(mid, continuous));
        println!("Timoshenko, d = {d}: above {above:.10e}, midspan {mid:.10e}; errors {errors:?}; gap {gap:.2e}");
        worst = errors.iter().fold(worst, |a, &e| a.max(e));
        // The shear kink under the load makes the gap fall as d² only (each halving: 4.4, 4.1, 4.0 times).
        assert!(gap < last_gap / 3.5, "d = {d}: {gap:e} after {last_gap:e}");
        last_gap = gap;
    }
    assert!(worst < 1e-8, "worst relative error {worst:e}");
}

#[test]
fn timoshenko_midspan_receptance_peaks_at_its_pinned_pinned_frequency() {
    // The free Timoshenko rail's lower branch at k = π/d: (mr·ω² − κGA·k²)(ρI·ω² − EI·k² − κGA) = (κGA·k)².
    let tr = track();
    let (ei, mr) = (tr.bending_stiffness(), tr.rail_mass_kg_m());
    let (kga, rho_i) = (0.4 * 8.1e10 * mr / 7850.0, 7850.0 * tr.rail_second_moment_m4());
    let k = PI / 0.6;
    // a·Ω² + b·Ω + c = 0 in Ω = ω².
    let (a, b, c) = (
        mr * rho_i,
        -(mr * (ei * k * k + kga) + kga * k * k * rho_i),
        kga * k * k * (ei * k * k + kga) - (kga * k).powi(2),
    );
    let omega_pp = ((-b - (b * b - 4.0 * a * c).sqrt()) / (2.0 * a)).sqrt();
    let f_pp = omega_pp / (2.0 * PI);
    println!("Timoshenko f_pp = {f_pp:.6} Hz");
    assert!((f_pp - 1005.531116).abs() < 1e-5, "{f_pp}");
    let t = timoshenko(0.6, 0.0);
    let argmax = |step: f64| {
        (0..=(400.0 / step) as usize)
            .map(|i| 800.0 + i as f64 * step)
            .map(|f| (f, t.receptance(0.3, 0.3, omega(f)).norm()))
            .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a })
            .0
    };
    // checks.csv, B3_pinned_pinned: 1006 Hz on the 1 Hz grid (TM), 1005 Hz on the 5 Hz grid (FE).
    assert_eq!(argmax(1.0), 1006.0);
    assert_eq!(argmax(5.0), 1005.0);
    let scaled = |delta: f64| delta.abs().sqrt() * t.receptance(0.3, 0.3, omega(f_pp + delta)).norm();
    let limit = scaled(-1e-6);
    for delta in [-1e-4, 1e-6, 1e-4] {
        let e = rel(scaled(delta), limit);
        println!("Timoshenko f_pp {delta:+e} Hz: √|Δf|·|G_mid| = {:.6e} ({e:.1e} off)", scaled(delta));
        assert!(e < 1e-2, "Δf = {delta}: {e}");
    }
}

#[test]
fn timoshenko_reciprocity_periodicity_and_its_euler_limit() {
    let t = timoshenko(0.6, 0.13);
    for f in [0.0, 300.0, 1005.0, 3000.0, 10_000.0] {
        let om = omega(f);
        let mut worst = 0.0_f64;
        for (x, xi) in [(0.13, 1.71), (-2.4, 0.45), (0.31, 0.29)] {
            let scale = t.receptance(x, x, om).norm().max(t.receptance(xi, xi, om).norm());
            let g = t.receptance(x, xi, om);
            worst = worst.max((g - t.receptance(xi, x, om)).norm() / scale);
            worst = worst.max((g - t.receptance(x + 0.6, xi + 0.6, om)).norm() / scale);
        }
        println!("Timoshenko, {f} Hz: reciprocity and periodicity within {worst:.1e}");
        // Measured 2.8e-14 at most (10 kHz).
        assert!(worst < 1e-12, "{f} Hz: {worst:e}");
    }
    // Shear-rigid and without rotary inertia (G → ∞, ρ → 0 at fixed mr), it is the Euler rail.
    let stiff = Timoshenko { rail_shear_modulus_pa: 8.1e16, rail_shear_coefficient: 0.4, rail_density_kg_m3: 1e-3 };
    let (euler, limit) = (discrete(0.6, 0.13), discrete(0.6, 0.13).with_rail(Rail::Timoshenko(stiff)).unwrap());
    // (Not at Euler's f_pp, where the limit's own edge, shifted by 1e-8, is singular.)
    for f in [0.0, 300.0, 2000.0, 5000.0] {
        let om = omega(f);
        let e = (limit.receptance(0.1, 0.4, om) - euler.receptance(0.1, 0.4, om)).norm()
            / euler.receptance(0.4, 0.4, om).norm();
        println!("Timoshenko, G = 8.1e16 Pa, ρ = 1e-3 kg/m³, {f} Hz: {e:.1e} from Euler");
        assert!(e < 1e-6, "{f} Hz: {e:e}");
    }
    let bad = Timoshenko { rail_shear_coefficient: 0.0, ..stiff };
    assert_eq!(euler.with_rail(Rail::Timoshenko(bad)).unwrap_err().field(), Some("rail_shear_coefficient"));
}

#[test]
fn the_edge_corrected_transform_converges_in_df_between_sleepers() {
    // The trapezoidal rule in frequency meets the pinned-pinned edges' |f − f_pp|^(−1/2): between
    // sleepers halving df from 10 to 5 Hz moves h by 1.7% (Euler) and 2.1% (Timoshenko) of its peak.
    // With the edges' part integrated in closed form it moves by 1.5e-4 and 4.6e-4, as above a sleeper.
    // The bending moment at the contact likewise: 1.8% → 3.8e-4.
    let (dt, horizon, f_max) = (4e-5, 0.06, 10_000.0);
    let positions = [0.0, 0.15, 0.3];
    for (name, t, quantity, tol) in [
        ("Euler", discrete(0.6, 0.0), ContactQuantity::Displacement, 2e-3),
        ("Timoshenko", timoshenko(0.6, 0.0), ContactQuantity::Displacement, 5e-3),
        ("Euler, moment", discrete(0.6, 0.0), ContactQuantity::BendingMoment, 4e-3),
    ] {
        let run = |df: f64, rule| {
            let grid = FrequencyGrid { max_frequency_hz: f_max, frequency_step_hz: df, rule };
            t.moving_contact_green(quantity, 15.0, dt, horizon, &grid, &positions).unwrap().samples
        };
        let change = |a: &[Vec<f64>], b: &[Vec<f64>], i: usize| {
            let peak = a[i].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            a[i].iter().zip(&b[i]).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / peak
        };
        let (plain, plain_half) = (run(10.0, FrequencyRule::Trapezoid), run(5.0, FrequencyRule::Trapezoid));
        let (edge, edge_half) = (run(10.0, FrequencyRule::EdgeCorrected), run(5.0, FrequencyRule::EdgeCorrected));
        for (i, xi) in positions.iter().enumerate() {
            let (p, e) = (change(&plain, &plain_half, i), change(&edge, &edge_half, i));
            println!("{name}, ξ = {xi}: df 10 → 5 Hz moves h by {p:.1e} (trapezoid), {e:.1e} (edge-corrected)");
            assert!(e < tol, "{name}, ξ = {xi}: {e:e}");
            if i > 0 {
                assert!(p > 1e-2, "{name}, ξ = {xi}: the trapezoid's {p:e}");
            }
        }
    }
}

#[test]
fn the_pinned_pinned_frequencies_are_the_free_rails_modes_of_wave_number_n_pi_over_d() {
    let euler = discrete(0.6, 0.0).pinned_pinned_frequencies_hz(10_000.0);
    println!("Euler: {euler:?}");
    assert_eq!(euler.len(), 2);
    assert!((euler[0] - 1285.330128).abs() < 1e-5 && (euler[1] / euler[0] - 4.0).abs() < 1e-14);
    let timo = timoshenko(0.6, 0.0).pinned_pinned_frequencies_hz(10_000.0);
    println!("Timoshenko: {timo:?}");
    assert!((timo[0] - 1005.531116).abs() < 1e-5, "{}", timo[0]);
    // Each is an edge where the receptance between sleepers grows as |Δf|^(−1/2) (at 0.11 m from a
    // sleeper, off every mode's nodes sin(nπx/d) = 0 up to n = 7). The upper branch's (7257 Hz, a
    // rotation mode) moves the rail little: its √Δf·|G| is 1.9e-12 m/N·√Hz against 1e-9 for the
    // others, so the regular part still shows at 1e-6 Hz (3%). Off an edge √Δf·|G| would fall 10
    // times from 1e-6 to 1e-8 Hz.
    let t = timoshenko(0.6, 0.0);
    for &f in &timo {
        let g = |delta: f64| {
            let f_plus = f + delta;
            (f_plus - f).sqrt() * t.receptance(0.11, 0.11, 2.0 * PI * f_plus).norm()
        };
        let e = rel(g(1e-6), g(1e-8));
        println!("Timoshenko edge {f:.3} Hz: √Δf·|G| = {:.4e} at 1e-6 Hz, {:.4e} at 1e-8 Hz", g(1e-6), g(1e-8));
        assert!(e < 0.1, "{f} Hz: {e}");
    }
    // With d = 0.05 m none is below 10 kHz, and the edge-corrected transform is the trapezoidal one.
    let small = discrete(0.05, 0.0);
    assert!(small.pinned_pinned_frequencies_hz(10_000.0).is_empty());
    let run = |rule| {
        let grid = FrequencyGrid { max_frequency_hz: 5000.0, frequency_step_hz: 20.0, rule };
        small.moving_green(15.0, 1e-4, 0.02, &grid, &[0.01]).unwrap()
    };
    assert_eq!(run(FrequencyRule::Trapezoid), run(FrequencyRule::EdgeCorrected));
}

#[test]
fn the_moment_and_sleeper_force_kernels_integrate_to_their_static_values() {
    // Over one whole period T = 1/df at rest the trapezoidal transform keeps only ω = 0: ∫ m ds is
    // the static moment under the load, ∫ r_j ds each sleeper's static rail-seat (and ballast) force,
    // and the sleepers' together carry the load.
    let t = discrete(0.6, 0.0);
    let (dt, f_max, df) = (1e-4, 5000.0, 20.0);
    let grid = trapezoid(f_max, df);
    let integral = |row: &[f64]| dt * (row.iter().sum::<f64>() - 0.5 * (row[0] + row[row.len() - 1]));
    let positions = [0.0, 0.3, 0.41];
    let m = t.moving_contact_green(ContactQuantity::BendingMoment, 0.0, dt, 1.0 / df, &grid, &positions).unwrap();
    let sleepers: Vec<i64> = (-40..=40).collect();
    let r = t.sleeper_force_green(dt, 1.0 / df, &grid, &positions, &sleepers).unwrap();
    for (i, &xi) in positions.iter().enumerate() {
        let statics = t.response(xi, 0.0);
        let (mi, ms) = (integral(&m.samples[i]), statics.bending_moment(xi).re);
        println!("ξ = {xi}: ∫ m ds = {mi:.10e}, static M = {ms:.10e} ({:.1e})", rel(mi, ms));
        assert!(rel(mi, ms) < 1e-12, "{}", rel(mi, ms));
        let j0 = statics.load_sleeper();
        let mut total = 0.0;
        for (s, &j) in sleepers.iter().enumerate() {
            let (seat, ballast) = (integral(&r.rail_seat[i][s]), integral(&r.ballast[i][s]));
            let exact = statics.rail_seat_force(j0 + j).re;
            assert!((seat - exact).abs() < 1e-12 && (ballast - exact).abs() < 1e-12, "sleeper {j}: {seat} {exact}");
            total += seat;
        }
        assert!((total - 1.0).abs() < 1e-12, "Σ ∫ r_j ds = {total}");
    }
    // The sleeper under the load takes the impulse first: its force peaks before its neighbours'.
    let peak_at = |row: &[f64]| row.iter().enumerate().fold((0, 0.0), |a, (k, &x)| if x > a.1 { (k, x) } else { a });
    let (under, next) = (peak_at(&r.rail_seat[0][40]), peak_at(&r.rail_seat[0][41]));
    println!(
        "load above sleeper 0: its rail-seat force peaks at {} ms, sleeper 1's at {} ms",
        under.0 as f64 * 0.1,
        next.0 as f64 * 0.1
    );
    assert!(under.0 <= next.0 && under.1 > next.1);
}

#[test]
fn the_moment_kernel_with_a_small_spacing_is_the_continuous_tracks() {
    // The continuous track's moving moment kernel: −EI·∂²/∂x² of eq. 18's waves, Σ Aₗλₗ²·e^(λₗ·Vs),
    // by the same trapezoidal sum.
    let tr = track();
    let (dt, horizon, f_max, df): (f64, f64, f64, f64) = (1e-4, 0.03, 5000.0, 20.0);
    let v = 20.0;
    let m_max = (f_max / df) as usize;
    let n = (horizon / dt).round() as usize;
    let mut continuous = vec![0.0; n + 1];
    for m in 0..=m_max {
        let w = if m == 0 || m == m_max { 0.5 } else { 1.0 } * df;
        let om = omega(m as f64 * df);
        let terms = tr.wave_terms(om);
        for (k, c) in continuous.iter_mut().enumerate() {
            let s = k as f64 * dt;
            let curvature: Complex64 = terms.iter().map(|(a, l)| a * l * l * (l * v * s).exp()).sum();
            *c += 2.0 * w * (-tr.bending_stiffness() * curvature * Complex64::from_polar(1.0, om * s)).re;
        }
    }
    let peak = continuous.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    let mut last = f64::INFINITY;
    for d in [0.1, 0.05, 0.025] {
        let t = discrete(d, 0.0);
        let grid = trapezoid(f_max, df);
        let h = t.moving_contact_green(ContactQuantity::BendingMoment, v, dt, horizon, &grid, &[0.0, 0.5 * d]);
        let mut worst = 0.0_f64;
        for (xi, row) in [0.0, 0.5 * d].iter().zip(&h.unwrap().samples) {
            let e = row.iter().zip(&continuous).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / peak;
            println!("d = {d} m, ξ = {xi}: max |m − m_continuous| = {e:.1e} of the peak ({peak:.4e} N·m/(N·s))");
            worst = worst.max(e);
        }
        assert!(worst < last / 3.0, "d = {d}: {worst:e} after {last:e}");
        last = worst;
    }
    assert!(last < 1e-3, "{last:e}");
}

#[test]
fn the_trapezoidal_and_edge_corrected_transforms_converge_to_one_limit() {
    // Up to 2 kHz (the first edge only), midspan, 15 m/s: the edge-corrected transform settles by
    // df = 1 Hz, and the trapezoidal one creeps towards the same limit as df → 0.
    let t = discrete(0.6, 0.0);
    let run = |df: f64, rule| {
        let grid = FrequencyGrid { max_frequency_hz: 2000.0, frequency_step_hz: df, rule };
        t.moving_green(15.0, 2.5e-4, 0.06, &grid, &[0.3]).unwrap().samples.remove(0)
    };
    let limit = run(0.1, FrequencyRule::EdgeCorrected);
    let peak = limit.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let off = |a: &[f64]| a.iter().zip(&limit).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / peak;
    let edge: Vec<f64> = [10.0, 1.0].iter().map(|&df| off(&run(df, FrequencyRule::EdgeCorrected))).collect();
    let plain: Vec<f64> = [10.0, 1.0, 0.1, 0.05].iter().map(|&df| off(&run(df, FrequencyRule::Trapezoid))).collect();
    println!("off the edge-corrected df = 0.1 Hz, of the peak: edge-corrected at 10, 1 Hz {edge:?}");
    println!("  trapezoidal at 10, 1, 0.1, 0.05 Hz {plain:?}");
    // Measured: edge-corrected 2.8e-4 and 2.7e-6; trapezoidal 5.8e-3, 2.1e-3, 6.9e-4, 4.3e-4 (about
    // as sqrt(df)).
    assert!(edge[0] < 3e-3 && edge[1] < 3e-5, "{edge:?}");
    assert!(plain.windows(2).all(|w| w[1] < w[0]) && plain[3] < 1e-3 && plain[0] > 10.0 * edge[0], "{plain:?}");
}
