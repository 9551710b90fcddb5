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
    /// The largest accepted bound ε₁ + ε_round, with ε₁ = Σ_j |f_j − a_j| / Σ_j a_j and ε_round
    /// a bound on the rounding of the recursions, both relative to Σ_j a_j: the bound on the rail
    /// displacement error relative to the static deflection under the largest force.
    pub tolerance: f64,
    /// The most exponential terms tried (a complex-conjugate pair counts two).
    pub max_terms: usize,
    /// C: the Hankel matrix has 2C columns, lags c·D and c·D + 1 for c < C (D set so the lags
    /// span half the body); the pairs give the unit shift that ESPRIT needs.
    pub lag_pairs: usize,
    /// The number of rows of the Hankel matrix; rows start every D′ taps, D′ set so they span the
    /// other half of the body.
    pub rows: usize,
    /// The amplitudes are fitted by least squares on every this-many-th tap of the body.
    pub ls_stride: usize,
}

impl Default for FitSettings {
    fn default() -> FitSettings {
        FitSettings { head: 32, tolerance: 1.0e-7, max_terms: 40, lag_pairs: 64, rows: 96, ls_stride: 2 }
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
    /// How many of the poles have |z| ≥ 1 (run as two alternating truncated recursions).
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
    /// σ_M/σ_0 of the Hankel matrix at the accepted M.
    pub singular_ratio: f64,
    /// How many term counts were tried.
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

fn dbg() -> bool {
    std::env::var("FASTDBG").is_ok()
}

/// Fits the body of the taps; Err says why no fit is accepted.
fn fit(taps: &[f64], s: &FitSettings) -> Result<(Fit, FitReport), String> {
    let t0 = std::time::Instant::now();
    let l = taps.len() - 1;
    let h = s.head.max(1);
    if l < h + 3 {
        return Err("horizon shorter than the head".into());
    }
    let e = l - 2;
    let y = &taps[h + 1..=e];
    let k = y.len();
    let c = s.lag_pairs;
    if c < 2 || s.rows < 2 || s.max_terms == 0 || k < 2 * (c + s.rows) {
        return Err(format!("too few taps in the body ({k}) for the Hankel matrix"));
    }
    let norm: f64 = taps.iter().sum();
    let peak = taps.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if !(norm > 0.0) {
        return Err("the taps do not sum to a positive compliance".into());
    }
    // Lags c·D, c·D + 1 over about half the body; row starts r·D′ over the rest.
    let lag_stride = ((k / 2 - 1) / (c - 1)).max(1);
    let lag_span = (c - 1) * lag_stride + 1; // the largest lag
    let row_stride = ((k - 1 - lag_span) / (s.rows - 1)).max(1);
    let rows = ((k - 1 - lag_span) / row_stride + 1).min(s.rows);
    let hankel = DMatrix::from_fn(rows, 2 * c, |r, q| y[row_stride * r + (q / 2) * lag_stride + q % 2]);
    let svd = hankel.svd(false, true);
    let v_t = svd.v_t.as_ref().expect("v computed");
    let sigma = &svd.singular_values;
    let most = s.max_terms.min(c - 1).min(sigma.len() - 1);
    if dbg() {
        eprintln!("strides lag {lag_stride} row {row_stride} rows {rows}; svd {:?}", t0.elapsed());
        eprintln!("sigma/s0: {:?}", sigma.iter().take(most + 2).map(|x| format!("{:.1e}", x / sigma[0])).collect::<Vec<_>>());
    }
    // Start where the singular values fall below the tolerance.
    let first = if std::env::var("FASTALL").is_ok() {
        1
    } else {
        (1..=most).find(|&m| m == most || sigma[m] <= s.tolerance * sigma[0]).unwrap_or(most)
    };
    let mut last_reason = String::from("no admissible fit");
    for m in first..=most {
        match try_fit(y, v_t, m, norm, peak, s.ls_stride.max(1)) {
            Ok((fit, mut report)) => {
                report.head = h;
                report.singular_ratio = sigma[m] / sigma[0];
                report.trials = m - first + 1;
                if dbg() {
                    eprintln!("m {m}: l1 {:.2e} round {:.1e} max {:.2e} |z| {:.5} grow {} at {:?}", report.l1_error, report.rounding_bound, report.max_tap_error, report.max_modulus, report.growing_poles, t0.elapsed());
                }
                if report.l1_error + report.rounding_bound <= s.tolerance {
                    return Ok((fit, report));
                }
                last_reason = format!("{m} terms: error bound {:.3e} above {:.1e}", report.l1_error + report.rounding_bound, s.tolerance);
            }
            Err(why) => last_reason = format!("{m} terms: {why}"),
        }
    }
    Err(last_reason)
}

/// ESPRIT with m terms on the right singular vectors, then least squares for the amplitudes.
fn try_fit(y: &[f64], v_t: &DMatrix<f64>, m: usize, norm: f64, peak: f64, ls_stride: usize) -> Result<(Fit, FitReport), String> {
    let c = v_t.ncols() / 2;
    // W0: the singular vectors at lags c·D, W1: at lags c·D + 1, so W1 = W0·Φ with Φ ~ diag(z).
    let w0 = DMatrix::from_fn(c, m, |q, i| v_t[(i, 2 * q)]);
    let w1 = DMatrix::from_fn(c, m, |q, i| v_t[(i, 2 * q + 1)]);
    let g = w0.transpose() * &w0;
    let rhs = w0.transpose() * &w1;
    let phi = g.lu().solve(&rhs).ok_or("singular pencil")?;
    let eig = phi.complex_eigenvalues();
    let mut real = Vec::new();
    let mut pairs = Vec::new();
    for z in eig.iter() {
        if !(z.re.is_finite() && z.im.is_finite()) || z.norm() == 0.0 {
            return Err("degenerate pole".into());
        }
        if z.im.abs() <= 1e-13 * z.norm() {
            real.push(z.re);
        } else if z.im > 0.0 {
            pairs.push(*z);
        }
    }
    // Amplitudes by least squares on every ls_stride-th tap: columns z^k, Re z^k, Im z^k.
    let k = y.len();
    let nb = real.len() + 2 * pairs.len();
    let picks: Vec<usize> = (0..k).step_by(ls_stride).collect();
    if picks.len() < 2 * nb {
        return Err("too few taps for the amplitudes".into());
    }
    let mut a = DMatrix::<f64>::zeros(picks.len(), nb);
    for (col, &z) in real.iter().enumerate() {
        let zs = z.powi(ls_stride as i32);
        let mut pw = 1.0;
        for r in 0..picks.len() {
            a[(r, col)] = pw;
            pw *= zs;
        }
    }
    for (i, &z) in pairs.iter().enumerate() {
        let col = real.len() + 2 * i;
        let zs = z.powu(ls_stride as u32);
        let mut pw = Complex64::new(1.0, 0.0);
        for r in 0..picks.len() {
            a[(r, col)] = pw.re;
            a[(r, col + 1)] = pw.im;
            pw *= zs;
        }
    }
    let qr = a.qr();
    let mut b = DVector::from_iterator(picks.len(), picks.iter().map(|&i| y[i]));
    qr.q_tr_mul(&mut b);
    let x = qr.r().solve_upper_triangular(&b.rows(0, nb)).ok_or("rank-deficient amplitudes")?;
    let fit = Fit {
        real: real.iter().enumerate().map(|(col, &z)| (z, x[col])).collect(),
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
    let (rounding, growing, max_modulus) = fit.rounding_bound(k);
    if std::env::var("FASTPROF").is_ok() {
        let prof: Vec<String> = f.chunks(100).zip(y.chunks(100)).map(|(a, b)| format!("{:.0e}", a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>() / norm)).collect();
        eprintln!("m {m} profile {}", prof.join(" "));
    }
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

/// Whether a term of modulus r over a body of k taps runs as two alternating copies: when it does
/// not decay (a recursion would amplify its rounding without bound), or so slowly that the copies,
/// which live 2k steps, amplify less.
fn copied(r: f64, k: usize) -> bool {
    r >= 1.0 - 0.5 / k as f64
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

    /// A bound on the rounding of the recursions per unit force, the number of poles with |z| ≥ 1
    /// and the largest |z|.
    ///
    /// A term's state u = Σ_{k<K} z^k P is at most S = Σ_{k<K}|z|^k·max|P|; each step adds at most
    /// a few ε·S of rounding. A decaying term (|z| < 1) forgets it at the rate |z|, so its error stays
    /// below ~K·ε·S; a growing term runs in copies that live 2K steps at most, which amplify it by at
    /// most 2K·|z|^{2K}. The bound is Σ|c|·S·(that factor)·4ε.
    fn rounding_bound(&self, k: usize) -> (f64, usize, f64) {
        let terms = self.real.iter().map(|&(z, c)| (z.abs(), c.abs())).chain(self.pairs.iter().map(|&(z, c)| (z.norm(), c.norm())));
        let (mut bound, mut growing, mut max_modulus) = (0.0, 0, 0.0_f64);
        let kf = k as f64;
        for (r, c) in terms {
            max_modulus = max_modulus.max(r);
            let s = if r == 1.0 { kf } else { (1.0 - r.powf(kf)) / (1.0 - r) };
            let amp = if copied(r, k) {
                growing += 1;
                2.0 * kf * r.powf(2.0 * kf).max(1.0)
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
/// u(n+1) = z·u(n) + P_{n−H} − z^K P_{n−E}, which stops the exponential at E exactly. A term that
/// does not decay runs as two copies, each reset to zero every 2K inputs, K apart; the older one
/// holds the whole window and is read.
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
    // Decaying real poles: z, c, z^K, state.
    rz: Vec<f64>,
    rc: Vec<f64>,
    rq: Vec<f64>,
    ru: Vec<f64>,
    // Decaying complex pairs, split into real and imaginary parts.
    pzr: Vec<f64>,
    pzi: Vec<f64>,
    pcr: Vec<f64>,
    pci: Vec<f64>,
    pqr: Vec<f64>,
    pqi: Vec<f64>,
    pur: Vec<f64>,
    pui: Vec<f64>,
    /// The other terms (as complex: a real pole has im = 0), with two states each.
    g: Vec<Copied>,
    /// The input index (n − H) at which copy 0 and copy 1 were last reset.
    g_start: [i64; 2],
    /// The forces, each written twice (at i and i + cap) so that the last L + 1 are contiguous.
    ring: Vec<f64>,
    cap: usize,
    /// The index of the next node n (forces P_0..P_{n−1} are stored; P_0 = 0).
    n: usize,
    /// The history part of the prediction for node n.
    history: f64,
}

#[derive(Debug, Clone, Copy)]
struct Copied {
    z: Complex64,
    c: Complex64,
    q: Complex64,
    u: [Complex64; 2],
}

impl Recursive {
    fn new(taps: &[f64], h: usize, fit: &Fit) -> Recursive {
        let l = taps.len() - 1;
        let k = l - 2 - h;
        let cap = (l + 1).next_power_of_two();
        let zero = Complex64::new(0.0, 0.0);
        let mut g = Vec::new();
        let (mut rz, mut rc) = (Vec::new(), Vec::new());
        for &(z, c) in &fit.real {
            if copied(z.abs(), k) {
                let z = Complex64::new(z, 0.0);
                g.push(Copied { z, c: Complex64::new(c, 0.0), q: z.powu(k as u32), u: [zero; 2] });
            } else {
                rz.push(z);
                rc.push(c);
            }
        }
        let (mut pz, mut pc) = (Vec::new(), Vec::new());
        for &(z, c) in &fit.pairs {
            if copied(z.norm(), k) {
                g.push(Copied { z, c, q: z.powu(k as u32), u: [zero; 2] });
            } else {
                pz.push(z);
                pc.push(c);
            }
        }
        let pq: Vec<Complex64> = pz.iter().map(|z| z.powu(k as u32)).collect();
        Recursive {
            a0: taps[0],
            head_rev: taps[1..=h].iter().rev().copied().collect(),
            end_rev: [taps[l], taps[l - 1]],
            h,
            k,
            l,
            rq: rz.iter().map(|z| z.powi(k as i32)).collect(),
            ru: vec![0.0; rz.len()],
            rc,
            rz,
            pzr: pz.iter().map(|z| z.re).collect(),
            pzi: pz.iter().map(|z| z.im).collect(),
            pcr: pc.iter().map(|c| c.re).collect(),
            pci: pc.iter().map(|c| c.im).collect(),
            pqr: pq.iter().map(|z| z.re).collect(),
            pqi: pq.iter().map(|z| z.im).collect(),
            pur: vec![0.0; pz.len()],
            pui: vec![0.0; pz.len()],
            g,
            // Copy 0 holds everything from the start (the forces before P_1 are zero); copy 1
            // starts K inputs later.
            g_start: [i64::MIN / 2, k as i64],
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
        let older = if self.g_start[0] <= self.g_start[1] { 0 } else { 1 };
        for t in &self.g {
            body += (t.c * t.u[older]).re;
        }
        self.history = head + body + end;
        (self.history, self.a0)
    }

    fn advance(&mut self, p: f64) -> f64 {
        let slot = self.n % self.cap;
        self.ring[slot] = p;
        self.ring[slot + self.cap] = p;
        // With n the node just taken: u(n+1) = z u(n) + P_{n−H} − z^K P_{n−E}.
        let n = self.n;
        self.n += 1;
        let window = self.last(self.k + self.h + 1); // P_{n−E}..=P_n
        let p_in = window[self.k]; // P_{n−H}
        let p_out = window[0]; // P_{n−E}
        for j in 0..self.rz.len() {
            self.ru[j] = self.rz[j] * self.ru[j] + p_in - self.rq[j] * p_out;
        }
        for j in 0..self.pzr.len() {
            let (ur, ui) = (self.pur[j], self.pui[j]);
            self.pur[j] = self.pzr[j] * ur - self.pzi[j] * ui + p_in - self.pqr[j] * p_out;
            self.pui[j] = self.pzr[j] * ui + self.pzi[j] * ur - self.pqi[j] * p_out;
        }
        if !self.g.is_empty() {
            let i_in = n as i64 - self.h as i64;
            let k = self.k as i64;
            // A copy restarts every 2K inputs, the two K apart.
            for c in 0..2 {
                if i_in >= k && (i_in - k * c as i64) % (2 * k) == 0 && i_in > self.g_start[c] {
                    self.g_start[c] = i_in;
                    for t in self.g.iter_mut() {
                        t.u[c] = Complex64::new(0.0, 0.0);
                    }
                }
            }
            let drop = [i_in - k >= self.g_start[0], i_in - k >= self.g_start[1]];
            for t in self.g.iter_mut() {
                for c in 0..2 {
                    let out = if drop[c] { t.q * p_out } else { Complex64::new(0.0, 0.0) };
                    t.u[c] = t.z * t.u[c] + p_in - out;
                }
            }
        }
        self.history + self.a0 * p
    }
}
