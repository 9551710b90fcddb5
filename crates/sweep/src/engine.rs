//! The engine: one point's case to its summary, from the plans of a shared [`GreenCache`].
//!
//! Every failure of a point is that point's, so one bad point never stops a sweep or a limit
//! study: an error of the model, and a panic too (caught here, as [`PointError::Panicked`]).

use crate::cache::GreenCache;
use wheelflat_core::{solve_summary_for, Case, Error, Summary};

/// Why a point has no summary.
#[derive(Debug, Clone, thiserror::Error)]
pub enum PointError {
    /// The model's error (a refused case, a run that diverged).
    #[error(transparent)]
    Model(#[from] Error),
    /// The computation panicked: a defect, kept to its point.
    #[error("panicked: {0}")]
    Panicked(String),
}

/// Solves one point, with the track loads of the cache's plans ([`GreenCache::loads`]: the others'
/// fields are NaN); every failure, a panic included, is the point's error.
pub fn solve_point(cache: &GreenCache, case: &Case) -> Result<Summary, PointError> {
    guarded(|| {
        let (problem, method) = case.resolve()?;
        let plan = cache.plan(&problem, &method);
        Ok(solve_summary_for(&problem, &method, &plan, cache.loads())?)
    })
}

/// Runs `f`, turning a panic inside it into [`PointError::Panicked`] with the panic's message.
pub fn guarded<T>(f: impl FnOnce() -> Result<T, PointError>) -> Result<T, PointError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(result) => result,
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(no message)".to_string());
            Err(PointError::Panicked(message))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_is_the_points_error() {
        let r: Result<(), PointError> = guarded(|| panic!("the growing multipliers are not 0"));
        assert_eq!(r.unwrap_err().to_string(), "panicked: the growing multipliers are not 0");
        let r: Result<(), PointError> = guarded(|| panic!("{} of {}", 3, 4));
        assert_eq!(r.unwrap_err().to_string(), "panicked: 3 of 4");
        assert_eq!(guarded(|| Ok(7)).unwrap(), 7);
    }
}
