//! The track Green's-function cache, [`wheelflat_core::cache`] (kept under this path for the
//! sweep's callers), and its one part that needs threads: building the first plans of a sweep in
//! parallel ([`PrepareInParallel`]).

pub use wheelflat_core::cache::*;
use wheelflat_core::{Method, Problem};

/// Builds a sweep's plans ahead, on the rayon pool (the core spawns no threads).
pub trait PrepareInParallel {
    /// Builds, in parallel, the plan of the first of `points` with each plan key, at most `cap`
    /// plans, and does each one's per-speed work ([`wheelflat_core::SpeedPlan::prepare`]):
    /// otherwise threads that reach the same speed at the same moment wait on one another's plan,
    /// and building them becomes serial. The plans past `cap` are built on demand.
    fn prepare(&self, points: impl Iterator<Item = (Problem, Method)>, cap: usize) {
        self.prepare_unless(points, cap, &|_| false);
    }

    /// [`PrepareInParallel::prepare`], skipping the plans not yet begun once `stop` says so (a
    /// cancelled run: it computes no point, so needs no plan); `stop` is told the plan's index
    /// among those prepared.
    ///
    /// A plan whose building fails, or panics, is only not prepared: the first point that needs
    /// it builds it again inside its own guarded solve, whose failure is that point's status, so
    /// no plan ends the run here.
    fn prepare_unless(
        &self,
        points: impl Iterator<Item = (Problem, Method)>,
        cap: usize,
        stop: &(dyn Fn(usize) -> bool + Sync),
    );
}

impl PrepareInParallel for GreenCache {
    fn prepare_unless(
        &self,
        points: impl Iterator<Item = (Problem, Method)>,
        cap: usize,
        stop: &(dyn Fn(usize) -> bool + Sync),
    ) {
        use rayon::prelude::*;
        GreenCache::distinct_plans(points, cap).par_iter().enumerate().for_each(|(k, (problem, method))| {
            // A panic here is left to the points (see above); the cache's cells stay unset.
            let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                if !stop(k) {
                    self.prepare_plan(problem, method);
                }
            }));
        });
    }
}
