//! The moving-contact and sleeper-force kernels' tabulation: the inverse Fourier transform over
//! frequencies, load positions and lags.

use super::floquet::Bays;
use super::kernels::{add_sleeper_sums, add_waves};
use super::quadrature::{edge_integral, trapezoid_sum};
use super::rail::FreeRail;
use super::{
    check_grid, BayMovingGreen, ContactQuantity, DiscreteTrack, FrequencyGrid, FrequencyRule, SleeperForceGreen,
};
use crate::track::Quadrature;
use crate::Result;
use num_complex::Complex64;

impl DiscreteTrack {
    /// The moving-contact Green's functions h(s; ξ) = g(ξ + V·s, ξ, s) for each of
    /// `load_positions_m`, at `speed_m_s` (0 or above), sampled every `dt_s` up to `horizon_s`, by
    /// the inverse Fourier transform on 0, df, …, f_max (Hz) that `grid` states: the trapezoidal rule,
    /// as [`crate::track::TrackGreen`] does for the continuous track, g = 2·Re Σₘ wₘ·G(x, ξ, ωₘ)·e^(iωₘt),
    /// wₘ = df (df/2 at the ends), optionally with the pinned-pinned edges' correction
    /// ([`FrequencyRule::EdgeCorrected`]). Shorthand for [`DiscreteTrack::moving_contact_green`] of
    /// the displacement.
    ///
    /// Errors name the field: speed not finite or below 0; Δt, T, f_max or df not finite and above 0;
    /// Δt above T; df above f_max.
    pub fn moving_green(
        &self,
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        grid: &FrequencyGrid,
        load_positions_m: &[f64],
    ) -> Result<BayMovingGreen> {
        self.moving_contact_green(ContactQuantity::Displacement, speed_m_s, dt_s, horizon_s, grid, load_positions_m)
    }

    /// The moving-contact Green's functions of `quantity`: its value at the contact ξ + V·s, s after
    /// a unit impulse at ξ, for each of `load_positions_m`, as [`DiscreteTrack::moving_green`] does
    /// for the displacement (m/(N·s)); for the bending moment, (N·m)/(N·s).
    ///
    /// Errors as [`DiscreteTrack::moving_green`].
    pub fn moving_contact_green(
        &self,
        quantity: ContactQuantity,
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        grid: &FrequencyGrid,
        load_positions_m: &[f64],
    ) -> Result<BayMovingGreen> {
        let mut greens = self.contact_green_sums(
            &[quantity],
            speed_m_s,
            dt_s,
            horizon_s,
            None,
            grid,
            load_positions_m,
            Route::Waves,
        )?;
        Ok(greens.remove(0))
    }

    /// The causal form of [`DiscreteTrack::moving_contact_green`], for responses whose receptance
    /// falls slowly in frequency (the bending moment: as ω^(−1/2)), as
    /// [`crate::track::TrackGreen::moving_responses`] does on the continuous track: the true kernel is
    /// causal, so it is twice the even part of its spectrum's transform,
    /// h = (1/π)Re∫G(ξ + Vs, ξ, ω)(e^(iωs) + e^(−iωs))dω over 0 ≤ ω ≤ 2πf_max, whose truncation keeps
    /// the static value where the plain transform smears half of the sharp peak at lag 0 before it.
    /// The e^(−iωs) half is 0 for s > 0 but for the truncation's ringing, so it is summed over the
    /// first [`crate::track::green::CAUSAL_SPAN_S`] only. The edge correction applies to both halves (the
    /// mirror's missed part is the conjugate of the direct one's).
    ///
    /// Errors as [`DiscreteTrack::moving_green`].
    pub fn causal_contact_green(
        &self,
        quantity: ContactQuantity,
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        grid: &FrequencyGrid,
        load_positions_m: &[f64],
    ) -> Result<BayMovingGreen> {
        let mut greens = self.causal_contact_greens(&[quantity], speed_m_s, dt_s, horizon_s, grid, load_positions_m)?;
        Ok(greens.remove(0))
    }

    /// [`DiscreteTrack::causal_contact_green`] of each of `quantities`, in their order: the same
    /// values, with the work of each frequency and position done once for all of them (the Floquet
    /// and load solves, the free rail's waves and their amplitudes, the edges' corrections): for the
    /// displacement and the moment together, well under twice the time of one
    /// (`docs/performance-kernels.md`).
    ///
    /// Errors as [`DiscreteTrack::moving_green`].
    pub fn causal_contact_greens(
        &self,
        quantities: &[ContactQuantity],
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        grid: &FrequencyGrid,
        load_positions_m: &[f64],
    ) -> Result<Vec<BayMovingGreen>> {
        self.causal_contact_greens_at(quantities, speed_m_s, dt_s, horizon_s, grid, load_positions_m, 0.0)
    }

    /// [`DiscreteTrack::causal_contact_greens`] at a receiver `receiver_offset_m` ahead of the
    /// contact (behind it when below 0): each quantity at ξ + offset + V·s, s after a unit impulse
    /// at ξ, for each of `load_positions_m`. A bogie's cross kernels on sleepers: the other wheel's
    /// force seen at this wheel. At offset 0 the same bits as [`DiscreteTrack::causal_contact_greens`].
    ///
    /// Errors as [`DiscreteTrack::moving_green`].
    #[allow(clippy::too_many_arguments)]
    pub fn causal_contact_greens_at(
        &self,
        quantities: &[ContactQuantity],
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        grid: &FrequencyGrid,
        load_positions_m: &[f64],
        receiver_offset_m: f64,
    ) -> Result<Vec<BayMovingGreen>> {
        let span = crate::track::green::CAUSAL_SPAN_S.min(horizon_s).max(dt_s);
        self.contact_green_sums_at(
            quantities,
            speed_m_s,
            dt_s,
            horizon_s,
            Some(span),
            grid,
            load_positions_m,
            receiver_offset_m,
            Route::Waves,
        )
    }

    /// The transform of [`DiscreteTrack::moving_contact_green`] with the carrier e^(iωs) over the
    /// horizon, and with `mirror_span_s` that with e^(−iωs) over the span added (the causal form).
    ///
    /// Along each stretch of free rail between sleepers the field at the moving contact is the sum
    /// of the free rail's four waves ([`Waves`]), each a geometric sequence in the lag: so with the
    /// transform's e^(±iωs) folded into each wave's ratio, a lag costs four complex products per
    /// frequency and position ([`add_waves`]). Each stretch restarts from the exact states at its
    /// ends (the decaying and travelling waves from the state at its start, the growing ones from
    /// the state at its end), so no rounding is carried from bay to bay, nor grows with the
    /// evanescent waves. Where the waves are not well conditioned (near ω = 0, and near a
    /// Timoshenko rail's cut-off), the state is carried from lag to lag by the free rail's
    /// transfer matrix instead ([`PeriodicResponse::field_along`]).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn contact_green_sums(
        &self,
        quantities: &[ContactQuantity],
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        mirror_span_s: Option<f64>,
        grid: &FrequencyGrid,
        load_positions_m: &[f64],
        route: Route,
    ) -> Result<Vec<BayMovingGreen>> {
        self.contact_green_sums_at(
            quantities,
            speed_m_s,
            dt_s,
            horizon_s,
            mirror_span_s,
            grid,
            load_positions_m,
            0.0,
            route,
        )
    }

    /// [`DiscreteTrack::contact_green_sums`] at a receiver `receiver_offset_m` ahead of the contact
    /// (behind it when below 0): g(ξ + offset + V·s, ξ, s). At offset 0 the same bits.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn contact_green_sums_at(
        &self,
        quantities: &[ContactQuantity],
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        mirror_span_s: Option<f64>,
        grid: &FrequencyGrid,
        load_positions_m: &[f64],
        receiver_offset_m: f64,
        route: Route,
    ) -> Result<Vec<BayMovingGreen>> {
        check_grid(speed_m_s, dt_s, horizon_s, grid)?;
        self.check_spacing(grid.max_frequency_hz)?;
        if let Some(span) = mirror_span_s {
            check_grid(speed_m_s, dt_s, span, grid)?;
        }
        let (max_frequency_hz, frequency_step_hz) = (grid.max_frequency_hz, grid.frequency_step_hz);
        let lags = |span_s: f64| (span_s / dt_s + 1e-9).round() as usize;
        let count = lags(horizon_s) + 1;
        // The lags of the e^{−iωs} half (none without it).
        let mirror_count = mirror_span_s.map_or(0, |s| (lags(s) + 1).min(count));
        let m_max = (max_frequency_hz / frequency_step_hz + 1e-9).floor() as usize;
        let f_top = m_max as f64 * frequency_step_hz;
        let weight = |m: usize| if m == 0 || m == m_max { 0.5 } else { 1.0 } * frequency_step_hz;
        let two_pi = 2.0 * std::f64::consts::PI;
        let step_m = speed_m_s * dt_s;
        let delta = step_m / self.sleeper_spacing_m;
        // [quantity][position][lag].
        let mut samples = vec![vec![vec![0.0; count]; load_positions_m.len()]; quantities.len()];
        let mut field = Vec::with_capacity(count);
        let edges = match grid.rule {
            FrequencyRule::Trapezoid => Vec::new(),
            FrequencyRule::EdgeCorrected => {
                self.pinned_pinned_frequencies_hz(f_top).into_iter().filter(|&f| f > 0.0 && f < f_top).collect()
            }
        };
        for m in 0..=m_max {
            let f = m as f64 * frequency_step_hz;
            // A node on an edge (to rounding) is left out: the edge's correction stands for it.
            if edges.iter().any(|&e| (f - e).abs() <= 1e-9 * e) {
                continue;
            }
            let omega = two_pi * f;
            let bays = Bays::new(self, omega);
            let components: Vec<(usize, f64)> = quantities.iter().map(|&q| bays.component(q)).collect();
            let two_w = 2.0 * weight(m);
            let carriers = [(1.0, count), (-1.0, mirror_count)];
            let corrected = self.quadrature == Quadrature::Corrected;
            match bays.rail.waves().filter(|_| route == Route::Waves) {
                Some(waves) => {
                    // Each wave's ratio from lag to lag, e^{k_w·Δx/d ± iωΔt}, and its fourth power;
                    // for the corrected quadrature each wave's weight W(x) of its exponent and its
                    // lag 0's extra, L(x) − W(x) ([`wave_tap_weights`]).
                    type Ratio = (f64, usize, [Complex64; 4], [Complex64; 4], Option<[(Complex64, Complex64); 4]>);
                    let ratios: Vec<Ratio> = carriers
                        .iter()
                        .filter(|c| c.1 > 0)
                        .map(|&(sign, lags)| {
                            let e = |w: usize| waves.exponents[w] * delta + Complex64::new(0.0, sign * omega * dt_s);
                            (
                                sign,
                                lags,
                                std::array::from_fn(|w| e(w).exp()),
                                std::array::from_fn(|w| (e(w) * 4.0).exp()),
                                corrected.then(|| std::array::from_fn(|w| wave_tap_weights(e(w)))),
                            )
                        })
                        .collect();
                    for (p, &xi) in load_positions_m.iter().enumerate() {
                        let response = bays.load(xi);
                        response.wave_stretches_at(
                            &waves,
                            xi,
                            receiver_offset_m,
                            step_m,
                            count,
                            |range, amplitudes| {
                                for (rows, &(component, scale)) in samples.iter_mut().zip(&components) {
                                    let parts = waves.parts(component, scale, &amplitudes);
                                    for (sign, lags, z, z4, hats) in &ratios {
                                        let end = range.end.min(*lags);
                                        if range.start < end {
                                            let phase =
                                                Complex64::from_polar(two_w, sign * omega * dt_s * range.start as f64);
                                            let x = parts.map(|p| p * phase);
                                            let Some(hats) = hats else {
                                                add_waves(&mut rows[p][range.start..end], x, z, z4);
                                                continue;
                                            };
                                            let weighted = std::array::from_fn(|w| x[w] * hats[w].0);
                                            add_waves(&mut rows[p][range.start..end], weighted, z, z4);
                                            if range.start == 0 {
                                                // Lag 0's half hat.
                                                rows[p][0] += (0..4).map(|w| (x[w] * hats[w].1).re).sum::<f64>();
                                            }
                                        }
                                    }
                                }
                            },
                        );
                    }
                }
                None => {
                    // The carrier's weight only (the receiver's motion left out: these are the
                    // frequencies near 0 and a Timoshenko rail's cut-off, whose waves are slow).
                    let two_w = two_w * self.tap_weight(omega, dt_s);
                    for (p, &xi) in load_positions_m.iter().enumerate() {
                        let response = bays.load(xi);
                        for (rows, &quantity) in samples.iter_mut().zip(quantities) {
                            let row = &mut rows[p];
                            field.clear();
                            response.field_along(quantity, xi + receiver_offset_m, step_m, count, &mut field);
                            for (sign, lags) in carriers {
                                // e^{±iωΔt}, its powers restarted from the exact phase every 64 lags.
                                let step = Complex64::from_polar(1.0, sign * omega * dt_s);
                                let mut phase = Complex64::new(1.0, 0.0);
                                for (k, (h, g)) in row.iter_mut().zip(&field).take(lags).enumerate() {
                                    if k % 64 == 0 {
                                        phase = Complex64::from_polar(1.0, sign * omega * dt_s * k as f64);
                                    }
                                    *h += two_w * (g * phase).re;
                                    phase *= step;
                                }
                            }
                        }
                    }
                }
            }
        }
        for &edge in &edges {
            // Near the edge G ≈ A∓/sqrt|f − f_e| on either side. For each side, add
            // A·(∫ − Σ trapezoid) of |f − f_e|^(−1/2)·e^{2πift}: the part of the integral that the
            // trapezoidal rule misses, exactly. A comes from G at f_e ∓ ε and ∓ 4ε by Richardson's
            // rule (A = 2·s(ε) − s(4ε), s(ε) = sqrt(ε)·G(f_e ∓ ε), which cancels the sqrt(ε) term).
            // The e^{−iωs} half's missed part is the conjugate.
            let epsilon = 1e-7 * edge;
            for side in [-1.0, 1.0] {
                // The trapezoidal rule's nodes on this side and their weights wₘ/sqrt|fₘ − f_e|.
                let nodes: Vec<(f64, f64)> = (0..=m_max)
                    .map(|m| (m as f64 * frequency_step_hz, weight(m)))
                    .filter(|&(f, _)| (f - edge) * side > 1e-9 * edge)
                    .map(|(f, w)| (f, w / (f - edge).abs().sqrt()))
                    .collect();
                let missed: Vec<Complex64> = (0..count)
                    .map(|k| {
                        let t = k as f64 * dt_s;
                        edge_integral(edge, f_top, side, t) - trapezoid_sum(&nodes, frequency_step_hz, t)
                    })
                    .collect();
                for (scale, offset) in [(2.0, epsilon), (-1.0, 4.0 * epsilon)] {
                    let omega = two_pi * (edge + side * offset);
                    let bays = Bays::new(self, omega);
                    let waves = bays.rail.waves().filter(|_| route == Route::Waves);
                    let ratios: [Complex64; 4] = match &waves {
                        Some(w) => std::array::from_fn(|i| (w.exponents[i] * delta).exp()),
                        None => [Complex64::new(0.0, 0.0); 4],
                    };
                    // The corrected quadrature's weight at the edge (it varies slowly across it).
                    let c = 2.0 * scale * offset.sqrt() * self.tap_weight(two_pi * edge, dt_s);
                    for (p, &xi) in load_positions_m.iter().enumerate() {
                        let response = bays.load(xi);
                        for (rows, &quantity) in samples.iter_mut().zip(quantities) {
                            let row = &mut rows[p];
                            field.clear();
                            match &waves {
                                Some(w) => {
                                    let (component, scale) = bays.component(quantity);
                                    response.wave_stretches_at(
                                        w,
                                        xi,
                                        receiver_offset_m,
                                        step_m,
                                        count,
                                        |range, amplitudes| {
                                            let mut x = w.parts(component, scale, &amplitudes);
                                            for _ in range {
                                                field.push(x[0] + x[1] + x[2] + x[3]);
                                                for (x, z) in x.iter_mut().zip(&ratios) {
                                                    *x *= z;
                                                }
                                            }
                                        },
                                    )
                                }
                                None => {
                                    response.field_along(quantity, xi + receiver_offset_m, step_m, count, &mut field)
                                }
                            }
                            for (k, (h, g)) in row.iter_mut().zip(&field).enumerate() {
                                *h += c * (missed[k] * g).re;
                                if k < mirror_count {
                                    *h += c * (missed[k].conj() * g).re;
                                }
                            }
                        }
                    }
                }
            }
        }
        Ok(samples
            .into_iter()
            .map(|samples| BayMovingGreen { speed_m_s, dt_s, load_positions_m: load_positions_m.to_vec(), samples })
            .collect())
    }
}

/// How [`DiscreteTrack::contact_green_sums`] finds the field along the lags.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Route {
    /// The free rail's waves where they are well conditioned, the transfer matrix elsewhere.
    Waves,
    /// The transfer matrix, lag by lag, everywhere (the tests' reference).
    #[cfg_attr(not(test), allow(dead_code))]
    Carried,
}

impl DiscreteTrack {
    /// The sleepers' force Green's functions: the rail-seat (pad) and ballast forces of each of
    /// `sleepers`, numbered from the sleeper behind the load (0, and 1 the one ahead of it), s after
    /// a unit impulse at each of `load_positions_m`, sampled every `dt_s` up to `horizon_s`, by the
    /// trapezoidal inverse Fourier transform on `grid` (N/(N·s)). They do not depend on the speed: a
    /// force the wheel applied at ξ acts on fixed sleepers. The sleepers are nodes of the
    /// pinned-pinned modes, so their forces have no edge singularity, and both of `grid`'s rules are
    /// the trapezoidal one here.
    ///
    /// Errors as [`DiscreteTrack::moving_green`] (for Δt, T, f_max and df).
    pub fn sleeper_force_green(
        &self,
        dt_s: f64,
        horizon_s: f64,
        grid: &FrequencyGrid,
        load_positions_m: &[f64],
        sleepers: &[i64],
    ) -> Result<SleeperForceGreen> {
        self.sleeper_force_green_signed(dt_s, horizon_s, grid, load_positions_m, sleepers, 1.0)
    }

    /// The causal form of [`DiscreteTrack::sleeper_force_green`], as
    /// [`DiscreteTrack::causal_contact_green`]: the rail-seat force has the pad damper's iω·cr·d, so
    /// its spectrum falls slowly and the plain transform smears half of its sharp start before lag
    /// 0; twice the even part keeps it. The e^(−iωs) half is summed over the first
    /// [`crate::track::green::CAUSAL_SPAN_S`].
    ///
    /// Errors as [`DiscreteTrack::sleeper_force_green`].
    pub fn causal_sleeper_force_green(
        &self,
        dt_s: f64,
        horizon_s: f64,
        grid: &FrequencyGrid,
        load_positions_m: &[f64],
        sleepers: &[i64],
    ) -> Result<SleeperForceGreen> {
        let mut direct = self.sleeper_force_green_signed(dt_s, horizon_s, grid, load_positions_m, sleepers, 1.0)?;
        let span = crate::track::green::CAUSAL_SPAN_S.min(horizon_s).max(dt_s);
        let mirror = self.sleeper_force_green_signed(dt_s, span, grid, load_positions_m, sleepers, -1.0)?;
        for (all, m) in [(&mut direct.rail_seat, &mirror.rail_seat), (&mut direct.ballast, &mirror.ballast)] {
            for (rows, mrows) in all.iter_mut().zip(m) {
                for (row, mrow) in rows.iter_mut().zip(mrows) {
                    for (h, x) in row.iter_mut().zip(mrow) {
                        *h += x;
                    }
                }
            }
        }
        Ok(direct)
    }

    /// [`DiscreteTrack::sleeper_force_green`] with the carrier e^(sign·iωs).
    pub(super) fn sleeper_force_green_signed(
        &self,
        dt_s: f64,
        horizon_s: f64,
        grid: &FrequencyGrid,
        load_positions_m: &[f64],
        sleepers: &[i64],
        sign: f64,
    ) -> Result<SleeperForceGreen> {
        check_grid(0.0, dt_s, horizon_s, grid)?;
        self.check_spacing(grid.max_frequency_hz)?;
        let n = (horizon_s / dt_s + 1e-9).round() as usize;
        let df = grid.frequency_step_hz;
        let m_max = (grid.max_frequency_hz / df + 1e-9).floor() as usize;
        let rows = || vec![vec![vec![0.0; n + 1]; sleepers.len()]; load_positions_m.len()];
        let (mut rail_seat, mut ballast) = (rows(), rows());
        // The frequencies in blocks: for each block, 2·w·e^{iωs} at every lag (its real and
        // imaginary parts apart, so that the sums run over plain slices, in SIMD lanes) and every
        // sleeper's forces; then each sleeper's rows take the block's frequencies in order while
        // they stay in the L1 cache (the same sums in the same order as frequency by frequency).
        const BLOCK: usize = 16;
        let mut phases = vec![(vec![0.0; n + 1], vec![0.0; n + 1]); BLOCK.min(m_max + 1)];
        let forces = vec![vec![(Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0)); sleepers.len()]; BLOCK];
        let mut forces = vec![forces.clone(); load_positions_m.len()];
        for first in (0..=m_max).step_by(BLOCK) {
            let block = first..=(first + BLOCK - 1).min(m_max);
            for (b, m) in block.clone().enumerate() {
                let omega = 2.0 * std::f64::consts::PI * m as f64 * df;
                // The corrected quadrature's weight: exact for these fixed receivers.
                let weight = if m == 0 || m == m_max { 0.5 } else { 1.0 } * df * self.tap_weight(omega, dt_s);
                // Restarted from the exact phase every 64 lags.
                let step = Complex64::from_polar(1.0, sign * omega * dt_s);
                let mut phase = Complex64::new(0.0, 0.0);
                let (phase_re, phase_im) = &mut phases[b];
                for (k, (re, im)) in phase_re.iter_mut().zip(phase_im.iter_mut()).enumerate() {
                    phase = if k % 64 == 0 {
                        Complex64::from_polar(2.0 * weight, sign * omega * dt_s * k as f64)
                    } else {
                        phase * step
                    };
                    (*re, *im) = (phase.re, phase.im);
                }
                let bays = Bays::new(self, omega);
                for (f, &xi) in forces.iter_mut().zip(load_positions_m) {
                    let response = bays.load(xi);
                    for (f, &j) in f[b].iter_mut().zip(sleepers) {
                        *f = response.sleeper_forces(response.load_sleeper + j);
                    }
                }
            }
            let count = block.clone().count();
            for (i, f) in forces.iter().enumerate() {
                for s in 0..sleepers.len() {
                    let coefficients: Vec<(Complex64, Complex64)> = f[..count].iter().map(|f| f[s]).collect();
                    add_sleeper_sums(&mut rail_seat[i][s], &mut ballast[i][s], &phases[..count], &coefficients);
                }
            }
        }
        Ok(SleeperForceGreen {
            dt_s,
            load_positions_m: load_positions_m.to_vec(),
            sleepers: sleepers.to_vec(),
            rail_seat,
            ballast,
        })
    }
}

/// The corrected quadrature's weights of a wave e^{x·k} along the lags k (x = k_w·VΔt/d ± iωΔt,
/// its ratio's exponent): (W(x), L(x) − W(x)). Samples c·W·e^{xk} have the product rule
/// Δt(K_{k−1} + 4K_k + K_{k+1})/6 = the exact tap Δt·c·e^{xk}·2(cosh x − 1)/x² at every lag k ≥ 1
/// inside the wave's stretch, W = 2(cosh x − 1)/x²·3/(2 + cosh x); at lag 0, K_0 = c·L with
/// L = 3(eˣ − 1 − x)/x² − W·eˣ/2 makes Δt(2K_0 + K_1)/6 the half hat's exact tap
/// Δt·c·(eˣ − 1 − x)/x². For x = iθ, W is [`super::hat_weight`]. Near x = 0 (|x| < 10⁻²) by their
/// series, W = 1 − x²/12 + x⁴/360 and (eˣ − 1 − x)/x² = 1/2 + x/6 + x²/24 + x³/120 + x⁴/720
/// (truncated below 10⁻¹³); L − W is O(x³).
fn wave_tap_weights(x: Complex64) -> (Complex64, Complex64) {
    let one = Complex64::new(1.0, 0.0);
    let (w, half) = if x.norm() < 1e-2 {
        let x2 = x * x;
        (one - x2 / 12.0 + x2 * x2 / 360.0, one * 0.5 + x / 6.0 + x2 / 24.0 + x2 * x / 120.0 + x2 * x2 / 720.0)
    } else {
        let (c, e) = (x.cosh(), x.exp());
        let x2 = x * x;
        (2.0 * (c - one) / x2 * 3.0 / (c + 2.0), (e - one - x) / x2)
    };
    let lag0 = 3.0 * half - w * x.exp() * 0.5;
    (w, lag0 - w)
}
