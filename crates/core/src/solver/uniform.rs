//! The uniform track (the continuous foundation, under either rail) as a [`TrackModel`]: its side
//! is the time-invariant convolution with one moving-contact Green's function, by direct sums
//! (`literal`) or by the fitted recursive form (`fast`), and its loads are the four kernels'
//! convolutions after the loop.

use super::loads::{AllLoads, Asked, FastLoads, LoadKernels, LoadSet, NoLoads, TrackLoads, Wanted};
use super::model::{ContactKernel, TrackModel};
use super::record::Record;
use super::sides::{Corrected, EveryNode, Idle, WithSpans};
use super::time_loop::{run, Run};
use super::track_literal;
use crate::error::{Error, Result};
use crate::problem::{Method, Problem, SolverMethod};
use crate::track::Quadrature;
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
        kernel.check_horizon(problem, method)?;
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
                let loads = Asked { loads, asked };
                if method.time_quadrature == Quadrature::Corrected {
                    let sides = EveryNode { track: Corrected::new(track), vehicle: Corrected::new(vehicle) };
                    return run(problem, dt, sides, &CorrectedLoads(&loads));
                }
                run(problem, dt, EveryNode { track, vehicle }, &loads)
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
                let loads = Asked { loads, asked };
                if method.time_quadrature == Quadrature::Corrected {
                    let (track, vehicle) = (Corrected::new(track), Corrected::new(vehicle));
                    return run(
                        problem,
                        dt,
                        WithSpans { track, vehicle, idle: spans.then_some(idle) },
                        &CorrectedLoads(&loads),
                    );
                }
                run(problem, dt, WithSpans { track, vehicle, idle: spans.then_some(idle) }, &loads)
            }
        }
    }
}

/// A model's loads with the linear interpolation of the force corrected ([`Quadrature::Corrected`]):
/// each load convolved from P linear between the nodes is off by (Δt²/12)·ÿ where P is smooth (as
/// the displacements are, [`super::sides::Corrected`]), so y*_n = ỹ_n − (ỹ_{n+1} − 2ỹ_n + ỹ_{n−1})/12,
/// from the central second difference (the whole history is known after the loop). The loads are
/// convolved from one step before the first wanted, so that every wanted step is corrected alike
/// whatever that first step is (a sweep's summary and `simulate` agree; the step before is left
/// computed); the last step is left as it is.
pub(crate) struct CorrectedLoads<'a>(pub(crate) &'a dyn TrackLoads);

impl TrackLoads for CorrectedLoads<'_> {
    fn convolve(&self, p: &[f64], wanted: Wanted) -> AllLoads {
        loads_corrected(wanted, |w| self.0.convolve(p, w))
    }
}

/// The loads at the contact that `convolve` gives from one step before the first wanted, with the
/// force's interpolation corrected from that first step on (see [`CorrectedLoads`]; a bogie's
/// loads from both forces too).
pub(crate) fn loads_corrected(wanted: Wanted, convolve: impl FnOnce(Wanted) -> AllLoads) -> AllLoads {
    let from = wanted.from.saturating_sub(1);
    let mut all = convolve(Wanted { from, ..wanted });
    let at = &mut all.at_contact;
    for y in [&mut at.moment, &mut at.sleeper, &mut at.pad, &mut at.ballast].into_iter().flatten() {
        correct_interpolation(y, wanted.from);
    }
    all
}

/// y_n − (y_{n+1} − 2y_n + y_{n−1})/12 for `from.max(1) <= n < len − 1` (see [`CorrectedLoads`]).
pub(crate) fn correct_interpolation(y: &mut [f64], from: usize) {
    if y.len() < 3 {
        return;
    }
    let mut before = y[from.max(1) - 1];
    for n in from.max(1)..y.len() - 1 {
        let own = y[n];
        y[n] = own - (y[n + 1] - 2.0 * own + before) / 12.0;
        before = own;
    }
}
