//! The solution of one run: its time history and the summary of docs/model.md.

use serde::Serialize;

/// Every step's values, from t = 0. All vectors have the same length.
///
/// Plain output data (public fields): a run's result, read as it is; nothing is built from it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct History {
    /// t (s).
    pub t_s: Vec<f64>,
    /// P, the contact force (N), positive in compression.
    pub contact_force_n: Vec<f64>,
    /// z_w (m), downward.
    pub wheel_displacement_m: Vec<f64>,
    /// z_b (m), downward; 0 for the wheel-only model, which has no body.
    pub body_displacement_m: Vec<f64>,
    /// w(Vt, t), the rail under the wheel (m), downward.
    pub rail_displacement_m: Vec<f64>,
    /// z_r, the wheel's drop due to the flat (m).
    pub flat_drop_m: Vec<f64>,
    /// z_δ = z_w − w − z_r + η, the Hertz deflection (m); negative when contact is lost.
    pub hertz_deflection_m: Vec<f64>,
    /// M = −EI ∂²w/∂x² at the contact (N·m), sagging positive: M > 0 under a downward load.
    pub rail_bending_moment_nm: Vec<f64>,
    /// z_s, the sleeper layer's displacement at the contact (m), downward.
    pub sleeper_displacement_m: Vec<f64>,
    /// kr(w − z_s) + cr(ẇ − ż_s), the pad force per metre of rail at the contact (N/m), positive
    /// in compression.
    pub pad_force_n_m: Vec<f64>,
    /// kb·z_s + cb·ż_s, the ballast force per metre of rail at the contact (N/m), positive in
    /// compression.
    pub ballast_force_n_m: Vec<f64>,
    /// On discrete sleepers, the largest rail-seat (pad) force of any sleeper near the contact (N),
    /// positive in compression; NaN on the continuous foundation.
    pub rail_seat_force_n: Vec<f64>,
    /// On discrete sleepers, the largest ballast force under any sleeper near the contact (N),
    /// positive in compression; NaN on the continuous foundation.
    pub sleeper_ballast_force_n: Vec<f64>,
    /// η, the rail head's height at the contact (m), positive where the rail is higher: what the
    /// wheel's contact saw (0 on a smooth rail).
    pub rail_height_m: Vec<f64>,
    /// A bogie's further columns (the other wheel, the frame); `None` for the one-wheel models,
    /// whose histories have no such columns.
    pub bogie: Option<BogieHistory>,
}

/// A bogie run's history beyond the flat wheel's: the other wheel and the frame, at every step
/// (the body is [`History::body_displacement_m`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BogieHistory {
    /// The other (round) wheel's contact force (N), positive in compression.
    pub other_wheel_contact_force_n: Vec<f64>,
    /// Its displacement (m), downward.
    pub other_wheel_displacement_m: Vec<f64>,
    /// The rail's displacement under it (m), downward.
    pub other_wheel_rail_displacement_m: Vec<f64>,
    /// z_f, the frame's centre (m), downward.
    pub bogie_displacement_m: Vec<f64>,
    /// θ, the frame's pitch (rad), nose-down positive.
    pub bogie_pitch_rad: Vec<f64>,
}

impl BogieHistory {
    /// Every column, in [`History::columns`]' order.
    pub(crate) fn columns_mut(&mut self) -> [&mut Vec<f64>; 5] {
        [
            &mut self.other_wheel_contact_force_n,
            &mut self.other_wheel_displacement_m,
            &mut self.other_wheel_rail_displacement_m,
            &mut self.bogie_displacement_m,
            &mut self.bogie_pitch_rad,
        ]
    }
}

impl History {
    /// The columns with their public names (the `history.parquet` columns), in order. A new
    /// column added here reaches every output that writes a history.
    pub fn columns(&self) -> Vec<(&'static str, &[f64])> {
        let mut columns: Vec<(&'static str, &[f64])> = vec![
            ("t_s", &self.t_s),
            ("contact_force_n", &self.contact_force_n),
            ("wheel_displacement_m", &self.wheel_displacement_m),
            ("body_displacement_m", &self.body_displacement_m),
            ("rail_displacement_m", &self.rail_displacement_m),
            ("flat_drop_m", &self.flat_drop_m),
            ("hertz_deflection_m", &self.hertz_deflection_m),
            ("rail_bending_moment_nm", &self.rail_bending_moment_nm),
            ("sleeper_displacement_m", &self.sleeper_displacement_m),
            ("pad_force_n_m", &self.pad_force_n_m),
            ("ballast_force_n_m", &self.ballast_force_n_m),
            ("rail_seat_force_n", &self.rail_seat_force_n),
            ("sleeper_ballast_force_n", &self.sleeper_ballast_force_n),
            ("rail_height_m", &self.rail_height_m),
        ];
        if let Some(b) = &self.bogie {
            columns.extend([
                ("other_wheel_contact_force_n", &b.other_wheel_contact_force_n[..]),
                ("other_wheel_displacement_m", &b.other_wheel_displacement_m),
                ("other_wheel_rail_displacement_m", &b.other_wheel_rail_displacement_m),
                ("bogie_displacement_m", &b.bogie_displacement_m),
                ("bogie_pitch_rad", &b.bogie_pitch_rad),
            ]);
        }
        columns
    }

    /// The time loop's columns in the order t, P, z_w, z_b, w, z_r, δ, η (the loads come after it).
    pub(crate) fn columns_mut(&mut self) -> [&mut Vec<f64>; 8] {
        [
            &mut self.t_s,
            &mut self.contact_force_n,
            &mut self.wheel_displacement_m,
            &mut self.body_displacement_m,
            &mut self.rail_displacement_m,
            &mut self.flat_drop_m,
            &mut self.hertz_deflection_m,
            &mut self.rail_height_m,
        ]
    }
}

/// Declares [`Summary`], its [`Summary::NAMES`] and [`Summary::values`] from one list of fields:
/// the struct (and its serde shape), the names (the Parquet columns and the summary's JSON keys)
/// and the values cannot disagree in order or membership.
macro_rules! summary_fields {
    ($(#[$meta:meta])* pub struct Summary { $( $(#[doc = $doc:literal])* pub $name:ident : $t:ty, )* }) => {
        $(#[$meta])*
        pub struct Summary {
            $( $(#[doc = $doc])* pub $name: $t, )*
        }

        impl Summary {
            /// The summary's field names, in order (also the Parquet columns of a sweep).
            pub const NAMES: [&'static str; [$(stringify!($name)),*].len()] = [$(stringify!($name)),*];

            /// The summary's values in the order of [`Summary::NAMES`].
            pub fn values(&self) -> [f64; Summary::NAMES.len()] {
                [$( SummaryValue::value(self.$name) ),*]
            }
        }
    };
}

/// A summary field's value as a number (counts as they are).
trait SummaryValue {
    fn value(self) -> f64;
}
impl SummaryValue for f64 {
    fn value(self) -> f64 {
        self
    }
}
impl SummaryValue for u32 {
    fn value(self) -> f64 {
        f64::from(self)
    }
}

summary_fields! {
    /// The summary of a run, named as in docs/model.md.
    ///
    /// Peaks and the minimum are refined by a parabola through the three samples around the extreme
    /// sample; the loss of contact is the longest run of P = 0, its ends placed where the linearly
    /// interpolated Hertz deflection crosses zero.
    ///
    /// Plain output data (public fields), declared once by `summary_fields!` with its names and
    /// values.
    #[derive(Debug, Clone, Copy, PartialEq, Serialize)]
    pub struct Summary {
        /// The largest P over the steady passages (N).
        pub peak_force_n: f64,
        /// When it occurs (s).
        pub time_of_peak_s: f64,
        /// The largest P during the first flat passage (N).
        pub first_impact_peak_n: f64,
        /// The largest P from the first flat time to the end of the run (N).
        pub max_force_n: f64,
        /// The smallest P over the steady passages (N).
        pub min_force_n: f64,
        /// The longest continuous interval with P = 0 over the steady passages (s).
        pub loss_of_contact_s: f64,
        /// How many flat passages the run covered.
        pub flat_passages: u32,
        /// The largest rail bending moment at the contact over the steady passages (N·m), sagging
        /// positive.
        pub peak_bending_moment_nm: f64,
        /// The largest pad force per metre at the contact over the steady passages (N/m).
        pub peak_pad_force_n_m: f64,
        /// The largest ballast force per metre at the contact over the steady passages (N/m).
        pub peak_ballast_force_n_m: f64,
        /// `peak_force_n` / `static_load_n`.
        pub dynamic_factor: f64,
        /// On discrete sleepers, the largest rail-seat (pad) force of any single sleeper over the
        /// steady passages (N); NaN (null in JSON) on the continuous foundation.
        pub peak_rail_seat_force_n: f64,
        /// On discrete sleepers, the largest ballast force under any single sleeper over the steady
        /// passages (N); NaN (null in JSON) on the continuous foundation.
        pub peak_ballast_force_n: f64,
        /// For a bogie, the largest force of the other (round) wheel over the flat wheel's steady
        /// passages (N); NaN (null in JSON) for the one-wheel models.
        pub other_wheel_peak_force_n: f64,
        /// For a bogie, the other wheel's smallest force over the same passages (N); NaN for the
        /// one-wheel models.
        pub other_wheel_min_force_n: f64,
        /// With rail roughness, the shortest wavelength of it that the run kept (m): the
        /// realisation is band-limited to what the time step and the frequency cut resolve at the
        /// run's speed (docs/irregularities.md); NaN (null in JSON) without roughness.
        pub roughness_shortest_wavelength_m: f64,
        /// With a dipped weld (`rail_dip_*`), P1 (N): the largest local maximum of P while the
        /// contact crosses the dip and in the millisecond after it, [x0/V, (x0 + L)/V + 1 ms]
        /// (docs/irregularities.md); NaN (null in JSON) without a dip or before the run reaches it.
        pub p1_force_n: f64,
        /// When P1 occurs (s); NaN with it.
        pub p1_time_s: f64,
        /// With a dipped weld, P2 (N): the largest local maximum of P in the next 14 ms,
        /// ((x0 + L)/V + 1 ms, (x0 + L)/V + 15 ms]; NaN without a dip, or with no maximum there.
        pub p2_force_n: f64,
        /// When P2 occurs (s); NaN with it.
        pub p2_time_s: f64,
    }
}

/// After the dip, the end of P1's window and the start of P2's (s): the contact resonance's
/// period on the paper's track is about 0.9 ms (docs/irregularities.md).
pub const P1_AFTER_DIP_S: f64 = 1e-3;
/// After the dip, the end of P2's window (s): one period of the wheel and track on the ballast
/// (about 14.5 ms on the paper's track) after P1's window.
pub const P2_AFTER_DIP_S: f64 = 15e-3;

/// P1 and P2 of a dipped weld (docs/irregularities.md), from P sampled at t = i·dt, for a contact
/// that enters the dip at `enter_s` and leaves it at `leave_s`: ((P1, t1), (P2, t2)), each the
/// largest local maximum of its window, refined by a parabola; NaN where a window holds none.
pub(crate) fn weld_peaks(dt: f64, p: &[f64], enter_s: f64, leave_s: f64) -> ((f64, f64), (f64, f64)) {
    let index = |t: f64| ((t / dt - 1e-9).ceil().max(0.0) as usize).min(p.len());
    let p1 = largest_local_max(dt, p, index(enter_s)..index(leave_s + P1_AFTER_DIP_S) + 1);
    let p2 = largest_local_max(dt, p, index(leave_s + P1_AFTER_DIP_S) + 1..index(leave_s + P2_AFTER_DIP_S) + 1);
    (p1, p2)
}

/// The largest local maximum (a sample above the one before it and not below the one after it) of
/// `y` with its index in `range` (clipped to the samples that have both neighbours), refined by a
/// parabola through it and its neighbours: (value, time), or NaN when there is none.
fn largest_local_max(dt: f64, y: &[f64], range: std::ops::Range<usize>) -> (f64, f64) {
    let (lo, hi) = (range.start.max(1), range.end.min(y.len().saturating_sub(1)));
    let mut best: Option<usize> = None;
    for i in lo..hi {
        if y[i] > y[i - 1] && y[i] >= y[i + 1] && best.is_none_or(|b| y[i] > y[b]) {
            best = Some(i);
        }
    }
    match best {
        None => (f64::NAN, f64::NAN),
        Some(i) => refined_extreme(dt, y, i - 1..i + 2, 1.0),
    }
}

/// The result of [`crate::solve`]: plain output data (public fields).
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Every step's values.
    pub history: History,
    /// The summary of docs/model.md.
    pub summary: Summary,
    /// At how many steps the contact equation was solved: all of them by the literal method; by
    /// the fast method, those outside the spans of idle rolling, plus one per span (the steps
    /// inside a span are linear between its ends).
    pub solved_steps: usize,
}

/// The windows of a run, by sample index: first passage, steady passages, from the first flat on.
pub(crate) struct Windows {
    pub first: std::ops::Range<usize>,
    pub steady: std::ops::Range<usize>,
    pub from_flat: std::ops::Range<usize>,
    pub passages: u32,
}

impl Windows {
    pub fn new(n_samples: usize, dt: f64, first_flat_s: f64, revolution_s: f64, crossing_s: f64) -> Windows {
        let end = (n_samples - 1) as f64 * dt;
        let index = |t: f64| ((t / dt - 1e-9).ceil().max(0.0) as usize).min(n_samples);
        // A passage counts when the flat has fully crossed the contact inside the run.
        let passages = if end + 1e-12 < first_flat_s + crossing_s {
            0
        } else {
            ((end + 1e-9 - first_flat_s - crossing_s) / revolution_s).floor() as u32 + 1
        };
        let start = index(first_flat_s);
        let second = index(first_flat_s + revolution_s);
        let steady_start = if passages >= 2 { second } else { start };
        Windows {
            first: start..second.min(n_samples),
            steady: steady_start..n_samples,
            from_flat: start..n_samples,
            passages,
        }
    }
}

/// The refined maximum (or minimum, with `sign` = −1) of `y`, sampled at t = i·dt, over `range`:
/// (value, time).
pub(crate) fn refined_extreme(dt: f64, y: &[f64], range: std::ops::Range<usize>, sign: f64) -> (f64, f64) {
    let t = |i: usize| i as f64 * dt;
    if range.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    // The first index of the largest sign·y (a NaN never replaces the best, nor is replaced
    // unless it is first: the comparison of the plain loop), scanned without bounds checks.
    let mut best = range.start;
    let mut best_value = sign * y[best];
    for (i, v) in y[range.clone()].iter().enumerate() {
        let value = sign * v;
        if value > best_value {
            best_value = value;
            best = range.start + i;
        }
    }
    if best == 0 || best + 1 >= y.len() || !range.contains(&(best - 1)) || !range.contains(&(best + 1)) {
        return (y[best], t(best));
    }
    // Parabola through the three samples; the vertex lies within half a step of the middle one.
    let (ym, y0, yp) = (y[best - 1], y[best], y[best + 1]);
    let curvature = ym - 2.0 * y0 + yp;
    if curvature == 0.0 {
        return (y0, t(best));
    }
    let offset = (0.5 * (ym - yp) / curvature).clamp(-0.5, 0.5);
    let value = y0 - 0.25 * (ym - yp) * offset;
    let step = t(best + 1) - t(best);
    // A minimum of a force that touches zero is zero, not a negative vertex.
    let value = if sign < 0.0 { value.max(0.0).min(y0) } else { value.max(y0) };
    (value, t(best) + offset * step)
}

/// The longest run of P = 0 in `range` (s), its ends interpolated on the Hertz deflection; the
/// samples are at t = i·dt.
pub(crate) fn longest_loss(dt: f64, p: &[f64], delta: &[f64], range: std::ops::Range<usize>) -> f64 {
    let t = |i: usize| i as f64 * dt;
    let mut longest = 0.0_f64;
    let mut i = range.start;
    while i < range.end {
        if p[i] > 0.0 {
            i += 1;
            continue;
        }
        let first = i;
        while i < range.end && p[i] <= 0.0 {
            i += 1;
        }
        let last = i - 1;
        // Zero crossings of δ before `first` and after `last`, where the neighbours are in contact.
        let cross = |a: usize, b: usize| {
            let (da, db) = (delta[a], delta[b]);
            t(a) + (t(b) - t(a)) * da / (da - db)
        };
        let start = if first > 0 && p[first - 1] > 0.0 { cross(first - 1, first) } else { t(first) };
        let end = if last + 1 < p.len() && p[last + 1] > 0.0 { cross(last, last + 1) } else { t(last) };
        longest = longest.max(end - start);
    }
    longest
}
