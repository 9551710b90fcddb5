//! The track loads at the contact: the rail's bending moment, the sleeper's displacement and the
//! pad and ballast forces per metre at x = Vt.
//!
//! Each is a linear response of the track to the contact force, with its own moving-contact Green's
//! function ([`Response`]), and none acts back on the contact: so they are convolved after the time
//! loop, from the stored force history, by the same piecewise-linear product rule as the rail
//! displacement ([`product_rule_taps`]): y_n = Σ_{j=0}^{L} a_j P_{n−j}. The literal method sums it
//! directly; the fast method multiplies spectra (overlap-save with a real FFT), which is the same
//! sum up to rounding.

use super::track_literal::{dot, product_rule_taps};
use crate::track::{MovingGreen, Response, TrackGreen};
use num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::sync::{Arc, Mutex, OnceLock};

/// The four loads, in the order of [`LoadKernels`]' fields.
const LOADS: [Response; 4] =
    [Response::RailBendingMoment, Response::SleeperDisplacement, Response::PadForce, Response::BallastForce];

/// The moving-contact Green's functions of the four loads at one speed, Δt and horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadKernels {
    /// The rail's bending moment (N·m per N·s).
    pub moment: MovingGreen,
    /// The sleeper's displacement (m per N·s).
    pub sleeper: MovingGreen,
    /// The pad force per metre (N/m per N·s).
    pub pad: MovingGreen,
    /// The ballast force per metre (N/m per N·s).
    pub ballast: MovingGreen,
}

impl LoadKernels {
    /// The four kernels from a track's Green's data, sampled as [`TrackGreen::moving`] does.
    pub fn new(green: &TrackGreen, speed_m_s: f64, dt_s: f64, horizon_s: f64) -> LoadKernels {
        LoadKernels::from_vec(green.moving_responses(&LOADS, speed_m_s, dt_s, horizon_s))
    }

    fn from_vec(kernels: Vec<MovingGreen>) -> LoadKernels {
        let [moment, sleeper, pad, ballast]: [MovingGreen; 4] = kernels.try_into().expect("four loads");
        LoadKernels { moment, sleeper, pad, ballast }
    }

    /// The fast method's kernels: as [`LoadKernels::new`] over the first [`FAST_HEAD_S`]; beyond,
    /// from the frequencies below [`FAST_BAND_HZ`] only ([`TrackGreen::moving_responses_banded`]).
    pub fn fast(green: &TrackGreen, speed_m_s: f64, dt_s: f64, horizon_s: f64) -> LoadKernels {
        let head = (FAST_HEAD_S / dt_s).round() as usize + 1;
        LoadKernels::from_vec(green.moving_responses_banded(&LOADS, speed_m_s, dt_s, horizon_s, head, FAST_BAND_HZ))
    }

    /// The kernels in the order of [`Loads::all_mut`].
    fn all(&self) -> [&MovingGreen; 4] {
        [&self.moment, &self.sleeper, &self.pad, &self.ballast]
    }
}

/// How long the fast method's load kernels are summed over every frequency (s): their sharp start.
pub const FAST_HEAD_S: f64 = 5.0e-3;

/// The band of the fast method's load kernels beyond [`FAST_HEAD_S`] (Hz): all frequencies up to
/// the first, tapered to 0 at the second by a raised cosine.
pub const FAST_BAND_HZ: (f64, f64) = (1500.0, 3000.0);

/// The load histories at every step (the same length as the force history). Where a load was not
/// asked for the values are 0, and before the first step asked for 0 or computed; with no
/// kernels, NaN.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Loads {
    pub moment: Vec<f64>,
    pub sleeper: Vec<f64>,
    pub pad: Vec<f64>,
    pub ballast: Vec<f64>,
}

impl Loads {
    /// Loads of `n` steps that cannot be computed (no kernels): NaN.
    pub fn unknown(n: usize) -> Loads {
        Loads {
            moment: vec![f64::NAN; n],
            sleeper: vec![f64::NAN; n],
            pad: vec![f64::NAN; n],
            ballast: vec![f64::NAN; n],
        }
    }

    fn all_mut(&mut self) -> [&mut Vec<f64>; 4] {
        [&mut self.moment, &mut self.sleeper, &mut self.pad, &mut self.ballast]
    }
}

/// Which loads a caller needs, and from which step on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Wanted {
    /// The first step whose loads are needed.
    pub from: usize,
    /// Whether the sleeper's displacement is (the summary has no field of it).
    pub sleeper: bool,
}

/// The product-rule convolution y_n = Σ_{j=0}^{min(n, L)} a_j P_{n−j} for n in `from..p.len()`,
/// summed directly (the literal method); the values before `from` are 0.
pub(crate) fn convolve_direct(moving: &MovingGreen, p: &[f64], from: usize) -> Vec<f64> {
    let taps_rev: Vec<f64> = product_rule_taps(moving).into_iter().rev().collect();
    let mut y = vec![0.0; p.len()];
    for n in from..p.len() {
        let len = (n + 1).min(taps_rev.len());
        y[n] = dot(&taps_rev[taps_rev.len() - len..], &p[n + 1 - len..=n]);
    }
    y
}

/// The loads by the direct sums.
pub(crate) fn direct(kernels: &LoadKernels, p: &[f64], wanted: Wanted) -> Loads {
    let mut loads = Loads { moment: Vec::new(), sleeper: Vec::new(), pad: Vec::new(), ballast: Vec::new() };
    for (i, (out, k)) in loads.all_mut().into_iter().zip(kernels.all()).enumerate() {
        *out = if i == 1 && !wanted.sleeper { vec![0.0; p.len()] } else { convolve_direct(k, p, wanted.from) };
    }
    loads
}

/// The FFT plans of the process, made once per size and shared (a plan is the FFT's twiddle
/// factors and its choice of algorithm: the same for every caller, and slow to make).
pub(crate) fn planner() -> &'static Mutex<RealFftPlanner<f64>> {
    static PLANNER: OnceLock<Mutex<RealFftPlanner<f64>>> = OnceLock::new();
    PLANNER.get_or_init(|| Mutex::new(RealFftPlanner::new()))
}

/// The fast method's convolution of the four loads: the kernels' product-rule taps and the FFT
/// plans, made once per speed plan. The taps' spectra are made per run (four FFTs, cheap beside the run),
/// not kept: a sweep keeps up to 2048 plans, and the spectra would be 2.7 times the taps' memory.
///
/// Overlap-save: with F the FFT size and L + 1 taps, each block takes the forces
/// P_{n₀−L}..P_{n₀+F−L−1} (zero outside the history), multiplies their spectrum by each kernel's
/// and transforms back; the samples L..F of the circular convolution are y_{n₀}..y_{n₀+F−L−1},
/// the linear one.
pub struct FastLoads {
    size: usize,
    /// L + 1, the taps of each kernel.
    taps: usize,
    /// Each kernel's taps a_0..=a_L, divided by F (the inverse transform is not normalised).
    kernel_taps: [Vec<f64>; 4],
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
}

impl std::fmt::Debug for FastLoads {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FastLoads").field("size", &self.size).field("taps", &self.taps).finish_non_exhaustive()
    }
}

impl FastLoads {
    /// The four kernels' product-rule taps, and the plans of the smallest power of two at least
    /// four times their length (so that each block yields at least three quarters of its samples).
    pub fn new(kernels: &LoadKernels) -> FastLoads {
        let taps = product_rule_taps(&kernels.moment).len();
        let size = (4 * taps).next_power_of_two();
        let (forward, inverse) = {
            let mut planner = planner().lock().unwrap_or_else(|e| e.into_inner());
            (planner.plan_fft_forward(size), planner.plan_fft_inverse(size))
        };
        let scale = 1.0 / size as f64;
        let kernel_taps = kernels.all().map(|k| product_rule_taps(k).into_iter().map(|a| a * scale).collect());
        FastLoads { size, taps, kernel_taps, forward, inverse }
    }

    /// The loads of the force history `p` from step `wanted.from` on.
    pub(crate) fn convolve(&self, p: &[f64], wanted: Wanted) -> Loads {
        let n = p.len();
        let (f, l) = (self.size, self.taps - 1);
        let block = f - l;
        let mut loads = Loads { moment: vec![0.0; n], sleeper: vec![0.0; n], pad: vec![0.0; n], ballast: vec![0.0; n] };
        let mut input = self.forward.make_input_vec();
        let mut spectrum = self.forward.make_output_vec();
        let mut product = self.inverse.make_input_vec();
        let mut output = self.inverse.make_output_vec();
        let mut scratch_f = self.forward.make_scratch_vec();
        let mut scratch_i = self.inverse.make_scratch_vec();
        // Blocks on a fixed grid, whatever `from`: each value is then the same to the bit whether
        // the whole history or only its end is asked for (a sweep's summary and `simulate` agree).
        let mut n0 = wanted.from - wanted.from % block;
        let spectra: Vec<Option<Vec<Complex64>>> = self
            .kernel_taps
            .iter()
            .enumerate()
            .map(|(k, taps)| {
                (k != 1 || wanted.sleeper).then(|| {
                    input.fill(0.0);
                    input[..taps.len()].copy_from_slice(taps);
                    let mut s = self.forward.make_output_vec();
                    self.forward.process_with_scratch(&mut input, &mut s, &mut scratch_f).expect("sizes from the plan");
                    s
                })
            })
            .collect();
        while n0 < n {
            // P_{n₀−L+i} for i in 0..F, zero outside the history.
            input.fill(0.0);
            let (first, skip) = if n0 >= l { (n0 - l, 0) } else { (0, l - n0) };
            let len = (f - skip).min(n - first);
            input[skip..skip + len].copy_from_slice(&p[first..first + len]);
            self.forward.process_with_scratch(&mut input, &mut spectrum, &mut scratch_f).expect("sizes from the plan");
            let count = block.min(n - n0);
            for (out, kernel) in loads.all_mut().into_iter().zip(&spectra) {
                let Some(kernel) = kernel else { continue };
                for ((q, s), h) in product.iter_mut().zip(&spectrum).zip(kernel) {
                    *q = s * h;
                }
                // Both spectra are of real sequences: the first and last bins are real.
                let last = product.len() - 1;
                product[0].im = 0.0;
                product[last].im = 0.0;
                self.inverse
                    .process_with_scratch(&mut product, &mut output, &mut scratch_i)
                    .expect("sizes from the plan");
                out[n0..n0 + count].copy_from_slice(&output[l..l + count]);
            }
            n0 += block;
        }
        loads
    }
}

/// A force history for the convolutions' tests: 100 kN ± 20% with an impact (a 40-step half-sine
/// of 200 kN) and 30 steps of lost contact every `period` steps, P_0 = 0.
#[cfg(test)]
pub(crate) fn test_forces(len: usize, period: usize) -> Vec<f64> {
    (0..len)
        .map(|i| {
            let t = i as f64;
            let k = i % period;
            let impact = if k < 40 { 2e5 * (std::f64::consts::PI * k as f64 / 40.0).sin() } else { 0.0 };
            if i == 0 || (k > 40 && k < 70) {
                0.0
            } else {
                1e5 * (1.0 + 0.2 * (0.01 * t).sin()) + impact
            }
        })
        .collect()
}

/// The track loads of a model, convolved from a run's contact forces once its time loop is done.
pub(crate) trait TrackLoads {
    /// The loads at every step wanted, NaN where the model has none.
    fn convolve(&self, p: &[f64], wanted: Wanted) -> AllLoads;
}

/// Every track load a run reports, at each step.
pub(crate) struct AllLoads {
    /// At the contact: the bending moment and, on a continuous foundation, the per-metre loads.
    pub at_contact: Loads,
    /// On discrete sleepers, their largest forces.
    pub sleepers: SleeperLoads,
}

/// No kernels: every load is NaN.
pub(crate) struct NoLoads;

impl TrackLoads for NoLoads {
    fn convolve(&self, p: &[f64], _: Wanted) -> AllLoads {
        AllLoads { at_contact: Loads::unknown(p.len()), sleepers: SleeperLoads::unknown(p.len()) }
    }
}

/// The literal direct sums.
impl TrackLoads for LoadKernels {
    fn convolve(&self, p: &[f64], wanted: Wanted) -> AllLoads {
        AllLoads { at_contact: direct(self, p, wanted), sleepers: SleeperLoads::unknown(p.len()) }
    }
}

/// The fast method's FFT convolution.
impl TrackLoads for FastLoads {
    fn convolve(&self, p: &[f64], wanted: Wanted) -> AllLoads {
        let at_contact = FastLoads::convolve(self, p, wanted);
        AllLoads { at_contact, sleepers: SleeperLoads::unknown(p.len()) }
    }
}

/// The largest rail-seat and ballast forces over the reported sleepers at every step (N).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SleeperLoads {
    pub rail_seat: Vec<f64>,
    pub ballast: Vec<f64>,
}

impl SleeperLoads {
    /// Not computed: NaN.
    pub fn unknown(n: usize) -> SleeperLoads {
        SleeperLoads { rail_seat: vec![f64::NAN; n], ballast: vec![f64::NAN; n] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Case;

    #[test]
    fn the_fft_convolution_is_the_direct_sum() {
        let (problem, method) = Case::default().resolve().unwrap();
        let green = TrackGreen::new(&problem.track, method.green_max_frequency_hz, method.green_frequency_step_hz);
        let kernels = LoadKernels::new(&green, 20.0, method.time_step_s, method.green_horizon_s);
        let fast = FastLoads::new(&kernels);
        // A force history with impacts and lost contact, longer than several blocks, not a
        // multiple of one, and P_0 = 0.
        let p = test_forces(11_111, 3000);
        for from in [0, 1, 5000] {
            let wanted = Wanted { from, sleeper: true };
            let (a, b) = (direct(&kernels, &p, wanted), fast.convolve(&p, wanted));
            for (name, x, y) in [
                ("moment", &a.moment, &b.moment),
                ("sleeper", &a.sleeper, &b.sleeper),
                ("pad", &a.pad, &b.pad),
                ("ballast", &a.ballast, &b.ballast),
            ] {
                let scale = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                let worst = x[from..].iter().zip(&y[from..]).fold(0.0_f64, |m, (u, v)| m.max((u - v).abs())) / scale;
                assert!(worst < 1e-12, "{name} from {from}: {worst:e}");
                assert!(x[..from].iter().all(|v| *v == 0.0), "{name}: before {from}");
            }
        }
        // From any step on, the same values to the bit as for the whole history.
        let whole = fast.convolve(&p, Wanted { from: 0, sleeper: true });
        let end = fast.convolve(&p, Wanted { from: 7777, sleeper: false });
        assert!(whole.pad[7777..].iter().zip(&end.pad[7777..]).all(|(a, b)| a.to_bits() == b.to_bits()));
        // Without the sleeper, its column stays 0 and the others are the same.
        let no_sleeper = fast.convolve(&p, Wanted { from: 0, sleeper: false });
        assert!(no_sleeper.sleeper.iter().all(|v| *v == 0.0));
        assert_eq!(no_sleeper.moment, fast.convolve(&p, Wanted { from: 0, sleeper: true }).moment);
    }
}
