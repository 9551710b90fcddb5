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
//! keeps are the same at every speed. The grid is made by a radix-2 FFT written here (scalar, no
//! run-time choice of SIMD path), so one seed gives the same bits on every thread count and
//! machine with the same `cos`/`sin`.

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
#[derive(Clone, PartialEq)]
pub struct Roughness {
    /// η at x = j·h, j < [`GRID_POINTS`] (m).
    heights: Arc<[f64]>,
    /// The shortest wavelength kept (m).
    shortest_wavelength_m: f64,
    /// The lines kept.
    lines: usize,
}

impl std::fmt::Debug for Roughness {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Roughness({} lines, shortest {:?} m)", self.lines, self.shortest_wavelength_m)
    }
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
    /// The realisation of `spec`, keeping the lines of wavelength at least `shortest_kept_m`.
    pub(crate) fn new(spec: &RoughnessSpec, shortest_kept_m: f64) -> Result<Roughness> {
        let all = lines(spec);
        let kept: Vec<Line> = all
            .into_iter()
            .filter(|l| (l.m as f64) / PERIOD_M <= 1.0 / shortest_kept_m && l.m < GRID_POINTS / 4)
            .collect();
        let Some(last) = kept.last() else {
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
        Ok(Roughness { heights: synthesize(&kept).into(), shortest_wavelength_m, lines: kept.len() })
    }

    /// The shortest wavelength kept (m).
    pub fn shortest_wavelength_m(&self) -> f64 {
        self.shortest_wavelength_m
    }

    /// η at x (m), periodic over [`PERIOD_M`]: the grid, interpolated by a cubic (Catmull-Rom).
    pub fn height_at(&self, x_m: f64) -> f64 {
        let n = GRID_POINTS;
        let h = PERIOD_M / n as f64;
        let u = x_m / h;
        let j = u.floor();
        let f = u - j;
        let j = (j as i64).rem_euclid(n as i64) as usize;
        let at = |k: usize| self.heights[(j + n + k - 1) % n];
        let (p0, p1, p2, p3) = (at(0), at(1), at(2), at(3));
        p1 + 0.5 * f * (p2 - p0 + f * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3 + f * (3.0 * (p1 - p2) + p3 - p0)))
    }

    /// The grid's values (m), at x = j·[`PERIOD_M`]/[`GRID_POINTS`].
    pub fn grid(&self) -> &[f64] {
        &self.heights
    }
}

/// η_j = Σ a_m cos(2π m j/N + φ_m) on the grid, by one complex inverse FFT of N/2 points (the
/// even and odd samples packed as real and imaginary parts).
fn synthesize(lines: &[Line]) -> Vec<f64> {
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
    let mut out = Vec::with_capacity(n);
    for &(re, im) in &z {
        out.push(re);
        out.push(im);
    }
    out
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
pub(crate) fn fft_inverse(mut x: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let n_all = x.len();
    assert!(n_all.is_power_of_two());
    // The grid's table at a stride when the size divides it (the same values: the arguments
    // 2π·(k·s)/N and 2π·k/n are the same binary fractions).
    let (w, scale) = if GRID_POINTS.is_multiple_of(n_all) {
        (twiddles(GRID_POINTS), GRID_POINTS / n_all)
    } else {
        (twiddles(n_all), 1)
    };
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

    #[test]
    fn seeds_differ_and_a_seed_repeats_to_the_bit() {
        let a = Roughness::new(&spec(1), 0.0).unwrap();
        let b = Roughness::new(&spec(2), 0.0).unwrap();
        let a2 = Roughness::new(&spec(1), 0.0).unwrap();
        assert_eq!(a.grid(), a2.grid());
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
