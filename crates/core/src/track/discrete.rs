//! The rail on discrete sleepers (issue 14): the exact harmonic receptance of the infinite periodic
//! track, and its moving-contact Green's functions: the physics of `support = "discrete"`, which
//! the solver's time-variant convolution ([`crate::solver::track_discrete`]) builds on.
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
//! Accuracy, measured (`tests/discrete.rs`): the independent solver's exact periodic beam
//! (`checks.csv`, 10 digits) within 1.4·10⁻¹⁰ for the static deflection, moment and sleeper forces
//! and 4.2·10⁻¹⁰ for the receptance at 0-2 kHz; reciprocity G(x, ξ) = G(ξ, x) within 10⁻¹³ of the point
//! receptance up to 1.3 kHz, 3·10⁻¹³ at 3 kHz and 4·10⁻¹⁰ at 10 kHz (the evanescent wave grows 3 600
//! times across a bay there, and so does any rounding in its direction).
//!
//! The only rail-specific part is `FreeRail`: the field transfer matrix of the free rail over a
//! length, for this state. The Timoshenko rail (issue 13) gives its own, with θ the cross-section's
//! rotation, M = −EI θ' and Q the shear resultant κGA(w' − θ): the first-order system
//! w' = θ + Q/κGA, θ' = −M/EI, M' = Q + ρIω²θ, Q' = −mr·ω²·w, whose transfer matrix is its matrix
//! exponential (entire in ω too; for the Euler rail, κGA → ∞ and ρI = 0, it equals the fundamental
//! solutions' matrix within 1.3·10⁻¹⁴). The sleepers, the Floquet solve, the mirror (θ and Q are odd)
//! and the outputs are the same code. It matches the reference's exact periodic Timoshenko beam
//! within 2.6·10⁻¹⁰ (static state) and 1.7·10⁻¹⁰ (receptance, 0-2 kHz), its midspan peak is at its
//! pinned-pinned frequency 1 005.53 Hz, and its static deflection tends to the continuous
//! Timoshenko track's (as d², not d⁴: the shear kink under the load).
//!
//! # The pinned-pinned resonance
//!
//! At f_pp = (π/d)²·sqrt(EI/mr)/(2π) (1285.3 Hz for the defaults, Euler; 1005.5 Hz Timoshenko), and
//! at every frequency of the free rail with wave number nπ/d (4·f_pp = 5141 Hz is also below f_max
//! for Euler), the rail has a mode with a node at every sleeper: the sleepers do not move, so no
//! damping acts on it, and f_pp is the edge of a pass band with two multipliers at exactly ±1.
//! There the receptance between sleepers is unbounded (a band edge of an undamped wave: it grows as
//! |f − f_pp|^(−1/2)), while above a sleeper it stays finite (with a √|f − f_pp| cusp). On any
//! frequency grid that misses f_pp it is finite and exact; at f_pp itself to rounding the linear
//! solve is singular. The independent FE's ratio |G_mid|/|G_above| = 11.6 "at f_pp" is that of its
//! finite mesh; here it is 28.2 at 1285 Hz (0.33 Hz from the edge) and 10.6 at 1289 Hz.
//!
//! # The moving-contact Green's function
//!
//! On a periodic track the response at the moving contact depends on where in the bay the force
//! acted: h(s; ξ) = g(ξ + Vs, ξ, s), for a unit impulse at ξ observed s later at the contact.
//! [`DiscreteTrack::moving_green`] tabulates it over lags 0..T for a set of load positions, by the
//! trapezoidal inverse Fourier transform on 0..f_max at df, as [`super::TrackGreen`] does for the
//! continuous track, with or without a correction at the pinned-pinned edges (below). At
//! d = 0.05 m it is the continuous track's h within 3·10⁻⁶ of the peak; at rest
//! its integral over one period 1/df is G(ξ, ξ, 0) to rounding.
//! [`DiscreteTrack::moving_contact_green`] does the same for the bending moment at the contact (at
//! d = 0.05 m within 1.3·10⁻³ of the continuous track's moment kernel, and falling as d²: the
//! sleepers' reactions kink the moment), and [`DiscreteTrack::sleeper_force_green`] tabulates each
//! nearby sleeper's rail-seat and ballast force after an impulse at ξ (which does not depend on the
//! speed). At rest, over one period, each integrates to its static value to rounding, and the
//! sleepers' forces together to the load.
//!
//! What it implies for a solver, measured on the bench machine (2 cores shared with other jobs, load
//! average 5-6, so the times are pessimistic):
//! - Cost. One Floquet solve per frequency, one 4 × 4 solve per frequency and position, then, along
//!   each stretch of free rail that the lags cross (after the load in its bay, then bay by bay), the
//!   free rail's four waves (`Waves`: y = Σ_w c_w·e^(k_w·ℓ)·v_w, from the rail's own dispersion
//!   relation, Euler or Timoshenko). At lag k the field at the contact is Σ_w a_w·z_wᵏ, z_w =
//!   e^(k_w·VΔt/d), so with the transform's e^(±iωΔt) folded into each ratio a lag costs four
//!   complex products per frequency and position (`add_waves`: four chains of lags in AVX2/FMA
//!   lanes, the same bits without FMA), and the causal form's e^(−iωs) half shares the waves'
//!   amplitudes with the e^(iωs) one. Measured: about 1.3 ns per (frequency, position, lag) in the
//!   sums, 0.25-0.3 s per quantity and speed on the solver's grid (24 positions × 2 001 frequencies
//!   × 1 627 lags: 1 501 and the causal mirror's 126), against 2.2-3 s when the 4 × 4 state was
//!   carried from lag to lag by the free rail's T(VΔt) (45-53 ns per (frequency, position, lag)).
//!   The count frequencies × positions × lags stays, and bounds it: 24 times the continuous track's
//!   for 24 positions, per speed. The sleepers' force kernels do not depend on the speed; their sums
//!   (rows × frequencies × lags, 480 × 1 001 × 1 627) run in blocks of frequencies over the lags,
//!   0.25-0.35 s. The positions are per bay only (h is periodic in ξ), so the table is
//!   24 × 1 501 samples per speed. The literal method then convolves with h interpolated between the
//!   tabulated positions (a time-variant convolution); the fast method needs a fit across
//!   positions, e.g. shared exponents.
//! - The digits of the waves. Each stretch restarts from exact states at both of its ends: the
//!   decaying and travelling waves' amplitudes from the state at its start, the growing ones' from
//!   the state at its end (left of the next sleeper, from the Floquet solve), so nothing is carried
//!   across a sleeper, and no wave is carried against its decay (the evanescent one grows e^8.7
//!   across a bay at 10 kHz; carried from the load, the state's rounding grows with it). At
//!   9 965 Hz, across the load's bay, the field is within 10⁻¹¹ of Heckl's route at the bay's end,
//!   where the carried state was 4.7·10⁻⁹ off. The waves merge at ω = 0 (the condition of their
//!   eigenvector matrix grows as 4/(βd)³: 138 at 5 Hz) and two of a Timoshenko rail's at its
//!   cut-off (87 on the 5 Hz grid, at 5 675 Hz); above a condition of 10³ (only ω = 0 on the solver's
//!   grids) the state is carried by T(VΔt) as before. The kernels by the two routes agree within
//!   1.8·10⁻¹² of their peaks on 3 positions (Euler moment, 40 m/s), 1.3·10⁻¹¹ on the solver's 24
//!   positions at 15 m/s (Euler; Timoshenko 2·10⁻¹⁴): the carried state's own error at the top of
//!   the band.
//! - The frequency step. Between sleepers the pinned-pinned edges make the trapezoidal rule in
//!   frequency converge slowly and erratically (the error depends on where f_pp falls between grid
//!   points): halving df from 10 to 5, 2.5, 1.25 and 0.625 Hz changes h at midspan by 1.7%, 0.80%,
//!   0.40% and 0.23% of its peak (at lags of 0.1-0.5 ms; Timoshenko 2.0% for the first halving),
//!   against 4·10⁻⁵ above a sleeper and 2·10⁻⁵ on the continuous track; at df = 10 Hz the peak of h
//!   at midspan is 0.47% low. [`FrequencyRule::EdgeCorrected`] removes this: near an edge G ≈
//!   A∓/sqrt|f − f_e|, and the part of that term's integral which the trapezoidal rule misses is
//!   added in closed form (Fresnel integrals), with A∓ from the receptance at f_e ∓ ε (Richardson's
//!   rule on ε and 4ε). What is left has a √|f − f_e| cusp only. Halving df from 10 Hz then moves h
//!   between sleepers by 1.5-1.9·10⁻⁴ (Euler) and 3.0-4.6·10⁻⁴ (Timoshenko, 7 edges below 10 kHz)
//!   of its peak, and df = 10 Hz is within 1.8·10⁻⁴ of df = 1.25 Hz. The plain trapezoidal rule
//!   creeps towards the same limit as about sqrt(df) (up to 2 kHz, midspan: 5.8·10⁻³ off at 10 Hz,
//!   4.3·10⁻⁴ at 0.05 Hz). It costs 4 receptance evaluations per edge and position and
//!   O(frequencies × lags) per edge, under 40% more than the trapezoidal rule for 3 positions with 7
//!   edges, and less for more positions. A solver should use it (or df well below 0.1 Hz).
//! - The horizon. The same undamped edge wave decays slowly at the load: over the last tenth of the
//!   default 60 ms, |h| between sleepers is still 0.4-0.9% of its peak (0.001% on the continuous
//!   track), so the "1% tail" check of the continuous track is nearly reached.

use super::{Rail, Sleepers, Support, Timoshenko, Track};
use crate::{Error, Result};
use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};
use num_complex::Complex64;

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
        Ok(DiscreteTrack { track: Track { support, ..track }, sleeper_spacing_m, sleeper_offset_m })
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
    /// its values are not finite.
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

    /// The moving-contact Green's functions h(s; ξ) = g(ξ + V·s, ξ, s) for each of
    /// `load_positions_m`, at `speed_m_s` (0 or above), sampled every `dt_s` up to `horizon_s`, by
    /// the inverse Fourier transform on 0, df, …, f_max (Hz) that `grid` states: the trapezoidal rule,
    /// as [`super::TrackGreen`] does for the continuous track, g = 2·Re Σₘ wₘ·G(x, ξ, ωₘ)·e^(iωₘt),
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
    /// [`super::TrackGreen::moving_responses`] does on the continuous track: the true kernel is
    /// causal, so it is twice the even part of its spectrum's transform,
    /// h = (1/π)Re∫G(ξ + Vs, ξ, ω)(e^(iωs) + e^(−iωs))dω over 0 ≤ ω ≤ 2πf_max, whose truncation keeps
    /// the static value where the plain transform smears half of the sharp peak at lag 0 before it.
    /// The e^(−iωs) half is 0 for s > 0 but for the truncation's ringing, so it is summed over the
    /// first [`super::green::CAUSAL_SPAN_S`] only. The edge correction applies to both halves (the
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
    /// displacement and the moment together, 1.4-1.8 times the time of one (measured).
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
        let span = super::green::CAUSAL_SPAN_S.min(horizon_s).max(dt_s);
        self.contact_green_sums(
            quantities,
            speed_m_s,
            dt_s,
            horizon_s,
            Some(span),
            grid,
            load_positions_m,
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
    fn contact_green_sums(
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
        check_grid(speed_m_s, dt_s, horizon_s, grid)?;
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
            match bays.rail.waves().filter(|_| route == Route::Waves) {
                Some(waves) => {
                    // Each wave's ratio from lag to lag, e^{k_w·Δx/d ± iωΔt}, and its fourth power.
                    let ratios: Vec<(f64, usize, [Complex64; 4], [Complex64; 4])> = carriers
                        .iter()
                        .filter(|c| c.1 > 0)
                        .map(|&(sign, lags)| {
                            let e = |w: usize| waves.exponents[w] * delta + Complex64::new(0.0, sign * omega * dt_s);
                            (
                                sign,
                                lags,
                                std::array::from_fn(|w| e(w).exp()),
                                std::array::from_fn(|w| (e(w) * 4.0).exp()),
                            )
                        })
                        .collect();
                    for (p, &xi) in load_positions_m.iter().enumerate() {
                        let response = bays.load(xi);
                        response.wave_stretches(&waves, xi, step_m, count, |range, amplitudes| {
                            for (rows, &(component, scale)) in samples.iter_mut().zip(&components) {
                                let parts = waves.parts(component, scale, &amplitudes);
                                for (sign, lags, z, z4) in &ratios {
                                    let end = range.end.min(*lags);
                                    if range.start < end {
                                        let phase =
                                            Complex64::from_polar(two_w, sign * omega * dt_s * range.start as f64);
                                        add_waves(&mut rows[p][range.start..end], parts.map(|p| p * phase), z, z4);
                                    }
                                }
                            }
                        });
                    }
                }
                None => {
                    for (p, &xi) in load_positions_m.iter().enumerate() {
                        let response = bays.load(xi);
                        for (rows, &quantity) in samples.iter_mut().zip(quantities) {
                            let row = &mut rows[p];
                            field.clear();
                            response.field_along(quantity, xi, step_m, count, &mut field);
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
                    let c = 2.0 * scale * offset.sqrt();
                    for (p, &xi) in load_positions_m.iter().enumerate() {
                        let response = bays.load(xi);
                        for (rows, &quantity) in samples.iter_mut().zip(quantities) {
                            let row = &mut rows[p];
                            field.clear();
                            match &waves {
                                Some(w) => {
                                    let (component, scale) = bays.component(quantity);
                                    response.wave_stretches(w, xi, step_m, count, |range, amplitudes| {
                                        let mut x = w.parts(component, scale, &amplitudes);
                                        for _ in range {
                                            field.push(x[0] + x[1] + x[2] + x[3]);
                                            for (x, z) in x.iter_mut().zip(&ratios) {
                                                *x *= z;
                                            }
                                        }
                                    })
                                }
                                None => response.field_along(quantity, xi, step_m, count, &mut field),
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
enum Route {
    /// The free rail's waves where they are well conditioned, the transfer matrix elsewhere.
    Waves,
    /// The transfer matrix, lag by lag, everywhere (the tests' reference).
    #[cfg_attr(not(test), allow(dead_code))]
    Carried,
}

/// Σ c·e^{2πift} over the trapezoidal rule's `nodes` (f, c), consecutive on the grid of step
/// `step_hz`: in four chains of nodes (i ≡ 0, 1, 2, 3 mod 4, lane by lane), each carried by
/// e^{2πi·4df·t}, restarted from the exact phase every 64 nodes.
fn trapezoid_sum(nodes: &[(f64, f64)], step_hz: f64, t_s: f64) -> Complex64 {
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

/// Adds Σ_w Re(x_w·z_wᵏ) to `out[k]` for every k: four geometric sequences (the free rail's waves,
/// their amplitudes at the first lag `x` and ratios `z`, `z4` = z⁴), summed by four chains of lags
/// (k ≡ 0, 1, 2, 3 mod 4, each carried by z⁴) so that the products of one lag do not wait on the
/// last's. Rounding: about 2ε per product, k/4 products; the same bits with or without FMA.
fn add_waves(out: &mut [f64], x: [Complex64; 4], z: &[Complex64; 4], z4: &[Complex64; 4]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has the features `add_waves_fma` is compiled for.
        return unsafe { add_waves_fma(out, x, z, z4) };
    }
    add_waves_plain(out, x, z, z4)
}

/// [`add_waves`] with AVX2 and FMA: the four lanes of each wave in one register, the same
/// operations in the same order as [`add_waves_plain`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn add_waves_fma(out: &mut [f64], x: [Complex64; 4], z: &[Complex64; 4], z4: &[Complex64; 4]) {
    use std::arch::x86_64::*;
    let (re, im) = chains(x, z);
    let mut r: [__m256d; 4] = std::array::from_fn(|w| _mm256_loadu_pd(re[w].as_ptr()));
    let mut i: [__m256d; 4] = std::array::from_fn(|w| _mm256_loadu_pd(im[w].as_ptr()));
    let zr: [__m256d; 4] = std::array::from_fn(|w| _mm256_set1_pd(z4[w].re));
    let zi: [__m256d; 4] = std::array::from_fn(|w| _mm256_set1_pd(z4[w].im));
    let mut chunks = out.chunks_exact_mut(4);
    for chunk in &mut chunks {
        let sum = _mm256_add_pd(_mm256_add_pd(r[0], r[1]), _mm256_add_pd(r[2], r[3]));
        let o = chunk.as_mut_ptr();
        _mm256_storeu_pd(o, _mm256_add_pd(_mm256_loadu_pd(o), sum));
        for w in 0..4 {
            let (a, b) = (r[w], i[w]);
            r[w] = _mm256_fmsub_pd(a, zr[w], _mm256_mul_pd(b, zi[w]));
            i[w] = _mm256_fmadd_pd(a, zi[w], _mm256_mul_pd(b, zr[w]));
        }
    }
    let mut last = [[0.0; 4]; 4];
    for (w, l) in last.iter_mut().enumerate() {
        _mm256_storeu_pd(l.as_mut_ptr(), r[w]);
    }
    for (l, o) in chunks.into_remainder().iter_mut().enumerate() {
        *o += (last[0][l] + last[1][l]) + (last[2][l] + last[3][l]);
    }
}

/// Wave w's values on the four chains (lane l: lag k₀ + l), real and imaginary parts.
#[inline(always)]
fn chains(x: [Complex64; 4], z: &[Complex64; 4]) -> ([[f64; 4]; 4], [[f64; 4]; 4]) {
    let mut re = [[0.0; 4]; 4];
    let mut im = [[0.0; 4]; 4];
    for w in 0..4 {
        let mut c = x[w];
        for l in 0..4 {
            (re[w][l], im[w][l]) = (c.re, c.im);
            c *= z[w];
        }
    }
    (re, im)
}

/// [`add_waves`] on any CPU: lane l of each wave holds lag k₀ + l + 4i, so the sum over the waves is
/// four lags' sums, lane by lane.
fn add_waves_plain(out: &mut [f64], x: [Complex64; 4], z: &[Complex64; 4], z4: &[Complex64; 4]) {
    let (mut re, mut im) = chains(x, z);
    let mut chunks = out.chunks_exact_mut(4);
    for chunk in &mut chunks {
        for l in 0..4 {
            chunk[l] += (re[0][l] + re[1][l]) + (re[2][l] + re[3][l]);
        }
        for w in 0..4 {
            let (zr, zi) = (z4[w].re, z4[w].im);
            let (a, b) = (re[w], im[w]);
            re[w] = std::array::from_fn(|l| a[l].mul_add(zr, -(b[l] * zi)));
            im[w] = std::array::from_fn(|l| a[l].mul_add(zi, b[l] * zr));
        }
    }
    for (l, o) in chunks.into_remainder().iter_mut().enumerate() {
        *o += (re[0][l] + re[1][l]) + (re[2][l] + re[3][l]);
    }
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
    /// [`super::green::CAUSAL_SPAN_S`].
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
        let span = super::green::CAUSAL_SPAN_S.min(horizon_s).max(dt_s);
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
    fn sleeper_force_green_signed(
        &self,
        dt_s: f64,
        horizon_s: f64,
        grid: &FrequencyGrid,
        load_positions_m: &[f64],
        sleepers: &[i64],
        sign: f64,
    ) -> Result<SleeperForceGreen> {
        check_grid(0.0, dt_s, horizon_s, grid)?;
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
                let weight = if m == 0 || m == m_max { 0.5 } else { 1.0 } * df;
                let omega = 2.0 * std::f64::consts::PI * m as f64 * df;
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

/// Adds Re(r_b·p_b) to `seat` and Re(g_b·p_b) to `ballast` at every lag, frequency b after
/// frequency b (`coefficients` (r_b, g_b), `phases` p_b as real and imaginary parts): a complex
/// product's real part, r.re·p.re − r.im·p.im, added in that order, so the same bits on any CPU
/// (with AVX2: four lags a register; no fused products).
fn add_sleeper_sums(
    seat: &mut [f64],
    ballast: &mut [f64],
    phases: &[(Vec<f64>, Vec<f64>)],
    coefficients: &[(Complex64, Complex64)],
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has the feature `add_sleeper_sums_avx2` is compiled for.
        return unsafe { add_sleeper_sums_avx2(seat, ballast, phases, coefficients) };
    }
    add_sleeper_sums_body(seat, ballast, phases, coefficients)
}

/// [`add_sleeper_sums`] with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn add_sleeper_sums_avx2(
    seat: &mut [f64],
    ballast: &mut [f64],
    phases: &[(Vec<f64>, Vec<f64>)],
    coefficients: &[(Complex64, Complex64)],
) {
    add_sleeper_sums_body(seat, ballast, phases, coefficients)
}

#[inline(always)]
fn add_sleeper_sums_body(
    seat: &mut [f64],
    ballast: &mut [f64],
    phases: &[(Vec<f64>, Vec<f64>)],
    coefficients: &[(Complex64, Complex64)],
) {
    let n = seat.len().min(ballast.len());
    let (seat, ballast) = (&mut seat[..n], &mut ballast[..n]);
    // Four frequencies a pass over the lags, each lag's sums still frequency by frequency.
    let mut quads = phases.chunks_exact(4).zip(coefficients.chunks_exact(4));
    for (p, c) in &mut quads {
        let re: [&[f64]; 4] = std::array::from_fn(|b| &p[b].0[..n]);
        let im: [&[f64]; 4] = std::array::from_fn(|b| &p[b].1[..n]);
        for k in 0..n {
            let (mut s, mut g) = (seat[k], ballast[k]);
            for b in 0..4 {
                let (r, q) = c[b];
                s += r.re * re[b][k] - r.im * im[b][k];
                g += q.re * re[b][k] - q.im * im[b][k];
            }
            (seat[k], ballast[k]) = (s, g);
        }
    }
    let rest = phases.len() / 4 * 4;
    for ((pr, pi), (r, q)) in phases[rest..].iter().zip(&coefficients[rest..]) {
        let (pr, pi) = (&pr[..n], &pi[..n]);
        for k in 0..n {
            seat[k] += r.re * pr[k] - r.im * pi[k];
            ballast[k] += q.re * pr[k] - q.im * pi[k];
        }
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
    /// The trapezoidal rule, as the continuous track's [`super::TrackGreen`].
    Trapezoid,
    /// The trapezoidal rule plus, at each pinned-pinned frequency below f_max, the part of the
    /// integral of the edge's A∓/sqrt|f − f_e| that the trapezoidal rule misses, in closed form
    /// (Fresnel integrals), with A∓ taken from the receptance at f_e ∓ ε. What is left is the
    /// trapezoidal rule's error on a function with a √|f − f_e| cusp: O(df^(3/2)) instead of O(df^(1/2)).
    EdgeCorrected,
}

/// ∫ |f − e|^(−1/2)·e^{2πift} df over [0, e] (`side` −1) or [e, f_top] (`side` +1), exactly: with
/// u² = |f − e| it is 2·e^{2πiet}·E(±2πt, U), E(a, U) = ∫₀^U e^{iau²} du, U² the side's length.
fn edge_integral(edge_hz: f64, top_hz: f64, side: f64, t_s: f64) -> Complex64 {
    let length = if side < 0.0 { edge_hz } else { top_hz - edge_hz };
    let e = fresnel(2.0 * std::f64::consts::PI * t_s, length.sqrt());
    let e = if side < 0.0 { e.conj() } else { e };
    2.0 * Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * edge_hz * t_s) * e
}

/// E(a, U) = ∫₀^U e^{iau²} du, a ≥ 0: by composite Gauss-Legendre (8 points, a panel per radian of
/// the phase) while aU² ≤ 40, otherwise as sqrt(π/4a)·e^{iπ/4} less the tail
/// ∫_U^∞ = (i·e^{iz}/(2aU))·Σₙ (2n−1)!!/(2iz)ⁿ, z = aU², summed while its terms fall below 10⁻¹⁷.
fn fresnel(a: f64, u_max: f64) -> Complex64 {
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
const GAUSS_8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
];

/// The free rail between sleepers: its field transfer matrix for the state
/// y = (w, θ·a, M·a²/EI, Q·a³/EI), over a length in bays. The one rail-specific part of this module.
trait FreeRail {
    /// a (m), the length unit of the state.
    fn state_length_m(&self) -> f64;

    /// T(ℓ): y(x + ℓ·d) = T(ℓ)·y(x) along the free rail, ℓ ≥ 0.
    fn transfer(&self, length_bays: f64) -> Matrix4<f64>;

    /// The displacement row of T(ℓ): w(x + ℓ·d) = row·y(x). The same as T's first row, cheaper.
    fn displacement_row(&self, length_bays: f64) -> [f64; 4];

    /// The free rail's four waves, T(ℓ) = V·diag(e^(k_w·ℓ))·V⁻¹, or `None` where they are not well
    /// conditioned ([`MAX_WAVE_CONDITION`]).
    fn waves(&self) -> Option<Waves>;
}

/// The largest condition number ‖V‖·‖V⁻¹‖ (Frobenius norms, V's columns of norm 1) at which the
/// moving-contact sums use the free rail's waves ([`Waves`]). The waves' amplitudes c = V⁻¹·y are off
/// by about ε times it, relative to the state. Euler: 4 for βd ≥ 1, 4/(βd)³ below (the four
/// waves merge at ω = 0), so 10³ keeps the waves from about 4 Hz at d = 0.6 m; Timoshenko, the same,
/// and it rises as 1/|k| at the cut-off (where two of its waves merge at k = 0): 10³ leaves the
/// transfer-matrix route to a few hertz there.
const MAX_WAVE_CONDITION: f64 = 1e3;

/// The four waves of the free rail at one frequency: its state is y(x + ℓ·d) = Σ_w c_w·e^(k_w·ℓ)·v_w
/// (ℓ in bays), with k_w the eigenvalues of the first-order system y' = A·y (in bays) and v_w its
/// eigenvectors. In the state's units A has [`TimoshenkoRail`]'s form, whose characteristic
/// polynomial is even: the dispersion relation (κ² + ρ̃)(κ² + σ·b̃⁴) = b̃⁴ (per state length a), a
/// quadratic in κ² with real roots of opposite signs below a Timoshenko rail's cut-off (one pair of
/// travelling waves ±iκ₁, one of evanescent ones ±κ₂; Euler: σ = ρ̃ = 0, κ⁴ = b̃⁴) and both negative
/// above it (two travelling pairs).
#[derive(Debug, Clone)]
struct Waves {
    /// k_w, per bay.
    exponents: [Complex64; 4],
    /// The eigenvectors v_w as columns, each of norm 1.
    vectors: Mat4,
    /// V⁻¹: the waves' amplitudes of a state.
    inverse: Mat4,
}

impl Waves {
    /// The waves of y' = A·y with A = [[0, 1, 0, σ], [0, 0, −1, 0], [0, ρ̃, 0, 1], [−b̃⁴, 0, 0, 0]] per
    /// state length a, `scale` = d/a. The eigenvector of κ is
    /// (κ(κ² + ρ̃), b̃⁴, −κ·b̃⁴, −(κ² + ρ̃)·b̃⁴); `None` at ω = 0 or above [`MAX_WAVE_CONDITION`].
    fn of_system(sigma: f64, rotary: f64, b4: f64, scale: f64) -> Option<Waves> {
        if !(b4 > 0.0 && b4.is_finite()) {
            return None;
        }
        // κ⁴ + B·κ² + C = 0: B ≥ 0, C·(ρ̃σ − 1) ≥ 0, B² − 4C = (ρ̃ − σb̃⁴)² + 4b̃⁴ > 0; the roots without
        // cancellation.
        let b = rotary + sigma * b4;
        let c = (rotary * sigma - 1.0) * b4;
        let q = -(b + (b * b - 4.0 * c).sqrt()) / 2.0;
        let mut exponents = [Complex64::new(0.0, 0.0); 4];
        let mut vectors = Mat4::zeros();
        for (i, p) in [q, c / q].into_iter().enumerate() {
            let root = if p >= 0.0 { Complex64::new(p.sqrt(), 0.0) } else { Complex64::new(0.0, (-p).sqrt()) };
            for (k, kappa) in [root, -root].into_iter().enumerate() {
                let u = kappa * kappa + rotary;
                let v = Vec4::new(kappa * u, b4.into(), -kappa * b4, -u * b4);
                vectors.set_column(2 * i + k, &(v / Complex64::from(v.norm())));
                exponents[2 * i + k] = kappa * scale;
            }
        }
        let inverse = vectors.try_inverse()?;
        let condition = vectors.norm() * inverse.norm();
        (condition <= MAX_WAVE_CONDITION).then_some(Waves { exponents, vectors, inverse })
    }

    /// Each wave's part of the state's `component`, times `scale`, for the waves' `amplitudes`.
    fn parts(&self, component: usize, scale: f64, amplitudes: &[Complex64; 4]) -> [Complex64; 4] {
        std::array::from_fn(|w| self.vectors[(component, w)] * amplitudes[w] * scale)
    }
}

/// The free Euler rail at one frequency: EI·w'''' = mr·ω²·w, so w⁗ = b⁴·w in lengths of bays, with
/// b⁴ = mr·ω²·d⁴/EI.
///
/// The state's length unit is a = d/max(b, 1): the bay while βd ≤ 1, the wave's 1/β above. In those
/// units the transfer matrix's entries are all of the order of cosh(bℓ); in units of d the shear
/// would outweigh the displacement by b³ (550 at 10 kHz), and the Floquet subspaces lose those
/// digits (measured: reciprocity at 10 kHz held to 6·10⁻⁷ in units of d, 10⁻⁸ in these, 4·10⁻¹⁰
/// with the left-decaying subspace mirrored from the right one).
#[derive(Debug, Clone, Copy)]
struct EulerRail {
    b4: f64,
    /// s = d/a = max(b, 1).
    scale: f64,
    spacing_m: f64,
}

impl EulerRail {
    fn new(track: &Track, spacing_m: f64, omega: f64) -> EulerRail {
        let b4 = track.rail_mass_kg_m * omega * omega * spacing_m.powi(4) / track.bending_stiffness();
        EulerRail { b4, scale: b4.sqrt().sqrt().max(1.0), spacing_m }
    }

    /// The fundamental solutions c_k(ℓ) = Σₙ b⁴ⁿ·ℓ⁴ⁿ⁺ᵏ/(4n+k)!, k = 0..3: w(x + ℓd) = Σₖ c_k(ℓ)·dᵏw⁽ᵏ⁾(x).
    /// Entire in b⁴, so exact at ω = 0. By the series while bℓ < 2 (no cancellation), otherwise by
    /// (cosh z ± cos z)/2, (sinh z ± sin z)/2 with z = bℓ (no cancellation either: sinh z ≥ 1.8 sin z).
    fn fundamental(&self, l: f64) -> [f64; 4] {
        if self.b4 * l.powi(4) < 16.0 {
            self.fundamental_series(l)
        } else {
            self.fundamental_closed(l)
        }
    }

    fn fundamental_series(&self, l: f64) -> [f64; 4] {
        let z4 = self.b4 * l.powi(4);
        let mut c = [1.0, l, l * l / 2.0, l * l * l / 6.0];
        let mut term = c;
        let mut n = 1.0;
        loop {
            let mut largest = 0.0_f64;
            for (k, (t, s)) in term.iter_mut().zip(c.iter_mut()).enumerate() {
                let m = 4.0 * n + k as f64;
                *t *= z4 / (m * (m - 1.0) * (m - 2.0) * (m - 3.0));
                *s += *t;
                largest = largest.max(t.abs() / s.abs().max(f64::MIN_POSITIVE));
            }
            if largest < 1e-18 {
                return c;
            }
            n += 1.0;
        }
    }

    fn fundamental_closed(&self, l: f64) -> [f64; 4] {
        let b = self.b4.sqrt().sqrt();
        let z = b * l;
        let (ch, sh) = (z.cosh(), z.sinh());
        let (s, c) = z.sin_cos();
        [(ch + c) / 2.0, (sh + s) / (2.0 * b), (ch - c) / (2.0 * b * b), (sh - s) / (2.0 * b * b * b)]
    }
}

/// The sign that turns dᵏw⁽ᵏ⁾ into the state: M = −EI·w'', Q = −EI·w'''.
const STATE_SIGN: [f64; 4] = [1.0, 1.0, -1.0, -1.0];

impl FreeRail for EulerRail {
    fn state_length_m(&self) -> f64 {
        self.spacing_m / self.scale
    }

    fn transfer(&self, length_bays: f64) -> Matrix4<f64> {
        let c = self.fundamental(length_bays);
        // dⁱ·(d/dx)ⁱ of w = Σₖ c_k·(dᵏw⁽ᵏ⁾): c_k' = c_{k−1}, c_0' = b⁴·c_3; then aⁱ = dⁱ/sⁱ.
        Matrix4::from_fn(|i, k| {
            let u = if k >= i { c[k - i] } else { self.b4 * c[k + 4 - i] };
            STATE_SIGN[i] * STATE_SIGN[k] * u * self.scale.powi(k as i32 - i as i32)
        })
    }

    fn displacement_row(&self, length_bays: f64) -> [f64; 4] {
        let c = self.fundamental(length_bays);
        let s = self.scale;
        [c[0], c[1] * s, -c[2] * s * s, -c[3] * s * s * s]
    }

    fn waves(&self) -> Option<Waves> {
        Waves::of_system(0.0, 0.0, self.b4 / self.scale.powi(4), self.scale)
    }
}

/// The free Timoshenko rail at one frequency, with θ the cross-section's rotation, M = −EI·θ' and Q
/// the shear resultant κGA(w' − θ):
/// w' = θ + Q/κGA, θ' = −M/EI, M' = Q + ρIω²·θ, Q' = −mr·ω²·w. In the state's units (a = d/s, the
/// Euler rail's, whose wave number is of the same order) that is y' = A·y with
/// A = [[0, 1, 0, σ], [0, 0, −1, 0], [0, ρ̃, 0, 1], [−b̃⁴, 0, 0, 0]], σ = EI/(κGA·a²), ρ̃ = ρI·ω²·a²/EI,
/// b̃⁴ = mr·ω²·a⁴/EI (σ = ρ̃ = 0 is the Euler rail), and T(ℓ) = exp(A·ℓ·s), by Padé approximation
/// with scaling and squaring (nalgebra): entire in ω, so exact at ω = 0 as well.
#[derive(Debug, Clone, Copy)]
struct TimoshenkoRail {
    system: Matrix4<f64>,
    scale: f64,
    spacing_m: f64,
}

impl TimoshenkoRail {
    fn new(track: &Track, section: &Timoshenko, spacing_m: f64, omega: f64) -> TimoshenkoRail {
        let ei = track.bending_stiffness();
        let euler = EulerRail::new(track, spacing_m, omega);
        let a = spacing_m / euler.scale;
        let area = track.rail_mass_kg_m / section.rail_density_kg_m3;
        let shear = section.rail_shear_coefficient * section.rail_shear_modulus_pa * area;
        let sigma = ei / (shear * a * a);
        let rotary = section.rail_density_kg_m3 * track.rail_second_moment_m4 * omega * omega * a * a / ei;
        let b4 = track.rail_mass_kg_m * omega * omega * a.powi(4) / ei;
        #[rustfmt::skip]
        let system = Matrix4::new(
            0.0, 1.0, 0.0, sigma,
            0.0, 0.0, -1.0, 0.0,
            0.0, rotary, 0.0, 1.0,
            -b4, 0.0, 0.0, 0.0,
        );
        TimoshenkoRail { system, scale: euler.scale, spacing_m }
    }
}

impl FreeRail for TimoshenkoRail {
    fn state_length_m(&self) -> f64 {
        self.spacing_m / self.scale
    }

    fn transfer(&self, length_bays: f64) -> Matrix4<f64> {
        (self.system * (length_bays * self.scale)).exp()
    }

    fn displacement_row(&self, length_bays: f64) -> [f64; 4] {
        let t = self.transfer(length_bays);
        [t[(0, 0)], t[(0, 1)], t[(0, 2)], t[(0, 3)]]
    }

    fn waves(&self) -> Option<Waves> {
        let a = &self.system;
        Waves::of_system(a[(0, 3)], a[(2, 1)], -a[(3, 0)], self.scale)
    }
}

/// The free rail of either model.
#[derive(Debug, Clone, Copy)]
enum RailField {
    Euler(EulerRail),
    Timoshenko(TimoshenkoRail),
}

impl RailField {
    fn new(track: &DiscreteTrack, omega: f64) -> RailField {
        let d = track.sleeper_spacing_m;
        match &track.track.rail {
            Rail::Euler => RailField::Euler(EulerRail::new(&track.track, d, omega)),
            Rail::Timoshenko(section) => RailField::Timoshenko(TimoshenkoRail::new(&track.track, section, d, omega)),
        }
    }
}

impl FreeRail for RailField {
    fn state_length_m(&self) -> f64 {
        match self {
            RailField::Euler(r) => r.state_length_m(),
            RailField::Timoshenko(r) => r.state_length_m(),
        }
    }

    fn transfer(&self, length_bays: f64) -> Matrix4<f64> {
        match self {
            RailField::Euler(r) => r.transfer(length_bays),
            RailField::Timoshenko(r) => r.transfer(length_bays),
        }
    }

    fn displacement_row(&self, length_bays: f64) -> [f64; 4] {
        match self {
            RailField::Euler(r) => r.displacement_row(length_bays),
            RailField::Timoshenko(r) => r.displacement_row(length_bays),
        }
    }

    fn waves(&self) -> Option<Waves> {
        match self {
            RailField::Euler(r) => r.waves(),
            RailField::Timoshenko(r) => r.waves(),
        }
    }
}

/// A two-dimensional invariant subspace of the bay matrix C: an orthonormal basis (4 × 2) and C
/// restricted to it (2 × 2, C·basis = basis·cell).
#[derive(Debug, Clone)]
struct Subspace {
    basis: [Vec4; 2],
    cell: Mat2,
}

impl Subspace {
    /// The range of the rank-2 matrix `n`, by Gram-Schmidt on its columns, largest first.
    fn range_of(n: &Mat4, c: &Mat4) -> Subspace {
        let cols: Vec<Vec4> = (0..4).map(|k| n.column(k).into_owned()).collect();
        Subspace::spanned_by(&cols, c)
    }

    /// The subspace spanned by `vectors` (rank 2, invariant under `c`), by Gram-Schmidt, largest
    /// first.
    fn spanned_by(vectors: &[Vec4], c: &Mat4) -> Subspace {
        let first = vectors.iter().max_by(|a, b| a.norm().total_cmp(&b.norm())).expect("vectors");
        let q1 = first / Complex64::from(first.norm());
        let second =
            vectors.iter().map(|v| v - q1 * q1.dotc(v)).max_by(|a, b| a.norm().total_cmp(&b.norm())).expect("vectors");
        let q2 = second / Complex64::from(second.norm());
        let basis = [q1, q2];
        let cell = Mat2::from_fn(|i, k| basis[i].dotc(&(c * basis[k])));
        Subspace { basis, cell }
    }

    fn state(&self, coords: &Vec2) -> Vec4 {
        self.basis[0] * coords[0] + self.basis[1] * coords[1]
    }
}

/// The periodic track at one frequency: the free rail, the sleeper's jump and the Floquet subspaces
/// of the bay matrix. Shared by every load position at that frequency.
#[derive(Debug, Clone)]
struct Bays {
    track: DiscreteTrack,
    omega: f64,
    rail: RailField,
    /// κ = K_s·a³/EI: the sleeper adds κ·w to the state's Q·a³/EI.
    kappa: Complex64,
    /// States right of a sleeper that decay to the right: C restricted has |μ| < 1.
    right: Subspace,
    /// States right of a sleeper that decay to the left: C restricted has |μ| > 1.
    left: Subspace,
    /// The inverse of `left.cell`: one bay to the left.
    left_back: Mat2,
}

/// The Floquet multipliers of a symplectic 4 × 4 matrix: its characteristic polynomial is
/// μ⁴ − aμ³ + bμ² − aμ + 1, so t = μ + 1/μ solves t² − at + (b − 2) = 0 and μ² − tμ + 1 = 0.
/// Returns the two with |μ| ≤ 1, then their inverses.
fn floquet_multipliers(c: &Mat4) -> ([Complex64; 2], [Complex64; 2]) {
    let a = c.trace();
    let b = (a * a - (c * c).trace()) / 2.0;
    let disc = (a * a - 4.0 * (b - 2.0)).sqrt();
    let t1 = if (a + disc).norm() >= (a - disc).norm() { (a + disc) / 2.0 } else { (a - disc) / 2.0 };
    let t2 = if t1.norm() > 0.0 { (b - 2.0) / t1 } else { a - t1 };
    let split = |t: Complex64| {
        let s = (t * t - 4.0).sqrt();
        let big = if (t + s).norm() >= (t - s).norm() { (t + s) / 2.0 } else { (t - s) / 2.0 };
        (1.0 / big, big)
    };
    let ((s1, g1), (s2, g2)) = (split(t1), split(t2));
    ([s1, s2], [g1, g2])
}

impl Bays {
    fn new(track: &DiscreteTrack, omega: f64) -> Bays {
        let ei = track.track.bending_stiffness();
        let rail = RailField::new(track, omega);
        let kappa = track.sleeper_stiffness(omega) * rail.state_length_m().powi(3) / ei;
        let t = rail.transfer(1.0).map(Complex64::from);
        let c = jump(kappa) * t;
        let (_, growing) = floquet_multipliers(&c);
        let id = Mat4::identity();
        // (C − μ₃)(C − μ₄) annihilates the growing waves: its range is the decaying subspace. Its
        // two directions have sizes of one order, (μ − μ₃)(μ − μ₄) ≈ μ₃ for both decaying μ.
        let right = Subspace::range_of(&((c - id * growing[0]) * (c - id * growing[1])), &c);
        // The left-decaying waves are the right-decaying ones mirrored about a sleeper:
        // (w, θ, M, Q)(x) → (w, −θ, M, −Q)(−x), and the state right of a sleeper mirrors the state
        // left of it, P⁻¹·y. (The range of (C − μ₁)(C − μ₂) would do too, but there the growing
        // evanescent wave outweighs the other by |μ₃|² (4·10⁷ at 10 kHz), which costs those digits.)
        let mirror = Mat4::from_diagonal(&Vec4::new(1.0.into(), (-1.0).into(), 1.0.into(), (-1.0).into()));
        let mirrored = mirror * jump(-kappa);
        let left = Subspace::spanned_by(&[mirrored * right.basis[0], mirrored * right.basis[1]], &c);
        let left_back = left.cell.try_inverse().expect("the growing multipliers are not 0");
        Bays { track: *track, omega, rail, kappa, right, left, left_back }
    }

    /// The state's component of `quantity`, and its scale to the quantity (per newton).
    fn component(&self, quantity: ContactQuantity) -> (usize, f64) {
        let a = self.rail.state_length_m();
        match quantity {
            ContactQuantity::Displacement => (0, 1.0),
            ContactQuantity::BendingMoment => (2, self.track.track.bending_stiffness() / (a * a)),
        }
    }

    /// The state jump of a unit downward force: −a³/EI on Q·a³/EI.
    fn unit_load(&self) -> Vec4 {
        let a = self.rail.state_length_m();
        Vec4::new(0.0.into(), 0.0.into(), 0.0.into(), (-a.powi(3) / self.track.track.bending_stiffness()).into())
    }

    fn load(&self, load_position_m: f64) -> PeriodicResponse {
        let (j, e) = self.track.bay_of(load_position_m);
        let load = self.unit_load();
        let p = jump(self.kappa);
        // The state right of sleeper j+1 is C·s₀ + P·T(1 − e)·load, s₀ the state right of sleeper j:
        // D·α − G·(C_G·β) = P·T(1 − e)·load, with s₀ = G·β and the state right of j+1 = D·α.
        let r = p * (self.rail.transfer(1.0 - e).map(Complex64::from) * load);
        let (dv, gv) = (&self.right.basis, &self.left.basis);
        let a = Mat4::from_columns(&[dv[0], dv[1], -gv[0], -gv[1]]);
        let x = a.lu().solve(&r).unwrap_or_else(|| Vec4::from_element(Complex64::new(f64::NAN, f64::NAN)));
        let right = Vec2::new(x[0], x[1]);
        let left = self.left_back * Vec2::new(x[2], x[3]);
        let after_load = self.rail.transfer(e).map(Complex64::from) * self.left.state(&left) + load;
        PeriodicResponse { bays: self.clone(), load_sleeper: j, load_in_bay: e, left, right, after_load }
    }
}

/// aⁿ by repeated squaring (a's eigenvalues are inside the unit circle, so the powers only shrink).
fn power(mut a: Mat2, mut n: u64) -> Mat2 {
    let mut p = Mat2::identity();
    while n > 0 {
        if n & 1 == 1 {
            p *= a;
        }
        a = a * a;
        n >>= 1;
    }
    p
}

/// The sleeper's point matrix: Q·a³/EI gains κ·w.
fn jump(kappa: Complex64) -> Mat4 {
    let mut p = Mat4::identity();
    p[(3, 0)] = kappa;
    p
}

impl PeriodicResponse {
    /// The angular frequency (rad/s).
    pub fn omega(&self) -> f64 {
        self.bays.omega
    }

    /// The state just right of sleeper `j` (after its jump).
    fn state_after_sleeper(&self, j: i64) -> Vec4 {
        let m = j - self.load_sleeper;
        if m <= 0 {
            self.bays.left.state(&(power(self.bays.left_back, m.unsigned_abs()) * self.left))
        } else {
            self.bays.right.state(&(power(self.bays.right.cell, (m - 1) as u64) * self.right))
        }
    }

    /// The state at `x_m`: from the sleeper behind it, or from the load when it is between the two.
    fn state_at(&self, x_m: f64) -> (Vec4, f64) {
        let (j, l) = self.bays.track.bay_of(x_m);
        if j == self.load_sleeper && l >= self.load_in_bay {
            (self.after_load, l - self.load_in_bay)
        } else {
            (self.state_after_sleeper(j), l)
        }
    }

    /// The rail's displacement at `x_m` (m/N): G(x, ξ, ω).
    pub fn displacement(&self, x_m: f64) -> Complex64 {
        let (y, l) = self.state_at(x_m);
        self.bays.rail.displacement_row(l).iter().zip(y.iter()).map(|(r, y)| r * y).sum()
    }

    /// The rail's bending moment at `x_m` (N·m/N), sagging positive: −EI·∂²G/∂x² (Euler), −EI·∂θ/∂x
    /// (Timoshenko).
    pub fn bending_moment(&self, x_m: f64) -> Complex64 {
        let (y, l) = self.state_at(x_m);
        let moment = (self.bays.rail.transfer(l).map(Complex64::from) * y)[2];
        let a = self.bays.rail.state_length_m();
        moment * self.bays.track.track.bending_stiffness() / (a * a)
    }

    /// The displacements at x₀, x₀ + Δx, …, `count` points (m/N), appended to `out`.
    #[cfg(test)]
    fn displacements_along(&self, x0_m: f64, step_m: f64, count: usize, out: &mut Vec<Complex64>) {
        self.field_along(ContactQuantity::Displacement, x0_m, step_m, count, out)
    }

    /// `quantity` at x₀, x₀ + Δx, …, `count` points (per newton), appended to `out`. Right of the
    /// load's bay the bay states are carried along one bay at a time, not recomputed; inside a bay the
    /// state is carried from point to point by the free rail's T(Δx/d), one 4 × 4 product a point
    /// (its rounding grows as the evanescent wave does across the bay, as a direct evaluation's).
    fn field_along(&self, quantity: ContactQuantity, x0_m: f64, step_m: f64, count: usize, out: &mut Vec<Complex64>) {
        let rail = &self.bays.rail;
        let (component, scale) = self.bays.component(quantity);
        let step = rail.transfer(step_m / self.bays.track.sleeper_spacing_m).map(Complex64::from);
        // The right-decaying coordinates of the state right of sleeper `j`, for j > the load's, and
        // that state.
        let mut cache = (self.load_sleeper + 1, self.right, self.bays.right.state(&self.right));
        // The stretch of free rail the last point was on (its bay, and whether after the load), and
        // the state there.
        let mut stretch = None;
        let mut state = Vec4::zeros();
        for k in 0..count {
            let x = x0_m + step_m * k as f64;
            let (j, l) = self.bays.track.bay_of(x);
            let after_load = j == self.load_sleeper && l >= self.load_in_bay;
            if stretch == Some((j, after_load)) {
                state = step * state;
            } else {
                let (y, l) = if after_load {
                    (self.after_load, l - self.load_in_bay)
                } else if j >= cache.0 {
                    while cache.0 < j {
                        cache.0 += 1;
                        cache.1 = self.bays.right.cell * cache.1;
                    }
                    cache.2 = self.bays.right.state(&cache.1);
                    (cache.2, l)
                } else {
                    (self.state_after_sleeper(j), l)
                };
                state = rail.transfer(l).map(Complex64::from) * y;
                stretch = Some((j, after_load));
            }
            out.push(state[component] * scale);
        }
    }

    /// The field along x₀ + k·Δx, k = 0..`count`, x₀ the load's position and Δx ≥ 0, as the free
    /// rail's `waves`: for each stretch of free rail (after the load in its bay, then bay by bay) that
    /// holds lags, calls `visit` with those lags and each wave's amplitude at the first of them
    /// ([`Waves::parts`] turns them into a quantity's); at lag k of the stretch wave w's amplitude is
    /// that times e^(k_w·(k − k₀)·Δx/d). The
    /// decaying and travelling waves' amplitudes come from the state at the stretch's start, the
    /// growing ones' from the state at its end (left of the next sleeper), so that neither is
    /// carried against its decay: their rounding stays that of those states.
    fn wave_stretches(
        &self,
        waves: &Waves,
        x0_m: f64,
        step_m: f64,
        count: usize,
        mut visit: impl FnMut(std::ops::Range<usize>, [Complex64; 4]),
    ) {
        let bays = &self.bays;
        // Left of a sleeper: the state right of it less the sleeper's jump.
        let before_sleeper = |mut y: Vec4| {
            let w = y[0];
            y[3] -= bays.kappa * w;
            y
        };
        let mut j = self.load_sleeper;
        // The right-decaying coordinates of the state right of sleeper j + 1.
        let mut coords = self.right;
        // The state at the stretch's start, and its place in the bay.
        let (mut start, mut start_at) = (self.after_load, self.load_in_bay);
        let mut k0 = 0;
        while k0 < count {
            let k1 = self.lags_in_bay(j, x0_m, step_m, count, k0);
            let next = bays.right.state(&coords);
            if k1 > k0 {
                let (_, l0) = bays.track.bay_of(x0_m + step_m * k0 as f64);
                let (from_start, from_end) = (waves.inverse * start, waves.inverse * before_sleeper(next));
                let amplitudes = std::array::from_fn(|w| {
                    let k = waves.exponents[w];
                    if k.re > 0.0 {
                        from_end[w] * (k * (l0 - 1.0)).exp()
                    } else {
                        from_start[w] * (k * (l0 - start_at)).exp()
                    }
                });
                visit(k0..k1, amplitudes);
            }
            (j, k0) = (j + 1, k1);
            (start, start_at) = (next, 0.0);
            coords = bays.right.cell * coords;
        }
    }

    /// The end of the lags k ≥ `k0` (up to `count`) whose points x₀ + k·Δx are in bay `j` or before.
    fn lags_in_bay(&self, j: i64, x0_m: f64, step_m: f64, count: usize, k0: usize) -> usize {
        if !(step_m > 0.0) {
            return count;
        }
        let t = &self.bays.track;
        let bay = |k: usize| t.bay_of(x0_m + step_m * k as f64).0;
        let guess = ((t.sleeper_position_m(j + 1) - x0_m) / step_m).ceil();
        let mut k = guess.clamp(k0 as f64, count as f64) as usize;
        while k > k0 && bay(k - 1) > j {
            k -= 1;
        }
        while k < count && bay(k) <= j {
            k += 1;
        }
        k
    }

    /// The rail's displacement above sleeper `j` (m/N).
    pub fn rail_displacement_at_sleeper(&self, j: i64) -> Complex64 {
        self.state_after_sleeper(j)[0]
    }

    /// The displacement of sleeper `j`'s mass (m/N).
    pub fn sleeper_displacement(&self, j: i64) -> Complex64 {
        let (pad, below) = self.bays.track.sleeper_layers(self.bays.omega);
        self.rail_displacement_at_sleeper(j) * pad / (pad + below)
    }

    /// Sleeper `j`'s rail-seat force (N/N), compression positive: the pad's force
    /// (kr·d + iω·cr·d)·(w_j − z_j) = K_s·w_j.
    pub fn rail_seat_force(&self, j: i64) -> Complex64 {
        self.rail_displacement_at_sleeper(j) * self.bays.track.sleeper_stiffness(self.bays.omega)
    }

    /// The ballast's force under sleeper `j` (N/N), compression positive: (kb·d + iω·cb·d)·z_j.
    pub fn ballast_force(&self, j: i64) -> Complex64 {
        let t = &self.bays.track;
        let ballast = Complex64::new(t.track.ballast_stiffness_n_m2, self.bays.omega * t.track.ballast_damping_n_s_m2)
            * t.sleeper_spacing_m;
        self.sleeper_displacement(j) * ballast
    }

    /// Sleeper `j`'s rail-seat and ballast forces (N/N): [`PeriodicResponse::rail_seat_force`] and
    /// [`PeriodicResponse::ballast_force`], the same values, the rail's state at the sleeper found once.
    fn sleeper_forces(&self, j: i64) -> (Complex64, Complex64) {
        let t = &self.bays.track;
        let omega = self.bays.omega;
        let w = self.rail_displacement_at_sleeper(j);
        let (pad, below) = t.sleeper_layers(omega);
        let ballast = Complex64::new(t.track.ballast_stiffness_n_m2, omega * t.track.ballast_damping_n_s_m2)
            * t.sleeper_spacing_m;
        (w * t.sleeper_stiffness(omega), w * pad / (pad + below) * ballast)
    }

    /// The sleeper behind the load (the load is in [x_j, x_j + d)).
    pub fn load_sleeper(&self) -> i64 {
        self.load_sleeper
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
                println!(
                    "{f} Hz: right {right}: |μ| = {:.3e} {:.3e}, residual {worst:.1e}",
                    eig[0].norm(),
                    eig[1].norm()
                );
                // Measured 8.1e-13 at most (10 kHz).
                assert!(worst < 1e-11, "{f} Hz: invariance residual {worst:e}");
                assert!(eig.iter().all(|m| (m.norm() < 1.0) == right), "{f} Hz: {eig:?}");
            }
        }
    }

    #[test]
    fn the_field_along_the_lags_is_the_field_at_each_point() {
        let euler = DiscreteTrack::new(Case::default().resolve().unwrap().0.track, 0.6, 0.25).unwrap();
        let section =
            Timoshenko { rail_shear_modulus_pa: 8.1e10, rail_shear_coefficient: 0.4, rail_density_kg_m3: 7850.0 };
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
        let grid =
            FrequencyGrid { max_frequency_hz: 10_000.0, frequency_step_hz: 5.0, rule: FrequencyRule::EdgeCorrected };
        let xs = [0.0, 0.175, 0.3];
        for t in both_rails(0.0) {
            for q in [ContactQuantity::Displacement, ContactQuantity::BendingMoment] {
                for v in [5.0, 40.0] {
                    let kernel = |route| {
                        t.contact_green_sums(&[q], v, 4e-5, 0.06, Some(5e-3), &grid, &xs, route).unwrap().remove(0)
                    };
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
    fn the_wave_sums_are_the_same_bits_with_or_without_fma_and_are_the_powers() {
        let x =
            [Complex64::new(0.3, -1.2), Complex64::new(-0.7, 0.1), Complex64::new(2.0, 0.5), Complex64::new(0.01, 0.9)];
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
        let grid =
            FrequencyGrid { max_frequency_hz: 3000.0, frequency_step_hz: 5.0, rule: FrequencyRule::EdgeCorrected };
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
                    let kernel = |route| {
                        t.contact_green_sums(&[q], speed, dt, 0.4, Some(0.1), &grid, &xs, route).unwrap().remove(0)
                    };
                    let e = apart(&kernel(Route::Waves), &kernel(Route::Carried));
                    println!("{:?}, {q:?}, {speed} m/s × {dt} s: within {e:.1e} of the peak", t.rail());
                    // Measured 3.3e-14 at most.
                    assert!(e < 5e-13, "{e:e}");
                }
            }
        }
    }
}
