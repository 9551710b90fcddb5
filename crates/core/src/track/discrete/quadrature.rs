//! The quadrature of the inverse Fourier transform near the pinned-pinned edges: the trapezoidal
//! rule's sum of an edge's nodes, and the exact integral of |f − f_e|^(−1/2)·e^{2πift} (Fresnel).

use num_complex::Complex64;

/// Σ c·e^{2πift} over the trapezoidal rule's `nodes` (f, c), consecutive on the grid of step
/// `step_hz`: in four chains of nodes (i ≡ 0, 1, 2, 3 mod 4, lane by lane), each carried by
/// e^{2πi·4df·t}, restarted from the exact phase every 64 nodes.
pub(super) fn trapezoid_sum(nodes: &[(f64, f64)], step_hz: f64, t_s: f64) -> Complex64 {
    const RESTART: usize = 64;
    let two_pi = 2.0 * std::f64::consts::PI;
    let step = Complex64::from_polar(1.0, two_pi * step_hz * t_s);
    let step4 = Complex64::from_polar(1.0, 4.0 * two_pi * step_hz * t_s);
    let (mut sum_re, mut sum_im) = ([0.0; 4], [0.0; 4]);
    for block in nodes.chunks(RESTART) {
        let mut phase = Complex64::from_polar(1.0, two_pi * block[0].0 * t_s);
        let (mut re, mut im) = ([0.0; 4], [0.0; 4]);
        for l in 0..4 {
            (re[l], im[l]) = (phase.re, phase.im);
            phase *= step;
        }
        let mut quads = block.chunks_exact(4);
        for quad in &mut quads {
            for l in 0..4 {
                sum_re[l] += quad[l].1 * re[l];
                sum_im[l] += quad[l].1 * im[l];
            }
            let (a, b) = (re, im);
            re = std::array::from_fn(|l| a[l] * step4.re - b[l] * step4.im);
            im = std::array::from_fn(|l| a[l] * step4.im + b[l] * step4.re);
        }
        for (l, &(_, c)) in quads.remainder().iter().enumerate() {
            sum_re[l] += c * re[l];
            sum_im[l] += c * im[l];
        }
    }
    Complex64::new((sum_re[0] + sum_re[1]) + (sum_re[2] + sum_re[3]), (sum_im[0] + sum_im[1]) + (sum_im[2] + sum_im[3]))
}

/// ∫ |f − e|^(−1/2)·e^{2πift} df over [0, e] (`side` −1) or [e, f_top] (`side` +1), exactly: with
/// u² = |f − e| it is 2·e^{2πiet}·E(±2πt, U), E(a, U) = ∫₀^U e^{iau²} du, U² the side's length.
pub(super) fn edge_integral(edge_hz: f64, top_hz: f64, side: f64, t_s: f64) -> Complex64 {
    let length = if side < 0.0 { edge_hz } else { top_hz - edge_hz };
    let e = fresnel(2.0 * std::f64::consts::PI * t_s, length.sqrt());
    let e = if side < 0.0 { e.conj() } else { e };
    2.0 * Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * edge_hz * t_s) * e
}

/// E(a, U) = ∫₀^U e^{iau²} du, a ≥ 0: by composite Gauss-Legendre (8 points, a panel per radian of
/// the phase) while aU² ≤ 40, otherwise as sqrt(π/4a)·e^{iπ/4} less the tail
/// ∫_U^∞ = (i·e^{iz}/(2aU))·Σₙ (2n−1)!!/(2iz)ⁿ, z = aU², summed while its terms fall below 10⁻¹⁷.
pub(super) fn fresnel(a: f64, u_max: f64) -> Complex64 {
    let z = a * u_max * u_max;
    if z <= 40.0 {
        let panels = (z.ceil() as usize).max(1);
        let h = u_max / panels as f64;
        let mut sum = Complex64::new(0.0, 0.0);
        for p in 0..panels {
            let mid = (p as f64 + 0.5) * h;
            for (x, w) in GAUSS_8 {
                for u in [mid - 0.5 * h * x, mid + 0.5 * h * x] {
                    sum += Complex64::from_polar(0.5 * h * w, a * u * u);
                }
            }
        }
        return sum;
    }
    let whole = Complex64::from_polar((std::f64::consts::PI / (4.0 * a)).sqrt(), std::f64::consts::FRAC_PI_4);
    let ratio = 1.0 / (Complex64::i() * 2.0 * z);
    let (mut term, mut series) = (Complex64::new(1.0, 0.0), Complex64::new(1.0, 0.0));
    for n in 1..200 {
        let next = term * ratio * (2 * n - 1) as f64;
        if next.norm() >= term.norm() || next.norm() < 1e-17 {
            break;
        }
        term = next;
        series += term;
    }
    let tail = Complex64::i() * Complex64::from_polar(1.0, z) / (2.0 * a * u_max) * series;
    whole - tail
}

/// The 8-point Gauss-Legendre rule on [−1, 1]: the positive nodes and their weights.
pub(super) const GAUSS_8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
];
