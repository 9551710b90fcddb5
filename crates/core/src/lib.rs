//! The physics and numerics of wheelflat: the wheel-flat/rail impact model of docs/model.md, solved in
//! the time domain with Green's functions.
//!
//! A [`Case`] (the flat JSON object of docs/model.md's parameters) resolves into a [`Problem`] (vehicle,
//! track, contact, flat, speed) and a [`Method`] (time step, Green's-function horizon, frequency
//! grid, algorithm); [`solve`] turns the two into a [`Solution`] (history and summary).
//!
//! The key design decision: the expensive part of a run, the track's receptance on the frequency
//! grid, is a separate value, [`TrackGreen`], that depends on the track and the frequency grid
//! only. Build it once, then [`solve_with`] reuses it for every speed, flat, vehicle and load on
//! that track, as rustfft reuses a plan. This crate does no I/O, spawns no threads and prints
//! nothing: the sweep driver and the binary do that.
//!
//! The stages are laid out as the physics flows: [`track`] (beam and foundation), [`vehicle`]
//! (body, suspension, wheel), [`flat`] and [`excitation`] (the flat, the tread, the rail), [`side`] (what each side tells the time
//! loop), [`solver`] (contact and time-stepping), [`solution`] (what a run reports). Above them,
//! [`cache`] shares the Green's data and speed plans of many runs ([`GreenCache`], thread-safe, no
//! threads of its own), so that any program embeds the engine without the sweep's Parquet or plots.
//!
//! The physics types ([`Problem`], [`Method`], [`Vehicle`], [`Track`], [`Flat`]) keep their fields
//! private behind accessors of the same names: [`Case::resolve`] (or a validated constructor) is
//! the only way to one, so their documented invariants hold. A [`SpeedPlan`] carries the key it
//! was made for ([`PlanKey`]) and refuses any other run ([`Error::PlanMismatch`]).
#![deny(missing_docs)]
#![warn(unsafe_op_in_unsafe_fn)]

pub mod cache;
pub mod case;
mod choice;
pub mod error;
pub mod excitation;
pub(crate) mod expfit;
pub mod flat;
pub mod json;
pub mod numerics;
pub mod problem;
pub mod side;
pub(crate) mod simd;
pub mod solution;
pub mod solver;
pub mod track;
pub mod vehicle;

pub use cache::GreenCache;
pub use case::{Case, ParameterInfo, ParameterKind};
pub use error::{Error, Result};
pub use excitation::{Excitation, Outline, RailIrregularity};
pub use flat::{Flat, FlatShape};
pub use problem::{Method, Problem, RunLength, SolverMethod};
pub use solution::{BogieHistory, History, Solution, Summary};
pub use solver::{
    solve, solve_moving, solve_planned, solve_summary, solve_summary_for, solve_with, LoadSet, PlanKey, SpeedPlan,
};
pub use track::{
    MovingGreen, Quadrature, Rail, RailModel, Response, Sleepers, Support, SupportModel, Timoshenko, Track, TrackGreen,
};
pub use vehicle::{Vehicle, VehicleModel};

/// The engine's version, recorded in every output.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
