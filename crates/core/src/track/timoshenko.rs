//! The Timoshenko rail on the continuous two-layer foundation: its receptance in closed form.
//!
//! The rail's deflection w and cross-section rotation θ obey, for a harmonic point force F at
//! x = 0 (time factor e^(iωt), downward positive):
//!
//! ```text
//! −κGA (w'' − θ') + (k_f(ω) − ρA ω²) w = F δ(x)
//! −EI θ'' − κGA (w' − θ) − ρI ω² θ = 0
//! ```
//!
//! with k_f the foundation's dynamic stiffness per metre (pad in series with sleeper mass and
//! ballast, as for the Euler rail). With e^(kx) the dispersion relation is quadratic in s = k²:
//! κGA·EI s² + (κGA·ρI ω² − a·EI) s + a·b = 0, a = k_f − ρA ω², b = κGA − ρI ω². Each root s gives
//! the wave e^(k|x|) with k = −√s (principal root, so Re k ≤ 0: the wave decays away from the load,
//! which is the only bounded solution because the foundation is damped). The amplitudes follow from
//! the load's symmetry: θ(0) = 0 and the shear force's jump, κGA·(w' − θ)(0⁺) = −F/2. So
//!
//! ```text
//! W₁ = D₁ / (2κGA·EI·k₁(s₁ − s₂)),  W₂ = −D₂ / (2κGA·EI·k₂(s₁ − s₂)),  Dₗ = b − EI sₗ,
//! ```
//!
//! and the bending moment M = −EI θ' has the wave amplitudes −k₁/(2(s₁ − s₂)) and
//! k₂/(2(s₁ − s₂)): M(0) = −1/(2(k₁ + k₂)), the Euler form. As κGA → ∞ and ρI → 0, Dₗ/κGA → 1 and
//! these are the Euler rail's amplitudes 1/(2EI k₁(k₁² − k₂²)) and −1/(2EI k₂(k₁² − k₂²)).
//!
//! Why closed form, and why it holds above the shear cut-off √(κGA/ρI)/2π (about 5.7 kHz for the
//! default rail): the quadratic's roots are taken in the cancellation-free form (the larger root
//! from the formula, the smaller as the product over it), and the decaying root of each is chosen
//! by the sign of its real part, not by an ordering of the four wavenumbers. Above the cut-off b
//! changes sign and the second wave turns from evanescent to propagating, which changes neither
//! rule. The slope kink P/κGA under a point load is in W₁k₁ + W₂k₂ = −1/(2κGA), so the contact sees
//! the true point compliance.

use num_complex::Complex64;

/// The shear and inertia data of a Timoshenko rail (the bending stiffness EI and the mass per
/// metre come from [`super::Track`]).
///
/// Invariant: all three values are positive (checked by [`crate::Case::resolve`]). Plain data with
/// public fields, unlike [`super::Track`]: a value built by hand is checked where a track is made
/// from it ([`super::discrete::DiscreteTrack::new`]), and inside a `Track` it is always valid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timoshenko {
    /// G, the shear modulus (Pa).
    pub rail_shear_modulus_pa: f64,
    /// κ, the shear coefficient of the section.
    pub rail_shear_coefficient: f64,
    /// ρ, the rail steel's density (kg/m³): the area is A = mr/ρ and the rotary inertia ρI.
    pub rail_density_kg_m3: f64,
}

impl Timoshenko {
    /// κGA (N) for a rail of `mass_kg_m` per metre.
    pub fn shear_stiffness_n(&self, mass_kg_m: f64) -> f64 {
        self.rail_shear_coefficient * self.rail_shear_modulus_pa * mass_kg_m / self.rail_density_kg_m3
    }

    /// ρI (kg·m): the rotary inertia per metre.
    pub fn rotary_inertia_kg_m(&self, second_moment_m4: f64) -> f64 {
        self.rail_density_kg_m3 * second_moment_m4
    }

    /// The shear cut-off frequency √(κGA/ρI)/2π (Hz), above which the second wave propagates.
    pub fn cutoff_hz(&self, mass_kg_m: f64, second_moment_m4: f64) -> f64 {
        (self.shear_stiffness_n(mass_kg_m) / self.rotary_inertia_kg_m(second_moment_m4)).sqrt()
            / (2.0 * std::f64::consts::PI)
    }
}

/// One decaying wave of a Timoshenko rail's response to a unit point force: the deflection
/// `displacement · e^(k|x|)` (m/N) and the bending moment `moment · e^(k|x|)` (N·m/N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimoshenkoWave {
    /// Wₗ (m/N).
    pub displacement: Complex64,
    /// The bending moment's amplitude (N·m per N of force).
    pub moment: Complex64,
    /// kₗ (1/m), Re kₗ ≤ 0.
    pub wavenumber: Complex64,
}

/// The two waves of the receptance of a Timoshenko rail (bending stiffness `ei`, mass `mass_kg_m`
/// per metre) whose foundation has the dynamic stiffness `foundation` (N/m²) at ω = `omega` (rad/s).
pub(crate) fn waves(
    rail: &Timoshenko,
    ei: f64,
    mass_kg_m: f64,
    second_moment_m4: f64,
    foundation: Complex64,
    omega: f64,
) -> [TimoshenkoWave; 2] {
    let shear = rail.shear_stiffness_n(mass_kg_m);
    let rotary = rail.rotary_inertia_kg_m(second_moment_m4) * omega * omega;
    let a = foundation - mass_kg_m * omega * omega;
    let b = shear - rotary;
    // s² + B s + C = 0.
    let big_b = rotary / ei - a / shear;
    let c = a * b / (shear * ei);
    let mut root = (big_b * big_b - 4.0 * c).sqrt();
    if (big_b.conj() * root).re < 0.0 {
        root = -root;
    }
    let s1 = -(big_b + root) / 2.0;
    let s2 = c / s1;
    let (k1, k2) = (-s1.sqrt(), -s2.sqrt());
    let gap = s1 - s2;
    let d1 = b - ei * s1;
    let d2 = b - ei * s2;
    [
        TimoshenkoWave { displacement: d1 / (2.0 * shear * ei * k1 * gap), moment: -k1 / (2.0 * gap), wavenumber: k1 },
        TimoshenkoWave { displacement: -d2 / (2.0 * shear * ei * k2 * gap), moment: k2 / (2.0 * gap), wavenumber: k2 },
    ]
}
