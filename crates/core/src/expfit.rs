//! Fitting a sum of damped exponentials to uniformly spaced samples: y_k ≈ Σ c_m z_m^k.
//!
//! What it provides, with nothing railway-specific in it:
//! - the poles z_m by ESPRIT ([`esprit`]) on the dominant right singular subspace of a Hankel-like
//!   matrix of the samples ([`subspace`], its lags from [`lag_set`]), or of several channels that
//!   share their poles, stacked ([`subspace_of_channels`]);
//! - the amplitudes c_m by linear least squares over all the samples ([`least_squares`]), from
//!   normal equations whose Gram matrix of geometric columns is a closed form;
//! - the fitted sum evaluated ([`Fit::eval`]), by power sums in four lanes of a fixed order.
//!
//! Why: a long, smooth kernel that is such a sum can be convolved recursively, one complex update
//! per term and step, instead of a direct sum over all its taps. The fast track
//! ([`crate::solver::track_fast`]) fits its kernel's body with it, then checks the fit against the
//! exact taps before using it; the fast method's sleeper forces on discrete sleepers fit all their
//! kernel rows with one set of poles. Everything here is deterministic: the same samples give
//! bit-identical poles and amplitudes.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// A fitted sum of exponentials: f_k = Σ c_r z_r^k + Σ Re(c_p z_p^k), k = 0, 1, ….
#[derive(Debug, Clone)]
pub(crate) struct Fit {
    /// The real poles z_r and their amplitudes c_r.
    pub real: Vec<(f64, f64)>,
    /// The complex poles z_p (Im z > 0, each standing for its conjugate too) and their amplitudes c_p.
    pub pairs: Vec<(Complex64, Complex64)>,
}

/// [`subspace`] for several channels that share their poles (y_c,k ≈ Σ_m c_{c,m} z_m^k): each
/// channel's rows of the Hankel-like matrix, stacked. The stacked matrix's row space is still
/// spanned by the vectors (z_m^{l_q})_q, so ESPRIT on it finds the poles common to all the
/// channels, each channel weighted by its size. All channels must have the same length.
pub(crate) fn subspace_of_channels(channels: &[&[f64]], lags: &[usize], rows: usize) -> Subspace {
    let k = channels[0].len();
    debug_assert!(channels.iter().all(|y| y.len() == k));
    let offsets = row_offsets(k, lags, rows);
    let rows = offsets.len();
    let stacked =
        DMatrix::from_fn(rows * channels.len(), lags.len(), |r, q| channels[r / rows][offsets[r % rows] + lags[q]]);
    let shifts = shift_pairs(lags);
    // Tall when there are many channels: its V is wanted directly.
    let svd = stacked.try_svd(false, true, SVD_CONVERGENCE, 0).expect("no iteration limit");
    Subspace { v_t: svd.v_t.expect("v_t computed"), sigma: svd.singular_values, shifts }
}

/// The starts of a Hankel-like matrix's rows (at most `rows`, at least one) for k samples: spread
/// evenly over what the lags leave.
fn row_offsets(k: usize, lags: &[usize], rows: usize) -> Vec<usize> {
    let free = k - 1 - *lags.last().unwrap();
    let rows = rows.min(free + 1).max(1);
    (0..rows).map(|r| if rows == 1 { 0 } else { (r * free + (rows - 1) / 2) / (rows - 1) }).collect()
}

/// The column pairs (l, l + 1) among the lags: ESPRIT's shift equation, one row each.
fn shift_pairs(lags: &[usize]) -> Vec<(usize, usize)> {
    (0..lags.len()).filter_map(|i| lags.iter().position(|&l| l == lags[i] + 1).map(|j| (i, j))).collect()
}

/// The right singular vectors of a Hankel-like matrix of the samples, its singular values, and the
/// column pairs (l, l + 1) that ESPRIT needs.
pub(crate) struct Subspace {
    v_t: DMatrix<f64>,
    /// The singular values, largest first.
    pub sigma: DVector<f64>,
    /// The column pairs (l, l + 1).
    pub shifts: Vec<(usize, usize)>,
}

/// When the SVD's iterations stop: an off-diagonal element below this fraction of its neighbours is
/// taken as zero. The singular vectors only start ESPRIT, whose fit is then verified against the
/// exact samples (the fast track's to 10⁻⁶), so 10⁻¹² (rather than the machine's 2·10⁻¹⁶) loses
/// nothing and saves the SVD iterations: over 4 pads × 2 pad dampings × 40 speeds the fits are as
/// good (with at most 40 terms: 3 of 320 fell back to the direct sum either way, 23.7 terms and
/// 2.25 trials on average).
const SVD_CONVERGENCE: f64 = 1e-12;

/// The Hankel matrix's lags: 0..c (consecutive), then c/2 pairs (l, l + 1) spread evenly up to
/// about `span`. The consecutive lags resolve the poles' angles without aliasing, the spread pairs
/// the slow decays; every pair (l, l + 1) gives ESPRIT one row of its shift equation.
pub(crate) fn lag_set(c: usize, span: usize) -> Vec<usize> {
    let mut lags: Vec<usize> = (0..c).collect();
    let npairs = c / 2;
    if span > 2 * c && npairs > 0 {
        let stride = ((span - c) / npairs).max(2);
        let mut l = c - 1 + stride;
        for _ in 0..npairs {
            lags.push(l);
            lags.push(l + 1);
            l += stride;
        }
    }
    lags
}

/// The matrix Y[r][q] = y[o_r + l_q] for the lags l_q and `rows` row starts o_r spread evenly over
/// what the lags leave of y. Y = Σ_m (c_m z_m^{o_r}) z_m^{l_q}: its row space is spanned by the
/// vectors (z_m^{l_q})_q of the dominant terms.
pub(crate) fn subspace(y: &[f64], lags: &[usize], rows: usize) -> Subspace {
    let offsets = row_offsets(y.len(), lags, rows);
    let hankel = DMatrix::from_fn(offsets.len(), lags.len(), |r, q| y[offsets[r] + lags[q]]);
    let shifts = shift_pairs(lags);
    // The transpose is tall: nalgebra is faster on it, and its U is the V wanted here.
    let svd = hankel.transpose().try_svd(true, false, SVD_CONVERGENCE, 0).expect("no iteration limit");
    Subspace { v_t: svd.u.expect("u computed").transpose(), sigma: svd.singular_values, shifts }
}

/// ESPRIT with m terms: the poles, those with Im z ≥ 0 only.
pub(crate) fn esprit(sub: &Subspace, m: usize) -> Result<Vec<Complex64>, String> {
    let c = sub.shifts.len();
    if m == 0 {
        return Ok(Vec::new());
    }
    if m >= c || m > sub.v_t.nrows() {
        return Err(format!("{m} terms need more lags"));
    }
    // W0: the singular vectors at lags l, W1: at lags l + 1, so W1 = W0·Φ with Φ ~ diag(z).
    let w0 = DMatrix::from_fn(c, m, |q, i| sub.v_t[(i, sub.shifts[q].0)]);
    let w1 = DMatrix::from_fn(c, m, |q, i| sub.v_t[(i, sub.shifts[q].1)]);
    let g = w0.transpose() * &w0;
    let rhs = w0.transpose() * &w1;
    let phi = g.lu().solve(&rhs).ok_or("singular pencil")?;
    let eig = phi.complex_eigenvalues();
    let mut out = Vec::new();
    for z in eig.iter() {
        if !(z.re.is_finite() && z.im.is_finite()) || z.norm() == 0.0 {
            return Err("degenerate pole".into());
        }
        if z.im.abs() <= 1e-13 * z.norm() {
            out.push(Complex64::new(z.re, 0.0));
        } else if z.im > 0.0 {
            out.push(*z);
        }
    }
    Ok(out)
}

/// The term counts to try, from a subspace's singular values σ: the number of them above cut·σ₀ for
/// cut = `first_cut`, then ever lower by √10 down to 10⁻¹⁵, each count once, increasing, none
/// above `most`.
pub(crate) fn term_counts(sigma: &DVector<f64>, first_cut: f64, most: usize) -> Vec<usize> {
    let (mut counts, mut previous, mut cut) = (Vec::new(), 0, first_cut);
    while cut >= 1e-15 {
        let m = (1..sigma.len()).find(|&m| sigma[m] <= cut * sigma[0]).unwrap_or(sigma.len() - 1);
        cut /= 10f64.sqrt();
        if m <= previous {
            continue;
        }
        if m > most {
            break;
        }
        previous = m;
        counts.push(m);
    }
    counts
}

/// ESPRIT's `m` poles ([`esprit`]), less those that grow by more than 10⁴ over `k` samples: they
/// fit nothing real.
pub(crate) fn admissible_poles(sub: &Subspace, m: usize, k: usize) -> Result<Vec<Complex64>, String> {
    let mut poles = esprit(sub, m)?;
    poles.retain(|z| k as f64 * z.norm().ln() <= 1e4_f64.ln());
    Ok(poles)
}

/// The least-squares amplitudes of the given poles over all of `y` (Im z ≥ 0; a complex pole
/// stands for its conjugate pair too). Err says why there are none.
pub(crate) fn least_squares(y: &[f64], poles: &[Complex64]) -> Result<Fit, String> {
    let real: Vec<f64> = poles.iter().filter(|z| z.im == 0.0).map(|z| z.re).collect();
    let pairs: Vec<Complex64> = poles.iter().filter(|z| z.im != 0.0).copied().collect();
    let k = y.len();
    let nb = real.len() + 2 * pairs.len();
    if k < 2 * nb {
        return Err("too few taps for the amplitudes".into());
    }
    let x = normal_equations(y, &real, &pairs).ok_or("singular normal equations")?;
    Ok(fit_from(&real, &pairs, &x))
}

impl Fit {
    /// f_0..f_{k−1}.
    pub(crate) fn eval(&self, k: usize) -> Vec<f64> {
        let terms: Vec<(Complex64, Complex64)> = self
            .real
            .iter()
            .map(|&(z, c)| (Complex64::new(z, 0.0), Complex64::new(c, 0.0)))
            .chain(self.pairs.iter().copied())
            .collect();
        let mut f = vec![0.0; k];
        for group in terms.chunks(LANES) {
            let z: Vec<Complex64> = group.iter().map(|t| t.0).collect();
            Powers::new(&z, |i| group[i].1).sweep(k, |j, re, _| f[j] += (re[0] + re[1]) + (re[2] + re[3]));
        }
        f
    }
}

/// Poles per group in the sums over powers below: four lanes, a fixed summation order.
const LANES: usize = 4;
type Lanes = [f64; LANES];

/// Independent chains of products in [`Powers::sweep`]: one chain of complex products is bound by
/// the latency of each product, four interleaved ones by the throughput. (The power sums add the
/// four chains into one accumulator per pole.)
const CHAINS: usize = 4;

/// Up to [`LANES`] poles z and the values c·zʲ that start their sums. Unused lanes hold zero poles
/// and values.
struct Powers {
    z: [Complex64; LANES],
    c: [Complex64; LANES],
}

impl Powers {
    /// The poles `z` (at most [`LANES`]), c(i) for z_i at j = 0.
    fn new(z: &[Complex64], c: impl Fn(usize) -> Complex64) -> Powers {
        let zero = Complex64::new(0.0, 0.0);
        Powers {
            z: std::array::from_fn(|i| if i < z.len() { z[i] } else { zero }),
            c: std::array::from_fn(|i| if i < z.len() { c(i) } else { zero }),
        }
    }

    /// Calls `visit(j, Re v, Im v)` once for each j in 0..k, with v = c·zʲ, in an order of its own.
    ///
    /// The range is cut in [`CHAINS`] pieces, each started from c·z^{j₀} and moved on by products.
    /// Values that have decayed below 1e-200 are set to zero (checked every 64 steps) before they
    /// become subnormal (slow).
    #[inline(always)]
    fn sweep(self, k: usize, mut visit: impl FnMut(usize, &Lanes, &Lanes)) {
        let piece = k.div_ceil(CHAINS);
        let zr: Lanes = self.z.map(|z| z.re);
        let zi: Lanes = self.z.map(|z| z.im);
        let start = |chain: usize| -> [Complex64; LANES] {
            std::array::from_fn(|i| self.c[i] * self.z[i].powu((chain * piece) as u32))
        };
        let mut vr: [Lanes; CHAINS] = std::array::from_fn(|chain| start(chain).map(|v| v.re));
        let mut vi: [Lanes; CHAINS] = std::array::from_fn(|chain| start(chain).map(|v| v.im));
        for t in 0..piece {
            if t % 64 == 63 {
                for (r, m) in vr.iter_mut().flatten().zip(vi.iter_mut().flatten()) {
                    if r.abs() + m.abs() < 1e-200 {
                        *r = 0.0;
                        *m = 0.0;
                    }
                }
            }
            for chain in 0..CHAINS {
                let j = chain * piece + t;
                if j < k {
                    visit(j, &vr[chain], &vi[chain]);
                }
                let (a, b) = (vr[chain], vi[chain]);
                vr[chain] = std::array::from_fn(|i| a[i] * zr[i] - b[i] * zi[i]);
                vi[chain] = std::array::from_fn(|i| a[i] * zi[i] + b[i] * zr[i]);
            }
        }
    }
}

/// (Σ_k y_k Re z^k, Σ_k y_k Im z^k) for each pole z.
fn power_sums(poles: &[Complex64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (mut sr, mut si) = (Vec::with_capacity(poles.len()), Vec::with_capacity(poles.len()));
    for group in poles.chunks(LANES) {
        let (mut ar, mut ai) = ([0.0; LANES], [0.0; LANES]);
        Powers::new(group, |_| Complex64::new(1.0, 0.0)).sweep(y.len(), |j, re, im| {
            for i in 0..LANES {
                ar[i] += re[i] * y[j];
                ai[i] += im[i] * y[j];
            }
        });
        sr.extend_from_slice(&ar[..group.len()]);
        si.extend_from_slice(&ai[..group.len()]);
    }
    (sr, si)
}

/// Σ_{k<n} x^k, given xⁿ.
fn geometric_sum(x: Complex64, x_n: Complex64, n: usize) -> Complex64 {
    let one = Complex64::new(1.0, 0.0);
    if (one - x).norm() > 1e-3 {
        (one - x_n) / (one - x)
    } else {
        let mut s = Complex64::new(0.0, 0.0);
        let mut p = one;
        for _ in 0..n {
            s += p;
            p *= x;
        }
        s
    }
}

/// The least-squares amplitudes over all of y from the normal equations, whose Gram matrix of the
/// geometric columns is a closed form: O(n²) for it and O(K·n) for the right side, instead of
/// O(K·n²) for a QR. Columns scaled to a unit diagonal; Cholesky.
///
/// The columns are Re zᵏ for a real pole z and Re zᵏ, Im zᵏ for a complex one. For two poles p, q
/// every product of such columns summed over k is a combination of s₁ = Σ(pq)ᵏ and s₂ = Σ(pq̄)ᵏ,
/// so each pair of poles needs those two sums once, from pᴷ and qᴷ computed once per pole.
fn normal_equations(y: &[f64], real: &[f64], pairs: &[Complex64]) -> Option<DVector<f64>> {
    NormalEquations::new(y.len(), real, pairs)?.solve(y)
}

/// The normal equations' left side for k samples and the given poles, factored once: every series
/// of k samples is then fitted by its right side alone (the same operations as one fit, so the
/// same bits).
struct NormalEquations {
    poles: Vec<Complex64>,
    nr: usize,
    /// The scaling of the columns to a unit diagonal.
    d: Vec<f64>,
    factor: Factor,
}

/// The scaled Gram matrix's factorisation: Cholesky, or LU where that fails.
enum Factor {
    Cholesky(nalgebra::linalg::Cholesky<f64, nalgebra::Dyn>),
    Lu(nalgebra::linalg::LU<f64, nalgebra::Dyn, nalgebra::Dyn>),
}

impl NormalEquations {
    fn new(k: usize, real: &[f64], pairs: &[Complex64]) -> Option<NormalEquations> {
        let poles: Vec<Complex64> = real.iter().map(|&z| Complex64::new(z, 0.0)).chain(pairs.iter().copied()).collect();
        let nr = real.len();
        // The first column of pole i; a complex pole's Im column follows it.
        let column = |i: usize| if i < nr { i } else { nr + 2 * (i - nr) };
        let power_k: Vec<Complex64> = poles.iter().map(|z| z.powu(k as u32)).collect();
        let nb = nr + 2 * pairs.len();
        let mut g = DMatrix::<f64>::zeros(nb, nb);
        let mut set = |i: usize, j: usize, v: f64| {
            g[(i, j)] = v;
            g[(j, i)] = v;
        };
        for a in 0..poles.len() {
            for b in 0..=a {
                let (p, q) = (poles[a], poles[b]);
                let s1 = geometric_sum(p * q, power_k[a] * power_k[b], k);
                let s2 = geometric_sum(p * q.conj(), power_k[a] * power_k[b].conj(), k);
                let (i, j) = (column(a), column(b));
                // Re pᵏ Re qᵏ, Re pᵏ Im qᵏ, Im pᵏ Re qᵏ, Im pᵏ Im qᵏ.
                set(i, j, 0.5 * (s1.re + s2.re));
                if b >= nr {
                    set(i, j + 1, 0.5 * (s1.im - s2.im));
                }
                if a >= nr {
                    set(i + 1, j, 0.5 * (s1.im + s2.im));
                    if b >= nr {
                        set(i + 1, j + 1, 0.5 * (s2.re - s1.re));
                    }
                }
            }
        }
        let d: Vec<f64> = (0..nb).map(|i| 1.0 / g[(i, i)].sqrt()).collect();
        if d.iter().any(|x| !x.is_finite()) {
            return None;
        }
        let gs = DMatrix::from_fn(nb, nb, |i, j| g[(i, j)] * d[i] * d[j]);
        let factor = match gs.clone().cholesky() {
            Some(ch) => Factor::Cholesky(ch),
            None => Factor::Lu(gs.lu()),
        };
        Some(NormalEquations { poles, nr, d, factor })
    }

    /// The amplitudes for the samples y (k of them, as made for).
    fn solve(&self, y: &[f64]) -> Option<DVector<f64>> {
        let (nr, nb) = (self.nr, self.d.len());
        let column = |i: usize| if i < nr { i } else { nr + 2 * (i - nr) };
        // Right side: Σ_k y_k Re z^k and Σ_k y_k Im z^k.
        let (sr, si) = power_sums(&self.poles, y);
        let mut rhs = DVector::<f64>::zeros(nb);
        for i in 0..self.poles.len() {
            rhs[column(i)] = sr[i];
            if i >= nr {
                rhs[column(i) + 1] = si[i];
            }
        }
        let d = &self.d;
        let rs = DVector::from_fn(nb, |i, _| rhs[i] * d[i]);
        let x = match &self.factor {
            Factor::Cholesky(ch) => ch.solve(&rs),
            Factor::Lu(lu) => lu.solve(&rs)?,
        };
        Some(DVector::from_fn(nb, |i, _| x[i] * d[i]))
    }
}

/// [`least_squares`] for several series of the same length and the same poles: the normal
/// equations' left side made and factored once (each fit's bits those of [`least_squares`] alone).
pub(crate) fn least_squares_many(ys: &[&[f64]], poles: &[Complex64]) -> Result<Vec<Fit>, String> {
    let real: Vec<f64> = poles.iter().filter(|z| z.im == 0.0).map(|z| z.re).collect();
    let pairs: Vec<Complex64> = poles.iter().filter(|z| z.im != 0.0).copied().collect();
    let Some(k) = ys.first().map(|y| y.len()) else { return Ok(Vec::new()) };
    let nb = real.len() + 2 * pairs.len();
    if k < 2 * nb {
        return Err("too few taps for the amplitudes".into());
    }
    let system = NormalEquations::new(k, &real, &pairs).ok_or("singular normal equations")?;
    ys.iter()
        .map(|y| {
            debug_assert_eq!(y.len(), k);
            let x = system.solve(y).ok_or("singular normal equations")?;
            Ok(fit_from(&real, &pairs, &x))
        })
        .collect()
}

/// The fit of the amplitudes x of the real poles, then of the pairs' Re and Im columns.
fn fit_from(real: &[f64], pairs: &[Complex64], x: &DVector<f64>) -> Fit {
    Fit {
        real: real.iter().enumerate().map(|(col, &z)| (z, x[col])).collect(),
        // α Re z^k + β Im z^k = Re((α − iβ) z^k).
        pairs: pairs
            .iter()
            .enumerate()
            .map(|(i, &z)| (z, Complex64::new(x[real.len() + 2 * i], -x[real.len() + 2 * i + 1])))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_least_squares_amplitudes_recover_a_known_sum_of_exponentials() {
        // Real poles and complex ones, one so slow that the Gram sums take the near-1 branch.
        let real: [f64; 3] = [0.9998, 0.95, -0.5];
        let pairs =
            [Complex64::from_polar(0.99, 0.1), Complex64::from_polar(0.9, 1.0), Complex64::from_polar(0.997, 0.02)];
        let amp = [2.0, -1.0, 0.5, 1.5, -0.7, 0.3, 0.8, -2.5, 0.4];
        let k = 1371;
        let y: Vec<f64> = (0..k)
            .map(|j| {
                let r: f64 = real.iter().zip(&amp).map(|(z, a)| a * z.powi(j)).sum();
                let c: f64 = pairs
                    .iter()
                    .enumerate()
                    .map(|(i, z)| {
                        let p = z.powu(j as u32);
                        amp[3 + 2 * i] * p.re + amp[4 + 2 * i] * p.im
                    })
                    .sum();
                r + c
            })
            .collect();
        let x = normal_equations(&y, &real, &pairs).expect("well-posed");
        let worst = x.iter().zip(&amp).map(|(x, a)| (x - a).abs()).fold(0.0_f64, f64::max);
        println!("worst amplitude error {worst:.1e}");
        // Measured 1.1·10⁻¹³.
        assert!(worst < 1e-12, "{x:?}");
        // And the power sums are the sums of the powers, whatever order they are taken in.
        let poles: Vec<Complex64> = real.iter().map(|&z| Complex64::new(z, 0.0)).chain(pairs).collect();
        let (sr, si) = power_sums(&poles, &y);
        for (m, z) in poles.iter().enumerate() {
            let direct = y.iter().enumerate().fold(Complex64::new(0.0, 0.0), |s, (j, yj)| s + z.powu(j as u32) * yj);
            let scale: f64 = y.iter().map(|v| v.abs()).sum();
            assert!((Complex64::new(sr[m], si[m]) - direct).norm() < 1e-12 * scale, "pole {m}");
        }
    }
}
