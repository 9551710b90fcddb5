//! The rail's displacement for the fast method: the literal convolution of eq. 23 with its long,
//! smooth part replaced by a few damped exponentials, each convolved recursively.
//!
//! The literal method sums w_n = a₀Pₙ + Σ_{j=1}^{L} a_j P_{n−j} over the whole horizon (L = N + 1
//! taps, N = T/Δt). Here the same taps are split in three:
//! - the head a_1..=a_H (H = 128 by default, 5 ms at the default Δt), where h is sharp: summed
//!   directly. When the body after it finds no fit, H may be doubled and the fit tried again
//!   ([`FitSettings::longest_head`]; the Timoshenko rail's settings do so, see
//!   [`FitSettings::for_track`]);
//! - the body a_{H+1}..=a_E, E = L − 2, replaced by f_j = Σ_m Re(c_m z_m^{j−H−1}): the poles z_m
//!   by ESPRIT on a Hankel-like matrix of the body's taps, the amplitudes c_m by linear least squares
//!   over the whole body. Each term is convolved by the recursion u ← z·u + P_{n−H} − z^{E−H}·P_{n−E},
//!   whose last term stops the exponential at E exactly (the forces come from a ring buffer of the
//!   last L + 1): the fast taps end exactly where the literal ones do, no continuation remains;
//! - the two last taps a_{L−1}, a_L, where the product rule meets that truncation: summed directly.
//!
//! Per step that is H + 2 multiply-adds and one complex update per term (about 20 terms at the
//! defaults) instead of L ≈ 1500 multiply-adds.
//!
//! **Error bound.** The fit is checked against the exact taps before it is used:
//! ε₁ = Σ_j |f_j − a_j| / Σ_j a_j, and ε_round bounds the rounding of the recursions. Then at every
//! step |w_fast − w_literal| ≤ (ε₁ + ε_round)·Σ_j a_j·max|P|, for any force history: the bound,
//! relative to the static deflection under the largest force, is ε₁ + ε_round, at most
//! [`FitSettings::tolerance`] (10⁻⁶ by default). The fit is accepted only then; if no fit with at
//! most [`FitSettings::max_terms`] terms meets it (after any head tried), the track falls back to
//! the literal direct sum, which it then reproduces bit for bit. [`FastTrack::fit`] says which,
//! with the errors measured.
//!
//! The poles and amplitudes come from the general exponential fit of `crate::expfit`; this module
//! keeps what is the track's: the split of the taps, the acceptance of a fit against its error bound,
//! and the recursive convolution. The fit is deterministic (no randomness, no threads, no state kept
//! between calls): the same taps give bit-identical results.

use super::track_literal::{dot, product_rule_taps, LiteralTrack, SpanWeights};
use super::{Prediction, RailAt, Side, SpanSide};
use crate::expfit::{admissible_poles, lag_set, least_squares, subspace, term_counts, Fit};
use crate::track::MovingGreen;
use num_complex::Complex64;

/// The settings of the exponential fit of the track's taps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// H: the taps a_1..=a_H are summed directly.
    pub head: usize,
    /// When no fit after the head H meets the tolerance, the head is doubled and the fit tried
    /// again, up to this length (a head not longer than [`FitSettings::head`]: one head only).
    pub longest_head: usize,
    /// The largest accepted error bound ε₁ + ε_round, relative to Σ_j a_j: ε₁ = Σ_j |f_j − a_j| / Σ_j a_j
    /// and ε_round bounds the rounding of the recursions. It bounds the rail displacement error
    /// relative to the static deflection under the largest force.
    pub tolerance: f64,
    /// The most exponential terms tried (a complex-conjugate pair counts two). At 40, 3 of 320
    /// tracks × speeds (the stiffest pad with a low damping, at 29.5, 38.5 and 39.5 m/s) missed the
    /// tolerance by 2-14% and fell back to the direct sum; at 48 none does (42-44 terms), and the
    /// others fit as before.
    pub max_terms: usize,
    /// c: the Hankel matrix has the lags 0..c, then c/2 pairs (l, l + 1) spread over half the body.
    pub lag_pairs: usize,
    /// The number of rows of the Hankel matrix, their starts spread over the other half of the body.
    pub rows: usize,
    /// The first term count tried keeps the singular values above this fraction of the largest;
    /// each further try lowers the cut by √10.
    pub first_cut: f64,
}

impl FitSettings {
    /// The settings for a track: the default for the Euler rail (one head of 128 taps); for the
    /// Timoshenko rail the same head first, doubled to 256 and then 512 taps when no fit meets the
    /// tolerance, with at most 40 terms per head and a first cut at 3·10⁻¹⁰·σ₀.
    ///
    /// Why: the Timoshenko kernel rings for a few milliseconds near the shear cut-off (about
    /// 5.7 kHz, where the second wave's group velocity falls to zero), so its Hankel matrix's
    /// singular values fall slowly, and a fit within the tolerance needs more terms than the Euler
    /// rail's (30-40 instead of about 22). With the Euler settings alone 29 of the 79 speeds of
    /// `track-models.json` (most above 24 m/s) find no fit and fall back to the direct sum. With
    /// these none does: 40 fit after 128 taps (up to 21 m/s but 10.5), 38 after 256, one (32 m/s)
    /// after 512, with 30-40 terms, the first count tried fitting at 73 of the 79 (1.11 tries on
    /// average). The cut: at 10⁻⁷ (the Euler rail's) the fits after 128 taps take 2-6 tries. The
    /// 40 terms: the kernels that need more after 128 taps (44-55 at 22-40 m/s) take 4-11 tries
    /// there, and fit after 256 with 32-40 in one; with the cut, most of them have more than 40
    /// singular values above it after 128 taps, so they go on to 256 without a try. Up to 21 m/s
    /// each step then costs about as much as the Euler rail's (a head of 128 taps, 20 complex
    /// terms against 11, which step 4 at a time). A fixed head of 384 taps with up to 64 terms
    /// (the earlier setting) also fits every speed, but makes each step dearer.
    pub fn for_track(track: &crate::Track) -> FitSettings {
        match track.rail {
            crate::Rail::Euler => FitSettings::default(),
            crate::Rail::Timoshenko(_) => {
                FitSettings { longest_head: 512, max_terms: 40, first_cut: 3e-10, ..FitSettings::default() }
            }
        }
    }
}

impl Default for FitSettings {
    fn default() -> FitSettings {
        FitSettings {
            head: 128,
            longest_head: 128,
            tolerance: 1.0e-6,
            max_terms: 48,
            lag_pairs: 64,
            rows: 64,
            first_cut: 1e-7,
        }
    }
}

/// What the fit gave: its size and its errors against the exact taps.
#[derive(Debug, Clone, PartialEq)]
pub struct FitReport {
    /// H, the taps summed directly after a₀: the head after which the fit was accepted.
    pub head: usize,
    /// The number of real poles.
    pub real_poles: usize,
    /// The number of complex-conjugate pole pairs.
    pub complex_pairs: usize,
    /// How many of the poles do not decay (|z| ≥ 1 − 1/2K, K the body's length): their states
    /// are recomputed from the stored forces every K steps.
    pub growing_poles: usize,
    /// Σ|f_j − a_j| / Σ a_j.
    pub l1_error: f64,
    /// The bound on the rounding of the recursions, relative to Σ a_j.
    pub rounding_bound: f64,
    /// max|f_j − a_j| / max|a_j|.
    pub max_tap_error: f64,
    /// |Σ(f_j − a_j)| / Σ a_j: the relative error of the static deflection.
    pub sum_error: f64,
    /// The largest pole modulus.
    pub max_modulus: f64,
    /// σ_M/σ₀: the largest singular value of the Hankel matrix left out, relative to the largest.
    pub singular_ratio: f64,
    /// How many term counts were tried (over every head tried, see [`FitSettings::longest_head`]).
    pub trials: usize,
}

/// The rail's displacement by a short direct sum and a recursive exponential tail, or by the literal
/// direct sum when no fit meets the tolerance.
#[derive(Debug, Clone)]
pub struct FastTrack {
    imp: Imp,
    /// The accepted fit, or why there is none.
    fit: Result<FitReport, String>,
}

#[derive(Debug, Clone)]
enum Imp {
    Direct(LiteralTrack),
    Recursive(Box<Recursive>),
}

impl FastTrack {
    /// The fast convolution for one sampled moving Green's function, with the default settings.
    pub fn new(moving: &MovingGreen) -> FastTrack {
        FastTrack::with_settings(moving, &FitSettings::default())
    }

    /// The fast convolution with explicit fit settings.
    pub fn with_settings(moving: &MovingGreen, settings: &FitSettings) -> FastTrack {
        let taps = product_rule_taps(moving);
        match fit(&taps, settings) {
            Ok((fit, report)) => {
                FastTrack { imp: Imp::Recursive(Box::new(Recursive::new(&taps, report.head, &fit))), fit: Ok(report) }
            }
            Err(why) => FastTrack { imp: Imp::Direct(LiteralTrack::new(moving)), fit: Err(why) },
        }
    }

    /// The accepted fit, or why the literal direct sum is used instead.
    pub fn fit(&self) -> Result<&FitReport, &str> {
        self.fit.as_ref().map_err(|s| s.as_str())
    }

    /// Whether the literal direct sum is used (no fit met the tolerance).
    pub fn is_direct(&self) -> bool {
        matches!(self.imp, Imp::Direct(_))
    }

    /// The rail displacement at the next node, affine in the next force P (see [`Prediction`]).
    pub fn predict(&mut self) -> Prediction {
        match &mut self.imp {
            Imp::Direct(t) => Side::predict(t),
            Imp::Recursive(t) => Prediction::from_pair(t.predict()),
        }
    }

    /// Takes the next node's force; returns the rail displacement there.
    pub fn advance(&mut self, p: f64) -> f64 {
        match &mut self.imp {
            Imp::Direct(t) => Side::advance(t, p).rail_m,
            Imp::Recursive(t) => t.advance(p),
        }
    }

    /// Makes spans of `m` steps available (see [`super::Idle`]), when the direct taps
    /// reach beyond a span (m ≤ H, or L > m for the direct sum); says whether they do.
    pub fn enable_span(&mut self, m: usize) -> bool {
        match &mut self.imp {
            Imp::Direct(t) => t.enable_span(m),
            Imp::Recursive(t) => {
                if m == 0 || m > t.h {
                    return false;
                }
                t.span = Some(SpanWeights::new(t.a0, t.head_rev.iter().rev().copied(), m));
                true
            }
        }
    }
}

impl Side for FastTrack {
    type At = RailAt;
    fn predict(&mut self) -> Prediction {
        FastTrack::predict(self)
    }
    fn advance(&mut self, p: f64) -> RailAt {
        RailAt { rail_m: FastTrack::advance(self, p) }
    }
}

impl SpanSide for FastTrack {
    fn predict_span(&mut self) -> Prediction {
        match &mut self.imp {
            Imp::Direct(t) => SpanSide::predict_span(t),
            Imp::Recursive(t) => Prediction::from_pair(t.predict_span()),
        }
    }
    fn advance_span(&mut self, x: f64) -> RailAt {
        match &mut self.imp {
            Imp::Direct(t) => SpanSide::advance_span(t, x),
            Imp::Recursive(t) => RailAt { rail_m: t.advance_span(x) },
        }
    }
}

/// Fits the body of the taps; Err says why no fit is accepted.
///
/// With the head H = [`FitSettings::head`] first: [`fit_with_head`]. If no fit meets the
/// tolerance, the head is doubled and the body after it fitted again, up to
/// [`FitSettings::longest_head`]: the first head that fits is taken, with the trials of all the
/// heads counted in its report.
fn fit(taps: &[f64], s: &FitSettings) -> Result<(Fit, FitReport), String> {
    let mut h = s.head.max(1);
    let (mut trials, mut reason) = (0, String::new());
    loop {
        match fit_with_head(taps, s, h) {
            Ok((fit, mut report)) => {
                report.trials += trials;
                return Ok((fit, report));
            }
            // A longer head that leaves too short a body: the shorter head's reason stands.
            Err(_) if h > s.head.max(1) && reason_is_structural(h, taps.len(), s) => return Err(reason),
            Err((why, tried)) => {
                trials += tried;
                reason = if h > s.head.max(1) { format!("with a head of {h} taps: {why}") } else { why };
                if 2 * h > s.longest_head {
                    return Err(reason);
                }
                h *= 2;
            }
        }
    }
}

/// Whether a head of h taps leaves too few of `taps` taps for a fit of the body.
fn reason_is_structural(h: usize, taps: usize, s: &FitSettings) -> bool {
    let l = taps - 1;
    l < h + 3 || l - 2 - h < 4 * s.lag_pairs + s.rows
}

/// Fits the body of the taps after a head of h taps; Err says why no fit is accepted, with the
/// number of term counts tried.
///
/// One SVD of the Hankel-like matrix of the body; then term counts M from its singular values
/// (the number above first_cut·σ₀, then above ever lower cuts), each tried by ESPRIT and least
/// squares and verified against the exact taps, the first that meets the tolerance taken. So M
/// is the smallest of the tried counts that meets it.
fn fit_with_head(taps: &[f64], s: &FitSettings, h: usize) -> Result<(Fit, FitReport), (String, usize)> {
    let fail = |why: String| Err((why, 0));
    let l = taps.len() - 1;
    if l < h + 3 {
        return fail("horizon shorter than the head".into());
    }
    let e = l - 2;
    let y = &taps[h + 1..=e];
    let k = y.len();
    let c = s.lag_pairs;
    if c < 2 || s.rows < 2 || s.max_terms == 0 || k < 4 * c + s.rows {
        return fail(format!("too few taps in the body ({k}) for the Hankel matrix"));
    }
    let norm: f64 = taps.iter().sum();
    let peak = taps.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if !(norm > 0.0 && norm.is_finite()) {
        return fail("the taps do not sum to a positive compliance".into());
    }
    let sub = subspace(y, &lag_set(c, k / 2), s.rows);
    let sigma = &sub.sigma;
    if !(sigma[0] > 0.0 && sigma[0].is_finite()) {
        return fail("the body of the taps is zero or not finite".into());
    }
    let most = s.max_terms.min(sub.shifts.len() - 1).min(sigma.len() - 1);
    let mut last_reason = String::from("no admissible fit");
    let mut trials = 0;
    // Term counts from the singular values: cut at first_cut·σ₀, then ever lower by √10.
    for m in term_counts(sigma, s.first_cut, most) {
        trials += 1;
        let poles = match admissible_poles(&sub, m, k) {
            Ok(p) => p,
            Err(why) => {
                last_reason = format!("{m} terms: {why}");
                continue;
            }
        };
        match amplitudes(y, &poles, norm, peak) {
            Ok((fit, mut report)) => {
                report.head = h;
                report.singular_ratio = sigma[m] / sigma[0];
                report.trials = trials;
                if report.l1_error + report.rounding_bound <= s.tolerance {
                    return Ok((fit, report));
                }
                last_reason = format!(
                    "{m} terms: error bound {:.3e} above {:.1e}",
                    report.l1_error + report.rounding_bound,
                    s.tolerance
                );
            }
            Err(why) => last_reason = format!("{m} terms: {why}"),
        }
    }
    Err((last_reason, trials))
}

/// The amplitudes of the given poles by [`least_squares`], then the errors against the exact taps.
fn amplitudes(y: &[f64], poles: &[Complex64], norm: f64, peak: f64) -> Result<(Fit, FitReport), String> {
    let k = y.len();
    let fit = least_squares(y, poles)?;
    let f = fit.eval(k);
    let (mut l1, mut mx, mut sum) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (fi, yi) in f.iter().zip(y) {
        let d = fi - yi;
        l1 += d.abs();
        mx = mx.max(d.abs());
        sum += d;
    }
    if !l1.is_finite() {
        return Err("non-finite fit".into());
    }
    let (rounding, growing, max_modulus) = fit.rounding_bound(k);
    let report = FitReport {
        head: 0,
        real_poles: fit.real.len(),
        complex_pairs: fit.pairs.len(),
        growing_poles: growing,
        l1_error: l1 / norm,
        rounding_bound: rounding / norm,
        max_tap_error: mx / peak,
        sum_error: sum.abs() / norm,
        max_modulus,
        singular_ratio: 0.0,
        trials: 0,
    };
    Ok((fit, report))
}

/// Whether a term of modulus r over a body of k taps has its state recomputed every k steps: when
/// it does not decay (the recursion would amplify its rounding without bound), or so slowly that
/// the recomputation amplifies it less.
fn recomputed(r: f64, k: usize) -> bool {
    r >= 1.0 - 0.5 / k as f64
}

impl Fit {
    /// A bound on the rounding of the recursions per unit force and per unit of max|P|, the number
    /// of recomputed poles and the largest |z|.
    ///
    /// A term's state c·u, u = Σ_{k<K} z^k P, is at most |c|·S·max|P| with S = Σ_{k<K}|z|^k; each
    /// step adds a few ε of that in rounding (the exit term z^K·P, computed by powers rather than by
    /// repeated products, adds about K·ε·|z|^K ≤ K·ε·S more once). A decaying term forgets an error at
    /// the rate |z|: the sum stays below 1/(1 − |z|) times one step's. A recomputed term restarts
    /// every K steps from Horner's sum (K roundings) and then grows errors by at most |z|^K: at most
    /// 2K·max(1, |z|^K). The bound is Σ|c|·S·(that factor)·4ε, generous by the "few".
    fn rounding_bound(&self, k: usize) -> (f64, usize, f64) {
        let terms = self
            .real
            .iter()
            .map(|&(z, c)| (z.abs(), c.abs()))
            .chain(self.pairs.iter().map(|&(z, c)| (z.norm(), c.norm())));
        let (mut bound, mut growing, mut max_modulus) = (0.0, 0, 0.0_f64);
        let kf = k as f64;
        for (r, c) in terms {
            max_modulus = max_modulus.max(r);
            let s = if r == 1.0 { kf } else { (1.0 - r.powf(kf)) / (1.0 - r) };
            let amp = if recomputed(r, k) {
                growing += 1;
                2.0 * kf * r.powf(kf).max(1.0)
            } else {
                1.0 / (1.0 - r)
            };
            bound += c * s * amp * 4.0 * f64::EPSILON;
        }
        (bound, growing, max_modulus)
    }
}

/// The recursive form: direct head and end, exponential body.
///
/// With K = E − H taps in the body and u(n) = Σ_{k<K} z^k P_{n−H−1−k}, each term obeys
/// u(n+1) = z·u(n) + P_{n−H} − z^K P_{n−E}, which stops the exponential at E exactly. The state
/// kept is v = c·u, so the body is Σ Re v. A term that does not decay (|z| ≥ 1 − 1/2K) would let
/// the recursion amplify its rounding without bound: its state is recomputed exactly from the
/// stored forces every K steps, so the amplification stays below 2K·max(1, |z|^K).
#[derive(Debug, Clone)]
struct Recursive {
    a0: f64,
    /// a_H, …, a_1.
    head_rev: Vec<f64>,
    /// a_L, a_{L−1}: the taps after the body, reversed.
    end_rev: [f64; 2],
    h: usize,
    /// K, the taps in the body.
    k: usize,
    l: usize,
    /// The terms (a real pole has Im z = Im c = 0), padded with zero terms to a multiple of 4.
    terms: Terms,
    /// The terms whose state is recomputed every K steps.
    slow: Vec<usize>,
    /// Steps since the last recomputation.
    since: usize,
    /// The forces, each written twice (at i and i + cap) so that the last L + 1 are contiguous.
    ring: Vec<f64>,
    cap: usize,
    /// The index of the next node n (forces P_0..P_{n−1} are stored; P_0 = 0).
    n: usize,
    /// The body's part of the prediction for node n.
    body: f64,
    /// The history part of the prediction for node n.
    history: f64,
    /// The span's weights, once enabled.
    span: Option<SpanWeights>,
}

/// Terms in structure-of-arrays form: z, c, d = c·z^K and the state v = c·u.
#[derive(Debug, Clone, Default)]
struct Terms {
    zr: Vec<f64>,
    zi: Vec<f64>,
    cr: Vec<f64>,
    ci: Vec<f64>,
    dr: Vec<f64>,
    di: Vec<f64>,
    vr: Vec<f64>,
    vi: Vec<f64>,
}

impl Terms {
    fn push(&mut self, z: Complex64, c: Complex64, k: usize) {
        // z^K below 1e-200 is dropped: it would only put subnormal numbers into the loop.
        let zk = z.powu(k as u32);
        let d = if zk.norm() < 1e-200 { Complex64::new(0.0, 0.0) } else { c * zk };
        self.zr.push(z.re);
        self.zi.push(z.im);
        self.cr.push(c.re);
        self.ci.push(c.im);
        self.dr.push(d.re);
        self.di.push(d.im);
        self.vr.push(0.0);
        self.vi.push(0.0);
    }

    fn pad(&mut self) {
        while !self.zr.len().is_multiple_of(4) {
            self.push(Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0), 1);
        }
    }

    fn len(&self) -> usize {
        self.zr.len()
    }

    /// v ← z·v + c·p_in − d·p_out; returns Σ Re v. With AVX2 the same operations in 4-wide
    /// registers (no fused multiply-adds): bit-identical results.
    #[inline]
    fn step(&mut self, p_in: f64, p_out: f64) -> f64 {
        #[cfg(target_arch = "x86_64")]
        {
            if crate::simd::level().has_avx2() {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe { self.step_avx2(p_in, p_out) };
            }
        }
        self.step_plain(p_in, p_out)
    }

    /// [`Terms::step_plain`] in explicit 4-wide operations, the same ones in the same order (the
    /// compiler's own vectorization of it shuffles lanes, at a third of the speed).
    ///
    /// # Safety
    /// The CPU must support AVX2 ([`crate::simd::Level::has_avx2`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn step_avx2(&mut self, p_in: f64, p_out: f64) -> f64 {
        use std::arch::x86_64::*;
        let n = self.zr.len();
        // Every array has n values (push, pad): the loads and stores below stay inside them.
        let same = [&self.zi, &self.cr, &self.ci, &self.dr, &self.di, &self.vr, &self.vi].iter().all(|v| v.len() == n);
        assert!(same, "the terms' arrays differ in length");
        let (pin, pout) = (_mm256_set1_pd(p_in), _mm256_set1_pd(p_out));
        let mut acc = _mm256_setzero_pd();
        let mut i = 0;
        while i + 4 <= n {
            // SAFETY: i + 4 <= n, the length of every array (asserted above).
            unsafe {
                let zr = _mm256_loadu_pd(self.zr.as_ptr().add(i));
                let zi = _mm256_loadu_pd(self.zi.as_ptr().add(i));
                let cr = _mm256_loadu_pd(self.cr.as_ptr().add(i));
                let ci = _mm256_loadu_pd(self.ci.as_ptr().add(i));
                let dr = _mm256_loadu_pd(self.dr.as_ptr().add(i));
                let di = _mm256_loadu_pd(self.di.as_ptr().add(i));
                let vr = _mm256_loadu_pd(self.vr.as_ptr().add(i));
                let vi = _mm256_loadu_pd(self.vi.as_ptr().add(i));
                // zr·vr − zi·vi + (cr·p_in − dr·p_out), and zr·vi + zi·vr + (ci·p_in − di·p_out).
                let input_r = _mm256_sub_pd(_mm256_mul_pd(cr, pin), _mm256_mul_pd(dr, pout));
                let input_i = _mm256_sub_pd(_mm256_mul_pd(ci, pin), _mm256_mul_pd(di, pout));
                let nr = _mm256_add_pd(_mm256_sub_pd(_mm256_mul_pd(zr, vr), _mm256_mul_pd(zi, vi)), input_r);
                let ni = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(zr, vi), _mm256_mul_pd(zi, vr)), input_i);
                _mm256_storeu_pd(self.vr.as_mut_ptr().add(i), nr);
                _mm256_storeu_pd(self.vi.as_mut_ptr().add(i), ni);
                acc = _mm256_add_pd(acc, nr);
            }
            i += 4;
        }
        let mut lanes = [0.0; 4];
        // SAFETY: four values into an array of four.
        unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), acc) };
        (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
    }

    #[inline(always)]
    fn step_plain(&mut self, p_in: f64, p_out: f64) -> f64 {
        #[inline(always)]
        fn lanes(x: &[f64]) -> [f64; 4] {
            [x[0], x[1], x[2], x[3]]
        }
        let mut acc = [0.0; 4];
        let n = self.zr.len();
        let mut i = 0;
        while i + 4 <= n {
            let (zr, zi) = (lanes(&self.zr[i..i + 4]), lanes(&self.zi[i..i + 4]));
            let (cr, ci) = (lanes(&self.cr[i..i + 4]), lanes(&self.ci[i..i + 4]));
            let (dr, di) = (lanes(&self.dr[i..i + 4]), lanes(&self.di[i..i + 4]));
            let (vr, vi) = (lanes(&self.vr[i..i + 4]), lanes(&self.vi[i..i + 4]));
            let mut nr = [0.0; 4];
            let mut ni = [0.0; 4];
            for j in 0..4 {
                nr[j] = zr[j] * vr[j] - zi[j] * vi[j] + (cr[j] * p_in - dr[j] * p_out);
            }
            for j in 0..4 {
                ni[j] = zr[j] * vi[j] + zi[j] * vr[j] + (ci[j] * p_in - di[j] * p_out);
            }
            self.vr[i..i + 4].copy_from_slice(&nr);
            self.vi[i..i + 4].copy_from_slice(&ni);
            for j in 0..4 {
                acc[j] += nr[j];
            }
            i += 4;
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }
}

impl Recursive {
    fn new(taps: &[f64], h: usize, fit: &Fit) -> Recursive {
        let l = taps.len() - 1;
        let k = l - 2 - h;
        let cap = (l + 1).next_power_of_two();
        let mut terms = Terms::default();
        let mut slow = Vec::new();
        let all = fit
            .real
            .iter()
            .map(|&(z, c)| (Complex64::new(z, 0.0), Complex64::new(c, 0.0)))
            .chain(fit.pairs.iter().copied());
        for (z, c) in all {
            if recomputed(z.norm(), k) {
                slow.push(terms.len());
            }
            terms.push(z, c, k);
        }
        terms.pad();
        Recursive {
            a0: taps[0],
            head_rev: taps[1..=h].iter().rev().copied().collect(),
            end_rev: [taps[l], taps[l - 1]],
            h,
            k,
            l,
            terms,
            slow,
            since: 0,
            ring: vec![0.0; 2 * cap],
            cap,
            n: 1,
            body: 0.0,
            history: 0.0,
            span: None,
        }
    }

    /// The forces P_{n−len}..=P_{n−1} (zeros before P_0).
    #[inline]
    fn last(&self, len: usize) -> &[f64] {
        self.before(self.n, len)
    }

    fn predict(&mut self) -> (f64, f64) {
        self.history = self.stored_part(1);
        (self.history, self.a0)
    }

    /// The part of the rail displacement at node c + m (c = n − 1 the last node taken) that the
    /// stored forces make: the head's taps a_m..=a_H, the body (already moved on to that node) and
    /// the two end taps.
    fn stored_part(&self, m: usize) -> f64 {
        let known = self.h + 1 - m; // a_m..=a_H meet P_{c+m−H}..=P_c
        let head = dot(&self.head_rev[..known], self.last(known));
        let end_window = &self.last(self.l)[m - 1..m + 1];
        let end = self.end_rev[0] * end_window[0] + self.end_rev[1] * end_window[1];
        head + self.body + end
    }

    fn advance(&mut self, p: f64) -> f64 {
        self.store(self.n, p);
        self.n += 1;
        self.body = self.body_step(self.n - 1);
        self.history + self.a0 * p
    }

    fn store(&mut self, node: usize, p: f64) {
        let slot = node % self.cap;
        self.ring[slot] = p;
        self.ring[slot + self.cap] = p;
    }

    /// The forces P_{end−len}..P_{end−1} (zeros before P_0).
    #[inline]
    fn before(&self, end: usize, len: usize) -> &[f64] {
        let end = (end - 1) % self.cap + self.cap + 1;
        &self.ring[end - len..end]
    }

    /// Moves the body's terms on once `node` is taken, returning the body's part of the prediction
    /// for node + 1: u(node+1) = z u(node) + P_{node−H} − z^K P_{node−E}. It reads no force newer
    /// than P_{node−H}, so a span of up to H steps can run it before its forces are known.
    fn body_step(&mut self, node: usize) -> f64 {
        let window = self.before(node + 1, self.k + self.h + 1); // P_{node−E}..=P_node
        let (p_in, p_out) = (window[self.k], window[0]); // P_{node−H}, P_{node−E}
        let mut body = self.terms.step(p_in, p_out);
        if !self.slow.is_empty() {
            self.since += 1;
            if self.since == self.k {
                self.since = 0;
                // u(node+1) = Σ_{k<K} z^k P_{node−H−k} by Horner, oldest force first.
                let end = node % self.cap + self.cap + 1 - self.h; // just after P_{node−H}
                let window = &self.ring[end - self.k..end];
                let t = &mut self.terms;
                // All the recomputed terms in one pass over the forces: each term's own
                // operations are those of its own pass, but the terms' chains of products
                // overlap instead of waiting on each other.
                let z: Vec<Complex64> = self.slow.iter().map(|&i| Complex64::new(t.zr[i], t.zi[i])).collect();
                let mut u = vec![Complex64::new(0.0, 0.0); z.len()];
                for &f in window {
                    for (u, z) in u.iter_mut().zip(&z) {
                        *u = *u * z + f;
                    }
                }
                for (&i, u) in self.slow.iter().zip(u) {
                    let v = Complex64::new(t.cr[i], t.ci[i]) * u;
                    body += v.re - t.vr[i];
                    t.vr[i] = v.re;
                    t.vi[i] = v.im;
                }
            }
        }
        body
    }

    /// The rail displacement at the node one span ahead, c + m (c = n − 1 the last node taken),
    /// for forces interpolated linearly over the span, as (a, b): a + b·X.
    fn predict_span(&mut self) -> (f64, f64) {
        let span = self.span.expect("span enabled");
        let m = span.steps;
        // The body's terms for nodes n + 1 ..= c + m: they read forces up to P_{c+m−1−H}, all stored.
        for node in self.n..self.n + m - 1 {
            self.body = self.body_step(node);
        }
        self.history = self.stored_part(m) + span.last * self.last(1)[0];
        (self.history, span.next)
    }

    /// Takes the span's new force X, storing the interpolated ones before it.
    fn advance_span(&mut self, x: f64) -> f64 {
        let span = self.span.expect("span enabled");
        let p_last = self.last(1)[0];
        for p in span.forces(p_last, x) {
            self.store(self.n, p);
            self.n += 1;
        }
        self.body = self.body_step(self.n - 1);
        self.history + span.next * x
    }
}

#[cfg(test)]
mod tests {
    use super::super::track_literal::LiteralTrack;
    use super::super::{run_solution, run_solution_idle, Idle, Side, SpanSide, VehicleAt};
    use super::*;
    use crate::problem::{Method, Problem};
    use crate::track::TrackGreen;
    use crate::vehicle::ExactStepper;
    use crate::vehicle::GreenSum;
    use crate::{Case, Solution};

    fn setup(json: &str) -> (Problem, Method, MovingGreen) {
        let (problem, method) = Case::from_json_str(json).unwrap().resolve().unwrap();
        let green = TrackGreen::new(&problem.track, method.green_max_frequency_hz, method.green_frequency_step_hz);
        let moving = green.moving(problem.speed_m_s, method.time_step_s, method.green_horizon_s);
        (problem, method, moving)
    }

    /// A random-ish force history (N): a slow swing, noise, impacts and spells of lost contact.
    fn forces(n: usize) -> Vec<f64> {
        let mut x: u64 = 0x2545_F491_4F6C_DD1D;
        (0..n)
            .map(|i| {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let u = (x >> 11) as f64 / (1u64 << 53) as f64;
                let t = i as f64;
                let impact =
                    if i % 4000 < 60 { 1.5e5 * (std::f64::consts::PI * (i % 4000) as f64 / 60.0).sin() } else { 0.0 };
                let p = 1.0e5 * (1.0 + 0.3 * (0.013 * t).sin() + 0.2 * (u - 0.5)) + impact;
                if i % 4000 > 60 && i % 4000 < 110 {
                    0.0
                } else {
                    p
                }
            })
            .collect()
    }

    /// (max |w_a − w_b|, the outputs of a) over the forces, predictions included.
    fn compare(a: &mut impl Side<At = RailAt>, b: &mut impl Side<At = RailAt>, f: &[f64]) -> (f64, Vec<u64>) {
        let mut worst = 0.0_f64;
        let mut bits = Vec::new();
        for &p in f {
            let (pa, pb) = (a.predict(), b.predict());
            let (ha, hb) = (pa.at_zero_force_m, pb.at_zero_force_m);
            assert_eq!(pa.compliance_m_n.to_bits(), pb.compliance_m_n.to_bits());
            worst = worst.max((ha - hb).abs());
            let wa = a.advance(p).rail_m;
            let wb = b.advance(p).rail_m;
            worst = worst.max((wa - wb).abs());
            bits.push(ha.to_bits());
            bits.push(wa.to_bits());
        }
        (worst, bits)
    }

    #[test]
    fn the_fit_reproduces_the_literal_convolution_within_its_bound() {
        let f = forces(30_000);
        let max_p = f.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        // The Euler rail, then the Timoshenko rail with its settings: at 15 m/s its kernel fits
        // after the first head (128 taps), at 30 m/s after the doubled one (256).
        let cases = [
            (r#"{"speed_m_s": 1}"#, 128),
            (r#"{"speed_m_s": 15}"#, 128),
            (r#"{"speed_m_s": 40, "pad_stiffness_n_m2": 2e8}"#, 128),
            (r#"{"speed_m_s": 15, "rail_model": "timoshenko"}"#, 128),
            (r#"{"speed_m_s": 30, "rail_model": "timoshenko"}"#, 256),
        ];
        for (json, head) in cases {
            let (problem, _, moving) = setup(json);
            let taps = product_rule_taps(&moving);
            let norm: f64 = taps.iter().sum();
            let settings = FitSettings::for_track(&problem.track);
            let mut fast = FastTrack::with_settings(&moving, &settings);
            let report = fast.fit().expect("the default case fits").clone();
            assert!(!fast.is_direct());
            assert_eq!(report.head, head, "{json}: {report:?}");
            let bound = report.l1_error + report.rounding_bound;
            assert!(bound <= settings.tolerance, "{json}: {report:?}");
            // The literal sum rounds too: a few ε per tap.
            let slack = 1e-13 * taps.iter().map(|a| a.abs()).sum::<f64>() * max_p;
            let (worst, _) = compare(&mut fast, &mut LiteralTrack::new(&moving), &f);
            println!(
                "{json}: head {}, {} terms, bound {bound:.2e}, |Δw|/(Σa·max P) = {:.2e}",
                report.head,
                report.real_poles + 2 * report.complex_pairs,
                worst / (norm * max_p)
            );
            assert!(
                worst <= bound * norm * max_p + slack,
                "{json}: {worst:e} above the bound {:e}",
                bound * norm * max_p
            );
        }
    }

    #[test]
    fn the_impulse_response_is_the_taps_and_stops_at_the_horizon() {
        let (_, _, moving) = setup("{}");
        let taps = product_rule_taps(&moving);
        let norm: f64 = taps.iter().sum();
        let peak = taps.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let mut fast = FastTrack::new(&moving);
        let report = fast.fit().unwrap().clone();
        // The default case has one slowly growing pole pair, so the recomputation runs here too.
        assert!(report.growing_poles > 0);
        // A unit force at node 1 (P_0 = 0): w_n = a_{n−1}, and 0 once n − 1 is beyond L.
        let l = taps.len() - 1;
        let (mut l1, mut sum, mut after) = (0.0_f64, 0.0_f64, 0.0_f64);
        for n in 1..=3 * l {
            fast.predict();
            let w = fast.advance(if n == 1 { 1.0 } else { 0.0 });
            let exact = if n - 1 <= l { taps[n - 1] } else { 0.0 };
            if n - 1 <= l {
                l1 += (w - exact).abs();
                sum += w - exact;
            } else {
                after = after.max(w.abs());
            }
        }
        assert!(l1 / norm <= report.l1_error + report.rounding_bound + 1e-12, "{} vs {report:?}", l1 / norm);
        assert!((sum / norm).abs() <= report.sum_error + 1e-12);
        assert!(after <= 1e-12 * peak, "the exponentials go on beyond the horizon: {after:e}");
    }

    /// The time loop with the literal vehicle and each track: both solutions, the relative peak
    /// difference and the largest rail displacement difference relative to the static deflection.
    fn literal_and_fast_tracks(json: &str) -> (Solution, Solution, f64, f64) {
        let (problem, method, moving) = setup(json);
        let dt = method.time_step_s;
        let a = run_solution(&problem, dt, LiteralTrack::new(&moving), GreenSum::new(&problem.vehicle, dt)).unwrap();
        let b = run_solution(&problem, dt, FastTrack::new(&moving), GreenSum::new(&problem.vehicle, dt)).unwrap();
        let static_w = problem.track.static_deflection(problem.vehicle.static_load_n);
        let (wa, wb) = (&a.history.rail_displacement_m, &b.history.rail_displacement_m);
        let dw = wa.iter().zip(wb).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / static_w;
        let dp = (a.summary.peak_force_n - b.summary.peak_force_n).abs() / a.summary.peak_force_n;
        (a, b, dp, dw)
    }

    #[test]
    fn in_the_time_loop_the_fast_track_matches_the_literal_track() {
        for json in [r#"{"duration_s": 0.6}"#, r#"{"duration_s": 0.45, "flat_length_m": 0.12, "flat_depth_m": 0.0016}"#]
        {
            let (a, b, dp, dw) = literal_and_fast_tracks(json);
            println!(
                "{json}: peak {:.1} N, relative difference {dp:.1e}; max |Δw| / static deflection {dw:.1e}",
                a.summary.peak_force_n
            );
            // Measured at most 1.1·10⁻¹⁰ and 1.9·10⁻⁸ (the fit's bound is 10⁻⁶ of the static deflection).
            assert!(dp < 1e-9, "{json}: {dp:e}");
            assert!(dw < 2e-7, "{json}: {dw:e}");
            assert!(
                a.summary.loss_of_contact_s == 0.0
                    || (a.summary.loss_of_contact_s - b.summary.loss_of_contact_s).abs() < 1e-6
            );
        }
    }

    /// The acceptance matrix with the literal vehicle on both sides, so that only the tracks differ:
    /// `cargo test --release -p wheelflat-core -- --ignored --nocapture track_only`.
    #[test]
    #[ignore = "a measurement over 73 runs (3 s); the same check on two runs always runs"]
    fn track_only_agreement_over_the_acceptance_matrix() {
        let mut cases: Vec<String> = vec!["{}".into(), r#"{"flat_length_m": 0.12, "flat_depth_m": 0.0016}"#.into()];
        for v in [1.0, 2.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 40.0] {
            for model in ["vehicle", "wheel_only"] {
                for kr in [2e8, 4e8] {
                    for p0 in [44000.0, 100000.0] {
                        if v == 15.0 && model == "vehicle" && kr == 4e8 && p0 == 100000.0 {
                            continue;
                        }
                        cases.push(format!(r#"{{"speed_m_s": {v}, "flat_passages": 4, "vehicle_model": "{model}", "pad_stiffness_n_m2": {kr}, "static_load_n": {p0}}}"#));
                    }
                }
            }
        }
        let (mut worst_p, mut worst_w) = (0.0_f64, 0.0_f64);
        for json in &cases {
            let (_, _, dp, dw) = literal_and_fast_tracks(json);
            println!("{json:<120} dPeak {dp:.1e} dw/static {dw:.1e}");
            worst_p = worst_p.max(dp);
            worst_w = worst_w.max(dw);
        }
        println!("{} cases: worst |dPeak|/peak {worst_p:.2e}, worst max|dw|/static {worst_w:.2e}", cases.len());
        // Measured 3.9·10⁻⁸ and 5.9·10⁻⁷.
        assert!(worst_p < 4e-7 && worst_w < 6e-6);
    }

    #[test]
    fn an_impossible_tolerance_falls_back_to_the_literal_sum_bit_for_bit() {
        let (problem, method, moving) = setup(r#"{"duration_s": 0.3}"#);
        let strict = FitSettings { tolerance: 0.0, ..FitSettings::default() };
        let mut fast = FastTrack::with_settings(&moving, &strict);
        assert!(fast.is_direct());
        assert!(fast.fit().is_err());
        let (worst, _) = compare(&mut fast, &mut LiteralTrack::new(&moving), &forces(5000));
        assert_eq!(worst, 0.0);
        // And so does the whole time loop.
        let dt = method.time_step_s;
        let a = run_solution(&problem, dt, LiteralTrack::new(&moving), GreenSum::new(&problem.vehicle, dt)).unwrap();
        let b =
            run_solution(&problem, dt, FastTrack::with_settings(&moving, &strict), GreenSum::new(&problem.vehicle, dt))
                .unwrap();
        // Bit for bit, the loads too (NaN here: these sides run without their kernels).
        let bits = |s: &Solution| {
            let columns = s.history.columns().into_iter().flat_map(|(_, v)| v.iter().map(|x| x.to_bits()));
            columns.chain(s.summary.values().map(f64::to_bits)).collect::<Vec<_>>()
        };
        assert_eq!(bits(&a), bits(&b));
    }

    #[test]
    fn a_horizon_too_short_for_a_fit_falls_back() {
        let (_, _, moving) = setup(r#"{"green_horizon_s": 0.004}"#);
        let mut fast = FastTrack::new(&moving);
        assert!(fast.is_direct());
        let (worst, _) = compare(&mut fast, &mut LiteralTrack::new(&moving), &forces(500));
        assert_eq!(worst, 0.0);
    }

    #[test]
    fn with_or_without_avx2_the_recursions_step_bit_identically() {
        let mut terms = Terms::default();
        for m in 0..11 {
            let z = Complex64::from_polar(0.999 - 0.01 * m as f64, 0.3 * m as f64);
            terms.push(z, Complex64::new(1.0 + m as f64, -0.5 * m as f64), 1370);
        }
        terms.pad();
        let forces: Vec<f64> = (0..500).map(|j| 1e5 * (1.0 + (0.05 * j as f64).sin())).collect();
        let mut plain = terms.clone();
        let sums: Vec<u64> = forces.windows(2).map(|p| plain.step_plain(p[1], p[0]).to_bits()).collect();
        #[cfg(target_arch = "x86_64")]
        if crate::simd::level().has_avx2() {
            let mut wide = terms.clone();
            // SAFETY: the CPU supports AVX2, checked just above.
            let wide_sums: Vec<u64> =
                forces.windows(2).map(|p| unsafe { wide.step_avx2(p[1], p[0]) }.to_bits()).collect();
            assert_eq!(sums, wide_sums);
            assert_eq!((plain.vr.clone(), plain.vi.clone()), (wide.vr, wide.vi));
        }
        // And the step the fast track runs, on this machine's kernel, gives the same bits.
        let mut machine = terms.clone();
        let machine_sums: Vec<u64> = forces.windows(2).map(|p| machine.step(p[1], p[0]).to_bits()).collect();
        assert_eq!(sums, machine_sums);
        // And the sum is Re Σ v of the states it leaves.
        let direct: f64 = plain.vr.iter().sum();
        assert!(
            (f64::from_bits(*sums.last().unwrap()) - direct).abs()
                <= 1e-12 * plain.vr.iter().map(|v| v.abs()).sum::<f64>()
        );
    }

    #[test]
    fn the_fit_is_deterministic() {
        let (_, _, m1) = setup(r#"{"speed_m_s": 7}"#);
        let (_, _, m2) = setup(r#"{"speed_m_s": 7}"#);
        assert_eq!(m1, m2);
        let mut a = FastTrack::new(&m1);
        let mut b = FastTrack::new(&m2);
        assert!(!a.is_direct());
        assert_eq!(a.fit(), b.fit());
        let f = forces(8000);
        let (worst, bits_a) = compare(&mut a, &mut b, &f);
        assert_eq!(worst, 0.0);
        let (_, bits_c) = compare(&mut FastTrack::new(&m1), &mut LiteralTrack::new(&m1), &f);
        assert_eq!(bits_a, bits_c);
    }

    /// A side's displacements at a node, to compare any two sides of one kind.
    trait Displacements {
        fn values(&self) -> Vec<f64>;
    }

    impl Displacements for RailAt {
        fn values(&self) -> Vec<f64> {
            vec![self.rail_m]
        }
    }

    impl Displacements for VehicleAt {
        fn values(&self) -> Vec<f64> {
            vec![self.body_m, self.wheel_m]
        }
    }

    /// Drives `a` by spans of m steps and single steps in turn, and `b` by single steps only, given
    /// the forces a span interpolates: the largest difference of their outputs at a's nodes,
    /// relative to the largest output.
    fn spans_against_steps<S: SpanSide>(a: &mut S, b: &mut S, m: usize, f: &[f64]) -> f64
    where
        S::At: Displacements,
    {
        let (mut worst, mut largest, mut last) = (0.0_f64, 0.0_f64, 0.0);
        let mut i = 0;
        while i + m < f.len() {
            let (wa, wb) = if i % 3 == 0 {
                a.predict();
                b.predict();
                i += 1;
                (a.advance(f[i]).values(), b.advance(f[i]).values())
            } else {
                a.predict_span();
                i += m;
                let x = f[i];
                let mut wb = Vec::new();
                for j in 1..=m {
                    b.predict();
                    wb = b.advance(if j == m { x } else { last + (j as f64 / m as f64) * (x - last) }).values();
                }
                (a.advance_span(x).values(), wb)
            };
            last = f[i];
            for (&x, &y) in wa.iter().zip(&wb) {
                worst = worst.max((x - y).abs());
                largest = largest.max(y.abs());
            }
        }
        worst / largest
    }

    #[test]
    fn a_span_is_its_steps_with_the_forces_interpolated() {
        let f = forces(12_000);
        let (problem, method, moving) = setup(r#"{"speed_m_s": 20}"#);
        for m in [1, 8, 16, 128] {
            let mut fast = FastTrack::new(&moving);
            assert!(fast.enable_span(m));
            let d = spans_against_steps(&mut fast, &mut FastTrack::new(&moving), m, &f);
            assert!(d < 1e-12, "fast track, m = {m}: {d:e}");
            let mut literal = LiteralTrack::new(&moving);
            assert!(literal.enable_span(m));
            let d = spans_against_steps(&mut literal, &mut LiteralTrack::new(&moving), m, &f);
            assert!(d < 1e-12, "literal track, m = {m}: {d:e}");
            // The vehicle's span is one exact step over mΔt: the same as m steps for a linear force.
            let dt = method.time_step_s;
            let mut vehicle = ExactStepper::new(&problem.vehicle, dt);
            vehicle.enable_span(m);
            let d = spans_against_steps(&mut vehicle, &mut ExactStepper::new(&problem.vehicle, dt), m, &f);
            assert!(d < 1e-9, "vehicle, m = {m}: {d:e}");
        }
        // No span longer than the head, and none for a direct sum that does not reach beyond it.
        assert!(!FastTrack::new(&moving).enable_span(129));
        let (_, _, short) = setup(r#"{"green_horizon_s": 0.0002}"#);
        assert!(!LiteralTrack::new(&short).enable_span(8));
    }

    /// The fast sides in the time loop with and without spans of idle rolling.
    fn with_and_without_spans(json: &str, idle: Idle) -> (Solution, Solution) {
        let (problem, method, moving) = setup(json);
        let dt = method.time_step_s;
        let sides = |span: bool| {
            let mut track = FastTrack::new(&moving);
            let mut vehicle = ExactStepper::new(&problem.vehicle, dt);
            if span {
                assert!(track.enable_span(idle.span_steps));
                vehicle.enable_span(idle.span_steps);
            }
            (track, vehicle)
        };
        let (t, v) = sides(false);
        let steps = run_solution(&problem, dt, t, v).unwrap();
        let (t, v) = sides(true);
        let spans = run_solution_idle(&problem, dt, t, v, Some(idle)).unwrap();
        (steps, spans)
    }

    #[test]
    fn spans_of_idle_rolling_move_the_force_by_a_few_tolerances_and_the_summary_by_less() {
        let cases = [
            "{}",
            r#"{"speed_m_s": 3, "flat_passages": 3, "vehicle_model": "wheel_only"}"#,
            r#"{"speed_m_s": 30, "duration_s": 0.6, "flat_shape": "fresh", "flat_length_m": 0.05, "flat_depth_m": null}"#,
            r#"{"speed_m_s": 40, "duration_s": 0.5, "flat_length_m": 0.12, "flat_depth_m": 0.0016, "pad_stiffness_n_m2": 2e8}"#,
        ];
        for json in cases {
            let mut previous = (f64::INFINITY, f64::INFINITY);
            for tolerance in [1e-4, 1e-5, 1e-6] {
                let (steps, spans) = with_and_without_spans(json, Idle { tolerance, ..Idle::DEFAULT });
                let (a, b) = (steps.summary, spans.summary);
                let p0 = Case::from_json_str(json).unwrap().static_load_n;
                let summary = [
                    a.peak_force_n - b.peak_force_n,
                    a.first_impact_peak_n - b.first_impact_peak_n,
                    a.max_force_n - b.max_force_n,
                    a.min_force_n - b.min_force_n,
                ]
                .iter()
                .fold(0.0_f64, |m, d| m.max(d.abs()))
                    / p0;
                // The whole force history: the error the spans carry forward.
                let (pa, pb) = (&steps.history.contact_force_n, &spans.history.contact_force_n);
                let history = pa.iter().zip(pb).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / p0;
                let n = steps.history.t_s.len() - 1;
                println!(
                    "{json}: tolerance {tolerance:.0e}: solved {} of {n} steps; largest change of P {history:.1e}·P0, of the summary {summary:.1e}·P0",
                    spans.solved_steps
                );
                assert_eq!(steps.solved_steps, n);
                assert_eq!(spans.history.t_s.len(), n + 1);
                // The tolerance is a local estimate per span; carried through both sides'
                // responses, P moves by a few times it, the summary's extremes (in the impacts,
                // stepped at every Δt) by less than it.
                assert!(history <= 10.0 * tolerance, "{json}: P moved by {history:e}·P0 at {tolerance:e}");
                assert!(summary <= tolerance, "{json}: summary moved by {summary:e}·P0 at {tolerance:e}");
                assert!((a.loss_of_contact_s - b.loss_of_contact_s).abs() <= 1e-6);
                assert_eq!(a.flat_passages, b.flat_passages);
                // Spans engage; in the paper case, at the default tolerance, over half the steps.
                assert!(spans.solved_steps < n, "{json}: {} of {n}", spans.solved_steps);
                if json == "{}" && tolerance == Idle::DEFAULT.tolerance {
                    assert!(spans.solved_steps < n / 2, "{} of {n}", spans.solved_steps);
                }
                // And both shrink with the tolerance (to rounding).
                assert!(history <= previous.0.max(1e-9), "{json}: P moved by {history:e} after {:e}", previous.0);
                assert!(summary <= previous.1.max(1e-9), "{json}: summary moved by {summary:e} after {:e}", previous.1);
                previous = (history, summary);
            }
        }
    }
}
