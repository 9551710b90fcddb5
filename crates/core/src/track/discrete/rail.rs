//! The free rail between sleepers, Euler or Timoshenko: its field transfer matrix over a length,
//! its four waves, and the growth of its evanescent wave across a bay, which bounds the spacing.

use super::{DiscreteTrack, Mat4, Vec4};
use crate::error::Shown;
use crate::track::{Rail, Timoshenko, Track};
use crate::{Error, Result};
use nalgebra::Matrix4;
use num_complex::Complex64;

/// The free rail between sleepers: its field transfer matrix for the state
/// y = (w, θ·a, M·a²/EI, Q·a³/EI), over a length in bays. The one rail-specific part of this module.
pub(super) trait FreeRail {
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
pub(super) const MAX_WAVE_CONDITION: f64 = 1e3;

/// The four waves of the free rail at one frequency: its state is y(x + ℓ·d) = Σ_w c_w·e^(k_w·ℓ)·v_w
/// (ℓ in bays), with k_w the eigenvalues of the first-order system y' = A·y (in bays) and v_w its
/// eigenvectors. In the state's units A has [`TimoshenkoRail`]'s form, whose characteristic
/// polynomial is even: the dispersion relation (κ² + ρ̃)(κ² + σ·b̃⁴) = b̃⁴ (per state length a), a
/// quadratic in κ² with real roots of opposite signs below a Timoshenko rail's cut-off (one pair of
/// travelling waves ±iκ₁, one of evanescent ones ±κ₂; Euler: σ = ρ̃ = 0, κ⁴ = b̃⁴) and both negative
/// above it (two travelling pairs).
#[derive(Debug, Clone)]
pub(super) struct Waves {
    /// k_w, per bay.
    pub(super) exponents: [Complex64; 4],
    /// The eigenvectors v_w as columns, each of norm 1.
    pub(super) vectors: Mat4,
    /// V⁻¹: the waves' amplitudes of a state.
    pub(super) inverse: Mat4,
}

impl Waves {
    /// The waves of y' = A·y with A = [[0, 1, 0, σ], [0, 0, −1, 0], [0, ρ̃, 0, 1], [−b̃⁴, 0, 0, 0]] per
    /// state length a, `scale` = d/a. The eigenvector of κ is
    /// (κ(κ² + ρ̃), b̃⁴, −κ·b̃⁴, −(κ² + ρ̃)·b̃⁴); `None` at ω = 0 or above [`MAX_WAVE_CONDITION`].
    pub(super) fn of_system(sigma: f64, rotary: f64, b4: f64, scale: f64) -> Option<Waves> {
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
    pub(super) fn parts(&self, component: usize, scale: f64, amplitudes: &[Complex64; 4]) -> [Complex64; 4] {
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
pub(super) struct EulerRail {
    pub(super) b4: f64,
    /// s = d/a = max(b, 1).
    pub(super) scale: f64,
    pub(super) spacing_m: f64,
}

impl EulerRail {
    pub(super) fn new(track: &Track, spacing_m: f64, omega: f64) -> EulerRail {
        let b4 = track.rail_mass_kg_m * omega * omega * spacing_m.powi(4) / track.bending_stiffness();
        EulerRail { b4, scale: b4.sqrt().sqrt().max(1.0), spacing_m }
    }

    /// The fundamental solutions c_k(ℓ) = Σₙ b⁴ⁿ·ℓ⁴ⁿ⁺ᵏ/(4n+k)!, k = 0..3: w(x + ℓd) = Σₖ c_k(ℓ)·dᵏw⁽ᵏ⁾(x).
    /// Entire in b⁴, so exact at ω = 0. By the series while bℓ < 2 (no cancellation), otherwise by
    /// (cosh z ± cos z)/2, (sinh z ± sin z)/2 with z = bℓ (no cancellation either: sinh z ≥ 1.8 sin z).
    pub(super) fn fundamental(&self, l: f64) -> [f64; 4] {
        if self.b4 * l.powi(4) < 16.0 {
            self.fundamental_series(l)
        } else {
            self.fundamental_closed(l)
        }
    }

    pub(super) fn fundamental_series(&self, l: f64) -> [f64; 4] {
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

    pub(super) fn fundamental_closed(&self, l: f64) -> [f64; 4] {
        let b = self.b4.sqrt().sqrt();
        let z = b * l;
        let (ch, sh) = (z.cosh(), z.sinh());
        let (s, c) = z.sin_cos();
        [(ch + c) / 2.0, (sh + s) / (2.0 * b), (ch - c) / (2.0 * b * b), (sh - s) / (2.0 * b * b * b)]
    }
}

/// The sign that turns dᵏw⁽ᵏ⁾ into the state: M = −EI·w'', Q = −EI·w'''.
pub(super) const STATE_SIGN: [f64; 4] = [1.0, 1.0, -1.0, -1.0];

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
pub(super) struct TimoshenkoRail {
    pub(super) system: Matrix4<f64>,
    pub(super) scale: f64,
    pub(super) spacing_m: f64,
}

impl TimoshenkoRail {
    pub(super) fn new(track: &Track, section: &Timoshenko, spacing_m: f64, omega: f64) -> TimoshenkoRail {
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
pub(super) enum RailField {
    Euler(EulerRail),
    Timoshenko(TimoshenkoRail),
}

impl RailField {
    pub(super) fn new(track: &DiscreteTrack, omega: f64) -> RailField {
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

/// The largest growth, in nepers, of the free rail's evanescent wave across one bay at which the
/// Floquet solve over a bay is trusted. Rounding in the bay matrix grows as that wave does, and the
/// decaying subspace comes out within about ε·e^(1.6·growth): reciprocity G(x, ξ) = G(ξ, x) holds to
/// 10⁻⁵ of the point receptance at 15 nepers on either rail (`tests/sleeper_spacing.rs`), while past
/// about 18.7 nepers the split into decaying and growing waves fails
/// (`docs/performance-kernels.md`).
pub const MAX_BAY_GROWTH: f64 = 15.0;

/// The decay rate κ (1/m) of the free rail's evanescent wave at ω (0 when it has none): the positive
/// root s = κ² of EI·s² + ω²(ρI + EI·mr/κGA)·s + mr·ω²(ρI·ω²/κGA − 1) = 0 (Euler: ρI = 0 and
/// κGA → ∞, so κ = β = (mr·ω²/EI)^(1/4)), without cancellation.
fn evanescent_rate_per_m(
    rail: &Rail,
    bending_stiffness: f64,
    rail_mass_kg_m: f64,
    rail_second_moment_m4: f64,
    omega: f64,
) -> f64 {
    let w2 = omega * omega;
    let (b, c) = match rail {
        Rail::Euler => (0.0, -rail_mass_kg_m * w2),
        Rail::Timoshenko(s) => {
            let kga = s.rail_shear_coefficient * s.rail_shear_modulus_pa * rail_mass_kg_m / s.rail_density_kg_m3;
            let rho_i = s.rail_density_kg_m3 * rail_second_moment_m4;
            (w2 * (rho_i + bending_stiffness * rail_mass_kg_m / kga), rail_mass_kg_m * w2 * (rho_i * w2 / kga - 1.0))
        }
    };
    if c >= 0.0 {
        return 0.0;
    }
    (-2.0 * c / (b + (b * b - 4.0 * bending_stiffness * c).sqrt())).sqrt()
}

/// The longest sleeper spacing (m) at which the discrete track's method holds for frequencies up to
/// `max_frequency_hz`: [`MAX_BAY_GROWTH`] over the largest decay rate of the free rail's evanescent
/// wave on 0..f_max (Euler: β at f_max; Timoshenko: its largest below the cut-off, found on a grid
/// of 1 024 frequencies, within 10⁻⁵). The rail is `rail` with bending stiffness E·I, mass per metre
/// `rail_mass_kg_m`.
pub fn max_spacing_m(
    rail: &Rail,
    rail_youngs_modulus_pa: f64,
    rail_second_moment_m4: f64,
    rail_mass_kg_m: f64,
    max_frequency_hz: f64,
) -> f64 {
    let ei = rail_youngs_modulus_pa * rail_second_moment_m4;
    let rate =
        |f: f64| evanescent_rate_per_m(rail, ei, rail_mass_kg_m, rail_second_moment_m4, 2.0 * std::f64::consts::PI * f);
    let largest = match rail {
        Rail::Euler => rate(max_frequency_hz),
        Rail::Timoshenko(_) => {
            const POINTS: usize = 1024;
            (1..=POINTS).map(|i| rate(max_frequency_hz * i as f64 / POINTS as f64)).fold(0.0, f64::max)
        }
    };
    MAX_BAY_GROWTH / largest
}

impl DiscreteTrack {
    /// [`max_spacing_m`] for this track's rail.
    pub fn max_spacing_m(&self, max_frequency_hz: f64) -> f64 {
        let t = &self.track;
        max_spacing_m(&t.rail, t.rail_youngs_modulus_pa, t.rail_second_moment_m4, t.rail_mass_kg_m, max_frequency_hz)
    }

    /// Refuses a spacing past [`DiscreteTrack::max_spacing_m`] for a transform up to
    /// `max_frequency_hz`; the error names `sleeper_spacing_m`, its value and the allowed range.
    pub(super) fn check_spacing(&self, max_frequency_hz: f64) -> Result<()> {
        let longest = self.max_spacing_m(max_frequency_hz);
        if self.sleeper_spacing_m <= longest {
            return Ok(());
        }
        Err(spacing_error(&self.track.rail, self.sleeper_spacing_m, 0.0, longest, max_frequency_hz))
    }
}

/// The error of a spacing past `longest_m`: the field, the value, the range [shortest_m, longest_m]
/// (shown rounded inwards, so that the bounds shown are allowed) and why.
pub fn spacing_error(rail: &Rail, spacing_m: f64, shortest_m: f64, longest_m: f64, max_frequency_hz: f64) -> Error {
    let rail = match rail {
        Rail::Euler => "Euler",
        Rail::Timoshenko(_) => "Timoshenko",
    };
    // Inwards to 4 decimals (the lower bound less a rounding's worth, so that 0.0024 stays 0.0024).
    let (low, high) = ((shortest_m * 1e4 * (1.0 - 1e-12)).ceil() / 1e4, (longest_m * 1e4).floor() / 1e4);
    Error::invalid(
        "sleeper_spacing_m",
        spacing_m,
        format!(
            "must be in [{}, {}] m with the {rail} rail up to green_max_frequency_hz = {} Hz: on a longer bay the \
             free rail's evanescent wave grows by more than e^{MAX_BAY_GROWTH} across it, and the Floquet solve \
             over a bay loses its digits",
            low.shown(),
            high.shown(),
            max_frequency_hz.shown()
        ),
    )
}
