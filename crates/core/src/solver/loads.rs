//! The track loads at the contact: the rail's bending moment, the sleeper's displacement and the
//! pad and ballast forces per metre at x = Vt.
//!
//! Each is a linear response of the track to the contact force, with its own moving-contact Green's
//! function ([`Response`]), and none acts back on the contact: so they are convolved after the time
//! loop, from the stored force history, by the same piecewise-linear product rule as the rail
//! displacement ([`product_rule_taps`]): y_n = Σ_{j=0}^{L} a_j P_{n−j}. The literal method sums it
//! directly; the fast method multiplies spectra (overlap-save with a real FFT), which is the same
//! sum up to rounding.
//!
//! Only what is asked is computed ([`LoadSet`]): a plan holds the kernels of its set of loads, a
//! run convolves those of them it is asked for, and a load not computed is NaN (its summary field
//! without a scan, its history column filled when a history is kept). The buffers of a run (the
//! FFT's and the load columns a summary reads and drops) are kept per thread and reused
//! ([`take_buffer`]): a sweep's runs then allocate and free no large block each, which on Linux
//! made the allocator give the pages back and take them again, one page fault per 4 kB, most of
//! the 0.3.0 sweep's extra time.

use super::track_literal::{dot, product_rule_taps};
use crate::track::{MovingGreen, Response, TrackGreen};
use num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::sync::{Arc, Mutex, OnceLock};

/// The four loads, in the order of [`LoadKernels`]' fields.
const LOADS: [Response; 4] =
    [Response::RailBendingMoment, Response::SleeperDisplacement, Response::PadForce, Response::BallastForce];

/// Which track loads a plan makes kernels for and a run computes: the four loads at the contact
/// and, on discrete sleepers, the sleepers' largest forces. A load left out is NaN in the summary
/// and the history, and costs nothing.
///
/// ```
/// use wheelflat_core::solver::loads::LoadSet;
/// let set = LoadSet::for_summary_fields(&["peak_force_n", "peak_pad_force_n_m"]).unwrap();
/// assert!(set.pad_force && !set.bending_moment && !set.ballast_force && !set.sleeper_forces);
/// assert_eq!(LoadSet::for_summary_fields(&["peak_force_n"]).unwrap(), LoadSet::NONE);
/// assert!(LoadSet::for_summary_fields(&["peak_forse_n"]).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct LoadSet {
    /// The rail's bending moment at the contact (`rail_bending_moment_nm`, `peak_bending_moment_nm`).
    pub bending_moment: bool,
    /// The sleeper's displacement at the contact (`sleeper_displacement_m`; no summary field).
    pub sleeper_displacement: bool,
    /// The pad force per metre at the contact (`pad_force_n_m`, `peak_pad_force_n_m`).
    pub pad_force: bool,
    /// The ballast force per metre at the contact (`ballast_force_n_m`, `peak_ballast_force_n_m`).
    pub ballast_force: bool,
    /// On discrete sleepers, the largest rail-seat and ballast forces of the sleepers near the
    /// contact (`rail_seat_force_n`, `sleeper_ballast_force_n` and their peaks).
    pub sleeper_forces: bool,
}

impl Default for LoadSet {
    /// Every load: [`LoadSet::ALL`].
    fn default() -> LoadSet {
        LoadSet::ALL
    }
}

impl LoadSet {
    /// Every load (what [`crate::solve`] and [`crate::solve_summary`] compute).
    pub const ALL: LoadSet = LoadSet {
        bending_moment: true,
        sleeper_displacement: true,
        pad_force: true,
        ballast_force: true,
        sleeper_forces: true,
    };
    /// No load: a run then costs what one of the contact force alone does.
    pub const NONE: LoadSet = LoadSet {
        bending_moment: false,
        sleeper_displacement: false,
        pad_force: false,
        ballast_force: false,
        sleeper_forces: false,
    };

    /// The summary fields that read a track load, each with the load it reads.
    pub const SUMMARY_FIELDS: [&'static str; 5] = [
        "peak_bending_moment_nm",
        "peak_pad_force_n_m",
        "peak_ballast_force_n_m",
        "peak_rail_seat_force_n",
        "peak_ballast_force_n",
    ];

    /// The loads that these summary fields read (the contact force's fields read none); an
    /// unknown name is refused, naming it and the summary's fields.
    pub fn for_summary_fields<S: AsRef<str>>(names: &[S]) -> crate::Result<LoadSet> {
        let mut set = LoadSet::NONE;
        for name in names {
            match name.as_ref() {
                "peak_bending_moment_nm" => set.bending_moment = true,
                "peak_pad_force_n_m" => set.pad_force = true,
                "peak_ballast_force_n_m" => set.ballast_force = true,
                "peak_rail_seat_force_n" | "peak_ballast_force_n" => set.sleeper_forces = true,
                other if crate::Summary::NAMES.contains(&other) => {}
                other => {
                    return Err(crate::Error::invalid(
                        "fields",
                        format!("{other:?}"),
                        format!("a summary field: one of {}", crate::Summary::NAMES.join(", ")),
                    ))
                }
            }
        }
        Ok(set)
    }

    /// The loads in both sets.
    pub fn and(self, other: LoadSet) -> LoadSet {
        LoadSet {
            bending_moment: self.bending_moment && other.bending_moment,
            sleeper_displacement: self.sleeper_displacement && other.sleeper_displacement,
            pad_force: self.pad_force && other.pad_force,
            ballast_force: self.ballast_force && other.ballast_force,
            sleeper_forces: self.sleeper_forces && other.sleeper_forces,
        }
    }

    /// Whether any load at the contact is in the set (the uniform track's loads).
    pub fn any_at_contact(self) -> bool {
        self.at_contact().iter().any(|&b| b)
    }

    /// The loads at the contact, in the order of [`LOADS`].
    fn at_contact(self) -> [bool; 4] {
        [self.bending_moment, self.sleeper_displacement, self.pad_force, self.ballast_force]
    }

    /// What a summary reads: every load but the sleeper's displacement, which has no field.
    pub(crate) const SUMMARY: LoadSet = LoadSet { sleeper_displacement: false, ..LoadSet::ALL };
}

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

/// The load histories at every step (the same length as the force history): `None` where a load
/// was not computed (not asked for, or no kernels: NaN in the outputs); the values before the
/// first step asked for are 0 or computed.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Loads {
    pub moment: Option<Vec<f64>>,
    pub sleeper: Option<Vec<f64>>,
    pub pad: Option<Vec<f64>>,
    pub ballast: Option<Vec<f64>>,
}

impl Loads {
    /// No load computed.
    pub fn unknown() -> Loads {
        Loads::default()
    }

    fn all_mut(&mut self) -> [&mut Option<Vec<f64>>; 4] {
        [&mut self.moment, &mut self.sleeper, &mut self.pad, &mut self.ballast]
    }

    /// Gives the columns back to this thread's pool ([`give_column`]).
    pub fn recycle(self) {
        for v in [self.moment, self.sleeper, self.pad, self.ballast].into_iter().flatten() {
            give_column(v);
        }
    }
}

/// Which loads a caller needs, and from which step on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Wanted {
    /// The first step whose loads are needed.
    pub from: usize,
    /// Which loads are.
    pub loads: LoadSet,
}

impl Wanted {
    /// As asked, only the loads of `set` too.
    pub fn and(self, set: LoadSet) -> Wanted {
        Wanted { from: self.from, loads: self.loads.and(set) }
    }
}

/// The most columns a thread keeps for reuse.
const POOL_COLUMNS: usize = 16;

thread_local! {
    /// This thread's columns for reuse (see the module's doc).
    static POOL: std::cell::RefCell<Vec<Vec<f64>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// An empty column with room for `n` values, from this thread's pool when one is there.
pub(crate) fn take_buffer(n: usize) -> Vec<f64> {
    let reused = POOL.with(|pool| {
        let mut pool = pool.borrow_mut();
        // The smallest buffer with room enough, else the largest (it grows once).
        let best = (0..pool.len())
            .filter(|&i| pool[i].capacity() >= n)
            .min_by_key(|&i| pool[i].capacity())
            .or_else(|| (0..pool.len()).max_by_key(|&i| pool[i].capacity()));
        best.map(|i| pool.swap_remove(i))
    });
    let mut v = reused.unwrap_or_default();
    v.clear();
    v.reserve_exact(n);
    v
}

/// Gives a column back to this thread's pool (dropped when the pool is full).
pub(crate) fn give_column(v: Vec<f64>) {
    POOL.with(|pool| {
        let mut pool = pool.borrow_mut();
        if pool.len() < POOL_COLUMNS {
            pool.push(v);
        }
    });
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
    let mut loads = Loads::unknown();
    for ((out, k), asked) in loads.all_mut().into_iter().zip(kernels.all()).zip(wanted.loads.at_contact()) {
        *out = asked.then(|| convolve_direct(k, p, wanted.from));
    }
    loads
}

/// The FFT plans of the process, made once per size and shared (a plan is the FFT's twiddle
/// factors and its choice of algorithm: the same for every caller, and slow to make).
pub(crate) fn planner() -> &'static Mutex<RealFftPlanner<f64>> {
    static PLANNER: OnceLock<Mutex<RealFftPlanner<f64>>> = OnceLock::new();
    PLANNER.get_or_init(|| Mutex::new(RealFftPlanner::new()))
}

/// The fast method's convolution of the loads: the kernels' product-rule taps and the FFT plans,
/// made once per speed plan, for the loads of its [`LoadSet`]. The taps' spectra are made per run
/// (one FFT per load asked, cheap beside the run), not kept: a sweep keeps up to 2048 plans, and
/// the spectra would be 2.7 times the taps' memory.
///
/// Overlap-save: with F the FFT size and L + 1 taps, each block takes the forces
/// P_{n₀−L}..P_{n₀+F−L−1} (zero outside the history), multiplies their spectrum by each kernel's
/// and transforms back; the samples L..F of the circular convolution are y_{n₀}..y_{n₀+F−L−1},
/// the linear one.
pub struct FastLoads {
    size: usize,
    /// L + 1, the taps of each kernel.
    taps: usize,
    /// Each kernel's taps a_0..=a_L, divided by F (the inverse transform is not normalised), in
    /// the order of [`LOADS`]; `None` for a load the plan has no kernel of.
    kernel_taps: [Option<Vec<f64>>; 4],
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
}

impl std::fmt::Debug for FastLoads {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FastLoads").field("size", &self.size).field("taps", &self.taps).finish_non_exhaustive()
    }
}

/// One thread's FFT buffers for [`FastLoads::convolve`], for one FFT size (see the module's doc).
struct FftScratch {
    size: usize,
    input: Vec<f64>,
    spectrum: Vec<Complex64>,
    product: Vec<Complex64>,
    output: Vec<f64>,
    scratch_f: Vec<Complex64>,
    scratch_i: Vec<Complex64>,
    /// The kernels' spectra, in the order of [`LOADS`].
    kernels: [Vec<Complex64>; 4],
    /// A second force's spectrum and kernels' spectra ([`FastLoads::convolve_sum`]), made on
    /// first use.
    other_spectrum: Vec<Complex64>,
    other_kernels: [Vec<Complex64>; 4],
}

thread_local! {
    static FFT_SCRATCH: std::cell::RefCell<Option<FftScratch>> = const { std::cell::RefCell::new(None) };
}

impl FastLoads {
    /// The four kernels' product-rule taps, and the plans of the smallest power of two at least
    /// four times their length (so that each block yields at least three quarters of its samples).
    pub fn new(kernels: &LoadKernels) -> FastLoads {
        FastLoads::from_kernels(kernels.all().map(Some))
    }

    /// The fast method's kernels of the loads at the contact in `loads` only ([`LoadKernels::fast`]
    /// for those, the same to the bit), or `None` when there is none.
    pub fn for_loads(
        green: &TrackGreen,
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        loads: LoadSet,
    ) -> Option<FastLoads> {
        FastLoads::banded(loads, dt_s, |asked, head| {
            green.moving_responses_banded(asked, speed_m_s, dt_s, horizon_s, head, FAST_BAND_HZ)
        })
    }

    /// As [`FastLoads::for_loads`], the kernels' taps by the time quadrature `q`
    /// ([`crate::track::Quadrature`]; for the product rule exactly [`FastLoads::for_loads`]).
    pub fn for_loads_with(
        q: crate::track::Quadrature,
        green: &TrackGreen,
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        loads: LoadSet,
    ) -> Option<FastLoads> {
        if q == crate::track::Quadrature::Product {
            return FastLoads::for_loads(green, speed_m_s, dt_s, horizon_s, loads);
        }
        FastLoads::banded(loads, dt_s, |asked, head| {
            green.moving_responses_banded_with(q, asked, speed_m_s, dt_s, horizon_s, head, FAST_BAND_HZ)
        })
    }

    /// As [`FastLoads::for_loads_with`] for [`crate::track::Quadrature::Corrected`], the heads'
    /// terms on the contact kernel's steps (`shared`, [`TrackGreen::speed_steps`] for the same
    /// speed and Δt): the same bits, the terms' exponentials and hat integrals made once a plan.
    pub(crate) fn for_loads_on(
        shared: &crate::track::SpeedSteps,
        green: &TrackGreen,
        speed_m_s: f64,
        dt_s: f64,
        horizon_s: f64,
        loads: LoadSet,
    ) -> Option<FastLoads> {
        FastLoads::banded(loads, dt_s, |asked, head| {
            green.moving_responses_banded_on(shared, asked, speed_m_s, dt_s, horizon_s, head, FAST_BAND_HZ)
        })
    }

    /// The loads of `loads` from the banded kernels `make` gives for the responses asked and the
    /// head of [`FAST_HEAD_S`]; `None` when none is asked.
    fn banded(
        loads: LoadSet,
        dt_s: f64,
        make: impl FnOnce(&[Response], usize) -> Vec<MovingGreen>,
    ) -> Option<FastLoads> {
        let asked: Vec<Response> = LOADS.iter().zip(loads.at_contact()).filter(|(_, a)| *a).map(|(r, _)| *r).collect();
        if asked.is_empty() {
            return None;
        }
        let head = (FAST_HEAD_S / dt_s).round() as usize + 1;
        let mut made = make(&asked, head).into_iter();
        let kernels: [Option<MovingGreen>; 4] = loads.at_contact().map(|a| if a { made.next() } else { None });
        Some(FastLoads::from_kernels([0, 1, 2, 3].map(|k| kernels[k].as_ref())))
    }

    fn from_kernels(kernels: [Option<&MovingGreen>; 4]) -> FastLoads {
        let first = kernels.iter().flatten().next().expect("at least one kernel");
        let taps = product_rule_taps(first).len();
        let size = (4 * taps).next_power_of_two();
        let (forward, inverse) = {
            let mut planner = planner().lock().unwrap_or_else(|e| e.into_inner());
            (planner.plan_fft_forward(size), planner.plan_fft_inverse(size))
        };
        let scale = 1.0 / size as f64;
        let kernel_taps = kernels.map(|k| k.map(|k| product_rule_taps(k).into_iter().map(|a| a * scale).collect()));
        FastLoads { size, taps, kernel_taps, forward, inverse }
    }

    /// The loads this plan has kernels of.
    pub fn loads(&self) -> LoadSet {
        let [bending_moment, sleeper_displacement, pad_force, ballast_force] =
            [0, 1, 2, 3].map(|k| self.kernel_taps[k].is_some());
        LoadSet { bending_moment, sleeper_displacement, pad_force, ballast_force, sleeper_forces: false }
    }

    /// This thread's buffers for this plan's FFT size, made on first use.
    fn with_scratch<T>(&self, f: impl FnOnce(&mut FftScratch) -> T) -> T {
        FFT_SCRATCH.with(|cell| {
            let mut cell = cell.borrow_mut();
            if cell.as_ref().is_none_or(|s| s.size != self.size) {
                *cell = Some(FftScratch {
                    size: self.size,
                    input: self.forward.make_input_vec(),
                    spectrum: self.forward.make_output_vec(),
                    product: self.inverse.make_input_vec(),
                    output: self.inverse.make_output_vec(),
                    scratch_f: self.forward.make_scratch_vec(),
                    scratch_i: self.inverse.make_scratch_vec(),
                    kernels: std::array::from_fn(|_| self.forward.make_output_vec()),
                    other_spectrum: Vec::new(),
                    other_kernels: std::array::from_fn(|_| Vec::new()),
                });
            }
            f(cell.as_mut().expect("made above"))
        })
    }

    /// The loads of the force history `p` from step `wanted.from` on.
    pub(crate) fn convolve(&self, p: &[f64], wanted: Wanted) -> Loads {
        self.with_scratch(|scratch| self.convolve_in(p, wanted, scratch))
    }

    fn convolve_in(&self, p: &[f64], wanted: Wanted, s: &mut FftScratch) -> Loads {
        let n = p.len();
        let (f, l) = (self.size, self.taps - 1);
        let block = f - l;
        let asked = wanted.loads.at_contact();
        let on: [bool; 4] = [0, 1, 2, 3].map(|k| asked[k] && self.kernel_taps[k].is_some());
        let loads = Loads::unknown();
        if !on.iter().any(|&b| b) {
            return loads;
        }
        let FftScratch { input, spectrum, product, output, scratch_f, scratch_i, kernels, .. } = s;
        for k in 0..4 {
            if let (true, Some(taps)) = (on[k], &self.kernel_taps[k]) {
                self.forward_padded(taps, input, &mut kernels[k], scratch_f);
            }
        }
        // Blocks on a fixed grid, whatever `from`: each value is then the same to the bit whether
        // the whole history or only its end is asked for (a sweep's summary and `simulate` agree).
        let mut n0 = wanted.from - wanted.from % block;
        // The columns: 0 before the first block, then each block's values appended in turn.
        let mut outs = columns(on, n, n0);
        while n0 < n {
            // P_{n₀−L+i} for i in 0..F, zero outside the history (every value written: the
            // transform leaves its input as scratch).
            self.forward_block(p, n0, input, spectrum, scratch_f);
            let count = block.min(n - n0);
            for (out, kernel) in outs.iter_mut().zip(kernels.iter()) {
                let Some(out) = out else { continue };
                for ((q, s), h) in product.iter_mut().zip(spectrum.iter()).zip(kernel) {
                    *q = s * h;
                }
                debug_assert_eq!(out.len(), n0);
                self.inverse_into(product, output, scratch_i, &mut *out, count);
            }
            n0 += block;
        }
        into_loads(loads, outs)
    }
}

impl FastLoads {
    /// The loads of the force history `p` on these kernels plus those of `q` on `other`'s (the
    /// same FFT size and taps: a bogie's loads at one wheel from both wheels' forces), from step
    /// `wanted.from` on: both forces' spectra times their kernels' summed before one inverse
    /// transform per load and block (half the inverse transforms of two [`FastLoads::convolve`]
    /// calls; the same sums to the FFT's rounding). Panics if the sizes differ.
    pub(crate) fn convolve_sum(&self, p: &[f64], other: &FastLoads, q: &[f64], wanted: Wanted) -> Loads {
        assert!(self.size == other.size && self.taps == other.taps && p.len() == q.len(), "one FFT for both");
        self.with_scratch(|s| {
            let n = p.len();
            let (f, l) = (self.size, self.taps - 1);
            let block = f - l;
            let asked = wanted.loads.at_contact();
            let on: [bool; 4] =
                [0, 1, 2, 3].map(|k| asked[k] && self.kernel_taps[k].is_some() && other.kernel_taps[k].is_some());
            let loads = Loads::unknown();
            if !on.iter().any(|&b| b) {
                return loads;
            }
            if s.other_spectrum.len() != s.spectrum.len() {
                s.other_spectrum = self.forward.make_output_vec();
                s.other_kernels = std::array::from_fn(|_| self.forward.make_output_vec());
            }
            let FftScratch {
                input,
                spectrum,
                product,
                output,
                scratch_f,
                scratch_i,
                kernels,
                other_spectrum,
                other_kernels,
                ..
            } = s;
            for k in 0..4 {
                if let (true, Some(mine), Some(theirs)) = (on[k], &self.kernel_taps[k], &other.kernel_taps[k]) {
                    for (taps, spectrum) in [(mine, &mut kernels[k]), (theirs, &mut other_kernels[k])] {
                        self.forward_padded(taps, input, spectrum, scratch_f);
                    }
                }
            }
            // The blocks on the fixed grid of [`FastLoads::convolve_in`].
            let mut n0 = wanted.from - wanted.from % block;
            let mut outs = columns(on, n, n0);
            while n0 < n {
                for (force, spectrum) in [(p, &mut *spectrum), (q, &mut *other_spectrum)] {
                    self.forward_block(force, n0, input, spectrum, scratch_f);
                }
                let count = block.min(n - n0);
                for ((out, mine), theirs) in outs.iter_mut().zip(kernels.iter()).zip(other_kernels.iter()) {
                    let Some(out) = out else { continue };
                    let spectra = spectrum.iter().zip(other_spectrum.iter());
                    for ((x, (a, b)), (h, g)) in product.iter_mut().zip(spectra).zip(mine.iter().zip(theirs)) {
                        *x = a * h + b * g;
                    }
                    self.inverse_into(product, output, scratch_i, &mut *out, count);
                }
                n0 += block;
            }
            into_loads(loads, outs)
        })
    }
}

impl FastLoads {
    /// The spectrum of `taps` zero-padded to the FFT's size (every value of `input` written: the
    /// transform leaves its input as scratch).
    fn forward_padded(&self, taps: &[f64], input: &mut [f64], out: &mut [Complex64], scratch: &mut [Complex64]) {
        input[..taps.len()].copy_from_slice(taps);
        input[taps.len()..].fill(0.0);
        self.forward.process_with_scratch(input, out, scratch).expect("sizes from the plan");
    }

    /// The spectrum of the block at node `n0`: P_{n₀−L+i} for i in 0..F, zero outside the
    /// history `p`.
    fn forward_block(&self, p: &[f64], n0: usize, input: &mut [f64], out: &mut [Complex64], scratch: &mut [Complex64]) {
        let (n, f, l) = (p.len(), self.size, self.taps - 1);
        let (first, skip) = if n0 >= l { (n0 - l, 0) } else { (0, l - n0) };
        let len = (f - skip).min(n - first);
        input[..skip].fill(0.0);
        input[skip..skip + len].copy_from_slice(&p[first..first + len]);
        input[skip + len..].fill(0.0);
        self.forward.process_with_scratch(input, out, scratch).expect("sizes from the plan");
    }

    /// The inverse transform of a block's `product`, its `count` valid values appended to `out`.
    fn inverse_into(
        &self,
        product: &mut [Complex64],
        output: &mut [f64],
        scratch: &mut [Complex64],
        out: &mut Vec<f64>,
        count: usize,
    ) {
        // Both spectra are of real sequences: the first and last bins are real.
        let last = product.len() - 1;
        product[0].im = 0.0;
        product[last].im = 0.0;
        self.inverse.process_with_scratch(product, output, scratch).expect("sizes from the plan");
        let l = self.taps - 1;
        out.extend_from_slice(&output[l..l + count]);
    }
}

/// The columns of the loads asked for (`on`): 0 before the first block at `n0`, from the pool.
fn columns(on: [bool; 4], n: usize, n0: usize) -> [Option<Vec<f64>>; 4] {
    on.map(|b| {
        b.then(|| {
            let mut v = take_buffer(n);
            v.resize(n0.min(n), 0.0);
            v
        })
    })
}

/// `loads` with the columns of [`columns`] (moment, sleeper, pad, ballast) in place.
fn into_loads(mut loads: Loads, outs: [Option<Vec<f64>>; 4]) -> Loads {
    let [moment, sleeper, pad, ballast] = outs;
    loads.moment = moment;
    loads.sleeper = sleeper;
    loads.pad = pad;
    loads.ballast = ballast;
    loads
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
    /// On discrete sleepers, their largest forces; `None` when not computed (NaN).
    pub sleepers: Option<SleeperLoads>,
}

impl AllLoads {
    /// Gives the columns back to this thread's pool (once a summary has read them).
    pub fn recycle(self) {
        self.at_contact.recycle();
        if let Some(s) = self.sleepers {
            give_column(s.rail_seat);
            give_column(s.ballast);
        }
    }
}

/// No kernels: every load is NaN.
pub(crate) struct NoLoads;

impl TrackLoads for NoLoads {
    fn convolve(&self, _: &[f64], _: Wanted) -> AllLoads {
        AllLoads { at_contact: Loads::unknown(), sleepers: None }
    }
}

/// The literal direct sums.
impl TrackLoads for LoadKernels {
    fn convolve(&self, p: &[f64], wanted: Wanted) -> AllLoads {
        AllLoads { at_contact: direct(self, p, wanted), sleepers: None }
    }
}

/// The fast method's FFT convolution.
impl TrackLoads for FastLoads {
    fn convolve(&self, p: &[f64], wanted: Wanted) -> AllLoads {
        let at_contact = FastLoads::convolve(self, p, wanted);
        AllLoads { at_contact, sleepers: None }
    }
}

/// A model's loads, only those of `asked` (the others NaN).
pub(crate) struct Asked<'a> {
    pub loads: &'a dyn TrackLoads,
    pub asked: LoadSet,
}

impl TrackLoads for Asked<'_> {
    fn convolve(&self, p: &[f64], wanted: Wanted) -> AllLoads {
        self.loads.convolve(p, wanted.and(self.asked))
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
    #[cfg(test)]
    pub fn unknown(n: usize) -> SleeperLoads {
        SleeperLoads { rail_seat: vec![f64::NAN; n], ballast: vec![f64::NAN; n] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Case, Summary};

    #[test]
    fn the_fft_convolution_is_the_direct_sum() {
        let (problem, method) = Case::default().resolve().unwrap();
        let green = TrackGreen::new(&problem.track, method.green_max_frequency_hz, method.green_frequency_step_hz);
        let kernels = LoadKernels::new(&green, 20.0, method.time_step_s, method.green_horizon_s);
        let fast = FastLoads::new(&kernels);
        // A force history with impacts and lost contact, longer than several blocks, not a
        // multiple of one, and P_0 = 0.
        let p = test_forces(11_111, 3000);
        let all = |from| Wanted { from, loads: LoadSet::ALL };
        for from in [0, 1, 5000] {
            let (a, b) = (direct(&kernels, &p, all(from)), fast.convolve(&p, all(from)));
            for (name, x, y) in [
                ("moment", &a.moment, &b.moment),
                ("sleeper", &a.sleeper, &b.sleeper),
                ("pad", &a.pad, &b.pad),
                ("ballast", &a.ballast, &b.ballast),
            ] {
                let (x, y) = (x.as_ref().unwrap(), y.as_ref().unwrap());
                let scale = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                let worst = x[from..].iter().zip(&y[from..]).fold(0.0_f64, |m, (u, v)| m.max((u - v).abs())) / scale;
                assert!(worst < 1e-12, "{name} from {from}: {worst:e}");
                assert!(x[..from].iter().all(|v| *v == 0.0), "{name}: before {from}");
            }
        }
        // From any step on, the same values to the bit as for the whole history.
        let whole = fast.convolve(&p, all(0));
        let end = fast.convolve(&p, Wanted { from: 7777, loads: LoadSet::SUMMARY });
        let bits = |v: &Option<Vec<f64>>, from: usize| {
            v.as_ref().unwrap()[from..].iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(bits(&whole.pad, 7777), bits(&end.pad, 7777));
        assert_eq!(bits(&whole.moment, 7777), bits(&end.moment, 7777));
        // A load not asked for is not computed, and the others are the same to the bit, also
        // when the buffers are reused (this thread's pool and FFT scratch) or another plan was
        // made for those loads alone.
        let pad_only = LoadSet { pad_force: true, ..LoadSet::NONE };
        let some = fast.convolve(&p, Wanted { from: 0, loads: pad_only });
        assert!(some.moment.is_none() && some.sleeper.is_none() && some.ballast.is_none());
        assert_eq!(bits(&some.pad, 0), bits(&whole.pad, 0));
        let alone = FastLoads::for_loads(&green, 20.0, method.time_step_s, method.green_horizon_s, pad_only).unwrap();
        let banded = FastLoads::new(&LoadKernels::fast(&green, 20.0, method.time_step_s, method.green_horizon_s));
        assert_eq!(alone.loads(), LoadSet { sleeper_forces: false, ..pad_only });
        assert_eq!(
            bits(&alone.convolve(&p, Wanted { from: 0, loads: LoadSet::ALL }).pad, 0),
            bits(&banded.convolve(&p, Wanted { from: 0, loads: LoadSet::ALL }).pad, 0)
        );
        assert!(FastLoads::for_loads(&green, 20.0, method.time_step_s, method.green_horizon_s, LoadSet::NONE).is_none());
        assert!(fast.convolve(&p, Wanted { from: 0, loads: LoadSet::NONE }).pad.is_none());
        whole.recycle();
        let again = fast.convolve(&p, all(0));
        assert_eq!(bits(&again.ballast, 0), bits(&fast.convolve(&p, all(0)).ballast, 0));
    }

    #[test]
    fn summary_fields_name_their_loads() {
        assert_eq!(LoadSet::for_summary_fields(&Summary::NAMES).unwrap(), LoadSet::SUMMARY);
        assert_eq!(LoadSet::for_summary_fields::<&str>(&[]).unwrap(), LoadSet::NONE);
        let set = LoadSet::for_summary_fields(&["peak_ballast_force_n", "dynamic_factor"]).unwrap();
        assert_eq!(set, LoadSet { sleeper_forces: true, ..LoadSet::NONE });
        let e = LoadSet::for_summary_fields(&["peak_moment"]).unwrap_err();
        assert_eq!(e.field(), Some("fields"));
        assert!(e.to_string().contains("peak_moment") && e.to_string().contains("peak_bending_moment_nm"), "{e}");
        for name in LoadSet::SUMMARY_FIELDS {
            assert_ne!(LoadSet::for_summary_fields(&[name]).unwrap(), LoadSet::NONE, "{name}");
        }
    }
}
