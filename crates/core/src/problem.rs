//! The problem (physics) and the method (numerical settings): two separate types, as in SciML.

use crate::excitation::Excitation;
use crate::flat::Flat;
use crate::track::{Quadrature, Track};
use crate::vehicle::{Bogie, FlatWheel, Vehicle};

/// A bogie run's vehicle beyond [`Vehicle`]: the bogie and which of its wheels has the flat.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BogieSetup {
    /// The bogie's parameters.
    pub bogie: Bogie,
    /// The wheel with the flat.
    pub flat_wheel: FlatWheel,
}

/// How long a run lasts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunLength {
    /// A fixed simulated time from t = 0 (s).
    Duration(f64),
    /// Until this many flat passages are complete, plus half a revolution or 50 ms, whichever is shorter.
    Passages(u32),
}

impl RunLength {
    /// The end time of the run (s), given the first flat time, the revolution period and the flat's
    /// crossing time 2l/V (all in s).
    pub fn end_time_s(&self, first_flat_time_s: f64, revolution_s: f64, crossing_s: f64) -> f64 {
        match *self {
            RunLength::Duration(d) => d,
            RunLength::Passages(n) => {
                first_flat_time_s + (n as f64 - 1.0) * revolution_s + crossing_s + (0.5 * revolution_s).min(0.05)
            }
        }
    }
}

/// The physics of one run: vehicle, track, contact, excitation (the flat, the tread, the rail)
/// and speed. All SI.
///
/// Invariant: built by [`crate::Case::resolve`], so every value is in its allowed range. The
/// fields are private to the crate (read them with the accessors of the same names), so no other
/// way to a `Problem` exists.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The vehicle above the contact (for a bogie, the flat wheel's load and masses).
    pub(crate) vehicle: Vehicle,
    /// The bogie, when the vehicle is one: then the run has two contacts.
    pub(crate) bogie: Option<BogieSetup>,
    /// The track below it.
    pub(crate) track: Track,
    /// C_H (N/m^1.5).
    pub(crate) hertz_constant_n_m1_5: f64,
    /// What excites the contact: the wheel's flat and tread, and the rail.
    pub(crate) excitation: Excitation,
    /// V (m/s).
    pub(crate) speed_m_s: f64,
    /// How long the run lasts.
    pub(crate) run: RunLength,
}

/// Read access to the fields (they are private: the invariants above hold for every value).
impl Problem {
    /// The vehicle above the contact.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The bogie, when the vehicle is one.
    pub fn bogie(&self) -> Option<&BogieSetup> {
        self.bogie.as_ref()
    }

    /// The track below it.
    pub fn track(&self) -> &Track {
        &self.track
    }

    /// C_H (N/m^1.5).
    pub fn hertz_constant_n_m1_5(&self) -> f64 {
        self.hertz_constant_n_m1_5
    }

    /// The wheel flat.
    pub fn flat(&self) -> &Flat {
        &self.excitation.flat
    }

    /// What excites the contact: the wheel's flat and tread, and the rail.
    pub fn excitation(&self) -> &Excitation {
        &self.excitation
    }

    /// V (m/s).
    pub fn speed_m_s(&self) -> f64 {
        self.speed_m_s
    }

    /// How long the run lasts.
    pub fn run(&self) -> RunLength {
        self.run
    }
}

impl Problem {
    /// One wheel revolution, 2πR/V (s): the time between flat passages.
    pub fn revolution_s(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.flat().wheel_radius_m / self.speed_m_s
    }

    /// When the run ends (s).
    pub fn end_time_s(&self) -> f64 {
        let flat = self.flat();
        self.run.end_time_s(flat.first_time_s, self.revolution_s(), flat.length_m / self.speed_m_s)
    }
}

/// Which time-stepping algorithm to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolverMethod {
    /// The time-stepping of eq. 22-23 as the paper describes it: the reference.
    Literal,
    /// An equivalent, faster method (the default).
    Fast,
}

crate::choice::choice_names! { SolverMethod {
    Fast => "fast",
    Literal => "literal",
} }

/// The numerical settings: time step, Green's-function horizon and frequency grid, algorithm.
///
/// Invariant: built by [`crate::Case::resolve`], which checks them together (Δt against the
/// horizon, the grid and the flat); the fields are private to the crate (read them with the
/// accessors of the same names), and [`Method::with_solver`] is the one change allowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Method {
    /// Δt (s).
    pub(crate) time_step_s: f64,
    /// T: the track Green's function is zero beyond this lag (s).
    pub(crate) green_horizon_s: f64,
    /// Upper limit of the inverse Fourier integral (Hz).
    pub(crate) green_max_frequency_hz: f64,
    /// Its frequency step (Hz).
    pub(crate) green_frequency_step_hz: f64,
    /// How the kernels' convolution weights are computed.
    pub(crate) time_quadrature: Quadrature,
    /// The time-stepping algorithm.
    pub(crate) solver: SolverMethod,
}

/// Read access to the fields (they are private: the invariants above hold for every value).
impl Method {
    /// The same settings with another time-stepping algorithm (any setting valid for one is valid
    /// for the other).
    pub fn with_solver(self, solver: SolverMethod) -> Method {
        Method { solver, ..self }
    }

    /// Δt (s).
    pub fn time_step_s(&self) -> f64 {
        self.time_step_s
    }

    /// T: the track Green's function is zero beyond this lag (s).
    pub fn green_horizon_s(&self) -> f64 {
        self.green_horizon_s
    }

    /// Upper limit of the inverse Fourier integral (Hz).
    pub fn green_max_frequency_hz(&self) -> f64 {
        self.green_max_frequency_hz
    }

    /// Its frequency step (Hz).
    pub fn green_frequency_step_hz(&self) -> f64 {
        self.green_frequency_step_hz
    }

    /// How the kernels' convolution weights are computed.
    pub fn time_quadrature(&self) -> Quadrature {
        self.time_quadrature
    }

    /// The time-stepping algorithm.
    pub fn solver(&self) -> SolverMethod {
        self.solver
    }
}
