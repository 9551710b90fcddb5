//! The SIMD sums of the kernels' tabulation: the free rail's waves along the lags, and the
//! sleepers' forces over blocks of frequencies. Each has a plain form and an x86-64 one chosen at run
//! time ([`crate::simd`]), the same bits on either.

use num_complex::Complex64;

/// Adds Σ_w Re(x_w·z_wᵏ) to `out[k]` for every k: four geometric sequences (the free rail's waves,
/// their amplitudes at the first lag `x` and ratios `z`, `z4` = z⁴), summed by four chains of lags
/// (k ≡ 0, 1, 2, 3 mod 4, each carried by z⁴) so that the products of one lag do not wait on the
/// last's. Rounding: about 2ε per product, k/4 products; the same bits with or without FMA.
pub(super) fn add_waves(out: &mut [f64], x: [Complex64; 4], z: &[Complex64; 4], z4: &[Complex64; 4]) {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::level().has_avx2_fma() {
        // SAFETY: the CPU has the features `add_waves_fma` is compiled for.
        return unsafe { add_waves_fma(out, x, z, z4) };
    }
    add_waves_plain(out, x, z, z4)
}

/// [`add_waves`] with AVX2 and FMA: the four lanes of each wave in one register, the same
/// operations in the same order as [`add_waves_plain`].
///
/// # Safety
/// The CPU must support AVX2 and FMA ([`crate::simd::Level::has_avx2_fma`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn add_waves_fma(out: &mut [f64], x: [Complex64; 4], z: &[Complex64; 4], z4: &[Complex64; 4]) {
    use std::arch::x86_64::*;
    let (re, im) = chains(x, z);
    // SAFETY: each of `re[w]` and `im[w]` holds four values.
    let mut r: [__m256d; 4] = std::array::from_fn(|w| unsafe { _mm256_loadu_pd(re[w].as_ptr()) });
    // SAFETY: as above.
    let mut i: [__m256d; 4] = std::array::from_fn(|w| unsafe { _mm256_loadu_pd(im[w].as_ptr()) });
    let zr: [__m256d; 4] = std::array::from_fn(|w| _mm256_set1_pd(z4[w].re));
    let zi: [__m256d; 4] = std::array::from_fn(|w| _mm256_set1_pd(z4[w].im));
    let mut chunks = out.chunks_exact_mut(4);
    for chunk in &mut chunks {
        let sum = _mm256_add_pd(_mm256_add_pd(r[0], r[1]), _mm256_add_pd(r[2], r[3]));
        let o = chunk.as_mut_ptr();
        // SAFETY: `chunk` holds four values.
        unsafe { _mm256_storeu_pd(o, _mm256_add_pd(_mm256_loadu_pd(o), sum)) };
        for w in 0..4 {
            let (a, b) = (r[w], i[w]);
            r[w] = _mm256_fmsub_pd(a, zr[w], _mm256_mul_pd(b, zi[w]));
            i[w] = _mm256_fmadd_pd(a, zi[w], _mm256_mul_pd(b, zr[w]));
        }
    }
    let mut last = [[0.0; 4]; 4];
    for (w, l) in last.iter_mut().enumerate() {
        // SAFETY: `l` holds four values.
        unsafe { _mm256_storeu_pd(l.as_mut_ptr(), r[w]) };
    }
    for (l, o) in chunks.into_remainder().iter_mut().enumerate() {
        *o += (last[0][l] + last[1][l]) + (last[2][l] + last[3][l]);
    }
}

/// Wave w's values on the four chains (lane l: lag k₀ + l), real and imaginary parts.
#[inline(always)]
pub(super) fn chains(x: [Complex64; 4], z: &[Complex64; 4]) -> ([[f64; 4]; 4], [[f64; 4]; 4]) {
    let mut re = [[0.0; 4]; 4];
    let mut im = [[0.0; 4]; 4];
    for w in 0..4 {
        let mut c = x[w];
        for l in 0..4 {
            (re[w][l], im[w][l]) = (c.re, c.im);
            c *= z[w];
        }
    }
    (re, im)
}

/// [`add_waves`] on any CPU: lane l of each wave holds lag k₀ + l + 4i, so the sum over the waves is
/// four lags' sums, lane by lane.
pub(super) fn add_waves_plain(out: &mut [f64], x: [Complex64; 4], z: &[Complex64; 4], z4: &[Complex64; 4]) {
    let (mut re, mut im) = chains(x, z);
    let mut chunks = out.chunks_exact_mut(4);
    for chunk in &mut chunks {
        for l in 0..4 {
            chunk[l] += (re[0][l] + re[1][l]) + (re[2][l] + re[3][l]);
        }
        for w in 0..4 {
            let (zr, zi) = (z4[w].re, z4[w].im);
            let (a, b) = (re[w], im[w]);
            re[w] = std::array::from_fn(|l| a[l].mul_add(zr, -(b[l] * zi)));
            im[w] = std::array::from_fn(|l| a[l].mul_add(zi, b[l] * zr));
        }
    }
    for (l, o) in chunks.into_remainder().iter_mut().enumerate() {
        *o += (re[0][l] + re[1][l]) + (re[2][l] + re[3][l]);
    }
}

/// Adds Re(r_b·p_b) to `seat` and Re(g_b·p_b) to `ballast` at every lag, frequency b after
/// frequency b (`coefficients` (r_b, g_b), `phases` p_b as real and imaginary parts): a complex
/// product's real part, r.re·p.re − r.im·p.im, added in that order, so the same bits on any CPU
/// (with AVX2: four lags a register; no fused products).
pub(super) fn add_sleeper_sums(
    seat: &mut [f64],
    ballast: &mut [f64],
    phases: &[(Vec<f64>, Vec<f64>)],
    coefficients: &[(Complex64, Complex64)],
) {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::level().has_avx2() {
        // SAFETY: the CPU has the feature `add_sleeper_sums_avx2` is compiled for.
        return unsafe { add_sleeper_sums_avx2(seat, ballast, phases, coefficients) };
    }
    add_sleeper_sums_body(seat, ballast, phases, coefficients)
}

/// [`add_sleeper_sums`] with AVX2.
///
/// # Safety
/// The CPU must support AVX2 ([`crate::simd::Level::has_avx2`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn add_sleeper_sums_avx2(
    seat: &mut [f64],
    ballast: &mut [f64],
    phases: &[(Vec<f64>, Vec<f64>)],
    coefficients: &[(Complex64, Complex64)],
) {
    add_sleeper_sums_body(seat, ballast, phases, coefficients)
}

#[inline(always)]
pub(super) fn add_sleeper_sums_body(
    seat: &mut [f64],
    ballast: &mut [f64],
    phases: &[(Vec<f64>, Vec<f64>)],
    coefficients: &[(Complex64, Complex64)],
) {
    let n = seat.len().min(ballast.len());
    let (seat, ballast) = (&mut seat[..n], &mut ballast[..n]);
    // Four frequencies a pass over the lags, each lag's sums still frequency by frequency.
    let mut quads = phases.chunks_exact(4).zip(coefficients.chunks_exact(4));
    for (p, c) in &mut quads {
        let re: [&[f64]; 4] = std::array::from_fn(|b| &p[b].0[..n]);
        let im: [&[f64]; 4] = std::array::from_fn(|b| &p[b].1[..n]);
        for k in 0..n {
            let (mut s, mut g) = (seat[k], ballast[k]);
            for b in 0..4 {
                let (r, q) = c[b];
                s += r.re * re[b][k] - r.im * im[b][k];
                g += q.re * re[b][k] - q.im * im[b][k];
            }
            (seat[k], ballast[k]) = (s, g);
        }
    }
    let rest = phases.len() / 4 * 4;
    for ((pr, pi), (r, q)) in phases[rest..].iter().zip(&coefficients[rest..]) {
        let (pr, pi) = (&pr[..n], &pi[..n]);
        for k in 0..n {
            seat[k] += r.re * pr[k] - r.im * pi[k];
            ballast[k] += q.re * pr[k] - q.im * pi[k];
        }
    }
}
