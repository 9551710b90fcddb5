//! The fast method's sums on sleepers: the moment after the loop and the displacement in
//! it, as sums of P time-invariant convolutions, by uniformly partitioned FFT convolution.
//!
//! The kernel K_{n,i} = h_{pᵢ}(n − i)·(1 − αᵢ) + h_{pᵢ+1}(n − i)·αᵢ is parameterised by the source's
//! bay position, so with the per-row "placed force" signals F_r(i) (node i's weight on row r:
//! qᵢ(1 − αᵢ) on row pᵢ, qᵢαᵢ on row pᵢ + 1, row P being row 0 of the next bay),
//! y_n = Σ_r Σ_{i<n} h_r(n − i)·F_r(i) + K_{n,n}·q_n': the sources before n by P time-invariant
//! convolutions, the last node n by its own weight q_n' = Δt(P_{n−1} + 2P_n)/6 as the literal sum.
//!
//! The convolutions are taken together in the frequency domain ([`Partitions`], [`Sources`]): with
//! g_r(j) = h_r(j + 1) (the lags from 1 on) cut into partitions of B lags, and overlap-save blocks of
//! B sources, output block m (y_{mB+1}..y_{mB+B}) is Σ_k Σ_r X_{r,m−k}·G_{r,k}, X the spectrum of
//! source blocks m − k − 1 and m − k of row r, G that of row r's partition k: one inverse FFT per
//! output block. Each row is active (nonzero) only while the contact is over its bay position, ~2/P
//! of the time, so a source block's spectra are made, and multiplied, only for its active rows.
//!
//! - The moment after the loop ([`convolve`]) takes every partition.
//! - The displacement in the loop ([`DiscreteFast`]) takes the partitions k ≥ 1 (lags > B, all from
//!   complete sources when the output block starts), and sums the lags 0..=B directly, as the
//!   literal method does.
//!
//! They are the literal sums up to the FFT's rounding: against the direct sums the tests measure
//! 5·10⁻¹⁶ of the largest value (15 and 40 m/s) and bound it at 5·10⁻¹⁵. A block shorter than a
//! bay keeps most rows inactive (`docs/performance-kernels.md`: the block sizes, measured).

use super::{kernel_at, BayKernel, DiscreteLiteral, DiscretePlan, Placed, Placement, Spot};
use crate::solver::loads::planner;
use crate::solver::{Prediction, RailAt, Side};
use num_complex::Complex64;
use realfft::{ComplexToReal, RealToComplex};
use std::sync::Arc;

/// The sources per block (and lags per partition) of the moment's convolution after the loop.
pub const MOMENT_BLOCK: usize = 128;

/// The sources per block (and lags per partition) of the displacement's convolution in the loop:
/// lags up to this are summed directly at every step.
pub const LOOP_BLOCK: usize = 64;

/// One kernel's rows from lag 1 on, g_r(j) = h_r(j + 1), cut into partitions of B lags, each
/// partition's spectrum (a 2B-point real FFT of its B lags and B zeros, divided by 2B: the inverse
/// transform is not normalised), with the FFT plans. A spectrum is stored split ([`split`]): its
/// B + 1 real parts, then its B + 1 imaginary parts.
struct Partitions {
    block: usize,
    /// K, the partitions per row.
    count: usize,
    /// B + 1, the bins of a 2B-point real spectrum.
    bins: usize,
    /// Row r's partition k at ((r·K) + k)·2·bins.
    spectra: Vec<f64>,
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
}

impl Partitions {
    fn new(kernel: &BayKernel, block: usize) -> Partitions {
        let size = 2 * block;
        let (forward, inverse) = {
            let mut planner = planner().lock().unwrap_or_else(|e| e.into_inner());
            (planner.plan_fft_forward(size), planner.plan_fft_inverse(size))
        };
        let count = (kernel.lags - 1).div_ceil(block);
        let bins = block + 1;
        let scale = 1.0 / size as f64;
        let mut spectra = Vec::with_capacity(kernel.positions * count * 2 * bins);
        let mut input = forward.make_input_vec();
        let mut output = forward.make_output_vec();
        let mut scratch = forward.make_scratch_vec();
        for r in 0..kernel.positions {
            let row = kernel.row(r);
            for k in 0..count {
                let lo = 1 + k * block;
                let hi = (lo + block).min(kernel.lags);
                input.fill(0.0);
                for (x, h) in input.iter_mut().zip(&row[lo..hi]) {
                    *x = h * scale;
                }
                forward.process_with_scratch(&mut input, &mut output, &mut scratch).expect("sizes from the plan");
                let from = spectra.len();
                spectra.resize(from + 2 * bins, 0.0);
                split(&output, &mut spectra[from..]);
            }
        }
        Partitions { block, count, bins, spectra, forward, inverse }
    }

    fn spectrum(&self, row: usize, k: usize) -> &[f64] {
        let at = (row * self.count + k) * 2 * self.bins;
        &self.spectra[at..at + 2 * self.bins]
    }
}

/// A spectrum's real parts, then its imaginary parts, into `out` (twice its length).
fn split(spectrum: &[Complex64], out: &mut [f64]) {
    let (re, im) = out.split_at_mut(spectrum.len());
    for ((r, i), z) in re.iter_mut().zip(im).zip(spectrum) {
        (*r, *i) = (z.re, z.im);
    }
}

/// The spectra of one completed source block s: of each row active in block s − 1 or s, the FFT of
/// its 2B samples over those two blocks.
#[derive(Default)]
struct BlockSpectra {
    /// The block's index (to check the ring is read in step).
    index: usize,
    rows: Vec<usize>,
    /// Row `rows[j]`'s spectrum at j·2·bins, split ([`split`]).
    spectra: Vec<f64>,
}

/// The per-row signals F_r, block by block, and the spectra of the last K completed blocks.
struct Sources {
    block: usize,
    rows: usize,
    bins: usize,
    /// Row r's last two blocks at r·2B: the one before at 0..B, the current at B..2B.
    window: Vec<f64>,
    /// Whether row r has a nonzero sample in the block before / the current block.
    before: Vec<bool>,
    current: Vec<bool>,
    /// Samples in the current block.
    fill: usize,
    /// Blocks completed.
    completed: usize,
    /// Block s's spectra at s mod K.
    ring: Vec<BlockSpectra>,
    forward: Arc<dyn RealToComplex<f64>>,
    input: Vec<f64>,
    output: Vec<Complex64>,
    scratch: Vec<Complex64>,
}

impl Sources {
    fn new(parts: &Partitions, rows: usize) -> Sources {
        let (block, bins) = (parts.block, parts.bins);
        Sources {
            block,
            rows,
            bins,
            window: vec![0.0; rows * 2 * block],
            before: vec![false; rows],
            current: vec![false; rows],
            fill: 0,
            completed: 0,
            ring: (0..parts.count).map(|_| BlockSpectra::default()).collect(),
            forward: parts.forward.clone(),
            input: parts.forward.make_input_vec(),
            output: parts.forward.make_output_vec(),
            scratch: parts.forward.make_scratch_vec(),
        }
    }

    /// The next node's weights: `first` on row `spot.position`, `second` on the next row. When that
    /// completes a block, its spectra are made if `transform` (a caller that will never read them
    /// may skip them).
    fn push(&mut self, spot: &Spot, first: f64, second: f64, transform: bool) {
        let (b, at) = (self.block, self.fill);
        let next = (spot.position + 1) % self.rows;
        for (row, w) in [(spot.position, first), (next, second)] {
            if w != 0.0 {
                self.window[row * 2 * b + b + at] += w;
                self.current[row] = true;
            }
        }
        self.fill += 1;
        if self.fill == b {
            self.complete(transform);
        }
    }

    fn complete(&mut self, transform: bool) {
        let (b, bins) = (self.block, self.bins);
        let index = self.completed;
        let slot = index % self.ring.len();
        let mut spectra = std::mem::take(&mut self.ring[slot]);
        spectra.index = index;
        spectra.rows.clear();
        spectra.spectra.clear();
        for r in 0..self.rows {
            if !(self.before[r] || self.current[r]) {
                continue;
            }
            let window = &mut self.window[r * 2 * b..(r + 1) * 2 * b];
            if transform {
                self.input.copy_from_slice(window);
                spectra.rows.push(r);
                self.forward
                    .process_with_scratch(&mut self.input, &mut self.output, &mut self.scratch)
                    .expect("sizes from the plan");
                let from = spectra.spectra.len();
                spectra.spectra.resize(from + 2 * bins, 0.0);
                split(&self.output, &mut spectra.spectra[from..]);
            }
            // The current block becomes the one before.
            let (old, new) = window.split_at_mut(b);
            old.copy_from_slice(new);
            new.fill(0.0);
        }
        self.ring[slot] = spectra;
        std::mem::swap(&mut self.before, &mut self.current);
        self.current.fill(false);
        self.fill = 0;
        self.completed += 1;
    }
}

/// The accumulator and inverse FFT of output blocks.
struct Outputs {
    /// Σ X·G, split ([`split`]).
    sum: Vec<f64>,
    spectrum: Vec<Complex64>,
    output: Vec<f64>,
    scratch: Vec<Complex64>,
}

impl Outputs {
    fn new(parts: &Partitions) -> Outputs {
        Outputs {
            sum: vec![0.0; 2 * parts.bins],
            spectrum: parts.inverse.make_input_vec(),
            output: parts.inverse.make_output_vec(),
            scratch: parts.inverse.make_scratch_vec(),
        }
    }

    /// Σ_{i ≤ n−1} Σ_r g_r(n − 1 − i)·F_r(i) over the partitions k ≥ `first`, for n − 1 = mB..mB + B:
    /// the last B samples of the inverse FFT of Σ_k Σ_r X_{r,m−k}·G_{r,k}. Needs the source blocks
    /// up to m − `first` completed (and transformed where they are read).
    fn block(&mut self, parts: &Partitions, sources: &Sources, m: usize, first: usize) -> &[f64] {
        debug_assert!(sources.completed + first > m, "output block {m} before its sources");
        accumulate(&mut self.sum, parts, sources, m, first);
        let bins = parts.bins;
        let (re, im) = self.sum.split_at(bins);
        for ((z, r), i) in self.spectrum.iter_mut().zip(re).zip(im) {
            *z = Complex64::new(*r, *i);
        }
        // Both factors are spectra of real sequences: the first and last bins are real.
        self.spectrum[0].im = 0.0;
        self.spectrum[bins - 1].im = 0.0;
        parts
            .inverse
            .process_with_scratch(&mut self.spectrum, &mut self.output, &mut self.scratch)
            .expect("sizes from the plan");
        &self.output[parts.block..]
    }
}

/// sum = Σ_k Σ_r X_{r,m−k}·G_{r,k} over the partitions k ≥ `first` (the products bin by bin, on
/// split spectra): compiled for AVX2 when the CPU has it, with the plain code's bits.
fn accumulate(sum: &mut [f64], parts: &Partitions, sources: &Sources, m: usize, first: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::simd::level().has_avx2() {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { accumulate_avx2(sum, parts, sources, m, first) };
        }
    }
    accumulate_plain(sum, parts, sources, m, first)
}

/// [`accumulate_plain`] compiled for AVX2 (no fused multiply-add: the same operations per bin, so
/// the same bits).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn accumulate_avx2(sum: &mut [f64], parts: &Partitions, sources: &Sources, m: usize, first: usize) {
    accumulate_plain(sum, parts, sources, m, first)
}

#[inline(always)]
fn accumulate_plain(sum: &mut [f64], parts: &Partitions, sources: &Sources, m: usize, first: usize) {
    let bins = parts.bins;
    sum.fill(0.0);
    let (sum_re, sum_im) = sum.split_at_mut(bins);
    for k in first..parts.count.min(m + 1) {
        let blocks = &sources.ring[(m - k) % sources.ring.len()];
        debug_assert_eq!(blocks.index, m - k);
        for (x, &r) in blocks.spectra.chunks_exact(2 * bins).zip(&blocks.rows) {
            let (x_re, x_im) = x.split_at(bins);
            let (g_re, g_im) = parts.spectrum(r, k).split_at(bins);
            let (sum_im, x_im, g_re, g_im) = (&mut sum_im[..bins], &x_im[..bins], &g_re[..bins], &g_im[..bins]);
            for b in 0..bins {
                sum_re[b] += x_re[b] * g_re[b] - x_im[b] * g_im[b];
                sum_im[b] += x_re[b] * g_im[b] + x_im[b] * g_re[b];
            }
        }
    }
}

/// y_n = Σᵢ K_{n,i}·qᵢ at every step n ≥ `from` for the placed forces (0 before `from`), as the
/// literal `convolve`, by the partitioned FFT convolution (the module doc). The blocks are on a
/// fixed grid whatever `from`: each value is the same to the bit whether the whole history or only
/// its end is asked for.
pub(super) fn convolve(kernel: &BayKernel, placed: &Placed, from: usize) -> Vec<f64> {
    convolve_in_blocks(kernel, placed, from, MOMENT_BLOCK)
}

/// [`convolve`] in blocks of `block` sources.
fn convolve_in_blocks(kernel: &BayKernel, placed: &Placed, from: usize, block: usize) -> Vec<f64> {
    debug_assert_eq!(placed.positions, kernel.positions);
    let n_all = placed.p.len();
    let mut out = vec![0.0; n_all];
    if from >= n_all {
        return out;
    }
    let parts = Partitions::new(kernel, block);
    let b = parts.block;
    let mut sources = Sources::new(&parts, kernel.positions);
    let mut outputs = Outputs::new(&parts);
    // Output block m holds y_{mB+1}..=y_{mB+B}; the first one wanted, and the first source block
    // it reads.
    let first_out = from.saturating_sub(1) / b;
    let first_read = first_out.saturating_sub(parts.count - 1);
    let last_out = (n_all - 1).saturating_sub(1) / b;
    let (weights, spots) = (&placed.weights, &placed.spots);
    for m in 0..=last_out {
        let transform = m >= first_read;
        for i in m * b..(m + 1) * b {
            match i < n_all {
                true => sources.push(&spots[i], weights.first[i], weights.second[i], transform),
                false => sources.push(&spots[n_all - 1], 0.0, 0.0, transform),
            }
        }
        if m < first_out {
            continue;
        }
        let tail = outputs.block(&parts, &sources, m, 0);
        for (t, y) in tail.iter().enumerate() {
            let n = m * b + t + 1;
            if n >= from && n < n_all {
                out[n] = *y;
            }
        }
    }
    for (n, y) in out.iter_mut().enumerate().skip(from) {
        *y += kernel_at(kernel, &placed.spots[n], n, n) * placed.own_weight(n);
    }
    out
}

/// The fast method's rail displacement at the contact on sleepers: the lags 0..=[`LOOP_BLOCK`]
/// summed directly (the literal side over the last B nodes), the rest by the partitioned FFT
/// convolution of the complete sources, one output block of B steps at a time (the module doc).
pub(crate) struct DiscreteFast<'a> {
    head: DiscreteLiteral<'a>,
    parts: Partitions,
    sources: Sources,
    outputs: Outputs,
    /// The tail of the output block `tail_block`: for n − 1 = mB + t, `tail[t]`.
    tail: Vec<f64>,
    tail_block: Option<usize>,
}

impl<'a> DiscreteFast<'a> {
    /// The fast sum on a plan's displacement kernel, the nodes placed by `placement`.
    pub fn new(plan: &'a DiscretePlan, placement: Placement) -> DiscreteFast<'a> {
        DiscreteFast::in_blocks(plan, placement, LOOP_BLOCK)
    }

    /// As [`DiscreteFast::new`], in blocks of `block` steps.
    fn in_blocks(plan: &'a DiscretePlan, placement: Placement, block: usize) -> DiscreteFast<'a> {
        DiscreteFast::on_kernel(&plan.displacement, plan.dt_s, placement, block)
    }

    /// The fast sum on any kernel over a bay (a bogie's cross kernel) of Δt `dt_s`, in blocks of
    /// `block` steps.
    pub(super) fn on_kernel(kernel: &'a BayKernel, dt_s: f64, placement: Placement, block: usize) -> DiscreteFast<'a> {
        let parts = Partitions::new(kernel, block);
        let head = DiscreteLiteral::on_kernel(kernel, dt_s, placement, parts.block);
        let sources = Sources::new(&parts, kernel.positions);
        let outputs = Outputs::new(&parts);
        DiscreteFast { head, tail: vec![0.0; parts.block], parts, sources, outputs, tail_block: None }
    }
}

impl Side for DiscreteFast<'_> {
    type At = RailAt;
    fn predict(&mut self) -> Prediction {
        let n = self.head.forces.len();
        let (m, t) = ((n - 1) / self.parts.block, (n - 1) % self.parts.block);
        if self.tail_block != Some(m) {
            // The sources up to block m − 1 are complete: q_{mB−1} took P_{mB} (n ≥ mB + 1).
            let tail = self.outputs.block(&self.parts, &self.sources, m, 1);
            self.tail.copy_from_slice(tail);
            self.tail_block = Some(m);
        }
        let head = self.head.predict();
        self.head.history += self.tail[t];
        Prediction { at_zero_force_m: self.head.history, ..head }
    }

    fn advance(&mut self, p: f64) -> RailAt {
        let n = self.head.forces.len();
        let rail = self.head.advance(p);
        // q_{n−1} is complete now: a source of the tail.
        let weights = &self.head.weights;
        let (first, second) = (weights.first[n - 1], weights.second[n - 1]);
        self.sources.push(&self.head.spots[n - 1], first, second, true);
        rail
    }
}

/// The fast sums of one force on two kernels over a bay of the same lags and positions (a
/// bogie's wheel's force on its own kernel, at itself, and on the cross kernel, at the other
/// wheel): each is [`DiscreteFast::on_kernel`]'s, to the bit, but the force's nodes (their spots,
/// stretches and weights), the heads' pass over them (one [`two_row_dots`](super::two_row_dots)
/// for both kernels' rows) and the sources' spectra (which depend on the force only) are made
/// once for both. A run reads them through a [`OneOfPair`] per kernel, in lockstep: every
/// kernel's prediction for a node before any of its forces.
pub(crate) struct FastPair<'a> {
    kernels: [&'a BayKernel; 2],
    placement: Placement,
    dt_s: f64,
    /// P_0, …, P_{n−1}.
    forces: Vec<f64>,
    /// Every node's spot, taken and the next one.
    spots: Vec<Spot>,
    stretches: super::Stretches,
    /// The weights of every node whose qᵢ is complete (all but the last).
    weights: super::Weights,
    /// The lags summed directly.
    head_lags: usize,
    parts: [Partitions; 2],
    sources: Sources,
    outputs: [Outputs; 2],
    /// The tails of the output block `tail_block`, per kernel.
    tail: [Vec<f64>; 2],
    tail_block: Option<usize>,
    /// The node whose predictions are made, and each kernel's.
    predicted: Option<usize>,
    predictions: [Prediction; 2],
    /// Each kernel's value at the last node advanced.
    rails: [f64; 2],
}

impl<'a> FastPair<'a> {
    /// The fast sums of the force placed by `placement` on `kernels` (the same lags and positions),
    /// of Δt `dt_s`, in blocks of `block` steps; a [`OneOfPair`] for each kernel.
    pub(crate) fn sides(
        kernels: [&'a BayKernel; 2],
        dt_s: f64,
        placement: Placement,
        block: usize,
    ) -> [OneOfPair<'a>; 2] {
        let [a, b] = kernels;
        assert!(a.lags == b.lags && a.positions == b.positions, "two kernels of the same lags and positions");
        let parts = kernels.map(|k| Partitions::new(k, block));
        let head_lags = parts[0].block.min(a.lags - 1);
        let sources = Sources::new(&parts[0], a.positions);
        let outputs = [Outputs::new(&parts[0]), Outputs::new(&parts[1])];
        let tail = [vec![0.0; parts[0].block], vec![0.0; parts[1].block]];
        let pair = FastPair {
            kernels,
            placement,
            dt_s,
            forces: vec![0.0],
            spots: vec![placement.spot(a.positions, 0), placement.spot(a.positions, 1)],
            stretches: Default::default(),
            weights: Default::default(),
            head_lags,
            parts,
            sources,
            outputs,
            tail,
            tail_block: None,
            predicted: None,
            predictions: [Prediction { at_zero_force_m: 0.0, compliance_m_n: 0.0 }; 2],
            rails: [0.0; 2],
        };
        let shared = std::rc::Rc::new(std::cell::RefCell::new(pair));
        [0, 1].map(|kernel| OneOfPair { pair: shared.clone(), kernel, advanced: 0 })
    }

    /// K_{n,n−1} and K_{n,n} of kernel `k` for the next node n (as [`DiscreteLiteral`]'s).
    fn own(&self, k: usize, n: usize) -> (f64, f64) {
        let kernel = self.kernels[k];
        (kernel_at(kernel, &self.spots[n - 1], n - 1, n), kernel_at(kernel, &self.spots[n], n, n))
    }

    /// Both kernels' predictions for the next node: [`DiscreteFast::predict`]'s operations.
    fn predict(&mut self) {
        let n = self.forces.len();
        let block = self.parts[0].block;
        let (m, t) = ((n - 1) / block, (n - 1) % block);
        if self.tail_block != Some(m) {
            for k in 0..2 {
                let tail = self.outputs[k].block(&self.parts[k], &self.sources, m, 1);
                self.tail[k].copy_from_slice(tail);
            }
            self.tail_block = Some(m);
        }
        let [a, b] = self.kernels;
        let start = n.saturating_sub(self.head_lags);
        let range = (start, n.saturating_sub(1));
        let both = [&a.reversed, &b.reversed];
        let stored = super::time_variant_sum(both, a.positions, &self.stretches, &self.weights, n, range, |_, p| {
            [Some(p), Some(p)]
        });
        let d6 = self.dt_s / 6.0;
        let p1 = self.forces[n - 1];
        let p2 = if n >= 2 { self.forces[n - 2] } else { 0.0 };
        for (k, stored) in stored.into_iter().enumerate() {
            let (k1, k0) = self.own(k, n);
            let mut history = stored + k1 * d6 * (p2 + 4.0 * p1) + k0 * d6 * p1;
            history += self.tail[k][t];
            self.predictions[k] = Prediction { at_zero_force_m: history, compliance_m_n: d6 * (k1 + 2.0 * k0) };
        }
        self.predicted = Some(n);
    }

    /// Takes the next node's force: [`DiscreteFast::advance`]'s operations, for both kernels.
    fn advance(&mut self, p: f64) {
        let n = self.forces.len();
        debug_assert_eq!(self.predicted, Some(n), "predicted before advanced");
        let d6 = self.dt_s / 6.0;
        for k in 0..2 {
            let (k1, k0) = self.own(k, n);
            self.rails[k] = self.predictions[k].at_zero_force_m + d6 * (k1 + 2.0 * k0) * p;
        }
        let p1 = self.forces[n - 1];
        let p2 = if n >= 2 { self.forces[n - 2] } else { 0.0 };
        let spot = self.spots[n - 1];
        self.weights.push(d6 * (p2 + 4.0 * p1 + p), spot.alpha);
        self.stretches.push(n - 1, &spot);
        self.forces.push(p);
        self.spots.push(self.placement.spot(self.kernels[0].positions, n + 1));
        let (first, second) = (self.weights.first[n - 1], self.weights.second[n - 1]);
        self.sources.push(&self.spots[n - 1], first, second, true);
    }
}

/// One kernel's side of a [`FastPair`]: a [`Side`] as [`DiscreteFast`] is, its numbers to the
/// bit. The pair's two sides step in lockstep (both predict a node before either advances it);
/// the first to ask does the pair's work for the node, the other reads it.
pub(crate) struct OneOfPair<'a> {
    pair: std::rc::Rc<std::cell::RefCell<FastPair<'a>>>,
    kernel: usize,
    /// The nodes this side has advanced.
    advanced: usize,
}

impl Side for OneOfPair<'_> {
    type At = RailAt;
    fn predict(&mut self) -> Prediction {
        let mut pair = self.pair.borrow_mut();
        let n = pair.forces.len();
        debug_assert_eq!(self.advanced + 1, n, "the pair's sides in lockstep");
        if pair.predicted != Some(n) {
            pair.predict();
        }
        pair.predictions[self.kernel]
    }

    fn advance(&mut self, p: f64) -> RailAt {
        let mut pair = self.pair.borrow_mut();
        if pair.forces.len() == self.advanced + 1 {
            pair.advance(p);
        } else {
            debug_assert_eq!(pair.forces[self.advanced + 1].to_bits(), p.to_bits(), "the same force");
        }
        self.advanced += 1;
        RailAt { rail_m: pair.rails[self.kernel] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::{Sleepers, Support, Track};
    use crate::Case;

    /// A force history with impacts and lost contact, several output blocks long and not a multiple
    /// of one, P_0 = 0.
    fn forces(len: usize) -> Vec<f64> {
        crate::solver::loads::test_forces(len, 1700)
    }

    /// A discrete paper track's plan at `speed` with a short horizon (a quick tabulation).
    fn plan(speed: f64, offset: f64) -> (DiscretePlan, Placement) {
        let (problem, method) = Case::default().resolve().unwrap();
        let sleepers = Sleepers { sleeper_spacing_m: 0.6, sleeper_offset_m: offset };
        let track = Track { support: Support::Discrete(sleepers), ..problem.track };
        let (dt, f, df) = (method.time_step_s, method.green_max_frequency_hz, method.green_frequency_step_hz);
        let plan = DiscretePlan::new(&track, speed, dt, method.green_horizon_s, f, df, super::super::BAY_POSITIONS);
        (plan.unwrap(), Placement::new(sleepers, speed, dt))
    }

    fn largest(x: &[f64]) -> f64 {
        x.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
    }

    /// The moment by FFT is the direct sum, within 5·10⁻¹⁵ of its largest value (measured
    /// 5.4·10⁻¹⁶), from any step; 0
    /// before it; from any step the same bits as for the whole history; and the AVX2 products the
    /// plain code's bits.
    #[test]
    fn the_moment_by_fft_is_the_direct_sum() {
        for (speed, offset) in [(15.0, 0.0), (40.0, 0.37)] {
            let (plan, placement) = plan(speed, offset);
            let p = forces(6_007);
            let placed = Placed::new(placement, plan.moment.positions, plan.dt_s, &p);
            let whole = convolve(&plan.moment, &placed, 0);
            for from in [0, 1, 2, 129, 1000, 3333, 6006] {
                let direct = super::super::convolve(&plan.moment, &placed, from);
                let fast = convolve(&plan.moment, &placed, from);
                let scale = largest(&direct);
                let worst = direct.iter().zip(&fast).fold(0.0_f64, |m, (a, b)| m.max((a - b).abs())) / scale;
                println!("{speed} m/s, from {from}: moment by FFT within {worst:.2e} of the direct sum");
                assert!(worst < 5e-15, "{speed} m/s from {from}: {worst:e}");
                assert!(fast[..from].iter().all(|v| *v == 0.0), "before {from}");
                assert!(whole[from..].iter().zip(&fast[from..]).all(|(a, b)| a.to_bits() == b.to_bits()), "{from}");
            }
            // The vector accumulation of the products gives the plain code's bits, block by block.
            let parts = Partitions::new(&plan.moment, MOMENT_BLOCK);
            let mut sources = Sources::new(&parts, plan.moment.positions);
            let (mut a, mut b) = (vec![0.0; 2 * parts.bins], vec![0.0; 2 * parts.bins]);
            for m in 0..p.len() / parts.block {
                for i in m * parts.block..(m + 1) * parts.block {
                    sources.push(&placed.spots[i], placed.weights.first[i], placed.weights.second[i], true);
                }
                accumulate(&mut a, &parts, &sources, m, 0);
                accumulate_plain(&mut b, &parts, &sources, m, 0);
                assert!(a.iter().any(|x| *x != 0.0), "block {m}");
                assert_eq!(
                    a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                    b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
                );
            }
        }
    }

    /// A force's two sums sharing its nodes ([`FastPair`]) are two [`DiscreteFast`] sums to the
    /// bit, predicted and advanced in lockstep over a forced history, on two kernels (here the
    /// displacement and the moment, of the same lags and positions).
    #[test]
    fn a_pair_of_sums_is_two_fast_sides_to_the_bit() {
        let (plan, placement) = plan(40.0, 0.23);
        let p = forces(3_001);
        let kernels = [&plan.displacement, &plan.moment];
        let mut alone = kernels.map(|k| DiscreteFast::on_kernel(k, plan.dt_s, placement, LOOP_BLOCK));
        let mut pair = FastPair::sides(kernels, plan.dt_s, placement, LOOP_BLOCK);
        for &force in &p[1..] {
            for k in 0..2 {
                let (x, y) = (alone[k].predict(), pair[k].predict());
                assert_eq!(x.at_zero_force_m.to_bits(), y.at_zero_force_m.to_bits());
                assert_eq!(x.compliance_m_n.to_bits(), y.compliance_m_n.to_bits());
            }
            for k in [1, 0] {
                assert_eq!(alone[k].advance(force).rail_m.to_bits(), pair[k].advance(force).rail_m.to_bits());
            }
        }
    }

    /// The fast side's displacements, predicted and advanced on a forced history, are the literal
    /// side's within 5·10⁻¹⁵ of their largest (measured 4.0·10⁻¹⁶); its compliances are the literal
    /// side's (its head).
    #[test]
    fn the_fast_side_is_the_literal_side() {
        for (speed, offset) in [(15.0, 0.11), (40.0, 0.0)] {
            let (plan, placement) = plan(speed, offset);
            let p = forces(5_003);
            let (mut literal, mut fast) = (DiscreteLiteral::new(&plan, placement), DiscreteFast::new(&plan, placement));
            let (mut a, mut b) = (Vec::new(), Vec::new());
            let mut worst_compliance = 0.0_f64;
            for &force in &p[1..] {
                let (x, y) = (literal.predict(), fast.predict());
                worst_compliance = worst_compliance.max((x.compliance_m_n - y.compliance_m_n).abs() / x.compliance_m_n);
                a.push(x.at_zero_force_m);
                b.push(y.at_zero_force_m);
                a.push(literal.advance(force).rail_m);
                b.push(fast.advance(force).rail_m);
            }
            let scale = largest(&a);
            let worst = a.iter().zip(&b).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / scale;
            println!(
                "{speed} m/s: the fast side within {worst:.2e} of the literal one (compliance {worst_compliance:.1e})"
            );
            assert!(worst < 5e-15, "{speed} m/s: {worst:e}");
            assert_eq!(worst_compliance, 0.0, "{speed} m/s: the head is the literal side's");
        }
    }
}
