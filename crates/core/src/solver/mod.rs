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

mod contact;
pub mod loads;
pub mod track_discrete;
pub mod track_fast;
mod track_literal;

pub use contact::solve_contact;

use crate::error::{Error, Result};
use crate::problem::{Method, Problem, SolverMethod};
use crate::solution::{longest_loss, refined_extreme, History, Solution, Summary, Windows};
use crate::track::{MovingGreen, TrackGreen};
use crate::vehicle::{ExactStepper, GreenSum};
use loads::{FastLoads, LoadKernels, Loads, Wanted};

/// The largest |h| near the horizon, relative to its peak, that a run accepts (see
/// [`MovingGreen::tail_ratio`]): a horizon too short for the track's decay is refused.
pub const MAX_TAIL_RATIO: f64 = 0.01;

/// Solves one run, computing the track's Green's function on the way.
///
/// ```
/// let case = wheelflat_core::Case::from_json_str(r#"{"duration_s": 0.2, "speed_m_s": 30}"#).unwrap();
/// let (problem, method) = case.resolve().unwrap();
/// let solution = wheelflat_core::solve(&problem, &method).unwrap();
/// assert!(solution.summary.peak_force_n > problem.vehicle.static_load_n);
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
    solve_planned(problem, method, &SpeedPlan::for_track(&problem.track, moving.clone()))
}

/// Refuses Green's data made for another track or frequency grid than the run's: it would give
/// another track's response without any sign of it.
fn check_green(green: &TrackGreen, problem: &Problem, method: &Method) -> Result<()> {
    if green.track() != &problem.track {
        return Err(Error::invalid(
            "track",
            format!("{:?}", problem.track),
            format!("the Green's data given is for another track, {:?}", green.track()),
        ));
    }
    let grid = (method.green_max_frequency_hz, method.green_frequency_step_hz);
    if green.frequency_grid() != grid {
        return Err(Error::invalid(
            "green_max_frequency_hz, green_frequency_step_hz",
            format!("{grid:?}"),
            format!("the Green's data given is for another frequency grid, {:?}", green.frequency_grid()),
        ));
    }
    Ok(())
}

/// Everything a run needs that depends on the track and the speed (with Δt and the horizon) but
/// not on the vehicle, the flat or the load: the sampled moving-contact Green's function and, made
/// on first use by the fast method, its fitted recursive convolution. A sweep keeps one per speed
/// and shares it across threads; every run starts from a fresh copy of the convolution at rest.
///
/// With the track loads' kernels too ([`SpeedPlan::from_green`]), the run reports the loads: for
/// the literal method the full kernels, for the fast one their spectra (of the kernels with the
/// banded tail of [`LoadKernels::fast`]).
#[derive(Debug)]
pub struct SpeedPlan {
    moving: MovingGreen,
    settings: track_fast::FitSettings,
    fast: std::sync::OnceLock<track_fast::FastTrack>,
    /// The track model's own part (then on sleepers `moving` is the kernel above a sleeper).
    model: ModelPlan,
}

/// Each track model's part of a [`SpeedPlan`]: one arm per model, each a [`TrackModel`].
#[derive(Debug)]
enum ModelPlan {
    /// A uniform track (the continuous foundation, either rail): the loads' kernels, if any.
    Uniform(Uniform),
    /// Discrete sleepers: the kernels over a bay.
    Sleepers(track_discrete::DiscretePlan),
}

/// A uniform track's loads: their full kernels (made for the literal method) or their spectra
/// (for the fast one), or neither (the loads are NaN).
#[derive(Debug, Default)]
struct Uniform {
    loads: Option<LoadKernels>,
    fast_loads: Option<FastLoads>,
}

/// A track model as the solver sees it: for one run, its side of the contact and the track loads
/// it convolves after the time loop. The time loop ([`run`]), the contact and the summary are the
/// same for every model: a new one implements this and is one more arm of [`ModelPlan`].
pub(crate) trait TrackModel {
    /// Runs the time loop with this model's track side and loads, on `plan`'s kernels.
    fn solve<R: Record>(&self, plan: &SpeedPlan, problem: &Problem, method: &Method) -> Result<Run<R>>;
}

impl SpeedPlan {
    /// A plan around one sampled moving-contact Green's function, without the track loads (their
    /// outputs are NaN).
    pub fn new(moving: MovingGreen) -> SpeedPlan {
        SpeedPlan::with_settings(moving, track_fast::FitSettings::default())
    }

    /// The plan for a track: its fast convolution fitted with [`track_fast::FitSettings::for_track`].
    pub fn for_track(track: &crate::Track, moving: MovingGreen) -> SpeedPlan {
        SpeedPlan::with_settings(moving, track_fast::FitSettings::for_track(track))
    }

    /// A plan whose fast convolution is fitted with these settings, without the track loads.
    pub fn with_settings(moving: MovingGreen, settings: track_fast::FitSettings) -> SpeedPlan {
        let model = ModelPlan::Uniform(Uniform::default());
        SpeedPlan { moving, settings, fast: std::sync::OnceLock::new(), model }
    }

    /// The plan for this problem's speed, time step and horizon on a track's Green's data, with the
    /// track loads for `method`'s solver (a plan serves one solver); refused when `green` is for
    /// another track or frequency grid.
    pub fn from_green(green: &TrackGreen, problem: &Problem, method: &Method) -> Result<SpeedPlan> {
        SpeedPlan::from_parts(green, None, problem, method)
    }

    /// As [`SpeedPlan::from_green`], and on discrete sleepers around their force kernels when given
    /// (the track's part, shared by every speed: [`track_discrete::SleeperKernels`]; tabulated here
    /// when not); refused when either is for another track, grid, Δt or horizon.
    pub fn from_parts(
        green: &TrackGreen,
        sleepers: Option<std::sync::Arc<track_discrete::SleeperKernels>>,
        problem: &Problem,
        method: &Method,
    ) -> Result<SpeedPlan> {
        check_green(green, problem, method)?;
        let (v, dt, horizon) = (problem.speed_m_s, method.time_step_s, method.green_horizon_s);
        if track_discrete::sleepers(&problem.track).is_some() {
            let (f_max, df) = (method.green_max_frequency_hz, method.green_frequency_step_hz);
            let sleepers = match sleepers {
                Some(s) => s,
                None => std::sync::Arc::new(track_discrete::SleeperKernels::for_run(&problem.track, method)?),
            };
            if !sleepers.is_for(dt, horizon) {
                return Err(Error::invalid(
                    "time_step_s, green_horizon_s",
                    format!("{dt}, {horizon}"),
                    "the sleeper kernels given are for another time step or horizon",
                ));
            }
            let discrete = track_discrete::DiscretePlan::with_sleepers(&problem.track, v, f_max, df, sleepers)?;
            return Ok(SpeedPlan::on_sleepers(discrete));
        }
        let mut plan = SpeedPlan::for_track(&problem.track, green.moving(v, dt, horizon));
        plan.model = ModelPlan::Uniform(match method.solver {
            SolverMethod::Literal => Uniform { loads: Some(LoadKernels::new(green, v, dt, horizon)), fast_loads: None },
            SolverMethod::Fast => {
                Uniform { loads: None, fast_loads: Some(FastLoads::new(&LoadKernels::fast(green, v, dt, horizon))) }
            }
        });
        Ok(plan)
    }

    /// The plan of a run on discrete sleepers, around its kernels over a bay.
    pub fn on_sleepers(discrete: track_discrete::DiscretePlan) -> SpeedPlan {
        let mut plan = SpeedPlan::new(discrete.above_sleeper());
        plan.model = ModelPlan::Sleepers(discrete);
        plan
    }

    /// The kernels over a bay, on discrete sleepers.
    pub fn discrete(&self) -> Option<&track_discrete::DiscretePlan> {
        match &self.model {
            ModelPlan::Sleepers(d) => Some(d),
            ModelPlan::Uniform(_) => None,
        }
    }

    /// The track loads' full kernels, when the plan has them (made for the literal method).
    pub fn load_kernels(&self) -> Option<&LoadKernels> {
        match &self.model {
            ModelPlan::Uniform(u) => u.loads.as_ref(),
            ModelPlan::Sleepers(_) => None,
        }
    }

    /// Does now what `method` would do on first use (the fast method's fit on a uniform track, or
    /// of the sleepers' kernels on a discrete one, which the track's plans share), so that the runs
    /// sharing the plan find it done.
    pub fn prepare(&self, method: &Method) {
        match (&self.model, method.solver) {
            (ModelPlan::Uniform(_), SolverMethod::Fast) => {
                self.fast_track();
            }
            (ModelPlan::Sleepers(d), SolverMethod::Fast) => {
                // A track without a fit runs the literal sums: nothing to report here.
                let _ = d.sleepers.fits();
            }
            (_, SolverMethod::Literal) => {}
        }
    }

    /// The sampled moving-contact Green's function.
    pub fn moving(&self) -> &MovingGreen {
        &self.moving
    }

    /// The fast method's convolution at rest, fitted on first use.
    pub fn fast_track(&self) -> &track_fast::FastTrack {
        self.fast.get_or_init(|| track_fast::FastTrack::with_settings(&self.moving, &self.settings))
    }
}

/// Solves one run from a [`SpeedPlan`] for its track, speed, time step and horizon.
pub fn solve_planned(problem: &Problem, method: &Method, plan: &SpeedPlan) -> Result<Solution> {
    let run = dispatch::<History>(problem, method, plan)?;
    Ok(Solution { history: run.record, summary: run.summary, solved_steps: run.solved_steps })
}

/// The summary alone, as [`solve_planned`] gives it, bit for bit, without keeping the whole
/// history (what a sweep needs: less memory, fewer page faults).
pub fn solve_summary(problem: &Problem, method: &Method, plan: &SpeedPlan) -> Result<Summary> {
    dispatch::<ForSummary>(problem, method, plan).map(|run| run.summary)
}

fn dispatch<R: Record>(problem: &Problem, method: &Method, plan: &SpeedPlan) -> Result<Run<R>> {
    match &plan.model {
        ModelPlan::Uniform(u) => u.solve(plan, problem, method),
        ModelPlan::Sleepers(d) => d.solve(plan, problem, method),
    }
}

impl TrackModel for Uniform {
    fn solve<R: Record>(&self, plan: &SpeedPlan, problem: &Problem, method: &Method) -> Result<Run<R>> {
        let dt = method.time_step_s;
        check_horizon(&plan.moving, method)?;
        match method.solver {
            SolverMethod::Literal => {
                let track = track_literal::LiteralTrack::new(&plan.moving);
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
                run(problem, dt, EveryNode { track, vehicle }, loads)
            }
            SolverMethod::Fast => {
                let idle = Idle::DEFAULT;
                let mut track = plan.fast_track().clone();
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
                run(problem, dt, WithSpans { track, vehicle, idle: spans.then_some(idle) }, loads)
            }
        }
    }
}

/// The track loads of a model, convolved from a run's contact forces once its time loop is done.
pub(crate) trait TrackLoads {
    /// The loads at every step wanted, NaN where the model has none.
    fn convolve(&self, p: &[f64], wanted: Wanted) -> AllLoads;
}

/// Every track load a run reports, at each step.
pub(crate) struct AllLoads {
    /// At the contact: the bending moment and, on a continuous foundation, the per-metre loads.
    pub at_contact: Loads,
    /// On discrete sleepers, their largest forces.
    pub sleepers: track_discrete::SleeperLoads,
}

/// No kernels: every load is NaN.
struct NoLoads;

impl TrackLoads for NoLoads {
    fn convolve(&self, p: &[f64], _: Wanted) -> AllLoads {
        AllLoads { at_contact: Loads::unknown(p.len()), sleepers: track_discrete::SleeperLoads::unknown(p.len()) }
    }
}

/// The literal direct sums.
impl TrackLoads for LoadKernels {
    fn convolve(&self, p: &[f64], wanted: Wanted) -> AllLoads {
        AllLoads {
            at_contact: loads::direct(self, p, wanted),
            sleepers: track_discrete::SleeperLoads::unknown(p.len()),
        }
    }
}

/// The fast method's FFT convolution.
impl TrackLoads for FastLoads {
    fn convolve(&self, p: &[f64], wanted: Wanted) -> AllLoads {
        let at_contact = FastLoads::convolve(self, p, wanted);
        AllLoads { at_contact, sleepers: track_discrete::SleeperLoads::unknown(p.len()) }
    }
}

fn check_horizon(moving: &MovingGreen, method: &Method) -> Result<()> {
    check_tail(moving.tail_ratio(), MAX_TAIL_RATIO, method)
}

fn check_tail(ratio: f64, limit: f64, method: &Method) -> Result<()> {
    if !(ratio <= limit) {
        return Err(Error::invalid(
            "green_horizon_s",
            method.green_horizon_s,
            format!(
                "too short for the track's decay: |g_w| at the horizon is {:.2}% of its peak (at most {}% is allowed); raise it",
                100.0 * ratio,
                100.0 * limit
            ),
        ));
    }
    Ok(())
}

/// A side's displacement at the next node, affine in the next contact force P.
///
/// The sign convention, once for every side: P pushes the two sides apart, the rail down and the
/// wheel up (displacements are positive downward), so the rail's displacement is
/// `at_zero_force_m + compliance_m_n·P` and the wheel's `at_zero_force_m − compliance_m_n·P`, with
/// `compliance_m_n` > 0 for both. The Hertz deflection δ = z_w − w − z_r is then
/// (a_wheel − a_rail − z_r) − (c_wheel + c_rail)·P.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// The displacement at the next node if the next contact force were 0 (m).
    pub at_zero_force_m: f64,
    /// How far the side gives way, away from the contact, per newton of the next force (m/N).
    pub compliance_m_n: f64,
}

impl Prediction {
    /// From the pair (a, b) of a side's displacement a ± b·P.
    fn from_pair((at_zero_force_m, compliance_m_n): (f64, f64)) -> Prediction {
        Prediction { at_zero_force_m, compliance_m_n }
    }
}

/// The vehicle's displacements at a node, as a vehicle side gives them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleAt {
    /// z_b, the body's displacement (m), downward.
    pub body_m: f64,
    /// z_w, the wheel's displacement (m), downward.
    pub wheel_m: f64,
}

/// The rail's displacement under the wheel at a node, as a track side gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RailAt {
    /// w, the rail's displacement at the contact (m), downward.
    pub rail_m: f64,
}

/// One side of the contact (the vehicle or the track) whose displacement at the next node is
/// affine in the next force: the time loop asks each side for its [`Prediction`], solves the
/// contact, and hands the force back.
pub(crate) trait Side {
    /// What the side reports at a node: [`VehicleAt`] or [`RailAt`].
    type At;
    /// The displacement at the next node, affine in the next force.
    fn predict(&mut self) -> Prediction;
    /// Takes the next node's force; returns the side's displacements there.
    fn advance(&mut self, p: f64) -> Self::At;
}

/// A side that can also step a span of m steps of idle rolling at once (the fast method's sides,
/// once enabled), the forces at the nodes in between linear from the last node's to the new one's.
pub(crate) trait SpanSide: Side {
    /// As [`Side::predict`], for the node one span ahead. Unlike `predict`, it may move the side's
    /// state on (the track's recursions take the span's steps here): call it exactly once, then
    /// `advance_span`.
    fn predict_span(&mut self) -> Prediction;
    /// As [`Side::advance`], over one span.
    fn advance_span(&mut self, p: f64) -> Self::At;
}

impl Side for GreenSum {
    type At = VehicleAt;
    fn predict(&mut self) -> Prediction {
        self.predict_wheel()
    }
    fn advance(&mut self, p: f64) -> VehicleAt {
        GreenSum::advance(self, p)
    }
}

impl Side for ExactStepper {
    type At = VehicleAt;
    fn predict(&mut self) -> Prediction {
        self.predict_wheel()
    }
    fn advance(&mut self, p: f64) -> VehicleAt {
        ExactStepper::advance(self, p)
    }
}

impl SpanSide for ExactStepper {
    fn predict_span(&mut self) -> Prediction {
        ExactStepper::predict_span(self)
    }
    fn advance_span(&mut self, p: f64) -> VehicleAt {
        ExactStepper::advance_span(self, p)
    }
}

/// The two sides as the time loop steps them: node by node ([`EveryNode`]), or with spans of idle
/// rolling too ([`WithSpans`]).
pub(crate) trait Sides {
    /// The evidence that the sides can step a span: `()` for [`WithSpans`], uninhabited for
    /// [`EveryNode`], so a span can only be asked of sides that step them.
    type Span: Copy;
    /// The spans' setting and the evidence, when the sides step spans.
    fn idle(&self) -> Option<(Idle, Self::Span)>;
    /// The vehicle's and the track's predictions for the next node.
    fn predict(&mut self) -> (Prediction, Prediction);
    /// Takes the next node's force.
    fn advance(&mut self, p: f64) -> (VehicleAt, RailAt);
    /// As `predict`, one span ahead.
    fn predict_span(&mut self, span: Self::Span) -> (Prediction, Prediction);
    /// As `advance`, over one span.
    fn advance_span(&mut self, span: Self::Span, p: f64) -> (VehicleAt, RailAt);
}

/// Sides stepped at every node (the literal method).
struct EveryNode<T, V> {
    track: T,
    vehicle: V,
}

impl<T: Side<At = RailAt>, V: Side<At = VehicleAt>> Sides for EveryNode<T, V> {
    type Span = std::convert::Infallible;
    fn idle(&self) -> Option<(Idle, Self::Span)> {
        None
    }
    fn predict(&mut self) -> (Prediction, Prediction) {
        (self.vehicle.predict(), self.track.predict())
    }
    fn advance(&mut self, p: f64) -> (VehicleAt, RailAt) {
        (self.vehicle.advance(p), self.track.advance(p))
    }
    fn predict_span(&mut self, span: Self::Span) -> (Prediction, Prediction) {
        match span {}
    }
    fn advance_span(&mut self, span: Self::Span, _: f64) -> (VehicleAt, RailAt) {
        match span {}
    }
}

/// Sides that step spans of idle rolling where `idle` allows (the fast method); every node when
/// `idle` is `None`.
struct WithSpans<T, V> {
    track: T,
    vehicle: V,
    idle: Option<Idle>,
}

impl<T: SpanSide<At = RailAt>, V: SpanSide<At = VehicleAt>> Sides for WithSpans<T, V> {
    type Span = ();
    fn idle(&self) -> Option<(Idle, ())> {
        self.idle.map(|idle| (idle, ()))
    }
    fn predict(&mut self) -> (Prediction, Prediction) {
        (self.vehicle.predict(), self.track.predict())
    }
    fn advance(&mut self, p: f64) -> (VehicleAt, RailAt) {
        (self.vehicle.advance(p), self.track.advance(p))
    }
    fn predict_span(&mut self, _: ()) -> (Prediction, Prediction) {
        (self.vehicle.predict_span(), self.track.predict_span())
    }
    fn advance_span(&mut self, _: (), p: f64) -> (VehicleAt, RailAt) {
        (self.vehicle.advance_span(p), self.track.advance_span(p))
    }
}

/// One node's values as the time loop records them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Step {
    /// t (s).
    pub t_s: f64,
    /// P (N).
    pub contact_force_n: f64,
    /// z_w (m).
    pub wheel_m: f64,
    /// z_b (m).
    pub body_m: f64,
    /// w under the wheel (m).
    pub rail_m: f64,
    /// z_r (m).
    pub flat_drop_m: f64,
    /// δ = z_w − w − z_r (m).
    pub hertz_deflection_m: f64,
}

impl Step {
    /// The values in the order of `History::columns_mut`: t, P, z_w, z_b, w, z_r, δ.
    fn in_column_order(self) -> [f64; 7] {
        [
            self.t_s,
            self.contact_force_n,
            self.wheel_m,
            self.body_m,
            self.rail_m,
            self.flat_drop_m,
            self.hertz_deflection_m,
        ]
    }

    /// The straight line from `self` (f = 0) to `next` (f = 1), at time `t_s`.
    fn between(self, next: Step, f: f64, t_s: f64) -> Step {
        let at = |a: f64, b: f64| a + f * (b - a);
        Step {
            t_s,
            contact_force_n: at(self.contact_force_n, next.contact_force_n),
            wheel_m: at(self.wheel_m, next.wheel_m),
            body_m: at(self.body_m, next.body_m),
            rail_m: at(self.rail_m, next.rail_m),
            flat_drop_m: at(self.flat_drop_m, next.flat_drop_m),
            hertz_deflection_m: at(self.hertz_deflection_m, next.hertz_deflection_m),
        }
    }
}

/// Where the time loop puts each step's values.
pub(crate) trait Record {
    /// Room for `n` steps, holding the state at t = 0 (eq. 11: all at rest, so P(0) = 0).
    fn at_rest(n: usize) -> Self;
    /// One step's values.
    fn push(&mut self, step: Step);
    /// P and δ at every step, for the summary.
    fn force_and_deflection(&self) -> (&[f64], &[f64]);
    /// Whether the whole history of the loads is kept (else only the steady passages' peaks are
    /// needed, and no sleeper displacement).
    const WHOLE_LOADS: bool;
    /// Takes the track loads at every step, once the loop is done.
    fn put_loads(&mut self, loads: AllLoads);
}

impl Record for History {
    fn at_rest(n: usize) -> Self {
        let mut h = History::default();
        for v in h.columns_mut() {
            v.reserve_exact(n);
            v.push(0.0);
        }
        h
    }
    fn push(&mut self, step: Step) {
        for (v, x) in self.columns_mut().into_iter().zip(step.in_column_order()) {
            v.push(x);
        }
    }
    fn force_and_deflection(&self) -> (&[f64], &[f64]) {
        (&self.contact_force_n, &self.hertz_deflection_m)
    }
    const WHOLE_LOADS: bool = true;
    fn put_loads(&mut self, AllLoads { at_contact: loads, sleepers }: AllLoads) {
        self.rail_bending_moment_nm = loads.moment;
        self.sleeper_displacement_m = loads.sleeper;
        self.pad_force_n_m = loads.pad;
        self.ballast_force_n_m = loads.ballast;
        self.rail_seat_force_n = sleepers.rail_seat;
        self.sleeper_ballast_force_n = sleepers.ballast;
    }
}

/// Only what the summary reads: P and δ.
struct ForSummary {
    force: Vec<f64>,
    deflection: Vec<f64>,
}

impl Record for ForSummary {
    fn at_rest(n: usize) -> Self {
        let mut r = ForSummary { force: Vec::with_capacity(n), deflection: Vec::with_capacity(n) };
        r.force.push(0.0);
        r.deflection.push(0.0);
        r
    }
    fn push(&mut self, step: Step) {
        self.force.push(step.contact_force_n);
        self.deflection.push(step.hertz_deflection_m);
    }
    fn force_and_deflection(&self) -> (&[f64], &[f64]) {
        (&self.force, &self.deflection)
    }
    const WHOLE_LOADS: bool = false;
    fn put_loads(&mut self, _: AllLoads) {}
}

/// How the fast method steps idle rolling: in spans of m steps, the contact solved at the span's
/// end only and the forces in between taken linear. Both sides convolve such forces exactly, so the
/// error made is that of the linear interpolation of P inside each span, carried forward by the
/// two sides' responses.
///
/// A span is taken only when no flat reaches the contact in it or in the span after, when P is
/// above P0/2, and when P is so smooth that the local estimate of the interpolation error,
/// h²|P''|/8 over the span h = mΔt, is at most `tolerance`·P0: from the last 2m steps' second
/// differences before the first span, from the last three span nodes after. So the impact and its
/// ringing are stepped at every Δt, and the spans start once the response has settled. The
/// estimate is local, not a bound on the carried error: measured over whole histories, P moves by
/// about 1-4 times the tolerance during idle rolling, and the summary, whose extremes fall in the
/// impacts, by far less (the `track_fast` tests).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Idle {
    /// m, the steps in a span (at most the fast track's head, H).
    pub span_steps: usize,
    /// The largest estimated interpolation error of P over a span, relative to P0.
    pub tolerance: f64,
}

impl Idle {
    /// The fast method's setting: spans of 8 steps (320 µs at the default Δt), 10⁻⁵·P0.
    pub const DEFAULT: Idle = Idle { span_steps: 8, tolerance: 1.0e-5 };

    /// Whether an estimated interpolation error (N) is within the tolerance for a load of
    /// `static_load_n` (false for NaN).
    fn within(&self, estimate_n: f64, static_load_n: f64) -> bool {
        estimate_n <= self.tolerance * static_load_n
    }
}

/// The shared time loop: every node solved when `idle` is `None` (the literal method), spans of
/// idle rolling otherwise.
pub(crate) fn run<R: Record>(
    problem: &Problem,
    dt: f64,
    mut sides: impl Sides,
    loads: &dyn TrackLoads,
) -> Result<Run<R>> {
    let idle = sides.idle();
    let end = problem.end_time_s();
    let steps = (end / dt - 1e-9).ceil() as usize;
    let mut record = R::at_rest(steps + 1);
    let c_h = problem.hertz_constant_n_m1_5;
    let v = problem.speed_m_s;
    // Anything above this is no wheel-on-rail force: the response has run away.
    let bound = 1.0e3 * problem.vehicle.static_load_n;
    let (mut delta, mut delta_before) = (0.0, 0.0);
    // The steps between the last two nodes taken, and the values at the last one.
    let mut last_len = 1;
    let mut last = Step::default();
    // Consecutive steps whose second difference of P is below the span's tolerance.
    let mut quiet = 0;
    let mut solved = 0;
    let mut n = 1;
    while n <= steps {
        let span = match idle {
            Some((idle, span))
                if n + idle.span_steps <= steps + 1 && span_fits(problem, &record, idle, n - 1, quiet, dt) =>
            {
                Some((idle.span_steps, span))
            }
            _ => None,
        };
        let len = span.map_or(1, |(m, _)| m);
        let t = (n - 1 + len) as f64 * dt;
        let (wheel, rail) = match span {
            None => sides.predict(),
            Some((_, span)) => sides.predict_span(span),
        };
        let zr = problem.flat.drop_at(t, v);
        // δ = z_w − w − z_r = D − c·P.
        let d = wheel.at_zero_force_m - rail.at_zero_force_m - zr;
        let c = wheel.compliance_m_n + rail.compliance_m_n;
        if !(d.is_finite() && c.is_finite() && c > 0.0) {
            return Err(Error::Diverged {
                time_s: t,
                what: format!("the contact equation's terms are {d} m and {c} m/N"),
            });
        }
        // The Hertz deflection is smooth in time: extrapolate it to start Newton close to the root.
        let guess = if !(delta_before > 0.0) {
            delta
        } else if len == last_len {
            2.0 * delta - delta_before
        } else {
            delta + (delta - delta_before) * (len as f64 / last_len as f64)
        };
        let p = solve_contact(d, c, c_h, guess).map_err(|iterations| Error::NotConverged { time_s: t, iterations })?;
        if !(p.is_finite() && p < bound) {
            return Err(Error::Diverged { time_s: t, what: format!("contact force {p} N") });
        }
        delta_before = delta;
        delta = d - c * p;
        let (vehicle, track) = match span {
            None => sides.advance(p),
            Some((_, span)) => sides.advance_span(span, p),
        };
        let now = Step {
            t_s: t,
            contact_force_n: p,
            wheel_m: vehicle.wheel_m,
            body_m: vehicle.body_m,
            rail_m: track.rail_m,
            flat_drop_m: zr,
            hertz_deflection_m: delta,
        };
        // The nodes inside a span: P linear between its ends, as both sides took it; δ and the
        // displacements recorded as the straight line too (the vehicle's exact response to a
        // linear force is not quite linear, but those nodes were never solved). z_r is 0 at both
        // ends and in between (`span_fits`), so the line holds it exactly.
        for i in 1..len {
            record.push(last.between(now, i as f64 / len as f64, (n - 1 + i) as f64 * dt));
        }
        record.push(now);
        if let (Some((idle, _)), 1) = (idle, len) {
            // h²|P''|/8 over a span, from this step's second difference.
            let m = idle.span_steps as f64;
            let p_all = record.force_and_deflection().0;
            let second = if n >= 2 { (p_all[n] - 2.0 * p_all[n - 1] + p_all[n - 2]).abs() } else { f64::INFINITY };
            let smooth = idle.within(second * m * m / 8.0, problem.vehicle.static_load_n);
            quiet = if smooth && p > 0.0 { quiet + 1 } else { 0 };
        }
        solved += 1;
        last = now;
        last_len = len;
        n += len;
    }
    let (p, delta) = record.force_and_deflection();
    let w = windows(problem, dt, p.len());
    let wanted = if R::WHOLE_LOADS {
        Wanted { from: 0, sleeper: true }
    } else {
        Wanted { from: w.steady.start, sleeper: false }
    };
    let loads = loads.convolve(p, wanted);
    let summary = summarize(problem, dt, p, delta, &loads, w);
    record.put_loads(loads);
    Ok(Run { record, summary, solved_steps: solved })
}

/// What the time loop gives: the record, its summary and how many nodes it solved.
pub(crate) struct Run<R> {
    record: R,
    summary: Summary,
    solved_steps: usize,
}

/// Whether the span of `idle` from node `c` can be taken (see [`Idle`]).
fn span_fits<R: Record>(problem: &Problem, record: &R, idle: Idle, c: usize, quiet: usize, dt: f64) -> bool {
    let m = idle.span_steps;
    let p = record.force_and_deflection().0;
    // Well in contact: a span cannot see the contact lost inside it, nor be undone.
    if quiet < 2 * m || !(p[c] > 0.5 * problem.vehicle.static_load_n) {
        return false;
    }
    // h²|P''|/8 from the last three nodes a span apart (before the first span, the steps' own
    // second differences, counted in `quiet`, have checked the scale of one step).
    let estimate = (p[c] - 2.0 * p[c - m] + p[c - 2 * m]).abs() / 8.0;
    if !idle.within(estimate, problem.vehicle.static_load_n) {
        return false;
    }
    let t = c as f64 * dt;
    problem.flat.clear_between(t, t + (2 * m) as f64 * dt, problem.speed_m_s)
}

/// The passages' windows of a run of `n` samples.
fn windows(problem: &Problem, dt: f64, n: usize) -> Windows {
    let flat = &problem.flat;
    Windows::new(n, dt, flat.first_time_s, problem.revolution_s(), flat.length_m / problem.speed_m_s)
}

/// The summary of MODEL.md from the contact force, the Hertz deflection and the track loads at
/// t = i·Δt.
fn summarize(problem: &Problem, dt: f64, p: &[f64], delta: &[f64], all: &AllLoads, w: Windows) -> Summary {
    let (loads, sleepers) = (&all.at_contact, &all.sleepers);
    let steady_peak = |y: &[f64]| refined_extreme(dt, y, w.steady.clone(), 1.0).0;
    let peak_bending_moment_nm = steady_peak(&loads.moment);
    let peak_pad_force_n_m = steady_peak(&loads.pad);
    let peak_ballast_force_n_m = steady_peak(&loads.ballast);
    let peak_rail_seat_force_n = steady_peak(&sleepers.rail_seat);
    let peak_ballast_force_n = steady_peak(&sleepers.ballast);
    let (peak_force_n, time_of_peak_s) = refined_extreme(dt, p, w.steady.clone(), 1.0);
    let (first_impact_peak_n, _) = refined_extreme(dt, p, w.first.clone(), 1.0);
    let (max_force_n, _) = refined_extreme(dt, p, w.from_flat.clone(), 1.0);
    let (min_force_n, _) = refined_extreme(dt, p, w.steady.clone(), -1.0);
    let loss_of_contact_s = longest_loss(dt, p, delta, w.steady);
    Summary {
        peak_force_n,
        time_of_peak_s,
        first_impact_peak_n,
        max_force_n,
        min_force_n,
        loss_of_contact_s,
        flat_passages: w.passages,
        peak_bending_moment_nm,
        peak_pad_force_n_m,
        peak_ballast_force_n_m,
        dynamic_factor: peak_force_n / problem.vehicle.static_load_n,
        peak_rail_seat_force_n,
        peak_ballast_force_n,
    }
}

/// The time loop with the whole history, for tests that compare sides.
#[cfg(test)]
pub(crate) fn run_solution(
    problem: &Problem,
    dt: f64,
    track: impl Side<At = RailAt>,
    vehicle: impl Side<At = VehicleAt>,
) -> Result<Solution> {
    let run = run::<History>(problem, dt, EveryNode { track, vehicle }, &NoLoads)?;
    Ok(Solution { history: run.record, summary: run.summary, solved_steps: run.solved_steps })
}

/// As [`run_solution`], with spans of idle rolling when `idle` is set (sides enabled for them).
#[cfg(test)]
pub(crate) fn run_solution_idle(
    problem: &Problem,
    dt: f64,
    track: impl SpanSide<At = RailAt>,
    vehicle: impl SpanSide<At = VehicleAt>,
    idle: Option<Idle>,
) -> Result<Solution> {
    let run = run::<History>(problem, dt, WithSpans { track, vehicle, idle }, &NoLoads)?;
    Ok(Solution { history: run.record, summary: run.summary, solved_steps: run.solved_steps })
}
