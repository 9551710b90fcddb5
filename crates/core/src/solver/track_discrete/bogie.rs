//! A bogie on discrete sleepers: two wheels on one rail, each rail-side convolution time-variant.
//!
//! The contacts are the bogie's (0 the leading wheel at x = V·t, 1 the trailing one at V·t − a).
//! The rail under wheel i from wheel k's force is, as for one wheel, a sum over the force's nodes
//! of a kernel over a bay at the node's place: K^{ik}_{n,m} = h^{ik}((n − m)Δt; ξ_k(m)), ξ_k(m) the
//! source wheel's position when it applied the force.
//! - The own kernels h^{00} = h^{11} are the one wheel's bay kernel ([`DiscretePlan::displacement`]),
//!   each wheel at its own place in the bay (the trailing wheel's placement shifted by −a).
//! - The cross kernels are the same transform at a receiver a ahead of the force (h^{01}: the
//!   trailing wheel's force at ξ seen at the leading wheel, ξ + a + V·s) or a behind it (h^{10}:
//!   the leading wheel's force at ξ + V·s − a), tabulated across the bay as the own kernel is
//!   ([`BAY_POSITIONS`], the same frequency rule and refinement:
//!   [`DiscreteTrack::causal_contact_greens_at`]), and placed by the source's spot.
//!
//! Each is convolved by the method's own sum: the literal method's time-variant direct sum, or the
//! fast method's partitioned FFT with a direct head ([`super::fft`]); the two agree to rounding.
//! The vehicle, the coupled contact solve and the summary are the uniform track's bogie loop
//! ([`crate::solver::bogie::run`]); this file is its rail side ([`BogieRail`]).
//!
//! **The static start.** On sleepers the rail's deflection under a constant moving load is not
//! constant: it depends on where the load is in its bay. Each convolution runs on the whole force
//! with a history of P0 before t = 0 (N + 2 nodes, N the kernels' lags, so that the sums at t ≥ 0
//! see only P0 before): both wheels have rolled at P0 forever, and the rail under each at t = 0
//! is both loads' deflection at their places. The loop sees the deviation from that value, and
//! the vehicle starts in equilibrium on it: both wheels carry P0 at t = 0, and from then on the
//! wheels ride over the sleepers (the force's ripple at V/d, as the reference's).
//!
//! **The time quadrature** is the plan's ([`DiscretePlan::time_quadrature`], the run's): with the
//! corrected one every kernel here is tabulated for its exact taps as the one wheel's are
//! ([`DiscreteTrack::with_quadrature`]), and the loop corrects the force's interpolation at both
//! wheels and in the moment ([`BogieRail::interpolation_corrected`]); by the product rule they are
//! their samples, bit for bit as before.
//!
//! **The loads at the flat wheel** carry both forces: the bending moment, its own force's sum on
//! the moment's bay kernel and the other's on the cross moment kernel; the sleepers' rail-seat and
//! ballast forces, each reported sleeper's (the four nearest the flat wheel, as for one wheel)
//! from both wheels' forces, the largest of them at each step. The sleepers' kernels are tabulated
//! over the sleepers both wheels' forces reach ([`BogieBay`]). The literal method sums them
//! directly; the fast method as it does the one wheel's (`sleeper_fit.rs`): a direct head and the
//! bodies' exponential recursions, per sleeper and per wheel, each wheel's forces at its own
//! places. The bodies are fitted on the poles of the track's own fit (the one wheel's sleepers:
//! the same free response), only each row's amplitudes per bogie, to the same error bound
//! ([`super::SleeperFits`]); a track with no such fit takes the literal sums.

use super::{
    at_offset_zero, fft, next_position, sleeper_fit, sleepers, time_variant_sum, BackToFront, BayKernel,
    DiscreteLiteral, DiscretePlan, Placed, Placement, SleeperFits, SleeperLoads, BAY_POSITIONS, FREQUENCY_REFINEMENT,
    MAX_TAIL_RATIO, REPORTED_SLEEPERS, TABULATED_SLEEPERS,
};
use crate::error::{Error, Result, Shown};
use crate::problem::{Method, Problem, SolverMethod};
use crate::side::{Prediction, RailAt};
use crate::solution::Solution;
use crate::solver::bogie::{run, BogieRail};
use crate::solver::loads::{AllLoads, LoadSet, Loads, Wanted};
use crate::solver::model::check_tail;
use crate::solver::{Side, SpanSide};
use crate::track::discrete::{ContactQuantity, DiscreteTrack, FrequencyGrid, FrequencyRule};
use crate::track::{Quadrature, Track};
use sleeper_fit::SleeperSet;
use std::sync::{Arc, Mutex, OnceLock};

/// A bogie's kernels on sleepers beyond the one wheel's plan ([`DiscretePlan`]): the rail's
/// displacement and bending moment at a receiver a ahead of and a behind the force, across a bay,
/// and the sleepers' force kernels over the sleepers both wheels' forces reach.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct BogieBay {
    /// a (m).
    pub(crate) axle_spacing_m: f64,
    /// The displacement and the moment at ξ + a + V·s (at the leading wheel from the trailing
    /// wheel's force at ξ).
    ahead: [BayKernel; 2],
    /// The same at ξ − a + V·s (at the trailing wheel from the leading wheel's force).
    behind: [BayKernel; 2],
    /// The rail-seat and ballast forces of the tabulated sleepers (numbered from the sleeper behind
    /// the force), row position·S + (the sleeper's index), S = `sleeper_count`, back to front.
    rail_seat: BackToFront,
    ballast: BackToFront,
    /// Sleeper `first_sleeper + r`'s index among them, for r = 0.. (−1: not tabulated).
    index: Vec<i32>,
    first_sleeper: i64,
    sleeper_count: usize,
    positions: usize,
    /// The sleepers (numbered from the one behind the force) that one wheel's forces reach: its
    /// own (the one wheel's), and the other wheel's from behind and from ahead.
    reaches: [(i64, i64); 3],
    /// What the sleepers' kernels were tabulated for: they and their fits depend on nothing else.
    key: FitKey,
    /// The fast method's fits of the sleepers' kernels, made on first use (or found made).
    fits: SharedFits,
}

/// What a bogie's sleeper kernels depend on: the track (its sleepers at offset 0), Δt, the
/// horizon, the frequency grid, the positions per bay, the axle spacing and the time quadrature
/// they are tabulated for (not the speed).
#[derive(Debug, Clone, PartialEq)]
struct FitKey {
    track: Track,
    dt_s: f64,
    horizon_s: f64,
    grid_hz: (f64, f64),
    positions: usize,
    axle_spacing_m: f64,
    quadrature: Quadrature,
}

/// A bogie's sleeper fits, shared by every plan of the same [`FitKey`] (a sweep's speeds): they
/// follow from the kernels, so they take no part in comparing two bays.
#[derive(Debug, Clone, Default)]
struct SharedFits(OnceLock<Fits>);

/// A fit made, or why there is none.
type Fits = Arc<std::result::Result<SleeperFits, String>>;

impl PartialEq for SharedFits {
    fn eq(&self, _: &SharedFits) -> bool {
        true
    }
}

/// The bogie sleeper fits made lately in this process, by what their kernels were made for: the
/// kernels do not depend on the speed, so a sweep's speeds on one track and bogie share one fit
/// (about 3 s to make) instead of making it per speed. The last [`KEPT_FITS`] are kept.
fn made_fits() -> &'static Mutex<Vec<(FitKey, Fits)>> {
    static MADE: OnceLock<Mutex<Vec<(FitKey, Fits)>>> = OnceLock::new();
    MADE.get_or_init(|| Mutex::new(Vec::new()))
}

/// How many bogies' sleeper fits [`made_fits`] keeps (each about 2.5 MB).
const KEPT_FITS: usize = 4;

impl BogieBay {
    /// Tabulates a bogie's kernels on `track` (discrete) for axle spacing `axle_spacing_m`, at the
    /// plan's speed, Δt, horizon and positions per bay, on the frequency grid (f_max, df) (errors
    /// name the field, as [`DiscretePlan::new`]).
    pub(crate) fn new(
        track: &Track,
        plan: &DiscretePlan,
        horizon_s: f64,
        (max_frequency_hz, frequency_step_hz): (f64, f64),
        axle_spacing_m: f64,
    ) -> Result<BogieBay> {
        let Some(s) = sleepers(track) else {
            return Err(Error::invalid("support", "\"continuous\"", "a bogie's kernels over a bay need sleepers"));
        };
        let d = s.sleeper_spacing_m;
        let positions = plan.displacement.positions;
        let (v, dt) = (plan.speed_m_s, plan.dt_s);
        // Tabulated for the plan's time quadrature, as its own kernels and the sleepers' are
        // ([`DiscreteTrack::with_quadrature`]): with the corrected one, the samples whose product
        // rule gives the exact taps.
        let quadrature = plan.time_quadrature;
        let discrete = DiscreteTrack::new(*track, d, 0.0)?.with_quadrature(quadrature);
        let xs: Vec<f64> = (0..positions).map(|p| p as f64 / positions as f64 * d).collect();
        // The moving kernels as the one wheel's: edge-corrected, at df / FREQUENCY_REFINEMENT.
        let grid = FrequencyGrid {
            max_frequency_hz,
            frequency_step_hz: frequency_step_hz / FREQUENCY_REFINEMENT,
            rule: FrequencyRule::EdgeCorrected,
        };
        let quantities = [ContactQuantity::Displacement, ContactQuantity::BendingMoment];
        let at = |offset: f64| -> Result<[BayKernel; 2]> {
            let greens = discrete.causal_contact_greens_at(&quantities, v, dt, horizon_s, &grid, &xs, offset)?;
            Ok(<[_; 2]>::try_from(greens).expect("one kernel per quantity").map(|t| {
                let lags = t.samples[0].len();
                BayKernel::new(positions, lags, t.samples.concat())
            }))
        };
        let (ahead, behind) = (at(axle_spacing_m)?, at(-axle_spacing_m)?);
        // The sleepers: the one wheel's, and the same shifted by the spacing either way (the
        // other wheel's sleepers are ⌊a/d⌋ to ⌈a/d⌉ bays from the force's).
        let (lo, hi) = (*TABULATED_SLEEPERS.start(), *TABULATED_SLEEPERS.end());
        let (near, far) = ((axle_spacing_m / d).floor() as i64, (axle_spacing_m / d).ceil() as i64);
        let reaches = [(lo, hi), (lo + near, hi + far), (lo - far, hi - near)];
        let mut list: Vec<i64> = reaches.iter().flat_map(|&(a, b)| a..=b).collect();
        list.sort_unstable();
        list.dedup();
        let (first, last) = (list[0], list[list.len() - 1]);
        let mut index = vec![-1; (last - first + 1) as usize];
        for (i, &j) in list.iter().enumerate() {
            index[(j - first) as usize] = i as i32;
        }
        let trapezoid = FrequencyGrid { max_frequency_hz, frequency_step_hz, rule: FrequencyRule::Trapezoid };
        let g = discrete.causal_sleeper_force_green(dt, horizon_s, &trapezoid, &xs, &list)?;
        let lags = g.rail_seat[0][0].len();
        let rows = |k: &Vec<Vec<Vec<f64>>>| BackToFront::new(k.iter().flatten().map(|r| r.as_slice()), lags);
        Ok(BogieBay {
            axle_spacing_m,
            ahead,
            behind,
            rail_seat: rows(&g.rail_seat),
            ballast: rows(&g.ballast),
            index,
            first_sleeper: first,
            sleeper_count: list.len(),
            positions,
            reaches,
            key: FitKey {
                track: at_offset_zero(track),
                dt_s: dt,
                horizon_s,
                grid_hz: (max_frequency_hz, frequency_step_hz),
                positions,
                axle_spacing_m,
                quadrature,
            },
            fits: SharedFits::default(),
        })
    }

    /// The fast method's fits of the sleepers' kernels, on the poles and the head of the track's
    /// own fit `track_fits` (made on first use, then kept: [`SleeperFits::for_sleepers`]), or
    /// why there are none: then the fast method takes the literal sums for the sleepers.
    pub(crate) fn fits(&self, track_fits: &SleeperFits) -> std::result::Result<&SleeperFits, &str> {
        let make = || {
            let row = |p: usize, r: usize| {
                let i = self.index[r];
                (i >= 0).then(|| p * self.sleeper_count + i as usize)
            };
            let set = SleeperSet {
                rail_seat: &self.rail_seat,
                ballast: &self.ballast,
                positions: self.positions,
                lo: self.first_sleeper,
                count: self.index.len(),
                row: &row,
                // A force above sleeper 0 (position 0): sleeper 0's row.
                static_row: self.sleeper_row(0, 0, 0).expect("the sleeper under the force is tabulated"),
                groups: self
                    .reaches
                    .iter()
                    .map(|&(a, b)| {
                        let rows = (0..self.positions).flat_map(|p| (a..=b).map(move |r| (p, r)));
                        rows.map(|(p, r)| self.sleeper_row(r, 0, p).expect("a reached sleeper is tabulated")).collect()
                    })
                    .collect(),
            };
            track_fits.for_sleepers(&set)
        };
        let shared = self.fits.0.get_or_init(|| {
            // Made while the lock is held: a second thread wanting the same fit waits for it.
            let mut made = made_fits().lock().unwrap_or_else(|e| e.into_inner());
            if let Some((_, fits)) = made.iter().find(|(key, _)| *key == self.key) {
                return fits.clone();
            }
            let fits = Arc::new(make());
            if made.len() == KEPT_FITS {
                made.remove(0);
            }
            made.push((self.key.clone(), fits.clone()));
            fits
        });
        shared.as_ref().as_ref().map_err(String::as_str)
    }

    /// The row of sleeper j's force from a force at `position` behind `sleeper`, if tabulated.
    #[inline(always)]
    fn sleeper_row(&self, j: i64, sleeper: i64, position: usize) -> Option<usize> {
        let r = j - sleeper - self.first_sleeper;
        let i = *self.index.get(usize::try_from(r).ok()?)?;
        (i >= 0).then(|| position * self.sleeper_count + i as usize)
    }
}

/// A convolution of a whole force, started with P0 before t = 0, as the bogie's loop takes it: fed
/// the force's deviation from P0, it gives the rail's deviation from its value at t = 0.
struct FromStatic<S> {
    inner: S,
    /// P0 (N).
    p0: f64,
    /// The rail's value at t = 0 (m).
    at_start_m: f64,
}

impl<S: Side<At = RailAt>> Side for FromStatic<S> {
    type At = RailAt;
    fn predict(&mut self) -> Prediction {
        let p = self.inner.predict();
        Prediction {
            at_zero_force_m: p.at_zero_force_m + p.compliance_m_n * self.p0 - self.at_start_m,
            compliance_m_n: p.compliance_m_n,
        }
    }
    fn advance(&mut self, q: f64) -> RailAt {
        RailAt { rail_m: self.inner.advance(q + self.p0).rail_m - self.at_start_m }
    }
}

/// No spans on sleepers: the loop is given no [`crate::solver::Idle`], so these are never called.
impl<S: Side<At = RailAt>> SpanSide for FromStatic<S> {
    fn predict_span(&mut self) -> Prediction {
        unreachable!("a bogie on sleepers steps no spans")
    }
    fn advance_span(&mut self, _: f64) -> RailAt {
        unreachable!("a bogie on sleepers steps no spans")
    }
}

/// The nodes of P0 before t = 0 for kernels of `lags` samples: N + 2, so that no sum at t ≥ 0
/// reaches the convolution's own first node (its force is 0).
fn history_nodes(lags: usize) -> usize {
    lags + 1
}

/// Starts each convolution with P0 on its nodes before t = 0, and returns them with the rail's
/// value under each wheel at t = 0 (both loads'). The four are stepped in lockstep, as the loop
/// steps them (every prediction of a node before its forces), which sides sharing a force's
/// work need ([`fft::FastPair`]).
fn started<S: Side<At = RailAt>>(
    mut sides: [[S; 2]; 2],
    before: usize,
    p0: f64,
) -> ([[FromStatic<S>; 2]; 2], [f64; 2]) {
    let mut at_start = [[0.0; 2]; 2];
    for _ in 0..before {
        sides.iter_mut().flatten().for_each(|side| {
            side.predict();
        });
        for (side, w) in sides.iter_mut().flatten().zip(at_start.iter_mut().flatten()) {
            *w = side.advance(p0).rail_m;
        }
    }
    let mut i = 0;
    let tracks = sides.map(|row| {
        row.map(|inner| {
            let at_start_m = at_start[i / 2][i % 2];
            i += 1;
            FromStatic { inner, p0, at_start_m }
        })
    });
    let rail = [0, 1].map(|i| tracks[i][0].at_start_m + tracks[i][1].at_start_m);
    (tracks, rail)
}

/// The sleepers' side of a bogie's run: the plan's kernels, the bogie's, and where each wheel's
/// nodes are.
struct SleeperRail<'a> {
    plan: &'a DiscretePlan,
    bay: &'a BogieBay,
    /// Each contact's nodes, from `before` nodes before t = 0.
    placements: [Placement; 2],
    before: usize,
    /// The rail under each wheel at t = 0 (m).
    at_start_m: [f64; 2],
    p0: f64,
    method: SolverMethod,
}

impl BogieRail for SleeperRail<'_> {
    fn interpolation_corrected(&self) -> bool {
        self.plan.time_quadrature == Quadrature::Corrected
    }

    fn rail_static(&self) -> [f64; 2] {
        self.at_start_m
    }

    fn loads(&self, dev_force: &[Vec<f64>; 2], flat: usize, wanted: Wanted) -> AllLoads {
        if !(wanted.loads.bending_moment || wanted.loads.sleeper_forces) {
            return AllLoads { at_contact: Loads::unknown(), sleepers: None };
        }
        let (plan, bay, before) = (self.plan, self.bay, self.before);
        let other = 1 - flat;
        // Each force whole, with its history of P0 (the convolutions' first node 0).
        let whole = |dev: &[f64]| -> Vec<f64> {
            let mut p = vec![self.p0; before + dev.len()];
            p[0] = 0.0;
            for (x, d) in p[before..].iter_mut().zip(dev) {
                *x += d;
            }
            p
        };
        let (p_flat, p_other) = (whole(&dev_force[flat]), whole(&dev_force[other]));
        let positions = plan.moment.positions;
        let placed_flat = Placed::new(self.placements[flat], positions, plan.dt_s, &p_flat);
        let placed_other = Placed::new(self.placements[other], positions, plan.dt_s, &p_other);
        let from = before + wanted.from;
        let len = dev_force[flat].len();
        // Back to the run's nodes, 0 before `from`.
        let trim = |y: Vec<f64>| -> Vec<f64> {
            y.into_iter().skip(before).enumerate().map(|(n, y)| if n < wanted.from { 0.0 } else { y }).collect()
        };
        let mut at_contact = Loads::unknown();
        at_contact.moment = wanted.loads.bending_moment.then(|| {
            // The other wheel's force seen at the flat wheel: a ahead of it when the flat one leads.
            let cross = if flat == 0 { &bay.ahead[1] } else { &bay.behind[1] };
            let convolve = |k: &BayKernel, placed: &Placed| match self.method {
                SolverMethod::Literal => super::convolve(k, placed, from),
                SolverMethod::Fast => fft::convolve(k, placed, from),
            };
            let (mine, theirs) = (convolve(&plan.moment, &placed_flat), convolve(cross, &placed_other));
            trim(mine.into_iter().zip(theirs).map(|(a, b)| a + b).collect())
        });
        if !wanted.loads.sleeper_forces {
            return AllLoads { at_contact, sleepers: None };
        }
        // The fast method's fits, when the track has them (the literal method never makes them).
        let fits = match self.method {
            SolverMethod::Fast => plan.sleepers.fits().ok().and_then(|f| bay.fits(f).ok()),
            SolverMethod::Literal => None,
        };
        // With the corrected quadrature the sleepers' forces convolve each wheel's force with its
        // interpolation corrected, as the one wheel's do (`corrected_force`: the envelope over the
        // sleepers has kinks, so the correction goes on the force, not on the output).
        let corrected: [Vec<f64>; 2];
        let placed_corrected: [Placed; 2];
        let (placed_flat, placed_other) = if self.interpolation_corrected() {
            corrected = [super::corrected_force(&p_flat), super::corrected_force(&p_other)];
            placed_corrected = [
                Placed::new(self.placements[flat], positions, plan.dt_s, &corrected[0]),
                Placed::new(self.placements[other], positions, plan.dt_s, &corrected[1]),
            ];
            (&placed_corrected[0], &placed_corrected[1])
        } else {
            (&placed_flat, &placed_other)
        };
        if let Some(fits) = fits {
            let rows = |j, sleeper, position| bay.sleeper_row(j, sleeper, position);
            let wheels = [placed_flat, placed_other];
            let fast = sleeper_fit::reported_loads_fast(fits, bay.positions, &rows, placed_flat, &wheels, from);
            let sleepers = SleeperLoads { rail_seat: trim(fast.rail_seat), ballast: trim(fast.ballast) };
            return AllLoads { at_contact, sleepers: Some(sleepers) };
        }
        let mut out = SleeperLoads { rail_seat: vec![0.0; len], ballast: vec![0.0; len] };
        for n in wanted.from..len {
            let m = before + n;
            let spot = &placed_flat.spots[m];
            let (mut seat_max, mut ballast_max) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
            for j in REPORTED_SLEEPERS.map(|r| spot.sleeper + r) {
                let [a, b] = sleeper_forces(bay, placed_flat, m, j);
                let [c, d] = sleeper_forces(bay, placed_other, m, j);
                seat_max = seat_max.max(a + c);
                ballast_max = ballast_max.max(b + d);
            }
            out.rail_seat[n] = seat_max;
            out.ballast[n] = ballast_max;
        }
        AllLoads { at_contact, sleepers: Some(out) }
    }
}

/// Sleeper j's rail-seat and ballast forces at node n from one wheel's forces `placed`, by the
/// time-variant product rule (as the one wheel's `sleeper_loads`).
fn sleeper_forces(bay: &BogieBay, placed: &Placed, n: usize, j: i64) -> [f64; 2] {
    let lags = bay.rail_seat.lags;
    let range = (n.saturating_sub(lags - 1), n);
    let row = |sleeper, position| bay.sleeper_row(j, sleeper, position);
    let rows = |sleeper, position| [row(sleeper, position); 2];
    let both = [&bay.rail_seat, &bay.ballast];
    let [mut seat, mut ballast] =
        time_variant_sum(both, bay.positions, &placed.stretches, &placed.weights, n, range, rows);
    let q = placed.own_weight(n);
    if q != 0.0 {
        let spot = &placed.spots[n];
        let (next, shift) = next_position(spot.position, bay.positions);
        let at =
            |k: &BackToFront, sleeper, position| row(sleeper, position).map_or(0.0, |r| k.window(r, n, n, n + 1)[0]);
        let own = |k: &BackToFront| {
            let (a, b) = (at(k, spot.sleeper, spot.position), at(k, spot.sleeper + shift, next));
            q * (a + spot.alpha * (b - a))
        };
        seat += own(&bay.rail_seat);
        ballast += own(&bay.ballast);
    }
    [seat, ballast]
}

/// One run of a bogie on sleepers, on the plan's kernels over a bay and the bogie's.
pub(crate) fn solve(
    problem: &Problem,
    method: &Method,
    plan: &DiscretePlan,
    bay: &BogieBay,
    whole_history: bool,
    asked: LoadSet,
) -> Result<Solution> {
    let setup = problem.bogie.as_ref().expect("a bogie run");
    let Some(s) = sleepers(&problem.track) else {
        return Err(Error::invalid("support", "\"continuous\"", "this speed plan was made for discrete sleepers"));
    };
    let a = setup.bogie.axle_spacing_m;
    if bay.axle_spacing_m.to_bits() != a.to_bits() {
        return Err(Error::PlanMismatch {
            field: "axle_spacing_m".to_string(),
            plan: bay.axle_spacing_m.shown(),
            run: a.shown(),
        });
    }
    let dt = method.time_step_s;
    check_tail(plan.displacement.tail_ratio(), MAX_TAIL_RATIO, problem, method)?;
    debug_assert_eq!(plan.displacement.positions, BAY_POSITIONS);
    let (v, p0) = (problem.speed_m_s, problem.vehicle.static_load_n);
    let before = history_nodes(plan.displacement.lags);
    // Node `before` is t = 0: each wheel's nodes start that many steps earlier.
    let lead_in_m = v * (before as f64 * dt);
    let placement = Placement::new(s, v, dt);
    let placements = [placement.behind(lead_in_m), placement.behind(lead_in_m + a)];
    // At contact i from contact k's force: the own kernel, or the cross one (the trailing wheel's
    // force seen a ahead, the leading wheel's a behind), on the source's nodes.
    let kernel = |i: usize, k: usize| match (i, k) {
        (0, 1) => &bay.ahead[0],
        (1, 0) => &bay.behind[0],
        _ => &plan.displacement,
    };
    let rail = |at_start_m| SleeperRail { plan, bay, placements, before, at_start_m, p0, method: method.solver };
    let lags = plan.displacement.lags - 1;
    match method.solver {
        SolverMethod::Literal => {
            let sides =
                [0, 1].map(|i| [0, 1].map(|k| DiscreteLiteral::on_kernel(kernel(i, k), dt, placements[k], lags)));
            let (tracks, at_start) = started(sides, before, p0);
            run(problem, dt, setup, tracks, None, &rail(at_start), (whole_history, asked))
        }
        SolverMethod::Fast => {
            // Each force's two sums (at its own wheel and at the other) share its nodes, their
            // heads' pass and its sources' spectra ([`fft::FastPair`]): the same bits.
            let [[own0, cross0], [own1, cross1]] = [0, 1]
                .map(|k| fft::FastPair::sides([kernel(k, k), kernel(1 - k, k)], dt, placements[k], fft::LOOP_BLOCK));
            let sides = [[own0, cross1], [cross0, own1]];
            let (tracks, at_start) = started(sides, before, p0);
            run(problem, dt, setup, tracks, None, &rail(at_start), (whole_history, asked))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::loads::test_forces;
    use crate::Case;

    /// On any two force histories (impacts, lost contact) the fast method's sleeper forces of a
    /// bogie (the fits on the track's poles) are the direct sums within the fit's bound: ε times
    /// the static force under the two wheels' largest forces (each wheel's part within ε times
    /// its own, `SleeperFits`), with the flat on either wheel, from the first step and from the
    /// middle. Measured (Euler, the default bogie's 3 m, 15 and 35 m/s; the track's poles miss,
    /// so its own fit: head 128, 72 and 54 terms): rail seat at most 1.1·10⁻⁸ and ballast
    /// 7.6·10⁻⁸ of that force, against bounds of 1.6·10⁻⁶ and 9.1·10⁻⁶. On the Timoshenko rail
    /// (35 m/s) the track's poles miss too, and its own fit after 512 lags takes 102 and 70 terms
    /// (6.3·10⁻⁶ and 7.5·10⁻⁶; at most 100 terms, none met the tolerance).
    #[test]
    fn the_fast_sleeper_forces_of_both_wheels_are_the_direct_sums_within_the_bound() {
        for (json, fitted) in [
            (r#"{"support": "discrete", "vehicle_model": "bogie", "speed_m_s": 15}"#, true),
            (r#"{"support": "discrete", "vehicle_model": "bogie", "speed_m_s": 35}"#, true),
            (r#"{"support": "discrete", "vehicle_model": "bogie", "speed_m_s": 35, "rail_model": "timoshenko"}"#, true),
        ] {
            let (problem, method) = Case::from_json_str(json).unwrap().resolve().unwrap();
            let (dt, horizon) = (method.time_step_s, method.green_horizon_s);
            let grid = (method.green_max_frequency_hz, method.green_frequency_step_hz);
            let (v, p0) = (problem.speed_m_s, problem.vehicle.static_load_n);
            let a = problem.bogie.as_ref().unwrap().bogie.axle_spacing_m;
            let plan = DiscretePlan::new(&problem.track, v, dt, horizon, grid.0, grid.1, BAY_POSITIONS).unwrap();
            let bay = BogieBay::new(&problem.track, &plan, horizon, grid, a).unwrap();
            let track_fits = plan.sleepers.fits().expect("the track's fit");
            let fits = match bay.fits(track_fits) {
                Ok(fits) => {
                    assert!(fitted, "{json}: a fit");
                    println!("{json}: head {}, {:?} / {:?}", fits.head, fits.rail_seat.report, fits.ballast.report);
                    assert_eq!(fits.head, track_fits.head, "on the track's poles and head");
                    Some(fits)
                }
                Err(why) => {
                    assert!(!fitted && why.contains("error bound"), "{json}: {why}");
                    println!("{json}: no fit ({why})");
                    None
                }
            };
            let before = history_nodes(plan.displacement.lags);
            let lead_in_m = v * (before as f64 * dt);
            let placement = Placement::new(sleepers(&problem.track).unwrap(), v, dt);
            let placements = [placement.behind(lead_in_m), placement.behind(lead_in_m + a)];
            let rail =
                |method| SleeperRail { plan: &plan, bay: &bay, placements, before, at_start_m: [0.0; 2], p0, method };
            let len = 9000;
            let dev =
                [3000, 2300].map(|period| test_forces(len, period).into_iter().map(|p| p - p0).collect::<Vec<_>>());
            let largest: f64 = dev.iter().map(|d| d.iter().fold(0.0_f64, |m, x| m.max((x + p0).abs()))).sum();
            let sleeper_forces = LoadSet { sleeper_forces: true, ..LoadSet::NONE };
            for (flat, from) in [(0, 0), (1, 0), (0, 4000), (1, 4000)] {
                let wanted = Wanted { from, loads: sleeper_forces };
                let literal = rail(SolverMethod::Literal).loads(&dev, flat, wanted).sleepers.unwrap();
                let fast = rail(SolverMethod::Fast).loads(&dev, flat, wanted).sleepers.unwrap();
                let kernels = [&bay.rail_seat, &bay.ballast];
                let forces = [(&literal.rail_seat, &fast.rail_seat), (&literal.ballast, &fast.ballast)];
                for (f, (name, (x, y))) in ["rail seat", "ballast"].into_iter().zip(forces).enumerate() {
                    assert_eq!((x.len(), y.len()), (len, len));
                    assert!(x[..from].iter().chain(&y[..from]).all(|v| *v == 0.0), "{name}: before {from}");
                    assert!(x[from..].iter().all(|v| v.abs() > 0.0), "{name}: forces");
                    let Some(fits) = fits else {
                        assert!(x.iter().zip(y.iter()).all(|(a, b)| a.to_bits() == b.to_bits()), "{name}: the sums");
                        continue;
                    };
                    let (k, bound) = (kernels[f], [&fits.rail_seat, &fits.ballast][f].report.error_bound);
                    let row = bay.sleeper_row(0, 0, 0).unwrap();
                    let unit: f64 = k.samples[row * k.lags..(row + 1) * k.lags].iter().sum::<f64>() * dt;
                    let scale = unit * largest;
                    let worst = x[from..].iter().zip(&y[from..]).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
                    println!("flat {flat}, {name} from {from}: worst {:.2e} of the static force", worst / scale);
                    assert!(worst <= (bound + 1e-10) * scale, "{name}: {worst:e}");
                }
            }
        }
    }
}
