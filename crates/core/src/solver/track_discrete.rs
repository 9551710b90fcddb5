//! The rail on discrete sleepers (issue 14): the literal method as a time-variant convolution.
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
//! in P_n with slope Δt(K_{n,n−1} + 2K_{n,n})/6, so [`Side`] is used as it is.
//!
//! The interpolation error: linear interpolation between positions Δℓ·d apart is off by at most
//! (Δℓ·d)²/8·max|∂²h/∂ξ²|, so it falls as 1/P²: the tests measure it by halving the positions
//! (`tests/discrete_solver.rs`).

use super::track_literal::dot;
use super::{Prediction, RailAt, Side};
use crate::error::{Error, Result};
use crate::track::discrete::{ContactQuantity, DiscreteTrack, FrequencyGrid, FrequencyRule};
use crate::track::{MovingGreen, Sleepers, Support, Track};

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
}

impl BayKernel {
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
    /// The sleepers' rail-seat and ballast forces.
    pub sleepers: SleeperKernels,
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
        let Some(s) = sleepers(track) else {
            return Err(Error::invalid("support", "\"continuous\"", "a discrete track's plan needs sleepers"));
        };
        if positions == 0 {
            return Err(Error::invalid("positions", 0.0, "at least 1 position per bay"));
        }
        let d = s.sleeper_spacing_m;
        // The offset does not matter for the kernels: tabulate from a sleeper at 0.
        let discrete = DiscreteTrack::new(*track, d, 0.0)?;
        let sleeper_kernels =
            SleeperKernels::new(track, dt_s, horizon_s, max_frequency_hz, frequency_step_hz, positions)?;
        let frequency_step_hz = frequency_step_hz / FREQUENCY_REFINEMENT;
        let grid = FrequencyGrid { max_frequency_hz, frequency_step_hz, rule: FrequencyRule::EdgeCorrected };
        let xs: Vec<f64> = (0..positions).map(|p| p as f64 / positions as f64 * d).collect();
        let kernel = |q| -> Result<BayKernel> {
            let t = match q {
                ContactQuantity::Displacement => {
                    discrete.causal_contact_green(q, speed_m_s, dt_s, horizon_s, &grid, &xs)
                }
                ContactQuantity::BendingMoment => {
                    discrete.causal_contact_green(q, speed_m_s, dt_s, horizon_s, &grid, &xs)
                }
            }?;
            let lags = t.samples[0].len();
            Ok(BayKernel { positions, lags, samples: t.samples.concat() })
        };
        Ok(DiscretePlan {
            sleeper_spacing_m: d,
            speed_m_s,
            dt_s,
            displacement: kernel(ContactQuantity::Displacement)?,
            moment: kernel(ContactQuantity::BendingMoment)?,
            sleepers: sleeper_kernels,
        })
    }

    /// The displacement kernel above a sleeper (row 0), as a [`MovingGreen`].
    pub fn above_sleeper(&self) -> MovingGreen {
        MovingGreen { dt_s: self.dt_s, samples: self.displacement.row(0).to_vec() }
    }
}

/// Where node i's force acted, for one kernel: the start of its two rows' samples less i (so that
/// lag n − i is at `start + n`) and the weight of the second row.
#[derive(Debug, Clone, Copy)]
struct Node {
    first: isize,
    second: isize,
    alpha: f64,
}

/// The nodes' positions in their bays, for a run on sleepers `sleepers` at speed V and step Δt.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Placement {
    speed_m_s: f64,
    dt_s: f64,
    sleepers: Sleepers,
}

impl Placement {
    /// The placement of a run's nodes.
    pub fn new(sleepers: Sleepers, speed_m_s: f64, dt_s: f64) -> Placement {
        Placement { speed_m_s, dt_s, sleepers }
    }

    /// Node i's rows in `kernel` (the contact at ξᵢ = V·iΔt) and its interpolation weight.
    fn node(&self, kernel: &BayKernel, i: usize) -> Node {
        let (d, offset) = (self.sleepers.sleeper_spacing_m, self.sleepers.sleeper_offset_m);
        let x = self.speed_m_s * (i as f64 * self.dt_s);
        let l = ((x - offset) / d).rem_euclid(1.0) * kernel.positions as f64;
        let p = (l.floor() as usize).min(kernel.positions - 1);
        let alpha = (l - p as f64).clamp(0.0, 1.0);
        let next = (p + 1) % kernel.positions;
        let lags = kernel.lags as isize;
        Node { first: p as isize * lags - i as isize, second: next as isize * lags - i as isize, alpha }
    }
}

/// K_{n,i} = h((n − i)Δt; ξᵢ), 0 beyond the horizon.
#[inline(always)]
fn kernel_at(h: &[f64], lags: usize, node: &Node, i: usize, n: usize) -> f64 {
    if n - i >= lags {
        return 0.0;
    }
    let a = h[(node.first + n as isize) as usize];
    let b = h[(node.second + n as isize) as usize];
    a + node.alpha * (b - a)
}

/// The rail's displacement at the contact by the time-variant direct sum (the module doc).
#[derive(Debug, Clone)]
pub(crate) struct DiscreteLiteral<'a> {
    kernel: &'a BayKernel,
    placement: Placement,
    dt_s: f64,
    /// P_0, …, P_{n−1}.
    forces: Vec<f64>,
    /// Node i's rows, for every node taken and the next one.
    nodes: Vec<Node>,
    /// qᵢ·(1 − αᵢ) and qᵢ·αᵢ for every node whose qᵢ is complete (all but the last).
    weights_first: Vec<f64>,
    weights_second: Vec<f64>,
    /// The next node's displacement less its slope times its force, once predicted.
    history: f64,
}

impl<'a> DiscreteLiteral<'a> {
    /// The direct sum on a plan's displacement kernel, the nodes placed by `placement`.
    pub fn new(plan: &'a DiscretePlan, placement: Placement) -> DiscreteLiteral<'a> {
        let kernel = &plan.displacement;
        let nodes = vec![placement.node(kernel, 0), placement.node(kernel, 1)];
        DiscreteLiteral {
            kernel,
            placement,
            dt_s: plan.dt_s,
            forces: vec![0.0],
            nodes,
            weights_first: Vec::new(),
            weights_second: Vec::new(),
            history: 0.0,
        }
    }
}

impl Side for DiscreteLiteral<'_> {
    type At = RailAt;
    fn predict(&mut self) -> Prediction {
        let n = self.forces.len();
        let (h, lags) = (&self.kernel.samples, self.kernel.lags);
        // Σ over the complete nodes within the horizon, i = max(0, n − N)..=n − 2.
        let start = n.saturating_sub(lags - 1);
        let mut stored = 0.0;
        for i in start..n.saturating_sub(1) {
            let node = &self.nodes[i];
            let a = h[(node.first + n as isize) as usize];
            let b = h[(node.second + n as isize) as usize];
            stored += self.weights_first[i] * a + self.weights_second[i] * b;
        }
        let d6 = self.dt_s / 6.0;
        let p1 = self.forces[n - 1];
        let p2 = if n >= 2 { self.forces[n - 2] } else { 0.0 };
        let k1 = kernel_at(h, lags, &self.nodes[n - 1], n - 1, n);
        let k0 = kernel_at(h, lags, &self.nodes[n], n, n);
        self.history = stored + k1 * d6 * (p2 + 4.0 * p1) + k0 * d6 * p1;
        Prediction { at_zero_force_m: self.history, compliance_m_n: d6 * (k1 + 2.0 * k0) }
    }

    fn advance(&mut self, p: f64) -> RailAt {
        let n = self.forces.len();
        let (h, lags) = (&self.kernel.samples, self.kernel.lags);
        let d6 = self.dt_s / 6.0;
        let k1 = kernel_at(h, lags, &self.nodes[n - 1], n - 1, n);
        let k0 = kernel_at(h, lags, &self.nodes[n], n, n);
        let w = self.history + d6 * (k1 + 2.0 * k0) * p;
        // q_{n−1} is complete now.
        let p1 = self.forces[n - 1];
        let p2 = if n >= 2 { self.forces[n - 2] } else { 0.0 };
        let q = d6 * (p2 + 4.0 * p1 + p);
        let alpha = self.nodes[n - 1].alpha;
        self.weights_first.push(q * (1.0 - alpha));
        self.weights_second.push(q * alpha);
        self.forces.push(p);
        let next = self.placement.node(self.kernel, n + 1);
        self.nodes.push(next);
        RailAt { rail_m: w }
    }
}

/// y_n = Σᵢ K_{n,i}·qᵢ (the module doc) at every step n ≥ `from` for the forces `p` (P_0 = 0), with
/// `kernel` interpolated at the nodes' positions; 0 before `from`.
pub(crate) fn convolve(kernel: &BayKernel, placement: Placement, dt_s: f64, p: &[f64], from: usize) -> Vec<f64> {
    let n_all = p.len();
    let mut out = vec![0.0; n_all];
    if n_all == 0 {
        return out;
    }
    let d6 = dt_s / 6.0;
    let at = |i: isize| if i < 0 || i as usize >= n_all { 0.0 } else { p[i as usize] };
    // The complete weights (i < n); the last node's own is Δt(P_{n−1} + 2P_n)/6.
    let q: Vec<f64> = (0..n_all as isize).map(|i| d6 * (at(i - 1) + 4.0 * at(i) + at(i + 1))).collect();
    let nodes: Vec<Node> = (0..n_all).map(|i| placement.node(kernel, i)).collect();
    let lags = kernel.lags;
    let h = &kernel.samples;
    // K_{n,i} gathered for i = start..n, then one dot product with the weights.
    let mut k_n = vec![0.0; lags];
    for (n, y) in out.iter_mut().enumerate().skip(from) {
        let start = n.saturating_sub(lags - 1);
        for (k, i) in (start..n).enumerate() {
            k_n[k] = kernel_at(h, lags, &nodes[i], i, n);
        }
        let own = kernel_at(h, lags, &nodes[n], n, n) * d6 * (at(n as isize - 1) + 2.0 * p[n]);
        *y = dot(&k_n[..n - start], &q[start..n]) + own;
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
    /// `[position][sleeper][lag]`, sleepers as [`TABULATED_SLEEPERS`].
    rail_seat: Vec<Vec<Vec<f64>>>,
    ballast: Vec<Vec<Vec<f64>>>,
    positions: usize,
    lags: usize,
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
        let Some(s) = sleepers(track) else {
            return Err(Error::invalid("support", "\"continuous\"", "a discrete track's kernels need sleepers"));
        };
        let d = s.sleeper_spacing_m;
        let discrete = DiscreteTrack::new(*track, d, 0.0)?;
        let grid = FrequencyGrid { max_frequency_hz, frequency_step_hz, rule: FrequencyRule::Trapezoid };
        let xs: Vec<f64> = (0..positions).map(|p| p as f64 / positions as f64 * d).collect();
        let sleepers: Vec<i64> = TABULATED_SLEEPERS.collect();
        let g = discrete.causal_sleeper_force_green(dt_s, horizon_s, &grid, &xs, &sleepers)?;
        let lags = g.rail_seat[0][0].len();
        Ok(SleeperKernels { rail_seat: g.rail_seat, ballast: g.ballast, positions, lags })
    }
}

/// The largest rail-seat and ballast forces over the reported sleepers at every step (N).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SleeperLoads {
    pub rail_seat: Vec<f64>,
    pub ballast: Vec<f64>,
}

impl SleeperLoads {
    /// Not computed: NaN.
    pub fn unknown(n: usize) -> SleeperLoads {
        SleeperLoads { rail_seat: vec![f64::NAN; n], ballast: vec![f64::NAN; n] }
    }
}

/// Node i's place for the sleeper kernels: its sleeper, its two positions' rows (the second one
/// row 0 of the next bay when it wraps) and the weight of the second.
#[derive(Debug, Clone, Copy)]
struct SleeperNode {
    sleeper: i64,
    first: usize,
    second: usize,
    /// 1 when the second row is row 0 of the next bay (its sleepers counted from the next one).
    shift: i64,
    alpha: f64,
}

impl Placement {
    fn sleeper_node(&self, positions: usize, i: usize) -> SleeperNode {
        let (d, offset) = (self.sleepers.sleeper_spacing_m, self.sleepers.sleeper_offset_m);
        let x = self.speed_m_s * (i as f64 * self.dt_s);
        let bays = (x - offset) / d;
        let sleeper = bays.floor();
        let l = (bays - sleeper).clamp(0.0, 1.0) * positions as f64;
        let p = (l.floor() as usize).min(positions - 1);
        let alpha = (l - p as f64).clamp(0.0, 1.0);
        let (second, shift) = if p + 1 == positions { (0, 1) } else { (p + 1, 0) };
        SleeperNode { sleeper: sleeper as i64, first: p, second, shift, alpha }
    }
}

/// The rail-seat and ballast forces of the reported sleepers at every step n ≥ `from` (the
/// largest of each over them), by the same time-variant product rule as [`convolve`]; 0 before.
pub(crate) fn sleeper_loads(
    kernels: &SleeperKernels,
    placement: Placement,
    dt_s: f64,
    p: &[f64],
    from: usize,
) -> SleeperLoads {
    let n_all = p.len();
    let mut out = SleeperLoads { rail_seat: vec![0.0; n_all], ballast: vec![0.0; n_all] };
    let d6 = dt_s / 6.0;
    let at = |i: isize| if i < 0 || i as usize >= n_all { 0.0 } else { p[i as usize] };
    let nodes: Vec<SleeperNode> = (0..n_all).map(|i| placement.sleeper_node(kernels.positions, i)).collect();
    let (lo, hi) = (*TABULATED_SLEEPERS.start(), *TABULATED_SLEEPERS.end());
    let lags = kernels.lags;
    for n in from..n_all {
        let start = n.saturating_sub(lags - 1);
        let here = nodes[n].sleeper;
        let (mut seat_max, mut ballast_max) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for j in REPORTED_SLEEPERS.map(|r| here + r) {
            let (mut seat, mut ballast) = (0.0, 0.0);
            for (i, node) in nodes.iter().enumerate().take(n + 1).skip(start) {
                let q = if i == n {
                    d6 * (at(n as isize - 1) + 2.0 * p[n])
                } else {
                    d6 * (at(i as isize - 1) + 4.0 * p[i] + p[i + 1])
                };
                if q == 0.0 {
                    continue;
                }
                let lag = n - i;
                let row = |pos: usize, rel: i64, k: &Vec<Vec<Vec<f64>>>| {
                    if rel < lo || rel > hi {
                        0.0
                    } else {
                        k[pos][(rel - lo) as usize][lag]
                    }
                };
                let r1 = j - node.sleeper;
                let r2 = r1 - node.shift;
                let a = node.alpha;
                let s1 = row(node.first, r1, &kernels.rail_seat);
                let s2 = row(node.second, r2, &kernels.rail_seat);
                let b1 = row(node.first, r1, &kernels.ballast);
                let b2 = row(node.second, r2, &kernels.ballast);
                seat += q * (s1 + a * (s2 - s1));
                ballast += q * (b1 + a * (b2 - b1));
            }
            seat_max = seat_max.max(seat);
            ballast_max = ballast_max.max(ballast);
        }
        out.rail_seat[n] = seat_max;
        out.ballast[n] = ballast_max;
    }
    out
}
