//! What every track model shares, below the plan that holds one and the models themselves: the
//! moving-contact kernel at the contact with its fast fit ([`ContactKernel`]), and the one trait a
//! track model implements ([`TrackModel`]).

use super::loads::LoadSet;
use super::record::Record;
use super::time_loop::Run;
use super::track_fast::{FastTrack, FitSettings};
use crate::error::{Error, Result};
use crate::problem::{Method, Problem};
use crate::track::MovingGreen;
use std::sync::OnceLock;

/// The sampled moving-contact Green's function at the contact (on sleepers, the kernel above a
/// sleeper) and, made on first use by the fast method, its fitted recursive convolution.
#[derive(Debug)]
pub(crate) struct ContactKernel {
    pub(crate) moving: MovingGreen,
    /// The ratio the horizon's check reads when `moving` keeps no samples to read it from
    /// ([`crate::track::TrackGreen::moving_for_run_on`]).
    tail_ratio: Option<f64>,
    settings: FitSettings,
    fast: OnceLock<FastTrack>,
}

impl ContactKernel {
    /// The kernel, its fast convolution to be fitted with `settings`.
    pub(crate) fn new(moving: MovingGreen, settings: FitSettings) -> ContactKernel {
        ContactKernel { moving, tail_ratio: None, settings, fast: OnceLock::new() }
    }

    /// As [`ContactKernel::new`], with the ratio of the horizon's check made with the kernel
    /// ([`crate::track::TrackGreen::moving_for_run_on`]: it may keep no samples).
    pub(crate) fn with_tail_ratio(moving: MovingGreen, tail_ratio: f64, settings: FitSettings) -> ContactKernel {
        ContactKernel { tail_ratio: Some(tail_ratio), ..ContactKernel::new(moving, settings) }
    }

    /// Refuses a horizon too short for the track's decay, as [`check_horizon`] on the kernel.
    pub(crate) fn check_horizon(&self, problem: &Problem, method: &Method) -> Result<()> {
        match self.tail_ratio {
            Some(ratio) => check_tail(ratio, MAX_TAIL_RATIO, problem, method),
            None => check_horizon(&self.moving, problem, method),
        }
    }

    /// The fast method's convolution at rest, fitted on first use.
    pub(crate) fn fast_track(&self) -> &FastTrack {
        self.fast.get_or_init(|| FastTrack::with_settings(&self.moving, &self.settings))
    }
}

/// A track model as the solver sees it: for one run, its side of the contact and the track loads
/// it convolves after the time loop. The time loop ([`super::run`]), the contact and the summary
/// are the same for every model: a new one implements this and is one more arm of the plan's
/// models.
pub(crate) trait TrackModel {
    /// Runs the time loop with this model's track side and loads, on the plan's contact kernel;
    /// of the loads, only those `asked` (the others NaN).
    fn solve<R: Record>(
        &self,
        kernel: &ContactKernel,
        problem: &Problem,
        method: &Method,
        asked: LoadSet,
    ) -> Result<Run<R>>;
}

/// The largest |h| near the horizon, relative to its peak, that a run accepts (see
/// [`MovingGreen::tail_ratio`]): a horizon too short for the track's decay is refused.
pub const MAX_TAIL_RATIO: f64 = 0.01;

/// Refuses a horizon too short for the track's decay ([`MAX_TAIL_RATIO`]).
pub(crate) fn check_horizon(moving: &MovingGreen, problem: &Problem, method: &Method) -> Result<()> {
    check_tail(moving.tail_ratio(), MAX_TAIL_RATIO, problem, method)
}

/// Refuses a kernel whose largest |h| over the last tenth of the horizon is above `limit` of its
/// peak, naming `green_horizon_s` and what to raise it to ([`crate::numerics::raise_advice`]: the
/// automatic choice for the track when it is longer).
pub(crate) fn check_tail(ratio: f64, limit: f64, problem: &Problem, method: &Method) -> Result<()> {
    if !(ratio <= limit) {
        let advice =
            crate::numerics::raise_advice(&problem.track, method.green_horizon_s, method.green_max_frequency_hz);
        return Err(Error::invalid(
            "green_horizon_s",
            method.green_horizon_s,
            format!(
                "too short for the track's decay: |g_w| at the horizon is {}% of its peak (at most {}% is allowed); {advice}",
                crate::error::shown_fixed(100.0 * ratio, 2),
                100.0 * limit
            ),
        ));
    }
    Ok(())
}
