//! The rail's displacement for the fast method.
//!
//! The literal method (eq. 23) sums w_n = a₀Pₙ + Σ_{j=1}^{L} a_j P_{n−j} over the whole horizon,
//! L ≈ T/Δt taps per step. Here the same taps are split in three:
//! - the head a_1..=a_H, where h is sharp, summed directly;
//! - the body a_{H+1}..=a_E (E = L − 2), replaced by a sum of damped exponentials
//!   f_j = Σ_m Re(c_m z_m^{j−H−1}) fitted to the taps (ESPRIT on a Hankel matrix of the taps,
//!   then linear least squares for the c_m). Each term is convolved recursively,
//!   u_m ← z_m u_m + P_{n−H} − z_m^{E−H} P_{n−E}: the last term stops the exponential at E exactly,
//!   as the literal truncation at the horizon does, so no continuation beyond the horizon remains;
//! - the two last taps a_{E+1}, a_L (where the product rule meets the truncation of h) summed directly.
//!
//! The fit is checked against the exact taps before it is used. Its error bound is
//! ε₁ = Σ_j |f_j − a_j| / Σ_j a_j; then |w_fast − w_literal| ≤ ε₁ · Σ_j a_j · max|P| at every step
//! (up to rounding), i.e. ε₁ times the static deflection under the largest force. If no fit with at
//! most [`FitSettings::max_terms`] terms reaches [`FitSettings::tolerance`], the track falls back to
//! the literal direct sum, which it then reproduces bit for bit.

use super::track_literal::{dot, product_rule_taps, LiteralTrack};
use super::Side;
use crate::track::MovingGreen;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// The settings of the exponential fit of the track's taps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// H: the taps a_1..=a_H are summed directly.
    pub head: usize,
    /// The largest accepted ε₁ = Σ_j |f_j − a_j| / Σ_j a_j (the bound on the rail displacement
    /// error relative to the static deflection under the largest force).
    pub tolerance: f64,
    /// The most real exponential terms tried (a complex-conjugate pair counts two).
    pub max_terms: usize,
    /// The number of consecutive taps in a row of the Hankel matrix (its columns).
    pub pencil: usize,
    /// The number of rows of the Hankel matrix; rows start every D taps, D set so they span the body.
    pub rows: usize,
}

impl Default for FitSettings {
    fn default() -> FitSettings {
        FitSettings { head: 32, tolerance: 1.0e-7, max_terms: 40, pencil: 64, rows: 160 }
    }
}

/// What the fit gave: its size and its errors against the exact taps.
#[derive(Debug, Clone, PartialEq)]
pub struct FitReport {
    /// H, the taps summed directly after a₀.
    pub head: usize,
    /// The number of real poles.
    pub real_poles: usize,
    /// The number of complex-conjugate pole pairs.
    pub complex_pairs: usize,
    /// Σ|f_j − a_j| / Σ a_j.
    pub l1_error: f64,
    /// max|f_j − a_j| / max|a_j|.
    pub max_tap_error: f64,
    /// |Σ(f_j − a_j)| / Σ a_j: the relative error of the static deflection.
    pub sum_error: f64,
    /// The largest pole modulus.
    pub max_modulus: f64,
    /// The stride D between Hankel rows.
    pub stride: usize,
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
            Ok((fit, report)) => FastTrack { imp: Imp::Recursive(Box::new(Recursive::new(&taps, settings.head, &fit))), fit: Ok(report) },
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

    /// The rail displacement at the next node as (a, b): a + b·P.
    pub fn predict(&mut self) -> (f64, f64) {
        match &mut self.imp {
            Imp::Direct(t) => t.predict(),
            Imp::Recursive(t) => t.predict(),
        }
    }

    /// Takes the next node's force; returns the rail displacement there.
    pub fn advance(&mut self, p: f64) -> f64 {
        match &mut self.imp {
            Imp::Direct(t) => t.advance(p).0,
            Imp::Recursive(t) => t.advance(p),
        }
    }
}

impl Side for FastTrack {
    fn predict(&mut self) -> (f64, f64) {
        FastTrack::predict(self)
    }
    fn advance(&mut self, p: f64) -> (f64, f64) {
        (FastTrack::advance(self, p), 0.0)
    }
}

/// The fitted body: f_k = Σ c_r z_r^k + Σ Re(c_p z_p^k), k = j − H − 1.
#[derive(Debug, Clone)]
struct Fit {
    real: Vec<(f64, f64)>,
    pairs: Vec<(Complex64, Complex64)>,
}

/// Fits the body of the taps; Err says why no fit is accepted.
fn fit(taps: &[f64], s: &FitSettings) -> Result<(Fit, FitReport), String> {
    let l = taps.len() - 1;
    let h = s.head.max(1);
    if l < h + 3 {
        return Err("horizon shorter than the head".into());
    }
    let e = l - 2;
    let y = &taps[h + 1..=e];
    let k = y.len();
    let p = s.pencil;
    if k < 2 * (p + 1) || s.max_terms == 0 || s.rows < 2 {
        return Err(format!("too few taps in the body ({k}) for a pencil of {p}"));
    }
    let norm: f64 = taps.iter().sum();
    let peak = taps.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if !(norm > 0.0) {
        return Err("the taps do not sum to a positive compliance".into());
    }
    let stride = ((k - 1 - p) / (s.rows - 1)).max(1);
    let rows = (k - 1 - p) / stride + 1;
    let hankel = DMatrix::from_fn(rows, p + 1, |r, c| y[stride * r + c]);
    let svd = hankel.svd(false, true);
    let v_t = svd.v_t.as_ref().expect("v computed");
    let sigma = &svd.singular_values;
    let rank = sigma.len();
    let most = s.max_terms.min(p - 1).min(rank);
    // Start where the singular values fall below the tolerance.
    let first = if std::env::var("FASTALL").is_ok() { 1 } else { (1..=most).find(|&m| m == most || sigma[m] <= s.tolerance * sigma[0]).unwrap_or(most).max(1) };
    if std::env::var("FASTDBG").is_ok() { eprintln!("sigma/s0: {:?}", sigma.iter().map(|x| format!("{:.1e}", x / sigma[0])).collect::<Vec<_>>()); }
    let mut best: Option<(Fit, FitReport)> = None;
    let mut last_reason = String::from("no admissible fit");
    for m in first..=most {
        match try_fit(y, v_t, m, norm, peak) {
            Ok((fit, mut report)) => {
                report.head = h;
                report.stride = stride;
                if report.l1_error <= s.tolerance {
                    return Ok((fit, report));
                }
                last_reason = format!("{m} terms: l1 error {:.3e} above {:.1e}", report.l1_error, s.tolerance);
                if best.as_ref().map_or(true, |(_, b)| report.l1_error < b.l1_error) {
                    best = Some((fit, report));
                }
            }
            Err(why) => last_reason = format!("{m} terms: {why}"),
        }
    }
    Err(last_reason)
}

/// ESPRIT with m terms on the right singular vectors, then least squares for the amplitudes.
fn try_fit(y: &[f64], v_t: &DMatrix<f64>, m: usize, norm: f64, peak: f64) -> Result<(Fit, FitReport), String> {
    let cols = v_t.ncols();
    let w = v_t.rows(0, m).transpose(); // (p+1) × m, orthonormal columns
    let w0 = w.rows(0, cols - 1);
    let w1 = w.rows(1, cols - 1);
    let g = w0.transpose() * w0;
    let rhs = w0.transpose() * w1;
    let phi = g.lu().solve(&rhs).ok_or("singular pencil")?;
    let eig = phi.complex_eigenvalues();
    let mut real = Vec::new();
    let mut pairs = Vec::new();
    let mut max_modulus = 0.0_f64;
    for z in eig.iter() {
        max_modulus = max_modulus.max(z.norm());
        if z.im.abs() <= 1e-13 * z.norm() {
            real.push(z.re);
        } else if z.im > 0.0 {
            pairs.push(*z);
        }
    }
    if std::env::var("FASTDBG").is_ok() { let mut mods: Vec<f64> = eig.iter().map(|z| z.norm()).collect(); mods.sort_by(|a,b| b.partial_cmp(a).unwrap()); eprintln!("m {m}: moduli {:?}", &mods[..mods.len().min(6)]); }
    if !(max_modulus < 1.0) && std::env::var("FASTNOCHK").is_err() {
        return Err(format!("a pole of modulus {max_modulus:.6} is not damped"));
    }
    // Amplitudes by least squares over the whole body: columns z^k, Re z^k, Im z^k.
    let k = y.len();
    let nb = real.len() + 2 * pairs.len();
    let mut a = DMatrix::<f64>::zeros(k, nb);
    for (c, &z) in real.iter().enumerate() {
        let mut pw = 1.0;
        for r in 0..k {
            a[(r, c)] = pw;
            pw *= z;
        }
    }
    for (i, &z) in pairs.iter().enumerate() {
        let c = real.len() + 2 * i;
        let mut pw = Complex64::new(1.0, 0.0);
        for r in 0..k {
            a[(r, c)] = pw.re;
            a[(r, c + 1)] = pw.im;
            pw *= z;
        }
    }
    let qr = a.clone().qr();
    let mut b = DVector::from_column_slice(y);
    qr.q_tr_mul(&mut b);
    let r = qr.r();
    let x = r.solve_upper_triangular(&b.rows(0, nb)).ok_or("rank-deficient amplitudes")?;
    let fit = Fit {
        real: real.iter().enumerate().map(|(c, &z)| (z, x[c])).collect(),
        // α Re z^k + β Im z^k = Re((α − iβ) z^k).
        pairs: pairs.iter().enumerate().map(|(i, &z)| (z, Complex64::new(x[real.len() + 2 * i], -x[real.len() + 2 * i + 1]))).collect(),
    };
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
    if std::env::var("FASTDBG").is_ok() { eprintln!("m {m}: l1 {:.2e} max {:.2e}", l1/norm, mx/peak); }
    let report = FitReport {
        head: 0,
        real_poles: fit.real.len(),
        complex_pairs: fit.pairs.len(),
        l1_error: l1 / norm,
        max_tap_error: mx / peak,
        sum_error: sum.abs() / norm,
        max_modulus,
        stride: 0,
    };
    Ok((fit, report))
}

impl Fit {
    /// f_0..f_{k−1}.
    fn eval(&self, k: usize) -> Vec<f64> {
        let mut f = vec![0.0; k];
        for &(z, c) in &self.real {
            let mut v = c;
            for fi in f.iter_mut() {
                *fi += v;
                v *= z;
            }
        }
        for &(z, c) in &self.pairs {
            let mut v = c;
            for fi in f.iter_mut() {
                *fi += v.re;
                v *= z;
            }
        }
        f
    }
}

/// The recursive form: direct head and end, exponential body.
#[derive(Debug, Clone)]
struct Recursive {
    a0: f64,
    /// a_H, …, a_1.
    head_rev: Vec<f64>,
    /// a_L, a_{L−1}: the taps after the body, reversed.
    end_rev: [f64; 2],
    h: usize,
    e: usize,
    l: usize,
    // Real poles: z, c, z^{E−H}, state.
    rz: Vec<f64>,
    rc: Vec<f64>,
    rq: Vec<f64>,
    ru: Vec<f64>,
    // Complex pairs, split into real and imaginary parts.
    pzr: Vec<f64>,
    pzi: Vec<f64>,
    pcr: Vec<f64>,
    pci: Vec<f64>,
    pqr: Vec<f64>,
    pqi: Vec<f64>,
    pur: Vec<f64>,
    pui: Vec<f64>,
    /// The forces, each written twice (at i and i + cap) so that the last L + 1 are contiguous.
    ring: Vec<f64>,
    cap: usize,
    /// The index of the next node n (forces P_0..P_{n−1} are stored; P_0 = 0).
    n: usize,
    /// The history part of the prediction for node n.
    history: f64,
}

impl Recursive {
    fn new(taps: &[f64], h: usize, fit: &Fit) -> Recursive {
        let l = taps.len() - 1;
        let e = l - 2;
        let cap = (l + 1).next_power_of_two();
        let span = (e - h) as u64;
        let rz: Vec<f64> = fit.real.iter().map(|p| p.0).collect();
        let pz: Vec<Complex64> = fit.pairs.iter().map(|p| p.0).collect();
        let pq: Vec<Complex64> = pz.iter().map(|z| z.powu(span as u32)).collect();
        Recursive {
            a0: taps[0],
            head_rev: taps[1..=h].iter().rev().copied().collect(),
            end_rev: [taps[l], taps[l - 1]],
            h,
            e,
            l,
            rq: rz.iter().map(|z| z.powi(span as i32)).collect(),
            ru: vec![0.0; rz.len()],
            rc: fit.real.iter().map(|p| p.1).collect(),
            rz,
            pzr: pz.iter().map(|z| z.re).collect(),
            pzi: pz.iter().map(|z| z.im).collect(),
            pcr: fit.pairs.iter().map(|p| p.1.re).collect(),
            pci: fit.pairs.iter().map(|p| p.1.im).collect(),
            pqr: pq.iter().map(|z| z.re).collect(),
            pqi: pq.iter().map(|z| z.im).collect(),
            pur: vec![0.0; pz.len()],
            pui: vec![0.0; pz.len()],
            ring: vec![0.0; 2 * cap],
            cap,
            n: 1,
            history: 0.0,
        }
    }

    /// The forces P_{n−len}..=P_{n−1} (zeros before P_0).
    #[inline]
    fn last(&self, len: usize) -> &[f64] {
        let end = (self.n - 1) % self.cap + self.cap + 1;
        &self.ring[end - len..end]
    }

    fn predict(&mut self) -> (f64, f64) {
        let head = dot(&self.head_rev, self.last(self.h));
        let end_window = &self.last(self.l)[..2];
        let end = self.end_rev[0] * end_window[0] + self.end_rev[1] * end_window[1];
        let mut body = 0.0;
        for i in 0..self.rc.len() {
            body += self.rc[i] * self.ru[i];
        }
        for i in 0..self.pcr.len() {
            body += self.pcr[i] * self.pur[i] - self.pci[i] * self.pui[i];
        }
        self.history = head + body + end;
        (self.history, self.a0)
    }

    fn advance(&mut self, p: f64) -> f64 {
        let i = self.n % self.cap;
        self.ring[i] = p;
        self.ring[i + self.cap] = p;
        self.n += 1;
        // Now the next node is n + 1 in the old numbering: u(n+1) = z u(n) + P_{n−H} − z^{E−H} P_{n−E}.
        let window = self.last(self.e + 1);
        let p_in = window[self.e + 1 - 1 - self.h]; // P_{n_old − H}
        let p_out = window[0]; // P_{n_old − E}
        for j in 0..self.rz.len() {
            self.ru[j] = self.rz[j] * self.ru[j] + p_in - self.rq[j] * p_out;
        }
        for j in 0..self.pzr.len() {
            let (ur, ui) = (self.pur[j], self.pui[j]);
            self.pur[j] = self.pzr[j] * ur - self.pzi[j] * ui + p_in - self.pqr[j] * p_out;
            self.pui[j] = self.pzr[j] * ui + self.pzi[j] * ur - self.pqi[j] * p_out;
        }
        self.history + self.a0 * p
    }
}
