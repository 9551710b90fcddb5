//! The shared time loop of eq. 22-23 ([`run`]): at each node the two sides' predictions, the Hertz
//! law closed by one scalar equation ([`super::solve_contact`]), and, for the fast method, spans of
//! idle rolling ([`Idle`]); once the loop is done, the track loads and the summary.

use super::contact::solve_contact;
use super::loads::{LoadSet, TrackLoads, Wanted};
use super::record::{Record, Step};
use super::sides::{Idle, Sides};
use super::summary::summarize;
use crate::error::{Error, Result, Shown};
use crate::problem::Problem;
use crate::solution::{Summary, Windows};
#[cfg(test)]
use {
    super::loads::NoLoads,
    super::sides::{EveryNode, Side, SpanSide, WithSpans},
    crate::side::{RailAt, VehicleAt},
    crate::solution::{History, Solution},
};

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
        // The wheel's drop, and the rail's height at the contact (x_c = V·t for the one wheel).
        let (zr, eta) = problem.excitation.at(t, v * t, v);
        // δ = z_w − w − z_r + η = D − c·P.
        let d = wheel.at_zero_force_m - rail.at_zero_force_m - zr + eta;
        let c = wheel.compliance_m_n + rail.compliance_m_n;
        if !(d.is_finite() && c.is_finite() && c > 0.0) {
            return Err(Error::Diverged {
                time_s: t,
                what: format!("the contact equation's terms are {} m and {} m/N", d.shown(), c.shown()),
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
            return Err(Error::Diverged { time_s: t, what: format!("contact force {} N", p.shown()) });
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
            rail_height_m: eta,
        };
        // The nodes inside a span: P linear between its ends, as both sides took it; δ and the
        // displacements recorded as the straight line too (the vehicle's exact response to a
        // linear force is not quite linear, but those nodes were never solved). z_r and η are 0 at
        // both ends and in between (`span_fits`), so the line holds them exactly.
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
        Wanted { from: 0, loads: LoadSet::ALL }
    } else {
        Wanted { from: w.steady.start, loads: LoadSet::SUMMARY }
    };
    let loads = loads.convolve(p, wanted);
    let summary = summarize(problem, dt, p, delta, &loads, w, problem.excitation.contact_at_zero_m);
    record.put_loads(loads);
    Ok(Run { record, summary, solved_steps: solved })
}

/// What the time loop gives: the record, its summary and how many nodes it solved.
pub(crate) struct Run<R> {
    pub(crate) record: R,
    pub(crate) summary: Summary,
    pub(crate) solved_steps: usize,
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
    problem.excitation.quiet_between(t, t + (2 * m) as f64 * dt, problem.speed_m_s)
}

/// The passages' windows of a run of `n` samples.
fn windows(problem: &Problem, dt: f64, n: usize) -> Windows {
    let flat = problem.flat();
    Windows::new(n, dt, flat.first_time_s, problem.revolution_s(), flat.length_m / problem.speed_m_s)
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
