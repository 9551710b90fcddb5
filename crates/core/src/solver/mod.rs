//! Time-stepping of eq. 22-23: at each step the wheel and rail displacements are affine in the new
//! contact force, and the Hertz law (eq. 8) closes the step with one scalar nonlinear equation.
//!
//! The loop is shared; the methods differ only in how the two sides predict their displacement:
//! - `literal`: the rail by the direct sum of eq. 23 over the horizon, the vehicle by the sum of
//!   eq. 22 with the closed-form Green's matrix ([`crate::vehicle::GreenSum`]);
//! - `fast`: the same sampled track Green's function, convolved by a recursive form
//!   ([`track_fast`]), and the vehicle integrated exactly ([`crate::vehicle::ExactStepper`]).
//!   Idle rolling, once the response has settled and while no flat is near, is stepped in spans of
//!   m steps ([`Idle`]): the contact is solved at the span's end only, the forces in between taken
//!   linear, which both sides convolve exactly.
//!
//! The track loads at the contact (bending moment, sleeper displacement, pad and ballast forces)
//! do not act back on the contact: both methods convolve them after the loop ([`loads`]).
//!
//! On discrete sleepers (`support = "discrete"`) the convolutions are time-variant, over kernels
//! tabulated across a bay ([`track_discrete`]): the literal method by direct sums, the fast one by
//! FFT (the displacement and the moment) and by exponential fits (the sleepers' forces),
//! dispatched in one place ([`SpeedPlan`] holds the bay's kernels, `dispatch` runs them).
//!
//! The files, by job: this one, the public entry points ([`solve`], [`solve_with`],
//! [`solve_moving`], [`solve_planned`], [`solve_summary`], [`solve_summary_for`]); `plan.rs`, the [`SpeedPlan`] and the
//! key it is checked by ([`PlanKey`]); `uniform.rs` and [`track_discrete`], the track models;
//! `sides.rs`, the two sides of the contact as the loop steps them (their values,
//! [`Prediction`], [`VehicleAt`] and [`RailAt`], live below in [`crate::side`]); `time_loop.rs`,
//! the loop itself and the spans ([`Idle`]); `record.rs`, what the loop keeps (the whole
//! [`History`] or only what the summary reads); `summary.rs`, the summary; [`loads`], the track
//! loads after the loop.

mod bogie;
mod contact;
pub mod loads;
mod model;
mod plan;
mod record;
mod sides;
mod summary;
mod time_loop;
pub mod track_discrete;
pub mod track_fast;
mod track_literal;
mod uniform;

pub use crate::side::{Prediction, RailAt, VehicleAt};
pub use contact::{solve_contact, solve_contacts};
pub use plan::{PlanKey, SpeedPlan};
pub use sides::Idle;

pub use loads::LoadSet;
pub(crate) use loads::{AllLoads, TrackLoads};
pub use model::MAX_TAIL_RATIO;
pub(crate) use model::{ContactKernel, TrackModel};
pub(crate) use record::Record;
pub(crate) use sides::{EveryNode, Side, SpanSide};
pub(crate) use time_loop::{run, Run};
#[cfg(test)]
pub(crate) use time_loop::{run_solution, run_solution_idle};

use crate::error::Result;
use crate::problem::{Method, Problem};
use crate::solution::{History, Solution, Summary};
use crate::track::{MovingGreen, TrackGreen};
use plan::dispatch;
use record::ForSummary;

/// Solves one run, computing the track's Green's function on the way.
///
/// ```
/// let case = wheelflat_core::Case::from_json_str(r#"{"duration_s": 0.2, "speed_m_s": 30}"#).unwrap();
/// let (problem, method) = case.resolve().unwrap();
/// let solution = wheelflat_core::solve(&problem, &method).unwrap();
/// assert!(solution.summary.peak_force_n > problem.vehicle().static_load_n());
/// ```
pub fn solve(problem: &Problem, method: &Method) -> Result<Solution> {
    let green = TrackGreen::new(&problem.track, method.green_max_frequency_hz, method.green_frequency_step_hz);
    solve_with(problem, method, &green)
}

/// Solves one run on a track whose Green's data is already computed (the sweep's cache).
///
/// `green` must be for `problem.track` on `method`'s frequency grid: anything else is refused.
pub fn solve_with(problem: &Problem, method: &Method, green: &TrackGreen) -> Result<Solution> {
    solve_planned(problem, method, &SpeedPlan::from_green(green, problem, method)?)
}

/// Solves one run with the moving-contact Green's function already sampled for its speed, time
/// step and horizon (as [`TrackGreen::moving`] gives it). Without the track's Green's data the
/// track loads cannot be computed: their history columns and summary fields are NaN (use
/// [`solve_with`] for them).
pub fn solve_moving(problem: &Problem, method: &Method, moving: &MovingGreen) -> Result<Solution> {
    solve_planned(problem, method, &SpeedPlan::for_run(problem, method, moving.clone())?)
}

/// Solves one run from a [`SpeedPlan`] for its track, speed, time step and horizon.
pub fn solve_planned(problem: &Problem, method: &Method, plan: &SpeedPlan) -> Result<Solution> {
    if problem.bogie.is_some() {
        return plan::dispatch_bogie(problem, method, plan, true, LoadSet::ALL);
    }
    let run = dispatch::<History>(problem, method, plan, LoadSet::ALL)?;
    Ok(Solution { history: run.record, summary: run.summary, solved_steps: run.solved_steps })
}

/// The summary alone, as [`solve_planned`] gives it, bit for bit, without keeping the whole
/// history (what a sweep needs: less memory, fewer page faults).
pub fn solve_summary(problem: &Problem, method: &Method, plan: &SpeedPlan) -> Result<Summary> {
    solve_summary_for(problem, method, plan, LoadSet::ALL)
}

/// As [`solve_summary`], computing only the track loads in `loads` (and of those, only the ones
/// the plan has kernels for): the summary fields of the others are NaN, and the other fields are
/// the same to the bit. With [`LoadSet::NONE`] a run costs what the contact force alone does
/// (a sweep whose study names no track-load field: `fields` in docs/studies.md).
pub fn solve_summary_for(problem: &Problem, method: &Method, plan: &SpeedPlan, loads: LoadSet) -> Result<Summary> {
    if problem.bogie.is_some() {
        return plan::dispatch_bogie(problem, method, plan, false, loads).map(|s| s.summary);
    }
    dispatch::<ForSummary>(problem, method, plan, loads).map(|run| run.summary)
}
