//! Rail roughness: a realisation of one-third-octave band levels as a sum of cosines with random
//! phases, tabulated on a fine periodic grid.
//!
//! The realisation depends on the spectrum (band levels, offset, contact filter) and the seed
//! only: the rail is periodic over [`PERIOD_M`], its spectral lines at k_m = m/[`PERIOD_M`]
//! cycles/m; band b (centre 10^(b/10) cycles/m, edges ×10^(±1/20)) takes the lines with
//! f_lo ≤ k_m < f_hi, which share its mean square equally (amplitude r_b·sqrt(2/n_b), r_b =
//! 1 µm·10^(L_b/20)); the phases are uniform on [0, 2π), drawn from a self-contained generator
//! (SplitMix64) in order of increasing k_m over every line of the spectrum. A run then keeps the
//! lines its time step and frequency cut resolve at its speed ([`Roughness::new`]): the lines it
//! keeps are the same at every speed. The grid is made by a radix-2 FFT written here (its AVX2
//! form does the plain form's operations in the same order, no fused multiply-add), so one seed
//! gives the same bits on every thread count and machine with the same `cos`/`sin`.
//!
//! The design decision for cost: a run's grid is made when it is first read, and the process
//! keeps the last [`SHARED_REALISATIONS`] grids for the runs that ask for the same one (the same
//! spec and lines kept: every speed below the band limit), so that a study's points that differ
//! only in speed, and the checks and plan listing of a sweep, make no grid of their own.

use crate::error::{Error, Result};
use std::f64::consts::PI;
use std::sync::{Arc, OnceLock};

/// The period of every realisation (m): longer than the runs the engine is for (1.5 s at 40 m/s
/// is 60 m); a longer run sees the same rail again.
pub const PERIOD_M: f64 = 102.4;

/// The grid's points over a period (spacing 0.195 mm: 14 points per wavelength at the shortest
/// ISO 3095 band's lower edge, 2.8 mm; the cubic interpolation between them loses under 0.01 dB
/// there).
pub const GRID_POINTS: usize = 1 << 19;

/// The band numbers allowed: 10 m (−10) to 0.8 mm (31).
pub const BANDS: std::ops::RangeInclusive<i32> = -10..=31;

/// The EN ISO 3095:2013 limit spectrum (dB re 1 µm per one-third-octave band of wavelength).
const ISO3095_CSV: &str = include_str!("data/iso3095.csv");
/// The CNOSSOS-EU contact filter, 100 kN, 920 mm wheel (dB per band).
const CNOSSOS_CSV: &str = include_str!("data/cnossos_contact_filter.csv");

/// The band number b of a nominal wavelength λ: centre 10^(−b/10) m, within 3 % (the standards
/// round the centres: 0.063 m for 0.0631 m).
pub fn band_of_wavelength(wavelength_m: f64) -> Option<i32> {
    if !(wavelength_m.is_finite() && wavelength_m > 0.0) {
        return None;
    }
    let b = (-10.0 * wavelength_m.log10()).round();
    let centre = 10f64.powf(-b / 10.0);
    ((wavelength_m / centre - 1.0).abs() < 0.03 && BANDS.contains(&(b as i32))).then_some(b as i32)
}

/// Band levels (dB re 1 µm), by band number, in increasing band number (decreasing wavelength).
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// (band number, level in dB re 1 µm).
    pub(crate) bands: Vec<(i32, f64)>,
}

impl Spectrum {
    /// From a table `wavelength_m,level_db`: every wavelength a known one-third-octave band, each
    /// once; errors name the file and line.
    pub(crate) fn from_table(parameter: &str, t: &super::table::Table) -> Result<Spectrum> {
        let mut bands: Vec<(i32, f64)> = Vec::new();
        for i in 0..t.len() {
            let b = band_of_wavelength(t.x[i]).ok_or_else(|| {
                t.error(
                    parameter,
                    Some(i),
                    format!(
                        "unknown band: wavelength {} m is not a one-third-octave band centre 10^(-b/10) m \
                         (nominal, within 3 %) from 10 m to 0.8 mm",
                        t.x[i]
                    ),
                )
            })?;
            if bands.iter().any(|&(c, _)| c == b) {
                return Err(t.error(parameter, Some(i), format!("the band of wavelength {} m is given twice", t.x[i])));
            }
            if !(t.y[i].abs() <= 100.0) {
                return Err(t.error(
                    parameter,
                    Some(i),
                    format!("level {} dB is outside [-100, 100] dB re 1 µm", t.y[i]),
                ));
            }
            bands.push((b, t.y[i]));
        }
        bands.sort_by_key(|&(b, _)| b);
        Ok(Spectrum { bands })
    }

    /// The bundled EN ISO 3095:2013 limit (0.4 m to 3.15 mm).
    pub fn iso3095() -> Spectrum {
        static S: OnceLock<Spectrum> = OnceLock::new();
        S.get_or_init(|| {
            let rows = bundled(ISO3095_CSV);
            Spectrum {
                bands: rows.into_iter().map(|(l, v)| (band_of_wavelength(l).expect("bundled band"), v)).collect(),
            }
        })
        .clone()
    }

    /// The band numbers and levels (dB re 1 µm).
    pub fn bands(&self) -> &[(i32, f64)] {
        &self.bands
    }
}

/// The bundled CNOSSOS-EU contact filter's attenuation (dB, ≤ 0) in band `b`: 0 dB at 200 mm
/// and longer.
pub fn cnossos_attenuation_db(b: i32) -> f64 {
    static F: OnceLock<Vec<(i32, f64)>> = OnceLock::new();
    let table = F.get_or_init(|| {
        bundled(CNOSSOS_CSV).into_iter().map(|(l, v)| (band_of_wavelength(l).expect("bundled band"), v)).collect()
    });
    table.iter().find(|&&(c, _)| c == b).map_or(0.0, |&(_, v)| v)
}

/// The first two columns of a bundled table (header skipped).
fn bundled(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let mut c = l.split(',').map(|s| s.trim().parse::<f64>().expect("bundled number"));
            (c.next().expect("column 1"), c.next().expect("column 2"))
        })
        .collect()
}

/// What a roughness realisation is made of.
#[derive(Debug, Clone, PartialEq)]
pub struct RoughnessSpec {
    /// The band levels (dB re 1 µm).
    pub spectrum: Spectrum,
    /// Added to every level (dB).
    pub offset_db: f64,
    /// Whether the CNOSSOS-EU contact filter attenuates the levels.
    pub cnossos_filter: bool,
    /// The seed of the phases.
    pub seed: u64,
}

/// One rail's roughness, tabulated on a periodic grid and band-limited for one run.
///
/// The grid is made when it is first read (a check of a case, or a sweep listing its plans,
/// never makes it), and shared through a small process-wide cache (`realisation`) by every run
/// whose spectrum, offset, filter, seed and kept lines are the same: the points of a study that
/// differ only in speed (below the band limit every speed keeps every line), a limit search's
/// bisection, the repeated runs of one case. The grid is a function of those alone, so a run gives
/// the same bits whether it made the grid or found it.
#[derive(Clone)]
pub struct Roughness {
    /// What the grid is made of.
    spec: RoughnessSpec,
    /// The lines kept: the first `lines` of [`lines`]`(spec)` (the band limit keeps a prefix, as
    /// the lines grow in k).
    lines: usize,
    /// η at x = j·h, j < [`GRID_POINTS`] (m), once made.
    heights: OnceLock<Arc<[f64]>>,
    /// The shortest wavelength kept (m).
    shortest_wavelength_m: f64,
}

impl PartialEq for Roughness {
    fn eq(&self, other: &Roughness) -> bool {
        // The grid is a function of the spec and the lines kept.
        self.spec == other.spec && self.lines == other.lines
    }
}

impl std::fmt::Debug for Roughness {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Roughness({} lines, shortest {:?} m)", self.lines, self.shortest_wavelength_m)
    }
}

/// The most realisations the process-wide cache of [`Roughness`] grids keeps (4 MB each: 32 MB).
pub const SHARED_REALISATIONS: usize = 8;

/// A realisation's grid, from the process-wide cache or made (and kept) now: the most recently
/// used [`SHARED_REALISATIONS`] are kept. The key is the `Debug` text of the whole spec and the
/// count of lines kept (an `f64` is written there as the shortest text that reads back to the
/// same bits, so a field added to [`RoughnessSpec`] or [`Spectrum`] is in the key without a line
/// changed here; the seed is in it). Each entry is made once even when two threads ask for it at
/// the same moment (a `OnceLock` per key), by the thread that asked first.
fn realisation(spec: &RoughnessSpec, kept: usize) -> Arc<[f64]> {
    type Entry = (String, Arc<OnceLock<Arc<[f64]>>>);
    static SHARED: std::sync::Mutex<Vec<Entry>> = std::sync::Mutex::new(Vec::new());
    let key = format!("{:?}", (spec, kept));
    let cell = {
        let mut shared = SHARED.lock().unwrap_or_else(|e| e.into_inner());
        let cell = match shared.iter().position(|(k, _)| *k == key) {
            Some(i) => shared.remove(i).1,
            None => Arc::new(OnceLock::new()),
        };
        shared.insert(0, (key, cell.clone()));
        shared.truncate(SHARED_REALISATIONS);
        cell
    };
    cell.get_or_init(|| synthesize(&lines(spec)[..kept])).clone()
}

/// SplitMix64 (Steele, Lea, Flood 2014): the phases' generator, written out so that a seed's
/// draws never change with a dependency.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform on [0, 1), 53 bits.
    fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// One spectral line: its index m (k_m = m/period) and complex amplitude a·e^{iφ}.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Line {
    pub m: usize,
    pub amplitude_m: f64,
    pub phase_rad: f64,
}

/// The lines of a spec, all of them, in increasing k.
pub(crate) fn lines(spec: &RoughnessSpec) -> Vec<Line> {
    let mut rng = SplitMix64(spec.seed);
    let mut out = Vec::new();
    for &(b, level) in &spec.spectrum.bands {
        let centre = 10f64.powf(b as f64 / 10.0);
        let (lo, hi) = (centre * 10f64.powf(-0.05), centre * 10f64.powf(0.05));
        let first = (lo * PERIOD_M).ceil() as usize;
        let ms: Vec<usize> =
            (first..).take_while(|&m| (m as f64) / PERIOD_M < hi).filter(|&m| m as f64 / PERIOD_M >= lo).collect();
        if ms.is_empty() {
            continue;
        }
        let filter = if spec.cnossos_filter { cnossos_attenuation_db(b) } else { 0.0 };
        let rms = 1e-6 * 10f64.powf((level + spec.offset_db + filter) / 20.0);
        let amplitude = rms * (2.0 / ms.len() as f64).sqrt();
        for m in ms {
            out.push(Line { m, amplitude_m: amplitude, phase_rad: 2.0 * PI * rng.next_f64() });
        }
    }
    out
}

impl Roughness {
    /// The realisation of `spec`, keeping the lines of wavelength at least `shortest_kept_m`. The
    /// lines are listed now (the band limit and its error need them); the grid when first read.
    pub(crate) fn new(spec: &RoughnessSpec, shortest_kept_m: f64) -> Result<Roughness> {
        let all = lines(spec);
        let kept = all
            .iter()
            .take_while(|l| (l.m as f64) / PERIOD_M <= 1.0 / shortest_kept_m && l.m < GRID_POINTS / 4)
            .count();
        let Some(last) = kept.checked_sub(1).map(|i| all[i]) else {
            return Err(Error::invalid(
                "rail_roughness",
                "(the spectrum)",
                format!(
                    "no band of the spectrum is resolved: the run keeps wavelengths from {shortest_kept_m:.3e} m up, \
                     and the rail's period ({PERIOD_M} m) holds no line of the longer bands"
                ),
            ));
        };
        let shortest_wavelength_m = PERIOD_M / last.m as f64;
        Ok(Roughness { spec: spec.clone(), lines: kept, heights: OnceLock::new(), shortest_wavelength_m })
    }

    /// The shortest wavelength kept (m).
    pub fn shortest_wavelength_m(&self) -> f64 {
        self.shortest_wavelength_m
    }

    /// η at x (m), periodic over [`PERIOD_M`]: the grid, interpolated by a cubic (Catmull-Rom).
    #[inline]
    pub fn height_at(&self, x_m: f64) -> f64 {
        const N: usize = GRID_POINTS;
        let g: &[f64; N] = self.grid().try_into().expect("the grid has GRID_POINTS values");
        let h = PERIOD_M / N as f64;
        let u = x_m / h;
        // ⌊u⌋ without a call to `floor` (x86-64's baseline has no rounding instruction): the
        // truncation, less 1 below it; the same value, so f has the same bits as u − ⌊u⌋.
        let t = u as i64;
        let j = if (t as f64) > u { t - 1 } else { t };
        let f = u - j as f64;
        // j mod N (Euclidean: N is a power of two).
        let j = (j as u64 & (N as u64 - 1)) as usize;
        let at = |k: usize| g[(j + N + k - 1) & (N - 1)];
        let (p0, p1, p2, p3) = (at(0), at(1), at(2), at(3));
        p1 + 0.5 * f * (p2 - p0 + f * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3 + f * (3.0 * (p1 - p2) + p3 - p0)))
    }

    /// The grid's values (m), at x = j·[`PERIOD_M`]/[`GRID_POINTS`]: made (or found in the
    /// process-wide cache) on the first call.
    pub fn grid(&self) -> &[f64] {
        self.heights.get_or_init(|| realisation(&self.spec, self.lines))
    }
}

/// η_j = Σ a_m cos(2π m j/N + φ_m) on the grid, by one complex inverse FFT of N/2 points (the
/// even and odd samples packed as real and imaginary parts).
fn synthesize(lines: &[Line]) -> Arc<[f64]> {
    let n = GRID_POINTS;
    let half = n / 2;
    // The spectrum X of a real sequence: X_m = C_m/2 and X_{N−m} = conj(C_m)/2, C_m = a_m·e^{iφ_m}.
    // Packed: Z_m = E_m + i·O_m with E_m = X_m + X_{m+N/2} and O_m = (X_m − X_{m+N/2})·w^m. Every
    // line is below N/4, so each Z_m holds one of the two terms at most.
    let w = twiddles(n);
    let mut z = vec![(0.0, 0.0); half];
    for l in lines {
        debug_assert!(l.m > 0 && l.m < n / 4);
        let (s, c) = l.phase_rad.sin_cos();
        let (re, im) = (0.5 * l.amplitude_m * c, 0.5 * l.amplitude_m * s);
        // X_m = C/2 at m: Z = a + i·a·w^m.
        let (m, t) = (l.m, w[l.m]);
        let aw = (re * t.0 - im * t.1, re * t.1 + im * t.0);
        z[m] = (z[m].0 + re - aw.1, z[m].1 + im + aw.0);
        // X_{m'+N/2} = conj(C)/2 at m' = N/2 − m: Z = b − i·b·w^{m'}.
        let (m2, t2) = (half - l.m, w[half - l.m]);
        let (bre, bim) = (re, -im);
        let bw = (bre * t2.0 - bim * t2.1, bre * t2.1 + bim * t2.0);
        z[m2] = (z[m2].0 + bre + bw.1, z[m2].1 + bim - bw.0);
    }
    let z = fft_inverse(z);
    // Straight into the shared slice (a range's map has a known length: one allocation).
    (0..n).map(|j| if j % 2 == 0 { z[j / 2].0 } else { z[j / 2].1 }).collect()
}

/// The twiddles of an n-point transform and the stride at which to read them: the grid's table at
/// a stride when n divides its size (the same values: the arguments 2π·(k·s)/N and 2π·k/n are the
/// same binary fractions), else n's own.
fn twiddles_for(n: usize) -> (std::borrow::Cow<'static, [(f64, f64)]>, usize) {
    if GRID_POINTS.is_multiple_of(n) {
        (twiddles(GRID_POINTS), GRID_POINTS / n)
    } else {
        (twiddles(n), 1)
    }
}

/// w^m = e^{2πi m/n} for m < n/2: computed once for the grid (n = [`GRID_POINTS`]), whose every
/// other entry serves the half-size transform; other sizes (the tests') are computed afresh.
fn twiddles(n: usize) -> std::borrow::Cow<'static, [(f64, f64)]> {
    static GRID: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    let make = |n: usize| -> Vec<(f64, f64)> {
        (0..n / 2)
            .map(|m| {
                let (s, c) = (2.0 * PI * m as f64 / n as f64).sin_cos();
                (c, s)
            })
            .collect()
    };
    if n == GRID_POINTS {
        std::borrow::Cow::Borrowed(GRID.get_or_init(|| make(GRID_POINTS)))
    } else {
        std::borrow::Cow::Owned(make(n))
    }
}

/// z_k = Σ_m Z_m·e^{+2πi m k/n} (unnormalised), n a power of two: a radix-2 Stockham transform
/// (no bit reversal; every pass reads and writes in order, so it keeps to the cache).
///
/// Two passes are taken in one sweep over the data where they can ([`two_passes`]): the same
/// butterflies, each the same operations in the same order (so the same bits as one pass at a
/// time, tested), with half the memory traffic. With AVX2, the sweeps whose stride holds two
/// values take them two at a time in the same operations (additions, subtractions and products,
/// no fused ones): the same bits again, tested.
pub(crate) fn fft_inverse(x: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    fft_inverse_with(x, crate::simd::level().has_avx2())
}

/// [`fft_inverse`], with the AVX2 sweeps when `avx2` (which the CPU must have).
fn fft_inverse_with(mut x: Vec<(f64, f64)>, avx2: bool) -> Vec<(f64, f64)> {
    let n_all = x.len();
    assert!(n_all.is_power_of_two());
    let (w, scale) = twiddles_for(n_all);
    let mut y = vec![(0.0, 0.0); n_all];
    let (mut n, mut s) = (n_all, 1);
    while n > 1 {
        if n >= 4 {
            #[cfg(target_arch = "x86_64")]
            if avx2 && s >= 2 {
                // SAFETY: the caller has checked that the CPU has AVX2.
                unsafe { two_passes_avx2(&x, &mut y, &w, scale, n, s) };
            } else {
                two_passes(&x, &mut y, &w, scale, n, s);
            }
            #[cfg(not(target_arch = "x86_64"))]
            two_passes(&x, &mut y, &w, scale, n, s);
            n /= 4;
            s *= 4;
        } else {
            one_pass(&x, &mut y, &w, scale, n, s);
            n /= 2;
            s *= 2;
        }
        std::mem::swap(&mut x, &mut y);
    }
    let _ = avx2;
    x
}

// The AVX2 sweeps read two (re, im) pairs as four consecutive f64.
const _: () = assert!(
    std::mem::size_of::<(f64, f64)>() == 16
        && std::mem::offset_of!((f64, f64), 0) == 0
        && std::mem::offset_of!((f64, f64), 1) == 8
);

/// [`two_passes`] two values of q at a time (s even): each lane the same operations as the plain
/// code's. The product (a − b)·t is [d_re·t_re − d_im·t_im, d_im·t_re + d_re·t_im] (`addsub` of
/// d·t_re and the swapped d times t_im): the plain code's products, and its sum d_re·t_im +
/// d_im·t_re with the terms swapped, the same value.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn two_passes_avx2(x: &[(f64, f64)], y: &mut [(f64, f64)], w: &[(f64, f64)], scale: usize, n: usize, s: usize) {
    use std::arch::x86_64::*;
    assert!(s.is_multiple_of(2));
    let (m, m2) = (n / 2, n / 4);
    let (x0, x1) = x.split_at(s * m);
    let (x0, x2) = x0.split_at(s * m2);
    let (x1, x3) = x1.split_at(s * m2);
    let inputs = x0.chunks_exact(s).zip(x1.chunks_exact(s)).zip(x2.chunks_exact(s).zip(x3.chunks_exact(s)));
    for (p, (((a, b), (c, d)), out)) in inputs.zip(y.chunks_exact_mut(4 * s)).enumerate() {
        let (ta, tb, t2) = (w[p * s * scale], w[(p + m2) * s * scale], w[p * 2 * s * scale]);
        let (ta_re, ta_im) = (_mm256_set1_pd(ta.0), _mm256_set1_pd(ta.1));
        let (tb_re, tb_im) = (_mm256_set1_pd(tb.0), _mm256_set1_pd(tb.1));
        let (t2_re, t2_im) = (_mm256_set1_pd(t2.0), _mm256_set1_pd(t2.1));
        let out = out.as_mut_ptr() as *mut f64;
        macro_rules! twiddled {
            ($u:expr, $v:expr, $re:expr, $im:expr) => {{
                let d = _mm256_sub_pd($u, $v);
                _mm256_addsub_pd(_mm256_mul_pd(d, $re), _mm256_mul_pd(_mm256_permute_pd(d, 0b0101), $im))
            }};
        }
        for q in (0..s).step_by(2) {
            // SAFETY: q + 1 < s: two pairs inside each chunk of s, and inside each quarter of
            // the output's chunk of 4s.
            unsafe {
                let load = |v: &[(f64, f64)]| _mm256_loadu_pd(v.as_ptr().add(q) as *const f64);
                let (va, vb, vc, vd) = (load(a), load(b), load(c), load(d));
                let (a0, a1) = (_mm256_add_pd(va, vb), twiddled!(va, vb, ta_re, ta_im));
                let (b0, b1) = (_mm256_add_pd(vc, vd), twiddled!(vc, vd, tb_re, tb_im));
                _mm256_storeu_pd(out.add(2 * q), _mm256_add_pd(a0, b0));
                _mm256_storeu_pd(out.add(2 * (s + q)), _mm256_add_pd(a1, b1));
                _mm256_storeu_pd(out.add(2 * (2 * s + q)), twiddled!(a0, b0, t2_re, t2_im));
                _mm256_storeu_pd(out.add(2 * (3 * s + q)), twiddled!(a1, b1, t2_re, t2_im));
            }
        }
    }
}

/// (a − b)·t, as every butterfly of [`fft_inverse`] takes it.
#[inline(always)]
fn twiddled(a: (f64, f64), b: (f64, f64), t: (f64, f64)) -> (f64, f64) {
    let d = (a.0 - b.0, a.1 - b.1);
    (d.0 * t.0 - d.1 * t.1, d.0 * t.1 + d.1 * t.0)
}

/// a + b.
#[inline(always)]
fn summed(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 + b.0, a.1 + b.1)
}

/// One Stockham pass of length n at stride s: for p < n/2 and q < s,
/// y[q + 2sp] = a + b and y[q + s(2p + 1)] = (a − b)·w^p, with a = x[q + sp], b = x[q + s(p + n/2)].
fn one_pass(x: &[(f64, f64)], y: &mut [(f64, f64)], w: &[(f64, f64)], scale: usize, n: usize, s: usize) {
    let m = n / 2;
    let (lo, hi) = x.split_at(s * m);
    for (p, ((a, b), out)) in lo.chunks_exact(s).zip(hi.chunks_exact(s)).zip(y.chunks_exact_mut(2 * s)).enumerate() {
        let t = w[p * s * scale];
        let (sum, diff) = out.split_at_mut(s);
        for q in 0..s {
            sum[q] = summed(a[q], b[q]);
            diff[q] = twiddled(a[q], b[q], t);
        }
    }
}

/// The passes (n, s) and (n/2, 2s) of [`one_pass`] in one sweep: for p < n/4 and q < s, the first
/// pass's butterflies p and p + n/4 (A = (A0, A1) and B = (B0, B1)), then the second pass's
/// butterfly p at q (of A0 and B0) and at q + s (of A1 and B1), each as `one_pass` takes it.
fn two_passes(x: &[(f64, f64)], y: &mut [(f64, f64)], w: &[(f64, f64)], scale: usize, n: usize, s: usize) {
    let (m, m2) = (n / 2, n / 4);
    let (x0, x1) = x.split_at(s * m);
    let (x0, x2) = x0.split_at(s * m2);
    let (x1, x3) = x1.split_at(s * m2);
    let inputs = x0.chunks_exact(s).zip(x1.chunks_exact(s)).zip(x2.chunks_exact(s).zip(x3.chunks_exact(s)));
    for (p, (((a, b), (c, d)), out)) in inputs.zip(y.chunks_exact_mut(4 * s)).enumerate() {
        let (ta, tb, t2) = (w[p * s * scale], w[(p + m2) * s * scale], w[p * 2 * s * scale]);
        let (o01, o23) = out.split_at_mut(2 * s);
        let (o0, o1) = o01.split_at_mut(s);
        let (o2, o3) = o23.split_at_mut(s);
        for q in 0..s {
            let (a0, a1) = (summed(a[q], b[q]), twiddled(a[q], b[q], ta));
            let (b0, b1) = (summed(c[q], d[q]), twiddled(c[q], d[q], tb));
            o0[q] = summed(a0, b0);
            o2[q] = twiddled(a0, b0, t2);
            o1[q] = summed(a1, b1);
            o3[q] = twiddled(a1, b1, t2);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(seed: u64) -> RoughnessSpec {
        RoughnessSpec { spectrum: Spectrum::iso3095(), offset_db: 10.0, cnossos_filter: false, seed }
    }

    /// The band levels of a grid, by a forward transform (the conjugate of the inverse).
    fn levels(grid: &[f64]) -> Vec<(i32, f64)> {
        let n = grid.len();
        let z = fft_inverse(grid.iter().map(|&v| (v, 0.0)).collect());
        // X_m = conj(z_m)/N; a line of amplitude a has |X_m| = a/2: mean square 2|X_m|².
        let ms = |m: usize| 2.0 * (z[m].0 * z[m].0 + z[m].1 * z[m].1) / (n as f64 * n as f64);
        BANDS
            .filter_map(|b| {
                let centre = 10f64.powf(b as f64 / 10.0);
                let (lo, hi) = (centre * 10f64.powf(-0.05), centre * 10f64.powf(0.05));
                let sum: f64 =
                    (1..n / 2).filter(|&m| (m as f64 / PERIOD_M) >= lo && (m as f64 / PERIOD_M) < hi).map(ms).sum();
                // Below −80 dB re 1 µm (0.1 nm) a band holds only the transforms' round-off.
                let level = 10.0 * (sum / 1e-12).log10();
                (level > -80.0).then_some((b, level))
            })
            .collect()
    }

    #[test]
    fn a_realisation_has_the_band_levels_of_its_spectrum() {
        let r = Roughness::new(&spec(7), 0.0).unwrap();
        let got = levels(r.grid());
        let target = Spectrum::iso3095();
        assert_eq!(got.len(), target.bands.len(), "every band resolved over 102.4 m at 0.2 mm");
        let mut worst = 0.0_f64;
        for (&(b, l), &(tb, tl)) in got.iter().zip(&target.bands) {
            assert_eq!(b, tb);
            worst = worst.max((l - (tl + 10.0)).abs());
        }
        // The lines share each band's mean square exactly; the FFT's round-off is all that is left.
        assert!(worst < 1e-6, "worst band error {worst} dB");
        // The rms: 22.6 µm in the 0.4 m band at +10 dB (spectrum.csv) dominates the total.
        let rms = (r.grid().iter().map(|v| v * v).sum::<f64>() / r.grid().len() as f64).sqrt();
        let expected: f64 =
            target.bands.iter().map(|&(_, l)| 1e-12 * 10f64.powf((l + 10.0) / 10.0)).sum::<f64>().sqrt();
        assert!((rms / expected - 1.0).abs() < 1e-9, "rms {rms} vs {expected}");
    }

    #[test]
    fn the_interpolated_rail_keeps_the_levels_of_the_shortest_bands() {
        // Sampled at 0.37 mm (another spacing than the grid's), the 3.15 mm band is within 0.1 dB.
        let r = Roughness::new(&spec(3), 0.0).unwrap();
        let n = 1 << 18;
        let h = PERIOD_M / n as f64;
        let sampled: Vec<f64> = (0..n).map(|j| r.height_at(j as f64 * h)).collect();
        let got = levels(&sampled);
        for &(b, l) in &got {
            let target = Spectrum::iso3095().bands.iter().find(|&&(c, _)| c == b).unwrap().1 + 10.0;
            assert!((l - target).abs() < 0.1, "band {b}: {l} dB vs {target} dB");
        }
    }

    /// The transform one pass at a time, as engine 0.4.0's roughness was first written: the
    /// paired passes of [`fft_inverse`] must give its bits.
    fn fft_inverse_one_pass_at_a_time(mut x: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
        let n_all = x.len();
        let (w, scale) = twiddles_for(n_all);
        let mut y = vec![(0.0, 0.0); n_all];
        let (mut n, mut s) = (n_all, 1);
        while n > 1 {
            let m = n / 2;
            for p in 0..m {
                let t = w[p * s * scale];
                for q in 0..s {
                    let a = x[q + s * p];
                    let b = x[q + s * (p + m)];
                    y[q + s * 2 * p] = (a.0 + b.0, a.1 + b.1);
                    let d = (a.0 - b.0, a.1 - b.1);
                    y[q + s * (2 * p + 1)] = (d.0 * t.0 - d.1 * t.1, d.0 * t.1 + d.1 * t.0);
                }
            }
            std::mem::swap(&mut x, &mut y);
            n = m;
            s *= 2;
        }
        x
    }

    #[test]
    fn the_paired_passes_give_the_single_passes_bits() {
        let mut g = SplitMix64(11);
        // Even and odd numbers of passes, the grid's size among them; sizes that divide the grid
        // (its twiddles at a stride) and one that does not.
        for log in [1, 2, 3, 4, 7, 10, 15, 18, 20] {
            let n = 1usize << log;
            let x: Vec<(f64, f64)> = (0..n).map(|_| (g.next_f64() - 0.5, g.next_f64() - 0.5)).collect();
            let bits = |v: &[(f64, f64)]| v.iter().map(|c| (c.0.to_bits(), c.1.to_bits())).collect::<Vec<_>>();
            let reference = bits(&fft_inverse_one_pass_at_a_time(x.clone()));
            assert!(bits(&fft_inverse_with(x.clone(), false)) == reference, "n = 2^{log}, plain");
            if crate::simd::level().has_avx2() {
                assert!(bits(&fft_inverse_with(x, true)) == reference, "n = 2^{log}, AVX2");
            }
        }
    }

    /// The grid made afresh, past the shared cache.
    fn fresh(r: &Roughness) -> Arc<[f64]> {
        synthesize(&lines(&r.spec)[..r.lines])
    }

    #[test]
    fn seeds_differ_and_a_seed_repeats_to_the_bit() {
        let a = Roughness::new(&spec(1), 0.0).unwrap();
        let b = Roughness::new(&spec(2), 0.0).unwrap();
        let a2 = Roughness::new(&spec(1), 0.0).unwrap();
        assert_eq!(a.grid(), a2.grid());
        // The cache's grid is the one made afresh, and another seed's is not mistaken for it.
        assert!(a.grid() == &fresh(&a)[..] && b.grid() == &fresh(&b)[..]);
        let diff = a.grid().iter().zip(b.grid()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        assert!(diff > 1e-5, "two seeds give rails {diff} m apart at most");
        // The first draws of SplitMix64 from seed 0 (the published reference values).
        let mut g = SplitMix64(0);
        assert_eq!(g.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(g.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn band_limiting_drops_the_short_lines_and_keeps_the_others() {
        let all = Roughness::new(&spec(5), 0.0).unwrap();
        let cut = Roughness::new(&spec(5), 0.004).unwrap();
        assert!(cut.shortest_wavelength_m() >= 0.004 && cut.shortest_wavelength_m() < 0.00401);
        assert!(all.shortest_wavelength_m() < 0.00282 && all.shortest_wavelength_m() > 0.00281);
        let l_all = levels(all.grid());
        let l_cut = levels(cut.grid());
        // The bands wholly above 4 mm are unchanged; the 3.15 mm band is gone.
        for &(b, l) in &l_cut {
            if 10f64.powf(b as f64 / 10.0) * 10f64.powf(0.05) < 250.0 {
                let a = l_all.iter().find(|&&(c, _)| c == b).unwrap().1;
                assert!((a - l).abs() < 1e-9, "band {b}");
            }
        }
        assert!(!l_cut.iter().any(|&(b, _)| b == 25));
    }

    #[test]
    fn nominal_wavelengths_name_their_bands() {
        assert_eq!(band_of_wavelength(0.4), Some(4));
        assert_eq!(band_of_wavelength(0.063), Some(12));
        assert_eq!(band_of_wavelength(0.00315), Some(25));
        assert_eq!(band_of_wavelength(0.07), None);
        assert_eq!(cnossos_attenuation_db(14), -3.2); // 40 mm
        assert_eq!(cnossos_attenuation_db(7), 0.0); // 200 mm
        assert_eq!(cnossos_attenuation_db(-5), 0.0); // 3.16 m: beyond the table, none
    }
}
