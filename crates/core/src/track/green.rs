//! The track's Green's functions in the time domain, by the inverse Fourier integral (eq. 19).

use super::Track;
use num_complex::Complex64;

/// One track's frequency-domain data on one frequency grid: the plan that every run on that track
/// reuses.
///
/// The receptance is a sum of two decaying waves, G(x, ω) = Σ Aₗ(ω)·exp(λₗ(ω)|x|). The inverse
/// transform by the trapezoidal rule on ω_m = 2π·m·df, m = 0..M, is then a sum of 2(M + 1) terms
/// Re[c·exp(λ|x| + iωt)], so the moving-contact Green's function at any speed needs no new
/// receptance evaluation: only the terms' exponentials at the new speed.
///
/// Invariant: the discrete transform is periodic in t with period 1/df, so it stands for g_w only
/// on 0 ≤ t < 1/df.
#[derive(Debug, Clone)]
pub struct TrackGreen {
    track: Track,
    max_frequency_hz: f64,
    frequency_step_hz: f64,
    /// Per term: the weighted amplitude c = 2·w_m·A/ (w_m the trapezoid weight in Hz), λ and ω.
    coef: Vec<Complex64>,
    lambda: Vec<Complex64>,
    omega: Vec<f64>,
}

/// The moving-contact Green's function h(s) = g_w(Vs, 0, s) (eq. 20), sampled at s = jΔt for
/// j = 0..=N with NΔt = T, the horizon (eq. 21); h is taken as zero beyond T.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingGreen {
    /// Δt (s).
    pub dt_s: f64,
    /// h(jΔt) (m/(N·s)), j = 0..=N.
    pub samples: Vec<f64>,
}

impl TrackGreen {
    /// Evaluates the receptance on the grid 0, df, …, up to f_max (Hz).
    pub fn new(track: &Track, max_frequency_hz: f64, frequency_step_hz: f64) -> TrackGreen {
        let m_max = (max_frequency_hz / frequency_step_hz + 1e-9).floor() as usize;
        let mut coef = Vec::with_capacity(2 * (m_max + 1));
        let mut lambda = Vec::with_capacity(2 * (m_max + 1));
        let mut omega = Vec::with_capacity(2 * (m_max + 1));
        for m in 0..=m_max {
            let w = if m == 0 || m == m_max { 0.5 } else { 1.0 } * frequency_step_hz;
            let om = 2.0 * std::f64::consts::PI * m as f64 * frequency_step_hz;
            for (a, l) in track.wave_terms(om) {
                // (1/2π)∫G e^{iωt} dω over ±ω = (1/π) Re ∫₀^∞ ... = 2 Re Σ w_m[Hz] G_m e^{iω_m t}.
                coef.push(2.0 * w * a);
                lambda.push(l);
                omega.push(om);
            }
        }
        TrackGreen { track: *track, max_frequency_hz, frequency_step_hz, coef, lambda, omega }
    }

    /// The track this plan is for.
    pub fn track(&self) -> &Track {
        &self.track
    }

    /// (f_max, df) of the grid (Hz).
    pub fn frequency_grid(&self) -> (f64, f64) {
        (self.max_frequency_hz, self.frequency_step_hz)
    }

    /// g_w(x, 0, t) (m/(N·s)): the rail displacement at distance `x_m` and time `t_s` after a unit
    /// impulse at the origin at t = 0. Fig. 3 is g_w(0, 0, t).
    pub fn green(&self, x_m: f64, t_s: f64) -> f64 {
        let x = x_m.abs();
        self.coef
            .iter()
            .zip(&self.lambda)
            .zip(&self.omega)
            .map(|((c, l), om)| (c * (l * x + Complex64::new(0.0, om * t_s)).exp()).re)
            .sum()
    }

    /// The moving-contact Green's function at `speed_m_s`, sampled every `dt_s` up to the horizon
    /// `horizon_s` (eq. 20-21).
    ///
    /// Each term is a geometric sequence in j, c·zʲ with z = exp((λV + iω)Δt), summed by repeated
    /// multiplication: 2(M+1)(N+1) complex products, in arrays the compiler vectorises.
    pub fn moving(&self, speed_m_s: f64, dt_s: f64, horizon_s: f64) -> MovingGreen {
        let n = (horizon_s / dt_s + 1e-9).round() as usize;
        let k = self.coef.len();
        let (mut cr, mut ci, mut zr, mut zi) = (vec![0.0; k], vec![0.0; k], vec![0.0; k], vec![0.0; k]);
        for i in 0..k {
            let z = ((self.lambda[i] * speed_m_s + Complex64::new(0.0, self.omega[i])) * dt_s).exp();
            (cr[i], ci[i], zr[i], zi[i]) = (self.coef[i].re, self.coef[i].im, z.re, z.im);
        }
        // Blocks of terms small enough to stay in the L1 cache while all lags are swept.
        let mut samples = vec![0.0; n + 1];
        for start in (0..k).step_by(BLOCK) {
            let end = (start + BLOCK).min(k);
            let (cr, ci, zr, zi) = (&mut cr[start..end], &mut ci[start..end], &zr[start..end], &zi[start..end]);
            for (j, sample) in samples.iter_mut().enumerate() {
                // Re-anchor every 256 steps to keep the rounding of the powers from accumulating.
                if j % 256 == 255 {
                    *sample += lane_sum(cr);
                    let s = (j + 1) as f64 * dt_s;
                    for (i, g) in (start..end).enumerate() {
                        let c = self.coef[g] * ((self.lambda[g] * speed_m_s + Complex64::new(0.0, self.omega[g])) * s).exp();
                        (cr[i], ci[i]) = (c.re, c.im);
                    }
                    continue;
                }
                *sample += sum_and_advance(cr, ci, zr, zi);
            }
        }
        MovingGreen { dt_s, samples }
    }
}

/// Lanes of the sums below: a fixed summation order (so results do not depend on the machine), wide
/// enough for the compiler to vectorise.
const LANES: usize = 8;

/// Terms per cache block in [`TrackGreen::moving`] (4 arrays of 256 f64: 8 KiB).
const BLOCK: usize = 256;

/// Σ x, in [`LANES`] interleaved partial sums.
fn lane_sum(x: &[f64]) -> f64 {
    let mut acc = [0.0; LANES];
    let chunks = x.chunks_exact(LANES);
    let tail: f64 = chunks.remainder().iter().sum();
    for c in chunks {
        for l in 0..LANES {
            acc[l] += c[l];
        }
    }
    acc.iter().sum::<f64>() + tail
}

/// Returns Σ Re c (as [`lane_sum`] adds them) and multiplies every c by its z.
///
/// On x86-64 with AVX2 the same code runs in 4-wide registers: the same IEEE operations in the same
/// order (no fused multiply-add), so the results are bit-identical with or without it.
fn sum_and_advance(cr: &mut [f64], ci: &mut [f64], zr: &[f64], zi: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { sum_and_advance_avx2(cr, ci, zr, zi) };
        }
    }
    sum_and_advance_plain(cr, ci, zr, zi)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sum_and_advance_avx2(cr: &mut [f64], ci: &mut [f64], zr: &[f64], zi: &[f64]) -> f64 {
    sum_and_advance_plain(cr, ci, zr, zi)
}

#[inline(always)]
fn sum_and_advance_plain(cr: &mut [f64], ci: &mut [f64], zr: &[f64], zi: &[f64]) -> f64 {
    let mut acc = [0.0; LANES];
    let n = cr.len() / LANES * LANES;
    let (cr, cr_tail) = cr.split_at_mut(n);
    let (ci, ci_tail) = ci.split_at_mut(n);
    // Fixed-length chunks: no bounds checks, so the lanes vectorise.
    let chunks = cr.chunks_exact_mut(LANES).zip(ci.chunks_exact_mut(LANES)).zip(zr.chunks_exact(LANES).zip(zi.chunks_exact(LANES)));
    for ((a, b), (x, y)) in chunks {
        for l in 0..LANES {
            let (p, q) = (a[l], b[l]);
            acc[l] += p;
            a[l] = p * x[l] - q * y[l];
            b[l] = p * y[l] + q * x[l];
        }
    }
    let mut tail = 0.0;
    for (i, (a, b)) in cr_tail.iter_mut().zip(ci_tail.iter_mut()).enumerate() {
        let (p, q) = (*a, *b);
        tail += p;
        *a = p * zr[n + i] - q * zi[n + i];
        *b = p * zi[n + i] + q * zr[n + i];
    }
    acc.iter().sum::<f64>() + tail
}

impl MovingGreen {
    /// The largest |h| (m/(N·s)).
    pub fn peak(&self) -> f64 {
        self.samples.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
    }

    /// How far the Green's function has decayed at the horizon: the largest |h| over the last tenth
    /// of the horizon (its envelope there, whatever the phase of its oscillation at T), relative to
    /// the peak.
    pub fn tail_ratio(&self) -> f64 {
        let n = self.samples.len();
        let tail = &self.samples[n - (n / 10).max(1)..];
        tail.iter().fold(0.0_f64, |m, x| m.max(x.abs())) / self.peak()
    }
}
