//! The receptance of the beam on the two-layer foundation, in closed form.

use super::timoshenko::{self, Timoshenko};
use num_complex::Complex64;

/// The rail's beam model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rail {
    /// The Euler-Bernoulli beam of the paper: bending only.
    Euler,
    /// The Timoshenko beam: shear deformation and rotary inertia too.
    Timoshenko(Timoshenko),
}

/// The case file's choice of beam model (`rail_model`); [`Rail`] carries its data.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RailModel {
    /// `"euler"`, the paper's rail.
    Euler,
    /// `"timoshenko"`.
    Timoshenko,
}

crate::choice::choice_names! { RailModel {
    Euler => "euler",
    Timoshenko => "timoshenko",
} }

/// The track's parameters, all per metre of rail (docs/model.md).
///
/// Invariant: E, I, masses and stiffnesses are positive; dampings are 0 or above, not both 0
/// (checked by [`crate::Case::resolve`], the only way to a track: the fields are private to the
/// crate, read by accessors of the same names).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// E (Pa).
    pub(crate) rail_youngs_modulus_pa: f64,
    /// I (m⁴).
    pub(crate) rail_second_moment_m4: f64,
    /// mr (kg/m).
    pub(crate) rail_mass_kg_m: f64,
    /// kr (N/m²).
    pub(crate) pad_stiffness_n_m2: f64,
    /// cr (N·s/m²).
    pub(crate) pad_damping_n_s_m2: f64,
    /// ms (kg/m).
    pub(crate) sleeper_mass_kg_m: f64,
    /// kb (N/m²).
    pub(crate) ballast_stiffness_n_m2: f64,
    /// cb (N·s/m²).
    pub(crate) ballast_damping_n_s_m2: f64,
    /// The rail's beam model.
    pub(crate) rail: Rail,
    /// The rail's support: the continuous foundation or discrete sleepers.
    pub(crate) support: super::Support,
}

/// Read access to the fields (they are private: the invariants above hold for every value).
impl Track {
    /// E (Pa).
    pub fn rail_youngs_modulus_pa(&self) -> f64 {
        self.rail_youngs_modulus_pa
    }

    /// I (m⁴).
    pub fn rail_second_moment_m4(&self) -> f64 {
        self.rail_second_moment_m4
    }

    /// mr (kg/m).
    pub fn rail_mass_kg_m(&self) -> f64 {
        self.rail_mass_kg_m
    }

    /// kr (N/m²).
    pub fn pad_stiffness_n_m2(&self) -> f64 {
        self.pad_stiffness_n_m2
    }

    /// cr (N·s/m²).
    pub fn pad_damping_n_s_m2(&self) -> f64 {
        self.pad_damping_n_s_m2
    }

    /// ms (kg/m).
    pub fn sleeper_mass_kg_m(&self) -> f64 {
        self.sleeper_mass_kg_m
    }

    /// kb (N/m²).
    pub fn ballast_stiffness_n_m2(&self) -> f64 {
        self.ballast_stiffness_n_m2
    }

    /// cb (N·s/m²).
    pub fn ballast_damping_n_s_m2(&self) -> f64 {
        self.ballast_damping_n_s_m2
    }

    /// The rail's beam model.
    pub fn rail(&self) -> Rail {
        self.rail
    }

    /// The rail's support: the continuous foundation or discrete sleepers.
    pub fn support(&self) -> super::Support {
        self.support
    }
}

impl Track {
    /// EI (N·m²).
    pub fn bending_stiffness(&self) -> f64 {
        self.rail_youngs_modulus_pa * self.rail_second_moment_m4
    }

    /// The foundation's dynamic stiffness per metre under the rail at ω (rad/s): the pad in series
    /// with the sleeper mass on the ballast.
    pub fn foundation_stiffness(&self, omega: f64) -> Complex64 {
        let j = Complex64::i();
        let pad = self.pad_stiffness_n_m2 + j * omega * self.pad_damping_n_s_m2;
        let below = Complex64::new(self.ballast_stiffness_n_m2 - self.sleeper_mass_kg_m * omega * omega, 0.0)
            + j * omega * self.ballast_damping_n_s_m2;
        pad * below / (pad + below)
    }

    /// The pad's dynamic stiffness per metre at ω (rad/s): kr + iω·cr.
    pub fn pad_stiffness(&self, omega: f64) -> Complex64 {
        Complex64::new(self.pad_stiffness_n_m2, omega * self.pad_damping_n_s_m2)
    }

    /// The ballast's dynamic stiffness per metre at ω (rad/s): kb + iω·cb.
    pub fn ballast_stiffness(&self, omega: f64) -> Complex64 {
        Complex64::new(self.ballast_stiffness_n_m2, omega * self.ballast_damping_n_s_m2)
    }

    /// z_s/w at ω (rad/s): the sleeper layer's displacement per unit rail displacement above it,
    /// pad/(pad + below) with below = kb − ms·ω² + iω·cb (the sleeper mass on the ballast).
    pub fn sleeper_transfer(&self, omega: f64) -> Complex64 {
        let pad = self.pad_stiffness(omega);
        let below = self.ballast_stiffness(omega) - self.sleeper_mass_kg_m * omega * omega;
        pad / (pad + below)
    }

    /// The two decaying wave terms of the receptance at ω: G(x, ω) = Σ Aₗ·exp(λₗ|x|), Re λₗ < 0.
    ///
    /// Euler: λ⁴ = −(k_f(ω) − mr ω²)/EI; of its four roots the two with negative real part decay
    /// away from the load. The amplitudes follow from W'(0) = 0 and EI·[W''']₀ = 1. Timoshenko: see
    /// [`super::timoshenko`].
    pub fn wave_terms(&self, omega: f64) -> [(Complex64, Complex64); 2] {
        match &self.rail {
            Rail::Euler => self.euler_wave_terms(omega),
            Rail::Timoshenko(t) => self.timoshenko_waves(t, omega).map(|w| (w.displacement, w.wavenumber)),
        }
    }

    /// The bending moment's wave amplitudes at ω, on the wavenumbers of [`Track::wave_terms`]:
    /// M(x, ω) = Σ Bₗ·exp(λₗ|x|) (N·m per N), sagging positive. Euler: Bₗ = −EI Aₗ λₗ²;
    /// Timoshenko: −EI ∂θ/∂x (see [`super::timoshenko`]).
    pub fn moment_terms(&self, omega: f64) -> [Complex64; 2] {
        match &self.rail {
            Rail::Euler => {
                let ei = self.bending_stiffness();
                self.euler_wave_terms(omega).map(|(a, l)| -ei * a * l * l)
            }
            Rail::Timoshenko(t) => self.timoshenko_waves(t, omega).map(|w| w.moment),
        }
    }

    fn euler_wave_terms(&self, omega: f64) -> [(Complex64, Complex64); 2] {
        let ei = self.bending_stiffness();
        let d0 = self.foundation_stiffness(omega) - self.rail_mass_kg_m * omega * omega;
        let q = -d0 / ei;
        let r = q.sqrt().sqrt();
        let mut roots = [r, r * Complex64::i(), -r, -r * Complex64::i()];
        roots.sort_by(|a, b| a.re.total_cmp(&b.re));
        let (l1, l2) = (roots[0], roots[1]);
        let a = 1.0 / (2.0 * ei * l1 * (l1 * l1 - l2 * l2));
        let b = -a * l1 / l2;
        [(a, l1), (b, l2)]
    }

    fn timoshenko_waves(&self, rail: &Timoshenko, omega: f64) -> [timoshenko::TimoshenkoWave; 2] {
        timoshenko::waves(
            rail,
            self.bending_stiffness(),
            self.rail_mass_kg_m,
            self.rail_second_moment_m4,
            self.foundation_stiffness(omega),
            omega,
        )
    }

    /// The receptance G_w(x, ω) (m/N): the rail's harmonic displacement at distance `x_m` from a
    /// unit harmonic force at angular frequency `omega` (eq. 18).
    ///
    /// ```
    /// use wheelflat_core::Track;
    /// let track = *wheelflat_core::Case::default().resolve().unwrap().0.track();
    /// // At ω = 0 the point receptance is the static compliance of the beam on the foundation.
    /// let g0 = track.receptance(0.0, 0.0);
    /// assert!((g0.re - track.static_deflection(1.0)).abs() < 1e-9 * g0.re);
    /// ```
    pub fn receptance(&self, x_m: f64, omega: f64) -> Complex64 {
        self.wave_terms(omega).iter().map(|(a, l)| a * (l * x_m.abs()).exp()).sum()
    }

    /// kr·kb/(kr + kb): the static stiffness per metre of the pad and ballast in series (N/m²).
    pub fn static_foundation_stiffness(&self) -> f64 {
        let (kr, kb) = (self.pad_stiffness_n_m2, self.ballast_stiffness_n_m2);
        kr * kb / (kr + kb)
    }

    /// The static deflection under a point load `load_n` (m). Euler: the classical beam on an
    /// elastic foundation, P·κ/(2k) with κ = (k/(4EI))^(1/4). Timoshenko: the receptance at ω = 0,
    /// which adds the shear deflection.
    pub fn static_deflection(&self, load_n: f64) -> f64 {
        if let Rail::Timoshenko(_) = self.rail {
            return load_n * self.receptance(0.0, 0.0).re;
        }
        let k = self.static_foundation_stiffness();
        let kappa = (k / (4.0 * self.bending_stiffness())).powf(0.25);
        load_n * kappa / (2.0 * k)
    }
}
