//! A bogie's run: two wheels on one uniform rail, coupled through the rail and the frame
//! (docs/model.md, "the bogie"), by the literal or the fast method.
//!
//! The contacts are numbered as the [`MultiBody`]'s: 0 the leading wheel at x = V·t, 1 the
//! trailing one at x = V·t − a. Each wheel's rail displacement is the sum of its own force's
//! convolution and the other's: in the frame moving with the bogie every kernel is
//! time-invariant, h_ik(s) = g(V·s − (a_i − a_k), s) ([`CrossKernels`]), so h_00 = h_11 is the
//! run's own moving-contact kernel, h_01 = g(V·s + a, s) and h_10 = g(V·s − a, s). Each is
//! convolved by the method's own convolution (the direct sum, or the fitted recursion), the
//! vehicle is stepped exactly ([`MultiStepper`]), and the two contact equations are solved
//! together at every step ([`super::solve_contacts`]): implicitly, as the one contact is.
//!
//! The time quadrature is the run's ([`Quadrature`]): by the product rule every kernel is sampled;
//! with the corrected quadrature (the default) every kernel's taps are exact (the own kernel the one
//! wheel's, the cross kernels and the loads at the other wheel by
//! [`TrackGreen::moving_at_offset_with`]) and the force's interpolation is corrected as for one
//! wheel ([`run`]).
//!
//! The run starts from the static equilibrium under both wheels: every convolution runs on the
//! forces' deviation from P0, the rail's steady deflection under both loads (the sum of the taps
//! times P0) and the static Hertz deflection (P0/C_H)^(2/3) added back, so each wheel carries P0
//! at t = 0 and the run is quiet until the flat.

use super::contact::solve_contacts;
use super::loads::{direct, give_column, take_buffer, AllLoads, FastLoads, LoadKernels, LoadSet, Loads, Wanted};
use super::model::{check_horizon, ContactKernel};
use super::record::Record;
use super::sides::{Corrected, Correction};
use super::summary::summarize;
use super::track_fast::FitSettings;
use super::track_literal::{product_rule_taps, LiteralTrack};
use super::uniform::loads_corrected;
use super::{Idle, Side, SpanSide};
use crate::error::{Error, Result, Shown};
use crate::excitation::Excitation;
use crate::problem::{BogieSetup, Method, Problem, SolverMethod};
use crate::side::{Prediction, RailAt};
use crate::solution::{refined_extreme, BogieHistory, History, Solution, Summary, Windows};
use crate::track::{MovingGreen, Quadrature, Response, TrackGreen};
use crate::vehicle::{bogie_dof, MultiStepper};
use std::sync::OnceLock;

/// The loads at a contact, in the order of [`Loads`]' fields.
const LOADS: [Response; 4] =
    [Response::RailBendingMoment, Response::SleeperDisplacement, Response::PadForce, Response::BallastForce];

/// A bogie's kernels on a uniform track beyond the run's own: the rail's displacement at each
/// wheel from the other wheel's force, and the loads at each wheel from both forces.
#[derive(Debug)]
pub(crate) struct CrossKernels {
    /// a (m).
    axle_spacing_m: f64,
    /// How every kernel's taps are computed, the run's quadrature (the own displacement kernel's,
    /// the plan's, too): with [`Quadrature::Corrected`] the force's interpolation is corrected too.
    quadrature: Quadrature,
    /// g(V·s + a, s): at the leading wheel from the trailing wheel's force, with its fast form, and
    /// the sign it is stored with (the kernel is `sign`·the stored one).
    ahead: (ContactKernel, f64),
    /// g(V·s − a, s): at the trailing wheel from the leading wheel's force, likewise.
    behind: (ContactKernel, f64),
    /// The loads at a wheel from its own force (the full kernels, with their causal mirror), at the
    /// leading wheel from the trailing one's force (offset +a), and at the trailing wheel from the
    /// leading one's (offset −a).
    loads: [LoadKernels; 3],
    /// The same, by FFT (the fast method's), made on first use.
    fast_loads: OnceLock<[FastLoads; 3]>,
    /// The tap sums of the own and the cross displacement kernels: the rail's steady deflection
    /// per newton under a wheel from its own load and from the other's (m/N).
    steady: OnceLock<[f64; 3]>,
}

impl CrossKernels {
    /// The kernels of a bogie of axle spacing `axle_spacing_m` at this speed, Δt and horizon, beside
    /// the run's own kernel `own`, their taps by `quadrature`: the product rule of the samples, or
    /// the exact taps ([`TrackGreen::moving_responses_with`] for the loads at the wheel,
    /// [`TrackGreen::moving_at_offset_with`] at the other wheel).
    pub(crate) fn new(
        green: &TrackGreen,
        quadrature: Quadrature,
        own: &MovingGreen,
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        axle_spacing_m: f64,
    ) -> Self {
        let settings = FitSettings::for_track(green.track());
        let (q, v) = (quadrature, speed_m_s);
        let own_steady = steady(own);
        // The far wheel's load lifts the rail here (w(a) < 0 statically): the fast form is fitted
        // to the kernel negated, whose taps sum to a positive compliance as the fit expects.
        let one = |offset: f64| {
            let k = green.moving_at_offset_with(q, &[Response::RailDisplacement], v, dt_s, horizon_s, offset);
            let mut k = k.into_iter().next().expect("one kernel");
            let cross_steady = steady(&k);
            let sign = if cross_steady < 0.0 { -1.0 } else { 1.0 };
            k.samples.iter_mut().chain(k.taps.iter_mut().flatten()).for_each(|h| *h *= sign);
            // The fit's error bound is relative to its own tap sum; what matters to the contact is
            // the rail's displacement error against the static deflection under the wheel, the
            // own kernel's sum (the other wheel's lifts the rail here by 0.4% of it), so the cross
            // kernel is held to the own kernel's tolerance in metres per newton: 11-13 complex
            // pairs instead of 19 and two growing poles, at one or two tries instead of nine.
            let tolerance = settings.tolerance * (own_steady / cross_steady.abs()).max(1.0);
            (ContactKernel::new(k, FitSettings { tolerance, ..settings }), sign)
        };
        let a = axle_spacing_m;
        CrossKernels {
            axle_spacing_m,
            quadrature,
            ahead: one(a),
            behind: one(-a),
            loads: [
                load_kernels(green.moving_responses_with(q, &LOADS, v, dt_s, horizon_s)),
                load_kernels(green.moving_at_offset_with(q, &LOADS, v, dt_s, horizon_s, a)),
                load_kernels(green.moving_at_offset_with(q, &LOADS, v, dt_s, horizon_s, -a)),
            ],
            fast_loads: OnceLock::new(),
            steady: OnceLock::new(),
        }
    }

    /// Fits the fast convolutions now (see [`super::SpeedPlan::prepare`]).
    pub(crate) fn prepare(&self) {
        self.ahead.0.fast_track();
        self.behind.0.fast_track();
        self.fast_loads();
    }

    fn fast_loads(&self) -> &[FastLoads; 3] {
        self.fast_loads.get_or_init(|| self.loads.each_ref().map(FastLoads::new))
    }
}

/// The four loads' kernels, in [`LOADS`]' order.
fn load_kernels(kernels: Vec<MovingGreen>) -> LoadKernels {
    let [moment, sleeper, pad, ballast]: [MovingGreen; 4] = kernels.try_into().expect("four loads");
    LoadKernels { moment, sleeper, pad, ballast }
}

/// A convolution of a kernel stored as `sign` times the true one: fed `sign`·q, it gives the
/// true kernel's response to q.
struct Signed<T> {
    inner: T,
    sign: f64,
}

impl<T: SpanSide<At = RailAt>> SpanSide for Signed<T> {
    fn predict_span(&mut self) -> Prediction {
        let p = self.inner.predict_span();
        Prediction { at_zero_force_m: p.at_zero_force_m, compliance_m_n: self.sign * p.compliance_m_n }
    }
    fn advance_span(&mut self, q: f64) -> RailAt {
        self.inner.advance_span(self.sign * q)
    }
}

impl<T: Side<At = RailAt>> Side for Signed<T> {
    type At = RailAt;
    fn predict(&mut self) -> Prediction {
        let p = self.inner.predict();
        Prediction { at_zero_force_m: p.at_zero_force_m, compliance_m_n: self.sign * p.compliance_m_n }
    }
    fn advance(&mut self, q: f64) -> RailAt {
        self.inner.advance(self.sign * q)
    }
}

/// Whether a span of `idle` from node `c` can be taken: as the one wheel's (see [`Idle`]), for
/// every contact's force, and with every contact's excitation quiet over this span and the next.
fn span_fits(
    problem: &Problem,
    excitations: &[Excitation],
    forces: &[&[f64]],
    idle: Idle,
    c: usize,
    quiet: usize,
    dt: f64,
) -> bool {
    let m = idle.span_steps;
    let p0 = problem.vehicle.static_load_n;
    if quiet < 2 * m {
        return false;
    }
    let smooth =
        forces.iter().all(|p| p[c] > 0.5 * p0 && idle.within((p[c] - 2.0 * p[c - m] + p[c - 2 * m]).abs() / 8.0, p0));
    let t = c as f64 * dt;
    let t1 = t + (2 * m) as f64 * dt;
    smooth && excitations.iter().all(|e| e.quiet_between(t, t1, problem.speed_m_s))
}

/// The tap sum of a kernel: its steady response per newton of a constant force (m/N).
fn steady(moving: &MovingGreen) -> f64 {
    product_rule_taps(moving).iter().sum()
}

/// One run of a bogie on a uniform track: the plan's own kernel and the bogie's cross kernels.
/// With `whole_history` false only the summary is wanted: the loads are convolved over its steady
/// passages alone (their history is 0 before), only the columns the summary reads are kept (in
/// this thread's pooled buffers, as a one-wheel summary run's), and the history returned is empty.
pub(crate) fn solve(
    problem: &Problem,
    method: &Method,
    own: &ContactKernel,
    cross: &CrossKernels,
    whole_history: bool,
    asked: LoadSet,
) -> Result<Solution> {
    let setup = problem.bogie.as_ref().expect("a bogie run");
    check_horizon(&own.moving, problem, method)?;
    if cross.axle_spacing_m.to_bits() != setup.bogie.axle_spacing_m.to_bits() {
        return Err(Error::PlanMismatch {
            field: "axle_spacing_m".to_string(),
            plan: cross.axle_spacing_m.shown(),
            run: setup.bogie.axle_spacing_m.shown(),
        });
    }
    match method.solver {
        SolverMethod::Literal => {
            let make = |(k, sign): (&ContactKernel, f64)| Signed { inner: LiteralTrack::new(&k.moving), sign };
            let (ahead, behind) = ((&cross.ahead.0, cross.ahead.1), (&cross.behind.0, cross.behind.1));
            let tracks = [[make((own, 1.0)), make(ahead)], [make(behind), make((own, 1.0))]];
            let rail = UniformRail { own, cross, fast_loads: None, p0: problem.vehicle.static_load_n };
            run(problem, method.time_step_s, setup, tracks, None, &rail, (whole_history, asked))
        }
        SolverMethod::Fast => {
            let make = |(k, sign): (&ContactKernel, f64)| Signed { inner: k.fast_track().clone(), sign };
            let (ahead, behind) = ((&cross.ahead.0, cross.ahead.1), (&cross.behind.0, cross.behind.1));
            let mut tracks = [[make((own, 1.0)), make(ahead)], [make(behind), make((own, 1.0))]];
            // Spans of idle rolling, when every convolution steps them.
            let idle = Idle::DEFAULT;
            let spans = tracks.iter_mut().flatten().all(|t| t.inner.enable_span(idle.span_steps));
            let idle = spans.then_some(idle);
            let p0 = problem.vehicle.static_load_n;
            let rail = UniformRail { own, cross, fast_loads: Some(cross.fast_loads()), p0 };
            run(problem, method.time_step_s, setup, tracks, idle, &rail, (whole_history, asked))
        }
    }
}

/// The rail's side of a bogie's run, by track model (the uniform track's [`UniformRail`], the
/// sleepers' in `track_discrete/bogie.rs`): the rail's deflection under each wheel that the run
/// starts from, and the track loads at the flat wheel after the loop.
pub(crate) trait BogieRail {
    /// The rail's deflection under each wheel (m) in the static start, from both wheels' P0: the
    /// value the convolutions of the forces' deviations are added to.
    fn rail_static(&self) -> [f64; 2];
    /// The track loads at the flat wheel (contact `flat`) from both forces, given as their
    /// deviations from P0 at every node (0 at node 0), at the nodes `wanted` (0 before).
    fn loads(&self, dev_force: &[Vec<f64>; 2], flat: usize, wanted: Wanted) -> AllLoads;
    /// Whether the force's interpolation between the nodes is corrected ([`Quadrature::Corrected`]:
    /// the kernels' taps are exact): then every wheel's and rail's displacement at a contact is
    /// [`Corrected`] as the one wheel's sides are, and the loads after the loop as its loads are
    /// ([`loads_corrected`]).
    fn interpolation_corrected(&self) -> bool {
        false
    }
}

/// A uniform track's rail side: the own kernel, the cross kernels, and the loads by the direct
/// sums or, when `fast_loads` are given, by FFT.
struct UniformRail<'a> {
    own: &'a ContactKernel,
    cross: &'a CrossKernels,
    fast_loads: Option<&'a [FastLoads; 3]>,
    /// P0 (N).
    p0: f64,
}

impl BogieRail for UniformRail<'_> {
    fn interpolation_corrected(&self) -> bool {
        self.cross.quadrature == Quadrature::Corrected
    }

    fn rail_static(&self) -> [f64; 2] {
        let (own, cross, p0) = (self.own, self.cross, self.p0);
        let &[own_steady, ahead_steady, behind_steady] = cross.steady.get_or_init(|| {
            let (ahead, behind) = (&cross.ahead, &cross.behind);
            [steady(&own.moving), ahead.1 * steady(&ahead.0.moving), behind.1 * steady(&behind.0.moving)]
        });
        // The rail's steady deflection under each wheel, from both loads.
        [p0 * (own_steady + ahead_steady), p0 * (own_steady + behind_steady)]
    }

    fn loads(&self, dev_force: &[Vec<f64>; 2], flat: usize, wanted: Wanted) -> AllLoads {
        let (cross, fast_loads, p0) = (self.cross, self.fast_loads, self.p0);
        let other = 1 - flat;
        // The loads at the flat wheel: its own force's and the other's (kernel 1 at the leading
        // wheel, 2 at the trailing one), on the deviations, plus P0 times both kernels' tap sums.
        let theirs = if flat == 0 { 1 } else { 2 };
        let (k0, k1) = (&cross.loads[0], &cross.loads[theirs]);
        let base = |ka: &MovingGreen, kb: &MovingGreen| p0 * (steady(ka) + steady(kb));
        let at_contact = match fast_loads {
            // By FFT: both forces' spectra times their kernels' summed before one inverse
            // transform per load and block.
            Some(f) => {
                let both = f[0].convolve_sum(&dev_force[flat], &f[theirs], &dev_force[other], wanted);
                let add = |y: Option<Vec<f64>>, base: f64| -> Option<Vec<f64>> {
                    let mut y = y?;
                    y.iter_mut().enumerate().for_each(|(n, x)| *x = if n < wanted.from { 0.0 } else { base + *x });
                    Some(y)
                };
                Loads {
                    moment: add(both.moment, base(&k0.moment, &k1.moment)),
                    sleeper: add(both.sleeper, base(&k0.sleeper, &k1.sleeper)),
                    pad: add(both.pad, base(&k0.pad, &k1.pad)),
                    ballast: add(both.ballast, base(&k0.ballast, &k1.ballast)),
                }
            }
            None => {
                let (mine, other_loads) = (direct(k0, &dev_force[flat], wanted), direct(k1, &dev_force[other], wanted));
                let sum = |a: Option<Vec<f64>>, b: &Option<Vec<f64>>, base: f64| -> Option<Vec<f64>> {
                    let (a, b) = (a?, b.as_ref()?);
                    Some(
                        a.into_iter()
                            .zip(b)
                            .enumerate()
                            .map(|(n, (x, y))| if n < wanted.from { 0.0 } else { base + x + y })
                            .collect(),
                    )
                };
                Loads {
                    moment: sum(mine.moment, &other_loads.moment, base(&k0.moment, &k1.moment)),
                    sleeper: sum(mine.sleeper, &other_loads.sleeper, base(&k0.sleeper, &k1.sleeper)),
                    pad: sum(mine.pad, &other_loads.pad, base(&k0.pad, &k1.pad)),
                    ballast: sum(mine.ballast, &other_loads.ballast, base(&k0.ballast, &k1.ballast)),
                }
            }
        };
        AllLoads { at_contact, sleepers: None }
    }
}

/// The bogie's time loop with the convolutions `tracks[i][k]` (at contact i, of contact k's force
/// deviation) and the rail side `rail` (its static deflections and the loads after the loop).
///
/// The contacts' side of the loop is written for N contacts (the vehicle's [`MultiStepper`], N×N
/// convolutions, N excitations, the N×N Newton of [`solve_contacts`]), all in arrays of N on the
/// stack; what it records is the bogie's (the flat wheel, the other, the frame and the body).
///
/// When the rail side asks for it ([`BogieRail::interpolation_corrected`]), the force's
/// interpolation is corrected as for one wheel: each convolution is [`Corrected`] (the correction
/// is linear, so correcting each of a wheel's convolutions corrects their sum), each wheel's
/// displacement by its own [`Correction`] (the vehicle's N contacts), and the loads after the loop
/// by [`loads_corrected`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn run<T: SpanSide<At = RailAt>, R: BogieRail, const N: usize>(
    problem: &Problem,
    dt: f64,
    setup: &BogieSetup,
    tracks: [[T; N]; N],
    idle: Option<Idle>,
    rail: &R,
    (whole_history, asked): (bool, LoadSet),
) -> Result<Solution> {
    if rail.interpolation_corrected() {
        let tracks = tracks.map(|row| row.map(Corrected::new));
        return run_with(problem, dt, setup, tracks, idle, rail, (whole_history, asked), true);
    }
    run_with(problem, dt, setup, tracks, idle, rail, (whole_history, asked), false)
}

/// [`run`], the wheels' displacements corrected for the force's interpolation when `corrected`
/// (the tracks given are then [`Corrected`] already).
#[allow(clippy::too_many_arguments)]
fn run_with<T: SpanSide<At = RailAt>, R: BogieRail, const N: usize>(
    problem: &Problem,
    dt: f64,
    setup: &BogieSetup,
    mut tracks: [[T; N]; N],
    idle: Option<Idle>,
    rail: &R,
    (whole_history, asked): (bool, LoadSet),
    corrected: bool,
) -> Result<Solution> {
    let body = setup.bogie.multibody().expect("a validated bogie");
    let p0 = problem.vehicle.static_load_n;
    let c_h = problem.hertz_constant_n_m1_5;
    let v = problem.speed_m_s;
    let flat = setup.flat_wheel.contact();
    let other = 1 - flat;
    assert_eq!(body.contacts(), N, "one row of convolutions per contact");
    let mut vehicle = MultiStepper::new(&body, dt, p0, &[p0; N]);
    // Each wheel's interpolation correction (used when `corrected`).
    let mut wheel_correction = [Correction::new(); N];
    if let Some(idle) = idle {
        vehicle.enable_span(idle.span_steps);
    }
    // The rail's deflection under each wheel, from both loads, and the static Hertz deflection:
    // the static state the deviations are taken from.
    let rail_static = rail.rail_static();
    let delta_static = (p0 / c_h).powf(2.0 / 3.0);
    let wheel_static = [rail_static[0] + delta_static, rail_static[1] + delta_static];
    let frame_static = 0.5 * (wheel_static[0] + wheel_static[1]);
    let pitch_static = (wheel_static[0] - wheel_static[1]) / setup.bogie.axle_spacing_m;
    // Each contact's excitation: the flat wheel's tread, the other wheel round, both on the one
    // rail at their own positions (the trailing wheel a behind the leading one).
    let at_zero = [0.0, -setup.bogie.axle_spacing_m];
    let excitations: [Excitation; N] = std::array::from_fn(|i| {
        let mut e = problem.excitation.clone();
        if i != flat {
            e.flat.shape = crate::flat::FlatShape::None;
            e.outline = None;
        }
        e.contact_at_zero_m = at_zero[i];
        e
    });
    let excite = |i: usize, t: f64| {
        let e = &excitations[i];
        e.at(t, e.contact_position_m(t, v), v)
    };

    let end = problem.end_time_s();
    let steps = (end / dt - 1e-9).ceil() as usize;
    let mut h = History::default();
    let mut b = BogieHistory::default();
    let bound = 1.0e3 * p0;
    let mut force = [p0; N];
    let mut dev_force: [Vec<f64>; 2] = [take_buffer(steps + 1), take_buffer(steps + 1)];
    if whole_history {
        for v in h.columns_mut().into_iter().chain(b.columns_mut()) {
            v.reserve_exact(steps + 1);
        }
    } else {
        // Only what the summary and the spans read: both forces and the flat wheel's δ.
        h.contact_force_n = take_buffer(steps + 1);
        h.hertz_deflection_m = take_buffer(steps + 1);
        b.other_wheel_contact_force_n = take_buffer(steps + 1);
    }
    // Each contact's Hertz deflection at the last two nodes, and the steps between them: the
    // next one's guess is their linear extrapolation, as for one wheel.
    let (mut deflection, mut deflection_before) = ([delta_static; N], [delta_static; N]);
    let mut last_len = 1;
    // One node's recorded values: t, the two forces, the flat wheel's z, w, z_r and δ, then the
    // other wheel's z and w, the frame's bounce, pitch, the body, and the flat wheel's η.
    let node = |t: f64, p: &[f64], z: &[f64], w: &[f64], (zr, eta): (f64, f64), delta: f64| -> [f64; 13] {
        [
            t,
            p[flat],
            p[other],
            wheel_static[flat] + z[flat],
            rail_static[flat] + w[flat],
            zr,
            delta,
            wheel_static[other] + z[other],
            rail_static[other] + w[other],
            frame_static + z[bogie_dof::FRAME],
            pitch_static + z[bogie_dof::PITCH],
            frame_static + z[bogie_dof::BODY],
            eta,
        ]
    };
    let push = |h: &mut History, b: &mut BogieHistory, dev: &mut [Vec<f64>; 2], x: [f64; 13]| {
        h.contact_force_n.push(x[1]);
        b.other_wheel_contact_force_n.push(x[2]);
        h.hertz_deflection_m.push(x[6]);
        dev[flat].push(x[1] - p0);
        dev[other].push(x[2] - p0);
        if !whole_history {
            return;
        }
        h.t_s.push(x[0]);
        h.wheel_displacement_m.push(x[3]);
        h.rail_displacement_m.push(x[4]);
        h.flat_drop_m.push(x[5]);
        b.other_wheel_displacement_m.push(x[7]);
        b.other_wheel_rail_displacement_m.push(x[8]);
        b.bogie_displacement_m.push(x[9]);
        b.bogie_pitch_rad.push(x[10]);
        h.body_displacement_m.push(x[11]);
        h.rail_height_m.push(x[12]);
    };
    let mut last = node(0.0, &force, &[0.0; 5], &[0.0; N], excite(flat, 0.0), delta_static);
    push(&mut h, &mut b, &mut dev_force, last);
    // Consecutive single steps on which both forces were smooth (see [`Idle`]).
    let mut quiet = 0;
    let mut solved = 0;
    let mut n = 1;
    while n <= steps {
        let span = idle.filter(|idle| {
            n + idle.span_steps <= steps + 1
                && span_fits(
                    problem,
                    &excitations,
                    &[&h.contact_force_n, &b.other_wheel_contact_force_n],
                    *idle,
                    n - 1,
                    quiet,
                    dt,
                )
        });
        let len = span.map_or(1, |idle| idle.span_steps);
        let t = (n - 1 + len) as f64 * dt;
        let excitation: [(f64, f64); N] = std::array::from_fn(|i| excite(i, t));
        // δ_i = δ0 + z_i − w_i − z_r,i + η_i, with z_i and w_i affine in the next forces:
        // D_i − Σ_k c_ik·P_k.
        let mut wheel_free = [0.0; N];
        let wheel_compliance = vehicle.predict_into(span.is_some(), &mut wheel_free);
        // Each wheel's prediction corrected (at every node but a span's end), as (5/6)·ũ + k.
        let mut wheel_scale = [1.0; N];
        if corrected && span.is_none() {
            for i in 0..N {
                if let Some((w, k)) = wheel_correction[i].affine() {
                    wheel_free[i] = w * wheel_free[i] + k;
                    wheel_scale[i] = w;
                }
            }
        }
        let mut d = [0.0; N];
        let mut c = [[0.0; N]; N];
        for i in 0..N {
            let (zr, eta) = excitation[i];
            let mut rail_free = 0.0;
            for k in 0..N {
                let pr = if span.is_some() { tracks[i][k].predict_span() } else { tracks[i][k].predict() };
                rail_free += pr.at_zero_force_m - pr.compliance_m_n * p0;
                c[i][k] = wheel_scale[i] * wheel_compliance[i * N + k] + pr.compliance_m_n;
            }
            d[i] = delta_static + wheel_free[i] - rail_free - zr + eta;
        }
        if !(d.iter().chain(c.as_flattened()).all(|x| x.is_finite()) && (0..N).all(|i| c[i][i] > 0.0)) {
            return Err(Error::Diverged {
                time_s: t,
                what: format!("the contact equations' terms are {d:?} m and {c:?} m/N"),
            });
        }
        let ratio = len as f64 / last_len as f64;
        let guess: [f64; N] = std::array::from_fn(|i| {
            let (now, before) = (deflection[i], deflection_before[i]);
            if before > 0.0 {
                now + (now - before) * ratio
            } else {
                now
            }
        });
        solve_contacts(&d, c.as_flattened(), c_h, &guess, &mut force)
            .map_err(|iterations| Error::NotConverged { time_s: t, iterations })?;
        if !force.iter().all(|p| p.is_finite() && *p < bound) {
            return Err(Error::Diverged { time_s: t, what: format!("contact forces {force:?} N") });
        }
        // Every degree of freedom's displacement (the bogie's: the two wheels, the frame's bounce
        // and pitch, the body), the wheels' corrected when `corrected`.
        let mut z = [0.0; bogie_dof::BODY + 1];
        z.copy_from_slice(if span.is_some() { vehicle.advance_span(&force) } else { vehicle.advance(&force) });
        if corrected {
            for (zi, correction) in z.iter_mut().zip(&mut wheel_correction) {
                if span.is_some() {
                    correction.restart(*zi);
                } else {
                    *zi = correction.correct(*zi);
                }
            }
        }
        let mut w = [0.0; N];
        for (i, row) in tracks.iter_mut().enumerate() {
            for (tr, p) in row.iter_mut().zip(force) {
                w[i] += if span.is_some() { tr.advance_span(p - p0) } else { tr.advance(p - p0) }.rail_m;
            }
        }
        deflection_before = deflection;
        deflection = std::array::from_fn(|i| d[i] - (0..N).map(|k| c[i][k] * force[k]).sum::<f64>());
        let delta = deflection[flat];
        let now = node(t, &force, &z, &w, excitation[flat], delta);
        // Inside a span the forces are linear, as both sides took them; the other values are
        // recorded on the same line (those nodes were never solved), z_r and η are 0 throughout.
        for i in 1..len {
            let f = i as f64 / len as f64;
            let mut x: [f64; 13] = std::array::from_fn(|k| last[k] + f * (now[k] - last[k]));
            x[0] = (n - 1 + i) as f64 * dt;
            push(&mut h, &mut b, &mut dev_force, x);
        }
        push(&mut h, &mut b, &mut dev_force, now);
        if let (Some(idle), 1) = (idle, len) {
            // h²|P''|/8 over a span from this step's second difference, for both forces.
            let m = idle.span_steps as f64;
            let smooth = [&h.contact_force_n, &b.other_wheel_contact_force_n].iter().all(|p| {
                let k = p.len() - 1;
                let second = if k >= 2 { (p[k] - 2.0 * p[k - 1] + p[k - 2]).abs() } else { f64::INFINITY };
                idle.within(second * m * m / 8.0, p0) && p[k] > 0.0
            });
            quiet = if smooth { quiet + 1 } else { 0 };
        }
        solved += 1;
        last = now;
        last_len = len;
        n += len;
    }
    let windows = Windows::new(
        h.contact_force_n.len(),
        dt,
        problem.flat().first_time_s,
        problem.revolution_s(),
        problem.flat().length_m / problem.speed_m_s,
    );
    let wanted = Wanted { from: if whole_history { 0 } else { windows.steady.start }, loads: asked };
    let loads = if corrected {
        loads_corrected(wanted, |wanted| rail.loads(&dev_force, flat, wanted))
    } else {
        rail.loads(&dev_force, flat, wanted)
    };
    let other_steady = windows.steady.clone();
    let mut summary: Summary =
        summarize(problem, dt, &h.contact_force_n, &h.hertz_deflection_m, &loads, windows, at_zero[flat]);
    summary.other_wheel_peak_force_n = refined_extreme(dt, &b.other_wheel_contact_force_n, other_steady.clone(), 1.0).0;
    summary.other_wheel_min_force_n = refined_extreme(dt, &b.other_wheel_contact_force_n, other_steady, -1.0).0;
    dev_force.into_iter().for_each(give_column);
    if whole_history {
        h.put_loads(loads);
        h.bogie = Some(b);
    } else {
        loads.recycle();
        for v in [&mut h.contact_force_n, &mut h.hertz_deflection_m, &mut b.other_wheel_contact_force_n] {
            give_column(std::mem::take(v));
        }
    }
    Ok(Solution { history: h, summary, solved_steps: solved })
}
