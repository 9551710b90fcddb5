//! The uniform track (the continuous foundation, under either rail) as a [`TrackModel`]: its side
//! is the time-invariant convolution with one moving-contact Green's function, by direct sums
//! (`literal`) or by the fitted recursive form (`fast`), and its loads are the four kernels'
//! convolutions after the loop.

use super::loads::{Asked, FastLoads, LoadKernels, LoadSet, NoLoads, TrackLoads};
use super::model::check_horizon;
use super::model::{ContactKernel, TrackModel};
use super::record::Record;
use super::sides::{EveryNode, Idle, WithSpans};
use super::time_loop::{run, Run};
use super::track_literal;
use crate::error::{Error, Result};
use crate::problem::{Method, Problem, SolverMethod};
use crate::vehicle::{ExactStepper, GreenSum};

/// A uniform track's loads: their full kernels (made for the literal method) or the fast method's
/// (of the plan's [`LoadSet`]), or neither (the loads are NaN).
#[derive(Debug, Default)]
pub(crate) struct Uniform {
    pub(crate) loads: Option<LoadKernels>,
    pub(crate) fast_loads: Option<FastLoads>,
    /// A bogie's kernels from one wheel to the other (made for bogie runs only).
    pub(crate) cross: Option<Box<super::bogie::CrossKernels>>,
}

impl TrackModel for Uniform {
    fn solve<R: Record>(
        &self,
        kernel: &ContactKernel,
        problem: &Problem,
        method: &Method,
        asked: LoadSet,
    ) -> Result<Run<R>> {
        if problem.bogie.is_some() {
            return Err(Error::invalid("vehicle_model", "bogie", "a bogie's run is solved by solve_bogie, not here"));
        }
        let dt = method.time_step_s;
        check_horizon(&kernel.moving, problem, method)?;
        match method.solver {
            SolverMethod::Literal => {
                let track = track_literal::LiteralTrack::new(&kernel.moving);
                let vehicle = GreenSum::new(&problem.vehicle, dt);
                let loads: &dyn TrackLoads = match (&self.loads, &self.fast_loads) {
                    (Some(k), _) => k,
                    (None, Some(_)) => {
                        return Err(Error::invalid(
                            "solver_method",
                            "literal",
                            "this speed plan was made for the fast method: make one for the literal method",
                        ))
                    }
                    (None, None) => &NoLoads,
                };
                run(problem, dt, EveryNode { track, vehicle }, &Asked { loads, asked })
            }
            SolverMethod::Fast => {
                let idle = Idle::DEFAULT;
                let mut track = kernel.fast_track().clone();
                let spans = track.enable_span(idle.span_steps);
                let mut vehicle = ExactStepper::new(&problem.vehicle, dt);
                vehicle.enable_span(idle.span_steps);
                // A plan made for the literal method has the full kernels: the fast convolution of
                // those is the literal one to rounding.
                let made;
                let loads: &dyn TrackLoads = match (&self.fast_loads, &self.loads) {
                    (Some(f), _) => f,
                    (None, Some(k)) => {
                        made = FastLoads::new(k);
                        &made
                    }
                    (None, None) => &NoLoads,
                };
                let sides = WithSpans { track, vehicle, idle: spans.then_some(idle) };
                run(problem, dt, sides, &Asked { loads, asked })
            }
        }
    }
}
