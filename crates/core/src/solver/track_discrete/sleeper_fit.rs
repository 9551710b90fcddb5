//! The sleepers' forces for the fast method: each kernel's body as damped exponentials whose poles
//! every row shares, convolved per sleeper by recursions.
//!
//! A sleeper's rail-seat (or ballast) force is R_J(n) = Σᵢ K_{row(i, J)}(n − i)·qᵢ, the row given by
//! where node i's force acted relative to sleeper J (one of [`super::TABULATED_SLEEPERS`] × P bay
//! positions, interpolated between two). The literal method sums it directly over all 1 501 lags
//! for each of the four reported sleepers at every step: four fifths of a run. Here the lags are
//! split, as the continuous track's fast convolution splits its taps ([`crate::solver::track_fast`]):
//! - the head, lags 0..=H ([`SLEEPER_HEAD`]), summed directly as the literal method does;
//! - the body, lags H + 1..=E (E = N, the horizon), replaced in every row by
//!   f_r(lag) = Re Σ_m c_{r,m} z_m^{lag−H−1}: the poles z_m found once for all the rows (ESPRIT on
//!   the stacked Hankel-like matrices of every row, [`crate::expfit::subspace_of_channels`]), the
//!   amplitudes c_{r,m} by least squares per row. The rows are the force at a fixed sleeper for a
//!   force at a fixed point, so they are the track's own free response: one set of poles serves all.
//!
//! For one sleeper the body is then Σ_m Re v_m(n), v_m(n) = Σ_{lag} z_m^{lag−H−1}·u_m(n − lag) with
//! u_m(i) node i's weights times its two rows' amplitudes, and v_m(n + 1) = z_m·v_m(n) + u_m(n − H)
//! − z_m^K·u_m(n − E) (K = E − H): the last term stops each exponential at the horizon exactly, as
//! the literal sum does. The body's fit over a finite horizon needs a few poles with |z| > 1 (the
//! kernels still ring at the horizon); after the loop every force is known, so those terms run
//! backwards in time, where they decay, and no recursion amplifies its rounding. Each sleeper's
//! recursions run over the steps it is reported, started by a direct sum.
//!
//! **Error bound**: see [`SleeperFits`].

use super::{
    next_position, sleeper_row, BackToFront, Placed, SleeperKernels, SleeperLoads, REPORTED_SLEEPERS,
    TABULATED_SLEEPERS,
};
use crate::expfit::{admissible_poles, lag_set, least_squares_many, subspace_of_channels, term_counts};
use num_complex::Complex64;

/// The heads tried, shortest first: the lags 0..=H of the sleepers' kernels are summed directly
/// (5.1 ms at the default Δt for the first).
pub const SLEEPER_HEADS: [usize; 3] = [128, 256, 512];

/// The largest accepted error bound ε of a fit of the sleepers' kernels, relative to the static
/// force under the largest contact force ([`SleeperFits`]).
pub const SLEEPER_TOLERANCE: f64 = 1e-5;

/// The most exponential terms tried (a complex-conjugate pair counts two). At 100 the Timoshenko
/// rail's kernels by the corrected quadrature's exact taps (whose weight lifts the shear cut-off's
/// ringing by about 17%) missed the tolerance (1.25·10⁻⁵ with 99 terms) and its fast runs fell
/// back to the direct sums; at 128 they fit with 105 terms (a bogie's with 102). Fits found with
/// fewer terms are the same as before.
const MAX_TERMS: usize = 128;

/// c: the Hankel-like matrix has the lags 0..c, then c/2 pairs spread over half the body.
const LAG_PAIRS: usize = 120;

/// The first term count tried: the singular values above this fraction of the largest.
const FIRST_CUT: f64 = 1e-4;

/// The rows of each kernel row's Hankel-like matrix.
const ROWS_PER_CHANNEL: usize = 8;

// The fast path sums the reported sleepers four at once (one AVX2 register each force).
const _: () = assert!(*REPORTED_SLEEPERS.end() - *REPORTED_SLEEPERS.start() + 1 == 4, "four reported sleepers");

/// The terms of a recursion step at once (each set of terms is padded with zero terms to a
/// multiple): four lanes of the vector unit.
const LANES: usize = 4;

/// How a fit of one force's kernels came out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SleeperFitReport {
    /// The exponential terms (a complex-conjugate pair counts two).
    pub terms: usize,
    /// Those run backwards in time (|z| > 1), counted the same way.
    pub backward: usize,
    /// ε, the error bound ([`SleeperFits`]).
    pub error_bound: f64,
}

/// One force's kernels with their bodies fitted: the recursions' poles and each row's amplitudes.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceFit {
    /// H, the head's lags.
    head: usize,
    /// K = E − H, the body's lags.
    body: usize,
    /// The forward terms' poles z, then the backward terms' 1/z.
    zr: Vec<f64>,
    zi: Vec<f64>,
    /// The number of forward terms.
    forward: usize,
    /// Per row (and a last row of zeros), per term: the amplitude of a node's weight when it
    /// enters (c, or c·z^{K−1} backwards) and when it leaves (c·z^K, or c/z backwards).
    enter_re: Vec<f64>,
    enter_im: Vec<f64>,
    leave_re: Vec<f64>,
    leave_im: Vec<f64>,
    /// The poles as fitted (a pair by its member with Im > 0): another set of the same track's
    /// sleeper kernels (a bogie's, over more sleepers) is fitted on them ([`ForceFit::on_poles`]).
    poles: Vec<Complex64>,
    /// How the fit came out.
    pub report: SleeperFitReport,
}

/// Both forces' fits: what the fast method needs beyond [`SleeperKernels`].
///
/// Each kernel row's lags after a head of H are fitted by Re Σ_m c_{r,m} z_m^{lag−H−1}, the poles
/// shared by all the rows, and convolved per sleeper by one recursion per term.
///
/// **Error bound.** At every lag the body's largest error over the rows, summed over the lags and
/// divided by the sum of the row of a force above the sleeper itself (the static force of a unit
/// load there: the rail-seat force's, which in statics is the ballast force's too), is ε: the fast
/// force differs from the literal one by at most ε times the static force under the largest
/// contact force, for any force history (the interpolation between two rows is a convex
/// combination, and each node's weight is at most Δt·max P), plus the recursions' rounding
/// (measured below 10⁻¹⁰ of it: the tests). A fit is accepted when ε ≤ [`SLEEPER_TOLERANCE`];
/// otherwise the fast method takes the literal sums for the sleepers.
///
/// A bogie's kernels, over the sleepers both wheels' forces reach, hold sets of rows that one
/// wheel's forces reach (its own: the one wheel's sleepers; the other's: those a bay count away):
/// ε is taken over each set's rows as above, and the largest of them is the bound, so each wheel's
/// part of a force is within ε times the static force under that wheel's largest force.
#[derive(Debug, Clone, PartialEq)]
pub struct SleeperFits {
    /// H: the lags 0..=H are summed directly.
    pub head: usize,
    /// The rail-seat forces'.
    pub rail_seat: ForceFit,
    /// The ballast forces'.
    pub ballast: ForceFit,
    /// The head's lags of both kernels, laid out for the four reported sleepers at once.
    heads: HeadTable,
}

/// The sleepers around [`REPORTED_SLEEPERS`] that the head table holds zeros for, on each side.
const HEAD_PAD: usize = 4;

/// The kernels' lags 0..=H as [position][lag][sleeper][force]: the sleepers (the
/// [`TABULATED_SLEEPERS`], with [`HEAD_PAD`] zeros on either side) innermost but for the force, so
/// that the four reported sleepers, consecutive, are one load for each force.
#[derive(Debug, Clone, PartialEq)]
struct HeadTable {
    /// The first sleeper of the table (numbered from the sleeper behind the force), padding aside.
    lo: i64,
    /// H + 1.
    lags: usize,
    /// The sleepers per (position, lag), padding included.
    width: usize,
    rail_seat: Vec<f64>,
    ballast: Vec<f64>,
}

impl HeadTable {
    /// The table of the kernels `sleepers` over their sleepers, numbered from the one behind
    /// the force.
    fn new(sleepers: &SleeperSet, head: usize) -> HeadTable {
        let (lo, count, positions) = (sleepers.lo, sleepers.count, sleepers.positions);
        let width = count + 2 * HEAD_PAD;
        let lags = head + 1;
        let table = |k: &BackToFront| {
            let mut t = vec![0.0; positions * lags * width];
            for p in 0..positions {
                for r in 0..count {
                    // Row (p, r), back to front: lag l at lags − 1 − l (none: zeros).
                    let Some(i) = (sleepers.row)(p, r) else { continue };
                    let row = &k.samples[i * k.lags..(i + 1) * k.lags];
                    for l in 0..lags {
                        t[(p * lags + l) * width + HEAD_PAD + r] = row[k.lags - 1 - l];
                    }
                }
            }
            t
        };
        HeadTable { lo, lags, width, rail_seat: table(sleepers.rail_seat), ballast: table(sleepers.ballast) }
    }

    /// The head of the four reported sleepers' forces at step n from the forces `placed` (the lags
    /// 0..=H; node n's own weight as the last node), as (rail seat, ballast), sleeper `first` first.
    #[inline(always)]
    fn sum<const AVX2: bool>(&self, placed: &Placed, positions: usize, n: usize, first: i64) -> ([f64; 4], [f64; 4]) {
        let lo = self.lo;
        let (mut seat, mut ballast) = ([0.0; 4], [0.0; 4]);
        let (width, lags) = (self.width, self.lags);
        // The column of sleeper `first` for a node behind `sleeper`, if the table has it.
        let column = |sleeper: i64| {
            let r = first - sleeper - lo + HEAD_PAD as i64;
            (0..=width as i64 - 4).contains(&r).then_some(r as usize)
        };
        let next = |position: usize| next_position(position, positions);
        // The stored nodes n − H..n − 1, stretch by stretch: along one, each lag one row further.
        let (w1, w2) = (&placed.weights.first, &placed.weights.second);
        let mut runs: [(&[f64], usize); 2] = [(&[], 0); 2];
        placed.stretches.within(n.saturating_sub(lags - 1), n, |r, from, to| {
            let (p2, shift) = next(r.position);
            // Each row's run: the weights of the nodes from..to, and where node `from`'s lag is.
            let mut count = 0;
            if let Some(c) = column(r.sleeper) {
                runs[count] = (&w1[from..to], (r.position * lags + n - from) * width + c);
                count += 1;
            }
            if let Some(c) = column(r.sleeper + shift) {
                runs[count] = (&w2[from..to], (p2 * lags + n - from) * width + c);
                count += 1;
            }
            for &(w, at) in &runs[..count] {
                self.run::<AVX2>(w, at, &mut seat, &mut ballast);
            }
        });
        let mut add = |k: f64, at: usize| {
            let (a, b) = (&self.rail_seat[at..at + 4], &self.ballast[at..at + 4]);
            for l in 0..4 {
                seat[l] += k * a[l];
                ballast[l] += k * b[l];
            }
        };
        // Node n's own weight, as the last node, at lag 0.
        let spot = &placed.spots[n];
        let q = placed.own_weight(n);
        let (p2, shift) = next(spot.position);
        if let Some(c) = column(spot.sleeper) {
            add(q * (1.0 - spot.alpha), spot.position * lags * width + c);
        }
        if let Some(c) = column(spot.sleeper + shift) {
            add(q * spot.alpha, p2 * lags * width + c);
        }
        (seat, ballast)
    }

    /// Adds w_k times the table's four sleepers at `at` − k·width (the node k of a run further on
    /// is one lag less) to both forces' sums, in AVX2 operations when asked (the same bits).
    #[inline(always)]
    fn run<const AVX2: bool>(&self, w: &[f64], at: usize, seat: &mut [f64; 4], ballast: &mut [f64; 4]) {
        let width = self.width;
        if w.is_empty() {
            return;
        }
        let last = at - (w.len() - 1) * width;
        let (a, b) = (&self.rail_seat[last..at + 4], &self.ballast[last..at + 4]);
        if AVX2 {
            #[cfg(target_arch = "x86_64")]
            debug_assert!(crate::simd::level().has_avx2());
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX2 is only asked for by `largest_avx2`, on a CPU that has it; the reads are
            // within `a` and `b`, which end 4 after the first node's sleepers.
            unsafe {
                use std::arch::x86_64::*;
                let (mut s, mut t) = (_mm256_loadu_pd(seat.as_ptr()), _mm256_loadu_pd(ballast.as_ptr()));
                for (k, &wk) in w.iter().enumerate() {
                    let off = (w.len() - 1 - k) * width;
                    let kv = _mm256_set1_pd(wk);
                    s = _mm256_add_pd(s, _mm256_mul_pd(kv, _mm256_loadu_pd(a.as_ptr().add(off))));
                    t = _mm256_add_pd(t, _mm256_mul_pd(kv, _mm256_loadu_pd(b.as_ptr().add(off))));
                }
                _mm256_storeu_pd(seat.as_mut_ptr(), s);
                _mm256_storeu_pd(ballast.as_mut_ptr(), t);
                return;
            }
        }
        for (k, &wk) in w.iter().enumerate() {
            let off = (w.len() - 1 - k) * width;
            for l in 0..4 {
                seat[l] += wk * a[off + l];
                ballast[l] += wk * b[off + l];
            }
        }
    }
}

impl SleeperFits {
    /// Fits both kernels of `kernels`; Err says which found no fit meeting the tolerance, and why.
    ///
    /// Both take the same head, the shortest of [`SLEEPER_HEADS`] after which both bodies fit.
    pub fn new(kernels: &SleeperKernels) -> Result<SleeperFits, String> {
        let (lo, hi) = (*TABULATED_SLEEPERS.start(), *TABULATED_SLEEPERS.end());
        let count = (hi - lo + 1) as usize;
        let row = move |p: usize, r: usize| Some(p * count + r);
        let set = SleeperSet {
            rail_seat: &kernels.rail_seat,
            ballast: &kernels.ballast,
            positions: kernels.positions,
            lo,
            count,
            row: &row,
            static_row: static_row(),
            groups: vec![(0..kernels.positions * count).collect()],
        };
        SleeperFits::of(&set)
    }

    /// Fits both kernels of `sleepers` (as [`SleeperFits::new`]).
    pub(super) fn of(sleepers: &SleeperSet) -> Result<SleeperFits, String> {
        let mut why = String::new();
        for head in SLEEPER_HEADS {
            let fit = |k, name| {
                ForceFit::new(k, sleepers.static_row, head, &sleepers.groups)
                    .map_err(|e| format!("{name} after {head} lags: {e}"))
            };
            match fit(sleepers.rail_seat, "rail seat").and_then(|r| Ok((r, fit(sleepers.ballast, "ballast")?))) {
                Ok((rail_seat, ballast)) => {
                    return Ok(SleeperFits { head, rail_seat, ballast, heads: HeadTable::new(sleepers, head) })
                }
                Err(e) => why = e,
            }
        }
        Err(why)
    }

    /// The fits of another set of the same track's sleeper kernels (a bogie's, over the sleepers
    /// both wheels' forces reach) on these fits' poles and head: the kernels' bodies are the
    /// track's free response, whichever sleeper and force they are of, so the poles found for the
    /// one wheel's sleepers serve them, and only each row's amplitudes are fitted (least squares).
    /// When that misses the tolerance (the sleepers beyond the one wheel's take waves the track's
    /// fit did not need), a fit of their own after the same head.
    pub(super) fn for_sleepers(&self, sleepers: &SleeperSet) -> Result<SleeperFits, String> {
        let refit = |fit: &ForceFit, k: &BackToFront, name: &str| {
            fit.on_poles(k, sleepers.static_row, &sleepers.groups)
                .map_err(|e| format!("{name} on the track's poles: {e}"))
        };
        let head = self.head;
        let own = |k, name| {
            ForceFit::new(k, sleepers.static_row, head, &sleepers.groups)
                .map_err(|e| format!("{name} after {head} lags: {e}"))
        };
        let fit = |track: &ForceFit, k, name| {
            refit(track, k, name).or_else(|a| own(k, name).map_err(|b| format!("{a}; {b}")))
        };
        let rail_seat = fit(&self.rail_seat, sleepers.rail_seat, "rail seat")?;
        let ballast = fit(&self.ballast, sleepers.ballast, "ballast")?;
        Ok(SleeperFits { head, rail_seat, ballast, heads: HeadTable::new(sleepers, head) })
    }
}

/// A set of sleeper-force kernels over a bay, as the fits and the head table read them: the rows
/// of the rail-seat and ballast kernels (back to front) for each bay position and each sleeper
/// `lo + r` (r = 0..count, numbered from the sleeper behind the force), and the row of a force
/// above the sleeper itself (the error bound's scale).
pub(super) struct SleeperSet<'k> {
    pub(super) rail_seat: &'k BackToFront,
    pub(super) ballast: &'k BackToFront,
    pub(super) positions: usize,
    pub(super) lo: i64,
    pub(super) count: usize,
    /// The row of (position p, sleeper lo + r), if tabulated.
    pub(super) row: &'k dyn Fn(usize, usize) -> Option<usize>,
    pub(super) static_row: usize,
    /// The sets of rows that one contact's forces reach (the one wheel: every row): the error
    /// bound is each set's, the largest of them ([`SleeperFits`]).
    pub(super) groups: Vec<Vec<usize>>,
}

/// The row of a force at the sleeper itself (position 0, the sleeper behind it): its sum is the
/// static force of a unit load there.
fn static_row() -> usize {
    (0 - TABULATED_SLEEPERS.start()) as usize
}

impl ForceFit {
    /// Fits the bodies of every row of `kernel` (stored back to front); the error bound is taken
    /// relative to the sum of row `static_row`.
    fn new(kernel: &BackToFront, static_row: usize, h: usize, groups: &[Vec<usize>]) -> Result<ForceFit, String> {
        let lags = kernel.lags;
        let rows: Vec<Vec<f64>> =
            kernel.samples.chunks_exact(lags).map(|r| r.iter().rev().copied().collect()).collect();
        let e = lags - 1;
        if e < h + 4 * LAG_PAIRS + ROWS_PER_CHANNEL {
            return Err(format!("a horizon of {lags} steps is too short for a fit after {h} direct lags"));
        }
        let k = e - h;
        let bodies: Vec<&[f64]> = rows.iter().map(|r| &r[h + 1..=e]).collect();
        let norm: f64 = rows[static_row].iter().sum();
        if !(norm > 0.0 && norm.is_finite()) {
            return Err("the static force is not positive".into());
        }
        let sub = subspace_of_channels(&bodies, &lag_set(LAG_PAIRS, k / 2), ROWS_PER_CHANNEL);
        let sigma = &sub.sigma;
        let most = MAX_TERMS.min(sub.shifts.len() - 1).min(sigma.len() - 1);
        let mut last = String::from("no admissible fit");
        for m in term_counts(sigma, FIRST_CUT, most) {
            let poles = match admissible_poles(&sub, m, k) {
                Ok(p) => p,
                Err(why) => {
                    last = format!("{m} terms: {why}");
                    continue;
                }
            };
            match ForceFit::with_poles(&bodies, &poles, norm, h, groups) {
                Ok(fit) if fit.report.error_bound <= SLEEPER_TOLERANCE => return Ok(fit),
                Ok(fit) => {
                    last = format!("{m} terms: error bound {:.2e} above {SLEEPER_TOLERANCE:e}", fit.report.error_bound)
                }
                Err(why) => last = format!("{m} terms: {why}"),
            }
        }
        Err(last)
    }

    /// The fit of another kernel's rows (stored back to front, of the same lags) on this fit's
    /// poles and head: each row's amplitudes by least squares; Err when the error bound (relative
    /// to the sum of row `static_row`) is above [`SLEEPER_TOLERANCE`].
    fn on_poles(&self, kernel: &BackToFront, static_row: usize, groups: &[Vec<usize>]) -> Result<ForceFit, String> {
        let (lags, h) = (kernel.lags, self.head);
        if lags != h + self.body + 1 {
            return Err(format!("{lags} lags against the fit's {}", h + self.body + 1));
        }
        let rows: Vec<Vec<f64>> =
            kernel.samples.chunks_exact(lags).map(|r| r.iter().rev().copied().collect()).collect();
        let bodies: Vec<&[f64]> = rows.iter().map(|r| &r[h + 1..]).collect();
        let norm: f64 = rows[static_row].iter().sum();
        if !(norm > 0.0 && norm.is_finite()) {
            return Err("the static force is not positive".into());
        }
        let fit = ForceFit::with_poles(&bodies, &self.poles, norm, h, groups)?;
        if fit.report.error_bound > SLEEPER_TOLERANCE {
            return Err(format!("error bound {:.2e} above {SLEEPER_TOLERANCE:e}", fit.report.error_bound));
        }
        Ok(fit)
    }

    /// The amplitudes of `poles` in every body, and the error bound against the exact samples.
    /// The error bound is the largest over `groups` (sets of rows), each taken over its rows.
    fn with_poles(
        bodies: &[&[f64]],
        poles: &[Complex64],
        norm: f64,
        head: usize,
        groups: &[Vec<usize>],
    ) -> Result<ForceFit, String> {
        let k = bodies[0].len();
        let mut worst = vec![vec![0.0_f64; k]; groups.len()];
        let mut member: Vec<Vec<usize>> = vec![Vec::new(); bodies.len()];
        for (g, rows) in groups.iter().enumerate() {
            for &r in rows {
                member[r].push(g);
            }
        }
        // Per row: the terms as (z, c), a real pole as a complex one with Im = 0.
        let mut amplitudes: Vec<Vec<(Complex64, Complex64)>> = Vec::with_capacity(bodies.len());
        for ((body, fit), member) in bodies.iter().zip(least_squares_many(bodies, poles)?).zip(&member) {
            let errors: Vec<f64> = fit.eval(k).into_iter().zip(body.iter()).map(|(f, y)| (f - y).abs()).collect();
            for &g in member {
                for (w, e) in worst[g].iter_mut().zip(&errors) {
                    *w = w.max(*e);
                }
            }
            let real = fit.real.iter().map(|&(z, c)| (Complex64::new(z, 0.0), Complex64::new(c, 0.0)));
            amplitudes.push(real.chain(fit.pairs.iter().copied()).collect());
        }
        // The largest group's (a NaN kept, to be refused below).
        let error_bound =
            worst
                .iter()
                .map(|w| w.iter().sum::<f64>() / norm)
                .fold(0.0_f64, |m, e| if e > m || e.is_nan() { e } else { m });
        if !error_bound.is_finite() {
            return Err("non-finite fit".into());
        }
        // Forward terms first, then backward ones (|z| > 1), each with its recursion's pole.
        let terms: Vec<(usize, bool)> = {
            let z = &amplitudes[0];
            let mut t: Vec<(usize, bool)> = (0..z.len()).map(|i| (i, z[i].0.norm() > 1.0)).collect();
            t.sort_by_key(|&(_, back)| back);
            t
        };
        // Each set padded with zero terms to a multiple of the lanes of `step`.
        let pad = |set: Vec<Option<usize>>| {
            let mut set = set;
            set.resize(set.len().div_ceil(LANES) * LANES, None);
            set
        };
        let forward = pad(terms.iter().filter(|t| !t.1).map(|t| Some(t.0)).collect());
        let backward = pad(terms.iter().filter(|t| t.1).map(|t| Some(t.0)).collect());
        let zero = Complex64::new(0.0, 0.0);
        let pole = |i: usize| amplitudes[0][i].0;
        let recursion = |i: Option<usize>, back: bool| match i {
            None => zero,
            Some(i) if back => Complex64::new(1.0, 0.0) / pole(i),
            Some(i) => pole(i),
        };
        let all: Vec<(Option<usize>, bool)> =
            forward.iter().map(|&i| (i, false)).chain(backward.iter().map(|&i| (i, true))).collect();
        let (zr, zi) = all.iter().map(|&(i, back)| recursion(i, back)).map(|z| (z.re, z.im)).unzip();
        let (mut enter, mut leave) = (Vec::<Complex64>::new(), Vec::<Complex64>::new());
        for row in amplitudes.iter().map(Some).chain([None]) {
            for &(i, back) in &all {
                let (z, c) = match (row, i) {
                    (Some(r), Some(i)) => r[i],
                    _ => (zero, zero),
                };
                let (a, b) = if back { (c * z.powu(k as u32 - 1), c / z) } else { (c, c * z.powu(k as u32)) };
                let finite = |x: Complex64| if x.re.is_finite() && x.im.is_finite() { x } else { zero };
                enter.push(finite(a));
                leave.push(finite(b));
            }
        }
        // A pair counts two, as in `terms`.
        let backward_terms = backward.iter().flatten().map(|&i| if pole(i).im == 0.0 { 1 } else { 2 }).sum();
        let forward = forward.len();
        let report = SleeperFitReport {
            terms: poles.iter().map(|z| if z.im == 0.0 { 1 } else { 2 }).sum(),
            backward: backward_terms,
            error_bound,
        };
        let (enter_re, enter_im) = enter.iter().map(|c| (c.re, c.im)).unzip();
        let (leave_re, leave_im) = leave.iter().map(|c| (c.re, c.im)).unzip();
        let poles = poles.to_vec();
        Ok(ForceFit { head, body: k, zr, zi, forward, enter_re, enter_im, leave_re, leave_im, poles, report })
    }

    /// The number of terms (a complex pair is one term here).
    fn terms(&self) -> usize {
        self.zr.len()
    }
}

/// The bodies' part of one sleeper's two forces at the steps it is reported.
struct Bodies {
    /// The first step.
    from: usize,
    rail_seat: Vec<f64>,
    ballast: Vec<f64>,
}

/// Node i's two rows for sleeper j (the zero row when the kernels have none) and weights.
#[inline(always)]
fn node_rows<R: Fn(i64, i64, usize) -> Option<usize>>(
    placed: &Placed,
    positions: usize,
    rows: &R,
    zero: usize,
    j: i64,
    i: usize,
) -> ([usize; 2], [f64; 2]) {
    let spot = &placed.spots[i];
    let row = |sleeper, position| rows(j, sleeper, position).unwrap_or(zero);
    let (next, shift) = next_position(spot.position, positions);
    (
        [row(spot.sleeper, spot.position), row(spot.sleeper + shift, next)],
        [placed.weights.first[i], placed.weights.second[i]],
    )
}

/// Sleeper j's two bodies (rail seat, ballast) at the steps a..b (the module doc's recursions), in
/// AVX2 operations where the CPU has them (the same operations, so the same bits: no fused
/// multiply-add).
fn bodies<R: Fn(i64, i64, usize) -> Option<usize>>(
    fits: &SleeperFits,
    placed: &Placed,
    positions: usize,
    rows: &R,
    j: i64,
    window: (usize, usize),
) -> Bodies {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::simd::level().has_avx2() {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { bodies_avx2(fits, placed, positions, rows, j, window) };
        }
    }
    bodies_plain(fits, placed, positions, rows, j, window)
}

/// [`bodies`] compiled for AVX2.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn bodies_avx2<R: Fn(i64, i64, usize) -> Option<usize>>(
    fits: &SleeperFits,
    placed: &Placed,
    positions: usize,
    rows: &R,
    j: i64,
    window: (usize, usize),
) -> Bodies {
    bodies_with::<true, R>(fits, placed, positions, rows, j, window)
}

fn bodies_plain<R: Fn(i64, i64, usize) -> Option<usize>>(
    fits: &SleeperFits,
    placed: &Placed,
    positions: usize,
    rows: &R,
    j: i64,
    window: (usize, usize),
) -> Bodies {
    bodies_with::<false, R>(fits, placed, positions, rows, j, window)
}

#[inline(always)]
fn bodies_with<const AVX2: bool, R: Fn(i64, i64, usize) -> Option<usize>>(
    fits: &SleeperFits,
    placed: &Placed,
    positions: usize,
    rows: &R,
    j: i64,
    (a, b): (usize, usize),
) -> Bodies {
    // Both fits have the same rows, so the same zero row.
    let zero = fits.rail_seat.enter_re.len() / fits.rail_seat.terms() - 1;
    // The nodes a − 1 − E..b: their rows for sleeper j and weights, zero weights before node 0.
    let first = a as isize - 1 - (fits.head + fits.rail_seat.body) as isize;
    let nodes: Vec<Node> =
        (first..b as isize)
            .map(|i| {
                if i < 0 {
                    ([zero, zero], [0.0, 0.0])
                } else {
                    node_rows(placed, positions, rows, zero, j, i as usize)
                }
            })
            .collect();
    let at = |i: isize| nodes[(i - first) as usize];
    Bodies {
        from: a,
        rail_seat: fits.rail_seat.body::<AVX2>(&at, (a, b)),
        ballast: fits.ballast.body::<AVX2>(&at, (a, b)),
    }
}

impl ForceFit {
    /// The body at the steps a..b, the nodes' rows and weights from `node`.
    #[inline(always)]
    fn body<const AVX2: bool>(&self, node: &impl Fn(isize) -> Node, (a, b): (usize, usize)) -> Vec<f64> {
        let mut out = vec![0.0; b - a];
        let (h, e) = (self.head as isize, (self.head + self.body) as isize);
        let zero = self.enter_re.len() / self.terms() - 1;
        let mut v = State::new(self.terms());
        let (fwd, back) = (0..self.forward, self.forward..self.terms());
        let none = ([zero, zero], [0.0, 0.0]);
        // Forward: v(a) = Σ_{m<K} z^m u(a − H − 1 − m) by Horner, oldest node first.
        for i in a as isize - e..a as isize - h {
            self.step::<AVX2>(&mut v, fwd.clone(), node(i), none);
        }
        for (n, o) in (a as isize..b as isize).zip(out.iter_mut()) {
            *o += self.step::<AVX2>(&mut v, fwd.clone(), node(n - h), node(n - e));
        }
        if back.is_empty() || b == a {
            return out;
        }
        // Backward: ṽ(b − 1) = Σ_{m<K} w^m u'(b − 1 − E + m) by Horner, newest node first.
        let last = b as isize - 1;
        for i in (last - e..last - h).rev() {
            self.step::<AVX2>(&mut v, back.clone(), node(i), none);
        }
        for n in (a as isize..b as isize).rev() {
            out[n as usize - a] += self.step::<AVX2>(&mut v, back.clone(), node(n - 1 - e), node(n - 1 - h));
        }
        out
    }

    /// One step of the terms `m`: returns Σ Re v, then v ← z·v + (node in)·enter − (node out)·leave.
    #[inline(always)]
    fn step<const AVX2: bool>(&self, v: &mut State, m: std::ops::Range<usize>, (ri, wi): Node, (ro, wo): Node) -> f64 {
        let t = self.terms();
        fn row<'t>(table: &'t [f64], t: usize, m: &std::ops::Range<usize>, r: usize) -> &'t [f64] {
            &table[r * t + m.start..r * t + m.end]
        }
        let row = |table, r| row(table, t, &m, r);
        let (ear, ebr, eai, ebi) = (
            row(&self.enter_re, ri[0]),
            row(&self.enter_re, ri[1]),
            row(&self.enter_im, ri[0]),
            row(&self.enter_im, ri[1]),
        );
        let (lar, lbr, lai, lbi) = (
            row(&self.leave_re, ro[0]),
            row(&self.leave_re, ro[1]),
            row(&self.leave_im, ro[0]),
            row(&self.leave_im, ro[1]),
        );
        let (zr, zi) = (&self.zr[m.clone()], &self.zi[m.clone()]);
        let (vr, vi) = (&mut v.re[m.clone()], &mut v.im[m]);
        let len = vr.len();
        assert!(len % LANES == 0, "terms padded to the lanes");
        // Every slice of the same length, a multiple of the lanes.
        let (vi, zr, zi) = (&mut vi[..len], &zr[..len], &zi[..len]);
        let e = [&ear[..len], &ebr[..len], &eai[..len], &ebi[..len]];
        let l = [&lar[..len], &lbr[..len], &lai[..len], &lbi[..len]];
        if AVX2 {
            #[cfg(target_arch = "x86_64")]
            debug_assert!(crate::simd::level().has_avx2());
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX2 is only asked for by `bodies_avx2`, which runs on a CPU that has it; every
            // slice has `len` elements, a multiple of the lanes.
            return unsafe { step_avx2(vr, vi, zr, zi, e, l, wi, wo) };
        }
        let mut sum = [0.0; LANES];
        for c in (0..len).step_by(LANES) {
            for (j, s) in sum.iter_mut().enumerate() {
                let k = c + j;
                let (x, y) = (vr[k], vi[k]);
                *s += x;
                vr[k] =
                    zr[k] * x - zi[k] * y + (e[0][k] * wi[0] + e[1][k] * wi[1]) - (l[0][k] * wo[0] + l[1][k] * wo[1]);
                vi[k] =
                    zr[k] * y + zi[k] * x + (e[2][k] * wi[0] + e[3][k] * wi[1]) - (l[2][k] * wo[0] + l[3][k] * wo[1]);
            }
        }
        (sum[0] + sum[1]) + (sum[2] + sum[3])
    }
}

/// [`ForceFit::step`]'s loop in AVX2 operations: each lane's operations those of the plain loop, in
/// its order (no fused multiply-add), so the same bits.
///
/// # Safety
/// The CPU must support AVX2, and every slice must have `vr`'s length, a multiple of [`LANES`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn step_avx2(
    vr: &mut [f64],
    vi: &mut [f64],
    zr: &[f64],
    zi: &[f64],
    e: [&[f64]; 4],
    l: [&[f64]; 4],
    wi: [f64; 2],
    wo: [f64; 2],
) -> f64 {
    use std::arch::x86_64::*;
    let (wa, wb) = (_mm256_set1_pd(wi[0]), _mm256_set1_pd(wi[1]));
    let (oa, ob) = (_mm256_set1_pd(wo[0]), _mm256_set1_pd(wo[1]));
    let mut sum = _mm256_setzero_pd();
    for c in (0..vr.len()).step_by(LANES) {
        // SAFETY: c + 4 ≤ the length of every slice.
        unsafe {
            let ld = |s: &[f64]| _mm256_loadu_pd(s.as_ptr().add(c));
            let (x, y, a, b) = (ld(vr), ld(vi), ld(zr), ld(zi));
            sum = _mm256_add_pd(sum, x);
            let pair = |p: &[f64], q: &[f64], u, v| _mm256_add_pd(_mm256_mul_pd(ld(p), u), _mm256_mul_pd(ld(q), v));
            let re = _mm256_sub_pd(_mm256_mul_pd(a, x), _mm256_mul_pd(b, y));
            let re = _mm256_sub_pd(_mm256_add_pd(re, pair(e[0], e[1], wa, wb)), pair(l[0], l[1], oa, ob));
            let im = _mm256_add_pd(_mm256_mul_pd(a, y), _mm256_mul_pd(b, x));
            let im = _mm256_sub_pd(_mm256_add_pd(im, pair(e[2], e[3], wa, wb)), pair(l[2], l[3], oa, ob));
            _mm256_storeu_pd(vr.as_mut_ptr().add(c), re);
            _mm256_storeu_pd(vi.as_mut_ptr().add(c), im);
        }
    }
    let mut lanes = [0.0; LANES];
    // SAFETY: four doubles.
    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), sum) };
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
}

/// A node's two rows and its weights on them.
type Node = ([usize; 2], [f64; 2]);

/// The terms' states v, real and imaginary parts apart.
struct State {
    re: Vec<f64>,
    im: Vec<f64>,
}

impl State {
    fn new(terms: usize) -> State {
        State { re: vec![0.0; terms], im: vec![0.0; terms] }
    }
}

/// The reported sleepers' forces by the fast method: the head by the direct sums, the body by the
/// fits' recursions, sleeper by sleeper over the steps each is reported.
pub(super) fn sleeper_loads_fast(
    kernels: &SleeperKernels,
    fits: &SleeperFits,
    placed: &Placed,
    from: usize,
) -> SleeperLoads {
    reported_loads_fast(fits, kernels.positions, &sleeper_row, placed, &[placed], from)
}

/// The forces of the sleepers reported around `reference`'s contact (its [`REPORTED_SLEEPERS`]),
/// from the forces of every contact in `wheels` (each on its own nodes; a bogie's two wheels),
/// at every step from `from` on (the largest of each force over them; 0 before), by the fits of
/// the kernels whose rows `rows` gives: the heads by the direct sums, the bodies by the
/// recursions, sleeper by sleeper and contact by contact over the steps each sleeper is reported.
/// `rows(j, sleeper, position)` is the kernels' row of sleeper j's force from a force at
/// `position` behind `sleeper`, if tabulated ([`sleeper_row`] for the one wheel's kernels). For
/// one contact (`wheels` = [`reference`]) these are [`sleeper_loads_fast`]'s operations.
pub(super) fn reported_loads_fast<R: Fn(i64, i64, usize) -> Option<usize>>(
    fits: &SleeperFits,
    positions: usize,
    rows: &R,
    reference: &Placed,
    wheels: &[&Placed],
    from: usize,
) -> SleeperLoads {
    let n_all = reference.p.len();
    debug_assert!(wheels.iter().all(|w| w.p.len() == n_all));
    // The steps at which each sleeper is reported: consecutive, as the contact moves on. Each
    // window starts where the whole run's does, also when that is before `from` (a summary run's
    // steady passages), so that its recursion is entered at the same node and a summary run's
    // forces are the whole run's to the bit.
    let mut windows: Vec<(i64, usize, usize)> = Vec::new();
    for n in 0..n_all {
        for j in REPORTED_SLEEPERS.map(|r| reference.spots[n].sleeper + r) {
            match windows.iter_mut().rev().take(8).find(|w| w.0 == j) {
                Some(w) => w.2 = n + 1,
                None => windows.push((j, n, n + 1)),
            }
        }
    }
    windows.retain(|w| w.2 > from);
    let first_j = windows.first().map_or(0, |w| w.0);
    // The contact passes one sleeper at a time: consecutive sleepers, found by index below.
    debug_assert!(windows.iter().enumerate().all(|(k, w)| w.0 == first_j + k as i64));
    let bodies: Vec<Vec<Bodies>> = wheels
        .iter()
        .map(|placed| windows.iter().map(|&(j, a, b)| bodies(fits, placed, positions, rows, j, (a, b))).collect())
        .collect();
    let mut out = SleeperLoads { rail_seat: vec![0.0; n_all], ballast: vec![0.0; n_all] };
    let body = |w: usize, j: i64, n: usize| {
        let b = &bodies[w][(j - first_j) as usize];
        (b.rail_seat[n - b.from], b.ballast[n - b.from])
    };
    #[cfg(target_arch = "x86_64")]
    {
        if crate::simd::level().has_avx2() {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { largest_avx2(fits, reference, wheels, positions, from, &body, &mut out) };
            return out;
        }
    }
    largest::<false>(fits, reference, wheels, positions, from, &body, &mut out);
    out
}

/// A contact's body of sleeper j's two forces at step n: (contact, j, n) → (rail seat, ballast).
type Body<'b> = &'b dyn Fn(usize, i64, usize) -> (f64, f64);

/// [`largest`] compiled for AVX2 (the same operations, so the same bits).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn largest_avx2(
    fits: &SleeperFits,
    reference: &Placed,
    wheels: &[&Placed],
    positions: usize,
    from: usize,
    body: Body,
    out: &mut SleeperLoads,
) {
    largest::<true>(fits, reference, wheels, positions, from, body, out)
}

/// The largest of the reported sleepers' forces at every step from `from` on: each contact's
/// heads' direct sums plus its bodies, the contacts' sums added in order.
#[inline(always)]
fn largest<const AVX2: bool>(
    fits: &SleeperFits,
    reference: &Placed,
    wheels: &[&Placed],
    positions: usize,
    from: usize,
    body: Body,
    out: &mut SleeperLoads,
) {
    for n in from..reference.p.len() {
        let first = reference.spots[n].sleeper + *REPORTED_SLEEPERS.start();
        let (mut seat, mut ballast) = ([0.0; 4], [0.0; 4]);
        for (w, placed) in wheels.iter().enumerate() {
            let (mut s, mut b) = fits.heads.sum::<AVX2>(placed, positions, n, first);
            for l in 0..4 {
                let (x, y) = body(w, first + l as i64, n);
                s[l] += x;
                b[l] += y;
            }
            if w == 0 {
                (seat, ballast) = (s, b);
            } else {
                for l in 0..4 {
                    seat[l] += s[l];
                    ballast[l] += b[l];
                }
            }
        }
        out.rail_seat[n] = seat.into_iter().fold(f64::NEG_INFINITY, f64::max);
        out.ballast[n] = ballast.into_iter().fold(f64::NEG_INFINITY, f64::max);
    }
}

#[cfg(test)]
mod tests {
    use super::super::{sleeper_loads, sleepers, Placement};
    use super::*;
    use crate::Case;

    /// A force history with impacts and lost contact, longer than a few bays, P_0 = 0.
    fn forces(n: usize) -> Vec<f64> {
        crate::solver::loads::test_forces(n, 3000)
    }

    /// On any force history the fast forces are the literal ones within the fit's bound, and the
    /// bound is the tolerance's. Measured: Euler (head 128; 62 and 44 terms) 8.8·10⁻⁸ and 3.4·10⁻⁷
    /// of the static force against bounds of 7.1·10⁻⁶ and 9.7·10⁻⁶; Timoshenko (head 512; 98 and
    /// 62 terms by the product rule, 105 and 62 by the exact taps) 2.3·10⁻⁸ and 6.9·10⁻⁸ against 7.9·10⁻⁶ and 6.9·10⁻⁶.
    #[test]
    fn the_fast_sleeper_forces_are_the_literal_ones_within_the_bound() {
        for (json, speed) in
            [(r#"{"support": "discrete"}"#, 15.0), (r#"{"support": "discrete", "rail_model": "timoshenko"}"#, 35.0)]
        {
            let (problem, method) = Case::from_json_str(json).unwrap().resolve().unwrap();
            let kernels = SleeperKernels::for_run(&problem.track, &method).unwrap();
            let fits = kernels.fits().expect("a fit");
            println!("head {}: {:?} / {:?}", fits.head, fits.rail_seat.report, fits.ballast.report);
            let dt = method.time_step_s;
            let p = forces(11_111);
            let max_p = p.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            let placement = Placement::new(sleepers(&problem.track).unwrap(), speed, dt);
            let placed = Placed::new(placement, kernels.positions, dt, &p);
            let rows =
                |k: &BackToFront| k.samples.chunks_exact(k.lags).nth(static_row()).unwrap().iter().sum::<f64>() * dt;
            for from in [0, 5000] {
                let literal = sleeper_loads(&kernels, &placed, from);
                let fast = sleeper_loads_fast(&kernels, fits, &placed, from);
                for (name, a, b, fit, k) in [
                    ("rail seat", &literal.rail_seat, &fast.rail_seat, &fits.rail_seat, &kernels.rail_seat),
                    ("ballast", &literal.ballast, &fast.ballast, &fits.ballast, &kernels.ballast),
                ] {
                    assert!(a[..from].iter().chain(&b[..from]).all(|v| *v == 0.0), "{name}: before {from}");
                    let worst = a[from..].iter().zip(&b[from..]).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
                    let scale = rows(k) * max_p;
                    println!(
                        "{name} from {from}: worst {:.2e} of the static force, bound {:.2e}",
                        worst / scale,
                        fit.report.error_bound
                    );
                    assert!(fit.report.error_bound <= SLEEPER_TOLERANCE);
                    assert!(worst <= (fit.report.error_bound + 1e-10) * scale, "{name}: {worst:e}");
                }
            }
        }
    }

    /// The recursions and the heads in AVX2 operations give the plain code's bits.
    #[test]
    fn the_avx2_recursions_and_heads_give_the_plain_bits() {
        #[cfg(target_arch = "x86_64")]
        {
            assert!(crate::simd::level().has_avx2(), "this machine runs the AVX2 kernels");
            let (problem, method) = Case::from_json_str(r#"{"support": "discrete"}"#).unwrap().resolve().unwrap();
            let kernels = SleeperKernels::for_run(&problem.track, &method).unwrap();
            let fits = kernels.fits().unwrap();
            let dt = method.time_step_s;
            let p = forces(6000);
            let placed = Placed::new(Placement::new(sleepers(&problem.track).unwrap(), 15.0, dt), 24, dt, &p);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            // Windows starting before the first node and inside the history.
            for (j, window) in [(0, (0, 2000)), (3, (1900, 4100)), (5, (3700, 6000))] {
                let plain = bodies_plain(fits, &placed, 24, &sleeper_row, j, window);
                // SAFETY: AVX2 is there (asserted above).
                let wide = unsafe { bodies_avx2(fits, &placed, 24, &sleeper_row, j, window) };
                assert_eq!(bits(&plain.rail_seat), bits(&wide.rail_seat), "sleeper {j}");
                assert_eq!(bits(&plain.ballast), bits(&wide.ballast), "sleeper {j}");
                assert!(plain.rail_seat.iter().any(|x| *x != 0.0));
            }
            let none = |_: usize, _: i64, _: usize| (0.0, 0.0);
            let (mut plain, mut wide) = (SleeperLoads::unknown(p.len()), SleeperLoads::unknown(p.len()));
            largest::<false>(fits, &placed, &[&placed], 24, 100, &none, &mut plain);
            // SAFETY: as above.
            unsafe { largest_avx2(fits, &placed, &[&placed], 24, 100, &none, &mut wide) };
            assert_eq!(bits(&plain.rail_seat[100..]), bits(&wide.rail_seat[100..]));
            assert_eq!(bits(&plain.ballast[100..]), bits(&wide.ballast[100..]));
        }
    }

    /// A horizon too short for a fit after the longest head: no fit, and the reason says so (the
    /// fast method then takes the literal sums).
    #[test]
    fn a_horizon_too_short_for_a_fit_has_none() {
        let (problem, method) = Case::from_json_str(r#"{"support": "discrete"}"#).unwrap().resolve().unwrap();
        let (dt, f_max, df) = (method.time_step_s, method.green_max_frequency_hz, method.green_frequency_step_hz);
        let kernels = SleeperKernels::new(&problem.track, dt, 0.02, f_max, df, 24).unwrap();
        let why = kernels.fits().expect_err("no fit");
        assert!(why.contains("too short"), "{why}");
    }
}
