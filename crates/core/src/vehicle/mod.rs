//! The vehicle above the contact: body and wheel joined by the suspension (eq. 1-2), or the wheel alone.
//!
//! Two ways to get the wheel's displacement from the contact force are kept side by side:
//! [`GreenSum`] evaluates the convolution of eq. 22 with the closed-form Green's matrix (eq. 13-14)
//! exactly as the paper does it (force and Green's function linear inside each step), and
//! [`ExactStepper`] integrates the same linear system exactly for a piecewise-linear force. Each
//! checks the other in the tests.

mod bogie;
mod exact;
mod green_sum;
mod multibody;

pub use bogie::{dof as bogie_dof, Bogie, FlatWheel};
pub use exact::ExactStepper;
pub use green_sum::GreenSum;
pub use multibody::{Connection, MultiBody, MultiStepper, Predictions};

/// Which vehicle model sits above the contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VehicleModel {
    /// Body + suspension + wheel (eq. 1-2).
    Vehicle,
    /// The wheel alone, pressed by the constant static load.
    WheelOnly,
    /// Two wheels on one rail under a bogie frame and its share of the body ([`Bogie`]): the
    /// run's vehicle is then a [`MultiBody`], and its [`Vehicle`] holds only the load and the
    /// masses of the flat wheel's side.
    Bogie,
}

crate::choice::choice_names! { VehicleModel {
    Vehicle => "vehicle",
    WheelOnly => "wheel_only",
    Bogie => "bogie",
} }

/// The vehicle's parameters. The force on it is {0, P0 − P(t)}: the body's weight is carried by the
/// preloaded spring and the static load acts on the wheel (eq. 2).
///
/// Invariant: masses and stiffness are positive, damping is 0 or above (checked by [`Vehicle::new`]
/// and [`crate::Case::resolve`], the only ways to one: the fields are private to the crate, read by
/// accessors of the same names).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    /// Body + suspension + wheel, or the wheel alone.
    pub(crate) model: VehicleModel,
    /// P0 (N).
    pub(crate) static_load_n: f64,
    /// Mw (kg).
    pub(crate) wheel_mass_kg: f64,
    /// Mb (kg); unused by the wheel-only model.
    pub(crate) body_mass_kg: f64,
    /// k (N/m).
    pub(crate) suspension_stiffness_n_m: f64,
    /// c (N·s/m).
    pub(crate) suspension_damping_n_s_m: f64,
}

/// Read access to the fields (they are private: the invariants above hold for every value).
impl Vehicle {
    /// Body + suspension + wheel, or the wheel alone.
    pub fn model(&self) -> VehicleModel {
        self.model
    }

    /// P0 (N).
    pub fn static_load_n(&self) -> f64 {
        self.static_load_n
    }

    /// Mw (kg).
    pub fn wheel_mass_kg(&self) -> f64 {
        self.wheel_mass_kg
    }

    /// Mb (kg); unused by the wheel-only model.
    pub fn body_mass_kg(&self) -> f64 {
        self.body_mass_kg
    }

    /// k (N/m).
    pub fn suspension_stiffness_n_m(&self) -> f64 {
        self.suspension_stiffness_n_m
    }

    /// c (N·s/m).
    pub fn suspension_damping_n_s_m(&self) -> f64 {
        self.suspension_damping_n_s_m
    }
}

/// How the suspension's relative mode decays: φ(t) of eq. 14 in its three forms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeMode {
    /// α = c(Mw + Mb)/(2 Mw Mb) (1/s).
    pub alpha: f64,
    /// β² = ω² − α² (1/s²): positive when under-damped, negative when over-damped.
    pub beta_sq: f64,
}

impl RelativeMode {
    /// φ(t) = e^(−αt)·S(t), with S = sin(βt)/β, t, or sinh(γt)/γ (γ² = −β²), evaluated without loss
    /// of precision near β = 0.
    ///
    /// ```
    /// use wheelflat_core::vehicle::RelativeMode;
    /// let under = RelativeMode { alpha: 1.0, beta_sq: 1e-20 };
    /// let critical = RelativeMode { alpha: 1.0, beta_sq: 0.0 };
    /// let t: f64 = 0.7;
    /// assert!((under.phi(t) - critical.phi(t)).abs() < 1e-15);
    /// assert!((critical.phi(t) - t * (-t).exp()).abs() < 1e-16);
    /// ```
    pub fn phi(&self, t: f64) -> f64 {
        (-self.alpha * t).exp() * self.s(t)
    }

    /// S(t) = sin(βt)/β for any sign of β² (a sinc-like entire function of β²t²).
    fn s(&self, t: f64) -> f64 {
        let u = self.beta_sq * t * t;
        if u.abs() < 1e-3 {
            // t·(1 − u/6 + u²/120 − u³/5040 + u⁴/362880): error below 1e-17 relative.
            t * (1.0 - u / 6.0 * (1.0 - u / 20.0 * (1.0 - u / 42.0 * (1.0 - u / 72.0))))
        } else if u > 0.0 {
            let b = self.beta_sq.sqrt();
            (b * t).sin() / b
        } else {
            let g = (-self.beta_sq).sqrt();
            (g * t).sinh() / g
        }
    }

    /// C(Δ) such that S((k+1)Δ) = 2C·S(kΔ) − S((k−1)Δ): cos(βΔ), 1 or cosh(γΔ).
    pub(crate) fn step_cosine(&self, dt: f64) -> f64 {
        let u = self.beta_sq * dt * dt;
        if u.abs() < 1e-3 {
            1.0 - u / 2.0 * (1.0 - u / 12.0 * (1.0 - u / 30.0 * (1.0 - u / 56.0)))
        } else if u > 0.0 {
            (self.beta_sq.sqrt() * dt).cos()
        } else {
            ((-self.beta_sq).sqrt() * dt).cosh()
        }
    }
}

impl Vehicle {
    /// A vehicle of this model: P0 = `static_load_n` (N), Mw = `wheel_mass_kg`, Mb = `body_mass_kg`
    /// (kg; unused, and not checked, for the wheel-only model), k = `suspension_stiffness_n_m` (N/m) and c =
    /// `suspension_damping_n_s_m` (N·s/m). Refused (naming the case parameter, the value and the
    /// range) unless P0, the masses and k are finite and above 0, and c finite and 0 or above.
    pub fn new(
        model: VehicleModel,
        static_load_n: f64,
        wheel_mass_kg: f64,
        body_mass_kg: f64,
        suspension_stiffness_n_m: f64,
        suspension_damping_n_s_m: f64,
    ) -> crate::Result<Vehicle> {
        let positive = [
            ("static_load_n", static_load_n),
            ("wheel_mass_kg", wheel_mass_kg),
            ("suspension_stiffness_n_m", suspension_stiffness_n_m),
        ];
        // The wheel-only model has no body: its mass is not used.
        let body = (model != VehicleModel::WheelOnly).then_some(("body_mass_kg", body_mass_kg));
        for (field, x) in positive.into_iter().chain(body) {
            if !(x.is_finite() && x > 0.0) {
                return Err(crate::Error::invalid(field, x, "must be a finite number above 0"));
            }
        }
        if !(suspension_damping_n_s_m.is_finite() && suspension_damping_n_s_m >= 0.0) {
            return Err(crate::Error::invalid(
                "suspension_damping_n_s_m",
                suspension_damping_n_s_m,
                "must be a finite number, 0 or above",
            ));
        }
        Ok(Vehicle {
            model,
            static_load_n,
            wheel_mass_kg,
            body_mass_kg,
            suspension_stiffness_n_m,
            suspension_damping_n_s_m,
        })
    }

    /// The total mass that the contact carries, Mw + Mb, or Mw alone for the wheel-only model.
    pub fn total_mass_kg(&self) -> f64 {
        match self.model {
            // (The bogie's one-wheel view: its vehicle is stepped as a MultiBody, not by this.)
            VehicleModel::Vehicle | VehicleModel::Bogie => self.wheel_mass_kg + self.body_mass_kg,
            VehicleModel::WheelOnly => self.wheel_mass_kg,
        }
    }

    /// The relative (suspension) mode of eq. 14; `None` for the wheel-only model.
    pub fn relative_mode(&self) -> Option<RelativeMode> {
        match self.model {
            VehicleModel::WheelOnly => None,
            VehicleModel::Vehicle | VehicleModel::Bogie => {
                let (mw, mb) = (self.wheel_mass_kg, self.body_mass_kg);
                let inv = (mw + mb) / (mw * mb);
                let alpha = 0.5 * self.suspension_damping_n_s_m * inv;
                let omega_sq = self.suspension_stiffness_n_m * inv;
                Some(RelativeMode { alpha, beta_sq: omega_sq - alpha * alpha })
            }
        }
    }

    /// The Green's matrix g_v(t) of eq. 13: entry (i, j) is the displacement of mass i (0 = body,
    /// 1 = wheel) at time t after a unit impulse on mass j at t = 0.
    ///
    /// The paper prints the first column with an extra factor Mb/Mw; the matrix is symmetric
    /// (reciprocity), and only its second column is used, since no force acts on the body.
    pub fn green_matrix(&self, t: f64) -> [[f64; 2]; 2] {
        match self.relative_mode() {
            None => [[0.0, 0.0], [0.0, t / self.wheel_mass_kg]],
            Some(mode) => {
                let (mw, mb) = (self.wheel_mass_kg, self.body_mass_kg);
                let m = mw + mb;
                let phi = mode.phi(t);
                let off = (t - phi) / m;
                [[(t + mw / mb * phi) / m, off], [off, (t + mb / mw * phi) / m]]
            }
        }
    }
}
