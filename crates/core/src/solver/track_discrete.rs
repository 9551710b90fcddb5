//! The rail on discrete sleepers: the literal method as a time-variant convolution.
//!
//! On a periodic track the response at the moving contact to a force applied earlier depends on
//! where in the bay that force acted: w(tₙ) = ∫ h(tₙ − τ; Vτ) P(τ) dτ, with h(s; ξ) the
//! moving-contact Green's function of [`DiscreteTrack::moving_green`] for a unit impulse at ξ seen s
//! later at the contact. h is tabulated at [`BAY_POSITIONS`] positions across one bay, ℓ = p/P of
//! the spacing behind the sleeper (p = 0..P; h is periodic in ξ with the spacing, so ℓ = 1 is row 0),
//! by the edge-corrected inverse Fourier transform ([`FrequencyRule::EdgeCorrected`]), and
//! interpolated linearly in ξ between them. The tabulation does not depend on the sleepers' offset:
//! a node's force at ξᵢ = V·iΔt acts at (ξᵢ − offset) mod d behind its sleeper.
//!
//! The product rule in time is the continuous track's (eq. 23 with h and P linear in each step),
//! applied to the integrand's kernel K_n(τ) = h(tₙ − τ; Vτ) on the nodes: with K_{n,i} = h((n−i)Δt; ξᵢ),
//! w_n = Σᵢ K_{n,i}·qᵢ, qᵢ = Δt(P_{i−1} + 4Pᵢ + P_{i+1})/6 for i < n and q_n = Δt(P_{n−1} + 2P_n)/6.
//! On a uniform track (K_{n,i} = h_{n−i}) this is the continuous literal method's sum. It is affine
//! in P_n with slope Δt(K_{n,n−1} + 2K_{n,n})/6, so the solver's `Side` is used as it is.
//!
//! The interpolation error: linear interpolation between positions Δℓ·d apart is off by at most
//! (Δℓ·d)²/8·max|∂²h/∂ξ²|, so it falls as 1/P²: the tests measure it by halving the positions
//! (`tests/discrete_solver.rs`).
//!
//! How the sums run: consecutive nodes share a bay position for d/(P·VΔt) steps (15-125 at
//! 5-40 m/s), so over such a stretch each of a node's two rows is one dot product of the nodes'
//! weights with a window of the row, stored back to front (`BackToFront`). A node's two rows,
//! and a sleeper's rail-seat and ballast forces, are summed in one pass (`two_row_dots`, explicit
//! AVX2 with the plain code's bits). Per step that is the displacement's sum in the time loop, then
//! the moment's and four sleepers' two forces after it: ten sums of 1 501 lags and two rows, which
//! bound the literal method's cost. The fast method takes the displacement's and the moment's as
//! sums of P time-invariant convolutions, by partitioned FFT (`fft.rs`), and the sleepers' forces
//! by a shared-pole exponential fit of their kernels' bodies, run per sleeper by recursions after a
//! direct head (`sleeper_fit.rs`'s doc: how, and its error bound); a track with no fit meeting the
//! bound takes the literal sums for them.
//!
//! The parts of a run: the sleepers' force kernels ([`SleeperKernels`]) depend on the track, Δt
//! and the horizon only, so a sweep's cache holds them once per track and every speed's
//! [`DiscretePlan`] shares them; the displacement and moment kernels are per speed.

pub(crate) use super::loads::SleeperLoads;
use super::loads::{Asked, LoadSet, Loads, Wanted};
use super::model::check_tail;
use super::sides::Corrected;
use super::uniform::CorrectedLoads;
use super::{run, AllLoads, ContactKernel, EveryNode, Prediction, RailAt, Record, Run, Side, TrackLoads, TrackModel};
use crate::error::{Error, Result, Shown};
use crate::problem::{Method, Problem, SolverMethod};
use crate::track::discrete::{ContactQuantity, DiscreteTrack, FrequencyGrid, FrequencyRule};
use crate::track::{MovingGreen, Quadrature, Sleepers, Support, Track};
use crate::vehicle::GreenSum;
use std::sync::{Arc, OnceLock};

mod sleeper_fit;
pub use sleeper_fit::{ForceFit, SleeperFitReport, SleeperFits, SLEEPER_HEADS, SLEEPER_TOLERANCE};

mod fft;

mod bogie;
pub(crate) use bogie::{solve as solve_bogie, BogieBay};

/// The fewest time steps in which the contact may cross a bay (the sleeper spacing at least
/// this many V·Δt): below, the time steps would not resolve the sleeper passing V/d, nor the
/// interpolation between the bay positions the forces were applied at.
pub const MIN_STEPS_PER_BAY: f64 = 4.0;

/// The largest |h| near the horizon, relative to its peak over the bay, that a run on sleepers
/// accepts. Twice the continuous track's [`super::MAX_TAIL_RATIO`]: between sleepers h keeps a
/// lightly damped ringing at the pinned-pinned frequency (the sleepers are its nodes, so no damping
/// acts on it), 1.0-1.1% of the peak over the last tenth of the default 60 ms. Its part beyond the
/// horizon oscillates at ~1 kHz and moves the peak force by far less (`tests/discrete_solver.rs`:
/// doubling the horizon).
pub const MAX_TAIL_RATIO: f64 = 0.03;

/// How much finer than the case's `green_frequency_step_hz` the kernels over a bay are transformed.
/// Between sleepers h keeps the pinned-pinned band edges' waves, which decay only as s^(−1/2), and
/// the trapezoidal rule in frequency makes h periodic in time with period 1/df: their aliases from
/// 1/df on shift the static deflection at midspan by +0.45% and its moment by +2.0% at df = 10 Hz,
/// by +0.016% and +0.06% at 5 Hz (above a sleeper: −0.007% and −0.01% either way). So the bay's
/// kernels take df/2 (a period of 0.2 s at the defaults).
pub const FREQUENCY_REFINEMENT: f64 = 2.0;

/// The positions per bay at which the kernels are tabulated (every 2.5 cm at d = 0.6 m).
pub const BAY_POSITIONS: usize = 24;

/// The shortest sleeper spacing allowed at this speed and time step (m): [`MIN_STEPS_PER_BAY`]·V·Δt.
pub fn min_spacing_m(speed_m_s: f64, time_step_s: f64) -> f64 {
    MIN_STEPS_PER_BAY * speed_m_s * time_step_s
}

/// The sleepers of a discretely supported track, or `None` on the continuous foundation.
pub fn sleepers(track: &Track) -> Option<Sleepers> {
    match track.support {
        Support::Continuous => None,
        Support::Discrete(s) => Some(s),
    }
}

/// The track with its sleepers (if any) moved to offset 0: what the kernels over a bay depend on.
pub fn at_offset_zero(track: &Track) -> Track {
    match track.support {
        Support::Continuous => *track,
        Support::Discrete(s) => Track { support: Support::Discrete(Sleepers { sleeper_offset_m: 0.0, ..s }), ..*track },
    }
}

/// One quantity's moving-contact kernel at the positions ℓ = p/P of a bay, p = 0..P, sampled at
/// lags kΔt, k = 0..=N.
#[derive(Debug, Clone, PartialEq)]
pub struct BayKernel {
    /// P.
    positions: usize,
    /// N + 1.
    lags: usize,
    /// Row p (position p/P) at p·(N + 1)..(p + 1)·(N + 1).
    samples: Vec<f64>,
    /// The same rows back to front, for the time-variant sums.
    reversed: BackToFront,
}

impl BayKernel {
    /// The kernel from its rows, position 0 first, each of `lags` samples.
    fn new(positions: usize, lags: usize, samples: Vec<f64>) -> BayKernel {
        let reversed = BackToFront::new(samples.chunks_exact(lags), lags);
        BayKernel { positions, lags, samples, reversed }
    }

    /// The kernel at position p's row.
    pub fn row(&self, p: usize) -> &[f64] {
        &self.samples[p * self.lags..(p + 1) * self.lags]
    }

    /// The number of positions per bay, P.
    pub fn positions(&self) -> usize {
        self.positions
    }

    /// The largest |h| over the last tenth of the lags at any position, relative to the largest
    /// |h| at any position (as [`MovingGreen::tail_ratio`] for the bay as a whole).
    pub fn tail_ratio(&self) -> f64 {
        let tail_from = self.lags - (self.lags / 10).max(1);
        let (mut tail, mut peak) = (0.0_f64, 0.0_f64);
        for p in 0..self.positions {
            let row = self.row(p);
            peak = row.iter().fold(peak, |m, x| m.max(x.abs()));
            tail = row[tail_from..].iter().fold(tail, |m, x| m.max(x.abs()));
        }
        tail / peak
    }
}

/// Everything a run on discrete sleepers needs that depends on the track and the speed (with Δt and
/// the horizon), not on the offset: the displacement and bending-moment kernels over a bay.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscretePlan {
    /// d (m).
    pub sleeper_spacing_m: f64,
    /// V (m/s).
    pub speed_m_s: f64,
    /// Δt (s).
    pub dt_s: f64,
    /// The rail's displacement at the contact (m per N·s).
    pub displacement: BayKernel,
    /// The rail's bending moment at the contact (N·m per N·s).
    pub moment: BayKernel,
    /// The sleepers' rail-seat and ballast forces (the track's part: shared by every speed).
    pub sleepers: Arc<SleeperKernels>,
    /// What the displacement and moment kernels are tabulated for, as the sleepers' force kernels
    /// ([`DiscreteTrack::with_quadrature`]): their samples (the product rule) or the samples whose
    /// product rule gives the exact taps (corrected).
    pub time_quadrature: Quadrature,
}

impl DiscretePlan {
    /// Tabulates the kernels of a discretely supported `track` at `positions` per bay, for this
    /// speed, Δt and horizon, on the frequency grid 0, df, …, f_max, edge-corrected.
    ///
    /// Errors name the field: a continuous track (`support`), or the grid's checks
    /// ([`DiscreteTrack::moving_green`]).
    pub fn new(
        track: &Track,
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        max_frequency_hz: f64,
        frequency_step_hz: f64,
        positions: usize,
    ) -> Result<DiscretePlan> {
        let grid = (max_frequency_hz, frequency_step_hz);
        DiscretePlan::new_for(Quadrature::Product, track, speed_m_s, dt_s, horizon_s, grid, positions)
    }

    /// As [`DiscretePlan::new`], every kernel tabulated for `quadrature` on the grid (f_max, df)
    /// ([`DiscretePlan::with_sleepers_for`]): [`Quadrature::Product`] is [`DiscretePlan::new`].
    pub fn new_for(
        quadrature: Quadrature,
        track: &Track,
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        grid: (f64, f64),
        positions: usize,
    ) -> Result<DiscretePlan> {
        let sleepers = SleeperKernels::with_quadrature(quadrature, track, dt_s, horizon_s, grid, positions)?;
        DiscretePlan::with_sleepers_for(quadrature, track, speed_m_s, grid, Arc::new(sleepers))
    }

    /// As [`DiscretePlan::new`], around sleeper kernels already tabulated for this track, Δt,
    /// horizon and frequency grid (at their positions per bay); refused when they are for another.
    /// The kernels over a bay are tabulated for the sleeper kernels' quadrature
    /// ([`SleeperKernels::quadrature`], [`DiscretePlan::with_sleepers_for`]).
    pub fn with_sleepers(
        track: &Track,
        speed_m_s: f64,
        max_frequency_hz: f64,
        frequency_step_hz: f64,
        sleepers: Arc<SleeperKernels>,
    ) -> Result<DiscretePlan> {
        let grid = (max_frequency_hz, frequency_step_hz);
        DiscretePlan::with_sleepers_for(sleepers.quadrature, track, speed_m_s, grid, sleepers)
    }

    /// As [`DiscretePlan::with_sleepers`], the displacement and moment kernels over a bay tabulated
    /// for `quadrature` on the grid (f_max, df): with [`Quadrature::Corrected`] the samples whose
    /// product rule gives their exact taps ([`DiscreteTrack::with_quadrature`]), so that every sum
    /// over them (the literal and fast methods', a bogie's own kernels) takes the exact taps.
    /// Refused (naming `time_quadrature`) when the sleeper kernels are for the other quadrature.
    pub fn with_sleepers_for(
        quadrature: Quadrature,
        track: &Track,
        speed_m_s: f64,
        (max_frequency_hz, frequency_step_hz): (f64, f64),
        sleepers: Arc<SleeperKernels>,
    ) -> Result<DiscretePlan> {
        let Some(s) = self::sleepers(track) else {
            return Err(Error::invalid("support", "\"continuous\"", "a discrete track's plan needs sleepers"));
        };
        if sleepers.quadrature != quadrature {
            return Err(Error::invalid(
                "time_quadrature",
                format!("\"{}\"", quadrature.name()),
                format!("the sleeper kernels given are for \"{}\"", sleepers.quadrature.name()),
            ));
        }
        let (dt_s, horizon_s, positions) = (sleepers.dt_s, sleepers.horizon_s, sleepers.positions);
        if sleepers.track != at_offset_zero(track) || sleepers.grid_hz != (max_frequency_hz, frequency_step_hz) {
            return Err(Error::invalid(
                "track",
                format!("{track:?} on 0-{} Hz step {} Hz", max_frequency_hz.shown(), frequency_step_hz.shown()),
                format!("the sleeper kernels given are for another, {:?} on {:?} Hz", sleepers.track, sleepers.grid_hz),
            ));
        }
        let d = s.sleeper_spacing_m;
        // The offset does not matter for the kernels: tabulate from a sleeper at 0.
        let discrete = DiscreteTrack::new(*track, d, 0.0)?.with_quadrature(quadrature);
        let frequency_step_hz = frequency_step_hz / FREQUENCY_REFINEMENT;
        let grid = FrequencyGrid { max_frequency_hz, frequency_step_hz, rule: FrequencyRule::EdgeCorrected };
        let xs: Vec<f64> = (0..positions).map(|p| p as f64 / positions as f64 * d).collect();
        // The displacement and the moment together: each frequency's and position's work once.
        let quantities = [ContactQuantity::Displacement, ContactQuantity::BendingMoment];
        let greens = discrete.causal_contact_greens(&quantities, speed_m_s, dt_s, horizon_s, &grid, &xs)?;
        let [displacement, moment] = <[_; 2]>::try_from(greens).expect("one kernel per quantity").map(|t| {
            let lags = t.samples[0].len();
            BayKernel::new(positions, lags, t.samples.concat())
        });
        let time_quadrature = quadrature;
        Ok(DiscretePlan { sleeper_spacing_m: d, speed_m_s, dt_s, displacement, moment, sleepers, time_quadrature })
    }

    /// The displacement kernel above a sleeper (row 0), as a [`MovingGreen`].
    pub fn above_sleeper(&self) -> MovingGreen {
        MovingGreen { dt_s: self.dt_s, samples: self.displacement.row(0).to_vec(), taps: None }
    }
}

/// Kernel rows of `lags` samples each, stored back to front: over consecutive nodes i the
/// time-variant sum Σᵢ wᵢ·K_row(n − i) is then one forward dot product of the nodes' weights with
/// a window of the row.
#[derive(Debug, Clone, PartialEq)]
struct BackToFront {
    lags: usize,
    samples: Vec<f64>,
    /// A row of zeros, for the rows a kernel does not have.
    zeros: Vec<f64>,
}

impl BackToFront {
    fn new<'r>(rows: impl Iterator<Item = &'r [f64]>, lags: usize) -> BackToFront {
        let mut samples = Vec::new();
        for row in rows {
            debug_assert_eq!(row.len(), lags);
            samples.extend(row.iter().rev());
        }
        BackToFront { lags, samples, zeros: vec![0.0; lags] }
    }

    /// K_row(n − i) for i = a..b, in that order. Needs n − lags < a ≤ b ≤ n + 1.
    #[inline(always)]
    fn window(&self, row: usize, n: usize, a: usize, b: usize) -> &[f64] {
        let at = row * self.lags + (self.lags - 1 + a - n);
        &self.samples[at..at + (b - a)]
    }
}

/// On sleepers the literal method takes the time-variant direct sums: the displacement's in the
/// loop, then the moment's and the sleepers' forces. The fast method takes the displacement's and
/// the moment's by partitioned FFT convolution (`fft.rs`), the same sums up to rounding, and the
/// sleepers' forces by their kernels' exponential fits (`sleeper_fit.rs`) when the track has one.
impl TrackModel for DiscretePlan {
    fn solve<R: Record>(
        &self,
        _: &ContactKernel,
        problem: &Problem,
        method: &Method,
        asked: LoadSet,
    ) -> Result<Run<R>> {
        let Some(sleepers) = sleepers(&problem.track) else {
            return Err(Error::invalid("support", "\"continuous\"", "this speed plan was made for discrete sleepers"));
        };
        let dt = method.time_step_s;
        check_tail(self.displacement.tail_ratio(), MAX_TAIL_RATIO, problem, method)?;
        let placement = Placement::new(sleepers, problem.speed_m_s, dt);
        let vehicle = GreenSum::new(&problem.vehicle, dt);
        // With `Quadrature::Corrected` the kernels over a bay and the sleepers' are tabulated for
        // their exact taps (`DiscreteTrack::with_quadrature`), and the force's interpolation is
        // corrected as on the continuous foundation: the contact's displacement by the sides, the
        // moment after the loop (`CorrectedLoads`), the sleepers' forces on the force they convolve
        // (`OnSleepers::corrected`).
        let corrected = method.time_quadrature == Quadrature::Corrected;
        let on_sleepers = OnSleepers { plan: self, placement, method: method.solver, corrected };
        let loads = Asked { loads: &on_sleepers, asked };
        match method.solver {
            SolverMethod::Literal => {
                let track = DiscreteLiteral::new(self, placement);
                if corrected {
                    let sides = EveryNode { track: Corrected::new(track), vehicle: Corrected::new(vehicle) };
                    return run(problem, dt, sides, &CorrectedLoads(&loads));
                }
                run(problem, dt, EveryNode { track, vehicle }, &loads)
            }
            SolverMethod::Fast => {
                let track = fft::DiscreteFast::new(self, placement);
                if corrected {
                    let sides = EveryNode { track: Corrected::new(track), vehicle: Corrected::new(vehicle) };
                    return run(problem, dt, sides, &CorrectedLoads(&loads));
                }
                run(problem, dt, EveryNode { track, vehicle }, &loads)
            }
        }
    }
}

/// The track loads on sleepers: the moment by the time-variant direct sum (literal) or by FFT
/// (fast), the sleepers' largest forces by the direct sums (literal) or their fits (fast); the
/// per-metre loads do not apply (NaN).
struct OnSleepers<'a> {
    plan: &'a DiscretePlan,
    placement: Placement,
    /// Which sums the moment and the sleepers' forces take.
    method: SolverMethod,
    /// Whether the sleepers' forces are convolved from the force with its linear interpolation
    /// corrected ([`corrected_force`]: the corrected quadrature) or from the force as it is.
    corrected: bool,
}

/// P*ᵢ = Pᵢ − (Pᵢ₊₁ − 2Pᵢ + Pᵢ₋₁)/12 (the first and last nodes as they are): the force whose
/// piecewise-linear convolution is the true force's but for higher orders in Δt where P is smooth. P linear in a
/// step is off by (Δt²/2)·u(1 − u)·P'', whose mean over the step is Δt²·P''/12, so every response
/// convolved from it is (Δt²/12)·(K∗P'') too high. The contact's displacement and the moment take
/// the correction on their output (`sides::Corrected`, `CorrectedLoads`: there K∗P'' = ÿ), but the
/// sleepers' forces are reported as the largest over the sleepers near the contact, whose
/// envelope has a kink wherever the largest changes (a second difference there is no ÿ), and
/// their kernels change with the load's place in its bay (K∗P'' is not quite ÿ): so they take it
/// on the force they convolve, which is smooth where the outputs are. Measured at 40 m/s and 40 µs
/// on the Euler rail: the largest rail-seat force −0.15% without it, −0.02% with it (both against
/// Δt = 10 µs at 25 kHz); correcting the envelope instead gives it within 10⁻⁵.
pub(super) fn corrected_force(p: &[f64]) -> Vec<f64> {
    let n = p.len();
    (0..n).map(|i| if i == 0 || i + 1 == n { p[i] } else { p[i] - (p[i + 1] - 2.0 * p[i] + p[i - 1]) / 12.0 }).collect()
}

impl TrackLoads for OnSleepers<'_> {
    fn convolve(&self, p: &[f64], wanted: Wanted) -> AllLoads {
        let plan = self.plan;
        // The moment's and the sleepers' kernels have the same positions (`with_sleepers`): one
        // placement of the forces serves both.
        if !(wanted.loads.bending_moment || wanted.loads.sleeper_forces) {
            return AllLoads { at_contact: Loads::unknown(), sleepers: None };
        }
        let placed = Placed::new(self.placement, plan.moment.positions, plan.dt_s, p);
        let mut at_contact = Loads::unknown();
        at_contact.moment = wanted.loads.bending_moment.then(|| match self.method {
            SolverMethod::Literal => convolve(&plan.moment, &placed, wanted.from),
            SolverMethod::Fast => fft::convolve(&plan.moment, &placed, wanted.from),
        });
        if !wanted.loads.sleeper_forces {
            return AllLoads { at_contact, sleepers: None };
        }
        // The fit only for the fast method (the literal one never makes it), when the track has one.
        let fits = match self.method {
            SolverMethod::Fast => plan.sleepers.fits().ok(),
            SolverMethod::Literal => None,
        };
        // The sleepers' forces from the force with its interpolation corrected, on the same spots.
        let corrected_p;
        let corrected_placed;
        let placed = if self.corrected {
            corrected_p = corrected_force(p);
            corrected_placed = Placed::new(self.placement, plan.moment.positions, plan.dt_s, &corrected_p);
            &corrected_placed
        } else {
            &placed
        };
        let sleepers = match fits {
            Some(fits) => sleeper_fit::sleeper_loads_fast(&plan.sleepers, fits, placed, wanted.from),
            None => sleeper_loads(&plan.sleepers, placed, wanted.from),
        };
        AllLoads { at_contact, sleepers: Some(sleepers) }
    }
}

/// Where node i's force acted: the sleeper behind it, the bay position p below it (ℓ = p/P of the
/// spacing behind the sleeper) and the weight α of the next one (p + 1, which is row 0 of the next
/// bay when p = P − 1).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Spot {
    sleeper: i64,
    position: usize,
    alpha: f64,
}

/// The bay position after `position` among `positions` per bay, and the sleepers it is past:
/// 1 when it is row 0 of the next bay (the interpolation's second row).
#[inline(always)]
fn next_position(position: usize, positions: usize) -> (usize, i64) {
    if position + 1 == positions {
        (0, 1)
    } else {
        (position + 1, 0)
    }
}

/// Consecutive nodes in one bay position: over them each row of a kernel is one dot product.
#[derive(Debug, Clone, Copy)]
struct Stretch {
    start: usize,
    end: usize,
    sleeper: i64,
    position: usize,
}

/// The nodes' positions in their bays, for a run on sleepers `sleepers` at speed V and step Δt.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Placement {
    speed_m_s: f64,
    dt_s: f64,
    sleepers: Sleepers,
    /// How far behind x = V·t the contact is (m): 0 for one wheel and a bogie's leading wheel.
    behind_m: f64,
}

impl Placement {
    /// The placement of a run's nodes.
    pub fn new(sleepers: Sleepers, speed_m_s: f64, dt_s: f64) -> Placement {
        Placement { speed_m_s, dt_s, sleepers, behind_m: 0.0 }
    }

    /// The placement of a contact `behind_m` behind x = V·t (a bogie's trailing wheel, or a
    /// contact whose nodes start before t = 0): node i at V·iΔt − `behind_m`.
    pub fn behind(self, behind_m: f64) -> Placement {
        Placement { behind_m, ..self }
    }

    /// Node i's spot (the contact at ξᵢ = V·iΔt − behind) among `positions` per bay.
    fn spot(&self, positions: usize, i: usize) -> Spot {
        let (d, offset) = (self.sleepers.sleeper_spacing_m, self.sleepers.sleeper_offset_m);
        let x = self.speed_m_s * (i as f64 * self.dt_s) - self.behind_m;
        let bays = (x - offset) / d;
        let sleeper = bays.floor();
        let l = (bays - sleeper).clamp(0.0, 1.0) * positions as f64;
        let p = (l.floor() as usize).min(positions - 1);
        let alpha = (l - p as f64).clamp(0.0, 1.0);
        Spot { sleeper: sleeper as i64, position: p, alpha }
    }
}

/// The stretches of consecutive nodes with the same sleeper and bay position, in order.
#[derive(Debug, Clone, Default)]
struct Stretches(Vec<Stretch>);

impl Stretches {
    fn push(&mut self, i: usize, spot: &Spot) {
        match self.0.last_mut() {
            Some(r) if r.end == i && r.sleeper == spot.sleeper && r.position == spot.position => r.end = i + 1,
            _ => self.0.push(Stretch { start: i, end: i + 1, sleeper: spot.sleeper, position: spot.position }),
        }
    }

    /// Each stretch's part of the nodes a..b, as (stretch, from, to).
    #[inline(always)]
    fn within(&self, a: usize, b: usize, mut visit: impl FnMut(&Stretch, usize, usize)) {
        let first = self.0.partition_point(|r| r.end <= a);
        for r in &self.0[first..] {
            if r.start >= b {
                break;
            }
            visit(r, r.start.max(a), r.end.min(b));
        }
    }
}

/// The nodes' weights split between their two rows: qᵢ·(1 − αᵢ) and qᵢ·αᵢ.
#[derive(Debug, Clone, Default)]
struct Weights {
    first: Vec<f64>,
    second: Vec<f64>,
}

impl Weights {
    fn push(&mut self, q: f64, alpha: f64) {
        self.first.push(q * (1.0 - alpha));
        self.second.push(q * alpha);
    }
}

/// Σᵢ K_{n,i}·qᵢ over the nodes a..b of `stretches`, for M kernels at once, with `weights` and
/// each kernel's row for (sleeper, position) given by `rows` (`None`: that kernel is 0 there).
#[inline(always)]
fn time_variant_sum<const M: usize>(
    kernels: [&BackToFront; M],
    positions: usize,
    stretches: &Stretches,
    weights: &Weights,
    n: usize,
    (a, b): (usize, usize),
    rows: impl Fn(i64, usize) -> [Option<usize>; M],
) -> [f64; M] {
    let mut sum = [0.0; M];
    stretches.within(a, b, |r, from, to| {
        let (next, shift) = next_position(r.position, positions);
        let (first, second) = (rows(r.sleeper, r.position), rows(r.sleeper + shift, next));
        if first.iter().chain(&second).all(Option::is_none) {
            return;
        }
        fn window(k: &BackToFront, row: Option<usize>, n: usize, from: usize, to: usize) -> &[f64] {
            match row {
                Some(row) => k.window(row, n, from, to),
                None => &k.zeros[..to - from],
            }
        }
        let part: [f64; M] = two_row_dots(
            &weights.first[from..to],
            &weights.second[from..to],
            std::array::from_fn(|m| window(kernels[m], first[m], n, from, to)),
            std::array::from_fn(|m| window(kernels[m], second[m], n, from, to)),
        );
        for (s, p) in sum.iter_mut().zip(part) {
            *s += p;
        }
    });
    sum
}

/// Σᵢ (xᵢ·aₘᵢ + yᵢ·bₘᵢ) for each m, in [`ROW_LANES`] partial sums added in a fixed order (the
/// stretches are short, 15-125 nodes at 5-40 m/s: few lanes keep the scalar remainder short).
#[inline(always)]
fn two_row_dots<const M: usize>(x: &[f64], y: &[f64], a: [&[f64]; M], b: [&[f64]; M]) -> [f64; M] {
    let len = x.len();
    assert!(y.len() == len && a.iter().chain(&b).all(|r| r.len() == len), "rows of the weights' length");
    #[cfg(target_arch = "x86_64")]
    {
        if crate::simd::level().has_avx2() {
            // SAFETY: the CPU supports AVX2, checked just above, and every row has x's length.
            return unsafe { two_row_dots_avx2(x, y, a, b) };
        }
    }
    two_row_dots_plain(x, y, a, b)
}

/// [`two_row_dots_plain`] in AVX2 operations: each lane's products and sums are the same
/// operations in the same order (no fused multiply-add), so the same bits.
///
/// # Safety
/// The CPU must support AVX2, and `y` and every row must have `x`'s length.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn two_row_dots_avx2<const M: usize>(x: &[f64], y: &[f64], a: [&[f64]; M], b: [&[f64]; M]) -> [f64; M] {
    use std::arch::x86_64::{_mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd};
    const HALF: usize = ROW_LANES / 2;
    let len = x.len();
    let whole = len - len % ROW_LANES;
    let mut acc = [[_mm256_setzero_pd(); 2]; M];
    let mut k = 0;
    while k < whole {
        for (h, half) in [k, k + HALF].into_iter().enumerate() {
            // SAFETY: half + 4 ≤ whole ≤ len, the length of every slice read.
            unsafe {
                let xv = _mm256_loadu_pd(x.as_ptr().add(half));
                let yv = _mm256_loadu_pd(y.as_ptr().add(half));
                for m in 0..M {
                    let av = _mm256_loadu_pd(a[m].as_ptr().add(half));
                    let bv = _mm256_loadu_pd(b[m].as_ptr().add(half));
                    let term = _mm256_add_pd(_mm256_mul_pd(xv, av), _mm256_mul_pd(yv, bv));
                    acc[m][h] = _mm256_add_pd(acc[m][h], term);
                }
            }
        }
        k += ROW_LANES;
    }
    let mut lanes = [[0.0; ROW_LANES]; M];
    for m in 0..M {
        // SAFETY: each half of the lanes holds 4 doubles.
        unsafe {
            _mm256_storeu_pd(lanes[m].as_mut_ptr(), acc[m][0]);
            _mm256_storeu_pd(lanes[m].as_mut_ptr().add(HALF), acc[m][1]);
        }
    }
    finish(lanes, whole, x, y, a, b)
}

/// The partial sums of [`two_row_dots`].
const ROW_LANES: usize = 8;

#[inline(always)]
fn two_row_dots_plain<const M: usize>(x: &[f64], y: &[f64], a: [&[f64]; M], b: [&[f64]; M]) -> [f64; M] {
    let len = x.len();
    let (y, a, b) = (&y[..len], a.map(|r| &r[..len]), b.map(|r| &r[..len]));
    let mut lanes = [[0.0; ROW_LANES]; M];
    let whole = len - len % ROW_LANES;
    for k in (0..whole).step_by(ROW_LANES) {
        for m in 0..M {
            for l in 0..ROW_LANES {
                lanes[m][l] += x[k + l] * a[m][k + l] + y[k + l] * b[m][k + l];
            }
        }
    }
    finish(lanes, whole, x, y, a, b)
}

/// The lanes added in a fixed pairwise tree, then the remainder from `whole` on.
#[inline(always)]
fn finish<const M: usize>(
    mut lanes: [[f64; ROW_LANES]; M],
    whole: usize,
    x: &[f64],
    y: &[f64],
    a: [&[f64]; M],
    b: [&[f64]; M],
) -> [f64; M] {
    let mut out = [0.0; M];
    for m in 0..M {
        let mut width = ROW_LANES;
        while width > 1 {
            width /= 2;
            for l in 0..width {
                lanes[m][l] += lanes[m][l + width];
            }
        }
        out[m] = lanes[m][0];
        for k in whole..x.len() {
            out[m] += x[k] * a[m][k] + y[k] * b[m][k];
        }
    }
    out
}

/// K_{n,i} = h((n − i)Δt; ξᵢ), 0 beyond the horizon.
#[inline(always)]
fn kernel_at(kernel: &BayKernel, spot: &Spot, i: usize, n: usize) -> f64 {
    let lag = n - i;
    if lag >= kernel.lags {
        return 0.0;
    }
    let (next, _) = next_position(spot.position, kernel.positions);
    let a = kernel.row(spot.position)[lag];
    let b = kernel.row(next)[lag];
    a + spot.alpha * (b - a)
}

/// The rail's displacement at the contact by the time-variant direct sum (the module doc).
#[derive(Debug, Clone)]
pub(crate) struct DiscreteLiteral<'a> {
    kernel: &'a BayKernel,
    placement: Placement,
    dt_s: f64,
    /// P_0, …, P_{n−1}.
    forces: Vec<f64>,
    /// Every node's spot, taken and the next one.
    spots: Vec<Spot>,
    stretches: Stretches,
    /// The weights of every node whose qᵢ is complete (all but the last).
    weights: Weights,
    /// The next node's displacement less its slope times its force, once predicted.
    history: f64,
    /// The largest lag summed (N for the whole sum; the fast side's head sums fewer).
    head_lags: usize,
}

impl<'a> DiscreteLiteral<'a> {
    /// The direct sum on a plan's displacement kernel, the nodes placed by `placement`.
    pub fn new(plan: &'a DiscretePlan, placement: Placement) -> DiscreteLiteral<'a> {
        DiscreteLiteral::with_head(plan, placement, plan.displacement.lags - 1)
    }

    /// As [`DiscreteLiteral::new`], summing only the lags up to `head_lags` (at most N).
    fn with_head(plan: &'a DiscretePlan, placement: Placement, head_lags: usize) -> DiscreteLiteral<'a> {
        DiscreteLiteral::on_kernel(&plan.displacement, plan.dt_s, placement, head_lags)
    }

    /// The direct sum on any kernel over a bay (a bogie's cross kernel), of Δt `dt_s`, summing the
    /// lags up to `head_lags` (at most N).
    fn on_kernel(kernel: &'a BayKernel, dt_s: f64, placement: Placement, head_lags: usize) -> DiscreteLiteral<'a> {
        let head_lags = head_lags.min(kernel.lags - 1);
        let spots = vec![placement.spot(kernel.positions, 0), placement.spot(kernel.positions, 1)];
        DiscreteLiteral {
            kernel,
            placement,
            dt_s,
            forces: vec![0.0],
            spots,
            stretches: Stretches::default(),
            weights: Weights::default(),
            history: 0.0,
            head_lags,
        }
    }

    /// K_{n,n−1} and K_{n,n} for the next node n.
    fn own(&self, n: usize) -> (f64, f64) {
        (kernel_at(self.kernel, &self.spots[n - 1], n - 1, n), kernel_at(self.kernel, &self.spots[n], n, n))
    }
}

impl Side for DiscreteLiteral<'_> {
    type At = RailAt;
    fn predict(&mut self) -> Prediction {
        let n = self.forces.len();
        let kernel = self.kernel;
        // Σ over the complete nodes within the horizon, i = max(0, n − N)..=n − 2 (a row on either
        // side of a sleeper is the same: h is periodic in ξ); N the head's lags if fewer.
        let start = n.saturating_sub(self.head_lags);
        let range = (start, n.saturating_sub(1));
        let [stored] =
            time_variant_sum([&kernel.reversed], kernel.positions, &self.stretches, &self.weights, n, range, |_, p| {
                [Some(p)]
            });
        let d6 = self.dt_s / 6.0;
        let p1 = self.forces[n - 1];
        let p2 = if n >= 2 { self.forces[n - 2] } else { 0.0 };
        let (k1, k0) = self.own(n);
        self.history = stored + k1 * d6 * (p2 + 4.0 * p1) + k0 * d6 * p1;
        Prediction { at_zero_force_m: self.history, compliance_m_n: d6 * (k1 + 2.0 * k0) }
    }

    fn advance(&mut self, p: f64) -> RailAt {
        let n = self.forces.len();
        let d6 = self.dt_s / 6.0;
        let (k1, k0) = self.own(n);
        let w = self.history + d6 * (k1 + 2.0 * k0) * p;
        // q_{n−1} is complete now.
        let p1 = self.forces[n - 1];
        let p2 = if n >= 2 { self.forces[n - 2] } else { 0.0 };
        let spot = self.spots[n - 1];
        self.weights.push(d6 * (p2 + 4.0 * p1 + p), spot.alpha);
        self.stretches.push(n - 1, &spot);
        self.forces.push(p);
        self.spots.push(self.placement.spot(self.kernel.positions, n + 1));
        RailAt { rail_m: w }
    }
}

/// A run's forces p (P_0 = 0) placed on their nodes: every node's spot, their stretches, and their
/// complete weights qᵢ = Δt(P_{i−1} + 4Pᵢ + P_{i+1})/6 (the last node's own, Δt(P_{n−1} + 2P_n)/6,
/// is added by each sum itself).
struct Placed<'p> {
    p: &'p [f64],
    d6: f64,
    /// The positions per bay the spots are among.
    positions: usize,
    spots: Vec<Spot>,
    stretches: Stretches,
    weights: Weights,
}

impl<'p> Placed<'p> {
    fn new(placement: Placement, positions: usize, dt_s: f64, p: &'p [f64]) -> Placed<'p> {
        let n_all = p.len();
        let d6 = dt_s / 6.0;
        let at = |i: isize| if i < 0 || i as usize >= n_all { 0.0 } else { p[i as usize] };
        let spots: Vec<Spot> = (0..n_all).map(|i| placement.spot(positions, i)).collect();
        let (mut stretches, mut weights) = (Stretches::default(), Weights::default());
        for (i, spot) in spots.iter().enumerate() {
            stretches.push(i, spot);
            weights.push(d6 * (at(i as isize - 1) + 4.0 * p[i] + at(i as isize + 1)), spot.alpha);
        }
        Placed { p, d6, positions, spots, stretches, weights }
    }

    /// Node n's own weight as the last node: Δt(P_{n−1} + 2P_n)/6.
    fn own_weight(&self, n: usize) -> f64 {
        let before = if n == 0 { 0.0 } else { self.p[n - 1] };
        self.d6 * (before + 2.0 * self.p[n])
    }
}

/// y_n = Σᵢ K_{n,i}·qᵢ (the module doc) at every step n ≥ `from` for the forces `p` (P_0 = 0), with
/// `kernel` interpolated at the nodes' positions; 0 before `from`.
fn convolve(kernel: &BayKernel, placed: &Placed, from: usize) -> Vec<f64> {
    debug_assert_eq!(placed.positions, kernel.positions);
    let mut out = vec![0.0; placed.p.len()];
    for (n, y) in out.iter_mut().enumerate().skip(from) {
        let range = (n.saturating_sub(kernel.lags - 1), n);
        let rows = |_, p| [Some(p)];
        let [stored] =
            time_variant_sum([&kernel.reversed], kernel.positions, &placed.stretches, &placed.weights, n, range, rows);
        *y = stored + kernel_at(kernel, &placed.spots[n], n, n) * placed.own_weight(n);
    }
    out
}

/// The sleepers whose forces are tabulated, numbered from the sleeper behind the load (0): the
/// wheel moves on, so the sleepers it loads later are ahead of the ones behind its earlier forces
/// (V·T/d = 4 bays at 40 m/s and the default horizon).
pub const TABULATED_SLEEPERS: std::ops::RangeInclusive<i64> = -2..=7;

/// The sleepers reported at each step, numbered from the one behind the contact: the largest
/// rail-seat and ballast forces are under and next to the wheel.
pub const REPORTED_SLEEPERS: std::ops::RangeInclusive<i64> = -1..=2;

/// The sleepers' rail-seat and ballast force kernels across a bay (they do not depend on the speed).
#[derive(Debug, Clone, PartialEq)]
pub struct SleeperKernels {
    /// Row (position·S + sleeper − first), S the number of [`TABULATED_SLEEPERS`], back to front.
    rail_seat: BackToFront,
    ballast: BackToFront,
    positions: usize,
    /// What they were tabulated for: the track (its sleepers at offset 0), Δt, the horizon and the
    /// frequency grid (f_max, df).
    track: Track,
    dt_s: f64,
    horizon_s: f64,
    grid_hz: (f64, f64),
    /// The time quadrature they are tabulated for ([`DiscreteTrack::with_quadrature`]); the
    /// plans around them are tabulated for the same ([`DiscretePlan::with_sleepers_for`]).
    quadrature: Quadrature,
    /// The fast method's fits of the kernels' bodies, made on first use.
    fits: LazyFits,
}

impl SleeperKernels {
    /// Tabulates the kernels of `track` (discrete) at `positions` per bay, causal
    /// ([`DiscreteTrack::causal_sleeper_force_green`]), by the trapezoidal rule on the case's grid:
    /// the sleepers are nodes of the pinned-pinned modes, so their forces have no band-edge waves.
    pub fn new(
        track: &Track,
        dt_s: f64,
        horizon_s: f64,
        max_frequency_hz: f64,
        frequency_step_hz: f64,
        positions: usize,
    ) -> Result<SleeperKernels> {
        let grid = (max_frequency_hz, frequency_step_hz);
        SleeperKernels::with_quadrature(Quadrature::Product, track, dt_s, horizon_s, grid, positions)
    }

    /// As [`SleeperKernels::new`] for the time quadrature `quadrature` on the grid (f_max, df):
    /// with [`Quadrature::Corrected`] the samples whose product rule gives the exact taps
    /// ([`DiscreteTrack::with_quadrature`]); [`Quadrature::Product`] is [`SleeperKernels::new`].
    pub fn with_quadrature(
        quadrature: Quadrature,
        track: &Track,
        dt_s: f64,
        horizon_s: f64,
        (max_frequency_hz, frequency_step_hz): (f64, f64),
        positions: usize,
    ) -> Result<SleeperKernels> {
        let Some(s) = sleepers(track) else {
            return Err(Error::invalid("support", "\"continuous\"", "a discrete track's kernels need sleepers"));
        };
        let d = s.sleeper_spacing_m;
        let discrete = DiscreteTrack::new(*track, d, 0.0)?.with_quadrature(quadrature);
        let grid = FrequencyGrid { max_frequency_hz, frequency_step_hz, rule: FrequencyRule::Trapezoid };
        let xs: Vec<f64> = (0..positions).map(|p| p as f64 / positions as f64 * d).collect();
        let sleepers: Vec<i64> = TABULATED_SLEEPERS.collect();
        let g = discrete.causal_sleeper_force_green(dt_s, horizon_s, &grid, &xs, &sleepers)?;
        let lags = g.rail_seat[0][0].len();
        let rows = |k: &Vec<Vec<Vec<f64>>>| BackToFront::new(k.iter().flatten().map(|r| r.as_slice()), lags);
        Ok(SleeperKernels {
            rail_seat: rows(&g.rail_seat),
            ballast: rows(&g.ballast),
            positions,
            track: at_offset_zero(track),
            dt_s,
            horizon_s,
            grid_hz: (max_frequency_hz, frequency_step_hz),
            quadrature,
            fits: LazyFits::default(),
        })
    }
}

impl SleeperKernels {
    /// The kernels a run of one wheel on `track` by `method` uses: at [`BAY_POSITIONS`], for its
    /// Δt, horizon, frequency grid and time quadrature (errors as [`SleeperKernels::new`]), a
    /// bogie's too.
    pub fn for_run(track: &Track, method: &Method) -> Result<SleeperKernels> {
        SleeperKernels::for_run_with(track, method, method.time_quadrature)
    }

    /// As [`SleeperKernels::for_run`], for the time quadrature `quadrature` (the plan key's,
    /// [`crate::solver::PlanKey::time_quadrature`]).
    pub fn for_run_with(track: &Track, method: &Method, quadrature: Quadrature) -> Result<SleeperKernels> {
        let (dt, horizon) = (method.time_step_s, method.green_horizon_s);
        let grid = (method.green_max_frequency_hz, method.green_frequency_step_hz);
        SleeperKernels::with_quadrature(quadrature, track, dt, horizon, grid, BAY_POSITIONS)
    }

    /// The fast method's fits of the kernels' bodies (made on first use, then kept), or why there
    /// are none: then the fast method takes the literal sums for the sleepers.
    pub fn fits(&self) -> std::result::Result<&SleeperFits, &str> {
        self.fits.0.get_or_init(|| SleeperFits::new(self)).as_ref().map_err(String::as_str)
    }

    /// Whether they were tabulated for this Δt and horizon.
    pub fn is_for(&self, dt_s: f64, horizon_s: f64) -> bool {
        self.dt_s == dt_s && self.horizon_s == horizon_s
    }

    /// The track they were tabulated for, its sleepers at offset 0.
    pub fn track(&self) -> &Track {
        &self.track
    }

    /// Δt (s).
    pub fn time_step_s(&self) -> f64 {
        self.dt_s
    }

    /// T, the horizon (s).
    pub fn horizon_s(&self) -> f64 {
        self.horizon_s
    }

    /// The frequency grid (f_max, df) (Hz).
    pub fn frequency_grid_hz(&self) -> (f64, f64) {
        self.grid_hz
    }

    /// The time quadrature they were tabulated for.
    pub fn quadrature(&self) -> Quadrature {
        self.quadrature
    }
}

/// The fits of a [`SleeperKernels`], made on first use. They follow from the kernels, so they take
/// no part in comparing two: kernels are equal whether or not either has made its fits.
#[derive(Debug, Clone, Default)]
struct LazyFits(OnceLock<std::result::Result<SleeperFits, String>>);

impl PartialEq for LazyFits {
    fn eq(&self, _: &LazyFits) -> bool {
        true
    }
}

/// The row of [`SleeperKernels`] for sleeper j's force from a force at `position` behind
/// `sleeper`, if the kernels tabulate that sleeper ([`TABULATED_SLEEPERS`], numbered from it).
#[inline(always)]
fn sleeper_row(j: i64, sleeper: i64, position: usize) -> Option<usize> {
    let (lo, hi) = (*TABULATED_SLEEPERS.start(), *TABULATED_SLEEPERS.end());
    let r = j - sleeper;
    (lo..=hi).contains(&r).then(|| position * (hi - lo + 1) as usize + (r - lo) as usize)
}

/// The rail-seat and ballast forces of the reported sleepers at every step n ≥ `from` (the
/// largest of each over them), by the same time-variant product rule as [`convolve`]; 0 before.
fn sleeper_loads(kernels: &SleeperKernels, placed: &Placed, from: usize) -> SleeperLoads {
    debug_assert_eq!(placed.positions, kernels.positions);
    let n_all = placed.p.len();
    let mut out = SleeperLoads { rail_seat: vec![0.0; n_all], ballast: vec![0.0; n_all] };
    let lags = kernels.rail_seat.lags;
    for n in from..n_all {
        let range = (n.saturating_sub(lags - 1), n);
        let spot = &placed.spots[n];
        let (mut seat_max, mut ballast_max) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for j in REPORTED_SLEEPERS.map(|r| spot.sleeper + r) {
            // Sleeper j, numbered from the sleeper behind a force at (sleeper, position): the
            // rail-seat and ballast kernels' rows are the same, and one pass sums both (the four
            // sleepers' eight sums in one pass spill the registers: slower, measured).
            let row = |sleeper, position| sleeper_row(j, sleeper, position);
            let rows = |sleeper, position| [row(sleeper, position); 2];
            let (w, stretches) = (&placed.weights, &placed.stretches);
            let both = [&kernels.rail_seat, &kernels.ballast];
            let [mut seat, mut ballast] = time_variant_sum(both, kernels.positions, stretches, w, n, range, rows);
            // Node n's own weight, as the last node.
            let q = placed.own_weight(n);
            if q != 0.0 {
                let (next, shift) = next_position(spot.position, kernels.positions);
                let at = |k: &BackToFront, sleeper, position| {
                    row(sleeper, position).map_or(0.0, |r| k.window(r, n, n, n + 1)[0])
                };
                let own = |k: &BackToFront| {
                    let (a, b) = (at(k, spot.sleeper, spot.position), at(k, spot.sleeper + shift, next));
                    q * (a + spot.alpha * (b - a))
                };
                seat += own(&kernels.rail_seat);
                ballast += own(&kernels.ballast);
            }
            seat_max = seat_max.max(seat);
            ballast_max = ballast_max.max(ballast);
        }
        out.rail_seat[n] = seat_max;
        out.ballast[n] = ballast_max;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vector kernel of the time-variant sums gives the plain code's bits, at every length
    /// around its lanes' multiples, and the sums themselves.
    #[test]
    fn two_row_dots_give_the_plain_bits_and_the_sums() {
        #[cfg(target_arch = "x86_64")]
        assert!(crate::simd::level().has_avx2(), "this machine runs the AVX2 kernel");
        let value = |k: usize, seed: f64| ((k as f64 + seed) * 0.7548776662).sin() * (1.0 + k as f64 / 7.0);
        for len in 0..=41 {
            let col = |seed: f64| -> Vec<f64> { (0..len).map(|k| value(k, seed)).collect() };
            let (x, y, a0, a1, b0, b1) = (col(0.1), col(0.2), col(0.3), col(0.4), col(0.5), col(0.6));
            let (a, b) = ([a0.as_slice(), &a1], [b0.as_slice(), &b1]);
            let fast = two_row_dots(&x, &y, a, b);
            let plain = two_row_dots_plain(&x, &y, a, b);
            assert_eq!(fast.map(f64::to_bits), plain.map(f64::to_bits), "length {len}");
            for m in 0..2 {
                let exact: f64 = (0..len).map(|k| x[k] * a[m][k] + y[k] * b[m][k]).sum();
                assert!((fast[m] - exact).abs() <= 1e-13 * (1.0 + exact.abs()), "length {len}: {} {exact}", fast[m]);
            }
        }
    }
}
