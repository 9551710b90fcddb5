//! The rail on discrete sleepers: the exact harmonic receptance of the infinite periodic track, and
//! its moving-contact Green's functions: the physics of `support = "discrete"`, which the solver's
//! time-variant convolution ([`crate::solver::track_discrete`]) builds on.
//!
//! The module by job: the free rail between sleepers (`rail`), the Floquet solve over a bay and the
//! periodic response (`floquet`), the kernels' tabulation over frequencies, positions and lags
//! (`tabulation`), its SIMD sums (`kernels`), and the quadrature of the inverse transform near the
//! pinned-pinned edges (`quadrature`). Measured costs are in `docs/performance-kernels.md`.
//!
//! # The model
//!
//! A rail rests on one sleeper every d metres, at x_j = offset + j·d for every integer j: an Euler
//! beam (EI, mr, the paper's) or a Timoshenko beam (also κGA with A = mr/ρ, and ρI; see [`Rail`]).
//! Each sleeper is one mass ms·d on a pad (kr·d, cr·d) under the rail and on ballast (kb·d, cb·d) to
//! ground, and the rail has no other support. So the per-metre parameters of [`Track`] keep their
//! meaning, and the sleeper's dynamic stiffness under the rail is K_s(ω) = d·k_f(ω), with k_f the
//! continuous foundation's ([`Track::foundation_stiffness`]).
//!
//! # The route: transfer matrices over a bay, with Floquet decay
//!
//! The state y = (w, θ·a, M·a²/EI, Q·a³/EI) (deflection, slope, bending moment M = −EI w'' and shear
//! Q = M', made dimensionless by a length a: the bay d at low frequency, the wave's 1/β when βd > 1,
//! so that no component outweighs the others) is carried along the free rail between sleepers by the
//! field transfer matrix T(ℓ) (ℓ the length in bays), and across a sleeper by the point matrix P,
//! which adds K_s·w to Q (a unit load adds −1 to Q). One bay is C = P·T(1). C is symplectic, so its
//! four Floquet multipliers come in pairs μ, 1/μ and follow from two quadratics in closed form
//! (t = μ + 1/μ). With any damping in the pads or the ballast, two have |μ| < 1 (the waves that decay
//! to the right, one bay at a time) and two |μ| > 1 (decaying to the left). The right-decaying
//! subspace is the range of (C − μ₃)(C − μ₄) (μ₃, μ₄ the growing multipliers); the left-decaying one
//! is its mirror image about a sleeper ((w, θ, M, Q)(x) → (w, −θ, M, −Q)(−x)), which keeps every
//! digit where the growing evanescent wave would swamp a direct computation. The response to a unit
//! force at ξ in the bay [x_j, x_j + d) is then a 4 × 4 linear solve: the state right of sleeper j+1
//! must lie in the right-decaying subspace, and the state right of sleeper j in the left-decaying
//! one. Beyond the load's bay the states are those subspaces' own powers of C (a 2 × 2 matrix each,
//! which has only decaying eigenvalues, so the powers are stable): every sleeper to infinity is in,
//! and nothing is truncated.
//!
//! Why this route rather than Heckl's (the free rail's Green's function with the sleeper reactions
//! solved as an infinite Toeplitz system, whose lattice sums are geometric): the free Euler rail's
//! Green's function is −(e^(−β|x|) + i·e^(−iβ|x|))/(4EIβ³), with β⁴ = mr·ω²/EI. It does not exist at
//! ω = 0, and near it the reactions cancel terms of order 1/β³ against each other, so the static
//! state and the low frequencies, which set the impact force, would lose their digits. The transfer
//! matrix is built from the rail's fundamental solutions c_k(ℓ) = Σₙ b⁴ⁿ ℓ⁴ⁿ⁺ᵏ/(4n+k)! (b = βd), which
//! are entire in ω: the same code is exact at ω = 0, through the pinned-pinned resonance and up to
//! 10 kHz (b ≈ 8 at d = 0.6 m: the multipliers span e^(±8)). Heckl's route, truncated to 601
//! sleepers, is kept as an independent check in the tests (it agrees within 3·10⁻¹³).
//!
//! The only rail-specific part is `FreeRail`: the field transfer matrix of the free rail over a
//! length, for this state. The Timoshenko rail gives its own, with θ the cross-section's rotation,
//! M = −EI θ' and Q the shear resultant κGA(w' − θ): the first-order system w' = θ + Q/κGA,
//! θ' = −M/EI, M' = Q + ρIω²θ, Q' = −mr·ω²·w, whose transfer matrix is its matrix exponential
//! (entire in ω too; for the Euler rail, κGA → ∞ and ρI = 0, it equals the fundamental solutions'
//! matrix within 1.3·10⁻¹⁴). The sleepers, the Floquet solve, the mirror (θ and Q are odd) and the
//! outputs are the same code.
//!
//! # What bounds the error
//!
//! Rounding in C grows with the evanescent wave across a bay, e^(κd) (κ its decay rate per metre;
//! Euler: κ = β): the decaying subspace is found to about ε·e^(1.6κd). Measured against the
//! independent solver's exact periodic beam (`checks.csv`, 10 digits, d = 0.6 m): within 1.4·10⁻¹⁰
//! for the static deflection, moment and sleeper forces and 4.2·10⁻¹⁰ for the receptance at 0-2 kHz
//! (Timoshenko 2.6·10⁻¹⁰ and 1.7·10⁻¹⁰); reciprocity G(x, ξ) = G(ξ, x) within 10⁻¹³ of the point
//! receptance up to 1.3 kHz and 4·10⁻¹⁰ at 10 kHz. So the method holds while the evanescent wave's
//! growth across a bay, at every frequency of the transform, stays at most [`MAX_BAY_GROWTH`]
//! nepers ([`max_spacing_m`]): there reciprocity holds to 10⁻⁵, and past about 18.7 nepers the
//! split into decaying and growing waves itself fails. For the default track up to 10 kHz that is
//! d ≤ 1.03 m (Euler) and d ≤ 3.03 m (Timoshenko, whose evanescent wave decays at most 4.95/m, at
//! 2.6 kHz, and not at all above its cut-off).
//!
//! # The pinned-pinned resonance
//!
//! At f_pp = (π/d)²·sqrt(EI/mr)/(2π) (1285.3 Hz for the defaults, Euler; 1005.5 Hz Timoshenko), and
//! at every frequency of the free rail with wave number nπ/d, the rail has a mode with a node at
//! every sleeper: the sleepers do not move, so no damping acts on it, and f_pp is the edge of a pass
//! band with two multipliers at exactly ±1. There the receptance between sleepers is unbounded (a
//! band edge of an undamped wave: it grows as |f − f_pp|^(−1/2)), while above a sleeper it stays
//! finite (with a √|f − f_pp| cusp). On any frequency grid that misses f_pp it is finite and exact;
//! at f_pp itself to rounding the linear solve is singular.
//!
//! # The moving-contact Green's function
//!
//! On a periodic track the response at the moving contact depends on where in the bay the force
//! acted: h(s; ξ) = g(ξ + Vs, ξ, s), for a unit impulse at ξ observed s later at the contact.
//! [`DiscreteTrack::moving_green`] tabulates it over lags 0..T for a set of load positions, by the
//! trapezoidal inverse Fourier transform on 0..f_max at df, as [`crate::track::TrackGreen`] does for
//! the continuous track, with or without a correction at the pinned-pinned edges (below). At
//! d = 0.05 m it is the continuous track's h within 3·10⁻⁶ of the peak; at rest its integral over
//! one period 1/df is G(ξ, ξ, 0) to rounding. [`DiscreteTrack::moving_contact_green`] does the same
//! for the bending moment at the contact (at d = 0.05 m within 1.3·10⁻³ of the continuous track's
//! moment kernel, and falling as d²: the sleepers' reactions kink the moment), and
//! [`DiscreteTrack::sleeper_force_green`] tabulates each nearby sleeper's rail-seat and ballast
//! force after an impulse at ξ (which does not depend on the speed). At rest, over one period, each
//! integrates to its static value to rounding, and the sleepers' forces together to the load.
//!
//! - The sums. One Floquet solve per frequency, one 4 × 4 solve per frequency and position, then,
//!   along each stretch of free rail that the lags cross (after the load in its bay, then bay by
//!   bay), the free rail's four waves (y = Σ_w c_w·e^(k_w·ℓ)·v_w, from the rail's own dispersion
//!   relation). At lag k the field at the contact is Σ_w a_w·z_wᵏ, z_w = e^(k_w·VΔt/d), so with the
//!   transform's e^(±iωΔt) folded into each ratio a lag costs four complex products per frequency
//!   and position, and the causal form's e^(−iωs) half shares the waves' amplitudes with the e^(iωs)
//!   one. The count frequencies × positions × lags bounds the cost. The positions are per bay only
//!   (h is periodic in ξ).
//! - The digits of the waves. Each stretch restarts from exact states at both of its ends: the
//!   decaying and travelling waves' amplitudes from the state at its start, the growing ones' from
//!   the state at its end (left of the next sleeper, from the Floquet solve), so nothing is carried
//!   across a sleeper, and no wave is carried against its decay. At 9 965 Hz, across the load's bay,
//!   the field is within 10⁻¹¹ of Heckl's route at the bay's end. The waves merge at ω = 0 (the
//!   condition of their eigenvector matrix grows as 4/(βd)³) and two of a Timoshenko rail's at its
//!   cut-off; above a condition of 10³ the state is carried by the free rail's T(VΔt) instead. The
//!   kernels by the two routes agree within 1.3·10⁻¹¹ of their peaks on the solver's grid.
//! - The frequency step. Between sleepers the pinned-pinned edges make the trapezoidal rule in
//!   frequency converge slowly and erratically (as about sqrt(df); the error depends on where f_pp
//!   falls between grid points: halving df from 10 Hz changes h at midspan by 1.7% of its peak).
//!   [`FrequencyRule::EdgeCorrected`] removes this: near an edge G ≈ A∓/sqrt|f − f_e|, and the part
//!   of that term's integral which the trapezoidal rule misses is added in closed form (Fresnel
//!   integrals), with A∓ from the receptance at f_e ∓ ε (Richardson's rule on ε and 4ε). What is
//!   left has a √|f − f_e| cusp only: halving df from 10 Hz then moves h between sleepers by
//!   1.5-1.9·10⁻⁴ (Euler) and 3.0-4.6·10⁻⁴ (Timoshenko) of its peak. A solver should use it (or df
//!   well below 0.1 Hz).
//! - The horizon. The same undamped edge wave decays slowly at the load: over the last tenth of the
//!   default 60 ms, |h| between sleepers is still 0.4-0.9% of its peak (0.001% on the continuous
//!   track).

mod floquet;
mod kernels;
mod quadrature;
mod rail;
mod tabulation;
#[cfg(test)]
mod tests;

use super::{Quadrature, Rail, Sleepers, Support, Track};
use crate::{Error, Result};
use floquet::Bays;
use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};
use num_complex::Complex64;
pub use rail::{max_spacing_m, spacing_error, MAX_BAY_GROWTH};

type Mat4 = Matrix4<Complex64>;
type Vec4 = Vector4<Complex64>;
type Mat2 = Matrix2<Complex64>;
type Vec2 = Vector2<Complex64>;

/// The track on discrete sleepers: a [`Track`]'s per-metre parameters, the rail's model, the sleeper
/// spacing d and the offset of the sleepers (at x_j = offset + j·d).
///
/// Invariant: d is finite and above 0, the offset in [0, d), the track valid as [`Track`] says, and a
/// Timoshenko section's constants finite and above 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteTrack {
    track: Track,
    sleeper_spacing_m: f64,
    sleeper_offset_m: f64,
    /// What the tabulated kernels hold: their samples ([`Quadrature::Product`], the default) or
    /// the samples whose product rule gives the exact taps ([`Quadrature::Corrected`]).
    quadrature: Quadrature,
}

/// The response of the periodic track to a unit harmonic force at one position and one frequency:
/// the rail's displacement and bending moment anywhere, and every sleeper's forces.
///
/// All values are complex amplitudes per newton of force, with time dependence e^(iωt).
#[derive(Debug, Clone)]
pub struct PeriodicResponse {
    bays: Bays,
    /// The sleeper behind the load: the load is in [x_j, x_j + d).
    load_sleeper: i64,
    /// The load's position in its bay, in bays: [0, 1).
    load_in_bay: f64,
    /// The state just right of sleeper j (the load's), in the left-decaying subspace's coordinates.
    left: Vec2,
    /// The state just right of sleeper j + 1, in the right-decaying subspace's coordinates.
    right: Vec2,
    /// The state just right of the load.
    after_load: Vec4,
}

/// Moving-contact Green's functions on the discrete track, one per load position:
/// h(s; ξ) = g(ξ + V·s, ξ, s), sampled at s = kΔt for k = 0..=N with NΔt = T, the horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct BayMovingGreen {
    /// V (m/s).
    pub speed_m_s: f64,
    /// Δt (s).
    pub dt_s: f64,
    /// The load positions ξ (m), as given.
    pub load_positions_m: Vec<f64>,
    /// h(kΔt; ξ) (m/(N·s)), one row per load position, k = 0..=N.
    pub samples: Vec<Vec<f64>>,
}

impl DiscreteTrack {
    /// The track `track` on sleepers every `sleeper_spacing_m`, at `sleeper_offset_m` + j·spacing.
    ///
    /// Errors name `sleeper_spacing_m` (not finite and above 0) or `sleeper_offset_m` (not in
    /// [0, spacing)).
    pub fn new(track: Track, sleeper_spacing_m: f64, sleeper_offset_m: f64) -> Result<DiscreteTrack> {
        if !(sleeper_spacing_m.is_finite() && sleeper_spacing_m > 0.0) {
            return Err(Error::invalid("sleeper_spacing_m", sleeper_spacing_m, "a finite spacing above 0 m"));
        }
        if !(sleeper_offset_m.is_finite() && sleeper_offset_m >= 0.0 && sleeper_offset_m < sleeper_spacing_m) {
            return Err(Error::invalid(
                "sleeper_offset_m",
                sleeper_offset_m,
                format!("from 0 m up to, not including, the sleeper spacing {sleeper_spacing_m} m"),
            ));
        }
        let support = Support::Discrete(Sleepers { sleeper_spacing_m, sleeper_offset_m });
        let quadrature = Quadrature::Product;
        Ok(DiscreteTrack { track: Track { support, ..track }, sleeper_spacing_m, sleeper_offset_m, quadrature })
    }

    /// The same track whose tabulated kernels ([`DiscreteTrack::moving_green`] and the rest, and
    /// [`DiscreteTrack::sleeper_force_green`]) are made for `quadrature`: with
    /// [`Quadrature::Product`] (the default) they are the kernels' samples h(kΔt), with
    /// [`Quadrature::Corrected`] the samples K_k whose product rule Δt(K_{k−1} + 4K_k + K_{k+1})/6
    /// is the exact tap a_k = ∫ h(s)·Λ(s/Δt − k) ds of the band-limited kernel against the force's
    /// hat Λ (and Δt(2K_0 + K_1)/6 its half hat at lag 0): each frequency of the transform is
    /// weighted by [`hat_weight`], so every sum that takes the product rule of the samples takes
    /// the exact taps, unchanged.
    pub fn with_quadrature(self, quadrature: Quadrature) -> DiscreteTrack {
        DiscreteTrack { quadrature, ..self }
    }

    /// The quadrature its kernels are tabulated for ([`DiscreteTrack::with_quadrature`]).
    pub fn quadrature(&self) -> Quadrature {
        self.quadrature
    }

    /// The weight of angular frequency `omega` in the tabulation at step `dt_s`: 1 for the
    /// product rule, [`hat_weight`] of ωΔt for the corrected quadrature.
    pub(super) fn tap_weight(&self, omega: f64, dt_s: f64) -> f64 {
        match self.quadrature {
            Quadrature::Product => 1.0,
            Quadrature::Corrected => hat_weight(omega * dt_s),
        }
    }

    /// The same track with the rail `rail` (the default is `track`'s).
    ///
    /// Errors name the Timoshenko constant that is not finite and above 0.
    pub fn with_rail(self, rail: Rail) -> Result<DiscreteTrack> {
        if let Rail::Timoshenko(t) = rail {
            for (field, v) in [
                ("rail_shear_modulus_pa", t.rail_shear_modulus_pa),
                ("rail_shear_coefficient", t.rail_shear_coefficient),
                ("rail_density_kg_m3", t.rail_density_kg_m3),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(Error::invalid(field, v, "a finite value above 0"));
                }
            }
        }
        Ok(DiscreteTrack { track: Track { rail, ..self.track }, ..self })
    }

    /// The rail's model.
    pub fn rail(&self) -> Rail {
        self.track.rail
    }

    /// The per-metre track parameters.
    pub fn track(&self) -> &Track {
        &self.track
    }

    /// d (m).
    pub fn sleeper_spacing_m(&self) -> f64 {
        self.sleeper_spacing_m
    }

    /// The offset of sleeper 0 (m).
    pub fn sleeper_offset_m(&self) -> f64 {
        self.sleeper_offset_m
    }

    /// x_j = offset + j·d (m).
    pub fn sleeper_position_m(&self, j: i64) -> f64 {
        self.sleeper_offset_m + j as f64 * self.sleeper_spacing_m
    }

    /// The sleeper behind `x_m` and the position in its bay, in bays: x = x_j + ℓ·d, ℓ ∈ [0, 1).
    fn bay_of(&self, x_m: f64) -> (i64, f64) {
        let d = self.sleeper_spacing_m;
        let mut j = ((x_m - self.sleeper_offset_m) / d).floor() as i64;
        let mut l = (x_m - self.sleeper_position_m(j)) / d;
        if l >= 1.0 {
            j += 1;
            l -= 1.0;
        }
        (j, l.max(0.0))
    }

    /// One sleeper's dynamic stiffness under the rail at ω (N/m): its pad in series with its mass on
    /// its ballast, d·k_f(ω).
    pub fn sleeper_stiffness(&self, omega: f64) -> Complex64 {
        self.sleeper_spacing_m * self.track.foundation_stiffness(omega)
    }

    /// The pad-per-sleeper (kr·d + iω·cr·d) and the ballast-and-mass (kb·d − ms·d·ω² + iω·cb·d)
    /// dynamic stiffnesses (N/m).
    fn sleeper_layers(&self, omega: f64) -> (Complex64, Complex64) {
        let (t, d) = (&self.track, self.sleeper_spacing_m);
        let pad = Complex64::new(t.pad_stiffness_n_m2, omega * t.pad_damping_n_s_m2) * d;
        let below = Complex64::new(
            t.ballast_stiffness_n_m2 - t.sleeper_mass_kg_m * omega * omega,
            omega * t.ballast_damping_n_s_m2,
        ) * d;
        (pad, below)
    }

    /// The response to a unit harmonic force at `load_position_m` at angular frequency `omega`
    /// (rad/s, 0 or above). At a pinned-pinned frequency itself (to rounding; see
    /// [`DiscreteTrack::pinned_pinned_frequencies_hz`]) the response between sleepers is unbounded, and
    /// its values are not finite. On a bay longer than [`DiscreteTrack::max_spacing_m`] at ω the
    /// values lose their digits, and may not be finite either (the tabulations refuse such a bay).
    pub fn response(&self, load_position_m: f64, omega: f64) -> PeriodicResponse {
        Bays::new(self, omega).load(load_position_m)
    }

    /// G(x, ξ, ω) (m/N): the rail's harmonic displacement at `x_m` for a unit harmonic force at
    /// `load_position_m`, at angular frequency `omega` (rad/s).
    ///
    /// ```
    /// use wheelflat_core::track::discrete::DiscreteTrack;
    /// let track = *wheelflat_core::Case::default().resolve().unwrap().0.track();
    /// let discrete = DiscreteTrack::new(track, 0.6, 0.0).unwrap();
    /// // Statically, 100 kN above a sleeper deflects the rail 0.532425 mm (the reference's exact value).
    /// let w = 1e5 * discrete.receptance(0.0, 0.0, 0.0).re;
    /// assert!((w / 0.5324248493e-3 - 1.0).abs() < 1e-9);
    /// ```
    pub fn receptance(&self, x_m: f64, load_position_m: f64, omega: f64) -> Complex64 {
        self.response(load_position_m, omega).displacement(x_m)
    }

    /// The frequencies (Hz) of the free rail's modes with wave number nπ/d, n = 1, 2, …, up to
    /// `max_frequency_hz`: the pinned-pinned modes, with a node at every sleeper, where the
    /// receptance between sleepers has its undamped band edges (|f − f_pp|^(−1/2)). Euler:
    /// n²·(π/d)²·sqrt(EI/mr)/2π. Timoshenko: both roots in ω² of
    /// (mr·ω² − κGA·k²)(ρI·ω² − EI·k² − κGA) = (κGA·k)², k = nπ/d. Ascending.
    pub fn pinned_pinned_frequencies_hz(&self, max_frequency_hz: f64) -> Vec<f64> {
        let (t, d) = (&self.track, self.sleeper_spacing_m);
        let (ei, mr) = (t.bending_stiffness(), t.rail_mass_kg_m);
        let mut out = Vec::new();
        for n in 1.. {
            let k = n as f64 * std::f64::consts::PI / d;
            let omegas_squared = match self.track.rail {
                Rail::Euler => vec![ei * k.powi(4) / mr],
                Rail::Timoshenko(s) => {
                    let kga = s.rail_shear_coefficient * s.rail_shear_modulus_pa * mr / s.rail_density_kg_m3;
                    let rho_i = s.rail_density_kg_m3 * t.rail_second_moment_m4;
                    let (a, b) = (mr * rho_i, -(mr * (ei * k * k + kga) + kga * k * k * rho_i));
                    let c = kga * k * k * (ei * k * k + kga) - (kga * k).powi(2);
                    let root = (b * b - 4.0 * a * c).sqrt();
                    // The lower root without cancellation: c/(a·upper).
                    let upper = (-b + root) / (2.0 * a);
                    vec![c / (a * upper), upper]
                }
            };
            let f: Vec<f64> = omegas_squared.iter().map(|w2| w2.sqrt() / (2.0 * std::f64::consts::PI)).collect();
            if f[0] > max_frequency_hz {
                break;
            }
            out.extend(f.into_iter().filter(|&f| f <= max_frequency_hz));
        }
        out.sort_by(f64::total_cmp);
        out
    }
}

/// The sleepers' force Green's functions for loads in a bay ([`DiscreteTrack::sleeper_force_green`]),
/// sampled at s = kΔt, k = 0..=N with NΔt = T.
#[derive(Debug, Clone, PartialEq)]
pub struct SleeperForceGreen {
    /// Δt (s).
    pub dt_s: f64,
    /// The load positions ξ (m), as given.
    pub load_positions_m: Vec<f64>,
    /// The sleepers, numbered from the one behind each load (0), as given.
    pub sleepers: Vec<i64>,
    /// The rail-seat (pad) force (N/(N·s)), compression positive: `[position][sleeper][lag]`.
    pub rail_seat: Vec<Vec<Vec<f64>>>,
    /// The ballast force under the sleeper (N/(N·s)), compression positive: `[position][sleeper][lag]`.
    pub ballast: Vec<Vec<Vec<f64>>>,
}

/// The checks of a tabulation's inputs; errors name the field.
fn check_grid(speed_m_s: f64, dt_s: f64, horizon_s: f64, grid: &FrequencyGrid) -> Result<()> {
    let (max_frequency_hz, frequency_step_hz) = (grid.max_frequency_hz, grid.frequency_step_hz);
    if !(speed_m_s.is_finite() && speed_m_s >= 0.0) {
        return Err(Error::invalid("speed_m_s", speed_m_s, "a finite speed, 0 m/s or above"));
    }
    for (field, v) in [
        ("time_step_s", dt_s),
        ("green_horizon_s", horizon_s),
        ("green_max_frequency_hz", max_frequency_hz),
        ("green_frequency_step_hz", frequency_step_hz),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::invalid(field, v, "a finite value above 0"));
        }
    }
    if dt_s > horizon_s {
        return Err(Error::invalid("time_step_s", dt_s, format!("at most the horizon {horizon_s} s")));
    }
    if frequency_step_hz > max_frequency_hz {
        return Err(Error::invalid(
            "green_frequency_step_hz",
            frequency_step_hz,
            format!("at most f_max = {max_frequency_hz} Hz"),
        ));
    }
    Ok(())
}

/// What a moving-contact Green's function observes at the contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactQuantity {
    /// The rail's displacement (m).
    Displacement,
    /// The rail's bending moment (N·m), sagging positive.
    BendingMoment,
}

/// The frequency grid of an inverse Fourier transform: 0, df, …, f_max (Hz), and its rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyGrid {
    /// f_max (Hz).
    pub max_frequency_hz: f64,
    /// df (Hz).
    pub frequency_step_hz: f64,
    /// How the grid's values are summed.
    pub rule: FrequencyRule,
}

/// How the inverse Fourier transform is summed on its grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrequencyRule {
    /// The trapezoidal rule, as the continuous track's [`crate::track::TrackGreen`].
    Trapezoid,
    /// The trapezoidal rule plus, at each pinned-pinned frequency below f_max, the part of the
    /// integral of the edge's A∓/sqrt|f − f_e| that the trapezoidal rule misses, in closed form
    /// (Fresnel integrals), with A∓ taken from the receptance at f_e ∓ ε. What is left is the
    /// trapezoidal rule's error on a function with a √|f − f_e| cusp: O(df^(3/2)) instead of O(df^(1/2)).
    EdgeCorrected,
}

/// The weight W(θ), θ = ωΔt, that turns a kernel's transform into samples whose product rule gives
/// its exact taps: the hat's transform over the product rule's, W = sinc²(θ/2)·3/(2 + cos θ) =
/// 6(1 − cos θ)/(θ²(2 + cos θ)).
///
/// Why: a frequency's carrier e^{iωs} has the exact tap Δt·sinc²(θ/2)·e^{iθk} against the hat
/// at lag k, and the product rule of its samples Δt·(2 + cos θ)/3·e^{iθk}; so samples weighted by
/// W give the exact taps at every lag k ≥ 1. At lag 0 the product rule's half hat Δt(2K_0 + K_1)/6
/// is half its full hat of a kernel even in s, and the causal form is (twice the even part), so it
/// is the half hat's exact tap of the causal kernel. The moving contact's kernel also changes
/// with s through the receiver's position ξ + V·s, which W leaves out: the error is the Doppler
/// shift's, of order (V/c)·θ² on the waves of phase speed c (c ≥ 10²·V at the band's top).
/// W rises from 1 (1 + θ²/12 + θ⁴/360 near 0, summed so below θ = 10⁻²) to 12/π² ≈ 1.22 at the
/// Nyquist frequency θ = π.
pub fn hat_weight(theta: f64) -> f64 {
    if theta.abs() < 1e-2 {
        let t2 = theta * theta;
        return 1.0 + t2 / 12.0 + t2 * t2 / 360.0;
    }
    6.0 * (1.0 - theta.cos()) / (theta * theta * (2.0 + theta.cos()))
}
