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
/// Every other linear response of the track at the load point (the bending moment, the sleeper's
/// displacement, the pad and ballast forces: [`Response`]) has the same terms with another
/// amplitude, c·T(ω, λ), T its transfer function from the rail displacement's wave: so each has its
/// own moving-contact Green's function by the same sums.
///
/// Invariant: the discrete transform is periodic in t with period 1/df, so it stands for g_w only
/// on 0 ≤ t < 1/df.
#[derive(Debug, Clone)]
pub struct TrackGreen {
    track: Track,
    max_frequency_hz: f64,
    frequency_step_hz: f64,
    /// Per response ([`Response::index`]) and term: the weighted amplitude c = 2·w_m·A·T (w_m the
    /// trapezoid weight in Hz, T the response's transfer function); λ and ω per term.
    coef: [Vec<Complex64>; Response::ALL.len()],
    lambda: Vec<Complex64>,
    omega: Vec<f64>,
}

/// A linear response of the continuous track at the load point x = 0 (at x = Vt for the moving
/// contact), per unit force. Downward and compression positive, SI units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Response {
    /// w, the rail's displacement (m per N): G = Σ Aₗ e^(λₗ|x|).
    RailDisplacement,
    /// M, the rail's bending moment, sagging positive (N·m per N): −EI ∂²w/∂x² = −EI Σ Aₗ λₗ² e^(λₗ|x|)
    /// for the Euler rail, −EI ∂θ/∂x for the Timoshenko rail ([`Track::moment_terms`]).
    RailBendingMoment,
    /// z_s, the sleeper layer's displacement (m per N): G·pad/(pad + below).
    SleeperDisplacement,
    /// kr(w − z_s) + cr(ẇ − ż_s), the pad force per metre of rail (N/m per N): G·k_f(ω), k_f the
    /// foundation's dynamic stiffness ([`Track::foundation_stiffness`]).
    PadForce,
    /// kb·z_s + cb·ż_s, the ballast force per metre of rail (N/m per N): (kb + iω·cb)·z_s.
    BallastForce,
}

impl Response {
    /// Every response, in the order of [`Response::index`].
    pub const ALL: [Response; 5] = [
        Response::RailDisplacement,
        Response::RailBendingMoment,
        Response::SleeperDisplacement,
        Response::PadForce,
        Response::BallastForce,
    ];

    /// The position in [`Response::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// This response's amplitude for the rail displacement's wave term A·e^(λ|x|) at x = 0, given
    /// the bending moment's amplitude of the same wave ([`Track::moment_terms`]: −EI A λ² for the
    /// Euler rail, −EI ∂θ/∂x for the Timoshenko rail).
    fn amplitude(self, track: &Track, omega: f64, a: Complex64, moment: Complex64) -> Complex64 {
        match self {
            Response::RailDisplacement => a,
            Response::RailBendingMoment => moment,
            Response::SleeperDisplacement => a * track.sleeper_transfer(omega),
            Response::PadForce => a * track.foundation_stiffness(omega),
            Response::BallastForce => a * (track.ballast_stiffness(omega) * track.sleeper_transfer(omega)),
        }
    }
}

/// The moving-contact Green's function h(s) = g_w(Vs, 0, s) (eq. 20), sampled at s = jΔt for
/// j = 0..=N with NΔt = T, the horizon (eq. 21); h is taken as zero beyond T. With
/// [`Quadrature::Corrected`] it carries its convolution weights (taps) too.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingGreen {
    /// Δt (s).
    pub dt_s: f64,
    /// h(jΔt) (m/(N·s)), j = 0..=N. Empty for a kernel made for its taps only (the track loads'
    /// kernels by [`Quadrature::Corrected`]: nothing reads their samples).
    pub samples: Vec<f64>,
    /// The convolution weights a_0..=a_{N+1} (m/N per unit of h's unit·s) of the force's nodes,
    /// y_n = Σ a_j P_{n−j}, when computed exactly from the wave terms ([`Quadrature::Corrected`]);
    /// `None`: the product rule of the samples (the paper's, [`Quadrature::Product`]).
    pub taps: Option<Vec<f64>>,
}

/// How the convolutions of eq. 22-23 are discretised in time (the `time_quadrature` parameter).
/// The force is known at the nodes and taken linear between them either way.
///
/// - `Product` (the paper's eq. 23, the engine before 0.4.0): the kernel too is taken linear
///   between its samples, a_j = Δt(h_{j−1} + 4h_j + h_{j+1})/6. The track's kernels are sharp at
///   lag 0 (the rail's displacement rises as √s, the loads' kernels are sharper), and this is the
///   largest error in Δt: +0.5% on the peak force at 40 m/s and Δt = 40 µs.
/// - `Corrected` (the default), two parts:
///   - exact taps: each wave term Re(c·e^(xs/Δt)), x = (λV + iω)Δt, integrated exactly against the
///     nodes' hat functions: a_j = Δt·Re(c·zʲ·2(cosh x − 1)/x²) for j ≥ 1 and
///     a_0 = Δt·Re(c·(eˣ − 1 − x)/x²), z = eˣ, summed over the terms by the same recurrence as
///     the samples ([`TrackGreen::moving_with`]); at the horizon, as for the product rule, h falls
///     linearly from h(T) to 0 over one step. The convolution of a piecewise-linear force is then
///     exact (up to the frequency cut and the horizon);
///   - the linear interpolation of the force corrected: its mean error in a step, Δt²·P''/12,
///     makes every displacement and load off by (Δt²/12) times its own second derivative, which
///     the solver subtracts (at the contact from each side's last values, for the loads after the
///     loop from their central second differences).
///
///   On discrete sleepers the kernels over a bay keep the product rule (they are tabulated by
///   FFT, not from wave terms); the correction of the force's interpolation applies there too.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Quadrature {
    /// Exact taps and the corrected interpolation of the force (the default).
    Corrected,
    /// The paper's product rule of the sampled kernel (the engine before 0.4.0).
    Product,
}

crate::choice::choice_names! { Quadrature {
    Corrected => "corrected",
    Product => "product",
} }

/// 2(cosh x − 1)/x² = (sinh(x/2)/(x/2))²: ∫ hat(u)·e^(xu) du over −1 ≤ u ≤ 1.
fn hat_interior(x: Complex64) -> Complex64 {
    if x.norm() < 1e-4 {
        1.0 + x * x / 12.0
    } else {
        let s = (0.5 * x).sinh() / (0.5 * x);
        s * s
    }
}

/// (eˣ − 1 − x)/x²: ∫₀¹ (1 − u)·e^(xu) du, the first node's half hat (its series Σ xᵏ/(k + 2)!
/// near 0, where the difference cancels).
fn hat_first(x: Complex64) -> Complex64 {
    if x.norm() < 0.5 {
        let (mut term, mut sum) = (Complex64::new(0.5, 0.0), Complex64::new(0.0, 0.0));
        for k in 0..16 {
            sum += term;
            term = term * x / (k as f64 + 3.0);
        }
        sum
    } else {
        (x.exp() - 1.0 - x) / (x * x)
    }
}

/// (∫₀¹ e^(yt) dt, ∫₀¹ t·e^(yt) dt) = ((e^y − 1)/y, (e^y·(y − 1) + 1)/y²), by their series
/// Σ yᵏ/(k + 1)! and Σ yᵏ/(k!·(k + 2)) near 0, where the differences cancel.
fn ramp_integrals(y: Complex64) -> (Complex64, Complex64) {
    if y.norm() < 0.5 {
        let (mut power, mut e0, mut e1) =
            (Complex64::new(1.0, 0.0), Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0));
        for k in 0..18 {
            // power = yᵏ/k!
            e0 += power / (k as f64 + 1.0);
            e1 += power / (k as f64 + 2.0);
            power = power * y / (k as f64 + 1.0);
        }
        (e0, e1)
    } else {
        let e = y.exp();
        ((e - 1.0) / y, (e * (y - 1.0) + 1.0) / (y * y))
    }
}

/// ∫ hat(v)·e^(xv) dv over [p, q] ∩ [−1, 1], hat(v) = 1 − |v| (0 when the range is empty): in
/// closed form on each side of the hat's centre, where hat(v) = 1 ± v is linear. On [p, q] of
/// length L, v = p + L·t: L·e^(xp)·((1 ± p)·E₀(xL) ± L·E₁(xL)) ([`ramp_integrals`]). The whole
/// hat is [`hat_interior`], its half from 0 [`hat_first`].
fn hat_span(x: Complex64, p: f64, q: f64) -> Complex64 {
    let piece = |p: f64, q: f64| {
        let l = q - p;
        if l <= 0.0 {
            return Complex64::new(0.0, 0.0);
        }
        // hat(v) = 1 + slope·v on the piece.
        let slope = if q <= 0.0 { 1.0 } else { -1.0 };
        let (e0, e1) = ramp_integrals(x * l);
        l * (x * p).exp() * ((1.0 + slope * p) * e0 + slope * l * e1)
    };
    let (p, q) = (p.max(-1.0), q.min(1.0));
    if p < 0.0 && q > 0.0 {
        piece(p, 0.0) + piece(0.0, q)
    } else {
        piece(p, q)
    }
}

/// One set of terms of a kernel in [`TrackGreen::exact_taps`]: amplitudes (per term, the first
/// `coef.len()` of `steps`), covering the lags `first..=first + n`, the term's value at lag
/// `first + k` being Re(c·zᵏ).
struct Part<'a> {
    coef: &'a [Complex64],
    steps: &'a Steps,
    first: usize,
    n: usize,
}

impl TrackGreen {
    /// Evaluates the receptance on the grid 0, df, …, up to f_max (Hz).
    pub fn new(track: &Track, max_frequency_hz: f64, frequency_step_hz: f64) -> TrackGreen {
        let m_max = (max_frequency_hz / frequency_step_hz + 1e-9).floor() as usize;
        let mut coef: [Vec<Complex64>; Response::ALL.len()] =
            std::array::from_fn(|_| Vec::with_capacity(2 * (m_max + 1)));
        let mut lambda = Vec::with_capacity(2 * (m_max + 1));
        let mut omega = Vec::with_capacity(2 * (m_max + 1));
        for m in 0..=m_max {
            let w = if m == 0 || m == m_max { 0.5 } else { 1.0 } * frequency_step_hz;
            let om = 2.0 * std::f64::consts::PI * m as f64 * frequency_step_hz;
            for ((a, l), moment) in track.wave_terms(om).into_iter().zip(track.moment_terms(om)) {
                // (1/2π)∫G e^{iωt} dω over ±ω = (1/π) Re ∫₀^∞ ... = 2 Re Σ w_m[Hz] G_m e^{iω_m t}.
                let f = m as f64 * frequency_step_hz;
                let edge = (1.0 - LOAD_TAPER) * max_frequency_hz;
                let taper = if f <= edge {
                    1.0
                } else {
                    0.5 * (1.0 + (std::f64::consts::PI * (f - edge) / (max_frequency_hz - edge)).cos())
                };
                for (r, c) in Response::ALL.iter().zip(coef.iter_mut()) {
                    let t = if *r == Response::RailDisplacement { 1.0 } else { taper };
                    c.push(2.0 * w * r.amplitude(track, om, a, moment) * t);
                }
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
        self.response_green(Response::RailDisplacement, x_m, t_s)
    }

    /// As [`TrackGreen::green`], for any response (per unit impulse): at distance `x_m` too, since
    /// the foundation's transfer does not depend on x and λ²e^(λ|x|) is ∂²/∂x² of e^(λ|x|) (whose
    /// second derivative is continuous at x = 0).
    pub fn response_green(&self, response: Response, x_m: f64, t_s: f64) -> f64 {
        let x = x_m.abs();
        self.coef[response.index()]
            .iter()
            .zip(&self.lambda)
            .zip(&self.omega)
            .map(|((c, l), om)| (c * (l * x + Complex64::new(0.0, om * t_s)).exp()).re)
            .sum()
    }

    /// The moving-contact Green's function at `speed_m_s`, sampled every `dt_s` up to the horizon
    /// `horizon_s` (eq. 20-21).
    ///
    /// Each term is x_j = Re(c·zʲ), z = exp((λV + iω)Δt): a real sequence with the second-order
    /// recurrence x_{j+1} = 2Re(z)·x_j − |z|²·x_{j−1}, two products per term and sample (a complex
    /// product would take four). Its rounding error after j steps is about ε·j·min(j, 1/sin(arg z))
    /// of the term, largest for the ω = 0 terms at low speed (arg z ≈ 2·10⁻⁵ at 1 m/s), so every
    /// [`ANCHOR`] samples each term restarts from c·zʲ, carried by products with z^ANCHOR (about 2ε
    /// more per restart: 6 restarts at the default horizon). The terms are swept in cache blocks,
    /// [`PASS`] or [`WIDE_PASS`] samples per pass, so that each term's state is loaded and stored
    /// once per pass, not once per sample.
    pub fn moving(&self, speed_m_s: f64, dt_s: f64, horizon_s: f64) -> MovingGreen {
        let n = lags(dt_s, horizon_s);
        let steps = self.steps(speed_m_s, dt_s, 1.0, self.omega.len(), n >= ANCHOR);
        self.sums(Kernel::detect(), &self.coef[Response::RailDisplacement.index()], &steps, n, dt_s)
    }

    /// As [`TrackGreen::moving`] with the taps of `quadrature`: for [`Quadrature::Product`] exactly
    /// [`TrackGreen::moving`]; for [`Quadrature::Corrected`] the same samples and the exact taps,
    /// the frequency cut extrapolated over the first [`EXTRAPOLATED_LAGS`] lags.
    pub fn moving_with(&self, quadrature: Quadrature, speed_m_s: f64, dt_s: f64, horizon_s: f64) -> MovingGreen {
        if quadrature == Quadrature::Product {
            return self.moving(speed_m_s, dt_s, horizon_s);
        }
        let n = lags(dt_s, horizon_s);
        let steps = self.steps(speed_m_s, dt_s, 1.0, self.omega.len(), n >= ANCHOR);
        let coef = &self.coef[Response::RailDisplacement.index()];
        let mut moving = self.sums(Kernel::detect(), coef, &steps, n, dt_s);
        moving.taps = Some(self.corrected_taps(&steps, n, dt_s));
        moving
    }

    /// [`TrackGreen::moving_for_run_on`] on its own steps.
    #[cfg(test)]
    pub(crate) fn moving_for_run(&self, speed_m_s: f64, dt_s: f64, horizon_s: f64, limit: f64) -> (MovingGreen, f64) {
        self.moving_for_run_on(&self.speed_steps(speed_m_s, dt_s, horizon_s), dt_s, horizon_s, limit)
    }

    /// The terms' step factors at `speed_m_s`, Δt and the horizon (every frequency, e^(iωs)): what
    /// [`TrackGreen::moving_for_run_on`] and [`TrackGreen::moving_responses_banded_on`] share in
    /// one plan, so that the contact's kernel and the loads' heads make the terms' exponentials
    /// and their hat integrals once, not each its own (the same values: the same operations on
    /// the same exponents).
    pub(crate) fn speed_steps(&self, speed_m_s: f64, dt_s: f64, horizon_s: f64) -> SpeedSteps {
        let n = lags(dt_s, horizon_s);
        SpeedSteps { steps: self.steps(speed_m_s, dt_s, 1.0, self.omega.len(), n >= ANCHOR), speed_m_s, dt_s }
    }

    /// As [`TrackGreen::moving_with`] for [`Quadrature::Corrected`], for a run: the same taps,
    /// and of the samples (which a run by those taps reads only for the horizon's check,
    /// [`MovingGreen::tail_ratio`]) only what that check needs when it passes. Returns the kernel
    /// and the ratio to check against `limit`:
    ///
    /// - the samples of the first [`ANCHOR`] lags and of the segments holding the last tenth are
    ///   summed (the same bits as the whole sums': the other segments' recurrences are only
    ///   moved on to the next one's anchor), the others left out. The tail's largest |h| is then exact
    ///   and the peak at most the true one, so their ratio is at least the true ratio: when it is
    ///   within `limit` the check passes as it would on every sample, the kernel keeps no samples
    ///   and that ratio is returned;
    /// - otherwise every sample is summed, the kernel keeps them and the true ratio is returned (so
    ///   a refusal names the same value).
    ///
    /// On the terms' steps made by [`TrackGreen::speed_steps`] for the same speed and Δt.
    pub(crate) fn moving_for_run_on(
        &self,
        shared: &SpeedSteps,
        dt_s: f64,
        horizon_s: f64,
        limit: f64,
    ) -> (MovingGreen, f64) {
        let n = lags(dt_s, horizon_s);
        assert!(
            shared.dt_s.to_bits() == dt_s.to_bits() && shared.steps.z.len() == self.omega.len(),
            "steps for this Δt"
        );
        assert!(n < ANCHOR || !shared.steps.anchor.is_empty(), "steps anchored for this horizon");
        let steps = &shared.steps;
        let coef = &self.coef[Response::RailDisplacement.index()];
        let len = n + 1;
        let tail_from = len - (len / 10).max(1);
        let mut moving = self.sums_segments(Kernel::detect(), coef, steps, n, dt_s, |segment| {
            segment == 0 || (segment + 1) * ANCHOR > tail_from
        });
        let mut ratio = moving.tail_ratio();
        if ratio <= limit {
            moving.samples = Vec::new();
        } else {
            moving = self.sums(Kernel::detect(), coef, steps, n, dt_s);
            ratio = moving.tail_ratio();
        }
        moving.taps = Some(self.corrected_taps(steps, n, dt_s));
        (moving, ratio)
    }

    /// The rail displacement's exact taps ([`Quadrature::Corrected`]) on the terms' `steps`, the
    /// frequency cut extrapolated over the first [`EXTRAPOLATED_LAGS`] lags.
    fn corrected_taps(&self, steps: &Steps, n: usize, dt_s: f64) -> Vec<f64> {
        let coef = &self.coef[Response::RailDisplacement.index()];
        match self.half_band(coef) {
            // The sharp start extrapolated, the body the whole band's.
            Some((half, ratio)) if n > EXTRAPOLATED_LAGS => {
                let start = self.extrapolated(coef, &half, ratio);
                let j = EXTRAPOLATED_LAGS as f64;
                let body: Vec<Complex64> = coef.iter().zip(&steps.x).map(|(c, x)| c * (x * j).exp()).collect();
                let parts = [
                    Part { coef: &start, steps, first: 0, n: EXTRAPOLATED_LAGS - 1 },
                    Part { coef: &body, steps, first: EXTRAPOLATED_LAGS, n: n - EXTRAPOLATED_LAGS },
                ];
                self.exact_taps(&parts, n, dt_s)
            }
            Some((half, ratio)) => {
                self.exact_taps(&[Part { coef: &self.extrapolated(coef, &half, ratio), steps, first: 0, n }], n, dt_s)
            }
            None => self.exact_taps(&[Part { coef, steps, first: 0, n }], n, dt_s),
        }
    }

    /// The amplitudes of the rail displacement's terms over the lower half of the band, the
    /// trapezoid's end weight at its top, and the ratio of the band's top to that half's: what the
    /// extrapolation of the frequency cut in [`TrackGreen::moving_with`] takes. `None` when the
    /// band has too few frequencies to halve.
    ///
    /// The kernel's spectrum cut at f_max misses its sharp start's high frequencies; with the taps
    /// integrated exactly that error falls as a power of f_max set by the receptance's
    /// asymptote ([`TrackGreen::cut_order`]: f_max^(−3/2) for the Euler rail, whose point
    /// receptance falls as ω^(−3/2), f_max^(−1) for the Timoshenko rail, ω^(−1)). So the taps over the whole band and over its lower half give the
    /// uncut taps by Richardson's extrapolation, a + (a − a_half)/(r^p − 1).
    /// Richardson's extrapolation of the taps over the whole band from those over its lower
    /// part (`ratio`: the whole band's top over the part's): a + (a − a_part)/(ratio^p − 1), p the
    /// [`TrackGreen::cut_order`].
    ///
    /// The taps are linear in the terms' amplitudes ([`TrackGreen::exact_taps`]), so the
    /// extrapolation is made on the amplitudes, c + (c − c_part)·w term by term (c_part = 0 above
    /// the part's band), and the taps are summed once, not once per band.
    fn extrapolated(&self, coef: &[Complex64], part: &[Complex64], ratio: f64) -> Vec<Complex64> {
        let weight = 1.0 / (ratio.powf(self.cut_order()) - 1.0);
        let zero = Complex64::new(0.0, 0.0);
        coef.iter().enumerate().map(|(i, c)| c + (c - part.get(i).unwrap_or(&zero)) * weight).collect()
    }

    /// As [`TrackGreen::half_band`] for a load's amplitudes (tapered over the top [`LOAD_TAPER`]
    /// of the band): the lower half's, which the band's taper leaves whole, tapered the same way
    /// over the top of the half band. `None` for the rail displacement (no taper: its own
    /// extrapolation is [`TrackGreen::moving_with`]'s).
    fn load_half_band(&self, response: Response, coef: &[Complex64]) -> Option<(Vec<Complex64>, f64)> {
        if response == Response::RailDisplacement {
            return None;
        }
        let (mut half, ratio) = self.half_band(coef)?;
        let top = self.max_frequency_hz / ratio;
        let edge = (1.0 - LOAD_TAPER) * top;
        for (i, c) in half.iter_mut().enumerate() {
            let f = (i / 2) as f64 * self.frequency_step_hz;
            if f > edge {
                *c *= 0.5 * (1.0 + (std::f64::consts::PI * (f - edge) / (top - edge)).cos());
            }
        }
        Some((half, ratio))
    }

    /// A response's amplitudes for its exact taps: a load's with the frequency cut extrapolated
    /// ([`TrackGreen::load_half_band`], [`TrackGreen::extrapolated`]), the rail displacement's as
    /// they are (its own extrapolation is [`TrackGreen::moving_with`]'s).
    fn load_amplitudes(&self, response: Response) -> std::borrow::Cow<'_, [Complex64]> {
        let coef = &self.coef[response.index()];
        match self.load_half_band(response, coef) {
            Some((half, ratio)) => self.extrapolated(coef, &half, ratio).into(),
            None => coef.as_slice().into(),
        }
    }

    /// p, how fast the error of cutting the kernels' spectra at f_max falls with f_max once their
    /// taps are integrated exactly: as f_max^(−p), p the rate at which the point receptance falls
    /// just above the band, log₂(|G(f_max)|/|G(2f_max)|): 3/2 for the Euler rail (the free beam's
    /// ω^(−3/2)), about 1 for the Timoshenko rail (its shear wave's ω^(−1)). The missing part of a
    /// tap is the integral of G against the hat's transform (which falls as ω^(−1) for the first
    /// node's half hat) above f_max, hence f_max^(−p). Measured on the paper's flat at 38-40 m/s,
    /// Δt = 40 µs, the peak force's changes from 10 to 20, 40 and 80 kHz fall by 2.9× (Euler) and
    /// 2.0× (Timoshenko) per doubling, as 2^p says.
    pub fn cut_order(&self) -> f64 {
        let g = |f: f64| self.track.receptance(0.0, 2.0 * std::f64::consts::PI * f).norm();
        (g(self.max_frequency_hz) / g(2.0 * self.max_frequency_hz)).log2()
    }

    fn half_band(&self, coef: &[Complex64]) -> Option<(Vec<Complex64>, f64)> {
        let m_max = coef.len() / 2 - 1;
        let m_half = m_max / 2;
        if m_half < 8 {
            return None;
        }
        let mut half = coef[..2 * (m_half + 1)].to_vec();
        half[2 * m_half] *= 0.5;
        half[2 * m_half + 1] *= 0.5;
        Some((half, m_max as f64 / m_half as f64))
    }

    /// As [`TrackGreen::moving`], the moving-contact Green's functions of any [`Response`]s: the
    /// same recurrences with each response's amplitudes (the terms' step factors computed once).
    ///
    /// For the rail displacement, exactly [`TrackGreen::moving`]. The loads' receptances fall only
    /// as ω^(−1/2) (the moment's λ² and the pad damper's iω·cr against the displacement's ω^(−3/2)),
    /// so their kernels are sharp at lag 0, and cutting the spectrum at f_max smears that peak
    /// evenly in time: the half that falls before lag 0 is lost (8.6% of the static bending moment
    /// and pad force at the defaults). Since the true kernel is causal, it is twice the even part
    /// of its spectrum's transform, h = (1/π)Re∫G(Vs, ω)(e^(iωs) + e^(−iωs))dω over 0 ≤ ω ≤ 2πf_max,
    /// whose truncation keeps the static value (the e^(−iωs) sums: twice the work). And a sharp cut
    /// of a spectrum falling as ω^(−1/2) rings through the whole kernel: the loads' spectra are
    /// tapered over the top [`LOAD_TAPER`] of the band.
    pub fn moving_responses(
        &self,
        responses: &[Response],
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
    ) -> Vec<MovingGreen> {
        let n = lags(dt_s, horizon_s);
        let steps = self.steps(speed_m_s, dt_s, 1.0, self.omega.len(), n >= ANCHOR);
        let mirror_n = n;
        let mirror = self.steps(speed_m_s, dt_s, -1.0, self.omega.len(), mirror_n >= ANCHOR);
        responses
            .iter()
            .map(|&r| {
                let coef = &self.coef[r.index()];
                let mut moving = self.sums(Kernel::detect(), coef, &steps, n, dt_s);
                if r != Response::RailDisplacement {
                    let m = self.sums(Kernel::detect(), coef, &mirror, mirror_n, dt_s);
                    for (h, m) in moving.samples.iter_mut().zip(m.samples) {
                        *h += m;
                    }
                }
                moving
            })
            .collect()
    }

    /// As [`TrackGreen::moving_responses`] with the taps of `quadrature`: for
    /// [`Quadrature::Product`] exactly [`TrackGreen::moving_responses`]; for [`Quadrature::Corrected`]
    /// the exact taps of the same kernels (the e^(iωs) and e^(−iωs) sums, each integrated against
    /// the hats), and no samples.
    pub fn moving_responses_with(
        &self,
        quadrature: Quadrature,
        responses: &[Response],
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
    ) -> Vec<MovingGreen> {
        if quadrature == Quadrature::Product {
            return self.moving_responses(responses, speed_m_s, dt_s, horizon_s);
        }
        let n = lags(dt_s, horizon_s);
        let steps = self.steps(speed_m_s, dt_s, 1.0, self.omega.len(), n >= ANCHOR);
        let mirror = self.steps(speed_m_s, dt_s, -1.0, self.omega.len(), n >= ANCHOR);
        responses
            .iter()
            .map(|&r| {
                let coef = self.load_amplitudes(r);
                let mut parts = vec![Part { coef: &coef, steps: &steps, first: 0, n }];
                if r != Response::RailDisplacement {
                    parts.push(Part { coef: &coef, steps: &mirror, first: 0, n });
                }
                MovingGreen { dt_s, samples: Vec::new(), taps: Some(self.exact_taps(&parts, n, dt_s)) }
            })
            .collect()
    }

    /// As [`TrackGreen::moving_responses_banded`] with the taps of `quadrature`: for
    /// [`Quadrature::Product`] exactly that; for [`Quadrature::Corrected`] the exact taps of the same
    /// kernels (the head's terms up to lag `head` − 1, the banded tail's from lag `head` on), and
    /// no samples.
    #[allow(clippy::too_many_arguments)]
    pub fn moving_responses_banded_with(
        &self,
        quadrature: Quadrature,
        responses: &[Response],
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        head: usize,
        band_hz: (f64, f64),
    ) -> Vec<MovingGreen> {
        if quadrature == Quadrature::Product {
            return self.moving_responses_banded(responses, speed_m_s, dt_s, horizon_s, head, band_hz);
        }
        self.banded_exact(None, responses, speed_m_s, dt_s, horizon_s, head, band_hz)
    }

    /// As [`TrackGreen::moving_responses_banded_with`] for [`Quadrature::Corrected`], the head's
    /// terms (and the tail's, the first of them) on the steps of [`TrackGreen::speed_steps`] for
    /// the same speed and Δt, and their hat integrals where the contact's kernel made them: the
    /// same bits.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn moving_responses_banded_on(
        &self,
        shared: &SpeedSteps,
        responses: &[Response],
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        head: usize,
        band_hz: (f64, f64),
    ) -> Vec<MovingGreen> {
        assert!(
            shared.speed_m_s.to_bits() == speed_m_s.to_bits() && shared.dt_s.to_bits() == dt_s.to_bits(),
            "steps for this speed and Δt"
        );
        self.banded_exact(Some(&shared.steps), responses, speed_m_s, dt_s, horizon_s, head, band_hz)
    }

    /// The exact taps of [`TrackGreen::moving_responses_banded_with`], on `shared` steps when given.
    #[allow(clippy::too_many_arguments)]
    fn banded_exact(
        &self,
        shared: Option<&Steps>,
        responses: &[Response],
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        head: usize,
        band_hz: (f64, f64),
    ) -> Vec<MovingGreen> {
        let Banded { n, head, steps, mirror_n, mirror, tail_n, tail_steps, shift } =
            self.banded(shared, true, speed_m_s, dt_s, horizon_s, head, band_hz);
        let steps: &Steps = steps.get();
        responses
            .iter()
            .map(|&r| {
                // The tail (below FAST_BAND_HZ, whatever f_max) is the same in both bands: only
                // the head's amplitudes are extrapolated.
                let tail: Vec<Complex64> = self.coef[r.index()].iter().zip(&shift).map(|(c, s)| c * s).collect();
                let coef = self.load_amplitudes(r);
                let mut parts = vec![Part { coef: &coef, steps, first: 0, n: head - 1 }];
                if r != Response::RailDisplacement {
                    parts.push(Part { coef: &coef, steps: &mirror, first: 0, n: mirror_n });
                }
                if tail_n > 0 {
                    parts.push(Part { coef: &tail, steps: &tail_steps, first: head, n: tail_n - 1 });
                }
                MovingGreen { dt_s, samples: Vec::new(), taps: Some(self.exact_taps(&parts, n, dt_s)) }
            })
            .collect()
    }

    /// As [`TrackGreen::moving_responses`] over the first `head` lags (j < head); beyond them, the
    /// sums over the frequencies below `band_hz.1` only, their amplitudes tapered by a raised cosine
    /// from 1 at `band_hz.0` to 0 at `band_hz.1`. Past the sharp start of a load's kernel, what the
    /// track carries at the contact is slow: the frequencies above a few kHz add there mostly the
    /// ringing of the spectrum's cut at f_max, which a smooth force hardly feels. So the tail costs
    /// a fraction of the full sums: these are the fast method's kernels; the literal method keeps
    /// the full ones, and the tests compare the two methods' loads.
    pub fn moving_responses_banded(
        &self,
        responses: &[Response],
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        head: usize,
        band_hz: (f64, f64),
    ) -> Vec<MovingGreen> {
        let Banded { head, steps, mirror_n, mirror, tail_n, tail_steps, shift, .. } =
            self.banded(None, false, speed_m_s, dt_s, horizon_s, head, band_hz);
        let steps: &Steps = steps.get();
        responses
            .iter()
            .map(|&r| {
                let coef = &self.coef[r.index()];
                let mut moving = self.sums(Kernel::detect(), coef, steps, head - 1, dt_s);
                if r != Response::RailDisplacement {
                    let m = self.sums(Kernel::detect(), coef, &mirror, mirror_n, dt_s);
                    for (h, m) in moving.samples.iter_mut().zip(m.samples) {
                        *h += m;
                    }
                }
                if tail_n > 0 {
                    let tail: Vec<Complex64> = coef.iter().zip(&shift).map(|(c, s)| c * s).collect();
                    moving.samples.extend(self.sums(Kernel::detect(), &tail, &tail_steps, tail_n - 1, dt_s).samples);
                }
                moving
            })
            .collect()
    }

    /// The terms' steps of [`TrackGreen::moving_responses_banded`] and its `_with` form: the
    /// head's over every frequency, the causal mirror's over the first [`CAUSAL_SPAN_S`] (beyond
    /// it the e^(−iωs) sums of the tapered spectra add below 10⁻⁶), and the tail's below
    /// `band_hz.1` with the factor that moves an amplitude on to lag `head`, tapered (the tail's
    /// e^(iωs) sums only: with the loads' spectra tapered at f_max, [`LOAD_TAPER`], the e^(−iωs)
    /// ones add there below 10⁻⁶ of the static value).
    ///
    /// The head's steps are `shared` when given (anchored whenever the head needs it: they are
    /// for the whole horizon), and the tail's are the first of the head's (the same z, x and
    /// anchors, and the hat integrals the head's have made: `hats`, for the exact taps, makes
    /// the head's first).
    #[allow(clippy::too_many_arguments)]
    fn banded<'a>(
        &self,
        shared: Option<&'a Steps>,
        hats: bool,
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        head: usize,
        band_hz: (f64, f64),
    ) -> Banded<'a> {
        let n = lags(dt_s, horizon_s);
        let head = head.clamp(1, n + 1);
        let (lo, hi) = band_hz;
        let two_pi = 2.0 * std::f64::consts::PI;
        let band = self.omega.iter().take_while(|&&om| om < two_pi * hi).count();
        let steps = match shared {
            Some(s) => {
                assert!(head <= ANCHOR || !s.anchor.is_empty(), "shared steps anchored for the head");
                Held::Shared(s)
            }
            None => Held::Own(self.steps(speed_m_s, dt_s, 1.0, self.omega.len(), head > ANCHOR)),
        };
        if hats {
            steps.get().hats();
        }
        let mirror_n = lags(dt_s, CAUSAL_SPAN_S.min(horizon_s)).min(head - 1);
        let mirror = self.steps(speed_m_s, dt_s, -1.0, self.omega.len(), mirror_n >= ANCHOR);
        let tail_n = n + 1 - head;
        let t0 = head as f64 * dt_s;
        let tail_steps = steps.get().prefix(band, tail_n >= ANCHOR);
        let shift = (0..band)
            .map(|i| {
                let f = self.omega[i] / two_pi;
                let taper =
                    if f <= lo { 1.0 } else { 0.5 * (1.0 + (std::f64::consts::PI * (f - lo) / (hi - lo)).cos()) };
                taper * ((self.lambda[i] * speed_m_s + Complex64::new(0.0, self.omega[i])) * t0).exp()
            })
            .collect();
        Banded { n, head, steps, mirror_n, mirror, tail_n, tail_steps, shift }
    }

    /// As [`TrackGreen::moving_responses`], at a fixed distance from the moving load: h(s) =
    /// g(V·s + `offset_m`, s), the response at a point moving with the load `offset_m` ahead of it
    /// (behind it when negative). These are a bogie's cross kernels: the leading wheel feels the
    /// trailing wheel's force a metres behind it through g(V·s + a, s), the trailing wheel the
    /// leading one's through g(V·s − a, s).
    ///
    /// Each term c·e^(λ|x| + iωs) at x = V·s + offset is the same recurrence as at the load: for
    /// x ≥ 0, c·e^(λ·offset) stepped by z = e^((λV + iω)Δt); for an offset behind the load, while
    /// x < 0 (s < −offset/V), c·e^(−λ·offset) stepped by e^((−λV + iω)Δt), and after it the load's
    /// steps again. Away from the load the kernels are smooth at lag 0 (the spectra fall as
    /// e^(Re λ·|offset|)), so every response is the plain sum, with no causal mirror.
    pub fn moving_at_offset(
        &self,
        responses: &[Response],
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        offset_m: f64,
    ) -> Vec<MovingGreen> {
        let n = lags(dt_s, horizon_s);
        let count = self.omega.len();
        // The lags at which the point is still behind the load's position at the time of the
        // impulse (x < 0): 0..behind.
        let behind = if offset_m < 0.0 { ((-offset_m / (speed_m_s * dt_s)).ceil() as usize).min(n + 1) } else { 0 };
        let ahead_steps = self.steps(speed_m_s, dt_s, 1.0, count, n + 1 - behind > ANCHOR);
        let behind_steps = (behind > 0).then(|| self.steps_behind(speed_m_s, dt_s, count, behind > ANCHOR));
        responses
            .iter()
            .map(|&r| {
                let coef = &self.coef[r.index()];
                let mut samples = Vec::with_capacity(n + 1);
                if let Some(steps) = &behind_steps {
                    let start: Vec<Complex64> =
                        coef.iter().zip(&self.lambda).map(|(c, l)| c * (-l * offset_m).exp()).collect();
                    samples.extend(self.sums(Kernel::detect(), &start, steps, behind - 1, dt_s).samples);
                }
                if behind <= n {
                    // From lag `behind` on: x = V·s + offset ≥ 0.
                    let s0 = behind as f64 * dt_s;
                    let start: Vec<Complex64> = coef
                        .iter()
                        .zip(&self.lambda)
                        .zip(&self.omega)
                        .map(|((c, l), om)| c * (l * (speed_m_s * s0 + offset_m) + Complex64::new(0.0, om * s0)).exp())
                        .collect();
                    samples.extend(self.sums(Kernel::detect(), &start, &ahead_steps, n - behind, dt_s).samples);
                }
                MovingGreen { dt_s, samples, taps: None }
            })
            .collect()
    }

    /// The step factors of a point behind the load while it is still behind the impulse's place
    /// (x = V·s + offset < 0): e^((−λV + iω)Δt), the load's form with the wave number's sign
    /// turned, and z^ANCHOR when the sums restart (`anchored`).
    fn steps_behind(&self, speed_m_s: f64, dt_s: f64, count: usize, anchored: bool) -> Steps {
        Steps::of(count, anchored, |i| (-self.lambda[i] * speed_m_s + Complex64::new(0.0, self.omega[i])) * dt_s)
    }

    /// As [`TrackGreen::moving_at_offset`] with the taps of `quadrature`: for
    /// [`Quadrature::Product`] exactly [`TrackGreen::moving_at_offset`]; for
    /// [`Quadrature::Corrected`] the exact taps of the same kernels and no samples (a bogie's
    /// cross kernels).
    ///
    /// Ahead of the load (`offset_m` ≥ 0) each term is one exponential, c·e^(λ·offset) stepped
    /// by z = e^((λV + iω)Δt), integrated against the hats as the load's own
    /// ([`TrackGreen::exact_taps`]). Behind it, |V·s + offset| has a kink at s* = −offset/V, where
    /// the point passes the impulse's place: before it each term is c·e^(−λ·offset) stepped by
    /// e^((−λV + iω)Δt), after it the load's form. The hats wholly on one side are those sums'; the
    /// one or two whose support holds s* are integrated piece by piece, in closed form
    /// ([`hat_span`]), the term before the kink on its part of the hat and the term after it on
    /// the rest. Away from the load the kernels are smooth at lag 0 (their spectra fall as
    /// e^(Re λ·|offset|)): no causal mirror and no extrapolation of the frequency cut.
    pub fn moving_at_offset_with(
        &self,
        quadrature: Quadrature,
        responses: &[Response],
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        offset_m: f64,
    ) -> Vec<MovingGreen> {
        if quadrature == Quadrature::Product {
            return self.moving_at_offset(responses, speed_m_s, dt_s, horizon_s, offset_m);
        }
        let n = lags(dt_s, horizon_s);
        let count = self.omega.len();
        let ahead_steps = self.steps(speed_m_s, dt_s, 1.0, count, n >= ANCHOR);
        // The kink's place in lags (behind the load only): the hats of lags j ≤ κ − 1 are wholly
        // before it, those of j ≥ κ + 1 wholly after.
        let kappa = -offset_m / (speed_m_s * dt_s);
        let (before, after) = if offset_m < 0.0 {
            let before = if kappa >= 1.0 { ((kappa - 1.0).floor() as usize + 1).min(n + 1) } else { 0 };
            (before, ((kappa + 1.0).ceil() as usize).max(before))
        } else {
            (0, 0)
        };
        let behind_steps = self.steps_behind(speed_m_s, dt_s, count, before > ANCHOR);
        // c·e^(λ·|V·s + offset| + iωs) at lag j, on the kink's side `behind` (x < 0) or not.
        let at_lag = |c: &Complex64, i: usize, j: usize, behind: bool| -> Complex64 {
            let s = j as f64 * dt_s;
            let x = speed_m_s * s + offset_m;
            c * (self.lambda[i] * if behind { -x } else { x } + Complex64::new(0.0, self.omega[i] * s)).exp()
        };
        responses
            .iter()
            .map(|&r| {
                let coef = &self.coef[r.index()];
                // Each side's amplitudes at its first lag.
                let start = |j: usize, behind: bool| -> Vec<Complex64> {
                    coef.iter().enumerate().map(|(i, c)| at_lag(c, i, j, behind)).collect()
                };
                let start_before = if before > 0 { start(0, true) } else { Vec::new() };
                let start_after = if after <= n { start(after, false) } else { Vec::new() };
                let mut parts = Vec::with_capacity(2);
                if before > 0 {
                    parts.push(Part { coef: &start_before, steps: &behind_steps, first: 0, n: before - 1 });
                }
                if after <= n {
                    parts.push(Part { coef: &start_after, steps: &ahead_steps, first: after, n: n - after });
                }
                let mut taps = self.exact_taps(&parts, n, dt_s);
                // The hats that hold the kink, split there (and at their centre).
                for j in before..after.min(n + 1) {
                    let (lo, hi) = (if j == 0 { 0.0 } else { -1.0 }, if j == n { 0.0 } else { 1.0 });
                    let kink = kappa - j as f64;
                    let (mut tap, mut h_end) = (0.0, 0.0);
                    for (i, c) in coef.iter().enumerate() {
                        let (b, a) = (at_lag(c, i, j, true), at_lag(c, i, j, false));
                        tap += (b * hat_span(behind_steps.x[i], lo, kink.min(hi))
                            + a * hat_span(ahead_steps.x[i], kink.max(lo), hi))
                        .re;
                        h_end += if (j as f64) < kappa { b.re } else { a.re };
                    }
                    taps[j] += dt_s * tap;
                    if j == n {
                        taps[n] += dt_s * h_end / 3.0;
                        taps[n + 1] += dt_s * h_end / 6.0;
                    }
                }
                MovingGreen { dt_s, samples: Vec::new(), taps: Some(taps) }
            })
            .collect()
    }

    /// The step factors of the first `count` terms at `speed_m_s` and `dt_s`: z = exp((λV + iω)Δt),
    /// with e^(iωt) turned into e^(−iωt) when `sign` is −1, and, when the sums restart (`anchored`),
    /// z^ANCHOR.
    fn steps(&self, speed_m_s: f64, dt_s: f64, sign: f64, count: usize, anchored: bool) -> Steps {
        Steps::of(count, anchored, |i| (self.lambda[i] * speed_m_s + Complex64::new(0.0, sign * self.omega[i])) * dt_s)
    }

    /// Σ Re(c·zʲ) over the terms of the amplitudes `coef` (the first `coef.len()` of `steps`) for
    /// j = 0..=n, by the given kernel (which the CPU must support).
    fn sums(&self, kernel: Kernel, coef: &[Complex64], steps: &Steps, n: usize, dt_s: f64) -> MovingGreen {
        self.sums_segments(kernel, coef, steps, n, dt_s, |_| true)
    }

    /// As [`TrackGreen::sums`] over the segments of [`ANCHOR`] samples that `keep` takes (by their
    /// index from 0), the others left 0: the kept ones are the same to the bit, since each segment
    /// restarts its recurrences from the anchors, which move on over every segment.
    fn sums_segments(
        &self,
        kernel: Kernel,
        coef: &[Complex64],
        steps: &Steps,
        n: usize,
        dt_s: f64,
        keep: impl Fn(usize) -> bool,
    ) -> MovingGreen {
        let k = coef.len();
        assert!(k <= steps.z.len() && (n < ANCHOR || steps.anchor.len() >= k), "steps for the terms and lags");
        let mut samples = vec![0.0; n + 1];
        let one = Complex64::new(1.0, 0.0);
        for start in (0..k).step_by(BLOCK) {
            let mut block = Block::new(
                kernel,
                (start..(start + BLOCK).min(k))
                    .map(|i| (coef[i], steps.z[i], if steps.anchor.is_empty() { one } else { steps.anchor[i] })),
            );
            for (segment, out) in samples.chunks_mut(ANCHOR).enumerate() {
                if segment > 0 {
                    block.anchor_next();
                }
                if !keep(segment) {
                    continue;
                }
                block.start_segment();
                match block.kernel {
                    Kernel::Wide => block.add_sums::<WIDE_PASS>(out),
                    Kernel::Fma | Kernel::Plain => block.add_sums::<PASS>(out),
                }
            }
        }
        MovingGreen { dt_s, samples, taps: None }
    }

    /// The exact taps a_0..=a_{N+1} ([`Quadrature::Corrected`]) of the kernel that is the sum of `parts`
    /// over the lags 0..=N: each part's hat integrals Δt·Re(c·F(x)·zᵏ) at its own lags (F the hat's
    /// [`hat_interior`]), at lag 0 its half hat ([`hat_first`]) instead, and at lag N the half hat
    /// before it plus the linear fall to 0 over the step after it (Δt·h(T)/3, and a_{N+1} = Δt·h(T)/6).
    fn exact_taps(&self, parts: &[Part], n: usize, dt_s: f64) -> Vec<f64> {
        let mut taps = vec![0.0; n + 2];
        let mut h_end = 0.0;
        for part in parts {
            let hats = part.steps.hats();
            let weighted: Vec<Complex64> = part.coef.iter().zip(&hats.interior).map(|(c, f)| c * f * dt_s).collect();
            let sums = self.sums(Kernel::detect(), &weighted, part.steps, part.n, dt_s).samples;
            for (k, a) in sums.iter().enumerate() {
                let j = part.first + k;
                if j == 0 {
                    let first = hats.first.get_or_init(|| part.steps.x.iter().map(|&x| hat_first(x)).collect());
                    taps[0] += dt_s * part.coef.iter().zip(first).map(|(c, f)| (c * f).re).sum::<f64>();
                } else if j == n {
                    let ends = part.steps.at_lag(k);
                    let last = hats.last.get_or_init(|| part.steps.x.iter().map(|&x| hat_first(-x)).collect());
                    for ((c, e), last) in part.coef.iter().zip(ends.iter()).zip(last) {
                        let at = c * e;
                        taps[n] += dt_s * (at * last).re;
                        h_end += at.re;
                    }
                } else {
                    taps[j] += a;
                }
            }
        }
        taps[n] += dt_s * h_end / 3.0;
        taps[n + 1] = dt_s * h_end / 6.0;
        taps
    }
}

/// N, the lags of a horizon: samples j = 0..=N.
pub(crate) fn lags(dt_s: f64, horizon_s: f64) -> usize {
    (horizon_s / dt_s + 1e-9).round() as usize
}

/// The banded kernels' lags and terms ([`TrackGreen::banded`]): N, the head's lags (j < head),
/// the mirror's last lag, the tail's count of lags from `head` on, and each part's steps.
struct Banded<'a> {
    n: usize,
    head: usize,
    steps: Held<'a>,
    mirror_n: usize,
    mirror: Steps,
    tail_n: usize,
    tail_steps: Steps,
    shift: Vec<Complex64>,
}

/// Steps made here or shared with the caller.
enum Held<'a> {
    Own(Steps),
    Shared(&'a Steps),
}

impl Held<'_> {
    fn get(&self) -> &Steps {
        match self {
            Held::Own(s) => s,
            Held::Shared(s) => s,
        }
    }
}

/// The terms' steps of a speed and Δt over every frequency ([`TrackGreen::speed_steps`]), shared
/// by a plan's contact kernel and its loads' kernels.
pub(crate) struct SpeedSteps {
    steps: Steps,
    speed_m_s: f64,
    dt_s: f64,
}

/// Each term's step factor z = eˣ, its exponent x and, when the sums restart, z^ANCHOR.
struct Steps {
    z: Vec<Complex64>,
    x: Vec<Complex64>,
    anchor: Vec<Complex64>,
    /// The hat integrals of each term, made on first use ([`TrackGreen::exact_taps`]): they depend
    /// on x only, so every response's amplitudes share them.
    hats: std::cell::OnceCell<Hats>,
    /// e^(x·k) of each term at the last lag k of a part ([`TrackGreen::exact_taps`]), per k.
    ends: std::cell::RefCell<Vec<(usize, std::rc::Rc<[Complex64]>)>>,
}

/// A term's hat integrals: [`hat_interior`] (x), and, each made when a part starts at lag 0 or
/// ends at the horizon (most parts do one or neither), [`hat_first`] (x) and [`hat_first`] (−x).
struct Hats {
    interior: Vec<Complex64>,
    first: std::cell::OnceCell<Vec<Complex64>>,
    last: std::cell::OnceCell<Vec<Complex64>>,
}

impl Steps {
    /// The step factors of `count` terms of exponents `e(i)`, with z^ANCHOR when `anchored`.
    fn of(count: usize, anchored: bool, e: impl Fn(usize) -> Complex64) -> Steps {
        Steps {
            z: (0..count).map(|i| e(i).exp()).collect(),
            x: (0..count).map(&e).collect(),
            anchor: if anchored { (0..count).map(|i| (e(i) * ANCHOR as f64).exp()).collect() } else { Vec::new() },
            hats: std::cell::OnceCell::new(),
            ends: std::cell::RefCell::new(Vec::new()),
        }
    }

    /// The first `count` terms' steps (the same z, x and z^ANCHOR: copied, or the anchors made
    /// from x as [`Steps::of`] makes them), with z^ANCHOR when `anchored`, and the hat integrals
    /// these have made so far.
    fn prefix(&self, count: usize, anchored: bool) -> Steps {
        let anchor = if !anchored {
            Vec::new()
        } else if self.anchor.len() >= count {
            self.anchor[..count].to_vec()
        } else {
            self.x[..count].iter().map(|x| (x * ANCHOR as f64).exp()).collect()
        };
        let hats = std::cell::OnceCell::new();
        if let Some(h) = self.hats.get() {
            let sub = Hats {
                interior: h.interior[..count].to_vec(),
                first: std::cell::OnceCell::new(),
                last: std::cell::OnceCell::new(),
            };
            if let Some(f) = h.first.get() {
                let _ = sub.first.set(f[..count].to_vec());
            }
            if let Some(l) = h.last.get() {
                let _ = sub.last.set(l[..count].to_vec());
            }
            let _ = hats.set(sub);
        }
        Steps {
            z: self.z[..count].to_vec(),
            x: self.x[..count].to_vec(),
            anchor,
            hats,
            ends: std::cell::RefCell::new(Vec::new()),
        }
    }

    fn hats(&self) -> &Hats {
        self.hats.get_or_init(|| Hats {
            interior: self.x.iter().map(|&x| hat_interior(x)).collect(),
            first: std::cell::OnceCell::new(),
            last: std::cell::OnceCell::new(),
        })
    }

    /// e^(x·k) of each term.
    fn at_lag(&self, k: usize) -> std::rc::Rc<[Complex64]> {
        let mut ends = self.ends.borrow_mut();
        if let Some((_, e)) = ends.iter().find(|(j, _)| *j == k) {
            return e.clone();
        }
        let e: std::rc::Rc<[Complex64]> = self.x.iter().map(|x| (x * k as f64).exp()).collect();
        ends.push((k, e.clone()));
        e
    }
}

/// The top fraction of the frequency band over which the loads' spectra are tapered to 0 by a
/// raised cosine: their receptances fall only as ω^(−1/2), so a sharp cut at f_max rings through
/// the whole kernel (about 5·10⁻⁵ of the static load, at 10 kHz); the taper smooths it away.
pub const LOAD_TAPER: f64 = 0.2;

/// The lags over which the contact kernel's taps extrapolate the frequency cut
/// ([`TrackGreen::moving_with`]): its sharp start, 5.1 ms at Δt = 40 µs. The cut's error is
/// there (the √s rise's high frequencies); beyond, extrapolating the smooth body only adds the
/// ringing of the two cuts (at f_max and f_max/2), which decays as 1/s, moves the peaks by less
/// than 10⁻⁷, and costs the fast method's exponential fit twice its terms (23 complex pairs
/// against 11 on the paper's case at 15 m/s). So the body's taps are the whole band's. It is
/// the fast method's default head ([`crate::solver::track_fast::FitSettings`]), whose taps are
/// summed directly: the fitted body starts after it.
pub const EXTRAPOLATED_LAGS: usize = 128;

/// How far the e^(−iωs) half of a load's kernel is summed in the fast method's kernels (s): see
/// [`TrackGreen::moving_responses_banded`].
pub const CAUSAL_SPAN_S: f64 = 5.0e-3;

/// Samples between restarts of the recurrence from c·zʲ (see [`TrackGreen::moving`]): a multiple
/// of both passes below.
const ANCHOR: usize = 240;

/// Samples per pass over a block of terms, 4 lanes at a time (the AVX2 and plain kernels): each
/// term's state is loaded and stored once per pass, so a longer pass saves memory traffic until
/// its sums no longer fit in the registers. Chosen by timing `make bench`'s new-speed case.
const PASS: usize = 16;

/// Samples per pass with AVX-512, 8 lanes at a time: shorter than [`PASS`] because each of its
/// sums takes a whole register, and a pass of 32 spills them out of the 32 registers. Chosen by
/// timing, as [`PASS`].
const WIDE_PASS: usize = 12;

/// Lanes of the sums below: a fixed summation order (so results do not depend on the machine), as
/// wide as AVX-512.
const LANES: usize = 8;

/// Terms per cache block in [`TrackGreen::moving`]: the hot loop reads 4 arrays of 512 f64, 16 KiB,
/// which stay in the L1 cache over a block's passes.
const BLOCK: usize = 512;

/// How [`Block::sum_and_advance`] runs on this CPU. All three do the same IEEE operations in the same
/// order (a fused multiply-add is correctly rounded however it is computed), so their results are
/// bit-identical.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kernel {
    /// AVX-512F: all [`LANES`] lanes in one register.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Wide,
    /// AVX2 and FMA: half the lanes in one register, each half in its own pass.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Fma,
    /// Anything else: the same code, as the compiler makes it.
    Plain,
}

impl Kernel {
    fn detect() -> Kernel {
        let level = crate::simd::level();
        if level.has_avx512() {
            Kernel::Wide
        } else if level.has_avx2_fma() {
            Kernel::Fma
        } else {
            Kernel::Plain
        }
    }
}

/// One cache block of terms: the anchor c·zʲ, z and z^ANCHOR, the recurrence's coefficients
/// 2Re z and |z|², and its state (x_j, x_{j+1}).
struct Block {
    kernel: Kernel,
    cr: Vec<f64>,
    ci: Vec<f64>,
    zr: Vec<f64>,
    zi: Vec<f64>,
    wr: Vec<f64>,
    wi: Vec<f64>,
    two_re: Vec<f64>,
    norm: Vec<f64>,
    x0: Vec<f64>,
    x1: Vec<f64>,
}

impl Block {
    /// A block of terms (c, z, z^ANCHOR), their recurrences not yet started, summed by `kernel`.
    fn new(kernel: Kernel, terms: impl ExactSizeIterator<Item = (Complex64, Complex64, Complex64)>) -> Block {
        let len = terms.len();
        let v = || Vec::with_capacity(len);
        let (x0, x1) = (vec![0.0; len], vec![0.0; len]);
        let mut b =
            Block { kernel, cr: v(), ci: v(), zr: v(), zi: v(), wr: v(), wi: v(), two_re: v(), norm: v(), x0, x1 };
        for (c, z, w) in terms {
            for (v, x) in [
                (&mut b.cr, c.re),
                (&mut b.ci, c.im),
                (&mut b.zr, z.re),
                (&mut b.zi, z.im),
                (&mut b.wr, w.re),
                (&mut b.wi, w.im),
            ] {
                v.push(x);
            }
            b.two_re.push(2.0 * z.re);
            b.norm.push(z.re * z.re + z.im * z.im);
        }
        b
    }

    /// Moves the anchors on by ANCHOR samples: c ← c·z^ANCHOR.
    fn anchor_next(&mut self) {
        for i in 0..self.cr.len() {
            let (a, b) = (self.cr[i], self.ci[i]);
            self.cr[i] = a * self.wr[i] - b * self.wi[i];
            self.ci[i] = a * self.wi[i] + b * self.wr[i];
        }
    }

    /// Starts the recurrences at the anchor: x_j = Re c, x_{j+1} = Re(c·z).
    fn start_segment(&mut self) {
        for i in 0..self.cr.len() {
            self.x0[i] = self.cr[i];
            self.x1[i] = self.cr[i] * self.zr[i] - self.ci[i] * self.zi[i];
        }
    }

    /// Adds Σ x over the terms to each of `out`'s samples, moving the recurrences on, `P` samples
    /// per pass over the terms; the samples left over after the whole passes (fewer than `P`, at
    /// most 15) in passes of 8, 4, 2 and 1, not one at a time: a pass loads and stores each term's
    /// state once, so a pass of one sample costs about three of a long pass's. Each sample's sum is
    /// the same operations in the same order whatever the pass's length ([`lane_sums`]), so the
    /// same bits.
    fn add_sums<const P: usize>(&mut self, out: &mut [f64]) {
        let mut passes = out.chunks_exact_mut(P);
        for pass in &mut passes {
            self.add_pass::<P>(pass);
        }
        let rest = passes.into_remainder();
        let rest = self.add_pass_if::<8>(rest);
        let rest = self.add_pass_if::<4>(rest);
        let rest = self.add_pass_if::<2>(rest);
        let rest = self.add_pass_if::<1>(rest);
        debug_assert!(rest.is_empty(), "at most 15 samples left over");
    }

    /// Adds the next `J` samples' sums to `pass` (of length `J`).
    #[inline(always)]
    fn add_pass<const J: usize>(&mut self, pass: &mut [f64]) {
        for (o, s) in pass.iter_mut().zip(self.sum_and_advance::<J>()) {
            *o += s;
        }
    }

    /// A pass of `J` samples at the start of `rest` when it has as many; returns what is left.
    fn add_pass_if<'o, const J: usize>(&mut self, rest: &'o mut [f64]) -> &'o mut [f64] {
        if rest.len() < J {
            return rest;
        }
        let (pass, rest) = rest.split_at_mut(J);
        self.add_pass::<J>(pass);
        rest
    }

    /// Returns Σ x over the terms for the next `J` samples, and moves the recurrences on by J.
    fn sum_and_advance<const J: usize>(&mut self) -> [f64; J] {
        let (x0, x1, a, b) = (&mut self.x0, &mut self.x1, &self.two_re, &self.norm);
        #[cfg(target_arch = "x86_64")]
        match self.kernel {
            // SAFETY: `Kernel::detect` found the CPU features these need.
            Kernel::Wide => return unsafe { sum_and_advance_avx512::<J>(x0, x1, a, b) },
            Kernel::Fma => return unsafe { sum_and_advance_avx2::<J>(x0, x1, a, b) },
            Kernel::Plain => {}
        }
        sum_and_advance_halves::<J>(x0, x1, a, b)
    }
}

/// With AVX-512F: all the lanes at once.
///
/// # Safety
/// The CPU must support AVX-512F ([`crate::simd::Level::has_avx512`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn sum_and_advance_avx512<const J: usize>(x0: &mut [f64], x1: &mut [f64], a: &[f64], b: &[f64]) -> [f64; J] {
    let sums = lane_sums::<J, LANES>(x0, x1, a, b, 0);
    finish(x0, x1, a, b, sums.map(|s| std::array::from_fn(|l| s[l])), sums.map(|s| std::array::from_fn(|l| s[l + 4])))
}

/// With AVX2 and FMA: the same code, in 4-wide registers, its fused multiply-adds in hardware.
///
/// # Safety
/// The CPU must support AVX2 and FMA ([`crate::simd::Level::has_avx2_fma`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn sum_and_advance_avx2<const J: usize>(x0: &mut [f64], x1: &mut [f64], a: &[f64], b: &[f64]) -> [f64; J] {
    sum_and_advance_halves::<J>(x0, x1, a, b)
}

/// The lanes in two halves of four, each in its own pass over the terms.
#[inline(always)]
fn sum_and_advance_halves<const J: usize>(x0: &mut [f64], x1: &mut [f64], a: &[f64], b: &[f64]) -> [f64; J] {
    let low = lane_sums::<J, 4>(x0, x1, a, b, 0);
    let high = lane_sums::<J, 4>(x0, x1, a, b, 4);
    finish(x0, x1, a, b, low, high)
}

/// For each of J samples, the partial sums of lanes `first..first + W` of the [`LANES`]: lane l sums
/// the terms i ≡ l (mod LANES), in order, over the whole groups of LANES terms. Each term moves on
/// by x_{j+2} = a·x_{j+1} − b·x_j, as one product and one fused multiply-add.
#[inline(always)]
fn lane_sums<const J: usize, const W: usize>(
    x0: &mut [f64],
    x1: &mut [f64],
    a: &[f64],
    b: &[f64],
    first: usize,
) -> [[f64; W]; J] {
    type V<const W: usize> = [f64; W];
    #[inline(always)]
    fn load<const W: usize>(x: &[f64]) -> V<W> {
        std::array::from_fn(|l| x[l])
    }
    let mut acc = [[0.0; W]; J];
    let n = x0.len() / LANES * LANES;
    let mut i = first;
    while i < n {
        let (u, v) = (load::<W>(&a[i..i + W]), load::<W>(&b[i..i + W]));
        let (mut p0, mut p1) = (load::<W>(&x0[i..i + W]), load::<W>(&x1[i..i + W]));
        for sum in acc.iter_mut() {
            let next: V<W> = std::array::from_fn(|l| u[l].mul_add(p1[l], -(v[l] * p0[l])));
            for l in 0..W {
                sum[l] += p0[l];
            }
            p0 = p1;
            p1 = next;
        }
        x0[i..i + W].copy_from_slice(&p0);
        x1[i..i + W].copy_from_slice(&p1);
        i += LANES;
    }
    acc
}

/// Adds the lanes in a fixed order, then the terms left over after the whole groups one by one.
#[inline(always)]
fn finish<const J: usize>(
    x0: &mut [f64],
    x1: &mut [f64],
    a: &[f64],
    b: &[f64],
    low: [[f64; 4]; J],
    high: [[f64; 4]; J],
) -> [f64; J] {
    let mut out = [0.0; J];
    for ((o, l), h) in out.iter_mut().zip(&low).zip(&high) {
        *o = ((l[0] + l[1]) + (l[2] + l[3])) + ((h[0] + h[1]) + (h[2] + h[3]));
    }
    for i in x0.len() / LANES * LANES..x0.len() {
        for o in out.iter_mut() {
            *o += x0[i];
            let next = a[i].mul_add(x1[i], -(b[i] * x0[i]));
            x0[i] = x1[i];
            x1[i] = next;
        }
    }
    out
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
        if n == 0 {
            return f64::NAN;
        }
        let tail = &self.samples[n - (n / 10).max(1)..];
        tail.iter().fold(0.0_f64, |m, x| m.max(x.abs())) / self.peak()
    }
}

#[cfg(test)]
mod tests {
    use crate::Case;

    #[test]
    fn a_runs_contact_kernel_has_the_same_taps_and_the_same_horizon_verdict() {
        use super::{lags, Quadrature, TrackGreen, ANCHOR};
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        // The paper's track, and one whose ballast damping is light (its Green's function decays
        // slowly: 2.35% of its peak at 60 ms, refused there), at the speeds of a sweep's range.
        let light = Case { ballast_damping_n_s_m2: 2e4, ..Case::default() };
        let mut verdicts = [0, 0];
        for (case, horizon) in [(Case::default(), 0.06), (light.clone(), 0.06), (light, 0.12)] {
            let (problem, method) = case.resolve().unwrap();
            let df = if horizon > 0.06 { 5.0 } else { 10.0 };
            let green = TrackGreen::new(&problem.track, method.green_max_frequency_hz, df);
            let dt = method.time_step_s;
            for v in [1.0, 15.0, 40.0] {
                let whole = green.moving_with(Quadrature::Corrected, v, dt, horizon);
                let limit = crate::solver::MAX_TAIL_RATIO;
                let (run, ratio) = green.moving_for_run(v, dt, horizon, limit);
                assert_eq!(bits(run.taps.as_ref().unwrap()), bits(whole.taps.as_ref().unwrap()), "{v} m/s");
                let exact = whole.tail_ratio();
                verdicts[usize::from(exact <= limit)] += 1;
                assert_eq!(ratio <= limit, exact <= limit, "{v} m/s, {horizon} s: {ratio} against {exact}");
                if exact <= limit {
                    // Passed on part of the samples: none kept, the ratio at least the true one.
                    assert!(run.samples.is_empty() && ratio >= exact, "{v} m/s: {ratio} against {exact}");
                } else {
                    // Refused: every sample, the true ratio (the message names it).
                    assert_eq!(bits(&run.samples), bits(&whole.samples), "{v} m/s");
                    assert_eq!(ratio.to_bits(), exact.to_bits());
                }
            }
            // The segments kept are the whole sums' to the bit, the others 0.
            let n = lags(dt, horizon);
            let steps = green.steps(15.0, dt, 1.0, green.omega.len(), n >= ANCHOR);
            let coef = &green.coef[super::Response::RailDisplacement.index()];
            let kernel = super::Kernel::detect();
            let all = green.sums(kernel, coef, &steps, n, dt).samples;
            let some = green.sums_segments(kernel, coef, &steps, n, dt, |s| s % 2 == 1).samples;
            for (j, (a, b)) in all.iter().zip(&some).enumerate() {
                let kept = (j / ANCHOR) % 2 == 1;
                assert_eq!(b.to_bits(), if kept { a.to_bits() } else { 0.0_f64.to_bits() }, "lag {j}");
            }
        }
        // Both verdicts were tried.
        assert!(verdicts[0] > 0 && verdicts[1] > 0, "{verdicts:?}");
    }

    #[test]
    fn the_samples_left_over_after_the_passes_are_summed_as_one_at_a_time() {
        use num_complex::Complex64;
        // 203 terms (not a multiple of the lanes), 31 samples: a pass of 16, then 8, 4, 2 and 1.
        let terms = || {
            (0..203).map(|i| {
                let t = i as f64;
                let z = Complex64::from_polar(0.999 - 1e-4 * t, 0.01 * t);
                (Complex64::new((0.37 * t).sin(), (0.11 * t).cos()), z, z.powu(super::ANCHOR as u32))
            })
        };
        for kernel in [super::Kernel::Plain, super::Kernel::detect()] {
            for len in [31, 15, 16, 11, 1] {
                let mut passes = super::Block::new(kernel, terms());
                passes.start_segment();
                let mut out = vec![0.0; len];
                passes.add_sums::<{ super::PASS }>(&mut out);
                let mut single = super::Block::new(kernel, terms());
                single.start_segment();
                let one: Vec<f64> = (0..len).map(|_| 0.0 + single.sum_and_advance::<1>()[0]).collect();
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&out), bits(&one), "{kernel:?}, {len} samples");
                assert_eq!((&passes.x0, &passes.x1), (&single.x0, &single.x1), "{kernel:?}: the states moved on alike");
            }
        }
    }

    #[test]
    fn loads_on_the_contact_kernels_steps_have_their_own_bits() {
        use super::{Quadrature, Response};
        let bits = |k: &super::MovingGreen| k.taps.as_ref().unwrap().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let loads =
            [Response::RailBendingMoment, Response::SleeperDisplacement, Response::PadForce, Response::BallastForce];
        let (problem, method) = Case::default().resolve().unwrap();
        let green =
            super::TrackGreen::new(&problem.track, method.green_max_frequency_hz, method.green_frequency_step_hz);
        let limit = crate::solver::MAX_TAIL_RATIO;
        // The default Δt (a head of 126 lags, unanchored alone) and a short one (a head past an
        // anchor), at low and high speed; the tail's first terms copied from the head's.
        for (v, dt) in [(1.0, 4e-5), (15.0, 4e-5), (40.0, 1.5e-5)] {
            let horizon = method.green_horizon_s;
            let head = (crate::solver::loads::FAST_HEAD_S / dt).round() as usize + 1;
            let band = crate::solver::loads::FAST_BAND_HZ;
            let shared = green.speed_steps(v, dt, horizon);
            let (run, _) = green.moving_for_run_on(&shared, dt, horizon, limit);
            let (alone, _) = green.moving_for_run(v, dt, horizon, limit);
            assert_eq!(bits(&run), bits(&alone), "{v} m/s: the contact's taps");
            let on = green.moving_responses_banded_on(&shared, &loads, v, dt, horizon, head, band);
            let own = green.moving_responses_banded_with(Quadrature::Corrected, &loads, v, dt, horizon, head, band);
            for ((r, a), b) in loads.iter().zip(&on).zip(&own) {
                assert_eq!(bits(a), bits(b), "{v} m/s, {dt} s: {r:?}");
            }
        }
    }

    #[test]
    fn kernels_at_an_offset_are_the_greens_function_at_that_distance() {
        use super::{lags, Response};
        let track = Case::default().resolve().unwrap().0.track;
        let green = super::TrackGreen::new(&track, 4000.0, 20.0);
        let (v, dt, horizon) = (30.0, 1.0e-4, 0.02);
        for offset in [3.0, -3.0, -0.5, 0.0] {
            let kernels = green.moving_at_offset(&Response::ALL, v, dt, horizon, offset);
            for (r, k) in Response::ALL.iter().zip(&kernels) {
                assert_eq!(k.samples.len(), lags(dt, horizon) + 1);
                let scale = k.samples.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                for j in [0, 1, 7, 16, 17, 50, 200] {
                    let s = j as f64 * dt;
                    let direct = green.response_green(*r, v * s + offset, s);
                    assert!(
                        (k.samples[j] - direct).abs() <= 1e-9 * scale,
                        "{r:?} at {offset} m, lag {j}: {} against {direct}",
                        k.samples[j]
                    );
                }
            }
        }
        // At no offset, the rail's displacement is the moving-contact kernel itself.
        let at_load = green.moving_at_offset(&[Response::RailDisplacement], v, dt, horizon, 0.0);
        assert_eq!(at_load[0], green.moving(v, dt, horizon));
    }

    #[test]
    fn the_hat_pieces_make_the_whole_hats() {
        use num_complex::Complex64;
        for x in [
            Complex64::new(0.0, 0.0),
            Complex64::new(-1e-3, 2e-3),
            Complex64::new(-0.3, 0.4),
            Complex64::new(-0.05, 2.5),
            Complex64::new(0.7, -6.0),
            Complex64::new(-4.0, 9.0),
        ] {
            let close = |a: Complex64, b: Complex64| (a - b).norm() <= 1e-14 * b.norm().max(1e-3);
            assert!(close(super::hat_span(x, -1.0, 1.0), super::hat_interior(x)), "{x}");
            assert!(close(super::hat_span(x, -3.0, 0.2) + super::hat_span(x, 0.2, 5.0), super::hat_interior(x)), "{x}");
            assert!(close(super::hat_span(x, 0.0, 1.0), super::hat_first(x)), "{x}");
            assert!(close(super::hat_span(x, -1.0, 0.0), super::hat_first(-x)), "{x}");
            assert!(close(super::hat_span(x, -1.0, -0.1) + super::hat_span(x, -0.1, 0.0), super::hat_first(-x)), "{x}");
            assert_eq!(super::hat_span(x, 0.5, 0.5), Complex64::new(0.0, 0.0));
        }
    }

    #[test]
    fn exact_taps_at_an_offset_integrate_the_kernel_against_the_hats_across_the_kink() {
        use super::{lags, Quadrature, Response};
        let track = Case::default().resolve().unwrap().0.track;
        let green = super::TrackGreen::new(&track, 4000.0, 20.0);
        let (v, dt, horizon) = (30.0, 1.0e-4, 0.02);
        let n = lags(dt, horizon);
        // ∫ h(s)·hat_j(s) ds by 8-point Gauss-Legendre on 16 pieces of each half hat, split at
        // the kink s* (behind the load); at the horizon h falls linearly to 0 over one step.
        let gl = [
            (0.1834346424956498, 0.362683783378362),
            (0.525532409916329, 0.3137066458778873),
            (0.7966664774136267, 0.2223810344533745),
            (0.9602898564975363, 0.1012285362903763),
        ];
        let integrate = |f: &dyn Fn(f64) -> f64, a: f64, b: f64| -> f64 {
            let pieces = 16;
            let w = (b - a) / pieces as f64;
            (0..pieces)
                .map(|k| {
                    let (lo, hi) = (a + k as f64 * w, a + (k + 1) as f64 * w);
                    let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                    gl.iter().map(|(x, wt)| wt * half * (f(mid - half * x) + f(mid + half * x))).sum::<f64>()
                })
                .sum()
        };
        for offset in [3.0, -0.5, -0.45, -0.6, -0.61, -0.002, -0.0045] {
            let kink = -offset / v;
            let exact = green.moving_at_offset_with(Quadrature::Corrected, &Response::ALL, v, dt, horizon, offset);
            let kappa = kink / dt;
            let mut lags_checked = vec![0, 1, 2, 50, n - 1, n];
            if offset < 0.0 {
                let k = kappa.floor() as usize;
                lags_checked.extend([k.saturating_sub(1), k, k + 1, k + 2].iter().filter(|&&j| j <= n));
            }
            for (r, k) in Response::ALL.iter().zip(&exact) {
                let taps = k.taps.as_ref().unwrap();
                assert_eq!(taps.len(), n + 2);
                let scale = taps.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                let h = |s: f64| green.response_green(*r, v * s + offset, s);
                let piecewise = |f: &dyn Fn(f64) -> f64, a: f64, b: f64| {
                    if offset < 0.0 && a < kink && kink < b {
                        integrate(f, a, kink) + integrate(f, kink, b)
                    } else {
                        integrate(f, a, b)
                    }
                };
                for &j in &lags_checked {
                    let c = j as f64 * dt;
                    let mut direct = 0.0;
                    if j > 0 {
                        direct += piecewise(&|s| h(s) * (1.0 - (c - s) / dt), c - dt, c);
                    }
                    if j < n {
                        direct += piecewise(&|s| h(s) * (1.0 - (s - c) / dt), c, c + dt);
                    } else {
                        direct += dt * h(c) / 3.0;
                        assert!(
                            (taps[n + 1] - dt * h(c) / 6.0).abs() <= 1e-10 * scale,
                            "{r:?} at {offset} m: the last tap"
                        );
                    }
                    assert!(
                        (taps[j] - direct).abs() <= 1e-10 * scale,
                        "{r:?} at {offset} m (kink at lag {kappa:.3}), lag {j}: {} against {direct}",
                        taps[j]
                    );
                }
            }
        }
    }

    #[test]
    fn the_recurrence_matches_each_terms_own_exponential() {
        let track = Case::default().resolve().unwrap().0.track;
        let green = super::TrackGreen::new(&track, 10_000.0, 10.0);
        let dt = 4e-5;
        for v in [0.5, 15.0, 40.0] {
            let moving = green.moving(v, dt, 0.06);
            assert_eq!(moving.samples.len(), 1501);
            let peak = moving.peak();
            let worst = moving
                .samples
                .iter()
                .enumerate()
                .map(|(j, h)| (h - green.green(v * j as f64 * dt, j as f64 * dt)).abs())
                .fold(0.0_f64, f64::max);
            println!("{v} m/s: max |recurrence − direct| = {:.1e} of the peak", worst / peak);
            assert!(worst < 1e-12 * peak, "{v} m/s: {:e}", worst / peak);
        }
    }

    #[test]
    fn with_or_without_avx2_or_avx512_the_sums_are_bit_identical() {
        let n = 203; // not a multiple of the lanes: the tail too
        let a: Vec<f64> = (0..n).map(|i| 1.9 * (0.01 * i as f64).cos()).collect();
        let b: Vec<f64> = (0..n).map(|i| 0.999 - 1e-4 * i as f64).collect();
        let x0: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let x1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37 + 0.1).sin()).collect();
        let (mut p0, mut p1) = (x0.clone(), x1.clone());
        let plain = super::sum_and_advance_halves::<16>(&mut p0, &mut p1, &a, &b);
        #[cfg(target_arch = "x86_64")]
        {
            // The kernel the engine runs on this machine is the one its features allow, and that
            // kernel is among those checked here.
            let level = crate::simd::level();
            let (avx512, fma) = (level.has_avx512(), level.has_avx2_fma());
            let machine = super::Kernel::detect();
            let expected = if avx512 {
                super::Kernel::Wide
            } else if fma {
                super::Kernel::Fma
            } else {
                super::Kernel::Plain
            };
            assert_eq!(machine, expected, "avx512f {avx512}, avx2+fma {fma}");
            let mut checked = vec![super::Kernel::Plain];
            if fma {
                let (mut q0, mut q1) = (x0.clone(), x1.clone());
                // SAFETY: the CPU supports AVX2 and FMA, checked just above.
                let fma = unsafe { super::sum_and_advance_avx2::<16>(&mut q0, &mut q1, &a, &b) };
                assert_eq!(plain.map(f64::to_bits), fma.map(f64::to_bits));
                assert_eq!((&p0, &p1), (&q0, &q1));
                checked.push(super::Kernel::Fma);
            }
            if avx512 {
                let (mut q0, mut q1) = (x0.clone(), x1.clone());
                // SAFETY: the CPU supports AVX-512F, checked just above.
                let wide = unsafe { super::sum_and_advance_avx512::<16>(&mut q0, &mut q1, &a, &b) };
                assert_eq!(plain.map(f64::to_bits), wide.map(f64::to_bits));
                assert_eq!((&p0, &p1), (&q0, &q1));
                checked.push(super::Kernel::Wide);
            }
            assert!(checked.contains(&machine), "{machine:?} not among {checked:?}");
            // And whole moving Green's functions (passes of 12 or 16 samples, the last segment
            // shorter), by every kernel this CPU has.
            let track = Case::default().resolve().unwrap().0.track;
            let green = super::TrackGreen::new(&track, 10_000.0, 10.0);
            let bits = |kernel| {
                green
                    .sums(kernel, &green.coef[0], &green.steps(15.0, 4e-5, 1.0, green.omega.len(), true), 1500, 4e-5)
                    .samples
                    .iter()
                    .map(|x| x.to_bits())
                    .collect::<Vec<_>>()
            };
            let plain = bits(super::Kernel::Plain);
            if fma {
                assert_eq!(bits(super::Kernel::Fma), plain);
            }
            if avx512 {
                assert_eq!(bits(super::Kernel::Wide), plain);
            }
            // And `moving`, which runs the machine's kernel, gives those same bits.
            let moving: Vec<u64> = green.moving(15.0, 4e-5, 0.06).samples.iter().map(|x| x.to_bits()).collect();
            assert_eq!(moving, plain);
        }
        // And the sums are the sequences' own: x_j summed over the terms, for each j.
        let (mut r0, mut r1) = (x0, x1);
        for (j, s) in plain.iter().enumerate() {
            let direct: f64 = r0.iter().sum();
            assert!((s - direct).abs() <= 1e-12 * r0.iter().map(|x| x.abs()).sum::<f64>(), "sample {j}");
            for i in 0..n {
                let next = a[i] * r1[i] - b[i] * r0[i];
                r0[i] = r1[i];
                r1[i] = next;
            }
        }
    }
}
