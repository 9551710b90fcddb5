//! The track: an infinite Euler or Timoshenko beam on a continuous two-layer foundation (pad, sleeper mass,
//! ballast), its receptance in closed form (eq. 18) and its Green's functions (eq. 19-21).
//!
//! [`TrackGreen`] is the "plan" of this crate: the frequency-domain data of one track on one
//! frequency grid, computed once and reused for every speed, flat, vehicle and load.

pub mod discrete;
mod green;
mod receptance;
mod support;
pub mod timoshenko;

pub(crate) use green::lags;
pub(crate) use green::SpeedSteps;
pub use green::{MovingGreen, Quadrature, Response, TrackGreen, EXTRAPOLATED_LAGS};
pub use receptance::{Rail, RailModel, Track};
pub use support::{Sleepers, Support, SupportModel};
pub use timoshenko::Timoshenko;
