//! The numerical settings chosen from the track: the Green's function's horizon T and the
//! frequency step df of its inverse Fourier integral, when a case leaves them out (null).
//!
//! A run is refused when the moving-contact Green's function has not decayed by the horizon (its
//! largest |h| over the last tenth of T above [`MAX_TAIL_RATIO`] of its peak on the continuous
//! foundation, above [`track_discrete::MAX_TAIL_RATIO`] on sleepers). How fast it decays is the
//! track's: on the continuous foundation as e^(−σt), σ the slowest damping rate of the rail and
//! sleeper masses on the pad and ballast (σ ≈ cb/(2(ms + mr)), 42-49 1/s at cb = 2·10⁴ N·s/m²,
//! where 60 ms leaves 4% of the peak); on sleepers also as t^(−1/2), the pinned-pinned ringing
//! between sleepers, which no damping reaches (1.0-3.0% of the peak at 60 ms).
//!
//! The rule, one choice per track (the speed, the flat, the vehicle and Δt do not enter, so a sweep
//! keeps one frequency grid and one Green's function per track): the first horizon of
//! [`HORIZON_LADDER_S`] whose tail ratio, measured on the track's own kernel at the slowest speed
//! of the validated range ([`PROBE_SPEED_M_S`]: the tail falls with speed on the continuous
//! foundation, and is at most 2% above its 1 m/s value at 15 and 40 m/s on sleepers), is within [`AUTO_MARGIN_CONTINUOUS`] (on
//! sleepers [`AUTO_MARGIN_DISCRETE`]) of the run's limit; the frequency step is then
//! [`frequency_step_for`] (the transform's period 1/df at least T/0.6, and never coarser than the
//! paper's 10 Hz). The paper's track, on either support and rail, takes the first rung, 60 ms and
//! 10 Hz: exactly the values the settings had before they were chosen.
//!
//! The measurement (the probe) is the check's own quantity on a grid fixed per track (f_max
//! 10 kHz, or the case's when lower; Δt 4·10⁻⁵ s scaled with it), a few milliseconds on the
//! continuous foundation and 0.05-0.5 s on sleepers ([`PROBE_POSITIONS`] positions of a bay), so
//! it is made once per track and process and remembered ([`automatic_horizon`]).

use crate::cache::Key;
use crate::error::{Error, Result, Shown};
use crate::solver::track_discrete;
use crate::solver::MAX_TAIL_RATIO;
use crate::track::discrete::{ContactQuantity, DiscreteTrack, FrequencyGrid, FrequencyRule};
use crate::track::{Support, Track, TrackGreen};
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

/// The horizons the automatic choice tries, shortest first (s). The first is the paper's.
pub const HORIZON_LADDER_S: [f64; 5] = [0.06, 0.12, 0.15, 0.24, 0.3];

/// The horizon as a fraction of the discrete transform's period 1/df: df = 0.6/T (10 Hz at 60 ms).
pub const HORIZON_PER_PERIOD: f64 = 0.6;

/// The coarsest automatic frequency step (Hz): the paper's.
pub const MAX_AUTO_FREQUENCY_STEP_HZ: f64 = 10.0;

/// The automatic horizon's tail ratio at most this fraction of [`MAX_TAIL_RATIO`] on the
/// continuous foundation (0.5%).
pub const AUTO_MARGIN_CONTINUOUS: f64 = 0.5;

/// On sleepers, at most this fraction of [`track_discrete::MAX_TAIL_RATIO`] (2.4%): the
/// pinned-pinned ringing falls only as T^(−1/2), so half the limit would take 0.3 s where 0.12 s
/// leaves 2.2% at most in the validated range; and the paper's track with the Timoshenko rail keeps
/// its 60 ms (2.21%).
pub const AUTO_MARGIN_DISCRETE: f64 = 0.8;

/// The speed the probe runs at (m/s): the slowest of the validated range, 1-40 m/s, where the
/// measured tail ratios are largest.
pub const PROBE_SPEED_M_S: f64 = 1.0;

/// The probe's frequency limit (Hz), unless the case's is lower.
pub const PROBE_MAX_FREQUENCY_HZ: f64 = 10_000.0;

/// The probe's Δt at [`PROBE_MAX_FREQUENCY_HZ`] (s): the paper's; scaled by 10 kHz/f_max below it.
pub const PROBE_TIME_STEP_S: f64 = 4.0e-5;

/// On sleepers, the bay positions the probe tabulates (every fourth of the plan's
/// [`track_discrete::BAY_POSITIONS`]).
pub const PROBE_POSITIONS: usize = 6;

/// The automatic choice for one track: the horizon and what the probe measured there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HorizonChoice {
    /// T (s): a rung of [`HORIZON_LADDER_S`].
    pub green_horizon_s: f64,
    /// The probe's tail ratio at T (largest |h| over the last tenth of T over its peak).
    pub tail_ratio: f64,
    /// The tail ratio the run's check allows on this track.
    pub limit: f64,
}

/// The frequency step for a horizon on a grid up to `max_frequency_hz` (Hz): the coarsest that
/// divides f_max a whole number of times, keeps the transform's period 1/df at least
/// T/[`HORIZON_PER_PERIOD`] and is at most [`MAX_AUTO_FREQUENCY_STEP_HZ`]. 10 Hz at 60 ms and
/// 10 kHz, 5 Hz at 0.12 s.
pub fn frequency_step_for(horizon_s: f64, max_frequency_hz: f64) -> f64 {
    let by_period = (max_frequency_hz * horizon_s / HORIZON_PER_PERIOD - 1e-9).ceil();
    let by_cap = (max_frequency_hz / MAX_AUTO_FREQUENCY_STEP_HZ - 1e-9).ceil();
    max_frequency_hz / by_period.max(by_cap).max(1.0)
}

/// The largest tail ratio the run's check allows on this track: [`MAX_TAIL_RATIO`] on the
/// continuous foundation, [`track_discrete::MAX_TAIL_RATIO`] on sleepers.
pub fn tail_limit(track: &Track) -> f64 {
    match track.support() {
        Support::Continuous => MAX_TAIL_RATIO,
        Support::Discrete(_) => track_discrete::MAX_TAIL_RATIO,
    }
}

/// The automatic choice's margin on this track: [`AUTO_MARGIN_CONTINUOUS`] or
/// [`AUTO_MARGIN_DISCRETE`].
pub fn auto_margin(track: &Track) -> f64 {
    match track.support() {
        Support::Continuous => AUTO_MARGIN_CONTINUOUS,
        Support::Discrete(_) => AUTO_MARGIN_DISCRETE,
    }
}

/// The tail ratio the run's check measures, for this track at this speed, Δt, horizon and
/// frequency grid: of the moving-contact Green's function on the continuous foundation, and on
/// sleepers of the displacement kernels at `positions` evenly spaced positions of a bay (the plan's
/// transform: df/[`track_discrete::FREQUENCY_REFINEMENT`], edge-corrected), the largest |h| over the
/// last tenth of the lags at any position over the largest at any.
///
/// Errors as [`DiscreteTrack::moving_green`] on sleepers.
pub fn tail_ratio(
    track: &Track,
    speed_m_s: f64,
    time_step_s: f64,
    horizon_s: f64,
    max_frequency_hz: f64,
    frequency_step_hz: f64,
    positions: usize,
) -> Result<f64> {
    match track.support() {
        Support::Continuous => Ok(TrackGreen::new(track, max_frequency_hz, frequency_step_hz)
            .moving(speed_m_s, time_step_s, horizon_s)
            .tail_ratio()),
        Support::Discrete(s) => {
            let d = s.sleeper_spacing_m;
            let discrete = DiscreteTrack::new(track_discrete::at_offset_zero(track), d, 0.0)?;
            let grid = FrequencyGrid {
                max_frequency_hz,
                frequency_step_hz: frequency_step_hz / track_discrete::FREQUENCY_REFINEMENT,
                rule: FrequencyRule::EdgeCorrected,
            };
            let xs: Vec<f64> = (0..positions).map(|p| p as f64 / positions as f64 * d).collect();
            let greens = discrete.causal_contact_greens(
                &[ContactQuantity::Displacement],
                speed_m_s,
                time_step_s,
                horizon_s,
                &grid,
                &xs,
            )?;
            let rows = &greens[0].samples;
            let lags = rows[0].len();
            let from = lags - (lags / 10).max(1);
            let (mut tail, mut peak) = (0.0_f64, 0.0_f64);
            for row in rows {
                peak = row.iter().fold(peak, |m, x| m.max(x.abs()));
                tail = row[from..].iter().fold(tail, |m, x| m.max(x.abs()));
            }
            Ok(tail / peak)
        }
    }
}

/// The probe's grid for a case's f_max: (f_max, Δt) = (min(f_max, 10 kHz), 4·10⁻⁵ s · 10 kHz/that).
fn probe_grid(max_frequency_hz: f64) -> (f64, f64) {
    let f = max_frequency_hz.min(PROBE_MAX_FREQUENCY_HZ);
    (f, PROBE_TIME_STEP_S * PROBE_MAX_FREQUENCY_HZ / f)
}

/// The most choices remembered (then the memory starts again).
const MAX_REMEMBERED: usize = 4096;

fn remembered() -> &'static Mutex<HashMap<Key, HorizonChoice>> {
    static MEMO: OnceLock<Mutex<HashMap<Key, HorizonChoice>>> = OnceLock::new();
    MEMO.get_or_init(Default::default)
}

/// The automatic horizon for this track (its sleepers at any offset) when the case's frequency
/// limit is `max_frequency_hz`: the first of [`HORIZON_LADDER_S`] whose probe ([`tail_ratio`] at
/// [`PROBE_SPEED_M_S`] on the probe's grid) is at most [`auto_margin`] × [`tail_limit`].
/// Remembered per track and probe grid for the process (the probe costs milliseconds on the
/// continuous foundation, up to half a second on sleepers).
///
/// Errors: `green_horizon_s` when no rung holds (naming the longest rung's ratio: set the horizon
/// and the frequency step by hand), or the probe's own (a spacing the transform cannot take).
pub fn automatic_horizon(track: &Track, max_frequency_hz: f64) -> Result<HorizonChoice> {
    let (f_probe, dt_probe) = probe_grid(max_frequency_hz);
    let at_zero = track_discrete::at_offset_zero(track);
    let key = Key::of(&(at_zero, f_probe.to_bits()));
    if let Some(c) = remembered().lock().expect("memo lock").get(&key) {
        return Ok(*c);
    }
    let (limit, margin) = (tail_limit(track), auto_margin(track));
    let mut last = 0.0;
    for &t in &HORIZON_LADDER_S {
        let df = frequency_step_for(t, f_probe);
        let ratio = tail_ratio(&at_zero, PROBE_SPEED_M_S, dt_probe, t, f_probe, df, PROBE_POSITIONS)?;
        last = ratio;
        if ratio <= margin * limit {
            let choice = HorizonChoice { green_horizon_s: t, tail_ratio: ratio, limit };
            let mut memo = remembered().lock().expect("memo lock");
            if memo.len() >= MAX_REMEMBERED {
                memo.clear();
            }
            memo.insert(key, choice);
            return Ok(choice);
        }
    }
    let longest = HORIZON_LADDER_S[HORIZON_LADDER_S.len() - 1];
    Err(Error::invalid(
        "green_horizon_s",
        "null",
        format!(
            "no automatic horizon holds for this track: at {} s (the longest tried) |g_w| over the horizon's last tenth is \
             still {}% of its peak at {} m/s (at most {}% is the automatic choice's bound): set green_horizon_s above {} s \
             and green_frequency_step_hz to at most {} Hz, or add damping",
            longest.shown(),
            crate::error::shown_fixed(100.0 * last, 2),
            PROBE_SPEED_M_S.shown(),
            (100.0 * margin * limit).shown(),
            longest.shown(),
            frequency_step_for(2.0 * longest, f_probe).shown()
        ),
    ))
}

/// What a refused horizon should be raised to, as a message's advice: the automatic choice for
/// this track when it is longer than `horizon_s`, else the next rung of [`HORIZON_LADDER_S`] above
/// it (or twice it past the last), with its frequency step on a grid up to `max_frequency_hz`.
pub fn raise_advice(track: &Track, horizon_s: f64, max_frequency_hz: f64) -> String {
    let auto = automatic_horizon(track, max_frequency_hz).ok().map(|c| c.green_horizon_s);
    let (t, automatic) = match auto {
        Some(a) if a > horizon_s => (a, true),
        _ => (HORIZON_LADDER_S.iter().copied().find(|&r| r > horizon_s).unwrap_or(2.0 * horizon_s), false),
    };
    let df = frequency_step_for(t, max_frequency_hz);
    let how = if automatic {
        " (the automatic choice for this track: leave green_horizon_s and green_frequency_step_hz out, or null)"
    } else {
        ""
    };
    format!("raise it to {t} s with green_frequency_step_hz {df} Hz{how}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frequency_step_follows_the_horizon_and_divides_the_band() {
        assert_eq!(frequency_step_for(0.06, 10_000.0).to_bits(), 10.0_f64.to_bits());
        assert_eq!(frequency_step_for(0.12, 10_000.0), 5.0);
        assert_eq!(frequency_step_for(0.15, 10_000.0), 4.0);
        assert_eq!(frequency_step_for(0.24, 10_000.0), 2.5);
        assert_eq!(frequency_step_for(0.3, 10_000.0), 2.0);
        // Never coarser than the paper's 10 Hz, and dividing f_max.
        assert_eq!(frequency_step_for(0.01, 10_000.0), 10.0);
        assert_eq!(frequency_step_for(0.06, 20_000.0), 10.0);
        let df = frequency_step_for(0.06, 12_345.0);
        assert!(df <= 10.0 && (12_345.0 / df - (12_345.0 / df).round()).abs() < 1e-9, "{df}");
    }
}
