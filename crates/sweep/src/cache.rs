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
        self.prepare_unless(points, cap, &|| false);
    }

    /// [`PrepareInParallel::prepare`], skipping the plans not yet begun once `stop` says so (a
    /// cancelled run: it computes no point, so needs no plan).
    fn prepare_unless(
        &self,
        points: impl Iterator<Item = (Problem, Method)>,
        cap: usize,
        stop: &(dyn Fn() -> bool + Sync),
    );
}

impl PrepareInParallel for GreenCache {
    fn prepare_unless(
        &self,
        points: impl Iterator<Item = (Problem, Method)>,
        cap: usize,
        stop: &(dyn Fn() -> bool + Sync),
    ) {
        use rayon::prelude::*;
        GreenCache::distinct_plans(points, cap).par_iter().for_each(|(problem, method)| {
            if !stop() {
                self.prepare_plan(problem, method);
            }
        });
    }
}
