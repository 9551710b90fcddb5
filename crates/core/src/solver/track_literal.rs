//! The rail's displacement by the direct sum of eq. 23.

use super::{Prediction, RailAt, Side, SpanSide};
use crate::track::MovingGreen;

/// w(tₙ) = Σᵢ ∫ h(tₙ − τ) P(τ) dτ with h and P linear in each step, and h zero at every node
/// beyond the horizon (eq. 21 on the nodes: h falls linearly from h(T) to 0 over the step after T).
///
/// Summing the steps gives w_n = a₀Pₙ + Σ_{j≥1} a_j P_{n−j} with a₀ = Δ(2h₀ + h₁)/6 and
/// a_j = Δ(h_{j−1} + 4h_j + h_{j+1})/6. (The term of P₀ would differ, but P₀ = 0: eq. 11.)
#[derive(Debug, Clone)]
pub struct LiteralTrack {
    a0: f64,
    /// a_L, …, a_1: reversed, so that the sum is one dot product with the newest forces.
    taps_rev: Vec<f64>,
    forces: Vec<f64>,
    /// Σ_{j≥1} a_j P_{n−j} for the next node n, once predicted.
    history: f64,
    /// The span's weights, once enabled.
    span: Option<SpanWeights>,
}

/// How the taps a_0..a_{m−1} weigh a span of m steps whose forces are interpolated linearly from
/// the last node's P_c to the new node's X: P_{c+m−j} = (j/m)·P_c + ((m−j)/m)·X.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SpanWeights {
    /// m.
    pub steps: usize,
    /// Σ_{j=1}^{m−1} a_j·j/m: the weight of P_c.
    pub last: f64,
    /// a_0 + Σ_{j=1}^{m−1} a_j·(m−j)/m: the weight of X.
    pub next: f64,
}

impl SpanWeights {
    /// The weights for spans of `m` ≥ 1 steps from a_0 and the taps after it, a_1, a_2, … (at
    /// least m − 1 of them).
    pub fn new(a0: f64, after: impl Iterator<Item = f64>, m: usize) -> SpanWeights {
        let mf = m as f64;
        let (mut last, mut next, mut seen) = (0.0, a0, 1);
        for (j, a) in (1..m).zip(after) {
            last += a * (j as f64 / mf);
            next += a * ((m - j) as f64 / mf);
            seen += 1;
        }
        assert!(m >= 1 && seen == m, "a span of {m} steps needs {m} taps");
        SpanWeights { steps: m, last, next }
    }

    /// The forces at the span's m nodes, the last one X.
    pub fn forces(&self, p_last: f64, x: f64) -> impl Iterator<Item = f64> {
        let m = self.steps;
        (1..=m).map(move |i| if i == m { x } else { p_last + (i as f64 / m as f64) * (x - p_last) })
    }
}

/// The coefficients a_0..=a_{N+1} of the piecewise-linear product rule for samples h_0..=h_N, or
/// the kernel's own taps when it has them ([`crate::track::Quadrature::Corrected`]).
pub(crate) fn product_rule_taps(moving: &MovingGreen) -> Vec<f64> {
    if let Some(taps) = &moving.taps {
        return taps.clone();
    }
    let h = &moving.samples;
    let at = |j: isize| if j < 0 || j as usize >= h.len() { 0.0 } else { h[j as usize] };
    let d6 = moving.dt_s / 6.0;
    let mut taps = vec![d6 * (2.0 * at(0) + at(1))];
    for j in 1..=h.len() as isize {
        taps.push(d6 * (at(j - 1) + 4.0 * at(j) + at(j + 1)));
    }
    taps
}

impl LiteralTrack {
    /// The direct sum for one sampled moving Green's function.
    pub fn new(moving: &MovingGreen) -> LiteralTrack {
        let taps = product_rule_taps(moving);
        let taps_rev = taps[1..].iter().rev().copied().collect();
        LiteralTrack { a0: taps[0], taps_rev, forces: vec![0.0], history: 0.0, span: None }
    }

    /// The part of the displacement at node c + m (c = n − 1 the last node taken) that the stored
    /// forces make: the taps a_m..=a_L against P_{c+m−L}..=P_c.
    fn stored_part(&self, m: usize) -> f64 {
        let n = self.forces.len();
        let known = &self.taps_rev[..self.taps_rev.len() + 1 - m];
        let len = known.len().min(n);
        dot(&known[known.len() - len..], &self.forces[n - len..])
    }

    /// Makes spans of `m` steps available (see [`SpanSide::predict_span`]), when the taps reach
    /// beyond a span (L > m); says whether they do.
    pub fn enable_span(&mut self, m: usize) -> bool {
        if m == 0 || self.taps_rev.len() <= m {
            return false;
        }
        self.span = Some(SpanWeights::new(self.a0, self.taps_rev.iter().rev().copied(), m));
        true
    }
}

/// Partial sums of [`dot`]: enough independent chains to hide the latency of vector additions.
const DOT_LANES: usize = 16;

/// Σ xᵢyᵢ in [`DOT_LANES`] interleaved partial sums added in a fixed order, so the compiler can
/// vectorise it and the result does not depend on the machine. With AVX2 the same operations run
/// 4 wide (no fused multiply-add): bit-identical either way.
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::simd::level().has_avx2() {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { dot_avx2(x, y) };
        }
    }
    dot_plain(x, y)
}

/// [`dot_plain`] compiled for AVX2: the same operations, so the same bits.
///
/// # Safety
/// The CPU must support AVX2 ([`crate::simd::Level::has_avx2`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn dot_avx2(x: &[f64], y: &[f64]) -> f64 {
    dot_plain(x, y)
}

#[inline(always)]
fn dot_plain(x: &[f64], y: &[f64]) -> f64 {
    let mut acc = [0.0; DOT_LANES];
    let (xc, yc) = (x.chunks_exact(DOT_LANES), y.chunks_exact(DOT_LANES));
    let tail: f64 = xc.remainder().iter().zip(yc.remainder()).map(|(a, b)| a * b).sum();
    for (a, b) in xc.zip(yc) {
        for k in 0..DOT_LANES {
            acc[k] += a[k] * b[k];
        }
    }
    // A fixed pairwise tree.
    let mut width = DOT_LANES;
    while width > 1 {
        width /= 2;
        for k in 0..width {
            acc[k] += acc[k + width];
        }
    }
    acc[0] + tail
}

impl Side for LiteralTrack {
    type At = RailAt;
    fn predict(&mut self) -> Prediction {
        self.history = self.stored_part(1);
        Prediction { at_zero_force_m: self.history, compliance_m_n: self.a0 }
    }
    fn advance(&mut self, p: f64) -> RailAt {
        self.forces.push(p);
        RailAt { rail_m: self.history + self.a0 * p }
    }
}

impl SpanSide for LiteralTrack {
    fn predict_span(&mut self) -> Prediction {
        let span = self.span.expect("span enabled");
        let p_last = *self.forces.last().expect("P_0 is stored");
        self.history = self.stored_part(span.steps) + span.last * p_last;
        Prediction { at_zero_force_m: self.history, compliance_m_n: span.next }
    }
    fn advance_span(&mut self, x: f64) -> RailAt {
        let span = self.span.expect("span enabled");
        let p_last = *self.forces.last().expect("P_0 is stored");
        self.forces.extend(span.forces(p_last, x));
        RailAt { rail_m: self.history + span.next * x }
    }
}
