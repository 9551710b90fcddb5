use super::floquet::*;
use super::kernels::*;
use super::quadrature::*;
use super::rail::*;
use super::tabulation::*;
use super::*;
use crate::track::Timoshenko;
use crate::Case;

fn default_track(d: f64) -> DiscreteTrack {
    DiscreteTrack::new(Case::default().resolve().unwrap().0.track, d, 0.0).unwrap()
}

/// max|a − b| over two tabulations, relative to b's peak.
fn apart(a: &BayMovingGreen, b: &BayMovingGreen) -> f64 {
    let (a, b) = (a.samples.concat(), b.samples.concat());
    let peak = b.iter().fold(0.0_f64, |m, h| m.max(h.abs()));
    a.iter().zip(&b).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / peak
}

#[test]
fn the_series_and_the_closed_form_agree_where_they_meet() {
    for b4 in [16.0, 16.5, 40.0] {
        let rail = EulerRail { b4, scale: 1.0, spacing_m: 1.0 };
        for l in [0.9, 1.0, 1.1] {
            let (a, b) = (rail.fundamental_series(l), rail.fundamental_closed(l));
            for k in 0..4 {
                assert!((a[k] - b[k]).abs() < 1e-14 * a[k].abs(), "b⁴ = {b4}, ℓ = {l}, c{k}: {} {}", a[k], b[k]);
            }
        }
    }
}

#[test]
fn the_free_rails_transfer_matrix_composes_and_is_symplectic() {
    let t = default_track(0.6);
    // J pairs w with Q and θ with M: Tᵀ·J·T = J.
    let mut j = Matrix4::<f64>::zeros();
    (j[(0, 3)], j[(3, 0)], j[(1, 2)], j[(2, 1)]) = (1.0, -1.0, -1.0, 1.0);
    for f in [0.0, 300.0, 1285.0, 10_000.0] {
        let rail = EulerRail::new(&t.track, 0.6, 2.0 * std::f64::consts::PI * f);
        let (a, b, ab) = (rail.transfer(0.3), rail.transfer(0.55), rail.transfer(0.85));
        let e = (a * b - ab).norm() / ab.norm();
        let s = (ab.transpose() * j * ab - j).norm() / ab.norm().powi(2);
        assert!(e < 1e-14 && s < 1e-14, "{f} Hz: composition {e:e}, symplectic {s:e}");
    }
}

#[test]
fn the_euler_rails_fundamental_solutions_are_the_exponential_of_its_first_order_system() {
    let track = Case::default().resolve().unwrap().0.track;
    let section = Timoshenko { rail_shear_modulus_pa: 1.0, rail_shear_coefficient: 1.0, rail_density_kg_m3: 1.0 };
    let mut worst = 0.0_f64;
    for f in [0.0, 100.0, 1285.0, 4000.0, 10_000.0] {
        let om = 2.0 * std::f64::consts::PI * f;
        let euler = EulerRail::new(&track, 0.6, om);
        let mut system = TimoshenkoRail::new(&track, &section, 0.6, om);
        // No shear flexibility, no rotary inertia.
        (system.system[(0, 3)], system.system[(2, 1)]) = (0.0, 0.0);
        for l in [0.0, 0.2, 0.5, 0.97, 1.0] {
            let (a, b) = (euler.transfer(l), system.transfer(l));
            worst = worst.max((a - b).norm() / a.norm());
        }
    }
    println!("max |T_fundamental − exp(A·ℓ)|/|T| = {worst:.1e}");
    assert!(worst < 1e-13, "{worst:e}");
}

#[test]
fn the_fresnel_integral_agrees_with_a_fine_quadrature_on_both_sides_of_its_switch() {
    // E(a, U) = ∫₀^U e^{iau²} du by Simpson's rule on 2 000 000 panels (error ≈ (2aU·h)⁴/180 ≤ 1e-14).
    let simpson = |a: f64, u: f64| {
        let n = 2_000_000;
        let h = u / n as f64;
        let f = |x: f64| Complex64::from_polar(1.0, a * x * x);
        let inner: Complex64 = (1..n).map(|k| f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 }).sum();
        (f(0.0) + inner + f(u)) * (h / 3.0)
    };
    let mut worst = 0.0_f64;
    for (a, u) in [(0.0, 30.0), (0.05, 20.0), (0.1, 19.9), (0.1, 20.1), (0.377, 30.0), (0.377, 93.0), (2.0, 5.0)] {
        let (e, s) = (fresnel(a, u), simpson(a, u));
        let err = (e - s).norm() / s.norm();
        println!("E({a}, {u}) = {e:.12} (z = {:.1}): {err:.1e} from Simpson", a * u * u);
        worst = worst.max(err);
    }
    // Measured 1.3e-13 at most (the sum of 2 000 000 terms rounds to about that).
    assert!(worst < 1e-12, "{worst:e}");
}

#[test]
fn the_floquet_subspaces_are_invariant_and_split_by_decay() {
    let t = default_track(0.6);
    for f in [0.0, 100.0, 1000.0, 1285.0, 3000.0, 10_000.0] {
        let b = Bays::new(&t, 2.0 * std::f64::consts::PI * f);
        let c = jump(b.kappa) * b.rail.transfer(1.0).map(Complex64::from);
        let (dec, gro) = floquet_multipliers(&c);
        for mu in dec.iter().chain(&gro) {
            // det(C − μ) relative to the product of the distances to the other multipliers.
            let others: Complex64 = dec.iter().chain(&gro).filter(|m| *m != mu).map(|m| mu - m).product();
            let det = (c - Mat4::identity() * *mu).determinant();
            assert!((det / others).norm() < 1e-9 * mu.norm().max(1.0), "{f} Hz: μ = {mu}");
        }
        for (s, right) in [(&b.right, true), (&b.left, false)] {
            let mut worst = 0.0_f64;
            for k in 0..2 {
                let image = s.basis[0] * s.cell[(0, k)] + s.basis[1] * s.cell[(1, k)];
                worst = worst.max((c * s.basis[k] - image).norm() / c.norm());
            }
            let eig = s.cell.eigenvalues().expect("2 × 2");
            println!("{f} Hz: right {right}: |μ| = {:.3e} {:.3e}, residual {worst:.1e}", eig[0].norm(), eig[1].norm());
            // Measured 8.1e-13 at most (10 kHz).
            assert!(worst < 1e-11, "{f} Hz: invariance residual {worst:e}");
            assert!(eig.iter().all(|m| (m.norm() < 1.0) == right), "{f} Hz: {eig:?}");
        }
    }
}

#[test]
fn the_field_along_the_lags_is_the_field_at_each_point() {
    let euler = DiscreteTrack::new(Case::default().resolve().unwrap().0.track, 0.6, 0.25).unwrap();
    let section = Timoshenko { rail_shear_modulus_pa: 8.1e10, rail_shear_coefficient: 0.4, rail_density_kg_m3: 7850.0 };
    for t in [euler, euler.with_rail(Rail::Timoshenko(section)).unwrap()] {
        for f in [0.0, 700.0, 5000.0, 10_000.0] {
            let r = t.response(0.4, 2.0 * std::f64::consts::PI * f);
            let mut along = Vec::new();
            // Steps of 0.5 mm (40 m/s at 12.5 µs): 1 200 a bay.
            r.displacements_along(0.4, 5e-4, 4000, &mut along);
            let mut worst = 0.0_f64;
            for (k, g) in along.iter().enumerate() {
                let direct = r.displacement(0.4 + 5e-4 * k as f64);
                worst = worst.max((g - direct).norm() / r.displacement(0.4).norm());
            }
            println!("{:?}, {f} Hz: carried along the lags within {worst:.1e} of the point receptance", t.rail());
            // Measured 2.2e-12 at most (Euler, 10 kHz).
            assert!(worst < 2e-11, "{f} Hz: {worst:e}");
        }
    }
}

fn timoshenko_section() -> Timoshenko {
    Timoshenko { rail_shear_modulus_pa: 8.1e10, rail_shear_coefficient: 0.4, rail_density_kg_m3: 7850.0 }
}

/// Both rails on sleepers every 0.6 m, sleeper 0 at `offset`.
fn both_rails(offset: f64) -> [DiscreteTrack; 2] {
    let euler = DiscreteTrack::new(Case::default().resolve().unwrap().0.track, 0.6, offset).unwrap();
    [euler, euler.with_rail(Rail::Timoshenko(timoshenko_section())).unwrap()]
}

/// The field of `q` along x₀ + kΔx by the waves (`None` where they are not used).
fn field_by_waves(
    r: &PeriodicResponse,
    q: ContactQuantity,
    x0: f64,
    step: f64,
    count: usize,
) -> Option<Vec<Complex64>> {
    let waves = r.bays.rail.waves()?;
    let ratios: [Complex64; 4] =
        std::array::from_fn(|w| (waves.exponents[w] * (step / r.bays.track.sleeper_spacing_m)).exp());
    let mut out = Vec::new();
    let (component, scale) = r.bays.component(q);
    r.wave_stretches(&waves, x0, step, count, |range, amplitudes| {
        let mut x = waves.parts(component, scale, &amplitudes);
        for _ in range {
            out.push(x[0] + x[1] + x[2] + x[3]);
            for (x, z) in x.iter_mut().zip(&ratios) {
                *x *= z;
            }
        }
    });
    Some(out)
}

#[test]
fn the_free_rails_waves_are_its_transfer_matrix() {
    for t in both_rails(0.0) {
        assert!(RailField::new(&t, 0.0).waves().is_none(), "the four waves merge at ω = 0");
        let mut worst = 0.0_f64;
        // 5 675 Hz is the grid's closest to the Timoshenko rail's cut-off (two of its waves merge).
        for f in [5.0, 20.0, 100.0, 1285.0, 5000.0, 5675.0, 10_000.0] {
            let rail = RailField::new(&t, 2.0 * std::f64::consts::PI * f);
            let w = rail.waves().expect("well conditioned");
            for l in [0.0, 0.25, 1.0] {
                let diagonal = Mat4::from_diagonal(&Vec4::from_fn(|i, _| (w.exponents[i] * l).exp()));
                let by_waves = w.vectors * diagonal * w.inverse;
                let t = rail.transfer(l).map(Complex64::from);
                worst = worst.max((by_waves - t).norm() / t.norm());
            }
        }
        println!("{:?}: V·diag(e^(kℓ))·V⁻¹ within {worst:.1e} of T(ℓ)", t.rail());
        // Measured 1.6e-15 (Euler), 3.4e-15 (Timoshenko).
        assert!(worst < 3e-14, "{worst:e}");
    }
}

#[test]
fn the_waves_along_the_lags_are_the_carried_state_on_the_whole_grid() {
    // Every 5 Hz to 10 kHz, 4 positions, 1 501 lags of 0.6 mm (15 m/s at 40 µs: 0.9 m, two
    // sleepers passed), against the state carried lag by lag by T(Δx/d).
    for t in both_rails(0.0) {
        for q in [ContactQuantity::Displacement, ContactQuantity::BendingMoment] {
            let (mut low, mut high) = ((0.0_f64, 0.0), (0.0_f64, 0.0));
            for f in (1..=2000).map(|m| m as f64 * 5.0) {
                let b = Bays::new(&t, 2.0 * std::f64::consts::PI * f);
                for xi in [0.0, 0.15, 0.3, 0.525] {
                    let r = b.load(xi);
                    let mut carried = Vec::new();
                    r.field_along(q, xi, 6e-4, 1501, &mut carried);
                    let waves = field_by_waves(&r, q, xi, 6e-4, 1501).expect("well conditioned above 0 Hz");
                    let peak = carried.iter().fold(0.0_f64, |a, v| a.max(v.norm()));
                    let e = carried.iter().zip(&waves).fold(0.0_f64, |a, (x, y)| a.max((x - y).norm())) / peak;
                    let worst = if f <= 3000.0 { &mut low } else { &mut high };
                    if e > worst.0 {
                        *worst = (e, f);
                    }
                }
            }
            println!(
                "{:?}, {q:?}: within {:.1e} of the peak to 3 kHz ({} Hz), {:.1e} above ({} Hz)",
                t.rail(),
                low.0,
                low.1,
                high.0,
                high.1
            );
            // Measured to 3 kHz: 4.2e-12 at most (Timoshenko, 5 Hz: the waves' condition 138).
            // Above, up to 5.0e-9 (Euler, 9 965 Hz; Timoshenko 1.9e-13): the carried state's
            // error, which grows with the evanescent wave across the load's bay (next test).
            assert!(low.0 < 4e-11, "{low:?}");
            assert!(high.0 < 5e-8, "{high:?}");
        }
    }
}

/// Heckl's route for the Euler rail (the free rail's Green's function and the reactions of the
/// 2n + 1 sleepers nearest the load, as `tests/discrete.rs`): G(x, ξ, ω).
fn heckl(track: &Track, d: f64, n: i64, x: f64, xi: f64, om: f64) -> Complex64 {
    let ei = track.bending_stiffness();
    let beta = (track.rail_mass_kg_m * om * om / ei).sqrt().sqrt();
    let i = Complex64::i();
    let g0 = |x: f64| -((-beta * x.abs()).exp() + i * (-i * beta * x.abs()).exp()) / (4.0 * ei * beta.powi(3));
    let ks = d * track.foundation_stiffness(om);
    let m = (2 * n + 1) as usize;
    let pos = |k: usize| (k as i64 - n) as f64 * d;
    let a = nalgebra::DMatrix::from_fn(m, m, |r, c| {
        let one = if r == c { 1.0 } else { 0.0 };
        ks * g0(pos(r) - pos(c)) + one
    });
    let b = nalgebra::DVector::from_fn(m, |r, _| g0(pos(r) - xi));
    let w = a.lu().solve(&b).expect("regular");
    g0(x - xi) - (0..m).map(|k| ks * g0(x - pos(k)) * w[k]).sum::<Complex64>()
}

#[test]
fn across_the_loads_bay_at_10_khz_the_waves_keep_the_digits_that_the_carried_state_loses() {
    // The evanescent wave grows e^8.7 across a bay at 9 965 Hz: carried from the load, the
    // state's rounding grows with it; the waves take the growing one from the bay's far end.
    let [t, _] = both_rails(0.0);
    let om = 2.0 * std::f64::consts::PI * 9965.0;
    let b = Bays::new(&t, om);
    let (mut waves_worst, mut carried_worst, mut waves_at_end) = (0.0_f64, 0.0_f64, 0.0_f64);
    for xi in [0.0, 0.3, 0.525] {
        let r = b.load(xi);
        let mut carried = Vec::new();
        r.field_along(ContactQuantity::Displacement, xi, 6e-4, 1501, &mut carried);
        let waves = field_by_waves(&r, ContactQuantity::Displacement, xi, 6e-4, 1501).unwrap();
        let peak = carried.iter().fold(0.0_f64, |a, v| a.max(v.norm()));
        // Lags in the load's bay, up to just before the next sleeper.
        let last = ((0.6 - xi) / 6e-4) as usize - 1;
        for k in [0, last / 2, last * 9 / 10, last] {
            let h = heckl(t.track(), 0.6, 200, xi + 6e-4 * k as f64, xi, om);
            let (w, c) = ((waves[k] - h).norm() / peak, (carried[k] - h).norm() / peak);
            println!("ξ = {xi}, lag {k}: waves {w:.1e}, carried {c:.1e} of the peak from Heckl's route");
            (waves_worst, carried_worst) = (waves_worst.max(w), carried_worst.max(c));
            if k == last {
                waves_at_end = waves_at_end.max(w);
            }
        }
    }
    println!("worst: waves {waves_worst:.1e} ({waves_at_end:.1e} at the bay's end), carried {carried_worst:.1e}");
    // Measured: waves 1.7e-10 (at the load, as the carried state: the receptance's own error
    // there), 9.7e-12 at the bay's end, where the carried state is 4.7e-9 off.
    assert!(waves_worst < 2e-9, "{waves_worst:e}");
    assert!(waves_at_end < 1e-10, "{waves_at_end:e}");
}

#[test]
fn the_kernels_by_the_waves_are_the_kernels_by_the_carried_state() {
    // The whole moving-contact kernels (causal, edge-corrected, df = 5 Hz to 10 kHz, 60 ms at
    // 40 µs), by both routes, relative to each kernel's peak.
    let grid = FrequencyGrid { max_frequency_hz: 10_000.0, frequency_step_hz: 5.0, rule: FrequencyRule::EdgeCorrected };
    let xs = [0.0, 0.175, 0.3];
    for t in both_rails(0.0) {
        for q in [ContactQuantity::Displacement, ContactQuantity::BendingMoment] {
            for v in [5.0, 40.0] {
                let kernel =
                    |route| t.contact_green_sums(&[q], v, 4e-5, 0.06, Some(5e-3), &grid, &xs, route).unwrap().remove(0);
                let e = apart(&kernel(Route::Waves), &kernel(Route::Carried));
                println!("{:?}, {q:?}, {v} m/s: within {e:.1e} of the peak", t.rail());
                // Measured 1.8e-12 at most (Euler, moment, 40 m/s; with 24 positions at 15 m/s,
                // 1.3e-11).
                assert!(e < 2e-11, "{e:e}");
            }
        }
    }
}

#[test]
fn the_kernels_at_a_receiver_ahead_or_behind_by_the_waves_are_those_by_the_carried_state() {
    // A bogie's cross kernels, g(ξ ± a + V·s, ξ, s), by both routes (the waves' stretches from any
    // start, split at the load, against the state carried lag by lag), relative to each kernel's
    // peak; and at offset 0 the one wheel's kernels to the bit.
    let grid = FrequencyGrid { max_frequency_hz: 10_000.0, frequency_step_hz: 5.0, rule: FrequencyRule::EdgeCorrected };
    let xs = [0.0, 0.175, 0.3];
    for t in both_rails(0.0) {
        let q = [ContactQuantity::Displacement, ContactQuantity::BendingMoment];
        let own = t.contact_green_sums(&q, 40.0, 4e-5, 0.06, Some(5e-3), &grid, &xs, Route::Waves).unwrap();
        let at_zero = t.contact_green_sums_at(&q, 40.0, 4e-5, 0.06, Some(5e-3), &grid, &xs, 0.0, Route::Waves).unwrap();
        assert_eq!(own, at_zero);
        for offset in [3.0, -3.0, -0.1] {
            let kernel =
                |route| t.contact_green_sums_at(&q, 40.0, 4e-5, 0.06, Some(5e-3), &grid, &xs, offset, route).unwrap();
            let (waves, carried) = (kernel(Route::Waves), kernel(Route::Carried));
            for (k, (w, c)) in waves.iter().zip(&carried).enumerate() {
                let e = apart(w, c);
                println!("{:?}, {:?}, offset {offset} m: within {e:.1e} of the peak", t.rail(), q[k]);
                assert!(e < 1e-9, "{e:e}");
            }
        }
    }
}

#[test]
fn the_wave_sums_are_the_same_bits_with_or_without_fma_and_are_the_powers() {
    let x = [Complex64::new(0.3, -1.2), Complex64::new(-0.7, 0.1), Complex64::new(2.0, 0.5), Complex64::new(0.01, 0.9)];
    let z = [
        Complex64::from_polar(0.999, 0.01),
        Complex64::from_polar(1.002, -0.3),
        Complex64::from_polar(0.95, 2.0),
        Complex64::from_polar(1.0, 0.001),
    ];
    let z4 = z.map(|z| z.powi(4));
    for len in [0, 1, 3, 4, 7, 64, 1501] {
        let (mut a, mut b) = (vec![0.5; len], vec![0.5; len]);
        add_waves(&mut a, x, &z, &z4);
        add_waves_plain(&mut b, x, &z, &z4);
        assert_eq!(a, b, "{len} lags");
        let mut worst = 0.0_f64;
        for (k, h) in a.iter().enumerate() {
            let direct: f64 = x.iter().zip(&z).map(|(x, z)| (x * z.powi(k as i32)).re).sum();
            worst = worst.max((h - 0.5 - direct).abs());
        }
        println!("{len} lags: within {worst:.1e} of the powers' sums");
        // Measured 2.4e-13 at 1 501 lags (the second wave has grown to 20 there: 1.2e-14 of it).
        assert!(worst < 2e-12, "{len} lags: {worst:e}");
    }
}

#[test]
fn the_trapezoid_sum_is_the_sum_of_its_terms() {
    let nodes: Vec<(f64, f64)> = (3..=1003).map(|m| (m as f64 * 5.0, 1.0 / (m as f64).sqrt())).collect();
    let total: f64 = nodes.iter().map(|n| n.1).sum();
    let mut worst = 0.0_f64;
    for t in [0.0, 4e-5, 1.3e-3, 0.06] {
        let direct: Complex64 =
            nodes.iter().map(|&(f, c)| Complex64::from_polar(c, 2.0 * std::f64::consts::PI * f * t)).sum();
        worst = worst.max((trapezoid_sum(&nodes, 5.0, t) - direct).norm() / total);
    }
    println!("within {worst:.1e} of Σ|c|");
    // Measured 9.6e-16 of Σ|c|.
    assert!(worst < 1e-14, "{worst:e}");
}

#[test]
fn the_sleeper_sums_are_each_frequencys_complex_product_in_order_to_the_bit() {
    let n = 37;
    for count in [1, 4, 6, 16] {
        let phases: Vec<(Vec<f64>, Vec<f64>)> = (0..count)
            .map(|b| {
                let p = |k: usize| Complex64::from_polar(1.0 + b as f64, 0.37 * (b * k) as f64 + 0.1 * b as f64);
                ((0..n).map(|k| p(k).re).collect(), (0..n).map(|k| p(k).im).collect())
            })
            .collect();
        let coefficients: Vec<(Complex64, Complex64)> = (0..count)
            .map(|b| (Complex64::new(0.3 * b as f64 - 1.0, 0.7), Complex64::new(-0.2, 1.1 / (1.0 + b as f64))))
            .collect();
        let (mut seat, mut ballast) = (vec![0.25; n], vec![-0.5; n]);
        add_sleeper_sums(&mut seat, &mut ballast, &phases, &coefficients);
        // The sums frequency by frequency, as complex products' real parts.
        let (mut s, mut g) = (vec![0.25; n], vec![-0.5; n]);
        for ((pr, pi), (r, q)) in phases.iter().zip(&coefficients) {
            for k in 0..n {
                let p = Complex64::new(pr[k], pi[k]);
                s[k] += (r * p).re;
                g[k] += (q * p).re;
            }
        }
        assert_eq!((seat, ballast), (s, g), "{count} frequencies");
    }
}

#[test]
fn the_quantities_together_are_each_alone_and_long_steps_cross_whole_bays() {
    let grid = FrequencyGrid { max_frequency_hz: 3000.0, frequency_step_hz: 5.0, rule: FrequencyRule::EdgeCorrected };
    let quantities = [ContactQuantity::Displacement, ContactQuantity::BendingMoment];
    for t in both_rails(0.25) {
        let xs = [0.25, 0.4, 0.7];
        let together = t.causal_contact_greens(&quantities, 20.0, 4e-5, 0.02, &grid, &xs).unwrap();
        for (q, g) in quantities.iter().zip(&together) {
            assert_eq!(g, &t.causal_contact_green(*q, 20.0, 4e-5, 0.02, &grid, &xs).unwrap(), "{q:?}");
        }
        // Steps of half a bay (lags on the sleepers themselves, from ξ = 0.25 on one) and of
        // 1.6 bays (whole bays without a lag): the waves' stretches against the carried state.
        for (speed, dt) in [(15.0, 0.02), (48.0, 0.02)] {
            for q in quantities {
                let kernel =
                    |route| t.contact_green_sums(&[q], speed, dt, 0.4, Some(0.1), &grid, &xs, route).unwrap().remove(0);
                let e = apart(&kernel(Route::Waves), &kernel(Route::Carried));
                println!("{:?}, {q:?}, {speed} m/s × {dt} s: within {e:.1e} of the peak", t.rail());
                // Measured 3.3e-14 at most.
                assert!(e < 5e-13, "{e:e}");
            }
        }
    }
}
