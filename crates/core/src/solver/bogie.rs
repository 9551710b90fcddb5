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
//! The run starts from the static equilibrium under both wheels: every convolution runs on the
//! forces' deviation from P0, the rail's steady deflection under both loads (the sum of the taps
//! times P0) and the static Hertz deflection (P0/C_H)^(2/3) added back, so each wheel carries P0
//! at t = 0 and the run is quiet until the flat.

use super::contact::solve_contacts;
use super::loads::{convolve_direct, AllLoads, Loads, SleeperLoads};
use super::model::{check_horizon, ContactKernel};
use super::summary::summarize;
use super::track_fast::{FastTrack, FitSettings};
use super::track_literal::{product_rule_taps, LiteralTrack};
use super::Side;
use crate::error::{Error, Result, Shown};
use crate::problem::{BogieSetup, Method, Problem, SolverMethod};
use crate::side::RailAt;
use crate::solution::{refined_extreme, BogieHistory, History, Solution, Summary, Windows};
use crate::track::{MovingGreen, Response, TrackGreen};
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
    /// g(V·s + a, s): at the leading wheel from the trailing wheel's force, with its fast form.
    ahead: ContactKernel,
    /// g(V·s − a, s): at the trailing wheel from the leading wheel's force, with its fast form.
    behind: ContactKernel,
    /// The loads at a wheel from its own force (the full kernels, with their causal mirror).
    own_loads: Vec<MovingGreen>,
    /// The loads at the leading wheel from the trailing one's force (offset +a).
    loads_ahead: Vec<MovingGreen>,
    /// The loads at the trailing wheel from the leading one's force (offset −a).
    loads_behind: Vec<MovingGreen>,
    /// The tap sums of the own and the cross displacement kernels: the rail's steady deflection
    /// per newton under a wheel from its own load and from the other's (m/N).
    steady: OnceLock<[f64; 3]>,
}

impl CrossKernels {
    /// The kernels of a bogie of axle spacing `axle_spacing_m` at this speed, Δt and horizon.
    pub(crate) fn new(green: &TrackGreen, speed_m_s: f64, dt_s: f64, horizon_s: f64, axle_spacing_m: f64) -> Self {
        let settings = FitSettings::for_track(green.track());
        let one = |offset: f64| {
            let k = green.moving_at_offset(&[Response::RailDisplacement], speed_m_s, dt_s, horizon_s, offset);
            ContactKernel::new(k.into_iter().next().expect("one kernel"), settings)
        };
        CrossKernels {
            axle_spacing_m,
            ahead: one(axle_spacing_m),
            behind: one(-axle_spacing_m),
            own_loads: green.moving_responses(&LOADS, speed_m_s, dt_s, horizon_s),
            loads_ahead: green.moving_at_offset(&LOADS, speed_m_s, dt_s, horizon_s, axle_spacing_m),
            loads_behind: green.moving_at_offset(&LOADS, speed_m_s, dt_s, horizon_s, -axle_spacing_m),
            steady: OnceLock::new(),
        }
    }

    /// Fits the fast convolutions now (see [`super::SpeedPlan::prepare`]).
    pub(crate) fn prepare(&self) {
        self.ahead.fast_track();
        self.behind.fast_track();
    }
}

/// The tap sum of a kernel: its steady response per newton of a constant force (m/N).
fn steady(moving: &MovingGreen) -> f64 {
    product_rule_taps(moving).iter().sum()
}

/// One run of a bogie on a uniform track: the plan's own kernel and the bogie's cross kernels.
pub(crate) fn solve(problem: &Problem, method: &Method, own: &ContactKernel, cross: &CrossKernels) -> Result<Solution> {
    let setup = problem.bogie.as_ref().expect("a bogie run");
    check_horizon(&own.moving, method)?;
    if cross.axle_spacing_m.to_bits() != setup.bogie.axle_spacing_m.to_bits() {
        return Err(Error::PlanMismatch {
            field: "axle_spacing_m".to_string(),
            plan: cross.axle_spacing_m.shown(),
            run: setup.bogie.axle_spacing_m.shown(),
        });
    }
    match method.solver {
        SolverMethod::Literal => {
            let make = |k: &ContactKernel| LiteralTrack::new(&k.moving);
            let tracks = [[make(own), make(&cross.ahead)], [make(&cross.behind), make(own)]];
            run(problem, method.time_step_s, setup, tracks, own, cross)
        }
        SolverMethod::Fast => {
            let make = |k: &ContactKernel| k.fast_track().clone();
            let tracks: [[FastTrack; 2]; 2] = [[make(own), make(&cross.ahead)], [make(&cross.behind), make(own)]];
            run(problem, method.time_step_s, setup, tracks, own, cross)
        }
    }
}

/// The bogie's time loop with the convolutions `tracks[i][k]` (at contact i, of contact k's force
/// deviation).
fn run<T: Side<At = RailAt>>(
    problem: &Problem,
    dt: f64,
    setup: &BogieSetup,
    mut tracks: [[T; 2]; 2],
    own: &ContactKernel,
    cross: &CrossKernels,
) -> Result<Solution> {
    let body = setup.bogie.multibody().expect("a validated bogie");
    let p0 = problem.vehicle.static_load_n;
    let c_h = problem.hertz_constant_n_m1_5;
    let v = problem.speed_m_s;
    let flat = setup.flat_wheel.contact();
    let other = 1 - flat;
    let mut vehicle = MultiStepper::new(&body, dt, p0, &[p0, p0]);
    let &[own_steady, ahead_steady, behind_steady] =
        cross.steady.get_or_init(|| [steady(&own.moving), steady(&cross.ahead.moving), steady(&cross.behind.moving)]);
    // The rail's steady deflection under each wheel, from both loads, and the static Hertz
    // deflection: the static state the deviations are taken from.
    let rail_static = [p0 * (own_steady + ahead_steady), p0 * (own_steady + behind_steady)];
    let delta_static = (p0 / c_h).powf(2.0 / 3.0);
    let wheel_static = [rail_static[0] + delta_static, rail_static[1] + delta_static];
    let frame_static = 0.5 * (wheel_static[0] + wheel_static[1]);
    let pitch_static = (wheel_static[0] - wheel_static[1]) / setup.bogie.axle_spacing_m;

    let end = problem.end_time_s();
    let steps = (end / dt - 1e-9).ceil() as usize;
    let mut h = History::default();
    let mut b = BogieHistory::default();
    let bound = 1.0e3 * p0;
    let mut force = [p0, p0];
    let mut dev_force: [Vec<f64>; 2] = [Vec::with_capacity(steps + 1), Vec::with_capacity(steps + 1)];
    let record =
        |h: &mut History, b: &mut BogieHistory, t: f64, p: [f64; 2], z: &[f64], w: [f64; 2], zr: f64, delta: f64| {
            h.t_s.push(t);
            h.contact_force_n.push(p[flat]);
            h.wheel_displacement_m.push(wheel_static[flat] + z[flat]);
            h.body_displacement_m.push(frame_static + z[bogie_dof::BODY]);
            h.rail_displacement_m.push(rail_static[flat] + w[flat]);
            h.flat_drop_m.push(zr);
            h.hertz_deflection_m.push(delta);
            b.other_wheel_contact_force_n.push(p[other]);
            b.other_wheel_displacement_m.push(wheel_static[other] + z[other]);
            b.other_wheel_rail_displacement_m.push(rail_static[other] + w[other]);
            b.bogie_displacement_m.push(frame_static + z[bogie_dof::FRAME]);
            b.bogie_pitch_rad.push(pitch_static + z[bogie_dof::PITCH]);
        };
    record(&mut h, &mut b, 0.0, force, &[0.0; 5], [0.0; 2], problem.flat.drop_at(0.0, v), delta_static);
    for q in &mut dev_force {
        q.push(0.0);
    }
    for n in 1..=steps {
        let t = n as f64 * dt;
        let pv = vehicle.predict();
        let pr = [[tracks[0][0].predict(), tracks[0][1].predict()], [tracks[1][0].predict(), tracks[1][1].predict()]];
        let zr = problem.flat.drop_at(t, v);
        // δ_i = δ0 + z_i − w_i − z_r,i, with z_i and w_i affine in the next forces: D_i − Σ_k c_ik·P_k.
        let mut d = [0.0; 2];
        let mut c = [0.0; 4];
        for i in 0..2 {
            let excitation = if i == flat { zr } else { 0.0 };
            let rail_free: f64 = (0..2).map(|k| pr[i][k].at_zero_force_m - pr[i][k].compliance_m_n * p0).sum();
            d[i] = delta_static + pv.at_zero_force_m[i] - rail_free - excitation;
            for k in 0..2 {
                c[2 * i + k] = pv.compliance_m_n[(i, k)] + pr[i][k].compliance_m_n;
            }
        }
        if !(d.iter().chain(&c).all(|x| x.is_finite()) && c[0] > 0.0 && c[3] > 0.0) {
            return Err(Error::Diverged {
                time_s: t,
                what: format!("the contact equations' terms are {d:?} m and {c:?} m/N"),
            });
        }
        solve_contacts(&d, &c, c_h, &mut force).map_err(|iterations| Error::NotConverged { time_s: t, iterations })?;
        if !force.iter().all(|p| p.is_finite() && *p < bound) {
            return Err(Error::Diverged { time_s: t, what: format!("contact forces {force:?} N") });
        }
        let z = vehicle.advance(&force);
        let mut w = [0.0; 2];
        for (i, row) in tracks.iter_mut().enumerate() {
            w[i] = row.iter_mut().zip(force).map(|(tr, p)| tr.advance(p - p0).rail_m).sum();
        }
        let delta = d[flat] - c[2 * flat] * force[0] - c[2 * flat + 1] * force[1];
        for (q, p) in dev_force.iter_mut().zip(force) {
            q.push(p - p0);
        }
        record(&mut h, &mut b, t, force, z.as_slice(), w, zr, delta);
    }
    let windows = Windows::new(
        h.t_s.len(),
        dt,
        problem.flat.first_time_s,
        problem.revolution_s(),
        problem.flat.length_m / problem.speed_m_s,
    );
    let cross_loads = if flat == 0 { &cross.loads_ahead } else { &cross.loads_behind };
    let load = |r: usize| -> Vec<f64> {
        let mine = convolve_direct(&cross.own_loads[r], &dev_force[flat], 0);
        let theirs = convolve_direct(&cross_loads[r], &dev_force[other], 0);
        let base = p0 * (steady(&cross.own_loads[r]) + steady(&cross_loads[r]));
        mine.iter().zip(&theirs).map(|(a, b)| base + a + b).collect()
    };
    let loads = AllLoads {
        at_contact: Loads { moment: load(0), sleeper: load(1), pad: load(2), ballast: load(3) },
        sleepers: SleeperLoads::unknown(h.t_s.len()),
    };
    let other_steady = windows.steady.clone();
    let mut summary: Summary = summarize(problem, dt, &h.contact_force_n, &h.hertz_deflection_m, &loads, windows);
    summary.other_wheel_peak_force_n = refined_extreme(dt, &b.other_wheel_contact_force_n, other_steady.clone(), 1.0).0;
    summary.other_wheel_min_force_n = refined_extreme(dt, &b.other_wheel_contact_force_n, other_steady, -1.0).0;
    h.rail_bending_moment_nm = loads.at_contact.moment;
    h.sleeper_displacement_m = loads.at_contact.sleeper;
    h.pad_force_n_m = loads.at_contact.pad;
    h.ballast_force_n_m = loads.at_contact.ballast;
    h.rail_seat_force_n = loads.sleepers.rail_seat;
    h.sleeper_ballast_force_n = loads.sleepers.ballast;
    h.bogie = Some(b);
    Ok(Solution { history: h, summary, solved_steps: steps })
}
